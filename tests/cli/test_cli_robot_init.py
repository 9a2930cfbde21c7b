"""`player robot init`: writes a commented robot file, never over an existing one without --force."""

from __future__ import annotations

from pathlib import Path

import pytest

from player.cli import main
from player.robot import load_robot

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
FIVE = ROBOTS / "five_joint" / "model.xml"


def test_init_writes_a_file_that_loads_and_says_what_it_did(tmp_path, capsys):
    out = tmp_path / "five.yaml"
    assert main(["robot", "init", str(FIVE), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"wrote {out}: 5 joints" in printed and "player check" in printed
    robot = load_robot(out)
    assert [j.servo.id for j in robot.joints if j.servo] == [1, 2, 3, 4, 5]
    text = out.read_text()
    assert text.startswith("# Robot file drafted by `player robot init`")
    assert "`player calibrate` measures it" in text


def test_ids_and_margin(tmp_path, capsys):
    out = tmp_path / "five.yaml"
    assert main(["robot", "init", str(FIVE), "--out", str(out), "--ids", "11", "--margin", "10"]) == 0
    robot = load_robot(out)
    assert [j.servo.id for j in robot.joints if j.servo] == [11, 12, 13, 14, 15]
    # base's range is +-2.967 rad (170 deg): 10 deg inside, rounded inwards to 0.1 deg.
    assert robot.joint("base").display(robot.joint("base").upper) == pytest.approx(159.9, abs=1e-9)


def test_an_existing_file_is_kept_unless_forced(tmp_path, capsys):
    out = tmp_path / "five.yaml"
    out.write_text("mine\n")
    assert main(["robot", "init", str(FIVE), "--out", str(out)]) == 2
    assert "exists; choose another file, or pass --force" in capsys.readouterr().err
    assert out.read_text() == "mine\n"
    assert main(["robot", "init", str(FIVE), "--out", str(out), "--force"]) == 0
    assert load_robot(out).name == "five_joint"
    assert [p.name for p in tmp_path.iterdir()] == ["five.yaml"], "no temporary file left behind"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--ids", "250"], "beyond 252"),
        (["--ids", "-1"], "--ids: expected a servo ID from 0 to 252"),
        (["--margin", "-1"], "--margin: expected 0 or more degrees"),
    ],
)
def test_bad_options_are_refused_before_writing(tmp_path, capsys, args, message):
    out = tmp_path / "five.yaml"
    assert main(["robot", "init", str(FIVE), "--out", str(out), *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()


def test_a_model_that_does_not_load_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body><joint name='j'/></body></worldbody>")
    assert main(["robot", "init", str(bad), "--out", str(tmp_path / "r.yaml")]) == 2
    err = capsys.readouterr().err
    assert "cannot load the MJCF model" in err and err.count("\n") == 1
    assert main(["robot", "init", str(tmp_path / "missing.xml"), "--out", str(tmp_path / "r.yaml")]) == 2


def test_the_output_may_not_replace_the_model(tmp_path, capsys):
    model = tmp_path / "model.xml"
    model.write_text(FIVE.read_text())
    assert main(["robot", "init", str(model), "--out", str(model), "--force"]) == 2
    assert "is a file this command reads" in capsys.readouterr().err
    assert model.read_text() == FIVE.read_text()


def test_help_teaches_with_an_example(capsys):
    with pytest.raises(SystemExit):
        main(["robot", "init", "--help"])
    text = capsys.readouterr().out
    assert "player robot init tests/robots/five_joint/model.xml --out five_joint.yaml" in text
    assert "lag_s" in text and "--margin" in text and "--ids" in text


def test_robot_without_a_subcommand_shows_its_commands(capsys):
    assert main(["robot"]) == 2
    assert "init" in capsys.readouterr().err


def test_the_shipped_arm_drafts_to_its_hand_written_limits_and_home(tmp_path, capsys):
    shipped = load_robot()  # configs/robots/sim_arm.yaml, written by hand 5 deg inside the MJCF ranges
    out = tmp_path / "arm.yaml"
    assert main(["robot", "init", str(shipped.model_path), "--out", str(out)]) == 0
    drafted = load_robot(out)
    assert drafted.joint_names == shipped.joint_names
    for mine, theirs in zip(drafted.joints, shipped.joints, strict=True):
        assert mine.display(mine.lower) == pytest.approx(theirs.display(theirs.lower), abs=0.1 + 1e-9)
        assert mine.display(mine.upper) == pytest.approx(theirs.display(theirs.upper), abs=0.1 + 1e-9)
        assert mine.display(mine.home) == pytest.approx(theirs.display(theirs.home), abs=0.01)
        assert mine.servo is not None and theirs.servo is not None
        assert (mine.servo.id, mine.servo.model) == (theirs.servo.id, theirs.servo.model)
        # The rules are more cautious than the hand-tuned file (half the no-load speed: 138 deg/s).
        assert mine.velocity_limit <= theirs.velocity_limit
