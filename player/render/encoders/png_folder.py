"""PngFolderEncoder: every frame as a numbered PNG in a folder, the last resort when no H.264 encoder exists.

``ffmpeg -framerate 30 -i frame_%05d.png out.mp4`` turns the folder into a video later, on any machine.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from player.errors import OptionError
from player.render.encoders.encoder import Encoder

__all__ = ["FRAME_PATTERN", "PngFolderEncoder"]

#: File name of frame k (from 0).
FRAME_PATTERN = "frame_{:05d}.png"


class PngFolderEncoder(Encoder):
    """PNG frames ``frame_00000.png``, ``frame_00001.png``... in ``folder`` (created if missing).

    Raises:
        OptionError: ``folder`` exists and is a file, or already holds frames (they would be mixed with these).
    """

    name = "png"

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.path = Path(folder)
        if self.path.exists() and not self.path.is_dir():
            raise OptionError("is a file; expected a folder for PNG frames", source=str(folder), field="out")
        if self.path.is_dir() and any(self.path.glob("frame_*.png")):
            raise OptionError(
                "already holds frame_*.png files; choose an empty folder", source=str(folder), field="out"
            )
        from PIL import Image  # here, not at import: every command's parser imports the encoder choices

        self._image = Image
        self.path.mkdir(parents=True, exist_ok=True)
        self._count = 0
        self._done = False

    def write(self, frame: np.ndarray) -> None:
        """Write the next frame (fast zlib level: these are working files)."""
        self._image.fromarray(frame).save(self.path / FRAME_PATTERN.format(self._count), compress_level=1)
        self._count += 1

    def close(self) -> None:
        """Nothing to finish: each frame is complete on its own."""
        self._done = True

    def abort(self) -> None:
        """Remove the frames written so far (the folder stays)."""
        if self._done:
            return
        self._done = True
        for k in range(self._count):
            (self.path / FRAME_PATTERN.format(k)).unlink(missing_ok=True)
