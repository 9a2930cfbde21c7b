"""What a persistent bus failure means: which servos went silent, or which one reports a hardware error.

Run once, when reads have failed for the backend's ``give_up_s``, so it may spend a few pings: a sync read failure only
says that *some* reply was lost, while the message must name the servo (and the joint) to look at.
"""

from __future__ import annotations

from collections.abc import Sequence

from player.backends.dynamixel.bus import REPLY_CORRUPT, ServoBus, SyncReadFailure
from player.backends.dynamixel.control_table import HARDWARE_ERROR_STATUS, decode_hardware_error
from player.backends.dynamixel.setup import ServoPlan
from player.errors import CommunicationError, PlayerError, ServoHardwareError


def hardware_error(plan: ServoPlan, status: int, port: str | None = None) -> ServoHardwareError:
    """The error for a nonzero Hardware Error Status of the servo in ``plan``, on the bus at ``port``."""
    return ServoHardwareError(plan.servo_id, plan.joint, decode_hardware_error(status), port)


def diagnose_read_failure(
    bus: ServoBus, plans: Sequence[ServoPlan], failure: SyncReadFailure, ticks: int, failing_s: float = 0.0
) -> PlayerError:
    """Ping every servo; prefer a hardware error of one that answers, else name the silent ones.

    Args:
        bus: The bus.
        plans: The servos.
        failure: The last failed sync read.
        ticks: How many ticks failed in a row (for the message).
        failing_s: For how long (s) they failed (for the message).
    """
    what = f"no good reply for {failing_s:.2f} s ({ticks} failed reads in a row, {failure.reason})"
    silent: list[ServoPlan] = []
    # They answer, but every reply arrives corrupt (bad CRC): noise on the line, not a cut cable.
    garbled: list[ServoPlan] = []
    for plan in plans:
        if bus.ping(plan.servo_id) is None:
            (garbled if bus.last_ping_failure == REPLY_CORRUPT else silent).append(plan)
    for plan in plans:
        if plan in silent or plan in garbled:
            continue
        try:
            status = bus.read(plan.servo_id, HARDWARE_ERROR_STATUS, attempts=1)
        except CommunicationError:
            continue
        if status:
            return hardware_error(plan, status, bus.port_name)
    if silent or garbled:
        parts = []
        if silent:
            parts.append("not answering: " + ", ".join(bus.describe(p.servo_id) for p in silent))
        if garbled:
            parts.append(
                "replies corrupt (bad CRC: check cabling, power and termination): "
                + ", ".join(bus.describe(p.servo_id) for p in garbled)
            )
        return CommunicationError(f"{what}; {'; '.join(parts)}")
    who = ", ".join(bus.describe(i) for i in failure.missing)
    return CommunicationError(
        f"{what} for {who}; every servo still answers pings "
        "(replies lost or corrupt: check cabling, power and termination)"
    )
