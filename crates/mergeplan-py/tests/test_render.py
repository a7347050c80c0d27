"""render(): the replay view of the present moment."""

import gymnasium
import numpy as np
from gymnasium.utils.env_checker import check_env

import mergeplan

# The ego's colour in the replay view (mergeplan_replay::render::EGO_COLOR).
EGO = (31, 119, 180)


def test_check_env_passes_with_rendering():
    env = gymnasium.make(mergeplan.ENV_ID, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)


def test_render_is_an_rgb_image_that_follows_the_ego_and_restarts_with_the_trial():
    env = mergeplan.MergeEnv(render_mode="rgb_array")
    env.reset(seed=4, options={"c": 1.0})
    first = env.render()
    assert first.dtype == np.uint8 and first.ndim == 3 and first.shape[2] == 3
    assert first.shape[0] > 100 and first.shape[1] > 100
    # The ego is drawn: a block of its colour, not a pixel or two of a legend.
    ego_pixels = np.all(first == EGO, axis=2).sum()
    assert ego_pixels > 50, ego_pixels
    frames = [first]
    for _ in range(20):
        env.step(4)
        frames.append(env.render())
    assert all(f.shape == first.shape for f in frames)
    # The others move relative to the ego the camera follows: frames differ.
    assert not np.array_equal(frames[0], frames[-1])
    # The same moment draws the same image; a new trial starts from its own first frame.
    again = mergeplan.MergeEnv(render_mode="rgb_array")
    again.reset(seed=4, options={"c": 1.0})
    assert np.array_equal(again.render(), first)
    env.reset(seed=4, options={"c": 1.0})
    assert np.array_equal(env.render(), first)


def test_without_a_render_mode_nothing_is_drawn():
    env = mergeplan.MergeEnv()
    env.reset(seed=1)
    assert env.render() is None
