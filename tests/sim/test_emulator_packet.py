"""Protocol 2.0 framing of the emulator: CRC, stuffing, parsing, status building (golden vectors: e-manual)."""

from __future__ import annotations

import random

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.bus import packet as pk


def _hex(text: str) -> bytes:
    return bytes.fromhex(text)


def _bitwise_crc(data: bytes) -> int:
    """Independent oracle: CRC-16/BUYPASS computed bit by bit."""
    crc = 0
    for byte in data:
        for bit in range(7, -1, -1):
            feedback = ((crc >> 15) & 1) ^ ((byte >> bit) & 1)
            crc = (crc << 1) & 0xFFFF
            if feedback:
                crc ^= 0x8005
    return crc


# (bytes without CRC, CRC_L CRC_H) from the e-manual Protocol 2.0 examples.
GOLDEN = [
    ("FF FF FD 00 01 03 00 01", "19 4E"),  # ping ID 1
    ("FF FF FD 00 01 07 00 55 00 06 04 26", "65 5D"),  # ping status XM430-W210 fw 38
    ("FF FF FD 00 FE 03 00 01", "31 42"),  # broadcast ping
    ("FF FF FD 00 01 07 00 02 84 00 04 00", "1D 15"),  # read 132/4
    ("FF FF FD 00 FE 09 00 82 84 00 04 00 01 02", "CE FA"),  # sync read
    ("FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00", "82 87"),  # sync write
    ("FF FF FD 00 FE 0A 00 8A 84 00 04 00 03 07 04", "20 F2"),  # fast sync read
    # Fast bulk read: the e-manual prints 20 F2 (copied from the fast sync read example); the right CRC is DA 2D.
    ("FF FF FD 00 FE 12 00 9A 03 84 00 04 00 07 7C 00 02 00 04 92 00 01 00", "DA 2D"),
    ("FF FF FD 00 01 08 00 55 00 A6 00 00 00", "8C C0"),  # sync read status ID 1
    ("FF FF FD 00 02 08 00 55 00 1F 08 00 00", "BA BE"),  # sync read status ID 2
    ("FF FF FD 00 01 06 00 55 00 77 00", "C3 69"),  # bulk read status ID 1
    ("FF FF FD 00 02 05 00 55 00 24", "8B A9"),  # bulk read status ID 2
]


@pytest.mark.parametrize(("body", "crc"), GOLDEN)
def test_crc_matches_emanual_examples(body: str, crc: str) -> None:
    low, high = _hex(crc)
    assert pk.crc16(_hex(body)) == low | (high << 8)


def test_crc_check_value_and_bitwise_oracle() -> None:
    assert pk.crc16(b"123456789") == 0xFEE8
    rng = random.Random(7)
    for _ in range(300):
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 40)))
        assert pk.crc16(data) == _bitwise_crc(data)
        split = rng.randrange(len(data) + 1)
        assert pk.crc16(data[split:], pk.crc16(data[:split])) == pk.crc16(data)


def test_builders_reproduce_emanual_packets() -> None:
    assert pk.build_instruction(1, pk.PING) == _hex("FF FF FD 00 01 03 00 01 19 4E")
    assert pk.build_instruction(1, pk.READ, _hex("84 00 04 00")) == _hex(
        "FF FF FD 00 01 07 00 02 84 00 04 00 1D 15"
    )
    assert pk.build_status(1, 0, _hex("06 04 26")) == _hex("FF FF FD 00 01 07 00 55 00 06 04 26 65 5D")
    assert pk.build_status(2, 0, _hex("24")) == _hex("FF FF FD 00 02 05 00 55 00 24 8B A9")


def test_fast_sync_read_reply_matches_emanual_example() -> None:
    # ID3 = 166, ID7 = 2079, ID4 = 1023 at Present Position (4 bytes); block CRCs 0x0884, 0xCA16, 0x9ED1.
    blocks = [
        pk.FastBlock(0, 3, (166).to_bytes(4, "little")),
        pk.FastBlock(0, 7, (2079).to_bytes(4, "little")),
        pk.FastBlock(0, 4, (1023).to_bytes(4, "little")),
    ]
    expected = _hex(
        "FF FF FD 00 FE 19 00 55 00 03 A6 00 00 00 84 08 00 07 1F 08 00 00 16 CA 00 04 FF 03 00 00 D1 9E"
    )
    reply = pk.build_fast_status(blocks)
    assert reply == expected
    assert pk.fast_status_length([4, 4, 4]) == 0x19
    # The last block's CRC is the CRC of the whole packet.
    assert pk.crc16(reply[:-2]) == 0x9ED1


def test_fast_reply_is_not_stuffed() -> None:
    reply = pk.build_fast_status([pk.FastBlock(0, 1, _hex("FF FF FD 00"))])
    assert _hex("FF FF FD 00") in reply[8:]
    assert len(reply) == 8 + 1 * (4 + 4)


def test_stuffing_examples() -> None:
    assert pk.stuff(_hex("03 FF FF FD 01")) == _hex("03 FF FF FD FD 01")
    assert pk.stuff(_hex("FF FF FD FD")) == _hex("FF FF FD FD FD")
    assert pk.unstuff(_hex("03 FF FF FD FD 01")) == _hex("03 FF FF FD 01")
    stuffed = pk.build_status(1, 0, _hex("FF FF FD 00"))
    assert stuffed[5] == 9  # Length counts the stuffed byte: 4 params + 1 stuffing + 4
    assert pk.crc16(stuffed[:-2]) == stuffed[-2] | (stuffed[-1] << 8)


@given(st.binary(max_size=64))
def test_stuffing_round_trip_and_no_header_inside(payload: bytes) -> None:
    stuffed = pk.stuff(payload)
    assert pk.unstuff(stuffed) == payload
    # After stuffing, every FF FF FD inside the payload is followed by FD: no false header.
    for i in range(len(stuffed) - 2):
        if stuffed[i : i + 3] == b"\xff\xff\xfd":
            assert i + 3 < len(stuffed) and stuffed[i + 3] == 0xFD


@given(st.integers(0, 252), st.sampled_from([pk.WRITE, pk.SYNC_WRITE, pk.READ]), st.binary(max_size=40))
def test_parser_round_trips_built_packets(servo_id: int, instruction: int, params: bytes) -> None:
    parser = pk.InstructionParser()
    raw = pk.build_instruction(servo_id, instruction, params)
    (parsed,) = parser.feed(raw)
    assert isinstance(parsed, pk.Instruction)
    assert (parsed.servo_id, parsed.instruction, parsed.params, parsed.wire_size) == (
        servo_id,
        instruction,
        params,
        len(raw),
    )


def test_parser_hunts_headers_through_garbage_and_split_feeds() -> None:
    parser = pk.InstructionParser()
    ping = pk.build_instruction(1, pk.PING)
    write = pk.build_instruction(2, pk.WRITE, _hex("74 00 FF FF FD 00"))  # stuffed inside
    stream = b"\x00\xff\x13" + ping + b"\xff\xff\xfd\xfd\x01" + write
    packets = []
    for i in range(len(stream)):
        packets += parser.feed(stream[i : i + 1])
    assert [(p.servo_id, p.instruction) for p in packets] == [(1, pk.PING), (2, pk.WRITE)]
    assert isinstance(packets[1], pk.Instruction) and packets[1].params == _hex("74 00 FF FF FD 00")


def test_parser_rejects_bad_reserved_id_and_length() -> None:
    parser = pk.InstructionParser()
    assert parser.feed(_hex("FF FF FD 01 01 03 00 01 19 4E")) == []  # reserved byte must be 0
    assert parser.feed(_hex("FF FF FD 00 FF 03 00 01 00 00")) == []  # ID 0xFF is not an ID
    assert parser.feed(_hex("FF FF FD 00 01 01 00")) == []  # Length < 3
    assert parser.feed(pk.build_instruction(5, pk.PING)) == [pk.Instruction(5, pk.PING, b"", 10)]


def test_parser_reports_crc_mismatch_and_recovers() -> None:
    parser = pk.InstructionParser()
    bad = bytearray(pk.build_instruction(3, pk.READ, _hex("84 00 04 00")))
    bad[-1] ^= 0x01
    good = pk.build_instruction(4, pk.PING)
    out = parser.feed(bytes(bad) + good)
    assert out[0] == pk.CorruptPacket(3, pk.READ, len(bad))
    assert out[1:] == [pk.Instruction(4, pk.PING, b"", len(good))]


def test_parser_optional_inter_byte_gap() -> None:
    parser = pk.InstructionParser(gap_s=0.0015)
    ping = pk.build_instruction(1, pk.PING)
    assert parser.feed(ping[:5], now=0.0) == []
    assert parser.feed(ping[5:], now=0.01) == []  # too late: the partial packet was discarded
    assert parser.feed(ping, now=0.02) == [pk.Instruction(1, pk.PING, b"", len(ping))]


@given(
    st.lists(
        st.tuples(
            st.binary(max_size=12).map(
                lambda b: bytes(x if x % 3 else (0xFF, 0xFD, 0x00)[x % 9 // 3] for x in b)
            ),
            st.integers(0, 252),
            st.binary(max_size=20),
        ),
        min_size=1,
        max_size=5,
    )
)
def test_parser_recovers_every_packet_after_header_like_garbage(
    chunks: list[tuple[bytes, int, bytes]],
) -> None:
    parser = pk.InstructionParser()
    stream = b""
    sent = []
    for garbage, servo_id, params in chunks:
        stream += garbage + pk.build_instruction(servo_id, pk.WRITE, params)
        sent.append((servo_id, params))
    # Padding lets a bogus header that claims a long Length fail its CRC, after which the hunt resumes.
    received = parser.feed(stream + bytes(pk.MAX_LENGTH + 8))
    good = [(p.servo_id, p.params) for p in received if isinstance(p, pk.Instruction)]
    assert good == sent
