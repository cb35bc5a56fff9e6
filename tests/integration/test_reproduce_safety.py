"""A `cosim reproduce` that does not finish never replaces a finished reproduction.

A careless user's cases: a run faults, Ctrl-C (or SIGTERM) after the first runs, a figure
or report file cannot be written (disk full), a user's file where a figure goes, a user's
file where report.md goes, ``--out`` an existing file, a folder cosim may not write into, a
killed reproduction's staging folder. Before the fix, a fault or Ctrl-C published the
partial files over the previous reproduction (report.md, reproduction.json, measured.json
and the figures were gone) and a fault with two workers ended in BrokenProcessPool and two
tracebacks. Now the previous reproduction stays byte for byte, the partial results are set
aside whole in ``OUT/partial-<UTC time>/``, one line says where, and a rerun reuses the
runs that finished there.
"""
from __future__ import annotations

import errno
import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import cosim.reproduction.report as report
from cosim.cli import main
from cosim.outputs.outdir import OWNED, PARTIAL_PREFIX, STAGING_PREFIX
from cosim.reproduction.report import ReproductionStopped, reproduce
from conftest import ROOT, SCENARIOS, default_sigint

HERE = Path(__file__).parent
ONLY = ["auv"]
#: the AUV paper's runs and its section's figure
RUNS = ("auv/hover", "auv/tracking", "auv/transition_leso_off", "auv/transition_leso_on")
SECTION_FIGURE = "auv_transition_compare.png"


def _content(path):
    """A file's bytes; for ``reproduction.json`` without its metadata's ``utc_time`` (when the
    reproduction was written: a later one that reuses every run differs in nothing else)."""
    data = path.read_bytes()
    if path.name == "reproduction.json" and path.parent.name != "runs":
        parsed = json.loads(data)
        if isinstance(parsed, dict):
            parsed.get("metadata", {}).pop("utc_time", None)
            data = json.dumps(parsed, sort_keys=True).encode()
    return data


def snapshot(out):
    """sha256 of every file in ``out`` except the partial folders (what a user sees as the
    finished reproduction)."""
    return {p.relative_to(out).as_posix(): hashlib.sha256(_content(p)).hexdigest()
            for p in sorted(out.rglob("*"))
            if p.is_file() and not p.relative_to(out).parts[0].startswith(PARTIAL_PREFIX)}


def assert_unchanged(out, before):
    """The finished reproduction in ``out`` is byte for byte ``before``; names what differs."""
    after = snapshot(out)
    changed = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
    assert not changed, f"changed, added or removed: {changed}"


def partials(out):
    return sorted(p for p in out.iterdir() if p.name.startswith(PARTIAL_PREFIX))


def completed(run_folder):
    return json.loads((run_folder / "run.json").read_text())["completed"]


@pytest.fixture(scope="module")
def finished(fmu_dir, tmp_path_factory):
    """A finished reproduction of paper C (AUV)."""
    out = tmp_path_factory.mktemp("finished") / "rep"
    reproduce(out, only=ONLY, fmu_dir=fmu_dir, workers=2)
    return out


@pytest.fixture
def previous(finished, tmp_path):
    """A copy of the finished reproduction, and its snapshot."""
    out = tmp_path / "rep"
    shutil.copytree(finished, out)
    return out, snapshot(out)


@pytest.fixture(scope="module")
def injector(tmp_path_factory):
    """The test FMU that outputs NaN from ``t_fault`` on (mode 0)."""
    from pythonfmu.builder import FmuBuilder

    from cosim.fmubuild import export_layer

    d = tmp_path_factory.mktemp("injector")
    stock = FmuBuilder.build_FMU(HERE / "fault_injector_slave.py", dest=d)
    return export_layer.rewrite_fmu(stock, d / "FaultInjectorLayer.fmu")


@pytest.fixture
def scenarios(tmp_path, monkeypatch):
    """A copy of the shipped scenarios that reproduce uses; returns an editor
    ``edit(key, old, new)`` of its files."""
    root = tmp_path / "scenarios"
    shutil.copytree(SCENARIOS, root)
    monkeypatch.setattr(report, "SCENARIO_ROOT", root)

    def edit(key, old, new):
        path = root / f"{key}.toml"
        text = path.read_text()
        assert old in text
        path.write_text(text.replace(old, new, 1))

    edit.root = root
    return edit


def add_fault(edit, injector, key="auv/tracking", t_fault=0.5):
    """Put the NaN probe into ``key``: its run stops at ``t_fault`` with a RunFault."""
    edit(key, "[[connections]]", f'[components.probe]\nfmu = "{injector}"\n'
         f"parameters = {{ t_fault = {t_fault}, mode = 0 }}\n\n"
         '[[connections]]\nfrom = "plant.xi_true[1]"\nto = "probe.u"\n[[connections]]')
    edit(key, 'order = ["controller", "plant"]', 'order = ["controller", "plant", "probe"]')
    edit(key, "signals = [", 'signals = ["probe.y", ')


def one_line_error(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    return err[0]


# 1. a run faults ---------------------------------------------------------------------

@pytest.mark.parametrize("workers", [1, 2])
def test_a_fault_keeps_the_finished_reproduction_and_sets_the_partial_aside(
        workers, previous, scenarios, injector, fmu_dir, capsys):
    out, before = previous
    add_fault(scenarios, injector)
    code = main(["reproduce", "--only", "auv", "--out", str(out), "--fmu-dir", str(fmu_dir),
                 "--workers", str(workers)])
    msg = one_line_error(capsys)
    assert code == 1
    (partial,) = partials(out)
    assert msg == (f"cosim: error: scenarios/auv/tracking.toml: run stopped at t = 0.51 s (step 50): "
                   f"probe.y: non-finite value nan; the results so far are in {partial}; "
                   f"the finished reproduction in {out} is unchanged")
    assert_unchanged(out, before)                          # byte for byte, report.md and figures too
    assert not list(out.glob(STAGING_PREFIX + "*"))
    assert completed(partial / "auv/tracking") is False   # the faulted run's rows are kept
    assert (partial / "auv/tracking/signals.csv").stat().st_size > 0
    owned = json.loads((partial / OWNED).read_text())
    assert owned["kind"] == "reproduce" and "auv/tracking/run.json" in owned["files"]


def test_a_rerun_reuses_the_runs_that_finished_before_the_fault(scenarios, injector, fmu_dir, tmp_path):
    """Into a fresh folder, one worker: hover finishes, tracking faults; nothing is
    published (the folder holds no finished reproduction, says the error); the rerun with
    the fault removed links hover from the partial folder instead of running it."""
    out = tmp_path / "fresh"
    add_fault(scenarios, injector)
    with pytest.raises(ReproductionStopped) as info:
        reproduce(out, only=ONLY, fmu_dir=fmu_dir, workers=1)
    exc = info.value
    assert exc.exit_code == 1 and f"{out} holds no finished reproduction" in str(exc)
    assert type(exc.cause).__name__ == "RunFault" and exc.cause.component == "probe"
    assert [p.name for p in out.iterdir()] == [exc.partial.name]
    assert completed(exc.partial / "auv/hover") is True
    shutil.copy2(SCENARIOS / "auv/tracking.toml", scenarios.root / "auv/tracking.toml")
    reproduce(out, only=ONLY, fmu_dir=fmu_dir, workers=1)
    assert (out / "auv/hover/signals.csv").stat().st_ino == (exc.partial / "auv/hover/signals.csv").stat().st_ino
    assert (out / "report.md").is_file() and all(completed(out / k) for k in RUNS)
    assert partials(out) == [exc.partial]                  # kept: cosim never removes it


# 2. a figure or a result file cannot be written ----------------------------------------

@pytest.mark.parametrize("name", [SECTION_FIGURE, "auv/hover/attitude.png", "report.md", "reproduction.json"])
def test_a_full_disk_keeps_the_finished_reproduction(name, previous, scenarios, fmu_dir, monkeypatch, capsys):
    """ENOSPC while writing one figure or file (every run of the rerun runs again: the
    scenario files were touched)."""
    import matplotlib.figure

    out, before = previous
    for key in RUNS:
        scenarios(key, "[experiment]", "# touched\n[experiment]")
    real_savefig, real_write_text = matplotlib.figure.Figure.savefig, Path.write_text

    def full(path):
        text, folder, base = Path(path).as_posix(), *os.path.split(name)
        in_folder = f"/{folder}/".replace("//", "/") in text
        if text.endswith(("/" + base, f"/{base}.tmp")) and STAGING_PREFIX in text and in_folder:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))

    def savefig(self, path, *args, **kwargs):
        full(path)
        return real_savefig(self, path, *args, **kwargs)

    def write_text(self, *args, **kwargs):
        full(self)
        return real_write_text(self, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", savefig)
    monkeypatch.setattr(Path, "write_text", write_text)
    code = main(["reproduce", "--only", "auv", "--out", str(out), "--fmu-dir", str(fmu_dir)])
    msg = one_line_error(capsys)
    assert code == 1
    (partial,) = partials(out)
    assert "No space left on device" in msg and name.rsplit("/", 1)[-1] in msg and str(partial) in msg
    assert_unchanged(out, before)


# 3. Ctrl-C and SIGTERM ------------------------------------------------------------------

CHILD = """
import sys
from pathlib import Path
import cosim.reproduction.report
cosim.reproduction.report.SCENARIO_ROOT = Path(sys.argv.pop(1))
from cosim.cli import console
console()
"""


@pytest.mark.parametrize("how", ["ctrl-c", "sigterm"])
def test_an_interruption_keeps_the_finished_reproduction(how, previous, scenarios, fmu_dir):
    """Ctrl-C at a terminal (SIGINT to the process group) or SIGTERM to cosim alone, once a
    run of the rerun has finished: exit 130 soon, one line saying where the results so far
    are, no traceback from the parent nor the workers, the finished reproduction unchanged,
    the finished and the stopped runs in the partial folder."""
    out, before = previous
    for key in RUNS:
        scenarios(key, "[experiment]", "# touched\n[experiment]")
    scenarios("auv/tracking", "stop = 117.0", "stop = 5000.0")  # runs far longer than the signal takes
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(scenarios.root), "reproduce", "--only", "auv",
                             "--out", str(out), "--fmu-dir", str(fmu_dir)], cwd=ROOT, preexec_fn=default_sigint,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and proc.poll() is None and not any(
                '"completed": true' in p.read_text() for p in out.glob(STAGING_PREFIX + "*/auv/*/run.json")):
            time.sleep(0.02)
        assert proc.poll() is None, proc.communicate()
        t0 = time.time()
        if how == "ctrl-c":
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=60)
        elapsed = time.time() - t0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, stderr
    (partial,) = partials(out)
    assert stderr.strip().splitlines() == [f"cosim: interrupted; the results so far are in {partial}; "
                                           f"the finished reproduction in {out} is unchanged"]
    assert elapsed < 15, elapsed
    assert_unchanged(out, before)
    assert completed(partial / "auv/tracking") is False
    assert any(completed(partial / k) for k in RUNS if (partial / k / "run.json").exists())


# 4. the user's files --------------------------------------------------------------------

def test_a_users_file_where_a_figure_goes_is_kept_and_nothing_is_mixed(fmu_dir, tmp_path, capsys):
    """A section figure's name is known only when it is drawn: the reproduction is then set
    aside whole (it used to be published around the user's file, its own figure left in a
    hidden staging folder that the next run deleted)."""
    out = tmp_path / "mine"
    out.mkdir()
    (out / SECTION_FIGURE).write_bytes(b"my picture")
    code = main(["reproduce", "--only", "auv", "--out", str(out), "--fmu-dir", str(fmu_dir)])
    msg = one_line_error(capsys)
    assert code == 2
    (partial,) = partials(out)
    assert msg.startswith(f"cosim: error: {out / SECTION_FIGURE}: exists and was not written by cosim")
    assert msg.endswith(f"the results so far are in {partial}; {out} holds no finished reproduction")
    assert sorted(p.name for p in out.iterdir()) == sorted([SECTION_FIGURE, partial.name])
    assert (out / SECTION_FIGURE).read_bytes() == b"my picture"
    assert (partial / SECTION_FIGURE).is_file() and (partial / "report.md").is_file()


def test_a_users_report_is_refused_before_anything_runs(fmu_dir, tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "report.md").write_text("my notes")
    assert main(["reproduce", "--only", "auv", "--out", str(out), "--fmu-dir", str(fmu_dir)]) == 2
    assert "report.md: exists and was not written by cosim" in one_line_error(capsys)
    assert [p.name for p in out.iterdir()] == ["report.md"] and (out / "report.md").read_text() == "my notes"


def test_the_users_other_files_are_left_alone(previous, fmu_dir):
    out, before = previous
    (out / "notes.txt").write_text("mine")
    (out / "auv" / "hover" / "my_plot.png").write_bytes(b"mine")
    reproduce(out, only=ONLY, fmu_dir=fmu_dir, workers=2)
    assert (out / "notes.txt").read_text() == "mine" and (out / "auv/hover/my_plot.png").read_bytes() == b"mine"
    assert not partials(out)


def test_out_is_an_existing_file(fmu_dir, tmp_path, capsys):
    out = tmp_path / "a_file"
    out.write_text("x")
    assert main(["reproduce", "--only", "auv", "--out", str(out), "--fmu-dir", str(fmu_dir)]) == 1
    assert "is an existing file" in one_line_error(capsys)
    assert out.read_text() == "x"


def test_a_folder_cosim_may_not_write_into(fmu_dir, unwritable_folder, capsys):
    """Simulated (the tests may run as root, who may write anywhere)."""
    out = unwritable_folder
    assert main(["reproduce", "--only", "auv", "--out", str(out), "--fmu-dir", str(fmu_dir)]) == 1
    assert re.search(r"Permission denied", one_line_error(capsys))
    assert list(out.iterdir()) == []


def test_a_killed_reproductions_staging_folder_is_set_aside_not_removed(previous, fmu_dir):
    """A reproduction killed outright (SIGKILL, a second Ctrl-C while an FMU hangs) leaves
    its hidden staging folder; the next one keeps it as a partial folder."""
    out, before = previous
    stale = out / f"{STAGING_PREFIX}99999-0" / "auv" / "hover"
    stale.mkdir(parents=True)
    (stale / "signals.csv").write_text("time\n0.0\n")
    reproduce(out, only=ONLY, fmu_dir=fmu_dir, workers=2)
    (partial,) = partials(out)
    assert (partial / "auv/hover/signals.csv").read_text() == "time\n0.0\n"
    assert not list(out.glob(STAGING_PREFIX + "*"))
    assert_unchanged(out, before)                          # every run reused: the same files


# 5. the speed changes change no figure ------------------------------------------------

def test_the_figures_have_the_pixels_of_matplotlibs_plain_drawing(finished, fmu_dir, tmp_path, monkeypatch):
    """plots saves PNG at zlib level 1 (faster): the pixels must be those of matplotlib's
    plain ``savefig(dpi=110)``."""
    import numpy as np
    from matplotlib.image import imread

    from cosim.outputs import plots
    from cosim.engine.scenario import load_scenario

    scenario = load_scenario(SCENARIOS / "auv/tracking.toml", fmu_dir=fmu_dir)
    data = np.load(finished / "auv/tracking/signals.npy")
    fast = [plots.plot_figure(data, spec, tmp_path / f"fast-{spec['name']}.png") for spec in scenario.figures]
    monkeypatch.setattr(plots, "SAVE_OPTIONS", {"dpi": 110})
    plain = [plots.plot_figure(data, spec, tmp_path / f"plain-{spec['name']}.png") for spec in scenario.figures]
    assert len(fast) == 3
    for a, b in zip(fast, plain):
        assert a.read_bytes() != b.read_bytes()            # other compression ...
        assert (imread(a) == imread(b)).all()              # ... the same pixels
