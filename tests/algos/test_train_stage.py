"""The train stage on a synthetic processed dataset: checkpoints, reuse, resume, MLflow, learned agent."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from algos_data import write_processed_like
from omegaconf import OmegaConf

from guidepipe import representations
from guidepipe.agents.baseline import BaselineAgent
from guidepipe.agents.learned import LearnedAgent
from guidepipe.algos.trainer import Trainer, load_checkpoint
from guidepipe.config import env_params
from guidepipe.errors import GuidepipeError
from guidepipe.stages import checkpoints, train
from guidepipe.tracking import MlflowTracker, NullTracker

FAST = (
    "repr=world", "train.epochs=4", "train.progress=false", "train.device=cpu", "train.threads=1",
    "train.batch_size=32", "model.hidden=[64]",
)  # fmt: skip


def test_missing_dataset_names_the_preprocess_command(compose_cfg):
    cfg = compose_cfg(*FAST, stage="train")
    with pytest.raises(GuidepipeError, match="guidepipe preprocess"):
        train.run(cfg, NullTracker())


def test_train_writes_config_addressed_checkpoint_and_reuses_it(compose_cfg, capsys):
    cfg = compose_cfg(*FAST, "model=bc", stage="train")
    write_processed_like(cfg)
    first = train.run(cfg, NullTracker())
    assert not first["skipped"] and first["epochs"] == 4 and first["best_val_acc"] > 0.5
    assert first["checkpoint"] == str(checkpoints.checkpoint_for_agent(cfg, "bc"))
    assert train.checkpoint_dir(cfg).name.startswith("bc-world-")
    second = train.run(cfg, NullTracker())
    assert second["skipped"] and second["best_val_acc"] == first["best_val_acc"]
    assert "skipping" in capsys.readouterr().out


@pytest.mark.parametrize("damage", ["truncated", "foreign", "unmarked", "weights changed"])
def test_a_best_pt_that_cannot_be_loaded_is_trained_again_not_reused(compose_cfg, capsys, damage):
    """A best.pt cut short (a full disk, a partial copy) was taken as complete and skipped; only
    evaluate failed on it later. One whose weights were changed (it loads) was reused as the model."""
    cfg = compose_cfg(*FAST, "model=bc", stage="train")
    write_processed_like(cfg)
    first = train.run(cfg, NullTracker())
    best = train.checkpoint_dir(cfg) / "best.pt"
    reference = load_checkpoint(best)
    data = best.read_bytes()
    if damage == "unmarked":  # a torch file, but not one of ours
        torch.save({"policy": reference["policy"]}, best)
    elif damage == "weights changed":  # a guidepipe checkpoint, not the one this training wrote
        torch.save(
            {**reference, "policy": {k: torch.zeros_like(v) for k, v in reference["policy"].items()}}, best
        )
    else:
        best.write_bytes(data[: len(data) // 2] if damage == "truncated" else b"not a checkpoint")
    capsys.readouterr()
    again = train.run(cfg, NullTracker())
    out = capsys.readouterr().out
    notes = [line for line in out.splitlines() if "training again to replace it" in line]
    assert len(notes) == 1 and notes[0].count(str(best)) == 1 and ".)" not in notes[0]
    assert not again["skipped"] and "skipping" not in out
    assert first["checkpoint"] == again["checkpoint"] == str(best)
    got = load_checkpoint(best)  # whole again: the same training's result
    assert all(torch.equal(got["policy"][k], reference["policy"][k]) for k in reference["policy"])
    assert not list(best.parent.glob(".*.tmp"))  # written through a temporary sibling, then renamed
    third = train.run(cfg, NullTracker())  # the good one is reused as before, without a note
    out = capsys.readouterr().out
    assert third["skipped"] and "skipping" in out and "replace it" not in out


def test_a_best_pt_of_another_version_is_replaced_if_older_and_left_alone_if_newer(compose_cfg, capsys):
    from guidepipe.algos.checkpoint import VERSION

    cfg = compose_cfg(*FAST, "model=bc", stage="train")
    write_processed_like(cfg)
    train.run(cfg, NullTracker())
    best = train.checkpoint_dir(cfg) / "best.pt"
    good = load_checkpoint(best)
    torch.save({**good, "version": VERSION - 1}, best)  # an older guidepipe's: trained again
    capsys.readouterr()
    again = train.run(cfg, NullTracker())
    out = capsys.readouterr().out
    assert not again["skipped"] and f"has version {VERSION - 1}" in out and "replace it" in out
    torch.save({**good, "version": VERSION + 1}, best)  # a newer one's: refused, untouched
    newer = best.read_bytes()
    with pytest.raises(GuidepipeError, match="newer guidepipe") as err:
        train.run(cfg, NullTracker())
    assert str(best) in str(err.value) and "paths.root" in str(err.value)
    assert best.read_bytes() == newer
    with pytest.raises(GuidepipeError, match="a newer guidepipe wrote it: upgrade") as err:
        load_checkpoint(best)  # as evaluate reads it: it said "train it again", which train refuses
    assert "train it again" not in str(err.value)


def _changed(cfg, **values):
    out = cfg.copy()
    for key, value in values.items():
        OmegaConf.update(out, key, value)
    return out


def test_checkpoint_key_follows_what_changes_the_result(compose_cfg):
    base = compose_cfg(*FAST, stage="train")
    key = train.checkpoint_key(base)
    assert key.startswith("afbc-w256-world-")
    assert train.checkpoint_key(_changed(base, **{"train.progress": True, "train.resume": True})) == key
    assert train.checkpoint_key(_changed(base, **{"repr.n_rays": 9})) == key  # world features cast no rays
    for change in (
        {"model.critic_width": 128},
        {"train.lr": 0.01},
        {"collect.games": 7},
        {"repr.max_obstacles": 9},
    ):
        assert train.checkpoint_key(_changed(base, **change)) != key
    bc = _changed(base, **{"model.name": "bc", "model.filter": "none"})
    assert train.checkpoint_key(bc).startswith("bc-world-")
    assert train.checkpoint_key(_changed(bc, **{"model.critic_width": 512})) == train.checkpoint_key(bc)
    # world features have no mirrors: train.augment changes nothing there
    assert train.checkpoint_key(_changed(base, **{"train.augment": False})) == key
    lidar = _changed(base, **{"repr.name": "lidar"})
    assert train.checkpoint_key(_changed(lidar, **{"train.augment": False})) != train.checkpoint_key(lidar)


def test_the_binary_filter_is_addressed_without_the_options_it_does_not_read(compose_cfg):
    binary = _changed(compose_cfg(*FAST, stage="train"), **{"model.filter": "binary"})
    key = train.checkpoint_key(binary)
    for unread in ({"model.beta": 5.0}, {"model.w_max": 3.0}, {"model.normalize_advantage": True}):
        assert train.checkpoint_key(_changed(binary, **unread)) == key, unread
    assert train.checkpoint_key(_changed(binary, **{"model.critic_lr": 1e-2})) != key
    exp = _changed(binary, **{"model.filter": "exp"})
    assert train.checkpoint_key(_changed(exp, **{"model.beta": 5.0})) != train.checkpoint_key(exp)


def test_interrupted_stage_resumes_to_the_uninterrupted_result(compose_cfg, tmp_path, monkeypatch):
    cfg = compose_cfg(*FAST, "train.epochs=4", "train.patience=0", stage="train")
    write_processed_like(cfg)
    whole = train.run(cfg, NullTracker())
    reference = load_checkpoint(whole["checkpoint"])
    train.checkpoint_dir(cfg).rename(tmp_path / "whole")

    calls = {"n": 0}
    original = Trainer.train_epoch

    def interrupted(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Trainer, "train_epoch", interrupted)
    with pytest.raises(KeyboardInterrupt):
        train.run(cfg, NullTracker())
    assert not (train.checkpoint_dir(cfg) / "best.pt").exists()  # no partial output taken as complete
    monkeypatch.setattr(Trainer, "train_epoch", original)
    cfg.train.resume = True
    resumed = train.run(cfg, NullTracker())
    got = load_checkpoint(resumed["checkpoint"])
    assert resumed["epochs"] == 4 and got["epoch"] == reference["epoch"]
    assert all(torch.equal(got["policy"][k], reference["policy"][k]) for k in reference["policy"])


def test_an_interrupted_forced_training_leaves_no_finished_model_with_its_history(compose_cfg, monkeypatch):
    """train.force=true stopped after an epoch kept the old best.pt beside the new run's last.pt: the
    report and MLflow showed the old model with the new run's curve, and resume had nothing to do."""
    cfg = compose_cfg(*FAST, "train.epochs=3", "train.patience=0", stage="train")
    write_processed_like(cfg)
    train.run(cfg, NullTracker())
    stable = train.checkpoint_dir(cfg)
    original = Trainer.train_epoch
    calls = {"n": 0}

    def interrupted(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Trainer, "train_epoch", interrupted)
    with pytest.raises(KeyboardInterrupt):
        train.run(_changed(cfg, **{"train.force": True}), NullTracker())
    assert not (stable / "best.pt").exists() and not (stable / "summary.json").exists()
    assert load_checkpoint(stable / "last.pt")["epoch"] == 1
    monkeypatch.setattr(Trainer, "train_epoch", original)
    resumed = train.run(_changed(cfg, **{"train.resume": True}), NullTracker())
    assert resumed["epochs"] == 3 and not resumed["skipped"]


def test_resume_with_more_epochs_continues_the_shorter_run(compose_cfg, tmp_path, capsys):
    """train.epochs=4 train.resume=true after a 2-epoch run: the fresh 4-epoch result, the 2-epoch run kept."""
    cfg = compose_cfg(*FAST, "train.epochs=4", "train.patience=0", stage="train")
    write_processed_like(cfg)
    reference = load_checkpoint(train.run(cfg, NullTracker())["checkpoint"])
    train.checkpoint_dir(cfg).rename(tmp_path / "whole")
    short = _changed(cfg, **{"train.epochs": 2})
    train.run(short, NullTracker())
    short_before = load_checkpoint(train.checkpoint_dir(short) / "last.pt")
    resumed = train.run(_changed(cfg, **{"train.resume": True}), NullTracker())
    assert "the same run for 2 epochs" in capsys.readouterr().out
    got = load_checkpoint(resumed["checkpoint"])
    assert resumed["epochs"] == 4 and got["epoch"] == reference["epoch"] == 4
    assert all(torch.equal(got["policy"][k], reference["policy"][k]) for k in reference["policy"])
    assert load_checkpoint(train.checkpoint_dir(short) / "last.pt")["epoch"] == short_before["epoch"] == 2


def test_resume_of_a_finished_training_reuses_it_and_force_says_resume_is_not_applied(compose_cfg, capsys):
    """train.resume=true on a finished model trained it again (a new run, best.pt rewritten), and with
    train.force=true it said "nothing to resume" beside a last.pt."""
    cfg = compose_cfg(*FAST, "train.epochs=2", "train.patience=0", stage="train")
    write_processed_like(cfg)
    first = train.run(cfg, NullTracker())
    stamp = Path(first["checkpoint"]).stat().st_mtime_ns
    capsys.readouterr()
    again = train.run(_changed(cfg, **{"train.resume": True}), NullTracker())
    assert "has finished; nothing to resume" in capsys.readouterr().out and again["skipped"]
    assert Path(first["checkpoint"]).stat().st_mtime_ns == stamp
    train.run(_changed(cfg, **{"train.resume": True, "train.force": True}), NullTracker())
    assert "train.force=true trains afresh; train.resume=true is not applied" in capsys.readouterr().out


def test_learned_agent_acts_on_a_batch_and_refuses_another_representation(compose_cfg):
    cfg = compose_cfg(*FAST, "model=bc", "train.epochs=15", "train.lr=0.001", stage="train")
    _, states = write_processed_like(cfg)
    path = train.run(cfg, NullTracker())["checkpoint"]
    params = env_params(cfg.collect_env, cfg.human)
    agent = LearnedAgent.from_checkpoint(path, params, device="auto", greedy=True)
    actions = agent.act(states)
    assert actions.shape == (len(states.robot),) and actions.dtype.kind == "i"
    assert np.mean(actions == BaselineAgent().act(states)) > 0.7  # it learned the data's rule

    sampler = LearnedAgent.from_checkpoint(path, params, greedy=False, seed=3)
    first = sampler.act(states)
    sampler.reset(states)
    assert np.array_equal(first, sampler.act(states))  # seeded sampling repeats after reset

    same = representations.build(cfg.repr, params).meta()
    LearnedAgent.from_checkpoint(path, params, expected=same)
    other = compose_cfg(*FAST, "repr=egocentric", stage="train")
    expected = representations.build(other.repr, params).meta()
    with pytest.raises(GuidepipeError, match="trained on representation 'world'"):
        LearnedAgent.from_checkpoint(path, params, expected=expected)


def test_train_run_is_logged_to_mlflow(compose_cfg, tmp_path):
    import mlflow

    cfg = compose_cfg(*FAST, "model=afbc", "model.critic_width=32", stage="train")
    write_processed_like(cfg)
    tracker = MlflowTracker("sqlite:///outputs/mlflow.db", "train-test", root=tmp_path)
    result = train.run(cfg, tracker)
    client = mlflow.MlflowClient(tracking_uri=tracker.uri)
    (run,) = client.search_runs([client.get_experiment_by_name("train-test").experiment_id])
    tags, params = run.data.tags, run.data.params
    assert tags["stage"] == "train" and tags["model"] == "afbc-32" and tags["repr"] == "world"
    assert tags["dataset_hash"] == "synthetic" and tags["git_commit"]
    assert params["model.critic_width"] == "32" and params["train.epochs"] == "4"
    for key in ("train_acc", "val_acc", "loss", "critic_loss", "mean_weight", "filtered_share"):
        assert len(client.get_metric_history(run.info.run_id, key)) == result["epochs"]
    assert run.data.metrics["best_val_acc"] == pytest.approx(result["best_val_acc"])
    names = {a.path for a in client.list_artifacts(run.info.run_id)}
    assert {"config.yaml", "checkpoint", "history.json"} <= names
    assert [a.path for a in client.list_artifacts(run.info.run_id, "checkpoint")] == ["checkpoint/best.pt"]


def test_a_reused_model_is_logged_too_with_its_history(compose_cfg, tmp_path):
    """A sweep's parent gets a child per width, also for a width trained earlier (and skipped now)."""
    import mlflow

    cfg = compose_cfg(*FAST, "model=afbc", "model.critic_width=32", stage="train")
    write_processed_like(cfg)
    tracker = MlflowTracker("sqlite:///outputs/mlflow.db", "train-test", root=tmp_path)
    first, second = train.run(cfg, tracker), train.run(cfg, tracker)
    assert not first["skipped"] and second["skipped"]
    client = mlflow.MlflowClient(tracking_uri=tracker.uri)
    runs = client.search_runs([client.get_experiment_by_name("train-test").experiment_id])
    (reused,) = [r for r in runs if r.data.tags.get("reused") == "true"]
    (trained,) = [r for r in runs if r.data.tags.get("reused") != "true"]
    assert reused.data.tags["checkpoint_key"] == trained.data.tags["checkpoint_key"]
    for tag in ("dataset", "dataset_hash", "source_hash"):  # filter on the data in the UI, reused or not
        assert reused.data.tags[tag] == trained.data.tags[tag], tag
    assert reused.data.tags["model"] == "afbc-32" and reused.data.params["model.critic_width"] == "32"
    assert reused.data.metrics["best_val_acc"] == pytest.approx(first["best_val_acc"])
    for key in ("val_acc", "critic_loss"):
        history = sorted((m.step, m.value) for m in client.get_metric_history(reused.info.run_id, key))
        expected = sorted((m.step, m.value) for m in client.get_metric_history(trained.info.run_id, key))
        assert (
            [step for step, _ in history]
            == [step for step, _ in expected]
            == list(range(1, first["epochs"] + 1))
        )
        assert [v for _, v in history] == pytest.approx([v for _, v in expected])


def test_failed_first_training_leaves_no_empty_checkpoint_folder(compose_cfg, monkeypatch):
    cfg = compose_cfg(*FAST, "model=bc", stage="train")
    write_processed_like(cfg)

    def diverge(self, *args, **kwargs):
        raise GuidepipeError("training diverged")

    monkeypatch.setattr(Trainer, "fit", diverge)
    with pytest.raises(GuidepipeError, match="diverged"):
        train.run(cfg, NullTracker())
    assert not train.checkpoint_dir(cfg).exists()


def test_the_same_training_launched_twice_at_once_waits_for_the_first_and_reuses_its_model(
    compose_cfg, capsys
):
    """Both trained the same model into the same folder (two terminals, or a parallel sweep over a
    value the training does not read, such as the binary filter's beta)."""
    import threading

    from guidepipe.files import held_exclusively

    cfg = compose_cfg(*FAST, "model=bc", stage="train")
    other = compose_cfg(
        *FAST, "model=bc", stage="train"
    )  # its own: OmegaConf resolves in place, per thread unsafely
    write_processed_like(cfg)
    stable = train.checkpoint_dir(cfg)
    second: dict = {}
    with held_exclusively(stable.with_name(f".{stable.name}.lock"), "unused"):  # the first training
        waiting = threading.Thread(target=lambda: second.update(train.run(other, NullTracker())))
        waiting.start()
        first = train._run_held(cfg, NullTracker(), stable, force=False)
        assert waiting.is_alive()  # it waits while the first trains
    waiting.join(timeout=60)
    out = capsys.readouterr().out
    assert not first["skipped"] and second["skipped"]
    assert second["best_val_acc"] == first["best_val_acc"]
    assert f"{stable.name} is being trained by another process" in out and "waiting for it" in out


def test_a_forced_training_launched_twice_at_once_trains_once(compose_cfg, capsys):
    """With train.force=true the second waited, then trained the model again (a parallel sweep over a
    value the training does not read trained it once per job, one after another)."""
    import threading

    from guidepipe.files import held_exclusively

    cfg = compose_cfg(*FAST, "model=bc", "train.force=true", stage="train")
    other = compose_cfg(*FAST, "model=bc", "train.force=true", stage="train")
    write_processed_like(cfg)
    stable = train.checkpoint_dir(cfg)
    second: dict = {}
    with held_exclusively(stable.with_name(f".{stable.name}.lock"), "unused"):
        waiting = threading.Thread(target=lambda: second.update(train.run(other, NullTracker())))
        waiting.start()
        first = train._run_held(cfg, NullTracker(), stable, force=True)
    waiting.join(timeout=60)
    assert not first["skipped"] and second["skipped"]
    assert f"the other process trained {stable.name} afresh meanwhile" in capsys.readouterr().out


def test_a_lock_waits_for_its_holder_and_names_it(tmp_path, capsys):
    import threading
    import time

    from guidepipe.files import held_exclusively, writer_tag

    order = []
    lock = tmp_path / ".x.lock"
    with held_exclusively(lock, "x is busy"):
        assert lock.read_text() == writer_tag()

        def second():
            with held_exclusively(lock, "x is busy"):
                order.append("second")

        thread = threading.Thread(target=second)
        thread.start()
        out, deadline = "", time.monotonic() + 30
        while "waiting for it" not in out and time.monotonic() < deadline:
            time.sleep(0.01)
            out += capsys.readouterr().out
        order.append("first done")
    thread.join(timeout=10)
    assert order == ["first done", "second"]
    assert f"note: x is busy (process {writer_tag()}); waiting for it." in out
    assert lock.exists()  # never removed (see held_exclusively)


def test_where_no_lock_can_be_taken_the_block_runs_unlocked(tmp_path, monkeypatch):
    """A filesystem without flock (some network mounts answer ENOLCK) must not stop a training."""
    import errno
    import fcntl

    from guidepipe.files import held_exclusively

    def no_locks(fd, operation):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(fcntl, "flock", no_locks)
    ran = []
    with held_exclusively(tmp_path / ".x.lock", "x is busy"):
        ran.append(True)
    assert ran == [True]


def test_without_fcntl_the_block_runs_unlocked(tmp_path, monkeypatch):
    """Windows has no fcntl: importing guidepipe.files failed, and with it nearly every stage."""
    from guidepipe import files

    monkeypatch.setattr(files, "fcntl", None)
    with files.held_exclusively(tmp_path / ".x.lock", "x is busy"):
        assert not (tmp_path / ".x.lock").exists()


def test_training_threads_follow_the_config_then_omp_num_threads(monkeypatch):
    import os

    from guidepipe.stages.train import training_threads

    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    assert training_threads(0) == 1  # runs side by side each set OMP_NUM_THREADS=1
    assert training_threads(3) == 3  # train.threads wins
    monkeypatch.delenv("OMP_NUM_THREADS")
    assert training_threads(0) == len(os.sched_getaffinity(0))
    monkeypatch.setenv("OMP_NUM_THREADS", "junk")
    assert training_threads(0) == len(os.sched_getaffinity(0))


def test_a_resumed_run_shows_the_whole_curve_and_where_it_resumed_from(compose_cfg, tmp_path):
    """Its metrics started at the resumed epoch, and nothing linked it to the run that stopped."""
    import mlflow

    cfg = compose_cfg(*FAST, "train.epochs=4", "train.patience=0", stage="train")
    write_processed_like(cfg)
    tracker = MlflowTracker("sqlite:///outputs/mlflow.db", "train-test", root=tmp_path)
    short = _changed(cfg, **{"train.epochs": 2})
    train.run(short, tracker)
    train.run(_changed(cfg, **{"train.resume": True}), tracker)
    client = mlflow.MlflowClient(tracking_uri=tracker.uri)
    runs = client.search_runs([client.get_experiment_by_name("train-test").experiment_id])
    (resumed,) = [r for r in runs if "resumed_from" in r.data.tags]
    (first,) = [r for r in runs if "resumed_from" not in r.data.tags]
    assert resumed.data.tags["resumed_from"] == str(train.checkpoint_dir(short) / "last.pt")
    assert resumed.data.tags["resumed_after_epoch"] == "2"
    curve = {m.step: m.value for m in client.get_metric_history(resumed.info.run_id, "val_acc")}
    before = {m.step: m.value for m in client.get_metric_history(first.info.run_id, "val_acc")}
    assert sorted(curve) == [1, 2, 3, 4] and all(curve[e] == before[e] for e in before)


def test_the_same_training_writes_the_same_best_pt_however_it_was_launched(compose_at, tmp_path):
    """best.pt kept the whole command's config (stage, evaluate.*, tracking, paths.root, train.progress),
    so `all` and `train` wrote other bytes for the same weights, and evaluate's cache, which hashes the
    checkpoint file, played the same agent again."""
    import shutil

    first = compose_at(tmp_path / "a", *FAST, "model=bc", stage="train")
    write_processed_like(first)
    shutil.copytree(tmp_path / "a" / "data", tmp_path / "b" / "data")
    second = compose_at(
        tmp_path / "b", *FAST, "model=bc", "evaluate.games=7", "train.progress=true", stage="all"
    )
    paths = [Path(train.run(cfg, NullTracker())["checkpoint"]) for cfg in (first, second)]
    assert paths[0].read_bytes() == paths[1].read_bytes()
    kept = load_checkpoint(paths[0])
    assert (
        set(kept["config"]) == set(checkpoints.TRAIN_SECTIONS) and "progress" not in kept["config"]["train"]
    )
    assert not Path(kept["dataset"]["path"]).is_absolute()


def test_settings_the_training_does_not_read_give_the_same_file(compose_cfg):
    """The address held beta at its default for the binary filter, but best.pt recorded the beta given:
    one address held files of other bytes, which evaluate (it hashes best.pt) took for other models."""
    cfg = compose_cfg(*FAST, "model.filter=binary", "train.epochs=1", stage="train")
    write_processed_like(cfg)
    first = Path(train.run(cfg, NullTracker())["checkpoint"])
    written = first.read_bytes()
    again = train.run(_changed(cfg, **{"model.beta": 5.0, "train.augment": False, "train.force": True}),
                      NullTracker())  # fmt: skip
    assert Path(again["checkpoint"]) == first and first.read_bytes() == written
    assert load_checkpoint(first)["model"]["beta"] == 1.0
