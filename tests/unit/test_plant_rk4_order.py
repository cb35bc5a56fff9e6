"""Fixed-step RK4 keeps its fourth order on all three plants (issue 23).

For a right-hand side that is smooth in time and state, halving the internal step divides
the global error by 2^4 = 16. A kink (``max(0, .)``, ``abs``) breaks that: the AGV's old
clipped load drag, ``max(0, 1 + a sigma)``, gave 10.6 and 7.0 on the AGV run below. Each
plant runs a sequence of communication steps with inputs held, at internal steps ``dt``
and ``dt/2``, against a reference at ``dt/32``; the ratio of the two errors must lie in
[14, 18].

The AUV's quadratic drag ``|w| w`` and the manipulator's Coulomb slope ``tanh(qd/v_s)``
(1.3e3 1/s at rest) are smooth but steep or C1 at zero speed, so their runs move away
from zero speed (the AGV's run starts from rest: its ``tanh(v/v_s)`` and rolled-path terms
pass through zero speed and still keep the order).
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from plants_fmu.models.agv import AgvParameters, AgvPlant
from plants_fmu.models.auv import AuvAttitudePlant, AuvParameters
from plants_fmu.models.manipulator import ManipulatorPlant

H = 0.01  # communication step, s


def _agv_final_state(dt):
    plant = AgvPlant(params=AgvParameters(), dt_internal=dt)
    for k in range(200):  # 2 s from rest, steering while accelerating
        plant.step(k * H, H, 8.0, 1.5)
    return plant.state


def _auv_final_state(dt):
    params = dataclasses.replace(AuvParameters(), transition_enabled=True)
    plant = AuvAttitudePlant(params=params, omega0=(0.3, 0.2, 0.1), dt_internal=dt)
    for k in range(100):  # inside the rotor tilt (10-20 s), rates away from zero
        plant.step(12.0 + k * H, H, (0.01, 0.02, 0.01))
    return np.concatenate([plant.xi, plant.omega])


def _manipulator_final_state(dt):
    plant = ManipulatorPlant(dt_internal=dt, q0=(0.3, 1.0), qd0=(1.0, 1.5))
    h = 0.0044
    for k in range(50):  # 0.22 s, both joints speeding up, away from zero speed
        plant.step(k * h, h, (6.0, 6.0))
    return np.array(plant.state)


@pytest.mark.parametrize("final_state, dt", [
    (_agv_final_state, 0.01),
    (_agv_final_state, 0.005),
    (_auv_final_state, 0.01),
    (_manipulator_final_state, 0.0044),
], ids=["agv-10ms", "agv-5ms", "auv-10ms", "manipulator-4.4ms"])
def test_rk4_error_ratio_of_a_halved_step_is_near_16(final_state, dt):
    reference = final_state(dt / 32)
    err_h = np.max(np.abs(final_state(dt) - reference))
    err_half = np.max(np.abs(final_state(dt / 2) - reference))
    assert err_half > 0.0
    assert 14.0 <= err_h / err_half <= 18.0, (err_h, err_half, err_h / err_half)
