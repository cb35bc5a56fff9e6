"""adrc-cosim's FMI 2.0 export layer (cosim/fmubuild/fmi2_export): the status of every call, on the
call itself, through ctypes against the built FMUs.

``CASES`` is the table of invalid (and a few valid) calls and the status each must return;
a refused call logs an error through the host's logger and leaves the instance in the
error state, where only fmi2Terminate, fmi2Reset and fmi2FreeInstance are accepted. The
FaultInjector test slave (pythonfmu alone, no guard) gives a Python exception and a
``do_step`` returning False.
"""
from __future__ import annotations

import ctypes
import math
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import (FMU2Slave, calloc, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, free)

from conftest import AUV_CONNECTIONS
from cosim.fmubuild import export_layer

HERE = Path(__file__).parent
OK, DISCARD, ERROR = 0, 2, 3
_KEEP = []  # callbacks outlive their instances


class Host:
    """One FMU extracted and loaded through ctypes, with a logger that keeps the messages."""

    def __init__(self, path, tmp):
        self.md = read_model_description(str(path), validate=False)
        self.unzip = extract(str(path), unzipdir=str(tmp / path.stem))
        self.messages = []
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.cb = cb
        _KEEP.append(self)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="x")
        self.dll = self.fmu.dll
        self.c = None

    def _log(self, env, name, status, category, message):
        self.messages.append((status, category.decode(), message.decode()))

    def instantiate(self, guid=None, kind=1):
        uri = Path(self.unzip, "resources").as_uri().encode()
        f = self.dll.fmi2Instantiate
        f.restype = ctypes.c_void_p
        f.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_void_p,
                      ctypes.c_int, ctypes.c_int]
        self.c = f(b"x", kind, (guid or self.md.guid).encode(), uri, ctypes.addressof(self.cb), 0, 1)
        return self.c

    def call(self, name, *args):
        return getattr(self.dll, name)(ctypes.c_void_p(self.c), *args)

    def init(self):
        assert self.call("fmi2SetupExperiment", 0, ctypes.c_double(0), ctypes.c_double(0), 0,
                         ctypes.c_double(0)) == OK
        assert self.call("fmi2EnterInitializationMode") == OK
        assert self.call("fmi2ExitInitializationMode") == OK

    def step(self, h=None, t=0.0):
        h = self.md.defaultExperiment.stepSize if h is None else h
        return self.call("fmi2DoStep", ctypes.c_double(t), ctypes.c_double(float(h)), 1)

    def set_real(self, vr, value):
        return self.call("fmi2SetReal", (ctypes.c_uint * 1)(vr), ctypes.c_size_t(1), (ctypes.c_double * 1)(value))

    def get(self, kind, vr):
        ctype = ctypes.c_double if kind == "Real" else ctypes.c_int
        out = (ctype * 1)()
        return self.call(f"fmi2Get{kind}", (ctypes.c_uint * 1)(vr), ctypes.c_size_t(1), out), out[0]

    def var(self, causality, type_="Real", variability=None):
        return next((v for v in self.md.modelVariables if v.causality == causality and v.type == type_
                     and (variability is None or v.variability == variability)), None)

    def errors(self):
        return [m for s, _, m in self.messages if s >= ERROR]

    def free(self):
        if self.c:
            self.dll.fmi2FreeInstance(ctypes.c_void_p(self.c))
            self.c = None


CASES = {}


def case(name, expected):
    """Register a call of the table: ``fn(host)`` returns its status, or None when the FMU
    has no variable for it."""
    def register(fn):
        CASES[name] = (fn, expected)
        return fn
    return register


@case("fmi2SetReal on an output", ERROR)
def _(h):
    h.init()
    return h.set_real(h.var("output").valueReference, 1.0)


@case("fmi2SetReal on an unknown value reference", ERROR)
def _(h):
    h.init()
    return h.set_real(987654, 1.0)


@case("fmi2SetReal on a fixed parameter after initialisation", ERROR)
def _(h):
    v = h.var("parameter", variability="fixed")
    if v is None:
        return None
    h.init()
    return h.set_real(v.valueReference, float(v.start))


@case("fmi2SetReal on a fixed parameter before initialisation", OK)
def _(h):
    v = h.var("parameter", variability="fixed")
    return None if v is None else h.set_real(v.valueReference, float(v.start))


@case("fmi2SetReal of a NaN", ERROR)
def _(h):
    v = h.var("input")
    if v is None:
        return None
    h.init()
    return h.set_real(v.valueReference, math.nan)


@case("fmi2SetReal of an infinity", ERROR)
def _(h):
    v = h.var("input")
    if v is None:
        return None
    h.init()
    return h.set_real(v.valueReference, -math.inf)


@case("fmi2GetInteger on a Real", ERROR)
def _(h):
    h.init()
    return h.get("Integer", h.var("output").valueReference)[0]


@case("fmi2GetReal on a Boolean", ERROR)
def _(h):
    v = h.var("input", "Boolean") or h.var("parameter", "Boolean")
    if v is None:
        return None
    h.init()
    return h.get("Real", v.valueReference)[0]


@case("fmi2GetReal before initialisation", ERROR)
def _(h):
    return h.get("Real", h.var("output").valueReference)[0]


@case("fmi2DoStep before initialisation", ERROR)
def _(h):
    return h.step()


@case("fmi2DoStep in initialisation mode", ERROR)
def _(h):
    h.call("fmi2EnterInitializationMode")
    return h.step()


@case("fmi2DoStep after fmi2Terminate", ERROR)
def _(h):
    h.init()
    assert h.call("fmi2Terminate") == OK
    return h.step()


@case("fmi2DoStep with a zero step", ERROR)
def _(h):
    h.init()
    return h.step(0.0)


@case("fmi2DoStep with a negative step", ERROR)
def _(h):
    h.init()
    return h.step(-0.01)


@case("fmi2DoStep with a NaN step", ERROR)
def _(h):
    h.init()
    return h.step(math.nan)


@case("fmi2EnterInitializationMode twice", ERROR)
def _(h):
    assert h.call("fmi2EnterInitializationMode") == OK
    return h.call("fmi2EnterInitializationMode")


@case("fmi2ExitInitializationMode without fmi2EnterInitializationMode", ERROR)
def _(h):
    return h.call("fmi2ExitInitializationMode")


@case("fmi2SetupExperiment after initialisation", ERROR)
def _(h):
    h.init()
    return h.call("fmi2SetupExperiment", 0, ctypes.c_double(0), ctypes.c_double(0), 0, ctypes.c_double(0))


@case("fmi2Terminate before initialisation", ERROR)
def _(h):
    return h.call("fmi2Terminate")


@case("fmi2Terminate twice", ERROR)
def _(h):
    h.init()
    assert h.call("fmi2Terminate") == OK
    return h.call("fmi2Terminate")


@case("fmi2SetReal on an input after fmi2Terminate", ERROR)
def _(h):
    v = h.var("input")
    if v is None:
        return None
    h.init()
    assert h.call("fmi2Terminate") == OK
    return h.set_real(v.valueReference, 0.0)


@case("fmi2GetReal after fmi2Terminate", OK)
def _(h):
    h.init()
    assert h.step() == OK
    assert h.call("fmi2Terminate") == OK
    status, value = h.get("Real", h.var("output").valueReference)
    assert math.isfinite(value)
    return status


@case("fmi2GetReal after an error (a refused fmi2SetReal)", ERROR)
def _(h):
    h.init()
    assert h.set_real(987654, 1.0) == ERROR
    return h.get("Real", h.var("output").valueReference)[0]


@case("fmi2DoStep after an error", ERROR)
def _(h):
    h.init()
    assert h.set_real(987654, 1.0) == ERROR
    return h.step()


@case("fmi2Terminate after an error", OK)
def _(h):
    h.init()
    assert h.set_real(987654, 1.0) == ERROR
    h.messages.clear()
    return h.call("fmi2Terminate")


@case("fmi2Reset after an error, then a full run", OK)
def _(h):
    h.init()
    assert h.set_real(987654, 1.0) == ERROR
    h.messages.clear()
    assert h.call("fmi2Reset") == OK
    h.init()
    return h.step()


@case("fmi2GetRealStatus(fmi2LastSuccessfulTime) after a step", OK)
def _(h):
    h.init()
    assert h.step(t=0.5) == OK
    out = ctypes.c_double()
    status = h.call("fmi2GetRealStatus", 2, ctypes.byref(out))  # 2: fmi2LastSuccessfulTime
    assert out.value == 0.5 + float(h.md.defaultExperiment.stepSize)
    return status


@case("fmi2GetStatus (no status kind is provided)", DISCARD)
def _(h):
    h.init()
    h.messages.clear()
    status = h.call("fmi2GetStatus", 0, ctypes.byref(ctypes.c_int()))
    assert [s for s, _, _ in h.messages] == [1]  # a warning says why
    h.messages.clear()
    return status


@case("fmi2CancelStep", ERROR)
def _(h):
    h.init()
    return h.call("fmi2CancelStep")


@case("fmi2GetDirectionalDerivative", ERROR)
def _(h):
    h.init()
    vr = (ctypes.c_uint * 1)(h.var("output").valueReference)
    out = (ctypes.c_double * 1)()
    return h.call("fmi2GetDirectionalDerivative", vr, ctypes.c_size_t(1), vr, ctypes.c_size_t(1), out, out)


@pytest.fixture
def hosts_dir(tmp_path):
    """A folder of its own per test: an FMU is never extracted over a library still loaded
    (the layer stays mapped after dlclose: -z nodelete)."""
    return tmp_path


def _built_with_layer(fmu_dir):
    fmus = sorted(fmu_dir.glob("*.fmu"))
    for path in fmus:
        with zipfile.ZipFile(path) as z:
            marker = z.read(export_layer.MARKER).decode()
        assert export_layer.read_marker(marker) == export_layer.LAYER_VERSION, path.name
    return fmus


@pytest.mark.parametrize("name", list(CASES))
def test_each_call_returns_its_status(name, fmu_dir, hosts_dir):
    fn, expected = CASES[name]
    applied = 0
    for path in _built_with_layer(fmu_dir):
        host = Host(path, hosts_dir)
        assert host.instantiate(), path.name
        try:
            status = fn(host)
        finally:
            host.free()
        if status is None:
            continue
        applied += 1
        assert status == expected, (path.name, name, status, host.messages)
        if expected == ERROR:
            assert host.errors(), (path.name, name)  # logged through the host's callback
        else:
            assert not host.errors(), (path.name, name, host.errors())
    assert applied, f"no FMU has a variable for: {name}"


@pytest.mark.parametrize("bad", ["wrong GUID", "model exchange"])
def test_a_bad_instantiate_returns_null_with_a_message(bad, fmu_dir, hosts_dir):
    for path in _built_with_layer(fmu_dir):
        host = Host(path, hosts_dir)
        c = host.instantiate(guid="{00000000-0000-0000-0000-000000000000}") if bad == "wrong GUID" \
            else host.instantiate(kind=0)
        assert not c, path.name
        assert host.errors(), path.name


def test_a_refused_set_changes_nothing(fmu_dir, hosts_dir):
    """A setReal with one bad entry applies none of them: after fmi2Reset the input has its
    start value; a good setReal is read back exactly."""
    for path in _built_with_layer(fmu_dir):
        host = Host(path, hosts_dir)
        ins = [v for v in host.md.modelVariables if v.causality == "input" and v.type == "Real"]
        if len(ins) < 2:
            continue
        host.instantiate()
        try:
            vrs = (ctypes.c_uint * 2)(ins[1].valueReference, ins[0].valueReference)
            assert host.call("fmi2SetReal", vrs, ctypes.c_size_t(2), (ctypes.c_double * 2)(0.125, math.nan)) == ERROR
            assert host.call("fmi2Reset") == OK
            assert host.call("fmi2EnterInitializationMode") == OK
            assert host.get("Real", ins[1].valueReference) == (OK, float(ins[1].start or 0.0))
            assert host.call("fmi2SetReal", vrs, ctypes.c_size_t(2), (ctypes.c_double * 2)(0.125, -0.375)) == OK
            assert host.get("Real", ins[1].valueReference) == (OK, 0.125)
            assert host.get("Real", ins[0].valueReference) == (OK, -0.375)
        finally:
            host.free()


@pytest.fixture(scope="module")
def injector(tmp_path_factory):
    """The FaultInjector test slave built by pythonfmu alone (no guard), with our layer."""
    from pythonfmu.builder import FmuBuilder

    d = tmp_path_factory.mktemp("injector")
    stock = FmuBuilder.build_FMU(HERE / "fault_injector_slave.py", dest=d)
    layer = export_layer.compiled_layer()
    assert layer is not None, "no C compiler: the export layer cannot be built"
    return export_layer.rewrite_fmu(stock, d / "FaultInjectorLayer.fmu", layer)


def _injector_host(injector, tmp, mode):
    host = Host(injector, tmp)
    assert host.instantiate()
    v = {x.name: x.valueReference for x in host.md.modelVariables}
    assert host.call("fmi2SetInteger", (ctypes.c_uint * 1)(v["mode"]), ctypes.c_size_t(1), (ctypes.c_int * 1)(mode)) == OK
    host.init()
    return host


def test_a_python_exception_is_fmi2error_with_its_text(injector, tmp_path):
    host = _injector_host(injector, tmp_path, 2)
    try:
        assert host.step(0.1) == ERROR
        assert any("RuntimeError: injected exception" in m for m in host.errors()), host.messages
        assert host.step(0.1, t=0.1) == ERROR  # the error state
        assert host.call("fmi2Terminate") == OK
    finally:
        host.free()


def test_do_step_false_is_fmi2discard_and_logs_are_forwarded(injector, tmp_path):
    host = _injector_host(injector, tmp_path, 1)
    try:
        assert host.step(0.1) == DISCARD
        assert (OK, "logAll", "injected failure") in host.messages
        assert host.get("Real", 0)[0] == OK  # step failed: outputs may be read
        assert host.step(0.1, t=0.1) == ERROR  # but not stepped again
    finally:
        host.free()


def test_no_python_symbol_is_linked(fmu_dir, tmp_path):
    """The layer resolves the Python C-API at run time (see fmi2_python.c): no undefined Py*
    symbol, so dlopen(RTLD_NOW) works in a host without libpython."""
    path = sorted(fmu_dir.glob("*.fmu"))[0]
    md = read_model_description(str(path), validate=False)
    with zipfile.ZipFile(path) as z:
        so = tmp_path / "layer.so"
        so.write_bytes(z.read(f"binaries/linux64/{md.coSimulation.modelIdentifier}.so"))
    undefined = subprocess.run(["nm", "-D", "-u", str(so)], capture_output=True, text=True, check=True).stdout
    assert "Py" not in undefined, undefined
    assert "fmi2DoStep" in subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True,
                                          text=True, check=True).stdout


@pytest.mark.parametrize("call", ["fmi2GetFMUstate", "fmi2SerializedFMUstateSize"])
def test_fmu_state_without_the_capability_is_refused(call, injector, tmp_path):
    """FaultInjector declares neither canGetAndSetFMUstate nor canSerializeFMUstate."""
    host = _injector_host(injector, tmp_path, 0)
    try:
        state = ctypes.c_void_p()
        args = (ctypes.byref(state),) if call == "fmi2GetFMUstate" else (state, ctypes.byref(ctypes.c_size_t()))
        assert host.call(call, *args) == ERROR
        assert any("can" in m and "FMUstate is false" in m for m in host.errors()), host.messages
    finally:
        host.free()


RUN_SCENARIO = """
[experiment]
stop = 0.1
base_step = 0.01

[components.controller]
fmu = "AuvAttitudeController"

[components.plant]
fmu = "AuvPlant"

""" + AUV_CONNECTIONS


def test_run_json_names_each_components_export_layer(fmu_dir, write_scenario, tmp_path):
    import json

    import cosim

    out = tmp_path / "out"
    cosim.run(write_scenario(RUN_SCENARIO), out_dir=out, fmu_dir=fmu_dir)
    run = json.loads((out / "run.json").read_text())
    assert run["export_layer"] == {"controller": export_layer.LAYER_VERSION, "plant": export_layer.LAYER_VERSION}


def test_the_layer_of_an_fmu_file(injector, tmp_path):
    stock = injector.with_name("FaultInjector.fmu")  # pythonfmu's own build of it
    assert export_layer.layer_of_fmu(stock) == export_layer.STOCK
    assert export_layer.layer_of_fmu(injector) == export_layer.LAYER_VERSION
    other = tmp_path / "Other.fmu"
    with zipfile.ZipFile(other, "w") as z:
        z.writestr("modelDescription.xml", '<fmiModelDescription fmiVersion="2.0" generationTool="C"/>')
    assert export_layer.layer_of_fmu(other) is None
    assert export_layer.layer_of_fmu(tmp_path / "missing.fmu") is None


def test_without_a_compiler_the_build_keeps_the_stock_binary_and_says_so(tmp_path, monkeypatch):
    import json

    import pythonfmu

    from cosim.fmubuild.build import build_all

    stock_so = (Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64"
                / "libpythonfmu-export.so").read_bytes()
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    lines = []
    built = build_all(tmp_path / "fmus", log=lines.append)
    assert any("no C compiler" in line and export_layer.STOCK in line for line in lines), lines
    manifest = json.loads((tmp_path / "fmus" / "manifest.json").read_text())["fmus"]
    for name, path, _ in built:
        assert manifest[name]["export_layer"] == export_layer.STOCK
        assert export_layer.layer_of_fmu(path) == export_layer.STOCK
        with zipfile.ZipFile(path) as z:
            assert z.read(f"binaries/linux64/{name}.so") == stock_so, name
    monkeypatch.delenv("CC")  # a compiler again: every FMU is rebuilt with the layer
    lines.clear()
    rebuilt = build_all(tmp_path / "fmus", log=lines.append)
    assert all(again for _, _, again in rebuilt)
    assert any("the export layer changed" in line for line in lines), lines
    assert all(export_layer.layer_of_fmu(path) == export_layer.LAYER_VERSION for _, path, _ in rebuilt)
    win64 = (Path(pythonfmu.__file__).parent / "resources" / "binaries" / "win64" / "pythonfmu-export.dll").read_bytes()
    for name, path, _ in rebuilt:
        with zipfile.ZipFile(path) as z:
            assert z.read(f"binaries/linux64/{name}.so") == export_layer.compiled_layer().path.read_bytes()
            assert z.read(f"binaries/win64/{name}.dll") == win64, name  # the win64 binary stays pythonfmu's


def test_any_host_thread_may_call(fmu_dir, tmp_path):
    """Two instances stepped at once from two threads other than the one that made them
    (each call takes the GIL): both runs equal a run on the main thread."""
    import threading

    path = fmu_dir / "AuvPlant.fmu"

    def run(host, out):
        for k in range(20):
            out.append(host.step(t=k * 0.01))
        out.append(host.get("Real", host.var("output").valueReference))

    hosts = [Host(path, tmp_path / str(i)) for i in range(3)]
    results = [[] for _ in hosts]
    for host in hosts:
        assert host.instantiate()
        host.init()
    try:
        run(hosts[0], results[0])
        threads = [threading.Thread(target=run, args=(h, r)) for h, r in zip(hosts[1:], results[1:])]
        for t in threads:
            t.start()
        for t in threads:
            t.join(60)
        assert results[0][:-1] == [OK] * 20
        assert results[1] == results[0] and results[2] == results[0]
    finally:
        for host in hosts:
            host.free()


def test_the_slave_is_loaded_by_pythonfmus_contract(injector, tmp_path):
    """The module named by resources/slavemodule.txt (here a private name, as the FMUs will
    get), from a resource URI with percent-encoded characters (a space and '%')."""
    private = tmp_path / "Private.fmu"
    with zipfile.ZipFile(injector) as zin, zipfile.ZipFile(private, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info.filename)
            if info.filename == "resources/slavemodule.txt":
                data = b"fault_injector_private_1a2b\n"
            if info.filename == "resources/fault_injector_slave.py":
                info.filename = "resources/fault_injector_private_1a2b.py"
            zout.writestr(info, data)
    folder = tmp_path / "a b%c"
    folder.mkdir()
    host = Host(private, folder)
    assert "%25" in Path(host.unzip, "resources").as_uri() and "%20" in Path(host.unzip, "resources").as_uri()
    try:
        assert host.instantiate(), host.messages
        host.init()
        assert host.step(0.01) == OK
        assert sys.modules["fault_injector_private_1a2b"].FaultInjector.__name__ == "FaultInjector"
    finally:
        host.free()


def test_a_module_without_a_slave_class_is_refused_at_instantiate(injector, tmp_path):
    """pythonfmu's rule: the module defines one deepest Fmi2Slave subclass; without one,
    fmi2Instantiate returns NULL and says why."""
    broken = tmp_path / "Broken.fmu"
    with zipfile.ZipFile(injector) as zin, zipfile.ZipFile(broken, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info.filename)
            if info.filename == "resources/slavemodule.txt":
                data = b"not_a_slave_3f9\n"
            zout.writestr(info, data)
        zout.writestr("resources/not_a_slave_3f9.py", "x = 1\n")
    host = Host(broken, tmp_path)
    assert not host.instantiate()
    assert any("expected one deepest Fmi2Slave subclass" in m and "found none" in m for m in host.errors()), \
        host.messages
