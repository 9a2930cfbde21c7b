"""The sim drives <motor> and <general> actuators through the robot file's PD, and refuses what it cannot drive.

Oracles: the same model with MuJoCo's own ``<position kp kv>`` servo (the rewritten motor must give the identical
trajectory), and the closed-form step response of a damped second-order system.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from player.errors import RobotConfigError
from player.kinematics import check_robot_model, load_model
from player.kinematics.gravity import GravityFeedforward
from player.robot import parse_robot
from sim.backend import SimBackend
from sim.simulation import ArmSimulation

KP, KD = 20.0, 0.6  # N m/rad, N m s/rad
STALL = 3.0  # N m

#: A two-link arm under gravity; ACTUATORS is replaced by each test's actuators.
ARM = """
<mujoco model="two_link">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="{integrator}"/>
  <worldbody>
    <body name="upper" pos="0 0 0.5">
      <joint name="shoulder" axis="0 1 0" range="-2 2" damping="0.05" armature="0.01"/>
      <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02" mass="0.3"/>
      <body name="fore" pos="0.2 0 0">
        <joint name="elbow" axis="0 1 0" range="-2.5 2.5" damping="0.05" armature="0.01"/>
        <geom type="capsule" fromto="0 0 0 0.15 0 0" size="0.015" mass="0.2"/>
        <site name="tool" pos="0.15 0 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
{actuators}
  </actuator>
</mujoco>
"""

POSITION = f"""
    <position name="shoulder" joint="shoulder" kp="{KP}" kv="{KD}" forcerange="-{STALL} {STALL}" ctrlrange="-2 2"/>
    <position name="elbow" joint="elbow" kp="{KP}" kv="{KD}" forcerange="-{STALL} {STALL}" ctrlrange="-2.5 2.5"/>
"""


def write_model(
    tmp_path: Path, actuators: str, integrator: str = "implicitfast", name: str = "arm.xml"
) -> Path:
    path = tmp_path / name
    path.write_text(ARM.format(actuators=actuators, integrator=integrator))
    return path


def robot_for(model: Path, gains: dict | None = None, actuators: dict | None = None, **joint_extra):
    joints = {}
    for name, limit in (("shoulder", 110), ("elbow", 140)):
        spec = {"limits": {"lower": -limit, "upper": limit, "velocity": 180, "acceleration": 1000}, "home": 0}
        if gains is not None:
            spec["gains"] = gains
        if actuators is not None:
            spec["actuator"] = actuators[name]
        spec.update(joint_extra)
        joints[name] = spec
    doc = {"version": 1, "name": "two_link", "model": model.name, "units": "deg", "joints": joints}
    return parse_robot(doc, str(model.with_suffix(".yaml")), base_dir=model.parent)


def step_run(backend: SimBackend, target: list[float], ticks: int) -> np.ndarray:
    measured = np.empty((ticks, 2))
    for i in range(ticks):
        backend.send(target)
        measured[i] = backend.read().positions
    return measured


@pytest.mark.parametrize("gear", [1.0, 2.5])
def test_a_motor_with_gains_moves_exactly_as_a_position_servo(tmp_path: Path, gear: float) -> None:
    # The motor's ctrlrange is its force; with gear g the joint torque is g * force, so +-STALL/g is the same stall.
    motors = "\n".join(
        f'<motor name="{j}_act" joint="{j}" gear="{gear}" ctrlrange="-{STALL / gear} {STALL / gear}"/>'
        for j in ("shoulder", "elbow")
    )
    servo = robot_for(write_model(tmp_path, POSITION, name="position.xml"))
    motor = robot_for(
        write_model(tmp_path, motors, name="motor.xml"),
        gains={"kp": KP, "kd": KD},
        actuators={"shoulder": "shoulder_act", "elbow": "elbow_act"},
    )
    target = [1.2, -1.5]  # far enough that both joints saturate at the stall torque at first
    with SimBackend(servo) as a, SimBackend(motor) as b:
        expected = step_run(a, target, 150)
        got = step_run(b, target, 150)
        efforts_a, efforts_b = a.simulation.efforts(), b.simulation.efforts()
    assert np.max(np.abs(expected[-1] - target)) < 0.05  # it did move there (sag under gravity aside)
    np.testing.assert_allclose(got, expected, atol=1e-9)
    np.testing.assert_allclose(efforts_b, efforts_a, atol=1e-9)


def test_the_motor_is_limited_by_its_ctrlrange_and_forcerange(tmp_path: Path) -> None:
    motors = """
    <motor name="shoulder" joint="shoulder" ctrlrange="-2 2" forcerange="-1.5 5"/>
    <motor name="elbow" joint="elbow" ctrllimited="false"/>
    """
    robot = robot_for(write_model(tmp_path, motors), gains={"kp": 200.0, "kd": 0.0})
    for target, bound in (
        (1.5, 2.0),
        (-1.5, -1.5),
    ):  # ctrlrange's 2 is tighter than 5; forcerange's -1.5 than -2
        with SimBackend(robot) as backend:
            backend.send([target, target])
            sim = backend.simulation
            mujoco.mj_forward(sim.model, sim.data)
            shoulder, elbow = sim.efforts()
            assert shoulder == pytest.approx(bound)
            # The elbow has neither range: the bare PD, kp (target - q).
            assert elbow == pytest.approx(200.0 * (target - sim.positions()[1]), rel=1e-9)
            assert abs(elbow) > 5.0  # beyond the shoulder's bounds: nothing clamps it


def test_a_motor_step_settles_as_the_closed_form_pd(tmp_path: Path) -> None:
    """No gravity, no limits reached: I q'' = kp (r - q) - (kd + b) q', q(0) = 0, q'(0) = 0."""
    xml = """
<mujoco model="one">
  <compiler angle="radian"/>
  <option timestep="0.0001" gravity="0 0 0" integrator="RK4"/>
  <worldbody>
    <body name="link">
      <joint name="j" axis="0 0 1" damping="0.02" armature="0.005" range="-3 3"/>
      <geom type="box" size="0.1 0.02 0.02" pos="0.1 0 0" mass="0.5"/>
    </body>
  </worldbody>
  <actuator><motor name="j" joint="j" ctrlrange="-100 100"/></actuator>
</mujoco>"""
    path = tmp_path / "one.xml"
    path.write_text(xml)
    kp, kd, step = 4.0, 0.05, 0.5
    sim = ArmSimulation(path, ["j"], [0.0], gains=[parse_gains(kp, kd)])
    # About z through the origin: the box's own m (a^2 + b^2) / 12, plus m d^2 (parallel axis), plus the armature.
    inertia = 0.5 * (0.2**2 + 0.04**2) / 12.0 + 0.5 * 0.1**2 + 0.005
    damping = kd + 0.02
    sim.set_targets([step])
    times = np.arange(1, 301) * 0.002
    measured = []
    for _ in times:
        sim.step(0.002)
        measured.append(sim.positions()[0])
    # Underdamped closed form: q = r (1 - e^{-z w t} (cos wd t + z / sqrt(1 - z^2) sin wd t)).
    w = math.sqrt(kp / inertia)
    z = damping / (2.0 * math.sqrt(kp * inertia))
    assert 0.0 < z < 1.0
    wd = w * math.sqrt(1.0 - z * z)
    expected = step * (
        1.0 - np.exp(-z * w * times) * (np.cos(wd * times) + z / math.sqrt(1.0 - z * z) * np.sin(wd * times))
    )
    error = np.max(np.abs(np.asarray(measured) - expected))
    print(f"closed-form PD step: max error {error:.3g} rad of a {step} rad step")
    assert error < 1e-9


def parse_gains(kp: float, kd: float):
    from player.robot import PdGains

    return PdGains(kp=kp, kd=kd)


def test_a_general_position_servo_needs_no_gains(tmp_path: Path) -> None:
    general = "\n".join(
        f'<general name="{j}" joint="{j}" gainprm="{KP}" biastype="affine" biasprm="0 -{KP} -{KD}" '
        f'forcerange="-{STALL} {STALL}" ctrlrange="-2 2"/>'
        for j in ("shoulder", "elbow")
    )
    servo = robot_for(write_model(tmp_path, POSITION, name="position.xml"))
    robot = robot_for(write_model(tmp_path, general, name="general.xml"))
    check_robot_model(robot)
    with SimBackend(servo) as a, SimBackend(robot) as b:
        np.testing.assert_allclose(step_run(b, [0.8, -0.8], 100), step_run(a, [0.8, -0.8], 100), atol=1e-9)


@pytest.mark.parametrize(
    ("actuator", "words"),
    [
        ('<motor name="{j}" joint="{j}"/>', "is a torque actuator"),
        ('<velocity name="{j}" joint="{j}" kv="2"/>', "is a velocity actuator"),
        (
            '<general name="{j}" joint="{j}" gainprm="5" biastype="affine" biasprm="1 -3 0"/>',
            "not a position servo",
        ),
        (
            '<general name="{j}" joint="{j}" dyntype="filter" dynprm="0.05" gainprm="5" biastype="affine" '
            'biasprm="0 -5 0"/>',
            "activation dynamics (dyntype filter",
        ),
        ('<motor name="{j}" tendon="t_{j}"/>', "does not drive the joint directly"),
    ],
)
def test_what_the_sim_cannot_drive_is_refused_by_check_and_play_in_the_same_words(
    tmp_path: Path, actuator: str, words: str
) -> None:
    actuators = "\n".join(actuator.format(j=j) for j in ("shoulder", "elbow"))
    path = write_model(tmp_path, actuators)
    if "tendon" in actuator:
        text = path.read_text().replace(
            "<actuator>",
            '<tendon><fixed name="t_shoulder"><joint joint="shoulder" coef="1"/></fixed>'
            '<fixed name="t_elbow"><joint joint="elbow" coef="1"/></fixed></tendon><actuator>',
        )
        path.write_text(text)
    robot = robot_for(path)
    with pytest.raises(RobotConfigError) as checked:
        check_robot_model(robot)
    message = str(checked.value)
    assert "actuator 'shoulder' of joint 'shoulder'" in message and words in message
    assert "gains: {kp: ..., kd: ...}" in message and "kp in N m/rad, kd in N m s/rad" in message
    assert str(path) in message
    with pytest.raises(RobotConfigError) as played:
        SimBackend(robot)
    assert str(played.value) == message


def test_a_muscle_is_refused_even_with_gains(tmp_path: Path) -> None:
    muscles = "\n".join(f'<muscle name="{j}" joint="{j}"/>' for j in ("shoulder", "elbow"))
    robot = robot_for(write_model(tmp_path, muscles), gains={"kp": 5, "kd": 0.1})
    with pytest.raises(
        RobotConfigError, match=r"actuator 'shoulder' of joint 'shoulder' has activation dynamics"
    ):
        check_robot_model(robot)


def test_a_velocity_actuator_with_gains_is_driven(tmp_path: Path) -> None:
    velocity = "\n".join(f'<velocity name="{j}" joint="{j}" kv="2"/>' for j in ("shoulder", "elbow"))
    robot = robot_for(write_model(tmp_path, velocity), gains={"kp": KP, "kd": KD})
    with SimBackend(robot) as backend:
        measured = step_run(backend, [0.5, 0.3], 300)
    np.testing.assert_allclose(measured[-1], [0.5, 0.3], atol=0.05)


def test_a_slide_joint_refusal_states_newtons(tmp_path: Path) -> None:
    xml = """
<mujoco><worldbody><body><joint name="finger" type="slide" axis="1 0 0" range="0 0.02"/>
<geom type="box" size="0.01 0.01 0.01"/></body></worldbody>
<actuator><motor name="finger" joint="finger"/></actuator></mujoco>"""
    path = tmp_path / "slide.xml"
    path.write_text(xml)
    doc = {
        "version": 1,
        "model": path.name,
        "units": "deg",
        "joints": {
            "finger": {
                "type": "slide",
                "units": "mm",
                "limits": {"lower": 0, "upper": 19, "velocity": 50, "acceleration": 500},
                "home": 0,
            }
        },
    }
    robot = parse_robot(doc, str(tmp_path / "slide.yaml"), base_dir=tmp_path)
    with pytest.raises(RobotConfigError, match=r"kp in N/m, kd in N s/m"):
        check_robot_model(robot)


def test_torque_off_makes_a_motor_joint_limp_and_torque_on_holds_it(tmp_path: Path) -> None:
    motors = "\n".join(
        f'<motor name="{j}" joint="{j}" ctrlrange="-{STALL} {STALL}"/>' for j in ("shoulder", "elbow")
    )
    robot = robot_for(write_model(tmp_path, motors), gains={"kp": KP, "kd": KD})
    with SimBackend(robot) as backend:
        step_run(backend, [0.0, 0.0], 50)
        held = backend.read().positions
        backend.set_torque(False, ["shoulder"])
        assert backend.simulation.is_limp(0) and not backend.simulation.is_limp(1)
        fallen = step_run(backend, [0.0, 0.0], 100)[-1]
        assert fallen[0] > held[0] + 0.5  # the limp shoulder falls under gravity (positive about +y: down)
        assert backend.simulation.efforts()[0] == 0.0
        backend.set_torque(True, ["shoulder"])
        before = backend.read().positions[0]
        after = step_run(backend, list(backend.simulation.targets()), 100)[-1]
        assert abs(after[0] - before) < 0.1  # holds where it was when torque came back on, as a servo does


def test_gravity_feedforward_uses_the_gains_kp(tmp_path: Path) -> None:
    motors = "\n".join(
        f'<motor name="{j}_act" joint="{j}" ctrlrange="-{STALL} {STALL}"/>' for j in ("shoulder", "elbow")
    )
    servo = robot_for(write_model(tmp_path, POSITION, name="position.xml"))
    motor = robot_for(
        write_model(tmp_path, motors, name="motor.xml"),
        gains={"kp": KP, "kd": KD},
        actuators={"shoulder": "shoulder_act", "elbow": "elbow_act"},
    )
    q = [0.3, -0.4]
    assert GravityFeedforward(motor).offsets(q) == pytest.approx(
        GravityFeedforward(servo).offsets(q), abs=1e-12
    )
    model = load_model(motor)
    actuator = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "shoulder_act")
    assert model.actuator_gainprm[actuator, 0] == KP and model.actuator_biasprm[actuator, 2] == -KD


def test_player_check_and_play_refuse_a_motor_without_gains_in_one_same_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import yaml

    from player.cli import main

    motors = "\n".join(f'<motor name="{j}" joint="{j}" ctrlrange="-3 3"/>' for j in ("shoulder", "elbow"))
    write_model(tmp_path, motors)
    limits = {"lower": -90, "upper": 90, "velocity": 90, "acceleration": 500}
    doc = {
        "version": 1,
        "name": "two_link",
        "model": "arm.xml",
        "units": "deg",
        "joints": {j: {"limits": limits, "home": 0} for j in ("shoulder", "elbow")},
    }
    (tmp_path / "robot.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    (tmp_path / "still.yaml").write_text(
        yaml.safe_dump({"version": 1, "tracks": {"elbow": {"keys": [[0, 0]]}}})
    )
    argv = [str(tmp_path / "still.yaml"), "--robot", str(tmp_path / "robot.yaml")]
    assert main(["check", *argv]) == 2
    checked = capsys.readouterr().err.strip()
    assert main(["play", *argv, "--backend", "sim", "--fast", "--quiet"]) == 2
    played = capsys.readouterr().err.strip()
    assert len(checked.splitlines()) == 1
    assert "actuator 'shoulder' of joint 'shoulder' is a torque actuator" in checked
    assert checked.split("error: ", 1)[1] == played.split("error: ", 1)[1]
