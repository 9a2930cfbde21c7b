"""No output may destroy an input or an earlier take; outputs are checked before anything moves."""

from __future__ import annotations

import shutil

import pytest

from player.cli import main
from player.robot import configs_dir

NOD = configs_dir() / "animations" / "nod.yaml"


def test_a_log_that_names_the_animation_is_refused_and_the_animation_kept(tmp_path, capsys):
    anim = tmp_path / "g.yaml"
    shutil.copy(NOD, anim)
    before = anim.read_text()
    assert main(["play", str(anim), "--fast", "--quiet", "--log", str(anim)]) == 2
    err = capsys.readouterr().err
    assert "--log" in err and "reads" in err and len(err.strip().splitlines()) == 1
    assert anim.read_text() == before


def test_a_log_that_names_the_robot_file_is_refused(tmp_path, capsys):
    robot = tmp_path / "r.yaml"
    shutil.copy(configs_dir() / "robots" / "sim_arm.yaml", robot)
    before = robot.read_text()
    assert main(["play", str(NOD), "--robot", str(robot), "--fast", "--quiet", "--log", str(robot)]) == 2
    assert robot.read_text() == before


def test_an_unwritable_log_is_refused_before_the_run(tmp_path, capsys):
    assert main(["play", str(NOD), "--fast", "--log", "/proc/x.csv"]) == 2
    out, err = capsys.readouterr()
    assert "finished" not in out and "--log" in err  # nothing played


def test_a_sim_run_refuses_a_serial_port(capsys):
    assert main(["play", str(NOD), "--fast", "--quiet", "--port", "/dev/ttyUSB0"]) == 2
    assert "--port is for --backend dynamixel" in capsys.readouterr().err


@pytest.mark.parametrize("continuous", [False, True])
def test_teach_keeps_an_earlier_take_unless_forced(tmp_path, capsys, continuous):
    take = tmp_path / "take.yaml"
    take.write_text("version: 1\ntracks: {base: {keys: [[0, 0]]}}\n")
    mode = ["--continuous"] if continuous else ["--spacing", "0.1"]
    command = ["teach", "--backend", "sim", "--duration", "0.3", *mode, "--out", str(take)]
    assert main(command) == 2
    err = capsys.readouterr().err
    assert "exists" in err and "--force" in err
    assert take.read_text().startswith("version: 1\ntracks: {base")
    assert main([*command, "--force"]) == 0
    assert "Taught with `player teach" in take.read_text()


def test_teach_checks_every_option_before_it_says_anything(tmp_path, capsys):
    code = main(["teach", "--backend", "sim", "--duration", "0.3", "--out", str(tmp_path / "t.yaml")])
    out, err = capsys.readouterr()
    assert code == 2 and "--spacing" in err
    assert "torque off" not in out and "recording" not in out
