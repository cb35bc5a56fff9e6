r"""Paper A's own simulation model of the AGV: its inner loops as its transfer functions.

Reference: paper A (``seeds/000_4a199b90bae084f0.txt``), eqs. 1-2 (kinematics), 23-26 (the
inner-loop plants, "expressed as the transfer functions") and 39 (b0 T = 1). The paper
simulates (Matlab Simulink) this model, not a vehicle: Fig. 12 runs on it. The physical
vehicle of :mod:`plants_fmu.models.agv` is beyond the paper.

State :math:`s = (X, Y, \theta, \omega, V)`:

.. math::

    \dot X = V\cos\theta,\quad \dot Y = V\sin\theta,\quad
    \ddot\theta = b_0\,u_\theta + f(t) + f_{ext},\quad \dot V = b_V\,u_V

with the disturbance

.. math:: f(t) = f_{step}\,\mathbb 1[t \ge t_{step}] + w_k,\qquad
          w_k \sim \mathcal N(0, \sigma_w^2)\ \text{held over communication step } k,

and the measured heading :math:`\theta_m = \theta + n_k`, :math:`n_k \sim \mathcal N(0,
\sigma_n^2)` drawn at each communication point after the start (the start-time measurement
is exact); both from one ``numpy.random.Generator(PCG64(noise_seed))``, a pair (w, n) per
step. f is held over each
communication step at its value at the step's start, so the angle and the speed are
integrated exactly (RK4 on a polynomial); X and Y by RK4 with ``ceil(h/dt_internal)``
substeps. ``f_total`` is :math:`f + f_{ext} + (b_0 - b_{0,ref})\,u_\theta` (the ADRC's x3).

The noise terms are zero by default; the Table 2 conditions (``scenarios/agv/eso_table2.toml``)
set them, found by fitting the VPPESO's three RMS values (see that file).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .agv import AgvDomainError, _finite_arg
from .integrators import integrate_rk4
from .parameters import check_real, check_substeps, parameter
from .parameters import parameter_table as _parameter_table
from .sensors import GaussianNoise

__all__ = ["PaperAgvParameters", "PaperAgvModel", "STATE_NAMES", "parameter_table"]

#: order of the state vector
STATE_NAMES = ("X", "Y", "theta", "omega", "V")

_FORMAT = "PaperAgvModel/1"


@dataclass(frozen=True)
class PaperAgvParameters:
    """Parameters of the paper's inner-loop model (each with unit, source and reason)."""

    b0: float = parameter(100.0, "rad/s^2/V", "paper",
                          "Steering input gain: the paper's b0 = 100 (b0 T = 1, T = 0.01 s, eq. 39), "
                          "the model the ADRC is designed on.")
    b_V: float = parameter(0.05, "m/s^2/V", "paper",
                           "Speed input gain of eq. 25, V(s) = u1(s)/(M s): 1/M with Table 1's M = "
                           "20 kg (the paper treats its speed command as the drive force u1).")
    f_step: float = parameter(0.0, "rad/s^2", "paper",
                              "Amplitude of the steering step disturbance (the paper's 'step signal "
                              "with amplitude 1' when set to 1).")
    t_step: float = parameter(0.0, "s", "chosen", "Time of the disturbance step.")
    f_noise_std: float = parameter(0.0, "rad/s^2", "chosen",
                                   "Std of a white steering disturbance held over each "
                                   "communication step (0: none).")
    theta_noise_std: float = parameter(0.0, "rad", "chosen",
                                       "Std of white noise on the measured heading theta_meas "
                                       "(0: none).")
    noise_seed: int = parameter(0, "-", "chosen", "Seed of the PCG64 generator of both noises.")
    b0_ref: float = parameter(100.0, "rad/s^2/V", "paper",
                              "b0 against which f_total = f + f_ext + (b0 - b0_ref) u_theta is formed.")

    def __post_init__(self) -> None:
        for name in ("b0", "b_V", "f_step", "t_step", "b0_ref"):
            check_real(self, name, owner="PaperAgvParameters")
        for name in ("f_noise_std", "theta_noise_std"):
            check_real(self, name, nonneg=True, owner="PaperAgvParameters")
        v = self.noise_seed
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) or v < 0:
            raise ValueError(f"PaperAgvParameters.noise_seed must be an integer >= 0, got {v!r}")
        object.__setattr__(self, "noise_seed", int(v))


def parameter_table(params=None) -> list[dict]:
    """Rows ``{name, value, unit, source, doc}`` of :class:`PaperAgvParameters`."""
    return _parameter_table(PaperAgvParameters() if params is None else params)


class PaperAgvModel:
    """The paper's model (module docstring); :meth:`step` is atomic (state kept if it raises).

    Parameters
    ----------
    params : PaperAgvParameters
    X0, Y0, theta0, omega0, V0 : float
        Initial state (m, m, rad, rad/s, m/s).
    dt_internal : float
        Largest RK4 substep for X and Y, s (> 0).
    t0 : float
        Initial time, s.
    """

    def __init__(self, *, params, X0=0.0, Y0=0.0, theta0=0.0, omega0=0.0, V0=0.0,
                 dt_internal=0.01, t0=0.0) -> None:
        if not isinstance(params, PaperAgvParameters):
            raise ValueError(f"params must be a PaperAgvParameters, got {type(params).__name__}")
        self._p = params
        self._s = np.array([_finite_arg(n, v) for n, v in
                            (("X0", X0), ("Y0", Y0), ("theta0", theta0), ("omega0", omega0), ("V0", V0))])
        self._dt = _finite_arg("dt_internal", dt_internal)
        if self._dt <= 0.0:
            raise ValueError(f"dt_internal must be > 0, got {dt_internal!r}")
        self._t = _finite_arg("t0", t0)
        self._noise = GaussianNoise(std=[params.f_noise_std, params.theta_noise_std], seed=params.noise_seed)
        self._w = float(self._noise.sample()[0])
        self._n = 0.0  # the start-time measurement is exact: tools that start inputs at 0 agree
        self._u = 0.0
        self._fext = 0.0

    def disturbance(self, t: float) -> float:
        """f(t) = f_step 1[t >= t_step] + w (the white part of the current step), rad/s^2."""
        p = self._p
        return (p.f_step if t >= p.t_step - 1e-12 else 0.0) + self._w

    def step(self, t, h, u_V, u_theta, f_ext=0.0) -> None:
        """Advance from ``t`` to ``t + h`` with the inputs and f(t) held; draws the next noises."""
        t, h = _finite_arg("t", t), _finite_arg("h", h)
        if h < 0.0:
            raise ValueError(f"h (step size) must be >= 0, got {h!r}")
        check_substeps("dt_internal", self._dt, h)
        uV, ut, fe = (_finite_arg(n, v) for n, v in (("u_V", u_V), ("u_theta", u_theta), ("f_ext", f_ext)))
        acc = self._p.b0 * ut + self.disturbance(t) + fe
        vdot = self._p.b_V * uV

        def rhs(_, x):
            return np.array([x[4] * math.cos(x[2]), x[4] * math.sin(x[2]), x[3], acc, vdot])

        s = integrate_rk4(rhs, t, self._s, h, self._dt)
        if not np.all(np.isfinite(s)):
            raise AgvDomainError(f"non-finite paper-model state {s.tolist()} at t = {t + h:.6g} s")
        self._s, self._u, self._fext, self._t = s, ut, fe, t + h
        self._w, self._n = (float(x) for x in self._noise.sample())

    @property
    def params(self) -> PaperAgvParameters:
        return self._p

    @property
    def time(self) -> float:
        return self._t

    @property
    def state(self) -> np.ndarray:
        """Copy of the state (order :data:`STATE_NAMES`)."""
        return self._s.copy()

    @property
    def theta_meas(self) -> float:
        """Measured heading theta + n, rad."""
        return float(self._s[2]) + self._n

    @property
    def f(self) -> float:
        """Disturbance f at the current time (without f_ext), rad/s^2."""
        return self.disturbance(self._t)

    @property
    def f_total(self) -> float:
        """f + f_ext + (b0 - b0_ref) u_theta with the last held inputs, rad/s^2."""
        p = self._p
        return self.f + self._fext + (p.b0 - p.b0_ref) * self._u

    def get_state(self) -> dict:
        """JSON-serialisable snapshot, the noise generator included."""
        return {"format": _FORMAT, "time": self._t, "state": self._s.tolist(), "u": self._u,
                "f_ext": self._fext, "w": self._w, "n": self._n, "noise": self._noise.get_state()}

    def set_state(self, state: dict) -> None:
        """Restore a snapshot of :meth:`get_state` (same parameters assumed)."""
        try:
            if state["format"] != _FORMAT:
                raise ValueError(f"paper-model state: format must be {_FORMAT!r}")
            vals = [_finite_arg(f"state[{k!r}]", state[k]) for k in ("time", "u", "f_ext", "w", "n")]
            s = np.array(state["state"], dtype=float)
            noise = state["noise"]
        except (KeyError, TypeError) as exc:
            raise ValueError(f"paper-model state: missing or malformed entry ({exc!r})") from None
        if s.shape != (5,) or not np.all(np.isfinite(s)):
            raise ValueError("paper-model state: wrong shape or non-finite values")
        self._noise.set_state(noise)
        self._t, self._u, self._fext, self._w, self._n = vals
        self._s = s
