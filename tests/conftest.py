"""Shared fixtures: compose the real conf/ with overrides, rooted in a temporary folder."""

from __future__ import annotations

import os
from pathlib import Path


def _one_share_of_the_cores_per_worker() -> None:
    """Under ``pytest -n N`` give each worker its own share of the cores, before numpy and torch load.

    The trainer and numpy use every core the process may use; two workers each using both cores
    ran the two slowest tests side by side at a third of their speed.
    """
    worker = os.environ.get("PYTEST_XDIST_WORKER")
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    if not worker or count < 2 or not hasattr(os, "sched_setaffinity"):
        return
    cores = sorted(os.sched_getaffinity(0))
    share = cores[int(worker.removeprefix("gw")) % count :: count]
    if share:
        os.sched_setaffinity(0, share)
        os.environ["OMP_NUM_THREADS"] = str(len(share))  # OpenBLAS/OpenMP read it when they load


_one_share_of_the_cores_per_worker()

import pytest  # noqa: E402 (after the pinning: numpy and torch must load pinned)
from hydra import compose, initialize_config_dir  # noqa: E402
from hydra.core.global_hydra import GlobalHydra  # noqa: E402

from guidepipe.config import register_configs  # noqa: E402

CONF = Path(__file__).resolve().parents[1] / "conf"


def compose_config(root: Path, *overrides: str, stage: str = "collect"):
    """The composed config with ``paths.root=root`` and tracking off, plus ``overrides``."""
    register_configs()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
            return compose(
                "config",
                overrides=[f"stage={stage}", f"paths.root={root}", "tracking.enabled=false", *overrides],
            )
    finally:
        GlobalHydra.instance().clear()


@pytest.fixture
def compose_cfg(tmp_path):
    """``compose_cfg(*overrides, stage="collect")`` -> DictConfig rooted at ``tmp_path``."""

    def make(*overrides: str, stage: str = "collect"):
        return compose_config(tmp_path, *overrides, stage=stage)

    return make


@pytest.fixture(scope="session")
def compose_at():
    """``compose_at(root, *overrides, stage="collect")``: like ``compose_cfg`` with an explicit root
    (for module-scoped fixtures that share one collected dataset)."""
    return compose_config
