"""Units as written in files, and conversion between units of one quantity.

Spellings are folded (``"uV"``, ``"µV"``, ``"microvolt"``; ``"deg"``, ``"degrees"``, ``"°"``)
to one symbol per unit. Each unit belongs to a quantity (voltage, angle, force, torque,
pressure) with a factor to that quantity's base unit; :func:`convert` refuses to cross
quantities.
"""

from __future__ import annotations

import math

import numpy as np

from myodrive.errors import ParameterError
from myodrive.recording import FloatArray

# symbol -> (quantity, factor to the quantity's base unit)
UNITS: dict[str, tuple[str, float]] = {
    "V": ("voltage", 1.0),
    "mV": ("voltage", 1e-3),
    "uV": ("voltage", 1e-6),
    "deg": ("angle", math.pi / 180.0),
    "rad": ("angle", 1.0),
    "N": ("force", 1.0),
    "kN": ("force", 1e3),
    "kgf": ("force", 9.80665),
    "lbf": ("force", 4.4482216152605),
    "N m": ("torque", 1.0),
    "Pa": ("pressure", 1.0),
    "kPa": ("pressure", 1e3),
    "bar": ("pressure", 1e5),
}
_SPELLINGS: dict[str, str] = {
    "v": "V", "volt": "V", "volts": "V",
    "mv": "mV", "millivolt": "mV", "millivolts": "mV",
    "uv": "uV", "µv": "uV", "μv": "uV", "microvolt": "uV", "microvolts": "uV",
    "deg": "deg", "degree": "deg", "degrees": "deg", "°": "deg", "grados": "deg", "graus": "deg",
    "rad": "rad", "radian": "rad", "radians": "rad",
    "n": "N", "newton": "N", "newtons": "N", "kn": "kN",
    "kgf": "kgf", "kg": "kgf", "kp": "kgf", "lbf": "lbf",
    "nm": "N m", "n m": "N m", "n*m": "N m", "n.m": "N m", "n·m": "N m",
    "pa": "Pa", "kpa": "kPa", "bar": "bar",
}  # fmt: skip


def parse_unit(text: str) -> str | None:
    """The symbol of a written unit (``"mV"``, ``"uV"``, ``"deg"``, ...), or None."""
    return _SPELLINGS.get(" ".join(text.strip().lower().split()))


def quantity(unit: str) -> str | None:
    """The quantity a unit measures (``"voltage"``, ``"angle"``, ...), or None."""
    symbol = parse_unit(unit)
    return None if symbol is None else UNITS[symbol][0]


def convert(values: FloatArray, from_unit: str, to_unit: str) -> FloatArray:
    """``values`` in ``from_unit`` expressed in ``to_unit`` (both written in any spelling).

    Raises
    ------
    ParameterError
        A unit is unknown, or the two measure different quantities.
    """
    source, target = parse_unit(from_unit), parse_unit(to_unit)
    if source is None or target is None:
        bad = from_unit if source is None else to_unit
        raise ParameterError(f"unknown unit {bad!r}; known: {sorted(UNITS)}")
    (q_from, f_from), (q_to, f_to) = UNITS[source], UNITS[target]
    if q_from != q_to:
        raise ParameterError(f"cannot convert {q_from} [{source}] to {q_to} [{target}]")
    result: FloatArray = np.asarray(values, dtype=np.float64) * (f_from / f_to)
    return result
