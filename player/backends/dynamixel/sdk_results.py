"""The SDK's COMM_* result codes in words, shared by single-servo requests and sync transfers."""

from __future__ import annotations

from dynamixel_sdk import COMM_PORT_BUSY, COMM_RX_CORRUPT, COMM_RX_TIMEOUT, COMM_TX_FAIL

_RESULTS = {
    COMM_RX_TIMEOUT: "no reply (timeout)",
    COMM_RX_CORRUPT: "corrupt reply",
    COMM_TX_FAIL: "could not send",
    COMM_PORT_BUSY: "port busy",
}

#: The text of a reply that arrived with a bad CRC (or cut short), as :func:`describe_result` gives it.
REPLY_CORRUPT = _RESULTS[COMM_RX_CORRUPT]


def describe_result(result: int) -> str:
    """Short text for an SDK COMM_* result code."""
    return _RESULTS.get(result, f"SDK result {result}")
