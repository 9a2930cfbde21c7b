"""The Dynamixel backend: a robot's joints driven over one Protocol 2.0 bus through dynamixel-sdk.

Lifecycle (plain class): ``open()`` locks the port, finds every servo (all missing IDs and wrong models in one
error), refuses servos with a hardware error, configures them with acknowledged writes, arms the bus watchdog and
switches torque on; each tick ``send()`` is ONE unacknowledged Sync Write of the goal positions and ``read()`` ONE
(Fast) Sync Read of present velocity + position; ``close()`` always leaves the bus safe.

:class:`DynamixelBackend` puts three helpers together, one job each: the
:class:`~player.backends.dynamixel.connection.Connection` (connect, configure, torque, a safe close), the
:class:`~player.backends.dynamixel.tick_io.TickIO` (the per-tick transfers, failed ticks, counters) and the
:class:`~player.backends.dynamixel.fault_guard.FaultGuard` (hardware errors, the bus watchdog, the safe stop);
their module docstrings give the fault policy. A control rate the bus cannot carry at its baud rate is refused
here, before the port is touched.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

from player.backends.base import Backend, Capabilities, JointState
from player.backends.dynamixel.bus import ServoBus
from player.backends.dynamixel.connection import Connection
from player.backends.dynamixel.fault_guard import FaultGuard
from player.backends.dynamixel.lock import PortLock
from player.backends.dynamixel.tick_io import COUNTERS, TickIO
from player.backends.dynamixel.wire_time import rate_refusal
from player.errors import NotSupportedError, OptionError, PlayerWarning, UnknownNameError
from player.robot import Robot
from player.signals import signals_deferred, sigterm_raises

#: Give up after reads have failed for this long (s) when the robot file does not say (``bus.give_up_ms``). Long
#: enough for a host or an emulator descheduled for a quarter of a second on a loaded machine (seen: 0.1-0.24 s);
#: meanwhile the servos keep following the goals, and the bus watchdog still guards against a dead host.
DEFAULT_GIVE_UP_S = 0.5


class DynamixelBackend(Backend):
    """A robot's joints on a Dynamixel X-series bus (see the module docstring for the fault policy).

    Args:
        robot: The robot description (joints, servo IDs and models, bus settings).
        port: Serial device; default ``robot.bus.port``.
        baud: Baud rate; default ``robot.bus.baud``.
        dt: Control period (s): the budget for retrying a failed read within one tick. None: 0.01 s until
            :meth:`set_tick_period` says (as :func:`player.play` does); a stated period is checked against the bus.
        latency_ms: Reply latency allowed in timeouts (None = the adapter's latency timer, 10 ms on a pty, 2 ms on
            a native UART; see :mod:`player.backends.dynamixel.port`).
        check_every: Ticks between polls of Hardware Error Status (and, offset by half, of the watchdog).
        give_up_s: Time (s) of failed reads in a row before the safe stop; None = ``robot.bus.give_up_s`` (the
            robot file's ``bus.give_up_ms``, by default :data:`DEFAULT_GIVE_UP_S`).

    Raises:
        RobotConfigError: A joint has no servo, or its mapping puts its limits outside the servo's range.
        OptionError: ``dt`` is a rate the bus cannot carry at this baud rate (``field="rate"``), or ``give_up_s``
            is not a finite number of seconds >= 0.
    """

    #: X-series servos report their position, go limp (torque off), yield to a hand in current-based position
    #: mode, and stop on their own Bus Watchdog when the host falls silent.
    capabilities = Capabilities(measures_position=True, can_go_limp=True, compliant=True, watchdog=True)
    description = "the Dynamixel bus"

    def __init__(
        self,
        robot: Robot,
        *,
        port: str | None = None,
        baud: int | None = None,
        dt: float | None = None,
        latency_ms: float | None = None,
        check_every: int = 50,
        give_up_s: float | None = None,
    ) -> None:
        robot.require_servos()  # a joint without a servo is refused, named, before the port is touched
        self.robot = robot
        self.joint_names = robot.joint_names
        self.port_name = port or robot.bus.port
        self.baud = baud or robot.bus.baud
        self.latency_ms = latency_ms
        self.check_every = max(2, check_every)
        if give_up_s is None:
            give_up_s = robot.bus.give_up_s
        if not (math.isfinite(give_up_s) and give_up_s >= 0.0):
            raise OptionError(
                f"expected a finite number of seconds >= 0, found {give_up_s}", field="give_up_s"
            )
        self.give_up_s = float(give_up_s)
        self._counts = dict.fromkeys(COUNTERS, 0)
        # Validates the servo mappings now, so that a bad robot file fails before the port is touched.
        self._link = Connection(robot, self.port_name, self.baud, latency_ms, self._counts)
        self._guard = FaultGuard(self._link, self._counts)
        self._ticks = TickIO(
            self._link, self._guard, self._counts, check_every=self.check_every, give_up_s=self.give_up_s
        )
        if dt is not None:  # after the robot file's checks: a bad mapping is said first
            self.set_tick_period(dt)

    def set_tick_period(self, dt: float) -> None:
        """Set the control tick (s), refusing a rate the bus cannot carry for these servos at this baud rate.

        Raises:
            ValueError: ``dt`` is not positive.
            OptionError: ``1 / dt`` is beyond the highest rate that fits on the wire (``field="rate"``).
        """
        if dt > 0.0:  # the base class refuses the rest
            bus = self.robot.bus
            why = rate_refusal(
                len(self.robot.joints),
                self.baud,
                1.0 / dt,
                fast=bus.fast_sync_read,
                return_delay_us=bus.return_delay_us,
            )
            if why is not None:
                raise OptionError(f"{why}; expected a lower rate or a higher baud rate", field="rate")
        super().set_tick_period(dt)

    # -- lifecycle ----------------------------------------------------------------------------------------

    def open(self) -> None:
        """Lock the port, find and configure every servo, arm the watchdog, torque on.

        Raises:
            PortBusyError: Another player holds the port.
            ServosNotFoundError: Servos missing or of the wrong model (all listed).
            CommunicationError: A refused or lost write.
            ServoHardwareError: A servo already reports a hardware error.
        """
        link = self._link
        if link.bus is not None:
            return
        with sigterm_raises():  # a kill mid-connect must not leave torque on with the watchdog unarmed
            link.lock.acquire()
            self._guard.reset()
            self._ticks.reset()
            try:
                bus = link.connect()
                self._guard.check_hardware(link.ids)
                link.configure(self._guard.check_hardware)
                self._ticks.read_at_open()
                link.warn_late_replies()
                if bus.alerts:  # a servo that failed while being configured is refused now
                    self._guard.check_hardware(sorted(bus.alerts))
            except BaseException:
                with signals_deferred():
                    link.abort_open()
                raise

    def close(self) -> None:
        """Disarm the watchdog, torque off if configured (else hold), close the port, release the lock.

        Idempotent, and safe after any error; problems while making the bus safe become a PlayerWarning.
        """
        if self._link.bus is None:
            return
        with signals_deferred():  # a Ctrl-C hammered during close waits until every servo is done
            # After a fault under on_fault=torque_off, a servo that could not be switched off then (a lost
            # packet, a loose cable that came back) gets another try here.
            bus = self.robot.bus
            torque_off = bus.torque_off_on_close or (
                self._guard.fault is not None and bus.on_fault == "torque_off"
            )
            problems = self._link.make_safe(torque_off)
            if problems:
                warnings.warn(
                    "dynamixel: the bus may not be safe after close: " + "; ".join(dict.fromkeys(problems)),
                    PlayerWarning,
                    stacklevel=2,
                )

    # -- per tick -----------------------------------------------------------------------------------------

    def send(self, positions: Sequence[float]) -> None:
        """Send goal positions (rad) in ONE unacknowledged Sync Write; beyond-limit values are clamped and counted.

        Raises:
            BackendError: Wrong number of positions, a non-finite value, or the backend stopped after a fault.
        """
        self._ticks.send(positions)

    def read(self) -> JointState:
        """Present positions (rad) and velocities (rad/s) from ONE (Fast) Sync Read, retried within the tick.

        Raises:
            CommunicationError: After ``give_up_s`` of failed ticks (after a safe stop).
            ServoHardwareError: When a servo reports a hardware error (after a safe stop).
        """
        return self._ticks.read(self.dt)

    # -- teach support and counters -----------------------------------------------------------------------

    def set_torque(self, enabled: bool, joints: Sequence[str] | None = None) -> None:
        """Switch torque on or off (acknowledged writes). Switching on first sets goal = present position.

        The bus watchdog only runs while torque is on, so a limp joint never trips it.

        Raises:
            UnknownNameError: For a joint name the robot does not have.
            CommunicationError: When a servo does not acknowledge.
        """
        self._guard.check_usable()
        for i in self._indices(joints):
            if enabled:
                # A watchdog that tripped while this servo held (torque on, host quiet) would refuse the goal.
                self._link.torque_on([i], self._guard.check_hardware)
            else:
                self._link.torque_off(i)

    def set_compliant(
        self, enabled: bool, joints: Sequence[str] | None = None, *, current_fraction: float = 0.2
    ) -> None:
        """Make joints yield to a hand while still holding their goal: current-based position mode (5).

        Goal Current is set to ``current_fraction`` of the servo's Current Limit, so the servo pushes towards the
        goal with at most that current (all joints when ``joints`` is None; the same calling convention as
        :meth:`set_torque`). ``enabled=False`` returns to position mode (3). Acknowledged writes;
        goal = present position before torque comes back. In mode 5 the servo ignores its Min/Max Position
        Limit, so the software clamp in :meth:`send` is then the only limit guard.

        Raises:
            NotSupportedError: When a joint's model has no current control (XL430-W250); nothing is changed.
            UnknownNameError: For a joint name the robot does not have.
            OptionError: ``current_fraction`` is not in (0, 1].
            CommunicationError: When a servo does not acknowledge.
        """
        indices = self._indices(joints)
        models = self._link.models
        unsupported = [i for i in indices if not models[i].supports_current_based_position]
        if enabled and unsupported:
            which = ", ".join(f"{self.joint_names[i]} ({models[i].name})" for i in unsupported)
            raise NotSupportedError(f"no current-based position mode on {which}; nothing was changed")
        if not 0.0 < current_fraction <= 1.0:
            raise OptionError(
                f"expected a fraction in (0, 1], found {current_fraction}", field="current_fraction"
            )
        self._guard.check_usable()
        self._link.switch_mode(indices, enabled, current_fraction, self._guard.check_hardware)

    def _indices(self, joints: Sequence[str] | None) -> list[int]:
        """Indices of ``joints`` (all when None), every name checked before anything is written."""
        names = self.joint_names if joints is None else tuple(joints)
        for name in names:
            if name not in self.joint_names:
                raise UnknownNameError("joint", name, self.joint_names)
        return [self.joint_names.index(n) for n in names]

    @property
    def fast_sync_read(self) -> bool:
        """Whether the per-tick read uses Fast Sync Read (decided at open from the servos' firmware)."""
        return self._link.fast

    @property
    def firmware(self) -> dict[int, int]:
        """Firmware version per servo ID (known after open)."""
        return dict(self._link.firmware)

    def stats(self) -> dict[str, float]:
        """Counters: ticks, sends, read_retries, failed_ticks, clamped_setpoints, hardware_checks, ... ."""
        return self._ticks.stats()

    # -- for tests and diagnostics ------------------------------------------------------------------------

    @property
    def _lock(self) -> PortLock:
        return self._link.lock

    def _require_bus(self) -> ServoBus:
        return self._link.require_bus()
