"""The DYNAMIXEL X-series control table (Protocol 2.0), the supported models and the units (stdlib only).

One home for the addresses, sizes, units and bit names that the backend and the emulator share. Source:
the ROBOTIS e-manual's X-series pages (XM430-W350, XH430-W350, ... "Control Table of EEPROM Area" /
"Control Table of RAM Area", "Hardware Error Status(70)", "Baud Rate(8)", "Profile Velocity(112)",
"Profile Acceleration(108)") and the specification tables (stall torque and current at 12 V).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Item:
    """One control-table item: ``address``, ``size`` (bytes), ``signed``, ``eeprom`` (writable only with torque
    off), ``writable``, factory ``default``."""

    address: int
    size: int
    signed: bool = False
    eeprom: bool = False
    writable: bool = True
    default: int = 0


MODEL_NUMBER = Item(0, 2, eeprom=True, writable=False)
FIRMWARE_VERSION = Item(6, 1, eeprom=True, writable=False, default=46)
ID = Item(7, 1, eeprom=True, default=1)
BAUD_RATE = Item(8, 1, eeprom=True, default=1)
RETURN_DELAY_TIME = Item(9, 1, eeprom=True, default=250)
DRIVE_MODE = Item(10, 1, eeprom=True)
OPERATING_MODE = Item(11, 1, eeprom=True, default=3)
HOMING_OFFSET = Item(20, 4, signed=True, eeprom=True)
MOVING_THRESHOLD = Item(24, 4, eeprom=True, default=10)
CURRENT_LIMIT = Item(38, 2, eeprom=True, default=1193)
ACCELERATION_LIMIT = Item(40, 4, eeprom=True, default=32767)
VELOCITY_LIMIT = Item(44, 4, eeprom=True, default=350)
MAX_POSITION_LIMIT = Item(48, 4, eeprom=True, default=4095)
MIN_POSITION_LIMIT = Item(52, 4, eeprom=True, default=0)
SHUTDOWN = Item(63, 1, eeprom=True, default=0x34)
TORQUE_ENABLE = Item(64, 1)
LED = Item(65, 1)
HARDWARE_ERROR_STATUS = Item(70, 1, writable=False)
PROFILE_ACCELERATION = Item(108, 4)
PROFILE_VELOCITY = Item(112, 4)
GOAL_POSITION = Item(116, 4, signed=True)
MOVING = Item(122, 1, writable=False)
PRESENT_CURRENT = Item(126, 2, signed=True, writable=False)
PRESENT_VELOCITY = Item(128, 4, signed=True, writable=False)
PRESENT_POSITION = Item(132, 4, signed=True, writable=False)
PRESENT_INPUT_VOLTAGE = Item(144, 2, writable=False, default=120)
PRESENT_TEMPERATURE = Item(146, 1, writable=False, default=36)
INDIRECT_ADDRESS_1 = Item(168, 2)
"""Indirect Address n (n = 1..28) at 168 + 2 (n - 1) names the item behind Indirect Data n at 224 + n - 1."""
INDIRECT_DATA_1 = Item(224, 1)
INDIRECT_COUNT = 28

ITEMS: dict[str, Item] = {name: item for name, item in globals().items() if isinstance(item, Item)}
"""Every item above by its upper-case name."""

POSITION_MODE = 3
EXTENDED_POSITION_MODE = 4
OPERATING_MODES = {"position": POSITION_MODE, "extended_position": EXTENDED_POSITION_MODE}
"""Operating Mode(11) values the backend drives. Max/Min Position Limit apply only in ``position``."""
DRIVE_MODE_REVERSE = 0x01
DRIVE_MODE_TIME_BASED = 0x04
"""Drive Mode(10) bits: reverse direction, time-based profile (the backend needs velocity-based: bit clear)."""

COUNTS_PER_REV = 4096
"""Encoder pulses per output revolution (12-bit absolute encoder)."""
ONE_TURN = (0, 4095)
"""Goal / position-limit range in Position Control Mode, pulses."""
EXTENDED_RANGE = (-1_048_575, 1_048_575)
"""Goal Position range in Extended Position Control Mode, pulses."""
VELOCITY_UNIT = 0.229
"""rev/min per unit of Present Velocity, Profile Velocity, Velocity Limit."""
ACCELERATION_UNIT = 214.577
"""rev/min^2 per unit of Profile Acceleration."""
CURRENT_UNIT = 2.69e-3
"""A per unit of Present Current (X430 and X540 W-series)."""
RETURN_DELAY_UNIT = 2e-6
"""s per unit of Return Delay Time."""

BAUD_RATES = {0: 9600, 1: 57600, 2: 115200, 3: 1_000_000, 4: 2_000_000, 5: 3_000_000, 6: 4_000_000, 7: 4_500_000}
"""Baud Rate(8) value -> bit/s."""

HARDWARE_ERRORS = {0x01: "input voltage", 0x04: "overheating", 0x08: "motor encoder", 0x10: "electrical shock",
                   0x20: "overload"}
"""Hardware Error Status(70) bit -> name."""


def hardware_error_names(bits: int) -> tuple[str, ...]:
    """The names of the set bits of Hardware Error Status ``bits`` (unknown bits as ``bit N``)."""
    if not bits:
        return ()
    names = [name for bit, name in HARDWARE_ERRORS.items() if bits & bit]
    names += [f"bit {n}" for n in range(8) if bits & (1 << n) and (1 << n) not in HARDWARE_ERRORS]
    return tuple(names)


@dataclass(frozen=True)
class Model:
    """A supported servo: ``name``, ``number`` (Model Number(0)), ``torque_per_amp`` (N m/A at the horn: stall
    torque over stall current at 12 V, a linear approximation of the performance graph)."""

    name: str
    number: int
    torque_per_amp: float


MODELS: dict[int, Model] = {m.number: m for m in (
    Model("XM430-W210", 1030, 3.0 / 2.3),
    Model("XM430-W350", 1020, 4.1 / 2.3),
    Model("XM540-W150", 1130, 7.3 / 4.4),
    Model("XM540-W270", 1120, 10.6 / 4.4),
    Model("XH430-W210", 1010, 2.5 / 1.3),
    Model("XH430-W350", 1000, 3.4 / 1.3),
    Model("XH540-W150", 1110, 7.1 / 4.9),
    Model("XH540-W270", 1100, 9.9 / 4.9),
)}
"""Supported models by Model Number."""
MODELS_BY_NAME: dict[str, Model] = {m.name: m for m in MODELS.values()}
OTHER_MODELS = {1060: "XL430-W250", 1200: "XL330-M288", 1190: "XL330-M077", 1070: "XC430-W150"}
"""Known but unsupported model numbers (named in the refusal)."""


def model_name(number: int) -> str:
    """The model's name, or ``model number N``."""
    known = MODELS.get(number)
    return known.name if known else OTHER_MODELS.get(number, f"model number {number}")


def to_unsigned(value: int, size: int) -> int:
    """``value`` as the unsigned ``size``-byte word on the wire (two's complement)."""
    return value & ((1 << (8 * size)) - 1)


def to_signed(word: int, size: int) -> int:
    """The unsigned ``size``-byte ``word`` read back as a signed integer."""
    bits = 8 * size
    return word - (1 << bits) if word & (1 << (bits - 1)) else word


__all__ = [name for name in ITEMS] + [
    "ACCELERATION_UNIT", "BAUD_RATES", "COUNTS_PER_REV", "CURRENT_UNIT", "DRIVE_MODE_REVERSE", "DRIVE_MODE_TIME_BASED",
    "EXTENDED_POSITION_MODE", "EXTENDED_RANGE", "HARDWARE_ERRORS", "INDIRECT_COUNT", "ITEMS", "Item", "MODELS",
    "MODELS_BY_NAME", "Model", "ONE_TURN", "OPERATING_MODES", "OTHER_MODELS", "POSITION_MODE", "RETURN_DELAY_UNIT",
    "VELOCITY_UNIT", "hardware_error_names", "model_name", "to_signed", "to_unsigned"]
