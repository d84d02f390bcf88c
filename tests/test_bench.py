"""The benchmarks' measuring functions on tiny inputs: they measure the default lidar features (the
composed config's, conf/repr/lidar.yaml) as well as the plain lidar, and return positive figures.
Speed itself is `make bench`'s business (DESIGN.md section 9), not a test's."""

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # bench/ is not an installed package
    sys.path.insert(0, str(ROOT))

from bench.bench_lidar import measure_default, measure_plain  # noqa: E402
from bench.bench_pipeline import default_policy_setting, plain_policy_setting, time_policy_suite  # noqa: E402
from bench.bench_pull_safety import bench_pull_safety  # noqa: E402
from bench.bench_route import bench_route  # noqa: E402
from bench.common import best_and_median, pass_rates  # noqa: E402
from guidepipe import representations  # noqa: E402
from guidepipe.cli import compose  # noqa: E402
from guidepipe.config import ReprConfig, env_params  # noqa: E402
from guidepipe.env.params import EnvParams  # noqa: E402


@pytest.fixture(scope="module")
def default_width() -> int:
    """The width of the representation a default preprocess builds (guidepipe's own compose)."""
    cfg = compose("preprocess", [])
    return representations.build(cfg.repr, env_params(cfg.collect_env, cfg.collect_human)).shape[0]


def test_lidar_bench_measures_the_default_features(default_width):
    figures = measure_default(maps=2, copies=3, repeats=2)
    assert figures["width"] == default_width
    assert figures["n_states"] == 6
    assert min(figures["best"], figures["median"], figures["cached"], figures["plan_ms_per_map"]) > 0
    assert figures["best"] >= figures["median"]
    assert figures["options"]["route"] and figures["options"]["pull_safety"]  # conf/repr/lidar.yaml's


def test_lidar_bench_keeps_the_plain_lidar_beside_it():
    figures = measure_plain(n_states=50, repeats=1)
    plain = representations.build(ReprConfig(name="lidar"), EnvParams())
    assert figures["width"] == plain.shape[0] == 3 * 360 + 2
    assert figures["best"] > 0 and figures["median"] > 0


def test_policy_suite_bench_plays_the_default_features(default_width):
    rep, params = default_policy_setting()
    assert rep.shape[0] == default_width
    cfg = compose("evaluate", [])
    assert rep.geometry.goal_radius == cfg.collect_env.goal_radius  # the data's, as a checkpoint keeps it
    assert params.goal_radius == cfg.env.goal_radius  # played on the evaluation's env
    figures = time_policy_suite(rep, params, games=2)
    assert figures["features"] == default_width
    assert figures["seconds"] > figures["plan_s"] > 0  # the route hint's maps planned, then the games
    plain = time_policy_suite(*plain_policy_setting(), games=2)
    assert plain["features"] == 3 * 360 + 2 and plain["plan_s"] == 0 and plain["seconds"] > 0


def test_timing_helper_times_each_pass_after_its_preparation():
    calls = []
    rates = pass_rates(lambda: calls.append("work"), 10, 3, before=lambda: calls.append("before"))
    assert calls == ["before", "work"] * 3
    assert len(rates) == 3 and min(rates) > 0
    assert best_and_median([3.0, 1.0, 2.0, 5.0, 4.0]) == (5.0, 3.0)


def test_route_bench_times_its_planning_after_the_pull_flags_bench():
    """run.py runs bench_pull_safety first, on the same maps: the route bench must plan them anew."""
    bench_pull_safety(maps=2, copies=2, repeats=1)
    figures = bench_route(maps=2, copies=2, repeats=1)
    assert figures["route_plan_ms_per_map"] > 1.0  # a plan takes ~10 ms; a cache hit reads 0.0
    assert figures["route_hint_states_per_s"] > 0
