"""gymnasium adapters: one game of the batched simulator as a ``gymnasium.Env``, a batch as a ``VectorEnv``.

``gymnasium.make("guidepipe/GuideLeash-v0", repr="world", env="paper")`` after ``import guidepipe``;
``gymnasium.make_vec("guidepipe/GuideLeash-v0", num_envs=64, vectorization_mode="vector_entry_point")``
steps 64 games in one call of the batched simulator (``gym_vector.GuideLeashVectorEnv``, autoreset on
the next step, as gymnasium's default). Each is a thin shell around ``core.reset`` / ``core.step``: maps are
drawn with ``maps.sample_map`` and the human's noise comes from the same generator, gymnasium's
``np_random``, so ``reset(seed=s)`` fixes the whole episode for a fixed action sequence.

Observations come from ``guidepipe.representations.build`` (any ``repr`` name: world, egocentric,
pixel, lidar), the same code that makes the training features; ``history=k`` adds the human's
last k moves (``repr.history``), remembered by the env across steps; ``repr_options`` sets the other
``repr.*`` options (``{"route": False, "n_rays": 90}``) over those of ``conf/repr/<name>.yaml``, so
``repr="lidar"`` is the pipeline's lidar, route hint and pull flags included. ``checkpoint=path/to/best.pt`` gives exactly
the features that checkpoint was trained on (its representation, options and training goal radius),
so a trained policy can be played in the env; ``dataset=data/processed/<dir>`` likewise gives that
processed dataset's features (for a policy trained on its obs.npy by other code). The observation Box is the features' range over the
env's states on the maps it draws (``Representation.bounds``): lidar rays in [0, 1], world positions
in [0, 1] but for a step past the border, pixels 0..255, the route hint within the map's size in
leashes; a map given to ``reset`` that no draw could give is refused (``maps.map_problem``).
This module and ``gym_vector.py`` are the shell around the pure simulator: the only files of ``env/``
that import gymnasium or other parts of the package (lazily, so the simulator stays import-light).
"""

from __future__ import annotations

from dataclasses import asdict, fields, replace
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from guidepipe.env import core, gym_registration
from guidepipe.env.params import N_ACTIONS, EnvParams, HumanParams, RewardWeights, State

ENV_ID = gym_registration.ENV_ID
# Mirrors conf/env/*.yaml (tests/env/test_gym.py checks they agree).
PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    "recordings": {"goal_radius": 12.5, "n_obstacles": 6},
}
# What conf/repr/*.yaml set beyond guidepipe.representations.base.Options' defaults (the same test checks).
REPR_PRESETS: dict[str, dict[str, Any]] = {"lidar": {"route": True, "pull_safety": True}}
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
            fields_of = {f.name for f in fields(cls)}
            unknown = sorted(set(values[name]) - fields_of)
            if unknown:
                raise ConfigError(
                    f"GuideLeashEnv: unknown {name} parameter(s) {unknown}; they are {sorted(fields_of)} "
                    f"(guidepipe.env.params.{cls.__name__})."
                )
            values[name] = cls(**values[name])
    params = replace(EnvParams(), **values)
    human = asdict(params.human)
    _check_values({"env": {k: v for k, v in asdict(params).items() if k != "human"}, "human": human})
    return params


def _check_values(sections: dict) -> None:
    """The CLI's range rules (guidepipe/validation.py) for the values given to the env, so that
    ``leash=-5`` or ``human={"epsilon": 1.5}`` is refused here as ``env.leash=-5`` is there."""
    from omegaconf import OmegaConf

    from guidepipe.errors import ConfigError
    from guidepipe.rules import violations
    from guidepipe.validation import RULES

    rules = tuple(r for r in RULES if r.key.split(".")[0] in sections and r.when is None)
    found = violations(OmegaConf.create(sections), rules)
    if found:
        shown = "; ".join(found).replace("env.", "")  # the env's parameters are keywords here
        raise ConfigError(
            f"GuideLeashEnv: {shown}. Pass values in these ranges (the CLI's rules, guidepipe/validation.py)."
        )


def _representation(
    name: str | None,
    params: EnvParams,
    history: int = 0,
    options: dict | None = None,
    checkpoint=None,
    dataset=None,
):
    """The features: ``name`` with the default ``repr`` options, ``options`` over them and ``history``;
    or, with ``checkpoint`` or ``dataset``, the representation that checkpoint was trained on or that
    processed dataset was built with."""
    from guidepipe.errors import ConfigError
    from guidepipe.representations import build
    from guidepipe.representations.base import Options

    if checkpoint is not None or dataset is not None:
        given = "checkpoint=" if checkpoint is not None else "dataset="
        if name is not None or history or options or (checkpoint is not None and dataset is not None):
            raise ConfigError(
                f"GuideLeashEnv: {given} brings its own representation; drop repr=, history=, "
                "repr_options= (and give only one of checkpoint= and dataset=)."
            )
        if dataset is not None:
            return _dataset_representation(dataset, params)
        from guidepipe.agents.learned import checkpoint_representation  # torch: only for a checkpoint

        return checkpoint_representation(checkpoint, params)
    known = {f.name for f in fields(Options)} - {"history"}  # history= is its own argument
    unknown = sorted(set(options or {}) - known)
    if unknown:
        hint = (
            " (the human's past moves are the keyword history=k, not a repr option)"
            if "history" in unknown
            else ""
        )
        raise ConfigError(
            f"GuideLeashEnv: unknown repr option(s) {unknown}{hint}; the options are {sorted(known)} "
            "(conf/repr/, guidepipe.representations.base.Options)."
        )
    name = name or "world"
    defaults = {**asdict(Options()), **_preset_options(name)}
    chosen = {**defaults, **(options or {}), "name": name, "history": history}
    _check_values({"repr": chosen})
    return build(chosen, params)


def _dataset_representation(dataset, params: EnvParams):
    """The representation a processed dataset (its folder, or its meta.json) was built with: the same
    options and the data's own geometry (goal radius, leash), so online features equal its obs.npy."""
    from pathlib import Path

    from guidepipe.data.raw import read_manifest
    from guidepipe.representations import from_meta

    folder = Path(dataset)
    folder = folder.parent if folder.name == "meta.json" else folder
    if not (folder / "meta.json").is_file():  # a raw dataset, data/processed itself, a typo
        from guidepipe.errors import ConfigError

        raise ConfigError(
            f"GuideLeashEnv: dataset={dataset} is not a processed dataset (no meta.json in it); give a "
            "processed dataset's folder, data/processed/<name>-<repr>-<hash>/ (guidepipe preprocess makes it)."
        )
    return from_meta(
        read_manifest(folder, kind="processed", name="meta.json").get("representation", {}), params
    )


def _preset_options(name: str) -> dict:
    """The options ``conf/repr/<name>.yaml`` sets (lidar: the route hint and the pull flags on), so ``repr="lidar"`` gives
    the pipeline's lidar features; ``REPR_PRESETS`` when conf/ is not beside the package (a wheel
    install), which gave the paper's lidar without the hint, 4 features fewer than checkpoints expect."""
    from omegaconf import OmegaConf

    from guidepipe.cli import conf_dir

    path = conf_dir() / "repr" / f"{name}.yaml"
    if not path.is_file():
        return dict(REPR_PRESETS.get(name, {}))
    preset = OmegaConf.to_container(OmegaConf.load(path))
    return {k: v for k, v in preset.items() if k not in ("name", "history")}


def _check_slots(rep, n_obstacles: int, fix: str) -> None:
    """World and egocentric features hold ``max_obstacles`` obstacles: refuse maps with more up front;
    ``fix`` says what the caller can change."""
    slots = getattr(rep.options, "max_obstacles", None)
    if "max_obstacles" in rep.uses and n_obstacles > slots:
        from guidepipe.errors import ConfigError

        raise ConfigError(
            f"GuideLeashEnv: maps with {n_obstacles} obstacles, but these {rep.name} features hold "
            f"max_obstacles={slots}; {fix}."
        )


def _observation_space(rep, params: EnvParams) -> spaces.Box:
    low, high = rep.bounds(params.step_size, params.obstacle_max)  # the range over this env's states
    return spaces.Box(low=low, high=high, dtype=np.dtype(rep.dtype))


def _draw_maps(params: EnvParams, n_obstacles: int, rng: np.random.Generator, count: int) -> State:
    """``count`` new solvable games (``maps.sample_map``, one after another from ``rng``)."""
    from guidepipe.env.maps import sample_map  # scipy: imported only when a map is drawn

    drawn = [sample_map(params, n_obstacles, rng) for _ in range(count)]
    return _games([d[0] for d in drawn], [d[1] for d in drawn], [d[2] for d in drawn])


def _games(starts, goals, obstacles) -> State:
    """``core.reset`` of games given as starts, goals and (K_i, 4) obstacle arrays (padded to one K)."""
    k = max([1, *(len(o) for o in obstacles)])
    rects = np.zeros((len(starts), k, 4))
    mask = np.zeros((len(starts), k), dtype=bool)
    for i, o in enumerate(obstacles):
        rects[i, : len(o)] = np.asarray(o, dtype=np.float64).reshape(-1, 4)
        mask[i, : len(o)] = True
    return core.reset(np.asarray(starts, dtype=np.float64), np.asarray(goals, dtype=np.float64), rects, mask)


class GuideLeashEnv(gymnasium.Env):
    """The robot (agent) leads the paper's simulated blind human on a leash to the goal."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        repr: str | None = None,
        env: str = "paper",
        n_obstacles: int | None = None,
        render_mode: str | None = None,
        history: int = 0,
        repr_options: dict | None = None,
        checkpoint: str | None = None,
        dataset: str | None = None,
        **overrides: Any,
    ):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode={render_mode!r}; supported: {self.metadata['render_modes']}")
        self.params = make_params(env, **overrides)
        if n_obstacles is not None and (
            isinstance(n_obstacles, bool) or not isinstance(n_obstacles, int | np.integer) or n_obstacles < 0
        ):
            from guidepipe.errors import ConfigError

            raise ConfigError(f"GuideLeashEnv: n_obstacles={n_obstacles!r}; it must be an integer >= 0.")
        self.n_obstacles = self.params.n_obstacles if n_obstacles is None else int(n_obstacles)
        self.render_mode = render_mode
        self.representation = _representation(repr, self.params, history, repr_options, checkpoint, dataset)
        fix = (
            f"play maps with at most that many (n_obstacles=), as the {'checkpoint' if checkpoint else 'dataset'}"
            " brings its features"
            if checkpoint is not None or dataset is not None
            else f"pass repr_options={{'max_obstacles': {self.n_obstacles}}}, or fewer n_obstacles"
        )
        _check_slots(self.representation, self.n_obstacles, fix)
        from guidepipe.representations.history import PastPositions

        self.past = PastPositions(self.representation.options.history)
        self.observation_space = _observation_space(self.representation, self.params)
        self.action_space = spaces.Discrete(N_ACTIONS)
        self.state: State | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """A new solvable map; ``options={"map": (start, goal, obstacles (K,4))}`` plays a given one."""
        super().reset(seed=seed)
        if options and "map" in options:
            self.state = self._given_map(options["map"])
        else:
            self.state = _draw_maps(self.params, self.n_obstacles, self.np_random, 1)
        self.past.reset(self.state)
        return self._obs(), self._info({})

    def _given_map(self, game) -> State:
        """The game ``(start, goal, obstacles)`` of ``reset(options={"map": ...})``, checked as drawn maps are."""
        from guidepipe.env.maps import map_problem

        start, goal, obstacles = (np.asarray(a, dtype=np.float64) for a in game)
        obstacles = obstacles.reshape(-1, 4) if obstacles.size % 4 == 0 else obstacles
        problem = map_problem(self.params, start, goal, obstacles)
        if problem is not None:
            raise ValueError(f"GuideLeashEnv.reset: the given map cannot be played: {problem}.")
        _check_slots(self.representation, len(obstacles), "give a map with at most that many obstacles")
        return _games([start], [goal], [obstacles])

    def step(self, action):
        if self.state is None:
            raise RuntimeError("GuideLeashEnv.step() called before reset().")
        if self.state.done[0]:
            raise RuntimeError(
                "GuideLeashEnv.step() called after the game ended (terminated or truncated); call reset() "
                "for a new game."
            )
        given = np.asarray(action)  # an int, or a policy's (1,) array
        if given.size != 1 or not np.issubdtype(given.dtype, np.integer):  # 1.7 or "1" played action 1
            raise ValueError(
                f"action {action!r} is not one integer of Discrete({N_ACTIONS}) (0..{N_ACTIONS - 1})."
            )
        action = given.reshape(1).astype(np.int64)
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
        return self.features_with(self.state, self.past)[0]

    def features(self, state: State) -> np.ndarray:
        """The observations of every game of ``state``: for the env's own state with the motion history
        it keeps; any other state is seen as at a game's start (its positions as its past), and the
        env's history is left as it was."""
        from guidepipe.representations.history import PastPositions

        return self.features_with(
            state, self.past if state is self.state else PastPositions(self.past.history)
        )

    def features_with(self, state: State, past) -> np.ndarray:
        """The observations of ``state`` with the motion history ``past`` (a PastPositions) holds."""
        recent = past.get(state) if past.history else None
        return np.asarray(self.representation(state, recent), dtype=self.observation_space.dtype)

    def _info(self, info: dict) -> dict:
        out = {key: bool(info[key][0]) if key in info else False for key in INFO_KEYS}
        out["is_success"] = out["success"]  # the key stable-baselines3 and friends look for
        if "human_action" in info:
            out["human_action"] = int(info["human_action"][0])
        out["t"] = int(self.state.t[0])
        return out


def register() -> None:
    """Register ``guidepipe/GuideLeash-v0`` (``import guidepipe`` does it: gym_registration.py)."""
    gym_registration.register(gymnasium)
