"""One emulated X-series servo: register memory, access rules, watchdog, hardware errors and motion profile.

The servo knows nothing about bytes on the wire (see :mod:`sim.bus.bus`) nor about the simulated arm (see
:mod:`sim.bus.arm`): the arm feeds it the shaft angle, speed and effort, and reads back the angle it aims for.

Behaviour follows the e-manual X-series pages as summarised in the project reference (sections 3 and 5). Where the
e-manual is silent the emulator chooses, and says so here:

- Torque Enable 0 -> 1 sets Goal Position to Present Position (the servo holds where it is), as at boot.
- Goal values beyond a *configured* limit (position limits in mode 3, velocity/current/PWM limits) give Data Limit
  Error; values beyond an item's fixed range give Data Range Error. A refused write changes nothing.
- Writing Torque Enable = 1 while a shutdown error is latched is ignored (the reply carries the Alert bit).
- The Bus Watchdog is fed by every instruction packet addressed to this servo or broadcast. On expiry the servo
  stops where it is (Goal Position := Present Position), the register reads 0xFF and goal writes give Data Range
  Error; only writing 0 clears it (other values give Data Range Error while tripped).
- Operating modes 3 (position), 4 (extended position) and 5 (current-based position) all drive the joint to the
  goal position (mode 5 like mode 3 with the wider goal range; the Current Limit does not bound the simulated
  effort). Mode 1 (velocity) drives a target that runs at Goal Velocity (bounded by Velocity Limit), kept within
  :data:`VELOCITY_LEAD_RAD` of the shaft so that a blocked wheel pushes at stall torque, not harder. Modes 0
  (current) and 16 (PWM) command a torque (:meth:`Servo.commanded_torque_nm`): Goal Current times the torque
  constant (stall torque / stall current), or the Goal PWM share of the stall torque less the back-EMF share of
  the speed (no-load speed = the model's factory Velocity Limit); the arm applies it (:mod:`sim.bus.arm`).
- The profile honours Profile Velocity and Profile Acceleration (velocity-based trapezoid); the time-based
  profile (Drive Mode bit 2) is not emulated.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from sim.bus import packet as pk
from sim.bus.profile import TrapezoidProfile
from sim.bus.registers import (
    BAUD_RATES,
    HW_INPUT_VOLTAGE,
    HW_OVERHEATING,
    HW_OVERLOAD,
    MEMORY_SIZE,
    MODELS,
    Item,
    decode,
    defaults_for,
    encode,
    indirect_blocks,
    items_for,
)

PULSES_PER_REV = 4096
CENTER_PULSES = 2048
RAD_PER_PULSE = 2.0 * math.pi / PULSES_PER_REV
#: Velocity unit: 0.229 rpm in rad/s.
RAD_S_PER_VELOCITY_UNIT = 0.229 * 2.0 * math.pi / 60.0
#: Profile Acceleration unit: 214.577 rev/min^2 in pulses/s^2.
PULSES_S2_PER_ACCEL_UNIT = 214.577 / 3600.0 * PULSES_PER_REV
WATCHDOG_UNIT_S = 0.020
#: First-order thermal model: time constant and the rise at a continuous stall current.
THERMAL_TAU_S = 120.0
THERMAL_RISE_AT_STALL_C = 40.0
AMBIENT_C = 25.0
#: Overload (Hardware Error Status bit 5): the servo trips when it has pushed at this fraction of its stall torque
#: for this long without a break (an emulator choice: the e-manual gives no figure, only "persistent load that
#: exceeds the maximum output"); time below it lets the count run down as fast.
OVERLOAD_FRACTION = 0.95
OVERLOAD_TRIP_S = 2.0
#: Velocity mode: how far the running target may lead the shaft (rad); beyond a stall-torque push it only winds up.
VELOCITY_LEAD_RAD = 0.5
MODE_CURRENT, MODE_VELOCITY, MODE_PWM = 0, 1, 16
#: |Goal - Present| below this sets Moving Status bit 0 (in position).
IN_POSITION_PULSES = 20

_GOAL_ITEMS = ("goal_pwm", "goal_current", "goal_velocity", "goal_position")
#: Items that decide which packets a servo hears.
_IDENTITY_ITEMS = frozenset(("id", "baud_rate"))
#: Items computed from the physical state (addresses 122-147), refreshed lazily.
_PRESENT_ITEMS = frozenset(
    ("moving", "moving_status", "present_pwm", "present_current", "present_velocity", "present_position",
     "velocity_trajectory", "position_trajectory", "present_temperature")
)  # fmt: skip
_PRESENT_START, _PRESENT_END = 122, 148


class Servo:
    """The register memory and behaviour of one servo.

    Args:
        servo_id: Bus ID.
        model: Model name (a key of :data:`sim.bus.registers.MODELS`).
        now: Monotonic time (s) of power-on.
        baud_code: Initial Baud Rate register value (the emulator's baud), or None for the factory 57600.
    """

    def __init__(self, servo_id: int, model: str, now: float = 0.0, baud_code: int | None = None) -> None:
        self.spec = MODELS[model]
        self.items = items_for(self.spec)
        self._item_by_name = {item.name: item for item in self.items}
        self._owner: list[Item | None] = [None] * MEMORY_SIZE
        for item in self.items:
            for address in range(item.address, item.address + item.size):
                self._owner[address] = item
        # Indirect Data address -> the Indirect Address item that says where it points.
        self._indirect: dict[int, Item] = {}
        for address_base, data_base, count in indirect_blocks(self.spec):
            for k in range(count):
                self._indirect[data_base + k] = self._owner[address_base + 2 * k]  # type: ignore[assignment]
        self._indirect_span = (min(self._indirect), max(self._indirect) + 1) if self._indirect else (0, 0)
        #: Called when the ID or Baud Rate register changes (the bus keeps an index of who hears which ID).
        self.on_identity_change: Callable[[], None] | None = None
        self._memory = bytearray(MEMORY_SIZE)
        # Decoded values mirror the memory bytes (every change goes through _set): value() is a dict lookup.
        self._values = {item.name: 0 for item in self.items}
        self._stale = True  # the present_* items lag the physical state until something looks at them
        for name, value in defaults_for(self.spec).items():
            self._set(name, value)
        self._set("id", servo_id)
        if baud_code is not None:
            self._set("baud_rate", baud_code)
        # Physical state fed by the arm (shaft angle: 0 rad = 2048 pulses with Drive Mode 0, CCW positive).
        self.shaft_rad = 0.0
        self.shaft_velocity = 0.0
        self.effort_nm = 0.0
        self.temperature_c = AMBIENT_C
        self._overload_s = 0.0
        self._thermal_dt, self._thermal_alpha = 0.0, 0.0
        self._hardware_error = 0
        self._watchdog_tripped = False
        self._last_packet = now
        self._pending: tuple[int, bytes] | None = None
        self._turn_offset = 0
        self._profile = TrapezoidProfile()
        self.boot(now)

    # ----------------------------------------------------------------------------------------- identity
    @property
    def id(self) -> int:
        """Current bus ID (the ID register)."""
        return self._values["id"]

    @property
    def torque_enabled(self) -> bool:
        """True while Torque Enable is 1."""
        return self._values["torque_enable"] == 1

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
        return BAUD_RATES.get(self._values["baud_rate"])

    @property
    def return_delay_s(self) -> float:
        """Return Delay Time in seconds (register unit 2 us)."""
        return self._values["return_delay_time"] * 2e-6

    def item(self, name: str) -> Item:
        """The control-table item called ``name``."""
        return self._item_by_name[name]

    def value(self, name: str) -> int:
        """Raw register value of item ``name`` as stored (no side effects, no access rules)."""
        if self._stale and name in _PRESENT_ITEMS:
            self._refresh_present()
        return self._values[name]

    def _set(self, name: str, value: int) -> None:
        item = self._item_by_name[name]
        self._memory[item.address : item.address + item.size] = encode(item, value)
        self._values[name] = value
        if name in _IDENTITY_ITEMS and self.on_identity_change is not None:
            self.on_identity_change()

    def registers(self) -> dict[str, int]:
        """Every item's value by name (what a test asserts on)."""
        self._refresh_present()
        return {item.name: self.value(item.name) for item in self.items}

    def status_error(self, number: int = 0) -> int:
        """The status error byte: ``number`` plus the Alert bit while a hardware error is latched."""
        return number | (pk.ALERT if self._hardware_error else 0)

    def replies_to(self, instruction: int) -> bool:
        """Whether Status Return Level allows a reply to ``instruction`` (ping always; reads from level 1)."""
        level = self.value("status_return_level")
        if instruction == pk.PING:
            return True
        if instruction in (pk.READ, pk.SYNC_READ, pk.FAST_SYNC_READ, pk.BULK_READ, pk.FAST_BULK_READ):
            return level >= 1
        return level >= 2

    # ----------------------------------------------------------------------------------------- lifecycle
    def boot(self, now: float) -> None:
        """Power-on / reboot: RAM back to defaults, EEPROM kept, errors cleared, holding the present position."""
        defaults = defaults_for(self.spec)
        for item in self.items:
            if not item.eeprom:
                self._set(item.name, defaults.get(item.name, 0))
        self._hardware_error = 0
        self._watchdog_tripped = False
        self._pending = None
        self._boot_time = now
        self._last_packet = now
        self._refresh_present()
        self._hold()

    def factory_reset(self, option: int, now: float) -> int:
        """Factory Reset (0x06): 0xFF everything, 0x01 all but ID, 0x02 all but ID and baud. Returns an error number."""
        if option not in (0xFF, 0x01, 0x02):
            return pk.DATA_RANGE_ERROR
        keep_id, keep_baud = self.value("id"), self.value("baud_rate")
        for name, value in defaults_for(self.spec).items():
            if self._item_by_name[name].eeprom:
                self._set(name, value)
        self._set("homing_offset", 0)
        if option in (0x01, 0x02):
            self._set("id", keep_id)
        if option == 0x02:
            self._set("baud_rate", keep_baud)
        self.boot(now)
        return 0

    def note_packet(self, now: float) -> None:
        """An instruction packet for this servo (or broadcast) arrived: feed the Bus Watchdog."""
        self._last_packet = now

    def raise_hardware_error(self, bits: int) -> None:
        """Latch hardware error ``bits``; errors in the Shutdown mask switch torque off until reboot."""
        self._hardware_error |= bits & 0xFF
        self._set("hardware_error_status", self._hardware_error)
        if self._hardware_error & self.value("shutdown"):
            self._set("torque_enable", 0)

    def tick(self, now: float) -> None:
        """Time passes: expire the Bus Watchdog."""
        period = self._values["bus_watchdog"]
        if (
            not self._watchdog_tripped
            and 0 < period <= 127
            and self.torque_enabled
            and now - self._last_packet > period * WATCHDOG_UNIT_S
        ):
            self._watchdog_tripped = True
            self._set("bus_watchdog", 0xFF)
            self._hold()

    # ----------------------------------------------------------------------------------------- physics
    def update(self, shaft_rad: float, shaft_velocity: float, effort_nm: float, dt: float) -> None:
        """Take the arm's new shaft state and advance the profile and the thermal model by ``dt`` seconds."""
        self.shaft_rad = shaft_rad
        self.shaft_velocity = shaft_velocity
        self.effort_nm = effort_nm
        spec = self.spec
        # Share of the stall torque = share of the stall current (the current model is linear in torque).
        load = abs(effort_nm) / spec.stall_torque_nm
        if dt > 0:
            if (
                dt != self._thermal_dt
            ):  # the arm steps at a steady period: exp() once per period, not per step
                self._thermal_dt, self._thermal_alpha = dt, 1.0 - math.exp(-dt / THERMAL_TAU_S)
            rise = THERMAL_RISE_AT_STALL_C * load * load
            self.temperature_c += (AMBIENT_C + rise - self.temperature_c) * self._thermal_alpha
        self._advance_profile(dt)
        self._stale = True
        if load >= OVERLOAD_FRACTION and self._values["torque_enable"] == 1:
            self._overload_s += dt
        elif self._overload_s:
            self._overload_s = max(0.0, self._overload_s - dt)
        if self._overload_s >= OVERLOAD_TRIP_S:
            self._overload_s = 0.0
            self.raise_hardware_error(HW_OVERLOAD)
        if self.temperature_c > self._values["temperature_limit"]:
            self.raise_hardware_error(HW_OVERHEATING)
        volts = self._values["present_input_voltage"]
        if not self._values["min_voltage_limit"] <= volts <= self._values["max_voltage_limit"]:
            self.raise_hardware_error(HW_INPUT_VOLTAGE)

    def target_shaft_rad(self) -> float | None:
        """The shaft angle the servo drives to, or None when it exerts no torque (limp)."""
        if not self.torque_enabled:
            return None
        return self._shaft_from_register(self._profile.position)

    def _sign(self) -> int:
        return -1 if self._values["drive_mode"] & 0x01 else 1

    def _register_from_shaft(self, shaft_rad: float) -> float:
        raw = shaft_rad / RAD_PER_PULSE
        return CENTER_PULSES + self._sign() * raw + self._values["homing_offset"] + self._turn_offset

    def _shaft_from_register(self, value: float) -> float:
        raw = self._sign() * (value - CENTER_PULSES - self._values["homing_offset"] - self._turn_offset)
        return raw * RAD_PER_PULSE

    def commanded_torque_nm(self) -> float | None:
        """The shaft torque (N m) of current (0) and PWM (16) modes; None in the position and velocity modes."""
        mode = self._values["operating_mode"]
        spec = self.spec
        if not self.torque_enabled or mode not in (MODE_CURRENT, MODE_PWM):
            return None
        if mode == MODE_CURRENT:
            limit = self._values.get("current_limit", 0)
            amps = max(-limit, min(limit, self._values.get("goal_current", 0))) * spec.current_unit_a
            return self._sign() * amps * spec.stall_torque_nm / spec.stall_current_a
        no_load = spec.velocity_limit * RAD_S_PER_VELOCITY_UNIT
        pwm = max(-1.0, min(1.0, self._values["goal_pwm"] / 885))
        torque = spec.stall_torque_nm * (self._sign() * pwm - self.shaft_velocity / no_load)
        return max(-spec.stall_torque_nm, min(spec.stall_torque_nm, torque))

    def _advance_profile(self, dt: float) -> None:
        if not self.torque_enabled:
            self._profile.reset(float(self._values["goal_position"]))
            return
        mode = self._values["operating_mode"]
        if mode in (MODE_CURRENT, MODE_PWM):
            self._profile.reset(self._register_from_shaft(self.shaft_rad))
            return
        if mode == MODE_VELOCITY:
            limit = self._values["velocity_limit"]
            speed = max(-limit, min(limit, self._values["goal_velocity"])) * RAD_S_PER_VELOCITY_UNIT
            lead = VELOCITY_LEAD_RAD / RAD_PER_PULSE
            here = self._register_from_shaft(self.shaft_rad)
            ahead = self._profile.position + self._sign() * speed / RAD_PER_PULSE * dt
            self._profile.reset(max(here - lead, min(here + lead, ahead)))
            return
        self._profile.advance(
            float(self._values["goal_position"]),
            # Profile Velocity is bounded by Velocity Limit (e-manual "Profile Velocity").
            min(self._values["profile_velocity"], self._values["velocity_limit"])
            * RAD_S_PER_VELOCITY_UNIT
            / RAD_PER_PULSE,
            self._values["profile_acceleration"] * PULSES_S2_PER_ACCEL_UNIT,
            dt,
        )

    def _refresh_present(self) -> None:
        self._stale = False
        spec = self.spec
        sign = self._sign()
        present = round(self._register_from_shaft(self.shaft_rad))
        self._set("present_position", present)
        self._set("present_velocity", round(sign * self.shaft_velocity / RAD_S_PER_VELOCITY_UNIT))
        effort = sign * self.effort_nm
        if spec.current_limit is None:
            self._set(
                "present_current", round(max(-1000.0, min(1000.0, effort / spec.stall_torque_nm * 1000)))
            )
        else:
            amps = effort * spec.stall_current_a / spec.stall_torque_nm
            limit = self.value("current_limit")
            self._set("present_current", max(-limit, min(limit, round(amps / spec.current_unit_a))))
        self._set("present_pwm", round(max(-885.0, min(885.0, effort / spec.stall_torque_nm * 885))))
        self._set("present_temperature", max(0, min(255, round(self.temperature_c))))
        self._set("position_trajectory", round(self._profile.position))
        self._set(
            "velocity_trajectory", round(self._profile.velocity * RAD_PER_PULSE / RAD_S_PER_VELOCITY_UNIT)
        )
        moving = abs(self.value("present_velocity")) > self.value("moving_threshold")
        profiling = self.torque_enabled and self._profile.position != self._values["goal_position"]
        self._set("moving", int(moving or profiling))
        in_position = abs(self.value("goal_position") - present) <= IN_POSITION_PULSES
        self._set("moving_status", int(in_position) | (int(profiling) << 1))

    def _hold(self) -> None:
        present = self.value("present_position")
        self._set("goal_position", present)
        self._profile.reset(float(present))

    # ----------------------------------------------------------------------------------------- access
    def read(self, address: int, length: int, now: float) -> tuple[int, bytes]:
        """Read ``length`` bytes from ``address``: ``(error number, data)``; data is empty on error.

        Reserved bytes inside the table read as 0; a range past the end of the table is an Access Error.
        """
        if length <= 0 or address < 0 or address + length > MEMORY_SIZE:
            return pk.ACCESS_ERROR, b""
        self._set("realtime_tick", int((now - self._boot_time) * 1000.0) % 32768)
        end = address + length
        low, high = self._indirect_span
        if address < high and end > low:  # through the Indirect Address table
            if self._stale:
                self._refresh_present()
            memory = self._memory
            return 0, bytes(memory[self._resolve(a)] for a in range(address, end))
        if self._stale and address < _PRESENT_END and end > _PRESENT_START:
            self._refresh_present()
        return 0, bytes(self._memory[address:end])

    def check_write(self, address: int, data: bytes) -> int:
        """The error number writing ``data`` at ``address`` would give (0 if it would be accepted)."""
        error, _ = self._validate(address, data)
        return error

    def write(self, address: int, data: bytes, now: float) -> int:
        """Write ``data`` at ``address`` with every access rule; returns the error number (0 = written)."""
        error, values = self._validate(address, data)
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
            self._set("registered_instruction", 1)
        return error

    def action(self, now: float) -> int:
        """Action (0x05): execute the registered write; Instruction Error when none is registered."""
        if self._pending is None:
            return pk.INSTRUCTION_ERROR
        address, data = self._pending
        self._pending = None
        self._set("registered_instruction", 0)
        return self.write(address, data, now)

    def clear_multi_turn(self) -> int:
        """Clear (0x10, option 0x01): fold Present Position into one turn; Result Fail while moving."""
        if self.value("moving"):
            return pk.RESULT_FAIL
        present = self.value("present_position")
        self._turn_offset -= present - present % PULSES_PER_REV
        self._refresh_present()
        self._hold()
        return 0

    def _resolve(self, address: int) -> int:
        """Where a byte really lives: Indirect Data bytes stand for the address their Indirect Address holds."""
        pointer = self._indirect.get(address)
        if pointer is None:
            return address
        target = self._values[pointer.name]
        return address if target in self._indirect else target  # no chains: an indirect byte is then plain

    def _validate(self, address: int, data: bytes) -> tuple[int, list[tuple[Item, int]]]:
        end = address + len(data)
        if not data or address < 0 or end > MEMORY_SIZE:
            return pk.ACCESS_ERROR, []
        item = self._owner[address]
        if (
            item is not None
            and item.address == address
            and item.size == len(data)
            and not (self._indirect_span[0] < end and address < self._indirect_span[1])
        ):
            # One whole item, no indirect byte involved (every Sync Write of goals): the same rules, directly.
            if not item.writable or (item.eeprom and self.torque_enabled):
                return pk.ACCESS_ERROR, []
            value = decode(item, bytes(data))
            error = self._check_value(item, value)
            return (error, []) if error else (0, [(item, value)])
        # Each item touched, with the bytes written to it (indirect bytes land on their targets).
        touched: dict[str, tuple[Item, dict[int, int]]] = {}
        for offset, byte in enumerate(data):
            target = self._resolve(address + offset)
            item = self._owner[target]
            if item is None or not item.writable:
                return pk.ACCESS_ERROR, []
            if item.eeprom and (self.torque_enabled or target != address + offset):
                return pk.ACCESS_ERROR, []  # locked by torque; EEPROM is never reachable indirectly
            touched.setdefault(item.name, (item, {}))[1][target] = byte
        values = []
        for item, written in touched.values():
            if len(written) != item.size:
                return pk.DATA_LENGTH_ERROR, []
            value = decode(item, bytes(written[a] for a in range(item.address, item.address + item.size)))
            error = self._check_value(item, value)
            if error:
                return error, []
            values.append((item, value))
        return 0, values

    def _check_value(self, item: Item, value: int) -> int:
        name = item.name
        if name == "bus_watchdog" and self._watchdog_tripped:
            return 0 if value == 0 else pk.DATA_RANGE_ERROR
        if name in _GOAL_ITEMS and self._watchdog_tripped:
            return pk.DATA_RANGE_ERROR
        if not item.lower <= value <= item.upper:
            return pk.DATA_RANGE_ERROR
        if name == "operating_mode":
            allowed = (1, 3, 4, 16) if self.spec.current_limit is None else (0, 1, 3, 4, 5, 16)
            return 0 if value in allowed else pk.DATA_RANGE_ERROR
        limit = {
            "goal_pwm": "pwm_limit",
            "goal_current": "current_limit",
            "goal_velocity": "velocity_limit",
        }.get(name)
        if limit is not None and abs(value) > self.value(limit):
            return pk.DATA_LIMIT_ERROR
        if name == "goal_position" and self.value("operating_mode") == 3:
            if not self.value("min_position_limit") <= value <= self.value("max_position_limit"):
                return pk.DATA_LIMIT_ERROR
        return 0

    def _apply(self, item: Item, value: int, now: float) -> None:
        name = item.name
        if name == "torque_enable":
            was_on = self.torque_enabled
            if value == 1 and self._hardware_error & self.value("shutdown"):
                return  # latched shutdown: only a reboot allows torque again
            self._set(name, value)
            if value == 1 and not was_on:
                self._last_packet = now
                self._hold()
            return
        if name == "bus_watchdog":
            self._watchdog_tripped = False
            self._last_packet = now
        if name in ("drive_mode", "homing_offset", "operating_mode"):
            self._set(name, value)
            self._refresh_present()
            self._hold()
            return
        self._set(name, value)
        if name == "goal_position" and self.value("profile_velocity") == 0:
            self._profile.reset(float(value))
