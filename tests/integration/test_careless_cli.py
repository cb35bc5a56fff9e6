"""The CLI tried as a careless user would (the cases of the careless-user probe that concern
output folders, signals and the verbs' arguments): one line, the right exit code, no lost,
overwritten or mixed files."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from conftest import default_sigint

from cosim.cli import main
from c_fmus import c_fmus  # noqa: F401 - the fixture
from cosim.outputs.outdir import OWNED

ONE = """
[experiment]
name = "one"
stop = {stop}
base_step = 0.01
[components.plant]
fmu = "AgvSteeringTestPlant"
parameters = {{ b = 100.0, f_step = 0.0{extra} }}
inputs = {{ u = 0.1 }}
[recording]
signals = ["plant.theta", "plant.omega"]
[[metrics]]
name = "peak"
kind = "max_abs"
signals = ["plant.theta"]
window = [0.0, {stop}]
"""

SWEEP = """
[sweep]
name = "sw"
metrics = ["peak"]
[sweep.series]
one = "one.toml"
[[parameters]]
target = "plant.b"
values = [50.0, 100.0]
"""


@pytest.fixture
def one(tmp_path):
    def _make(stop=1.0, extra=""):
        p = tmp_path / "one.toml"
        p.write_text(ONE.format(stop=stop, extra=extra))
        return p
    return _make


def cli(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err.strip().splitlines()


def one_line(err):
    """The one error line (FMUs rebuilt because a source changed log a line each first)."""
    err = [e for e in err if not e.startswith("building ")]
    assert len(err) == 1 and err[0].startswith("cosim: error: ") and "Traceback" not in err[0], err
    return err[0]


def test_run_into_a_reproduction_is_refused(one, fmu_dir, tmp_path, capsys):
    """B24: a run into a folder holding `cosim reproduce` results wiped the reproduction."""
    out = tmp_path / "rep"
    assert cli(capsys, "reproduce", "--only", "auv", "--out", out, "--fmu-dir", fmu_dir)[0] == 0
    before = sorted(p.relative_to(out).as_posix() for p in out.rglob("*"))
    code, _, err = cli(capsys, "run", one(), "--out", out, "--fmu-dir", fmu_dir)
    assert code == 2 and "holds the results of cosim reproduce" in one_line(err)
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*")) == before


def test_reproduce_twice_the_same_paper_counts_it_once(fmu_dir, tmp_path, capsys):
    """B23: --only auv --only auv reported every claim twice."""
    code, out, err = cli(capsys, "reproduce", "--only", "auv", "--only", "auv", "--out", tmp_path / "r",
                         "--fmu-dir", fmu_dir)
    assert code == 0, err
    rows = json.loads((tmp_path / "r" / "reproduction.json").read_text())["rows"]
    assert code == 0 and len(rows) == len({r["id"] for r in rows}) and f"of {len(rows)} claims" in out


def test_reproduce_finds_a_users_file_before_it_runs(fmu_dir, tmp_path, capsys):
    """B25: a user's auv/hover/signals.csv was found only after every scenario had run."""
    out = tmp_path / "r"
    (out / "auv" / "hover").mkdir(parents=True)
    (out / "auv" / "hover" / "signals.csv").write_text("mine")
    t0 = time.perf_counter()
    code, _, err = cli(capsys, "reproduce", "--only", "auv", "--out", out, "--fmu-dir", fmu_dir)
    msg = one_line(err)
    assert code == 2 and "auv/hover/signals.csv" in msg and "not written by cosim" in msg
    assert time.perf_counter() - t0 < 5  # refused before the runs
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*")) == ["auv", "auv/hover",
                                                                              "auv/hover/signals.csv"]


def test_reproduce_checks_sweep_workers_before_it_runs(fmu_dir, tmp_path, capsys):
    """B26: --sweeps --workers 0 was refused only after every scenario had run."""
    code, _, err = cli(capsys, "reproduce", "--only", "auv", "--sweeps", "--workers", "0", "--out",
                       tmp_path / "r", "--fmu-dir", fmu_dir)
    assert code == 2 and "--workers" in one_line(err)
    assert not (tmp_path / "r").exists()


def test_sweep_then_run_into_one_folder_never_mix(one, fmu_dir, tmp_path, capsys):
    """B19: sweep, run, sweep into one --out left both kinds of results in one folder."""
    one()
    sweep = tmp_path / "sw.toml"
    sweep.write_text(SWEEP)
    out = tmp_path / "o"
    assert cli(capsys, "sweep", sweep, "--out", out, "--workers", 1, "--fmu-dir", fmu_dir)[0] == 0
    code, _, err = cli(capsys, "run", tmp_path / "one.toml", "--out", out, "--fmu-dir", fmu_dir)
    assert code == 2 and "holds the results of a cosim sweep" in one_line(err)
    assert not (out / "signals.csv").exists()
    assert json.loads((out / OWNED).read_text())["kind"] == "sweep"


@pytest.mark.parametrize("name", ["summary.csv", "sweep.json", "peak.png"])
def test_sweep_keeps_a_users_summary(name, one, fmu_dir, tmp_path, capsys):
    """B20: a user's summary.csv and sweep.json in the sweep's --out were overwritten."""
    one()
    sweep = tmp_path / "sw.toml"
    sweep.write_text(SWEEP)
    out = tmp_path / "o"
    out.mkdir()
    (out / name).write_text("mine")
    code, _, err = cli(capsys, "sweep", sweep, "--out", out, "--workers", 1, "--fmu-dir", fmu_dir)
    msg = one_line(err)
    assert code == 2 and name in msg and "not written by cosim" in msg
    assert (out / name).read_text() == "mine" and sorted(p.name for p in out.iterdir()) == [name]


def test_owned_list_naming_files_outside_the_folder_is_ignored(one, fmu_dir, tmp_path, capsys):
    """B12: a `.cosim-owned.json` listing '../victim.txt' made a run delete it."""
    out = tmp_path / "o"
    out.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("v")
    (out / "notes.txt").write_text("n")
    (out / OWNED).write_text(json.dumps({"kind": "run", "files": ["../victim.txt", str(victim), "", "./x",
                                                                  "a/../../victim.txt"]}))
    assert cli(capsys, "run", one(), "--out", out, "--fmu-dir", fmu_dir, "--no-figures")[0] == 0
    assert victim.read_text() == "v" and (out / "notes.txt").read_text() == "n"
    assert (out / "signals.csv").is_file()


def test_out_is_a_dangling_symlink(one, fmu_dir, tmp_path, capsys):
    """B10: a dangling or looping symlink as --out said only 'File exists'."""
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    for link in ("dangling", "loop"):
        code, _, err = cli(capsys, "run", one(), "--out", tmp_path / link, "--fmu-dir", fmu_dir)
        assert code == 1 and "symbolic link" in one_line(err)
    assert not (tmp_path / "nowhere").exists()


def test_run_json_holds_absolute_paths(one, fmu_dir, tmp_path, capsys, monkeypatch):
    """B11: run.json stored the scenario and FMU paths relative to the working folder."""
    monkeypatch.chdir(tmp_path)
    one()
    assert cli(capsys, "run", "one.toml", "--out", "o", "--fmu-dir", os.path.relpath(fmu_dir))[0] == 0
    run = json.loads((tmp_path / "o" / "run.json").read_text())
    assert run["scenario"] == str(tmp_path / "one.toml")
    assert all(os.path.isabs(p) and os.path.isfile(p) for p in run["fmus"].values())


_SPAWNED = []


@pytest.fixture(autouse=True)
def _no_process_left():
    """A child a failed test left running is killed (it would load the machine)."""
    yield
    while _SPAWNED:
        proc = _SPAWNED.pop()
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _spawn(args, **kw):
    proc = subprocess.Popen([sys.executable, "-m", "cosim", *map(str, args)], preexec_fn=default_sigint,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)
    _SPAWNED.append(proc)
    return proc


def _wait_stepping(out, proc, rows=1):
    """Wait until the running process has flushed ``rows`` data rows into its staging folder."""
    deadline = time.time() + 120
    while time.time() < deadline:
        for p in out.glob(".cosim-staging-*/signals.csv"):
            if len(p.read_text().splitlines()) > rows:
                return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    pytest.fail("the run did not start stepping")


def test_repeated_ctrl_c_keeps_the_run_whole(one, fmu_dir, tmp_path):
    """B14: three SIGINTs 1 ms apart left run.json saying 'did not end' and lost rows."""
    out = tmp_path / "o"
    proc = _spawn(["run", one(stop=3000.0), "--out", out, "--fmu-dir", fmu_dir, "--no-figures"])
    _wait_stepping(out, proc, rows=2048)
    for _ in range(3):
        proc.send_signal(signal.SIGINT)
        time.sleep(0.001)
    code = proc.wait(timeout=60)
    err = proc.stderr.read()
    assert code == 130 and "Traceback" not in err, err
    run = json.loads((out / "run.json").read_text())
    assert run["completed"] is False and run["error"] == "interrupted" and run["steps_done"] > 0
    rows = (out / "signals.csv").read_text().splitlines()
    assert len(rows) - 1 == run["steps_done"] + 1  # every step recorded, the last block too
    assert not list(out.glob(".cosim-staging-*"))


def test_a_second_ctrl_c_stops_a_component_stuck_in_a_step(one, fmu_dir, tmp_path):
    """B5: a step that takes very long cannot be stopped between steps; the second
    interrupt ends the process at once, keeping the rows flushed so far."""
    out = tmp_path / "o"
    slow = one(stop=100.0, extra=", dt_internal = 2e-8")  # 5e5 internal steps per step
    proc = _spawn(["run", slow, "--out", out, "--fmu-dir", fmu_dir, "--no-figures"])
    deadline = time.time() + 60
    while not list(out.glob(".cosim-staging-*/signals.csv")) and time.time() < deadline:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    time.sleep(0.3)  # inside the first step (it lasts seconds)
    proc.send_signal(signal.SIGINT)
    time.sleep(1.5)  # more than FORCE_STOP_AFTER: a repeated Ctrl-C within it counts once
    t0 = time.time()
    proc.send_signal(signal.SIGINT)
    code = proc.wait(timeout=30)
    err = proc.stderr.read()
    assert code == 130 and time.time() - t0 < 5 and "stopped at once" in err and "Traceback" not in err, err
    assert list(out.glob(".cosim-staging-*/run.json"))  # what was written is kept


def test_stdout_that_cannot_be_written(one, fmu_dir, tmp_path):
    """B28: stdout to /dev/full gave a bare 'No space left on device'."""
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "cosim", "run", str(one()), "--out", str(tmp_path / "o"),
                               "--fmu-dir", str(fmu_dir)], stdout=full, stderr=subprocess.PIPE, text=True,
                              timeout=120)
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 1 and err[-1].startswith("cosim: error: cannot write to standard output")
    assert "Traceback" not in proc.stderr
    assert json.loads((tmp_path / "o" / "run.json").read_text())["completed"] is True


def test_the_cli_process_removes_its_extracted_fmus(one, fmu_dir, tmp_path):
    """B1: every CLI run left its extracted FMUs in the temporary folder."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = subprocess.run([sys.executable, "-m", "cosim", "run", str(one()), "--out", str(tmp_path / "o"),
                           "--fmu-dir", str(fmu_dir)], env={**os.environ, "TMPDIR": str(tmp)},
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert list(tmp.iterdir()) == []


def test_interrupt_message_says_only_what_is_on_disk():
    """B13: a Ctrl-C before anything was written said 'the results so far are on disk'."""
    from cosim import cli
    from cosim.outputs import outdir

    saved = list(outdir.PUBLISHED)
    outdir.PUBLISHED.clear()
    try:
        assert cli._interrupted_message("run") == "cosim: interrupted before any result was written"
        outdir.PUBLISHED.append("/x/out")
        assert "/x/out" in cli._interrupted_message("run")
    finally:
        outdir.PUBLISHED[:] = saved


def test_importing_the_cli_imports_no_numpy():
    """B13: a Ctrl-C during `import numpy` (imported by `import cosim`) gave a traceback; the
    console script now imports the heavy modules inside its own handler."""
    proc = subprocess.run([sys.executable, "-c", "import sys, cosim.cli; print('numpy' in sys.modules)"],
                          capture_output=True, text=True, timeout=60)
    assert proc.stdout.strip() == "False", proc.stderr


def test_sweep_keeps_dasks_log_off_stderr(one, fmu_dir, tmp_path):
    """B18: a successful sweep printed 13 INFO lines of dask's shutdown on stderr."""
    one()
    sweep = tmp_path / "sw.toml"
    sweep.write_text(SWEEP)
    proc = subprocess.run([sys.executable, "-m", "cosim", "sweep", str(sweep), "--out", str(tmp_path / "o"),
                           "--workers", "1", "--fmu-dir", str(fmu_dir)], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert [e for e in proc.stderr.splitlines() if not e.startswith("building ")] == []


def test_a_full_disk_while_writing_signals_names_the_file(tmp_path):
    """A write error of signals.csv (which Python reports without a file name) names it."""
    import errno

    from cosim.outputs.results import SignalWriter

    w = SignalWriter(tmp_path / "signals.csv", ["time"], {"time": "s"})

    class Full:
        closed = False

        def write(self, text):
            raise OSError(errno.ENOSPC, "No space left on device")

        def flush(self):
            raise OSError(errno.ENOSPC, "No space left on device")

        def fileno(self):
            return -1

        def close(self):
            pass

    w._f.close()
    w._f = Full()
    with pytest.raises(OSError) as info:
        w.write([[0.0]])
    assert info.value.filename == str(tmp_path / "signals.csv") and info.value.errno == errno.ENOSPC
    with pytest.raises(OSError) as info:
        w.close()
    assert info.value.filename == str(tmp_path / "signals.csv")


def test_a_sweep_nested_too_deeply_is_one_line(tmp_path, fmu_dir, capsys):
    """B8 for sweeps: a 20000-deep array gave a RecursionError traceback."""
    sweep = tmp_path / "deep.toml"
    sweep.write_text(SWEEP + "\nx = " + "[" * 20000 + "]" * 20000 + "\n")
    code, _, err = cli(capsys, "sweep", sweep, "--out", tmp_path / "o", "--fmu-dir", fmu_dir)
    assert code == 2 and "nested too deeply" in one_line(err)
    assert not (tmp_path / "o").exists()


def test_a_metric_the_data_do_not_allow_is_null_with_its_reason(one, fmu_dir, tmp_path, monkeypatch):
    """A metric whose computation fails on the data is recorded as null with its reason in
    run.json, not a traceback that loses the run."""
    import cosim
    from cosim.outputs import metrics

    def broken(spec, data):
        raise ValueError("values outside 1-4")

    monkeypatch.setattr(metrics, "compute", broken)
    res = cosim.run(cosim.load_scenario(one(), fmu_dir=fmu_dir), out_dir=tmp_path / "o")
    run = json.loads((tmp_path / "o" / "run.json").read_text())
    assert res.completed and res.metrics == {"peak": None}
    assert run["metric_errors"] == {"peak": "ValueError: values outside 1-4"}


def test_a_scenario_of_external_fmus_builds_none_of_ours(c_fmus, tmp_path, capsys):
    """A scenario that names only .fmu files (here one written in C) builds nothing into the
    FMU folder (it built all 12 of the project's FMUs before)."""
    scn = tmp_path / "ext.toml"
    scn.write_text(f'[experiment]\nstop = 0.05\nbase_step = 0.01\n[components.counter]\n'
                   f'fmu = "{c_fmus["Counter"]}"\n[recording]\nsignals = ["counter.n"]\n')
    fmus = tmp_path / "fmus"
    code, out, err = cli(capsys, "run", scn, "--out", tmp_path / "o", "--fmu-dir", fmus)
    assert code == 0 and err == [] and not fmus.exists()
    assert (tmp_path / "o" / "signals.csv").read_text().splitlines()[1:3] == ["0.0,0", "0.01,1"]
