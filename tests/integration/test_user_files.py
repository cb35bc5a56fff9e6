"""A careless user's files: a run never deletes, overwrites or mixes what it did not write,
and file-system errors are one line with exit code 1 (cosim.outputs.outdir, cosim.cli)."""
from __future__ import annotations

import errno
import json
import os
import subprocess
import sys

import pytest

import cosim
from cosim.cli import main
from cosim.outputs.outdir import OWNED, OutputBusy, OutputFolder
from conftest import AUV_CONNECTIONS

SCENARIO = """
[experiment]
name = "{name}"
stop = {stop}
base_step = 0.01

[components.controller]
fmu = "AuvAttitudeController"
[components.plant]
fmu = "AuvPlant"

""" + AUV_CONNECTIONS + """
[recording]
signals = ["plant.xi_true", "controller.tau"]

[[metrics]]
name = "err"
kind = "max_abs"
signals = ["plant.xi_true[1]"]
window = [0.0, 0.1]

[[figures]]
name = "attitude"
[[figures.panels]]
signals = ["plant.xi_true"]
"""


@pytest.fixture
def scenario(write_scenario):
    def _make(name="user_files", stop=0.1):
        return write_scenario(SCENARIO.format(name=name, stop=stop), f"{name}.toml")
    return _make


def _run(scenario_path, out, fmu_dir, *extra):
    return main(["run", str(scenario_path), "--out", str(out), "--fmu-dir", str(fmu_dir), *extra])


def _one_line_error(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cosim: error: ") and "Traceback" not in err[0], err
    return err[0]


def _snapshot(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("figures", [True, False], ids=["figures", "no-figures"])
def test_a_users_png_in_out_is_kept(figures, scenario, fmu_dir, tmp_path):
    out = tmp_path / "figures"
    out.mkdir()
    (out / "hover_attitude.png").write_bytes(b"the README's figure")
    (out / "notes.txt").write_text("mine")
    assert _run(scenario(), out, fmu_dir, *([] if figures else ["--no-figures"])) == 0
    assert (out / "hover_attitude.png").read_bytes() == b"the README's figure"
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "signals.csv").is_file() and (out / "attitude.png").is_file() == figures


@pytest.mark.parametrize("name", ["signals.csv", "run.json", "metrics.json", "attitude.png"])
def test_a_users_file_with_a_result_name_stops_the_run_before_it_starts(name, scenario, fmu_dir, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / name).write_text("the user's own")
    assert _run(scenario(), out, fmu_dir) == 2
    msg = _one_line_error(capsys)
    assert name in msg and "not written by cosim" in msg
    assert _snapshot(out) == {name: b"the user's own"}


def test_rerun_replaces_only_what_cosim_wrote(scenario, fmu_dir, tmp_path):
    out = tmp_path / "out"
    assert _run(scenario(), out, fmu_dir) == 0
    (out / "mine.csv").write_text("keep")
    first = json.loads((out / "run.json").read_text())
    assert _run(scenario(stop=0.2), out, fmu_dir, "--no-figures") == 0
    run = json.loads((out / "run.json").read_text())
    assert run["steps"] == 20 != first["steps"]
    assert not (out / "attitude.png").exists()  # the first run's figure: not this run's
    assert (out / "mine.csv").read_text() == "keep"
    assert json.loads((out / OWNED).read_text()) == {"kind": "run",
                                                      "files": ["metrics.json", "run.json", "signals.csv"]}


def test_second_run_into_a_locked_folder_is_refused(scenario, fmu_dir, tmp_path, capsys):
    out = tmp_path / "out"
    assert _run(scenario(), out, fmu_dir) == 0
    before = _snapshot(out)
    with OutputFolder(out):  # a run in progress holds the folder
        assert _run(scenario(stop=0.2), out, fmu_dir) == 2
        assert "another cosim run is writing into this folder" in _one_line_error(capsys)
        with pytest.raises(OutputBusy):
            cosim.run(scenario(), out_dir=out, fmu_dir=fmu_dir)
    assert _snapshot(out) == before


def test_two_processes_into_one_out_never_mix(scenario, fmu_dir, tmp_path):
    """Two real processes started together: one runs, the other is refused (exit 2); the
    folder holds one whole run."""
    out = tmp_path / "out"
    long_run = scenario("long", stop=60.0)
    cmd = [sys.executable, "-m", "cosim", "run", str(long_run), "--out", str(out), "--fmu-dir", str(fmu_dir),
           "--no-figures"]
    first = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    while not list(out.glob(".cosim-staging-*/signals.csv")):  # the first one holds the folder
        assert first.poll() is None, first.communicate()
    second = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert second.returncode == 2 and "another cosim run" in second.stderr and "Traceback" not in second.stderr
    assert first.wait(timeout=300) == 0
    run = json.loads((out / "run.json").read_text())
    assert run["completed"] and run["steps_done"] == 6000
    assert len((out / "signals.csv").read_text().splitlines()) == 6002


def test_killed_run_leaves_its_rows_and_the_next_run_cleans_up(scenario, fmu_dir, tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "run", str(scenario("long", stop=600.0)), "--out",
                             str(out), "--fmu-dir", str(fmu_dir)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    while not list(out.glob(".cosim-staging-*/signals.csv")):
        assert proc.poll() is None
    proc.kill()
    proc.wait()
    staged = list(out.glob(".cosim-staging-*"))
    assert staged and "did not end" in json.loads((staged[0] / "run.json").read_text())["error"]
    assert _run(scenario(), out, fmu_dir) == 0
    assert not list(out.glob(".cosim-staging-*")) and json.loads((out / "run.json").read_text())["completed"]


def test_out_is_an_existing_file(scenario, fmu_dir, tmp_path, capsys):
    out = tmp_path / "a_file"
    out.write_text("x")
    assert _run(scenario(), out, fmu_dir) == 1
    assert "is an existing file" in _one_line_error(capsys)
    assert out.read_text() == "x"


def test_out_below_a_file(scenario, fmu_dir, tmp_path, capsys):
    (tmp_path / "a_file").write_text("x")
    assert _run(scenario(), tmp_path / "a_file" / "sub", fmu_dir) == 1
    assert "a_file" in _one_line_error(capsys)


def test_read_only_out_folder(scenario, fmu_dir, unwritable_folder, capsys):
    """A folder the user may not write into (simulated: the tests may run as root, who may)."""
    out = unwritable_folder
    assert _run(scenario(), out, fmu_dir) == 1
    assert "Permission denied" in _one_line_error(capsys)
    assert list(out.iterdir()) == []


def test_disk_full_during_the_run_is_one_line_and_recorded(scenario, fmu_dir, tmp_path, capsys, monkeypatch):
    from cosim.outputs import results

    calls = []
    real_write = results.SignalWriter.write

    def write(self, rows):
        calls.append(len(rows))
        if len(calls) > 1:
            raise OSError(errno.ENOSPC, "No space left on device", str(self.path))
        return real_write(self, rows)

    monkeypatch.setattr(results.SignalWriter, "write", write)
    from cosim.engine.options import RunOptions

    # the CLI's run takes the options from the environment: blocks of 16 rows here
    monkeypatch.setattr(RunOptions, "from_environment", classmethod(lambda cls, environ=None: cls(block_rows=16)))
    out = tmp_path / "out"
    assert _run(scenario(stop=1.0), out, fmu_dir) == 1
    msg = _one_line_error(capsys)
    assert "No space left on device" in msg and "signals.csv" in msg
    run = json.loads((out / "run.json").read_text())
    assert run["completed"] is False and "No space left on device" in run["error"]
    assert len((out / "signals.csv").read_text().splitlines()) == 1 + 16  # the block written before
    assert not (out / "metrics.json").exists()


def test_nul_byte_in_out(scenario, fmu_dir, tmp_path, capsys):
    assert _run(scenario(), f"{tmp_path}/a\x00b", fmu_dir) == 2
    assert "NUL" in _one_line_error(capsys)


def test_export_ssp_out_is_a_folder_or_a_users_file(fmu_dir, tmp_path, capsys):
    from conftest import SCENARIOS

    hover = str(SCENARIOS / "auv" / "hover.toml")
    assert main(["export-ssp", hover, "--out", str(tmp_path), "--fmu-dir", str(fmu_dir)]) == 1
    assert "this is a folder" in _one_line_error(capsys)
    mine = tmp_path / "mine.ssp"
    mine.write_bytes(b"not ours")
    assert main(["export-ssp", hover, "--out", str(mine), "--fmu-dir", str(fmu_dir)]) == 2
    assert "not written by cosim" in _one_line_error(capsys)
    assert mine.read_bytes() == b"not ours"
    ours = tmp_path / "ours.ssp"
    for _ in range(2):  # cosim's own archive is replaced
        assert main(["export-ssp", hover, "--out", str(ours), "--fmu-dir", str(fmu_dir)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.ssp", "ours.ssp"]


@pytest.mark.parametrize("path", ["/dev/zero", "/", "/no/such/file.toml"])
def test_scenario_argument_that_is_not_a_scenario_file(path, fmu_dir, tmp_path, capsys):
    assert main(["run", path, "--out", str(tmp_path / "o"), "--fmu-dir", str(fmu_dir)]) == 2
    msg = _one_line_error(capsys)
    assert path in msg and ("not a regular file" in msg or "No such file" in msg)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("stop, base", [("1e300", "0.01"), ("1.0", "1e-12")])
def test_a_run_larger_than_the_disk_is_refused_with_the_numbers(stop, base, write_scenario, fmu_dir, tmp_path,
                                                                capsys):
    text = SCENARIO.format(name="huge", stop=stop).replace("base_step = 0.01", f"base_step = {base}")
    path = write_scenario(text)
    assert _run(path, tmp_path / "o", fmu_dir) == 2
    msg = _one_line_error(capsys)
    assert "rows x 7 signals" in msg and "GB" in msg and "--no-size-check" in msg
    assert not (tmp_path / "o").exists()


def test_size_check_against_free_disk_and_its_override(scenario, fmu_dir, tmp_path, capsys, monkeypatch):
    import shutil as _shutil
    from collections import namedtuple

    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(_shutil, "disk_usage", lambda p: usage(10**6, 10**6 - 1000, 1000))
    assert _run(scenario(), tmp_path / "o", fmu_dir) == 2
    assert "more than the 1e-06 GB free" in _one_line_error(capsys)
    assert _run(scenario(), tmp_path / "o", fmu_dir, "--no-size-check") == 0


def test_cli_run_keeps_only_the_signals_metrics_and_figures_use(scenario, fmu_dir, tmp_path):
    from cosim.engine.sizing import signals_used

    scn = cosim.load_scenario(scenario(), fmu_dir=fmu_dir)
    assert signals_used(scn) == ["plant.xi_true[1]", "plant.xi_true[2]", "plant.xi_true[3]"]
    res = cosim.run(scn, keep_signals=False)
    assert res.signals.dtype.names == ("time", "plant.xi_true[1]", "plant.xi_true[2]", "plant.xi_true[3]")
    full = cosim.run(scn)
    assert len(full.signals.dtype.names) == 7 and res.metrics == full.metrics


def test_results_go_where_the_locations_say_not_into_the_working_directory(scenario, fmu_dir, tmp_path):
    cwd = tmp_path / "elsewhere"
    cwd.mkdir()
    env = {**os.environ, "COSIM_RESULTS_DIR": str(tmp_path / "results")}
    proc = subprocess.run([sys.executable, "-m", "cosim", "run", str(scenario("located")), "--fmu-dir",
                           str(fmu_dir), "--no-figures"], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert list(cwd.iterdir()) == []
    assert (tmp_path / "results" / "located" / "signals.csv").is_file()
    assert str(tmp_path / "results" / "located") in proc.stdout


def test_locations_of_a_checkout_and_of_an_installed_copy(monkeypatch, tmp_path):
    from cosim import locations
    from conftest import ROOT

    monkeypatch.delenv("COSIM_FMU_DIR", raising=False)
    monkeypatch.delenv("COSIM_RESULTS_DIR", raising=False)
    assert locations.checkout_root() == ROOT
    assert locations.default_fmu_dir() == ROOT / "build" / "fmus"
    assert locations.default_results_dir() == ROOT / "results"
    assert locations.scenario_root() == ROOT / "scenarios"
    monkeypatch.setattr(locations, "checkout_root", lambda: None)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    assert locations.default_fmu_dir().is_relative_to(tmp_path / "cache" / "adrc-cosim")
    assert locations.default_results_dir() == tmp_path / "data" / "adrc-cosim" / "results"
    assert locations.scenario_root().name == "_scenarios"
