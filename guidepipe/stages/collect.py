"""collect: play scripted two-player games, or import recorded ones, into ``data/raw/<collect.name>/``.

``collect.source=scripted`` plays ``collect.games`` games on ``collect_env`` maps, all in one batch:
the scripted guide (guidepipe.agents.scripted) against the human model; on the guide's reaction
pauses the human is forced to STAY too (its follow memory is frozen for that frame). Maps, the
guide's draws and the human's noise all come from ``collect.seed``: the same seed gives
byte-identical files. ``collect.source=import`` reads ``collect.path`` (guidepipe.data.importer).

Reuse: the manifest records a hash of the config sections that made the data (for scripted games
with the simulator's version; for imports also of the input files). If ``data/raw/<name>/`` exists
with the same hash the stage does nothing; scripted data of the same settings played by an older
simulator is collected again with a note; any other difference stops with an error listing it,
rather than overwrite data that other processed datasets were built from or silently reuse stale
data. A dataset of the same hash from another source (a tool's live games written with this config's
hash, as docs/reference.md describes) is refused too: the hash does not say who wrote the frames.
Pick another ``collect.name`` or delete the folder. The check is made again when the data is
written, for a dataset another run (a job of the same parallel sweep) wrote there meanwhile.
"""

from __future__ import annotations

import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf
from rich.console import Console
from rich.progress import Progress

from guidepipe.config import env_params, no_map_error
from guidepipe.data import keys, schema
from guidepipe.data.importer import find_games, import_recordings, input_hash
from guidepipe.data.raw import content_hash, read_manifest, write_raw
from guidepipe.env.core import reset, step_with_human
from guidepipe.env.human import human_policy
from guidepipe.env.maps import Maps, NoSolvableMapError, sample_maps, sample_mixed_maps
from guidepipe.env.params import SIMULATOR_VERSION, STAY, EnvParams
from guidepipe.errors import GuidepipeError
from guidepipe.progress import step_progress
from guidepipe.tracking import Tracker

SUMMARY = "play two-player games (scripted guide vs human model) or import recorded ones -> data/raw/<name>/"
SOURCES = ("scripted", "import")
HUMAN_STREAM = 1  # the human's noise: its own stream of collect.seed, apart from maps and guide


def raw_sections(cfg: DictConfig) -> tuple[str, ...]:
    """Config sections the raw data depends on (the human model plays no part in an import)."""
    return ("collect", "collect_env") if cfg.collect.source == "import" else keys.RAW_SECTIONS


def make_guide(params: EnvParams, skills: list[dict], seed: int):
    from guidepipe.agents.scripted import ScriptedGuide

    return ScriptedGuide(params, skills, seed)


def _record(before, robot_action, reward, terminated, truncated, info, skill) -> dict[str, np.ndarray]:
    live = ~before.done
    cols = {
        "episode": np.arange(before.batch_size), "t": before.t,
        "robot_x": before.robot[:, 0], "robot_y": before.robot[:, 1],
        "human_x": before.human[:, 0], "human_y": before.human[:, 1],
        "robot_action": robot_action, "human_action": info["human_action"],
        "robot_bumped": info["robot_bumped"], "human_collision": info["human_collision"],
        "success": info["success"], "dragged": info["dragged"], "reward": reward,
        "terminal": terminated, "truncated": truncated, "skill": skill,
    }  # fmt: skip
    return {k: np.asarray(v)[live] for k, v in cols.items()}


def play(params: EnvParams, maps: Maps, guide, seed: int, progress: Progress | None = None) -> pd.DataFrame:
    """Frames of every game of ``maps`` played as one batch, sorted by (episode, t)."""
    state = reset(maps.start, maps.goal, maps.obstacles, maps.obstacle_mask)
    guide.reset(state)
    skill = np.asarray(getattr(guide, "skill_index", np.full(len(maps), -1)))
    rng = np.random.default_rng([seed, HUMAN_STREAM])
    task = progress.add_task("playing", total=params.max_steps) if progress else None
    records = []
    for _ in range(params.max_steps):
        if state.done.all():
            break
        robot_action = np.asarray(guide.act(state))
        pausing = np.asarray(getattr(guide, "pausing", np.zeros(len(maps), dtype=bool)))
        human_action, follow_left, follow_action = human_policy(params, state, rng)
        frozen = state.done | pausing
        state = replace(
            state,
            follow_left=np.where(frozen, state.follow_left, follow_left),
            follow_action=np.where(frozen, state.follow_action, follow_action),
        )
        human_action = np.where(pausing, STAY, human_action)
        after, reward, term, trunc, info = step_with_human(params, state, robot_action, human_action)
        records.append(_record(state, robot_action, reward, term, trunc, info, skill))
        state = after
        if progress:
            progress.update(
                task, advance=1, description=f"playing ({int(state.done.sum())}/{len(maps)} games over)"
            )
    frames = pd.DataFrame({k: np.concatenate([r[k] for r in records]) for k in records[0]})
    order = np.lexsort((frames["t"].to_numpy(), frames["episode"].to_numpy()))
    return frames.iloc[order].reset_index(drop=True)


def _sample_maps(params: EnvParams, c: DictConfig) -> Maps:
    """The games' maps; settings that admit no map are refused naming the keys to change."""
    try:
        if c.obstacle_counts:
            return sample_mixed_maps(params, int(c.games), int(c.seed), [int(k) for k in c.obstacle_counts])
        return sample_maps(params, int(c.games), int(c.seed))
    except NoSolvableMapError as err:
        counts_key = "collect.obstacle_counts" if c.obstacle_counts else "collect_env.n_obstacles"
        raise no_map_error("collect_env", counts_key, err) from err


def collect_scripted(cfg: DictConfig, console: Console) -> tuple[pd.DataFrame, pd.DataFrame, dict]:
    c = cfg.collect
    # Recorded games run up to 1,140 frames (median 220): collection has its own step limit.
    params = replace(env_params(cfg.collect_env, cfg.collect_human), max_steps=int(c.max_steps))
    if c.games < 1:
        raise GuidepipeError(f"collect.games={c.games}: the scripted source needs at least one game.")
    if not c.skills:
        raise GuidepipeError("collect.skills is empty: the scripted guide needs at least one skill level.")
    maps = _sample_maps(params, c)
    guide = make_guide(params, OmegaConf.to_container(c.skills, resolve=True), int(c.seed))
    with step_progress(console) as progress:
        frames = play(params, maps, guide, int(c.seed), progress)
    maps_df = schema.maps_frame(np.arange(len(maps)), maps.goal, maps.obstacles, maps.obstacle_mask)
    return frames, maps_df, {"rules": rules(params)}


def rules(params: EnvParams) -> dict:
    """The simulator's parameters the games were played with, as the manifest's ``rules``: the step
    limit is collect.max_steps (not collect_env.max_steps), the taut margin resolved."""
    out = asdict(params)
    out["human"]["taut_margin"] = params.taut_margin
    return out


def raw_config(cfg: DictConfig) -> dict:
    """The config sections raw data is made from, and for scripted games the simulator's version
    (they are played by its rules; an import only reads files)."""
    config = keys.sections(cfg, raw_sections(cfg))
    if cfg.collect.source != "import":
        config["simulator"] = SIMULATOR_VERSION
    return config


# What an import reads of its config: the folder, the count, and the geometry and rewards its checks and
# reward column use; the rest of collect/collect_env (seed, obstacle sizes, step limits) is the scripted games'.
IMPORT_READS = {
    "collect": ("source", "name", "path", "games"),
    "collect_env": ("width", "height", "radius", "step_size", "leash", "goal_radius", "rewards"),
}


def game_settings(config: dict) -> dict:
    """The part of a raw config that decides the games written. The discount (collect_env.gamma) is
    applied by preprocess, and scripted games end at collect.max_steps, not collect_env.max_steps, so
    data collected with other values of those is the same data: preprocess and train take their own
    values without a new collection."""
    if (config.get("collect") or {}).get("source") == "import":
        return {
            s: {k: v for k, v in (config.get(s) or {}).items() if k in keys}
            for s, keys in IMPORT_READS.items()
        }
    env = {k: v for k, v in (config.get("collect_env") or {}).items() if k not in ("gamma", "max_steps")}
    return {**config, "collect_env": env}


def same_games(manifest: dict, config: dict) -> bool:
    """Whether a raw dataset's manifest stands for the games ``config`` (a ``raw_config``) makes: its
    hash is this config's, or its own config's and that config makes the same games."""
    stored, made = manifest.get("config_hash"), manifest.get("config", {})
    return stored == keys.digest(config) or (
        stored == keys.digest(made) and game_settings(made) == game_settings(config)
    )


def older_simulator(made: dict, wanted: dict) -> bool:
    """Whether raw data of config ``made`` is ``wanted``'s settings played by an older simulator (data
    without the key predates it: version 1). A newer one's data is not ours to overwrite."""
    if "simulator" not in wanted:  # an import
        return False
    same_settings = {**made, "simulator": None} == {**wanted, "simulator": None}
    return same_settings and made.get("simulator", 1) < wanted["simulator"]


def fingerprint(cfg: DictConfig) -> dict:
    """What the raw data depends on: ``raw_config``, plus the input files' hash for an import."""
    config = raw_config(cfg)
    out = {"config": config, "config_hash": keys.digest(config)}
    if cfg.collect.source == "import":
        folder = keys.resolve_input(cfg, cfg.collect.path)
        out["input_hash"] = input_hash(folder, find_games(folder, int(cfg.collect.games)))
    return out


def existing(cfg: DictConfig, target, fp: dict) -> dict | None:
    """The manifest of a reusable dataset at ``target``; None if there is none; raises if it differs."""
    if not target.is_dir():
        return None
    manifest = read_manifest(target)
    made = manifest.get("config", {})
    same = same_games(manifest, fp["config"]) and manifest.get("input_hash") == fp.get("input_hash")
    if manifest.get("source") != cfg.collect.source and (same or older_simulator(made, fp["config"])):
        raise _other_source(cfg, target, manifest.get("source"))
    if same and _files_as_written(target, manifest):
        return manifest
    if same:  # games this config makes again; what was there is kept, as another tool may have written it
        kept = _set_aside(target, "changed")
        print(
            f"note: {target}'s parquet files are missing or do not match the content hash in its manifest "
            f"(changed after writing); collecting it again. The changed data is kept at {kept} (delete it "
            "when it is not needed)."
        )
        return None
    if older_simulator(made, fp["config"]):  # derived data, made again (as train does with old checkpoints)
        kept = _set_aside(target, f"simulator-{made.get('simulator', 1)}")
        print(
            f"note: {target} was played by an older simulator (version {made.get('simulator', 1)}); collecting it "
            f"again. The old data is kept at {kept} (another tool may have written it; delete it when it is "
            "not needed)."
        )
        return None
    change = (
        keys.describe_changes(game_settings(made), game_settings(fp["config"])) or "the input files changed"
    )
    raise GuidepipeError(
        f"{target} already holds a dataset made with a different config ({change}). It is kept, not "
        f"overwritten: run with collect.name={cfg.collect.name}-{_suffix(fp)} to keep both, or delete "
        f"{target} to replace it."
    )


def _other_source(cfg: DictConfig, target: Path, source) -> GuidepipeError:
    """The refusal of a dataset of this config's hash that another source made: a tool writing live
    games with this config's hash (docs/reference.md's recipe) makes the hash say nothing of the source."""
    held = f"{source!r} data" if source else "data whose manifest names no source"
    return GuidepipeError(
        f"{target} holds {held}, not games of collect.source={cfg.collect.source}, though its manifest has this "
        "config's hash (another tool wrote it under this config, as docs/reference.md's \"Data files\" describes). "
        f"It is neither reused nor overwritten; preprocess and train read it as it is. To {_verb(cfg)} under this "
        f"config, run with another name (collect.name={cfg.collect.name}-{cfg.collect.source}) and pass it to "
        f"preprocess, or delete {target} to replace it."
    )


def _verb(cfg: DictConfig) -> str:
    return "import the recordings" if cfg.collect.source == "import" else "collect scripted games"


def _keep_if_same(cfg: DictConfig, fp: dict, found: dict):
    """``write_raw``'s decision on a dataset that another run (a parallel sweep's job) wrote at the
    target while this one collected: kept if it is these games (its manifest put in ``found``),
    refused as a sequential run refuses it if it is not."""

    def keep(target: Path) -> bool:
        manifest = existing(cfg, target, fp)
        if manifest is not None:
            found["manifest"] = manifest
        return manifest is not None

    return keep


def _files_as_written(target: Path, manifest: dict) -> bool:
    try:
        return content_hash(target) == manifest.get("content_hash")
    except OSError:  # a parquet file is gone
        return False


def _set_aside(target: Path, label: str) -> Path:
    """Rename ``target`` to the first free ``<name>.<label>[-N]`` beside it (a name collect.name takes)."""
    for n in range(1, 1000):
        kept = target.with_name(f"{target.name}.{label}" + (f"-{n}" if n > 1 else ""))
        if not kept.exists():
            target.rename(kept)
            return kept
    raise GuidepipeError(f"{target}: no free name to keep the old data under; delete {target}.* copies.")


def _suffix(fp: dict) -> str:
    """A name suffix for these settings and input files (the config hash alone repeats when only the
    recordings changed)."""
    return keys.digest([fp["config_hash"], fp.get("input_hash")], 6)


def print_summary(console: Console, manifest: dict, seconds: float) -> None:
    n = manifest["counts"]
    share = n["idle_frames"] / max(n["frames"], 1)
    console.print(
        f"collect {manifest['source']}: {n['episodes']} games, {n['frames']} frames in {seconds:.1f} s; "
        f"goal {n['success']}, human collision {n['human_collision']}, timeout {n['timeout']}; "
        f"idle frames (both STAY) {n['idle_frames']} ({share:.1%}); robot bumps {n['robot_bumps']}, dragged {n['dragged']}"
    )
    imp = manifest.get("import")
    if imp:
        console.print(
            f"  human label vs motion disagreements: {imp['human_label_motion_disagreements']} "
            f"(label 'none' with motion: {imp['human_stay_label_with_motion']}, move label without motion: "
            f"{imp['human_move_label_without_motion']}, of them collision frames: {imp['human_collision_frames']}); "
            f"guide label vs motion: {imp['robot_label_motion_disagreements']}; both labels 'none': {imp['both_labels_none']}"
        )
        if imp.get("skipped_files"):
            shown = ", ".join(imp["skipped_files"][:5]) + (", ..." if len(imp["skipped_files"]) > 5 else "")
            console.print(
                f"  note: {len(imp['skipped_files'])} file(s) named like recordings were skipped ({shown}): only "
                "game_data_NN.csv and map_data_NN.csv are read; rename a game and its map to import it"
            )
        if imp.get("human_codes") == "plain":  # the shared recordings swap the human's codes 2 and 3
            console.print(
                f"  note: the human's codes 2 and 3 read as the guide's (up, down), not swapped as in the shared "
                f"recordings: {imp['human_vertical_moves_plain_codes']} of its vertical moves agree with that reading, "
                f"{imp['human_vertical_moves_swapped_codes']} with the swapped one; the collision frames' actions use it"
            )


def run(cfg: DictConfig, tracker: Tracker) -> dict:
    source = cfg.collect.source
    if source not in SOURCES:
        raise GuidepipeError(
            f"collect.source={source} is not one of {', '.join(SOURCES)} (e.g. collect=import)."
        )
    console = Console(soft_wrap=True)
    target = keys.raw_dir(cfg)
    fp = fingerprint(cfg)
    found = existing(cfg, target, fp)
    if found is not None:
        console.print(f"collect: {target} is up to date (config hash {found['config_hash']}); nothing to do.")
        return {"path": str(target), "reused": True, "counts": found.get("counts", {})}
    start = time.perf_counter()
    tags = {
        "stage": "collect",
        "source": source,
        "dataset": cfg.collect.name,
        "dataset_hash": fp["config_hash"],
    }
    with tracker.run(f"collect-{cfg.collect.name}", tags=tags):
        tracker.log_config(OmegaConf.to_container(cfg, resolve=True))
        if "simulator" in fp["config"]:
            tracker.log_params({"simulator": fp["config"]["simulator"]})
        if source == "import":
            params = env_params(cfg.collect_env, cfg.collect_human)
            folder = keys.resolve_input(cfg, cfg.collect.path)
            frames, maps, extra = import_recordings(folder, params, limit=int(cfg.collect.games))
            extra = {"import": {k: v for k, v in extra.items() if k != "input_hash"}}
        else:
            frames, maps, extra = collect_scripted(cfg, console)
        manifest = {
            "source": source, "name": cfg.collect.name, "seed": int(cfg.collect.seed),
            "config": fp["config"], "config_hash": fp["config_hash"], "input_hash": fp.get("input_hash"), **extra,
        }  # fmt: skip
        written_meanwhile = {}
        manifest = write_raw(target, frames, maps, manifest, _keep_if_same(cfg, fp, written_meanwhile))
        seconds = time.perf_counter() - start
        tracker.log_metrics({**manifest["counts"], "seconds": seconds})
    if written_meanwhile:
        found = written_meanwhile["manifest"]
        console.print(
            f"collect: {target} was written by another run of the same config meanwhile and is up to date "
            f"(config hash {found['config_hash']}); it is kept."
        )
        return {"path": str(target), "reused": True, "counts": found.get("counts", {})}
    print_summary(console, manifest, seconds)
    return {"path": str(target), "reused": False, "counts": manifest["counts"], "seconds": seconds}
