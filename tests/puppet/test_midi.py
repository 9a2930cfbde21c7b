"""MIDI from bytes (always), and through JACK virtual ports where a JACK server can run."""

import shutil

import pytest

from player.playback.clock import FakeClock
from player.puppet import PuppetOptions, PuppetRun, parse_rig
from tests.conftest import LagServo, make_robot

pytest.importorskip("mido")

from player.puppet.midi_input import MidiParser  # noqa: E402


def cc(ch, num, value):
    return bytes([0xB0 | (ch - 1), num, value])


def test_control_change_and_notes():
    p = MidiParser()
    events = p.feed_bytes(cc(1, 7, 127) + cc(16, 1, 0) + bytes([0x92, 60, 64, 0x82, 60, 10]))
    assert [e.address for e in events] == ["midi:cc/1/7", "midi:cc/16/1", "midi:note/3/60", "midi:note/3/60"]
    assert [e.values[0] for e in events] == [1.0, 0.0, pytest.approx(64 / 127), 0.0]


def test_partial_messages_are_completed_by_the_next_bytes():
    p = MidiParser()
    assert p.feed_bytes(bytes([0xB0, 7])) == []
    (event,) = p.feed_bytes(bytes([100]))
    assert (event.address, event.values[0]) == ("midi:cc/1/7", pytest.approx(100 / 127))


def test_14_bit_pairs_only_when_asked_for():
    p = MidiParser(wanted=["midi:cc14/2/1"])
    msb, lsb = 0x40, 0x05
    events = p.feed_bytes(cc(2, 1, msb) + cc(2, 33, lsb))
    assert [e.address for e in events] == ["midi:cc14/2/1", "midi:cc14/2/1"]
    assert events[-1].values[0] == pytest.approx(((msb << 7) | lsb) / 16383)
    assert p.feed_bytes(cc(2, 1, 127) + cc(2, 33, 127))[-1].values[0] == 1.0
    # Not asked for: plain 7-bit controls.
    assert MidiParser().feed_bytes(cc(2, 33, 64))[0].address == "midi:cc/2/33"


def test_other_messages_are_ignored_and_counted_by_the_loop():
    class BytesInput:
        name = "midi"

        def __init__(self, clock, script):
            self.parser = MidiParser()
            self.clock, self.script = clock, list(script)

        def poll(self):
            due = [data for t, data in self.script if t <= self.clock.now()]
            self.script = [(t, d) for t, d in self.script if t > self.clock.now()]
            return [e for data in due for e in self.parser.feed_bytes(data)]

        def close(self):
            pass

    rig = parse_rig(
        {
            "version": 1,
            "inputs": {"midi": {"virtual": "x"}},
            "channels": {"j0": {"source": "midi:cc/1/7", "range": [0, 1], "to": [0, 40], "filter": "none"}},
        },
        "<test>",
    )
    robot = make_robot(3)
    clock = FakeClock()
    script = [(0.1 * k, cc(1, 7, 100)) for k in range(20)] + [
        (0.5, bytes([0xE0, 0, 64])),
        (0.6, bytes([0xF8])),
    ]
    loop = PuppetRun(
        rig, robot, LagServo(robot, 0.01), clock, [BytesInput(clock, script)], PuppetOptions(duration=2.0)
    )
    summary = loop.run()
    assert summary.ignored == {"midi": 2}  # a pitch bend and a clock tick
    assert summary.channels[0].received == 20
    import math

    assert math.degrees(loop.telemetry.commands[-1][0]) == pytest.approx(40 * 100 / 127, abs=1e-6)


@pytest.mark.skipif(
    shutil.which("jackd") is None, reason="jackd (apt jackd2) is not installed: no JACK virtual MIDI ports"
)
def test_jack_virtual_port_round_trip():
    pytest.importorskip("rtmidi", reason="python-rtmidi is not installed")
    import subprocess
    import time

    import mido

    from player.puppet.midi_input import MidiInput

    server = subprocess.Popen(
        ["jackd", "--no-realtime", "-d", "dummy"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    try:
        time.sleep(1.0)
        mido.set_backend("mido.backends.rtmidi/UNIX_JACK")
        source = MidiInput(virtual="puppet-test")
        with mido.open_output("puppet-test") as out:
            for v in (10, 20, 30):
                out.send(mido.Message("control_change", channel=0, control=7, value=v))
            deadline = time.monotonic() + 2.0
            got = []
            while time.monotonic() < deadline and len(got) < 3:
                got += source.poll()
                time.sleep(0.01)
        source.close()
        # Delivery through JACK can drop messages on xruns: check order and the latest value, not counts.
        values = [e.values[0] for e in got]
        assert values == sorted(values) and values[-1] == pytest.approx(30 / 127)
    finally:
        server.terminate()
        server.wait(timeout=10)
