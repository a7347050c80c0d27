"""The planner on observations supplied from outside."""

import numpy as np
import pytest

import mergeplan
from mergeplan import MergeEnv
from mergeplan.env import OBS_NAMES as ENV_OBS


def test_fed_a_trials_observations_it_commands_what_the_trial_commanded(quick_config):
    trial = mergeplan.run_trial(quick_config, "learned", 0.0, 6)
    env = MergeEnv(quick_config, continuous=True)
    planner = mergeplan.Planner(quick_config, "learned", seed=6)
    obs, _ = env.reset(seed=6, options={"c": 0.0})
    for i, (jerk, c_mean) in enumerate(zip(trial["jerk"], trial["c_mean"])):
        d = planner.act(obs)
        assert d["jerk"] == jerk and d["c_mean"] == c_mean, f"step {i}"
        assert d["c_q05"] <= d["c_mean"] <= d["c_q95"]
        if np.isnan(d["jerk"]):
            obs, *_ = env.step_accel(d["accel"])
        else:
            obs, *_ = env.step(np.array([d["jerk"]]))
    assert planner.last_plan_ms is not None and planner.last_plan_ms >= 0.0


def test_latency_and_effort_are_readable():
    planner = mergeplan.Planner(mergeplan.Config(set={"planner.max_queries": 200}))
    assert planner.last_plan_ms is None
    obs, _ = MergeEnv().reset(seed=1)
    d = planner.act(np.asarray(obs))
    assert d["planned"] and d["iterations"] == 200
    assert d["plan_ms"] == planner.last_plan_ms > 0.0


def test_fixed_strategies_have_no_estimate_and_bad_observations_are_refused():
    planner = mergeplan.Planner(mergeplan.Config(set={"planner.max_queries": 20}), "fixed0")
    obs, _ = MergeEnv().reset(seed=1)
    assert np.isnan(planner.act(obs)["c_mean"])
    with pytest.raises(ValueError, match="7"):
        planner.act(obs[:6])
    with pytest.raises(ValueError, match="finite"):
        planner.act(np.full(7, np.nan))


def _steps(strategy, c, seed):
    """The observations of `mergeplan run`'s trial and the jerk held after each (0 once the
    planner's episode is over, as the agent passes its own estimator)."""
    t = mergeplan.run_trial(mergeplan.Config(), strategy, c=c, seed=seed)
    obs = np.column_stack([t["obs_" + name] for name in ENV_OBS])
    jerk = np.nan_to_num(np.array(t["jerk"]), nan=0.0)
    return list(zip(obs, jerk))


def test_the_estimator_follows_the_exact_grid_filter_on_your_observations():
    particle_cfg = mergeplan.Config()
    grid_cfg = mergeplan.Config(set={"filter.kind": "grid"})
    gaps = []
    for strategy, c, seed in [("fixed1", 1.0, 3), ("fixed1", 0.0, 3), ("fixed0", 1.0, 8), ("fixed0", 0.0, 8)]:
        p = mergeplan.Estimator(particle_cfg, seed=seed)
        g = mergeplan.Estimator(grid_cfg, seed=seed)
        last = None
        for obs, j in _steps(strategy, c, seed):
            a, b = p.update(obs, last), g.update(obs, last)
            assert a["c_q05"] <= a["c_mean"] <= a["c_q95"]
            gaps.append(abs(a["c_mean"] - b["c_mean"]))
            last = j
    # The bound of the filter's own check against the grid.
    assert max(gaps) <= 0.05, (max(gaps), np.mean(gaps))


def test_the_estimator_is_seeded_and_refuses_what_it_cannot_use():
    steps = _steps("fixed1", 0.0, 5)
    def run(seed):
        e = mergeplan.Estimator(mergeplan.Config(), seed=seed)
        last, means = None, []
        for obs, j in steps:
            means.append(e.update(obs, last)["c_mean"])
            last = j
        return means

    assert run(1) == run(1) and run(1) != run(2)
    e = mergeplan.Estimator(mergeplan.Config())
    e.update(steps[0][0])
    with pytest.raises(ValueError, match="jerk"):
        e.update(steps[1][0])
    with pytest.raises(ValueError, match="7"):
        e.update([1.0, 2.0], 0.0)
    with pytest.raises(ValueError, match="no estimator"):
        mergeplan.Estimator(mergeplan.Config(), strategy="fixed0")
    # With the driver learned, its parameters come with c.
    learn = mergeplan.Estimator(mergeplan.Config(set={"driver.learn": True}))
    d = learn.update(steps[0][0])
    assert "driver" in d and d["driver"], d


def test_the_planner_budget_is_readable():
    p = mergeplan.Planner(mergeplan.Config(set={"planner.max_queries": 123}))
    assert p.budget == {"max_queries": 123, "max_time_ms": None}
