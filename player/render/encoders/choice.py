"""Choosing an encoder for an output path: PyAV, else a system ffmpeg, else (for a folder) PNG frames."""

from __future__ import annotations

import os
from pathlib import Path

from player.errors import NoVideoEncoderError, OptionError, UnknownOptionError
from player.render.encoders.encoder import Encoder
from player.render.encoders.ffmpeg_pipe import FfmpegPipeEncoder, find_ffmpeg
from player.render.encoders.png_folder import PngFolderEncoder
from player.render.encoders.pyav_encoder import PyAVEncoder, pyav_available

__all__ = ["ENCODERS", "open_encoder", "wants_folder"]

#: The encoders :func:`open_encoder` can choose (its ``kind``).
ENCODERS = ("auto", "pyav", "ffmpeg", "png")
#: Container suffixes an H.264 encoder writes.
_VIDEO_SUFFIXES = (".mp4",)


def wants_folder(out: str | os.PathLike[str]) -> bool:
    """True when ``out`` names a folder: it ends with a slash or is an existing folder."""
    text = os.fspath(out)
    return text.endswith(("/", os.sep)) or Path(text).is_dir()


def open_encoder(
    out: str | os.PathLike[str], width: int, height: int, fps: float, kind: str = "auto"
) -> Encoder:
    """Open the encoder for ``out``.

    ``auto`` picks PNG frames for a folder (``DIR/``) and, for an ``.mp4`` file, PyAV when installed, else the
    ``ffmpeg`` on ``PATH``.

    Raises:
        UnknownOptionError: ``kind`` is not one of :data:`ENCODERS`.
        OptionError: ``out`` is neither a folder nor an ``.mp4`` file, or does not fit ``kind``.
        NoVideoEncoderError: No H.264 encoder is available (the message says how to get one, or to write PNG frames).
    """
    if kind not in ENCODERS:
        raise UnknownOptionError("encoder", kind, ENCODERS, field="encoder")
    folder = wants_folder(out)
    if kind == "png" and not folder:
        raise OptionError("expected a folder (DIR/) for PNG frames", source=os.fspath(out), field="out")
    if folder and kind in ("png", "auto"):
        return PngFolderEncoder(out)
    if folder:
        raise OptionError(
            f"is a folder; the {kind} encoder writes an .mp4 file", source=os.fspath(out), field="out"
        )
    if Path(out).suffix.lower() not in _VIDEO_SUFFIXES:
        raise OptionError(
            f"unknown video format {Path(out).suffix or '(no suffix)'!r}; expected FILE.mp4, or DIR/ for PNG frames",
            source=os.fspath(out),
            field="out",
        )
    if kind == "pyav" or (kind == "auto" and pyav_available()):
        return PyAVEncoder(out, width, height, fps)
    if kind == "ffmpeg" or find_ffmpeg() is not None:
        return FfmpegPipeEncoder(out, width, height, fps)
    raise NoVideoEncoderError(os.fspath(out))
