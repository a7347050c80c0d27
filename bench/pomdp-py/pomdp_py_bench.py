#!/usr/bin/env python3
"""pomdp-py 1.3.5.1's POMCP on its own Tiger and RockSample(7,8) models.

The external reference for the Rust toolkit's POMCP (`pomdp-bench --rules pomdp-py`):
the same problems under the same rules, planned with a fixed number of simulations per
real step, so that mean discounted returns can be compared within their standard errors
and the simulation rates give the speed ratio. bench/pomdp-py/README.md lists the rules.

For every (problem, simulations per step) configuration the script plays N episodes.
Episode i reseeds Python's `random` module with seed + i (pomdp-py's planners and
these models draw from nothing else), so a configuration's returns are reproducible.
It reports the mean discounted return with its standard error, the search rate
(simulations over the planner's own search time, one thread), the rate including the
belief updates, deprivation events, and per-problem counts (Tiger: listens; RockSample:
steps, exits, rocks sampled), plus exact reference values computed here.

The models are pomdp-py's (`pomdp_py.problems.tiger.tiger_problem`,
`pomdp_py.problems.rocksample.rocksample_problem`), used as shipped; the episode loop
is ours, because pomdp-py's demos feed Tiger its true state as the observation and the
RockSample demo does not run in 1.3.5.1. RockSample(7,8) uses the fixed layout of
Silver & Veness's POMCP code instead of pomdp-py's random instance generator.

Examples:
  python pomdp_py_bench.py --only tiger --sims 1000 --episodes 200
  python pomdp_py_bench.py --only rocksample --sims 1000 --episodes 20
  python pomdp_py_bench.py --json out.json            # the default suite, several minutes

pomdp-py builds its action lists from Python sets of strings, so their order (which
decides UCB's order of untried actions and the rollout draws) depends on string hashing:
the script restarts itself with PYTHONHASHSEED=0 when that is not already set.
"""
import os
import sys

if os.environ.get("PYTHONHASHSEED") != "0":
    os.environ["PYTHONHASHSEED"] = "0"
    os.execv(sys.executable, [sys.executable] + sys.argv)

import argparse
import contextlib
import functools
import io
import json
import math
import platform
import random
import statistics
import time

import pomdp_py
from pomdp_py.problems.rocksample import rocksample_problem as rs
from pomdp_py.problems.tiger import tiger_problem as tiger

# Silver & Veness, rocksample.cpp, Init_7_8 (x = column, y = row).
RS78_ROCKS = ((2, 0), (0, 1), (3, 1), (6, 3), (2, 4), (3, 4), (5, 5), (1, 6))
RS78_START = (0, 3)
RS78_SIZE = 7


def quietly(fn, *args):
    """Calls fn with stdout discarded: particle_reinvigoration prints a line per call."""
    with contextlib.redirect_stdout(io.StringIO()):
        return fn(*args)


# ------------------------------------------------------------------ problems
class TigerTask:
    """Tiger as pomdp-py models it: reward from the state before the step, an open resets
    the tiger uniformly and is followed by a uniform observation, listening is right with
    probability 1 - noise. Planned as the continuing problem; by default the score stops at
    the first door opening (`continuing=False`)."""

    name = "tiger"

    def __init__(self, args):
        self.depth = args.tiger_depth
        self.c = args.tiger_c
        self.particles = args.tiger_particles
        self.max_steps = args.tiger_max_steps
        self.continuing = args.tiger_continuing
        self.noise = 0.15

    def settings(self):
        return dict(max_depth=self.depth, c=self.c, num_particles=self.particles,
                    max_steps=self.max_steps, scored_to_first_open=not self.continuing)

    def start(self, sims, gamma):
        """Draws the true state, builds the agent (particle belief) and the planner."""
        side = random.choice(["tiger-left", "tiger-right"])
        problem = tiger.make_tiger(noise=self.noise, init_state=side)
        belief = pomdp_py.Particles.from_histogram(problem.agent.belief,
                                                   num_particles=self.particles)
        problem.agent.set_belief(belief, prior=True)
        planner = pomdp_py.POMCP(max_depth=self.depth, discount_factor=gamma,
                                 num_sims=sims, exploration_const=self.c,
                                 rollout_policy=problem.agent.policy_model)
        self.listens = 0
        self.last_reward = None
        return problem, planner

    def after_reward(self, problem, action, reward):
        """Bookkeeping after the reward; True when the episode's score ends here."""
        self.last_reward = reward
        opened = action.name.startswith("open")
        if not opened:
            self.listens += 1
        return opened and not self.continuing

    def deprived(self, problem, action, obs):
        """The real (action, observation) was never simulated: drop the tree, keep the
        belief. True to go on with the episode."""
        problem.agent.tree = None
        return True

    def extras(self):
        return dict(listens=self.listens, opened_treasure=self.last_reward == 10)


class RockSampleTask:
    """RockSample(7,8) as pomdp-py 1.3.5.1 models it (see the README for its rules),
    with the Silver & Veness layout and uniform random rollouts."""

    name = "rocksample78"

    def __init__(self, args):
        self.depth = args.rs_depth
        self.c = args.rs_c
        self.particles = args.rs_particles
        self.max_steps = args.rs_max_steps
        self.visits_init = args.rs_visits_init

    def settings(self):
        return dict(max_depth=self.depth, c=self.c, num_particles=self.particles,
                    max_steps=self.max_steps, num_visits_init=self.visits_init)

    def start(self, sims, gamma):
        """Draws the true rock types, then the particles (each rock good w.p. 1/2), builds
        the problem and the planner."""
        k = len(RS78_ROCKS)

        def draw_types():
            return tuple(rs.RockType.random() for _ in range(k))

        truth = rs.State(RS78_START, draw_types(), False)
        # rs.init_particles_belief would ignore its count and always make 200 particles.
        particles = [rs.State(RS78_START, draw_types(), False) for _ in range(self.particles)]
        locations = {pos: i for i, pos in enumerate(RS78_ROCKS)}
        problem = rs.RockSampleProblem(RS78_SIZE, k, truth, locations,
                                       pomdp_py.Particles(particles),
                                       half_efficiency_dist=20)
        planner = pomdp_py.POMCP(max_depth=self.depth, discount_factor=gamma,
                                 num_sims=sims, exploration_const=self.c,
                                 rollout_policy=problem.agent.policy_model,
                                 num_visits_init=self.visits_init)
        self.steps = 0
        self.good = 0
        self.bad = 0
        self.exited = False
        return problem, planner

    def after_reward(self, problem, action, reward):
        self.steps += 1
        if isinstance(action, rs.SampleAction):
            self.good += reward == 10
            self.bad += reward == -10
        self.exited = problem.in_exit_area(problem.env.state.position)
        return self.exited

    def deprived(self, problem, action, obs):
        """Drop the tree and update the belief by rejection from the previous particles;
        give up the episode if none survives."""
        agent = problem.agent
        agent.tree = None
        try:
            belief = quietly(pomdp_py.update_particles_belief, agent.cur_belief, action, obs,
                             agent.observation_model, agent.transition_model)
        except ValueError:
            return False
        agent.set_belief(belief)
        return True

    def extras(self):
        return dict(steps=self.steps, exited=self.exited, good_sampled=self.good,
                    bad_sampled=self.bad)


# ------------------------------------------------------------------ the loop
def play(task, seed, sims, gamma):
    """One episode from seed `seed`: plan, act, score, observe, update the tree/belief."""
    random.seed(seed)
    problem, planner = task.start(sims, gamma)
    agent, env = problem.agent, problem.env
    score, weight = 0.0, 1.0
    total_sims, search_time, deprivations = 0, 0.0, 0
    began = time.perf_counter()
    for _ in range(task.max_steps):
        action = planner.plan(agent)
        total_sims += planner.last_num_sims
        search_time += planner.last_planning_time
        reward = env.state_transition(action, execute=True)
        score += weight * reward
        weight *= gamma
        if task.after_reward(problem, action, reward):
            break
        obs = env.provide_observation(agent.observation_model, action)
        agent.update_history(action, obs)
        try:
            quietly(planner.update, agent, action, obs)
        except ValueError:  # pomdp-py's "Particle deprivation."
            deprivations += 1
            if not task.deprived(problem, action, obs):
                break
    wall = time.perf_counter() - began
    return dict(ret=score, sims=total_sims, search=search_time, wall=wall,
                deprived=deprivations, **task.extras())


def run(task, sims, episodes, seed, gamma):
    """All episodes of one configuration, summarised and printed as one line."""
    eps = [play(task, seed + i, sims, gamma) for i in range(episodes)]
    rets = [e["ret"] for e in eps]
    n = len(rets)
    mean = statistics.fmean(rets)
    se = statistics.stdev(rets) / math.sqrt(n) if n > 1 else float("nan")
    sims_total = sum(e["sims"] for e in eps)
    search = sum(e["search"] for e in eps)
    wall = sum(e["wall"] for e in eps)
    out = dict(problem=task.name, planner="pomcp", num_sims=sims, gamma=gamma,
               **task.settings(), episodes=n, seed=seed,
               mean_discounted_return=mean, stderr=se,
               min_return=min(rets), max_return=max(rets),
               sims_per_sec_search=sims_total / search if search > 0 else float("nan"),
               sims_per_sec_incl_update=sims_total / wall if wall > 0 else float("nan"),
               wall_s=wall, deprivation_events=sum(e["deprived"] for e in eps))
    if task.name == "tiger":
        out["mean_listens"] = statistics.fmean(e["listens"] for e in eps)
        out["frac_last_open_treasure"] = statistics.fmean(
            float(e["opened_treasure"]) for e in eps)
    else:
        out["mean_steps"] = statistics.fmean(e["steps"] for e in eps)
        out["frac_exited"] = statistics.fmean(float(e["exited"]) for e in eps)
        out["mean_good_sampled"] = statistics.fmean(e["good_sampled"] for e in eps)
        out["mean_bad_sampled"] = statistics.fmean(e["bad_sampled"] for e in eps)
    print(f"{task.name:12s} sims/step={sims:>6} depth={out['max_depth']:>3} c={out['c']:<6g} "
          f"episodes={n:<4} return={mean:8.3f} +- {se:6.3f} (se)  "
          f"sims/s(search)={out['sims_per_sec_search']:9.0f}  "
          f"sims/s(with updates)={out['sims_per_sec_incl_update']:9.0f}  "
          f"wall={wall:7.1f}s  deprivations={out['deprivation_events']}  "
          + "  ".join(f"{k}={out[k]:.3g}" for k in out
                      if k.startswith(("mean_listens", "frac_", "mean_steps", "mean_good",
                                       "mean_bad"))),
          flush=True)
    return out


# ------------------------------------------------------------------ references
def tiger_threshold_value(k, gamma, accuracy, continuing):
    """Exact value at the uniform belief of the policy "listen until one side has been
    heard k times more than the other, then open the other door".

    The belief depends only on d = (#heard left - #heard right): P(left | d) =
    1 / (1 + q^d), q = (1 - accuracy) / accuracy. For |d| < k the value solves
    V(d) = -1 + gamma (P(hear left | d) V(d + 1) + P(hear right | d) V(d - 1)), a
    tridiagonal system; at |d| = k the door is opened. In the continuing problem the open
    is followed by V(0) again, which enters linearly: V(0) = a + b V(0)."""
    q = (1.0 - accuracy) / accuracy
    inner = list(range(-k + 1, k))

    def p_left(d):
        return 1.0 / (1.0 + q ** d)

    def solve(boundary):
        # Thomas algorithm on V(d) - gamma pl V(d+1) - gamma pr V(d-1) = rhs(d).
        lower, diag, upper, rhs = [], [], [], []
        for d in inner:
            pl = p_left(d)
            hear_left = accuracy * pl + (1.0 - accuracy) * (1.0 - pl)
            r = -1.0
            lo, up = -gamma * (1.0 - hear_left), -gamma * hear_left
            if d - 1 == -k:
                r -= lo * boundary(-k)
                lo = 0.0
            if d + 1 == k:
                r -= up * boundary(k)
                up = 0.0
            lower.append(lo)
            diag.append(1.0)
            upper.append(up)
            rhs.append(r)
        n = len(inner)
        for i in range(1, n):
            m = lower[i] / diag[i - 1]
            diag[i] -= m * upper[i - 1]
            rhs[i] -= m * rhs[i - 1]
        v = [0.0] * n
        v[-1] = rhs[-1] / diag[-1]
        for i in range(n - 2, -1, -1):
            v[i] = (rhs[i] - upper[i] * v[i + 1]) / diag[i]
        return v[inner.index(0)]

    def open_reward(d):
        # Open the door away from the likelier tiger side.
        p_tiger_behind = 1.0 - p_left(d) if d > 0 else p_left(d)
        return p_tiger_behind * -100.0 + (1.0 - p_tiger_behind) * 10.0

    a = solve(open_reward)
    if not continuing:
        return a
    b = solve(lambda d: gamma) - solve(lambda d: 0.0)
    return a / (1.0 - b)


def tiger_references(gamma, accuracy=0.85):
    """Optimal values of Tiger at the uniform belief (the optimal Tiger policy is a
    threshold policy; the best threshold is searched), and the score to the first opening
    of the continuing problem's optimal policy."""
    ks = range(1, 15)
    episodic = max(tiger_threshold_value(k, gamma, accuracy, False) for k in ks)
    best_k = max(ks, key=lambda k: tiger_threshold_value(k, gamma, accuracy, True))
    continuing = tiger_threshold_value(best_k, gamma, accuracy, True)
    continuing_policy_scored = tiger_threshold_value(best_k, gamma, accuracy, False)
    return episodic, continuing, continuing_policy_scored


def rocksample78_references(gamma):
    """Under pomdp-py's RockSample(7,8) rules: the mean over the 256 equally likely rock
    configurations of the optimal value when the rock types are known (an upper bound for
    any policy), and the value of walking east at once (a lower bound for a good one)."""
    rocks = RS78_ROCKS
    n = RS78_SIZE

    @functools.lru_cache(maxsize=None)
    def best(x, y, good):
        # Go east now (moves are free, +10 on the exiting move), or walk to a good rock,
        # sample it (+10, it turns bad) and continue from there.
        value = 10.0 * gamma ** (n - 1 - x)
        for r, (rx, ry) in enumerate(rocks):
            if good >> r & 1:
                moves = abs(rx - x) + abs(ry - y)
                value = max(value, gamma ** moves * (10.0 + gamma * best(rx, ry, good & ~(1 << r))))
        return value

    sx, sy = RS78_START
    configs = 1 << len(rocks)
    known = sum(best(sx, sy, g) for g in range(configs)) / configs
    return known, 10.0 * gamma ** (n - 1 - sx)


# ------------------------------------------------------------------ command line
def main():
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--only", choices=["tiger", "rocksample", "all"], default="all",
                   help="which problem(s) to run (default: all)")
    p.add_argument("--sims", type=int, nargs="*",
                   help="simulations per step, one configuration each (default suite: "
                        "Tiger 1000 x 200 and 10000 x 30 episodes, RockSample 1000 x 20 and "
                        "10000 x 2)")
    p.add_argument("--episodes", type=int,
                   help="episodes per configuration (default: the suite's, or 50 for Tiger "
                        "and 10 for RockSample with --sims)")
    p.add_argument("--seed", type=int, default=12345, help="episode i uses seed + i")
    p.add_argument("--gamma", type=float, default=0.95)
    p.add_argument("--tiger-depth", type=int, default=3,
                   help="deeper trees do worse with random rollouts")
    p.add_argument("--tiger-c", type=float, default=110.0, help="reward range 10 - (-100)")
    p.add_argument("--tiger-particles", type=int, default=1000)
    p.add_argument("--tiger-max-steps", type=int, default=30)
    p.add_argument("--tiger-continuing", action="store_true",
                   help="score all --tiger-max-steps steps instead of stopping at the "
                        "first door opening")
    p.add_argument("--rs-depth", type=int, default=30)
    p.add_argument("--rs-c", type=float, default=20.0, help="Silver & Veness: reward range")
    p.add_argument("--rs-particles", type=int, default=1000)
    p.add_argument("--rs-max-steps", type=int, default=100)
    p.add_argument("--rs-visits-init", type=int, default=0)
    p.add_argument("--json", metavar="FILE", help="also write all results to FILE")
    args = p.parse_args()

    version = getattr(pomdp_py, "__version__", None)
    if version is None:
        from importlib.metadata import version as dist_version
        version = dist_version("pomdp-py")
    print(f"pomdp-py {version}  python {platform.python_version()}  {platform.machine()}  "
          f"cpus={os.cpu_count()}  seed={args.seed}  "
          f"PYTHONHASHSEED={os.environ.get('PYTHONHASHSEED')}", flush=True)
    t_ep, t_cont, t_cont_scored = tiger_references(args.gamma)
    rs_known, rs_east = rocksample78_references(args.gamma)
    print(f"reference: Tiger optimum scored to the first opening {t_ep:.4f}, continuing "
          f"{t_cont:.4f}, continuing-optimal policy scored to the first opening "
          f"{t_cont_scored:.4f}", flush=True)
    print(f"reference: RockSample(7,8) with known rock types {rs_known:.4f} (upper bound), "
          f"exit east at once {rs_east:.4f}", flush=True)
    results = [dict(reference=True, tiger_first_open_optimum=t_ep,
                    tiger_continuing_optimum=t_cont,
                    tiger_continuing_policy_first_open=t_cont_scored,
                    rs78_known_types_upper_bound=rs_known, rs78_exit_east=rs_east)]

    def plan(suite, fallback_episodes):
        if args.sims:
            return [(s, args.episodes or fallback_episodes) for s in args.sims]
        return [(s, args.episodes or n) for s, n in suite]

    began = time.perf_counter()
    if args.only in ("tiger", "all"):
        for sims, n in plan([(1000, 200), (10000, 30)], 50):
            results.append(run(TigerTask(args), sims, n, args.seed, args.gamma))
    if args.only in ("rocksample", "all"):
        for sims, n in plan([(1000, 20), (10000, 2)], 10):
            results.append(run(RockSampleTask(args), sims, n, args.seed, args.gamma))
    print(f"total wall {time.perf_counter() - began:.1f}s", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)


if __name__ == "__main__":
    main()
