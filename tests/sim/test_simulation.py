"""Tests of the MJCF arm and ArmSimulation: the model, its numbers, and the servo behaviour they produce."""

from __future__ import annotations

import math
import re

import mujoco
import numpy as np
import pytest

from player.errors import RobotConfigError
from player.robot import load_robot
from sim import ARM_XML, SCENE_XML
from sim.simulation import ArmSimulation

ROBOT = load_robot()
NAMES = ROBOT.joint_names
HOME = np.array(ROBOT.home)

# The XM430-W350 figures the model is built from (sim/README.md derives each one).
STALL_TORQUE = 4.1  # N m at 12 V
NO_LOAD_SPEED = 46.0 * 2.0 * math.pi / 60.0  # rad/s
KP = 800 / 128 * (STALL_TORQUE / 885) * (4096 / (2.0 * math.pi))  # N m/rad
DAMPING = STALL_TORQUE / NO_LOAD_SPEED  # N m s/rad


@pytest.fixture
def arm() -> ArmSimulation:
    return ArmSimulation(SCENE_XML, NAMES)


def sine_lag(joint: int, freq: float = 0.5, amp: float = 0.25, periods: int = 3) -> float:
    """Lag (s) of the measured position behind a sine setpoint on one joint, from the fitted phase.

    Each step's setpoint is the sine at the middle of the step, so that holding it for the step adds no delay
    (a zero-order hold of length dt delays by dt / 2): this is the servo's own lag.
    """
    sim = ArmSimulation(SCENE_XML, NAMES)
    dt = sim.timestep
    settle = 1.0
    n = round((settle + periods / freq) / dt)
    omega = 2.0 * math.pi * freq
    target = HOME.copy()
    times = np.arange(1, n + 1) * dt  # measured after each step
    measured = np.empty(n)
    for i in range(n):
        target[joint] = HOME[joint] + amp * math.sin(omega * (i + 0.5) * dt)
        sim.set_targets(target)
        sim.step(dt)
        measured[i] = sim.positions()[joint]
    keep = times > settle
    basis = np.column_stack([np.sin(omega * times[keep]), np.cos(omega * times[keep]), np.ones(keep.sum())])
    a, b, _ = np.linalg.lstsq(basis, measured[keep], rcond=None)[0]
    # measured = R sin(omega t - phase): a = R cos(phase), b = -R sin(phase)
    return math.atan2(-b, a) / omega


def test_model_files_load_and_scene_includes_arm() -> None:
    arm_model = mujoco.MjModel.from_xml_path(str(ARM_XML))
    scene = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    assert arm_model.nq == scene.nq == 6
    assert mujoco.mj_name2id(scene, mujoco.mjtObj.mjOBJ_CAMERA, "front") >= 0
    assert mujoco.mj_name2id(scene, mujoco.mjtObj.mjOBJ_GEOM, "floor") >= 0
    assert scene.nlight >= 1
    assert scene.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST


def test_joint_and_actuator_names_match_the_robot_file(arm: ArmSimulation) -> None:
    model = arm.model
    joints = [model.joint(i).name for i in range(model.njnt)]
    actuators = [model.actuator(i).name for i in range(model.nu)]
    assert tuple(joints) == NAMES == ("base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "wrist_yaw")
    assert tuple(actuators) == NAMES
    for i in range(model.nu):
        assert model.joint(int(model.actuator_trnid[i, 0])).name == actuators[i]


def test_servo_parameters_are_the_xm430_figures(arm: ArmSimulation) -> None:
    model = arm.model
    assert KP == pytest.approx(18.9, abs=0.05)
    assert DAMPING == pytest.approx(0.85, abs=0.005)
    np.testing.assert_allclose(model.actuator_gainprm[:, 0], 18.9)
    np.testing.assert_allclose(model.actuator_biasprm[:, 1], -18.9)
    np.testing.assert_allclose(model.actuator_forcerange, [[-STALL_TORQUE, STALL_TORQUE]] * 6)
    np.testing.assert_allclose(model.dof_damping, 0.85)
    np.testing.assert_allclose(model.dof_armature, 0.01)
    # ctrlrange inherits the joint range; the robot file's limits sit inside it.
    np.testing.assert_allclose(model.actuator_ctrlrange, model.jnt_range)
    for i, joint in enumerate(ROBOT.joints):
        lower, upper = model.jnt_range[i]
        assert lower < joint.lower < joint.upper < upper
        assert joint.velocity_limit < NO_LOAD_SPEED


def test_moving_masses_are_servos_plus_brackets(arm: ArmSimulation) -> None:
    model = arm.model
    for name in ("turntable", "upper_arm", "forearm", "wrist_pitch_link", "wrist_roll_link"):
        mass = model.body_mass[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)]
        assert 0.082 < mass < 0.13, name


def test_home_keyframe_is_the_robot_home(arm: ArmSimulation) -> None:
    np.testing.assert_allclose(arm.positions(), HOME, atol=1e-6)
    np.testing.assert_allclose(arm.targets(), HOME, atol=1e-6)
    assert arm.velocities() == (0.0,) * 6
    assert arm.time == 0.0


def test_tool_points_down_at_home_inside_a_desktop_workspace(arm: ArmSimulation) -> None:
    position, quat_wxyz = arm.site_pose("tool")
    assert not position.flags.writeable and not quat_wxyz.flags.writeable
    assert np.linalg.norm(quat_wxyz) == pytest.approx(1.0)
    rotation = np.empty(9)
    mujoco.mju_quat2Mat(rotation, quat_wxyz)
    np.testing.assert_allclose(rotation.reshape(3, 3)[:, 2], [0.0, 0.0, -1.0], atol=1e-6)
    assert 0.1 < position[0] < 0.2 and 0.05 < position[2] < 0.2
    # Straight up, the tool sits at the full reach above the shoulder.
    arm.set_positions([0.0] * 6)
    top, _ = arm.site_pose("tool")
    shoulder = arm.data.xanchor[1]
    assert 0.33 < top[2] - shoulder[2] < 0.4


def test_tool_jacobian_has_full_rank_at_home_and_in_the_workspace(arm: ArmSimulation) -> None:
    rng = np.random.default_rng(7)
    site = mujoco.mj_name2id(arm.model, mujoco.mjtObj.mjOBJ_SITE, "tool")
    lower = np.array([j.lower for j in ROBOT.joints])
    upper = np.array([j.upper for j in ROBOT.joints])
    poses = [HOME] + [rng.uniform(lower, upper) for _ in range(20)]
    well_conditioned = 0
    for q in poses:
        arm.set_positions(q)
        jacp, jacr = np.zeros((3, 6)), np.zeros((3, 6))
        mujoco.mj_jacSite(arm.model, arm.data, jacp, jacr, site)
        sigma = np.linalg.svd(np.vstack([jacp, jacr]), compute_uv=False)
        well_conditioned += sigma[-1] > 1e-3
        if q is HOME:
            assert sigma[-1] > 0.04, sigma  # 0.062 measured
    assert well_conditioned >= 18  # random poses may fall near a wrist or elbow singularity, rarely


def test_gravity_sag_is_gravity_torque_over_kp(arm: ArmSimulation) -> None:
    arm.step(3.0)
    sag = np.array(arm.positions()) - HOME
    np.testing.assert_allclose(arm.velocities(), 0.0, atol=1e-6)
    # Independent check: at rest, the servo torque equals the gravity torque MuJoCo computes at that pose,
    # and a P-only servo's error is torque / kp.
    gravity = arm.data.qfrc_bias.copy()
    np.testing.assert_allclose(sag * arm.model.actuator_gainprm[:, 0], -gravity, atol=1e-5)
    # The figure: about 30 mrad at the shoulder, the most loaded joint; a bit less at the elbow.
    assert 0.020 < sag[1] < 0.040  # positive: the arm leans towards +x and droops further
    assert 0.012 < sag[2] < 0.030
    np.testing.assert_allclose(sag[[0, 4, 5]], 0.0, atol=1e-9)


@pytest.mark.parametrize("joint", range(6), ids=NAMES)
def test_lag_behind_a_sine_matches_damping_over_kp_and_the_robot_file(joint: int) -> None:
    lag = sine_lag(joint)
    # For J q'' + b q' + kp q = kp u the delay at low frequency is b / kp (45 ms); inertia and gravity
    # move it by under 2 ms at 0.5 Hz on this arm.
    assert lag == pytest.approx(DAMPING / KP, abs=0.002)
    assert lag == pytest.approx(ROBOT.joints[joint].lag_s, abs=0.0005)


@pytest.mark.parametrize("joint", range(6), ids=NAMES)
def test_step_response_is_bounded_by_the_force_range(arm: ArmSimulation, joint: int) -> None:
    target = HOME.copy()
    target[joint] += -0.5 if joint == 1 else 0.5
    arm.set_targets(target)
    efforts, speeds = [], []
    for _ in range(500):
        arm.step(0.002)
        efforts.append(abs(arm.efforts()[joint]))
        speeds.append(abs(arm.velocities()[joint]))
    assert max(efforts) == pytest.approx(STALL_TORQUE)  # saturates: kp * 0.5 rad is far above stall
    assert max(efforts) <= STALL_TORQUE + 1e-9
    # Stall torque against the damping caps the speed at the no-load speed (gravity adds a little).
    assert max(speeds) < 1.1 * NO_LOAD_SPEED
    assert abs(arm.positions()[joint] - target[joint]) < 0.04  # settled within a second, to the sag


def test_limp_joint_falls_under_gravity_and_holds_again(arm: ArmSimulation) -> None:
    arm.step(1.0)
    before = np.array(arm.positions())
    arm.set_limp(1, True)
    assert arm.is_limp(1)
    arm.step(0.5)
    after = np.array(arm.positions())
    assert after[1] - before[1] > 0.1  # the arm leans forward (+x): the shoulder tips further forward
    assert arm.efforts()[1] == 0.0
    np.testing.assert_allclose(after[[0, 4, 5]], before[[0, 4, 5]], atol=1e-3)
    arm.set_limp(1, False)
    assert not arm.is_limp(1)
    arm.set_targets(after)
    arm.step(1.0)
    assert abs(arm.positions()[1] - after[1]) < 0.04


def test_step_carries_the_fraction_of_a_timestep(arm: ArmSimulation) -> None:
    assert arm.timestep == pytest.approx(0.002)
    arm.step(0.0015)
    assert arm.time == 0.0
    arm.step(0.0015)
    assert arm.time == pytest.approx(0.002)
    for _ in range(10):
        arm.step(0.0015)
    assert arm.time == pytest.approx(0.018)  # 0.018 s requested, 9 whole steps


def test_set_positions_teleports_the_chosen_joints(arm: ArmSimulation) -> None:
    arm.set_positions([0.3, -0.2], indices=[0, 4])
    q = arm.positions()
    assert q[0] == 0.3 and q[4] == -0.2
    assert q[1] == pytest.approx(HOME[1])
    assert arm.velocities() == (0.0,) * 6


def test_initial_positions_and_reset() -> None:
    start = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    arm = ArmSimulation(SCENE_XML, NAMES, start)
    np.testing.assert_allclose(arm.positions(), start)
    np.testing.assert_allclose(arm.targets(), start)
    arm.step(0.1)
    arm.reset()
    np.testing.assert_allclose(arm.positions(), HOME, atol=1e-6)
    with pytest.raises(ValueError, match="6 values"):
        ArmSimulation(SCENE_XML, NAMES, [0.0, 0.0])


def test_subset_and_reordered_joints() -> None:
    arm = ArmSimulation(SCENE_XML, ["wrist_yaw", "base"], [0.2, -0.1])
    assert arm.positions() == (0.2, -0.1)
    assert arm.data.qpos[0] == -0.1 and arm.data.qpos[5] == 0.2


def test_missing_joint_names_the_joint_and_the_model_file() -> None:
    with pytest.raises(RobotConfigError) as caught:
        ArmSimulation(SCENE_XML, [*NAMES, "gripper"])
    assert "gripper" in str(caught.value) and str(SCENE_XML) in str(caught.value)


def test_joint_without_actuator_names_it(tmp_path) -> None:
    xml = ARM_XML.read_text().replace('<position name="elbow" class="xm430" joint="elbow"/>', "")
    xml = re.sub(r' ctrl="[^"]*"', "", xml)  # the keyframe's ctrl has one entry per actuator
    path = tmp_path / "arm.xml"
    path.write_text(xml)
    with pytest.raises(RobotConfigError, match=r"no actuator 'elbow'") as caught:
        ArmSimulation(path, NAMES)
    assert str(path) in str(caught.value)


def test_mujoco_xml_errors_become_one_line_robot_config_errors(tmp_path) -> None:
    path = tmp_path / "broken.xml"
    path.write_text("<mujoco><worldbody><body><geom type='box'/></body></worldbody>")
    with pytest.raises(RobotConfigError) as caught:
        ArmSimulation(path, NAMES)
    message = str(caught.value)
    assert "\n" not in message and str(path) in message and "MuJoCo" in message
