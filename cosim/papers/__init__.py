"""The papers: one module per paper with its metrics, claims and report section.

A paper module ``cosim/papers/<paper>.py`` exports ``CLAIMS`` and ``MEASURED`` (see
:mod:`cosim.claims`) and optionally ``report_section(out_dir, results, metrics)``; it may
register its metric kinds with :func:`cosim.metrics.register_kind` (every module of this
package is imported when :mod:`cosim.metrics` is). :mod:`cosim.report` finds the papers by
walking this package, so a new paper is one module here and its scenarios under
``scenarios/<paper>/``; the engine names no paper.
"""
