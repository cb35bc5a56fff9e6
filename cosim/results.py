"""Results of a run: a numpy structured array plus what is written to disk.

A run directory holds

``signals.csv``
    header ``time [s],component.variable [unit],...``; one row per recorded step,
    written as the run goes (flushed in blocks) so that a fault keeps what was computed;
``metrics.json``
    the scenario's metrics, by name;
``run.json``
    scenario, coupling, versions, seeds, wall time, steps done, completed or not, error;
``*.png``
    the scenario's figures.
"""
from __future__ import annotations

import json
import os
import platform
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

import numpy as np

RESULT_FILES = ("signals.csv", "metrics.json", "run.json")


@dataclass
class RunResult:
    """What a run produced.

    Attributes
    ----------
    signals : numpy.ndarray
        Structured array with field ``time`` and one float field per recorded
        ``component.variable``.
    units : dict
        Field name -> unit string (``""`` when the FMU declares none).
    completed : bool
        False when the run stopped on a fault or an interruption.
    error : str or None
        The fault's message.
    ended_by : str or None
        Why the run ended before its stop time without a fault (an FMU ended it).
    """

    scenario: object
    coupling: str
    signals: np.ndarray
    units: dict
    completed: bool
    steps_done: int
    wall_time: float
    error: str | None = None
    metrics: dict = field(default_factory=dict)
    out_dir: Path | None = None
    ended_by: str | None = None

    def __getitem__(self, name):
        return self.signals[name]


#: numpy field type of a recorded variable, by FMI type
FIELD_TYPES = {"Real": "f8", "Integer": "i4", "Enumeration": "i4", "Boolean": "?"}


def structured(names, rows, types=None):
    """A structured array with one field per name from a 2-D array of rows: float64, or by
    ``types`` (``{name: FMI type}``) int32 for Integer and Enumeration, bool for Boolean."""
    types = types or {}
    dtype = np.dtype([(n, FIELD_TYPES.get(types.get(n, "Real"), "f8")) for n in names])
    out = np.empty(rows.shape[0], dtype=dtype)
    for i, n in enumerate(names):
        out[n] = rows[:, i]
    return out


class SignalWriter:
    """Writes ``signals.csv`` incrementally: header first, then blocks of rows."""

    def __init__(self, path, names, units, types=None):
        self.path = Path(path)
        self._f = open(self.path, "w", encoding="utf-8", newline="\n")
        header = ",".join(f"{n} [{units.get(n) or '1'}]" for n in names)
        self._f.write(header + "\n")
        self._f.flush()
        types = types or {}
        # Integer, Enumeration and Boolean columns are written as integers (Booleans 0/1)
        self._formats = None
        if any(types.get(n, "Real") != "Real" for n in names):
            self._formats = [(lambda v: repr(float(v))) if types.get(n, "Real") == "Real"
                             else (lambda v: str(int(v))) for n in names]

    def write(self, rows):
        if len(rows):
            if self._formats is None:
                text = "\n".join(",".join(repr(float(v)) for v in row) for row in rows)
            else:
                fmts = self._formats
                text = "\n".join(",".join(f(v) for f, v in zip(fmts, row)) for row in rows)
            with self._named_errors():
                self._f.write(text + "\n")
                self._f.flush()

    def close(self):
        if not self._f.closed:
            try:
                with self._named_errors():
                    self._f.flush()
                    os.fsync(self._f.fileno())
            finally:
                try:
                    self._f.close()
                except OSError:
                    pass  # the error was named above

    def _named_errors(self):
        """Re-raise an ``OSError`` of a write (which names no file) with this file's path."""
        import contextlib

        @contextlib.contextmanager
        def named():
            try:
                yield
            except OSError as exc:
                if exc.filename is None:
                    raise OSError(exc.errno, exc.strerror or str(exc), str(self.path)) from None
                raise

        return named()


def read_signals(path):
    """Read a ``signals.csv`` back into a structured array (field names without units)."""
    path = Path(path)
    with open(path, encoding="utf-8") as f:
        header = f.readline().rstrip("\n").split(",")
    names = [h.rsplit(" [", 1)[0] for h in header]
    rows = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return structured(names, rows.reshape(-1, len(names)))


_VERSIONS = None


def versions():
    """Versions of the tools a result depends on (read once per process: the package
    metadata lookup costs milliseconds, as much as a whole short run)."""
    global _VERSIONS
    if _VERSIONS is None:
        out = {"python": platform.python_version()}
        for dist in ("adrc-cosim", "numpy", "scipy", "fmpy", "pythonfmu"):
            try:
                out[dist] = metadata.version(dist)
            except metadata.PackageNotFoundError:
                out[dist] = None
        _VERSIONS = out
    return dict(_VERSIONS)


def write_json(path, obj):
    """Write JSON atomically (temporary file + rename)."""
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n")
    os.replace(tmp, path)


def clean_json(value):
    """Replace NaN and infinities by None so the JSON stays standard."""
    if isinstance(value, float):
        return value if np.isfinite(value) else None
    if isinstance(value, dict):
        return {k: clean_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [clean_json(v) for v in value]
    if isinstance(value, np.generic):
        return clean_json(value.item())
    return value
