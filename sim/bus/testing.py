"""Run the bus emulator in a subprocess for tests: ``with start_emulator() as emu: ... emu.port ...``.

The emulator must live in another process: the Dynamixel SDK busy-waits for replies and would starve an emulator
thread of the GIL. The handle talks to it over its control channel (a UNIX socket, JSON lines; see
:mod:`sim.bus.control`) to change faults at run time and to inspect servo registers and joint positions.
"""

from __future__ import annotations

import contextlib
import json
import os
import select
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

#: How long to wait for the emulator to print its port (MuJoCo import and model compile included).
START_TIMEOUT_S = 60.0


class EmulatorError(RuntimeError):
    """The emulator subprocess failed to start, died, or refused a control request."""


class EmulatorHandle:
    """A running emulator subprocess.

    Attributes:
        port: The pty device path to open with the SDK (e.g. ``/dev/pts/3``).
        control_path: The control socket path.
        process: The subprocess.
    """

    def __init__(self, port: str, control_path: str, process: subprocess.Popen[bytes]) -> None:
        self.port = port
        self.control_path = control_path
        self.process = process
        self._socket: socket.socket | None = None
        self._buffer = b""

    def __iter__(self) -> Iterator[Any]:
        """Unpack as ``port, control = handle`` (the contract's tuple form)."""
        return iter((self.port, self))

    # ----------------------------------------------------------------------------------------- control
    def request(self, op: str, **fields: Any) -> dict[str, Any]:
        """Send one control request and return the answer.

        Raises:
            EmulatorError: When the emulator answers ``ok: false`` or the channel fails.
        """
        if self._socket is None:
            self._socket = _connect(self.control_path, self.process)
        message = json.dumps({"op": op, **fields}).encode() + b"\n"
        try:
            self._socket.sendall(message)
            while b"\n" not in self._buffer:
                chunk = self._socket.recv(65536)
                if not chunk:
                    raise EmulatorError("the emulator closed its control channel")
                self._buffer += chunk
        except OSError as exc:
            raise EmulatorError(f"control channel failed: {exc}") from exc
        line, _, self._buffer = self._buffer.partition(b"\n")
        answer = json.loads(line)
        if not answer.get("ok"):
            raise EmulatorError(str(answer.get("error")))
        result: dict[str, Any] = answer
        return result

    def set_faults(self, spec: str) -> None:
        """Change faults at run time (grammar in :mod:`sim.bus.faults`), e.g. ``"drop_next=1"``."""
        self.request("faults", spec=spec)

    def drop_next(self, count: int = 1) -> None:
        """Lose the next ``count`` status packets."""
        self.set_faults(f"drop_next={count}")

    def corrupt_next(self, count: int = 1) -> None:
        """Corrupt (bad CRC) the next ``count`` status packets."""
        self.set_faults(f"corrupt_next={count}")

    def remove_servo(self, *servo_ids: int) -> None:
        """Detach servos: they neither hear nor answer (replaces the detached set)."""
        self.set_faults("remove=" + ("+".join(str(i) for i in servo_ids) or "none"))

    def restore_servo(self, *servo_ids: int) -> None:
        """Re-attach servos."""
        self.set_faults("restore=" + "+".join(str(i) for i in servo_ids))

    def raise_hardware_error(self, servo_id: int, bits: str = "overload") -> None:
        """Latch hardware error bits on a servo, e.g. ``"overload"`` or ``"overheating+input_voltage"``."""
        self.set_faults(f"hw_error={servo_id}:{bits}")

    def registers(self, servo_id: int) -> dict[str, int]:
        """Every control-table item of the servo by name (e.g. ``torque_enable``, ``bus_watchdog``)."""
        return dict(self.request("registers", id=servo_id)["registers"])

    def register(self, servo_id: int, name: str) -> int:
        """One item's raw register value, e.g. ``register(1, "goal_position")``."""
        return self.registers(servo_id)[name]

    def servo_state(self, servo_id: int) -> dict[str, Any]:
        """Registers plus ``watchdog_tripped``, ``hardware_error`` and ``detached``."""
        return self.request("registers", id=servo_id)

    def joint_positions(self) -> dict[str, float]:
        """Simulated joint positions (rad) by joint name."""
        answer = self.request("joints")
        return dict(zip(answer["names"], answer["positions"], strict=True))

    def stats(self) -> dict[str, int]:
        """Server counters: packets, replies, bytes, dropped, corrupted, late replies."""
        return dict(self.request("stats")["stats"])

    # ----------------------------------------------------------------------------------------- lifecycle
    def stop(self, timeout: float = 10.0) -> int:
        """Stop the emulator (SIGTERM, then SIGKILL after ``timeout``); return its exit code."""
        if self._socket is not None:
            self._socket.close()
            self._socket = None
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        return int(self.process.returncode)


def _connect(path: str, process: subprocess.Popen[bytes]) -> socket.socket:
    deadline = time.monotonic() + 10.0
    while True:
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            sock.connect(path)
            return sock
        except OSError as exc:
            sock.close()
            if process.poll() is not None or time.monotonic() > deadline:
                raise EmulatorError(f"cannot reach the emulator's control socket {path}: {exc}") from exc
            time.sleep(0.01)


@contextlib.contextmanager
def start_emulator(
    robot_path: str | os.PathLike[str] | None = None,
    baud: int = 1_000_000,
    faults: str | None = None,
    hand: str | os.PathLike[str] | None = None,
) -> Iterator[EmulatorHandle]:
    """Run the emulator (``python -m sim.bus``, not the player's CLI) in a subprocess for the ``with`` block.

    Args:
        robot_path: Robot description (default: the shipped sim arm).
        baud: Emulated baud rate (bit/s).
        faults: Initial fault spec (see :mod:`sim.bus.faults`).
        hand: Animation for the scripted hand (see :mod:`sim.bus.hand`).

    Yields:
        The handle: ``.port`` for the SDK, control methods, state queries. Stopped cleanly on exit.

    Raises:
        EmulatorError: When the emulator does not start (its stderr is in the message).
    """
    with tempfile.TemporaryDirectory(prefix="emu-") as tmp:
        control = str(Path(tmp) / "control.sock")
        stderr_path = Path(tmp) / "stderr.txt"
        command = [sys.executable, "-m", "sim.bus", "--baud", str(baud), "--control", control]
        if robot_path is not None:
            command += ["--robot", str(robot_path)]
        if faults:
            command += ["--faults", faults]
        if hand is not None:
            command += ["--hand", str(hand)]
        with open(stderr_path, "wb") as stderr:
            process = subprocess.Popen(
                command, stdout=subprocess.PIPE, stderr=stderr, stdin=subprocess.DEVNULL
            )
        handle = None
        try:
            port = _read_port(process, stderr_path)
            handle = EmulatorHandle(port, control, process)
            handle.request("ping")
            yield handle
        finally:
            if handle is not None:
                handle.stop()
            elif process.poll() is None:
                process.kill()
                process.wait()
            if process.stdout is not None:
                process.stdout.close()


def _read_port(process: subprocess.Popen[bytes], stderr_path: Path) -> str:
    assert process.stdout is not None
    deadline = time.monotonic() + START_TIMEOUT_S
    line = b""
    while not line.endswith(b"\n"):
        remaining = deadline - time.monotonic()
        ready, _, _ = select.select([process.stdout], [], [], max(0.0, remaining))
        chunk = os.read(process.stdout.fileno(), 1) if ready else b""
        if not chunk:
            if process.poll() is None and remaining > 0 and ready == []:
                continue
            process.kill()
            process.wait()
            raise EmulatorError(
                f"the emulator did not start (exit {process.returncode}): "
                f"{stderr_path.read_text(errors='replace').strip()}"
            )
        line += chunk
    text = line.decode().strip()
    if not text.startswith("port: "):
        raise EmulatorError(f"unexpected first line from the emulator: {text!r}")
    return text[len("port: ") :]
