"""`player calibrate`: the table, lag_s written into a copy of the robot file, --dry-run, the shipped file kept."""

from __future__ import annotations

import re

from player.cli import main
from player.robot import configs_dir, default_robot_path, load_robot

SHIPPED = (configs_dir() / "robots" / "sim_arm.yaml").read_text()
SCENE = str(configs_dir().parent / "sim" / "scene.xml")


def _uncalibrated_copy(tmp_path):
    """The shipped arm with no lag_s, the last joint as a flow mapping, and the model path made absolute."""
    text = re.sub(r"\n    lag_s: [0-9.]+", "", SHIPPED)
    text = text.replace("package://sim/scene.xml", str(load_robot().model_path))
    text = re.sub(
        r"  wrist_yaw:\n    limits: (\{[^}]*\})\n    home: 0\n    servo: (\{[^}]*\})\n",
        r"  wrist_yaw: {limits: \1, home: 0, servo: \2}  # flow\n",
        text,
    )
    path = tmp_path / "arm.yaml"
    path.write_text(text)
    return path


def test_calibrate_writes_lags_within_ten_percent_and_keeps_the_comments(tmp_path, capsys):
    path = _uncalibrated_copy(tmp_path)
    before = path.read_text()
    assert "wrist_yaw: {limits:" in before and "lag_s:" not in before
    assert main(["calibrate", "--robot", str(path), "--joints", "shoulder,wrist_yaw"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^shoulder\s+4[0-9.]+\s+-\s+\+1\.[0-9]+ deg\s+8\.00 deg\s+4$", out, re.M), out
    after = path.read_text()
    comments = [line for line in before.splitlines() if line.lstrip().startswith("#")]
    assert all(line in after.splitlines() for line in comments)
    assert "  wrist_yaw: {lag_s: 0.0" in after and after.rstrip().endswith("# flow")
    robot = load_robot(path)
    shipped = load_robot()
    for name in ("shoulder", "wrist_yaw"):
        measured, reference = robot.joint(name).lag_s, shipped.joint(name).lag_s
        assert measured is not None and reference is not None
        assert abs(measured - reference) <= 0.1 * reference
    assert robot.uncalibrated == ("base", "elbow", "wrist_pitch", "wrist_roll")


def test_dry_run_prints_and_writes_nothing(tmp_path, capsys):
    path = _uncalibrated_copy(tmp_path)
    before = path.read_bytes()
    assert main(["calibrate", "--robot", str(path), "--joints", "base", "--dry-run", "--cycles", "2"]) == 0
    assert "robot file not changed (--dry-run)" in capsys.readouterr().out
    assert path.read_bytes() == before


def test_the_shipped_robot_file_is_never_rewritten(capsys):
    before = default_robot_path().read_bytes()
    assert main(["calibrate", "--joints", "wrist_roll", "--cycles", "1"]) == 0
    assert "shipped robot file is not rewritten" in capsys.readouterr().out
    assert default_robot_path().read_bytes() == before


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["calibrate", "--joints", "elbo"]) == 2
    err = capsys.readouterr().err
    assert "elbo" in err and "elbow" in err and "Traceback" not in err
    assert main(["calibrate", "--frequency", "50"]) == 2
    assert "frequency" in capsys.readouterr().err


def test_lead_auto_on_an_uncalibrated_robot_points_to_calibrate(tmp_path, capsys):
    path = _uncalibrated_copy(tmp_path)
    nod = str(configs_dir() / "animations" / "nod.yaml")
    assert main(["play", nod, "--robot", str(path), "--fast", "--quiet", "--lead", "auto"]) == 2
    assert f"player calibrate --robot {path}" in capsys.readouterr().err


def test_calibrate_over_the_emulated_bus_writes_the_lag_the_bus_path_adds_to(tmp_path, capsys):
    """Over the bus the servo's lag is the simulated one plus what the path adds (wire time, 2 ms physics steps)."""
    from sim.bus.testing import start_emulator

    path = _uncalibrated_copy(tmp_path)
    with start_emulator() as emu:
        args = ["calibrate", "--robot", str(path), "--backend", "dynamixel", "--port", emu.port]
        assert main([*args, "--joints", "wrist_roll", "--cycles", "2", "--hold", "0.6"]) == 0
    measured = load_robot(path).joint("wrist_roll").lag_s
    reference = load_robot().joint("wrist_roll").lag_s
    assert measured is not None and reference is not None
    out = capsys.readouterr().out
    assert "lag_s written to" in out
    # The bus path never makes the servo faster; on a quiet run it adds at most 10 ms (wire time, 2 ms physics
    # steps). A run the command says was disturbed (late ticks, failed or late reads: a busy host) may add more,
    # and is then bounded by the lower side only.
    assert reference - 0.001 <= measured, (measured, reference)
    if "note: the measurement was disturbed" not in out:
        assert measured <= reference + 0.010, (measured, reference, out)


def test_ctrl_c_stops_smoothly_writes_nothing_and_exits_130(tmp_path, capsys, monkeypatch):
    import os
    import signal

    from player.playback import clock

    class InterruptedClock(clock.FakeClock):
        """Sends this process SIGINT once the simulated run reaches 3 s (the first joint's sine)."""

        def sleep_until(self, deadline: float) -> None:
            if self.now() < 3.0 <= deadline:
                os.kill(os.getpid(), signal.SIGINT)
            super().sleep_until(deadline)

    monkeypatch.setattr(clock, "FakeClock", InterruptedClock)
    path = _uncalibrated_copy(tmp_path)
    before = path.read_bytes()
    assert main(["calibrate", "--robot", str(path), "--joints", "base,elbow"]) == 130
    captured = capsys.readouterr()
    assert "stopped early; the robot file was not changed" in captured.err
    assert path.read_bytes() == before


def test_calibrate_over_a_bus_refuses_a_rate_the_wire_cannot_carry_before_the_port(capsys, tmp_path):
    from player.cli import main

    robot = tmp_path / "arm.yaml"
    robot.write_text(SHIPPED)
    code = main(
        [
            "calibrate",
            "--robot",
            str(robot),
            "--backend",
            "dynamixel",
            "--port",
            "/dev/nonexistent-x",
            "--baud",
            "57600",
        ]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert "highest rate that fits is 32 Hz" in err and "/dev/nonexistent-x" not in err
    assert robot.read_text() == SHIPPED


def test_an_unknown_joint_names_the_option_and_lists_the_joints_before_anything_runs(tmp_path, capsys):
    path = _uncalibrated_copy(tmp_path)
    before = path.read_text()
    for robot in (["--robot", str(path)], []):  # a user's file (would be written) and the shipped one
        assert main(["calibrate", *robot, "--joints", "elbow,shouldr"]) == 2
        out, err = capsys.readouterr()
        assert out == ""  # nothing started
        assert err.count("\n") == 1
        assert (
            "--joints: unknown joint 'shouldr'; expected one of: base, shoulder, elbow, wrist_pitch, wrist_roll, "
            "wrist_yaw" in err
        )
        assert "joints.shouldr" not in err and str(path) not in err
    assert path.read_text() == before
