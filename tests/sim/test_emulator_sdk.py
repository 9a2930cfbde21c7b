"""The emulator through the real dynamixel_sdk, over a pty, with the emulator in a subprocess."""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from dynamixel_sdk import (
    COMM_RX_CORRUPT,
    COMM_RX_TIMEOUT,
    COMM_SUCCESS,
    GroupBulkRead,
    GroupBulkWrite,
    GroupSyncRead,
    GroupSyncWrite,
    PacketHandler,
    PortHandler,
)

from sim.bus.testing import EmulatorHandle, start_emulator

IDS = (1, 2, 3, 4, 5, 6)
BAUD_RATE = 8
RETURN_DELAY_TIME = 9
TORQUE_ENABLE = 64
HARDWARE_ERROR_STATUS = 70
BUS_WATCHDOG = 98
GOAL_POSITION = 116
PRESENT_POSITION = 132
ERRNUM_DATA_RANGE = 4
ERRNUM_ACCESS = 7
ERRBIT_ALERT = 0x80


@pytest.fixture(autouse=True)
def sdk_allows_a_descheduled_emulator(monkeypatch: pytest.MonkeyPatch) -> None:
    """These tests check the emulator's answers, not the stock SDK's timing: its 2 x 16 + 2 ms of slack is short
    for an emulator process descheduled on a loaded machine (seen: 20-40 ms), so allow 2 x 100 + 2 ms."""
    import dynamixel_sdk.port_handler

    monkeypatch.setattr(dynamixel_sdk.port_handler, "LATENCY_TIMER", 100)


@pytest.fixture(scope="module")
def emulator() -> Iterator[EmulatorHandle]:
    with start_emulator() as emu:
        yield emu
        assert emu.stop() == 0  # SIGTERM: a clean exit


@pytest.fixture
def bus(emulator: EmulatorHandle) -> Iterator[tuple[PortHandler, PacketHandler, EmulatorHandle]]:
    port = PortHandler(emulator.port)
    assert port.openPort()
    packets = PacketHandler(2.0)
    try:
        yield port, packets, emulator
    finally:
        emulator.set_faults("drop=0,corrupt=0,drop_next=0,corrupt_next=0,latency_ms=0,remove=none")
        packets.reboot(port, 0xFE)  # broadcast: every servo back to RAM defaults (torque off, watchdog 0)
        port.closePort()


def _ok(result: tuple[int, int] | tuple[int, int, int], packets: PacketHandler) -> int:
    """The value of a ``read*TxRx`` result (or 0 for a write) after checking it succeeded cleanly."""
    *value, comm, error = result
    assert comm == COMM_SUCCESS, packets.getTxRxResult(comm)
    assert error == 0, packets.getRxPacketError(error)
    return value[0] if value else 0


def _signed32(value: int) -> int:
    return value - (1 << 32) if value >= 1 << 31 else value


def test_ping_and_model_numbers(bus) -> None:
    port, packets, _ = bus
    for servo_id in IDS:
        model, comm, error = packets.ping(port, servo_id)
        assert (model, comm, error) == (1020, COMM_SUCCESS, 0)
    assert packets.ping(port, 7)[1] == COMM_RX_TIMEOUT
    found, comm = packets.broadcastPing(port)
    assert comm == COMM_SUCCESS
    assert {i: v[0] for i, v in found.items()} == dict.fromkeys(IDS, 1020)
    assert all(v[1] >= 45 for v in found.values())  # firmware new enough for Fast Sync Read


def test_read_write_registers(bus) -> None:
    port, packets, emu = bus
    _ok(packets.write1ByteTxRx(port, 2, 65, 1), packets)  # LED
    assert _ok(packets.read1ByteTxRx(port, 2, 65), packets) == 1
    _ok(packets.write4ByteTxRx(port, 2, 20, (-100) % (1 << 32)), packets)  # Homing Offset
    assert _signed32(_ok(packets.read4ByteTxRx(port, 2, 20), packets)) == -100
    assert emu.register(2, "homing_offset") == -100
    assert _ok(packets.read2ByteTxRx(port, 2, 0), packets) == 1020
    assert _ok(packets.read1ByteTxRx(port, 2, RETURN_DELAY_TIME), packets) == 250
    _ok(packets.write4ByteTxRx(port, 2, 20, 0), packets)  # EEPROM survives the fixture's reboot: restore it
    comm, error = packets.write1ByteTxRx(port, 2, TORQUE_ENABLE, 7)
    assert comm == COMM_SUCCESS and error == ERRNUM_DATA_RANGE


def test_sync_read_and_fast_sync_read_agree_with_single_reads(bus) -> None:
    port, packets, emu = bus
    for servo_id in IDS:
        _ok(packets.write1ByteTxRx(port, servo_id, TORQUE_ENABLE, 1), packets)  # hold still
    time.sleep(0.5)  # let the loaded joints settle into their gravity sag
    group = GroupSyncRead(port, packets, PRESENT_POSITION, 4)
    for servo_id in IDS:
        assert group.addParam(servo_id)
    assert group.txRxPacket() == COMM_SUCCESS
    normal = {i: _signed32(group.getData(i, PRESENT_POSITION, 4)) for i in IDS}
    assert group.fastSyncRead() == COMM_SUCCESS
    fast = {i: _signed32(group.getData(i, PRESENT_POSITION, 4)) for i in IDS}
    single = {i: _signed32(_ok(packets.read4ByteTxRx(port, i, PRESENT_POSITION), packets)) for i in IDS}
    joints = emu.joint_positions()
    for index, servo_id in enumerate(IDS):
        # 8 pulses (0.7 deg) of residual motion; the bent joints (shoulder, elbow, wrist) differ by hundreds.
        assert abs(normal[servo_id] - fast[servo_id]) <= 8
        assert abs(single[servo_id] - fast[servo_id]) <= 8
        expected = 2048 + list(joints.values())[index] * 4096 / (2 * math.pi)
        assert abs(single[servo_id] - expected) <= 8


def test_sync_write_moves_the_simulated_joint(bus) -> None:
    port, packets, emu = bus
    _ok(packets.write1ByteTxRx(port, 3, TORQUE_ENABLE, 1), packets)
    start = emu.joint_positions()["elbow"]
    target = start - math.radians(20)
    writer = GroupSyncWrite(port, packets, GOAL_POSITION, 4)
    assert writer.addParam(3, round(2048 + target * 4096 / (2 * math.pi)).to_bytes(4, "little"))
    assert writer.txPacket() == COMM_SUCCESS
    deadline = time.monotonic() + 3.0
    while time.monotonic() < deadline and abs(emu.joint_positions()["elbow"] - target) > math.radians(2):
        time.sleep(0.05)
    assert emu.joint_positions()["elbow"] == pytest.approx(target, abs=math.radians(2))
    present = _signed32(_ok(packets.read4ByteTxRx(port, 3, PRESENT_POSITION), packets))
    assert (present - 2048) * 2 * math.pi / 4096 == pytest.approx(target, abs=math.radians(2))


def test_bulk_read_bulk_write_and_reg_write_action(bus) -> None:
    port, packets, emu = bus
    writer = GroupBulkWrite(port, packets)
    assert writer.addParam(1, 65, 1, [1])  # LED on ID 1
    assert writer.addParam(2, 98, 1, [7])  # Bus Watchdog on ID 2 (torque off: inactive)
    assert writer.txPacket() == COMM_SUCCESS
    reader = GroupBulkRead(port, packets)
    assert reader.addParam(1, 65, 1) and reader.addParam(2, 98, 1)
    assert reader.txRxPacket() == COMM_SUCCESS
    assert (reader.getData(1, 65, 1), reader.getData(2, 98, 1)) == (1, 7)
    assert reader.fastBulkRead() == COMM_SUCCESS  # IDs 1, 2 with lengths 1: clear of the SDK's lookup bug
    assert (reader.getData(1, 65, 1), reader.getData(2, 98, 1)) == (1, 7)
    assert packets.regWriteTxRx(port, 3, 65, 1, [1]) == (COMM_SUCCESS, 0)
    assert emu.registers(3)["led"] == 0 and emu.registers(3)["registered_instruction"] == 1
    assert packets.action(port, 3) == COMM_SUCCESS  # the SDK returns only the communication result here
    assert emu.registers(3)["led"] == 1 and emu.registers(3)["registered_instruction"] == 0


def test_watchdog_trip_and_recovery(bus) -> None:
    port, packets, emu = bus
    _ok(packets.write1ByteTxRx(port, 4, TORQUE_ENABLE, 1), packets)
    _ok(packets.write1ByteTxRx(port, 4, BUS_WATCHDOG, 5), packets)  # 100 ms
    time.sleep(0.3)  # no packets: the watchdog expires
    assert _ok(packets.read1ByteTxRx(port, 4, BUS_WATCHDOG), packets) == 0xFF
    assert emu.servo_state(4)["watchdog_tripped"]
    goal = _ok(packets.read4ByteTxRx(port, 4, GOAL_POSITION), packets)
    comm, error = packets.write4ByteTxRx(port, 4, GOAL_POSITION, goal + 50)
    assert comm == COMM_SUCCESS and error == ERRNUM_DATA_RANGE
    _ok(packets.write1ByteTxRx(port, 4, BUS_WATCHDOG, 0), packets)
    assert _ok(packets.read1ByteTxRx(port, 4, BUS_WATCHDOG), packets) == 0
    _ok(packets.write4ByteTxRx(port, 4, GOAL_POSITION, goal + 50), packets)
    assert emu.register(4, "goal_position") == goal + 50


def test_eeprom_write_refused_with_torque_on(bus) -> None:
    port, packets, emu = bus
    _ok(packets.write1ByteTxRx(port, 5, RETURN_DELAY_TIME, 0), packets)
    _ok(packets.write1ByteTxRx(port, 5, TORQUE_ENABLE, 1), packets)
    comm, error = packets.write1ByteTxRx(port, 5, RETURN_DELAY_TIME, 10)
    assert comm == COMM_SUCCESS and error == ERRNUM_ACCESS
    assert emu.register(5, "return_delay_time") == 0
    _ok(packets.write1ByteTxRx(port, 5, TORQUE_ENABLE, 0), packets)
    _ok(packets.write1ByteTxRx(port, 5, RETURN_DELAY_TIME, 250), packets)


def test_port_close_and_reopen_keeps_working(bus) -> None:
    port, packets, emu = bus
    for _ in range(3):
        assert port.setBaudRate(1_000_000)  # closes and reopens the pty slave
        assert packets.ping(port, 1)[1:] == (COMM_SUCCESS, 0)
    port.closePort()
    again = PortHandler(emu.port)
    assert again.openPort()
    assert packets.ping(again, 2)[1:] == (COMM_SUCCESS, 0)
    again.closePort()
    assert port.openPort()


def test_removed_servo_times_out(bus) -> None:
    port, packets, emu = bus
    emu.remove_servo(3)
    assert packets.ping(port, 3)[1] == COMM_RX_TIMEOUT
    assert packets.write1ByteTxRx(port, 3, 65, 1)[0] == COMM_RX_TIMEOUT
    assert emu.register(3, "led") == 0  # a removed servo does not hear either
    group = GroupSyncRead(port, packets, PRESENT_POSITION, 4)
    for servo_id in IDS:
        group.addParam(servo_id)
    assert group.txRxPacket() == COMM_RX_TIMEOUT
    # The fast reply is cut at the missing servo: the SDK times out with a partial packet (RX_CORRUPT).
    assert group.fastSyncRead() in (COMM_RX_TIMEOUT, COMM_RX_CORRUPT)
    emu.restore_servo(3)
    assert packets.ping(port, 3)[1] == COMM_SUCCESS
    assert group.fastSyncRead() == COMM_SUCCESS


def test_dropped_reply_is_a_timeout_and_corrupt_reply_is_corrupt(bus) -> None:
    port, packets, emu = bus
    emu.drop_next(1)
    assert packets.read4ByteTxRx(port, 1, PRESENT_POSITION)[1] == COMM_RX_TIMEOUT
    assert packets.read4ByteTxRx(port, 1, PRESENT_POSITION)[1] == COMM_SUCCESS
    emu.corrupt_next(1)
    assert packets.read4ByteTxRx(port, 1, PRESENT_POSITION)[1] == COMM_RX_CORRUPT
    assert packets.read4ByteTxRx(port, 1, PRESENT_POSITION)[1] == COMM_SUCCESS
    stats = emu.stats()
    assert stats["dropped"] >= 1 and stats["corrupted"] >= 1


def test_hardware_error_sets_alert_and_shuts_down_until_reboot(bus) -> None:
    port, packets, emu = bus
    _ok(packets.write1ByteTxRx(port, 2, TORQUE_ENABLE, 1), packets)
    emu.raise_hardware_error(2, "overload")
    value, comm, error = packets.read1ByteTxRx(port, 2, HARDWARE_ERROR_STATUS)
    assert comm == COMM_SUCCESS and error & ERRBIT_ALERT and value == 0x20
    assert packets.read1ByteTxRx(port, 2, TORQUE_ENABLE)[0] == 0  # the shutdown mask forced torque off
    packets.write1ByteTxRx(port, 2, TORQUE_ENABLE, 1)
    assert emu.register(2, "torque_enable") == 0  # refused until reboot
    assert packets.reboot(port, 2)[0] == COMM_SUCCESS  # this status still carries the Alert, then it reboots
    assert packets.read1ByteTxRx(port, 2, HARDWARE_ERROR_STATUS) == (0, COMM_SUCCESS, 0)
    _ok(packets.write1ByteTxRx(port, 2, TORQUE_ENABLE, 1), packets)


def _ping_times(port: PortHandler, packets: PacketHandler, count: int) -> list[float]:
    times = []
    for _ in range(count):
        start = time.perf_counter()
        assert packets.ping(port, 1)[1] == COMM_SUCCESS
        times.append(time.perf_counter() - start)
    return times


def test_wire_time_is_emulated() -> None:
    # At 9600 bit/s a ping (10 bytes) and its status (14 bytes) take 25 ms on the wire: far above host noise.
    with start_emulator(baud=9600) as emu:
        port = PortHandler(emu.port)
        assert port.openPort() and port.setBaudRate(9600)
        packets = PacketHandler(2.0)
        wire = (10 + 14) * 10 / 9600
        slow = statistics.median(_ping_times(port, packets, 5))
        assert wire + 500e-6 <= slow < wire + 0.05  # plus the factory Return Delay Time (500 us)
        _ok(packets.write1ByteTxRx(port, 1, RETURN_DELAY_TIME, 0), packets)
        fast = statistics.median(_ping_times(port, packets, 5))
        assert wire <= fast < wire + 0.05
        port.closePort()


def test_scripted_hand_moves_limp_joints(tmp_path: Path) -> None:
    animation = tmp_path / "hand.yaml"
    animation.write_text(
        "version: 1\nunits: deg\ntracks:\n  elbow:\n    keys: [[0, 60], [1, 80], [10, 80]]\n"
    )
    with start_emulator(hand=animation) as emu:
        assert emu.joint_positions()["elbow"] == pytest.approx(math.radians(60), abs=1e-3)  # held at t = 0
        port = PortHandler(emu.port)
        assert port.openPort()
        packets = PacketHandler(2.0)
        _ok(packets.write1ByteTxRx(port, 3, TORQUE_ENABLE, 1), packets)
        time.sleep(0.3)
        assert emu.joint_positions()["elbow"] == pytest.approx(
            math.radians(60), abs=math.radians(3)
        )  # sags a bit
        _ok(packets.write1ByteTxRx(port, 3, TORQUE_ENABLE, 0), packets)  # the hand's clock starts
        time.sleep(1.5)
        present = _signed32(_ok(packets.read4ByteTxRx(port, 3, PRESENT_POSITION), packets))
        assert (present - 2048) * 2 * math.pi / 4096 == pytest.approx(math.radians(80), abs=math.radians(0.2))
        port.closePort()


def test_servos_hear_only_their_own_baud_rate_and_a_baud_rate_write_takes_effect(bus) -> None:
    port, packets, emu = bus
    assert port.setBaudRate(57600)  # the servos run at the emulator's 1 Mbps: at 57600 nobody hears the host
    assert packets.ping(port, 1)[1] == COMM_RX_TIMEOUT
    assert port.setBaudRate(1_000_000)
    _ok(packets.write1ByteTxRx(port, 2, TORQUE_ENABLE, 0), packets)
    _ok(packets.write1ByteTxRx(port, 2, BAUD_RATE, 1), packets)  # answered at the old speed, then 57600
    try:
        assert packets.ping(port, 2)[1] == COMM_RX_TIMEOUT
        assert packets.ping(port, 1)[1:] == (COMM_SUCCESS, 0)
        assert port.setBaudRate(57600)
        assert packets.ping(port, 2)[1:] == (COMM_SUCCESS, 0)
        assert packets.ping(port, 1)[1] == COMM_RX_TIMEOUT
    finally:
        assert port.setBaudRate(57600)
        packets.write1ByteTxRx(port, 2, BAUD_RATE, 3)
        assert port.setBaudRate(1_000_000)
    assert packets.ping(port, 2)[1:] == (COMM_SUCCESS, 0)


@pytest.mark.parametrize("return_delay", [0, 250])
def test_unicast_requests_pipelined_in_one_write_collide_on_the_half_duplex_bus(bus, return_delay) -> None:
    from sim.bus import packet as pk

    port, packets, emu = bus
    for servo_id in (1, 2):
        _ok(packets.write1ByteTxRx(port, servo_id, RETURN_DELAY_TIME, return_delay), packets)
    before = emu.stats()["collisions"]
    # RDT 0: servo 1 answers while the host still sends the second ping (which servo 2 then never hears);
    # RDT 500 us: both hear their ping and their replies overlap. Either way the host gets noise.
    port.clearPort()
    port.ser.write(pk.build_instruction(1, pk.PING) + pk.build_instruction(2, pk.PING))
    deadline = time.monotonic() + 0.1
    received = b""
    while time.monotonic() < deadline:
        received += port.ser.read(64)
    assert b"\xff\xff\xfd\x00" not in received  # not one status packet came through
    assert emu.stats()["collisions"] > before
    for servo_id in (1, 2):  # one at a time, each waiting for its reply, both answer
        assert packets.ping(port, servo_id)[1:] == (COMM_SUCCESS, 0)
        _ok(packets.write1ByteTxRx(port, servo_id, RETURN_DELAY_TIME, 250), packets)


OPERATING_MODE = 11
GOAL_PWM, GOAL_CURRENT, GOAL_VELOCITY = 100, 102, 104
PRESENT_VELOCITY = 128
RAD_PER_PULSE = 2 * math.pi / 4096
RAD_S_PER_VELOCITY_UNIT = 0.229 * 2 * math.pi / 60


def _base_motion(port, packets, seconds: float) -> tuple[float, float]:
    """Mean speed of the base joint (rad/s) over ``seconds`` from measured positions and timestamps, and the
    Present Velocity at the end (rad/s)."""
    t0 = time.monotonic()
    p0 = _signed32(_ok(packets.read4ByteTxRx(port, 1, PRESENT_POSITION), packets))
    time.sleep(seconds)
    p1 = _signed32(_ok(packets.read4ByteTxRx(port, 1, PRESENT_POSITION), packets))
    t1 = time.monotonic()
    velocity = _signed32(_ok(packets.read4ByteTxRx(port, 1, PRESENT_VELOCITY), packets))
    return (p1 - p0) * RAD_PER_PULSE / (t1 - t0), velocity * RAD_S_PER_VELOCITY_UNIT


def _mode(port, packets, mode: int) -> None:
    _ok(packets.write1ByteTxRx(port, 1, TORQUE_ENABLE, 0), packets)
    _ok(packets.write1ByteTxRx(port, 1, OPERATING_MODE, mode), packets)
    _ok(packets.write1ByteTxRx(port, 1, TORQUE_ENABLE, 1), packets)


def test_velocity_current_and_pwm_modes_move_the_simulated_arm(bus) -> None:
    # The base turns about the vertical axis: no gravity, so what moves it is the mode's command alone.
    port, packets, emu = bus
    try:
        _mode(port, packets, 1)  # velocity: a wheel at Goal Velocity
        _ok(packets.write4ByteTxRx(port, 1, GOAL_VELOCITY, 40), packets)  # 40 x 0.229 rpm = 0.96 rad/s
        time.sleep(0.2)
        speed, present = _base_motion(port, packets, 0.4)
        # Present Velocity is the simulation's own; the speed over wall-clock time is lower only if the emulator
        # was descheduled for more than a physics step cap (simulated time then slows down).
        assert present == pytest.approx(40 * RAD_S_PER_VELOCITY_UNIT, rel=0.15)
        assert 0.3 * 40 * RAD_S_PER_VELOCITY_UNIT < speed < 1.15 * 40 * RAD_S_PER_VELOCITY_UNIT
        _ok(packets.write4ByteTxRx(port, 1, GOAL_VELOCITY, 0), packets)
        time.sleep(0.3)
        assert abs(_base_motion(port, packets, 0.2)[0]) < 0.05  # stopped

        _mode(port, packets, 0)  # current: a torque, so the joint accelerates one way, then the other
        _ok(packets.write2ByteTxRx(port, 1, GOAL_CURRENT, 60), packets)
        first, _ = _base_motion(port, packets, 0.15)
        second, _ = _base_motion(port, packets, 0.15)
        assert 0 < first < second  # speeding up under a constant positive torque
        _ok(packets.write2ByteTxRx(port, 1, GOAL_CURRENT, (-60) % 65536), packets)
        time.sleep(0.4)
        third, _ = _base_motion(port, packets, 0.15)
        assert third < second  # the reversed torque brakes it

        _mode(port, packets, 16)  # PWM: a voltage, so the speed settles where back-EMF balances it
        _ok(packets.write2ByteTxRx(port, 1, GOAL_PWM, 177), packets)  # 20 %
        time.sleep(0.5)
        speed, _ = _base_motion(port, packets, 0.3)
        no_load = 200 * RAD_S_PER_VELOCITY_UNIT  # XM430-W350: ~46 rpm at 12 V
        assert 0.3 * 0.2 * no_load < speed <= 0.2 * no_load * 1.1
    finally:
        _mode(port, packets, 3)
        _ok(packets.write1ByteTxRx(port, 1, TORQUE_ENABLE, 0), packets)


def test_the_emulator_asks_for_a_higher_priority_as_servos_have_processors_of_their_own():
    """Granted (root or CAP_SYS_NICE), the process runs at EMULATOR_NICE; refused, it says so and runs as before."""
    import os
    import subprocess
    import sys

    code = "import os; from sim.bus.emulator import raise_priority; print(raise_priority(), os.getpriority(0, 0))"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    from sim.bus.emulator import EMULATOR_NICE

    granted, nice = out[0] == "True", int(out[1])
    assert nice == (EMULATOR_NICE if granted else os.getpriority(os.PRIO_PROCESS, 0))
