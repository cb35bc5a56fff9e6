"""Where the project's files are: shipped scenarios, built FMUs, results.

None of these depends on the working directory:

==================  ==========================================  ===========================================
                    source checkout (``pip install -e .``)      installed (``pip install .``)
==================  ==========================================  ===========================================
scenarios           ``<checkout>/scenarios``                    the package data ``cosim/_scenarios``
FMUs                ``<checkout>/build/fmus``                   ``$XDG_CACHE_HOME/adrc-cosim/<version>/fmus``
results             ``<checkout>/results``                      ``$XDG_DATA_HOME/adrc-cosim/results``
==================  ==========================================  ===========================================

``$COSIM_FMU_DIR`` and ``$COSIM_RESULTS_DIR`` override the FMU and results folders, and
every CLI verb takes ``--fmu-dir`` / ``--out``. ``$XDG_CACHE_HOME`` defaults to
``~/.cache`` and ``$XDG_DATA_HOME`` to ``~/.local/share``.
"""
from __future__ import annotations

import os
import tomllib
from functools import lru_cache
from importlib import metadata
from pathlib import Path

DIST_NAME = "adrc-cosim"


@lru_cache(maxsize=1)
def checkout_root():
    """The source checkout this package runs from, or ``None`` for an installed copy.

    A checkout is the folder above the ``cosim`` package when it holds this project's
    ``pyproject.toml`` and its ``scenarios/`` folder.
    """
    root = Path(__file__).resolve().parent.parent
    try:
        name = tomllib.loads((root / "pyproject.toml").read_text())["project"]["name"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return root if name == DIST_NAME and (root / "scenarios").is_dir() else None


def scenario_root():
    """The folder of the shipped scenarios (``auv/``, ``agv/``, ``manipulator/``, ``sweeps/``)."""
    root = checkout_root()
    if root is not None:
        return root / "scenarios"
    return Path(__file__).resolve().parent / "_scenarios"


def _version():
    try:
        return metadata.version(DIST_NAME)
    except metadata.PackageNotFoundError:
        return "unknown"


def _xdg(variable, fallback):
    value = os.environ.get(variable)
    return Path(value) if value and os.path.isabs(value) else Path.home() / fallback


def default_fmu_dir():
    """Where ``cosim build`` puts the FMUs and where scenarios look them up."""
    if os.environ.get("COSIM_FMU_DIR"):
        return Path(os.environ["COSIM_FMU_DIR"])
    root = checkout_root()
    if root is not None:
        return root / "build" / "fmus"
    return _xdg("XDG_CACHE_HOME", ".cache") / "adrc-cosim" / _version() / "fmus"


def default_results_dir():
    """The folder under which ``run``, ``sweep`` and ``reproduce`` write without ``--out``."""
    if os.environ.get("COSIM_RESULTS_DIR"):
        return Path(os.environ["COSIM_RESULTS_DIR"])
    root = checkout_root()
    if root is not None:
        return root / "results"
    return _xdg("XDG_DATA_HOME", ".local/share") / "adrc-cosim" / "results"
