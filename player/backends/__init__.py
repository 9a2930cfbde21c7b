"""Backends: where setpoints go. Looked up by name and imported lazily (see :mod:`player.backends.registry`)."""

from player.backends.base import Backend, JointState

__all__ = ["Backend", "JointState"]
