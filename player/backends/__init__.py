"""Backends: where setpoints go. Looked up by name and imported lazily (see :mod:`player.backends.registry`)."""

from player.backends.base import Backend, JointState
from player.backends.registry import BACKENDS, create_backend, open_backend

__all__ = ["BACKENDS", "Backend", "JointState", "create_backend", "open_backend"]
