#!/usr/bin/env python3
"""The danger of the merges of one or more experiment directories, per strategy and true c:
hard brakes (a main-lane driver braking at b_hard or harder because of the ego), close
approaches (the paper's indicator), collisions and failed merges, each with its Wilson 95 %
interval; the median minimum TTC and the fraction of trials below 1.5 s; the mean time to
merge and of the lane change with normal 95 % intervals. Then the checks of a learned
strategy against the oracle and fixed0 of the first directory: no collision; its fraction of
min TTC below 1.5 s against the oracle's and its hard-brake rate against fixed0's, each as a
difference with Newcombe's hybrid score 95 % interval (the two samples taken as
independent).

    scripts/danger_table.py DIR [DIR ...]

A strategy that appears in several directories is labelled with its directory's name after
the first (e.g. the joint estimator's `learned` run beside the five strategies):

    scripts/danger_table.py runs/sumo-idm runs/sumo-idm-joint
"""
import csv
import math
import os
import statistics
import sys

from ground_truth import newcombe, wilson  # the scripts' intervals (same directory)

Z = 1.959963984540054
CRITICAL_TTC = 1.5


def rate(k, n):
    if k is None:
        return "–"
    lo, hi = wilson(k, n)
    return f"{k} ({100 * k / n:.1f} [{100 * lo:.1f}, {100 * hi:.1f}])"


def mean_ci(xs):
    if len(xs) < 2:
        return "–"
    m = statistics.mean(xs)
    h = Z * statistics.stdev(xs) / math.sqrt(len(xs))
    return f"{m:.2f} [{m - h:.2f}, {m + h:.2f}]"


def load(dirs):
    groups = {}  # (label, c) -> rows
    order = []
    seen = set()
    for d in dirs:
        with open(os.path.join(d, "trials.csv")) as f:
            rows = list(csv.DictReader(f))
        rank = ["learned", "fixed0", "fixed1", "oracle", "sidm", "oracle_full"]
        names = sorted(
            {r["strategy"] for r in rows},
            key=lambda s: (rank.index(s) if s in rank else 1.5, s),
        )
        for s in names:
            label = s if s not in seen else f"{s} ({os.path.basename(os.path.normpath(d))})"
            seen.add(s)
            order.append(label)
            for r in rows:
                if r["strategy"] == s:
                    groups.setdefault((label, r["c_true"]), []).append(r)
    return groups, order


def counts(rows):
    n = len(rows)
    flag = lambda col: sum(r.get(col) == "true" for r in rows)
    ttc = [float(r["min_ttc"]) for r in rows]
    # Files written before the close-approach column: their hard_brake was the distance
    # indicator, and neither decelerations nor failed merges were measured.
    old = "close_approach" not in rows[0]
    return {
        "n": n,
        "hard": None if old else flag("hard_brake"),
        "close": flag("hard_brake" if old else "close_approach"),
        "coll": flag("collision"),
        "failed": None if old else flag("failed_merge"),
        "critical": sum(t < CRITICAL_TTC for t in ttc),
        "ttc_median": statistics.median(ttc),
        "ttm": [float(r["time_to_merge"]) for r in rows if r["time_to_merge"]],
        "lc": [float(r["lane_change_time"]) for r in rows if r.get("lane_change_time")],
    }


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    groups, order = load(sys.argv[1:])
    cs = sorted({c for _, c in groups}, key=float, reverse=True)
    print(
        "| strategy | c_T | n | hard brakes | close approaches | collisions | failed merges "
        "| min TTC median (s) | TTC < 1.5 s | time to merge (s) | lane change (s) |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    stats = {}
    for label in order:
        for c in cs:
            rows = groups.get((label, c))
            if not rows:
                continue
            k = counts(rows)
            stats[(label, c)] = k
            n = k["n"]
            med = "∞" if math.isinf(k["ttc_median"]) else f"{k['ttc_median']:.2f}"
            print(
                f"| {label} | {float(c):.1f} | {n} | {rate(k['hard'], n)} | "
                f"{rate(k['close'], n)} | {rate(k['coll'], n)} | {rate(k['failed'], n)} | "
                f"{med} | {rate(k['critical'], n)} | {mean_ci(k['ttm'])} | {mean_ci(k['lc'])} |"
            )
    print()
    for label in order:
        if not label.startswith("learned"):
            continue
        for c in cs:
            me, o, f0 = (stats.get((x, c)) for x in (label, "oracle", "fixed0"))
            if not me:
                continue
            lines = [f"{label} at c_T = {float(c):.1f}: collisions {me['coll']}/{me['n']}"]
            if o:
                lo, hi = newcombe(me["critical"], me["n"], o["critical"], o["n"])
                d = me["critical"] / me["n"] - o["critical"] / o["n"]
                lines.append(
                    f"TTC < 1.5 s minus oracle's {100 * d:+.1f} points "
                    f"[{100 * lo:+.1f}, {100 * hi:+.1f}]"
                )
            if f0 and me["hard"] is not None and f0["hard"] is not None:
                lo, hi = newcombe(me["hard"], me["n"], f0["hard"], f0["n"])
                d = me["hard"] / me["n"] - f0["hard"] / f0["n"]
                lines.append(
                    f"hard brakes minus fixed0's {100 * d:+.1f} points "
                    f"[{100 * lo:+.1f}, {100 * hi:+.1f}]"
                )
            print("- " + "; ".join(lines))


if __name__ == "__main__":
    main()
