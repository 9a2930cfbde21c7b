"""``player render``: MP4s decoded and checked against the run they show, logs rendered, one-line errors."""

from __future__ import annotations

import re
from pathlib import Path

import av
import numpy as np
import pytest

from player.cli import main
from player.render import gl_context, read_run_log
from player.render.encoders import choice
from player.render.hud import Hud
from player.render.presets import DRAFT
from player.robot import load_robot
from tests.render.conftest import HOLD_MOVE_HOLD, ReferenceRender, green_pixels, psnr

ANIMATIONS = Path(__file__).resolve().parents[2] / "configs" / "animations"
#: HUD band heights at 360p (see Hud): the scene is compared between them.
_HUD = Hud(640, 360, 0.0, 1.0)
SCENE = slice(_HUD._top, 360 - _HUD._bottom)


def decode(path):
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        images = [f.to_ndarray(format="rgb24") for f in container.decode(stream)]
        duration = float(stream.duration * stream.time_base) if stream.duration else None
        return stream.codec_context.name, stream.width, stream.height, stream.average_rate, duration, images


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """One simulated run logged by `play --fast`, and the same animation rendered with and without the ghost."""
    folder = tmp_path_factory.mktemp("render")
    anim = folder / "hold_move_hold.yaml"
    anim.write_text(HOLD_MOVE_HOLD)
    log = folder / "run.csv"
    assert main(["play", str(anim), "--fast", "--quiet", "--log", str(log)]) == 0
    ghost, plain = folder / "ghost.mp4", folder / "plain.mp4"
    assert main(["render", str(anim), "--out", str(ghost), "--ghost", "--quiet"]) == 0
    assert main(["render", str(anim), "--out", str(plain), "--quiet"]) == 0
    return {"anim": anim, "log": log, "ghost": decode(ghost), "plain": decode(plain), "folder": folder}


def test_the_mp4_is_h264_at_the_preset_size_and_rate_with_duration_x_fps_frames(made):
    for video in (made["ghost"], made["plain"]):
        codec, width, height, rate, duration, images = video
        assert (codec, width, height, rate) == ("h264", 640, 360, 30)
        assert len(images) == 60  # 2 s x 30 fps
        assert duration == pytest.approx(2.0, abs=1 / 30)


def test_frames_change_while_the_arm_moves_and_not_while_it_holds(made):
    log = read_run_log(made["log"])
    images = made["plain"][-1]

    def at_rest(t0, t1):  # from the log: the measured arm did not move in [t0, t1]
        rows = (log.times >= t0) & (log.times <= t1)
        return float(np.ptp(log.measured[rows], axis=0).max()) < 2e-4

    def change(k):
        return float(np.abs(images[k + 1][SCENE].astype(int) - images[k][SCENE].astype(int)).mean())

    # (the arm sags under gravity from its start pose, settling over the first ~0.4 s)
    assert at_rest(0.45, 0.7) and at_rest(1.6, 2.0)
    holding = [change(k) for k in (*range(14, 20), *range(49, 59))]  # t = 0.47-0.67 s and 1.63-1.97 s
    moving = [change(k) for k in range(24, 38)]  # t = 0.8-1.27 s
    # Mean change per pixel: the arm fills a small part of the frame, and H.264 leaves a held picture unchanged.
    assert max(holding) < 0.05, holding
    assert min(moving) > 10 * max(max(holding), 0.005), moving


def test_ghost_pixels_with_ghost_and_none_without(made):
    ghost, plain = made["ghost"][-1], made["plain"][-1]
    assert all(green_pixels(img[SCENE]) == 0 for img in plain)
    assert all(green_pixels(img[SCENE]) > 200 for img in ghost[25:36])  # commanded runs ahead while moving


@pytest.fixture
def reference():
    render = ReferenceRender(load_robot(None), DRAFT)
    yield render
    render.close()


def test_a_video_frame_matches_a_direct_render_of_the_state_the_log_recorded(made, reference):
    # The oracle: `play --fast` logged the run; its measured state at frame k's time, rendered by mujoco.Renderer.
    log = read_run_log(made["log"])
    images = made["plain"][-1]
    for k in (5, 30, 55):
        t = k / 30
        state = np.array([np.interp(t, log.times, log.measured[:, j]) for j in range(len(log.joint_names))])
        expected = reference(state)
        assert psnr(images[k][SCENE], expected[SCENE]) > 32, k
        other = reference(np.array([np.interp(t + 0.2, log.times, log.measured[:, j]) for j in range(6)]))
        if k == 30:  # mid-move: a state 0.2 s away is visibly another picture
            assert psnr(images[k][SCENE], other[SCENE]) < psnr(images[k][SCENE], expected[SCENE]) - 6


def test_rendering_a_recorded_log(made, capsys):
    out = made["folder"] / "from_log.mp4"
    capsys.readouterr()
    assert main(["render", "--log", str(made["log"]), "--out", str(out), "--ghost", "--end", "1.5"]) == 0
    printed = capsys.readouterr().out
    assert "45 frames" in printed and "ms per frame: render" in printed
    codec, width, height, rate, duration, images = decode(out)
    assert (codec, len(images)) == ("h264", 45)
    # The same run, rendered from its log or simulated anew, shows the same arm (the sim is deterministic).
    for k in (10, 30, 44):
        assert psnr(images[k][SCENE], made["ghost"][-1][k][SCENE]) > 35


def test_png_frames_into_a_folder(made):
    folder = made["folder"] / "frames"
    assert main(["render", str(made["anim"]), "--out", f"{folder}/", "--end", "0.5", "--quiet"]) == 0
    assert len(list(folder.glob("frame_*.png"))) == 15


def test_no_gl_is_one_line_naming_what_was_tried(made, capsys, monkeypatch):
    def fail(backend, width, height):
        raise RuntimeError(f"no {backend} here")

    monkeypatch.setattr(gl_context, "_create", fail)
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    out = made["folder"] / "none.mp4"
    assert main(["render", str(made["anim"]), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("player render: error: no offscreen OpenGL available")
    assert "MUJOCO_GL=egl: no egl here" in err and "MUJOCO_GL=osmesa: no osmesa here" in err
    assert not out.exists()


def test_no_encoder_is_one_line_with_the_ways_out(made, capsys, monkeypatch):
    monkeypatch.setattr(choice, "pyav_available", lambda: False)
    monkeypatch.setattr(choice, "find_ffmpeg", lambda: None)
    out = made["folder"] / "none.mp4"
    assert (
        main(["render", str(made["anim"]), "--out", str(out), "--end", "0.2"]) == 2
    )  # a missing optional dependency is exit 2, as everywhere
    err = capsys.readouterr().err
    assert (
        err.count("\n") == 1
        and "needs PyAV" in err
        and "system ffmpeg" in err
        and "servo-player[preview]" in err
        and "--out DIR/" in err
    )
    assert not out.exists()


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["render", "--out", "x.mp4"], "expected an animation file (ANIM), or --log RUN.csv"),
        (["render", "{anim}", "--out", "x.avi"], "unknown video format '.avi'"),
        (["render", "{anim}", "--out", "x.mp4", "--fps", "0"], "--fps: expected a frame rate"),
        (
            ["render", "{anim}", "--out", "x.mp4", "--camera", "top"],
            "unknown camera 'top'; expected one of: front, free",
        ),
        (["render", "{anim}", "--out", "x.mp4", "--start", "5"], "--start"),
        (["render", "{anim}", "--out", "{anim}"], "is a file this command reads"),
        (["render", "--log", "{anim}", "--out", "x.mp4"], "no 't' column"),
        (["render", "{anim}", "--out", "/nonexistent/x.mp4"], "does not exist"),
    ],
)
def test_bad_input_is_exit_2_with_one_line(made, capsys, monkeypatch, argv, expected):
    monkeypatch.chdir(made["folder"])
    code = main([a.format(anim=made["anim"]) for a in argv])
    err = capsys.readouterr().err
    assert code == 2, err
    assert expected in err and err.count("\n") == 1


def test_help_teaches(capsys):
    with pytest.raises(SystemExit):
        main(["render", "--help"])
    out = capsys.readouterr().out
    for text in (
        "--ghost",
        "--preset",
        "draft 640x360",
        "review 1280x720",
        "examples:",
        "MUJOCO_GL",
        "[preview]",
    ):
        assert text in out


@pytest.mark.slow
def test_the_readme_command_on_the_demo(tmp_path, capsys):
    out = tmp_path / "demo.mp4"
    assert main(["render", str(ANIMATIONS / "demo.yaml"), "--out", str(out), "--ghost"]) == 0
    assert len(decode(out)[-1]) == 360


def test_review_on_a_model_without_the_offscreen_buffer_is_one_line_exit_2(made, capsys):
    # A robot whose scene is the shipped one minus the <global offwidth/offheight> attributes.
    root = Path(__file__).resolve().parents[2]
    scene = (root / "sim" / "scene.xml").read_text()
    scene = scene.replace(' offwidth="1280" offheight="720"', "").replace(
        'file="arm.xml"', f'file="{root / "sim" / "arm.xml"}"'
    )
    folder = made["folder"]
    (folder / "scene_small.xml").write_text(scene)
    robot = re.sub(
        r"(?m)^model: .*$",
        f"model: {folder / 'scene_small.xml'}",
        (root / "configs" / "robots" / "sim_arm.yaml").read_text(),
    )
    assert "scene_small.xml" in robot
    (folder / "robot_small.yaml").write_text(robot)
    argv = ["render", str(made["anim"]), "--robot", str(folder / "robot_small.yaml"), "--preset", "review"]
    assert main([*argv, "--out", str(folder / "r.mp4")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "640x480" in err and 'offwidth="1280"' in err and "scene_small.xml" in err
