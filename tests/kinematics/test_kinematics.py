"""Tests of player.kinematics (IK solver, pose-track compiler, IK report) on the shipped sim arm.

Oracles: forward kinematics on a separate MjData (not the solver's), orientations compared with scipy's Rotation;
reachable pose animations are made by forward kinematics of random joint keyframes, so a solution is known to
exist and the IK's answer at the keys can be compared with the joints the keys came from.
"""

from __future__ import annotations

import math
import re

import mujoco
import numpy as np
import pytest
import yaml
from scipy.interpolate import CubicHermiteSpline
from scipy.spatial.transform import Rotation

from player.animation import load_animation, parse_animation
from player.errors import AnimationError, UnknownNameError
from player.kinematics import (
    POSITION_TOLERANCE,
    CompiledPoses,
    IKSolver,
    chain_joint_names,
    compile_pose_tracks,
    load_model,
)
from player.robot import configs_dir, load_robot

ORIENTATION_TOLERANCE = math.radians(0.1)
#: Joint keyframes are drawn from centre +- amplitude (deg): the elbow stays bent (away from the stretched-arm
#: singularity) and wrist_roll stays away from +-90 deg (wrist_yaw axis parallel to wrist_pitch's).
CENTRE_DEG = np.array([0.0, 10.0, 70.0, 60.0, 0.0, 0.0])
AMPLITUDE_DEG = np.array([50.0, 20.0, 25.0, 25.0, 40.0, 40.0])


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def model(robot):
    return load_model(robot)


@pytest.fixture(scope="module")
def solver(robot, model):
    return IKSolver(robot, "tool", model=model)


class ForwardKinematics:
    """FK oracle on its own MjData: (position, scipy Rotation) of a site for the arm's joint vector."""

    def __init__(self, model, site="tool"):
        self.model = model
        self.data = mujoco.MjData(model)
        self.site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)

    def __call__(self, q):
        self.data.qpos[: len(q)] = q
        mujoco.mj_kinematics(self.model, self.data)
        return self.data.site_xpos[self.site].copy(), Rotation.from_matrix(
            self.data.site_xmat[self.site].reshape(3, 3)
        )


def rotation(quat_wxyz):
    w, x, y, z = quat_wxyz
    return Rotation.from_quat([x, y, z, w])


def pose_document(fk, joint_keys, times, **track_options):
    keys = []
    for t, q in zip(times, joint_keys, strict=True):
        pos, rot = fk(q)
        x, y, z, w = rot.as_quat()
        keys.append(
            {"t": float(t), "position": pos.tolist(), "quat": [float(w), float(x), float(y), float(z)]}
        )
    return {"version": 1, "poses": {"tool": {"keys": keys, **track_options}}}


def random_joint_keys(seed, count):
    rng = np.random.default_rng(seed)
    return np.radians(CENTRE_DEG + AMPLITUDE_DEG * rng.uniform(-1.0, 1.0, (count, 6)))


# --- the solver ---------------------------------------------------------------------------------------------


def test_chain_is_the_six_arm_joints(robot, model):
    assert chain_joint_names(model, robot, "tool") == robot.joint_names


def test_solver_reaches_random_reachable_poses_from_nearby_starts(solver, model):
    fk = ForwardKinematics(model)
    rng = np.random.default_rng(3)
    for q_true in random_joint_keys(4, 40):
        pos, rot = fk(q_true)
        x, y, z, w = rot.as_quat()
        start = q_true + rng.normal(0.0, 0.2, 6)
        result = solver.solve(pos, (w, x, y, z), start, max_iterations=200)
        assert result.converged
        got_pos, got_rot = fk(result.q)
        assert np.linalg.norm(got_pos - pos) <= POSITION_TOLERANCE
        assert (got_rot.inv() * rot).magnitude() <= ORIENTATION_TOLERANCE
        # The reported errors are the measured ones.
        assert result.position_error == pytest.approx(np.linalg.norm(got_pos - pos), abs=1e-9)
        assert result.orientation_error == pytest.approx((got_rot.inv() * rot).magnitude(), abs=1e-7)


def test_solver_accepts_either_quaternion_sign(solver, model):
    fk = ForwardKinematics(model)
    q_true = random_joint_keys(5, 1)[0]
    pos, rot = fk(q_true)
    x, y, z, w = rot.as_quat()
    a = solver.solve(pos, (w, x, y, z), q_true + 0.1)
    b = solver.solve(pos, (-w, -x, -y, -z), q_true + 0.1)
    assert a.converged and b.converged
    assert np.allclose(a.q, b.q, atol=1e-6)


def test_solver_never_leaves_the_limits_and_reports_what_it_missed(robot, solver, model):
    fk = ForwardKinematics(model)
    # The MJCF range of wrist_yaw is 5 deg wider than the robot's limit: a pose made with the joint at 119 deg
    # is reachable by the model but not within the limits the player enforces.
    q_true = np.radians([10.0, 10.0, 70.0, 60.0, 20.0, 119.0])
    pos, rot = fk(q_true)
    x, y, z, w = rot.as_quat()
    result = solver.solve(pos, (w, x, y, z), np.radians([10.0, 10.0, 70.0, 60.0, 20.0, 100.0]))
    assert not result.converged
    assert all(lo <= v <= hi for v, lo, hi in zip(result.q, solver.lower, solver.upper, strict=True))
    assert result.q[5] == pytest.approx(robot.joint("wrist_yaw").upper)
    got_pos, got_rot = fk(result.q)
    assert result.position_error == pytest.approx(np.linalg.norm(got_pos - pos), abs=1e-9)
    assert result.orientation_error == pytest.approx((got_rot.inv() * rot).magnitude(), abs=1e-7)
    assert result.orientation_error > ORIENTATION_TOLERANCE


# --- compiling pose tracks -----------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_round_trip_fk_of_compiled_joints_matches_the_interpolated_pose(robot, model, seed):
    fk = ForwardKinematics(model)
    times = np.arange(6) * 1.5
    joint_keys = random_joint_keys(seed, len(times))
    animation = parse_animation(pose_document(fk, joint_keys, times), "<test>")
    rate = 100.0
    compiled = compile_pose_tracks(animation, robot, rate, model=model)
    assert compiled.report.is_clean, compiled.report.format()
    track = animation.poses["tool"]
    assert len(compiled.table) == round(animation.duration * rate) + 1
    for k, row in enumerate(compiled.table):
        pos, quat = track.sample(k / rate)
        got_pos, got_rot = fk(row)
        assert np.linalg.norm(got_pos - pos) <= POSITION_TOLERANCE
        assert (got_rot.inv() * rotation(quat)).magnitude() <= ORIENTATION_TOLERANCE
        assert compiled.positions(k / rate) == row.tolist()
    # Warm starting keeps the branch the keys came from: at every key the IK answer is the joints of that key.
    for t, q_key in zip(times, joint_keys, strict=True):
        assert np.allclose(compiled.positions(t), q_key, atol=math.radians(0.5))
    # Continuity: no step between consecutive rows faster than the velocity limits (else a flip is reported).
    steps = np.abs(np.diff(compiled.table, axis=0)) * rate
    assert np.all(steps <= [j.velocity_limit for j in robot.joints])


def test_compiled_poses_is_a_motion_interpolating_rows(robot, model):
    animation = load_animation(configs_dir() / "animations" / "pose_demo.yaml")
    compiled = compile_pose_tracks(animation, robot, 50.0, model=model)
    assert isinstance(compiled, CompiledPoses)
    assert compiled.joint_names == robot.joint_names
    assert compiled.duration == animation.duration
    assert compiled.report.is_clean, compiled.report.format()
    with pytest.raises(ValueError):
        compiled.table[0, 0] = 1.0
    q = compiled.positions(0.123)
    assert all(type(v) is float for v in q)
    # A C1 cubic through the rows (Catmull-Rom on the rows): scipy's Hermite spline with numpy's central
    # differences as the oracle; the velocity has no corner at a row, where straight lines would put one.
    times = compiled.times
    oracle = CubicHermiteSpline(times, compiled.table, np.gradient(compiled.table, times, axis=0))
    for t in (0.123, 3.001, 7.77, 9.99):
        assert np.allclose(compiled.positions(t), oracle(t), atol=1e-12)
    assert compiled.positions(6 / 50) == compiled.table[6].tolist()
    eps = 1e-7
    before = (np.array(compiled.positions(0.3)) - compiled.positions(0.3 - eps)) / eps
    after = (np.array(compiled.positions(0.3 + eps)) - compiled.positions(0.3)) / eps
    assert np.allclose(before, after, atol=1e-4 + 1e-3 * np.abs(before).max())
    assert compiled.positions(-1.0) == compiled.table[0].tolist()
    assert compiled.positions(animation.duration + 5.0) == compiled.table[-1].tolist()
    rows = compiled.table
    assert np.all(rows >= [j.lower for j in robot.joints]) and np.all(rows <= [j.upper for j in robot.joints])


def test_joint_limits_hold_over_an_animation_that_asks_for_more(robot, model):
    fk = ForwardKinematics(model)
    # wrist_yaw keyed from 90 to 119 deg and back: beyond the robot's 115 deg limit (the MJCF allows 120).
    joint_keys = np.radians([[0, 10, 70, 60, 0, 90], [0, 10, 70, 60, 0, 119], [0, 10, 70, 60, 0, 90]])
    animation = parse_animation(pose_document(fk, joint_keys, [0.0, 1.0, 2.0]), "<test>")
    compiled = compile_pose_tracks(animation, robot, 100.0, model=model)
    lower = np.array([j.lower for j in robot.joints])
    upper = np.array([j.upper for j in robot.joints])
    assert np.all(compiled.table >= lower) and np.all(compiled.table <= upper)
    assert compiled.table[:, 5].max() == pytest.approx(upper[5])
    (interval,) = compiled.report.unreachable
    assert 0.0 < interval.start < 1.0 < interval.end < 2.0
    assert interval.max_orientation_error_deg > 0.1


def test_unreachable_target_far_outside_the_workspace_is_reported(robot, model):
    down = [0.0, 0.0, 1.0, 0.0]
    doc = {
        "version": 1,
        "poses": {
            "tool": {
                "keys": [
                    {"t": 0.0, "position": [0.17, 0.0, 0.09], "quat": down},
                    {"t": 1.0, "position": [1.2, 0.0, 0.09], "quat": down},
                    {"t": 2.0, "position": [1.2, 0.0, 0.09], "quat": down},
                    {"t": 3.0, "position": [0.17, 0.0, 0.09], "quat": down},
                ]
            }
        },
    }
    animation = parse_animation(doc, "far.yaml")
    compiled = compile_pose_tracks(animation, robot, 100.0, model=model)  # does not raise
    report = compiled.report
    assert not report.is_clean
    (interval,) = report.unreachable
    assert interval.site == "tool"
    assert 0.0 < interval.start < 1.0 and 2.0 < interval.end < 3.0
    # The arm reaches about 0.4 m from the base: 1.2 m away is at least 0.7 m out of reach.
    assert interval.max_position_error_mm > 700.0
    assert interval.max_position_error_mm == pytest.approx(compiled.position_errors.max() * 1000)
    line = interval.format()
    assert f"{interval.max_position_error_mm:.2f} mm" in line and "deg" in line
    assert line in report.format().splitlines()
    assert np.all(compiled.table <= [j.upper for j in robot.joints])


def test_branch_flip_near_the_wrist_singularity_is_reported(robot, model):
    fk = ForwardKinematics(model)
    # Two poses a small turn apart whose joint solutions lie on either side of the wrist singularity
    # (wrist_roll = 90 deg lines the wrist_yaw axis up with wrist_pitch's): following the slerp between them
    # needs wrist_pitch and wrist_yaw to swing far faster than their velocity limits.
    joint_keys = np.radians([[0, 15, 75, 60, 80, 25], [0, 15, 75, 60, 100, -25]])
    animation = parse_animation(pose_document(fk, joint_keys, [0.0, 1.0]), "<test>")
    compiled = compile_pose_tracks(animation, robot, 100.0, model=model, initial=joint_keys[0])
    flips = {f.joint: f for f in compiled.report.flips}
    assert "wrist_pitch" in flips
    flip = flips["wrist_pitch"]
    assert flip.limit == pytest.approx(robot.joint("wrist_pitch").velocity_limit / 100.0)
    assert flip.jump > 2 * flip.limit
    k = round(flip.time * 100.0)
    assert flip.jump == pytest.approx(abs(compiled.table[k, 3] - compiled.table[k - 1, 3]))
    assert "branch flip" in flip.format() and "wrist_pitch" in flip.format()
    assert not compiled.report.is_clean


def test_pose_on_unknown_site_lists_the_known_sites(robot, model):
    doc = {
        "version": 1,
        "poses": {"gripper_tip": {"keys": [{"t": 0, "position": [0.2, 0, 0.1], "quat": [1, 0, 0, 0]}]}},
    }
    animation = parse_animation(doc, "site.yaml")
    with pytest.raises(UnknownNameError) as info:
        compile_pose_tracks(animation, robot, 100.0, model=model)
    assert "gripper_tip" in str(info.value) and "tool" in info.value.valid
    assert "site.yaml" in str(info.value)


def test_joint_track_on_a_chain_joint_names_both_tracks(robot, model):
    doc = {
        "version": 1,
        "tracks": {"elbow": {"keys": [[0, 60], [1, 70]]}},
        "poses": {"tool": {"keys": [{"t": 0, "position": [0.17, 0, 0.09], "quat": [0, 0, 1, 0]}]}},
    }
    animation = parse_animation(doc, "mixed.yaml")
    with pytest.raises(AnimationError) as info:
        compile_pose_tracks(animation, robot, 100.0, model=model)
    message = str(info.value)
    assert "'elbow'" in message and "'tool'" in message and "mixed.yaml" in message


# --- mixed animations: a joint outside the chain (test-only arm with a gripper) ------------------------------

GRIPPER_ARM = """
<mujoco model="gripper_arm">
  <compiler angle="radian"/>
  <worldbody>
    <body name="l0" pos="0 0 0.05">
      <joint name="base" axis="0 0 1" range="-3 3"/><geom type="cylinder" size="0.04 0.03"/>
      <body name="l1" pos="0 0 0.06">
        <joint name="shoulder" axis="0 1 0" range="-2 2"/><geom type="capsule" fromto="0 0 0 0 0 0.15" size="0.02"/>
        <body name="l2" pos="0 0 0.15">
          <joint name="elbow" axis="0 1 0" range="-2.5 2.5"/><geom type="capsule" fromto="0 0 0 0.14 0 0" size="0.02"/>
          <body name="l3" pos="0.14 0 0">
            <joint name="wrist_pitch" axis="0 1 0" range="-2 2"/><geom type="sphere" size="0.015"/>
            <body name="l4" pos="0.03 0 0">
              <joint name="wrist_roll" axis="1 0 0" range="-3 3"/><geom type="box" size="0.015 0.015 0.015"/>
              <site name="camera" pos="0 0 0.02"/>
              <body name="l5" pos="0.03 0 0">
                <joint name="wrist_yaw" axis="0 0 1" range="-3 3"/><geom type="box" size="0.01 0.02 0.01"/>
                <site name="tool" pos="0.04 0 0"/>
                <body name="finger" pos="0.02 0 0">
                  <joint name="gripper" type="slide" axis="0 1 0" range="0 0.03"/>
                  <geom type="box" size="0.005 0.005 0.02"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture
def gripper_robot(tmp_path):
    (tmp_path / "arm.xml").write_text(GRIPPER_ARM)
    joints = ["base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "wrist_yaw"]
    lines = ["version: 1", "model: arm.xml", "joints:"]
    for i, name in enumerate(joints, start=1):
        lines.append(
            f"  {name}: {{limits: {{lower: -110, upper: 110, velocity: 200, acceleration: 1000}}, servo: {{id: {i}, model: XM430-W350}}}}"
        )
    lines.append(
        "  gripper: {limits: {lower: 0, upper: 1.5, velocity: 50, acceleration: 500}, servo: {id: 7, model: XM430-W350}}"
    )
    (tmp_path / "robot.yaml").write_text("\n".join(lines) + "\n")
    return load_robot(tmp_path / "robot.yaml")


def test_mixed_animation_joint_track_outside_the_chain(gripper_robot):
    model = load_model(gripper_robot)
    assert chain_joint_names(model, gripper_robot, "tool") == gripper_robot.joint_names[:6]
    fk = ForwardKinematics(model)
    joint_keys = np.radians([[0, 20, 60, -40, 0, 0, 0], [30, 10, 70, -50, 20, 10, 0]])
    doc = pose_document(fk, joint_keys, [0.0, 1.0])
    doc["tracks"] = {"gripper": {"keys": [[0.0, 0.0], [1.0, 1.0]]}}
    animation = parse_animation(doc, "mixed.yaml")
    compiled = compile_pose_tracks(animation, gripper_robot, 100.0, model=model, initial=joint_keys[0])
    assert compiled.joint_names == gripper_robot.joint_names[:6]
    assert compiled.report.is_clean, compiled.report.format()
    assert np.allclose(compiled.positions(1.0), joint_keys[1][:6], atol=math.radians(0.5))

    from player.playback.motion import build_motion

    built = build_motion(animation, gripper_robot, 100.0)
    assert built.ik_report is not None and built.ik_report.is_clean
    motion = built.motion
    assert set(motion.joint_names) == set(gripper_robot.joint_names)
    at_end = dict(zip(motion.joint_names, motion.positions(1.0), strict=True))
    assert at_end["gripper"] == pytest.approx(math.radians(1.0))
    assert at_end["elbow"] == pytest.approx(compiled.positions(1.0)[2])


# --- on the simulated arm -------------------------------------------------------------------------------------


def test_sim_tool_orientation_follows_the_interpolated_path(robot, model):
    """Stream the compiled demo into SimBackend at 100 Hz and compare the measured tool orientation with the interpolated one (squad).

    The measured angle is not zero for two physical reasons, both measured here rather than assumed:
    gravity droop of the position servos (a static offset, measured by holding the first pose: 2.8 deg on the
    shipped arm, from ~1.8 deg of shoulder and ~1.1 deg of elbow sag) and the servo lag behind a moving setpoint
    (at most peak angular speed of the path x the largest lag_s: 42 deg/s x 45 ms = 1.9 deg). The test allows
    their sum plus 0.3 deg (5.0 deg); measured: 4.0 deg worst case, 2.9 deg on average. An IK that ignored
    orientation or solved the wrong branch would be tens of degrees off.
    """
    from sim.backend import SimBackend

    animation = load_animation(configs_dir() / "animations" / "pose_demo.yaml")
    rate = 100.0
    compiled = compile_pose_tracks(animation, robot, rate, model=model)
    assert compiled.joint_names == robot.joint_names
    track = animation.poses["tool"]

    hold = SimBackend(robot, dt=1 / rate, initial_positions=compiled.positions(0.0))
    for _ in range(200):
        hold.send(compiled.positions(0.0))
    droop = (rotation(hold.tool_pose()[1]).inv() * rotation(track.sample(0.0)[1])).magnitude()

    times = np.arange(0.0, animation.duration, 0.002)
    path = Rotation.from_quat([rotation(track.sample(t)[1]).as_quat() for t in times])
    peak_speed = float(np.max((path[:-1].inv() * path[1:]).magnitude()) / 0.002)
    lag = max(j.lag_s for j in robot.joints)
    bound = droop + peak_speed * lag + math.radians(0.3)

    backend = SimBackend(robot, dt=1 / rate, initial_positions=compiled.positions(0.0))
    angles = []
    for k in range(1, len(compiled.table)):
        backend.send(compiled.positions(k / rate))
        angles.append(
            (rotation(backend.tool_pose()[1]).inv() * rotation(track.sample(k / rate)[1])).magnitude()
        )
    angles = np.array(angles)
    assert math.radians(1.0) < droop < math.radians(5.0)
    assert angles.max() <= bound, (math.degrees(angles.max()), math.degrees(bound))
    # The error tracks the physics, not a drift: the mean stays near the static droop.
    assert abs(angles.mean() - droop) < math.radians(1.0)


def test_shipped_pose_demo_is_clean_at_500_hz(robot, model):
    animation = load_animation(configs_dir() / "animations" / "pose_demo.yaml")
    compiled = compile_pose_tracks(animation, robot, 500.0, model=model)
    assert compiled.report.is_clean, compiled.report.format()
    assert len(compiled.table) == 5001
    assert "every pose reached" in compiled.report.format()


def test_two_pose_tracks_sharing_joints_is_an_error(gripper_robot):
    down = [0.0, 0.0, 1.0, 0.0]
    key = {"t": 0.0, "position": [0.2, 0.0, 0.1], "quat": down}
    doc = {"version": 1, "poses": {"tool": {"keys": [key]}, "camera": {"keys": [key]}}}
    with pytest.raises(AnimationError) as info:
        compile_pose_tracks(parse_animation(doc, "two.yaml"), gripper_robot, 100.0)
    assert "'tool'" in str(info.value) and "'camera'" in str(info.value)


def _robot_with_model(tmp_path, mjcf: str):
    (tmp_path / "arm.xml").write_text(mjcf)
    text = (configs_dir() / "robots" / "sim_arm.yaml").read_text()
    (tmp_path / "robot.yaml").write_text(re.sub(r"^model: .*$", "model: arm.xml", text, count=1, flags=re.M))
    return load_robot(tmp_path / "robot.yaml")


POSE_ONLY = "version: 1\nposes: {tool: {keys: [{t: 0, position: [0.17, 0, 0.09], quat: [0, 0, 1, 0]}]}}"


def test_a_broken_mjcf_is_a_one_line_robot_error(tmp_path, capsys):
    from player.cli import main

    _robot_with_model(tmp_path, "<mujoco><worldbody><body")
    (tmp_path / "a.yaml").write_text(POSE_ONLY)
    code = main(["sample", str(tmp_path / "a.yaml"), "--joints", "--robot", str(tmp_path / "robot.yaml")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1, err  # MuJoCo's message spanned three lines
    assert "arm.xml: cannot load the MJCF model: XML parse error" in err


def test_a_model_without_sites_says_so(tmp_path):
    robot = _robot_with_model(
        tmp_path,
        '<mujoco><worldbody><body><joint name="base"/><geom size="0.1"/></body></worldbody></mujoco>',
    )
    animation = parse_animation(yaml.safe_load(POSE_ONLY), "a.yaml")
    with pytest.raises(
        AnimationError,
        match=r"^a\.yaml: poses\.tool: unknown site or body 'tool'; the robot model .*arm\.xml has no named sites or bodies$",
    ):
        compile_pose_tracks(animation, robot, 100.0)


def test_compile_reports_progress_summing_to_every_sample():
    from player.animation import load_animation
    from player.kinematics import compile_pose_tracks
    from player.robot import configs_dir, load_robot

    animation = load_animation(configs_dir() / "animations" / "pose_demo.yaml")
    counts: list[int] = []
    compiled = compile_pose_tracks(animation, load_robot(), 250.0, progress=counts.append)
    assert sum(counts) == len(animation.poses) * len(compiled.table)
    assert len(counts) > 1  # reported along the way, not only at the end
