"""Results of a run: a numpy structured array plus what is written to disk.

A run directory holds

``signals.csv``
    header ``time [s],component.variable [unit],...`` (a variable without a unit is
    ``component.variable`` alone); one row per recorded step,
    written as the run goes (flushed in blocks) so that a fault keeps what was computed;
``metrics.json``
    the scenario's metrics, by name;
``run.json``
    scenario, coupling, versions, seeds, wall time, steps done, completed or not, error,
    ``signal_types`` (the FMI type of each recorded column, which :func:`read_signals` uses);
``*.png``
    the scenario's figures.
"""
from __future__ import annotations

import csv
import io
import json
import os
import platform
import re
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
    metric_reasons : dict
        Metric name -> why it has no value (``None``, ``null`` in ``metrics.json``;
        also ``metric_errors`` in ``run.json``).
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
    metric_reasons: dict = field(default_factory=dict)

    def __getitem__(self, name):
        return self.signals[name]

    def __repr__(self):
        """One line: the scenario, how it ended, its size and where it is (not every sample)."""
        name = getattr(self.scenario, "name", self.scenario)
        state = "completed" if self.completed else f"stopped ({self.error})"
        if self.completed and self.ended_by:
            state = f"ended by an FMU ({self.ended_by})"
        columns = len(self.signals.dtype.names or ()) - 1
        where = f", out_dir={str(self.out_dir)!r}" if self.out_dir is not None else ""
        return (f"<RunResult {name!r}: {state}, {self.steps_done} steps in {self.wall_time:.2f} s, "
                f"{len(self.signals)} rows x {columns} signals, {len(self.metrics)} metrics{where}>")

    def to_pandas(self):
        """The signals as a :class:`pandas.DataFrame`: index ``time`` (s), one column per
        recorded ``component.variable`` (bare names, no units), the units in
        ``df.attrs["units"]`` (``{column: unit}``, ``""`` for none).

        Raises
        ------
        ImportError
            pandas is not installed (one line saying how to install it).
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("RunResult.to_pandas() needs pandas: pip install 'adrc-cosim[pandas]' "
                              "(or pip install pandas)") from None
        columns = [n for n in self.signals.dtype.names if n != "time"]
        df = pd.DataFrame({n: self.signals[n] for n in columns},
                          index=pd.Index(self.signals["time"], name="time"))
        df.attrs["units"] = {n: self.units.get(n, "") for n in columns}
        return df


#: numpy field type of a recorded variable, by FMI type (a String: text, its length set
#: by the longest value)
FIELD_TYPES = {"Real": "f8", "Integer": "i4", "Enumeration": "i4", "Boolean": "?", "String": "U"}


def _field(name, column, fmi_type):
    kind = FIELD_TYPES.get(fmi_type, "f8")
    if kind == "U":
        return name, f"U{max([1, *(len(v) for v in column)])}"
    return name, kind


def structured(names, rows, types=None, strings=None):
    """A structured array with one field per name from a 2-D array of rows: float64, or by
    ``types`` (``{name: FMI type}``) int32 for Integer and Enumeration, bool for Boolean,
    text for String. ``rows`` is numeric (a String value is its index in ``strings``, the
    run's texts) or, from :func:`read_signals`, text cells."""
    types = types or {}
    columns = []
    for i, n in enumerate(names):
        col = rows[:, i]
        if types.get(n) == "String" and strings is not None:
            col = [strings[int(v)] for v in col]
        columns.append(col)
    dtype = np.dtype([_field(n, col, types.get(n, "Real")) for n, col in zip(names, columns)])
    out = np.empty(len(rows), dtype=dtype)
    for n, col in zip(names, columns):
        out[n] = col
    return out


def column_header(name, unit):
    """A column's header in ``signals.csv``: ``name [unit]``, or ``name`` when the variable
    declares no unit (no unit is none: not ``[1]``, which is the unit one)."""
    return f"{name} [{unit}]" if unit else name


def _cell_format(fmi_type, strings):
    """How a value of the exchange buffer is written in ``signals.csv``."""
    if fmi_type == "Real":
        return lambda v: repr(float(v))
    if fmi_type == "String":
        return lambda v: strings[int(v)]
    return lambda v: str(int(v))


class SignalWriter:
    """Writes ``signals.csv`` incrementally: header first, then blocks of rows.

    Real columns as ``repr`` of the double (shortest round trip), Integer, Enumeration and
    Boolean ones as integers (Booleans 0/1), String ones as the text, quoted as the
    :mod:`csv` module quotes (only when it holds a comma, a quote or a line break).
    ``strings`` is the run's list of texts (a String value in ``rows`` is its index).
    """

    def __init__(self, path, names, units, types=None, strings=None):
        self.path = Path(path)
        self._f = open(self.path, "w", encoding="utf-8", newline="\n")
        header = io.StringIO()  # quoted where a name holds a comma (an FMI 3.0 element m[1,2])
        csv.writer(header, lineterminator="\n").writerow(column_header(n, units.get(n)) for n in names)
        self._f.write(header.getvalue())
        self._f.flush()
        types = types or {}
        self._formats = None
        self._csv = any(types.get(n) == "String" for n in names)
        if any(types.get(n, "Real") != "Real" for n in names):
            self._formats = [_cell_format(types.get(n, "Real"), strings) for n in names]

    def _text(self, rows):
        if self._formats is None:
            return "\n".join(",".join(repr(float(v)) for v in row) for row in rows) + "\n"
        fmts = self._formats
        cells = ([f(v) for f, v in zip(fmts, row)] for row in rows)
        if not self._csv:
            return "\n".join(",".join(row) for row in cells) + "\n"
        out = io.StringIO()
        csv.writer(out, lineterminator="\n").writerows(cells)
        return out.getvalue()

    def write(self, rows):
        if len(rows):
            text = self._text(rows)
            with self._named_errors():
                self._f.write(text)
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
    """Read a ``signals.csv`` back into a structured array (field names without units),
    each column with the type it was recorded with.

    The types come from ``signal_types`` in the ``run.json`` beside the file (written by
    every run; float64 for Real, int32 for Integer and Enumeration, bool for Boolean, text
    for String). Without it (a file copied alone, or another tool's) they are inferred
    from the cells: a column whose every cell is an integer (``-?[0-9]+``) is int32, one
    whose cells are all ASCII decimal floats (as ``repr`` writes them, ``nan``, ``inf``)
    is float64, any other is text. Booleans then read as
    int32 0/1, and a String column holding only numbers as numbers.
    """
    path = Path(path)
    with open(path, encoding="utf-8", newline="") as f:
        reader = csv.reader(f)
        header = next(reader, [])
        cells = [row for row in reader if row]
    names = [h.rsplit(" [", 1)[0] for h in header]
    rows = np.array(cells, dtype=object).reshape(-1, len(names))
    types = _recorded_types(path, names) or {n: _inferred_type(rows[:, i]) for i, n in enumerate(names)}
    out = np.empty(len(rows), dtype=[(n, FIELD_TYPES[types[n]]) if types[n] != "String" else
                                     _field(n, rows[:, i], "String") for i, n in enumerate(names)])
    for i, n in enumerate(names):
        col = rows[:, i]
        out[n] = [int(v) != 0 for v in col] if types[n] == "Boolean" else \
            [int(v) for v in col] if types[n] in ("Integer", "Enumeration") else \
            [float(v) for v in col] if types[n] == "Real" else col
    return out


def _recorded_types(csv_path, names):
    """``{column: FMI type}`` from the ``run.json`` beside ``csv_path`` (None when there is
    none, or it does not list exactly these columns)."""
    try:
        info = json.loads((csv_path.parent / "run.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    types = info.get("signal_types") if isinstance(info, dict) else None
    if not isinstance(types, dict) or set(types) != set(names) \
            or not all(t in FIELD_TYPES for t in types.values()):
        return None
    return types


_INTEGER = re.compile(r"-?[0-9]+")
_REAL = re.compile(r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?|[-+]?(?:nan|inf)")


def _inferred_type(column):
    """The FMI type a column of ``signals.csv`` cells reads as (see :func:`read_signals`)."""
    if len(column) and all(_INTEGER.fullmatch(v) for v in column):
        return "Integer"
    return "Real" if all(_REAL.fullmatch(v) for v in column) else "String"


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
