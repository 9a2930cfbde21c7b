"""Tests of SimBackend: the Backend contract on the MuJoCo arm."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from player.backends.base import Backend, JointState
from player.backends.registry import create_backend
from player.errors import BackendError, NotSupportedError, RobotConfigError, UnknownNameError
from player.robot import JointSpec, ServoSpec, load_robot
from sim.backend import SimBackend

ROBOT = load_robot()
HOME = np.array(ROBOT.home)
N = len(HOME)


def sine_commands(dt: float, duration: float, amp: float, freq: float, seed: int = 0) -> np.ndarray:
    """A smooth sine setpoint per joint around home, random phases; shape (ticks, joints)."""
    phases = np.random.default_rng(seed).uniform(0.0, 2.0 * math.pi, N)
    t = np.arange(round(duration / dt))[:, None] * dt
    return HOME + amp * np.sin(2.0 * math.pi * freq * t + phases) * np.sin(math.pi * np.minimum(t, 1.0) / 2.0)


def run(backend: SimBackend, commands: np.ndarray) -> np.ndarray:
    measured = np.empty_like(commands)
    for i, command in enumerate(commands):
        backend.send(command.tolist())
        measured[i] = backend.read().positions
    return measured


def test_is_a_backend_created_by_name() -> None:
    backend = create_backend("sim", ROBOT, dt=0.01)
    assert isinstance(backend, SimBackend) and isinstance(backend, Backend)
    assert backend.joint_names == ROBOT.joint_names


def test_starts_at_rest_at_home_and_reads_tuples_of_floats() -> None:
    with SimBackend(ROBOT) as backend:
        state = backend.read()
        assert isinstance(state, JointState)
        assert isinstance(state.positions, tuple) and all(type(q) is float for q in state.positions)
        np.testing.assert_allclose(state.positions, HOME, atol=1e-6)
        assert state.velocities == (0.0,) * N


def test_initial_positions() -> None:
    start = [0.1, 0.4, 0.9, 1.0, -0.3, 0.2]
    backend = SimBackend(ROBOT, initial_positions=start)
    np.testing.assert_allclose(backend.read().positions, start)


@pytest.mark.parametrize(
    ("dt", "substeps", "expected", "timestep"),
    [(0.01, None, 5, 0.002), (0.002, None, 1, 0.002), (0.003, None, 2, 0.0015), (0.01, 20, 20, 0.0005)],
)
def test_each_send_advances_exactly_dt_in_substeps(
    dt: float, substeps: int | None, expected: int, timestep: float
) -> None:
    backend = SimBackend(ROBOT, dt=dt, substeps=substeps)
    assert backend.substeps == expected
    assert backend.timestep == pytest.approx(timestep)
    for _ in range(50):
        backend.send(ROBOT.home)
    assert backend.stats() == {"ticks": 50.0, "sim_time_s": pytest.approx(50 * dt)}


def test_follows_a_slow_sine_within_lag_and_sag() -> None:
    dt, amp, freq = 0.01, 0.3, 0.25
    backend = SimBackend(ROBOT, dt=dt)
    commands = sine_commands(dt, 8.0, amp, freq)
    measured = run(backend, commands)
    error = np.abs(measured - commands)[200:]
    # Budget per joint: lag (~50 ms with the tick's hold) times the sine's peak speed, plus the gravity sag:
    # up to 40 mrad at the shoulder when the sine leans the arm 0.3 rad further out than home (27 mrad there).
    sag = 0.04
    lag_budget = 0.05 * amp * 2.0 * math.pi * freq
    assert error.max() < lag_budget + sag
    # Against the command delayed by the robot file's lag_s (plus dt / 2: each setpoint is held for a tick),
    # what remains is mostly the gravity sag.
    lags = np.array([joint.lag_s for joint in ROBOT.joints]) + dt / 2
    t = np.arange(len(commands)) * dt + dt  # measured at the end of each tick
    delayed = np.column_stack([np.interp(t - lags[j], t - dt, commands[:, j]) for j in range(N)])
    error_delayed = np.abs(measured - delayed)[200:]
    # Joints without gravity load (base, wrist_roll, wrist_yaw): the delayed command explains 95 % of the error.
    assert error_delayed[:, [0, 4, 5]].max() < 0.05 * error[:, [0, 4, 5]].max()
    assert error_delayed.max() < sag


def test_two_runs_are_identical() -> None:
    commands = sine_commands(0.01, 2.0, 0.5, 0.7, seed=3)
    first = run(SimBackend(ROBOT, dt=0.01), commands)
    second = run(SimBackend(ROBOT, dt=0.01), commands)
    assert np.array_equal(first, second)


def test_set_torque_off_makes_joints_limp_and_on_holds_where_they_are() -> None:
    backend = SimBackend(ROBOT, dt=0.01)
    for _ in range(50):
        backend.send(ROBOT.home)
    held = np.array(backend.read().positions)
    backend.set_torque(False, ["shoulder"])
    for _ in range(40):
        backend.send(ROBOT.home)  # setpoints to a limp joint do nothing
    fallen = np.array(backend.read().positions)
    assert fallen[1] - held[1] > 0.1
    backend.set_torque(True, ["shoulder"])
    for _ in range(100):
        backend.send(backend.simulation.targets())
    # Torque on again holds the fallen pose (within the sag) instead of snapping back to the old setpoint.
    assert abs(backend.read().positions[1] - fallen[1]) < 0.04
    with pytest.raises(UnknownNameError, match="gripper"):
        backend.set_torque(False, ["gripper"])


def test_all_joints_limp_fold_the_arm_down() -> None:
    backend = SimBackend(ROBOT, dt=0.01)
    tool_before = backend.tool_pose()[0][2]
    backend.set_torque(False)
    for _ in range(100):
        backend.send(ROBOT.home)
    assert backend.tool_pose()[0][2] < tool_before - 0.02


def test_non_finite_setpoints_and_closed_backend_raise() -> None:
    backend = SimBackend(ROBOT)
    with pytest.raises(BackendError, match="non-finite"):
        backend.send([0.0, math.nan, 0.0, 0.0, 0.0, 0.0])
    backend.close()
    backend.close()  # idempotent
    with pytest.raises(BackendError, match="closed"):
        backend.send(ROBOT.home)


def test_view_without_a_display_is_a_clear_not_supported_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(NotSupportedError, match="--view needs a display"):
        SimBackend(ROBOT, view=True)


def test_robot_naming_a_joint_the_model_lacks_is_a_config_error() -> None:
    extra = JointSpec("gripper", -1.0, 1.0, 1.0, 1.0, 0.0, 0.0, ServoSpec(7, "XM430-W350"))
    robot = dataclasses.replace(ROBOT, joints=(*ROBOT.joints, extra))
    with pytest.raises(RobotConfigError) as caught:
        SimBackend(robot)
    assert "gripper" in str(caught.value) and str(ROBOT.model_path) in str(caught.value)


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="dt"):
        SimBackend(ROBOT, dt=0.0)
    with pytest.raises(ValueError, match="substeps"):
        SimBackend(ROBOT, substeps=0)


class FakeViewer:
    """Stands in for mujoco.viewer's passive handle (no display in CI)."""

    def __init__(self) -> None:
        self.syncs = 0
        self.closed = False

    def is_running(self) -> bool:
        return not self.closed

    def sync(self) -> None:
        self.syncs += 1

    def close(self) -> None:
        self.closed = True


def test_view_opens_the_passive_viewer_and_syncs_it_every_send(monkeypatch: pytest.MonkeyPatch) -> None:
    import mujoco.viewer

    viewer = FakeViewer()
    opened = []

    def launch_passive(model: object, data: object) -> FakeViewer:
        opened.append((model, data))
        return viewer

    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(mujoco.viewer, "launch_passive", launch_passive)
    backend = SimBackend(ROBOT, view=True)
    assert not opened  # nothing opens before open()
    with backend:
        assert opened == [(backend.simulation.model, backend.simulation.data)]
        for _ in range(7):
            backend.send(ROBOT.home)
        assert viewer.syncs == 7
    assert viewer.closed
    backend.close()


def test_viewer_that_fails_to_open_is_not_supported(monkeypatch: pytest.MonkeyPatch) -> None:
    import mujoco.viewer

    def launch_passive(model: object, data: object) -> None:
        raise RuntimeError("could not initialize GLFW")

    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(mujoco.viewer, "launch_passive", launch_passive)
    with pytest.raises(NotSupportedError, match="--view needs a display.*GLFW"):
        SimBackend(ROBOT, view=True).open()


def test_the_sim_says_it_steps_when_sent_and_follows_a_new_tick_period():
    from player.backends.base import Backend

    robot = load_robot()
    backend = SimBackend(robot, dt=0.01)
    assert backend.steps_when_sent and not Backend.steps_when_sent
    backend.set_tick_period(0.004)
    assert backend.dt == 0.004 and backend.substeps * backend.timestep == pytest.approx(0.004, rel=1e-12)
    before = backend.stats()["sim_time_s"]
    backend.send(list(robot.home))
    assert backend.stats()["sim_time_s"] - before == pytest.approx(0.004, rel=1e-9)
    with pytest.raises(ValueError, match="dt"):
        backend.set_tick_period(0.0)
    with pytest.raises(NotSupportedError, match="compliant"):
        backend.set_compliant(True)  # the interface offers it; the sim has no compliant mode
