"""Per-call cost of doStep, get (3 Float64/Real values) and set (3 values) through ctypes: the
FMI 2.0 calls of pythonfmu's stock export layer and of adrc-cosim's layer
(cosim/fmubuild/fmi2_export), the FMI 3.0 calls of adrc-cosim's FMI 3.0 layer (cosim/fmubuild/fmi3_export), and
a bare ctypes call of each signature, in one run.

The trivial slave (three Real outputs, three Real inputs, ``do_step`` returns True) is written
once for pythonfmu (with the guard of :mod:`cosim.fmubuild.fmu_guard`, as every built FMU has) and
once for pythonfmu3 (the same variables as Float64 with the same value references, plus the
independent ``time``), each built by its builder; the two FMI 2.0 FMUs differ only in
``binaries/linux64/Trivial.so``, the FMI 3.0 one has our FMI 3.0 layer. The bare calls are C
functions of the same signatures that return OK, called the same way (``ctypes.CDLL``,
argument types set, ready ctypes arguments, as fmpy calls an FMU). Each cost is the best of
``--repeat`` rounds of ``--calls`` calls, the implementations interleaved in each round.
Prints the costs, ours minus bare (target <= 0.25 us) and FMI 3.0 over FMI 2.0 per call.
With ``--kit CLASS`` also both editions of one of the project's slaves (built into
``build/fmus`` as ``cosim build`` does), on its first three Real outputs and inputs.

Run: ``python benchmarks/bench_fmi_calls.py [--calls N] [--repeat N] [--kit CLASS]``. Not a test.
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
    """Three outputs that never change, three inputs (benchmark slave)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y1 = self.y2 = self.y3 = 1.0
        self.u1 = self.u2 = self.u3 = 0.0
        for name in ("y1", "y2", "y3"):
            self.register_variable(Real(name, causality=Fmi2Causality.output, description="output [1]"))
        for name in ("u1", "u2", "u3"):
            self.register_variable(Real(name, causality=Fmi2Causality.input, start=0.0, description="input [1]"))

    def do_step(self, current_time, step_size):
        return True
'''

SLAVE3 = '''
from pythonfmu3 import Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64


class Trivial3(Fmi3Slave):
    """Three outputs that never change, three inputs (benchmark slave, FMI 3.0)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y1 = self.y2 = self.y3 = 1.0
        self.u1 = self.u2 = self.u3 = 0.0
        self.time = 0.0
        for name in ("y1", "y2", "y3"):
            self.register_variable(Float64(name, causality=Fmi3Causality.output, description="output"))
        for name in ("u1", "u2", "u3"):
            self.register_variable(Float64(name, causality=Fmi3Causality.input, start=0.0, description="input"))
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous, description="time"))

    def do_step(self, current_time, step_size):
        return True
'''

BARE = r'''
typedef struct { int dummy; } C;
int doStep(void *c, double t, double h, int flag) { (void)c; (void)t; (void)h; (void)flag; return 0; }
int getReal(void *c, const unsigned *vr, unsigned long n, double *v) {
    (void)c; for (unsigned long i = 0; i < n; i++) v[i] = (double)vr[i]; return 0; }
int setReal(void *c, const unsigned *vr, unsigned long n, const double *v) {
    (void)c; (void)vr; (void)n; (void)v; return 0; }
int doStep3(void *c, double t, double h, _Bool flag, _Bool *a, _Bool *b, _Bool *d, double *last) {
    (void)c; (void)flag; *a = *b = *d = 0; *last = t + h; return 0; }
int getFloat64(void *c, const unsigned *vr, unsigned long n, double *v, unsigned long nv) {
    (void)c; (void)nv; for (unsigned long i = 0; i < n; i++) v[i] = (double)vr[i]; return 0; }
int setFloat64(void *c, const unsigned *vr, unsigned long n, const double *v, unsigned long nv) {
    (void)c; (void)vr; (void)n; (void)v; (void)nv; return 0; }
'''


def _build(tmp):
    """``(stock FMU, layer FMU, FMI 3.0 layer FMU)`` of the trivial slave."""
    from pythonfmu.builder import FmuBuilder
    from pythonfmu3.builder import FmuBuilder as FmuBuilder3

    from cosim.fmubuild import export_layer
    from cosim.fmubuild.fmu_guard import guard_source

    script = tmp / "trivial_slave.py"
    script.write_text(SLAVE + guard_source("Trivial"))
    stock = Path(FmuBuilder.build_FMU(script, dest=tmp / "stock"))
    layer, layer3 = export_layer.compiled_layer(print), export_layer.compiled_layer(print, fmi="3.0")
    if layer is None or layer3 is None:
        sys.exit("no compiled export layer (no C compiler?)")
    ours = export_layer.rewrite_fmu(stock, tmp / "Trivial_layer.fmu", layer)
    script3 = tmp / "trivial3_slave.py"
    script3.write_text(SLAVE3)
    stock3 = Path(FmuBuilder3.build_FMU(script3, dest=tmp / "stock3"))
    ours3 = export_layer.rewrite_fmu(stock3, tmp / "Trivial3_layer.fmu", layer3)
    return stock, ours, ours3


def _bare(tmp):
    """The bare functions: ``(FMI 2.0-shaped, FMI 3.0-shaped)`` doStep/get/set triples."""
    cc = shutil.which("cc") or shutil.which("gcc")
    (tmp / "bare.c").write_text(BARE)
    subprocess.run([cc, "-O2", "-shared", "-fPIC", "-o", str(tmp / "bare.so"), str(tmp / "bare.c")], check=True)
    lib = ctypes.CDLL(str(tmp / "bare.so"))
    return _typed(lib.doStep, lib.getReal, lib.setReal), _typed3(lib.doStep3, lib.getFloat64, lib.setFloat64)


def _typed(do_step, get_real, set_real):
    do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    for f in (get_real, set_real):
        f.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
    for f in (do_step, get_real, set_real):
        f.restype = ctypes.c_int
    return do_step, get_real, set_real


def _typed3(do_step, get_float64, set_float64):
    p = ctypes.c_void_p
    do_step.argtypes = [p, ctypes.c_double, ctypes.c_double, ctypes.c_bool, p, p, p, p]
    for f in (get_float64, set_float64):
        f.argtypes = [p, p, ctypes.c_size_t, p, ctypes.c_size_t]
    for f in (do_step, get_float64, set_float64):
        f.restype = ctypes.c_int
    return do_step, get_float64, set_float64


def _fmu(path, tmp, label, fmi3=False):
    """The doStep/get/set functions (FMI 2.0: fmi2DoStep/GetReal/SetReal, fmi3: fmi3DoStep/
    GetFloat64/SetFloat64) and an initialised instance of ``path`` (fmpy FMU2Slave, FMU3Slave)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(path))
    d = extract(str(path), unzipdir=str(tmp / label))
    fmu = (FMU3Slave if fmi3 else FMU2Slave)(guid=md.guid, unzipDirectory=d, instanceName=label,
                                             modelIdentifier=md.coSimulation.modelIdentifier)
    fmu.instantiate()
    if fmi3:
        fmu.enterInitializationMode(startTime=0.0)
    else:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    dll = fmu.dll
    if fmi3:
        return _typed3(dll.fmi3DoStep, dll.fmi3GetFloat64, dll.fmi3SetFloat64), fmu
    return _typed(dll.fmi2DoStep, dll.fmi2GetReal, dll.fmi2SetReal), fmu


def _calls(fns, c, fmi3=False, kit=None):
    """The three calls of one implementation, with ready ctypes arguments, checked once: on
    the trivial slave, outputs are value references 0-2 and inputs 3-5, h = 0.01 s; on a kit
    slave, ``kit = (outputs, inputs, h)``."""
    do_step, get, put = fns
    out_vrs, in_vrs, step = kit or ((0, 1, 2), (3, 4, 5), 0.01)
    t, h = ctypes.c_double(0.0), ctypes.c_double(step)
    outs, ins = (ctypes.c_uint * 3)(*out_vrs), (ctypes.c_uint * 3)(*in_vrs)
    n, vals, new = ctypes.c_size_t(3), (ctypes.c_double * 3)(), (ctypes.c_double * 3)(0.5, 1.5, 2.5)
    if fmi3:
        flag, flags, last = ctypes.c_bool(True), [ctypes.c_bool() for _ in range(3)], ctypes.c_double()
        a, b, d, e = (ctypes.byref(x) for x in (*flags, last))
        calls = {"doStep": lambda: do_step(c, t, h, flag, a, b, d, e),
                 "get": lambda: get(c, outs, n, vals, n), "set": lambda: put(c, ins, n, new, n)}
    else:
        flag = ctypes.c_int(1)
        calls = {"doStep": lambda: do_step(c, t, h, flag), "get": lambda: get(c, outs, n, vals),
                 "set": lambda: put(c, ins, n, new)}
    for name, call in calls.items():
        assert call() == 0, name
    if kit is None:
        assert list(vals) == ([1.0, 1.0, 1.0] if c.value else [0.0, 1.0, 2.0]), list(vals)
    return calls


def _kit(name, tmp):
    """``{label: calls}`` of the slave kit's ``name`` in both editions (built into build/fmus
    as ``cosim build`` does), on its first three Real outputs and inputs, h its default step."""
    from fmpy import read_model_description

    from cosim.fmubuild.build import FMI3_FOLDER, build_all

    fmu_dir = ROOT / "build" / "fmus"
    build_all(fmu_dir, editions=("2.0", "3.0"))
    out, kept = {}, []
    for fmi3, path in ((False, fmu_dir / f"{name}.fmu"), (True, fmu_dir / FMI3_FOLDER / f"{name}.fmu")):
        md = read_model_description(str(path))
        real = [v for v in md.modelVariables if v.type in ("Real", "Float64") and not v.dimensions]
        vrs = [[v.valueReference for v in real if v.causality == causality][:3] for causality in ("output", "input")]
        if min(map(len, vrs)) < 3:
            sys.exit(f"--kit {name}: expected at least 3 Real outputs and 3 Real inputs")
        fns, fmu = _fmu(path, tmp, f"kit{int(fmi3)}", fmi3=fmi3)
        label = f"{name} (kit), FMI {'3.0' if fmi3 else '2.0'}"
        out[label] = _calls(fns, ctypes.c_void_p(fmu.component), fmi3, (*vrs, float(md.defaultExperiment.stepSize)))
        kept.append(fmu)
    return out, kept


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


_COLUMNS = (("doStep", "doStep"), ("get", "get(3)"), ("set", "set(3)"))


def _row(label, values, fmt="10.3f", note=""):
    print(f"{label:44s}" + "".join(f"{v:{fmt}}" for v in values) + note)


def _print(impls, best, args):
    print(f"per call (us), best of {args.repeat} interleaved rounds of {args.calls} calls "
          f"(FMI 2.0: fmi2DoStep, fmi2GetReal, fmi2SetReal; FMI 3.0: fmi3DoStep, fmi3GetFloat64, fmi3SetFloat64)")
    print(f"{'':44s}" + "".join(f"{title:>10s}" for _, title in _COLUMNS))
    for label in impls:
        _row(label, [best[label, k] for k, _ in _COLUMNS])
    for label in impls:
        if not label.startswith("bare"):
            bare = f"bare ctypes call, FMI {label[-3:]}" if "FMI" in label else "bare ctypes call, FMI 2.0"
            _row(f"{label} - bare", [best[label, k] - best[bare, k] for k, _ in _COLUMNS],
                 note="   (target for ours: <= 0.25)" if "adrc" in label else "")
    for ours in (label for label in impls if label.endswith("FMI 3.0") and not label.startswith("bare")):
        two = ours.replace("FMI 3.0", "FMI 2.0")
        _row(f"{ours} / FMI 2.0", [best[ours, k] / best[two, k] for k, _ in _COLUMNS], "10.2f")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=20_000)
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--kit", metavar="CLASS", help="also a slave-kit FMU (e.g. AuvAttitudeController), both editions")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_fmi_calls_") as tmp:
        tmp = Path(tmp)
        stock_fmu, layer_fmu, layer3_fmu = _build(tmp)
        bare, bare3 = _bare(tmp)
        stock_fns, stock = _fmu(stock_fmu, tmp, "stock")
        ours_fns, ours = _fmu(layer_fmu, tmp, "ours")
        ours3_fns, ours3 = _fmu(layer3_fmu, tmp, "ours3", fmi3=True)
        impls = {"bare ctypes call, FMI 2.0": _calls(bare, ctypes.c_void_p(0)),
                 "bare ctypes call, FMI 3.0": _calls(bare3, ctypes.c_void_p(0), fmi3=True),
                 "pythonfmu stock layer": _calls(stock_fns, ctypes.c_void_p(stock.component)),
                 "adrc-cosim layer, FMI 2.0": _calls(ours_fns, ctypes.c_void_p(ours.component)),
                 "adrc-cosim layer, FMI 3.0": _calls(ours3_fns, ctypes.c_void_p(ours3.component), fmi3=True)}
        kit, kept = _kit(args.kit, tmp) if args.kit else ({}, [])
        impls.update(kit)
        best = _best(impls, args.calls, args.repeat)
        _print(impls, best, args)
        sys.stdout.flush()
        for fmu in (ours, ours3, *kept):
            fmu.terminate()
            fmu.freeInstance()


if __name__ == "__main__":
    main()
