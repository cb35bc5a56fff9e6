"""Sweeps on a dask LocalCluster of 2 workers: every run present, equal to the run alone."""
from __future__ import annotations

import csv
from pathlib import Path

import pytest

import cosim
from cosim.engine.scenario import with_values
from cosim.sweep.sweeps import load_sweep, run_sweep

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"

SWEEP = """
[sweep]
name = "small"
metrics = ["error", "estimate"]

[sweep.series]
leso = "{scenario}"

[[parameters]]
target = "controller.omega_o"
values = [0.8, 1.5, 3.0, -1.0]
"""

SCENARIO = (SCENARIOS / "auv" / "transition_leso_on.toml").read_text().replace(
    "stop = 30.0", "stop = 2.0").replace("window = [10.0, 25.0]", "window = [0.5, 2.0]") + """
[[metrics]]
name = "estimate"
kind = "mean"
signals = ["controller.d_e[2]"]
window = [1.0, 2.0]
"""


@pytest.fixture
def sweep_file(tmp_path):
    scn = tmp_path / "scn.toml"
    scn.write_text(SCENARIO)
    p = tmp_path / "small.toml"
    p.write_text(SWEEP.format(scenario=scn))
    return p


def test_sweep_on_two_workers_equals_runs_alone(sweep_file, fmu_dir, tmp_path):
    sweep = load_sweep(sweep_file, fmu_dir=fmu_dir)
    out = tmp_path / "out"
    rows = run_sweep(sweep, out, workers=2, fmu_dir=fmu_dir)
    assert len(rows) == 4 == len({r["run_id"] for r in rows})
    base = cosim.load_scenario(sweep.series["leso"], fmu_dir=fmu_dir)
    for r in rows:
        if r["controller.omega_o"] < 0:
            assert r["run_status"] == "failed" and "omega" in r["run_error"]  # recorded, sweep went on
            continue
        assert r["run_status"] == "completed"
        alone = cosim.run(with_values(base, {"controller.omega_o": r["controller.omega_o"]}))
        assert r["error"] == alone.metrics["error"] and r["estimate"] == alone.metrics["estimate"]
        assert (out / "runs" / r["run_id"] / "signals.csv").is_file()
    with open(out / "summary.csv") as f:
        assert len(list(csv.DictReader(f))) == 4
    assert (out / "error.png").is_file() and (out / "estimate.png").is_file()
    # a second run skips what is complete and redoes only the failed point
    again = run_sweep(sweep, out, workers=1, fmu_dir=fmu_dir)
    assert [r["error"] for r in again] == [r["error"] for r in rows]


def test_bad_sweep_file_names_the_key(sweep_file, fmu_dir, capsys, tmp_path):
    from cosim.cli import main

    sweep_file.write_text(sweep_file.read_text().replace('target = "controller.omega_o"',
                                                          'target = "controller.omega_x"'))
    code = main(["sweep", str(sweep_file), "--out", str(tmp_path / "o"), "--fmu-dir", str(fmu_dir)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "parameters[0].target" in err[0] and "omega_x" in err[0]


def test_killed_worker_is_replaced_and_its_runs_redone(fmu_dir, tmp_path):
    """A worker process killed mid-sweep: the nanny restarts it, dask reruns its task, and the
    summary has every run exactly once, all completed."""
    import os
    import signal
    import threading

    from dask.distributed import Client, LocalCluster

    scn = tmp_path / "scn.toml"
    scn.write_text(SCENARIO.replace("stop = 2.0", "stop = 6.0"))
    sw = tmp_path / "sw.toml"
    sw.write_text(SWEEP.format(scenario=scn).replace("values = [0.8, 1.5, 3.0, -1.0]",
                                                     "values = [0.8, 1.0, 1.5, 2.0, 3.0, 4.0]"))
    sweep = load_sweep(sw, fmu_dir=fmu_dir)
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=50)
    client = Client(cluster)
    pids = list(client.run(os.getpid).values())
    out = tmp_path / "out"

    import time

    def kill_one():
        deadline = time.time() + 60
        while time.time() < deadline and not list((out / "runs").glob("*/sweep_run.json")):
            time.sleep(0.05)
        os.kill(pids[0], signal.SIGKILL)  # mid-sweep: after the first run finished

    killer = threading.Thread(target=kill_one)
    killer.start()
    try:
        rows = run_sweep(sweep, out, scheduler=cluster.scheduler_address, fmu_dir=fmu_dir)
        killer.join()
        deadline = time.time() + 30
        while True:  # the nanny restarts the killed worker
            try:
                new_pids = list(client.run(os.getpid).values())
            except Exception:
                new_pids = []
            if (len(new_pids) == 2 and pids[0] not in new_pids) or time.time() > deadline:
                break
            time.sleep(0.2)
    finally:
        killer.join()
        client.close()
        cluster.close()
    assert pids[0] not in new_pids and len(new_pids) == 2  # the killed worker was replaced
    assert len(rows) == 6 and len({r["run_id"] for r in rows}) == 6
    assert all(r["run_status"] == "completed" for r in rows), [r["run_error"] for r in rows]


def test_interrupted_sweep_keeps_results_and_marks_incomplete(sweep_file, fmu_dir, tmp_path):
    """SIGINT during `cosim sweep`: exits non-zero soon, the summary marks the missing runs,
    finished runs are on disk, and a rerun completes only what is missing."""
    import json
    import signal
    import subprocess
    import sys
    import time

    sweep_file.write_text(sweep_file.read_text().replace("values = [0.8, 1.5, 3.0, -1.0]",
                                                         "values = [0.5, 0.8, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0]"))
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "sweep", str(sweep_file), "--workers", "1",
                             "--out", str(out), "--fmu-dir", str(fmu_dir)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 90
    while time.time() < deadline and not list((out / "runs").glob("*/sweep_run.json")):
        time.sleep(0.05)
    t0 = time.time()
    proc.send_signal(signal.SIGINT)
    code = proc.wait(timeout=30)
    elapsed = time.time() - t0
    assert code == 130 and "Traceback" not in proc.stderr.read()
    info = json.loads((out / "sweep.json").read_text())
    assert info["completed"] is False and info["runs"] == 8
    with open(out / "summary.csv") as f:
        statuses = [r["run_status"] for r in csv.DictReader(f)]
    assert "interrupted" in statuses and "completed" in statuses
    assert elapsed < 5.0, elapsed  # seen: 0.22 s idle, 1.4-1.7 s at a load of 20 on 2 cores (README: "within seconds")
    rows = run_sweep(load_sweep(sweep_file, fmu_dir=fmu_dir), out, workers=1, fmu_dir=fmu_dir)
    assert all(r["run_status"] == "completed" for r in rows)
