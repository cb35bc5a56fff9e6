"""How much a run records, and the check that it fits in the free disk and memory."""
from __future__ import annotations

import os
import shutil

from ..errors import SizeError

#: bytes per value of ``signals.csv`` (``repr`` of a double: up to 24 characters and a comma)
CSV_BYTES_PER_VALUE = 25


def signals_used(scenario):
    """The recorded signals the scenario's metrics and figures name (vectors expanded)."""
    recorded = [f"{c}.{v}" for c, v in scenario.record]
    names = set()

    def visit(value):
        if isinstance(value, str):
            names.update(r for r in recorded if r == value or r.startswith(value + "["))
        elif isinstance(value, dict):
            for v in value.values():
                visit(v)
        elif isinstance(value, (list, tuple)):
            for v in value:
                visit(v)

    visit(list(scenario.metrics))
    visit(list(scenario.figures))
    return [r for r in recorded if r in names]


def free_memory():
    """The available memory in bytes (``MemAvailable``), or None when unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # pragma: no cover
        return None


def check_size(scenario, out_dir, kept_names=None):
    """Refuse a run whose recording exceeds the free disk (``signals.csv`` in ``out_dir``)
    or the free memory (the rows kept for the result).

    The recording has ``rows = n_steps // decimation + 2`` rows of ``1 + len(record)``
    values; ``signals.csv`` takes about :data:`CSV_BYTES_PER_VALUE` bytes a value, the rows
    kept in memory 8 bytes a value (``kept_names``: the kept signals, ``None`` for all).

    Raises
    ------
    SizeError
        Naming the numbers and how to override (``--no-size-check``, ``size_check=False``).
    """
    rows = scenario.n_steps // scenario.decimation + 2
    cols = 1 + len(scenario.record)
    kept = cols if kept_names is None else 1 + len(kept_names)
    hint = ("record less (recording.decimation, recording.signals) or a shorter run, "
            "or override with --no-size-check")
    if out_dir is not None:
        free = shutil.disk_usage(out_dir).free
        need = rows * cols * CSV_BYTES_PER_VALUE
        if need > free:
            raise SizeError(scenario.path, "experiment",
                            f"the run records {rows:.4g} rows x {cols} signals, about {need / 1e9:.4g} GB "
                            f"of signals.csv, more than the {free / 1e9:.4g} GB free in {out_dir}; {hint}")
    free = free_memory()
    need = rows * kept * 8
    if free is not None and need > free:
        raise SizeError(scenario.path, "experiment",
                        f"the run keeps {rows:.4g} rows x {kept} signals in memory, about "
                        f"{need / 1e9:.4g} GB, more than the {free / 1e9:.4g} GB of free memory; {hint}")
