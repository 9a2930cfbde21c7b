"""OSC 1.0 datagrams parsed with bounds of our own: every step moves forward, every size is checked.

python-osc 1.10.2's bundle parser loops forever on an element size of -4 (issue 22): one 40-byte packet froze a
live show. This parser reads a datagram of ``n`` bytes in O(n) steps whatever it holds: a bundle element's size
must be positive, a multiple of 4 and inside what is left; bundles nest at most :data:`MAX_BUNDLE_DEPTH` deep; a
datagram yields at most :data:`MAX_MESSAGES` messages. Anything else raises :class:`MalformedDatagram` with a
short ``kind`` (for counting and warning once per kind) and a detail.

Spec: https://opensoundcontrol.stanford.edu/spec-1_0.html (OSC-string: ASCII, NUL-terminated, padded to a
multiple of 4 bytes; big-endian numbers; bundle = ``#bundle`` and a NUL, an 8-byte time tag, elements each prefixed by
an int32 size). Argument types read: ``i f d h s S b T F N I c t m r``; arrays (``[ ]``) are refused.
"""

from __future__ import annotations

import struct
from typing import Any, NamedTuple

#: Bundles inside bundles, at most this deep (the outermost is depth 1).
MAX_BUNDLE_DEPTH = 8
#: The most messages one datagram may carry.
MAX_MESSAGES = 1024
#: The most arguments one message may carry.
MAX_ARGUMENTS = 64

_BUNDLE = b"#bundle\x00"
_FIXED: dict[str, tuple[int, str]] = {
    "i": (4, ">i"),
    "f": (4, ">f"),
    "d": (8, ">d"),
    "h": (8, ">q"),
    "t": (8, ">Q"),
    "c": (4, ">I"),
    "r": (4, ">I"),
}
_CONSTANTS: dict[str, Any] = {"T": True, "F": False, "N": None, "I": float("inf")}


class OscMessage(NamedTuple):
    """One OSC message.

    Attributes:
        address: Its address pattern (``/arm/elbow``).
        values: Its arguments (int, float, str, bytes, bool, None).
    """

    address: str
    values: tuple[Any, ...]


class MalformedDatagram(ValueError):
    """A datagram that is not valid OSC.

    Attributes:
        kind: A short name of what is wrong (``bundle element size``, ``truncated``...), one per kind of fault.
        detail: What was found, and where (byte offset).
    """

    def __init__(self, kind: str, detail: str) -> None:
        super().__init__(f"{kind}: {detail}")
        self.kind = kind
        self.detail = detail


def parse_datagram(data: bytes) -> list[OscMessage]:
    """Every message in one datagram (a message, or a bundle of messages and bundles), in order.

    Raises:
        MalformedDatagram: When the datagram is not valid OSC or exceeds a bound of this module.
    """
    data = bytes(data)
    out: list[OscMessage] = []
    if data.startswith(_BUNDLE):
        _bundle(data, 0, len(data), 1, out)
    else:
        out.append(_message(data, 0, len(data)))
    return out


def _bundle(data: bytes, start: int, end: int, depth: int, out: list[OscMessage]) -> None:
    if depth > MAX_BUNDLE_DEPTH:
        raise MalformedDatagram("bundle nesting", f"bundles nested more than {MAX_BUNDLE_DEPTH} deep")
    i = start + len(_BUNDLE) + 8  # the time tag: every message is applied on arrival
    if i > end:
        raise MalformedDatagram("truncated", f"bundle at byte {start} ends inside its time tag")
    while i < end:
        if i + 4 > end:
            raise MalformedDatagram("truncated", f"bundle element size at byte {i} is cut off")
        (size,) = struct.unpack_from(">i", data, i)
        i += 4
        if size <= 0 or size % 4 or size > end - i:
            raise MalformedDatagram(
                "bundle element size",
                f"element size {size} at byte {i - 4}; expected a positive multiple of 4 of at most "
                f"{end - i} (the bytes left)",
            )
        if data.startswith(_BUNDLE, i, i + size):
            _bundle(data, i, i + size, depth + 1, out)
        else:
            if len(out) >= MAX_MESSAGES:
                raise MalformedDatagram("too many messages", f"more than {MAX_MESSAGES} in one datagram")
            out.append(_message(data, i, i + size))
        i += size  # size > 0: always forward


def _message(data: bytes, start: int, end: int) -> OscMessage:
    address, i = _string(data, start, end, "address")
    if not address.startswith("/"):
        raise MalformedDatagram("address", f"expected an address starting with '/', found {address[:40]!r}")
    if i >= end:  # OSC 1.0 allows a message without type tags; it has no arguments
        return OscMessage(address, ())
    tags, i = _string(data, i, end, "type tags")
    if not tags.startswith(","):
        raise MalformedDatagram("type tags", f"expected type tags starting with ',', found {tags[:40]!r}")
    tags = tags[1:]
    if len(tags) > MAX_ARGUMENTS:
        raise MalformedDatagram("too many arguments", f"{len(tags)} in one message; at most {MAX_ARGUMENTS}")
    values: list[Any] = []
    for tag in tags:
        if tag in _FIXED:
            size, fmt = _FIXED[tag]
            if i + size > end:
                raise MalformedDatagram("truncated", f"argument {tag!r} at byte {i} is cut off")
            (value,) = struct.unpack_from(fmt, data, i)
            i += size
        elif tag in _CONSTANTS:
            value = _CONSTANTS[tag]
        elif tag in "sS":
            value, i = _string(data, i, end, "string argument")
        elif tag == "b":
            if i + 4 > end:
                raise MalformedDatagram("truncated", f"blob size at byte {i} is cut off")
            (size,) = struct.unpack_from(">i", data, i)
            i += 4
            if size < 0 or size > end - i:
                raise MalformedDatagram(
                    "blob size", f"blob size {size} at byte {i - 4}; {end - i} bytes left"
                )
            value = data[i : i + size]
            i += size + (-size % 4)
            if i > end:
                raise MalformedDatagram("truncated", f"blob at byte {i - size} lacks its padding")
        elif tag == "m":
            if i + 4 > end:
                raise MalformedDatagram("truncated", f"argument 'm' at byte {i} is cut off")
            value = data[i : i + 4]
            i += 4
        else:
            raise MalformedDatagram("type tag", f"unsupported type tag {tag!r}")
        values.append(value)
    return OscMessage(address, tuple(values))


def _string(data: bytes, start: int, end: int, what: str) -> tuple[str, int]:
    """An OSC-string at ``start``: its text and the index after its padding."""
    nul = data.find(b"\x00", start, end)
    if nul < 0:
        raise MalformedDatagram("truncated", f"{what} at byte {start} has no terminating NUL")
    try:
        text = data[start:nul].decode("ascii")
    except UnicodeDecodeError:
        raise MalformedDatagram("not ASCII", f"{what} at byte {start} is not ASCII") from None
    after = nul + 1 + (-(nul + 1 - start) % 4)
    if after > end:
        raise MalformedDatagram("truncated", f"{what} at byte {start} lacks its padding")
    return text, after
