"""Registration of the kit's :class:`~controllers_fmu.slavekit.declarations.Variable` rows
with pythonfmu3 (FMI 3.0).

The same rows as the FMI 2.0 edition, the same names, causalities, variabilities,
initials, descriptions and start values, as FMI 3.0 types: Real -> ``Float64`` (with the
unit that ends its description, ``"... [N.m]"`` -> ``unit="N.m"``), Integer -> ``Int32``,
Boolean -> ``Boolean``. Causality, variability and initial are translated by member name,
so a row may carry pythonfmu's FMI 2.0 enumerations or pythonfmu3's.

A stored Float64 declares ``cosim_item = (container, key)``, the subscript its getter and
setter are (``slave.<vector>[k]``, ``slave.par[name]``, ``slave.__dict__[name]``): adrc-cosim's
FMI 3.0 export layer then reads and writes it in C (``cosim/fmi3_export/slave_loader3.py``),
as the FMI 2.0 build's guard does for the vector elements.
"""
from __future__ import annotations

import re

from pythonfmu3 import Boolean, Float64, Int32
from pythonfmu3.enums import Fmi3Causality, Fmi3Initial, Fmi3Variability

_TYPES = {"Real": (Float64, float), "Integer": (Int32, int), "Boolean": (Boolean, bool)}

_ENUMS = {"causality": Fmi3Causality, "variability": Fmi3Variability, "initial": Fmi3Initial}

_UNIT_RE = re.compile(r"\[([^\[\]]+)\]\s*$")


def unit_of(description):
    """The unit a description ends with (``"torque [N.m]"`` -> ``"N.m"``), or None."""
    m = _UNIT_RE.search(description or "")
    return m.group(1).strip() if m else None


def fmi3_kind(kind):
    """pythonfmu3 keywords for a row's ``kind`` (enumerations translated by member name)."""
    return {key: _ENUMS[key][value.name] if key in _ENUMS else value for key, value in kind.items()}


def register(slave, var):
    """Register one :class:`Variable` of ``slave`` with pythonfmu3."""
    cls, convert = _TYPES[var.fmi_type]
    kw = fmi3_kind(var.kind)
    store = slave.par if var.in_table else slave.__dict__
    item = None
    if var.getter is not None:
        kw["getter"] = lambda: var.getter(slave)
    elif var.index is not None:
        values, i = store[var.attribute], var.index
        item = (values, i)
        kw["getter"] = lambda: values[i]
        kw["setter"] = lambda v: values.__setitem__(i, convert(v))
    else:
        key = var.attribute
        item = (store, key)
        kw["getter"] = lambda: store[key]
        kw["setter"] = lambda v: store.__setitem__(key, convert(v))
    if var.fmi_type == "Real":
        kw["unit"] = unit_of(var.description)
    fmi_var = cls(var.name, description=var.description, **kw)
    if item is not None and var.fmi_type == "Real":
        fmi_var.cosim_item = item  # the layer's fast Float64 path reads/writes container[key] directly
    slave.register_variable(fmi_var)
