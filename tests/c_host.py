"""The C test host ``integration/c_host/reload_host.c``: compile it, and run it on FMUs.

The host (not Python) loads, runs, frees, ``dlclose``s and reloads each FMU's library
several times, with two FMUs alive at once and two instances of one FMU (see its header).
:func:`run_host` starts it as a plain C program would be started: no ``LD_PRELOAD`` unless
asked, ``PYTHONPATH`` naming where numpy and scipy are (the FMUs need them from the host's
Python), optionally under another program (``valgrind ...``).

The FMU-state hosts ``integration/c_host/state_host2.c`` and ``state_host3.c`` (FMI 2.0 and 3.0,
see ``state_host.h``) save an FMU state and restore it into a fresh instance, in the same
process or, serialised, in another: :func:`compile_state_host`, :func:`state_arguments`,
:func:`run_state_host`.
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


# --- the FMU-state hosts (c_host/state_host2.c, state_host3.c; see c_host/state_host.h) ---------

STATE_SOURCES = {"2.0": SOURCE.parent / "state_host2.c", "3.0": SOURCE.parent / "state_host3.c"}


def compile_state_host(fmi, dest, cc=None):
    """Compile the FMU-state host of FMI version ``fmi`` ("2.0" or "3.0") into ``dest``, against
    the FMI headers vendored with its export layer; returns it."""
    from cosim.fmubuild import export_layer

    cc = cc or shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise RuntimeError("no C compiler (cc/gcc) on this machine")
    headers = (export_layer.SOURCE if fmi == "2.0" else export_layer.SOURCE3).parent
    subprocess.run([cc, "-O1", "-g", "-Wall", "-o", str(dest), str(STATE_SOURCES[fmi]), f"-I{headers}", "-ldl", "-lm"],
                   check=True)
    return Path(dest)


def state_arguments(fmu, unzip_dir, t0, steps_before, steps_after, step=None):
    """Extract ``fmu`` into ``unzip_dir``; the state host's arguments after its mode: every Real
    (Float64) input set by the host, every Real (Float64) output and the FMI 3.0 ``time``
    printed, from ``t0`` at ``step`` (None: the default experiment's)."""
    from fmpy import extract, read_model_description

    md = read_model_description(str(fmu), validate=False)
    d = extract(str(fmu), unzipdir=str(unzip_dir))
    real = ("Real", "Float64")
    ins = [v.valueReference for v in md.modelVariables if v.causality == "input" and v.type in real]
    outs = [v.valueReference for v in md.modelVariables
            if v.causality in ("output", "independent") and v.type in real]
    h = md.defaultExperiment.stepSize if md.defaultExperiment and md.defaultExperiment.stepSize else 0.01
    h = h if step is None else step
    return [d, md.coSimulation.modelIdentifier, md.guid, repr(float(t0)), repr(float(h)),
            ",".join(map(str, ins)) or "-", ",".join(map(str, outs)), str(steps_before), str(steps_after)]


def run_state_host(host, mode, arguments, *, state_file=None, wrapper=(), timeout=300):
    """Run the state host in ``mode`` (continue, restore, save, load) as a plain C program
    (``run_host``'s environment); returns the ``CompletedProcess``."""
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONHOME")}
    env["PYTHONPATH"] = os.pathsep.join(site.getsitepackages())
    extra = [str(state_file)] if state_file is not None else []
    return subprocess.run([*wrapper, str(host), mode, *map(str, arguments), *extra], capture_output=True, text=True,
                          env=env, timeout=timeout)
