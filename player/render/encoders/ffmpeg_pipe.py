"""FfmpegPipeEncoder: H.264 MP4 through a system ``ffmpeg`` reading raw RGB frames on its standard input.

The fallback when PyAV is not installed. The encoding runs in the ffmpeg process, so it overlaps with rendering
on a second core. Its messages go to a temporary file rather than a pipe, which nobody would read while frames
are written (a full pipe would block ffmpeg, and then us).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from fractions import Fraction
from pathlib import Path

import numpy as np

from player.errors import RenderError
from player.files import output_target
from player.render.encoders.encoder import CRF, X264_PRESET, Encoder, partial_path

__all__ = ["FfmpegPipeEncoder", "find_ffmpeg"]


def find_ffmpeg() -> str | None:
    """The ``ffmpeg`` executable on ``PATH``, or None."""
    return shutil.which("ffmpeg")


def ffmpeg_command(executable: str, output: Path, width: int, height: int, fps: Fraction) -> list[str]:
    """The command line: raw rgb24 frames of ``width`` x ``height`` at ``fps`` on stdin, H.264 MP4 out."""
    return [
        executable, "-hide_banner", "-loglevel", "error", "-y",
        "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{width}x{height}", "-r", str(fps), "-i", "-",
        "-an", "-c:v", "libx264", "-preset", X264_PRESET, "-crf", str(CRF), "-pix_fmt", "yuv420p",
        "-movflags", "+faststart", "-f", "mp4", str(output),
    ]  # fmt: skip


class FfmpegPipeEncoder(Encoder):
    """H.264 (yuv420p) in an MP4 file, written by an ``ffmpeg`` child process.

    Args:
        path: The MP4 file to write.
        width: Frame width (pixels, even).
        height: Frame height (pixels, even).
        fps: Frames per second.
        executable: The ffmpeg to run; default the one on ``PATH``.

    Raises:
        RenderError: No ffmpeg, or it could not be started.
    """

    name = "ffmpeg"

    def __init__(
        self, path: str | os.PathLike[str], width: int, height: int, fps: float, executable: str | None = None
    ) -> None:
        executable = executable or find_ffmpeg()
        if executable is None:
            raise RenderError("no ffmpeg on PATH (apt install ffmpeg)")
        self.path = Path(path)
        self._target = output_target(self.path)  # a symlink's target, refused unless regular or new
        self._partial = partial_path(self._target)
        self._shape = (height, width, 3)
        self._log = tempfile.TemporaryFile()
        command = ffmpeg_command(
            executable, self._partial, width, height, Fraction(fps).limit_denominator(1001)
        )
        try:
            self._process = subprocess.Popen(
                command, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=self._log
            )
        except OSError as exc:
            self._log.close()
            raise RenderError(f"cannot start {executable}: {exc.strerror or exc}") from None
        self._done = False

    def write(self, frame: np.ndarray) -> None:
        """Send one RGB frame to ffmpeg.

        Raises:
            ValueError: The frame is not of the size the encoder was opened with.
            RenderError: ffmpeg stopped reading (it exited; its message is included).
        """
        if frame.shape != self._shape or frame.dtype != np.uint8:
            raise ValueError(f"expected a {self._shape} uint8 frame, found {frame.shape} {frame.dtype}")
        try:
            self._process.stdin.write(np.ascontiguousarray(frame).tobytes())  # type: ignore[union-attr]
        except BrokenPipeError:
            self._process.wait()
            raise RenderError(f"ffmpeg exited while receiving frames: {self._message()}") from None

    def close(self) -> None:
        """Close ffmpeg's input, wait for it, and move the file into place."""
        if self._done:
            return
        self._done = True
        try:
            self._process.stdin.close()  # type: ignore[union-attr]
        except BrokenPipeError:
            pass
        code = self._process.wait()
        message = self._message()
        self._log.close()
        if code != 0 or not self._partial.exists():
            self._partial.unlink(missing_ok=True)
            raise RenderError(f"ffmpeg failed (exit {code}): {message or 'no message'}")
        os.replace(self._partial, self._target)

    def abort(self) -> None:
        """Stop ffmpeg and remove the partial file."""
        if self._done:
            return
        self._done = True
        self._process.kill()
        self._process.wait()
        self._log.close()
        self._partial.unlink(missing_ok=True)

    def _message(self) -> str:
        self._log.seek(0)
        return " ".join(self._log.read().decode(errors="replace").split())[-500:]
