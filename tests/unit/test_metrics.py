"""cosim.outputs.metrics on constructed structured arrays."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from cosim.errors import ScenarioError
from cosim.outputs.metrics import check_spec, compute, cross_correlation_lag, settling_time
from cosim.outputs.results import structured
from cosim.engine.scenario import InputChecker

DT = 0.01


def data(t, **signals):
    """A result-like structured array: field ``time`` plus the given signals."""
    names = ["time"] + list(signals)
    rows = np.column_stack([t] + [np.broadcast_to(np.asarray(v, float), t.shape) for v in signals.values()])
    return structured(names, rows)


def grid(stop, dt=DT, start=0.0):
    n = int(round((stop - start) / dt))
    return start + np.arange(n + 1) * dt


def next_sample(t_exact, dt=DT):
    """The first grid time >= t_exact."""
    return math.ceil(t_exact / dt - 1e-9) * dt


# --------------------------------------------------------------------------- window kinds

@pytest.fixture
def ramp():
    t = grid(10.0)
    # a: ramp t; b: -3 before 5 s, +1 from 5 s on
    return data(t, **{"c.a": t, "c.b": np.where(t < 5.0, -3.0, 1.0)})


@pytest.mark.parametrize("window, expected", [([0.0, 2.0], 3.0), ([0.0, 4.0], 4.0),
                                              ([6.0, 8.0], 8.0), ([5.0, 5.5], 5.5),
                                              ([0.0, 10.0], 10.0)])
def test_max_abs_over_window(ramp, window, expected):
    spec = {"kind": "max_abs", "signals": ["c.a", "c.b"], "window": window}
    assert compute(spec, ramp) == pytest.approx(expected, abs=1e-12)


def test_max_abs_window_ends_are_inclusive(ramp):
    # window [4.0, 4.5] with only c.a: the end sample 4.5 counts, 4.51 does not
    assert compute({"kind": "max_abs", "signals": ["c.a"], "window": [4.0, 4.5]}, ramp) \
        == pytest.approx(4.5, abs=1e-12)
    # the start sample counts: |b| = 3 at t = 4.99 only if the window reaches it
    assert compute({"kind": "max_abs", "signals": ["c.b"], "window": [4.99, 6.0]}, ramp) == 3.0
    assert compute({"kind": "max_abs", "signals": ["c.b"], "window": [5.0, 6.0]}, ramp) == 1.0


def test_rms_one_signal_is_a_number_and_several_a_list(ramp):
    one = compute({"kind": "rms", "signals": ["c.a"], "window": [0.0, 1.0]}, ramp)
    # samples t_k = k/100, k = 0..100: mean t^2 = (100*101*201/6) / (101 * 100^2) = 0.335
    assert isinstance(one, float)
    assert one == pytest.approx(math.sqrt(0.335), rel=1e-12)
    both = compute({"kind": "rms", "signals": ["c.b", "c.a"], "window": [6.0, 7.0]}, ramp)
    assert isinstance(both, list) and len(both) == 2
    assert both[0] == pytest.approx(1.0, rel=1e-12)
    expected_a = math.sqrt(np.mean((6.0 + np.arange(101) * DT) ** 2))
    assert both[1] == pytest.approx(expected_a, rel=1e-12)


def test_rms_of_a_sine_over_whole_periods():
    t = grid(4.0)
    d = data(t, **{"c.s": 2.0 * np.sin(2 * np.pi * t)})
    # [0, 2) as samples: the window [0, 1.99] is exactly two periods of 100 samples each
    got = compute({"kind": "rms", "signals": ["c.s"], "window": [0.0, 1.99]}, d)
    assert got == pytest.approx(math.sqrt(2.0), rel=1e-12)


def test_mean_over_windows(ramp):
    assert compute({"kind": "mean", "signals": ["c.b"], "window": [0.0, 4.0]}, ramp) == -3.0
    assert compute({"kind": "mean", "signals": ["c.b"], "window": [5.0, 9.0]}, ramp) == 1.0
    # 0..4.99 (500 samples of -3) and 5..9.99 (500 samples of +1) plus t = 10 (+1)
    assert compute({"kind": "mean", "signals": ["c.b"], "window": [0.0, 10.0]}, ramp) \
        == pytest.approx((500 * -3.0 + 501 * 1.0) / 1001, rel=1e-12)
    got = compute({"kind": "mean", "signals": ["c.a", "c.b"], "window": [2.0, 4.0]}, ramp)
    assert got == pytest.approx([3.0, -3.0], rel=1e-12)


@pytest.mark.parametrize("kind", ["max_abs", "rms", "mean"])
def test_window_without_samples_gives_none(ramp, kind):
    assert compute({"kind": kind, "signals": ["c.a"], "window": [20.0, 30.0]}, ramp) is None


# --------------------------------------------------------------------------- settling time

def settle_spec(**kw):
    spec = {"kind": "settling_time", "signals": ["c.y"], "reference": 1.0, "since": 0.0,
            "tolerance": 0.05, "window": [0.0, 10.0]}
    spec.update(kw)
    return spec


@pytest.fixture
def step_response():
    t = grid(10.0)
    return data(t, **{"c.y": 1.0 - np.exp(-t), "c.y2": 1.0 - 2.0 * np.exp(-2.0 * t),
                      "c.r": 2.0 + t, "c.z": (2.0 + t) * (1.0 + np.exp(-t))})


def test_settling_time_constant_reference_absolute(step_response):
    # |exp(-t)| <= 0.05 from t = ln 20 = 2.9957 s: the first sample is 3.00 s
    assert settling_time(step_response, settle_spec()) == pytest.approx(3.0, abs=1e-9)
    assert compute(settle_spec(), step_response) == pytest.approx(3.0, abs=1e-9)


def test_settling_time_is_counted_from_since(step_response):
    assert compute(settle_spec(since=1.0), step_response) == pytest.approx(2.0, abs=1e-9)
    # since after the settling instant: already settled at since
    assert compute(settle_spec(since=4.0), step_response) == 0.0


def test_settling_time_needs_every_signal(step_response):
    # y2: 2 exp(-2t) <= 0.05 from t = ln(40)/2 = 1.844 s; y from 2.996 s: the later one counts
    alone = compute(settle_spec(signals=["c.y2"]), step_response)
    assert alone == pytest.approx(next_sample(math.log(40.0) / 2.0), abs=1e-9)
    both = compute(settle_spec(signals=["c.y2", "c.y"], reference=[1.0, 1.0]), step_response)
    assert both == pytest.approx(3.0, abs=1e-9)


def test_settling_time_relative_tolerance_constant_reference(step_response):
    d = data(step_response["time"], **{"c.y": 4.0 * (1.0 - np.exp(-step_response["time"]))})
    # |4 exp(-t)| <= 0.05 * 4: same 3.00 s as the absolute case with reference 1
    assert compute(settle_spec(reference=4.0, relative=True), d) == pytest.approx(3.0, abs=1e-9)
    # the same tolerance taken as absolute: 4 exp(-t) <= 0.05 from t = ln 80 = 4.382 s
    assert compute(settle_spec(reference=4.0), d) == pytest.approx(next_sample(math.log(80.0)), abs=1e-9)


def test_settling_time_signal_reference_relative_and_absolute(step_response):
    # z = r (1 + exp(-t)), r = 2 + t: |z - r| = r exp(-t)
    rel = compute(settle_spec(signals=["c.z"], reference="c.r", relative=True), step_response)
    assert rel == pytest.approx(3.0, abs=1e-9)  # exp(-t) <= 0.05
    t_abs = brentq(lambda t: (2.0 + t) * math.exp(-t) - 0.05, 1.0, 10.0)
    absolute = compute(settle_spec(signals=["c.z"], reference="c.r"), step_response)
    assert absolute == pytest.approx(next_sample(t_abs), abs=1e-9)
    assert absolute > rel
    # a list of references, one per signal
    listed = compute(settle_spec(signals=["c.z"], reference=["c.r"], relative=True), step_response)
    assert listed == rel


def test_settling_time_none_when_it_never_settles(step_response):
    t = step_response["time"]
    offset = data(t, **{"c.y": np.full(t.shape, 1.2)})
    assert compute(settle_spec(), offset) is None
    # settles, then leaves again before the end of the window
    leaves = data(t, **{"c.y": np.where(t < 9.5, 1.0, 2.0)})
    assert compute(settle_spec(), leaves) is None
    # ... but a window ending before it leaves sees it settled from the start
    assert compute(settle_spec(window=[0.0, 9.0]), leaves) == 0.0


def test_settling_time_zero_when_already_settled(step_response):
    t = step_response["time"]
    d = data(t, **{"c.y": 1.0 + 0.01 * np.sin(t)})
    assert compute(settle_spec(), d) == 0.0
    assert compute(settle_spec(since=2.5, window=[0.0, 10.0]), d) == 0.0


def test_settling_time_tolerance_boundary_is_inside(step_response):
    t = step_response["time"]
    d = data(t, **{"c.y": np.where(t < 1.0, 1.5, 1.25)})
    assert compute(settle_spec(tolerance=0.25), d) == pytest.approx(1.0, abs=1e-9)
    assert compute(settle_spec(tolerance=0.5), d) == 0.0
    assert compute(settle_spec(tolerance=0.2), d) is None


# --------------------------------------------------------------------------- lag

PERIOD = 20.0
W = 2.0 * math.pi / PERIOD


@pytest.fixture
def sine_time():
    return grid(60.0)


@pytest.mark.parametrize("delay", [0.0, 0.037, -0.05, 0.005, 0.25])
def test_cross_correlation_lag_recovers_the_delay(sine_time, delay):
    t = sine_time
    ref = np.sin(W * t)
    sig = 0.7 * np.sin(W * (t - delay)) + 0.3  # scaled and offset: the means are removed
    lag = cross_correlation_lag(t, sig, ref, [10.0, 10.0 + 2 * PERIOD], 0.5)
    assert abs(lag - delay) < 1e-3


def test_cross_correlation_lag_is_limited_to_max_lag(sine_time):
    t = sine_time
    lag = cross_correlation_lag(t, np.sin(W * (t - 0.3)), np.sin(W * t), [10.0, 50.0], 0.1)
    assert abs(lag) <= 0.1 + 1e-12
    assert lag == pytest.approx(0.1, abs=1e-9)  # the edge of the search range


def test_cross_correlation_lag_with_window_at_the_start_of_the_data(sine_time):
    t = sine_time
    lag = cross_correlation_lag(t, np.sin(W * (t - 0.037)), np.sin(W * t), [0.0, 40.0], 0.5)
    assert abs(lag - 0.037) < 1e-3


def lag_spec(**kw):
    spec = {"kind": "lag", "signal": "c.s", "reference": "c.r", "window": [10.0, 50.0],
            "max_lag": 0.5}
    spec.update(kw)
    return spec


@pytest.mark.parametrize("delay, reference_delay", [(0.05, 0.01), (0.037, 0.02), (-0.05, 0.01),
                                                    (0.0, 0.0)])
def test_lag_metric_adds_reference_delay(sine_time, delay, reference_delay):
    t = sine_time
    # the recorded reference is reference_delay late against the instant it describes
    d = data(t, **{"c.s": np.sin(W * (t - delay)), "c.r": np.sin(W * (t - reference_delay))})
    got = compute(lag_spec(reference_delay=reference_delay), d)
    assert abs(got - delay) < 1e-3
    without = compute(lag_spec(), d)
    assert abs(without - (delay - reference_delay)) < 1e-3


# --------------------------------------------------------------------------- check_spec

RECORDED = {"c.a", "c.b", "c.r"}


@pytest.fixture
def chk(tmp_path):
    return InputChecker(tmp_path / "scn.toml")


def refused(spec, chk, recorded=RECORDED, key="metrics[3]"):
    with pytest.raises(ScenarioError) as info:
        check_spec(spec, key, recorded, chk)
    err = info.value
    assert str(chk.path) in str(err)
    return err


def test_check_spec_accepts_each_kind(chk):
    good = [
        {"name": "m1", "kind": "max_abs", "signals": ["c.a"], "window": [0, 1]},
        {"name": "m2", "kind": "rms", "signals": ["c.a", "c.b"], "window": [0.0, 1.0]},
        {"name": "m3", "kind": "mean", "signals": ["c.b"], "window": [0.5, 1.0]},
        {"name": "m4", "kind": "settling_time", "signals": ["c.a"], "reference": "c.r",
         "since": 0.0, "tolerance": 0.1, "window": [0.0, 1.0], "relative": True},
        {"name": "m5", "kind": "settling_time", "signals": ["c.a", "c.b"], "reference": 1.0,
         "since": 0.0, "tolerance": 0.1, "window": [0.0, 1.0]},
        {"name": "m6", "kind": "lag", "signal": "c.a", "reference": "c.r", "window": [0.0, 1.0],
         "max_lag": 0.2, "reference_delay": 0.01},
    ]
    for spec in good:
        out = check_spec(spec, "metrics[0]", RECORDED, chk)
        assert out == spec and out is not spec


def test_check_spec_unknown_kind_names_the_key(chk):
    err = refused({"name": "x", "kind": "median", "signals": ["c.a"], "window": [0, 1]}, chk)
    assert err.key == "metrics[3].kind"
    assert "median" in str(err) and "max_abs" in str(err)


def test_check_spec_unknown_key_names_the_key(chk):
    err = refused({"name": "x", "kind": "max_abs", "signals": ["c.a"], "window": [0, 1],
                   "windows": [0, 1]}, chk)
    assert err.key == "metrics[3].windows"
    assert "unknown key" in str(err)


def test_check_spec_key_of_another_kind_is_refused(chk):
    err = refused({"name": "x", "kind": "max_abs", "signals": ["c.a"], "window": [0, 1],
                   "max_lag": 0.1}, chk)
    assert err.key == "metrics[3].max_lag"


@pytest.mark.parametrize("spec, missing", [
    ({"kind": "max_abs", "signals": ["c.a"], "window": [0, 1]}, "name"),
    ({"name": "x", "signals": ["c.a"], "window": [0, 1]}, "kind"),
    ({"name": "x", "kind": "max_abs", "window": [0, 1]}, "signals"),
    ({"name": "x", "kind": "rms", "signals": ["c.a"]}, "window"),
    ({"name": "x", "kind": "lag", "signal": "c.a", "reference": "c.r", "window": [0, 1]}, "max_lag"),
    ({"name": "x", "kind": "settling_time", "signals": ["c.a"], "reference": 1.0, "since": 0.0,
      "window": [0, 1]}, "tolerance"),
])
def test_check_spec_missing_key_names_the_key(chk, spec, missing):
    err = refused(spec, chk)
    assert err.key == f"metrics[3].{missing}"
    assert "missing" in str(err)


@pytest.mark.parametrize("spec, key", [
    ({"name": "x", "kind": "max_abs", "signals": ["c.a", "c.zz"], "window": [0, 1]}, "signals"),
    ({"name": "x", "kind": "lag", "signal": "c.zz", "reference": "c.r", "window": [0, 1],
      "max_lag": 0.1}, "signal"),
    ({"name": "x", "kind": "lag", "signal": "c.a", "reference": "c.zz", "window": [0, 1],
      "max_lag": 0.1}, "reference"),
    ({"name": "x", "kind": "settling_time", "signals": ["c.a"], "reference": ["c.zz"],
      "since": 0.0, "tolerance": 0.1, "window": [0, 1]}, "reference"),
])
def test_check_spec_unrecorded_signal_names_the_key(chk, spec, key):
    err = refused(spec, chk)
    assert err.key == f"metrics[3].{key}"
    assert "c.zz" in str(err) and "not recorded" in str(err)


@pytest.mark.parametrize("window", [[1.0, 1.0], [2.0, 1.0], [0.0], [0.0, 1.0, 2.0], 5.0,
                                    ["a", 1.0], [0.0, float("nan")], [True, 2.0]])
def test_check_spec_bad_window_names_the_key(chk, window):
    err = refused({"name": "x", "kind": "max_abs", "signals": ["c.a"], "window": window}, chk)
    assert err.key == "metrics[3].window"


@pytest.mark.parametrize("key, value", [("tolerance", -0.1), ("since", -1.0), ("tolerance", "small"),
                                        ("relative", "yes")])
def test_check_spec_bad_settling_values_name_the_key(chk, key, value):
    spec = {"name": "x", "kind": "settling_time", "signals": ["c.a"], "reference": 1.0,
            "since": 0.0, "tolerance": 0.1, "window": [0, 1], key: value}
    err = refused(spec, chk)
    assert err.key == f"metrics[3].{key}"


def test_check_spec_one_reference_per_signal(chk):
    err = refused({"name": "x", "kind": "settling_time", "signals": ["c.a", "c.b"],
                   "reference": ["c.r"], "since": 0.0, "tolerance": 0.1, "window": [0, 1]}, chk)
    assert err.key == "metrics[3].reference"


def test_check_spec_kind_must_be_a_string(chk):
    err = refused({"name": "x", "kind": 3, "signals": ["c.a"], "window": [0, 1]}, chk)
    assert err.key == "metrics[3].kind"


# --------------------------------------------------------------------------- regressions
# Regressions of defects found while writing these tests (fixed in cosim.outputs.metrics).

def test_settling_time_since_after_the_window_is_refused_or_none(step_response, chk):
    spec = {"name": "x", **settle_spec(since=12.0, window=[0.0, 5.0])}
    try:
        check_spec(spec, "metrics[0]", {"c.y"}, chk)
    except ScenarioError as err:  # a fix may refuse it up front ...
        assert err.key in ("metrics[0].since", "metrics[0].window")
        return
    assert compute(spec, step_response) is None  # ... or give None like an empty window


@pytest.mark.filterwarnings("ignore:Mean of empty slice:RuntimeWarning",
                            "ignore:invalid value encountered:RuntimeWarning")
def test_lag_on_a_one_sample_window_does_not_raise(sine_time):
    d = data(sine_time, **{"c.s": np.sin(W * sine_time), "c.r": np.sin(W * sine_time)})
    got = compute(lag_spec(window=[10.0, 10.005]), d)
    assert got is None or np.isfinite(got)
