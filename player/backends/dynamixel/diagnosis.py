"""Diagnose a Dynamixel bus for a robot: what limits its control rate, and the rate one cycle achieves.

:func:`diagnose` checks, in order: the USB adapter's latency timer, that every servo of the robot answers at the
baud rate with the right model (and in time), its Return Delay Time, a latched hardware error, a tripped bus
watchdog, the firmware needed for Fast Sync Read, the baud rate, the rate rule the backend applies (a control
rate the wire cannot carry is refused), and the measured round trip of one control cycle. It returns a
:class:`DoctorReport` of :class:`Finding` s; ``player doctor`` prints them. Nothing moves: the measurement writes
each servo's own Profile Velocity back to it (the same size as a goal).

A finding that a command would fix says so as data (:attr:`Finding.remedy`), so that a command line can name its
own options and a script its own parameters.
"""

from __future__ import annotations

import math
import os
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

from player.backends.dynamixel.bus import ServoBus
from player.backends.dynamixel.control_table import (
    BUS_WATCHDOG,
    HARDWARE_ERROR_STATUS,
    MODELS,
    PRESENT_VELOCITY_POSITION,
    PROFILE_VELOCITY,
    RETURN_DELAY_TIME,
    RETURN_DELAY_UNIT_US,
    WATCHDOG_TRIPPED,
    decode_hardware_error,
    model_name,
)
from player.backends.dynamixel.lock import PortLock
from player.backends.dynamixel.port import adapter_latency_ms, latency_timer_path
from player.backends.dynamixel.sync import SyncReadFailure
from player.backends.dynamixel.wire_time import cycle_wire_time_s, highest_rate_hz, rate_refusal
from player.errors import CommunicationError, OptionError
from player.robot import JointSpec, Robot

#: How a check came out: passed, passed with a caveat, failed, or a fact without a verdict.
Status = Literal["ok", "warn", "FAIL", "info"]
OK: Status = "ok"
WARN: Status = "warn"
FAIL: Status = "FAIL"
INFO: Status = "info"

#: What would fix a finding: scan the port at every baud rate (the servo may be set to another), reboot the servo
#: (clears a latched hardware error), or ask for a lower control rate or a higher baud rate.
Remedy = Literal["scan_every_baud", "reboot", "lower_rate"]

#: A remedy in words, for a caller without a command line of its own (see :meth:`Finding.describe`).
REMEDY_WORDS: dict[Remedy, str] = {
    "scan_every_baud": " (scan the port with every baud rate)",
    "reboot": "; power-cycle it, or reboot it (the reboot parameter of diagnose)",
    "lower_rate": ": expected a lower rate or a higher baud rate",
}

#: How long a rebooted servo may take to answer again (s); X-series servos boot in well under a second.
REBOOT_WAIT_S = 3.0


@dataclass(frozen=True)
class Finding:
    """The outcome of one check.

    Attributes:
        status: ``ok``, ``warn``, ``FAIL`` or ``info``.
        check: What was checked: ``latency timer``, ``reboot``, ``servo``, ``hardware``, ``watchdog``, ``baud``,
            ``rate`` or ``round trip``.
        text: What was found, without the remedy.
        remedy: What would fix it (see :data:`Remedy`), or None.
        servo_id: The servo the remedy applies to (for ``reboot``), or None.
    """

    status: Status
    check: str
    text: str
    remedy: Remedy | None = None
    servo_id: int | None = None

    def describe(self) -> str:
        """The finding in one line, with its remedy in words."""
        return self.text + (REMEDY_WORDS[self.remedy] if self.remedy else "")


@dataclass(frozen=True)
class DoctorReport:
    """Every finding of :func:`diagnose`, in the order the checks ran.

    Attributes:
        robot: The robot's name.
        port: The serial port checked.
        baud: The baud rate checked at.
        rate: The control rate (Hz) the bus was checked for.
        findings: The findings.
    """

    robot: str
    port: str
    baud: int
    rate: float
    findings: tuple[Finding, ...]

    @property
    def failed(self) -> bool:
        """Whether any check failed."""
        return any(f.status == FAIL for f in self.findings)

    @property
    def warnings(self) -> int:
        """How many checks passed with a warning."""
        return sum(f.status == WARN for f in self.findings)


def diagnose(
    robot: Robot,
    port: str | None = None,
    baud: int | None = None,
    *,
    reboot: Sequence[int] = (),
    rate: float = 100.0,
    cycles: int = 200,
    on_finding: Callable[[Finding], None] | None = None,
) -> DoctorReport:
    """Check the bus of ``robot`` and measure the control rate it achieves; nothing moves.

    Args:
        robot: The robot whose servos are expected on the bus.
        port: The serial port; default ``robot.bus.port``.
        baud: The baud rate; default ``robot.bus.baud``.
        reboot: Servo IDs to send the Reboot instruction first (clears a latched hardware error; their RAM
            returns to defaults).
        rate: The control rate (Hz) the bus must sustain.
        cycles: Cycles per round-trip measurement.
        on_finding: Called with each finding as it is made (the checks take seconds: a command line prints them
            as they come). Bad input is refused before the first call.

    Returns:
        The findings; :attr:`DoctorReport.failed` when a check failed (a warning does not fail).

    Raises:
        OptionError: A ``reboot`` ID the robot lacks, or a ``rate`` or ``cycles`` out of range.
        InputError: The port is no serial device, or the baud rate is not supported.
        PortBusyError: Another player holds the port.
        CommunicationError: The port cannot be opened.
    """
    port = port or robot.bus.port
    baud = baud or robot.bus.baud
    names = {j.require_servo().id: j.name for j in robot.joints}
    _check_options(robot, names, reboot, rate, cycles)
    # Refuse a path that is no serial device, and a bad baud, before the first finding.
    lock = PortLock(port)
    lock.acquire()
    try:
        bus = ServoBus(port, baud, names=names)
    except BaseException:
        lock.release()
        raise
    findings: list[Finding] = []

    def add(finding: Finding) -> None:
        findings.append(finding)
        if on_finding is not None:
            on_finding(finding)

    try:
        add(latency_timer_finding(port))
        bus.open()
        _run_checks(bus, robot, reboot, rate, cycles, add)
    finally:
        bus.close()
        lock.release()
    return DoctorReport(robot.name, port, baud, rate, tuple(findings))


def _run_checks(
    bus: ServoBus,
    robot: Robot,
    reboot: Sequence[int],
    rate: float,
    cycles: int,
    add: Callable[[Finding], None],
) -> None:
    """The checks that talk to the servos, in order, each finding passed to ``add``."""
    for servo_id in reboot:
        add(_reboot(bus, servo_id))
    present: list[int] = []
    firmware_ok = True
    return_delay_us = robot.bus.return_delay_us
    for joint in robot.joints:
        servo_findings, answered, fast = _check_servo(bus, joint, bus.baud, return_delay_us)
        for finding in servo_findings:
            add(finding)
        if answered:
            present.append(joint.require_servo().id)
            firmware_ok &= fast
    add(_baud_finding(bus.baud))
    fast = firmware_ok and robot.bus.fast_sync_read
    add(rate_finding(len(robot.joints), bus.baud, fast, return_delay_us, rate))
    if present:
        for finding in _measure(bus, present, bus.baud, fast, return_delay_us, rate, cycles):
            add(finding)


def _check_options(
    robot: Robot, names: dict[int, str], reboot: Sequence[int], rate: float, cycles: int
) -> None:
    unknown = [i for i in reboot if i not in names]
    if unknown:
        raise OptionError(
            f"servo {unknown[0]} is not in {robot.source}; expected one of: {', '.join(map(str, sorted(names)))}",
            field="reboot",
        )
    if not (math.isfinite(rate) and rate > 0.0):
        raise OptionError(f"expected a number of Hz > 0, found {rate}", field="rate")
    if cycles < 1:
        raise OptionError(f"expected a number of cycles >= 1, found {cycles}", field="cycles")


def percentile(values: list[float], fraction: float) -> float:
    """Nearest-rank percentile: the smallest value with at least ``fraction`` of ``values`` at or below it."""
    ordered = sorted(values)
    return ordered[max(0, math.ceil(fraction * len(ordered)) - 1)]


def latency_timer_finding(port: str) -> Finding:
    """The USB adapter's latency timer: every reply waits for it in the adapter (Linux FTDI default 16 ms)."""
    latency = adapter_latency_ms(port)
    sysfs = latency_timer_path(port)
    if latency is None:
        if "/pts/" in os.path.realpath(port):  # a pty has no sysfs entry: naming a path would mislead
            return Finding(INFO, "latency timer", "none: a pseudo-terminal (emulator?)")
        return Finding(INFO, "latency timer", f"none: not a USB-serial adapter ({sysfs} does not exist)")
    if latency <= 1:
        return Finding(OK, "latency timer", f"{latency} ms ({sysfs})")
    return Finding(
        FAIL,
        "latency timer",
        f"{latency} ms: every reply waits up to {latency} ms in the adapter. Fix now: "
        f'echo 1 | sudo tee {sysfs}; for good: a udev rule that sets ATTR{{device/latency_timer}}="1"',
    )


def _reboot(bus: ServoBus, servo_id: int) -> Finding:
    """Send the Reboot instruction and wait for the servo to answer again."""
    label = bus.describe(servo_id)
    try:
        before = bus.read(servo_id, HARDWARE_ERROR_STATUS)
        bus.reboot(servo_id)
    except CommunicationError as exc:
        return Finding(FAIL, "reboot", f"{label}: {exc}")
    deadline = time.monotonic() + REBOOT_WAIT_S
    while bus.ping(servo_id) is None:
        if time.monotonic() > deadline:
            return Finding(
                FAIL, "reboot", f"{label} sent Reboot but does not answer after {REBOOT_WAIT_S:g} s"
            )
    cleared = f", hardware error {', '.join(decode_hardware_error(before))} cleared" if before else ""
    return Finding(OK, "reboot", f"{label} rebooted (RAM back to defaults{cleared})")


def _check_servo(
    bus: ServoBus, joint: JointSpec, baud: int, wanted_rdt_us: int
) -> tuple[list[Finding], bool, bool]:
    """One servo: answers, model, in time, return delay, hardware error, watchdog, firmware.

    Returns:
        The findings, whether it answers reads (it is measured then), and whether it has Fast Sync Read.
    """
    servo = joint.require_servo()
    servo_id, model = servo.id, MODELS[servo.model]
    found: list[Finding] = []
    ping = bus.ping(servo_id)
    label = bus.describe(servo_id)
    if ping is None:
        return (
            [Finding(FAIL, "servo", f"{label} does not answer at {baud} baud", "scan_every_baud")],
            False,
            False,
        )
    if bus.late_reply_ms is not None:
        found.append(
            Finding(
                WARN,
                "servo",
                f"{label} answers late: its reply came {bus.late_reply_ms:.1f} ms after the request, "
                f"{bus.reply_allowance_ms:.1f} ms were allowed; allowing {bus.port.latency_ms:g} ms of latency "
                "from now on (an adapter latency timer above 1 ms, a loaded host, or a long Return Delay Time)",
            )
        )
    if ping.model_number != model.model_number:
        found.append(
            Finding(FAIL, "servo", f"{label} is a {model_name(ping.model_number)}, expected {model.name}")
        )
        return found, False, False
    try:
        rdt_us = bus.read(servo_id, RETURN_DELAY_TIME) * RETURN_DELAY_UNIT_US
    except CommunicationError as exc:
        # Status Return Level 0 answers Ping only; the player sets it to 2 on connect (RAM).
        found.append(
            Finding(
                WARN,
                "servo",
                f"{label} {model.name} firmware {ping.firmware} answers Ping but not Read ({exc}): "
                "Status Return Level 0? the player sets it to 2 on connect; left out of the measurement",
            )
        )
        return found, False, False
    found.extend(_latched_states(bus, servo_id, label))
    fast = model.supports_fast_sync_read(ping.firmware)
    notes = []
    if not fast:
        notes.append(f"Fast Sync Read needs firmware >= {model.fast_sync_read_firmware}: plain Sync Read")
    if rdt_us != wanted_rdt_us:
        notes.append(f"the player sets return delay {wanted_rdt_us} us on connect")
    found.append(
        Finding(
            WARN if notes else OK,
            "servo",
            f"{label} {model.name} firmware {ping.firmware}, return delay {rdt_us} us"
            + (f" ({'; '.join(notes)})" if notes else ""),
        )
    )
    return found, True, fast


def _latched_states(bus: ServoBus, servo_id: int, label: str) -> list[Finding]:
    """A latched hardware error (fails) and a tripped bus watchdog (warns: safe, cleared on connect)."""
    found = []
    try:
        status = bus.read(servo_id, HARDWARE_ERROR_STATUS)
    except CommunicationError:
        status = 0
    if status:
        found.append(
            Finding(
                FAIL,
                "hardware",
                f"{label}: hardware error {', '.join(decode_hardware_error(status))} (Hardware Error "
                "Status 70): torque stays off until the servo reboots",
                "reboot",
                servo_id,
            )
        )
    try:
        tripped = bus.read(servo_id, BUS_WATCHDOG) == WATCHDOG_TRIPPED
    except CommunicationError:
        tripped = False
    if tripped:
        found.append(
            Finding(
                WARN,
                "watchdog",
                f"{label}: bus watchdog tripped (reads 255): a player stopped talking while torque was on "
                "(killed or crashed); the servo stopped where it was and ignores goals until 0 is written to "
                "Bus Watchdog (98). `player play` and `player teach` clear it on connect",
            )
        )
    return found


def _baud_finding(baud: int) -> Finding:
    if baud < 1_000_000:
        return Finding(
            WARN, "baud", f"{baud} baud: wire time alone limits the loop; 1 Mbps or more is recommended"
        )
    return Finding(OK, "baud", f"{baud} baud")


def rate_finding(servos: int, baud: int, fast: bool, return_delay_us: int, rate: float) -> Finding:
    """The rate rule the backend applies: FAIL exactly where the backend (and so ``play``) refuses ``rate``."""
    mode = "Fast Sync Read" if fast else "Sync Read"
    why = rate_refusal(servos, baud, rate, fast=fast, return_delay_us=return_delay_us)
    if why is not None:
        return Finding(FAIL, "rate", f"{rate:g} Hz: {why} ({mode}); play refuses it", "lower_rate")
    highest = highest_rate_hz(servos, baud, fast=fast, return_delay_us=return_delay_us)
    return Finding(OK, "rate", f"{rate:g} Hz fits: up to {highest:.0f} Hz for {servos} servos with {mode}")


def _measure(
    bus: ServoBus, ids: list[int], baud: int, fast_ok: bool, wanted_rdt_us: int, rate: float, cycles: int
) -> list[Finding]:
    """Time ``cycles`` Sync Write + Sync Read cycles (and + Fast Sync Read where ``fast_ok``)."""
    # Write each servo's own Profile Velocity back (4 bytes like a goal, harmless): the real tick's byte count.
    values = [bus.read(i, PROFILE_VELOCITY) for i in ids]
    rdt_us = max(bus.read(i, RETURN_DELAY_TIME) for i in ids) * 2
    writer = bus.sync_writer(PROFILE_VELOCITY, ids)
    found = []
    for fast in (False, True) if fast_ok else (False,):
        reader = bus.sync_reader(PRESENT_VELOCITY_POSITION, ids, fast=fast, return_delay_us=rdt_us)
        times: list[float] = []
        failures = 0
        for _ in range(cycles):
            start = time.perf_counter()
            writer.send(values)
            try:
                reader.read()
            except SyncReadFailure:
                failures += 1
                continue
            times.append(time.perf_counter() - start)
        name = "SW + FSR" if fast else "SW + SR"
        if not times:
            found.append(Finding(FAIL, "round trip", f"{name}: every one of {cycles} cycles failed"))
            continue
        # The verdict on the rate is the backend's rule (the "rate" finding); a measurement only warns: it runs
        # at the servos' present return delay, and plain Sync Read is measured also where play uses Fast.
        limit_s = cycle_wire_time_s(len(ids), baud, fast=fast, return_delay_us=rdt_us)
        found.append(_round_trip(name, times, failures, cycles, limit_s, rate, played=fast_ok == fast))
        if rdt_us != wanted_rdt_us:
            projected = cycle_wire_time_s(len(ids), baud, fast=fast, return_delay_us=wanted_rdt_us)
            found.append(
                Finding(
                    INFO,
                    "round trip",
                    f"{name}: with return delay {wanted_rdt_us} us (set on connect) the wire-time limit is "
                    f"{1 / projected:.0f} Hz",
                )
            )
    return found


def _round_trip(
    name: str, times: list[float], failures: int, cycles: int, limit_s: float, rate: float, *, played: bool
) -> Finding:
    """The verdict on one measured kind of cycle: lost cycles fail, a slow one warns."""
    mean = statistics.fmean(times)
    p99 = percentile(times, 0.99)
    achievable = 1.0 / mean
    failed_share = failures / cycles
    slow = played and achievable < rate
    lossy = failed_share > 0.05 and failures > 2  # dropped or corrupt replies: cabling, termination, baud
    status = FAIL if lossy else WARN if failures or slow else OK
    note = "; slower than the rate: play may miss ticks" if slow else ""
    return Finding(
        status,
        "round trip",
        f"{name}: mean {mean * 1000:.2f} ms, p99 {p99 * 1000:.2f} ms, {failures} failed of {cycles} -> "
        f"~{achievable:.0f} Hz achievable (wire-time limit {1 / limit_s:.0f} Hz = {achievable * limit_s:.0%}; "
        f"needed {rate:g} Hz){note}",
    )
