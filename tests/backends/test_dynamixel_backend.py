"""The Dynamixel backend through the real dynamixel-sdk against the bus emulator (a subprocess on a pty)."""

from __future__ import annotations

import dataclasses
import math
import os
import re
import time
import warnings
from collections.abc import Iterator
from pathlib import Path

import pytest

from player.backends.dynamixel.backend import DynamixelBackend
from player.backends.dynamixel.control_table import PositionMapping
from player.errors import (
    BackendError,
    CommunicationError,
    NotSupportedError,
    PlayerWarning,
    PortBusyError,
    ServoHardwareError,
    ServosNotFoundError,
)
from player.robot import Robot, load_robot
from sim.bus.testing import EmulatorHandle, start_emulator

#: Generous reply latency: the emulator is a process on a shared, loaded machine (CI: 2 cores, 9 agents).
SLACK_MS = 5.0


@pytest.fixture
def emu() -> Iterator[EmulatorHandle]:
    with start_emulator() as handle:
        yield handle


@pytest.fixture
def robot() -> Robot:
    return load_robot()


def with_bus(robot: Robot, **changes: object) -> Robot:
    return dataclasses.replace(robot, bus=dataclasses.replace(robot.bus, **changes))


def backend(robot: Robot, emu: EmulatorHandle, **options: object) -> DynamixelBackend:
    options.setdefault("latency_ms", SLACK_MS)
    options.setdefault("dt", 0.05)
    return DynamixelBackend(robot, port=emu.port, **options)  # type: ignore[arg-type]


def expected_limits(robot: Robot, index: int) -> tuple[int, int]:
    joint = robot.joints[index]
    mapping = PositionMapping(joint.servo.offset_rad, joint.servo.direction)
    return mapping.pulses(joint.lower), mapping.pulses(joint.upper)


def test_open_configures_and_close_leaves_bus_safe(emu: EmulatorHandle, robot: Robot) -> None:
    before = emu.registers(1)
    assert before["return_delay_time"] == 250  # factory default: the backend must change it
    b = backend(robot, emu)
    with b:
        for i, joint in enumerate(robot.joints):
            state = emu.servo_state(joint.servo.id)
            regs = state["registers"]
            assert regs["torque_enable"] == 1
            assert regs["operating_mode"] == 3
            assert regs["return_delay_time"] == 0
            assert regs["drive_mode"] == 0
            assert regs["profile_velocity"] == 0 and regs["profile_acceleration"] == 0
            assert (regs["min_position_limit"], regs["max_position_limit"]) == expected_limits(robot, i)
            # 100 ms in 20 ms units; nothing is sent while the test looks, so on a slow machine the watchdog may
            # already have done its job (only an armed one trips).
            assert regs["bus_watchdog"] == 5 or state["watchdog_tripped"]
        assert b.fast_sync_read  # emulated firmware 48 >= 45
    for joint in robot.joints:
        state = emu.servo_state(joint.servo.id)
        assert state["registers"]["bus_watchdog"] == 0  # disarmed
        assert state["registers"]["torque_enable"] == 1  # on_fault hold, torque_off_on_close false: holds
        assert not state["watchdog_tripped"]
    b.close()  # idempotent


def test_close_switches_torque_off_when_configured(emu: EmulatorHandle, robot: Robot) -> None:
    with backend(with_bus(robot, torque_off_on_close=True), emu):
        pass
    assert all(emu.register(j.servo.id, "torque_enable") == 0 for j in robot.joints)
    assert all(emu.register(j.servo.id, "bus_watchdog") == 0 for j in robot.joints)


@pytest.mark.parametrize("fast", [True, False])
def test_round_trip_moves_the_simulated_joints(emu: EmulatorHandle, robot: Robot, fast: bool) -> None:
    b = backend(with_bus(robot, fast_sync_read=fast), emu, dt=0.01)
    with b:
        assert b.fast_sync_read is fast
        start = b.read()
        # Oracle 1: the emulator's own simulated joints agree with what the backend decodes.
        sim = emu.joint_positions()
        for name, position in zip(robot.joint_names, start.positions, strict=True):
            assert position == pytest.approx(sim[name], abs=0.01)
        target = list(start.positions)
        target[0] += 0.4  # base
        target[2] -= 0.3  # elbow
        peak_base_velocity = 0.0
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < 1.0:
            b.send(target)
            state = b.read()
            peak_base_velocity = max(peak_base_velocity, state.velocities[0])
            time.sleep(0.005)
        assert state.positions[0] == pytest.approx(target[0], abs=0.03)
        assert state.positions[2] == pytest.approx(target[2], abs=0.03)
        assert peak_base_velocity > 0.2  # moved in the positive sense, and velocities are sign-extended
        # The last send is what the servo holds. (A read that found the watchdog tripped by a host stall re-arms
        # the servo where it stands, as counted in host_stalls: the loop's last read may have done so.)
        b.send(target)
        goal = emu.register(robot.joints[2].servo.id, "goal_position")
        assert goal == PositionMapping().pulses(target[2])
        stats = b.stats()
        assert stats["ticks"] >= 20 and stats["sends"] >= 20
        assert stats["fast_sync_read"] == float(fast)


def test_offset_and_direction_applied(emu: EmulatorHandle, robot: Robot) -> None:
    # The emulator keeps offset 0 / direction +1 for wrist_pitch; telling only the backend that the servo is
    # mirrored and offset by 0.2 rad must mirror and shift what it reads and what it writes.
    index = 3
    joint = robot.joints[index]
    servo = dataclasses.replace(joint.servo, offset_rad=0.2, direction=-1)
    joints = list(robot.joints)
    joints[index] = dataclasses.replace(joint, servo=servo)
    mirrored = dataclasses.replace(robot, joints=tuple(joints))
    with backend(mirrored, emu) as b:
        state = b.read()
        sim = emu.joint_positions()[joint.name]
        assert state.positions[index] == pytest.approx(-sim + 0.2, abs=0.01)
        target = list(state.positions)
        target[index] = 0.5
        b.send(target)
        b.read()
        assert emu.register(joint.servo.id, "goal_position") == 2048 - round(
            (0.5 - 0.2) / (2 * math.pi / 4096)
        )


def test_missing_ids_and_wrong_model_reported_in_one_error(emu: EmulatorHandle, robot: Robot) -> None:
    emu.remove_servo(2, 5)
    elbow = robot.joints[2]
    wrong = dataclasses.replace(elbow, servo=dataclasses.replace(elbow.servo, model="XL430-W250"))
    bad_robot = dataclasses.replace(robot, joints=(*robot.joints[:2], wrong, *robot.joints[3:]))
    b = backend(bad_robot, emu)
    with pytest.raises(CommunicationError) as info:
        b.open()
    message = str(info.value)
    assert "servo 2 (shoulder) does not answer" in message
    assert "servo 5 (wrist_roll) does not answer" in message
    assert "servo 3 (elbow) is a XM430-W350, expected XL430-W250" in message
    assert "servo 1" not in message
    # The port and baud as data (the command line suggests its scan); the library's words name no options.
    assert isinstance(info.value, ServosNotFoundError) and (info.value.port, info.value.baud) == (
        emu.port,
        b.baud,
    )
    assert "--" not in message
    # Nothing was switched on, and the port and lock are free again.
    assert emu.register(1, "torque_enable") == 0
    emu.remove_servo()
    with backend(robot, emu):
        pass


def test_transient_drops_are_retried_and_counted(emu: EmulatorHandle, robot: Robot) -> None:
    with backend(robot, emu, dt=0.5) as b:
        # A lost reply costs ~13 ms: a retry fits in a tick of 0.5 s even when a busy host stalls the read for
        # hundreds of ms (the backend retries only while a read still fits in the tick, as measured).
        b.read()
        emu.drop_next(1)
        state = b.read()
        assert len(state.positions) == 6
        stats = b.stats()
        assert stats["read_retries"] >= 1
        assert stats["failed_ticks"] == 0
        # Failed ticks below the limit return the last state and do not stop playback.
        b.set_tick_period(0.05)
        emu.set_faults("drop=1")
        b2_ticks = [b.read() for _ in range(robot.bus.max_consecutive_failures - 1)]
        emu.set_faults("drop=0")
        assert all(s.positions == b2_ticks[0].positions for s in b2_ticks)
        assert all(s.stale for s in b2_ticks) and not state.stale  # an old answer says so
        b.send(list(state.positions))
        assert not b.read().stale
        assert b.stats()["failed_ticks"] == robot.bus.max_consecutive_failures - 1


@pytest.mark.parametrize("policy", ["torque_off", "hold"])
def test_persistent_failure_safe_stop_names_the_servo(emu: EmulatorHandle, robot: Robot, policy: str) -> None:
    b = backend(with_bus(robot, on_fault=policy), emu, dt=0.01, give_up_s=0.2)
    b.open()
    b.read()
    emu.remove_servo(4)
    reads: list[tuple[float, float]] = []  # (start, end) of every read that returned, on the backend's clock
    with pytest.raises(CommunicationError, match=r"not answering: servo 4 \(wrist_pitch\)") as info:
        for _ in range(1000):
            b.send(list(robot.home))
            start = time.perf_counter()
            last_start = start
            assert b.read().stale  # every read before the last one failed (and returned the last good state)
            reads.append((start, time.perf_counter()))
    raised = time.perf_counter()
    assert "servo 1" not in str(info.value).split("not answering")[1]
    # The give-up rule is time without a good reply, and the message says how long that was: the backend's own
    # measure, from the start of the first failed read to the last one, lies between the timestamps bracketing
    # those reads here (the message rounds it to 10 ms). However long the host was descheduled in between.
    failing = float(re.search(r"no good reply for ([0-9.]+) s", str(info.value)).group(1))
    assert failing >= 0.2
    assert last_start - reads[0][1] - 0.005 <= failing <= raised - reads[0][0] + 0.005
    with pytest.raises(BackendError, match="stopped after a fault"):
        b.send(list(robot.home))
    torque = [emu.register(i, "torque_enable") for i in (1, 2, 3, 5, 6)]
    assert torque == ([0] * 5 if policy == "torque_off" else [1] * 5)
    with pytest.warns(PlayerWarning, match=r"servo 4 \(wrist_pitch\): no reply"):
        b.close()  # the silent servo cannot be disarmed: said so, the rest is done
    assert all(emu.register(i, "bus_watchdog") == 0 for i in (1, 2, 3, 5, 6))
    assert b.stats()["failed_ticks"] >= robot.bus.max_consecutive_failures


def test_hardware_error_names_servo_joint_and_bits(emu: EmulatorHandle, robot: Robot) -> None:
    b = backend(with_bus(robot, on_fault="torque_off"), emu, dt=0.01)
    with b:
        b.read()
        emu.raise_hardware_error(3, "overload")
        with pytest.raises(ServoHardwareError) as info:
            for _ in range(5):  # the Alert bit of the very next status packet is enough
                b.send(list(robot.home))
                b.read()
        assert (info.value.servo_id, info.value.joint, info.value.bits) == (3, "elbow", ("overload",))
        assert "servo 3 (elbow)" in str(info.value) and "overload" in str(info.value)
        assert all(emu.register(j.servo.id, "torque_enable") == 0 for j in robot.joints)
    assert all(emu.register(j.servo.id, "bus_watchdog") == 0 for j in robot.joints)


def test_hardware_error_at_open_is_refused(emu: EmulatorHandle, robot: Robot) -> None:
    emu.raise_hardware_error(6, "overheating+input_voltage")
    with pytest.raises(ServoHardwareError) as info:
        backend(robot, emu).open()
    assert info.value.bits == ("input voltage", "overheating")
    assert info.value.joint == "wrist_yaw"
    assert emu.register(1, "torque_enable") == 0


def test_second_backend_on_the_same_port_is_refused(emu: EmulatorHandle, robot: Robot) -> None:
    first = backend(robot, emu)
    with first:
        with pytest.raises(PortBusyError, match=f"pid {os.getpid()}"):
            backend(robot, emu).open()
    with backend(robot, emu):  # free again after close
        pass


def test_setpoints_beyond_limits_are_clamped_and_counted(emu: EmulatorHandle, robot: Robot) -> None:
    with backend(robot, emu) as b:
        state = b.read()
        target = list(state.positions)
        target[1] = robot.joints[1].upper + 1.0
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            b.send(target)
            b.send(target)
        assert (
            sum(issubclass(w.category, PlayerWarning) and "shoulder" in str(w.message) for w in caught) == 1
        )
        b.read()
        assert emu.register(2, "goal_position") == expected_limits(robot, 1)[1]
        assert b.stats()["clamped_setpoints"] == 2
        with pytest.raises(BackendError, match="non-finite setpoint nan for joint base"):
            b.send([math.nan, *target[1:]])


def test_torque_off_for_teaching_does_not_trip_the_watchdog(emu: EmulatorHandle, robot: Robot) -> None:
    with backend(robot, emu) as b:
        b.read()
        b.set_torque(False, ["elbow"])
        before = emu.servo_state(3)
        assert before["registers"]["torque_enable"] == 0
        time.sleep(0.3)  # > 100 ms watchdog with no packets: only torque-on servos may trip
        # (A loaded host may have been silent for 100 ms before the torque-off: that honest trip stays.)
        assert emu.servo_state(3)["watchdog_tripped"] == before["watchdog_tripped"]
        b.set_torque(False)
        b.set_torque(True)
        for joint in robot.joints:
            regs = emu.registers(joint.servo.id)
            assert regs["torque_enable"] == 1
            # re-enabled where it is (a limp joint may still be settling after its fall: 20 pulses = 1.8 deg)
            assert abs(regs["goal_position"] - regs["present_position"]) <= 20


def test_a_host_that_was_silent_rearms_the_watchdogs_it_tripped_and_plays_on(
    emu: EmulatorHandle, robot: Robot
) -> None:
    b = backend(robot, emu, check_every=4)
    with b:
        time.sleep(0.3)  # the engine took its time after open(): the watchdog tripped, nothing was moving
        b.send(list(robot.home))
        assert b.stats()["watchdog_rearms"] == 6
        b.read()
        time.sleep(
            0.3
        )  # the host is descheduled in the middle of playback: the servos stopped, as they should
        assert all(emu.servo_state(j.servo.id)["watchdog_tripped"] for j in robot.joints)
        for _ in range(8):
            b.send(list(robot.home))
            b.read()
        stats = b.stats()
        # At least the stall the test made (a loaded machine may add its own), each re-arming what it tripped.
        assert stats["host_stalls"] >= 1 and stats["watchdog_rearms"] >= 12
        assert not any(emu.servo_state(j.servo.id)["watchdog_tripped"] for j in robot.joints)
    assert not emu.servo_state(1)["watchdog_tripped"]  # close() cleared it (write 0)


def test_a_lost_reply_does_not_starve_the_armed_watchdogs(emu: EmulatorHandle, robot: Robot) -> None:
    """Issue 22.4: after a lost reply the bus listened 100 ms for it, sending nothing: the watchdog period.

    Every servo already armed tripped, and the next watchdog poll blamed the cabling. The wait now ends in time
    for the keep-alive broadcast, so no servo hears a silence as long as its watchdog.
    """
    with backend(robot, emu) as b:
        b.send(list(robot.home))
        b.read()
        port = b._require_bus().port
        port.reset_broadcast_gap()
        emu.drop_next(1)  # the status packet of the acknowledged write below is lost, then retried
        b.set_torque(False, ["elbow"])
        b.send(list(robot.home))  # a broadcast: the gap measured so far ends here
        assert emu.stats()["dropped"] == 1
        tripped = [j.name for j in robot.joints if emu.servo_state(j.servo.id)["watchdog_tripped"]]
        assert tripped == []
        assert port.longest_broadcast_gap_ms < 1000 * robot.bus.watchdog_s * 0.75


def test_a_watchdog_that_trips_while_the_host_kept_sending_is_a_fault_naming_the_gap(
    emu: EmulatorHandle, robot: Robot
) -> None:
    # Servo 3 hears nothing for 0.25 s (a loose connector) while the host sends every tick: its watchdog trips
    # although the host never went quiet. The reads fail meanwhile (under the give-up time), then recover.
    # A loaded machine may deschedule this process for a watchdog period in the middle: the backend then
    # measures the host's own silence and re-arms (not a fault, counted in host_stalls), and the cut is made
    # again, until one attempt had the host sending throughout.
    from player.backends.dynamixel.fault_guard import WATCHDOG_MARGIN_S

    b = backend(robot, emu, check_every=4, dt=0.01, give_up_s=5.0)
    fault: CommunicationError | None = None
    with b:
        for _ in range(5):
            stalls = b.stats()["host_stalls"]
            b.send(list(robot.home))
            b.read()
            emu.remove_servo(3)
            deadline = time.monotonic() + 0.25
            try:
                while time.monotonic() < deadline:
                    b.send(list(robot.home))
                    b.read()
                emu.restore_servo(3)
                assert emu.servo_state(3)["watchdog_tripped"]
                for _ in range(20):
                    b.send(list(robot.home))
                    b.read()
            except CommunicationError as error:
                fault = error
                break
            assert b.stats()["host_stalls"] > stalls, (
                "a tripped watchdog was neither a fault nor a host stall"
            )
    assert fault is not None, "the host was descheduled for a watchdog period in every attempt"
    assert re.search(r"bus watchdog expired on servo 3 \(elbow\)", str(fault))
    gap_ms = float(re.search(r"at least every ([0-9.]+) ms", str(fault)).group(1))
    # measured, and below the watchdog period (less the margin the backend gives a host stall): not the host's
    # silence
    assert 0.0 < gap_ms < 1000 * (robot.bus.watchdog_s - WATCHDOG_MARGIN_S)


@pytest.mark.parametrize("fast", [False, True])
def test_sync_read_of_byte_stuffed_replies(emu: EmulatorHandle, fast: bool) -> None:
    # Homing Offset -1 (FF FF FF FF) followed by Moving Threshold 253 (FD): the status packet carries FF FF FD
    # and is byte-stuffed on the wire (Fast Sync Read replies are not). The SDK's removeStuffing leaves a
    # trailing byte in the list; the reader must still accept it.
    from player.backends.dynamixel.bus import ServoBus
    from player.backends.dynamixel.control_table import Register

    bus = ServoBus(emu.port, 1_000_000, latency_ms=SLACK_MS)
    bus.open()
    try:
        ids = (1, 2, 3)
        for servo_id in ids:
            bus.write(servo_id, Register(20, 4, "Homing Offset", signed=True), -1)
            bus.write(servo_id, Register(24, 4, "Moving Threshold"), 253)
        block = Register(20, 8, "Homing Offset + Moving Threshold")
        data = bus.sync_reader(block, ids, fast=fast).read()
        assert data == [[0xFF, 0xFF, 0xFF, 0xFF, 0xFD, 0, 0, 0]] * 3
    finally:
        bus.close()


def test_compliant_joints_use_current_based_position(emu: EmulatorHandle, robot: Robot) -> None:
    with backend(robot, emu) as b:
        b.read()
        b.set_compliant(True, ["elbow"], current_fraction=0.25)
        state = emu.servo_state(3)
        regs = state["registers"]
        assert regs["operating_mode"] == 5
        assert regs["goal_current"] == round(regs["current_limit"] * 0.25)
        assert regs["torque_enable"] == 1
        assert regs["bus_watchdog"] == 5 or state["watchdog_tripped"]  # armed (nothing is sent meanwhile)
        assert emu.register(2, "operating_mode") == 3
        b.send(list(b.read().positions))
        b.set_compliant(False, ["elbow"])
        assert emu.register(3, "operating_mode") == 3
        assert emu.register(3, "torque_enable") == 1


def test_compliant_after_a_tripped_watchdog_still_sets_its_goal_current(
    emu: EmulatorHandle, robot: Robot
) -> None:
    with backend(robot, emu) as b:
        b.read()
        time.sleep(
            0.3
        )  # the host is quiet for longer than the watchdog: goals are read-only until it is cleared
        assert emu.servo_state(3)["watchdog_tripped"]
        b.set_compliant(True, ["elbow"], current_fraction=0.25)  # used to fail: Goal Current refused
        regs = emu.registers(3)
        assert regs["operating_mode"] == 5 and regs["goal_current"] == round(regs["current_limit"] * 0.25)
        b.set_compliant(False, ["elbow"])


def test_compliant_refused_on_models_without_current_control(robot: Robot) -> None:
    # Checked before any bus access: an XL430-W250 has no current sensing (no operating mode 5).
    joint = robot.joints[0]
    xl430 = dataclasses.replace(joint, servo=dataclasses.replace(joint.servo, model="XL430-W250"))
    b = DynamixelBackend(dataclasses.replace(robot, joints=(xl430, *robot.joints[1:])), port="/dev/null")
    with pytest.raises(NotSupportedError, match=r"base \(XL430-W250\); nothing was changed"):
        b.set_compliant(True, ["base", "elbow"])


def test_servo_answering_reads_only_is_set_to_answer_writes(emu: EmulatorHandle, robot: Robot) -> None:
    # Status Return Level 1 (ping and read only): acknowledged configuration writes would all time out.
    from player.backends.dynamixel.bus import ServoBus
    from player.backends.dynamixel.control_table import STATUS_RETURN_LEVEL

    bus = ServoBus(emu.port, 1_000_000, latency_ms=SLACK_MS)
    bus.open()
    bus.write_unacknowledged(2, STATUS_RETURN_LEVEL, 1)  # the servo no longer acknowledges this very write
    bus.close()
    time.sleep(0.05)  # nothing acknowledges it: give the emulator time to take the packet
    assert emu.register(2, "status_return_level") == 1
    with backend(robot, emu):
        assert emu.register(2, "status_return_level") == 2
        assert emu.register(2, "torque_enable") == 1


def test_port_lock_names_another_process_and_dies_with_it(tmp_path: Path) -> None:
    import subprocess
    import sys

    from player.backends.dynamixel.lock import PortLock

    master, slave = os.openpty()  # a real terminal device: a lock is only ever taken on one
    device = os.ttyname(slave)
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from pathlib import Path; from player.backends.dynamixel.lock import PortLock; "
            f"lock = PortLock({str(device)!r}, Path({str(tmp_path)!r})); lock.acquire(); print('held', flush=True); "
            "time.sleep(30)",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
        with pytest.raises(PortBusyError, match=f"pid {holder.pid}"):
            PortLock(str(device), tmp_path).acquire()
    finally:
        holder.kill()
        holder.wait()
    lock = PortLock(str(device), tmp_path)  # the kernel dropped the dead holder's lock
    lock.acquire()
    assert lock.held
    lock.release()
    lock.release()  # idempotent
    os.close(slave)
    os.close(master)


def test_a_missing_servo_costs_milliseconds_not_the_sdk_35(emu: EmulatorHandle) -> None:
    # The SDK's LATENCY_TIMER = 16 makes every lost reply cost ~35 ms; the port's own latency (1 ms here, the
    # recommended adapter setting) makes it wire time + 4 ms, so a retry fits in a 10 ms tick.
    from player.backends.dynamixel.bus import ServoBus

    bus = ServoBus(emu.port, 1_000_000, latency_ms=1.0)
    bus.open()
    try:
        bus.port.setPacketTimeout(14)  # what a ping (14-byte reply) is given
        timeout_ms = bus.port.packet_timeout
        start = time.perf_counter()
        assert bus.ping(42, attempts=1) is None
        elapsed = time.perf_counter() - start
    finally:
        bus.close()
    # The deadline itself, not a wall-clock bound (that would flake on a loaded machine): wire time + 2 x 1 ms
    # latency + 2 ms slack, against the SDK's 2 x 16 + 2 ms; and the ping really waited for it.
    assert 4.0 <= timeout_ms < 5.0
    assert elapsed >= timeout_ms / 1000.0


def test_failed_open_switches_torque_back_off(
    emu: EmulatorHandle, robot: Robot, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Configuration succeeded and torque went on, then the tick read never worked: open() must undo it.
    from player.backends.dynamixel import bus as servo_bus

    def never(self: servo_bus.SyncReader) -> list[list[int]]:
        raise servo_bus.SyncReadFailure(self.ids, "no reply (timeout)", self.bus.describe)

    monkeypatch.setattr(servo_bus.SyncReader, "read", never)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PlayerWarning)  # the fast-to-plain fallback warning
        with pytest.raises(CommunicationError, match="sync read failed"):
            backend(robot, emu).open()
    for joint in robot.joints:
        assert emu.register(joint.servo.id, "torque_enable") == 0
        assert emu.register(joint.servo.id, "bus_watchdog") == 0
    monkeypatch.undo()
    with backend(robot, emu):  # the lock was released
        pass


def test_reconnecting_to_a_configured_bus_never_switches_torque_off(
    emu: EmulatorHandle, robot: Robot, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An arm with torque off sags under its own weight: a second connect must not let it drop."""
    from player.backends.dynamixel.bus import ServoBus

    with backend(robot, emu):
        pass  # first connect configures the EEPROM items; close holds (torque stays on)
    writes: list[tuple[int, str, int]] = []
    original = ServoBus.write

    def recording(self: ServoBus, servo_id: int, register: object, value: int, attempts: int = 3) -> None:
        writes.append((servo_id, register.name, value))  # type: ignore[attr-defined]
        original(self, servo_id, register, value, attempts)  # type: ignore[arg-type]

    monkeypatch.setattr(ServoBus, "write", recording)
    with backend(robot, emu):
        assert all(emu.register(j.servo.id, "torque_enable") == 1 for j in robot.joints)
    assert writes, "the recorder saw the second connect"
    assert ("Torque Enable", 0) not in {(name, value) for _, name, value in writes}


def test_a_joint_outside_its_limits_at_connect_comes_back_slowly(emu: EmulatorHandle, robot: Robot) -> None:
    """The emulated arm starts limp (servos power up with torque off) and the shoulder sags past its limit."""
    shoulder = robot.joint("shoulder")
    deadline = time.monotonic() + 5.0
    while emu.joint_positions()["shoulder"] <= shoulder.upper + math.radians(1.0):
        assert time.monotonic() < deadline, "the limp shoulder should sag past its upper limit"
        time.sleep(0.05)
    distance = emu.joint_positions()["shoulder"] - shoulder.upper
    start = time.monotonic()
    with pytest.warns(PlayerWarning, match="shoulder is at .* outside its limits; bringing it back"):
        b = backend(robot, emu)
        b.open()
    elapsed = time.monotonic() - start
    try:
        # on its limit, less the sag of a P-only servo holding the arm's weight (about 1.6 deg at the shoulder)
        assert b.read().positions[robot.joint_names.index("shoulder")] <= shoulder.upper + math.radians(2.0)
        # back at 20 % of its speed limit (the servo's own profile), not at full servo speed
        assert elapsed >= 0.8 * distance / (0.2 * shoulder.velocity_limit)
        assert emu.register(shoulder.servo.id, "profile_velocity") == 0  # the profile is cleared afterwards
    finally:
        b.close()


def test_ctrl_c_right_after_a_torque_on_still_leaves_that_servo_safe(
    emu: EmulatorHandle, robot: Robot, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Ctrl-C (or any error) can land after a servo's torque went on but before open() noted it.
    from player.backends.dynamixel import connection as dynamixel

    original = dynamixel.torque_on_where_it_stands

    def interrupted(bus: object, plan: object, *args: object) -> tuple[int, int]:
        result = original(bus, plan, *args)  # type: ignore[arg-type]
        if plan.servo_id == 3:  # type: ignore[attr-defined]
            raise KeyboardInterrupt
        return result

    monkeypatch.setattr(dynamixel, "torque_on_where_it_stands", interrupted)
    with pytest.raises(KeyboardInterrupt):
        backend(robot, emu).open()
    for joint in robot.joints:
        assert emu.register(joint.servo.id, "torque_enable") == 0, joint.name
        assert emu.register(joint.servo.id, "bus_watchdog") == 0, joint.name
    monkeypatch.undo()
    with backend(robot, emu):  # the lock was released
        pass


def test_close_switches_torque_off_even_when_the_watchdog_write_gets_no_reply(
    emu: EmulatorHandle, robot: Robot
) -> None:
    b = backend(with_bus(robot, torque_off_on_close=True), emu)
    b.open()
    b.read()
    emu.drop_next(2)  # both tries of servo 1's watchdog write lose their reply
    with pytest.warns(PlayerWarning, match=r"servo 1 \(base\)"):
        b.close()
    assert [emu.register(j.servo.id, "torque_enable") for j in robot.joints] == [0] * 6


def test_close_after_a_torque_off_fault_retries_a_servo_that_was_unreachable(
    emu: EmulatorHandle, robot: Robot
) -> None:
    b = backend(with_bus(robot, on_fault="torque_off"), emu, dt=0.01)
    b.open()
    b.read()
    emu.remove_servo(4)  # a loose cable: servo 4 misses the safe stop's torque off...
    with pytest.raises(CommunicationError, match=r"servo 4 \(wrist_pitch\)"):
        for _ in range(1000):
            b.send(list(robot.home))
            b.read()
    assert emu.register(4, "torque_enable") == 1
    emu.restore_servo(4)  # ...and is back by the time the player closes
    b.close()
    assert [emu.register(j.servo.id, "torque_enable") for j in robot.joints] == [0] * 6
    assert [emu.register(j.servo.id, "bus_watchdog") for j in robot.joints] == [0] * 6


def test_the_bus_vanishing_mid_run_is_one_communication_error(robot: Robot) -> None:
    # The adapter is unplugged (here: the emulator dies, its pty goes away): pyserial then raises
    # termios.error, which is not an OSError; it must still come out as our CommunicationError.
    with start_emulator() as emu:
        b = backend(robot, emu)
        b.open()
        b.read()
        emu.process.kill()
        emu.process.wait()
        with pytest.raises(CommunicationError, match="failed: Input/output error"):
            for _ in range(5):
                b.send(list(robot.home))
                b.read()
        with pytest.warns(PlayerWarning, match="may not be safe") as caught:
            b.close()
        assert str(caught[0].message).count("Input/output error") == 1  # said once, not once per servo
        assert not b._lock.held


_SIGTERM_DURING_OPEN = """
import os, signal, sys
from player.backends.dynamixel import connection as dynamixel
from player.backends.dynamixel.backend import DynamixelBackend
from player.robot import load_robot

original = dynamixel.torque_on_where_it_stands

def killed(bus, plan, *args):
    result = original(bus, plan, *args)
    if plan.servo_id == 3:
        os.kill(os.getpid(), signal.SIGTERM)  # e.g. systemctl stop while the player connects
    return result

dynamixel.torque_on_where_it_stands = killed
DynamixelBackend(load_robot(), port=sys.argv[1], latency_ms=5.0).open()
"""


def test_sigterm_during_open_still_leaves_the_bus_safe(emu: EmulatorHandle, robot: Robot) -> None:
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-c", _SIGTERM_DURING_OPEN, emu.port], capture_output=True, text=True, timeout=60
    )
    assert done.returncode != 0 and "KeyboardInterrupt" in done.stderr  # not killed outright (-15)
    for joint in robot.joints:
        assert emu.register(joint.servo.id, "torque_enable") == 0, joint.name
        assert emu.register(joint.servo.id, "bus_watchdog") == 0, joint.name


def test_ctrl_c_during_close_waits_until_every_servo_is_safe(
    emu: EmulatorHandle, robot: Robot, monkeypatch: pytest.MonkeyPatch
) -> None:
    import signal

    from player.backends.dynamixel.bus import ServoBus

    # Ctrl-C as a terminal delivers it, whatever this test runner inherited (a shell's background job starts
    # with SIGINT ignored, and Python then never installs KeyboardInterrupt).
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    b = backend(with_bus(robot, torque_off_on_close=True), emu)
    b.open()
    b.read()
    original = ServoBus.write
    calls = []

    def hammered(self: ServoBus, servo_id: int, register: object, value: int, attempts: int = 3) -> None:
        calls.append(servo_id)
        if len(calls) == 1:
            os.kill(os.getpid(), signal.SIGINT)  # the user presses Ctrl-C again while the player closes
        original(self, servo_id, register, value, attempts)  # type: ignore[arg-type]

    monkeypatch.setattr(ServoBus, "write", hammered)
    try:
        with pytest.raises(KeyboardInterrupt):
            b.close()
    finally:
        signal.signal(signal.SIGINT, previous)
    monkeypatch.undo()
    assert [emu.register(j.servo.id, "bus_watchdog") for j in robot.joints] == [0] * 6
    assert [emu.register(j.servo.id, "torque_enable") for j in robot.joints] == [0] * 6
    assert not b._lock.held


def test_persistent_crc_corruption_is_named_as_such_not_as_silent_servos(
    emu: EmulatorHandle, robot: Robot
) -> None:
    b = backend(robot, emu, dt=0.01)
    with b:
        b.read()
        emu.set_faults("corrupt=1")  # every reply arrives with a bad CRC: noise on the line
        with pytest.raises(CommunicationError) as info:
            for _ in range(1000):
                b.send(list(robot.home))
                b.read()
        emu.set_faults("corrupt=0")
    message = str(info.value)
    assert "replies corrupt (bad CRC" in message and "servo 6 (wrist_yaw)" in message
    assert "not answering" not in message


def test_reopening_after_a_fault_plays_again(emu: EmulatorHandle, robot: Robot) -> None:
    b = backend(robot, emu, dt=0.01)
    with b:
        b.read()
        emu.remove_servo(4)
        with pytest.raises(CommunicationError):
            for _ in range(1000):
                b.send(list(robot.home))
                b.read()
        emu.restore_servo(4)  # the cable is plugged back in
    with b:  # the same backend, connected again
        b.send(list(b.read().positions))
        b.read()


def test_a_hardware_error_while_a_joint_comes_back_is_named_at_once(
    emu: EmulatorHandle, robot: Robot, monkeypatch: pytest.MonkeyPatch
) -> None:
    from player.backends.dynamixel import connection as dynamixel

    # The shoulder starts at 15 deg (home), outside these limits: it comes back slowly at connect...
    joints = list(robot.joints)
    joints[1] = dataclasses.replace(joints[1], upper=math.radians(5.0))
    narrow = dataclasses.replace(robot, joints=tuple(joints))
    original = dynamixel.torque_on_where_it_stands

    def overloaded(bus: object, plan: object, *args: object) -> tuple[int, int]:
        result = original(bus, plan, *args)  # type: ignore[arg-type]
        if plan.servo_id == 2:  # type: ignore[attr-defined]
            emu.raise_hardware_error(2, "overload")  # ...and overloads on the way (blocked by something)
        return result

    monkeypatch.setattr(dynamixel, "torque_on_where_it_stands", overloaded)
    start = time.monotonic()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PlayerWarning)
        with pytest.raises(
            ServoHardwareError, match=r"servo 2 \(shoulder\) reported a hardware error: overload"
        ):
            backend(narrow, emu).open()
    assert time.monotonic() - start < dynamixel.RETURN_TIMEOUT_S / 2
    assert all(emu.register(j.servo.id, "torque_enable") == 0 for j in robot.joints)
    assert all(emu.register(j.servo.id, "bus_watchdog") == 0 for j in robot.joints)


def test_an_unacknowledged_write_waits_out_its_stray_reply_at_a_slow_baud() -> None:
    # A 1-byte write and its reply take 24 bytes of wire time (4.2 ms at the factory 57600 baud, 25 ms at 9600)
    # plus the factory 500 us Return Delay Time: a stray reply arriving after the next request went out would
    # be taken for its answer (here: a refused write would pass as acknowledged).
    from player.backends.dynamixel.bus import ServoBus
    from player.backends.dynamixel.control_table import STATUS_RETURN_LEVEL, TORQUE_ENABLE

    with start_emulator(baud=9600) as emu:
        bus = ServoBus(emu.port, 9600)
        bus.open()
        try:
            for _ in range(5):
                bus.write_unacknowledged(1, STATUS_RETURN_LEVEL, 2)  # the servo answers it after all
                with pytest.raises(CommunicationError, match="refused Torque Enable = 2: Data Range Error"):
                    bus.write(1, TORQUE_ENABLE, 2)
        finally:
            bus.close()
