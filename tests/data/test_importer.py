"""The importer of recorded games: semantics on fixtures, each broken input, and the shared recordings."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from guidepipe.data import keys
from guidepipe.data.importer import import_recordings
from guidepipe.env.params import DOWN, LEFT, RIGHT, STAY, UP, EnvParams
from guidepipe.errors import GuidepipeError
from guidepipe.stages import checkpoints, collect
from guidepipe.tracking import NullTracker

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "datasets" / "human-human-smallmap" / "raw"
PARAMS = EnvParams(goal_radius=12.5, n_obstacles=6)


@pytest.fixture
def games(recorded_games):
    return recorded_games


def test_state_is_before_the_frame_and_actions_follow_the_rules(games):
    frames, maps, summary = import_recordings(games, PARAMS)
    g = frames[frames.episode == 0]
    assert g[["robot_x", "robot_y"]].to_numpy().tolist() == [
        [100, 100],
        [100, 100],
        [102, 100],
        [102, 100],
        [102, 100],
        [102, 102],
    ]
    assert g[["human_x", "human_y"]].to_numpy().tolist() == [[100, 100]] * 4 + [[100, 102], [100, 104]]
    assert g.robot_action.tolist() == [STAY, RIGHT, UP, STAY, LEFT, STAY]  # the guide's labels
    assert g.human_action.tolist() == [STAY, STAY, STAY, DOWN, DOWN, RIGHT]  # from motion: code 2 moved down
    assert g.robot_bumped.tolist() == [False, False, True, False, False, False]
    assert g.dragged.tolist() == [False, False, False, False, True, False]
    assert g.success.tolist() == [False] * 5 + [True] and g.terminal.tolist() == [False] * 5 + [True]
    np.testing.assert_allclose(g.reward, [-0.01, -0.01, -0.11, -0.01, -0.01, 0.99], atol=1e-6)
    assert not frames.truncated.any() and (frames.skill == -1).all()
    assert maps.loc[0, ["goal_x", "goal_y"]].tolist() == [114, 104]  # the fixture's corner (104, 94) + 10
    assert maps.loc[0, ["obs_0_x", "obs_0_y", "obs_0_w", "obs_0_h", "n_obstacles"]].tolist() == [
        300,
        200,
        40,
        40,
        2,
    ]
    assert summary["games"] == 2


def test_start_spot_when_the_human_moves_in_row_0_and_collision_action(games):
    frames, _, summary = import_recordings(games, PARAMS)
    g = frames[frames.episode == 1]
    assert g[["human_x", "human_y"]].to_numpy()[0].tolist() == [50, 50]  # the guide stood still: its spot
    assert g.human_action.tolist() == [RIGHT, STAY, UP]  # the collision frame: the swapped label (3 = up)
    assert g.human_collision.tolist() == [False, False, True] and not g.success.any()
    assert g.reward.iloc[-1] == pytest.approx(-1.01)
    assert summary["human_move_label_without_motion"] == 1 and summary["human_collision_frames"] == 1
    assert summary["human_label_motion_disagreements"] == 1 and summary["human_stay_label_with_motion"] == 0


def _break(folder: Path, case: str, header: str) -> str:
    """Damage the fixture in one way; returns a fragment the error message must contain."""
    game = folder / "game_data_01.csv"
    lines = game.read_text().splitlines()
    if case == "missing map file":
        (folder / "map_data_01.csv").unlink()
        return "map_data_01.csv is missing"
    if case == "missing column":
        game.write_text("\n".join(ln.split(",", 1)[1] for ln in lines) + "\n")  # drop P1_X
        return "game_data_01.csv has no column P1_X"
    if case == "row of commas inside the game":  # a lost frame, unlike the rows a spreadsheet appends
        game.write_text("\n".join([*lines[:3], "," * lines[0].count(","), *lines[3:]]) + "\n")
        return "game_data_01.csv row 2 (line 4), column P1_X: an empty cell is not a number"
    if case == "semicolon-separated":
        game.write_text("\n".join(ln.replace(",", ";") for ln in lines) + "\n")
        return "The header holds ';': the file must be comma-separated"
    if case == "non-number":
        cells = lines[2].split(",")
        cells[6] = "5x"
        lines[2] = ",".join(cells)
        game.write_text("\n".join(lines) + "\n")
        return "game_data_01.csv row 1 (line 3), column P2_X: '5x' is not a number"
    if case == "jump":
        cells = lines[3].split(",")
        cells[0] = str(int(cells[0]) + 4)
        lines[3] = ",".join(cells)
        game.write_text("\n".join(lines) + "\n")
        return "game_data_01.csv row 2 (line 4): the guide (P1) moves by (4, 0)"
    if case == "empty game":
        game.write_text(header + "\n")
        return "game_data_01.csv has a header but no frames"
    if case == "truncated game":
        game.write_text("\n".join(lines[:-1]) + "\n")  # the collision row is cut off
        return "game_data_01.csv row 1 (line 3): the game ends without a terminal flag"
    if case == "duplicate game number":
        (folder / "game_data_1.csv").write_text(game.read_text())
        return "both give game number 1"
    if case == "game number past int32":  # 2**32 wrapped onto game 0 and the two games merged
        (folder / "game_data_4294967296.csv").write_text(game.read_text())
        (folder / "map_data_4294967296.csv").write_text((folder / "map_data_01.csv").read_text())
        return "game_data_4294967296.csv has game number 4294967296, above 2147483647"
    if case == "folder named like a game":
        (folder / "game_data_02.csv").mkdir()
        return "game_data_02.csv is not a file"
    if case == "player far off the map":
        cells = lines[1].split(",")
        cells[6] = "900"
        lines[1] = ",".join(cells)
        game.write_text("\n".join(lines) + "\n")
        return "game_data_01.csv row 0 (line 2), column P2_X: 900 is more than 1.2 leash lengths (60) off the map"
    if case == "unreadable csv":
        game.write_bytes(b"\xff\xfe\x00garbage")
        return "Re-export it as comma-separated UTF-8 text"
    if case == "row cut mid-row":  # the flags survive the cut: without a width check it imports
        game.write_text("\n".join(lines[:-1] + [",".join(lines[-1].split(",")[:10])]))
        return "game_data_01.csv line 4 holds only 10 of the header's 13 fields (no P2_ReachedGoal, P2_Score, Timestamp): the row is cut short"
    if case == "trailing comma on the rows":  # pandas would take P1_X as the index, shifting the columns
        game.write_text("\n".join([lines[0]] + [ln + "," for ln in lines[1:]]) + "\n")
        return "game_data_01.csv line 2 holds 14 fields, more than the header's 13"
    if case == "column named twice":
        game.write_text("\n".join([lines[0] + ",P2_X"] + [ln + ",999" for ln in lines[1:]]) + "\n")
        return "game_data_01.csv: the header names column P2_X more than once"
    if case == "NUL bytes":  # the tail of a file cut short on disk
        game.write_bytes(game.read_bytes() + b"\x00" * 64)
        return "game_data_01.csv holds NUL bytes"
    if case in ("NaN written out", "both terminal flags"):
        row, col, value = (1, 6, "NaN") if case == "NaN written out" else (3, 4, "1")
        cells = lines[row].split(",")
        cells[col] = value
        lines[row] = ",".join(cells)
        game.write_text("\n".join(lines) + "\n")
        if case == "NaN written out":
            return "game_data_01.csv row 0 (line 2), column P2_X: 'NaN' is not a number"
        return "game_data_01.csv row 2 (line 4): the last row sets both P1_ReachedGoal and P2_Crashed"
    if case == "separator hint line":  # as a spreadsheet exports
        game.write_text("sep=,\n" + "\n".join(lines) + "\n")
        return "game_data_01.csv line 1 is 'sep=,', a spreadsheet's separator hint"
    if case == "dangling link":
        (folder / "game_data_02.csv").symlink_to(folder / "gone" / "game_data_02.csv")
        return "game_data_02.csv is a link to"
    if case == "players apart at the start":  # the file's first rows cut off
        cells = lines[1].split(",")
        cells[6] = "62"  # the human 12 right of the guide, which did not move in row 0
        lines[1] = ",".join(cells)
        game.write_text("\n".join(lines) + "\n")
        return "game_data_01.csv row 0 (line 2): the human (P2) stands (12, 0) from the start spot"
    if case == "only P2_ReachedGoal":
        cells = lines[-1].split(",")
        cells[9], cells[10] = "0", "1"  # no P2_Crashed; the human's goal flag without the guide's
        lines[-1] = ",".join(cells)
        game.write_text("\n".join(lines) + "\n")
        return "the last row sets P2_ReachedGoal but not P1_ReachedGoal"
    if case == "a success far from its goal":  # game 00 on a map whose goal is elsewhere
        success_map = folder / "map_data_00.csv"
        header, row = success_map.read_text().splitlines()[:2]
        success_map.write_text(header + "\n" + ",".join(["300", "200", *row.split(",")[2:]]) + "\n")
        return "game_data_00.csv row 5 (line 7): P1_ReachedGoal is set but the human (P2) is 233.5 from the goal centre (310, 210)"
    the_map = folder / "map_data_01.csv"
    map_header, map_row = the_map.read_text().splitlines()[:2]
    values = map_row.split(",")
    if case == "human inside an obstacle":  # another game's map: the start is free, the first step is not
        values[2:6] = ["56", "40", "20", "20"]
        the_map.write_text(map_header + "\n" + ",".join(values) + "\n")
        return "game_data_01.csv row 0 (line 2): the human (P2) at (52, 50) stands inside an obstacle"
    if case == "human in the goal before the end":
        values[0:2] = ["42", "40"]  # the goal's centre (52, 50): where the human stands from row 0 on
        the_map.write_text(map_header + "\n" + ",".join(values) + "\n")
        return "game_data_01.csv row 0 (line 2): the human (P2) is 0.0 from the goal centre (52, 50), inside the goal"
    if case == "two map rows":
        the_map.write_text("\n".join([map_header, map_row, map_row]) + "\n")
        return "map_data_01.csv has 2 map rows"
    if case == "goal off the map":
        values[0] = "5000"
        the_map.write_text(map_header + "\n" + ",".join(values) + "\n")
        return "map_data_01.csv: the goal centre (5010, 110) is off the 400 x 300 map"
    if case == "obstacle of negative size":
        values[4] = "-50"
        the_map.write_text(map_header + "\n" + ",".join(values) + "\n")
        return "map_data_01.csv, obstacle 0: width -50 and height 40 must both be positive"
    if case == "obstacle off the map":
        values[2], values[3] = "900", "-500"
        the_map.write_text(map_header + "\n" + ",".join(values) + "\n")
        return "map_data_01.csv, obstacle 0: the rectangle at (900, -500) of size 40 x 40 lies entirely off"
    if case == "players farther apart than a leash":  # another leash length, or P1 of another game
        cells = lines[1].split(",")
        cells[0] = "150"  # the guide 98 right of the human in row 0
        lines[1] = ",".join(cells)
        game.write_text("\n".join(lines) + "\n")
        return "game_data_01.csv row 0 (line 2): the guide (P1) and the human (P2) are 98.0 apart, more than 1.2 leash"
    if case == "start inside an obstacle":
        values[2:6] = ["40", "40", "30", "30"]  # covers the start spot (50, 50) of game 01
        the_map.write_text(map_header + "\n" + ",".join(values) + "\n")
        return "game_data_01.csv: the players' start spot (50, 50) overlaps an obstacle"
    raise ValueError(case)


BROKEN = [
    "missing map file", "missing column", "semicolon-separated", "non-number", "jump", "empty game", "truncated game",
    "duplicate game number", "game number past int32", "folder named like a game", "player far off the map", "unreadable csv",
    "row cut mid-row", "trailing comma on the rows", "column named twice", "NUL bytes", "NaN written out",
    "both terminal flags", "two map rows", "goal off the map", "obstacle of negative size",
    "obstacle off the map", "start inside an obstacle", "players apart at the start", "only P2_ReachedGoal",
    "a success far from its goal", "human inside an obstacle", "human in the goal before the end",
    "separator hint line", "dangling link", "row of commas inside the game", "players farther apart than a leash",
]  # fmt: skip


@pytest.mark.parametrize("case", BROKEN)
def test_broken_input_names_file_and_row_and_writes_nothing(games, recorded, compose_cfg, tmp_path, case):
    fragment = _break(games, case, recorded.GAME_HEADER)
    with pytest.raises(GuidepipeError) as err:
        import_recordings(games, PARAMS)
    assert fragment in str(err.value)
    cfg = compose_cfg("collect=import", f"collect.path={games}")
    with pytest.raises(GuidepipeError) as err:
        collect.run(cfg, NullTracker())
    assert fragment in str(err.value)
    assert not (tmp_path / "data").exists()


def _vary(text: str, variant: str) -> str:
    """One file of the recorded format, written another valid way."""
    lines = text.splitlines()
    if variant == "CRLF line ends":
        return "\r\n".join(lines) + "\r\n"
    if variant == "byte-order mark":
        return "\ufeff" + text
    if variant == "names and values padded":
        return "\n".join(", ".join(f" {c} " for c in ln.split(",")) for ln in lines) + "\n"
    if variant == "float values":  # 100.0 for 100, and no newline at the end
        rows = [",".join(f"{c}.0" if c.isdigit() else c for c in ln.split(",")) for ln in lines[1:]]
        return "\n".join(lines[:1] + rows)
    if variant == "columns reversed, one more":
        rows = [ln.split(",")[::-1] for ln in lines]
        return "\n".join(",".join(["note" if i == 0 else "x", *cells]) for i, cells in enumerate(rows)) + "\n"
    if variant == "trailing blank lines":
        return text + "\n  \n\n"
    if variant == "leading blank line":
        return "\n" + text
    if variant == "spreadsheet rows of commas":  # as Excel appends below the data
        empty = "," * lines[0].count(",")
        return "\n".join([*lines, empty, f" {empty}", empty]) + "\n"
    raise ValueError(variant)


@pytest.mark.parametrize(
    "variant",
    ["CRLF line ends", "byte-order mark", "names and values padded", "float values",
     "columns reversed, one more", "trailing blank lines", "leading blank line", "spreadsheet rows of commas"],
)  # fmt: skip
def test_valid_variations_of_the_format_import_the_same_frames(games, variant):
    frames, maps, summary = import_recordings(games, PARAMS)
    for path in games.iterdir():
        path.write_bytes(_vary(path.read_text(), variant).encode())
    frames2, maps2, summary2 = import_recordings(games, PARAMS)
    assert frames2.equals(frames) and maps2.equals(maps)
    assert summary2.pop("input_hash") != summary.pop("input_hash") and summary2 == summary


def test_maps_may_hold_any_number_of_obstacles(recorded, tmp_path):
    folder = tmp_path / "rec"
    for n, k in ((0, 0), (1, 10)):
        recorded.write_game(folder, n, recorded.success_game())
        names = [f"obs_{i}_{f}" for i in range(k) for f in ("x", "y", "width", "height")]
        values = [v for i in range(k) for v in (20 + 35 * i, 250, 30, 30)]
        (folder / f"map_data_{n:02d}.csv").write_text(
            ",".join(["goal_x", "goal_y", *names]) + "\n" + ",".join(map(str, [104, 94, *values])) + "\n"
        )
    frames, maps, _ = import_recordings(folder, PARAMS)
    assert maps.n_obstacles.tolist() == [0, 10] and maps.loc[1, "obs_9_x"] == 335
    assert frames.groupby("episode").size().tolist() == [6, 6]


def test_a_recorder_without_the_swapped_human_codes_gives_the_same_frames(games, tmp_path):
    # The shared recordings swap the human's codes 2 and 3; a recorder that does not would otherwise
    # get its collision frames' actions reversed (the one place the code, not the motion, decides).
    plain = tmp_path / "plain"
    plain.mkdir()
    for path in sorted(games.iterdir()):
        text = path.read_text()
        if path.name.startswith("game_data"):
            lines = text.splitlines()
            rows = [ln.split(",") for ln in lines[1:]]
            for cells in rows:
                cells[8] = {"2": "3", "3": "2"}.get(cells[8], cells[8])  # P2_Direction
            text = "\n".join([lines[0]] + [",".join(cells) for cells in rows]) + "\n"
        (plain / path.name).write_text(text)
    frames, maps, summary = import_recordings(games, PARAMS)
    frames2, maps2, summary2 = import_recordings(plain, PARAMS)
    pd.testing.assert_frame_equal(frames, frames2)
    assert summary["human_codes"] == "swapped" and summary2["human_codes"] == "plain"
    assert summary2["human_collision_frames"] == 1 and summary2["human_label_motion_disagreements"] == 1


def test_dragged_guide_moves_one_step_so_a_drag_is_not_a_jump(games):
    frames, _, _ = import_recordings(games, PARAMS)
    assert frames.dragged.sum() == 1  # row 4 of game 0: labelled left, moved down with the human


def test_game_numbers_need_not_be_zero_padded(recorded, tmp_path):
    folder = tmp_path / "rec"
    recorded.write_game(folder, 7, recorded.success_game())
    for name in ("game_data_07.csv", "map_data_07.csv"):
        (folder / name).rename(folder / name.replace("_07", "_7"))
    recorded.write_game(folder, 12, recorded.success_game())
    frames, maps, summary = import_recordings(folder, PARAMS)
    assert sorted(frames.episode.unique()) == maps.episode.tolist() == [7, 12]
    assert summary["games"] == 2


def test_missing_folder_and_no_games(tmp_path):
    with pytest.raises(GuidepipeError, match="is not a folder"):
        import_recordings(tmp_path / "nope", PARAMS)
    (tmp_path / "empty").mkdir()
    with pytest.raises(GuidepipeError, match="holds no game_data_NN.csv"):
        import_recordings(tmp_path / "empty", PARAMS)


@pytest.mark.skipif(not SHARED.is_dir(), reason="the shared recordings are not on this machine")
def test_shared_recordings(compose_cfg):
    cfg = compose_cfg("collect=import", f"collect.path={SHARED}")
    result = collect.run(cfg, NullTracker())
    n = result["counts"]
    assert (n["episodes"], n["frames"], n["idle_frames"]) == (80, 21252, 2940)
    assert n["success"] + n["human_collision"] == 80
    from guidepipe.data.raw import read_raw

    imp = read_raw(result["path"]).manifest["import"]
    assert imp["both_labels_none"] == 2940  # both recorded labels 4: the frames the paper removes
    assert imp["human_stay_label_with_motion"] == 0  # a human label 4 never comes with motion
    # Move labels without motion: the 9 collision frames (the other 5 of the 14 are row-0
    # first steps, which show motion once the start spot is taken from the guide).
    assert imp["human_move_label_without_motion"] == imp["human_collision_frames"] == 9


def test_preprocess_refuses_an_import_whose_recordings_changed(games, compose_cfg):
    from guidepipe.stages import preprocess

    cfg = compose_cfg("collect=import", f"collect.path={games}", "repr=world", stage="preprocess")
    collect.run(cfg, NullTracker())
    game = games / "game_data_00.csv"
    game.write_text(game.read_text().replace("12:00:00", "12:00:01", 1))
    with pytest.raises(GuidepipeError, match="changed after .* was imported from them"):
        preprocess.run(cfg, NullTracker())


def test_train_refuses_an_import_whose_recordings_changed_as_preprocess_does(games, compose_cfg):
    from guidepipe.stages import preprocess, train

    cfg = compose_cfg(
        "collect=import", f"collect.path={games}", "repr=world", "model=bc", "train.epochs=1", stage="train"
    )
    collect.run(cfg, NullTracker())
    preprocess.run(cfg, NullTracker())
    game = games / "game_data_00.csv"
    game.write_text(game.read_text().replace("12:00:00", "12:00:01", 1))
    with pytest.raises(GuidepipeError, match="changed after .* was imported from them"):
        train.run(cfg, NullTracker())  # it trained (or reused a model) on the old import without a word


def test_collect_games_imports_the_first_recorded_games(games, compose_cfg):
    frames, maps, summary = import_recordings(games, PARAMS, limit=1)
    assert summary["games"] == 1 and set(frames.episode) == {0} and len(maps) == 1
    cfg = compose_cfg("collect=import", f"collect.path={games}", "collect.games=1")
    assert collect.run(cfg, NullTracker())["counts"]["episodes"] == 1
    with pytest.raises(GuidepipeError, match=r"collect.games=3, but .* holds 2 games"):
        import_recordings(games, PARAMS, limit=3)


def test_a_partial_import_is_not_refused_as_changed(games, compose_cfg):
    from guidepipe.data.raw import read_raw
    from guidepipe.stages.preprocess import check_recordings_unchanged

    cfg = compose_cfg("collect=import", f"collect.path={games}", "collect.games=1", stage="preprocess")
    raw = read_raw(collect.run(cfg, NullTracker())["path"])
    game = games / "game_data_01.csv"  # a game the partial import did not read
    game.write_text(game.read_text().replace("12:00:00", "12:00:01", 1))
    assert "12:00:01" in game.read_text()
    check_recordings_unchanged(cfg, raw.path, raw.manifest)  # no error: the game it read is unchanged
    (games / "game_data_00.csv").write_text(
        (games / "game_data_00.csv").read_text().replace("12:00:00", "12:00:02", 1)
    )
    with pytest.raises(GuidepipeError, match="changed after"):
        check_recordings_unchanged(cfg, raw.path, raw.manifest)


def test_file_names_in_upper_case_pair_up_as_in_lower_case(recorded, tmp_path):
    folder = tmp_path / "rec"
    recorded.write_game(folder, 0, recorded.success_game())
    recorded.write_game(folder, 1, recorded.success_game())
    for name in ("game_data_01.csv", "map_data_01.csv"):
        (folder / name).rename(folder / name.replace(".csv", ".CSV"))  # as some tools export
    frames, maps, summary = import_recordings(folder, PARAMS)
    assert maps.episode.tolist() == [0, 1] and summary["games"] == 2


def test_files_named_almost_like_recordings_are_named_as_skipped(recorded, tmp_path, compose_cfg, capsys):
    """game_data_01_session2.csv was skipped without a word: the import reported fewer games."""
    folder = tmp_path / "rec"
    for n in (0, 1):
        recorded.write_game(folder, n, recorded.success_game())
    for name in ("game_data_01.csv", "map_data_01.csv"):
        (folder / name).rename(folder / name.replace("_01", "_01_session2"))
    (folder / "Copy of game_data_00.csv").write_bytes((folder / "game_data_00.csv").read_bytes())
    (folder / "notes.csv").write_text("a,b\n")  # not named like a recording: no note
    frames, maps, summary = import_recordings(folder, PARAMS)
    assert summary["games"] == 1 and summary["skipped_files"] == [
        "Copy of game_data_00.csv", "game_data_01_session2.csv", "map_data_01_session2.csv"
    ]  # fmt: skip
    cfg = compose_cfg("collect=import", f"collect.path={folder}", "collect.name=rec", stage="collect")
    collect.run(cfg, NullTracker())
    assert "3 file(s) named like recordings were skipped (Copy of game_data_00.csv" in capsys.readouterr().out
    recorded.write_game(tmp_path / "clean", 0, recorded.success_game())
    assert "skipped_files" not in import_recordings(tmp_path / "clean", PARAMS)[2]


def test_a_guide_a_leash_beyond_a_human_off_the_map_is_a_real_game(recorded, tmp_path):
    # The guide walks a leash past the bottom border (no wall check when recorded), the human follows and
    # collides with it (its centre at y 302), dragging the guide to y 352, more than a leash off the map.
    walk = [(3, None, 0, 4, None, 0)] * 25  # guide down to y 346, the human at 296
    follow = [(4, (0, 2), 0, 2, None, 0)] * 2 + [(4, (0, 2), 0, 2, None, 1)]  # human down, guide dragged
    rows = recorded.game_rows((100, 296), walk + follow)
    recorded.write_game(tmp_path / "rec", 0, rows, success=False)
    frames, _, summary = import_recordings(tmp_path / "rec", PARAMS)
    assert frames.robot_y.max() == 350 and frames.human_collision.iloc[-1]  # the state before the last row


def test_a_guide_wholly_inside_an_obstacle_means_another_games_map(recorded, tmp_path):
    walk = [(1, None, 0, 4, None, 0)] * 15  # the guide walks 30 right of the idle human at (100, 100)
    rows = recorded.game_rows((100, 100), [*walk, (4, None, 0, 3, (0, 0), 1)])  # then the human collides
    on_the_path = (118, 90, 24, 20)  # the guide's centre (130, 100) is 10 deep; the human is 18 clear
    recorded.write_game(tmp_path / "rec", 0, rows, obstacles=[on_the_path, (300, 200, 40, 40)], success=False)
    with pytest.raises(
        GuidepipeError, match=r"row 11 \(line 13\): the guide \(P1\) at \(124, 100\) stands wholly"
    ):
        import_recordings(tmp_path / "rec", PARAMS)
    touching = (133, 90, 24, 20)  # the guide's disc reaches 2 into it at the end: a drag can do that
    recorded.write_game(tmp_path / "rec", 0, rows, obstacles=[touching, (300, 200, 40, 40)], success=False)
    assert len(import_recordings(tmp_path / "rec", PARAMS)[0]) == len(rows)


def test_a_broken_pair_beyond_collect_games_is_not_read(recorded_games, recorded):
    (recorded_games / "map_data_02.csv").write_text((recorded_games / "map_data_01.csv").read_text())
    assert import_recordings(recorded_games, PARAMS, limit=2)[2]["games"] == 2
    with pytest.raises(GuidepipeError, match="map_data_02.csv has no game file beside it"):
        import_recordings(recorded_games, PARAMS)
    (recorded_games / "map_data_02.csv").unlink()
    (recorded_games / "map_data_00.csv").unlink()  # a broken pair among the games read still is refused
    with pytest.raises(GuidepipeError, match="map_data_00.csv is missing"):
        import_recordings(recorded_games, PARAMS, limit=1)


def test_the_name_suggested_for_changed_recordings_is_new_each_time(recorded, compose_cfg, tmp_path):
    import re

    folder = tmp_path / "rec"
    recorded.write_game(folder, 0, recorded.success_game())
    cfg = compose_cfg("collect=import", f"collect.path={folder}", "collect.name=rec")
    collect.run(cfg, NullTracker())
    suggested = []
    for n in (1, 2):  # a game more each time: the config is the same, the recordings are not
        recorded.write_game(folder, n, recorded.success_game())
        with pytest.raises(GuidepipeError, match="the input files changed") as err:
            collect.run(cfg, NullTracker())
        suggested.append(re.search(r"collect.name=(\S+) to keep both", str(err.value)).group(1))
        collect.run(compose_cfg("collect=import", f"collect.path={folder}", f"collect.name={suggested[-1]}"),
                    NullTracker())  # fmt: skip
    assert suggested[0] != suggested[1]  # following the second advice does not meet the first dataset


def test_one_recorded_game_is_too_few_and_the_hint_says_where_more_come_from(recorded, compose_cfg, tmp_path):
    from guidepipe.stages import preprocess

    recorded.write_game(tmp_path / "rec", 0, recorded.success_game())
    overrides = ("collect=import", f"collect.path={tmp_path / 'rec'}", "repr=world")
    collect.run(compose_cfg(*overrides), NullTracker())
    with pytest.raises(GuidepipeError, match="Add recorded games to collect.path"):
        preprocess.run(compose_cfg(*overrides, stage="preprocess"), NullTracker())


@pytest.mark.parametrize("resume", [False, True])
def test_a_model_of_recordings_that_changed_is_trained_again_not_reused(
    games, recorded, compose_cfg, capsys, resume
):
    """Checkpoints are addressed by the config alone: after a recording changed and was imported again
    under the same name (as preprocess's message says to), train skipped, "trained on this data"; with
    train.resume=true it continued the old data's last.pt and stamped it with the new data's hash."""
    import shutil

    import torch

    from guidepipe.algos.checkpoint import load_checkpoint
    from guidepipe.stages import preprocess, train

    cfg = compose_cfg(
        "collect=import", f"collect.path={games}", "repr=world", "model=bc", "train.epochs=1",
        "train.progress=false", "train.threads=1", "preprocess.val_fraction=0.5",
        f"train.resume={str(resume).lower()}", stage="train",
    )  # fmt: skip
    raw = collect.run(cfg, NullTracker())["path"]
    preprocess.run(cfg, NullTracker())
    first = train.run(cfg, NullTracker())
    old_weights = load_checkpoint(first["checkpoint"])["policy"]
    assert not first["skipped"] and train.run(cfg, NullTracker())["skipped"]  # resume too: it has finished
    recorded.write_game(games, 1, recorded.success_game())  # game 01 is another game now
    shutil.rmtree(raw)
    collect.run(cfg, NullTracker())
    preprocess.run(cfg, NullTracker())
    capsys.readouterr()
    again = train.run(cfg, NullTracker())
    out = capsys.readouterr().out
    assert not again["skipped"] and "training it again" in out and again["checkpoint"] == first["checkpoint"]
    new_weights = load_checkpoint(again["checkpoint"])["policy"]
    assert any(not torch.equal(old_weights[k], new_weights[k]) for k in old_weights)
    assert checkpoints.data_changed(cfg, Path(again["checkpoint"])) is None


@pytest.mark.parametrize("preprocessed", [True, False])
def test_evaluate_notes_a_checkpoint_trained_before_the_recordings_changed(
    games, recorded, compose_cfg, capsys, preprocessed
):
    """Also right after the new import, before preprocess has made its features (the note read the
    features' record of the raw data, which still named the old games)."""
    import shutil

    from guidepipe.config import env_params
    from guidepipe.evaluation.agents import build_agents
    from guidepipe.stages import preprocess, train

    over = ("collect=import", f"collect.path={games}", "repr=world", "model=bc", "train.epochs=1",
            "train.progress=false", "train.threads=1", "preprocess.val_fraction=0.5", "agent.agents=[bc]")  # fmt: skip
    cfg = compose_cfg(*over, stage="evaluate")
    raw = collect.run(cfg, NullTracker())["path"]
    preprocess.run(cfg, NullTracker())
    train.run(cfg, NullTracker())
    capsys.readouterr()
    build_agents(cfg, env_params(cfg.env, cfg.human))
    assert "note:" not in capsys.readouterr().out
    recorded.write_game(games, 1, recorded.success_game())
    shutil.rmtree(raw)
    collect.run(cfg, NullTracker())
    if preprocessed:
        preprocess.run(cfg, NullTracker())
    capsys.readouterr()
    assert "bc" in build_agents(cfg, env_params(cfg.env, cfg.human))
    out = capsys.readouterr().out
    assert "the raw data now has" in out and "guidepipe train model=bc" in out


def test_another_spelling_of_the_recordings_folder_is_the_same_dataset(games, compose_cfg, tmp_path):
    """A trailing slash or a `..` in collect.path or paths.shared, or a symlink to the shared folder,
    was "a different config"."""
    import shutil

    from guidepipe.stages import preprocess

    shared = tmp_path / "shared"
    shutil.copytree(games, shared / "recs")
    (tmp_path / "link").symlink_to(shared)
    spellings = [
        (f"paths.shared={shared}", "collect.path=${paths.shared}/recs"),
        (f"paths.shared={shared}/", "collect.path=${paths.shared}/recs"),
        (f"paths.shared={tmp_path}/rec/../shared", "collect.path=${paths.shared}/recs/"),
        (f"paths.shared={tmp_path / 'link'}", "collect.path=${paths.shared}/recs"),
        (f"paths.shared={shared}", f"collect.path={shared}/recs"),
        (f"paths.shared={shared}", "collect.path=shared/recs"),  # relative to paths.root
    ]
    for i, (shared_at, path) in enumerate(spellings):
        cfg = compose_cfg("collect=import", shared_at, path, "repr=world", stage="preprocess")
        assert collect.run(cfg, NullTracker())["reused"] is (i > 0)
        assert preprocess.run(cfg, NullTracker())["reused"] is (i > 0)
    outside = compose_cfg(
        "collect=import", f"collect.path={games}/", "collect.name=outside", stage="preprocess"
    )
    assert keys.sections(outside, ("collect",))["collect"]["path"] == str(games)


def test_settings_an_import_does_not_read_reuse_it(games, compose_cfg, capsys):
    """collect.seed, collect_env.max_steps or the obstacle sizes, which no recorded game depends on,
    made `collect` refuse the dataset as "made with a different config"."""
    base = ("collect=import", f"collect.path={games}")
    collect.run(compose_cfg(*base), NullTracker())
    for unread in (
        "collect.seed=5",
        "collect_env.max_steps=301",
        "collect_env.obstacle_min=20",
        "collect.max_steps=9",
    ):
        assert collect.run(compose_cfg(*base, unread), NullTracker())["reused"], unread
    with pytest.raises(GuidepipeError, match=r"collect_env.leash: 50.0 -> 60.0"):  # read: refused as before
        collect.run(compose_cfg(*base, "collect_env.leash=60"), NullTracker())


def test_recorded_games_features_simulate_the_default_human_whatever_collect_human_says(games, compose_cfg):
    """Recorded games have no human model, so their address holds collect_human at its defaults; the
    pull flags then simulate the default rules too (else a changed collect_human would reuse the
    features of other rules under the same name)."""
    from guidepipe.data.processed import load_processed
    from guidepipe.stages import preprocess

    base = ("collect=import", f"collect.path={games}", "repr=lidar")
    cfg = compose_cfg(*base, "collect_human.follow_steps=5", stage="preprocess")
    assert keys.processed_dir(cfg) == keys.processed_dir(compose_cfg(*base, stage="preprocess"))
    collect.run(cfg, NullTracker())
    preprocess.run(cfg, NullTracker())
    geometry = load_processed(cfg).meta["representation"]["geometry"]
    assert geometry["follow_steps"] == 3.0 and geometry["taut_margin"] == 0.5


def test_train_after_a_new_import_asks_for_preprocess_first(games, recorded, compose_cfg):
    """Features made from the old games would train a model of them, stamped as of the old data."""
    import shutil

    from guidepipe.stages import preprocess, train

    cfg = compose_cfg(
        "collect=import", f"collect.path={games}", "repr=world", "model=bc", "train.epochs=1",
        "train.progress=false", "train.threads=1", "preprocess.val_fraction=0.5", stage="train",
    )  # fmt: skip
    raw = collect.run(cfg, NullTracker())["path"]
    preprocess.run(cfg, NullTracker())
    first = train.run(cfg, NullTracker())
    recorded.write_game(games, 1, recorded.success_game())
    shutil.rmtree(raw)
    collect.run(cfg, NullTracker())
    with pytest.raises(GuidepipeError, match=r"now holds other games .*guidepipe preprocess"):
        train.run(cfg, NullTracker())
    assert Path(first["checkpoint"]).is_file()  # the old model is kept until one of the new games replaces it
    preprocess.run(cfg, NullTracker())
    assert not train.run(cfg, NullTracker())["skipped"]
