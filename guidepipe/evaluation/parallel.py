"""Every agent on every suite, in worker processes when there are cores to spare (evaluate.workers).

A play (one agent on one suite) is self-contained: the suite fixes the maps and the human's noise,
and an agent's ``reset`` reseeds its own sampling and clears its statistics, so a play's games are
the same whichever process plays it and in whatever order. The results, games.parquet and GIFs of
a parallel evaluation are those of a sequential one. Workers are forked, so they inherit the agents
and suites already built (nothing is pickled but the outcomes), and run torch at one thread each.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import AbstractContextManager, nullcontext
from typing import Any

from guidepipe.cores import cores
from guidepipe.errors import GuidepipeError
from guidepipe.evaluation.rollout import Rollout, Suite, play
from guidepipe.evaluation.seeds import split_seed
from guidepipe.stages.variants import split_name

Key = tuple[str, int]  # (agent name, index of the suite)
Outcome = tuple[Rollout, dict[str, float]]  # the games, and the agent's statistics (lookahead)

PR_SET_PDEATHSIG = 1  # prctl option: the signal a process gets when its parent dies (linux/prctl.h)

# What the forked workers play: set just before the pool starts, read by _play_one.
_JOBS: dict[str, Any] = {}


def worker_count(configured: int, plays: int) -> int:
    """Processes to play ``plays`` plays in: ``evaluate.workers``, else OMP_NUM_THREADS, else every
    core this process may use (guidepipe/cores.py); never more than the plays, and 1 where processes
    cannot be forked."""
    if "fork" not in multiprocessing.get_all_start_methods():
        return 1  # macOS and Windows spawn: the agents would have to be rebuilt in each worker
    torch = sys.modules.get("torch")
    if torch is not None and torch.cuda.is_initialized():
        return 1  # agents on a GPU: CUDA does not survive a fork (and the GPU batches inference)
    return max(1, min(cores(configured), plays))


def cost(name: str) -> int:
    """A rough order of a play's cost, so the long ones start first and the workers end together."""
    base, planned = split_name(split_seed(name)[0])
    if planned:
        return 3  # lookahead simulates continuations of its risky moves
    if base == "oracle":
        return 2  # plans every game's route with the leash's pulls
    return 0 if base == "baseline" else 1


def play_all(
    agents: dict[str, Any],
    suites: list[Suite],
    workers: int,
    play_shown: Callable[[Any, Suite, str], Rollout],
    shown: Callable[[int], AbstractContextManager[Callable[[int], None]]] | None = None,
    keys: list[Key] | None = None,
) -> dict[Key, Outcome]:
    """Each agent's games and statistics on each suite, by (agent, suite index). With one worker the
    plays run here in order, each with ``play_shown`` (its progress bar); with more, in a pool of
    forked processes, and ``shown(plays)`` is a context (a progress bar) whose callback is told how
    many plays are over after each one. It is entered once the workers are forked: a bar's refresh
    thread running during a fork could leave a lock taken in the children. ``keys``: only these
    plays (the others are stored: guidepipe/stages/evaluate_plays.py)."""
    keys = keys if keys is not None else [(name, i) for i in range(len(suites)) for name in agents]
    if workers <= 1:
        outcomes = {}
        for name, i in keys:
            rollout = play_shown(agents[name], suites[i], name)
            outcomes[(name, i)] = (rollout, _statistics(agents[name]))
        return outcomes
    ordered = sorted(keys, key=lambda key: -cost(key[0]))  # stable: suites in order within a cost
    _JOBS.update(agents=agents, suites=suites)
    outcomes = {}
    # with fork, the executor starts every worker at the first submit, before its own thread
    pool = ProcessPoolExecutor(
        workers,
        mp_context=multiprocessing.get_context("fork"),
        initializer=_start_worker,
        initargs=(os.getpid(),),
    )
    try:
        futures = [pool.submit(_play_one, key) for key in ordered]
        with shown(len(keys)) if shown is not None else nullcontext(None) as over:
            for future in as_completed(futures):
                key, rollout, stats = future.result()
                outcomes[key] = (rollout, stats)
                if over is not None:
                    over(len(outcomes))
    except BrokenProcessPool as err:
        raise GuidepipeError(
            f"a worker process of the evaluation died during its play ({err}); the machine may be out "
            "of memory. Play in this process with evaluate.workers=1, or in fewer workers."
        ) from None
    except BaseException:
        for process in list((getattr(pool, "_processes", None) or {}).values()):
            process.terminate()  # a failed or interrupted evaluation: the other plays stop now
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        _JOBS.clear()
    return outcomes


def _start_worker(parent: int) -> None:
    """Workers share the cores: one torch thread each (inference is the same at any thread count).
    The parent alone answers Ctrl-C and SIGTERM (guidepipe.cli); it stops the workers, which then
    end without tracebacks of their own (SIGTERM's default action ends a process silently)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _end_with_parent(parent)
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)


def _end_with_parent(parent: int) -> None:
    """Have the kernel send this worker SIGTERM when its parent dies, even by SIGKILL: else it lives
    on, orphaned and blocked writing results no one reads, holding the agents' memory. Linux only;
    elsewhere nothing is done."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):  # no libc to ask: the worker ends with its pipe, as before
        return
    if os.getppid() != parent:  # the parent died before the request was made
        os.kill(os.getpid(), signal.SIGTERM)


def _play_one(key: Key) -> tuple[Key, Rollout, dict[str, float]]:
    name, i = key
    agent = _JOBS["agents"][name]
    rollout = play(agent, _JOBS["suites"][i])
    return key, rollout, _statistics(agent)


def _statistics(agent: Any) -> dict[str, float]:
    """What an agent with lookahead did in its last play (searched and replaced moves); {} otherwise."""
    return agent.statistics() if hasattr(agent, "statistics") else {}
