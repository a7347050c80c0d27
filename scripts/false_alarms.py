#!/usr/bin/env python3
"""Where an estimator's false alarms come from, from an experiment's trials.csv and
estimates.csv: per strategy, the crossings of the posterior mean over the midpoint 0.5 away
from T's c before any switch (the false alarms `mergeplan estimation` counts, for trials
whose c is 0 or 1), split by T's c, how many came from an estimate that had been more than
0.2 from the midpoint on T's side before, the median excursion past the midpoint at the
crossing, and the times of the crossings (deciles).

    python3 scripts/false_alarms.py runs/none-2026 [learned learned_switching]
"""
import csv
import statistics
import sys
from collections import Counter, defaultdict


def main():
    d = sys.argv[1]
    strategies = sys.argv[2:] or ["learned", "learned_switching"]
    with open(f"{d}/trials.csv", newline="") as f:
        records = {(r["strategy"], r["trial_id"]): r for r in csv.DictReader(f)}
    traces = defaultdict(list)
    with open(f"{d}/estimates.csv", newline="") as f:
        for r in csv.DictReader(f):
            traces[(r["strategy"], r["trial_id"])].append((float(r["time"]), float(r["mean"])))
    for strategy in strategies:
        by_c, settled, excursions, times = Counter(), Counter(), [], []
        for key, points in traces.items():
            if key[0] != strategy or key not in records:
                continue
            rec = records[key]
            c = float(rec["c_true"])
            switch = float(rec["switch_time"]) if rec.get("switch_time") else float("inf")
            last, furthest = 0, 0.0
            for t, m in sorted(points):
                if t >= switch:
                    break
                side = 0 if m == 0.5 else (1 if (m > 0.5) == (c > 0.5) else -1)
                if side == -1 and last == 1:
                    by_c[c] += 1
                    settled[furthest > 0.2] += 1
                    excursions.append(abs(m - 0.5))
                    times.append(t)
                if side:
                    last = side
                if side == 1:
                    furthest = max(furthest, abs(m - 0.5))
        n = sum(by_c.values())
        print(f"{strategy}: {n} crossings; by c {dict(sorted(by_c.items()))}; "
              f"after the estimate had been > 0.2 from the midpoint: {settled[True]}")
        if n:
            deciles = sorted(times)[:: max(1, n // 10)]
            print(f"  median excursion {statistics.median(excursions):.4f}; "
                  f"times (s, every tenth): {[round(t, 2) for t in deciles]}")


if __name__ == "__main__":
    main()
