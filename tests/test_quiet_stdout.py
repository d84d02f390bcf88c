"""A reader that goes away (`guidepipe all | head`) stops the output, not the stage."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from guidepipe.quiet_stdout import QuietWhenClosed


def test_writes_after_the_reader_left_are_dropped_without_an_error():
    read, write = os.pipe()
    os.close(read)  # the reader went away
    stream = os.fdopen(write, "w")
    quiet = QuietWhenClosed(stream)
    assert quiet.write("x" * 100_000) == 100_000
    quiet.flush()
    assert quiet.write("more\n") == 5 and quiet.fileno() == write
    stream.close()


@pytest.mark.slow  # a tiny pipeline: about 30 s
def test_a_pipeline_whose_reader_leaves_runs_to_its_end(tmp_path):
    """The next print after `head` exited raised BrokenPipeError (or rich exited 1 in silence), which
    stopped the pipeline after its first lines."""
    args = [
        sys.executable, "-m", "guidepipe", "all", "experiment=smoke", f"paths.root={tmp_path}", "tracking=none",
        "collect.games=4", "train.epochs=1", "pipeline.models=[bc]", "evaluate.games=2", "evaluate.suites=[0]",
    ]  # fmt: skip
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    assert proc.stdout.readline().startswith("collect scripted: 4 games")
    proc.stdout.close()  # as `| head -1` does
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err[-2000:]
    assert (tmp_path / "outputs" / "report" / "report.md").is_file()
