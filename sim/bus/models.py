"""What differs between the emulated X-series models: constants, factory defaults, ranges and which registers exist.

Sources: the e-manual model pages as summarised in the project reference, sections 3.2 (defaults), 3.3 (model
numbers) and 3.4 (baud rates). The registers themselves are declared once in :mod:`sim.bus.registers`; this module
fills in what they mark :data:`~sim.bus.registers.BY_MODEL`.
"""

from __future__ import annotations

from dataclasses import dataclass

from sim.bus.registers import REGISTERS, X430_INDIRECT, XL330_INDIRECT, IndirectBlock, Reg, Register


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
            sensing (XL430 reports Present Load in 0.1 % instead, and has no Current Limit nor Goal Current).
        current_unit_a: Present/Goal Current unit (A).
        velocity_limit: Velocity Limit default (0.229 rpm).
        velocity_limit_max: Largest Velocity Limit.
        velocity_gains: Velocity I, P defaults.
        position_gains: Position D, I, P defaults.
        shutdown: Shutdown default (bit mask over Hardware Error Status).
        stall_torque_nm: Stall torque at the nominal voltage (N m), for Present Load and the current model.
        stall_current_a: Stall current (A); torque constant = stall torque / stall current (a rough model).
        input_voltage: Emulated supply (0.1 V).
        pwm_slope: PWM Slope default, or None for a model without the register (only X330 has it).
        indirect: The model's Indirect Address / Indirect Data blocks.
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
    pwm_slope: int | None = None
    indirect: tuple[IndirectBlock, ...] = X430_INDIRECT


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
                  (1600, 180), (0, 0, 400), 53, 0.52, 1.47, 50, pwm_slope=140, indirect=XL330_INDIRECT),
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


def model_registers(model: ModelSpec) -> tuple[Register, ...]:
    """The named registers ``model`` has, in address order."""
    missing = set()
    if model.current_limit is None:
        missing |= {Reg.CURRENT_LIMIT, Reg.GOAL_CURRENT}
    if model.pwm_slope is None:
        missing.add(Reg.PWM_SLOPE)
    return tuple(reg for reg in REGISTERS if reg not in missing)


def model_defaults(model: ModelSpec) -> dict[Register, int]:
    """The factory values of ``model`` for the registers declared with a default by model."""
    vel_i, vel_p = model.velocity_gains
    pos_d, pos_i, pos_p = model.position_gains
    values = {
        Reg.MODEL_NUMBER: model.number,
        Reg.FIRMWARE_VERSION: model.firmware,
        Reg.TEMPERATURE_LIMIT: model.temperature_limit,
        Reg.MAX_VOLTAGE_LIMIT: model.max_voltage,
        Reg.MIN_VOLTAGE_LIMIT: model.min_voltage,
        Reg.VELOCITY_LIMIT: model.velocity_limit,
        Reg.SHUTDOWN: model.shutdown,
        Reg.VELOCITY_I_GAIN: vel_i,
        Reg.VELOCITY_P_GAIN: vel_p,
        Reg.POSITION_D_GAIN: pos_d,
        Reg.POSITION_I_GAIN: pos_i,
        Reg.POSITION_P_GAIN: pos_p,
        Reg.PRESENT_INPUT_VOLTAGE: model.input_voltage,
    }
    if model.current_limit is not None:
        values[Reg.CURRENT_LIMIT] = model.current_limit
    if model.pwm_slope is not None:
        values[Reg.PWM_SLOPE] = model.pwm_slope
    return values


def model_bounds(model: ModelSpec) -> dict[Register, tuple[int, int]]:
    """The writable ranges of ``model`` for the registers declared with a range by model."""
    bounds = {
        Reg.BAUD_RATE: (0, model.baud_max),
        Reg.MAX_VOLTAGE_LIMIT: model.voltage_range,
        Reg.MIN_VOLTAGE_LIMIT: model.voltage_range,
        Reg.VELOCITY_LIMIT: (0, model.velocity_limit_max),
        Reg.GOAL_VELOCITY: (-model.velocity_limit_max, model.velocity_limit_max),
    }
    if model.current_limit is not None:
        bounds[Reg.CURRENT_LIMIT] = (0, model.current_limit)
        bounds[Reg.GOAL_CURRENT] = (-model.current_limit, model.current_limit)
    return bounds
