"""Serve an emulated bus on a Linux pseudo-terminal, with wire time emulated at the configured baud.

The host (the Dynamixel SDK through pyserial) opens the pty's slave side as if it were ``/dev/ttyUSB0``. The server
keeps its own slave descriptor open for its whole life, so the master never sees a hang-up when the host closes and
reopens the port (``PortHandler.setBaudRate`` does exactly that).

Timing (8N1 = 10 bit times per byte, reference section 1.1): an instruction of ``n`` bytes occupies the wire for
``10 n / baud`` seconds from when it is seen (the packets of one host write back to back); each reply starts after
its instruction plus the replying servo's Return Delay Time (plus any injected latency), the replies to one
instruction one after another. The line is half-duplex: when the host sends while a reply is on the wire (requests
pipelined in one write, or a retry after a timeout while the late reply is still coming), or when the replies to
two pipelined requests overlap, what is on the wire then is garbled -- the replies reach the host as noise and the
servos do not hear the host's packet (``ServerStats.collisions``). The replies to one instruction are written to the master
together, at the moment the last byte of the last one would have arrived (a host cannot finish reading any earlier;
pty writes are expensive system calls). Deadlines are absolute (``time.perf_counter``): the loop sleeps in ``select`` until
shortly before a deadline, then spins.

Line speed: a pty moves bytes at no baud rate, but it keeps the speed the host set (pyserial sets it through termios,
and the pty's two sides share one termios). The server reads it for every chunk it receives: servos whose Baud Rate
register names another speed do not hear the host (a real servo would see framing garbage), and wire time is
counted at the host's speed. A Baud Rate write thus takes effect as on hardware (the reply still goes out at the
old speed); ``scan --all-bauds`` finds each servo once, at its own speed. When the emulated baud has no X-series
code (``match_line_speed=False``) or the speed is not a standard one, every servo hears the host.

The simulated arm advances in wall-clock time: to "now" before every packet is executed and every
``physics_period`` seconds in between.
"""

from __future__ import annotations

import heapq
import os
import select
import termios
import time
import tty
from collections.abc import Callable
from dataclasses import dataclass, field

from sim.bus import packet as pk
from sim.bus.arm import EmulatedArm
from sim.bus.bus import Bus
from sim.bus.faults import FaultInjector

#: Wake this long before a reply deadline and spin for the rest (select oversleeps by up to ~0.1 ms when idle).
SPIN_S = 0.0003
BITS_PER_BYTE = 10
#: termios speed constant -> bit/s (the pty keeps the speed the host's pyserial set).
_TERMIOS_BAUDS = {
    getattr(termios, f"B{rate}"): rate
    for rate in (9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600, 1_000_000,
                 1_152_000, 1_500_000, 2_000_000, 2_500_000, 3_000_000, 3_500_000, 4_000_000)
    if hasattr(termios, f"B{rate}")
}  # fmt: skip
#: A physics step this late means the emulator process was descheduled (counted in ``ServerStats.stalls``).
STALL_S = 0.005
#: Wall-clock period of the physics steps between packets (s). Every packet brings the arm up to date first, so
#: this only bounds how stale a quiet bus's servos get (watchdogs, the scripted hand); each step costs Python
#: time per servo (about 10 us), which at 2 ms took a third of a core from a 20-servo bus that must answer on time.
PHYSICS_PERIOD_S = 0.005


@dataclass(order=True)
class _Pending:
    deadline: float  # when its last byte is on the wire (it is written to the pty then)
    seq: int
    data: bytes = field(compare=False)
    count: int = field(default=1, compare=False)
    start: float = field(default=0.0, compare=False)  # when its first byte goes on the wire


@dataclass
class ServerStats:
    """Counters of a running server (reported through the control channel).

    Attributes:
        packets: Instruction packets executed.
        corrupt_packets: Instruction packets with a bad CRC.
        replies: Status packets written to the host.
        bytes_in: Bytes read from the host.
        bytes_out: Bytes written to the host.
        late_replies: Replies written more than 1 ms after their deadline (the host CPU was busy).
        collisions: Transmissions that overlapped on the half-duplex wire (each garbled; see the module doc).
        stalls: Times the serve loop woke more than ``STALL_S`` late (the emulator was descheduled).
    """

    packets: int = 0
    corrupt_packets: int = 0
    replies: int = 0
    bytes_in: int = 0
    bytes_out: int = 0
    late_replies: int = 0
    collisions: int = 0
    stalls: int = 0


class PtyServer:
    """The emulated bus behind a pseudo-terminal.

    Args:
        arm: The servos' bodies (stepped in wall-clock time).
        bus: Instruction dispatch over the same servos.
        faults: Fault injector applied to every reply.
        baud: Emulated baud rate (bit/s) for wire time.
        physics_period: Wall-clock period of the physics steps between packets (s).
        clock: Monotonic clock (s); ``time.perf_counter`` by default.
        match_line_speed: Let only servos whose Baud Rate matches the host's line speed hear it (see the module doc).
    """

    def __init__(
        self,
        arm: EmulatedArm,
        bus: Bus,
        faults: FaultInjector,
        baud: int = 1_000_000,
        physics_period: float = PHYSICS_PERIOD_S,
        clock: Callable[[], float] = time.perf_counter,
        match_line_speed: bool = True,
    ) -> None:
        self.arm = arm
        self.bus = bus
        self.faults = faults
        self.baud = baud
        self.byte_time = BITS_PER_BYTE / baud
        self.physics_period = physics_period
        self.clock = clock
        self.match_line_speed = match_line_speed
        self.stats = ServerStats()
        self._parser = pk.InstructionParser()
        self._pending: list[_Pending] = []
        self._seq = 0
        self._host_free = 0.0
        #: Running mean wall time of one periodic physics step (s), to keep steps out of a reply's way.
        self._step_s = 0.0005
        self._extra_fds: dict[int, Callable[[], None]] = {}
        self._stop_requested = False
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        #: The slave device path to give the host, e.g. ``/dev/pts/3``.
        self.port = os.ttyname(self._slave)

    def add_reader(self, fd: int, callback: Callable[[], None]) -> None:
        """Call ``callback`` from the serve loop whenever ``fd`` is readable (the control channel uses this)."""
        self._extra_fds[fd] = callback

    def remove_reader(self, fd: int) -> None:
        """Stop watching ``fd``."""
        self._extra_fds.pop(fd, None)

    def stop(self) -> None:
        """Ask :meth:`serve` to return, now or as soon as it starts (safe from a signal handler)."""
        self._stop_requested = True

    def close(self) -> None:
        """Close the pty (both sides)."""
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass

    def serve(self) -> None:
        """Serve until :meth:`stop` is called."""
        next_physics = self.clock() + self.physics_period
        while not self._stop_requested:
            now = self.clock()
            wake = next_physics
            if self._pending:
                wake = min(wake, self._pending[0].deadline - SPIN_S)
            fds = [self._master, *self._extra_fds]
            try:
                readable, _, _ = select.select(fds, [], [], max(0.0, wake - now))
            except InterruptedError:  # pragma: no cover - PEP 475 retries; kept for safety
                continue
            for fd in readable:
                if fd == self._master:
                    self._receive()
                elif fd in self._extra_fds:
                    self._extra_fds[fd]()
            self._send_due()
            now = self.clock()
            if now >= next_physics:
                if now - next_physics > STALL_S:
                    # The emulator itself was descheduled: take in what the host sent meanwhile before the
                    # watchdogs judge the silence (see Bus.handle).
                    self.stats.stalls += 1
                    self._receive()
                    now = self.clock()
                if self.arm.last_step > now - self.physics_period:
                    # A packet stepped the arm meanwhile: the next periodic step is a period after that one.
                    next_physics = self.arm.last_step + self.physics_period
                    continue
                if self._pending and self._pending[0].deadline - now < 2.0 * self._step_s + SPIN_S:
                    # A reply is due before a step could end: a bus answers on time whatever its servos'
                    # bodies do, so the step waits until the reply is out (the arm catches up then).
                    next_physics = self._pending[0].deadline
                    continue
                started = self.clock()
                self.arm.step(now)
                self.bus.tick(now)
                self._step_s += 0.1 * (self.clock() - started - self._step_s)
                next_physics += self.physics_period
                if next_physics < now:  # fell behind: do not try to catch up in a burst
                    next_physics = now + self.physics_period

    def _receive(self) -> None:
        try:
            data = os.read(self._master, 4096)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:  # EIO cannot happen while our slave fd is open; be defensive anyway
            return
        now = self.clock()
        self.stats.bytes_in += len(data)
        byte_time = self.byte_time
        line = self._line_baud() if self.match_line_speed else None
        if line is not None:
            byte_time = BITS_PER_BYTE / line
        self.bus.line_baud = line
        for received in self._parser.feed(data, now):
            # The host sends the packets of one write back to back.
            start = max(now, self._host_free)
            end = start + received.wire_size * byte_time
            self._host_free = end
            struck = self._overlapping(start, end)
            if struck:  # the host talked over a reply: both garbled, and no servo heard this packet
                self._collide(struck)
                continue
            self.arm.step(now)
            if isinstance(received, pk.CorruptPacket):
                self.stats.corrupt_packets += 1
            else:
                self.stats.packets += 1
            replies = self.faults.filter(self.bus.handle(received, now))
            extra = self.faults.latency_s
            first = None
            for reply in replies:  # the servos of one instruction take turns (each waits for the one before)
                start = end + reply.delay_s + extra
                extra = 0.0
                first = start if first is None else first
                end = start + len(reply.data) * byte_time
            if replies:
                # One write per instruction, when its last reply would be complete: a pty write is a costly
                # system call (~0.1 ms in a sandboxed VM), and the host cannot finish its read any earlier.
                self._seq += 1
                data = b"".join(reply.data for reply in replies)
                item = _Pending(end, self._seq, data, len(replies), start=end if first is None else first)
                struck = self._overlapping(item.start, item.deadline)
                heapq.heappush(self._pending, item)
                if struck:  # answers to two pipelined requests on the wire at once
                    self._collide([*struck, item])

    def _overlapping(self, start: float, end: float) -> list[_Pending]:
        """Pending replies on the wire at some moment of ``[start, end)``."""
        return [p for p in self._pending if p.start < end and p.deadline > start]

    def _collide(self, items: list[_Pending]) -> None:
        """Two transmissions at once on a half-duplex line: what the host receives of these replies is noise."""
        self.stats.collisions += 1
        for item in items:
            item.data = bytes(byte ^ 0x55 for byte in item.data)  # no header survives: the host times out

    def _line_baud(self) -> int | None:
        """The speed the host set on the pty (bit/s), or None when it is not a standard one."""
        try:
            speed = termios.tcgetattr(self._slave)[5]
        except termios.error:
            return None
        return _TERMIOS_BAUDS.get(speed)

    def _send_due(self) -> None:
        while self._pending and self._pending[0].deadline - SPIN_S <= self.clock():
            item = heapq.heappop(self._pending)
            while self.clock() < item.deadline:
                pass  # spin for the last fraction of a millisecond: sleeping is too coarse
            if self.clock() - item.deadline > 0.001:
                self.stats.late_replies += 1
            try:
                os.write(self._master, item.data)
            except (BlockingIOError, OSError):
                continue
            self.stats.replies += item.count
            self.stats.bytes_out += len(item.data)
