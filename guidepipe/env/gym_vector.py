"""The batched gymnasium adapter: ``num_envs`` games of the simulator stepped in one ``core.step`` call.

``gymnasium.make_vec("guidepipe/GuideLeash-v0", num_envs=64)`` after ``import guidepipe``; the
arguments, features and spaces are those of ``guidepipe.env.gym.GuideLeashEnv``.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import gymnasium
import numpy as np

from guidepipe.env import core
from guidepipe.env.gym import INFO_KEYS, GuideLeashEnv, _draw_maps
from guidepipe.env.params import N_ACTIONS, STAY, State


class GuideLeashVectorEnv(gymnasium.vector.VectorEnv):
    """``num_envs`` games stepped together by the batched simulator (one ``core.step`` per call).

    Autoreset on the next step (gymnasium's default): the step after a game ends ignores its action
    and returns a new game's first observation, with reward 0 and both flags false. The arguments are
    ``GuideLeashEnv``'s; infos are arrays over the games, with gymnasium's ``_key`` masks.
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": gymnasium.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, **kwargs: Any):
        if int(num_envs) < 1:
            raise ValueError(f"num_envs={num_envs}; it must be at least 1.")
        self.single = GuideLeashEnv(render_mode=render_mode, **kwargs)  # parameters, features, spaces
        self.num_envs, self.render_mode = int(num_envs), render_mode
        self.single_observation_space = self.single.observation_space
        self.single_action_space = self.single.action_space
        self.observation_space = gymnasium.vector.utils.batch_space(
            self.single_observation_space, self.num_envs
        )
        self.action_space = gymnasium.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self.state: State | None = None
        self._restart = np.zeros(self.num_envs, dtype=bool)  # games that ended on the last step

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """New games for every env (``seed`` seeds the maps and the human's noise of all of them)."""
        if options:
            raise ValueError(
                f"GuideLeashVectorEnv.reset takes no options ({sorted(options)}); to play given maps, use "
                "GuideLeashEnv's reset(options={'map': ...}) one game at a time."
            )
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int | np.integer)):
            raise ValueError(
                f"GuideLeashVectorEnv.reset(seed={seed!r}): give one int, which seeds the maps and the human's "
                "noise of all num_envs games (they share the batched simulator's generator); a seed per "
                "game is not supported (gymnasium's SyncVectorEnv over GuideLeashEnv takes a list)."
            )
        super().reset(seed=None if seed is None else int(seed))
        self.state = _draw_maps(self.single.params, self.single.n_obstacles, self.np_random, self.num_envs)
        self.single.past.reset(self.state)
        self._restart[:] = False
        return self._obs(), self._info({})

    def step(self, actions):
        if self.state is None:
            raise RuntimeError("GuideLeashVectorEnv.step() called before reset().")
        actions = np.asarray(actions, dtype=np.int64).reshape(-1)
        if actions.shape != (self.num_envs,) or not ((actions >= 0) & (actions < N_ACTIONS)).all():
            raise ValueError(
                f"actions {actions.tolist()} are not {self.num_envs} values in 0..{N_ACTIONS - 1}."
            )
        self.single.past.push(self.state)
        # Ended games are frozen in the step (reward 0, no flags) and replaced after it.
        self.state, reward, terminated, truncated, info = core.step(
            self.single.params, self.state, actions, self.np_random
        )
        rows = np.flatnonzero(self._restart)
        if rows.size:
            fresh = _draw_maps(self.single.params, self.single.n_obstacles, self.np_random, rows.size)
            self.state = _replace_rows(self.state, rows, fresh)
            self.single.past.restart(self.state, rows)
        self._restart = terminated | truncated
        return self._obs(), reward.astype(np.float64), terminated, truncated, self._info(info)

    def render(self):
        if self.render_mode != "rgb_array" or self.state is None:
            return None
        from guidepipe.env.render import render

        return tuple(render(self.single.params, self.state, index=i) for i in range(self.num_envs))

    def _obs(self) -> np.ndarray:
        return self.single.features_with(self.state, self.single.past)

    def _info(self, info: dict) -> dict:
        n = self.num_envs
        out = {
            key: np.asarray(info[key], dtype=bool) if key in info else np.zeros(n, bool) for key in INFO_KEYS
        }
        out["is_success"] = out["success"]
        out["human_action"] = np.asarray(info.get("human_action", np.full(n, STAY)), dtype=np.int64)
        out["t"] = self.state.t.copy()
        for key in list(out):
            out[f"_{key}"] = np.ones(n, dtype=bool)
        return out


def _replace_rows(state: State, rows: np.ndarray, fresh: State) -> State:
    """``state`` with games ``rows`` replaced by ``fresh`` (the same obstacle slots: one n_obstacles)."""
    out = {}
    for f in fields(State):
        values = getattr(state, f.name).copy()
        values[rows] = getattr(fresh, f.name)
        out[f.name] = values
    return State(**out)
