"""Instruction dispatch for a bus of emulated servos: who answers what, in which order, with which bytes.

Rules (e-manual Protocol 2.0): only Ping, Sync Read, Bulk Read and their fast variants answer a broadcast; replies
come in the order of the instruction's ID list (broadcast ping: ascending ID); Status Return Level gates every
reply but Ping. Emulator choices where the e-manual is silent:

- Malformed parameters (wrong count for Read/Write/...) get Data Length Error; malformed Sync/Bulk packets, or a
  Bulk Read naming an ID twice, are ignored (no servo acts, nobody answers).
- A Fast Sync/Bulk Read stops at the first listed servo that is absent (or has Status Return Level 0): the blocks
  before it are sent under a Length that counts every block, so the host times out, as it would on a real bus
  where the chain breaks. A normal Sync/Bulk Read simply lacks that servo's status packet.
- Status Return Level is checked after the instruction executed (a write that lowers it gets no reply).
- A Fast read reply pays the Return Delay Time of the first servo only.
- Control Table Backup (0x20) is not emulated (Instruction Error), like the Python SDK which lacks it.
- Two servos with the same ID both execute what is addressed to that ID and answer at the same moment: their
  status packets garble each other (the host gets one packet with a broken CRC), as on a real bus.
- A servo hears the host only when its Baud Rate register matches the line speed the host set (``line_baud``,
  read by the pty server from the pty's termios; None = not emulated).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

from sim.bus import packet as pk
from sim.bus.registers import Reg
from sim.bus.servo import Servo

_CLEAR_KEY = bytes((0x01, 0x44, 0x58, 0x4C, 0x22))


@dataclass(frozen=True)
class Reply:
    """One status packet to send.

    Attributes:
        servo_id: Who sends it (0xFE for a fast read reply).
        data: The packet bytes.
        delay_s: Return Delay Time to wait after the bus goes quiet before sending it.
    """

    servo_id: int
    data: bytes
    delay_s: float


class Bus:
    """The emulated servos on one bus.

    Args:
        servos: The servos; their ID registers say who answers which packet.
    """

    def __init__(self, servos: Iterable[Servo]) -> None:
        self.servos: tuple[Servo, ...] = tuple(servos)
        #: IDs whose cable is "cut": they neither hear nor answer (fault injection).
        self.detached: set[int] = set()
        #: The line speed the host talks at (bit/s); servos at another Baud Rate hear only noise. None: any.
        self.line_baud: int | None = None
        self._only: Servo | None = None  # while one of several servos sharing an ID executes a packet
        # Who hears which ID, rebuilt when an ID or Baud Rate register, the detached set or the line speed
        # changes: a 20-servo Sync Write or Fast Sync Read looks up every listed ID.
        self._index_key: tuple[object, ...] | None = None
        self._by_id: dict[int, list[Servo]] = {}
        self._attached: list[Servo] = []
        for servo in self.servos:
            servo.on_identity_change = self._identity_changed
        self._handlers: dict[int, Callable[[pk.Instruction, float], list[Reply]]] = {
            pk.PING: self._ping,
            pk.READ: self._read,
            pk.WRITE: self._write,
            pk.REG_WRITE: self._reg_write,
            pk.ACTION: self._action,
            pk.FACTORY_RESET: self._factory_reset,
            pk.REBOOT: self._reboot,
            pk.CLEAR: self._clear,
            pk.SYNC_READ: lambda p, now: self._sync_read(p, now, fast=False),
            pk.FAST_SYNC_READ: lambda p, now: self._sync_read(p, now, fast=True),
            pk.SYNC_WRITE: self._sync_write,
            pk.BULK_READ: lambda p, now: self._bulk_read(p, now, fast=False),
            pk.FAST_BULK_READ: lambda p, now: self._bulk_read(p, now, fast=True),
            pk.BULK_WRITE: self._bulk_write,
        }

    def servo(self, servo_id: int) -> Servo | None:
        """The attached servo answering to ``servo_id`` (the first, when several share it), or None."""
        found = self.all_with(servo_id)
        return found[0] if found else None

    def all_with(self, servo_id: int) -> list[Servo]:
        """Every attached servo that hears ``servo_id`` at the current line speed (more than one: an ID clash)."""
        if servo_id in self.detached:
            return []
        if self._only is not None:
            return [self._only] if self._only.id == servo_id else []
        return list(self._index().get(servo_id, ()))

    def attached(self) -> list[Servo]:
        """Attached servos that hear the line, in ascending ID order."""
        if self._only is not None:
            return [self._only]
        self._index()
        return list(self._attached)

    def _identity_changed(self) -> None:
        self._index_key = None

    def _index(self) -> dict[int, list[Servo]]:
        """ID -> the attached servos hearing the line with that ID (see ``__init__``)."""
        key = (self.line_baud, frozenset(self.detached))
        if key != self._index_key:
            by_id: dict[int, list[Servo]] = {}
            for servo in self.servos:
                if servo.id not in self.detached and self._hears(servo):
                    by_id.setdefault(servo.id, []).append(servo)
            self._by_id = by_id
            self._attached = sorted((s for group in by_id.values() for s in group), key=lambda s: s.id)
            self._index_key = key
        return self._by_id

    def _hears(self, servo: Servo) -> bool:
        return self.line_baud is None or servo.baud == self.line_baud

    def tick(self, now: float) -> None:
        """Let time pass on every servo (watchdogs)."""
        for servo in self.servos:
            servo.tick(now)

    def handle(self, received: pk.Instruction | pk.CorruptPacket, now: float) -> list[Reply]:
        """Execute one received packet and return the status packets to send, in order.

        The packet feeds the Bus Watchdog of the servos it reaches *before* time is let pass on them: bytes that
        waited in the pty while the emulator was descheduled were on the wire during that stall, so the stall is
        not host silence (a servo awake on a real bus would have heard them when they were sent).
        """
        if isinstance(received, pk.CorruptPacket):
            self.tick(now)
            servo = self.servo(received.servo_id)
            if servo is None or not servo.replies_to(received.instruction):
                return []
            return [self._status(servo, pk.CRC_ERROR)]
        if received.servo_id == pk.BROADCAST_ID:
            for servo in self.attached():
                servo.note_packet(now)
        else:
            for servo in self.all_with(received.servo_id):
                servo.note_packet(now)
        self.tick(now)
        handler = self._handlers.get(received.instruction)
        if received.servo_id != pk.BROADCAST_ID:
            clash = self.all_with(received.servo_id)
            if not clash:
                return []
            if len(clash) > 1:  # each executes it; their replies start together and garble each other
                replies = []
                for servo in clash:
                    self._only = servo
                    try:
                        replies += self._dispatch(handler, received, now)
                    finally:
                        self._only = None
                return [garble(replies)] if replies else []
        replies = self._dispatch(handler, received, now)
        if received.servo_id == pk.BROADCAST_ID and received.instruction == pk.PING:
            return _garble_clashes(replies)
        return replies

    def _dispatch(
        self,
        handler: Callable[[pk.Instruction, float], list[Reply]] | None,
        received: pk.Instruction,
        now: float,
    ) -> list[Reply]:
        if handler is None:
            return self._unicast_error(received, pk.INSTRUCTION_ERROR)
        return handler(received, now)

    # ----------------------------------------------------------------------------------------- helpers
    def _status(
        self, servo: Servo, number: int = 0, params: bytes = b"", servo_id: int | None = None
    ) -> Reply:
        sender = servo.id if servo_id is None else servo_id
        return Reply(
            sender, pk.build_status(sender, servo.status_error(number), params), servo.return_delay_s
        )

    def _unicast_error(self, received: pk.Instruction, number: int) -> list[Reply]:
        servo = self.servo(received.servo_id)
        if (
            received.servo_id == pk.BROADCAST_ID
            or servo is None
            or not servo.replies_to(received.instruction)
        ):
            return []
        return [self._status(servo, number)]

    def _answer(
        self, received: pk.Instruction, servo: Servo, number: int, params: bytes = b""
    ) -> list[Reply]:
        if received.servo_id == pk.BROADCAST_ID or not servo.replies_to(received.instruction):
            return []
        # The ID the packet was addressed to: a write that changes the ID is answered under the old one.
        return [self._status(servo, number, params, received.servo_id)]

    def _targets(self, received: pk.Instruction) -> list[Servo]:
        if received.servo_id == pk.BROADCAST_ID:
            return self.attached()
        servo = self.servo(received.servo_id)
        return [servo] if servo is not None else []

    # ----------------------------------------------------------------------------------------- single
    def _ping(self, received: pk.Instruction, now: float) -> list[Reply]:
        replies = []
        for servo in self._targets(received):
            spec = servo.spec
            params = bytes((spec.number & 0xFF, spec.number >> 8, servo.value(Reg.FIRMWARE_VERSION)))
            replies.append(self._status(servo, 0, params))
        return replies

    def _read(self, received: pk.Instruction, now: float) -> list[Reply]:
        servo = self.servo(received.servo_id)
        if servo is None:  # broadcast: Read is not executed
            return []
        if len(received.params) != 4:
            return self._answer(received, servo, pk.DATA_LENGTH_ERROR)
        address, length = _u16(received.params, 0), _u16(received.params, 2)
        error, data = servo.read(address, length, now)
        return self._answer(received, servo, error, data)

    def _write(self, received: pk.Instruction, now: float) -> list[Reply]:
        return self._each_write(received, lambda servo, address, data: servo.write(address, data, now))

    def _reg_write(self, received: pk.Instruction, now: float) -> list[Reply]:
        return self._each_write(received, lambda servo, address, data: servo.reg_write(address, data))

    def _each_write(self, received: pk.Instruction, write: Callable[[Servo, int, bytes], int]) -> list[Reply]:
        replies = []
        for servo in self._targets(received):
            if len(received.params) < 3:
                replies += self._answer(received, servo, pk.DATA_LENGTH_ERROR)
                continue
            error = write(servo, _u16(received.params, 0), received.params[2:])
            replies += self._answer(received, servo, error)
        return replies

    def _action(self, received: pk.Instruction, now: float) -> list[Reply]:
        replies = []
        for servo in self._targets(received):
            if received.servo_id == pk.BROADCAST_ID and servo.value(Reg.REGISTERED_INSTRUCTION) == 0:
                continue
            replies += self._answer(received, servo, servo.action(now))
        return replies

    def _factory_reset(self, received: pk.Instruction, now: float) -> list[Reply]:
        option = received.params[0] if received.params else 0xFF
        if received.servo_id == pk.BROADCAST_ID and option == 0xFF:
            return []  # ignored by firmware >= 42
        replies = []
        for servo in self._targets(received):
            if option not in (0xFF, 0x01, 0x02):
                replies += self._answer(received, servo, pk.DATA_RANGE_ERROR)
                continue
            replies += self._answer(received, servo, 0)  # status first, then the reset and reboot
            servo.factory_reset(option, now)
        return replies

    def _reboot(self, received: pk.Instruction, now: float) -> list[Reply]:
        replies = []
        for servo in self._targets(received):
            replies += self._answer(received, servo, 0)
            servo.boot(now)
        return replies

    def _clear(self, received: pk.Instruction, now: float) -> list[Reply]:
        replies = []
        for servo in self._targets(received):
            error = servo.clear_multi_turn() if received.params == _CLEAR_KEY else pk.RESULT_FAIL
            replies += self._answer(received, servo, error)
        return replies

    # ----------------------------------------------------------------------------------------- group
    def _sync_read(self, received: pk.Instruction, now: float, *, fast: bool) -> list[Reply]:
        params = received.params
        if received.servo_id != pk.BROADCAST_ID or len(params) < 5:
            return []
        address, length = _u16(params, 0), _u16(params, 2)
        requests = [(servo_id, address, length) for servo_id in params[4:]]
        return self._group_read(received.instruction, requests, now, fast)

    def _bulk_read(self, received: pk.Instruction, now: float, *, fast: bool) -> list[Reply]:
        params = received.params
        if received.servo_id != pk.BROADCAST_ID or not params or len(params) % 5:
            return []
        requests = [(params[i], _u16(params, i + 1), _u16(params, i + 3)) for i in range(0, len(params), 5)]
        if len({r[0] for r in requests}) != len(requests):
            return []
        return self._group_read(received.instruction, requests, now, fast)

    def _group_read(
        self, instruction: int, requests: Sequence[tuple[int, int, int]], now: float, fast: bool
    ) -> list[Reply]:
        if not fast:
            replies = []
            for servo_id, address, length in requests:
                answers = []
                for servo in self.all_with(servo_id):
                    if servo.replies_to(instruction):
                        error, data = servo.read(address, length, now)
                        answers.append(self._status(servo, error, data))
                if answers:
                    replies.append(garble(answers) if len(answers) > 1 else answers[0])
            return replies
        blocks: list[pk.FastBlock] = []
        first_delay = 0.0
        for servo_id, address, length in requests:
            chained = self.servo(servo_id)
            if chained is None or not chained.replies_to(instruction):
                break
            servo = chained
            error, data = servo.read(address, length, now)
            if not blocks:
                first_delay = servo.return_delay_s
            blocks.append(pk.FastBlock(servo.status_error(error), servo_id, data or bytes(length)))
        if not blocks:
            return []
        total = pk.fast_status_length([length for _, _, length in requests])
        reply = Reply(pk.BROADCAST_ID, pk.build_fast_status(blocks, total), first_delay)
        if any(len(self.all_with(servo_id)) > 1 for servo_id, _, _ in requests[: len(blocks)]):
            return [garble([reply])]  # two servos fill the same block at once
        return [reply]

    def _sync_write(self, received: pk.Instruction, now: float) -> list[Reply]:
        params = received.params
        if received.servo_id != pk.BROADCAST_ID or len(params) < 4:
            return []
        address, length = _u16(params, 0), _u16(params, 2)
        chunk = 1 + length
        body = params[4:]
        if length == 0 or not body or len(body) % chunk:
            return []
        for i in range(0, len(body), chunk):
            servo = self.servo(body[i])
            if servo is not None:
                servo.write(address, body[i + 1 : i + chunk], now)
        return []

    def _bulk_write(self, received: pk.Instruction, now: float) -> list[Reply]:
        params = received.params
        if received.servo_id != pk.BROADCAST_ID:
            return []
        writes = []
        i = 0
        while i < len(params):
            if i + 5 > len(params):
                return []
            servo_id, address, length = params[i], _u16(params, i + 1), _u16(params, i + 3)
            data = params[i + 5 : i + 5 + length]
            if len(data) != length:
                return []
            writes.append((servo_id, address, data))
            i += 5 + length
        if len({w[0] for w in writes}) != len(writes):
            return []
        for servo_id, address, data in writes:
            servo = self.servo(servo_id)
            if servo is not None:
                servo.write(address, data, now)
        return []


def garble(replies: Sequence[Reply]) -> Reply:
    """Status packets sent at the same moment, as the host receives them: one packet that fails its CRC check.

    The bits of each byte mix (a low bit wins on the line), and the CRC bytes are inverted so that even two
    identical packets (never exactly in step on a real bus) do not pass.
    """
    length = max(len(r.data) for r in replies)
    mixed = bytearray(b"\xff" * length)
    for reply in replies:
        for i, byte in enumerate(reply.data):
            mixed[i] &= byte
    mixed[-2] ^= 0xFF
    mixed[-1] ^= 0xFF
    return Reply(replies[0].servo_id, bytes(mixed), max(r.delay_s for r in replies))


def _garble_clashes(replies: list[Reply]) -> list[Reply]:
    """Broadcast ping replies in ID order, those of servos sharing an ID garbled into one."""
    out: list[Reply] = []
    for reply in replies:
        if out and out[-1].servo_id == reply.servo_id:
            out[-1] = garble([out[-1], reply])
        else:
            out.append(reply)
    return out


def _u16(data: bytes, offset: int) -> int:
    return data[offset] | (data[offset + 1] << 8)
