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
every CLI verb takes ``--fmu-dir`` / ``--out``; a relative value of either variable would
depend on the working directory and is refused (:class:`LocationError`, exit code 2).
``$XDG_CACHE_HOME`` defaults to ``~/.cache`` and ``$XDG_DATA_HOME`` to ``~/.local/share``;
a relative value of those is ignored, as the XDG Base Directory specification says
(:func:`xdg_dir`, also used by :mod:`cosim.engine.native` for its compiled helper).
"""
from __future__ import annotations

import os
import tomllib
from functools import lru_cache
from importlib import metadata
from pathlib import Path

from .errors import LocationError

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


def xdg_dir(variable, fallback):
    """The XDG base folder ``$variable``, or ``~/fallback`` when it is unset, empty or relative.

    The XDG Base Directory specification says a relative value is invalid and must be
    ignored; honouring it would put files under the working directory.

    Raises
    ------
    LocationError
        The fallback is needed and the home folder is not an absolute path (``$HOME``
        relative or empty) or cannot be determined.
    """
    value = os.environ.get(variable)
    if value and os.path.isabs(value):
        return Path(value)
    if os.environ.get("HOME") == "":  # Path.home() would say "/": the files would go under /
        raise LocationError(f"HOME: expected an absolute path, got '' (or set {variable} to an "
                            f"absolute path)")
    try:
        home = Path.home()
    except (RuntimeError, KeyError, OSError):
        raise LocationError(f"{variable} is not set and the home folder cannot be determined: "
                            f"set {variable} to an absolute path") from None
    if not home.is_absolute():
        raise LocationError(f"HOME: expected an absolute path, got {str(home)!r} "
                            f"(or set {variable} to an absolute path)")
    return home / fallback


_xdg = xdg_dir  # the former private name


def _absolute_from_env(variable):
    """``$variable`` as a Path, ``None`` when unset or empty; a relative value is refused."""
    value = os.environ.get(variable)
    if not value:
        return None
    if not os.path.isabs(value):
        raise LocationError(f"{variable}: expected an absolute path, got {value!r}")
    return Path(value)


def default_fmu_dir():
    """Where ``cosim build`` puts the FMUs and where scenarios look them up.

    Raises
    ------
    LocationError
        ``$COSIM_FMU_DIR`` is a relative path (or the user cache folder is unknown).
    """
    folder = _absolute_from_env("COSIM_FMU_DIR")
    if folder is not None:
        return folder
    root = checkout_root()
    if root is not None:
        return root / "build" / "fmus"
    return xdg_dir("XDG_CACHE_HOME", ".cache") / "adrc-cosim" / _version() / "fmus"


def default_results_dir():
    """The folder under which ``run``, ``sweep`` and ``reproduce`` write without ``--out``.

    Raises
    ------
    LocationError
        ``$COSIM_RESULTS_DIR`` is a relative path (or the user data folder is unknown).
    """
    folder = _absolute_from_env("COSIM_RESULTS_DIR")
    if folder is not None:
        return folder
    root = checkout_root()
    if root is not None:
        return root / "results"
    return xdg_dir("XDG_DATA_HOME", ".local/share") / "adrc-cosim" / "results"
