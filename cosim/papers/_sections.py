"""Markdown pieces the papers' report sections share."""
from __future__ import annotations


def fmt(v):
    """A value for a table cell: 5 significant digits, lists in brackets, ``-`` for None."""
    if v is None:
        return "-"
    if isinstance(v, list):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    return f"{v:.5g}" if isinstance(v, float) else str(v)


def run_lines(title, key, res, metrics, *, heading="##", figures=True):
    """Lines of one run: its title, scenario, steps, coupling and wall time, its metrics
    table and (``figures``) links to the scenario's figures in ``<key>/``."""
    lines = [f"{heading} {title}", "",
             f"Scenario `{res.scenario.path.name}`, {res.steps_done} steps, coupling "
             f"{res.coupling}, {res.wall_time:.2f} s wall.", ""]
    if metrics.get(key):
        lines += ["| metric | value |", "|---|---|"]
        lines += [f"| {k} | {fmt(v)} |" for k, v in metrics[key].items()] + [""]
    if figures:
        for spec in res.scenario.figures:
            lines += [f"![{spec['name']}]({key}/{spec['name']}.png)", ""]
    return lines
