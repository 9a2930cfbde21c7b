"""The Dynamixel Protocol 2.0 backend, through the official ``dynamixel-sdk``.

One concern per module: :mod:`~player.backends.dynamixel.control_table` (registers as typed data, per-model
tables), :mod:`~player.backends.dynamixel.port` (the serial port, latency timer), :mod:`~player.backends.dynamixel.bus`
(one read path, one write path, one error mapper), :mod:`~player.backends.dynamixel.setup` (acknowledged
configuration), :mod:`~player.backends.dynamixel.faults` (what a failure means), :mod:`~player.backends.dynamixel.lock`
(one player per port), :mod:`~player.backends.dynamixel.wire_time` (what a cycle costs on the wire), and
:mod:`~player.backends.dynamixel.backend` (the :class:`DynamixelBackend` that puts them together).
"""

from player.backends.dynamixel.backend import DynamixelBackend

__all__ = ["DynamixelBackend"]
