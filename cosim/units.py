"""Units: FMI ``BaseUnit`` exponents, factor and offset of a unit string.

FMI 2.0 and 3.0 describe a unit by its exponents of the SI base units (and ``rad``) and
a factor and offset to them: a value ``v`` in the unit is

.. math:: v_{base} = \\text{factor} \\cdot v + \\text{offset}

in the base units ``kg^e1 m^e2 s^e3 A^e4 K^e5 mol^e6 cd^e7 rad^e8``.
:func:`parse` reads a unit string into a :class:`BaseUnit`; the scenario loader compares
connected variables by it (:func:`connection_check`), so ``N.m``, ``N*m`` and
``kg.m2/s2`` connect.

Grammar of a unit string (the FMI/Modelica spelling, and ``*``, ``^`` and ``**`` too)::

    unit    := factor { ("." | "*" | "/") factor }     # "/" divides by the next factor
    factor  := "1" | [prefix] symbol [exponent] | "(" unit ")" [exponent]
    exponent:= ["^" | "**"] integer                     # m2, m^2, s-1, s**-1
    prefix  := one of Y Z E P T G M k h da d c m u µ n p f a z y

``1/s`` and ``1/s2`` are allowed (a leading ``1``), ``1`` and ``""`` are dimensionless,
``%`` is 0.01. A symbol is matched whole before it is read as a prefix and a symbol
(``min`` is the minute, ``mm`` the millimetre, ``cd`` the candela).

Units with the same exponents and a different factor or offset (``deg`` and ``rad``,
``km`` and ``m``, ``degC`` and ``K``) are **not** converted silently: the loader refuses
the connection and says which ``scale`` and ``offset`` to write on it (the master
applies a declared conversion, ``input = scale * output + offset``). A conversion is
then explicit in the scenario and in its SSP export, and a deliberate factor between
two ends in one unit is never applied twice.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

from .errors import UnitError

#: the FMI BaseUnit attributes, in their order
BASE_NAMES = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass(frozen=True)
class BaseUnit:
    """A unit as FMI declares it: ``value_base = factor * value + offset``.

    Attributes
    ----------
    exponents : tuple of int
        Exponents of :data:`BASE_NAMES` (kg, m, s, A, K, mol, cd, rad).
    factor, offset : float
        To the base units.
    """

    exponents: tuple = (0,) * len(BASE_NAMES)
    factor: float = 1.0
    offset: float = 0.0

    def same_dimension(self, other):
        return self.exponents == other.exponents

    def __mul__(self, other):
        return BaseUnit(tuple(a + b for a, b in zip(self.exponents, other.exponents)),
                        self.factor * other.factor, 0.0)

    def __pow__(self, n):
        return BaseUnit(tuple(n * a for a in self.exponents), self.factor ** n, 0.0)

    def attributes(self):
        """The ``<BaseUnit>`` attributes: nonzero exponents, factor and offset if not 1 and 0."""
        out = {k: str(e) for k, e in zip(BASE_NAMES, self.exponents) if e}
        if self.factor != 1.0:
            out["factor"] = repr(self.factor)
        if self.offset != 0.0:
            out["offset"] = repr(self.offset)
        return out

    def shown(self):
        """The exponents as text, e.g. ``kg.m2/s2`` (``1`` when dimensionless)."""
        up = [f"{k}{e if e != 1 else ''}" for k, e in zip(BASE_NAMES, self.exponents) if e > 0]
        down = [f"{k}{-e if e != -1 else ''}" for k, e in zip(BASE_NAMES, self.exponents) if e < 0]
        text = ".".join(up) or "1"
        if not down:
            return text
        return f"{text}/{down[0]}" if len(down) == 1 else f"{text}/({'.'.join(down)})"


def _base(**exponents):
    return tuple(exponents.get(k, 0) for k in BASE_NAMES)


#: symbols: (exponents, factor, offset); an offset only on a whole unit string (degC)
_SYMBOLS = {
    "kg": (_base(kg=1), 1.0, 0.0),
    "g": (_base(kg=1), 1e-3, 0.0),
    "m": (_base(m=1), 1.0, 0.0),
    "s": (_base(s=1), 1.0, 0.0),
    "min": (_base(s=1), 60.0, 0.0),
    "h": (_base(s=1), 3600.0, 0.0),
    "A": (_base(A=1), 1.0, 0.0),
    "K": (_base(K=1), 1.0, 0.0),
    "degC": (_base(K=1), 1.0, 273.15),
    "mol": (_base(mol=1), 1.0, 0.0),
    "cd": (_base(cd=1), 1.0, 0.0),
    "rad": (_base(rad=1), 1.0, 0.0),
    "deg": (_base(rad=1), math.pi / 180.0, 0.0),
    "rev": (_base(rad=1), 2.0 * math.pi, 0.0),
    "rpm": (_base(rad=1, s=-1), 2.0 * math.pi / 60.0, 0.0),
    "Hz": (_base(s=-1), 1.0, 0.0),
    "N": (_base(kg=1, m=1, s=-2), 1.0, 0.0),
    "J": (_base(kg=1, m=2, s=-2), 1.0, 0.0),
    "W": (_base(kg=1, m=2, s=-3), 1.0, 0.0),
    "Pa": (_base(kg=1, m=-1, s=-2), 1.0, 0.0),
    "bar": (_base(kg=1, m=-1, s=-2), 1e5, 0.0),
    "C": (_base(A=1, s=1), 1.0, 0.0),
    "V": (_base(kg=1, m=2, s=-3, A=-1), 1.0, 0.0),
    "Ohm": (_base(kg=1, m=2, s=-3, A=-2), 1.0, 0.0),
    "F": (_base(kg=-1, m=-2, s=4, A=2), 1.0, 0.0),
    "H": (_base(kg=1, m=2, s=-2, A=-2), 1.0, 0.0),
    "Wb": (_base(kg=1, m=2, s=-2, A=-1), 1.0, 0.0),
    "T": (_base(kg=1, s=-2, A=-1), 1.0, 0.0),
    "l": (_base(m=3), 1e-3, 0.0),
    "L": (_base(m=3), 1e-3, 0.0),
    "%": (_base(), 0.01, 0.0),
}
_PREFIXES = {"Y": 1e24, "Z": 1e21, "E": 1e18, "P": 1e15, "T": 1e12, "G": 1e9, "M": 1e6, "k": 1e3,
             "h": 1e2, "da": 1e1, "d": 1e-1, "c": 1e-2, "m": 1e-3, "u": 1e-6, "µ": 1e-6, "n": 1e-9,
             "p": 1e-12, "f": 1e-15, "a": 1e-18, "z": 1e-21, "y": 1e-24}
#: symbols that take no prefix (a prefixed kilogram is a prefixed gram; no kdegC)
_NO_PREFIX = {"kg", "degC", "deg", "%", "min", "h", "rev", "rpm"}
_TOKEN = re.compile(r"\s*(?:(?P<sym>[A-Za-zµ%]+)(?:\^|\*\*)?(?P<exp>[-+]?[0-9]+)?|(?P<one>1)(?![0-9])"
                    r"|(?P<op>\*(?!\*)|[./()])(?:(?<=\))(?:\^|\*\*)?(?P<pexp>[-+]?[0-9]+))?)")


def _symbol(text, unit):
    if text in _SYMBOLS:
        return _SYMBOLS[text]
    for prefix in sorted(_PREFIXES, key=len, reverse=True):
        rest = text[len(prefix):]
        if text.startswith(prefix) and rest in _SYMBOLS and rest not in _NO_PREFIX:
            exps, factor, _ = _SYMBOLS[rest]
            return exps, factor * _PREFIXES[prefix], 0.0
    raise UnitError(f"unknown unit symbol {text!r} in {unit!r}")


def _tokens(unit):
    """The tokens of ``unit``: ``("sym", name, exponent)``, ``("one",)``, ``(op,)`` and
    ``(")", exponent)``."""
    out, i = [], 0
    while i < len(unit):
        m = _TOKEN.match(unit, i)
        if not m or m.end() == i:
            raise UnitError(f"cannot read unit {unit!r} at {unit[i:]!r} (expected symbols with optional "
                            f"integer exponents joined by '.', '*' or '/', e.g. kg.m2/s2)")
        if m["sym"]:
            out.append(("sym", m["sym"], int(m["exp"] or 1)))
        elif m["one"]:
            out.append(("one",))
        elif m["op"] == ")":
            out.append((")", int(m["pexp"] or 1)))
        else:
            out.append((m["op"],))
        i = m.end()
        while i < len(unit) and unit[i].isspace():
            i += 1
    return out


class _Reader:
    """A recursive-descent reader of the grammar in the module docstring."""

    def __init__(self, unit):
        self.unit, self.tokens, self.i = unit, _tokens(unit), 0

    def _peek(self):
        return self.tokens[self.i][0] if self.i < len(self.tokens) else None

    def _fail(self, what):
        raise UnitError(f"cannot read unit {self.unit!r}: {what}")

    def expression(self):
        result = self.factor()
        while self._peek() in (".", "*", "/"):
            op = self.tokens[self.i][0]
            self.i += 1
            f = self.factor()
            result = result * (f ** -1 if op == "/" else f)
        return result

    def factor(self):
        kind = self._peek()
        if kind is None:
            self._fail("a term is missing at its end")
        tok = self.tokens[self.i]
        self.i += 1
        if kind == "one":
            return BaseUnit()
        if kind == "sym":
            exps, factor, offset = _symbol(tok[1], self.unit)
            if offset:
                self._fail(f"{tok[1]!r} has an offset and cannot be combined with other units")
            return BaseUnit(exps, factor) ** tok[2]
        if kind == "(":
            inner = self.expression()
            if self._peek() != ")":
                self._fail("a '(' is not closed")
            exponent = self.tokens[self.i][1]
            self.i += 1
            return inner ** exponent
        self._fail(f"unexpected {kind!r}")

    def read(self):
        result = self.expression()
        if self.i != len(self.tokens):
            self._fail(f"unexpected {self.tokens[self.i][0]!r}")
        return result


def parse(unit):
    """The :class:`BaseUnit` of a unit string (see the module docstring).

    Raises
    ------
    UnitError
        A unit that cannot be parsed (an unknown symbol, an empty term, a bad exponent).
    """
    if unit is None or unit.strip() in ("", "1"):
        return BaseUnit()
    if unit.strip() in _SYMBOLS:  # whole: degC keeps its offset
        exps, factor, offset = _SYMBOLS[unit.strip()]
        return BaseUnit(exps, factor, offset)
    return _Reader(unit).read()


def declared(md):
    """``{unit name: BaseUnit}`` from a model description's ``<UnitDefinitions>`` (fmpy's
    :class:`~fmpy.model_description.ModelDescription`); a unit without a ``BaseUnit`` is
    left out (it is then parsed from its name)."""
    out = {}
    for u in getattr(md, "unitDefinitions", None) or ():
        b = getattr(u, "baseUnit", None)
        if b is None:
            continue
        exps = tuple(int(getattr(b, k, 0) or 0) for k in BASE_NAMES)
        out[u.name] = BaseUnit(exps, float(b.factor if b.factor is not None else 1.0),
                               float(b.offset if b.offset is not None else 0.0))
    return out


def of(unit, definitions, where):
    """The :class:`BaseUnit` of the unit of variable ``where``: its FMU's declaration
    (``definitions``, :func:`declared`), else parsed from the string.

    Raises
    ------
    UnitError
        Naming ``where`` when the unit is not declared and cannot be parsed.
    """
    if unit in (definitions or {}):
        return definitions[unit]
    try:
        return parse(unit)
    except UnitError as exc:
        raise UnitError(f"'{where}' has unit [{unit}], which is not declared in its FMU's "
                        f"UnitDefinitions and cannot be read: {exc}") from None


def connection_check(src_ref, src_unit, src_base, dst_ref, dst_unit, dst_base):
    """``None`` when a connection from unit ``src`` to unit ``dst`` needs no conversion (the
    same BaseUnit: exponents, factor and offset), else the one-line reason to refuse it;
    for equal exponents it names the ``scale`` and ``offset`` to declare, since
    ``dst = (src_factor * src + src_offset - dst_offset) / dst_factor``."""
    if src_base == dst_base or (src_base.same_dimension(dst_base) and _close(src_base, dst_base)):
        return None
    text = f"unit mismatch: '{src_ref}' is [{src_unit}], '{dst_ref}' is [{dst_unit}]"
    if not src_base.same_dimension(dst_base):
        return (f"{text}; declare a conversion with scale/offset (their base units differ: "
                f"{src_base.shown()} against {dst_base.shown()})")
    scale = src_base.factor / dst_base.factor
    offset = (src_base.offset - dst_base.offset) / dst_base.factor
    return (f"{text}, the same dimension with another factor: declare the conversion "
            f"scale = {scale!r}, offset = {offset!r} on this connection")


def _close(a, b):
    return math.isclose(a.factor, b.factor, rel_tol=1e-12) and math.isclose(a.offset, b.offset, abs_tol=1e-12)


def unit_definitions(units, element_factory):
    """The ``<UnitDefinitions>`` element of ``units`` (unit strings), each ``<Unit>`` with
    its ``<BaseUnit>`` from :func:`parse`; ``element_factory`` is
    ``xml.etree.ElementTree`` (or lxml's ``etree``). Called by :mod:`cosim.fmubuild.build` for
    every FMU it writes, FMI 2.0 and 3.0 alike.

    Raises
    ------
    UnitError
        A unit that cannot be parsed.
    """
    ud = element_factory.Element("UnitDefinitions")
    for unit in units:
        u = element_factory.SubElement(ud, "Unit", name=unit)
        element_factory.SubElement(u, "BaseUnit", parse(unit).attributes())
    return ud
