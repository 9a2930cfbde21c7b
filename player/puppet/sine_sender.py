"""A test signal for a rig: a sine sent as OSC float messages over UDP, on absolute deadlines.

It lets a newcomer drive a rig without an OSC app (``player osc-send``, a sine of 0.2 Hz to ``/arm/base``). Message k goes at
``t0 + k/rate`` and carries the sine at that scheduled time, so the values received are the sampled sine
whatever the sender's jitter. A sender that falls behind (a stalled host) catches up by sending the late
messages at once, rather than skipping them: every message of the signal is sent, and a receiver that keeps the
newest value per tick (:class:`~player.puppet.osc_input.OscInput`) sees no difference.
"""

from __future__ import annotations

import math
import socket
from types import TracebackType
from typing import NamedTuple

from player.errors import OptionError, PlayerError
from player.playback.clock import Clock, MonotonicClock
from player.puppet.osc_message import check_address, float_message

#: The fastest message rate accepted (Hz): a rig's loop reads at 100 Hz, and a typo must not flood the network.
MAX_RATE_HZ = 1000.0


class Sine(NamedTuple):
    """``low + (high - low) * (1 + sin(2 pi f t)) / 2``: starts at the middle of the range, going up.

    Attributes:
        frequency_hz: f (Hz).
        low: The lowest value.
        high: The highest value.
    """

    frequency_hz: float
    low: float
    high: float

    def value(self, t: float) -> float:
        """The signal at time ``t`` (s)."""
        middle = 0.5 * (self.low + self.high)
        amplitude = 0.5 * (self.high - self.low)
        return middle + amplitude * math.sin(2.0 * math.pi * self.frequency_hz * t)


class SineSender:
    """Sends a :class:`Sine` to one OSC address over UDP (a plain class: it owns a socket).

    Args:
        address: The OSC address (``/arm/base``).
        sine_hz: The sine's frequency (Hz, > 0, below half of ``rate_hz``).
        value_range: ``(low, high)``, the values between which it swings (low < high).
        rate_hz: Messages per second (<= :data:`MAX_RATE_HZ`).
        seconds: How long to send: ``round(seconds * rate_hz)`` messages (at least one).
        host: Where to send (a name or an address).
        port: The UDP port there.
        clock: The time source (:class:`~player.playback.clock.MonotonicClock` by default).

    Raises:
        OptionError: Naming the parameter that is out of range, or the host that does not resolve.
    """

    def __init__(
        self,
        address: str,
        sine_hz: float,
        value_range: tuple[float, float] = (-1.0, 1.0),
        *,
        rate_hz: float = 50.0,
        seconds: float = 30.0,
        host: str = "127.0.0.1",
        port: int = 9000,
        clock: Clock | None = None,
    ) -> None:
        check_address(address)
        if not (math.isfinite(rate_hz) and 0 < rate_hz <= MAX_RATE_HZ):
            raise OptionError(
                f"expected a rate above 0 and at most {MAX_RATE_HZ:g} Hz, found {rate_hz}", field="rate_hz"
            )
        if not (math.isfinite(sine_hz) and 0 < sine_hz < 0.5 * rate_hz):
            # At or above half the rate the samples alias: they trace a slower sine, or stand still.
            raise OptionError(
                f"expected a frequency above 0 and below half the message rate ({0.5 * rate_hz:g} Hz), "
                f"found {sine_hz}",
                field="sine_hz",
            )
        low, high = value_range
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise OptionError(
                f"expected two finite values LOW < HIGH, found {low:g} {high:g}", field="value_range"
            )
        if not (math.isfinite(seconds) and seconds > 0):
            raise OptionError(f"expected a positive, finite duration (s), found {seconds}", field="seconds")
        if not 0 < port < 65536:
            raise OptionError(f"expected a UDP port from 1 to 65535, found {port}", field="port")
        try:
            family, kind, proto, _, target = socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)[0]
        except (socket.gaierror, UnicodeError) as exc:
            raise OptionError(f"cannot resolve host {host!r}: {exc}", field="host") from None
        self.address = address
        self.sine = Sine(sine_hz, low, high)
        self.rate_hz = rate_hz
        self.count = max(1, round(seconds * rate_hz))
        self.host = host
        self.port = port
        self._target = target
        self.sent = 0
        self._clock = MonotonicClock() if clock is None else clock
        self._socket = socket.socket(family, kind, proto)

    def run(self) -> int:
        """Send the :attr:`count` messages, message k at ``t0 + k/rate``; return how many were sent.

        Raises:
            PlayerError: When the network refuses a datagram (no route to the host); the count sent is in
                :attr:`sent`.
        """
        t0 = self._clock.now()
        for k in range(self.count):
            t = k / self.rate_hz
            self._clock.sleep_until(t0 + t)
            try:
                self._socket.sendto(float_message(self.address, self.sine.value(t)), self._target)
            except OSError as exc:
                raise PlayerError(f"cannot send to {self.host}:{self.port}: {exc.strerror or exc}") from None
            self.sent += 1
        return self.sent

    def close(self) -> None:
        """Close the socket (idempotent)."""
        self._socket.close()

    def __enter__(self) -> SineSender:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, value: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
