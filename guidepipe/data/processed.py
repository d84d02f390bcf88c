"""Write and read processed datasets ``data/processed/<collect.name>-<repr.name>-<hash>/``.

Files: ``obs.npy`` (float32 features or uint8 images, one row per kept frame, read back by memory
map), ``transitions.parquet`` (guidepipe.data.transitions) and ``meta.json`` (schema version,
representation meta, config and its hash, source content hash, frame counts, and the sha256 of the
two data files, ``content_hash``). The directory is
built beside its final name and renamed into place after every file is written, so a directory
that exists is complete; ``read_processed`` still checks every file it relies on.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from guidepipe.data import keys, schema
from guidepipe.data.atomic import atomic_dir
from guidepipe.data.raw import content_hash, read_manifest, read_parquet
from guidepipe.data.transitions import SPLITS, TRANSITION_COLUMNS
from guidepipe.errors import GuidepipeError

OBS_DTYPES = ("float32", "uint8")
FILES = ("obs.npy", "transitions.parquet")  # what meta.json's content_hash covers


@dataclass(frozen=True)
class ProcessedDataset:
    path: Path
    obs: np.ndarray  # (N, ...) memory map, read-only
    transitions: pd.DataFrame
    meta: dict

    def split(self, name: str) -> np.ndarray:
        """Row indices of one split ("train" or "val")."""
        return np.flatnonzero(self.transitions["split"].to_numpy() == name)


def write_processed(
    directory: str | Path,
    obs_chunks: Iterable[np.ndarray],
    obs_shape: tuple[int, ...],
    obs_dtype: str,
    transitions: pd.DataFrame,
    meta: dict,
    keep_existing: Callable[[Path], bool] | None = None,
) -> dict:
    """Stream ``obs_chunks`` (rows in transition order) into obs.npy, then the table and meta.json.
    ``keep_existing`` decides about a dataset another writer put at ``directory`` meanwhile
    (guidepipe.data.atomic.atomic_dir); without it that one is replaced."""
    directory = Path(directory)
    if obs_dtype not in OBS_DTYPES:
        raise ValueError(f"obs dtype must be one of {OBS_DTYPES}, got {obs_dtype}")
    with atomic_dir(directory, keep_existing) as tmp:
        n = _write_obs(tmp / "obs.npy", obs_chunks, (len(transitions), *obs_shape), obs_dtype)
        if n != len(transitions):
            raise ValueError(f"obs chunks gave {n} rows for {len(transitions)} transitions")
        _write_transitions(tmp / "transitions.parquet", transitions)
        full = {
            "schema_version": schema.SCHEMA_VERSION,
            "kind": "processed",
            **meta,
            "rows": len(transitions),
            "obs_shape": list(obs_shape),
            "obs_dtype": obs_dtype,
            "content_hash": content_hash(tmp, FILES),
        }
        (tmp / "meta.json").write_text(json.dumps(full, indent=2, sort_keys=True) + "\n")
    return full


def _write_obs(path: Path, chunks: Iterable[np.ndarray], shape: tuple[int, ...], dtype: str) -> int:
    out = np.lib.format.open_memmap(path, mode="w+", dtype=dtype, shape=shape)
    row = 0
    for chunk in chunks:
        out[row : row + len(chunk)] = chunk
        row += len(chunk)
    out.flush()
    del out
    return row


def _write_transitions(path: Path, transitions: pd.DataFrame) -> None:
    transitions.astype(TRANSITION_COLUMNS).to_parquet(path, index=False)


def read_processed(directory: str | Path, missing_hint: str = "") -> ProcessedDataset:
    """Read and check a processed dataset; ``missing_hint`` is appended when the folder does not exist."""
    directory = Path(directory)
    if not directory.is_dir():
        raise GuidepipeError(f"processed dataset {directory} does not exist. {missing_hint}".strip())
    meta = read_manifest(directory, kind="processed", name="meta.json")
    table = read_parquet(directory / "transitions.parquet")
    schema.check_frame(
        table,
        {k: v for k, v in TRANSITION_COLUMNS.items() if v != "object"},
        str(directory / "transitions.parquet"),
    )
    _check_split(table, str(directory / "transitions.parquet"))
    obs = _open_obs(directory / "obs.npy")
    expected = (len(table), *meta.get("obs_shape", []))
    if obs.shape != expected or str(obs.dtype) != meta.get("obs_dtype") or len(table) != meta.get("rows"):
        raise GuidepipeError(
            f"{directory}: obs.npy has shape {obs.shape} and dtype {obs.dtype}, but meta.json and "
            f"transitions.parquet describe {expected} {meta.get('obs_dtype')}. Delete the folder and run preprocess again."
        )
    _check_indices(table, str(directory / "transitions.parquet"))
    _check_finite(obs, directory / "obs.npy")
    if "content_hash" in meta and content_hash(directory, FILES) != meta["content_hash"]:  # older: none
        raise GuidepipeError(
            f"{directory}: obs.npy or transitions.parquet does not match the content hash in meta.json; it "
            "was changed after writing. Delete the folder and run preprocess again."
        )
    return ProcessedDataset(directory, obs, table, meta)


REBUILD = (
    "The file is corrupted or another tool wrote it; delete the dataset folder and run preprocess again."
)


def _check_split(table: pd.DataFrame, path: str) -> None:
    bad = np.flatnonzero(~table["split"].isin(SPLITS).to_numpy())
    if bad.size:
        raise GuidepipeError(
            f"{path}: split '{table['split'].iloc[bad[0]]}' at row {bad[0]} is not train or val. The file is "
            "corrupted; delete the dataset folder and run preprocess again."
        )
    mixed = table.groupby("episode")["split"].nunique()
    if (mixed > 1).any():  # validation accuracy on rows of games trained on would flatter the model
        raise GuidepipeError(
            f"{path}: episode {int(mixed.index[mixed.to_numpy() > 1][0])} has rows in both splits; splits are by "
            f"episode. {REBUILD}"
        )


def _check_indices(table: pd.DataFrame, path: str) -> None:
    """Values the trainer indexes with: an action outside 0..4 or a next_index past the last row
    crashed training with an IndexError traceback after its run dir was made."""
    schema.check_range(table, "action", 0, 4, path)
    schema.check_range(table, "next_index", -1, len(table) - 1, path)
    nxt = table["next_index"].to_numpy()
    rows = np.flatnonzero(nxt >= 0)
    episode, t = table["episode"].to_numpy(), table["t"].to_numpy()
    bad = rows[(episode[nxt[rows]] != episode[rows]) | (t[nxt[rows]] <= t[rows])]
    if bad.size:  # the critic's target would bootstrap from another game's row, or an earlier one
        row = int(bad[0])
        raise GuidepipeError(
            f"{path}: next_index of row {row} (episode {int(episode[row])}, t={int(t[row])}) is row {int(nxt[row])} "
            f"(episode {int(episode[nxt[row]])}, t={int(t[nxt[row]])}), not a later row of the same episode "
            f"({bad.size} row(s) in all). {REBUILD}"
        )


def _open_obs(path: Path) -> np.ndarray:
    try:
        return np.load(path, mmap_mode="r")
    except FileNotFoundError as err:
        raise GuidepipeError(f"{path} is missing; delete {path.parent} and run preprocess again.") from err
    except (ValueError, OSError) as err:  # truncated: "mmap length is greater than file size"
        raise GuidepipeError(
            f"{path} cannot be read ({err}); it is truncated or corrupted. Delete {path.parent} and run preprocess again."
        ) from err


def _check_finite(obs: np.ndarray, path: Path, chunk: int = 8192) -> None:
    if obs.dtype.kind != "f":
        return
    for a in range(0, len(obs), chunk):
        bad = ~np.isfinite(obs[a : a + chunk]).reshape(min(chunk, len(obs) - a), -1).all(axis=1)
        if bad.any():
            raise GuidepipeError(
                f"{path}: row {a + int(np.argmax(bad))} holds NaN or infinite features. Delete {path.parent} and run preprocess again."
            )


def load_processed(cfg: DictConfig) -> ProcessedDataset:
    """The processed dataset this config addresses; if missing, the message gives the command that makes it."""
    hint = f"Make it with `{keys.command('preprocess', cfg, keys.PROCESSED_SECTIONS)}`."
    return read_processed(keys.processed_dir(cfg), missing_hint=hint)
