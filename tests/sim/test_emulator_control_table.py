"""The emulator's typed control table against two independent oracles, and every writable item through packets.

Oracles: a table typed here from the project reference (section 3.1, the e-manual's X-series control table), and
the control tables the Dynamixel SDK ships for its easy API (``dynamixel_easy_sdk/control_table/*.model``). The
packet round trip goes through the real SDK's Protocol 2.0 packet handler, on an in-memory port wired to the
emulated bus (no pty, no timing).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from dynamixel_sdk import COMM_SUCCESS, PacketHandler

from sim.bus import packet as pk
from sim.bus.bus import Bus
from sim.bus.control_table import Item, items_for
from sim.bus.models import MODELS, ModelSpec, model_registers
from sim.bus.registers import BY_MODEL, REGISTERS, Access, Area, Reg
from sim.bus.servo import Servo

# name: (address, size, access), typed from the reference, section 3.1 (every item it lists but the numbered
# Indirect arrays, which are checked below).
REFERENCE = {
    "model_number": (0, 2, "R"),
    "model_information": (2, 4, "R"),
    "firmware_version": (6, 1, "R"),
    "id": (7, 1, "RW"),
    "baud_rate": (8, 1, "RW"),
    "return_delay_time": (9, 1, "RW"),
    "drive_mode": (10, 1, "RW"),
    "operating_mode": (11, 1, "RW"),
    "secondary_id": (12, 1, "RW"),
    "protocol_type": (13, 1, "RW"),
    "homing_offset": (20, 4, "RW"),
    "moving_threshold": (24, 4, "RW"),
    "temperature_limit": (31, 1, "RW"),
    "max_voltage_limit": (32, 2, "RW"),
    "min_voltage_limit": (34, 2, "RW"),
    "pwm_limit": (36, 2, "RW"),
    "current_limit": (38, 2, "RW"),
    "acceleration_limit": (40, 4, "RW"),
    "velocity_limit": (44, 4, "RW"),
    "max_position_limit": (48, 4, "RW"),
    "min_position_limit": (52, 4, "RW"),
    "external_port_mode_1": (56, 1, "RW"),
    "external_port_mode_2": (57, 1, "RW"),
    "external_port_mode_3": (58, 1, "RW"),
    "startup_configuration": (60, 1, "RW"),
    "pwm_slope": (62, 1, "RW"),
    "shutdown": (63, 1, "RW"),
    "torque_enable": (64, 1, "RW"),
    "led": (65, 1, "RW"),
    "status_return_level": (68, 1, "RW"),
    "registered_instruction": (69, 1, "R"),
    "hardware_error_status": (70, 1, "R"),
    "velocity_i_gain": (76, 2, "RW"),
    "velocity_p_gain": (78, 2, "RW"),
    "position_d_gain": (80, 2, "RW"),
    "position_i_gain": (82, 2, "RW"),
    "position_p_gain": (84, 2, "RW"),
    "feedforward_2nd_gain": (88, 2, "RW"),
    "feedforward_1st_gain": (90, 2, "RW"),
    "bus_watchdog": (98, 1, "RW"),
    "goal_pwm": (100, 2, "RW"),
    "goal_current": (102, 2, "RW"),
    "goal_velocity": (104, 4, "RW"),
    "profile_acceleration": (108, 4, "RW"),
    "profile_velocity": (112, 4, "RW"),
    "goal_position": (116, 4, "RW"),
    "realtime_tick": (120, 2, "R"),
    "moving": (122, 1, "R"),
    "moving_status": (123, 1, "R"),
    "present_pwm": (124, 2, "R"),
    "present_current": (126, 2, "R"),
    "present_velocity": (128, 4, "R"),
    "present_position": (132, 4, "R"),
    "velocity_trajectory": (136, 4, "R"),
    "position_trajectory": (140, 4, "R"),
    "present_input_voltage": (144, 2, "R"),
    "present_temperature": (146, 1, "R"),
    "backup_ready": (147, 1, "R"),
    "external_port_data_1": (152, 2, "RW"),
    "external_port_data_2": (154, 2, "RW"),
    "external_port_data_3": (156, 2, "RW"),
}
#: Reference items the emulator does not serve: Acceleration Limit is on old firmware pages only, the External
#: Ports are X540-only hardware.
NOT_EMULATED = {
    "acceleration_limit",
    *(f"external_port_{kind}_{n}" for kind in ("mode", "data") for n in (1, 2, 3)),
}
#: Values the reference gives a sign (a +- range, or "signed").
SIGNED = {"homing_offset", "goal_pwm", "goal_current", "goal_velocity", "goal_position"}
SIGNED |= {"present_velocity", "present_position"}
#: Indirect blocks of the reference: (first number, first Indirect Address, first Indirect Data, count).
INDIRECT = {"X430": ((1, 168, 224, 28), (29, 578, 634, 28)), "XL330-M288": ((1, 168, 208, 20),)}
#: Reference section 3.2: per-model defaults.
MODEL_DEFAULTS = {
    "XM430-W350": {"model_number": 1020, "temperature_limit": 80, "max_voltage_limit": 160,
                   "min_voltage_limit": 95, "current_limit": 1193, "velocity_limit": 200, "velocity_i_gain": 1920,
                   "velocity_p_gain": 100, "position_d_gain": 0, "position_i_gain": 0, "position_p_gain": 800,
                   "shutdown": 52},
    "XL430-W250": {"model_number": 1060, "temperature_limit": 72, "max_voltage_limit": 140,
                   "min_voltage_limit": 60, "velocity_limit": 265, "velocity_i_gain": 1000, "velocity_p_gain": 100,
                   "position_d_gain": 4000, "position_i_gain": 0, "position_p_gain": 640, "shutdown": 52},
    "XL330-M288": {"model_number": 1200, "temperature_limit": 70, "max_voltage_limit": 70,
                   "min_voltage_limit": 35, "current_limit": 1750, "velocity_limit": 445, "velocity_i_gain": 1600,
                   "velocity_p_gain": 180, "position_d_gain": 0, "position_i_gain": 0, "position_p_gain": 400,
                   "shutdown": 53, "pwm_slope": 140},
    "XM540-W270": {"model_number": 1120, "temperature_limit": 80, "max_voltage_limit": 160,
                   "min_voltage_limit": 95, "current_limit": 2047, "velocity_limit": 128, "velocity_i_gain": 1920,
                   "velocity_p_gain": 100, "position_d_gain": 0, "position_i_gain": 0, "position_p_gain": 800,
                   "shutdown": 52},
    "XH430-W350": {"model_number": 1000, "temperature_limit": 80, "max_voltage_limit": 160,
                   "min_voltage_limit": 95, "current_limit": 648, "velocity_limit": 130, "velocity_i_gain": 1920,
                   "velocity_p_gain": 100, "position_d_gain": 0, "position_i_gain": 0, "position_p_gain": 900,
                   "shutdown": 52},
}  # fmt: skip
#: Defaults the reference states for every model.
COMMON_DEFAULTS = {"id": 1, "baud_rate": 1, "return_delay_time": 250, "operating_mode": 3, "secondary_id": 255,
                   "protocol_type": 2, "moving_threshold": 10, "status_return_level": 2}  # fmt: skip
#: The SDK's file of each emulated model (XL330: the firmware 52 table, the emulated firmware).
SDK_MODEL_FILES = {
    "XM430-W350": "xm430_w350.model",
    "XL430-W250": "xl430_w250.model",
    "XL330-M288": "xl330_m288_fw52.model",
    "XM540-W270": "xm540_w270.model",
    "XH430-W350": "xh430_w350.model",
}
#: The SDK's item names that are not ours spelt with spaces.
SDK_NAMES = {"Secondary(Shadow) ID": "secondary_id", "Present Load": "present_current"}


def test_every_named_register_has_the_address_size_and_access_of_the_reference() -> None:
    served = {reg.name for reg in REGISTERS}
    assert len(served) == len(REGISTERS) == len([name for name in vars(Reg) if name.isupper()])
    assert served == set(REFERENCE) - NOT_EMULATED
    for reg in REGISTERS:
        assert getattr(Reg, reg.name.upper()) is reg
        address, size, access = REFERENCE[reg.name]
        assert (reg.address, reg.size, reg.access) == (address, size, Access[access]), reg
        assert (reg.area is Area.EEPROM) == (address < 64), reg  # EEPROM items are those below 64
        assert reg.bounds is None if access == "R" else reg.bounds is not None, reg
        if reg.name in SIGNED:
            assert reg.signed, reg
    addresses = sorted((reg.address, reg.address + reg.size) for reg in REGISTERS)
    assert all(end <= start for (_, end), (start, _) in zip(addresses, addresses[1:], strict=False))


@pytest.mark.parametrize("model", sorted(MODELS))
def test_indirect_blocks_and_model_defaults_follow_the_reference(model: str) -> None:
    spec = MODELS[model]
    items = {item.name: item for item in items_for(spec)}
    for number, address_base, data_base, count in INDIRECT.get(model, INDIRECT["X430"]):
        for k in range(count):
            pointer, data = items[f"indirect_address_{number + k}"], items[f"indirect_data_{number + k}"]
            assert (pointer.address, pointer.size, data.address, data.size) == (
                address_base + 2 * k,
                2,
                data_base + k,
                1,
            )
            assert (
                pointer.writable and data.writable and pointer.default == data.address
            )  # points at its own byte
    assert len([name for name in items if name.startswith("indirect_data_")]) == sum(
        count for *_, count in INDIRECT.get(model, INDIRECT["X430"])
    )
    for name, value in {**COMMON_DEFAULTS, **MODEL_DEFAULTS[model]}.items():
        assert items[name].default == value, name
    # What the model lacks, it lacks (XL430: no current sensing; PWM Slope is X330-only).
    assert ("current_limit" in items) == ("current_limit" in MODEL_DEFAULTS[model])
    assert ("pwm_slope" in items) == ("pwm_slope" in MODEL_DEFAULTS[model])


@pytest.mark.parametrize("model", sorted(MODELS))
def test_every_register_the_sdk_lists_for_the_model_is_served_where_the_sdk_puts_it(model: str) -> None:
    import dynamixel_easy_sdk

    path = Path(dynamixel_easy_sdk.__file__).parent / "control_table" / SDK_MODEL_FILES[model]
    lines = path.read_text().split("[control table]")[1].strip().splitlines()[1:]
    sdk = {name: (int(address), int(size)) for address, size, name in (line.split("\t") for line in lines)}
    items = {item.name: item for item in items_for(MODELS[model])}
    checked = 0
    for name, (address, size) in sdk.items():
        if name.startswith(("External Port", "Indirect Address ", "Indirect Data ")):
            continue  # X540 hardware we do not emulate; the Indirect arrays: first items below
        ours = items[SDK_NAMES.get(name, name.lower().replace(" ", "_"))]
        assert (ours.address, ours.size) == (address, size), name
        checked += 1
    assert checked >= 48
    assert (items["indirect_address_1"].address, items["indirect_data_1"].address) == (
        sdk["Indirect Address 1"][0],
        sdk["Indirect Data 1"][0],
    )
    served = {name for name in items if not name.startswith("indirect_")}
    sdk_names = {SDK_NAMES.get(name, name.lower().replace(" ", "_")) for name in sdk}
    # The SDK's tables predate Startup Configuration and Backup Ready; every other register we serve it lists.
    assert served - sdk_names <= {"startup_configuration", "backup_ready"}


def test_every_by_model_fact_is_given_by_every_model_that_has_the_register() -> None:
    for spec in MODELS.values():
        for reg in model_registers(spec):
            items = {item.reg: item for item in items_for(spec)}
            item = items[reg]
            if reg.default is BY_MODEL:
                assert item.default != 0 or reg in (Reg.POSITION_D_GAIN, Reg.POSITION_I_GAIN), (
                    spec.name,
                    reg,
                )
            if reg.bounds is BY_MODEL:
                assert item.lower < item.upper, (spec.name, reg)


def test_a_misspelt_register_is_an_attribute_error_and_a_missing_one_is_named() -> None:
    with pytest.raises(AttributeError):
        getattr(Reg, "GOAL_POSITON")  # noqa: B009 - the typo mypy would report in library code
    servo = Servo(1, "XL430-W250")
    with pytest.raises(LookupError, match=r"expected a register of the XL430-W250, found current_limit"):
        servo.value(Reg.CURRENT_LIMIT)


class LoopbackPort:
    """The part of the SDK's PortHandler its packet handler uses, wired to an emulated bus in memory."""

    def __init__(self, bus: Bus) -> None:
        self.bus = bus
        self.is_using = False
        self._parser = pk.InstructionParser()
        self._pending = bytearray()
        self.now = 0.0

    def clearPort(self) -> None:  # noqa: N802 - the SDK's names
        self._pending.clear()

    def writePort(self, packet: list[int]) -> int:  # noqa: N802
        for received in self._parser.feed(bytes(packet)):
            for reply in self.bus.handle(received, self.now):
                self._pending += reply.data
        return len(packet)

    def readPort(self, length: int) -> bytes:  # noqa: N802
        data = bytes(self._pending[:length])
        del self._pending[:length]
        return data

    def setPacketTimeout(self, packet_length: int) -> None:  # noqa: N802
        pass

    def setPacketTimeoutMillis(self, msec: float) -> None:  # noqa: N802
        pass

    def isPacketTimeout(self) -> bool:  # noqa: N802
        return not self._pending  # everything the bus answers is there at once

    def getBaudRate(self) -> int:  # noqa: N802
        return 57600


def _candidates(item: Item, spec: ModelSpec) -> list[int]:
    """Values to try writing to ``item``: in range, not the factory value, negative first for signed items."""
    lower, upper = item.lower, item.upper
    if item.reg is Reg.GOAL_POSITION:
        lower, upper = 0, 4095  # the position limits of position mode
    elif item.reg is Reg.GOAL_VELOCITY:
        lower, upper = -spec.velocity_limit, spec.velocity_limit  # the configured Velocity Limit
    elif item.reg is Reg.STATUS_RETURN_LEVEL:
        lower = 1  # level 0 would not answer the read back
    values = [lower // 2] if item.signed and lower < 0 else []
    values += [upper, (lower + upper) // 2, lower]
    return [value for value in values if value != item.default] or [item.default]


@pytest.mark.parametrize("model", sorted(MODELS))
def test_every_writable_item_written_through_a_packet_reads_back_the_same_bytes(model: str) -> None:
    spec = MODELS[model]
    packets = PacketHandler(2.0)
    writable = [item for item in items_for(spec) if item.writable]
    assert len(writable) > 40
    for item in writable:
        port = LoopbackPort(Bus([Servo(1, model)]))
        for value in _candidates(item, spec):
            data = list(value.to_bytes(item.size, "little", signed=item.signed))
            if item.reg is Reg.STATUS_RETURN_LEVEL:  # below 2 the write itself is not answered
                comm, error = packets.writeTxOnly(port, 1, item.address, item.size, data), 0
            else:
                comm, error = packets.writeTxRx(port, 1, item.address, item.size, data)
            assert comm == COMM_SUCCESS, (item.name, value)
            if error == 0:
                break
            assert error in (pk.DATA_RANGE_ERROR, pk.DATA_LIMIT_ERROR), (item.name, value, error)
        else:
            pytest.fail(f"{model}: no candidate value accepted for {item.name}")
        servo_id = value if item.reg is Reg.ID else 1  # a new ID answers under itself
        read, comm, error = packets.readTxRx(port, servo_id, item.address, item.size)
        assert (comm, error, bytes(read)) == (COMM_SUCCESS, 0, bytes(data)), item.name
