"""Backends by name, imported lazily so that MuJoCo and the Dynamixel SDK load only when used."""

from __future__ import annotations

import contextlib
import importlib
from collections.abc import Iterator
from typing import Any

from player.backends.base import Backend
from player.errors import OptionError, UnknownOptionError
from player.robot import Robot

#: name -> "module:Class"
BACKENDS = {
    "sim": "sim.backend:SimBackend",
    "dynamixel": "player.backends.dynamixel.backend:DynamixelBackend",
}


def create_backend(name: str, robot: Robot, **options: Any) -> Backend:
    """Create the backend called ``name`` for ``robot``; ``options`` go to its constructor.

    Raises:
        UnknownOptionError: When no backend has that name (the message lists them).
    """
    if name not in BACKENDS:
        raise UnknownOptionError("backend", name, BACKENDS, field="backend")
    module_name, class_name = BACKENDS[name].split(":")
    backend_class = getattr(importlib.import_module(module_name), class_name)
    backend: Backend = backend_class(robot, **options)
    return backend


@contextlib.contextmanager
def open_backend(
    robot: Robot,
    kind: str = "sim",
    port: str | None = None,
    baud: int | None = None,
    **options: object,
) -> Iterator[Backend]:
    """Open a backend for ``robot`` and always close it (leaving servos safe), as a context manager.

    Args:
        robot: The robot.
        kind: ``sim`` (the MuJoCo arm) or ``dynamixel`` (servos on a bus).
        port: The serial port (dynamixel; default: the robot file's).
        baud: The baud rate (dynamixel; default: the robot file's).
        **options: Further backend options (``view`` for the sim, ``dt`` for either).

    Raises:
        UnknownOptionError: ``kind`` is not a backend.
        OptionError: ``port`` or ``baud`` given for the sim.
    """
    if kind == "sim" and (port is not None or baud is not None):
        raise OptionError(
            "the simulated arm has no serial port or baud rate", field="port" if port else "baud"
        )
    if kind != "sim":
        options = {"port": port, "baud": baud, **options}
    backend = create_backend(kind, robot, **options)
    with backend:
        yield backend
