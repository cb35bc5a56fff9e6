"""The slaves rewritten as declarations on the slave kit declare and compute what they did.

``tests/slaves/data/fmu_snapshot.json`` was recorded (``tests/slaves/fmu_snapshot.py``)
from the 12 FMUs built from the slaves before the rewrite (commit eb65495): every
modelDescription variable (name, value reference, type, causality, variability, initial,
start, unit, description), the default experiment, the FMU-state capabilities and a
50-step fmpy run of every output. The FMUs built now must give the same, the numbers to
1e-12 (on the machine that recorded them they are bit-identical). Schedule's record was
rewritten when it gained its Integer channels (i0[1..4], i[1..4], appended after its
earlier variables, whose records are unchanged), and AgvPlant's outputs when its load drag
was made passive (issue 14: ``max(0, 1 + a sigma)``; its variables are unchanged, V moves by
up to 1.3e-4 m/s over the 50 steps) and again when both fluctuation levels were made
smooth (issue 23: ``exp(a sigma - a^2/2)``, the kink of the clip had cut RK4's order; the
descriptions of ``road_amplitude`` and ``load_amplitude`` say so, V moves by up to 1.0e-3
m/s and f_theta by 0.012 rad/s^2 over the 50 steps). The run drives the FMU directly and ends at the first
failed step, as the stock layer's runs ended.

LinearADRC and NonlinearADRC were added to the snapshot when their tuning parameters became
tunable (issue 21), recorded from the FMUs of that commit; against the FMUs built from the
commit before, their records differ exactly in those variables' variability (fixed ->
tunable: LinearADRC b0, omega_c, omega_o, k_eso, u_min, u_max, rate; NonlinearADRC b0,
beta1..3, k1, k2, u_min, u_max) and in NonlinearADRC's new last variable sample_order; the
50-step outputs are the same.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

SNAPSHOT = Path(__file__).parents[1] / "slaves" / "data" / "fmu_snapshot.json"
RECORDER = Path(__file__).parents[1] / "slaves" / "fmu_snapshot.py"


RECORDED = json.loads(SNAPSHOT.read_text())


@pytest.fixture(scope="module")
def now(fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("snapshot") / "now.json"
    fmus = [p for p in sorted(fmu_dir.glob("*.fmu")) if p.stem in RECORDED]  # FMUs added later have no record
    proc = subprocess.run([sys.executable, str(RECORDER), str(out), *map(str, fmus)], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(out.read_text())


@pytest.mark.parametrize("name", sorted(RECORDED))
def test_variables_experiment_and_options_are_unchanged(now, name):
    old, new = RECORDED[name], now[name]
    assert [v["name"] for v in new["variables"]] == [v["name"] for v in old["variables"]]
    for before, after in zip(old["variables"], new["variables"]):
        assert after == before
    assert {k: new[k] for k in ("default_experiment", "options", "description")} == \
        {k: old[k] for k in ("default_experiment", "options", "description")}


@pytest.mark.parametrize("name", sorted(RECORDED))
def test_a_short_run_gives_the_same_numbers(now, name):
    old, new = RECORDED[name]["outputs"], now[name]["outputs"]
    assert sorted(new) == sorted(old)
    for signal, values in old.items():
        assert new[signal] == pytest.approx(values, rel=1e-12, abs=1e-15), signal
