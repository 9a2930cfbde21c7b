"""`player osc-send` end to end: the datagrams a UDP socket receives, bad options, and Ctrl-C."""

from __future__ import annotations

import math
import os
import signal
import socket
import subprocess
import sys

import pytest

pytest.importorskip("pythonosc")

from pythonosc.osc_message import OscMessage  # noqa: E402

from player.cli import main  # noqa: E402


@pytest.fixture
def receiver():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    sock.bind(("127.0.0.1", 0))
    yield sock
    sock.close()


def _drain(sock: socket.socket) -> list[OscMessage]:
    sock.settimeout(0.2)
    messages = []
    while True:
        try:
            messages.append(OscMessage(sock.recv(65536)))
        except TimeoutError:
            return messages


def test_the_received_values_are_the_sine_within_the_range(receiver, capsys):
    port = receiver.getsockname()[1]
    hz, low, high, rate, seconds = 2.0, -0.5, 1.5, 100.0, 0.8
    argv = ["osc-send", "/arm/base", "--sine", str(hz), "--range", str(low), str(high)]
    code = main([*argv, "--rate", str(rate), "--seconds", str(seconds), "--port", str(port)])
    assert code == 0, capsys.readouterr().err
    messages = _drain(receiver)
    assert abs(len(messages) - rate * seconds) <= 1
    assert {m.address for m in messages} == {"/arm/base"}
    values = [m.params[0] for m in messages]
    assert all(isinstance(v, float) for v in values)
    assert low - 1e-6 <= min(values) and max(values) <= high + 1e-6
    assert min(values) < low + 0.01 and max(values) > high - 0.01  # the whole range is swept
    # Message k carries the sine at its scheduled time k/rate (loopback keeps the order).
    expected = [0.5 + 1.0 * math.sin(2 * math.pi * hz * k / rate) for k in range(len(values))]
    assert values == pytest.approx(expected, abs=1e-6)
    assert f"sent {len(messages)} messages" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("options", "flag"),
    [
        (["--sine", "0"], "--sine"),
        (["--sine", "30"], "--sine"),  # above half of the default 50 Hz rate
        (["--sine", "x"], "--sine"),
        (["--sine", "1", "--range", "1", "0"], "--range"),
        (["--sine", "1", "--range", "1"], "--range"),
        (["--sine", "1", "--rate", "-5"], "--rate"),
        (["--sine", "1", "--seconds", "0"], "--seconds"),
        (["--sine", "1", "--port", "70000"], "--port"),
        (["--sine", "1", "--host", "no.such.host.invalid"], "--host"),
        ([], "--sine"),
    ],
)
def test_a_bad_option_is_one_line_exit_2_naming_the_flag(options, flag, capsys, receiver):
    try:
        code = main(["osc-send", "/arm/base", *options])
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and flag in err and len(err.strip().splitlines()) == 1, err
    receiver.settimeout(0.05)
    with pytest.raises(TimeoutError):
        receiver.recv(64)  # nothing was sent (it would not come to this port anyway: the default is 9000)


def test_a_bad_address_is_one_line_exit_2(capsys):
    assert main(["osc-send", "arm/base", "--sine", "1"]) == 2
    err = capsys.readouterr().err
    assert "expected an OSC address such as /arm/base" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("signum", "ignored_at_start"),
    [(signal.SIGINT, False), (signal.SIGINT, True), (signal.SIGTERM, False)],
    ids=["ctrl-c", "ctrl-c, started as a background job", "sigterm"],
)
def test_ctrl_c_ends_it_with_130_and_no_traceback(receiver, signum, ignored_at_start):
    """Exit 128 + the signal, no traceback; also when started with SIGINT ignored, as a shell's background job is."""
    port = receiver.getsockname()[1]

    def ignore_sigint() -> None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)

    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "player",
            "osc-send",
            "/a",
            "--sine",
            "1",
            "--seconds",
            "60",
            "--port",
            str(port),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
        preexec_fn=ignore_sigint if ignored_at_start else None,
    )
    try:
        receiver.settimeout(30.0)
        receiver.recv(64)  # it is sending
        process.send_signal(signum)
        out, err = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 128 + signum, err
    assert "Traceback" not in err and err.strip().startswith("player osc-send: interrupted after")
    assert len(err.strip().splitlines()) == 1
