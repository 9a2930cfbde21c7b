"""The emulated servo's register rules and the bus dispatch (no pty, no MuJoCo: a kinematic fake plant)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import pytest
from hypothesis import given
from hypothesis import strategies as st

from player.errors import InputError
from player.robot import load_robot
from sim.bus import packet as pk
from sim.bus.arm import EmulatedArm
from sim.bus.bus import Bus
from sim.bus.faults import FaultInjector, parse_fault_spec
from sim.bus.models import MODELS
from sim.bus.registers import HW_OVERHEATING, HW_OVERLOAD, Reg
from sim.bus.servo import Servo

TORQUE_ENABLE = 64
GOAL_POSITION = 116
PRESENT_POSITION = 132


def _le(value: int, size: int = 4) -> bytes:
    return (value % (1 << (8 * size))).to_bytes(size, "little")


class FakePlant:
    """Joints jump to their targets unless limp (a kinematic stand-in for ArmSimulation)."""

    def __init__(self, positions: Sequence[float]) -> None:
        self.q = list(positions)
        self.targets = list(positions)
        self.limp = [False] * len(self.q)

    def set_targets(self, positions: Sequence[float]) -> None:
        self.targets = list(positions)

    def set_limp(self, index: int, limp: bool) -> None:
        self.limp[index] = limp

    def set_positions(self, positions: Sequence[float], indices: Sequence[int] | None = None) -> None:
        for i, p in zip(indices if indices is not None else range(len(self.q)), positions, strict=True):
            self.q[i] = p

    def step(self, duration: float) -> None:
        self.q = [q if limp else t for q, t, limp in zip(self.q, self.targets, self.limp, strict=True)]

    def positions(self) -> tuple[float, ...]:
        return tuple(self.q)

    def velocities(self) -> tuple[float, ...]:
        return (0.0,) * len(self.q)

    def efforts(self) -> tuple[float, ...]:
        return (0.0,) * len(self.q)


@pytest.fixture
def servo() -> Servo:
    return Servo(1, "XM430-W350", now=0.0)


@pytest.mark.parametrize("model", sorted(MODELS))
def test_model_defaults(model: str) -> None:
    servo = Servo(7, model)
    spec = MODELS[model]
    assert servo.value(Reg.MODEL_NUMBER) == spec.number
    assert servo.value(Reg.ID) == 7
    assert servo.value(Reg.RETURN_DELAY_TIME) == 250  # 500 us factory default
    assert servo.return_delay_s == pytest.approx(500e-6)
    assert servo.value(Reg.SHUTDOWN) == (53 if model == "XL330-M288" else 52)
    assert servo.value(Reg.VELOCITY_LIMIT) == spec.velocity_limit
    assert servo.value(Reg.OPERATING_MODE) == 3
    assert servo.value(Reg.FIRMWARE_VERSION) >= 45


def test_read_write_round_trip_and_access_rules(servo: Servo) -> None:
    assert servo.write(GOAL_POSITION, _le(1000), 0.0) == 0
    assert servo.read(GOAL_POSITION, 4, 0.0) == (0, _le(1000))
    assert servo.write(GOAL_POSITION, _le(1000, 2), 0.0) == pk.DATA_LENGTH_ERROR  # 2 of 4 bytes
    assert servo.write(GOAL_POSITION + 1, _le(3, 1), 0.0) == pk.DATA_LENGTH_ERROR  # middle of the item
    assert servo.write(PRESENT_POSITION, _le(5), 0.0) == pk.ACCESS_ERROR  # read-only
    assert servo.write(14, b"\x00", 0.0) == pk.ACCESS_ERROR  # undefined address
    assert servo.read(660, 10, 0.0) == (pk.ACCESS_ERROR, b"")  # past the table
    assert servo.write(TORQUE_ENABLE, b"\x02", 0.0) == pk.DATA_RANGE_ERROR
    assert servo.write(9, bytes([255]), 0.0) == pk.DATA_RANGE_ERROR  # RDT max 254
    assert servo.write(11, bytes([2]), 0.0) == pk.DATA_RANGE_ERROR  # no operating mode 2
    assert servo.value(Reg.GOAL_POSITION) == 1000  # refused writes change nothing


def test_position_limits_give_data_limit_error(servo: Servo) -> None:
    assert servo.write(48, _le(3000), 0.0) == 0  # Max Position Limit
    assert servo.write(GOAL_POSITION, _le(3001), 0.0) == pk.DATA_LIMIT_ERROR
    assert servo.write(GOAL_POSITION, _le(3000), 0.0) == 0
    assert servo.write(11, bytes([4]), 0.0) == 0  # extended position: limits do not apply
    assert servo.write(GOAL_POSITION, _le(-5000), 0.0) == 0
    assert servo.write(GOAL_POSITION, _le(2_000_000), 0.0) == pk.DATA_RANGE_ERROR


def test_eeprom_locked_while_torque_on(servo: Servo) -> None:
    assert servo.write(9, b"\x00", 0.0) == 0
    assert servo.write(TORQUE_ENABLE, b"\x01", 0.0) == 0
    assert servo.write(9, b"\x05", 0.0) == pk.ACCESS_ERROR
    assert servo.write(11, b"\x05", 0.0) == pk.ACCESS_ERROR
    assert servo.value(Reg.RETURN_DELAY_TIME) == 0
    assert servo.write(TORQUE_ENABLE, b"\x00", 0.0) == 0
    assert servo.write(9, b"\x05", 0.0) == 0


def test_multi_item_write_is_all_or_nothing(servo: Servo) -> None:
    # Profile Acceleration, Profile Velocity, Goal Position in one 12-byte write.
    assert servo.write(108, _le(10) + _le(20) + _le(2100), 0.0) == 0
    assert (servo.value(Reg.PROFILE_ACCELERATION), servo.value(Reg.PROFILE_VELOCITY)) == (10, 20)
    assert servo.write(108, _le(11) + _le(40000) + _le(2200), 0.0) == pk.DATA_RANGE_ERROR
    assert servo.value(Reg.PROFILE_ACCELERATION) == 10 and servo.value(Reg.GOAL_POSITION) == 2100


def test_torque_on_holds_present_position(servo: Servo) -> None:
    servo.update(0.5, 0.0, 0.0, 0.0)
    servo.write(TORQUE_ENABLE, b"\x01", 0.0)
    assert servo.value(Reg.GOAL_POSITION) == round(2048 + 0.5 * 4096 / (2 * math.pi))
    assert servo.target_shaft_rad() == pytest.approx(0.5, abs=2 * math.pi / 4096)


def test_watchdog_trip_and_recovery(servo: Servo) -> None:
    servo.write(TORQUE_ENABLE, b"\x01", 0.0)
    assert servo.write(98, bytes([5]), 0.0) == 0  # 100 ms
    servo.note_packet(0.09)
    servo.tick(0.18)
    assert not servo.watchdog_tripped  # fed at 0.09
    servo.update(0.3, 0.0, 0.0, 0.0)
    servo.tick(0.20)
    assert servo.watchdog_tripped and servo.value(Reg.BUS_WATCHDOG) == 0xFF
    assert servo.value(Reg.GOAL_POSITION) == servo.value(Reg.PRESENT_POSITION)  # stopped where it was
    assert servo.write(GOAL_POSITION, _le(2048), 0.3) == pk.DATA_RANGE_ERROR
    assert servo.write(104, _le(0), 0.3) == pk.DATA_RANGE_ERROR  # goal velocity too
    assert servo.write(98, bytes([5]), 0.3) == pk.DATA_RANGE_ERROR  # only 0 clears
    assert servo.write(98, b"\x00", 0.3) == 0
    assert not servo.watchdog_tripped and servo.value(Reg.BUS_WATCHDOG) == 0
    assert servo.write(GOAL_POSITION, _le(2048), 0.3) == 0


def test_watchdog_inactive_with_torque_off(servo: Servo) -> None:
    servo.write(98, bytes([1]), 0.0)
    servo.tick(10.0)
    assert not servo.watchdog_tripped


def test_shutdown_error_forces_torque_off_until_reboot(servo: Servo) -> None:
    servo.write(TORQUE_ENABLE, b"\x01", 0.0)
    servo.raise_hardware_error(HW_OVERLOAD)
    assert not servo.torque_enabled and servo.target_shaft_rad() is None
    assert servo.value(Reg.HARDWARE_ERROR_STATUS) == HW_OVERLOAD
    assert servo.status_error(0) == pk.ALERT
    assert servo.write(TORQUE_ENABLE, b"\x01", 0.0) == 0 and not servo.torque_enabled
    servo.boot(1.0)
    assert servo.hardware_error == 0 and servo.status_error(0) == 0
    assert servo.write(TORQUE_ENABLE, b"\x01", 1.0) == 0 and servo.torque_enabled


def test_error_outside_shutdown_mask_keeps_torque(servo: Servo) -> None:
    servo.write(TORQUE_ENABLE, b"\x01", 0.0)
    servo.raise_hardware_error(0x08)  # motor encoder: not in the default mask 0x34
    assert servo.torque_enabled and servo.status_error(0) == pk.ALERT


def test_overheating_from_thermal_model() -> None:
    servo = Servo(1, "XM430-W350")
    servo.write(31, bytes([26]), 0.0)  # Temperature Limit 26 C
    for _ in range(100):
        servo.update(0.0, 0.0, 4.1, 10.0)  # stall torque for 1000 s
    assert servo.hardware_error & HW_OVERHEATING
    assert servo.value(Reg.PRESENT_TEMPERATURE) > 60


def test_reboot_resets_ram_keeps_eeprom(servo: Servo) -> None:
    servo.write(9, b"\x00", 0.0)
    servo.write(68, b"\x01", 0.0)
    servo.write(TORQUE_ENABLE, b"\x01", 0.0)
    servo.boot(1.0)
    assert servo.value(Reg.RETURN_DELAY_TIME) == 0
    assert servo.value(Reg.STATUS_RETURN_LEVEL) == 2
    assert servo.value(Reg.TORQUE_ENABLE) == 0


def test_drive_mode_reverse_and_homing_offset(servo: Servo) -> None:
    servo.update(0.25, 0.1, 0.0, 0.0)
    plain = servo.value(Reg.PRESENT_POSITION)
    servo.write(10, b"\x01", 0.0)  # reverse
    assert servo.value(Reg.PRESENT_POSITION) - 2048 == -(plain - 2048)
    servo.write(10, b"\x00", 0.0)
    servo.write(20, _le(100), 0.0)  # Homing Offset: Present = actual + offset
    assert servo.value(Reg.PRESENT_POSITION) == plain + 100
    assert servo.value(Reg.PRESENT_VELOCITY) == round(0.1 / (0.229 * 2 * math.pi / 60))


def test_profile_velocity_limits_trajectory(servo: Servo) -> None:
    servo.write(TORQUE_ENABLE, b"\x01", 0.0)
    servo.write(112, _le(100), 0.0)  # 22.9 rpm = 156 pulses/s... times 4096/60
    servo.write(GOAL_POSITION, _le(3048), 0.0)
    servo.update(0.0, 0.0, 0.0, 0.1)
    expected_step = 100 * 0.229 / 60 * 4096 * 0.1
    assert servo.value(Reg.POSITION_TRAJECTORY) == pytest.approx(2048 + expected_step, abs=1)
    assert servo.value(Reg.MOVING) == 1
    for _ in range(30):
        servo.update(0.0, 0.0, 0.0, 0.1)
    assert servo.value(Reg.POSITION_TRAJECTORY) == 3048


def _bus(*ids: int) -> Bus:
    return Bus(Servo(i, "XM430-W350") for i in ids)


def test_broadcast_ping_replies_in_id_order() -> None:
    bus = _bus(5, 2, 9)
    replies = bus.handle(pk.Instruction(pk.BROADCAST_ID, pk.PING, b"", 10), 0.0)
    assert [r.servo_id for r in replies] == [2, 5, 9]
    assert replies[0].data == pk.build_status(2, 0, bytes((0xFC, 0x03, 48)))


def test_status_return_level() -> None:
    bus = _bus(1)
    write_srl1 = pk.Instruction(1, pk.WRITE, bytes((68, 0, 1)), 13)
    assert bus.handle(write_srl1, 0.0) == []  # the level is checked after the write took effect
    assert (
        bus.handle(pk.Instruction(1, pk.WRITE, bytes((65, 0, 1)), 13), 0.0) == []
    )  # level 1: no write reply
    assert len(bus.handle(pk.Instruction(1, pk.READ, bytes((65, 0, 1, 0)), 14), 0.0)) == 1
    bus.handle(pk.Instruction(1, pk.WRITE, bytes((68, 0, 0)), 13), 0.0)
    assert bus.handle(pk.Instruction(1, pk.READ, bytes((65, 0, 1, 0)), 14), 0.0) == []
    assert len(bus.handle(pk.Instruction(1, pk.PING, b"", 10), 0.0)) == 1  # ping always answers


def test_broadcast_write_and_unknown_instruction() -> None:
    bus = _bus(1, 2)
    assert bus.handle(pk.Instruction(pk.BROADCAST_ID, pk.WRITE, bytes((65, 0, 1)), 13), 0.0) == []
    assert all(s.value(Reg.LED) == 1 for s in bus.servos)
    (reply,) = bus.handle(pk.Instruction(1, 0x7F, b"", 10), 0.0)
    assert reply.data[8] == pk.INSTRUCTION_ERROR
    assert bus.handle(pk.Instruction(pk.BROADCAST_ID, 0x7F, b"", 10), 0.0) == []


def test_reg_write_and_action() -> None:
    bus = _bus(1)
    (reply,) = bus.handle(pk.Instruction(1, pk.ACTION, b"", 10), 0.0)
    assert reply.data[8] == pk.INSTRUCTION_ERROR
    bus.handle(pk.Instruction(1, pk.REG_WRITE, bytes((65, 0, 1)), 13), 0.0)
    servo = bus.servos[0]
    assert servo.value(Reg.REGISTERED_INSTRUCTION) == 1 and servo.value(Reg.LED) == 0
    assert bus.handle(pk.Instruction(pk.BROADCAST_ID, pk.ACTION, b"", 10), 0.0) == []
    assert servo.value(Reg.REGISTERED_INSTRUCTION) == 0 and servo.value(Reg.LED) == 1


def test_sync_read_order_and_fast_sync_read_with_missing_servo() -> None:
    bus = _bus(1, 2, 3)
    request = bytes((132, 0, 4, 0, 3, 1, 2))
    replies = bus.handle(pk.Instruction(pk.BROADCAST_ID, pk.SYNC_READ, request, 17), 0.0)
    assert [r.servo_id for r in replies] == [3, 1, 2]
    (fast,) = bus.handle(pk.Instruction(pk.BROADCAST_ID, pk.FAST_SYNC_READ, request, 17), 0.0)
    assert len(fast.data) == 8 + 3 * 8 and fast.data[9] == 3
    bus.detached = {1}
    (cut,) = bus.handle(pk.Instruction(pk.BROADCAST_ID, pk.FAST_SYNC_READ, request, 17), 0.0)
    assert cut.data[5] == 25 and len(cut.data) == 8 + 8  # announces 3 blocks, carries the first only
    assert [r.servo_id for r in bus.handle(pk.Instruction(254, pk.SYNC_READ, request, 17), 0.0)] == [3, 2]


def test_bulk_read_and_bulk_write() -> None:
    bus = _bus(1, 2)
    writes = bytes((1, 65, 0, 1, 0, 1, 2, 116, 0, 4, 0)) + _le(2100)
    assert bus.handle(pk.Instruction(pk.BROADCAST_ID, pk.BULK_WRITE, writes, 10 + len(writes)), 0.0) == []
    assert bus.servos[0].value(Reg.LED) == 1 and bus.servos[1].value(Reg.GOAL_POSITION) == 2100
    reads = bytes((2, 116, 0, 4, 0, 1, 65, 0, 1, 0))
    replies = bus.handle(pk.Instruction(pk.BROADCAST_ID, pk.BULK_READ, reads, 20), 0.0)
    assert [r.data for r in replies] == [pk.build_status(2, 0, _le(2100)), pk.build_status(1, 0, b"\x01")]
    (fast,) = bus.handle(pk.Instruction(pk.BROADCAST_ID, pk.FAST_BULK_READ, reads, 20), 0.0)
    assert fast.data[5] == 1 + (4 + 4) + (1 + 4)
    twice = bytes((1, 65, 0, 1, 0, 1, 64, 0, 1, 0))
    assert bus.handle(pk.Instruction(pk.BROADCAST_ID, pk.BULK_READ, twice, 20), 0.0) == []


def test_corrupt_packet_gets_crc_error() -> None:
    bus = _bus(1)
    (reply,) = bus.handle(pk.CorruptPacket(1, pk.READ, 14), 0.0)
    assert reply.data[8] == pk.CRC_ERROR


def test_arm_mapping_is_inverse_of_the_reading_formula() -> None:
    robot = load_robot()
    plant = FakePlant([0.3, -0.2, 0.4, 0.1, 0.0, -0.5])
    arm = EmulatedArm(robot, plant, now=0.0)
    for joint, servo, q in zip(robot.joints, arm.servos, plant.q, strict=True):
        pulses = servo.value(Reg.PRESENT_POSITION)
        spec = joint.servo
        assert spec.direction * (pulses - 2048) * 2 * math.pi / 4096 + spec.offset_rad == pytest.approx(
            q, abs=1e-3
        )
    servo = arm.servos[2]
    servo.write(TORQUE_ENABLE, b"\x01", 0.0)
    servo.write(GOAL_POSITION, _le(2048 + 1024), 0.0)
    arm.step(0.01)
    assert plant.q[2] == pytest.approx(math.pi / 2)
    assert plant.limp[0] and not plant.limp[2]


def test_fault_spec_grammar() -> None:
    spec = parse_fault_spec(
        "drop=0.05,corrupt=0.01,latency_ms=2,remove=3+4,hw_error=2:overload+overheating,seed=1"
    )
    assert (spec.drop, spec.corrupt, spec.latency_ms, spec.remove, spec.seed) == (0.05, 0.01, 2.0, (3, 4), 1)
    assert spec.hw_errors == ((2, 0x24),)
    assert parse_fault_spec("").drop is None
    for bad in ("drop=2", "nope=1", "hw_error=2", "hw_error=2:melted", "remove=300", "latency_ms=-1", "drop"):
        with pytest.raises(InputError):
            parse_fault_spec(bad)


def test_fault_injector_drop_corrupt_remove() -> None:
    bus = _bus(1, 2)
    faults = FaultInjector(bus, parse_fault_spec("drop_next=1,corrupt_next=1,remove=2,hw_error=1:overload"))
    ping = pk.Instruction(pk.BROADCAST_ID, pk.PING, b"", 10)
    assert faults.filter(bus.handle(ping, 0.0)) == []  # ID 2 removed; ID 1's reply dropped
    (corrupt,) = faults.filter(bus.handle(ping, 0.0))
    assert pk.crc16(corrupt.data[:-2]) != corrupt.data[-2] | (corrupt.data[-1] << 8)
    (clean,) = faults.filter(bus.handle(ping, 0.0))
    assert clean.data[8] == pk.ALERT  # hardware error latched on ID 1
    faults.apply(parse_fault_spec("restore=2"))
    assert len(faults.filter(bus.handle(ping, 0.0))) == 2
    seeded = FaultInjector(_bus(1), parse_fault_spec("drop=0.5,seed=3"))
    kept = [len(seeded.filter(seeded.bus.handle(ping, 0.0))) for _ in range(200)]
    assert 60 < sum(kept) < 140


def test_indirect_addressing_reads_and_writes_through(servo: Servo) -> None:
    for k in range(4):  # Indirect Address 1-4 -> Present Position, 5 -> Hardware Error Status
        assert servo.write(168 + 2 * k, _le(PRESENT_POSITION + k, 2), 0.0) == 0
    assert servo.write(176, _le(70, 2), 0.0) == 0
    for k in range(4):  # Indirect Address 6-9 -> Goal Position
        assert servo.write(178 + 2 * k, _le(GOAL_POSITION + k, 2), 0.0) == 0
    servo.update(0.25, 0.0, 0.0, 0.0)
    servo.raise_hardware_error(0x08)
    error, data = servo.read(224, 5, 0.0)
    assert error == 0 and data == _le(servo.value(Reg.PRESENT_POSITION)) + bytes((0x08,))
    assert servo.write(229, _le(2500), 0.0) == 0 and servo.value(Reg.GOAL_POSITION) == 2500
    assert servo.write(229, _le(2500, 2), 0.0) == pk.DATA_LENGTH_ERROR  # half of Goal Position
    assert servo.write(168, _le(9, 2), 0.0) == pk.DATA_RANGE_ERROR  # EEPROM is not a valid target
    assert servo.write(634, b"\x07", 0.0) == 0 and servo.read(634, 1, 0.0) == (0, b"\x07")  # default: itself


def test_xl330_indirect_block_differs() -> None:
    servo = Servo(1, "XL330-M288")
    assert servo.registers()["indirect_address_1"] == 208
    assert servo.write(168, _le(65, 2), 0.0) == 0  # -> LED
    assert servo.write(208, b"\x01", 0.0) == 0 and servo.value(Reg.LED) == 1
    assert servo.write(634, b"\x01", 0.0) == pk.ACCESS_ERROR  # no second block on this model


def test_id_change_is_answered_under_the_old_id() -> None:
    bus = _bus(1, 2)
    (reply,) = bus.handle(pk.Instruction(1, pk.WRITE, bytes((7, 0, 9)), 13), 0.0)
    assert reply.data[4] == 1 and reply.data[8] == 0
    assert bus.servo(9) is bus.servos[0] and bus.servo(1) is None


@given(st.integers(0, 670), st.binary(min_size=1, max_size=8), st.booleans())
def test_refused_writes_change_nothing_and_accepted_plain_writes_read_back(
    address: int, data: bytes, torque: bool
) -> None:
    servo = Servo(1, "XM430-W350")
    servo.write(TORQUE_ENABLE, bytes((int(torque),)), 0.0)
    before = servo.registers()
    error = servo.write(address, data, 0.0)
    if error:
        assert error in (pk.ACCESS_ERROR, pk.DATA_RANGE_ERROR, pk.DATA_LENGTH_ERROR, pk.DATA_LIMIT_ERROR)
        assert servo.registers() == before
    elif (
        address >= 64 and address + len(data) <= 168 and not (address <= TORQUE_ENABLE < address + len(data))
    ):
        assert servo.read(address, len(data), 0.0) == (0, data)


def test_factory_reset_options() -> None:
    bus = _bus(5)
    servo = bus.servos[0]
    servo.write(9, b"\x00", 0.0)
    servo.write(8, b"\x03", 0.0)
    bus.handle(pk.Instruction(5, pk.FACTORY_RESET, b"\x02", 11), 0.0)  # all but ID and baud
    assert (servo.id, servo.value(Reg.BAUD_RATE), servo.value(Reg.RETURN_DELAY_TIME)) == (5, 3, 250)
    bus.handle(pk.Instruction(5, pk.FACTORY_RESET, b"\x01", 11), 0.0)  # all but ID
    assert (servo.id, servo.value(Reg.BAUD_RATE)) == (5, 1)
    assert bus.handle(pk.Instruction(pk.BROADCAST_ID, pk.FACTORY_RESET, b"\xff", 11), 0.0) == []
    assert servo.id == 5  # broadcast reset-everything is ignored
    (reply,) = bus.handle(pk.Instruction(5, pk.FACTORY_RESET, b"\xff", 11), 0.0)
    assert reply.data[4] == 5 and servo.id == 1


def test_factory_reset_restores_every_eeprom_item() -> None:
    bus = _bus(5)
    servo = bus.servos[0]
    for address, value in ((60, 1), (20, 100), (24, 7), (12, 9)):  # Startup Configuration, Homing Offset, ...
        item_size = 4 if address in (20, 24) else 1
        assert servo.write(address, _le(value, item_size), 0.0) == 0
    bus.handle(pk.Instruction(5, pk.FACTORY_RESET, b"\x02", 11), 0.0)
    assert [servo.value(reg) for reg in (Reg.STARTUP_CONFIGURATION, Reg.HOMING_OFFSET)] == [0, 0]
    assert [servo.value(reg) for reg in (Reg.MOVING_THRESHOLD, Reg.SECONDARY_ID)] == [10, 255]


def test_clear_multi_turn() -> None:
    bus = _bus(1)
    servo = bus.servos[0]
    servo.update(2 * math.pi * 2.25, 0.0, 0.0, 0.0)  # two and a quarter turns
    assert servo.value(Reg.PRESENT_POSITION) == 2048 + 2 * 4096 + 1024
    key = bytes((0x01, 0x44, 0x58, 0x4C, 0x22))
    (reply,) = bus.handle(pk.Instruction(1, pk.CLEAR, key, 15), 0.0)
    assert reply.data[8] == 0 and 0 <= servo.value(Reg.PRESENT_POSITION) < 4096
    assert servo.value(Reg.PRESENT_POSITION) == (2048 + 1024) % 4096
    (bad,) = bus.handle(pk.Instruction(1, pk.CLEAR, b"\x01", 11), 0.0)
    assert bad.data[8] == pk.RESULT_FAIL


def test_fault_spec_refuses_an_endless_latency() -> None:
    for bad in ("latency_ms=inf", "latency_ms=nan", "drop=inf"):
        with pytest.raises(InputError):
            parse_fault_spec(bad)  # inf would hold every reply forever


def test_hardware_error_on_an_id_not_on_the_bus_is_refused() -> None:
    bus = _bus(11, 13)
    with pytest.raises(InputError, match=r"no servo with ID 1 on this bus; expected one of: 11, 13"):
        FaultInjector(bus, parse_fault_spec("drop=0.5,hw_error=1:overload"))
    faults = FaultInjector(bus)
    with pytest.raises(InputError):
        faults.apply(parse_fault_spec("drop=0.5,hw_error=12:overload"))
    assert faults.drop == 0.0  # nothing changed
    faults.apply(parse_fault_spec("hw_error=13:overload"))
    assert bus.servo(13) is not None and bus.servo(13).hardware_error == HW_OVERLOAD  # type: ignore[union-attr]


def test_an_xl330_cannot_be_emulated_at_4_5_mbps() -> None:
    import dataclasses

    robot = load_robot()
    joints = list(robot.joints)
    joints[4] = dataclasses.replace(joints[4], servo=dataclasses.replace(joints[4].servo, model="XL330-M288"))
    robot = dataclasses.replace(robot, joints=tuple(joints))
    plant = FakePlant([0.0] * 6)
    with pytest.raises(
        InputError, match=r"servo 5 \(wrist_roll\) is an XL330-M288, which cannot run at 4500000"
    ):
        EmulatedArm(robot, plant, now=0.0, baud=4_500_000)
    arm = EmulatedArm(robot, plant, now=0.0, baud=4_000_000)
    assert arm.servos[4].value(Reg.BAUD_RATE) == 6


def test_packets_that_waited_out_an_emulator_stall_feed_the_watchdog_first() -> None:
    # The emulator process was descheduled for 150 ms while the host kept sending: the sync write that waited in
    # the pty is handled at wake-up time. It was on the wire during the stall, so the watchdog must not trip.
    bus = _bus(1, 2)
    for servo in bus.servos:
        servo.write(TORQUE_ENABLE, b"\x01", 0.0)
        servo.write(98, bytes([5]), 0.0)  # 100 ms
    goals = bytes((GOAL_POSITION, 0, 4, 0)) + b"".join(bytes((s.id,)) + _le(2048) for s in bus.servos)
    bus.handle(pk.Instruction(pk.BROADCAST_ID, pk.SYNC_WRITE, goals, 24), 0.15)
    assert not any(s.watchdog_tripped for s in bus.servos)
    # A unicast packet feeds its own servo only; the other one's silence is judged as before.
    bus.handle(pk.Instruction(1, pk.PING, b"", 10), 0.26)
    assert [s.watchdog_tripped for s in bus.servos] == [False, True]


def test_two_servos_with_the_same_id_garble_each_other() -> None:
    bus = _bus(1, 2, 2)
    read = pk.Instruction(2, pk.READ, bytes((PRESENT_POSITION, 0, 4, 0)), 14)
    (reply,) = bus.handle(read, 0.0)  # both answer at once: one packet the host cannot accept
    clean = pk.build_status(2, 0, _le(bus.servos[1].value(Reg.PRESENT_POSITION)))
    assert len(reply.data) == len(clean) and reply.data != clean
    assert pk.crc16(reply.data[:-2]) != reply.data[-2] | reply.data[-1] << 8
    write = pk.Instruction(2, pk.WRITE, bytes((65, 0, 1)), 13)
    assert len(bus.handle(write, 0.0)) == 1 and all(s.value(Reg.LED) == 1 for s in bus.servos[1:])
    pings = bus.handle(pk.Instruction(pk.BROADCAST_ID, pk.PING, b"", 10), 0.0)
    assert [r.servo_id for r in pings] == [1, 2]  # servo 1 clean, the two ID 2 replies garbled into one
    assert pings[0].data == pk.build_status(1, 0, bytes((0xFC, 0x03, 48)))
    assert pk.crc16(pings[1].data[:-2]) != pings[1].data[-2] | pings[1].data[-1] << 8
    sync = pk.Instruction(pk.BROADCAST_ID, pk.SYNC_READ, bytes((PRESENT_POSITION, 0, 4, 0, 1, 2)), 16)
    first, second = bus.handle(sync, 0.0)
    assert pk.crc16(first.data[:-2]) == first.data[-2] | first.data[-1] << 8
    assert pk.crc16(second.data[:-2]) != second.data[-2] | second.data[-1] << 8


class StopPlant(FakePlant):
    """Joints go to their targets but no further than a mechanical stop at +-0.5 rad (no effort reported)."""

    def step(self, duration: float) -> None:
        self.q = [
            q if limp else max(-0.5, min(0.5, t))
            for q, t, limp in zip(self.q, self.targets, self.limp, strict=True)
        ]


def test_a_goal_beyond_a_mechanical_stop_draws_stall_current_then_trips_overload() -> None:
    robot = load_robot()
    plant = StopPlant(robot.home)
    stops = [(-0.5, 0.5)] * len(robot.joints)
    arm = EmulatedArm(robot, plant, now=0.0, stops=stops)
    servo = arm.servos[0]  # base: joint = (pulses - 2048) * 2 pi / 4096, offset 0, direction 1 in sim_arm
    assert servo.write(TORQUE_ENABLE, b"\x01", 0.0) == 0
    inside = 2048 + round(0.3 / (2 * math.pi / 4096))
    assert servo.write(GOAL_POSITION, _le(inside), 0.0) == 0
    for k in range(1, 301):  # 3 s inside the range: no push, no trip
        arm.step(0.01 * k)
    assert abs(servo.value(Reg.PRESENT_CURRENT)) <= 1 and servo.hardware_error == 0
    beyond = 2048 + round(1.0 / (2 * math.pi / 4096))  # 0.5 rad past the stop, inside the 0..4095 limits
    assert servo.write(GOAL_POSITION, _le(beyond), 3.0) == 0
    arm.step(3.01)
    spec = MODELS["XM430-W350"]
    stall_units = round(spec.stall_current_a / spec.current_unit_a)
    assert servo.value(Reg.PRESENT_CURRENT) == pytest.approx(stall_units, abs=2)  # pushing at stall current
    assert servo.torque_enabled and servo.hardware_error == 0
    t = 3.01
    while servo.torque_enabled and t < 10.0:
        t += 0.01
        arm.step(t)
    # Overload after about two seconds of stall: torque off (in the default Shutdown mask), Alert bit, limp.
    assert t == pytest.approx(3.01 + 2.0, abs=0.05)
    assert servo.hardware_error == HW_OVERLOAD and servo.status_error(0) == pk.ALERT
    arm.step(t + 0.01)
    assert servo.target_shaft_rad() is None and plant.limp[0]
    assert servo.write(TORQUE_ENABLE, b"\x01", t) == 0 and not servo.torque_enabled  # only a reboot clears it
