"""Open the inputs a rig declares; each device library is imported only when its input is used."""

from __future__ import annotations

from contextlib import ExitStack

from player.puppet.input_event import InputSource
from player.puppet.rig import Rig


def open_inputs(rig: Rig, stack: ExitStack) -> list[InputSource]:
    """Open every input the rig declares and register its close on ``stack``.

    Raises:
        InputError: A port cannot be bound or a device is missing.
        NotSupportedError: The library an input needs is not installed, or the input is not built yet.
    """
    opened: list[InputSource] = []
    for kind, settings in rig.inputs.items():
        source: InputSource
        if kind == "osc":
            from player.puppet.osc_input import OscInput

            source = OscInput(int(settings.get("port", 9000)), str(settings.get("host", "127.0.0.1")))
        elif kind == "midi":
            from player.puppet.midi_input import MidiInput

            wanted = [c.source.address for c in rig.channels if c.source.kind == "midi"]
            source = MidiInput(port=settings.get("port"), virtual=settings.get("virtual"), wanted=wanted)
        else:
            from player.errors import NotSupportedError

            raise NotSupportedError(
                f"input {kind!r} is not available in this version",
            )
        stack.callback(source.close)
        opened.append(source)
    return opened
