"""Modelica unit strings as FMI base units: SI exponents and a factor.

The grammar is the Modelica Language Specification's (section 19.1, "unit expressions"):
factors joined by ".", one "/" before the denominator, an integer exponent written after the
operand ("m2", "s-1"), "1" for a dimensionless numerator; an operand is a unit symbol, or a
prefix and a symbol ("mm", "ms", "kN"), the symbol read first ("m" is the metre, "min" the
minute). FMI 2.0 (section 2.2.2) writes such a unit as a BaseUnit: the exponents of kg, m, s,
A, K, mol, cd, rad and the factor and offset with value_SI = factor * value + offset.

`base_unit("mm/s")` gives ``{"m": 1, "s": -1, "factor": 0.001}``, `base_unit("degC")` an
offset, and None for a string it cannot read (the unit is then written without a BaseUnit,
as before, and nothing converts it).
"""
from __future__ import annotations

import math
import re

DIMENSIONS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

# symbol -> (exponents by DIMENSIONS, factor to SI, offset to SI)
_SYMBOLS: dict[str, tuple[tuple[int, ...], float, float]] = {
    "1": ((0,) * 8, 1.0, 0.0),
    "m": ((0, 1, 0, 0, 0, 0, 0, 0), 1.0, 0.0),
    "s": ((0, 0, 1, 0, 0, 0, 0, 0), 1.0, 0.0),
    "g": ((1, 0, 0, 0, 0, 0, 0, 0), 1e-3, 0.0),
    "A": ((0, 0, 0, 1, 0, 0, 0, 0), 1.0, 0.0),
    "K": ((0, 0, 0, 0, 1, 0, 0, 0), 1.0, 0.0),
    "mol": ((0, 0, 0, 0, 0, 1, 0, 0), 1.0, 0.0),
    "cd": ((0, 0, 0, 0, 0, 0, 1, 0), 1.0, 0.0),
    "rad": ((0, 0, 0, 0, 0, 0, 0, 1), 1.0, 0.0),
    "deg": ((0, 0, 0, 0, 0, 0, 0, 1), math.pi / 180, 0.0),
    "N": ((1, 1, -2, 0, 0, 0, 0, 0), 1.0, 0.0),
    "Pa": ((1, -1, -2, 0, 0, 0, 0, 0), 1.0, 0.0),
    "J": ((1, 2, -2, 0, 0, 0, 0, 0), 1.0, 0.0),
    "W": ((1, 2, -3, 0, 0, 0, 0, 0), 1.0, 0.0),
    "Hz": ((0, 0, -1, 0, 0, 0, 0, 0), 1.0, 0.0),
    "V": ((1, 2, -3, -1, 0, 0, 0, 0), 1.0, 0.0),
    "Ohm": ((1, 2, -3, -2, 0, 0, 0, 0), 1.0, 0.0),
    "min": ((0, 0, 1, 0, 0, 0, 0, 0), 60.0, 0.0),
    "h": ((0, 0, 1, 0, 0, 0, 0, 0), 3600.0, 0.0),
    "degC": ((0, 0, 0, 0, 1, 0, 0, 0), 1.0, 273.15),
}
_PREFIXES = {"Y": 1e24, "Z": 1e21, "E": 1e18, "P": 1e15, "T": 1e12, "G": 1e9, "M": 1e6, "k": 1e3, "h": 1e2,
             "da": 1e1, "d": 1e-1, "c": 1e-2, "m": 1e-3, "u": 1e-6, "µ": 1e-6, "n": 1e-9, "p": 1e-12,
             "f": 1e-15, "a": 1e-18, "z": 1e-21, "y": 1e-24}
_OPERAND = re.compile(r"^([A-Za-zµ]+)(-?\d+)?$")


def _operand(text: str) -> tuple[tuple[int, ...], float, float] | None:
    """One factor ("mm", "s2", "N") as (exponents, factor, offset), or None."""
    if text == "1":
        return _SYMBOLS["1"]
    m = _OPERAND.match(text)
    if not m:
        return None
    name, exp = m.group(1), int(m.group(2) or 1)
    if name in _SYMBOLS:
        dims, f, off = _SYMBOLS[name]
    else:
        for p in sorted(_PREFIXES, key=len, reverse=True):  # "da" before "d"
            if name.startswith(p) and name[len(p):] in _SYMBOLS:
                dims, f, off = _SYMBOLS[name[len(p):]]
                f *= _PREFIXES[p]
                break
        else:
            return None
    if off and exp != 1:
        return None  # an offset unit (degC) stands alone
    return tuple(d * exp for d in dims), f ** exp, off


def base_unit(unit: str | None) -> dict | None:
    """The FMI BaseUnit of a Modelica unit string: the non-zero exponents by DIMENSIONS, and
    ``factor`` / ``offset`` where they differ from 1 / 0; None if it cannot be read."""
    if not unit:
        return None
    num, slash, den = unit.partition("/")
    if den.startswith("(") and den.endswith(")"):  # "kg/(m.s2)"
        den = den[1:-1]
    if "/" in den or "(" in den or (slash and not den) or not num:
        return None
    dims, factor, offset, n_factors = [0] * 8, 1.0, 0.0, 0
    for part, sign in ((num, 1), (den, -1)):
        if not part:  # no denominator
            continue
        for text in part.split("."):
            op = _operand(text)
            if op is None:
                return None
            d, f, off = op
            n_factors += 1
            if off:
                if sign < 0:
                    return None
                offset = off
            dims = [a + sign * b for a, b in zip(dims, d)]
            factor *= f if sign > 0 else 1.0 / f
    if offset and n_factors != 1:
        return None
    out: dict = {k: v for k, v in zip(DIMENSIONS, dims) if v}
    if factor != 1.0:
        out["factor"] = factor
    if offset:
        out["offset"] = offset
    return out


def conversion(theirs: dict, ours: dict) -> tuple[float, float] | None:
    """(factor, offset) from a value in the unit `theirs` to the unit `ours` (both as
    `base_unit` gives them, or as an FMU's BaseUnit), value_ours = factor * value + offset;
    None if their dimensions differ."""
    if any(theirs.get(k, 0) != ours.get(k, 0) for k in DIMENSIONS):
        return None
    fo, oo = ours.get("factor", 1.0), ours.get("offset", 0.0)
    return theirs.get("factor", 1.0) / fo, (theirs.get("offset", 0.0) - oo) / fo


__all__ = ["DIMENSIONS", "base_unit", "conversion"]
