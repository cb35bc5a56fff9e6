"""Every command of the manual runs: the docs cannot rot.

A fenced block whose info string is ``console`` holds commands, each on a line that starts
with ``$ `` (lines without it are the output the page shows, not checked). The blocks of one
page run in order, in one fresh folder holding a copy of ``docs/`` and ``scenarios/`` (so a
page can build, run and read what an earlier block wrote, and nothing lands in the
checkout), with the session's FMUs (``COSIM_FMU_DIR``, also as ``build/fmus``), results under the folder
(``COSIM_RESULTS_DIR``) and ``HOME`` in it. Each command must exit 0, unless the line ends
with ``# exit N``, which it must then return. Heavy commands are cut where the page runs them:
a ``cosim reproduce`` without ``--only`` gets ``--only auv``, and ``--workers 1`` everywhere
(two workers of a 2-core CI machine are already the test runner's). The whole page set
should take well under 2 minutes.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
PAGES = sorted([*DOCS.glob("*.md"), ROOT / "README.md"])
BLOCK = re.compile(r"^[ \t]*```console\n(.*?)^[ \t]*```", re.S | re.M)
EXIT = re.compile(r"\s+#\s*exit\s+(\d+)\s*$")


def commands(page):
    """The ``$ `` lines of the page's console blocks, in order: ``(command, exit code)``."""
    out = []
    for block in BLOCK.findall(page.read_text(encoding="utf-8")):
        for line in block.splitlines():
            line = line.strip()
            if line.startswith("$ "):
                cmd = line[2:].strip()
                m = EXIT.search(cmd)
                out.append((cmd[:m.start()] if m else cmd, int(m.group(1)) if m else 0))
    return out


def cut(cmd):
    """A heavy command cut to what a test may run."""
    if re.match(r"cosim reproduce\b", cmd) and "--only" not in cmd:
        cmd += " --only auv"
    if re.match(r"cosim (reproduce|sweep)\b", cmd) and "--workers" not in cmd:
        cmd += " --workers 1"
    return cmd


def test_the_manual_has_commands():
    assert sum(len(commands(p)) for p in PAGES) >= 5


@pytest.mark.parametrize("page", [p for p in PAGES if commands(p)], ids=lambda p: p.name)
def test_every_command_of_the_page_runs(page, fmu_dir, tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    for folder in ("docs", "scenarios"):
        shutil.copytree(ROOT / folder, work / folder)
    (work / "build").mkdir()
    (work / "build" / "fmus").symlink_to(fmu_dir)  # the pages name our FMUs as build/fmus/...
    bin_dir = Path(sys.executable).parent
    env = {**os.environ, "COSIM_FMU_DIR": str(fmu_dir), "COSIM_RESULTS_DIR": str(work / "results"),
           "HOME": str(work), "MPLBACKEND": "Agg", "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}"}
    for cmd, code in commands(page):
        cmd = cut(cmd)
        proc = subprocess.run(cmd, shell=True, cwd=work, env=env, capture_output=True, text=True,
                              timeout=300)
        assert proc.returncode == code, f"{page.name}: `{cmd}` exited {proc.returncode}:\n{proc.stderr[-2000:]}"
