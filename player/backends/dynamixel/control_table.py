"""The Dynamixel X-series control table as data, and the only place pulses and servo units meet radians.

Registers are typed constants (``GOAL_POSITION = Register(116, 4)``); per-model differences (model numbers, baud
codes, the firmware that brought Fast Sync Read, the current unit, the Shutdown default, the indirect block) live
in :data:`MODELS`. Addresses and units are from the ROBOTIS e-manual (Protocol 2.0 X-series control table,
https://emanual.robotis.com/docs/en/dxl/x/xm430-w350/#control-table and the sibling pages linked per model).

Position convention: 4096 pulses per turn and 2048 pulses = servo angle 0 rad, so a joint reads
``joint_rad = direction * (pulses - 2048) * 2*pi/4096 + offset_rad`` (:class:`PositionMapping`).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

from player.errors import RobotConfigError

EMANUAL = "https://emanual.robotis.com/docs/en/dxl/x/"


@dataclass(frozen=True)
class Register:
    """One control-table item: where it is and how many bytes it takes.

    Attributes:
        address: Byte address in the control table.
        size: Size in bytes (1, 2 or 4; 8 for the present velocity + position block read per tick).
        name: The e-manual's name, for messages (not part of equality).
        signed: Whether the value is two's complement (positions, velocities, currents).
    """

    address: int
    size: int
    name: str = field(default="", compare=False)
    signed: bool = field(default=False, compare=False)

    def decode(self, data: Sequence[int], offset: int = 0) -> int:
        """The value of this register in ``data`` (little-endian bytes starting at ``offset``)."""
        return int.from_bytes(bytes(data[offset : offset + self.size]), "little", signed=self.signed)


# EEPROM area (writable only with Torque Enable = 0; values persist across power cycles).
MODEL_NUMBER = Register(0, 2, "Model Number")
FIRMWARE_VERSION = Register(6, 1, "Firmware Version")
ID = Register(7, 1, "ID")
BAUD_RATE = Register(8, 1, "Baud Rate")
RETURN_DELAY_TIME = Register(9, 1, "Return Delay Time")
DRIVE_MODE = Register(10, 1, "Drive Mode")
OPERATING_MODE = Register(11, 1, "Operating Mode")
HOMING_OFFSET = Register(20, 4, "Homing Offset", signed=True)
TEMPERATURE_LIMIT = Register(31, 1, "Temperature Limit")
CURRENT_LIMIT = Register(38, 2, "Current Limit")
VELOCITY_LIMIT = Register(44, 4, "Velocity Limit")
MAX_POSITION_LIMIT = Register(48, 4, "Max Position Limit")
MIN_POSITION_LIMIT = Register(52, 4, "Min Position Limit")
SHUTDOWN = Register(63, 1, "Shutdown")
# RAM area (reset at power-up).
TORQUE_ENABLE = Register(64, 1, "Torque Enable")
LED = Register(65, 1, "LED")
STATUS_RETURN_LEVEL = Register(68, 1, "Status Return Level")
HARDWARE_ERROR_STATUS = Register(70, 1, "Hardware Error Status")
BUS_WATCHDOG = Register(98, 1, "Bus Watchdog")
GOAL_CURRENT = Register(102, 2, "Goal Current", signed=True)
PROFILE_ACCELERATION = Register(108, 4, "Profile Acceleration")
PROFILE_VELOCITY = Register(112, 4, "Profile Velocity")
GOAL_POSITION = Register(116, 4, "Goal Position", signed=True)
MOVING = Register(122, 1, "Moving")  # 1 while |velocity| > Moving Threshold or a profile runs
PRESENT_CURRENT = Register(126, 2, "Present Current", signed=True)  # XL430: Present Load (0.1 %)
PRESENT_VELOCITY = Register(128, 4, "Present Velocity", signed=True)
PRESENT_POSITION = Register(132, 4, "Present Position", signed=True)
PRESENT_INPUT_VOLTAGE = Register(144, 2, "Present Input Voltage")
PRESENT_TEMPERATURE = Register(146, 1, "Present Temperature")
#: Present Velocity (128, 4 bytes) followed by Present Position (132, 4 bytes): the block read every tick.
PRESENT_VELOCITY_POSITION = Register(128, 8, "Present Velocity + Present Position")

#: Status Return Level (68) = 2: status packets for every instruction (0: ping only, 1: ping and read).
STATUS_RETURN_ALL = 2

# Operating Mode (11) values (EM control_table_opmode_six_2).
OPERATING_MODE_CURRENT = 0
OPERATING_MODE_VELOCITY = 1
OPERATING_MODE_POSITION = 3
OPERATING_MODE_EXTENDED_POSITION = 4
OPERATING_MODE_CURRENT_BASED_POSITION = 5
OPERATING_MODE_PWM = 16

#: Drive Mode (10) = 0: normal direction, velocity-based profile, no torque-on-by-goal. Direction is applied
#: in software (:class:`PositionMapping`) so the servo's own sense never doubles it.
DRIVE_MODE_DEFAULT = 0

PULSES_PER_TURN = 4096
CENTER_PULSES = 2048
#: Valid Goal Position range in position mode (3).
POSITION_MODE_PULSES = (0, 4095)
RAD_PER_PULSE = 2.0 * math.pi / PULSES_PER_TURN
#: Present Velocity unit: 0.229 rev/min.
RAD_S_PER_VELOCITY_UNIT = 0.229 * 2.0 * math.pi / 60.0
#: Bus Watchdog unit: 20 ms; 1..127 arms it (20-2540 ms), 0 disarms; reads back 0xFF (-1) once tripped.
WATCHDOG_UNIT_S = 0.020
WATCHDOG_MAX_UNITS = 127
WATCHDOG_TRIPPED = 0xFF
#: Return Delay Time unit: 2 us; 0..254.
RETURN_DELAY_UNIT_US = 2
RETURN_DELAY_MAX_UNITS = 254

#: Hardware Error Status (70) bits, shared by the Shutdown (63) mask (EM control_table_hardware_error_status).
HARDWARE_ERROR_BITS: Mapping[int, str] = MappingProxyType(
    {
        0: "input voltage",
        2: "overheating",
        3: "motor encoder",
        4: "electrical shock",
        5: "overload",
    }
)

#: Status packet error byte: bit 7 = Alert (the servo has a hardware error; read register 70).
STATUS_ALERT_BIT = 0x80
#: Status packet error numbers (bits 0-6), Protocol 2.0 (EM protocol2 "Error").
STATUS_ERRORS: Mapping[int, str] = MappingProxyType(
    {
        1: "Result Fail",
        2: "Instruction Error",
        3: "CRC Error",
        4: "Data Range Error",
        5: "Data Length Error",
        6: "Data Limit Error",
        7: "Access Error",
    }
)

_BAUD_X430 = MappingProxyType(
    {
        9600: 0,
        57600: 1,
        115200: 2,
        1_000_000: 3,
        2_000_000: 4,
        3_000_000: 5,
        4_000_000: 6,
        4_500_000: 7,
    }
)
_BAUD_X330 = MappingProxyType({baud: code for baud, code in _BAUD_X430.items() if code <= 6})


@dataclass(frozen=True)
class ServoModel:
    """What differs between X-series models (EM model pages, linked by ``url``).

    Attributes:
        name: Model name as written in robot files.
        model_number: Value of the Model Number register (0).
        baud_codes: Baud rate (bit/s) -> Baud Rate register (8) value.
        fast_sync_read_firmware: Lowest firmware version answering Fast Sync Read (0x8A).
        current_unit_ma: Present/Goal Current unit (mA), or None when the model has no current sensing.
        operating_modes: Operating Mode values the model accepts.
        shutdown_default: Factory Shutdown (63) mask.
        indirect_address: Address of Indirect Address 1.
        indirect_data: Address of Indirect Data 1.
        velocity_limit_default: Factory Velocity Limit (44) in 0.229 rpm units.
        url: The e-manual page.
    """

    name: str
    model_number: int
    baud_codes: Mapping[int, int]
    fast_sync_read_firmware: int
    current_unit_ma: float | None
    operating_modes: tuple[int, ...]
    shutdown_default: int
    indirect_address: int
    indirect_data: int
    velocity_limit_default: int
    url: str

    @property
    def supports_current_based_position(self) -> bool:
        """Whether Operating Mode 5 (current-based position, used for compliant joints) exists."""
        return OPERATING_MODE_CURRENT_BASED_POSITION in self.operating_modes

    def supports_fast_sync_read(self, firmware: int) -> bool:
        """Whether a servo of this model with ``firmware`` answers Fast Sync Read."""
        return firmware >= self.fast_sync_read_firmware


_ALL_MODES = (0, 1, 3, 4, 5, 16)

# fmt: off
#: Supported models by name (the names :data:`player.robot.SERVO_MODELS` accepts).
MODELS: Mapping[str, ServoModel] = MappingProxyType(
    {
        m.name: m
        for m in (
            ServoModel("XM430-W350", 1020, _BAUD_X430, 45, 2.69, _ALL_MODES, 0x34, 168, 224, 200, EMANUAL + "xm430-w350/"),
            ServoModel("XL430-W250", 1060, _BAUD_X430, 45, None, (1, 3, 4, 16), 0x34, 168, 224, 265, EMANUAL + "xl430-w250/"),
            # XL330-M288 (fw 52 table): Indirect Address 1-20 at 168, Indirect Data 1-20 at 208.
            ServoModel("XL330-M288", 1200, _BAUD_X330, 46, 1.0, _ALL_MODES, 0x35, 168, 208, 445, EMANUAL + "xl330-m288/"),
            ServoModel("XM540-W270", 1120, _BAUD_X430, 45, 2.69, _ALL_MODES, 0x34, 168, 224, 128, EMANUAL + "xm540-w270/"),
            ServoModel("XH430-W350", 1000, _BAUD_X430, 45, 2.69, _ALL_MODES, 0x34, 168, 224, 130, EMANUAL + "xh430-w350/"),
        )
    }
)
# fmt: on

#: Model numbers of other Dynamixels, so that ``player scan`` can name what it finds
#: (SDK dynamixel_easy_sdk/control_table/dynamixel.model).
MODEL_NAMES: Mapping[int, str] = MappingProxyType(
    {
        30: "MX-28(2.0)",
        311: "MX-64(2.0)",
        321: "MX-106(2.0)",
        350: "XL-320",
        1000: "XH430-W350",
        1001: "XD430-T350",
        1010: "XH430-W210",
        1020: "XM430-W350",
        1030: "XM430-W210",
        1040: "XH430-V350",
        1050: "XH430-V210",
        1060: "XL430-W250",
        1070: "XC430-W150",
        1080: "XC430-W240",
        1090: "2XL430-W250",
        1100: "XH540-W270",
        1110: "XH540-W150",
        1120: "XM540-W270",
        1130: "XM540-W150",
        1140: "XH540-V270",
        1150: "XH540-V150",
        1160: "2XC430-W250",
        1170: "XW540-T260",
        1180: "XW540-T140",
        1190: "XL330-M077",
        1200: "XL330-M288",
        1210: "XC330-T181",
        1220: "XC330-T288",
        1230: "XC330-M181",
        1240: "XC330-M288",
        1270: "XW430-T333",
        1310: "XW540-H260",
    }
)

#: Every baud rate an X-series servo can be set to, slowest first (what a scan with every baud rate tries).
X_SERIES_BAUDS: tuple[int, ...] = tuple(sorted(_BAUD_X430))


def model_name(model_number: int) -> str:
    """A human name for a Model Number register value (``"unknown model 1234"`` when not in the table)."""
    return MODEL_NAMES.get(model_number, f"unknown model {model_number}")


def model_by_number(model_number: int) -> ServoModel | None:
    """The supported model with this Model Number, or None."""
    for model in MODELS.values():
        if model.model_number == model_number:
            return model
    return None


def sign_extend(value: int, size: int) -> int:
    """Interpret an unsigned ``size``-byte register value as two's complement (the SDK returns unsigned ints).

    >>> sign_extend(4294967196, 4)
    -100
    """
    bits = 8 * size
    value &= (1 << bits) - 1
    return value - (1 << bits) if value >> (bits - 1) else value


def decode_signed(data: Sequence[int], offset: int, size: int) -> int:
    """Little-endian two's-complement value of ``size`` bytes of ``data`` starting at ``offset``."""
    return int.from_bytes(bytes(data[offset : offset + size]), "little", signed=True)


_VELOCITY_POSITION = struct.Struct("<ii")


def decode_velocity_position(data: Sequence[int]) -> tuple[int, int]:
    """Present Velocity and Present Position (signed) from the 8-byte block at address 128 (the per-tick read)."""
    velocity, position = _VELOCITY_POSITION.unpack(bytes(data))
    return velocity, position


def encode_unsigned(value: int, size: int) -> list[int]:
    """Little-endian bytes of ``value`` (negative values as two's complement), as the SDK's group writers take."""
    return list((value & ((1 << (8 * size)) - 1)).to_bytes(size, "little"))


def decode_hardware_error(status: int) -> tuple[str, ...]:
    """Names of the bits set in a Hardware Error Status (70) value; unknown bits as ``"bit N"``."""
    return tuple(HARDWARE_ERROR_BITS.get(bit, f"bit {bit}") for bit in range(8) if status >> bit & 1)


def describe_status_error(error: int) -> str:
    """Text for a status packet error byte (error number, plus the Alert flag)."""
    parts = []
    number = error & 0x7F
    if number:
        parts.append(STATUS_ERRORS.get(number, f"error number {number}"))
    if error & STATUS_ALERT_BIT:
        parts.append("Alert (hardware error)")
    return ", ".join(parts) or "no error"


def watchdog_units(seconds: float) -> int:
    """Bus Watchdog (98) value for a period in seconds (0 disarms; otherwise rounded to 20 ms, at least 20 ms).

    Raises:
        RobotConfigError: When the period is longer than the servo allows (2.54 s).
    """
    if seconds <= 0.0:
        return 0
    units = max(1, round(seconds / WATCHDOG_UNIT_S))
    if units > WATCHDOG_MAX_UNITS:
        raise RobotConfigError(
            f"bus watchdog {seconds * 1000:g} ms is longer than the servos allow "
            f"({WATCHDOG_MAX_UNITS * WATCHDOG_UNIT_S * 1000:g} ms)",
            field="bus.watchdog_ms",
        )
    return units


def return_delay_units(microseconds: int) -> int:
    """Return Delay Time (9) value for a delay in microseconds (2 us per unit, rounded down, at most 254)."""
    return min(RETURN_DELAY_MAX_UNITS, max(0, microseconds // RETURN_DELAY_UNIT_US))


def baud_code(model: ServoModel, baud: int) -> int:
    """Baud Rate (8) register value for ``baud`` on ``model``.

    Raises:
        RobotConfigError: When the model cannot run at that rate (the message lists the rates it can).
    """
    if baud not in model.baud_codes:
        valid = ", ".join(str(b) for b in model.baud_codes)
        raise RobotConfigError(
            f"{model.name} cannot run at {baud} baud; expected one of: {valid}", field="bus.baud"
        )
    return model.baud_codes[baud]


@dataclass(frozen=True)
class PositionMapping:
    """How one joint's radians map to its servo's pulses: offset, direction and the position-mode range.

    ``joint = direction * (pulses - 2048) * 2*pi/4096 / scale + offset``, hence
    ``pulses = 2048 + direction * scale * (joint - offset) * 4096/(2*pi)`` (``direction`` is +1 or -1). The joint
    is in its SI unit: radians, or metres for a slide joint (then ``scale`` is servo radians per metre).

    Attributes:
        offset_rad: Joint position at servo angle 0 (2048 pulses), rad (m for a slide joint).
        direction: +1, or -1 when the servo turns the other way.
        scale: Servo radians per joint unit (a gear or belt ratio, a lead screw); 1 on the joint's axis.
    """

    offset_rad: float = 0.0
    direction: int = 1
    scale: float = 1.0

    def pulses(self, joint_rad: float) -> int:
        """Goal Position (pulses, rounded to the nearest) for a joint position."""
        return CENTER_PULSES + round(
            self.direction * self.scale * (joint_rad - self.offset_rad) / RAD_PER_PULSE
        )

    def rad(self, pulses: int) -> float:
        """Joint position for a (sign-extended) Present Position."""
        return self.direction * (pulses - CENTER_PULSES) * RAD_PER_PULSE / self.scale + self.offset_rad

    def rad_s(self, velocity_units: int) -> float:
        """Joint velocity for a (sign-extended) Present Velocity."""
        return self.direction * velocity_units * RAD_S_PER_VELOCITY_UNIT / self.scale

    def velocity_units(self, joint_rad_s: float) -> int:
        """Velocity register value (0.229 rpm units, rounded) for a joint velocity."""
        return round(self.direction * self.scale * joint_rad_s / RAD_S_PER_VELOCITY_UNIT)

    def pulse_limits(
        self,
        lower_rad: float,
        upper_rad: float,
        joint: str = "",
        unit: tuple[str, float] = ("deg", math.pi / 180),
    ) -> tuple[int, int]:
        """Min and Max Position Limit (pulses) for the joint limits.

        A reversed servo swaps them. Limits may overshoot the position-mode range by one pulse (rounding of
        +-pi); beyond that the joint cannot be driven in position mode.

        Args:
            lower_rad: Lower limit (rad, m for a slide).
            upper_rad: Upper limit.
            joint: The joint's name, for the message.
            unit: The robot file's unit for the joint and its SI size (``("mm", 0.001)``), for the message.

        Raises:
            RobotConfigError: When the limits map outside 0..4095 pulses; the message says which
                ``servo.offset`` would centre them, or that they span more than the servo's travel.
        """
        a, b = self.pulses(lower_rad), self.pulses(upper_rad)
        low, high = min(a, b), max(a, b)
        lo_valid, hi_valid = POSITION_MODE_PULSES
        if low < lo_valid - 1 or high > hi_valid + 1:
            name, size = unit
            travel = (hi_valid - lo_valid) * RAD_PER_PULSE / self.scale  # joint units the servo's turn covers
            if upper_rad - lower_rad <= travel:
                centre = 0.5 * (lower_rad + upper_rad)
                fix = f"servo.offset: {centre / size:.4g} {name} centres them in the servo's travel"
            else:
                fix = (
                    f"they span more than the servo's one-turn travel ({travel / size:.4g} {name}): narrow them, "
                    "or change servo.scale"
                )
            raise RobotConfigError(
                f"limits [{lower_rad / size:.4g}, {upper_rad / size:.4g}] {name} map to pulses "
                f"[{low}, {high}], outside the one-turn position mode range [{lo_valid}, {hi_valid}]; {fix}",
                field=f"joints.{joint}.limits" if joint else None,
            )
        return max(low, lo_valid), min(high, hi_valid)
