r"""Planar two-link manipulator PM2R with gravity, geared DC motors, friction and encoders.

Reference: M. Przybyła, M. Kordasz, R. Madoński, P. Herman, P. Sauer, "Active Disturbance
Rejection Control of a 2DOF manipulator with significant modeling uncertainty", Bull. Pol.
Ac.: Tech. 60 (2012), section 3. Symbols follow the paper where it has them.

Configuration and kinematics
----------------------------
Joint axes horizontal, motion in the vertical plane, gravity along :math:`-y`. Joint
angles :math:`q = (q_1, q_2)` (rad): :math:`q_1` of link 1 from the downward vertical,
:math:`q_2` of link 2 relative to link 1. End effector (paper eq. 24)

.. math:: x = L_1 s_1 + L_2 s_{12},\qquad y = -L_1 c_1 - L_2 c_{12},

so :math:`q = (0, 0)` hangs straight down with the end effector at (0, -0.43) m, the
natural rest point of minimal potential energy.

Rigid-body dynamics
-------------------
Standard 2R dynamics (preferred over the garbled eq. 12 of the paper),

.. math::

    M(q)\ddot q + C(q,\dot q)\dot q + g(q) = \tau_d - \tau_f,

    M = \begin{bmatrix} p_1 + p_3 + 2p_2c_2 + J_{m1}/\eta_1^2 & p_1 + p_2 c_2 + J_{m2}/\eta_2\\
                        \cdot & p_1 + J_{m2}/\eta_2^2\end{bmatrix},\quad
    C\dot q = p_2 s_2\begin{bmatrix} -\dot q_2(2\dot q_1 + \dot q_2)\\ \dot q_1^2\end{bmatrix},\quad
    g = \begin{bmatrix} p_5 s_1 + p_4 s_{12}\\ p_4 s_{12}\end{bmatrix}

with the paper's parameters (Table 1) written for bodies of mass :math:`m_j`, centre of
mass at :math:`l_{cj}` from joint :math:`j` and inertia :math:`J_j` about it:

.. math::

    p_1 = m_2 l_{c2}^2 + J_2,\quad p_2 = m_2 L_1 l_{c2},\quad
    p_3 = J_1 + m_1 l_{c1}^2 + m_2 L_1^2,\quad p_4 = m_2 l_{c2}\,g,\quad
    p_5 = (m_1 l_{c1} + m_2 L_1)\,g .

This *is* the paper's Table 1 when its :math:`L_j` are read as the centre-of-mass distances
of uniform links (:math:`l_{cj} = L_j/2`, so :math:`2L_1` is the link length): then
:math:`p_2 = 2m_2L_1L_2`, :math:`p_3 = J_1 + m_1L_1^2 + 4m_2L_1^2`,
:math:`p_5 = (m_1L_1 + 2m_2L_1)g`, exactly as printed, and the velocity terms of eq. 12
(:math:`-p_2 s_2\dot q_2(2\dot q_1+\dot q_2)`, :math:`p_2 s_2\dot q_1^2`) match. The
paper's :math:`I_1 = J_{m1} + \eta_1^2(p_1+p_3)` is the motor-side diagonal inertia without
the coupling term; its :math:`I_2` (with :math:`p_2`) is a misprint for :math:`p_1`.
Body 1 is link 1 plus the elbow drive it carries; body 2 is link 2 plus the payload.

Motor rotors (reflected through ideal rigid gears, motor angle :math:`q_{mj} = q_j/\eta_j`):
rotor 1 sits on the base and adds :math:`J_{m1}/\eta_1^2` to :math:`M_{11}`; rotor 2 turns
inside the elbow drive at :math:`\dot q_1 + \dot q_2/\eta_2`: its rotation with link 1 is part
of the elbow drive's inertia ``J_elbow``, its spin adds :math:`J_{m2}/\eta_2` to
:math:`M_{12}` and :math:`J_{m2}/\eta_2^2` to :math:`M_{22}` (planetary gears: same sense).

Drive torque at joint :math:`j` (paper eq. 13, armature inductance neglected as in the
paper, gear efficiency in the friction terms):

.. math::

    \tau_{dj} = \frac{k_{Ij}}{R_j\eta_j}\Big(u_j - k_{\epsilon j}\frac{\dot q_j}{\eta_j}\Big),
    \qquad u_j = \operatorname{sat}_{\pm u_{max}}(u_{j,cmd}) \text{ held over the step}.

Friction at motor and joint, with a smooth Coulomb term the integrator can handle,

.. math::

    \tau_{fj} = \Big(\beta_{jj} + \frac{\beta_{mj}}{\eta_j^2}\Big)\dot q_j
               + \Big(F_{jj} + \frac{F_{mj}}{\eta_j}\Big)\tanh\frac{\dot q_j}{v_s}

(:math:`v_s` at the joint is :math:`v_s/\eta_j` at the motor shaft).

Encoder
-------
500 impulses/rev on each motor shaft, counted on every edge of the two quadrature channels
(x4, ``encoder_edges = 4``): :math:`\Delta = 2\pi/2000` rad at the motor, so the joint
resolution is :math:`\eta_j\Delta` = 8.73e-5 rad (joint 1) and 1.55e-4 rad (joint 2). The
count is :math:`n_j = \lfloor q_{mj}/\Delta + 1/2\rfloor` (edges at half counts, counter
zeroed at the start), the measured joint angle :math:`q_{j,meas} = \eta_j\Delta\,n_j`.

Parameter values (fixed before any controller was run)
------------------------------------------------------
Paper values: :math:`L_1, L_2, \eta_1, \eta_2`, :math:`u_{max}` = 12 V, 500 imp/rev, and the
E2 payload 0.2 kg. Everything else is chosen, every value with its reason in
:class:`ManipulatorParameters` (``parameter_table()``). In short: aluminium bars
(30 x 10 mm and 25 x 8 mm) for the links, a 0.25 kg elbow drive on link 1, and for each
joint a 12 V ironcore motor of 3600 rpm no-load speed (:math:`k_I = k_\epsilon` =
0.0318 N m/A) whose resistance makes the 12 V stall torque at the joint 1.5 x the peak joint
torque of the designed trajectory with the E2 payload (rigid-body inverse dynamics along
the exact inverse kinematics of the rectangle: 1.82 N m and 0.51 N m), i.e. 2.72 N m and
0.76 N m at the joints (0.076 and 0.038 N m at the motors).

**Controlled angle.** The paper's controllers act on the motor-shaft angles
:math:`q_{mj} = q_j/\eta_j` (section 3.2, eq. 14: :math:`x_{11} = q_{m1}`; eq. 21: the
encoder on the motor shaft). This plant reports the encoder angle at the joint,
:math:`q_{j,meas} = \eta_j\Delta n_j`; a scenario chooses what the controllers see:
``scenarios/manipulator/e?_*.toml`` connect :math:`q_{j,meas}` and the IK's joint
references as they are (the **joint** angles), ``e?_*_motor.toml`` scale the references,
their rates and :math:`q_{j,meas}` by :math:`1/\eta_j` in the connections (the **motor**
angles, :math:`\Delta n_j`: exactly the paper's encoder count). The claims run on the
joint angles; the report shows both.

**True input gain at the joint angle.** The gain a controller of the joint angle faces is
:math:`b_j = \partial\ddot q_j/\partial u_j = [M_{tot}^{-1}]_{jj}\,k_{Ij}/(R_j\eta_j)`
(other voltage held, other joint free; at the motor angle it is :math:`b_j/\eta_j`). At
:math:`q = (0, 0)` (:func:`input_gain`):

===========  =====================  =====================
             E1 (no payload)        E2 (0.2 kg)
===========  =====================  =====================
joint 1      b_1 = 6.85 (5.99)      b_1 = 6.56 (3.03)
joint 2      b_2 = 31.7 (27.7)      b_2 = 15.6 (7.21)
===========  =====================  =====================

in rad/s^2 per V (in brackets: the other joint locked, :math:`k_{Ij}/(R_j\eta_jM_{jj})`).
Along the rectangle (q_2 in [0.62, 2.37] rad) the free gains are b_1 = 6.8-7.5,
b_2 = 27.7-30.7 (E1) and b_1 = 4.9-6.2, b_2 = 7.2-13.1 (E2). They are well above the
paper's :math:`\hat b_1 = \hat b_2 = 2`, and no plausible drive brings :math:`b_2` near 2:
:math:`12\,\mathrm V\cdot b_j` is the largest acceleration the drive can give the joint from
rest, and it must exceed the gravitational angular acceleration of what the joint holds
(the joint-2 stall torque must exceed the 0.44 N m of link 2 and the E2 payload held
horizontally; without the payload :math:`M_{22}` is 2.3e-3 kg m^2 here, so
:math:`b_2 \ge 0.44/(12 \cdot 2.3\mathrm{e}{-3}) = 16` with joint 1 locked, even for a drive
sized with no margin). This mismatch is a fact of the plant, **not** the reason the ADRC
trails the PID in E1: re-runs show the ADRC's CPE barely depends on the true gain (4x and
8x the rotor inertia) and grows as :math:`\hat b` approaches the true :math:`b` (the paper's
gains, kp = 150, kd = 4 and :math:`\omega_o` near the loop bandwidth without feed-forward,
work *because* :math:`b \gg \hat b`): see ``benchmarks/manipulator_cause_study.py`` and the
sweep ``scenarios/sweeps/manipulator_b_hat.toml``. The values are kept as chosen (and were
fixed before any closed-loop run).

Numerics
--------
:meth:`ManipulatorPlant.step` integrates the state :math:`(q_1, q_2, \dot q_1, \dot q_2)` with
classical RK4 on ``n = ceil(h/dt_internal - 1e-12)`` equal substeps (default
``dt_internal`` = 0.55 ms: two substeps per 1.1 ms sample). The stiffest term is the
Coulomb slope :math:`(F_j + F_m/\eta)[M^{-1}]_{22}/v_s` of joint 2, 1.3e3 1/s in E1:
:math:`h\lambda = 0.72`, inside RK4's stability interval (2.78). Plain float arithmetic,
no numpy in the hot path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .integrators import substep_count
from .parameters import check_real, check_vector, parameter, parameter_table as _parameter_table

__all__ = [
    "ManipulatorParameters",
    "ManipulatorPlant",
    "PlantDomainError",
    "parameter_table",
    "dynamic_parameters",
    "mass_matrix",
    "input_gain",
    "forward_kinematics",
    "STATE_NAMES",
]

#: Order of the plant state vector used by :meth:`ManipulatorPlant.derivative`.
STATE_NAMES = ("q_1", "q_2", "qd_1", "qd_2")

_STATE_FORMAT = "ManipulatorPlant/1"


class PlantDomainError(ArithmeticError):
    """The plant state became non-finite (or an input was not a finite number)."""


_p = parameter  # a documented field: value, unit, source, reason


@dataclass(frozen=True)
class ManipulatorParameters:
    """Physical parameters of the PM2R plant.

    Per-joint values are 2-tuples (joint 1, joint 2). Every field carries ``metadata`` with
    ``unit``, ``source`` (``"paper"`` or ``"chosen"``) and ``doc`` (the reason for the
    value); :func:`parameter_table` renders them. Construction validates every field and
    raises :class:`ValueError` naming it. Derived: :attr:`p` (p1..p5), :attr:`body`
    (m1, lc1, J1, m2, lc2, J2), :attr:`drive_gain`, :attr:`stall_torque`,
    :attr:`no_load_speed`.
    """

    # --- geometry and masses -------------------------------------------------------------
    L1: float = _p(0.25, "m", "paper", "Length of link 1 (joint 1 to joint 2).")
    L2: float = _p(0.18, "m", "paper", "Length of link 2 (joint 2 to the end effector).")
    m_link1: float = _p(
        0.2025, "kg", "chosen",
        "Link 1: aluminium bar (2700 kg/m^3) 0.25 m x 30 mm x 10 mm between the axes, uniform: "
        "centre of mass at L1/2, inertia m L1^2/3 = 4.2e-3 kg*m^2 about joint 1. Bends by "
        "< 0.1 mm under the loads here, so rigid.")
    m_link2: float = _p(
        0.0972, "kg", "chosen",
        "Link 2: aluminium bar 0.18 m x 25 mm x 8 mm, uniform: centre of mass at L2/2, "
        "inertia m L2^2/3 = 1.05e-3 kg*m^2 about the elbow.")
    m_elbow: float = _p(
        0.25, "kg", "chosen",
        "Elbow drive carried by link 1 at r = L1: a 28 mm 12 V motor (~0.1 kg), its two-stage "
        "planetary gear (~0.1 kg), encoder and bracket (~0.05 kg).")
    J_elbow: float = _p(
        2.8e-5, "kg*m^2", "chosen",
        "Inertia of the elbow drive about its own axis (the elbow), rotating with link 1: "
        "a 0.25 kg cylinder of 15 mm radius, m r^2/2.")
    m_payload: float = _p(
        0.0, "kg", "paper",
        "Point mass at the end effector: 0 in E1, 0.2 kg in E2 (paper: m_add = 0.2 kg "
        "mounted at the end effector, no retuning).")
    g: float = _p(9.81, "m/s^2", "chosen", "Gravitational acceleration (joint axes horizontal).")

    # --- drives ----------------------------------------------------------------------------
    eta: tuple = _p(
        (1.0 / 36.0, 1.0 / 20.25), "-", "paper",
        "Planetary gear ratios eta_j = motor-to-joint speed ratio (paper: 1/36 and 1/20.25).")
    k_I: tuple = _p(
        (0.0318, 0.0318), "N*m/A", "chosen",
        "Motor torque constants: a 12 V ironcore motor with 3600 rpm (377 rad/s) no-load "
        "speed, k = 12 V / 377 rad/s. No-load joint speeds 10.5 and 18.6 rad/s, 4.5x and 8x "
        "the largest joint speeds of the designed trajectory (2.3 and 2.2 rad/s). "
        "k_I = 0 models unpowered (open-circuit) motors.")
    k_eps: tuple = _p(
        (0.0318, 0.0318), "V*s/rad", "chosen",
        "Back-EMF (speed) constants, equal to k_I in SI units for a DC motor.")
    R: tuple = _p(
        (5.05, 10.2), "Ohm", "chosen",
        "Armature resistances: R = 12 V k_I/(eta T_s) for 12 V stall torques at the joint "
        "T_s = (2.72, 0.76) N*m, 1.5x the peak joint torques of the designed trajectory with "
        "the E2 payload (1.82, 0.51 N*m; rigid-body inverse dynamics along the exact IK). "
        "Motor stall torques 0.076 and 0.038 N*m, stall currents 2.4 and 1.2 A: 30-35 mm and "
        "28 mm ironcore motors.")
    J_m: tuple = _p(
        (5.0e-6, 3.0e-6), "kg*m^2", "chosen",
        "Rotor + gear input stage + encoder disc inertia at the motor shaft (ironcore rotors "
        "of 30-35 mm and 28 mm motors, ~40 and ~25 g*cm^2, plus ~10 %): stall torque over "
        "inertia 1.5e4 and 1.25e4 rad/s^2. Reflected: 6.5e-3 and 1.23e-3 kg*m^2.")

    # --- friction --------------------------------------------------------------------------
    F_m: tuple = _p(
        (3.0e-3, 1.6e-3), "N*m", "chosen",
        "Motor-side Coulomb friction (brushes, bearings, first gear stages): about 4 % of "
        "the motor stall torque, a no-load current of 0.09 and 0.05 A. At the joint "
        "F_m/eta = 0.108 and 0.032 N*m.")
    beta_m: tuple = _p(
        (3.0e-6, 2.0e-6), "N*m*s/rad", "chosen",
        "Motor-side viscous friction (1.1 and 0.75 mN*m at the no-load speed). At the "
        "joint beta_m/eta^2 = 3.9e-3 and 8.2e-4 N*m*s/rad.")
    F_j: tuple = _p(
        (0.05, 0.02), "N*m", "chosen",
        "Joint-side Coulomb friction: output bearing, last gear stage, cable drag.")
    beta_j: tuple = _p(
        (0.01, 0.004), "N*m*s/rad", "chosen",
        "Joint-side viscous friction (bearing grease, gear output stage).")
    v_s: float = _p(
        0.02, "rad/s", "chosen",
        "Velocity scale of the smooth Coulomb model tanh(qd/v_s) at the joint (1.1 deg/s; "
        "0.72 and 0.41 rad/s at the motors): below the speeds of the task, large enough for "
        "RK4 at 0.55 ms (h*lambda < 1).")

    # --- electrical limits and sensors -----------------------------------------------------
    u_max: float = _p(12.0, "V", "paper", "Voltage saturation |U| <= 12 V of each motor.")
    encoder_ppr: int = _p(500, "-", "paper", "Encoder impulses per motor revolution.")
    encoder_edges: int = _p(
        4, "-", "chosen",
        "Counted edges per impulse: 4 (both edges of both quadrature channels), so 2000 "
        "counts per motor revolution; 1 counts impulses only.")

    def __post_init__(self) -> None:
        def real(name: str, *, positive: bool = False, nonneg: bool = False) -> float:
            return check_real(self, name, positive=positive, nonneg=nonneg)

        def vec2(name: str, *, positive: bool = False, nonneg: bool = False) -> tuple:
            return check_vector(self, name, 2, positive=positive, nonneg=nonneg)

        def count(name: str) -> int:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"ManipulatorParameters.{name} must be an integer >= 1, got {v!r}")
            return v

        for name in ("L1", "L2", "g", "v_s", "u_max"):
            real(name, positive=True)
        for name in ("m_link1", "m_link2", "m_elbow", "J_elbow", "m_payload"):
            real(name, nonneg=True)
        for name in ("eta", "R", "J_m"):
            vec2(name, positive=True)
        for name in ("k_I", "k_eps", "F_m", "beta_m", "F_j", "beta_j"):
            vec2(name, nonneg=True)
        count("encoder_ppr")
        count("encoder_edges")
        if self.m_link2 + self.m_payload <= 0.0:
            raise ValueError("ManipulatorParameters: link 2 needs a mass (m_link2 + m_payload > 0)")

    # --- derived quantities ------------------------------------------------------------------
    @property
    def body(self) -> dict:
        """Equivalent bodies: ``m1, lc1, J1`` (link 1 + elbow drive), ``m2, lc2, J2``
        (link 2 + payload); ``J`` about each body's own centre of mass."""
        L1, L2 = self.L1, self.L2
        m1 = self.m_link1 + self.m_elbow
        s1 = self.m_link1 * 0.5 * L1 + self.m_elbow * L1
        I1 = self.m_link1 * L1 * L1 / 3.0 + self.m_elbow * L1 * L1 + self.J_elbow
        m2 = self.m_link2 + self.m_payload
        s2 = self.m_link2 * 0.5 * L2 + self.m_payload * L2
        I2 = self.m_link2 * L2 * L2 / 3.0 + self.m_payload * L2 * L2
        lc1 = s1 / m1 if m1 > 0.0 else 0.0
        lc2 = s2 / m2
        return {"m1": m1, "lc1": lc1, "J1": I1 - m1 * lc1 * lc1,
                "m2": m2, "lc2": lc2, "J2": I2 - m2 * lc2 * lc2}

    @property
    def p(self) -> tuple:
        """The paper's dynamic parameters (p1, p2, p3, p4, p5) (kg m^2 x3, N m x2)."""
        return dynamic_parameters(self)

    @property
    def drive_gain(self) -> tuple:
        """Joint torque per volt k_I/(R eta), N m/V."""
        return tuple(k / (r * e) for k, r, e in zip(self.k_I, self.R, self.eta))

    @property
    def stall_torque(self) -> tuple:
        """Joint torque at u_max and rest, N m."""
        return tuple(self.u_max * g for g in self.drive_gain)

    @property
    def no_load_speed(self) -> tuple:
        """Joint speed at u_max without load or friction, u_max eta/k_eps, rad/s."""
        return tuple(self.u_max * e / k if k > 0.0 else math.inf for e, k in zip(self.eta, self.k_eps))

    @property
    def encoder_resolution(self) -> tuple:
        """Joint angle per encoder count, eta 2 pi/(ppr edges), rad."""
        d = 2.0 * math.pi / (self.encoder_ppr * self.encoder_edges)
        return (self.eta[0] * d, self.eta[1] * d)


def dynamic_parameters(params: ManipulatorParameters) -> tuple:
    """(p1, p2, p3, p4, p5) of the paper's Table 1 for ``params`` (see module docstring)."""
    b = params.body
    L1, g = params.L1, params.g
    m1, lc1, J1, m2, lc2, J2 = b["m1"], b["lc1"], b["J1"], b["m2"], b["lc2"], b["J2"]
    return (m2 * lc2 * lc2 + J2, m2 * L1 * lc2, J1 + m1 * lc1 * lc1 + m2 * L1 * L1,
            m2 * lc2 * g, (m1 * lc1 + m2 * L1) * g)


def mass_matrix(params: ManipulatorParameters, q2: float) -> tuple:
    """``(m11, m12, m22)`` of the total (links + reflected rotors) inertia matrix."""
    p1, p2, p3, _, _ = params.p
    (e1, e2), (jm1, jm2) = params.eta, params.J_m
    c2 = math.cos(q2)
    return (p1 + p3 + 2.0 * p2 * c2 + jm1 / (e1 * e1), p1 + p2 * c2 + jm2 / e2, p1 + jm2 / (e2 * e2))


def input_gain(params: ManipulatorParameters, q2: float = 0.0, *, locked: bool = False) -> tuple:
    r"""True input gain :math:`b_j = \partial\ddot q_j/\partial u_j` at elbow angle ``q2``.

    ``locked=False``: :math:`[M^{-1}]_{jj}\,k_{Ij}/(R_j\eta_j)` (the other joint free, its
    voltage held); ``locked=True``: :math:`k_{Ij}/(R_j\eta_j M_{jj})` (the other joint
    held still). rad/s^2 per V at the joint.
    """
    m11, m12, m22 = mass_matrix(params, q2)
    g1, g2 = params.drive_gain
    if locked:
        return (g1 / m11, g2 / m22)
    det = m11 * m22 - m12 * m12
    return (m22 / det * g1, m11 / det * g2)


def forward_kinematics(params: ManipulatorParameters, q1: float, q2: float) -> tuple:
    """End-effector position (x, y) in m (paper eq. 24)."""
    q12 = q1 + q2
    return (params.L1 * math.sin(q1) + params.L2 * math.sin(q12),
            -params.L1 * math.cos(q1) - params.L2 * math.cos(q12))


def parameter_table(params: ManipulatorParameters | None = None) -> list[dict]:
    """Rows ``{name, value, unit, source, doc}`` for every field of ``params``.

    Vector values are lists. Used for documentation and by the FMU slave for variable
    descriptions.
    """
    return _parameter_table(ManipulatorParameters() if params is None else params)


def _finite(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise PlantDomainError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v):
        raise PlantDomainError(f"{name} must be finite, got {v!r}")
    return v



def _accelerations(*, m11c, m12c, m22, p2, p4, p5, g1, g2, d1, d2, f1, f2, ivs):
    """The joint accelerations ``acc(q1, q2, qd1, qd2, u1, u2) -> (qdd1, qdd2)`` as a closure
    over the precomputed constants (plain floats: the hot path of the plant)."""
    sin, cos, tanh = math.sin, math.cos, math.tanh

    def acc(q1, q2, w1, w2, u1, u2):
        c2 = cos(q2)
        h = p2 * sin(q2)
        gr2 = p4 * sin(q1 + q2)
        m11 = m11c + 2.0 * p2 * c2
        m12 = m12c + p2 * c2
        r1 = g1 * u1 - d1 * w1 - f1 * tanh(w1 * ivs) + h * w2 * (w2 + 2.0 * w1) - p5 * sin(q1) - gr2
        r2 = g2 * u2 - d2 * w2 - f2 * tanh(w2 * ivs) - h * w1 * w1 - gr2
        idet = 1.0 / (m11 * m22 - m12 * m12)
        return (m22 * r1 - m12 * r2) * idet, (m11 * r2 - m12 * r1) * idet

    return acc


class ManipulatorPlant:
    """The PM2R plant: state, RK4 step under a held voltage, encoder measurement.

    Parameters
    ----------
    params : ManipulatorParameters
    q0, qd0 : (float, float)
        Initial joint angles (rad) and velocities (rad/s); default rest at (0, 0).
    dt_internal : float
        Largest RK4 substep in s (default 0.55 ms).
    t0 : float
        Initial time.
    """

    def __init__(self, *, params: ManipulatorParameters | None = None, q0=(0.0, 0.0),
                 qd0=(0.0, 0.0), dt_internal: float = 0.00055, t0: float = 0.0) -> None:
        self._p = ManipulatorParameters() if params is None else params
        if not isinstance(self._p, ManipulatorParameters):
            raise ValueError(f"params must be ManipulatorParameters, got {type(params).__name__}")
        try:
            dt = float(dt_internal)
        except (TypeError, ValueError):
            raise ValueError(f"dt_internal must be a real number, got {dt_internal!r}") from None
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt_internal must be a positive finite number, got {dt_internal!r}")
        self._dt = dt
        s = []
        for name, vec in (("q0", q0), ("qd0", qd0)):
            try:
                vals = [float(v) for v in vec]
            except (TypeError, ValueError):
                raise ValueError(f"{name} must be 2 real numbers, got {vec!r}") from None
            if len(vals) != 2 or not all(math.isfinite(v) for v in vals):
                raise ValueError(f"{name} must be 2 finite real numbers, got {vec!r}")
            s += vals
        self._s = (s[0], s[1], s[2], s[3])
        self._t = float(t0)
        self._u = (0.0, 0.0)
        self._h_last = None
        self._hq_last = 0.0
        self._n_last = 0
        self._precompute()

    def _precompute(self) -> None:
        P = self._p
        p1, p2, p3, p4, p5 = P.p
        (e1, e2), (jm1, jm2) = P.eta, P.J_m
        g1, g2 = P.drive_gain
        # viscous: electrical (back-EMF through R) + motor (reflected) + joint
        d1 = g1 * P.k_eps[0] / e1 + P.beta_m[0] / (e1 * e1) + P.beta_j[0]
        d2 = g2 * P.k_eps[1] / e2 + P.beta_m[1] / (e2 * e2) + P.beta_j[1]
        self._acc = _accelerations(
            m11c=p1 + p3 + jm1 / (e1 * e1), m12c=p1 + jm2 / e2, m22=p1 + jm2 / (e2 * e2),
            p2=p2, p4=p4, p5=p5, g1=g1, g2=g2, d1=d1, d2=d2,
            f1=P.F_j[0] + P.F_m[0] / e1, f2=P.F_j[1] + P.F_m[1] / e2, ivs=1.0 / P.v_s)
        self._p2, self._p4, self._p5 = p2, p4, p5
        self._umax = P.u_max
        self._L = (P.L1, P.L2)
        d = 2.0 * math.pi / (P.encoder_ppr * P.encoder_edges)
        self._enc = (d * e1, d * e2)

    # --- model ---------------------------------------------------------------------------------
    @property
    def params(self) -> ManipulatorParameters:
        return self._p

    def derivative(self, s, u1: float, u2: float) -> tuple:
        """Right-hand side for state ``s = (q1, q2, qd1, qd2)`` and applied voltages."""
        q1, q2, w1, w2 = s
        a1, a2 = self._acc(q1, q2, w1, w2, u1, u2)
        return (w1, w2, a1, a2)

    def energy(self, s=None) -> float:
        """Mechanical energy: kinetic (links + rotors) + potential (zero at q = (0, 0)), J."""
        q1, q2, w1, w2 = self._s if s is None else s
        m11, m12, m22 = mass_matrix(self._p, q2)
        return (0.5 * (m11 * w1 * w1 + 2.0 * m12 * w1 * w2 + m22 * w2 * w2)
                + self._p5 * (1.0 - math.cos(q1)) + self._p4 * (1.0 - math.cos(q1 + q2)))

    def saturate(self, u1: float, u2: float) -> tuple:
        """Voltages clipped to +-u_max."""
        m = self._umax
        return (m if u1 > m else (-m if u1 < -m else u1), m if u2 > m else (-m if u2 < -m else u2))

    def step(self, t: float, h: float, u) -> tuple:
        """Advance from ``t`` by ``h`` with the voltages ``u = (u1, u2)`` (saturated, held).

        ``h`` is taken in whole nanoseconds, so that hosts that compute their step sizes
        differently (a constant, or a difference of integer-nanosecond times) give
        bit-identical results.

        Raises
        ------
        PlantDomainError
            Non-finite input or state.
        """
        u1, u2 = u[0], u[1]
        try:
            ok = (u1 - u1 == 0.0) and (u2 - u2 == 0.0)  # finite reals (fast path)
        except TypeError:
            ok = False
        if not ok:
            u1, u2 = _finite("u[1]", u1), _finite("u[2]", u2)
        m = self._umax
        u1 = m if u1 > m else (-m if u1 < -m else float(u1))
        u2 = m if u2 > m else (-m if u2 < -m else float(u2))
        self._u = (u1, u2)
        if h != self._h_last:  # the step in whole nanoseconds and its substep count (cached)
            hq = round(h * 1e9) / 1e9 if h - h == 0.0 else h
            self._n_last = substep_count(hq, self._dt)
            self._h_last, self._hq_last = h, hq
        h = self._hq_last
        n = self._n_last
        if n:
            self._s = self._rk4(t, h / n, n, u1, u2)
        self._t = t + h
        return self._s

    def _rk4(self, t0: float, dt: float, n: int, u1: float, u2: float) -> tuple:
        acc = self._acc
        hh = 0.5 * dt
        d6 = dt / 6.0
        q1, q2, w1, w2 = self._s
        for _ in range(n):
            a1, a2 = acc(q1, q2, w1, w2, u1, u2)
            bw1, bw2 = w1 + hh * a1, w2 + hh * a2
            b1, b2 = acc(q1 + hh * w1, q2 + hh * w2, bw1, bw2, u1, u2)
            cw1, cw2 = w1 + hh * b1, w2 + hh * b2
            c1, c2 = acc(q1 + hh * bw1, q2 + hh * bw2, cw1, cw2, u1, u2)
            ew1, ew2 = w1 + dt * c1, w2 + dt * c2
            e1, e2 = acc(q1 + dt * cw1, q2 + dt * cw2, ew1, ew2, u1, u2)
            q1 += d6 * (w1 + 2.0 * (bw1 + cw1) + ew1)
            q2 += d6 * (w2 + 2.0 * (bw2 + cw2) + ew2)
            w1 += d6 * (a1 + 2.0 * (b1 + c1) + e1)
            w2 += d6 * (a2 + 2.0 * (b2 + c2) + e2)
        chk = q1 + q2 + w1 + w2
        if chk - chk != 0.0:
            raise PlantDomainError(
                f"non-finite plant state (q = [{q1}, {q2}], qd = [{w1}, {w2}]) at t = "
                f"{t0 + n * dt:.6g} s")
        return (q1, q2, w1, w2)

    # --- outputs ---------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self._t

    @property
    def state(self) -> tuple:
        """(q1, q2, qd1, qd2)."""
        return self._s

    @property
    def q(self) -> tuple:
        """True joint angles, rad."""
        return self._s[0], self._s[1]

    @property
    def qd(self) -> tuple:
        """True joint velocities, rad/s."""
        return self._s[2], self._s[3]

    @property
    def u_applied(self) -> tuple:
        """Voltages applied over the last step (after saturation), V."""
        return self._u

    def tip(self) -> tuple:
        """End-effector position (x, y), m."""
        q1, q2 = self._s[0], self._s[1]
        L1, L2 = self._L
        q12 = q1 + q2
        return (L1 * math.sin(q1) + L2 * math.sin(q12), -L1 * math.cos(q1) - L2 * math.cos(q12))

    def outputs(self) -> tuple:
        """Everything the FMU publishes after a step, as plain floats:
        ``(q_meas1, q_meas2, q1, q2, qd1, qd2, u1, u2, x, y)``."""
        q1, q2, w1, w2 = self._s
        r1, r2 = self._enc
        L1, L2 = self._L
        q12 = q1 + q2
        return (r1 * math.floor(q1 / r1 + 0.5), r2 * math.floor(q2 / r2 + 0.5), q1, q2, w1, w2,
                self._u[0], self._u[1], L1 * math.sin(q1) + L2 * math.sin(q12),
                -L1 * math.cos(q1) - L2 * math.cos(q12))

    def measure(self) -> tuple:
        """Encoder-quantised joint angles (rad): eta Delta floor(q/(eta Delta) + 1/2)."""
        r1, r2 = self._enc
        return (r1 * math.floor(self._s[0] / r1 + 0.5), r2 * math.floor(self._s[1] / r2 + 0.5))

    # --- state save/restore -----------------------------------------------------------------------
    def get_state(self) -> dict:
        """JSON-serialisable snapshot: time, state, last applied voltage."""
        return {"format": _STATE_FORMAT, "time": self._t, "state": list(self._s), "u": list(self._u)}

    def set_state(self, state: dict) -> None:
        """Restore a snapshot from :meth:`get_state` (same parameters assumed)."""
        try:
            if state["format"] != _STATE_FORMAT:
                raise ValueError(f"plant state: format must be {_STATE_FORMAT!r}, got {state['format']!r}")
            t = _finite("state['time']", state["time"])
            s = tuple(_finite("state['state']", v) for v in state["state"])
            u = tuple(_finite("state['u']", v) for v in state["u"])
        except (KeyError, TypeError) as exc:
            raise ValueError(f"plant state: missing or malformed entry ({exc!r})") from None
        except PlantDomainError as exc:
            raise ValueError(f"plant state: {exc}") from None
        if len(s) != 4 or len(u) != 2:
            raise ValueError("plant state: expected 4 state values and 2 voltages")
        self._t, self._s, self._u = t, s, u

    def __repr__(self) -> str:
        return f"ManipulatorPlant(t={self._t}, q={list(self.q)}, qd={list(self.qd)})"
