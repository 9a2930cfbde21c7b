"""The Dynamixel Protocol 2.0 backend, through the official ``dynamixel-sdk``.

One concern per module: :mod:`~player.backends.dynamixel.control_table` (registers as typed data, per-model
tables), :mod:`~player.backends.dynamixel.port` (the serial port, latency timer), :mod:`~player.backends.dynamixel.bus`
(one read path, one write path, one error mapper), :mod:`~player.backends.dynamixel.sync` (Sync Write, Sync Read and
Fast Sync Read), :mod:`~player.backends.dynamixel.sdk_results` (the SDK's result codes in words),
:mod:`~player.backends.dynamixel.setup` (acknowledged configuration), :mod:`~player.backends.dynamixel.faults` (what a
failure means), :mod:`~player.backends.dynamixel.lock` (one player per port), :mod:`~player.backends.dynamixel.wire_time`
(what a cycle costs on the wire), :mod:`~player.backends.dynamixel.connection` (connect, configure, torque, a safe
close), :mod:`~player.backends.dynamixel.tick_io` (the per-tick transfers and counters),
:mod:`~player.backends.dynamixel.fault_guard` (hardware errors, the bus watchdog, the safe stop),
:mod:`~player.backends.dynamixel.backend` (the :class:`DynamixelBackend` that puts them together) and
:mod:`~player.backends.dynamixel.diagnosis` (:func:`diagnose`, what ``player doctor`` reports).
"""

from player.backends.dynamixel.backend import DynamixelBackend
from player.backends.dynamixel.diagnosis import DoctorReport, Finding, diagnose

__all__ = ["DoctorReport", "DynamixelBackend", "Finding", "diagnose"]
