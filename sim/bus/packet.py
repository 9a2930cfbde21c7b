"""Dynamixel Protocol 2.0 framing: CRC-16, byte stuffing, instruction parsing and status packet building.

Written from the ROBOTIS e-manual (``docs/en/dxl/protocol2.md``, ``docs/en/dxl/crc.md``), not from the SDK.

Instruction packet: ``FF FF FD 00 | ID | LEN_L LEN_H | INST | PARAM... | CRC_L CRC_H`` where
``LEN = params + 3`` (after stuffing). Status packet: the same with ``INST = 0x55`` followed by an error byte.
The CRC covers every byte from the first header byte to the last parameter, *after* stuffing.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE
MAX_ID = 0xFC
STATUS = 0x55
#: Largest Length field accepted (a sanity bound, like the SDK's own receive check).
MAX_LENGTH = 1024

# Instruction codes (e-manual Protocol 2.0, "Instruction" table).
PING = 0x01
READ = 0x02
WRITE = 0x03
REG_WRITE = 0x04
ACTION = 0x05
FACTORY_RESET = 0x06
REBOOT = 0x08
CLEAR = 0x10
CONTROL_TABLE_BACKUP = 0x20
SYNC_READ = 0x82
SYNC_WRITE = 0x83
FAST_SYNC_READ = 0x8A
BULK_READ = 0x92
BULK_WRITE = 0x93
FAST_BULK_READ = 0x9A

# Status error numbers (bits 0-6 of the error byte) and the Alert flag (bit 7).
RESULT_FAIL = 0x01
INSTRUCTION_ERROR = 0x02
CRC_ERROR = 0x03
DATA_RANGE_ERROR = 0x04
DATA_LENGTH_ERROR = 0x05
DATA_LIMIT_ERROR = 0x06
ACCESS_ERROR = 0x07
ALERT = 0x80


def _crc_table() -> tuple[int, ...]:
    # CRC-16 generator x^16 + x^15 + x^2 + 1 (0x8005), MSB first, no reflection (CRC-16/BUYPASS).
    table = []
    for i in range(256):
        crc = i << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


_CRC_TABLE = _crc_table()


def crc16(data: Iterable[int], crc: int = 0) -> int:
    """CRC-16/BUYPASS of ``data`` (poly 0x8005, init 0, MSB first, no final XOR).

    Args:
        data: The bytes to check.
        crc: A running CRC to continue from (0 starts afresh).

    Returns:
        The 16-bit CRC; a packet transmits it low byte first.
    """
    table = _CRC_TABLE
    for byte in data:
        crc = ((crc << 8) & 0xFFFF) ^ table[((crc >> 8) ^ byte) & 0xFF]
    return crc


def stuff(payload: bytes) -> bytes:
    """Insert a 0xFD after every ``FF FF FD`` in ``payload`` (the instruction/error and parameter bytes)."""
    out = bytearray()
    for byte in payload:
        out.append(byte)
        if byte == 0xFD and len(out) >= 3 and out[-3] == 0xFF and out[-2] == 0xFF:
            out.append(0xFD)
    return bytes(out)


def unstuff(payload: bytes) -> bytes:
    """Remove the 0xFD that follows every ``FF FF FD`` in ``payload`` (the inverse of :func:`stuff`)."""
    out = bytearray()
    i = 0
    n = len(payload)
    while i < n:
        byte = payload[i]
        out.append(byte)
        i += 1
        if (
            byte == 0xFD
            and len(out) >= 3
            and out[-3] == 0xFF
            and out[-2] == 0xFF
            and i < n
            and payload[i] == 0xFD
        ):
            i += 1  # the stuffed byte
    return bytes(out)


def _frame(packet_id: int, body: bytes) -> bytes:
    """Header, ID, length, stuffed ``body`` (instruction + params), CRC."""
    stuffed = stuff(body)
    length = len(stuffed) + 2
    head = HEADER + bytes((packet_id, length & 0xFF, length >> 8))
    crc = crc16(stuffed, crc16(head))
    return head + stuffed + bytes((crc & 0xFF, crc >> 8))


def build_instruction(packet_id: int, instruction: int, params: bytes = b"") -> bytes:
    """Build an instruction packet (used by tests; the emulator only receives them)."""
    return _frame(packet_id, bytes((instruction,)) + bytes(params))


def build_status(servo_id: int, error: int, params: bytes = b"") -> bytes:
    """Build a normal status packet: ``... | 0x55 | ERR | PARAM... | CRC``, byte-stuffed."""
    return _frame(servo_id, bytes((STATUS, error)) + bytes(params))


@dataclass(frozen=True)
class FastBlock:
    """One servo's part of a fast (sync or bulk) read reply.

    Attributes:
        error: The servo's status error byte.
        servo_id: The servo's ID.
        data: The bytes it read.
    """

    error: int
    servo_id: int
    data: bytes


def fast_status_length(data_sizes: Sequence[int]) -> int:
    """The Length field of a fast reply whose blocks carry ``data_sizes`` bytes: ``1 + sum(X_i + 4)``."""
    return 1 + sum(size + 4 for size in data_sizes)


def build_fast_status(blocks: Sequence[FastBlock], length: int | None = None) -> bytes:
    """Build a Fast Sync Read / Fast Bulk Read reply: one packet with ID 0xFE, no byte stuffing.

    Each block is ``ERR, ID, data..., CRC_L, CRC_H`` where the CRC is the *running* CRC of the whole packet from
    the header to that block's last data byte, earlier blocks' CRC bytes included; the last block's CRC is thus
    the packet CRC (e-manual "Fast Sync Read" example: 0x0884, 0xCA16, 0x9ED1).

    Args:
        blocks: The blocks, in instruction ID order.
        length: The Length field to announce (default: computed from the blocks). A larger value models a reply
            cut short by a missing servo: the host waits for bytes that never come.
    """
    if length is None:
        length = fast_status_length([len(b.data) for b in blocks])
    out = bytearray(HEADER + bytes((BROADCAST_ID, length & 0xFF, length >> 8, STATUS)))
    crc = crc16(out)
    for block in blocks:
        part = bytes((block.error, block.servo_id)) + block.data
        crc = crc16(part, crc)
        out += part
        tail = bytes((crc & 0xFF, crc >> 8))
        crc = crc16(tail, crc)
        out += tail
    return bytes(out)


@dataclass(frozen=True)
class Instruction:
    """A parsed, CRC-checked and unstuffed instruction packet.

    Attributes:
        servo_id: Packet ID (0-252, or 254 broadcast).
        instruction: Instruction code.
        params: Parameters after byte-unstuffing.
        wire_size: Bytes the packet took on the wire (stuffed, header to CRC).
    """

    servo_id: int
    instruction: int
    params: bytes
    wire_size: int


@dataclass(frozen=True)
class CorruptPacket:
    """A structurally valid packet whose CRC did not match (a servo answers it with a CRC Error).

    Attributes:
        servo_id: Packet ID as received.
        instruction: Instruction code as received.
        wire_size: Bytes the packet took on the wire.
    """

    servo_id: int
    instruction: int
    wire_size: int


class InstructionParser:
    """Incremental instruction-packet parser with header hunt.

    Feed it bytes as they arrive; it returns complete packets. A candidate header is rejected (and the hunt goes on
    one byte later) when the reserved byte is not 0x00 (``FF FF FD FD`` is stuffed data), the ID is 0xFD/0xFF, or the
    Length is impossible. A CRC mismatch yields a :class:`CorruptPacket` and the hunt resumes one byte after the
    header start, so a spurious header inside garbage cannot swallow the next good packet.

    The e-manual's 1.5 ms inter-byte limit is optional (``gap_s``): on a loaded host a pty may deliver one write
    in pieces later than that, which a real UART would not, so the default does not enforce it.
    """

    def __init__(self, gap_s: float | None = None) -> None:
        self._buffer = bytearray()
        self._gap_s = gap_s
        self._last_time: float | None = None
        #: Bytes discarded while hunting for a header.
        self.discarded = 0

    def feed(self, data: bytes, now: float = 0.0) -> list[Instruction | CorruptPacket]:
        """Add received bytes; return every packet completed by them, in order."""
        if (
            self._gap_s is not None
            and self._buffer
            and self._last_time is not None
            and now - self._last_time > self._gap_s
        ):
            self.discarded += len(self._buffer)
            self._buffer.clear()
        self._last_time = now
        self._buffer += data
        packets: list[Instruction | CorruptPacket] = []
        while True:
            packet = self._next()
            if packet is None:
                return packets
            packets.append(packet)

    def _drop(self, count: int) -> None:
        self.discarded += count
        del self._buffer[:count]

    def _next(self) -> Instruction | CorruptPacket | None:
        buf = self._buffer
        while True:
            start = buf.find(b"\xff\xff\xfd")
            if start < 0:
                keep = 2 if buf.endswith(b"\xff\xff") else 1 if buf.endswith(b"\xff") else 0
                self._drop(len(buf) - keep)
                return None
            if start:
                self._drop(start)
            if len(buf) < 7:
                return None
            packet_id = buf[4]
            length = buf[5] | (buf[6] << 8)
            if buf[3] != 0x00 or packet_id in (0xFD, 0xFF) or not 3 <= length <= MAX_LENGTH:
                self._drop(1)
                continue
            total = 7 + length
            if len(buf) < total:
                return None
            raw = bytes(buf[:total])
            crc = crc16(raw[:-2])
            if crc != raw[-2] | (raw[-1] << 8):
                self._drop(1)
                return CorruptPacket(packet_id, raw[7], total)
            del buf[:total]
            return Instruction(packet_id, raw[7], unstuff(raw[8:-2]), total)
