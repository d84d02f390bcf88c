"""Where train leaves a model, and whether what is there can be reused.

A model's folder ``outputs/checkpoints/<agent>-<repr>-<hash>/`` is addressed by the sections it
learned from (``checkpoint_key``); its best.pt is reused when it loads, is the file its training wrote
(``summary.json`` keeps its sha256) and was trained on the raw data there is now (``data_changed``).
"""

from __future__ import annotations

import json
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from guidepipe.files import sha256
from guidepipe.stages.variants import with_model

TRAIN_SECTIONS = ("collect", "collect_env", "collect_human", "repr", "preprocess", "model", "train")
# Keys that change how a run is carried out, not what it learns.
NOT_HASHED_TRAIN = ("resume", "force", "progress", "device", "threads")
BC_MODEL_KEYS = ("name", "hidden", "filter")  # BC has no critic: its width and filter options do not matter
BINARY_UNREAD = ("beta", "w_max", "normalize_advantage")


def checkpoint_key(cfg: DictConfig) -> str:
    """``afbc-w256-lidar-<hash>`` or ``bc-lidar-<hash>`` for this config."""
    from guidepipe.data.keys import digest, sections
    from guidepipe.representations.base import SCHEMA_VERSION
    from guidepipe.stages.collect import raw_config

    parts = sections(unread_held(cfg), TRAIN_SECTIONS)
    parts["train"] = {k: v for k, v in parts["train"].items() if k not in NOT_HASHED_TRAIN}
    # a model of data or features made by older code is not reused; the simulator's version where the
    # raw data has one (scripted games, not recordings)
    parts["versions"] = {"features_schema": SCHEMA_VERSION}
    parts["versions"].update({k: v for k, v in raw_config(cfg).items() if k == "simulator"})
    if cfg.model.filter == "none":
        parts["model"] = {k: v for k, v in parts["model"].items() if k in BC_MODEL_KEYS}
        return f"bc-{cfg.repr.name}-{digest(parts)}"
    return f"{cfg.model.name}-w{cfg.model.critic_width}-{cfg.repr.name}-{digest(parts)}"


def unread_held(cfg: DictConfig) -> DictConfig:
    """``cfg`` with the settings its training does not read at the schema's defaults, so they address
    nothing and the model records what it learned with (a sweep over ``model.beta`` with the binary
    filter trained one model three times, and one address held files of other bytes)."""
    import copy

    from omegaconf import open_dict

    from guidepipe.data.keys import schema_defaults

    binary, mirrored = cfg.model.filter == "binary", cfg.repr.name == "lidar"
    if not binary and mirrored:  # the default models read everything: no copy (called per address)
        return cfg
    held = copy.deepcopy(cfg)
    with open_dict(held):
        if binary:  # 1[A > 0]: no temperature, no cap, and scaling keeps the sign
            defaults = schema_defaults("model")
            for key in BINARY_UNREAD:
                held.model[key] = defaults[key]
        if not mirrored:  # only lidar features have mirrors (representations.symmetry)
            held.train.augment = schema_defaults("train")["augment"]
    return held


def checkpoint_dir(cfg: DictConfig) -> Path:
    return Path(cfg.paths.root) / cfg.paths.outputs / "checkpoints" / checkpoint_key(cfg)


def checkpoint_for_agent(cfg: DictConfig, name: str) -> Path:
    """Where ``train`` leaves the best checkpoint of agent ``name`` (bc, afbc-256) for this config."""
    return checkpoint_dir(with_model(cfg, name)) / "best.pt"


def shorter_run(cfg: DictConfig) -> Path | None:
    """The last.pt of this exact run trained for fewer epochs (the most there are), if any: what
    train.resume=true with more train.epochs continues from."""
    from omegaconf import open_dict

    shorter = cfg.copy()
    for epochs in range(int(cfg.train.epochs) - 1, 0, -1):
        with open_dict(shorter):
            shorter.train.epochs = epochs
        last = checkpoint_dir(shorter) / "last.pt"
        if last.exists():
            return last
    return None


def data_changed(cfg: DictConfig, checkpoint: Path) -> str | None:
    """Why ``checkpoint`` was trained on other data than the config's processed dataset holds now, or None.

    The checkpoint's address hashes the config only; an import whose recordings changed is collected
    and preprocessed again under the same names, so the raw content hash it was trained on decides.
    A checkpoint that predates the record (no hash) is taken as it is."""
    from guidepipe.algos.checkpoint import load_checkpoint
    from guidepipe.data.keys import processed_dir
    from guidepipe.errors import GuidepipeError

    try:
        trained_on = (
            load_checkpoint(checkpoint).get("dataset", {}).get("source_hash") if checkpoint.exists() else None
        )
    except GuidepipeError:
        return None  # unreadable: _loads replaces it, resume refuses it
    meta_path = processed_dir(cfg) / "meta.json"
    if not trained_on or not meta_path.is_file():
        return None  # no record, or no data to train on (load_processed says so)
    # the raw data's own record first: after a new import, the features say so only once preprocessed
    now = _raw_content_hash(cfg) or json.loads(meta_path.read_text()).get("source", {}).get("content_hash")
    if now is None or now == trained_on:
        return None
    return (
        f"{checkpoint} was trained on {meta_path.parent.name} when its raw data had content hash {trained_on}; "
        f"the raw data now has {now} (collected again)"
    )


def features_behind_raw(cfg: DictConfig) -> str | None:
    """Why the config's processed features are older than its raw data (collected or imported again
    since they were made), with the command that makes them again; None if they are not."""
    from guidepipe.data import keys

    meta_path = keys.processed_dir(cfg) / "meta.json"
    raw_now = _raw_content_hash(cfg)
    try:
        made_from = json.loads(meta_path.read_text()).get("source", {}).get("content_hash")
    except (OSError, ValueError, AttributeError):
        return None  # none or unreadable: load_processed says so
    if raw_now is None or made_from is None or raw_now == made_from:
        return None
    return (
        f"{meta_path.parent} was made from raw data with content hash {made_from}, but "
        f"{keys.raw_dir(cfg)} now holds other games (content hash {raw_now}: collected or imported again "
        f"since). Make the features again with `{keys.command('preprocess', cfg, keys.PROCESSED_SECTIONS)}`, "
        "then train."
    )


def _raw_content_hash(cfg: DictConfig) -> str | None:
    """The content hash in the manifest of the raw data ``cfg`` names, when that manifest stands for
    this config's games (another config's data under the same name says nothing of this one's)."""
    from guidepipe.data.keys import raw_dir
    from guidepipe.stages.collect import raw_config, same_games

    path = raw_dir(cfg) / "manifest.json"
    try:
        manifest = json.loads(path.read_text())
    except (OSError, ValueError):
        return None  # none, or unreadable: collect and preprocess say so
    if not isinstance(manifest, dict) or not same_games(manifest, raw_config(cfg)):
        return None
    return manifest.get("content_hash")


def best_loads(best: Path) -> bool:
    """Whether ``best`` reads back as a checkpoint; if not (truncated, corrupted, foreign or of an
    older format version) a note says it is being replaced and the model is trained again. One of a
    newer version is refused and left alone: a newer guidepipe sharing this root still reads it.

    Reading a best.pt is cheap (its weights only; the optimizer state is in last.pt)."""
    from guidepipe.algos.checkpoint import VERSION, CheckpointVersionError, load_checkpoint
    from guidepipe.errors import GuidepipeError

    try:
        load_checkpoint(best)
        written = _written_sha256(best.parent / "summary.json")
        if written is not None and written != sha256(best):  # none: a training from before the record
            print(
                f"note: {best} is not the checkpoint its training wrote (changed since); training again to replace it."
            )
            return False
    except GuidepipeError as err:
        version = err.version if isinstance(err, CheckpointVersionError) else None
        if isinstance(version, int) and version > VERSION:  # not ours to overwrite
            raise GuidepipeError(
                f"{best} was written by a newer guidepipe (checkpoint version {version}; this one "
                f"reads version {VERSION}), so it is left as it is. Upgrade guidepipe to use it, or train "
                "under another paths.root."
            ) from None
        cause = err.__cause__
        if cause is not None:  # torch's own error for a truncated or corrupted file: its first sentence
            reason = " ".join(f"{type(cause).__name__}: {str(cause).split('. ')[0]}".split()).rstrip(".")
            print(f"note: {best} cannot be loaded ({reason}); training again to replace it.")
        else:  # not a guidepipe checkpoint, or an older version: the loader's own words
            print(f"note: {str(err).split(';')[0].rstrip('.')}; training again to replace it.")
        return False
    return True


def _written_sha256(summary: Path) -> str | None:
    """The sha256 of the best.pt a training wrote beside this summary.json, if it recorded one."""
    try:
        return json.loads(summary.read_text()).get("best_sha256")
    except (OSError, ValueError, AttributeError):
        return None


def learned_from(cfg: DictConfig) -> dict:
    """The config a checkpoint keeps: the sections its key hashes, without the keys of how the run was
    carried out, so the same training gives the same best.pt however it was launched (`all` or `train`,
    with or without tracking, resumed or not); the run dir's config.yaml keeps the whole command. An
    import's folder is kept as its address spells it (without paths, whose root is the checkout's)."""
    from guidepipe.data.keys import canonical_input, import_held

    kept = {s: OmegaConf.to_container(cfg[s], resolve=True) for s in TRAIN_SECTIONS}
    kept["train"] = {k: v for k, v in kept["train"].items() if k not in NOT_HASHED_TRAIN}
    if kept["collect"].get("source") == "import":
        kept["collect"]["path"] = canonical_input(cfg, kept["collect"]["path"])
        # as the address holds them: collect.seed=5 and 0 are one model, one best.pt's bytes
        kept["collect"], kept["collect_env"] = import_held(kept["collect"], kept["collect_env"])
    return kept


def relative_to_root(path: Path, root: Path) -> str:
    """``path`` from the root when it lies under it, so checkouts in other folders write the same bytes."""
    try:
        return str(path.resolve().relative_to(root.resolve()))
    except ValueError:
        return str(path)
