"""A general linear ADRC block: bandwidth-tuned, order 1 to 3, for any plant.

The plant is modelled as the canonical chain :math:`y^{(n)} = f + b_0 u` (``n = order``,
:mod:`~controllers_fmu.adrc.eso`). Per sample :math:`k` (period :math:`T_s`):

1. observer update with :math:`y_k` (:class:`~controllers_fmu.adrc.eso.LinearESO`, error
   poles from :math:`\\omega_o`, in ZOH-current, forward- or backward-Euler form):
   :math:`\\hat x = [\\hat y, \\dots, \\hat y^{(n-1)}, \\hat f]`;
2. the state feedback placing the closed loop at :math:`(s + \\omega_c)^n`
   (:func:`~controllers_fmu.adrc.feedback.controller_gains_from_bandwidth`,
   :math:`k_i = \\binom{n}{i-1}\\omega_c^{\\,n-i+1}`):

   .. math::

       \\bar u_k = \\sum_{i=1}^{n} k_i\\,(r^{(i-1)}_k - \\xi_i) + \\phi\\, r^{(n)}_k,\\qquad
       \\xi_1 = \\begin{cases} \\hat x_1 & \\text{error on the estimate}\\\\
                                y_k & \\text{error on the measurement}\\end{cases},\\quad
       \\xi_i = \\hat x_i\\ (i \\ge 2),

   with :math:`\\phi = 1` and the reference derivatives given when feed-forward is on, and
   :math:`r^{(i)} = 0,\\ \\phi = 0` when it is off;
3. disturbance cancellation :math:`u^*_k = (\\bar u_k - \\hat f)/b_0`;
4. limits :math:`u_k = \\operatorname{clip}(\\operatorname{sat}(u^*_k), u_{k-1} \\mp r T_s)`
   (:class:`~controllers_fmu.adrc.limits.MagnitudeRateLimiter`);
5. observer prediction with the *limited* :math:`u_k` (no wind-up).

``order=1, 2`` with the error on the estimate, no feed-forward, no rate limit and the ZOH
current form is exactly *pyadrc*'s ``StateSpace(order, delta=Ts, b0, w_cl=omega_c,
k_eso=omega_o/omega_c)`` and the MathWorks ADRC block's discrete form.

Manual mode and bumpless transfer. With ``enabled`` false the block outputs the tracking
input :math:`u^{trk}` (through the same limits) and the observer runs on it, so it keeps
tracking the plant. At the sample where the block is enabled again the disturbance estimate
is re-anchored, :math:`\\hat f \\leftarrow \\bar u_k - b_0 u_{k-1}`, so that
:math:`u^*_k = u_{k-1}`: the output continues without a jump and the observer corrects from
there. :meth:`LinearADRC.reset` restarts the observer from :math:`[y_k, 0, \\dots, 0]` at the
next sample (bumpless in :math:`\\hat y`; the output memory of the rate limit is kept).

Retuning in a run. :meth:`LinearADRC.retune` replaces the tunable settings
(:data:`TUNABLE`: :math:`b_0`, :math:`\\omega_c`, :math:`\\omega_o`, explicit gains and
the limits) from the next sample on: the observer matrices, the feedback gains and the
limiter are recomputed from the new design, and the state is kept, namely the observer's
:math:`\\hat x` with its prediction and input memory, the limiter's last output
:math:`u_{k-1}` (the rate limit continues from it; the first sample after new magnitude
limits saturates to them) and the mode flags. So from the retune on the block is exactly a
block designed with the new values whose state is the old block's state at that sample.
The structure (order, :math:`T_s`, observer form, error source, feed-forward) is not tunable.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .discretize import ADRCParameterError, _check_method, _check_Ts, _finite, _positive
from .eso import LinearESO
from .feedback import controller_gains_from_bandwidth
from .limits import MagnitudeRateLimiter

__all__ = ["LinearADRCDesign", "LinearADRC", "ERROR_SOURCES", "TUNABLE"]

#: where the proportional error is taken: ``r - x_hat1`` or ``r - y``
ERROR_SOURCES = ("estimate", "measurement")

#: the :class:`LinearADRCDesign` fields :meth:`LinearADRC.retune` may change in a run
TUNABLE = ("b0", "omega_c", "omega_o", "u_min", "u_max", "rate", "feedback_gains")


@dataclass(frozen=True)
class LinearADRCDesign:
    """The settings of a :class:`LinearADRC`, checked at construction.

    Attributes
    ----------
    order : int
        Plant order :math:`n`: 1, 2 or 3.
    b0 : float
        Input gain estimate :math:`b_0` (nonzero).
    omega_c : float
        Controller bandwidth :math:`\\omega_c` in rad/s (closed loop :math:`(s+\\omega_c)^n`).
    omega_o : float
        Observer bandwidth :math:`\\omega_o` in rad/s (error poles of :math:`(s+\\omega_o)^{n+1}`
        mapped by ``method``); use :meth:`from_k_eso` for :math:`\\omega_o = k_{eso}\\omega_c`.
    Ts : float
        Sample period :math:`T_s` in s.
    method : str
        Observer form: ``"zoh_current"``, ``"forward_euler"`` or ``"backward_euler"``.
    error_source : str
        ``"estimate"`` (:math:`r - \\hat x_1`, pyadrc and the MathWorks block) or
        ``"measurement"`` (:math:`r - y`).
    feedforward : bool
        Use the reference derivatives :math:`\\dot r, \\dots, r^{(n)}` (inputs of :meth:`LinearADRC.step`).
    u_min, u_max : float
        Magnitude limits (infinite: none).
    rate : float
        Rate limit of :math:`u` in units/s (infinite: none).
    feedback_gains : tuple of float or None
        Explicit :math:`(k_1, \\dots, k_n)` in place of the bandwidth gains (e.g. a paper's
        PD gains); ``omega_c`` is then not used for the feedback.
    """

    order: int
    b0: float
    omega_c: float
    omega_o: float
    Ts: float
    method: str = "zoh_current"
    error_source: str = "estimate"
    feedforward: bool = False
    u_min: float = -math.inf
    u_max: float = math.inf
    rate: float = math.inf
    feedback_gains: tuple = None

    def __post_init__(self):
        if isinstance(self.order, bool) or self.order not in (1, 2, 3):
            raise ADRCParameterError(f"order: expected 1, 2 or 3, got {self.order!r}")
        if _finite("b0", self.b0) == 0.0:
            raise ADRCParameterError("b0 must be nonzero")
        _positive("omega_c", self.omega_c)
        _positive("omega_o", self.omega_o)
        _check_Ts(self.Ts)
        _check_method(self.method)
        if self.error_source not in ERROR_SOURCES:
            raise ADRCParameterError(
                f"error_source: expected one of {', '.join(ERROR_SOURCES)}, got {self.error_source!r}")
        if self.feedback_gains is not None:
            gains = tuple(_finite("feedback_gains", g) for g in self.feedback_gains)
            if len(gains) != self.order:
                raise ADRCParameterError(f"feedback_gains: expected {self.order} gains (one per order), "
                                         f"got {len(gains)}")
            object.__setattr__(self, "feedback_gains", gains)

    @classmethod
    def from_k_eso(cls, *, omega_c, k_eso, **settings):
        """The design with :math:`\\omega_o = k_{eso}\\,\\omega_c` (pyadrc's ``k_eso``)."""
        return cls(omega_c=omega_c, omega_o=_positive("k_eso", k_eso) * _positive("omega_c", omega_c),
                   **settings)

    @property
    def gains(self):
        """:math:`(k_1, \\dots, k_n)`: ``feedback_gains``, or those of :math:`(s + \\omega_c)^n`."""
        if self.feedback_gains is not None:
            return self.feedback_gains
        return tuple(controller_gains_from_bandwidth(self.omega_c, self.order).tolist())


class LinearADRC:
    """Linear ADRC of order 1-3 with limits, manual mode and reset (module docstring).

    Parameters
    ----------
    design : LinearADRCDesign
    bumpless_start : bool, optional
        Start the observer from the first measurement, :math:`\\hat x = [y_0, 0, \\dots]`
        (default True); False starts it at 0 as pyadrc does.
    """

    def __init__(self, design, *, bumpless_start=True):
        self._apply_design(design)
        self._on_measurement = design.error_source == "measurement"
        self._bumpless_start = bool(bumpless_start)
        self._enabled = True
        self._pending_init = self._bumpless_start
        self._reanchor = False
        self._reset_level = False
        self._u_unsat = 0.0

    def _apply_design(self, design):
        """The gains, observer and limiter of ``design`` (fresh states)."""
        if not isinstance(design, LinearADRCDesign):
            raise ADRCParameterError(f"design must be a LinearADRCDesign, got {type(design).__name__}")
        d = design
        self._design = d
        self._n = d.order
        self._gains = d.gains
        self._inv_b0 = 1.0 / d.b0
        self._eso = LinearESO(order=d.order, b0=d.b0, Ts=d.Ts, bandwidth=d.omega_o, method=d.method)
        self._limit = MagnitudeRateLimiter(u_min=d.u_min, u_max=d.u_max, rate=d.rate, Ts=d.Ts)

    def retune(self, design):
        """Use ``design`` from the next sample on, keeping the state (module docstring).

        Raises
        ------
        ADRCParameterError
            ``design`` changes a field that is not in :data:`TUNABLE` (naming it).
        """
        if not isinstance(design, LinearADRCDesign):
            raise ADRCParameterError(f"design must be a LinearADRCDesign, got {type(design).__name__}")
        for name in ("order", "Ts", "method", "error_source", "feedforward"):
            if getattr(design, name) != getattr(self._design, name):
                raise ADRCParameterError(f"{name} cannot be retuned in a run (tunable: {', '.join(TUNABLE)}), "
                                         f"got {getattr(design, name)!r} for {getattr(self._design, name)!r}")
        if design == self._design:
            return
        state = self.get_state()
        self._apply_design(design)
        self.set_state(state)

    @property
    def design(self):
        """The :class:`LinearADRCDesign` of this block."""
        return self._design

    def step(self, r, y, r_derivatives=(), u_track=0.0):
        """One sample: the limited control :math:`u_k`.

        Parameters
        ----------
        r : float
            Reference :math:`r_k`.
        y : float
            Measurement :math:`y_k`.
        r_derivatives : sequence of float, optional
            :math:`(\\dot r_k, \\dots, r^{(n)}_k)`, used only with feed-forward on; missing
            entries are 0.
        u_track : float, optional
            The control applied in manual mode (``enabled`` false).

        Returns
        -------
        float
        """
        eso, n = self._eso, self._n
        if self._pending_init:
            eso.initialize(y)
            self._pending_init = False
        x = eso.update_values(y)
        if self._enabled:
            ubar = self._ubar(r, y, x, r_derivatives)
            if self._reanchor:
                x = self._set_disturbance(ubar - self._design.b0 * self._limit.value)
                self._reanchor = False
            v = (ubar - x[n]) * self._inv_b0
        else:
            v = float(u_track)
        self._u_unsat = v
        u = float(self._limit.apply(v))
        eso.predict_values(u)
        return u

    def _ubar(self, r, y, x, r_derivatives):
        g = self._gains
        ubar = g[0] * (r - (y if self._on_measurement else x[0]))
        if self._design.feedforward:
            d = tuple(r_derivatives) + (0.0,) * self._n
            for i in range(1, self._n):
                ubar += g[i] * (d[i - 1] - x[i])
            return ubar + d[self._n - 1]
        for i in range(1, self._n):
            ubar -= g[i] * x[i]
        return ubar

    def _set_disturbance(self, f):
        state = self._eso.get_state()
        state["x_hat"][0][self._n] = f
        self._eso.set_state(state)
        return self._eso.x_hat[0].tolist()

    def set_enabled(self, on):
        """Automatic (True) or manual (False) mode; switching on is bumpless (module docstring)."""
        on = bool(on)
        if on and not self._enabled:
            self._reanchor = True
        self._enabled = on

    @property
    def enabled(self):
        return self._enabled

    def reset(self):
        """Restart the observer from :math:`[y, 0, \\dots, 0]` at the next sample."""
        self._pending_init = True

    def reset_on_rising_edge(self, level):
        """An external reset signal: :meth:`reset` when ``level`` goes from false to true."""
        level = bool(level)
        if level and not self._reset_level:
            self.reset()
        self._reset_level = level

    @property
    def x_hat(self):
        """The observer estimate :math:`[\\hat x_1, \\dots, \\hat x_{n+1}]` after the last sample."""
        return tuple(self._eso.x_hat[0].tolist())

    @property
    def disturbance(self):
        """The total-disturbance estimate :math:`\\hat f = \\hat x_{n+1}`."""
        return self.x_hat[self._n]

    @property
    def u(self):
        """The last limited control :math:`u_k`."""
        return float(self._limit.value)

    @property
    def u_unsat(self):
        """The last control before the limits, :math:`u^*_k` (or :math:`u^{trk}` in manual mode)."""
        return self._u_unsat

    def get_state(self):
        """JSON-able copy of the whole internal state."""
        return {"eso": self._eso.get_state(), "limit": self._limit.get_state(),
                "enabled": self._enabled, "pending_init": self._pending_init,
                "reanchor": self._reanchor, "reset_level": self._reset_level, "u_unsat": self._u_unsat}

    def set_state(self, state):
        """Restore a state from :meth:`get_state`."""
        try:
            self._eso.set_state(state["eso"])
            self._limit.set_state(state["limit"])
            self._enabled = bool(state["enabled"])
            self._pending_init = bool(state["pending_init"])
            self._reanchor = bool(state["reanchor"])
            self._reset_level = bool(state["reset_level"])
            self._u_unsat = float(state["u_unsat"])
        except (KeyError, TypeError):
            raise ADRCParameterError("state must be a dict from LinearADRC.get_state()") from None
