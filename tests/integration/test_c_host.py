"""A controller FMU loaded and stepped by a process that is not Python.

A tiny C host (``c_host/fmu_host.c``, compiled here with the system's C compiler against
the FMI 2.0 headers fmpy ships) runs the AUV controller FMU, started the way the stock
binary needs: ``LD_PRELOAD`` of libpython, ``PYTHONHOME`` of that Python and ``PYTHONPATH``
to where its numpy and scipy are. Its outputs must equal the pure algorithm's for the same
inputs. ``reload_host.c`` (see ``tests/c_host.py``) loads, frees, unloads and reloads every
FMU, with and without ``LD_PRELOAD``.
"""
from __future__ import annotations

import os
import shutil
import site
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE.parent))  # tests/: the c_host helper


def _libpython():
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    p = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    return p if p.is_file() else None


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    import fmpy

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.fail("no C compiler (cc/gcc) on this machine")
    out = tmp_path_factory.mktemp("c_host") / "fmu_host"
    inc = Path(fmpy.__file__).parent / "c-code"
    subprocess.run([cc, "-O1", "-o", str(out), str(HERE / "c_host" / "fmu_host.c"), f"-I{inc}", "-ldl"],
                   check=True)
    return out


def test_controller_fmu_in_a_c_host(host, fmu_dir, tmp_path):
    from fmpy import extract, read_model_description

    from controllers_fmu.adrc.attitude import RodriguesBacksteppingController

    libpython = _libpython()
    if libpython is None:
        pytest.skip("this Python has no shared libpython to preload")
    fmu = fmu_dir / "AuvAttitudeController.fmu"
    md = read_model_description(str(fmu), validate=False)
    v = {x.name: x for x in md.modelVariables}
    d = Path(extract(str(fmu), unzipdir=str(tmp_path / "fmu")))
    so = d / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    xi, omega = (0.01, -0.02, 0.005), (0.001, 0.0, -0.002)
    ins = ",".join(f"{v[f'xi[{i + 1}]'].valueReference}={xi[i]!r}" for i in range(3))
    ins += "," + ",".join(f"{v[f'omega[{i + 1}]'].valueReference}={omega[i]!r}" for i in range(3))
    outs = [f"tau[{i}]" for i in (1, 2, 3)] + [f"d_e[{i}]" for i in (1, 2, 3)]
    env = dict(os.environ, LD_PRELOAD=str(libpython), PYTHONHOME=sys.base_prefix,
               PYTHONPATH=os.pathsep.join(site.getsitepackages()))
    proc = subprocess.run(
        [str(host), str(so), (d / "resources").as_uri(), md.guid, md.coSimulation.modelIdentifier,
         "300", "0.01", ins, f"{v['leso_on'].valueReference}=1",
         ",".join(str(v[o].valueReference) for o in outs)],
        capture_output=True, text=True, env=env, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    got = {int(a): float(b) for a, b in (line.split() for line in proc.stdout.splitlines())}

    def default(name):
        return float(v[name].start)

    vec = lambda n: [default(f"{n}[{i}]") for i in (1, 2, 3)]  # noqa: E731
    ctrl = RodriguesBacksteppingController(
        J=vec("J"), I_A=vec("I_A"), D_lin=vec("D_lin"), D_quad=vec("D_quad"), k1=default("k1"),
        k2=default("k2"), omega_o=default("omega_o"), Ts=default("Ts"), tau_max=vec("tau_max"))
    for _ in range(300):
        tau = ctrl.step(list(xi), list(omega), (0.0,) * 3, (0.0,) * 3, (0.0,) * 3, True)
    expected = list(tau) + list(ctrl.d_e)
    for name, e in zip(outs, expected):
        assert got[v[name].valueReference] == pytest.approx(e, abs=1e-12), name
    assert abs(expected[3]) > 1e-4  # the observer ran


@pytest.fixture(scope="module")
def reload_host(tmp_path_factory):
    from c_host import compile_host

    return compile_host(tmp_path_factory.mktemp("reload_host") / "reload_host")


@pytest.mark.parametrize("preload", [False, True], ids=["no LD_PRELOAD", "LD_PRELOAD libpython"])
def test_every_fmu_loaded_freed_and_reloaded_in_a_c_host(preload, reload_host, fmu_dir, tmp_path):
    """Every FMU: three rounds of dlopen, two instances of it and one of the next FMU alive at
    once, steps, free, dlclose; then each once more left loaded until exit. Exit code 0.
    Without LD_PRELOAD the layer loads the libpython it was built against itself."""
    from c_host import fmu_argument, libpython, run_host

    if preload and libpython() is None:
        pytest.skip("this Python has no shared libpython to preload")
    fmus = sorted(fmu_dir.glob("*.fmu"))
    args = [fmu_argument(f, tmp_path / f.stem) for f in fmus]
    proc = run_host(reload_host, args, rounds=3, steps=5, preload=preload)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.split() == ["ok", str(3 * 3 * len(fmus) + len(fmus))]
