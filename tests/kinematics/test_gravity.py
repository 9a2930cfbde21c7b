"""Gravity feedforward against an independent measurement: the sag of the simulated arm holding a pose."""

import math

import pytest

from player.cli import main
from player.kinematics.gravity import GravityFeedforward
from player.robot import configs_dir, load_robot
from sim.simulation import ArmSimulation

ROBOT = load_robot()


def _settled(setpoint):
    arm = ArmSimulation(ROBOT.model_path, ROBOT.joint_names, setpoint)
    arm.set_targets(setpoint)
    arm.step(3.0)
    return arm.positions()


@pytest.mark.parametrize(
    "pose_deg", [(0, 15, 75, 90, 0, 0), (30, 45, 30, 20, 40, -20), (-60, -20, 100, -40, 0, 30)]
)
def test_offsets_equal_the_sag_the_servo_shows(pose_deg):
    pose = [math.radians(x) for x in pose_deg]
    held = _settled(pose)
    sag = [h - p for h, p in zip(held, pose, strict=True)]
    offsets = GravityFeedforward(ROBOT).offsets(pose)
    assert max(abs(s) for s in sag) > math.radians(0.5)  # gravity matters in these poses
    for s, o in zip(sag, offsets, strict=True):
        assert -s == pytest.approx(o, rel=0.05, abs=5e-4)  # the sag is g at the sagged pose: first order
    corrected = _settled([p + o for p, o in zip(pose, offsets, strict=True)])
    assert max(abs(c - p) for c, p in zip(corrected, pose, strict=True)) < math.radians(0.05)


def test_lead_and_feedforward_line_the_measured_demo_up_with_the_animation(capsys):
    demo = str(configs_dir() / "animations" / "demo.yaml")
    assert main(["play", demo, "--fast", "--lead", "auto", "--gravity-feedforward"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = {
        line.split()[0]: line.split()
        for line in lines
        if line.split() and line.split()[0] in ROBOT.joint_names
    }
    for name, row in rows.items():
        assert float(row[-1]) < 0.3, name  # RMS vs the animation, degrees (measured 0.04-0.11)


def test_the_feedforward_log_holds_plain_numbers(tmp_path):
    """Offsets are Python floats, so the commands they shift print as numbers in the CSV log."""
    offsets = GravityFeedforward(ROBOT).offsets(list(ROBOT.home))
    assert all(type(o) is float for o in offsets)
    log = tmp_path / "run.csv"
    nod = str(configs_dir() / "animations" / "nod.yaml")
    assert main(["play", nod, "--fast", "--quiet", "--gravity-feedforward", "--log", str(log)]) == 0
    rows = log.read_text().splitlines()[1:]
    assert rows and all(float(cell) == float(cell) for row in rows for cell in row.split(","))
