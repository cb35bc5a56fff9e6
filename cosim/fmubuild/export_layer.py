"""adrc-cosim's own FMI export layers: ``fmi2_export/fmi2_python.c`` (FMI 2.0, pythonfmu slaves)
and ``fmi3_export/fmi3_python.c`` (FMI 3.0, pythonfmu3 slaves), compiled for the build.

``cosim build`` puts the compiled layer into each FMU as ``binaries/linux64/<id>.so`` (FMI 3.0:
``binaries/x86_64-linux/<id>.so``) in place of pythonfmu's (pythonfmu3's) stock binary (see
:mod:`cosim.fmubuild.build`). What a layer does and why is in its C file's header; what both share
(Python's start-up, the C-API lookup, the loader's start, logging and FMU-state helpers, the
planned exchange of Real/Float64 values, the calls of a bound slave) is ``fmi2_export/python_runtime.h`` and ``python_slave.h``, which both
include. The Python a layer runs in the host to load a slave is
``fmi2_export/slave_loader.py`` (FMI 3.0: followed by ``fmi3_export/slave_loader3.py``),
compiled into the library as a C string (an FMU never imports the installed project).

The library is compiled once per source, compiler and Python, with the system C compiler
(``$CC``, ``cc`` or ``gcc``)::

    cc -shared -fPIC -O2 -fvisibility=hidden -Wl,-z,nodelete fmi2_python.c -ldl -lpthread

against the FMI 2.0 (3.0) headers vendored beside it, into the per-user cache of
:mod:`cosim.engine.native` (``<user cache>/adrc-cosim``), written atomically. It does not link
libpython (see the C file): the path of this Python's shared libpython and its home are
compiled in, for hosts without Python. Without a compiler (or with ``COSIM_EXPORT_LAYER=stock``
in the environment) :func:`compiled_layer` returns None and the build keeps pythonfmu's stock
binary, saying so.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path

from ..locations import LocationError



def _cosim_version():
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("adrc-cosim")
    except PackageNotFoundError:  # a source tree that is not installed
        return "unknown"

_HERE = Path(__file__).with_name("fmi2_export")
_HERE3 = Path(__file__).with_name("fmi3_export")
SOURCE = _HERE / "fmi2_python.c"
LOADER = _HERE / "slave_loader.py"
#: the C both layers include (``python_runtime.h``, ``python_slave.h``)
RUNTIME = (_HERE / "python_runtime.h", _HERE / "python_slave.h")
_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
SOURCE3 = _HERE3 / "fmi3_python.c"
LOADER3 = _HERE3 / "slave_loader3.py"
_HEADERS3 = ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")

#: what the FMU says about its Linux binary (``resources/cosim_export_layer.txt``, run.json)
LAYER_VERSION = f"adrc-cosim {_cosim_version()}"
LAYER_VERSION3 = f"{LAYER_VERSION} (FMI 3.0)"
STOCK = "pythonfmu stock"
#: the marker file the build writes into each FMU
MARKER = "resources/cosim_export_layer.txt"

FLAGS = ("-shared", "-fPIC", "-O2", "-fvisibility=hidden", "-Wl,-z,nodelete")


@dataclass(frozen=True)
class _Edition:
    """What one layer is compiled from, and where it goes in an FMU."""

    source: Path
    loaders: tuple        # the loader texts, in order: (file, name of its C-string include)
    headers: tuple        # every other file it includes (hashed into the cache key)
    include_dirs: tuple
    stem: str             # of the cached library's file name
    version: str          # the marker's first line
    binary: str           # the Linux binary in the FMU, ``{id}`` the model identifier
    token: str            # the marker key of the GUID (FMI 3.0: instantiation token)
    flags: tuple          # the marker keys of the FMU-state capabilities


_EDITIONS = {
    "2.0": _Edition(SOURCE, ((LOADER, "slave_loader.inc"),), (*(_HERE / n for n in _HEADERS), *RUNTIME),
                    (_HERE,), "fmi2_python", LAYER_VERSION, "binaries/linux64/{id}.so", "guid",
                    ("canGetAndSetFMUstate", "canSerializeFMUstate")),
    "3.0": _Edition(SOURCE3, ((LOADER, "slave_loader.inc"), (LOADER3, "slave_loader3.inc")),
                    (*(_HERE3 / n for n in _HEADERS3), *RUNTIME), (_HERE3, _HERE), "fmi3_python", LAYER_VERSION3,
                    "binaries/x86_64-linux/{id}.so", "instantiationToken",
                    ("canGetAndSetFMUState", "canSerializeFMUState")),
}


def _edition(fmi):
    try:
        return _EDITIONS[fmi]
    except KeyError:
        raise ValueError(f"FMI version {fmi!r}: expected one of {', '.join(_EDITIONS)}") from None


def stock_name(fmi="2.0"):
    """What an FMU's marker calls the stock binary: ``STOCK`` for FMI 2.0 (pythonfmu), or
    ``pythonfmu3 <version> stock (FMI 3.0)``."""
    if _edition(fmi) is _EDITIONS["2.0"]:
        return STOCK
    from importlib.metadata import PackageNotFoundError, version

    try:
        v = version("pythonfmu3")
    except PackageNotFoundError:
        v = "unknown"
    return f"pythonfmu3 {v} stock (FMI 3.0)"


@dataclass(frozen=True)
class Layer:
    """A compiled layer: the library file and the text of the FMU's marker."""

    path: Path
    version: str


def marker_text(layer, guid, cosimulation, fmi="2.0"):
    """The text of ``resources/cosim_export_layer.txt``: first line the binary (``LAYER_VERSION``
    or ``STOCK``; FMI 3.0: ``LAYER_VERSION3`` or :func:`stock_name`), then ``key=value`` lines
    the layer reads at instantiation (a host such as fmpy extracts only ``binaries/`` and
    ``resources/``, not ``modelDescription.xml``): the GUID (FMI 3.0: ``instantiationToken``)
    and the FMU-state capabilities of the ``<CoSimulation>`` element."""
    ed = _edition(fmi)
    lines = [layer.version if layer is not None else stock_name(fmi), f"{ed.token}={guid}"]
    for flag in ed.flags:
        lines.append(f"{flag}={cosimulation.get(flag, 'false')}")
    return "\n".join(lines) + "\n"


def read_marker(lines):
    """The binary named by a marker's text (its first line), e.g. ``adrc-cosim 0.1.0``."""
    first = lines.splitlines()[0].strip() if lines.strip() else ""
    return first or STOCK


def layer_of_fmu(path):
    """Which FMI export layer an FMU file's Linux binary is (for ``run.json``): the first line of
    its marker, ``STOCK`` for a pythonfmu FMU without one, None for any other FMU (or an
    unreadable archive)."""
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            if MARKER in names:
                return read_marker(z.read(MARKER).decode("utf-8", "replace"))
            md = ET.fromstring(z.read("modelDescription.xml"))
    except (OSError, zipfile.BadZipFile, KeyError, ET.ParseError, ValueError):
        return None
    tool = md.get("generationTool") or ""
    return stock_name("3.0") if tool.startswith("PythonFMU3") else STOCK if tool.startswith("PythonFMU") else None


def compiler():
    """The C compiler's command (``$CC`` split as a shell would, ``cc``, ``gcc``) or None."""
    from ..toolchain import c_compiler

    return c_compiler()


def libpython():
    """This Python's shared libpython (the layer loads it in a host without Python), or ''."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return ""
    path = Path(sysconfig.get_config_var("LIBDIR") or "") / (sysconfig.get_config_var("LDLIBRARY") or "")
    return str(path) if path.is_file() else ""


def loader_include(text):
    """``slave_loader.py`` as the body of a C string literal (one quoted line per line)."""
    lines = []
    for line in text.splitlines(keepends=True):
        escaped = line.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
        lines.append(f'"{escaped}"')
    return "\n".join(lines) + "\n"


def _defines(ed):
    def c_string(value):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'

    return {"COSIM_LIBPYTHON": c_string(libpython()), "COSIM_PYTHONHOME": c_string(sys.base_prefix),
            "COSIM_LAYER_VERSION": c_string(ed.version)}


def _cache_key(cc, ed):
    h = hashlib.sha256()
    for f in (ed.source, *(path for path, _ in ed.loaders), *ed.headers):
        h.update(f.read_bytes())
    h.update(repr((cc, FLAGS, sorted(_defines(ed).items()))).encode())
    return h.hexdigest()[:16]


def _cache_dir():
    from ..engine.native import cache_dir as native_cache

    return native_cache()


def expected_key(fmi="2.0"):
    """What the FMUs' Linux binary is built from now: the layer's cache key, or the stock
    binary's name (recorded per FMU in the build's manifest: a change rebuilds the FMUs)."""
    ed, cc = _edition(fmi), compiler()
    if os.environ.get("COSIM_EXPORT_LAYER", "") == "stock" or cc is None:
        return stock_name(fmi)
    return f"{ed.version} {_cache_key(cc, ed)}"


def compiled_layer(log=None, fmi="2.0"):
    """The layer of FMI version ``fmi`` compiled for this Python (cached), or None: no
    compiler, a failed compile or ``COSIM_EXPORT_LAYER=stock``. ``log`` gets one line saying
    why it is None."""
    log = log or (lambda message: None)
    ed, stock = _edition(fmi), stock_name(fmi)
    if os.environ.get("COSIM_EXPORT_LAYER", "") == "stock":
        log(f"building with the {stock} binary: COSIM_EXPORT_LAYER=stock")
        return None
    cc = compiler()
    if cc is None:
        given = os.environ.get("CC", "").strip()
        why = f"$CC is {given!r}, whose program is not on PATH" if given else "no cc or gcc on PATH"
        log(f"building with the {stock} binary: no C compiler ({why})")
        return None
    try:
        target = _cache_dir() / f"{ed.stem}-{_cache_key(cc, ed)}-{sys.implementation.cache_tag}.so"
        if not target.is_file():
            problem = _compile(cc, target, ed)
            if problem:
                log(f"building with the {stock} binary: compiling {ed.source} failed ({problem})")
                return None
    except (OSError, LocationError) as exc:  # LocationError: no usable home folder
        log(f"building with the {stock} binary: no cache folder for the export layer ({exc})")
        return None
    return Layer(target, ed.version)


def _compile(cc, target, ed):
    """Compile into ``target`` atomically; the compiler's last error line, or None."""
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="cosim_layer_") as tmp:
        for loader, include in ed.loaders:
            (Path(tmp) / include).write_text(loader_include(loader.read_text()))
        out = Path(tmp) / "layer.so"
        cmd = [*cc, *FLAGS, *(f"-I{d}" for d in ed.include_dirs), f"-I{tmp}",
               *(f"-D{k}={v}" for k, v in _defines(ed).items()), "-o", str(out), str(ed.source), "-ldl", "-lpthread"]
        try:
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        except (OSError, subprocess.SubprocessError) as exc:
            return str(exc)
        if done.returncode != 0:
            lines = [line for line in done.stderr.splitlines() if "error" in line] or done.stderr.splitlines()
            return lines[0] if lines else f"exit code {done.returncode}"
        fd, part = tempfile.mkstemp(prefix=target.stem + ".", suffix=".so", dir=target.parent)
        os.close(fd)
        try:
            shutil.copyfile(out, part)
            os.replace(part, target)
        finally:
            if os.path.exists(part):
                os.unlink(part)
    return None


def with_layer(entries, md, layer=...):
    """Archive members ``[(ZipInfo, bytes), ...]`` of a pythonfmu FMU with
    ``binaries/linux64/<id>.so`` replaced by the compiled layer (kept when there is none) and
    the marker ``resources/cosim_export_layer.txt`` (:func:`marker_text`) added; for a
    pythonfmu3 FMU (``fmiVersion="3.0"``) the FMI 3.0 layer as ``binaries/x86_64-linux/<id>.so``
    (every other binary is kept).

    ``md`` is the parsed ``modelDescription.xml``; ``layer`` defaults to :func:`compiled_layer`
    of the FMU's FMI version (pass None for the stock binary).
    """
    fmi = "3.0" if (md.get("fmiVersion") or "").startswith("3") else "2.0"
    layer = compiled_layer(fmi=fmi) if layer is ... else layer
    cs = md.find("CoSimulation")
    binary = _edition(fmi).binary.format(id=cs.get("modelIdentifier"))
    token = md.get("instantiationToken" if fmi == "3.0" else "guid")
    out = []
    for info, data in entries:
        if info.filename == binary and layer is not None:
            data = layer.path.read_bytes()
        if info.filename != MARKER:
            out.append((info, data))
    marker = zipfile.ZipInfo(MARKER, date_time=out[-1][0].date_time if out else (1980, 1, 1, 0, 0, 0))
    marker.compress_type = zipfile.ZIP_DEFLATED
    out.append((marker, marker_text(layer, token, cs, fmi).encode()))
    return out


def rewrite_fmu(src, dest, layer=...):
    """Copy the FMU ``src`` to ``dest`` with :func:`with_layer` applied (for tests and
    benchmarks that build an FMU with pythonfmu alone); returns ``dest``."""
    with zipfile.ZipFile(src) as z:
        md_bytes = z.read("modelDescription.xml")
        entries = [(i, z.read(i.filename)) for i in z.infolist() if i.filename != "modelDescription.xml"]
    members = with_layer(entries, ET.fromstring(md_bytes), layer)
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", md_bytes)
        for info, data in members:
            z.writestr(info, data)
    return Path(dest)
