"""Build a user's own slave file (``cosim build FILE.py``) into an FMU like ours.

A user's file holds one class derived from pythonfmu's ``Fmi2Slave`` (written exactly as
pythonfmu's documentation teaches) or from the slave kit's ``ModelSlave``
(:mod:`controllers_fmu.slavekit`). It is built by the same path as the project's own
slaves (:mod:`cosim.fmubuild.build`), so it gets:

* adrc-cosim's FMI 2.0 export layer as its Linux binary (:mod:`cosim.fmubuild.export_layer`), and
  with ``fmi3=True`` (``cosim build --fmi3``) the FMI 3.0 edition too;
* private names (:mod:`cosim.fmubuild.private_names`): the script is ``_adrc_<Class>_<h>``, and each
  module the file imports from its own folder is bundled as the package ``<that>_<module>``
  (a single-file module ``helper.py`` becomes ``<that>_helper/__init__.py``; a package
  folder keeps its layout), so FMUs of same-named classes or same-named helper modules, of
  any version, run side by side in one process;
* the units and descriptions the file declares (below), ``<UnitDefinitions>``, the
  exception guard and ``documentation/index.html``, as every FMU of ours.

**Units.** pythonfmu 0.7's ``Real`` has no ``unit=`` argument, and a keyword it does not
know fails the file in pythonfmu itself. So a file declares its units in a mapping
``UNITS = {"T": "K", "P": "W"}`` of FMI variable name to unit, at module level or in the
slave class (a literal dict; read from the syntax tree, never executed). It is plain
Python that pythonfmu ignores, so the same file still builds with ``pythonfmu build``
(without units), and it works alike for a plain ``Fmi2Slave`` and a slave-kit file. The
build also takes a unit from a description ending in ``[unit]`` (the slave kit's
convention); ``UNITS`` wins where both name one. A name in ``UNITS`` that is not a Real
variable of the class is a build error naming the class's Real variables.

**Imports.** The file, and every module of its folder it imports, may import the standard
library, numpy, scipy, ``pythonfmu`` (the names of its FMI 2.0 API), the slave kit
(``controllers_fmu.slavekit``) and modules of the file's own folder. Anything else
(``pandas``, the installed ``cosim``, a module from elsewhere on ``sys.path``) would not be
in the FMU: it is a one-line :class:`~cosim.errors.BuildError` naming the file, the line
and the module, before anything is written.

**Where.** :func:`build_user_files` writes ``<out>/<Class>.fmu`` (default: next to the
file) and, with ``fmi3``, ``<out>/fmi3/<Class>.fmu``; every FMU of the call is built into a
temporary file first and only then moved into place, so a failure leaves nothing half
written. A ``<Class>.fmu`` there that this build did not write is not replaced without
``force``. :func:`cached_fmu` (a scenario's ``fmu = "thermal.py"``) builds into the FMU
folder (:func:`cosim.locations.default_fmu_dir`, or the run's ``--fmu-dir``) under
``user/<digest>/<Class>.fmu``, where ``digest`` covers the file, every bundled file, the
builder's version, the build format and the export layer: a changed file is built again
once, an unchanged one never; old entries are left for the user to delete.
"""
from __future__ import annotations

import ast
import hashlib
import os
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import BuildError

#: top-level modules a user's file may import besides the standard library and its folder
ALLOWED_THIRD_PARTY = ("numpy", "scipy", "pythonfmu")

#: the slave kit, importable by a user's file (``from controllers_fmu.slavekit import ...``)
KIT_MODULE = "controllers_fmu.slavekit"

#: the module- or class-level mapping of variable name -> unit
UNITS_NAME = "UNITS"

#: the subfolder of the FMU folder holding the builds of scenario-named ``.py`` files
CACHE_FOLDER = "user"

#: hex digits of the content digest in a cache folder's name
CACHE_DIGEST_CHARS = 16


@dataclass(frozen=True)
class UserSlave:
    """A user's slave file, what it bundles, and the units it declares.

    It offers what :func:`cosim.fmubuild.build._build_to` asks of a slave (``class_name``,
    ``script``, ``bundled_files``, ``packages``, ``private_name``, ``units``).

    Attributes
    ----------
    class_name : str
        The slave class (the FMU's model name and model identifier).
    script : Path
        The file.
    local : tuple of (str, Path)
        ``(name under the shared names, file)`` of each bundled module of the file's
        folder: ``helper/__init__.py`` for ``helper.py``, ``pkg/sub.py`` for a package.
    uses_kit : bool
        The file (or a local module) imports the slave kit, which is then bundled.
    units : dict
        Variable name -> unit from ``UNITS``.
    """

    class_name: str
    script: Path
    local: tuple = ()
    uses_kit: bool = False
    units: dict = field(default_factory=dict)

    def bundled_files(self, edition="2.0"):
        """``(name, file)`` of everything bundled besides the script (see :mod:`cosim.fmubuild.build`)."""
        from .build import (
            KIT_FMI2_NAMES,
            KIT_FMI3,
            KIT_FOLDER,
            KIT_PACKAGE,
            PYTHONFMU,
            _kit_files,
            _package_dir,
            _package_files,
        )

        out = list(self.local)
        if self.uses_kit:
            out.append((f"{KIT_PACKAGE}/__init__.py", _package_dir(KIT_PACKAGE) / "__init__.py"))
            out += _kit_files(edition)
        elif edition == "3.0":  # pythonfmu's API on pythonfmu3, for a plain Fmi2Slave
            names = _package_dir(KIT_PACKAGE) / KIT_FOLDER / KIT_FMI3 / KIT_FMI2_NAMES
            out += [(f"{PYTHONFMU}/{rel.as_posix()}", f) for rel, f in _package_files(names)
                    if rel.as_posix() != "__init__.py"]
            out.append((f"{PYTHONFMU}/__init__.py", Path(__file__).with_name("fmi2_on_fmi3.py")))
        return out

    def repair_model_description(self, md):
        """Make pythonfmu's FMI 2.0 ``modelDescription`` of a file written as pythonfmu's
        documentation teaches one that FMI 2.0 (and ``fmpy.validation``) accepts:

        * pythonfmu writes no ``variability`` when none is given, which means
          ``continuous``, allowed only for a Real: an Integer, Boolean or String variable
          without one is declared ``discrete`` (it changes only at communication points);
        * an output without ``initial="exact"`` is computed in initialisation mode
          (``calculated``, the default, or ``approx``): FMI 2.0 lists it in
          ``<InitialUnknowns>``, with no ``dependencies`` (that is: it may depend on any
          input or parameter).

        A variable that already declares a valid variability, or an output with
        ``initial="exact"``, is left as it is.
        """
        variables = list(md.iter("ScalarVariable"))
        for sv in variables:
            if next(iter(sv)).tag != "Real" and sv.get("variability", "continuous") == "continuous":
                sv.set("variability", "discrete")
        calculated = [i for i, sv in enumerate(variables, start=1)
                      if sv.get("causality") == "output" and sv.get("initial", "calculated") != "exact"]
        structure = md.find("ModelStructure")
        if not calculated or structure is None or structure.find("InitialUnknowns") is not None:
            return
        import xml.etree.ElementTree as ET

        initial = ET.SubElement(structure, "InitialUnknowns")
        for index in calculated:
            ET.SubElement(initial, "Unknown", index=str(index))

    def packages(self, edition="2.0"):
        """The top-level names of the bundled packages, sorted."""
        return sorted({name.partition("/")[0] for name, _ in self.bundled_files(edition)})

    def digest(self, builder_version, edition="2.0"):
        """sha256 over the build formats, the builder's version, the guard, the export
        layer's key and every bundled file (under its name in the FMU)."""
        from .build import BUILD_FORMAT, FMI3_BUILD_FORMAT, _export_layer_key
        from .fmu_guard import GUARD_SOURCE

        h = hashlib.sha256()
        h.update(f"user;format={BUILD_FORMAT}.{FMI3_BUILD_FORMAT};fmi={edition};builder={builder_version};"
                 f"layer={_export_layer_key(edition)}".encode())
        h.update(GUARD_SOURCE.encode())
        for name, f in [(f"{self.class_name}.py", self.script)] + self.bundled_files(edition):
            h.update(name.encode() + b"\0")
            h.update(f.read_bytes())
        return h.hexdigest()

    def private_name(self, builder_version, edition="2.0"):
        """The FMU's private module name (:func:`cosim.fmubuild.private_names.private_name`)."""
        from .private_names import private_name

        return private_name(self.class_name, self.digest(builder_version, edition))


def _parse(path):
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise BuildError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except OSError as exc:
        raise BuildError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    try:
        return ast.parse(text, filename=str(path))
    except SyntaxError as exc:
        raise BuildError(f"{path}: line {exc.lineno}: {exc.msg}") from None


def _local_module(folder, name):
    """The file or package folder of the module ``name`` in ``folder``, or None."""
    if (folder / f"{name}.py").is_file():
        return folder / f"{name}.py"
    if (folder / name / "__init__.py").is_file():
        return folder / name
    return None


def _imports(tree):
    """``(line, top-level module, full module)`` of each absolute import in ``tree``."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name.partition(".")[0], alias.name
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            yield node.lineno, node.module.partition(".")[0], node.module


def _refuse_import(path, line, module, folder):
    return BuildError(f"{path}: line {line}: imports '{module}', which the FMU cannot carry: a user's "
                      f"slave may import only the standard library, numpy, scipy, pythonfmu, "
                      f"{KIT_MODULE} and modules of its own folder {folder}")


def _check_import(path, line, top, module, folder):
    """Classify one import: 'kit', 'allowed', or the local module's path; else raise."""
    if top == "controllers_fmu":
        if module == KIT_MODULE or module.startswith(KIT_MODULE + "."):
            return "kit"
        raise _refuse_import(path, line, module, folder)
    local = _local_module(folder, top)
    if local is not None and top not in sys.builtin_module_names:
        return local
    if top in sys.stdlib_module_names or top in ALLOWED_THIRD_PARTY:
        return "allowed"
    raise _refuse_import(path, line, module, folder)


def _module_files(top, local):
    """``(name, file)`` of a local module ``top`` found at ``local`` (a file or package)."""
    if local.is_file():
        return [(f"{top}/__init__.py", local)]
    return [(f"{top}/{f.relative_to(local).as_posix()}", f) for f in sorted(local.rglob("*.py"))
            if "__pycache__" not in f.parts]


def _scan(script):
    """The local modules the file needs (recursively) and whether the kit is imported."""
    folder = script.parent
    pending, seen, local, uses_kit = [script], set(), {}, False
    while pending:
        path = pending.pop()
        if path in seen:
            continue
        seen.add(path)
        for line, top, module in _imports(_parse(path)):
            kind = _check_import(path, line, top, module, folder)
            if kind == "kit":
                uses_kit = True
            elif isinstance(kind, Path) and top not in local and kind != script:
                local[top] = _module_files(top, kind)
                pending += [f for _, f in local[top]]
            elif isinstance(kind, Path) and kind == script:
                raise BuildError(f"{path}: line {line}: imports '{top}', the slave file itself")
    files = tuple(item for top in sorted(local) for item in local[top])
    return files, uses_kit


def _literal_units(node, path):
    try:
        units = ast.literal_eval(node.value)
    except ValueError:
        units = None
    if not isinstance(units, dict) or not all(isinstance(k, str) and isinstance(v, str) and v.strip()
                                              for k, v in units.items()):
        raise BuildError(f"{path}: line {node.lineno}: {UNITS_NAME} must be a literal dict of variable "
                         "name -> unit string, e.g. {\"T\": \"K\"}")
    return {k: v.strip() for k, v in units.items()}


def _declared_units(tree, class_name, path):
    """``UNITS`` of the module and of the slave class (the class's entries win)."""
    units = {}
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == class_name)
    for body in (tree.body, cls.body):
        for node in body:
            if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == UNITS_NAME for t in node.targets):
                units.update(_literal_units(node, path))
    return units


def read_user_slave(path):
    """The :class:`UserSlave` of a file, checked (class, imports, ``UNITS``).

    Raises
    ------
    BuildError
        The file is missing, unreadable or not Python; it holds no slave class or more than
        one; it imports a module an FMU cannot carry; ``UNITS`` is not a literal mapping.
    """
    from .build import _slave_class_name

    script = Path(path).absolute()
    if not script.is_file():
        raise BuildError(f"{path}: no such file" if not os.path.lexists(script) else f"{path}: not a regular file")
    if script.suffix != ".py":
        raise BuildError(f"{path}: expected a Python file ending in .py")
    tree = _parse(script)
    class_name = _slave_class_name(script)
    local, uses_kit = _scan(script)
    return UserSlave(class_name, script, local, uses_kit, _declared_units(tree, class_name, script))


def slave_files(paths):
    """The slave files named by ``paths``: files as given, and each folder's ``*.py`` files
    that define a class derived from ``Fmi2Slave`` or ``ModelSlave`` (other files of the
    folder are its helper modules)."""
    from .build import SLAVE_BASES

    out = []
    for p in map(Path, paths):
        if not p.is_dir():
            out.append(p)
            continue
        found = [f for f in sorted(p.glob("*.py")) if any(
            isinstance(n, ast.ClassDef) and any(getattr(b, "id", getattr(b, "attr", None)) in SLAVE_BASES
                                                for b in n.bases) for n in _parse(f).body)]
        if not found:
            raise BuildError(f"{p}: no .py file in this folder defines a class derived from Fmi2Slave or ModelSlave")
        out += found
    return out


def _editions(fmi3):
    return ("2.0", "3.0") if fmi3 else ("2.0",)


def _target(slave, out, edition):
    from .build import FMI3_FOLDER

    folder = Path(out) if out is not None else slave.script.parent
    return (folder if edition == "2.0" else folder / FMI3_FOLDER) / f"{slave.class_name}.fmu"


def _built_by_us(target, slave):
    """Whether ``target`` is recognisably an FMU this build wrote of ``slave``: a readable
    FMU of the slave's model name whose script has the slave's private name and which
    carries the export layer's marker (in either edition)."""
    import xml.etree.ElementTree as ET
    import zipfile

    from .build import _ZIP_ERRORS
    from .export_layer import MARKER
    from .private_names import PREFIX

    try:
        with zipfile.ZipFile(target) as z:
            md = ET.fromstring(z.read("modelDescription.xml"))
            module = z.read("resources/slavemodule.txt").decode("utf-8").strip()
            z.getinfo(MARKER)
    except (*_ZIP_ERRORS, UnicodeDecodeError):
        return False
    return md.get("modelName") == slave.class_name and module.startswith(f"{PREFIX}{slave.class_name}_")


def _check_target(slave, target, force):
    """Refuse a target the build may not replace: a folder, or (without ``force``) a
    symbolic link or a file it did not write (:func:`_built_by_us`)."""
    for parent in [target.parent, *target.parent.parents]:
        if os.path.lexists(parent) and not parent.is_dir():
            raise BuildError(f"{target}: {parent} exists and is not a folder")
    if not os.path.lexists(target):
        return
    if target.is_dir() and not target.is_symlink():
        raise BuildError(f"{target}: is a folder, not an FMU file; the build does not replace folders: "
                         "move it away")
    if force:
        return
    if target.is_symlink() or not target.is_file():
        raise BuildError(f"{target}: is {'a symbolic link' if target.is_symlink() else 'not a regular file'}, "
                         "which the build did not make; not replacing it: move it away or build with --force")
    if not _built_by_us(target, slave):
        raise BuildError(f"{target}: exists but was not built by cosim build from {slave.script.name}; not "
                         "overwriting it: move it away or build with --force")


def _unitless_reals(fmu):
    """The names of the FMU's Real (Float64) variables that have no unit, in order."""
    import xml.etree.ElementTree as ET
    import zipfile

    with zipfile.ZipFile(fmu) as z:
        md = ET.fromstring(z.read("modelDescription.xml"))
    if md.get("fmiVersion") == "2.0":
        return [sv.get("name") for sv in md.iter("ScalarVariable")
                if next(iter(sv)).tag == "Real" and not next(iter(sv)).get("unit")]
    return [v.get("name") for v in md.find("ModelVariables") if v.tag == "Float64" and not v.get("unit")]


def _build_temp(slave, target, edition):
    """Build ``slave`` into a new temporary file beside ``target``; return its path."""
    from .build import _build_to

    fd, tmp = tempfile.mkstemp(prefix=f".{slave.class_name}.", suffix=".fmu.tmp", dir=target.parent)
    os.close(fd)
    try:
        _build_to(slave, Path(tmp), edition)
    except BaseException:
        os.unlink(tmp)
        raise
    return Path(tmp)


def build_user_files(paths, *, out=None, fmi3=False, force=False, log=None):
    """Build users' slave files into FMUs (``cosim build FILE.py|FOLDER ...``).

    Parameters
    ----------
    paths : sequence of str or Path
        Slave files, or folders (see :func:`slave_files`).
    out : str or Path, optional
        The folder to write ``<Class>.fmu`` into (default: each file's own folder).
    fmi3 : bool
        Also build the FMI 3.0 edition into ``<folder>/fmi3/<Class>.fmu``.
    force : bool
        Replace a ``<Class>.fmu`` that this build did not write.
    log : callable, optional
        Called with a line when the export layer cannot be compiled (the FMUs then get
        pythonfmu's stock binary), and with a note naming a file's Real variables that
        have no unit; a bad file gives no line but the error.

    Returns
    -------
    list of Path
        The FMUs written, FMI 2.0 first for each file.

    Raises
    ------
    BuildError
        A bad file (one line naming it, and the line for a bad import), two files of one
        class name for one target, or a target that may not be replaced; all are found
        before anything is written.
    """
    from .build import _io_error
    from .export_layer import compiled_layer

    log = log or (lambda message: None)
    slaves = [read_user_slave(p) for p in slave_files(paths)]
    plan = [(s, e, _target(s, out, e)) for s in slaves for e in _editions(fmi3)]
    targets = [t.absolute() for _, _, t in plan]
    for (slave, _, target), absolute in zip(plan, targets):
        if targets.count(absolute) > 1:
            raise BuildError(f"{slave.script}: two files define the class {slave.class_name} for {target}")
        _check_target(slave, target, force)
    for edition in _editions(fmi3):  # says so only when the layer cannot be compiled
        compiled_layer(log, fmi=edition)
    temps = []
    try:
        for slave, edition, target in plan:
            target.parent.mkdir(parents=True, exist_ok=True)
            temps.append(_build_temp(slave, target, edition))
            unitless = _unitless_reals(temps[-1])
            if unitless and edition == "2.0":
                log(f"note: {slave.script.name}: Real variables without a unit: {', '.join(unitless)} "
                    f"(declare them in {UNITS_NAME} if they have one)")
        for tmp, (_, _, target) in zip(temps, plan):
            os.replace(tmp, target)
    except OSError as exc:
        raise _io_error("cannot write", target, exc) from exc
    finally:
        for tmp in temps:
            if tmp.exists():
                tmp.unlink()
    return [t for _, _, t in plan]


def cached_fmu(path, fmu_dir, *, edition="2.0", log=None):
    """The FMU of a user's slave file, built into the cache of ``fmu_dir`` when missing.

    The FMU is ``<fmu_dir>/user/<digest[:16]>/<Class>.fmu`` (see the module docstring),
    written through a temporary file in that folder and ``os.replace``, so concurrent runs
    and an interrupt never leave a partial FMU under the final name.

    Raises
    ------
    BuildError
        As :func:`read_user_slave`, or the build of the file failed.
    """
    from .build import _builder_version, _io_error, fmu_problem

    slave = read_user_slave(path)
    digest = slave.digest(_builder_version(edition), edition)
    target = Path(fmu_dir) / CACHE_FOLDER / digest[:CACHE_DIGEST_CHARS] / f"{slave.class_name}.fmu"
    if target.is_file() and fmu_problem(target) is None:
        return target
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = _build_temp(slave, target, edition)
        try:
            os.replace(tmp, target)
        finally:
            if tmp.exists():
                tmp.unlink()
    except OSError as exc:
        raise _io_error("cannot write", target, exc) from exc
    if log is not None:
        log(f"built {path} into {target}")
    return target
