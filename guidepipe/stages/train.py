"""train: BC or AFBC on the processed dataset the config names; MLflow run, best.pt/last.pt checkpoints.

Checkpoints go to the run dir (Hydra's output dir) and, for reuse, to a config-addressed folder
``outputs/checkpoints/<agent>-<repr>-<hash>/`` (``afbc-w256-lidar-1a2b...``, ``bc-lidar-...``) where
the hash covers the collect, collect_env, human, repr, preprocess, model and train sections and the
features' schema version (for scripted data also the simulator's version). That
folder's ``last.pt`` is refreshed every epoch (``train.resume=true`` continues from it) and its
``best.pt`` is written only when training finishes, so a complete ``best.pt`` means "this model was
trained on this data with this config": a second run skips training (``train.force=true`` retrains;
a best.pt that cannot be loaded, or of an older checkpoint version, is trained again and replaced,
with a note; one of a newer version is refused)
and ``evaluate`` finds the checkpoint from its config alone (the addressing and the reuse checks
are guidepipe.stages.checkpoints).
"""

from __future__ import annotations

import json
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from guidepipe.cores import cores
from guidepipe.files import atomic_copy, held_exclusively, sha256
from guidepipe.stages.checkpoints import (
    best_loads,
    checkpoint_dir,
    checkpoint_key,
    data_changed,
    features_behind_raw,
    learned_from,
    relative_to_root,
    shorter_run,
    unread_held,
)
from guidepipe.stages.variants import agent_name

SUMMARY = "train BC or AFBC on a processed dataset; MLflow run, best.pt/last.pt checkpoints"


def _run_dir(cfg: DictConfig) -> Path:
    from hydra.core.hydra_config import HydraConfig

    if not HydraConfig.initialized():  # from Python: outputs/train/<time>-<pid>/<key>, this run's own
        from guidepipe.files import run_dir

        return run_dir(cfg, "train") / checkpoint_key(cfg)
    out = Path(HydraConfig.get().runtime.output_dir)
    # `all` trains several models in one Hydra run: each gets its own folder there
    return out if cfg.get("stage") == "train" else out / f"train-{checkpoint_key(cfg)}"


def _skip(cfg: DictConfig, tracker, stable: Path) -> dict:
    summary = json.loads((stable / "summary.json").read_text()) if (stable / "summary.json").exists() else {}
    print(
        f"train: {stable / 'best.pt'} already holds this model trained on this data with this config; "
        "skipping (train.force=true trains it afresh; more train.epochs with train.resume=true continue it)."
    )
    _log_reused(cfg, tracker, stable, summary)
    return {**summary, "checkpoint": str(stable / "best.pt"), "skipped": True}


def _log_reused(cfg: DictConfig, tracker, stable: Path, summary: dict) -> None:
    """A run for the reused model too, so a sweep's parent has a child per width, trained or not.

    It carries the config, the kept model's figures and its epoch history (from ``last.pt``), tagged
    ``reused=true``; the checkpoint itself stays with the run that trained it (same ``checkpoint_key``).
    """
    from guidepipe.data.keys import processed_dir

    data = processed_dir(cfg)  # the address this model's data has, as in a training run's tags
    meta = json.loads((data / "meta.json").read_text()) if (data / "meta.json").is_file() else {}
    tags = {
        "stage": "train", "model": agent_name(cfg), "repr": cfg.repr.name, "checkpoint_key": stable.name,
        "reused": "true", "checkpoint": str(stable / "best.pt"), "dataset": data.name,
        "dataset_hash": meta.get("config_hash", data.name.rsplit("-", 1)[-1]),
        "source_hash": meta.get("source", {}).get("content_hash", ""),
    }  # fmt: skip
    with tracker.run(f"train-{agent_name(cfg)}-{cfg.repr.name}", tags=tags):
        tracker.log_config(OmegaConf.to_container(cfg, resolve=True))
        for row in _history(stable / "last.pt"):
            tracker.log_metrics({k: v for k, v in row.items() if k != "epoch"}, step=int(row["epoch"]))
        tracker.log_metrics({k: summary[k] for k in ("best_val_acc", "best_epoch") if k in summary})


def _history(last: Path) -> list[dict]:
    """The epoch metrics a ``last.pt`` holds; none when it is gone (the model itself is in best.pt)."""
    from guidepipe.algos.checkpoint import load_checkpoint
    from guidepipe.errors import GuidepipeError

    try:
        return list(load_checkpoint(last).get("history", [])) if last.exists() else []
    except GuidepipeError:
        return []


def run(cfg: DictConfig, tracker) -> dict:
    _recordings_unchanged(cfg)
    cfg = unread_held(cfg)  # the model is trained, addressed and recorded with what it reads
    stable = checkpoint_dir(cfg)
    # One training per address at a time: the same model launched twice (two terminals, a parallel
    # sweep whose values the training does not read) waits for the first and reuses its model.
    lock = stable.with_name(f".{stable.name}.lock")
    force = bool(cfg.train.get("force", False))
    before = _written(stable / "best.pt")
    with held_exclusively(lock, f"{stable.name} is being trained by another process") as waited:
        if waited and force and _written(stable / "best.pt") not in (None, before):
            # the process waited for trained it afresh: train.force once is what was asked, not N times
            print(
                f"note: the other process trained {stable.name} afresh meanwhile; train.force=true is done."
            )
            force = False
        return _run_held(cfg, tracker, stable, force)


def _written(path: Path) -> tuple[int, int, int] | None:
    """What tells one write of ``path`` from another (inode, size, mtime), None if it does not exist."""
    try:
        st = path.stat()
    except FileNotFoundError:
        return None
    return st.st_ino, st.st_size, st.st_mtime_ns


def _run_held(cfg: DictConfig, tracker, stable: Path, force: bool) -> dict:
    from guidepipe.data.processed import load_processed
    from guidepipe.errors import GuidepipeError

    behind = features_behind_raw(cfg)
    if behind:  # a model of them would be of the old games, and data_changed would call it stale
        raise GuidepipeError(behind)
    usable = (stable / "best.pt").exists() and not force and best_loads(stable / "best.pt")
    taken = (
        ("best.pt", "last.pt") if cfg.train.resume else ("best.pt",)
    )  # what this run would continue or reuse
    changed = None if force else next(filter(None, (data_changed(cfg, stable / f) for f in taken)), None)
    if changed:
        print(f"note: {changed}; training it again.")
        force = True  # nothing of the old data is continued: not last.pt (train.resume), not a shorter run
    elif usable:  # best.pt is written when a training ends: there is nothing left to resume
        if cfg.train.resume:
            print(f"note: train.resume=true: the training in {stable} has finished; nothing to resume.")
        return _skip(cfg, tracker, stable)
    dataset = load_processed(cfg)
    if force:
        _discard_finished(stable)
    run_dir = _run_dir(cfg)
    run_dir.mkdir(parents=True, exist_ok=True)
    created = not stable.exists()
    stable.mkdir(parents=True, exist_ok=True)
    try:
        return _train(cfg, tracker, dataset, run_dir, stable, force)
    except BaseException:
        if created and stable.is_dir() and not any(stable.iterdir()):
            stable.rmdir()  # a failed first run leaves no empty checkpoint folder (a last.pt is kept for resume)
        raise


def _discard_finished(stable: Path) -> None:
    """A training afresh (train.force, or data changed) replaces the model: the old best.pt goes
    before the new epochs' last.pt are written beside it, so an interrupted run is not shown as
    the old model with the new run's history, and train.resume=true can continue it."""
    for name in ("best.pt", "summary.json"):  # best.pt first: its presence means "complete"
        (stable / name).unlink(missing_ok=True)


def _recordings_unchanged(cfg: DictConfig) -> None:
    """Recordings edited after their import are refused here as by preprocess (a model of the old
    import would be reused or trained without a word); ``collect`` imports them again."""
    from guidepipe.data import keys
    from guidepipe.data.raw import read_manifest
    from guidepipe.stages.preprocess import check_recordings_unchanged

    raw = keys.raw_dir(cfg)
    if cfg.collect.source == "import" and (raw / "manifest.json").is_file():
        check_recordings_unchanged(cfg, raw, read_manifest(raw))


def _train(cfg: DictConfig, tracker, dataset, run_dir: Path, stable: Path, force: bool) -> dict:
    resolved = OmegaConf.to_container(cfg, resolve=True)
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(resolved))
    tags = {
        "stage": "train", "model": agent_name(cfg), "repr": cfg.repr.name, "dataset": dataset.path.name,
        "dataset_hash": dataset.meta.get("config_hash", dataset.path.name.rsplit("-", 1)[-1]),
        "source_hash": dataset.meta.get("source", {}).get("content_hash", ""), "checkpoint_key": stable.name,
    }  # fmt: skip
    with tracker.run(f"train-{agent_name(cfg)}-{cfg.repr.name}", tags=tags):
        tracker.log_config(resolved)
        result = _fit(cfg, dataset, run_dir, stable, tracker, force)
        tracker.log_artifact(result.best_path, artifact_path="checkpoint")
        _finish(cfg, result, run_dir, stable, tracker)
    return {
        "best_val_acc": result.best_val_acc, "best_epoch": result.best_epoch, "epochs": result.epochs,
        "checkpoint": str(stable / "best.pt"), "run_dir": str(run_dir), "skipped": False,
    }  # fmt: skip


def training_threads(configured: int) -> int:
    """torch's thread count: ``train.threads``, else OMP_NUM_THREADS, else every core this process
    may use (guidepipe/cores.py). Fixed per run so results repeat."""
    return cores(configured)


def _fit(cfg, dataset, run_dir: Path, stable: Path, tracker, force: bool):
    import torch

    from guidepipe.algos.train_data import TrainData
    from guidepipe.algos.trainer import Trainer

    torch.set_num_threads(training_threads(int(cfg.train.threads)))
    meta = {
        "representation": dataset.meta.get("representation", {}),
        "config": learned_from(cfg),
        "dataset": {
            "path": relative_to_root(dataset.path, Path(cfg.paths.root)),
            "name": dataset.path.name,
            "rows": len(dataset.transitions),
            "source_hash": dataset.meta.get("source", {}).get("content_hash", ""),
        },  # fmt: skip
    }
    trainer = Trainer(TrainData.from_processed(dataset), cfg.model, cfg.train, cfg.collect_env.gamma, meta)
    shorter = None if force or (stable / "last.pt").exists() else shorter_run(cfg)
    if shorter is not None and data_changed(cfg, shorter):
        shorter = None  # a shorter run of the data before it changed is not continued
    if cfg.train.resume and shorter is not None:
        # No schedule depends on the epoch count, so E epochs and then more equal a fresh longer run.
        trainer.resume(shorter)
        print(f"train: resumed from {shorter} (the same run for {trainer.epoch} epochs)")
    elif cfg.train.resume and (stable / "last.pt").exists() and not force:
        trainer.resume(stable / "last.pt")
        print(f"train: resumed from {stable / 'last.pt'} after epoch {trainer.epoch}")
    elif cfg.train.resume and force:
        print("train: train.force=true trains afresh; train.resume=true is not applied")
    elif cfg.train.resume:
        print(f"train: nothing to resume in {stable}; starting afresh")
    if trainer.epoch:  # resumed: the run shows the whole curve, and where its first epochs came from
        resumed = shorter or stable / "last.pt"
        tracker.set_tags({"resumed_from": str(resumed), "resumed_after_epoch": str(trainer.epoch)})
        for metrics in trainer.history:
            tracker.log_metrics({k: v for k, v in metrics.items() if k != "epoch"}, step=metrics["epoch"])
    print(
        f"train {agent_name(cfg)} on {dataset.path.name}: {len(trainer.train_idx)} train / "
        f"{len(trainer.val_idx)} val rows, obs {list(trainer.obs_shape)} {trainer.obs_dtype}, "
        f"device {trainer.device}; checkpoints in {run_dir}"
    )
    with _Progress(cfg) as progress:

        def on_epoch(metrics: dict) -> None:
            tracker.log_metrics({k: v for k, v in metrics.items() if k != "epoch"}, step=metrics["epoch"])
            progress.epoch(metrics)

        return trainer.fit(run_dir, mirror_dir=stable, on_epoch=on_epoch, on_batch=progress.batch)


def _finish(cfg, result, run_dir: Path, stable: Path, tracker) -> None:
    import pandas as pd

    if result.history:
        tracker.log_table(pd.DataFrame(result.history), "history.json")
        pd.DataFrame(result.history).to_csv(run_dir / "history.csv", index=False)
    summary = {
        "best_val_acc": result.best_val_acc, "best_epoch": result.best_epoch, "epochs": result.epochs,
        "stopped_early": result.stopped_early, "run_dir": str(run_dir),
        "best_sha256": sha256(result.best_path),
    }  # fmt: skip
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    atomic_copy(run_dir / "summary.json", stable / "summary.json")
    atomic_copy(result.best_path, stable / "best.pt")  # last: best.pt's presence means "complete"
    tracker.log_metrics({"best_val_acc": result.best_val_acc, "best_epoch": result.best_epoch})
    print(
        f"train: best val accuracy {100 * result.best_val_acc:.1f}% at epoch {result.best_epoch} "
        f"of {result.epochs}{' (early stop)' if result.stopped_early else ''}; {stable / 'best.pt'}"
    )


class _Progress:
    """A rich progress bar over the epoch's batches plus one printed line per epoch."""

    def __init__(self, cfg: DictConfig) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        from guidepipe.progress import bars_shown

        self.total_epochs = int(cfg.train.epochs)
        self.console = Console(highlight=False, soft_wrap=True)
        self.enabled = bool(cfg.train.progress)
        columns = [TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn()]
        # Off in logs, pipes and parallel multirun jobs (guidepipe/progress.py).
        self.bar = Progress(
            *columns,
            console=self.console,
            transient=True,
            disable=not (self.enabled and bars_shown(self.console)),
        )
        self.task = self.bar.add_task("epoch 1", total=None)

    def __enter__(self) -> _Progress:
        self.bar.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.bar.__exit__(*exc)

    def batch(self, done: int, total: int) -> None:
        self.bar.update(self.task, completed=done, total=total)

    def epoch(self, m: dict) -> None:
        critic = f"  critic {m['critic_loss']:.4f}" if "critic_loss" in m else ""
        self.console.print(
            f"epoch {m['epoch']:>3}/{self.total_epochs}  loss {m['loss']:.4f}{critic}  "
            f"train {100 * m['train_acc']:.1f}%  val {100 * m['val_acc']:.1f}%  "
            f"w {m['mean_weight']:.3f}  filtered {100 * m['filtered_share']:.1f}%  "
            f"{m['updates_per_s']:.0f} upd/s  {m['epoch_seconds']:.1f} s"
        )
        self.bar.update(self.task, description=f"epoch {m['epoch'] + 1}", completed=0)
