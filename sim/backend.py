"""SimBackend: the MuJoCo arm behind the player's Backend interface.

Each :meth:`SimBackend.send` writes the setpoints to the joints' position servos and advances the physics by one
control tick (``dt``) in a few substeps, in one ``mj_step`` call. It never sleeps: the playback clock decides
whether that happens in real time or as fast as possible.

The model is the robot's as :func:`player.kinematics.load_model` prepares it: a ``<motor>``/``<general>``
actuator is driven through the PD of the joint's ``gains`` (``tau = g * clamp((kp (target - q) - kd qdot) / g,
force range)``, computed by MuJoCo in C at every physics step), and ``base: fixed`` welds a floating base at its
home pose. A floating base (the default) moves with the physics.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

from player.backends.base import Backend, Capabilities, JointState
from player.errors import BackendError, NotSupportedError, UnknownNameError
from player.robot import Robot
from sim.simulation import ArmSimulation

#: The end-effector site every arm model provides.
TOOL_SITE = "tool"


class SimBackend(Backend):
    """The simulated arm described by ``robot`` (its ``model_path`` MJCF).

    Args:
        robot: The robot description; its joints name the MJCF joints and actuators.
        dt: Control tick (s): how much simulated time each :meth:`send` advances.
        initial_positions: Start pose (rad, robot joint order); ``None`` starts at ``robot.home``.
        view: Open MuJoCo's interactive viewer (needs a display) and refresh it on every send.
        substeps: Physics steps per tick; ``None`` picks the number that keeps the model's timestep (2 ms for
            the shipped arm) as closely as possible. The physics timestep becomes ``dt / substeps`` exactly, so
            every tick advances exactly ``dt``.

    Raises:
        RobotConfigError: The model does not load or lacks a joint or actuator the robot names, or an actuator
            is not one the sim can drive (see :func:`player.kinematics.resolve_joints`).
        NotSupportedError: ``view=True`` where there is no display.
        ValueError: ``dt`` or ``substeps`` not positive, or ``initial_positions`` of the wrong length.
    """

    def __init__(
        self,
        robot: Robot,
        *,
        dt: float = 0.01,
        initial_positions: Sequence[float] | None = None,
        view: bool = False,
        substeps: int | None = None,
    ) -> None:
        if not dt > 0.0:
            raise ValueError(f"`dt` must be positive, found {dt}")
        if substeps is not None and substeps < 1:
            raise ValueError(f"`substeps` must be at least 1, found {substeps}")
        if view:
            _require_display()
        self.robot = robot
        self.joint_names = robot.joint_names
        self.dt = float(dt)
        self._fixed_substeps = substeps
        start = robot.home if initial_positions is None else tuple(initial_positions)
        self.simulation = ArmSimulation.for_robot(robot, start)
        self._model_timestep = self.simulation.timestep
        self.substeps = 1
        self._apply_tick_period()
        self._model = self.simulation.model
        self._data = self.simulation.data
        self._view = view
        self._viewer: Any = None
        self._ticks = 0
        self._closed = False

    #: The simulated world moves only when sent a setpoint: one tick per send.
    steps_when_sent = True
    #: It measures and goes limp; it has no current-based compliant mode and no watchdog (it never runs away).
    capabilities = Capabilities(measures_position=True, can_go_limp=True, compliant=False, watchdog=False)
    description = "the simulated arm"

    def set_tick_period(self, dt: float) -> None:
        """Advance ``dt`` of simulated time per send from now on (the substeps follow, as in the constructor).

        Raises:
            ValueError: ``dt`` is not positive.
        """
        super().set_tick_period(dt)
        self._apply_tick_period()

    def _apply_tick_period(self) -> None:
        substeps = self._fixed_substeps
        if substeps is None:
            substeps = max(1, round(self.dt / self._model_timestep))
        self.substeps = int(substeps)
        self.simulation.model.opt.timestep = self.dt / self.substeps

    @property
    def timestep(self) -> float:
        """The physics timestep (s): ``dt / substeps``."""
        return self.simulation.timestep

    def open(self) -> None:
        """Open the viewer when asked for (the simulation itself is ready from construction)."""
        if self._closed:
            raise BackendError("the sim backend is closed")
        if self._view and self._viewer is None:
            import mujoco.viewer  # a submodule that `import mujoco` does not load

            try:
                self._viewer = mujoco.viewer.launch_passive(self._model, self._data)
            except Exception as exc:  # GLFW / OpenGL failures differ by platform
                raise NotSupportedError(
                    f"--view needs a display: the MuJoCo viewer did not open ({exc})"
                ) from exc

    def read(self) -> JointState:
        """Measured joint positions (rad) and velocities (rad/s)."""
        return JointState(self.simulation.positions(), self.simulation.velocities())

    def send(self, positions: Sequence[float]) -> None:
        """Set the setpoints (rad) and advance the physics by ``dt`` (``substeps`` steps, no sleep).

        Raises:
            BackendError: A setpoint is not finite (MuJoCo would silently reset the simulation), or the backend
                is closed.
        """
        if self._closed:
            raise BackendError("the sim backend is closed")
        if not all(map(math.isfinite, positions)):
            raise BackendError(f"non-finite setpoint for the sim arm: {tuple(positions)}")
        self.simulation.set_targets(positions)
        mujoco.mj_step(self._model, self._data, self.substeps)
        self._ticks += 1
        viewer = self._viewer
        if viewer is not None and viewer.is_running():
            viewer.sync()

    def set_torque(self, enabled: bool, joints: Sequence[str] | None = None) -> None:
        """Switch torque on or off; a joint with torque off is limp (it falls under gravity, damped).

        Switching torque on makes the joint hold where it is now (its setpoint is reset to the present position),
        as a servo does, rather than jump back to a stale setpoint.

        Raises:
            UnknownNameError: A name in ``joints`` is not one of the robot's joints.
        """
        names = self.joint_names if joints is None else tuple(joints)
        indices = []
        for name in names:
            if name not in self.joint_names:
                raise UnknownNameError("joint", name, self.joint_names, source=self.robot.source)
            indices.append(self.joint_names.index(name))
        if enabled:
            targets = list(self.simulation.targets())
            present = self.simulation.positions()
            for index in indices:
                if self.simulation.is_limp(index):
                    targets[index] = present[index]
            self.simulation.set_targets(targets)
        for index in indices:
            self.simulation.set_limp(index, not enabled)

    def close(self) -> None:
        """Close the viewer. Safe to call more than once; the simulation just stops."""
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
        self._closed = True

    def stats(self) -> dict[str, float]:
        """Ticks sent and simulated time (s)."""
        return {"ticks": float(self._ticks), "sim_time_s": self.simulation.time}

    def tool_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Pose of the ``tool`` site in the world frame: ``(position (3,), quat_wxyz (4,))``, read-only."""
        return self.simulation.site_pose(TOOL_SITE)


def _require_display() -> None:
    """Raise NotSupportedError where the viewer cannot open a window (Linux without X11 or Wayland)."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise NotSupportedError(
            "--view needs a display: neither DISPLAY nor WAYLAND_DISPLAY is set "
            "(run on a desktop session or with `ssh -X`; without --view the arm plays the same, unseen)"
        )
