#!/usr/bin/env python3
"""What the trailing driver actually did, from the ground-truth columns of an experiment's
trials.csv (SUMO world): per strategy, c_true and driver type, the number of trials, how
often the driver gave way (its speed fell more than sumo.gave_way_threshold below the same
trial replayed without the ego) with a Wilson 95 % interval, the median largest speed loss
over all trials and over those in which it gave way, and how often the ego changed onto the main lane (and when, median), as a Markdown table.

    python3 scripts/ground_truth.py runs/sumo-idm [runs/sumo-krauss ...]
"""
import csv
import math
import statistics
import sys

Z95 = 1.959963984540054


def wilson(k, n):
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    d = 1 + Z95 * Z95 / n
    c = (p + Z95 * Z95 / (2 * n)) / d
    h = Z95 * math.sqrt(p * (1 - p) / n + Z95 * Z95 / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def newcombe(k1, n1, k2, n2):
    """Newcombe's (1998) hybrid score interval of p1 - p2 (method 10), from Wilson's."""
    p1, p2 = k1 / n1, k2 / n2
    (l1, u1), (l2, u2) = wilson(k1, n1), wilson(k2, n2)
    d = p1 - p2
    return d - math.sqrt((p1 - l1) ** 2 + (u2 - p2) ** 2), d + math.sqrt(
        (u1 - p1) ** 2 + (p2 - l2) ** 2
    )


def main(dirs):
    groups = {}
    order = []
    for d in dirs:
        for r in csv.DictReader(open(d + "/trials.csv")):
            key = (r["driver"] or r["driver_model"], r["strategy"], float(r["c_true"]))
            if key not in groups:
                groups[key] = []
                order.append(key)
            groups[key].append(r)
    print("| driver | strategy | c | n | gave way % [95 % CI] | median max speed loss, m/s "
          "| of those that gave way | ego changed lanes % | median lane-change time, s |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for key in sorted(order, key=lambda k: (k[0], order.index(k))):
        rows = groups[key]
        n = len(rows)
        gave = [r for r in rows if r["gave_way"] == "true"]
        lo, hi = wilson(len(gave), n)
        losses = [float(r["speed_loss"]) for r in rows if r["speed_loss"]]
        gave_losses = [float(r["speed_loss"]) for r in gave if r["speed_loss"]]
        lc = [float(r["lane_change_time"]) for r in rows if r["lane_change_time"]]
        print(
            f"| {key[0]} | {key[1]} | {key[2]:g} | {n} | {100 * len(gave) / n:.1f} "
            f"[{100 * lo:.1f}, {100 * hi:.1f}] | "
            f"{statistics.median(losses) if losses else float('nan'):.2f} | "
            f"{statistics.median(gave_losses) if gave_losses else float('nan'):.2f} | "
            f"{100 * len(lc) / n:.1f} | {statistics.median(lc) if lc else float('nan'):.2f} |"
        )


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
