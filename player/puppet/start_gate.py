"""The leader arm's start gate: refuse to couple while the follower is far from its leader, then bring it over.

GELLO refuses to start while any joint differs from its leader by more than 0.8 rad, then ramps in 25 steps
relative to the *present* follower position, which on position servos leaves a residual that grows with the gap
(reference/puppeteering.md). Here the gate stays closed while any leader channel's target is further than
``gate_rad`` from the follower's measured position (or has no input yet); once every one is within it, the
channels go live and their transition is stretched so that the commanded position moves at no more than
``speed_rad_s`` (the loop's layers make that transition velocity-continuous; the safety filter still limits).
The gate closes no more once open: losing the leader then follows each channel's ``on_loss``.
"""

from __future__ import annotations

from collections.abc import Sequence


class StartGate:
    """Decides when leader channels may couple.

    Args:
        joints: Follower joint indices of the leader channels.
        gate_rad: The largest gap allowed at coupling (rad).
        speed_rad_s: The coupling speed (rad/s).
    """

    def __init__(self, joints: Sequence[int], gate_rad: float, speed_rad_s: float) -> None:
        self.joints = tuple(joints)
        self.gate_rad = gate_rad
        self.speed_rad_s = speed_rad_s
        self.open = False
        #: The largest gap at the last check (rad) and its joint index, while closed.
        self.worst_gap = 0.0
        self.worst_joint: int | None = None

    def check(self, targets: Sequence[float | None], measured: Sequence[float]) -> bool:
        """Open when every leader channel has a target within ``gate_rad`` of the follower; return ``open``.

        Args:
            targets: Per follower joint, the leader channel's mapped target (rad), None without input.
            measured: The follower's measured positions (rad).
        """
        if self.open:
            return True
        worst, where = 0.0, None
        for j in self.joints:
            target = targets[j]
            if target is None:
                self.worst_gap, self.worst_joint = float("inf"), j
                return False
            gap = abs(target - measured[j])
            if gap >= worst:
                worst, where = gap, j
        self.worst_gap, self.worst_joint = worst, where
        self.open = worst <= self.gate_rad
        return self.open
