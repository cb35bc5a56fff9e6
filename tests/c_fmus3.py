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

import sys
from pathlib import Path

import pytest

from c_fmus import build_c_fmus, compiler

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


_BUILT = {}  # session base temp folder -> {name: Path}


@pytest.fixture(scope="session")
def c_fmus3(tmp_path_factory):
    """``{name: Path of <name>.fmu}`` for every FMI 3.0 C test FMU, built once per session.

    Skips (a failure under ``COSIM_NO_SKIP=1``) without a C compiler or off Linux.
    """
    if not sys.platform.startswith("linux"):
        pytest.skip(f"the C test FMUs are built for {PLATFORM} only")
    if compiler() is None:
        pytest.skip("needs a C compiler (cc or gcc): apt-get install -y gcc")
    key = str(tmp_path_factory.getbasetemp())
    if key not in _BUILT:
        _BUILT[key] = build_c_fmus3(tmp_path_factory.mktemp("c_fmus3"))
    return dict(_BUILT[key])
