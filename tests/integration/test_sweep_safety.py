"""`cosim sweep` against careless use: content-keyed cache, names that become paths, the
worker cap, size limits, Ctrl-C, scheduler addresses, and one-line errors for bad input."""
from __future__ import annotations

import contextlib
import csv
import hashlib
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from cosim.errors import ScenarioError
from cosim.sweep.sweeps import (
    MAX_RUNS,
    SweepOptionError,
    cap_workers,
    check_scheduler,
    file_sha256,
    load_sweep,
    run_sweep,
)

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def short_hover(stop=0.05):
    """scenarios/auv/hover.toml cut to ``stop`` seconds (windows, event and 'since' moved in)."""
    text = (SCENARIOS / "auv" / "hover.toml").read_text()
    text = text.replace("stop = 70.0", f"stop = {stop}").replace("at = 30.0", f"at = {stop / 2}")
    text = text.replace("since = 30.0", "since = 0.0")
    return re.sub(r"window = \[[0-9.]+, [0-9.]+\]", f"window = [0.0, {stop}]", text)


SWEEP = """
[sweep]
name = "safety"
metrics = ["error_leso_on"]

[sweep.series]
leso = "{scenario}"

[[parameters]]
target = "controller.omega_o"
{axis}
"""


@pytest.fixture
def scenario(tmp_path):
    p = tmp_path / "hover_short.toml"
    p.write_text(short_hover())
    return p


@pytest.fixture
def write_sweep(tmp_path, scenario):
    def _write(axis="linspace = [1.0, 2.0, 2]", text=None, name="sw.toml"):
        p = tmp_path / name
        p.write_text(text if text is not None else SWEEP.format(scenario=scenario, axis=axis))
        return p

    return _write


def cli(args, capsys):
    """``cosim ARGS`` in this process: (exit code, stdout, stderr lines)."""
    from cosim.cli import main

    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err.strip().splitlines()


def completed_on_disk(out):
    """Run folders whose sweep_run.json says completed."""
    n = 0
    for p in (out / "runs").glob("*/sweep_run.json"):
        try:
            n += json.loads(p.read_text())["status"] == "completed"
        except (OSError, ValueError):
            pass
    return n


# 1. the cache follows content -------------------------------------------------------

def test_editing_the_scenario_redoes_the_runs_unchanged_skips_them(write_sweep, scenario, fmu_dir, tmp_path):
    sw = write_sweep()
    out = tmp_path / "out"
    first = run_sweep(load_sweep(sw, fmu_dir=fmu_dir), out, workers=1, fmu_dir=fmu_dir)
    assert [r["run_status"] for r in first] == ["completed", "completed"]
    stamps = {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*/sweep_run.json")}
    assert len(stamps) == 2

    again = run_sweep(load_sweep(sw, fmu_dir=fmu_dir), out, workers=1, fmu_dir=fmu_dir)
    assert [r["run_id"] for r in again] == [r["run_id"] for r in first]
    assert [r["error_leso_on"] for r in again] == [r["error_leso_on"] for r in first]
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps  # skipped: nothing rewritten
    assert json.loads((out / "sweep.json").read_text())["workers"] == 0  # no cluster started

    scenario.write_text(scenario.read_text().replace("d_hang = [0.08, 0.08, 0.0]", "d_hang = [0.3, 0.3, 0.0]"))
    edited = run_sweep(load_sweep(sw, fmu_dir=fmu_dir), out, workers=1, fmu_dir=fmu_dir)
    assert all(r["run_status"] == "completed" for r in edited)
    assert not {r["run_id"] for r in edited} & {r["run_id"] for r in first}  # redone, new ids
    for old, new in zip(first, edited):
        assert new["error_leso_on"] != old["error_leso_on"]
    with open(out / "summary.csv") as f:
        assert [float(r["error_leso_on"]) for r in csv.DictReader(f)] == [r["error_leso_on"] for r in edited]


def test_a_changed_fmu_changes_the_run_ids(write_sweep, fmu_dir, tmp_path):
    fmus = tmp_path / "fmus"
    shutil.copytree(fmu_dir, fmus)
    sw = write_sweep()
    before = load_sweep(sw, fmu_dir=fmus)
    same = load_sweep(sw, fmu_dir=fmus)
    assert [r.run_id for r in same.runs()] == [r.run_id for r in before.runs()]
    plant = fmus / "AuvPlant.fmu"
    digest = file_sha256(plant)
    with zipfile.ZipFile(plant, "a") as z:  # still a valid FMU, other bytes
        z.writestr("documentation/extra.txt", "rebuilt")
    assert file_sha256(plant) != digest
    after = load_sweep(sw, fmu_dir=fmus)
    assert after.series_keys != before.series_keys
    assert not {r.run_id for r in after.runs()} & {r.run_id for r in before.runs()}


def test_a_scenario_edited_after_loading_runs_as_loaded(write_sweep, scenario, fmu_dir, tmp_path):
    """The scenario travels as the sweep loaded it (its run ids hash those bytes): editing
    the file meanwhile changes nothing of the runs."""
    sweep = load_sweep(write_sweep(), fmu_dir=fmu_dir)
    first = list(run_sweep(sweep, tmp_path / "a", workers=1, fmu_dir=fmu_dir))
    scenario.write_text(scenario.read_text().replace("d_hang = [0.08, 0.08, 0.0]", "d_hang = [0.3, 0.3, 0.0]"))
    again = list(run_sweep(sweep, tmp_path / "b", workers=1, fmu_dir=fmu_dir))
    assert [r["error_leso_on"] for r in again] == [r["error_leso_on"] for r in first]
    edited = list(run_sweep(load_sweep(scenario.parent / "sw.toml", fmu_dir=fmu_dir), tmp_path / "c",
                            workers=1, fmu_dir=fmu_dir))
    assert [r["error_leso_on"] for r in edited] != [r["error_leso_on"] for r in first]  # the edit matters


def test_a_worker_checks_the_fmu_bytes_it_caches(tmp_path):
    from cosim.errors import CosimError
    from cosim.sweep.worker import cached_fmu

    data = b"PK not an fmu"
    good = hashlib.sha256(data).hexdigest()
    assert cached_fmu(tmp_path, good, data).read_bytes() == data
    with pytest.raises(CosimError, match="another digest"):
        cached_fmu(tmp_path, "0" * 64, data)
    assert not (tmp_path / "fmus" / ("0" * 64 + ".fmu")).exists()


# 2. names that become paths ---------------------------------------------------------

@pytest.mark.parametrize("edit, key", [
    (('name = "safety"', 'name = "../escape"'), "sweep.name"),
    (('name = "safety"', 'name = ".hidden"'), "sweep.name"),
    (('metrics = ["error_leso_on"]', 'metrics = ["../../x"]'), "sweep.metrics[0]"),
    (('metrics = ["error_leso_on"]', 'metrics = ["a/b"]'), "sweep.metrics[0]"),
])
def test_names_that_become_paths_are_checked(edit, key, write_sweep, fmu_dir, tmp_path, capsys):
    sw = write_sweep()
    sw.write_text(sw.read_text().replace(*edit))
    code, _, err = cli(["sweep", sw, "--out", tmp_path / "o", "--fmu-dir", fmu_dir], capsys)
    assert code == 2 and len(err) == 1
    assert err[0].startswith(f"cosim: error: {sw}: {key}: expected a file name"), err


def test_series_labels_are_not_paths(write_sweep, scenario, fmu_dir):
    """A series label only appears in summary.csv and the plots' legends, never in a path."""
    sw = write_sweep(text=SWEEP.format(scenario=scenario, axis="values = [1.0]").replace(
        "leso = ", '"with space/and slash" = '))
    sweep = load_sweep(sw, fmu_dir=fmu_dir)
    (run,) = sweep.runs()
    assert run.series == "with space/and slash" and re.fullmatch(r"[0-9a-f]{16}", run.run_id)


# 3. --workers capped at the cores ---------------------------------------------------

def test_cap_workers():
    assert cap_workers(1000, cores=2) == (2, "--workers 1000 capped at 2 (the number of cores); "
                                             "use --scheduler for more")
    assert cap_workers(2, cores=2) == (2, None)
    assert cap_workers(1, cores=8) == (1, None)
    assert cap_workers(1000, scheduler="tcp://10.0.0.5:8786", cores=2) == (1000, None)
    for bad in (0, -3, True, 2.5, "4"):
        with pytest.raises(SweepOptionError, match="--workers: expected a positive integer"):
            cap_workers(bad, cores=2)


def test_workers_1000_start_at_most_the_cores(write_sweep, fmu_dir, tmp_path, capsys, monkeypatch):
    import dask.distributed

    import cosim.sweep.sweeps

    started = []
    real = dask.distributed.LocalCluster

    def recording(*args, **kwargs):
        started.append(kwargs["n_workers"])
        return real(*args, **kwargs)

    monkeypatch.setattr(cosim.sweep.sweeps, "core_count", lambda: 1)
    monkeypatch.setattr(dask.distributed, "LocalCluster", recording)
    out = tmp_path / "out"
    code, stdout, err = cli(["sweep", write_sweep(), "--workers", 1000, "--out", out, "--fmu-dir", fmu_dir],
                            capsys)
    assert code == 0, err
    assert started == [1]
    assert "cosim: note: --workers 1000 capped at 1 (the number of cores); use --scheduler for more" in err
    assert json.loads((out / "sweep.json").read_text())["workers"] == 1
    assert "2 runs: 2 completed (0 reused), 0 failed, 0 interrupted" in stdout


# 4. sizes refused at load, before allocating ----------------------------------------

@pytest.mark.parametrize("axis, key", [
    ("linspace = [0.5, 3.0, 10000000000]", "parameters[0].linspace"),
    ("random = { low = 0.5, high = 3.0, count = 10000000000, seed = 1 }", "parameters[0].random.count"),
])
def test_huge_axes_are_refused_at_load(axis, key, write_sweep, fmu_dir):
    t0 = time.perf_counter()
    with pytest.raises(ScenarioError) as info:
        load_sweep(write_sweep(axis), fmu_dir=fmu_dir)
    assert time.perf_counter() - t0 < 5
    assert info.value.key == key
    assert f"expected at most {MAX_RUNS} values" in info.value.expected and "got 10000000000" in info.value.expected


def test_a_grid_beyond_max_runs_is_refused_with_the_numbers(write_sweep, scenario, fmu_dir, tmp_path, capsys):
    text = SWEEP.format(scenario=scenario, axis="linspace = [0.5, 3.0, 1000]").replace(
        "leso = ", f'other = "{scenario}"\nleso = ') + """
[[parameters]]
target = "controller.k1"
linspace = [1.0, 4.0, 2000]
"""
    sw = write_sweep(text=text)
    code, _, err = cli(["sweep", sw, "--out", tmp_path / "o", "--fmu-dir", fmu_dir], capsys)
    assert code == 2 and len(err) == 1
    assert err[0] == (f"cosim: error: {sw}: parameters[1].linspace: expected at most 500 values (a sweep has "
                      f"at most {MAX_RUNS} runs: 2 series x 1000 values of the axes before x this axis), got 2000")


# 5. Ctrl-C --------------------------------------------------------------------------

def test_ctrl_c_on_a_big_sweep(write_sweep, fmu_dir, tmp_path):
    """SIGINT to the process group (as Ctrl-C at a terminal) of a 2000-run sweep: exit 130
    soon, no traceback from the main process nor the workers, nothing 'failed', the counts
    equal what is on disk, and no process of the group is left."""
    sw = write_sweep("linspace = [0.5, 3.0, 2000]")
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "sweep", str(sw), "--workers", "2",
                             "--out", str(out), "--fmu-dir", str(fmu_dir)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and completed_on_disk(out) < 10 and proc.poll() is None:
            time.sleep(0.02)
        assert proc.poll() is None, proc.communicate()
        t0 = time.time()
        os.killpg(proc.pid, signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
        elapsed = time.time() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr
    assert elapsed < 10, elapsed
    m = re.search(r"safety: 2000 runs: (\d+) completed \(0 reused\), (\d+) failed, (\d+) interrupted", stdout)
    assert m, stdout
    done, failed, interrupted = map(int, m.groups())
    assert done >= 10 and failed == 0 and done + interrupted == 2000
    assert done == completed_on_disk(out)
    info = json.loads((out / "sweep.json").read_text())
    assert info["completed"] is False and info["runs"] == 2000
    assert (info["completed_runs"], info["failed"], info["interrupted"]) == (done, 0, interrupted)
    with open(out / "summary.csv") as f:
        statuses = [r["run_status"] for r in csv.DictReader(f)]
    assert statuses.count("completed") == done and statuses.count("interrupted") == interrupted
    deadline = time.time() + 20  # the workers and nannies are gone too
    while time.time() < deadline:
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        pytest.fail("processes of the sweep's group outlived it")


# 6. --scheduler ---------------------------------------------------------------------

@pytest.mark.parametrize("address", ["not a url", "127.0.0.1:8786", "tcp://host", "tcp://host:0",
                                     "tcp://host:99999", "http://host:8786", ""])
def test_a_malformed_scheduler_address_is_bad_input(address, write_sweep, fmu_dir, tmp_path, capsys):
    t0 = time.perf_counter()
    code, _, err = cli(["sweep", write_sweep(), "--scheduler", address, "--out", tmp_path / "o",
                        "--fmu-dir", fmu_dir], capsys)
    assert code == 2 and len(err) == 1 and time.perf_counter() - t0 < 5
    assert err[0] == ("cosim: error: --scheduler: expected an address tcp://HOST:PORT (or tls://, ws://, "
                      f"wss://), got {address!r}")


def test_check_scheduler_accepts_addresses():
    for a in ("tcp://10.0.0.5:8786", "tcp://node-3.cluster:8786", "tls://[::1]:8786", None):
        assert check_scheduler(a) == a


def _free_port():
    with socket.socket() as s:  # a port that was free a moment ago
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_scheduler_nobody_listens_at_is_one_line_exit_1(write_sweep, fmu_dir, tmp_path, capsys):
    port = _free_port()
    t0 = time.perf_counter()
    code, _, err = cli(["sweep", write_sweep(), "--scheduler", f"tcp://127.0.0.1:{port}",
                        "--out", tmp_path / "o", "--fmu-dir", fmu_dir], capsys)
    assert time.perf_counter() - t0 < 15
    assert code == 1 and len(err) == 1, err
    assert err[0].startswith(f"cosim: error: --scheduler: cannot connect to tcp://127.0.0.1:{port} within 5 s")


def test_losing_the_scheduler_mid_sweep_is_one_line_exit_1(write_sweep, fmu_dir, tmp_path):
    """A remote cluster (``dask scheduler`` and ``dask worker`` processes) whose scheduler
    dies mid-sweep: one line, exit 1, the summary written, counts from disk."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask_cli = str(Path(sys.executable).parent / "dask")
    env = {**os.environ, "COSIM_FMU_DIR": str(fmu_dir)}
    daemons = [subprocess.Popen([dask_cli, *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True, env=env)
               for args in (["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                            ["worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard"])]
    out = tmp_path / "out"
    try:
        deadline = time.time() + 60
        while time.time() < deadline:  # the scheduler listens
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.1)
        sw = write_sweep("linspace = [0.5, 3.0, 2000]")
        proc = subprocess.Popen([sys.executable, "-m", "cosim", "sweep", str(sw), "--scheduler", address,
                                 "--out", str(out), "--fmu-dir", str(fmu_dir)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        while time.time() < deadline and completed_on_disk(out) < 5 and proc.poll() is None:
            time.sleep(0.05)
        os.killpg(daemons[0].pid, signal.SIGKILL)
        _, stderr = proc.communicate(timeout=60)
    finally:
        for d in daemons:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(d.pid, signal.SIGKILL)
            d.wait(timeout=30)
    err = stderr.strip().splitlines()
    assert proc.returncode == 1 and len(err) == 1, stderr
    assert err[0].startswith("cosim: error: sweep stopped: lost the scheduler (") and "a rerun does the rest" in err[0]
    info = json.loads((out / "sweep.json").read_text())
    assert info["completed"] is False and info["completed_runs"] >= 5
    assert info["completed_runs"] + info["interrupted"] == 2000 and info["failed"] == 0
    # the client writes every run: what sweep.json counts is what is on disk
    assert info["completed_runs"] == completed_on_disk(out)


# 7. careless input: one line, exit code 2 -------------------------------------------

def _zip_sweep(scenario):
    return SWEEP.format(scenario=scenario, axis="values = [1.0, 2.0]").replace(
        'metrics = ["error_leso_on"]', 'metrics = ["error_leso_on"]\nmode = "zip"') + """
[[parameters]]
target = "controller.k1"
values = [1.0, 2.0, 3.0]
"""


CARELESS = {
    "missing series scenario": (
        lambda sc, tmp: SWEEP.format(scenario=tmp / "nowhere.toml", axis="values = [1.0]"),
        "sweep.series.leso: scenario file not found: {tmp}/nowhere.toml"),
    "series scenario is a folder": (
        lambda sc, tmp: SWEEP.format(scenario=tmp, axis="values = [1.0]"),
        "sweep.series.leso: expected a scenario file, {tmp} is not a regular file"),
    "value of the wrong type": (
        lambda sc, tmp: SWEEP.format(scenario=sc, axis='values = [1.0, "fast"]'),
        "parameters[0].values[1]: expected a number, got str 'fast' (for controller.omega_o)"),
    "boolean for a Real": (
        lambda sc, tmp: SWEEP.format(scenario=sc, axis="values = [true, false]"),
        "parameters[0].values[0]: expected a number, got bool True (for controller.omega_o)"),
    "target is an output": (
        lambda sc, tmp: SWEEP.format(scenario=sc, axis="values = [1.0]").replace(
            "controller.omega_o", "plant.xi"),
        "parameters[0].target: expected a parameter or an input of hover_short.toml, "
        "'plant.xi[1]' is output"),
    "target is a connected input": (
        lambda sc, tmp: SWEEP.format(scenario=sc, axis="values = [1.0]").replace(
            "controller.omega_o", "controller.xi"),
        "parameters[0].target: expected a parameter or an unconnected input of hover_short.toml, "
        "'controller.xi[1]' is driven by plant.xi[1] (sweeping it has no effect)"),
    "unknown target": (
        lambda sc, tmp: SWEEP.format(scenario=sc, axis="values = [1.0]").replace("omega_o", "omega_x"),
        "parameters[0].target: unknown variable 'omega_x' of component 'controller'; did you mean "
        "'omega_o', 'omega' or 'omega_err'?"),
    "empty values": (
        lambda sc, tmp: SWEEP.format(scenario=sc, axis="values = []"),
        "parameters[0].values: expected a non-empty list"),
    "zip of unequal lengths": (
        lambda sc, tmp: _zip_sweep(sc),
        "parameters: expected the same number of values on every axis for mode = zip, got 2, 3"),
    "same target twice": (
        lambda sc, tmp: SWEEP.format(scenario=sc, axis="values = [1.0]")
        + '[[parameters]]\ntarget = "controller.omega_o"\nvalues = [2.0]\n',
        "parameters[1].target: expected each target once, 'controller.omega_o' is also parameters[0].target"),
    "repeated value": (
        lambda sc, tmp: SWEEP.format(scenario=sc, axis="values = [0.8, 1.5, 0.8]"),
        "parameters[0].values[2]: expected distinct values, 0.8 is also value number 1"),
    "linspace of equal values": (
        lambda sc, tmp: SWEEP.format(scenario=sc, axis="linspace = [1.0, 1.0, 3]"),
        "parameters[0].linspace: expected distinct values, 1.0 is also value number 1"),
    "metric listed twice": (
        lambda sc, tmp: SWEEP.format(scenario=sc, axis="values = [1.0]").replace(
            '["error_leso_on"]', '["error_leso_on", "error_leso_on"]'),
        "sweep.metrics[1]: expected distinct metric names, 'error_leso_on' is listed twice"),
    "unknown metric": (
        lambda sc, tmp: SWEEP.format(scenario=sc, axis="values = [1.0]").replace("error_leso_on", "speed"),
        "sweep.metrics: metric 'speed' is not computed by hover_short.toml (it has: applied_nm, "
        "error_leso_off, error_leso_on, estimate_nm, estimate_s, torque_rate_rms_leso_off, "
        "torque_rate_rms_leso_on)"),
    "zero linspace points": (
        lambda sc, tmp: SWEEP.format(scenario=sc, axis="linspace = [1.0, 2.0, 0]"),
        "parameters[0].linspace: expected an integer >= 1, got 0"),
}


@pytest.mark.parametrize("case", sorted(CARELESS))
def test_careless_sweep_files(case, scenario, fmu_dir, tmp_path, capsys):
    make, message = CARELESS[case]
    sw = tmp_path / "sw.toml"
    sw.write_text(make(scenario, tmp_path))
    code, _, err = cli(["sweep", sw, "--out", tmp_path / "o", "--fmu-dir", fmu_dir], capsys)
    assert code == 2 and len(err) == 1, err
    assert err[0] == f"cosim: error: {sw}: {message.format(tmp=tmp_path)}"


def test_the_sweep_file_is_a_folder_or_missing(tmp_path, fmu_dir, capsys):
    code, _, err = cli(["sweep", tmp_path, "--fmu-dir", fmu_dir], capsys)
    assert code == 2 and len(err) == 1 and err[0].startswith(f"cosim: error: {tmp_path}: ")
    assert err[0] == f"cosim: error: {tmp_path}: expected a sweep file, this is not a regular file", err
    code, _, err = cli(["sweep", tmp_path / "no.toml", "--fmu-dir", fmu_dir], capsys)
    assert code == 2 and err == [f"cosim: error: {tmp_path / 'no.toml'}: cannot read the sweep file "
                                 "(No such file or directory)"]


def test_out_is_a_file(write_sweep, fmu_dir, tmp_path, capsys):
    sw = write_sweep()
    for target, bad in (("out.txt", "out.txt"), ("o2", "o2/runs")):
        out = tmp_path / target
        (tmp_path / bad).parent.mkdir(exist_ok=True)
        (tmp_path / bad).write_text("mine")
        code, _, err = cli(["sweep", sw, "--out", out, "--fmu-dir", fmu_dir], capsys)
        assert code == 2 and err == [f"cosim: error: --out: expected a folder, {tmp_path / bad} is a file"]
        assert (tmp_path / bad).read_text() == "mine"


@pytest.mark.parametrize("workers", [0, -2])
def test_workers_not_positive(workers, write_sweep, fmu_dir, tmp_path, capsys):
    code, _, err = cli(["sweep", write_sweep(), "--workers", workers, "--out", tmp_path / "o",
                        "--fmu-dir", fmu_dir], capsys)
    assert code == 2 and err == [f"cosim: error: --workers: expected a positive integer, got {workers}"]


def test_workers_not_an_integer(write_sweep, fmu_dir, tmp_path, capsys):
    code, _, err = cli(["sweep", write_sweep(), "--workers", "abc", "--out", tmp_path / "o",
                        "--fmu-dir", fmu_dir], capsys)
    assert code == 2 and err == ["cosim: error: --workers: expected a positive integer, got 'abc'"]


def test_a_second_sweep_into_the_same_out_stops_at_once(write_sweep, fmu_dir, tmp_path, capsys):
    import fcntl

    out = tmp_path / "out"
    out.mkdir()
    fd = os.open(out, os.O_RDONLY)  # as a running sweep holds it
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        code, _, err = cli(["sweep", write_sweep(), "--out", out, "--fmu-dir", fmu_dir], capsys)
    finally:
        os.close(fd)
    assert code == 2 and err == [f"cosim: error: {out}: another cosim run is writing into this folder; "
                                 "wait for it or choose another --out"]
    assert list(out.iterdir()) == []  # nothing written, not even runs/
