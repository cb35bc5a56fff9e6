"""Build the slaves of ``controllers_fmu`` and ``plants_fmu`` into FMUs.

Each slave script (one class derived from ``Fmi2Slave`` or the slave kit's ``ModelSlave``
per file in ``<package>/slaves/``) is built with pythonfmu into
``build/fmus/<ClassName>.fmu``. The pure package the slave imports (``controllers_fmu`` or
``plants_fmu`` without its ``slaves`` folder) and the slave kit
(``controllers_fmu/slavekit/``) are copied into the FMU's ``resources/`` so that the FMU
needs only Python with numpy/scipy from its host. Everything there has a name private to
the FMU and its content (:mod:`cosim.fmubuild.private_names`): the script is the module
``_adrc_<ClassName>_<digest[:8]>`` and each bundled package, pythonfmu's own included,
``<that name>_<package>``, with the imports of the bundled copies renamed; any number of
our FMUs, of any versions, run side by side in one process, and none shadows the project.

After pythonfmu has written the archive, two things are added to it:

* units: a variable description that ends in ``[unit]`` gets ``unit="unit"`` and the
  unit is declared in ``<UnitDefinitions>`` (pythonfmu's ``Real`` has no unit field);
* ``documentation/index.html``: the slave module's docstring and a table of every
  variable with causality, unit, start value and description;
* the exception guard of :mod:`cosim.fmubuild.fmu_guard`, appended to the slave script inside the
  FMU and applied to its class (no Python exception may reach pythonfmu's C++ layer);
* ``binaries/linux64/<id>.so``: adrc-cosim's own FMI 2.0 export layer compiled by
  :mod:`cosim.fmubuild.export_layer` in place of pythonfmu's stock binary (kept, and the build says
  so, without a C compiler), and ``resources/cosim_export_layer.txt`` naming the binary.
  The manifest records it per FMU (``export_layer``, ``export_layer_key``); a change of the
  layer's sources or of the compiler's availability rebuilds the FMUs.

**FMI 3.0 editions** (``build_all(..., editions=("2.0", "3.0"))``, as ``cosim build`` does):
the same slave declarations built with pythonfmu3 into ``<folder>/fmi3/<ClassName>.fmu``.
The bundled kit's ``from .model_slave import ModelSlave`` becomes ``from
.fmi3.model_slave import ModelSlave`` (the kit's FMI 3.0 base on ``Fmi3Slave``), the kit's
stand-in ``slavekit/fmi3/fmi2_names`` is bundled as the private ``pythonfmu`` (the names a
slave script imports from it, as pythonfmu3's), pythonfmu3's own package gets its private
name like pythonfmu's, and the script gets the line ``class <Name>(<Name>,
pythonfmu3.Fmi3Slave)`` by which pythonfmu3 finds the class. Their Linux binary
``binaries/x86_64-linux/<id>.so`` is adrc-cosim's FMI 3.0 export layer
(``cosim/fmubuild/fmi3_export/fmi3_python.c``, :mod:`cosim.fmubuild.export_layer`; pythonfmu3's other binaries
are kept), with the marker ``resources/cosim_export_layer.txt`` in the FMI 2.0 marker's form;
without a C compiler pythonfmu3's stock binary, and the build output, the marker and hence
run.json say so. No guard is appended (the layer turns a Python exception into fmi3Error).
Units as in FMI 2.0. ``fmi3/manifest.json`` records them the same way, with the layer's key
(``export_layer_key``: a change of the FMI 3.0 layer rebuilds them).

``manifest.json`` in the FMU folder records, per FMU, a hash over the slave, the bundled
package, the pythonfmu version and this module's format number (``digest``), and the
``sha256`` and ``size`` of the ``.fmu`` file written. An FMU is rebuilt when its file is
missing, its sources changed, its size or hash differs from the record, or it is not a
readable zip with a ``modelDescription.xml``. The file is hashed on every check: 12 FMUs of
~800 kB take ~7 ms (warm cache), against ~20 ms for the source digests themselves.

What the build writes, and in what order (so that an interrupt or a full disk at any point
leaves a consistent folder):

1. ``<Class>.fmu.tmp``, the new archive, checked to be a readable FMU;
2. ``manifest.json`` with the new record (through ``manifest.json.tmp`` and ``os.replace``);
3. ``os.replace`` of ``<Class>.fmu.tmp`` onto ``<Class>.fmu``.

Stopped between 2 and 3, the old file no longer matches its record and is rebuilt next
time. A temporary file is removed when a step fails. Nothing else in the folder is ever
written or deleted, and a ``<Class>.fmu`` the build did not write (not in the manifest and
not recognisably built by it) is not overwritten without ``force``. Neither is a
``manifest.json`` that is not recognisably the build's own (current format: an object with
an integer ``manifest_format``; older format 1: an object of class name -> 64-hex digest):
other JSON, an empty file or not JSON at all is refused before anything is built, with one
line naming the file (:class:`~cosim.errors.BuildError`). One build at a time
works on a folder (``flock`` on the folder where the file system has it).
"""
from __future__ import annotations

import ast
import hashlib
import html
import importlib.util
import json
import os
import re
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
import zlib
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from ..errors import BuildError, BuildIOError, BuildInterrupted, CosimError
from .private_names import PREFIX, is_private, package_mapping, private_name, rewrite_imports

#: bump when the post-processing of the archive changes
BUILD_FORMAT = 7

#: bump when the FMI 3.0 edition's build (staging, options, post-processing) changes
FMI3_BUILD_FORMAT = 3

#: bump when the layout of ``manifest.json`` changes (format 1: class -> digest string)
MANIFEST_FORMAT = 2

#: the build's record of what it wrote, in the FMU folder
MANIFEST_NAME = "manifest.json"

#: packages holding slaves; the pure part of each is bundled into its FMUs
SLAVE_PACKAGES = ("controllers_fmu", "plants_fmu")

#: the package whose ``slavekit/`` (the slaves' shared base) every FMU bundles
KIT_PACKAGE = "controllers_fmu"

#: the folder of the slave kit inside :data:`KIT_PACKAGE`
KIT_FOLDER = "slavekit"

#: base classes a slave class may name: pythonfmu's, or the slave kit's
SLAVE_BASES = ("Fmi2Slave", "ModelSlave")

#: pythonfmu's own package, which its builder copies into every FMU
PYTHONFMU = "pythonfmu"

#: pythonfmu3's own package, which its builder copies into every FMI 3.0 FMU
PYTHONFMU3 = "pythonfmu3"

#: the folder of the FMI 3.0 editions inside the FMU folder (its own manifest, same format)
FMI3_FOLDER = "fmi3"

#: the slave kit's FMI 3.0 base (``slavekit/fmi3/``), left out of the FMI 2.0 edition
KIT_FMI3 = "fmi3"

#: inside :data:`KIT_FMI3`: the stand-in bundled as the FMI 3.0 edition's ``pythonfmu``
KIT_FMI2_NAMES = "fmi2_names"

#: the bundled kit's base import, and what the FMI 3.0 edition makes of it
KIT_BASE_IMPORT = ("from .model_slave import ModelSlave", "from .fmi3.model_slave import ModelSlave")

#: FMU_OPTIONS of the slaves (pythonfmu's FMI 2.0 spelling) -> pythonfmu3's option names
FMI3_OPTIONS = {"canGetAndSetFMUstate": "canGetAndSetFMUState", "canSerializeFMUstate": "canSerializeFMUState"}

_UNIT_RE = re.compile(r"\[([^\[\]]+)\]\s*$")

#: what reading a damaged or foreign archive can raise
_ZIP_ERRORS = (zipfile.BadZipFile, OSError, EOFError, ValueError, RuntimeError, NotImplementedError,
               zlib.error, KeyError, ET.ParseError)


def _package_files(package_dir, skip=()):
    """(path relative to the package, file) of its ``.py`` files outside ``slaves/``, sorted.

    ``skip``: more folders (tuples of path parts relative to the package) to leave out."""
    out = []
    for f in sorted(package_dir.rglob("*.py")):
        rel = f.relative_to(package_dir)
        if rel.parts[0] != "slaves" and "__pycache__" not in rel.parts \
                and not any(rel.parts[:len(s)] == s for s in skip):
            out.append((rel, f))
    return out


def _kit_files(edition):
    """(name under the shared names, file) of the slave kit in ``edition`` ("2.0" or "3.0").

    The FMI 2.0 edition leaves out the kit's FMI 3.0 base; the FMI 3.0 edition has it instead
    of the FMI 2.0 base (``model_slave.py``), with its stand-in for pythonfmu's names as the
    package ``pythonfmu``."""
    kit = _package_dir(KIT_PACKAGE) / KIT_FOLDER
    names = kit / KIT_FMI3 / KIT_FMI2_NAMES
    skip = ((KIT_FMI3,),) if edition == "2.0" else ((KIT_FMI3, KIT_FMI2_NAMES), ("model_slave.py",))
    out = [(f"{KIT_PACKAGE}/{KIT_FOLDER}/{rel.as_posix()}", f) for rel, f in _package_files(kit, skip)]
    if edition == "3.0":
        out += [(f"{PYTHONFMU}/{rel.as_posix()}", f) for rel, f in _package_files(names)]
    return out


@dataclass(frozen=True)
class SlaveSource:
    """A slave script and the pure package bundled with it (plus the slave kit)."""

    class_name: str
    script: Path
    package_dir: Path

    def bundled_files(self, edition="2.0"):
        """(``package/relative/path.py`` under the shared name, file) of every bundled file.

        The slave's package without ``slaves/`` (and without the kit's FMI 3.0 base in the
        FMI 2.0 edition); a slave of another package also gets the slave kit, as
        ``controllers_fmu/__init__.py`` and ``controllers_fmu/slavekit/``. The FMI 3.0
        edition (``edition="3.0"``) also gets the kit's stand-in for pythonfmu's names as
        ``pythonfmu/`` (:func:`_kit_files`).
        """
        pkg = self.package_dir.name
        kit_prefix = f"{KIT_PACKAGE}/{KIT_FOLDER}/"
        out = [(f"{pkg}/{rel.as_posix()}", f) for rel, f in _package_files(self.package_dir)
               if not f"{pkg}/{rel.as_posix()}".startswith(kit_prefix)]
        if pkg != KIT_PACKAGE:
            out.append((f"{KIT_PACKAGE}/__init__.py", _package_dir(KIT_PACKAGE) / "__init__.py"))
        return out + _kit_files(edition)

    def packages(self, edition="2.0"):
        """The top-level names of the bundled packages, sorted."""
        return sorted({name.partition("/")[0] for name, _ in self.bundled_files(edition)})

    def source_files(self, edition="2.0"):
        """Every file whose content goes into the FMU, in a fixed order."""
        return [self.script] + [f for _, f in self.bundled_files(edition)]

    def digest(self, pythonfmu_version, edition="2.0"):
        """sha256 over the build format, the builder's version, the guard (FMI 2.0) and every
        bundled file; ``pythonfmu_version`` is pythonfmu3's for ``edition="3.0"``."""
        h = hashlib.sha256()
        from .fmu_guard import GUARD_SOURCE

        if edition == "2.0":
            h.update(f"format={BUILD_FORMAT};pythonfmu={pythonfmu_version}".encode())
            h.update(GUARD_SOURCE.encode())
        else:
            h.update(f"format={BUILD_FORMAT}.{FMI3_BUILD_FORMAT};fmi={edition};pythonfmu3={pythonfmu_version}".encode())
        for name, f in [(f"{self.package_dir.name}/slaves/{self.script.name}", self.script)] \
                + self.bundled_files(edition):
            h.update(name.encode())
            h.update(f.read_bytes())
        return h.hexdigest()

    def private_name(self, pythonfmu_version, edition="2.0"):
        """The FMU's private module name (:func:`cosim.fmubuild.private_names.private_name`)."""
        return private_name(self.class_name, self.digest(pythonfmu_version, edition))


def _package_dir(name):
    spec = importlib.util.find_spec(name)
    if spec is None or not spec.submodule_search_locations:
        raise BuildError(f"package '{name}' not found: install the project (pip install -e .)")
    return Path(list(spec.submodule_search_locations)[0])


def _parse(script):
    try:
        return ast.parse(script.read_text(), filename=str(script))
    except SyntaxError as exc:
        raise BuildError(f"{script}: line {exc.lineno}: {exc.msg}") from None


def _slave_class_name(script):
    tree = _parse(script)
    names = [
        node.name
        for node in tree.body
        if isinstance(node, ast.ClassDef)
        and any(getattr(b, "id", getattr(b, "attr", None)) in SLAVE_BASES for b in node.bases)
    ]
    if len(names) != 1:
        raise BuildError(f"{script}: expected exactly one class derived from Fmi2Slave or ModelSlave, "
                         f"found {names}")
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
    from ..locations import default_fmu_dir as _default

    return _default()


def _pythonfmu_version():
    from pythonfmu import __version__

    return __version__


def _builder_version(edition):
    """The version of the builder of ``edition``: pythonfmu's (2.0) or pythonfmu3's (3.0)."""
    if edition == "2.0":
        return _pythonfmu_version()
    from pythonfmu3 import __version__

    return __version__


def fmu_folder(fmu_dir=None, *, create=False):
    """The FMU folder as a :class:`~pathlib.Path`, checked (and made, with ``create``).

    Parameters
    ----------
    fmu_dir : str or Path, optional
        The folder (default :func:`default_fmu_dir`).
    create : bool
        Make the folder and its parents if missing.

    Raises
    ------
    BuildError
        The path contains a NUL byte, exists and is not a folder, or has a parent that is
        not a folder (a bad argument: exit code 2).
    BuildIOError
        The file system refused to make or inspect the folder (exit code 1).
    """
    folder = Path(fmu_dir or default_fmu_dir())
    if "\0" in str(folder):
        raise BuildError(f"FMU folder {str(folder)!r}: the path contains a NUL byte")
    try:
        if os.path.lexists(folder) and not folder.is_dir():
            raise BuildError(f"FMU folder {folder}: exists and is not a folder")
        if create:
            folder.mkdir(parents=True, exist_ok=True)
    except (NotADirectoryError, FileExistsError):
        raise BuildError(f"FMU folder {folder}: a part of the path is not a folder") from None
    except OSError as exc:
        raise _io_error("cannot make the FMU folder", folder, exc) from exc
    return folder


def _io_error(action, path, exc):
    """A one-line :class:`BuildIOError` for ``exc`` met while doing ``action`` on ``path``."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    other = f" ({exc.filename})" if exc.filename and str(exc.filename) != str(path) else ""
    return BuildIOError(f"{action} {path}: {reason}{other}")


#: a digest of the old manifest format (format 1: class name -> sha256 hex digest)
_DIGEST_RE = re.compile(r"[0-9a-f]{64}")


def _read_manifest(fmu_dir, *, force=False):
    """The manifest's records, and a note when it could not be used as it is.

    The build writes ``manifest.json`` only over a manifest it recognises as its own: the
    current format (an object with an integer ``manifest_format``) or the older one (a
    non-empty object of class name -> 64-hex digest string). Anything else (other JSON, an
    empty file, not JSON, a symbolic link, not a regular file) is not provably the
    build's and is refused, unless ``force`` (a folder is refused even then).

    Returns
    -------
    entries : dict
        Class name -> record (``digest``, ``sha256``, ``size``). A class listed with an
        empty or malformed record (e.g. from the old format, class -> digest) is still
        the build's own FMU, but stale.
    note : str or None
        Why the manifest was ignored or is stale as a whole (``None`` if fine or absent).

    Raises
    ------
    BuildError
        The manifest is not one the build wrote (and not ``force``), or is a folder.
    BuildIOError
        The manifest exists and cannot be read (and not ``force``).
    """
    path = Path(fmu_dir) / MANIFEST_NAME
    if not os.path.lexists(path):
        return {}, None
    if path.is_dir() and not path.is_symlink():
        raise BuildError(f"{path}: is a folder, not the build's manifest; the build does not "
                         "replace folders: move it away")
    if path.is_symlink() or not path.is_file():
        kind = "a symbolic link" if path.is_symlink() else "not a regular file"
        return _foreign_manifest(path, f"it is {kind}, which the build did not make", force)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        if force:
            return {}, f"unreadable ({_one_line(exc)}), replaced (--force)"
        raise BuildIOError(f"cannot read {path}: {_one_line(exc)}; not overwriting it: fix its "
                           "permissions, move it away or build with --force") from exc
    if not raw.strip():
        return _foreign_manifest(path, "it is empty", force)
    try:
        doc = json.loads(raw)
    except (ValueError, RecursionError):
        return _foreign_manifest(path, "it is not valid JSON", force)
    if isinstance(doc, dict) and isinstance(doc.get("manifest_format"), int) \
            and not isinstance(doc["manifest_format"], bool):
        if doc["manifest_format"] != MANIFEST_FORMAT:
            return {}, f"of manifest format {doc['manifest_format']} (this build writes {MANIFEST_FORMAT})"
        if not isinstance(doc.get("fmus"), dict):
            return {}, "damaged (no record list)"
        return {str(k): v if isinstance(v, dict) else {} for k, v in doc["fmus"].items()}, None
    if isinstance(doc, dict) and doc and all(
            isinstance(k, str) and k.isidentifier() and isinstance(v, str) and _DIGEST_RE.fullmatch(v)
            for k, v in doc.items()):
        return {k: {} for k in doc}, "an older format"
    kind = "JSON object" if isinstance(doc, dict) else f"JSON {type(doc).__name__}"
    return _foreign_manifest(path, f"it is a {kind} of another layout", force)


def _foreign_manifest(path, why, force):
    """Refuse to replace a ``manifest.json`` the build did not write (or, with ``force``, note it)."""
    if force:
        return {}, f"not the build's manifest ({why}), replaced (--force)"
    raise BuildError(f"{path}: not a manifest this build wrote ({why}); not overwriting it: "
                     "move it away or build with --force")


def _write_manifest(fmu_dir, entries):
    """Write the manifest atomically: ``manifest.json.tmp``, then ``os.replace``."""
    path = Path(fmu_dir) / MANIFEST_NAME
    tmp = path.with_name(path.name + ".tmp")
    text = json.dumps({"manifest_format": MANIFEST_FORMAT, "fmus": entries}, indent=1, sort_keys=True)
    try:
        tmp.write_text(text + "\n")
        os.replace(tmp, path)
    except BaseException as exc:
        _remove_quietly(tmp)
        if isinstance(exc, OSError):
            raise _io_error("cannot write", path, exc) from exc
        raise


def _remove_quietly(path):
    try:
        os.unlink(path)
    except OSError:
        pass


def _temp_path(target):
    return target.with_name(target.name + ".tmp")


def _sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _file_record(path):
    """The ``sha256`` and ``size`` of a file, as stored in the manifest."""
    return {"sha256": _sha256(path), "size": os.stat(path).st_size}


def fmu_problem(path, *, deep=False):
    """Why ``path`` is not a readable FMU archive, or ``None``.

    Parameters
    ----------
    path : str or Path
        A ``.fmu`` file.
    deep : bool
        Also read every member and check its CRC (~0.7 ms per FMU of 800 kB).

    Returns
    -------
    str or None
        One line, e.g. ``File is not a zip file``; ``None`` for a readable zip that holds a
        ``modelDescription.xml``.
    """
    try:
        with zipfile.ZipFile(path) as z:
            if "modelDescription.xml" not in z.namelist():
                return "no modelDescription.xml in the archive"
            bad = z.testzip() if deep else None
    except _ZIP_ERRORS as exc:
        return _one_line(exc)
    return f"damaged member {bad}" if bad else None


def _one_line(exc):
    text = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
    return " ".join(text.split()) or type(exc).__name__


def _stale_reason(slave, digest, record, target, edition="2.0"):
    """Why ``target`` must be (re)built, or ``None`` when it is up to date."""
    if not target.is_file():
        return "missing" if not os.path.lexists(target) else "not a regular file"
    if not record:
        return "no record of the built file in the manifest"
    if record.get("digest") != digest:
        return "sources changed"
    if record.get("export_layer_key") != _export_layer_key(edition):
        return "the export layer changed"
    try:
        size = os.stat(target).st_size
        if record.get("size") != size:
            return f"size {size} B differs from the {record.get('size')} B built"
        if record.get("sha256") != _sha256(target):
            return "content differs from what was built"
    except OSError as exc:
        return f"unreadable ({_one_line(exc)})"
    problem = fmu_problem(target)
    return f"not a readable FMU ({problem})" if problem else None


def _built_here(target, slave):
    """Whether ``target`` is recognisably this build's FMU of ``slave`` (for a lost manifest).

    True for a readable FMU with the slave's model name whose copy of the slave script ends
    with the guard the build appends to it (under the FMU's private names; an FMU of
    build format 5 or older: under the script's own name).
    """
    from .fmu_guard import guard_source

    guard = guard_source(slave.class_name)
    try:
        with zipfile.ZipFile(target) as z:
            md = ET.fromstring(z.read("modelDescription.xml"))
            module = z.read("resources/slavemodule.txt").decode("utf-8").strip()
            script = z.read(f"resources/{module}.py")
        if module.startswith(PREFIX):
            guard = rewrite_imports(guard, package_mapping(module, [PYTHONFMU]))
    except (*_ZIP_ERRORS, UnicodeDecodeError, CosimError):
        return False
    return md.get("modelName") == slave.class_name and script.endswith(guard.encode())


def _check_overwrite(slave, target, entries, force):
    """Raise :class:`BuildError` unless the build may write ``target``.

    The build writes a ``<Class>.fmu`` that is absent, listed in the manifest, or
    recognisably its own (:func:`_built_here`); any other file only with ``force``. It never
    replaces a folder or a symbolic link without ``force``, nor a folder with it.
    """
    if not os.path.lexists(target):
        return
    if target.is_dir() and not target.is_symlink():
        raise BuildError(f"{target}: is a folder, not an FMU file; the build does not replace "
                         "folders: move it away")
    if force:
        return
    if target.is_symlink() or not target.is_file():
        kind = "a symbolic link" if target.is_symlink() else "not a regular file"
        raise BuildError(f"{target}: is {kind}, which the build did not make; not replacing it: "
                         "move it away or build with --force")
    if slave.class_name in entries or _built_here(target, slave):
        return
    raise BuildError(f"{target}: exists but was not built here (not in {MANIFEST_NAME}); not "
                     "overwriting it: move it away or build with --force")


@contextmanager
def _build_lock(folder, log):
    """Hold an exclusive ``flock`` on the folder while building (no-op where unsupported)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows
        fcntl = None
    fd = None
    if fcntl is not None:
        try:
            fd = os.open(folder, os.O_RDONLY)
        except OSError:
            fd = None
    try:
        if fd is not None:
            _acquire(fcntl, fd, folder, log)
        yield
    finally:
        if fd is not None:
            os.close(fd)


def _acquire(fcntl, fd, folder, log):
    """Lock ``fd``, saying so through ``log`` if another build holds it (Ctrl-C stops the wait)."""
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        log(f"waiting for another build in {folder} to finish")
        fcntl.flock(fd, fcntl.LOCK_EX)
    except OSError:  # pragma: no cover - a file system without flock: build unlocked
        pass


def _remove_leftover_temps(folder, slaves):
    """Remove the build's own temporary files that a killed build left (exact names only)."""
    names = [f"{s.class_name}.fmu.tmp" for s in slaves] + [f"{MANIFEST_NAME}.tmp"]
    for name in names:
        path = folder / name
        if path.is_file() and not path.is_symlink():
            _remove_quietly(path)


def stale_slaves(fmu_dir=None):
    """The slaves whose FMU is missing, stale or damaged (see the module docstring).

    With a ``manifest.json`` the build did not write, nothing is recorded: every slave
    is listed (and :func:`build_all` refuses to build without ``force``).
    """
    folder = fmu_folder(fmu_dir)
    try:
        entries, _ = _read_manifest(folder)
    except CosimError:  # not the build's manifest: no record of anything
        entries = {}
    version = _pythonfmu_version()
    return [
        s
        for s in discover_slaves()
        if _stale_reason(s, s.digest(version), entries.get(s.class_name), folder / f"{s.class_name}.fmu")
    ]


def build_all(fmu_dir=None, *, force=False, log=None, editions=("2.0",), only=None):
    """Build every slave whose FMU is missing, stale or damaged.

    The FMI 2.0 editions go to the folder itself; with ``"3.0"`` in ``editions`` the FMI 3.0
    editions (pythonfmu3, the same slave declarations) go to its subfolder
    :data:`FMI3_FOLDER`, ``<folder>/fmi3/<Class>.fmu``, recorded in that folder's own
    ``manifest.json`` the same way (``digest``, ``sha256``, ``size``, ``export_layer``:
    :func:`fmi3_binary`, and ``export_layer_key``).

    Parameters
    ----------
    fmu_dir : str or Path, optional
        The FMU folder (default :func:`default_fmu_dir`); made if missing.
    force : bool
        Rebuild every FMU, and overwrite a ``<Class>.fmu`` or ``manifest.json`` the build
        did not write.
    log : callable, optional
        Called with one line per FMU built (and why) and per notice.
    only : collection of str, optional
        Build only these classes (the pytest plugin builds what a test uses); the manifest
        keeps the others' records.

    Returns
    -------
    list of (class_name, path, rebuilt)
        Every edition's FMUs (of ``only``), FMI 2.0 first.

    Raises
    ------
    BuildError
        A bad folder argument, a slave that cannot be built, or a ``<Class>.fmu`` or
        ``manifest.json`` that the build did not write (checked before anything is built).
    BuildIOError
        The file system refused a write (disk full, no permission); no partial FMU is left.
    BuildInterrupted
        Ctrl-C; the FMUs finished so far are kept and recorded.
    """
    log = log or (lambda message: None)
    out, built = [], []
    for edition in editions:
        folder = fmu_folder(fmu_dir, create=True)
        folder = folder if edition == "2.0" else fmu_folder(folder / FMI3_FOLDER, create=True)
        try:
            with _build_lock(folder, log):
                out += _build_locked(folder, force, log, built, edition, only)
        except KeyboardInterrupt:
            raise BuildInterrupted(folder, built) from None
    return out


def _build_locked(folder, force, log, built, edition="2.0", only=None):
    """:func:`build_all` once the folder is locked; appends each class built to ``built``."""
    entries, note = _read_manifest(folder, force=force)  # refused before anything is written
    slaves = [s for s in discover_slaves() if only is None or s.class_name in only]
    _remove_leftover_temps(folder, slaves)
    if note:
        log(f"{folder / MANIFEST_NAME} is {note}: its FMUs are rebuilt")
    version = _builder_version(edition)
    plan = []
    for slave in slaves:
        target = folder / f"{slave.class_name}.fmu"
        digest = slave.digest(version, edition)
        reason = "forced" if force else _stale_reason(slave, digest, entries.get(slave.class_name), target, edition)
        plan.append((slave, target, digest, reason))
    for slave, target, _, reason in plan:
        if reason:
            _check_overwrite(slave, target, entries, force)
    out = []
    if any(reason for *_, reason in plan):
        _log_export_layer(log, edition)
    for slave, target, digest, reason in plan:
        if reason:
            log(f"building {target} ({reason})")
            _build_and_record(slave, target, digest, entries, folder, edition)
            built.append(slave.class_name)
        out.append((slave.class_name, target, bool(reason)))
    return out


def _build_and_record(slave, target, digest, entries, folder, edition="2.0"):
    """Build ``slave`` into ``<target>.tmp``, record it in the manifest, then install it."""
    tmp = _temp_path(target)
    try:
        (_build_to if edition == "2.0" else _build_fmi3_to)(slave, tmp)
        layer = _export_layer_record(tmp, edition)
        entries[slave.class_name] = {"digest": digest, **_file_record(tmp), **layer}
        _write_manifest(folder, entries)
        os.replace(tmp, target)
    except BaseException as exc:
        _remove_quietly(tmp)
        if isinstance(exc, OSError):
            raise _io_error("cannot write", target, exc) from exc
        raise


def build_one(slave, target, edition="2.0"):
    """Build one slave into ``target`` (written atomically; no manifest entry), in ``edition``.

    Raises
    ------
    BuildError, BuildIOError
        As :func:`build_all`; no ``<target>.tmp`` is left.
    """
    target = Path(target)
    tmp = _temp_path(target)
    try:
        (_build_to if edition == "2.0" else _build_fmi3_to)(slave, tmp)
        os.replace(tmp, target)
    except BaseException as exc:
        _remove_quietly(tmp)
        if isinstance(exc, OSError):
            raise _io_error("cannot write", target, exc) from exc
        raise
    return target


def _stage(slave, stage, private, edition="2.0"):
    """Copy the slave and its bundle into ``stage`` under the private names, imports renamed.

    The script becomes ``<private>.py`` (pythonfmu names the module in
    ``slavemodule.txt`` after the file), each bundled package ``<private>_<name>/``. The
    shared ``pythonfmu`` stays: pythonfmu's builder instantiates the class and checks it
    against its own ``Fmi2Slave``; :func:`_private_entries` renames it in the archive. The
    FMI 3.0 edition (``edition="3.0"``) keeps ``pythonfmu3`` shared the same way, bundles the
    kit's stand-in as the private ``pythonfmu`` and is staged by :func:`_fmi3_staged`.

    Returns
    -------
    script : Path
    folders : list of Path
        The bundled packages' folders (pythonfmu's ``project_files``).
    """
    packages = slave.packages(edition)
    mapping = package_mapping(private, packages)
    final = package_mapping(private, packages + [PYTHONFMU if edition == "2.0" else PYTHONFMU3])
    files = [(slave.script, stage / f"{private}.py")]
    for name, f in slave.bundled_files(edition):
        top, _, rest = name.partition("/")
        files.append((f, stage / mapping[top] / rest))
    for src, dst in files:
        try:
            text = src.read_text(encoding="utf-8")
        except UnicodeDecodeError as exc:
            raise BuildError(f"{src}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
        rewrite_imports(text, final, str(src))  # refused here, naming the source, not in the archive
        if edition != "2.0":
            text = _fmi3_staged(text, src, slave)
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.write_text(rewrite_imports(text, mapping, str(src)), encoding="utf-8")
    return files[0][1], [stage / mapping[top] for top in packages]


def _fmi3_staged(text, src, slave):
    """A source of the FMI 3.0 edition: the kit's ``__init__`` with its base import rewritten
    (:data:`KIT_BASE_IMPORT`), the slave script with the line by which pythonfmu3 (its
    builder and its binary) finds the class, ``class <Name>(<Name>, pythonfmu3.Fmi3Slave)``
    (the class itself, unchanged: its kit base already is an ``Fmi3Slave``)."""
    kit_init = _package_dir(KIT_PACKAGE) / KIT_FOLDER / "__init__.py"
    if src == kit_init:
        old, new = KIT_BASE_IMPORT
        if text.count(old) != 1:
            raise BuildError(f"{src}: expected the line '{old}' once, for the FMI 3.0 edition's base")
        return text.replace(old, new)
    if src == slave.script:
        name = slave.class_name
        return text + (f"\n\n# --- appended by adrc-cosim's build: the FMI 3.0 edition of {name} "
                       "(pythonfmu3 finds the class by this line)\n"
                       f"import {PYTHONFMU3}\n\n\nclass {name}({name}, {PYTHONFMU3}.Fmi3Slave):\n"
                       f"    __doc__ = {name}.__doc__\n")
    return text


def _build_to(slave, dest, edition="2.0"):
    """Build ``slave`` with pythonfmu (pythonfmu3 for ``edition="3.0"``) and write the
    post-processed FMU to ``dest``."""
    if edition == "2.0":
        from pythonfmu.builder import FmuBuilder
    else:
        from pythonfmu3.builder import FmuBuilder

    private = slave.private_name(_builder_version(edition), edition)
    with tempfile.TemporaryDirectory(prefix="cosim_build_") as tmp:
        tmp = Path(tmp)
        script, folders = _stage(slave, tmp / "stage", private, edition)
        options = _build_options(slave.script)
        if edition != "2.0":  # pythonfmu3 writes canHandleVariable... false unless told (pythonfmu: true)
            options = {"canHandleVariableCommunicationStepSize": True,
                       **{FMI3_OPTIONS.get(k, k): v for k, v in options.items()}}
        path_before = list(sys.path)
        # an FMU of this very build may be loaded in this process: its modules have the
        # private names too; put aside while pythonfmu imports the staged copies
        loaded = {name: sys.modules.pop(name) for name in list(sys.modules) if is_private(name, private)}
        try:
            built = FmuBuilder.build_FMU(script, dest=tmp / "out", project_files=folders, **options)
        except OSError as exc:
            raise _io_error(f"{slave.script}: pythonfmu build failed in", tmp, exc) from exc
        except Exception as exc:  # pythonfmu raises bare exceptions
            raise BuildError(f"{slave.script}: pythonfmu build failed: {exc}") from exc
        finally:
            # pythonfmu imports the staged script and its bundle by their (private) names
            # and puts the staging folder on sys.path; left there, an FMU of this build
            # instantiated later in this process would use the staged modules (deleted
            # with the folder) instead of its own copy, without the guard
            for name in [n for n in sys.modules if is_private(n, private)]:
                del sys.modules[name]
            sys.modules.update(loaded)
            sys.path[:] = path_before
        post = _postprocess if edition == "2.0" else _postprocess_fmi3
        post(Path(built), dest, _module_docstring(slave.script), slave)
    problem = fmu_problem(dest, deep=True)
    if problem:
        raise BuildError(f"{slave.script}: the FMU built is not readable: {problem}")


def _build_fmi3_to(slave, dest):
    """:func:`_build_to` of the FMI 3.0 edition."""
    _build_to(slave, dest, "3.0")


def _build_options(script):
    """pythonfmu model options a slave asks for with a module-level ``FMU_OPTIONS`` dict."""
    for node in _parse(script).body:
        if isinstance(node, ast.Assign) and any(
            getattr(t, "id", None) == "FMU_OPTIONS" for t in node.targets
        ):
            try:
                options = ast.literal_eval(node.value)
            except ValueError:
                options = None
            if not isinstance(options, dict):
                raise BuildError(f"{script}: line {node.lineno}: FMU_OPTIONS must be a literal dict")
            return options
    return {}


def _module_docstring(script):
    return ast.get_docstring(_parse(script)) or ""


def _unit_of(description):
    m = _UNIT_RE.search(description or "")
    return m.group(1).strip() if m else None


def _checked_units(slave, types, real):
    """A user's slave's declared ``UNITS`` (:mod:`cosim.fmubuild.user_build`; our slaves declare none),
    checked against the variables built: each name a variable of type ``real`` (``Real``,
    FMI 3.0 ``Float64``) whose description does not end in another ``[unit]``.

    ``types`` maps each variable name to its type's tag."""
    declared = getattr(slave, "units", None) or {}
    for name, unit in declared.items():
        if types.get(name) != real:
            what = f"a {types[name]} variable" if name in types else "not a variable"
            reals = ", ".join(n for n, t in types.items() if t == real) or "none"
            raise BuildError(f"{slave.script}: UNITS names '{name}', which is {what} of {slave.class_name} "
                             f"(its Real variables: {reals})")
        try:
            from ..units import parse

            parse(unit)
        except ValueError as exc:
            raise BuildError(f"{slave.script}: UNITS gives '{name}' the unit {unit!r}: {exc}") from None
    return declared


def _declare_no_feedthrough(md):
    """``dependencies=""`` on every output: a slave's outputs are set in its ``do_step``
    (and ``exit_initialization_mode``), never computed from its inputs when read, so none
    depends directly on an input. Without the attribute FMI 2.0 says an output depends on
    every input, and the master could not order the initialisation of a feedback loop."""
    for outputs in md.iter("Outputs"):
        for unknown in outputs.iter("Unknown"):
            if unknown.get("dependencies") is None:
                unknown.set("dependencies", "")


def _postprocess(src, dest, doc, slave):
    with zipfile.ZipFile(src) as zin:
        md = ET.fromstring(zin.read("modelDescription.xml"))
        entries = [(i, zin.read(i.filename)) for i in zin.infolist() if i.filename != "modelDescription.xml"]
    _declare_no_feedthrough(md)
    repair = getattr(slave, "repair_model_description", None)  # a user's file: cosim.fmubuild.user_build
    if repair is not None:
        repair(md)
    units = []
    rows = []
    declared = _checked_units(slave, {sv.get("name"): next(iter(sv)).tag for sv in md.iter("ScalarVariable")}, "Real")
    for sv in md.iter("ScalarVariable"):
        unit = declared.get(sv.get("name")) or _unit_of(sv.get("description"))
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
        children = list(md)
        pos = next(i for i, c in enumerate(children) if c.tag == "CoSimulation") + 1
        md.insert(pos, _unit_definitions(units))
    ET.indent(md, space="  ")
    xml = b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(md, encoding="utf-8")
    entries = _private_entries(entries, slave)
    entries = _with_export_layer(entries, md)
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        zout.writestr("modelDescription.xml", xml)
        for info, data in entries:
            zout.writestr(info, data)
        zout.writestr("documentation/index.html", _doc_html(md.get("modelName"), _standalone_doc(doc, entries), rows))


def _postprocess_fmi3(src, dest, doc, slave):
    """The FMI 3.0 edition's archive: no feedthrough, units, private names, documentation.

    pythonfmu3 writes each Float64's ``unit`` (the kit's registration takes it from the
    description); the units are declared in ``<UnitDefinitions>`` with the base units of
    :data:`_BASE_UNITS`, as in the FMI 2.0 edition. Every output gets ``dependencies=""``
    (see :func:`_declare_no_feedthrough`). ``binaries/x86_64-linux/<id>.so`` becomes
    adrc-cosim's FMI 3.0 export layer and ``resources/cosim_export_layer.txt`` names the
    binary, with the instantiation token and FMU-state capabilities the layer reads
    (:func:`cosim.fmubuild.export_layer.with_layer`; without a compiler the stock binary stays and the
    marker says so: :func:`fmi3_binary`, run.json's ``export_layer`` of the component).
    """
    with zipfile.ZipFile(src) as zin:
        md = ET.fromstring(zin.read("modelDescription.xml"))
        entries = [(i, zin.read(i.filename)) for i in zin.infolist() if i.filename != "modelDescription.xml"]
    for structure in md.iter("ModelStructure"):
        for output in structure.iter("Output"):
            output.set("dependencies", "")
    units, rows = [], []
    declared = _checked_units(slave, {var.get("name"): var.tag for var in md.find("ModelVariables")}, "Float64")
    for var in md.find("ModelVariables"):
        if var.get("name") in declared:
            var.set("unit", declared[var.get("name")])
        unit = var.get("unit")
        if unit and unit not in units:
            units.append(unit)
        rows.append((var.get("name"), var.get("causality", "local"), var.tag, unit or "",
                     var.get("start", ""), var.get("description", "")))
    for old in md.findall("UnitDefinitions"):
        md.remove(old)
    if units:
        md.insert(list(md).index(md.find("CoSimulation")) + 1, _unit_definitions(units))
    ET.indent(md, space="  ")
    xml = b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(md, encoding="utf-8")
    entries = _with_export_layer(_private_entries(entries, slave, "3.0"), md)
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        zout.writestr("modelDescription.xml", xml)
        for info, data in entries:
            zout.writestr(info, data)
        zout.writestr("documentation/index.html", _doc_html(md.get("modelName"), _standalone_doc(doc, entries), rows))


def fmi3_binary():
    """What an FMI 3.0 edition's Linux binary is now: adrc-cosim's FMI 3.0 export layer
    (``adrc-cosim <version> (FMI 3.0)``), or without a compiler ``pythonfmu3 <version> stock
    (FMI 3.0)``."""
    from .export_layer import compiled_layer, stock_name

    layer = compiled_layer(fmi="3.0")
    return layer.version if layer is not None else stock_name("3.0")


def _unit_definitions(units):
    """``<UnitDefinitions>`` of ``units``, each with its ``BaseUnit`` (:func:`cosim.units.unit_definitions`)."""
    from ..units import unit_definitions

    return unit_definitions(units, ET)


def _private_entries(entries, slave, edition="2.0"):
    """The archive's members with everything in ``resources/`` under the FMU's private names.

    pythonfmu's bundled ``resources/pythonfmu/`` becomes ``resources/<private>_pythonfmu/``,
    the guard of :mod:`cosim.fmubuild.fmu_guard` is appended to the script ``resources/<private>.py``,
    and the imports of every bundled ``.py`` (the script with its guard included) are
    renamed (:func:`cosim.fmubuild.private_names.rewrite_imports`). Raises :class:`BuildError` if
    anything in ``resources/`` is left under another top-level name. The FMI 3.0 edition
    (``edition="3.0"``): pythonfmu3's ``resources/pythonfmu3/`` the same way, no guard.
    """
    from .fmu_guard import guard_source

    data_of = {info.filename: data for info, data in entries}
    private = data_of.get("resources/slavemodule.txt", b"").decode("utf-8", "replace").strip()
    script = f"resources/{private}.py"
    if not private.startswith(PREFIX) or script not in data_of:
        raise BuildError(f"{slave.script}: pythonfmu did not put the script at {script}")
    builder = PYTHONFMU if edition == "2.0" else PYTHONFMU3
    mapping = package_mapping(private, slave.packages(edition) + [builder])
    own = {f"{private}.py", "slavemodule.txt", *mapping.values()}
    out = []
    shared_builder = f"resources/{builder}/"
    for info, data in entries:
        name = info.filename
        if name.startswith(shared_builder):
            name = f"resources/{mapping[builder]}/" + name[len(shared_builder):]
        if name.startswith("resources/") and name.split("/")[1] not in own:
            raise BuildError(f"{slave.script}: the FMU would bundle {name} under a shared name")
        if name == script and edition == "2.0":
            data = data + guard_source(slave.class_name).encode()
        if name.startswith("resources/") and name.endswith(".py"):
            data = rewrite_imports(data.decode("utf-8"), mapping, f"{slave.class_name}.fmu:{name}").encode("utf-8")
        out.append((_renamed_member(info, name), data))
    return out


def _renamed_member(info, name):
    """``info``, or a copy of it under ``name`` (same date, attributes and compression)."""
    if name == info.filename:
        return info
    new = zipfile.ZipInfo(name, date_time=info.date_time)
    new.external_attr, new.compress_type, new.create_system = info.external_attr, info.compress_type, info.create_system
    return new


# --- the FMUs' Linux binary: adrc-cosim's export layer (cosim/fmubuild/export_layer.py) or pythonfmu's

def _export_layer_key(edition="2.0"):
    from .export_layer import expected_key

    return expected_key(edition)


def _log_export_layer(log, edition="2.0"):
    """Say in the build output which Linux binary the FMUs get (compiling the layer if needed)."""
    from .export_layer import compiled_layer

    layer = compiled_layer(log, fmi=edition)
    if layer is not None:
        log(f"building with the export layer {layer.version} ({layer.path})")


def _with_export_layer(entries, md):
    from .export_layer import with_layer

    return with_layer(entries, md)


def _export_layer_record(path, edition="2.0"):
    """The manifest's note of an FMU's Linux binary: ``export_layer`` (the marker's text) and
    ``export_layer_key`` (what it was built from, see :func:`cosim.fmubuild.export_layer.expected_key`)."""
    from .export_layer import MARKER

    with zipfile.ZipFile(path) as z:
        version = z.read(MARKER).decode().splitlines()[0].strip()
    return {"export_layer": version, "export_layer_key": _export_layer_key(edition)}


_SOURCE_REFERENCE = re.compile(r"\b(?:controllers_fmu|plants_fmu|cosim|benchmarks|tests)/[\w/]+\.py\b")


def _standalone_doc(doc, entries):
    """``doc`` with every project source file it names (``controllers_fmu/...py``) replaced by
    that file's path inside the FMU, and the file's module docstring appended, so the page
    needs nothing outside the FMU; a file the FMU does not bundle is named as not bundled."""
    members = {info.filename if hasattr(info, "filename") else info: data for info, data in entries}
    appended = []

    def inside(match):
        ref = match.group(0)
        member = next((m for m in members if m.startswith("resources/") and m.endswith("_" + ref)), None)
        if member is None:
            return f"{ref} (a project file, not bundled in this FMU)"
        if member not in appended:
            appended.append(member)
        return member

    text = _SOURCE_REFERENCE.sub(inside, doc)
    for member in appended:  # grows while the appended docstrings name more bundled files
        module_doc = _SOURCE_REFERENCE.sub(inside, ast.get_docstring(ast.parse(members[member])) or "")
        text += f"\n\n--- {member} ---\n\n{module_doc}"
    return text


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
        "Python itself finds numpy and scipy through PYTHONPATH; with adrc-cosim's export layer "
        "(resources/cosim_export_layer.txt) it loads the libpython it was built with itself, with "
        "pythonfmu's stock binary it needs LD_PRELOAD=libpython3.x.so.</p></body></html>\n"
    )


def validate_all(fmu_dir=None):
    """Check every ``*.fmu`` in the folder and in its FMI 3.0 subfolder (:data:`FMI3_FOLDER`):
    readable, then ``fmpy.validation.validate_fmu`` (which handles FMI 2.0 and 3.0).

    A file that is not a readable FMU archive (damaged, foreign, not a zip) gives the one
    problem ``not a readable FMU: <reason>``; nothing raises for a bad file.

    Returns
    -------
    dict
        FMU path -> list of problems (empty when valid).

    Raises
    ------
    BuildError
        The folder argument is bad or the folder does not exist.
    """
    folder = fmu_folder(fmu_dir)
    if not folder.is_dir():
        raise BuildError(f"FMU folder {folder}: no such folder (build it with: cosim build)")
    paths = sorted(folder.glob("*.fmu")) + sorted((folder / FMI3_FOLDER).glob("*.fmu"))
    return {str(p): validate_one(p) for p in paths}


def validate_one(path):
    """The problems of one FMU (a file, or a folder holding an extracted FMU); see :func:`validate_all`."""
    from fmpy.validation import validate_fmu

    path = Path(path)
    if not path.is_dir():
        problem = "not a regular file" if os.path.exists(path) and not path.is_file() else None
        problem = problem or fmu_problem(path, deep=True)
        if problem:
            return [f"not a readable FMU: {problem}"]
    try:
        return [str(p) for p in validate_fmu(str(path))]
    except Exception as exc:  # fmpy on a foreign file: any error is a problem of that file
        return [f"not a readable FMU: {_one_line(exc)}"]
