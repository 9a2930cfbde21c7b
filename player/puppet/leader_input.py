"""A leader arm: a second Dynamixel bus, read with torque off, its joints mapped by name to the follower's.

The performer moves the leader by hand; on every tick its present positions are read (one Sync Read) and
reported as ``leader:JOINT`` events in the rig's units (degrees by default), so a channel with no ``range`` and
no ``to`` follows its leader joint one to one. The leader is opened like any Dynamixel bus (configured, torque on
to hold it while it is set up) and then switched limp. Coupling the follower to it goes through the loop's
:class:`~player.puppet.start_gate.StartGate`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from player.backends.base import Backend
from player.errors import UnknownNameError
from player.puppet.input_event import InputEvent


class LeaderInput:
    """Reads a leader arm.

    Args:
        backend: The leader's backend (not yet open).
        joints: Leader joint names the rig uses.
        scale: SI units per channel unit (pi / 180 for degrees, 0.001 for mm): one for all joints, or one per
            joint of ``joints``.

    Raises:
        UnknownNameError: A joint the rig names is not one of the leader's (the message lists them).
    """

    name = "leader"

    def __init__(self, backend: Backend, joints: Sequence[str], scale: float | Sequence[float]) -> None:
        names = backend.joint_names
        for joint in joints:
            if joint not in names:
                raise UnknownNameError("leader joint", joint, names, field=f"leader:{joint}")
        scales = [float(scale)] * len(joints) if isinstance(scale, int | float) else [float(x) for x in scale]
        self._columns = [(f"leader:{j}", names.index(j), k) for j, k in zip(joints, scales, strict=True)]
        self._backend = backend
        backend.open()
        try:
            backend.set_torque(False)
        except BaseException:
            backend.close()
            raise
        self._closed = False

    def poll(self) -> list[InputEvent]:
        """The leader's present positions, one event per mapped joint."""
        positions = self._backend.read().positions
        return [InputEvent(address, (positions[i] / k,)) for address, i, k in self._columns]

    def close(self) -> None:
        """Close the leader's bus (idempotent)."""
        if not self._closed:
            self._closed = True
            self._backend.close()


def leader_robot_path(rig_source: str, robot: str) -> Path:
    """The leader's robot file, relative to the rig file's folder."""
    path = Path(robot)
    return path if path.is_absolute() else Path(rig_source).resolve().parent / path
