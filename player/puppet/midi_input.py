"""MIDI: control changes (7-bit and 14-bit pairs) and notes from a controller, through mido.

Addresses (channels 1-16, as printed on controllers): ``midi:cc/CH/NUM`` (value / 127),
``midi:cc14/CH/MSB`` (CC MSB 0-31 with its LSB partner MSB + 32: ``(msb << 7 | lsb) / 16383``), and
``midi:note/CH/NUM`` (note-on velocity / 127; note-off or velocity 0 gives 0). A 14-bit pair is reported as
``cc14`` only when the rig asks for it, so its two halves are neither reported twice nor counted as ignored.
Everything else (pitch bend, program change, clock, sysex) becomes ``midi:other`` and is ignored by the loop
(counted).

:class:`MidiParser` turns raw bytes or mido messages into events and needs no MIDI port: tests drive it with
bytes. :class:`MidiInput` reads a real port (a substring of its name) or opens a virtual one; that needs
python-rtmidi and a working ALSA sequencer or JACK server.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from player.errors import InputError, MissingDependencyError, NotSupportedError, install_hint
from player.puppet.input_event import InputEvent


class MidiParser:
    """Stateful MIDI -> events (it remembers the halves of 14-bit pairs and partial messages).

    Args:
        wanted: The addresses the rig uses (decides which CCs pair up as 14-bit values).
    """

    def __init__(self, wanted: Iterable[str] = ()) -> None:
        try:
            import mido
        except ImportError:
            raise MissingDependencyError("MIDI input", "mido", "midi") from None
        self._parser = mido.Parser()
        self._wanted = set(wanted)
        self._msb: dict[tuple[int, int], int] = {}
        self._lsb: dict[tuple[int, int], int] = {}

    def feed_bytes(self, data: bytes) -> list[InputEvent]:
        """Parse raw MIDI bytes (complete or partial messages) into events."""
        self._parser.feed(data)
        return self.events(self._parser)

    def events(self, messages: Iterable[Any]) -> list[InputEvent]:
        """Turn mido messages into events."""
        out = []
        for message in messages:
            out.append(self._event(message))
        return out

    def _event(self, message: Any) -> InputEvent:
        kind = message.type
        if kind == "control_change":
            ch, num, value = message.channel + 1, message.control, message.value
            pair = num if num < 32 else num - 32 if num < 64 else None
            if pair is not None and f"midi:cc14/{ch}/{pair}" in self._wanted:
                (self._msb if num < 32 else self._lsb)[(ch, pair)] = value
                msb, lsb = self._msb.get((ch, pair), 0), self._lsb.get((ch, pair), 0)
                return InputEvent(f"midi:cc14/{ch}/{pair}", (((msb << 7) | lsb) / 16383.0,))
            return InputEvent(f"midi:cc/{ch}/{num}", (value / 127.0,))
        if kind in ("note_on", "note_off"):
            velocity = message.velocity if kind == "note_on" else 0
            return InputEvent(f"midi:note/{message.channel + 1}/{message.note}", (velocity / 127.0,))
        return InputEvent("midi:other", (kind,))


class MidiInput:
    """A MIDI input port, polled without blocking.

    Args:
        port: A substring of the input port's name (the first match is opened).
        virtual: Open a virtual input port with this name instead (other programs connect to it).
        wanted: The addresses the rig uses (see :class:`MidiParser`).
        source: The file that asked for this input (the rig), named in errors.

    Raises:
        InputError: No port matches (the message lists the ports there are).
        NotSupportedError: mido or its python-rtmidi backend is missing, or the system has no MIDI (no ALSA
            sequencer, no JACK server).
    """

    name = "midi"

    def __init__(
        self,
        port: str | None = None,
        virtual: str | None = None,
        wanted: Iterable[str] = (),
        *,
        source: str | None = None,
    ) -> None:
        self._parser = MidiParser(wanted)
        import mido

        try:
            if virtual is not None:
                self._port = mido.open_input(virtual, virtual=True)
            else:
                names = mido.get_input_names()
                matches = [n for n in names if port is not None and port in n]
                if not matches:
                    raise InputError(
                        f"no MIDI input port matches {port!r}; ports: {', '.join(names) or 'none'}",
                        source=source,
                        field="inputs.midi.port",
                    )
                self._port = mido.open_input(matches[0])
        except InputError:
            raise
        except (ImportError, OSError, SystemError, RuntimeError) as exc:
            where = f"{source}: inputs.midi: " if source else ""
            raise NotSupportedError(
                f"{where}cannot open MIDI ({exc}); real MIDI ports need python-rtmidi ({install_hint('midi')}) "
                "and ALSA or JACK"
            ) from None
        self._closed = False

    def poll(self) -> list[InputEvent]:
        """Every message received since the last poll."""
        return self._parser.events(self._port.iter_pending())

    def close(self) -> None:
        """Close the port (idempotent)."""
        if not self._closed:
            self._closed = True
            self._port.close()
