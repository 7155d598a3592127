"""Units of described parameters: each ``unit`` of a description's ``[parameters]`` parsed by pint
and its value converted to coherent SI, the units the model computes in (kg, m, s, N, Pa, rad …).

``"-"``, ``""`` and ``"1"`` mean dimensionless. The SI unit kept beside a converted value is
spelt from the given one, each factor replaced by its coherent SI unit (``"kN/m"`` → ``"N/m"``,
``"t"`` → ``"kg"``, ``"deg"`` → ``"rad"``, ``"%"`` → ``"-"``); a unit that is SI already keeps
its spelling.

pint is imported only for a unit outside :data:`KNOWN_SI`, the coherent SI spellings the shipped
descriptions use (pint's own answer for each, tested in ``tests/test_units.py``): importing pint
and building its registry takes 1–2 s and imports dask and scipy, which a bad file's one-line
error must not wait for (``tests/test_cli_startup.py``, docs/speed.md).
"""
from __future__ import annotations

import functools
import math

from railhunt.errors import RailhuntInputError

#: Spellings of "no unit" [-].
DIMENSIONLESS = ("-", "", "1")

# coherent SI symbols of the derived units a vehicle uses, by their dimensions (pint's names)
_DERIVED = {
    (("[length]", 1), ("[mass]", 1), ("[time]", -2)): "N",
    (("[length]", -1), ("[mass]", 1), ("[time]", -2)): "Pa",
    (("[length]", 2), ("[mass]", 1), ("[time]", -2)): "J",
    (("[length]", 2), ("[mass]", 1), ("[time]", -3)): "W",
}
_BASE = {"[length]": "m", "[mass]": "kg", "[time]": "s", "[current]": "A", "[temperature]": "K",
         "[substance]": "mol", "[luminosity]": "cd"}


#: Units that pint reads as coherent SI already (no conversion, spelling kept): answered without
#: importing pint. Each is checked against pint (``tests/test_units.py``).
KNOWN_SI = frozenset({"m", "kg", "s", "N", "Pa", "rad", "N/m", "N s/m", "kg m^2", "m/s", "m/s^2", "1/m", "1/s",
                      "N m", "N m/rad", "N/rad", "N s/rad", "N m s/rad", "W", "J"})


@functools.lru_cache(maxsize=1)
def registry():
    """pint's unit registry (built once per process: it takes a fraction of a second)."""
    import pint

    return pint.UnitRegistry()


def _factor_symbols(ureg, name: str) -> dict:
    """The coherent SI unit of one factor of a unit (pint's name) as symbol → exponent."""
    dims = tuple(sorted(dict(ureg.get_dimensionality(name)).items()))
    if not dims:
        # pint counts angles as dimensionless: a degree's root unit is the radian, a percent's none
        root = dict(ureg.get_root_units(name)[1]._units)
        return {"rad": root["radian"]} if "radian" in root else {}
    if dims in _DERIVED:
        return {_DERIVED[dims]: 1}
    out = {}
    for dim, e in dims:
        out[_BASE[dim]] = out.get(_BASE[dim], 0) + e
    root = dict(ureg.get_root_units(name)[1]._units)
    if "radian" in root:        # e.g. rpm: revolutions per minute → rad/s
        out["rad"] = root["radian"]
    return out


def _spell(symbols: dict) -> str:
    """symbol → exponent as the descriptions write units: "N s/m", "kg m^2", "N/(m s)"."""
    def part(items):
        return " ".join(s if e == 1 else f"{s}^{e:g}" for s, e in items)

    num = [(s, e) for s, e in symbols.items() if e > 0]
    den = [(s, -e) for s, e in symbols.items() if e < 0]
    if not num and not den:
        return "-"
    if not den:
        return part(num)
    below = part(den)
    return f"{part(num) or '1'}/{below if len(den) == 1 else '(' + below + ')'}"


@functools.lru_cache(maxsize=None)
def si_unit(unit: str) -> tuple[str, bool]:
    """The coherent SI unit of ``unit`` and whether ``unit`` is that already (no conversion).

    Raises ``ValueError`` (or pint's own errors) for a unit pint cannot parse; see :func:`to_si`.
    """
    text = unit.strip()
    if text in DIMENSIONLESS:
        return "-", True
    if text in KNOWN_SI:
        return text, True
    return pint_si_unit(text)


def pint_si_unit(text: str) -> tuple[str, bool]:
    """:func:`si_unit` by pint alone (no :data:`KNOWN_SI` shortcut)."""
    ureg = registry()
    parsed = ureg.parse_units(text)
    symbols = {}
    for name, e in dict(parsed._units).items():
        for s, k in _factor_symbols(ureg, name).items():
            symbols[s] = symbols.get(s, 0) + k * e
    si = _spell({s: e for s, e in symbols.items() if e != 0})
    one = ureg.Quantity(1.0, parsed).to(ureg.parse_units(si) if si != "-" else "").magnitude
    return (text, True) if one == 1.0 else (si, False)


def to_si(value, unit, where: str):
    """A described parameter's value in coherent SI and its SI unit.

    Parameters
    ----------
    value : number, list of numbers or str
        As the file gives it [``unit``]; a text value (a profile name) is returned as it is.
    unit : str
        Any unit pint parses ("mm", "t", "kN/m", "N s/m", "kg m^2", "deg", "%"), or "-", "" or
        "1" for none.
    where : str
        The file and parameter, for the error message.

    Returns
    -------
    (value, unit)
        The value [SI] and the SI unit's spelling ("-" for none).

    Raises
    ------
    RailhuntInputError
        A unit that pint cannot parse (one line naming ``where`` and the unit).
    """
    try:
        si, same = si_unit(unit)
    except Exception as exc:    # pint raises parse, lookup and syntax errors of many types
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise RailhuntInputError(f"{where}: unit {unit!r} is not a unit ({why}); "
                                 "write e.g. \"m\", \"mm\", \"kN/m\", or \"-\" for none") from None
    if same:
        return value, si

    def convert(v):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return v
        if not math.isfinite(v):
            return float(v)
        ureg = registry()
        return float(ureg.Quantity(float(v), unit.strip()).to(ureg.parse_units(si) if si != "-" else "").magnitude)

    return ([convert(v) for v in value] if isinstance(value, list) else convert(value)), si
