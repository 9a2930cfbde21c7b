"""SineSender with a fake clock: message k waits for t0 + k/rate and carries the sine at that scheduled time."""

import math
import socket

import pytest

pytest.importorskip("pythonosc")

from pythonosc.osc_message import OscMessage  # noqa: E402

from player.errors import OptionError  # noqa: E402
from player.puppet.sine_sender import Sine, SineSender  # noqa: E402


class LateClock:
    """A fake clock that records every deadline and wakes up a random-looking bit late (jitter)."""

    def __init__(self) -> None:
        self.t = 50.0
        self.deadlines: list[float] = []

    def now(self) -> float:
        return self.t

    def sleep_until(self, deadline: float) -> None:
        self.deadlines.append(deadline)
        self.t = max(self.t, deadline) + 0.003 * ((len(self.deadlines) * 7) % 5)


@pytest.fixture
def receiver():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(2.0)
    yield sock
    sock.close()


def test_deadlines_are_absolute_and_values_follow_the_schedule_not_the_jitter(receiver):
    clock = LateClock()
    port = receiver.getsockname()[1]
    with SineSender(
        "/arm/base", 3.0, (-0.5, 2.0), rate_hz=40.0, seconds=0.5, port=port, clock=clock
    ) as sender:
        assert sender.run() == 20
    assert clock.deadlines == [50.0 + k / 40.0 for k in range(20)]  # t0 + k/rate: no drift from the jitter
    values = [OscMessage(receiver.recv(256)).params[0] for _ in range(20)]
    expected = [0.75 + 1.25 * math.sin(2 * math.pi * 3.0 * k / 40.0) for k in range(20)]
    assert values == pytest.approx(expected, abs=1e-6)  # float32 on the wire


def test_the_sine_starts_in_the_middle_going_up_and_spans_the_range():
    sine = Sine(0.2, 0.0, 1.0)
    assert sine.value(0.0) == 0.5 and sine.value(0.1) > 0.5
    assert sine.value(1.25) == pytest.approx(1.0) and sine.value(3.75) == pytest.approx(0.0)


@pytest.mark.parametrize(
    ("options", "field"),
    [
        ({"sine_hz": 0.0}, "sine_hz"),
        ({"sine_hz": 25.0}, "sine_hz"),  # half of the 50 Hz rate: aliases
        ({"sine_hz": math.nan}, "sine_hz"),
        ({"value_range": (1.0, 1.0)}, "value_range"),
        ({"value_range": (1.0, -1.0)}, "value_range"),
        ({"value_range": (0.0, math.inf)}, "value_range"),
        ({"rate_hz": 0.0}, "rate_hz"),
        ({"rate_hz": 5000.0}, "rate_hz"),
        ({"seconds": 0.0}, "seconds"),
        ({"seconds": math.inf}, "seconds"),
        ({"port": 0}, "port"),
        ({"port": 65536}, "port"),
        ({"host": "no.such.host.invalid"}, "host"),
        ({"address": "arm/base"}, "address"),
    ],
)
def test_bad_parameters_are_refused_by_name(options, field):
    arguments = {"address": "/arm/base", "sine_hz": 1.0, **options}
    with pytest.raises(OptionError) as info:
        SineSender(arguments.pop("address"), arguments.pop("sine_hz"), **arguments)
    assert info.value.field == field
