"""The default free camera keeps the whole motion in frame (a raised arm no longer leaves the picture)."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from player.render.framing import frame_reach, reach_sphere

#: A tall two-link arm with no cameras: at qpos0 it lies along +x; raised, it points straight up 1.2 m.
ARM = """<mujoco>
  <worldbody>
    <geom type="plane" size="0 0 1"/>
    <body name="base"><geom type="cylinder" size="0.05 0.05"/>
      <body name="upper" pos="0 0 0.1"><joint name="shoulder" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0.6 0 0" size="0.03"/>
        <body name="fore" pos="0.6 0 0"><joint name="elbow" axis="0 1 0"/>
          <geom type="capsule" fromto="0 0 0 0.6 0 0" size="0.03"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>"""


def model_and_motion():
    model = mujoco.MjModel.from_xml_string(ARM)
    adr = np.array([model.jnt_qposadr[j] for j in range(model.njnt)])
    s = np.linspace(0.0, 1.0, 200)[:, None]
    motion = np.hstack([-s * math.pi / 2, 0.0 * s])  # the shoulder raises the straight arm to vertical
    return model, adr, motion


def camera_pose(camera: mujoco.MjvCamera) -> tuple[np.ndarray, np.ndarray]:
    """A free camera's position and viewing direction (MuJoCo's convention: azimuth, elevation in degrees)."""
    az, el = math.radians(camera.azimuth), math.radians(camera.elevation)
    forward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    return np.asarray(camera.lookat) - camera.distance * forward, forward


def worst_view_angle(model, adr, motion, camera) -> float:
    """Largest angle (rad) off the view axis of any geom's bounding sphere, over the motion."""
    position, forward = camera_pose(camera)
    data = mujoco.MjData(model)
    worst = 0.0
    for row in motion:
        data.qpos[adr] = row
        mujoco.mj_kinematics(model, data)
        for g in range(model.ngeom):
            if model.geom_bodyid[g] == 0:
                continue
            ray = data.geom_xpos[g] - position
            distance = float(np.linalg.norm(ray))
            off_axis = math.acos(np.clip(ray @ forward / distance, -1, 1))
            worst = max(worst, off_axis + math.asin(min(1.0, model.geom_rbound[g] / distance)))
    return worst


def test_the_framed_camera_sees_every_pose_where_mujocos_default_does_not():
    model, adr, motion = model_and_motion()
    half_fov = math.radians(model.vis.global_.fovy) / 2
    default = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(model, default)
    assert worst_view_angle(model, adr, motion, default) > half_fov  # the raised arm leaves MuJoCo's view
    framed = mujoco.MjvCamera()
    frame_reach(model, adr, motion, framed)
    assert framed.type == mujoco.mjtCamera.mjCAMERA_FREE
    assert worst_view_angle(model, adr, motion, framed) <= half_fov


def test_the_sphere_holds_every_geom_of_every_pose_and_is_not_loose():
    model, adr, motion = model_and_motion()
    centre, radius = reach_sphere(model, adr, motion)
    data = mujoco.MjData(model)
    farthest = 0.0
    for row in motion[::10]:
        data.qpos[adr] = row
        mujoco.mj_kinematics(model, data)
        for g in range(1, model.ngeom):  # geom 0 is the world's plane
            farthest = max(farthest, float(np.linalg.norm(data.geom_xpos[g] - centre)) + model.geom_rbound[g])
    assert farthest <= radius + 1e-9
    assert radius < 1.5 * farthest  # the AABB-centred sphere is not much larger than needed


def test_the_renderer_frames_the_motion_only_when_no_camera_was_named_and_there_is_no_front():
    import pytest

    from player.kinematics import load_model
    from player.render.offscreen import OffscreenRenderer
    from player.render.presets import DRAFT
    from player.robot import load_robot

    model, _, motion = model_and_motion()
    try:
        with OffscreenRenderer(model, ("shoulder", "elbow"), DRAFT) as renderer:
            assert renderer.frames_motion
            before = np.array(renderer._camera.lookat)
            renderer.frame_motion(motion)
            assert not np.allclose(renderer._camera.lookat, before)  # it moved to the motion's sphere
        with OffscreenRenderer(
            mujoco.MjModel.from_xml_string(ARM), ("shoulder", "elbow"), DRAFT, camera="free"
        ) as renderer:
            assert not renderer.frames_motion  # `--camera free` asks for MuJoCo's own view
        robot = load_robot()
        with OffscreenRenderer(load_model(robot), robot.joint_names, DRAFT) as renderer:
            assert not renderer.frames_motion  # the shipped scene's `front` camera stays the default
    except Exception as exc:  # no offscreen OpenGL here
        if type(exc).__name__ == "RenderError":
            pytest.skip(reason=f"no offscreen OpenGL: {exc}")
        raise
