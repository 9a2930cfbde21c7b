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


class FullDisk:
    """A text file that takes ``writes`` writes, then fails every write and flush with ENOSPC (a full disk).

    It wraps a real file, so what the first writes wrote can be read back.
    """

    def __init__(self, real, writes: int) -> None:
        self.real = real
        self.left = writes
        self.failures = 0

    def _fail(self) -> None:
        import errno

        self.failures += 1
        raise OSError(errno.ENOSPC, "No space left on device")

    def write(self, text: str) -> int:
        if self.left <= 0:
            self._fail()
        self.left -= 1
        return int(self.real.write(text))

    def flush(self) -> None:
        if self.left <= 0:
            self._fail()
        self.real.flush()

    def fileno(self) -> int:
        return int(self.real.fileno())

    def close(self) -> None:
        self.real.close()


@pytest.fixture
def full_disk_logs(monkeypatch):
    """Make every log stream a :class:`FullDisk` that takes ``writes`` writes; returns the ones made."""
    made: list[FullDisk] = []

    def install(writes: int) -> list[FullDisk]:
        from player.files import open_stream
        from player.playback import log_stream

        def failing(path):
            handle, regular = open_stream(path)
            made.append(FullDisk(handle, writes))
            return made[-1], regular

        monkeypatch.setattr(log_stream, "open_stream", failing)
        return made

    return install
