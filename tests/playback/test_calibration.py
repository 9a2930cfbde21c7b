"""Calibration: the measured lag and gravity offset against independent oracles, and a safe excitation."""

from __future__ import annotations

import cmath
import math
import threading

import numpy as np
import pytest

from player.backends.registry import open_backend
from player.errors import UnknownNameError
from player.playback.calibration import ExcitationSettings, calibrate, plan_excitation
from player.playback.clock import FakeClock
from player.robot import load_robot
from tests.conftest import LagServo, make_robot


def _discrete_servo_lag(alpha: float, omega: float, dt: float) -> float:
    """The lag of LagServo's first-order filter, read before each send, minus the hold's dt/2: its own lag.

    q[k+1] = q[k] + alpha (c[k] - q[k]) gives Q/C = alpha z^-1 / (1 - (1 - alpha) z^-1) at z = e^{j w dt}.
    """
    z = cmath.exp(1j * omega * dt)
    h = alpha / z / (1 - (1 - alpha) / z)
    return -cmath.phase(h) / omega - dt / 2


@pytest.mark.parametrize("rate", [100.0, 250.0])
def test_the_lag_of_a_first_order_servo_matches_its_transfer_function(rate):
    robot = make_robot(3)
    dt = 1.0 / rate
    backend = LagServo(robot, dt, tau=0.04)
    settings = ExcitationSettings(rate=rate, cycles=3)
    result = calibrate(robot, backend, FakeClock(), settings=settings)
    expected = _discrete_servo_lag(backend.alpha, 2 * math.pi * settings.frequency_hz, dt)
    assert result.complete and [j.name for j in result.joints] == ["j0", "j1", "j2"]
    for joint in result.joints:
        assert joint.lag_s == pytest.approx(expected, rel=0.01)
        assert abs(joint.gravity_offset) < 1e-6  # the double has no gravity
        assert joint.gain == pytest.approx(1 / math.sqrt(1 + (0.04 * 2 * math.pi * 0.5) ** 2), rel=0.02)


def test_the_shipped_arm_lags_are_within_ten_percent_of_the_robot_file_at_two_rates():
    robot = load_robot()
    measured = {}
    for rate in (100.0, 500.0):
        with open_backend(robot, "sim", dt=1.0 / rate) as backend:
            result = calibrate(robot, backend, FakeClock(), settings=ExcitationSettings(rate=rate))
        measured[rate] = {j.name: j.lag_s for j in result.joints}
    for spec in robot.joints:
        assert spec.lag_s is not None
        for rate in (100.0, 500.0):
            assert measured[rate][spec.name] == pytest.approx(spec.lag_s, rel=0.10), (spec.name, rate)
        # The hold's dt/2 is taken out: the servo's own lag does not depend on the control rate.
        assert abs(measured[100.0][spec.name] - measured[500.0][spec.name]) < 1e-3


def test_the_gravity_offset_is_minus_the_gravity_torque_over_kp():
    import mujoco

    robot = load_robot()
    with open_backend(robot, "sim", dt=0.01) as backend:
        present = list(backend.read().positions)
        result = calibrate(robot, backend, FakeClock(), ["shoulder", "elbow", "base"])
    model = mujoco.MjModel.from_xml_path(str(robot.model_path))
    data = mujoco.MjData(model)
    for joint in result.joints:
        index = robot.joint_names.index(joint.name)
        pose = list(present)
        pose[index] = joint.centre
        for name, q in zip(robot.joint_names, pose, strict=True):
            data.qpos[model.joint(name).qposadr[0]] = q
        mujoco.mj_forward(model, data)
        dof = model.joint(joint.name).dofadr[0]
        kp = model.actuator(joint.name).gainprm[0]
        expected = -data.qfrc_bias[dof] / kp
        assert joint.gravity_offset == pytest.approx(expected, rel=0.1, abs=2e-4), joint.name
    assert (
        abs(result.joints[0].gravity_offset) > 0.02
    )  # the shoulder carries the arm: a real sag was measured


SLIDE_MODEL = """
<mujoco model="slide">
  <option timestep="0.002" gravity="0 0 -9.81"/>
  <worldbody>
    <body name="cart">
      <joint name="rail" type="slide" axis="1 0 0" range="0 0.1" damping="{b}" armature="0"/>
      <geom type="box" size="0.02 0.02 0.02" mass="{m}"/>
    </body>
  </worldbody>
  <actuator><position name="rail" joint="rail" kp="{kp}"/></actuator>
</mujoco>
"""


def test_a_slide_joint_in_mm_without_a_servo_lags_as_its_mass_spring_damper(tmp_path):
    m, b, kp = 0.2, 8.0, 200.0
    (tmp_path / "slide.xml").write_text(SLIDE_MODEL.format(m=m, b=b, kp=kp))
    (tmp_path / "slide.yaml").write_text(
        "version: 1\nmodel: slide.xml\njoints:\n  rail:\n    type: slide\n    units: mm\n"
        "    limits: {lower: 5, upper: 95, velocity: 100, acceleration: 1000}\n    home: 50\n"
    )
    robot = load_robot(tmp_path / "slide.yaml")
    settings = ExcitationSettings(rate=500.0)
    with open_backend(robot, "sim", dt=settings.rate**-1) as backend:
        result = calibrate(robot, backend, FakeClock(), settings=settings)
    (joint,) = result.joints
    omega = 2 * math.pi * settings.frequency_hz
    expected = math.atan2(b * omega, kp - m * omega**2) / omega  # m x'' + b x' + kp x = kp u
    assert joint.lag_s == pytest.approx(expected, rel=0.05)
    assert joint.amplitude == pytest.approx(0.005)  # 5 mm: in metres inside
    assert abs(joint.gravity_offset) < 1e-5  # a horizontal rail carries no weight


def test_a_joint_at_its_limit_is_excited_inside_it():
    robot = make_robot(2, lower_deg=-20, upper_deg=20)
    present = [robot.joints[0].upper, robot.joints[1].lower]
    excitation = plan_excitation(robot, present, None, ExcitationSettings())
    times = np.linspace(0, excitation.duration, 4000)
    samples = np.array([excitation.positions(t) for t in times])
    for k, joint in enumerate(robot.joints):
        assert joint.lower < samples[:, k].min() and samples[:, k].max() < joint.upper
        assert excitation.parts[k].amplitude <= 0.1 * (joint.upper - joint.lower) + 1e-12
    # One joint at a time: while one moves, the other is at its centre.
    moving = np.abs(samples - [p.centre for p in excitation.parts]) > 1e-12
    assert moving.any(axis=0).all() and not (moving[:, 0] & moving[:, 1]).any()


def test_amplitude_respects_speed_and_acceleration_limits():
    robot = make_robot(1, vel_deg=5, acc_deg=1000)
    (part,) = plan_excitation(robot, [0.0], None, ExcitationSettings()).parts
    omega = 2 * math.pi * 0.5
    assert part.amplitude * omega <= 0.25 * robot.joints[0].velocity_limit + 1e-12


def test_a_stop_ends_the_run_smoothly_and_keeps_only_the_joints_finished():
    robot = make_robot(3)
    backend = LagServo(robot, 0.01)
    stop = threading.Event()
    settings = ExcitationSettings(cycles=2)
    second_part_end = plan_excitation(robot, [0.0] * 3, None, settings).parts[1].end

    def on_tick(t: float, k: int) -> None:
        if t > second_part_end + 0.5:  # during the third joint's hold
            stop.set()

    result = calibrate(robot, backend, FakeClock(), settings=settings, stop=stop, on_tick=on_tick)
    assert not result.complete and result.summary.stopped
    assert [j.name for j in result.joints] == ["j0", "j1"]
    sent = np.array(backend.sent)
    accel = np.diff(sent, n=2, axis=0) / 0.01**2
    assert np.abs(accel).max() <= robot.joints[0].acceleration_limit * (1 + 1e-6)


def test_an_unknown_joint_is_named():
    with pytest.raises(UnknownNameError, match="nope"):
        plan_excitation(make_robot(2), [0.0, 0.0], ["nope"], ExcitationSettings())


@pytest.mark.parametrize(("offset_s", "kept"), [(-0.2, 0), (0.1, 1)])
def test_a_joint_counts_only_when_all_its_periods_ran_before_the_stop(offset_s, kept):
    robot = make_robot(2)
    settings = ExcitationSettings(cycles=2)
    first = plan_excitation(robot, [0.0] * 2, None, settings).parts[0]
    stop = threading.Event()

    def on_tick(t: float, k: int) -> None:
        if t >= first.measure_end + offset_s:
            stop.set()

    result = calibrate(
        robot, LagServo(robot, 0.01), FakeClock(), settings=settings, stop=stop, on_tick=on_tick
    )
    assert len(result.joints) == kept
    if kept:
        assert result.joints[0].lag_s == pytest.approx(
            _discrete_servo_lag(1 - math.exp(-0.01 / 0.03), math.pi, 0.01), rel=0.01
        )


def test_one_amplitude_is_degrees_for_a_hinge_and_millimetres_for_a_slide(tmp_path, capsys):
    from player.cli import main

    (tmp_path / "slide.xml").write_text(SLIDE_MODEL.format(m=0.2, b=8.0, kp=200.0))
    (tmp_path / "slide.yaml").write_text(
        "version: 1\nmodel: slide.xml\njoints:\n  rail:\n    type: slide\n    units: mm\n"
        "    limits: {lower: 5, upper: 95, velocity: 100, acceleration: 1000}\n    home: 50\n"
    )
    robot = load_robot(tmp_path / "slide.yaml")
    settings = ExcitationSettings(amplitude_rad=math.radians(3), amplitude_m=0.003)
    (part,) = plan_excitation(robot, robot.home, None, settings).parts
    assert part.amplitude == pytest.approx(0.003)  # 3 mm, not 3 degrees read as 52 mm
    assert main(["calibrate", "--robot", str(tmp_path / "slide.yaml"), "--amplitude", "3", "--dry-run"]) == 0
    row = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("rail"))
    assert "3.00 mm" in row
    assert main(["calibrate", "--amplitude", "40", "--dry-run"]) == 2
    assert "--amplitude: expected an amplitude above 0 and at most 30 deg" in capsys.readouterr().err
