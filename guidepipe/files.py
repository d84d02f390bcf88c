"""Small I/O helpers shared by stages: atomic text writes, the run directory, file checksums, whether
a process that wrote a file still runs."""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import shutil
import socket
import time
from pathlib import Path

from omegaconf import DictConfig

try:
    import fcntl
except ImportError:  # not on Windows: what locks would guard runs unlocked there
    fcntl = None

# This machine's name as temporaries carry it: in a folder several machines share (a cluster's), a
# temporary's pid says whether its writer still runs only on the machine that wrote it.
HOST = re.sub(r"[^A-Za-z0-9]+", "-", socket.gethostname()).strip("-") or "host"
# A temporary's writer as ``writer_tag`` spells it, ``<pid>-<host>``; those of older versions: ``<pid>``.
WRITER = r"(?P<pid>\d+)(?:-(?P<host>[A-Za-z0-9-]+))?"
# ``.<name>.tmp-<writer>``: atomic_write_text's files and guidepipe.data.atomic's directories
TMP_PID = re.compile(rf"\..+\.tmp-{WRITER}")
# ``.<name>.<writer>.tmp``: checkpoint files (guidepipe.algos.checkpoint) and their copies
PID_TMP = re.compile(rf"\..+\.{WRITER}\.tmp")
MAX_PID = 2**31 - 1  # what a pid can be (os.kill refuses more): a larger number in a name is no writer's


def writer_tag(pid: int | None = None) -> str:
    """``<pid>-<host>``: the writer of a temporary, as its name carries it."""
    return f"{os.getpid() if pid is None else pid}-{HOST}"


def atomic_write(path: Path, write) -> None:
    """``write(tmp)`` into a temporary sibling named by its writer, then rename: readers never see
    half a file. An interrupted write removes its temporary; a killed writer's goes with the next
    write into the folder."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_dead_temporaries(path.parent, TMP_PID)
    tmp = path.with_name(f".{path.name}.tmp-{writer_tag()}")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write(path, lambda tmp: tmp.write_text(text))


def atomic_copy(src: Path, dst: Path) -> None:
    """``dst`` is the whole copy of ``src`` or what it was before."""
    atomic_write(dst, lambda tmp: shutil.copy2(src, tmp))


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


def _writer_gone(pid: int, host: str | None) -> bool:
    """Whether the writer of a temporary is known to have ended: a process of this machine (or, for
    an older version's name without a host, of any) that no longer runs."""
    if (host is not None and host != HOST) or pid == os.getpid() or pid > MAX_PID:
        return False
    return not process_alive(pid)


def remove_dead_temporaries(folder: Path, pattern: re.Pattern[str]) -> list[Path]:
    """Remove the files and folders in ``folder`` whose whole name ``pattern`` matches and whose
    writer, the process its groups ``pid`` (and ``host``) name, no longer runs: what a killed writer
    left. Those of live processes, of this one and of other machines are left alone (they may be
    being written)."""
    removed = []
    with contextlib.suppress(FileNotFoundError, NotADirectoryError):
        for entry in Path(folder).iterdir():
            match = pattern.fullmatch(entry.name)
            if match is None or not _writer_gone(int(match["pid"]), match.groupdict().get("host")):
                continue
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry, ignore_errors=True)
            else:
                entry.unlink(missing_ok=True)
            removed.append(entry)
    return removed


@contextlib.contextmanager
def held_exclusively(lock: Path, waiting: str):
    """Hold ``lock`` (a file, created if missing and never removed: removing a lock file lets a
    third process lock a new file while the second holds the old one) against other processes for
    the block. If another holds it, print ``waiting`` with its writer (``<pid>-<host>``) and wait:
    the block then sees what the other left behind. Released when the holder ends, however it ends.
    Where no lock can be taken (a read-only folder, a filesystem without ``flock``) the block runs
    unlocked, as before locks: what it writes says what is wrong, if anything. Yields whether it
    waited for another holder."""
    lock = Path(lock)
    if fcntl is None:
        yield False
        return
    waited = False
    with contextlib.ExitStack() as stack:
        try:
            lock.parent.mkdir(parents=True, exist_ok=True)
            f = stack.enter_context(open(lock, "a+"))
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                f.seek(0)
                print(
                    f"note: {waiting} (process {f.read().strip() or 'unknown'}); waiting for it.", flush=True
                )
                fcntl.flock(f, fcntl.LOCK_EX)
                waited = True
            stack.callback(fcntl.flock, f, fcntl.LOCK_UN)
            f.seek(0)
            f.truncate()
            f.write(writer_tag())
            f.flush()
        except OSError:  # a read-only folder, a filesystem without locks: unlocked
            stack.close()
        yield waited
