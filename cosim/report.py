"""``cosim reproduce``: run the paper scenarios, measure every claim, write the report.

The papers are found, not named: every public module of :mod:`cosim.papers` is one
paper, its name the module's. A paper module exports ``CLAIMS``
(:class:`cosim.claims.Claim`), ``MEASURED`` (:class:`cosim.claims.Measured`, optional),
``REPORT_SCENARIOS`` (optional: keys of the scenarios its report section shows besides
those of its rows) and ``report_section(out_dir, results, metrics)`` (optional; it gets
the runs of its rows and of its ``REPORT_SCENARIOS``).

The output directory gets ``reproduction.json`` (one object per claim: ``id``,
``statement``, ``source``, ``paper``, ``measured``, ``unit``, ``rule``, ``status``,
``holds``, ``scenario``, ``note``), ``measured.json`` (the numbers with no paper value),
``report.md`` (opening with the line ``reproduced N, differs M, calibrated K, not
comparable L``, then both tables, the papers' sections and figures) and one
sub-directory per scenario with its run files.

Speed: every run, a row's or a ``REPORT_SCENARIOS`` one, whose inputs have not changed
since the previous reproduction in the same folder is not run again but reused
(:mod:`cosim.reuse`); the others run in ``workers`` processes (longest first), and each
paper's report section is drawn in a worker as soon as that paper's runs are done.
"""
from __future__ import annotations

import importlib
import pkgutil
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context
from pathlib import Path
from types import SimpleNamespace

from .claims import count_line
from .errors import CosimError, OptionError
from .locations import scenario_root
from .papers._sections import fmt as _fmt
from .results import clean_json, write_json
from .reuse import run_files

#: the shipped scenarios (a source checkout's ``scenarios/`` or the installed package data)
SCENARIO_ROOT = scenario_root()
_PAPERS_DIR = Path(__file__).parent / "papers"


def paper_names():
    """The papers' names, sorted: the public modules of ``cosim/papers/`` (found without
    importing them)."""
    return tuple(sorted(i.name for i in pkgutil.iter_modules([str(_PAPERS_DIR)]) if not i.name.startswith("_")))


#: the papers found at import (for the CLI's ``--only`` choices)
PAPERS = paper_names()


def paper_module(paper):
    """The module ``cosim.papers.<paper>``; ``None`` if there is no such paper."""
    name = f"{__package__}.papers.{paper}"
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name != name:
            raise
    return None


def claims_for(paper):
    """The claims of one paper; [] if it has none."""
    mod = paper_module(paper)
    return list(getattr(mod, "CLAIMS", ())) if mod else []


def measured_for(paper):
    """The 'measured, no paper value' rows of one paper; [] if none."""
    mod = paper_module(paper)
    return list(getattr(mod, "MEASURED", ())) if mod else []


def _scenario_keys(papers):
    """Scenario keys (``"auv/hover"``) of the selected papers' rows and their
    ``REPORT_SCENARIOS``, in order, each once."""
    keys = []
    for p in papers:
        mod = paper_module(p)
        rows = [*getattr(mod, "CLAIMS", ()), *getattr(mod, "MEASURED", ())]
        for key in [*(r.scenario.removesuffix(".toml") for r in rows), *getattr(mod, "REPORT_SCENARIOS", ())]:
            if key not in keys:
                keys.append(key)
    return keys


def _check_workers(workers):
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise OptionError(f"--workers: expected a positive integer, got {workers!r}")


def reproduce(out_dir, *, only=None, fmu_dir=None, progress=False, sweeps=False, workers=2):
    """Run the scenarios of the selected papers and write the reproduction files.

    Parameters
    ----------
    workers : int
        Processes for the scenario runs, the report sections and the sweeps (1: all in
        this process).

    Returns
    -------
    list of dict
        The rows of ``reproduction.json``.
    """
    from .outdir import OutputFolder
    from .scenario import load_scenario

    out_dir = Path(out_dir)
    papers = list(dict.fromkeys(only or PAPERS))  # --only auv --only auv: once
    _check_workers(workers)
    claims = [c for p in papers for c in claims_for(p)]
    if not claims:
        raise CosimError(f"--only: no claims are implemented yet for {', '.join(papers)}")
    measured_rows = [m for p in papers for m in measured_for(p)]
    keys = _scenario_keys(papers)
    loaded = {k: load_scenario(SCENARIO_ROOT / f"{k}.toml", fmu_dir=fmu_dir) for k in keys}
    # the runs, figures and report are staged and published together (cosim.outdir); the
    # sweeps go straight to OUT/sweeps/<name>, where a rerun skips their finished runs
    expected = ["reproduction.json", "measured.json", "report.md"] + [
        f"{k}/{name}" for k, scn in loaded.items() for name in run_files(scn)]
    with OutputFolder(out_dir, expected=expected, kind="reproduce") as folder:
        stage = folder.staging
        results, sections = _run_papers(papers, loaded, stage, workers, progress and workers == 1, out_dir)
        metrics = {k: r.metrics for k, r in results.items()}
        rows = claim_rows(claims, metrics)
        measured = measured_rows_of(measured_rows, metrics)
        write_json(stage / "reproduction.json", rows)
        write_json(stage / "measured.json", measured)
        extra = _sweep_sections(folder.path, papers, fmu_dir, workers, progress) if sweeps else []
        _write_report(stage, rows, measured, [sections[p] for p in papers], extra)
    return rows


# --- running -------------------------------------------------------------------------------

def _run_one(key, scenario, stage, key_digest, progress=False):
    """Run one scenario into ``stage/key`` and save what a later reproduction reuses."""
    from .master import run
    from .reuse import save

    res = run(scenario, out_dir=Path(stage) / key, progress=progress)
    if res.completed:
        save(res, Path(stage) / key, key_digest)
    return key, res


def _section(paper, stage, results):
    mod = paper_module(paper)
    if mod is None or not hasattr(mod, "report_section"):
        return paper, []
    from .plots import quiet_drawing

    with quiet_drawing():
        return paper, list(mod.report_section(Path(stage), results, {k: r.metrics for k, r in results.items()}))


def _cost(key, scenario, out_dir):
    """A run's expected cost: its wall time in the previous reproduction in ``out_dir``
    (its ``run.json``, only read), else its number of base steps over 1e4."""
    import json

    try:
        return float(json.loads((Path(out_dir) / key / "run.json").read_text())["wall_time_s"])
    except (OSError, ValueError, KeyError, TypeError):
        return (scenario.stop - scenario.start) / scenario.base_step / 1e4


def _paper_of(key):
    return key.split("/", 1)[0]


def _run_papers(papers, loaded, stage, workers, progress, out_dir):
    """Run every scenario and draw every paper's section; ``(results, {paper: lines})``.

    At most ``workers`` jobs are in flight; the runs go longest first, and a paper's section
    (it gets the results of the scenarios under ``scenarios/<paper>/``) goes ahead of the
    remaining runs as soon as that paper's runs are done.
    """
    from .reuse import digest, reuse

    digests = {k: digest(s) for k, s in loaded.items()}
    results = {k: r for k, r in ((k, reuse(s, k, digests[k], out_dir, Path(stage) / k))
                                 for k, s in loaded.items()) if r is not None}
    todo = {k: s for k, s in loaded.items() if k not in results}
    if workers == 1:
        results.update(_run_one(k, s, stage, digests[k], progress) for k, s in todo.items())
        return {k: results[k] for k in loaded}, dict(_section(p, stage, _of_paper(results, p)) for p in papers)
    pending = {p: {k for k in todo if _paper_of(k) == p} for p in papers}
    queue = [(_section, p, stage, _of_paper(results, p)) for p in papers if not pending[p]]
    queue += [(_run_one, k, s, stage, digests[k])
              for k, s in sorted(todo.items(), key=lambda kv: -_cost(kv[0], kv[1], out_dir))]
    sections, running = {}, set()
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("fork")) as pool:
        while queue or running:
            while queue and len(running) < workers:
                fn, *args = queue.pop(0)
                running.add(pool.submit(fn, *args))
            done, running = wait(running, return_when=FIRST_COMPLETED)
            for fut in done:
                name, value = fut.result()
                if name in loaded:
                    results[name] = value
                    left = pending.get(_paper_of(name), set())
                    left.discard(name)
                    if not left and _paper_of(name) in pending:
                        p = _paper_of(name)
                        del pending[p]
                        queue.insert(0, (_section, p, stage, _of_paper(results, p)))
                else:
                    sections[name] = value
    return {k: results[k] for k in loaded}, sections


def _of_paper(results, paper):
    return {k: r for k, r in results.items() if _paper_of(k) == paper}


# --- rows ----------------------------------------------------------------------------------

def claim_rows(claims, metrics):
    """The rows of ``reproduction.json`` for ``claims`` on ``{scenario_key: metrics}``."""
    rows, values = [], {}
    for c in claims:
        value = clean_json(c.measure(metrics))
        ok = bool(c.holds(value, SimpleNamespace(claims=values, metrics=metrics)))
        values[c.id] = value
        status = c.status(ok)
        note = c.method
        if status == "differs":
            note += " Differs: " + (c.why_not or f"measured {_fmt(value)} against the rule {c.rule}.")
        elif status == "not comparable":
            note += " Not comparable: " + c.not_comparable
        elif status == "calibrated":
            note += " Calibrated: a model parameter was set from this number" + (
                f"; {c.why_not}" if c.why_not else ".")
        rows.append({"id": c.id, "statement": c.statement, "source": c.source, "paper": c.paper,
                     "measured": value, "unit": c.unit, "rule": c.rule, "status": status,
                     "holds": ok, "scenario": f"scenarios/{c.scenario}", "note": note.strip()})
    return rows


def measured_rows_of(measured, metrics):
    """The rows of ``measured.json``: numbers the papers do not state."""
    return [{"id": m.id, "what": m.what, "measured": clean_json(m.measure(metrics)), "unit": m.unit,
             "scenario": f"scenarios/{m.scenario}", "method": m.method} for m in measured]


# --- the report ----------------------------------------------------------------------------

def _cell(text):
    return " ".join(str(text).split()).replace("|", "\\|")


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


def _claims_table(rows):
    lines = ["| id | paper's statement (source) | paper | measured | unit | rule | status | note |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        said = _cell(r["statement"]) + (f" ({_cell(r['source'])})" if r["source"] else "")
        status = r["status"] if r["status"] == "reproduced" else f"**{r['status']}**"
        lines.append(f"| `{r['id']}` | {said or '-'} | {_cell(_fmt(r['paper']))} | {_cell(_fmt(r['measured']))} | "
                     f"{r['unit']} | {_cell(r['rule'])} | {status} | {_cell(r['note'])} |")
    return lines + [""]


def _measured_table(measured):
    if not measured:
        return []
    lines = ["## Measured, no paper value", "",
             "Numbers the papers do not state: not claims, nothing to reproduce.", "",
             "| id | what | measured | unit | how |", "|---|---|---|---|---|"]
    for m in measured:
        lines.append(f"| `{m['id']}` | {_cell(m['what'])} | {_cell(_fmt(m['measured']))} | {m['unit']} | "
                     f"{_cell(m['method'])} |")
    return lines + [""]


def _write_report(out_dir, rows, measured, sections, extra=()):
    lines = [count_line(r["status"] for r in rows), "",
             "# Reproduction report", "",
             "Every claim of the papers that the project checks (the project's claims files: "
             "`cosim/papers/*.py`), measured by `cosim reproduce`. Status: **reproduced** (the rule "
             "holds), **differs** (it does not; the note gives the reason, checked by a re-run), "
             "**calibrated** (a model parameter was set from this very number), **not comparable**.",
             "Plant parameters the papers omit were fixed before the controllers were compared; "
             "the controllers use the papers' gains.", ""]
    lines += _claims_table(rows) + _measured_table(measured)
    for section in sections:
        lines += section
    lines += list(extra)
    (Path(out_dir) / "report.md").write_text("\n".join(lines) + "\n")
