"""FMI 3.0 co-simulation FMUs written in C, to test the master's FMI 3.0 path against FMUs
that are not pythonfmu3's.

Each FMU is one C file and its ``modelDescription.xml`` in ``integration/c_fmus3/<Name>/``
(the FMI 3.0 API itself is the shared ``integration/c_fmus3/fmu3_common.h``; the variables,
their value references and what each FMU computes are listed in
``integration/c_fmus3/README.md``). :func:`build_c_fmus3` compiles each with the system C
compiler against the FMI 3.0 headers fmpy ships (``fmpy/c-code/fmi3Functions.h``), as
:func:`c_fmus.build_c_fmus` does the FMI 2.0 ones, into ``<Name>.fmu`` with
``binaries/x86_64-linux/<Name>.so``.

In a test module::

    from c_fmus3 import c_fmus3  # noqa: F401  (the session fixture)

    def test_something(c_fmus3):
        fmu = c_fmus3["Arrays3"]     # pathlib.Path of Arrays3.fmu

The FMI 2.0 twins of the two faults while loading (``NoLoad2``, ``BadGuid2``) live with the
FMI 2.0 FMUs in ``integration/c_fmus/`` and are built by the fixture ``fault_fmus2``.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from c_fmus import PLATFORM as PLATFORM_FMI2
from c_fmus import SOURCES as SOURCES_FMI2
from c_fmus import build_c_fmus, built_once

#: where the C sources and model descriptions are
SOURCES = Path(__file__).resolve().parent / "integration" / "c_fmus3"
#: the FMUs (model identifiers), in build order
NAMES = ("Arrays3", "Terminator3", "Warner3", "Sized3")
#: the FMUs of the FMI 3.0 types and cases of issue 22 (tests/integration/test_fmi3_types*.py):
#: co-simulation FMUs that fmpy runs ...
TYPE_CASE_NAMES = ("Types3", "Structural3", "EarlyStop3")
#: ... and those the master refuses or cannot load (Scheduled Execution only, a binary that
#: does not load, an instantiation that fails)
FAULT_NAMES = ("Clocks3", "NoLoad3", "BadToken3")
#: the FMI 2.0 FMUs of the faults while loading, in ``integration/c_fmus/`` (not in
#: :data:`c_fmus.NAMES`: they are built only for the tests that load them)
FAULT_NAMES_FMI2 = ("NoLoad2", "BadGuid2")
#: the binaries folder of an FMI 3.0 FMU on this platform
PLATFORM = "x86_64-linux"


def build_c_fmus3(dest_dir, names=NAMES + TYPE_CASE_NAMES + FAULT_NAMES, cc=None):
    """Compile and zip the FMI 3.0 C test FMUs into ``dest_dir``: ``{name: Path of <name>.fmu}``
    (:func:`c_fmus.build_c_fmus`; raises its ``BuildError``)."""
    return build_c_fmus(dest_dir, names, cc, sources=SOURCES, platform=PLATFORM)


def build_fault_fmus2(dest_dir, names=FAULT_NAMES_FMI2, cc=None):
    """Compile and zip the FMI 2.0 load-fault FMUs (:data:`FAULT_NAMES_FMI2`) into
    ``dest_dir`` (:func:`c_fmus.build_c_fmus`)."""
    return build_c_fmus(dest_dir, names, cc, sources=SOURCES_FMI2, platform=PLATFORM_FMI2)


@pytest.fixture(scope="session")
def fault_fmus2(tmp_path_factory):
    """``{name: Path of <name>.fmu}`` for the FMI 2.0 load-fault FMUs, built once per test
    session (:func:`c_fmus.built_once`)."""
    return built_once(tmp_path_factory, "fault_fmus2", build_fault_fmus2)


@pytest.fixture(scope="session")
def c_fmus3(tmp_path_factory):
    """``{name: Path of <name>.fmu}`` for every FMI 3.0 C test FMU, built once per test
    session (:func:`c_fmus.built_once`: skips without a C compiler or off Linux)."""
    return built_once(tmp_path_factory, "c_fmus3", build_c_fmus3)


def scenario_text(components, *, connections=(), signals=(), stop=0.05, step=0.01, extra=""):
    """A scenario file's text for the FMI 3.0 C test FMUs: ``components``
    ``{name: {"fmu": path, key: value}}`` (no ``fmi`` key unless given: a path's edition is
    read from the file), ``connections`` ``[(from, to)]``, the recorded ``signals``, and
    ``extra`` TOML appended as it is."""
    from toml_text import toml_value

    parts = [f'[experiment]\nname = "types3"\nstop = {stop!r}\nbase_step = {step!r}\n']
    for name, table in components.items():
        body = "".join(f"{k} = {toml_value(str(v) if k == 'fmu' else v)}\n" for k, v in table.items())
        parts.append(f"[components.{name}]\n{body}")
    parts += [f"[[connections]]\nfrom = {toml_value(s)}\nto = {toml_value(d)}\n" for s, d in connections]
    parts.append(f"[recording]\nsignals = {toml_value(list(signals))}\n")
    return "\n".join(parts) + extra
