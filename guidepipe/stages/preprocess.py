"""preprocess: raw dataset -> idle frames removed -> features in one representation -> split.

Reads ``data/raw/<collect.name>/`` (made by ``guidepipe collect`` with the same collect config),
drops the frames where both players are idle (guidepipe.data.idle), computes the representation
of every kept frame's state in chunks with the same function evaluation uses online, splits by
episode (seeded) and writes ``data/processed/<collect.name>-<repr.name>-<hash>/`` atomically. An
existing output built from the same raw content is reused; a changed config gives a new hash and
so a new folder.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from guidepipe import representations
from guidepipe.config import env_params
from guidepipe.data import keys
from guidepipe.data.idle import idle_mask, remove_idle
from guidepipe.data.importer import find_games, input_hash
from guidepipe.data.processed import read_processed, write_processed
from guidepipe.data.raw import RawDataset, maps_arrays, read_manifest, read_raw
from guidepipe.data.transitions import build_transitions
from guidepipe.errors import GuidepipeError
from guidepipe.progress import bars_shown
from guidepipe.representations.history import past_from_frames
from guidepipe.stages.collect import game_settings, older_simulator, raw_config, raw_sections, same_games
from guidepipe.tracking import Tracker

SUMMARY = "remove idle frames, build world/egocentric/pixel/lidar features, split -> data/processed/"
CHUNK = 4096  # states per representation call: bounds memory (pixel frames are 22 kB each)


def load_raw(cfg: DictConfig) -> RawDataset:
    """The raw dataset this config names, checked to come from this config's collect sections."""
    make = keys.command("collect", cfg, raw_sections(cfg))
    raw = read_raw(keys.raw_dir(cfg), missing_hint=f"Make it with `{make}`.")
    config, made = raw_config(cfg), raw.manifest.get("config", {})
    if not same_games(raw.manifest, config):  # (other settings of the same games: collect_env.gamma)
        if older_simulator(made, config):
            raise GuidepipeError(
                f"{raw.path} was played by an older simulator (version {made.get('simulator', 1)}); run "
                f"`{make}` first: it collects the same games again with this one."
            )
        change = keys.describe_changes(game_settings(made), game_settings(config))
        if not change:  # the config written is this one: its hash is what is wrong (another tool wrote it)
            raise GuidepipeError(
                f"{raw.path}/manifest.json: its config is this one, but its config_hash "
                f"({raw.manifest.get('config_hash')}) is not that config's ({keys.digest(config)}). A tool that "
                "writes raw datasets should write them with guidepipe.data.raw.write_raw and the hash of "
                'guidepipe.stages.collect.fingerprint (docs/reference.md, "Data files, for code that reads them").'
            )
        renamed = keys.command("collect", cfg, raw_sections(cfg), without=("collect.name",))
        raise GuidepipeError(
            f"{raw.path} was collected with a different config than this one ({change}). Use the config it "
            f"was made with, or collect this one under its own name: `{renamed} collect.name=<new name>` and pass "
            "the same collect.name to preprocess."
        )
    check_recordings_unchanged(cfg, raw.path, raw.manifest)
    return raw


def check_recordings_unchanged(cfg: DictConfig, raw_path: Path, manifest: dict) -> None:
    """An import is refused once its recorded files changed (when they are still there to compare)."""
    if cfg.collect.source != "import" or not manifest.get("input_hash"):
        return
    folder = keys.resolve_input(cfg, cfg.collect.path)
    if not folder.is_dir():
        return
    games = find_games(folder, int(cfg.collect.games))  # the games collect read
    if input_hash(folder, games) != manifest["input_hash"]:
        raise GuidepipeError(
            f"the recorded games in {folder} changed after {raw_path} was imported from them. Import them again "
            f"(delete {raw_path} and run `{keys.command('collect', cfg, raw_sections(cfg))}`), or "
            "import the new files under another collect.name to keep both."
        )


def obs_chunks(
    rep,
    frames: pd.DataFrame,
    maps: pd.DataFrame,
    progress: Progress | None = None,
    past: np.ndarray | None = None,
) -> Iterator[np.ndarray]:
    """The representation of every frame's state, ``CHUNK`` frames at a time, in frame order.

    ``past`` (N, history, 4) holds each frame's past positions when the representation has motion
    history (``repr.history > 0``); it comes from the recording before idle removal, as a live
    agent remembers every step it took.
    """
    episode, goal, obstacles, mask = maps_arrays(maps)
    row_of = pd.Series(np.arange(len(episode)), index=episode)
    rows = row_of.loc[frames["episode"].to_numpy()].to_numpy()
    robot = frames[["robot_x", "robot_y"]].to_numpy(np.float64)
    human = frames[["human_x", "human_y"]].to_numpy(np.float64)
    task = progress.add_task(f"features ({rep.name})", total=len(frames)) if progress else None
    for a in range(0, len(frames), CHUNK):
        s = slice(a, a + CHUNK)
        r = rows[s]
        state = representations.states_from_arrays(robot[s], human[s], goal[r], obstacles[r], mask[r])
        yield np.asarray(rep(state, None if past is None else past[s]), dtype=rep.dtype)
        if progress:
            progress.update(task, advance=len(r))


def reusable(target, raw: RawDataset, say: Callable[[str], None] = print) -> dict | None:
    """The meta of an existing output built from this raw content, else None. One that fails
    read_processed's checks (a truncated obs.npy, files changed since they were written) is named and
    built again: it is derived data. Features from before meta.json held their checksum pass those
    checks without it, as train reads them."""
    if not target.is_dir():
        return None
    try:
        meta = read_manifest(target, kind="processed", name="meta.json")
    except GuidepipeError:
        return None  # unreadable: rebuilt and replaced below
    if meta.get("source", {}).get("content_hash") != raw.content_hash:
        return None
    try:
        read_processed(target)
    except GuidepipeError as err:
        say(f"note: {_without_advice(str(err))} Building it again.")
        return None
    return meta


def _without_advice(message: str) -> str:
    """A processed-data refusal without its "delete ... and run preprocess again", which this does."""
    advice = r"[;.]?\s*(The file is corrupted or another tool wrote it; )?[Dd]elete (\S+|the folder|the dataset folder) and run preprocess again\.?"
    return re.sub(advice, ".", message)


def check_options(cfg: DictConfig) -> None:
    p = cfg.preprocess
    if not 0.0 <= float(p.val_fraction) < 1.0:
        raise GuidepipeError(f"preprocess.val_fraction={p.val_fraction} must be in [0, 1) (e.g. 0.2).")


def check_obstacle_slots(rep, raw: RawDataset) -> None:
    """World and egocentric features hold ``repr.max_obstacles`` obstacles; name the maps with more."""
    if "max_obstacles" not in rep.uses:
        return
    slots = int(rep.options.max_obstacles)
    counts = raw.maps["n_obstacles"].to_numpy()
    over = raw.maps.loc[counts > slots, "episode"].to_numpy()
    if len(over):
        shown = ", ".join(str(int(e)) for e in over[:10]) + (
            f" and {len(over) - 10} more" if len(over) > 10 else ""
        )
        raise GuidepipeError(
            f"{raw.path}: {len(over)} of {len(counts)} maps hold more obstacles than repr.max_obstacles={slots} "
            f"(up to {int(counts.max())}; episode(s) {shown}), and {rep.name} features have a slot per obstacle, "
            f"so one would be hidden from the agent. Set repr.max_obstacles={int(counts.max())} (or more) and run "
            "guidepipe preprocess again."
        )


def data_human(cfg: DictConfig):
    """The human whose rules the features simulate (the pull flags' follow run): the collected
    games' for scripted data; the schema's for recorded games, which have no human model (their
    address holds collect_human at its defaults, guidepipe.data.keys.sections)."""
    from guidepipe.config import HumanConfig

    return OmegaConf.structured(HumanConfig) if cfg.collect.source == "import" else cfg.collect_human


def build(cfg: DictConfig, raw: RawDataset, target, console: Console) -> dict:
    params = env_params(cfg.collect_env, data_human(cfg))
    rep = representations.build(cfg.repr, params)
    check_obstacle_slots(rep, raw)
    frames = raw.frames.sort_values(["episode", "t"], kind="stable").reset_index(drop=True)
    frames["_row"] = np.arange(len(frames))
    # before removal (the episodes' terminal frames would survive it); also catches zero frames
    if idle_mask(frames).all():
        raise GuidepipeError(
            f"{raw.path}: both players STAY in all {len(frames)} frames, so no frame shows a move to learn "
            "from. Collect or import games in which the players move, under a new collect.name."
        )
    kept, removed = remove_idle(frames) if cfg.preprocess.remove_idle else (frames, 0)
    kept_rows = kept.pop("_row").to_numpy()
    past = None
    if rep.options.history:
        past = past_from_frames(
            frames["episode"].to_numpy(),
            frames[["robot_x", "robot_y"]].to_numpy(np.float64),
            frames[["human_x", "human_y"]].to_numpy(np.float64),
            rep.options.history,
        )[kept_rows]
    table = build_transitions(
        kept, float(cfg.collect_env.gamma), float(cfg.preprocess.val_fraction), int(cfg.preprocess.seed)
    )
    episodes = int(table["episode"].nunique())
    if episodes < 2:  # train needs an episode on each side of the split
        raise GuidepipeError(
            f"{raw.path} holds {episodes} episode with frames left after removing idle ones; the split by "
            "episode needs at least 2 (one for training, one for validation). "
            + (
                "Add recorded games to collect.path (or raise collect.games if it limits the import) and "
                "import them under a new collect.name."
                if cfg.collect.source == "import"
                else "Collect more games (collect.games) under a new collect.name."
            )
        )
    sections = keys.sections(cfg, keys.PROCESSED_SECTIONS)
    meta = {
        "config": sections,
        "config_hash": keys.digest(sections),
        "representation": rep.meta(),
        "source": {"name": cfg.collect.name, "path": str(raw.path), "content_hash": raw.content_hash},
        "gamma": float(cfg.collect_env.gamma),
        "frames_total": len(frames),
        "frames_removed": removed,
        "episodes": int(table["episode"].nunique()),
        "episodes_val": int(table.loc[table["split"] == "val", "episode"].nunique()),
        "rows_train": int((table["split"] == "train").sum()),
        "rows_val": int((table["split"] == "val").sum()),
    }
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, console=console, transient=True, disable=not bars_shown(console)) as progress:
        chunks = obs_chunks(rep, kept, raw.maps, progress, past)
        shape, dtype = tuple(rep.shape), np.dtype(rep.dtype).name
        # features another run of this config wrote meanwhile are kept (a reader may have them open)
        return write_processed(
            target,
            chunks,
            shape,
            dtype,
            table,
            meta,
            keep_existing=lambda found: reusable(found, raw, say=lambda _note: None) is not None,
        )


def run(cfg: DictConfig, tracker: Tracker) -> dict:
    check_options(cfg)
    console = Console(soft_wrap=True)
    raw = load_raw(cfg)
    target = keys.processed_dir(cfg)
    found = reusable(target, raw)
    if found is not None:
        console.print(f"preprocess: {target} is up to date; nothing to do.")
        return {
            "path": str(target),
            "reused": True,
            "frames_removed": found["frames_removed"],
            "rows": found["rows"],
        }
    start = time.perf_counter()
    tags = {
        "stage": "preprocess",
        "repr": cfg.repr.name,
        **keys.dataset_tags(cfg),
        "source_hash": raw.content_hash,
    }
    with tracker.run(f"preprocess-{cfg.collect.name}-{cfg.repr.name}", tags=tags):
        tracker.log_config(OmegaConf.to_container(cfg, resolve=True))
        meta = build(cfg, raw, target, console)
        seconds = time.perf_counter() - start
        metrics = {
            k: meta[k]
            for k in ("frames_total", "frames_removed", "rows", "rows_train", "rows_val", "episodes")
        }
        tracker.log_metrics({**metrics, "seconds": seconds})
    share = meta["frames_removed"] / max(meta["frames_total"], 1)
    console.print(
        f"preprocess {cfg.repr.name}: {meta['frames_total']} frames, removed {meta['frames_removed']} idle "
        f"({share:.1%}), kept {meta['rows']} ({meta['rows_train']} train / {meta['rows_val']} val rows, "
        f"{meta['episodes_val']} of {meta['episodes']} episodes in val); features {tuple(meta['obs_shape'])} "
        f"{meta['obs_dtype']} -> {target} in {seconds:.1f} s"
    )
    return {
        "path": str(target),
        "reused": False,
        "frames_removed": meta["frames_removed"],
        "rows": meta["rows"],
        "seconds": seconds,
    }
