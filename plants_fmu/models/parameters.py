"""Documented plant parameters: dataclass fields that carry unit, source and reason.

Every plant's parameter dataclass declares its fields with :func:`parameter`; the FMU
slaves and the reports read them back with :func:`parameter_table`, so a value, its unit
and why it was chosen live in one place.
"""
from __future__ import annotations

import dataclasses


def parameter(default, unit: str, source: str, doc: str):
    """A dataclass field with ``unit``, ``source`` ("paper" or "chosen") and ``doc`` metadata."""
    return dataclasses.field(default=default, metadata={"unit": unit, "source": source, "doc": doc})


def parameter_table(params) -> list[dict]:
    """Rows ``{name, value, unit, source, doc}`` for every field of the dataclass ``params``
    (vector values as lists)."""
    rows = []
    for f in dataclasses.fields(params):
        v = getattr(params, f.name)
        rows.append({"name": f.name, "value": list(v) if isinstance(v, tuple) else v,
                     "unit": f.metadata["unit"], "source": f.metadata["source"], "doc": f.metadata["doc"]})
    return rows


def fmi_unit(unit: str) -> str:
    """The FMI unit name of a table unit: ``'kg*m^2'`` -> ``'kg.m2'``, ``'-'`` -> ``'1'``."""
    return "1" if unit in ("-", "") else unit.replace("*", ".").replace("^", "")


def check_real(obj, name: str, *, positive: bool = False, nonneg: bool = False,
               owner: str | None = None) -> float:
    """Validate field ``name`` of the (frozen) dataclass ``obj`` as a finite real; store it as float.

    Raises ``ValueError`` naming ``<Class>.<name>`` and what was expected.
    """
    import math

    cls = owner or type(obj).__name__
    v = getattr(obj, name)
    if isinstance(v, bool) or type(v).__name__ == "bool_":
        raise ValueError(f"{cls}.{name} must be a real number, got {v!r}")
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{cls}.{name} must be a real number, got {v!r}") from None
    if not math.isfinite(f):
        raise ValueError(f"{cls}.{name} must be finite, got {v!r}")
    if positive and not f > 0.0:
        raise ValueError(f"{cls}.{name} must be > 0, got {v!r}")
    if nonneg and not f >= 0.0:
        raise ValueError(f"{cls}.{name} must be >= 0, got {v!r}")
    object.__setattr__(obj, name, f)
    return f


def check_vector(obj, name: str, n: int, *, positive: bool = False, nonneg: bool = False) -> tuple:
    """Validate field ``name`` of ``obj`` as ``n`` finite reals; store it as a tuple of floats."""
    import math

    cls = type(obj).__name__
    v = getattr(obj, name)
    try:
        t = tuple(float(x) for x in v)
    except (TypeError, ValueError):
        raise ValueError(f"{cls}.{name} must be a sequence of {n} real numbers, got {v!r}") from None
    if len(t) != n:
        raise ValueError(f"{cls}.{name} must have {n} elements, got {len(t)}")
    if not all(math.isfinite(x) for x in t):
        raise ValueError(f"{cls}.{name} must be finite, got {t!r}")
    if positive and not all(x > 0.0 for x in t):
        raise ValueError(f"{cls}.{name} must be > 0 elementwise, got {t!r}")
    if nonneg and not all(x >= 0.0 for x in t):
        raise ValueError(f"{cls}.{name} must be >= 0 elementwise, got {t!r}")
    object.__setattr__(obj, name, t)
    return t


#: most internal (RK4) steps a plant takes in one communication step; a smaller internal
#: step would keep one doStep running practically forever (a stop request is only seen
#: between steps), so it is refused as a bad parameter (defined with the integrator,
#: which enforces it for every plant)
from .integrators import MAX_SUBSTEPS  # noqa: E402


class SubstepLimitError(ValueError):
    """A parameter would make one communication step take more than :data:`MAX_SUBSTEPS`
    internal steps (a bad parameter, refused before the step does any work)."""


def _power_of_ten(n: int) -> str:
    """``1000000`` -> ``'1e6'`` (other numbers as they are)."""
    e = len(str(n)) - 1
    return f"1e{e}" if n == 10 ** e else str(n)


def check_substeps(name: str, dt_max: float, h: float, *, limit: int = MAX_SUBSTEPS) -> None:
    """Raise :class:`SubstepLimitError` unless ``dt_max >= h/limit``.

    That is the rule the message states; a step then takes at most ``limit`` substeps of
    :func:`~plants_fmu.models.integrators.substep_count` (``ceil(h/dt_max - 1e-12)``; one
    more where ``h/dt_max`` rounds up past ``limit``). ``name`` is the parameter that sets
    ``dt_max`` (e.g. ``dt_internal``); ``dt_max > 0`` and ``h >= 0`` are checked by the
    caller. The message says, on one line, the value, the least value the step allows and
    the limit, e.g. ``dt_internal = 1e-300 s: expected at least step/1e6 = 1e-08 s for the
    communication step 0.01 s (at most 1e6 internal steps per communication step)``.
    """
    dt_max, h = float(dt_max), float(h)
    least = h / limit
    if dt_max >= least:
        return
    lim = _power_of_ten(limit)
    raise SubstepLimitError(f"{name} = {dt_max!r} s: expected at least step/{lim} = {least:.6g} s "
                            f"for the communication step {h:.6g} s (at most {lim} internal steps per "
                            "communication step)")
