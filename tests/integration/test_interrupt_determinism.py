"""SIGINT/SIGTERM during `cosim run` keeps the results so far; runs are deterministic."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest
from conftest import default_sigint

import cosim

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _long_run(tmp_path):
    """The AUV tracking scenario made 100 times longer: it cannot end before the signal."""
    text = (SCENARIOS / "auv" / "tracking.toml").read_text()
    doc = tomllib.loads(text)
    stop = doc["experiment"]["stop"]
    path = tmp_path / "long.toml"
    path.write_text(text.replace(f"stop = {stop}", f"stop = {stop * 100}", 1))
    assert tomllib.loads(path.read_text())["experiment"]["stop"] == stop * 100
    return path


def _staged_signals(out):
    """The signals.csv the running process writes (in the output folder's staging folder)."""
    found = sorted(out.glob(".cosim-staging-*/signals.csv"))
    return found[0] if found else None


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_leaves_flushed_incomplete_results(sig, fmu_dir, tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "run", str(_long_run(tmp_path)),
                             "--out", str(out), "--fmu-dir", str(fmu_dir), "--no-figures"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint)
    deadline = time.time() + 120
    while time.time() < deadline:  # wait until the run is stepping: rows are being flushed
        csv = _staged_signals(out)
        if csv is not None and csv.stat().st_size > 20000:
            break
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    else:
        pytest.fail("the run did not start stepping within 120 s")
    t0 = time.time()
    proc.send_signal(sig)
    code = proc.wait(timeout=30)
    assert time.time() - t0 < 5
    err = proc.stderr.read()
    assert code == 130, err
    assert "Traceback" not in err and "interrupted" in err
    run = json.loads((out / "run.json").read_text())
    assert run["completed"] is False and run["error"] == "interrupted"
    assert 0 < run["steps_done"] < run["steps"]
    lines = (out / "signals.csv").read_text().splitlines()
    assert len(lines) > 100 and lines[-1].count(",") == lines[0].count(",")  # whole rows, flushed
    assert _staged_signals(out) is None  # everything moved into place
    # rerunning replaces the interrupted run's files
    assert cosim.run(cosim.load_scenario(SCENARIOS / "auv" / "hover.toml", fmu_dir=fmu_dir),
                     out_dir=out, figures=False).completed
    assert json.loads((out / "run.json").read_text())["completed"] is True


PAPER_SCENARIOS = sorted(p for p in SCENARIOS.glob("*/*.toml") if p.parent.name in ("auv", "agv", "manipulator"))


@pytest.mark.parametrize("path", PAPER_SCENARIOS, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_two_runs_give_byte_identical_signals(path, fmu_dir, tmp_path):
    import dataclasses

    scn = cosim.load_scenario(path, fmu_dir=fmu_dir)
    n = min(scn.n_steps, round(3.0 / scn.base_step))
    scn = dataclasses.replace(scn, stop=scn.start + n * scn.base_step, n_steps=n)
    for d in ("a", "b"):
        cosim.run(scn, out_dir=tmp_path / d, figures=False)
    assert (tmp_path / "a" / "signals.csv").read_bytes() == (tmp_path / "b" / "signals.csv").read_bytes()
    run = json.loads((tmp_path / "a" / "run.json").read_text())
    seeds = {f"{c.name}.{v}" for c in scn.components for v, var in c.variables.items()
             if "seed" in v.lower() and var.causality == "parameter"}
    assert set(run["seeds"]) == seeds
