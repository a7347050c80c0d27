"""The planner on observations supplied from outside."""

import numpy as np
import pytest

import mergeplan
from mergeplan import MergeEnv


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
