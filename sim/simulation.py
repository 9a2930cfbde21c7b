"""ArmSimulation: the thin owner of a MuJoCo model and its state, seen through a robot's joints.

Shared by the sim backend (``sim/backend.py``, stepped once per control tick) and the Dynamixel bus emulator
(``sim/bus``, stepped in wall-clock time). Everything is SI: radians, rad/s, N m, seconds. Joint and actuator
indices are resolved once here so that the per-tick methods do no name lookups and no Python loops over joints.

Every joint is driven by a position servo that MuJoCo computes in C at every physics step: a ``<position>``
actuator, or a ``<motor>``/``<general>`` rewritten at load into the PD of the robot file's ``gains``,
``tau = g * clamp((kp (target - q) - kd qdot) / g, force range)`` (see :mod:`player.kinematics.actuators`).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from player.kinematics import HOME_KEYFRAME, drive_with_gains, joint_stiffness, load_mjcf, resolve_joints
from player.robot import PdGains, Robot

__all__ = ["HOME_KEYFRAME", "ArmSimulation"]


class ArmSimulation:
    """A MuJoCo robot driven by one position servo per joint (see the module docstring).

    Args:
        model_path: The MJCF file (usually ``sim/scene.xml``).
        joint_names: The robot's joints, in the order of every tuple taken or returned here.
        initial_positions: Start pose (rad) in ``joint_names`` order; ``None`` starts from the ``home`` keyframe
            (or the model's reference pose when it has none). Actuator setpoints start at the same pose.
        timestep: Physics step (s); ``None`` keeps the model's ``<option timestep>``.
        actuator_names: The actuator of each joint (default: named like the joint).
        gains: Each joint's PD gains (None: its actuator is a position servo), applied when the model is loaded
            here from ``model_path``.
        model: An already prepared model (:func:`player.kinematics.load_model`, which applies the robot file's
            gains and ``base``); ``model_path`` is then only named in messages. It becomes this simulation's own
            (``timestep`` and torque-off edit it).
        robot_source: The robot file the names come from, named (with the joint's field) in errors.

    Raises:
        RobotConfigError: When the model does not load, or lacks a hinge/slide joint or an actuator for one of
            ``joint_names``, or an actuator is not one the sim can drive (the message names the joint, the
            actuator and the model file).
    """

    def __init__(
        self,
        model_path: str | os.PathLike[str],
        joint_names: Sequence[str],
        initial_positions: Sequence[float] | None = None,
        *,
        timestep: float | None = None,
        actuator_names: Sequence[str] | None = None,
        gains: Sequence[PdGains | None] | None = None,
        model: mujoco.MjModel | None = None,
        robot_source: str | None = None,
    ) -> None:
        self.model_path = Path(model_path)
        self.joint_names = tuple(joint_names)
        if actuator_names is None:
            actuator_names = self.joint_names
        if model is None:
            model = load_mjcf(self.model_path)
            if gains is not None:
                drive_with_gains(model, self.joint_names, actuator_names, gains)
        self.model = model
        if timestep is not None:
            if not timestep > 0.0:
                raise ValueError(f"`timestep` must be positive, found {timestep}")
            self.model.opt.timestep = timestep
        self.data = mujoco.MjData(self.model)
        qpos_adr, dof_adr, actuators = resolve_joints(
            self.model,
            str(self.model_path),
            self.joint_names,
            actuator_names,
            gains=gains,
            robot_source=robot_source,
        )
        self._qpos_adr = np.asarray(qpos_adr, dtype=int)
        self._dof_adr = np.asarray(dof_adr, dtype=int)
        self._qpos_index = _as_index(qpos_adr)
        self._dof_index = _as_index(dof_adr)
        self._ctrl_index = _as_index(actuators)
        self._actuators = np.asarray(actuators, dtype=int)
        # Position servo: force = gain * ctrl + bias1 * length + bias2 * velocity, with length = gear * q and
        # ctrl = gear * target (MuJoCo's <position> semantics). Limp = all three zero.
        self._gain = self.model.actuator_gainprm[self._actuators, 0].copy()
        self._bias = self.model.actuator_biasprm[self._actuators, 1:3].copy()
        self._gear = self.model.actuator_gear[self._actuators, 0].copy()
        self._geared = bool(np.any(self._gear != 1.0))  # else ctrl is the target itself: no per-tick product
        self._stiffness = tuple(joint_stiffness(self.model, int(a)) for a in self._actuators)
        self._remainder = 0.0
        self.reset(initial_positions)

    @property
    def timestep(self) -> float:
        """The physics step (s)."""
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        """Simulated time since the start (s)."""
        return float(self.data.time)

    def reset(self, positions: Sequence[float] | None = None) -> None:
        """Go back to time 0, at rest at ``positions`` (rad) or the ``home`` keyframe when ``None``."""
        key = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, HOME_KEYFRAME)
        if key >= 0:
            mujoco.mj_resetDataKeyframe(self.model, self.data, key)
        else:
            mujoco.mj_resetData(self.model, self.data)
        if positions is not None:
            self.data.qpos[self._qpos_index] = self._vector(positions, "positions")
        self.data.qvel[:] = 0.0
        self._set_ctrl(self.data.qpos[self._qpos_index])
        self.data.time = 0.0
        self._remainder = 0.0
        mujoco.mj_forward(self.model, self.data)

    @classmethod
    def for_robot(
        cls,
        robot: Robot,
        initial_positions: Sequence[float] | None = None,
        *,
        timestep: float | None = None,
    ) -> ArmSimulation:
        """The simulation of ``robot``, starting at ``initial_positions`` (rad; the home keyframe when None).

        Its model is :func:`player.kinematics.load_model`'s (the robot file's gains and ``base``), with the robot's
        joints and actuators.

        Raises:
            RobotConfigError: As the constructor.
        """
        from player.kinematics import load_model

        return cls(
            robot.model_path,
            robot.joint_names,
            initial_positions,
            timestep=timestep,
            actuator_names=[j.actuator for j in robot.joints],
            gains=[j.gains for j in robot.joints],
            model=load_model(robot),
            robot_source=robot.source,
        )

    def set_targets(self, positions: Sequence[float]) -> None:
        """Set the servo setpoints (rad; m for a slide), one per joint.

        MuJoCo clamps them to the control range (the joint range for an actuator driven through gains).
        """
        self._set_ctrl(positions)

    def _set_ctrl(self, positions: Sequence[float] | np.ndarray) -> None:
        if self._geared:
            self.data.ctrl[self._ctrl_index] = self._gear * np.asarray(positions, dtype=float)
        else:
            self.data.ctrl[self._ctrl_index] = positions

    def targets(self) -> tuple[float, ...]:
        """The present setpoints (rad; m)."""
        ctrl = self.data.ctrl[self._ctrl_index]
        return tuple((ctrl / self._gear if self._geared else ctrl).tolist())

    def stiffness(self) -> tuple[float, ...]:
        """Each joint servo's stiffness at the joint (N m/rad; N/m): ``kp`` of its ``<position>`` or its ``gains``."""
        return self._stiffness

    def set_limp(self, index: int, limp: bool) -> None:
        """Torque off (``limp=True``) or on for the joint at ``index``: a limp actuator exerts no force.

        The joint keeps its passive damping and armature (the gearbox), so a limp joint falls under gravity at a
        bounded speed. Switching torque back on makes the servo pull towards its present setpoint.
        """
        actuator = self._actuators[index]
        scale = 0.0 if limp else 1.0
        self.model.actuator_gainprm[actuator, 0] = scale * self._gain[index]
        self.model.actuator_biasprm[actuator, 1:3] = scale * self._bias[index]

    def is_limp(self, index: int) -> bool:
        """Whether the joint at ``index`` has its torque off."""
        return bool(self.model.actuator_gainprm[self._actuators[index], 0] == 0.0)

    def set_positions(self, positions: Sequence[float], indices: Sequence[int] | None = None) -> None:
        """Teleport joints to ``positions`` (rad) at rest, e.g. a hand moving a limp joint.

        Args:
            positions: New positions, one per entry of ``indices`` (or per joint when ``indices`` is None).
            indices: Joint indices (into ``joint_names``) the positions are for; ``None`` means all joints.
        """
        if indices is None:
            self.data.qpos[self._qpos_index] = self._vector(positions, "positions")
            self.data.qvel[self._dof_index] = 0.0
        else:
            chosen = np.asarray(indices, dtype=int)
            self.data.qpos[self._qpos_adr[chosen]] = positions
            self.data.qvel[self._dof_adr[chosen]] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def step(self, duration: float) -> None:
        """Advance the physics by ``duration`` seconds in whole steps; the fraction of a step left is carried.

        Never sleeps: pacing (real time or as fast as possible) is the caller's business.
        """
        total = duration + self._remainder
        steps = int(total / self.model.opt.timestep + 1e-9)
        self._remainder = total - steps * self.model.opt.timestep
        if steps > 0:
            mujoco.mj_step(self.model, self.data, steps)

    def positions(self) -> tuple[float, ...]:
        """Joint positions (rad)."""
        return tuple(self.data.qpos[self._qpos_index].tolist())

    def velocities(self) -> tuple[float, ...]:
        """Joint velocities (rad/s)."""
        return tuple(self.data.qvel[self._dof_index].tolist())

    def efforts(self) -> tuple[float, ...]:
        """Joint torques (N m; N): the actuators' force after the force-range clamp (stall torque) times the gear."""
        force = self.data.actuator_force[self._ctrl_index]
        return tuple((force * self._gear if self._geared else force).tolist())

    def site_pose(self, site: str) -> tuple[np.ndarray, np.ndarray]:
        """Pose of the site called ``site`` in the world frame: ``(position (3,), quat_wxyz (4,))``.

        Raises:
            KeyError: When the model has no such site.
        """
        site_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, site)
        if site_id < 0:
            raise KeyError(site)
        position = self.data.site_xpos[site_id].copy()
        quat_wxyz = np.empty(4)
        mujoco.mju_mat2Quat(quat_wxyz, self.data.site_xmat[site_id])
        position.setflags(write=False)
        quat_wxyz.setflags(write=False)
        return position, quat_wxyz

    def _vector(self, values: Sequence[float], name: str) -> np.ndarray:
        array = np.asarray(values, dtype=float)
        if array.shape != (len(self.joint_names),):
            raise ValueError(f"`{name}` must have {len(self.joint_names)} values, found shape {array.shape}")
        return array


def _as_index(addresses: Sequence[int]) -> slice | np.ndarray:
    """A slice when the addresses are consecutive (cheapest to index), else an index array."""
    if addresses and list(addresses) == list(range(addresses[0], addresses[0] + len(addresses))):
        return slice(addresses[0], addresses[0] + len(addresses))
    return np.asarray(addresses, dtype=int)
