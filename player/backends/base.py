"""The Backend interface: what the playback engine knows of a simulator or a servo bus.

The engine only opens, reads, sends and closes; it knows nothing of bytes or physics. Positions are radians
and velocities rad/s, in the robot description's joint order.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from types import TracebackType
from typing import ClassVar, NamedTuple


class JointState(NamedTuple):
    """Measured joint state, in the robot's joint order.

    Attributes:
        positions: Joint positions in radians.
        velocities: Joint velocities in rad/s.
        stale: True when this tick's read failed and the backend answered with its last good state (a servo
            bus retries within the tick and gives up after its fault budget; a caller that must not take an old
            pose for a new one, such as a teach take, checks this).
    """

    positions: tuple[float, ...]
    velocities: tuple[float, ...]
    stale: bool = False


class Capabilities(NamedTuple):
    """What a backend can do. Commands ask this, never which family a backend is.

    Attributes:
        measures_position: :meth:`Backend.read` returns measured positions (a PWM board can only echo commands).
        can_go_limp: :meth:`Backend.set_torque` can switch torque off (teach by hand needs it).
        compliant: :meth:`Backend.set_compliant` lets joints yield to a hand while holding their goal.
        watchdog: The hardware stops by itself when the host goes silent (a crash leaves it safe).
    """

    measures_position: bool = True
    can_go_limp: bool = False
    compliant: bool = False
    watchdog: bool = False


class Backend(abc.ABC):
    """A place setpoints go: the MuJoCo arm, a Dynamixel bus, or a test double.

    Use it as a context manager: ``with backend: ...`` opens it and always closes it, leaving the hardware safe.
    """

    #: What this backend can do (see :class:`Capabilities`); a subclass states its own.
    capabilities: ClassVar[Capabilities] = Capabilities()
    #: How a message names this backend to a person ("the simulated arm"), never a class name.
    description: ClassVar[str] = "this backend"

    #: Joint names, in the order of every position tuple this backend takes or returns.
    joint_names: tuple[str, ...]
    #: The control tick (s) between sends; :func:`player.play` sets it to the plan's (see :meth:`set_tick_period`).
    dt: float = 0.01
    #: True for a simulator, whose world only moves when it is sent a setpoint (one tick per send): a caller
    #: that only reads (a teach take) keeps sending the hold pose so that time passes. False for real servos.
    steps_when_sent: ClassVar[bool] = False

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

        raise NotSupportedError(f"{self.description} cannot switch torque off")

    def set_compliant(self, enabled: bool, joints: Sequence[str] | None = None) -> None:
        """Let joints yield to a hand while still holding their goal (all joints when ``joints`` is None).

        Raises:
            NotSupportedError: When the backend has no compliant mode.
        """
        from player.errors import NotSupportedError

        raise NotSupportedError(f"{self.description} has no compliant mode")

    def set_tick_period(self, dt: float) -> None:
        """Set the control tick (s) the backend expects between sends (a simulator advances this much per send).

        Raises:
            ValueError: ``dt`` is not positive.
        """
        if not dt > 0.0:
            raise ValueError(f"dt: expected a positive time step (s), found {dt}")
        self.dt = float(dt)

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
