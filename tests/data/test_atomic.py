"""Atomic dataset directories: complete or absent, stale tmp folders cleaned."""

from __future__ import annotations

import os

import pytest

from guidepipe.data import atomic
from guidepipe.data.atomic import atomic_dir, clean_stale
from guidepipe.files import HOST


def test_complete_directory_appears_only_at_the_end(tmp_path):
    target = tmp_path / "ds"
    with atomic_dir(target) as tmp:
        (tmp / "a.txt").write_text("1")
        assert not target.exists() and tmp.name == f".ds.tmp-{os.getpid()}-{HOST}"
    assert (target / "a.txt").read_text() == "1"
    assert [p.name for p in tmp_path.iterdir()] == ["ds"]


def test_failure_leaves_nothing_and_keeps_the_old_directory(tmp_path):
    target = tmp_path / "ds"
    with atomic_dir(target) as tmp:
        (tmp / "old.txt").write_text("old")
    with pytest.raises(RuntimeError), atomic_dir(target) as tmp:
        (tmp / "new.txt").write_text("new")
        raise RuntimeError("crash mid-write")
    assert sorted(p.name for p in target.iterdir()) == ["old.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["ds"]


def test_replaces_an_existing_directory(tmp_path):
    target = tmp_path / "ds"
    for name in ("one", "two"):
        with atomic_dir(target) as tmp:
            (tmp / name).write_text(name)
    assert [p.name for p in target.iterdir()] == ["two"]
    assert [p.name for p in tmp_path.iterdir()] == ["ds"]


def test_stale_tmp_of_a_dead_writer_is_removed(tmp_path):
    target = tmp_path / "ds"
    dead = atomic.tmp_path(target, pid=2**22 + 12345)  # above Linux's largest pid_max: no such process
    dead.mkdir()
    (dead / "partial.npy").write_bytes(b"x")
    assert clean_stale(target) == [dead] and not dead.exists()


def _another_writer_finishes(target, name):
    """What a parallel writer of the same target does while this one still writes: its complete
    directory appears under the real name."""
    target.mkdir()
    (target / name).write_text(name)


@pytest.mark.parametrize("keep", [True, False])
def test_a_directory_written_meanwhile_is_kept_or_replaced_as_asked(tmp_path, keep):
    target = tmp_path / "ds"
    asked = []
    with atomic_dir(target, keep_existing=lambda found: asked.append(found) or keep) as tmp:
        (tmp / "mine").write_text("mine")
        _another_writer_finishes(target, "theirs")
    assert asked == [target]
    assert [p.name for p in target.iterdir()] == ["theirs" if keep else "mine"]
    assert [p.name for p in tmp_path.iterdir()] == ["ds"]


def test_a_refusal_of_the_directory_written_meanwhile_keeps_it_and_leaves_no_tmp(tmp_path):
    target = tmp_path / "ds"

    def refuse(found):
        raise ValueError(f"{found} holds other data")

    with pytest.raises(ValueError, match="holds other data"), atomic_dir(target, refuse) as tmp:
        (tmp / "mine").write_text("mine")
        _another_writer_finishes(target, "theirs")
    assert [p.name for p in target.iterdir()] == ["theirs"]
    assert [p.name for p in tmp_path.iterdir()] == ["ds"]


def test_a_rename_onto_a_name_taken_meanwhile_is_retried_not_lost(tmp_path, monkeypatch):
    """The target can appear between the check that it is absent and the rename: the rename then fails
    (a directory with files is never renamed over) and the decision is made on what is there."""
    target = tmp_path / "ds"
    rename = atomic._rename_unless_taken
    asked = []

    def taken_just_before(tmp, to):
        if not asked:
            _another_writer_finishes(to, "theirs")
        return rename(tmp, to)

    monkeypatch.setattr(atomic, "_rename_unless_taken", taken_just_before)
    with atomic_dir(target, keep_existing=lambda found: asked.append(found) or True) as tmp:
        (tmp / "mine").write_text("mine")
    assert asked == [target] and [p.name for p in target.iterdir()] == ["theirs"]
    assert [p.name for p in tmp_path.iterdir()] == ["ds"]


def test_a_writer_removes_every_dead_writers_tmp_of_the_folder(tmp_path):
    """Only the same target's tmp dirs were removed: a killed run of another config (another name)
    left its `.other.tmp-<pid>` for good."""
    dead_pid = 2**22 + 12345
    dead = [
        tmp_path / f".other.tmp-{dead_pid}",
        tmp_path / f".third.old-{dead_pid}",
        tmp_path / f".x.json.tmp-{dead_pid}",
    ]
    live = [tmp_path / ".other.tmp-1", tmp_path / f".another.tmp-{os.getpid()}"]  # pid 1, and this process
    for path in dead + live:
        path.mkdir() if "json" not in path.name else path.write_text("{")
    with atomic_dir(tmp_path / "ds") as tmp:
        (tmp / "a.txt").write_text("1")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["ds", *(p.name for p in live)])


def test_another_machines_temporaries_and_numbers_that_are_no_pid_are_left_alone(tmp_path):
    """In a folder machines share (a cluster's), a pid of another machine says nothing here: its
    temporaries were removed while being written. A name with a number no pid can be broke every
    atomic write in the folder (os.kill: OverflowError)."""
    from guidepipe.files import atomic_write_text

    dead_pid = 2**22 + 12345
    kept = [
        tmp_path / f".other.tmp-{dead_pid}-another-node",
        tmp_path / f".x.json.tmp-{dead_pid}-another-node",
        tmp_path / ".notes.txt.tmp-20251218013000",
    ]
    for path in kept:
        path.write_text("being written")
    mine = tmp_path / f".mine.tmp-{dead_pid}-{HOST}"
    mine.mkdir()
    atomic_write_text(tmp_path / "y.json", "{}")
    with atomic_dir(tmp_path / "ds") as tmp:
        (tmp / "a.txt").write_text("1")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["ds", "y.json", *(p.name for p in kept)])
