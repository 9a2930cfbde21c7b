"""The X-series control table the emulator serves, declared once: every register's address, size and rules.

Sources: ROBOTIS e-manual X-series pages (``docs/en/dxl/x/xm430-w350.md``, ``xl430-w250.md``, ``xl330-m288.md``,
``xm540-w270.md``, ``xh430-w350.md``) as summarised in the project reference, section 3.1. The player's backend keeps
its own table (``player/backends/dynamixel/control_table.py``); the emulator is deliberately an independent
implementation. What differs between models (some defaults and ranges, which registers exist, the Indirect blocks)
lives in :mod:`sim.bus.models`; one servo's memory is :mod:`sim.bus.control_table`.

Registers are :class:`Register` constants of the namespace :class:`Reg` (``Reg.GOAL_POSITION``), so a misspelt
register is an attribute error that mypy reports, not a missing key at run time; :data:`REGISTERS` lists them.
The Indirect Address and Indirect Data registers are numbered arrays (56 of each on most models), declared as
:class:`IndirectBlock` ranges rather than one constant each.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import NamedTuple

#: Addresses below this are EEPROM: writable only while Torque Enable is 0 (reference section 3).
EEPROM_END = 64
#: Size of the emulated memory (the last Indirect Data byte is 661).
MEMORY_SIZE = 662


class Access(Enum):
    """Who may write a register."""

    R = "read-only"
    RW = "read-write"


class Area(Enum):
    """Where a register lives: EEPROM keeps its value across a reboot and is locked while torque is on."""

    EEPROM = "EEPROM"
    RAM = "RAM"


class ByModel(Enum):
    """The marker of a default or a range that differs between models (:mod:`sim.bus.models` gives it)."""

    BY_MODEL = "by model"


BY_MODEL = ByModel.BY_MODEL


@dataclass(frozen=True, eq=False)
class Register:
    """The facts of one register, as the e-manual's control table states them.

    Compared and hashed by identity: each register is one constant of :class:`Reg`, and the servo looks its values
    up by register on every packet and every physics step.

    Attributes:
        address: First byte.
        size: 1, 2 or 4 bytes (little-endian).
        access: Read-only or read-write.
        area: EEPROM or RAM.
        signed: Two's-complement value.
        default: Factory value at power-on, or :data:`BY_MODEL`.
        bounds: ``(lower, upper)`` a write may carry (the item's fixed range; configured limits such as Velocity
            Limit are the servo's rules), :data:`BY_MODEL`, or None for a read-only register.
        name: Snake-case name (``goal_position``): the constant's name in :class:`Reg`, lower-cased; the
            register's name on the emulator's control channel.
    """

    address: int
    size: int
    access: Access
    area: Area
    signed: bool = False
    default: int | ByModel = 0
    bounds: tuple[int, int] | ByModel | None = None
    name: str = field(default="", init=False)

    def __set_name__(self, owner: type, name: str) -> None:
        object.__setattr__(self, "name", name.lower())

    @property
    def writable(self) -> bool:
        """False for read-only registers."""
        return self.access is Access.RW

    @property
    def eeprom(self) -> bool:
        """True for EEPROM registers (locked while torque is on)."""
        return self.area is Area.EEPROM


R, RW = Access.R, Access.RW
EEPROM, RAM = Area.EEPROM, Area.RAM
_GAIN = (0, 16383)


class Reg:
    """The named registers of the X-series control table (reference section 3.1), in address order.

    A namespace of constants (``Reg.GOAL_POSITION``), not an Enum: on Python 3.11 an Enum member costs a slow
    class-attribute lookup, and these are read on every packet and physics step.
    """

    # address, size, access, area; signedness, default, writable range.
    MODEL_NUMBER = Register(0, 2, R, EEPROM, default=BY_MODEL)
    MODEL_INFORMATION = Register(2, 4, R, EEPROM)
    FIRMWARE_VERSION = Register(6, 1, R, EEPROM, default=BY_MODEL)
    ID = Register(7, 1, RW, EEPROM, default=1, bounds=(0, 252))
    BAUD_RATE = Register(8, 1, RW, EEPROM, default=1, bounds=BY_MODEL)  # 1 = 57600 bit/s
    RETURN_DELAY_TIME = Register(9, 1, RW, EEPROM, default=250, bounds=(0, 254))  # 2 us units: 500 us
    DRIVE_MODE = Register(10, 1, RW, EEPROM, bounds=(0, 15))
    OPERATING_MODE = Register(11, 1, RW, EEPROM, default=3, bounds=(0, 16))  # 3 = position
    SECONDARY_ID = Register(12, 1, RW, EEPROM, default=255, bounds=(0, 255))
    PROTOCOL_TYPE = Register(13, 1, RW, EEPROM, default=2, bounds=(2, 2))
    HOMING_OFFSET = Register(20, 4, RW, EEPROM, signed=True, bounds=(-1_044_479, 1_044_479))
    MOVING_THRESHOLD = Register(24, 4, RW, EEPROM, default=10, bounds=(0, 1023))
    TEMPERATURE_LIMIT = Register(31, 1, RW, EEPROM, default=BY_MODEL, bounds=(0, 100))
    MAX_VOLTAGE_LIMIT = Register(32, 2, RW, EEPROM, default=BY_MODEL, bounds=BY_MODEL)
    MIN_VOLTAGE_LIMIT = Register(34, 2, RW, EEPROM, default=BY_MODEL, bounds=BY_MODEL)
    PWM_LIMIT = Register(36, 2, RW, EEPROM, default=885, bounds=(0, 885))  # 885 = 100 %
    CURRENT_LIMIT = Register(38, 2, RW, EEPROM, default=BY_MODEL, bounds=BY_MODEL)
    VELOCITY_LIMIT = Register(44, 4, RW, EEPROM, default=BY_MODEL, bounds=BY_MODEL)
    MAX_POSITION_LIMIT = Register(48, 4, RW, EEPROM, default=4095, bounds=(0, 4095))
    MIN_POSITION_LIMIT = Register(52, 4, RW, EEPROM, bounds=(0, 4095))
    STARTUP_CONFIGURATION = Register(60, 1, RW, EEPROM, bounds=(0, 3))
    PWM_SLOPE = Register(62, 1, RW, EEPROM, default=BY_MODEL, bounds=(1, 255))
    SHUTDOWN = Register(63, 1, RW, EEPROM, default=BY_MODEL, bounds=(0, 255))
    TORQUE_ENABLE = Register(64, 1, RW, RAM, bounds=(0, 1))
    LED = Register(65, 1, RW, RAM, bounds=(0, 1))
    STATUS_RETURN_LEVEL = Register(68, 1, RW, RAM, default=2, bounds=(0, 2))
    REGISTERED_INSTRUCTION = Register(69, 1, R, RAM)
    HARDWARE_ERROR_STATUS = Register(70, 1, R, RAM)
    VELOCITY_I_GAIN = Register(76, 2, RW, RAM, default=BY_MODEL, bounds=_GAIN)
    VELOCITY_P_GAIN = Register(78, 2, RW, RAM, default=BY_MODEL, bounds=_GAIN)
    POSITION_D_GAIN = Register(80, 2, RW, RAM, default=BY_MODEL, bounds=_GAIN)
    POSITION_I_GAIN = Register(82, 2, RW, RAM, default=BY_MODEL, bounds=_GAIN)
    POSITION_P_GAIN = Register(84, 2, RW, RAM, default=BY_MODEL, bounds=_GAIN)
    FEEDFORWARD_2ND_GAIN = Register(88, 2, RW, RAM, bounds=_GAIN)
    FEEDFORWARD_1ST_GAIN = Register(90, 2, RW, RAM, bounds=_GAIN)
    BUS_WATCHDOG = Register(98, 1, RW, RAM, bounds=(0, 127))  # 20 ms units; reads 0xFF once tripped
    GOAL_PWM = Register(100, 2, RW, RAM, signed=True, bounds=(-885, 885))
    GOAL_CURRENT = Register(102, 2, RW, RAM, signed=True, bounds=BY_MODEL)
    GOAL_VELOCITY = Register(104, 4, RW, RAM, signed=True, bounds=BY_MODEL)
    PROFILE_ACCELERATION = Register(108, 4, RW, RAM, bounds=(0, 32767))
    PROFILE_VELOCITY = Register(112, 4, RW, RAM, bounds=(0, 32767))
    GOAL_POSITION = Register(116, 4, RW, RAM, signed=True, bounds=(-1_048_575, 1_048_575))
    REALTIME_TICK = Register(120, 2, R, RAM)
    MOVING = Register(122, 1, R, RAM)
    MOVING_STATUS = Register(123, 1, R, RAM)
    PRESENT_PWM = Register(124, 2, R, RAM, signed=True)
    PRESENT_CURRENT = Register(126, 2, R, RAM, signed=True)  # XL430: Present Load (0.1 %)
    PRESENT_VELOCITY = Register(128, 4, R, RAM, signed=True)
    PRESENT_POSITION = Register(132, 4, R, RAM, signed=True)
    VELOCITY_TRAJECTORY = Register(136, 4, R, RAM, signed=True)
    POSITION_TRAJECTORY = Register(140, 4, R, RAM, signed=True)
    PRESENT_INPUT_VOLTAGE = Register(144, 2, R, RAM, default=BY_MODEL)
    PRESENT_TEMPERATURE = Register(146, 1, R, RAM, default=25)
    BACKUP_READY = Register(147, 1, R, RAM)


#: Every named register, in address order.
REGISTERS: tuple[Register, ...] = tuple(
    sorted(
        (value for value in vars(Reg).values() if isinstance(value, Register)), key=lambda reg: reg.address
    )
)


class IndirectBlock(NamedTuple):
    """A run of Indirect Address registers (2 bytes, RW, RAM) and the Indirect Data bytes they point for.

    Indirect Data ``k`` stands for the byte whose address Indirect Address ``k`` holds (factory default: the
    Indirect Data byte's own address); valid targets are RAM addresses (reference section 3.1).

    Attributes:
        first_number: Number of the block's first pair (1 or 29).
        address_base: Address of its first Indirect Address register.
        data_base: Address of its first Indirect Data byte.
        pairs: Indirect Address / Indirect Data pairs in the block.
    """

    first_number: int
    address_base: int
    data_base: int
    pairs: int


#: X430/X540: Indirect Address 1-28 at 168-222 with Indirect Data 1-28 at 224-251, and 29-56 at 578-632 / 634-661.
X430_INDIRECT = (IndirectBlock(1, 168, 224, 28), IndirectBlock(29, 578, 634, 28))
#: XL330-M288 (fw 52 table): Indirect Address 1-20 at 168-206, Indirect Data 1-20 at 208-227.
XL330_INDIRECT = (IndirectBlock(1, 168, 208, 20),)

# Hardware Error Status (70) bits (reference section 5).
HW_INPUT_VOLTAGE = 0x01
HW_OVERHEATING = 0x04
HW_MOTOR_ENCODER = 0x08
HW_ELECTRICAL_SHOCK = 0x10
HW_OVERLOAD = 0x20
HARDWARE_ERROR_BITS = {
    "input_voltage": HW_INPUT_VOLTAGE,
    "overheating": HW_OVERHEATING,
    "motor_encoder": HW_MOTOR_ENCODER,
    "electrical_shock": HW_ELECTRICAL_SHOCK,
    "overload": HW_OVERLOAD,
}
