"""A gamepad or joystick through SDL2 (PySDL2 and its bundled SDL binaries, the ``gamepad`` extra).

Each poll updates SDL's joystick state and reports the axes and buttons the rig uses: ``gamepad:axis/N``
(-1..1: the raw -32768..32767 divided by 32767 and clamped, so both ends reach exactly -1 and +1, unlike
pygame's value / 32768) and ``gamepad:button/N`` (0 or 1). A stick reports its state on every tick, so loss is a
pad that was unplugged (no reports). Only the joystick subsystem is started (no window, no video).
Tests use SDL's virtual joysticks (``SDL_JoystickAttachVirtual``).
"""

from __future__ import annotations

from collections.abc import Iterable

from player.errors import InputError, NotSupportedError
from player.puppet.input_event import InputEvent


class GamepadInput:
    """One SDL joystick, polled without blocking.

    Args:
        index: SDL's device index (0 for the first pad plugged in).
        wanted: The addresses the rig uses (``gamepad:axis/N``, ``gamepad:button/N``).
        source: The file that asked for this input (the rig), named in errors.

    Raises:
        NotSupportedError: PySDL2 or its SDL binaries are missing, or SDL's joystick subsystem does not start.
        InputError: There is no joystick with that index (the message says how many there are).
    """

    name = "gamepad"

    def __init__(self, index: int = 0, wanted: Iterable[str] = (), *, source: str | None = None) -> None:
        try:
            import sdl2
        except ImportError:
            raise NotSupportedError(
                "gamepad input needs PySDL2: pip install 'servo-player[gamepad]'"
            ) from None
        self._sdl = sdl2
        sdl2.SDL_SetHint(sdl2.SDL_HINT_JOYSTICK_ALLOW_BACKGROUND_EVENTS, b"1")
        if sdl2.SDL_InitSubSystem(sdl2.SDL_INIT_JOYSTICK) != 0:
            where = f"{source}: inputs.gamepad: " if source else ""
            raise NotSupportedError(
                f"{where}SDL joystick subsystem: {sdl2.SDL_GetError().decode(errors='replace')}"
            )
        count = sdl2.SDL_NumJoysticks()
        if not 0 <= index < count:
            sdl2.SDL_QuitSubSystem(sdl2.SDL_INIT_JOYSTICK)
            raise InputError(
                f"no gamepad with index {index}; {count} found", source=source, field="inputs.gamepad.index"
            )
        self._joystick = sdl2.SDL_JoystickOpen(index)
        self.device_name = (sdl2.SDL_JoystickName(self._joystick) or b"").decode(errors="replace")
        self._axes: list[tuple[str, int]] = []
        self._buttons: list[tuple[str, int]] = []
        for address in wanted:
            kind, _, number = address.removeprefix("gamepad:").partition("/")
            (self._axes if kind == "axis" else self._buttons).append((address, int(number)))
        self._closed = False

    def poll(self) -> list[InputEvent]:
        """The wanted axes and buttons now; nothing once the pad is unplugged."""
        sdl = self._sdl
        sdl.SDL_JoystickUpdate()
        if not sdl.SDL_JoystickGetAttached(self._joystick):
            return []
        out = []
        for address, axis in self._axes:
            value = sdl.SDL_JoystickGetAxis(self._joystick, axis) / 32767.0
            out.append(InputEvent(address, (max(-1.0, min(1.0, value)),)))
        for address, button in self._buttons:
            out.append(InputEvent(address, (float(sdl.SDL_JoystickGetButton(self._joystick, button)),)))
        return out

    def close(self) -> None:
        """Close the joystick and SDL's joystick subsystem (idempotent)."""
        if not self._closed:
            self._closed = True
            self._sdl.SDL_JoystickClose(self._joystick)
            self._sdl.SDL_QuitSubSystem(self._sdl.SDL_INIT_JOYSTICK)
