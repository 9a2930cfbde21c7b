"""Fault injection for the bus emulator: lost and corrupt replies, latency, missing servos, hardware errors.

Spec grammar (the ``--faults`` option and the control channel's ``faults`` command)::

    spec   := "" | item ("," item)*
    item   := "drop=" P | "corrupt=" P           probability (0..1) that each status packet is lost / corrupted
            | "drop_next=" N | "corrupt_next=" N  lose / corrupt the next N status packets (then back to P)
            | "latency_ms=" MS                    extra delay before every reply (ms, >= 0)
            | "remove=" IDS | "remove=none"       these servos neither hear nor answer (a cut cable)
            | "restore=" IDS                      re-attach servos
            | "hw_error=" ID ":" BITS             latch Hardware Error Status bits on a servo (repeatable)
            | "seed=" N                           seed of the random drops/corruptions (default: nondeterministic)
    IDS    := ID ("+" ID)*
    BITS   := BIT ("+" BIT)*   BIT := input_voltage | overheating | motor_encoder | electrical_shock | overload | 0..255

Example: ``drop=0.05,corrupt=0.01,latency_ms=2,remove=3,hw_error=2:overload,seed=1``.
Applied to a running injector, each key given changes that setting and keys not given keep theirs. A corrupted
reply has its CRC high byte inverted (the host sees a CRC mismatch); a dropped reply is simply not sent (the host
times out). The servo still executed the instruction in both cases.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from player.errors import InputError
from sim.bus.bus import Bus, Reply
from sim.bus.registers import HARDWARE_ERROR_BITS

_KEYS = (
    "drop",
    "corrupt",
    "drop_next",
    "corrupt_next",
    "latency_ms",
    "remove",
    "restore",
    "hw_error",
    "seed",
)


@dataclass(frozen=True)
class FaultSpec:
    """A parsed fault spec; ``None`` fields were not given (they leave the injector's setting as it is).

    Attributes:
        drop: Probability that a status packet is lost.
        corrupt: Probability that a status packet is corrupted.
        drop_next: Lose the next N status packets.
        corrupt_next: Corrupt the next N status packets.
        latency_ms: Extra delay before each reply (ms).
        remove: IDs to detach (replaces the detached set).
        restore: IDs to re-attach.
        hw_errors: ``(id, bits)`` hardware errors to raise.
        seed: Random seed.
    """

    drop: float | None = None
    corrupt: float | None = None
    drop_next: int | None = None
    corrupt_next: int | None = None
    latency_ms: float | None = None
    remove: tuple[int, ...] | None = None
    restore: tuple[int, ...] = ()
    hw_errors: tuple[tuple[int, int], ...] = field(default=())
    seed: int | None = None


def parse_fault_spec(text: str, source: str = "--faults") -> FaultSpec:
    """Parse a fault spec (grammar in the module docstring).

    Raises:
        InputError: Naming the item and what was expected.
    """
    values: dict[str, Any] = {"restore": (), "hw_errors": ()}
    for item in (part.strip() for part in text.split(",")):
        if not item:
            continue
        key, sep, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not sep or key not in _KEYS:
            raise InputError(
                f"bad fault {item!r}; expected key=value with key one of: {', '.join(_KEYS)}", source=source
            )
        if key in ("drop", "corrupt"):
            values[key] = _number(value, key, source, upper=1.0)
        elif key == "latency_ms":
            values[key] = _number(value, key, source)
        elif key in ("drop_next", "corrupt_next", "seed"):
            values[key] = _integer(value, key, source, 0, 2**32)
        elif key == "remove":
            values[key] = () if value in ("", "none") else _ids(value, key, source)
        elif key == "restore":
            values[key] += _ids(value, key, source)
        else:
            servo, colon, bits = value.partition(":")
            if not colon:
                raise InputError(f"hw_error={value!r}: expected ID:BITS, e.g. 2:overload", source=source)
            (servo_id,) = _ids(servo, key, source)
            values["hw_errors"] += ((servo_id, _bits(bits, source)),)
    return FaultSpec(**values)


def _number(value: str, key: str, source: str, upper: float | None = None) -> float:
    try:
        number = float(value)
    except ValueError:
        number = float("nan")
    # Finite only: latency_ms=inf would hold every reply forever.
    if not (math.isfinite(number) and number >= 0.0) or (upper is not None and number > upper):
        expected = f"a number in [0, {upper:g}]" if upper is not None else "a number >= 0"
        raise InputError(f"{key}={value!r}: expected {expected}", source=source)
    return number


def _integer(value: str, key: str, source: str, lower: int, upper: int) -> int:
    try:
        number = int(value)
    except ValueError:
        number = lower - 1
    if not lower <= number <= upper:
        raise InputError(f"{key}={value!r}: expected an integer in [{lower}, {upper}]", source=source)
    return number


def _ids(value: str, key: str, source: str) -> tuple[int, ...]:
    return tuple(_integer(part.strip(), key, source, 0, 252) for part in value.split("+"))


def _bits(value: str, source: str) -> int:
    bits = 0
    for name in (part.strip() for part in value.split("+")):
        if name in HARDWARE_ERROR_BITS:
            bits |= HARDWARE_ERROR_BITS[name]
        elif name.isdigit() and int(name) <= 255:
            bits |= int(name)
        else:
            raise InputError(
                f"unknown hardware error bit {name!r}; expected one of: {', '.join(HARDWARE_ERROR_BITS)} "
                "or a number 0-255",
                source=source,
            )
    if not bits:
        raise InputError("hw_error needs at least one non-zero bit", source=source)
    return bits


class FaultInjector:
    """Applies faults to a bus and its replies.

    Args:
        bus: The bus whose servos are removed or given hardware errors.
        spec: The initial faults.
    """

    def __init__(self, bus: Bus, spec: FaultSpec | None = None) -> None:
        self.bus = bus
        self.drop = 0.0
        self.corrupt = 0.0
        self.drop_next = 0
        self.corrupt_next = 0
        self.latency_s = 0.0
        self.dropped = 0
        self.corrupted = 0
        self._random = random.Random()
        if spec is not None:
            self.apply(spec)

    def apply(self, spec: FaultSpec) -> None:
        """Change the settings ``spec`` gives; raise its hardware errors now.

        Raises:
            InputError: A hardware error for an ID no servo on this bus has (nothing is changed then).
        """
        ids = sorted(servo.id for servo in self.bus.servos)
        for servo_id, _ in spec.hw_errors:
            if servo_id not in ids:
                raise InputError(
                    f"hw_error={servo_id}:...: no servo with ID {servo_id} on this bus; "
                    f"expected one of: {', '.join(map(str, ids))}"
                )
        if spec.seed is not None:
            self._random.seed(spec.seed)
        if spec.drop is not None:
            self.drop = spec.drop
        if spec.corrupt is not None:
            self.corrupt = spec.corrupt
        if spec.drop_next is not None:
            self.drop_next = spec.drop_next
        if spec.corrupt_next is not None:
            self.corrupt_next = spec.corrupt_next
        if spec.latency_ms is not None:
            self.latency_s = spec.latency_ms / 1000.0
        if spec.remove is not None:
            self.bus.detached = set(spec.remove)
        self.bus.detached -= set(spec.restore)
        for servo_id, bits in spec.hw_errors:
            for servo in self.bus.servos:
                if servo.id == servo_id:
                    servo.raise_hardware_error(bits)

    def filter(self, replies: Sequence[Reply]) -> list[Reply]:
        """The replies that reach the host: some lost, some with a broken CRC."""
        kept = []
        for reply in replies:
            if self.drop_next > 0 or (self.drop and self._random.random() < self.drop):
                self.drop_next = max(0, self.drop_next - 1)
                self.dropped += 1
                continue
            if self.corrupt_next > 0 or (self.corrupt and self._random.random() < self.corrupt):
                self.corrupt_next = max(0, self.corrupt_next - 1)
                self.corrupted += 1
                reply = Reply(
                    reply.servo_id, reply.data[:-1] + bytes((reply.data[-1] ^ 0xFF,)), reply.delay_s
                )
            kept.append(reply)
        return kept
