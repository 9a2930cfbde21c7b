"""Shared fixtures: a small robot description and a first-order servo test double."""

from __future__ import annotations

import math
from collections.abc import Sequence

import pytest

from player.backends.base import Backend, JointState
from player.robot import BusConfig, JointSpec, Robot, ServoSpec


def make_robot(
    n: int = 3, *, lower_deg: float = -90, upper_deg: float = 90, vel_deg: float = 120, acc_deg: float = 600
):
    from pathlib import Path

    joints = tuple(
        JointSpec(
            name=f"j{i}",
            lower=math.radians(lower_deg),
            upper=math.radians(upper_deg),
            velocity_limit=math.radians(vel_deg),
            acceleration_limit=math.radians(acc_deg),
            home=0.0,
            lag_s=0.03,
            servo=ServoSpec(id=i + 1, model="XM430-W350"),
        )
        for i in range(n)
    )
    return Robot(
        name="test", source="<test>", model_path=Path("/nonexistent.xml"), joints=joints, bus=BusConfig()
    )


class LagServo(Backend):
    """A first-order servo per joint (time constant tau), advanced by dt on every send: a test double."""

    def __init__(
        self, robot: Robot, dt: float, initial: Sequence[float] | None = None, tau: float = 0.03
    ) -> None:
        self.joint_names = robot.joint_names
        self.dt = dt
        self.alpha = 1 - math.exp(-dt / tau)
        self.q = list(initial) if initial is not None else [0.0] * len(self.joint_names)
        self.v = [0.0] * len(self.q)
        self.sent: list[list[float]] = []
        self.opened = self.closed = False

    def open(self) -> None:
        self.opened = True

    def read(self) -> JointState:
        return JointState(tuple(self.q), tuple(self.v))

    def send(self, positions: Sequence[float]) -> None:
        self.sent.append(list(positions))
        for i, p in enumerate(positions):
            new = self.q[i] + self.alpha * (p - self.q[i])
            self.v[i] = (new - self.q[i]) / self.dt
            self.q[i] = new

    def close(self) -> None:
        self.closed = True


@pytest.fixture
def robot3() -> Robot:
    return make_robot(3)
