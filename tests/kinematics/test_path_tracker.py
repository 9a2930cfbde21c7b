"""Global start and local tracking (player.kinematics.path_tracker) on the shipped 6-joint arm.

Oracles: the paths are forward kinematics of smooth joint paths within the limits and velocity limits, so a
continuous solution is known to exist; what the tracker returns is checked by FK on a separate MjData and by
the joint steps against the velocity limits. A plain warm-started stream from home (the old behaviour) is run on
the same paths to show that they discriminate: it fails most of them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from player.animation import parse_animation
from player.kinematics import IKSolver, compile_pose_tracks, load_model, path_tracker
from player.kinematics.path_tracker import classify_miss, distinct_solutions, spread_seeds, track_path
from player.robot import configs_dir, load_robot
from tests.kinematics.conftest import SiteFK, pose_keys, smooth_joint_path

RATE = 100.0
TIMES = np.arange(201) / RATE
TOL_P = 5e-4
TOL_O = math.radians(0.1)


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def model(robot):
    return load_model(robot)


@pytest.fixture(scope="module")
def solver(robot, model):
    return IKSolver(robot, "tool", model=model)


@pytest.fixture(scope="module")
def step_limits(robot):
    return np.array([j.velocity_limit / RATE for j in robot.joints])


def path_targets(solver, q):
    def sample(t):
        return tuple(a.copy() for a in solver.forward(q(t)))

    return [sample(t) for t in TIMES], sample


def assert_solved(robot, model, q_table, targets, step_limits):
    fk = SiteFK(model, robot, "tool")
    for q, (pos, quat) in zip(q_table, targets, strict=True):
        got_pos, got_rot = fk(q)
        w, x, y, z = quat
        from scipy.spatial.transform import Rotation

        assert np.linalg.norm(got_pos - pos) <= TOL_P
        assert (got_rot.inv() * Rotation.from_quat([x, y, z, w])).magnitude() <= TOL_O
    assert np.all(np.abs(np.diff(q_table, axis=0)) <= step_limits * (1 + 1e-9))
    lower = [j.lower for j in robot.joints]
    upper = [j.upper for j in robot.joints]
    assert np.all(q_table >= lower) and np.all(q_table <= upper)


def warm_stream_from_home(solver, targets, step_limits):
    """The old compiler: one solve from home, then each sample warm-started from the previous one."""
    result = solver.solve(*targets[0], solver.home, max_iterations=200)
    rows, ok = [result.q], result.converged
    for target in targets[1:]:
        result = solver.solve(*target, result.q, min_iterations=1)
        rows.append(result.q)
        ok = ok and result.converged
    return ok and bool(np.all(np.abs(np.diff(np.array(rows), axis=0)) <= step_limits * (1 + 1e-9)))


def test_fk_paths_from_far_starts_solve_from_home(robot, model, solver, step_limits):
    naive_failures = 0
    for seed in range(2, 8):
        q = smooth_joint_path(np.random.default_rng(seed), solver.lower, solver.upper)
        targets, sample = path_targets(solver, q)
        path = track_path(solver, targets, sample, RATE, step_limits, solver.home)
        assert path.failures == 0 and path.ok.all() and path.continuous.all()
        assert_solved(robot, model, path.q, targets, step_limits)
        naive_failures += not warm_stream_from_home(solver, targets, step_limits)
    assert naive_failures >= 4  # the paths are hard for a local solver: the old stream failed most of them


@pytest.mark.parametrize("joint", range(6))
def test_paths_swinging_to_within_a_degree_of_a_limit(robot, model, solver, step_limits, joint):
    rng = np.random.default_rng(100 + joint)
    q = smooth_joint_path(rng, solver.lower, solver.upper, near_limit=(joint, 1 if joint % 2 else -1))
    targets, sample = path_targets(solver, q)
    closest = min(min(q(t)[joint] - solver.lower[joint], solver.upper[joint] - q(t)[joint]) for t in TIMES)
    assert closest < math.radians(1.5)
    path = track_path(solver, targets, sample, RATE, step_limits, solver.home)
    assert path.failures == 0
    assert_solved(robot, model, path.q, targets, step_limits)


def test_the_start_nearest_the_preferred_pose_is_kept(solver, step_limits):
    q = smooth_joint_path(np.random.default_rng(6), solver.lower, solver.upper)
    targets, sample = path_targets(solver, q)
    solutions, _ = distinct_solutions(solver, targets[0], [q(0.0), solver.home, *spread_seeds(solver)])
    assert len(solutions) >= 2  # the first pose has several IK branches
    for wanted in solutions[:3]:
        path = track_path(solver, targets, sample, RATE, step_limits, wanted.q)
        if path.failures == 0:
            assert np.allclose(path.q[0], wanted.q, atol=1e-3)


def test_re_seeding_bridges_when_the_start_branch_runs_into_trouble(
    monkeypatch, robot, model, solver, step_limits
):
    # Allow one start branch only, preferring a far branch of the first pose: the path from there fails, and
    # only the re-seed at the failure (tracked back to the start) can find the branch that gets through.
    q = smooth_joint_path(np.random.default_rng(4), solver.lower, solver.upper, amplitude=(0.4, 0.9))
    targets, sample = path_targets(solver, q)
    solutions, _ = distinct_solutions(solver, targets[0], [solver.home, *spread_seeds(solver)])
    monkeypatch.setattr(path_tracker, "MAX_BRANCHES", 1)
    failing = []
    for candidate in solutions:
        tracker = path_tracker._Tracker(solver, targets, sample, RATE, step_limits)
        full, reach = tracker.forward(np.asarray(candidate.q), None)
        if full is not None and full.failures:
            failing.append(candidate)
    assert failing, "no start branch of this path fails: the test would not exercise re-seeding"
    path = track_path(solver, targets, sample, RATE, step_limits, failing[0].q)
    assert path.failures == 0
    assert not np.allclose(path.q[0], failing[0].q, atol=0.05)  # it left the failing branch
    assert_solved(robot, model, path.q, targets, step_limits)


def test_a_near_singular_stretch_is_reported_or_solved_never_silent(robot, model, solver, step_limits):
    # wrist_roll sweeps through 90 deg, where the wrist_yaw axis lines up with wrist_pitch's, while the wrist
    # keeps turning: near the singularity the joint rates the pose path needs may exceed the velocity limits.
    def q(t):
        u = t / 2.0
        return np.radians([10, 15, 70, 60, 70 + 40 * u, 20 * math.sin(math.pi * u)])

    keys = pose_keys(
        SiteFK(model, robot, "tool"), [q(t) for t in np.arange(0, 2.01, 0.25)], np.arange(0, 2.01, 0.25)
    )
    animation = parse_animation({"version": 1, "poses": {"tool": {"keys": keys}}}, "<singular>")
    compiled = compile_pose_tracks(animation, robot, RATE, model=model, initial=q(0.0))
    track = animation.poses["tool"]
    targets = [track.sample(t) for t in compiled.times]
    if compiled.report.is_clean:
        assert_solved(robot, model, compiled.table, targets, step_limits)
    else:
        # Every problem the report lists is real: measured on the table.
        steps = np.abs(np.diff(compiled.table, axis=0))
        for flip in compiled.report.flips:
            k = round(flip.time * RATE)
            j = robot.joint_names.index(flip.joint)
            assert steps[k - 1, j] == pytest.approx(flip.jump) and flip.jump > step_limits[j]
        for interval in compiled.report.unreachable:
            assert interval.max_position_error > TOL_P or interval.max_orientation_error > TOL_O


def test_miss_reasons(robot, model, solver, tmp_path):
    fk = SiteFK(model, robot, "tool")
    down = (0.0, 0.0, 1.0, 0.0)
    assert classify_miss(solver, ((1.2, 0.0, 0.09), down), solver.home) == "position"
    # wrist_yaw at 119 deg (beyond the 115 deg limit) on this branch; the flipped wrist reaches the same pose.
    pos, rot = fk(np.radians([10.0, 10.0, 70.0, 60.0, 20.0, 119.0]))
    x, y, z, w = rot.as_quat()
    target = (pos, (w, x, y, z))
    assert classify_miss(solver, target, solver.home) == "branch"
    # With the base limited to +-10 deg, a pose at 40 deg azimuth is reachable by no branch within the limits
    # (base 40 or -140 deg), but by one once they are lifted.
    text = (configs_dir() / "robots" / "sim_arm.yaml").read_text()
    text = text.replace("model: ../../sim/scene.xml", f"model: {robot.model_path}")
    text = text.replace(
        "limits: {lower: -170, upper: 170, velocity: 200", "limits: {lower: -10, upper: 10, velocity: 200"
    )
    (tmp_path / "narrow.yaml").write_text(text)
    narrow = load_robot(tmp_path / "narrow.yaml")
    narrow_solver = IKSolver(narrow, "tool", model=model)
    pos, rot = fk(np.radians([40.0, 10.0, 70.0, 60.0, 20.0, 30.0]))
    x, y, z, w = rot.as_quat()
    assert classify_miss(narrow_solver, (pos, (w, x, y, z)), narrow_solver.home) == "joint limit"


def test_an_unreachable_interval_says_why(robot, model):
    down = [0.0, 0.0, 1.0, 0.0]
    keys = [
        {"t": 0.0, "position": [0.17, 0.0, 0.09], "quat": down},
        {"t": 1.0, "position": [1.2, 0.0, 0.09], "quat": down},
        {"t": 2.0, "position": [0.17, 0.0, 0.09], "quat": down},
    ]
    animation = parse_animation({"version": 1, "poses": {"tool": {"keys": keys}}}, "far.yaml")
    (interval,) = compile_pose_tracks(animation, robot, 50.0, model=model).report.unreachable
    assert interval.reason == "position"
    assert "out of reach (position)" in interval.format() and "(pose)" in interval.format()


def test_a_path_through_the_stretched_elbow_singularity_keeps_going(robot, model, solver, step_limits):
    # The elbow swings from +25 to -25 deg through 0, where the arm is stretched and the elbow-up and
    # elbow-down branches meet. Damped least squares may bounce back there onto the mirrored branch; whichever
    # branch the tracker keeps must be reached and continuous (within the velocity limits) throughout.
    def q(t):
        u = t / 2.0
        return np.radians([-80, -30 + 10 * u, 25 - 50 * u, 70, 90, -60])

    targets, sample = path_targets(solver, q)
    path = track_path(solver, targets, sample, RATE, step_limits, q(0.0))
    assert path.failures == 0
    assert_solved(robot, model, path.q, targets, step_limits)
