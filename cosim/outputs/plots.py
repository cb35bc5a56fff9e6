"""Figures from result data only (matplotlib, Agg backend).

A scenario's ``[[figures]]`` table::

    [[figures]]
    name = "attitude"                   # -> attitude.png
    title = "Hover: attitude, LESO off then on"
    marks = [30.0]                      # vertical lines on every panel (e.g. the LESO switch)
    mark_labels = ["LESO on"]           # their legend entries, one per mark (optional)
    xlim = [0.0, 70.0]                  # the time axis of every panel (optional)
    [[figures.panels]]
    signals = ["plant.xi_true[1]", "plant.xi_true[2]"]   # vectors expand
    labels = ["xi_x", "xi_y"]
    styles = ["-", "--"]                # line style per signal: "-", "--", "-.", ":" or "none"
    markers = ["", "o"]                 # marker per signal ("" for none), spaced on screen
    ylabel = "Rodrigues parameter [1]"
    ylim = [-0.1, 0.1]                  # optional, [low, high]
    xlim = [0.0, 5.0]                   # optional, this panel only (then panels do not share x)
    legend = "upper right"              # a matplotlib location, "outside" or "none"
    x = "plant.X"                       # optional: plot against this signal, not time
                                        # (or a list, one abscissa per signal)
    equal = true                        # optional: equal axis scales (for paths in a plane)
    [[figures.panels.lines]]            # reference lines, with their legend label
    y = 12.0                            # a horizontal line (or x = ... for a vertical one)
    label = "+12 V limit"

:func:`check_figure` checks such a table when the scenario is loaded; :func:`draw_figure`
draws it and :func:`plot_figure` saves it.
"""
from __future__ import annotations

import contextlib
import os
import sys
import threading
import warnings
from pathlib import Path

import numpy as np


def _mpl():
    """pyplot on the Agg backend (figures are only written to PNG files).

    ``$MPLBACKEND`` is hidden while matplotlib is imported: matplotlib validates it at
    import, so a value it does not know would fail the figures after the run had finished,
    although Agg is used whatever it says.
    """
    if "matplotlib" not in sys.modules:
        saved = os.environ.pop("MPLBACKEND", None)
        try:
            import matplotlib
        finally:
            if saved is not None:
                os.environ["MPLBACKEND"] = saved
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
FIGURE_KEYS = ("name", "title", "xlabel", "marks", "mark_labels", "xlim", "panels")
PANEL_KEYS = ("signals", "labels", "ylabel", "title", "styles", "markers", "xlim", "ylim",
              "legend", "x", "equal", "lines")
#: the keys of a ``[[figures.panels.lines]]`` table: ``x`` or ``y`` (exactly one), ``label``
LINE_KEYS = ("x", "y", "label")
#: the line styles a panel's ``styles`` may name
LINE_STYLES = ("-", "--", "-.", ":", "none")
#: the markers a panel's ``markers`` may name ("" for none)
MARKERS = ("", "o", "s", "^", "v", "D", "x", "+", ".", "*")
#: the legend locations a panel's ``legend`` may name: matplotlib's, "outside" (to the
#: right of the axes) and "none" (no legend)
LEGEND_LOCATIONS = ("best", "upper right", "upper left", "lower left", "lower right", "right",
                    "center left", "center right", "lower center", "upper center", "center",
                    "outside", "none")
#: the line styles of a figure's marks, in turn (two labelled marks must not look alike)
MARK_STYLES = ("--", "-.", (0, (1, 1)))
#: the spacing of a marked line's markers, as matplotlib's ``markevery`` float: a fraction
#: of the axes' diagonal on screen, so a zoomed panel (``xlim``) keeps its markers and a
#: line of many samples is not hidden under one marker per sample
MARKER_SPACING = 0.08


def check_figure(spec, key, recorded, chk):
    """Check one ``[[figures]]`` table before the run; returns it (a plain dict).

    ``name`` a file name (the figure is ``<name>.png``, checked by ``chk.path_name``),
    ``title`` and ``xlabel`` strings, ``marks`` a list of numbers (times of vertical
    lines), ``mark_labels`` a list of strings as long as ``marks``, ``xlim`` an increasing
    pair of numbers, ``panels`` a non-empty array of tables (see :func:`_check_panel`).
    Unknown keys are refused.

    Parameters
    ----------
    spec : dict
        The table.
    key : str
        Its key in errors (``figures[i]``).
    recorded : set of str
        The recorded signals (``component.variable``).
    chk : cosim.engine.scenario.InputChecker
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
    if "mark_labels" in spec:
        chk.string_list(spec["mark_labels"], f"{key}.mark_labels")
        n_marks = len(spec.get("marks", []))
        if len(spec["mark_labels"]) != n_marks:
            chk.fail(f"{key}.mark_labels", f"expected one label per mark ({n_marks}), "
                                           f"got {len(spec['mark_labels'])}")
    if "xlim" in spec:
        _check_limits(spec["xlim"], f"{key}.xlim", chk)
    panels = spec["panels"]
    if not isinstance(panels, list) or not panels:
        chk.fail(f"{key}.panels", "expected a non-empty array of panel tables")
    for j, panel in enumerate(panels):
        _check_panel(panel, f"{key}.panels[{j}]", recorded, chk)
    return dict(spec)


def _check_limits(value, key, chk):
    if not isinstance(value, list) or len(value) != 2:
        chk.fail(key, f"expected [low, high], got {value!r}")
    low, high = (chk.number(v, key) for v in value)
    if not low < high:
        chk.fail(key, f"expected low < high, got [{value[0]!r}, {value[1]!r}]")


def _check_choices(value, choices, key, chk):
    if value not in choices:
        chk.fail(key, f"expected one of {', '.join(repr(c) for c in choices)}, got {value!r}")


def _check_panel(panel, key, recorded, chk):
    """One ``[[figures.panels]]`` table: ``signals`` (a non-empty list of recorded signals;
    a vector name stands for its recorded elements), ``labels`` (strings, matched to the
    expanded signals in order), ``styles`` and ``markers`` (one of :data:`LINE_STYLES` and
    :data:`MARKERS` per expanded signal, in order; fewer is allowed, the rest default),
    ``ylabel`` and ``title`` (strings), ``xlim``/``ylim`` (increasing pairs), ``legend``
    (one of :data:`LEGEND_LOCATIONS`), ``x`` (a recorded scalar signal for the abscissa,
    or a list of them, one per expanded signal in order, the last repeated),
    ``equal`` (a boolean) and ``lines`` (reference lines, :func:`_check_line`)."""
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
    for k, choices in (("styles", LINE_STYLES), ("markers", MARKERS)):
        if k in panel:
            for value in chk.string_list(panel[k], f"{key}.{k}"):
                _check_choices(value, choices, f"{key}.{k}", chk)
    for k in ("xlim", "ylim"):
        if k in panel:
            _check_limits(panel[k], f"{key}.{k}", chk)
    if "legend" in panel:
        _check_choices(chk.string(panel["legend"], f"{key}.legend"), LEGEND_LOCATIONS,
                       f"{key}.legend", chk)
    if "x" in panel:
        xs = [panel["x"]] if isinstance(panel["x"], str) else chk.string_list(panel["x"], f"{key}.x")
        for x in xs:
            if x not in recorded:
                chk.fail(f"{key}.x", f"expected a recorded scalar signal, '{x}' is not recorded")
    if "equal" in panel and not isinstance(panel["equal"], bool):
        chk.fail(f"{key}.equal", f"expected true or false, got {type(panel['equal']).__name__} "
                                 f"{panel['equal']!r}")
    if "lines" in panel:
        if not isinstance(panel["lines"], list):
            chk.fail(f"{key}.lines", f"expected an array of tables [[...lines]], got "
                                     f"{type(panel['lines']).__name__}")
        for i, line in enumerate(panel["lines"]):
            _check_line(line, f"{key}.lines[{i}]", chk)


def _check_line(line, key, chk):
    """A reference line: exactly one of ``x`` (a vertical line at that abscissa) and ``y``
    (a horizontal line at that ordinate), and its legend ``label`` (required: a line a
    reader cannot name is a reviewer's question)."""
    chk.table(line, key)
    chk.keys(line, set(LINE_KEYS), key, required=("label",))
    chk.string(line["label"], f"{key}.label")
    given = [k for k in ("x", "y") if k in line]
    if len(given) != 1:
        chk.fail(key, f"expected exactly one of 'x' (vertical line) and 'y' (horizontal line), "
                      f"got {' and '.join(given) or 'neither'}")
    chk.number(line[given[0]], f"{key}.{given[0]}")


def plot_figure(data, spec, path):
    """Draw one figure spec from a structured array ``data`` into ``path`` (PNG)."""
    with quiet_drawing():
        return _plot_figure(_mpl(), data, spec, path)


def _plot_figure(plt, data, spec, path):
    fig = _draw_figure(plt, data, spec)
    fig.savefig(path, **SAVE_OPTIONS)
    plt.close(fig)
    return Path(path)


def draw_figure(data, spec):
    """The matplotlib figure of one figure spec, drawn from ``data`` and not saved (the
    caller closes it); :func:`plot_figure` saves the same figure."""
    with quiet_drawing():
        return _draw_figure(_mpl(), data, spec)


def _draw_figure(plt, data, spec):
    panels = spec["panels"]
    own_x = any("xlim" in p or "x" in p for p in panels)
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 2.4 * len(panels) + 0.6),
                             sharex=not own_x, squeeze=False)
    fields = data.dtype.names
    for ax, panel in zip(axes[:, 0], panels):
        _draw_panel(ax, data, fields, panel, spec)
    if not own_x:
        axes[-1, 0].set_xlabel(spec.get("xlabel", "time [s]"))
    if "title" in spec:
        fig.suptitle(spec["title"], fontsize=10)
    fig.tight_layout()
    return fig


def _draw_panel(ax, data, fields, panel, spec):
    names = [n for s in panel["signals"] for n in _expand(s, fields)]
    xs = panel.get("x", "time")
    xs = [xs] * len(names) if isinstance(xs, str) else list(xs) + [xs[-1]] * len(names)
    labels = list(panel.get("labels", [])) + names[len(panel.get("labels", [])):]
    styles = list(panel.get("styles", [])) + ["-"] * len(names)
    markers = list(panel.get("markers", [])) + [""] * len(names)
    for name, x, label, style, marker in zip(names, xs, labels, styles, markers):
        ax.plot(data[x], data[name], label=label, linewidth=1.0, linestyle=style,
                marker=marker or None, markevery=MARKER_SPACING, markersize=4)
    _draw_marks(ax, panel, spec)
    if "x" in panel:
        ax.set_xlabel(spec.get("xlabel", xs[0]))
    elif "xlim" in panel or any("xlim" in p or "x" in p for p in spec["panels"]):
        ax.set_xlabel(spec.get("xlabel", "time [s]"))
    for k, setter in (("xlim", ax.set_xlim), ("ylim", ax.set_ylim)):
        limits = panel.get(k, spec.get(k) if k == "xlim" else None)
        if limits is not None:
            setter(*limits)
    if panel.get("equal", False):
        ax.set_aspect("equal", adjustable="datalim")
    if "ylabel" in panel:
        ax.set_ylabel(panel["ylabel"])
    if "title" in panel:
        ax.set_title(panel["title"], fontsize=9)
    ax.grid(True, linewidth=0.3)
    _draw_legend(ax, panel.get("legend", "best"))


def _draw_marks(ax, panel, spec):
    """The figure's ``marks`` (on time axes only) and the panel's reference ``lines``."""
    mark_labels = spec.get("mark_labels", [None] * len(spec.get("marks", [])))
    if "x" not in panel:
        for k, (m, label) in enumerate(zip(spec.get("marks", []), mark_labels)):
            ax.axvline(m, color="k", linestyle=MARK_STYLES[k % len(MARK_STYLES)], linewidth=0.8,
                       label=label)
    for k, line in enumerate(panel.get("lines", [])):
        draw = ax.axvline if "x" in line else ax.axhline
        draw(line.get("x", line.get("y")), color="r" if k == 0 else "0.35", linestyle=":",
             linewidth=1.0, label=line["label"])


def _draw_legend(ax, where):
    if where == "none":
        return
    if where == "outside":
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    else:
        ax.legend(fontsize=8, loc=where)


def scenario_figures(result, out_dir):
    """Write every figure of the result's scenario into ``out_dir``; returns the paths."""
    out = []
    for spec in result.scenario.figures:
        out.append(plot_figure(result.signals, spec, Path(out_dir) / f"{spec['name']}.png"))
    return out


def overlay(series, path, *, title, ylabel, marks=(), xlabel="time [s]", options=None):
    """Several runs on one axis: ``series`` is a list of (label, t, y) or
    (label, t, y, style) with ``style`` a dict of ``Axes.plot`` keywords (``linestyle``,
    ``marker``, ``linewidth`` ...). ``options`` (a dict, optional) may hold ``lines``
    (``(axis, value, label)`` reference lines, ``axis`` "x" or "y"), ``mark_labels``
    (one per mark), ``xlim``/``ylim`` pairs, ``equal`` (equal axis scales) and ``legend``
    (a location as for :func:`_draw_legend`)."""
    with quiet_drawing():
        return _overlay(_mpl(), series, path, title=title, ylabel=ylabel, marks=marks,
                        xlabel=xlabel, options=dict(options or {}))


def _overlay(plt, series, path, *, title, ylabel, marks, xlabel, options):
    fig, ax = plt.subplots(figsize=(8, 4.2 if options.get("equal") else 3.2))
    for label, t, y, *style in series:
        kw = {"linewidth": 1.0, **(style[0] if style else {})}
        ax.plot(np.asarray(t), np.asarray(y), label=label, **kw)
    mark_labels = options.get("mark_labels", [None] * len(marks))
    for k, (m, label) in enumerate(zip(marks, mark_labels)):
        ax.axvline(m, color="k", linestyle=MARK_STYLES[k % len(MARK_STYLES)], linewidth=0.8, label=label)
    for k, (axis, value, label) in enumerate(options.get("lines", ())):
        draw = ax.axvline if axis == "x" else ax.axhline
        draw(value, color="r" if k == 0 else "0.35", linestyle=":", linewidth=1.0, label=label)
    for k, setter in (("xlim", ax.set_xlim), ("ylim", ax.set_ylim)):
        if k in options:
            setter(*options[k])
    if options.get("equal"):
        ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, linewidth=0.3)
    _draw_legend(ax, options.get("legend", "best"))
    fig.tight_layout()
    fig.savefig(path, **SAVE_OPTIONS)
    plt.close(fig)
    return Path(path)
