"""``cosim reproduce``: run the paper scenarios, measure every claim, write the report.

Each claim of ``CLAIMS.md`` is a :class:`Claim`: the scenario that measures it, how the
measured value is taken from the scenario's metrics, and the rule for ``holds``. The
output directory gets ``reproduction.json`` (one object per claim, as CLAIMS.md
specifies), ``report.md`` (the same table for people, with the figures) and one
sub-directory per scenario with its run files.
"""
from __future__ import annotations

import importlib
from pathlib import Path
from types import SimpleNamespace

from .errors import CosimError, OptionError
from .results import RESULT_FILES, clean_json, write_json

from .locations import scenario_root

#: the shipped scenarios (a source checkout's ``scenarios/`` or the installed package data)
SCENARIO_ROOT = scenario_root()


PAPERS = ("auv", "agv", "manipulator")


def _paper_module(paper):
    try:
        return importlib.import_module(f"{__package__}.claims_{paper}")
    except ModuleNotFoundError:
        return None


def claims_for(paper):
    """The claims of one paper (``"auv"``, ``"agv"``, ``"manipulator"``); [] if none yet."""
    mod = _paper_module(paper)
    return list(mod.CLAIMS) if mod else []


def reproduce(out_dir, *, only=None, fmu_dir=None, progress=False, sweeps=False, workers=2):
    """Run the scenarios of the selected papers and write the reproduction files.

    Returns
    -------
    list of dict
        The rows of ``reproduction.json``.
    """
    from .master import run
    from .outdir import OutputFolder
    from .scenario import load_scenario

    out_dir = Path(out_dir)
    papers = list(dict.fromkeys(only or PAPERS))  # --only auv --only auv: once
    if sweeps and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise OptionError(f"--workers: expected a positive integer, got {workers!r}")
    claims = [c for p in papers for c in claims_for(p)]
    if not claims:
        raise CosimError(f"--only: no claims are implemented yet for {', '.join(papers)}")
    scenarios = []
    for c in claims:
        if c.scenario not in scenarios:
            scenarios.append(c.scenario)
    loaded = [load_scenario(SCENARIO_ROOT / s, fmu_dir=fmu_dir) for s in scenarios]
    # the runs, figures and report are staged and published together (cosim.outdir); the
    # sweeps go straight to OUT/sweeps/<name>, where a rerun skips their finished runs
    expected = ["reproduction.json", "report.md"] + [
        f"{rel.removesuffix('.toml')}/{name}" for rel, scn in zip(scenarios, loaded)
        for name in (*RESULT_FILES, *(f"{f['name']}.png" for f in scn.figures))]
    with OutputFolder(out_dir, expected=expected, kind="reproduce") as folder:
        stage = folder.staging
        metrics, results = {}, {}
        for rel, scn in zip(scenarios, loaded):
            key = rel.removesuffix(".toml")
            res = run(scn, out_dir=stage / key, progress=progress)
            metrics[key] = res.metrics
            results[key] = res
        rows, measured = [], {}
        for c in claims:
            value = clean_json(c.measure(metrics))
            ok = bool(c.holds(value, SimpleNamespace(claims=measured, metrics=metrics)))
            measured[c.id] = value
            note = c.method
            if not ok:
                note += " Does not hold: " + (c.why_not or f"measured {value} against the rule {c.rule}.")
            rows.append({"id": c.id, "paper": c.paper, "measured": value, "unit": c.unit,
                         "holds": ok, "scenario": f"scenarios/{c.scenario}", "note": note})
        write_json(stage / "reproduction.json", rows)
        extra = _sweep_sections(folder.path, papers, fmu_dir, workers, progress) if sweeps else []
        _write_report(stage, rows, claims, papers, results, metrics, extra)
    return rows


def _fmt(v):
    if v is None:
        return "-"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, float):
        return f"{v:.5g}"
    return str(v)


def _sweep_sections(out_dir, papers, fmu_dir, workers, progress):
    """Run the shipped sweeps of the selected papers; their 'beyond the paper' sections."""
    from .sweep import load_sweep, run_sweep

    lines = []
    for path in sorted((SCENARIO_ROOT / "sweeps").glob("*.toml")):
        sweep = load_sweep(path, fmu_dir=fmu_dir)
        if not any(p.parent.name in papers for p in sweep.series.values()):
            continue
        rel = Path("sweeps") / sweep.name
        rows = run_sweep(sweep, out_dir / rel, workers=workers, fmu_dir=fmu_dir, progress=progress)
        lines += [f"## Beyond the paper: {sweep.description or sweep.name}", "",
                  f"Sweep `scenarios/sweeps/{path.name}`, {len(rows)} runs "
                  f"({sum(r['run_status'] != 'completed' for r in rows)} failed); "
                  f"summary in `{rel}/summary.csv`.", ""]
        cols = ["series", *[a.target for a in sweep.axes], *sweep.metrics]
        lines += ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
        for r in rows:
            lines.append("| " + " | ".join(_fmt(r.get(c)) for c in cols) + " |")
        lines.append("")
        lines += [f"![{m}]({rel}/{m}.png)" for m in sweep.metrics] + [""]
    return lines


def _write_report(out_dir, rows, claims, papers, results, metrics, extra=()):
    lines = ["# Reproduction report", "",
             "Every claim of CLAIMS.md that the project can measure, measured by `cosim reproduce`.",
             "Plant parameters the papers omit were fixed before the controllers were compared;",
             "the controllers use the papers' gains.", "",
             "| id | paper | measured | unit | rule | holds | note |", "|---|---|---|---|---|---|---|"]
    for r, c in zip(rows, claims):
        lines.append(f"| `{r['id']}` | {_fmt(r['paper'])} | {_fmt(r['measured'])} | {r['unit']} | "
                     f"{c.rule} | {'yes' if r['holds'] else '**no**'} | {r['note']} |")
    lines.append("")
    for paper in papers:
        mod = _paper_module(paper)
        if mod is not None and hasattr(mod, "report_section"):
            lines += mod.report_section(out_dir, results, metrics)
    lines += list(extra)
    (out_dir / "report.md").write_text("\n".join(lines) + "\n")
