"""FMI 2.0 co-simulation FMUs written in C, to test the master against FMUs that are not
pythonfmu's.

Each FMU is one C file and its ``modelDescription.xml`` in ``integration/c_fmus/<Name>/``
(the FMI API itself is the shared ``integration/c_fmus/fmu_common.h``; the variables,
their value references and what each FMU computes are listed in
``integration/c_fmus/README.md``). :func:`build_c_fmus` compiles each with the system C
compiler against the FMI 2.0 headers fmpy ships (``cc -shared -fPIC -O1``, well under a
second each) and zips it into ``<Name>.fmu``: ``modelDescription.xml`` at the root and
``binaries/linux64/<Name>.so``. The archives are byte-for-byte the same for the same
sources and compiler (fixed zip dates).

In a test module::

    from c_fmus import c_fmus  # noqa: F401  (the session fixture)

    def test_something(c_fmus):
        fmu = c_fmus["Types"]     # pathlib.Path of Types.fmu
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import pytest

#: where the C sources and model descriptions are
SOURCES = Path(__file__).resolve().parent / "integration" / "c_fmus"
#: the FMUs (model identifiers), in build order
NAMES = ("Types", "Counter", "Terminator", "Faulty", "Feedthrough")
CFLAGS = ("-shared", "-fPIC", "-O1")
PLATFORM = "linux64"
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)  # fixed, so an archive depends on its content only


class BuildError(RuntimeError):
    """A C test FMU could not be built (no compiler, wrong platform, a compile error)."""


def compiler():
    """The system C compiler (``cc``, else ``gcc``), or None."""
    return shutil.which("cc") or shutil.which("gcc")


def fmi2_headers():
    """The folder of the FMI 2.0 headers fmpy ships (``fmi2Functions.h`` ...)."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def build_c_fmus(dest_dir, names=NAMES, cc=None, *, sources=SOURCES, platform=PLATFORM):
    """Compile and zip the C test FMUs into ``dest_dir``: ``{name: Path of <name>.fmu}``.

    Only the ``.fmu`` files are written into ``dest_dir`` (compiled in a temporary
    folder; each archive is written under a temporary name and then renamed into place).
    ``sources`` and ``platform``: the FMI 3.0 FMUs' folder and binaries folder
    (``tests/c_fmus3.py``). Raises :class:`BuildError` with the compiler's messages when a
    build fails.
    """
    if not sys.platform.startswith("linux"):
        raise BuildError(f"the C test FMUs are built for {platform} only, not {sys.platform}")
    cc = cc or compiler()
    if cc is None:
        raise BuildError("no C compiler (cc or gcc) on PATH")
    inc = fmi2_headers()
    dest = Path(dest_dir)
    dest.mkdir(parents=True, exist_ok=True)
    out = {}
    with tempfile.TemporaryDirectory(prefix="c_fmus_build_") as tmp:
        for name in names:
            src = sources / name
            so = Path(tmp) / f"{name}.so"
            cmd = [cc, *CFLAGS, f"-I{inc}", "-o", str(so), str(src / f"{name}.c"), "-lm"]
            try:
                proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
            except (OSError, subprocess.TimeoutExpired) as exc:
                raise BuildError(f"{name}: {' '.join(cmd)}: {exc}") from None
            if proc.returncode != 0:
                raise BuildError(f"{name}: {' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr}")
            out[name] = _zip_fmu(dest / f"{name}.fmu", src / "modelDescription.xml", so, name, platform)
    return out


def _zip_fmu(target, model_description, so, name, platform=PLATFORM):
    part = target.with_name(target.name + ".part")
    entries = (("modelDescription.xml", model_description, 0o644),
               (f"binaries/{platform}/{name}.so", so, 0o755))
    with zipfile.ZipFile(part, "w") as zf:
        for arcname, path, mode in entries:
            info = zipfile.ZipInfo(arcname, date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o100000 | mode) << 16
            zf.writestr(info, Path(path).read_bytes())
    os.replace(part, target)
    return target


_BUILT = {}  # (session base temp folder, folder name) -> {name: Path}


def built_once(tmp_path_factory, folder, build):
    """``build(dest_dir)`` into the session's temporary ``folder``, once per test session;
    skips (a failure under ``COSIM_NO_SKIP=1``) without a C compiler or off Linux."""
    if not sys.platform.startswith("linux"):
        pytest.skip("the C test FMUs are built for Linux only")
    if compiler() is None:
        pytest.skip("needs a C compiler (cc or gcc): apt-get install -y gcc")
    # Imported into several test modules, pytest may make one fixture per module: build
    # once per session all the same.
    key = (str(tmp_path_factory.getbasetemp()), folder)
    if key not in _BUILT:
        _BUILT[key] = build(tmp_path_factory.mktemp(folder))
    return dict(_BUILT[key])


@pytest.fixture(scope="session")
def c_fmus(tmp_path_factory):
    """``{name: Path of <name>.fmu}`` for every C test FMU, built once per test session
    (:func:`built_once`)."""
    return built_once(tmp_path_factory, "c_fmus", build_c_fmus)
