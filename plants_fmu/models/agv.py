r"""Two-wheel differential-drive AGV of paper A, and the paper's steering test plant.

Reference: paper A (``seeds/000_4a199b90bae084f0.txt``), "discrete time active disturbance
rejection control ... based on a novel variable pole placement extended state observer
(VPPESO) ... for trajectory tracking of automated guided vehicle (AGV) driven by two
wheels". Symbols follow the paper where it has them.

:class:`AgvPlant` -- the vehicle
--------------------------------
State ``s = (X, Y, theta, V, omega, s_L, s_R)``: position (m), heading (rad, continuous,
never wrapped), forward speed V (m/s), yaw rate omega (rad/s) and the path length rolled
by each drive wheel (m; the road profile is a function of it).

Kinematics (paper eqs. 1-2): :math:`\dot X = V\cos\theta,\ \dot Y = V\sin\theta,\
\dot\theta = \omega`. Wheel ground speeds without slip: :math:`v_{R,L} = V \pm
\tfrac{b}{2}\omega` (b = track width), wheel angular speeds :math:`\omega_{R,L} = v_{R,L}/r`.

Motors (paper Table 1, "the dynamics of the motor is not considered": no inductance).
Each wheel is driven directly by a DC motor from its voltage :math:`u_i`:

.. math:: T_{m,i} = \frac{k_r}{k_R}\,(u_i - k_e\,\omega_i)

We read the paper's three "motor parameters" as ke = 1 V*s/rad (back-EMF constant),
kr = 0.1 N*m/A (torque constant; we take "kr" for the k_tau the extraction garbled) and
kR = 1 Ohm (armature resistance). With these values the force per volt at the wheel is
kr/(kR r) = 1 N/V and the back-EMF damping kr ke/(kR r^2) = 10 N*s/m per wheel. (An
ideal lossless motor has k_tau = ke in SI units; kr < ke means the motor loses 90 % of the
back-EMF power. We keep the paper's values: they are what fixes the plant gains.)

Wheel moment balance (paper eqs. 15-18): :math:`J\dot\omega_i = T_{m,i} - T_{Z,i}
- r F_{x,i}` with the load torque :math:`T_{Z,i} = r f_i + T_{load,i} + c_b\omega_i`
(friction force f_i of the wheel, fluctuating motor load torque, bearing drag) and
:math:`F_{x,i}` the force the wheel transmits to the body. Eliminating :math:`F_{x,i}`
with the rolling constraint gives the body dynamics (paper eqs. 19-24, with friction):

.. math::

    G_i &= \frac{T_{m,i} - T_{load,i} - c_b\,\omega_i}{r} - f_i \\
    M_{eff}\,\dot V &= G_L + G_R + F_{ext},
        \qquad M_{eff} = M + 2m + 2J/r^2 \\
    J_{z,eff}\,\dot\omega &= \tfrac{b}{2}(G_R - G_L) + J_{z,eff}\,f_{ext},
        \qquad J_{z,eff} = J_z + 2m(b/2)^2 + 2(J/r^2)(b/2)^2

M is the vehicle body without its two drive wheels (mass m each), Jz the body's yaw
inertia; the drive wheels add their mass at +-b/2 and their spin inertia through the
rolling constraint. ``F_ext`` (N) and ``f_ext`` (rad/s^2, a yaw *acceleration* so that
"a step disturbance of amplitude 1" in the paper's steering model :math:`\ddot\theta =
b_0 u + f` has the same meaning here) are inputs.

Voltages. The controllers produce a speed voltage :math:`u_V` and a steering voltage
:math:`u_\theta`; the motors get

.. math:: u_R = \operatorname{sat}(u_V + u_\theta),\quad u_L = \operatorname{sat}(u_V - u_\theta),
          \qquad |u_i| \le u_{supply} = 24\ \mathrm V .

Effective input gains (no friction, no saturation, linearised about rest):

.. math::

    \dot V &= b_V u_V - d_V V,\qquad b_V = \frac{2k_r}{k_R r M_{eff}} = 0.0870\ \mathrm{m/s^2/V},
        \quad d_V = \frac{2 k_r k_e}{k_R r^2 M_{eff}} = 0.870\ \mathrm{1/s} \\
    \ddot\theta &= b_\theta u_\theta - d_\theta\dot\theta,\qquad
        b_\theta = \frac{b\,k_r}{k_R r J_{z,eff}} = 0.352\ \mathrm{rad/s^2/V},
        \quad d_\theta = \frac{b^2 k_r k_e}{2 k_R r^2 J_{z,eff}} = 0.704\ \mathrm{1/s}

**b0 of the paper.** The paper's steering ADRC uses b0 = 100 (from b0*T = 1, T = 0.01 s).
For this vehicle the true steering gain from the steering voltage is b_theta = 0.352
rad/s^2/V, i.e. b0 = 100 is 284 times too large. b0 = 100 is not plausible for any
20 kg vehicle driven by these motors: it would need Jz_eff/b ~ 0.004 kg*m (a yaw inertia of
0.0016 kg*m^2 on a 0.4 m track). The paper's Table 1 does not contain Jz or the track, so
its b0 cannot have come from the vehicle: b0*T = 1 is a normalisation of the paper's own
model, on which its Fig. 12 runs (:mod:`plants_fmu.models.agv_paper`, scenario
``agv/tracking.toml``). This vehicle is beyond the paper: its tracking run
(``agv/tracking_vehicle.toml``) matches the ADRC's b0 to b_theta. The plant reports b_theta (output ``b_theta``)
and the ADRC total disturbance :math:`f_{total} = \ddot\theta - b_{0,ref}\,u_\theta`
(output ``f_total``, with ``b0_ref`` = 100) as well as the physical disturbance
:math:`f_\theta = \ddot\theta - b_\theta u_\theta` (output ``f_theta``).

Disturbances (uneven road, load change; seeded, deterministic)
--------------------------------------------------------------
* Rolling resistance of each wheel (casters lumped in):
  :math:`f_i = c_{rr,i}(s_i)\,N\,\tanh(v_i/v_s)`, :math:`N = (M + 2m + m_p(t))\,g/2`,
  with an uneven floor :math:`c_{rr,i}(s) = c_{rr,0}\,\ell(a_{road}, \rho_i(s))`,
  :math:`\rho_i(s) = \sqrt{2/n}\sum_{k=1}^{n}\sin(2\pi s/\lambda_{ik} + \varphi_{ik})` (unit
  RMS), wavelengths :math:`\lambda_{ik}` log-uniform in ``[road_lambda_min,
  road_lambda_max]`` and phases uniform, drawn independently for each wheel from
  ``numpy.random.Generator(PCG64(disturbance_seed))``.
* Load change: the payload :math:`m_p(t)` steps from 0 to ``payload_mass`` at
  ``payload_time`` (raises the wheel loads and so the rolling resistance; as in the paper,
  the load change acts through friction and load torque: the payload's inertia is
  neglected).
* Motor load torque (drive train, load handling), a passive drag:
  :math:`T_{load,i}(t) = T_{load,0}\,\ell(a_{load}, \sigma_i(t))\tanh(\omega_i r/v_s)` with
  :math:`\sigma_i(t) = \sqrt{2/n}\sum_k \sin(2\pi \nu_{ik} t + \psi_{ik})`, frequencies
  log-uniform in ``[load_freq_min, load_freq_max]`` (same generator).
* The level of both fluctuations is log-normal, :func:`lognormal_level`
  :math:`\ell(a, \sigma) = \exp(a\sigma - a^2/2)` (dimensionless): strictly positive and
  analytic, so the drag is passive, :math:`T_{load,i}\,\omega_i \ge 0` (it never delivers
  power to a wheel), and the right-hand side stays smooth. It replaces the earlier
  ``max(0, 1 + a sigma)``, whose kink where :math:`1 + a\sigma` crosses 0 (about 2 % of the
  time for the load with the defaults) cut the fixed-step RK4 error ratio of a halved step
  from 16 to 7-11 (tests/unit/test_plant_rk4_order.py). Mean 1 for a Gaussian sigma,
  relative RMS :math:`\sqrt{e^{a^2} - 1}` = 0.31 (road, a = 0.3) and 0.53 (load, a = 0.5),
  equal to :math:`1 + a\sigma` to first order.
* Bearing drag :math:`c_b\,\omega_i` and the inputs ``F_ext``, ``f_ext``.
* The rolled path length grows at :func:`rolled_speed` :math:`v_i\tanh(v_i/v_s)` (m/s),
  :math:`|v_i|` made smooth at a wheel's reversal (within :math:`0.28\,v_s` = 2.8 mm/s of it,
  and to 4e-10 m/s once :math:`|v_i| > 10 v_s`).

Every term is a smooth function of time and state (tanh-regularised Coulomb friction with
``v_s`` = 0.01 m/s; the voltage saturation acts on the inputs, which are held over a
step), evaluated inside the right-hand side; the random draws happen once, at
construction, so the model has no random state to save.

Numerics
--------
:meth:`AgvPlant.step` holds the inputs over the communication step and integrates with
:func:`~plants_fmu.models.integrators.integrate_rk4` (classical RK4, ``ceil(h/dt_internal)``
equal substeps). A non-finite state raises :class:`AgvDomainError`; the state is then left
unchanged. Both plants refuse a step that would need more than
:data:`~plants_fmu.models.parameters.MAX_SUBSTEPS` (1e6) internal substeps
(:class:`~plants_fmu.models.parameters.SubstepLimitError` naming ``dt_internal``, before any
work), so that a tiny ``dt_internal`` cannot keep one doStep running practically forever.

:class:`SteeringTestPlant` -- the paper's steering model
--------------------------------------------------------
:math:`\ddot\theta = b\,u + f(t) + f_{ext}` (paper eq. 26 with the total disturbance), with
:math:`f(t) = f_{step}` for :math:`t \ge t_{step}` (0 before): the plant of the paper's ESO
test (Figs. 4-8) and ADRC step responses (Figs. 9-11), where b = b0 = 100 is exact by
construction. The disturbance is held over each internal substep at its value at the
substep start (so a step at a communication point is exact); RK4 is exact for this
piecewise-constant acceleration. Outputs: theta, omega, the disturbance f and the total
disturbance relative to ``b0_ref``: :math:`f + f_{ext} + (b - b_{0,ref})u`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .integrators import integrate_rk4, rk4_step, substep_count
from .parameters import SubstepLimitError, check_real, check_substeps, parameter
from .parameters import parameter_table as _parameter_table

__all__ = [
    "AgvParameters",
    "AgvPlant",
    "AgvDomainError",
    "SteeringTestParameters",
    "SteeringTestPlant",
    "SubstepLimitError",
    "parameter_table",
    "STATE_NAMES",
]

#: Order of the AGV state vector.
STATE_NAMES = ("X", "Y", "theta", "V", "omega", "s_L", "s_R")

#: most sinusoids per wheel in the floor profile and the load fluctuation (each is summed
#: in every right-hand-side evaluation, and drawn at construction)
MAX_COMPONENTS = 1000

_STATE_FORMAT = "AgvPlant/1"
_TEST_FORMAT = "SteeringTestPlant/1"


class AgvDomainError(ArithmeticError):
    """The plant state became non-finite."""


_p = parameter  # a documented field: value, unit, source, reason


def _real(cls: str, obj, name: str, *, positive=False, nonneg=False) -> float:
    return check_real(obj, name, positive=positive, nonneg=nonneg, owner=cls)


def _int(cls: str, obj, name: str, *, minimum: int, maximum: int | None = None) -> int:
    v = getattr(obj, name)
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) or v < minimum:
        raise ValueError(f"{cls}.{name} must be an integer >= {minimum}, got {v!r}")
    if maximum is not None and v > maximum:
        raise ValueError(f"{cls}.{name} must be an integer <= {maximum}, got {v!r}")
    object.__setattr__(obj, name, int(v))
    return int(v)


@dataclass(frozen=True)
class AgvParameters:
    """Physical, disturbance and numerical parameters of the AGV.

    Every field carries ``metadata`` with ``unit``, ``source`` (``"paper"`` or
    ``"chosen"``) and ``doc`` (the reason for the value); :func:`parameter_table` renders
    them. The values were fixed before any controller was run. Construction validates
    every field and raises :class:`ValueError` naming it.
    """

    # --- paper, Table 1 --------------------------------------------------------------------
    ke: float = _p(1.0, "V*s/rad", "paper",
                   "Motor parameter ke (Table 1), read as the back-EMF constant.")
    kr: float = _p(0.1, "N*m/A", "paper",
                   "Motor parameter kr (Table 1), read as the torque constant k_tau; "
                   "force per volt at the wheel kr/(kR r) = 1 N/V.")
    kR: float = _p(1.0, "Ohm", "paper",
                   "Motor parameter kR (Table 1), read as the armature resistance R; no "
                   "inductance (the paper: motor dynamics not considered).")
    r: float = _p(0.1, "m", "paper", "Radius of the driving wheels (Table 1).")
    J: float = _p(0.005, "kg*m^2", "paper",
                  "Moment of inertia of a driving wheel (Table 1) = m r^2/2 of a 1 kg disc.")
    m: float = _p(1.0, "kg", "paper", "Mass of a driving wheel (Table 1).")
    M: float = _p(20.0, "kg", "paper",
                  "Vehicle mass (Table 1), taken as the body without its two drive wheels; "
                  "translating mass M + 2m = 22 kg.")

    # --- geometry (chosen) -----------------------------------------------------------------
    track: float = _p(0.40, "m", "chosen",
                      "Track width b between the drive wheels: a 0.5 m wide body with the "
                      "wheels inside it.")
    Jz: float = _p(1.017, "kg*m^2", "chosen",
                   "Yaw inertia of the body: uniform 20 kg slab of 0.6 m x 0.5 m, "
                   "M (0.6^2 + 0.5^2)/12 = 1.017 (battery low and central: a slab is a fair "
                   "estimate). With the wheels Jz_eff = 1.137 kg*m^2.")
    u_supply: float = _p(24.0, "V", "chosen",
                         "Motor voltage limit (24 V battery, usual for AGVs); no-load speed "
                         "at 24 V is r*24/ke = 2.4 m/s.")
    g: float = _p(9.81, "m/s^2", "chosen", "Gravitational acceleration.")

    # --- friction and disturbances (chosen) ------------------------------------------------
    c_rr: float = _p(0.015, "-", "chosen",
                     "Mean rolling-resistance coefficient of a polyurethane wheel on an "
                     "industrial concrete floor (0.01-0.02), casters lumped in: 1.6 N per "
                     "wheel unloaded.")
    road_amplitude: float = _p(0.3, "-", "chosen",
                               "Log-scale a of the log-normal level exp(a rho - a^2/2) of c_rr "
                               "along the floor (joints, patches, debris): uneven road; "
                               "relative RMS sqrt(e^(a^2) - 1) = 0.31.")
    road_lambda_min: float = _p(0.2, "m", "chosen",
                                "Shortest wavelength of the floor profile (about a wheel "
                                "circumference).")
    road_lambda_max: float = _p(2.0, "m", "chosen",
                                "Longest wavelength of the floor profile (floor slab scale).")
    road_components: int = _p(6, "-", "chosen", "Sinusoids per wheel in the floor profile.")
    load_torque: float = _p(0.05, "N*m", "chosen",
                            "Mean motor load torque (drive-train and load-handling drag), "
                            "0.5 N at the wheel.")
    load_amplitude: float = _p(0.5, "-", "chosen",
                               "Log-scale a of the log-normal level exp(a sigma - a^2/2) of the "
                               "motor load torque; relative RMS sqrt(e^(a^2) - 1) = 0.53, "
                               "positive (a passive drag) and smooth.")
    load_freq_min: float = _p(0.05, "Hz", "chosen", "Lowest frequency of the load fluctuation.")
    load_freq_max: float = _p(0.5, "Hz", "chosen", "Highest frequency of the load fluctuation.")
    load_components: int = _p(4, "-", "chosen", "Sinusoids per wheel in the load fluctuation.")
    payload_mass: float = _p(10.0, "kg", "chosen",
                             "Payload put on the AGV at payload_time (load change): half the "
                             "vehicle mass; acts through the wheel loads (friction).")
    payload_time: float = _p(40.0, "s", "chosen", "Time of the load change.")
    bearing_drag: float = _p(0.001, "N*m*s/rad", "chosen",
                             "Viscous drag c_b of a wheel bearing and motor (0.005 N*m at "
                             "0.5 m/s).")
    v_s: float = _p(0.01, "m/s", "chosen",
                    "Speed scale of the tanh-regularised Coulomb friction.")
    disturbance_seed: int = _p(0, "-", "chosen",
                               "Seed of the PCG64 generator drawing the floor profile and the "
                               "load fluctuation (once, at construction).")
    b0_ref: float = _p(100.0, "rad/s^2/V", "paper",
                       "b0 against which the output f_total = theta_ddot - b0_ref u_theta is "
                       "formed (the paper's b0 = 100 from b0 T = 1).")

    def __post_init__(self) -> None:
        c = "AgvParameters"
        for name in ("ke", "kr", "kR", "r", "J", "m", "M", "track", "Jz", "u_supply", "g",
                     "road_lambda_min", "road_lambda_max", "load_freq_min", "load_freq_max",
                     "v_s"):
            _real(c, self, name, positive=True)
        for name in ("c_rr", "road_amplitude", "load_torque", "load_amplitude",
                     "payload_mass", "bearing_drag"):
            _real(c, self, name, nonneg=True)
        _real(c, self, "payload_time")
        _real(c, self, "b0_ref")
        if self.b0_ref == 0.0:
            raise ValueError("AgvParameters.b0_ref must be nonzero")
        # every force evaluation sums the sinusoids: bounded, so that one step stays short
        _int(c, self, "road_components", minimum=1, maximum=MAX_COMPONENTS)
        _int(c, self, "load_components", minimum=1, maximum=MAX_COMPONENTS)
        _int(c, self, "disturbance_seed", minimum=0)
        if self.road_lambda_max < self.road_lambda_min:
            raise ValueError(
                f"AgvParameters.road_lambda_max ({self.road_lambda_max}) must be >= "
                f"road_lambda_min ({self.road_lambda_min})")
        if self.load_freq_max < self.load_freq_min:
            raise ValueError(
                f"AgvParameters.load_freq_max ({self.load_freq_max}) must be >= "
                f"load_freq_min ({self.load_freq_min})")

    # --- derived ---------------------------------------------------------------------------
    @property
    def mass_eff(self) -> float:
        """Translational inertia M + 2m + 2J/r^2, kg."""
        return self.M + 2.0 * self.m + 2.0 * self.J / self.r ** 2

    @property
    def Jz_eff(self) -> float:
        """Yaw inertia Jz + 2m(b/2)^2 + 2(J/r^2)(b/2)^2, kg*m^2."""
        h2 = (0.5 * self.track) ** 2
        return self.Jz + 2.0 * self.m * h2 + 2.0 * self.J / self.r ** 2 * h2

    @property
    def force_per_volt(self) -> float:
        """Wheel force per motor volt at standstill, kr/(kR r), N/V."""
        return self.kr / (self.kR * self.r)

    @property
    def emf_damping(self) -> float:
        """Back-EMF damping force per wheel speed, kr ke/(kR r^2), N*s/m."""
        return self.kr * self.ke / (self.kR * self.r ** 2)

    @property
    def b_speed(self) -> float:
        """Speed input gain 2 kr/(kR r M_eff), (m/s^2)/V (voltage u_V on both motors)."""
        return 2.0 * self.force_per_volt / self.mass_eff

    @property
    def b_theta(self) -> float:
        """Steering input gain b kr/(kR r Jz_eff), (rad/s^2)/V (u_R - u_L = 2 u_theta)."""
        return self.track * self.force_per_volt / self.Jz_eff


def parameter_table(params=None) -> list[dict]:
    """Rows ``{name, value, unit, source, doc}`` for every field of ``params``.

    ``params`` is an :class:`AgvParameters` (default) or a :class:`SteeringTestParameters`.
    """
    return _parameter_table(AgvParameters() if params is None else params)


def _sinusoids(rng, n, lo, hi):
    """``n`` log-uniform values in [lo, hi] and ``n`` uniform phases."""
    vals = np.exp(rng.uniform(math.log(lo), math.log(hi), size=n)) if hi > lo else np.full(n, lo)
    phases = rng.uniform(0.0, 2.0 * math.pi, size=n)
    return tuple(float(v) for v in vals), tuple(float(p) for p in phases)


def lognormal_level(a: float, sigma: float) -> float:
    r"""Smooth positive level :math:`\exp(a\sigma - a^2/2)` of a unit-RMS fluctuation sigma.

    Strictly positive and analytic in sigma (so a drag built on it stays passive and the
    right-hand side stays smooth), mean 1 for a Gaussian sigma, relative RMS
    :math:`\sqrt{e^{a^2} - 1}` (0.31 at a = 0.3, 0.53 at a = 0.5), and
    :math:`1 + a\sigma` to first order for small :math:`a\sigma`.
    """
    return math.exp(a * sigma - 0.5 * a * a)


def rolled_speed(v: float, v_s: float) -> float:
    r"""Rate of the rolled path length, :math:`v\tanh(v/v_s)` (m/s): :math:`|v|` made smooth.

    Differs from :math:`|v|` by less than :math:`0.28\,v_s` (at :math:`|v| \approx 0.8 v_s`)
    and by less than :math:`5\cdot10^{-8}\,v_s` once :math:`|v| > 10 v_s`.
    """
    return v * math.tanh(v / v_s)


def _finite_arg(name: str, v) -> float:
    if isinstance(v, (bool, np.bool_)):
        raise ValueError(f"{name} must be a real number, got {v!r}")
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {v!r}") from None
    if not math.isfinite(f):
        raise ValueError(f"{name} must be finite, got {v!r}")
    return f


class AgvPlant:
    """The differential-drive AGV (see the module docstring for the equations).

    Parameters
    ----------
    params : AgvParameters
    X0, Y0, theta0, V0, omega0 : float
        Initial pose (m, m, rad) and speeds (m/s, rad/s).
    dt_internal : float
        Largest RK4 substep, s (> 0).
    t0 : float
        Initial time, s.

    Notes
    -----
    :meth:`step` is atomic: if it raises, the state is left as it was.
    """

    def __init__(self, *, params: AgvParameters, X0=0.0, Y0=0.0, theta0=0.0, V0=0.0,
                 omega0=0.0, dt_internal=0.0025, t0=0.0) -> None:
        if not isinstance(params, AgvParameters):
            raise ValueError(f"params must be an AgvParameters, got {type(params).__name__}")
        self._p = p = params
        s = [_finite_arg(n, v) for n, v in
             (("X0", X0), ("Y0", Y0), ("theta0", theta0), ("V0", V0), ("omega0", omega0))]
        self._dt = _finite_arg("dt_internal", dt_internal)
        if self._dt <= 0.0:
            raise ValueError(f"dt_internal must be > 0, got {dt_internal!r}")
        self._t = _finite_arg("t0", t0)
        self._s = np.array(s + [0.0, 0.0])
        self._u = (0.0, 0.0)            # applied (u_L, u_R), V
        self._uin = (0.0, 0.0, 0.0, 0.0)  # held (u_V, u_theta, F_ext, f_ext)
        rng = np.random.Generator(np.random.PCG64(p.disturbance_seed))
        road, load = [], []
        for _ in range(2):  # left, right
            lam, ph = _sinusoids(rng, p.road_components, p.road_lambda_min, p.road_lambda_max)
            road.append((tuple(2.0 * math.pi / x for x in lam), ph))
        for _ in range(2):
            nu, ph = _sinusoids(rng, p.load_components, p.load_freq_min, p.load_freq_max)
            load.append((tuple(2.0 * math.pi * x for x in nu), ph))
        self._road = tuple(road)
        self._load = tuple(load)
        self._road_norm = math.sqrt(2.0 / p.road_components)
        self._load_norm = math.sqrt(2.0 / p.load_components)
        self._h = 0.5 * p.track
        self._meff = p.mass_eff
        self._jzeff = p.Jz_eff
        self._kv = p.kr / p.kR            # torque per volt
        self._kw = p.kr * p.ke / p.kR     # torque per rad/s

    # --- disturbance pieces ------------------------------------------------------------------
    def road_factor(self, wheel: int, s: float) -> float:
        """Unit-RMS floor profile rho_wheel(s) (wheel 0 = left, 1 = right)."""
        k, ph = self._road[wheel]
        return self._road_norm * sum(math.sin(a * s + b) for a, b in zip(k, ph))

    def load_factor(self, wheel: int, t: float) -> float:
        """Unit-RMS load fluctuation sigma_wheel(t)."""
        w, ph = self._load[wheel]
        return self._load_norm * sum(math.sin(a * t + b) for a, b in zip(w, ph))

    def load_torque_on(self, wheel: int, t: float, v: float) -> float:
        """Motor load torque T_load = T0 exp(a sigma(t) - a^2/2) tanh(v/v_s), N*m, at wheel speed v (m/s).

        Passive and smooth: ``T_load * v >= 0`` for every t (the level is positive), so the
        drag never delivers power, and it has no kink (see :func:`lognormal_level`).
        """
        p = self._p
        return p.load_torque * lognormal_level(p.load_amplitude, self.load_factor(wheel, t)) \
            * math.tanh(v / p.v_s)

    def _forces(self, t, s, uL, uR):
        """Net drive forces (G_L, G_R) of the wheels, N."""
        p = self._p
        V, om, sL, sR = float(s[3]), float(s[4]), float(s[5]), float(s[6])
        vL = V - self._h * om
        vR = V + self._h * om
        payload = p.payload_mass if t >= p.payload_time else 0.0
        N = (p.M + 2.0 * p.m + payload) * p.g * 0.5
        out = []
        for i, (u, v, sw) in enumerate(((uL, vL, sL), (uR, vR, sR))):
            w = v / p.r
            tm = self._kv * u - self._kw * w
            th = math.tanh(v / p.v_s)
            crr = p.c_rr * lognormal_level(p.road_amplitude, self.road_factor(i, sw))
            tload = self.load_torque_on(i, t, v)
            out.append((tm - tload - p.bearing_drag * w) / p.r - crr * N * th)
        return out[0], out[1]

    def _rhs(self, t, s, uL, uR, F_ext, f_ext):
        GL, GR = self._forces(t, s, uL, uR)
        th, V, om = float(s[2]), float(s[3]), float(s[4])
        h = self._h
        return np.array([
            V * math.cos(th),
            V * math.sin(th),
            om,
            (GL + GR + F_ext) / self._meff,
            h * (GR - GL) / self._jzeff + f_ext,
            rolled_speed(V - h * om, self._p.v_s),
            rolled_speed(V + h * om, self._p.v_s),
        ])

    def applied_voltages(self, u_V, u_theta):
        """``(u_L, u_R)`` = saturated ``u_V -+ u_theta``, V."""
        lim = self._p.u_supply
        uL = min(max(u_V - u_theta, -lim), lim)
        uR = min(max(u_V + u_theta, -lim), lim)
        return uL, uR

    def derivative(self, t, state, u_V=0.0, u_theta=0.0, F_ext=0.0, f_ext=0.0):
        """Right-hand side ``ds/dt`` for ``state`` (order :data:`STATE_NAMES`)."""
        s = np.array(state, dtype=float)
        if s.shape != (7,):
            raise ValueError(f"state must have 7 elements {STATE_NAMES}, got shape {s.shape}")
        uL, uR = self.applied_voltages(_finite_arg("u_V", u_V), _finite_arg("u_theta", u_theta))
        return self._rhs(float(t), s, uL, uR, _finite_arg("F_ext", F_ext), _finite_arg("f_ext", f_ext))

    # --- stepping ----------------------------------------------------------------------------
    def step(self, t, h, u_V, u_theta, F_ext=0.0, f_ext=0.0) -> None:
        """Advance from ``t`` to ``t + h`` with the inputs held (zero-order hold).

        Raises
        ------
        ValueError
            Non-finite arguments or a negative step.
        SubstepLimitError
            ``h`` needs more than 1e6 substeps of ``dt_internal`` (a ``ValueError``).
        AgvDomainError
            The state became non-finite (the state is left unchanged).
        """
        t = _finite_arg("t", t)
        h = _finite_arg("h", h)
        if h < 0.0:
            raise ValueError(f"h (step size) must be >= 0, got {h!r}")
        check_substeps("dt_internal", self._dt, h)
        uin = (_finite_arg("u_V", u_V), _finite_arg("u_theta", u_theta),
               _finite_arg("F_ext", F_ext), _finite_arg("f_ext", f_ext))
        uL, uR = self.applied_voltages(uin[0], uin[1])
        Fe, fe = uin[2], uin[3]
        try:
            s = integrate_rk4(lambda tt, x: self._rhs(tt, x, uL, uR, Fe, fe), t, self._s, h, self._dt)
        except (ValueError, OverflowError) as exc:  # math.sin(inf) etc. in a diverging state
            raise AgvDomainError(f"AGV state left the finite range during [{t:.6g}, {t + h:.6g}] s "
                                 f"({exc})") from None
        if not np.all(np.isfinite(s)):
            raise AgvDomainError(f"non-finite AGV state {s.tolist()} at t = {t + h:.6g} s")
        self._s, self._u, self._uin, self._t = s, (uL, uR), uin, t + h

    # --- outputs -------------------------------------------------------------------------------
    @property
    def params(self) -> AgvParameters:
        return self._p

    @property
    def time(self) -> float:
        return self._t

    @property
    def state(self) -> np.ndarray:
        """Copy of the state vector (order :data:`STATE_NAMES`)."""
        return self._s.copy()

    @property
    def applied(self) -> tuple:
        """Motor voltages ``(u_L, u_R)`` applied during the last step, V."""
        return self._u

    def accelerations(self) -> tuple:
        """``(V_dot, theta_ddot)`` at the current state with the last held inputs."""
        uL, uR = self._u
        d = self._rhs(self._t, self._s, uL, uR, self._uin[2], self._uin[3])
        return float(d[3]), float(d[4])

    def disturbances(self) -> dict:
        """Current steering disturbances (rad/s^2) and resisting forces (N).

        ``f_theta = theta_ddot - b_theta u_theta`` and ``f_total = theta_ddot - b0_ref
        u_theta``, with ``u_theta = (u_R - u_L)/2`` the applied steering voltage and the
        accelerations of :meth:`accelerations`.
        """
        p = self._p
        _, thdd = self.accelerations()
        uL, uR = self._u
        ut = 0.5 * (uR - uL)
        return {"f_theta": thdd - p.b_theta * ut, "f_total": thdd - p.b0_ref * ut}

    # --- state save/restore --------------------------------------------------------------------
    def get_state(self) -> dict:
        """JSON-serialisable snapshot (time, state, last inputs); the disturbance has no state."""
        return {"format": _STATE_FORMAT, "time": self._t, "state": self._s.tolist(),
                "applied": list(self._u), "inputs": list(self._uin)}

    def set_state(self, state: dict) -> None:
        """Restore a snapshot of :meth:`get_state` (same parameters assumed)."""
        try:
            if state["format"] != _STATE_FORMAT:
                raise ValueError(f"AGV state: format must be {_STATE_FORMAT!r}, got {state['format']!r}")
            t = _finite_arg("state['time']", state["time"])
            s = np.array(state["state"], dtype=float)
            u = tuple(_finite_arg("state['applied']", v) for v in state["applied"])
            uin = tuple(_finite_arg("state['inputs']", v) for v in state["inputs"])
        except (KeyError, TypeError) as exc:
            raise ValueError(f"AGV state: missing or malformed entry ({exc!r})") from None
        if s.shape != (7,) or not np.all(np.isfinite(s)) or len(u) != 2 or len(uin) != 4:
            raise ValueError("AGV state: wrong shapes or non-finite values")
        self._t, self._s, self._u, self._uin = t, s, u, uin

    def __repr__(self) -> str:
        return f"AgvPlant(t={self._t}, state={self._s.tolist()})"


# ---------------------------------------------------------------------------------------------
# the paper's steering model
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SteeringTestParameters:
    """Parameters of the paper's steering model theta_ddot = b u + f (eq. 26)."""

    b: float = _p(100.0, "rad/s^2/V", "paper",
                  "Input gain: the paper's b0 = 100 (b0 T = 1 with T = 0.01 s), exact here.")
    f_step: float = _p(1.0, "rad/s^2", "paper",
                       "Amplitude of the step disturbance (paper: 'a step signal with "
                       "amplitude 1').")
    t_step: float = _p(0.0, "s", "chosen", "Time of the disturbance step.")
    b0_ref: float = _p(100.0, "rad/s^2/V", "paper",
                       "b0 against which the output f_total = f + f_ext + (b - b0_ref) u is "
                       "formed.")

    def __post_init__(self) -> None:
        c = "SteeringTestParameters"
        _real(c, self, "b")
        _real(c, self, "f_step")
        _real(c, self, "t_step")
        _real(c, self, "b0_ref")
        if self.b == 0.0:
            raise ValueError("SteeringTestParameters.b must be nonzero")


class SteeringTestPlant:
    """Double integrator with disturbance, theta_ddot = b u + f(t) + f_ext (module docstring).

    Parameters
    ----------
    params : SteeringTestParameters
    theta0, omega0 : float
        Initial angle (rad) and rate (rad/s).
    dt_internal : float
        Largest internal substep (s, > 0); the disturbance is held over each substep.
    t0 : float
        Initial time, s.
    """

    def __init__(self, *, params: SteeringTestParameters, theta0=0.0, omega0=0.0,
                 dt_internal=0.01, t0=0.0) -> None:
        if not isinstance(params, SteeringTestParameters):
            raise ValueError(f"params must be a SteeringTestParameters, got {type(params).__name__}")
        self._p = params
        self._s = np.array([_finite_arg("theta0", theta0), _finite_arg("omega0", omega0)])
        self._dt = _finite_arg("dt_internal", dt_internal)
        if self._dt <= 0.0:
            raise ValueError(f"dt_internal must be > 0, got {dt_internal!r}")
        self._t = _finite_arg("t0", t0)
        self._u = 0.0
        self._fext = 0.0

    def disturbance(self, t: float) -> float:
        """f(t) = f_step for t >= t_step, else 0 (rad/s^2)."""
        p = self._p
        return p.f_step if t >= p.t_step - 1e-12 else 0.0

    def step(self, t, h, u, f_ext=0.0) -> None:
        """Advance from ``t`` to ``t + h`` with ``u`` and ``f_ext`` held.

        Raises :class:`SubstepLimitError` (a ``ValueError``) when ``h`` needs more than 1e6
        substeps of ``dt_internal``, and ``ValueError`` for non-finite arguments or a
        negative step; the state is then left unchanged.
        """
        t = _finite_arg("t", t)
        h = _finite_arg("h", h)
        if h < 0.0:
            raise ValueError(f"h (step size) must be >= 0, got {h!r}")
        check_substeps("dt_internal", self._dt, h)
        u = _finite_arg("u", u)
        fe = _finite_arg("f_ext", f_ext)
        n = substep_count(h, self._dt)
        s = self._s
        b = self._p.b
        for i in range(n):
            ti = t + i * h / n
            acc = b * u + self.disturbance(ti) + fe
            s = rk4_step(lambda tt, x, a=acc: np.array([x[1], a]), ti, s, h / n)
        if not np.all(np.isfinite(s)):
            raise AgvDomainError(f"non-finite steering state {s.tolist()} at t = {t + h:.6g} s")
        self._s, self._u, self._fext, self._t = s, u, fe, t + h

    @property
    def params(self) -> SteeringTestParameters:
        return self._p

    @property
    def time(self) -> float:
        return self._t

    @property
    def theta(self) -> float:
        return float(self._s[0])

    @property
    def omega(self) -> float:
        return float(self._s[1])

    @property
    def f(self) -> float:
        """Disturbance f at the current time (without f_ext), rad/s^2."""
        return self.disturbance(self._t)

    @property
    def f_total(self) -> float:
        """f + f_ext + (b - b0_ref) u with the last held inputs, rad/s^2."""
        p = self._p
        return self.f + self._fext + (p.b - p.b0_ref) * self._u

    def get_state(self) -> dict:
        return {"format": _TEST_FORMAT, "time": self._t, "state": self._s.tolist(),
                "u": self._u, "f_ext": self._fext}

    def set_state(self, state: dict) -> None:
        try:
            if state["format"] != _TEST_FORMAT:
                raise ValueError(f"steering state: format must be {_TEST_FORMAT!r}")
            t = _finite_arg("state['time']", state["time"])
            s = np.array(state["state"], dtype=float)
            u = _finite_arg("state['u']", state["u"])
            fe = _finite_arg("state['f_ext']", state["f_ext"])
        except (KeyError, TypeError) as exc:
            raise ValueError(f"steering state: missing or malformed entry ({exc!r})") from None
        if s.shape != (2,) or not np.all(np.isfinite(s)):
            raise ValueError("steering state: wrong shape or non-finite values")
        self._t, self._s, self._u, self._fext = t, s, u, fe
