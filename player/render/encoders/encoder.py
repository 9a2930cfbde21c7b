"""The Encoder interface: frames in, one finished file (or folder) out, or nothing at all on failure.

A video is written under a temporary name beside its destination and renamed when complete, so an interrupted
render never leaves a truncated MP4 where a good one is expected.
"""

from __future__ import annotations

import abc
import os
from pathlib import Path
from types import TracebackType

import numpy as np

__all__ = ["Encoder", "partial_path"]

#: x264 rate factor: 23 is x264's default, visually clean for this simple scene (about 28 kB/s at 360p).
CRF = 23
#: x264 speed preset: ``veryfast`` writes files as small as ``medium`` at crf 23 in half the time
#: (``shared/reference/preview.md`` section 1.4).
X264_PRESET = "veryfast"


class Encoder(abc.ABC):
    """Writes RGB frames of one size, in order.

    Use it as a context manager: leaving normally finishes the output (:meth:`close`), leaving on an exception
    removes what was written (:meth:`abort`).

    Attributes:
        name: What encodes (``pyav``, ``ffmpeg``, ``png``), for summaries.
        path: The file or folder the output ends up in.
    """

    name: str
    path: Path

    @abc.abstractmethod
    def write(self, frame: np.ndarray) -> None:
        """Add one ``(height, width, 3)`` uint8 RGB frame."""

    @abc.abstractmethod
    def close(self) -> None:
        """Finish the output: flush the encoder and move the file into place."""

    @abc.abstractmethod
    def abort(self) -> None:
        """Stop and remove the partial output. Safe after :meth:`close` (then it does nothing)."""

    def __enter__(self) -> Encoder:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def partial_path(path: Path) -> Path:
    """The temporary name a video is written under, in the same folder (so the final rename is atomic)."""
    return path.with_name(f".{path.name}.{os.getpid()}.partial")
