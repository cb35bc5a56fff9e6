"""The papers: one module per paper with its metrics, claims and report section.

A paper module ``cosim/reproduction/papers/<paper>.py`` exports ``CLAIMS`` and ``MEASURED`` (see
:mod:`cosim.reproduction.claims`), optionally ``REPORT_SCENARIOS`` (keys, under ``scenarios/<paper>/``,
of the scenarios its report section shows besides those of its rows: ``cosim reproduce``
runs and reuses them as the rows' runs) and ``report_section(out_dir, results, metrics)``;
it may register its metric kinds with :func:`cosim.outputs.metrics.register_kind`, in itself or in
a private module ``_<paper>_metrics.py`` (every module of this package is imported when
:mod:`cosim.outputs.metrics` is). :mod:`cosim.reproduction.report` finds the papers by walking this package, so a
new paper is one module here and its scenarios under ``scenarios/<paper>/``; the engine
names no paper.
"""
