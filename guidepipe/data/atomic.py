"""Atomic dataset directories: build beside the target, then rename (DESIGN.md section 4).

A dataset is written into ``.<name>.tmp-<pid>`` next to ``<name>`` and renamed into place with
``os.replace`` only after every file is written, so a directory named ``<name>`` is always complete.
An interrupted writer leaves only its hidden tmp directory; readers never look at dot-directories,
and the next writer removes tmp directories whose process is gone. No fsync: a power cut may lose
the dataset, but a crash of the writer cannot leave a partial one under the real name.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path

from guidepipe.files import process_alive

TMP_MARK = ".tmp-"
OLD_MARK = ".old-"  # an old dataset moved aside while being replaced


def tmp_path(target: Path, pid: int | None = None) -> Path:
    return target.parent / f".{target.name}{TMP_MARK}{os.getpid() if pid is None else pid}"


def clean_stale(target: Path) -> list[Path]:
    """Remove tmp (and moved-aside old) directories of ``target`` left by writers that no longer run."""
    removed = []
    prefixes = (f".{target.name}{TMP_MARK}", f".{target.name}{OLD_MARK}")
    if not target.parent.is_dir():
        return removed
    for entry in target.parent.iterdir():
        prefix = next((p for p in prefixes if entry.name.startswith(p)), None)
        if prefix is None:
            continue
        pid = entry.name[len(prefix) :]
        if pid.isdigit() and (int(pid) == os.getpid() or not process_alive(int(pid))):
            shutil.rmtree(entry, ignore_errors=True)
            removed.append(entry)
    return removed


@contextlib.contextmanager
def atomic_dir(target: str | Path, keep_existing: Callable[[Path], bool] | None = None) -> Iterator[Path]:
    """Yield an empty tmp directory; on normal exit it becomes ``target`` (replacing an old one).

    ``keep_existing(target)`` is asked when ``target`` exists at that moment (another writer may have
    finished meanwhile): True keeps it and drops the new one, False replaces it, and an exception
    leaves it as it is. On any exception (including KeyboardInterrupt) the tmp directory is removed
    and ``target`` is left as it was.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    clean_stale(target)
    tmp = tmp_path(target)
    tmp.mkdir()
    try:
        yield tmp
        _commit(tmp, target, keep_existing)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _commit(tmp: Path, target: Path, keep_existing: Callable[[Path], bool] | None) -> None:
    """Rename ``tmp`` to ``target``, asking ``keep_existing`` about a target that is there; looped,
    since another writer may rename its own directory in between any two of these steps."""
    while True:
        if not target.exists():
            if _rename_unless_taken(tmp, target):
                return
        elif keep_existing is not None and keep_existing(target):
            shutil.rmtree(tmp, ignore_errors=True)
            return
        elif _replace(tmp, target):
            return


def _rename_unless_taken(tmp: Path, target: Path) -> bool:
    """Rename ``tmp`` to ``target``; False if another writer's directory took the name first (a
    directory with files cannot be renamed over, so it is never lost)."""
    try:
        os.replace(tmp, target)
    except OSError as err:
        if err.errno in (errno.ENOTEMPTY, errno.EEXIST):
            return False
        raise
    return True


def _replace(tmp: Path, target: Path) -> bool:
    """Move ``target`` aside, rename ``tmp`` in and remove the old one; False if ``target`` went or
    came back in between (the caller looks again)."""
    # A directory cannot be replaced by rename while it has files: move the old one aside first.
    old = target.parent / f".{target.name}{OLD_MARK}{os.getpid()}"
    shutil.rmtree(old, ignore_errors=True)
    try:
        os.replace(target, old)
    except FileNotFoundError:
        return False
    done = _rename_unless_taken(tmp, target)
    shutil.rmtree(old, ignore_errors=True)
    return done
