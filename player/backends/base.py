"""The Backend interface: what the playback engine knows of a simulator or a servo bus.

The engine only opens, reads, sends and closes; it knows nothing of bytes or physics. Positions are radians
and velocities rad/s, in the robot description's joint order.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from types import TracebackType
from typing import NamedTuple


class JointState(NamedTuple):
    """Measured joint state, in the robot's joint order.

    Attributes:
        positions: Joint positions in radians.
        velocities: Joint velocities in rad/s.
    """

    positions: tuple[float, ...]
    velocities: tuple[float, ...]


class Backend(abc.ABC):
    """A place setpoints go: the MuJoCo arm, a Dynamixel bus, or a test double.

    Use it as a context manager: ``with backend: ...`` opens it and always closes it, leaving the hardware safe.
    """

    #: Joint names, in the order of every position tuple this backend takes or returns.
    joint_names: tuple[str, ...]

    @abc.abstractmethod
    def open(self) -> None:
        """Connect and prepare to move (for servos: configure, arm the watchdog, torque on)."""

    @abc.abstractmethod
    def read(self) -> JointState:
        """Return the present joint positions (rad) and velocities (rad/s)."""

    @abc.abstractmethod
    def send(self, positions: Sequence[float]) -> None:
        """Send one setpoint per joint (radians). A simulator advances its physics by one tick here."""

    @abc.abstractmethod
    def close(self) -> None:
        """Leave the hardware safe and release it. Safe to call more than once."""

    def set_torque(self, enabled: bool, joints: Sequence[str] | None = None) -> None:
        """Switch torque on or off (all joints when ``joints`` is None). Used by teach sessions.

        Raises:
            NotSupportedError: When the backend cannot go limp.
        """
        from player.errors import NotSupportedError

        raise NotSupportedError(f"{type(self).__name__} cannot switch torque")

    def stats(self) -> dict[str, float]:
        """Counters for the end-of-run summary (retries, errors); empty by default."""
        return {}

    def __enter__(self) -> Backend:
        self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
