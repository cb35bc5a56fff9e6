"""A non-editable install works from any folder: `pip install .`, then `cosim reproduce`.

The project is installed (without its dependencies, which this environment has) into a
target folder that is put first on ``PYTHONPATH``, and run from an empty working folder
with the user folders (``XDG_CACHE_HOME``, ``XDG_DATA_HOME``) in the test's folder: the
installed copy must find its scenarios as package data, build its FMUs into the user cache
and write its results into the user data folder, leaving the working folder empty.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys

from conftest import ROOT


def _copy_sources(dest):
    shutil.copytree(ROOT, dest, ignore=shutil.ignore_patterns(
        ".git", "build", "results", "*.egg-info", "__pycache__", ".pytest_cache", ".hypothesis"))


def test_installed_copy_reproduces_from_another_folder(tmp_path):
    src, target, cwd = tmp_path / "src", tmp_path / "site", tmp_path / "work"
    _copy_sources(src)
    cwd.mkdir()
    pip = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target),
                          str(src)], capture_output=True, text=True, timeout=600)
    assert pip.returncode == 0, pip.stderr[-2000:]
    assert (target / "cosim" / "_scenarios" / "auv" / "hover.toml").is_file()
    env = {k: v for k, v in os.environ.items() if not k.startswith("COSIM_")}
    env.update(PYTHONPATH=str(target), XDG_CACHE_HOME=str(tmp_path / "cache"),
               XDG_DATA_HOME=str(tmp_path / "data"), MPLBACKEND="Agg")
    where = subprocess.run([sys.executable, "-c", "import cosim, cosim.locations as l; "
                            "print(cosim.__file__); print(l.checkout_root())"],
                           cwd=cwd, env=env, capture_output=True, text=True, timeout=60)
    assert where.stdout.split() == [str(target / "cosim" / "__init__.py"), "None"], where.stderr
    proc = subprocess.run([sys.executable, "-m", "cosim", "reproduce", "--only", "auv"], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    report = tmp_path / "data" / "adrc-cosim" / "results" / "reproduction" / "report.md"
    assert report.is_file() and str(report) in proc.stdout
    fmus = list((tmp_path / "cache" / "adrc-cosim").glob("*/fmus/AuvPlant.fmu"))
    assert len(fmus) == 1
    from cosim.fmubuild.export_layer import LAYER_VERSION, layer_of_fmu  # built from the installed C source

    assert layer_of_fmu(fmus[0]) == LAYER_VERSION
    assert list(cwd.iterdir()) == []  # nothing written into the working folder
