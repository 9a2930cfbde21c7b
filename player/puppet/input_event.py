"""What every live input produces: events with an address and values, polled once per tick.

Devices sit behind one small interface (:class:`InputSource`): ``poll()`` returns what arrived since the last
call, without blocking. Addresses are the rig's source text (``osc:/arm/elbow``, ``midi:cc/1/7``,
``gamepad:axis/0``, ``leader:elbow``), so routing an event to its channel is one dictionary look-up; OSC control
messages arrive as ``osc:/player/live`` and so on. :class:`ScriptedInput` is the deterministic fake for tests.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, NamedTuple, Protocol


class InputEvent(NamedTuple):
    """One message from an input.

    Attributes:
        address: The source address (see the module docstring).
        values: Its arguments (numbers for channels; a name and a number for control messages).
    """

    address: str
    values: tuple[Any, ...]


class InputSource(Protocol):
    """A live input: polled on every tick, closed at the end."""

    #: Short name for summaries (``osc``, ``midi``...).
    name: str

    def poll(self) -> list[InputEvent]:
        """Return the events that arrived since the last poll (never blocks)."""
        ...

    def close(self) -> None:
        """Release the device or socket (idempotent)."""
        ...


class ScriptedInput:
    """A fake input that releases scripted events once a clock reaches their time.

    Args:
        events: ``(time_s, address, values)`` triples, in time order.
        now: The clock the loop runs on (e.g. a :class:`~player.playback.clock.FakeClock`'s ``now``).
        name: Its name in summaries.
    """

    def __init__(
        self,
        events: Sequence[tuple[float, str, tuple[Any, ...]]],
        now: Callable[[], float],
        name: str = "scripted",
    ) -> None:
        self.name = name
        self._events = sorted(events, key=lambda e: e[0])
        self._next = 0
        self._now = now
        self.closed = False

    def poll(self) -> list[InputEvent]:
        """The scripted events due by now."""
        now = self._now()
        out = []
        while self._next < len(self._events) and self._events[self._next][0] <= now + 1e-12:
            _, address, values = self._events[self._next]
            out.append(InputEvent(address, tuple(values)))
            self._next += 1
        return out

    def close(self) -> None:
        """Mark closed."""
        self.closed = True
