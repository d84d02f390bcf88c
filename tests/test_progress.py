"""Progress bars are drawn on a terminal only, and not in the jobs of a parallel multirun."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import open_dict
from rich.console import Console

from guidepipe.config import register_configs
from guidepipe.progress import bars_shown

REPO = Path(__file__).resolve().parents[1]
TERMINAL = Console(file=io.StringIO(), force_terminal=True)


@pytest.fixture(autouse=True)
def not_in_ci(monkeypatch):
    monkeypatch.delenv("CI", raising=False)


def test_no_bars_in_logs_and_pipes():
    assert not bars_shown(Console(file=io.StringIO()))
    assert bars_shown(TERMINAL)  # outside any Hydra run (the Python API, tests)


@pytest.mark.parametrize("value, shown", [("true", False), ("1", False), ("false", True), ("0", True)])
def test_no_bars_under_ci_even_when_forced_to_a_terminal(monkeypatch, value, shown):
    monkeypatch.setenv("CI", value)  # FORCE_COLOR=1 in a CI log: rich says terminal
    assert bars_shown(TERMINAL) is shown


@pytest.mark.parametrize(
    "launcher, mode, shown",
    [("basic", RunMode.RUN, True), ("basic", RunMode.MULTIRUN, True), ("local", RunMode.MULTIRUN, False)],
)
def test_no_bars_in_the_jobs_of_a_parallel_multirun(launcher, mode, shown):
    register_configs()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
            cfg = compose("config", ["stage=train", f"hydra/launcher={launcher}"], return_hydra_config=True)
        with open_dict(cfg):
            cfg.hydra.mode = mode
            cfg.hydra.runtime.choices["hydra/launcher"] = launcher
        HydraConfig.instance().set_config(cfg)
        assert bars_shown(TERMINAL) is shown
    finally:
        HydraConfig.instance().cfg = None
        GlobalHydra.instance().clear()
