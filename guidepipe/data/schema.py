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

from guidepipe.errors import GuidepipeError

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


def check_frames(frames: pd.DataFrame, path: str) -> None:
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
    _check_ends(frames, path)


def _check_ends(frames: pd.DataFrame, path: str) -> None:
    """A game ends on its last frame: a terminal or truncated frame before it would be a game that
    went on after its end (its transitions would bootstrap across the end)."""
    last_t = frames.groupby("episode")["t"].transform("max").to_numpy()
    for flag in ("terminal", "truncated"):
        early = np.flatnonzero(frames[flag].to_numpy() & (frames["t"].to_numpy() != last_t))
        if early.size:
            row = int(early[0])
            raise GuidepipeError(
                f"{path}: episode {int(frames['episode'].iat[row])} is {flag} at t={int(frames['t'].iat[row])} "
                f"(row {row}) but goes on to t={int(last_t[row])}; a game's end is its last frame. {REMAKE}"
            )


def check_maps(maps: pd.DataFrame, frames: pd.DataFrame, path: str) -> None:
    k = n_obstacle_slots(maps)
    check_frame(maps, map_columns(k), path)
    check_range(maps, "n_obstacles", 0, k, path)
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
