"""Mirror symmetries of the task, as feature permutations for data augmentation.

Mirroring the whole scene left-right (or top-bottom) maps a game to another valid game with the
LEFT/RIGHT (or UP/DOWN) actions swapped. For lidar the mirror is an exact permutation of rays plus
a sign flip of the goal offset, so a training batch can be mirrored with one gather. Each symmetry
is ``(feature_index, feature_sign, action_map)``: ``mirrored = obs[:, index] * sign`` and the
mirrored action is ``action_map[action]``.
"""

from __future__ import annotations

import numpy as np

from guidepipe.env.params import DOWN, LEFT, RIGHT, STAY, UP

Symmetry = tuple[np.ndarray, np.ndarray, np.ndarray]

SWAP_X = np.array([RIGHT, LEFT, UP, DOWN, STAY])
SWAP_Y = np.array([LEFT, RIGHT, DOWN, UP, STAY])


def lidar_symmetries(
    n_rays: int, history: int = 0, clearance: bool = False, route: bool = False, pull_safety: bool = False
) -> list[Symmetry]:
    """Identity, left-right, top-bottom and both mirrors of the lidar features (3 channels + offset,
    then the human's clearance, the route hint's two offsets, ``history`` steps of the human's
    moves, dx dy per step).

    Ray k points at angle 2 pi k / n. A left-right mirror sends angle a to pi - a (ray n/2 - k),
    a top-bottom mirror sends a to -a (ray n - k). Left-right needs an even ray count. Mirrors
    flip the sign of every x (or y) offset and move.
    """
    k = np.arange(n_rays)
    ray_maps = {"id": k, "y": (-k) % n_rays}
    if n_rays % 2 == 0:
        ray_maps["x"] = (n_rays // 2 - k) % n_rays
        ray_maps["xy"] = (n_rays // 2 + k) % n_rays
    free = 3 * n_rays + 2 + np.arange(4 if clearance else 0)  # clearance left, right, up, down
    hint = 3 * n_rays + 2 + len(free) + np.arange(0, 4 if route else 0, 2)  # x index of each route offset
    after_hint = 3 * n_rays + 2 + len(free) + 2 * len(hint)
    axes = after_hint + np.arange(4 if pull_safety else 0)  # pull safety: safe run per axis ...
    taut = after_hint + len(axes) + np.arange(5 if pull_safety else 0)  # ... unsafe leash per move
    moves = after_hint + len(axes) + len(taut) + np.arange(0, 2 * history, 2)  # x index of each move
    vectors = np.concatenate([[3 * n_rays], hint, moves])  # x index of every 2-D offset
    size = after_hint + len(axes) + len(taut) + 2 * history
    out = []
    for name, rays in ray_maps.items():
        index = np.concatenate([rays + c * n_rays for c in range(3)] + [np.arange(3 * n_rays, size)])
        sign = np.ones(size, dtype=np.float32)
        actions = np.arange(5)
        if "x" in name:
            sign[vectors] = -1.0
            actions = SWAP_X[actions]
        if "y" in name:
            sign[vectors + 1] = -1.0
            actions = SWAP_Y[actions]
        if len(free):  # a mirror swaps the clearance of the directions it swaps, like the actions
            index[free] = free[0] + actions[:4]
        if len(axes):  # and the pull flags, per axis and per move
            index[axes] = axes[0] + actions[:4]
            index[taut] = taut[0] + actions
        out.append((index, sign, actions))
    return out


def symmetries(meta: dict) -> list[Symmetry] | None:
    """The mirror symmetries of a representation described by its ``meta()``, or None if not known."""
    if meta.get("name") == "lidar":
        options = meta["options"]
        return lidar_symmetries(
            int(options["n_rays"]),
            int(options.get("history", 0)),
            bool(options.get("human_clearance", False)),
            bool(options.get("route", False)),
            bool(options.get("pull_safety", False)),
        )
    return None
