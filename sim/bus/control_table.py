"""One servo's control table: its memory bytes, typed access by register, and the byte-level read/write path.

:func:`items_for` turns the declaration (:mod:`sim.bus.registers`) and a model (:mod:`sim.bus.models`) into the
items that model serves, with its defaults and ranges resolved. :class:`ControlTable` holds one servo's memory and
knows how packets see it: which bytes a read returns (Indirect Data bytes stand for their targets), and how a write
of any span splits into whole items (a partial item is a Data Length Error, a read-only, undefined or locked EEPROM
byte an Access Error). What a value *means* (limits, the watchdog, torque) is the servo's business
(:mod:`sim.bus.servo`): the table asks it through a check callback.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

from sim.bus import packet as pk
from sim.bus.models import ModelSpec, model_bounds, model_defaults, model_registers
from sim.bus.registers import MEMORY_SIZE, ByModel, Register


@dataclass(frozen=True, eq=False)
class Item:
    """One control-table item of one model: a register with its model's default and range resolved.

    Compared and hashed by identity (each servo's table holds one item per register).

    Attributes:
        name: Snake-case name, e.g. ``goal_position`` or ``indirect_address_3``.
        address: First byte.
        size: 1, 2 or 4 bytes (little-endian).
        writable: False for read-only items.
        eeprom: True for EEPROM items (locked while torque is on).
        lower: Smallest value a write may carry (fixed range; configured limits are checked by the servo).
        upper: Largest value a write may carry.
        signed: Two's-complement value.
        default: Factory value at power-on.
        reg: The named register, or None for an Indirect Address or Indirect Data item.
    """

    name: str
    address: int
    size: int
    writable: bool
    eeprom: bool
    lower: int
    upper: int
    signed: bool
    default: int
    reg: Register | None = None


def items_for(model: ModelSpec) -> tuple[Item, ...]:
    """The control-table items of ``model``, sorted by address."""
    defaults = model_defaults(model)
    bounds = model_bounds(model)
    items = []
    for reg in model_registers(model):
        default = defaults[reg] if isinstance(reg.default, ByModel) else reg.default
        if reg.bounds is None:
            lower, upper = 0, 0
        else:
            lower, upper = bounds[reg] if isinstance(reg.bounds, ByModel) else reg.bounds
        items.append(
            Item(reg.name, reg.address, reg.size, reg.writable, reg.eeprom, lower, upper, reg.signed,
                 default, reg)
        )  # fmt: skip
    for block in model.indirect:
        for k in range(block.pairs):
            number = block.first_number + k
            data_address = block.data_base + k
            # Each Indirect Address points at its own data byte by default; targets are RAM (64..661).
            items.append(
                Item(f"indirect_address_{number}", block.address_base + 2 * k, 2, True, False, 64,
                     MEMORY_SIZE - 1, False, data_address)
            )  # fmt: skip
            items.append(Item(f"indirect_data_{number}", data_address, 1, True, False, 0, 255, False, 0))
    return tuple(sorted(items, key=lambda item: item.address))


def encode(item: Item, value: int) -> bytes:
    """Little-endian bytes of ``value`` for ``item`` (two's complement when signed)."""
    return (value % (1 << (8 * item.size))).to_bytes(item.size, "little")


def decode(item: Item, data: bytes) -> int:
    """The value of ``item`` held in ``data`` (``item.size`` bytes)."""
    value = int.from_bytes(data, "little")
    if item.signed and value >= 1 << (8 * item.size - 1):
        value -= 1 << (8 * item.size)
    return value


class ControlTable:
    """The memory of one servo of ``model``, all items at their factory defaults.

    Args:
        model: The servo's model.
    """

    def __init__(self, model: ModelSpec) -> None:
        self.model = model
        self.items = items_for(model)
        self._item_of = {item.reg: item for item in self.items if item.reg is not None}
        self._owner: list[Item | None] = [None] * MEMORY_SIZE
        for item in self.items:
            for address in range(item.address, item.address + item.size):
                self._owner[address] = item
        # Indirect Data address -> the Indirect Address item that says where it points.
        self._indirect: dict[int, Item] = {}
        for block in model.indirect:
            for k in range(block.pairs):
                pointer = self._owner[block.address_base + 2 * k]
                assert pointer is not None
                self._indirect[block.data_base + k] = pointer
        self._indirect_span = (min(self._indirect), max(self._indirect) + 1) if self._indirect else (0, 0)
        self._memory = bytearray(MEMORY_SIZE)
        # Decoded values mirror the memory bytes (every change goes through store or set): a read is a dict
        # lookup. Named registers by register; the Indirect arrays by address.
        self._named: dict[Register, int] = {}
        self._indexed: dict[int, int] = {}
        #: Every named register's value, read-only (the per-step path reads it without a call).
        self.values: Mapping[Register, int] = MappingProxyType(self._named)
        for item in self.items:
            self.store(item, item.default)

    # ----------------------------------------------------------------------------------------- typed access
    def has(self, reg: Register) -> bool:
        """Whether this model has register ``reg`` (an XL430 has no Current Limit)."""
        return reg in self._item_of

    def item(self, reg: Register) -> Item:
        """The item of register ``reg``.

        Raises:
            LookupError: When this model has no such register.
        """
        try:
            return self._item_of[reg]
        except KeyError:
            raise LookupError(f"expected a register of the {self.model.name}, found {reg.name}") from None

    def value(self, reg: Register) -> int:
        """The value of register ``reg`` as stored (no side effects, no access rules).

        Raises:
            LookupError: When this model has no such register.
        """
        try:
            return self._named[reg]
        except KeyError:
            raise LookupError(f"expected a register of the {self.model.name}, found {reg.name}") from None

    def set(self, reg: Register, value: int) -> None:
        """Store ``value`` in register ``reg`` (no access rules).

        Raises:
            LookupError: When this model has no such register.
        """
        try:
            item = self._item_of[reg]
        except KeyError:
            raise LookupError(f"expected a register of the {self.model.name}, found {reg.name}") from None
        self._memory[item.address : item.address + item.size] = encode(item, value)
        self._named[reg] = value

    def value_of(self, item: Item) -> int:
        """The value of ``item`` as stored."""
        return self._named[item.reg] if item.reg is not None else self._indexed[item.address]

    def store(self, item: Item, value: int) -> None:
        """Store ``value`` in ``item``: its bytes and its decoded value (no access rules)."""
        self._memory[item.address : item.address + item.size] = encode(item, value)
        if item.reg is not None:
            self._named[item.reg] = value
        else:
            self._indexed[item.address] = value

    def by_name(self) -> dict[str, int]:
        """Every item's value by name (the control channel's view)."""
        return {item.name: self.value_of(item) for item in self.items}

    # ----------------------------------------------------------------------------------------- bytes
    def through_indirect(self, address: int, end: int) -> bool:
        """Whether bytes ``address..end-1`` include an Indirect Data byte."""
        low, high = self._indirect_span
        return address < high and end > low

    def read(self, address: int, end: int) -> bytes:
        """Bytes ``address..end-1`` as a read sees them (the caller checked the span lies in the memory).

        Reserved bytes inside the table read as 0; Indirect Data bytes read their targets.
        """
        low, high = self._indirect_span
        if address < high and end > low:  # through_indirect(), inline: this runs for every read
            memory = self._memory
            return bytes(memory[self._resolve(a)] for a in range(address, end))
        return bytes(self._memory[address:end])

    def decode_write(
        self, address: int, data: bytes, eeprom_locked: bool, check: Callable[[Item, int], int]
    ) -> tuple[int, list[tuple[Item, int]]]:
        """Split a write of ``data`` at ``address`` into whole items and their new values.

        Args:
            address: First byte written.
            data: The bytes.
            eeprom_locked: True while torque is on (an EEPROM byte is then an Access Error).
            check: The servo's rules for one item's new value: an error number, 0 if it is accepted.

        Returns:
            ``(error number, [(item, value), ...])``: the first error and no items, or 0 and every item touched.
        """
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
            if not item.writable or (item.eeprom and eeprom_locked):
                return pk.ACCESS_ERROR, []
            value = decode(item, bytes(data))
            error = check(item, value)
            return (error, []) if error else (0, [(item, value)])
        # Each item touched, with the bytes written to it (indirect bytes land on their targets).
        touched: dict[Item, dict[int, int]] = {}
        for offset, byte in enumerate(data):
            target = self._resolve(address + offset)
            item = self._owner[target]
            if item is None or not item.writable:
                return pk.ACCESS_ERROR, []
            if item.eeprom and (eeprom_locked or target != address + offset):
                return pk.ACCESS_ERROR, []  # locked by torque; EEPROM is never reachable indirectly
            touched.setdefault(item, {})[target] = byte
        values = []
        for item, written in touched.items():
            if len(written) != item.size:
                return pk.DATA_LENGTH_ERROR, []
            value = decode(item, bytes(written[a] for a in range(item.address, item.address + item.size)))
            error = check(item, value)
            if error:
                return error, []
            values.append((item, value))
        return 0, values

    def _resolve(self, address: int) -> int:
        """Where a byte really lives: Indirect Data bytes stand for the address their Indirect Address holds."""
        pointer = self._indirect.get(address)
        if pointer is None:
            return address
        target = self._indexed[pointer.address]
        return address if target in self._indirect else target  # no chains: an indirect byte is then plain
