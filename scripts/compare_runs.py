#!/usr/bin/env python3
"""Compare two experiment directories: trials.csv sorted by (strategy, trial_id) without the
planning-time columns, and summary.json without wall_seconds and the planning-time fields
(wall-clock measurements differ between executions). Exits 1 if they differ."""
import csv
import json
import sys

TIMING_COLUMNS = ("plan_ms_median", "plan_ms_max")


def rows(d):
    r = list(csv.DictReader(open(d + "/trials.csv")))
    for x in r:
        for k in TIMING_COLUMNS:
            x.pop(k)
    return sorted(r, key=lambda x: (x["strategy"], int(x["trial_id"])))


def summary(d):
    s = json.load(open(d + "/summary.json"))
    s.pop("wall_seconds")
    for g in s["strategies"]:
        g.pop("plan_ms_median")
        g.pop("plan_ms_p99")
    return s


a, b = sys.argv[1], sys.argv[2]
same_rows, same_summary = rows(a) == rows(b), summary(a) == summary(b)
print(f"{a} vs {b}: trials.csv equal: {same_rows} ({len(rows(a))} rows); summary.json equal: {same_summary}")
sys.exit(0 if same_rows and same_summary else 1)
