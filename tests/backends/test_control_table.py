from __future__ import annotations

import math
import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st

from player.backends.dynamixel import control_table as ct
from player.backends.dynamixel.wire_time import cycle_bytes, cycle_wire_time_s
from player.errors import RobotConfigError
from player.robot import SERVO_MODELS

offsets = st.floats(-math.pi, math.pi, allow_nan=False)
directions = st.sampled_from([1, -1])


@given(st.integers(0, 4095), offsets, directions)
def test_pulses_round_trip(pulses: int, offset: float, direction: int) -> None:
    mapping = ct.PositionMapping(offset, direction)
    assert mapping.pulses(mapping.rad(pulses)) == pulses


@given(st.floats(-3.0, 3.0), offsets, directions)
def test_rad_round_trip_within_half_a_pulse(rad: float, offset: float, direction: int) -> None:
    mapping = ct.PositionMapping(offset, direction)
    assert abs(mapping.rad(mapping.pulses(rad)) - rad) <= 0.5 * 2 * math.pi / 4096 + 1e-12


def test_position_convention_against_degrees() -> None:
    # Oracle: the e-manual's 0.088 deg per pulse, 2048 = centre; a joint offset shifts, direction mirrors.
    plain = ct.PositionMapping()
    assert plain.rad(2048) == 0.0
    assert math.degrees(plain.rad(2048 + 1024)) == pytest.approx(90.0)
    assert math.degrees(plain.rad(2049)) == pytest.approx(360 / 4096)
    mirrored = ct.PositionMapping(offset_rad=math.radians(10), direction=-1)
    assert math.degrees(mirrored.rad(2048)) == pytest.approx(10.0)
    assert math.degrees(mirrored.rad(2048 + 1024)) == pytest.approx(10.0 - 90.0)
    assert mirrored.pulses(math.radians(10.0 - 90.0)) == 3072


def test_velocity_unit() -> None:
    # 0.229 rev/min per unit (e-manual) = 0.229 * 2 pi / 60 = 0.0239808 rad/s. (The reference's §3.5 figure
    # 0.0239691 rad/s corresponds to 0.22889 rpm and is not what the e-manual states.)
    assert ct.PositionMapping().rad_s(1) == pytest.approx(0.0239808, rel=1e-5)
    assert ct.PositionMapping(direction=-1).rad_s(100) == pytest.approx(-2.39808, rel=1e-5)
    assert ct.PositionMapping().velocity_units(2.39808) == 100


@given(st.integers(0, 2**32 - 1))
def test_sign_extend_4_bytes_matches_struct(value: int) -> None:
    assert ct.sign_extend(value, 4) == struct.unpack("<i", struct.pack("<I", value))[0]


@given(st.integers(0, 2**16 - 1))
def test_sign_extend_2_bytes_matches_struct(value: int) -> None:
    assert ct.sign_extend(value, 2) == struct.unpack("<h", struct.pack("<H", value))[0]


@given(st.integers(-(2**31), 2**31 - 1))
def test_encode_decode_signed(value: int) -> None:
    data = ct.encode_unsigned(value, 4)
    assert bytes(data) == struct.pack("<i", value)
    assert ct.decode_signed(data, 0, 4) == value
    assert ct.GOAL_POSITION.decode(data) == value


def test_sdk_unsigned_minus_100() -> None:
    # The SDK's getData returns -100 as 4294967196 (reference §0.6).
    assert ct.sign_extend(4294967196, 4) == -100
    assert ct.PRESENT_VELOCITY.decode(ct.encode_unsigned(-100, 4)) == -100
    assert ct.HARDWARE_ERROR_STATUS.decode([0xFF]) == 255  # unsigned register stays unsigned


def test_hardware_error_bits() -> None:
    assert ct.decode_hardware_error(0) == ()
    assert ct.decode_hardware_error(0x20) == ("overload",)
    assert ct.decode_hardware_error(0x34) == ("overheating", "electrical shock", "overload")
    assert ct.decode_hardware_error(0x01 | 0x08) == ("input voltage", "motor encoder")
    assert ct.decode_hardware_error(0x02) == ("bit 1",)


def test_status_error_text() -> None:
    assert ct.describe_status_error(0x07) == "Access Error"
    assert ct.describe_status_error(0x84) == "Data Range Error, Alert (hardware error)"
    assert ct.describe_status_error(0) == "no error"


def test_watchdog_units() -> None:
    assert ct.watchdog_units(0.0) == 0
    assert ct.watchdog_units(0.1) == 5
    assert ct.watchdog_units(0.001) == 1
    assert ct.watchdog_units(2.54) == 127
    with pytest.raises(RobotConfigError, match="2540 ms"):
        ct.watchdog_units(3.0)


def test_return_delay_units() -> None:
    assert ct.return_delay_units(0) == 0
    assert ct.return_delay_units(500) == 250
    assert ct.return_delay_units(3) == 1
    assert ct.return_delay_units(1000) == 254


def test_baud_codes() -> None:
    xm = ct.MODELS["XM430-W350"]
    xl330 = ct.MODELS["XL330-M288"]
    assert ct.baud_code(xm, 57600) == 1
    assert ct.baud_code(xm, 1_000_000) == 3
    assert ct.baud_code(xm, 4_500_000) == 7
    assert ct.baud_code(xl330, 4_000_000) == 6
    with pytest.raises(RobotConfigError, match="XL330-M288 cannot run at 4500000 baud"):
        ct.baud_code(xl330, 4_500_000)
    assert ct.X_SERIES_BAUDS[0] == 9600 and ct.X_SERIES_BAUDS[-1] == 4_500_000


def test_model_table_consistent() -> None:
    assert set(ct.MODELS) == set(SERVO_MODELS)
    numbers = [m.model_number for m in ct.MODELS.values()]
    assert len(set(numbers)) == len(numbers)
    for model in ct.MODELS.values():
        assert ct.MODEL_NAMES[model.model_number] == model.name
        assert ct.model_by_number(model.model_number) is model
        assert model.url.startswith("https://emanual.robotis.com/")
    assert not ct.MODELS["XL430-W250"].supports_current_based_position
    assert ct.MODELS["XM430-W350"].supports_current_based_position
    assert ct.MODELS["XL330-M288"].shutdown_default == 0x35
    assert ct.MODELS["XM430-W350"].supports_fast_sync_read(45)
    assert not ct.MODELS["XL330-M288"].supports_fast_sync_read(45)
    assert ct.model_by_number(4242) is None
    assert ct.model_name(4242) == "unknown model 4242"


def test_present_block_is_contiguous() -> None:
    block = ct.PRESENT_VELOCITY_POSITION
    assert block.address == ct.PRESENT_VELOCITY.address == 128
    assert ct.PRESENT_POSITION.address == ct.PRESENT_VELOCITY.address + ct.PRESENT_VELOCITY.size
    assert block.size == ct.PRESENT_VELOCITY.size + ct.PRESENT_POSITION.size
    assert ct.GOAL_POSITION == ct.Register(116, 4)


def test_pulse_limits() -> None:
    assert ct.PositionMapping().pulse_limits(-math.pi / 2, math.pi / 2) == (1024, 3072)
    # A reversed servo swaps min and max.
    assert ct.PositionMapping(direction=-1).pulse_limits(-math.pi / 2, 0.0) == (2048, 3072)
    # +-pi rounds to 0 / 4096: clipped to the valid range.
    assert ct.PositionMapping().pulse_limits(-math.pi, math.pi) == (0, 4095)
    with pytest.raises(RobotConfigError, match="joints.elbow.limits"):
        ct.PositionMapping(offset_rad=1.0).pulse_limits(-3.0, 3.0, "elbow")


@pytest.mark.parametrize(
    ("baud", "rdt_us", "sr_ms", "fsr_ms"),
    [
        (1_000_000, 0, 1.54, 1.20),
        (4_000_000, 0, 0.385, 0.30),
        (1_000_000, 500, 4.54, 1.70),
        (57600, 0, 26.7, 20.8),
    ],
)
def test_wire_time_matches_reference_table(baud: int, rdt_us: int, sr_ms: float, fsr_ms: float) -> None:
    # Reference §4.2 (6 servos, 4-byte goal and 4-byte present position).
    sr = cycle_wire_time_s(6, baud, fast=False, return_delay_us=rdt_us, data_size=4)
    fsr = cycle_wire_time_s(6, baud, fast=True, return_delay_us=rdt_us, data_size=4)
    assert sr * 1000 == pytest.approx(sr_ms, rel=0.01)
    assert fsr * 1000 == pytest.approx(fsr_ms, rel=0.01)


def test_cycle_bytes_for_the_tick_block() -> None:
    # Brief §4.1 with 8 data bytes: SW 14+5N, SR 14+N, SR replies N*(11+8), FSR reply 8+N*(8+4).
    assert cycle_bytes(6, fast=False) == (44, 20, 114, 6)
    assert cycle_bytes(6, fast=True) == (44, 20, 80, 1)


@given(st.integers(-(2**31), 2**31 - 1), st.integers(-(2**31), 2**31 - 1))
def test_velocity_position_block(velocity: int, position: int) -> None:
    data = ct.encode_unsigned(velocity, 4) + ct.encode_unsigned(position, 4)
    assert ct.decode_velocity_position(data) == (velocity, position)
    assert ct.PRESENT_VELOCITY.decode(data, 0) == velocity
    assert ct.PRESENT_POSITION.decode(data, 4) == position
