"""The torch device a run uses: ``auto`` picks cuda when present; a named one must exist here."""

from __future__ import annotations

import torch

from guidepipe.errors import GuidepipeError


def pick_device(name: str) -> torch.device:
    """``auto``: cuda when available, else cpu; cpu, cuda, cuda:N or mps if this machine has it."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    fix = "use train.device=auto (cuda when present, else cpu) or train.device=cpu"
    try:
        device = torch.device(name)
    except RuntimeError:
        raise GuidepipeError(f"train.device={name} is not a device name; {fix}.") from None
    if device.type == "cuda":
        count = torch.cuda.device_count() if torch.cuda.is_available() else 0
        if (device.index or 0) >= count:
            have = f"{count} CUDA device(s), cuda:0 to cuda:{count - 1}" if count else "no usable CUDA device"
            raise GuidepipeError(
                f"train.device={name} is not available: this machine has {have} (torch {torch.__version__}); "
                f"{fix}."
            )
    elif device.type == "mps":
        if not torch.backends.mps.is_available():
            raise GuidepipeError(
                f"train.device={name} is not available: this machine has no MPS device; {fix}."
            )
    elif device.type != "cpu":
        raise GuidepipeError(f"train.device={name}: guidepipe runs on auto, cpu, cuda, cuda:N or mps; {fix}.")
    return device
