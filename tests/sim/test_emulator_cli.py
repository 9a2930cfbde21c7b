"""`player emulate`: option errors, the first stdout line, clean exit on SIGINT/SIGTERM."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest

from player.cli import main
from sim.bus.testing import EmulatorError, start_emulator


@pytest.mark.parametrize("spec", ["drop=2", "melt=1", "hw_error=2:melted", "remove=999"])
def test_bad_fault_spec_is_exit_2_with_one_line(spec: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["emulate", "--faults", spec]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("player emulate: error: --faults: ")


def test_bad_hand_animation_is_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 7\ntracks: {}\n")
    assert main(["emulate", "--hand", str(bad)]) == 2
    assert "bad.yaml" in capsys.readouterr().err


def test_start_emulator_reports_a_failed_start() -> None:
    with pytest.raises(EmulatorError, match="drop"):
        with start_emulator(faults="drop=5"):
            pass


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_prints_port_first_and_exits_0_on_signal(sig: signal.Signals) -> None:
    process = subprocess.Popen(
        [sys.executable, "-m", "player", "emulate"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert process.stdout is not None
        first = process.stdout.readline()
        assert first.startswith("port: /dev/pts/")
        assert Path(first.split(": ", 1)[1].strip()).exists()
        process.send_signal(sig)
        assert process.wait(timeout=20) == 0
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        process.stdout.close()  # type: ignore[union-attr]
        process.stderr.close()  # type: ignore[union-attr]


@pytest.mark.parametrize("where", ["missing/control.sock", "."])
def test_bad_control_path_is_exit_2_with_one_line(
    where: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["emulate", "--control", str(tmp_path / where)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("player emulate: error: --control: cannot listen on")
