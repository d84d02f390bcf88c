"""Write and read raw datasets ``data/raw/<name>/`` (frames.parquet, maps.parquet, manifest.json).

The manifest holds the schema version, the source (``scripted`` or ``import``), the resolved config
sections that made the data and their hash, the seed, counts, and a content hash of the two
parquet files. It has no timestamps, so the same config and seed give byte-identical files.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from guidepipe.data import schema
from guidepipe.data.atomic import atomic_dir
from guidepipe.env.params import STAY
from guidepipe.errors import GuidepipeError

FILES = ("frames.parquet", "maps.parquet")


@dataclass(frozen=True)
class RawDataset:
    path: Path
    frames: pd.DataFrame
    maps: pd.DataFrame
    manifest: dict

    @property
    def content_hash(self) -> str:
        return self.manifest["content_hash"]


def content_hash(directory: Path, files: tuple[str, ...] = FILES) -> str:
    """sha256 over the named files' bytes, in order."""
    h = hashlib.sha256()
    for name in files:
        h.update(name.encode())
        with open(directory / name, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
    return h.hexdigest()


def counts(frames: pd.DataFrame) -> dict[str, int]:
    """Episode outcomes and frame counts, as stored in the manifest and printed by ``collect``. Each game
    has one outcome (schema.check_frames wants an end flag on its last frame), so there is no count of
    unfinished games: older manifests' "unfinished", always 0, is read by nothing."""
    last = frames.groupby("episode", sort=True).tail(1)
    idle = (frames["robot_action"] == STAY) & (frames["human_action"] == STAY)
    return {
        "episodes": int(frames["episode"].nunique()),
        "frames": len(frames),
        "success": int(last["success"].sum()),
        "human_collision": int(last["human_collision"].sum()),
        "timeout": int(last["truncated"].sum()),
        "idle_frames": int(idle.sum()),
        "robot_bumps": int(frames["robot_bumped"].sum()),
        "dragged": int(frames["dragged"].sum()),
    }


def recorded_env(manifest: dict) -> dict:
    """The manifest's collect_env section (the rules the data's hash says it was made by); {} if absent."""
    config = manifest.get("config")
    env = config.get("collect_env") if isinstance(config, dict) else None
    return env if isinstance(env, dict) else {}


def env_rewards(env: dict) -> dict | None:
    """The reward weights of a collect_env section, None when it does not name all four."""
    rewards = env.get("rewards")
    if not isinstance(rewards, dict) or not all(
        isinstance(rewards.get(k), (int, float)) for k in schema.REWARD_TERMS
    ):
        return None
    return rewards


def env_size(env: dict) -> tuple[float, float] | None:
    """The map's (width, height) of a collect_env section, None when it does not name them."""
    size = env.get("width"), env.get("height")
    return size if all(isinstance(v, (int, float)) for v in size) else None


def write_raw(
    directory: str | Path,
    frames: pd.DataFrame,
    maps: pd.DataFrame,
    manifest: dict,
    keep_existing: Callable[[Path], bool] | None = None,
) -> dict:
    """Write the dataset atomically; returns the full manifest (with counts and content hash).
    ``keep_existing`` decides about a dataset another writer put at ``directory`` meanwhile
    (guidepipe.data.atomic.atomic_dir); without it that one is replaced."""
    directory = Path(directory)
    frames = schema.conform(frames, schema.FRAME_COLUMNS, "frames")
    maps = schema.conform(maps, schema.map_columns(schema.n_obstacle_slots(maps)), "maps")
    env = recorded_env(manifest)
    schema.check_frames(frames, "frames (before writing)", env_rewards(env))
    schema.check_maps(maps, frames, "maps (before writing)", env_size(env))
    with atomic_dir(directory, keep_existing) as tmp:
        frames.to_parquet(tmp / "frames.parquet", index=False)
        maps.to_parquet(tmp / "maps.parquet", index=False)
        full = {
            "schema_version": schema.SCHEMA_VERSION,
            "kind": "raw",
            **manifest,
            "counts": counts(frames),
            "content_hash": content_hash(tmp),
        }
        (tmp / "manifest.json").write_text(json.dumps(full, indent=2, sort_keys=True) + "\n")
    return full


def read_manifest(directory: Path, kind: str = "raw", name: str = "manifest.json") -> dict:
    """The manifest, checked for kind and schema version; errors say what is wrong and what to do."""
    path = directory / name
    if not path.is_file():
        raise GuidepipeError(
            f"{directory} is not a complete dataset: {name} is missing. Delete the folder and make it again."
        )
    try:
        manifest = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise GuidepipeError(
            f"{path} is not valid JSON ({err}); delete {directory} and make it again."
        ) from err
    if not isinstance(manifest, dict):
        raise GuidepipeError(
            f"{path} holds a JSON {type(manifest).__name__}, not the manifest object this guidepipe writes; "
            f"delete {directory} and make it again."
        )
    version = manifest.get("schema_version")
    if version != schema.SCHEMA_VERSION or manifest.get("kind") != kind:
        raise GuidepipeError(
            f"{path} has schema version {version!r} and kind {manifest.get('kind')!r}; this guidepipe "
            f"reads {kind} datasets of schema version {schema.SCHEMA_VERSION}. Delete {directory} and make it "
            "again with this version."
        )
    return manifest


def read_parquet(path: Path) -> pd.DataFrame:
    try:
        return pd.read_parquet(path)
    except FileNotFoundError as err:
        raise GuidepipeError(f"{path} is missing; delete {path.parent} and make the dataset again.") from err
    except Exception as err:  # pyarrow raises ArrowInvalid / OSError on truncated or corrupted files
        raise GuidepipeError(
            f"{path} cannot be read ({type(err).__name__}: {err}); the file is truncated or corrupted. "
            f"Delete {path.parent} and make the dataset again."
        ) from err


def read_raw(directory: str | Path, missing_hint: str = "") -> RawDataset:
    """Read and check a raw dataset. ``missing_hint`` is appended when the folder does not exist."""
    directory = Path(directory)
    if not directory.is_dir():
        raise GuidepipeError(f"raw dataset {directory} does not exist. {missing_hint}".strip())
    manifest = read_manifest(directory)
    frames = read_parquet(directory / "frames.parquet")
    maps = read_parquet(directory / "maps.parquet")
    env = recorded_env(manifest)
    schema.check_frames(frames, str(directory / "frames.parquet"), env_rewards(env))
    schema.check_maps(maps, frames, str(directory / "maps.parquet"), env_size(env))
    if "content_hash" not in manifest:
        raise GuidepipeError(
            f"{directory}/manifest.json has no content_hash (the sha256 of the parquet files, which says they "
            "are the files it describes). A tool that writes raw datasets should write them with "
            'guidepipe.data.raw.write_raw, which adds it (docs/reference.md, "Data files, for code that reads them").'
        )
    if content_hash(directory) != manifest.get("content_hash"):
        raise GuidepipeError(
            f"{directory}: the parquet files do not match the content hash in manifest.json; they were changed "
            "after writing. Delete the folder and make the dataset again."
        )
    return RawDataset(directory, frames, maps, manifest)


def maps_arrays(maps: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(episode (E,), goal (E,2), obstacles (E,K,4), mask (E,K)) from maps.parquet rows."""
    k = schema.n_obstacle_slots(maps)
    obstacles = maps[schema.obstacle_columns(k)].to_numpy(np.float64).reshape(len(maps), k, 4)
    mask = np.arange(k)[None, :] < maps["n_obstacles"].to_numpy()[:, None]
    goal = maps[["goal_x", "goal_y"]].to_numpy(np.float64)
    return maps["episode"].to_numpy(), goal, obstacles, mask
