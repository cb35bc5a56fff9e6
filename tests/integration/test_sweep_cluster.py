"""Sweeps on a real dask cluster whose workers share nothing with the client but the scheduler.

A ``dask scheduler`` (without cosim: it only passes the runs on) and ``dask worker``
processes started here. Each worker runs in its own mount namespace (``unshare -m``) with
empty tmpfs mounts over the client's folders (the worktree, the test's client folder, the
FMU folder), and imports cosim from a copy of the package in its own folder. Where mount
namespaces are not permitted the workers run in separate folders, and
:func:`test_no_client_path_reaches_a_worker` (which never needs them) still holds.
"""
from __future__ import annotations

import contextlib
import json
import os
import pickle
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

import cosim
from cosim.digests import engine_fingerprint
from cosim.engine.scenario import with_values
from cosim.sweep.sweeps import file_sha256, load_sweep, series_input

ROOT = Path(cosim.__file__).resolve().parents[1]
DASK = str(Path(sys.executable).parent / "dask")
SCENARIO = (ROOT / "scenarios" / "auv" / "transition_leso_on.toml").read_text().replace(
    "stop = 30.0", "stop = 1.0").replace("window = [10.0, 25.0]", "window = [0.2, 1.0]")
SWEEP = """
[sweep]
name = "apart"
metrics = ["error"]

[sweep.series]
leso = "scn.toml"

[[parameters]]
target = "controller.omega_o"
values = [0.8, 1.5, 3.0, 4.0]
"""
NO_COSIM = '''import sys
class _NoCosim:
    def find_spec(self, name, path=None, target=None):
        if name == "cosim" or name.startswith("cosim."):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
sys.meta_path.insert(0, _NoCosim())
'''


def _unshare_works():
    try:
        return subprocess.run(["unshare", "-m", "true"], capture_output=True, timeout=10).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


UNSHARE = _unshare_works()


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _site(folder, kind):
    """A PYTHONPATH folder for a worker: a copy of cosim ("same"), a copy with one source
    line added ("other": another cosim at the same version string), or cosim hidden ("none")."""
    folder.mkdir(parents=True)
    if kind == "none":
        (folder / "sitecustomize.py").write_text(NO_COSIM)
        return folder
    shutil.copytree(Path(cosim.__file__).parent, folder / "cosim", ignore=shutil.ignore_patterns("__pycache__"))
    if kind == "other":
        with open(folder / "cosim" / "metrics.py", "a") as f:
            f.write("\n# another build of cosim\n")
    return folder


class Cluster:
    """A scheduler without cosim, and workers each in a folder (and mount namespace) of its own."""

    def __init__(self, tmp_path, hidden):
        self.tmp, self.hidden = tmp_path, [str(p) for p in hidden]
        self.port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.procs, self.homes = [], []
        self._start([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(self.port), "--no-dashboard"],
                    _site(tmp_path / "scheduler_site", "none"), tmp_path)
        deadline = time.time() + 60
        while time.time() < deadline:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", self.port)) == 0:
                    return
            time.sleep(0.1)
        raise RuntimeError("the scheduler did not start")

    def _start(self, cmd, site, home, prelude=""):
        env = {k: v for k, v in os.environ.items() if k not in ("COSIM_FMU_DIR", "PYTHONPATH")}
        env.update(PYTHONPATH=str(site), HOME=str(home), TMPDIR=str(home))
        if UNSHARE and prelude:
            cmd = ["unshare", "-m", "sh", "-c", f"{prelude} && exec {shlex.join(cmd)}"]
        proc = subprocess.Popen(cmd, cwd=home, env=env, start_new_session=True,
                                stdout=subprocess.DEVNULL, stderr=open(home / "log.txt", "w"))
        self.procs.append(proc)
        return proc

    def add_worker(self, kind="same", nanny=True, shadow_fmus=None):
        """Start a worker of ``kind`` (see :func:`_site`); ``shadow_fmus`` = (path, folder):
        the worker sees ``folder``'s files at the client's FMU path ``path``."""
        home = self.tmp / f"worker{len(self.homes)}"
        home.mkdir()
        self.homes.append(home)
        site = _site(home / "site", kind)
        mounts = [f"mount -t tmpfs cosim-hidden {shlex.quote(p)}" for p in self.hidden]
        if shadow_fmus is not None:
            target = shlex.quote(str(shadow_fmus[0]))  # may lie in a hidden folder: made in its tmpfs
            mounts.append(f"mkdir -p {target} && cp -r {shlex.quote(str(shadow_fmus[1]))}/. {target}/")
        cmd = [DASK, "worker", self.address, "--nthreads", "1", "--no-dashboard",
               "--local-directory", str(home / "dask"), *([] if nanny else ["--no-nanny"])]
        return self._start(cmd, site, home, " && ".join(mounts))

    def wait_for(self, n):
        from dask.distributed import Client

        with Client(self.address, timeout="30s") as client:
            client.wait_for_workers(n, timeout=90)
            return client.nthreads()

    def run_on_workers(self, fn, *args):
        from dask.distributed import Client

        with Client(self.address, timeout="30s") as client:
            return client.run(fn, *args, on_error="return")

    def close(self):
        for p in self.procs:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=30)


@pytest.fixture
def client_side(tmp_path, fmu_dir):
    """The client's folder: the sweep file (relative paths), its scenario; and the folders a
    worker must not see."""
    folder = tmp_path / "client"
    folder.mkdir()
    (folder / "scn.toml").write_text(SCENARIO)
    (folder / "sw.toml").write_text(SWEEP)
    return folder, [ROOT, folder, fmu_dir]


@pytest.fixture
def cluster(tmp_path, client_side):
    c = Cluster(tmp_path, client_side[1])
    yield c
    c.close()


def sweep_cli(folder, address, fmu_dir, *extra, timeout=180):
    """``cosim sweep sw.toml --out out`` run in the client's folder (relative paths)."""
    env = {**os.environ, "COSIM_FMU_DIR": str(fmu_dir)}
    return subprocess.run([sys.executable, "-m", "cosim", "sweep", "sw.toml", "--scheduler", address,
                           "--out", "out", "--fmu-dir", str(fmu_dir), *extra], cwd=folder, env=env,
                          capture_output=True, text=True, timeout=timeout)


def alone(folder, fmu_dir, omega):
    base = cosim.load_scenario(folder / "scn.toml", fmu_dir=fmu_dir)
    return cosim.run(with_values(base, {"controller.omega_o": omega})).metrics["error"]


def test_no_client_path_reaches_a_worker(client_side, fmu_dir):
    """What a run's task carries (its series, FMU bytes, values, the cosim fingerprint)
    names no folder of the client; this holds with or without mount namespaces."""
    folder, _ = client_side
    sweep = load_sweep(folder / "sw.toml", fmu_dir=fmu_dir)
    shipped = pickle.dumps((series_input(sweep, "leso"), [r.values for r in sweep.runs()], engine_fingerprint()))
    for path in (folder, fmu_dir, ROOT, Path(os.getcwd())):
        assert str(path).encode() not in shipped, path
    assert b"scn.toml" in shipped  # the scenario is named by its file name


def test_a_sweep_on_workers_that_see_none_of_the_client_files(cluster, client_side, fmu_dir, tmp_path):
    folder, _ = client_side
    shadow = tmp_path / "other_build"  # the second worker sees another build at the FMU path
    shutil.copytree(fmu_dir, shadow)
    for fmu in shadow.glob("*.fmu"):
        fmu.write_bytes(b"not this FMU")
    cluster.add_worker()
    cluster.add_worker(shadow_fmus=(fmu_dir, shadow) if UNSHARE else None)
    cluster.wait_for(2)
    if UNSHARE:  # the workers see none of the client's files
        for path in (folder / "sw.toml", folder / "scn.toml", ROOT / "cosim" / "sweep.py"):
            assert list(cluster.run_on_workers(os.path.exists, str(path)).values()) == [False, False]
        sizes = cluster.run_on_workers(os.path.getsize, str(fmu_dir / "AuvPlant.fmu")).values()
        # one worker sees no FMU there, the other its own other build
        assert sorted(v if isinstance(v, int) else -1 for v in sizes) == [-1, len(b"not this FMU")]

    done = sweep_cli(folder, cluster.address, fmu_dir)
    assert done.returncode == 0, done.stderr
    assert "4 runs: 4 completed (0 reused), 0 failed, 0 interrupted; 0 workers lost, 0 refused" in done.stdout
    out = folder / "out"
    info = json.loads((out / "sweep.json").read_text())
    assert info["completed_runs"] == 4 and info["reused"] == 0 and info["refused_workers"] == {}
    rows = {json.loads(p.read_text())["values"]["controller.omega_o"]: p.parent
            for p in (out / "runs").glob("*/sweep_run.json")}
    assert sorted(rows) == [0.8, 1.5, 3.0, 4.0]
    fmus = {c.name: file_sha256(c.fmu_path) for c in cosim.load_scenario(folder / "scn.toml", fmu_dir=fmu_dir).components}
    workers = set()
    for omega, run_dir in rows.items():
        rec = json.loads((run_dir / "sweep_run.json").read_text())
        assert rec["metrics"]["error"] == alone(folder, fmu_dir, omega)  # equal to a local run
        run_info = json.loads((run_dir / "run.json").read_text())
        assert run_info["fmu_sha256"] == fmus and run_info["cosim"] == engine_fingerprint()
        assert run_info["scenario"] == str(folder / "scn.toml")  # the client's paths
        assert (run_dir / "signals.csv").is_file()
        workers.add(rec["worker"])
    assert len(workers) == 2  # both workers ran some
    for home in cluster.homes:  # nothing of a run stays on a worker, but its FMU cache
        assert not [p for p in home.rglob("*") if p.name in ("signals.csv", "run.json", "sweep_run.json")]

    again = sweep_cli(folder, cluster.address, fmu_dir)
    assert again.returncode == 0 and "4 completed (4 reused)" in again.stdout, again.stdout


def test_workers_without_cosim_or_with_another_are_refused(cluster, client_side, fmu_dir):
    """No worker: one line, exit 1. Workers without cosim or with another cosim (same
    version string, other sources): refused in one line each, never given a run, exit 1.
    A right worker joins: the sweep completes beside the refused ones."""
    folder, _ = client_side
    t0 = time.monotonic()
    nobody = sweep_cli(folder, cluster.address, fmu_dir, "--worker-wait", "2")
    assert nobody.returncode == 1 and time.monotonic() - t0 < 60
    err = nobody.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cosim: error: sweep stopped: no worker can take runs "
                                               "(0 connected, 0 refused, 0 lost, none usable for 2 s); "
                                               "0 of 4 runs completed (0 reused), 0 failed, 4 not run"), err

    cluster.add_worker("none")
    cluster.add_worker("other")
    cluster.wait_for(2)
    refused = sweep_cli(folder, cluster.address, fmu_dir, "--worker-wait", "2")
    err = refused.stderr.strip().splitlines()
    assert refused.returncode == 1 and len(err) == 3, err
    assert sum("it cannot load cosim (ModuleNotFoundError: No module named 'cosim')" in e for e in err) == 1, err
    assert sum("it runs cosim 0.1.0 with sources" in e for e in err) == 1
    assert err[-1].startswith("cosim: error: sweep stopped: no worker can take runs (2 connected, 2 refused")
    info = json.loads((folder / "out" / "sweep.json").read_text())
    assert info["completed_runs"] == 0 and info["interrupted"] == 4 and len(info["refused_workers"]) == 2

    cluster.add_worker("same")
    cluster.wait_for(3)
    mixed = sweep_cli(folder, cluster.address, fmu_dir, "--worker-wait", "2")
    assert mixed.returncode == 0, mixed.stderr
    assert "4 completed (0 reused), 0 failed, 0 interrupted; 0 workers lost, 2 refused" in mixed.stdout
    for p in (folder / "out" / "runs").glob("*/sweep_run.json"):
        rec = json.loads(p.read_text())
        assert rec["metrics"]["error"] == alone(folder, fmu_dir, rec["values"]["controller.omega_o"])


def test_all_workers_lost_is_one_line_exit_1_with_counts_from_disk(cluster, client_side, fmu_dir):
    """Workers without a nanny killed mid-sweep: each loss said, then one line, exit 1."""
    folder, _ = client_side
    (folder / "sw.toml").write_text(SWEEP.replace("values = [0.8, 1.5, 3.0, 4.0]", "linspace = [0.5, 4.0, 400]"))
    workers = [cluster.add_worker(nanny=False) for _ in range(2)]
    cluster.wait_for(2)
    env = {**os.environ, "COSIM_FMU_DIR": str(fmu_dir)}
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "sweep", "sw.toml", "--scheduler", cluster.address,
                             "--out", "out", "--fmu-dir", str(fmu_dir), "--worker-wait", "2"], cwd=folder, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    runs = folder / "out" / "runs"
    deadline = time.time() + 90
    while time.time() < deadline and len(list(runs.glob("*/sweep_run.json"))) < 3 and proc.poll() is None:
        time.sleep(0.05)
    for w in workers:
        os.killpg(w.pid, signal.SIGKILL)
    out, err = proc.communicate(timeout=120)
    err = err.strip().splitlines()
    assert proc.returncode == 1, err
    assert sum(e.startswith("cosim: note: lost worker tcp://") for e in err) == 2, err
    assert err[-1].startswith("cosim: error: sweep stopped: no worker can take runs (2 connected, 0 refused, "
                              "2 lost, none usable for 2 s)")
    info = json.loads((folder / "out" / "sweep.json").read_text())
    on_disk = sum(json.loads(p.read_text())["status"] == "completed" for p in runs.glob("*/sweep_run.json"))
    assert info["completed_runs"] == on_disk >= 3 and on_disk + info["interrupted"] == 400
    assert len(info["lost_workers"]) == 2 and f"{on_disk} of 400 runs completed" in err[-1]
