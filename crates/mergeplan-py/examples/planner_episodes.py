#!/usr/bin/env python3
"""The planner driving the gymnasium environment: 50 episodes, the hard-brake rate with its
95 % interval.

    python crates/mergeplan-py/examples/planner_episodes.py [--episodes 50] [--strategy learned]
                                                            [--set planner.max_queries=300 ...]

Episode k is the trial of ``mergeplan run --strategy S --c C --seed k`` (the true c of the
trailing driver alternates 1, 0, 1, ...): the environment builds its world, the planner is
seeded as that trial's agent, and the commands it returns drive the environment. A "hard
brake" is the paper's indicator: the trailing car braked harder than
``world.hard_brake_decel`` at some point of the episode (``info["hard_brake"]``).
"""

from __future__ import annotations

import argparse
import math
import statistics

import numpy as np

import mergeplan


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson's 95 % score interval of a rate k / n."""
    p = k / n
    d = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / d
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, mid - half), min(1.0, mid + half)


def episode(env: mergeplan.MergeEnv, planner: mergeplan.Planner, seed: int, c: float) -> dict:
    obs, info = env.reset(seed=seed, options={"c": c})
    plan_ms = []
    while True:
        d = planner.act(obs)
        if d["planned"]:
            plan_ms.append(d["plan_ms"])
        if math.isnan(d["jerk"]):
            # The planner's own episode is over: it commands an acceleration to the end.
            obs, _, terminated, truncated, info = env.step_accel(d["accel"])
        else:
            obs, _, terminated, truncated, info = env.step(np.array([d["jerk"]]))
        if terminated or truncated:
            return {**info, "plan_ms": plan_ms, "c_estimate": d["c_mean"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--strategy", default="learned")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a configuration setting, as the command's --set")
    args = ap.parse_args()
    if args.episodes < 1:
        ap.error(f"--episodes {args.episodes}: expected 1 or more")

    config = mergeplan.Config(set=args.set)
    env = mergeplan.MergeEnv(config, continuous=True)
    results = []
    for k in range(args.episodes):
        c = 1.0 if k % 2 == 0 else 0.0
        planner = mergeplan.Planner(config, strategy=args.strategy, seed=k)
        results.append(episode(env, planner, seed=k, c=c))

    n = len(results)
    print(f"{args.strategy}: {n} episodes (true c alternating 1, 0), configuration defaults"
          + (f" with {', '.join(args.set)}" if args.set else ""))
    for name in ("hard_brake", "close_approach", "collision"):
        k = sum(bool(r[name]) for r in results)
        lo, hi = wilson(k, n)
        print(f"  {name.replace('_', ' ')}: {k}/{n} = {k / n:.1%}, 95 % interval [{lo:.1%}, {hi:.1%}] (Wilson)")
    merged = [r["time_to_merge"] for r in results if r["time_to_merge"] is not None]
    if merged:
        m = statistics.fmean(merged)
        se = statistics.stdev(merged) / math.sqrt(len(merged)) if len(merged) > 1 else float("nan")
        print(f"  time to merge: mean {m:.2f} s, 95 % interval [{m - 1.96 * se:.2f}, {m + 1.96 * se:.2f}] s"
              f" ({len(merged)} merged)")
    ends = [r["termination"] for r in results]
    print("  endings: " + ", ".join(f"{e} {ends.count(e)}" for e in sorted(set(ends))))
    steps = [ms for r in results for ms in r["plan_ms"]]
    if steps:
        print(f"  planning: {len(steps)} calls, median {statistics.median(steps):.2f} ms per call")


if __name__ == "__main__":
    main()
