"""Pipeline timings (DESIGN.md section 9): preprocessing the default dataset, and 200 games of a
lidar MLP policy (1082-512-256-5, untrained weights: speed does not depend on them) on a
1-obstacle suite, target under 5 s. The default scripted dataset is collected into a temporary
root first (not timed here: ``guidepipe collect`` prints its own time).
Run alone: ``PYTHONPATH=. .venv/bin/python bench/bench_pipeline.py``.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from guidepipe.agents.baseline import BaselineAgent
from guidepipe.agents.learned import LearnedAgent
from guidepipe.algos.networks import make_policy
from guidepipe.config import ReprConfig, register_configs
from guidepipe.env.params import EnvParams
from guidepipe.evaluation.agents import build_oracle
from guidepipe.evaluation.parallel import play_all, worker_count
from guidepipe.evaluation.rollout import make_suite, play
from guidepipe.representations import build
from guidepipe.stages import collect, preprocess
from guidepipe.tracking import NullTracker

CONF = Path(__file__).resolve().parents[1] / "conf"


def _default_cfg(root: Path):
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=["stage=preprocess", f"paths.root={root}", "tracking=none"])
    GlobalHydra.instance().clear()
    return cfg


def bench_preprocess() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        cfg = _default_cfg(Path(tmp))
        collect.run(cfg, NullTracker())
        start = time.perf_counter()
        preprocess.run(cfg, NullTracker())
        seconds = time.perf_counter() - start
    print(f"preprocess (default scripted dataset, lidar): {seconds:.2f} s")
    return {"preprocess_default_lidar_s": round(seconds, 2)}


def bench_policy_suite(games: int = 200) -> dict:
    torch.set_num_threads(1)
    params = EnvParams()
    representation = build(ReprConfig(name="lidar"), params)
    agent = LearnedAgent(make_policy(representation.shape, [512, 256]), representation, greedy=True)
    suite = make_suite(params, 1, games, seed=0)
    start = time.perf_counter()
    rollout = play(agent, suite)
    seconds = time.perf_counter() - start
    steps = int(rollout.steps.max())
    print(f"{games} games of a lidar MLP policy (1 obstacle, {steps} steps): {seconds:.2f} s (target < 5 s)")
    return {"policy_suite_s": round(seconds, 2), "policy_suite_games": games, "policy_suite_steps": steps}


def bench_evaluation_workers(games: int = 100) -> dict:
    """The plays of a small evaluation (baseline, oracle and two lidar policies on 0, 1 and 3
    obstacles) in one process and in evaluate.workers' default count; the outcomes are the same."""
    torch.set_num_threads(1)
    params = EnvParams()
    representation = build(ReprConfig(name="lidar"), params)
    agents = {"baseline": BaselineAgent(), "oracle": build_oracle(params, seed=0)}
    for i in range(2):
        torch.manual_seed(i)
        policy = make_policy(representation.shape, [512, 256])
        agents[f"policy-{i}"] = LearnedAgent(policy, representation, seed=i)
    suites = [make_suite(params, k, games, seed=0) for k in (0, 1, 3)]
    workers = worker_count(0, len(agents) * len(suites))
    seconds = {}
    for n in sorted({1, workers}):
        start = time.perf_counter()
        play_all(agents, suites, n, lambda agent, suite, _name: play(agent, suite))
        seconds[n] = time.perf_counter() - start
    print(
        f"evaluation of 4 agents x 3 suites x {games} games: {seconds[1]:.2f} s in one process, "
        f"{seconds[workers]:.2f} s in {workers} workers"
    )
    return {"evaluation_one_process_s": round(seconds[1], 2), "evaluation_workers": workers,
            "evaluation_workers_s": round(seconds[workers], 2)}  # fmt: skip


if __name__ == "__main__":
    bench_preprocess()
    bench_policy_suite()
    bench_evaluation_workers()
