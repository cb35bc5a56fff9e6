"""Shared fixtures: the FMUs are built once per test session into a temporary folder.

Skips: a test that needs something the README's install command cannot provide (a system
library, a C compiler, a shared libpython) skips with a reason that says how to get it.
With ``COSIM_NO_SKIP=1`` (set by ``.ci/run``) every skip is reported as a failure instead,
so CI runs everything or fails.
"""
from __future__ import annotations

import ctypes
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"

#: the AUV loop's wiring (plant -> controller -> plant) for the scenario texts of the tests
AUV_CONNECTIONS = """[[connections]]
from = "plant.xi"
to = "controller.xi"
[[connections]]
from = "plant.omega"
to = "controller.omega"
[[connections]]
from = "controller.tau"
to = "plant.tau"
"""

#: shared libraries that cross-run tools need and pip cannot install: soname -> how to get it
SYSTEM_LIBRARIES = {
    "libtbb.so.12": "Debian's libtbb12 (ecospy loads libtbb.so.12): apt-get install -y libtbb12",
}


def default_sigint():
    """``preexec_fn`` for a child the test will Ctrl-C: SIGINT as a terminal gives it (a
    shell's background job, such as a CI runner's, starts its children with SIGINT ignored,
    and Python then leaves it ignored)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


def require_system_library(soname):
    """Skip the calling test unless the shared library ``soname`` loads."""
    try:
        ctypes.CDLL(soname)
    except OSError:
        pytest.skip(f"needs {SYSTEM_LIBRARIES[soname]}")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """With ``COSIM_NO_SKIP=1``, a skipped test is a failed test (CI must run everything)."""
    outcome = yield
    report = outcome.get_result()
    if report.skipped and os.environ.get("COSIM_NO_SKIP") == "1" and not hasattr(report, "wasxfail"):
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
        report.outcome = "failed"
        report.longrepr = f"skipped, and COSIM_NO_SKIP=1 forbids skips: {reason}"


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """Every project FMU, built from the current sources."""
    from cosim.fmubuild.build import build_all

    d = tmp_path_factory.mktemp("fmus")
    build_all(d)
    os.environ["COSIM_FMU_DIR"] = str(d)
    return d


@pytest.fixture
def write_scenario(tmp_path):
    """Write a scenario text into tmp_path and return its path."""

    def _write(text, name="scenario.toml"):
        p = tmp_path / name
        p.write_text(text)
        return p

    return _write


@pytest.fixture
def unwritable_folder(tmp_path, monkeypatch):
    """An empty folder ``tmp_path/ro`` in which creating a folder raises PermissionError
    (simulated: the tests may run as root, who may write anywhere)."""
    import errno

    out = tmp_path / "ro"
    out.mkdir()
    real_mkdir = Path.mkdir

    def refuse(self, *args, **kwargs):
        if self.parent == out:
            raise PermissionError(errno.EACCES, "Permission denied", str(self))
        return real_mkdir(self, *args, **kwargs)

    monkeypatch.setattr(Path, "mkdir", refuse)
    return out


@pytest.fixture(params=["native", "python"])
def stepping(request, monkeypatch):
    """Run the test with the master's compiled per-step helper and with its Python loop (the
    switch of :meth:`cosim.engine.options.RunOptions.from_environment`, which the CLI's
    subprocesses see too)."""
    import cosim.engine.native

    if request.param == "native" and cosim.engine.native.step_function() is None:
        pytest.skip("no C compiler: the master steps in Python only")
    monkeypatch.setenv("COSIM_NATIVE", "1" if request.param == "native" else "0")
    return request.param
