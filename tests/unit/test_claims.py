"""The claims contract (cosim.claims), the report's rows and tables, paper discovery, and the
new metric kinds of papers B and C on constructed signals."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cosim import metrics
from cosim.claims import STATUSES, Claim, Measured, count_line, metric
from cosim.papers._manipulator_metrics import control_energy, corner_mask
from cosim.report import PAPERS, _scenario_keys, _write_report, claim_rows, claims_for, measured_rows_of, paper_module, paper_names
from cosim.results import structured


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
    assert count_line(["reproduced", "differs", "reproduced", "calibrated"]) == \
        "reproduced 2, differs 1, calibrated 1, not comparable 0"
    assert [s for s in STATUSES] == ["reproduced", "differs", "calibrated", "not comparable"]


def test_report_opens_with_the_counts_and_keeps_measured_apart(tmp_path):
    rows = claim_rows([_claim(), _claim(id="x.z", calibrated=True, statement="a | b")], {"s/k": {"v": 1.0}})
    measured = measured_rows_of([Measured(id="x.m", what="a number", unit="1", scenario="s/k.toml",
                                          measure=metric("s/k", "v"))], {"s/k": {"v": 1.0}})
    _write_report(tmp_path, rows, measured, [["## section"]])
    text = (tmp_path / "report.md").read_text()
    assert text.splitlines()[0] == "reproduced 1, differs 0, calibrated 1, not comparable 0"
    assert "## Measured, no paper value" in text and "`x.m`" in text
    assert "a \\| b" in text                                 # a statement cannot break the table
    assert text.index("`x.z`") < text.index("## Measured") < text.index("## section")
    json.dumps(rows + measured)                              # both tables are JSON as written


def test_papers_are_found_where_they_live():
    assert {"agv", "auv", "manipulator"} <= set(paper_names()) and PAPERS == paper_names()
    assert paper_module("manipulator").__name__ == "cosim.papers.manipulator"
    assert paper_module("auv").__name__ == "cosim.papers.auv"
    assert paper_module("agv").__name__ == "cosim.papers.agv"
    assert paper_module("no_such_paper") is None and claims_for("no_such_paper") == []
    assert not any(n.startswith("_") for n in paper_names())  # helpers are not papers


def test_the_old_layout_is_gone():
    from cosim import report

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
