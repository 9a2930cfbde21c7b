"""The connection to a robot's servos: lock the port, find and configure every servo, torque on; leave it safe.

:class:`Connection` owns the bus and what was built on it at connect (the tick's Sync Read and Sync Write, the
1-byte polls of Hardware Error Status and Bus Watchdog), and knows which servos have torque on, so that a failed
connect or a close can switch off exactly those. Every configuration write is acknowledged (see
:mod:`~player.backends.dynamixel.setup`). What happens per tick is :mod:`~player.backends.dynamixel.tick_io`'s;
what a fault does, :mod:`~player.backends.dynamixel.fault_guard`'s.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Sequence

from player.backends.dynamixel.bus import ServoBus
from player.backends.dynamixel.control_table import (
    BUS_WATCHDOG,
    CURRENT_LIMIT,
    GOAL_CURRENT,
    GOAL_POSITION,
    HARDWARE_ERROR_STATUS,
    MODELS,
    MOVING,
    OPERATING_MODE,
    OPERATING_MODE_CURRENT_BASED_POSITION,
    OPERATING_MODE_POSITION,
    PRESENT_POSITION,
    PRESENT_VELOCITY_POSITION,
    RETURN_DELAY_UNIT_US,
    TORQUE_ENABLE,
    PositionMapping,
    Register,
    return_delay_units,
    watchdog_units,
)
from player.backends.dynamixel.lock import PortLock
from player.backends.dynamixel.setup import (
    ServoPlan,
    clear_profile,
    configure_servo,
    ensure_eeprom,
    find_servos,
    torque_on_where_it_stands,
)
from player.backends.dynamixel.sync import SyncReader, SyncReadFailure, SyncWriter
from player.errors import BackendError, CommunicationError, PlayerError, PlayerWarning
from player.robot import JointSpec, Robot

#: A joint found outside its limits at torque-on comes back at this fraction of its speed limit...
RETURN_SPEED_FRACTION = 0.2
#: ...and must be back within this long.
RETURN_TIMEOUT_S = 10.0
#: "Back" means within this many pulses of its goal (a few encoder counts of settling).
RETURN_TOLERANCE_PULSES = 5
#: During sequences of unicast requests, a keep-alive broadcast whenever none went out for this share of the
#: watchdog period (the servos not addressed would otherwise starve; see ServoBus.keep_watchdogs_fed).
KEEP_ALIVE_FRACTION = 0.25

#: Reads Hardware Error Status of the given servos and stops on the first error (the fault guard's check).
HardwareCheck = Callable[[Sequence[int]], None]


class Connection:
    """The servos of one robot on one port, from connect to a safe close (plain class: it has a lifecycle).

    Args:
        robot: The robot description; its servo mappings are validated here, before the port is touched.
        port_name: Serial device.
        baud: Baud rate (bit/s).
        latency_ms: Reply latency allowed in timeouts (None = the adapter's latency timer).
        counts: The backend's counters (a keep-alive that got no reply counts as a ``check_failures``).
    """

    def __init__(
        self, robot: Robot, port_name: str, baud: int, latency_ms: float | None, counts: dict[str, int]
    ) -> None:
        self.robot = robot
        self.port_name = port_name
        self.baud = baud
        self.latency_ms = latency_ms
        self.ids = tuple(j.require_servo().id for j in robot.joints)
        self.models = tuple(MODELS[j.require_servo().model] for j in robot.joints)
        self.maps = tuple(_mapping(j) for j in robot.joints)
        #: (low, high) Min/Max Position Limit per joint, in pulses.
        self.limits = tuple(
            m.pulse_limits(j.lower, j.upper, j.name, (j.unit, j.scale))
            for m, j in zip(self.maps, robot.joints, strict=True)
        )
        self.plans = tuple(
            ServoPlan(j.require_servo().id, j.name, model, low, high)
            for j, model, (low, high) in zip(robot.joints, self.models, self.limits, strict=True)
        )
        #: Bus Watchdog value to arm (20 ms units; 0 = none).
        self.watchdog_units = watchdog_units(robot.bus.watchdog_s)
        self.return_delay_units = return_delay_units(robot.bus.return_delay_us)
        self.lock = PortLock(port_name)
        self.bus: ServoBus | None = None
        #: The tick's read of present velocity + position, and write of goal positions (None until configured).
        self.reader: SyncReader | None = None
        self.writer: SyncWriter | None = None
        self.polls: dict[Register, SyncReader] = {}
        self.fast = False
        self.firmware: dict[int, int] = {}
        #: Whether each joint's servo may have torque on (set before the writes, so a failure switches it off).
        self.torque = [False] * len(self.ids)
        self._counts = counts

    def require_bus(self) -> ServoBus:
        """The open bus.

        Raises:
            BackendError: The backend is not open.
        """
        if self.bus is None:
            raise BackendError("the Dynamixel backend is not open")
        return self.bus

    # -- connect ------------------------------------------------------------------------------------------

    def connect(self) -> ServoBus:
        """Open the port and find every servo (all missing IDs and wrong models in one error); decide Fast Sync Read."""
        names = {j.require_servo().id: j.name for j in self.robot.joints}
        self.bus = ServoBus(self.port_name, self.baud, names=names, latency_ms=self.latency_ms)
        self.bus.open()
        self.firmware = find_servos(self.bus, self.plans)
        self.fast = self.robot.bus.fast_sync_read and all(
            p.model.supports_fast_sync_read(self.firmware[p.servo_id]) for p in self.plans
        )
        return self.bus

    def configure(self, check_hardware: HardwareCheck) -> None:
        """Configure every servo (acknowledged), build the transfers, keep the watchdogs fed, torque on."""
        bus = self.require_bus()
        for plan in self.plans:
            if configure_servo(bus, plan, self.return_delay_units):
                self.torque[self.ids.index(plan.servo_id)] = False
        self.build_transfers(self.fast)
        if self.watchdog_units:
            # From the first servo armed on, a broadcast at least every quarter watchdog period, whatever
            # sequence of unicast requests to the others follows (torque on here, teach's compliant switch).
            bus.keep_watchdogs_fed(KEEP_ALIVE_FRACTION * self.robot.bus.watchdog_s, self._keep_alive)
        self.torque_on(range(len(self.plans)), check_hardware)

    def build_transfers(self, fast: bool) -> None:
        """The tick's Sync Read and Sync Write and the 1-byte polls, with Fast Sync Read or without."""
        bus = self.require_bus()
        self.fast = fast
        rdt_us = self.return_delay_units * RETURN_DELAY_UNIT_US
        self.reader = bus.sync_reader(PRESENT_VELOCITY_POSITION, self.ids, fast=fast, return_delay_us=rdt_us)
        self.writer = bus.sync_writer(GOAL_POSITION, self.ids)
        self.polls = {
            r: bus.sync_reader(r, self.ids, fast=fast) for r in (HARDWARE_ERROR_STATUS, BUS_WATCHDOG)
        }

    def _keep_alive(self) -> None:
        """One broadcast that every servo hears: a 1-byte (Fast) Sync Read of Bus Watchdog (see ServoBus)."""
        try:
            self.polls[BUS_WATCHDOG].read()
        except SyncReadFailure:
            self._counts["check_failures"] += 1  # it reached the servos all the same; the polls look again

    def warn_late_replies(self) -> None:
        """Say once that servos answered after the allowance while connecting (and what it is now)."""
        bus = self.require_bus()
        if not bus.late_replies:
            return
        worst = bus.late_replies[0]  # the first: measured against the allowance as configured
        count = len(bus.late_replies)
        warnings.warn(
            f"dynamixel: {count} repl{'y' if count == 1 else 'ies'} came late while connecting "
            f"({bus.describe(worst[0])} answered {worst[1]:.1f} ms after the request, {worst[2]:.1f} ms were "
            f"allowed); now allowing {bus.port.latency_ms:g} ms of latency (an adapter latency timer above 1 ms, "
            "or a loaded host)",
            PlayerWarning,
            stacklevel=4,
        )
        bus.late_replies.clear()

    # -- torque -------------------------------------------------------------------------------------------

    def torque_on(self, indices: Sequence[int], check_hardware: HardwareCheck) -> None:
        """Torque on where each servo stands; joints outside their limits come back in slowly first."""
        bus = self.require_bus()
        returning: dict[int, int] = {}
        for i in indices:
            plan = self.plans[i]
            slow = self.maps[i].velocity_units(RETURN_SPEED_FRACTION * self.robot.joints[i].velocity_limit)
            # Marked before the writes: an error or Ctrl-C between "torque on" and the return must still let
            # abort_open switch it off and disarm its watchdog.
            self.torque[i] = True
            present, goal = torque_on_where_it_stands(bus, plan, self.watchdog_units, abs(slow))
            if goal != present:
                returning[plan.servo_id] = goal
                unit, size = self.robot.joints[i].readable
                warnings.warn(
                    f"dynamixel: joint {plan.joint} is at {self.maps[i].rad(present) / size:.1f} {unit}, outside "
                    f"its limits; bringing it back to {self.maps[i].rad(goal) / size:.1f} {unit} slowly before "
                    "playing",
                    PlayerWarning,
                    stacklevel=4,
                )
        if returning:
            self._wait_until_back(returning, check_hardware)

    def _wait_until_back(self, goals: dict[int, int], check_hardware: HardwareCheck) -> None:
        """Wait (bounded) for joints returning into their limits on a slow servo profile, then clear it."""
        bus = self.require_bus()
        deadline = time.monotonic() + RETURN_TIMEOUT_S
        pending = dict(goals)
        while pending and time.monotonic() < deadline:
            time.sleep(0.02)
            for servo_id, goal in list(pending.items()):
                # Done when on the goal, or when the profile has finished and the servo has settled (a joint
                # holding against gravity rests a little short of its goal).
                near = abs(bus.read(servo_id, PRESENT_POSITION) - goal) <= RETURN_TOLERANCE_PULSES
                if near or bus.read(servo_id, MOVING) == 0:
                    del pending[servo_id]
            if bus.alerts:  # e.g. overload against an obstacle: say so now, not "did not come back" later
                check_hardware(sorted(bus.alerts))
        for servo_id in goals:
            clear_profile(bus, servo_id)
        if pending:
            names = ", ".join(self.plans[self.ids.index(i)].joint for i in pending)
            raise CommunicationError(
                f"{names} did not come back within the limits in {RETURN_TIMEOUT_S:g} s (blocked, or too weak?)"
            )

    def torque_off(self, index: int) -> None:
        """Switch one joint's servo off (acknowledged)."""
        self.require_bus().write(self.ids[index], TORQUE_ENABLE, 0)
        self.torque[index] = False

    def switch_mode(
        self, indices: Sequence[int], compliant: bool, current_fraction: float, check_hardware: HardwareCheck
    ) -> None:
        """Current-based position mode with Goal Current at ``current_fraction`` of the limit, or position mode."""
        bus = self.require_bus()
        mode = OPERATING_MODE_CURRENT_BASED_POSITION if compliant else OPERATING_MODE_POSITION
        for i in indices:
            plan = self.plans[i]
            self.torque_off(i)  # Operating Mode is EEPROM
            ensure_eeprom(bus, plan.servo_id, OPERATING_MODE, mode)
            if compliant:
                # A watchdog the host's own silence tripped makes goals read-only (Data Range Error); torque off
                # does not clear it. torque_on below re-arms it.
                bus.write(plan.servo_id, BUS_WATCHDOG, 0)
                limit = bus.read(plan.servo_id, CURRENT_LIMIT)
                bus.write(plan.servo_id, GOAL_CURRENT, max(1, round(limit * current_fraction)))
            self.torque_on([i], check_hardware)

    # -- leaving the bus safe -----------------------------------------------------------------------------

    def make_safe(self, torque_off: bool) -> list[str]:
        """Disarm every watchdog, torque off if ``torque_off`` (else hold), release the port; return what failed."""
        bus = self.require_bus()
        problems: list[str] = []
        bus.keep_watchdogs_fed(0.0, None)  # disarming them one by one: nothing left to feed
        try:
            if bus.is_open:
                for i, servo_id in enumerate(self.ids):
                    # Each step on its own: a watchdog that cannot be disarmed must not keep torque on.
                    try:
                        bus.write(servo_id, BUS_WATCHDOG, 0, attempts=2)
                    except PlayerError as exc:
                        problems.append(str(exc))
                    if torque_off and self.torque[i]:
                        try:
                            bus.write(servo_id, TORQUE_ENABLE, 0, attempts=2)
                            self.torque[i] = False
                        except PlayerError as exc:
                            problems.append(str(exc))
        finally:
            self.release()
        return problems

    def abort_open(self) -> None:
        """A failed connect leaves the bus as it found it, or safer: torque and watchdog off where we set them."""
        bus = self.bus
        if bus is not None:
            bus.keep_watchdogs_fed(0.0, None)
        try:
            if bus is not None and bus.is_open:
                for i, servo_id in enumerate(self.ids):
                    if not self.torque[i]:
                        continue
                    # Each write on its own: a lost reply to one must not leave the other undone.
                    for register in (TORQUE_ENABLE, BUS_WATCHDOG):
                        try:
                            bus.write(servo_id, register, 0, attempts=2)
                        except PlayerError:
                            pass
                    self.torque[i] = False
        finally:
            self.release()

    def release(self) -> None:
        """Close the port and release its lock (the transfers built on it go with it)."""
        if self.bus is not None:
            self.bus.close()
        self.bus = None
        self.reader = None
        self.writer = None
        self.lock.release()


def _mapping(joint: JointSpec) -> PositionMapping:
    """How the joint's position maps to its servo's pulses (offset, direction, scale from the robot file)."""
    servo = joint.require_servo()
    return PositionMapping(servo.offset_rad, servo.direction, servo.scale)
