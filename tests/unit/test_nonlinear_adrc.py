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


def _han_listing(n_samples, r, plant, *, b0, h, beta, k, alpha, delta, r0, u_max):
    """Han (2009), Sec. III's discrete ADRC of a second-order plant, written out as printed:
    per sample the TD, then the ESO with the new measurement y and the control u of the last
    sample, then the NLSEF from the updated z (our own listing, not the block's code)."""
    def fal_(e, a):
        return e / delta ** (1.0 - a) if abs(e) <= delta else abs(e) ** a * (1.0 if e > 0 else -1.0)

    def fhan_(x1, x2):
        d = r0 * h * h  # h0 = h, as the block's TD
        a0 = h * x2
        yy = x1 + a0
        a1 = math.sqrt(d * (d + 8.0 * abs(yy)))
        sgn = (lambda x: (x > 0) - (x < 0))
        a2 = a0 + sgn(yy) * (a1 - d) / 2.0
        sy = (sgn(yy + d) - sgn(yy - d)) / 2.0
        a = (a0 + yy - a2) * sy + a2
        sa = (sgn(a + d) - sgn(a - d)) / 2.0
        return -r0 * (a / d - sgn(a)) * sa - r0 * sgn(a)

    v1 = v2 = z1 = z2 = z3 = u = y = 0.0
    us = []
    for _ in range(n_samples):
        fh = fhan_(v1 - r, v2)                           # TD
        v1, v2 = v1 + h * v2, v2 + h * fh
        e = z1 - y                                       # ESO: y_k with u_(k-1)
        z1, z2, z3 = (z1 + h * (z2 - beta[0] * e),
                      z2 + h * (z3 - beta[1] * fal_(e, 0.5) + b0 * u),
                      z3 + h * (-beta[2] * fal_(e, 0.25)))
        u0 = k[0] * fal_(v1 - z1, alpha[0]) + k[1] * fal_(v2 - z2, alpha[1])  # NLSEF
        u = min(max((u0 - z3) / b0, -u_max), u_max)
        us.append(u)
        y = plant(u)
    return np.array(us)


def test_han_sample_order_equals_a_listing_of_hans_algorithm():
    settings = dict(b0=2.0, h=0.001, beta=(100.0, 300.0, 1000.0), k=(20.0, 6.0), alpha=(0.75, 1.5),
                    delta=0.05, r0=5.0, u_max=3.0)
    n, b_true = 4000, 1.6

    def block_run(order):
        nl = NonlinearADRC(NonlinearADRCDesign(order=2, u_min=-3.0, sample_order=order,
                                               **{k: v for k, v in settings.items() if k != "u_max"},
                                               u_max=3.0))
        plant, y, us = _plant(2, b_true, settings["h"]), 0.0, []
        for k in range(n):
            us.append(nl.step(1.0, y))
            y = plant(us[-1], 0.5 if k > n // 2 else 0.0)
        return np.array(us)

    plant = _plant(2, b_true, settings["h"])
    count = iter(range(n))
    listing = _han_listing(n, 1.0, lambda u: plant(u, 0.5 if next(count) > n // 2 else 0.0), **settings)
    han = block_run("han")
    np.testing.assert_allclose(han, listing, rtol=0, atol=1e-12)
    first = block_run("control_first")
    assert np.max(np.abs(first - listing)) > 1e-3 * np.max(np.abs(listing))  # the option matters


def _nl_design(**change):
    return NonlinearADRCDesign(**(dict(order=2, b0=1.0, h=0.001, beta=(100.0, 300.0, 1000.0), k=(20.0, 6.0),
                                       delta=0.05, r0=5.0, u_min=-5.0, u_max=5.0) | change))


@pytest.mark.parametrize("change", [dict(b0=1.5), dict(beta=(200.0, 1200.0, 8000.0)), dict(k=(40.0, 9.0)),
                                    dict(u_max=1.0)])
def test_retune_continues_as_a_block_of_the_new_design_in_the_old_state(change):
    """Retuned at sample 1500: from there it equals a block built with the new values whose z,
    u and TD state are the old block's at that sample; and it differs from no retune."""
    def run(block, k0, k1, plant, y):
        us = []
        for k in range(k0, k1):
            us.append(block.step(1.0, y))
            y = plant(us[-1], 0.5 if k > 2000 else 0.0)
        return us, y

    runs = []
    for mode in ("retune", "fresh", "none"):
        plant, block = _plant(2, 1.0, 0.001), NonlinearADRC(_nl_design())
        before, y = run(block, 0, 1500, plant, 0.0)
        if mode == "retune":
            block.retune(_nl_design(**change))
        elif mode == "fresh":
            state = block.get_state()
            block = NonlinearADRC(_nl_design(**change))
            block.set_state(state)
        runs.append(before + run(block, 1500, 3000, plant, y)[0])
    retuned, fresh, untouched = map(np.array, runs)
    assert np.array_equal(retuned, fresh)
    assert np.max(np.abs(retuned[1500:] - untouched[1500:])) > 1e-6
    assert np.array_equal(retuned[:1500], untouched[:1500])


@pytest.mark.parametrize("change", [dict(order=1, beta=(1.0, 2.0), k=(1.0,)), dict(h=0.002), dict(delta=0.1),
                                    dict(sample_order="han"), dict(r0=1.0)])
def test_retune_refuses_a_structural_change(change):
    block = NonlinearADRC(_nl_design())
    with pytest.raises(ADRCParameterError, match="cannot be retuned"):
        block.retune(_nl_design(**change))
