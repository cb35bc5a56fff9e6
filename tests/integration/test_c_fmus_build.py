"""The C test FMUs (``tests/c_fmus.py``, sources in ``tests/integration/c_fmus/``) build,
pass fmpy's validation, and compute what their C sources say: under
``fmpy.simulate_fmu`` and called one FMI function at a time.

What fmpy (0.3.x) does with the statuses, as asserted here:

* ``fmi2Discard`` with ``fmi2Terminated``: ``simulate_fmu`` ends normally, its last row at
  ``fmi2LastSuccessfulTime`` (Terminator).
* ``fmi2Discard`` without ``fmi2Terminated``: ``simulate_fmu`` calls ``fmi2DoStep`` again
  for the same step (a retry without restoring any state); the FMU is in stepFailed and
  refuses it, so fmpy raises with status 3 (Error), not 2. An FMU that accepted the retry
  and discarded again would keep fmpy looping until its ``timeout``.
* ``fmi2Warning``: ignored, the simulation goes on.
* ``fmi2Pending``: raises with status 5, its message says "illegal return code".
* a NaN output is recorded like any value.

And a trap: ``simulate_fmu(logger=...)`` leaves fmpy's native logger proxy (one per
process) pointing at a callback freed when the run returns; the next FMU logging through
fmpy's default callbacks crashes the process. These tests never pass ``logger=``.
"""
from __future__ import annotations

import contextlib
import math
import time
import zipfile

import numpy as np
import pytest

from c_fmus import NAMES, build_c_fmus, c_fmus  # noqa: F401  (c_fmus: the session fixture)

STOP, DT = 1.0, 0.1
TIMES = [j * DT for j in range(11)]


# ---- helpers --------------------------------------------------------------------------


def _simulate(fmu, **kw):
    """fmpy.simulate_fmu over [0, 1] with rows every 0.1.

    Never with simulate_fmu's ``logger=``: fmpy's native logger proxy keeps one logger per
    process, the last one registered, and the callback made for that run is freed when the
    run returns; the next FMU that logs through fmpy's default callbacks then calls freed
    memory (a segmentation fault). So the runs here through fmpy's own instantiation are
    of FMUs that log nothing (without debug logging they log only faults), and the others go
    through :func:`_simulate_logged`, which passes an instance with our callbacks.
    """
    from fmpy import simulate_fmu

    kw.setdefault("stop_time", STOP)
    kw.setdefault("output_interval", DT)
    kw.setdefault("timeout", 30)
    return simulate_fmu(str(fmu), **kw)


class Slave:
    """One instance of a C test FMU, called through fmpy's FMU2Slave, with its log."""

    def __init__(self, fmu, unzip_dir, name="inst", logging_on=True):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import (
            FMU2Slave,
            calloc,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
            free,
        )

        self.md = read_model_description(str(fmu))
        self.var = {v.name: v for v in self.md.modelVariables}
        self.logs = []
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.callbacks = cb
        d = extract(str(fmu), unzipdir=str(unzip_dir))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=d,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=cb, loggingOn=logging_on)

    def _log(self, env, name, status, category, message):
        self.logs.append((status, category.decode(), message.decode()))

    def messages(self, status=None):
        return [m for s, _, m in self.logs if status is None or s == status]

    def vr(self, *names):
        return [self.var[n].valueReference for n in names]

    def init(self, start=0.0, **values):
        """setupExperiment, enterInitializationMode, set ``values``, exitInitializationMode."""
        self.fmu.setupExperiment(startTime=start)
        self.fmu.enterInitializationMode()
        self.set(**values)
        self.fmu.exitInitializationMode()

    def set(self, **values):
        for name, value in values.items():
            t = self.var[name].type
            setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "Enumeration": self.fmu.setInteger,
                      "Boolean": self.fmu.setBoolean, "String": self.fmu.setString}[t]
            setter(self.vr(name), [value])

    def get(self, name):
        t = self.var[name].type
        getter = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger, "Enumeration": self.fmu.getInteger,
                  "Boolean": self.fmu.getBoolean, "String": self.fmu.getString}[t]
        value = getter(self.vr(name))[0]
        if t == "Boolean":
            return bool(value)
        return value.decode() if t == "String" else value


def _simulate_logged(slave, name, logging_on=True, **kw):
    """simulate_fmu on an instance made by ``slave`` (our callbacks, no fmpy proxy):
    ``(result or None, the exception or None, [(status, message)])``."""
    s = slave(name, logging_on=logging_on)
    try:
        res = _simulate(s.fmu.unzipDirectory, model_description=s.md, fmu_instance=s.fmu, **kw)
        exc = None
    except Exception as e:  # noqa: BLE001 (returned to the test)
        res, exc = None, e
    return res, exc, [(st, m) for st, _, m in s.logs
                      if not m.startswith(("fmi2Instantiate:", "fmi2ExitInitializationMode:"))]


@pytest.fixture
def slave(c_fmus, tmp_path):
    """``slave(fmu_name, name=..., logging_on=...)``: a new instance of that C FMU; freed at
    teardown."""
    made = []

    def make(fmu_name, **kw):
        s = Slave(c_fmus[fmu_name], tmp_path / f"{fmu_name}_{len(made)}", **kw)
        made.append(s)
        return s

    yield make
    for s in made:
        s.fmu.freeInstance()


@contextlib.contextmanager
def _raises(status):
    """Expect an fmpy FMICallException with this status."""
    from fmpy.fmi1 import FMICallException

    with pytest.raises(FMICallException) as info:
        yield info
    assert info.value.status == status, str(info.value)


ERROR, DISCARD = 3, 2

# ---- the archives ----------------------------------------------------------------------


def test_archives_hold_the_model_description_and_the_library(c_fmus):
    assert sorted(c_fmus) == sorted(NAMES)
    for name, path in c_fmus.items():
        assert path.name == f"{name}.fmu"
        with zipfile.ZipFile(path) as zf:
            assert zf.namelist() == ["modelDescription.xml", f"binaries/linux64/{name}.so"]


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validation_finds_no_problem(c_fmus, name):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(c_fmus[name])) == []


def test_a_rebuild_is_fast_and_byte_for_byte_the_same(c_fmus, tmp_path):
    t0 = time.perf_counter()
    again = build_c_fmus(tmp_path / "again")
    elapsed = time.perf_counter() - t0
    assert elapsed < 5 * len(NAMES), elapsed  # about 0.2 s each; generous for a loaded machine
    for name in NAMES:
        assert again[name].read_bytes() == c_fmus[name].read_bytes(), name
    assert sorted(p.name for p in (tmp_path / "again").iterdir()) == sorted(f"{n}.fmu" for n in NAMES)


def test_every_variable_reads_with_its_type_and_has_its_declared_start(slave):
    for name in NAMES:
        s = slave(name)
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
        for v in s.md.modelVariables:
            value = s.get(v.name)
            if v.start is not None:
                expected = {"Real": float, "Integer": int, "Enumeration": int, "String": str,
                            "Boolean": lambda x: x == "true"}[v.type](v.start)
                assert value == expected, (name, v.name)
        # value references are unique over all types: one that is not declared is unknown
        top = max(v.valueReference for v in s.md.modelVariables)
        with _raises(ERROR):
            s.fmu.getReal([top + 1])


# ---- Types -------------------------------------------------------------------------------


def test_units_come_from_the_declared_types(c_fmus):
    from fmpy import read_model_description

    md = read_model_description(str(c_fmus["Types"]))
    v = {x.name: x for x in md.modelVariables}
    assert v["u"].unit is None and v["u"].declaredType.name == "Position" and v["u"].declaredType.unit == "m"
    assert v["y"].unit is None and v["y"].declaredType.name == "Velocity" and v["y"].declaredType.unit == "m/s"
    assert v["gain"].unit == "1/s"
    assert {u.name for u in md.unitDefinitions} == {"m", "m/s", "1/s"}
    mode = v["m"].declaredType
    assert mode.type == "Enumeration" and [(i.name, int(i.value)) for i in mode.items] == [
        ("off", 1), ("slow", 2), ("fast", 3)]
    assert v["mode_p"].declaredType is mode and v["m_out"].declaredType is mode
    # the direct feed-through is declared: y and y_int depend on u, count and toggle on no input
    deps = {o.variable.name: sorted(d.name for d in o.dependencies) for o in md.outputs}
    assert deps == {"y": ["u"], "count": [], "k_out": ["k"], "b_out": ["b"], "s_len": ["s"], "m_out": ["m"],
                    "toggle": [], "y_int": ["u"], "s_out": ["s"]}


def _types_expected(j, gain=2.0, offset_i=10, u=1.25, k=3, b=False, s="abc", m=3):
    y = gain * u
    return {"y": y, "count": offset_i + j, "k_out": k + 1, "b_out": not b, "s_len": len(s.encode()),
            "m_out": m, "toggle": j % 2 == 1, "y_int": math.floor(y)}


@pytest.mark.parametrize("values", [
    {},
    {"gain": -3.0, "offset_i": 100, "flag_p": False, "label": "other", "mode_p": 1,
     "u": 1.5, "k": -8, "b": True, "s": "hello world", "m": 1},
], ids=["start values", "set values"])
def test_types_under_simulate_fmu(c_fmus, values):
    res = _simulate(c_fmus["Types"], start_values=values)
    assert list(res["time"]) == pytest.approx(TIMES, abs=1e-12)
    kw = {k: v for k, v in values.items() if k in ("gain", "offset_i", "u", "k", "b", "s", "m")}
    for j in range(len(TIMES)):
        for name, expected in _types_expected(j, **kw).items():
            assert res[name][j] == expected, (j, name)


def test_types_feed_through_in_initialization_mode_and_between_steps(slave):
    s = slave("Types")
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    assert s.get("y") == 2.5
    s.set(u=4.0, k=41, b=True, s="four", m=2)
    assert (s.get("y"), s.get("y_int"), s.get("k_out"), s.get("b_out"), s.get("s_len"), s.get("m_out")) == (
        8.0, 8, 42, False, 4, 2)
    assert (s.get("label"), s.get("flag_p"), s.get("mode_p"), s.get("count"), s.get("toggle")) == (
        "types", True, 2, 10, False)
    assert s.get("s_out") == "four#0"  # s + "#" + steps done
    s.set(gain=0.5, label="relabelled", flag_p=False, mode_p=1)  # fixed: settable until initialized
    assert (s.get("y"), s.get("label"), s.get("flag_p"), s.get("mode_p")) == (2.0, "relabelled", False, 1)
    s.fmu.exitInitializationMode()
    s.set(u=-1.5)  # step mode: the outputs follow the input at once, no step needed
    assert (s.get("y"), s.get("y_int")) == (-0.75, -1)
    s.fmu.doStep(0.0, 0.25)
    s.fmu.doStep(0.25, 0.25)
    s.set(offset_i=-5, mode_p=3)  # tunable parameters: settable between steps
    assert (s.get("count"), s.get("toggle"), s.get("mode_p")) == (-3, False, 3)
    s.fmu.doStep(0.5, 0.5)
    assert (s.get("count"), s.get("toggle")) == (-2, True)
    assert s.messages(ERROR) == []


def test_types_refuses_what_it_must(slave):
    s = slave("Types")
    vr = dict(zip(s.var, (v.valueReference for v in s.var.values())))
    with _raises(ERROR):  # reading before initialization (state instantiated)
        s.fmu.getReal([vr["y"]])
    s.fmu.setupExperiment(startTime=0.0)
    with _raises(ERROR):  # stepping before initialization
        s.fmu.doStep(0.0, 0.1)
    s.fmu.enterInitializationMode()
    n = len(s.messages(ERROR))
    cases = [
        (s.fmu.getReal, [999], "unknown value reference 999"),
        (s.fmu.getString, [999], "unknown value reference 999"),
        (s.fmu.getReal, [vr["k"]], "variable k (value reference 6) is of type Integer"),
        (s.fmu.getInteger, [vr["u"]], "variable u (value reference 5) is of type Real"),
        (s.fmu.getBoolean, [vr["count"]], "variable count (value reference 11) is of type Integer"),
        (s.fmu.getString, [vr["b"]], "variable b (value reference 7) is of type Boolean"),
        (s.fmu.getInteger, [vr["label"]], "variable label (value reference 3) is of type String"),
    ]
    for fn, vrs, text in cases:
        with _raises(ERROR):
            fn(vrs)
        assert text in s.messages(ERROR)[-1], (fn, s.messages(ERROR)[-1])
    for fn, vrs, value, text in [
        (s.fmu.setReal, [vr["y"]], [1.0], "variable y (value reference 10) is an output"),
        (s.fmu.setInteger, [vr["count"]], [1], "is an output"),
        (s.fmu.setBoolean, [vr["toggle"]], [True], "is an output"),
        (s.fmu.setInteger, [vr["m"]], [4], "4 is not allowed for Enumeration variable m"),
        (s.fmu.setInteger, [vr["mode_p"]], [0], "0 is not allowed for Enumeration variable mode_p"),
        (s.fmu.setString, [vr["m"]], ["fast"], "variable m (value reference 9) is of type Enumeration"),
        (s.fmu.setString, [vr["s"]], [None], "NULL string for s"),
        (s.fmu.setReal, [vr["u"], 999], [7.0, 7.0], "unknown value reference 999"),
        (s.fmu.setInteger, [999], [1], "unknown value reference 999"),
    ]:
        with _raises(ERROR):
            fn(vrs, value)
        assert text in s.messages(ERROR)[-1], (text, s.messages(ERROR)[-1])
    assert s.get("u") == 1.25  # nothing of a refused set is applied
    assert len(s.messages(ERROR)) == n + len(cases) + 9
    s.fmu.exitInitializationMode()
    for fn, vrs, value in [(s.fmu.setReal, [vr["gain"]], [1.0]), (s.fmu.setBoolean, [vr["flag_p"]], [False]),
                           (s.fmu.setString, [vr["label"]], ["x"])]:
        with _raises(ERROR):  # fixed parameters after initialization
            fn(vrs, value)
        assert "is a fixed parameter and cannot be set after initialization" in s.messages(ERROR)[-1]
    with _raises(ERROR):
        s.fmu.doStep(0.1, 0.1)  # not where the last step ended (0)
    assert "currentCommunicationPoint 0.10000000000000001 is not where the last step ended" in s.messages(ERROR)[-1]
    for h in (0.0, -0.1):
        with _raises(ERROR):
            s.fmu.doStep(0.0, h)
    with _raises(ERROR):
        s.fmu.cancelStep()  # no step in progress
    with _raises(ERROR):
        s.fmu.enterInitializationMode()
    s.fmu.doStep(0.0, 0.1)  # still usable: refused calls change nothing
    assert s.get("count") == 11


def test_types_unsupported_functions_return_error(slave):
    s = slave("Types")
    s.init()
    vr_u, vr_y = s.vr("u", "y")
    for call in [
        lambda: s.fmu.getFMUstate(),
        lambda: s.fmu.setFMUstate(None),
        lambda: s.fmu.getDirectionalDerivative([vr_y], [vr_u], [1.0]),
        lambda: s.fmu.setRealInputDerivatives([vr_u], [1], [1.0]),
        lambda: s.fmu.getRealOutputDerivatives([vr_y], [1]),
    ]:
        with _raises(ERROR):
            call()
    assert all("not supported by Types" in m for m in s.messages(ERROR))
    assert len(s.messages(ERROR)) == 5
    caps = s.md.coSimulation
    assert not (caps.canGetAndSetFMUstate or caps.canSerializeFMUstate or caps.providesDirectionalDerivative
                or caps.canInterpolateInputs or caps.canRunAsynchronuously)
    assert caps.maxOutputDerivativeOrder == 0


def test_types_reset_gives_the_start_values_again(slave):
    s = slave("Types")
    s.init(u=9.0, s="changed", offset_i=0, gain=1.0)
    for j in range(3):
        s.fmu.doStep(j * 0.1, 0.1)
    assert (s.get("y"), s.get("count"), s.get("s_len"), s.get("toggle")) == (9.0, 3, 7, True)
    assert s.fmu.terminate() == 0 and s.fmu.reset() == 0
    with _raises(ERROR):  # back in state instantiated
        s.fmu.getReal(s.vr("y"))
    s.init(start=5.0)
    assert (s.get("y"), s.get("count"), s.get("s"), s.get("toggle")) == (2.5, 10, "abc", False)
    with _raises(ERROR):
        s.fmu.doStep(0.0, 0.1)  # the new start time is 5
    s.fmu.doStep(5.0, 0.1)
    assert s.get("count") == 11


def test_the_fmi_version_and_platform(slave):
    s = slave("Feedthrough")
    assert s.fmu.getVersion() == "2.0"
    assert s.fmu.getTypesPlatform() == "default"


# ---- Counter -------------------------------------------------------------------------------


@pytest.mark.parametrize("start_n", [None, 7])
def test_counter_counts_its_steps(c_fmus, start_n):
    res = _simulate(c_fmus["Counter"], start_values={} if start_n is None else {"start_n": start_n})
    n0 = start_n or 0
    assert list(res["n"]) == [n0 + j for j in range(11)]
    assert list(res["even"]) == [(n0 + j) % 2 == 0 for j in range(11)]
    assert list(res["t"]) == pytest.approx(TIMES, abs=1e-12)
    assert list(res["t"]) == pytest.approx(list(res["time"]), abs=1e-15)


def test_counter_t_starts_at_the_start_time_and_steps_may_vary(slave):
    s = slave("Counter")
    s.init(start=2.0, start_n=-1)
    assert (s.get("n"), s.get("even"), s.get("t")) == (-1, False, 2.0)
    t = 2.0
    for h in (0.5, 0.125, 1.0):
        s.fmu.doStep(t, h)
        t += h
    assert (s.get("n"), s.get("even"), s.get("t")) == (2, True, 3.625)


def test_debug_logging_only_with_logging_on(slave):
    quiet = slave("Counter", logging_on=False)
    quiet.init()
    quiet.fmu.doStep(0.0, 0.1)
    assert quiet.logs == []  # no debug messages
    with _raises(ERROR):
        quiet.fmu.doStep(0.5, 0.1)
    assert [s for s, _, _ in quiet.logs] == [ERROR]  # errors are always logged
    assert quiet.logs[0][1] == "logStatusError"
    with _raises(ERROR):
        quiet.fmu.setDebugLogging(True, ["logNoSuchThing"])
    assert "unknown log category logNoSuchThing" in quiet.messages(ERROR)[-1]
    quiet.fmu.doStep(0.1, 0.1)
    loud = slave("Counter", name="loud")
    loud.init(start=0.5)
    for t in (0.5, 0.75):
        loud.fmu.doStep(t, 0.25)  # nothing logged per step
    assert loud.logs == [(0, "logEvents", "fmi2Instantiate: instance loud of Counter"),
                         (0, "logEvents", "fmi2ExitInitializationMode: initialized at t=0.5")]
    off = slave("Counter", logging_on=False)
    off.fmu.setDebugLogging(True, ["logEvents"])
    off.init()
    assert off.messages() == ["fmi2ExitInitializationMode: initialized at t=0"]


# ---- Terminator -----------------------------------------------------------------------------


def test_terminator_ends_simulate_fmu_at_t_end(c_fmus, slave):
    from fmpy.fmi2 import fmi2Discard

    res, exc, logs = _simulate_logged(slave, "Terminator")
    assert exc is None
    # fmpy: Discard + Terminated is a normal end; the last row is at fmi2LastSuccessfulTime
    assert list(res["time"]) == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.55], abs=1e-12)
    assert list(res["x"]) == pytest.approx(list(res["time"]), abs=1e-15)
    assert res["x"][-1] == 0.55
    assert [s for s, _ in logs] == [fmi2Discard]
    assert "stopped at t_end=0.55000000000000004, the simulation is terminated" in logs[0][1]


def test_terminator_with_t_end_on_a_communication_point(slave):
    # the step to 0.5 is done; the next is cut at once: fmpy records t=0.5 twice
    res, exc, logs = _simulate_logged(slave, "Terminator", logging_on=False, start_values={"t_end": 0.5})
    assert exc is None and len(logs) == 1
    assert list(res["time"]) == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.5], abs=1e-12)
    assert list(res["x"]) == pytest.approx(list(res["time"]), abs=1e-15)


def test_terminator_statuses(slave):
    from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated

    s = slave("Terminator")
    s.init(t_end=0.3)
    s.fmu.doStep(0.0, 0.25)
    assert s.fmu.getBooleanStatus(fmi2Terminated) is False
    assert s.fmu.getRealStatus(fmi2LastSuccessfulTime) == 0.25
    with _raises(DISCARD):
        s.fmu.doStep(0.25, 0.25)
    assert s.fmu.getBooleanStatus(fmi2Terminated) is True
    assert s.fmu.getRealStatus(fmi2LastSuccessfulTime) == 0.3
    assert s.get("x") == 0.3
    with _raises(ERROR):  # state stepFailed: no more steps
        s.fmu.doStep(0.3, 0.1)
    assert "fmi2DoStep: illegal call in state stepFailed" in s.messages(ERROR)[-1]
    assert s.fmu.terminate() == 0
    assert s.get("x") == 0.3  # still readable when terminated


# ---- Faulty ---------------------------------------------------------------------------------


FAULTY = {  # fail_kind -> (status fmpy raises with or None, the log status, a text of the log)
    0: (None, None, None),
    1: (3, 2, "fail_kind 1: fmi2DoStep from t=0.5 to 0.60000000000000009 (fail_at 0.5) returns fmi2Discard"),
    2: (3, 3, "fail_kind 2: fmi2DoStep from t=0.5 to 0.60000000000000009 (fail_at 0.5) returns fmi2Error"),
    3: (4, 4, "fail_kind 3: fmi2DoStep from t=0.5 to 0.60000000000000009 (fail_at 0.5) returns fmi2Fatal"),
    4: (None, 0, "fail_kind 4: output y is NaN from t=0.60000000000000009 on (fail_at 0.5)"),
    5: (None, 1, "fail_kind 5: fmi2DoStep from t=0.5 to 0.60000000000000009 (fail_at 0.5) returns fmi2Warning"),
    6: (5, 5, "fail_kind 6: fmi2DoStep from t=0.5 to 0.60000000000000009 (fail_at 0.5) returns fmi2Pending"),
}


@pytest.mark.parametrize("kind", sorted(FAULTY))
def test_faulty_under_simulate_fmu(slave, kind):
    from fmpy.fmi1 import FMICallException

    raises, log_status, text = FAULTY[kind]
    res, exc, faults = _simulate_logged(slave, "Faulty", start_values={"fail_kind": kind, "u": 3.0})
    if raises is not None:
        assert isinstance(exc, FMICallException), exc
        assert exc.function == "fmi2DoStep" and exc.status == raises
        if kind == 6:
            assert "illegal return code" in str(exc)  # fmpy has no name for fmi2Pending
    else:
        assert exc is None
        assert list(res["time"]) == pytest.approx(TIMES, abs=1e-12)
        y = np.asarray(res["y"])
        if kind == 4:
            assert list(y[:6]) == [3.0] * 6 and np.isnan(y[6:]).all()
        else:
            assert list(y) == [3.0] * 11
    if kind == 0:
        assert faults == []
    else:
        assert faults[0][0] == log_status and faults[0][1].startswith(text), faults
    if kind == 1:  # fmpy's retry of the discarded step, refused
        assert faults[1:] == [(3, "fmi2DoStep: illegal call in state stepFailed")]
    elif kind in (4, 5):
        assert len(faults) == 1  # logged once


def test_faulty_discard_is_not_a_termination(slave):
    from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated

    s = slave("Faulty")
    s.init(fail_kind=1, fail_at=0.2, u=1.0)
    s.fmu.doStep(0.0, 0.1)
    s.fmu.doStep(0.1, 0.1)  # ends at fail_at: done
    with _raises(DISCARD):
        s.fmu.doStep(0.2, 0.1)
    assert s.fmu.getBooleanStatus(fmi2Terminated) is False
    assert s.fmu.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(0.2, abs=1e-15)
    assert s.get("y") == 1.0
    assert s.fmu.terminate() == 0


def test_faulty_pending_step_never_finishes_and_can_be_canceled(slave):
    from fmpy.fmi2 import fmi2DoStepStatus, fmi2Pending, fmi2PendingStatus, fmi2Terminated

    s = slave("Faulty")
    s.init(fail_kind=6, fail_at=0.0, u=2.0)
    with _raises(fmi2Pending):
        s.fmu.doStep(0.0, 0.1)
    assert s.fmu.getStatus(fmi2DoStepStatus) == fmi2Pending
    assert s.fmu.getStringStatus(fmi2PendingStatus) == (
        "fail_kind 6: the step from t=0 to 0.10000000000000001 is pending and never finishes")
    assert s.fmu.getBooleanStatus(fmi2Terminated) is False
    with _raises(ERROR):  # no values while the step is in progress
        s.fmu.getReal(s.vr("y"))
    s.fmu.cancelStep()
    with _raises(DISCARD):  # the status of a step that is not pending is not available
        s.fmu.getStatus(fmi2DoStepStatus)
    assert s.get("y") == 2.0
    assert s.fmu.terminate() == 0


def test_faulty_error_and_fatal_leave_the_instance_unusable(slave):
    for kind, status in ((2, 3), (3, 4)):
        s = slave("Faulty")
        s.init(fail_kind=kind, fail_at=0.0)
        with _raises(status):
            s.fmu.doStep(0.0, 0.1)
        with _raises(ERROR):
            s.fmu.terminate()
        if kind == 2:
            assert s.get("y") == 0.0  # readable in state error, and fmi2Reset works
            assert s.fmu.reset() == 0
            s.init()
            s.fmu.doStep(0.0, 0.1)
        else:
            with _raises(ERROR):
                s.fmu.getReal(s.vr("y"))
            with _raises(ERROR):
                s.fmu.reset()
        # fmi2FreeInstance (at teardown) works in any state


def test_faulty_refuses_an_unknown_fail_kind(slave):
    s = slave("Faulty")
    for kind in (-1, 7):
        with _raises(ERROR):
            s.set(fail_kind=kind)
        assert f"{kind} is not allowed for Integer variable fail_kind (value reference 1): 0 to 6" in (
            s.messages(ERROR)[-1])
    assert s.var["fail_kind"].min == "0" and s.var["fail_kind"].max == "6"


# ---- Feedthrough ----------------------------------------------------------------------------


def test_feedthrough_under_simulate_fmu(c_fmus):
    res = _simulate(c_fmus["Feedthrough"], start_values={"u": -2.5})
    assert list(res["y"]) == [-2.5] * 11


def test_feedthrough_instances_are_independent_and_make_a_ring(slave):
    a, b = slave("Feedthrough", name="a"), slave("Feedthrough", name="b")
    (u,), (y,) = a.vr("u"), a.vr("y")
    for s in (a, b):
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
    a.set(u=1.5)
    assert (a.get("y"), b.get("y")) == (1.5, 0.0)
    b.fmu.setReal([u], a.fmu.getReal([y]))  # the ring a.y -> b.u, b.y -> a.u: a fixed point
    a.fmu.setReal([u], b.fmu.getReal([y]))
    assert (a.get("y"), b.get("y")) == (1.5, 1.5)
    for s in (a, b):
        s.fmu.exitInitializationMode()
        s.fmu.doStep(0.0, 0.1)
    b.set(u=-4.0)
    assert (a.get("y"), b.get("y")) == (1.5, -4.0)
    deps = {o.variable.name: [d.name for d in o.dependencies] for o in a.md.outputs}
    assert deps == {"y": ["u"]}
