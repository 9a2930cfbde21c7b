import math
import random

import pytest

from player.playback.safety import POSE_TOLERANCE_RAD, STOP_TIME_S, SafetyFilter, preflight, ramp, stop_ramp
from tests.conftest import make_robot

DT = 0.01


def _random_wild_targets(rng, n_joints, n_ticks):
    """Random targets, many of them far beyond the limits and jumping."""
    phases = [rng.uniform(0, 6.28) for _ in range(n_joints)]
    out = []
    for k in range(n_ticks):
        row = []
        for j in range(n_joints):
            base = 3.0 * math.sin(0.5 * k * DT * (j + 1) + phases[j])
            if rng.random() < 0.05:
                base += rng.uniform(-4, 4)
            row.append(base)
        out.append(row)
    return out


@pytest.mark.parametrize("seed", range(8))
def test_filter_never_exceeds_position_velocity_or_acceleration_limits(seed):
    rng = random.Random(seed)
    robot = make_robot(4, vel_deg=rng.uniform(30, 300), acc_deg=rng.uniform(200, 3000))
    start = [rng.uniform(j.lower, j.upper) for j in robot.joints]
    f = SafetyFilter(robot.joints, DT, start)
    prev, prev_v = start, [0.0] * 4
    with pytest.warns(UserWarning):
        for target in _random_wild_targets(rng, 4, 800):
            cmd = f.apply(target)
            for j, spec in enumerate(robot.joints):
                assert spec.lower - 1e-12 <= cmd[j] <= spec.upper + 1e-12
                v = (cmd[j] - prev[j]) / DT
                assert abs(v) <= spec.velocity_limit * (1 + 1e-9)
                assert abs(v - prev_v[j]) <= spec.acceleration_limit * DT * (1 + 1e-6) + 1e-9
                prev_v[j] = v
            prev = cmd
    assert all(c > 0 for c in f.clamp_counts)


def test_filter_passes_motion_within_limits_unchanged(recwarn):
    robot = make_robot(2, vel_deg=180, acc_deg=2000)
    f = SafetyFilter(robot.joints, DT, [0.0, 0.0])
    for k in range(1, 300):
        t = k * DT
        target = [0.3 * math.sin(2 * t) * min(1.0, t), -0.2 * (1 - math.cos(t)) * min(1.0, t)]
        assert f.apply(target) == pytest.approx(target, abs=1e-6)
    assert f.clamp_counts == [0, 0]
    assert not [w for w in recwarn if "safety filter" in str(w.message)]


def test_filter_warns_once_per_joint_naming_it():
    robot = make_robot(2)
    f = SafetyFilter(robot.joints, DT, [0.0, 0.0])
    with pytest.warns(UserWarning) as record:
        for _ in range(50):
            f.apply([10.0, 0.0])
    messages = [str(w.message) for w in record if "safety filter" in str(w.message)]
    assert len(messages) == 1 and messages[0].startswith("j0:")


@pytest.mark.parametrize("seed", range(10))
def test_soft_start_ramp_from_random_pose_stays_within_limits_and_ends_on_goal(seed):
    rng = random.Random(seed)
    robot = make_robot(5, vel_deg=rng.uniform(20, 200), acc_deg=rng.uniform(100, 2000))
    start = [rng.uniform(j.lower, j.upper) for j in robot.joints]
    goal = [rng.uniform(j.lower, j.upper) for j in robot.joints]
    points = ramp(start, goal, robot.joints, DT)
    assert points[-1] == pytest.approx(goal, abs=1e-12)
    prev, prev_v = start, [0.0] * 5
    for p in [*points, goal]:
        for j, spec in enumerate(robot.joints):
            v = (p[j] - prev[j]) / DT
            assert abs(v) <= spec.velocity_limit + 1e-9
            assert abs(v - prev_v[j]) / DT <= spec.acceleration_limit * 1.0001
            prev_v[j] = v
        prev = p
    assert prev_v == pytest.approx([0.0] * 5, abs=1e-6)  # arrives at rest


def test_ramp_is_empty_when_already_there():
    robot = make_robot(2)
    assert ramp([0.1, 0.2], [0.1 + POSE_TOLERANCE_RAD / 2, 0.2], robot.joints, DT) == []


def test_stop_ramp_decelerates_to_rest_within_bounded_time_without_jumps():
    robot = make_robot(3, vel_deg=200, acc_deg=400)
    v0 = [math.radians(200), -math.radians(50), 0.0]
    q0 = [0.0, 0.5, -0.5]
    points = stop_ramp(q0, v0, robot.joints, DT)
    bound = max(STOP_TIME_S, math.radians(200) / math.radians(400)) + DT
    assert len(points) * DT <= bound + 1e-9
    prev, prev_v = q0, v0
    for p in points:
        for j, spec in enumerate(robot.joints):
            v = (p[j] - prev[j]) / DT
            assert abs(v) <= abs(prev_v[j]) + 1e-12  # speed only ever decreases
            assert abs(v - prev_v[j]) <= spec.acceleration_limit * DT * (1 + 1e-9)
            prev_v[j] = v
        prev = p
    assert prev_v == pytest.approx([0.0, 0.0, 0.0], abs=1e-9)


def test_preflight_lists_position_and_velocity_violations_as_intervals():
    robot = make_robot(2, upper_deg=90, vel_deg=100)
    limit = math.radians(90)

    def sample(t):
        return [2.0 * math.sin(t), 0.0 if t < 1.0 else 0.5]  # j0 exceeds 90 deg; j1 jumps at t = 1

    times = [k * DT for k in range(int(3.0 / DT) + 1)]
    found = preflight(sample, robot.joints, times, DT)
    pos = [v for v in found if v.joint == "j0" and v.kind == "position"]
    assert len(pos) == 1
    assert pos[0].start == pytest.approx(math.asin(limit / 2.0), abs=DT)
    assert pos[0].end == pytest.approx(math.pi - math.asin(limit / 2.0), abs=DT)
    assert pos[0].value == pytest.approx(2.0, abs=1e-3) and pos[0].limit == pytest.approx(limit)
    vel = [v for v in found if v.joint == "j1" and v.kind == "velocity"]
    assert len(vel) == 1 and vel[0].time == pytest.approx(1.0, abs=1e-9)
    assert "j1: velocity" in vel[0].describe() and "deg/s" in vel[0].describe()
    assert preflight(lambda t: [0.1 * math.sin(t), 0.0], robot.joints, times, DT) == []


def test_filter_lets_a_motion_within_limits_reach_a_limit_exactly():
    robot = make_robot(1, upper_deg=90, vel_deg=100, acc_deg=500)
    upper = robot.joints[0].upper
    f = SafetyFilter(robot.joints, DT, [0.0])
    n = 200
    for k in range(1, n + 1):
        s = k / n  # quintic rest-to-rest onto the upper limit, well within speed and acceleration limits
        target = upper * s**3 * (10 - 15 * s + 6 * s * s)
        cmd = f.apply([target])
        assert cmd[0] == target
    assert cmd[0] == upper
    assert f.clamp_counts == [0]


def test_moving_at_end_names_joints_that_reach_their_last_key_at_speed():
    from player.playback.safety import moving_at_end

    robot = make_robot(3, vel_deg=100, acc_deg=500)
    times = [k * DT for k in range(101)]

    def sample(t):  # j0 ends at 30 deg/s, j1 ends at rest, j2 ends with a jump faster than its speed limit
        return [math.radians(30) * t, math.radians(10) * (1 - math.cos(math.pi * t)), 0.0 if t < 1.0 else 2.0]

    found = moving_at_end(sample, robot.joints, times, DT)
    assert [m.joint for m in found] == ["j0"]
    assert found[0].speed == pytest.approx(math.radians(30))
    assert found[0].overshoot == pytest.approx(math.radians(30) ** 2 / (2 * math.radians(500)))
    assert "j0 is still moving at 30.0 deg/s" in found[0].describe()


def test_a_nan_target_is_never_sent_and_is_reported():
    """NaN compares false with both limits, so it used to slip through every clamp and out of the process."""
    robot = make_robot(2, vel_deg=100, acc_deg=500)
    f = SafetyFilter(robot.joints, DT, [0.0, 0.0])
    prev, prev_v = [0.0, 0.0], [0.0, 0.0]
    targets = [[0.5 * math.sin(k * DT), 0.2] for k in range(100)]
    for k in (10, 11, 50):
        targets[k][0] = math.nan
    with pytest.warns(UserWarning, match="j0: setpoint limited"):
        for target in targets:
            cmd = f.apply(target)
            for j, spec in enumerate(robot.joints):
                assert spec.lower <= cmd[j] <= spec.upper
                v = (cmd[j] - prev[j]) / DT
                assert abs(v) <= spec.velocity_limit * (1 + 1e-9)
                assert abs(v - prev_v[j]) <= spec.acceleration_limit * DT * (1 + 1e-6) + 1e-9
                prev_v[j] = v
            prev = cmd
    assert f.clamp_counts[0] >= 3


def test_preflight_lists_a_nan_setpoint_as_a_position_violation():
    robot = make_robot(1)
    found = preflight(
        lambda t: [math.nan if 0.1 <= t < 0.15 else 0.0], robot.joints, [k * DT for k in range(30)], DT
    )
    assert [v.kind for v in found] == ["position"] and found[0].start == pytest.approx(0.1)


def test_ramp_is_a_run_up_when_already_there_but_the_motion_starts_moving():
    robot = make_robot(2, vel_deg=100, acc_deg=500)
    points = ramp([0.1, 0.2], [0.1, 0.2], robot.joints, DT, end_velocity=[0.6, 0.0])
    assert points and points[-1] == pytest.approx([0.1, 0.2])
    assert min(p[0] for p in points) < 0.1, "backs up first"
    # arrives at the motion's speed; slow enough a start (half a tick at the limit) needs no run-up
    assert (points[-1][0] - points[-2][0]) / DT == pytest.approx(0.6, rel=0.1)  # a secant of the cubic
    assert ramp([0.1, 0.2], [0.1, 0.2], robot.joints, DT, end_velocity=[0.01, 0.0]) == []


def test_the_quintic_fallback_keeps_its_own_duration():
    """When no cubic arriving at the motion's speed fits (here: the speed points out of the limit it sits on),
    the quintic is as short as it would be without an end speed, not the 30 s the search gave up at."""
    robot = make_robot(1, vel_deg=100, acc_deg=500)
    upper = robot.joints[0].upper
    start, goal = [upper - 0.3], [upper]
    plain = ramp(start, goal, robot.joints, DT)
    with_speed = ramp(start, goal, robot.joints, DT, end_velocity=[1.5])
    assert len(with_speed) == len(plain) and [p[0] for p in with_speed] == pytest.approx(
        [p[0] for p in plain]
    )
    assert ramp(goal, goal, robot.joints, DT, end_velocity=[1.5]) == [], "no run-up past the limit: none"
