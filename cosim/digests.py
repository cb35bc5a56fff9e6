"""What identifies a run's inputs: the sha256 of a file, and the fingerprint of this cosim.

A ``run.json`` records both (``fmu_sha256``, ``cosim``); the reproduction's reuse keys runs
by them, and a sweep refuses a worker whose fingerprint is not the client's.
"""
from __future__ import annotations

import hashlib
import os
import sys
from functools import lru_cache
from pathlib import Path

_FILE_DIGESTS = {}


def file_sha256(path):
    """The sha256 (hex) of a file, cached per (path, mtime_ns, size) in this process."""
    path = Path(path).resolve()
    st = os.stat(path)
    key = (str(path), st.st_mtime_ns, st.st_size)
    if key not in _FILE_DIGESTS:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        _FILE_DIGESTS[key] = h.hexdigest()
    return _FILE_DIGESTS[key]


@lru_cache(maxsize=1)
def source_digest():
    """sha256 of the ``cosim`` package's Python and C sources and the Python and numpy
    versions: the version string is 0.1.0 at every commit, so it alone says too little."""
    import numpy as np

    h = hashlib.sha256(f"{sys.version}|{np.__version__}".encode())
    root = Path(__file__).parent
    for p in sorted(root.rglob("*")):
        if p.suffix in (".py", ".c") and "__pycache__" not in p.parts:
            h.update(p.relative_to(root).as_posix().encode())
            h.update(p.read_bytes())
    return h.hexdigest()


def engine_fingerprint():
    """What a sweep worker must share with the client to give the client's results: the
    installed adrc-cosim version and :func:`source_digest`."""
    from .outputs.results import versions

    return {"version": versions()["adrc-cosim"], "sources": source_digest()}
