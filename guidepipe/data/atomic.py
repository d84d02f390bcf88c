"""Atomic dataset directories: build beside the target, then rename (DESIGN.md section 4).

A dataset is written into ``.<name>.tmp-<pid>`` next to ``<name>`` and renamed into place with
``os.replace`` only after every file is written, so a directory named ``<name>`` is always complete.
An interrupted writer leaves only its hidden tmp directory; readers never look at dot-directories,
and the next writer in the folder removes tmp directories whose process is gone. No fsync: a power cut may lose
the dataset, but a crash of the writer cannot leave a partial one under the real name.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path

from guidepipe.files import WRITER, remove_dead_temporaries, writer_tag

TMP_MARK = ".tmp-"
OLD_MARK = ".old-"  # an old dataset moved aside while being replaced
STALE = re.compile(rf"\..+({re.escape(TMP_MARK)}|{re.escape(OLD_MARK)}){WRITER}")  # any dataset's


def tmp_path(target: Path, pid: int | None = None) -> Path:
    return target.parent / f".{target.name}{TMP_MARK}{writer_tag(pid)}"


def old_path(target: Path) -> Path:
    return target.parent / f".{target.name}{OLD_MARK}{writer_tag()}"


def clean_stale(target: Path) -> list[Path]:
    """Remove the tmp and moved-aside old directories beside ``target`` that writers which no longer
    run left, of any dataset of the folder (a killed writer's name may never be written again), and
    this process's own of ``target``, which it is about to make."""
    removed = remove_dead_temporaries(target.parent, STALE)
    for own in (tmp_path(target), old_path(target)):
        if own.exists():
            shutil.rmtree(own, ignore_errors=True)
            removed.append(own)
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
    old = old_path(target)
    shutil.rmtree(old, ignore_errors=True)
    try:
        os.replace(target, old)
    except FileNotFoundError:
        return False
    done = _rename_unless_taken(tmp, target)
    shutil.rmtree(old, ignore_errors=True)
    return done
