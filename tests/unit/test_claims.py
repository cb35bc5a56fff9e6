"""The claims contract (cosim.reproduction.claims), the report's rows and tables, paper discovery, and the
new metric kinds of papers B and C on constructed signals."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cosim.outputs import metrics
from cosim.reproduction.claims import STATUSES, Claim, Measured, bound_rule, count_line, metric, numeric_rule
from cosim.reproduction.papers._manipulator_metrics import control_energy, corner_mask
from cosim.reproduction.report import (
    PAPERS,
    _scenario_keys,
    _write_report,
    claim_rows,
    claims_for,
    measured_rows_of,
    paper_module,
    paper_names,
    rows_of,
    run_metadata,
)
from cosim.outputs.results import structured


def _claim(**kw):
    base = dict(id="x.y", paper=1.0, unit="1", scenario="s/k.toml", measure=metric("s/k", "v"),
                holds=lambda v, _: v is not None and v < 2.0, rule="< 2")
    return Claim(**{**base, **kw})


@pytest.mark.parametrize("kw, value, status", [
    ({}, 1.0, "reproduced"),
    ({}, 3.0, "differs"),
    ({"calibrated": True}, 1.0, "calibrated"),
    ({"calibrated": True}, 3.0, "calibrated"),
    ({"not_comparable": "other plant"}, 1.0, "not comparable"),
    ({"not_comparable": "other plant", "calibrated": True}, 3.0, "not comparable"),
    ({"implied_by": "the paper's gains"}, 1.0, "implied"),
    ({"implied_by": "the paper's gains"}, 3.0, "implied"),
    ({"implied_by": "the paper's gains", "calibrated": True}, 1.0, "calibrated"),
])
def test_status_of_a_row(kw, value, status):
    row, = claim_rows([_claim(**kw)], {"s/k": {"v": value}})
    assert row["status"] == status
    assert row["holds"] is (value < 2.0)
    assert set(row) >= {"id", "statement", "source", "paper", "measured", "unit", "rule", "status", "scenario", "note"}


def test_positional_rows_without_statement_still_load():
    """Paper A's rows are positional and give no statement or source yet: default ''."""
    c = Claim("a.b", 0.5, "s", "a/b.toml", metric("a/b", "v"), lambda v, _: v <= 0.5, "<= 0.5", "how", "why")
    assert (c.statement, c.source, c.calibrated, c.not_comparable) == ("", "", False, "")
    row, = claim_rows([c], {"a/b": {"v": 0.7}})
    assert row["status"] == "differs" and row["note"] == "how Differs: why"


def test_later_rows_see_earlier_values():
    first = _claim(id="p.first")
    second = _claim(id="p.second", holds=lambda v, ctx: v > ctx.claims["p.first"], rule="> p.first")
    rows = claim_rows([first, second], {"s/k": {"v": 1.0}})
    assert [r["status"] for r in rows] == ["reproduced", "differs"]


def test_count_line_names_every_status():
    assert count_line(["reproduced", "differs", "reproduced", "calibrated", "implied"]) == \
        "reproduced 2, differs 1, calibrated 1, implied 1, not comparable 0"
    assert [s for s in STATUSES] == ["reproduced", "differs", "calibrated", "implied", "not comparable"]


def test_implied_and_changed_rules_say_so_in_the_note():
    row, = claim_rows([_claim(implied_by="d/k1 of the paper's gains", rule_changed="was < 3")], {"s/k": {"v": 1.0}})
    assert "Implied (follows without the simulation): d/k1" in row["note"]
    assert "Rule changed after its value was seen: was < 3" in row["note"]


@pytest.mark.parametrize("value, ok", [(4.86, True), (3.0, True), (2.8, False), (6.8, True), (6.9, False), (None, False)])
def test_numeric_rule_is_one_relative_tolerance(value, ok):
    holds, rule = numeric_rule(4.86, 0.4)
    assert holds(value, None) is ok and rule == "within 40 % of 4.86"


def test_numeric_rule_on_lists_and_bounds():
    holds, _ = numeric_rule([1.0, 2.0], 0.25)
    assert holds([1.2, 2.4], None) and not holds([1.3, 2.0], None) and not holds([1.0], None)
    above, rule = bound_rule(80.0, 0.4, above=True)
    assert above(48.0, None) and not above(47.9, None) and rule.startswith(">= 48")
    below, _ = bound_rule(0.1, 0.25, above=False)
    assert below(0.125, None) and not below(0.126, None)


def test_a_claim_refuses_an_unknown_kind():
    with pytest.raises(ValueError, match="kind"):
        _claim(kind="vibes")


@pytest.mark.parametrize("paper", ["agv", "auv", "manipulator"])
def test_each_paper_declares_one_tolerance_and_every_row_a_kind(paper):
    mod = paper_module(paper)
    assert 0.0 < mod.TOLERANCE < 1.0
    for c in mod.CLAIMS:
        assert c.kind in ("numeric", "qualitative", "ranking"), c.id
        if c.kind == "numeric" and isinstance(c.paper, (int, float)) and not c.not_comparable:
            pct = f"{100 * mod.TOLERANCE:.0f} %"
            assert pct in c.rule, (c.id, c.rule)             # the paper's one tolerance, not a row's own


def test_reproduction_rows_of_either_layout():
    rows = [{"id": "a"}]
    assert rows_of(rows) == rows and rows_of({"metadata": {}, "rows": rows}) == rows


def test_report_opens_with_the_counts_and_keeps_measured_apart(tmp_path):
    rows = claim_rows([_claim(), _claim(id="x.z", calibrated=True, statement="a | b")], {"s/k": {"v": 1.0}})
    measured = measured_rows_of([Measured(id="x.m", what="a number", unit="1", scenario="s/k.toml",
                                          measure=metric("s/k", "v"))], {"s/k": {"v": 1.0}})
    _write_report(tmp_path, rows, measured, [["## section"]])
    text = (tmp_path / "report.md").read_text()
    assert text.splitlines()[0] == "reproduced 1, differs 0, calibrated 1, implied 0, not comparable 0"
    table = text[:text.index("Notes (one per row")]
    assert "a \\| b" not in table and "1. `x.y`" in text  # statements are notes below the table
    assert "## Measured, no paper value" in text and "`x.m`" in text
    assert "a | b" in text                                   # in a note a statement breaks no table
    assert text.index("`x.z`") < text.index("## Measured") < text.index("## section")
    json.dumps(rows + measured)                              # both tables are JSON as written


def test_papers_are_found_where_they_live():
    assert {"agv", "auv", "manipulator"} <= set(paper_names()) and PAPERS == paper_names()
    assert paper_module("manipulator").__name__ == "cosim.reproduction.papers.manipulator"
    assert paper_module("auv").__name__ == "cosim.reproduction.papers.auv"
    assert paper_module("agv").__name__ == "cosim.reproduction.papers.agv"
    assert paper_module("no_such_paper") is None and claims_for("no_such_paper") == []
    assert not any(n.startswith("_") for n in paper_names())  # helpers are not papers


def test_the_old_layout_is_gone():
    from cosim.reproduction import report

    root = Path(report.__file__).parent
    assert not list(root.glob("claims_*.py")) and not list(root.glob("metrics_*.py"))
    assert {"error_rms", "error_convergence_time", "peak_to_peak"} <= set(metrics._CUSTOM)  # paper A's kinds


@pytest.mark.parametrize("paper", ["agv", "auv", "manipulator"])
def test_a_papers_report_scenarios_are_runs_of_the_reproduction(paper):
    """Each scenario of a paper's rows and REPORT_SCENARIOS is one run of cosim reproduce."""
    mod = paper_module(paper)
    keys = _scenario_keys([paper])
    rows = {r.scenario.removesuffix(".toml") for r in [*mod.CLAIMS, *getattr(mod, "MEASURED", ())]}
    assert len(keys) == len(set(keys)) and set(keys) == rows | set(getattr(mod, "REPORT_SCENARIOS", ()))
    assert all(k.startswith(f"{paper}/") for k in keys)       # a section gets the runs under its folder


def test_paper_a_declares_its_figure_only_runs():
    assert set(paper_module("agv").REPORT_SCENARIOS) == {"agv/step_pi_disturbance", "agv/tracking_vehicle"}
    assert "agv/step_pi_disturbance" in _scenario_keys(["agv"])


def test_every_row_of_papers_b_and_c_quotes_the_paper():
    for paper in ("manipulator", "auv"):
        for c in claims_for(paper):
            assert c.statement and c.source, c.id
            assert c.paper is not None, c.id                 # a claim has the paper's number or fact


def test_control_energy_of_held_samples():
    t = np.array([0.0, 0.5, 1.0, 2.0])
    u = np.array([[2.0, 0.0], [1.0, 1.0], [3.0, 0.0], [9.0, 9.0]])
    assert control_energy(t, u) == pytest.approx(4 * 0.5 + 2 * 0.5 + 9 * 1.0)
    assert control_energy(t[:1], u[:1]) is None


def test_corner_mask_marks_the_blends():
    t = np.array([0.0, 0.1, 0.3, 0.75, 1.2, 1.3, 1.5, 1.76])
    assert corner_mask(t, 1.5, 0.25).tolist() == [True, True, False, False, False, True, True, False]


def _compute(spec, names, rows):
    return metrics.compute(spec, structured(names, np.asarray(rows, dtype=float)))


def test_point_distance_and_rate_rms_kinds():
    rows = [[0.0, 0.0, 0.0, 0.0, 0.0], [1.0, 0.003, 0.004, 0.0, 0.0], [2.0, 0.0, 0.0, 0.0, 2.0]]
    names = ["time", "a.x", "a.y", "b.x", "b.u"]
    d = {"kind": "point_distance", "signals": ["a.x", "a.y"], "reference": ["b.x", "b.x"], "window": [0.0, 2.0]}
    assert _compute(d, names, rows) == pytest.approx(5.0)
    assert _compute({**d, "statistic": "rms"}, names, rows) == pytest.approx(5.0 / np.sqrt(3))
    r = {"kind": "rate_rms", "signals": ["b.u"], "window": [0.0, 2.0]}
    assert _compute(r, names, rows) == pytest.approx(np.sqrt((0.0 + 4.0) / 2))


def test_step_overshoot_and_rise_time_kinds():
    t = np.linspace(0.0, 1.0, 11)
    s = np.array([0.0, 0.0, 0.5, 1.08, 1.12, 1.05, 1.0, 1.0, 1.0, 1.0, 1.0])
    rows = np.column_stack([t, s, 0.5 * s])
    names = ["time", "p.a", "p.b"]
    over = {"kind": "step_overshoot", "signals": ["p.a", "p.b"], "step": [1.0, 0.5], "window": [0.0, 1.0]}
    assert _compute(over, names, rows) == pytest.approx(0.12)
    assert _compute({**over, "step": [2.0, 1.0]}, names, rows) == pytest.approx(-0.44)  # stays below
    rise = {"kind": "rise_time", "signals": ["p.a"], "since": 0.1, "window": [0.0, 1.0]}
    assert _compute(rise, names, rows) == pytest.approx(0.2)                             # 1.08 >= 0.9 x 1.0


def test_error_crossings_count_only_band_to_band_passes():
    t = np.arange(8.0)
    q = np.array([0.0, 0.002, 0.0005, -0.0005, 0.0005, -0.002, 0.0, 0.002])     # chatter inside +-1e-3
    rows = np.column_stack([t, q, np.zeros_like(q)])
    spec = {"kind": "error_crossings", "signals": ["p.q"], "reference": ["p.r"], "deadband": 0.001,
            "window": [0.0, 7.0]}
    assert _compute(spec, ["time", "p.q", "p.r"], rows) == 2


def test_eso_error_ratio_is_zero_for_an_exact_estimate():
    h = 0.01
    t = np.arange(200) * h
    q = 0.5 * t ** 2                        # q'' = 1 with u = 0: the total disturbance is 1
    rows = np.column_stack([t, q, np.zeros_like(t), np.ones_like(t)])
    spec = {"kind": "eso_error_ratio", "angle": ["p.q"], "u": ["c.u"], "f_hat": ["c.f"], "scale": [1.0],
            "b_hat": [2.0], "window": [0.1, 1.9]}
    assert _compute(spec, ["time", "p.q", "c.u", "c.f"], rows) == pytest.approx(0.0, abs=1e-6)
    rows[:, 3] = 0.0                        # an estimate of zero misses all of it
    assert _compute(spec, ["time", "p.q", "c.u", "c.f"], rows) == pytest.approx(1.0, rel=1e-6)


def test_polar_negative_fraction_and_peak_correlation():
    t = np.arange(4.0)
    # achieved points on the circle of radius 0.1 about (0, 0), the designed ones ahead/behind
    phi_d = np.array([0.0, 0.1, 0.2, 0.3])
    phi = phi_d + np.array([0.05, -0.05, 0.02, -0.02])
    r = np.array([0.1, 0.1, 0.1, 0.1]) + np.array([0.01, 0.01, 0.002, 0.002])
    rows = np.column_stack([t, r * np.cos(phi), r * np.sin(phi), 0.1 * np.cos(phi_d), 0.1 * np.sin(phi_d)])
    names = ["time", "a.x", "a.y", "d.x", "d.y"]
    spec = {"kind": "polar_error", "signals": ["a.x", "a.y"], "reference": ["d.x", "d.y"], "centre": [0.0, 0.0],
            "window": [0.0, 3.0], "statistic": "negative_fraction"}
    assert _compute(spec, names, rows) == pytest.approx(0.5)      # e_phi = phi_d - phi < 0 on samples 0 and 2
    assert _compute({**spec, "statistic": "abs_correlation"}, names, rows) == pytest.approx(1.0)
