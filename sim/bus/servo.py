"""One emulated X-series servo: the instructions it executes and the rules its registers follow.

The servo knows nothing about bytes on the wire (see :mod:`sim.bus.bus`) nor about the simulated arm (see
:mod:`sim.bus.arm`): the arm feeds it the shaft angle, speed and effort, and reads back the angle it aims for.
Its memory and the byte-level read/write path are :mod:`sim.bus.control_table`; its body (profile, present values,
heat, load, torque modes) is :mod:`sim.bus.motion`.

Behaviour follows the e-manual X-series pages as summarised in the project reference (sections 3 and 5). Where the
e-manual is silent the emulator chooses, and says so here:

- Torque Enable 0 -> 1 sets Goal Position to Present Position (the servo holds where it is), as at boot.
- Goal values beyond a *configured* limit (position limits in mode 3, velocity/current/PWM limits) give Data Limit
  Error; values beyond an item's fixed range give Data Range Error. A refused write changes nothing.
- Writing Torque Enable = 1 while a shutdown error is latched is ignored (the reply carries the Alert bit).
- The Bus Watchdog is fed by every instruction packet addressed to this servo or broadcast. On expiry the servo
  stops where it is (Goal Position := Present Position), the register reads 0xFF and goal writes give Data Range
  Error; only writing 0 clears it (other values give Data Range Error while tripped).
- Operating modes and the profile: see :mod:`sim.bus.motion`.
"""

from __future__ import annotations

from collections.abc import Callable

from sim.bus import packet as pk
from sim.bus.control_table import ControlTable, Item
from sim.bus.models import BAUD_RATES, MODELS
from sim.bus.motion import PRESENT_END, PRESENT_REGISTERS, PRESENT_START, Motion
from sim.bus.registers import MEMORY_SIZE, Reg, Register

WATCHDOG_UNIT_S = 0.020

_GOAL_REGISTERS = frozenset((Reg.GOAL_PWM, Reg.GOAL_CURRENT, Reg.GOAL_VELOCITY, Reg.GOAL_POSITION))
#: Registers that decide which packets a servo hears.
_IDENTITY_REGISTERS = frozenset((Reg.ID, Reg.BAUD_RATE))
#: Goal -> the configured limit on its magnitude (beyond it: Data Limit Error).
_CONFIGURED_LIMIT = {
    Reg.GOAL_PWM: Reg.PWM_LIMIT,
    Reg.GOAL_CURRENT: Reg.CURRENT_LIMIT,
    Reg.GOAL_VELOCITY: Reg.VELOCITY_LIMIT,
}
#: Writes that move where Present Position is counted from: the servo holds the new present position.
_REFERENCE_REGISTERS = frozenset((Reg.DRIVE_MODE, Reg.HOMING_OFFSET, Reg.OPERATING_MODE))
_POSITION_MODE = 3
_OPERATING_MODES = (0, 1, 3, 4, 5, 16)
_OPERATING_MODES_WITHOUT_CURRENT = (1, 3, 4, 16)  # XL430: no current sensing, so no modes 0 and 5


class Servo:
    """The register memory and behaviour of one servo.

    Args:
        servo_id: Bus ID.
        model: Model name (a key of :data:`sim.bus.models.MODELS`).
        now: Monotonic time (s) of power-on.
        baud_code: Initial Baud Rate register value (the emulator's baud), or None for the factory 57600.
    """

    def __init__(self, servo_id: int, model: str, now: float = 0.0, baud_code: int | None = None) -> None:
        self.spec = MODELS[model]
        self.table = ControlTable(self.spec)
        self.motion = Motion(self.table)
        self._values = self.table.values  # read on every packet: a mapping lookup, no call
        #: Called when the ID or Baud Rate register changes (the bus keeps an index of who hears which ID).
        self.on_identity_change: Callable[[], None] | None = None
        self.table.set(Reg.ID, servo_id)
        if baud_code is not None:
            self.table.set(Reg.BAUD_RATE, baud_code)
        self._hardware_error = 0
        self._watchdog_tripped = False
        self._last_packet = now
        self._pending: tuple[int, bytes] | None = None
        self.boot(now)

    # ----------------------------------------------------------------------------------------- identity
    @property
    def id(self) -> int:
        """Current bus ID (the ID register)."""
        return self._values[Reg.ID]

    @property
    def torque_enabled(self) -> bool:
        """True while Torque Enable is 1."""
        return self._values[Reg.TORQUE_ENABLE] == 1

    @property
    def hardware_error(self) -> int:
        """Hardware Error Status bits."""
        return self._hardware_error

    @property
    def watchdog_tripped(self) -> bool:
        """True after the Bus Watchdog expired, until 0 is written to it."""
        return self._watchdog_tripped

    @property
    def baud(self) -> int | None:
        """The line speed (bit/s) of the Baud Rate register, or None for a value without one."""
        return BAUD_RATES.get(self._values[Reg.BAUD_RATE])

    @property
    def return_delay_s(self) -> float:
        """Return Delay Time in seconds (register unit 2 us)."""
        return self._values[Reg.RETURN_DELAY_TIME] * 2e-6

    def value(self, reg: Register) -> int:
        """Raw value of register ``reg`` as a read would see it now (no side effects, no access rules).

        Raises:
            LookupError: When this servo's model has no such register.
        """
        if self.motion.stale and reg in PRESENT_REGISTERS:
            self.motion.refresh_present()
        try:
            return self._values[reg]
        except KeyError:
            raise LookupError(f"expected a register of the {self.spec.name}, found {reg.name}") from None

    def registers(self) -> dict[str, int]:
        """Every item's value by name (what the control channel reports and a test asserts on)."""
        self.motion.refresh_present()
        return self.table.by_name()

    def status_error(self, number: int = 0) -> int:
        """The status error byte: ``number`` plus the Alert bit while a hardware error is latched."""
        return number | (pk.ALERT if self._hardware_error else 0)

    def replies_to(self, instruction: int) -> bool:
        """Whether Status Return Level allows a reply to ``instruction`` (ping always; reads from level 1)."""
        level = self._values[Reg.STATUS_RETURN_LEVEL]
        if instruction == pk.PING:
            return True
        if instruction in (pk.READ, pk.SYNC_READ, pk.FAST_SYNC_READ, pk.BULK_READ, pk.FAST_BULK_READ):
            return level >= 1
        return level >= 2

    def _store(self, item: Item, value: int) -> None:
        self.table.store(item, value)
        if item.reg in _IDENTITY_REGISTERS and self.on_identity_change is not None:
            self.on_identity_change()

    # ----------------------------------------------------------------------------------------- lifecycle
    def boot(self, now: float) -> None:
        """Power-on / reboot: RAM back to defaults, EEPROM kept, errors cleared, holding the present position."""
        for item in self.table.items:
            if not item.eeprom:
                self._store(item, item.default)
        self._hardware_error = 0
        self._watchdog_tripped = False
        self._pending = None
        self._boot_time = now
        self._last_packet = now
        self.motion.refresh_present()
        self.motion.hold()

    def factory_reset(self, option: int, now: float) -> int:
        """Factory Reset (0x06): 0xFF everything, 0x01 all but ID, 0x02 all but ID and baud. Returns an error number."""
        if option not in (0xFF, 0x01, 0x02):
            return pk.DATA_RANGE_ERROR
        table = self.table
        keep_id, keep_baud = table.value(Reg.ID), table.value(Reg.BAUD_RATE)
        for item in table.items:
            if item.eeprom:
                self._store(item, item.default)
        if option in (0x01, 0x02):
            self._store(table.item(Reg.ID), keep_id)
        if option == 0x02:
            self._store(table.item(Reg.BAUD_RATE), keep_baud)
        self.boot(now)
        return 0

    def note_packet(self, now: float) -> None:
        """An instruction packet for this servo (or broadcast) arrived: feed the Bus Watchdog."""
        self._last_packet = now

    def raise_hardware_error(self, bits: int) -> None:
        """Latch hardware error ``bits``; errors in the Shutdown mask switch torque off until reboot."""
        self._hardware_error |= bits & 0xFF
        self.table.set(Reg.HARDWARE_ERROR_STATUS, self._hardware_error)
        if self._hardware_error & self._values[Reg.SHUTDOWN]:
            self.table.set(Reg.TORQUE_ENABLE, 0)

    def tick(self, now: float) -> None:
        """Time passes: expire the Bus Watchdog."""
        period = self._values[Reg.BUS_WATCHDOG]
        if (
            not self._watchdog_tripped
            and 0 < period <= 127
            and self.torque_enabled
            and now - self._last_packet > period * WATCHDOG_UNIT_S
        ):
            self._watchdog_tripped = True
            self.table.set(Reg.BUS_WATCHDOG, 0xFF)
            self.motion.hold()

    # ----------------------------------------------------------------------------------------- the arm's side
    def update(self, shaft_rad: float, shaft_velocity: float, effort_nm: float, dt: float) -> None:
        """Take the arm's new shaft state and advance the profile and the thermal model by ``dt`` seconds."""
        errors = self.motion.update(shaft_rad, shaft_velocity, effort_nm, dt)
        if errors:
            self.raise_hardware_error(errors)

    def target_shaft_rad(self) -> float | None:
        """The shaft angle the servo drives to, or None when it exerts no torque (limp)."""
        return self.motion.target_shaft_rad()

    def commanded_torque_nm(self) -> float | None:
        """The shaft torque (N m) of current (0) and PWM (16) modes; None in the position and velocity modes."""
        return self.motion.commanded_torque_nm()

    # ----------------------------------------------------------------------------------------- instructions
    def read(self, address: int, length: int, now: float) -> tuple[int, bytes]:
        """Read ``length`` bytes from ``address``: ``(error number, data)``; data is empty on error.

        Reserved bytes inside the table read as 0; a range past the end of the table is an Access Error.
        """
        if length <= 0 or address < 0 or address + length > MEMORY_SIZE:
            return pk.ACCESS_ERROR, b""
        table = self.table
        table.set(Reg.REALTIME_TICK, int((now - self._boot_time) * 1000.0) % 32768)
        end = address + length
        if self.motion.stale and (
            table.through_indirect(address, end) or (address < PRESENT_END and end > PRESENT_START)
        ):
            self.motion.refresh_present()
        return 0, table.read(address, end)

    def check_write(self, address: int, data: bytes) -> int:
        """The error number writing ``data`` at ``address`` would give (0 if it would be accepted)."""
        error, _ = self.table.decode_write(address, data, self.torque_enabled, self._check_value)
        return error

    def write(self, address: int, data: bytes, now: float) -> int:
        """Write ``data`` at ``address`` with every access rule; returns the error number (0 = written)."""
        error, values = self.table.decode_write(address, data, self.torque_enabled, self._check_value)
        if error:
            return error
        for item, value in values:
            self._apply(item, value, now)
        return 0

    def reg_write(self, address: int, data: bytes) -> int:
        """Reg Write (0x04): check and store the write for a later Action; sets Registered Instruction."""
        error = self.check_write(address, data)
        if error == 0:
            self._pending = (address, bytes(data))
            self.table.set(Reg.REGISTERED_INSTRUCTION, 1)
        return error

    def action(self, now: float) -> int:
        """Action (0x05): execute the registered write; Instruction Error when none is registered."""
        if self._pending is None:
            return pk.INSTRUCTION_ERROR
        address, data = self._pending
        self._pending = None
        self.table.set(Reg.REGISTERED_INSTRUCTION, 0)
        return self.write(address, data, now)

    def clear_multi_turn(self) -> int:
        """Clear (0x10, option 0x01): fold Present Position into one turn; Result Fail while moving."""
        if self.value(Reg.MOVING):
            return pk.RESULT_FAIL
        self.motion.fold_turns()
        return 0

    # ----------------------------------------------------------------------------------------- rules
    def _check_value(self, item: Item, value: int) -> int:
        """The error number of writing ``value`` to ``item`` under this servo's rules (0 if accepted)."""
        reg = item.reg
        if reg is Reg.BUS_WATCHDOG and self._watchdog_tripped:
            return 0 if value == 0 else pk.DATA_RANGE_ERROR
        if reg in _GOAL_REGISTERS and self._watchdog_tripped:
            return pk.DATA_RANGE_ERROR
        if not item.lower <= value <= item.upper:
            return pk.DATA_RANGE_ERROR
        if reg is Reg.OPERATING_MODE:
            allowed = (
                _OPERATING_MODES if self.table.has(Reg.CURRENT_LIMIT) else _OPERATING_MODES_WITHOUT_CURRENT
            )
            return 0 if value in allowed else pk.DATA_RANGE_ERROR
        limit = _CONFIGURED_LIMIT.get(reg) if reg is not None else None
        if limit is not None and abs(value) > self.value(limit):
            return pk.DATA_LIMIT_ERROR
        if reg is Reg.GOAL_POSITION and self.value(Reg.OPERATING_MODE) == _POSITION_MODE:
            if not self.value(Reg.MIN_POSITION_LIMIT) <= value <= self.value(Reg.MAX_POSITION_LIMIT):
                return pk.DATA_LIMIT_ERROR
        return 0

    def _apply(self, item: Item, value: int, now: float) -> None:
        """Store an accepted value and do what writing it does."""
        reg = item.reg
        if reg is Reg.TORQUE_ENABLE:
            was_on = self.torque_enabled
            if value == 1 and self._hardware_error & self._values[Reg.SHUTDOWN]:
                return  # latched shutdown: only a reboot allows torque again
            self._store(item, value)
            if value == 1 and not was_on:
                self._last_packet = now
                self.motion.hold()
            return
        if reg is Reg.BUS_WATCHDOG:
            self._watchdog_tripped = False
            self._last_packet = now
        if reg in _REFERENCE_REGISTERS:
            self._store(item, value)
            self.motion.refresh_present()
            self.motion.hold()
            return
        self._store(item, value)
        if reg is Reg.GOAL_POSITION:
            self.motion.goal_written(value)
