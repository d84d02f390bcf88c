"""The raw dataset schema (``data/raw/<name>/``) and checks that name the file, column and row.

``frames.parquet``: one row per frame. Positions are the state BEFORE the frame's actions; the
actions, flags and reward are those of the frame (so a frame is one transition's first half:
``(state, robot_action, reward, terminal)``). ``maps.parquet``: one row per episode with the goal
centre and the obstacles as ``obs_K_x/y/w/h`` columns padded to the largest count, with
``n_obstacles`` saying how many are real. ``manifest.json``: see ``guidepipe.data.raw``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from guidepipe.env.params import RewardWeights
from guidepipe.errors import GuidepipeError

REWARD_TERMS = tuple(RewardWeights.__dataclass_fields__)  # goal, human_collision, robot_collision, step

SCHEMA_VERSION = 1
EPISODE_MAX = np.iinfo(np.int32).max  # episode ids and steps are stored as int32
# Raw and processed files are made by guidepipe, but another tool may write them too (a recorder).
REMAKE = (
    "The file is corrupted or another tool wrote it: delete the dataset folder and make the dataset again, "
    'or fix the tool that wrote it (docs/reference.md, "Data files, for code that reads them", lists the columns and dtypes).'
)

FRAME_COLUMNS: dict[str, str] = {
    "episode": "int32",
    "t": "int32",
    "robot_x": "float64",
    "robot_y": "float64",
    "human_x": "float64",
    "human_y": "float64",
    "robot_action": "int8",
    "human_action": "int8",
    "robot_bumped": "bool",
    "human_collision": "bool",
    "success": "bool",
    "dragged": "bool",
    "reward": "float32",
    "terminal": "bool",
    "truncated": "bool",
    "skill": "int8",  # scripted data: index into collect.skills; -1 for recorded games
}
MAP_BASE_COLUMNS: dict[str, str] = {
    "episode": "int32",
    "goal_x": "float64",
    "goal_y": "float64",
    "n_obstacles": "int32",
}
OBSTACLE_FIELDS = ("x", "y", "w", "h")


def obstacle_columns(k: int) -> list[str]:
    """``obs_0_x, obs_0_y, obs_0_w, obs_0_h, obs_1_x, ...`` for ``k`` obstacle slots."""
    return [f"obs_{i}_{f}" for i in range(k) for f in OBSTACLE_FIELDS]


def map_columns(k: int) -> dict[str, str]:
    return {**MAP_BASE_COLUMNS, **{c: "float64" for c in obstacle_columns(k)}}


def n_obstacle_slots(maps: pd.DataFrame) -> int:
    return sum(1 for c in maps.columns if c.startswith("obs_") and c.endswith("_x"))


def maps_frame(
    episode: np.ndarray, goal: np.ndarray, obstacles: np.ndarray, mask: np.ndarray
) -> pd.DataFrame:
    """maps.parquet rows from arrays: goal centres (E,2), obstacles (E,K,4) with mask (E,K).

    Real obstacles are moved to the front of each row; padding slots are zeros.
    """
    e, k = mask.shape
    order = np.argsort(~mask, axis=1, kind="stable")
    valid = np.take_along_axis(mask, order, axis=1)
    packed = np.where(valid[:, :, None], np.take_along_axis(obstacles, order[:, :, None], axis=1), 0.0)
    data = {
        "episode": episode,
        "goal_x": goal[:, 0],
        "goal_y": goal[:, 1],
        "n_obstacles": mask.sum(axis=1),
    }
    flat = packed.reshape(e, k * 4)
    data.update({c: flat[:, j] for j, c in enumerate(obstacle_columns(k))})
    return conform(pd.DataFrame(data), map_columns(k), "maps.parquet")


def conform(df: pd.DataFrame, columns: dict[str, str], name: str) -> pd.DataFrame:
    """Columns in schema order with schema dtypes; a missing column raises GuidepipeError."""
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise GuidepipeError(
            f"{name}: missing column(s) {', '.join(missing)}; expected {', '.join(columns)}."
        )
    return pd.DataFrame({c: df[c].to_numpy().astype(dt) for c, dt in columns.items()})


def check_frame(df: pd.DataFrame, columns: dict[str, str], path: str) -> None:
    """Columns present with the right dtype kind, no NaN, not empty. Errors name file, column and row."""
    if len(df) == 0:
        raise GuidepipeError(f"{path} holds no rows: the dataset is empty. Collect or import it again.")
    for col, dtype in columns.items():
        if col not in df.columns:
            raise GuidepipeError(
                f"{path} has no column '{col}' (columns: {', '.join(map(str, df.columns))}); the file was not "
                f"written by this version of guidepipe. {REMAKE}"
            )
        _check_no_missing(df, col, dtype, path)
        if _kind(df[col].dtype) != np.dtype(dtype).kind:
            raise GuidepipeError(
                f"{path}: column '{col}' has dtype {df[col].dtype}, expected {dtype} (or one of its kind). {REMAKE}"
            )
        if np.dtype(dtype).kind == "f":
            bad = np.flatnonzero(~np.isfinite(df[col].to_numpy()))
            if bad.size:
                raise GuidepipeError(
                    f"{path}: column '{col}' is NaN or infinite in {bad.size} row(s), first at row {bad[0]}. "
                    f"{REMAKE}"
                )


def _kind(dtype) -> str:
    """numpy's kind letter, also for pandas' nullable dtypes (Int32, boolean: what another writer's
    nullable columns read back as), which np.dtype cannot interpret; "O" for anything else."""
    try:
        return np.dtype(getattr(dtype, "numpy_dtype", dtype)).kind
    except TypeError:
        return "O"


def _check_no_missing(df: pd.DataFrame, col: str, dtype: str, path: str) -> None:
    """Nulls in an integer or bool column (float columns: the NaN check below names them)."""
    if np.dtype(dtype).kind == "f":
        return
    bad = np.flatnonzero(df[col].isna().to_numpy())
    if bad.size:
        raise GuidepipeError(
            f"{path}: column '{col}' is missing (null) in {bad.size} row(s), first at row {bad[0]}. {REMAKE}"
        )


def check_range(df: pd.DataFrame, col: str, lo: int, hi: int, path: str) -> None:
    values = df[col].to_numpy()
    bad = np.flatnonzero((values < lo) | (values > hi))
    if bad.size:
        raise GuidepipeError(
            f"{path}: column '{col}' has value {values[bad[0]]} at row {bad[0]}, outside {lo}..{hi} "
            f"({bad.size} row(s) in all). {REMAKE}"
        )


def check_frames(frames: pd.DataFrame, path: str, rewards: dict | None = None) -> None:
    """The columns, and the rules a game's frames follow: steps 0, 1, 2, ... per episode, its end (and
    only its end) flagged, an end by goal or human collision terminal, and with ``rewards`` (the weights
    of the manifest's collect_env) each frame's reward their weighted sum of the frame's events."""
    check_frame(frames, FRAME_COLUMNS, path)
    # another writer's int64 ids above int32 would wrap onto another game's when stored
    check_range(frames, "episode", 0, EPISODE_MAX, path)
    check_range(frames, "t", 0, EPISODE_MAX, path)
    check_range(frames, "robot_action", 0, 4, path)
    check_range(frames, "human_action", 0, 4, path)
    check_range(frames, "skill", -1, 127, path)
    twice = frames.duplicated(["episode", "t"]).to_numpy()
    if twice.any():
        row = int(np.flatnonzero(twice)[0])
        raise GuidepipeError(
            f"{path}: episode {int(frames['episode'].iat[row])} has step t={int(frames['t'].iat[row])} twice "
            f"(row {row}; {int(twice.sum())} row(s) in all): two games were written under one episode id. "
            f"{REMAKE}"
        )
    _check_steps(frames, path)
    _check_ends(frames, path)
    _check_outcomes(frames, path)
    if rewards is not None:
        _check_rewards(frames, rewards, path)


def _first_row(frames: pd.DataFrame, bad: np.ndarray) -> tuple[int, int, int]:
    """(row, episode, t) of the first row of ``bad``, a mask or row numbers."""
    row = int(np.flatnonzero(bad)[0]) if bad.dtype == bool else int(bad[0])
    return row, int(frames["episode"].iat[row]), int(frames["t"].iat[row])


def _check_steps(frames: pd.DataFrame, path: str) -> None:
    """Each episode's steps are 0..n-1 (no step twice: checked before): a game cut at its start or with
    frames missing would pair states with moves that do not lead from one to the next."""
    t, episodes = frames["t"].to_numpy(), frames["episode"].to_numpy()
    steps = frames.groupby("episode")["t"]
    first, last, n = (steps.transform(f).to_numpy() for f in ("min", "max", "size"))
    late = first != 0
    if late.any():
        row, episode, _ = _first_row(frames, late & (t == first))
        raise GuidepipeError(
            f"{path}: episode {episode} starts at t={int(first[row])} (row {row}), not t=0: its first frames are "
            f"missing. {REMAKE}"
        )
    gap = last != n - 1
    if gap.any():
        episode = int(episodes[np.flatnonzero(gap)[0]])
        rows = np.flatnonzero(episodes == episode)
        held = set(t[rows].tolist())
        missing = next(s for s in range(rows.size) if s not in held)
        later = rows[t[rows] > missing]
        after = int(later[np.argmin(t[later])])
        raise GuidepipeError(
            f"{path}: episode {episode} has no step t={missing} (row {after} holds t={int(t[after])}; its "
            f"{rows.size} rows run from t=0 to t={int(t[rows].max())}): frames are missing mid-game. {REMAKE}"
        )


def _check_outcomes(frames: pd.DataFrame, path: str) -> None:
    """A game ends terminal exactly when the human reached the goal or collided (not both), and a
    terminal frame is not a timeout too: the rules of guidepipe.env.core, which the returns and the
    counts of successes and collisions read."""
    terminal, truncated = frames["terminal"].to_numpy(), frames["truncated"].to_numpy()
    success, collision = frames["success"].to_numpy(), frames["human_collision"].to_numpy()
    problems = (
        (terminal & ~success & ~collision, "is terminal but neither a success nor a human collision"),
        (~terminal & (success | collision), "has success or human_collision but is not terminal"),
        (success & collision, "is both a success and a human collision"),
        (terminal & truncated, "is both terminal and truncated"),
    )
    for bad, what in problems:
        if bad.any():
            row, episode, t = _first_row(frames, bad)
            raise GuidepipeError(
                f"{path}: episode {episode} at t={t} (row {row}; {int(bad.sum())} row(s) in all) {what}; a game "
                "ends terminal at the goal (success) or in a human collision, truncated at a timeout. "
                f"{REMAKE}"
            )


# The column is float32: its rounding grows with the value (2.3e-5 at 1000), so the tolerance is relative
# beside a small absolute one for rewards near 0.
REWARD_RTOL, REWARD_ATOL = 1e-6, 1e-5


def _check_rewards(frames: pd.DataFrame, rewards: dict, path: str) -> None:
    """Each frame's reward is the weighted sum the env gives (guidepipe.env.core): the returns and the
    critic learn from the column, while the data's hash says it follows these weights."""
    w = {k: float(rewards[k]) for k in REWARD_TERMS}
    expected = (
        w["step"]
        + w["goal"] * frames["success"].to_numpy()
        + w["human_collision"] * frames["human_collision"].to_numpy()
        + w["robot_collision"] * frames["robot_bumped"].to_numpy()
    )
    reward = frames["reward"].to_numpy(np.float64)
    bad = np.flatnonzero(~np.isclose(reward, expected, rtol=REWARD_RTOL, atol=REWARD_ATOL))
    if bad.size:
        row, episode, t = _first_row(frames, bad)
        weights = ", ".join(f"{k} {v:g}" for k, v in w.items())
        raise GuidepipeError(
            f"{path}: episode {episode} at t={t} (row {row}; {bad.size} row(s) in all) has reward {reward[row]:g}, "
            f"not {expected[row]:g}, the sum of its events' weights in the manifest's collect_env.rewards "
            f"({weights}; step on every frame, goal on a success, human_collision on a collision, "
            "robot_collision on a bump). Write the rewards by those weights, or record the weights the rewards "
            f"were made by in collect_env.rewards. {REMAKE}"
        )


def _check_ends(frames: pd.DataFrame, path: str) -> None:
    """A game ends on its last frame: a terminal or truncated frame before it would be a game that
    went on after its end (its transitions would bootstrap across the end), and a last frame with
    neither a game cut off before its end, whose returns would read as complete."""
    t = frames["t"].to_numpy()
    last_t = frames.groupby("episode")["t"].transform("max").to_numpy()
    for flag in ("terminal", "truncated"):
        early = np.flatnonzero(frames[flag].to_numpy() & (t != last_t))
        if early.size:
            row = int(early[0])
            raise GuidepipeError(
                f"{path}: episode {int(frames['episode'].iat[row])} is {flag} at t={int(t[row])} "
                f"(row {row}) but goes on to t={int(last_t[row])}; a game's end is its last frame. {REMAKE}"
            )
    open_end = (t == last_t) & ~frames["terminal"].to_numpy() & ~frames["truncated"].to_numpy()
    if open_end.any():
        row, episode, _ = _first_row(frames, open_end)
        raise GuidepipeError(
            f"{path}: episode {episode} ends at t={int(t[row])} (row {row}) with neither terminal nor truncated "
            f"set ({int(open_end.sum())} episode(s) in all): a game cut off before its end. Set terminal on a game "
            f"that reached the goal or collided, truncated on one stopped by a timeout. {REMAKE}"
        )


def check_maps(
    maps: pd.DataFrame, frames: pd.DataFrame, path: str, size: tuple[float, float] | None = None
) -> None:
    """The columns, obstacles of positive size, one map per episode of ``frames``, and with ``size``
    (the manifest's collect_env width and height) every goal centre and every obstacle on the map."""
    k = n_obstacle_slots(maps)
    check_frame(maps, map_columns(k), path)
    check_range(maps, "n_obstacles", 0, k, path)
    if size is not None:
        _check_goals(maps, size, path)
    sizes = (
        maps[[c for c in obstacle_columns(k) if c.endswith(("_w", "_h"))]].to_numpy().reshape(len(maps), k, 2)
    )
    real = np.arange(k)[None, :] < maps["n_obstacles"].to_numpy()[:, None]
    bad = np.argwhere(real & (sizes <= 0).any(axis=2))
    if bad.size:
        i, j = (int(v) for v in bad[0])
        raise GuidepipeError(
            f"{path}: obstacle {j} of episode {int(maps['episode'].iat[i])} (row {i}) has size "
            f"{sizes[i, j, 0]:g} x {sizes[i, j, 1]:g}; an obstacle's width and height are above 0. {REMAKE}"
        )
    if size is not None:
        _check_obstacles_on_map(maps, real, size, path)
    twice = maps["episode"].duplicated().to_numpy()
    if twice.any():
        raise GuidepipeError(
            f"{path} has more than one map for episode {int(maps['episode'].to_numpy()[twice][0])}; "
            f"an episode has one map. {REMAKE}"
        )
    missing = np.setdiff1d(np.unique(frames["episode"].to_numpy()), maps["episode"].to_numpy())
    if missing.size:
        raise GuidepipeError(
            f"{path} has no map for episode(s) {missing[:5].tolist()} that frames.parquet uses."
        )


def _check_goals(maps: pd.DataFrame, size: tuple[float, float], path: str) -> None:
    """A goal off the map is one no game can reach (as the importer refuses it in a map file)."""
    width, height = size
    x, y = maps["goal_x"].to_numpy(), maps["goal_y"].to_numpy()
    off = np.flatnonzero((x < 0) | (x > width) | (y < 0) | (y > height))
    if off.size:
        i = int(off[0])
        raise GuidepipeError(
            f"{path}: the goal centre ({x[i]:g}, {y[i]:g}) of episode {int(maps['episode'].iat[i])} (row {i}) is off "
            f"the {width:g} x {height:g} map of the manifest's collect_env ({off.size} map(s) in all). Write the goal's "
            f"centre, not a corner, or set collect_env.width/height to the map the games were played on. {REMAKE}"
        )


def _check_obstacles_on_map(
    maps: pd.DataFrame, real: np.ndarray, size: tuple[float, float], path: str
) -> None:
    """An obstacle wholly off the map is one no player meets, so the map is not the one the games were
    played on: the importer's rule for a map file (importer.read_map), touching the border counting as off."""
    width, height = size
    k = real.shape[1]
    x, y, w, h = (maps[[f"obs_{j}_{f}" for j in range(k)]].to_numpy() for f in OBSTACLE_FIELDS)
    off = np.argwhere(real & ((x >= width) | (y >= height) | (x + w <= 0) | (y + h <= 0)))
    if off.size:
        i, j = (int(v) for v in off[0])
        raise GuidepipeError(
            f"{path}: obstacle {j} of episode {int(maps['episode'].iat[i])} (row {i}), the rectangle at "
            f"({x[i, j]:g}, {y[i, j]:g}) of size {w[i, j]:g} x {h[i, j]:g}, lies entirely off the {width:g} x "
            f"{height:g} map of the manifest's collect_env ({len(off)} obstacle(s) in all). Write its top-left "
            f"corner in obs_{j}_x/y, remove it (n_obstacles counts the real ones), or set collect_env.width/height "
            f"to the map the games were played on. {REMAKE}"
        )
