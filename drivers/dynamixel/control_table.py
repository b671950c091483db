"""Control tables as data: registers with address, size, access and units.

A :class:`ControlTable` lists a model's registers; the data for the supported
models lives in :mod:`.models` and :mod:`.sensor_node`. Each :class:`Register`
converts between raw integers and SI values (``si = scale * (raw - offset)``)
and between raw integers and little-endian bytes, for scalars and numpy
arrays alike. Three integer encodings occur on the wire: unsigned,
two's-complement signed, and the RX-series "bit 10 is the direction" form.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np

Access = Literal["R", "RW"]
Encoding = Literal["unsigned", "signed", "sign_bit10"]

_SIGN_BIT10 = 0x400


@dataclass(frozen=True)
class Register:
    """One register of a control table.

    Attributes:
        name: snake_case name shared across models where the meaning matches
            (``"goal_position"``, ``"present_velocity"``).
        address: first byte.
        size: 1, 2 or 4 bytes, little-endian.
        access: ``"R"`` or ``"RW"``.
        default: factory value (raw).
        scale: SI value of one raw unit.
        offset: raw value of SI zero.
        unit: SI unit of :meth:`to_si` (``"rad"``, ``"rad/s"``, ``"V"``, ``"1"``).
        encoding: how the raw integer is stored.
        minimum: lowest raw value a write may set.
        maximum: highest raw value a write may set.
        eeprom: True for registers in non-volatile memory.
    """

    name: str
    address: int
    size: int
    access: Access = "RW"
    default: int = 0
    scale: float = 1.0
    offset: int = 0
    unit: str = "1"
    encoding: Encoding = "unsigned"
    minimum: int | None = None
    maximum: int | None = None
    eeprom: bool = False

    def __post_init__(self) -> None:
        if self.size not in (1, 2, 4):
            raise ValueError(f"register {self.name}: size {self.size} is not 1, 2 or 4")

    @property
    def end(self) -> int:
        """One past the last byte."""
        return self.address + self.size

    @cached_property
    def dtype(self) -> np.dtype:
        """Little-endian numpy dtype of the stored bytes."""
        kind = "i" if self.encoding == "signed" else "u"
        return np.dtype(f"<{kind}{self.size}")

    @cached_property
    def low(self) -> int:
        """Lowest raw value a write may set (``minimum``, else what the encoding holds)."""
        if self.minimum is not None:
            return self.minimum
        if self.encoding == "unsigned":
            return 0
        return -0x3FF if self.encoding == "sign_bit10" else -(1 << (8 * self.size - 1))

    @cached_property
    def high(self) -> int:
        """Highest raw value a write may set (``maximum``, else what the encoding holds)."""
        if self.maximum is not None:
            return self.maximum
        if self.encoding == "unsigned":
            return (1 << (8 * self.size)) - 1
        return 0x3FF if self.encoding == "sign_bit10" else (1 << (8 * self.size - 1)) - 1

    def decode(self, data: bytes | bytearray, at: int = 0) -> int:
        """Signed raw value of the register bytes at ``data[at:]``."""
        raw = int.from_bytes(data[at : at + self.size], "little", signed=self.encoding == "signed")
        if self.encoding == "sign_bit10" and raw & _SIGN_BIT10:
            return -(raw & 0x3FF)
        return raw

    def encode(self, value: int) -> bytes:
        """Register bytes of signed raw ``value`` (inverse of :meth:`decode`)."""
        value = int(value)
        if self.encoding == "sign_bit10":
            value = min(abs(value), 0x3FF) | (_SIGN_BIT10 if value < 0 else 0)
        elif self.encoding == "unsigned":
            value &= (1 << (8 * self.size)) - 1
        return value.to_bytes(self.size, "little", signed=self.encoding == "signed")

    def decode_array(self, block: np.ndarray) -> np.ndarray:
        """Signed raw values from an (N, size) uint8 array of register bytes."""
        raw = np.ascontiguousarray(block).view(self.dtype).reshape(-1).astype(np.int64)
        if self.encoding == "sign_bit10":
            raw = np.where(raw & _SIGN_BIT10, -(raw & 0x3FF), raw & 0x3FF)
        return raw

    def encode_array(self, raw: np.ndarray) -> np.ndarray:
        """(N, size) uint8 register bytes of signed raw values."""
        raw = np.asarray(raw, dtype=np.int64)
        if self.encoding == "sign_bit10":
            raw = np.minimum(np.abs(raw), 0x3FF) | np.where(raw < 0, _SIGN_BIT10, 0)
        return raw.astype(self.dtype).view(np.uint8).reshape(-1, self.size)

    def to_si(self, raw):
        """SI value(s) of signed raw value(s)."""
        if isinstance(raw, np.ndarray):
            return self.scale * (raw.astype(float) - self.offset)
        return self.scale * (raw - self.offset)

    def from_si(self, value):
        """Nearest raw value(s) of SI value(s), clipped to :attr:`low`/:attr:`high`."""
        if isinstance(value, np.ndarray):
            raw = np.rint(value.astype(float) / self.scale) + self.offset
            return np.clip(raw, self.low, self.high).astype(np.int64)
        return min(max(round(value / self.scale) + self.offset, self.low), self.high)

    def accepts(self, raw: int) -> bool:
        """True if a write of signed raw ``raw`` is in range."""
        return self.low <= raw <= self.high


@dataclass(frozen=True)
class ControlTable:
    """The registers of one device model, plus the facts the bus and driver need.

    Attributes:
        model: model name, e.g. ``"RX-28"``.
        model_number: value of register 0.
        registers: every register, in address order.
        protocols: protocol versions the model speaks.
        baud_rates: baud register value → bits per second.
        bulk_read: True if the model answers BULK_READ (0x92).
        effort_register: the register that measures output effort
            (``"present_load"`` or ``"present_current"``).
        torque_per_effort: N·m per SI unit of ``effort_register`` (stall torque
            for a load ratio, torque constant for a current).
        eeprom_needs_torque_off: True if EEPROM writes are refused while torque is on.
    """

    model: str
    model_number: int
    registers: tuple[Register, ...]
    protocols: tuple[int, ...]
    baud_rates: Mapping[int, float]
    bulk_read: bool = False
    effort_register: str = "present_load"
    torque_per_effort: float = 0.0
    eeprom_needs_torque_off: bool = False
    _by_name: dict[str, Register] = field(init=False, repr=False, compare=False)
    _at: tuple[Register | None, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        by_name: dict[str, Register] = {}
        last_end = 0
        for reg in sorted(self.registers, key=lambda r: r.address):
            if reg.name in by_name:
                raise ValueError(f"control table {self.model}: register {reg.name} declared twice")
            if reg.address < last_end:
                raise ValueError(f"control table {self.model}: register {reg.name} overlaps the previous one")
            by_name[reg.name] = reg
            last_end = reg.end
        object.__setattr__(self, "_by_name", by_name)
        at: list[Register | None] = [None] * last_end
        for reg in self.registers:
            at[reg.address : reg.end] = [reg] * reg.size
        object.__setattr__(self, "_at", tuple(at))

    def __getitem__(self, name: str) -> Register:
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"control table {self.model} has no register {name!r}") from None

    def __contains__(self, name: str) -> bool:
        return name in self._by_name

    @property
    def size(self) -> int:
        """Bytes of memory the table spans."""
        return max(r.end for r in self.registers)

    def defaults(self) -> bytearray:
        """Factory memory image (unlisted bytes are zero)."""
        memory = bytearray(self.size)
        for reg in self.registers:
            memory[reg.address : reg.end] = reg.encode(reg.default)
        return memory

    def overlapping(self, address: int, size: int) -> list[Register]:
        """Registers touched by ``size`` bytes from ``address``, in address order."""
        return list(dict.fromkeys(r for r in self._at[address : address + size] if r is not None))

    def baud_code(self, bps: float) -> int:
        """Register value for ``bps`` within 3 %; ``ValueError`` naming the model otherwise."""
        for code, rate in self.baud_rates.items():
            if abs(rate - bps) <= 0.03 * bps:
                return code
        raise ValueError(f"{self.model} cannot run at {bps:.0f} bps")
