"""Video encoders behind one interface: PyAV (in-process), a system ffmpeg (pipe), PNG frames (a folder)."""

from player.render.encoders.background import BackgroundEncoder
from player.render.encoders.choice import ENCODERS, open_encoder, wants_folder
from player.render.encoders.encoder import Encoder
from player.render.encoders.ffmpeg_pipe import FfmpegPipeEncoder, find_ffmpeg
from player.render.encoders.png_folder import FRAME_PATTERN, PngFolderEncoder
from player.render.encoders.pyav_encoder import PyAVEncoder, pyav_available

__all__ = [
    "ENCODERS",
    "BackgroundEncoder",
    "FRAME_PATTERN",
    "Encoder",
    "FfmpegPipeEncoder",
    "PngFolderEncoder",
    "PyAVEncoder",
    "find_ffmpeg",
    "open_encoder",
    "pyav_available",
    "wants_folder",
]
