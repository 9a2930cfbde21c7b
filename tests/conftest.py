"""Shared fixtures: a small robot description and a first-order servo test double; the Hypothesis profiles."""

from __future__ import annotations

import math
import os
import random
from collections.abc import Sequence

import pytest
from hypothesis import settings

from player.backends.base import Backend, JointState
from player.robot import BusConfig, JointSpec, Robot, ServoSpec

# Hypothesis on CI (the environment variable CI is set). This replaces Hypothesis' own "ci" profile, which is
# derandomized (the same draws forever, so a bug outside them is never found): no deadline (a loaded 2-core
# machine is slow, not wrong), no example database (a fresh checkout replays nothing; the seed alone decides what
# is drawn), and a seed drawn here, printed in the header, and taken from HYPOTHESIS_SEED or --hypothesis-seed
# when given: a failure on CI is reproduced with `CI=1 HYPOTHESIS_SEED=<seed> python -m pytest <the test>`.
settings.register_profile(
    "ci", settings.get_profile("default"), derandomize=False, deadline=None, database=None, print_blob=True
)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.hookimpl(
    tryfirst=True
)  # before Hypothesis' plugin reads --hypothesis-seed in its own pytest_configure
def pytest_configure(config: pytest.Config) -> None:
    if config.getoption("hypothesis_seed", None) is not None:
        return
    seed = os.environ.get("HYPOTHESIS_SEED")
    if seed is None and os.environ.get("CI"):
        seed = str(random.SystemRandom().randrange(2**32))
    if seed is not None:
        config.option.hypothesis_seed = seed


def pytest_report_header(config: pytest.Config) -> str | None:
    seed = config.getoption("hypothesis_seed", None)
    if seed is None:
        return None
    return f"hypothesis seed {seed} (reproduce: CI=1 HYPOTHESIS_SEED={seed} python -m pytest ...)"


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
