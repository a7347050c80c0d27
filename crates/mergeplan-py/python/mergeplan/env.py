"""The merge world as a gymnasium environment.

One episode is one trial of the built-in world: the ego merges from the on-ramp in front of
the trailing car T, whose driver yields with cooperation c. An action holds a jerk for one
planner step (``world.planner_dt``); the observation is what the planner sees; the reward is
the paper's, as the world computes it.
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from mergeplan._core import Config, World

ENV_ID = "mergeplan/Merge-v0"

#: The observation's entries, in order.
OBS_NAMES: tuple[str, ...] = tuple(World.obs_names())


def _config(config: Any, set: Any) -> Config:
    if isinstance(config, Config):
        if set:
            raise ValueError("set= applies to a configuration being read; pass it to Config()")
        return config
    if isinstance(config, os.PathLike):
        return Config(path=os.fspath(config), set=set)
    return Config(config, set=set)


def _spaces(config: Config, continuous: bool) -> tuple[np.ndarray, spaces.Space, spaces.Box]:
    """The jerk of each discrete action, the action space and the observation space of one
    world of ``config``."""
    actions = np.array(config.actions, dtype=np.float64)
    if continuous:
        lo, hi = config.jerk_limits
        action_space: spaces.Space = spaces.Box(lo, hi, shape=(1,), dtype=np.float64)
    else:
        action_space = spaces.Discrete(len(actions))
    bounds = np.array(World.obs_bounds(), dtype=np.float64)
    return actions, action_space, spaces.Box(bounds[:, 0], bounds[:, 1], dtype=np.float64)


def _reset_args(seed: Any, options: dict[str, Any] | None) -> tuple[int | None, float | None]:
    """A reset's seed and its ``options["c"]``, checked (``ValueError`` naming what is wrong)."""
    if seed is not None and not (isinstance(seed, (int, np.integer)) and 0 <= int(seed) < 2**64):
        raise ValueError(f"seed = {seed!r} is out of range; allowed: integers in [0, 2^64)")
    options = dict(options or {})
    unknown = set(options) - {"c"}
    if unknown:
        raise ValueError(f"reset options {sorted(unknown)}: the only option is 'c'")
    c = MergeEnv._check_c(options["c"]) if "c" in options else None
    return (None if seed is None else int(seed)), c


class MergeEnv(gymnasium.Env):
    """The merge as a gymnasium environment.

    Parameters
    ----------
    config:
        The project configuration, as the ``mergeplan`` command reads it: TOML text (``str``),
        a dict of sections (``{"planner": {"max_queries": 300}}``), a file
        (``pathlib.Path``), a :class:`Config`, or ``None`` for the defaults. Only the built-in
        world (``world.kind = "builtin"``) runs here.
    set:
        Settings applied after ``config``, as the command's ``--set``: a dict of dotted keys
        (``{"world.max_time": 30}``) or a list of ``"key=value"`` strings.
    c:
        The trailing driver's true cooperation level in [0, 1] for every episode. ``None``
        (default): each reset draws it from ``experiment.c_values`` (0 and 1 by default) with
        the environment's random generator, so ``reset(seed=k)`` is reproducible; the drawn
        value is ``info["c"]``. ``reset(options={"c": x})`` sets it for one episode.
    render_mode:
        ``"rgb_array"``: :meth:`render` returns the replay view of the present moment;
        ``None`` (default): nothing is drawn, nor kept for drawing.
    continuous:
        ``False`` (default): ``Discrete(n)``, action i is the jerk ``planner.actions[i]``
        (the paper's five jerks, -0.6 .. 0.6 m/s^3). ``True``: a ``Box`` of one jerk in
        [``scenario.ego.jerk_min``, ``jerk_max``].

    A bad configuration, setting or c raises ``ValueError`` with the message the command
    prints. ``reset(seed=k, options={"c": x})`` builds exactly the world of
    ``mergeplan run --seed k --c x`` with the same configuration, whatever the strategy.
    An episode ends ``terminated`` when the ego is ``world.end_past_merge`` past the merge
    point or on a collision (with ``world.terminate_on_collision``), ``truncated`` at
    ``world.max_time``; ``info["termination"]`` says which (``past_merge``, ``collision``,
    ``time_limit``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(
        self,
        config: Any = None,
        *,
        set: Any = None,
        c: float | None = None,
        continuous: bool = False,
        render_mode: str | None = None,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode={render_mode!r}: MergeEnv renders 'rgb_array' or None")
        self.render_mode = render_mode
        self.config = _config(config, set)
        # A trace is kept only for rendering: stepping for learning does not pay for it.
        self._world = World(self.config, record=render_mode == "rgb_array")
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.config.planner_dt}
        if c is not None:
            self._check_c(c)
        self._c = c
        self.continuous = bool(continuous)
        self._actions, self.action_space, self.observation_space = _spaces(self.config, self.continuous)

    @staticmethod
    def _check_c(c: Any) -> float:
        try:
            x = float(c)
        except (TypeError, ValueError):
            raise ValueError(f"c = {c!r}: expected a number in [0, 1]") from None
        if not (0.0 <= x <= 1.0):
            raise ValueError(f"c = {x} is out of range; allowed: [0, 1]")
        return x

    def jerk_of(self, action: Any) -> float:
        """The jerk (m/s^3) an action stands for."""
        if self.continuous:
            a = np.asarray(action, dtype=np.float64).reshape(-1)
            if a.shape != (1,):
                raise ValueError(f"action {action!r}: expected one jerk")
            return float(a[0])
        try:
            i = int(action)
        except (TypeError, ValueError):
            raise ValueError(f"action {action!r}: expected an integer in [0, {len(self._actions)})") from None
        if i != action or not (0 <= i < len(self._actions)):
            raise ValueError(f"action {action!r}: expected an integer in [0, {len(self._actions)})")
        return float(self._actions[i])

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        seed, c_option = _reset_args(seed, options)
        super().reset(seed=seed)
        world_seed = int(self.np_random.integers(0, 2**63)) if seed is None else seed
        if c_option is not None:
            c = c_option
        elif self._c is not None:
            c = float(self._c)
        else:
            values = self.config.c_values
            c = float(values[int(self.np_random.integers(0, len(values)))])
        obs = self._world.reset(c, world_seed)
        return np.array(obs, dtype=np.float64), self._world.info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        jerk = self.jerk_of(action)
        obs, reward, terminated, truncated, _ = self._world.step(jerk)
        return np.array(obs, dtype=np.float64), float(reward), terminated, truncated, self._world.info()

    def step_accel(self, accel: float) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One planner step holding a commanded acceleration (m/s^2) instead of a jerk: what
        the ``mergeplan`` agent commands once its planner's own episode is over (``jerk`` is
        NaN and ``accel_cmd`` set in its trace), so that a trial's trace replays to its end.
        Returns as :meth:`step`."""
        try:
            a = float(accel)
        except (TypeError, ValueError):
            raise ValueError(f"accel {accel!r}: expected a number") from None
        obs, reward, terminated, truncated, _ = self._world.step_accel(a)
        return np.array(obs, dtype=np.float64), float(reward), terminated, truncated, self._world.info()

    def render(self) -> np.ndarray | None:
        """With ``render_mode="rgb_array"``: the present moment as ``mergeplan replay`` draws
        a trial (the same road, scale, colours and labels), an array of shape (height,
        width, 3) of uint8. ``None`` without a render mode."""
        if self.render_mode is None:
            return None
        w, h, rgb = self._world.render_rgb()
        return np.frombuffer(rgb, dtype=np.uint8).reshape(h, w, 3)
