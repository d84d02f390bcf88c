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
