"""Checkpoint files: written atomically, read back with clear errors for missing or foreign files.

``best.pt`` holds what acting needs (policy and critic weights, model options, observation shape,
representation metadata, resolved config); ``last.pt`` adds what resuming needs (optimizers,
target network, RNG states, early-stopping state, history). See guidepipe.algos.trainer.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch

from guidepipe.errors import GuidepipeError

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
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    # Through a file object: torch names the zip's records after a path it is given (here the
    # temporary name, with the pid), so the same training would not give the same bytes.
    with open(tmp, "wb") as f:
        torch.save(obj, f)
    os.replace(tmp, path)


def load_checkpoint(path: str | Path, device: str | torch.device = "cpu") -> dict:
    """Read a guidepipe checkpoint; a missing, truncated or foreign file gives a GuidepipeError."""
    path = Path(path)
    if not path.is_file():
        raise GuidepipeError(f"checkpoint {path} does not exist; train one with `guidepipe train`.")
    try:
        ckpt = torch.load(path, map_location=device, weights_only=False)
    except Exception as err:  # torch raises several types for truncated or foreign files
        raise GuidepipeError(
            f"checkpoint {path} cannot be read ({type(err).__name__}: {err}); it is corrupted or "
            "truncated. Delete it and train again with `guidepipe train`."
        ) from err
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise GuidepipeError(f"{path} is not a guidepipe checkpoint (no '{FORMAT}' format marker).")
    if ckpt.get("version") != VERSION:
        raise CheckpointVersionError(
            f"checkpoint {path} has version {ckpt.get('version')}, this guidepipe reads version {VERSION}; "
            "train it again with `guidepipe train`.",
            ckpt.get("version"),
        )
    return ckpt
