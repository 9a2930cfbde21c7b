"""The rig file (version 1): which live inputs drive which joints, and how.

A rig names its inputs (OSC, MIDI, a gamepad, a leader arm) and one channel per driven joint::

    version: 1
    units: deg
    inputs:
      osc: {port: 9000, host: 127.0.0.1}
    channels:
      elbow:
        source: osc:/arm/elbow
        range: [0.0, 1.0]
        to: [-45, 45]
        filter: {type: one-euro, min_cutoff: 1.0, beta: 5.0, spring_ms: 20}
        mode: override
        on_loss: clip

Validation is strict, as for animations: an unknown field, a bad value or a source whose input is not declared
is an :class:`~player.errors.InputError` naming the file and the field. Angles are converted to radians here;
nothing past this module sees degrees.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from player.animation.schema import FieldReader, load_yaml
from player.errors import InputError, UnknownNameError
from player.robot import SLIDE_UNITS, UNITS, Robot

RIG_VERSION = 1
MODES = ("override", "add")
ON_LOSS = ("hold", "clip", "home")
CURVES = ("linear", "expo", "smoothstep")
FILTERS = ("one-euro", "none")
SOURCE_KINDS = ("osc", "midi", "gamepad", "leader")
#: MIDI source forms: ``midi:cc/CH/NUM``, ``midi:cc14/CH/MSB``, ``midi:note/CH/NUM`` (channels 1-16).
MIDI_FORMS = ("cc", "cc14", "note")
GAMEPAD_FORMS = ("axis", "button")
#: Defaults: input loss after this long without a message (s); the 1€ parameters on the normalized input
#: (reference/puppeteering.md: 1 Hz and 5 per full-scale/s give 0.13 % FS jitter at about 10 ms lag).
DEFAULT_TIMEOUT_S = 0.25
DEFAULT_MIN_CUTOFF_HZ = 1.0
DEFAULT_BETA = 5.0
DEFAULT_D_CUTOFF_HZ = 1.0
#: Default duration of transitions (entering and leaving live, loss, clip switches), s, and the longest one
#: (a rig or ``/player/fade`` value beyond it is refused: 9.2e18 s is a transition that never ends).
DEFAULT_FADE_S = 0.5
MAX_FADE_S = 60.0
#: The leader arm's start gate (GELLO's 0.8 rad) and the speed the follower is brought over at (rad/s).
DEFAULT_GATE_RAD = 0.8
DEFAULT_COUPLE_SPEED_RAD_S = 0.5

#: The largest rig file read (bytes) and the most channels: a rig drives one robot's joints, tens of them; a
#: 50 MB file of 1.2 million channels took minutes and gigabytes before its error (issue 22.13).
MAX_RIG_BYTES = 1_000_000
MAX_CHANNELS = 1024
#: A spring's halflife, if any, from 0.1 ms (shorter is no smoothing at all, and 1e-300 made it NaN) to 10 s.
SPRING_MS_RANGE = (0.1, 10_000.0)

#: The largest output value of a channel, rad (or m): far beyond any joint, and small enough that the
#: transitions' polynomials stay finite.
MAX_TO = 1.0e4

#: Half the span of the one-to-one mapping of a leader channel without range and to (rig units).
IDENTITY_SPAN = 1.0e4

_TOP_KEYS = ("version", "units", "fade_s", "inputs", "channels")
_INPUT_KEYS = {
    "osc": ("port", "host"),
    "midi": ("port", "virtual"),
    "gamepad": ("index",),
    "leader": ("robot", "port", "baud", "gate_deg", "couple_speed_deg_s"),
}
_CHANNEL_KEYS = (
    "source",
    "range",
    "center",
    "to",
    "units",
    "curve",
    "deadzone",
    "invert",
    "filter",
    "mode",
    "on_loss",
    "timeout_s",
)
_FILTER_KEYS = ("type", "min_cutoff", "beta", "d_cutoff", "spring_ms")


@dataclass(frozen=True)
class Source:
    """Where a channel's value comes from.

    Attributes:
        kind: ``osc``, ``midi``, ``gamepad`` or ``leader``.
        address: The event address inputs produce, the source text itself (``osc:/arm/elbow``,
            ``midi:cc/1/7``, ``gamepad:axis/0``, ``leader:elbow``).
    """

    kind: str
    address: str


@dataclass(frozen=True)
class FilterSpec:
    """The smoothing of one channel.

    Attributes:
        kind: ``one-euro`` or ``none``.
        min_cutoff: 1€ cutoff at rest (Hz).
        beta: 1€ speed coefficient (per full scale/s of the normalized input).
        d_cutoff: 1€ derivative cutoff (Hz).
        spring_halflife_s: Halflife of the critically damped spring after the mapping (s), or 0 for none.
    """

    kind: str = "one-euro"
    min_cutoff: float = DEFAULT_MIN_CUTOFF_HZ
    beta: float = DEFAULT_BETA
    d_cutoff: float = DEFAULT_D_CUTOFF_HZ
    spring_halflife_s: float = 0.0


@dataclass(frozen=True)
class ChannelSpec:
    """One channel: a source, its mapping to a joint, its filter and its layer.

    Attributes:
        joint: The joint it drives.
        source: Where its value comes from.
        range: Input range (low, high), in the source's units.
        center: The input value that maps to the middle of ``to`` (each half scaled separately).
        to: Output range (rad, or m for a slide joint once the rig is bound to a robot: :meth:`Rig.for_robot`);
            for ``add`` an offset range.
        curve: ``linear``, ``expo`` or ``smoothstep``.
        expo: The expo amount E in [0, 1] (``curve: expo E``).
        deadzone: Fraction of each half of the normalized input that maps to the centre, in [0, 1).
        invert: Mirror the normalized input.
        filter: The smoothing.
        mode: ``override`` (replace the clip) or ``add`` (clip + live).
        on_loss: ``hold``, ``clip`` or ``home`` once no input came for ``timeout_s``.
        timeout_s: Input loss after this long without a message (s).
        units: The channel's own ``units`` (``deg``, ``rad``, ``m``, ``mm``), or None: then a hinge's ``to`` is in
            the rig's units and a slide's in the robot file's unit for that joint.
        to_written: ``to`` as written in the file, in the channel's unit.
        unit_scale: SI size of one unit of ``to`` (and of a leader's ``range``): the rig's angle unit until the rig
            is bound to a robot.
    """

    joint: str
    source: Source
    range: tuple[float, float]
    center: float
    to: tuple[float, float]
    curve: str
    expo: float
    deadzone: float
    invert: bool
    filter: FilterSpec
    mode: str
    on_loss: str
    timeout_s: float
    units: str | None = None
    to_written: tuple[float, float] = (0.0, 0.0)
    unit_scale: float = math.pi / 180.0


@dataclass(frozen=True)
class Rig:
    """A validated rig.

    Attributes:
        source: The file it came from.
        units: Joint units of ``to`` in the file (``deg`` or ``rad``); values here are radians.
        fade_s: Duration of transitions (s).
        inputs: Input kind -> its settings (as in the file; ports, hosts, names).
        channels: The channels, in file order.
    """

    source: str
    units: str
    fade_s: float
    inputs: Mapping[str, Mapping[str, Any]]
    channels: tuple[ChannelSpec, ...]

    def channel(self, joint: str) -> ChannelSpec:
        """The channel that drives ``joint``."""
        for spec in self.channels:
            if spec.joint == joint:
                return spec
        raise KeyError(joint)

    def check_joints(self, robot: Robot) -> None:
        """Raise when a channel names a joint ``robot`` does not have (the message lists them)."""
        names = robot.joint_names
        for spec in self.channels:
            if spec.joint not in names:
                raise UnknownNameError(
                    "joint", spec.joint, names, source=self.source, field=f"channels.{spec.joint}"
                )

    def for_robot(self, robot: Robot) -> Rig:
        """The rig with each channel's ``to`` in its joint's SI unit: a slide joint's in metres.

        A channel states its unit with ``units``; without it a hinge channel is in the rig's ``units`` and a slide
        channel in the robot file's unit for that joint (as for an animation's tracks): the rig's angle unit never
        applies to a slide.

        Raises:
            UnknownNameError: A channel names a joint the robot does not have.
            InputError: A channel's ``units`` is of the wrong kind for its joint (an angle for a slide joint, a
                length for a hinge), naming ``channels.NAME.units``.
        """
        self.check_joints(robot)
        bound = []
        for spec in self.channels:
            joint = robot.joint(spec.joint)
            slide = joint.kind == "slide"
            unit = spec.units or (joint.unit if slide else self.units)
            table = SLIDE_UNITS if slide else UNITS
            if unit not in table:
                kind = "a slide" if slide else "a hinge"
                raise InputError(
                    f"expected {' or '.join(table)} for {kind} joint, found {unit!r}",
                    source=self.source,
                    field=f"channels.{spec.joint}.units",
                )
            scale = table[unit]
            low, high = spec.to_written
            bound.append(replace(spec, to=(low * scale, high * scale), unit_scale=scale))
        return replace(self, channels=tuple(bound))


def load_rig(path: str | os.PathLike[str]) -> Rig:
    """Load and validate a rig file.

    Raises:
        InputError: Naming the file and the field when anything is wrong.
    """
    return parse_rig(load_yaml(path, InputError, max_bytes=MAX_RIG_BYTES), str(path))


def parse_rig(data: Any, source: str) -> Rig:
    """Validate a parsed rig document (see :func:`load_rig`)."""
    r = FieldReader(source, InputError)
    doc = r.mapping(data, None)
    r.unknown_keys(doc, _TOP_KEYS, None)
    version = r.required(doc, "version", None)
    if isinstance(version, bool) or not isinstance(version, int) or version != RIG_VERSION:
        raise r.fail("version", f"expected the integer {RIG_VERSION}, found {version!r}")
    units = r.choice(doc.get("units", "deg"), "units", UNITS, "units")
    scale = UNITS[units]
    fade_s = r.number(doc.get("fade_s", DEFAULT_FADE_S), "fade_s", positive=True)
    if fade_s > MAX_FADE_S:
        raise r.fail("fade_s", f"expected at most {MAX_FADE_S:g} s, found {fade_s!r}")
    inputs = _inputs(r, r.mapping(doc.get("inputs", {}), "inputs"))
    channels_doc = r.mapping(r.required(doc, "channels", None), "channels")
    if not channels_doc:
        raise r.fail("channels", "expected at least one channel")
    if len(channels_doc) > MAX_CHANNELS:
        raise r.fail("channels", f"expected at most {MAX_CHANNELS} channels, found {len(channels_doc):,}")
    channels = tuple(
        _channel(r, name, r.mapping(spec, f"channels.{name}"), scale, inputs)
        for name, spec in channels_doc.items()
    )
    return Rig(source, units, fade_s, inputs, channels)


def _inputs(r: FieldReader, doc: Mapping[str, Any]) -> dict[str, Mapping[str, Any]]:
    out: dict[str, Mapping[str, Any]] = {}
    for kind, settings in doc.items():
        field = f"inputs.{kind}"
        if kind not in _INPUT_KEYS:
            raise UnknownNameError("input", kind, _INPUT_KEYS, source=r.source, field=field)
        settings = r.mapping(settings if settings is not None else {}, field)
        r.unknown_keys(settings, _INPUT_KEYS[kind], field)
        if kind == "osc":
            r.integer(settings.get("port", 9000), f"{field}.port", lower=1, upper=65535)
            if not r.string(settings.get("host", "127.0.0.1"), f"{field}.host"):
                # The socket layer reads "" as every interface: say 0.0.0.0 if that is meant.
                raise r.fail(
                    f"{field}.host",
                    "expected an address (127.0.0.1, or 0.0.0.0 for every interface), found ''",
                )
        elif kind == "midi":
            if ("port" in settings) == ("virtual" in settings):
                raise r.fail(field, "expected either port (a substring of a port name) or virtual (a name)")
            for key in ("port", "virtual"):
                if key in settings:
                    r.string(settings[key], f"{field}.{key}")
        elif kind == "gamepad":
            r.integer(settings.get("index", 0), f"{field}.index", lower=0)
        else:
            r.string(r.required(settings, "robot", field), f"{field}.robot")
            r.string(r.required(settings, "port", field), f"{field}.port")
            if "baud" in settings:
                r.integer(settings["baud"], f"{field}.baud", lower=1)
            for key in ("gate_deg", "couple_speed_deg_s"):
                if key in settings:
                    r.number(settings[key], f"{field}.{key}", positive=True)
        out[kind] = dict(settings)
    return out


def _channel(
    r: FieldReader,
    joint: str,
    doc: Mapping[str, Any],
    scale: float,
    inputs: Mapping[str, Mapping[str, Any]],
) -> ChannelSpec:
    field = f"channels.{joint}"
    r.unknown_keys(doc, _CHANNEL_KEYS, field)
    source = parse_source(r, r.string(r.required(doc, "source", field), f"{field}.source"), f"{field}.source")
    if source.kind not in inputs:
        raise r.fail(
            f"{field}.source",
            f"source {source.address!r} needs inputs.{source.kind}, which the rig does not declare",
        )
    default_range = [-1.0, 1.0]
    low, high = _pair(r, doc.get("range", default_range), f"{field}.range")
    if low == high:
        raise r.fail(f"{field}.range", f"expected two different values, found [{low}, {high}]")
    center = r.number(doc.get("center", 0.5 * low + 0.5 * high), f"{field}.center")  # no overflow
    if not min(low, high) < center < max(low, high):
        raise r.fail(
            f"{field}.center", f"expected a value strictly inside the range [{low}, {high}], found {center}"
        )
    if "to" not in doc and source.kind != "leader":
        raise r.fail(f"{field}.to", "missing (required): the output range in joint units")
    if source.kind == "leader" and "range" not in doc and "to" not in doc:
        # One to one: the leader joint's angle is the follower's (a range wider than any joint).
        low, high = -IDENTITY_SPAN, IDENTITY_SPAN
        center = 0.0
    to_low, to_high = _pair(r, doc["to"], f"{field}.to") if "to" in doc else (low, high)
    units = None
    if "units" in doc:
        units = r.choice(doc["units"], f"{field}.units", (*UNITS, *SLIDE_UNITS), "units")
        scale = {**UNITS, **SLIDE_UNITS}[units]
    if max(abs(to_low), abs(to_high)) * scale > MAX_TO:
        # Far beyond any joint; a target of 1e307 overflowed the transitions to NaN (the safety filter held).
        raise r.fail(
            f"{field}.to",
            f"expected values within +-{MAX_TO / scale:g} (joint units), found [{to_low!r}, {to_high!r}]",
        )
    curve, expo = _curve(r, doc.get("curve", "linear"), f"{field}.curve")
    deadzone = r.number(doc.get("deadzone", 0.0), f"{field}.deadzone", non_negative=True)
    if deadzone >= 1.0:
        raise r.fail(f"{field}.deadzone", f"expected a fraction in [0, 1), found {deadzone}")
    invert = doc.get("invert", False)
    if not isinstance(invert, bool):
        raise r.fail(f"{field}.invert", f"expected true or false, found {invert!r}")
    return ChannelSpec(
        joint=joint,
        source=source,
        range=(low, high),
        center=center,
        to=(to_low * scale, to_high * scale),
        curve=curve,
        expo=expo,
        deadzone=deadzone,
        invert=invert,
        filter=_filter(r, doc.get("filter", "one-euro"), f"{field}.filter"),
        mode=r.choice(doc.get("mode", "override"), f"{field}.mode", MODES, "mode"),
        on_loss=r.choice(doc.get("on_loss", "clip"), f"{field}.on_loss", ON_LOSS, "on_loss"),
        timeout_s=r.number(doc.get("timeout_s", DEFAULT_TIMEOUT_S), f"{field}.timeout_s", positive=True),
        units=units,
        to_written=(to_low, to_high),
        unit_scale=scale,
    )


def parse_source(r: FieldReader, text: str, field: str) -> Source:
    """Parse a source such as ``osc:/arm/elbow`` or ``midi:cc/1/7``; the error shows the forms accepted."""
    kind, sep, rest = text.partition(":")
    if not sep or kind not in SOURCE_KINDS:
        raise r.fail(
            field,
            f"expected osc:/ADDRESS, midi:cc/CH/NUM, midi:cc14/CH/MSB, midi:note/CH/NUM, gamepad:axis/N, "
            f"gamepad:button/N or leader:JOINT, found {text!r}",
        )
    if kind == "osc":
        if not rest.startswith("/") or " " in rest or rest.startswith("/player/"):
            raise r.fail(
                field, f"expected an OSC address like /arm/elbow (not under /player/), found {rest!r}"
            )
    elif kind == "midi":
        parts = rest.split("/")
        if len(parts) != 3 or parts[0] not in MIDI_FORMS or not all(p.isdigit() for p in parts[1:]):
            raise r.fail(
                field, f"expected midi:cc/CH/NUM, midi:cc14/CH/MSB or midi:note/CH/NUM, found {text!r}"
            )
        channel, number = int(parts[1]), int(parts[2])
        top = 31 if parts[0] == "cc14" else 127
        if not (1 <= channel <= 16 and 0 <= number <= top):
            raise r.fail(field, f"expected MIDI channel 1-16 and number 0-{top}, found {text!r}")
        rest = f"{parts[0]}/{channel}/{number}"  # canonical: no leading zeros
    elif kind == "gamepad":
        parts = rest.split("/")
        if len(parts) != 2 or parts[0] not in GAMEPAD_FORMS or not parts[1].isdigit():
            raise r.fail(field, f"expected gamepad:axis/N or gamepad:button/N, found {text!r}")
        rest = f"{parts[0]}/{int(parts[1])}"
    elif not rest:
        raise r.fail(field, "expected leader:JOINT, the leader arm's joint name")
    return Source(kind, f"{kind}:{rest}")


def _pair(r: FieldReader, value: Any, field: str) -> tuple[float, float]:
    items = r.sequence(value, field)
    if len(items) != 2:
        raise r.fail(field, f"expected [low, high], found {len(items)} values")
    low, high = r.number(items[0], f"{field}[0]"), r.number(items[1], f"{field}[1]")
    if not math.isfinite(high - low):  # [-1.7e308, 1.7e308]: the span overflows and the mapping gives NaN
        raise r.fail(field, f"expected a span below 1.8e308, found [{low!r}, {high!r}]")
    return low, high


def _curve(r: FieldReader, value: Any, field: str) -> tuple[str, float]:
    text = r.string(value, field).split()
    if not text or text[0] not in CURVES:
        raise UnknownNameError(
            "curve", value, ("linear", "expo E", "smoothstep"), source=r.source, field=field
        )
    if text[0] != "expo":
        if len(text) != 1:
            raise r.fail(field, f"expected {text[0]} alone, found {value!r}")
        return text[0], 0.0
    try:
        amount = float(text[1]) if len(text) == 2 else math.nan
    except ValueError:
        amount = math.nan
    if not 0.0 <= amount <= 1.0:
        raise r.fail(field, f"expected expo E with E from 0 to 1, found {value!r}")
    return "expo", amount


def _filter(r: FieldReader, value: Any, field: str) -> FilterSpec:
    if isinstance(value, str):
        return FilterSpec(kind=r.choice(value, field, FILTERS, "filter"))
    doc = r.mapping(value, field)
    r.unknown_keys(doc, _FILTER_KEYS, field)
    kind = r.choice(doc.get("type", "one-euro"), f"{field}.type", FILTERS, "filter")
    if kind == "none" and any(k in doc for k in ("min_cutoff", "beta", "d_cutoff")):
        raise r.fail(field, "min_cutoff, beta and d_cutoff belong to type one-euro")
    return FilterSpec(
        kind=kind,
        min_cutoff=r.number(
            doc.get("min_cutoff", DEFAULT_MIN_CUTOFF_HZ), f"{field}.min_cutoff", positive=True
        ),
        beta=r.number(doc.get("beta", DEFAULT_BETA), f"{field}.beta", non_negative=True),
        d_cutoff=r.number(doc.get("d_cutoff", DEFAULT_D_CUTOFF_HZ), f"{field}.d_cutoff", positive=True),
        spring_halflife_s=_spring_ms(r, doc.get("spring_ms", 0.0), f"{field}.spring_ms") / 1e3,
    )


def _spring_ms(r: FieldReader, value: Any, field: str) -> float:
    spring_ms = r.number(value, field, non_negative=True)
    low, high = SPRING_MS_RANGE
    if spring_ms and not low <= spring_ms <= high:
        raise r.fail(field, f"expected 0 (no spring) or {low:g} to {high:g} ms, found {spring_ms!r}")
    return spring_ms
