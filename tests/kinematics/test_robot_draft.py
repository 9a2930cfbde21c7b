"""`robot_draft`: the rules that turn an MJCF into a robot file, against hand-computed values and the XML."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from player.errors import RobotConfigError
from player.kinematics.robot_draft import DraftRules, draft_robot
from player.kinematics.robot_draft_yaml import format_robot_draft
from player.robot import load_robot

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
G = 9.81


def write_model(tmp_path: Path, body: str, actuators: str = "", extra: str = "", name: str = "m.xml") -> Path:
    path = tmp_path / name
    path.write_text(
        f"""<mujoco model="probe">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0 0 -{G}"/>
  <worldbody>{body}</worldbody>
  <actuator>{actuators}</actuator>
  {extra}
</mujoco>"""
    )
    return path


#: A point mass m at L along +x from a hinge about y: gravity torque m g L at q = 0, inertia m L^2 + armature.
PENDULUM = """
<body name="link">
  <joint name="j" axis="0 1 0" range="-1.5 1.5" damping="{damping}" armature="{armature}"/>
  <inertial pos="{length} 0 0" mass="{mass}" diaginertia="1e-6 1e-6 1e-6"/>
</body>"""


def pendulum(tmp_path, *, mass=0.5, length=0.1, armature=0.1, damping=0.85, actuator=None):
    body = PENDULUM.format(mass=mass, length=length, armature=armature, damping=damping)
    actuator = actuator or '<position name="j" joint="j" kp="20" forcerange="-4.1 4.1"/>'
    return write_model(tmp_path, body, actuator)


def xml_joint_ranges(path: Path) -> dict[str, tuple[float, float]]:
    tree = ET.parse(path)
    return {
        j.get("name"): tuple(float(v) for v in j.get("range").split())  # type: ignore[misc]
        for j in tree.iter("joint")
        if j.get("range")
    }


@pytest.mark.parametrize("margin_deg", [5.0, 10.0])
def test_hinge_limits_are_the_range_less_the_margin(margin_deg):
    path = ROBOTS / "five_joint" / "model.xml"
    draft = draft_robot(path, DraftRules(margin_deg=margin_deg))
    ranges = xml_joint_ranges(path)
    assert [j.name for j in draft.joints] == list(ranges)
    for joint in draft.joints:
        lower, upper = ranges[joint.name]
        assert joint.lower == pytest.approx(lower + math.radians(margin_deg), abs=1e-9)
        assert joint.upper == pytest.approx(upper - math.radians(margin_deg), abs=1e-9)


@pytest.mark.parametrize(("margin", "expected_mm"), [(5.0, 2.0), (1.0, 1.0)])
def test_a_slide_margin_is_in_mm_and_at_most_a_tenth_of_the_stroke(margin, expected_mm):
    draft = draft_robot(ROBOTS / "slide_gripper" / "model.xml", DraftRules(margin_deg=margin))
    finger = next(j for j in draft.joints if j.name == "finger")
    assert finger.kind == "slide"
    assert (finger.lower, finger.upper) == pytest.approx((expected_mm * 1e-3, 0.02 - expected_mm * 1e-3))
    assert any("margin cut" in n for n in finger.notes) == (expected_mm < margin)


def test_home_comes_from_the_home_keyframe():
    path = ROBOTS / "five_joint" / "model.xml"
    key = next(ET.parse(path).iter("key"))
    assert key.get("name") == "home"
    draft = draft_robot(path)
    assert [j.home for j in draft.joints] == pytest.approx([float(v) for v in key.get("qpos", "").split()])
    assert draft.home_source == "keyframe home"


def test_without_a_home_keyframe_home_is_qpos0(tmp_path):
    body = (
        """<body><joint name="j" axis="0 1 0" range="-1 1" ref="0.3"/><geom size="0.01" mass="0.1"/></body>"""
    )
    draft = draft_robot(
        write_model(tmp_path, body, '<position joint="j" name="j" kp="5" forcerange="-1 1"/>')
    )
    assert draft.home_source == "qpos0"
    assert draft.joints[0].home == pytest.approx(0.3)  # MuJoCo's qpos0 is the joint's ref


def test_velocity_and_acceleration_from_force_damping_gravity_and_inertia(tmp_path):
    mass, length, armature, damping, force = 0.5, 0.1, 0.1, 0.85, 4.1
    draft = draft_robot(pendulum(tmp_path, mass=mass, length=length, armature=armature, damping=damping))
    joint = draft.joints[0]
    inertia = mass * length**2 + 1e-6 + armature
    gravity = mass * G * length
    assert joint.inertia == pytest.approx(inertia, rel=1e-6)
    assert abs(joint.gravity) == pytest.approx(gravity, rel=1e-6)
    # Half the no-load speed: force / damping, capped by the XM430-W350's datasheet 46 rpm (4.817 rad/s, a hair
    # under the model's 4.82).
    velocity = 0.5 * min(force / damping, 46 * 2 * math.pi / 60)
    assert joint.velocity_limit == pytest.approx(velocity)
    acceleration = 0.25 * (force - gravity) / inertia  # 8.6 rad/s^2: below the ramp cap velocity / 0.1 s
    assert acceleration < velocity / 0.1
    assert joint.acceleration_limit == pytest.approx(acceleration, rel=1e-6)
    assert joint.force_range == pytest.approx(force)


def test_acceleration_is_capped_at_full_speed_in_a_tenth_of_a_second(tmp_path):
    joint = draft_robot(pendulum(tmp_path, armature=0.001)).joints[0]
    assert joint.acceleration_limit == pytest.approx(joint.velocity_limit / 0.1)


def test_without_damping_the_speed_is_the_servos_datasheet_speed(tmp_path):
    joint = draft_robot(pendulum(tmp_path, damping=0.0)).joints[0]
    assert joint.servo_model == "XM430-W350"
    assert joint.velocity_limit == pytest.approx(0.5 * 46 * 2 * math.pi / 60)  # 46 rpm no-load (datasheet)
    assert any("no joint damping" in n for n in joint.notes)


@pytest.mark.parametrize(
    ("force", "model"),
    [
        (0.3, "XL330-M288"),
        (0.53, "XL330-M288"),  # within 2 % of its 0.52 N m stall torque
        (0.6, "XL430-W250"),
        (3.0, "XH430-W350"),
        (4.1, "XM430-W350"),
        (8.0, "XM540-W270"),
        (20.0, "XM540-W270"),
    ],
)
def test_the_servo_model_is_the_smallest_that_covers_the_force_range(tmp_path, force, model):
    actuator = f'<position name="j" joint="j" kp="20" forcerange="-{force} {force}"/>'
    joint = draft_robot(pendulum(tmp_path, actuator=actuator)).joints[0]
    assert joint.servo_model == model
    assert any("exceeds every known servo" in n for n in joint.notes) == (force > 10.6 * 1.02)


def test_a_slide_servo_is_a_rack_on_a_10_mm_pinion():
    finger = next(j for j in draft_robot(ROBOTS / "slide_gripper" / "model.xml").joints if j.name == "finger")
    assert finger.force_range == pytest.approx(20.0)  # N: 0.2 N m on the pinion, an XL330's job
    assert finger.servo_model == "XL330-M288"
    assert finger.servo_scale == pytest.approx(100.0)  # servo rad per metre
    assert finger.servo_offset == pytest.approx(0.5 * (finger.lower + finger.upper))


def test_a_long_stroke_takes_a_larger_pinion_to_fit_one_servo_turn(tmp_path):
    body = """<body><joint name="rail" type="slide" axis="1 0 0" range="0 0.3" damping="50"/>
  <geom size="0.01" mass="0.2"/></body>"""
    joint = draft_robot(
        write_model(tmp_path, body, '<position joint="rail" name="rail" kp="500" forcerange="-30 30"/>')
    ).joints[0]
    stroke = 0.3 - 2 * 0.005  # 5 mm inside at each end
    travel = 0.9 * 2 * math.pi
    assert joint.servo_scale == pytest.approx(travel / stroke)  # servo rad per metre
    assert (joint.upper - joint.lower) * joint.servo_scale == pytest.approx(travel)
    # 30 N on a stroke / travel = 51 mm pinion is 1.54 N m: more than an XL430-W250's 1.4; an XH430-W350.
    assert 30 * stroke / travel == pytest.approx(1.54, abs=0.01)
    assert joint.servo_model == "XH430-W350"
    assert any("pinion" in n for n in joint.notes)


def test_an_unlimited_hinge_gets_one_servo_turn_said_so(tmp_path):
    body = """<body><joint name="spin" axis="0 0 1" damping="0.5"/><geom size="0.01" mass="0.1"/></body>"""
    joint = draft_robot(
        write_model(tmp_path, body, '<position joint="spin" name="spin" kp="5" forcerange="-1 1"/>')
    ).joints[0]
    assert (joint.lower, joint.upper) == pytest.approx(
        (-0.9 * math.pi + math.radians(5), 0.9 * math.pi - math.radians(5))
    )
    assert any("no range" in n for n in joint.notes)


def test_without_a_force_range_the_limits_are_conservative_defaults_said_so(tmp_path):
    joint = draft_robot(pendulum(tmp_path, actuator='<position name="j" joint="j" kp="20"/>')).joints[0]
    assert joint.force_range is None
    assert (joint.velocity_limit, joint.acceleration_limit) == pytest.approx(
        (math.radians(90), math.radians(360))
    )
    assert joint.servo_model == "XM430-W350"
    assert any("no force range" in n for n in joint.notes)


def test_a_motor_gets_pd_gains_for_the_sim(tmp_path):
    actuator = '<motor name="j" joint="j" ctrlrange="-1.4 1.4"/>'
    joint = draft_robot(pendulum(tmp_path, armature=0.004, actuator=actuator)).joints[0]
    assert joint.drive == "torque"
    inertia = 0.5 * 0.1**2 + 1e-6 + 0.004
    kp = 1.4 / 0.2
    assert joint.gains is not None
    assert joint.gains.kp == pytest.approx(kp)
    assert joint.gains.kd == pytest.approx(2 * math.sqrt(kp * inertia), rel=1e-6)


def test_general_actuators_position_servos_and_a_motor():
    draft = draft_robot(ROBOTS / "general" / "model.xml")
    assert [(j.name, j.drive, j.gains is not None) for j in draft.joints] == [
        ("base", "position", False),
        ("shoulder", "position", False),
        ("elbow", "position", False),
        ("wrist", "torque", True),
    ]


def test_a_ctrlrange_narrower_than_the_joint_range_narrows_the_limits(tmp_path):
    actuator = '<position name="j" joint="j" kp="20" forcerange="-4 4" ctrlrange="-0.5 1.0"/>'
    joint = draft_robot(pendulum(tmp_path, actuator=actuator)).joints[0]
    assert (joint.lower, joint.upper) == pytest.approx((-0.5 + math.radians(5), 1.0 - math.radians(5)))
    assert any("ctrlrange" in n for n in joint.notes)


def test_joints_and_actuators_it_cannot_drive_are_listed_with_why(tmp_path):
    body = """
<body name="base"><freejoint name="float"/><geom size="0.05" mass="1"/>
  <body name="a"><joint name="driven" axis="0 1 0" range="-1 1"/><geom size="0.01" mass="0.1"/>
    <body name="b"><joint name="mimic" axis="0 1 0" range="-1 1"/><geom size="0.01" mass="0.1"/>
      <body name="c"><joint name="loose" axis="0 1 0" range="-1 1"/><geom size="0.01" mass="0.1"/>
        <body name="d"><joint name="wrist_ball" type="ball"/><geom size="0.01" mass="0.1"/>
          <body name="e"><joint name="spun" axis="0 0 1"/><geom size="0.01" mass="0.1"/>
            <site name="tip"/>
          </body>
        </body>
      </body>
    </body>
  </body>
</body>"""
    actuators = """
<position name="driven" joint="driven" kp="5" forcerange="-1 1"/>
<position name="mimic_servo" joint="mimic" kp="5"/>
<velocity name="spinner" joint="spun" kv="1"/>"""
    extra = """<equality><joint name="tie" joint1="mimic" joint2="driven"/></equality>"""
    draft = draft_robot(write_model(tmp_path, body, actuators, extra))
    assert [j.name for j in draft.joints] == ["driven"]
    assert draft.free_joint == "float"
    reasons = dict(draft.undriven)
    assert set(reasons) == {"mimic", "loose", "wrist_ball", "spun"}
    assert "tied to driven by equality tie" in reasons["mimic"]
    assert "no actuator" in reasons["loose"]
    assert "ball joint" in reasons["wrist_ball"]
    assert dict(draft.unused_actuators)["spinner"].startswith("neither a position servo")
    assert dict(draft.unused_actuators)["mimic_servo"] == "drives mimic, which is tied"
    assert draft.sites == ("tip",)


def test_unnamed_joints_and_actuators_are_listed_not_driven(tmp_path):
    body = """<body><joint axis="0 1 0" range="-1 1"/><geom size="0.01" mass="0.1"/>
  <body><joint name="named" axis="0 1 0" range="-1 1"/><geom size="0.01" mass="0.1"/>
    <body><joint name="ok" axis="0 1 0" range="-1 1"/><geom size="0.01" mass="0.1"/></body></body></body>"""
    actuators = """<position joint="named" kp="5"/><position name="ok" joint="ok" kp="5"/>"""
    draft = draft_robot(write_model(tmp_path, body, actuators))
    assert [j.name for j in draft.joints] == ["ok"]
    reasons = dict(draft.undriven)
    assert "no actuator" in reasons["(unnamed joint #0)"]
    assert "has no name" in reasons["named"]


def test_a_model_with_nothing_to_drive_is_refused(tmp_path):
    path = write_model(tmp_path, '<body><joint name="j"/><geom size="0.01" mass="0.1"/></body>')
    with pytest.raises(RobotConfigError, match="no hinge or slide joint driven"):
        draft_robot(path)


# ------------------------------------------------------------------------------------------- the YAML text
@pytest.mark.parametrize("robot", ["slide_gripper", "five_joint", "humanoid20", "renamed", "general"])
def test_the_file_loads_with_limits_rounded_inwards(tmp_path, robot):
    draft = draft_robot(ROBOTS / robot / "model.xml")
    out = tmp_path / "robot.yaml"
    out.write_text(format_robot_draft(draft, out))
    loaded = load_robot(out)
    assert loaded.joint_names == tuple(j.name for j in draft.joints)
    for spec, joint in zip(loaded.joints, draft.joints, strict=True):
        step = 1e-4 if joint.kind == "slide" else math.radians(0.1)  # 0.1 mm, 0.1 deg
        assert joint.lower <= spec.lower < joint.lower + step + 1e-12
        assert joint.upper - step - 1e-12 < spec.upper <= joint.upper
        assert 0.0 < spec.velocity_limit <= joint.velocity_limit
        assert spec.velocity_limit > 0.89 * joint.velocity_limit  # two significant digits, rounded down
        assert 0.89 * joint.acceleration_limit < spec.acceleration_limit <= joint.acceleration_limit
        assert spec.actuator == joint.actuator and spec.kind == joint.kind
        assert spec.servo is not None and spec.servo.model == joint.servo_model
        assert spec.servo.scale == pytest.approx(joint.servo_scale)
        assert spec.home == pytest.approx(joint.home, abs=1e-4)
        assert (spec.gains is None) == (joint.gains is None)
    assert (loaded.base == "floating") and (
        ("base: floating" in out.read_text()) == (draft.free_joint is not None)
    )


def test_names_that_yaml_would_misread_are_quoted(tmp_path):
    body = """<body><joint name="on" axis="0 1 0" range="-1 1"/><geom size="0.01" mass="0.1"/>
  <body><joint name="2nd joint" axis="0 1 0" range="-1 1"/><geom size="0.01" mass="0.1"/></body></body>"""
    actuators = """<position name="on" joint="on" kp="5" forcerange="-1 1"/>
<position name="act: 2" joint="2nd joint" kp="5" forcerange="-1 1"/>"""
    path = write_model(tmp_path, body, actuators)
    out = tmp_path / "robot.yaml"
    out.write_text(format_robot_draft(draft_robot(path), out))
    robot = load_robot(out)
    assert robot.joint_names == ("on", "2nd joint")
    assert robot.joints[1].actuator == "act: 2"
    assert "model: m.xml" in out.read_text()  # beside the robot file: a relative path


def test_the_actuated_joint_of_an_equality_pair_is_drafted_and_the_other_is_its_mimic(tmp_path):
    # OpenManipulator-X / WidowX shape: the servo drives joint1 of the pair, the other finger follows.
    body = """
<body name="hand"><joint name="wrist" axis="0 1 0" range="-1 1"/><geom size="0.02" mass="0.2"/>
  <body name="left"><joint name="gripper_left" type="slide" axis="0 1 0" range="-0.01 0.019"/>
    <geom size="0.005" mass="0.02"/></body>
  <body name="right"><joint name="gripper_right" type="slide" axis="0 -1 0" range="-0.01 0.019"/>
    <geom size="0.005" mass="0.02"/></body>
</body>"""
    actuators = """
<position name="wrist" joint="wrist" kp="5" forcerange="-1 1"/>
<position name="gripper" joint="gripper_left" kp="50" forcerange="-5 5"/>"""
    extra = """<equality><joint name="fingers" joint1="gripper_left" joint2="gripper_right"/></equality>"""
    draft = draft_robot(write_model(tmp_path, body, actuators, extra))
    assert [j.name for j in draft.joints] == ["wrist", "gripper_left"]
    reasons = dict(draft.undriven)
    assert set(reasons) == {"gripper_right"}
    assert "tied to gripper_left by equality fingers" in reasons["gripper_right"]
    assert "mimic" in reasons["gripper_right"]
    assert not draft.unused_actuators


def test_the_base_is_the_free_joint_that_carries_the_robot_and_other_free_bodies_are_scenery(tmp_path):
    # Stretch shape: the robot's own free base, then a free table box in the scene.
    body = """
<body name="robot_base"><freejoint name="base_free"/><geom size="0.1" mass="5"/>
  <body name="lift_link"><joint name="lift" type="slide" axis="0 0 1" range="0 1"/><geom size="0.02" mass="0.5"/></body>
</body>
<body name="table_box" pos="1 0 0"><freejoint name="box_free"/><geom type="box" size="0.1 0.1 0.1" mass="1"/></body>"""
    actuators = """<position name="lift" joint="lift" kp="100" forcerange="-50 50"/>"""
    path = write_model(tmp_path, body, actuators)
    draft = draft_robot(path)
    assert draft.free_joint == "base_free"
    assert draft.scenery == ("box_free",)
    text = format_robot_draft(draft, tmp_path / "r.yaml", "player robot init m.xml --out r.yaml")
    assert "box_free" in text and "scenery" in text
    assert "free joint (base_free)" in text


def test_the_ends_of_the_chains_are_listed_as_tool_bodies(tmp_path):
    body = """
<body name="base_link"><joint name="yaw" axis="0 0 1" range="-1 1"/><geom size="0.02" mass="0.2"/>
  <body name="upper"><joint name="pitch" axis="0 1 0" range="-1 1"/><geom size="0.02" mass="0.2"/>
    <body name="gripper_link"><geom size="0.01" mass="0.05"/></body>
    <body name="camera_link"><geom size="0.01" mass="0.05"/></body>
  </body>
</body>
<body name="table"><geom type="box" size="0.2 0.2 0.01"/></body>"""
    actuators = """<position name="yaw" joint="yaw" kp="5"/><position name="pitch" joint="pitch" kp="5"/>"""
    draft = draft_robot(write_model(tmp_path, body, actuators))
    assert draft.sites == ()
    assert draft.tool_bodies == ("gripper_link", "camera_link")  # not the table: no driven joint moves it
    text = format_robot_draft(draft, tmp_path / "r.yaml", "player robot init m.xml --out r.yaml")
    assert "Tool bodies" in text and "gripper_link, camera_link" in text


def test_a_range_lopsided_past_half_a_turn_gets_a_centring_servo_offset_the_bus_accepts(tmp_path):
    from player.backends.dynamixel.backend import DynamixelBackend

    body = """
<body name="a"><joint name="wrist_yaw" axis="0 0 1" range="-0.3 5.2"/><geom size="0.02" mass="0.1"/>
  <body name="b"><joint name="centred" axis="0 1 0" range="-1.5 1.5"/><geom size="0.02" mass="0.1"/></body>
</body>"""
    actuators = """<position name="wrist_yaw" joint="wrist_yaw" kp="5" forcerange="-1 1"/>
<position name="centred" joint="centred" kp="5" forcerange="-1 1"/>"""
    model = write_model(tmp_path, body, actuators)
    draft = draft_robot(model)
    wrist, centred = draft.joints
    assert centred.servo_offset == 0.0  # fits half a turn either side of 0: the servo centre stays at zero
    assert math.degrees(wrist.servo_offset) == pytest.approx(
        math.degrees((wrist.lower + wrist.upper) / 2), abs=0.05
    )
    assert any("servo offset" in note for note in wrist.notes)
    out = tmp_path / "r.yaml"
    out.write_text(format_robot_draft(draft, out, "player robot init m.xml --out r.yaml"))
    robot = load_robot(out)
    assert math.degrees(robot.joint("wrist_yaw").servo.offset_rad) == pytest.approx(
        math.degrees(wrist.servo_offset), abs=0.06
    )
    DynamixelBackend(robot, port="/dev/null")  # the bus takes its limits: nothing is refused before the port


def test_the_bus_refusal_of_lopsided_limits_says_which_offset_would_fit(tmp_path):
    from player.backends.dynamixel.backend import DynamixelBackend

    body = """<body name="a"><joint name="wrist_yaw" axis="0 0 1" range="-0.3 5.2"/><geom size="0.02" mass="0.1"/></body>"""
    actuators = """<position name="wrist_yaw" joint="wrist_yaw" kp="5" forcerange="-1 1"/>"""
    model = write_model(tmp_path, body, actuators)
    out = tmp_path / "r.yaml"
    out.write_text(format_robot_draft(draft_robot(model), out, "x").replace("offset: 140.4", "offset: 0"))
    assert "offset: 0," in out.read_text()
    with pytest.raises(
        RobotConfigError,
        match=r"joints\.wrist_yaw\.limits: .* deg map to pulses .*servo\.offset: 140\.4 deg centres them",
    ):
        DynamixelBackend(load_robot(out), port="/dev/null")


@pytest.mark.parametrize("kind", ["hinge", "slide"])
def test_a_light_damping_cannot_draft_a_speed_the_servo_cannot_reach(tmp_path, kind):
    # A Stretch-like lift (slide) and a wrist whose damping is tiny: force / damping is 15-18x the servo's speed.
    joint = (
        '<joint name="j" type="slide" axis="0 0 1" range="0 0.05" damping="0.05"/>'
        if kind == "slide"
        else '<joint name="j" axis="0 0 1" range="-1.5 1.5" damping="0.005"/>'
    )
    body = f'<body name="a">{joint}<geom size="0.02" mass="0.1"/></body>'
    model = write_model(tmp_path, body, '<position name="j" joint="j" kp="50" forcerange="-3 3"/>')
    drafted = draft_robot(model).joints[0]
    from player.kinematics.robot_draft import SERVO_TABLE

    rating = next(r for r in SERVO_TABLE if r.model == drafted.servo_model)
    servo_speed = rating.no_load_speed / drafted.servo_scale  # at the joint: rad/s, or m/s through the pinion
    assert drafted.velocity_limit == pytest.approx(0.5 * servo_speed)
    assert (
        3.0 / (0.05 if kind == "slide" else 0.005) > 10 * servo_speed
    )  # the model alone would draft far more
    assert any("capped by the" in note for note in drafted.notes)


def check_draft(tmp_path, model, capsys) -> int:
    """Write the draft of ``model`` and run `player check` on it with an animation holding every joint at home."""
    from player.cli import main

    out = tmp_path / "draft.yaml"
    assert main(["robot", "init", str(model), "--out", str(out), "--force"]) == 0
    robot = load_robot(out)
    tracks = "\n".join(
        f"  {j.name}: {{units: {j.unit}, keys: [[0, {j.display(j.home):g}], [1, {j.display(j.home):g}]]}}"
        for j in robot.joints
    )
    anim = tmp_path / "home.yaml"
    anim.write_text(f"version: 1\ntracks:\n{tracks}\n")
    capsys.readouterr()
    return main(["check", str(anim), "--robot", str(out)])


def test_a_joint_with_infinite_damping_drafts_a_file_check_accepts(tmp_path, capsys):
    body = PENDULUM.format(mass=0.5, length=0.1, armature=0.1, damping="inf")
    model = write_model(tmp_path, body, '<position name="j" joint="j" kp="20" forcerange="-4.1 4.1"/>')
    joint = draft_robot(model).joints[0]
    assert math.isfinite(joint.velocity_limit) and joint.velocity_limit > 0
    assert any("damping is not finite" in note for note in joint.notes)
    assert check_draft(tmp_path, model, capsys) == 0


@pytest.mark.parametrize(
    ("joint", "actuator", "reason"),
    [
        ('range="-1.5 1.5"', 'kp="-5"', "its kp is negative (-5)"),
        (
            'range="-1.5 1.5"',
            'kp="5" ctrlrange="2 3"',
            "ctrlrange [114.6 deg, 171.9 deg] leaves none of the joint's range",
        ),
        ('range="1.5 -1.5"', 'kp="5"', 'its range "1.5 -1.5" is reversed, so MuJoCo leaves it unlimited'),
        ('range="0.2 0.2"', 'kp="5"', 'its range "0.2 0.2" is empty'),
        ('range="-inf 0"', 'kp="5"', "is not one a servo can cover"),  # a traceback once (OverflowError)
        ('range="0 0.002"', 'kp="5"', "is too small to drive"),  # its limits rounded to 0.1 deg met
    ],
)
def test_a_joint_check_would_refuse_is_left_out_with_the_reason(tmp_path, capsys, joint, actuator, reason):
    body = f"""
<body name="a"><joint name="bad" axis="0 1 0" {joint}/><geom size="0.02" mass="0.1"/>
  <body name="b"><joint name="good" axis="0 1 0" range="-1 1"/><geom size="0.02" mass="0.1"/></body>
</body>"""
    actuators = f'<position name="bad" joint="bad" {actuator}/><position name="good" joint="good" kp="5"/>'
    model = write_model(tmp_path, body, actuators)
    draft = draft_robot(model)
    assert [j.name for j in draft.joints] == ["good"]
    assert reason in dict(draft.undriven)["bad"]
    assert check_draft(tmp_path, model, capsys) == 0  # what it drafts, check accepts


def test_with_nothing_drivable_the_error_says_why_for_each_joint(tmp_path):
    body = """<body><joint name="j" axis="0 1 0" range="-1 1"/><geom size="0.01" mass="0.1"/></body>"""
    model = write_model(tmp_path, body, '<position joint="j" kp="5"/>')
    with pytest.raises(
        RobotConfigError, match=r"no hinge or slide joint .*\(j: its actuator #0 has no name: name it\)"
    ):
        draft_robot(model)
