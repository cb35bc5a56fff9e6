"""FMI 3.0 components in the compiled step helper (:mod:`cosim.engine.native`, issue 15).

A run whose FMI 3.0 components exchange scalar Float64 variables only steps in one C call
per base step, FMI 2.0 and FMI 3.0 components mixed. Against the Python loop
(``RunOptions(native=False)``, the switch ``COSIM_NATIVE=0`` also turns off):

* shipped scenarios (shortened) with some or all components in their FMI 3.0 edition, in
  both couplings, and a multi-rate run of pythonfmu3 test slaves, give bit for bit the
  Python loop's signals, and ``run.json`` says ``native_step`` true (false for the
  reference);
* an FMI 3.0 component that returns ``terminateSimulation`` ends the run normally, one
  that returns Discard or Error or puts out NaN stops it with the Python loop's fault; both
  keep the same rows, on disk too;
* the same with FMI 3.0 FMUs written in C (``tests/c_fmus3.py``): one that ends the run with
  ``terminateSimulation``, one whose step returns a warning (kept, the run goes on);
* an FMI 3.0 component with a connected or recorded Float64 array element, or a Boolean
  connection, sends the run to the Python loop (:func:`cosim.engine.native.scalar_float64_exchange`).
"""
from __future__ import annotations

import dataclasses
import json
import math
import re

import pytest

import cosim.engine.native
from cosim.fmubuild.build import build_all
from cosim.errors import RunFault
from cosim.engine.options import RunOptions
from cosim.engine.run import run
from cosim.engine.scenario import load_scenario

from c_fmus3 import c_fmus3  # noqa: F401  (the session fixture)
from conftest import SCENARIOS

#: simulated seconds of each shortened shipped scenario
SECONDS = 0.5

_HEADER = re.compile(r"(?m)^(\[components\.[A-Za-z0-9_]+\][ \t]*)$")


@pytest.fixture(scope="module")
def fmi3_dir(fmu_dir):
    """The session's FMU folder with the FMI 3.0 editions built into its ``fmi3/``."""
    if cosim.engine.native.step_function() is None:
        pytest.skip("no C compiler (cc, or $CC): the master steps in Python only")
    build_all(fmu_dir, editions=("3.0",))
    return fmu_dir


def _in_editions(text, fmi3):
    """``text`` with ``fmi = "3.0"`` in the components whose position (0-based) is in ``fmi3``."""
    count = iter(range(1000))
    return _HEADER.sub(lambda m: m.group(1) + ('\nfmi = "3.0"' if next(count) in fmi3 else ""), text)


def _both_loops(scenario, tmp_path, coupling=None):
    """``{"native": (result or fault, run.json), "python": ...}`` of ``scenario``."""
    out = {}
    for loop in ("python", "native"):
        folder = tmp_path / loop
        try:
            result = run(scenario, out_dir=folder, coupling=coupling, figures=False, size_check=False,
                         options=RunOptions(native=loop == "native"))
        except RunFault as fault:
            result = fault
        out[loop] = result, json.loads((folder / "run.json").read_text())
    return out


def _signals(outcome):
    return outcome.result.signals if isinstance(outcome, RunFault) else outcome.signals


def _assert_same_run(runs, native_step=True):
    """Both loops: the same rows bit for bit, the same end; the native one stepped in C."""
    (nat, nat_info), (py, py_info) = runs["native"], runs["python"]
    a, b = _signals(nat), _signals(py)
    assert a.dtype == b.dtype and len(a) == len(b) and a.tobytes() == b.tobytes()
    assert type(nat) is type(py)
    if isinstance(nat, RunFault):
        assert str(nat) == str(py)
    else:
        assert nat.ended_by == py.ended_by
    for key in ("completed", "steps_done", "error", "ended_by"):
        assert nat_info.get(key) == py_info.get(key), key
    assert nat_info["native_step"] is native_step and py_info["native_step"] is False


def _shortened(scenario):
    m = math.lcm(*[c.ratio for c in scenario.components])
    n = max(m, int(SECONDS / scenario.base_step) // m * m)
    return dataclasses.replace(scenario, stop=scenario.start + n * scenario.base_step, n_steps=n, metrics=(),
                               figures=(), checks=(), events=tuple(e for e in scenario.events if e.step <= n))


@pytest.mark.parametrize("name, fmi3, coupling", [
    ("auv/hover", {0}, "gauss-seidel"),
    ("auv/hover", {1}, "jacobi"),
    ("auv/hover", {0, 1}, "gauss-seidel"),
    ("auv/hover", {0, 1}, "jacobi"),
    ("manipulator/e1_adrc_motor", {1, 3}, "gauss-seidel"),  # unit conversions on connections
    ("agv/speed_steps", set(range(8)), "gauss-seidel"),
    ("agv/speed_steps", {0, 2, 4, 6}, "jacobi"),
], ids=lambda v: ",".join(map(str, sorted(v))) if isinstance(v, set) else v)
def test_mixed_and_fmi3_runs_step_in_c_and_equal_the_python_loop(fmi3_dir, tmp_path, monkeypatch, name, fmi3,
                                                                coupling):
    path = tmp_path / "scenario.toml"
    path.write_text(_in_editions((SCENARIOS / f"{name}.toml").read_text(), fmi3))
    scenario = _shortened(load_scenario(path, fmu_dir=fmi3_dir))
    assert {k for k, c in enumerate(scenario.components) if c.fmi == "3.0"} == fmi3
    runs = _both_loops(scenario, tmp_path, coupling)
    _assert_same_run(runs)
    assert runs["native"][0].completed and runs["native"][0].steps_done == scenario.n_steps


_STOP_SLAVE = '''
import math

from pythonfmu3 import Fmi3Causality, Fmi3Slave, Fmi3Status, Fmi3StepResult, Fmi3Variability, Float64, Int32


class NativeStop3(Fmi3Slave):
    """y = u + the number of steps done; from the step that begins at t_stop on it does
    what mode says: 0 nothing, 1 terminateSimulation, 2 Discard, 3 Error, 4 y = NaN (no mode
    raises: pythonfmu3 0.3.4's stock binary then corrupts the interpreter, Python loop or not)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time, self.n, self.u, self.y, self.mode, self.t_stop = 0.0, 0, 0.0, 0.0, 0, 1.0
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        self.register_variable(Int32("mode", causality=Fmi3Causality.parameter,
                                     variability=Fmi3Variability.fixed, start=0))
        self.register_variable(Float64("t_stop", causality=Fmi3Causality.parameter,
                                       variability=Fmi3Variability.fixed, start=1.0))
        self.register_variable(Float64("u", causality=Fmi3Causality.input, start=0.0))
        self.register_variable(Float64("y", causality=Fmi3Causality.output))

    def do_step(self, current_time, step_size):
        if self.mode and current_time >= self.t_stop - 1e-9:
            if self.mode == 1:
                return Fmi3StepResult(terminateSimulation=True)
            if self.mode == 2:
                return Fmi3StepResult(status=Fmi3Status.discard)
            if self.mode == 3:
                self.log("NativeStop3 fails on purpose", status=Fmi3Status.error)
                return Fmi3StepResult(status=Fmi3Status.error)
            self.y = math.nan
            return Fmi3StepResult()
        self.n += 1
        self.time = current_time + step_size
        self.y = self.u + self.n
        return Fmi3StepResult()
'''

#: an FMI 3.0 test slave feeding an FMI 2.0 DC motor, whose speed feeds a second FMI 3.0 one
_STOP_SCENARIO = '''
[experiment]
name = "stop3"
stop = {stop}
base_step = 0.01

[components.stop]
fmu = "{fmu}"
fmi = "3.0"
step = {step_stop}
parameters = {{ mode = {mode}, t_stop = 0.05 }}

[components.plant]
fmu = "DCMotor"
step = 0.01

[components.after]
fmu = "{fmu}"
fmi = "3.0"
step = {step_after}

[[connections]]
from = "stop.y"
to = "plant.V"
[[connections]]
from = "plant.omega"
to = "after.u"

[recording]
signals = ["stop.y", "plant.omega", "after.y"]
'''


def _build_slave(tmp_path_factory, name, source):
    """The pythonfmu3 test slave ``name`` built once per module from ``source`` (one build
    per script: the README's traps)."""
    from pythonfmu3.builder import FmuBuilder

    folder = tmp_path_factory.mktemp(name)
    script = folder / f"{name}.py"
    script.write_text(source)
    return FmuBuilder.build_FMU(script, dest=folder)


@pytest.fixture(scope="module")
def stop_fmu(tmp_path_factory):
    return _build_slave(tmp_path_factory, "NativeStop3", _STOP_SLAVE)


def _stop_scenario(tmp_path, fmu_dir, fmu, mode, step_stop=0.01, step_after=0.01, stop=0.1):
    path = tmp_path / "stop3.toml"
    path.write_text(_STOP_SCENARIO.format(fmu=fmu, mode=mode, step_stop=step_stop, step_after=step_after, stop=stop))
    return load_scenario(path, fmu_dir=fmu_dir)


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_multirate_fmi3_components_step_in_c_and_equal_the_python_loop(fmi3_dir, stop_fmu, tmp_path, monkeypatch,
                                                                       coupling):
    scenario = _stop_scenario(tmp_path, fmi3_dir, stop_fmu, 0, step_stop=0.02, step_after=0.03, stop=0.12)
    assert [c.ratio for c in scenario.components] == [2, 1, 3]
    runs = _both_loops(scenario, tmp_path, coupling)
    _assert_same_run(runs)
    assert runs["native"][0].completed and runs["native"][0].signals["after.y"][-1] > 0.0


@pytest.mark.parametrize("mode, message", [
    (1, None),
    (2, "run stopped at t = 0.05 s (step 5): stop: fmi3DoStep returned Discard"),
    (3, "run stopped at t = 0.05 s (step 5): stop: fmi3DoStep returned Error: NativeStop3 fails on purpose"),
    (4, "run stopped at t = 0.06 s (step 5): stop.y: non-finite value nan"),
], ids=["terminate", "discard", "error", "nan"])
@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_fmi3_component_ending_or_failing_behaves_as_in_the_python_loop(fmi3_dir, stop_fmu, tmp_path, monkeypatch,
                                                                         coupling, mode, message):
    runs = _both_loops(_stop_scenario(tmp_path, fmi3_dir, stop_fmu, mode), tmp_path, coupling)
    _assert_same_run(runs)
    outcome, info = runs["native"]
    # the rows up to t = 0.05 s; terminateSimulation keeps its step's outputs, at lastSuccessfulTime 0.06 s
    rows, last = (7, 0.06) if mode == 1 else (6, 0.05)
    assert len(_signals(outcome)) == rows and _signals(outcome)["time"][-1] == pytest.approx(last, abs=1e-15)
    for loop in ("native", "python"):  # and on disk
        assert len((tmp_path / loop / "signals.csv").read_text().splitlines()) == 1 + rows
    if mode == 1:  # a normal end after the step from t = 0.05 s
        assert outcome.completed and info["completed"] is True and info["steps_done"] == 6
        assert outcome.ended_by == ("stop ended the simulation at t = 0.06 s (fmi3DoStep returned "
                                    "terminateSimulation) in the step from t = 0.05 s; its outputs there are "
                                    "the last row")
    else:
        assert isinstance(outcome, RunFault) and info["completed"] is False and message in str(outcome)
        assert "\n" not in str(outcome)


_C_SCENARIO = '''
[experiment]
name = "c3"
stop = 0.1
base_step = 0.01

[components.c3]
fmu = "{fmu}"
fmi = "3.0"
{settings}

[components.plant]
fmu = "DCMotor"

[[connections]]
from = "c3.{output}"
to = "plant.V"
scale = 100.0  # a declared conversion (the units differ): the scaled copies in C
offset = 0.5

[recording]
signals = ["c3.{output}", "plant.omega"]
'''


@pytest.mark.parametrize("name, settings, output", [
    ("Terminator3", "parameters = { stop_after = 4 }", "x"),
    ("Warner3", "parameters = { warn_at = 2 }\ninputs = { u = 1.5 }", "y"),
], ids=["Terminator3", "Warner3"])
@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_c_written_fmi3_fmu_ending_or_warning_behaves_as_in_the_python_loop(c_fmus3, fmi3_dir, tmp_path,
                                                                           monkeypatch, name, settings, output,
                                                                           coupling):
    path = tmp_path / "c3.toml"
    path.write_text(_C_SCENARIO.format(fmu=c_fmus3[name], settings=settings, output=output))
    runs = _both_loops(load_scenario(path, fmu_dir=fmi3_dir), tmp_path, coupling)
    _assert_same_run(runs)
    (result, info), (_, py_info) = runs["native"], runs["python"]
    assert result.completed and info.get("fmu_warnings") == py_info.get("fmu_warnings")
    if name == "Terminator3":  # the 4th step, from t = 0.03 s, ends the run; its outputs at 0.04 s kept
        assert result.steps_done == 4 and result.ended_by.startswith("c3 ended the simulation at t = 0.04 s")
        assert result.signals["time"][-1] == 0.04 and result.signals["c3.x"][-1] == 0.04
        assert "fmi3DoStep returned terminateSimulation" in result.ended_by
    else:
        assert result.steps_done == 10 and "step 2 is only approximate" in str(info["fmu_warnings"]["c3"])


_ARRAY_SLAVE = '''
import numpy as np
from pythonfmu3 import Boolean, Dimension, Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64


class NativeArray3(Fmi3Slave):
    """y = 2 u (scalars), a = 2 u [1, 1] (an array), on_out = on (a Boolean)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time, self.u, self.y, self.on, self.on_out = 0.0, 1.0, 2.0, False, False
        self.a = np.array([2.0, 2.0])
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        self.register_variable(Float64("u", causality=Fmi3Causality.input, start=1.0))
        self.register_variable(Boolean("on", causality=Fmi3Causality.input, variability=Fmi3Variability.discrete,
                                       start=False))
        self.register_variable(Float64("y", causality=Fmi3Causality.output))
        self.register_variable(Boolean("on_out", causality=Fmi3Causality.output,
                                       variability=Fmi3Variability.discrete))
        # pythonfmu3 0.3.4's default array setter calls np.reshape(newshape=...), gone in numpy 2
        self.register_variable(Float64("a", causality=Fmi3Causality.output, dimensions=[Dimension(start="2")],
                                       getter=lambda: self.a.tolist(), setter=lambda v: None))

    def do_step(self, current_time, step_size):
        self.time = current_time + step_size
        self.y = 2.0 * self.u
        self.a = np.array([self.y, self.y])
        self.on_out = self.on
        return True
'''

_ARRAY_SCENARIO = '''
[experiment]
name = "array3"
stop = 0.05
base_step = 0.01

[components.first]
fmu = "{fmu}"
fmi = "3.0"

[components.second]
fmu = "{fmu}"
fmi = "3.0"

[[connections]]
from = "first.{src}"
to = "second.{dst}"

[recording]
signals = {record}
'''


@pytest.fixture(scope="module")
def array_fmu(tmp_path_factory):
    return _build_slave(tmp_path_factory, "NativeArray3", _ARRAY_SLAVE)


@pytest.mark.parametrize("src, dst, record, native_step, second_y", [
    ("y", "u", ["second.y"], True, 4.0),  # scalar Float64 only: in C
    ("a[2]", "u", ["second.y"], False, 4.0),  # a connected array element
    ("y", "u", ["first.a[1]", "second.y"], False, 4.0),  # a recorded array element
    ("on_out", "on", ["second.y"], False, 2.0),  # a Boolean connection (second.u keeps 1)
], ids=["scalar", "array-connected", "array-recorded", "boolean"])
def test_only_scalar_float64_fmi3_exchange_steps_in_c(array_fmu, fmi3_dir, tmp_path, monkeypatch, src, dst, record,
                                                      native_step, second_y):
    path = tmp_path / "array3.toml"
    path.write_text(_ARRAY_SCENARIO.format(fmu=array_fmu, src=src, dst=dst, record=json.dumps(record)))
    runs = _both_loops(load_scenario(path, fmu_dir=fmi3_dir), tmp_path)
    _assert_same_run(runs, native_step=native_step)
    assert runs["native"][0].completed and runs["native"][0].signals["second.y"][-1] == second_y
