"""Report generation from a small fixed results file."""

import json

import imageio.v3 as iio
import numpy as np
import pytest

from guidepipe.env.render import write_gif
from guidepipe.errors import GuidepipeError
from guidepipe.stages import report
from guidepipe.tracking import NullTracker


def _row(agent, suite, k, wins, n=200, **extra):
    from guidepipe.evaluation.stats import wilson_interval

    low, high = wilson_interval(wins, n)
    return {
        "agent": agent,
        "suite": suite,
        "n_obstacles": k,
        "games": n,
        "successes": wins,
        "success_rate": wins / n,
        "success_ci_low": low,
        "success_ci_high": high,
        "human_collision_rate": 0.02,
        "collision_random_step_rate": 0.015,
        "collision_follow_run_rate": 0.005,
        "collision_pull_rate": 0.0,
        "timeout_rate": 0.05,
        "loop_rate": 0.01,
        "mean_steps_to_success": 120.0,
        "robot_bumps_per_game": 0.5,
        "mean_return": 0.3,
        **extra,
    }


@pytest.fixture
def results_file(tmp_path):
    run = tmp_path / "evalrun"
    rows = [
        _row("baseline", "0-obs", 0, 195),
        _row("baseline", "1-obs", 1, 163),
        _row("afbc-256", "0-obs", 0, 197, diff_vs_baseline=0.01, diff_ci_low=-0.02, diff_ci_high=0.04),
        _row(
            "afbc-256", "1-obs", 1, 190, diff_vs_baseline=0.135, diff_ci_low=0.08, diff_ci_high=0.19,
            diff_vs_bc=0.02, diff_vs_bc_ci_low=-0.015, diff_vs_bc_ci_high=0.055,
        ),
    ]  # fmt: skip
    (run / "gifs").mkdir(parents=True)
    frames = [np.full((30, 40, 3), c, dtype=np.uint8) for c in (0, 120, 255)]
    write_gif(frames, run / "gifs" / "afbc-256-1-obs-success-3.gif")
    path = run / "results.json"
    path.write_text(
        json.dumps({"env": "paper", "human": "epsilon_follow", "games": 200, "seed": 1, "rows": rows})
    )
    return path


def test_report_holds_the_given_numbers_and_its_figures_open(compose_cfg, tmp_path, results_file):
    cfg = compose_cfg(f"report.results={results_file}", "report.dir=outputs/report", stage="report")
    report.run(cfg, NullTracker())
    out = tmp_path / "outputs" / "report"
    md = (out / "report.md").read_text()
    html = (out / "report.html").read_text()
    # The paper's Table 1 and ours, with intervals and game counts.
    assert "| 0-obs | 99 | 74 | 83 |" in md and "| 1-obs | 86 | 64 | 69 |" in md
    assert "95.0 [" in md and "n=200" in md  # 190/200 for afbc-256 on 1-obs
    assert "97.5 [" in md and "81.5 [" in md  # 195/200 and 163/200 for the baseline
    assert "+13.5 [+8.0, +19.0]" in md  # paired difference against the baseline
    assert "| +2.0 [-1.5, +5.5] |" in md and "AFBC vs BC" in md  # and AFBC's against BC
    assert "| 2.0 | 1.5 / 0.5 / 0.0 |" in md  # collisions and their causes
    for text in (md, html):
        assert "figures/success_vs_obstacles.png" in text and "gifs/afbc-256-1-obs-success-3.gif" in text
    assert "<table>" in html and "95.0 [" in html
    # the page stands alone (MLflow's preview serves one file): every image is embedded
    import base64
    import re

    embedded = re.findall(r"<img src='data:image/(?:png|gif);base64,([^']+)'", html)
    assert len(embedded) == html.count("<img ") and len(embedded) >= 2
    figure = (out / "figures" / "success_vs_obstacles.png").read_bytes()
    assert any(base64.b64decode(e) == figure for e in embedded)
    image = iio.imread(out / "figures" / "success_vs_obstacles.png")
    assert image.ndim == 3 and image.shape[0] > 100
    gif = iio.imread(out / "gifs" / "afbc-256-1-obs-success-3.gif", index=None)
    assert gif.shape[0] == 3


def test_report_without_results_names_the_command(compose_cfg):
    cfg = compose_cfg(stage="report")
    with pytest.raises(GuidepipeError, match="guidepipe evaluate"):
        report.run(cfg, NullTracker())


def test_report_refuses_a_broken_results_file(compose_cfg, tmp_path):
    bad = tmp_path / "results.json"
    bad.write_text('{"rows": []}')
    cfg = compose_cfg(f"report.results={bad}", stage="report")
    with pytest.raises(GuidepipeError, match="not an evaluate results file"):
        report.run(cfg, NullTracker())
    assert not (tmp_path / "outputs" / "report").exists()


@pytest.mark.parametrize(
    ("change", "named"),
    [
        (lambda row: row.pop("success_ci_low"), "row 0 (baseline on 0-obs) has no `success_ci_low`"),
        (lambda row: row.update(success_rate="abc"), "`success_rate`='abc', not a number"),
        (lambda row: row.update(games=None), "`games`=None, not a number"),
    ],
)
def test_report_names_the_row_it_cannot_read(compose_cfg, tmp_path, results_file, change, named):
    """A row without a figure the tables print, or with text in it, was a KeyError or ValueError
    traceback from the middle of a table."""
    data = json.loads(results_file.read_text())
    change(data["rows"][0])
    results_file.write_text(json.dumps(data))
    cfg = compose_cfg(f"report.results={results_file}", stage="report")
    with pytest.raises(GuidepipeError, match="not an evaluate results file") as caught:
        report.run(cfg, NullTracker())
    assert named in str(caught.value) and not (tmp_path / "outputs" / "report").exists()


def test_report_results_may_name_the_run_dir_but_not_its_csv(compose_cfg, tmp_path, results_file):
    """A folder was an IsADirectoryError traceback; results.csv was called incomplete."""
    report.run(compose_cfg(f"report.results={results_file.parent}", stage="report"), NullTracker())
    assert "95.0 [" in (tmp_path / "outputs" / "report" / "report.md").read_text()
    csv = results_file.parent / "results.csv"
    csv.write_text("agent,suite\n")
    with pytest.raises(GuidepipeError, match=f"report.results={results_file}"):
        report.run(compose_cfg(f"report.results={csv}", stage="report"), NullTracker())


def test_a_gif_missing_from_the_run_is_named(compose_cfg, tmp_path, results_file, capsys):
    """results.json names the run's GIFs: one deleted since was dropped from the report silently."""
    data = json.loads(results_file.read_text())
    data["gifs"] = ["afbc-256-1-obs-success-3.gif", "afbc-256-1-obs-collision-7.gif"]
    renamed = results_file.with_name("r1.json")  # the note named results.json beside it
    renamed.write_text(json.dumps(data))
    report.run(compose_cfg(f"report.results={renamed}", stage="report"), NullTracker())
    out = capsys.readouterr().out
    assert (
        "1 of the GIFs" in out
        and "r1.json names are missing" in out
        and "afbc-256-1-obs-collision-7.gif" in out
    )
    assert "afbc-256-1-obs-success-3.gif" in (tmp_path / "outputs" / "report" / "report.md").read_text()


def test_seed_means_and_a_row_without_successes_pass_the_check_and_show(compose_cfg, tmp_path, results_file):
    """The check refuses what the report cannot read, not what results legitimately leave empty: no
    success (mean_steps_to_success null) and no paired difference, in rows and in seed means."""
    data = json.loads(results_file.read_text())
    data["rows"][0] = _row("baseline", "0-obs", 0, 0, mean_steps_to_success=None)
    seeds = {"n_seeds": 2, "train_seeds": "0,1", "seed_success_rates": "0.9500,0.9400"}
    data["seed_summary"] = [
        data["rows"][0] | {"n_seeds": 1, "train_seeds": "", "seed_success_rates": ""},
        _row("afbc-256", "1-obs", 1, 189, mean_steps_to_success=None, **seeds),
    ]
    data["train_seeds"] = [0, 1]
    results_file.write_text(json.dumps(data))
    report.run(compose_cfg(f"report.results={results_file}", stage="report"), NullTracker())
    md = (tmp_path / "outputs" / "report" / "report.md").read_text()
    assert "over training seeds 0, 1" in md and "0: 95.0, 1: 94.0" in md and "n=200 x 2 seeds" in md
    assert "| baseline | 0-obs | 0.0 [0.0, 1.9] n=200 |" in md


def test_training_table_lists_the_evaluated_checkpoints_and_their_dataset(
    compose_cfg, tmp_path, results_file
):
    from guidepipe.algos.checkpoint import FORMAT, VERSION, atomic_save

    history = [
        {"epoch": 1, "train_acc": 0.61, "val_acc": 0.6},
        {"epoch": 2, "train_acc": 0.7, "val_acc": 0.66},
    ]
    for run in ("afbc-w256-lidar-aaa", "afbc-w256-lidar-bbb", "bc-lidar-ccc"):  # bbb: another dataset
        model = {
            "name": run.split("-")[0],
            "filter": "none" if run.startswith("bc") else "exp",
            "critic_width": 256,
            "hidden": [8],
            "beta": 1.0,
            "w_max": 20.0,
        }
        ckpt = {"format": FORMAT, "version": VERSION, "model": model, "history": history,
                "representation": {"name": "lidar"}}  # fmt: skip
        atomic_save(ckpt, tmp_path / "outputs" / "checkpoints" / run / "last.pt")
    results = json.loads(results_file.read_text())
    results["learned_agents"] = {
        "afbc-256": {
            "checkpoint": "x/best.pt",
            "run": "afbc-w256-lidar-aaa",
            "dataset": "scripted-lidar-123",
        },
        "bc": {"checkpoint": "y/best.pt", "run": "bc-lidar-ccc", "dataset": "scripted-lidar-123"},
    }
    results_file.write_text(json.dumps(results))
    cfg = compose_cfg(f"report.results={results_file}", "report.dir=outputs/report", stage="report")
    report.run(cfg, NullTracker())
    md = (tmp_path / "outputs" / "report" / "report.md").read_text()
    assert "| afbc-w256-lidar-aaa | scripted-lidar-123 | lidar | exp | 256 | ? | 2 | 70.0 | 66.0 |" in md
    assert "| bc-lidar-ccc | scripted-lidar-123 | lidar | none | - | ? | 2 | 70.0 | 66.0 |" in md  # no critic
    assert "afbc-w256-lidar-bbb" not in md and "Learned agents trained on: `scripted-lidar-123`" in md


def test_training_table_tells_the_seeds_of_one_agent_apart(compose_cfg, tmp_path, results_file):
    """evaluate.train_seeds=[0,1,2]: three bc lines that differed only in their folder's hash."""
    from guidepipe.algos.checkpoint import FORMAT, VERSION, atomic_save

    model = {"name": "bc", "filter": "none", "critic_width": 256, "hidden": [8], "beta": 1.0, "w_max": 20.0}
    learned = {}
    for seed, folder in ((2, "bc-lidar-aaa"), (0, "bc-lidar-bbb"), (1, "bc-lidar-ccc")):
        history = [{"epoch": 1, "train_acc": 0.6 + seed / 100, "val_acc": 0.5 + seed / 100}]
        config = {"model": model, "train": {"seed": seed, "epochs": 1}}
        ckpt = {"format": FORMAT, "version": VERSION, "model": model, "history": history, "config": config,
                "representation": {"name": "lidar"}}  # fmt: skip
        atomic_save(ckpt, tmp_path / "outputs" / "checkpoints" / folder / "last.pt")
        learned[f"bc@seed{seed}"] = {"checkpoint": f"{folder}/best.pt", "run": folder, "dataset": "d-1"}
    results = json.loads(results_file.read_text())
    results_file.write_text(json.dumps(results | {"learned_agents": learned}))
    cfg = compose_cfg(f"report.results={results_file}", "report.dir=outputs/report", stage="report")
    report.run(cfg, NullTracker())
    out = tmp_path / "outputs" / "report"
    md = (out / "report.md").read_text().split("## Training runs")[1]
    assert "| run | dataset | repr | filter | critic width | train seed | epochs |" in md
    lines = [line for line in md.splitlines() if line.startswith("| bc-lidar-")]
    assert lines == [  # side by side, in seed order
        "| bc-lidar-bbb | d-1 | lidar | none | - | 0 | 1 | 60.0 | 50.0 |",
        "| bc-lidar-ccc | d-1 | lidar | none | - | 1 | 1 | 61.0 | 51.0 |",
        "| bc-lidar-aaa | d-1 | lidar | none | - | 2 | 1 | 62.0 | 52.0 |",
    ]
    html = (out / "report.html").read_text()
    assert "<th>train seed</th>" in html
    assert "<td>bc-lidar-ccc</td><td>d-1</td><td>lidar</td><td>none</td><td>-</td><td>1</td>" in html


def test_training_curves_of_a_checkpoint_outside_outputs_checkpoints(compose_cfg, tmp_path, results_file):
    """A run-dir checkpoint (guidepipe all, a multirun, agent.checkpoints) keeps its curves."""
    from guidepipe.algos.checkpoint import FORMAT, VERSION, atomic_save

    history = [
        {"epoch": 1, "train_acc": 0.5, "val_acc": 0.45},
        {"epoch": 2, "train_acc": 0.8, "val_acc": 0.7},
    ]
    model = {"name": "afbc", "filter": "exp", "critic_width": 256, "hidden": [8], "beta": 1.0, "w_max": 20.0}
    run_dir = tmp_path / "outputs" / "multirun" / "x" / "train-afbc-w256-lidar-ccc"
    ckpt = {"format": FORMAT, "version": VERSION, "model": model, "history": history,
            "representation": {"name": "lidar"}}  # fmt: skip
    atomic_save(ckpt, run_dir / "last.pt")
    atomic_save(ckpt | {"history": history[:1]}, run_dir / "best.pt")
    results = json.loads(results_file.read_text())
    results["learned_agents"] = {
        "afbc-256": {"checkpoint": str(run_dir / "best.pt"), "run": run_dir.name, "dataset": "d-1"}
    }
    results_file.write_text(json.dumps(results))
    cfg = compose_cfg(f"report.results={results_file}", "report.dir=outputs/report", stage="report")
    report.run(cfg, NullTracker())
    md = (tmp_path / "outputs" / "report" / "report.md").read_text()
    assert f"| {run_dir.name} | d-1 | lidar | exp | 256 | ? | 2 | 80.0 | 70.0 |" in md  # last.pt's history
    assert (tmp_path / "outputs" / "report" / "figures" / "afbc_accuracy.png").stat().st_size > 0


def test_a_baseline_only_evaluation_shows_no_training_runs(compose_cfg, tmp_path, results_file):
    """`evaluate agent=baseline` then `report` listed every checkpoint on disk (dataset "?") and drew
    them all in Figures 2 and 3, though none of them had played."""
    from guidepipe.algos.checkpoint import FORMAT, VERSION, atomic_save

    model = {"name": "afbc", "filter": "exp", "critic_width": 256, "hidden": [8], "beta": 1.0, "w_max": 20.0}
    ckpt = {"format": FORMAT, "version": VERSION, "model": model, "representation": {"name": "lidar"},
            "history": [{"epoch": 1, "train_acc": 0.6, "val_acc": 0.5}]}  # fmt: skip
    atomic_save(ckpt, tmp_path / "outputs" / "checkpoints" / "afbc-w256-lidar-aaa" / "last.pt")
    results = json.loads(results_file.read_text())
    results["rows"] = [r for r in results["rows"] if r["agent"] == "baseline"]
    results_file.write_text(json.dumps(results | {"learned_agents": {}}))
    cfg = compose_cfg(f"report.results={results_file}", "report.dir=outputs/report", stage="report")
    report.run(cfg, NullTracker())
    out = tmp_path / "outputs" / "report"
    md = (out / "report.md").read_text()
    assert "afbc-w256-lidar-aaa" not in md and "No learned agent played" in md
    assert not (out / "figures" / "afbc_accuracy.png").exists()


def test_representation_table_names_each_agent_and_the_data_it_was_measured_on(
    compose_cfg, tmp_path, results_file
):
    """With pipeline.models=[bc,afbc-128] the table had two `world` lines under "BC val acc %", and
    it never said that it may come from other data than the evaluation above it."""
    success = {"0-obs": _row("x", "0-obs", 0, 150)}
    world = {
        "name": "world",
        "options": {"max_obstacles": 6, "history": 0, "human_clearance": False, "route": False},
    }
    rows = [
        {"repr": "world", "repr_settings": world, "agent": "bc", "val_acc": 0.61, "success": success},
        {"repr": "world", "repr_settings": world, "agent": "afbc-128", "val_acc": 0.64, "success": success},
    ]
    context = {"dataset": "scripted-mixed", "collect_hash": "abc", "evaluate_seed": 7, "games": 200}
    path = tmp_path / "outputs" / "experiments" / "representations.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"context": context, "rows": rows}))
    cfg = compose_cfg(f"report.results={results_file}", "report.dir=outputs/report", stage="report")
    report.run(cfg, NullTracker())
    section = (tmp_path / "outputs" / "report" / "report.md").read_text().split("## Representations")[1]
    assert "data scripted-mixed, 200 games per suite, suite seed 7" in section.splitlines()[0]
    assert "| repr | agent | val acc % | success 0-obs |" in section
    assert "| world | bc | 61.0 | 75.0 [" in section and "| world | afbc-128 | 64.0 | 75.0 [" in section


def test_a_report_made_from_another_folder_shows_the_evaluations_representation_comparison(
    compose_cfg, tmp_path, results_file, monkeypatch
):
    """It read outputs/experiments/representations.json under the report's own paths.root only."""
    rows = [
        {"repr": "world", "agent": "bc", "val_acc": 0.61, "success": {"0-obs": _row("x", "0-obs", 0, 150)}}
    ]
    lab = tmp_path / "lab"
    path = lab / "outputs" / "experiments" / "representations.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"context": {}, "rows": rows}))
    results_file.write_text(json.dumps(json.loads(results_file.read_text()) | {"root": str(lab)}))
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")
    report.run(compose_cfg(f"report.results={results_file}", stage="report"), NullTracker())
    section = (tmp_path / "outputs" / "report" / "report.md").read_text().split("## Representations")[1]
    assert "| world (settings not recorded) | bc | 61.0 | 75.0 [" in section


def test_representation_rows_name_their_settings_and_the_seeds_of_their_val_acc(
    compose_cfg, tmp_path, results_file
):
    """Rows of one representation with other settings looked alike (`lidar`), and over training seeds
    the val acc was the first seed's beside the mean success over seeds."""
    over_seeds = {"0-obs": _row("x", "0-obs", 0, 150, n_seeds=3, train_seeds="0,1,2")}
    one_seed = {"0-obs": _row("x", "0-obs", 0, 140)}

    def lidar(route, **extra):
        options = {
            "n_rays": 360,
            "max_range": 400 / 3,
            "history": 0,
            "human_clearance": False,
            "route": route,
        }
        return {"name": "lidar", "options": options | extra}

    rows = [
        {"repr": "lidar", "repr_settings": lidar(False), "agent": "bc", "val_acc": 0.6,
         "val_acc_seeds": [0, 1, 2], "success": over_seeds},
        {"repr": "lidar", "repr_settings": lidar(True, n_rays=180), "agent": "bc", "val_acc": 0.7,
         "val_acc_seeds": [0], "success": one_seed},
        {"repr": "lidar", "agent": "bc", "val_acc": 0.5, "success": over_seeds},  # written before settings
    ]  # fmt: skip
    path = tmp_path / "outputs" / "experiments" / "representations.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"context": {}, "rows": rows}))
    cfg = compose_cfg(f"report.results={results_file}", "report.dir=outputs/report", stage="report")
    report.run(cfg, NullTracker())
    out = tmp_path / "outputs" / "report"
    section = (out / "report.md").read_text().split("## Representations")[1]
    assert "| repr | agent | val acc % (mean over the seeds) |" in section
    assert "| lidar | bc | 60.0 x 3 seeds | 75.0 [" in section and "n=200 x 3 seeds |" in section
    assert "| lidar+route (n_rays=180) | bc | 70.0 | 70.0 [" in section
    assert "| lidar (settings not recorded) | bc | 50.0 (seed 0 only) | 75.0 [" in section
    html = (out / "report.html").read_text()
    assert "<td>lidar+route (n_rays=180)</td><td>bc</td><td>70.0</td>" in html
    assert "<th>val acc % (mean over the seeds)</th>" in html


def test_training_table_names_the_appended_features():
    from guidepipe.stages.report import repr_label

    assert repr_label({"name": "lidar", "options": {"route": True, "history": 0}}) == "lidar+route"
    assert repr_label({"name": "world", "options": {"route": False, "history": 2}}) == "world+history2"
    assert repr_label({"name": "pixel", "options": {}}) == "pixel"
    assert repr_label({}) == "?"
    # the options a representation uses, where they are not the defaults (other ones it does not use)
    assert repr_label(
        {"name": "lidar", "options": {"n_rays": 180, "max_range": 100.0, "pixel_width": 9}}
    ) == ("lidar (n_rays=180, max_range=100)")


def test_report_names_a_broken_or_stale_latest_run(compose_cfg, tmp_path):
    latest = tmp_path / "outputs" / "evaluate" / "latest.json"
    latest.parent.mkdir(parents=True)
    cfg = compose_cfg(stage="report")
    latest.write_text("{not json")
    with pytest.raises(GuidepipeError, match="does not name an evaluate run"):
        report.run(cfg, NullTracker())
    latest.write_text(json.dumps({"run_dir": str(tmp_path / "gone")}))
    with pytest.raises(GuidepipeError, match="no longer exists"):
        report.run(cfg, NullTracker())
    assert not (tmp_path / "outputs" / "report").exists()


def test_full_table_shows_what_the_lookahead_did_only_for_agents_with_it():
    from guidepipe.report.tables import full_table

    rows = [
        _row("bc", "1-obs", 1, 184),
        _row("bc+plan", "1-obs", 1, 189, lookahead_searched_rate=0.041, lookahead_replaced_rate=0.023),
    ]
    header, body = full_table(rows)
    column = header.index("lookahead searched / replaced % of moves")
    assert [line[column] for line in body] == ["-", "4.1 / 2.3"]


def test_training_figures_group_the_seeds_of_one_agent(tmp_path):
    from guidepipe.report.plots import accuracy_curves
    from guidepipe.stages.report import _by_agent, _settings_but_seed

    def run(seed, beta=1.0, width=256):
        config = {
            "model": {"beta": beta, "critic_width": width},
            "train": {"seed": seed, "epochs": 2, "threads": 1},
        }
        history = [
            {"epoch": e, "train_acc": 0.5 + 0.1 * e + 0.01 * seed, "val_acc": 0.4 + 0.1 * e} for e in (1, 2)
        ]
        model = {"filter": "exp", "critic_width": width}
        return {"model": model, "history": history, "repr": "lidar", "settings": _settings_but_seed(config)}

    runs = {
        "a-s0": run(0),
        "a-s1": run(1),
        "a-s2": run(2),
        "b-beta3": run(0, beta=3.0),
        "c-128": run(0, width=128),
    }
    # what training_runs reads from each checkpoint: the seeds of one agent have the same settings
    from guidepipe.algos.checkpoint import FORMAT, VERSION, atomic_save
    from guidepipe.cli import compose
    from guidepipe.stages.report import training_runs

    for seed in (0, 1):
        config = {
            "model": {"beta": 1.0},
            "train": {"seed": seed, "epochs": 2},
            "evaluate": {"train_seeds": [seed]},
        }
        ckpt = {"format": FORMAT, "version": VERSION, "model": runs["a-s0"]["model"], "config": config,
                "history": runs["a-s0"]["history"], "representation": {"name": "lidar"}}  # fmt: skip
        atomic_save(ckpt, tmp_path / "outputs" / "checkpoints" / f"afbc-w256-lidar-s{seed}" / "last.pt")
    read = training_runs(compose("report", [f"paths.root={tmp_path}"]))
    assert read["afbc-w256-lidar-s0"]["settings"] == read["afbc-w256-lidar-s1"]["settings"]
    assert len(_by_agent(read)) == 1
    groups = _by_agent(runs)
    # the three seeds are one agent; the run with another beta is told apart by its folder name
    assert set(groups) == {"afbc-256 lidar a-s0", "afbc-256 lidar b-beta3", "afbc-128 lidar"}
    assert len(groups["afbc-256 lidar a-s0"]) == 3 and len(groups["afbc-128 lidar"]) == 1
    path = accuracy_curves(groups, tmp_path / "curves.png", "test")
    from PIL import Image

    with Image.open(path) as image:
        assert image.size[0] > 100


def test_a_one_epoch_run_draws_its_validation_point():
    """train.epochs=1: the dashed val_acc line had no marker, so its single point was not drawn."""
    import matplotlib.pyplot as plt

    from guidepipe.report.plots import draw_curves

    fig, ax = plt.subplots()
    draw_curves(ax, {"bc lidar": [[{"epoch": 1, "train_acc": 0.6, "val_acc": 0.4}]]})
    lines = {line.get_label(): line for line in ax.get_lines()}
    plt.close(fig)
    assert set(lines) == {"bc lidar train_acc", "bc lidar val_acc"}
    assert all(line.get_marker() not in (None, "", "None", " ") for line in lines.values())
    assert list(lines["bc lidar val_acc"].get_ydata()) == [40.0]


def test_the_html_page_shows_code_spans_as_code_not_backticks():
    from guidepipe.report.html import to_html

    page = to_html("t", "env `paper` & <more>", [("R", "text", "Not run yet: `guidepipe all`.")])
    assert "env <code>paper</code> &amp; &lt;more&gt;" in page
    assert "<code>guidepipe all</code>" in page and "`" not in page


def test_table1_without_the_papers_suites_is_a_note_not_an_empty_table(compose_cfg, tmp_path):
    """evaluate.suites=[3]: Table 1 was a header line with no rows under it."""
    path = tmp_path / "results.json"
    rows = [_row("baseline", "3-obs", 3, 150)]
    path.write_text(json.dumps({"env": "paper", "human": "h", "games": 200, "seed": 1, "rows": rows}))
    cfg = compose_cfg(f"report.results={path}", "report.dir=outputs/report", stage="report")
    report.run(cfg, NullTracker())
    md = (tmp_path / "outputs" / "report" / "report.md").read_text()
    table1 = md.split("## Table 1")[1].split("## ")[0]
    assert "| suite | paper baseline |" not in table1
    assert "None of the paper's suites (0-obs, 1-obs) was played" in table1


def test_a_comparison_row_without_validation_accuracy_shows_a_question_mark():
    from guidepipe.stages.report import _comparison_val_acc

    assert _comparison_val_acc({"val_acc": None, "val_acc_seeds": [], "success": {}}) == "?"
    assert _comparison_val_acc({"val_acc": 0.625, "val_acc_seeds": [0, 1], "success": {}}) == "62.5 x 2 seeds"


def test_results_and_report_say_which_human_values_were_played(compose_cfg, tmp_path):
    """`human.epsilon=0.4` was reported as human model `epsilon_follow`, beside the paper's human."""
    from guidepipe.stages import evaluate

    plays = ("agent.agents=[baseline]", "evaluate.suites=[0]", "evaluate.games=4", "evaluate.gifs=0")
    cfg = compose_cfg(*plays, "human.epsilon=0.4", "env.goal_radius=20", stage="evaluate")
    out = evaluate.run(cfg, NullTracker(), out_dir=tmp_path / "run")
    results = json.loads((tmp_path / "run" / "results.json").read_text())
    assert results["human_settings"]["epsilon"] == 0.4 and results["human_settings"]["taut_margin"] == 0.5
    assert results["env_settings"]["goal_radius"] == 20 and "gamma" not in results["env_settings"]
    report.run(compose_cfg(f"report.results={out['run_dir']}", stage="report"), NullTracker())
    text = (tmp_path / "outputs" / "report" / "report.md").read_text()
    assert "env `paper (goal_radius=20.0)`, human model `epsilon_follow (epsilon=0.4)`" in text
    evaluate.run(compose_cfg(*plays, stage="evaluate"), NullTracker(), out_dir=tmp_path / "plain")
    report.run(compose_cfg(f"report.results={tmp_path / 'plain'}", stage="report"), NullTracker())
    assert (
        "env `paper`, human model `epsilon_follow`,"
        in (tmp_path / "outputs" / "report" / "report.md").read_text()
    )
    # a preset with a defaults list (noisy starts from epsilon_follow): its own values are no change
    evaluate.run(
        compose_cfg(*plays, "human=noisy", stage="evaluate"), NullTracker(), out_dir=tmp_path / "noisy"
    )
    report.run(compose_cfg(f"report.results={tmp_path / 'noisy'}", stage="report"), NullTracker())
    assert "human model `noisy`," in (tmp_path / "outputs" / "report" / "report.md").read_text()
    # results of an older guidepipe, which did not record the values: said so, not taken as the preset's
    old = json.loads((tmp_path / "run" / "results.json").read_text())
    for key in ("env_settings", "human_settings"):
        del old[key]
    (tmp_path / "run" / "results.json").write_text(json.dumps(old))
    report.run(compose_cfg(f"report.results={tmp_path / 'run'}", stage="report"), NullTracker())
    text = (tmp_path / "outputs" / "report" / "report.md").read_text()
    assert "human model `epsilon_follow (its values not recorded)`" in text


def test_the_games_per_point_say_which_agents_played_over_seeds():
    from guidepipe.report.plots import _games_per_point

    baseline = {"agent": "baseline", "games": 20, "n_seeds": None}
    seeded = {"agent": "bc", "games": 20, "n_seeds": 2}
    assert _games_per_point([baseline]) == "n=20 games per point"
    assert _games_per_point([seeded]) == "n=20 x 2 training seeds games per point"
    # the baseline's point is one play of 20 games, not 20 x 2
    assert (
        _games_per_point([baseline, seeded])
        == "n=20 games per point, x 2 training seeds for the learned agents"
    )


def _save_training(folder, history, filter="none"):
    """best.pt and last.pt of a training run in ``folder``, with ``history``."""
    from guidepipe.algos.checkpoint import FORMAT, VERSION, atomic_save

    model = {"name": "bc" if filter == "none" else "afbc", "filter": filter, "critic_width": 256,
             "hidden": [8], "beta": 1.0, "w_max": 20.0}  # fmt: skip
    ckpt = {"format": FORMAT, "version": VERSION, "model": model, "history": history,
            "representation": {"name": "lidar"}}  # fmt: skip
    atomic_save(ckpt, folder / "best.pt")
    atomic_save(ckpt, folder / "last.pt")
    return folder / "best.pt"


HISTORY = [{"epoch": 1, "train_acc": 0.61, "val_acc": 0.6}, {"epoch": 2, "train_acc": 0.7, "val_acc": 0.66}]


@pytest.mark.parametrize("recorded", [True, False])
def test_a_report_made_from_another_folder_finds_the_evaluations_checkpoints(
    compose_cfg, tmp_path, results_file, monkeypatch, capsys, recorded
):
    """An evaluation with paths.root=. records checkpoint paths from its folder: a report made from
    another folder left out Figures 2 and 3 and the training table, without a note. Results record
    their root; older ones are found from where their file lies (under <root>/outputs/)."""
    lab = tmp_path / "lab"
    _save_training(lab / "outputs" / "checkpoints" / "bc-lidar-aaa", HISTORY)
    results = json.loads(results_file.read_text())
    results["learned_agents"] = {
        "bc": {
            "checkpoint": "outputs/checkpoints/bc-lidar-aaa/best.pt",
            "run": "bc-lidar-aaa",
            "dataset": "d-1",
        }
    }
    if recorded:  # a results file copied anywhere still names where it was made
        path = tmp_path / "copied" / "results.json"
        results["root"] = str(lab)
    else:
        path = lab / "outputs" / "runs" / "evaluate" / "2026-01-01_00-00-00-1" / "results.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps(results))
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")
    report.run(
        compose_cfg(f"report.results={path}", stage="report"), NullTracker()
    )  # paths.root: another root
    md = (tmp_path / "outputs" / "report" / "report.md").read_text()
    assert "| bc-lidar-aaa | d-1 | lidar | none | - | ? | 2 | 70.0 | 66.0 |" in md
    assert "note:" not in capsys.readouterr().out


def test_a_learned_agent_whose_checkpoint_is_gone_is_named(compose_cfg, tmp_path, results_file, capsys):
    results = json.loads(results_file.read_text())
    results["learned_agents"] = {
        name: {
            "checkpoint": "outputs/checkpoints/bc-lidar-aaa/best.pt",
            "run": "bc-lidar-aaa",
            "dataset": "d-1",
        }
        for name in ("bc", "bc+plan")
    }
    results_file.write_text(json.dumps(results | {"root": str(tmp_path)}))
    report.run(compose_cfg(f"report.results={results_file}", stage="report"), NullTracker())
    out = capsys.readouterr().out
    assert (
        f"note: bc and bc+plan's checkpoint {tmp_path}/outputs/checkpoints/bc-lidar-aaa/best.pt is missing"
        in out
    )
    assert "its training curve is left out" in out


def test_a_checkpoint_retrained_since_the_evaluation_shows_no_curve(
    compose_cfg, tmp_path, results_file, capsys
):
    """Recordings re-imported and the model retrained into the same folder: the report of the older
    evaluation showed the new model's history as the one that played."""
    from guidepipe.files import sha256

    folder = tmp_path / "outputs" / "checkpoints"
    learned = {}
    for name, run, kind in (("bc", "bc-lidar-aaa", "none"), ("afbc-256", "afbc-w256-lidar-bbb", "exp")):
        best = _save_training(folder / run, HISTORY, kind)
        learned[name] = {"checkpoint": str(best), "run": run, "dataset": "d-1", "sha256": sha256(best)}
    _save_training(folder / "afbc-w256-lidar-bbb", HISTORY[:1], "exp")  # retrained: other bytes
    results = json.loads(results_file.read_text())
    results_file.write_text(json.dumps(results | {"learned_agents": learned}))
    cfg = compose_cfg(f"report.results={results_file}", stage="report")
    report.run(cfg, NullTracker())
    md = (tmp_path / "outputs" / "report" / "report.md").read_text()
    assert "| bc-lidar-aaa |" in md and "afbc-w256-lidar-bbb" not in md
    assert "afbc_accuracy.png" not in md
    assert (
        f"note: afbc-256's checkpoint {folder / 'afbc-w256-lidar-bbb' / 'best.pt'} changed since this "
        "evaluation; its training curve is left out." in capsys.readouterr().out
    )
    for source in learned.values():  # results from before the hashes were recorded: shown as before
        del source["sha256"]
    results_file.write_text(json.dumps(results | {"learned_agents": learned}))
    report.run(cfg, NullTracker())
    md = (tmp_path / "outputs" / "report" / "report.md").read_text()
    assert "| afbc-w256-lidar-bbb | d-1 | lidar | exp | 256 | ? | 1 | 61.0 | 60.0 |" in md
    assert "note:" not in capsys.readouterr().out


def test_a_seed_trained_before_the_pull_flags_existed_is_a_seed_of_the_same_agent():
    """A checkpoint from before session 22 has no repr.pull_safety; one trained since with the flags off
    has false, at the same address: the report drew them as two agents."""
    from guidepipe.stages.report import _settings_but_seed

    def config(seed, **extra):
        lidar = {"name": "lidar", "n_rays": 360, "route": True, **extra}
        return {"repr": lidar, "model": {"beta": 1.0}, "train": {"seed": seed}}

    assert _settings_but_seed(config(0)) == _settings_but_seed(config(1, pull_safety=False))
    assert _settings_but_seed(config(0)) != _settings_but_seed(config(1, pull_safety=True))


def test_a_report_of_shielded_agents_says_so(compose_cfg, tmp_path, results_file):
    def intro(settings):
        results = json.loads(results_file.read_text()) | settings
        results_file.write_text(json.dumps(results))
        cfg = compose_cfg(f"report.results={results_file}", "report.dir=outputs/report", stage="report")
        report.run(cfg, NullTracker())
        return (tmp_path / "outputs" / "report" / "report.md").read_text()

    assert "pull shield" not in intro({})  # results from before the settings were recorded
    assert "pull shield" not in intro({"agent_settings": {"temperature": 0.5}})
    assert "`agent.pull_shield=true`" in intro({"agent_settings": {"pull_shield": True}})
