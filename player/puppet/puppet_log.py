"""The per-tick log of a live run: ``t,wall_s,lateness_s,<joint>.input,<joint>.command,<joint>.measured``.

``t`` is the live time (s; the soft start runs at negative t and ends at 0), ``wall_s`` the Unix time taken just
before the command was sent (to line the log up with other recordings: audio, video, the sender's own log),
``input`` the mapped target before the filter (rad; empty when the joint has no channel or its channel has no
input), ``command`` what was sent after the safety filter, ``measured`` what the backend read (rad). Ticks append
to lists; the file is written once, when the run ends (atomically). The tracking summary reuses
:class:`~player.playback.telemetry.Telemetry`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from player.errors import InputError
from player.files import atomic_write
from player.playback.telemetry import Telemetry


class PuppetLog:
    """Collects one row per tick and writes the CSV.

    Args:
        joint_names: The joints, in robot order.
        path: Where to write the CSV, or None to keep it in memory only.
    """

    def __init__(self, joint_names: Sequence[str], path: str | os.PathLike[str] | None = None) -> None:
        self.joint_names = tuple(joint_names)
        self.path = Path(path) if path is not None else None
        self.telemetry = Telemetry(joint_names)
        self.wall: list[float] = []
        self.inputs: list[Sequence[float | None]] = []

    def record(
        self,
        t: float,
        wall_s: float,
        lateness: float,
        inputs: Sequence[float | None],
        command: Sequence[float],
        measured: Sequence[float],
    ) -> None:
        """Append one tick."""
        self.telemetry.record(t, lateness, command, measured)
        self.wall.append(wall_s)
        self.inputs.append(inputs)

    def write(self) -> None:
        """Write the CSV (if a path was given), atomically.

        Raises:
            InputError: When the file cannot be written.
        """
        if self.path is None:
            return
        header = ["t", "wall_s", "lateness_s"]
        for name in self.joint_names:
            header += [f"{name}.input", f"{name}.command", f"{name}.measured"]
        tel = self.telemetry
        try:
            with atomic_write(self.path) as f:
                f.write(",".join(header) + "\n")
                for t, wall, late, inp, cmd, meas in zip(
                    tel.times, self.wall, tel.lateness, self.inputs, tel.commands, tel.measured, strict=True
                ):
                    cells = [repr(float(t)), f"{wall:.6f}", repr(float(late))]
                    for i, c, m in zip(inp, cmd, meas, strict=True):
                        cells += ["" if i is None else repr(float(i)), repr(float(c)), repr(float(m))]
                    f.write(",".join(cells) + "\n")
        except OSError as exc:
            raise InputError(f"cannot write the log: {exc.strerror or exc}", source=str(self.path)) from None
