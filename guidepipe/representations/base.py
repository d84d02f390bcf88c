"""What every representation shares: its options, the env geometry it was built for, metadata.

A representation is a pure function of a batched ``State`` with a fixed output shape. The same
object computes features offline (preprocess, over recorded frames) and online (evaluation, on the
live batch), so both see exactly the same numbers. Its geometry (map size, disc radii, leash) is
frozen when it is built and stored in its metadata; a checkpoint's representation is rebuilt from
that metadata, not from the evaluation env (see ``guidepipe.representations.from_meta``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any, ClassVar

import numpy as np

from guidepipe.env.params import EnvParams, HumanParams, State
from guidepipe.errors import GuidepipeError
from guidepipe.representations.clearance import N_FEATURES as CLEARANCE_FEATURES
from guidepipe.representations.clearance import human_clearance
from guidepipe.representations.history import COLUMNS, FEATURES_PER_STEP, motion_features
from guidepipe.representations.pull_safety import N_FEATURES as PULL_FEATURES
from guidepipe.representations.pull_safety import pull_safety
from guidepipe.representations.route import N_FEATURES as ROUTE_FEATURES
from guidepipe.representations.route import route_hint

# 2: lidar rays see through the goal / human disc they start in; 3: off the map, from its border;
# 4: lidar rays along an obstacle's face or the border read alike on either side (exact mirrors)
SCHEMA_VERSION = 4


# The appended-feature options, newer than some stored metadata: missing means the default.
OPTIONAL = ("history", "human_clearance", "route", "pull_safety")
# Geometry's fields that are the human's, not the env's (EnvParams.human)
HUMAN_RULES = ("follow_steps", "taut_margin")


def default_human_rules(step_size: float) -> dict[str, float]:
    """HUMAN_RULES at HumanParams' defaults on an env of ``step_size`` (EnvParams resolves the margin)."""
    params = EnvParams(step_size=float(step_size))
    return {"follow_steps": float(params.human.follow_steps), "taut_margin": float(params.taut_margin)}


@dataclass(frozen=True)
class Options:
    """The ``repr`` config section (guidepipe.config.ReprConfig) minus the name."""

    n_rays: int = 360
    max_range: float = 400.0 / 3.0
    pixel_width: int = 100
    pixel_height: int = 75
    max_obstacles: int = 6
    history: int = 0  # steps of motion history appended to the features (guidepipe.representations.history)
    # the human's free run along each axis appended (guidepipe.representations.clearance)
    human_clearance: bool = False
    # where the map's shortest clear path from the human leads (guidepipe.representations.route)
    route: bool = False
    # which leash pulls would walk the human into an obstacle (guidepipe.representations.pull_safety)
    pull_safety: bool = False

    @classmethod
    def from_cfg(cls, cfg_like: Any) -> Options:
        """Read the fields of a ReprConfig-like object (dataclass, DictConfig or dict)."""
        values = {}
        for f in fields(cls):
            value = cfg_like.get(f.name) if isinstance(cfg_like, dict) else getattr(cfg_like, f.name, None)
            if value is None and f.name in OPTIONAL:
                value = f.default
            if value is None:
                raise GuidepipeError(
                    f"repr.{f.name} is missing from the representation config; set it (default {f.default})."
                )
            try:
                if f.type == "bool":
                    if not isinstance(value, bool | int | np.integer):
                        raise TypeError
                    values[f.name] = bool(value)
                else:
                    values[f.name] = int(value) if f.type == "int" else float(value)
            except (TypeError, ValueError):
                raise GuidepipeError(f"repr.{f.name}={value!r} is not a number; give a {f.type}.") from None
        options = cls(**values)
        options.validate()
        return options

    def validate(self) -> None:
        checks = {
            "n_rays": self.n_rays >= 1,
            "max_range": np.isfinite(self.max_range) and self.max_range > 0,
            "pixel_width": self.pixel_width >= 1,
            "pixel_height": self.pixel_height >= 1,
            "max_obstacles": self.max_obstacles >= 0,
            "history": self.history >= 0,
        }
        for key, ok in checks.items():
            if not ok:
                raise GuidepipeError(
                    f"repr.{key}={getattr(self, key)!r} is out of range: n_rays, pixel_width and "
                    "pixel_height must be >= 1, max_range > 0, max_obstacles >= 0 and history >= 0."
                )


@dataclass(frozen=True)
class Reach:
    """How far a state's positions reach (``Representation.bounds``): the map ``span`` (width,
    height; the features divide positions by it), a player's ``step`` and the largest obstacle
    ``side`` per axis."""

    span: np.ndarray
    step: float
    side: np.ndarray

    @property
    def player(self) -> np.ndarray:
        """The farthest a player's coordinate gets from the map's origin: a step past its border."""
        return self.span + self.step


@dataclass(frozen=True)
class Geometry:
    """The env geometry a representation depends on, taken from EnvParams when it is built."""

    width: float
    height: float
    radius: float
    goal_radius: float
    leash: float
    step_size: float = 2.0
    wall_margin: float = 0.0
    # the human's rules the pull flags simulate (its follow run, its taut leash); None: the defaults
    # (HumanParams'), which is also what data made before they were stored was computed with
    follow_steps: float | None = None
    taut_margin: float | None = None

    def __post_init__(self) -> None:  # the defaults resolved, so the metadata names the rules
        for key, value in default_human_rules(self.step_size).items():
            if getattr(self, key) is None:
                object.__setattr__(self, key, value)

    @classmethod
    def from_params(cls, params: EnvParams) -> Geometry:
        env = {f.name: float(getattr(params, f.name)) for f in fields(cls) if f.name not in HUMAN_RULES}
        return cls(
            **env, follow_steps=float(params.human.follow_steps), taut_margin=float(params.taut_margin)
        )

    def env_params(self) -> EnvParams:
        """EnvParams carrying this geometry and the human's rules (for the renderer and the planners)."""
        env = {k: v for k, v in asdict(self).items() if k not in HUMAN_RULES}
        rules = HumanParams(follow_steps=int(self.follow_steps), taut_margin=float(self.taut_margin))
        return EnvParams(**env, human=rules)


class Representation:
    """Base class: subclasses set the class attributes and implement ``shape`` and ``__call__``."""

    name: ClassVar[str] = ""
    dtype: ClassVar[type] = np.float32
    uses: ClassVar[tuple[str, ...]] = ()  # options that change the features (compared by check_compatible)
    geometry_fields: ClassVar[tuple[str, ...]] = ("width", "height")
    layout: ClassVar[str] = ""  # one line describing the feature order, stored in the metadata

    def __init__(self, options: Options, geometry: Geometry) -> None:
        options.validate()
        self.options = options
        self.geometry = geometry
        self._setup()
        if any(getattr(options, key) for key in OPTIONAL) and len(self.frame_shape()) != 1:
            on = [f"repr.{key}={getattr(options, key)}" for key in OPTIONAL if getattr(options, key)]
            off = {"history": "0", "human_clearance": "false", "route": "false", "pull_safety": "false"}
            fix = " ".join(f"repr.{key}={off[key]}" for key in OPTIONAL if getattr(options, key))
            raise GuidepipeError(
                f"{' and '.join(on)} {'appends' if len(on) == 1 else 'append'} flat features, but "
                f"{self.name} features are images of shape {self.frame_shape()}; add {fix} for "
                f"{self.name}, or use a flat repr (lidar, world, egocentric)."
            )

    def _setup(self) -> None:
        """Precompute constants (ray directions, pixel grids)."""

    def frame_shape(self) -> tuple[int, ...]:
        """Shape of the features of one frame (without the motion history)."""
        raise NotImplementedError

    def frame_features(self, state: State) -> np.ndarray:
        """Features of the current frame, ``(B, *frame_shape())``."""
        raise NotImplementedError

    def frame_bounds(self, reach: Reach) -> tuple[np.ndarray, np.ndarray]:
        """Lowest and highest value of each frame feature, flat, over the states ``reach`` allows."""
        raise NotImplementedError

    def bounds(self, step: float | None = None, side: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(low, high)`` of the features, shape ``self.shape``: gymnasium's observation Box. They
        hold for every state of the geometry's map (a checkpoint plays only on its own map size,
        ``from_meta``) whose goal and obstacle corners lie on it, whose obstacle sides are at most
        ``side`` (default: the map's size; the env's ``obstacle_max`` may exceed it) and whose players
        move ``step`` per move (default: the geometry's), the human at most one step off the map
        (its colliding step into the border ends a game there). Conservative where the extreme
        depends on the dynamics (the leash's tension)."""
        g, o = self.geometry, self.options
        span = np.array([g.width, g.height])
        reach = Reach(
            span=span,
            step=g.step_size if step is None else float(step),
            side=span if side is None else np.full(2, float(side)),
        )
        low, high = self.frame_bounds(reach)
        lows, highs = [np.ravel(low)], [np.ravel(high)]
        appended = []
        if o.human_clearance:
            appended.append((np.zeros(CLEARANCE_FEATURES), np.ones(CLEARANCE_FEATURES)))
        if o.route:  # the carrot is a point of the map; a player is at most a step off it
            offset = np.tile(span + reach.step, 2) / g.leash
            appended.append((-offset, offset))
        if o.pull_safety:
            appended.append((np.zeros(PULL_FEATURES), np.ones(PULL_FEATURES)))
        if o.history:  # the human moves one step at most
            offset = np.full(2 * o.history, reach.step / g.step_size)
            appended.append((-offset, offset))
        for lo, hi in appended:
            lows.append(lo)
            highs.append(hi)
        shape = self.shape
        return (
            np.concatenate(lows).reshape(shape).astype(self.dtype),
            np.concatenate(highs).reshape(shape).astype(self.dtype),
        )

    @property
    def extras(self) -> int:
        """Number of features appended to the frame's own: human clearance, route hint, pull flags,
        motion history."""
        o = self.options
        return (
            CLEARANCE_FEATURES * o.human_clearance
            + ROUTE_FEATURES * o.route
            + PULL_FEATURES * o.pull_safety
            + FEATURES_PER_STEP * o.history
        )

    @property
    def shape(self) -> tuple[int, ...]:
        own = self.frame_shape()
        return (own[0] + self.extras,) if self.extras else own

    def __call__(self, state: State, past: np.ndarray | None = None) -> np.ndarray:
        """Features of ``state``; with ``repr.history > 0`` also the moves since ``past`` (B, history, 4)
        positions, oldest first (guidepipe.representations.history)."""
        own = self.frame_features(state)
        g, o = self.geometry, self.options
        parts = [own]
        if o.human_clearance:
            parts.append(human_clearance(state, g.radius, g.wall_margin, g.width, g.height, o.max_range))
        if o.route:
            parts.append(route_hint(g.env_params(), state))
        if o.pull_safety:
            parts.append(pull_safety(g.env_params(), state))
        if o.history:
            if past is None or np.shape(past) != (state.batch_size, o.history, COLUMNS):
                raise GuidepipeError(
                    f"the {self.name} representation has repr.history={o.history} and needs the past "
                    f"positions, shape ({state.batch_size}, {o.history}, {COLUMNS}); got "
                    f"{None if past is None else np.shape(past)}. Keep them with "
                    "guidepipe.representations.history.PastPositions."
                )
            parts.append(motion_features(state, past, g.step_size))
        if len(parts) == 1:
            return own
        return np.concatenate([p.astype(own.dtype, copy=False) for p in parts], axis=1)

    def meta(self) -> dict:
        """JSON-serialisable description, enough for ``from_meta`` to rebuild this representation."""
        return {
            "schema_version": SCHEMA_VERSION,
            "name": self.name,
            "shape": list(self.shape),
            "dtype": np.dtype(self.dtype).name,
            "options": asdict(self.options),
            "uses": list(self.uses),
            "geometry": {
                key: getattr(self.geometry, key)
                for key in self.geometry_fields + self._extra_geometry_fields()
            },
            "layout": self.full_layout(),
        }

    def full_layout(self) -> str:
        """``layout`` followed by the appended features, in the order ``__call__`` appends them."""
        o, parts = self.options, [self.layout]
        if o.human_clearance:
            parts.append("human clearance LEFT, RIGHT, UP, DOWN (4, / max_range, capped at 1)")
        if o.route:
            parts.append("route hint: carrot - robot, carrot - human (4, / leash)")
        if o.pull_safety:
            parts.append(
                "pull safety: safe run LEFT, RIGHT, UP, DOWN; unsafe taut leash after each move (4 + 5, 0/1)"
            )
        if o.history:
            parts.append(
                f"human dx, dy of each of its last {o.history} steps, newest first ({2 * o.history}, / step)"
            )
        return "; then ".join(parts)

    def _extra_geometry_fields(self) -> tuple[str, ...]:
        extra = ("radius", "wall_margin", "width", "height") if self.options.human_clearance else ()
        extra += ("step_size",) if self.options.history else ()
        if self.options.route or self.options.pull_safety:  # the planner's lattice, discs, goal, leash
            extra += ("width", "height", "radius", "wall_margin", "step_size", "leash", "goal_radius")
        if self.options.pull_safety:  # the run the flags simulate and when the leash pulls
            extra += HUMAN_RULES
        extra = tuple(dict.fromkeys(extra))
        return tuple(k for k in extra if k not in self.geometry_fields)

    def __repr__(self) -> str:
        used = ", ".join(f"{key}={getattr(self.options, key)}" for key in (*self.uses, *OPTIONAL))
        return f"{type(self).__name__}({used}) -> {self.shape} {np.dtype(self.dtype).name}"


def pack_obstacles(state: State, slots: int) -> tuple[np.ndarray, np.ndarray]:
    """Real obstacles moved to the front and padded (or cut) to ``slots``: ``(B,slots,4)``, ``(B,slots)``.

    Padding slots are zeros with mask False. More real obstacles than slots is an error, since
    dropping one would hide it from the agent.
    """
    rects = np.asarray(state.obstacles, dtype=np.float64)
    mask = np.asarray(state.obstacle_mask, dtype=bool)
    batch, k = mask.shape
    counts = mask.sum(axis=1)
    if batch and counts.max() > slots:
        raise GuidepipeError(
            f"a state has {int(counts.max())} obstacles but repr.max_obstacles={slots}; "
            f"set repr.max_obstacles to at least {int(counts.max())} (and re-run preprocess)."
        )
    order = np.argsort(~mask, axis=1, kind="stable")[:, : min(k, slots)]
    out = np.zeros((batch, slots, 4))
    out_mask = np.zeros((batch, slots), dtype=bool)
    take = order.shape[1]
    out_mask[:, :take] = np.take_along_axis(mask, order, axis=1)
    out[:, :take] = np.take_along_axis(rects, order[..., None], axis=1)
    out[~out_mask] = 0.0
    return out, out_mask
