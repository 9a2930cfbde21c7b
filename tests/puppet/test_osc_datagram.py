"""The bounded OSC parser: python-osc as the oracle on valid datagrams, hypothesis on hostile ones."""

import struct

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from player.puppet.osc_datagram import (
    MAX_BUNDLE_DEPTH,
    MAX_MESSAGES,
    MalformedDatagram,
    OscMessage,
    parse_datagram,
)

pytest.importorskip("pythonosc")

from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder  # noqa: E402
from pythonosc.osc_message import OscMessage as PythonOscMessage  # noqa: E402
from pythonosc.osc_message_builder import OscMessageBuilder  # noqa: E402

addresses = st.lists(st.text("abcxyz019_", min_size=1, max_size=8), min_size=1, max_size=4).map(
    lambda parts: "/" + "/".join(parts)
)
arguments = st.lists(
    st.one_of(
        st.tuples(st.integers(-(2**31), 2**31 - 1), st.just("i")),
        st.tuples(st.integers(-(2**63), 2**63 - 1), st.just("h")),
        st.tuples(st.floats(allow_nan=False), st.just("d")),
        st.tuples(st.floats(width=32, allow_nan=False), st.just("f")),
        st.tuples(st.text("abc /.-", max_size=9), st.just("s")),
        st.tuples(st.binary(min_size=1, max_size=9), st.just("b")),  # python-osc builds no empty blob
        st.tuples(st.booleans(), st.none()),
    ),
    max_size=6,
)


def build(address, args):
    builder = OscMessageBuilder(address)
    for value, kind in args:
        builder.add_arg(value, kind)
    return builder.build().dgram


@settings(max_examples=200, deadline=None)
@given(addresses, arguments)
def test_a_message_parses_as_python_osc_reads_it(address, args):
    dgram = build(address, args)
    oracle = PythonOscMessage(dgram)
    assert parse_datagram(dgram) == [OscMessage(oracle.address, tuple(oracle.params))]


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(addresses, arguments), min_size=1, max_size=5), st.integers(1, 3))
def test_nested_bundles_yield_every_message_in_order(contents, depth):
    messages = [build(a, args) for a, args in contents]
    bundle = OscBundleBuilder(IMMEDIATELY)
    for m in messages:
        bundle.add_content(PythonOscMessage(m))
    packet = bundle.build()
    for _ in range(depth - 1):
        outer = OscBundleBuilder(IMMEDIATELY)
        outer.add_content(packet)
        packet = outer.build()
    expected = [OscMessage(o.address, tuple(o.params)) for o in map(PythonOscMessage, messages)]
    assert parse_datagram(packet.dgram) == expected


def bundle_of(*elements):
    return b"#bundle\x00" + bytes(8) + b"".join(struct.pack(">i", len(e)) + e for e in elements)


@pytest.mark.parametrize(
    ("dgram", "kind"),
    [
        (b"#bundle\x00" + bytes(8) + struct.pack(">i", -4) + bytes(20), "bundle element size"),
        (bundle_of(b"/a\x00\x00,i\x00\x00\x00\x00\x00\x01")[:-1], "bundle element size"),
        (b"#bundle\x00" + bytes(8) + struct.pack(">i", 6) + bytes(8), "bundle element size"),
        (b"#bundle\x00" + bytes(4), "truncated"),
        (b"/a\x00\x00,i\x00\x00\x00\x01", "truncated"),
        (b"/a\x00\x00,z\x00\x00", "type tag"),
        (b"/a\x00\x00,b\x00\x00" + struct.pack(">i", -1), "blob size"),
        (b"no slash\x00\x00\x00\x00", "address"),
        (b"/a\x00\x00i\x00\x00\x00" + bytes(4), "type tags"),
        (b"/\xff\x00\x00", "not ASCII"),
    ],
)
def test_malformed_datagrams_name_their_kind(dgram, kind):
    with pytest.raises(MalformedDatagram) as caught:
        parse_datagram(dgram)
    assert caught.value.kind == kind


def test_nesting_and_message_counts_are_bounded():
    inner = b"/a\x00\x00,\x00\x00\x00"
    for _ in range(MAX_BUNDLE_DEPTH):
        inner = bundle_of(inner)
    assert parse_datagram(inner) == [OscMessage("/a", ())]
    with pytest.raises(MalformedDatagram, match="bundle nesting"):
        parse_datagram(bundle_of(inner))
    assert len(parse_datagram(bundle_of(*[b"/a\x00\x00"] * MAX_MESSAGES))) == MAX_MESSAGES
    with pytest.raises(MalformedDatagram, match="too many messages"):
        parse_datagram(bundle_of(*[b"/a\x00\x00"] * (MAX_MESSAGES + 1)))


def mutated(data, edits):
    out = bytearray(data)
    for position, value in edits:
        if out:
            out[position % len(out)] = value
    return bytes(out)


hostile = st.one_of(
    st.binary(max_size=200),
    st.binary(max_size=120).map(lambda b: b"#bundle\x00" + b),
    st.tuples(
        st.lists(st.tuples(addresses, arguments), min_size=1, max_size=3),
        st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 255)), max_size=6),
        st.integers(0, 400),
    ).map(lambda t: mutated(bundle_of(*[build(a, args) for a, args in t[0]]), t[1])[: t[2]]),
)


def check_hostile(dgram):
    try:
        messages = parse_datagram(dgram)
    except MalformedDatagram as exc:
        assert exc.kind and exc.detail
        return
    # Whatever parses is within the bounds, and made only of what the datagram holds.
    assert len(messages) <= min(MAX_MESSAGES, max(1, len(dgram) // 4))
    assert all(m.address.startswith("/") for m in messages)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(hostile)
def test_hostile_datagrams_parse_or_are_refused_never_anything_else(dgram):
    check_hostile(dgram)


@pytest.mark.slow
@settings(max_examples=20_000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(hostile)
def test_hostile_datagrams_longer_run(dgram):
    check_hostile(dgram)
