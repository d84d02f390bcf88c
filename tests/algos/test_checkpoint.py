"""Checkpoint files: the same content gives the same bytes, whichever process wrote them."""

from __future__ import annotations

import os

import torch

from guidepipe.algos import checkpoint


def test_same_content_same_bytes_across_processes(tmp_path, monkeypatch):
    content = {"policy": {"w": torch.arange(6.0).reshape(2, 3)}, "epoch": 3}
    paths = []
    for pid in (111, 98765):  # the temporary file is named after the writing process
        monkeypatch.setattr(os, "getpid", lambda pid=pid: pid)
        path = tmp_path / str(pid) / "best.pt"
        checkpoint.atomic_save(content, path)
        paths.append(path)
    assert paths[0].read_bytes() == paths[1].read_bytes()
    assert not list(tmp_path.rglob(".*.tmp"))  # nothing half-written left behind
    assert torch.equal(torch.load(paths[0])["policy"]["w"], content["policy"]["w"])


DEAD_PID = 2**22 + 12345  # above Linux's largest pid_max: no such process


def test_a_killed_trainings_temporary_checkpoints_are_removed_by_the_next_save(tmp_path):
    """A training killed mid-save left `.last.pt.<pid>.tmp` (hundreds of MB) in its folder for good."""
    dead = [tmp_path / f".last.pt.{DEAD_PID}.tmp", tmp_path / f".best.pt.{DEAD_PID + 1}.tmp"]
    kept = [tmp_path / ".last.pt.1.tmp", tmp_path / f".other.pt.{os.getpid()}.tmp"]  # live writers
    for path in dead + kept:
        path.write_bytes(b"half a checkpoint")
    checkpoint.atomic_save({"epoch": 1}, tmp_path / "last.pt")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["last.pt", *(p.name for p in kept)])
