"""gymnasium adapter: one game of the batched simulator as a ``gymnasium.Env``.

``gymnasium.make("guidepipe/GuideLeash-v0", repr="world", env="paper")`` after ``import guidepipe``.
The env is a thin shell around ``core.reset`` / ``core.step`` on a batch of one: the map is drawn
with ``maps.sample_map`` and the human's noise comes from the same generator, gymnasium's
``self.np_random``, so ``reset(seed=s)`` fixes the whole episode for a fixed action sequence.

Observations come from ``guidepipe.representations.build`` (any ``repr`` name: world, egocentric,
pixel, lidar), the same code that makes the training features; ``history=k`` adds the human's
last k moves (``repr.history``), remembered by the env across steps. Float observations get the bounds
a representation declares (``low``/``high`` attributes) or +-inf; integer ones their dtype's range.
This module is the shell around the pure simulator: it is the only file of ``env/`` that imports
gymnasium or other parts of the package (lazily, so the simulator stays import-light).
"""

from __future__ import annotations

from dataclasses import asdict, fields, replace
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from guidepipe.env import core
from guidepipe.env.params import N_ACTIONS, EnvParams, HumanParams, RewardWeights, State

ENV_ID = "guidepipe/GuideLeash-v0"
# Mirrors conf/env/*.yaml (tests/env/test_gym.py checks they agree).
PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    "recordings": {"goal_radius": 12.5, "n_obstacles": 6},
}
INFO_KEYS = ("success", "human_collision", "robot_bumped", "dragged", "human_held")


def make_params(env: str = "paper", **overrides: Any) -> EnvParams:
    """The preset ``env`` with ``overrides`` of EnvParams fields; ``human``/``rewards`` may be dicts."""
    from guidepipe.errors import ConfigError

    if env not in PRESETS:
        raise ConfigError(f"GuideLeashEnv: unknown env preset {env!r}; use one of {sorted(PRESETS)}.")
    known = {f.name for f in fields(EnvParams)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ConfigError(
            f"GuideLeashEnv: unknown parameter(s) {unknown}; the simulator's parameters are "
            f"{sorted(known)} (guidepipe.env.params.EnvParams)."
        )
    values = {**PRESETS[env], **overrides}
    for name, cls in (("human", HumanParams), ("rewards", RewardWeights)):
        if isinstance(values.get(name), dict):
            values[name] = cls(**values[name])
    return replace(EnvParams(), **values)


def _representation(name: str, params: EnvParams, history: int = 0):
    """``guidepipe.representations.build`` for ``name`` with the default options (conf/repr/)."""
    from guidepipe.representations import build
    from guidepipe.representations.base import Options

    return build({"name": name, **asdict(Options()), "history": history}, params)


def _observation_space(rep) -> spaces.Box:
    dtype = np.dtype(rep.dtype)
    if np.issubdtype(dtype, np.integer):
        info = np.iinfo(dtype)
        low, high = getattr(rep, "low", info.min), getattr(rep, "high", info.max)
    else:
        low, high = getattr(rep, "low", -np.inf), getattr(rep, "high", np.inf)
    return spaces.Box(low=low, high=high, shape=tuple(rep.shape), dtype=dtype)


class GuideLeashEnv(gymnasium.Env):
    """The robot (agent) leads the paper's simulated blind human on a leash to the goal."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        repr: str = "world",
        env: str = "paper",
        n_obstacles: int | None = None,
        render_mode: str | None = None,
        history: int = 0,
        **overrides: Any,
    ):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode={render_mode!r}; supported: {self.metadata['render_modes']}")
        self.params = make_params(env, **overrides)
        self.n_obstacles = self.params.n_obstacles if n_obstacles is None else int(n_obstacles)
        self.render_mode = render_mode
        self.representation = _representation(repr, self.params, history)
        from guidepipe.representations.history import PastPositions

        self.past = PastPositions(history)
        self.observation_space = _observation_space(self.representation)
        self.action_space = spaces.Discrete(N_ACTIONS)
        self.state: State | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """A new solvable map; ``options={"map": (start, goal, obstacles (K,4))}`` plays a given one."""
        super().reset(seed=seed)
        if options and "map" in options:
            start, goal, obstacles = (np.asarray(a, dtype=np.float64) for a in options["map"])
        else:
            from guidepipe.env.maps import sample_map  # scipy: imported only when a map is drawn

            start, goal, obstacles = sample_map(self.params, self.n_obstacles, self.np_random)
        k = max(len(obstacles), 1)
        rects = np.zeros((1, k, 4))
        rects[0, : len(obstacles)] = obstacles.reshape(-1, 4)
        mask = np.zeros((1, k), dtype=bool)
        mask[0, : len(obstacles)] = True
        self.state = core.reset(start[None], goal[None], rects, mask)
        self.past.reset(self.state)
        return self._obs(), self._info({})

    def step(self, action):
        if self.state is None:
            raise RuntimeError("GuideLeashEnv.step() called before reset().")
        action = np.array([int(action)], dtype=np.int64)
        if not 0 <= action[0] < N_ACTIONS:
            raise ValueError(f"action {int(action[0])} is outside Discrete({N_ACTIONS}).")
        self.past.push(self.state)  # the state this step leaves is the newest past
        self.state, reward, terminated, truncated, info = core.step(
            self.params, self.state, action, self.np_random
        )
        return self._obs(), float(reward[0]), bool(terminated[0]), bool(truncated[0]), self._info(info)

    def render(self):
        if self.render_mode != "rgb_array" or self.state is None:
            return None
        from guidepipe.env.render import render

        return render(self.params, self.state, index=0)

    def _obs(self) -> np.ndarray:
        past = self.past.get(self.state) if self.past.history else None
        return np.asarray(self.representation(self.state, past)[0], dtype=self.observation_space.dtype)

    def _info(self, info: dict) -> dict:
        out = {key: bool(info[key][0]) if key in info else False for key in INFO_KEYS}
        out["is_success"] = out["success"]  # the key stable-baselines3 and friends look for
        if "human_action" in info:
            out["human_action"] = int(info["human_action"][0])
        out["t"] = int(self.state.t[0])
        return out


def register() -> None:
    """Register ``guidepipe/GuideLeash-v0`` by entry-point string (the env loads on ``make``)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="guidepipe.env.gym:GuideLeashEnv")
