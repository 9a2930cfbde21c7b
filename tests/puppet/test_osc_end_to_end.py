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


def run_sender_against_player(folder):
    """One run: ``player puppet`` for 4 s, the sender for 1.5 s; (the sender's lines, the summary, the log rows)."""
    folder.mkdir()
    port = free_udp_port()
    rig = folder / "rig.yaml"
    rig.write_text(RIG.format(port=port))
    log = folder / "live.csv"
    player = subprocess.Popen(
        [sys.executable, "-m", "player", "puppet", str(rig), "--duration", "4", "--log", str(log)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # Started beside the player and told to go once it listens: its own start-up (seconds on a loaded
    # machine) is not taken out of the player's 4 s.
    sender = subprocess.Popen(
        [sys.executable, str(SENDER), str(port), "1.5", "100", "sine", "--on-go"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        wait_for_line(sender.stderr, "ready", timeout=60)
        wait_for_line(player.stderr, "listening: osc", timeout=60)
        sent_out, sent_err = sender.communicate("go\n", timeout=60)
        assert sender.returncode == 0, sent_err
        out, err = player.communicate(timeout=120)
    finally:
        for process in (sender, player):
            if process.poll() is None:
                process.kill()
    assert player.returncode == 0, err
    with log.open() as f:
        rows = list(csv.DictReader(f))
    return sent_out.split(), out, rows


def steady_rows(rows, step):
    """The rows with input whose ticks, for a while before, each took about one new message.

    On a loaded machine the sender, the player's receiving thread or its loop is descheduled: the log then
    shows ticks that took no new message (the input repeats) and then one that took a backlog (the input jumps
    several messages' worth, ``step`` being the largest step between two messages sent), or ticks missed (its
    ``t`` jumps). The safety filter brings the command after such an upset of n messages' worth at the limits
    (the speed limit is 1.6 times the input's fastest): tracking is judged from 0.3 s + 3 n ticks after it. A
    tick now and then taking none or two is the ordinary jitter of two 100 Hz clocks.
    """
    live = [(float(r["t"]), float(r["elbow.input"]), r) for r in rows if r["elbow.input"]]
    dt = float(rows[1]["t"]) - float(rows[0]["t"])
    upsets = []  # (when, how long until steady again)
    repeats = 0
    for (t0, q0, _), (t1, q1, _) in zip(live, live[1:], strict=False):
        repeats = repeats + 1 if q1 == q0 else 0
        messages = max(abs(q1 - q0) / step, (t1 - t0) / dt, repeats)
        if messages > 2.5 or repeats >= 2:
            upsets.append((t1, 0.3 + 3 * messages * dt))
    return [r for t, _, r in live if not any(0.0 <= t - u < settle for u, settle in upsets)]


def test_osc_sender_process_drives_the_sim_arm(tmp_path):
    pytest.importorskip("pythonosc")
    for attempt in range(3):  # a machine loaded all along leaves no steady ticks to judge tracking on: again
        sent, out, rows = run_sender_against_player(tmp_path / str(attempt))
        values = [float(line.split(",")[1]) for line in sent]
        step = max(abs(b - a) for a, b in zip(values, values[1:], strict=False)) * math.radians(90)
        began = next(float(r["t"]) for r in rows if r["elbow.input"])
        settled = [r for r in steady_rows(rows, step) if float(r["t"]) >= began + 0.5]  # after the transition
        if len(settled) >= 10:
            break
    mapped = {round(math.radians(30 + 90 * v), 12) for v in values}
    inputs = [float(r["elbow.input"]) for r in rows if r["elbow.input"]]
    lines = [
        line for line in out.splitlines() if line.startswith("elbow") and "osc:/" in line
    ]  # its channel row
    received, rejected, losses = (int(x) for x in lines[0].split()[2:5])
    # Every logged input is exactly a value that was sent (doubles, mapped), and most of them arrived (counted
    # by the player as it took them: a tick that came late takes several and logs the last one).
    assert inputs and all(round(x, 12) in mapped for x in inputs)
    assert received > 0.5 * len(values) and received >= len(set(inputs)) and rejected == 0
    # Input stopped: the elbow holds the last value received, and the run ends at rest there.
    last_input = inputs[-1]
    assert float(rows[-1]["elbow.command"]) == pytest.approx(last_input, abs=1e-9)
    assert float(rows[-1]["elbow.measured"]) == pytest.approx(last_input, abs=math.radians(3))
    # The commands followed the input while it was live (within the transition and one tick), on steady ticks.
    assert len(settled) >= 10, f"in 3 runs the input was steady on only {len(settled)} ticks"
    pairs = [(float(r["elbow.input"]), float(r["elbow.command"])) for r in settled]
    assert max(abs(i - c) for i, c in pairs) < math.radians(2)
    # The summary counts what was received, lost and ignored: a loss each time the log's input went empty (the
    # channel had no message for its timeout), the last one when the input stopped. (More than one when the
    # sender or the player's receiving thread was descheduled that long.)
    assert "elbow" in out and "ignored on osc: 1 message(s)" in out
    has_input = [bool(r["elbow.input"]) for r in rows]
    dropouts = sum(a and not b for a, b in zip(has_input, has_input[1:], strict=False))
    assert losses == dropouts >= 1 and not has_input[-1]
    assert "1 control messages" in out
