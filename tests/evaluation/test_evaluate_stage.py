"""The evaluate stage: files it writes, and reuse of results whose inputs did not change."""

import json
from pathlib import Path

import pytest

from guidepipe.stages import evaluate
from guidepipe.tracking import NullTracker

SMALL_BC = (
    "repr=world",
    "train.epochs=2",
    "train.batch_size=64",
    "train.progress=false",
    "model.hidden=[64]",
)


def _trained_bc(compose_cfg) -> tuple[tuple[str, ...], Path]:
    """A small BC trained on a synthetic dataset: (the overrides it was trained with, its folder)."""
    from algos.algos_data import write_processed_like

    from guidepipe.stages import train

    trained = compose_cfg(*SMALL_BC, "model=bc", stage="train")
    write_processed_like(trained)
    return SMALL_BC, Path(train.run(trained, NullTracker())["checkpoint"]).parent


def test_evaluate_writes_results_and_reuses_them(compose_cfg, tmp_path, capsys):
    overrides = ("agent.agents=[baseline]", "evaluate.suites=[0]", "evaluate.games=12", "evaluate.gifs=1")
    cfg = compose_cfg(*overrides, stage="evaluate")
    first = evaluate.run(cfg, NullTracker(), out_dir=tmp_path / "run1")
    rows = json.loads((tmp_path / "run1" / "results.json").read_text())["rows"]
    assert rows[0]["games"] == 12 and rows[0]["agent"] == "baseline"
    assert (tmp_path / "run1" / "results.csv").exists() and list((tmp_path / "run1" / "gifs").glob("*.gif"))
    import pandas as pd

    games = pd.read_parquet(tmp_path / "run1" / "games.parquet")  # every game's outcome
    assert list(games["game"]) == list(range(12)) and set(games["agent"]) == {"baseline"}
    assert int(games["success"].sum()) == rows[0]["successes"]
    assert games["timeout"].mean() == rows[0]["timeout_rate"]
    latest = json.loads((tmp_path / "outputs" / "evaluate" / "latest.json").read_text())
    assert Path(latest["run_dir"]) == (tmp_path / "run1").resolve()

    capsys.readouterr()
    second = evaluate.run(cfg, NullTracker(), out_dir=tmp_path / "run2")
    assert "reusing" in capsys.readouterr().out
    assert second["results"] == first["results"]
    assert list((tmp_path / "run2" / "gifs").glob("*.gif"))
    assert pd.read_parquet(tmp_path / "run2" / "games.parquet").equals(games)  # reused with the rest

    replay = evaluate.run(compose_cfg(*overrides, "evaluate.reuse=false", stage="evaluate"), NullTracker(),
                          out_dir=tmp_path / "run3")  # fmt: skip
    assert "reusing" not in capsys.readouterr().out
    assert replay["results"] == first["results"]  # same seed, same games, same figures
    other = evaluate.run(compose_cfg(*overrides[:2], "evaluate.games=13", stage="evaluate"), NullTracker(),
                         out_dir=tmp_path / "run4")  # fmt: skip
    assert other["results"][0]["games"] == 13


def test_evaluate_with_no_playable_agent_names_the_train_command(compose_cfg, tmp_path):
    import pytest

    from guidepipe.errors import GuidepipeError

    cfg = compose_cfg("agent.agents=[afbc-256]", "evaluate.suites=[0]", "evaluate.games=5", stage="evaluate")
    with pytest.raises(GuidepipeError, match="guidepipe train model=afbc model.critic_width=256"):
        evaluate.run(cfg, NullTracker(), out_dir=tmp_path / "run")
    assert not (tmp_path / "run" / "results.json").exists()


def test_a_training_stopped_before_its_end_is_named_with_resume(compose_cfg, tmp_path, capsys):
    """A training killed mid-way leaves last.pt in the checkpoint folder but no best.pt there yet."""
    from guidepipe.env.gym import make_params
    from guidepipe.evaluation.agents import build_agents, checkpoint_for

    cfg = compose_cfg("agent.agents=[baseline,bc]", stage="evaluate")
    path = checkpoint_for(cfg, "bc")
    path.parent.mkdir(parents=True)
    (path.parent / "last.pt").write_bytes(b"an epoch of a killed run")
    assert list(build_agents(cfg, make_params())) == ["baseline"]
    note = capsys.readouterr().out
    assert "stopped early" in note and "guidepipe train model=bc" in note and "train.resume=true" in note


def test_an_unreadable_cache_entry_is_played_again_and_rewritten(compose_cfg, tmp_path, capsys):
    cfg = compose_cfg("agent.agents=[baseline]", "evaluate.suites=[0]", "evaluate.games=6", stage="evaluate")
    first = evaluate.run(cfg, NullTracker(), out_dir=tmp_path / "run1")
    (cache,) = (tmp_path / "outputs" / "evaluate" / "cache").iterdir()
    (cache / "results.json").write_text('{"rows": [')  # cut off
    capsys.readouterr()
    second = evaluate.run(cfg, NullTracker(), out_dir=tmp_path / "run2")
    assert "unreadable" in capsys.readouterr().out
    assert second["results"] == first["results"]
    assert json.loads((tmp_path / "run2" / "results.json").read_text())["rows"] == first["results"]
    assert json.loads((cache / "results.json").read_text())["rows"] == first["results"]


def test_an_evaluate_interrupted_while_drawing_gifs_leaves_nothing(compose_cfg, tmp_path, monkeypatch):
    import pytest

    from guidepipe.evaluation import gifs

    drawn = []

    def one_then_interrupt(suite, rollout, game, path, every=2):
        if drawn:
            raise KeyboardInterrupt
        drawn.append(path)
        path.write_bytes(b"GIF89a")

    monkeypatch.setattr(gifs, "episode_gif", one_then_interrupt)
    cfg = compose_cfg("agent.agents=[baseline]", "evaluate.suites=[0]", "evaluate.games=12", "evaluate.gifs=2",
                      stage="evaluate")  # fmt: skip
    with pytest.raises(KeyboardInterrupt):
        evaluate.run(cfg, NullTracker(), out_dir=tmp_path / "run")
    assert drawn  # it was interrupted after the first GIF
    left = sorted(p.name for p in (tmp_path / "run").iterdir()) if (tmp_path / "run").exists() else []
    assert left == []  # no gifs/ holding some GIFs, no results.json for a run that did not finish
    assert not list((tmp_path / "outputs" / "evaluate").glob("cache/*/results.json"))  # nothing to reuse
    monkeypatch.undo()
    evaluate.run(cfg, NullTracker(), out_dir=tmp_path / "run")  # the same command again finishes the run
    assert (tmp_path / "run" / "results.json").exists()
    assert len(list((tmp_path / "run" / "gifs").glob("*.gif"))) >= 2


def test_an_agent_with_lookahead_names_bc_with_lookahead_as_its_partner():
    row = {
        "agent": "afbc-256+plan@seed1",
        "diff_vs_bc": 0.01,
        "diff_vs_bc_ci_low": -0.02,
        "diff_vs_bc_ci_high": 0.04,
    }
    assert evaluate._vs(row, "bc") == "  vs bc+plan +1.0 [-2.0, +4.0]"
    assert evaluate._vs(row | {"agent": "afbc-256"}, "bc") == "  vs bc +1.0 [-2.0, +4.0]"


def test_a_robustness_test_plays_the_agents_trained_on_the_default_human(compose_cfg):
    """``evaluate human=noisy`` plays the checkpoints trained on the collected games (collect_human)
    against the noisier human; with one human section for both it looked for checkpoints trained on
    noisy-human data and skipped every learned agent."""
    from guidepipe.config import env_params
    from guidepipe.evaluation.agents import checkpoint_for

    default = compose_cfg(stage="evaluate")
    noisy = compose_cfg("human=noisy", stage="evaluate")
    assert checkpoint_for(noisy, "afbc-256") == checkpoint_for(default, "afbc-256")
    assert env_params(noisy.env, noisy.human).human.epsilon == 0.25
    collected = compose_cfg("human@collect_human=noisy", stage="evaluate")
    assert checkpoint_for(collected, "afbc-256") != checkpoint_for(default, "afbc-256")


def test_results_have_one_header_whoever_played(compose_cfg, tmp_path):
    """Without the baseline the paired columns were left out, so a reader's columns depended on the
    agents; now they are empty cells."""
    import pandas as pd

    headers = []
    for i, agents in enumerate(("[baseline]", "[oracle]", "[baseline,oracle]")):
        cfg = compose_cfg(f"agent.agents={agents}", "evaluate.suites=[0]", "evaluate.games=4", "evaluate.gifs=0",
                          stage="evaluate")  # fmt: skip
        evaluate.run(cfg, NullTracker(), out_dir=tmp_path / f"run{i}")
        headers.append(list(pd.read_csv(tmp_path / f"run{i}" / "results.csv").columns))
    assert headers[0] == headers[1] == headers[2] == list(evaluate.RESULTS_COLUMNS)
    alone = pd.read_csv(tmp_path / "run1" / "results.csv")
    assert alone["diff_vs_baseline"].isna().all()  # the oracle alone has no baseline to pair with
    both = pd.read_csv(tmp_path / "run2" / "results.csv").set_index("agent")
    assert not pd.isna(both.loc["oracle", "diff_vs_baseline"])


def test_a_cache_entry_missing_a_file_is_played_again(compose_cfg, tmp_path, capsys):
    """A cache entry with a file deleted was reused: the run crashed copying it to MLflow, leaving a
    half-written run dir, or (the GIFs) lost them without a word."""
    overrides = ("agent.agents=[baseline]", "evaluate.suites=[0]", "evaluate.games=6", "evaluate.gifs=1")
    cfg = compose_cfg(*overrides, stage="evaluate")
    evaluate.run(cfg, NullTracker(), out_dir=tmp_path / "run1")
    gifs = json.loads((tmp_path / "run1" / "results.json").read_text())["gifs"]
    assert gifs and sorted(p.name for p in (tmp_path / "run1" / "gifs").iterdir()) == sorted(gifs)
    (cache,) = (tmp_path / "outputs" / "evaluate" / "cache").iterdir()
    for lost in ("games.parquet", f"gifs/{gifs[0]}"):
        (cache / lost).unlink()
        capsys.readouterr()
        evaluate.run(cfg, NullTracker(), out_dir=tmp_path / "again")
        assert f"lack {lost}; playing the games again" in capsys.readouterr().out
        assert (tmp_path / "again" / lost).is_file() and (cache / lost).is_file()  # played and stored


def test_a_seed_given_by_interpolation_is_addressed_by_its_value(compose_cfg, tmp_path, capsys):
    """The cache hashed evaluate's section unresolved: evaluate.seed=${seed} with seed=2 reused the
    games of seed=1, and its results.json said seed 1."""
    overrides = ("agent.agents=[baseline]", "evaluate.suites=[1]", "evaluate.games=6", "evaluate.gifs=0")
    by_seed = {}
    for seed in (1, 2):
        cfg = compose_cfg(*overrides, "evaluate.seed=${seed}", f"seed={seed}", stage="evaluate")
        evaluate.run(cfg, NullTracker(), out_dir=tmp_path / f"seed{seed}")
        by_seed[seed] = json.loads((tmp_path / f"seed{seed}" / "results.json").read_text())
    assert "reusing" not in capsys.readouterr().out
    assert [by_seed[s]["seed"] for s in (1, 2)] == [1, 2]
    direct = evaluate.run(compose_cfg(*overrides, "evaluate.seed=2", stage="evaluate"), NullTracker(),
                          out_dir=tmp_path / "direct")  # fmt: skip
    assert "reusing" in capsys.readouterr().out and direct["results"] == by_seed[2]["rows"]


def test_a_cache_entry_changed_since_it_was_stored_is_played_again(compose_cfg, tmp_path, capsys):
    """An edited figure or a truncated games.parquet in the cache was copied into the run as it was."""
    overrides = ("agent.agents=[baseline]", "evaluate.suites=[0]", "evaluate.games=6", "evaluate.gifs=1")
    cfg = compose_cfg(*overrides, stage="evaluate")
    first = evaluate.run(cfg, NullTracker(), out_dir=tmp_path / "run1")
    (cache,) = (tmp_path / "outputs" / "evaluate" / "cache").iterdir()
    results = json.loads((cache / "results.json").read_text())
    results["rows"][0]["success_rate"] = 0.95
    (cache / "results.json").write_text(json.dumps(results))
    games = (cache / "games.parquet").read_bytes()
    (cache / "games.parquet").write_bytes(games[:100])
    capsys.readouterr()
    again = evaluate.run(cfg, NullTracker(), out_dir=tmp_path / "run2")
    out = capsys.readouterr().out
    assert "changed since they were stored (results.json, games.parquet)" in out and "reusing" not in out
    assert again["results"] == first["results"]
    assert (cache / "games.parquet").read_bytes() == games  # played and stored again
    assert not (tmp_path / "run2" / "checksums.json").exists()  # the cache's own record stays in the cache


def test_reused_results_name_the_checkpoint_this_run_was_given(compose_cfg, tmp_path, capsys):
    """A copy of a checkpoint has the same bytes, so its results are reused; they named the original."""
    import shutil

    common, folder = _trained_bc(compose_cfg)
    plays = (*common, "agent.agents=[bc]", "evaluate.suites=[0]", "evaluate.games=4", "evaluate.gifs=0")
    evaluate.run(compose_cfg(*plays, stage="evaluate"), NullTracker(), out_dir=tmp_path / "run1")
    shutil.copytree(folder, tmp_path / "copy")
    capsys.readouterr()
    cfg = compose_cfg(*plays, f"+agent.checkpoints.bc={tmp_path / 'copy'}", stage="evaluate")
    evaluate.run(cfg, NullTracker(), out_dir=tmp_path / "run2")
    assert "reusing" in capsys.readouterr().out
    named = json.loads((tmp_path / "run2" / "results.json").read_text())["learned_agents"]["bc"]["checkpoint"]
    assert Path(named) == tmp_path / "copy" / "best.pt"


def test_suites_with_more_obstacles_than_a_checkpoint_sees_name_the_agent(compose_cfg, tmp_path):
    """The features failed mid-play with "set repr.max_obstacles", which evaluate does not apply to a
    checkpoint, naming neither the agent nor the suite."""
    import pytest
    from algos.algos_data import write_processed_like

    from guidepipe.errors import GuidepipeError
    from guidepipe.stages import train

    common = (
        "repr=world",
        "train.epochs=1",
        "train.batch_size=64",
        "train.progress=false",
        "model.hidden=[16]",
    )
    trained = compose_cfg(*common, "model=bc", stage="train")
    write_processed_like(trained)
    best = train.run(trained, NullTracker())["checkpoint"]
    cfg = compose_cfg(*common, "agent.agents=[baseline,bc]", "evaluate.suites=[0,8]", "evaluate.games=2",
                      stage="evaluate")  # fmt: skip
    with pytest.raises(
        GuidepipeError, match=r"agent 'bc' \(.*best.pt\) plays world features with 6 obstacle slots"
    ) as err:
        evaluate.run(cfg, NullTracker(), out_dir=tmp_path / "run")
    assert "at most 6 obstacles" in str(err.value) and best in str(err.value)
    assert not (tmp_path / "run").exists()


def test_another_set_of_agents_plays_only_the_plays_not_stored(compose_cfg, tmp_path, capsys):
    """The cache was keyed by the whole agent list: adding, dropping or reordering an agent replayed
    every agent. Plays are kept one by one; the figures are those of playing all."""
    import pandas as pd

    common = ("evaluate.suites=[0,1]", "evaluate.games=8", "evaluate.gifs=0")
    both = compose_cfg("agent.agents=[baseline,oracle]", *common, stage="evaluate")
    alone = evaluate.run(compose_cfg("agent.agents=[baseline]", *common, stage="evaluate"), NullTracker(),
                         out_dir=tmp_path / "alone")  # fmt: skip
    capsys.readouterr()
    reused = evaluate.run(both, NullTracker(), out_dir=tmp_path / "both")
    assert "2 of 4 plays were played before; playing 2" in capsys.readouterr().out
    fresh = evaluate.run(compose_cfg("agent.agents=[baseline,oracle]", *common, "evaluate.reuse=false",
                                     stage="evaluate"), NullTracker(), out_dir=tmp_path / "fresh")  # fmt: skip
    assert "played before" not in capsys.readouterr().out
    assert reused["results"] == fresh["results"]
    assert [r for r in reused["results"] if r["agent"] == "baseline"] == alone["results"]
    games = [pd.read_parquet(tmp_path / run / "games.parquet") for run in ("both", "fresh")]
    assert games[0].equals(games[1])
    evaluate.run(compose_cfg("agent.agents=[oracle,baseline]", *common, stage="evaluate"), NullTracker(),
                 out_dir=tmp_path / "reordered")  # fmt: skip
    assert "4 of 4 plays were played before; playing 0" in capsys.readouterr().out
    evaluate.run(compose_cfg("agent.agents=[baseline,oracle]", *common, "agent.temperature=0.3",
                             stage="evaluate"), NullTracker(), out_dir=tmp_path / "hotter")  # fmt: skip
    assert "4 of 4 plays were played before" in capsys.readouterr().out  # they read no agent setting
    for play in (tmp_path / "outputs" / "evaluate" / "plays").iterdir():
        (play / "rollout.npz").write_bytes(b"damaged")
    evaluate.run(compose_cfg("agent.agents=[oracle]", *common, stage="evaluate"), NullTracker(),
                 out_dir=tmp_path / "damaged")  # fmt: skip
    assert "is unusable" in capsys.readouterr().out


def test_an_evaluate_interrupted_before_results_json_leaves_no_results_csv(
    compose_cfg, tmp_path, monkeypatch
):
    """results.csv and games.parquet were left in a run dir without results.json: a program reading
    outputs/runs/evaluate/*/results.csv took an aborted evaluation for a finished one."""
    import pytest

    written = evaluate.atomic_write_text

    def interrupted_at_results_json(path, text):
        if Path(path).name == "results.json":
            raise KeyboardInterrupt
        written(path, text)

    monkeypatch.setattr(evaluate, "atomic_write_text", interrupted_at_results_json)
    cfg = compose_cfg("agent.agents=[baseline]", "evaluate.suites=[0]", "evaluate.games=6", stage="evaluate")
    with pytest.raises(KeyboardInterrupt):
        evaluate.run(cfg, NullTracker(), out_dir=tmp_path / "run")
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == []


def test_results_json_holds_the_figures_results_csv_holds(compose_cfg, tmp_path):
    """results.json rounded to 10 digits (pandas' to_json), so successes / games != success_rate."""
    import math

    import pandas as pd

    cfg = compose_cfg("agent.agents=[baseline,oracle]", "evaluate.suites=[1]", "evaluate.games=7",
                      "evaluate.gifs=0", stage="evaluate")  # fmt: skip
    evaluate.run(cfg, NullTracker(), out_dir=tmp_path / "run")
    rows = json.loads((tmp_path / "run" / "results.json").read_text())["rows"]
    table = pd.read_csv(tmp_path / "run" / "results.csv")
    for row, (_, line) in zip(rows, table.iterrows(), strict=True):
        assert row["success_rate"] == row["successes"] / row["games"]
        for key, value in row.items():
            if isinstance(value, float):
                assert value == line[key], key
            elif value is None:
                assert isinstance(line[key], float) and math.isnan(line[key]), key


def test_results_name_the_absolute_root_their_checkpoint_paths_start_from(compose_cfg, tmp_path, monkeypatch):
    """With paths.root=. the checkpoint paths in results.json are relative to the folder evaluate ran
    in, which a report made from another folder could not tell."""
    monkeypatch.chdir(tmp_path)
    plays = (
        "paths.root=.",
        "agent.agents=[baseline]",
        "evaluate.suites=[0]",
        "evaluate.games=2",
        "evaluate.gifs=0",
    )
    evaluate.run(compose_cfg(*plays, stage="evaluate"), NullTracker(), out_dir=tmp_path / "run")
    assert json.loads((tmp_path / "run" / "results.json").read_text())["root"] == str(tmp_path.resolve())


def test_results_record_each_checkpoints_sha256_and_the_root_hashed_once(
    compose_cfg, tmp_path, capsys, monkeypatch
):
    """A report of an older evaluation showed the history of a model trained since into the same
    folder; results.json holds the bytes that played (hashed once, for the addresses too) and the
    root its relative checkpoint paths start from. Results stored before gain both when reused."""

    from guidepipe.files import sha256
    from guidepipe.stages import evaluate_cache

    common, folder = _trained_bc(compose_cfg)
    best = folder / "best.pt"
    hashed = []
    monkeypatch.setattr(evaluate_cache, "sha256", lambda path: hashed.append(Path(path).name) or sha256(path))
    plays = (
        *common,
        "agent.agents=[bc,bc+plan]",
        "evaluate.suites=[0]",
        "evaluate.games=4",
        "evaluate.gifs=0",
    )
    evaluate.run(compose_cfg(*plays, stage="evaluate"), NullTracker(), out_dir=tmp_path / "run1")
    assert hashed.count("best.pt") == 1  # bc and bc+plan play one file: hashed once for all
    results = json.loads((tmp_path / "run1" / "results.json").read_text())
    assert results["root"] == str(tmp_path.resolve())
    assert {s["sha256"] for s in results["learned_agents"].values()} == {sha256(best)}

    (cache,) = (tmp_path / "outputs" / "evaluate" / "cache").iterdir()
    older = {k: v for k, v in results.items() if k != "root"}  # as an older guidepipe stored it
    older["learned_agents"] = {
        n: {k: v for k, v in s.items() if k != "sha256"} for n, s in older["learned_agents"].items()
    }
    (cache / "results.json").write_text(json.dumps(older))
    checksums = json.loads((cache / "checksums.json").read_text())
    (cache / "checksums.json").write_text(
        json.dumps(checksums | {"results.json": sha256(cache / "results.json")})
    )
    capsys.readouterr()
    evaluate.run(compose_cfg(*plays, stage="evaluate"), NullTracker(), out_dir=tmp_path / "run2")
    assert "reusing" in capsys.readouterr().out  # RESULTS_VERSION kept: not played again
    reused = json.loads((tmp_path / "run2" / "results.json").read_text())
    assert reused["root"] == results["root"] and reused["learned_agents"] == results["learned_agents"]


def test_an_interrupted_games_write_leaves_no_temporary(tmp_path, monkeypatch):
    """The temporary of an interrupted games.parquet stayed in the run dir, which no later write enters."""
    import pandas as pd

    from guidepipe.stages.evaluate import _write_games

    def cut_short(self, path, **kwargs):
        Path(path).write_bytes(b"PAR1")  # half a file
        raise KeyboardInterrupt

    monkeypatch.setattr(pd.DataFrame, "to_parquet", cut_short)
    with pytest.raises(KeyboardInterrupt):
        _write_games(tmp_path / "games.parquet", pd.DataFrame({"game": [0, 1]}))
    assert list(tmp_path.iterdir()) == []
