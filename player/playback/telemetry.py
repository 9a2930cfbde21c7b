"""The per-tick log and the end-of-run summary.

Recording a tick appends a few floats to lists (no formatting, no I/O on the per-tick path); the CSV is written
when the run ends, whatever way it ends. Columns: ``t`` (the animation's scheduled time; the soft-start ramp runs
at negative t and ends at t = 0), ``lateness_s``, then ``<joint>.command`` and ``<joint>.measured`` per joint, in
radians.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from player.errors import InputError
from player.files import atomic_write

#: Largest lag (s) the lag estimate searches.
MAX_LAG_S = 0.3


@dataclass(frozen=True)
class JointTracking:
    """How well one joint followed.

    Attributes:
        name: Joint name.
        rms_error: RMS of measured minus command (rad), over the animation (t >= 0).
        max_error: Largest |measured - command| (rad).
        lag_s: The delay that best aligns measured with command (s).
        rms_error_vs_target: RMS of measured minus the un-led animation target (rad), when a lead was used.
    """

    name: str
    rms_error: float
    max_error: float
    lag_s: float
    rms_error_vs_target: float | None = None


class Telemetry:
    """Collects one row per tick; writes the CSV log and computes the tracking summary.

    Args:
        joint_names: The joints, in robot order.
        path: Where to write the CSV log, or None to keep it in memory only.
    """

    def __init__(self, joint_names: Sequence[str], path: str | os.PathLike[str] | None = None) -> None:
        self.joint_names = tuple(joint_names)
        self.path = Path(path) if path is not None else None
        self.times: list[float] = []
        self.lateness: list[float] = []
        self.commands: list[Sequence[float]] = []
        self.measured: list[Sequence[float]] = []
        self.targets: list[Sequence[float] | None] = []

    def record(
        self,
        t: float,
        lateness: float,
        command: Sequence[float],
        measured: Sequence[float],
        target: Sequence[float] | None = None,
    ) -> None:
        """Append one tick: animation time, lateness (s), command and measured positions (rad)."""
        self.times.append(t)
        self.lateness.append(lateness)
        self.commands.append(command)
        self.measured.append(measured)
        self.targets.append(target)

    def write(self) -> None:
        """Write the CSV log (if a path was given), atomically."""
        if self.path is None:
            return
        try:
            self._write(self.path)
        except OSError as exc:
            raise InputError(f"cannot write the log: {exc.strerror or exc}", source=str(self.path)) from None

    def _write(self, path: Path) -> None:
        header = ["t", "lateness_s"]
        for name in self.joint_names:
            header += [f"{name}.command", f"{name}.measured"]
        with atomic_write(path) as f:
            f.write(",".join(header) + "\n")
            for t, late, cmd, meas in zip(
                self.times, self.lateness, self.commands, self.measured, strict=True
            ):
                # float(): a numpy scalar's repr is ``np.float64(...)``, not a number a CSV reader takes.
                cells = [repr(float(t)), repr(float(late))]
                for c, m in zip(cmd, meas, strict=True):
                    cells += [repr(float(c)), repr(float(m))]
                f.write(",".join(cells) + "\n")

    def tracking(self, dt: float, start: float = 0.0) -> list[JointTracking]:
        """Per-joint tracking error and lag over the animation part of the run (t >= ``start``).

        Args:
            dt: The control period (s).
            start: The animation time the animation part starts at (``--start``); the soft-start ramp before
                it is left out.
        """
        if not self.times:
            return []
        t = np.asarray(self.times)
        keep = t >= start - 1e-12
        cmd = np.asarray(self.commands, dtype=float)[keep]
        meas = np.asarray(self.measured, dtype=float)[keep]
        targets = [x for x, k in zip(self.targets, keep, strict=True) if k]
        with_target = np.array([x is not None for x in targets], dtype=bool)
        tgt = np.asarray([x for x in targets if x is not None], dtype=float) if with_target.any() else None
        out = []
        for j, name in enumerate(self.joint_names):
            err = meas[:, j] - cmd[:, j]
            rms = float(np.sqrt(np.mean(err**2))) if err.size else 0.0
            worst = float(np.max(np.abs(err))) if err.size else 0.0
            vs_target = None
            if tgt is not None:
                vs_target = float(np.sqrt(np.mean((meas[with_target, j] - tgt[:, j]) ** 2)))
            out.append(JointTracking(name, rms, worst, estimate_lag(cmd[:, j], meas[:, j], dt), vs_target))
        return out


def estimate_lag(command: np.ndarray, measured: np.ndarray, dt: float) -> float:
    """The delay (s) that best aligns measured with delayed command (least variance of their difference).

    Searches shifts up to :data:`MAX_LAG_S`: first every few ticks (about every 5 ms, so a long run at a high
    rate costs little), then every tick around the best, and refines with a parabola through the best three.
    Returns 0 for a joint that barely moved (nothing to align).
    """
    n = len(command)
    if n < 4 or float(np.ptp(command)) < 1e-3:
        return 0.0
    max_shift = min(int(MAX_LAG_S / dt), n // 2)

    def cost(s: int) -> float:
        diff = measured[s:] - command[: n - s]
        return float(np.var(diff))  # a static offset (gravity sag) is not lag: remove the mean

    stride = max(1, round(0.005 / dt))
    coarse = min(range(0, max_shift + 1, stride), key=cost)
    lo, hi = max(0, coarse - stride), min(max_shift, coarse + stride)
    costs = {s: cost(s) for s in range(lo, hi + 1)}
    best = min(costs, key=costs.__getitem__)
    shift = float(best)
    if lo < best < hi:
        c0, c1, c2 = costs[best - 1], costs[best], costs[best + 1]
        denom = c0 - 2 * c1 + c2
        if denom > 0:
            shift += 0.5 * (c0 - c2) / denom
    return shift * dt if math.isfinite(shift) else 0.0
