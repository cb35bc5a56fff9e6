"""Han's nonlinear ADRC: tracking differentiator, fal-based ESO and nonlinear state error feedback.

J. Han, "From PID to Active Disturbance Rejection Control", IEEE Trans. Ind. Electron. 56(3),
2009, for a plant :math:`y^{(n)} = f + b_0 u` of order :math:`n = 1` or 2, sample period
:math:`h`:

* tracking differentiator (TD, eqs. 10-11): :math:`v_1 \\leftarrow v_1 + h v_2`,
  :math:`v_2 \\leftarrow v_2 + h\\,\\mathrm{fhan}(v_1 - r, v_2, r_0, h_0)` (order 2; order 1 uses
  :math:`v_1` only);
* extended state observer with the power function
  :math:`\\mathrm{fal}(e, \\alpha, \\delta) = e/\\delta^{1-\\alpha}` for :math:`|e| \\le \\delta`,
  :math:`|e|^{\\alpha}\\operatorname{sign} e` otherwise; with :math:`e = z_1 - y_k`,

  .. math::

      z_i \\leftarrow z_i + h\\big(z_{i+1} - \\beta_i\\,\\mathrm{fal}(e, \\alpha^{o}_i, \\delta)
      + [i = n]\\, b_0 u_k\\big),\\quad i \\le n, \\qquad
      z_{n+1} \\leftarrow z_{n+1} - h\\,\\beta_{n+1}\\,\\mathrm{fal}(e, \\alpha^{o}_{n+1}, \\delta),

  Han's exponents :math:`\\alpha^o = (1, 0.5, 0.25)` (order 2) and :math:`(1, 0.5)` (order 1);
* nonlinear state error feedback (NLSEF): :math:`e_1 = v_1 - z_1`, :math:`e_2 = v_2 - z_2`,
  :math:`u_0 = k_1\\,\\mathrm{fal}(e_1, \\alpha_1, \\delta) + k_2\\,\\mathrm{fal}(e_2, \\alpha_2, \\delta)`
  (:math:`0 < \\alpha_1 < 1 < \\alpha_2`), then :math:`u_k = \\operatorname{sat}((u_0 - z_{n+1})/b_0)`,
  fed back to the observer.

Sample order (:data:`SAMPLE_ORDERS`, the design's ``sample_order``):

* ``"control_first"`` (the default, kept for the runs recorded with it): at sample
  :math:`k` the NLSEF computes :math:`u_k` from :math:`z` as it stood after sample
  :math:`k-1`, then the observer takes :math:`e = z_1 - y_k` with that :math:`u_k`. So
  :math:`u_k` does not yet see :math:`y_k`: one sample of measurement delay against Han's
  listing;
* ``"han"``: Han's listing (2009, Sec. III, the discrete ADRC: TD, then ESO, then NLSEF):
  the observer first takes :math:`e = z_1 - y_k` with the previous control
  :math:`u_{k-1}`, then :math:`u_k` is computed from the updated :math:`z`.

With every exponent 1 (:math:`\\mathrm{fal}(e, 1, \\delta) = e`), the TD bypassed and
``"control_first"`` this is exactly the linear ADRC with a forward-Euler observer
(:class:`~controllers_fmu.adrc.linear_adrc.LinearADRC`, ``method="forward_euler"``) with
:math:`\\beta_i = l_i` and :math:`k_i` its feedback gains.

Retuning in a run: :meth:`NonlinearADRC.retune` takes a new design whose :data:`TUNABLE`
fields (:math:`b_0`, :math:`\\beta`, :math:`k`, the limits) may differ; the observer state
:math:`z`, the last control and the TD state are kept, so from the next sample on the block
is a block of the new design started in the old one's state.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .discretize import ADRCParameterError, _check_Ts, _finite, _positive

__all__ = ["fal", "fhan", "TrackingDifferentiator", "NonlinearADRCDesign", "NonlinearADRC", "SAMPLE_ORDERS",
           "TUNABLE"]

#: the sample orders of :class:`NonlinearADRC` (module docstring)
SAMPLE_ORDERS = ("control_first", "han")

#: the :class:`NonlinearADRCDesign` fields :meth:`NonlinearADRC.retune` may change in a run
TUNABLE = ("b0", "beta", "k", "u_min", "u_max")


def fal(e, alpha, delta):
    """Han's power function :math:`\\mathrm{fal}(e, \\alpha, \\delta)`: linear inside
    :math:`|e| \\le \\delta` (slope :math:`\\delta^{\\alpha - 1}`), :math:`|e|^\\alpha \\operatorname{sign} e`
    outside; continuous at :math:`|e| = \\delta`."""
    if abs(e) <= delta:
        return e / delta ** (1.0 - alpha)
    return math.copysign(abs(e) ** alpha, e)


def _sign(x):
    return int(x > 0.0) - int(x < 0.0)


def fhan(x1, x2, r0, h0):
    """Han's discrete time-optimal control :math:`\\mathrm{fhan}(x_1, x_2, r_0, h_0)` (2009, eq. 11).

    .. math::

        d = r_0 h_0^2,\\ a_0 = h_0 x_2,\\ y = x_1 + a_0,\\ a_1 = \\sqrt{d(d + 8|y|)},\\
        a_2 = a_0 + \\operatorname{sign}(y)(a_1 - d)/2,\\\\
        a = (a_0 + y)\\,s_y + a_2 (1 - s_y),\\quad
        \\mathrm{fhan} = -r_0 \\tfrac{a}{d}\\, s_a - r_0 \\operatorname{sign}(a)(1 - s_a),

    with :math:`s_x = (\\operatorname{sign}(x + d) - \\operatorname{sign}(x - d))/2`. The paper
    prints :math:`d = h_0 r_0^2`; :math:`r_0 h_0^2` is the dimensionally right form (as pyadrc).
    """
    d = r0 * h0 * h0
    a0 = h0 * x2
    y = x1 + a0
    a1 = math.sqrt(d * (d + 8.0 * abs(y)))
    a2 = a0 + _sign(y) * (a1 - d) / 2.0
    sy = (_sign(y + d) - _sign(y - d)) / 2.0
    a = (a0 + y - a2) * sy + a2
    sa = (_sign(a + d) - _sign(a - d)) / 2.0
    return -r0 * (a / d - _sign(a)) * sa - r0 * _sign(a)


class TrackingDifferentiator:
    """Han's TD: a transient :math:`v_1` for the reference and its derivative :math:`v_2`.

    Parameters
    ----------
    h : float
        Sample period in s.
    r0 : float
        Acceleration limit of the transient (units/s²).
    h0 : float, optional
        Filter factor (default ``h``: time-optimal).
    """

    def __init__(self, *, h, r0, h0=None):
        self.h = _check_Ts(h)
        self.r0 = _positive("r0", r0)
        self.h0 = self.h if h0 is None else _positive("h0", h0)
        self.v1 = self.v2 = 0.0

    def step(self, r):
        """Advance one sample; returns :math:`(v_1, v_2)`."""
        u = fhan(self.v1 - r, self.v2, self.r0, self.h0)
        self.v1 += self.h * self.v2
        self.v2 += self.h * u
        return self.v1, self.v2

    def reset(self, v1=0.0, v2=0.0):
        self.v1, self.v2 = float(v1), float(v2)


@dataclass(frozen=True)
class NonlinearADRCDesign:
    """Settings of :class:`NonlinearADRC` (symbols of the module docstring).

    Attributes
    ----------
    order : int
        1 or 2.
    b0 : float
        Input gain estimate (nonzero).
    h : float
        Sample period in s.
    beta : tuple of float
        Observer gains :math:`\\beta_1..\\beta_{n+1}` (> 0).
    k : tuple of float
        NLSEF gains :math:`k_1..k_n` (>= 0).
    alpha : tuple of float
        NLSEF exponents :math:`\\alpha_1..\\alpha_n` (default 0.75, 1.5).
    observer_alpha : tuple of float
        ESO exponents :math:`\\alpha^o_1..\\alpha^o_{n+1}` (default Han's).
    delta : float
        Linear zone of fal (> 0).
    r0 : float
        TD acceleration limit; ``inf`` bypasses the TD (:math:`v_1 = r, v_2 = 0`).
    u_min, u_max : float
        Magnitude limits.
    sample_order : str
        ``"control_first"`` (default) or ``"han"`` (module docstring).
    """

    order: int
    b0: float
    h: float
    beta: tuple
    k: tuple
    alpha: tuple = None
    observer_alpha: tuple = None
    delta: float = 0.01
    r0: float = math.inf
    u_min: float = -math.inf
    u_max: float = math.inf
    sample_order: str = "control_first"

    def __post_init__(self):
        n = self.order
        if isinstance(n, bool) or n not in (1, 2):
            raise ADRCParameterError(f"order: expected 1 or 2, got {n!r}")
        if _finite("b0", self.b0) == 0.0:
            raise ADRCParameterError("b0 must be nonzero")
        _check_Ts(self.h)
        defaults = {"alpha": (0.75, 1.5)[:n], "observer_alpha": (1.0, 0.5, 0.25) if n == 2 else (1.0, 0.5)}
        for name, size in (("beta", n + 1), ("k", n), ("alpha", n), ("observer_alpha", n + 1)):
            value = getattr(self, name)
            value = defaults[name] if value is None else tuple(float(v) for v in value)
            if len(value) != size or not all(math.isfinite(v) and v >= 0.0 for v in value):
                raise ADRCParameterError(f"{name}: expected {size} finite numbers >= 0, got {value!r}")
            object.__setattr__(self, name, value)
        _positive("delta", self.delta)
        if not self.r0 > 0.0:
            raise ADRCParameterError(f"r0 must be > 0 (inf: no TD), got {self.r0!r}")
        if not self.u_min < self.u_max:
            raise ADRCParameterError(f"u_min must be < u_max, got {self.u_min!r}, {self.u_max!r}")
        if self.sample_order not in SAMPLE_ORDERS:
            raise ADRCParameterError(f"sample_order: expected one of {', '.join(SAMPLE_ORDERS)}, "
                                     f"got {self.sample_order!r}")


class NonlinearADRC:
    """Han's nonlinear ADRC of order 1 or 2 (module docstring); one :meth:`step` per sample."""

    def __init__(self, design):
        if not isinstance(design, NonlinearADRCDesign):
            raise ADRCParameterError(f"design must be a NonlinearADRCDesign, got {type(design).__name__}")
        self.design = design
        d = design
        self._td = TrackingDifferentiator(h=d.h, r0=d.r0) if math.isfinite(d.r0) else None
        self.z = [0.0] * (d.order + 1)
        self.u = min(max(0.0, d.u_min), d.u_max)
        self._han_order = d.sample_order == "han"

    def step(self, r, y):
        """The limited control :math:`u_k` for reference ``r`` and measurement ``y``."""
        v1, v2 = self._td.step(r) if self._td else (r, 0.0)
        if self._han_order:
            self._observe(y, self.u)
            self.u = self._control(v1, v2)
        else:
            self.u = self._control(v1, v2)
            self._observe(y, self.u)
        return self.u

    def _control(self, v1, v2):
        """NLSEF and disturbance cancellation from the current :math:`z`, limited."""
        d, z, n = self.design, self.z, self.design.order
        u0 = d.k[0] * fal(v1 - z[0], d.alpha[0], d.delta)
        if n == 2:
            u0 += d.k[1] * fal(v2 - z[1], d.alpha[1], d.delta)
        u = (u0 - z[n]) / d.b0
        return d.u_min if u < d.u_min else (d.u_max if u > d.u_max else u)

    def _observe(self, y, u):
        """One forward-Euler step of the fal ESO with measurement ``y`` and control ``u``."""
        d, z, n = self.design, self.z, self.design.order
        e = z[0] - y
        corr = [b * fal(e, a, d.delta) for b, a in zip(d.beta, d.observer_alpha)]
        self.z = [z[i] + d.h * ((z[i + 1] if i < n else 0.0) - corr[i] + (d.b0 * u if i == n - 1 else 0.0))
                  for i in range(n + 1)]

    def retune(self, design):
        """Use ``design`` from the next sample on, keeping :math:`z`, :math:`u` and the TD state.

        Raises
        ------
        ADRCParameterError
            ``design`` changes a field that is not in :data:`TUNABLE` (naming it).
        """
        if not isinstance(design, NonlinearADRCDesign):
            raise ADRCParameterError(f"design must be a NonlinearADRCDesign, got {type(design).__name__}")
        for name in ("order", "h", "alpha", "observer_alpha", "delta", "r0", "sample_order"):
            if getattr(design, name) != getattr(self.design, name):
                raise ADRCParameterError(f"{name} cannot be retuned in a run (tunable: {', '.join(TUNABLE)}), "
                                         f"got {getattr(design, name)!r} for {getattr(self.design, name)!r}")
        self.design = design

    @property
    def disturbance(self):
        """:math:`\\hat f = z_{n+1}` (after the last sample's observer step)."""
        return self.z[self.design.order]

    def get_state(self):
        td = (self._td.v1, self._td.v2) if self._td else None
        return {"z": list(self.z), "u": self.u, "td": td}

    def set_state(self, state):
        try:
            z = [float(v) for v in state["z"]]
            if len(z) != len(self.z):
                raise ADRCParameterError(f"state['z'] must have {len(self.z)} entries")
            self.z, self.u = z, float(state["u"])
            if self._td and state["td"] is not None:
                self._td.reset(*state["td"])
        except (KeyError, TypeError):
            raise ADRCParameterError("state must be a dict from NonlinearADRC.get_state()") from None
