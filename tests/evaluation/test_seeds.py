"""Learned agents over several training seeds: naming, the two-factor bootstrap, summary rows,
and evaluate/report/all with ``evaluate.train_seeds``."""

import json
import shlex

import numpy as np
import pytest

from guidepipe.cli import compose
from guidepipe.evaluation.seeds import partners, split_seed, summary_rows, tagged
from guidepipe.evaluation.stats import paired_difference, seed_bootstrap, wilson_interval


def test_names_carry_their_training_seed():
    assert tagged("afbc-256+plan", 2) == "afbc-256+plan@seed2"
    assert split_seed("afbc-256+plan@seed2") == ("afbc-256+plan", 2)
    assert split_seed("bc") == ("bc", None) and tagged("bc", None) == "bc"
    # AFBC pairs with BC of its seed (with lookahead: BC with lookahead), lookahead with its plain policy
    assert partners("afbc-128@seed1") == ("bc@seed1", None)
    assert partners("afbc-128+plan@seed1") == ("bc+plan@seed1", "afbc-128@seed1")
    assert partners("bc+plan") == (None, "bc")
    assert partners("baseline") == (None, None)


def _games(rate: float, n: int = 200) -> np.ndarray:
    return np.arange(n) < round(rate * n)


def test_seed_bootstrap_of_one_seed_is_close_to_the_single_checkpoint_intervals():
    rng = np.random.default_rng(3)
    a, b = rng.random(200) < 0.9, rng.random(200) < 0.8
    mean, low, high = seed_bootstrap(a[None])
    assert mean == pytest.approx(a.mean())
    w_low, w_high = wilson_interval(int(a.sum()), 200)
    assert low <= w_low and high >= w_high  # never narrower than Wilson
    assert (high - low) < 1.3 * (w_high - w_low)
    delta, d_low, d_high = seed_bootstrap(a[None], b[None])
    n_delta, n_low, n_high = paired_difference(a, b)
    assert delta == pytest.approx(n_delta)
    assert d_low <= n_low + 1e-12 and d_high >= n_high - 1e-12
    assert (d_high - d_low) < 1.3 * (n_high - n_low)


def test_seeds_that_disagree_widen_the_interval_of_the_mean():
    agree = np.stack([_games(0.8)] * 4)  # four seeds, 80% each, the same games
    disagree = np.stack([_games(r) for r in (0.65, 0.75, 0.85, 0.95)])  # also 80% on average
    mean_a, low_a, high_a = seed_bootstrap(agree)
    mean_d, low_d, high_d = seed_bootstrap(disagree)
    assert mean_a == pytest.approx(0.8) and mean_d == pytest.approx(0.8)
    assert (high_d - low_d) > 1.5 * (high_a - low_a)
    assert low_d < 0.8 < high_d


def test_identical_agents_get_a_paired_interval_around_zero_not_a_point():
    a = np.stack([_games(0.9)] * 3)
    delta, low, high = seed_bootstrap(a, a.copy())
    assert delta == 0 and low < 0 < high  # the games are a sample even when every seed agrees
    single = paired_difference(a[0], a[0])
    assert single[1] < low and high < single[2]  # three seeds each say more than one


def test_seed_bootstrap_is_deterministic_and_checks_the_games_match():
    rng = np.random.default_rng(0)
    a, b = rng.random((3, 50)) < 0.7, rng.random((2, 50)) < 0.6
    assert seed_bootstrap(a, b) == seed_bootstrap(a, b)
    with pytest.raises(ValueError, match="same games"):
        seed_bootstrap(a, b[:, :40])


def test_summary_rows_average_each_agent_over_its_seeds():
    baseline = _games(0.5, 10)
    outcomes = {
        ("baseline", "1-obs"): baseline,
        ("bc@seed0", "1-obs"): _games(0.6, 10),
        ("bc@seed1", "1-obs"): _games(0.8, 10),
        ("afbc-128@seed0", "1-obs"): _games(0.9, 10),
        ("afbc-128@seed1", "1-obs"): _games(0.7, 10),
    }
    rows = [
        {
            "agent": name,
            "suite": suite,
            "n_obstacles": 1,
            "success_rate": float(won.mean()),
            "success_ci_low": wilson_interval(int(won.sum()), won.size)[0],
            "human_collision_rate": 0.1,
            "collision_random_step_rate": 0.04,
            "collision_follow_run_rate": 0.05 if name.endswith("0") else 0.03,
            "collision_pull_rate": 0.01,
            "timeout_rate": 0.0,
            "loop_rate": 0.0,
            "stall_rate": 0.0,
            "robot_bumps_per_game": 1.0,
            "mean_steps_to_success": 100.0,
            "mean_return": float(won.mean()) - 0.5,
        }
        for (name, suite), won in outcomes.items()
    ]
    by_agent = {r["agent"]: r for r in summary_rows(rows, outcomes)}
    assert set(by_agent) == {"baseline", "bc", "afbc-128"}
    assert by_agent["baseline"]["n_seeds"] == 1 and by_agent["baseline"]["train_seeds"] == ""
    assert by_agent["baseline"]["success_ci_low"] == rows[0]["success_ci_low"]  # its own Wilson interval
    bc, afbc = by_agent["bc"], by_agent["afbc-128"]
    assert bc["n_seeds"] == 2 and bc["train_seeds"] == "0,1" and bc["seed_success_rates"] == "0.6000,0.8000"
    assert bc["success_rate"] == pytest.approx(0.7) and afbc["success_rate"] == pytest.approx(0.8)
    assert (
        afbc["diff_vs_bc"] == pytest.approx(0.1)
        and afbc["diff_vs_bc_ci_low"] < 0.1 < afbc["diff_vs_bc_ci_high"]
    )
    assert bc["diff_vs_baseline"] == pytest.approx(0.2) and "diff_vs_bc" not in bc
    assert bc["games"] == 10 and (bc["successes_all_seeds"], bc["games_all_seeds"]) == (14, 20)  # 6 + 8
    assert bc["collision_follow_run_rate"] == pytest.approx(0.04) and bc["collision_pull_rate"] == 0.01
    assert bc["mean_return"] == pytest.approx(0.2)  # every column of a results row has its mean


@pytest.fixture(scope="module")
def trained_two_seeds(tmp_path_factory):
    """BC trained with train.seed 0 and 1 on a small processed dataset."""
    from algos.algos_data import write_processed_like

    from guidepipe.stages import train
    from guidepipe.tracking import NullTracker

    root = tmp_path_factory.mktemp("seeds")
    common = [
        f"paths.root={root}",
        "repr=world",
        "train.batch_size=64",
        "train.progress=false",
        "model.hidden=[64]",
    ]
    for seed in (0, 1):
        cfg = compose("train", [*common, "model=bc", "train.epochs=2", f"train.seed={seed}"])
        write_processed_like(cfg)
        train.run(cfg, NullTracker())
    return root, [*common, "train.epochs=2"]


def test_evaluate_plays_every_seed_and_reports_their_mean(trained_two_seeds, capsys):
    from guidepipe.stages import evaluate, report
    from guidepipe.tracking import NullTracker

    root, common = trained_two_seeds
    overrides = [*common, "agent.agents=[baseline,bc]", "evaluate.suites=[0]", "evaluate.games=12",
                 "evaluate.gifs=1"]  # fmt: skip
    cfg = compose("evaluate", [*overrides, "evaluate.train_seeds=[0,1,2]"])
    from guidepipe.tracking import MlflowTracker

    tracker = MlflowTracker(f"sqlite:///{root / 'mlflow.db'}", "seeds", root=root)  # a real store
    result = evaluate.run(cfg, tracker, out_dir=root / "eval")
    out = capsys.readouterr().out
    # seed 2 was never trained: one note whose command trains exactly it
    note = next(line for line in out.splitlines() if "train.seed 2" in line)
    command = note.split("train them with: ")[1].rstrip(").")
    assert shlex.split(command)[-1] == "train.seed=2" and "-m" not in shlex.split(command)
    assert [r["agent"] for r in result["results"]] == ["baseline", "bc@seed0", "bc@seed1"]
    (bc,) = [r for r in result["seed_summary"] if r["agent"] == "bc"]
    rates = [r["success_rate"] for r in result["results"][1:]]
    assert bc["n_seeds"] == 2 and bc["success_rate"] == pytest.approx(np.mean(rates))
    assert "mean of 2 training seeds" in out
    saved = json.loads((root / "eval" / "results.json").read_text())
    assert saved["train_seeds"] == [0, 1, 2] and saved["seed_summary"] == result["seed_summary"]
    assert (root / "eval" / "seed_summary.csv").read_text().startswith("agent,suite,")
    import mlflow

    client = mlflow.MlflowClient(tracking_uri=f"sqlite:///{root / 'mlflow.db'}")
    (run,) = client.search_runs([client.get_experiment_by_name("seeds").experiment_id])
    assert run.data.metrics["bc.0-obs.n_seeds"] == 2 and "bc.seed1.0-obs.success_rate" in run.data.metrics
    assert run.data.metrics["bc.0-obs.success_rate"] == pytest.approx(bc["success_rate"])
    gifs = [g.name for g in (root / "eval" / "gifs").glob("*.gif")]
    assert any(g.startswith("bc@seed0-") for g in gifs) and not any("seed1" in g for g in gifs)

    # each seed's checkpoint is the one train.seed=S alone would evaluate
    alone = evaluate.run(
        compose("evaluate", [*overrides, "train.seed=1"]), NullTracker(), out_dir=root / "one"
    )
    played = {r["agent"]: r for r in result["results"]}
    assert alone["results"][1]["successes"] == played["bc@seed1"]["successes"]

    # the report shows the means, with their seed count
    cfg_report = compose("report", [*common, f"report.results={root / 'eval' / 'results.json'}"])
    report.run(cfg_report, NullTracker())
    text = (root / "outputs" / "report" / "report.md").read_text()
    assert "over training seeds 0, 1, 2" in text and "x 2 seeds" in text and "bc@seed1" in text


def test_a_missing_seed_list_names_one_multirun_command(trained_two_seeds, capsys):
    from guidepipe.config import env_params
    from guidepipe.evaluation.agents import build_agents

    root, common = trained_two_seeds
    cfg = compose("evaluate", [*common, "agent.agents=[bc,afbc-256]", "evaluate.train_seeds=[0,5,6]"])
    agents = build_agents(cfg, env_params(cfg.env, cfg.human))
    assert list(agents) == ["bc@seed0"]
    out = capsys.readouterr().out
    assert "agent 'bc' with train.seed 5,6" in out
    command = shlex.split(out.split("train them with: ")[1].split(")")[0])
    assert command[:3] == ["guidepipe", "train", "-m"] and command[-1] == "train.seed=5,6"
    assert "agent 'afbc-256' with train.seed 0,5,6" in out


@pytest.mark.parametrize("value", ["[-1]", "[0,0]", "[a]"])
def test_bad_train_seeds_are_refused(value):
    from guidepipe.errors import ConfigError

    with pytest.raises(ConfigError, match="evaluate.train_seeds"):
        compose("evaluate", [f"evaluate.train_seeds={value}"])
