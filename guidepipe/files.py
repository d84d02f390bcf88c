"""Small I/O helpers shared by stages: atomic text writes, the run directory, file checksums, whether
a process that wrote a file still runs."""

from __future__ import annotations

import hashlib
import os
import time
from pathlib import Path

from omegaconf import DictConfig


def atomic_write_text(path: Path, text: str) -> None:
    """Write to a temporary sibling, then rename: readers never see half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def run_dir(cfg: DictConfig, stage: str) -> Path:
    """Hydra's output dir for this job, or outputs/<stage>/<time> outside a Hydra run (tests, API)."""
    try:
        from hydra.core.hydra_config import HydraConfig

        return Path(HydraConfig.get().runtime.output_dir)
    except ValueError:
        stamp = time.strftime("%Y-%m-%d_%H-%M-%S")
        path = Path(cfg.paths.root) / cfg.paths.outputs / stage / f"{stamp}-{os.getpid()}"
        path.mkdir(parents=True, exist_ok=True)
        return path


def sha256(path: Path) -> str:
    """The file's sha256, hex: what a cache or a folder records to tell its files are as written."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def process_alive(pid: int) -> bool:
    """Whether a process ``pid`` runs on this machine (another user's counts: it cannot be signalled)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True
