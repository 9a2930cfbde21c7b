"""The emulated servo's body: the shaft the arm feeds it, the setpoint it drives, its heat and its load.

The arm (:mod:`sim.bus.arm`) feeds the shaft angle, speed and effort; :class:`Motion` turns them into the present
registers (position, velocity, current, PWM, temperature, trajectory, Moving, Moving Status) and advances the
setpoint the servo aims for, by operating mode, from the goal registers. It raises no errors itself: an update
returns the Hardware Error Status bits it found (overload, overheating, input voltage) and the servo latches them.

Emulator choices where the e-manual is silent (the register rules are in :mod:`sim.bus.servo`):

- Operating modes 3 (position), 4 (extended position) and 5 (current-based position) all drive the joint to the
  goal position (mode 5 like mode 3 with the wider goal range; the Current Limit does not bound the simulated
  effort). Mode 1 (velocity) drives a target that runs at Goal Velocity (bounded by Velocity Limit), kept within
  :data:`VELOCITY_LEAD_RAD` of the shaft so that a blocked wheel pushes at stall torque, not harder. Modes 0
  (current) and 16 (PWM) command a torque (:meth:`Motion.commanded_torque_nm`): Goal Current times the torque
  constant (stall torque / stall current), or the Goal PWM share of the stall torque less the back-EMF share of
  the speed (no-load speed = the model's factory Velocity Limit); the arm applies it.
- The profile honours Profile Velocity and Profile Acceleration (velocity-based trapezoid); the time-based
  profile (Drive Mode bit 2) is not emulated.
"""

from __future__ import annotations

import math

from sim.bus.control_table import ControlTable
from sim.bus.profile import TrapezoidProfile
from sim.bus.registers import HW_INPUT_VOLTAGE, HW_OVERHEATING, HW_OVERLOAD, Reg

PULSES_PER_REV = 4096
CENTER_PULSES = 2048
RAD_PER_PULSE = 2.0 * math.pi / PULSES_PER_REV
#: Velocity unit: 0.229 rpm in rad/s.
RAD_S_PER_VELOCITY_UNIT = 0.229 * 2.0 * math.pi / 60.0
#: Profile Acceleration unit: 214.577 rev/min^2 in pulses/s^2.
PULSES_S2_PER_ACCEL_UNIT = 214.577 / 3600.0 * PULSES_PER_REV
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

#: Registers computed from the physical state (addresses 122-146), refreshed lazily.
PRESENT_REGISTERS = frozenset(
    (Reg.MOVING, Reg.MOVING_STATUS, Reg.PRESENT_PWM, Reg.PRESENT_CURRENT, Reg.PRESENT_VELOCITY,
     Reg.PRESENT_POSITION, Reg.VELOCITY_TRAJECTORY, Reg.POSITION_TRAJECTORY, Reg.PRESENT_TEMPERATURE)
)  # fmt: skip
#: The bytes a read must see refreshed: every present register's, and Backup Ready's among them.
PRESENT_START, PRESENT_END = Reg.MOVING.address, Reg.BACKUP_READY.address + Reg.BACKUP_READY.size


class Motion:
    """The physical state of one servo and the setpoint it drives, kept in step with its control table.

    Args:
        table: The servo's control table (read for goals and settings, written with the present values).

    Attributes:
        shaft_rad: Shaft angle from the arm (0 rad = 2048 pulses with Drive Mode 0, CCW positive).
        shaft_velocity: Shaft speed (rad/s).
        effort_nm: Shaft effort (N m).
        temperature_c: Modelled winding temperature (deg C).
        stale: True while the present registers lag the physical state (until something looks at them).
    """

    def __init__(self, table: ControlTable) -> None:
        self.table = table
        self._values = table.values
        self.spec = table.model
        self.shaft_rad = 0.0
        self.shaft_velocity = 0.0
        self.effort_nm = 0.0
        self.temperature_c = AMBIENT_C
        self.stale = True
        self._overload_s = 0.0
        self._thermal_dt, self._thermal_alpha = 0.0, 0.0
        self._turn_offset = 0
        self._profile = TrapezoidProfile()

    def update(self, shaft_rad: float, shaft_velocity: float, effort_nm: float, dt: float) -> int:
        """Take the arm's new shaft state and advance the profile and the thermal model by ``dt`` seconds.

        Returns:
            The Hardware Error Status bits this state raises (0 for none).
        """
        self.shaft_rad = shaft_rad
        self.shaft_velocity = shaft_velocity
        self.effort_nm = effort_nm
        spec = self.spec
        values = self._values
        # Share of the stall torque = share of the stall current (the current model is linear in torque).
        load = abs(effort_nm) / spec.stall_torque_nm
        if dt > 0:
            # The arm steps at a steady period: exp() once per period, not per step.
            if dt != self._thermal_dt:
                self._thermal_dt, self._thermal_alpha = dt, 1.0 - math.exp(-dt / THERMAL_TAU_S)
            rise = THERMAL_RISE_AT_STALL_C * load * load
            self.temperature_c += (AMBIENT_C + rise - self.temperature_c) * self._thermal_alpha
        self._advance_profile(dt)
        self.stale = True
        errors = 0
        if load >= OVERLOAD_FRACTION and values[Reg.TORQUE_ENABLE] == 1:
            self._overload_s += dt
        elif self._overload_s:
            self._overload_s = max(0.0, self._overload_s - dt)
        if self._overload_s >= OVERLOAD_TRIP_S:
            self._overload_s = 0.0
            errors |= HW_OVERLOAD
        if self.temperature_c > values[Reg.TEMPERATURE_LIMIT]:
            errors |= HW_OVERHEATING
        volts = values[Reg.PRESENT_INPUT_VOLTAGE]
        if not values[Reg.MIN_VOLTAGE_LIMIT] <= volts <= values[Reg.MAX_VOLTAGE_LIMIT]:
            errors |= HW_INPUT_VOLTAGE
        return errors

    def target_shaft_rad(self) -> float | None:
        """The shaft angle the servo drives to, or None when it exerts no torque (limp)."""
        if not self._values[Reg.TORQUE_ENABLE] == 1:
            return None
        return self._shaft_from_register(self._profile.position)

    def commanded_torque_nm(self) -> float | None:
        """The shaft torque (N m) of current (0) and PWM (16) modes; None in the position and velocity modes."""
        table = self.table
        mode = self._values[Reg.OPERATING_MODE]
        spec = self.spec
        if not self._values[Reg.TORQUE_ENABLE] == 1 or mode not in (MODE_CURRENT, MODE_PWM):
            return None
        if mode == MODE_CURRENT:
            limit = self._values[Reg.CURRENT_LIMIT] if table.has(Reg.CURRENT_LIMIT) else 0
            goal = self._values[Reg.GOAL_CURRENT] if table.has(Reg.GOAL_CURRENT) else 0
            amps = max(-limit, min(limit, goal)) * spec.current_unit_a
            return self._sign() * amps * spec.stall_torque_nm / spec.stall_current_a
        no_load = spec.velocity_limit * RAD_S_PER_VELOCITY_UNIT
        pwm = max(-1.0, min(1.0, self._values[Reg.GOAL_PWM] / 885))
        torque = spec.stall_torque_nm * (self._sign() * pwm - self.shaft_velocity / no_load)
        return max(-spec.stall_torque_nm, min(spec.stall_torque_nm, torque))

    def hold(self) -> None:
        """Stop where the shaft is: Goal Position := Present Position, the setpoint at rest there."""
        if self.stale:
            self.refresh_present()
        present = self._values[Reg.PRESENT_POSITION]
        self.table.set(Reg.GOAL_POSITION, present)
        self._profile.reset(float(present))

    def goal_written(self, goal_position: int) -> None:
        """A new Goal Position was accepted: without a profile (Profile Velocity 0) the setpoint jumps to it."""
        if self._values[Reg.PROFILE_VELOCITY] == 0:
            self._profile.reset(float(goal_position))

    def fold_turns(self) -> None:
        """Fold Present Position into one turn (Clear multi-turn) and hold there."""
        present = self._values[Reg.PRESENT_POSITION]
        self._turn_offset -= present - present % PULSES_PER_REV
        self.refresh_present()
        self.hold()

    def refresh_present(self) -> None:
        """Write the present registers from the physical state and the setpoint."""
        self.stale = False
        table = self.table
        spec = self.spec
        sign = self._sign()
        present = round(self._register_from_shaft(self.shaft_rad))
        table.set(Reg.PRESENT_POSITION, present)
        present_velocity = round(sign * self.shaft_velocity / RAD_S_PER_VELOCITY_UNIT)
        table.set(Reg.PRESENT_VELOCITY, present_velocity)
        effort = sign * self.effort_nm
        if spec.current_limit is None:  # Present Load, 0.1 % of the stall torque
            table.set(
                Reg.PRESENT_CURRENT, round(max(-1000.0, min(1000.0, effort / spec.stall_torque_nm * 1000)))
            )
        else:
            amps = effort * spec.stall_current_a / spec.stall_torque_nm
            limit = self._values[Reg.CURRENT_LIMIT]
            table.set(Reg.PRESENT_CURRENT, max(-limit, min(limit, round(amps / spec.current_unit_a))))
        table.set(Reg.PRESENT_PWM, round(max(-885.0, min(885.0, effort / spec.stall_torque_nm * 885))))
        table.set(Reg.PRESENT_TEMPERATURE, max(0, min(255, round(self.temperature_c))))
        table.set(Reg.POSITION_TRAJECTORY, round(self._profile.position))
        table.set(
            Reg.VELOCITY_TRAJECTORY, round(self._profile.velocity * RAD_PER_PULSE / RAD_S_PER_VELOCITY_UNIT)
        )
        goal = self._values[Reg.GOAL_POSITION]
        moving = abs(present_velocity) > self._values[Reg.MOVING_THRESHOLD]
        profiling = self._values[Reg.TORQUE_ENABLE] == 1 and self._profile.position != goal
        table.set(Reg.MOVING, int(moving or profiling))
        in_position = abs(goal - present) <= IN_POSITION_PULSES
        table.set(Reg.MOVING_STATUS, int(in_position) | (int(profiling) << 1))

    def _sign(self) -> int:
        return -1 if self._values[Reg.DRIVE_MODE] & 0x01 else 1

    def _register_from_shaft(self, shaft_rad: float) -> float:
        raw = shaft_rad / RAD_PER_PULSE
        return CENTER_PULSES + self._sign() * raw + self._values[Reg.HOMING_OFFSET] + self._turn_offset

    def _shaft_from_register(self, value: float) -> float:
        offset = self._values[Reg.HOMING_OFFSET]
        raw = self._sign() * (value - CENTER_PULSES - offset - self._turn_offset)
        return raw * RAD_PER_PULSE

    def _advance_profile(self, dt: float) -> None:
        values = self._values
        if not self._values[Reg.TORQUE_ENABLE] == 1:
            self._profile.reset(float(values[Reg.GOAL_POSITION]))
            return
        mode = values[Reg.OPERATING_MODE]
        if mode in (MODE_CURRENT, MODE_PWM):
            self._profile.reset(self._register_from_shaft(self.shaft_rad))
            return
        if mode == MODE_VELOCITY:
            limit = values[Reg.VELOCITY_LIMIT]
            speed = max(-limit, min(limit, values[Reg.GOAL_VELOCITY])) * RAD_S_PER_VELOCITY_UNIT
            lead = VELOCITY_LEAD_RAD / RAD_PER_PULSE
            here = self._register_from_shaft(self.shaft_rad)
            ahead = self._profile.position + self._sign() * speed / RAD_PER_PULSE * dt
            self._profile.reset(max(here - lead, min(here + lead, ahead)))
            return
        self._profile.advance(
            float(values[Reg.GOAL_POSITION]),
            # Profile Velocity is bounded by Velocity Limit (e-manual "Profile Velocity").
            min(values[Reg.PROFILE_VELOCITY], values[Reg.VELOCITY_LIMIT])
            * RAD_S_PER_VELOCITY_UNIT
            / RAD_PER_PULSE,
            values[Reg.PROFILE_ACCELERATION] * PULSES_S2_PER_ACCEL_UNIT,
            dt,
        )
