"""Checkpoint files: written atomically, read back with clear errors for missing or foreign files.

``best.pt`` holds what acting needs (policy and critic weights, model options, observation shape,
representation metadata, resolved config); ``last.pt`` adds what resuming needs (optimizers,
target network, RNG states, early-stopping state, history). See guidepipe.algos.trainer.
"""

from __future__ import annotations

import os
import pickle
import sys
from pathlib import Path

import torch

from guidepipe.errors import GuidepipeError
from guidepipe.files import PID_TMP, remove_dead_temporaries, writer_tag

FORMAT = "guidepipe-checkpoint"
VERSION = 1


class CheckpointVersionError(GuidepipeError):
    """A guidepipe checkpoint of another format version (``version``: the file's)."""

    def __init__(self, message: str, version) -> None:
        super().__init__(message)
        self.version = version


def atomic_save(obj: dict, path: Path) -> None:
    """Write beside the target, then rename: a checkpoint file that exists is complete."""
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_dead_temporaries(path.parent, PID_TMP)  # a killed training's half-written last.pt
    tmp = path.with_name(f".{path.name}.{writer_tag()}.tmp")
    # Through a file object: torch names the zip's records after a path it is given (here the
    # temporary name, with the pid), so the same training would not give the same bytes.
    with open(tmp, "wb") as f:
        torch.save(canonical(obj), f)
    os.replace(tmp, path)


def canonical(obj):
    """``obj`` with every string interned, so equal strings are one object wherever they came from.

    Pickle writes a string once per object and refers back to it after: the strings of state dicts
    read back from last.pt (a resumed run) are other objects than those of a fresh run, and the same
    weights gave other bytes, which evaluate (it hashes best.pt) took for another model."""
    if isinstance(obj, str):
        return sys.intern(obj)
    if isinstance(obj, dict):
        out = type(obj)((canonical(k), canonical(v)) for k, v in obj.items())
        if hasattr(obj, "_metadata"):  # a state dict's module versions, read by load_state_dict
            out._metadata = canonical(obj._metadata)
        return out
    if isinstance(obj, list | tuple):
        return type(obj)(canonical(v) for v in obj)
    return obj


def load_checkpoint(path: str | Path, device: str | torch.device = "cpu") -> dict:
    """Read a guidepipe checkpoint; a missing, truncated or foreign file gives a GuidepipeError."""
    path = Path(path)
    if path.is_dir() and (path / "best.pt").is_file():  # a checkpoint folder, as the CLI takes it
        path = path / "best.pt"
    if not path.is_file():
        what = "is a folder without a best.pt" if path.is_dir() else "does not exist"
        raise GuidepipeError(f"checkpoint {path} {what}; train one with `guidepipe train`.")
    try:
        # weights_only: tensors, numbers, strings and containers only; a pickle that would run code
        # (a .pt from elsewhere) is refused before anything in it is executed
        ckpt = torch.load(path, map_location=device, weights_only=True)
    except pickle.UnpicklingError as err:
        if "Unsupported global" not in str(err):  # no forbidden object named: a damaged file
            raise _unreadable(path, err) from err
        raise GuidepipeError(
            f"{path} is not a guidepipe checkpoint: it holds objects other than weights and settings, which "
            "are not loaded (loading them could run code from the file)."
        ) from err
    except Exception as err:  # torch raises several types for truncated or foreign files
        raise _unreadable(path, err) from err
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise GuidepipeError(f"{path} is not a guidepipe checkpoint (no '{FORMAT}' format marker).")
    version = ckpt.get("version")
    if version != VERSION:
        newer = isinstance(version, int) and version > VERSION
        fix = (
            "a newer guidepipe wrote it: upgrade guidepipe to play it"
            if newer
            else "train it again with `guidepipe train`"
        )
        raise CheckpointVersionError(
            f"checkpoint {path} has version {version}, this guidepipe reads version {VERSION}; {fix}.",
            version,
        )
    return ckpt


def _unreadable(path: Path, err: Exception) -> GuidepipeError:
    detail = str(err).split("\n")[0][:200]  # torch's zip errors run on for a paragraph
    return GuidepipeError(
        f"checkpoint {path} cannot be read ({type(err).__name__}: {detail}); it is corrupted or truncated. "
        "Delete it and train again with `guidepipe train` (train.force=true)."
    )
