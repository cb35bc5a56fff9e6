"""Linear extended state observers (LESO) for the canonical ADRC model.

Canonical ADRC model of a plant of order :math:`n` with :math:`m` extended
states (the *total disturbance* :math:`f` is modelled as an :math:`m`-th order
integrator chain, :math:`f^{(m)} = 0`):

.. math::

    y^{(n)} = f + b_0 u, \\qquad
    x = [\\,y,\\ \\dot y,\\ \\dots,\\ y^{(n-1)},\\ f,\\ \\dot f,\\ \\dots,\\ f^{(m-1)}\\,]^T
    \\in \\mathbb{R}^{N},\\ N = n + m,

.. math::

    \\dot x = A_c x + B u,\\quad y = C x,\\qquad
    A_c = \\begin{bmatrix} 0 & I_{N-1} \\\\ 0 & 0 \\end{bmatrix},\\quad
    B = b_0 e_n,\\quad C = e_1^T .

The observer estimates :math:`\\hat x`; :math:`\\hat x_{n+1} = \\hat f` is the
disturbance estimate that the ADRC law cancels.

Three discrete realisations are provided by :class:`LinearESO`
(see its docstring for the exact difference equations) and a
continuous one by :class:`ContinuousLinearESO`.
"""

from __future__ import annotations

from operator import mul as _mul

import numpy as np
from scipy.linalg import expm
from scipy.special import comb

from .discretize import (
    ADRCParameterError,
    _check_method,
    _check_Ts,
    _matrix,
    _positive,
    _positive_int,
    _vector,
    backward_euler,
    discrete_poles_from_bandwidth,
    forward_euler,
    zoh,
)

__all__ = [
    "observer_gain",
    "canonical_model",
    "bandwidth_observer_gains",
    "LinearESO",
    "ContinuousLinearESO",
]


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------

def _check_poles(name, poles, N, *, discrete):
    """Validate a list of ``N`` poles: finite, conjugate-closed, stable."""
    try:
        p = np.array(poles, dtype=complex)
    except (TypeError, ValueError):
        raise ADRCParameterError(f"{name} must be a sequence of {N} numbers, got {poles!r}") from None
    if p.ndim != 1 or p.size != N:
        raise ADRCParameterError(f"{name} must contain exactly {N} poles, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ADRCParameterError(f"{name} must be finite, got {p.tolist()}")
    coeffs = np.poly(p)
    if np.max(np.abs(coeffs.imag)) > 1e-10 * max(1.0, np.max(np.abs(coeffs.real))):
        raise ADRCParameterError(
            f"{name} must be real or come in complex-conjugate pairs, got {p.tolist()}")
    if discrete:
        if np.any(np.abs(p) >= 1.0):
            raise ADRCParameterError(
                f"{name} are discrete poles and must lie strictly inside the unit circle "
                f"(|p| < 1), got {p.tolist()}")
    elif np.any(p.real >= 0.0):
        raise ADRCParameterError(
            f"{name} are continuous poles and must have negative real part, got {p.tolist()}")
    if np.all(p.imag == 0.0):
        return p.real.copy()
    return p


def _characteristic_matrix(A, poles):
    """:math:`\\varphi(A) = \\prod_i (A - p_i I)` as a product of factors, a conjugate pair as
    :math:`(A - \\Re p\\, I)^2 + (\\Im p)^2 I`.

    Not by Horner's rule on the expanded coefficients: for poles clustered near the eigenvalues
    of :math:`A` (a ZOH model at a short sample period, all poles at :math:`e^{-\\omega_o T_s}`
    near 1) that sum of O(1) terms cancels to O((1 - p)^N) and loses up to N·log10(1/(1 - p))
    digits (relative error 1e-6 of the ESO gain at order 3, :math:`\\omega_o T_s = 0.004`); the
    product keeps the error near :math:`\\epsilon/(1 - p)`.
    """
    N = A.shape[0]
    I = np.eye(N)
    phi = I.copy()
    for p in poles:
        if p.imag == 0.0:
            phi = phi @ (A - p.real * I)
        elif p.imag > 0.0:  # its conjugate (checked by the caller) is in this factor too
            M = A - p.real * I
            phi = phi @ (M @ M + p.imag ** 2 * I)
    return phi


def observer_gain(A, C, poles):
    """Observer gain for a single-output system by Ackermann's formula.

    Returns :math:`L` such that :math:`\\operatorname{eig}(A - L C)` equals
    ``poles``:

    .. math::

        L = \\varphi(A)\\, \\mathcal{O}^{-1} e_N,\\qquad
        \\varphi(\\lambda) = \\prod_i (\\lambda - p_i),\\qquad
        \\mathcal{O} = \\begin{bmatrix} C \\\\ C A \\\\ \\vdots \\\\ C A^{N-1}\\end{bmatrix}.

    Ackermann's formula is exact for repeated poles (unlike
    :func:`scipy.signal.place_poles`, which rejects multiplicities larger
    than the rank of ``C``). It is used for both continuous (``A - LC``) and
    discrete problems; for the "current" observer form pass
    ``(Ad, C @ Ad)``.

    Parameters
    ----------
    A : array_like, shape (N, N)
    C : array_like, shape (1, N) or (N,)
        Single output row.
    poles : sequence of N complex
        Desired eigenvalues; complex values must come in conjugate pairs.
        No stability check is done here.

    Returns
    -------
    L : ndarray, shape (N,)

    Raises
    ------
    ADRCParameterError
        On wrong shapes, non-conjugate poles, or an unobservable pair.
    """
    A = _matrix("A", A)
    N = A.shape[0]
    if A.shape != (N, N) or N == 0:
        raise ADRCParameterError(f"A must be a non-empty square matrix, got shape {A.shape}")
    C = _matrix("C", C, vector_as="row")
    if C.shape != (1, N):
        raise ADRCParameterError(f"C must be a single output row of length {N}, got shape {C.shape}")
    p = np.array(poles, dtype=complex)
    if p.ndim != 1 or p.size != N:
        raise ADRCParameterError(f"poles must contain exactly {N} values, got shape {p.shape}")
    coeffs = np.poly(p)
    if np.max(np.abs(coeffs.imag)) > 1e-10 * max(1.0, np.max(np.abs(coeffs.real))):
        raise ADRCParameterError("poles must be real or come in complex-conjugate pairs")
    phi = _characteristic_matrix(A, p)
    rows = [C[0]]
    for _ in range(N - 1):
        rows.append(rows[-1] @ A)
    O = np.array(rows)
    if np.linalg.matrix_rank(O) < N:
        raise ADRCParameterError("(A, C) is not observable; the poles cannot be placed")
    eN = np.zeros(N)
    eN[-1] = 1.0
    return phi @ np.linalg.solve(O, eN)


def canonical_model(order, n_ext=1, b0=1.0):
    """Continuous canonical ADRC model matrices.

    .. math::

        \\dot x = A_c x + B u,\\ y = C x,\\qquad
        (A_c)_{i,i+1} = 1,\\quad B = b_0 e_n,\\quad C = e_1^T .

    Parameters
    ----------
    order : int
        Plant order :math:`n \\ge 1`.
    n_ext : int, optional
        Number of extended states :math:`m \\ge 1`.
    b0 : float, optional
        Input gain :math:`b_0` (nonzero).

    Returns
    -------
    Ac : ndarray, shape (N, N)
    B : ndarray, shape (N, 1)
    C : ndarray, shape (1, N)
    """
    n = _positive_int("order", order)
    m = _positive_int("n_ext", n_ext)
    b0 = _vector("b0", b0, 1, nonzero=True)[0]
    N = n + m
    Ac = np.eye(N, k=1)
    B = np.zeros((N, 1))
    B[n - 1, 0] = b0
    C = np.zeros((1, N))
    C[0, 0] = 1.0
    return Ac, B, C


def bandwidth_observer_gains(bandwidth, N):
    """Continuous bandwidth-parameterised observer gains.

    Gains placing all eigenvalues of :math:`A_c - L C` at :math:`-\\omega_o`,
    i.e. :math:`\\det(sI - A_c + LC) = (s + \\omega_o)^{N}`:

    .. math:: l_i = \\binom{N}{i}\\, \\omega_o^{\\,i},\\qquad i = 1, \\dots, N .

    Parameters
    ----------
    bandwidth : float
        :math:`\\omega_o > 0` in rad/s.
    N : int
        Observer order :math:`n + m`.

    Returns
    -------
    ndarray, shape (N,)
    """
    wo = _positive("bandwidth", bandwidth)
    N = _positive_int("N", N)
    return np.array([comb(N, i, exact=True) * wo ** i for i in range(1, N + 1)], dtype=float)


# ---------------------------------------------------------------------------
# discrete observer
# ---------------------------------------------------------------------------

class LinearESO:
    """Discrete linear extended state observer, vectorised over channels.

    Observer for the canonical model :math:`y^{(n)} = f + b_0 u`
    (module docstring) with state
    :math:`\\hat x = [\\hat y, \\dots, \\hat y^{(n-1)}, \\hat f, \\dots, \\hat f^{(m-1)}]`.
    ``channels`` identical, independent observers (e.g. three attitude axes)
    are run side by side; only :math:`b_0` may differ per channel.
    :attr:`x_hat` always has shape ``(channels, N)``.

    Per sample call ``update(y_k)`` (measurement, returns the estimate used
    for control) and then ``predict(u_k)`` with the input actually applied.

    Parameters
    ----------
    order : int
        Plant order :math:`n \\ge 1`.
    n_ext : int, optional
        Number of extended states :math:`m \\ge 1` (default 1).
    b0 : float or array_like, shape (channels,)
        Model input gain :math:`b_0` (nonzero).
    Ts : float
        Sampling period :math:`T_s > 0` in s.
    bandwidth : float, optional
        Observer bandwidth :math:`\\omega_o` (rad/s): continuous observer
        polynomial :math:`(s + \\omega_o)^{N}` mapped to the z-plane
        according to ``method`` (see :func:`discrete_poles_from_bandwidth`).
    poles : sequence of N complex, optional
        Explicit *discrete* eigenvalues of the estimation-error dynamics
        (real or conjugate pairs, :math:`|p| < 1`). Exactly one of
        ``bandwidth`` and ``poles`` must be given.
    method : {"zoh_current", "forward_euler", "backward_euler"}
        Discrete realisation (below). Default ``"zoh_current"``.
    channels : int, optional
        Number of independent observers (default 1).

    Notes
    -----
    ``"zoh_current"`` (current/corrector form as in Herbst's LADRC
    blockset and *pyadrc*): :math:`(A_d, B_d)` is the exact ZOH model of
    :math:`(A_c, B)`,

    .. math::

        \\text{update:}\\quad \\hat x_{k|k} = \\hat x_{k|k-1} + L_c (y_k - C \\hat x_{k|k-1}),\\qquad
        \\text{predict:}\\quad \\hat x_{k+1|k} = A_d \\hat x_{k|k} + B_d u_k .

    :math:`L_c` is placed (Ackermann on :math:`(A_d, C A_d)`) so that
    :math:`(I - L_c C) A_d` has the requested eigenvalues; with ``bandwidth``
    all are at :math:`e^{-\\omega_o T_s}`.

    ``"forward_euler"``:

    .. math::

        \\hat x_{k+1} = \\hat x_k + T_s\\big(A_c \\hat x_k + B u_k + L (y_k - C \\hat x_k)\\big).

    ``update(y_k)`` stores :math:`y_k` and returns :math:`\\hat x_k`
    (computed at the previous sample, no current correction);
    ``predict(u_k)`` performs the Euler step. With ``bandwidth``,
    :math:`L` are the continuous gains :math:`l_i = \\binom{N}{i}\\omega_o^i`
    and the error poles are at :math:`1 - \\omega_o T_s` (requires
    :math:`\\omega_o T_s < 2`); with ``poles``, :math:`L` is placed on
    :math:`I + T_s(A_c - L C)`.

    ``"backward_euler"``:

    .. math::

        \\hat x_k = \\hat x_{k-1} + T_s\\big(A_c \\hat x_k + B u_{k-1} + L (y_k - C \\hat x_k)\\big),

    solved in closed form. With :math:`A_d = (I - T_s A_c)^{-1}`,
    :math:`B_d = T_s A_d B` (see :func:`backward_euler`) and
    :math:`K = T_s A_d L` this is exactly the current form above with
    :math:`L_c = K / (1 + C K)`: ``predict(u_{k-1})`` stores
    :math:`\\bar x_k = A_d \\hat x_{k-1} + B_d u_{k-1}` and ``update(y_k)``
    returns :math:`\\hat x_k = \\bar x_k + L_c (y_k - C\\bar x_k)`. The error
    dynamics are :math:`(I - L_c C) A_d = (I - T_s (A_c - L C))^{-1}`; with
    ``bandwidth`` (continuous gains) the poles are at
    :math:`1/(1 + \\omega_o T_s)`; with ``poles`` they are placed directly
    (a pole at exactly 0 is not realisable with finite :math:`L`).

    Gains are computed in time-scaled coordinates
    :math:`z_i = T_s^{\\,i-1} x_i` (in which the model is independent of
    :math:`T_s`) to keep Ackermann's formula well conditioned for small
    :math:`T_s`.

    Eigenvalues of a matrix with a pole of multiplicity :math:`N` are only
    computable to about :math:`\\epsilon^{1/N}`; :meth:`error_poles` for the
    bandwidth case therefore agrees with the design only to that accuracy,
    while the characteristic polynomial agrees to rounding.
    """

    #: one channel runs in plain floats (a subclass that works on the arrays sets False)
    _float_path = True

    def __init__(self, *, order, n_ext=1, b0, Ts, bandwidth=None, poles=None,
                 method="zoh_current", channels=1):
        n = _positive_int("order", order)
        m = _positive_int("n_ext", n_ext)
        ch = _positive_int("channels", channels)
        Ts = _check_Ts(Ts)
        method = _check_method(method)
        b0v = _vector("b0", b0, ch, nonzero=True)
        if (bandwidth is None) == (poles is None):
            raise ADRCParameterError("exactly one of bandwidth or poles must be given")
        N = n + m
        Ac, Bu, C = canonical_model(n, m, 1.0)
        scale = Ts ** np.arange(N)          # z = diag(scale) x
        inv_scale = 1.0 / scale
        Jsh = np.eye(N, k=1)                # Ts * T Ac T^-1 (scaled model)
        e1 = np.zeros(N)
        e1[0] = 1.0

        if bandwidth is not None:
            wo = _positive("bandwidth", bandwidth)
            if method == "forward_euler" and not wo * Ts < 2.0:
                raise ADRCParameterError(
                    f"bandwidth*Ts must be < 2 for a stable forward_euler observer, "
                    f"got {wo * Ts!r}")
            target = discrete_poles_from_bandwidth(wo, N, Ts, method)
        else:
            wo = None
            target = _check_poles("poles", poles, N, discrete=True)
            if method == "backward_euler" and np.any(np.abs(target) < 1e-12):
                raise ADRCParameterError(
                    "poles: a pole at 0 cannot be realised by the backward_euler observer "
                    "(finite L); use zoh_current or a nonzero pole")

        if method == "zoh_current":
            Ad, Bd = zoh(Ac, Bu, Ts)
            Adz = expm(Jsh)
            Lz = observer_gain(Adz, e1 @ Adz, target)
            Lc = inv_scale * Lz
            L = Lc.copy()
        elif method == "forward_euler":
            Ad, Bd = forward_euler(Ac, Bu, Ts)
            if wo is not None:
                L = bandwidth_observer_gains(wo, N)
            else:
                Lz = observer_gain(np.eye(N) + Jsh, e1, target)
                L = inv_scale * Lz / Ts
            Lc = np.zeros(N)
        else:  # backward_euler
            Ad, Bd = backward_euler(Ac, Bu, Ts)
            if wo is not None:
                L = bandwidth_observer_gains(wo, N)
                K = Ts * (Ad @ L)
                Lc = K / (1.0 + K[0])
            else:
                Adz = np.linalg.inv(np.eye(N) - Jsh)
                Lz = observer_gain(Adz, e1 @ Adz, target)
                Lc = inv_scale * Lz
                K = Lc / (1.0 - Lc[0])
                L = ((np.eye(N) - Ts * Ac) @ K) / Ts

        self._n, self._m, self._N, self._ch = n, m, N, ch
        self._Ts, self._method = Ts, method
        self._bandwidth = wo
        self._target = np.array(target)
        self._b0 = b0v
        self._Ac = Ac
        self._C = C[0].copy()
        self._Ad = Ad
        self._Bd_unit = Bd[:, 0].copy()
        self._L = np.asarray(L, dtype=float)
        self._Lc = np.asarray(Lc, dtype=float)
        self._fe = method == "forward_euler"
        if self._fe:
            F = Ad - Ts * np.outer(self._L, self._C)
            self._F = F
            self._stepT = np.ascontiguousarray(F.T)
            self._TsL = Ts * self._L
        else:
            self._F = (np.eye(N) - np.outer(self._Lc, self._C)) @ Ad
            self._stepT = np.ascontiguousarray(Ad.T)
            self._TsL = np.zeros(N)
        self._Bd = np.ascontiguousarray(b0v[:, None] * self._Bd_unit[None, :])

        # preallocated per-step buffers (never rebound, only written in place)
        self._xhat = np.zeros((ch, N))
        self._xpred = np.zeros((ch, N))
        self._tmp = np.zeros((ch, N))
        self._ybuf = np.zeros(ch)
        self._ubuf = np.zeros(ch)
        self._innov = np.zeros(ch)
        self._ycol = self._ybuf.reshape(ch, 1)
        self._ucol = self._ubuf.reshape(ch, 1)
        self._innov_col = self._innov.reshape(ch, 1)
        self._xpred0 = self._xpred[:, 0]
        self._xhat_ro = self._xhat.view()
        self._xhat_ro.flags.writeable = False
        self._xpred_ro = self._xpred.view()
        self._xpred_ro.flags.writeable = False

        # one channel: the per-sample arithmetic in plain floats (numpy's per-call overhead
        # dominates 3-vectors); the lists are the state, the arrays mirror them on request
        self._scalar = self._float_path and ch == 1
        if self._scalar:
            self._rows = tuple(tuple(float(a) for a in row) for row in self._stepT.T)
            self._lc_f = tuple(float(v) for v in self._Lc)
            self._bd_f = tuple(float(v) for v in self._Bd[0])
            self._tsl_f = tuple(float(v) for v in self._TsL)
            self._xh = [0.0] * N
            self._xp = [0.0] * N
            self._y = 0.0
            self._u = 0.0

    # ------------------------------------------------------------------ step
    def update(self, y):
        """Measurement step: return :math:`\\hat x_{k|k}` (or :math:`\\hat x_k` for forward Euler).

        Parameters
        ----------
        y : float or array_like, shape (channels,)
            Measured output :math:`y_k`.

        Returns
        -------
        ndarray, shape (channels, N)
            Read-only *view* of the internal estimate, valid until the next
            call; copy it to keep it.
        """
        if self._scalar:
            self._xhat[0] = self.update_values(y)
            return self._xhat_ro
        self._ybuf[...] = y
        if self._fe:
            self._xhat[...] = self._xpred
        else:
            np.subtract(self._ybuf, self._xpred0, out=self._innov)
            np.multiply(self._innov_col, self._Lc, out=self._xhat)
            self._xhat += self._xpred
        return self._xhat_ro

    def update_values(self, y):
        """:meth:`update` of a one-channel observer in plain floats.

        The same equations as :meth:`update` (:math:`\\hat x_{k|k} = \\hat x_{k|k-1} +
        L_c (y_k - \\hat x_{1,k|k-1})`; forward Euler: :math:`\\hat x_k`), without numpy's
        per-call overhead: this is the per-sample path of :class:`ADRCController`.

        Parameters
        ----------
        y : float
            Measured output :math:`y_k`.

        Returns
        -------
        list of float, length N
            The estimate; the observer's own list, valid until the next call (do not modify).

        Raises
        ------
        ADRCParameterError
            If the observer has more than one channel.
        """
        if not self._scalar:
            raise ADRCParameterError(f"update_values needs a one-channel observer, this one has "
                                     f"{self._ch} channels; use update()")
        y = float(y)
        self._y = y
        xp = self._xp
        if self._fe:
            xh = xp[:]
        else:
            e = y - xp[0]
            xh = [p + g * e for p, g in zip(xp, self._lc_f)]
        self._xh = xh
        return xh

    def predict(self, u):
        """Time step with the applied input :math:`u_k`.

        ``zoh_current``/``backward_euler``: :math:`\\hat x_{k+1|k} = A_d\\hat x_{k|k} + B_d u_k`;
        ``forward_euler``: :math:`\\hat x_{k+1} = F\\hat x_k + T_s B u_k + T_s L y_k`
        with :math:`F = I + T_s(A_c - LC)` and the stored :math:`y_k`.

        Parameters
        ----------
        u : float or array_like, shape (channels,)

        Returns
        -------
        ndarray, shape (channels, N)
            Read-only view of the prediction :math:`\\hat x_{k+1|k}`.
        """
        if self._scalar:
            self._xpred[0] = self.predict_values(u)
            return self._xpred_ro
        self._ubuf[...] = u
        np.matmul(self._xhat, self._stepT, out=self._xpred)
        np.multiply(self._ucol, self._Bd, out=self._tmp)
        self._xpred += self._tmp
        if self._fe:
            np.multiply(self._ycol, self._TsL, out=self._tmp)
            self._xpred += self._tmp
        return self._xpred_ro

    def predict_values(self, u):
        """:meth:`predict` of a one-channel observer in plain floats.

        :math:`\\hat x_{k+1|k} = A_d \\hat x_{k|k} + B_d u_k` (forward Euler:
        :math:`F \\hat x_k + T_s B u_k + T_s L y_k`), row by row.

        Parameters
        ----------
        u : float
            Applied input :math:`u_k`.

        Returns
        -------
        list of float, length N
            The prediction; the observer's own list, valid until the next call.
        """
        if not self._scalar:
            raise ADRCParameterError(f"predict_values needs a one-channel observer, this one has "
                                     f"{self._ch} channels; use predict()")
        u = float(u)
        self._u = u
        xh = self._xh
        xp = [sum(map(_mul, row, xh)) + b * u for row, b in zip(self._rows, self._bd_f)]
        if self._fe:
            y = self._y
            xp = [p + g * y for p, g in zip(xp, self._tsl_f)]
        self._xp = xp
        return xp

    def reset(self):
        """Set every state, prediction and stored input/measurement to 0."""
        if self._scalar:
            self._xh = [0.0] * self._N
            self._xp = [0.0] * self._N
            self._y = self._u = 0.0
        self._xhat.fill(0.0)
        self._xpred.fill(0.0)
        self._ybuf.fill(0.0)
        self._ubuf.fill(0.0)
        self._innov.fill(0.0)

    def initialize(self, y):
        """Bumpless start: :math:`\\hat x = \\hat x_{pred} = [y, 0, \\dots, 0]`.

        A following ``update(y)`` with the same ``y`` then has zero innovation
        and returns exactly ``[y, 0, ..., 0]`` (zero disturbance estimate).

        Parameters
        ----------
        y : float or array_like, shape (channels,)
        """
        self.reset()
        self._ybuf[...] = y
        self._xhat[:, 0] = self._ybuf
        self._xpred[:, 0] = self._ybuf
        if self._scalar:
            self._y = float(self._ybuf[0])
            self._xh[0] = self._xp[0] = self._y

    # ------------------------------------------------------------ analysis
    def error_poles(self):
        """Eigenvalues of the discrete estimation-error dynamics actually implemented.

        ``zoh_current``/``backward_euler``: :math:`\\operatorname{eig}((I - L_c C) A_d)`;
        ``forward_euler``: :math:`\\operatorname{eig}(I + T_s (A_c - L C))`.

        Returns
        -------
        ndarray, shape (N,)
            Sorted with :func:`numpy.sort_complex`.
        """
        if self._fe:
            M = self._stepT.T
        else:
            M = (np.eye(self._N) - np.outer(self._Lc, self._C)) @ self._stepT.T
        ev = np.linalg.eigvals(M)
        if np.all(np.abs(ev.imag) == 0.0):
            return np.sort(ev.real)
        return np.sort_complex(ev)

    def error_matrix(self):
        """The estimation-error transition matrix (see :meth:`error_poles`)."""
        if self._fe:
            return self._stepT.T.copy()
        return (np.eye(self._N) - np.outer(self._Lc, self._C)) @ self._stepT.T

    # ---------------------------------------------------------- properties
    @property
    def order(self):
        """Plant order :math:`n`."""
        return self._n

    @property
    def n_ext(self):
        """Number of extended states :math:`m`."""
        return self._m

    @property
    def n_states(self):
        """Observer order :math:`N = n + m`."""
        return self._N

    @property
    def channels(self):
        """Number of vectorised observers."""
        return self._ch

    @property
    def method(self):
        """Discrete realisation name."""
        return self._method

    @property
    def Ts(self):
        """Sampling period in s."""
        return self._Ts

    @property
    def bandwidth(self):
        """Observer bandwidth :math:`\\omega_o` or ``None`` if poles were given."""
        return self._bandwidth

    @property
    def b0(self):
        """Model input gain per channel, shape (channels,)."""
        return self._b0.copy()

    @property
    def L(self):
        """Observer gain as it appears in the method's equation, shape (N,).

        ``zoh_current``: the current-form gain :math:`L_c`; Euler forms: the
        continuous-style gain :math:`L` of the difference equation.
        """
        return self._L.copy()

    @property
    def Lc(self):
        """Current-form corrector gain used by :meth:`update` (zeros for forward Euler)."""
        return self._Lc.copy()

    @property
    def Ad(self):
        """Discrete model state matrix used for prediction, shape (N, N).

        ZOH: :math:`e^{A_c T_s}`; forward Euler: :math:`I + T_s A_c`;
        backward Euler: :math:`(I - T_s A_c)^{-1}`.
        """
        return self._Ad.copy()

    @property
    def Bd(self):
        """Discrete input vectors per channel, shape (channels, N) (:math:`b_0` included)."""
        return self._Bd.copy()

    @property
    def C(self):
        """Output row :math:`C = e_1^T`, shape (N,)."""
        return self._C.copy()

    @property
    def x_hat(self):
        """Copy of the current estimate :math:`\\hat x_{k|k}`, shape (channels, N)."""
        if self._scalar:
            return np.array([self._xh])
        return self._xhat.copy()

    @property
    def x_pred(self):
        """Copy of the prediction :math:`\\hat x_{k+1|k}`, shape (channels, N)."""
        if self._scalar:
            return np.array([self._xp])
        return self._xpred.copy()

    @property
    def disturbance(self):
        """Disturbance estimate :math:`\\hat f = \\hat x_{n+1}`, shape (channels,)."""
        if self._scalar:
            return np.array([self._xh[self._n]])
        return self._xhat[:, self._n].copy()

    # ---------------------------------------------------------------- state
    def get_state(self):
        """Plain-Python (JSON-able) copy of all internal arrays.

        Returns
        -------
        dict
            ``{"method", "n_states", "channels", "x_hat", "x_pred", "y", "u"}``.
        """
        return {
            "method": self._method,
            "n_states": self._N,
            "channels": self._ch,
            "x_hat": [list(self._xh)] if self._scalar else self._xhat.tolist(),
            "x_pred": [list(self._xp)] if self._scalar else self._xpred.tolist(),
            "y": [self._y] if self._scalar else self._ybuf.tolist(),
            "u": [self._u] if self._scalar else self._ubuf.tolist(),
        }

    def set_state(self, state):
        """Restore a state produced by :meth:`get_state`.

        Raises
        ------
        ADRCParameterError
            If the dictionary does not match this observer's dimensions.
        """
        if not isinstance(state, dict):
            raise ADRCParameterError(f"state must be a dict from get_state(), got {type(state).__name__}")
        expected = {"method": self._method, "n_states": self._N, "channels": self._ch}
        for key, value in expected.items():
            if key in state and state[key] != value:
                raise ADRCParameterError(
                    f"state[{key!r}]={state[key]!r} does not match this observer ({value!r})")
        shapes = {"x_hat": (self._ch, self._N), "x_pred": (self._ch, self._N),
                  "y": (self._ch,), "u": (self._ch,)}
        new = {}
        for key, shape in shapes.items():
            if key not in state:
                raise ADRCParameterError(f"state is missing key {key!r}")
            arr = np.array(state[key], dtype=float)
            if arr.shape != shape:
                raise ADRCParameterError(f"state[{key!r}] must have shape {shape}, got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ADRCParameterError(f"state[{key!r}] must be finite")
            new[key] = arr
        self._xhat[...] = new["x_hat"]
        self._xpred[...] = new["x_pred"]
        self._ybuf[...] = new["y"]
        self._ubuf[...] = new["u"]
        if self._scalar:
            self._xh = new["x_hat"][0].tolist()
            self._xp = new["x_pred"][0].tolist()
            self._y = float(new["y"][0])
            self._u = float(new["u"][0])

    def __repr__(self):
        spec = (f"bandwidth={self._bandwidth!r}" if self._bandwidth is not None
                else f"poles={self._target.tolist()!r}")
        b0 = self._b0.tolist() if self._ch > 1 else self._b0[0]
        return (f"LinearESO(order={self._n}, n_ext={self._m}, b0={b0!r}, Ts={self._Ts!r}, "
                f"{spec}, method={self._method!r}, channels={self._ch})")


# ---------------------------------------------------------------------------
# continuous observer
# ---------------------------------------------------------------------------

class ContinuousLinearESO:
    """Continuous-time linear ESO for models that integrate it themselves.

    .. math::

        \\dot{\\hat x} = A_c \\hat x + B u + L (y - C \\hat x),\\qquad
        \\det(sI - A_c + L C) = (s + \\omega_o)^{N}\\ \\Rightarrow\\
        l_i = \\binom{N}{i}\\omega_o^{\\,i}.

    Parameters
    ----------
    order : int
        Plant order :math:`n \\ge 1`.
    n_ext : int, optional
        Extended states :math:`m \\ge 1`.
    b0 : float or array_like, shape (channels,)
        Input gain :math:`b_0` (nonzero).
    bandwidth : float, optional
        :math:`\\omega_o > 0` in rad/s.
    poles : sequence of N complex, optional
        Explicit continuous poles (negative real part) instead of ``bandwidth``.
    channels : int, optional
        Number of vectorised observers (default 1).
    """

    def __init__(self, *, order, n_ext=1, b0, bandwidth=None, poles=None, channels=1):
        n = _positive_int("order", order)
        m = _positive_int("n_ext", n_ext)
        ch = _positive_int("channels", channels)
        b0v = _vector("b0", b0, ch, nonzero=True)
        if (bandwidth is None) == (poles is None):
            raise ADRCParameterError("exactly one of bandwidth or poles must be given")
        N = n + m
        Ac, _, C = canonical_model(n, m, 1.0)
        if bandwidth is not None:
            self._bandwidth = _positive("bandwidth", bandwidth)
            L = bandwidth_observer_gains(self._bandwidth, N)
        else:
            self._bandwidth = None
            p = _check_poles("poles", poles, N, discrete=False)
            L = observer_gain(Ac, C, p)
        self._n, self._m, self._N, self._ch = n, m, N, ch
        self._Ac, self._C, self._L = Ac, C[0].copy(), L
        self._b0 = b0v
        self._b0_or_scalar = b0v if ch > 1 else float(b0v[0])

    def derivative(self, x_hat, y, u):
        """Observer right-hand side :math:`A_c\\hat x + B u + L (y - C\\hat x)`.

        Parameters
        ----------
        x_hat : array_like, shape (N,) or (channels, N)
        y, u : float or array_like, shape (channels,)

        Returns
        -------
        ndarray
            Same shape as ``x_hat``.
        """
        x = np.asarray(x_hat, dtype=float)
        dx = np.empty_like(x)
        dx[..., :-1] = x[..., 1:]
        dx[..., -1] = 0.0
        dx[..., self._n - 1] += self._b0_or_scalar * np.asarray(u, dtype=float)
        innov = np.asarray(y, dtype=float) - x[..., 0]
        dx += np.multiply.outer(innov, self._L)
        return dx

    def error_poles(self):
        """Eigenvalues of :math:`A_c - L C` (sorted)."""
        ev = np.linalg.eigvals(self._Ac - np.outer(self._L, self._C))
        return np.sort_complex(ev)

    @property
    def order(self):
        return self._n

    @property
    def n_ext(self):
        return self._m

    @property
    def n_states(self):
        return self._N

    @property
    def channels(self):
        return self._ch

    @property
    def bandwidth(self):
        return self._bandwidth

    @property
    def b0(self):
        return self._b0.copy()

    @property
    def L(self):
        """Continuous observer gain, shape (N,)."""
        return self._L.copy()

    @property
    def Ac(self):
        return self._Ac.copy()

    @property
    def B(self):
        """Input vectors per channel, shape (channels, N)."""
        B = np.zeros((self._ch, self._N))
        B[:, self._n - 1] = self._b0
        return B

    @property
    def C(self):
        return self._C.copy()

    def __repr__(self):
        b0 = self._b0.tolist() if self._ch > 1 else self._b0[0]
        return (f"ContinuousLinearESO(order={self._n}, n_ext={self._m}, b0={b0!r}, "
                f"bandwidth={self._bandwidth!r}, channels={self._ch})")
