"""The SDK's PortHandler fixed for a control loop: honest timeouts, a monotonic clock, no busy wait.

``dynamixel_sdk.PortHandler`` (4.1.0) waits for a reply in a tight loop over a non-blocking pyserial port (one
core at 100 % for the whole wait), times packets with ``time.time()`` (the wall clock jumps), and allows
``bytes * 10/baud + 2*LATENCY_TIMER + 2`` ms with the module constant ``LATENCY_TIMER = 16`` -- so one missing
reply costs ~35 ms, three and a half 100 Hz ticks. This subclass keeps the SDK's packet logic untouched and
changes only the port:

- ``latency_ms`` per port replaces the module constant (patching ``dynamixel_sdk.port_handler.LATENCY_TIMER``
  would change every port in the process). Default: the adapter's own FTDI latency timer when Linux exposes it
  (``/sys/bus/usb-serial/devices/<tty>/latency_timer``) -- a reply can be held that long in the adapter -- else
  :data:`PTY_LATENCY_MS` on a pseudo-terminal (no adapter buffer, but the emulator behind it is a process the OS
  may deschedule for a few milliseconds on a loaded machine: the 2 ms of a USB adapter is too tight there), else
  :data:`DEFAULT_LATENCY_MS` (a native UART). With the recommended 1 ms adapter setting a lost reply costs
  ``wire time + 4 ms``, so a retry still fits in a 10 ms tick.
- ``readPort`` sleeps until the reply can be complete (request + reply wire time), polls for at most
  :data:`SPIN_MS`, then waits in ``select()`` until bytes arrive or the packet deadline passes, instead of
  spinning for the whole wait (benchmark: about half the SDK's CPU per cycle at 4 Mbps, a sixth at 1 Mbps).
- ``writePort`` notes when the request will have left the wire, so the reply deadline covers it.
- ``getCurrentTime`` is ``time.monotonic()`` in milliseconds.
"""

from __future__ import annotations

import os
import select
import time
from pathlib import Path

from dynamixel_sdk import PortHandler

DEFAULT_LATENCY_MS = 2.0
#: Reply latency allowed on a pseudo-terminal: the emulator behind it is a process that a loaded 2-core machine
#: deschedules for several milliseconds at a time (a CFS slice with four runnable tasks is ~6 ms); a lost reply then
#: costs ``wire time + 22 ms``, and the backend's give-up rule is time without a good reply, not a count of ticks.
PTY_LATENCY_MS = 10.0
#: Slack on top of wire time and twice the latency (the SDK's own figure).
TIMEOUT_SLACK_MS = 2.0
#: Wake this long before the earliest possible end of a reply (sleep overshoots by ~0.05-0.1 ms).
WAKE_EARLY_MS = 0.15
#: Poll this long for bytes before sleeping in select (bounded CPU cost, saves a wake-up when a reply is due)...
SPIN_MS = 0.3
#: ...but only when the reply is due within this long of the request (measured: +5-8 % rate at 4 Mbps, none at
#: 1 Mbps where it only costs CPU; tests/benchmarks/dynamixel_rate.py).
SPIN_FOR_REPLIES_WITHIN_MS = 1.0
SYSFS_USB_SERIAL = Path("/sys/bus/usb-serial/devices")
#: Where a Protocol 2.0 packet holds its ID, and the broadcast ID (reference section 1.2).
_PKT_ID = 4
_BROADCAST_ID = 0xFE


def latency_timer_path(port: str) -> Path:
    """Where Linux exposes the USB-serial adapter's latency timer for ``port`` (may not exist)."""
    return SYSFS_USB_SERIAL / Path(os.path.realpath(port)).name / "latency_timer"


def is_pseudo_terminal(port: str) -> bool:
    """Whether ``port`` is the slave side of a pseudo-terminal (``/dev/pts/N``), e.g. the bus emulator."""
    return os.path.realpath(port).startswith("/dev/pts/")


def default_latency_ms(port: str) -> float:
    """The reply latency to allow on ``port``: the adapter's latency timer, else the pty or native-UART default."""
    adapter = adapter_latency_ms(port)
    if adapter is not None:
        return float(adapter)
    return PTY_LATENCY_MS if is_pseudo_terminal(port) else DEFAULT_LATENCY_MS


def adapter_latency_ms(port: str) -> int | None:
    """The adapter's latency timer (ms), or None when the port is not a USB-serial adapter (e.g. a pty)."""
    try:
        return int(latency_timer_path(port).read_text().strip())
    except (OSError, ValueError):
        return None


class BusPort(PortHandler):  # type: ignore[misc]
    """A ``PortHandler`` with per-port latency, a monotonic clock and a sleeping wait (see the module doc).

    Args:
        port_name: Serial device path.
        latency_ms: Reply latency allowed twice in every timeout; None = :func:`default_latency_ms`.
    """

    def __init__(self, port_name: str, latency_ms: float | None = None) -> None:
        super().__init__(port_name)
        if latency_ms is None:
            latency_ms = default_latency_ms(port_name)
        self.latency_ms = latency_ms
        #: When (monotonic ms) the last broadcast packet (Sync Write / Sync Read: heard by every servo) was written,
        #: and the longest gap between two of them since :meth:`reset_broadcast_gap` -- what the servos' bus
        #: watchdogs measure while playing.
        self.last_broadcast_ms = 0.0
        self.allowance_ms = 0.0
        self.longest_broadcast_gap_ms = 0.0
        #: Extra milliseconds added to the next timeout only (e.g. Return Delay Time x replies).
        self.extra_timeout_ms = 0.0
        #: Reply bytes the next request expects when the SDK's count is wrong (Fast Sync Read); None = SDK's.
        self.expected_reply_bytes: int | None = None
        #: When (monotonic ms) the bytes written so far will have left the wire at the baud rate.
        self._tx_done_ms = 0.0
        #: When (monotonic ms) the last packet was handed to the OS: what a reply's delay is measured from. (The
        #: SDK starts its timeout only after the write returns; a host stalled in between would make a late
        #: reply look earlier than it was.)
        self.request_sent_ms = 0.0
        #: When (monotonic ms) the expected reply can be complete at the earliest.
        self._reply_due_ms = 0.0
        #: Whether the next wait may poll before sleeping (once per request).
        self._spin = False

    def getCurrentTime(self) -> float:  # noqa: N802 (SDK name)
        """Milliseconds on the monotonic clock."""
        return time.monotonic() * 1000.0

    def writePort(self, packet: list[int]) -> int:  # noqa: N802 (SDK name)
        """Write a packet, noting when it will have left the wire.

        Straight to the descriptor: pyserial's write loop (select for writability, timeouts) costs ~25 us.
        """
        now = self.getCurrentTime()
        self.request_sent_ms = now
        self._tx_done_ms = max(now, self._tx_done_ms) + len(packet) * self.tx_time_per_byte
        if packet[_PKT_ID] == _BROADCAST_ID:
            if self.last_broadcast_ms and now - self.last_broadcast_ms > self.longest_broadcast_gap_ms:
                self.longest_broadcast_gap_ms = now - self.last_broadcast_ms
            self.last_broadcast_ms = now
        data = bytes(packet)
        fd = self.ser.fileno()
        written = 0
        while written < len(data):
            try:
                written += os.write(fd, data[written:])
            except BlockingIOError:
                select.select([], [fd], [], 0.01)
        return written

    def reset_broadcast_gap(self) -> None:
        """Start measuring the longest gap between broadcast packets afresh (from the last one sent)."""
        self.longest_broadcast_gap_ms = 0.0

    def setPacketTimeout(self, packet_length: int) -> None:  # noqa: N802 (SDK name)
        """Start a reply deadline for ``packet_length`` expected bytes.

        Unlike the SDK's, the deadline also covers the request still in transit: ``writePort`` returns as soon
        as the OS has the bytes, but no reply can start before they have crossed the wire (0.64 ms for a sync
        write plus sync read of 6 servos at 1 Mbps).
        """
        now = self.getCurrentTime()
        in_transit = max(0.0, self._tx_done_ms - now)
        reply_bytes = packet_length if self.expected_reply_bytes is None else self.expected_reply_bytes
        self._reply_due_ms = now + in_transit + reply_bytes * self.tx_time_per_byte + self.extra_timeout_ms
        # Polling pays off only for short exchanges, where a wake-up is a large share of the cycle.
        self._spin = self._reply_due_ms - now <= SPIN_FOR_REPLIES_WITHIN_MS
        self.packet_start_time = now
        self.packet_timeout = (
            in_transit
            + self.tx_time_per_byte * packet_length
            + 2.0 * self.latency_ms
            + TIMEOUT_SLACK_MS
            + self.extra_timeout_ms
        )
        #: The last reply allowance (ms); the SDK zeroes ``packet_timeout`` once it has fired.
        self.allowance_ms = self.packet_timeout

    def setPacketTimeoutMillis(self, msec: float) -> None:  # noqa: N802 (SDK name)
        """Start a plain deadline of ``msec`` ms (broadcast ping)."""
        self._reply_due_ms = 0.0
        super().setPacketTimeoutMillis(msec)

    def readPort(self, length: int) -> bytes:  # noqa: N802 (SDK name)
        """Up to ``length`` bytes: whatever is buffered, else wait (sleeping) until some arrive or the deadline.

        Before the expected reply can possibly be complete (request and reply wire time), sleep instead of
        waking for every status packet of a sync read: the replies are then read in one go.
        """
        if length <= 0 or self.ser is None:
            return b""
        fd = self.ser.fileno()
        now = self.getCurrentTime()
        early = self._reply_due_ms - WAKE_EARLY_MS - now
        if early > 0.0:
            time.sleep(early / 1000.0)
            now = self.getCurrentTime()
        deadline = self.packet_start_time + self.packet_timeout
        data = _read_now(fd, length)
        if data or now >= deadline:
            return data
        if self._spin:
            # Poll briefly before sleeping: a reply due now would otherwise cost a wake-up (~0.05-0.1 ms). Once
            # per request: a sync read's other status packets are buffered by now or follow at wire pace.
            self._spin = False
            spin_until = min(deadline, now + SPIN_MS)
            while now < spin_until:
                data = _read_now(fd, length)
                if data:
                    return data
                now = self.getCurrentTime()
        ready, _, _ = select.select([fd], [], [], max(0.0, (deadline - now) / 1000.0))
        return _read_now(fd, length) if ready else b""


def _read_now(fd: int, length: int) -> bytes:
    """Whatever is buffered, up to ``length`` bytes, without blocking."""
    try:
        return os.read(fd, length)
    except BlockingIOError:
        return b""
