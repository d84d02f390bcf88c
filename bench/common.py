"""What several benchmarks share: the composed default config, and per-pass rates with their best
and median (the machine is shared, so a bench reports both). Not a benchmark itself (run.py loads
``bench_*.py`` only)."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from guidepipe.config import register_configs

CONF = Path(__file__).resolve().parents[1] / "conf"


def default_cfg(overrides: list[str]):
    """conf/config.yaml composed with ``overrides`` (and nothing else): what a user's run reads, so a
    bench built from it follows the defaults when they change."""
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    GlobalHydra.instance().clear()
    return cfg


def rate(work: Callable[[], object], count: int) -> float:
    """``count`` items per second of one call of ``work``."""
    start = time.perf_counter()
    work()
    return count / (time.perf_counter() - start)


def pass_rates(
    work: Callable[[], object], count: int, repeats: int, before: Callable[[], object] | None = None
) -> list[float]:
    """``rate(work, count)`` of ``repeats`` passes, ``before()`` (untimed: new inputs) ahead of each."""
    rates = []
    for _ in range(repeats):
        if before is not None:
            before()
        rates.append(rate(work, count))
    return rates


def best_and_median(rates: list[float]) -> tuple[float, float]:
    ordered = sorted(rates)
    return ordered[-1], ordered[len(ordered) // 2]
