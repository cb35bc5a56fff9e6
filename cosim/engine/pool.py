"""The FMUs a process has extracted and the instances it keeps for reuse.

:class:`FmuFolders` extracts each FMU content once per process. A pythonfmu FMU's shared
library must stay loaded for the life of the process: the Python objects it creates
outlive ``fmi2FreeInstance``, and unloading the library (fmpy's ``freeInstance`` calls
``dlclose``) makes the garbage collector crash later. So instances are freed with
``fmi2FreeInstance`` / ``fmi3FreeInstance`` only, and each FMU content is extracted (and
its library loaded) once.

:class:`InstancePool` keeps the instances of clean runs, terminated and reset, by FMU
folder and instance name. Reusing an instance (``fmi2Reset`` makes pythonfmu build a fresh
slave object) costs about 0.9 ms against 4.9 ms for a new instantiation (measured on the
AUV plant), which matters for sweeps of many short runs.

:func:`shared_pool` is the process's pool (its folders removed and its instances freed at
exit); a caller may pass its own to :func:`cosim.engine.run.run`.
"""
from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

from .fmi2 import Fmi2Component
from .fmi3 import Fmi3Component

#: the adapter of each FMI edition
ADAPTERS = {"2.0": Fmi2Component, "3.0": Fmi3Component}


def instantiate(comp, unzip_dir, logger):
    """A new instance of ``comp``'s FMU (extracted in ``unzip_dir``) by its edition's adapter."""
    return ADAPTERS[getattr(comp, "fmi", "2.0")](comp, unzip_dir, logger)


class FmuFolders:
    """The extracted FMUs of a process, one folder per FMU content (path, mtime, size)."""

    def __init__(self):
        self.folders = {}
        self.root = None

    def extract(self, fmu_path):
        """The folder of ``fmu_path``'s content, extracted on first use."""
        from ..archive import safe_extract

        st = Path(fmu_path).stat()
        key = (str(Path(fmu_path).resolve()), st.st_mtime_ns, st.st_size)
        if key not in self.folders:
            if self.root is None:
                self.root = Path(tempfile.mkdtemp(prefix="cosim_fmus_"))
                atexit.register(self.remove)
            # the process id in the name: a forked worker (cosim reproduce's) inherits this root
            # and this table, and two siblings extracting the same FMU must not replace each
            # other's folder (safe_extract replaces an existing target) while one uses it
            target = self.root / f"{os.getpid()}_{len(self.folders)}_{Path(fmu_path).stem}"
            self.folders[key] = str(safe_extract(fmu_path, target))
        return self.folders[key]

    def remove(self):
        """Remove the extracted folders (at exit). The libraries stay mapped: on POSIX a
        loaded shared library outlives its file."""
        if self.root is not None:
            shutil.rmtree(self.root, ignore_errors=True)


class InstancePool:
    """Instances kept for reuse, and the FMU folders they were made from.

    Parameters
    ----------
    folders : FmuFolders, optional
        Where the FMUs are extracted (a new :class:`FmuFolders` when omitted).
    """

    def __init__(self, folders=None):
        self.folders = FmuFolders() if folders is None else folders
        self.free_instances = {}  # (FMU folder, instance name) -> [instances, reset and ready]

    def extract(self, fmu_path):
        """The FMU's extracted folder (:meth:`FmuFolders.extract`)."""
        return self.folders.extract(fmu_path)

    def acquire(self, comp, unzip_dir, logger, reuse=True):
        """An instance of ``comp``'s FMU: a pooled one (rebound to ``comp``) when ``reuse``,
        else a new one by its edition's adapter."""
        free = self.free_instances.get((unzip_dir, comp.name)) if reuse else None
        if free:
            inst = free.pop()
            inst.bind(comp)
            return inst
        return instantiate(comp, unzip_dir, logger)

    def release(self, inst, unzip_dir, healthy):
        """Back to the pool (terminate + reset) after a clean run, else free the instance."""
        try:
            if healthy and inst.terminate() == 0 and inst.reset() == 0:
                self.free_instances.setdefault((unzip_dir, inst.name), []).append(inst)
                return
        except Exception:
            pass
        try:
            inst.free()
        except Exception:
            pass

    def free_all(self):
        """Free every pooled instance (at exit, while the interpreter is still whole)."""
        for free in self.free_instances.values():
            for inst in free:
                try:
                    inst.free()
                except Exception:
                    pass
        self.free_instances.clear()


_SHARED = []


def shared_pool():
    """The process's :class:`InstancePool` (made on first use; freed at exit)."""
    if not _SHARED:
        pool = InstancePool()
        atexit.register(pool.free_all)
        _SHARED.append(pool)
    return _SHARED[0]
