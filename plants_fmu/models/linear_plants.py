"""Two plants no paper covers, for the general ADRC blocks: a DC motor and a mass-spring-damper.

Both are linear, :math:`\\dot x = A x + B w` with the inputs :math:`w` held over each
communication step, so :class:`ZohLinearPlant` advances them exactly (zero-order-hold
transition matrix, :math:`e^{M h}` of the augmented matrix, computed once per step size).

DC motor (permanent magnet, armature voltage :math:`V`, load torque :math:`\\tau_L`):

.. math::

    L_a \\dot i = V - R_a i - K_e \\omega,\\qquad
    J \\dot\\omega = K_t i - c\\,\\omega - \\tau_L,\\qquad \\dot\\theta = \\omega .

For ADRC the speed loop is order 1 with :math:`b = K_t/(J R_a)` when the electrical time
constant :math:`L_a/R_a` is small against the mechanical one (here 1 ms against 14.8 ms: the
:math:`(\\omega, i)` dynamics have the eigenvalues -67.5 and -933 1/s, and 1/67.5 1/s =
14.8 ms; the tests measure them):
:math:`\\dot\\omega \\approx -\\tfrac{c + K_t K_e/R_a}{J}\\omega + \\tfrac{K_t}{J R_a} V - \\tfrac{\\tau_L}{J}`.

Mass-spring-damper (force :math:`F`, disturbance force :math:`F_d`):

.. math:: m \\ddot x + c\\,\\dot x + k\\,x = F + F_d,

order 2 for ADRC with :math:`b = 1/m`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from .parameters import check_real, parameter, parameter_table

__all__ = ["DCMotorParameters", "MassSpringDamperParameters", "ZohLinearPlant", "dc_motor", "mass_spring_damper",
           "parameter_table"]


@dataclass(frozen=True)
class DCMotorParameters:
    """A small permanent-magnet DC motor of the 24 V class (no-load speed V/K_e = 480 rad/s at 24 V)."""

    R_a: float = parameter(2.0, "Ohm", "chosen", "Armature resistance; small 24 V brushed motors: 1-3 Ohm.")
    L_a: float = parameter(2.0e-3, "H", "chosen", "Armature inductance; L/R = 1 ms, typical of this size.")
    K_t: float = parameter(0.05, "N*m/A", "chosen", "Torque constant (50 mN.m/A).")
    K_e: float = parameter(0.05, "V*s/rad", "chosen", "Back-EMF constant, equal to K_t in SI units.")
    J: float = parameter(2.0e-5, "kg*m^2", "chosen", "Rotor plus a small flywheel load.")
    c: float = parameter(1.0e-5, "N*m*s/rad", "chosen", "Viscous friction of the bearings.")

    def __post_init__(self):
        for name in ("R_a", "L_a", "K_t", "K_e", "J"):
            check_real(self, name, positive=True)
        check_real(self, "c", nonneg=True)

    @property
    def b_speed(self):
        """Input gain of the first-order speed model, :math:`K_t/(J R_a)` in rad/(s².V)."""
        return self.K_t / (self.J * self.R_a)


@dataclass(frozen=True)
class MassSpringDamperParameters:
    """A 1 kg mass on a spring, lightly damped (natural frequency 1.6 Hz, damping ratio 0.05)."""

    m: float = parameter(1.0, "kg", "chosen", "Moving mass.")
    c: float = parameter(1.0, "N*s/m", "chosen", "Damping; zeta = c/(2 sqrt(k m)) = 0.05, lightly damped.")
    k: float = parameter(100.0, "N/m", "chosen", "Spring stiffness; omega_n = 10 rad/s.")

    def __post_init__(self):
        check_real(self, "m", positive=True)
        check_real(self, "c", nonneg=True)
        check_real(self, "k", nonneg=True)


def dc_motor(p):
    """``(A, B, names)`` of the DC motor: state ``[theta, omega, i]``, inputs ``[V, tau_L]``."""
    A = np.array([[0.0, 1.0, 0.0], [0.0, -p.c / p.J, p.K_t / p.J], [0.0, -p.K_e / p.L_a, -p.R_a / p.L_a]])
    B = np.array([[0.0, 0.0], [0.0, -1.0 / p.J], [1.0 / p.L_a, 0.0]])
    return A, B


def mass_spring_damper(p):
    """``(A, B)`` of the mass-spring-damper: state ``[x, v]``, inputs ``[F, F_d]``."""
    A = np.array([[0.0, 1.0], [-p.k / p.m, -p.c / p.m]])
    B = np.array([[0.0, 0.0], [1.0 / p.m, 1.0 / p.m]])
    return A, B


class ZohLinearPlant:
    """Exact step of :math:`\\dot x = A x + B w` with :math:`w` held over the step.

    .. math:: x(t + h) = \\Phi(h) x(t) + \\Gamma(h) w,\\qquad
              \\begin{bmatrix}\\Phi & \\Gamma\\\\ 0 & I\\end{bmatrix}
              = \\exp\\Big(\\begin{bmatrix} A & B\\\\ 0 & 0\\end{bmatrix} h\\Big)
    """

    def __init__(self, A, B, x0):
        self._A, self._B = np.asarray(A, float), np.asarray(B, float)
        self.x = np.array(x0, dtype=float)
        if self.x.shape != (self._A.shape[0],):
            raise ValueError(f"x0: expected {self._A.shape[0]} initial states, got {len(self.x)}")
        self._h = None

    def _matrices(self, h):
        n, m = self._B.shape
        M = np.zeros((n + m, n + m))
        M[:n, :n], M[:n, n:] = self._A, self._B
        E = expm(M * h)
        self._h, self._phi, self._gamma = h, E[:n, :n], E[:n, n:]

    def step(self, h, w):
        """Advance by ``h`` (> 0, finite) with the inputs ``w`` held; returns the new state."""
        if not (math.isfinite(h) and h > 0.0):
            raise ValueError(f"step: expected a positive finite step, got {h!r}")
        if h != self._h:
            self._matrices(h)
        self.x = self._phi @ self.x + self._gamma @ np.asarray(w, dtype=float)
        return self.x

    def get_state(self):
        return {"x": self.x.tolist()}

    def set_state(self, state):
        self.x = np.array(state["x"], dtype=float)
