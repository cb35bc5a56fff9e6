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
import ctypes
import io
import json
import os
import platform
import re
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

import numpy as np

from ..errors import OutputError, describe_os_error

RESULT_FILES = ("signals.csv", "metrics.json", "run.json")


@dataclass
class RunResult:
    """What a run produced.

    Attributes
    ----------
    signals : numpy.ndarray
        Structured array with field ``time`` and one field per recorded
        ``component.variable``, of its FMI type's numpy type (:data:`FIELD_TYPES`).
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


#: numpy field type of a recorded variable, by its type (the master's names: Real is FMI
#: 3.0's Float64 and Integer its Int32; a String: text, its length set by the longest
#: value; a Binary: ``bytes`` objects)
FIELD_TYPES = {"Real": "f8", "Integer": "i4", "Enumeration": "i4", "Boolean": "?", "String": "U",
               "Float32": "f4", "Int8": "i1", "UInt8": "u1", "Int16": "i2", "UInt16": "u2", "UInt32": "u4",
               "Int64": "i8", "UInt64": "u8", "Binary": "O"}
#: the types whose value the exchange buffer holds as the 64 bits of the integer itself in
#: its double's place (a double holds integers exactly up to 2^53 only): read back with
#: ``view``, never converted
BIT_TYPES = {"Int64": np.int64, "UInt64": np.uint64}
#: the types the exchange buffer holds as an index in the run's table of values (texts,
#: bytes: :class:`cosim.engine.exchange.StringTable`)
TABLE_TYPES = ("String", "Binary")


def _field(name, column, fmi_type):
    kind = FIELD_TYPES.get(fmi_type, "f8")
    if kind == "U":
        return name, f"U{max([1, *(len(v) for v in column)])}"
    return name, kind


def _objects(values):
    """An object array of ``values`` one by one (numpy would make ``bytes`` fixed-width
    ``S``, which drops trailing zero bytes)."""
    out = np.empty(len(values), dtype=object)
    for k, v in enumerate(values):
        out[k] = v
    return out


def buffer_column(column, fmi_type, strings=None):
    """A recorded column of exchange-buffer values (float64) as its type's values: a 64-bit
    integer from its bits (:data:`BIT_TYPES`), a String or Binary from ``strings`` (the
    run's table), any other as it is (numpy converts it to the field type exactly: a
    Float32, an integer of at most 32 bits and a Boolean are exact in a double)."""
    if fmi_type in BIT_TYPES:
        return np.ascontiguousarray(column).view(BIT_TYPES[fmi_type])
    if fmi_type in TABLE_TYPES and strings is not None:
        return _objects([strings[int(v)] for v in column]) if fmi_type == "Binary" else \
            [strings[int(v)] for v in column]
    return column


def structured(names, rows, types=None, strings=None):
    """A structured array with one field per name from a 2-D array of exchange-buffer rows
    (float64), each field of its type's numpy type (:data:`FIELD_TYPES`, by ``types``
    ``{name: type}``; float64 when not given): :func:`buffer_column`, a String or Binary
    value being its index in ``strings``, the run's table."""
    types = types or {}
    columns = [buffer_column(rows[:, i], types.get(n, "Real"), strings) for i, n in enumerate(names)]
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
    """How a value of the exchange buffer is written in ``signals.csv``: a Real as the
    shortest text that reads back as the same double, a Float32 as the shortest that reads
    back as the same float32, a String as its text, a Binary as hex (two digits a byte),
    an integer or Boolean as a decimal integer (a 64-bit one from its bits)."""
    if fmi_type == "Real":
        return lambda v: repr(float(v))
    if fmi_type == "Float32":
        return lambda v: str(np.float32(v))
    if fmi_type == "String":
        return lambda v: strings[int(v)]
    if fmi_type == "Binary":
        return lambda v: strings[int(v)].hex()
    if fmi_type in BIT_TYPES:
        bits = BIT_TYPES[fmi_type]
        return lambda v: str(int(np.float64(v).view(bits)))
    return lambda v: str(int(v))


class SignalWriter:
    """Writes ``signals.csv`` incrementally: header first, then blocks of rows.

    Real columns as ``repr`` of the double (shortest round trip), Float32 ones as the
    shortest float32 text, integer types and Booleans as integers (Booleans 0/1), String
    ones as the text, quoted as the :mod:`csv` module quotes (only when it holds a comma, a
    quote or a line break), Binary ones as hex (:func:`_cell_format`). ``strings`` is the
    run's list of texts and bytes (a String or Binary value in ``rows`` is its index).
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
    every run; :data:`FIELD_TYPES`: float64 for Real, float32 for Float32, int32 for
    Integer and Enumeration, the integer of its width for FMI 3.0's Int8 to UInt64 (exact
    beyond 2^53), bool for Boolean, text for String, ``bytes`` from the hex of a Binary).
    Without it (a file copied alone, or another tool's) they are inferred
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
        out[n] = _cells(rows[:, i], types[n])
    return out


def _cells(column, fmi_type):
    """A column of ``signals.csv`` cells as values of ``fmi_type`` (:func:`read_signals`)."""
    if fmi_type == "Boolean":
        return [int(v) != 0 for v in column]
    if fmi_type == "Binary":
        return _objects([bytes.fromhex(v) for v in column])
    if fmi_type in ("Real", "Float32"):  # a Float32 cell is its shortest float32 text
        return np.array([float(v) for v in column]).astype(FIELD_TYPES[fmi_type])
    if fmi_type == "String":
        return column
    return np.array([int(v) for v in column], dtype=FIELD_TYPES[fmi_type])  # exact, any width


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
    from .outdir import atomic_write_text

    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n")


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


class Recorder:
    """The recorded rows of a run: a preallocated block of exchange-buffer rows (one
    ``memmove`` per row), written to ``signals.csv`` and kept in memory (the kept columns)
    when full. A component in mid-step shows the outputs it held at its last communication
    point.

    Parameters
    ----------
    n_rows : int
        Rows the run records at most (the block is the smaller of this and ``block_rows``).
    names : list of str
        The recorded columns, time first.
    kept_names : list of str or None
        The signals kept in memory besides the time (None: all).
    writer : SignalWriter or None
        Where full blocks go (``signals.csv``).
    block_rows : int
        Rows per flush.
    """

    def __init__(self, n_rows, names, kept_names, writer, block_rows=2048):
        self.block = min(block_rows, n_rows)
        self.names, self.kept_names, self.writer = names, kept_names, writer
        self.width = len(names) if kept_names is None else 1 + len(kept_names)
        self.kept = []  # flushed blocks (the kept columns), for the returned result
        self.r = 0  # rows in the current block
        self.rows = None

    def bind(self, buf, rec_cols, holders):
        """Record from ``buf`` (a ctypes array of doubles): ``rec_cols`` are the recorded
        signals' slots (time first); ``holders`` from
        :func:`cosim.engine.wiring.multirate_plan`."""
        self.rec_cols = rec_cols
        self.mem_cols = rec_cols if self.kept_names is None else \
            [rec_cols[0]] + [rec_cols[self.names.index(n)] for n in self.kept_names]
        self.width = len(self.mem_cols)
        self.rows = np.empty((self.block, len(buf)))
        self.row_bytes = 8 * len(buf)
        self.rows_addr = self.rows.ctypes.data
        self.buf_addr = ctypes.addressof(buf)
        self.view = memoryview(buf).cast("B").cast("d")
        self.holders = tuple((ratio, held, off, nbytes) for ratio, _, held, off, nbytes in holders)

    def sample(self, j, t):
        """Row ``t_j``: the time and the buffer, mid-step components patched with their
        held outputs; a full block is flushed."""
        self.view[0] = t
        at = self.rows_addr + self.r * self.row_bytes
        _memmove(at, self.buf_addr, self.row_bytes)
        for ratio, held, off, nbytes in self.holders:
            if j % ratio:  # in mid-step: its outputs at its last communication point
                _memmove(at + off, held, nbytes)
        self.r += 1
        if self.r == self.block:
            self.flush()

    def flush(self):
        """Hand the block's rows to the writer and keep their kept columns."""
        r, self.r = self.r, 0
        if r:
            rows = self.rows[:r]
            self.kept.append(rows[:, self.mem_cols])
            if self.writer:
                self.writer.write(rows[:, self.rec_cols])

    def close(self, fault):
        """Flush the last rows and close ``signals.csv``; returns the run's fault (an
        :class:`~cosim.outputs.outdir.OutputError` if writing failed and nothing worse happened
        before)."""
        try:
            try:
                self.flush()
            finally:
                if self.writer:
                    self.writer.close()
        except OSError as exc:
            if fault is None or isinstance(fault, KeyboardInterrupt):
                return OutputError(describe_os_error(exc))
        return fault

    def data(self):
        """The kept rows (2-D)."""
        return np.concatenate(self.kept) if self.kept else np.empty((0, self.width))


_memmove = ctypes.memmove
