"""OSC messages as bytes, the sending side: one float32 argument, as a fader or a stick in an OSC app sends it.

The encoding is OSC 1.0 (https://opensoundcontrol.stanford.edu/spec-1_0.html): an OSC-string is ASCII, ended by a
NUL and padded with NULs to a multiple of 4 bytes; the message is the address, the type tag string ``,f`` and
the value as a big-endian IEEE 754 float32. Receiving goes through python-osc (:mod:`player.puppet.osc_input`).
"""

from __future__ import annotations

import math
import struct

from player.errors import OptionError

#: Characters OSC 1.0 reserves for address patterns; the rig matches addresses exactly, so none may appear.
PATTERN_CHARACTERS = "#*,?[]{}"


def check_address(address: str) -> None:
    """Raise unless ``address`` is a plain OSC address (``/arm/base``).

    Raises:
        OptionError: ``field`` ``address``; the message says what was found and what is expected.
    """
    plain = (
        address.startswith("/")
        and len(address) > 1
        and address.isascii()
        and all(c.isprintable() and not c.isspace() and c not in PATTERN_CHARACTERS for c in address)
    )
    if not plain:
        raise OptionError(
            f"expected an OSC address such as /arm/base (ASCII, starting with '/', no spaces, none of "
            f"{PATTERN_CHARACTERS}), found {address!r}",
            field="address",
        )


def _osc_string(text: str) -> bytes:
    data = text.encode("ascii") + b"\0"
    return data + b"\0" * (-len(data) % 4)


def float_message(address: str, value: float) -> bytes:
    """One OSC message: ``address`` with one float32 argument.

    Raises:
        OptionError: When ``address`` is not a plain OSC address, or ``value`` is not finite.
    """
    check_address(address)
    if not math.isfinite(value):
        raise OptionError(f"expected a finite value, found {value}", field="value")
    return _osc_string(address) + _osc_string(",f") + struct.pack(">f", value)
