"""PyAVEncoder: H.264 MP4 in-process through PyAV (FFmpeg's libraries), the preferred encoder.

PyAV is the optional extra ``preview`` (``pip install 'servo-player[preview]'``): 37 MB, no system packages, and as fast
as a pipe to ``ffmpeg`` (``shared/reference/preview.md`` section 1.4).
"""

from __future__ import annotations

import os
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from player.errors import MissingDependencyError, RenderError
from player.files import output_target
from player.render.encoders.encoder import CRF, X264_PRESET, Encoder, partial_path

__all__ = ["PyAVEncoder", "pyav_available"]


def pyav_available() -> bool:
    """True when PyAV imports and has an H.264 encoder."""
    try:
        import av

        av.codec.Codec("libx264", "w")
    except Exception:  # ImportError, or a PyAV built without libx264
        return False
    return True


class PyAVEncoder(Encoder):
    """H.264 (yuv420p) in an MP4 file, ``fps`` frames per second.

    Args:
        path: The MP4 file to write.
        width: Frame width (pixels, even).
        height: Frame height (pixels, even).
        fps: Frames per second (a whole number or a fraction such as 29.97).

    Raises:
        RenderError: PyAV is missing or cannot open the encoder.
    """

    name = "pyav"

    def __init__(self, path: str | os.PathLike[str], width: int, height: int, fps: float) -> None:
        try:
            import av
        except ImportError:
            raise MissingDependencyError("encoding MP4 with PyAV", "PyAV", "preview") from None
        self.path = Path(path)
        self._target = output_target(self.path)  # a symlink's target, refused unless regular or new
        self._partial = partial_path(self._target)
        self._rate = Fraction(fps).limit_denominator(1001)
        self._count = 0
        try:
            self._container: Any = av.open(str(self._partial), mode="w", format="mp4")
            stream = self._container.add_stream("libx264", rate=self._rate)
            stream.width, stream.height = width, height
            stream.pix_fmt = "yuv420p"
            stream.options = {"crf": str(CRF), "preset": X264_PRESET}
            stream.codec_context.time_base = 1 / self._rate
            self._stream = stream
        except Exception as exc:
            self._partial.unlink(missing_ok=True)
            raise RenderError(f"PyAV cannot open an H.264 encoder: {exc}") from exc
        self._av = av
        self._done = False

    def write(self, frame: np.ndarray) -> None:
        """Encode one RGB frame."""
        video_frame = self._av.VideoFrame.from_ndarray(frame, format="rgb24")
        video_frame.pts = self._count
        video_frame.time_base = 1 / self._rate
        self._count += 1
        self._container.mux(self._stream.encode(video_frame))

    def close(self) -> None:
        """Flush the encoder, close the file and move it into place."""
        if self._done:
            return
        self._done = True
        try:
            self._container.mux(self._stream.encode(None))
            self._container.close()
        except Exception as exc:
            self._partial.unlink(missing_ok=True)
            raise RenderError(f"PyAV failed to finish the video: {exc}") from exc
        os.replace(self._partial, self._target)

    def abort(self) -> None:
        """Close and remove the partial file."""
        if self._done:
            return
        self._done = True
        try:
            self._container.close()
        finally:
            self._partial.unlink(missing_ok=True)
