r"""Third-order discrete ESOs whose poles (and so gains) change every sample.

Paper A's steering ESO (eqs. 29-36) for :math:`\ddot\theta = b_0 u + f` is the forward-Euler
(predictor) observer of the extended state :math:`x = [\theta, \dot\theta, f]`:

.. math::

    \hat x(k+1) = A\,\hat x(k) + B\,u(k) + L(k)\,e(k),\qquad e(k) = y(k) - \hat x_1(k),
    \qquad A = \begin{bmatrix}1&T&0\\0&1&T\\0&0&1\end{bmatrix},\quad
    B = \begin{bmatrix}0\\ b_0T\\ 0\end{bmatrix}.

This is exactly :class:`~controllers_fmu.adrc.eso.LinearESO` with ``order=2``,
``method="forward_euler"`` (its continuous-style gain is :math:`L/T`); the classes here
subclass it and replace its constant gain by one recomputed each sample.

Pole-placement gain (paper eqs. 33-36)
--------------------------------------
With :math:`\mu = \lambda - 1`, :math:`\det(\lambda I - A + LC) = \mu^3 + l_1\mu^2 + T l_2\mu
+ T^2 l_3`. Matching it with :math:`(\mu - \bar P_1)(\mu - \bar P_2)(\mu - \bar P_3)`,
:math:`\bar P_i = P_i - 1`, gives the closed form (:func:`pole_placement_gain`)

.. math::

    l_1 = -(\bar P_1 + \bar P_2 + \bar P_3),\quad
    l_2 = \frac{\bar P_1\bar P_2 + \bar P_1\bar P_3 + \bar P_2\bar P_3}{T},\quad
    l_3 = -\frac{\bar P_1\bar P_2\bar P_3}{T^2},

for any three real poles (repeated ones included); it equals Ackermann's formula
(:func:`~controllers_fmu.adrc.eso.observer_gain`) on :math:`(A, C)`.

VPPESO (paper eq. 43)
---------------------
The poles shrink exponentially towards ``p_min`` as the output estimation error grows:

.. math:: P_i(e) = p_{min} + (p_{0,i} - p_{min})\,\exp(-\delta_i\,\operatorname{sign}(e)\,e),

i.e. :math:`P_i(0) = p_{0,i}` (quiet observer for small errors) and :math:`P_i \to p_{min}`
(fast observer) for large ones; the gain is :func:`pole_placement_gain` of :math:`P(e(k))`
at every sample (:class:`VariablePolePlacementESO`). The paper's constants of eq. 43 are lost
in the extraction; the project's are in :data:`VPPESO_DEFAULTS` with their reasons.

VGESO baseline (paper ref. [16])
--------------------------------
The paper compares with "the discrete ESO with variable gain" of its ref. [16] without
defining it. :class:`TimeVaryingGainESO` implements the published time-varying-gain ESO of

    B.-Z. Guo, Z.-L. Zhao, C.-Z. Yao, "The active disturbance rejection control for
    nonlinear systems using time-varying-gain", Proc. 31st Chinese Control Conference,
    2012; Z.-L. Zhao, B.-Z. Guo, "On active disturbance rejection control for nonlinear
    systems using time-varying gain", European Journal of Control 23 (2015) 62-70,

whose linear form is :math:`\dot{\hat x}_i = \hat x_{i+1} + k_i\,r(t)^i\,(y - \hat x_1)` with the
rising gain :math:`r(t) = r_{start}\,e^{a t}` until it reaches :math:`r_0` (then constant),
introduced to suppress the observer's initial peaking. With :math:`k = (3, 3, 1)` (error
polynomial :math:`(s + r)^3`) and the same forward-Euler discretisation as the paper's
observer, the discrete gain is :math:`L = T\,[3r, 3r^2, r^3]`, i.e. a triple pole at
:math:`1 - r(t)T` -- :func:`pole_placement_gain` of that pole. Time is counted in samples
since the observer was (re)started.

Every constructor raises :class:`VariableESOParameterError` (a
:class:`~controllers_fmu.adrc.discretize.ADRCParameterError`, hence a ``ValueError``) naming
the parameter, for poles outside the unit circle, non-positive periods, rates or gains.
"""
from __future__ import annotations

import math

import numpy as np

from .discretize import ADRCParameterError, _check_Ts, _finite, _nonnegative, _positive, _real_scalar
from .eso import LinearESO, _check_poles

__all__ = [
    "VariableESOParameterError",
    "pole_placement_gain",
    "VariablePolePlacementESO",
    "TimeVaryingGainESO",
    "VPPESO_DEFAULTS",
    "VGESO_DEFAULTS",
    "FIXED_POLES",
    "observer_poles",
    "observer_discrete_gain",
]

#: The paper's fixed-pole ESO for comparison (Fig. 7).
FIXED_POLES = (0.52, 0.53, 0.51)

#: VPPESO constants (eq. 43). ``p0`` = the fixed-pole set, so the VPPESO differs from the
#: fixed ESO only by its schedule. ``p_min`` = 0.40 bounds the speed-up (observer bandwidth
#: -ln(p)/T from 65 to 92 rad/s). ``delta`` = 100 1/rad was computed, before any comparison,
#: from the linear error response of the fixed ESO to the paper's unit disturbance step
#: (peak |e| = 1.6e-4 rad): it moves the poles by (p0 - p_min)(1 - exp(-0.016)) ~ 0.002 and
#: l2 by ~0.55 there, the scale of the paper's Figs. 4-5.
VPPESO_DEFAULTS = {"p0": FIXED_POLES, "p_min": 0.40, "delta": (100.0, 100.0, 100.0)}

#: VGESO constants: final pole 0.52 (the mean of the fixed poles, r0 = (1 - 0.52)/T =
#: 48 rad/s), r_start = 1 rad/s (r(0) = e^0 of Guo-Zhao), growth a = 5 1/s (full gain after
#: ln(48)/5 = 0.77 s).
VGESO_DEFAULTS = {"p_final": 0.52, "r_start": 1.0, "rate": 5.0}


class VariableESOParameterError(ADRCParameterError):
    """Invalid parameter of a variable-gain ESO (a ValueError naming the parameter)."""


def _poles3(name, poles):
    try:
        p = _check_poles(name, poles, 3, discrete=True)
    except ADRCParameterError as exc:
        raise VariableESOParameterError(str(exc)) from None
    if np.iscomplexobj(p):
        raise VariableESOParameterError(f"{name} must be three real poles, got {np.asarray(poles).tolist()}")
    return tuple(float(v) for v in p)


def _gain(p1, p2, p3, T):
    q1, q2, q3 = p1 - 1.0, p2 - 1.0, p3 - 1.0
    return (-(q1 + q2 + q3), (q1 * q2 + q1 * q3 + q2 * q3) / T, -(q1 * q2 * q3) / (T * T))


def pole_placement_gain(poles, Ts):
    r"""Discrete gain :math:`L` of the 3rd-order forward-Euler ESO for three real poles.

    Closed form of the module docstring: :math:`\operatorname{eig}(A - L C)` = ``poles``
    with :math:`A = I + T_s A_c`, :math:`C = e_1^T`.

    Parameters
    ----------
    poles : sequence of 3 float
        Real poles strictly inside the unit circle.
    Ts : float
        Sampling period T > 0, s.

    Returns
    -------
    ndarray, shape (3,)
        :math:`[l_1, l_2, l_3]` (units 1, 1/s, 1/s^2).

    Raises
    ------
    VariableESOParameterError
        Poles not three real numbers with :math:`|p| < 1`, or a bad ``Ts``.
    """
    try:
        T = _check_Ts(Ts)
    except ADRCParameterError as exc:
        raise VariableESOParameterError(str(exc)) from None
    p = _poles3("poles", poles)
    return np.array(_gain(*p, T))


class _ScheduledESO(LinearESO):
    """Forward-Euler 3rd-order ESO whose poles are set by :meth:`_schedule` every sample.

    ``update(y)`` (inherited) stores :math:`y_k` and returns :math:`\\hat x(k)`;
    ``predict(u)`` evaluates the schedule with :math:`e(k) = y_k - \\hat x_1(k)`, places
    the poles and forms :math:`\\hat x(k+1)`. :attr:`poles` and :attr:`gain` are those used
    by the last ``predict`` (the initial ones before it). ``L``, ``error_matrix()`` and
    ``error_poles()`` describe the current (frozen-time) gain.
    """

    _float_path = False  # works on LinearESO's arrays (its own per-sample arithmetic)

    def __init__(self, *, b0, Ts, poles):
        p = _poles3("poles", poles)
        try:
            super().__init__(order=2, n_ext=1, b0=b0, Ts=Ts, poles=p, method="forward_euler")
        except VariableESOParameterError:
            raise
        except ADRCParameterError as exc:
            raise VariableESOParameterError(str(exc)) from None
        self._b0T = float(self._b0[0]) * self._Ts
        self._initial_poles = p
        self._set_poles(p)

    def _set_poles(self, p):
        self._poles = p
        self._Lp = _gain(p[0], p[1], p[2], self._Ts)

    def _schedule(self, e):  # pragma: no cover - abstract
        raise NotImplementedError

    def predict(self, u):
        """Time step with the applied input :math:`u_k`; returns :math:`\\hat x(k+1)` (read-only view)."""
        self._ubuf[...] = u
        x = self._xhat[0]
        x1, x2, x3 = float(x[0]), float(x[1]), float(x[2])
        e = float(self._ybuf[0]) - x1
        self._set_poles(self._schedule(e))
        l1, l2, l3 = self._Lp
        T = self._Ts
        uk = float(self._ubuf[0])
        xp = self._xpred[0]
        xp[0] = x1 + T * x2 + l1 * e
        xp[1] = x2 + T * x3 + self._b0T * uk + l2 * e
        xp[2] = x3 + l3 * e
        self._innov[0] = e
        return self._xpred_ro

    def reset(self):
        """Zero the state (as :meth:`LinearESO.reset`) and return to the initial poles."""
        super().reset()
        self._restart()

    def _restart(self):
        self._set_poles(self._initial_poles)

    # ------------------------------------------------------------------ analysis
    @property
    def poles(self):
        """Poles used by the last step, tuple of 3 floats."""
        return self._poles

    @property
    def gain(self):
        """Discrete gain :math:`L(k)` of the last step (paper's form), ndarray (3,)."""
        return np.array(self._Lp)

    @property
    def L(self):
        """Current continuous-style gain :math:`L(k)/T` (as :attr:`LinearESO.L`)."""
        return np.array(self._Lp) / self._Ts

    @property
    def innovation(self):
        """Output estimation error e(k) of the last step."""
        return float(self._innov[0])

    def error_matrix(self):
        """Frozen-time error transition matrix :math:`A - L(k) C`."""
        return self._Ad - np.outer(np.array(self._Lp), self._C)

    def error_poles(self):
        """Eigenvalues of :meth:`error_matrix` (sorted)."""
        ev = np.linalg.eigvals(self.error_matrix())
        return np.sort(ev.real) if np.all(np.abs(ev.imag) < 1e-9) else np.sort_complex(ev)

    def get_state(self):
        st = super().get_state()
        st["poles"] = list(self._poles)
        return st

    def set_state(self, state):
        super().set_state(state)
        try:
            p = tuple(_finite("state['poles']", v) for v in state.get("poles", self._initial_poles))
        except (TypeError, ValueError):
            raise VariableESOParameterError("state['poles'] must be three finite numbers") from None
        if len(p) != 3:
            raise VariableESOParameterError("state['poles'] must be three finite numbers")
        self._set_poles(p)


class VariablePolePlacementESO(_ScheduledESO):
    r"""VPPESO of paper A: poles :math:`P_i(e) = p_{min} + (p_{0,i} - p_{min}) e^{-\delta_i |e|}`.

    Parameters
    ----------
    b0 : float
        Model input gain (nonzero); the paper's 100.
    Ts : float
        Sampling period T > 0 (the paper's 0.01 s).
    p0 : sequence of 3 float, optional
        Poles at zero error, :math:`p_{min} \le p_{0,i} < 1`.
    p_min : float, optional
        Limit pole for large errors, :math:`-1 < p_{min}`.
    delta : float or sequence of 3 float, optional
        Decay rates :math:`\delta_i \ge 0` (1/rad for an angle output).

    Defaults are :data:`VPPESO_DEFAULTS`.
    """

    def __init__(self, *, b0, Ts, p0=VPPESO_DEFAULTS["p0"], p_min=VPPESO_DEFAULTS["p_min"],
                 delta=VPPESO_DEFAULTS["delta"]):
        p0 = _poles3("p0", p0)
        try:
            pm = _finite("p_min", p_min)
            d = np.broadcast_to(np.asarray(delta, dtype=float), (3,)) if np.ndim(delta) <= 1 else None
        except (ADRCParameterError, ValueError, TypeError):
            raise VariableESOParameterError(f"p_min and delta must be real numbers, got {p_min!r}, {delta!r}") from None
        if d is None:
            raise VariableESOParameterError(f"delta must be a number or 3 numbers, got {delta!r}")
        if not -1.0 < pm < 1.0:
            raise VariableESOParameterError(f"p_min must lie strictly inside the unit circle (-1, 1), got {pm!r}")
        if any(p < pm for p in p0):
            raise VariableESOParameterError(f"p0 must be >= p_min = {pm}, got {list(p0)}")
        if not (np.all(np.isfinite(d)) and np.all(d >= 0.0)):
            raise VariableESOParameterError(f"delta must be finite and >= 0, got {np.asarray(delta).tolist()}")
        self._p0 = p0
        self._pmin = pm
        self._alpha = tuple(p - pm for p in p0)
        self._delta = tuple(float(v) for v in d)
        super().__init__(b0=b0, Ts=Ts, poles=p0)

    def schedule(self, e):
        """Poles :math:`P(e)` for an output estimation error ``e`` (tuple of 3)."""
        return self._schedule(_real_scalar("e", e))

    def _schedule(self, e):
        a = abs(e)
        pm = self._pmin
        return tuple(pm + al * math.exp(-d * a) for al, d in zip(self._alpha, self._delta))

    @property
    def p0(self):
        return self._p0

    @property
    def p_min(self):
        return self._pmin

    @property
    def delta(self):
        return self._delta

    def __repr__(self):
        return (f"VariablePolePlacementESO(b0={float(self._b0[0])!r}, Ts={self._Ts!r}, "
                f"p0={list(self._p0)!r}, p_min={self._pmin!r}, delta={list(self._delta)!r})")


class TimeVaryingGainESO(_ScheduledESO):
    r"""VGESO baseline: Guo-Zhao time-varying gain, triple pole :math:`1 - r(t)T`.

    :math:`r(t_k) = \min(r_{start}\,e^{a k T},\ r_0)`, :math:`r_0 = (1 - p_{final})/T`, with
    :math:`k` the samples since the observer was reset or initialised.

    Parameters
    ----------
    b0, Ts : float
        As for :class:`VariablePolePlacementESO`.
    p_final : float, optional
        Pole reached when the gain is fully raised, :math:`|p| < 1`.
    r_start : float, optional
        Initial gain scale :math:`r(0) > 0` (rad/s); its pole :math:`1 - r_{start}T` must lie
        inside the unit circle and not below ``p_final``.
    rate : float, optional
        Growth rate :math:`a > 0` of the gain, 1/s.

    Defaults are :data:`VGESO_DEFAULTS`.
    """

    def __init__(self, *, b0, Ts, p_final=VGESO_DEFAULTS["p_final"],
                 r_start=VGESO_DEFAULTS["r_start"], rate=VGESO_DEFAULTS["rate"]):
        try:
            T = _check_Ts(Ts)
            pf = _finite("p_final", p_final)
            rs = _positive("r_start", r_start)
            a = _positive("rate", rate)
        except ADRCParameterError as exc:
            raise VariableESOParameterError(str(exc)) from None
        if not -1.0 < pf < 1.0:
            raise VariableESOParameterError(f"p_final must lie strictly inside the unit circle (-1, 1), got {pf!r}")
        p_start = 1.0 - rs * T
        if not pf <= p_start < 1.0:
            raise VariableESOParameterError(
                f"r_start must give a start pole 1 - r_start*Ts in [p_final, 1), got {p_start!r}")
        self._pf, self._rs, self._a = pf, rs, a
        self._r0 = (1.0 - pf) / T
        self._k = 0
        super().__init__(b0=b0, Ts=T, poles=(p_start,) * 3)

    def gain_scale(self, t):
        """:math:`r(t) = \\min(r_{start} e^{a t}, r_0)` (rad/s), t in s since the start."""
        t = _nonnegative("t", t)
        return self._scale(t)

    def _scale(self, t):
        x = self._a * t
        if x > 700.0:
            return self._r0
        return min(self._rs * math.exp(x), self._r0)

    def _schedule(self, e):
        p = 1.0 - self._scale(self._k * self._Ts) * self._Ts
        self._k += 1
        return (p, p, p)

    def _restart(self):
        self._k = 0
        super()._restart()

    def initialize(self, y):
        """Bumpless start (as :meth:`LinearESO.initialize`); restarts the gain ramp."""
        super().initialize(y)

    @property
    def samples(self):
        """Samples since the last reset/initialisation."""
        return self._k

    def get_state(self):
        st = super().get_state()
        st["k"] = self._k
        return st

    def set_state(self, state):
        super().set_state(state)
        k = state.get("k", 0)
        if isinstance(k, bool) or not isinstance(k, int) or k < 0:
            raise VariableESOParameterError(f"state['k'] must be a non-negative integer, got {k!r}")
        self._k = k

    def __repr__(self):
        return (f"TimeVaryingGainESO(b0={float(self._b0[0])!r}, Ts={self._Ts!r}, "
                f"p_final={self._pf!r}, r_start={self._rs!r}, rate={self._a!r})")


def observer_poles(eso):
    """Poles in use: the schedule's for the classes here, else the design poles of a LinearESO."""
    if isinstance(eso, _ScheduledESO):
        return eso.poles
    return tuple(float(v) for v in np.real(eso._target))


def observer_discrete_gain(eso):
    """Discrete gain :math:`L` in the paper's form (forward-Euler LinearESO: :math:`T_s` times its ``L``)."""
    if isinstance(eso, _ScheduledESO):
        return eso.gain
    if eso.method != "forward_euler":
        raise VariableESOParameterError("observer_discrete_gain needs a forward_euler observer")
    return eso.L * eso.Ts
