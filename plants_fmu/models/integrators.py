r"""Fixed-step explicit Runge-Kutta 4 integration.

The classical RK4 step for :math:`\dot x = f(t, x)` with step :math:`h` is

.. math::

    k_1 &= f(t, x), \quad
    k_2 = f(t + h/2,\, x + h k_1/2), \quad
    k_3 = f(t + h/2,\, x + h k_2/2), \quad
    k_4 = f(t + h,\, x + h k_3), \\
    x(t+h) &\approx x + \tfrac{h}{6}(k_1 + 2k_2 + 2k_3 + k_4),

with local error :math:`O(h^5)` and global error :math:`O(h^4)`.

A co-simulation plant is advanced over a communication interval :math:`H` that is usually
coarser than the step its dynamics need. :func:`integrate_rk4` therefore splits
:math:`[t_0, t_0 + H]` into :math:`n = \lceil H/\Delta t_{max} - 10^{-12} \rceil` equal
substeps :math:`h = H/n` (the :math:`10^{-12}` keeps e.g. ``H = 0.1, dt_max = 0.1/3`` at
3 substeps although ``0.1/(0.1/3)`` is 3.0000000000000004 in floating point). Substep start
times are computed as :math:`t_0 + i h`, never by accumulating ``t += h``.

The input is held constant by the caller (zero-order hold): :func:`integrate_rk4` only sees
``f(t, x)``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = ["rk4_step", "integrate_rk4", "substep_count"]

#: Relative slack used when counting substeps (see module docstring).
SUBSTEP_SLACK = 1e-12


def _check_finite_real(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v!r}")
    return v


def rk4_step(f: Callable[[float, np.ndarray], np.ndarray], t: float, x, h: float) -> np.ndarray:
    """Advance ``x`` by one classical RK4 step of size ``h``.

    Parameters
    ----------
    f : callable
        Right-hand side ``f(t, x) -> dx/dt`` (array-like of the shape of ``x``).
    t : float
        Time at the start of the step.
    x : array_like
        State at ``t`` (converted to a float ndarray; not modified).
    h : float
        Step size (any sign; ``h = 0`` returns a copy of ``x``).

    Returns
    -------
    numpy.ndarray
        The RK4 approximation of the state at ``t + h``.
    """
    x = np.array(x, dtype=float)  # copy: the caller's array is never modified
    hh = 0.5 * h
    k1 = np.asarray(f(t, x), dtype=float)
    k2 = np.asarray(f(t + hh, x + hh * k1), dtype=float)
    k3 = np.asarray(f(t + hh, x + hh * k2), dtype=float)
    k4 = np.asarray(f(t + h, x + h * k3), dtype=float)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


#: most internal RK4 steps in one communication step (a bound on a step's duration)
MAX_SUBSTEPS = 1_000_000


def substep_count(H: float, dt_max: float) -> int:
    """Number of equal RK4 substeps for an interval ``H`` with substep at most ``dt_max``.

    ``n = ceil(H/dt_max - 1e-12)``, at least 1 for ``H > 0`` and 0 for ``H == 0``.

    Raises
    ------
    ValueError
        If ``H`` is negative or non-finite, ``dt_max`` is not a positive finite number, or
        ``H/dt_max`` exceeds :data:`MAX_SUBSTEPS` + 1.
    """
    H = _check_finite_real("H", H)
    dt_max = _check_finite_real("dt_max", dt_max)
    if dt_max <= 0.0:
        raise ValueError(f"dt_max must be > 0, got {dt_max!r}")
    if H < 0.0:
        raise ValueError(f"H (communication interval) must be >= 0, got {H!r}")
    if H == 0.0:
        return 0
    if H / dt_max > MAX_SUBSTEPS + 1:  # a run could not be stopped inside such a step
        raise ValueError(f"dt_internal = {dt_max:g} s: expected at least step/1e6 = {H / MAX_SUBSTEPS:g} s "
                         f"for the communication step {H:g} s (at most 1e6 internal steps per "
                         "communication step)")
    return max(1, math.ceil(H / dt_max - SUBSTEP_SLACK))


def integrate_rk4(
    f: Callable[[float, np.ndarray], np.ndarray],
    t0: float,
    x0,
    H: float,
    dt_max: float,
) -> np.ndarray:
    """Integrate ``dx/dt = f(t, x)`` from ``t0`` to ``t0 + H`` with equal RK4 substeps.

    Parameters
    ----------
    f : callable
        Right-hand side ``f(t, x) -> dx/dt``.
    t0 : float
        Start time.
    x0 : array_like
        State at ``t0`` (not modified).
    H : float
        Interval length (communication step), ``H >= 0``.
    dt_max : float
        Largest allowed substep, ``dt_max > 0``. The interval is split into
        ``n = ceil(H/dt_max - 1e-12)`` substeps of ``h = H/n``; substep ``i`` starts at
        ``t0 + i*h``.

    Returns
    -------
    numpy.ndarray
        State at ``t0 + H`` (a copy of ``x0`` if ``H == 0``).

    Raises
    ------
    ValueError
        For a negative or non-finite ``H``, a non-positive or non-finite ``dt_max`` or a
        non-finite ``t0``.
    """
    t0 = _check_finite_real("t0", t0)
    n = substep_count(H, dt_max)
    x = np.array(x0, dtype=float)
    if n == 0:
        return x
    h = float(H) / n
    for i in range(n):
        x = rk4_step(f, t0 + i * h, x, h)
    return x
