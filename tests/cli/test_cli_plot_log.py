"""``player plot --log``: a run's figure from logs made by `play` and by a teach replay; the existing plot kept."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from player.animation import load_animation
from player.cli import main
from player.plotting import run_figure, run_phases
from player.render import RunLog, read_run_log

ANIMATIONS = Path(__file__).resolve().parents[2] / "configs" / "animations"


def lines_of(ax):
    return {line.get_label(): line for line in ax.get_lines()}


def check_figure_shows_the_log(log: RunLog, animation=None):
    figure = run_figure(log, animation)
    axes = [ax for ax in figure.axes if ax.get_visible()]
    joints = len(log.joint_names)
    assert len(axes) == 2 * joints + 1
    for j, name in enumerate(log.joint_names):
        position, error = axes[2 * j], axes[2 * j + 1]
        assert name in position.get_ylabel()
        drawn = lines_of(position)
        assert np.allclose(drawn["command"].get_ydata(), np.degrees(log.commands[:, j]))
        assert np.allclose(drawn["measured"].get_ydata(), np.degrees(log.measured[:, j]))
        error_line = error.get_lines()[0]
        assert np.allclose(error_line.get_ydata(), np.degrees(log.measured[:, j] - log.commands[:, j]))
    lateness = axes[-1]
    assert np.allclose(lateness.get_lines()[0].get_ydata(), log.lateness_s * 1e3)
    return figure


def test_plot_log_from_play(tmp_path, capsys):
    log_path, png = tmp_path / "run.csv", tmp_path / "run.png"
    assert main(["play", str(ANIMATIONS / "wave.yaml"), "--fast", "--quiet", "--log", str(log_path)]) == 0
    assert main(["plot", str(ANIMATIONS / "wave.yaml"), "--log", str(log_path), "--out", str(png)]) == 0
    assert capsys.readouterr().out == f"wrote {png}\n"
    width, height = Image.open(png).size
    log = read_run_log(log_path)
    assert width > 1000 and height > 180 * (len(log.joint_names) + 1)
    animation = load_animation(ANIMATIONS / "wave.yaml")
    check_figure_shows_the_log(log, animation)
    assert run_phases(log, animation)[1] == pytest.approx(animation.duration)


def test_plot_log_from_a_teach_replay_with_soft_start_and_settle_shaded(tmp_path, capsys):
    take, log_path = tmp_path / "take.yaml", tmp_path / "replay.csv"
    teach = [
        "teach",
        "--backend",
        "sim",
        "--continuous",
        "--duration",
        "0.6",
        "--joints",
        "elbow",
        "--out",
        str(take),
    ]
    assert main(teach) == 0
    # The replay starts from home while the take starts where the limp elbow was: a soft start at t < 0.
    # --clamp: on a busy machine the real-time take can hold a jerky sample; this test is about the log.
    assert main(["play", str(take), "--fast", "--quiet", "--clamp", "--log", str(log_path)]) == 0
    log = read_run_log(log_path)
    assert log.times[0] < 0
    png = tmp_path / "replay.png"
    assert main(["plot", "--log", str(log_path), "--out", str(png)]) == 0
    figure = check_figure_shows_the_log(log)
    start, end = run_phases(log)
    assert start == 0.0
    # After `end` the command never changes again; just before it, it still did.
    after = log.times >= end
    assert np.ptp(log.commands[after], axis=0).max() < 1e-9
    assert np.ptp(log.commands[(log.times >= end - 0.05) & (log.times <= end)], axis=0).max() > 0
    spans = [p for p in figure.axes[0].patches if p.get_label() in ("soft start", "after the motion")]
    assert {p.get_label() for p in spans} <= {"soft start", "after the motion"} and spans
    soft = [p for p in spans if p.get_label() == "soft start"][0]
    x0, x1 = soft.get_x(), soft.get_x() + soft.get_width()
    assert x0 == pytest.approx(log.times[0]) and x1 == pytest.approx(0.0)


def test_bad_combinations(tmp_path, capsys):
    png = tmp_path / "demo.png"
    assert main(["plot", "--out", str(png)]) == 2
    assert "expected an animation file (ANIM), or --log RUN.csv" in capsys.readouterr().err
    log = tmp_path / "run.csv"
    log.write_text("t,a.command,a.measured\n0,0,0\n0.01,0.1,0.0\n")
    assert main(["plot", "--log", str(log), "--compare-rotations", "--out", str(png)]) == 2
    assert "does not apply to --log" in capsys.readouterr().err
    assert main(["plot", "--log", str(tmp_path / "none.csv"), "--out", str(png)]) == 2
    assert "cannot read the log" in capsys.readouterr().err
    assert main(["plot", "--log", str(log), "--out", str(log)]) == 2


def test_a_slide_joint_is_drawn_in_mm_and_a_log_of_another_robot_needs_its_robot(tmp_path, capsys):
    model = Path(__file__).resolve().parents[1] / "robots" / "slide_gripper" / "model.xml"
    robot_file, anim, log_path, png = (tmp_path / n for n in ("r.yaml", "a.yaml", "run.csv", "run.png"))
    assert main(["robot", "init", str(model), "--out", str(robot_file)]) == 0
    anim.write_text("version: 1\ntracks:\n  finger: {units: mm, keys: [[0, 5], [1, 15], [2, 5]]}\n")
    args = ["play", str(anim), "--robot", str(robot_file), "--fast", "--quiet", "--log", str(log_path)]
    assert main(args) == 0
    capsys.readouterr()
    assert main(["plot", "--log", str(log_path), "--out", str(png)]) == 2  # the shipped arm has no finger
    err = capsys.readouterr().err
    assert "unknown joint 'base_yaw'" in err and "--robot" in err and len(err.strip().splitlines()) == 1
    assert main(["plot", "--log", str(log_path), "--robot", str(robot_file), "--out", str(png)]) == 0
    from player.robot import load_robot

    robot = load_robot(robot_file)
    log = read_run_log(log_path)
    units = {name: robot.joint(name).readable for name in log.joint_names}
    figure = run_figure(log, None, units)
    axes = [ax for ax in figure.axes if ax.get_visible()]
    j = log.joint_names.index("finger")
    position, error = axes[2 * j], axes[2 * j + 1]
    assert position.get_ylabel() == "finger (mm)" and error.get_ylabel() == "error (mm)"
    assert np.allclose(lines_of(position)["command"].get_ydata(), log.commands[:, j] * 1e3)
    assert (
        4.0 < float(np.max(lines_of(position)["command"].get_ydata())) <= 15.0 + 1e-6
    )  # mm, not metres or deg
    hinge = log.joint_names.index("shoulder")
    assert axes[2 * hinge].get_ylabel() == "shoulder (deg)"


def test_the_teach_status_says_each_joints_own_unit():
    from player.cli.teach import _joint_value

    assert _joint_value("finger", 0.017, ("mm", 1e-3)) == "finger   17.00 mm"
    assert _joint_value("elbow", np.radians(12.5), ("deg", np.pi / 180)) == "elbow   12.50 deg"
    assert _joint_value("elbow", float("nan"), ("deg", np.pi / 180)) == "elbow    --- deg"
