"""The evaluate results a report is built from: found (``report.results`` or the latest evaluate run)
and checked before any of it is drawn, so a file the report cannot read is one paragraph, not a
traceback from the middle of a table."""

from __future__ import annotations

import json
import math
from pathlib import Path

from omegaconf import DictConfig

from guidepipe.errors import GuidepipeError

# What the report's tables and its figure of success against obstacle count read from every row (and
# from every seed-summary row): numbers, except the names. Other figures may be null (no baseline played: no paired difference).
NAMES = ("agent", "suite")
NUMBERS = ("games", "n_obstacles", "success_rate", "success_ci_low", "success_ci_high")
RATES = ("human_collision_rate", "timeout_rate", "loop_rate", "robot_bumps_per_game")


def find_results(cfg: DictConfig) -> tuple[Path, dict]:
    """(path, contents) of the results.json named by report.results (the file or its run dir), or of
    the latest evaluate run's; checked for what the report reads."""
    root = Path(cfg.paths.root)
    if cfg.report.results:
        path = Path(cfg.report.results)
        path = path if path.is_absolute() else root / path
        if path.is_dir():  # an evaluate run dir
            path = path / "results.json"
    else:
        path = _latest(root / cfg.paths.outputs / "evaluate" / "latest.json")
    if not path.exists():
        raise GuidepipeError(
            f"report.results: {path} does not exist; give the results.json of an evaluate run (or its folder)."
        )
    if path.suffix != ".json":
        raise GuidepipeError(
            f"report.results: {path} is not a results.json; the report reads the results.json evaluate "
            f"writes beside it (report.results={path.parent / 'results.json'})."
        )
    return path, read_results(path)


def evaluation_root(cfg: DictConfig, results: dict, path: Path) -> Path:
    """The paths.root the evaluation at ``path`` ran in, which its relative checkpoint paths start
    from: the ``root`` its results record, while that folder is there; else the folder whose
    paths.outputs holds the results file (run dirs lie under ``<root>/outputs/``), else this run's."""
    recorded = results.get("root")
    if isinstance(recorded, str) and Path(recorded).is_dir():
        return Path(recorded)
    outputs = Path(cfg.paths.outputs)
    where = path.resolve()
    if not outputs.is_absolute():
        for folder in where.parents:
            if folder / outputs in where.parents:
                return folder
    return Path(cfg.paths.root)


def _latest(latest: Path) -> Path:
    if not latest.exists():
        raise GuidepipeError(
            f"no evaluation results to report on ({latest} is missing); run `guidepipe evaluate` "
            "first, or point report.results at a results.json."
        )
    try:
        path = Path(json.loads(latest.read_text())["run_dir"]) / "results.json"
    except (ValueError, KeyError, TypeError) as err:
        raise GuidepipeError(
            f"{latest} does not name an evaluate run ({type(err).__name__}: {err}); run `guidepipe "
            "evaluate` again to rewrite it, or point report.results at a results.json."
        ) from err
    if not path.exists():
        raise GuidepipeError(
            f"the latest evaluate run ({latest}) names {path}, which no longer exists; run `guidepipe "
            "evaluate` again, or point report.results at a results.json."
        )
    return path


def read_results(path: Path) -> dict:
    """The contents of ``path``; GuidepipeError naming the first thing the report cannot read."""
    try:
        data = json.loads(path.read_text())
        problem = _first_problem(data)
    except (ValueError, KeyError, TypeError, AttributeError) as err:
        problem = f"{type(err).__name__}: {err}"
    if problem:
        raise GuidepipeError(
            f"{path} is not an evaluate results file the report can read ({problem}); run `guidepipe "
            "evaluate` again to write a complete one, or point report.results at another run's results.json."
        )
    return data


def _first_problem(data: dict) -> str | None:
    if not data["rows"]:
        return "it has no rows"
    for kind, rows in (("row", data["rows"]), ("seed summary row", data.get("seed_summary") or [])):
        for i, row in enumerate(rows):
            found = _row_problem(row)
            if found:
                return f"{kind} {i} {found}"
    missing = [key for key in ("env", "human", "games", "seed") if key not in data]
    return f"it has no `{missing[0]}`" if missing else None


def _row_problem(row: dict) -> str | None:
    if not isinstance(row, dict):
        return "is not a record"
    label = f"({row.get('agent', '?')} on {row.get('suite', '?')})"
    for key in (*NAMES, *NUMBERS, *RATES):
        if key not in row:
            return f"{label} has no `{key}`"
    for key in (*NUMBERS, *RATES):
        value = row[key]
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            return f"{label} has `{key}`={value!r}, not a number"
    return None
