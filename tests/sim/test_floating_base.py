"""A 20-joint humanoid on a free joint, <motor> actuators with gains: joint tracks play floating and with base: fixed.

The robot files are ``tests/sim/data/humanoid20_{floating,fixed}.yaml`` on ``humanoid20.xml`` (torso on a free joint,
2 legs x 6 and 2 arms x 4 hinges, a ``home`` keyframe whose torso is 0.95 m up and tilted 0.1 rad about x).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from player.animation import parse_animation
from player.kinematics import check_robot_model, load_model
from player.playback.clock import FakeClock
from player.playback.options import PlaybackOptions
from player.playback.session import plan, play
from player.robot import load_robot
from sim.backend import SimBackend
from sim.bus.arm import EmulatedArm
from sim.simulation import ArmSimulation

DATA = Path(__file__).parent / "data"
FLOATING = load_robot(DATA / "humanoid20_floating.yaml")
FIXED = load_robot(DATA / "humanoid20_fixed.yaml")
MOVED = {"left_knee": 70.0, "right_elbow": -80.0, "left_shoulder_pitch": 40.0}  # degrees at the end


def home_key(robot):
    model = mujoco.MjModel.from_xml_path(str(robot.model_path))  # the file as it is, free joint included
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    return model.key_qpos[key].copy()


def animation():
    tracks = {}
    for name, end in MOVED.items():
        start = math.degrees(FIXED.joint(name).home)
        tracks[name] = {"keys": [[0.0, start], [1.0, end], [1.5, end]]}
    return parse_animation({"version": 1, "units": "deg", "tracks": tracks}, "humanoid_wave.yaml")


def torso_pose(backend: SimBackend) -> np.ndarray:
    sim = backend.simulation
    body = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, "torso")
    return np.concatenate([sim.data.xpos[body], sim.data.xquat[body]])


def play_and_watch(robot):
    """Play the animation on the sim; the torso pose at every tick and the final joint positions."""
    the_plan = plan(animation(), robot, PlaybackOptions(rate=100.0))
    assert the_plan.clean, the_plan.violations
    poses = []
    with SimBackend(robot) as backend:
        start = torso_pose(backend)
        play(the_plan, backend, clock=FakeClock(), on_tick=lambda t, k: poses.append(torso_pose(backend)))
        final = backend.read().positions
    return start, np.array(poses), final


def test_the_fixed_model_has_no_free_joint_and_its_keyframe_lost_the_base_entries() -> None:
    floating, fixed = check_robot_model(FLOATING), check_robot_model(FIXED)
    assert (floating.nq, floating.nv, floating.nu) == (27, 26, 20)
    assert (fixed.nq, fixed.nv, fixed.nu) == (20, 20, 20)
    key = mujoco.mj_name2id(fixed, mujoco.mjtObj.mjOBJ_KEY, "home")
    np.testing.assert_array_equal(fixed.key_qpos[key], home_key(FIXED)[7:])
    assert fixed.key_qvel.shape == (1, 20)


def test_base_fixed_holds_the_torso_at_its_home_pose_while_joint_tracks_play() -> None:
    start, poses, final = play_and_watch(FIXED)
    home = home_key(FIXED)[:7]
    expected = np.concatenate([home[:3], home[3:] / np.linalg.norm(home[3:])])
    np.testing.assert_allclose(start, expected, atol=1e-9)
    assert len(poses) > 150
    assert np.max(np.abs(poses - expected)) < 1e-9
    for name, end in MOVED.items():
        # The PD (kp 40 N m/rad) on a held torso follows within a few degrees (sag under the limb's weight).
        assert math.degrees(final[FIXED.joint_names.index(name)]) == pytest.approx(end, abs=3.0)


def test_a_floating_base_moves_with_the_physics() -> None:
    start, poses, _ = play_and_watch(FLOATING)
    home = home_key(FLOATING)[:7]
    np.testing.assert_allclose(start[:3], home[:3], atol=1e-9)  # it starts at home too ...
    fall = start[2] - poses[-1][2]
    assert fall > 1.0  # ... and falls freely (no floor): 2+ s of free fall is metres
    assert np.max(np.abs(poses[:, 3:] - start[3:])) > 1e-4  # the moving arm and leg turn it as well


def test_a_torso_held_by_base_fixed_is_where_ik_holds_a_floating_one() -> None:
    sim_fixed = ArmSimulation.for_robot(FIXED)
    sim_floating = ArmSimulation.for_robot(FLOATING)
    site = mujoco.mj_name2id(sim_fixed.model, mujoco.mjtObj.mjOBJ_SITE, "left_hand")
    np.testing.assert_allclose(
        sim_fixed.data.site_xpos[site], sim_floating.data.site_xpos[site], atol=1e-9
    )  # the same home pose, whichever way the base is simulated
    assert load_model(FIXED).nq == sim_fixed.model.nq


def test_the_emulated_bus_drives_motor_actuators_through_the_gains() -> None:
    plant = ArmSimulation.for_robot(FIXED)
    assert plant.stiffness() == (40.0,) * 20  # the robot file's kp, what current mode divides a torque by
    arm = EmulatedArm(FIXED, plant, now=0.0)
    knee = FIXED.joint_names.index("left_knee")
    goal = FIXED.joint("left_knee").home + 0.4
    servo = arm.servos[knee]
    servo.write(64, b"\x01", 0.0)  # Torque Enable
    servo.write(116, round(2048 + goal * 4096 / (2 * math.pi)).to_bytes(4, "little"), 0.0)  # Goal Position
    for k in range(1, 201):
        arm.step(0.005 * k)
    # Within the sag of a 40 N m/rad PD under the shin's weight (the limp hip above it swings freely).
    assert plant.positions()[knee] == pytest.approx(goal, abs=0.04)
    assert plant.is_limp(0) and not plant.is_limp(knee)


def test_current_mode_applies_its_torque_through_the_gains_kp() -> None:
    """A current-mode servo's torque goes through the joint's PD as setpoint q + tau / kp: kp must be the gains'."""
    plant = ArmSimulation.for_robot(FIXED)
    arm = EmulatedArm(FIXED, plant, now=0.0)
    elbow = FIXED.joint_names.index("right_elbow")
    servo = arm.servos[elbow]
    servo.write(11, b"\x00", 0.0)  # Operating Mode 0: current
    servo.write(64, b"\x01", 0.0)  # Torque Enable
    servo.write(102, (300).to_bytes(2, "little", signed=True), 0.0)  # Goal Current, 2.69 mA units
    torque = servo.commanded_torque_nm()
    assert torque is not None and abs(torque) > 0.5
    arm.step(0.002)  # one physics step from rest: the PD's damping term is still zero
    assert plant.efforts()[elbow] == pytest.approx(torque, rel=1e-6)


def test_play_over_the_emulated_bus_drives_the_motor_humanoid(tmp_path: Path) -> None:
    """The whole path: `player play --backend dynamixel` with 20 servos, the emulator (``python -m sim.bus``)
    closing the robot file's PD around the <motor> actuators of the held humanoid."""
    from player.cli import main
    from sim.bus.testing import start_emulator

    tracks = {
        name: {"keys": [[0.0, math.degrees(FIXED.joint(name).home)], [1.0, end], [1.5, end]]}
        for name, end in MOVED.items()
    }
    anim = tmp_path / "humanoid.yaml"
    anim.write_text(json.dumps({"version": 1, "units": "deg", "tracks": tracks}))
    robot_file = DATA / "humanoid20_fixed.yaml"
    with start_emulator(robot_file) as emu:
        code = main(
            ["play", str(anim), "--robot", str(robot_file), "--backend", "dynamixel", "--port", emu.port]
        )
        final = emu.joint_positions()
    assert code == 0  # late ticks on a busy machine are reported, not fatal
    for name, end in MOVED.items():
        # Measured here: 2 deg of sag at the knee under the shin's weight with kp 40 N m/rad; 4 deg allowed.
        assert math.degrees(final[name]) == pytest.approx(end, abs=4.0)
