"""The gymnasium environment: the API, determinism, and the world of `mergeplan run`."""

import csv
import os
import shutil
import subprocess

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mergeplan
from mergeplan import MergeEnv


def run_episode(env, actions=None, seed=None, options=None):
    """Observations, rewards and the last step's flags and info of one episode."""
    obs, info = env.reset(seed=seed, options=options)
    observations, rewards = [obs], []
    i = 0
    while True:
        a = env.action_space.sample() if actions is None else actions[i]
        obs, reward, terminated, truncated, info = env.step(a)
        observations.append(obs)
        rewards.append(reward)
        i += 1
        if terminated or truncated:
            return np.array(observations), np.array(rewards), terminated, truncated, info


def test_check_env_passes_discrete_and_continuous():
    check_env(MergeEnv(), skip_render_check=True)
    check_env(MergeEnv(continuous=True), skip_render_check=True)


def test_the_registered_id_makes_the_environment():
    env = gymnasium.make(mergeplan.ENV_ID, set={"world.max_time": 5})
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    assert info["seed"] == 1
    env.close()


def test_spaces_follow_the_configuration():
    env = MergeEnv(set={"planner.actions": [-0.5, 0.0, 0.5]})
    assert env.action_space == gymnasium.spaces.Discrete(3)
    assert [env.jerk_of(i) for i in range(3)] == [-0.5, 0.0, 0.5]
    env = MergeEnv(continuous=True, set={"scenario.ego.jerk_min": -1.0, "scenario.ego.jerk_max": 2.0})
    assert env.action_space.low[0] == -1.0 and env.action_space.high[0] == 2.0
    assert env.observation_space.shape == (7,)
    assert mergeplan.env.OBS_NAMES[0] == "ego_s" and mergeplan.env.OBS_NAMES[-1] == "lead_v"


def test_a_random_policy_runs_an_episode_to_its_end():
    env = MergeEnv()
    env.action_space.seed(7)
    observations, rewards, terminated, truncated, info = run_episode(env, seed=7)
    assert terminated != truncated
    assert info["termination"] in ("past_merge", "collision", "time_limit")
    assert truncated == (info["termination"] == "time_limit")
    assert all(env.observation_space.contains(o) for o in observations)
    assert np.all(np.isfinite(rewards))
    assert info["steps"] == len(rewards)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)


def test_a_short_time_limit_truncates():
    env = MergeEnv(set={"world.max_time": 2.0})
    _, rewards, terminated, truncated, info = run_episode(env, actions=[2] * 100, seed=1)
    assert truncated and not terminated and info["termination"] == "time_limit"
    assert len(rewards) == round(2.0 / env.config.planner_dt)


def test_the_same_seed_and_actions_give_the_same_trajectory():
    env = MergeEnv()
    actions = np.random.default_rng(3).integers(0, 5, size=1000)
    a = run_episode(env, actions=actions, seed=11)
    b = run_episode(MergeEnv(), actions=actions, seed=11)
    c = run_episode(env, actions=actions, seed=11)
    for x in (b, c):
        assert np.array_equal(a[0], x[0]) and np.array_equal(a[1], x[1])
        assert a[4] == x[4]
    other = run_episode(env, actions=actions, seed=12)
    assert not np.array_equal(a[0][0], other[0][0])


def test_c_is_drawn_from_the_experiments_values_unless_given():
    env = MergeEnv()
    drawn = {env.reset(seed=s)[1]["c"] for s in range(20)}
    assert drawn == {0.0, 1.0}
    assert env.reset(seed=5)[1]["c"] == env.reset(seed=5)[1]["c"]
    assert env.reset(seed=5, options={"c": 0.3})[1]["c"] == 0.3
    assert MergeEnv(c=0.7).reset(seed=5)[1]["c"] == 0.7
    assert {MergeEnv(set={"experiment.c_values": [0.25]}).reset(seed=s)[1]["c"] for s in range(5)} == {0.25}


def replay(env, trial, c, seed):
    """Steps `env` through the jerks of `trial` (columns as in trace.csv) and checks that
    every observation and reward is the trial's, number for number."""
    obs, _ = env.reset(seed=seed, options={"c": c})
    n = len(trial["jerk"])
    names = ["obs_ego_s", "obs_ego_v", "obs_ego_a", "obs_trailing_s", "obs_trailing_v", "obs_lead_s", "obs_lead_v"]
    for i in range(n):
        expected = np.array([trial[k][i] for k in names])
        assert np.array_equal(obs, expected), f"step {i}: {obs} != {expected}"
        jerk = trial["jerk"][i]
        if np.isnan(jerk):
            # Past the planner's own horizon the agent commands an acceleration.
            obs, reward, terminated, truncated, info = env.unwrapped.step_accel(trial["accel_cmd"][i])
        else:
            obs, reward, terminated, truncated, info = env.step(np.array([jerk]))
        assert reward == trial["reward"][i], f"step {i}"
        assert (terminated or truncated) == (i == n - 1), f"step {i}"
    return info


@pytest.mark.parametrize("strategy,c,seed", [("fixed0", 0.0, 3), ("fixed1", 1.0, 3), ("fixed1", 0.0, 8)])
def test_replaying_a_trials_jerks_gives_its_world_number_for_number(quick_config, strategy, c, seed):
    trial = mergeplan.run_trial(quick_config, strategy, c, seed)
    info = replay(MergeEnv(quick_config, continuous=True), trial, c, seed)
    assert info["termination"] == trial["termination"]
    assert info["close_approach"] == trial["close_approach"]
    assert info["discounted_return"] == trial["discounted_return"]


def mergeplan_command():
    return os.environ.get("MERGEPLAN_BIN") or shutil.which("mergeplan")


@pytest.mark.skipif(mergeplan_command() is None, reason="no `mergeplan` command (set MERGEPLAN_BIN)")
def test_replaying_the_commands_trace_csv_gives_its_world(tmp_path):
    out = tmp_path / "run"
    subprocess.run(
        [mergeplan_command(), "run", "--strategy", "fixed1", "--c", "0", "--seed", "4",
         "--set", "planner.max_queries=40", "--out", str(out)],
        check=True, capture_output=True,
    )
    with open(out / "trace.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    trial = {k: [float(r[k]) for r in rows] for k in rows[0] if k.startswith("obs_") and k != "obs_ego_beside" or k in ("jerk", "accel_cmd", "reward")}
    replay(MergeEnv(set={"planner.max_queries": 40}, continuous=True), trial, 0.0, 4)


@pytest.mark.skipif(mergeplan_command() is None, reason="no `mergeplan` command (set MERGEPLAN_BIN)")
def test_a_bad_setting_reads_as_the_command_says_it():
    done = subprocess.run(
        [mergeplan_command(), "config", "--set", "filter.particles=0"], capture_output=True, text=True
    )
    assert done.returncode == 2
    with pytest.raises(ValueError) as e:
        MergeEnv(set=["filter.particles=0"])
    assert done.stderr.strip() == f"error: {e.value}"
