"""Slave variables declared as one table, and their registration with pythonfmu.

A slave's ``VARIABLES`` is a flat sequence of :class:`Variable` rows in value-reference
order. Each row names the FMI variable, where its value lives on the slave and its
default there, its description (ending in ``[unit]`` for a Real), its causality,
variability and initial (:data:`PARAMETER`, :data:`TUNABLE_PARAMETER`, :data:`INPUT`,
:data:`OUTPUT`), and its FMI
type, taken from the default: ``bool`` -> Boolean, ``int`` -> Integer, ``float`` -> Real.

Storage:

* a scalar is the slave attribute of the same name, with pythonfmu's default accessors;
* an element ``name[k]`` of a vector is ``slave.<name>[k - 1]``, a list made once; it
  declares ``cosim_item = (list, k - 1)`` for the build's fast exchange (cosim/fmu_guard.py);
* a row of a plant's parameter table lives in the dict ``slave.par`` (converted to the
  variable's type when set), which ``make_model`` passes to the parameter dataclass;
* a row with a ``getter`` (a function of the slave) is computed when read and stored nowhere.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Any, Callable, Mapping, Optional

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Variability, Integer, Real

#: a fixed parameter
PARAMETER = MappingProxyType({"causality": Fmi2Causality.parameter, "variability": Fmi2Variability.fixed})

#: a tunable parameter: a host may set it between steps (a scenario event); the slave
#: applies it at its next sample
TUNABLE_PARAMETER = MappingProxyType({"causality": Fmi2Causality.parameter, "variability": Fmi2Variability.tunable})

#: a continuous input
INPUT = MappingProxyType({"causality": Fmi2Causality.input})

#: an output with an exact start value (fmpy's validation needs one for the ModelStructure)
OUTPUT = MappingProxyType({"causality": Fmi2Causality.output, "initial": Fmi2Initial.exact})

_TYPES = {"Real": (Real, float), "Integer": (Integer, int), "Boolean": (Boolean, bool)}


@dataclass(frozen=True)
class Variable:
    """One FMI variable of a slave (see the module docstring).

    Attributes
    ----------
    name : str
        FMI name, ``k`` or ``tau[2]``.
    attribute : str
        The slave attribute (or ``slave.par`` key) holding the value.
    default : object
        Its default: the scalar, or the whole vector (a tuple) for an element.
    description : str
        Description, ending in ``[unit]`` for a Real.
    kind : Mapping
        pythonfmu's ``causality``, ``variability`` and ``initial`` keywords.
    index : int or None
        0-based index into the vector ``attribute``, None for a scalar.
    in_table : bool
        Stored in ``slave.par`` (a plant's parameter table).
    getter : callable or None
        ``getter(slave)`` computes the value when read (nothing is stored).
    fmi_type : str
        ``Real``, ``Integer`` or ``Boolean``.
    """

    name: str
    attribute: str
    default: Any
    description: str
    kind: Mapping
    index: Optional[int] = None
    in_table: bool = False
    getter: Optional[Callable] = None
    fmi_type: str = "Real"


def _type_of(value):
    if isinstance(value, bool):
        return "Boolean"
    return "Integer" if isinstance(value, int) else "Real"


def scalar(name, default, description, kind, *, getter=None, fmi_type=None, **extra):
    """A scalar variable stored as the slave attribute ``name`` (``extra``: more pythonfmu keywords)."""
    return Variable(name, name, default, description, MappingProxyType({**kind, **extra}),
                    getter=getter, fmi_type=fmi_type or _type_of(default))


def vector(name, default, description, kind, *, labels=None, in_table=False, getter=None):
    """The elements ``name[1]``, ``name[2]``, ... of a vector stored as the list ``slave.<name>``.

    ``description`` is formatted per element with ``i`` (1-based index) and ``a`` and ``j``
    (the element's label: ``labels[k]``, default the 1-based index). With ``getter``, element
    ``k`` reads ``getter(slave, k)`` and nothing is stored.
    """
    default = tuple(default)
    labels = labels or [str(k + 1) for k in range(len(default))]
    return tuple(
        Variable(f"{name}[{k + 1}]", name, default,
                 description.format(i=k + 1, a=labels[k], j=labels[k]), MappingProxyType(dict(kind)),
                 index=k, in_table=in_table, fmi_type=_type_of(default[k]),
                 getter=None if getter is None else (lambda slave, k=k: getter(slave, k)))
        for k in range(len(default)))


def parameter_rows(rows, *, vector_description="{doc} {{a}} [{unit}]", labels=None, unit=str):
    """Fixed parameters from a plant's ``parameter_table()`` rows, stored in ``slave.par``.

    A row's description is ``"<doc> (<source>)"`` with whitespace collapsed, followed by
    ``[unit]`` for a Real; a list value is a vector (``vector_description`` is formatted
    with ``doc`` and ``unit`` first, then per element as in :func:`vector`). ``unit`` maps
    the table's unit to the FMI unit.
    """
    out = []
    for row in rows:
        name, value, fmi_unit = row["name"], row["value"], unit(row["unit"])
        doc = " ".join(f"{row['doc']} ({row['source']})".split())
        if isinstance(value, (list, tuple)):
            text = vector_description.format(doc=doc, unit=fmi_unit)
            out.extend(vector(name, value, text, PARAMETER, labels=labels, in_table=True))
            continue
        kind = _type_of(value)
        text = f"{doc} [{fmi_unit}]" if kind == "Real" else doc
        out.append(Variable(name, name, value, text, PARAMETER, in_table=True, fmi_type=kind))
    return tuple(out)


def choose(name, value, options, labels=None):
    """``options[value]`` for an Integer parameter ``name``; ValueError naming the choices.

    >>> choose("method", 1, ("zoh_current", "forward_euler"))
    'forward_euler'
    """
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < len(options):
        names = [f"{k} ({labels[k]})" if labels else str(k) for k in range(len(options))]
        listed = ", ".join(names[:-1]) + f" or {names[-1]}" if len(names) > 1 else names[0]
        raise ValueError(f"{name}: expected {listed}, got {value}")
    return options[value]


def make_storage(slave, variables):
    """Give the slave the attribute (or ``slave.par`` entry) of every stored variable, once."""
    for var in variables:
        if var.getter is not None:
            continue
        store = slave.par if var.in_table else slave.__dict__
        if var.attribute not in store:
            store[var.attribute] = list(var.default) if var.index is not None else var.default


def register(slave, var):
    """Register one :class:`Variable` of ``slave`` with pythonfmu."""
    cls, convert = _TYPES[var.fmi_type]
    kw = dict(var.kind)
    if var.getter is not None:
        kw["getter"] = lambda: var.getter(slave)
    elif var.index is not None:
        values, i = (slave.par if var.in_table else slave.__dict__)[var.attribute], var.index
        kw["getter"] = lambda: values[i]
        kw["setter"] = lambda v: values.__setitem__(i, v)
    elif var.in_table:
        par, key = slave.par, var.attribute
        kw["getter"] = lambda: par[key]
        kw["setter"] = lambda v: par.__setitem__(key, convert(v))
    fmi_var = cls(var.name, description=var.description, **kw)
    if var.index is not None and var.getter is None:
        fmi_var.cosim_item = (values, i)  # the build's fast exchange reads/writes values[i] directly
    slave.register_variable(fmi_var)


def in_plant_units(variables, names):
    """``variables`` with the Reals ``names`` marked as being in the plant's units.

    A general block (LinearADRC) serves any plant, so its signals have no unit of their
    own: they are declared without one (they then connect to any plant's variables) and
    their descriptions end in ``(in the plant's units)``.
    """
    unknown = set(names) - {v.name for v in variables}
    if unknown:
        raise ValueError(f"in_plant_units: no variables {sorted(unknown)}")
    return tuple(replace(v, description=f"{v.description} (in the plant's units)") if v.name in names else v
                 for v in variables)
