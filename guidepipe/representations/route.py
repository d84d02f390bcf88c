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
from dataclasses import replace

import numpy as np

from guidepipe.env import planning
from guidepipe.env.params import EnvParams, State

N_FEATURES = 4
CLEARANCE = 8.0  # the scripted expert's planning clearance
AHEAD = 8.0  # the scripted expert's carrot distance beyond the leash
MAP_CACHE = 1024  # single-map fields kept (about 1 MB each on the paper's 400 x 300 map)
BATCH_CACHE = 4  # combined fields of recent batches (one per evaluation suite)

CARROT_CACHE = 200_000  # carrots kept by (map, human position); about 30 MB when full

_maps: OrderedDict[bytes, planning.FieldBatch] = OrderedDict()
_batches: OrderedDict[bytes, tuple[planning.FieldBatch, dict[bytes, int]]] = OrderedDict()
# A carrot depends on the map and the human's spot only, and the human stands still while the leash
# is slack and walks the same spots in every agent's game of a suite: 70% of an evaluation's hints
# repeat one already computed. Keys are (map id, x, y); map ids name (params, map row) pairs.
_map_ids: dict[bytes, int] = {}
_unique_rows: OrderedDict[bytes, tuple[np.ndarray, np.ndarray]] = OrderedDict()
_carrots: dict[tuple[int, float, float], tuple[float, float]] = {}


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
    key = bytes(str(rows.shape), "ascii") + rows.tobytes()  # the same games step after step: sorted once
    if key not in _unique_rows:
        unique, inverse = np.unique(rows, axis=0, return_inverse=True)
        _lru_put(_unique_rows, key, (unique, inverse.reshape(-1)), BATCH_CACHE)
    _unique_rows.move_to_end(key)
    return _unique_rows[key]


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
    carrot = _carrots_of(params, state, human)
    # Off the field (a player left the map in a recording): aim at the goal centre.
    carrot = np.where(np.isfinite(carrot), carrot, np.asarray(state.goal, dtype=np.float64))
    out = np.concatenate([carrot - robot, carrot - human], axis=1) / params.leash
    return out.astype(np.float32)


def _carrots_of(params: EnvParams, state: State, human: np.ndarray) -> np.ndarray:
    """(B, 2) each game's carrot: from the cache where this map and spot were planned before, else
    planned for the games that need it (a game's carrot does not depend on the rest of the batch)."""
    unique, inverse = _map_keys(params, state)
    params_key = repr(params).encode()
    ids = [_map_ids.setdefault(params_key + row.tobytes(), len(_map_ids)) for row in unique]
    keys = list(
        zip(np.asarray(ids)[inverse].tolist(), human[:, 0].tolist(), human[:, 1].tolist(), strict=True)
    )
    found = [_carrots.get(key) for key in keys]
    missing = np.array([i for i, c in enumerate(found) if c is None], dtype=np.int64)
    out = np.empty((len(keys), 2))
    if len(missing) < len(keys):
        hit = np.array([i for i, c in enumerate(found) if c is not None], dtype=np.int64)
        out[hit] = [found[i] for i in hit]
    if len(missing):
        whole = fields_for(params, state)  # the batch's fields (cached per suite), then its missing games
        per_game = {k: getattr(whole, k)[missing] for k in ("x0", "y0", "nx", "ny", "offset")}
        planned = planning.carrot(
            params,
            replace(whole, **per_game),
            human[missing],
            np.asarray(state.goal, dtype=np.float64)[missing],
            np.asarray(state.obstacles, dtype=np.float64)[missing],
            np.asarray(state.obstacle_mask, dtype=bool)[missing],
            AHEAD,
            params.radius,
        )
        out[missing] = planned
        if len(_carrots) + len(missing) > CARROT_CACHE:
            _carrots.clear()
        _carrots.update(zip((keys[i] for i in missing), map(tuple, planned.tolist()), strict=True))
    return out


def clear_cache() -> None:
    _maps.clear()
    _batches.clear()
    _map_ids.clear()
    _carrots.clear()
    _unique_rows.clear()
