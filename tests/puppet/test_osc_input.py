"""OscInput on loopback: float32, double and int arguments, bundles, garbage, a port in use."""

import socket
import struct
import threading
import time
import warnings

import pytest

pytest.importorskip("pythonosc")

from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder  # noqa: E402
from pythonosc.osc_message_builder import OscMessageBuilder  # noqa: E402

from player.errors import InputError, PlayerWarning  # noqa: E402
from player.puppet.input_event import InputEvent  # noqa: E402
from player.puppet.osc_input import MAX_EVENTS_PER_POLL, OscInput  # noqa: E402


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
            with pytest.warns(PlayerWarning, match="malformed datagram"):
                events = poll_until(source, 5)
                time.sleep(0.05)
                events += source.poll()
        assert [e.address for e in events] == ["osc:/a", "osc:/a", "osc:/b", "osc:/c", "osc:/d"]
        assert events[0].values[0] == pytest.approx(0.1, abs=1e-7)  # float32
        assert events[1].values[0] == 4067.8496  # a double arrives exactly
        assert events[2].values == (7,)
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


#: The 40-byte bundle of issue 22: its one element claims a size of -4 (python-osc 1.10.2 loops on it forever).
NEGATIVE_SIZE_BUNDLE = b"#bundle\x00" + bytes(8) + struct.pack(">i", -4) + b"/a\x00\x00,d\x00\x00" + bytes(12)


@pytest.mark.timeout(20)
def test_a_bundle_with_a_negative_element_size_is_refused_and_later_messages_still_arrive():
    assert len(NEGATIVE_SIZE_BUNDLE) == 40
    source = OscInput(port=0)
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as out:
            target = ("127.0.0.1", source.port)
            out.sendto(NEGATIVE_SIZE_BUNDLE, target)
            out.sendto(NEGATIVE_SIZE_BUNDLE, target)
            out.sendto(message("/a", 0.25, "d").dgram, target)
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                events = poll_until(source, 1)
                events += source.poll()
        assert events == [InputEvent("osc:/a", (0.25,))]
        assert source.malformed_kinds == {"bundle element size": 2}
        # One warning for the kind, not one per datagram.
        shown = [str(w.message) for w in caught if issubclass(w.category, PlayerWarning)]
        assert len(shown) == 1 and "element size -4" in shown[0]
    finally:
        source.close()


def test_polling_happens_off_the_callers_thread():
    """poll() never parses: a datagram is parsed by the reader thread, poll only takes the queue."""
    source = OscInput(port=0)
    try:
        seen = []
        original = source.take

        def spy(data):
            seen.append(threading.current_thread())
            original(data)

        source.take = spy
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as out:
            out.sendto(message("/a", 1.0, "d").dgram, ("127.0.0.1", source.port))
            poll_until(source, 1)
        assert seen and all(t is not threading.current_thread() for t in seen)
    finally:
        source.close()


def test_a_flood_is_capped_per_poll_and_the_newest_messages_win():
    source = OscInput(port=0)
    try:
        n = 10 * MAX_EVENTS_PER_POLL
        for k in range(n // 4):  # bundles of four messages each
            bundle = OscBundleBuilder(IMMEDIATELY)
            for i in range(4):
                bundle.add_content(message("/a", float(4 * k + i), "d"))
            source.take(bundle.build().dgram)
        events = source.poll()
        assert len(events) == MAX_EVENTS_PER_POLL
        assert [e.values[0] for e in events] == [float(v) for v in range(n - MAX_EVENTS_PER_POLL, n)]
        assert source.dropped == n - MAX_EVENTS_PER_POLL
        assert source.poll() == []
    finally:
        source.close()


def test_the_live_loop_handles_at_most_the_cap_per_tick_in_a_flood():
    """Per tick, the loop's input work is bounded whatever the sender does; the summary counts what was refused."""
    from player.playback.clock import FakeClock
    from player.puppet import PuppetOptions, PuppetRun, parse_rig
    from tests.conftest import LagServo, make_robot

    robot = make_robot(1)
    rig = parse_rig(
        {"version": 1, "inputs": {"osc": {}}, "channels": {"j0": {"source": "osc:/a", "to": [-45, 45]}}},
        "<test>",
    )
    osc = OscInput(port=0)
    handled = []

    class Counting:
        name = "osc"
        malformed_kinds = osc.malformed_kinds

        def poll(self):
            events = osc.poll()
            handled.append(len(events))
            return events

        def close(self):
            osc.close()

        @property
        def dropped(self):
            return osc.dropped

    def flood(loop):
        for _ in range(3 * MAX_EVENTS_PER_POLL):
            osc.take(message("/a", 0.5, "d").dgram)
        osc.take(NEGATIVE_SIZE_BUNDLE)

    clock = FakeClock()
    loop = PuppetRun(
        rig, robot, LagServo(robot, 0.01), clock, [Counting()], PuppetOptions(duration=0.2), on_tick=flood
    )
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            summary = loop.run()
    finally:
        osc.close()
    # Each tick polls once (the last one polls, then ends without a send); none takes more than the cap.
    assert len(handled) == summary.ticks + 1 and max(handled) == MAX_EVENTS_PER_POLL
    assert summary.channels[0].received == sum(handled)
    assert summary.dropped == {"osc": summary.ticks * 3 * MAX_EVENTS_PER_POLL - sum(handled)}
    assert summary.malformed == {"osc": {"bundle element size": summary.ticks}}


def test_an_empty_host_is_refused_naming_the_field():
    with pytest.raises(InputError, match="inputs.osc.host: expected an address"):
        OscInput(port=0, host="", source="rig.yaml")
