#!/usr/bin/env python3
"""Environment steps per second of mergeplan's gymnasium env next to highway-env's merge,
and the planner's latency from Python next to the `mergeplan` command's.

    python3 scripts/bench_python.py [--seconds S] [--repeats N] [--quick] [--json PATH]
                                    [--set KEY=VALUE ...]

What one step is
  * mergeplan (MergeEnv, MergeVectorEnv): one planner step of `world.planner_dt` (0.2 s by
    default), in which the Rust world runs its own internal ticks. The world holds the ego,
    the trailing car and the lead car (2 other vehicles).
  * highway-env merge-v0: one policy decision (`policy_frequency`, 1 Hz by default), which
    runs simulation_frequency / policy_frequency = 15 simulation ticks of 1/15 s. Its road
    holds the ego and 4 other vehicles (3 on the highway, 1 on the ramp).
So a step covers 0.2 s in ours and 1 s in theirs; the table gives both decisions/s (step
calls per second) and simulated seconds per wall second, each with the ratio
ours / highway-env merge-v0. Simulated time is read from each env's own clock (ours
`info["time"]`, highway-env `env.time`), so the shorter last step of an episode counts as
what it is; for the vector env it is num_envs * planner_dt per call, less the slots that
gymnasium's next-step autoreset spends on a reset.

How the envs are driven
  Random actions, drawn before timing from the seeded action space and cycled (our step
  takes a few microseconds, so drawing inside the loop would time `sample()` instead).
  Episodes reset when terminated or truncated, inside the timed loop, in every env. No
  rendering. highway-env's envs are built from its classes directly (merge-v0's entry
  point, default configuration, render_mode=None), as ours is, so no gymnasium wrapper is
  timed on either side. (highway-env marks merge-v0 as out of date in favour of merge-v1,
  which only changes how neighbours are looked up; merge-v0 is what is measured here.)

The 20-car variant of highway-env's merge
  merge-v0 always places 3 highway cars and 1 ramp car. `Merge20Env` subclasses its
  MergeEnv and, after its own `_make_vehicles`, adds 16 more IDM cars (the configured
  `other_vehicles_type`) on the two highway lanes, 8 per lane, evenly spaced along the
  460 m main road (lane 0 from 20 m, lane 1 staggered half a gap ahead), each nudged
  forward in 5 m steps until it is 15 m clear of every car already in its lane, with the
  same +-1 m/s speed jitter around 30 m/s as merge-v0's own cars. That makes 20 other
  vehicles, and changes nothing else (road, ego, rewards, observation, termination), so
  the row shows what traffic alone costs highway-env: every vehicle looks up its
  neighbours at each of the 15 ticks.

The planner
  `mergeplan.Planner(config, strategy="learned", seed=s).act(obs)` on the observations of
  MergeEnv episodes (continuous env, seeds 1.., c = 1), stepping the env with the planned
  jerk, or with `step_accel(accel)` once the planner's own episode is over (jerk NaN), as
  the command's agent does; fed the same seed, it plans the trial of
  `mergeplan run --strategy learned --c 1 --seed s` (checked: the same jerks). Each `act`
  is timed around with perf_counter; `plan_ms` is timed inside Rust around the tree search
  alone, so wall_ms - plan_ms is the binding's cost plus, for learned, the particle
  filter's update on the observation. The same is run with strategy fixed1 (a known c, no
  filter), whose wall_ms - plan_ms is the binding's cost alone. The command's `plan_ms`
  comes from its trace.csv (binary: $MERGEPLAN_BIN, else target/release/mergeplan). Both
  sides use the default configuration plus any --set.
"""

from __future__ import annotations

import argparse
import csv
import importlib.metadata
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gymnasium
import numpy as np

import mergeplan

ROOT = Path(__file__).resolve().parent.parent
ACTION_BLOCK = 4096
VECTOR_SIZES = (1, 16, 256)


def version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def single_runner(env, clock, seed: int):
    """A function running `env` for some wall seconds; it keeps the env's state between
    calls, so repeats continue one long stream of episodes."""
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(ACTION_BLOCK)]
    env.reset(seed=seed)
    state = {"i": 0, "t": clock(env, {})}

    def run(seconds: float) -> tuple[int, float, float, int]:
        i, t_prev, sim, episodes = state["i"], state["t"], 0.0, 0
        start = time.perf_counter()
        deadline = start + seconds
        while True:
            _, _, terminated, truncated, info = env.step(actions[i % ACTION_BLOCK])
            i += 1
            t_now = clock(env, info)
            sim += t_now - t_prev
            t_prev = t_now
            if terminated or truncated:
                episodes += 1
                env.reset()
                t_prev = clock(env, {})
            if time.perf_counter() >= deadline:
                break
        wall = time.perf_counter() - start
        decisions = i - state["i"]
        state["i"], state["t"] = i, t_prev
        return decisions, sim, wall, episodes

    return run


def vector_runner(venv, num_envs: int, dt: float, seed: int):
    venv.action_space.seed(seed)
    batches = [venv.action_space.sample() for _ in range(64)]
    venv.reset(seed=seed)
    state = {"calls": 0, "pending": 0}

    def run(seconds: float) -> tuple[int, float, float, int]:
        calls, pending, resets, ended = state["calls"], state["pending"], 0, 0
        start = time.perf_counter()
        deadline = start + seconds
        while True:
            _, _, terminated, truncated, _ = venv.step(batches[calls % 64])
            calls += 1
            # Next-step autoreset: the slots that ended last call only reset in this one.
            resets += pending
            pending = int(np.count_nonzero(terminated | truncated))
            ended += pending
            if time.perf_counter() >= deadline:
                break
        wall = time.perf_counter() - start
        decisions = (calls - state["calls"]) * num_envs
        state["calls"], state["pending"] = calls, pending
        return decisions, (decisions - resets) * dt, wall, ended

    return run


def make_merge20():
    from highway_env import utils
    from highway_env.envs.merge_env import MergeEnv

    class Merge20Env(MergeEnv):
        OTHERS = 20
        ROAD_END = 460.0  # sum of merge-v0's section lengths (150, 80, 80, 150)
        MAIN = (("a", "b"), ("b", "c"), ("c", "d"))  # the ramp is j-k-b, then b-c lane 2

        def _make_vehicles(self) -> None:
            super()._make_vehicles()
            road = self.road
            kind = utils.class_from_path(self.config["other_vehicles_type"])
            extra = self.OTHERS - (len(road.vehicles) - 1)
            per_lane = extra // 2
            gap = (self.ROAD_END - 20.0) / per_lane
            for k in range(extra):
                lane_id = k % 2
                x = 20.0 + (k // 2) * gap + lane_id * gap / 2
                taken = [v.position[0] for v in road.vehicles
                         if v.lane_index[:2] in self.MAIN and v.lane_index[2] == lane_id]
                while any(abs(x - p) < 15.0 for p in taken):
                    x += 5.0
                segment = ("a", "b") if x < 230 else ("b", "c") if x < 310 else ("c", "d")
                lane = road.network.get_lane((*segment, lane_id))
                position = lane.position(x - lane.start[0], 0.0)
                speed = 30.0 + self.np_random.uniform(-1.0, 1.0)
                road.vehicles.append(kind(road, position, speed=speed))

    return Merge20Env


def measure(run, seconds: float, repeats: int) -> dict:
    run(min(seconds, 0.3))  # warm caches, first episodes and lazy imports out of the numbers
    samples = [run(seconds) for _ in range(repeats)]
    rates = [d / w for d, _, w, _ in samples]
    sims = [s / w for _, s, w, _ in samples]
    episodes = sum(e for *_, e in samples)
    return {"decisions_per_episode": sum(d for d, *_ in samples) / max(episodes, 1),
            "decisions_per_s": statistics.median(rates), "min": min(rates), "max": max(rates),
            "sim_s_per_wall_s": statistics.median(sims), "sim_min": min(sims), "sim_max": max(sims)}


def env_benchmarks(args) -> tuple[list[dict], list[str]]:
    rows, notes = [], []
    dt = mergeplan.Config(set=args.set).planner_dt
    env = mergeplan.MergeEnv(set=args.set)
    rows.append({"env": "mergeplan MergeEnv", "num_envs": 1,
                 **measure(single_runner(env, lambda env, info: info.get("time", 0.0), 0), args.seconds, args.repeats)})
    if hasattr(mergeplan, "MergeVectorEnv"):
        for n in VECTOR_SIZES:
            venv = mergeplan.MergeVectorEnv(n, set=args.set)
            rows.append({"env": "mergeplan MergeVectorEnv", "num_envs": n,
                         **measure(vector_runner(venv, n, dt, 0), args.seconds, args.repeats)})
            venv.close()
    else:
        notes.append("mergeplan.MergeVectorEnv: not in this build of mergeplan, skipped.")
    try:
        # pygame comes in with highway-env and wants a display unless told otherwise.
        os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
        from highway_env.envs.merge_env import MergeEnv as HighwayMerge
    except ImportError as err:
        notes.append(f"highway-env: not importable ({err}); its rows are skipped.")
        return rows, notes
    for name, cls in (("highway-env merge-v0", HighwayMerge),
                      ("highway-env merge, 20 cars", make_merge20())):
        env = cls(render_mode=None)
        env.reset(seed=0)
        others = len(env.road.vehicles) - 1
        rows.append({"env": name, "num_envs": 1, "other_vehicles": others,
                     **measure(single_runner(env, lambda env, info: env.time, 0), args.seconds, args.repeats)})
    return rows, notes


def planner_benchmark(args, strategy: str) -> dict:
    config = mergeplan.Config(set=args.set)
    walls, plans, overheads, jerks = [], [], [], {}
    for seed in args.seeds:
        env = mergeplan.MergeEnv(config, continuous=True)
        planner = mergeplan.Planner(config, strategy=strategy, seed=seed)
        obs, _ = env.reset(seed=seed, options={"c": 1.0})
        jerks[seed], done = [], False
        while not done:
            start = time.perf_counter()
            out = planner.act(obs)
            wall_ms = (time.perf_counter() - start) * 1e3
            walls.append(wall_ms)
            plans.append(out["plan_ms"])
            overheads.append(wall_ms - out["plan_ms"])
            jerks[seed].append(out["jerk"])
            if math.isnan(out["jerk"]):
                obs, _, terminated, truncated, _ = env.step_accel(out["accel"])
            else:
                obs, _, terminated, truncated, _ = env.step(np.array([out["jerk"]]))
            done = terminated or truncated
    result = {"strategy": strategy, "seeds": list(args.seeds), "calls": len(walls),
              "python": {"wall_ms": statistics.median(walls), "plan_ms": statistics.median(plans),
                         "overhead_ms": statistics.median(overheads)}}
    binary = Path(os.environ.get("MERGEPLAN_BIN", ROOT / "target" / "release" / "mergeplan"))
    if not binary.is_file():
        result["cli_note"] = f"{binary} not found (set MERGEPLAN_BIN): the command's side skipped."
        return result
    cli_plans, same = [], True
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds:
            out_dir = Path(tmp) / f"seed{seed}"
            cmd = [str(binary), "run", "--strategy", strategy, "--c", "1", "--seed", str(seed),
                   "--out", str(out_dir)]
            for setting in args.set:
                cmd += ["--set", setting]
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
            with open(out_dir / "trace.csv", newline="") as f:
                trace = list(csv.DictReader(f))
            cli_plans += [float(r["plan_ms"]) for r in trace]
            # Same trial on both sides, or the latencies compare different work.
            cli_jerks = [float(r["jerk"]) for r in trace]
            same = same and np.array_equal(cli_jerks, jerks[seed], equal_nan=True)
    result["cli"] = {"plan_ms": statistics.median(cli_plans), "steps": len(cli_plans),
                     "same_jerks_as_python": bool(same)}
    return result


def fmt(x: float) -> str:
    return f"{x:,.0f}" if x >= 100 else f"{x:.3g}"


def print_report(args, info: dict, rows: list[dict], notes: list[str], plans: list[dict]) -> None:
    print(" ".join(f"{k} {v};" for k, v in info.items()).rstrip(";"))
    print(f"{args.seconds:g} s per measurement, median of {args.repeats} repeats [min, max]\n")
    base = next((r for r in rows if r["env"] == "highway-env merge-v0"), None)
    print("| env | num_envs | decisions/s | simulated s per wall s "
          "| ratio to merge-v0 (decisions/s) | ratio to merge-v0 (sim s/wall s) "
          "| decisions per episode |")
    print("|---|---:|---|---|---:|---:|---:|")
    for r in rows:
        name = r["env"] + (f" ({r['other_vehicles']} other vehicles)" if "other_vehicles" in r else "")
        ratios = ("n/a", "n/a") if base is None else (
            fmt(r["decisions_per_s"] / base["decisions_per_s"]),
            fmt(r["sim_s_per_wall_s"] / base["sim_s_per_wall_s"]))
        print(f"| {name} | {r['num_envs']} | {fmt(r['decisions_per_s'])} "
              f"[{fmt(r['min'])}, {fmt(r['max'])}] | {fmt(r['sim_s_per_wall_s'])} "
              f"[{fmt(r['sim_min'])}, {fmt(r['sim_max'])}] | {ratios[0]} | {ratios[1]} "
              f"| {r['decisions_per_episode']:.1f} |")
    for note in notes:
        print(f"\nNote: {note}")
    print(f"\nPlanner, c = 1, seeds {plans[0]['seeds']}: medians per call, ms\n")
    print("| strategy | side | calls | wall_ms | plan_ms | wall_ms - plan_ms |")
    print("|---|---|---:|---:|---:|---:|")
    for plan in plans:
        py, name = plan["python"], plan["strategy"]
        print(f"| {name} | Python Planner.act | {plan['calls']} | {py['wall_ms']:.3f} "
              f"| {py['plan_ms']:.3f} | {py['overhead_ms'] * 1e3:.1f} us |")
        if "cli" in plan:
            cli = plan["cli"]
            print(f"| {name} | mergeplan run, trace.csv | {cli['steps']} | | {cli['plan_ms']:.3f} | |")
    if all("cli" in plan for plan in plans):
        same = ", ".join(f"{p['strategy']} {'yes' if p['cli']['same_jerks_as_python'] else 'NO'}"
                         for p in plans)
        print(f"\nSame jerks planned by Python and the command: {same}.")
    else:
        print(f"\nNote: {plans[0]['cli_note']}")
    print("\nplan_ms times the tree search only; learned's act also updates the particle filter\n"
          "on the observation, outside plan_ms. fixed1 has no filter, so its wall - plan is\n"
          "the binding's own cost (list to array, the call, the result dict).")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="wall seconds per repeat")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="smoke run, about 10 s in all")
    parser.add_argument("--json", type=Path, help="also write the numbers here")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="configuration setting for our envs, planner and command (repeatable)")
    args = parser.parse_args()
    if args.quick:
        args.seconds, args.repeats = min(args.seconds, 0.3), min(args.repeats, 3)
    args.seeds = range(1, 3 if args.quick else 6)

    info = {"python": platform.python_version(), "numpy": np.__version__,
            "gymnasium": gymnasium.__version__, "highway-env": version("highway-env"),
            "mergeplan": mergeplan.__version__, "cpus": os.cpu_count(),
            "load average (1 min) at start": f"{os.getloadavg()[0]:.2f}"}
    rows, notes = env_benchmarks(args)
    plans = [planner_benchmark(args, strategy) for strategy in ("learned", "fixed1")]
    # Others' builds on a 2-core machine move these numbers; say how busy it was.
    info["at end"] = f"{os.getloadavg()[0]:.2f}"
    print_report(args, info, rows, notes, plans)
    if args.json:
        args.json.write_text(json.dumps({"info": info, "seconds": args.seconds,
                                         "repeats": args.repeats, "envs": rows,
                                         "notes": notes, "planner": plans}, indent=2))


if __name__ == "__main__":
    sys.exit(main())
