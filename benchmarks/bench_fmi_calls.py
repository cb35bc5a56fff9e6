"""Per-call cost of fmi2DoStep and fmi2GetReal (3 values) through ctypes: pythonfmu's stock
export layer, adrc-cosim's layer (cosim/fmi2_export), and a bare ctypes call, in one run.

The trivial slave (three Real outputs, ``do_step`` returns True) carries the guard of
:mod:`cosim.fmu_guard` as every built FMU does, and is built once by pythonfmu; the two FMUs
differ only in ``binaries/linux64/Trivial.so``. The bare call is a C function of the same
signature that returns fmi2OK, called the same way (``ctypes.CDLL``, argument types set,
ready ctypes arguments, as fmpy calls an FMU). Each cost is the best of ``--repeat`` rounds of
``--calls`` calls, the implementations interleaved in each round. Prints the costs and ours minus bare (target <= 0.25 us).

Run: ``python benchmarks/bench_fmi_calls.py [--calls N] [--repeat N]``. Not a test.
"""
from __future__ import annotations

import argparse
import ctypes
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SLAVE = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Trivial(Fmi2Slave):
    """Three outputs that never change (benchmark slave)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y1 = self.y2 = self.y3 = 1.0
        for name in ("y1", "y2", "y3"):
            self.register_variable(Real(name, causality=Fmi2Causality.output, description="output [1]"))

    def do_step(self, current_time, step_size):
        return True
'''

BARE = r'''
typedef struct { int dummy; } C;
int doStep(void *c, double t, double h, int flag) { (void)c; (void)t; (void)h; (void)flag; return 0; }
int getReal(void *c, const unsigned *vr, unsigned long n, double *v) {
    (void)c; for (unsigned long i = 0; i < n; i++) v[i] = (double)vr[i]; return 0; }
'''


def _build(tmp):
    """``(stock FMU, layer FMU)`` of the trivial slave."""
    from pythonfmu.builder import FmuBuilder

    from cosim import export_layer
    from cosim.fmu_guard import guard_source

    script = tmp / "trivial_slave.py"
    script.write_text(SLAVE + guard_source("Trivial"))
    stock = Path(FmuBuilder.build_FMU(script, dest=tmp / "stock"))
    layer = export_layer.compiled_layer(print)
    if layer is None:
        sys.exit("no compiled export layer (no C compiler?)")
    ours = export_layer.rewrite_fmu(stock, tmp / "Trivial_layer.fmu", layer)
    return stock, ours


def _bare(tmp):
    cc = shutil.which("cc") or shutil.which("gcc")
    (tmp / "bare.c").write_text(BARE)
    subprocess.run([cc, "-O2", "-shared", "-fPIC", "-o", str(tmp / "bare.so"), str(tmp / "bare.c")], check=True)
    lib = ctypes.CDLL(str(tmp / "bare.so"))
    return _typed(lib.doStep, lib.getReal), None


def _typed(do_step, get_real):
    do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    do_step.restype = ctypes.c_int
    get_real.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
    get_real.restype = ctypes.c_int
    return do_step, get_real


def _fmu(path, tmp, label):
    """The doStep/getReal functions and an initialised instance of ``path`` (fmpy FMU2Slave)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    d = extract(str(path), unzipdir=str(tmp / label))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=label)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return _typed(fmu.dll.fmi2DoStep, fmu.dll.fmi2GetReal), fmu


def _calls(fns, c):
    """The two calls of one implementation, with ready ctypes arguments, checked once."""
    do_step, get_real = fns
    t, h, flag = ctypes.c_double(0.0), ctypes.c_double(0.01), ctypes.c_int(1)
    vrs, vals, n = (ctypes.c_uint * 3)(0, 1, 2), (ctypes.c_double * 3)(), ctypes.c_size_t(3)
    calls = {"doStep": lambda: do_step(c, t, h, flag), "getReal": lambda: get_real(c, vrs, n, vals)}
    for name, call in calls.items():
        assert call() == 0, name
    assert list(vals) == ([1.0, 1.0, 1.0] if c.value else [0.0, 1.0, 2.0]), list(vals)
    return calls


def _best(impls, calls, repeat):
    """Best per-call time (us) of each implementation's calls, rounds interleaved (the
    machine is shared: a slow moment then hits every implementation alike)."""
    best = {(label, name): float("inf") for label, fns in impls.items() for name in fns}
    rng = range(calls)
    for _ in range(repeat):
        for label, fns in impls.items():
            for name, call in fns.items():
                t0 = time.perf_counter()
                for _ in rng:
                    call()
                best[label, name] = min(best[label, name], (time.perf_counter() - t0) / calls * 1e6)
    return best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=20_000)
    ap.add_argument("--repeat", type=int, default=30)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_fmi_calls_") as tmp:
        tmp = Path(tmp)
        stock_fmu, layer_fmu = _build(tmp)
        bare, _ = _bare(tmp)
        stock_fns, stock = _fmu(stock_fmu, tmp, "stock")
        ours_fns, ours = _fmu(layer_fmu, tmp, "ours")
        impls = {"bare ctypes call": _calls(bare, ctypes.c_void_p(0)),
                 "pythonfmu stock layer": _calls(stock_fns, ctypes.c_void_p(stock.component)),
                 "adrc-cosim layer": _calls(ours_fns, ctypes.c_void_p(ours.component))}
        best = _best(impls, args.calls, args.repeat)
        print(f"per call (us), best of {args.repeat} interleaved rounds of {args.calls} calls")
        print(f"{'':30s} {'fmi2DoStep':>11s} {'fmi2GetReal(3)':>15s}")
        for label in impls:
            print(f"{label:30s} {best[label, 'doStep']:11.3f} {best[label, 'getReal']:15.3f}")
        for label in ("pythonfmu stock layer", "adrc-cosim layer"):
            d = [best[label, k] - best["bare ctypes call", k] for k in ("doStep", "getReal")]
            print(f"{label + ' - bare':30s} {d[0]:11.3f} {d[1]:15.3f}   (target for ours: <= 0.25)")
        sys.stdout.flush()
        ours.terminate()
        ours.freeInstance()


if __name__ == "__main__":
    main()
