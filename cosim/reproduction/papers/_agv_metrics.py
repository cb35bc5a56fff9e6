"""Metric kinds of paper A (AGV): estimation-error RMS, error convergence time, peak-to-peak
(registered with :func:`cosim.outputs.metrics.register_kind`; the scenarios under ``scenarios/agv/`` use them).

error_rms
    ``sqrt(mean_{t in window} (s_i(t) - r_i(t))^2)`` for each pair of ``signals`` (the
    estimates) and ``reference`` (the true values, a list of the same length); a list, or a
    number for one pair.
error_convergence_time
    Time from ``since`` until every error ``|s_i - r_i|`` stays within ``fraction``
    (default 0.05) of its own peak ``max_{[since, window end]} |s_i - r_i|`` to the end of
    ``window``: "until every estimation error stays within 5 % of its peak". ``None`` if an
    error never settles (an error that is identically zero counts as settled).
peak_to_peak
    ``max_i (max_{window} s_i - min_{window} s_i)`` over ``signals``: e.g. how far an
    observer pole moves.
rise_time
    ``signals = [s]``, ``since``, ``window``: time from ``since`` until ``s`` first reaches
    90 % of its mean over the last 10 % of the window (its own final value, so that a
    P loop's steady-state error does not count); ``None`` if it never does.
"""
from __future__ import annotations

import numpy as np

from ...outputs.metrics import _one_or_list, _window, register_kind


def _pairs(spec):
    refs = spec["reference"]
    return list(zip(spec["signals"], refs))


def _check_pairs(spec, key, chk):
    ref = spec.get("reference")
    if not isinstance(ref, list) or len(ref) != len(spec["signals"]):
        chk.fail(f"{key}.reference", "expected a list of recorded signals, one per entry of signals")


def _check_convergence(spec, key, chk):
    _check_pairs(spec, key, chk)
    if "fraction" in spec:
        f = chk.number(spec["fraction"], f"{key}.fraction")
        if not 0.0 < f < 1.0:
            chk.fail(f"{key}.fraction", f"expected a number in (0, 1), got {f!r}")


def error_rms(spec, data):
    sel = _window(data, spec["window"])
    if not np.any(sel):
        return None
    return _one_or_list(np.sqrt(np.mean((data[s][sel] - data[r][sel]) ** 2)) for s, r in _pairs(spec))


def error_convergence_time(spec, data):
    t = data["time"]
    sel = _window(data, spec["window"]) & (t >= spec["since"] - 1e-9)
    if not np.any(sel):
        return None
    ts = t[sel]
    frac = spec.get("fraction", 0.05)
    inside = np.ones(ts.shape, dtype=bool)
    for s, r in _pairs(spec):
        err = np.abs(data[s][sel] - data[r][sel])
        peak = float(np.max(err))
        inside &= err <= frac * peak
    if not inside[-1]:
        return None
    outside = np.nonzero(~inside)[0]
    first = 0 if outside.size == 0 else outside[-1] + 1
    return float(ts[first] - spec["since"])


def peak_to_peak(spec, data):
    sel = _window(data, spec["window"])
    if not np.any(sel):
        return None
    return float(max(np.max(data[s][sel]) - np.min(data[s][sel]) for s in spec["signals"]))


register_kind("error_rms", required={"signals", "reference", "window"}, compute=error_rms,
              check=_check_pairs)
register_kind("error_convergence_time", required={"signals", "reference", "since", "window"},
              optional={"fraction"}, compute=error_convergence_time, check=_check_convergence)
register_kind("peak_to_peak", required={"signals", "window"}, compute=peak_to_peak)


def rise_time(spec, data):
    t = data["time"]
    sel = _window(data, spec["window"])
    s = data[spec["signals"][0]]
    w0, w1 = spec["window"]
    final = float(np.mean(s[sel & (t >= w1 - 0.1 * (w1 - w0))]))
    after = sel & (t >= spec["since"] - 1e-9) & (np.abs(s) >= 0.9 * abs(final))
    return float(t[after][0] - spec["since"]) if np.any(after) and final != 0.0 else None


register_kind("rise_time", required={"signals", "since", "window"}, compute=rise_time)
