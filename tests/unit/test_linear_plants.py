"""The numbers the docs give for the example plants of the ADRC blocks, measured.

README ("Use an ADRC block on your plant"), plants_fmu/models/linear_plants.py and the
comments of scenarios/blocks/*.toml state them; each is computed here from the plant's
parameters and compared at the precision the text prints.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from plants_fmu.models.linear_plants import (DCMotorParameters, MassSpringDamperParameters, dc_motor,
                                             mass_spring_damper)


def _dc_motor_eigenvalues():
    A, _ = dc_motor(DCMotorParameters())
    return np.sort(np.linalg.eigvals(A[1:, 1:]).real)  # the (omega, i) block; theta is a pure integrator


def test_dc_motor_time_constants_are_those_the_docs_give():
    p = DCMotorParameters()
    fast, slow = _dc_motor_eigenvalues()
    assert round(slow, 1) == -67.5 and round(fast) == -933        # "eigenvalues -67.5 and -933 1/s"
    assert round(-1e3 / slow, 1) == 14.8                          # "the mechanical one (14.8 ms)"
    assert p.L_a / p.R_a == pytest.approx(1e-3)                   # "electrical time constant (1 ms)"
    assert p.b_speed == pytest.approx(1250.0)                     # "b0 = K_t/(J R_a) = 1250 rad/(s2.V)"
    assert 24.0 / p.K_e == pytest.approx(480.0)                   # "no-load speed 480 rad/s at 24 V"
    assert p.K_t == pytest.approx(0.05)                           # "50 mN.m/A"


def test_the_old_mechanical_time_constant_was_wrong():
    """The docs said 0.26 s; no time constant of the motor is near it."""
    taus = -1.0 / _dc_motor_eigenvalues()
    assert np.all(np.abs(taus - 0.26) > 0.2)


def test_mass_spring_damper_numbers_are_those_the_docs_give():
    p = MassSpringDamperParameters()
    A, _ = mass_spring_damper(p)
    omega_n = math.sqrt(p.k / p.m)
    zeta = p.c / (2.0 * math.sqrt(p.k * p.m))
    assert omega_n == pytest.approx(10.0)                         # "omega_n = 10 rad/s"
    assert round(omega_n / (2 * math.pi), 1) == 1.6               # "natural frequency 1.6 Hz"
    assert zeta == pytest.approx(0.05)                            # "damping ratio 0.05"
    assert np.abs(np.linalg.eigvals(A)) == pytest.approx([omega_n, omega_n])
    assert 5.0 / p.k == pytest.approx(0.05)                       # "5 cm of static deflection" under 5 N
