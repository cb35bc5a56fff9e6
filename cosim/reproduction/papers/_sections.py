"""Markdown pieces the papers' report sections share."""
from __future__ import annotations

import json
from pathlib import Path


def fmt(v):
    """A value for a table cell: 5 significant digits, lists in brackets, ``-`` for None."""
    if v is None:
        return "-"
    if isinstance(v, list):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    return f"{v:.5g}" if isinstance(v, float) else str(v)


#: units by the end of a metric's name (the first that matches, longest first)
_SUFFIX_UNITS = (("_v_per_s", "V/s"), ("_v2s", "V^2 s"), ("_mm", "mm"), ("_rad", "rad"), ("_nm", "N m"),
                 ("_m", "m"), ("_s", "s"), ("_v", "V"), ("fraction", "1"), ("overshoot", "1"),
                 ("correlation", "1"), ("ratio", "1"), ("crossings", "count"))


def metric_unit(name, units=None):
    """The unit of metric ``name``: from ``units`` (a paper's ``{name or prefix: unit}``,
    exact names first, then the longest matching prefix), else from its name's ending."""
    units = units or {}
    if name in units:
        return units[name]
    prefix = max((p for p in units if p.endswith("*") and name.startswith(p[:-1])), key=len, default=None)
    if prefix:
        return units[prefix]
    return next((u for suffix, u in _SUFFIX_UNITS if name.endswith(suffix)), "-")


def run_lines(title, key, res, metrics, *, heading="##", figures=True, units=None):
    """Lines of one run: its title, scenario, steps, coupling and wall time, its metrics
    table (with each metric's unit, :func:`metric_unit`) and (``figures``) links to the
    scenario's figures in ``<key>/``."""
    lines = [f"{heading} {title}", "",
             f"Scenario `{res.scenario.path.name}`, {res.steps_done} steps, coupling "
             f"{res.coupling}, {res.wall_time:.2f} s wall.", ""]
    if metrics.get(key):
        lines += ["| metric | value | unit |", "|---|---|---|"]
        lines += [f"| {k} | {fmt(v)} | {metric_unit(k, units)} |" for k, v in metrics[key].items()] + [""]
    if figures:
        for spec in res.scenario.figures:
            lines += [f"![{spec['name']}]({key}/{spec['name']}.png)", ""]
    return lines


#: the refutation runs' numbers, written by benchmarks/cause_study/refutation_runs.py (a source
#: checkout only: an installed package has no benchmarks)
REFUTATIONS = Path(__file__).resolve().parents[2] / "benchmarks" / "cause_study" / "refutations.json"


def refutation_lines(prefix):
    """The report's list of refutation runs for the rows whose id starts with ``prefix``:
    each row's hypothesis, the knob that would flip it, the runs and what they gave."""
    try:
        entries = [e for e in json.loads(REFUTATIONS.read_text()) if e["row"].startswith(prefix)]
    except (OSError, ValueError, KeyError, TypeError):
        return ["Refutation runs: run `python benchmarks/cause_study/refutation_runs.py` in a source "
                "checkout (its numbers are not part of an installed package).", ""]
    if not entries:
        return []
    lines = ["### Refutation runs", "",
             "For every cause and every `differs` reason: the hypothesis, the knob that would flip the row "
             "if the hypothesis were wrong, the runs (written by `benchmarks/cause_study/refutation_runs.py`, "
             "shipped scenarios with parameters changed) and the outcome.", "",
             "| row | hypothesis | knob | runs: result | outcome |", "|---|---|---|---|---|"]
    for e in entries:
        runs = "; ".join(f"{r['label']}: " + ", ".join(f"{k} {fmt(v)}" for k, v in r["metrics"].items())
                         for r in e["runs"])
        lines.append(f"| `{e['row']}` | {_cell(e['hypothesis'])} | {_cell(e['knob'])} | {_cell(runs)} | "
                     f"{_cell(e.get('outcome', '-'))} |")
    return lines + [""]


def _cell(text):
    return " ".join(str(text).split()).replace("|", "\\|")
