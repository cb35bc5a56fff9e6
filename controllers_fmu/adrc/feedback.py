"""Feedback laws used inside ADRC: discrete LQR, PD and a discrete PID.

All constructors take keyword-only arguments and raise
:class:`~controllers_fmu.adrc.discretize.ADRCParameterError` on invalid input.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import solve_discrete_are
from scipy.special import comb

from .discretize import (
    ADRCParameterError,
    _check_Ts,
    _finite,
    _matrix,
    _nonnegative,
    _positive,
    _positive_int,
    _real_scalar,
)

__all__ = ["discrete_lqr", "controller_gains_from_bandwidth", "PD", "MeasuredErrorPD", "PID", "ANTI_WINDUP_MODES"]

#: Accepted values of ``PID(anti_windup=...)``.
ANTI_WINDUP_MODES = ("clamping", "back_calculation", "none")


def discrete_lqr(A, B, Q, R):
    """Infinite-horizon discrete-time LQR.

    Minimises :math:`J = \\sum_k x_k^T Q x_k + u_k^T R u_k` for
    :math:`x_{k+1} = A x_k + B u_k` with :math:`u_k = -K x_k`, where
    :math:`P` solves the discrete algebraic Riccati equation

    .. math::

        P = A^T P A - A^T P B (R + B^T P B)^{-1} B^T P A + Q,\\qquad
        K = (R + B^T P B)^{-1} B^T P A .

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, p)
    Q : array_like, shape (n, n)
        Symmetric positive semi-definite state weight.
    R : array_like, shape (p, p) or float
        Symmetric positive definite input weight.

    Returns
    -------
    K : ndarray, shape (p, n)
    P : ndarray, shape (n, n)

    Raises
    ------
    ADRCParameterError
        On inconsistent shapes, non-symmetric or indefinite weights, or if
        the Riccati equation has no stabilising solution.

    Examples
    --------
    >>> K, P = discrete_lqr([[1, .01], [0, 1]], [[0], [1]], np.diag([10, 2]), 1)
    >>> np.round(K, 4)
    array([[1.6188, 0.7541]])
    """
    A = _matrix("A", A)
    n = A.shape[0]
    if A.shape != (n, n) or n == 0:
        raise ADRCParameterError(f"A must be a non-empty square matrix, got shape {A.shape}")
    B = _matrix("B", B, vector_as="column")
    if B.shape[0] != n:
        raise ADRCParameterError(f"B must have {n} rows, got shape {B.shape}")
    p = B.shape[1]
    Q = _matrix("Q", Q, vector_as="scalar")
    if Q.shape != (n, n):
        raise ADRCParameterError(f"Q must have shape {(n, n)}, got {Q.shape}")
    R = _matrix("R", R, vector_as="scalar")
    if R.shape != (p, p):
        raise ADRCParameterError(f"R must have shape {(p, p)}, got {R.shape}")
    if not np.allclose(Q, Q.T, rtol=1e-10, atol=1e-12):
        raise ADRCParameterError("Q must be symmetric")
    if not np.allclose(R, R.T, rtol=1e-10, atol=1e-12):
        raise ADRCParameterError("R must be symmetric")
    if np.min(np.linalg.eigvalsh(Q)) < -1e-12 * max(1.0, np.max(np.abs(Q))):
        raise ADRCParameterError("Q must be positive semi-definite")
    if np.min(np.linalg.eigvalsh(R)) <= 0.0:
        raise ADRCParameterError("R must be positive definite")
    try:
        P = solve_discrete_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ADRCParameterError(f"discrete_lqr: no stabilising Riccati solution ({exc})") from None
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    return K, P


def controller_gains_from_bandwidth(omega_c, order):
    """State-feedback gains placing the closed loop at :math:`(s+\\omega_c)^n`.

    For the ADRC-reduced plant :math:`y^{(n)} = \\bar u` and
    :math:`\\bar u = \\sum_i k_i (r^{(i-1)} - \\hat x_i)`:

    .. math:: k_i = \\binom{n}{i-1}\\,\\omega_c^{\\,n-i+1},\\qquad i = 1..n

    (``order=2``: :math:`k_p = \\omega_c^2,\\ k_d = 2\\omega_c`).

    Returns
    -------
    ndarray, shape (order,)
    """
    wc = _positive("omega_c", omega_c)
    n = _positive_int("order", order)
    return np.array([comb(n, i - 1, exact=True) * wc ** (n - i + 1) for i in range(1, n + 1)],
                    dtype=float)


class PD:
    """Proportional-derivative law.

    .. math:: u = k_p\\, e + k_d\\, \\dot e

    In :class:`~controllers_fmu.adrc.controller.ADRCController` it acts on
    :math:`e = r - \\hat x_1` and :math:`\\dot e = \\dot r - \\hat x_2`.

    Parameters
    ----------
    kp, kd : float
        Finite, non-negative gains.
    """

    __slots__ = ("_kp", "_kd")

    def __init__(self, *, kp, kd=0.0):
        self._kp = _nonnegative("kp", kp)
        self._kd = _nonnegative("kd", kd)

    @classmethod
    def from_bandwidth(cls, omega_c):
        """:math:`k_p = \\omega_c^2,\\ k_d = 2\\omega_c` (closed loop :math:`(s+\\omega_c)^2`)."""
        wc = _positive("omega_c", omega_c)
        return cls(kp=wc * wc, kd=2.0 * wc)

    def control(self, e, de):
        """Return :math:`k_p e + k_d \\dot e`."""
        return self._kp * e + self._kd * de

    __call__ = control

    @property
    def kp(self):
        return self._kp

    @property
    def kd(self):
        return self._kd

    def __repr__(self):
        return f"PD(kp={self._kp!r}, kd={self._kd!r})"


class MeasuredErrorPD:
    """PD law with the proportional error on the measured output (paper B, eq. 21).

    .. math:: \\bar u = k_p (r - y) + k_d (\\dot r - \\hat x_2)

    The measured output :math:`y` replaces the estimate :math:`\\hat x_1` of :class:`PD`;
    set :attr:`y` before each sample. Called as ``law(r, r_dot, x_hat)`` by
    :class:`~controllers_fmu.adrc.controller.ADRCController`.

    Parameters
    ----------
    kp, kd : float
        Finite, non-negative gains.
    """

    __slots__ = ("kp", "kd", "y")

    def __init__(self, *, kp, kd=0.0):
        self.kp, self.kd, self.y = _nonnegative("kp", kp), _nonnegative("kd", kd), 0.0

    def __call__(self, r, r_dot, x):
        return self.kp * (r - self.y) + self.kd * (r_dot - x[1])


class PID:
    """Discrete PID (backward Euler) with filtered derivative, limits and anti-windup.

    Continuous prototype
    :math:`u = k_p e + k_i \\int e\\,dt + k_d\\, \\frac{s}{\\tau s + 1} e`,
    discretised with backward Euler :math:`s \\to (1 - z^{-1})/T_s`.
    Exact difference equations at sample :math:`k`:

    .. math::

        P_k &= k_p e_k \\\\
        D_k &= \\frac{\\tau}{\\tau + T_s} D_{k-1} + \\frac{k_d}{\\tau + T_s}(e_k - e_{k-1})
            \\quad(\\tau = 0:\\ D_k = k_d (e_k - e_{k-1})/T_s) \\\\
        I^{*}_k &= I_{k-1} + k_i T_s e_k \\\\
        v_k &= P_k + I_k + D_k,\\qquad u_k = \\operatorname{sat}(v_k)

    with :math:`I_k` from the anti-windup mode:

    * ``"none"``: :math:`I_k = I^{*}_k`.
    * ``"clamping"`` (conditional integration): :math:`I_k = I_{k-1}` if
      :math:`P_k + I^{*}_k + D_k > u_{\\max}` and :math:`e_k > 0`, or
      :math:`< u_{\\min}` and :math:`e_k < 0`; otherwise :math:`I^{*}_k`.
    * ``"back_calculation"`` (implicit/backward Euler):
      :math:`I_k = I_{k-1} + k_i T_s e_k + k_{aw} T_s(u_k - v_k)`, solved in
      closed form: with :math:`v^{*} = P_k + I^{*}_k + D_k`, if
      :math:`v^{*} > u_{\\max}`:
      :math:`I_k = (I^{*}_k + k_{aw}T_s(u_{\\max} - P_k - D_k))/(1 + k_{aw}T_s)`
      (symmetrically for :math:`u_{\\min}`), else :math:`I_k = I^{*}_k`.
      Unconditionally stable for any :math:`k_{aw} > 0`. Inactive when
      :math:`k_i = 0` (no integrator to unwind).

    On the first sample after construction/:meth:`reset`,
    :math:`e_{-1} := e_0` (no derivative kick) and :math:`D_{-1} = I_{-1} = 0`.

    Parameters
    ----------
    kp, ki, kd : float
        Non-negative finite gains (``kd`` in units·s).
    Ts : float
        Sampling period :math:`T_s > 0`.
    derivative_filter_tau : float, optional
        :math:`\\tau \\ge 0` in s; 0 (default) means no filter.
    u_min, u_max : float, optional
        Output limits, ``u_min < u_max``; infinite means none.
    anti_windup : {"clamping", "back_calculation", "none"}
    kaw : float, optional
        Back-calculation gain :math:`k_{aw} > 0` (1/s). Default ``ki/kp``
        (tracking time constant :math:`T_t = T_i`); required if ``kp == 0``.
    """

    def __init__(self, *, kp, ki=0.0, kd=0.0, Ts, derivative_filter_tau=0.0,
                 u_min=-math.inf, u_max=math.inf, anti_windup="clamping", kaw=None):
        self._kp = _nonnegative("kp", kp)
        self._ki = _nonnegative("ki", ki)
        self._kd = _nonnegative("kd", kd)
        self._Ts = _check_Ts(Ts)
        self._tau = _nonnegative("derivative_filter_tau", derivative_filter_tau)
        lo = _real_scalar("u_min", u_min)
        hi = _real_scalar("u_max", u_max)
        if math.isnan(lo) or math.isnan(hi) or not lo < hi:
            raise ADRCParameterError(f"u_min must be < u_max, got u_min={lo!r}, u_max={hi!r}")
        self._lo, self._hi = lo, hi
        if anti_windup not in ANTI_WINDUP_MODES:
            raise ADRCParameterError(
                f"anti_windup must be one of {ANTI_WINDUP_MODES}, got {anti_windup!r}")
        self._aw = anti_windup
        if kaw is None:
            if anti_windup == "back_calculation":
                if self._kp == 0.0:
                    raise ADRCParameterError(
                        "kaw must be given for back_calculation when kp == 0")
                kaw = self._ki / self._kp if self._ki > 0.0 else 1.0 / self._Ts
            else:
                kaw = 0.0
            self._kaw = float(kaw)
        else:
            self._kaw = _positive("kaw", kaw)
        Ts, tau = self._Ts, self._tau
        self._d_a = tau / (tau + Ts)
        self._d_b = self._kd / (tau + Ts)
        self._kiTs = self._ki * Ts
        self._kawTs = self._kaw * Ts
        self.reset()

    def reset(self):
        """Zero the integrator, derivative filter and memories."""
        self._I = 0.0
        self._D = 0.0
        self._e_prev = 0.0
        self._u = 0.0
        self._v = 0.0
        self._first = True

    def step(self, e):
        """Advance one sample with error :math:`e_k` and return :math:`u_k`."""
        e = float(e)
        if self._first:
            e_prev = e
            self._first = False
        else:
            e_prev = self._e_prev
        D = self._d_a * self._D + self._d_b * (e - e_prev)
        P = self._kp * e
        I_prev = self._I
        I = I_prev + self._kiTs * e
        v = P + I + D
        lo, hi = self._lo, self._hi
        aw = self._aw
        if aw == "clamping":
            if (v > hi and e > 0.0) or (v < lo and e < 0.0):
                I = I_prev
                v = P + I + D
        elif aw == "back_calculation" and self._kiTs > 0.0:
            if v > hi:
                I = (I + self._kawTs * (hi - P - D)) / (1.0 + self._kawTs)
                v = P + I + D
            elif v < lo:
                I = (I + self._kawTs * (lo - P - D)) / (1.0 + self._kawTs)
                v = P + I + D
        u = lo if v < lo else (hi if v > hi else v)
        self._I, self._D, self._e_prev, self._v, self._u = I, D, e, v, u
        return u

    # -------------------------------------------------------- introspection
    @property
    def integral(self):
        """Integrator state :math:`I_k`."""
        return self._I

    @property
    def derivative(self):
        """Filtered derivative term :math:`D_k`."""
        return self._D

    @property
    def u_unsat(self):
        """Last unsaturated output :math:`v_k`."""
        return self._v

    @property
    def kaw(self):
        return self._kaw

    def get_state(self):
        """JSON-able state dictionary."""
        return {"I": self._I, "D": self._D, "e_prev": self._e_prev, "u": self._u,
                "v": self._v, "first": self._first}

    def set_state(self, state):
        """Restore a state from :meth:`get_state`."""
        try:
            vals = {k: _finite(f"state[{k!r}]", state[k]) for k in ("I", "D", "e_prev", "u", "v")}
            first = bool(state["first"])
        except (KeyError, TypeError):
            raise ADRCParameterError(
                "state must be a dict with keys I, D, e_prev, u, v, first") from None
        self._I, self._D, self._e_prev = vals["I"], vals["D"], vals["e_prev"]
        self._u, self._v, self._first = vals["u"], vals["v"], first

    def __repr__(self):
        return (f"PID(kp={self._kp!r}, ki={self._ki!r}, kd={self._kd!r}, Ts={self._Ts!r}, "
                f"derivative_filter_tau={self._tau!r}, u_min={self._lo!r}, u_max={self._hi!r}, "
                f"anti_windup={self._aw!r}, kaw={self._kaw!r})")
