"""The per-tick I/O: ONE unacknowledged Sync Write of the goals, ONE (Fast) Sync Read of the state, and counters.

A failed read is retried while a successful one still fits in the tick (``dt`` from the start of the read); a tick
whose read fails returns the last good state, marked stale, and is counted. Once reads have failed for
``give_up_s`` of time in a row (and for at least ``robot.bus.max_consecutive_failures`` ticks), the servos that
stopped answering are found by pinging each, and the fault guard makes its safe stop with ONE error naming them.
Time, not a count of ticks: a host or emulator descheduled for a few ticks' worth must not end a play, while a cut
cable still stops it within ``give_up_s``.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Sequence

from player.backends.base import JointState
from player.backends.dynamixel.connection import Connection
from player.backends.dynamixel.control_table import (
    BUS_WATCHDOG,
    HARDWARE_ERROR_STATUS,
    decode_velocity_position,
)
from player.backends.dynamixel.fault_guard import FaultGuard
from player.backends.dynamixel.faults import diagnose_read_failure
from player.backends.dynamixel.sync import SyncReadFailure
from player.errors import BackendError, PlayerWarning

#: The names of the counters :meth:`TickIO.stats` reports (with ``fast_sync_read`` and ``late_replies``).
COUNTERS = (
    "ticks",
    "sends",
    "read_retries",
    "failed_ticks",
    "clamped_setpoints",
    "hardware_checks",
    "check_failures",
    "watchdog_rearms",
    "host_stalls",
)


class TickIO:
    """Goals out and state in, once per tick, on an open connection.

    Args:
        connection: The connection (its Sync Read, Sync Write, mappings and limits).
        guard: The fault guard (hardware checks, watchdog re-arm, the safe stop).
        counts: The backend's counters (see :data:`COUNTERS`).
        check_every: Ticks between polls of Hardware Error Status (and, offset by half, of the watchdog).
        give_up_s: Time (s) of failed reads in a row before the safe stop.
    """

    def __init__(
        self,
        connection: Connection,
        guard: FaultGuard,
        counts: dict[str, int],
        *,
        check_every: int,
        give_up_s: float,
    ) -> None:
        self.connection = connection
        self.guard = guard
        self.check_every = check_every
        self.give_up_s = give_up_s
        robot = connection.robot
        self.joint_names = robot.joint_names
        self.max_consecutive_failures = robot.bus.max_consecutive_failures
        #: The last good state, returned (stale) by a tick whose read failed.
        self.last = JointState(robot.home, (0.0,) * len(connection.ids))
        self._counts = counts
        self._first_send = True
        self._check_after_failure = False
        self._clamp_warned: set[str] = set()
        self._consecutive_failures = 0
        #: perf_counter() when the first read of the current run of failed ticks started.
        self._failing_since = 0.0
        #: Running mean duration of a successful read (s), for the retry budget.
        self._read_s = 0.002

    def reset(self) -> None:
        """A new connection starts clean: no failures yet, the watchdogs still to be read before the first goal."""
        self._first_send = True
        self._consecutive_failures = 0
        self._check_after_failure = False

    def read_at_open(self) -> JointState:
        """The first tick read (three tries); falls back to plain Sync Read if Fast Sync Read never answers."""
        link = self.connection
        reader = link.reader
        assert reader is not None
        failure: SyncReadFailure | None = None
        for _ in range(3):
            try:
                self.last = self.decode(reader.read())
                return self.last
            except SyncReadFailure as exc:
                failure = exc
        if not link.fast:
            assert failure is not None
            raise failure
        warnings.warn(
            "dynamixel: Fast Sync Read did not answer; using plain Sync Read", PlayerWarning, stacklevel=3
        )
        link.build_transfers(fast=False)
        return self.read_at_open()

    # -- per tick -----------------------------------------------------------------------------------------

    def send(self, positions: Sequence[float]) -> None:
        """Send goal positions (rad) in ONE unacknowledged Sync Write; beyond-limit values are clamped and counted.

        Raises:
            BackendError: Wrong number of positions, a non-finite value, or the backend stopped after a fault.
        """
        self.guard.check_usable()
        link = self.connection
        if len(positions) != len(link.ids):
            raise BackendError(
                f"expected {len(link.ids)} positions ({', '.join(self.joint_names)}), found {len(positions)}"
            )
        pulses = []
        for i, rad in enumerate(positions):
            if not math.isfinite(rad):
                raise BackendError(f"non-finite setpoint {rad} for joint {self.joint_names[i]}; nothing sent")
            p = link.maps[i].pulses(rad)
            low, high = link.limits[i]
            if p < low or p > high:
                p = low if p < low else high
                self._note_clamp(i)
            pulses.append(p)
        if self._first_send:
            # Until the watchdogs were read once: a lost reply must not leave a trip of the pause before
            # playback to the periodic poll, which would blame the bus for it.
            self._first_send = not self.guard.rearm_watchdog_if_tripped()
        elif self.guard.host_was_silent():
            self._counts["host_stalls"] += 1
            self.guard.rearm_watchdog_if_tripped()
        writer = link.writer
        assert writer is not None
        writer.send(pulses)
        self._counts["sends"] += 1

    def read(self, dt: float) -> JointState:
        """Present positions (rad) and velocities (rad/s) from ONE (Fast) Sync Read, retried within ``dt`` (s).

        Raises:
            CommunicationError: After ``give_up_s`` of failed ticks (after a safe stop).
            ServoHardwareError: When a servo reports a hardware error (after a safe stop).
        """
        self.guard.check_usable()
        link = self.connection
        reader = link.reader
        bus = link.require_bus()
        assert reader is not None
        counts = self._counts
        counts["ticks"] += 1
        start = time.perf_counter()
        while True:
            attempt = time.perf_counter()
            try:
                state = self.decode(reader.read())
                break
            except SyncReadFailure as exc:
                # Retry while a successful read (much shorter than a timed-out one) still fits in the tick.
                if time.perf_counter() + self._read_s <= start + dt:
                    counts["read_retries"] += 1
                    continue
                return self._failed_tick(exc, start)
        self._read_s += 0.1 * (time.perf_counter() - attempt - self._read_s)
        self._consecutive_failures = 0
        self.last = state
        if bus.alerts:
            self.guard.check_hardware(sorted(bus.alerts))
        tick = counts["ticks"]
        if tick % self.check_every == 0 or self._check_after_failure:
            self._check_after_failure = False
            self.guard.poll(HARDWARE_ERROR_STATUS)
        elif tick % self.check_every == self.check_every // 2:
            self.guard.poll(BUS_WATCHDOG)
        return state

    def decode(self, blocks: list[list[int]]) -> JointState:
        """Joint positions and velocities from the servos' present velocity + position blocks."""
        positions = []
        velocities = []
        for mapping, data in zip(self.connection.maps, blocks, strict=True):
            velocity, position = decode_velocity_position(data)
            velocities.append(mapping.rad_s(velocity))
            positions.append(mapping.rad(position))
        return JointState(tuple(positions), tuple(velocities))

    def _failed_tick(self, failure: SyncReadFailure, start: float) -> JointState:
        self._counts["failed_ticks"] += 1
        self._check_after_failure = True  # poll Hardware Error Status on the next tick that reads
        self._consecutive_failures += 1
        if self._consecutive_failures == 1:
            self._failing_since = start
        failing_s = time.perf_counter() - self._failing_since
        if self._consecutive_failures >= self.max_consecutive_failures and failing_s >= self.give_up_s:
            link = self.connection
            bus = link.require_bus()
            with bus.watchdogs_not_fed():  # pings of a dead bus need no keep-alive reads between them
                diagnosis = diagnose_read_failure(
                    bus, link.plans, failure, self._consecutive_failures, failing_s
                )
            self.guard.stop(diagnosis)
        return self.last._replace(stale=True)

    def _note_clamp(self, index: int) -> None:
        self._counts["clamped_setpoints"] += 1
        name = self.joint_names[index]
        if name not in self._clamp_warned:
            self._clamp_warned.add(name)
            warnings.warn(
                f"dynamixel: setpoint for joint {name} beyond its limits; clamped (counted in stats)",
                PlayerWarning,
                stacklevel=4,
            )

    # -- counters -----------------------------------------------------------------------------------------

    def stats(self) -> dict[str, float]:
        """Counters: ticks, sends, read_retries, failed_ticks, clamped_setpoints, hardware_checks, ... ."""
        out = {k: float(v) for k, v in self._counts.items()}
        out["fast_sync_read"] = float(self.connection.fast)
        if self.connection.bus is not None:
            out["late_replies"] = float(self.connection.bus.late_reply_count)
        return out
