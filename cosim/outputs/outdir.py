"""Output folders that belong to the user: locked, staged, published whole.

Every verb that writes results (``run``, ``reproduce``, ``sweep``) writes through an
:class:`OutputFolder`:

* **Lock.** The folder is locked (``flock`` on the folder itself) for the whole run; a
  second run into the same folder stops at once with :class:`OutputBusy` (exit code 2),
  so two runs never mix their files.
* **Staging.** The run writes into a hidden ``.cosim-staging-<pid>-<n>/`` inside the
  folder, where its results are flushed as it goes.
* **Publishing.** When the run ends (completed, stopped by a fault or interrupted: what
  was computed is kept), the files of the previous cosim run in that folder are removed,
  the staged files are moved into place with ``os.replace`` (``run.json`` last), and the
  list of files the folder's cosim results consist of is written to ``.cosim-owned.json``.
* **Whole** (``whole=True``, ``cosim reproduce``). The staged files are published only
  when the run ended without an exception, and only all together: after a fault, Ctrl-C,
  a full disk, or a user's file found in the way at the end, nothing in the folder is
  replaced and the staging folder is set aside, renamed to ``partial-<UTC time>/`` beside
  the previous results, with its own ``.cosim-owned.json`` (:attr:`OutputFolder.set_aside`);
  a staging folder left by a killed run is set aside the same way instead of removed.
* **Ownership.** Only files listed in ``.cosim-owned.json`` (written by an earlier cosim
  run) are ever replaced or removed. A file of the user's with a name the run would
  write stops the run before it starts (:class:`OutputConflict`, exit code 2); every
  other file in the folder is left alone.
* **File-system errors** (not a folder, no permission, disk full, a NUL byte in a name)
  are :class:`OutputError` with one line naming the path (exit code 1).
"""
from __future__ import annotations

import errno
import itertools
import json
import os
import shutil
from pathlib import Path

from ..errors import OutputBusy, OutputConflict, OutputError, describe_os_error

try:  # POSIX
    import fcntl
except ImportError:  # pragma: no cover - Windows: no locking
    fcntl = None

OWNED = ".cosim-owned.json"
STAGING_PREFIX = ".cosim-staging-"
#: the folders a whole run (``whole=True``) that did not finish is set aside into
PARTIAL_PREFIX = "partial-"
#: files published last (a reader that sees the new run.json, or report.md, sees the whole new run)
_LAST = ("run.json", "sweep_run.json", "reproduction.json", "report.md")
_COUNTER = itertools.count()


class _signals_held:
    """Block SIGINT and SIGTERM in this thread for a short critical section (POSIX)."""

    def __enter__(self):
        import signal

        self.sigs = {signal.SIGINT, signal.SIGTERM}
        self.active = hasattr(signal, "pthread_sigmask")
        if self.active:
            self.old = signal.pthread_sigmask(signal.SIG_BLOCK, self.sigs)
        return self

    def __exit__(self, *exc):
        import signal

        if self.active:
            signal.pthread_sigmask(signal.SIG_SETMASK, self.old)
        return False


def check_path(path, what):
    """Refuse a path argument with a NUL byte (``what`` names the argument)."""
    if "\x00" in os.fspath(path):
        raise OutputError(f"{what}: expected a path without NUL bytes, got {os.fspath(path)!r}")
    return Path(path)


def _safe_relative(name):
    """A relative POSIX path that stays inside its folder (no ``..``, not absolute)."""
    if not isinstance(name, str) or not name or "\x00" in name or "\\" in name:
        return False
    parts = name.split("/")
    return not name.startswith("/") and all(p not in ("", ".", "..") for p in parts)


def read_owned(folder):
    """``(kind, names)`` of the cosim results in ``folder`` from its ``.cosim-owned.json``:
    the verb that wrote them (``"run"``, ``"reproduce"``, ``"sweep"``; ``None`` when
    unknown) and the relative paths of their files. Entries that would leave the folder are
    ignored: the list is never trusted to name anything outside it."""
    try:
        doc = json.loads((Path(folder) / OWNED).read_text())
    except (OSError, ValueError):
        return None, set()
    kind, names = None, doc
    if isinstance(doc, dict):
        kind, names = doc.get("kind"), doc.get("files")
    if not isinstance(names, list):
        return None, set()
    return (kind if isinstance(kind, str) else None), {n for n in names if _safe_relative(n)}


#: what each verb's results are called in messages
_KIND_NAMES = {"run": "a cosim run", "reproduce": "cosim reproduce", "sweep": "a cosim sweep"}

#: the folders whose results this process published (for the CLI's messages)
PUBLISHED = []
#: the ``partial-*`` folders this process set aside (for the CLI's messages)
SET_ASIDE = []


def _files_below(root):
    """Relative POSIX paths of every file below ``root``."""
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file() or p.is_symlink())


class OutputFolder:
    """A locked output folder that a run writes into through a staging folder.

    Parameters
    ----------
    path : path
        The output folder (created when missing).
    expected : iterable of str
        Relative paths the run will write, checked against the user's files before the run.
    whole : bool
        Publish only a run that ended without an exception, all files or none (see the
        module docstring); otherwise set the staged files aside into a ``partial-*``
        folder, named by :attr:`set_aside`.

    Use as a context manager; write into :attr:`staging`. On leaving (also on an exception,
    unless ``whole``) the staged files are published and the lock is released.
    """

    def __init__(self, path, *, expected=(), kind="run", whole=False):
        self.path = check_path(path, "--out")
        self.expected = tuple(expected)
        self.kind = kind
        self.whole = whole
        self.staging = None
        self.set_aside = None
        self._fd = None
        self._created = False

    # -- entering -------------------------------------------------------------------
    def __enter__(self):
        try:
            self._open()
        except BaseException:
            self._unlock()
            raise
        return self

    def _open(self):
        path = self.path
        if path.is_symlink() and not path.exists():
            raise OutputError(f"{path}: expected a folder for the results, this is a symbolic link "
                              "to a folder that does not exist")
        if path.exists() and not path.is_dir():
            raise OutputError(f"{path}: expected a folder for the results, this is an existing file")
        try:
            self._created = not path.exists()
            path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(describe_os_error(exc, path)) from None
        self._lock()
        kind, owned = read_owned(path)
        if owned and kind is not None and kind != self.kind:
            raise OutputConflict(
                f"{path}: holds the results of {_KIND_NAMES.get(kind, kind)}; choose another --out for "
                f"{_KIND_NAMES.get(self.kind, self.kind)} (cosim never mixes two kinds of results)")
        for name in self.expected:
            if (path / name).exists() and name not in owned:
                raise OutputConflict(
                    f"{path / name}: exists and was not written by cosim; choose another --out "
                    "or move the file away (cosim never overwrites a file it did not write)")
        for stale in path.glob(STAGING_PREFIX + "*"):  # left by a killed run: ours, locked
            if self.whole and _files_below(stale):
                _set_aside(stale, path, self.kind)
            else:
                shutil.rmtree(stale, ignore_errors=True)
        self.staging = path / f"{STAGING_PREFIX}{os.getpid()}-{next(_COUNTER)}"
        try:
            self.staging.mkdir()
        except OSError as exc:
            raise OutputError(describe_os_error(exc, path)) from None

    def _lock(self):
        if fcntl is None:  # pragma: no cover
            return
        try:
            self._fd = os.open(self.path, os.O_RDONLY)
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise OutputBusy(f"{self.path}: another cosim run is writing into this folder; "
                             "wait for it or choose another --out") from None
        except OSError as exc:
            raise OutputError(describe_os_error(exc, self.path)) from None

    def _unlock(self):
        if self._fd is not None:
            os.close(self._fd)  # releases the flock
            self._fd = None

    # -- leaving --------------------------------------------------------------------
    def __exit__(self, exc_type, exc, tb):
        try:
            if self.staging is not None and self.whole and exc_type is not None:
                self._keep_apart()
            elif self.staging is not None:
                self.publish()
        finally:
            self._unlock()
        return False

    def _keep_apart(self):
        """A whole run that did not finish: its staged files go to a ``partial-*`` folder,
        the folder's previous results stay as they are."""
        staging, self.staging = self.staging, None
        if not staging.is_dir():
            return
        if not _files_below(staging):  # refused before it began: nothing to keep
            shutil.rmtree(staging, ignore_errors=True)
            if self._created:
                self.path.rmdir()
            return
        self.set_aside = _set_aside(staging, self.path, self.kind)

    def publish(self):
        """Replace the previous cosim results in the folder by the staged files.

        SIGINT and SIGTERM are held back while the files move (a second Ctrl-C must not
        leave half a run); they are delivered when the folder is whole.
        """
        with _signals_held():
            self._publish()

    def _publish(self):
        path, staging = self.path, self.staging
        if staging is None or not staging.is_dir():
            return
        try:
            new = _files_below(staging)
            if not new:  # the run wrote nothing (refused before it began): keep what is there
                shutil.rmtree(staging, ignore_errors=True)
                if self._created:
                    path.rmdir()
                return
            old = read_owned(path)[1]
            if self.whole:
                self._check_whole(new, old)
            kept_conflicts = [n for n in new if n not in old and (path / n).exists()]
            new = [n for n in new if n not in kept_conflicts]
            self._write_owned(sorted(old | set(new)))  # a crash from here on loses nothing
            for name in sorted(old - set(new)):
                self._remove(name)
            for name in sorted(new, key=lambda n: (Path(n).name in _LAST, n)):
                dest = path / name
                dest.parent.mkdir(parents=True, exist_ok=True)
                os.replace(staging / name, dest)
            self._write_owned(new)
            PUBLISHED.append(path)
            if not kept_conflicts:
                shutil.rmtree(staging, ignore_errors=True)
        except OutputConflict:
            raise
        except OSError as exc:
            raise OutputError(describe_os_error(exc, path) + _kept_note(staging, path, self.kind)) from None
        finally:
            self.staging = None
        if kept_conflicts:
            raise OutputConflict(
                f"{path / kept_conflicts[0]}: exists and was not written by cosim; this run's "
                f"file is kept in {staging}")

    def _check_whole(self, new, old):
        """Before a whole run moves anything: a path it would write that is the user's (a
        file, a link, or a file where it needs a folder) sets the run aside whole."""
        blocked = [n for n in new if n not in old and _in_the_way(self.path, n)]
        if blocked:
            staging, self.staging = self.staging, None
            self.set_aside = _set_aside(staging, self.path, self.kind)
            raise OutputConflict(f"{self.path / blocked[0]}: exists and was not written by cosim; "
                                 "nothing was replaced (cosim never overwrites a file it did not write)")

    def _write_owned(self, names):
        _write_owned(self.path, self.kind, names)

    def _remove(self, name):
        target = self.path / name
        try:
            target.unlink()
        except FileNotFoundError:
            return
        parent = target.parent
        while parent != self.path:  # folders emptied by removing our files
            try:
                parent.rmdir()
            except OSError as exc:
                if exc.errno in (errno.ENOTEMPTY, errno.EEXIST, errno.ENOENT):
                    break
                raise
            parent = parent.parent


def _kept_note(staging, folder, kind):
    """After a failed publish: set the staged files aside (a rename, which a full disk
    allows) and say where they are; where even that fails (memory exhausted), name the
    staging folder itself."""
    try:
        if not (staging.is_dir() and _files_below(staging)):
            return ""
        where = _set_aside(staging, folder, kind)
    except OSError:
        where = staging
    return f"; what was computed is kept in {where}"


def _write_owned(folder, kind, names):
    """Write ``folder/.cosim-owned.json`` (through a temporary name)."""
    atomic_write_text(Path(folder) / OWNED, json.dumps({"kind": kind, "files": sorted(names)}, indent=0) + "\n")


def atomic_write_text(path, text):
    """Write ``path`` through ``path.tmp`` and a rename: the file is whole or not there, and
    a failed write (a full disk) leaves no ``.tmp`` behind."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)
        raise


def _in_the_way(root, name):
    """True when writing ``root/name`` would replace something that is there already: the
    path itself (also a dangling link) or a parent that is not a folder."""
    target = Path(root) / name
    if os.path.lexists(target):
        return True
    return any(p.is_symlink() or (os.path.lexists(p) and not p.is_dir())
               for p in target.parents if root in p.parents)


def partial_folders(folder):
    """The ``partial-*`` folders of earlier whole runs in ``folder``, newest first."""
    try:
        found = [p for p in Path(folder).glob(PARTIAL_PREFIX + "*") if p.is_dir() and not p.is_symlink()]
    except OSError:
        return []
    return sorted(found, key=lambda p: p.name, reverse=True)


def _claim_partial_name(folder):
    """Create an empty ``partial-<UTC time>[-n]`` folder in ``folder`` (exclusively: a folder
    of that name of the user's is never used) and return it."""
    import time

    stem = PARTIAL_PREFIX + time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    for n in itertools.count(1):
        target = Path(folder) / (stem if n == 1 else f"{stem}-{n}")
        try:
            target.mkdir()
            return target
        except FileExistsError:
            continue


def _set_aside(staging, folder, kind):
    """Rename the staging folder to a new ``partial-*`` folder with its own
    ``.cosim-owned.json``; returns where the files are now (the staging folder itself when
    the file system refuses the rename, e.g. on a full disk)."""
    with _signals_held():
        try:
            target = _claim_partial_name(folder)
        except OSError:
            target = staging
        else:
            try:
                os.replace(staging, target)  # onto the empty folder just made: one rename
            except OSError:
                target.rmdir()
                target = staging
        try:
            _write_owned(target, kind, [n for n in _files_below(target) if n != OWNED])
        except OSError:
            pass  # still ours by its name; a later reproduce cannot reuse from it
    SET_ASIDE.append(target)
    return target
