"""The worker's side of a sweep: runs whose inputs travel with them, results sent back.

A sweep's worker shares nothing with the client but the dask scheduler. A run's task
(:func:`run_point`) gets its series (:class:`SeriesInput`: the scenario as loaded and
checked at the client, and the sha256 of each component's FMU) and the bytes of those
FMUs, which the client scatters once per content (``client.scatter``, keyed
``cosim-fmu-<sha256>``): dask moves them to a worker once and keeps them there while the
sweep holds them. The worker writes each FMU into its own cache,
``<cache>/fmus/<sha256>.fmu`` (:func:`cache_root`: ``$COSIM_WORKER_CACHE``, else the dask
worker's local directory), checks its hash, and runs into a scratch folder of the cache.
The task returns the run's record with the bytes of the files the run wrote
(``run.json``, ``signals.csv``, ``metrics.json``); the scratch folder is then removed,
and the client writes the files under its ``--out``. Nothing on the worker reads a path
of the client.

A worker must run the client's cosim: :func:`run_point` refuses a task whose
:func:`cosim.reproduction.reuse.engine_fingerprint` (the version and a digest of the cosim sources) is
not the worker's, and the client checks every worker before it gives it a run.
"""
from __future__ import annotations

import dataclasses
import hashlib
import os
import shutil
import tempfile
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

from ..errors import CosimError, WorkerMismatch
from ..outputs.results import clean_json

#: the files of a run that go back to the client (all but the folder's own bookkeeping)
_SKIPPED = (".cosim-owned.json",)


@dataclass(frozen=True)
class SeriesInput:
    """What a worker needs for the runs of one series, besides the FMU bytes.

    Attributes
    ----------
    scenario : cosim.engine.scenario.Scenario
        As loaded at the client (its component ``fmu_path`` are the client's paths, and
        replaced on the worker by the cached files).
    fmu_sha256 : dict
        ``{component: sha256 of its FMU}``.
    """

    scenario: object
    fmu_sha256: dict

    @property
    def digests(self):
        """The distinct FMU digests, in the order their bytes are passed to a task."""
        return sorted(set(self.fmu_sha256.values()))


def cache_root():
    """The worker's own cache folder: ``$COSIM_WORKER_CACHE``, else ``cosim-cache`` in the
    dask worker's local directory (or in the temporary folder outside a worker)."""
    env = os.environ.get("COSIM_WORKER_CACHE")
    if env:
        return Path(env)
    try:
        from distributed import get_worker

        return Path(get_worker().local_directory) / "cosim-cache"
    except (ImportError, ValueError):
        return Path(tempfile.gettempdir()) / f"cosim-cache-{os.getuid()}"


def cached_fmu(cache, sha256, data):
    """The path of the FMU of digest ``sha256`` in ``cache``, written from ``data`` when
    missing (atomically, after checking the digest).

    Raises
    ------
    CosimError
        ``data`` does not have the digest ``sha256``.
    """
    path = Path(cache) / "fmus" / f"{sha256}.fmu"
    if path.is_file():
        return path
    if hashlib.sha256(data).hexdigest() != sha256:
        raise CosimError(f"the FMU received for sha256 {sha256[:12]}... has another digest")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{sha256}.{os.getpid()}.{uuid.uuid4().hex}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)
    return path


def _local_scenario(series, fmu_bytes, cache):
    """The series' scenario with each component's FMU replaced by the worker's cached copy."""
    by_digest = dict(zip(series.digests, fmu_bytes))
    comps = tuple(dataclasses.replace(c, fmu_path=cached_fmu(cache, series.fmu_sha256[c.name],
                                                             by_digest[series.fmu_sha256[c.name]]))
                  for c in series.scenario.components)
    return dataclasses.replace(series.scenario, components=comps)


def _collect_files(folder):
    """``{name: bytes}`` of the files a run wrote into ``folder`` (top level)."""
    files = {}
    if folder.is_dir():
        for p in sorted(folder.iterdir()):
            if p.is_file() and p.name not in _SKIPPED:
                files[p.name] = p.read_bytes()
    return files


def _worker_address():
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return None


def run_point(series, fmu_bytes, values, fingerprint):
    """Run one sweep point on this worker; the dask task of a sweep.

    Parameters
    ----------
    series : SeriesInput
    fmu_bytes : list of bytes
        The FMUs' contents, in the order of ``series.digests``.
    values : dict
        ``{"component.variable": value}`` of this point.
    fingerprint : dict
        The client's :func:`cosim.reproduction.reuse.engine_fingerprint`.

    Returns
    -------
    dict
        ``status`` (completed or failed), ``metrics``, ``error``, ``wall_s``, ``worker``
        and ``files`` (``{name: bytes}``, what the run wrote). A run's fault is recorded,
        never raised.

    Raises
    ------
    WorkerMismatch
        This worker's cosim is not the client's (no run is made).
    """
    from ..engine.run import run
    from ..digests import engine_fingerprint
    from ..engine.scenario import with_values

    mine = engine_fingerprint()
    if mine != fingerprint:
        raise WorkerMismatch(f"worker cosim {mine['version']} (sources {mine['sources'][:12]}) is not the "
                             f"client's {fingerprint['version']} (sources {fingerprint['sources'][:12]})")
    t0 = time.perf_counter()
    cache = cache_root()
    scratch = cache / "runs" / uuid.uuid4().hex
    record = {"status": "failed", "metrics": {}, "error": None, "wall_s": None, "worker": _worker_address()}
    try:
        scn = with_values(_local_scenario(series, fmu_bytes, cache), values)
        res = run(scn, out_dir=scratch, figures=False, keep_signals=False)
        record.update(status="completed", metrics=clean_json(res.metrics))
    except CosimError as exc:
        record["error"] = str(exc)
    except Exception as exc:  # a bug must not stop the sweep: record it
        record["error"] = f"{type(exc).__name__}: {exc}"
    record["wall_s"] = round(time.perf_counter() - t0, 4)
    try:
        record["files"] = _collect_files(scratch)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return record
