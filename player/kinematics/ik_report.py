"""What compiling pose tracks found before anything moved: unreachable stretches and IK branch flips."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class UnreachableInterval:
    """A stretch of consecutive samples where IK did not reach the target within tolerance.

    Attributes:
        site: The pose track's site.
        start: Time of the first unreachable sample (s).
        end: Time of the last unreachable sample (s).
        max_position_error: Worst position error in the interval (m).
        max_orientation_error: Worst constrained orientation error in the interval (rad): the full angle for a
            pose, the tool axis's angle for ``align``, 0 for position only.
        reason: Why (see :data:`player.kinematics.path_tracker.MISS_REASONS`): ``position`` or ``orientation``
            (no seed reaches the target even without joint limits), ``joint limit`` (one does once the limits are
            lifted), ``branch`` (a seed reaches it, but no continuous path from the rest of the track does).
        constrained: What the track constrains, as :meth:`player.animation.PoseConstraint.describe` says it.
    """

    site: str
    start: float
    end: float
    max_position_error: float
    max_orientation_error: float
    reason: str = "position"
    constrained: str = "pose"

    @property
    def max_position_error_mm(self) -> float:
        """Worst position error (mm)."""
        return self.max_position_error * 1000.0

    @property
    def max_orientation_error_deg(self) -> float:
        """Worst orientation error (degrees)."""
        return math.degrees(self.max_orientation_error)

    def format(self) -> str:
        """One line describing the interval."""
        what = {
            "position": "out of reach (position)",
            "orientation": "out of reach (orientation)",
            "joint limit": "beyond the joint limits",
            "branch": "reachable only on another IK branch (no continuous path)",
        }.get(self.reason, self.reason)
        errors = f"{self.max_position_error_mm:.2f} mm"
        if self.constrained != "position only":
            errors += f" and {self.max_orientation_error_deg:.2f} deg"
        return (
            f"unreachable: pose track {self.site!r} from t={self.start:.3f} s to t={self.end:.3f} s, "
            f"{what}, worst error {errors} ({self.constrained})"
        )


@dataclass(frozen=True)
class BranchFlip:
    """Jumps between consecutive IK solutions larger than the joint's velocity limit allows in one period.

    Either the solver switched branch (a wrist or elbow flip near a singularity) or the pose path asks for more
    speed than the joint has; both would make the servo fall behind or jerk. Over-limit steps of one joint that
    are close together (see :data:`player.kinematics.pose_compiler.FLIP_MERGE_S`) are merged into one entry.

    Attributes:
        site: The pose track's site.
        joint: The joint that jumps.
        time: Time of the sample the worst jump lands on (s); it started one control period earlier.
        jump: Size of the worst jump (rad).
        limit: The largest change the velocity limit allows in one control period (rad).
        start: Time the first over-limit step of the entry lands on (s).
        end: Time the last one lands on (s).
        steps: How many steps were over the limit.
    """

    site: str
    joint: str
    time: float
    jump: float
    limit: float
    start: float
    end: float
    steps: int = 1

    def format(self) -> str:
        """One line describing the jump."""
        where = (
            f"at t={self.time:.3f} s"
            if self.steps == 1
            else f"at t={self.time:.3f} s ({self.steps} steps over the limit from t={self.start:.3f} to {self.end:.3f} s)"
        )
        return (
            f"branch flip: pose track {self.site!r} joint {self.joint!r} jumps {math.degrees(self.jump):.2f} deg "
            f"in one step {where}; its velocity limit allows {math.degrees(self.limit):.2f} deg per step"
        )


@dataclass(frozen=True)
class IKReport:
    """Problems found while compiling pose tracks; empty when the clip can be played as solved.

    Attributes:
        unreachable: Unreachable intervals, in time order per site.
        flips: Branch flips, in time order per site.
        position_tolerance: The tolerance used (m).
        orientation_tolerance: The tolerance used (rad).
    """

    unreachable: tuple[UnreachableInterval, ...]
    flips: tuple[BranchFlip, ...]
    position_tolerance: float
    orientation_tolerance: float

    @property
    def is_clean(self) -> bool:
        """No unreachable interval and no branch flip."""
        return not self.unreachable and not self.flips

    def lines(self) -> list[str]:
        """One line per problem (empty when clean)."""
        return [u.format() for u in self.unreachable] + [f.format() for f in self.flips]

    def format(self) -> str:
        """The report as text: one line per problem, or a one-line all-clear."""
        if self.is_clean:
            return (
                f"IK: every pose reached within {self.position_tolerance * 1000:.2f} mm and "
                f"{math.degrees(self.orientation_tolerance):.2f} deg; no branch flips"
            )
        return "\n".join(self.lines())
