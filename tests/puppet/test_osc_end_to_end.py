"""A real OSC sender process drives `player puppet` on the simulated arm."""

import csv
import math
import selectors
import socket
import subprocess
import sys
from pathlib import Path

import pytest

SENDER = Path(__file__).with_name("osc_sender.py")

RIG = """\
version: 1
inputs:
  osc: {{port: {port}, host: 127.0.0.1}}
channels:
  elbow:
    source: osc:/arm/elbow
    range: [0, 1]
    to: [30, 120]
    filter: none
    on_loss: hold
    timeout_s: 0.3
"""


def free_udp_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_line(stream, text, timeout):
    sel = selectors.DefaultSelector()
    sel.register(stream, selectors.EVENT_READ)
    seen = []
    while sel.select(timeout):
        line = stream.readline()
        if not line:
            break
        seen.append(line)
        if text in line:
            return seen
    raise AssertionError(f"no {text!r} from the player within {timeout} s; got {seen}")


def test_osc_sender_process_drives_the_sim_arm(tmp_path):
    pytest.importorskip("pythonosc")
    port = free_udp_port()
    rig = tmp_path / "rig.yaml"
    rig.write_text(RIG.format(port=port))
    log = tmp_path / "live.csv"
    player = subprocess.Popen(
        [sys.executable, "-m", "player", "puppet", str(rig), "--duration", "4", "--log", str(log)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        wait_for_line(player.stderr, "listening: osc", timeout=60)
        sent = subprocess.run(
            [sys.executable, str(SENDER), str(port), "1.5", "100"], capture_output=True, text=True, timeout=60
        )
        assert sent.returncode == 0, sent.stderr
        out, err = player.communicate(timeout=120)
    finally:
        if player.poll() is None:
            player.kill()
    assert player.returncode == 0, err
    values = [float(line.split(",")[1]) for line in sent.stdout.split()]
    mapped = {round(math.radians(30 + 90 * v), 12) for v in values}
    with log.open() as f:
        rows = list(csv.DictReader(f))
    inputs = [float(r["elbow.input"]) for r in rows if r["elbow.input"]]
    # Every logged input is exactly a value that was sent (doubles, mapped), and most of them arrived.
    assert inputs and all(round(x, 12) in mapped for x in inputs)
    assert len(set(inputs)) > 0.5 * len(values)
    # Input stopped: the elbow holds the last value received, and the run ends at rest there.
    last_input = inputs[-1]
    assert float(rows[-1]["elbow.command"]) == pytest.approx(last_input, abs=1e-9)
    assert float(rows[-1]["elbow.measured"]) == pytest.approx(last_input, abs=math.radians(3))
    # The commands followed the input while it was live (within the transition and one tick).
    live = [(float(r["elbow.input"]), float(r["elbow.command"])) for r in rows if r["elbow.input"]]
    settled = live[len(live) // 2 :]
    assert max(abs(i - c) for i, c in settled) < math.radians(2)
    # The summary counts what was received, lost and ignored.
    assert "elbow" in out and "ignored on osc: 1 message(s)" in out
    lines = [
        line for line in out.splitlines() if line.startswith("elbow") and "osc:/" in line
    ]  # its channel row
    received, rejected, losses = (int(x) for x in lines[0].split()[2:5])
    assert received >= len(set(inputs)) and rejected == 0 and losses == 1
    assert "1 control messages" in out
