"""The route hint (``repr.route``): where the map's shortest clear path from the human leads.

The guide of a recorded or scripted game sees the whole map; lidar reaches 133 units and nothing
behind an obstacle, so a lidar policy cannot tell which way round an obstacle the goal lies, and on
the recordings it learns to walk straight away from the human instead (README, measured). The hint
gives the policy the map knowledge its demonstrator had: the "carrot", the point ``leash + AHEAD``
along the human's planned path (the planner of the scripted guide, guidepipe.env.planning, with
the expert's clearance, without its leash-pull costs), as two offsets scaled by the leash:
``(carrot - robot) / leash`` and ``(carrot - human) / leash`` (4 features, x then y).

Distance fields are planned once per map (a Dijkstra over the lattice anchored at the goal centre,
~15 ms) and cached by the map's bytes, so preprocessing plans each recorded map once and evaluation
each suite map once, whichever agents play it. The hint is a pure function of the state: a cache
hit gives exactly the features a fresh plan gives.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from guidepipe.env import planning
from guidepipe.env.params import EnvParams, State

N_FEATURES = 4
CLEARANCE = 8.0  # the scripted expert's planning clearance
AHEAD = 8.0  # the scripted expert's carrot distance beyond the leash
MAP_CACHE = 1024  # single-map fields kept (about 1 MB each on the paper's 400 x 300 map)
BATCH_CACHE = 4  # combined fields of recent batches (one per evaluation suite)

_maps: OrderedDict[bytes, planning.FieldBatch] = OrderedDict()
_batches: OrderedDict[bytes, tuple[planning.FieldBatch, dict[bytes, int]]] = OrderedDict()


def _lru_put(cache: OrderedDict, key: bytes, value, limit: int) -> None:
    cache[key] = value
    cache.move_to_end(key)
    while len(cache) > limit:
        cache.popitem(last=False)


def _map_keys(params: EnvParams, state: State) -> tuple[np.ndarray, np.ndarray]:
    """(unique map rows (U,D), inverse (B,)): a map is its goal and its masked obstacles."""
    mask = np.asarray(state.obstacle_mask, dtype=bool)
    rects = np.where(mask[..., None], np.asarray(state.obstacles, dtype=np.float64), 0.0)
    rows = np.concatenate(
        [np.asarray(state.goal, dtype=np.float64), rects.reshape(len(mask), -1), mask], axis=1
    )
    unique, inverse = np.unique(rows, axis=0, return_inverse=True)
    return unique, inverse.reshape(-1)


def _plan(params: EnvParams, goal: np.ndarray, rects: np.ndarray) -> planning.FieldBatch:
    key = repr(params).encode() + goal.tobytes() + rects.tobytes()
    if key in _maps:
        _maps.move_to_end(key)
        return _maps[key]
    mask = np.ones((1, len(rects)), dtype=bool)
    fields = planning.plan_batch(params, goal[None], goal[None], rects[None], mask, CLEARANCE, pulls=False)
    _lru_put(_maps, key, fields, MAP_CACHE)
    return fields


def fields_for(params: EnvParams, state: State) -> planning.FieldBatch:
    """One field per game of ``state`` (games on the same map share theirs)."""
    unique, inverse = _map_keys(params, state)
    where = _cached(repr(params).encode(), unique)
    if where is None:
        k = (unique.shape[1] - 2) // 5  # goal (2), then K rectangles (4K), then K mask flags
        parts = []
        for row in unique:
            rects = row[2 : 2 + 4 * k].reshape(k, 4)[row[2 + 4 * k :] > 0.5]
            parts.append(_plan(params, row[:2], rects))
        combined = _concatenate(parts)
        index = {row.tobytes(): i for i, row in enumerate(unique)}
        _lru_put(_batches, repr(params).encode() + unique.tobytes(), (combined, index), BATCH_CACHE)
        where = combined, np.arange(len(unique))
    combined, rows = where
    game = rows[inverse]
    return planning.FieldBatch(
        x0=combined.x0[game],
        y0=combined.y0[game],
        nx=combined.nx[game],
        ny=combined.ny[game],
        offset=combined.offset[game],
        dist=combined.dist,
        next=combined.next,
        points=combined.points,
        spacing=combined.spacing,
    )


def _cached(params_key: bytes, unique: np.ndarray) -> tuple[planning.FieldBatch, np.ndarray] | None:
    """A cached batch holding every map of ``unique``, and where they are in it: a suite's batch
    also serves any subset of its games (the lookahead simulates ever-changing subsets)."""
    for key, (combined, index) in reversed(_batches.items()):
        if not key.startswith(params_key):
            continue
        rows = [index.get(row.tobytes()) for row in unique]
        if None not in rows:
            _batches.move_to_end(key)
            return combined, np.array(rows, dtype=np.int64)
    return None


def _concatenate(parts: list[planning.FieldBatch]) -> planning.FieldBatch:
    """Single-map fields as one batch (node indices shifted by each part's offset)."""
    sizes = np.array([len(p.dist) for p in parts], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    return planning.FieldBatch(
        x0=np.concatenate([p.x0 for p in parts]),
        y0=np.concatenate([p.y0 for p in parts]),
        nx=np.concatenate([p.nx for p in parts]),
        ny=np.concatenate([p.ny for p in parts]),
        offset=offsets,
        dist=np.concatenate([p.dist for p in parts]),
        next=np.concatenate([p.next + o for p, o in zip(parts, offsets, strict=True)]),
        points=np.concatenate([p.points for p in parts]),
        spacing=parts[0].spacing,
    )


def route_hint(params: EnvParams, state: State) -> np.ndarray:
    """(B, 4) float32: ``(carrot - robot) / leash`` and ``(carrot - human) / leash``."""
    human = np.asarray(state.human, dtype=np.float64)
    robot = np.asarray(state.robot, dtype=np.float64)
    fields = fields_for(params, state)
    carrot = planning.carrot(
        params,
        fields,
        human,
        np.asarray(state.goal, dtype=np.float64),
        np.asarray(state.obstacles, dtype=np.float64),
        np.asarray(state.obstacle_mask, dtype=bool),
        AHEAD,
        params.radius,
    )
    # Off the field (a player left the map in a recording): aim at the goal centre.
    carrot = np.where(np.isfinite(carrot), carrot, np.asarray(state.goal, dtype=np.float64))
    out = np.concatenate([carrot - robot, carrot - human], axis=1) / params.leash
    return out.astype(np.float32)


def clear_cache() -> None:
    _maps.clear()
    _batches.clear()
