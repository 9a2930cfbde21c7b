"""`player play`, `check` and `demo` end to end on the simulated arm (fast mode), through main()."""

import csv
import math
import re
from pathlib import Path

import numpy as np
import pytest

from player.cli import main
from player.robot import configs_dir, load_robot

ROBOT = load_robot()
ANIMATIONS = configs_dir() / "animations"


def _write(tmp_path: Path, text: str, name: str = "anim.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _read_log(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


AWAY_FROM_HOME = """
version: 1
tracks:
  base: {keys: [[0, -40], [1.5, -40], [3, 30], [4, 30]]}
  elbow: {keys: [[0, 20], [2, 60], [4, 20]]}
"""


def test_play_fast_writes_the_documented_log_and_ramps_from_the_present_pose(tmp_path, capsys):
    log = tmp_path / "run.csv"
    assert main(["play", str(_write(tmp_path, AWAY_FROM_HOME)), "--fast", "--log", str(log)]) == 0
    header, data = _read_log(log)
    expected = ["t", "lateness_s"]
    for name in ROBOT.joint_names:
        expected += [f"{name}.command", f"{name}.measured"]
    assert header == expected
    t = data[:, 0]
    assert t[0] < 0, "the soft start ramp runs at negative t"
    i0 = int(np.flatnonzero(np.isclose(t, 0.0))[0])
    assert np.all(t[:i0] < 0) and np.all(np.diff(t) > 0)
    base_cmd = data[:, 2]
    assert base_cmd[0] == pytest.approx(ROBOT.joint("base").home, abs=math.radians(0.5))
    assert base_cmd[i0] == pytest.approx(math.radians(-40), abs=1e-9)
    # every step within the velocity limit, every command within the position limits
    for j, spec in enumerate(ROBOT.joints):
        cmd = data[:, 2 + 2 * j]
        assert np.all(cmd >= spec.lower - 1e-12) and np.all(cmd <= spec.upper + 1e-12)
        assert np.max(np.abs(np.diff(cmd))) <= spec.velocity_limit * 0.01 + 1e-12
    out = capsys.readouterr().out
    assert "finished:" in out and "lag ms" in out


VIOLATING = """
version: 1
tracks:
  elbow: {keys: [[0, 75], [1, 150], [2, 75]]}
"""


def test_play_refuses_a_violating_animation_before_anything_moves(tmp_path, capsys):
    log = tmp_path / "run.csv"
    code = main(["play", str(_write(tmp_path, VIOLATING)), "--fast", "--log", str(log)])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert (
        len(err) == 1 and "refusing to play" in err[0] and "elbow: position" in err[0] and "--clamp" in err[0]
    )
    assert not log.exists(), "nothing was played, so nothing was logged"


def test_play_with_clamp_keeps_every_command_within_the_limits(tmp_path, capsys):
    log = tmp_path / "run.csv"
    assert main(["play", str(_write(tmp_path, VIOLATING)), "--fast", "--clamp", "--log", str(log)]) == 0
    header, data = _read_log(log)
    j = ROBOT.joint_names.index("elbow")
    cmd = data[:, 2 + 2 * j]
    assert cmd.max() == pytest.approx(ROBOT.joint("elbow").upper, abs=1e-9)
    assert "elbow" in capsys.readouterr().err  # the clamp was reported with the joint's name


def test_check_lists_violations_and_exits_1_then_0_when_clean(tmp_path, capsys):
    assert main(["check", str(_write(tmp_path, VIOLATING))]) == 1
    out = capsys.readouterr().out
    assert "elbow: position" in out and "exceeds the limit 135.00 deg" in out
    assert main(["check", str(ANIMATIONS / "demo.yaml")]) == 0
    assert "clean" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        (
            "version: 1\ntracks:\n  knee: {keys: [[0, 0], [1, 10]]}\n",
            "tracks.knee: unknown joint 'knee'; expected one of: base",
        ),
        ("version: 1\ntracks:\n  base: {keys: [[0, 0], [1, 10]]}\n", None),
    ],
)
def test_unknown_joint_is_a_one_line_error_listing_the_robot_joints(tmp_path, capsys, text, fragment):
    code = main(["check", str(_write(tmp_path, text))])
    err = capsys.readouterr().err
    if fragment is None:
        assert code == 0
    else:
        assert code == 2 and fragment in err and len(err.strip().splitlines()) == 1


def test_bad_robot_file_is_a_one_line_error_naming_the_field(tmp_path, capsys):
    robot = (
        (configs_dir() / "robots" / "sim_arm.yaml").read_text().replace("velocity: 200", "velocity: -5", 1)
    )
    bad = _write(tmp_path, robot, "robot.yaml")  # its model is package://sim/scene.xml: found from anywhere
    code = main(["play", str(ANIMATIONS / "wave.yaml"), "--robot", str(bad), "--fast"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "robot.yaml: joints.base.limits.velocity: expected a positive number, found -5" in err[0]


def test_bad_options_are_one_line_errors(tmp_path, capsys):
    for args in (
        ["--rate", "0"],
        ["--speed", "-1"],
        ["--lead", "soon"],
        ["--backend", "dynamixel", "--fast"],
        ["--fast", "--rt-priority", "500"],
        ["--rate", "1e-300"],
        ["--rate", "1e9"],
        ["--speed", "1e-9"],
        ["--speed", "1e-320"],
        ["--loop", "1000000000"],
        ["--start", "20"],
    ):
        code = main(["play", str(ANIMATIONS / "wave.yaml"), *args])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1, args


@pytest.mark.parametrize("name", ["demo.yaml", "wave.yaml", "nod.yaml"])
def test_shipped_animations_track_their_commands_on_the_sim_arm(tmp_path, name):
    """Tolerance from measurement: the P-only XM430 servo trails its setpoint by ~45 ms (+ half a tick) and sags
    under gravity, so raw error is speed x lag; once delayed by the lag what remains is mostly gravity sag (shoulder up to 1.9 deg): < 2.5 deg."""
    log = tmp_path / "run.csv"
    assert main(["play", str(ANIMATIONS / name), "--fast", "--quiet", "--log", str(log)]) == 0
    _, data = _read_log(log)
    keep = data[:, 0] >= 0
    for j, spec in enumerate(ROBOT.joints):
        cmd, meas = data[keep, 2 + 2 * j], data[keep, 3 + 2 * j]
        if np.ptp(cmd) < 1e-3:
            continue
        assert np.sqrt(np.mean((meas - cmd) ** 2)) < math.radians(2.5), spec.name
        assert np.max(np.abs(meas - cmd)) < math.radians(5.0), spec.name
        shift = round(0.05 / 0.01)  # 50 ms: lag_s + half a tick, in ticks
        aligned = meas[shift:] - cmd[:-shift]
        assert np.max(np.abs(aligned)) < math.radians(2.5), spec.name


def test_demo_runs_fast_and_quiet(capsys):
    assert main(["demo", "--fast", "--quiet"]) == 0


def test_lead_auto_lines_measured_motion_up_with_the_animation(tmp_path, capsys):
    assert main(["play", str(ANIMATIONS / "demo.yaml"), "--fast", "--lead", "auto"]) == 0
    out = capsys.readouterr().out
    assert "rms vs anim" in out and re.search(r"base +deg", out)


def _start_playing(log: Path, *extra: str):
    """Start `player play demo.yaml --log LOG` in real time; return it once the log shows t >= 1.5 s."""
    import subprocess
    import sys
    import time

    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "player",
            "play",
            str(ANIMATIONS / "demo.yaml"),
            "--log",
            str(log),
            "--quiet",
            *extra,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    deadline = (
        time.monotonic() + 120.0
    )  # a busy machine may take long to import MuJoCo; what counts is the log
    while time.monotonic() < deadline:
        lines = log.read_text().splitlines() if log.exists() else []
        complete = [line for line in lines[1:-1] if line]  # the last line may be half written
        if complete and float(complete[-1].split(",")[0]) >= 1.5:
            return process
        if process.poll() is not None:
            raise AssertionError(f"player exited early: {process.communicate()}")
        time.sleep(0.05)
    process.kill()
    raise AssertionError("the log never reached t = 1.5 s")


def test_sigterm_mid_play_decelerates_to_a_stop_and_exits_as_the_shell_expects(tmp_path):
    """The real process in real time: SIGTERM becomes a bounded smooth stop, the log is kept, exit 128 + 15."""
    import signal

    log = tmp_path / "run.csv"
    process = _start_playing(log)
    process.send_signal(signal.SIGTERM)
    out, err = process.communicate(timeout=60)
    assert process.returncode == 128 + signal.SIGTERM, err
    _, data = _read_log(log)
    t = data[:, 0]
    assert 1.5 <= t[-1] < 11.0, "stopped early, mid-motion"
    dt = 0.01
    for j, spec in enumerate(ROBOT.joints):
        cmd = data[:, 2 + 2 * j]
        v = np.diff(cmd) / dt
        assert np.max(np.abs(v)) <= spec.velocity_limit + 1e-9
        assert np.max(np.abs(np.diff(v))) <= spec.acceleration_limit * dt * (1 + 1e-6) + 1e-9
        assert abs(v[-1]) < 1e-9, "at rest at the end"


def test_ctrl_c_mid_play_exits_130_after_the_smooth_stop(tmp_path):
    import signal

    log = tmp_path / "run.csv"
    process = _start_playing(log)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err


def test_a_killed_player_keeps_its_log_up_to_the_last_half_second(tmp_path):
    """SIGKILL cannot be handled: the streamed log still holds every row flushed before it."""
    import signal

    log = tmp_path / "run.csv"
    process = _start_playing(log)
    seen = [line for line in log.read_text().splitlines()[1:-1] if line]
    process.send_signal(signal.SIGKILL)
    process.communicate(timeout=60)
    lines = log.read_text().splitlines()
    assert lines[0].startswith("t,lateness_s,base.command")
    rows = [line.split(",") for line in lines[1:]]
    complete = [r for r in rows if len(r) == len(lines[0].split(","))]
    assert len(complete) >= len(seen) >= 1
    assert float(complete[-1][0]) >= 1.5  # everything up to the moment we looked is there
    assert [r[0] for r in complete[: len(seen)]] == [s.split(",")[0] for s in seen]


def test_an_unwritable_log_is_refused_before_anything_moves(tmp_path, capsys):
    code = main(
        ["play", str(ANIMATIONS / "nod.yaml"), "--fast", "--log", str(tmp_path / "missing" / "run.csv")]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--log: folder" in err[0] and "does not exist" in err[0]


STEP_AT_THE_END = """
version: 1
tracks:
  elbow: {interpolation: step, keys: [[0, 75], [1, 74]]}
"""


def test_the_last_key_is_played_at_a_speed_that_does_not_divide_the_duration(tmp_path, capsys):
    log = tmp_path / "run.csv"
    anim = str(_write(tmp_path, STEP_AT_THE_END))
    assert main(["play", anim, "--fast", "--quiet", "--clamp", "--speed", "3", "--log", str(log)]) == 0
    _, data = _read_log(log)
    j = ROBOT.joint_names.index("elbow")
    assert data[-1, 2 + 2 * j] == pytest.approx(math.radians(74), abs=1e-12)


POSE_TRACK = """
version: 1
poses:
  tool:
    keys:
      - {t: 0.0, position: [0.17, 0.00, 0.09], quat: [0, 0, 1, 0]}
      - {t: 2.0, position: [0.20, 0.05, 0.09], quat: [0, 0, 1, 0]}
"""


@pytest.mark.parametrize("speed", [0.25, 4.0])
def test_pose_tracks_are_solved_once_per_tick_on_the_animation_clock(tmp_path, speed):
    """Ticks are dt * speed apart in animation time: the IK table has one row per tick, not speed^2 of them."""
    import argparse

    from player.cli.playing import prepare

    args = argparse.Namespace(
        robot=None, rate=100.0, speed=speed, loop=1, start=0.0, end=None, lead=None, gravity_feedforward=False
    )
    prepared = prepare(args, str(_write(tmp_path, POSE_TRACK)))
    assert prepared.motion.rate == pytest.approx(100.0 / speed)  # type: ignore[attr-defined]


@pytest.mark.parametrize(
    "args",
    [
        ["play", str(ANIMATIONS / "wave.yaml"), "--rate", "abc"],
        ["play", str(ANIMATIONS / "wave.yaml"), "--end-pose", "nowhere"],
        ["check", str(ANIMATIONS / "wave.yaml"), "--loop", "1.5"],
        ["play"],
        ["bogus"],
    ],
)
def test_options_argparse_rejects_are_one_line_errors_too(capsys, args):
    with pytest.raises(SystemExit) as info:
        main(args)
    err = capsys.readouterr().err.strip().splitlines()
    assert info.value.code == 2 and len(err) == 1 and ": error: " in err[0], err


@pytest.mark.parametrize("speed", [1.0, 3.2, 1e9])
def test_the_pose_table_reaches_the_end_of_the_animation_at_any_speed(tmp_path, speed):
    """At speed 3.2 the table used to stop at 1.984 s of a 2 s track, and at a huge speed at 0 s: the last pose
    was never commanded."""
    import argparse

    from player.cli.playing import prepare

    args = argparse.Namespace(
        robot=None, rate=100.0, speed=speed, loop=1, start=0.0, end=None, lead=None, gravity_feedforward=False
    )
    prepared = prepare(args, str(_write(tmp_path, POSE_TRACK)))
    assert prepared.motion.times[-1] == pytest.approx(2.0, abs=1e-12)  # type: ignore[attr-defined]


def test_a_rate_the_bus_cannot_carry_is_refused_before_the_port_is_touched(capsys, tmp_path):
    port = tmp_path / "no-such-port"
    code = main(
        [
            "play",
            str(ANIMATIONS / "wave.yaml"),
            "--backend",
            "dynamixel",
            "--port",
            str(port),
            "--baud",
            "57600",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and "--rate" in err and "highest rate that fits is" in err
    # 6 servos, Fast Sync Read: 44 + 20 + 80 bytes of 10 bits at 57600 bit/s = 25 ms; 80 % of a tick: 32 Hz.
    assert "32 Hz" in err
    assert not port.exists()


def test_demo_with_a_viewer_but_no_display_says_so_before_anything_else(capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["demo", "--view"]) == 2
    out, err = capsys.readouterr()
    assert "playing" not in out and "needs a display" in err


def test_a_joint_that_did_not_move_has_its_lag_not_measured(tmp_path, capsys):
    anim = tmp_path / "one.yaml"
    anim.write_text("version: 1\nunits: deg\ntracks:\n  base: {keys: [[0, 0], [1, 20], [2, 0]]}\n")
    assert main(["play", str(anim), "--fast"]) == 0
    out = capsys.readouterr().out
    rows = {
        line.split()[0]: line
        for line in out.splitlines()
        if line.split() and line.split()[0] in ("base", "elbow")
    }
    assert "not measured" not in rows["base"]  # it moved: its lag is a number of ms
    float(rows["base"].split()[-1])
    assert rows["elbow"].rstrip().endswith("not measured")  # held still: no motion to align, no 0.0 ms
