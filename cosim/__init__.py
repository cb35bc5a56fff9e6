"""Co-simulation orchestrator for the ADRC FMUs.

The public API is small: :func:`load_scenario`, :func:`run`, :func:`build_all`,
:func:`validate_all` and :func:`reproduce`; the ``cosim`` CLI is a thin layer over it.
"""
from .errors import BuildError, CosimError, RunFault, ScenarioError

#: the public names and the modules that hold them, imported on first use (PEP 562), so
#: that ``import cosim.cli`` is fast and a Ctrl-C at start-up lands in the CLI's handler
_LAZY = {"build_all": "fmubuild.build", "validate_all": "fmubuild.build", "run": "engine.run", "RunResult": "outputs.results",
         "read_signals": "outputs.results", "load_scenario": "engine.scenario"}


def __getattr__(name):
    if name == "__version__":  # read on first use: the package metadata costs ~40 ms
        globals()[name] = _version()
        return globals()[name]
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    """The module's names, the lazy public ones included (``dir(cosim)``, tab completion)."""
    return sorted(set(globals()) | set(_LAZY) | {"__version__"})


def _version():
    """The installed version of adrc-cosim, ``cosim.__version__`` (``cosim --version``)."""
    from importlib import metadata

    try:
        return metadata.version("adrc-cosim")
    except metadata.PackageNotFoundError:  # a source tree on sys.path, not installed
        return "0+unknown"


__all__ = [
    "BuildError", "CosimError", "RunFault", "RunResult", "ScenarioError", "build_all",
    "load_scenario", "read_signals", "reproduce", "run", "validate_all",
]


def reproduce(out_dir, *, only=None, fmu_dir=None, progress=False, sweeps=False, workers=2):
    """Run every paper scenario and write ``reproduction.json`` and ``report.md``."""
    from .reproduction.report import reproduce as _reproduce

    return _reproduce(out_dir, only=only, fmu_dir=fmu_dir, progress=progress, sweeps=sweeps,
                      workers=workers)
