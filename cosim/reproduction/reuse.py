"""Reuse of a reproduction's runs whose inputs have not changed.

A run's result is fixed by its inputs: the bytes of the scenario file, the bytes of every
FMU its components use, and the code that orchestrates and measures it (the ``cosim``
package's sources) on this Python and numpy. :func:`digest` hashes all of them. Beside a
run's files ``cosim reproduce`` writes ``inputs.json`` (the digest, the units, the
coupling) and ``signals.npy`` (the recorded signals, without pickles). When the previous
reproduction in the same output folder holds a run with the same digest, and every file of
it is listed in the folder's ``.cosim-owned.json`` (cosim wrote it, see
:mod:`cosim.outputs.outdir`), :func:`reuse` links (or copies) those files into the new staging
folder and rebuilds the :class:`~cosim.outputs.results.RunResult` from them instead of running
again. Nothing of the previous run is changed: publishing then replaces it with the
identical files, as for any rerun. :func:`reuse_first` also looks in the ``partial-*``
folders that reproductions which did not finish set aside (:mod:`cosim.outputs.outdir`), so the
runs that finished before a fault or Ctrl-C are not run again.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..digests import file_sha256, source_digest
from ..outputs.outdir import OWNED, read_owned
from ..outputs.results import RESULT_FILES, RunResult

#: the files a reusable run adds to its folder
REUSE_FILES = ("inputs.json", "signals.npy")
_FORMAT = 1


@lru_cache(maxsize=1)
def _engine_digest():
    """:func:`cosim.digests.source_digest` and this module's format."""
    return hashlib.sha256(f"{source_digest()}|{_FORMAT}".encode()).hexdigest()


def digest(scenario):
    """sha256 of everything that fixes the scenario's result (see the module docstring)."""
    h = hashlib.sha256(_engine_digest().encode())
    h.update(Path(scenario.path).read_bytes())
    for c in sorted(scenario.components, key=lambda c: c.name):
        h.update(f"{c.name}={file_sha256(c.fmu_path)}".encode())
    return h.hexdigest()


def run_files(scenario):
    """The files of one reproduction run, relative to its folder."""
    return [*RESULT_FILES, *(f"{f['name']}.png" for f in scenario.figures), *REUSE_FILES]


def save(res, folder, key_digest):
    """Write ``inputs.json`` and ``signals.npy`` of a completed run into ``folder``."""
    folder = Path(folder)
    np.save(folder / "signals.npy", res.signals, allow_pickle=False)
    (folder / "inputs.json").write_text(json.dumps(
        {"format": _FORMAT, "digest": key_digest, "coupling": res.coupling, "units": res.units}))


def reuse(scenario, key, key_digest, previous_root, stage_dir):
    """The previous run of ``key`` as a :class:`RunResult`, its files placed in
    ``stage_dir``; ``None`` when it cannot be reused (absent, other inputs, incomplete, not
    written by cosim, unreadable), and then nothing is left in ``stage_dir``."""
    prev = Path(previous_root) / key
    names = run_files(scenario)
    kind, owned = read_owned(previous_root)
    if kind != "reproduce" or not all(f"{key}/{n}" in owned for n in names):
        return None
    if f"{key}/{OWNED}" in owned:  # the run's own list: the rerun's folder is the fresh one's
        names.append(OWNED)
    placed = []
    try:
        inputs = json.loads((prev / "inputs.json").read_text())
        run = json.loads((prev / "run.json").read_text())
        if inputs.get("format") != _FORMAT or inputs.get("digest") != key_digest or not run.get("completed"):
            return None
        metrics = json.loads((prev / "metrics.json").read_text())
        signals = np.load(prev / "signals.npy", allow_pickle=False)
        Path(stage_dir).mkdir(parents=True, exist_ok=True)
        for n in names:
            placed.append(_link_or_copy(prev / n, Path(stage_dir) / n))
        return RunResult(scenario=scenario, coupling=inputs["coupling"], signals=signals, units=inputs["units"],
                         completed=True, steps_done=int(run["steps_done"]), wall_time=float(run["wall_time_s"]),
                         metrics=metrics, out_dir=Path(stage_dir))
    except (OSError, ValueError, KeyError, TypeError):
        for dst in placed:
            dst.unlink(missing_ok=True)
        return None


def reuse_first(scenario, key, key_digest, roots, stage_dir):
    """:func:`reuse` from the first of ``roots`` (folders of earlier reproductions) that
    holds a reusable run of ``key``; ``None`` when none does."""
    for root in roots:
        res = reuse(scenario, key, key_digest, root, stage_dir)
        if res is not None:
            return res
    return None


def _link_or_copy(src, dst):
    """Hard-link ``src`` to the new path ``dst`` (a copy across file systems); never
    writes into an existing ``dst`` (it could be a link to a finished run's file)."""
    try:
        os.link(src, dst)
    except FileExistsError:
        raise
    except OSError:
        with open(src, "rb") as fin, open(dst, "xb") as fout:
            shutil.copyfileobj(fin, fout)
        shutil.copystat(src, dst)
    return dst
