"""OSC over UDP: the first-class live transport (any OSC app, TouchOSC, a DAW, a script).

A reader thread receives and parses the datagrams (with :mod:`player.puppet.osc_datagram`'s bounds, never on
the control loop's thread: one hostile bundle froze python-osc's parser for good, issue 22) and queues the
messages; :meth:`OscInput.poll`, on the loop's thread, takes what arrived. The queue holds at most
:data:`MAX_EVENTS_PER_POLL` messages: in a flood the oldest are dropped (counted in :attr:`OscInput.dropped`),
so one tick never handles more than that many and the newest value of an address still wins. Floats, doubles
and integers are accepted; bundles are unpacked. Datagrams that do not parse are counted per kind in
:attr:`OscInput.malformed_kinds`, and each kind is warned about once (:class:`~player.errors.PlayerWarning`, from
``poll``, on the caller's thread).

Senders should send values as doubles (``'d'``) or timestamps as int64 nanoseconds: python-osc sends a Python
float as float32 (``4067.8496`` arrives as ``4067.8494``).
"""

from __future__ import annotations

import socket
import threading
import warnings
from collections import deque

from player.errors import InputError, PlayerWarning
from player.puppet.input_event import InputEvent
from player.puppet.osc_datagram import MalformedDatagram, parse_datagram

#: Largest UDP datagram read.
MAX_DATAGRAM = 65536
#: The most messages one poll (one tick) hands over; older ones are dropped in a flood. 256 per tick is
#: 25,600 messages/s at 100 Hz, far above what a performer's apps send.
MAX_EVENTS_PER_POLL = 256
#: How often the reader thread looks for a close request while no datagram arrives (s).
_CLOSE_CHECK_S = 0.05


class OscInput:
    """Receives OSC messages on a UDP port.

    Args:
        port: UDP port to listen on (0 picks a free one; see :attr:`port`).
        host: Address to bind (127.0.0.1: this machine only; 0.0.0.0: the network too).
        source: The file that asked for this input (the rig), named in errors.

    Raises:
        InputError: When the port cannot be bound (in use, not allowed, a host that is not an address).
    """

    name = "osc"

    def __init__(self, port: int = 9000, host: str = "127.0.0.1", *, source: str | None = None) -> None:
        if not host:
            raise InputError(
                "expected an address to listen on (127.0.0.1, or 0.0.0.0 for every interface), found ''",
                source=source,
                field="inputs.osc.host",
            )
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._socket.bind((host, port))
        except (OSError, OverflowError) as exc:
            self._socket.close()
            reason = getattr(exc, "strerror", None) or exc
            raise InputError(
                f"cannot listen on UDP {host}:{port}: {reason}", source=source, field="inputs.osc"
            ) from None
        self._socket.settimeout(_CLOSE_CHECK_S)
        self.port: int = self._socket.getsockname()[1]
        self.host = host
        #: Datagrams received, malformed ones included.
        self.datagrams = 0
        #: Per kind of fault (see :class:`~player.puppet.osc_datagram.MalformedDatagram`), datagrams refused.
        self.malformed_kinds: dict[str, int] = {}
        #: Messages dropped unhandled because more than :data:`MAX_EVENTS_PER_POLL` came between two polls.
        self.dropped = 0
        self._queue: deque[InputEvent] = deque()
        self._lock = threading.Lock()
        self._warned: set[str] = set()
        self._first_detail: dict[str, str] = {}
        self._closed = threading.Event()
        self._thread = threading.Thread(target=self._receive, name="osc-input", daemon=True)
        self._thread.start()

    @property
    def malformed(self) -> int:
        """Datagrams that were not valid OSC."""
        return sum(self.malformed_kinds.values())

    def poll(self) -> list[InputEvent]:
        """The messages received since the last poll (at most :data:`MAX_EVENTS_PER_POLL`), in arrival order."""
        with self._lock:
            out = list(self._queue)
            self._queue.clear()
            new = [kind for kind in self._first_detail if kind not in self._warned]
        for kind in new:
            self._warned.add(kind)
            warnings.warn(
                f"OSC on UDP {self.host}:{self.port}: a malformed datagram ({self._first_detail[kind]}); "
                f"further ones of this kind are counted, not shown",
                PlayerWarning,
                stacklevel=2,
            )
        return out

    def take(self, data: bytes) -> None:
        """Parse one datagram and queue its messages (the reader thread calls this; tests may too)."""
        try:
            messages = parse_datagram(data)
        except MalformedDatagram as exc:
            with self._lock:
                self.datagrams += 1
                self.malformed_kinds[exc.kind] = self.malformed_kinds.get(exc.kind, 0) + 1
                self._first_detail.setdefault(exc.kind, str(exc))
            return
        with self._lock:
            self.datagrams += 1
            queue = self._queue
            for message in messages:
                if len(queue) >= MAX_EVENTS_PER_POLL:
                    queue.popleft()
                    self.dropped += 1
                queue.append(InputEvent("osc:" + message.address, message.values))

    def _receive(self) -> None:
        sock = self._socket
        while not self._closed.is_set():
            try:
                data = sock.recv(MAX_DATAGRAM)
            except (TimeoutError, InterruptedError):
                continue
            except OSError:  # closed under us
                return
            self.take(data)

    def close(self) -> None:
        """Stop the reader thread and close the socket (idempotent)."""
        if not self._closed.is_set():
            self._closed.set()
            self._thread.join()
            self._socket.close()
