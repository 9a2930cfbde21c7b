"""The emulator's control channel: a UNIX stream socket speaking JSON lines, for tests.

``player emulate --control PATH`` listens on ``PATH``. Each request is one JSON object on one line; each answer is
one JSON object on one line with ``"ok": true`` (plus results) or ``"ok": false, "error": "..."``. Requests:

- ``{"op": "faults", "spec": "drop_next=1,latency_ms=2"}``: change faults at run time (grammar in
  :mod:`sim.bus.faults`; keys given change that setting, others keep theirs).
- ``{"op": "registers", "id": 3}``: every control-table item of servo 3 by name, plus ``watchdog_tripped``,
  ``hardware_error``, ``detached``. (Reading does not feed the servo's watchdog.)
- ``{"op": "joints"}``: ``names`` and simulated ``positions`` (rad) in robot joint order.
- ``{"op": "stats"}``: server counters (packets, replies, bytes, dropped, corrupted, late replies).
- ``{"op": "ping"}``: ``{"ok": true}``.

The serve loop is single-threaded, so a request is answered between bus packets and sees a consistent state.
"""

from __future__ import annotations

import json
import os
import socket
from dataclasses import asdict
from typing import Any

from player.errors import InputError
from sim.bus.faults import parse_fault_spec
from sim.bus.pty_server import PtyServer


class ControlServer:
    """Serves control requests for a :class:`PtyServer` from its own loop.

    Args:
        path: Socket path to listen on (replaced if it exists).
        server: The bus server to control and inspect.

    Raises:
        InputError: When ``path`` cannot be listened on (a missing folder, a folder, no permission).
    """

    def __init__(self, path: str, server: PtyServer) -> None:
        self.path = path
        self.server = server
        self._listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            if os.path.lexists(path) and not os.path.isdir(path):
                os.unlink(path)
            self._listener.bind(path)
            self._listener.listen(4)
        except OSError as exc:
            self._listener.close()
            raise InputError(f"cannot listen on {path}: {exc.strerror or exc}", source="--control") from None
        self._listener.setblocking(False)
        self._clients: dict[int, tuple[socket.socket, bytearray]] = {}
        server.add_reader(self._listener.fileno(), self._accept)

    def close(self) -> None:
        """Stop listening and remove the socket file."""
        for client, _ in list(self._clients.values()):
            self.server.remove_reader(client.fileno())
            client.close()
        self._clients.clear()
        self.server.remove_reader(self._listener.fileno())
        self._listener.close()
        try:
            os.unlink(self.path)
        except OSError:
            pass

    def _accept(self) -> None:
        try:
            client, _ = self._listener.accept()
        except BlockingIOError:
            return
        client.setblocking(True)
        fd = client.fileno()
        self._clients[fd] = (client, bytearray())
        self.server.add_reader(fd, lambda: self._read(fd))

    def _read(self, fd: int) -> None:
        client, buffer = self._clients[fd]
        try:
            data = client.recv(65536)
        except OSError:
            data = b""
        if not data:
            self.server.remove_reader(fd)
            del self._clients[fd]
            client.close()
            return
        buffer += data
        while b"\n" in buffer:
            line, _, rest = bytes(buffer).partition(b"\n")
            buffer[:] = rest
            try:
                answer = self._answer(json.loads(line))
            except (ValueError, KeyError, TypeError, InputError) as exc:
                answer = {"ok": False, "error": str(exc)}
            try:
                client.sendall(json.dumps(answer).encode() + b"\n")
            except OSError:
                return

    def _answer(self, request: dict[str, Any]) -> dict[str, Any]:
        op = request["op"]
        server = self.server
        if op == "ping":
            return {"ok": True}
        if op == "faults":
            server.faults.apply(parse_fault_spec(str(request["spec"]), source="control faults"))
            return {"ok": True}
        if op == "registers":
            servo_id = int(request["id"])
            for servo in server.bus.servos:
                if servo.id == servo_id:
                    return {
                        "ok": True,
                        "registers": servo.registers(),
                        "watchdog_tripped": servo.watchdog_tripped,
                        "hardware_error": servo.hardware_error,
                        "detached": servo_id in server.bus.detached,
                    }
            return {"ok": False, "error": f"no servo with ID {servo_id}"}
        if op == "joints":
            return {
                "ok": True,
                "names": list(server.arm.robot.joint_names),
                "positions": list(server.arm.joint_positions()),
            }
        if op == "stats":
            stats = asdict(server.stats)
            stats.update(dropped=server.faults.dropped, corrupted=server.faults.corrupted)
            return {"ok": True, "stats": stats}
        return {
            "ok": False,
            "error": f"unknown op {op!r}; expected one of: ping, faults, registers, joints, stats",
        }
