"""Backends by name, imported lazily so that MuJoCo and the Dynamixel SDK load only when used."""

from __future__ import annotations

import importlib
from typing import Any

from player.backends.base import Backend
from player.errors import UnknownNameError
from player.robot import Robot

#: name -> "module:Class"
BACKENDS = {
    "sim": "sim.backend:SimBackend",
    "dynamixel": "player.backends.dynamixel.backend:DynamixelBackend",
}


def create_backend(name: str, robot: Robot, **options: Any) -> Backend:
    """Create the backend called ``name`` for ``robot``; ``options`` go to its constructor.

    Raises:
        UnknownNameError: When no backend has that name (the message lists them).
    """
    if name not in BACKENDS:
        raise UnknownNameError("backend", name, BACKENDS, field="backend")
    module_name, class_name = BACKENDS[name].split(":")
    backend_class = getattr(importlib.import_module(module_name), class_name)
    backend: Backend = backend_class(robot, **options)
    return backend
