"""Assemble an emulated bus for a robot: simulated arm, servos, dispatch, faults, optional scripted hand."""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from typing import Any

from player.animation import Animation
from player.robot import Robot
from sim.bus.arm import EmulatedArm, Plant, baud_code
from sim.bus.bus import Bus
from sim.bus.faults import FaultInjector, FaultSpec
from sim.bus.hand import ScriptedHand
from sim.bus.pty_server import PHYSICS_PERIOD_S, PtyServer


def create_emulator(
    robot: Robot,
    *,
    baud: int = 1_000_000,
    faults: FaultSpec | None = None,
    hand: Animation | None = None,
    plant: Plant | None = None,
    physics_period: float = PHYSICS_PERIOD_S,
) -> PtyServer:
    """Build a ready-to-serve emulated bus for ``robot`` on a fresh pseudo-terminal.

    Args:
        robot: The robot; each joint's servo (ID, model, offset, direction) becomes an emulated servo.
        baud: Emulated baud rate (bit/s) for wire time.
        faults: Faults to inject from the start.
        hand: An animation whose joint tracks move the joints whose torque is off (see :mod:`sim.bus.hand`).
        plant: The simulation; default ``sim.simulation.ArmSimulation`` on the robot's model, at its home pose.
        physics_period: Wall-clock period of physics steps between packets (s).

    Returns:
        The server; its ``port`` is the device path for the host. Call ``serve()``, then ``close()``.
    """
    stops = None
    if plant is None:
        from sim.simulation import ArmSimulation

        simulation = ArmSimulation.for_robot(robot, robot.home)  # the robot file's gains and base
        stops = _joint_ranges(simulation, robot.joint_names)
        plant = simulation
    scripted = ScriptedHand(hand, robot.joints) if hand is not None else None
    arm = EmulatedArm(robot, plant, time.perf_counter(), baud=baud, hand=scripted, stops=stops)
    bus = Bus(arm.servos)
    injector = FaultInjector(bus, faults)
    return PtyServer(
        arm,
        bus,
        injector,
        baud=baud,
        physics_period=physics_period,
        match_line_speed=baud_code(baud) is not None,  # else the servos keep the factory 57600 (arm.py)
    )


#: The nice value the emulator asks for (-20 is the highest priority, 0 the default).
EMULATOR_NICE = -10


def raise_priority() -> bool:
    """Ask the scheduler for :data:`EMULATOR_NICE`, when this process may (root, or CAP_SYS_NICE); True if granted.

    The emulator stands in for servos, which have processors of their own: a busy host does not make a real servo
    answer late. At the default priority the emulator shares the cores with whatever keeps them busy, and its
    replies (and the physics it steps in wall-clock time) fall behind as no servo's would; with a higher priority
    it keeps its timing while the player, at its default priority, still sees the host's load. Not granted, it
    runs as before.
    """
    try:
        os.setpriority(os.PRIO_PROCESS, 0, EMULATOR_NICE)
    except OSError:
        return False
    return True


def serve(
    robot: Robot,
    *,
    baud: int,
    faults: FaultSpec | None = None,
    hand: Animation | None = None,
    control: str | None = None,
    on_ready: Callable[[str], None] | None = None,
) -> None:
    """Serve an emulated bus for ``robot`` until SIGINT or SIGTERM (or a control ``stop``), then close it.

    Shared by ``player emulate`` and the test harness (``python -m sim.bus``), which does not start the CLI.

    Args:
        robot: The robot to emulate.
        baud: Emulated baud rate (bit/s).
        faults: Faults to inject from the start.
        hand: The scripted hand's animation.
        control: A UNIX socket path for run-time control and state queries (see :mod:`sim.bus.control`).
        on_ready: Called with the pseudo-terminal's path once the bus answers.
    """
    from player.signals import handled
    from sim.bus.control import ControlServer

    raise_priority()
    server = create_emulator(robot, baud=baud, faults=faults, hand=hand)
    try:
        controller = ControlServer(control, server) if control else None
    except BaseException:
        server.close()
        raise
    with handled(lambda signum: server.stop()):
        try:
            if on_ready is not None:
                on_ready(server.port)
            server.serve()
        finally:
            if controller is not None:
                controller.close()
            server.close()


def _joint_ranges(simulation: Any, names: Sequence[str]) -> list[tuple[float, float]] | None:
    """The MJCF joint ranges (rad) of ``names``: the mechanical stops. None when a joint has no range."""
    import mujoco

    model = simulation.model
    ranges = []
    for name in names:
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if joint < 0 or not model.jnt_limited[joint]:
            return None
        lower, upper = model.jnt_range[joint]
        ranges.append((float(lower), float(upper)))
    return ranges
