"""Processed datasets: round trip by memory map, interrupted writes, read errors, the missing-data hint."""

from __future__ import annotations

import json
import re
import shlex

import numpy as np
import pytest

from guidepipe.data import keys, processed
from guidepipe.data.processed import load_processed, read_processed, write_processed
from guidepipe.data.transitions import build_transitions
from guidepipe.errors import GuidepipeError
from guidepipe.files import writer_tag

S = 4


@pytest.fixture
def table(make_frames):
    return build_transitions(make_frames([[(1, S), (0, 2), (3, S)], [(2, S), (1, 1)]]), 0.99, 0.5, seed=0)


def chunks(n, width=3, size=2):
    obs = np.arange(n * width, dtype=np.float32).reshape(n, width)
    return [obs[a : a + size] for a in range(0, n, size)], obs


def test_round_trip_by_memory_map(tmp_path, table):
    parts, obs = chunks(len(table))
    write_processed(tmp_path / "p", parts, (3,), "float32", table, {"frames_removed": 0})
    ds = read_processed(tmp_path / "p")
    assert isinstance(ds.obs, np.memmap) and not ds.obs.flags.writeable
    np.testing.assert_array_equal(ds.obs, obs)
    assert ds.transitions.split.tolist() == table.split.tolist()
    assert set(ds.split("train")).isdisjoint(ds.split("val"))
    assert ds.meta["rows"] == 5 and ds.meta["obs_shape"] == [3] and ds.meta["frames_removed"] == 0


def test_interrupted_write_leaves_nothing_a_reader_accepts(tmp_path, table, monkeypatch):
    def crash(*args, **kwargs):
        raise KeyboardInterrupt  # as if killed right after obs.npy was written

    monkeypatch.setattr(processed, "_write_transitions", crash)
    with pytest.raises(KeyboardInterrupt):
        write_processed(tmp_path / "p", chunks(len(table))[0], (3,), "float32", table, {})
    assert not (tmp_path / "p").exists()
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(GuidepipeError, match="does not exist"):
        read_processed(tmp_path / "p")


def test_truncated_obs(tmp_path, table):
    write_processed(tmp_path / "p", chunks(len(table))[0], (3,), "float32", table, {})
    data = (tmp_path / "p" / "obs.npy").read_bytes()
    (tmp_path / "p" / "obs.npy").write_bytes(data[:-8])
    with pytest.raises(GuidepipeError, match="obs.npy cannot be read.*truncated"):
        read_processed(tmp_path / "p")


def test_nan_features_and_wrong_version(tmp_path, table):
    parts, obs = chunks(len(table))
    obs[3, 1] = np.nan
    write_processed(tmp_path / "p", [obs], (3,), "float32", table, {})
    with pytest.raises(GuidepipeError, match="row 3 holds NaN"):
        read_processed(tmp_path / "p")
    meta_path = tmp_path / "p" / "meta.json"
    meta_path.write_text(json.dumps({**json.loads(meta_path.read_text()), "schema_version": 0}))
    with pytest.raises(GuidepipeError, match="schema version 0"):
        read_processed(tmp_path / "p")


def test_shape_mismatch(tmp_path, table):
    write_processed(tmp_path / "p", chunks(len(table))[0], (3,), "float32", table, {})
    table.iloc[:-1].to_parquet(tmp_path / "p" / "transitions.parquet", index=False)
    with pytest.raises(GuidepipeError, match="obs.npy has shape"):
        read_processed(tmp_path / "p")


@pytest.mark.parametrize(
    ("column", "value", "named"),
    [
        ("action", 9, "'action' has value 9 at row 1"),
        ("next_index", 10**9, "'next_index' has value 1000000000 at row 1"),
        ("split", "test", "split 'test' at row 1 is not train or val"),
    ],
)
def test_values_the_trainer_indexes_with_are_checked(tmp_path, table, column, value, named):
    """An out-of-range action or next_index crashed training with an IndexError traceback."""
    write_processed(tmp_path / "p", chunks(len(table))[0], (3,), "float32", table, {})
    changed = table.astype({column: type(value)})
    changed.loc[1, column] = value
    changed.to_parquet(tmp_path / "p" / "transitions.parquet", index=False)
    with pytest.raises(GuidepipeError, match=f"{re.escape(named)}.*delete the dataset folder"):
        read_processed(tmp_path / "p")


@pytest.mark.parametrize(
    ("change", "named"),
    [
        (lambda t: t.assign(next_index=t.next_index.mask(t.index == 1, 0)), "next_index of row 1 (episode 0, t=1) is row 0"),
        (lambda t: t.assign(next_index=t.next_index.mask(t.index == 0, 3)), "is row 3 (episode 1,"),
        (lambda t: t.assign(split=["train"] * (len(t) - 1) + ["val"]), "has rows in both splits"),
    ],
)  # fmt: skip
def test_links_the_trainer_follows_are_checked(tmp_path, table, change, named):
    """A next_index pointing back, or into another game, and an episode in both splits trained without
    a word: the critic bootstrapped from the wrong row, validation scored rows it had trained on."""
    write_processed(tmp_path / "p", chunks(len(table))[0], (3,), "float32", table, {})
    change(table).to_parquet(tmp_path / "p" / "transitions.parquet", index=False)
    with pytest.raises(GuidepipeError, match=re.escape(named)):
        read_processed(tmp_path / "p")


def _command_in(message: str) -> list[str]:
    return shlex.split(re.search(r"`guidepipe preprocess ([^`]*)`", message).group(1))


@pytest.mark.parametrize(
    "overrides",
    [
        ("repr=pixel", "collect.games=7", "preprocess.seed=3"),
        ("collect=import", "collect.path=/x/rec", "repr=world"),
        (
            "collect=import",
            "collect.path='/x/rec, take 2 (copy)'",
            "repr=world",
        ),  # Hydra-quoted, in the command too
        ("env@collect_env=paper", "human@collect_human=noisy", "collect.skills=[{name:a,weight:1.0}]"),
    ],
)
def test_missing_dataset_names_the_exact_preprocess_command(compose_cfg, tmp_path, overrides):
    cfg = compose_cfg(*overrides, "train.epochs=2", stage="train")
    with pytest.raises(GuidepipeError) as err:
        load_processed(cfg)
    command = _command_in(str(err.value))
    assert {o for o in overrides if "skills" not in o} <= set(command) and f"paths.root={tmp_path}" in command
    assert "train.epochs=2" not in command
    # The command, run as given, addresses the very folder that was missing.
    root_free = [o for o in command if not o.startswith("paths.root=")]
    assert keys.processed_dir(compose_cfg(*root_free, stage="preprocess")) == keys.processed_dir(cfg)


def test_processed_dir_depends_on_the_config_sections(compose_cfg):
    base = keys.processed_dir(compose_cfg())
    assert keys.processed_dir(compose_cfg("train.epochs=3")) == base  # train options do not matter
    for change in (
        "repr.n_rays=90",
        "preprocess.val_fraction=0.3",
        "collect_human.epsilon=0.2",
        "collect_env.leash=40",
    ):
        assert keys.processed_dir(compose_cfg(change)) != base, change
    # the human the agents are evaluated against plays no part in the data
    assert keys.processed_dir(compose_cfg("human=noisy")) == base


KILLED_WRITER = """
import sys, time
import numpy as np, pandas as pd
from guidepipe.data.processed import write_processed
table = pd.read_parquet(sys.argv[2])
def chunks():
    yield np.zeros((2, 3), np.float32)
    print("obs half written", flush=True)
    time.sleep(60)  # killed here
    yield np.zeros((len(table) - 2, 3), np.float32)
write_processed(sys.argv[1], chunks(), (3,), "float32", table, {})
"""


def test_killed_writer_leaves_only_a_hidden_tmp_that_the_next_write_removes(tmp_path, table):
    import os
    import signal
    import subprocess
    import sys

    table.to_parquet(tmp_path / "t.parquet", index=False)
    target = tmp_path / "out" / "p"
    proc = subprocess.Popen(
        [sys.executable, "-c", KILLED_WRITER, str(target), str(tmp_path / "t.parquet")],
        stdout=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )  # fmt: skip
    assert proc.stdout.readline().strip() == "obs half written"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not target.exists()
    assert [p.name for p in target.parent.iterdir()] == [f".p.tmp-{writer_tag(proc.pid)}"]
    with pytest.raises(GuidepipeError, match="does not exist"):
        read_processed(target)
    write_processed(target, chunks(len(table))[0], (3,), "float32", table, {})
    assert [p.name for p in target.parent.iterdir()] == ["p"]
    assert len(read_processed(target).obs) == len(table)
