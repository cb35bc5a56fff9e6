"""adrc-cosim's FMI 3.0 export layer (cosim/fmubuild/fmi3_export): the FMI 3.0 editions in a C host and
the status of every call, on the call itself, through ctypes.

* The C host ``c_host/fmi3_host.c`` runs every FMI 3.0 edition (three rounds of load, two
  instances and the next FMU alive, init, set/step/get, terminate, free, dlclose; then each
  once more left loaded until exit): exit code 0, with and without ``LD_PRELOAD`` of libpython.
* ``CASES`` is the table of invalid (and a few valid) calls and the status each must return,
  on LinearADRC's FMI 3.0 edition and on ``Probe3``, a pythonfmu3 slave written here (Int32,
  Boolean, String, a Float64 array, a tunable and a fixed parameter, a step that raises, an
  output whose getter raises, a step asking to terminate) built with pythonfmu3 and given our
  layer by :func:`cosim.fmubuild.export_layer.rewrite_fmu`. A refused call logs an error through the
  host's logMessage callback and leaves the instance in the error state.
"""
from __future__ import annotations

import ctypes
import itertools
import math
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

from cosim.fmubuild import export_layer
from cosim.fmubuild.build import FMI3_FOLDER, build_all, discover_slaves

HERE = Path(__file__).parent
HOST_SOURCE = HERE / "c_host" / "fmi3_host.c"
sys.path.insert(0, str(HERE.parent))  # tests/: the c_host helper

OK, WARNING, DISCARD, ERROR, FATAL, NULL = 0, 1, 2, 3, 4, "NULL"
_LOG = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
_CTYPES = {"Float64": ctypes.c_double, "Int32": ctypes.c_int32, "Boolean": ctypes.c_bool, "String": ctypes.c_char_p,
           "Float32": ctypes.c_float, "Int64": ctypes.c_int64, "UInt64": ctypes.c_uint64}
_KEEP = []  # callbacks outlive their instances
_COUNT = itertools.count()


# --- the C host ----------------------------------------------------------------------------

def compile_fmi3_host(dest, cc=None):
    """Compile ``c_host/fmi3_host.c`` into ``dest`` (against the vendored FMI 3.0 headers)."""
    cc = cc or shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise RuntimeError("no C compiler (cc/gcc) on this machine")
    subprocess.run([cc, "-O1", "-g", "-o", str(dest), str(HOST_SOURCE), f"-I{export_layer.SOURCE3.parent}",
                    "-ldl", "-lm"], check=True)
    return Path(dest)


def fmi3_argument(fmu, unzip_dir):
    """Extract ``fmu`` into ``unzip_dir``; the host's argument for it: its first Float64 output,
    and its first Float64 input set to the input's start value (-1: none)."""
    md = read_model_description(str(fmu), validate=False)
    d = extract(str(fmu), unzipdir=str(unzip_dir))
    out = next(v for v in md.modelVariables if v.causality == "output" and v.type == "Float64")
    inp = next((v for v in md.modelVariables if v.causality == "input" and v.type == "Float64"), None)
    h = md.defaultExperiment.stepSize if md.defaultExperiment and md.defaultExperiment.stepSize else 0.01
    return (f"{d}|{md.coSimulation.modelIdentifier}|{md.guid}|{float(h)!r}|{out.valueReference}|"
            f"{inp.valueReference if inp else -1}|{float(inp.start) if inp else 0.0!r}")


@pytest.fixture(scope="module")
def fmi3_dir(fmu_dir):
    """The session's FMU folder with the FMI 3.0 editions built into its ``fmi3/``."""
    build_all(fmu_dir, editions=("3.0",))
    return fmu_dir / FMI3_FOLDER


@pytest.fixture(scope="module")
def fmi3_host(tmp_path_factory):
    return compile_fmi3_host(tmp_path_factory.mktemp("fmi3_host") / "fmi3_host")


def test_every_fmi3_edition_has_our_layer(fmi3_dir):
    names = {s.class_name for s in discover_slaves()}
    for name in names:
        with zipfile.ZipFile(fmi3_dir / f"{name}.fmu") as z:
            assert export_layer.read_marker(z.read(export_layer.MARKER).decode()) == export_layer.LAYER_VERSION3
            binary = z.read(f"binaries/x86_64-linux/{name}.so")
            assert "binaries/x86_64-windows/" + f"{name}.dll" in z.namelist()  # pythonfmu3's, kept
    assert binary == export_layer.compiled_layer(fmi="3.0").path.read_bytes()


@pytest.mark.parametrize("preload", [False, True], ids=["no LD_PRELOAD", "LD_PRELOAD libpython"])
def test_every_fmi3_edition_loaded_freed_and_reloaded_in_a_c_host(preload, fmi3_host, fmi3_dir, tmp_path):
    """Every FMI 3.0 edition: three rounds of dlopen, two instances of it and one of the next
    FMU alive at once, set/step/get, terminate, free, dlclose; then each once more left loaded
    until exit. Exit code 0. Without LD_PRELOAD the layer loads its libpython itself."""
    from c_host import libpython, run_host

    if preload and libpython() is None:
        pytest.skip("this Python has no shared libpython to preload")
    fmus = sorted(fmi3_dir.glob("*.fmu"))
    assert len(fmus) == len(discover_slaves())
    args = [fmi3_argument(f, tmp_path / f.stem) for f in fmus]
    proc = run_host(fmi3_host, args, rounds=3, steps=5, preload=preload)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.split() == ["ok", str(3 * 3 * len(fmus) + len(fmus))]


def test_no_python_symbol_is_linked(fmi3_dir, tmp_path):
    """The Python C-API is resolved at run time: no undefined Py* symbol, every FMI 3.0 function
    defined."""
    with zipfile.ZipFile(fmi3_dir / "LinearADRC.fmu") as z:
        so = tmp_path / "layer.so"
        so.write_bytes(z.read("binaries/x86_64-linux/LinearADRC.so"))
    undefined = subprocess.run(["nm", "-D", "-u", str(so)], capture_output=True, text=True, check=True).stdout
    assert "Py" not in undefined, undefined
    defined = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True).stdout
    header = (export_layer.SOURCE3.parent / "fmi3Functions.h").read_text()
    declared = {line.split()[2].rstrip(";") for line in header.splitlines() if line.startswith("FMI3_Export ")}
    assert len(declared) == 75 and declared <= {line.split()[-1] for line in defined.splitlines()}


# --- a host through ctypes -----------------------------------------------------------------

class Host3:
    """One FMI 3.0 FMU extracted and loaded through ctypes, with a logger that keeps the
    messages; ``c`` is the instance (None when instantiation returned NULL)."""

    def __init__(self, path, tmp, *, token=None, name="x", resources=None, instantiate="fmi3InstantiateCoSimulation"):
        self.md = read_model_description(str(path), validate=False)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.h = float(self.md.defaultExperiment.stepSize) if self.md.defaultExperiment else 0.01
        d = extract(str(path), unzipdir=str(tmp / f"{path.stem}_{next(_COUNT)}"))
        self.lib = ctypes.CDLL(os.path.join(d, "binaries", "x86_64-linux", f"{self.md.coSimulation.modelIdentifier}.so"))
        self.messages = []
        self.cb = _LOG(self._log)
        _KEEP.append(self)
        f = getattr(self.lib, instantiate)
        f.restype = ctypes.c_void_p
        resources = resources or os.path.join(d, "resources") + os.sep  # FMI 3.0: a path, not a URI
        common = [name.encode(), (token or self.md.guid).encode(), resources.encode(),
                  ctypes.c_bool(False), ctypes.c_bool(True)]
        if instantiate == "fmi3InstantiateCoSimulation":
            args = common + [ctypes.c_bool(False), ctypes.c_bool(False), None, ctypes.c_size_t(0), None, self.cb, None]
        elif instantiate == "fmi3InstantiateModelExchange":
            args = common + [None, self.cb]
        else:
            args = common + [None, self.cb, None, None, None]
        self.c = f(*args)

    def _log(self, env, status, category, message):
        self.messages.append((status, message.decode()))

    def errors(self):
        return [m for s, m in self.messages if s >= ERROR]

    def call(self, fn, *args):
        f = getattr(self.lib, fn)
        f.restype = ctypes.c_int
        return f(ctypes.c_void_p(self.c), *args)

    def vr(self, name):
        return self.vars[name].valueReference

    def init(self, start=0.0):
        assert self.call("fmi3EnterInitializationMode", ctypes.c_bool(False), ctypes.c_double(0.0),
                         ctypes.c_double(start), ctypes.c_bool(False), ctypes.c_double(0.0)) == OK, self.messages
        assert self.call("fmi3ExitInitializationMode") == OK, self.messages

    def step(self, t=0.0, h=None):
        """fmi3DoStep: ``(status, eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime)``."""
        flags = [ctypes.c_bool(True) for _ in range(3)]
        last = ctypes.c_double(-1.0)
        st = self.call("fmi3DoStep", ctypes.c_double(t), ctypes.c_double(self.h if h is None else h),
                       ctypes.c_bool(True), *(ctypes.byref(x) for x in flags), ctypes.byref(last))
        return (st, *(x.value for x in flags), last.value)

    def get(self, kind, vrs, n_values=None):
        """fmi3Get<kind>: ``(status, values)``."""
        vrs = [vrs] if isinstance(vrs, int) else list(vrs)
        n = len(vrs) if n_values is None else n_values
        out = (_CTYPES[kind] * max(n, 1))()
        st = self.call(f"fmi3Get{kind}", (ctypes.c_uint32 * max(len(vrs), 1))(*vrs), ctypes.c_size_t(len(vrs)), out,
                       ctypes.c_size_t(n))
        return st, list(out)[:n]

    def set(self, kind, vrs, values, n_values=None):
        vrs = [vrs] if isinstance(vrs, int) else list(vrs)
        values = list(values) if isinstance(values, (list, tuple)) else [values]
        if kind == "String":
            values = [v.encode() if isinstance(v, str) else v for v in values]
        buf = (_CTYPES[kind] * max(len(values), 1))(*values)
        n = len(values) if n_values is None else n_values
        return self.call(f"fmi3Set{kind}", (ctypes.c_uint32 * max(len(vrs), 1))(*vrs), ctypes.c_size_t(len(vrs)), buf,
                         ctypes.c_size_t(n))

    def free(self):
        if self.c:
            f = self.lib.fmi3FreeInstance
            f.restype = None
            f(ctypes.c_void_p(self.c))
            self.c = None


# --- the probe slave -----------------------------------------------------------------------

_PROBE = '''
import numpy as np
from pythonfmu3 import (Boolean, Dimension, Fmi3Causality, Fmi3Slave, Fmi3Status, Fmi3StepResult, Fmi3Variability,
                        Float64, Int32, String)


class Probe3(Fmi3Slave):
    """Every type through, for the export layer's tests: y = gain * x + limit, k_out = k + 1,
    b_out = not b, s_out = s + "!", total = sum(v); x > 100 raises in do_step, x = -1 asks to
    terminate (Discard), the output `boom` raises when read."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time, self.x, self.gain, self.limit, self.k, self.b, self.s = 0.0, 0.0, 2.0, 1.0, 3, False, "a"
        self.v = np.array([1.0, 2.0, 3.0])
        self.y, self.k_out, self.b_out, self.s_out, self.total = 0.0, 0, False, "", 0.0
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        self.register_variable(Float64("x", causality=Fmi3Causality.input, start=0.0))
        self.register_variable(Float64("gain", causality=Fmi3Causality.parameter, variability=Fmi3Variability.tunable,
                                       start=2.0))
        self.register_variable(Float64("limit", causality=Fmi3Causality.parameter, variability=Fmi3Variability.fixed,
                                       start=1.0))
        self.register_variable(Int32("k", causality=Fmi3Causality.input, variability=Fmi3Variability.discrete, start=3))
        self.register_variable(Boolean("b", causality=Fmi3Causality.input, variability=Fmi3Variability.discrete,
                                       start=False))
        self.register_variable(String("s", causality=Fmi3Causality.input, variability=Fmi3Variability.discrete,
                                      start="a"))
        self.register_variable(Float64("v", causality=Fmi3Causality.input, dimensions=[Dimension(start="3")],
                                       start=self.v, getter=lambda: self.v.tolist(),
                                       setter=lambda v: setattr(self, "v", np.asarray(v, dtype=float))))
        self.register_variable(Float64("y", causality=Fmi3Causality.output))
        self.register_variable(Int32("k_out", causality=Fmi3Causality.output, variability=Fmi3Variability.discrete))
        self.register_variable(Boolean("b_out", causality=Fmi3Causality.output, variability=Fmi3Variability.discrete))
        self.register_variable(String("s_out", causality=Fmi3Causality.output, variability=Fmi3Variability.discrete))
        self.register_variable(Float64("total", causality=Fmi3Causality.output))
        self.register_variable(Float64("boom", causality=Fmi3Causality.output, getter=self._boom))
        self._armed = False

    def _boom(self):
        if self._armed:
            raise RuntimeError("boom cannot be read")
        return 0.0

    def exit_initialization_mode(self):
        self._armed = True

    def do_step(self, current_time, step_size):
        if self.x > 100:
            raise ValueError(f"x = {self.x} is too large")
        if self.x == -1:
            self.log("asked to stop", status=Fmi3Status.warning)
            return Fmi3StepResult(status=Fmi3Status.discard, terminateSimulation=True)
        self.time = current_time + step_size
        self.y, self.k_out, self.b_out, self.s_out = self.gain * self.x + self.limit, self.k + 1, not self.b, self.s + "!"
        self.total = float(np.sum(self.v))
        return True
'''


@pytest.fixture(scope="module")
def probe(tmp_path_factory):
    """Probe3 built with pythonfmu3, its Linux binary replaced by our FMI 3.0 layer."""
    from pythonfmu3.builder import FmuBuilder

    d = tmp_path_factory.mktemp("probe3")
    script = d / "probe3.py"
    script.write_text(_PROBE)
    stock = Path(FmuBuilder.build_FMU(script, dest=d / "stock"))
    return export_layer.rewrite_fmu(stock, d / "Probe3.fmu", export_layer.compiled_layer(fmi="3.0"))


@pytest.fixture
def fmus(fmi3_dir, probe):
    return {"LinearADRC": fmi3_dir / "LinearADRC.fmu", "Probe3": probe}


# --- the table of calls --------------------------------------------------------------------

CASES = {}


def case(name, fmu, expected):
    """Register a row: ``fn(host)`` on a fresh instance of ``fmu`` returns the call's status."""
    def register(fn):
        CASES[name] = (fmu, fn, expected)
        return fn
    return register


@case("GetFloat64 on an Int32", "LinearADRC", ERROR)
def _(h):
    h.init()
    return h.get("Float64", h.vr("order"))[0]


@case("GetInt32 on a Float64", "LinearADRC", ERROR)
def _(h):
    h.init()
    return h.get("Int32", h.vr("u"))[0]


@case("GetBoolean on a Float64", "Probe3", ERROR)
def _(h):
    h.init()
    return h.get("Boolean", h.vr("y"))[0]


@case("GetString on an Int32", "Probe3", ERROR)
def _(h):
    h.init()
    return h.get("String", h.vr("k"))[0]


@case("GetFloat32 on a Float64 (no Float32 variable exists)", "Probe3", ERROR)
def _(h):
    h.init()
    return h.get("Float32", h.vr("y"))[0]


@case("GetFloat64 of an unknown value reference", "LinearADRC", ERROR)
def _(h):
    h.init()
    return h.get("Float64", 987654)[0]


@case("SetFloat64 of an unknown value reference", "LinearADRC", ERROR)
def _(h):
    return h.set("Float64", 987654, 1.0)


@case("SetFloat64 on an output", "LinearADRC", ERROR)
def _(h):
    h.init()
    return h.set("Float64", h.vr("u"), 1.0)


@case("SetFloat64 on the independent variable time", "LinearADRC", ERROR)
def _(h):
    return h.set("Float64", h.vr("time"), 1.0)


@case("SetBoolean on an output", "Probe3", ERROR)
def _(h):
    h.init()
    return h.set("Boolean", h.vr("b_out"), True)


@case("SetFloat64 NaN", "LinearADRC", ERROR)
def _(h):
    h.init()
    return h.set("Float64", h.vr("r"), math.nan)


@case("SetFloat64 +inf", "LinearADRC", ERROR)
def _(h):
    return h.set("Float64", h.vr("r"), math.inf)


@case("SetFloat64 -inf in an array element", "Probe3", ERROR)
def _(h):
    return h.set("Float64", h.vr("v"), [1.0, -math.inf, 3.0])


@case("SetFloat64 on a fixed parameter after initialisation", "LinearADRC", ERROR)
def _(h):  # Ts: b0 and the other gains are tunable (retuned by events, issue 21)
    h.init()
    return h.set("Float64", h.vr("Ts"), 0.002)


@case("SetInt32 on a fixed parameter after initialisation", "LinearADRC", ERROR)
def _(h):
    h.init()
    return h.set("Int32", h.vr("order"), 1)


@case("SetFloat64 on a fixed parameter before initialisation", "LinearADRC", OK)
def _(h):
    return h.set("Float64", h.vr("Ts"), 0.002)


@case("SetFloat64 on a fixed parameter in initialisation mode", "Probe3", OK)
def _(h):
    h.call("fmi3EnterInitializationMode", ctypes.c_bool(False), ctypes.c_double(0), ctypes.c_double(0),
           ctypes.c_bool(False), ctypes.c_double(0))
    return h.set("Float64", h.vr("limit"), 5.0)


@case("SetFloat64 on a tunable parameter in step mode", "Probe3", OK)
def _(h):
    h.init()
    return h.set("Float64", h.vr("gain"), 3.0)


@case("GetFloat64 with nValues larger than the variables' values", "LinearADRC", ERROR)
def _(h):
    h.init()
    return h.get("Float64", h.vr("u"), n_values=2)[0]


@case("SetFloat64 of a 3-element array with 2 values", "Probe3", ERROR)
def _(h):
    return h.set("Float64", h.vr("v"), [1.0, 2.0])


@case("SetFloat64 of a 3-element array with 3 values", "Probe3", OK)
def _(h):
    return h.set("Float64", h.vr("v"), [1.0, 2.0, 4.0])


@case("GetFloat64 of a 3-element array with 1 value", "Probe3", ERROR)
def _(h):
    h.init()
    return h.get("Float64", h.vr("v"), n_values=1)[0]


@case("GetInt32 of no value references", "LinearADRC", OK)
def _(h):
    h.init()
    return h.get("Int32", [], n_values=0)[0]


@case("GetFloat64 before initialisation", "LinearADRC", ERROR)
def _(h):
    return h.get("Float64", h.vr("u"))[0]


@case("GetFloat64 after Terminate", "LinearADRC", OK)
def _(h):
    h.init()
    assert h.step()[0] == OK and h.call("fmi3Terminate") == OK
    return h.get("Float64", h.vr("u"))[0]


@case("SetFloat64 on an input after Terminate", "LinearADRC", ERROR)
def _(h):
    h.init()
    h.call("fmi3Terminate")
    return h.set("Float64", h.vr("r"), 1.0)


@case("DoStep before initialisation", "LinearADRC", ERROR)
def _(h):
    return h.step()[0]


@case("DoStep in initialisation mode", "LinearADRC", ERROR)
def _(h):
    h.call("fmi3EnterInitializationMode", ctypes.c_bool(False), ctypes.c_double(0), ctypes.c_double(0),
           ctypes.c_bool(False), ctypes.c_double(0))
    return h.step()[0]


@case("DoStep after Terminate", "LinearADRC", ERROR)
def _(h):
    h.init()
    h.call("fmi3Terminate")
    return h.step()[0]


for _h in (0.0, -0.001, math.nan, math.inf):
    case(f"DoStep with step size {_h}", "LinearADRC", ERROR)(lambda h, _h=_h: (h.init(), h.step(h=_h)[0])[1])


@case("DoStep in step mode: OK, no flags, lastSuccessfulTime at the end", "LinearADRC", OK)
def _(h):
    h.init()
    st, event, terminate, early, last = h.step(0.0, 0.001)
    assert (event, terminate, early, last) == (False, False, False, 0.001)
    return st


@case("EnterInitializationMode twice", "LinearADRC", ERROR)
def _(h):
    args = (ctypes.c_bool(False), ctypes.c_double(0), ctypes.c_double(0), ctypes.c_bool(False), ctypes.c_double(0))
    h.call("fmi3EnterInitializationMode", *args)
    return h.call("fmi3EnterInitializationMode", *args)


@case("ExitInitializationMode without Enter", "LinearADRC", ERROR)
def _(h):
    return h.call("fmi3ExitInitializationMode")


@case("EnterInitializationMode with a stop time before the start", "LinearADRC", ERROR)
def _(h):
    return h.call("fmi3EnterInitializationMode", ctypes.c_bool(False), ctypes.c_double(0), ctypes.c_double(1.0),
                  ctypes.c_bool(True), ctypes.c_double(0.5))


@case("Terminate before initialisation", "LinearADRC", ERROR)
def _(h):
    return h.call("fmi3Terminate")


@case("Terminate twice", "LinearADRC", ERROR)
def _(h):
    h.init()
    h.call("fmi3Terminate")
    return h.call("fmi3Terminate")


@case("after an error: DoStep", "LinearADRC", ERROR)
def _(h):
    h.init()
    h.set("Float64", h.vr("u"), 1.0)  # refused: the error state
    return h.step()[0]


@case("after an error: GetFloat64 (for diagnostics)", "LinearADRC", OK)
def _(h):
    h.init()
    h.set("Float64", h.vr("u"), 1.0)
    h.messages.clear()
    return h.get("Float64", h.vr("u"))[0]


@case("after an error: Terminate is accepted", "LinearADRC", OK)
def _(h):
    h.init()
    h.set("Float64", h.vr("u"), 1.0)
    h.messages.clear()
    return h.call("fmi3Terminate")


@case("after an error: Reset, then a full run", "LinearADRC", OK)
def _(h):
    h.init()
    h.set("Float64", h.vr("u"), 1.0)
    h.messages.clear()
    assert h.call("fmi3Reset") == OK
    h.init()
    assert h.set("Float64", h.vr("r"), 1.0) == OK
    assert h.step(0.0, 0.001)[0] == OK
    return h.call("fmi3Terminate")


@case("a Python exception in do_step: Error (not Fatal), its text logged", "Probe3", ERROR)
def _(h):
    h.init()
    h.set("Float64", h.vr("x"), 500.0)
    st = h.step()[0]
    assert any("fmi3DoStep" in m and "ValueError" in m and "too large" in m for m in h.errors()), h.messages
    return st


@case("a Python exception in a getter: Error (not Fatal), its text logged", "Probe3", ERROR)
def _(h):
    h.init()
    st = h.get("Float64", h.vr("boom"))[0]
    assert any("RuntimeError: boom cannot be read" in m for m in h.errors()), h.messages
    return st


@case("a step asking to terminate: Discard, terminateSimulation, the slave's warning logged", "Probe3", DISCARD)
def _(h):
    h.init()
    h.set("Float64", h.vr("x"), -1.0)
    st, event, terminate, early, last = h.step(0.0, 0.01)
    assert (event, terminate, early, last) == (False, True, False, 0.0)
    assert (WARNING, "asked to stop") in h.messages
    return st


@case("a bad parameter: DoStep Discard, the slave's message logged", "LinearADRC", DISCARD)
def _(h):
    assert h.set("Int32", h.vr("order"), 5) == OK
    h.init()
    st = h.step(0.0, 0.001)[0]
    assert any("bad parameter" in m for m in h.errors()), h.messages
    h.messages.clear()  # the slave's own error messages are not a refusal
    return st


@case("every type through: Int32, Boolean, String, Float64 array", "Probe3", OK)
def _(h):
    assert h.set("Int32", h.vr("k"), 41) == OK and h.set("Boolean", h.vr("b"), True) == OK
    assert h.set("String", h.vr("s"), "hi") == OK and h.set("Float64", h.vr("v"), [1.0, 2.0, 4.5]) == OK
    h.init()
    assert h.set("Float64", h.vr("x"), 3.0) == OK
    assert h.step(0.0, 0.01)[0] == OK
    assert h.get("Int32", h.vr("k_out")) == (OK, [42]) and h.get("Boolean", h.vr("b_out")) == (OK, [False])
    assert h.get("Float64", [h.vr("y"), h.vr("total")]) == (OK, [7.0, 7.5])
    assert h.get("Float64", h.vr("v"), n_values=3) == (OK, [1.0, 2.0, 4.5])
    st, values = h.get("String", h.vr("s_out"))
    assert values == [b"hi!"]
    return st


@case("SetString with a NULL string", "Probe3", ERROR)
def _(h):
    return h.set("String", h.vr("s"), [None])


@case("GetFMUState without the capability", "Probe3", ERROR)
def _(h):
    state = ctypes.c_void_p()
    return h.call("fmi3GetFMUState", ctypes.byref(state))


@case("FMU state: get, step, set, step again gives the same output", "LinearADRC", OK)
def _(h):
    h.init()
    h.set("Float64", h.vr("r"), 1.0)
    state = ctypes.c_void_p()
    assert h.call("fmi3GetFMUState", ctypes.byref(state)) == OK
    first = [(h.step(k * 0.001, 0.001)[0], h.get("Float64", h.vr("u"))[1]) for k in range(3)]
    assert h.call("fmi3SetFMUState", state) == OK
    again = [(h.step(k * 0.001, 0.001)[0], h.get("Float64", h.vr("u"))[1]) for k in range(3)]
    assert again == first and first[0][1] != first[-1][1]
    return h.call("fmi3FreeFMUState", ctypes.byref(state))


@case("FMU state: serialised and deserialised", "LinearADRC", OK)
def _(h):
    h.init()
    h.set("Float64", h.vr("r"), 1.0)
    h.step(0.0, 0.001)
    state, size = ctypes.c_void_p(), ctypes.c_size_t()
    assert h.call("fmi3GetFMUState", ctypes.byref(state)) == OK
    assert h.call("fmi3SerializedFMUStateSize", state, ctypes.byref(size)) == OK and size.value > 1
    buf = (ctypes.c_uint8 * size.value)()
    assert h.call("fmi3SerializeFMUState", state, buf, size) == OK
    u0 = [h.step(0.001 * k, 0.001) and h.get("Float64", h.vr("u"))[1] for k in (1, 2)]
    copy = ctypes.c_void_p()
    assert h.call("fmi3DeserializeFMUState", buf, size, ctypes.byref(copy)) == OK
    assert h.call("fmi3SetFMUState", copy) == OK
    u1 = [h.step(0.001 * k, 0.001) and h.get("Float64", h.vr("u"))[1] for k in (1, 2)]
    assert u0 == u1
    h.call("fmi3FreeFMUState", ctypes.byref(copy))
    return h.call("fmi3FreeFMUState", ctypes.byref(state))


@case("SerializeFMUState into a buffer too small", "LinearADRC", ERROR)
def _(h):
    h.init()
    state, size = ctypes.c_void_p(), ctypes.c_size_t()
    h.call("fmi3GetFMUState", ctypes.byref(state))
    h.call("fmi3SerializedFMUStateSize", state, ctypes.byref(size))
    buf = (ctypes.c_uint8 * 4)()
    return h.call("fmi3SerializeFMUState", state, buf, ctypes.c_size_t(4))


for _name, _args in {"fmi3EnterEventMode": (), "fmi3EnterStepMode": (), "fmi3EnterConfigurationMode": (),
                     "fmi3EnterContinuousTimeMode": (), "fmi3SetTime": (ctypes.c_double(0.0),),
                     "fmi3EvaluateDiscreteStates": ()}.items():
    case(f"{_name} (not provided)", "LinearADRC", ERROR)(
        lambda h, _name=_name, _args=_args: (h.init(), h.call(_name, *_args))[1])


@case("fmi3GetOutputDerivatives (not provided)", "LinearADRC", ERROR)
def _(h):
    h.init()
    vr, order, out = (ctypes.c_uint32 * 1)(h.vr("u")), (ctypes.c_int32 * 1)(1), (ctypes.c_double * 1)()
    return h.call("fmi3GetOutputDerivatives", vr, ctypes.c_size_t(1), order, out, ctypes.c_size_t(1))


@case("fmi3GetDirectionalDerivative (not provided)", "LinearADRC", ERROR)
def _(h):
    h.init()
    u, k = (ctypes.c_uint32 * 1)(h.vr("u")), (ctypes.c_uint32 * 1)(h.vr("r"))
    seed, out = (ctypes.c_double * 1)(1.0), (ctypes.c_double * 1)()
    return h.call("fmi3GetDirectionalDerivative", u, ctypes.c_size_t(1), k, ctypes.c_size_t(1), seed,
                  ctypes.c_size_t(1), out, ctypes.c_size_t(1))


@case("fmi3GetClock (no clocks)", "LinearADRC", ERROR)
def _(h):
    h.init()
    return h.call("fmi3GetClock", (ctypes.c_uint32 * 1)(0), ctypes.c_size_t(1), (ctypes.c_bool * 1)())


@case("fmi3GetNumberOfContinuousStates (model exchange)", "LinearADRC", ERROR)
def _(h):
    n = ctypes.c_size_t()
    return h.call("fmi3GetNumberOfContinuousStates", ctypes.byref(n))


def _applied(name, fmus, tmp):
    fmu, fn, expected = CASES[name]
    host = Host3(fmus[fmu], tmp)
    assert host.c, host.messages
    try:
        return fn(host), expected, host
    finally:
        host.free()


@pytest.mark.parametrize("name", list(CASES))
def test_each_call_returns_its_status(name, fmus, tmp_path):
    status, expected, host = _applied(name, fmus, tmp_path)
    assert status == expected, (name, status, host.messages)
    if expected == ERROR:
        assert host.errors(), name  # logged through the host's callback
    else:
        assert not host.errors(), (name, host.errors())


@pytest.mark.parametrize("how", ["wrong instantiation token", "empty instance name", "resource path not a folder",
                                 "fmi3InstantiateModelExchange", "fmi3InstantiateScheduledExecution"])
def test_a_bad_instantiate_returns_null_with_a_message(how, fmus, tmp_path):
    kw = {"wrong instantiation token": {"token": "{not-this-fmu}"}, "empty instance name": {"name": ""},
          "resource path not a folder": {"resources": "/no/such/folder/resources/"},
          "fmi3InstantiateModelExchange": {"instantiate": how},
          "fmi3InstantiateScheduledExecution": {"instantiate": how}}[how]
    host = Host3(fmus["LinearADRC"], tmp_path, **kw)
    assert not host.c
    assert host.errors(), how


def test_without_a_compiler_the_fmi3_build_keeps_the_stock_binary_and_says_so(tmp_path, monkeypatch):
    import json

    import pythonfmu3

    stock_so = (Path(pythonfmu3.__file__).parent / "resources" / "binaries" / "x86_64-linux"
                / "libpythonfmu-export.so").read_bytes()
    stock = export_layer.stock_name("3.0")
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    lines = []
    built = build_all(tmp_path / "fmus", log=lines.append, editions=("3.0",))
    assert any("no C compiler" in line and stock in line for line in lines), lines
    manifest = json.loads((tmp_path / "fmus" / FMI3_FOLDER / "manifest.json").read_text())["fmus"]
    for name, path, _ in built:
        assert manifest[name]["export_layer"] == stock and manifest[name]["export_layer_key"] == stock
        assert export_layer.layer_of_fmu(path) == stock
        with zipfile.ZipFile(path) as z:
            assert z.read(f"binaries/x86_64-linux/{name}.so") == stock_so, name
    monkeypatch.delenv("CC")  # a compiler again: every FMI 3.0 edition is rebuilt with our layer
    lines.clear()
    rebuilt = build_all(tmp_path / "fmus", log=lines.append, editions=("3.0",))
    assert all(again for _, _, again in rebuilt)
    assert any("the export layer changed" in line for line in lines), lines
    assert all(export_layer.layer_of_fmu(path) == export_layer.LAYER_VERSION3 for _, path, _ in rebuilt)
    assert not any(again for _, _, again in build_all(tmp_path / "fmus", editions=("3.0",)))  # then up to date
