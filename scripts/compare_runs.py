#!/usr/bin/env python3
"""Compare two experiment directories: trials.csv sorted by (strategy, trial_id) without the
planning-time columns, and summary.json without wall_seconds and the planning-time fields
(wall-clock measurements differ between executions). Exits 1 if they differ, naming the
columns and keys that do.

    scripts/compare_runs.py DIR_A DIR_B [--ignore NAME[,NAME...]]...

--ignore drops the named columns of trials.csv and the named keys of summary.json (at its
top level and in each per-strategy entry) before comparing: a change that alters one metric
can show that every other result stayed identical, e.g.

    scripts/compare_runs.py runs/before runs/after --ignore min_ttc,min_ttc_projected_all
"""
import argparse
import csv
import json
import sys

TIMING_COLUMNS = ("plan_ms_median", "plan_ms_max")
TIMING_KEYS = ("plan_ms_median", "plan_ms_p99")


def rows(d, ignore):
    r = list(csv.DictReader(open(d + "/trials.csv")))
    for x in r:
        for k in TIMING_COLUMNS + tuple(ignore):
            x.pop(k, None)
    return sorted(r, key=lambda x: (x["strategy"], int(x["trial_id"])))


def summary(d, ignore):
    s = json.load(open(d + "/summary.json"))
    s.pop("wall_seconds")
    for k in ignore:
        s.pop(k, None)
    for g in s["strategies"]:
        for k in TIMING_KEYS + tuple(ignore):
            g.pop(k, None)
    return s


def differing_keys(a, b):
    """Names of the columns (or keys) where two lists of dicts differ."""
    keys = set()
    for x, y in zip(a, b):
        for k in set(x) | set(y):
            if x.get(k) != y.get(k):
                keys.add(k)
    return sorted(keys)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("a")
    p.add_argument("b")
    p.add_argument("--ignore", action="append", default=[],
                   help="comma-separated columns of trials.csv / keys of summary.json to leave out")
    args = p.parse_args()
    ignore = [k for arg in args.ignore for k in arg.split(",") if k]
    ra, rb = rows(args.a, ignore), rows(args.b, ignore)
    sa, sb = summary(args.a, ignore), summary(args.b, ignore)
    same_rows, same_summary = ra == rb, sa == sb
    note = f" (ignoring {', '.join(ignore)})" if ignore else ""
    print(f"{args.a} vs {args.b}{note}: trials.csv equal: {same_rows} ({len(ra)} rows); "
          f"summary.json equal: {same_summary}")
    if len(ra) != len(rb):
        print(f"  trials.csv has {len(ra)} vs {len(rb)} rows")
    elif not same_rows:
        print(f"  trials.csv differs in columns: {', '.join(differing_keys(ra, rb))}")
    if not same_summary:
        top = differing_keys([{k: v for k, v in sa.items() if k != 'strategies'}],
                             [{k: v for k, v in sb.items() if k != 'strategies'}])
        groups = differing_keys(sa["strategies"], sb["strategies"])
        print(f"  summary.json differs at top-level keys: {', '.join(top) or '-'}; "
              f"per-strategy keys: {', '.join(groups) or '-'}")
    sys.exit(0 if same_rows and same_summary else 1)


if __name__ == "__main__":
    main()
