"""`guidepipe all` on a tiny config, through the real CLI, MLflow store and files; twice."""

import json
import subprocess
import sys
from pathlib import Path

import pytest


def guidepipe(*args):
    return subprocess.run(
        [sys.executable, "-m", "guidepipe.cli", *args], capture_output=True, text=True, timeout=900
    )


@pytest.mark.slow
def test_guidepipe_all_runs_end_to_end_and_reuses_its_outputs(tmp_path):
    args = ("all", "experiment=smoke", f"paths.root={tmp_path}", "collect.games=8", "evaluate.games=10")
    first = guidepipe(*args)
    assert first.returncode == 0, first.stderr[-3000:]
    assert (tmp_path / "data" / "raw" / "scripted-smoke" / "manifest.json").exists()
    assert list((tmp_path / "data" / "processed").glob("scripted-smoke-lidar-*/obs.npy"))
    assert len(list((tmp_path / "outputs" / "checkpoints").glob("*/best.pt"))) == 2
    report = (tmp_path / "outputs" / "report" / "report.md").read_text()
    assert "Table 1" in report and "n=10" in report
    latest = json.loads((tmp_path / "outputs" / "evaluate" / "latest.json").read_text())
    rows = json.loads((Path(latest["run_dir"]) / "results.json").read_text())["rows"]
    assert {r["agent"] for r in rows} == {"baseline", "oracle", "bc", "afbc-128"}
    afbc = [r for r in rows if r["agent"] == "afbc-128"]  # paired with BC on the same games
    assert all(r["diff_vs_bc_ci_low"] <= r["diff_vs_bc"] <= r["diff_vs_bc_ci_high"] for r in afbc)
    assert all(r.get("diff_vs_bc") is None for r in rows if r["agent"] != "afbc-128")
    assert (tmp_path / "outputs" / "mlflow.db").stat().st_size > 0
    summaries = [
        json.loads(p.read_text()) for p in (tmp_path / "outputs" / "checkpoints").glob("*/summary.json")
    ]
    run_dirs = {Path(s["run_dir"]) for s in summaries}  # one training folder per model, none shared
    assert len(run_dirs) == 2 and all((d / "config.yaml").exists() for d in run_dirs)

    second = guidepipe(*args)
    assert second.returncode == 0, second.stderr[-3000:]
    out = second.stdout + second.stderr
    assert "reus" in out.lower() or "skip" in out.lower()
    assert "epoch   1/" not in second.stdout  # nothing retrained

    seeded = guidepipe(*args, "evaluate.train_seeds=[0,1]")  # seed 0 is the default: trained above
    assert seeded.returncode == 0, seeded.stderr[-3000:]
    assert seeded.stdout.count("epoch   1/") == 2  # bc and afbc-128 with train.seed=1, nothing else
    assert len(list((tmp_path / "outputs" / "checkpoints").glob("*/best.pt"))) == 4
    latest = json.loads((tmp_path / "outputs" / "evaluate" / "latest.json").read_text())
    results = json.loads((Path(latest["run_dir"]) / "results.json").read_text())
    assert {r["agent"] for r in results["rows"]} == {
        "baseline", "oracle", "bc@seed0", "bc@seed1", "afbc-128@seed0", "afbc-128@seed1"
    }  # fmt: skip
    means = {(r["agent"], r["suite"]): r for r in results["seed_summary"]}
    assert means["afbc-128", "1-obs"]["n_seeds"] == 2 and "diff_vs_bc" in means["afbc-128", "1-obs"]
    import mlflow

    client = mlflow.MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'outputs' / 'mlflow.db'}")
    (experiment,) = [e for e in client.search_experiments() if e.name == "guidepipe"]
    evaluations = client.search_runs([experiment.experiment_id], "tags.stage = 'evaluate'")
    metrics = evaluations[0].data.metrics  # the newest first
    assert metrics["bc.1-obs.n_seeds"] == 2 and "afbc-128.seed1.1-obs.success_rate" in metrics
    assert metrics["bc.1-obs.success_rate"] == pytest.approx(means["bc", "1-obs"]["success_rate"])
    for stage in ("evaluate", "report"):  # the data their learned agents were trained on, to filter by
        tags = client.search_runs([experiment.experiment_id], f"tags.stage = '{stage}'")[0].data.tags
        assert tags["repr"] == "lidar" and tags["collect"] == "scripted-smoke", (stage, tags)
        assert tags["dataset"].startswith("scripted-smoke-lidar-"), (stage, tags)

    planned = guidepipe(
        "evaluate", "experiment=smoke", f"paths.root={tmp_path}", "collect.games=8", "evaluate.games=10",
        "agent.agents=[bc,bc+plan,afbc-128+plan]", "agent.plan.horizon=4", "agent.plan.rollouts=2",
    )  # fmt: skip
    assert planned.returncode == 0, planned.stderr[-3000:]
    latest = json.loads((tmp_path / "outputs" / "evaluate" / "latest.json").read_text())
    rows = json.loads((Path(latest["run_dir"]) / "results.json").read_text())["rows"]
    assert [r["agent"] for r in rows if r["suite"] == "1-obs"] == ["bc", "bc+plan", "afbc-128+plan"]
    rate = {(r["agent"], r["suite"]): r["success_rate"] for r in rows}
    for r in (r for r in rows if r["agent"] == "afbc-128+plan"):  # paired with bc+plan, not bc
        assert r["diff_vs_bc"] == pytest.approx(
            rate["afbc-128+plan", r["suite"]] - rate["bc+plan", r["suite"]]
        )
    for r in (r for r in rows if r["agent"] == "bc+plan"):  # paired with the same policy without lookahead
        assert r["diff_vs_plain"] == pytest.approx(rate["bc+plan", r["suite"]] - rate["bc", r["suite"]])
    assert all(
        r.get("diff_vs_plain") is None for r in rows if r["agent"] != "bc+plan"
    )  # afbc-128 did not play
    assert all(r["games"] == 10 for r in rows)
    for r in rows:  # how often the lookahead searched and replaced a move, for agents with lookahead only
        planned_row = r["agent"].endswith("+plan")
        assert (r.get("lookahead_replaced_rate") is not None) == planned_row
        if planned_row:
            assert 0.0 <= r["lookahead_replaced_rate"] <= r["lookahead_searched_rate"] <= 1.0
    assert "of moves" in planned.stdout  # printed beside the agent's other figures


@pytest.mark.slow
def test_representation_comparisons_add_up_on_the_same_data(tmp_path):
    base = (
        "all", "experiment=smoke", f"paths.root={tmp_path}", "collect.games=6", "evaluate.games=6",
        "evaluate.suites=[0]", "pipeline.models=[bc]", "repr.route=false", "repr.pull_safety=false",
        "train.epochs=1",
    )  # fmt: skip
    path = tmp_path / "outputs" / "experiments" / "representations.json"
    for reprs in ("[world]", "[egocentric]"):
        run = guidepipe(*base, f"pipeline.reprs={reprs}")
        assert run.returncode == 0, run.stderr[-3000:]
        assert "representation comparison:" in run.stdout
    rows = json.loads(path.read_text())["rows"]
    assert [(r["repr"], r["agent"]) for r in rows] == [("world", "bc"), ("egocentric", "bc")]
    report = (tmp_path / "outputs" / "report" / "report.md").read_text()
    section = report.split("## Representations")[1]
    assert "| world |" in section and "| egocentric |" in section

    other_games = guidepipe(*base, "pipeline.reprs=[world]", "evaluate.seed=5")
    assert other_games.returncode == 0, other_games.stderr[-3000:]
    rows = json.loads(path.read_text())["rows"]  # measured on other games: the egocentric row goes
    assert [(r["repr"], r["agent"]) for r in rows] == [("world", "bc")]
