"""Pipeline timings (DESIGN.md section 9): preprocessing the default dataset, 200 games of a lidar
MLP policy (512-256 hidden, untrained weights: speed does not depend on them) on a 1-obstacle suite
(target under 5 s), and an evaluation's plays in one process and in workers.

The policies read the default lidar features (conf/config.yaml's repr, conf/repr/lidar.yaml: with
the route hint and the pull flags, 1095 features), built for the default data's env and rebuilt for
the evaluation's, as a checkpoint of ``make all`` is; the plain lidar's policy (1082 features) is
timed beside them, the figure of the earlier benches. The default features plan each suite map once
(the route hint's fields, cached after, whichever agents play it): that planning is timed with the
plays, from an empty cache, as a fresh evaluation pays it.
The default scripted dataset is collected into a temporary root first (not timed here: ``guidepipe
collect`` prints its own time). Run alone: ``PYTHONPATH=. .venv/bin/python bench/bench_pipeline.py``.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import torch

from bench.common import default_cfg
from guidepipe.agents.baseline import BaselineAgent
from guidepipe.agents.learned import LearnedAgent
from guidepipe.algos.networks import make_policy
from guidepipe.config import ReprConfig, env_params
from guidepipe.env.core import reset
from guidepipe.env.params import EnvParams
from guidepipe.evaluation.agents import build_oracle
from guidepipe.evaluation.parallel import play_all, worker_count
from guidepipe.evaluation.rollout import Suite, make_suite, play
from guidepipe.representations import Representation, build, from_meta, route
from guidepipe.stages import collect, preprocess
from guidepipe.tracking import NullTracker

SUITE_TARGET = 5.0  # s for 200 games of a lidar MLP policy (DESIGN.md section 9)


def default_policy_setting() -> tuple[Representation, EnvParams]:
    """The default config's representation as a checkpoint trained on the default data carries it
    (built for ``collect_env``, rebuilt for ``env``), and the evaluation's env."""
    cfg = default_cfg(["stage=evaluate"])
    live = env_params(cfg.env, cfg.human)
    trained = build(cfg.repr, env_params(cfg.collect_env, cfg.collect_human))
    return from_meta(trained.meta(), live), live


def plain_policy_setting() -> tuple[Representation, EnvParams]:
    """The paper's lidar on the paper's env: what the earlier benches timed."""
    params = EnvParams()
    return build(ReprConfig(name="lidar"), params), params


def bench_preprocess() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        cfg = default_cfg(["stage=preprocess", f"paths.root={Path(tmp)}", "tracking=none"])
        collect.run(cfg, NullTracker())
        route.clear_cache()  # bench_lidar plans these very maps: preprocess plans them, as a user's run does
        start = time.perf_counter()
        preprocess.run(cfg, NullTracker())
        seconds = time.perf_counter() - start
    print(f"preprocess (default scripted dataset, default lidar features): {seconds:.2f} s")
    return {"preprocess_default_lidar_s": round(seconds, 2)}


def time_policy_suite(rep: Representation, params: EnvParams, games: int) -> dict:
    """Seconds to plan the maps (0 without the route hint and pull flags) of a 1-obstacle suite of
    ``games`` games of ``params``, then to play it with an untrained 512-256 MLP policy on ``rep``."""
    torch.set_num_threads(1)
    agent = LearnedAgent(make_policy(rep.shape, [512, 256]), rep, greedy=True)
    suite = make_suite(params, 1, games, seed=0)
    planning = plan_seconds(rep, suite)
    start = time.perf_counter()
    rollout = play(agent, suite)
    playing = time.perf_counter() - start
    return {"seconds": planning + playing, "plan_s": planning, "steps": int(rollout.steps.max()),
            "features": rep.shape[0]}  # fmt: skip


def plan_seconds(rep: Representation, suite: Suite) -> float:
    """Seconds to plan ``suite``'s maps for ``rep``'s route hint and pull flags from an empty cache
    (0 without them): what a fresh evaluation pays once per suite, whichever agents play it."""
    if not uses_plans(rep):
        return 0.0
    route.clear_cache()
    m = suite.maps
    state = reset(m.start, m.goal, m.obstacles, m.obstacle_mask)
    start = time.perf_counter()
    route.fields_for(rep.geometry.env_params(), state)  # the params the features plan with
    return time.perf_counter() - start


def uses_plans(rep: Representation) -> bool:
    return bool(rep.options.route or rep.options.pull_safety)


def bench_policy_suite(games: int = 200) -> dict:
    default = time_policy_suite(*default_policy_setting(), games)
    plain = time_policy_suite(*plain_policy_setting(), games)
    print(
        f"{games} games of a lidar MLP policy (1 obstacle, {default['steps']} steps), default features "
        f"({default['features']}: conf/repr/lidar.yaml): {default['seconds']:.2f} s, planning the maps "
        f"{default['plan_s']:.2f} s of it (target < {SUITE_TARGET:g} s: DESIGN.md section 9's policy games)"
    )
    print(
        f"{games} games of a lidar MLP policy (1 obstacle, {plain['steps']} steps), plain lidar "
        f"({plain['features']}, the earlier benches' figure): {plain['seconds']:.2f} s (target < {SUITE_TARGET:g} s)"
    )
    return {
        "policy_suite_default_s": round(default["seconds"], 2),
        "policy_suite_default_plan_s": round(default["plan_s"], 2),
        "policy_suite_default_features": default["features"],
        "policy_suite_default_meets_target": default["seconds"] < SUITE_TARGET,
        "policy_suite_s": round(plain["seconds"], 2),  # the plain lidar: the key every earlier bench wrote
        "policy_suite_meets_target": plain["seconds"] < SUITE_TARGET,
        "policy_suite_target_s": SUITE_TARGET,
        "policy_suite_games": games,
        "policy_suite_steps": plain["steps"],
    }


def time_evaluation(rep: Representation, params: EnvParams, games: int) -> dict[int, float]:
    """Seconds of a small evaluation's plays (baseline, oracle and two policies on ``rep``, on 0, 1 and
    3 obstacles of ``params``) by worker count: one process and evaluate.workers' default; each from
    empty plan caches (forked workers would inherit the parent's)."""
    torch.set_num_threads(1)
    agents = {"baseline": BaselineAgent(), "oracle": build_oracle(params, seed=0)}
    for i in range(2):
        torch.manual_seed(i)
        agents[f"policy-{i}"] = LearnedAgent(make_policy(rep.shape, [512, 256]), rep, seed=i)
    suites = [make_suite(params, k, games, seed=0) for k in (0, 1, 3)]
    seconds = {}
    for n in sorted({1, worker_count(0, len(agents) * len(suites))}):
        if uses_plans(rep):
            route.clear_cache()
        start = time.perf_counter()
        play_all(agents, suites, n, lambda agent, suite, _name: play(agent, suite))
        seconds[n] = time.perf_counter() - start
    return seconds


def bench_evaluation_workers(games: int = 100) -> dict:
    """The plays of a small evaluation in one process and in evaluate.workers' default count (the
    outcomes are the same), with the default features' policies and with the plain lidar's."""
    default_rep, live = default_policy_setting()
    default = time_evaluation(default_rep, live, games)
    plain_rep, paper = plain_policy_setting()
    plain = time_evaluation(plain_rep, paper, games)
    workers = max(default)
    print(
        f"evaluation of 4 agents x 3 suites x {games} games, default features ({default_rep.shape[0]}): "
        f"{_processes(default)}; plain lidar ({plain_rep.shape[0]}, the earlier benches' figure): {_processes(plain)}"
    )
    return {"evaluation_default_one_process_s": round(default[1], 2),
            "evaluation_default_workers_s": round(default[workers], 2),
            "evaluation_one_process_s": round(plain[1], 2), "evaluation_workers": workers,
            "evaluation_workers_s": round(plain[workers], 2)}  # fmt: skip


def _processes(seconds: dict[int, float]) -> str:
    workers = max(seconds)
    if workers == 1:
        return f"{seconds[1]:.2f} s in one process (evaluate.workers' default is 1 here)"
    return f"{seconds[1]:.2f} s in one process, {seconds[workers]:.2f} s in {workers} workers"


if __name__ == "__main__":
    bench_preprocess()
    bench_policy_suite()
    bench_evaluation_workers()
