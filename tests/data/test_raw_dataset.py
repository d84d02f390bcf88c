"""Raw datasets: round trip, and read errors that say what is wrong."""

from __future__ import annotations

import json
import re

import numpy as np
import pandas as pd
import pytest

from guidepipe.data import schema
from guidepipe.data.raw import read_raw, write_raw
from guidepipe.errors import GuidepipeError

S = 4


@pytest.fixture
def written(tmp_path, make_frames, make_maps):
    frames = make_frames([[(S, S), (1, S), (0, 2)], [(2, S), (S, S)]])
    target = tmp_path / "raw" / "ds"
    write_raw(target, frames, make_maps(2), {"source": "test", "config": {}, "config_hash": "x"})
    return target, frames


def test_round_trip_keeps_schema_and_counts(written):
    target, frames = written
    ds = read_raw(target)
    assert list(ds.frames.columns) == list(schema.FRAME_COLUMNS)
    assert {c: str(t) for c, t in ds.frames.dtypes.items()} == schema.FRAME_COLUMNS
    pd.testing.assert_frame_equal(ds.frames, frames)
    assert ds.manifest["counts"]["frames"] == 5 and ds.manifest["counts"]["idle_frames"] == 2
    assert ds.manifest["schema_version"] == schema.SCHEMA_VERSION and len(ds.content_hash) == 64
    assert ds.maps.n_obstacles.tolist() == [1, 1]


def test_every_game_counted_has_one_outcome(written):
    """counts had "unfinished", games with neither end flag, always 0 since write_raw refuses such a
    game: the outcomes alone add up to the games."""
    n = read_raw(written[0]).manifest["counts"]
    assert "unfinished" not in n
    assert n["success"] + n["human_collision"] + n["timeout"] == n["episodes"] == 2


def test_wrong_schema_version(written):
    target, _ = written
    manifest = json.loads((target / "manifest.json").read_text())
    (target / "manifest.json").write_text(json.dumps({**manifest, "schema_version": 99}))
    with pytest.raises(GuidepipeError, match="schema version 99"):
        read_raw(target)


def test_manifest_that_is_not_an_object(written):
    target, _ = written
    (target / "manifest.json").write_text("[]")
    with pytest.raises(GuidepipeError, match="holds a JSON list, not the manifest object"):
        read_raw(target)


def test_truncated_parquet(written):
    target, _ = written
    data = (target / "frames.parquet").read_bytes()
    (target / "frames.parquet").write_bytes(data[: len(data) // 2])
    with pytest.raises(GuidepipeError, match="frames.parquet cannot be read.*truncated or corrupted"):
        read_raw(target)


def test_nan_names_column_and_row(written):
    target, frames = written
    frames = frames.copy()
    frames.loc[3, "human_y"] = np.nan
    frames.to_parquet(target / "frames.parquet", index=False)
    with pytest.raises(GuidepipeError, match="column 'human_y' is NaN or infinite in 1 row.*row 3"):
        read_raw(target)


@pytest.mark.parametrize(("column", "nullable"), [("t", "Int32"), ("terminal", "boolean")])
def test_null_in_an_integer_or_bool_column_names_column_and_row(written, column, nullable):
    """Another writer's nullable column read back as pandas' Int32/boolean: np.dtype raised TypeError."""
    target, frames = written
    frames = frames.astype({column: nullable})
    frames.loc[2, column] = pd.NA
    frames.to_parquet(target / "frames.parquet", index=False)
    with pytest.raises(GuidepipeError, match=f"column '{column}' is missing \\(null\\) in 1 row.*row 2"):
        read_raw(target)


def test_nullable_dtypes_without_nulls_pass_the_schema_check(written):
    _, frames = written
    schema.check_frames(frames.astype({"t": "Int32", "terminal": "boolean"}), "frames.parquet")


def test_out_of_range_action(written):
    target, frames = written
    frames.assign(robot_action=np.int8(7)).to_parquet(target / "frames.parquet", index=False)
    with pytest.raises(GuidepipeError, match="'robot_action' has value 7 at row 0"):
        read_raw(target)


def test_two_games_under_one_episode_id_are_refused(written, make_maps):
    """A dataset written by another tool with two games merged under one id (an import once wrapped
    game numbers past int32 so): preprocess failed later on an array shape naming no file."""
    target, frames = written
    merged = frames.assign(episode=np.int32(0))
    merged.to_parquet(target / "frames.parquet", index=False)
    with pytest.raises(GuidepipeError, match=r"frames.parquet: episode 0 has step t=0 twice"):
        read_raw(target)
    frames.to_parquet(target / "frames.parquet", index=False)
    maps = make_maps(2).assign(episode=np.int32(1))
    maps.to_parquet(target / "maps.parquet", index=False)
    with pytest.raises(GuidepipeError, match="more than one map for episode 1"):
        read_raw(target)


def test_changed_file_fails_the_content_hash(written, make_frames):
    target, frames = written
    frames.assign(reward=np.float32(0.5)).to_parquet(target / "frames.parquet", index=False)
    with pytest.raises(GuidepipeError, match="do not match the content hash"):
        read_raw(target)


def test_empty_and_missing(tmp_path, make_frames, make_maps):
    empty = make_frames([[(1, S)]]).iloc[:0]
    with pytest.raises(GuidepipeError, match="empty"):
        write_raw(tmp_path / "e", empty, make_maps(1), {"source": "test"})
    assert not (tmp_path / "e").exists()
    with pytest.raises(GuidepipeError, match="does not exist. Make it with X"):
        read_raw(tmp_path / "nope", missing_hint="Make it with X")
    (tmp_path / "half").mkdir()
    with pytest.raises(GuidepipeError, match="manifest.json is missing"):
        read_raw(tmp_path / "half")


@pytest.mark.parametrize(
    ("change", "named"),
    [
        (lambda f, m: (f.astype({"episode": "int64"}).assign(episode=lambda d: d.episode * 2**32), m),
         "column 'episode' has value 4294967296 at row 3"),
        (lambda f, m: (f.assign(terminal=f.t == 0), m), "episode 0 is terminal at t=0 (row 0) but goes on to t=2"),
        (lambda f, m: (f, m.assign(obs_0_w=-50.0)), "obstacle 0 of episode 0 (row 0) has size -50 x"),
    ],
)  # fmt: skip
def test_values_no_game_can_hold_are_refused(written, make_maps, change, named):
    """Another tool's files with these passed: ids past int32 merged two games when stored, a game went
    on after its end, an obstacle had a negative width."""
    target, frames = written
    frames, maps = change(frames, make_maps(2))
    frames.to_parquet(target / "frames.parquet", index=False)
    maps.to_parquet(target / "maps.parquet", index=False)
    with pytest.raises(GuidepipeError, match=re.escape(named)) as caught:
        read_raw(target)
    assert "another tool wrote it" in str(caught.value)


RULES = {
    "width": 400.0,
    "height": 300.0,
    "rewards": {"goal": 1.0, "human_collision": -1.0, "robot_collision": -0.1, "step": -0.01},
}


@pytest.mark.parametrize(
    ("change", "named"),
    [
        (lambda f, m: (f.assign(terminal=False), m),
         "episode 0 ends at t=2 (row 2) with neither terminal nor truncated set (2 episode(s) in all)"),
        (lambda f, m: (f.assign(success=False), m),
         "episode 0 at t=2 (row 2; 2 row(s) in all) is terminal but neither a success nor a human collision"),
        (lambda f, m: (f.assign(t=f.t + 1), m), "episode 0 starts at t=1 (row 0), not t=0"),
        (lambda f, m: (f.assign(t=f.t.where(f.index != 2, 3)), m),
         "episode 0 has no step t=2 (row 2 holds t=3; its 3 rows run from t=0 to t=3)"),
        (lambda f, m: (f, m.assign(goal_x=m.goal_x.where(m.episode == 0, 450.0))),
         "the goal centre (450, 200) of episode 1 (row 1) is off the 400 x 300 map"),
        (lambda f, m: (f, m.assign(obs_0_x=m.obs_0_x.where(m.episode == 0, 400.0))),
         "obstacle 0 of episode 1 (row 1), the rectangle at (400, 120) of size 40 x 30, lies entirely off "
         "the 400 x 300 map"),
        (lambda f, m: (f, m.assign(obs_0_y=-30.0)),
         "obstacle 0 of episode 0 (row 0), the rectangle at (150, -30) of size 40 x 30, lies entirely off "
         "the 400 x 300 map of the manifest's collect_env (2 obstacle(s) in all)"),
        (lambda f, m: (f.assign(reward=np.float32(0.5)), m),
         "episode 0 at t=0 (row 0; 5 row(s) in all) has reward 0.5, not -0.01"),
    ],
)  # fmt: skip
def test_games_that_break_the_documented_rules_are_refused_by_writer_and_reader(
    tmp_path, make_frames, make_maps, change, named
):
    """write_raw (the writer docs/reference.md gives other tools) took these and preprocess built features
    from them: a game cut off before its end, a terminal frame with no outcome, steps not 0, 1, 2, ..., a
    goal or an obstacle off the map (which the importer refuses in a map file), rewards not the
    manifest's weighted sum."""
    frames = make_frames([[(S, S), (1, S), (0, 2)], [(2, S), (S, S)]])
    manifest = {"source": "live", "config": {"collect_env": RULES}, "config_hash": "x"}
    target = tmp_path / "raw" / "ds"
    write_raw(target, frames, make_maps(2), manifest)
    broken_frames, broken_maps = change(frames, make_maps(2))
    with pytest.raises(GuidepipeError, match=re.escape(named)):
        write_raw(tmp_path / "raw" / "new", broken_frames, broken_maps, manifest)
    assert not (tmp_path / "raw" / "new").exists()
    broken_frames.to_parquet(target / "frames.parquet", index=False)
    broken_maps.to_parquet(target / "maps.parquet", index=False)
    with pytest.raises(GuidepipeError, match=re.escape(named)) as caught:
        read_raw(target)
    assert "frames.parquet" in str(caught.value) or "maps.parquet" in str(caught.value)


def test_an_obstacle_partly_on_the_map_is_kept(tmp_path, make_frames, make_maps):
    """Only an obstacle wholly off the map is refused: one over the border blocks the part on the map."""
    frames = make_frames([[(S, S), (1, S)]])
    maps = make_maps(1).assign(obs_0_x=380.0, obs_0_y=-20.0)
    write_raw(tmp_path / "ds", frames, maps, {"source": "live", "config": {"collect_env": RULES}})
    assert read_raw(tmp_path / "ds").maps.obs_0_x.iat[0] == 380.0


def test_outcome_flags_follow_the_rules(make_frames):
    """A success or collision flag off the end, both at once, or terminal and truncated together."""
    frames = make_frames([[(S, S), (1, S), (0, 2)]])
    for change, named in (
        (
            frames.assign(success=frames.t >= 1),
            "at t=1 (row 1; 1 row(s) in all) has success or human_collision",
        ),
        (frames.assign(human_collision=frames.terminal), "is both a success and a human collision"),
        (frames.assign(truncated=frames.terminal), "is both terminal and truncated"),
    ):
        with pytest.raises(GuidepipeError, match=re.escape(named)):
            schema.check_frames(change, "frames.parquet")


def test_without_map_size_or_weights_in_the_manifest_goals_and_rewards_are_not_checked(
    tmp_path, make_frames, make_maps
):
    """The map's size and the reward weights come from the manifest's collect_env; a manifest without
    them (an older tool's) is read as before."""
    frames = make_frames([[(S, S), (1, S)]]).assign(reward=np.float32(0.5))
    write_raw(tmp_path / "ds", frames, make_maps(1).assign(goal_x=900.0), {"source": "test", "config": {}})
    assert read_raw(tmp_path / "ds").maps.goal_x.iat[0] == 900.0


def test_rewards_of_large_weights_pass_as_stored_in_float32(tmp_path, make_frames, make_maps):
    """The check's absolute 1e-5 refused the tool's own games with goal=1000 (float32 holds 999.999 to
    about 2e-5), after collect had played them all."""
    weights = {"goal": 1000.0, "human_collision": -1000.0, "robot_collision": -0.1, "step": -0.001}
    frames = make_frames([[(S, S), (1, S), (0, 2)]])
    expected = (
        weights["step"] + weights["goal"] * frames.success + weights["robot_collision"] * frames.robot_bumped
    )
    frames = frames.assign(reward=expected.astype(np.float32))
    manifest = {
        "source": "live",
        "config": {"collect_env": {**RULES, "rewards": weights}},
        "config_hash": "x",
    }
    write_raw(tmp_path / "ds", frames, make_maps(1), manifest)
    assert read_raw(tmp_path / "ds").frames.reward.iat[-1] == np.float32(999.999)
    off = frames.assign(reward=frames.reward.where(~frames.success, np.float32(999.9)))
    with pytest.raises(GuidepipeError, match="has reward 999.9, not 999.999"):
        write_raw(tmp_path / "off", off, make_maps(1), manifest)
