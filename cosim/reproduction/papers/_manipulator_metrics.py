r"""Path metrics of paper B (2-DOF manipulator): CPE, polar errors, saturation, control energy.

Pure numpy functions (tested on constructed paths) and the metric kinds that scenario
files use (registered with :func:`cosim.outputs.metrics.register_kind`).

Curvature Projection Error (paper section 6.3, eqs. 30-31)
---------------------------------------------------------
Every sample of the achieved path belongs to one of the four sides of the designed
rectangle; the CPE is the distance from the achieved point to the nearest point *of that
side* (the segment, end points included). The side of sample :math:`i` is the side on which
the designed point of the same sample lies (the paper: "both points ought to be located in
the same group"), so an arm that lags behind its trajectory into the next side is measured
against the side it should be on. :math:`CPE_{RMS} = \sqrt{\frac1N\sum_i CPE_i^2}`, reported
in mm as the paper does. The side comes from a recorded side signal (the trajectory FMU's
``side``: 1 bottom, 2 right, 3 top, 4 left) or, without one, from the designed point
itself (the side it is nearest to; at a corner the lower side number).

Polar errors (section 6.2, eqs. 28-29)
--------------------------------------
Around the pole :math:`(O_x, O_y)`: :math:`\rho = |p - O|`, :math:`\varphi =
\operatorname{atan2c}(y - O_y, x - O_x)` with a continuous (unwrapped) atan2, for the designed
and the achieved point; :math:`e_\rho = \rho_d - \rho`, :math:`e_\varphi = \varphi_d -
\varphi`. Both angles are unwrapped over the whole record (so continuity is kept from the
start even when a window is evaluated later) and the difference is shifted by the multiple
of :math:`2\pi` that puts its first sample in :math:`(-\pi, \pi]`. Positive :math:`e_\varphi`
means the arm lags behind the designed trajectory (counter-clockwise travel).

Saturation fraction
-------------------
Fraction of samples with :math:`|u| \ge u_{max} - \text{tolerance}` (default 12 V and 1e-6 V).

Metric kinds
------------
``cpe``
    ``signals = [x, y]`` (achieved), ``reference = [x_d, y_d]`` or ``[x_d, y_d, side]``,
    ``rectangle = [Ox, Oy, Rx, Ry]``, ``window``; optional ``statistic`` = ``"rms"``
    (default) or ``"max"``. In mm.
``polar_error``
    ``signals = [x, y]``, ``reference = [x_d, y_d]``, ``centre = [Ox, Oy]``, ``window``;
    optional ``component`` = ``"phi"`` (default, rad) or ``"rho"`` (m) and ``statistic`` =
    ``"range"`` (default: ``[min, max]``), ``"max_abs"``, ``"rms"``, ``"negative_fraction"``
    (the fraction of samples with :math:`e_\varphi < 0`: the arm ahead of its designed
    point) or ``"abs_correlation"`` (Pearson correlation of :math:`|e_\rho|` and
    :math:`|e_\varphi|`: do the phase-error peaks coincide with the modulus-error peaks).
``saturation_fraction``
    ``signals = [u]`` (one or more: the fraction over all of them), ``window``; optional
    ``limit`` (default 12) and ``tolerance`` (default 1e-6).
``point_distance``
    ``signals = [x, y]``, ``reference = [x_r, y_r]``, ``window``; optional ``statistic`` =
    ``"max"`` (default) or ``"rms"`` of :math:`|p - p_r|`, in mm (e.g. the reference
    trajectory of the IK against the designed one, paper Fig. 4).
``control_energy``
    ``signals = [u_1, ...]``, ``window``: :math:`\int \sum_i u_i^2\,dt` (V^2 s), the sum
    over the samples times their spacing (the inputs are held over each sample).
``error_crossings``
    ``signals = [s_1, ...]``, ``reference = [r_1, ...]``, ``deadband``, ``window``: the
    largest number, over the pairs, of crossings of :math:`e_i = r_i - s_i` from below
    ``-deadband`` to above ``+deadband`` or back (hysteresis: chatter inside the band does
    not count). An oscillating link crosses its reference often.
``eso_error_ratio``
    ``angle = [q_1, ...]``, ``u = [u_1, ...]``, ``f_hat = [f_1, ...]``, ``scale = [c_1, ...]``,
    ``b_hat = [b_1, ...]``, ``window``: for each joint the total disturbance the ESO
    estimates, :math:`f = \ddot{(c q)} - \hat b\,(u_{k-1} + u_k)/2` (second central
    difference of the controlled angle :math:`c q`), and the largest over the joints of
    :math:`\mathrm{RMS}(\hat f - f)/\mathrm{RMS}(f)`.
``step_overshoot``
    ``signals = [s_1, ...]``, ``step = [a_1, ...]`` (one step size per signal, the signal
    starting at 0), ``window``: :math:`\max_i (\max_t s_i(t) - a_i)/a_i` over the window,
    the largest relative overshoot (negative when a signal stays below its step). The
    paper's "not more than 10 % output signal overshoot" test of its tuning (Sec. 6.1).
"""
from __future__ import annotations

import numpy as np

from ...outputs.metrics import register_kind

__all__ = [
    "rectangle_sides",
    "nearest_side",
    "point_segment_distance",
    "curvature_projection_error",
    "cpe_rms_mm",
    "polar_errors",
    "saturation_fraction",
    "control_energy",
    "corner_mask",
]


def rectangle_sides(centre, size):
    """``{side: (x0, y0, x1, y1)}`` of the rectangle: 1 bottom, 2 right, 3 top, 4 left."""
    ox, oy = float(centre[0]), float(centre[1])
    hx, hy = 0.5 * float(size[0]), 0.5 * float(size[1])
    if not (hx > 0.0 and hy > 0.0):
        raise ValueError(f"size must be two positive side lengths, got {size!r}")
    x0, x1, y0, y1 = ox - hx, ox + hx, oy - hy, oy + hy
    return {1: (x0, y0, x1, y0), 2: (x1, y0, x1, y1), 3: (x1, y1, x0, y1), 4: (x0, y1, x0, y0)}


def point_segment_distance(px, py, seg):
    """Distance of the points ``(px, py)`` to the segment ``seg = (x0, y0, x1, y1)``."""
    px, py = np.asarray(px, dtype=float), np.asarray(py, dtype=float)
    x0, y0, x1, y1 = seg
    dx, dy = x1 - x0, y1 - y0
    L2 = dx * dx + dy * dy
    s = np.clip(((px - x0) * dx + (py - y0) * dy) / L2, 0.0, 1.0)
    return np.hypot(px - (x0 + s * dx), py - (y0 + s * dy))


def nearest_side(xd, yd, centre, size):
    """Side (1..4) each designed point is nearest to (ties: the lower side number)."""
    sides = rectangle_sides(centre, size)
    d = np.stack([point_segment_distance(xd, yd, sides[k]) for k in (1, 2, 3, 4)])
    return np.argmin(d, axis=0) + 1


def curvature_projection_error(x, y, side, centre, size):
    """CPE of each achieved point (m): distance to the segment of its ``side`` (1..4).

    Parameters
    ----------
    x, y : array_like
        Achieved end-effector path.
    side : array_like of int
        Side of each sample (from the designed point of the same sample).
    centre, size : (float, float)
        Rectangle centre :math:`(O_x, O_y)` and side lengths :math:`(R_x, R_y)`.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    side = np.rint(np.asarray(side, dtype=float)).astype(int)
    if x.shape != y.shape or side.shape != x.shape:
        raise ValueError(f"x, y and side must have the same shape, got {x.shape}, {y.shape}, {side.shape}")
    if side.size and (side.min() < 1 or side.max() > 4):
        raise ValueError("side must be 1, 2, 3 or 4")
    sides = rectangle_sides(centre, size)
    out = np.empty(x.shape)
    for k, seg in sides.items():
        sel = side == k
        if np.any(sel):
            out[sel] = point_segment_distance(x[sel], y[sel], seg)
    return out


def cpe_rms_mm(x, y, side, centre, size):
    """:math:`CPE_{RMS}` in mm (paper eq. 31); ``None`` for an empty record."""
    c = curvature_projection_error(x, y, side, centre, size)
    return float(1e3 * np.sqrt(np.mean(c * c))) if c.size else None


def polar_errors(x, y, xd, yd, centre):
    """``(e_rho, e_phi)`` arrays (m, rad) around ``centre`` (see module docstring)."""
    ox, oy = float(centre[0]), float(centre[1])
    x, y, xd, yd = (np.asarray(v, dtype=float) for v in (x, y, xd, yd))
    rho = np.hypot(x - ox, y - oy)
    rho_d = np.hypot(xd - ox, yd - oy)
    phi = np.unwrap(np.arctan2(y - oy, x - ox))
    phi_d = np.unwrap(np.arctan2(yd - oy, xd - ox))
    e_phi = phi_d - phi
    if e_phi.size:
        e_phi = e_phi - 2.0 * np.pi * np.ceil((e_phi[0] - np.pi) / (2.0 * np.pi))
    return rho_d - rho, e_phi


def saturation_fraction(u, limit=12.0, tolerance=1e-6):
    """Fraction of the samples of ``u`` (any shape) with ``|u| >= limit - tolerance``."""
    u = np.asarray(u, dtype=float)
    return float(np.mean(np.abs(u) >= limit - tolerance)) if u.size else None


def control_energy(t, u):
    r""":math:`\int \sum_i u_i^2 dt` of the held samples ``u`` (rows: time) at times ``t``."""
    t, u = np.asarray(t, dtype=float), np.asarray(u, dtype=float).reshape(len(t), -1)
    if t.size < 2:
        return None
    dt = np.diff(t)
    return float(np.sum((u[:-1] ** 2).sum(axis=1) * dt))


def corner_mask(t, section_time, blend_time):
    """True for the samples in an LSPB blend: within ``blend_time`` of a section boundary
    (a corner of the rectangle), False on the constant-speed straight part of a side."""
    phase = np.mod(np.asarray(t, dtype=float) + 1e-9, section_time)
    return (phase < blend_time) | (phase > section_time - blend_time)


# --- metric kinds --------------------------------------------------------------------------

def _window(data, window):
    t = data["time"]
    return (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)


def _numbers(spec, key, name, n, chk, positive=()):
    v = spec[name]
    if not (isinstance(v, list) and len(v) == n):
        chk.fail(f"{key}.{name}", f"expected a list of {n} numbers")
    for i, x in enumerate(v):
        chk.number(x, f"{key}.{name}", positive=i in positive)


def _choice(spec, key, name, options, chk):
    if name in spec and spec[name] not in options:
        chk.fail(f"{key}.{name}", f"expected one of {', '.join(options)}, got {spec[name]!r}")


def _check_xy(spec, key, chk, ref_lengths):
    if len(spec["signals"]) != 2:
        chk.fail(f"{key}.signals", "expected [x, y] of the achieved path")
    ref = spec["reference"]
    if not (isinstance(ref, list) and len(ref) in ref_lengths):
        what = " or ".join(str(n) for n in ref_lengths)
        chk.fail(f"{key}.reference", f"expected a list of {what} recorded signals [x_d, y_d(, side)]")


def _check_cpe(spec, key, chk):
    _check_xy(spec, key, chk, (2, 3))
    _numbers(spec, key, "rectangle", 4, chk, positive=(2, 3))
    _choice(spec, key, "statistic", ("rms", "max"), chk)


def _cpe(spec, data):
    sel = _window(data, spec["window"])
    if not np.any(sel):
        return None
    ox, oy, rx, ry = spec["rectangle"]
    ref = spec["reference"]
    x, y = data[spec["signals"][0]][sel], data[spec["signals"][1]][sel]
    if len(ref) == 3:
        side = data[ref[2]][sel]
    else:
        side = nearest_side(data[ref[0]][sel], data[ref[1]][sel], (ox, oy), (rx, ry))
    c = curvature_projection_error(x, y, side, (ox, oy), (rx, ry))
    if spec.get("statistic", "rms") == "max":
        return float(1e3 * np.max(c))
    return float(1e3 * np.sqrt(np.mean(c * c)))


def _check_polar(spec, key, chk):
    _check_xy(spec, key, chk, (2,))
    _numbers(spec, key, "centre", 2, chk)
    _choice(spec, key, "component", ("phi", "rho"), chk)
    _choice(spec, key, "statistic", ("range", "max_abs", "rms", "negative_fraction", "abs_correlation"), chk)


def _polar(spec, data):
    sel = _window(data, spec["window"])
    if not np.any(sel):
        return None
    (xs, ys), (xr, yr) = spec["signals"], spec["reference"]
    e_rho, e_phi = polar_errors(data[xs], data[ys], data[xr], data[yr], spec["centre"])
    e = (e_phi if spec.get("component", "phi") == "phi" else e_rho)[sel]
    stat = spec.get("statistic", "range")
    if stat == "negative_fraction":
        return float(np.mean(e_phi[sel] < 0.0))
    if stat == "abs_correlation":
        a, b = np.abs(e_rho[sel]), np.abs(e_phi[sel])
        return None if np.std(a) == 0.0 or np.std(b) == 0.0 else float(np.corrcoef(a, b)[0, 1])
    if stat == "max_abs":
        return float(np.max(np.abs(e)))
    if stat == "rms":
        return float(np.sqrt(np.mean(e * e)))
    return [float(np.min(e)), float(np.max(e))]


def _check_saturation(spec, key, chk):
    if "limit" in spec:
        chk.number(spec["limit"], f"{key}.limit", positive=True)


def _saturation(spec, data):
    sel = _window(data, spec["window"])
    if not np.any(sel):
        return None
    u = np.concatenate([data[s][sel] for s in spec["signals"]])
    return saturation_fraction(u, spec.get("limit", 12.0), spec.get("tolerance", 1e-6))


def _check_distance(spec, key, chk):
    _check_xy(spec, key, chk, (2,))
    _choice(spec, key, "statistic", ("max", "rms"), chk)


def _distance(spec, data):
    sel = _window(data, spec["window"])
    if not np.any(sel):
        return None
    (xs, ys), (xr, yr) = spec["signals"], spec["reference"]
    d = np.hypot(data[xs][sel] - data[xr][sel], data[ys][sel] - data[yr][sel])
    return float(1e3 * (np.max(d) if spec.get("statistic", "max") == "max" else np.sqrt(np.mean(d * d))))


def _energy(spec, data):
    sel = _window(data, spec["window"])
    if np.count_nonzero(sel) < 2:
        return None
    return control_energy(data["time"][sel], np.stack([data[s][sel] for s in spec["signals"]], axis=1))


def _check_deadband(spec, key, chk):
    chk.number(spec["deadband"], f"{key}.deadband", positive=True)
    if len(spec["reference"]) != len(spec["signals"]):
        chk.fail(f"{key}.reference", "expected one reference per signal")


def _crossings(e, band):
    state, count = 0, 0
    for v in e:
        new = 1 if v > band else (-1 if v < -band else state)
        if state and new != state:
            count += 1
        state = new
    return count


def _error_crossings(spec, data):
    sel = _window(data, spec["window"])
    if not np.any(sel):
        return None
    return max(_crossings(data[r][sel] - data[s][sel], float(spec["deadband"]))
               for s, r in zip(spec["signals"], spec["reference"]))


def _check_eso(spec, key, chk):
    n = len(spec["angle"])
    for name in ("u", "f_hat", "scale", "b_hat"):
        if not isinstance(spec[name], list) or len(spec[name]) != n:
            chk.fail(f"{key}.{name}", f"expected a list of {n} (one per angle)")


def _eso_error_ratio(spec, data):
    t = data["time"]
    sel = _window(data, spec["window"])[1:-1]
    if np.count_nonzero(sel) < 3:
        return None
    h = float(np.median(np.diff(t)))
    out = []
    for q, u, fh, c, b in zip(spec["angle"], spec["u"], spec["f_hat"], spec["scale"], spec["b_hat"]):
        x = float(c) * data[q]
        acc = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / (h * h)
        f = acc - float(b) * 0.5 * (data[u][:-2] + data[u][1:-1])
        err = data[fh][1:-1] - f
        out.append(float(np.sqrt(np.mean(err[sel] ** 2)) / np.sqrt(np.mean(f[sel] ** 2))))
    return max(out)


def _check_step(spec, key, chk):
    steps = spec.get("step")
    if not isinstance(steps, list) or len(steps) != len(spec["signals"]):
        chk.fail(f"{key}.step", f"expected a list of one step size per signal ({len(spec['signals'])})")
    for i, a in enumerate(steps):
        chk.number(a, f"{key}.step[{i}]")
        if a == 0:
            chk.fail(f"{key}.step[{i}]", "expected a nonzero step size")


def _step_overshoot(spec, data):
    sel = _window(data, spec["window"])
    if not np.any(sel):
        return None
    return float(max((np.max(data[s][sel] * np.sign(a)) - abs(a)) / abs(a)
                     for s, a in zip(spec["signals"], spec["step"])))


register_kind("point_distance", required={"signals", "reference", "window"},
              optional={"statistic"}, compute=_distance, check=_check_distance)
register_kind("control_energy", required={"signals", "window"}, compute=_energy)
register_kind("cpe", required={"signals", "reference", "rectangle", "window"},
              optional={"statistic"}, compute=_cpe, check=_check_cpe)
register_kind("polar_error", required={"signals", "reference", "centre", "window"},
              optional={"component", "statistic"}, compute=_polar, check=_check_polar)
register_kind("saturation_fraction", required={"signals", "window"},
              optional={"limit", "tolerance"}, compute=_saturation, check=_check_saturation)
register_kind("step_overshoot", required={"signals", "step", "window"}, compute=_step_overshoot,
              check=_check_step)
register_kind("error_crossings", required={"signals", "reference", "deadband", "window"},
              compute=_error_crossings, check=_check_deadband)
register_kind("eso_error_ratio", required={"angle", "u", "f_hat", "scale", "b_hat", "window"},
              compute=_eso_error_ratio, check=_check_eso)
