"""The README's Scripting section runs: each block as it is printed there, on the sim or the emulated bus."""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from player import configs_dir, load_animation, load_robot

README = Path(__file__).resolve().parents[1] / "README.md"
ROOT = README.parent


def readme_python_block(heading: str) -> str:
    """The first python block under the heading ``heading`` of the README's Scripting section."""
    text = README.read_text()
    text = text[text.index("\n## Scripting\n") :]
    match = re.search(rf"^### {re.escape(heading)}\n", text, re.M)
    assert match, f"no heading {heading!r} in README.md"
    block = re.search(r"```python\n(.*?)```", text[match.end() :], re.S)
    assert block, f"no python block under {heading!r}"
    return block.group(1)


def _lines(code: str) -> int:
    return len([line for line in code.splitlines() if line.strip() and not line.strip().startswith("#")])


def test_the_servo_script_refuses_a_rate_the_wire_cannot_carry_and_stops_smoothly_on_ctrl_c(tmp_path):
    """Under 15 lines: plan, the refusal, lead auto on the emulated bus, Ctrl-C as the smooth stop (exit 130)."""
    from sim.bus.testing import start_emulator

    code = readme_python_block("On servos: the wire's limit, the lead, Ctrl-C")
    assert _lines(code) < 15, code
    robot = load_robot()
    assert not robot.uncalibrated  # the shipped arm has its lag_s: lead auto applies
    script = tmp_path / "script.py"
    script.write_text(code)
    with start_emulator() as emulator:
        process = subprocess.Popen(
            [sys.executable, str(script), str(robot.source), emulator.port],
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
        )
        try:
            # Ctrl-C once the arm is playing (torque on, then moving), as the emulator measured it, whatever the load.
            deadline = time.monotonic() + 120
            start = None
            while time.monotonic() < deadline and process.poll() is None:
                if start is None:
                    if all(emulator.register(i, "torque_enable") for i in (1, 2, 3, 4, 5, 6)):
                        start = emulator.joint_positions()
                else:
                    now = emulator.joint_positions()
                    if max(abs(now[name] - start[name]) for name in start) > math.radians(3):
                        break
                time.sleep(0.05)
            assert process.poll() is None, process.communicate()
            process.send_signal(signal.SIGINT)
            out, err = process.communicate(timeout=120)
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()
    assert process.returncode == 130, (out, err)
    refusals = [line for line in out.splitlines() if line.startswith("refused:")]
    assert (
        len(refusals) == 1 and refusals[0].startswith("refused: rate: ") and "highest rate" in refusals[0]
    ), out
    ticks = int(re.search(r"(\d+) ticks, stopped early: True", out).group(1))
    assert ticks < load_animation(configs_dir() / "animations" / "wave.yaml").duration * 100  # cut short
    assert "Traceback" not in err, err


def test_the_puppet_script_runs_the_live_channels_on_the_loop(capsys):
    code = readme_python_block("Puppeteering")
    exec(compile(code, "README.md", "exec"), {})
    out = capsys.readouterr().out
    live, events = map(int, re.search(r"(\d+) live ticks, (\d+) tracking events", out).groups())
    # 1 s at 100 Hz (fewer when the host missed ticks), no input: the arm holds where it stood, nothing trips.
    assert 0 < live <= 101 and events == 0


def test_the_render_script_writes_the_frames_it_says(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    exec(compile(readme_python_block("Rendering a preview"), "README.md", "exec"), {})
    frames, width, height = map(
        int, re.search(r"(\d+) frames, (\d+)x(\d+)", capsys.readouterr().out).groups()
    )
    written = sorted((tmp_path / "frames").glob("frame_*.png"))
    assert frames == len(written) == 10  # 1 s at 10 fps
    assert (width, height) == (640, 360)


def test_the_doctor_script_checks_the_emulated_bus_and_passes(tmp_path):
    from sim.bus.testing import start_emulator

    script = tmp_path / "doctor.py"
    script.write_text(readme_python_block("Checking a bus"))
    with start_emulator() as emulator:
        done = subprocess.run(
            [sys.executable, str(script), str(load_robot().source), emulator.port],
            capture_output=True,
            text=True,
            timeout=300,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
        )
    lines = done.stdout.splitlines()
    statuses = [line.split()[0] for line in lines]
    # Every servo found, every check passed; only the round trips are measured on this host, and on a busy one
    # their lost cycles may fail them, as counted in their own line. The exit code is the report's verdict.
    failed = [line for line, status in zip(lines, statuses, strict=True) if status == "FAIL"]
    assert all(line.startswith("FAIL round trip:") and " failed of " in line for line in failed), done.stdout
    assert done.returncode == (1 if failed else 0), (done.stdout, done.stderr)
    assert lines and set(statuses) <= {"ok", "warn", "info", "FAIL"}, done.stdout
    assert sum(line.startswith(" ok servo:") or line.startswith("warn servo:") for line in lines) == 6, (
        done.stdout
    )
