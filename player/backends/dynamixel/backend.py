"""The Dynamixel backend: a robot's joints driven over one Protocol 2.0 bus through dynamixel-sdk.

Lifecycle (plain class): ``open()`` locks the port, finds every servo (all missing IDs and wrong models in one
error), refuses servos with a hardware error, configures them with acknowledged writes, arms the bus watchdog and
switches torque on; each tick ``send()`` is ONE unacknowledged Sync Write of the goal positions and ``read()`` ONE
(Fast) Sync Read of present velocity + position; ``close()`` always leaves the bus safe.

Faults. A failed read is retried while a successful one still fits in the tick (``dt`` from the start of
``read()``); a tick whose read fails returns the last good state and is counted. The backend makes a safe stop
per ``robot.bus.on_fault`` (``hold``: torque stays on at the last goal; ``torque_off``) and raises ONE error
once reads have failed for ``give_up_s`` of time in a row (and for at least ``robot.bus.max_consecutive_failures``
ticks): :class:`~player.errors.CommunicationError` naming the servos that stopped answering, found by pinging
each. Time, not a count of ticks: a host or emulator descheduled for a few ticks' worth must not end a play,
while a cut cable still stops it within ``give_up_s``. Or when a servo reports a hardware error
(:class:`~player.errors.ServoHardwareError` with servo, joint and decoded bits). Hardware errors are seen
through the Alert bit of any status packet, a poll of Hardware Error Status every ``check_every`` ticks and on
the first good tick after a failed one, and a read of it from every servo still answering once failures
persist.

Bus watchdog. The servos stop when no packet reaches them for ``robot.bus.watchdog_s``. The port measures the gap
between the broadcast packets it writes (every tick's Sync Write and Sync Read reach every servo). When that gap
exceeded the watchdog period, the host itself was silent (descheduled, or a pause before playback): the trip is
the watchdog doing its job and says nothing about the bus, so the tripped servos are re-armed before the next
goal and the play goes on (counted in ``host_stalls`` and ``watchdog_rearms``; the goals the loop missed meanwhile
are the loop's to report). A trip while the host kept sending (every measured gap shorter than the period) means
packets were lost on the way: a fault, whose message gives the longest gap measured.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Sequence

from player.backends.base import Backend, Capabilities, JointState
from player.backends.dynamixel.bus import ServoBus, SyncReader, SyncReadFailure, SyncWriter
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
    WATCHDOG_TRIPPED,
    PositionMapping,
    Register,
    decode_velocity_position,
    return_delay_units,
    watchdog_units,
)
from player.backends.dynamixel.faults import diagnose_read_failure, hardware_error
from player.backends.dynamixel.lock import PortLock
from player.backends.dynamixel.setup import (
    ServoPlan,
    clear_profile,
    configure_servo,
    ensure_eeprom,
    find_servos,
    torque_on_where_it_stands,
)
from player.errors import (
    BackendError,
    CommunicationError,
    NotSupportedError,
    PlayerError,
    PlayerWarning,
    ServoHardwareError,
    UnknownNameError,
)
from player.robot import JointSpec, Robot
from player.signals import signals_deferred, sigterm_raises

#: A joint found outside its limits at torque-on comes back at this fraction of its speed limit...
RETURN_SPEED_FRACTION = 0.2
#: ...and must be back within this long.
RETURN_TIMEOUT_S = 10.0
#: "Back" means within this many pulses of its goal (a few encoder counts of settling).
RETURN_TOLERANCE_PULSES = 5
#: Give up after reads have failed for this long (s) when the robot file does not say (``bus.give_up_ms``). Long
#: enough for a host or an emulator descheduled for a quarter of a second on a loaded machine (seen: 0.1-0.24 s);
#: meanwhile the servos keep following the goals, and the bus watchdog still guards against a dead host.
DEFAULT_GIVE_UP_S = 0.5
#: A broadcast gap this close to the watchdog period may have tripped it (the servo sees a packet a wire time later).
WATCHDOG_MARGIN_S = 0.005
#: During sequences of unicast requests, a keep-alive broadcast whenever none went out for this share of the
#: watchdog period (the servos not addressed would otherwise starve; see ServoBus.keep_watchdogs_fed).
KEEP_ALIVE_FRACTION = 0.25


class DynamixelBackend(Backend):
    """A robot's joints on a Dynamixel X-series bus (see the module docstring for the fault policy).

    Args:
        robot: The robot description (joints, servo IDs and models, bus settings).
        port: Serial device; default ``robot.bus.port``.
        baud: Baud rate; default ``robot.bus.baud``.
        dt: Control period (s): the budget for retrying a failed read within one tick.
        latency_ms: Reply latency allowed in timeouts (None = the adapter's latency timer, 10 ms on a pty, 2 ms on
            a native UART; see :mod:`player.backends.dynamixel.port`).
        check_every: Ticks between polls of Hardware Error Status (and, offset by half, of the watchdog).
        give_up_s: Time (s) of failed reads in a row before the safe stop; None = ``robot.bus.give_up_s`` (the
            robot file's ``bus.give_up_ms``, by default :data:`DEFAULT_GIVE_UP_S`).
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
        dt: float = 0.01,
        latency_ms: float | None = None,
        check_every: int = 50,
        give_up_s: float | None = None,
    ) -> None:
        robot.require_servos()  # a joint without a servo is refused, named, before the port is touched
        self.robot = robot
        self.joint_names = robot.joint_names
        self.port_name = port or robot.bus.port
        self.baud = baud or robot.bus.baud
        self.dt = dt
        self.latency_ms = latency_ms
        self.check_every = max(2, check_every)
        if give_up_s is None:
            give_up_s = robot.bus.give_up_s
        if not (math.isfinite(give_up_s) and give_up_s >= 0.0):
            raise ValueError(f"give_up_s must be a finite number of seconds >= 0, got {give_up_s}")
        self.give_up_s = float(give_up_s)
        self._ids = tuple(j.require_servo().id for j in robot.joints)
        self._models = tuple(MODELS[j.require_servo().model] for j in robot.joints)
        self._maps = tuple(_mapping(j) for j in robot.joints)
        # Validated now, so that a bad robot file fails before the port is touched.
        self._limits = tuple(
            m.pulse_limits(j.lower, j.upper, j.name, (j.unit, j.scale))
            for m, j in zip(self._maps, robot.joints, strict=True)
        )
        self._plans = tuple(
            ServoPlan(j.require_servo().id, j.name, model, low, high)
            for j, model, (low, high) in zip(robot.joints, self._models, self._limits, strict=True)
        )
        self._watchdog = watchdog_units(robot.bus.watchdog_s)
        self._return_delay = return_delay_units(robot.bus.return_delay_us)
        self._lock = PortLock(self.port_name)
        self._bus: ServoBus | None = None
        self._reader: SyncReader | None = None
        self._writer: SyncWriter | None = None
        self._polls: dict[Register, SyncReader] = {}
        self._fast = False
        self._firmware: dict[int, int] = {}
        self._torque = [False] * len(self._ids)
        self._last = JointState(robot.home, (0.0,) * len(self._ids))
        self._fault: PlayerError | None = None
        self._first_send = True
        self._check_after_failure = False
        self._clamp_warned: set[str] = set()
        self._consecutive_failures = 0
        #: perf_counter() when the first read of the current run of failed ticks started.
        self._failing_since = 0.0
        #: Running mean duration of a successful read (s), for the retry budget.
        self._read_s = 0.002
        self._counts = dict.fromkeys(
            ("ticks", "sends", "read_retries", "failed_ticks", "clamped_setpoints", "hardware_checks",
             "check_failures", "watchdog_rearms", "host_stalls"),
            0,
        )  # fmt: skip

    # -- lifecycle ----------------------------------------------------------------------------------------

    def open(self) -> None:
        """Lock the port, find and configure every servo, arm the watchdog, torque on.

        Raises:
            PortBusyError: Another player holds the port.
            CommunicationError: Servos missing or of the wrong model (all listed), or a refused write.
            ServoHardwareError: A servo already reports a hardware error.
        """
        if self._bus is not None:
            return
        with sigterm_raises():  # a kill mid-connect must not leave torque on with the watchdog unarmed
            self._lock.acquire()
            # A new connection starts clean: a fault of an earlier one must not refuse this one's goals.
            self._fault = None
            self._first_send = True
            self._consecutive_failures = 0
            self._check_after_failure = False
            names = {j.require_servo().id: j.name for j in self.robot.joints}
            try:
                self._bus = ServoBus(self.port_name, self.baud, names=names, latency_ms=self.latency_ms)
                self._bus.open()
                self._firmware = find_servos(self._bus, self._plans)
                self._fast = self.robot.bus.fast_sync_read and all(
                    p.model.supports_fast_sync_read(self._firmware[p.servo_id]) for p in self._plans
                )
                self._check_hardware(self._ids)
                self._configure()
                self._last = self._read_once_at_open()
                self._warn_late_replies()
                if self._bus.alerts:  # a servo that failed while being configured is refused now
                    self._check_hardware(sorted(self._bus.alerts))
            except BaseException:
                with signals_deferred():
                    self._abort_open()
                raise

    def close(self) -> None:
        """Disarm the watchdog, torque off if configured (else hold), close the port, release the lock.

        Idempotent, and safe after any error; problems while making the bus safe become a PlayerWarning.
        """
        bus = self._bus
        if bus is None:
            return
        with signals_deferred():  # a Ctrl-C hammered during close waits until every servo is done
            problems = self._make_safe(bus)
            if problems:
                warnings.warn(
                    "dynamixel: the bus may not be safe after close: " + "; ".join(dict.fromkeys(problems)),
                    PlayerWarning,
                    stacklevel=2,
                )

    def _make_safe(self, bus: ServoBus) -> list[str]:
        """Disarm every watchdog, torque off where configured, release the port; return what failed."""
        problems: list[str] = []
        bus.keep_watchdogs_fed(0.0, None)  # disarming them one by one: nothing left to feed
        try:
            if bus.is_open:
                # After a fault under on_fault=torque_off, a servo that could not be switched off then (a lost
                # packet, a loose cable that came back) gets another try here.
                torque_off = self.robot.bus.torque_off_on_close or (
                    self._fault is not None and self.robot.bus.on_fault == "torque_off"
                )
                for i, servo_id in enumerate(self._ids):
                    # Each step on its own: a watchdog that cannot be disarmed must not keep torque on.
                    try:
                        bus.write(servo_id, BUS_WATCHDOG, 0, attempts=2)
                    except PlayerError as exc:
                        problems.append(str(exc))
                    if torque_off and self._torque[i]:
                        try:
                            bus.write(servo_id, TORQUE_ENABLE, 0, attempts=2)
                            self._torque[i] = False
                        except PlayerError as exc:
                            problems.append(str(exc))
        finally:
            self._release()
        return problems

    def _abort_open(self) -> None:
        """A failed open leaves the bus as it found it, or safer: torque off and watchdog off where we set them."""
        bus = self._bus
        if bus is not None:
            bus.keep_watchdogs_fed(0.0, None)
        try:
            if bus is not None and bus.is_open:
                for i, servo_id in enumerate(self._ids):
                    if not self._torque[i]:
                        continue
                    # Each write on its own: a lost reply to one must not leave the other undone.
                    for register in (TORQUE_ENABLE, BUS_WATCHDOG):
                        try:
                            bus.write(servo_id, register, 0, attempts=2)
                        except PlayerError:
                            pass
                    self._torque[i] = False
        finally:
            self._release()

    def _warn_late_replies(self) -> None:
        """Say once that servos answered after the allowance while connecting (and what it is now)."""
        bus = self._require_bus()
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

    def _release(self) -> None:
        if self._bus is not None:
            self._bus.close()
        self._bus = None
        self._reader = None
        self._writer = None
        self._lock.release()

    # -- open() steps --------------------------------------------------------------------------------------

    def _configure(self) -> None:
        bus = self._require_bus()
        for plan in self._plans:
            if configure_servo(bus, plan, self._return_delay):
                self._torque[self._ids.index(plan.servo_id)] = False
        rdt_us = self._return_delay * RETURN_DELAY_UNIT_US
        self._reader = bus.sync_reader(
            PRESENT_VELOCITY_POSITION, self._ids, fast=self._fast, return_delay_us=rdt_us
        )
        self._writer = bus.sync_writer(GOAL_POSITION, self._ids)
        self._polls = {
            r: bus.sync_reader(r, self._ids, fast=self._fast) for r in (HARDWARE_ERROR_STATUS, BUS_WATCHDOG)
        }
        if self._watchdog:
            # From the first servo armed on, a broadcast at least every quarter watchdog period, whatever
            # sequence of unicast requests to the others follows (torque on here, teach's compliant switch).
            bus.keep_watchdogs_fed(KEEP_ALIVE_FRACTION * self.robot.bus.watchdog_s, self._keep_alive)
        self._torque_on(range(len(self._plans)))

    def _keep_alive(self) -> None:
        """One broadcast that every servo hears: a 1-byte (Fast) Sync Read of Bus Watchdog (see ServoBus)."""
        try:
            self._polls[BUS_WATCHDOG].read()
        except SyncReadFailure:
            self._counts["check_failures"] += 1  # it reached the servos all the same; the polls look again

    def _torque_on(self, indices: Sequence[int]) -> None:
        """Torque on where each servo stands; joints outside their limits come back in slowly first."""
        bus = self._require_bus()
        returning: dict[int, int] = {}
        for i in indices:
            plan = self._plans[i]
            slow = self._maps[i].velocity_units(RETURN_SPEED_FRACTION * self.robot.joints[i].velocity_limit)
            # Marked before the writes: an error or Ctrl-C between "torque on" and the return must still let
            # _abort_open switch it off and disarm its watchdog.
            self._torque[i] = True
            present, goal = torque_on_where_it_stands(bus, plan, self._watchdog, abs(slow))
            if goal != present:
                returning[plan.servo_id] = goal
                unit, size = self.robot.joints[i].readable
                warnings.warn(
                    f"dynamixel: joint {plan.joint} is at {self._maps[i].rad(present) / size:.1f} {unit}, outside "
                    f"its limits; bringing it back to {self._maps[i].rad(goal) / size:.1f} {unit} slowly before "
                    "playing",
                    PlayerWarning,
                    stacklevel=4,
                )
        if returning:
            self._wait_until_back(returning)

    def _wait_until_back(self, goals: dict[int, int]) -> None:
        """Wait (bounded) for joints returning into their limits on a slow servo profile, then clear it."""
        bus = self._require_bus()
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
                self._check_hardware(sorted(bus.alerts))
        for servo_id in goals:
            clear_profile(bus, servo_id)
        if pending:
            names = ", ".join(self._plans[self._ids.index(i)].joint for i in pending)
            raise CommunicationError(
                f"{names} did not come back within the limits in {RETURN_TIMEOUT_S:g} s (blocked, or too weak?)"
            )

    def _read_once_at_open(self) -> JointState:
        """The first tick read (three tries); falls back to plain Sync Read if Fast Sync Read never answers."""
        reader = self._reader
        assert reader is not None
        failure: SyncReadFailure | None = None
        for _ in range(3):
            try:
                return self._decode(reader.read())
            except SyncReadFailure as exc:
                failure = exc
        if not self._fast:
            assert failure is not None
            raise failure
        warnings.warn(
            "dynamixel: Fast Sync Read did not answer; using plain Sync Read", PlayerWarning, stacklevel=3
        )
        self._fast = False
        bus = self._require_bus()
        rdt_us = self._return_delay * RETURN_DELAY_UNIT_US
        self._reader = bus.sync_reader(
            PRESENT_VELOCITY_POSITION, self._ids, fast=False, return_delay_us=rdt_us
        )
        self._polls = {r: bus.sync_reader(r, self._ids, fast=False) for r in self._polls}
        return self._read_once_at_open()

    # -- per tick -----------------------------------------------------------------------------------------

    def send(self, positions: Sequence[float]) -> None:
        """Send goal positions (rad) in ONE unacknowledged Sync Write; beyond-limit values are clamped and counted.

        Raises:
            BackendError: Wrong number of positions, a non-finite value, or the backend stopped after a fault.
        """
        self._check_usable()
        if len(positions) != len(self._ids):
            raise BackendError(
                f"expected {len(self._ids)} positions ({', '.join(self.joint_names)}), got {len(positions)}"
            )
        pulses = []
        for i, rad in enumerate(positions):
            if not math.isfinite(rad):
                raise BackendError(f"non-finite setpoint {rad} for joint {self.joint_names[i]}; nothing sent")
            p = self._maps[i].pulses(rad)
            low, high = self._limits[i]
            if p < low or p > high:
                p = low if p < low else high
                self._note_clamp(i)
            pulses.append(p)
        if self._first_send:
            # Until the watchdogs were read once: a lost reply must not leave a trip of the pause before
            # playback to the periodic poll, which would blame the bus for it.
            self._first_send = not self._rearm_watchdog_if_tripped()
        elif self._host_was_silent():
            self._counts["host_stalls"] += 1
            self._rearm_watchdog_if_tripped()
        writer = self._writer
        assert writer is not None
        writer.send(pulses)
        self._counts["sends"] += 1

    def read(self) -> JointState:
        """Present positions (rad) and velocities (rad/s) from ONE (Fast) Sync Read, retried within the tick.

        Raises:
            CommunicationError: After ``max_consecutive_failures`` failed ticks (after a safe stop).
            ServoHardwareError: When a servo reports a hardware error (after a safe stop).
        """
        self._check_usable()
        reader = self._reader
        bus = self._require_bus()
        assert reader is not None
        counts = self._counts
        counts["ticks"] += 1
        start = time.perf_counter()
        while True:
            attempt = time.perf_counter()
            try:
                state = self._decode(reader.read())
                break
            except SyncReadFailure as exc:
                # Retry while a successful read (much shorter than a timed-out one) still fits in the tick.
                if time.perf_counter() + self._read_s <= start + self.dt:
                    counts["read_retries"] += 1
                    continue
                return self._failed_tick(exc, start)
        self._read_s += 0.1 * (time.perf_counter() - attempt - self._read_s)
        self._consecutive_failures = 0
        self._last = state
        if bus.alerts:
            self._check_hardware(sorted(bus.alerts))
        tick = counts["ticks"]
        if tick % self.check_every == 0 or self._check_after_failure:
            self._check_after_failure = False
            self._poll(HARDWARE_ERROR_STATUS)
        elif tick % self.check_every == self.check_every // 2:
            self._poll(BUS_WATCHDOG)
        return state

    def _decode(self, blocks: list[list[int]]) -> JointState:
        positions = []
        velocities = []
        for mapping, data in zip(self._maps, blocks, strict=True):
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
        if (
            self._consecutive_failures >= self.robot.bus.max_consecutive_failures
            and failing_s >= self.give_up_s
        ):
            bus = self._require_bus()
            with bus.watchdogs_not_fed():  # pings of a dead bus need no keep-alive reads between them
                diagnosis = diagnose_read_failure(
                    bus, self._plans, failure, self._consecutive_failures, failing_s
                )
            self._stop(diagnosis)
        return self._last._replace(stale=True)

    def _note_clamp(self, index: int) -> None:
        self._counts["clamped_setpoints"] += 1
        name = self.joint_names[index]
        if name not in self._clamp_warned:
            self._clamp_warned.add(name)
            warnings.warn(
                f"dynamixel: setpoint for joint {name} beyond its limits; clamped (counted in stats)",
                PlayerWarning,
                stacklevel=3,
            )

    # -- faults -------------------------------------------------------------------------------------------

    def _poll(self, register: Register) -> None:
        """A low-rate 1-byte Sync Read of Hardware Error Status or Bus Watchdog for every servo."""
        bus = self._require_bus()
        try:
            values = [register.decode(d) for d in self._polls[register].read()]
        except SyncReadFailure:
            self._counts["check_failures"] += 1
            return
        self._counts["hardware_checks"] += 1
        if register == HARDWARE_ERROR_STATUS:
            for servo_id, status in zip(self._ids, values, strict=True):
                if status:
                    self._stop(self._hardware_error(servo_id, status))
        else:
            tripped = [i for i, v in zip(self._ids, values, strict=True) if v == WATCHDOG_TRIPPED]
            if not tripped:
                bus.port.reset_broadcast_gap()
            elif self._host_was_silent(bus.port.longest_broadcast_gap_ms / 1000.0):
                self._counts["host_stalls"] += 1  # the host stalled between two ticks: not the bus's fault
                self._rearm(tripped)
            else:
                watchdog_ms = self.robot.bus.watchdog_s * 1000
                self._stop(
                    CommunicationError(
                        f"bus watchdog expired on {', '.join(bus.describe(i) for i in tripped)} "
                        f"(watchdog {watchdog_ms:g} ms), although the host sent a broadcast packet at least every "
                        f"{bus.port.longest_broadcast_gap_ms:.1f} ms (longest gap measured): the servos missed "
                        "packets the host sent (check cabling, power and termination) and stopped"
                    )
                )

    def _check_hardware(self, ids: Sequence[int]) -> None:
        """Read Hardware Error Status of ``ids`` one by one; raise (after a safe stop when open) on the first.

        While playing, a servo whose status cannot be read now is checked again on the next tick.
        """
        bus = self._require_bus()
        bus.alerts.difference_update(ids)
        for servo_id in ids:
            if self._reader is None:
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
                if self._reader is None:
                    raise error  # still in open(): nothing was switched on
                self._stop(error)

    def _hardware_error(self, servo_id: int, status: int) -> ServoHardwareError:
        return hardware_error(self._plans[self._ids.index(servo_id)], status, self.port_name)

    def _stop(self, error: PlayerError) -> None:
        """Safe stop per ``robot.bus.on_fault``, remember the fault, raise it."""
        self._fault = error
        if self._bus is not None:
            self._bus.keep_watchdogs_fed(0.0, None)  # stopped: no more packets but the safe stop's
        if self.robot.bus.on_fault == "torque_off" and self._bus is not None:
            for i, servo_id in enumerate(self._ids):
                try:
                    self._bus.write(servo_id, TORQUE_ENABLE, 0, attempts=1)
                    self._torque[i] = False
                except PlayerError:
                    pass  # a silent servo cannot be switched off; its watchdog stops it
        raise error

    def _host_was_silent(self, gap_s: float | None = None) -> bool:
        """Whether the host itself sent no broadcast for about a watchdog period (``gap_s``; default: until now)."""
        if not self._watchdog:
            return False
        port = self._require_bus().port
        if gap_s is None:
            if not port.last_broadcast_ms:
                return False
            gap_s = port.getCurrentTime() / 1000.0 - port.last_broadcast_ms / 1000.0
        return gap_s >= self.robot.bus.watchdog_s - WATCHDOG_MARGIN_S

    def _rearm_watchdog_if_tripped(self) -> bool:
        """Re-arm watchdogs the host's own silence tripped: a pause between open() and playback, a stalled host.

        Returns False when the watchdogs could not be read (a lost reply): nothing was re-armed.
        """
        try:
            values = self._polls[BUS_WATCHDOG].read()
        except SyncReadFailure:
            self._counts["check_failures"] += 1
            return False
        self._rearm(
            [i for i, d in zip(self._ids, values, strict=True) if BUS_WATCHDOG.decode(d) == WATCHDOG_TRIPPED]
        )
        return True

    def _rearm(self, servo_ids: Sequence[int]) -> None:
        """Clear and re-arm the watchdog of ``servo_ids`` (acknowledged); the gap measurement starts afresh."""
        bus = self._require_bus()
        # Measure afresh from before the writes: a silence during them (a lost reply waited for) is the host's.
        bus.port.reset_broadcast_gap()
        for servo_id in servo_ids:
            bus.write(servo_id, BUS_WATCHDOG, 0)
            bus.write(servo_id, BUS_WATCHDOG, self._watchdog)
            self._counts["watchdog_rearms"] += 1

    def _check_usable(self) -> None:
        if self._fault is not None:
            raise BackendError(f"the Dynamixel backend stopped after a fault: {self._fault}")
        if self._bus is None:
            raise BackendError(
                "the Dynamixel backend is not open (call open() or use it as a context manager)"
            )

    def _require_bus(self) -> ServoBus:
        if self._bus is None:
            raise BackendError("the Dynamixel backend is not open")
        return self._bus

    # -- teach support and counters -----------------------------------------------------------------------

    def set_torque(self, enabled: bool, joints: Sequence[str] | None = None) -> None:
        """Switch torque on or off (acknowledged writes). Switching on first sets goal = present position.

        The bus watchdog only runs while torque is on, so a limp joint never trips it.

        Raises:
            UnknownNameError: For a joint name the robot does not have.
            CommunicationError: When a servo does not acknowledge.
        """
        self._check_usable()
        bus = self._require_bus()
        names = self.joint_names if joints is None else tuple(joints)
        for name in names:
            if name not in self.joint_names:
                raise UnknownNameError("joint", name, self.joint_names)
        for name in names:
            i = self.joint_names.index(name)
            servo_id = self._ids[i]
            if enabled:
                # A watchdog that tripped while this servo held (torque on, host quiet) would refuse the goal.
                self._torque_on([i])
            else:
                bus.write(servo_id, TORQUE_ENABLE, 0)
                self._torque[i] = False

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
            CommunicationError: When a servo does not acknowledge.
        """
        names = self.joint_names if joints is None else tuple(joints)
        for name in names:
            if name not in self.joint_names:
                raise UnknownNameError("joint", name, self.joint_names)
        indices = [self.joint_names.index(n) for n in names]
        unsupported = [i for i in indices if not self._models[i].supports_current_based_position]
        if enabled and unsupported:
            which = ", ".join(f"{self.joint_names[i]} ({self._models[i].name})" for i in unsupported)
            raise NotSupportedError(f"no current-based position mode on {which}; nothing was changed")
        if not 0.0 < current_fraction <= 1.0:
            raise ValueError(f"current_fraction must be in (0, 1], got {current_fraction}")
        self._check_usable()
        bus = self._require_bus()
        mode = OPERATING_MODE_CURRENT_BASED_POSITION if enabled else OPERATING_MODE_POSITION
        for i in indices:
            plan = self._plans[i]
            bus.write(plan.servo_id, TORQUE_ENABLE, 0)  # Operating Mode is EEPROM
            self._torque[i] = False
            ensure_eeprom(bus, plan.servo_id, OPERATING_MODE, mode)
            if enabled:
                # A watchdog the host's own silence tripped makes goals read-only (Data Range Error); torque off
                # does not clear it. _torque_on below re-arms it.
                bus.write(plan.servo_id, BUS_WATCHDOG, 0)
                limit = bus.read(plan.servo_id, CURRENT_LIMIT)
                bus.write(plan.servo_id, GOAL_CURRENT, max(1, round(limit * current_fraction)))
            self._torque_on([i])

    @property
    def fast_sync_read(self) -> bool:
        """Whether the per-tick read uses Fast Sync Read (decided at open from the servos' firmware)."""
        return self._fast

    @property
    def firmware(self) -> dict[int, int]:
        """Firmware version per servo ID (known after open)."""
        return dict(self._firmware)

    def stats(self) -> dict[str, float]:
        """Counters: ticks, sends, read_retries, failed_ticks, clamped_setpoints, hardware_checks, ... ."""
        out = {k: float(v) for k, v in self._counts.items()}
        out["fast_sync_read"] = float(self._fast)
        if self._bus is not None:
            out["late_replies"] = float(self._bus.late_reply_count)
        return out


def _mapping(joint: JointSpec) -> PositionMapping:
    """How the joint's position maps to its servo's pulses (offset, direction, scale from the robot file)."""
    servo = joint.require_servo()
    return PositionMapping(servo.offset_rad, servo.direction, servo.scale)
