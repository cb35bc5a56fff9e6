"""Metrics computed from recorded signals.

A scenario lists metrics as ``[[metrics]]`` tables with a ``name``, a ``kind`` and the
keys of that kind; :func:`compute` evaluates one on a result's structured array
(field ``time`` plus one field per recorded ``component.variable``).

Kinds
-----
Every list of ``signals`` is non-empty; a vector name in it stands for its recorded
elements (``"plant.xi_true"`` is ``"plant.xi_true[1]", "plant.xi_true[2]", ...``).

max_abs
    ``max_{t in window} max_i |s_i(t)|`` over ``signals``.
rms
    ``sqrt(mean_{t in window} s_i(t)^2)`` per signal (a list, or a number for one signal).
mean
    ``mean_{t in window} s_i(t)`` per signal (a list, or a number for one signal).
settling_time
    Time from ``since`` until every signal stays within ``tolerance`` of its
    ``reference`` (a number or a recorded signal of the same length) to the end of
    ``window``; relative to ``|reference|`` when ``relative = true``. ``None`` when the
    signals never settle (:func:`null_reason` says which signal, where and by how much).
lag
    Delay of ``signal`` behind ``reference`` in s, from the peak of their
    cross-correlation over ``window`` (means removed, the signal shifted against a fixed
    reference window: see :func:`cross_correlation_lag`),
    refined to a fraction of the sample period by fitting a parabola through the peak and
    its neighbours; searched within ``[-max_lag, max_lag]``. ``reference_delay`` (s) is
    how much later the recorded reference is than the instant it describes (a sampled
    controller's output recorded at ``t_k`` holds the sample taken at ``t_{k-1}``: one
    controller step); it is added back to the reference's time stamps. Choose a window of
    whole periods for a periodic reference.
"""
from __future__ import annotations

import math

import numpy as np

_KINDS = {
    "max_abs": ({"signals", "window"}, set()),
    "rms": ({"signals", "window"}, set()),
    "mean": ({"signals", "window"}, set()),
    "settling_time": ({"signals", "reference", "since", "tolerance", "window"}, {"relative"}),
    "lag": ({"signal", "reference", "window", "max_lag"}, {"reference_delay"}),
}


_CUSTOM = {}


def register_kind(kind, *, required, optional=(), compute, check=None):
    """Add a metric kind (used by the modules of :mod:`cosim.reproduction.papers`).

    Parameters
    ----------
    kind : str
        The ``kind`` value in scenario files.
    required, optional : iterable of str
        Its keys besides ``name`` and ``kind``. The common keys (``signals``, ``signal``,
        ``reference``, ``window``, ...) are checked as for the built-in kinds.
    compute : callable
        ``compute(spec, data) -> value`` on the structured array of a run.
    check : callable, optional
        ``check(spec, key, chk)`` for the kind's own keys; raise with ``chk.fail(key, ...)``.
    """
    _KINDS[kind] = (set(required), set(optional))
    _CUSTOM[kind] = (compute, check)


def check_spec(spec, key, recorded, chk, *, start=None, stop=None):
    """Check one ``[[metrics]]`` table; returns it (a plain dict).

    Parameters
    ----------
    spec : dict
        The table.
    key : str
        Its key in errors (``metrics[i]``).
    recorded : set of str
        The recorded signals (``component.variable``).
    chk : cosim.engine.scenario.InputChecker
        Raises the :class:`~cosim.errors.ScenarioError`.
    start, stop : float, optional
        The run's start and stop time (s). When given, the times of the spec must lie
        within ``[start, stop]``: both ends of ``window`` and ``since``. (``max_lag`` and
        ``reference_delay`` are durations, ``tolerance`` is no time.)

    The ``name`` must be a file name (:meth:`~cosim.engine.scenario.InputChecker.path_name`): a sweep
    plots each metric into ``<name>.png``. A list of signals (``signals``, a list
    ``reference``) must not be empty and may name a recorded vector: it stands for its
    recorded elements, in order, as in ``[recording]`` and ``[[figures]]`` (the returned
    spec holds the expanded lists). A key that takes one signal (``signal``, a
    ``reference`` given as a string) must name a scalar: ``'plant.xi_true[1]'``, not the
    vector ``'plant.xi_true'``. A ``settling_time`` needs a positive ``tolerance``.
    """
    chk.keys(spec, {"name", "kind"} | set().union(*(r | o for r, o in _KINDS.values())), key,
             required=("name", "kind"))
    chk.path_name(spec["name"], f"{key}.name")
    kind = chk.string(spec["kind"], f"{key}.kind")
    if kind not in _KINDS:
        chk.fail(f"{key}.kind", f"expected one of {', '.join(sorted(_KINDS))}, got {kind!r}")
    required, optional = _KINDS[kind]
    chk.keys(spec, {"name", "kind"} | required | optional, key, required=tuple(sorted(required)))
    run = None if start is None or stop is None else (float(start), float(stop))

    def in_run(t):
        eps = 1e-9 * max(1.0, abs(run[1]))
        return run[0] - eps <= t <= run[1] + eps

    def elements(name):
        """``name`` itself if recorded, else the recorded elements of the vector ``name``."""
        if name in recorded:
            return [name]
        head = name + "["
        found = [r for r in recorded if r.startswith(head) and r.endswith("]")
                 and r[len(head):-1].isdigit()]
        return sorted(found, key=lambda r: int(r[len(head):-1]))

    def signal_list(names, k):
        """A non-empty list of recorded signals, vector names expanded to their elements."""
        chk.string_list(names, k)
        if not names:
            chk.fail(k, "expected at least one signal")
        out = []
        for name in names:
            elems = elements(name)
            if not elems:
                chk.fail(k, f"expected a recorded signal, '{name}' is not recorded")
            out += elems
        return out

    def scalar(name, k):
        """One recorded scalar signal."""
        chk.string(name, k)
        elems = elements(name)
        if not elems:
            chk.fail(k, f"expected a recorded signal, '{name}' is not recorded")
        if elems != [name]:
            chk.fail(k, f"expected a recorded scalar signal, '{name}' is a vector: name its "
                        f"elements, e.g. '{elems[0]}'")
        return name

    out = dict(spec)
    if "signals" in spec:
        out["signals"] = signal_list(spec["signals"], f"{key}.signals")
    if "signal" in spec:
        scalar(spec["signal"], f"{key}.signal")
    if "reference" in spec:
        ref = spec["reference"]
        if isinstance(ref, str) or kind == "lag":  # lag: one recorded signal
            scalar(ref, f"{key}.reference")
        elif isinstance(ref, list):
            out["reference"] = signal_list(ref, f"{key}.reference")
            if kind == "settling_time" and len(out["reference"]) != len(out["signals"]):
                chk.fail(f"{key}.reference", f"expected one reference per signal ({len(out['signals'])}), "
                                             f"got {len(out['reference'])}")
        else:
            chk.number(ref, f"{key}.reference")
    if "window" in spec:
        w = spec["window"]
        if not (isinstance(w, list) and len(w) == 2):
            chk.fail(f"{key}.window", "expected [t_start, t_end]")
        t0, t1 = (chk.number(v, f"{key}.window") for v in w)
        if t1 <= t0:
            chk.fail(f"{key}.window", f"expected t_end > t_start, got {w}")
        if run is not None and not (in_run(t0) and in_run(t1)):
            chk.fail(f"{key}.window", f"expected a window within the run [{run[0]:g}, {run[1]:g}] s, "
                                      f"got [{t0:g}, {t1:g}]")
    for k in ("since", "tolerance", "max_lag", "reference_delay"):
        if k in spec:
            chk.number(spec[k], f"{key}.{k}", nonnegative=True)
    if kind == "settling_time":  # within 0 of the reference: a signal that never settles
        chk.number(spec["tolerance"], f"{key}.tolerance", positive=True)
    if "since" in spec and run is not None and not in_run(float(spec["since"])):
        chk.fail(f"{key}.since", f"expected a time within the run [{run[0]:g}, {run[1]:g}] s, "
                                 f"got {float(spec['since']):g}")
    if "relative" in spec and not isinstance(spec["relative"], bool):
        chk.fail(f"{key}.relative", "expected true or false")
    if "since" in spec and "window" in spec and not (
            float(spec["window"][0]) <= float(spec["since"]) <= float(spec["window"][1])):
        chk.fail(f"{key}.since", f"expected a time within the window {spec['window']}, got {spec['since']}")
    if kind in _CUSTOM and _CUSTOM[kind][1] is not None:
        _CUSTOM[kind][1](out, key, chk)
    return out


def _window(data, window):
    t = data["time"]
    return (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)


def _one_or_list(values):
    values = [float(v) for v in values]
    return values[0] if len(values) == 1 else values


def compute(spec, data):
    """Evaluate the metric ``spec`` on the structured array ``data``."""
    kind = spec["kind"]
    if kind in _CUSTOM:
        return _CUSTOM[kind][0](spec, data)
    sel = _window(data, spec["window"])
    if not np.any(sel):
        return None
    if kind == "max_abs":
        return float(max(np.max(np.abs(data[s][sel])) for s in spec["signals"]))
    if kind == "rms":
        return _one_or_list(np.sqrt(np.mean(data[s][sel] ** 2)) for s in spec["signals"])
    if kind == "mean":
        return _one_or_list(np.mean(data[s][sel]) for s in spec["signals"])
    if kind == "settling_time":
        return settling_time(data, spec)
    if kind == "lag":
        lag = cross_correlation_lag(data["time"], data[spec["signal"]], data[spec["reference"]],
                                    spec["window"], spec["max_lag"])
        return None if lag is None else lag + spec.get("reference_delay", 0.0)
    raise ValueError(f"unknown metric kind {kind!r}")


def null_reason(spec, data, value=None):
    """Why the metric ``spec`` has no value (``null`` in ``metrics.json``) on ``data``: one
    line, e.g. that a settling time's signal is still outside its band at the window's end.
    ``value`` is what :func:`compute` returned (``None``, or a number that is not finite)."""
    if isinstance(value, float) and not math.isfinite(value):
        return f"its value is {value} (a recorded signal in its window is not finite)"
    kind = spec["kind"]
    if "window" in spec and not np.any(_window(data, spec["window"])):
        return f"no recorded sample in its window {list(spec['window'])} s"
    if kind == "settling_time":
        return _unsettled(data, spec)
    if kind == "lag":
        return f"fewer than 3 recorded samples in its window {list(spec['window'])} s"
    return f"its kind {kind!r} gives no value for this run"


def _unsettled(data, spec):
    """Why :func:`settling_time` is ``None``: the first signal outside its band at the end."""
    t = data["time"]
    sel = _window(data, spec["window"]) & (t >= spec["since"] - 1e-9)
    if not np.any(sel):
        return f"no recorded sample in its window {list(spec['window'])} s from since = {spec['since']:g} s"
    refs = spec["reference"] if isinstance(spec["reference"], list) else [spec["reference"]] * len(spec["signals"])
    last = np.nonzero(sel)[0][-1]
    for s, r in zip(spec["signals"], refs):
        ref = float(data[r][last]) if isinstance(r, str) else float(r)
        tol = spec["tolerance"] * (abs(ref) if spec.get("relative", False) else 1.0)
        got = float(data[s][last])
        if not abs(got - ref) <= tol:
            band = f"{spec['tolerance'] * 100:g} % of |{ref:g}|" if spec.get("relative", False) else f"{tol:g}"
            return (f"{s} never settles within the band {ref:g} +- {band} before the window's end "
                    f"{float(t[last]):g} s: it is {got:.6g} there (off by {abs(got - ref):.3g})")
    return "the signals do not settle within their band by the window's end"


def settling_time(data, spec):
    """Time after ``since`` from which all signals stay within tolerance of the reference."""
    t = data["time"]
    sel = _window(data, spec["window"]) & (t >= spec["since"] - 1e-9)
    ts = t[sel]
    if ts.size == 0:
        return None
    refs = spec["reference"]
    if not isinstance(refs, list):
        refs = [refs] * len(spec["signals"])
    inside = np.ones(ts.shape, dtype=bool)
    for s, r in zip(spec["signals"], refs):
        ref = data[r][sel] if isinstance(r, str) else np.full(ts.shape, float(r))
        tol = spec["tolerance"] * (np.abs(ref) if spec.get("relative", False) else 1.0)
        inside &= np.abs(data[s][sel] - ref) <= tol
    if not inside[-1]:
        return None
    outside = np.nonzero(~inside)[0]
    first = 0 if outside.size == 0 else outside[-1] + 1
    return float(ts[first] - spec["since"])


def cross_correlation_lag(t, signal, reference, window, max_lag):
    r"""Delay of ``signal`` behind ``reference`` (both sampled at the times ``t``).

    With the reference taken over ``window`` (indices :math:`n \in W`) and the signal
    shifted by :math:`k` samples, the lag maximises

    .. math:: c(k) = \sum_{n\in W} (s_{n+k} - \bar s)(r_n - \bar r),
              \qquad |k\,T| \le \text{max\_lag},

    so every :math:`c(k)` sums the same number of products (the signal is read up to
    ``max_lag`` outside the window, as far as it was recorded); for a sinusoid over whole
    periods :math:`c(k)` is then exactly a cosine of :math:`kT`. A parabola through
    :math:`c(k^*-1), c(k^*), c(k^*+1)` gives the fraction of a sample. Positive means the
    signal lags the reference.
    """
    t = np.asarray(t)
    idx = np.nonzero((t >= window[0] - 1e-9) & (t <= window[1] + 1e-9))[0]
    if idx.size < 3:
        return None
    i0, i1 = int(idx[0]), int(idx[-1]) + 1
    dt = float(np.median(np.diff(t[i0:i1])))
    kmax = max(1, int(math.floor(max_lag / dt + 1e-9)))
    lo, hi = max(-kmax, -i0), min(kmax, len(t) - i1)
    r = reference[i0:i1] - reference[i0:i1].mean()
    s_mean = signal[i0:i1].mean()
    ks = np.arange(lo, hi + 1)
    c = np.array([np.dot(signal[i0 + k:i1 + k] - s_mean, r) for k in ks])
    i = int(np.argmax(c))
    frac = 0.0
    if 0 < i < len(c) - 1:
        denom = c[i - 1] - 2 * c[i] + c[i + 1]
        if denom != 0:
            frac = 0.5 * (c[i - 1] - c[i + 1]) / denom
    return float((ks[i] + frac) * dt)


def _load_kind_modules():
    """Import the modules of ``cosim/reproduction/papers/``: each registers its kinds with
    :func:`register_kind`."""
    import importlib
    import pkgutil
    from pathlib import Path

    for info in pkgutil.iter_modules([str(Path(__file__).parents[1] / "reproduction" / "papers")]):
        importlib.import_module(f"cosim.reproduction.papers.{info.name}")


_load_kind_modules()
