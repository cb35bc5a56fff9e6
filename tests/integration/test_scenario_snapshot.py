"""No value of a shipped scenario changes when the engine is rebuilt (issue 22's guard).

``tests/slaves/data/scenario_snapshot.json`` was recorded by ``tests/scenario_snapshot.py``
(every shipped scenario cut to a few seconds past its last event) before the engine was
moved. On a machine with the recording's fingerprint (CPU model, Python, numpy, scipy) each
``signals.csv`` must be the same bytes; elsewhere the header and the row count must be the
same and every kept value equal to 1e-12 relative. A change that alters outputs on purpose
re-records the file in the same commit and says why.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parents[1]
SNAPSHOT = HERE / "slaves" / "data" / "scenario_snapshot.json"
RECORDER = HERE / "scenario_snapshot.py"
RECORDED = json.loads(SNAPSHOT.read_text())


@pytest.fixture(scope="module")
def now(fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("scenario_snapshot") / "now.json"
    proc = subprocess.run([sys.executable, str(RECORDER), str(out), "--fmu-dir", str(fmu_dir)],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(out.read_text())


def test_every_shipped_scenario_is_recorded(now):
    assert sorted(now["scenarios"]) == sorted(RECORDED["scenarios"])


@pytest.mark.parametrize("name", sorted(RECORDED["scenarios"]))
def test_signals_are_unchanged(now, name):
    old, new = RECORDED["scenarios"][name], now["scenarios"][name]
    assert new["header"] == old["header"]
    assert new["n_rows"] == old["n_rows"] and new["rows"] == old["rows"]
    assert sorted(new["values"]) == sorted(old["values"])
    for signal, values in old["values"].items():
        assert new["values"][signal] == pytest.approx(values, rel=1e-12, abs=1e-300), signal
    if now["fingerprint"] == RECORDED["fingerprint"]:
        assert new["sha256"] == old["sha256"], "same machine, same values, other bytes"
