"""CI regression on success rates: a reduced real pipeline must stay above committed floors."""

import json
import os
from pathlib import Path

import pytest

from guidepipe.stages import all_stages, evaluate
from guidepipe.tracking import NullTracker

FLOORS = Path(__file__).with_name("floors.json")


@pytest.fixture(scope="module")
def results(tmp_path_factory, compose_at):
    root = tmp_path_factory.mktemp("regression")
    cfg = compose_at(root, "experiment=regression", stage="all")
    out = all_stages.run(cfg, NullTracker())
    rows = json.loads((Path(out["evaluate"]) / "results.json").read_text())["rows"]
    results = {f"{r['agent']}/{r['suite']}": r for r in rows}
    # BC again with the pull shield (agent.pull_shield), on the same games: a few seconds
    shielded = compose_at(
        root, "experiment=regression", "agent.agents=[bc]", "agent.pull_shield=true", stage="evaluate"
    )
    evaluate.run(shielded, NullTracker(), out_dir=root / "shielded")
    for r in json.loads((root / "shielded" / "results.json").read_text())["rows"]:
        results[f"{r['agent']} shielded/{r['suite']}"] = r
    return results


def _write_floors(results: dict) -> None:
    floors = {
        key: {
            "measured": round(r["success_rate"], 4),
            "floor": round(r["success_ci_low"], 4),  # measured minus the lower half-width of its 95% interval
            "games": r["games"],
        }
        for key, r in sorted(results.items())
    }
    tmp = FLOORS.with_name(f".{FLOORS.name}.tmp")
    tmp.write_text(json.dumps(floors, indent=2) + "\n")
    tmp.replace(FLOORS)  # a reader never sees half a file


@pytest.mark.slow  # the reduced pipeline: about 5 minutes (make test runs it, make test-fast does not)
def test_success_rates_stay_above_their_floors(results):
    if os.environ.get("GUIDEPIPE_UPDATE_FLOORS"):
        _write_floors(results)
    floors = json.loads(FLOORS.read_text())
    assert set(floors) == set(results), "agents or suites changed: update the floors (see README.md here)"
    below = {
        key: (round(results[key]["success_rate"], 4), f["floor"])
        for key, f in floors.items()
        if results[key]["success_rate"] < f["floor"]
    }
    assert not below, f"success rate below its floor (measured, floor): {below}"


def test_the_floors_mean_something():
    """Reads the committed file only: taking the pipeline's fixture made a second pytest worker run
    the whole reduced pipeline again (a module fixture is built once per worker)."""
    floors = json.loads(FLOORS.read_text())
    # The reference agents must be strong, or the floors would not catch a broken simulator.
    assert floors["baseline/0-obs"]["floor"] >= 0.85 and floors["oracle/1-obs"]["floor"] >= 0.85
    # ... and the learned agents must have learned the task, or the floors would not catch broken learning
    assert floors["bc/0-obs"]["floor"] >= 0.6 and floors["afbc-256/0-obs"]["floor"] >= 0.6
    # ... and the lookahead (agent.plan) is covered where it acts, on the obstacle suite
    assert floors["bc+plan/1-obs"]["floor"] >= 0.6
    assert floors["bc shielded/1-obs"]["floor"] >= 0.6  # ... and the pull shield (agent.pull_shield)
    assert all(0.0 < f["floor"] <= f["measured"] for f in floors.values())
