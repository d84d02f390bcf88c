"""When a stage draws progress bars: on a terminal, and not in the jobs of a parallel multirun.

Bars are transient (they vanish when done), so in logs and pipes they would only leave blank
lines; the jobs of ``hydra/launcher=local`` (joblib workers) share one terminal, where their bars
would draw over each other. A sequential multirun (the basic launcher) keeps them. Under CI (``CI``
set, as CI services do) there are none either: a CI that sets ``FORCE_COLOR`` makes rich call its
log a terminal.
"""

from __future__ import annotations

import os

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn


def step_progress(console: Console) -> Progress:
    """The bar of the stages that play games in lock step (collect, evaluate): ``step N`` and the time;
    drawn only where ``bars_shown``."""
    return _bar(console, "step {task.completed:.0f}")


def plays_progress(console: Console) -> Progress:
    """The bar of an evaluation in worker processes: plays (an agent on a suite) finished, and the time."""
    return _bar(console, "{task.completed:.0f}/{task.total:.0f} plays")


def _bar(console: Console, count: str) -> Progress:
    columns = (TextColumn("{task.description}"), BarColumn(), TextColumn(count), TimeElapsedColumn())
    return Progress(*columns, console=console, transient=True, disable=not bars_shown(console))


def bars_shown(console: Console) -> bool:
    if not console.is_terminal or os.environ.get("CI", "").lower() not in ("", "0", "false"):
        return False
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    if not HydraConfig.initialized():
        return True
    hydra = HydraConfig.get()
    return hydra.mode != RunMode.MULTIRUN or hydra.runtime.choices.get("hydra/launcher", "basic") == "basic"
