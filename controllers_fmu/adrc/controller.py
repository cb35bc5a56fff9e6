"""Linear ADRC controller: disturbance rejection around a discrete LESO.

For a plant :math:`y^{(n)} = f + b_0 u` the observer
(:class:`~controllers_fmu.adrc.eso.LinearESO`) estimates
:math:`\\hat x = [\\hat y, \\dots, \\hat y^{(n-1)}, \\hat f, \\dots]` and the
control law cancels the estimated total disturbance :math:`\\hat f`:

.. math::

    \\bar u_k &= k_1 (r_k - \\hat x_1) + k_2 (\\dot r_k - \\hat x_2)
               - \\sum_{i=3}^{n} k_i \\hat x_i \\\\
    u^{*}_k &= \\frac{\\bar u_k - \\hat x_{n+1}}{\\hat b_0} \\\\
    u_k &= \\operatorname{ratelim}\\big(\\operatorname{sat}(u^{*}_k)\\big)

For order 2 with a :class:`~controllers_fmu.adrc.feedback.PD`
(:math:`k_1 = k_p,\\ k_2 = k_d`) and :math:`\\dot r = 0` (default) this is
:math:`\\bar u = k_p (r - \\hat x_1) - k_d \\hat x_2`; passing ``r_dot`` gives
:math:`\\bar u = k_p (r - \\hat x_1) + k_d (\\dot r - \\hat x_2)`.
The observer is always fed the *limited* input :math:`u_k`.
"""

from __future__ import annotations

import math

import numpy as np

from .discretize import ADRCParameterError, _finite, _real_scalar, _vector
from .eso import LinearESO
from .feedback import PD

__all__ = ["ADRCController"]


class ADRCController:
    """Single-input single-output linear ADRC with magnitude/rate limits and on/off switching.

    Per sample (:meth:`step`):

    1. *enabled*: ``x = eso.update(y)`` (after ``eso.initialize(y)`` if a
       bumpless (re)start is pending); *disabled*: :math:`\\hat x_1 = y`,
       :math:`\\hat x_{2..n} = 0`, :math:`\\hat f = 0`.
    2. :math:`\\bar u` from the feedback (module docstring), then
       :math:`u^* = (\\bar u - \\hat f)/\\hat b_0`.
    3. :math:`u = ` rate-limit(saturate(:math:`u^*`, ``u_min``, ``u_max``)),
       :math:`|u_k - u_{k-1}| \\le` ``rate`` :math:`\\cdot T_s`.
    4. *enabled*: ``eso.predict(u)`` with the limited :math:`u`.

    *Off* means: the observer states are reset to 0 when switching off and
    are held at 0 (not updated) while off; the control is the same law with
    the raw measurement in place of the estimates and no disturbance
    compensation, :math:`u^* = \\bar u(r, [y, 0, \\dots, 0])/\\hat b_0` (for
    order 2: :math:`u^* = k_p (r - y) + k_d \\dot r` over :math:`\\hat b_0`).
    Switching *on* marks a pending ``eso.initialize(y)`` that is executed at
    the next :meth:`step` with that step's ``y``; the estimate there is
    exactly :math:`[y, 0, \\dots, 0]`, so the switch-on output equals the
    off-mode output (bumpless). With ``bumpless_start=True`` (default) the
    same initialisation is done on the first step after construction or
    :meth:`reset`.

    Parameters
    ----------
    eso : LinearESO
        Observer with ``channels == 1``; its ``Ts`` is the controller period.
    feedback : PD, sequence of float, or callable
        * :class:`PD` (order 2; order 1 only with ``kd == 0``):
          :math:`k_1 = k_p, k_2 = k_d`.
        * sequence of ``order`` gains :math:`k_1..k_n` (see
          :func:`~controllers_fmu.adrc.feedback.controller_gains_from_bandwidth`).
        * callable ``feedback(r, r_dot, x) -> u_bar`` with ``x`` a tuple of
          the ``order`` plant-state estimates.
    b0 : float, optional
        :math:`\\hat b_0` used in the control law (nonzero); default the
        observer's ``b0``.
    u_min, u_max : float, optional
        Magnitude limits (``u_min < u_max``; infinite = none).
    rate : float, optional
        Slew-rate limit in units/s (``> 0``; default ``inf`` = none).
    enabled : bool, optional
        Initial on/off state (default on).
    bumpless_start : bool, optional
        Initialise the observer from the first measurement (default True).
    """

    def __init__(self, *, eso, feedback, b0=None, u_min=-math.inf, u_max=math.inf,
                 rate=math.inf, enabled=True, bumpless_start=True):
        if not isinstance(eso, LinearESO):
            raise ADRCParameterError(f"eso must be a LinearESO, got {type(eso).__name__}")
        if eso.channels != 1:
            raise ADRCParameterError(
                f"eso must have channels == 1 for ADRCController, got {eso.channels}")
        n = eso.order
        self._eso = eso
        # a one-channel observer has a plain-float per-sample path (LinearESO.update_values)
        self._float_path = eso.channels == 1 and eso._scalar
        self._n = n
        self._Ts = eso.Ts

        self._fb_callable = None
        if isinstance(feedback, PD):
            if n == 2:
                gains = (feedback.kp, feedback.kd)
            elif n == 1 and feedback.kd == 0.0:
                gains = (feedback.kp,)
            else:
                raise ADRCParameterError(
                    f"feedback PD needs an order-2 observer (or order 1 with kd == 0), "
                    f"got order {n}; pass a sequence of {n} gains instead")
        elif callable(feedback):
            gains = None
            self._fb_callable = feedback
        else:
            arr = np.atleast_1d(np.asarray(feedback, dtype=object))
            if arr.ndim != 1 or arr.size != n:
                raise ADRCParameterError(
                    f"feedback must be a PD, a callable or a sequence of {n} gains (order {n}), "
                    f"got {feedback!r}")
            gains = tuple(_vector("feedback", [_finite("feedback gain", g) for g in arr], n)
                          .tolist())
        self._gains = gains

        if b0 is None:
            b0 = float(eso.b0[0])
        else:
            b0 = _finite("b0", b0)
            if b0 == 0.0:
                raise ADRCParameterError("b0 must be nonzero")
        self._b0 = b0
        self._inv_b0 = 1.0 / b0

        lo = _real_scalar("u_min", u_min)
        hi = _real_scalar("u_max", u_max)
        if math.isnan(lo) or math.isnan(hi) or not lo < hi:
            raise ADRCParameterError(f"u_min must be < u_max, got u_min={lo!r}, u_max={hi!r}")
        r = _real_scalar("rate", rate)
        if math.isnan(r) or r <= 0.0:
            raise ADRCParameterError(f"rate must be > 0 (inf allowed), got {r!r}")
        self._lo, self._hi, self._rate = lo, hi, r
        self._du = r * self._Ts
        self._u0 = min(max(0.0, lo), hi)
        self._bumpless_start = bool(bumpless_start)
        self._enabled = bool(enabled)
        self._off_x = [0.0] * n
        self.reset()

    # ------------------------------------------------------------------ step
    def step(self, r, y, *, r_dot=0.0):
        """Compute the control :math:`u_k` for reference ``r`` and measurement ``y``.

        Parameters
        ----------
        r : float
            Reference :math:`r_k`.
        y : float
            Measured output :math:`y_k`.
        r_dot : float, optional
            Reference derivative :math:`\\dot r_k` (default 0).

        Returns
        -------
        float
            The limited control :math:`u_k` (also fed to the observer).
        """
        n = self._n
        if self._enabled:
            eso = self._eso
            if self._pending_init:
                eso.initialize(y)
                self._pending_init = False
            x = eso.update_values(y) if self._float_path else eso.update(y)[0].tolist()
            f = x[n]
        else:
            x = self._off_x
            x[0] = float(y)
            f = 0.0
        g = self._gains
        if g is not None:
            ubar = g[0] * (r - x[0])
            if n > 1:
                ubar += g[1] * (r_dot - x[1])
                for i in range(2, n):
                    ubar -= g[i] * x[i]
        else:
            ubar = float(self._fb_callable(r, r_dot, tuple(x[:n])))
        v = (ubar - f) * self._inv_b0
        u = self._lo if v < self._lo else (self._hi if v > self._hi else v)
        p, d = self._u_prev, self._du
        if u > p + d:
            u = p + d
        elif u < p - d:
            u = p - d
        if self._enabled:
            if self._float_path:
                self._eso.predict_values(u)
            else:
                self._eso.predict(u)
        self._u_prev = u
        self._ubar = ubar
        self._u_unsat = v
        self._f = f
        return u

    # --------------------------------------------------------------- on/off
    def set_enabled(self, on):
        """Switch disturbance rejection on/off (see class docstring for semantics)."""
        on = bool(on)
        if on and not self._enabled:
            self._pending_init = True
        elif not on and self._enabled:
            self._eso.reset()
            self._pending_init = False
        self._enabled = on

    @property
    def enabled(self):
        """Whether the observer/disturbance compensation is active."""
        return self._enabled

    @enabled.setter
    def enabled(self, on):
        self.set_enabled(on)

    def reset(self):
        """Reset observer, output memory and diagnostics (keeps the on/off state)."""
        self._eso.reset()
        self._pending_init = self._enabled and self._bumpless_start
        self._u_prev = self._u0
        self._ubar = 0.0
        self._u_unsat = 0.0
        self._f = 0.0

    # ------------------------------------------------------------ diagnostics
    @property
    def eso(self):
        """The wrapped observer."""
        return self._eso

    @property
    def b0(self):
        return self._b0

    @property
    def u(self):
        """Last (limited) control output."""
        return self._u_prev

    @property
    def u_unsat(self):
        """Last control before limiting, :math:`u^*`."""
        return self._u_unsat

    @property
    def u_bar(self):
        """Last virtual control :math:`\\bar u`."""
        return self._ubar

    @property
    def disturbance(self):
        """Disturbance estimate :math:`\\hat f` used at the last step (0 while off)."""
        return self._f

    # ----------------------------------------------------------------- state
    def get_state(self):
        """JSON-able copy of the controller state (including the observer)."""
        return {"eso": self._eso.get_state(), "enabled": self._enabled,
                "pending_init": self._pending_init, "u_prev": self._u_prev,
                "u_bar": self._ubar, "u_unsat": self._u_unsat, "f": self._f}

    def set_state(self, state):
        """Restore a state from :meth:`get_state`."""
        try:
            self._eso.set_state(state["eso"])
            vals = {k: _finite(f"state[{k!r}]", state[k])
                    for k in ("u_prev", "u_bar", "u_unsat", "f")}
            self._enabled = bool(state["enabled"])
            self._pending_init = bool(state["pending_init"])
        except (KeyError, TypeError):
            raise ADRCParameterError(
                "state must be a dict from ADRCController.get_state()") from None
        self._u_prev, self._ubar = vals["u_prev"], vals["u_bar"]
        self._u_unsat, self._f = vals["u_unsat"], vals["f"]
