#!/usr/bin/env python3
"""Two strategies of one experiment directory side by side, on the trials they share (the
same trial ids, hence the same worlds): per true c, both hard-brake rates with Wilson 95 %
intervals and Newcombe's hybrid score interval of their difference, and the paired
difference of the times to merge (mean, as a percentage of B's mean, normal 95 % interval)
over the trials where both merged; in a world with ground truth (SUMO) also the paired
difference of the lane-change times and, per strategy, how often T gave way and how many of
the hard brakes fell in trials where it did not.

    scripts/strategy_diff.py DIR A B

e.g. `scripts/strategy_diff.py runs/wide learned oracle_full` (docs/results/learning-the-driver.md).
"""
import csv
import math
import statistics
import sys

from ground_truth import newcombe, wilson  # the scripts' intervals (same directory)

Z = 1.959963984540054


def main():
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    path, a, b = sys.argv[1:]
    rows = list(csv.DictReader(open(f"{path}/trials.csv")))
    by = {}
    for r in rows:
        by.setdefault((r["strategy"], r["c_true"]), {})[r["trial_id"]] = r
    for c in sorted({r["c_true"] for r in rows}):
        ra, rb = by.get((a, c), {}), by.get((b, c), {})
        ids = sorted(set(ra) & set(rb), key=int)
        if not ids:
            continue
        n = len(ids)
        ka = sum(ra[i]["hard_brake"] == "true" for i in ids)
        kb = sum(rb[i]["hard_brake"] == "true" for i in ids)
        (la, ua), (lb, ub) = wilson(ka, n), wilson(kb, n)
        lo, hi = newcombe(ka, n, kb, n)
        print(
            f"c = {c}, n = {n}: hard brakes {a} {ka}/{n} = {100 * ka / n:.1f} % "
            f"[{100 * la:.1f}, {100 * ua:.1f}], {b} {kb}/{n} = {100 * kb / n:.1f} % "
            f"[{100 * lb:.1f}, {100 * ub:.1f}]; difference {100 * (ka - kb) / n:.1f} points, "
            f"Newcombe 95 % [{100 * lo:.1f}, {100 * hi:.1f}]"
        )
        for col, what in (("time_to_merge", "time to merge"), ("lane_change_time", "lane change")):
            both = [i for i in ids if ra[i].get(col) and rb[i].get(col)]
            if len(both) < 2:
                continue
            d = [float(ra[i][col]) - float(rb[i][col]) for i in both]
            mb = statistics.mean(float(rb[i][col]) for i in both)
            m, se = statistics.mean(d), statistics.stdev(d) / math.sqrt(len(d))
            print(
                f"  {what} {a} - {b}: {m:.3f} s ({100 * m / mb:.2f} % of {b}'s "
                f"{mb:.3f} s), 95 % [{m - Z * se:.3f}, {m + Z * se:.3f}] s, "
                f"[{100 * (m - Z * se) / mb:.2f}, {100 * (m + Z * se) / mb:.2f}] %, "
                f"n = {len(d)} paired"
            )
        for name, r in ((a, ra), (b, rb)):
            known = [i for i in ids if r[i].get("gave_way")]
            if known:
                gave = sum(r[i]["gave_way"] == "true" for i in known)
                hb = [i for i in known if r[i]["hard_brake"] == "true"]
                hb_not = sum(r[i]["gave_way"] == "false" for i in hb)
                print(
                    f"  {name}: T gave way in {gave}/{len(known)}; {hb_not} of its "
                    f"{len(hb)} hard brakes in trials where T did not"
                )


if __name__ == "__main__":
    main()
