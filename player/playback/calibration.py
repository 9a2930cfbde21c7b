"""Calibration: a small, slow excitation of one joint at a time that measures its lag and its gravity offset.

For each joint in turn (the others hold where they stand), the excitation is: hold at a safe centre (the present
position, moved inside the limits by the amplitude and a margin) for :attr:`ExcitationSettings.hold_s`, then a
sine of small amplitude whose envelope rises over one period (a raised cosine: no jerk), a few periods at full
amplitude, and an envelope falling back to the centre. The whole run is an ordinary playback
(:class:`~player.playback.loop.Playback`): the soft start from the present pose, every command through the
:class:`~player.playback.safety.SafetyFilter`, a pre-flight check before anything moves, a stop request that
decelerates smoothly.

What is measured, per joint:

- **lag** (s): the phase of the measured position behind the command over the full-amplitude periods, from a
  least-squares fit of ``a sin(wt) + b cos(wt) + c`` to each (the frequency is known, whole periods make the fit
  exact for a sine), divided by ``w``. A controller holds each command for one tick (a zero-order hold), which
  delays it by ``dt / 2`` exactly (its phase is ``-w dt / 2``); the command is therefore fitted at the middle of
  its tick, and the lag is the servo's own, the same at every control rate. That is what the robot file's
  ``lag_s`` holds and what the lead ``auto`` sends ahead by (see ``sim/README.md``).
- **gravity offset**: the mean of measured minus commanded position over the second half of the hold (the first
  half lets the joint settle), in the joint's SI unit.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from player.backends.base import Backend
from player.errors import LimitViolationError, OptionError, UnknownOptionError
from player.playback.clock import Clock
from player.playback.loop import Playback, PlaybackSummary
from player.playback.options import PlaybackOptions
from player.playback.safety import preflight
from player.playback.schedule import animation_times, command_sampler
from player.playback.telemetry import Telemetry
from player.robot import JointSpec, Robot

__all__ = [
    "CalibrationResult",
    "Excitation",
    "ExcitationSettings",
    "JointCalibration",
    "JointExcitation",
    "calibrate",
    "plan_excitation",
]

#: The default amplitude of a hinge's sine (rad): 8 degrees.
HINGE_AMPLITUDE_RAD = math.radians(8.0)
#: The default amplitude of a slide's sine (m).
SLIDE_AMPLITUDE_M = 0.005
#: The amplitude never exceeds this share of the joint's range...
RANGE_SHARE = 0.1
#: ...nor makes the sine's peak speed or acceleration more than this share of the joint's limits.
LIMIT_SHARE = 0.25
#: The centre keeps this share of the range between the sine's extremes and the limits.
MARGIN_SHARE = 0.05


@dataclass(frozen=True)
class ExcitationSettings:
    """How each joint is excited.

    Attributes:
        frequency_hz: The sine's frequency (Hz).
        cycles: Full-amplitude periods measured.
        amplitude_rad: Amplitude of a hinge (rad); None for :data:`HINGE_AMPLITUDE_RAD`.
        amplitude_m: Amplitude of a slide joint (m); None for :data:`SLIDE_AMPLITUDE_M`. Either is reduced to fit
            the joint's range and limits.
        hold_s: Time held at the centre before the sine (s); its second half measures the gravity offset.
        settle_s: Time held at the centre after the sine, before the next joint (s).
        rate: The control rate (Hz).
    """

    frequency_hz: float = 0.5
    cycles: int = 4
    amplitude_rad: float | None = None
    amplitude_m: float | None = None
    hold_s: float = 1.0
    settle_s: float = 0.3
    rate: float = 100.0

    def validate(self) -> None:
        """Raise :class:`~player.errors.OptionError` naming a setting out of range."""
        if not (math.isfinite(self.frequency_hz) and 0.05 <= self.frequency_hz <= 5.0):
            raise OptionError(
                f"expected a frequency from 0.05 to 5 Hz, found {self.frequency_hz:g}", field="frequency_hz"
            )
        if not 1 <= self.cycles <= 100:
            raise OptionError(f"expected 1 to 100 cycles, found {self.cycles}", field="cycles")
        if self.amplitude_rad is not None and not (
            math.isfinite(self.amplitude_rad) and 0 < self.amplitude_rad <= math.radians(30)
        ):
            raise OptionError(
                f"expected an amplitude above 0 and at most 30 deg, found {math.degrees(self.amplitude_rad):g} deg",
                field="amplitude_rad",
            )
        if self.amplitude_m is not None and not (
            math.isfinite(self.amplitude_m) and 0 < self.amplitude_m <= 0.03
        ):
            raise OptionError(
                f"expected a slide amplitude above 0 and at most 30 mm, found {self.amplitude_m * 1e3:g} mm",
                field="amplitude_m",
            )
        if not (self.hold_s >= 0.2 and self.settle_s >= 0):
            raise OptionError(f"expected a hold of at least 0.2 s, found {self.hold_s:g}", field="hold_s")
        PlaybackOptions(rate=self.rate).validate()
        if self.frequency_hz * 8 > self.rate:
            raise OptionError(
                f"expected at least 8 ticks per period: {self.frequency_hz:g} Hz at {self.rate:g} Hz",
                field="frequency_hz",
            )


@dataclass(frozen=True)
class JointExcitation:
    """One joint's part of the excitation (times on the run's clock, s; positions SI).

    Attributes:
        joint: The joint.
        index: Its index in the robot's joint order.
        centre: Where it holds and oscillates about.
        amplitude: The sine's amplitude.
        start: When its hold begins.
        sine_start: When its envelope starts to rise (the hold ends).
        measure_start: Start of the full-amplitude periods.
        measure_end: Their end.
        end: When the next joint's part begins.
    """

    joint: JointSpec
    index: int
    centre: float
    amplitude: float
    start: float
    sine_start: float
    measure_start: float
    measure_end: float
    end: float


class Excitation:
    """The excitation of a set of joints as a motion (see :class:`~player.playback.motion.Motion`).

    Args:
        parts: One per joint, in the order they are excited.
        frequency_hz: The sine's frequency (Hz).
    """

    def __init__(self, parts: Sequence[JointExcitation], frequency_hz: float) -> None:
        self.parts = tuple(parts)
        self.omega = 2 * math.pi * frequency_hz
        self.period = 1.0 / frequency_hz
        self.joint_names = tuple(p.joint.name for p in self.parts)
        self.duration = self.parts[-1].end if self.parts else 0.0

    def positions(self, t: float) -> list[float]:
        """Each excited joint's position (SI) at ``t`` (s)."""
        return [self._position(p, t) for p in self.parts]

    def _position(self, p: JointExcitation, t: float) -> float:
        rise_end, fall_start = p.measure_start, p.measure_end
        fall_end = fall_start + (rise_end - p.sine_start)
        if t <= p.sine_start or t >= fall_end:
            return p.centre
        tau = t - p.sine_start
        if t < rise_end:
            envelope = 0.5 * (1 - math.cos(math.pi * tau / (rise_end - p.sine_start)))
        elif t > fall_start:
            envelope = 0.5 * (1 + math.cos(math.pi * (t - fall_start) / (fall_end - fall_start)))
        else:
            envelope = 1.0
        return p.centre + envelope * p.amplitude * math.sin(self.omega * tau)


def _amplitude(joint: JointSpec, settings: ExcitationSettings) -> float:
    omega = 2 * math.pi * settings.frequency_hz
    nominal = (
        (settings.amplitude_m or SLIDE_AMPLITUDE_M)
        if joint.kind == "slide"
        else (settings.amplitude_rad or HINGE_AMPLITUDE_RAD)
    )
    return min(
        nominal,
        RANGE_SHARE * (joint.upper - joint.lower),
        LIMIT_SHARE * joint.velocity_limit / omega,
        LIMIT_SHARE * joint.acceleration_limit / omega**2,
    )


def plan_excitation(
    robot: Robot, present: Sequence[float], joints: Sequence[str] | None, settings: ExcitationSettings
) -> Excitation:
    """The excitation of ``joints`` (default: all) from the ``present`` pose (SI, robot order).

    Raises:
        UnknownOptionError: A joint the robot does not have.
        OptionError: A setting out of range.
    """
    settings.validate()
    names = list(robot.joint_names if not joints else joints)
    for name in names:
        if name not in robot.joint_names:
            raise UnknownOptionError("joint", name, robot.joint_names, field="joints")
    period = 1.0 / settings.frequency_hz
    parts = []
    t = 0.0
    for name in dict.fromkeys(names):
        index = robot.joint_names.index(name)
        joint = robot.joints[index]
        amplitude = _amplitude(joint, settings)
        margin = amplitude + MARGIN_SHARE * (joint.upper - joint.lower)
        centre = min(max(present[index], joint.lower + margin), joint.upper - margin)
        sine_start = t + settings.hold_s
        measure_start = sine_start + period
        measure_end = measure_start + settings.cycles * period
        end = measure_end + period + settings.settle_s
        parts.append(
            JointExcitation(joint, index, centre, amplitude, t, sine_start, measure_start, measure_end, end)
        )
        t = end
    return Excitation(parts, settings.frequency_hz)


@dataclass(frozen=True)
class JointCalibration:
    """What calibration measured on one joint.

    Attributes:
        name: The joint.
        lag_s: The servo's lag behind its command (s), the controller's hold excluded (the robot file's ``lag_s``).
        gravity_offset: Mean measured minus commanded position while held (rad; m for a slide).
        amplitude: The sine's amplitude (rad; m).
        cycles: Full-amplitude periods measured.
        frequency_hz: The sine's frequency (Hz).
        centre: Where it was held (rad; m).
        gain: Measured over commanded amplitude (about 1 for a servo that follows).
    """

    name: str
    lag_s: float
    gravity_offset: float
    amplitude: float
    cycles: int
    frequency_hz: float
    centre: float
    gain: float


@dataclass(frozen=True)
class CalibrationResult:
    """A calibration run.

    Attributes:
        joints: One per joint measured, in the order excited; joints not reached before a stop are missing.
        summary: The playback's summary.
    """

    joints: tuple[JointCalibration, ...]
    summary: PlaybackSummary

    @property
    def complete(self) -> bool:
        """True when the run was not stopped early."""
        return not self.summary.stopped


def calibrate(
    robot: Robot,
    backend: Backend,
    clock: Clock,
    joints: Sequence[str] | None = None,
    settings: ExcitationSettings | None = None,
    *,
    stop: threading.Event | None = None,
    on_tick: Callable[[float, int], None] | None = None,
) -> CalibrationResult:
    """Excite each joint in turn on an open ``backend`` and measure its lag and gravity offset.

    Args:
        robot: The robot.
        backend: An open backend for it.
        clock: The time source (a fake clock runs a simulator as fast as it goes).
        joints: The joints to measure (default: all), in that order.
        settings: How to excite them.
        stop: Set it to stop smoothly; the joints finished by then are still measured.
        on_tick: Called after every tick with (run time, tick number).

    Raises:
        LimitViolationError: The excitation would break a limit (it is made to fit; this is a bug guard).
        OptionError: A setting out of range.
        UnknownOptionError: A joint the robot does not have.
    """
    settings = ExcitationSettings() if settings is None else settings
    present = list(backend.read().positions)
    excitation = plan_excitation(robot, present, joints, settings)
    options = PlaybackOptions(rate=settings.rate)
    dt = options.dt
    frame = command_sampler(excitation, robot, present, options)
    violations = preflight(frame, robot.joints, animation_times(options, excitation.duration), dt)
    if violations:
        raise LimitViolationError(
            f"the calibration excitation breaks a limit: {violations[0].describe()}", tuple(violations)
        )
    backend.set_tick_period(dt)
    telemetry = Telemetry(robot.joint_names, keep_rows=True)
    stop = threading.Event() if stop is None else stop
    # The last tick that ran before any stop request: a joint's periods are measured only if they all came before.
    last_unstopped = [-math.inf]

    def watch_stop(t: float, k: int) -> None:
        if not stop.is_set():
            last_unstopped[0] = t
        if on_tick is not None:
            on_tick(t, k)

    playback = Playback(excitation, robot, backend, clock, options, telemetry, on_tick=watch_stop, stop=stop)
    summary = playback.run()
    times = np.asarray(telemetry.times)
    # When each tick really ran: its scheduled time plus its lateness (0 on a fake clock). A late tick reads and
    # sends late, and its command is held until the next tick really runs.
    actual = times + np.asarray(telemetry.lateness)
    commands = np.asarray(telemetry.commands)
    measured = np.asarray(telemetry.measured)
    results = []
    for part in excitation.parts:
        if last_unstopped[0] < part.measure_end - dt - 1e-9:
            break
        results.append(_measure(part, excitation, times, actual, commands, measured, dt, settings))
    return CalibrationResult(tuple(results), summary)


def _measure(
    part: JointExcitation,
    excitation: Excitation,
    times: np.ndarray,
    actual: np.ndarray,
    commands: np.ndarray,
    measured: np.ndarray,
    dt: float,
    settings: ExcitationSettings,
) -> JointCalibration:
    j = part.index
    window = (times >= part.measure_start - 1e-9) & (times < part.measure_end - 1e-9)
    t = actual[window]
    # The command is held for its tick: fitted at the middle of it. The measurement is read at the tick.
    held_until = np.append(actual[1:], actual[-1] + dt)[window]
    a_cmd, phase_cmd = _sine_fit((t + held_until) / 2, commands[window, j], excitation.omega)
    a_meas, phase_meas = _sine_fit(t, measured[window, j], excitation.omega)
    lag = _wrap(phase_cmd - phase_meas) / excitation.omega
    held = (times >= part.start + settings.hold_s / 2) & (times < part.sine_start)
    offset = float(np.mean(measured[held, j] - commands[held, j])) if np.any(held) else math.nan
    return JointCalibration(
        name=part.joint.name,
        lag_s=lag,
        gravity_offset=offset,
        amplitude=part.amplitude,
        cycles=settings.cycles,
        frequency_hz=settings.frequency_hz,
        centre=part.centre,
        gain=a_meas / a_cmd if a_cmd > 0 else math.nan,
    )


def _sine_fit(t: np.ndarray, y: np.ndarray, omega: float) -> tuple[float, float]:
    """Amplitude and phase of ``y ~ A sin(omega t + phase) + c`` by least squares."""
    basis = np.column_stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)])
    (s, c, _), *_ = np.linalg.lstsq(basis, y, rcond=None)
    return float(math.hypot(s, c)), float(math.atan2(c, s))


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi
