"""One Protocol 2.0 bus through dynamixel-sdk: open, ping, acknowledged register access, the guarded SDK path.

The one place SDK calls happen (the sync transfers of :mod:`~player.backends.dynamixel.sync` go through
:meth:`ServoBus.sdk_call` too), so that its result codes, status tuples and exceptions never reach callers (they
get :class:`~player.errors.CommunicationError` with the servo named). SDK pitfalls handled here (reproduced with
dynamixel-sdk 4.1.0):

- a status packet shorter than asked for (an error reply carries no data) makes the SDK raise IndexError:
  every call is guarded, lengths are checked, and ``port.is_using`` is reset so the next call is not
  answered with COMM_PORT_BUSY;
- ``getData`` returns unsigned ints: values are decoded by :class:`~player.backends.dynamixel.control_table.Register`
  (two's complement where the register is signed);
- a missing servo costs the whole timeout, which :class:`~player.backends.dynamixel.port.BusPort` keeps short.

Configuration uses acknowledged writes (each returns a status packet, so a refused or lost write is known);
the per-tick goal stream uses an unacknowledged Sync Write (one packet, no replies to wait for).
"""

from __future__ import annotations

import contextlib
import termios
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any, NamedTuple

import serial
from dynamixel_sdk import (
    COMM_RX_TIMEOUT,
    COMM_SUCCESS,
    INST_PING,
    PKT_ERROR,
    PKT_ID,
    PKT_INSTRUCTION,
    PKT_LENGTH_L,
    PKT_PARAMETER0,
    PacketHandler,
)

from player.backends.dynamixel.control_table import (
    STATUS_ALERT_BIT,
    Register,
    describe_status_error,
    encode_unsigned,
)
from player.backends.dynamixel.port import BusPort
from player.backends.dynamixel.sdk_results import REPLY_CORRUPT, describe_result
from player.backends.dynamixel.sync import SyncReader, SyncReadFailure, SyncWriter
from player.errors import CommunicationError, OptionError

#: What the port itself can raise: pyserial's errors, OS errors, and termios.error (not an OSError) from
#: pyserial's tcflush once the device is gone (an adapter unplugged mid-run, a pty whose other side closed).
PORT_ERRORS = (serial.SerialException, OSError, termios.error)

#: The names other modules import from here (the sync transfers and result texts live beside it).
__all__ = [
    "LATE_REPLY_WAIT_MS",
    "PORT_ERRORS",
    "REPLY_CORRUPT",
    "Ping",
    "ServoBus",
    "SyncReadFailure",
    "SyncReader",
    "SyncWriter",
    "describe_result",
]

#: How long an unacknowledged write waits for a status packet it did not ask for, beyond the wire time of the
#: request and of the reply at the bus's baud rate: the longest Return Delay Time (508 us; the factory value is
#: 500 us) plus a margin for the host waking up. At 57600 baud (the factory rate) the wire time alone is 4.2 ms.
UNACKNOWLEDGED_SETTLE_MS = 2.0
#: Bytes on the wire of a write (12 + its data) and of its status reply (11).
_WRITE_AND_STATUS_BYTES = 12 + 11
#: After an acknowledged request timed out, listen this much longer for its reply: a servo that answers late is not
#: a missing one, and its late reply must not be taken for the answer to the next request.
LATE_REPLY_WAIT_MS = 100.0
#: While armed watchdogs are being fed, the wait for a late reply ends this many keep-alive periods after the
#: last broadcast: a 100 ms wait after a lost reply is 100 ms in which no servo hears a packet, as long as the
#: default watchdog period, so every servo already armed tripped (issue 22.4: play with the emulator dropping 5% of
#: replies stopped with "bus watchdog expired"). Two quarter-periods leave half the watchdog period for the keep-alive.
LATE_REPLY_FEED_PERIODS = 2.0
#: A late reply widens the port's latency allowance to cover it, up to this (ms): a host or an emulator descheduled
#: on a loaded machine, an adapter latency timer above 1 ms.
MAX_LATENCY_MS = 50.0


class Ping(NamedTuple):
    """A servo's answer to Ping.

    Attributes:
        model_number: Model Number register value.
        firmware: Firmware version.
    """

    model_number: int
    firmware: int


class ServoBus:
    """A Dynamixel Protocol 2.0 bus on one serial port (plain class: it has a lifecycle).

    Args:
        port: Serial device path.
        baud: Baud rate (bit/s); the SDK accepts up to 4 Mbps.
        names: Joint name per servo ID, for messages.
        latency_ms: See :class:`~player.backends.dynamixel.port.BusPort`.
    """

    def __init__(
        self, port: str, baud: int, *, names: Mapping[int, str] | None = None, latency_ms: float | None = None
    ) -> None:
        self.port_name = port
        self.baud = baud
        self.names = dict(names or {})
        self.port = BusPort(port, latency_ms)
        self.packet_handler: Any = PacketHandler(2.0)
        #: IDs whose status packets carried the Alert bit since the caller last cleared this set.
        self.alerts: set[int] = set()
        #: Why the last :meth:`ping` that failed got no answer, e.g. ``no reply (timeout)`` or ``corrupt reply``.
        self.last_ping_failure = ""
        #: When the last request's reply came after the allowance: how long after the request (ms), and the
        #: allowance it missed (ms). None when it came in time (or not at all).
        self.late_reply_ms: float | None = None
        self.reply_allowance_ms = 0.0
        #: Every late reply so far: (servo ID, ms after the request, allowance ms), for the caller to report.
        self.late_replies: list[tuple[int, float, float]] = []
        #: Replies that came after their request's timeout, counted for the whole session: those a single read
        #: waited for (:attr:`late_replies`) and those a sync read found in the way of its own (a servo answering
        #: late, not a lost reply).
        self.late_reply_count = 0
        #: See :meth:`keep_watchdogs_fed`.
        self._feed: Callable[[], None] | None = None
        self._feed_after_ms = 0.0
        self._feeding = False
        #: Broadcast packets sent by :meth:`keep_watchdogs_fed`'s action so far.
        self.keep_alives = 0
        if self.port.getCFlagBaud(baud) <= 0:
            raise OptionError(
                f"baud {baud} is not supported by dynamixel-sdk (it accepts 9600 ... 4000000; 4.5 Mbps is not)",
                field="baud",
            )

    def describe(self, servo_id: int) -> str:
        """``servo 3 (elbow)``, or ``servo 3`` when the ID drives no known joint."""
        name = self.names.get(servo_id)
        return f"servo {servo_id} ({name})" if name else f"servo {servo_id}"

    @property
    def is_open(self) -> bool:
        """Whether the serial port is open."""
        return bool(self.port.is_open)

    def open(self) -> None:
        """Open the port at the configured baud.

        Raises:
            CommunicationError: When the device cannot be opened (missing, no permission).
        """
        try:
            self.port.setBaudRate(self.baud)
        except (serial.SerialException, OSError) as exc:
            cause = exc.__context__ if isinstance(exc.__context__, OSError) else exc
            reason = cause.strerror if isinstance(cause, OSError) and cause.strerror else str(exc)
            hint = ""
            if isinstance(cause, PermissionError) or "ermission" in str(exc):
                hint = (
                    " (add yourself to the dialout group: sudo usermod -aG dialout $USER, then log in again)"
                )
            elif isinstance(cause, FileNotFoundError) or "No such file" in str(exc):
                hint = " (is the adapter plugged in? `ls /dev/ttyUSB* /dev/serial/by-id/` lists serial ports)"
            raise CommunicationError(f"cannot open {self.port_name}: {reason}{hint}") from None

    def close(self) -> None:
        """Close the port (safe to call more than once)."""
        if self.port.is_open:
            try:
                self.port.closePort()
            except PORT_ERRORS:
                self.port.is_open = False
        self.port.is_using = False

    def set_baud(self, baud: int) -> bool:
        """Reopen the port at another baud; False when the SDK does not support it."""
        if self.port.getCFlagBaud(baud) <= 0:
            return False
        self.baud = baud
        self.open()
        return True

    # -- bus watchdogs during unicast sequences ----------------------------------------------------------

    def keep_watchdogs_fed(self, period_s: float, action: Callable[[], None] | None) -> None:
        """Before every unicast request, run ``action`` (a broadcast packet) if none went out for ``period_s``.

        A servo's Bus Watchdog is fed only by packets it hears as addressed to it: its own ID or broadcast (the
        e-manual does not say that packets to other IDs feed it; the emulator assumes they do not). A sequence of
        acknowledged requests to the other servos -- configuring 20 servos one by one, switching them to
        compliant mode for teaching -- is silence for a servo already armed: 5 exchanges of 2 ms per servo
        starve the first one of a 100 ms watchdog by the tenth. A broadcast every ``period_s`` (a fraction of the
        watchdog period) reaches every servo at once. ``action=None`` stops it (closing, diagnosing a dead bus).
        """
        self._feed = action
        self._feed_after_ms = period_s * 1000.0

    @contextlib.contextmanager
    def watchdogs_not_fed(self) -> Iterator[None]:
        """No keep-alive broadcasts inside the block (e.g. while pinging servos that stopped answering)."""
        feed, self._feed = self._feed, None
        try:
            yield
        finally:
            self._feed = feed

    def _feed_watchdogs(self) -> None:
        """Run the keep-alive action when the last broadcast packet is older than the keep-alive period."""
        if self._feed is None or self._feeding:
            return
        port = self.port
        if port.last_broadcast_ms and port.getCurrentTime() - port.last_broadcast_ms < self._feed_after_ms:
            return
        self._feeding = True
        try:
            self._feed()
            self.keep_alives += 1
        finally:
            self._feeding = False

    # -- the one guarded path into the SDK ---------------------------------------------------------------

    def sdk_call(self, call: Callable[..., Any], *args: Any) -> Any:
        """Call the SDK; a short reply (IndexError) becomes None, an OS error a CommunicationError."""
        try:
            return call(*args)
        except IndexError:  # a short status packet (reference §2.6.3)
            return None
        except PORT_ERRORS as exc:
            raise CommunicationError(
                f"{self.port_name} failed: {_port_reason(exc)} (adapter unplugged or bus powered off?)"
            ) from None
        finally:
            self.port.is_using = False

    def _note_error(self, servo_id: int, error: int) -> None:
        if error & STATUS_ALERT_BIT:
            self.alerts.add(servo_id)

    # -- acknowledged single-servo access ----------------------------------------------------------------

    def ping(self, servo_id: int, attempts: int = 2, late_wait_ms: float = LATE_REPLY_WAIT_MS) -> Ping | None:
        """Ping one servo; None when no valid reply came back after ``attempts`` tries (why: ``last_ping_failure``).

        After the first try timed out, the port is watched ``late_wait_ms`` longer (0: not at all; a scan of many
        absent IDs cannot afford it): a reply arriving then is the answer, noted in :attr:`late_reply_ms` (see
        :meth:`_late_reply`).
        """
        self.last_ping_failure = "no reply"
        self.late_reply_ms = None
        for attempt in range(attempts):
            self._feed_watchdogs()
            packet = [0] * 10
            packet[PKT_ID] = servo_id
            packet[PKT_LENGTH_L] = 3
            packet[PKT_INSTRUCTION] = INST_PING
            reply = self.sdk_call(self.packet_handler.txRxPacket, self.port, packet)
            if reply is None:
                self.last_ping_failure = "short reply"
                continue
            if reply[1] == COMM_RX_TIMEOUT and attempt == 0 and late_wait_ms > 0:
                reply = self._late_reply(servo_id, None, late_wait_ms) or reply
            rx, result, error = reply
            self.last_ping_failure = describe_result(result) if result != COMM_SUCCESS else "malformed reply"
            # Reply params after the error byte: model number L, H, firmware version (EM protocol2 Ping).
            if result == COMM_SUCCESS and len(rx) >= PKT_PARAMETER0 + 4 + 2 and rx[PKT_ID] == servo_id:
                self._note_error(servo_id, error)
                p = PKT_PARAMETER0
                return Ping(rx[p + 1] | rx[p + 2] << 8, rx[p + 3])
        return None

    def _late_wait_ms(self, wait_ms: float) -> float:
        """How long to wait for a late reply: ``wait_ms``, shortened while watchdogs are fed.

        Armed watchdogs must get their keep-alive in time (see :data:`LATE_REPLY_FEED_PERIODS`); the next
        request then sends the keep-alive first.
        """
        port = self.port
        if self._feed is None or not port.last_broadcast_ms:
            return wait_ms
        silent_ms = port.getCurrentTime() - port.last_broadcast_ms
        return min(wait_ms, LATE_REPLY_FEED_PERIODS * self._feed_after_ms - silent_ms)

    def _late_reply(self, servo_id: int, length: int | None, wait_ms: float = LATE_REPLY_WAIT_MS) -> Any:
        """After a timed-out request to ``servo_id``: wait ``wait_ms`` more for its status packet.

        A reply that comes then is the answer to that request (taken here, it cannot pass for the answer to the
        next one): returned as the SDK call would have (``(packet, result, error)``, or ``(data, result, error)``
        for a read of ``length`` bytes), noted in :attr:`late_replies`, and the port's latency allowance grows to
        cover it (up to :data:`MAX_LATENCY_MS`). None when nothing came.
        """
        port = self.port
        wait_ms = self._late_wait_ms(wait_ms)
        if wait_ms <= 0.0:
            return None
        sent_ms, allowance_ms = port.request_sent_ms, port.allowance_ms
        port.setPacketTimeoutMillis(wait_ms)
        if length is not None:
            reply = self.sdk_call(self.packet_handler.readRx, port, servo_id, length)
            ok = reply is not None and reply[1] == COMM_SUCCESS
        else:
            reply = None
            while True:
                got = self.sdk_call(self.packet_handler.rxPacket, port, False)
                if got is None or got[1] != COMM_SUCCESS:
                    break
                if got[0][PKT_ID] == servo_id:
                    reply = (got[0], got[1], got[0][PKT_ERROR])
                    break
            ok = reply is not None
        if not ok:
            return None
        late = port.getCurrentTime() - sent_ms
        self.late_reply_ms, self.reply_allowance_ms = late, allowance_ms
        self.late_replies.append((servo_id, late, allowance_ms))
        self.late_reply_count += 1
        # allowance = wire + 2 x latency + slack: make it cover this reply, with the same again as margin
        port.latency_ms = min(MAX_LATENCY_MS, max(port.latency_ms, late))
        return reply

    def read(self, servo_id: int, register: Register, attempts: int = 3) -> int:
        """Read one register of one servo (acknowledged), decoded per the register's signedness.

        Raises:
            CommunicationError: No valid reply after ``attempts`` tries, or the servo answered with an error.
        """
        reason = "no reply"
        for _ in range(attempts):
            self._feed_watchdogs()
            reply = self.sdk_call(
                self.packet_handler.readTxRx, self.port, servo_id, register.address, register.size
            )
            if reply is None:
                reason = "short reply"
                continue
            if reply[1] == COMM_RX_TIMEOUT:
                reply = self._late_reply(servo_id, register.size) or reply
            data, result, error = reply
            if result != COMM_SUCCESS:
                reason = describe_result(result)
                continue
            self._note_error(servo_id, error)
            if error & 0x7F:
                raise CommunicationError(
                    f"{self.describe(servo_id)} refused to read {register.name}: {describe_status_error(error)}"
                )
            if len(data) < register.size:
                reason = "short reply"
                continue
            return register.decode(data)
        raise CommunicationError(f"could not read {register.name} from {self.describe(servo_id)}: {reason}")

    def write(self, servo_id: int, register: Register, value: int, attempts: int = 3) -> None:
        """Write one register of one servo and wait for its status packet (acknowledged write).

        Raises:
            CommunicationError: No status after ``attempts`` tries, or the servo refused (e.g. Access Error).
        """
        data = encode_unsigned(value, register.size)
        self._acknowledged(
            servo_id,
            self.packet_handler.writeTxRx,
            (register.address, register.size, data),
            f"{register.name} = {value}",
            f"write {register.name} = {value} to",
            attempts,
            late_replies=True,
            note_alert=True,
        )

    def reboot(self, servo_id: int, attempts: int = 3) -> None:
        """Send the Reboot instruction (0x08) to one servo: it answers, then restarts with its RAM at defaults.

        A reboot is what clears a latched Hardware Error Status short of a power cycle (Protocol 2.0, Reboot).
        The servo takes a moment to boot; :meth:`ping` it until it answers.

        Raises:
            CommunicationError: No status after ``attempts`` tries.
        """
        self._acknowledged(servo_id, self.packet_handler.reboot, (), "Reboot", "reboot", attempts)

    def _acknowledged(
        self,
        servo_id: int,
        call: Callable[..., Any],
        args: tuple[Any, ...],
        asked: str,
        failed: str,
        attempts: int,
        *,
        late_replies: bool = False,
        note_alert: bool = False,
    ) -> None:
        """One acknowledged instruction (``call(port, id, *args)``), retried until its status packet comes.

        Args:
            servo_id: The servo.
            call: The SDK's packet-handler method.
            args: Its arguments after the port and the ID.
            asked: What was asked, for a refusal (``Goal Position = 2048``).
            failed: The verb phrase before the servo, for no reply (``write Goal Position = 2048 to``).
            attempts: Tries before giving up.
            late_replies: Wait a little longer for a status that missed its timeout (see :meth:`_late_reply`).
            note_alert: Note the status's hardware-error alert bit (not for a Reboot, which clears it).

        Raises:
            CommunicationError: No status after ``attempts`` tries, or the servo refused.
        """
        reason = "no reply"
        for _ in range(attempts):
            self._feed_watchdogs()
            reply = self.sdk_call(call, self.port, servo_id, *args)
            if reply is None:
                reason = "short reply"
                continue
            if late_replies and reply[0] == COMM_RX_TIMEOUT:
                late = self._late_reply(servo_id, None)
                reply = (late[1], late[2]) if late is not None else reply
            result, error = reply
            if result != COMM_SUCCESS:
                reason = describe_result(result)
                continue
            if note_alert:
                self._note_error(servo_id, error)
            if error & 0x7F:
                raise CommunicationError(
                    f"{self.describe(servo_id)} refused {asked}: {describe_status_error(error)}"
                )
            return
        raise CommunicationError(f"could not {failed} {self.describe(servo_id)}: {reason}")

    def write_unacknowledged(self, servo_id: int, register: Register, value: int) -> None:
        """Write one register without waiting for a status packet (for items that decide whether one comes).

        Raises:
            CommunicationError: When the packet could not be written to the port.
        """
        data = encode_unsigned(value, register.size)
        self._feed_watchdogs()
        result = self.sdk_call(
            self.packet_handler.writeTxOnly, self.port, servo_id, register.address, register.size, data
        )
        if result != COMM_SUCCESS:
            raise CommunicationError(f"could not send {register.name} = {value} to {self.describe(servo_id)}")
        # The servo may answer after all (Status Return Level 2), up to the longest Return Delay Time (508 us)
        # plus wire and adapter latency later: let that reply arrive and drop it, or the next request would
        # take it for its own answer (a read would then return another register's value).
        wire_ms = (_WRITE_AND_STATUS_BYTES + register.size) * self.port.tx_time_per_byte
        time.sleep((wire_ms + UNACKNOWLEDGED_SETTLE_MS + 2.0 * self.port.latency_ms) / 1000.0)
        self.sdk_call(self.port.clearPort)

    # -- sync transfers -----------------------------------------------------------------------------------

    def sync_writer(self, register: Register, ids: Sequence[int]) -> SyncWriter:
        """A Sync Write of ``register`` to ``ids`` (unacknowledged)."""
        return SyncWriter(self, register, ids)

    def sync_reader(
        self, register: Register, ids: Sequence[int], *, fast: bool, return_delay_us: int = 0
    ) -> SyncReader:
        """A Sync Read (or Fast Sync Read) of ``register`` from ``ids``."""
        return SyncReader(self, register, ids, fast=fast, return_delay_us=return_delay_us)


def _port_reason(exc: BaseException) -> str:
    """``Input/output error`` from an OSError or a termios.error ``(errno, text)``, else the exception text."""
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror
    if isinstance(exc, termios.error) and len(exc.args) == 2:
        return str(exc.args[1])
    return str(exc)
