"""The robot file: slide joints in metres, actuators by name, optional servos, no silent defaults."""

from __future__ import annotations

import math
import re

import pytest

from player.cli import main
from player.errors import InputError, RobotConfigError
from player.robot import configs_dir, load_robot

SHIPPED = (configs_dir() / "robots" / "sim_arm.yaml").read_text()
NOD = str(configs_dir() / "animations" / "nod.yaml")

SLIDE_ARM = """
<mujoco model="slide arm">
  <option timestep="0.002"/>
  <worldbody>
    <body name="base">
      <joint name="turn" type="hinge" axis="0 0 1" range="-2 2" damping="1"/>
      <geom type="box" size="0.05 0.05 0.02" mass="0.3"/>
      <body name="carriage" pos="0 0 0.05">
        <joint name="gripper" type="slide" axis="1 0 0" range="0 0.04" damping="5"/>
        <geom type="box" size="0.01 0.01 0.01" mass="0.05"/>
        <site name="tool"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="turn_act" joint="turn" kp="20"/>
    <position name="gripper_act" joint="gripper" kp="200"/>
  </actuator>
</mujoco>
"""


def _robot(tmp_path, joints: str, model: str = SLIDE_ARM):
    (tmp_path / "arm.xml").write_text(model)
    (tmp_path / "robot.yaml").write_text(f"version: 1\nname: slide\nmodel: arm.xml\njoints:\n{joints}")
    return tmp_path / "robot.yaml"


JOINTS = """\
  turn:
    actuator: turn_act
    limits: {lower: -90, upper: 90, velocity: 90, acceleration: 500}
  gripper:
    type: slide
    units: mm
    actuator: gripper_act
    limits: {lower: 0, upper: 38, velocity: 50, acceleration: 500}
    home: 10
    servo: {id: 2, model: XL330-M288, scale: 0.2}
"""


def test_a_slide_joint_is_in_metres_whatever_the_files_angle_unit(tmp_path):
    robot = load_robot(_robot(tmp_path, JOINTS))
    gripper = robot.joint("gripper")
    assert gripper.kind == "slide" and gripper.unit == "mm"
    assert (gripper.lower, gripper.upper, gripper.home) == pytest.approx((0.0, 0.038, 0.010))
    assert gripper.velocity_limit == pytest.approx(0.05) and gripper.display(0.038) == pytest.approx(38.0)
    assert gripper.servo is not None and gripper.servo.scale == pytest.approx(200.0)  # 0.2 rad/mm = 200 rad/m
    turn = robot.joint("turn")
    assert turn.upper == pytest.approx(math.radians(90)) and turn.servo is None and turn.lag_s is None


def test_the_sim_drives_actuators_named_otherwise_and_slide_joints(tmp_path, capsys):
    path = _robot(tmp_path, JOINTS)
    anim = tmp_path / "grip.yaml"
    anim.write_text("version: 1\ntracks:\n  turn: {keys: [[0, 0], [1, 30]]}\n")
    assert (
        main(["play", str(anim), "--robot", str(path), "--fast", "--quiet", "--log", str(tmp_path / "r.csv")])
        == 0
    )
    rows = (tmp_path / "r.csv").read_text().splitlines()
    last = dict(zip(rows[0].split(","), map(float, rows[-1].split(",")), strict=True))
    assert last["turn.command"] == pytest.approx(math.radians(30))
    assert last["turn.measured"] > math.radians(10)  # the actuator named turn_act moved the joint named turn
    assert last["gripper.measured"] == pytest.approx(0.010, abs=0.002)  # holds its home, in metres


def test_check_refuses_what_play_refuses_in_the_same_words(tmp_path, capsys):
    path = _robot(tmp_path, JOINTS.replace("actuator: gripper_act", "actuator: gripper_motor"))
    anim = tmp_path / "a.yaml"
    anim.write_text("version: 1\ntracks:\n  turn: {keys: [[0, 0], [1, 30]]}\n")  # joint tracks only
    words = []
    for command in (["check"], ["play", "--fast", "--quiet"]):
        assert main([*command, str(anim), "--robot", str(path)]) == 2
        words.append(capsys.readouterr().err.split("error: ", 1)[1])
    assert words[0] == words[1] and "no actuator 'gripper_motor'" in words[0] and "actuator:" in words[0]


def test_a_joint_type_that_disagrees_with_the_model_is_refused(tmp_path, capsys):
    path = _robot(tmp_path, JOINTS.replace("    type: slide\n    units: mm\n", ""))
    assert (
        main(["check", NOD, "--robot", str(path)]) == 2
    )  # a slide taken as an angle: 38 "deg" on a 4 cm rail
    assert "joint 'gripper' is a slide joint in the model" in capsys.readouterr().err
    path = _robot(
        tmp_path,
        JOINTS.replace("  turn:\n", "  turn:\n    type: slide\n").replace(
            "-90, upper: 90", "-0.1, upper: 0.1"
        ),
    )
    assert main(["check", NOD, "--robot", str(path)]) == 2
    assert "hinge joint in the model" in capsys.readouterr().err


def test_a_bus_refuses_joints_without_a_servo_naming_them(tmp_path):
    from player.backends.dynamixel import DynamixelBackend

    robot = load_robot(_robot(tmp_path, JOINTS))
    with pytest.raises(RobotConfigError, match="without a servo .*: turn"):
        DynamixelBackend(robot, port="/dev/null")


def test_a_servo_model_is_never_assumed(tmp_path):
    with pytest.raises(RobotConfigError, match=r"servo\.model: missing"):
        load_robot(_robot(tmp_path, JOINTS.replace(", model: XL330-M288", "")))


def test_lead_auto_on_an_uncalibrated_robot_says_so(tmp_path, capsys):
    path = tmp_path / "r.yaml"
    path.write_text(re.sub(r"\n    lag_s: [0-9.]+", "", SHIPPED))
    assert main(["play", NOD, "--robot", str(path), "--fast", "--quiet", "--lead", "auto"]) == 2
    err = capsys.readouterr().err
    assert "not calibrated" in err and "base" in err and "--lead SECONDS" in err


def test_a_scaled_servo_maps_joint_units_to_pulses_and_back():
    from player.backends.dynamixel.control_table import PositionMapping

    lead_screw = PositionMapping(offset_rad=0.01, direction=-1, scale=200.0)  # 200 servo rad per metre
    for metres in (0.0, 0.01, 0.025, 0.038):
        assert lead_screw.rad(lead_screw.pulses(metres)) == pytest.approx(metres, abs=1.5e-3 / 200)
    assert lead_screw.pulses(0.01) == 2048
    assert lead_screw.pulses(0.01 + 2 * math.pi / 200) == 2048 - 4096  # one servo turn the other way


def test_the_bus_gives_up_after_the_time_the_robot_file_says(tmp_path):
    path = tmp_path / "r.yaml"
    path.write_text(SHIPPED.replace("  watchdog_ms: 100\n", "  watchdog_ms: 100\n  give_up_ms: 1500\n"))
    assert load_robot(path).bus.give_up_s == pytest.approx(1.5)
    assert load_robot().bus.give_up_s == pytest.approx(0.5)
    path.write_text(SHIPPED.replace("  watchdog_ms: 100\n", "  watchdog_ms: 100\n  give_up_ms: -1\n"))
    with pytest.raises(RobotConfigError, match="bus.give_up_ms"):
        load_robot(path)


def test_gains_tolerances_base_and_tracking_policy_are_read_in_si(tmp_path):
    joints = JOINTS.replace(
        "    home: 10\n", "    home: 10\n    tracking_tolerance: 2\n    gains: {kp: 300, kd: 4}\n"
    ).replace("  turn:\n", "  turn:\n    tracking_tolerance: 3\n")
    path = _robot(tmp_path, joints)
    text = path.read_text().replace(
        "joints:\n", "base: fixed\non_tracking_error: stop\ntracking_time_ms: 400\njoints:\n"
    )
    path.write_text(text)
    robot = load_robot(path)
    assert (robot.base, robot.on_tracking_error, robot.tracking_time_s) == (
        "fixed",
        "stop",
        pytest.approx(0.4),
    )
    gripper, turn = robot.joint("gripper"), robot.joint("turn")
    assert gripper.tracking_tolerance == pytest.approx(0.002)  # 2 mm
    assert turn.tracking_tolerance == pytest.approx(math.radians(3))
    assert gripper.gains is not None and (gripper.gains.kp, gripper.gains.kd) == (300.0, 4.0)
    assert turn.gains is None


def test_the_defaults_of_the_new_fields_keep_version_1_files_as_they_were():
    robot = load_robot()
    assert (robot.base, robot.on_tracking_error, robot.tracking_time_s) == ("floating", "warn", 0.25)
    assert all(j.gains is None and j.tracking_tolerance is None for j in robot.joints)


@pytest.mark.parametrize(
    ("top", "field"),
    [
        ("base: welded\n", "base"),
        ("on_tracking_error: ignore\n", "on_tracking_error"),
        ("tracking_time_ms: -1\n", "tracking_time_ms"),
    ],
)
def test_a_bad_top_level_tracking_or_base_field_is_named(tmp_path, top, field):
    path = _robot(tmp_path, JOINTS)
    path.write_text(path.read_text().replace("joints:\n", top + "joints:\n"))
    with pytest.raises(InputError, match=re.escape(f"robot.yaml: {field}: ")):
        load_robot(path)


def test_gains_need_a_positive_kp(tmp_path):
    path = _robot(tmp_path, JOINTS.replace("    home: 10\n", "    home: 10\n    gains: {kd: 1}\n"))
    with pytest.raises(RobotConfigError, match=r"joints\.gripper\.gains"):
        load_robot(path)


def _last_row(log):
    rows = log.read_text().splitlines()
    return dict(zip(rows[0].split(","), map(float, rows[-1].split(",")), strict=True))


@pytest.mark.parametrize(
    ("track", "metres"),
    [
        ("{keys: [[0, 10], [1, 30]]}", 0.030),  # no units of its own: the robot file's unit for it (mm)
        ("{units: m, keys: [[0, 0.01], [1, 0.025]]}", 0.025),
        ("{units: mm, keys: [[0, 10], [1, 20]]}", 0.020),
    ],
)
def test_a_slide_track_is_never_read_in_the_files_angle_unit(tmp_path, track, metres):
    path = _robot(tmp_path, JOINTS)
    anim = tmp_path / "grip.yaml"
    anim.write_text(f"version: 1\nunits: deg\ntracks:\n  gripper: {track}\n")
    log = tmp_path / "r.csv"
    assert main(["play", str(anim), "--robot", str(path), "--fast", "--quiet", "--log", str(log)]) == 0
    last = _last_row(log)
    assert last["gripper.command"] == pytest.approx(metres)
    assert last["gripper.measured"] == pytest.approx(metres, abs=0.002)  # the position actuator got there


@pytest.mark.parametrize(
    ("joint", "track", "expected"),
    [
        ("gripper", "{units: deg, keys: [[0, 10]]}", "length unit"),
        ("turn", "{units: mm, keys: [[0, 1]]}", "angle"),
    ],
)
def test_a_track_unit_of_the_wrong_kind_is_refused_by_check_and_play_alike(
    tmp_path, capsys, joint, track, expected
):
    path = _robot(tmp_path, JOINTS)
    anim = tmp_path / "bad.yaml"
    anim.write_text(f"version: 1\ntracks:\n  {joint}: {track}\n")
    messages = []
    for command in (["check", str(anim)], ["play", str(anim), "--fast", "--quiet"]):
        capsys.readouterr()
        assert main([*command, "--robot", str(path)]) == 2
        err = capsys.readouterr().err.strip()
        assert f"tracks.{joint}.units" in err and expected in err and len(err.splitlines()) == 1
        messages.append(err.split(": error: ", 1)[1])
    assert messages[0] == messages[1]


def test_a_slide_joints_violation_is_told_in_millimetres(tmp_path, capsys):
    path = _robot(tmp_path, JOINTS)
    anim = tmp_path / "far.yaml"
    anim.write_text("version: 1\ntracks:\n  gripper: {units: mm, keys: [[0, 10], [1, 45]]}\n")
    assert main(["check", str(anim), "--robot", str(path)]) == 1
    out = capsys.readouterr().out
    line = next(line for line in out.splitlines() if "gripper: position" in line)
    assert re.search(r"position 45\.00 mm .* exceeds the limit 38\.00 mm", line), line


def test_a_tracks_own_unit_is_written_back():
    from player.animation import animation_text, parse_animation

    doc = {
        "version": 1,
        "tracks": {"gripper": {"units": "mm", "keys": [[0, 1], [1, 2]]}, "turn": {"keys": [[0, 5]]}},
    }
    again = parse_animation(
        __import__("yaml").safe_load(animation_text(parse_animation(doc, "a.yaml"))), "b.yaml"
    )
    assert again.tracks["gripper"].units == "mm" and again.tracks["gripper"].scale == pytest.approx(1e-3)
    assert again.tracks["turn"].units is None


@pytest.mark.parametrize("mode", ["continuous", "keyframes"])
def test_a_take_writes_a_slide_joint_in_millimetres_and_plays_back_in_metres(tmp_path, mode):
    from player.animation import load_animation
    from player.playback.session import plan
    from player.teach.journal import JournalHeader, Sample
    from player.teach.session import take_units, write_take

    robot = load_robot(_robot(tmp_path, JOINTS))
    header = JournalHeader(
        mode, robot.name, robot.joint_names, "", 0.0, 50.0, tuple(take_units(robot, robot.joint_names))
    )
    assert header.take_units == ("deg", "mm")
    samples = [Sample(k * 0.02, (math.radians(20) * k / 50, 0.004 + 0.03 * k / 50), False) for k in range(51)]
    files = write_take(header, samples, tmp_path / "take.yaml", 0.05)
    text = (tmp_path / "take.yaml").read_text()
    assert "units: mm" in text
    if files.raw_path is not None:
        assert files.raw_path.read_text().splitlines()[0] == "t_s,turn_deg,gripper_mm,dropped"
    take = load_animation(tmp_path / "take.yaml")
    assert take.tracks["gripper"].units == "mm" and take.tracks["turn"].units is None
    motion = plan(take, robot).motion
    end = motion.positions(take.duration)
    assert end == pytest.approx([math.radians(20), 0.034], abs=1e-5)  # metres: not 34 degrees read as radians


def test_check_with_the_dynamixel_backend_refuses_what_play_refuses_before_the_port(tmp_path, capsys):
    path = _robot(tmp_path, JOINTS)  # `turn` has no servo
    anim = tmp_path / "grip.yaml"
    anim.write_text("version: 1\ntracks:\n  gripper: {keys: [[0, 10], [1, 20], [1.5, 20]]}\n")
    assert main(["check", str(anim), "--robot", str(path)]) == 0  # the sim needs no servo
    capsys.readouterr()
    errors = []
    for command in (
        ["check", str(anim), "--backend", "dynamixel"],
        ["play", str(anim), "--backend", "dynamixel", "--port", "/dev/null-nonexistent"],
    ):
        assert main([*command, "--robot", str(path)]) == 2
        err = capsys.readouterr().err.strip()
        assert "without a servo cannot be driven on a bus: turn (add `servo: {id: ..., model: ...}` " in err
        assert len(err.splitlines()) == 1
        errors.append(err.split(": error: ", 1)[1])
    assert errors[0] == errors[1]


def test_check_with_the_dynamixel_backend_says_a_rate_the_bus_cannot_carry(capsys):
    assert main(["check", NOD, "--backend", "dynamixel", "--baud", "57600", "--rate", "200"]) == 2
    err = capsys.readouterr().err
    assert "--rate" in err and "highest rate that fits is 32 Hz" in err
    assert main(["check", NOD, "--baud", "57600"]) == 2
    assert "--baud is for --backend dynamixel" in capsys.readouterr().err


def test_the_summary_keeps_a_long_joint_name_apart_from_its_unit(tmp_path, capsys):
    long = "a_rather_long_turn_joint"
    path = _robot(tmp_path, JOINTS.replace("  turn:", f"  {long}:"), SLIDE_ARM.replace('"turn"', f'"{long}"'))
    anim = tmp_path / "turn.yaml"
    anim.write_text(f"version: 1\ntracks:\n  {long}: {{keys: [[0, 0], [1, 20], [1.5, 20]]}}\n")
    assert main(["play", str(anim), "--robot", str(path), "--fast"]) == 0
    rows = {line.split()[0]: line.split() for line in capsys.readouterr().out.splitlines() if line.strip()}
    assert rows[long][1] == "deg" and rows["gripper"][1] == "mm"


def test_a_pose_tracks_seed_for_a_slide_joint_is_in_the_robot_files_unit(tmp_path):
    from player.animation import parse_animation
    from player.kinematics.pose_compiler import _seed_in_si

    robot = load_robot(_robot(tmp_path, JOINTS))
    doc = {
        "version": 1,
        "units": "deg",
        "poses": {
            "tool": {
                "seed": {"gripper": 10, "turn": 30},
                "keys": [{"t": 0, "position": [0, 0, 0.05], "quat": [1, 0, 0, 0]}],
            }
        },
    }
    pose = parse_animation(doc, "a.yaml").poses["tool"]
    seed = _seed_in_si(pose.seed, robot, math.pi / 180)
    assert seed == pytest.approx({"gripper": 0.010, "turn": math.radians(30)})  # 10 mm, 30 deg


# --- issue 22.12: every robot-file error names the robot file and its field ------------------------------------

SIM_ARM = configs_dir() / "robots" / "sim_arm.yaml"
WAVE = configs_dir() / "animations" / "wave.yaml"
LIMITS = "limits: {lower: -10, upper: 10, velocity: 10, acceleration: 10}"


def _variant(tmp_path, **changes):
    import yaml

    doc = yaml.safe_load(SIM_ARM.read_text())
    doc["model"] = str(configs_dir().parent / "sim" / "scene.xml")
    for key, value in changes.items():
        doc[key] = yaml.safe_load(value)
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize(
    ("changes", "field", "says"),
    [
        ({"joints": f"{{nosuch: {{{LIMITS}}}}}"}, "joints.nosuch", "no joint 'nosuch'"),
        ({"joints": f"{{base: {{actuator: zz, {LIMITS}}}}}"}, "joints.base.actuator", "no actuator 'zz'"),
        ({"joints": f"{{base: {{type: slide, {LIMITS}}}}}"}, "joints.base.type", "hinge joint in the model"),
        ({"joints": f"{{base: {{actuator: grip, {LIMITS}}}}}"}, "joints.base.actuator", "no actuator"),
        ({"model": "/etc/hostname"}, "model", "/etc/hostname: cannot load the MJCF model"),
        (
            {"bus": "{baud: 12345}"},
            "bus.baud",
            "12345 is not a Dynamixel baud rate; expected one of 9600, 57600",
        ),
        ({"model": "package://sim/../../../../etc/passwd"}, "model", "leaves the package 'sim'"),
    ],
)
def test_check_names_the_robot_file_and_field(tmp_path, capsys, changes, field, says):
    robot = _variant(tmp_path, **changes)
    assert main(["check", str(WAVE), "--robot", str(robot)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert err.startswith(f"player check: error: {robot}: {field}: "), err
    assert says in err and "--rate" not in err


def test_every_valid_dynamixel_baud_rate_is_accepted():
    from player.backends.dynamixel.control_table import X_SERIES_BAUDS
    from player.robot import DYNAMIXEL_BAUDS

    assert DYNAMIXEL_BAUDS == X_SERIES_BAUDS  # the robot file's list is the control table's


def test_a_package_path_inside_its_package_still_loads(tmp_path):
    assert load_robot(_variant(tmp_path, model="package://sim/scene.xml")).model_path.name == "scene.xml"
