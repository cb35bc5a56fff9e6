"""Real-time runs: paced to the wall clock without changing a single value; strict stops at once."""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.errors import RunFault
from cosim.realtime import RealTimeSettings

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "blocks" / "dc_motor_speed.toml"


def test_a_paced_run_equals_the_unpaced_one_and_is_never_early(fmu_dir, tmp_path):
    scn = cosim.load_scenario(SCENARIO, fmu_dir=fmu_dir)
    free = cosim.run(scn)
    w0 = time.perf_counter()
    paced = cosim.run(scn, out_dir=tmp_path / "rt", real_time=RealTimeSettings(speed=20.0))
    wall = time.perf_counter() - w0
    for name in free.signals.dtype.names:
        assert np.array_equal(free.signals[name], paced.signals[name]), name
    # the last step is released at (t_n-1 - t0)/speed after the first: never before
    assert wall >= (scn.stop - scn.base_step - scn.start) / 20.0
    rt = json.loads((tmp_path / "rt" / "run.json").read_text())["real_time"]
    assert rt["steps"] == scn.n_steps and rt["speed"] == 20.0
    assert set(rt) >= {"jitter_p50_s", "jitter_p99_s", "jitter_max_s", "overruns", "worst_lateness_s", "kept_up"}
    assert 0.0 <= rt["jitter_p50_s"] <= rt["jitter_p99_s"] <= rt["jitter_max_s"]


def test_strict_stops_at_the_first_overrun_and_keeps_what_was_computed(fmu_dir, tmp_path):
    scn = cosim.load_scenario(SCENARIO, fmu_dir=fmu_dir)
    with pytest.raises(RunFault, match="real time") as info:  # 1e6 x real time cannot be kept
        cosim.run(scn, out_dir=tmp_path / "rt", real_time=RealTimeSettings(speed=1e6, strict=True))
    result = info.value.result
    assert not result.completed and 0 < result.steps_done < scn.n_steps
    run = json.loads((tmp_path / "rt" / "run.json").read_text())
    assert run["completed"] is False and "--strict" in run["error"] and run["real_time"]["overruns"] == 1
    assert (tmp_path / "rt" / "signals.csv").is_file()


def test_a_run_that_falls_behind_says_so_at_the_end(fmu_dir, tmp_path):
    out = tmp_path / "rt"
    r = subprocess.run([sys.executable, "-m", "cosim", "run", str(SCENARIO), "--out", str(out), "--fmu-dir",
                        str(fmu_dir), "--real-time", "--speed", "1e6", "--no-figures"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "FELL BEHIND" in r.stdout and "worst lateness" in r.stdout


@pytest.mark.parametrize("args, message", [(["--speed", "2"], "--speed and --strict need --real-time"),
                                           (["--real-time", "--speed", "0"], "--speed: expected a positive"),
                                           (["--real-time", "--speed", "inf"], "--speed: expected a positive")])
def test_bad_real_time_options_are_one_line_with_exit_2(fmu_dir, tmp_path, args, message):
    r = subprocess.run([sys.executable, "-m", "cosim", "run", str(SCENARIO), "--out", str(tmp_path / "o"),
                        "--fmu-dir", str(fmu_dir), *args], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()
