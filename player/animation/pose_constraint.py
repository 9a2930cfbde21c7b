"""What a pose track asks of its site: the whole pose, the position only, or the position and one pointing axis.

An arm with six joints can follow a full pose; one with five cannot follow an arbitrary orientation but can point
one tool axis anywhere (five constraints: position and a direction); one with four or fewer can follow a position
only. :class:`PoseConstraint` is the value a pose track carries (``orientation: none``, ``weights:``, ``align:``
in the file); the IK solver (:mod:`player.kinematics.ik_solver`) reads it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["CONSTRAINT_MODES", "PoseConstraint"]

#: ``pose``: position and full orientation; ``position``: position only; ``align``: position and one tool axis.
CONSTRAINT_MODES = ("pose", "position", "align")


@dataclass(frozen=True)
class PoseConstraint:
    """What a pose track constrains, and how much each error counts.

    The tolerances apply to the weighted errors: a target is reached when ``position_weight * position_error``
    is within the position tolerance and ``orientation_weight * orientation_error`` within the orientation
    tolerance. So weights of 1 (the default) mean the tolerances as given, and ``orientation_weight = 0.1``
    accepts ten times the orientation tolerance (and lets position win where the two cannot both be met).

    Attributes:
        mode: One of :data:`CONSTRAINT_MODES`.
        axis: ``align`` only: the tool axis (unit vector in the site's frame) that must point where the same
            axis of the target orientation points; the rotation about it is free.
        position_weight: Weight of the position error (> 0).
        orientation_weight: Weight of the orientation error (> 0; a track with weight 0 is ``position`` mode).
    """

    mode: str = "pose"
    axis: tuple[float, float, float] | None = None
    position_weight: float = 1.0
    orientation_weight: float = 1.0

    def __post_init__(self) -> None:
        if self.mode not in CONSTRAINT_MODES:
            raise ValueError(f"mode: expected one of {', '.join(CONSTRAINT_MODES)}, found {self.mode!r}")
        if (self.mode == "align") != (self.axis is not None):
            raise ValueError("an axis is given exactly when mode is 'align'")
        if self.axis is not None:
            norm = math.sqrt(sum(c * c for c in self.axis))
            if not math.isfinite(norm) or norm < 1e-9:
                raise ValueError(f"axis: expected a non-zero finite vector, found {self.axis}")
            x, y, z = (c / norm for c in self.axis)
            object.__setattr__(self, "axis", (x, y, z))
        if not (math.isfinite(self.position_weight) and self.position_weight > 0.0):
            raise ValueError(f"position_weight: expected a positive weight, found {self.position_weight}")
        if not (math.isfinite(self.orientation_weight) and self.orientation_weight > 0.0):
            raise ValueError(
                f"orientation_weight: expected a positive weight, found {self.orientation_weight}"
            )

    @property
    def constrains_orientation(self) -> bool:
        """Whether any part of the orientation is constrained (``pose`` or ``align``)."""
        return self.mode != "position"

    @property
    def is_default(self) -> bool:
        """The full pose with unit weights (what a version-1 track without these fields asks)."""
        return self == PoseConstraint()

    def describe(self) -> str:
        """A few words for reports: ``pose``, ``position only`` or ``position + tool axis [0, 0, 1]``."""
        if self.mode == "position":
            return "position only"
        if self.mode == "align":
            assert self.axis is not None
            return "position + tool axis [" + ", ".join(f"{c:g}" for c in self.axis) + "]"
        return "pose"
