"""State representations: ``obs = rep(state)`` with one code path offline and online (DESIGN.md section 5).

- ``world``: positions of robot, human, goal and obstacles, scaled by the map size.
- ``egocentric``: vectors from the robot to the human, the goal and each obstacle; leash tension.
- ``pixel``: a top-down RGB render, channels first, uint8.
- ``lidar``: 3 channels x ``n_rays`` ray distances from the robot, plus the goal offset.

``build(cfg.repr, params)`` makes one for an env; ``rep.meta()`` goes into processed datasets and
checkpoints; ``from_meta(meta, params)`` rebuilds it for the live env and ``check_compatible``
refuses to mix features of two different representations.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

import numpy as np

from guidepipe.env.params import STAY, EnvParams, State
from guidepipe.errors import GuidepipeError
from guidepipe.representations.base import (
    OPTIONAL,
    SCHEMA_VERSION,
    Geometry,
    Options,
    Representation,
    default_human_rules,
)
from guidepipe.representations.egocentric import Egocentric
from guidepipe.representations.lidar import Lidar
from guidepipe.representations.pixel import Pixel
from guidepipe.representations.world import World

REGISTRY: dict[str, type[Representation]] = {cls.name: cls for cls in (World, Egocentric, Pixel, Lidar)}


def options_read(name: str, options: Any) -> tuple[str, ...]:
    """The repr options that features of representation ``name`` depend on, given ``options`` (a
    mapping): its own (``uses``), the appended-feature switches (``OPTIONAL``), and what an appended
    feature reads (the human's clearance is measured up to ``max_range``)."""
    own = REGISTRY[name].uses if name in REGISTRY else tuple(asdict(Options()))
    appended = ("max_range",) if options.get("human_clearance") and "max_range" not in own else ()
    return (*own, *appended, *OPTIONAL)


def settings_read(name: str, options: Any) -> dict:
    """``{"name", "options"}`` with the options ``options_read`` names, absent ones at their defaults:
    what tells two representations' features apart (a comparison row, a report label)."""
    given = {**asdict(Options()), **options}
    return {"name": name, "options": {k: given[k] for k in dict.fromkeys(options_read(name, given))}}


NAMES = tuple(REGISTRY)
# Geometry the live env must share with a rebuilt representation; the goal radius and the leash
# may differ (a representation keeps the ones of the data it was trained on).
MUST_MATCH = ("width", "height", "radius")

__all__ = [
    "NAMES",
    "REGISTRY",
    "SCHEMA_VERSION",
    "Geometry",
    "Options",
    "Representation",
    "build",
    "check_compatible",
    "from_meta",
    "states_from_arrays",
]


def _lookup(name: str) -> type[Representation]:
    if name not in REGISTRY:
        raise GuidepipeError(
            f"unknown representation repr.name={name!r}; choose one of {', '.join(NAMES)} (e.g. repr=lidar)."
        )
    return REGISTRY[name]


def build(cfg_like: Any, params: EnvParams) -> Representation:
    """The representation named by ``cfg_like.name`` with the options of ``cfg_like`` for env ``params``."""
    name = cfg_like.get("name") if isinstance(cfg_like, dict) else getattr(cfg_like, "name", None)
    cls = _lookup(str(name))
    return cls(Options.from_cfg(cfg_like), Geometry.from_params(params))


def from_meta(meta: dict, params: EnvParams) -> Representation:
    """Rebuild the representation described by ``meta`` (from ``rep.meta()``) to run on env ``params``.

    Options and geometry come from ``meta``, so features are computed exactly as when the data was
    made; ``params`` must agree on the map size and player radius (else a GuidepipeError).
    """
    missing = [
        key for key in ("schema_version", "name", "shape", "dtype", "options", "geometry") if key not in meta
    ]
    if missing:
        raise GuidepipeError(
            f"representation metadata lacks {', '.join(missing)}; it was not written by rep.meta(). "
            "Re-run preprocess (and train) to get complete metadata."
        )
    if meta["schema_version"] != SCHEMA_VERSION:
        raise GuidepipeError(
            f"representation metadata has schema_version {meta['schema_version']}, this guidepipe reads "
            f"{SCHEMA_VERSION}; re-run preprocess and train with this version."
        )
    cls = _lookup(meta["name"])
    live = Geometry.from_params(params)
    for key in MUST_MATCH:
        if key in meta["geometry"] and float(meta["geometry"][key]) != getattr(live, key):
            raise GuidepipeError(
                f"the {meta['name']} representation was built for env.{key}={meta['geometry'][key]} but the "
                f"env now has {key}={getattr(live, key)}; evaluate on an env with {key}={meta['geometry'][key]}."
            )
    geometry = Geometry(**{**asdict(live), **{k: float(v) for k, v in geometry_read(meta).items()}})
    rep = cls(Options.from_cfg(meta["options"]), geometry)
    check_compatible(meta, rep.meta())
    return rep


def geometry_read(meta: dict) -> dict:
    """``meta``'s geometry, with the human's rules filled in where pull flags were computed before
    they were stored: the defaults (HumanParams), which that code simulated whatever the human."""
    geometry = {k: v for k, v in (meta.get("geometry") or {}).items() if v is not None}
    if (meta.get("options") or {}).get("pull_safety"):
        step_size = geometry.get("step_size", EnvParams().step_size)
        geometry = {**default_human_rules(step_size), **geometry}
    return geometry


def _differences(meta_a: dict, meta_b: dict) -> list[str]:
    diffs = []
    for key in ("schema_version", "name", "shape", "dtype"):
        if meta_a.get(key) != meta_b.get(key):
            diffs.append(f"{key}: {meta_a.get(key)!r} vs {meta_b.get(key)!r}")
    if diffs and meta_a.get("name") != meta_b.get("name"):
        return diffs
    name, options_a, options_b = meta_a.get("name"), meta_a.get("options", {}), meta_b.get("options", {})
    read = (*options_read(name, options_a), *options_read(name, options_b)) if name in REGISTRY else OPTIONAL
    for key in dict.fromkeys(read):  # either side's (a clearance on one side reads max_range)
        a, b = options_a.get(key, 0), options_b.get(key, 0)
        if a != b:
            diffs.append(f"options.{key}: {a!r} vs {b!r}")
    geom_a, geom_b = geometry_read(meta_a), geometry_read(meta_b)
    for key in sorted(set(geom_a) | set(geom_b)):
        if geom_a.get(key) != geom_b.get(key):
            diffs.append(f"geometry.{key}: {geom_a.get(key)!r} vs {geom_b.get(key)!r}")
    return diffs


def check_compatible(meta_a: dict, meta_b: dict) -> None:
    """Raise GuidepipeError naming every differing field if features of ``a`` and ``b`` would not mix."""
    diffs = _differences(meta_a, meta_b)
    if diffs:
        raise GuidepipeError(
            f"representations differ ({'; '.join(diffs)}): a model or dataset made with one cannot use "
            "features of the other. Use the repr the data and checkpoint were made with, or re-run "
            "preprocess and train with the new one."
        )


def _array(name: str, value: Any, shape: tuple, dtype=np.float64) -> np.ndarray:
    array = np.asarray(value, dtype=dtype)
    if array.ndim != len(shape) or any(
        s is not None and s != a for s, a in zip(shape, array.shape, strict=True)
    ):
        raise GuidepipeError(
            f"{name} has shape {array.shape}, expected {tuple('B' if s is None else s for s in shape)}."
        )
    if dtype is np.float64 and not np.all(np.isfinite(array)):
        raise GuidepipeError(f"{name} holds NaN or infinite values; fix or drop those frames.")
    return array


def states_from_arrays(robot, human, goal, obstacles, obstacle_mask) -> State:
    """A State from stacked frame arrays (B,2), (B,2), (B,2), (B,K,4), (B,K) (e.g. recorded frames).

    ``goal``, ``obstacles`` and ``obstacle_mask`` may also be given once for all frames ((2,),
    (K,4), (K,)). The simulator's counters and the human model's memory are zeros: no
    representation reads them.
    """
    robot = _array("robot", robot, (None, 2))
    n = robot.shape[0]
    human = _array("human", human, (n, 2))
    goal = np.broadcast_to(
        _array("goal", goal, (2,)) if np.ndim(goal) == 1 else _array("goal", goal, (n, 2)), (n, 2)
    )
    if np.ndim(obstacles) == 2:
        obstacles = np.broadcast_to(obstacles, (n, *np.shape(obstacles)))
        obstacle_mask = np.broadcast_to(obstacle_mask, (n, *np.shape(obstacle_mask)))
    obstacles = _array("obstacles", obstacles, (n, None, 4))
    obstacle_mask = _array("obstacle_mask", obstacle_mask, (n, obstacles.shape[1]), dtype=bool)
    return State(
        robot=robot,
        human=human,
        goal=np.ascontiguousarray(goal),
        obstacles=np.ascontiguousarray(obstacles),
        obstacle_mask=np.ascontiguousarray(obstacle_mask),
        t=np.zeros(n, dtype=np.int64),
        done=np.zeros(n, dtype=bool),
        follow_left=np.zeros(n, dtype=np.int64),
        follow_action=np.full(n, STAY, dtype=np.int64),
    )
