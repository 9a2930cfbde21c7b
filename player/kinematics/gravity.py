"""Gravity feedforward: offset each setpoint by the sag a position servo shows under the arm's own weight.

A P-only position servo holding against gravity settles where ``kp * (setpoint - q) = g(q)``, the generalised
gravity force at ``q`` (for the XM430 arm: about 30 mrad at the shoulder). A time lead (``lead_s``) cannot remove
that offset, so gravity feedforward commands ``q + g(q) / kp`` instead of ``q``: the MuJoCo model gives
``g(q)`` (``mj_rne`` at zero velocity and acceleration) and each joint's servo gives ``kp`` (a ``<position>``
actuator's, or the robot file's ``gains.kp`` for a ``<motor>``/``<general>``: the model as the sim drives it,
:func:`player.kinematics.load_model`). The same model describes the real arm, so the correction holds for
Dynamixel servos at their default Position P gain.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from player.errors import RobotConfigError
from player.kinematics.actuators import joint_stiffness
from player.kinematics.floating_base import home_qpos
from player.kinematics.mjcf import load_model
from player.kinematics.robot_model import resolve_robot_joints
from player.robot import Robot


class GravityFeedforward:
    """Computes ``g(q) / kp`` per joint from the robot's MJCF model.

    Args:
        robot: The robot; each joint needs an actuator the sim can drive (see :func:`player.kinematics.resolve_joints`).

    Raises:
        RobotConfigError: A joint has no actuator the sim can drive (no ``kp`` to divide by).
    """

    def __init__(self, robot: Robot) -> None:
        self.model = load_model(robot)
        self.data = mujoco.MjData(self.model)
        # A floating base stands where IK and the sim start it: the home keyframe's pose (its tilt changes g(q)).
        self.data.qpos[:] = home_qpos(self.model)
        resolved = resolve_robot_joints(self.model, robot)
        self._qpos = resolved.qpos
        self._dof = resolved.dof
        kp = [joint_stiffness(self.model, a) for a in resolved.actuators]
        for name, k in zip(robot.joint_names, kp, strict=True):
            if not k > 0.0:
                raise RobotConfigError(
                    f"gravity feedforward needs joint {name!r}'s servo to have kp > 0, found {k}",
                    source=str(robot.model_path),
                )
        self._inv_kp = [1.0 / k for k in kp]
        self._force = np.zeros(self.model.nv)

    def offsets(self, positions: Sequence[float]) -> list[float]:
        """Setpoint offsets (rad) that cancel the gravity sag at ``positions`` (robot joint order, rad)."""
        d = self.data
        for adr, q in zip(self._qpos, positions, strict=True):
            d.qpos[adr] = q
        d.qvel[:] = 0.0
        mujoco.mj_fwdPosition(self.model, d)
        mujoco.mj_rne(self.model, d, 0, self._force)
        force = self._force
        # Plain floats: numpy scalars would leak into the commands and print as ``np.float64(...)`` in the log.
        return [float(force[dof]) * inv for dof, inv in zip(self._dof, self._inv_kp, strict=True)]


def compensated(
    frame: Callable[[float], list[float]], feedforward: GravityFeedforward, driven: Sequence[int]
) -> Callable[[float], list[float]]:
    """Wrap a full-joint-vector sampler so that the ``driven`` joints (indices) get the gravity offsets.

    Joints that only hold their present pose are left alone: they already sag where they are, and moving them
    to "where they would be without gravity" would be motion nobody asked for.
    """

    def sample(t: float) -> list[float]:
        q = frame(t)
        offsets = feedforward.offsets(q)
        for i in driven:
            q[i] += offsets[i]
        return q

    return sample
