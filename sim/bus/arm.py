"""The emulated servos' bodies: robot joints simulated by MuJoCo, stepped in wall-clock time.

Joint ``i`` of the robot file is servo ``joints[i].servo``. The mapping is the exact inverse of how the player reads a
real servo: ``joint_rad = direction * (pulses - 2048) * 2*pi/4096 + offset_rad`` with Drive Mode 0 and Homing
Offset 0, so the servo's shaft angle is ``(joint_rad - offset_rad) * direction``.

Operating modes. Position-type modes (3, 4, 5) and velocity mode (1) give the servo's target angle; current (0)
and PWM (16) modes give a torque, applied through the simulation's position servo as the setpoint ``q + tau /
kp`` (``kp``: the joint servo's stiffness, :meth:`sim.simulation.ArmSimulation.stiffness`, which is the robot
file's ``gains.kp`` for a ``<motor>``/``<general>`` actuator; 18.9 N m/rad, ``arm.xml``'s, for a plant that does
not say), so the joint accelerates under that torque (plus gravity and the stops).

Mechanical stops. The simulation clamps an actuator's setpoint to its joint's range, so a goal beyond a stop would
cost no effort there; a real servo pushes towards the goal it was given. Where the stops are known (``stops``),
the effort a servo reports is the simulation's plus its position controller's push beyond the stop, ``K (goal -
stop)`` with ``K`` from its Position P Gain (``arm.xml``: P = 800 is 18.9 N m/rad), saturated at the stall torque;
the servo turns that into Present Current, heat and, when it lasts, an Overload shutdown (:mod:`sim.bus.servo`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

from player.errors import InputError
from player.robot import Robot
from sim.bus.models import BAUD_RATES, MODELS
from sim.bus.registers import Reg
from sim.bus.servo import Servo

#: The longest physics step taken at once; a stalled emulator slows simulated time instead of jumping.
MAX_STEP_S = 0.05
#: Position controller stiffness per unit of KPP = Position P Gain / 128 (arm.xml: P 800 -> kp 18.9 N m/rad).
NM_PER_RAD_PER_KPP = 18.9 / (800 / 128)
#: The simulation's position actuators (arm.xml kp) when the plant does not give its own (``stiffness()``): a
#: torque tau is applied through them as setpoint q + tau/kp.
PLANT_KP_NM_PER_RAD = 18.9


class Plant(Protocol):
    """What the emulator needs from a simulation (``sim.simulation.ArmSimulation`` satisfies it)."""

    def set_targets(self, positions: Sequence[float]) -> None:
        """Set actuator setpoints (rad)."""

    def set_limp(self, index: int, limp: bool) -> None:
        """Torque off or on for one joint."""

    def set_positions(self, positions: Sequence[float], indices: Sequence[int] | None = None) -> None:
        """Teleport joints (rad)."""

    def step(self, duration: float) -> None:
        """Advance by ``duration`` seconds."""

    def positions(self) -> tuple[float, ...]:
        """Joint positions (rad)."""

    def velocities(self) -> tuple[float, ...]:
        """Joint velocities (rad/s)."""

    def efforts(self) -> tuple[float, ...]:
        """Actuator torques (N m)."""


class Hand(Protocol):
    """Something that moves limp joints (see :class:`sim.bus.hand.ScriptedHand`)."""

    def positions(self, now: float, limp: Sequence[bool]) -> dict[int, float]:
        """Joint index -> position (rad) for the joints it holds at monotonic time ``now``."""


def baud_code(baud: int) -> int | None:
    """The Baud Rate register value for ``baud`` bit/s, or None when the X series has no such code."""
    for code, rate in BAUD_RATES.items():
        if rate == baud:
            return code
    return None


class EmulatedArm:
    """The robot's servos, each bound to its simulated joint.

    Args:
        robot: The robot description (joint order, servo IDs, models, offsets, directions).
        plant: The simulation, with joints in ``robot.joints`` order.
        now: Monotonic time (s) of power-on.
        baud: The emulated bus baud rate (sets each servo's Baud Rate register when it has a code for it).
        hand: Optional scripted hand moving limp joints.
        stops: Each joint's mechanical range ``(lower, upper)`` in rad (the simulation's joint range), or None
            when unknown (a goal beyond a stop then costs no effort).
    """

    def __init__(
        self,
        robot: Robot,
        plant: Plant,
        now: float,
        baud: int = 1_000_000,
        hand: Hand | None = None,
        stops: Sequence[tuple[float, float]] | None = None,
    ):
        self.robot = robot
        self.plant = plant
        self.hand = hand
        code = baud_code(baud)
        for joint in robot.joints:
            spec = MODELS[joint.require_servo().model]
            if code is not None and code > spec.baud_max:  # XL330: no 4.5 Mbps (Baud Rate 7)
                raise InputError(
                    f"servo {joint.require_servo().id} ({joint.name}) is an {spec.name}, which cannot run at {baud} bit/s",
                    source="--baud",
                )
        self._stops = tuple(stops) if stops is not None else None
        self._offsets = [j.require_servo().offset_rad for j in robot.joints]
        self._directions = [j.require_servo().direction for j in robot.joints]
        self._scales = [
            j.require_servo().scale for j in robot.joints
        ]  # servo rad per joint unit (gear, screw)
        self.servos = tuple(
            Servo(j.require_servo().id, j.require_servo().model, now, code) for j in robot.joints
        )
        self._limp = [True] * len(self.servos)
        self._targets: list[float | None] = [None] * len(self.servos)  # joint rad, as commanded (unclamped)
        stiffness = getattr(
            plant, "stiffness", None
        )  # optional in the Plant protocol: test plants may lack it
        kp = stiffness() if stiffness is not None else [PLANT_KP_NM_PER_RAD] * len(self.servos)
        self._inv_kp = [1.0 / k if k > 0.0 else 0.0 for k in kp]
        for index in range(len(self.servos)):
            plant.set_limp(index, True)
        self._last = now
        self._push_state(0.0)
        self.step(now)  # zero-length: lets a scripted hand place its joints before the first packet
        for servo in self.servos:
            servo.boot(now)  # goal = present now that the servo knows where it is

    def step(self, now: float) -> None:
        """Apply the servos' targets, move the arm to ``now`` and report back to the servos."""
        dt = min(max(now - self._last, 0.0), MAX_STEP_S)
        self._last = now
        positions = self.plant.positions()
        targets = list(positions)
        for index, servo in enumerate(self.servos):
            shaft = servo.target_shaft_rad()
            limp = shaft is None
            if limp != self._limp[index]:
                self.plant.set_limp(index, limp)
                self._limp[index] = limp
            torque = servo.commanded_torque_nm()
            if torque is not None:  # current / PWM mode: the torque through the position actuator
                joint_torque = self._directions[index] * torque * self._scales[index]
                targets[index] = positions[index] + joint_torque * self._inv_kp[index]
            elif shaft is not None:
                targets[index] = self._directions[index] * shaft / self._scales[index] + self._offsets[index]
            self._targets[index] = None if limp else targets[index]
        self.plant.set_targets(targets)
        if dt > 0:
            self.plant.step(dt)
        if self.hand is not None:  # after the step, so Present Position reads exactly where the hand is
            held = self.hand.positions(now, self._limp)
            if held:
                self.plant.set_positions(list(held.values()), list(held.keys()))
        self._push_state(dt)

    @property
    def last_step(self) -> float:
        """When (the ``now`` of :meth:`step`) the arm was last brought up to date."""
        return self._last

    def joint_positions(self) -> tuple[float, ...]:
        """Simulated joint positions (rad), robot joint order."""
        return tuple(self.plant.positions())

    def _push_state(self, dt: float) -> None:
        positions = self.plant.positions()
        velocities = self.plant.velocities()
        efforts = self.plant.efforts()
        for index, servo in enumerate(self.servos):
            direction, scale = self._directions[index], self._scales[index]
            servo.update(
                (positions[index] - self._offsets[index]) * direction * scale,
                velocities[index] * direction * scale,
                self._effort(index, efforts[index]) * direction / scale,
                dt,
            )

    def _effort(self, index: int, simulated: float) -> float:
        """The joint effort (N m) of servo ``index``: the simulation's, plus its push against a mechanical stop."""
        target = self._targets[index] if index < len(self._targets) else None
        if self._stops is None or target is None:
            return simulated
        lower, upper = self._stops[index]
        beyond = target - min(max(target, lower), upper)
        if beyond == 0.0:
            return simulated
        servo = self.servos[index]
        gain = servo.value(Reg.POSITION_P_GAIN) / 128 * NM_PER_RAD_PER_KPP
        stall = servo.spec.stall_torque_nm
        return max(-stall, min(stall, simulated + gain * beyond))
