"""OscInput on loopback: float32, double and int arguments, bundles, garbage, a port in use."""

import socket
import time

import pytest

pytest.importorskip("pythonosc")

from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder  # noqa: E402
from pythonosc.osc_message_builder import OscMessageBuilder  # noqa: E402

from player.errors import InputError  # noqa: E402
from player.puppet.osc_input import OscInput  # noqa: E402


def message(address, value, kind):
    builder = OscMessageBuilder(address)
    builder.add_arg(value, kind)
    return builder.build()


def poll_until(source, n, timeout=5.0):
    events = []
    deadline = time.monotonic() + timeout
    while len(events) < n and time.monotonic() < deadline:
        events += source.poll()
        time.sleep(0.001)
    return events


def test_numbers_bundles_and_garbage():
    source = OscInput(port=0)
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as out:
            target = ("127.0.0.1", source.port)
            out.sendto(message("/a", 0.1, "f").dgram, target)
            out.sendto(message("/a", 4067.8496, "d").dgram, target)
            out.sendto(message("/b", 7, "i").dgram, target)
            bundle = OscBundleBuilder(IMMEDIATELY)
            bundle.add_content(message("/c", 1.0, "d"))
            bundle.add_content(message("/d", 2.0, "d"))
            out.sendto(bundle.build().dgram, target)
            out.sendto(b"\x00garbage", target)
            events = poll_until(source, 5)
        assert [e.address for e in events] == ["osc:/a", "osc:/a", "osc:/b", "osc:/c", "osc:/d"]
        assert events[0].values[0] == pytest.approx(0.1, abs=1e-7)  # float32
        assert events[1].values[0] == 4067.8496  # a double arrives exactly
        assert events[2].values == (7,)
        time.sleep(0.05)
        assert source.poll() == []
        assert source.malformed == 1
    finally:
        source.close()
    source.close()  # idempotent


def test_port_in_use_is_bad_input():
    first = OscInput(port=0)
    try:
        with pytest.raises(InputError, match="cannot listen on UDP"):
            OscInput(port=first.port)
    finally:
        first.close()
