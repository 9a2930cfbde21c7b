"""Encoders: the MP4s decoded with PyAV, PNG folders read back, the ffmpeg pipe's protocol, and choosing one."""

from __future__ import annotations

import os
import stat
import sys
from pathlib import Path

import av
import numpy as np
import pytest
from PIL import Image

from player.errors import InputError, MissingDependencyError, RenderError
from player.render.encoders import (
    BackgroundEncoder,
    Encoder,
    FfmpegPipeEncoder,
    PngFolderEncoder,
    PyAVEncoder,
    choice,
    find_ffmpeg,
    open_encoder,
)


def frames(n, width=64, height=48):
    """Frames whose brightness encodes their number, so order and count can be read back."""
    return [np.full((height, width, 3), (10 + 8 * k) % 256, dtype=np.uint8) for k in range(n)]


def decode(path):
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        images = [f.to_ndarray(format="rgb24") for f in container.decode(stream)]
        return stream.codec_context.name, stream.width, stream.height, stream.average_rate, images


def test_pyav_writes_h264_with_every_frame_in_order(tmp_path):
    out = tmp_path / "clip.mp4"
    with PyAVEncoder(out, 64, 48, 30) as encoder:
        for f in frames(20):
            encoder.write(f)
    codec, width, height, rate, images = decode(out)
    assert (codec, width, height, rate) == ("h264", 64, 48, 30)
    assert len(images) == 20
    assert [round((img.mean() - 10) / 8) for img in images] == list(range(20))
    assert not list(tmp_path.glob(".*partial"))


def test_an_error_while_encoding_leaves_no_file(tmp_path):
    out = tmp_path / "clip.mp4"
    with pytest.raises(ZeroDivisionError), PyAVEncoder(out, 64, 48, 30) as encoder:
        encoder.write(frames(1)[0])
        raise ZeroDivisionError
    assert list(tmp_path.iterdir()) == []


def test_png_folder_holds_the_exact_frames(tmp_path):
    folder = tmp_path / "frames"
    with PngFolderEncoder(folder) as encoder:
        for f in frames(5):
            encoder.write(f)
    names = sorted(p.name for p in folder.iterdir())
    assert names == [f"frame_{k:05d}.png" for k in range(5)]
    for k, f in enumerate(frames(5)):
        assert np.array_equal(np.asarray(Image.open(folder / names[k])), f)
    with pytest.raises(InputError, match="already holds frame_"):
        PngFolderEncoder(folder)


FAKE_FFMPEG = """\
#!{python}
import sys
data = sys.stdin.buffer.read()
args = sys.argv[1:]
open(args[-1], "wb").write(b"fake")
open({record!r}, "w").write(" ".join(args) + "\\n" + str(len(data)))
"""


def test_ffmpeg_pipe_sends_raw_frames_and_moves_the_file_into_place(tmp_path):
    record = tmp_path / "record.txt"
    fake = tmp_path / "ffmpeg"
    fake.write_text(FAKE_FFMPEG.format(python=sys.executable, record=str(record)))
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    out = tmp_path / "clip.mp4"
    with FfmpegPipeEncoder(out, 64, 48, 25, executable=str(fake)) as encoder:
        for f in frames(7):
            encoder.write(f)
        with pytest.raises(ValueError, match="expected a"):
            encoder.write(np.zeros((10, 10, 3), np.uint8))
    args, count = record.read_text().splitlines()
    assert int(count) == 7 * 64 * 48 * 3
    assert "-s 64x48" in args and "-r 25" in args and "-pix_fmt rgb24" in args and "-c:v libx264" in args
    assert out.read_bytes() == b"fake"


def test_ffmpeg_failure_is_reported_with_its_message(tmp_path):
    fake = tmp_path / "ffmpeg"
    fake.write_text(
        f"#!{sys.executable}\nimport sys\nsys.stderr.write('Unknown encoder libx264')\nsys.exit(1)\n"
    )
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    out = tmp_path / "clip.mp4"
    with pytest.raises(RenderError, match="Unknown encoder libx264"):
        with FfmpegPipeEncoder(out, 640, 480, 25, executable=str(fake)) as encoder:
            for f in frames(200, 640, 480):  # more than a pipe buffer: the write fails once ffmpeg has exited
                encoder.write(f)
    assert not out.exists()


@pytest.mark.skipif(find_ffmpeg() is None, reason="no system ffmpeg")
def test_system_ffmpeg_writes_a_decodable_mp4(tmp_path):
    out = tmp_path / "clip.mp4"
    with FfmpegPipeEncoder(out, 64, 48, 30) as encoder:
        for f in frames(12):
            encoder.write(f)
    codec, width, height, rate, images = decode(out)
    assert (codec, width, height, rate, len(images)) == ("h264", 64, 48, 30, 12)


def test_choice(tmp_path, monkeypatch):
    assert open_encoder(f"{tmp_path}/dir/", 64, 48, 30).name == "png"
    existing = tmp_path / "existing"
    existing.mkdir()
    assert open_encoder(existing, 64, 48, 30).name == "png"
    encoder = open_encoder(tmp_path / "a.mp4", 64, 48, 30)
    assert encoder.name == "pyav"
    encoder.abort()
    with pytest.raises(InputError, match="unknown video format '.avi'"):
        open_encoder(tmp_path / "a.avi", 64, 48, 30)
    with pytest.raises(InputError, match="is a folder"):
        open_encoder(existing, 64, 48, 30, kind="pyav")
    with pytest.raises(InputError, match=r"expected a folder \(DIR/\) for PNG frames"):
        open_encoder(tmp_path / "a.mp4", 64, 48, 30, kind="png")
    # Without PyAV, the ffmpeg on PATH; with neither, an error that says what to install or to use DIR/.
    monkeypatch.setattr(choice, "pyav_available", lambda: False)
    monkeypatch.setattr(choice, "find_ffmpeg", lambda: "/usr/bin/ffmpeg")
    monkeypatch.setattr(choice, "FfmpegPipeEncoder", lambda *a: "ffmpeg pipe")
    assert open_encoder(tmp_path / "b.mp4", 64, 48, 30) == "ffmpeg pipe"
    monkeypatch.setattr(choice, "find_ffmpeg", lambda: None)
    with pytest.raises(MissingDependencyError) as info:
        open_encoder(tmp_path / "c.mp4", 64, 48, 30)
    message = str(info.value)
    assert "needs PyAV, which is not installed: pip install 'servo-player[preview]'" in message
    assert info.value.exit_code == 2  # a missing optional dependency is bad input, as everywhere
    assert "a system ffmpeg on PATH" in message and "or write PNG frames to a folder instead" in message
    assert not any(p.suffix == ".mp4" for p in Path(tmp_path).iterdir())
    assert os.listdir(existing) == []


class Recording(Encoder):
    name = "recording"

    def __init__(self, fail_at=None):
        self.path = Path("unused")
        self.frames, self.closed, self.aborted, self.fail_at = [], False, False, fail_at

    def write(self, frame):
        if len(self.frames) == self.fail_at:
            raise OSError("disk full")
        self.frames.append(int(frame[0, 0, 0]))

    def close(self):
        self.closed = True

    def abort(self):
        self.aborted = True


def test_background_encoder_keeps_order_and_finishes_the_inner_one():
    inner = Recording()
    with BackgroundEncoder(inner, depth=2) as encoder:
        for f in frames(30):
            encoder.write(f)
    assert inner.frames == [(10 + 8 * k) % 256 for k in range(30)]
    assert inner.closed and not inner.aborted and encoder.busy_s >= 0


def test_background_encoder_raises_the_inner_error_and_aborts():
    inner = Recording(fail_at=3)
    encoder = BackgroundEncoder(inner, depth=2)
    with pytest.raises(OSError, match="disk full"):
        for f in frames(40):
            encoder.write(f)
        encoder.close()
    encoder.abort()
    assert inner.aborted and not inner.closed and inner.frames == [10, 18, 26]
