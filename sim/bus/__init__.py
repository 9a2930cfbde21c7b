"""A Dynamixel Protocol 2.0 servo bus emulator on a Linux pseudo-terminal, backed by the simulated arm.

Layers, bottom up: :mod:`~sim.bus.packet` (CRC, stuffing, parsing, status building), :mod:`~sim.bus.registers`
(the control table declared once), :mod:`~sim.bus.models` (what differs per model), :mod:`~sim.bus.control_table`
(one servo's memory and its byte-level read/write), :mod:`~sim.bus.motion` (one servo's body: profile, present
values, heat, load), :mod:`~sim.bus.servo` (one servo's instructions and rules), :mod:`~sim.bus.bus`
(instruction dispatch), :mod:`~sim.bus.arm` (servos bound to MuJoCo joints), :mod:`~sim.bus.faults`,
:mod:`~sim.bus.hand`, :mod:`~sim.bus.pty_server` (the pty and wire time), :mod:`~sim.bus.control` (the test
control channel), :mod:`~sim.bus.emulator` (assembly) and :mod:`~sim.bus.testing` (a subprocess for tests).
Written from the ROBOTIS e-manual, independently of the Dynamixel SDK it is tested against.
"""

from __future__ import annotations
