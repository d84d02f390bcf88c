"""Fixtures for tests/data: small games in the recorded format (datasets/human-human-smallmap/README.md)."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest

GAME_HEADER = (
    "P1_X,P1_Y,P1_Direction,P1_Crashed,P1_ReachedGoal,P1_Score,"
    "P2_X,P2_Y,P2_Direction,P2_Crashed,P2_ReachedGoal,P2_Score,Timestamp"
)
MAP_HEADER = "goal_x,goal_y," + ",".join(
    f"obs_{k}_x,obs_{k}_y,obs_{k}_width,obs_{k}_height" for k in range(2)
)
# Motion per recorded code: the guide's codes are plain; the human's 2 and 3 are swapped.
GUIDE_STEP = {0: (-2, 0), 1: (2, 0), 2: (0, -2), 3: (0, 2), 4: (0, 0)}
HUMAN_STEP = {0: (-2, 0), 1: (2, 0), 2: (0, 2), 3: (0, -2), 4: (0, 0)}


def game_rows(start, moves):
    """Rows from ``moves``: (guide code, guide motion or None for its own step, crashed,
    human code, human motion or None for its own step, human crashed)."""
    r, h = list(start), list(start)
    rows = []
    for g_code, g_motion, g_crash, h_code, h_motion, h_crash in moves:
        dg = GUIDE_STEP[g_code] if g_motion is None else g_motion
        dh = HUMAN_STEP[h_code] if h_motion is None else h_motion
        r = [r[0] + dg[0], r[1] + dg[1]]
        h = [h[0] + dh[0], h[1] + dh[1]]
        rows.append([r[0], r[1], g_code, g_crash, 0, 100, h[0], h[1], h_code, h_crash, 0, 100, "12:00:00"])
    return rows


def write_game(
    folder: Path,
    n: int,
    rows,
    goal=None,
    obstacles=((300, 200, 40, 40), (20, 220, 50, 30)),
    success=True,
):
    """game_data_NN.csv and map_data_NN.csv; the last row gets ReachedGoal when ``success``. The goal
    (top-left corner) defaults to one the game fits: a success ends 12 short of its centre, ahead
    of the human's last move (or to its right); any other game's is far from the human."""
    folder.mkdir(parents=True, exist_ok=True)
    rows = [list(r) for r in rows]
    if goal is None:
        goal = goal_for(rows) if rows and success else (200, 100)
    if rows and success:
        rows[-1][4] = rows[-1][10] = 1
    lines = [GAME_HEADER] + [",".join(map(str, r)) for r in rows]
    (folder / f"game_data_{n:02d}.csv").write_text("\n".join(lines) + "\n")
    flat = [*goal, *(v for o in obstacles for v in o)]
    (folder / f"map_data_{n:02d}.csv").write_text(MAP_HEADER + "\n" + ",".join(map(str, flat)) + "\n")


def goal_for(rows) -> tuple[float, float]:
    """Top-left corner of a goal whose centre lies 12 (inside the recordings' radius 12.5) ahead of
    the human's last position, along its last move (to its right if it did not move)."""
    last = (rows[-1][6], rows[-1][7])
    before = (rows[-2][6], rows[-2][7]) if len(rows) > 1 else last
    dx, dy = last[0] - before[0], last[1] - before[1]
    if dx == dy == 0:
        dx = 2
    centre = (last[0] + 6 * dx, last[1] + 6 * dy)  # a move is 2 along one axis: 12 ahead
    return centre[0] - 10, centre[1] - 10


def success_game():
    """A 6-frame game: idle start, the guide walks right, the human follows, one bump, one drag."""
    return game_rows(
        (100, 100),
        [
            (4, None, 0, 4, None, 0),  # both idle
            (1, None, 0, 4, None, 0),  # guide right
            (2, (0, 0), 1, 4, None, 0),  # guide up, rejected (bump)
            (4, None, 0, 2, None, 0),  # human code 2 = down (swapped)
            (0, (0, 2), 0, 2, None, 0),  # guide left, dragged down by the human
            (4, None, 0, 1, None, 0),  # human right; game ends at the goal
        ],
    )


def collision_game():
    """The human's first step is in row 0; its last move (code 3 = up) hits an obstacle: no motion."""
    return game_rows(
        (50, 50),
        [
            (4, None, 0, 1, None, 0),  # row 0: human right, guide idle
            (1, None, 0, 4, None, 0),
            (4, None, 0, 3, (0, 0), 1),  # collision: no motion
        ],
    )


@pytest.fixture
def recorded():
    """The fixture writers: ``recorded.write_game``, ``recorded.success_game()``, ``recorded.game_rows``..."""
    return SimpleNamespace(
        GAME_HEADER=GAME_HEADER,
        write_game=write_game,
        success_game=success_game,
        collision_game=collision_game,
        game_rows=game_rows,
    )


@pytest.fixture
def recorded_games(tmp_path):
    """A folder with a successful game 00 and a collision game 01."""
    folder = tmp_path / "rec"
    write_game(folder, 0, success_game())
    write_game(folder, 1, collision_game(), success=False)
    return folder


def frames_table(episodes: list[list[tuple[int, int]]], truncate_last: bool = False):
    """A raw frames table: per episode a list of (robot_action, human_action); the last frame ends it."""
    import pandas as pd

    from guidepipe.data import schema

    rows = []
    for e, actions in enumerate(episodes):
        for t, (ra, ha) in enumerate(actions):
            last = t == len(actions) - 1
            rows.append(
                {
                    "episode": e, "t": t, "robot_x": 10.0 + t, "robot_y": 20.0, "human_x": 10.0, "human_y": 20.0 + t,
                    "robot_action": ra, "human_action": ha, "robot_bumped": False, "human_collision": False,
                    "success": last and not truncate_last, "dragged": False,
                    "reward": -0.01 + (1.0 if last and not truncate_last else 0.0),
                    "terminal": last and not truncate_last, "truncated": last and truncate_last, "skill": -1,
                }
            )  # fmt: skip
    return schema.conform(pd.DataFrame(rows), schema.FRAME_COLUMNS, "fixture")


@pytest.fixture
def make_frames():
    return frames_table


@pytest.fixture
def make_maps():
    """maps.parquet rows for episodes 0..n-1, each with one obstacle."""
    import numpy as np

    from guidepipe.data import schema

    def make(n: int):
        obstacles = np.tile([[[150.0, 120.0, 40.0, 30.0], [0.0, 0.0, 0.0, 0.0]]], (n, 1, 1))
        mask = np.tile([[True, False]], (n, 1))
        return schema.maps_frame(np.arange(n), np.tile([[300.0, 200.0]], (n, 1)), obstacles, mask)

    return make
