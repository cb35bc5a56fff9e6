"""Checks: bounds a scenario states on its own run, in ``[[checks]]`` tables.

A check is read with :func:`check_spec` (called by :func:`cosim.engine.scenario.load_scenario`)
and evaluated on a finished run with :func:`evaluate`; ``pytest --cosim-scenarios DIR``
(:mod:`cosim.pytest_plugin`) makes each check a test item. Every check fails on a run that
did not complete (a fault or an interruption), whatever its bound.

Kinds
-----
A table's keys say which kind it is. Signal lists are as in ``[[metrics]]``: non-empty,
recorded, a vector name standing for its recorded elements. ``min`` and ``max`` are
optional, at least one is given, and ``min <= max``. A NaN never lies within a bound.

metric bound: ``metric``, ``min``, ``max``
    Passes when ``min <= m <= max`` for the value ``m`` of the ``[[metrics]]`` entry named
    ``metric`` (for a list-valued metric: every element). A metric that has no value
    (``None``: e.g. a ``settling_time`` that never settles) fails.
signal bound: ``signals``, ``window``, ``min``, ``max``
    Passes when ``min <= s_i(t) <= max`` for every listed signal ``s_i`` at every recorded
    time ``t`` in ``window = [t0, t1]`` (default: the whole run).
settling: ``signals``, ``reference``, ``settles_within``, ``percent`` or ``tolerance``,
``since``, ``window``
    With the band ``b_i(t) = percent/100 * |r_i(t)|`` (``percent``) or ``b_i = tolerance``
    (an absolute band, in the signal's unit), the settling time is

    .. math:: T_s = \\min\\{\\tau \\ge t_s : |s_i(t) - r_i(t)| \\le b_i(t)
              \\ \\forall i,\\ \\forall t \\in [\\tau, t_1]\\} - t_s

    over the recorded times, with ``t_s = since`` (default: the run's start), ``t_1`` the
    end of ``window`` (default: the run's stop) and ``r_i`` the ``reference``: a number,
    or recorded signals, one per signal. Passes when ``T_s`` exists (the signals are in
    the band at ``t_1``) and ``T_s <= settles_within``; "settles within 3 s to +-5 %" is
    ``settles_within = 3.0, percent = 5.0``. Computed by :func:`cosim.outputs.metrics.settling_time`.

Every check has a ``name``, unique in its file (default: the metric's name, or the first
signal with ``_bounds`` or ``_settles``); it names the pytest item.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from . import metrics as _metrics

_BOUND_KEYS = {"min", "max"}
_METRIC_KEYS = {"name", "metric"} | _BOUND_KEYS
_SIGNAL_KEYS = {"name", "signals", "window"} | _BOUND_KEYS
_SETTLING_KEYS = {"name", "signals", "reference", "settles_within", "percent", "tolerance", "since",
                  "window"}
#: a check's name names a pytest item (``file.toml::name``)
_NAME_RE = re.compile(r"[A-Za-z0-9_.+\-\[\]]{1,100}")
#: the keys any check may have (an unknown key is refused naming these)
CHECK_KEYS = _METRIC_KEYS | _SIGNAL_KEYS | _SETTLING_KEYS


@dataclass(frozen=True)
class Outcome:
    """What one check found on one run.

    Attributes
    ----------
    passed : bool
    measured : str
        The measured value (for a signal bound: the extreme samples, with time and signal).
    bound : str
        The bound the check states.
    window : str
        The times the check looked at.
    """

    passed: bool
    measured: str
    bound: str
    window: str


def _kind(spec, key, chk):
    """``"metric"``, ``"settling"`` or ``"signal"``, from the table's keys."""
    if "metric" in spec:
        kind, allowed = "metric", _METRIC_KEYS
    elif "settles_within" in spec:
        kind, allowed = "settling", _SETTLING_KEYS
    elif "signals" in spec:
        kind, allowed = "signal", _SIGNAL_KEYS
    else:
        chk.keys(spec, CHECK_KEYS, key)
        chk.fail(key, "expected a check: a key 'metric' (metric bound), 'settles_within' "
                      "(settling) or 'signals' (signal bound)")
    for k in spec:
        if k not in allowed:
            what = f"not a key of a {kind} check" if k in CHECK_KEYS else "unknown key"
            chk.fail(f"{key}.{k}", f"{what} (expected one of: {', '.join(sorted(allowed))})")
    return kind


def _signal_list(names, key, recorded, chk):
    """Recorded signals, each vector name replaced by its recorded elements in order."""
    chk.string_list(names, key)
    if not names:
        chk.fail(key, "expected at least one signal")
    out = []
    for name in names:
        if name in recorded:
            out.append(name)
            continue
        head = name + "["
        elems = [r for r in recorded if r.startswith(head) and r.endswith("]") and r[len(head):-1].isdigit()]
        if not elems:
            chk.fail(key, f"expected a recorded signal, '{name}' is not recorded")
        out += sorted(elems, key=lambda r: int(r[len(head):-1]))
    return out


def _bounds(spec, key, chk, *, required):
    """``(min, max)`` of the check, ``None`` for a side it leaves open."""
    lo = None if "min" not in spec else chk.number(spec["min"], f"{key}.min")
    hi = None if "max" not in spec else chk.number(spec["max"], f"{key}.max")
    if required and lo is None and hi is None:
        chk.fail(key, "expected a bound: 'min', 'max' or both")
    if lo is not None and hi is not None and lo > hi:
        chk.fail(f"{key}.min", f"expected min <= max, got min = {lo:g} and max = {hi:g}")
    return lo, hi


def _time(value, key, start, stop, chk):
    t = chk.number(value, key)
    eps = 1e-9 * max(1.0, abs(stop))
    if not start - eps <= t <= stop + eps:
        chk.fail(key, f"expected a time within the run [{start:g}, {stop:g}] s, got {t:g}")
    return t


def _window(spec, key, start, stop, chk):
    """The ``[t0, t1]`` window within the run (default: the whole run)."""
    if "window" not in spec:
        return [start, stop]
    w = spec["window"]
    if not (isinstance(w, list) and len(w) == 2):
        chk.fail(f"{key}.window", "expected [t_start, t_end]")
    t0, t1 = (_time(v, f"{key}.window", start, stop, chk) for v in w)
    if t1 <= t0:
        chk.fail(f"{key}.window", f"expected t_end > t_start, got {w}")
    return [t0, t1]


def _reference(spec, key, signals, recorded, chk):
    """A number, or one recorded signal per signal."""
    ref = spec["reference"]
    if isinstance(ref, (list, str)):
        refs = _signal_list(ref if isinstance(ref, list) else [ref], f"{key}.reference", recorded, chk)
        if len(refs) != len(signals):
            chk.fail(f"{key}.reference", f"expected one reference per signal ({len(signals)}), got {len(refs)}")
        return refs
    return chk.number(ref, f"{key}.reference")


def _settling(spec, out, key, recorded, start, stop, chk):
    """The keys of a settling check, into ``out``."""
    chk.keys(spec, _SETTLING_KEYS, key, required=("signals", "reference", "settles_within"))
    if ("percent" in spec) == ("tolerance" in spec):
        chk.fail(key, "expected exactly one band: 'percent' (relative to |reference|) or "
                      "'tolerance' (absolute)")
    band = "percent" if "percent" in spec else "tolerance"
    out[band] = chk.number(spec[band], f"{key}.{band}", positive=True)
    out["reference"] = _reference(spec, key, out["signals"], recorded, chk)
    out["settles_within"] = chk.number(spec["settles_within"], f"{key}.settles_within", nonnegative=True)
    out["since"] = _time(spec.get("since", out["window"][0]), f"{key}.since", start, stop, chk)
    if not out["window"][0] <= out["since"] < out["window"][1]:
        chk.fail(f"{key}.since", f"expected a time in the window [{out['window'][0]:g}, "
                                 f"{out['window'][1]:g}) s, got {out['since']:g}")


def default_name(spec):
    """The name of a check that gives none: the metric, or the first signal + a suffix."""
    if "metric" in spec:
        return str(spec["metric"])
    first = spec["signals"][0] if isinstance(spec.get("signals"), list) and spec["signals"] else "signals"
    return f"{first}_{'settles' if 'settles_within' in spec else 'bounds'}"


def _name(spec, key, chk):
    name = chk.string(spec.get("name", default_name(spec)), f"{key}.name")
    if not _NAME_RE.fullmatch(name):
        chk.fail(f"{key}.name", f"expected at most 100 letters, digits and '_.+-[]' (the name of a "
                                f"test item), got {name!r}")
    return name


def check_spec(spec, key, recorded, metrics, chk, *, start, stop):
    """Check one ``[[checks]]`` table; returns it as a plain dict with ``kind`` and ``name``.

    Parameters
    ----------
    spec : dict
        The table.
    key : str
        Its key in errors (``checks[i]``).
    recorded : set of str
        The recorded signals (``component.variable``).
    metrics : dict
        The scenario's ``[[metrics]]`` specs by name.
    chk : cosim.engine.scenario.InputChecker
        Raises the :class:`~cosim.errors.ScenarioError` naming the file and key.
    start, stop : float
        The run's start and stop time (s): every time of the check lies within them.
    """
    chk.table(spec, key)
    kind = _kind(spec, key, chk)
    out = {"kind": kind, "name": _name(spec, key, chk)}
    out["min"], out["max"] = _bounds(spec, key, chk, required=kind != "settling")
    if kind == "metric":
        name = chk.string(spec["metric"], f"{key}.metric")
        if name not in metrics:
            chk.fail(f"{key}.metric", f"expected a metric of this scenario "
                                      f"({', '.join(sorted(metrics)) or 'it has none'}), got {name!r}")
        out["metric"] = name
        out["window"] = metrics[name].get("window")
        return out
    out["signals"] = _signal_list(spec["signals"], f"{key}.signals", recorded, chk)
    out["window"] = _window(spec, key, start, stop, chk)
    if kind == "settling":
        _settling(spec, out, key, recorded, start, stop, chk)
    return out


def _show(value):
    return "None" if value is None else f"{value:.6g}"


def _bound_text(spec):
    lo, hi = spec["min"], spec["max"]
    if lo is not None and hi is not None:
        return f"{lo:g} <= value <= {hi:g}"
    return f"value >= {lo:g}" if lo is not None else f"value <= {hi:g}"


def _within(values, lo, hi):
    """Whether every value lies within ``[lo, hi]`` (NaN never does)."""
    values = np.asarray(values, dtype=float)
    ok = ~np.isnan(values)
    if lo is not None:
        ok &= values >= lo
    if hi is not None:
        ok &= values <= hi
    return bool(np.all(ok))


def _window_text(window):
    return "the metric's own" if window is None else f"[{window[0]:g}, {window[1]:g}] s"


def _metric_outcome(spec, result):
    value = result.metrics.get(spec["metric"])
    values = value if isinstance(value, list) else [value]
    passed = value is not None and None not in values and _within(values, spec["min"], spec["max"])
    shown = "[" + ", ".join(_show(v) for v in values) + "]" if isinstance(value, list) else _show(value)
    return Outcome(passed, f"{spec['metric']} = {shown}", _bound_text(spec), _window_text(spec["window"]))


def _selected(result, window):
    t = result.signals["time"]
    return (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)


def _extreme(result, sel, signals, pick):
    """``(value, signal, time)`` of the lowest (``pick = np.argmin``) or highest sample;
    a NaN sample is the extreme of either side."""
    t = result.signals["time"][sel]
    best = None
    for s in signals:
        x = np.asarray(result.signals[s][sel], dtype=float)
        nan = np.flatnonzero(np.isnan(x))
        if nan.size:
            return math.nan, s, float(t[nan[0]])
        i = int(pick(x))
        if best is None or (x[i] < best[0] if pick is np.argmin else x[i] > best[0]):
            best = (float(x[i]), s, float(t[i]))
    return best


def _signal_outcome(spec, result):
    sel = _selected(result, spec["window"])
    window = _window_text(spec["window"])
    if not np.any(sel):
        return Outcome(False, "no recorded sample in the window", _bound_text(spec), window)
    lo = _extreme(result, sel, spec["signals"], np.argmin)
    hi = _extreme(result, sel, spec["signals"], np.argmax)
    passed = all(_within(result.signals[s][sel], spec["min"], spec["max"]) for s in spec["signals"])
    measured = (f"min {_show(lo[0])} ({lo[1]} at t = {lo[2]:g} s), "
                f"max {_show(hi[0])} ({hi[1]} at t = {hi[2]:g} s)")
    return Outcome(passed, measured, _bound_text(spec), window)


def _settling_outcome(spec, result):
    relative = "percent" in spec
    metric = {"signals": spec["signals"], "reference": spec["reference"], "since": spec["since"],
              "window": spec["window"], "relative": relative,
              "tolerance": spec["percent"] / 100.0 if relative else spec["tolerance"]}
    data = result.signals.astype([(n, "f8") for n in result.signals.dtype.names])
    settled = _metrics.settling_time(data, metric)
    band = f"+-{spec['percent']:g} % of |reference|" if relative else f"+-{spec['tolerance']:g}"
    measured = (f"settling time {_show(settled)} s" if settled is not None
                else f"not settled: outside the band at t = {spec['window'][1]:g} s")
    passed = settled is not None and settled <= spec["settles_within"]
    return Outcome(passed, measured, f"settles within {spec['settles_within']:g} s to {band}",
                   f"from {spec['since']:g} s to {spec['window'][1]:g} s")


def evaluate(spec, result):
    """Evaluate the check ``spec`` (from :func:`check_spec`) on a run.

    Parameters
    ----------
    spec : dict
    result : cosim.outputs.results.RunResult

    Returns
    -------
    Outcome
        ``passed`` is false for a run that did not complete.
    """
    if not result.completed:
        return Outcome(False, f"the run did not complete: {result.error or result.ended_by}",
                       "a completed run", "the whole run")
    if spec["kind"] == "metric":
        return _metric_outcome(spec, result)
    if spec["kind"] == "signal":
        return _signal_outcome(spec, result)
    return _settling_outcome(spec, result)
