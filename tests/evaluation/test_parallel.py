"""Evaluation in worker processes: the same games, rows and statistics as one process, in any order."""

from __future__ import annotations

import json
import os
import signal
import time
from contextlib import contextmanager

import numpy as np
import pandas as pd
import pytest
import torch

from guidepipe.agents.baseline import BaselineAgent
from guidepipe.agents.learned import LearnedAgent
from guidepipe.agents.lookahead import LookaheadAgent
from guidepipe.algos.networks import make_policy
from guidepipe.config import ReprConfig
from guidepipe.env.params import EnvParams
from guidepipe.errors import GuidepipeError
from guidepipe.evaluation import parallel
from guidepipe.evaluation.parallel import cost, play_all, worker_count
from guidepipe.evaluation.rollout import make_suite, play
from guidepipe.representations import build
from guidepipe.stages import evaluate
from guidepipe.tracking import NullTracker

PARAMS = EnvParams(max_steps=60)


def _agents() -> dict:
    """A baseline, a sampling policy (random weights) and the same policy with lookahead."""
    torch.manual_seed(0)
    rep = build(ReprConfig(name="world"), PARAMS)
    policy = make_policy(rep.shape, [32])
    learned = LearnedAgent(policy, rep, greedy=False, seed=5)
    planned = LookaheadAgent(LearnedAgent(policy, rep, greedy=False, seed=5), PARAMS, 4, 2, 0.0, 5)
    return {"baseline": BaselineAgent(), "bc": learned, "bc+plan": planned}


def _unshown(agent, suite, _name):
    return play(agent, suite)


def test_workers_play_the_games_one_process_plays():
    suites = [make_suite(PARAMS, k, 12, seed=21) for k in (0, 1)]
    alone = play_all(_agents(), suites, 1, _unshown)
    finished = []

    @contextmanager
    def shown(plays):
        finished.append(("start", plays))
        yield finished.append

    side_by_side = play_all(_agents(), suites, 2, _unshown, shown)
    assert set(side_by_side) == set(alone) == {(n, i) for n in ("baseline", "bc", "bc+plan") for i in (0, 1)}
    for key, (rollout, stats) in alone.items():
        other, other_stats = side_by_side[key]
        for field in ("success", "human_collision", "collision_cause", "timeout", "steps", "robot", "human"):
            np.testing.assert_array_equal(
                getattr(rollout, field), getattr(other, field), err_msg=f"{key} {field}"
            )
        assert stats == other_stats
    assert set(alone["bc+plan", 1][1]) == {"lookahead_searched_rate", "lookahead_replaced_rate"}
    assert alone["bc", 1][1] == {}  # only an agent with lookahead has statistics
    assert finished == [("start", 6), 1, 2, 3, 4, 5, 6]
    assert parallel._JOBS == {}  # nothing of this evaluation is left for the next


class Failing(BaselineAgent):
    def act(self, state):
        raise GuidepipeError("this agent cannot move")


def test_a_failure_in_a_worker_reaches_the_caller():
    suites = [make_suite(PARAMS, 0, 4, seed=1)]
    with pytest.raises(GuidepipeError, match="cannot move"):
        play_all({"baseline": BaselineAgent(), "broken": Failing()}, suites, 2, _unshown)
    assert parallel._JOBS == {}


def test_worker_count(monkeypatch):
    cores = len(os.sched_getaffinity(0))
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    assert worker_count(0, 100) == cores  # every core
    assert worker_count(3, 100) == 3 and worker_count(3, 2) == 2  # never more than the plays
    monkeypatch.setenv("OMP_NUM_THREADS", "1")  # runs side by side set it: one process each
    assert worker_count(0, 100) == 1 and worker_count(4, 100) == 4  # evaluate.workers wins
    monkeypatch.setattr(torch.cuda, "is_initialized", lambda: True)  # agents on a GPU: no fork
    assert worker_count(4, 100) == 1


def test_long_plays_start_first():
    names = ["baseline", "bc", "oracle", "afbc-256+plan@seed1", "afbc-128@seed2"]
    assert sorted(names, key=lambda n: -cost(n)) == [
        "afbc-256+plan@seed1", "oracle", "bc", "afbc-128@seed2", "baseline",
    ]  # fmt: skip


def test_the_stage_writes_the_same_files_at_any_worker_count(compose_cfg, tmp_path, capsys):
    overrides = ("agent.agents=[baseline,oracle]", "evaluate.suites=[0,1]", "evaluate.games=10")
    outs = []
    for workers in (1, 2):
        cfg = compose_cfg(*overrides, f"evaluate.workers={workers}", "evaluate.reuse=false", stage="evaluate")
        evaluate.run(cfg, NullTracker(), out_dir=tmp_path / f"w{workers}")
        outs.append(tmp_path / f"w{workers}")
    one, two = outs
    assert json.loads((one / "results.json").read_text()) == json.loads((two / "results.json").read_text())
    pd.testing.assert_frame_equal(
        pd.read_parquet(one / "games.parquet"), pd.read_parquet(two / "games.parquet")
    )
    gifs = sorted(p.name for p in (one / "gifs").glob("*.gif"))
    assert gifs and gifs == sorted(p.name for p in (two / "gifs").glob("*.gif"))
    assert all((one / "gifs" / g).read_bytes() == (two / "gifs" / g).read_bytes() for g in gifs)
    capsys.readouterr()
    # workers are not part of the results' address: these are reused
    cfg = compose_cfg(*overrides, "evaluate.workers=2", stage="evaluate")
    evaluate.run(cfg, NullTracker(), out_dir=tmp_path / "again")
    assert "reusing" in capsys.readouterr().out


class DiesHard(BaselineAgent):
    """An agent whose process is killed mid-play (as the kernel's out-of-memory killer would)."""

    def act(self, state):
        os.kill(os.getpid(), signal.SIGKILL)


class Slow(BaselineAgent):
    def act(self, state):
        time.sleep(0.5)
        return super().act(state)


def test_a_worker_that_dies_is_named_and_the_others_are_not_waited_for():
    suites = [make_suite(PARAMS, 0, 4, seed=1)]
    start = time.perf_counter()
    with pytest.raises(GuidepipeError, match="worker process .* died.*evaluate.workers=1"):
        play_all({"slow": Slow(), "dies": DiesHard()}, suites, 2, _unshown)
    assert time.perf_counter() - start < 20  # the slow play (60 steps of 0.5 s) was stopped
    assert parallel._JOBS == {}


# A parallel evaluation whose workers print their pid at every step, to be killed mid-play.
KILLED_PARENT = """
import os, time
from guidepipe.agents.baseline import BaselineAgent
from guidepipe.env.params import EnvParams
from guidepipe.evaluation.parallel import play_all
from guidepipe.evaluation.rollout import make_suite, play

class Slow(BaselineAgent):
    def act(self, state):
        os.write(1, f"{os.getpid()}\\n".encode())  # one write: the two workers' lines never interleave
        time.sleep(0.2)
        return super().act(state)

suites = [make_suite(EnvParams(max_steps=60), 0, 2, seed=1)]
play_all({"a": Slow(), "b": Slow()}, suites, 2, lambda agent, suite, name: play(agent, suite))
"""


def _running(pid: int) -> bool:
    """Whether ``pid`` is a live process (an unreaped zombie has ended)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="PR_SET_PDEATHSIG and /proc are Linux's")
def test_workers_end_when_the_evaluation_is_killed():
    """A SIGKILLed parallel evaluate left its workers alive, orphaned and blocked writing results."""
    import subprocess
    import sys

    parent = subprocess.Popen([sys.executable, "-c", KILLED_PARENT], stdout=subprocess.PIPE, text=True)
    workers = set()
    try:
        while len(workers) < 2:
            line = parent.stdout.readline()
            assert line, "the evaluation ended before both workers played"
            workers.update(int(pid) for pid in line.split())
    finally:
        parent.kill()
        parent.wait()
    deadline = time.monotonic() + 5
    while any(_running(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [pid for pid in workers if _running(pid)]
