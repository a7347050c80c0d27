"""Many merge worlds stepped together in Rust, as a gymnasium vector environment.

``MergeVectorEnv(n)`` is ``n`` copies of :class:`mergeplan.MergeEnv`'s world behind one call
per step: the actions go to Rust as one array, every world steps there, and the batch comes
back as arrays, with gymnasium's next-step autoreset (a world whose episode ended is reset
by the following ``step``, which ignores its action and returns its first observation with
reward 0).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from mergeplan._core import VectorWorld
from mergeplan.env import MergeEnv, _config, _reset_args, _spaces

#: Termination codes from Rust, in order (0: the episode goes on, or was just reset).
TERMINATIONS = (None, "past_merge", "collision", "time_limit")


class MergeVectorEnv(VectorEnv):
    """``num_envs`` merge worlds of one configuration, stepped together.

    Parameters are :class:`mergeplan.MergeEnv`'s (``config``, ``set``, ``c``,
    ``continuous``). Actions are an array of shape ``(num_envs,)`` of indices into
    ``planner.actions`` (discrete) or ``(num_envs, 1)`` of jerks (continuous); observations
    ``(num_envs, 7)`` as :data:`mergeplan.env.OBS_NAMES`.

    ``reset(seed=s)`` seeds world ``i``'s own generator from ``(s, i)``; it draws the world
    seed and (without ``c``) the true c of each of that world's episodes, first and
    autoreset alike. ``infos["seed"][i]`` and ``infos["c"][i]`` are the current episode's,
    and ``MergeEnv().reset(seed=infos["seed"][i], options={"c": infos["c"][i]})`` with the
    same actions is that episode step for step; after a step they are given for the worlds
    that started an episode on it (masked by ``_seed`` and ``_c``). When episodes end, ``infos`` also holds
    ``termination`` (``past_merge``, ``collision``, ``time_limit``), ``hard_brake``,
    ``close_approach``, ``time_to_merge`` and ``discounted_return``, each with gymnasium's
    ``_key`` mask of the worlds whose episode ended on this step.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int,
        config: Any = None,
        *,
        set: Any = None,
        c: float | None = None,
        continuous: bool = False,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None:
            raise ValueError(f"render_mode={render_mode!r}: MergeVectorEnv renders nothing; render a MergeEnv")
        if not isinstance(num_envs, (int, np.integer)) or isinstance(num_envs, bool) or num_envs < 1:
            raise ValueError(f"num_envs = {num_envs!r} is out of range; allowed: integers >= 1")
        self.config = _config(config, set)
        self._c = None if c is None else MergeEnv._check_c(c)
        self._world = VectorWorld(self.config, int(num_envs), self._c)
        self.num_envs = int(num_envs)
        self.continuous = bool(continuous)
        self._actions, self.single_action_space, self.single_observation_space = _spaces(
            self.config, self.continuous
        )
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._started = False

    def _jerks(self, actions: Any) -> np.ndarray:
        a = np.asarray(actions)
        n = self.num_envs
        if self.continuous:
            j = np.asarray(a, dtype=np.float64).reshape(-1)
            if j.shape != (n,):
                raise ValueError(f"actions of shape {a.shape}: expected ({n}, 1) jerks")
            return np.ascontiguousarray(j)
        if a.shape != (n,) or not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"actions of shape {a.shape} and dtype {a.dtype}: expected ({n},) integers")
        if (a < 0).any() or (a >= len(self._actions)).any():
            raise ValueError(f"actions {a!r}: expected integers in [0, {len(self._actions)})")
        return self._actions[a]

    def _obs(self, b: bytes) -> np.ndarray:
        return np.frombuffer(b, dtype=np.float64).reshape(self.num_envs, 7).copy()

    def _episodes(self, infos: dict[str, Any], started: np.ndarray) -> dict[str, Any]:
        seeds, cs = self._world.episodes()
        infos["seed"], infos["_seed"] = np.array(seeds, dtype=np.uint64), started
        infos["c"], infos["_c"] = np.array(cs, dtype=np.float64), started.copy()
        return infos

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if isinstance(seed, (list, tuple)):
            raise ValueError("seed: one integer seeds every world (world i from (seed, i)); a list is not supported")
        seed, c = _reset_args(seed, options)
        super().reset(seed=seed)
        s = int(self.np_random.integers(0, 2**63)) if seed is None else seed
        obs = self._obs(self._world.reset(s, c))
        self._started = True
        return obs, self._episodes({}, np.ones(self.num_envs, dtype=np.bool_))

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._started:
            raise RuntimeError("step() before reset()")
        jerks = self._jerks(actions)
        obs, rew, term, trunc, reset, codes = self._world.step(jerks.tobytes())
        infos: dict[str, Any] = {}
        started = np.frombuffer(reset, dtype=np.bool_)
        if started.any():
            self._episodes(infos, started.copy())
        code = np.frombuffer(codes, dtype=np.uint8)
        ended = code != 0
        if ended.any():
            names = np.array([TERMINATIONS[k] for k in code], dtype=object)
            infos["termination"], infos["_termination"] = names, ended
            for key, values in self._world.endings().items():
                infos[key], infos["_" + key] = np.array(values), ended.copy()
        return (
            self._obs(obs),
            np.frombuffer(rew, dtype=np.float64).copy(),
            np.frombuffer(term, dtype=np.bool_).copy(),
            np.frombuffer(trunc, dtype=np.bool_).copy(),
            infos,
        )

    def close_extras(self, **kwargs: Any) -> None:
        pass
