"""Sync transfers: one Sync Write of goals, one Sync Read or Fast Sync Read of every servo, per call.

The SDK's group reads drop each servo's error byte (the Alert bit): :class:`SyncReader` sends the request with
``GroupSyncRead`` but collects the replies with the packet handler's ``rxPacket`` and parses the blocks itself, so
it sees every error byte and survives a short fast reply. Every SDK call goes through the bus's one guarded path
(:class:`~player.backends.dynamixel.bus.ServoBus`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from dynamixel_sdk import (
    BROADCAST_ID,
    COMM_PORT_BUSY,
    COMM_RX_TIMEOUT,
    COMM_SUCCESS,
    COMM_TX_FAIL,
    PKT_ERROR,
    PKT_ID,
    PKT_LENGTH_L,
    PKT_PARAMETER0,
    GroupSyncRead,
    GroupSyncWrite,
)

from player.backends.dynamixel.control_table import (
    STATUS_ALERT_BIT,
    Register,
    describe_status_error,
    encode_unsigned,
)
from player.backends.dynamixel.sdk_results import describe_result
from player.errors import CommunicationError

if TYPE_CHECKING:
    from player.backends.dynamixel.bus import ServoBus


class SyncReadFailure(CommunicationError):
    """One sync read did not bring back every servo's data (a transient failure the backend may retry).

    Attributes:
        missing: IDs whose reply was absent, corrupt or short.
        reason: The first failure, e.g. ``no reply (timeout)``.
    """

    def __init__(self, missing: tuple[int, ...], reason: str, describe: Callable[[int], str]) -> None:
        self.missing = missing
        self.reason = reason
        super().__init__(f"sync read failed ({reason}) for {', '.join(describe(i) for i in missing)}")


class SyncWriter:
    """One Sync Write packet per call: the same register of several servos, no status replies."""

    def __init__(self, bus: ServoBus, register: Register, ids: Sequence[int]) -> None:
        self.bus = bus
        self.register = register
        self.ids = tuple(ids)
        self._group = GroupSyncWrite(bus.port, bus.packet_handler, register.address, register.size)
        for servo_id in self.ids:
            self._group.addParam(servo_id, encode_unsigned(0, register.size))

    def send(self, values: Sequence[int]) -> None:
        """Send one value per ID (in ``ids`` order).

        Raises:
            CommunicationError: When the packet could not be written to the port.
        """
        size = self.register.size
        for servo_id, value in zip(self.ids, values, strict=True):
            self._group.changeParam(servo_id, encode_unsigned(value, size))
        result = self.bus.sdk_call(self._group.txPacket)
        if result == COMM_PORT_BUSY:  # only after a foreign unpaired Tx; sdk_call has reset the flag
            result = self.bus.sdk_call(self._group.txPacket)
        if result != COMM_SUCCESS:
            raise CommunicationError(
                f"sync write of {self.register.name} failed: {describe_result(result if result is not None else COMM_TX_FAIL)}"
            )


class SyncReader:
    """One Sync Read or Fast Sync Read per call, replies parsed here so every error byte is seen.

    Args:
        bus: The bus.
        register: What to read (e.g. the 8-byte present velocity + position block).
        ids: Servos, in reply order.
        fast: Fast Sync Read (one chained reply packet) instead of one status packet per servo.
        return_delay_us: The servos' Return Delay Time, added to the reply timeout once per status packet.
    """

    def __init__(
        self, bus: ServoBus, register: Register, ids: Sequence[int], *, fast: bool, return_delay_us: int = 0
    ) -> None:
        self.bus = bus
        self.register = register
        self.ids = tuple(ids)
        self.fast = fast
        self._group = GroupSyncRead(bus.port, bus.packet_handler, register.address, register.size)
        for servo_id in self.ids:
            self._group.addParam(servo_id)
        replies = 1 if fast else len(self.ids)
        self._extra_ms = replies * return_delay_us / 1000.0
        # The SDK sizes every sync read timeout as (11 + size) * N; the fast reply is 8 + N * (size + 4).
        self._reply_bytes = 8 + len(self.ids) * (register.size + 4) if fast else None

    def read(self) -> list[list[int]]:
        """Data bytes per servo (in ``ids`` order).

        Raises:
            SyncReadFailure: When any servo's data is missing, corrupt or short (nothing is returned then).
        """
        bus = self.bus
        tx = self._group.fastSyncReadTxPacket if self.fast else self._group.txPacket
        port = bus.port
        port.extra_timeout_ms = self._extra_ms
        port.expected_reply_bytes = self._reply_bytes
        try:
            result = bus.sdk_call(tx)
        finally:
            port.extra_timeout_ms = 0.0
            port.expected_reply_bytes = None
        if result != COMM_SUCCESS:
            reason = describe_result(result if result is not None else COMM_TX_FAIL)
            raise SyncReadFailure(self.ids, reason, bus.describe)
        return self._receive_fast() if self.fast else self._receive()

    def _receive(self) -> list[list[int]]:
        """Collect one status packet per servo, in any order, skipping packets of the wrong shape.

        A late reply to an earlier request (the host or the bus stalled past a timeout) can arrive after the
        SDK's ``clearPort``; the SDK would take it for the answer. Here a packet counts only if its ID is one
        we wait for and it carries exactly ``size`` data bytes (Length = size + 4, reference §1.3). Replies
        whose data contain FF FF FD arrive byte-stuffed; the SDK removes the stuffing.
        """
        bus, size = self.bus, self.register.size
        expected = size + 4  # Length field of a status packet carrying `size` data bytes
        found: dict[int, list[int]] = {}
        wanted = set(self.ids)
        reason = ""
        while len(found) < len(wanted):
            reply = bus.sdk_call(bus.packet_handler.rxPacket, bus.port, False)
            if reply is None:
                reason = "short reply"
                continue
            packet, result = reply
            if result != COMM_SUCCESS:
                reason = describe_result(result)
                break
            servo_id, error = packet[PKT_ID], packet[PKT_ERROR]
            if servo_id not in wanted:
                bus.late_reply_count += 1  # a reply to an earlier request, after its timeout
                continue
            if error & STATUS_ALERT_BIT:
                bus.alerts.add(servo_id)
            # The Length field, not len(packet): the SDK's removeStuffing shortens the packet in place but
            # leaves the list's trailing bytes behind (a reply whose data held FF FF FD is one byte "longer").
            if error & 0x7F or packet[PKT_LENGTH_L] | packet[PKT_LENGTH_L + 1] << 8 != expected:
                reason = reason or f"{bus.describe(servo_id)}: {describe_status_error(error)} or wrong length"
                continue
            found[servo_id] = packet[PKT_PARAMETER0 + 1 : PKT_PARAMETER0 + 1 + size]
        if len(found) < len(wanted):
            missing = tuple(i for i in self.ids if i not in found)
            raise SyncReadFailure(missing, reason or "no reply (timeout)", bus.describe)
        return [found[i] for i in self.ids]

    def _receive_fast(self) -> list[list[int]]:
        """Receive the one chained Fast Sync Read packet: ID 0xFE, blocks ERR, ID, data[size], CRC_L, CRC_H.

        The packet must hold exactly one block per servo in request order (8 + N*(size + 4) bytes, reference
        §1.6); a packet of another shape (a late reply to an earlier request) is skipped. The SDK's packet CRC
        is the last block's running CRC, so it covers every block.
        """
        bus, size = self.bus, self.register.size
        step = size + 4
        expected = 8 + len(self.ids) * step
        reason = "no reply (timeout)"
        partial: set[int] = set()
        while True:
            reply = bus.sdk_call(bus.packet_handler.rxPacket, bus.port, True)
            if reply is None:
                reason = "short reply"
                continue
            packet, result = reply
            if result != COMM_SUCCESS:
                reason = describe_result(result) if result != COMM_RX_TIMEOUT or not partial else reason
                break
            if packet[PKT_ID] != BROADCAST_ID:
                bus.late_reply_count += 1  # a reply to an earlier request, after its timeout
                continue
            ids = packet[PKT_PARAMETER0 + 1 : len(packet) - 2 : step]
            if len(packet) == expected and tuple(ids) == self.ids:
                blocks = []
                for k, servo_id in enumerate(self.ids):
                    start = PKT_PARAMETER0 + k * step
                    error = packet[start]
                    if error & STATUS_ALERT_BIT:
                        bus.alerts.add(servo_id)
                    if error & 0x7F:
                        raise SyncReadFailure((servo_id,), describe_status_error(error), bus.describe)
                    blocks.append(packet[start + 2 : start + 2 + size])
                return blocks
            if (len(packet) - 8) % step == 0 and set(ids) <= set(self.ids):
                partial = set(ids)  # a short chain: the servos after the last block did not answer
                reason = "short fast reply"
        missing = tuple(i for i in self.ids if i not in partial)
        raise SyncReadFailure(missing, reason, bus.describe)
