"""Small I/O helpers shared by stages: atomic text writes, the run directory, file checksums, whether
a process that wrote a file still runs."""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import shutil
import time
from pathlib import Path

from omegaconf import DictConfig

# ``.<name>.tmp-<pid>``: atomic_write_text's files and guidepipe.data.atomic's directories
TMP_PID = re.compile(r"\..+\.tmp-(?P<pid>\d+)")
# ``.<name>.<pid>.tmp``: checkpoint files (guidepipe.algos.checkpoint) and their copies
PID_TMP = re.compile(r"\..+\.(?P<pid>\d+)\.tmp")


def atomic_write_text(path: Path, text: str) -> None:
    """Write to a temporary sibling, then rename: readers never see half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_dead_temporaries(path.parent, TMP_PID)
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


def remove_dead_temporaries(folder: Path, pattern: re.Pattern[str]) -> list[Path]:
    """Remove the files and folders in ``folder`` whose whole name ``pattern`` matches and whose
    writer, the process its group ``pid`` names, no longer runs: what a killed writer left. Those of
    live processes and of this one are left alone (they may be being written)."""
    removed = []
    with contextlib.suppress(FileNotFoundError, NotADirectoryError):
        for entry in Path(folder).iterdir():
            match = pattern.fullmatch(entry.name)
            if match is None or int(match["pid"]) == os.getpid() or process_alive(int(match["pid"])):
                continue
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry, ignore_errors=True)
            else:
                entry.unlink(missing_ok=True)
            removed.append(entry)
    return removed
