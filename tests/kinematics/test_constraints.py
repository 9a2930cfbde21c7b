"""What a pose track constrains, on arms with fewer than six joints, and IK under a floating base.

The 4- and 5-joint arms (tests/kinematics/robots/) follow a pose track made by their own forward kinematics at
the keys; between keys the interpolated pose is generally not one they can take (a 4-joint arm cannot choose its
orientation, a 5-joint arm cannot choose the turn about its tool axis). Oracles: FK on a separate MjData for
position, and scipy rotations for the tool axis; the report is checked against what was asked for.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from player.animation import PoseConstraint, parse_animation
from player.kinematics import IKSolver, chain_joint_names, compile_pose_tracks, load_model
from player.robot import load_robot
from tests.kinematics.conftest import ROBOTS, SiteFK, pose_keys, rotation

RATE = 100.0
TOL_P = 5e-4
TOL_O = math.radians(0.1)
CENTRE_DEG = np.array([0.0, 10.0, 70.0, 60.0, 0.0])
AMPLITUDE_DEG = np.array([50.0, 20.0, 25.0, 25.0, 40.0])


def arm(name):
    robot = load_robot(ROBOTS / f"{name}.yaml")
    return robot, load_model(robot)


def fk_track(robot, model, rng_seed, **fields):
    n = len(robot.joint_names)
    rng = np.random.default_rng(rng_seed)
    joint_keys = np.radians(CENTRE_DEG[:n] + AMPLITUDE_DEG[:n] * rng.uniform(-1, 1, (5, n)))
    times = np.arange(5) * 1.0
    keys = pose_keys(SiteFK(model, robot, "tool"), joint_keys, times)
    doc = {"version": 1, "poses": {"tool": {"keys": keys, **fields}}}
    return parse_animation(doc, f"<{robot.name}>"), joint_keys


def compiled_errors(robot, model, animation, compiled, axis=None):
    """Measured position error (m) and tool-axis or full orientation error (rad) at every table row."""
    fk = SiteFK(model, robot, "tool")
    track = animation.poses["tool"]
    p_err, o_err = [], []
    for t, row in zip(compiled.times, compiled.table, strict=True):
        pos, quat = track.sample(t)
        got_pos, got_rot = fk(row)
        p_err.append(np.linalg.norm(got_pos - pos))
        if axis is None:
            o_err.append((got_rot.inv() * rotation(quat)).magnitude())
        else:
            a, b = got_rot.apply(axis), rotation(quat).apply(axis)
            o_err.append(math.atan2(np.linalg.norm(np.cross(a, b)), np.dot(a, b)))
    return np.array(p_err), np.array(o_err)


@pytest.mark.parametrize("name", ["arm4", "arm5"])
def test_a_full_pose_track_is_reported_unreachable_between_keys(name):
    robot, model = arm(name)
    animation, _ = fk_track(robot, model, 1)
    compiled = compile_pose_tracks(animation, robot, RATE, model=model)
    assert compiled.report.unreachable
    p_err, o_err = compiled_errors(robot, model, animation, compiled)
    assert np.any((p_err > TOL_P) | (o_err > TOL_O))  # the report is right: it did miss
    assert all(i.constrained == "pose" for i in compiled.report.unreachable)


@pytest.mark.parametrize("name", ["arm4", "arm5"])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_position_only_follows_the_position_exactly(name, seed):
    robot, model = arm(name)
    animation, joint_keys = fk_track(robot, model, seed, orientation="none")
    compiled = compile_pose_tracks(animation, robot, RATE, model=model, initial=joint_keys[0])
    assert compiled.report.is_clean, compiled.report.format()
    p_err, o_err = compiled_errors(robot, model, animation, compiled)
    assert p_err.max() <= TOL_P
    assert np.all(compiled.orientation_errors == 0.0)  # nothing constrained, nothing reported
    if name == "arm4":
        assert o_err.max() > TOL_O  # the orientation was free, and it did differ from the keys' quats


# (Seed 3's path asks the elbow for 290 deg/s into its last key, over its 180 deg/s: reported as a flip, rightly.)
@pytest.mark.parametrize("seed", [1, 2, 4])
def test_five_joints_follow_position_and_one_tool_axis(seed):
    robot, model = arm("arm5")
    animation, joint_keys = fk_track(robot, model, seed, align={"axis": [0, 0, 1]})
    assert animation.poses["tool"].constraint == PoseConstraint("align", (0.0, 0.0, 1.0))
    compiled = compile_pose_tracks(animation, robot, RATE, model=model)
    assert compiled.report.is_clean, compiled.report.format()
    p_err, axis_err = compiled_errors(robot, model, animation, compiled, axis=[0, 0, 1])
    assert p_err.max() <= TOL_P and axis_err.max() <= TOL_O
    assert compiled.orientation_errors.max() == pytest.approx(axis_err.max(), abs=1e-6)
    _, full_err = compiled_errors(robot, model, animation, compiled)
    assert full_err.max() > TOL_O  # the turn about the axis was free


def test_four_joints_cannot_align_an_axis_and_the_report_says_so():
    robot, model = arm("arm4")
    animation, _ = fk_track(robot, model, 1, align={"axis": [0, 0, 1]})
    counts: list[int] = []
    compiled = compile_pose_tracks(animation, robot, RATE, model=model, progress=counts.append)
    assert sum(counts) == len(compiled.table)  # also when the first branch fails and others are tried
    assert compiled.report.unreachable
    assert all(i.constrained == "position + tool axis [0, 0, 1]" for i in compiled.report.unreachable)


def test_an_orientation_weight_widens_the_orientation_tolerance_and_favours_position():
    robot, model = arm("arm5")
    animation, _ = fk_track(robot, model, 2, weights={"orientation": 0.01})
    compiled = compile_pose_tracks(animation, robot, RATE, model=model)
    assert compiled.report.is_clean, compiled.report.format()
    p_err, o_err = compiled_errors(robot, model, animation, compiled)
    assert p_err.max() <= TOL_P  # position won
    assert TOL_O < o_err.max() <= TOL_O / 0.01  # orientation missed, within the weighted tolerance (10 deg)


def test_weighted_convergence_is_the_weighted_tolerance():
    robot, model = arm("arm5")
    fk = SiteFK(model, robot, "tool")
    pos, rot = fk(np.radians([0, 10, 70, 60, 0]))
    tilted = rot * rotation((math.cos(0.01), 0.0, 0.0, math.sin(0.01)))  # 1.15 deg about the tool axis
    x, y, z, w = tilted.as_quat()
    q0 = np.radians([0, 10, 70, 60, 0])
    strict = IKSolver(robot, "tool", model=model).solve(pos, (w, x, y, z), q0)
    loose = IKSolver(robot, "tool", model=model, constraint=PoseConstraint(orientation_weight=0.05))
    result = loose.solve(pos, (w, x, y, z), q0)
    assert not strict.converged  # 5 joints cannot turn about the tool axis: 1.15 deg > 0.1 deg
    assert result.converged and result.orientation_error <= TOL_O / 0.05


def test_seed_names_a_joint_of_the_chain():
    robot, model = arm("arm5")
    animation, _ = fk_track(robot, model, 1, orientation="none", seed={"wrist_roll": 10})
    from player.errors import UnknownNameError

    with pytest.raises(UnknownNameError, match=r"poses\.tool\.seed\.wrist_roll.*wrist_yaw"):
        compile_pose_tracks(animation, robot, RATE, model=model)


def test_a_seed_picks_the_branch_to_start_on():
    robot = load_robot()
    model = load_model(robot)
    fk = SiteFK(model, robot, "tool")
    # These poses have two IK branches: the keys' own (base 30 deg, nearest home) and the one over the top
    # (base -150 deg, shoulder, elbow and wrist mirrored). A seed near the second starts the track there.
    joint_keys = np.radians([[30, 10, 70, 60, 40, 30], [40, 10, 70, 60, 40, 30]])
    keys = pose_keys(fk, joint_keys, [0.0, 1.0])
    plain = parse_animation({"version": 1, "poses": {"tool": {"keys": keys}}}, "<plain>")
    seed = {"base": -150, "shoulder": -10, "elbow": -70, "wrist_pitch": -60, "wrist_roll": -140}
    seeded = parse_animation({"version": 1, "poses": {"tool": {"keys": keys, "seed": seed}}}, "<seeded>")
    a = compile_pose_tracks(plain, robot, RATE, model=model)
    b = compile_pose_tracks(seeded, robot, RATE, model=model)
    assert a.report.is_clean and b.report.is_clean, (a.report.format(), b.report.format())
    assert np.allclose(a.table[0], joint_keys[0], atol=1e-3)
    assert abs(b.table[0, 0] - math.radians(-150)) < math.radians(1)
    p_err, o_err = compiled_errors(robot, model, seeded, b)
    assert p_err.max() <= TOL_P and o_err.max() <= TOL_O


# --- a floating base ------------------------------------------------------------------------------------------


def test_a_free_joint_base_is_held_at_its_present_pose():
    robot = load_robot(ROBOTS / "floating_torso.yaml")
    model = load_model(robot)
    assert chain_joint_names(model, robot, "hand") == robot.joint_names  # the free joint is not solved
    qpos = model.qpos0.copy()
    qpos[:3] = [0.3, -0.2, 0.9]
    qpos[3:7] = [math.cos(0.3), 0.0, 0.0, math.sin(0.3)]  # the torso turned 34 deg about z
    fk = SiteFK(model, robot, "hand", qpos=qpos)
    rng = np.random.default_rng(7)
    joint_keys = np.radians(
        [0, 10, 70, 60, 0, 0] + np.array([40, 20, 25, 25, 40, 40]) * rng.uniform(-1, 1, (4, 6))
    )
    keys = pose_keys(fk, joint_keys, [0.0, 1.0, 2.0, 3.0])
    animation = parse_animation({"version": 1, "poses": {"hand": {"keys": keys}}}, "<torso>")
    compiled = compile_pose_tracks(animation, robot, RATE, model=model, held_qpos=qpos, initial=joint_keys[0])
    assert compiled.report.is_clean, compiled.report.format()
    track = animation.poses["hand"]
    for t, row in zip(compiled.times[::10], compiled.table[::10], strict=True):
        pos, quat = track.sample(t)
        got_pos, got_rot = fk(row)
        assert np.linalg.norm(got_pos - pos) <= TOL_P
        assert (got_rot.inv() * rotation(quat)).magnitude() <= TOL_O
    # Held, not moved: the same targets with the torso where the model puts it are a different problem.
    elsewhere = compile_pose_tracks(animation, robot, RATE, model=model, initial=joint_keys[0])
    assert not elsewhere.report.is_clean or not np.allclose(elsewhere.table, compiled.table, atol=1e-3)
