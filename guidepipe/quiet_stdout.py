"""Standard output that goes quiet when its reader goes away (``guidepipe all | head -3``).

A closed pipe made the next print raise BrokenPipeError (and rich exit 1 in silence), which stopped a
stage part-way, after its first lines. With this the stage carries on to its end and its own exit
status; what it prints after the reader left is dropped."""

from __future__ import annotations

import os
from typing import Any, TextIO


class QuietWhenClosed:
    def __init__(self, stream: TextIO) -> None:
        self._stream = stream
        self._gone = False

    def write(self, text: str) -> int:
        if not self._gone:
            try:
                return self._stream.write(text)
            except BrokenPipeError:
                self._reader_gone()
        return len(text)

    def flush(self) -> None:
        if not self._gone:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._reader_gone()

    def _reader_gone(self) -> None:
        self._gone = True
        # the interpreter flushes the real stream at exit too: point its descriptor at nothing
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), self._stream.fileno())

    def __getattr__(self, name: str) -> Any:  # isatty, fileno, encoding...: the real stream's
        return getattr(self._stream, name)
