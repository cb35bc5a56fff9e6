"""cosim.outputs.checks.evaluate on hand-made runs: each kind passes inside its bound, fails outside
it (and on NaN, a missing metric value or an incomplete run), and says what it measured."""
from __future__ import annotations

import numpy as np
import pytest

from cosim.outputs.checks import evaluate
from cosim.outputs.results import RunResult


def _result(metrics=None, completed=True, **signals):
    """A RunResult with time 0, 0.1, ..., 1.0 s and the given signals."""
    t = np.linspace(0.0, 1.0, 11)
    names = ["time", *signals]
    data = np.zeros(t.size, dtype=[(n, "f8") for n in names])
    data["time"] = t
    for name, values in signals.items():
        data[name] = values(t) if callable(values) else values
    return RunResult(None, "gauss-seidel", data, {}, completed, t.size - 1, 0.0,
                     error=None if completed else "run stopped at t = 0.5 s", metrics=metrics or {})


def _metric(name, lo=None, hi=None, window=(0.0, 1.0)):
    return {"kind": "metric", "name": name, "metric": name, "min": lo, "max": hi, "window": list(window)}


def _signal(signals, lo=None, hi=None, window=(0.0, 1.0)):
    return {"kind": "signal", "name": "s", "signals": signals, "min": lo, "max": hi, "window": list(window)}


def _settling(within, reference=1.0, percent=None, tolerance=None, since=0.0, window=(0.0, 1.0)):
    spec = {"kind": "settling", "name": "s", "signals": ["y"], "reference": reference, "min": None,
            "max": None, "settles_within": within, "since": since, "window": list(window)}
    spec.update({"percent": percent} if percent is not None else {"tolerance": tolerance})
    return spec


def _step(t):
    """1 - exp(-5 t): within 5 % of 1 from t = ln(20)/5 = 0.599 s (sampled: 0.6 s)."""
    return 1.0 - np.exp(-5.0 * t)


@pytest.mark.parametrize("spec, metrics, passed", [
    (_metric("e", hi=0.002), {"e": 0.001}, True),
    (_metric("e", hi=0.002), {"e": 0.003}, False),
    (_metric("e", lo=1.0, hi=2.0), {"e": 1.0}, True),
    (_metric("e", lo=1.0), {"e": 0.5}, False),
    (_metric("e", hi=1.0), {"e": [0.5, 0.9]}, True),
    (_metric("e", hi=1.0), {"e": [0.5, 1.1]}, False),
    (_metric("e", hi=1.0), {"e": None}, False),
    (_metric("e", hi=1.0), {"e": float("nan")}, False),
])
def test_metric_bound(spec, metrics, passed):
    assert evaluate(spec, _result(metrics)).passed is passed


@pytest.mark.parametrize("spec, passed", [
    (_signal(["u"], -1.0, 1.0), True),
    (_signal(["u"], -0.5, 0.5), False),
    (_signal(["u"], -0.5, 0.5, window=(0.0, 0.4)), True),   # u = t - 0.2 reaches 0.8 at t = 1
    (_signal(["u", "v"], hi=0.9), False),                   # v = 1 everywhere
    (_signal(["u"], lo=-0.2), True),
])
def test_signal_bound(spec, passed):
    assert evaluate(spec, _result(u=lambda t: t - 0.2, v=1.0)).passed is passed


def test_a_nan_sample_fails_a_signal_bound_and_is_named():
    u = np.zeros(11)
    u[3] = np.nan
    outcome = evaluate(_signal(["u"], -1.0, 1.0), _result(u=u))
    assert not outcome.passed
    assert "nan (u at t = 0.3 s)" in outcome.measured


def test_signal_bound_names_the_extremes():
    outcome = evaluate(_signal(["u", "v"], -1.0, 0.5), _result(u=lambda t: t - 0.2, v=0.0))
    assert outcome.measured == "min -0.2 (u at t = 0 s), max 0.8 (u at t = 1 s)"
    assert outcome.bound == "-1 <= value <= 0.5"
    assert outcome.window == "[0, 1] s"


@pytest.mark.parametrize("spec, passed", [
    (_settling(0.7, percent=5.0), True),     # settles at 0.6 s
    (_settling(0.5, percent=5.0), False),
    (_settling(0.7, tolerance=0.05), True),  # the same band, absolute
    (_settling(0.7, percent=1.0), False),    # 1 - exp(-5) = 0.9933: outside +-1 % at 1 s
    (_settling(0.35, percent=5.0, since=0.3), True),
])
def test_settling(spec, passed):
    assert evaluate(spec, _result(y=_step)).passed is passed


def test_settling_against_a_recorded_reference():
    spec = _settling(0.7, reference=["r"], percent=5.0)
    assert evaluate(spec, _result(y=lambda t: 2 * _step(t), r=2.0)).passed
    assert not evaluate(spec, _result(y=lambda t: 2 * _step(t), r=3.0)).passed


def test_settling_says_what_it_measured():
    outcome = evaluate(_settling(0.5, percent=5.0), _result(y=_step))
    assert outcome.measured == "settling time 0.6 s"
    assert outcome.bound == "settles within 0.5 s to +-5 % of |reference|"


@pytest.mark.parametrize("spec", [_metric("e", hi=1.0), _signal(["u"], -1.0, 1.0), _settling(1.0, percent=5.0)])
def test_every_check_fails_on_an_incomplete_run(spec):
    outcome = evaluate(spec, _result({"e": 0.0}, completed=False, u=0.0, y=1.0))
    assert not outcome.passed
    assert "did not complete: run stopped at t = 0.5 s" in outcome.measured
