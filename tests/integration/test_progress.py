"""Progress bars (cosim.progress): a run's percent and ETA on a terminal, nothing when
standard error is not one or with --quiet; a count of runs with elapsed time and ETA; shown
in a Jupyter kernel although its stderr is no terminal."""
from __future__ import annotations

import io
import os
import pty
import subprocess
import sys
import types

import pytest

from cosim import progress

LOOP = """
[experiment]
name = "motor"
stop = 1.0
base_step = 0.0001

[components.controller]
fmu = "LinearADRC"
parameters = { order = 1, b0 = 1250.0, omega_c = 40.0, k_eso = 5.0, Ts = 0.0001, u_min = -24.0, u_max = 24.0 }
inputs = { r = 200.0 }

[components.plant]
fmu = "DCMotor"

[[connections]]
from = "plant.omega"
to = "controller.y"
[[connections]]
from = "controller.u"
to = "plant.V"

[recording]
signals = ["plant.omega"]
decimation = 100
"""


def _cosim_run(args, *, terminal):
    """Run ``python -m cosim run ...``; its stderr (a pseudo-terminal when ``terminal``)."""
    cmd = [sys.executable, "-m", "cosim", "run", *args]
    if not terminal:
        return subprocess.run(cmd, capture_output=True, text=True, check=True).stderr
    leader, follower = pty.openpty()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=follower, env={**os.environ, "COLUMNS": "100"})
    os.close(follower)
    chunks = []
    while True:
        try:
            data = os.read(leader, 4096)
        except OSError:  # EIO: the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(leader)
    assert proc.wait() == 0
    return b"".join(chunks).decode("utf-8", "replace")


@pytest.fixture
def scenario(write_scenario):
    return write_scenario(LOOP)


def test_a_run_on_a_terminal_shows_percent_and_eta(scenario, fmu_dir, tmp_path):
    err = _cosim_run([str(scenario), "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / "o"), "--no-figures"],
                     terminal=True)
    frames = [f for f in err.split("\r") if f.startswith("motor:")]
    assert frames, err
    assert any("%|" in f and "elapsed " in f and ", ETA " in f for f in frames), frames
    assert frames[0].startswith("motor:   0%")


@pytest.mark.parametrize("how", ["pipe", "quiet"])
def test_silent_when_not_interactive_or_quiet(how, scenario, fmu_dir, tmp_path):
    args = [str(scenario), "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / "o"), "--no-figures"]
    err = _cosim_run(args + (["--quiet"] if how == "quiet" else []), terminal=how == "quiet")
    assert "%|" not in err and "ETA" not in err, err


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_a_count_bar_shows_done_out_of_all_with_elapsed_and_eta(monkeypatch):
    stream = _Terminal()
    monkeypatch.setattr(sys, "stderr", stream)
    with progress.count_bar(4, "reproduce", initial=1) as bar:
        for done in (2, 3, 4):
            bar.update(done)
            bar._bar.refresh()
    frames = [f.strip() for f in stream.getvalue().split("\r") if f.strip()]
    assert frames[0].startswith("reproduce: 1/4 runs |")
    assert any(f.startswith("reproduce: 3/4 runs |") for f in frames), frames
    assert frames[-1].startswith("reproduce: 4/4 runs |") and "elapsed 00:00, ETA 00:00" in frames[-1]


def test_a_disabled_bar_writes_nothing(monkeypatch):
    stream = _Terminal()
    monkeypatch.setattr(sys, "stderr", stream)
    with progress.count_bar(4, "reproduce", enabled=False) as bar:
        bar.update(4)
    assert stream.getvalue() == ""


def test_a_jupyter_kernel_is_interactive(monkeypatch):
    """In a notebook stderr is no terminal; the bar is shown (tqdm.auto's widget, or its text
    bar without ipywidgets)."""
    class ZMQInteractiveShell:
        pass

    fake = types.ModuleType("IPython")
    fake.get_ipython = lambda: ZMQInteractiveShell()
    monkeypatch.setitem(sys.modules, "IPython", fake)
    stream = io.StringIO()  # not a terminal
    monkeypatch.setattr(sys, "stderr", stream)
    assert progress.in_notebook() and progress.interactive()
    bar = progress.percent_bar(100, "motor")
    assert bar.enabled
    bar.update(50)
    bar.close()


def test_a_terminal_ipython_is_not_a_notebook(monkeypatch):
    class TerminalInteractiveShell:
        pass

    fake = types.ModuleType("IPython")
    fake.get_ipython = lambda: TerminalInteractiveShell()
    monkeypatch.setitem(sys.modules, "IPython", fake)
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert not progress.in_notebook() and not progress.interactive()


def test_a_sweep_on_a_terminal_shows_its_counts_with_elapsed_and_eta(monkeypatch):
    """The sweep's bar is the shared count bar, with the reused, failed and lost counts."""
    from cosim.sweep.sweeps import SweepTally, _Progress

    stream = _Terminal()
    monkeypatch.setattr(sys, "stderr", stream)
    tally = SweepTally(runs=4)
    bar = _Progress(tally, True)
    tally.reused, tally.completed, tally.failed = 1, 1, 1
    bar.tick()
    bar.bar._bar.refresh()
    bar.close()
    frames = [f.strip() for f in stream.getvalue().split("\r") if f.strip()]
    assert any(f.startswith("sweep (1 reused, 1 failed): 3/4 runs |") and "elapsed " in f
               and ", ETA " in f for f in frames), frames
