"""The C test host ``integration/c_host/reload_host.c``: compile it, and run it on FMUs.

The host (not Python) loads, runs, frees, ``dlclose``s and reloads each FMU's library
several times, with two FMUs alive at once and two instances of one FMU (see its header).
:func:`run_host` starts it as a plain C program would be started: no ``LD_PRELOAD`` unless
asked, ``PYTHONPATH`` naming where numpy and scipy are (the FMUs need them from the host's
Python), optionally under another program (``valgrind ...``).
"""
from __future__ import annotations

import os
import shutil
import site
import subprocess
import sysconfig
from pathlib import Path

SOURCE = Path(__file__).resolve().parent / "integration" / "c_host" / "reload_host.c"


def compile_host(dest, cc=None):
    """Compile the host into ``dest`` (against the FMI 2.0 headers fmpy ships); returns it."""
    import fmpy

    cc = cc or shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise RuntimeError("no C compiler (cc/gcc) on this machine")
    inc = Path(fmpy.__file__).parent / "c-code"
    subprocess.run([cc, "-O1", "-g", "-o", str(dest), str(SOURCE), f"-I{inc}", "-ldl", "-lm"], check=True)
    return Path(dest)


def fmu_argument(fmu, unzip_dir):
    """Extract ``fmu`` into ``unzip_dir`` and return the host's argument for it."""
    from fmpy import extract, read_model_description

    md = read_model_description(str(fmu), validate=False)
    d = extract(str(fmu), unzipdir=str(unzip_dir))
    out = next(v for v in md.modelVariables if v.causality == "output" and v.type == "Real")
    h = md.defaultExperiment.stepSize if md.defaultExperiment and md.defaultExperiment.stepSize else 0.01
    return f"{d}|{md.coSimulation.modelIdentifier}|{md.guid}|{float(h)!r}|{out.valueReference}"


def libpython():
    """This Python's shared libpython, or None."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    p = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    return p if p.is_file() else None


def run_host(host, fmu_args, *, rounds=3, steps=5, preload=False, wrapper=(), timeout=600, extra_env=None):
    """Run the host; returns the ``CompletedProcess`` (text output)."""
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONHOME")}
    env["PYTHONPATH"] = os.pathsep.join(site.getsitepackages())
    if preload:
        env["LD_PRELOAD"] = str(libpython())
    env.update(extra_env or {})
    return subprocess.run([*wrapper, str(host), str(rounds), str(steps), *fmu_args], capture_output=True,
                          text=True, env=env, timeout=timeout)
