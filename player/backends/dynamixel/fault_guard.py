"""Faults and recovery while connected: hardware error checks, the bus watchdog, and the safe stop.

Hardware errors are seen through the Alert bit of any status packet, a poll of Hardware Error Status every
``check_every`` ticks and on the first good tick after a failed one (the tick I/O decides when), and a read of it
from every servo still answering once failures persist (:mod:`~player.backends.dynamixel.faults`).

Bus watchdog. The servos stop when no packet reaches them for ``robot.bus.watchdog_s``. The port measures the gap
between the broadcast packets it writes (every tick's Sync Write and Sync Read reach every servo). When that gap
exceeded the watchdog period, the host itself was silent (descheduled, or a pause before playback): the trip is
the watchdog doing its job and says nothing about the bus, so the tripped servos are re-armed before the next
goal and the play goes on (counted in ``host_stalls`` and ``watchdog_rearms``). A trip while the host kept sending
(every measured gap shorter than the period) means packets were lost on the way: a fault, whose message gives the
longest gap measured.

The safe stop follows ``robot.bus.on_fault`` (``hold``: torque stays on at the last goal; ``torque_off``), and
the fault is remembered: the backend refuses goals until it is opened again.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NoReturn

from player.backends.dynamixel.connection import Connection
from player.backends.dynamixel.control_table import (
    BUS_WATCHDOG,
    HARDWARE_ERROR_STATUS,
    TORQUE_ENABLE,
    WATCHDOG_TRIPPED,
    Register,
)
from player.backends.dynamixel.faults import hardware_error
from player.backends.dynamixel.sync import SyncReadFailure
from player.errors import BackendError, CommunicationError, PlayerError, ServoHardwareError

#: A broadcast gap this close to the watchdog period may have tripped it (the servo sees a packet a wire time later).
WATCHDOG_MARGIN_S = 0.005


class FaultGuard:
    """What the backend does about faults on its connection (see the module docstring for the policy).

    Args:
        connection: The connection it guards.
        counts: The backend's counters (``hardware_checks``, ``check_failures``, ``watchdog_rearms``,
            ``host_stalls``).
    """

    def __init__(self, connection: Connection, counts: dict[str, int]) -> None:
        self.connection = connection
        self.robot = connection.robot
        #: The fault that stopped the backend, or None.
        self.fault: PlayerError | None = None
        self._counts = counts

    def reset(self) -> None:
        """Forget the fault of an earlier connection: it must not refuse this one's goals."""
        self.fault = None

    def check_usable(self) -> None:
        """Refuse work after a fault, or before the backend is open.

        Raises:
            BackendError: The backend stopped after a fault, or is not open.
        """
        if self.fault is not None:
            raise BackendError(f"the Dynamixel backend stopped after a fault: {self.fault}")
        if self.connection.bus is None:
            raise BackendError(
                "the Dynamixel backend is not open (call open() or use it as a context manager)"
            )

    # -- hardware errors ----------------------------------------------------------------------------------

    def poll(self, register: Register) -> None:
        """A low-rate 1-byte Sync Read of Hardware Error Status or Bus Watchdog for every servo."""
        link = self.connection
        bus = link.require_bus()
        try:
            values = [register.decode(d) for d in link.polls[register].read()]
        except SyncReadFailure:
            self._counts["check_failures"] += 1
            return
        self._counts["hardware_checks"] += 1
        if register == HARDWARE_ERROR_STATUS:
            for servo_id, status in zip(link.ids, values, strict=True):
                if status:
                    self.stop(self._hardware_error(servo_id, status))
            return
        tripped = [i for i, v in zip(link.ids, values, strict=True) if v == WATCHDOG_TRIPPED]
        if not tripped:
            bus.port.reset_broadcast_gap()
        elif self.host_was_silent(bus.port.longest_broadcast_gap_ms / 1000.0):
            self._counts["host_stalls"] += 1  # the host stalled between two ticks: not the bus's fault
            self.rearm(tripped)
        else:
            watchdog_ms = self.robot.bus.watchdog_s * 1000
            self.stop(
                CommunicationError(
                    f"bus watchdog expired on {', '.join(bus.describe(i) for i in tripped)} "
                    f"(watchdog {watchdog_ms:g} ms), although the host sent a broadcast packet at least every "
                    f"{bus.port.longest_broadcast_gap_ms:.1f} ms (longest gap measured): the servos missed "
                    "packets the host sent (check cabling, power and termination) and stopped"
                )
            )

    def check_hardware(self, ids: Sequence[int]) -> None:
        """Read Hardware Error Status of ``ids`` one by one; raise (after a safe stop when open) on the first.

        While playing, a servo whose status cannot be read now is checked again on the next tick.
        """
        link = self.connection
        bus = link.require_bus()
        bus.alerts.difference_update(ids)
        for servo_id in ids:
            if link.reader is None:
                status = bus.read(servo_id, HARDWARE_ERROR_STATUS)
            else:
                try:
                    status = bus.read(servo_id, HARDWARE_ERROR_STATUS, attempts=1)
                except CommunicationError:
                    self._counts["check_failures"] += 1
                    bus.alerts.add(servo_id)
                    continue
            if status:
                error = self._hardware_error(servo_id, status)
                if link.reader is None:
                    raise error  # still connecting: nothing was switched on
                self.stop(error)

    def _hardware_error(self, servo_id: int, status: int) -> ServoHardwareError:
        link = self.connection
        return hardware_error(link.plans[link.ids.index(servo_id)], status, link.port_name)

    def stop(self, error: PlayerError) -> NoReturn:
        """Safe stop per ``robot.bus.on_fault``, remember the fault, raise it."""
        self.fault = error
        link = self.connection
        if link.bus is not None:
            link.bus.keep_watchdogs_fed(0.0, None)  # stopped: no more packets but the safe stop's
        if self.robot.bus.on_fault == "torque_off" and link.bus is not None:
            for i, servo_id in enumerate(link.ids):
                try:
                    link.bus.write(servo_id, TORQUE_ENABLE, 0, attempts=1)
                    link.torque[i] = False
                except PlayerError:
                    pass  # a silent servo cannot be switched off; its watchdog stops it
        raise error

    # -- the bus watchdog ---------------------------------------------------------------------------------

    def host_was_silent(self, gap_s: float | None = None) -> bool:
        """Whether the host itself sent no broadcast for about a watchdog period (``gap_s``; default: until now)."""
        if not self.connection.watchdog_units:
            return False
        port = self.connection.require_bus().port
        if gap_s is None:
            if not port.last_broadcast_ms:
                return False
            gap_s = port.getCurrentTime() / 1000.0 - port.last_broadcast_ms / 1000.0
        return gap_s >= self.robot.bus.watchdog_s - WATCHDOG_MARGIN_S

    def rearm_watchdog_if_tripped(self) -> bool:
        """Re-arm watchdogs the host's own silence tripped: a pause between open() and playback, a stalled host.

        Returns False when the watchdogs could not be read (a lost reply): nothing was re-armed.
        """
        link = self.connection
        try:
            values = link.polls[BUS_WATCHDOG].read()
        except SyncReadFailure:
            self._counts["check_failures"] += 1
            return False
        self.rearm(
            [i for i, d in zip(link.ids, values, strict=True) if BUS_WATCHDOG.decode(d) == WATCHDOG_TRIPPED]
        )
        return True

    def rearm(self, servo_ids: Sequence[int]) -> None:
        """Clear and re-arm the watchdog of ``servo_ids`` (acknowledged); the gap measurement starts afresh."""
        link = self.connection
        bus = link.require_bus()
        # Measure afresh from before the writes: a silence during them (a lost reply waited for) is the host's.
        bus.port.reset_broadcast_gap()
        for servo_id in servo_ids:
            bus.write(servo_id, BUS_WATCHDOG, 0)
            bus.write(servo_id, BUS_WATCHDOG, link.watchdog_units)
            self._counts["watchdog_rearms"] += 1
