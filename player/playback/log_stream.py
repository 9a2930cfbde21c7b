"""A CSV log streamed as a run goes: opened before anything moves, and never the reason a run stops.

A log is an observer of the loop (see ARCHITECTURE.md): when the disk fills up or a pipe's reader goes away in the
middle of a run, the write error is reported once, as a :class:`~player.errors.PlayerWarning`, the file keeps the
rows written before it, and the run goes on without the log; whoever made the run reads :attr:`LogStream.failure`
at the end (the command line then exits 1). Only a regular file is fsynced: a FIFO or a terminal
(``/dev/stdout``) is streamed to as it is (:func:`player.files.open_stream`).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from player.errors import InputError, PlayerWarning
from player.files import open_stream


class LogStream:
    """One CSV file, written a batch of lines at a time; a write error ends the log, not the run.

    Args:
        path: The file (a regular file, a new one, a FIFO with a reader, or a terminal).
        header: The CSV header's cells, written (and flushed) now.

    Raises:
        InputError: When the log cannot be opened or its header written: before anything moves.
    """

    def __init__(self, path: str | os.PathLike[str], header: Sequence[str]) -> None:
        self.path = Path(path)
        #: Why the log stopped being written (the OS's words), or None while it is whole.
        self.failure: str | None = None
        handle, self._regular = open_stream(path)
        self._file: TextIO | None = handle
        try:
            handle.write(",".join(header) + "\n")
            handle.flush()
        except OSError as exc:
            self._discard()
            raise InputError(f"cannot write the log: {exc.strerror or exc}", source=str(path)) from None

    @property
    def open(self) -> bool:
        """True until the log is closed or a write failed."""
        return self._file is not None

    def write_lines(self, lines: Sequence[str]) -> None:
        """Append ``lines`` (without their newlines) and flush them; on a write error, end the log (reported once)."""
        if self._file is None or not lines:
            return
        try:
            self._file.write("\n".join(lines) + "\n")
            self._file.flush()
        except OSError as exc:
            self._fail(exc)

    def close(self) -> None:
        """Flush, fsync (a regular file only) and close; a failure here is reported as a write failure is."""
        if self._file is None:
            return
        try:
            self._file.flush()
            if self._regular:
                os.fsync(self._file.fileno())
        except OSError as exc:
            self._fail(exc)
            return
        self._discard()

    def _fail(self, exc: OSError) -> None:
        self.failure = exc.strerror or str(exc)
        self._discard()
        warnings.warn(
            f"{self.path}: cannot write the log: {self.failure}; the run goes on without it "
            "(the rows written so far stay in the file)",
            PlayerWarning,
            stacklevel=3,
        )

    def _discard(self) -> None:
        """Close the file, dropping what its buffer could not write."""
        handle, self._file = self._file, None
        if handle is None:
            return
        try:
            handle.close()
        except OSError:  # the buffer's rows could not be written either: they are what the warning is about
            pass
