"""NonlinearADRC (Han's form) against pyadrc's fhan and TD, and against the linear block."""
from __future__ import annotations

import math

import numpy as np
import pytest
import pyadrc
from pyadrc.pyadrc import fhan as _pyadrc_fhan

from controllers_fmu.adrc.discretize import ADRCParameterError
from controllers_fmu.adrc.eso import bandwidth_observer_gains
from controllers_fmu.adrc.linear_adrc import LinearADRC, LinearADRCDesign
from controllers_fmu.adrc.nonlinear_adrc import (NonlinearADRC, NonlinearADRCDesign, TrackingDifferentiator,
                                                 fal, fhan)
from block_loops import closed_loop as _closed_loop, zoh_chain as _plant  # noqa: E402


def test_fhan_equals_pyadrc():
    rng = np.random.default_rng(7)
    for x1, x2, r0, h0 in zip(rng.normal(0, 2, 500), rng.normal(0, 5, 500), rng.uniform(0.1, 50, 500),
                              rng.uniform(1e-3, 0.1, 500)):
        assert fhan(x1, x2, r0, h0) == pytest.approx(_pyadrc_fhan(x1, x2, r0, h0), rel=1e-12, abs=1e-12)


def test_tracking_differentiator_equals_pyadrc_step_for_step():
    ours = TrackingDifferentiator(h=0.01, r0=20.0, h0=0.03)
    theirs = pyadrc.TrackingDifferentiator(0.01, 20.0, 0.03)
    for k in range(1000):
        r = 1.0 if k < 500 else -0.5
        assert ours.step(r) == pytest.approx(theirs(r), rel=1e-12, abs=1e-12)
    assert abs(ours.v1 + 0.5) < 1e-6  # it reached the reference


@pytest.mark.parametrize("alpha", [0.25, 0.5, 0.75, 1.0, 1.5])
def test_fal_is_continuous_at_delta_and_linear_inside(alpha):
    delta = 0.1
    for e in (delta, -delta):
        assert fal(e * (1 - 1e-12), alpha, delta) == pytest.approx(fal(e * (1 + 1e-12), alpha, delta), rel=1e-9)
    assert fal(0.05, alpha, delta) == pytest.approx(0.05 * delta ** (alpha - 1))
    assert fal(2.0, alpha, delta) == pytest.approx(2.0 ** alpha)


@pytest.mark.parametrize("order", [1, 2])
def test_with_unit_exponents_and_no_td_it_is_the_linear_forward_euler_adrc(order):
    Ts, wc, wo, b0 = 0.01, 3.0, 20.0, 1.5
    lin = LinearADRC(LinearADRCDesign(order=order, b0=b0, omega_c=wc, omega_o=wo, Ts=Ts, method="forward_euler",
                                      u_min=-1.5, u_max=1.5), bumpless_start=False)
    gains = LinearADRCDesign(order=order, b0=b0, omega_c=wc, omega_o=wo, Ts=Ts).gains
    nl = NonlinearADRC(NonlinearADRCDesign(order=order, b0=b0, h=Ts, beta=tuple(bandwidth_observer_gains(wo, order + 1)),
                                           k=gains, alpha=(1.0,) * order, observer_alpha=(1.0,) * (order + 1),
                                           u_min=-1.5, u_max=1.5))
    r = lambda k: 1.0 if k > 5 else 0.0
    a = _closed_loop(lambda r_, y: lin.step(r_, y), order, 2.0, Ts, 1500, r)
    b = _closed_loop(nl.step, order, 2.0, Ts, 1500, r)
    assert np.max(np.abs(a - b)) / np.max(np.abs(a)) < 1e-12
    assert np.max(np.abs(a)) == 1.5  # the limit was reached and handled the same


def test_han_form_rejects_a_load_on_a_double_integrator():
    Ts = 0.001
    nl = NonlinearADRC(NonlinearADRCDesign(order=2, b0=1.0, h=Ts, beta=(100.0, 300.0, 1000.0), k=(20.0, 6.0),
                                           delta=0.05, r0=5.0))
    plant = _plant(2, 1.0, Ts)
    y, ys = 0.0, []
    for k in range(20000):
        u = nl.step(1.0, y)
        y = plant(u, 2.0 if k > 10000 else 0.0)
        ys.append(y)
    ys = np.array(ys)
    assert abs(ys[9999] - 1.0) < 5e-3 and abs(ys[-1] - 1.0) < 5e-3
    assert abs(nl.disturbance - 2.0) < 0.05  # the ESO found the load


@pytest.mark.parametrize("bad, match", [(dict(order=3), "order"), (dict(beta=(1.0, 2.0)), "beta"),
                                        (dict(k=(-1.0, 1.0)), "k"), (dict(delta=0.0), "delta"),
                                        (dict(r0=0.0), "r0"), (dict(b0=0.0), "b0")])
def test_bad_design_is_refused_naming_the_setting(bad, match):
    settings = dict(order=2, b0=1.0, h=0.01, beta=(30.0, 300.0, 1000.0), k=(10.0, 5.0)) | bad
    with pytest.raises(ADRCParameterError, match=match):
        NonlinearADRCDesign(**settings)
