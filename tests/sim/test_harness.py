"""The emulator's test harness runs the emulator itself, not the player's command line."""

from __future__ import annotations

from sim.bus.testing import start_emulator


def test_the_harness_starts_the_emulator_without_the_cli():
    with start_emulator() as emu:
        command = list(emu.process.args)
        assert command[1:3] == ["-m", "sim.bus"] and "player" not in command
        assert emu.register(1, "id") == 1  # and the bus answers
