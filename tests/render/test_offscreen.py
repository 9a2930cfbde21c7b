"""The offscreen renderer against MuJoCo's own Renderer, the ghost, the buffer check, cameras and GL errors."""

from __future__ import annotations

import math
import os

import mujoco
import numpy as np
import pytest

from player.errors import RenderError, RobotConfigError, UnknownNameError
from player.kinematics import load_model
from player.render import gl_context
from player.render.offscreen import OffscreenRenderer
from player.render.presets import DRAFT, REVIEW
from tests.render.conftest import green_pixels, psnr


def pose(robot, **degrees):
    q = np.array(robot.home, dtype=float)
    for name, value in degrees.items():
        q[robot.joint_names.index(name)] = math.radians(value)
    return q


def test_a_frame_matches_mujocos_renderer_at_the_same_state(sim_arm, reference_render):
    reference = reference_render(sim_arm, DRAFT)
    with OffscreenRenderer(load_model(sim_arm), sim_arm.joint_names, DRAFT) as renderer:
        for q in (pose(sim_arm), pose(sim_arm, base=40, elbow=30, wrist_roll=-60)):
            ours = renderer.render(q)
            theirs = reference(q)
            assert ours.shape == (360, 640, 3) and ours.dtype == np.uint8
            assert psnr(ours, theirs) > 45, "our frame differs from mujoco.Renderer's at the same joint state"
        # A different state gives a different picture (the comparison above is not of two blank frames).
        assert psnr(renderer.render(pose(sim_arm)), renderer.render(pose(sim_arm, base=40, elbow=30))) < 35


def test_ghost_pixels_only_with_a_ghost(sim_arm):
    measured = pose(sim_arm)
    commanded = pose(sim_arm, base=35, shoulder=30, elbow=40)
    with OffscreenRenderer(load_model(sim_arm), sim_arm.joint_names, DRAFT) as renderer:
        plain = renderer.render(measured)
        with_ghost = renderer.render(measured, commanded)
        assert green_pixels(plain) == 0
        assert green_pixels(with_ghost) > 500
        # The ghost is translucent: where it covers the floor, the floor still shows through (not pure ghost).
        changed = np.any(plain != with_ghost, axis=2)
        assert np.count_nonzero(changed) > 500
        ghost_rgb = np.array([0.2, 1.0, 0.45]) * 255
        assert not np.all(np.abs(with_ghost[changed].astype(float) - ghost_rgb).max(axis=1) < 3)
        # On the commanded pose itself the ghost sits on the arm; the camera's view of the world is unchanged.
        same = renderer.render(commanded, commanded)
        assert green_pixels(same) > 100


def test_commanded_only_view_is_not_black_with_a_body_tracking_camera(sim_arm):
    # A camera in targetbody mode needs mj_comPos and mj_camlight on the posed data (preview.md 1.3).
    import tempfile
    from pathlib import Path

    xml = (
        Path(sim_arm.model_path)
        .read_text()
        .replace(
            "</worldbody>",
            '<camera name="track" mode="targetbody" target="upper_arm" pos="0.6 -0.6 0.5"/></worldbody>',
        )
    )
    with tempfile.TemporaryDirectory(dir=Path(sim_arm.model_path).parent) as folder:
        path = Path(folder) / "scene_track.xml"
        path.write_text(
            xml.replace('file="arm.xml"', f'file="{Path(sim_arm.model_path).parent / "arm.xml"}"')
        )
        model = mujoco.MjModel.from_xml_path(str(path))
    with OffscreenRenderer(model, sim_arm.joint_names, DRAFT, camera="track") as renderer:
        frame = renderer.render(pose(sim_arm, base=60))
    assert frame.mean() > 20 and frame.std() > 10


def test_review_needs_the_offscreen_buffer_and_says_how_to_get_it(sim_arm):
    model = load_model(sim_arm)
    model.vis.global_.offwidth, model.vis.global_.offheight = 640, 480  # MuJoCo's default buffer
    with pytest.raises(RobotConfigError) as info:
        OffscreenRenderer(model, sim_arm.joint_names, REVIEW, source="scene.xml")
    message = str(info.value)
    assert "640x480" in message and "1280x720" in message
    assert 'offwidth="1280"' in message and 'offheight="720"' in message and message.startswith("scene.xml")
    assert "\n" not in message
    # The shipped scene declares the buffer: review renders at 720p.
    with OffscreenRenderer(load_model(sim_arm), sim_arm.joint_names, REVIEW) as renderer:
        assert renderer.render(pose(sim_arm)).shape == (720, 1280, 3)


def test_unknown_camera_and_joint(sim_arm):
    with pytest.raises(UnknownNameError) as info:
        OffscreenRenderer(load_model(sim_arm), sim_arm.joint_names, DRAFT, camera="top")
    assert "front" in str(info.value) and "free" in str(info.value)
    with pytest.raises(RobotConfigError, match="no hinge or slide joint named 'knee'"):
        OffscreenRenderer(load_model(sim_arm), ("knee",), DRAFT)


def test_free_camera_sees_another_view(sim_arm):
    q = pose(sim_arm, base=30)
    with OffscreenRenderer(load_model(sim_arm), sim_arm.joint_names, DRAFT, camera="free") as free:
        with OffscreenRenderer(load_model(sim_arm), sim_arm.joint_names, DRAFT) as front:
            assert psnr(free.render(q), front.render(q)) < 30


def test_no_gl_lists_every_value_tried(monkeypatch):
    tried = []

    def fail(backend, width, height):
        tried.append(backend)
        raise RuntimeError(f"{backend} is not here. More detail")

    monkeypatch.setattr(gl_context, "_create", fail)
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    with pytest.raises(RenderError) as info:
        gl_context.open_gl_context(640, 360)
    assert tried == ["egl", "osmesa"]
    message = str(info.value)
    assert "MUJOCO_GL=egl: egl is not here;" in message and "MUJOCO_GL=osmesa: osmesa is not here" in message
    assert "More detail" not in message
    # A value set by the user is the only one tried.
    tried.clear()
    with pytest.raises(RenderError, match="MUJOCO_GL=osmesa"):
        gl_context.open_gl_context(640, 360, environ={"MUJOCO_GL": "osmesa"})
    assert tried == ["osmesa"]
    with pytest.raises(RenderError, match="MUJOCO_GL=wgl cannot render offscreen"):
        gl_context.open_gl_context(640, 360, environ={"MUJOCO_GL": "wgl"})


def test_egl_is_what_renders_here(sim_arm):
    with OffscreenRenderer(load_model(sim_arm), sim_arm.joint_names, DRAFT) as renderer:
        assert renderer.gl_backend == (os.environ.get("MUJOCO_GL") or "egl")
