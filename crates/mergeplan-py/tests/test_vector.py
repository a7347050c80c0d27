"""MergeVectorEnv: many worlds stepped in Rust, next-step autoreset."""

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import mergeplan


def test_make_vec_builds_it_from_the_registered_id():
    envs = gymnasium.make_vec(mergeplan.ENV_ID, num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(envs.unwrapped, mergeplan.MergeVectorEnv)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, infos = envs.reset(seed=0)
    assert obs.shape == (3, 7) and envs.observation_space.contains(obs)
    assert envs.action_space.shape == (3,)


@pytest.mark.parametrize("continuous", [False, True])
def test_every_world_is_the_single_environment_of_its_seed_and_c(continuous):
    n = 4
    envs = mergeplan.MergeVectorEnv(n, continuous=continuous)
    envs.action_space.seed(5)
    obs, infos = envs.reset(seed=21)
    alone = [mergeplan.MergeEnv(continuous=continuous) for _ in range(n)]
    for i, e in enumerate(alone):
        o, _ = e.reset(seed=int(infos["seed"][i]), options={"c": float(infos["c"][i])})
        np.testing.assert_array_equal(o, obs[i])
    ended, restarted, cs = 0, 0, set(infos["c"].tolist())
    done = np.zeros(n, dtype=bool)
    for _ in range(300):
        actions = envs.action_space.sample()
        obs, rew, term, trunc, infos = envs.step(actions)
        for i, e in enumerate(alone):
            if done[i]:
                # Next-step autoreset: this step started world i's next episode.
                assert infos["_seed"][i] and rew[i] == 0.0 and not (term[i] or trunc[i])
                o, _ = e.reset(seed=int(infos["seed"][i]), options={"c": float(infos["c"][i])})
                cs.add(float(infos["c"][i]))
                restarted += 1
            else:
                o, r, te, tr, info = e.step(actions[i])
                assert (r, te, tr) == (rew[i], term[i], trunc[i])
                if te or tr:
                    ended += 1
                    assert infos["_termination"][i]
                    assert infos["termination"][i] == info["termination"]
                    assert infos["hard_brake"][i] == info["hard_brake"]
                    assert infos["close_approach"][i] == info["close_approach"]
            np.testing.assert_array_equal(o, obs[i])
        done = term | trunc
    assert ended >= n and restarted >= n - 1, (ended, restarted)
    assert cs == {0.0, 1.0}


def test_the_same_seed_gives_the_same_batch_and_another_seed_another():
    def run(seed):
        envs = mergeplan.MergeVectorEnv(5)
        obs, _ = envs.reset(seed=seed)
        out = [obs]
        for k in range(60):
            out.append(envs.step(np.full(5, k % 5))[0])
        return np.stack(out)

    np.testing.assert_array_equal(run(3), run(3))
    assert not np.array_equal(run(3), run(4))


def test_bad_actions_and_arguments_raise_and_leave_the_worlds_alone():
    envs = mergeplan.MergeVectorEnv(2, c=1.0)
    with pytest.raises(RuntimeError, match="before reset"):
        envs.step(np.zeros(2, dtype=np.int64))
    obs, infos = envs.reset(seed=1)
    assert (infos["c"] == 1.0).all()
    for bad in (np.zeros(3, dtype=np.int64), np.array([0, 9]), np.array([0.5, 1.0])):
        with pytest.raises(ValueError):
            envs.step(bad)
    cont = mergeplan.MergeVectorEnv(2, continuous=True)
    cont.reset(seed=1)
    with pytest.raises(ValueError, match="environment 1"):
        cont.step(np.array([[0.0], [np.nan]]))
    np.testing.assert_array_equal(envs.step(np.array([2, 2]))[0].shape, (2, 7))
    for n in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="num_envs"):
            mergeplan.MergeVectorEnv(n)
    with pytest.raises(ValueError, match="c = 2"):
        mergeplan.MergeVectorEnv(2, c=2.0)
    with pytest.raises(ValueError, match="filter.particles"):
        mergeplan.MergeVectorEnv(2, set={"filter.particles": 0})
