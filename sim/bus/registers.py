"""The X-series control table as data: register items and per-model defaults (the emulator's own copy).

Sources: ROBOTIS e-manual X-series pages (``docs/en/dxl/x/xm430-w350.md``, ``xl430-w250.md``, ``xl330-m288.md``,
``xm540-w270.md``, ``xh430-w350.md``) as summarised in the project reference, section 3. The player's backend keeps
its own table (``player/backends/control_table.py``); the emulator is deliberately an independent implementation.
"""

from __future__ import annotations

from dataclasses import dataclass

#: Addresses below this are EEPROM: writable only while Torque Enable is 0.
EEPROM_END = 64
#: Size of the emulated memory (the last Indirect Data byte is 661).
MEMORY_SIZE = 662


@dataclass(frozen=True)
class Item:
    """One control-table item.

    Attributes:
        name: Snake-case name, e.g. ``goal_position``.
        address: First byte.
        size: 1, 2 or 4 bytes (little-endian).
        writable: False for read-only items.
        lower: Smallest value a write may carry (fixed range; configured limits are checked by the servo).
        upper: Largest value a write may carry.
        signed: Two's-complement value.
    """

    name: str
    address: int
    size: int
    writable: bool
    lower: int = 0
    upper: int = 0
    signed: bool = False

    @property
    def eeprom(self) -> bool:
        """True for EEPROM items (locked while torque is on)."""
        return self.address < EEPROM_END


@dataclass(frozen=True)
class ModelSpec:
    """Per-model constants and defaults that differ between X-series servos (reference section 3.2).

    Attributes:
        name: Model name, e.g. ``XM430-W350``.
        number: Model Number register value.
        firmware: Emulated firmware version (>= 45/46, so Fast Sync Read is supported).
        baud_max: Largest Baud Rate register value.
        temperature_limit: Temperature Limit default (deg C).
        max_voltage: Max Voltage Limit default (0.1 V).
        min_voltage: Min Voltage Limit default (0.1 V).
        voltage_range: Writable range of both voltage limits (0.1 V).
        current_limit: Current Limit default (unit ``current_unit_a``), or None when the model has no current
            sensing (XL430 reports Present Load in 0.1 % instead).
        current_unit_a: Present/Goal Current unit (A).
        velocity_limit: Velocity Limit default (0.229 rpm).
        velocity_limit_max: Largest Velocity Limit.
        velocity_gains: Velocity I, P defaults.
        position_gains: Position D, I, P defaults.
        shutdown: Shutdown default (bit mask over Hardware Error Status).
        stall_torque_nm: Stall torque at the nominal voltage (N m), for Present Load and the current model.
        stall_current_a: Stall current (A); torque constant = stall torque / stall current (a rough model).
        input_voltage: Emulated supply (0.1 V).
    """

    name: str
    number: int
    firmware: int
    baud_max: int
    temperature_limit: int
    max_voltage: int
    min_voltage: int
    voltage_range: tuple[int, int]
    current_limit: int | None
    current_unit_a: float
    velocity_limit: int
    velocity_limit_max: int
    velocity_gains: tuple[int, int]
    position_gains: tuple[int, int, int]
    shutdown: int
    stall_torque_nm: float
    stall_current_a: float
    input_voltage: int


# Stall torque/current from the ROBOTIS product pages (12 V; XL330 at 5 V); used only to turn simulated joint
# effort into a plausible Present Current.
MODELS: dict[str, ModelSpec] = {
    spec.name: spec
    for spec in (
        ModelSpec("XM430-W350", 1020, 48, 7, 80, 160, 95, (95, 160), 1193, 0.00269, 200, 1023,
                  (1920, 100), (0, 0, 800), 52, 4.1, 2.3, 120),
        ModelSpec("XL430-W250", 1060, 48, 7, 72, 140, 60, (60, 140), None, 0.00269, 265, 1023,
                  (1000, 100), (4000, 0, 640), 52, 1.5, 1.4, 111),
        ModelSpec("XL330-M288", 1200, 52, 6, 70, 70, 35, (31, 70), 1750, 0.001, 445, 2047,
                  (1600, 180), (0, 0, 400), 53, 0.52, 1.47, 50),
        ModelSpec("XM540-W270", 1120, 48, 7, 80, 160, 95, (95, 160), 2047, 0.00269, 128, 1023,
                  (1920, 100), (0, 0, 800), 52, 10.6, 4.4, 120),
        ModelSpec("XH430-W350", 1000, 48, 7, 80, 160, 95, (95, 160), 648, 0.00269, 130, 1023,
                  (1920, 100), (0, 0, 900), 52, 3.4, 1.3, 120),
    )
}  # fmt: skip

#: Baud Rate register value -> bit/s (reference section 3.4).
BAUD_RATES = {
    0: 9600,
    1: 57600,
    2: 115200,
    3: 1_000_000,
    4: 2_000_000,
    5: 3_000_000,
    6: 4_000_000,
    7: 4_500_000,
}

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


def items_for(model: ModelSpec) -> tuple[Item, ...]:
    """The control-table items of ``model``, sorted by address."""
    current = model.current_limit
    items = [
        Item("model_number", 0, 2, False),
        Item("model_information", 2, 4, False),
        Item("firmware_version", 6, 1, False),
        Item("id", 7, 1, True, 0, 252),
        Item("baud_rate", 8, 1, True, 0, model.baud_max),
        Item("return_delay_time", 9, 1, True, 0, 254),
        Item("drive_mode", 10, 1, True, 0, 15),
        Item("operating_mode", 11, 1, True, 0, 16),
        Item("secondary_id", 12, 1, True, 0, 255),
        Item("protocol_type", 13, 1, True, 2, 2),
        Item("homing_offset", 20, 4, True, -1_044_479, 1_044_479, signed=True),
        Item("moving_threshold", 24, 4, True, 0, 1023),
        Item("temperature_limit", 31, 1, True, 0, 100),
        Item("max_voltage_limit", 32, 2, True, *model.voltage_range),
        Item("min_voltage_limit", 34, 2, True, *model.voltage_range),
        Item("pwm_limit", 36, 2, True, 0, 885),
        Item("velocity_limit", 44, 4, True, 0, model.velocity_limit_max),
        Item("max_position_limit", 48, 4, True, 0, 4095),
        Item("min_position_limit", 52, 4, True, 0, 4095),
        Item("startup_configuration", 60, 1, True, 0, 3),
        Item("shutdown", 63, 1, True, 0, 255),
        Item("torque_enable", 64, 1, True, 0, 1),
        Item("led", 65, 1, True, 0, 1),
        Item("status_return_level", 68, 1, True, 0, 2),
        Item("registered_instruction", 69, 1, False),
        Item("hardware_error_status", 70, 1, False),
        Item("velocity_i_gain", 76, 2, True, 0, 16383),
        Item("velocity_p_gain", 78, 2, True, 0, 16383),
        Item("position_d_gain", 80, 2, True, 0, 16383),
        Item("position_i_gain", 82, 2, True, 0, 16383),
        Item("position_p_gain", 84, 2, True, 0, 16383),
        Item("feedforward_2nd_gain", 88, 2, True, 0, 16383),
        Item("feedforward_1st_gain", 90, 2, True, 0, 16383),
        Item("bus_watchdog", 98, 1, True, 0, 127),
        Item("goal_pwm", 100, 2, True, -885, 885, signed=True),
        Item("goal_velocity", 104, 4, True, -model.velocity_limit_max, model.velocity_limit_max, signed=True),
        Item("profile_acceleration", 108, 4, True, 0, 32767),
        Item("profile_velocity", 112, 4, True, 0, 32767),
        Item("goal_position", 116, 4, True, -1_048_575, 1_048_575, signed=True),
        Item("realtime_tick", 120, 2, False),
        Item("moving", 122, 1, False),
        Item("moving_status", 123, 1, False),
        Item("present_pwm", 124, 2, False, signed=True),
        Item("present_current", 126, 2, False, signed=True),
        Item("present_velocity", 128, 4, False, signed=True),
        Item("present_position", 132, 4, False, signed=True),
        Item("velocity_trajectory", 136, 4, False, signed=True),
        Item("position_trajectory", 140, 4, False, signed=True),
        Item("present_input_voltage", 144, 2, False),
        Item("present_temperature", 146, 1, False),
        Item("backup_ready", 147, 1, False),
    ]
    if current is not None:
        items.append(Item("current_limit", 38, 2, True, 0, current))
        items.append(Item("goal_current", 102, 2, True, -current, current, signed=True))
    if model.name == "XL330-M288":
        items.append(Item("pwm_slope", 62, 1, True, 1, 255))
    number = 1
    for address_base, data_base, count in indirect_blocks(model):
        for k in range(count):
            items.append(
                Item(f"indirect_address_{number + k}", address_base + 2 * k, 2, True, 64, MEMORY_SIZE - 1)
            )
            items.append(Item(f"indirect_data_{number + k}", data_base + k, 1, True, 0, 255))
        number += count
    return tuple(sorted(items, key=lambda item: item.address))


def indirect_blocks(model: ModelSpec) -> tuple[tuple[int, int, int], ...]:
    """``(first Indirect Address, first Indirect Data, count)`` blocks of ``model`` (reference section 3.1)."""
    if model.name == "XL330-M288":
        return (
            (168, 208, 20),
        )  # fw 52 table: Indirect Address 1-20 at 168-206, Indirect Data 1-20 at 208-227
    return ((168, 224, 28), (578, 634, 28))


def encode(item: Item, value: int) -> bytes:
    """Little-endian bytes of ``value`` for ``item`` (two's complement when signed)."""
    return (value % (1 << (8 * item.size))).to_bytes(item.size, "little")


def decode(item: Item, data: bytes) -> int:
    """The value of ``item`` held in ``data`` (``item.size`` bytes)."""
    value = int.from_bytes(data, "little")
    if item.signed and value >= 1 << (8 * item.size - 1):
        value -= 1 << (8 * item.size)
    return value


def defaults_for(model: ModelSpec) -> dict[str, int]:
    """Factory defaults of every writable and fixed item of ``model`` (RAM values as at power-on)."""
    vel_i, vel_p = model.velocity_gains
    pos_d, pos_i, pos_p = model.position_gains
    values = {
        "model_number": model.number,
        "firmware_version": model.firmware,
        "id": 1,
        "baud_rate": 1,
        "return_delay_time": 250,
        "drive_mode": 0,
        "operating_mode": 3,
        "secondary_id": 255,
        "protocol_type": 2,
        "moving_threshold": 10,
        "temperature_limit": model.temperature_limit,
        "max_voltage_limit": model.max_voltage,
        "min_voltage_limit": model.min_voltage,
        "pwm_limit": 885,
        "velocity_limit": model.velocity_limit,
        "max_position_limit": 4095,
        "min_position_limit": 0,
        "shutdown": model.shutdown,
        "status_return_level": 2,
        "velocity_i_gain": vel_i,
        "velocity_p_gain": vel_p,
        "position_d_gain": pos_d,
        "position_i_gain": pos_i,
        "position_p_gain": pos_p,
        "present_input_voltage": model.input_voltage,
        "present_temperature": 25,
    }
    if model.current_limit is not None:
        values["current_limit"] = model.current_limit
    if model.name == "XL330-M288":
        values["pwm_slope"] = 140
    number = 1
    for _, data_base, count in indirect_blocks(model):
        for k in range(count):
            values[f"indirect_address_{number + k}"] = data_base + k  # each points at its own data byte
        number += count
    return values
