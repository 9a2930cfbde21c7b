"""Connecting to and configuring servos: finding them all, acknowledged configuration, switching torque on.

Every write here is acknowledged (the servo answers with a status packet): a configuration write that is lost or
refused must stop the player before anything moves, which an unacknowledged write could not tell.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from player.backends.dynamixel.bus import ServoBus
from player.backends.dynamixel.control_table import (
    BUS_WATCHDOG,
    DRIVE_MODE,
    DRIVE_MODE_DEFAULT,
    GOAL_POSITION,
    MAX_POSITION_LIMIT,
    MIN_POSITION_LIMIT,
    OPERATING_MODE,
    OPERATING_MODE_POSITION,
    PRESENT_POSITION,
    PROFILE_ACCELERATION,
    PROFILE_VELOCITY,
    RETURN_DELAY_TIME,
    STATUS_RETURN_ALL,
    STATUS_RETURN_LEVEL,
    TORQUE_ENABLE,
    Register,
    ServoModel,
    model_name,
)
from player.errors import ServosNotFoundError


@dataclass(frozen=True)
class ServoPlan:
    """What one servo must be: its ID, the joint it drives, its model and its position limits.

    Attributes:
        servo_id: Bus ID.
        joint: Joint name (for messages).
        model: Expected model.
        min_pulses: Min Position Limit to configure.
        max_pulses: Max Position Limit to configure.
    """

    servo_id: int
    joint: str
    model: ServoModel
    min_pulses: int
    max_pulses: int


def find_servos(bus: ServoBus, plans: Sequence[ServoPlan]) -> dict[int, int]:
    """Ping every planned servo; return firmware version per ID.

    Raises:
        ServosNotFoundError: Listing every missing servo and every wrong model at once.
    """
    problems = []
    firmware = {}
    for plan in plans:
        ping = bus.ping(plan.servo_id)
        label = f"servo {plan.servo_id} ({plan.joint})"
        if ping is None:
            problems.append(f"{label} does not answer")
        elif ping.model_number != plan.model.model_number:
            problems.append(f"{label} is a {model_name(ping.model_number)}, expected {plan.model.name}")
        else:
            firmware[plan.servo_id] = ping.firmware
    if problems:
        raise ServosNotFoundError(bus.port_name, bus.baud, problems)
    return firmware


def configure_servo(bus: ServoBus, plan: ServoPlan, return_delay_units: int) -> bool:
    """Prepare one servo for playback.

    Status packets on, watchdog cleared, position mode, Drive Mode 0, Return Delay Time, position limits, and no
    servo-side profile. EEPROM items are writable only with torque off, and an arm with torque off sags under
    its own weight, so torque is switched off only when an EEPROM item actually differs: a servo configured
    by an earlier run keeps holding its pose through the connect.

    Returns:
        Whether torque was switched off.
    """
    servo_id = plan.servo_id
    # Acknowledged writes need status packets for writes: Status Return Level 2 (RAM; a servo set to 0 or 1
    # would leave every write below unanswered).
    bus.write_unacknowledged(servo_id, STATUS_RETURN_LEVEL, STATUS_RETURN_ALL)
    bus.write(servo_id, BUS_WATCHDOG, 0)  # clears a tripped watchdog (goals are refused while tripped)
    wanted = (
        (OPERATING_MODE, OPERATING_MODE_POSITION),
        (DRIVE_MODE, DRIVE_MODE_DEFAULT),
        (RETURN_DELAY_TIME, return_delay_units),
        (MIN_POSITION_LIMIT, plan.min_pulses),
        (MAX_POSITION_LIMIT, plan.max_pulses),
    )
    changes = [(register, value) for register, value in wanted if bus.read(servo_id, register) != value]
    torque_off = bool(changes) or bus.read(servo_id, TORQUE_ENABLE) == 0
    if changes:
        bus.write(servo_id, TORQUE_ENABLE, 0)
        for register, value in changes:
            bus.write(servo_id, register, value)
    bus.write(servo_id, PROFILE_VELOCITY, 0)  # no servo-side profile: the player shapes the motion
    bus.write(servo_id, PROFILE_ACCELERATION, 0)
    return torque_off


def ensure_eeprom(bus: ServoBus, servo_id: int, register: Register, value: int) -> None:
    """Write an EEPROM item only when it differs (flash wears, and every connect would rewrite it)."""
    if bus.read(servo_id, register) != value:
        bus.write(servo_id, register, value)


def torque_on_where_it_stands(
    bus: ServoBus, plan: ServoPlan, watchdog_units: int, slow_profile_units: int
) -> tuple[int, int]:
    """Goal = present position (clamped to the limits), arm the watchdog, torque on; return (present, goal).

    Setting the goal first means nothing jumps to a stale goal. A joint found outside its limits (an arm that
    sagged while unpowered) is brought back in at ``slow_profile_units`` (Profile Velocity, 0.229 rpm) instead
    of at full speed; the caller waits for it and then clears the profile (:func:`clear_profile`). The watchdog
    is cleared before (a tripped one makes goals read-only) and armed after; it only runs while torque is on.
    """
    servo_id = plan.servo_id
    bus.write(servo_id, BUS_WATCHDOG, 0)
    present = bus.read(servo_id, PRESENT_POSITION)
    goal = min(max(present, plan.min_pulses), plan.max_pulses)
    if goal != present:
        bus.write(servo_id, PROFILE_VELOCITY, max(1, slow_profile_units))
    bus.write(servo_id, GOAL_POSITION, goal)
    bus.write(servo_id, TORQUE_ENABLE, 1)
    if goal != present:
        # Some firmware (and our emulator) takes the present position as goal when torque comes on: say the
        # goal again so that the joint really comes back inside its limits.
        bus.write(servo_id, GOAL_POSITION, goal)
    bus.write(servo_id, BUS_WATCHDOG, watchdog_units)
    return present, goal


def clear_profile(bus: ServoBus, servo_id: int) -> None:
    """Back to no servo-side profile (after :func:`torque_on_where_it_stands` used a slow one)."""
    bus.write(servo_id, PROFILE_VELOCITY, 0)
