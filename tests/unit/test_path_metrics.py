"""Paper-B path metrics on constructed paths: CPE (same-side rule), polar errors, saturation."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.outputs import metrics
from cosim.errors import ScenarioError
from cosim.reproduction.papers._manipulator_metrics import (
    cpe_rms_mm,
    curvature_projection_error,
    nearest_side,
    point_segment_distance,
    polar_errors,
    rectangle_sides,
    saturation_fraction,
)
from cosim.outputs.results import structured
from cosim.engine.scenario import InputChecker

C, S = (0.25, 0.0), (0.15, 0.5)


def test_rectangle_sides():
    sides = rectangle_sides(C, S)
    assert sides[1] == pytest.approx((0.175, -0.25, 0.325, -0.25))
    assert sides[2] == pytest.approx((0.325, -0.25, 0.325, 0.25))
    assert sides[3] == pytest.approx((0.325, 0.25, 0.175, 0.25))
    assert sides[4] == pytest.approx((0.175, 0.25, 0.175, -0.25))
    with pytest.raises(ValueError):
        rectangle_sides(C, (0.0, 1.0))


def test_point_segment_distance_projects_and_clamps():
    seg = (0.0, 0.0, 1.0, 0.0)
    d = point_segment_distance([0.5, -3.0, 4.0, 0.2], [2.0, 4.0, 0.0, -0.1], seg)
    assert d == pytest.approx([2.0, 5.0, 3.0, 0.1])


def test_constant_offset_path_has_constant_cpe():
    """Points 5 mm outside each side, assigned to that side: CPE = 5 mm everywhere."""
    off = 0.005
    s = np.linspace(0.1, 0.9, 50)
    xs, ys, side = [], [], []
    for k, (x0, y0, x1, y1) in rectangle_sides(C, S).items():
        tx, ty = (x1 - x0), (y1 - y0)
        L = math.hypot(tx, ty)
        nx, ny = ty / L, -tx / L  # outward normal for counter-clockwise sides
        xs += list(x0 + s * tx + off * nx)
        ys += list(y0 + s * ty + off * ny)
        side += [k] * len(s)
    c = curvature_projection_error(xs, ys, side, C, S)
    assert c == pytest.approx(np.full(len(xs), off))
    assert cpe_rms_mm(xs, ys, side, C, S) == pytest.approx(5.0)


def test_same_side_rule_measures_against_the_designed_side():
    """A point lagging near the bottom-right corner while the designed point is already on
    the right side is measured against the right side, not the nearer bottom side."""
    x, y = 0.30, -0.252           # 2 mm below the bottom side, 25 mm left of the right side
    assert curvature_projection_error([x], [y], [1], C, S) == pytest.approx([0.002])
    assert curvature_projection_error([x], [y], [2], C, S) == pytest.approx([math.hypot(0.025, 0.002)])


def test_nearest_side_of_designed_points():
    xd = [0.2, 0.325, 0.3, 0.175, 0.175]
    yd = [-0.25, 0.0, 0.25, 0.1, -0.25]
    assert nearest_side(xd, yd, C, S).tolist() == [1, 2, 3, 4, 1]  # corner: lower number


def test_cpe_validates_input():
    with pytest.raises(ValueError):
        curvature_projection_error([0.2], [0.0], [5], C, S)
    with pytest.raises(ValueError):
        curvature_projection_error([0.2, 0.3], [0.0], [1], C, S)
    assert cpe_rms_mm([], [], [], C, S) is None


def test_polar_errors_are_continuous_over_many_turns():
    t = np.linspace(0.0, 3 * 2 * math.pi, 3001)  # three turns, across the +-pi cut each time
    phi_d = t
    phi = t - 0.05                               # lags by 0.05 rad
    rho_d, rho = 0.2, 0.19
    xd, yd = C[0] + rho_d * np.cos(phi_d), C[1] + rho_d * np.sin(phi_d)
    x, y = C[0] + rho * np.cos(phi), C[1] + rho * np.sin(phi)
    e_rho, e_phi = polar_errors(x, y, xd, yd, C)
    assert e_rho == pytest.approx(np.full(t.shape, 0.01))
    assert e_phi == pytest.approx(np.full(t.shape, 0.05))   # positive: lagging


def test_polar_error_initial_offset_is_normalised():
    # desired just before the +-pi cut (counter-clockwise), achieved just past it: a small lead
    xd, yd = [C[0] - 0.2], [C[1] + 0.001]
    x, y = [C[0] - 0.2], [C[1] - 0.001]
    _, e_phi = polar_errors(x, y, xd, yd, C)
    assert e_phi == pytest.approx([-2 * math.atan2(0.001, 0.2)])  # ahead: negative


def test_saturation_fraction():
    u = np.array([0.0, 12.0, -12.0, 11.9999999, 11.99, -13.0])
    assert saturation_fraction(u) == pytest.approx(4 / 6)
    assert saturation_fraction(u, limit=11.99, tolerance=0.0) == pytest.approx(5 / 6)
    assert saturation_fraction([]) is None


def _data():
    t = np.arange(0.0, 2.0, 0.01)
    xd = np.full(t.shape, 0.325)
    yd = np.linspace(-0.25, 0.25, t.size)
    rows = np.column_stack([t, xd + 0.003, yd, xd, yd, np.full(t.shape, 2.0),
                            np.where(t < 0.5, 12.0, 3.0)])
    return structured(["time", "p.x", "p.y", "r.x_d", "r.y_d", "r.side", "c.u"], rows)


def test_metric_kinds_on_a_record():
    data = _data()
    rec = set(data.dtype.names) - {"time"}
    chk = InputChecker("test.toml")
    specs = [
        {"name": "cpe", "kind": "cpe", "signals": ["p.x", "p.y"], "reference": ["r.x_d", "r.y_d", "r.side"],
         "rectangle": [0.25, 0.0, 0.15, 0.5], "window": [1.0, 2.0]},
        {"name": "cpe2", "kind": "cpe", "statistic": "max", "signals": ["p.x", "p.y"],
         "reference": ["r.x_d", "r.y_d"], "rectangle": [0.25, 0.0, 0.15, 0.5], "window": [0.0, 2.0]},
        {"name": "phi", "kind": "polar_error", "signals": ["p.x", "p.y"], "reference": ["r.x_d", "r.y_d"],
         "centre": [0.25, 0.0], "window": [0.0, 2.0]},
        {"name": "rho", "kind": "polar_error", "component": "rho", "statistic": "max_abs",
         "signals": ["p.x", "p.y"], "reference": ["r.x_d", "r.y_d"], "centre": [0.25, 0.0],
         "window": [0.0, 2.0]},
        {"name": "sat", "kind": "saturation_fraction", "signals": ["c.u"], "window": [0.0, 2.0]},
    ]
    vals = {s["name"]: metrics.compute(metrics.check_spec(s, "metrics[0]", rec, chk), data) for s in specs}
    assert vals["cpe"] == pytest.approx(3.0) and vals["cpe2"] == pytest.approx(3.0)
    assert len(vals["phi"]) == 2 and vals["phi"][0] <= vals["phi"][1]  # [min, max]
    assert vals["rho"] > 0.0
    assert vals["sat"] == pytest.approx(0.25)


@pytest.mark.parametrize("bad", [
    {"rectangle": [0.25, 0.0, -0.15, 0.5]},
    {"rectangle": [0.25, 0.0]},
    {"statistic": "mean"},
    {"signals": ["p.x"]},
    {"reference": ["r.x_d"]},
])
def test_metric_kind_errors(bad):
    spec = {"name": "cpe", "kind": "cpe", "signals": ["p.x", "p.y"], "reference": ["r.x_d", "r.y_d"],
            "rectangle": [0.25, 0.0, 0.15, 0.5], "window": [0.0, 2.0], **bad}
    rec = {"p.x", "p.y", "r.x_d", "r.y_d"}
    with pytest.raises(ScenarioError):
        metrics.check_spec(spec, "metrics[0]", rec, InputChecker("test.toml"))
