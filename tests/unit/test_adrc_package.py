"""LinearADRC and NonlinearADRC against the formulas of the ``adrc`` 1.0.3 package (issue 15).

The package (PyPI ``adrc``, MRGilak, MIT) is loaded from its installed files by
:func:`adrc_package.load_adrc_package` (it cannot be imported, see there). Its ``ADRC`` is a
discrete *linear* ADRC after Herbst (2013), orders 1-4, tuned by ``Tsettle`` and ``kob``:
:math:`\\omega_c = 2(n+1)/T_{settle}`, :math:`\\omega_o = k_{ob}\\omega_c`, so our
:class:`LinearADRC` (ZOH-current ESO, error on the estimate, observer started at 0) is the
block to compare, for orders 1-3:

* the gains are the same: its closed-form :math:`L_d` is our :math:`L_c`, its :math:`K` our
  feedback gains, its :math:`(I - L_d C) A_d` our error matrix (1e-12 relative);
* its observer feeds :math:`u_{k-1}` through :math:`b_0 T_s e_n` where ours (and Herbst's
  current form) has :math:`(I - L_c C) B_d`, :math:`B_d` the exact ZOH input vector. That is
  the only difference: our parts rearranged into one update
  (:class:`adrc_package.RearrangedADRC`) equal the package with its input vector and our
  block with ours (1e-12), the difference from ours shrinks as :math:`T_s` (first order), and
  it leaves the package's loop off the reference under a constant load by an offset the
  fixed point of its observer predicts;
* its saturation (clip, the clipped u fed to the observer) is our magnitude limit.

NonlinearADRC (Han's form: fhan tracking differentiator, fal ESO, fal NLSEF) has no
counterpart in the package: it has no fal, no fhan and no nonlinear feedback. Its ``TD``
offers 'euler' (a first-order low-pass :math:`y_k = a y_{k-1} + (1-a) r_k` with
finite-difference derivatives), 'tod' (Han's *continuous* time-optimal TD,
:math:`\\dot v_2 = -r\\,\\mathrm{sign}(v_1 - r_k + v_2|v_2|/(2r))`, forward Euler), 'ld' (a linear
second-order differentiator, :math:`\\dot v_1 = v_2 - (v_1 - r)/\\lambda`,
:math:`\\dot v_2 = -2(v_1 - r)/\\lambda`, forward Euler), 'red' (Levant's robust exact
differentiator) and 'intd' (a tanh-based TD). None is Han's discrete fhan TD (ours), and our
blocks have no linear TD (LinearADRC takes the reference derivatives as inputs), so nothing
is compared step for step; one test shows how 'tod' differs from the fhan TD with the same
acceleration bound.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from adrc_package import (RearrangedADRC, load_adrc_package, omega_c_from_settling_time, our_input_vector,
                          package_input_vector)
from block_loops import zoh_chain
from controllers_fmu.adrc.eso import LinearESO
from controllers_fmu.adrc.linear_adrc import LinearADRC, LinearADRCDesign
from controllers_fmu.adrc.nonlinear_adrc import TrackingDifferentiator
from plants_fmu.models.linear_plants import DCMotorParameters, ZohLinearPlant, dc_motor

LOAD = 0.5  # the load step on the plant's input channel, halfway through a run


def _random_cases(per_order):
    rng = np.random.default_rng(20261215)
    for order in (1, 2, 3):
        for _ in range(per_order):
            b0 = float(rng.uniform(0.5, 5.0))
            yield dict(order=order, Tsettle=float(rng.uniform(0.3, 2.0)), kob=float(rng.uniform(3.0, 10.0)),
                       b0=b0, dt=float(np.exp(rng.uniform(np.log(5e-4), np.log(1e-2)))),
                       true_b=b0 * float(rng.uniform(0.8, 1.25)))


CASES = list(_random_cases(4))


def _case_id(c):
    return f"n{c['order']}-T{c['Tsettle']:.2f}-kob{c['kob']:.1f}-dt{c['dt']:.1e}"


def _design(case, u_min=-math.inf, u_max=math.inf, feedforward=False):
    n = case["order"]
    return LinearADRCDesign.from_k_eso(order=n, b0=case["b0"], omega_c=omega_c_from_settling_time(n, case["Tsettle"]),
                                       k_eso=case["kob"], Ts=case["dt"], u_min=u_min, u_max=u_max,
                                       feedforward=feedforward)


def _package(case, u_min=-math.inf, u_max=math.inf):
    adrc = load_adrc_package().ADRC(case["order"])
    adrc.initialize(Tsettle=case["Tsettle"], kob=case["kob"], b0=case["b0"], dt=case["dt"], u_min=u_min, u_max=u_max)
    return adrc


def _loop(controller, case, steps, reference):
    """u_k and y_k of ``controller(r, y, derivatives)`` on y^(n) = b u + d, d = LOAD from the middle."""
    plant = zoh_chain(case["order"], case["true_b"], case["dt"])
    y, us, ys = 0.0, [], []
    for k in range(steps):
        r, derivatives = reference(k * case["dt"])
        u = controller(r, y, derivatives)
        us.append(u)
        ys.append(y)
        y = plant(u, LOAD if k > steps // 2 else 0.0)
    return np.array(us), np.array(ys)


def _step_reference(t):
    return 1.0, ()


def _smooth_reference(t):
    """r = 1 - cos(t) and its first three derivatives."""
    return 1.0 - math.cos(t), (math.sin(t), math.cos(t), -math.sin(t))


def _steps(case, settling_times=3.0):
    return int(round(settling_times * case["Tsettle"] / case["dt"]))


def _relative(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("case", CASES, ids=_case_id)
def test_gains_equal_the_package(case):
    """Ld = our Lc, K = our gains, (I - Ld C) Ad = our error matrix, to 1e-12 relative."""
    design, theirs = _design(case), _package(case)
    eso = LinearESO(order=design.order, b0=design.b0, Ts=design.Ts, bandwidth=design.omega_o)
    np.testing.assert_allclose(eso.Lc, theirs.Ld, rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(design.gains, theirs.K, rtol=1e-12, atol=0.0)
    F = eso.error_matrix()
    assert np.max(np.abs(F - theirs.Ad)) <= 1e-12 * np.max(np.abs(theirs.Ad))


def _limits(kind, u_free):
    """Limits that the unlimited run ``u_free`` crosses at 1 % of its samples at each limited end."""
    lo, hi = (float(q) for q in np.quantile(u_free, [0.01, 0.99]))
    return {"none": (-math.inf, math.inf), "both": (lo, hi), "upper": (-math.inf, hi)}[kind]


def _four_runs(case, limits, feedforward):
    """u of: our block, the package, our parts with our input vector, our parts with the package's."""
    reference = _smooth_reference if feedforward else _step_reference
    steps = _steps(case)
    lo, hi = _limits(limits, _loop(_package_controller(_package(case), feedforward), case, steps, reference)[0])
    design = _design(case, lo, hi, feedforward)
    ours = LinearADRC(design, bumpless_start=False)
    runs = {
        "ours": lambda r, y, d: ours.step(r, y, d),
        "package": _package_controller(_package(case, lo, hi), feedforward),
        "rearranged_ours": RearrangedADRC(design, our_input_vector).step,
        "rearranged_package": RearrangedADRC(design, package_input_vector).step,
    }
    return {name: _loop(c, case, steps, reference)[0] for name, c in runs.items()}, (lo, hi)


def _package_controller(adrc, feedforward):
    if feedforward:
        return lambda r, y, d: adrc.step(r, y, list(d[:adrc.n]))
    return lambda r, y, d: adrc.step(r, y)


@pytest.mark.parametrize("feedforward", [False, True], ids=["step", "feedforward"])
@pytest.mark.parametrize("limits", ["none", "both", "upper"])
@pytest.mark.parametrize("case", CASES[::2], ids=_case_id)
def test_the_only_difference_from_the_package_is_its_observer_input_term(case, limits, feedforward):
    """Our parts in one update equal the package with b0 Ts e_n and our block with (I - Lc C) Bd; our block
    and the package differ (the term matters). Limits: the package's clip is our magnitude limit, the
    limit is reached.

    Tolerance, of max|u|: 1e-12 on a step reference (measured at most 9e-13). With feed-forward u is
    small against the signals the observer tracks and rounding in its update (gains up to
    (1 - z)^4/Ts^3) is 1e-11 of it: 1e-10 (measured at most 3e-11). That is the rounding floor, not a
    formula: our block against itself rearranged, the same formula in another order, differs as much.
    """
    u, (lo, hi) = _four_runs(case, limits, feedforward)
    as_package = _relative(u["rearranged_package"], u["package"])
    as_ours = _relative(u["rearranged_ours"], u["ours"])
    difference = _relative(u["ours"], u["package"])
    print(f"{_case_id(case)} {limits} ff={feedforward}: ours - package = {difference:.2e} of max|u|; "
          f"rearranged: {as_package:.1e} from the package, {as_ours:.1e} from ours")
    assert as_ours < 1e-10
    assert as_package < max(1e-12, 10.0 * as_ours)
    assert difference > 1e-6
    if limits != "none":
        assert np.max(u["package"]) == hi and np.max(u["ours"]) == hi
        assert np.min(u["ours"]) >= lo


def _difference_at(order, dt):
    case = dict(order=order, Tsettle=1.0, kob=5.0, b0=2.0, dt=dt, true_b=2.5)
    steps = int(round(4.0 / dt))
    ours = LinearADRC(_design(case), bumpless_start=False)
    a = _loop(lambda r, y, d: ours.step(r, y), case, steps, _step_reference)[0]
    b = _loop(_package_controller(_package(case), False), case, steps, _step_reference)[0]
    return _relative(b, a)


@pytest.mark.parametrize("order", [1, 2, 3])
def test_the_difference_from_ours_shrinks_first_order_in_the_sample_period(order):
    """max|u_ours - u_package| / max|u| over 4 s at Ts = 4, 2, 1, 0.5 ms: the observed order
    log2(d(Ts)/d(Ts/2)) is 1 (measured 0.987-1.026 over orders 1-3)."""
    d = [_difference_at(order, 4e-3 / 2 ** i) for i in range(4)]
    orders = [math.log2(d[i] / d[i + 1]) for i in range(3)]
    print(f"order {order}: differences {', '.join(f'{x:.2e}' for x in d)}; observed orders "
          f"{', '.join(f'{p:.3f}' for p in orders)}")
    assert all(0.95 < p < 1.05 for p in orders)


def _predicted_offset(design, u_ss):
    """y_ss - r of the package's loop: its observer's fixed point differs from ours by
    delta = (I - F)^-1 (b0 Ts e_n - (I - Lc C) Bd) u_ss, and with our fixed point
    [y, 0, .., -b0 u] the control law holds only at y - r = -delta_1 - (sum_{i>=2} k_i delta_i + delta_{n+1})/k_1."""
    eso = LinearESO(order=design.order, b0=design.b0, Ts=design.Ts, bandwidth=design.omega_o)
    g = package_input_vector(eso) - our_input_vector(eso)
    delta = np.linalg.solve(np.eye(eso.n_states) - eso.error_matrix(), g * u_ss)
    k = design.gains
    n = design.order
    return -delta[0] - (sum(k[i] * delta[i] for i in range(1, n)) + delta[n]) / k[0]


@pytest.mark.parametrize("order", [1, 2, 3])
def test_the_package_settles_off_the_reference_under_a_load(order):
    """Constant load: our block settles on r (1e-9), the package's loop at r + the offset its observer's
    fixed point predicts (1e-6 relative); for order 1 the offset is -b0 Ts u_ss."""
    case = dict(order=order, Tsettle=1.0, kob=5.0, b0=2.0, dt=2e-3, true_b=2.5)
    steps = int(round(16.0 / case["dt"]))
    ours = LinearADRC(_design(case), bumpless_start=False)
    _, y_ours = _loop(lambda r, y, d: ours.step(r, y), case, steps, _step_reference)
    _, y_theirs = _loop(_package_controller(_package(case), False), case, steps, _step_reference)
    u_ss = -LOAD / case["true_b"]
    predicted = _predicted_offset(_design(case), u_ss)
    print(f"order {order}: package y - r = {y_theirs[-1] - 1.0:.4e} (predicted {predicted:.4e}), "
          f"ours {y_ours[-1] - 1.0:.1e}")
    assert abs(y_ours[-1] - 1.0) < 1e-9
    assert abs(y_theirs[-1] - 1.0 - predicted) < 1e-6 * abs(predicted)
    if order == 1:
        assert predicted == pytest.approx(-case["b0"] * case["dt"] * u_ss, rel=1e-9)


def test_the_packages_time_optimal_td_is_not_hans_fhan_td():
    """'tod' (Han's continuous time-optimal TD, forward Euler) with the same acceleration bound r0 as our
    fhan TD: ours lands on the step and stays (v2 = 0), 'tod' ends in a limit cycle (v2 switching by
    about 4 r0 h); no setting makes the two the same recursion."""
    h, r0, steps = 0.01, 20.0, 500
    ours = TrackingDifferentiator(h=h, r0=r0)
    theirs = load_adrc_package().TD("tod", h, r0)
    a, b = [], []
    for _ in range(steps):
        a.append(ours.step(1.0))
        theirs.update(1.0)
        b.append((theirs.y, theirs.yd))
    a, b = np.array(a), np.array(b)
    print(f"max|v1 ours - v1 tod| = {np.max(np.abs(a[:, 0] - b[:, 0])):.3f}; "
          f"tail ptp v2: ours {np.ptp(a[-100:, 1]):.1e}, tod {np.ptp(b[-100:, 1]):.2f}")
    assert np.max(np.abs(a[-100:] - [1.0, 0.0])) < 1e-9
    assert np.ptp(b[-100:, 1]) > r0 * h
    assert np.max(np.abs(a[:, 0] - b[:, 0])) > 1e-2


def test_on_the_readmes_dc_motor_the_package_settles_b0_ts_u_below_the_reference():
    """The README's worked example (DCMotor, order 1, b0 = 1250, omega_c = 40 -> Tsettle = 0.1 s, kob = 5,
    Ts = 1 ms, |V| <= 24, 200 rad/s, 10 mN.m load at 0.5 s): after 1.5 s our block is on the reference
    (1e-6 rad/s), the package's loop b0 Ts u_ss below it (12.3 rad/s, 6 %)."""
    motor = DCMotorParameters()
    A, B = dc_motor(motor)
    Ts, steps = 1e-3, 1500
    design = LinearADRCDesign.from_k_eso(order=1, b0=1250.0, omega_c=40.0, k_eso=5.0, Ts=Ts, u_min=-24.0, u_max=24.0)
    package = load_adrc_package().ADRC(1)
    package.initialize(Tsettle=2.0 * (1 + 1) / 40.0, kob=5.0, b0=1250.0, dt=Ts,  # omega_c = 2 (n + 1) / Tsettle
                       u_min=-24.0, u_max=24.0)
    ours = LinearADRC(design, bumpless_start=False)
    final = {}
    for name, step in (("ours", ours.step), ("package", package.step)):
        plant = ZohLinearPlant(A, B, np.zeros(3))
        for k in range(steps):
            u = step(200.0 if k >= 50 else 0.0, plant.x[1])
            plant.step(Ts, [u, 0.01 if k >= 500 else 0.0])
        final[name] = (200.0 - plant.x[1], u)
    error, u = final["package"]
    print(f"speed error after 1.5 s: ours {final['ours'][0]:.1e} rad/s, package {error:.3f} rad/s (u = {u:.3f} V)")
    assert abs(final["ours"][0]) < 1e-6
    assert error == pytest.approx(1250.0 * Ts * u, rel=1e-6) and error > 10.0
