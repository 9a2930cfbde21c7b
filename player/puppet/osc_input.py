"""OSC over UDP: the first-class live transport (any OSC app, TouchOSC, a DAW, a script).

A non-blocking socket drained on every tick: no thread, and the newest value of an address wins within a tick.
Floats, doubles and integers are accepted; bundles are unpacked. python-osc parses the datagrams (imported only
here, from the ``puppet`` extra). Datagrams that do not parse are counted in :attr:`OscInput.malformed`.

Senders should send values as doubles (``'d'``) or timestamps as int64 nanoseconds: python-osc sends a Python
float as float32 (``4067.8496`` arrives as ``4067.8494``).
"""

from __future__ import annotations

import socket

from player.errors import InputError, NotSupportedError
from player.puppet.input_event import InputEvent

#: Largest UDP datagram read.
MAX_DATAGRAM = 65536


class OscInput:
    """Receives OSC messages on a UDP port.

    Args:
        port: UDP port to listen on (0 picks a free one; see :attr:`port`).
        host: Address to bind (127.0.0.1: this machine only; 0.0.0.0: the network too).

    Raises:
        InputError: When the port cannot be bound (in use, not allowed).
        NotSupportedError: When python-osc is not installed.
    """

    name = "osc"

    def __init__(self, port: int = 9000, host: str = "127.0.0.1") -> None:
        try:
            from pythonosc.osc_packet import OscPacket
        except ImportError:
            raise NotSupportedError(
                "OSC input needs python-osc: pip install 'servo-player[puppet]'"
            ) from None
        self._packet_type = OscPacket
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._socket.bind((host, port))
        except OSError as exc:
            self._socket.close()
            raise InputError(
                f"cannot listen on UDP {host}:{port}: {exc.strerror or exc}", field="inputs.osc"
            ) from None
        self._socket.setblocking(False)
        self.port: int = self._socket.getsockname()[1]
        self.host = host
        self.datagrams = 0
        self.malformed = 0
        self._closed = False

    def poll(self) -> list[InputEvent]:
        """Every message received since the last poll, in arrival order."""
        out: list[InputEvent] = []
        while True:
            try:
                data = self._socket.recv(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                return out
            except OSError:
                return out
            self.datagrams += 1
            try:
                packet = self._packet_type(data)
            except Exception:  # python-osc raises its own parse errors and struct/index errors
                self.malformed += 1
                continue
            for timed in packet.messages:
                message = timed.message
                out.append(InputEvent("osc:" + message.address, tuple(message.params)))

    def close(self) -> None:
        """Close the socket (idempotent)."""
        if not self._closed:
            self._closed = True
            self._socket.close()
