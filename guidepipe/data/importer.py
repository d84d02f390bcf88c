"""Import recorded human-human games (``map_data_NN.csv`` / ``game_data_NN.csv``) into the raw schema.

The format is described in ``../shared/datasets/human-human-smallmap/README.md``. How it maps on
the raw schema, and why (measured on the 80 shared games):

- Rows are written after both moves, so the state before row ``k`` is the positions of row
  ``k-1``. Before row 0 both players stand on one start spot, which is not recorded. The start is
  the row-0 position of a player that did not move in row 0: the guide if its label is 4 (none) or
  its move was rejected (at distance 0 it cannot be dragged), else the human if its label is 4,
  else the guide's row-0 position minus its labelled step. In 75 games both start labels are 4 and
  both positions agree; in 5 the human's first step is already in row 0 and the guide's label is 4.
- Motion per frame must be 0 or exactly ``step_size`` along one axis, for both players. The guide
  obeys this even when dragged: the recorded game drags it by the human's step (not onto the leash
  circle), so a drag is an ordinary one-step motion that differs from the guide's own label.
- The human's action is derived from its motion (its labels 2 and 3 are swapped). The exception is
  the collision frame: the move into the obstacle is not applied, so there is no motion, but the
  (swapped) label is the move that ended the game, and in 3 of the 9 such frames the guide was
  dragged exactly that way. There the action is the swapped label, or the plain one (the guide's
  codes) in a dataset whose vertical moves agree more often with that reading: a recorder without
  the quirk.
- The guide's action is its label ``P1_Direction``; ``dragged`` marks frames whose guide motion is
  not zero and differs from that label; ``robot_bumped`` is ``P1_Crashed``.
- ``success`` is the last row's ``P1_ReachedGoal``; a game that ends without it ends in a human
  collision. Every frame is charged the env's step reward; bumps, goal and collision are added.
- The goal is given by its top-left corner; its centre is +10, +10 (a 20 x 20 square).
- Names and cells may be padded with spaces, lines may end in CRLF and a byte-order mark may lead;
  columns are found by name. Every row must hold exactly the header's fields: pandas would pad a
  row cut short with NaN, or shift every column of a row one field longer, without a word.
- A game must fit its map (check_map_fit): a game imported with another game's map, or a map that
  gives centres instead of corners, would import with wrong outcomes and states.
Broken input stops with a GuidepipeError naming the file, row and column; nothing is returned.
"""

from __future__ import annotations

import csv
import hashlib
import io
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from guidepipe.data import schema
from guidepipe.env import geometry
from guidepipe.env.params import DIRECTIONS, DOWN, LEFT, RIGHT, STAY, UP, EnvParams
from guidepipe.errors import GuidepipeError

GOAL_HALF = 10.0  # the goal is a 20 x 20 square given by its top-left corner
GAME_COLUMNS = (
    "P1_X",
    "P1_Y",
    "P1_Direction",
    "P1_Crashed",
    "P1_ReachedGoal",
    "P2_X",
    "P2_Y",
    "P2_Direction",
    "P2_Crashed",
)
HUMAN_LABEL_ACTION = np.array([LEFT, RIGHT, DOWN, UP, STAY])  # the human's codes 2 and 3 are swapped
# The guide's codes, which a recorder without the quirk also gives the human.
PLAIN_LABEL_ACTION = np.array([LEFT, RIGHT, UP, DOWN, STAY])
# File names as any case (game_data_07.CSV, as some tools export): the number is what pairs them.
GAME_RE = re.compile(r"game_data_(\d+)\.csv$", re.IGNORECASE)
MAP_RE = re.compile(r"map_data_(\d+)\.csv$", re.IGNORECASE)
# A spreadsheet's rows of commas only after the data (read_text has turned CRLF and CR into \n); one
# inside a game is still refused, as a frame's row with empty cells
TRAILING_EMPTY_ROWS = re.compile(r"(\n[ \t,]*)+\Z")
NAMED_LIKE = re.compile(r"(game|map)_data.*\.csv$", re.IGNORECASE)  # game_data_01_session2.csv, Copy of ...
OFF_MAP_LEASHES = 1.2  # how far off the map (in leash lengths) a recorded player may be
FIT_SLACK = 0.5  # units a recorded human may seem inside an obstacle or the goal (check_map_fit)
CSV_FIX = "Re-export it as comma-separated UTF-8 text with the header of the recorded format, or remove it."


@dataclass(frozen=True)
class GameFiles:
    """One recorded game: its number and its two files (ids as written: ``07`` or ``7``)."""

    number: int
    game: Path
    map: Path


def _line(row: int) -> str:
    return f"row {row} (line {row + 2})"


def check_widths(text: str, path: Path) -> None:
    """Every row holds the header's fields and no name is given twice. Unchecked, pandas fills a short
    row (a file cut mid-row) with NaN, takes a row one field longer as an index (shifting every
    column) and renames a second ``P1_X`` to ``P1_X.1``. Blank lines are skipped, as pandas does, and
    trailing commas of the header alone are allowed."""
    rows = csv.reader(io.StringIO(text), skipinitialspace=True)
    header = [h.strip() for h in next((f for f in rows if "".join(f).strip()), [])]  # blank lines first
    if header and header[0].lower().startswith("sep=") and not any(header[1:]):  # "sep=," reads as 2 fields
        raise GuidepipeError(
            f"{path} line {rows.line_num} is '{','.join(header)}', a spreadsheet's separator hint, not the header of the "
            "recorded format. Remove that line (or export the file again without it)."
        )
    named = len(header)
    while named and not header[named - 1]:
        named -= 1
    twice = sorted({h for h in header if h and header.count(h) > 1})
    if twice:
        raise GuidepipeError(
            f"{path}: the header names column {', '.join(twice)} more than once, so which one holds the data "
            "is unclear. Keep one of each and re-export the file."
        )
    for fields in rows:
        if len(fields) <= 1 and not "".join(fields).strip():
            continue  # a blank line
        n = len(fields)
        if n < named:
            missing = ", ".join(h.strip() for h in header[n:]) or "?"
            why = f"only {n} of the header's {len(header)} fields (no {missing}): the row is cut short"
        elif n > len(header):
            why = f"{n} fields, more than the header's {len(header)} (a value too many, or a trailing comma)"
        else:
            continue
        raise GuidepipeError(
            f"{path} line {rows.line_num} holds {why}. Every row needs one value per header column; "
            "re-export the game or remove it."
        )


def read_csv(path: Path) -> pd.DataFrame:
    """A recorded CSV file (header names stripped, cells as written); missing, empty, unparsable or
    ragged files raise GuidepipeError."""
    if not path.is_file():
        raise GuidepipeError(
            f"{path} is missing; every game_data_NN.csv needs its map_data_NN.csv beside it."
        )
    try:
        text = path.read_text(encoding="utf-8-sig")  # a byte-order mark is not part of the first name
        text = TRAILING_EMPTY_ROWS.sub("\n", text)
        if "\x00" in text:  # zeros, as a crash can leave at a file's end, or a binary file
            raise GuidepipeError(
                f"{path} holds NUL bytes, so it is not a text CSV file (damaged?). {CSV_FIX}"
            )
        check_widths(text, path)
        # keep_default_na=False: a cell reading NaN or NA is reported as written, not as an empty cell
        raw = pd.read_csv(io.StringIO(text), skipinitialspace=True, keep_default_na=False)
    except pd.errors.EmptyDataError as err:
        raise GuidepipeError(
            f"{path} is empty (not even a header row); re-export the game or remove it."
        ) from err
    except (pd.errors.ParserError, UnicodeDecodeError, csv.Error) as err:
        detail = " ".join(str(err).split())  # pandas' messages carry line breaks
        raise GuidepipeError(f"{path} is not a readable CSV file ({detail}). {CSV_FIX}") from err
    raw.columns = [str(c).strip() for c in raw.columns]  # "P1_X , P1_Y": names padded like values
    return raw


def numeric(raw: pd.DataFrame, required: list[str] | tuple[str, ...], path: Path) -> pd.DataFrame:
    """The required columns as float64; a missing column or a non-number (or empty cell) raises."""
    missing = [c for c in required if c not in raw.columns]
    if missing:
        header = ", ".join(map(str, raw.columns))
        other = next((sep for sep in (";", "\t", "|") if any(sep in str(c) for c in raw.columns)), None)
        hint = f" The header holds {other!r}: the file must be comma-separated." if other else ""
        raise GuidepipeError(
            f"{path} has no column {', '.join(missing)} (its header: {header}).{hint} "
            "The recorded format is described in datasets/human-human-smallmap/README.md."
        )
    out = {}
    for col in required:
        values = pd.to_numeric(raw[col], errors="coerce") if raw[col].dtype.kind not in "iuf" else raw[col]
        values = values.to_numpy(dtype=np.float64)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            cell = raw[col].iloc[bad[0]]
            shown = "an empty cell" if pd.isna(cell) or not str(cell).strip() else f"'{cell}'"
            raise GuidepipeError(
                f"{path} {_line(int(bad[0]))}, column {col}: {shown} is not a number. Fix or remove the file."
            )
        out[col] = values
    return pd.DataFrame(out)


def _numbered(directory: Path, pattern: re.Pattern, kind: str) -> dict[int, Path]:
    """Files of ``directory`` matching ``pattern`` by game number; two files for one number raise."""
    found: dict[int, Path] = {}
    for path in sorted(directory.iterdir()):
        m = pattern.match(path.name)
        if not m:
            continue
        if not path.is_file():
            what = (
                f"is a link to {path.readlink()}, which does not exist"
                if path.is_symlink()
                else "is not a file (a folder?)"
            )
            raise GuidepipeError(
                f"{path} {what}; every {kind}_NN.csv must be a CSV file. Rename or remove it."
            )
        n = int(m.group(1))
        if (
            n > schema.EPISODE_MAX
        ):  # stored as an int32 episode id: a larger number would wrap onto another game's
            raise GuidepipeError(
                f"{path} has game number {n}, above {schema.EPISODE_MAX}, the largest episode id the datasets hold "
                f"(32-bit). Renumber it and its map_data file to a number no other game of {directory} has."
            )
        if n in found:
            raise GuidepipeError(
                f"{found[n]} and {path} both give game number {n}: the game numbers of {directory} must be "
                f"unique. Remove or renumber one of them."
            )
        found[n] = path
    return found


def unmatched_files(directory: Path) -> list[str]:
    """CSV files named almost like a game or map (``game_data_2 (1).csv``) that the import skips."""
    return sorted(
        p.name
        for p in directory.iterdir()
        if NAMED_LIKE.search(p.name) and not (GAME_RE.match(p.name) or MAP_RE.match(p.name))
    )


def _id(path: Path, pattern: re.Pattern) -> str:
    """The game id as written in the file name (``07`` or ``7``)."""
    return pattern.match(path.name).group(1)


def find_games(directory: Path, limit: int = 0) -> list[GameFiles]:
    """The games of ``directory`` in number order, the first ``limit`` of them when ``limit`` > 0
    (collect.games); a game without a map file (or a map without a game), a duplicated game number,
    a folder named like a game file and a ``limit`` beyond the games there raise."""
    if not directory.is_dir():
        raise GuidepipeError(
            f"collect.path={directory} is not a folder; point it at the folder holding map_data_NN.csv and "
            "game_data_NN.csv, as an absolute path or one relative to paths.root (not to the current "
            "folder). The default recordings are under paths.shared (../shared from paths.root): "
            "paths.shared=/abs/path/to/shared finds them when paths.root is elsewhere."
        )
    games = _numbered(directory, GAME_RE, "game_data")
    maps = _numbered(directory, MAP_RE, "map_data")
    if not games:
        raise GuidepipeError(f"{directory} holds no game_data_NN.csv files; check collect.path.")
    if limit > len(games):
        raise GuidepipeError(
            f"collect.games={limit}, but {directory} holds {len(games)} games; import them all with "
            f"collect.games=0 or give at most {len(games)}."
        )
    # the pairs that are read (a broken pair beyond collect.games is not, as a broken game there is not)
    numbers = sorted(set(games) | set(maps))
    last = sorted(games)[limit - 1] if limit > 0 else max(numbers)
    read = [n for n in numbers if n <= last]
    for n in read:
        if n not in games:
            raise GuidepipeError(
                f"{maps[n]} has no game file beside it (game_data_{_id(maps[n], MAP_RE)}.csv); "
                "add the game or remove the map file."
            )
        if n not in maps:
            raise GuidepipeError(
                f"{directory / f'map_data_{_id(games[n], GAME_RE)}.csv'} is missing; {games[n].name} needs its "
                "map file beside it. Add it or remove the game file."
            )
    return [GameFiles(n, games[n], maps[n]) for n in read]


def read_map(path: Path, params: EnvParams) -> tuple[np.ndarray, np.ndarray]:
    """Goal centre (2,) and obstacles (K,4) of one map file; the goal must lie on the map and every
    obstacle must have a positive size and overlap the map (collect_env's width and height)."""
    raw = read_csv(path)
    k = sum(1 for c in raw.columns if re.fullmatch(r"obs_\d+_x", str(c)))
    cols = ["goal_x", "goal_y"] + [f"obs_{i}_{f}" for i in range(k) for f in ("x", "y", "width", "height")]
    df = numeric(raw, cols, path)
    if len(df) != 1:
        raise GuidepipeError(
            f"{path} has {len(df)} map rows; a map file holds a header and exactly one row. "
            + ("Add the map row." if len(df) == 0 else "Keep the row of this game and remove the others.")
        )
    row = df.iloc[0].to_numpy()
    goal, obstacles = row[:2] + GOAL_HALF, row[2:].reshape(k, 4)
    w, h = params.width, params.height
    if not (0 <= goal[0] <= w and 0 <= goal[1] <= h):
        raise GuidepipeError(
            f"{path}: the goal centre ({goal[0]:g}, {goal[1]:g}) is off the {w:g} x {h:g} map (goal_x, goal_y "
            f"give the top-left corner of the 20 x 20 goal). Fix the map file, or set collect_env.width/height "
            "to the recorded map size."
        )
    for i, (x, y, ow, oh) in enumerate(obstacles):
        if ow <= 0 or oh <= 0:
            raise GuidepipeError(
                f"{path}, obstacle {i}: width {ow:g} and height {oh:g} must both be positive. Fix the map file."
            )
        if x >= w or y >= h or x + ow <= 0 or y + oh <= 0:
            raise GuidepipeError(
                f"{path}, obstacle {i}: the rectangle at ({x:g}, {y:g}) of size {ow:g} x {oh:g} lies entirely off "
                f"the {w:g} x {h:g} map. Fix the map file, or set collect_env.width/height to the recorded map size."
            )
    return goal, obstacles


def start_spot(g: pd.DataFrame, step: float) -> np.ndarray:
    """The unrecorded start spot of both players (see the module docstring)."""
    robot0 = g[["P1_X", "P1_Y"]].to_numpy()[0]
    label = int(g["P1_Direction"].iloc[0])
    if label == STAY or g["P1_Crashed"].iloc[0] == 1:
        return robot0
    if g["P2_Direction"].iloc[0] == STAY:
        return g[["P2_X", "P2_Y"]].to_numpy()[0]
    return robot0 - step * DIRECTIONS[label]


def motion_actions(delta: np.ndarray, step: float, path: Path, who: str) -> np.ndarray:
    """Action per frame from its motion; any motion but 0 or one step along one axis raises."""
    tol = 1e-6
    still = np.all(np.abs(delta) < tol, axis=1)
    unit = delta / step
    match = np.all(np.abs(unit[:, None, :] - DIRECTIONS[None, :4, :]) < tol, axis=2)  # (n,4)
    ok = still | match.any(axis=1)
    if not ok.all():
        k = int(np.flatnonzero(~ok)[0])
        if k == 0:
            raise GuidepipeError(
                f"{path} {_line(0)}: the {who} stands ({delta[0, 0]:g}, {delta[0, 1]:g}) from the start spot, "
                "which the other player's first row gives; a recorded game starts with both players on one "
                "spot, so the file may be missing its first rows. Re-export the whole game or remove it."
            )
        raise GuidepipeError(
            f"{path} {_line(k)}: the {who} moves by ({delta[k, 0]:g}, {delta[k, 1]:g}) since the previous row; "
            f"a frame moves a player 0 or exactly {step:g} along one axis (a jump: rows missing or out of "
            "order?). Fix or remove the file; if the recorder moves its players by another step, set "
            "collect_env.step_size to it."
        )
    return np.where(still, STAY, np.argmax(match, axis=1)).astype(np.int8)


def check_labels(g: pd.DataFrame, path: Path, p2_reached_goal: bool = False) -> None:
    """Flags and codes in range; one terminal flag, on the last row (``p2_reached_goal``: the last
    row's P2_ReachedGoal, which the recorder sets with P1_ReachedGoal; only named in a refusal)."""
    for col, lo, hi in (
        ("P1_Direction", 0, 4),
        ("P2_Direction", 0, 4),
        ("P1_Crashed", 0, 1),
        ("P1_ReachedGoal", 0, 1),
        ("P2_Crashed", 0, 1),
    ):
        v = g[col].to_numpy()
        bad = np.flatnonzero((v != np.round(v)) | (v < lo) | (v > hi))
        if bad.size:
            raise GuidepipeError(
                f"{path} {_line(int(bad[0]))}, column {col}: {v[bad[0]]:g} is not an integer in {lo}..{hi}."
            )
    for col in ("P1_ReachedGoal", "P2_Crashed"):
        early = np.flatnonzero(g[col].to_numpy()[:-1] == 1)
        if early.size:
            raise GuidepipeError(
                f"{path} {_line(int(early[0]))}: {col} is set but the game goes on for {len(g) - 1 - early[0]} more "
                "row(s); a game ends on the frame that reaches the goal or collides. If two games were joined "
                "in one file, split them; else clear the flag on that row."
            )
    last = g.iloc[-1]
    if last["P1_ReachedGoal"] != 1 and last["P2_Crashed"] != 1 and p2_reached_goal:
        raise GuidepipeError(
            f"{path} {_line(len(g) - 1)}: the last row sets P2_ReachedGoal but not P1_ReachedGoal; a success is "
            "read from P1_ReachedGoal, which the recorder sets on the same row. Set P1_ReachedGoal to 1 there."
        )
    if last["P1_ReachedGoal"] != 1 and last["P2_Crashed"] != 1:
        raise GuidepipeError(
            f"{path} {_line(len(g) - 1)}: the game ends without a terminal flag (neither P1_ReachedGoal nor "
            "P2_Crashed is 1 on its last row). Every recorded game ends at the goal or in a human collision, so "
            "the recording looks truncated; re-export the whole game or remove it."
        )
    # A collision move is not applied, so the human cannot reach the goal on that frame too.
    if last["P1_ReachedGoal"] == 1 and last["P2_Crashed"] == 1:
        raise GuidepipeError(
            f"{path} {_line(len(g) - 1)}: the last row sets both P1_ReachedGoal and P2_Crashed, so the "
            "game's outcome is unclear; a recorded game ends either at the goal or in a human collision. Fix "
            "the flag or remove the game."
        )


def check_positions(g: pd.DataFrame, path: Path, params: EnvParams) -> None:
    """Players may leave the map a little (the recordings had no wall check): the human by a step as it
    collides with the border, the guide by up to a (stretched) leash beyond it; a position farther off
    means the game was recorded on a larger map. The 80 recordings here reach 32 off (the guide) with
    the leash stretched to 52.8 (of 50), so the bound is 1.2 leash lengths (60): a guide a stretched
    leash beyond a human that stepped off the map is a game such a recording can hold."""
    slack = OFF_MAP_LEASHES * params.leash
    for col, size in (
        ("P1_X", params.width),
        ("P1_Y", params.height),
        ("P2_X", params.width),
        ("P2_Y", params.height),
    ):
        v = g[col].to_numpy()
        bad = np.flatnonzero((v < -slack) | (v > size + slack))
        if bad.size:
            raise GuidepipeError(
                f"{path} {_line(int(bad[0]))}, column {col}: {v[bad[0]]:g} is more than {OFF_MAP_LEASHES:g} leash "
                f"lengths ({slack:g}) off the map (0..{size:g}), farther than a player of this map can walk. If the "
                "games were recorded on a larger map, set collect_env.width/height to its size; else fix or remove "
                "the game."
            )


def check_leash(g: pd.DataFrame, path: Path, params: EnvParams) -> None:
    """The players of a recording are never farther apart than a stretched leash: the 80 recordings
    here reach 52.8 with a leash of 50 (a frame's two moves before the leash pulls), so the bound is
    the off-map one, 1.2 leash lengths. Farther means another leash length, or P1/P2 columns that
    are not one game's two players."""
    apart = np.hypot(g["P1_X"] - g["P2_X"], g["P1_Y"] - g["P2_Y"]).to_numpy()
    bound = OFF_MAP_LEASHES * params.leash
    far = np.flatnonzero(apart > bound)
    if far.size:
        k = int(far[0])
        raise GuidepipeError(
            f"{path} {_line(k)}: the guide (P1) and the human (P2) are {apart[k]:.1f} apart, more than "
            f"{OFF_MAP_LEASHES:g} leash lengths ({bound:g}; collect_env.leash={params.leash:g}), which a leash "
            "of that length never allows. If the games were recorded with a longer leash, set collect_env.leash "
            "to its length; else check the P1/P2 columns, or fix or remove the game."
        )


def first_inside(points: np.ndarray, radius: float, obstacles: np.ndarray) -> int | None:
    """Index of the first of ``points`` (n,2) whose disc of ``radius`` overlaps one of ``obstacles``
    (K,4); None if none does (or there are no obstacles)."""
    if not len(obstacles):
        return None
    rects = np.broadcast_to(obstacles, (len(points), *obstacles.shape))
    inside = geometry.disc_hits_rects(points, radius, rects, np.ones(rects.shape[:2], dtype=bool))
    return int(np.flatnonzero(inside)[0]) if inside.any() else None


def _first_centre_inside(points: np.ndarray, rects: np.ndarray) -> int | None:
    """Index of the first of ``points`` (n,2) inside one of ``rects`` (K,4), None if none is."""
    x, y = points[:, :1], points[:, 1:]
    x0, y0, w, h = (rects[:, i] for i in range(4))
    inside = ((x >= x0) & (x <= x0 + w) & (y >= y0) & (y <= y0 + h)).any(axis=1)
    return int(np.flatnonzero(inside)[0]) if inside.any() else None


def _shrunk(obstacles: np.ndarray, by: float) -> np.ndarray:
    """Obstacles (K,4) shrunk by ``by`` on every side (those smaller than that dropped)."""
    inner = obstacles + np.array([by, by, -2 * by, -2 * by])
    return inner[(inner[:, 2] > 0) & (inner[:, 3] > 0)]


def check_map_fit(
    robot: np.ndarray,
    human: np.ndarray,
    success: bool,
    goal: np.ndarray,
    obstacles: np.ndarray,
    params: EnvParams,
    path: Path,
    map_path: Path | None,
) -> None:
    """A recorded game fits its map: the human (positions (n,2), one per row) never stands inside an
    obstacle (nor the guide wholly inside one), is not inside the goal before the last row and, in a game that ends at the goal, is
    inside it on the last row. In the 80 shared games the human's disc at most touches an obstacle,
    stands 10.8-12.4 from the goal centre on a success's last row and at least 12.53 before it
    (goal radius 12.5), so half a unit of slack refuses only a game on another game's map (or a map
    written by another convention), never a recorded one."""
    where = f"its map {map_path}" if map_path is not None else "its map"
    fix = (
        "Check that the map file belongs to this game and gives obstacles and goal by their top-left "
        "corners (the goal is the 20 x 20 square whose centre is +10, +10)"
    )
    k = first_inside(human, params.radius - FIT_SLACK, obstacles)
    if k is not None:
        raise GuidepipeError(
            f"{path} {_line(k)}: the human (P2) at ({human[k, 0]:g}, {human[k, 1]:g}) stands inside an obstacle "
            f"of {where} (player radius {params.radius:g}), which a recorded player never does. {fix}."
        )
    # The guide's disc never overlaps an obstacle in the 80 recordings; a drag might push it in a
    # little, so only a guide wholly inside one (its centre a radius deep) says the map is not its own.
    k = _first_centre_inside(robot, _shrunk(obstacles, params.radius))
    if k is not None:
        raise GuidepipeError(
            f"{path} {_line(k)}: the guide (P1) at ({robot[k, 0]:g}, {robot[k, 1]:g}) stands wholly inside an "
            f"obstacle of {where} (player radius {params.radius:g}), which a recorded guide never does. {fix}."
        )
    distance = np.linalg.norm(human - goal, axis=1)
    radius = params.goal_radius
    early = np.flatnonzero(distance[:-1] < radius - FIT_SLACK)
    if early.size:
        k = int(early[0])
        raise GuidepipeError(
            f"{path} {_line(k)}: the human (P2) is {distance[k]:.1f} from the goal centre ({goal[0]:g}, {goal[1]:g}), "
            f"inside the goal (radius {radius:g}), but the game goes on for {len(human) - 1 - k} more row(s); a "
            f"recorded game ends when the human reaches the goal. {fix}, and that collect_env.goal_radius is the "
            "recorder's (12.5 in the shared recordings)."
        )
    if success and distance[-1] > radius + FIT_SLACK:
        raise GuidepipeError(
            f"{path} {_line(len(human) - 1)}: P1_ReachedGoal is set but the human (P2) is {distance[-1]:.1f} from "
            f"the goal centre ({goal[0]:g}, {goal[1]:g}), outside the goal (radius {radius:g}). {fix}, and that "
            "collect_env.goal_radius is the recorder's (12.5 in the shared recordings)."
        )


def import_game(
    episode: int,
    game_path: Path,
    params: EnvParams,
    obstacles: np.ndarray | None = None,
    goal: np.ndarray | None = None,
    map_path: Path | None = None,
    plain_codes: bool = False,
) -> tuple[pd.DataFrame, dict[str, int]]:
    """Frames of one game in the raw schema, and its label/motion statistics. With the map's
    ``obstacles`` (K,4) and ``goal`` centre, a game that does not fit its map raises (check_map_fit).
    ``plain_codes``: the human's codes 2 and 3 mean up and down as the guide's (not swapped)."""
    raw = read_csv(game_path)
    g = numeric(raw, GAME_COLUMNS, game_path)
    if len(g) == 0:
        raise GuidepipeError(
            f"{game_path} has a header but no frames: an empty game. Remove it or re-export it."
        )
    p2_goal = (
        "P2_ReachedGoal" in raw.columns
        and pd.to_numeric(raw["P2_ReachedGoal"].iloc[-1], errors="coerce") == 1
    )
    check_labels(g, game_path, p2_goal)
    check_positions(g, game_path, params)
    check_leash(g, game_path, params)
    step = params.step_size
    robot, human = g[["P1_X", "P1_Y"]].to_numpy(), g[["P2_X", "P2_Y"]].to_numpy()
    start = start_spot(g, step)
    if obstacles is not None and first_inside(start[None], params.radius, obstacles) is not None:
        raise GuidepipeError(
            f"{game_path}: the players' start spot ({start[0]:g}, {start[1]:g}) overlaps an obstacle of its map "
            f"file (player radius {params.radius:g}). Check that the map file belongs to this game."
        )
    robot_before = np.vstack([start, robot[:-1]])
    human_before = np.vstack([start, human[:-1]])
    robot_motion = motion_actions(robot - robot_before, step, game_path, "guide (P1)")
    human_motion = motion_actions(human - human_before, step, game_path, "human (P2)")
    if obstacles is not None and goal is not None:
        success = g["P1_ReachedGoal"].iloc[-1] == 1
        check_map_fit(robot, human, success, goal, obstacles, params, game_path, map_path)

    robot_action = g["P1_Direction"].to_numpy().astype(np.int8)
    codes = g["P2_Direction"].to_numpy().astype(int)
    human_label = (PLAIN_LABEL_ACTION if plain_codes else HUMAN_LABEL_ACTION)[codes]
    up_down = np.isin(human_motion, (UP, DOWN))  # where the two readings of the codes differ
    collided = (g["P2_Crashed"].to_numpy() == 1) & (human_motion == STAY)
    human_action = np.where(collided, human_label, human_motion).astype(np.int8)
    dragged = (robot_motion != STAY) & (robot_motion != robot_action)

    n = len(g)
    last = np.arange(n) == n - 1
    success = last & (g["P1_ReachedGoal"].to_numpy() == 1)
    collision = last & ~success  # check_labels: the last row reaches the goal or collides
    bumped = g["P1_Crashed"].to_numpy() == 1
    w = params.rewards
    reward = w.step + w.robot_collision * bumped + w.goal * success + w.human_collision * collision
    frames = pd.DataFrame(
        {
            "episode": episode, "t": np.arange(n),
            "robot_x": robot_before[:, 0], "robot_y": robot_before[:, 1],
            "human_x": human_before[:, 0], "human_y": human_before[:, 1],
            "robot_action": robot_action, "human_action": human_action,
            "robot_bumped": bumped, "human_collision": collision, "success": success, "dragged": dragged,
            "reward": reward, "terminal": last, "truncated": False, "skill": -1,
        }
    )  # fmt: skip
    stats = {
        "human_label_motion_disagreements": int((human_label != human_motion).sum()),
        "human_stay_label_with_motion": int(((human_label == STAY) & (human_motion != STAY)).sum()),
        "human_move_label_without_motion": int(((human_label != STAY) & (human_motion == STAY)).sum()),
        "human_collision_frames": int(collided.sum()),
        "robot_label_motion_disagreements": int((robot_motion != robot_action).sum()),
        "both_labels_none": int(((g["P1_Direction"] == STAY) & (g["P2_Direction"] == STAY)).sum()),
        "human_vertical_moves_plain_codes": int((PLAIN_LABEL_ACTION[codes] == human_motion)[up_down].sum()),
        "human_vertical_moves_swapped_codes": int((HUMAN_LABEL_ACTION[codes] == human_motion)[up_down].sum()),
    }
    return frames, stats


def input_hash(directory: Path, games: list[GameFiles]) -> str:
    """sha256 over the bytes of every imported CSV file, so a changed recording is noticed."""
    h = hashlib.sha256()
    for files in games:
        for path in (files.map, files.game):
            h.update(path.name.encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def import_recordings(
    directory: str | Path, params: EnvParams, limit: int = 0
) -> tuple[pd.DataFrame, pd.DataFrame, dict]:
    """(frames, maps, summary) of every game in ``directory`` (the first ``limit`` in number order
    when ``limit`` > 0); raises on the first broken file."""
    directory = Path(directory)
    games = find_games(directory, limit)
    frames, goals, obstacles, totals = _import_games(games, params, plain_codes=False)
    plain = totals["human_vertical_moves_plain_codes"] > totals["human_vertical_moves_swapped_codes"]
    if plain:  # a recorder without the shared recordings' swap: read every game's codes as the guide's
        frames, goals, obstacles, totals = _import_games(games, params, plain_codes=True)
    k = max(max(len(o) for o in obstacles), 1)
    padded = np.zeros((len(games), k, 4))
    mask = np.zeros((len(games), k), dtype=bool)
    for i, o in enumerate(obstacles):
        padded[i, : len(o)], mask[i, : len(o)] = o, True
    numbers = np.array([f.number for f in games])
    maps = schema.maps_frame(numbers, np.stack(goals), padded, mask)
    summary = {"games": len(games), **totals, "human_codes": "plain" if plain else "swapped"}
    skipped = unmatched_files(directory)
    if skipped:  # in the manifest only when there are any: a clean folder's manifest is as before
        summary["skipped_files"] = skipped
    summary["input_hash"] = input_hash(directory, games)
    return pd.concat(frames, ignore_index=True), maps, summary


def _import_games(
    games: list[GameFiles], params: EnvParams, plain_codes: bool
) -> tuple[list, list, list, dict]:
    """Frames, goal centres and obstacles of each game, and the sums of their statistics. The human's
    codes are read one way for the whole dataset: a recorder either swaps them or not, and a game's
    own vertical moves may be too few to tell (its collision frame is the only one read by code)."""
    frames, goals, obstacles, totals = [], [], [], {}
    for files in games:
        goal, obs = read_map(files.map, params)
        game, stats = import_game(files.number, files.game, params, obs, goal, files.map, plain_codes)
        frames.append(game)
        goals.append(goal)
        obstacles.append(obs)
        for key, value in stats.items():
            totals[key] = totals.get(key, 0) + value
    return frames, goals, obstacles, totals
