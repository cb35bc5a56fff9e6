"""A careless user, round three (issue 21): each case gives one line, a non-zero exit where
something is wrong, loses nothing and writes nothing outside where it belongs.

The first group is the issue's list; the second, cases of distinct causes tried while
fixing them (most already held: these tests keep them held). Cases that need a process of
their own (a closed stdout, an address-space limit, the environment read at import, a
signal) run the CLI in a subprocess; the others call :func:`cosim.cli.main`.
"""
from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import default_sigint

from cosim.cli import main

TINY = """
[experiment]
name = "{name}"
stop = 1.0
base_step = 0.01
[components.plant]
fmu = "AgvSteeringTestPlant"
parameters = {{ b = 100.0, f_step = 0.0 }}
inputs = {{ u = 0.1 }}
[recording]
signals = ["plant.theta", "plant.omega"]
[[metrics]]
name = "peak"
kind = "max_abs"
signals = ["plant.theta"]
window = [0.0, 1.0]
"""


@pytest.fixture
def tiny(tmp_path):
    def make(name="tiny", folder=None, text=None):
        folder = Path(folder or tmp_path)
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"{name}.toml"
        path.write_text(text if text is not None else TINY.format(name=name))
        return path
    return make


def cli(capsys, *args):
    try:
        code = main([str(a) for a in args])
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, [e for e in err.strip().splitlines() if not e.startswith("building ")]


def one_line(err):
    assert len(err) == 1 and err[0].startswith("cosim") and "Traceback" not in err[0], err
    return err[0]


def cosim_process(args, env=None, **kw):
    """The ``cosim`` console script in a process of its own."""
    code = "import sys; from cosim.cli import console; sys.argv = ['cosim', *sys.argv[1:]]; console()"
    return subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, timeout=240, **kw)


def files(folder):
    return sorted(p.relative_to(folder).as_posix() for p in Path(folder).rglob("*"))


# -- the list ---------------------------------------------------------------------


def test_same_experiment_name_without_out_is_refused(tiny, tmp_path, fmu_dir, capsys, monkeypatch):
    """Two scenario files with one ``experiment.name`` and no ``--out``: the second replaced
    the first one's results silently."""
    monkeypatch.setenv("COSIM_RESULTS_DIR", str(tmp_path / "results"))
    first, second = tiny(folder=tmp_path / "a"), tiny(folder=tmp_path / "b")
    assert cli(capsys, "run", first, "--fmu-dir", fmu_dir, "--no-figures")[0] == 0
    before = (tmp_path / "results" / "tiny" / "signals.csv").read_bytes()
    code, _, err = cli(capsys, "run", second, "--fmu-dir", fmu_dir, "--no-figures")
    line = one_line(err)
    assert code == 2 and str(first.resolve()) in line and "--out" in line
    assert (tmp_path / "results" / "tiny" / "signals.csv").read_bytes() == before
    assert cli(capsys, "run", first, "--fmu-dir", fmu_dir, "--no-figures")[0] == 0  # its own folder: rerun


def test_a_compiler_wrapper_in_cc_is_used(monkeypatch):
    """``CC="ccache gcc"`` was taken as one program name: "no C compiler", and every FMU was
    rebuilt with pythonfmu's stock binary."""
    from cosim.toolchain import c_compiler

    monkeypatch.setenv("CC", "gcc -pipe")
    assert c_compiler()[1:] == ["-pipe"] and Path(c_compiler()[0]).name == "gcc"
    monkeypatch.setenv("CC", "no-such-wrapper gcc")
    assert c_compiler() is None


def test_a_compiler_wrapper_builds_our_layer(tmp_path, monkeypatch):
    from cosim.fmubuild import export_layer

    monkeypatch.setenv("CC", "gcc -pipe")
    monkeypatch.setattr(export_layer, "_cache_dir", lambda: tmp_path)
    notes = []
    layer = export_layer.compiled_layer(log=notes.append)
    assert layer is not None and Path(layer.path).is_file(), notes
    monkeypatch.setenv("CC", "no-such-wrapper gcc")
    assert export_layer.compiled_layer(log=notes.append) is None
    assert "'no-such-wrapper gcc', whose program is not on PATH" in notes[-1]


def test_an_invalid_mplbackend_still_writes_the_figures(tmp_path, fmu_dir):
    """An invalid ``MPLBACKEND``: a traceback after the run, and run.json said steps_done 0."""
    scn = Path(__file__).resolve().parents[2] / "scenarios" / "blocks" / "dc_motor_speed.toml"
    proc = cosim_process(["run", scn, "--out", tmp_path / "r", "--fmu-dir", fmu_dir], env={"MPLBACKEND": "nonsense"})
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    info = json.loads((tmp_path / "r" / "run.json").read_text())
    assert info["completed"] and info["steps_done"] == 1000
    assert list((tmp_path / "r").glob("*.png"))


def test_an_empty_home_is_refused_not_slash(monkeypatch):
    """``HOME=''``: the cache and the results went under ``/`` (``Path.home()`` is ``/``)."""
    from cosim import locations

    monkeypatch.setenv("HOME", "")
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    with pytest.raises(locations.LocationError, match="HOME: expected an absolute path"):
        locations.xdg_dir("XDG_CACHE_HOME", ".cache")


def test_tilde_after_equals_is_the_home_folder(tiny, tmp_path, fmu_dir, capsys, monkeypatch):
    """``--out=~/runs``: the shell does not expand it, and a folder named ``~`` appeared."""
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.chdir(tmp_path)
    code, out, _ = cli(capsys, "run", tiny(), "--out=~/runs", "--fmu-dir", fmu_dir, "--no-figures")
    assert code == 0 and (tmp_path / "home" / "runs" / "signals.csv").is_file()
    assert not (tmp_path / "~").exists()


def test_an_address_space_limit_is_one_line(tmp_path, fmu_dir):
    """``ulimit -v`` of a few hundred MB: a hang that ignored SIGTERM (OpenBLAS's thread
    pool spinning at import), or a traceback."""
    scn = Path(__file__).resolve().parents[2] / "scenarios" / "blocks" / "dc_motor_speed.toml"
    code = ("import resource, sys; resource.setrlimit(resource.RLIMIT_AS, (300 << 20, 300 << 20)); "
            "from cosim.cli import console; sys.argv = ['cosim', *sys.argv[1:]]; console()")
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    proc = subprocess.run([sys.executable, "-c", code, "run", str(scn), "--out", str(tmp_path / "r"),
                           "--fmu-dir", str(fmu_dir)], capture_output=True, text=True, env=env, timeout=120)
    err = [e for e in proc.stderr.splitlines() if not e.startswith("building ")]
    assert "Traceback" not in proc.stderr, proc.stderr[-2000:]
    if proc.returncode != 0:  # how much 300 MB allows depends on the libraries' sizes
        assert proc.returncode == 1 and len(err) == 1, err
        assert "out of memory" in err[0] or "Cannot allocate memory" in err[0], err
    assert not [p for p in files(tmp_path) if p.endswith(".tmp")]
    staged = {p.split("/")[1] for p in files(tmp_path) if ".cosim-staging" in p}
    assert all(f"kept in {tmp_path / 'r' / name}" in proc.stderr for name in staged), proc.stderr  # named


def test_a_closed_stdout_is_no_traceback(tmp_path, fmu_dir):
    scn = Path(__file__).resolve().parents[2] / "scenarios" / "blocks" / "dc_motor_speed.toml"
    code = "import sys; from cosim.cli import console; sys.argv = ['cosim', *sys.argv[1:]]; console()"
    proc = subprocess.run(f"'{sys.executable}' -c \"{code}\" run '{scn}' --out '{tmp_path / 'r'}' "
                          f"--fmu-dir '{fmu_dir}' --no-figures >&-", shell=True, capture_output=False,
                          stderr=subprocess.PIPE, text=True, timeout=240)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    assert json.loads((tmp_path / "r" / "run.json").read_text())["completed"]


def test_a_very_slow_real_time_run_stops_on_ctrl_c(tmp_path, fmu_dir):
    """``--real-time --speed=1e-12``: the first wait never ended, and Ctrl-C was not seen."""
    scn = Path(__file__).resolve().parents[2] / "scenarios" / "blocks" / "dc_motor_speed.toml"
    code = "import sys; from cosim.cli import console; sys.argv = ['cosim', *sys.argv[1:]]; console()"
    proc = subprocess.Popen([sys.executable, "-c", code, "run", str(scn), "--out", str(tmp_path / "r"),
                             "--fmu-dir", str(fmu_dir), "--no-figures", "--real-time", "--speed=1e-12"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint)
    deadline = time.monotonic() + 120
    while not (tmp_path / "r").is_dir() and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(2.0)  # in the first wait
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert time.monotonic() - sent < 10
    assert proc.returncode == 130 and "Traceback" not in err, err[-2000:]
    assert "marked incomplete" in err
    info = json.loads((tmp_path / "r" / "run.json").read_text())
    assert info["completed"] is False


def test_shipped_scenario_path_outside_a_checkout_says_where(tmp_path, capsys, monkeypatch):
    """The manual's ``cosim run scenarios/auv/hover.toml``, typed where there is no
    ``scenarios/`` folder: it did not say where the shipped scenarios are."""
    from cosim.locations import scenario_root

    monkeypatch.chdir(tmp_path)
    code, _, err = cli(capsys, "run", "scenarios/auv/hover.toml")
    line = one_line(err)
    assert code == 2 and str(scenario_root() / "auv" / "hover.toml") in line
    assert files(tmp_path) == []


# -- cases of our own ---------------------------------------------------------------------


@pytest.fixture
def full_disk(tmp_path, monkeypatch):
    """A folder on a 64 kB tmpfs (root, as in CI); without the right to mount, a folder
    whose writes past 64 kB fail with ENOSPC."""
    folder = tmp_path / "small"
    folder.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(folder)],
                             capture_output=True).returncode == 0
    if not mounted:
        import io

        real_write = io.TextIOWrapper.write

        def write(self, text):
            if str(getattr(self, "name", "")).startswith(str(folder)) and self.tell() > 65536:
                raise OSError(errno.ENOSPC, "No space left on device")
            return real_write(self, text)

        monkeypatch.setattr(io.TextIOWrapper, "write", write)
    yield folder
    if mounted:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)


def test_a_full_disk_keeps_what_was_computed_and_leaves_no_temporary_file(full_disk, fmu_dir, capsys):
    scn = Path(__file__).resolve().parents[2] / "scenarios" / "auv" / "hover.toml"
    code, _, err = cli(capsys, "run", scn, "--out", full_disk / "r", "--fmu-dir", fmu_dir, "--no-figures",
                       "--no-size-check")
    line = one_line(err)
    assert code == 1 and "No space left on device" in line and "what was computed is kept in" in line
    kept = Path(line.rsplit("kept in ", 1)[1])
    assert kept.is_dir() and (kept / "signals.csv").stat().st_size > 0
    assert not [p for p in files(full_disk) if p.endswith(".tmp") or ".cosim-staging" in p]


BAD_INPUTS = {
    # name: (text written to the scenario file, or a callable(tmp_path) -> path, exit, message)
    "nan base step": (TINY.replace("base_step = 0.01", "base_step = nan"), 2, "expected a finite number"),
    "infinite stop": (TINY.replace("stop = 1.0", "stop = inf"), 2, "expected a finite number"),
    "empty file": ("", 2, "missing required key"),
    "not UTF-8": (b"\xd0\xcf\x11\xe0 binary", 2, "malformed TOML"),
    "directory as scenario": (lambda tmp: tmp, 2, "not a regular file"),
    "symlink loop": (lambda tmp: _loop(tmp), 2, "symbolic links"),
    "corrupt FMU": (lambda tmp: _with_fmu(tmp, b"not a zip"), 2, "File is not a zip file"),
    "FMU path is a folder": (lambda tmp: _with_fmu(tmp, None), 2, "is a directory"),
}


def _loop(tmp):
    (tmp / "loop1").symlink_to(tmp / "loop2")
    (tmp / "loop2").symlink_to(tmp / "loop1")
    return tmp / "loop1"


def _with_fmu(tmp, content):
    fmu = tmp / "plant.fmu"
    if content is None:
        fmu.mkdir()
    else:
        fmu.write_bytes(content)
    path = tmp / "s.toml"
    path.write_text(TINY.format(name="s").replace('fmu = "AgvSteeringTestPlant"', f'fmu = "{fmu}"'))
    return path


@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_a_bad_scenario_is_one_line(case, tmp_path, fmu_dir, capsys):
    given, exit_code, message = BAD_INPUTS[case]
    if callable(given):
        path = given(tmp_path)
    else:
        path = tmp_path / "s.toml"
        (path.write_bytes if isinstance(given, bytes) else path.write_text)(given.format(name="s") if isinstance(given, str) else given)
    before = files(tmp_path)
    code, _, err = cli(capsys, "run", path, "--out", tmp_path / "out", "--fmu-dir", fmu_dir)
    assert code == exit_code and message in one_line(err)
    assert files(tmp_path) == before


BAD_ARGUMENTS = {
    "no scenario": (["run"], 2, "the following arguments are required: scenario"),
    "unknown verb": (["frobnicate"], 2, "invalid choice: 'frobnicate'"),
    "zero workers": (["reproduce", "--only", "auv", "--workers", "0"], 2, "--workers: expected a positive integer"),
    "negative sweep workers": (["sweep", "{sweep}", "--workers", "-1"], 2, "--workers: expected a positive integer"),
    "out is a file": (["run", "{scenario}", "--out", "{file}"], 1, "expected a folder for the results"),
    "out is /dev/null": (["run", "{scenario}", "--out", "/dev/null"], 1, "expected a folder for the results"),
    "out below a file": (["run", "{scenario}", "--out", "{file}/sub"], 1, "Not a directory"),
    "out name too long": (["run", "{scenario}", "--out", "{tmp}/" + "x" * 300], 1, "File name too long"),
    "FMU folder is a file": (["run", "{scenario}", "--fmu-dir", "{file}"], 2, "exists and is not a folder"),
}


@pytest.mark.parametrize("case", sorted(BAD_ARGUMENTS))
def test_a_bad_argument_is_one_line(case, tiny, tmp_path, fmu_dir, capsys):
    args, exit_code, message = BAD_ARGUMENTS[case]
    (tmp_path / "afile").write_text("mine\n")
    sweep = tmp_path / "sw.toml"
    sweep.write_text('[sweep]\nname = "sw"\nmetrics = ["peak"]\n[sweep.series]\none = "tiny.toml"\n'
                     '[[parameters]]\ntarget = "plant.b"\nvalues = [50.0]\n')
    scenario = tiny()
    subs = {"scenario": scenario, "file": tmp_path / "afile", "tmp": tmp_path, "sweep": sweep}
    args = [a.format(**subs) for a in args]
    if "--fmu-dir" not in args and args[0] in ("run", "reproduce", "sweep"):
        args += ["--fmu-dir", str(fmu_dir)]
    before = files(tmp_path)
    code, _, err = cli(capsys, *args)
    assert code == exit_code and message in one_line(err)
    assert files(tmp_path) == before and (tmp_path / "afile").read_text() == "mine\n"


@pytest.mark.parametrize("case", ["utf8 bom", "closed stdin", "broken pipe", "ascii stdout",
                                  "missing TMPDIR"])
def test_an_odd_environment_still_runs(case, tmp_path, fmu_dir):
    scn = Path(__file__).resolve().parents[2] / "scenarios" / "auv" / "hover.toml"
    if case == "utf8 bom":
        path = tmp_path / "bom.toml"
        path.write_bytes(b"\xef\xbb\xbf" + scn.read_bytes().replace(b'"../', f'"{scn.parent.parent}/'.encode()))
        scn = path
    code = "import sys; from cosim.cli import console; sys.argv = ['cosim', *sys.argv[1:]]; console()"
    cmd = f"'{sys.executable}' -c \"{code}\" run '{scn}' --out '{tmp_path / 'r'}' --fmu-dir '{fmu_dir}' --no-figures"
    env = dict(os.environ)
    if case == "closed stdin":
        cmd += " <&-"
    elif case == "broken pipe":
        cmd += " | head -c 10 >/dev/null; exit ${PIPESTATUS[0]}"
    elif case == "ascii stdout":
        env["PYTHONIOENCODING"] = "ascii"
    elif case == "missing TMPDIR":
        env["TMPDIR"] = str(tmp_path / "no-such-folder")
    proc = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, env=env, timeout=240)
    assert "Traceback" not in proc.stderr, proc.stderr[-2000:]
    if case == "broken pipe":  # the summary could not be written (if head left before it was): said
        assert proc.returncode == 0 or (proc.returncode == 1 and "cannot write to standard output" in proc.stderr), \
            proc.stderr
    else:
        assert proc.returncode == 0, proc.stderr[-2000:]
    assert json.loads((tmp_path / "r" / "run.json").read_text())["completed"]
