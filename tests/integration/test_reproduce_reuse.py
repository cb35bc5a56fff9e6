"""`cosim reproduce` into the folder of a previous reproduction reuses the runs whose inputs
did not change (cosim.reproduction.reuse), runs the others again, and gives the same rows either way;
1 and 2 worker processes give the same rows."""
from __future__ import annotations

import json

import pytest

from cosim.reproduction.report import reproduce

RUNS = ("auv/hover", "auv/tracking", "auv/transition_leso_off", "auv/transition_leso_on")


def _inodes(out):
    return {k: (out / k / "signals.csv").stat().st_ino for k in RUNS}


def _rows(out):
    return json.loads((out / "reproduction.json").read_text())["rows"]


@pytest.fixture(scope="module")
def first(fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("reuse") / "rep"
    reproduce(out, only=["auv"], fmu_dir=fmu_dir, workers=2)
    return out


def test_a_rerun_reuses_every_unchanged_run(first, fmu_dir):
    before, rows = _inodes(first), _rows(first)
    for k in RUNS:
        assert (first / k / "signals.npy").is_file() and (first / k / "inputs.json").is_file()
    reproduce(first, only=["auv"], fmu_dir=fmu_dir, workers=2)
    assert _inodes(first) == before            # the same files, linked into the new run
    assert _rows(first) == rows


def test_a_run_whose_digest_differs_is_run_again(first, fmu_dir):
    key = "auv/hover"
    inputs = first / key / "inputs.json"
    inputs.write_text(json.dumps({**json.loads(inputs.read_text()), "digest": "0" * 64}))
    before, rows = _inodes(first), _rows(first)
    reproduce(first, only=["auv"], fmu_dir=fmu_dir, workers=2)
    after = _inodes(first)
    assert after[key] != before[key]           # run again
    assert all(after[k] == before[k] for k in RUNS if k != key)
    assert _rows(first) == rows


def test_a_file_cosim_did_not_write_is_neither_reused_nor_replaced(first, fmu_dir):
    from cosim.outputs.outdir import OutputConflict

    owned = first / ".cosim-owned.json"
    doc = json.loads(owned.read_text())
    doc["files"] = [f for f in doc["files"] if f != "auv/hover/signals.npy"]
    owned.write_text(json.dumps(doc))
    before = (first / "auv/hover/signals.npy").read_bytes()
    with pytest.raises(OutputConflict, match="signals.npy"):
        reproduce(first, only=["auv"], fmu_dir=fmu_dir, workers=2)
    assert (first / "auv/hover/signals.npy").read_bytes() == before


def test_one_worker_gives_the_rows_of_two(first, fmu_dir, tmp_path):
    reproduce(tmp_path / "one", only=["auv"], fmu_dir=fmu_dir, workers=1)
    assert _rows(tmp_path / "one") == _rows(first)
    assert (tmp_path / "one" / "report.md").read_text().splitlines()[0] == \
        (first / "report.md").read_text().splitlines()[0]


def test_paper_a_report_scenarios_are_reused_on_a_rerun(fmu_dir, tmp_path):
    """Paper A's figure-only runs (REPORT_SCENARIOS) are runs of reproduce: a rerun into the
    same folder reuses them (it used to run them again inside the section and stop on the
    reused files, exit 2) and the section still shows them."""
    out = tmp_path / "agv"
    keys = ("agv/step_pi_disturbance", "agv/tracking_vehicle")
    reproduce(out, only=["agv"], fmu_dir=fmu_dir, workers=2)
    before, rows = {k: (out / k / "signals.csv").stat().st_ino for k in keys}, _rows(out)
    reproduce(out, only=["agv"], fmu_dir=fmu_dir, workers=2)
    assert {k: (out / k / "signals.csv").stat().st_ino for k in keys} == before
    assert _rows(out) == rows
    report = (out / "report.md").read_text()
    assert "(paper A, Fig. 10)" in report and "Beyond the paper: AGV tracking on a physical vehicle" in report
