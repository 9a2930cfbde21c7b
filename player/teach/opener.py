"""A teach session opened on a named backend: what ``player teach`` runs, callable from a script.

:func:`open_teach_session` opens the backend at the sampling rate, builds the :class:`TeachSession` and checks,
before anything moves, everything :meth:`TeachSession.run` would refuse; the caller then runs it (with a keyboard
poll, or headless) inside the ``with`` block, and the backend is closed when the block ends.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from player.robot import Robot
from player.teach.session import TeachSession, TeachStatus
from player.teach.take_file import DEFAULT_TOLERANCE_DEG

__all__ = ["open_teach_session"]


@contextmanager
def open_teach_session(
    robot: Robot,
    out_path: str | os.PathLike[str],
    *,
    backend: str = "dynamixel",
    port: str | None = None,
    baud: int | None = None,
    joints: Sequence[str] | None = None,
    mode: str = "keyframes",
    rate_hz: float = 100.0,
    duration_s: float | None = None,
    spacing_s: float | None = None,
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG,
    compliant: bool = False,
    keep_lead_in: bool = False,
    on_status: Callable[[TeachStatus], None] | None = None,
    headless: bool = False,
) -> Iterator[TeachSession]:
    """Open ``backend`` for ``robot`` and yield a teach session on it, checked ready to run.

    Args:
        robot: The robot description.
        out_path: The take to write (``TAKE.yaml``); its journal goes beside it.
        backend: ``dynamixel`` (a servo bus) or ``sim`` (the MuJoCo arm).
        port: The Dynamixel serial port (the robot file's ``bus.port`` when None); ignored by other backends.
        baud: The Dynamixel baud rate (the robot file's ``bus.baud`` when None); ignored by other backends.
        joints: Joint names to teach (all when None); see :class:`TeachSession` for this and the rest.
        mode: ``keyframes`` or ``continuous``.
        rate_hz: Sampling rate, also the backend's tick (Hz).
        duration_s: Stop after this long (required headless).
        spacing_s: Keyframe mode: key i at i * spacing_s.
        tolerance_deg: Reduction tolerance of a continuous take.
        compliant: The backend's compliant mode instead of torque off.
        keep_lead_in: Keyframe mode: keep the time before the first key.
        on_status: Called once per tick with a :class:`TeachStatus`.
        headless: The session will run without a keyboard (then a duration, and for keys a spacing, are needed).

    Raises:
        OptionError: An option is out of range or missing (its ``field`` names the parameter).
        NotSupportedError: The backend cannot measure, go limp, or (with ``compliant``) yield to a hand.
        BackendError: The backend cannot be opened.
    """
    from player.backends.registry import create_backend

    options: dict[str, Any] = {"dt": 1.0 / rate_hz} if rate_hz > 0 else {}
    if backend == "dynamixel":
        options.update(port=port, baud=baud)
    with create_backend(backend, robot, **options) as opened:
        session = TeachSession(
            opened,
            robot,
            joints,
            out_path,
            mode=mode,
            rate_hz=rate_hz,
            duration_s=duration_s,
            spacing_s=spacing_s,
            tolerance_deg=tolerance_deg,
            compliant=compliant,
            keep_lead_in=keep_lead_in,
            on_status=on_status,
        )
        session.check_ready(headless=headless)
        yield session
