"""How long a control cycle occupies the wire: the ceiling no software can beat.

Byte counts are Protocol 2.0 packet sizes (ROBOTIS e-manual, protocol2): an instruction packet is
``10 + params`` bytes, a status packet ``11 + data`` bytes. 8N1 framing costs 10 bit-times per byte.
"""

from __future__ import annotations

from typing import NamedTuple

BITS_PER_BYTE = 10


class CycleBytes(NamedTuple):
    """Bytes on the wire for one control cycle (sync write of goals, then one read of all servos).

    Attributes:
        sync_write: Sync Write of ``goal_size``-byte goals: 14 + N*(1 + goal_size).
        read_request: Sync Read or Fast Sync Read instruction: 14 + N.
        read_replies: Sync Read: N status packets of 11 + data; Fast Sync Read: one packet of 8 + N*(data + 4).
        replies: Status packets in the reply (each pays the Return Delay Time once).
    """

    sync_write: int
    read_request: int
    read_replies: int
    replies: int

    @property
    def total(self) -> int:
        """All bytes of the cycle."""
        return self.sync_write + self.read_request + self.read_replies


def cycle_bytes(servos: int, *, fast: bool, data_size: int = 8, goal_size: int = 4) -> CycleBytes:
    """Byte counts of one SW + SR (``fast=False``) or SW + FSR (``fast=True``) cycle for ``servos`` servos."""
    sync_write = 14 + servos * (1 + goal_size)
    request = 14 + servos
    if fast:
        return CycleBytes(sync_write, request, 8 + servos * (data_size + 4), 1)
    return CycleBytes(sync_write, request, servos * (11 + data_size), servos)


def cycle_wire_time_s(
    servos: int, baud: int, *, fast: bool, return_delay_us: int = 0, data_size: int = 8, goal_size: int = 4
) -> float:
    """Seconds one cycle occupies the bus: bytes * 10 / baud plus one Return Delay Time per status packet.

    For Fast Sync Read the delay is counted once (an assumption: the e-manual does not say how it applies to
    the chained reply).
    """
    counts = cycle_bytes(servos, fast=fast, data_size=data_size, goal_size=goal_size)
    return counts.total * BITS_PER_BYTE / baud + counts.replies * return_delay_us * 1e-6


#: The share of a tick the wire may take: the rest is the host's turn-around and the adapter's latency.
WIRE_SHARE = 0.8


def highest_rate_hz(servos: int, baud: int, *, fast: bool, return_delay_us: int = 0) -> float:
    """The highest control rate (Hz) whose cycle fits in :data:`WIRE_SHARE` of a tick at ``baud``."""
    return WIRE_SHARE / cycle_wire_time_s(servos, baud, fast=fast, return_delay_us=return_delay_us)


def rate_refusal(servos: int, baud: int, rate: float, *, fast: bool, return_delay_us: int = 0) -> str | None:
    """Why ``rate`` (Hz) cannot be carried for ``servos`` servos at ``baud``, or None when it fits.

    The one rule :class:`~player.backends.dynamixel.DynamixelBackend` (at construction, so the pre-flight of
    ``play`` and ``check``) and ``doctor`` share: the cycle must fit
    in :data:`WIRE_SHARE` of a tick.
    """
    highest = highest_rate_hz(servos, baud, fast=fast, return_delay_us=return_delay_us)
    if rate <= highest:
        return None
    wire_ms = cycle_wire_time_s(servos, baud, fast=fast, return_delay_us=return_delay_us) * 1e3
    return (
        f"at {baud} bit/s one cycle for {servos} servos takes {wire_ms:.1f} ms on the wire, so the highest rate "
        f"that fits is {highest:.0f} Hz"
    )
