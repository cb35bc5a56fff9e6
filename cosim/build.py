"""Build the slaves of ``controllers_fmu`` and ``plants_fmu`` into FMUs.

Each slave script (one ``Fmi2Slave`` class per file in ``<package>/slaves/``) is built
with pythonfmu into ``build/fmus/<ClassName>.fmu``. The pure package the slave imports
(``controllers_fmu`` or ``plants_fmu`` without its ``slaves`` folder) is copied into the
FMU's ``resources/`` so that the FMU needs only Python with numpy/scipy from its host.

After pythonfmu has written the archive, two things are added to it:

* units: a variable description that ends in ``[unit]`` gets ``unit="unit"`` and the
  unit is declared in ``<UnitDefinitions>`` (pythonfmu's ``Real`` has no unit field);
* ``documentation/index.html``: the slave module's docstring and a table of every
  variable with causality, unit, start value and description;
* the exception guard of :mod:`cosim.fmu_guard`, appended to the slave script inside the
  FMU and applied to its class (no Python exception may reach pythonfmu's C++ layer).

A build is skipped when a hash over the slave, the bundled package, the pythonfmu
version and this module's format number equals the one recorded in
``build/fmus/manifest.json``.
"""
from __future__ import annotations

import ast
import hashlib
import html
import importlib.util
import json
import os
import re
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path

from .errors import BuildError

#: bump when the post-processing of the archive changes
BUILD_FORMAT = 4

#: packages holding slaves; the pure part of each is bundled into its FMUs
SLAVE_PACKAGES = ("controllers_fmu", "plants_fmu")

#: base-unit exponents of the units used by the slaves (FMI 2.0 ``BaseUnit``)
_BASE_UNITS = {
    "s": {"s": 1},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "m2": {"m": 2},
    "kg/m3": {"kg": 1, "m": -3},
    "kg": {"kg": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "kg.m2": {"kg": 1, "m": 2},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "N.m.s2/rad2": {"kg": 1, "m": 2, "rad": -2},
    "V": {"kg": 1, "m": 2, "s": -3, "A": -1},
    "A": {"A": 1},
    "Ohm": {"kg": 1, "m": 2, "s": -3, "A": -2},
    "N.m/A": {"kg": 1, "m": 2, "s": -2, "A": -1},
    "V.s/rad": {"kg": 1, "m": 2, "s": -2, "A": -1, "rad": -1},
    "V/rad": {"kg": 1, "m": 2, "s": -3, "A": -1, "rad": -1},
    "V/(rad.s)": {"kg": 1, "m": 2, "s": -4, "A": -1, "rad": -1},
    "rad/(s2.V)": {"rad": 1, "kg": -1, "m": -2, "s": 1, "A": 1},
    "1": {},
}

_UNIT_RE = re.compile(r"\[([^\[\]]+)\]\s*$")


@dataclass(frozen=True)
class SlaveSource:
    """A slave script and the pure package bundled with it."""

    class_name: str
    script: Path
    package_dir: Path

    def source_files(self):
        """Every file whose content goes into the FMU, in a fixed order."""
        files = [self.script]
        for f in sorted(self.package_dir.rglob("*.py")):
            rel = f.relative_to(self.package_dir)
            if rel.parts[0] == "slaves" or "__pycache__" in rel.parts:
                continue
            files.append(f)
        return files

    def digest(self, pythonfmu_version):
        h = hashlib.sha256()
        from .fmu_guard import GUARD_SOURCE

        h.update(f"format={BUILD_FORMAT};pythonfmu={pythonfmu_version}".encode())
        h.update(GUARD_SOURCE.encode())
        for f in self.source_files():
            h.update(str(f.relative_to(self.package_dir.parent)).encode())
            h.update(f.read_bytes())
        return h.hexdigest()


def _package_dir(name):
    spec = importlib.util.find_spec(name)
    if spec is None or not spec.submodule_search_locations:
        raise BuildError(f"package '{name}' not found: install the project (pip install -e .)")
    return Path(list(spec.submodule_search_locations)[0])


def _slave_class_name(script):
    tree = ast.parse(script.read_text(), filename=str(script))
    names = [
        node.name
        for node in tree.body
        if isinstance(node, ast.ClassDef)
        and any(getattr(b, "id", getattr(b, "attr", None)) == "Fmi2Slave" for b in node.bases)
    ]
    if len(names) != 1:
        raise BuildError(f"{script}: expected exactly one Fmi2Slave class, found {names}")
    return names[0]


def discover_slaves():
    """All slave sources of the project, sorted by class name."""
    slaves = []
    for pkg in SLAVE_PACKAGES:
        pkg_dir = _package_dir(pkg)
        for script in sorted((pkg_dir / "slaves").glob("*.py")):
            if script.name.startswith("_"):
                continue
            slaves.append(SlaveSource(_slave_class_name(script), script, pkg_dir))
    return sorted(slaves, key=lambda s: s.class_name)


def default_fmu_dir():
    """Where the FMUs are built: see :mod:`cosim.locations`."""
    from .locations import default_fmu_dir as _default

    return _default()


def _pythonfmu_version():
    from pythonfmu import __version__

    return __version__


def _read_manifest(fmu_dir):
    try:
        return json.loads((fmu_dir / "manifest.json").read_text())
    except (OSError, ValueError):
        return {}


def stale_slaves(fmu_dir=None):
    """The slaves whose FMU is missing or older than its sources."""
    fmu_dir = Path(fmu_dir or default_fmu_dir())
    manifest = _read_manifest(fmu_dir)
    version = _pythonfmu_version()
    return [
        s
        for s in discover_slaves()
        if not (fmu_dir / f"{s.class_name}.fmu").is_file()
        or manifest.get(s.class_name) != s.digest(version)
    ]


def build_all(fmu_dir=None, *, force=False, log=None):
    """Build every slave whose FMU is missing or stale.

    Returns
    -------
    list of (class_name, path, rebuilt)
    """
    fmu_dir = Path(fmu_dir or default_fmu_dir())
    fmu_dir.mkdir(parents=True, exist_ok=True)
    manifest = _read_manifest(fmu_dir)
    version = _pythonfmu_version()
    out = []
    for slave in discover_slaves():
        target = fmu_dir / f"{slave.class_name}.fmu"
        digest = slave.digest(version)
        if not force and target.is_file() and manifest.get(slave.class_name) == digest:
            out.append((slave.class_name, target, False))
            continue
        if log:
            log(f"building {target}")
        build_one(slave, target)
        manifest[slave.class_name] = digest
        (fmu_dir / "manifest.json").write_text(json.dumps(manifest, indent=1, sort_keys=True))
        out.append((slave.class_name, target, True))
    return out


def build_one(slave, target):
    """Build one slave into ``target`` (written atomically)."""
    from pythonfmu.builder import FmuBuilder

    target = Path(target)
    with tempfile.TemporaryDirectory(prefix="cosim_build_") as tmp:
        tmp = Path(tmp)
        stage = tmp / slave.package_dir.name
        for f in slave.source_files()[1:]:
            dest = stage / f.relative_to(slave.package_dir)
            dest.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(f, dest)
        options = _build_options(slave.script)
        path_before = list(sys.path)
        try:
            built = FmuBuilder.build_FMU(
                slave.script, dest=tmp / "out", project_files=[stage], **options
            )
        except Exception as exc:  # pythonfmu raises bare exceptions
            raise BuildError(f"{slave.script}: pythonfmu build failed: {exc}") from exc
        finally:
            # pythonfmu imports the slave script by its module name and puts its folder on
            # sys.path; left there, an FMU of that slave instantiated later in this process
            # would import the source module instead of the FMU's own copy (the pythonfmu
            # same-name trap), without the guard the build adds to that copy
            sys.modules.pop(slave.script.stem, None)
            sys.path[:] = path_before
        doc = _module_docstring(slave.script)
        tmp_target = target.with_suffix(".fmu.tmp")
        _postprocess(Path(built), tmp_target, doc, slave)
        os.replace(tmp_target, target)
    return target


def _build_options(script):
    """pythonfmu model options a slave asks for with a module-level ``FMU_OPTIONS`` dict."""
    tree = ast.parse(script.read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            getattr(t, "id", None) == "FMU_OPTIONS" for t in node.targets
        ):
            return ast.literal_eval(node.value)
    return {}


def _module_docstring(script):
    return ast.get_docstring(ast.parse(script.read_text())) or ""


def _unit_of(description):
    m = _UNIT_RE.search(description or "")
    return m.group(1).strip() if m else None


def _postprocess(src, dest, doc, slave):
    with zipfile.ZipFile(src) as zin:
        md = ET.fromstring(zin.read("modelDescription.xml"))
        entries = [(i, zin.read(i.filename)) for i in zin.infolist() if i.filename != "modelDescription.xml"]
    units = []
    rows = []
    for sv in md.iter("ScalarVariable"):
        unit = _unit_of(sv.get("description"))
        typ = next(iter(sv))
        if unit is not None and typ.tag == "Real":
            typ.set("unit", unit)
            if unit not in units:
                units.append(unit)
        rows.append(
            (
                sv.get("name"),
                sv.get("causality", "local"),
                typ.tag,
                unit or "",
                typ.get("start", ""),
                sv.get("description", ""),
            )
        )
    if units:
        ud = ET.Element("UnitDefinitions")
        for unit in units:
            u = ET.SubElement(ud, "Unit", name=unit)
            base = _BASE_UNITS.get(unit)
            if base:
                ET.SubElement(u, "BaseUnit", {k: str(v) for k, v in base.items()})
        children = list(md)
        pos = next(i for i, c in enumerate(children) if c.tag == "CoSimulation") + 1
        md.insert(pos, ud)
    ET.indent(md, space="  ")
    xml = b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(md, encoding="utf-8")
    from .fmu_guard import guard_source

    script = f"resources/{slave.script.name}"
    if script not in {i.filename for i, _ in entries}:
        raise BuildError(f"{slave.script}: pythonfmu did not put the script at {script}")
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        zout.writestr("modelDescription.xml", xml)
        for info, data in entries:
            if info.filename == script:
                data = data + guard_source(slave.class_name).encode()
            zout.writestr(info, data)
        zout.writestr("documentation/index.html", _doc_html(md.get("modelName"), doc, rows))


def _doc_html(name, doc, rows):
    cells = "\n".join(
        "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows
    )
    return (
        f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>{html.escape(name)}</title></head>"
        f"<body><h1>{html.escape(name)}</h1>\n<pre>{html.escape(doc)}</pre>\n"
        "<h2>Variables</h2>\n<table border='1'><tr><th>name</th><th>causality</th><th>type</th>"
        f"<th>unit</th><th>start</th><th>description</th></tr>\n{cells}\n</table>"
        "<p>Needs Python 3 with numpy and scipy on the host. On Linux, a host that is not "
        "Python itself needs LD_PRELOAD=libpython3.x.so.</p></body></html>\n"
    )


def validate_all(fmu_dir=None):
    """Run ``fmpy.validation.validate_fmu`` on every built FMU.

    Returns
    -------
    dict
        FMU path -> list of problems (empty when valid).
    """
    from fmpy.validation import validate_fmu

    fmu_dir = Path(fmu_dir or default_fmu_dir())
    return {str(p): list(validate_fmu(str(p))) for p in sorted(fmu_dir.glob("*.fmu"))}
