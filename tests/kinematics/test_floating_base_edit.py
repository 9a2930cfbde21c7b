"""base: fixed edits the model exactly: the robot's free joint removed at its home pose, loose objects left free."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from player.kinematics import home_qpos, load_model
from player.kinematics.floating_base import floating_bases
from player.robot import parse_robot

#: An unnamed free joint under a body given by Euler angles, no home keyframe, another keyframe, and a loose ball.
MODEL = """
<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body name="ball" pos="1 0 0.5"><freejoint name="ball"/><geom type="sphere" size="0.05"/></body>
    <body name="torso" pos="0.2 0.1 0.8" euler="0.1 0.2 0.3">
      <freejoint/>
      <geom type="box" size="0.1 0.1 0.1"/>
      <body name="arm" pos="0 0.15 0">
        <joint name="shoulder" axis="0 1 0" range="-1 1"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.02"/>
        <site name="hand" pos="0 0 -0.2"/>
      </body>
    </body>
  </worldbody>
  <actuator><position name="shoulder" joint="shoulder" kp="10"/></actuator>
  <keyframe><key name="crouch" qpos="1 0 0.5 1 0 0 0  0.2 0.1 0.8 1 0 0 0  0.4" qvel="0 0 0 0 0 0 0 0 0 0 0 0 0.1"/></keyframe>
</mujoco>
"""


def robot(tmp_path: Path, base: str):
    (tmp_path / "m.xml").write_text(MODEL)
    doc = {
        "version": 1,
        "model": "m.xml",
        "base": base,
        "joints": {
            "shoulder": {
                "limits": {"lower": -50, "upper": 50, "velocity": 90, "acceleration": 500},
                "home": 0,
            }
        },
    }
    return parse_robot(doc, str(tmp_path / "r.yaml"), base_dir=tmp_path)


def test_only_the_free_joint_carrying_the_robot_is_held_at_qpos0_without_a_home_key(tmp_path: Path) -> None:
    floating = load_model(robot(tmp_path, "floating"))
    fixed = load_model(robot(tmp_path, "fixed"))
    assert len(floating_bases(floating, ["shoulder"])) == 1
    assert (floating.nq, fixed.nq, fixed.nv) == (15, 8, 7)  # the ball keeps its 7 + 6, the shoulder 1
    assert int(fixed.jnt_type[0]) == int(mujoco.mjtJoint.mjJNT_FREE)  # the ball
    d_floating, d_fixed = mujoco.MjData(floating), mujoco.MjData(fixed)
    d_floating.qpos[:] = home_qpos(floating)  # no home keyframe: qpos0
    mujoco.mj_kinematics(floating, d_floating)
    mujoco.mj_kinematics(fixed, d_fixed)
    for name in ("torso", "arm"):
        a = mujoco.mj_name2id(floating, mujoco.mjtObj.mjOBJ_BODY, name)
        b = mujoco.mj_name2id(fixed, mujoco.mjtObj.mjOBJ_BODY, name)
        np.testing.assert_allclose(d_fixed.xpos[b], d_floating.xpos[a], atol=1e-12)
        np.testing.assert_allclose(d_fixed.xmat[b], d_floating.xmat[a], atol=1e-12)  # the Euler angles kept
    # Every keyframe lost the held joint's 7 qpos and 6 qvel values, and kept the rest in order.
    np.testing.assert_array_equal(fixed.key_qpos[0], [1, 0, 0.5, 1, 0, 0, 0, 0.4])
    np.testing.assert_array_equal(fixed.key_qvel[0], [0, 0, 0, 0, 0, 0, 0.1])
