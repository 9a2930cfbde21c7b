"""DynamixelBackend refuses a control rate its bus cannot carry, at construction and in set_tick_period.

No emulator: the refusal comes before the port is touched (the port named here does not exist).
"""

from __future__ import annotations

import pytest

from player.backends.dynamixel import DynamixelBackend
from player.backends.dynamixel.wire_time import highest_rate_hz, rate_refusal
from player.errors import InputError, OptionError
from player.robot import Robot, load_robot

NO_PORT = "/dev/ttyUSB-none-such"


@pytest.fixture
def robot() -> Robot:
    return load_robot()


def _highest(robot: Robot, baud: int) -> float:
    bus = robot.bus
    return highest_rate_hz(
        len(robot.joints), baud, fast=bus.fast_sync_read, return_delay_us=bus.return_delay_us
    )


def test_a_rate_beyond_the_wire_is_refused_at_construction(robot: Robot) -> None:
    assert 30.0 < _highest(robot, 57600) < 100.0  # 6 servos at the factory baud: ~32 Hz
    with pytest.raises(OptionError) as refused:
        DynamixelBackend(robot, port=NO_PORT, baud=57600, dt=0.01)
    error = refused.value
    assert isinstance(error, ValueError) and isinstance(error, InputError)
    assert error.field == "rate"
    why = rate_refusal(
        len(robot.joints),
        57600,
        100.0,
        fast=robot.bus.fast_sync_read,
        return_delay_us=robot.bus.return_delay_us,
    )
    assert why is not None
    assert error.problem == f"{why}; expected a lower rate or a higher baud rate"
    assert "the highest rate that fits is 32 Hz" in str(error) and "--" not in str(error)


def test_a_rate_that_fits_is_accepted_and_nothing_is_opened(robot: Robot) -> None:
    backend = DynamixelBackend(robot, port=NO_PORT, baud=57600, dt=1.0 / 30.0)
    assert backend.dt == pytest.approx(1.0 / 30.0)
    assert DynamixelBackend(robot, port=NO_PORT, dt=0.002).dt == 0.002  # 500 Hz at the file's 1 Mbps
    backend.close()  # never opened: nothing to do


def test_the_refusal_follows_the_baud_rate(robot: Robot) -> None:
    highest = _highest(robot, robot.bus.baud)
    DynamixelBackend(robot, port=NO_PORT, dt=1.0 / (0.99 * highest))
    with pytest.raises(OptionError, match="expected a lower rate or a higher baud rate"):
        DynamixelBackend(robot, port=NO_PORT, dt=1.0 / (1.01 * highest))


def test_no_stated_period_is_not_refused(robot: Robot) -> None:
    # A caller that sets the period later (play does, through set_tick_period) is checked then.
    backend = DynamixelBackend(robot, port=NO_PORT, baud=57600)
    assert backend.dt == 0.01


def test_set_tick_period_refuses_it_too_and_keeps_the_period(robot: Robot) -> None:
    backend = DynamixelBackend(robot, port=NO_PORT, baud=57600, dt=0.05)
    with pytest.raises(OptionError) as refused:
        backend.set_tick_period(0.01)
    assert refused.value.field == "rate" and "32 Hz" in refused.value.problem
    assert backend.dt == 0.05
    backend.set_tick_period(0.04)
    assert backend.dt == 0.04
    with pytest.raises(ValueError, match="positive"):
        backend.set_tick_period(0.0)


@pytest.mark.parametrize("give_up_s", [float("nan"), -1.0, float("inf")])
def test_a_bad_give_up_time_names_the_parameter(robot: Robot, give_up_s: float) -> None:
    with pytest.raises(OptionError, match=r"^give_up_s: expected a finite number of seconds >= 0, found"):
        DynamixelBackend(robot, port=NO_PORT, give_up_s=give_up_s)
