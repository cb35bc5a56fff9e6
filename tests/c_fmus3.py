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
"""
from __future__ import annotations

from pathlib import Path

import pytest

from c_fmus import build_c_fmus, built_once

#: where the C sources and model descriptions are
SOURCES = Path(__file__).resolve().parent / "integration" / "c_fmus3"
#: the FMUs (model identifiers), in build order
NAMES = ("Arrays3", "Terminator3", "Warner3", "Sized3")
#: the binaries folder of an FMI 3.0 FMU on this platform
PLATFORM = "x86_64-linux"


def build_c_fmus3(dest_dir, names=NAMES, cc=None):
    """Compile and zip the FMI 3.0 C test FMUs into ``dest_dir``: ``{name: Path of <name>.fmu}``
    (:func:`c_fmus.build_c_fmus`; raises its ``BuildError``)."""
    return build_c_fmus(dest_dir, names, cc, sources=SOURCES, platform=PLATFORM)


@pytest.fixture(scope="session")
def c_fmus3(tmp_path_factory):
    """``{name: Path of <name>.fmu}`` for every FMI 3.0 C test FMU, built once per test
    session (:func:`c_fmus.built_once`: skips without a C compiler or off Linux)."""
    return built_once(tmp_path_factory, "c_fmus3", build_c_fmus3)
