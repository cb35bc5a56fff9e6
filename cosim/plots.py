"""Figures from result data only (matplotlib, Agg backend).

A scenario's ``[[figures]]`` table::

    [[figures]]
    name = "attitude"                   # -> attitude.png
    title = "Hover: attitude, LESO off then on"
    marks = [30.0]                      # vertical lines (e.g. the LESO switch)
    [[figures.panels]]
    signals = ["plant.xi_true[1]", "plant.xi_true[2]"]   # vectors expand
    labels = ["xi_x", "xi_y"]
    ylabel = "Rodrigues parameter [1]"

:func:`check_figure` checks such a table when the scenario is loaded.
"""
from __future__ import annotations

import contextlib
import sys
import threading
import warnings
from pathlib import Path

import numpy as np


def _mpl():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


_PRELOAD = []


@contextlib.contextmanager
def quiet_drawing():
    """Drawing without matplotlib's warnings on stderr (a glyph missing from the font, a
    label too long for tight_layout): they change nothing the figure shows that a user
    could act on, and the CLI's promise is one line per problem."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


def preload_in_background():
    """Import matplotlib in a daemon thread, for a caller that will plot after a long wait
    (a sweep's main process idles while its workers run; the import costs 0.7 s)."""
    if not _PRELOAD and "matplotlib.pyplot" not in sys.modules:
        thread = threading.Thread(target=_mpl, name="cosim-matplotlib-import", daemon=True)
        thread.start()
        _PRELOAD.append(thread)


#: how every figure is saved: 110 dpi; PNG with zlib level 1 (lossless like the default
#: level 6, so the same pixels; a third less encoding time, files about 12 % larger)
SAVE_OPTIONS = {"dpi": 110, "pil_kwargs": {"compress_level": 1}}


def _expand(signal, fields):
    if signal in fields:
        return [signal]
    return [f for f in fields if f.startswith(signal + "[")]


#: the keys of a ``[[figures]]`` table and of its ``[[figures.panels]]`` (what
#: :func:`plot_figure` draws; any other key is refused by :func:`check_figure`)
FIGURE_KEYS = ("name", "title", "xlabel", "marks", "panels")
PANEL_KEYS = ("signals", "labels", "ylabel", "title")


def check_figure(spec, key, recorded, chk):
    """Check one ``[[figures]]`` table before the run; returns it (a plain dict).

    ``name`` a file name (the figure is ``<name>.png``, checked by ``chk.path_name``),
    ``title`` and ``xlabel`` strings, ``marks`` a list of numbers (times of vertical
    lines), ``panels`` a non-empty array of tables, each with ``signals`` (a non-empty list
    of recorded signals; a vector name stands for its recorded elements), ``labels`` (a
    list of strings, matched to the expanded signals in order), ``ylabel`` and ``title``
    (strings). Unknown keys are refused.

    Parameters
    ----------
    spec : dict
        The table.
    key : str
        Its key in errors (``figures[i]``).
    recorded : set of str
        The recorded signals (``component.variable``).
    chk : cosim.scenario.InputChecker
        Raises the :class:`~cosim.errors.ScenarioError`.
    """
    chk.keys(spec, set(FIGURE_KEYS), key, required=("name", "panels"))
    chk.path_name(spec["name"], f"{key}.name")
    for k in ("title", "xlabel"):
        if k in spec:
            chk.string(spec[k], f"{key}.{k}")
    if "marks" in spec:
        if not isinstance(spec["marks"], list):
            chk.fail(f"{key}.marks", f"expected a list of times, got {type(spec['marks']).__name__}")
        for t in spec["marks"]:
            chk.number(t, f"{key}.marks")
    panels = spec["panels"]
    if not isinstance(panels, list) or not panels:
        chk.fail(f"{key}.panels", "expected a non-empty array of panel tables")
    for j, panel in enumerate(panels):
        _check_panel(panel, f"{key}.panels[{j}]", recorded, chk)
    return dict(spec)


def _check_panel(panel, key, recorded, chk):
    chk.table(panel, key)
    chk.keys(panel, set(PANEL_KEYS), key, required=("signals",))
    signals = chk.string_list(panel["signals"], f"{key}.signals")
    if not signals:
        chk.fail(f"{key}.signals", "expected at least one recorded signal")
    for s in signals:
        if not _expand(s, recorded):
            chk.fail(f"{key}.signals", f"expected a recorded signal, '{s}' is not recorded")
    for k in ("ylabel", "title"):
        if k in panel:
            chk.string(panel[k], f"{key}.{k}")
    if "labels" in panel:
        chk.string_list(panel["labels"], f"{key}.labels")


def plot_figure(data, spec, path):
    """Draw one figure spec from a structured array ``data`` into ``path`` (PNG)."""
    with quiet_drawing():
        return _plot_figure(_mpl(), data, spec, path)


def _plot_figure(plt, data, spec, path):
    panels = spec["panels"]
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 2.4 * len(panels) + 0.6),
                             sharex=True, squeeze=False)
    t = data["time"]
    fields = data.dtype.names
    for ax, panel in zip(axes[:, 0], panels):
        names = [n for s in panel["signals"] for n in _expand(s, fields)]
        labels = panel.get("labels", names)
        for name, label in zip(names, list(labels) + names[len(labels):]):
            ax.plot(t, data[name], label=label, linewidth=1.0)
        for m in spec.get("marks", []):
            ax.axvline(m, color="k", linestyle="--", linewidth=0.8)
        if "ylabel" in panel:
            ax.set_ylabel(panel["ylabel"])
        if "title" in panel:
            ax.set_title(panel["title"], fontsize=9)
        ax.grid(True, linewidth=0.3)
        ax.legend(fontsize=8, loc="best")
    axes[-1, 0].set_xlabel(spec.get("xlabel", "time [s]"))
    if "title" in spec:
        fig.suptitle(spec["title"], fontsize=10)
    fig.tight_layout()
    fig.savefig(path, **SAVE_OPTIONS)
    plt.close(fig)
    return Path(path)


def scenario_figures(result, out_dir):
    """Write every figure of the result's scenario into ``out_dir``; returns the paths."""
    out = []
    for spec in result.scenario.figures:
        out.append(plot_figure(result.signals, spec, Path(out_dir) / f"{spec['name']}.png"))
    return out


def overlay(series, path, *, title, ylabel, marks=(), xlabel="time [s]"):
    """Several runs on one axis: ``series`` is a list of (label, t, y)."""
    with quiet_drawing():
        return _overlay(_mpl(), series, path, title=title, ylabel=ylabel, marks=marks, xlabel=xlabel)


def _overlay(plt, series, path, *, title, ylabel, marks, xlabel):
    fig, ax = plt.subplots(figsize=(8, 3.2))
    for label, t, y in series:
        ax.plot(np.asarray(t), np.asarray(y), label=label, linewidth=1.0)
    for m in marks:
        ax.axvline(m, color="k", linestyle="--", linewidth=0.8)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, linewidth=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, **SAVE_OPTIONS)
    plt.close(fig)
    return Path(path)
