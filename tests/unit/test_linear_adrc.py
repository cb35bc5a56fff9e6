"""LinearADRC: the general block against pyadrc's StateSpace and against its own equations."""
from __future__ import annotations

import math

import numpy as np
import pytest


from controllers_fmu.adrc.discretize import ADRCParameterError
from controllers_fmu.adrc.linear_adrc import LinearADRC, LinearADRCDesign

from block_loops import closed_loop as _closed_loop, zoh_chain as _plant  # noqa: E402

import pyadrc  # noqa: E402  (the test extra installs it)


def _random_designs(count):
    rng = np.random.default_rng(20261215)
    for i in range(count):
        order = 1 + i % 2
        limited = i % 4 >= 2
        Ts = float(rng.choice([0.001, 0.005, 0.01]))
        wc = float(rng.uniform(2.0, 20.0))
        yield dict(order=order, Ts=Ts, b0=float(rng.uniform(0.5, 5.0)), omega_c=wc,
                   k_eso=float(rng.uniform(3.0, 10.0)), limited=limited,
                   true_b=float(rng.uniform(0.5, 5.0)))


@pytest.mark.parametrize("case", list(_random_designs(12)), ids=lambda c: f"n{c['order']}-lim{int(c['limited'])}")
def test_equals_pyadrc_state_space_in_closed_loop(case):
    """Same options as pyadrc (ZOH current form, error on the estimate, no feed-forward, observer
    started at 0): u equal to 1e-9 relative over a closed loop with a load step."""
    m_lim = (-2.0, 2.0) if case["limited"] else (None, None)
    r_lim = (-0.05, 0.05) if case["limited"] else (None, None)  # pyadrc: per sample
    ref = pyadrc.StateSpace(case["order"], case["Ts"], case["b0"], case["omega_c"], case["k_eso"],
                            m_lim=m_lim, r_lim=r_lim)
    design = LinearADRCDesign.from_k_eso(
        order=case["order"], b0=case["b0"], omega_c=case["omega_c"], k_eso=case["k_eso"], Ts=case["Ts"],
        u_min=-2.0 if case["limited"] else -math.inf, u_max=2.0 if case["limited"] else math.inf,
        rate=0.05 / case["Ts"] if case["limited"] else math.inf)
    ours = LinearADRC(design, bumpless_start=False)
    u_prev = [0.0]

    def theirs(r, y):
        u_prev[0] = ref(y, u_prev[0], r)
        return u_prev[0]

    n = 2000
    r = lambda k: 1.0 if k >= 10 else 0.0
    a = _closed_loop(theirs, case["order"], case["true_b"], case["Ts"], n, r)
    b = _closed_loop(lambda r_, y: ours.step(r_, y), case["order"], case["true_b"], case["Ts"], n, r)
    rel = np.max(np.abs(a - b)) / np.max(np.abs(a))  # relative to the size of u over the run
    print(f"largest difference from pyadrc: {rel:.2e} of max|u|")
    assert rel < 1e-9
    assert np.ptp(a) > 0.1  # the loop did something
    if case["limited"]:
        assert np.max(np.abs(b)) <= 2.0 and np.max(np.abs(np.diff(b))) <= 0.05 + 1e-12


def test_order3_tracks_a_ramp_with_feedforward_and_rejects_a_load():
    """Order 3 on y''' = 2 u with the exact b0, feed-forward of r' .. r''': the error on a ramp
    goes to ~0 (feed-forward makes it type-n), and a load step is rejected."""
    Ts = 0.001
    d = LinearADRCDesign(order=3, b0=2.0, omega_c=8.0, omega_o=40.0, Ts=Ts, feedforward=True)
    c = LinearADRC(d)
    plant = _plant(3, 2.0, Ts)
    y, errs = 0.0, []
    for k in range(8000):
        t = k * Ts
        u = c.step(0.5 * t, y, (0.5, 0.0, 0.0))
        y = plant(u, 3.0 if t > 5.0 else 0.0)
        errs.append(0.5 * (t + Ts) - y)
    errs = np.abs(errs)
    assert errs[4000:5000].max() < 1e-3   # settled on the ramp before the load
    assert errs[-500:].max() < 1e-3        # and again after it
    assert errs[5000:6000].max() > errs[4000:5000].max()  # the load was felt


def test_error_on_measurement_differs_from_estimate_and_both_settle():
    Ts = 0.01
    outs = {}
    for src in ("estimate", "measurement"):
        c = LinearADRC(LinearADRCDesign(order=2, b0=1.0, omega_c=3.0, omega_o=15.0, Ts=Ts, error_source=src))
        us = _closed_loop(lambda r, y: c.step(r, y), 2, 1.3, Ts, 1500, lambda k: 1.0)
        outs[src] = us
        assert abs(us[-1] + 0.5 / 1.3) < 1e-3  # u settles where it cancels the load d = 0.5
    assert np.max(np.abs(outs["estimate"] - outs["measurement"])) > 1e-3


def test_manual_mode_tracks_and_switch_on_is_bumpless():
    Ts = 0.01
    c = LinearADRC(LinearADRCDesign(order=1, b0=1.0, omega_c=2.0, omega_o=10.0, Ts=Ts))
    plant = _plant(1, 1.0, Ts)
    c.set_enabled(False)
    y, us = 0.0, []
    for k in range(1500):
        if k == 300:
            c.set_enabled(True)
        u = c.step(1.0, y, u_track=0.25)
        us.append(u)
        y = plant(u, -0.25)  # manual u = 0.25 holds the plant against the load
    us = np.array(us)
    assert np.all(us[:300] == 0.25)
    assert abs(us[300] - us[299]) < 1e-12  # no bump at the switch
    assert abs(us[-1] - 0.25) < 1e-3       # automatic mode cancels the same load


def test_state_round_trip_continues_identically():
    d = LinearADRCDesign(order=2, b0=1.0, omega_c=5.0, omega_o=25.0, Ts=0.01, rate=10.0, u_max=3.0)
    a = LinearADRC(d)
    for k in range(50):
        a.step(1.0, 0.01 * k)
    s = a.get_state()
    b = LinearADRC(d)
    b.set_state(s)
    assert [a.step(1.0, 0.3) for _ in range(5)] == [b.step(1.0, 0.3) for _ in range(5)]


@pytest.mark.parametrize("bad, match", [
    (dict(order=4), "order"), (dict(order=True), "order"), (dict(b0=0.0), "b0"),
    (dict(omega_c=-1.0), "omega_c"), (dict(omega_o=0.0), "omega_o"), (dict(Ts=0.0), "Ts"),
    (dict(method="tustin"), "method"), (dict(error_source="y"), "error_source")])
def test_bad_design_is_refused_naming_the_setting(bad, match):
    settings = dict(order=2, b0=1.0, omega_c=5.0, omega_o=25.0, Ts=0.01) | bad
    with pytest.raises(ADRCParameterError, match=match):
        LinearADRCDesign(**settings)


def _lin_design(**change):
    return LinearADRCDesign(**(dict(order=2, b0=2.0, omega_c=10.0, omega_o=50.0, Ts=0.001, u_min=-20.0,
                                    u_max=20.0, rate=2000.0) | change))


@pytest.mark.parametrize("change", [dict(b0=3.0), dict(omega_c=20.0), dict(omega_o=120.0), dict(u_min=-0.1),
                                    dict(rate=1.0), dict(feedback_gains=(300.0, 30.0))])
@pytest.mark.parametrize("method", ["zoh_current", "forward_euler", "backward_euler"])
def test_retune_continues_as_a_block_of_the_new_design_in_the_old_state(change, method):
    """Retuned at sample 1500: from there it equals a block built with the new values whose
    observer state, limiter memory and modes are the old block's at that sample (what
    LinearADRC.retune keeps); before it, and without it, nothing changes."""
    def run(block, k0, k1, plant, y):
        us = []
        for k in range(k0, k1):
            us.append(block.step(1.0, y))
            y = plant(us[-1], 0.5 if k > 2000 else 0.0)
        return us, y

    runs = []
    for mode in ("retune", "fresh", "none"):
        plant, block = _plant(2, 2.5, 0.001), LinearADRC(_lin_design(method=method))
        before, y = run(block, 0, 1500, plant, 0.0)
        if mode == "retune":
            block.retune(_lin_design(method=method, **change))
        elif mode == "fresh":
            state = block.get_state()
            block = LinearADRC(_lin_design(method=method, **change))
            block.set_state(state)
        runs.append(before + run(block, 1500, 3000, plant, y)[0])
    retuned, fresh, untouched = map(np.array, runs)
    assert np.array_equal(retuned, fresh)
    assert np.array_equal(retuned[:1500], untouched[:1500])
    assert np.max(np.abs(retuned[1500:] - untouched[1500:])) > 1e-6
    if "u_min" in change:
        assert retuned[1500:].min() >= -0.1


def test_retune_to_the_same_values_changes_nothing():
    plant_a, plant_b = _plant(2, 2.5, 0.001), _plant(2, 2.5, 0.001)
    a, b = LinearADRC(_lin_design()), LinearADRC(_lin_design())
    ya = yb = 0.0
    for k in range(2000):
        if k == 700:
            b.retune(_lin_design())
        ua, ub = a.step(1.0, ya), b.step(1.0, yb)
        assert ua == ub
        ya, yb = plant_a(ua, 0.0), plant_b(ub, 0.0)


@pytest.mark.parametrize("change", [dict(order=1), dict(Ts=0.002), dict(method="forward_euler"),
                                    dict(error_source="measurement"), dict(feedforward=True)])
def test_retune_refuses_a_structural_change(change):
    block = LinearADRC(_lin_design())
    with pytest.raises(ADRCParameterError, match="cannot be retuned"):
        block.retune(_lin_design(**change))
