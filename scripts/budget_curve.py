#!/usr/bin/env python3
"""Quality of the merge planner against its planning budget.

Runs `mergeplan experiment` once per budget (query budgets `qN`: N tree queries per planner
step; wall-clock budgets `tMS`: MS milliseconds per step, no query limit) for the chosen
strategies, then writes, from the runs' trials.csv:

- OUT/curve.md: per budget, strategy and true c: hard-brake rate (Wilson 95 % interval), mean
  time to merge and mean discounted return (each +- 1.96 standard errors), and the tree
  queries per step actually run (what a wall-clock budget bought);
- OUT/curve.svg: the same three quantities against queries per step (log axis); query
  budgets solid, wall-clock budgets as open markers.

Runs that are complete are reused (delete a budget's directory to redo it); an unfinished one
is resumed. Wall-clock budgets depend on the machine and its load: note both with the figures.

Usage:
  scripts/budget_curve.py --bin target/release/mergeplan --out runs/budget \\
      [--trials 100] [--budgets q100,q300,q1000,q3000,q10000,t2,t5,t20] \\
      [--strategies learned,oracle] [--threads 2]
"""
import argparse
import csv
import json
import math
import os
import re
import subprocess
import sys


def wilson(k, n, z=1.959963984540054):
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    d = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / d
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, centre - half), min(1.0, centre + half))


def mean_ci(xs):
    n = len(xs)
    if n == 0:
        return (float("nan"), float("nan"))
    m = sum(xs) / n
    if n < 2:
        return (m, float("nan"))
    var = sum((x - m) ** 2 for x in xs) / (n - 1)
    return (m, 1.959963984540054 * math.sqrt(var / n))


def config_text(default_toml, budget, strategies, trials):
    """The default configuration with [planner]'s budget and [experiment]'s strategies and
    trials replaced (line by line within their sections, so comments stay)."""
    kind, value = budget[0], float(budget[1:])
    queries = int(value) if kind == "q" else 0
    time_ms = value if kind == "t" else 0.0
    out, section, skipping = [], None, False
    for line in default_toml.splitlines():
        if skipping:
            # The rest of a replaced multi-line array.
            skipping = "]" not in line
            continue
        m = re.match(r"^\[([^\]]+)\]\s*$", line)
        if m:
            section = m.group(1)
        key = line.split("=")[0].strip() if "=" in line and not line.lstrip().startswith("#") else None
        if section == "planner" and key == "max_queries":
            line = f"max_queries = {queries}"
        elif section == "planner" and key == "max_time_ms":
            line = f"max_time_ms = {time_ms}"
        elif section == "experiment" and key == "strategies":
            skipping = "]" not in line
            line = "strategies = [" + ", ".join(f'"{s}"' for s in strategies) + "]"
        elif section == "experiment" and key == "trials":
            line = f"trials = {trials}"
        out.append(line)
    text = "\n".join(out) + "\n"
    for want in (f"max_queries = {queries}", f"max_time_ms = {time_ms}", "strategies = [", f"trials = {trials}"):
        if want not in text:
            sys.exit(f"budget_curve: could not set '{want}' in the default configuration")
    return text


def run_budget(args, default_toml, budget):
    d = os.path.join(args.out, budget)
    os.makedirs(d, exist_ok=True)
    cfg = os.path.join(d, "budget.toml")
    with open(cfg, "w") as f:
        f.write(config_text(default_toml, budget, args.strategies, args.trials))
    summary = os.path.join(d, "run", "summary.json")
    if os.path.exists(summary) and json.load(open(summary))["trials_missing"] == 0:
        return os.path.join(d, "run")
    cmd = [args.bin, "experiment", "--config", cfg, "--out", os.path.join(d, "run"),
           "--no-progress", "--no-plots"]
    if args.threads:
        cmd += ["--threads", str(args.threads)]
    if os.path.exists(os.path.join(d, "run", "trials.csv")):
        cmd.append("--resume")
    print("budget_curve:", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return os.path.join(d, "run")


def cells(run_dir, budget):
    rows = list(csv.DictReader(open(os.path.join(run_dir, "trials.csv"))))
    groups = {}
    for r in rows:
        groups.setdefault((r["strategy"], float(r["c_true"])), []).append(r)
    out = []
    for (strategy, c), rs in sorted(groups.items()):
        n = len(rs)
        k = sum(r["hard_brake"] == "true" for r in rs)
        ttm = [float(r["time_to_merge"]) for r in rs if r["time_to_merge"] not in ("", "null")]
        ret = [float(r["discounted_return"]) for r in rs]
        q = [float(r["iterations_mean"]) for r in rs]
        out.append({
            "budget": budget, "strategy": strategy, "c": c, "n": n, "hard_brakes": k,
            "rate": k / n, "rate_ci": wilson(k, n), "ttm": mean_ci(ttm), "ttm_n": len(ttm),
            "ret": mean_ci(ret), "queries": sum(q) / n,
        })
    return out


def markdown(all_cells):
    lines = [
        "| budget | strategy | c | n | hard brake % [95 % CI] | time to merge s (mean +- 1.96 se) | return (mean +- 1.96 se) | queries per step |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for x in all_cells:
        lo, hi = x["rate_ci"]
        lines.append(
            f"| {x['budget']} | {x['strategy']} | {x['c']:g} | {x['n']} | "
            f"{100 * x['rate']:.1f} [{100 * lo:.1f}, {100 * hi:.1f}] | "
            f"{x['ttm'][0]:.2f} +- {x['ttm'][1]:.2f} | {x['ret'][0]:.2f} +- {x['ret'][1]:.2f} | "
            f"{x['queries']:.0f} |"
        )
    return "\n".join(lines) + "\n"


COLOURS = {("learned", 0.0): "#d62728", ("learned", 1.0): "#1f77b4",
           ("oracle", 0.0): "#ff9896", ("oracle", 1.0): "#aec7e8"}


def svg(all_cells):
    """Three panels side by side: hard-brake rate, time to merge, return, each against
    queries per step on a log axis, one line per (strategy, c), 95 % intervals as bars."""
    panels = [("hard-brake rate (%)", lambda x: (100 * x["rate"], 100 * x["rate_ci"][0], 100 * x["rate_ci"][1])),
              ("time to merge (s)", lambda x: (x["ttm"][0], x["ttm"][0] - x["ttm"][1], x["ttm"][0] + x["ttm"][1])),
              ("discounted return", lambda x: (x["ret"][0], x["ret"][0] - x["ret"][1], x["ret"][0] + x["ret"][1]))]
    W, H, pad_l, pad_b, pad_t, gap = 330, 280, 55, 45, 30, 25
    total_w = 3 * (W + gap) + 120
    qs = [x["queries"] for x in all_cells if x["queries"] > 0]
    lx0, lx1 = math.log10(min(qs)) - 0.1, math.log10(max(qs)) + 0.1
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{total_w}" height="{H + pad_t + pad_b}" '
             'font-family="sans-serif" font-size="11">',
             f'<rect width="{total_w}" height="{H + pad_t + pad_b}" fill="white"/>']
    for p, (title, get) in enumerate(panels):
        ox = p * (W + gap) + pad_l
        vals = [v for x in all_cells for v in get(x) if not math.isnan(v)]
        y0, y1 = min(vals), max(vals)
        if y1 - y0 < 1e-9:
            y0, y1 = y0 - 1, y1 + 1
        y0, y1 = y0 - 0.05 * (y1 - y0), y1 + 0.05 * (y1 - y0)
        w, h = W - pad_l + 20, H
        X = lambda q: ox + (math.log10(q) - lx0) / (lx1 - lx0) * w
        Y = lambda v: pad_t + h - (v - y0) / (y1 - y0) * h
        parts.append(f'<rect x="{ox}" y="{pad_t}" width="{w}" height="{h}" fill="none" stroke="black"/>')
        parts.append(f'<text x="{ox + w / 2}" y="{pad_t - 10}" text-anchor="middle">{title}</text>')
        parts.append(f'<text x="{ox + w / 2}" y="{pad_t + h + 35}" text-anchor="middle">tree queries per step</text>')
        for e in range(int(math.ceil(lx0)), int(math.floor(lx1)) + 1):
            parts.append(f'<line x1="{X(10 ** e)}" y1="{pad_t + h}" x2="{X(10 ** e)}" y2="{pad_t + h + 5}" stroke="black"/>')
            parts.append(f'<text x="{X(10 ** e)}" y="{pad_t + h + 17}" text-anchor="middle">{10 ** e}</text>')
        for i in range(5):
            v = y0 + (y1 - y0) * i / 4
            parts.append(f'<text x="{ox - 5}" y="{Y(v) + 4}" text-anchor="end">{v:.3g}</text>')
            parts.append(f'<line x1="{ox}" y1="{Y(v)}" x2="{ox + w}" y2="{Y(v)}" stroke="#ddd"/>')
        for key, colour in COLOURS.items():
            pts = [x for x in all_cells if (x["strategy"], x["c"]) == key]
            if not pts:
                continue
            for kind, fill in (("q", colour), ("t", "white")):
                line = sorted((x for x in pts if x["budget"].startswith(kind)), key=lambda x: x["queries"])
                coords = [(X(x["queries"]), get(x)) for x in line if x["queries"] > 0]
                if kind == "q" and len(coords) > 1:
                    d = " ".join(f"{cx:.1f},{Y(v[0]):.1f}" for cx, v in coords)
                    parts.append(f'<polyline points="{d}" fill="none" stroke="{colour}" stroke-width="1.5"/>')
                for cx, (v, lo, hi) in coords:
                    if not (math.isnan(lo) or math.isnan(hi)):
                        parts.append(f'<line x1="{cx:.1f}" y1="{Y(lo):.1f}" x2="{cx:.1f}" y2="{Y(hi):.1f}" stroke="{colour}"/>')
                    parts.append(f'<circle cx="{cx:.1f}" cy="{Y(v):.1f}" r="3" fill="{fill}" stroke="{colour}"/>')
    lx = 3 * (W + gap) - 10
    for i, ((s, c), colour) in enumerate(COLOURS.items()):
        parts.append(f'<line x1="{lx}" y1="{pad_t + 15 * i + 10}" x2="{lx + 20}" y2="{pad_t + 15 * i + 10}" stroke="{colour}" stroke-width="2"/>')
        parts.append(f'<text x="{lx + 25}" y="{pad_t + 15 * i + 14}">{s}, c = {c:g}</text>')
    parts.append(f'<text x="{lx}" y="{pad_t + 80}">filled: query budget</text>')
    parts.append(f'<text x="{lx}" y="{pad_t + 95}">open: time budget</text>')
    parts.append("</svg>")
    return "\n".join(parts) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--budgets", default="q100,q300,q1000,q3000,q10000,t2,t5,t20")
    ap.add_argument("--strategies", default="learned,oracle")
    ap.add_argument("--threads", type=int)
    args = ap.parse_args()
    args.strategies = args.strategies.split(",")
    budgets = args.budgets.split(",")
    for b in budgets:
        if not re.fullmatch(r"[qt]\d+(\.\d+)?", b):
            sys.exit(f"budget_curve: budget '{b}' is neither qN (queries) nor tMS (milliseconds)")
    default_toml = subprocess.run([args.bin, "config"], check=True, capture_output=True, text=True).stdout
    all_cells = []
    for b in budgets:
        all_cells += cells(run_budget(args, default_toml, b), b)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "curve.md"), "w") as f:
        f.write(markdown(all_cells))
    with open(os.path.join(args.out, "curve.svg"), "w") as f:
        f.write(svg(all_cells))
    with open(os.path.join(args.out, "curve.json"), "w") as f:
        json.dump(all_cells, f, indent=1)
    sys.stdout.write(markdown(all_cells))


if __name__ == "__main__":
    main()
