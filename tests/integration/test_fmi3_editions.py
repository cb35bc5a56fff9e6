"""The FMI 3.0 editions (issue 15): every slave built with pythonfmu3 from the same
declaration, validated, and run by the master in place of the FMI 2.0 edition.

* each FMI 3.0 FMU passes ``fmpy.validation.validate_fmu`` with zero problems and declares
  the same variables as its FMI 2.0 edition (names, value references, causalities,
  variabilities, units, start values, descriptions);
* its bundled code is all under its private names (pythonfmu3's package included);
* every shipped paper scenario (and the blocks' scenarios), shortened, runs with every
  component's FMI 3.0 edition and gives the FMI 2.0 run's signals; the largest difference
  per scenario is printed (``-s``) and must be at most 1e-12 (relative to the signal's
  scale);
* a pythonfmu3 FMU with Int32, Boolean and String inputs and outputs, chained twice,
  exchanges each type through the master, and one with Float64 arrays exchanges them
  element by element (a parameter element, an event on an input element, one element
  of an output array connected to one of an input array);
* a bad ``fmi`` value, or an FMI 2.0 file named with ``fmi = "3.0"``, is a one-line
  scenario error.
"""
from __future__ import annotations

import dataclasses
import json
import math
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from cosim.fmubuild import export_layer
from cosim.fmubuild.build import FMI3_FOLDER, build_all, discover_slaves, validate_all
from cosim.errors import ScenarioError
from cosim.engine.run import run
from cosim.fmubuild.private_names import PREFIX
from cosim.engine.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = sorted(p for d in ("auv", "agv", "manipulator", "blocks") for p in (ROOT / "scenarios" / d).glob("*.toml"))

#: simulated seconds of each shortened comparison run
SECONDS = 0.5

_HEADER = re.compile(r"(?m)^(\[components\.[A-Za-z0-9_]+\][ \t]*)$")


@pytest.fixture(scope="module")
def fmi3_dir(fmu_dir):
    """The session's FMU folder with the FMI 3.0 editions built into its ``fmi3/``."""
    build_all(fmu_dir, editions=("3.0",))
    return fmu_dir


def test_every_slave_has_a_valid_fmi3_edition(fmi3_dir):
    report = validate_all(fmi3_dir)
    fmi3 = {Path(p).stem: problems for p, problems in report.items() if Path(p).parent.name == FMI3_FOLDER}
    assert set(fmi3) == {s.class_name for s in discover_slaves()}
    assert {name: problems for name, problems in fmi3.items() if problems} == {}


def _variables(path):
    md = read_model_description(str(path), validate=False)
    return md, {v.name: (v.valueReference, v.causality, v.variability, v.unit, v.start, v.description)
                for v in md.modelVariables if v.causality != "independent"}


_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


@pytest.mark.parametrize("slave", [s.class_name for s in discover_slaves()])
def test_fmi3_edition_declares_the_fmi2_variables(fmi3_dir, slave):
    md2, v2 = _variables(fmi3_dir / f"{slave}.fmu")
    md3, v3 = _variables(fmi3_dir / FMI3_FOLDER / f"{slave}.fmu")
    assert md3.fmiVersion == "3.0" and md3.coSimulation.modelIdentifier == slave
    assert v3 == v2
    types2 = {v.name: _TYPES[v.type] for v in md2.modelVariables}
    assert {v.name: v.type for v in md3.modelVariables if v.name in types2} == types2
    units = {u.name for u in md3.unitDefinitions}
    assert {v.unit for v in md3.modelVariables if v.unit} <= units
    assert md3.defaultExperiment.stepSize == md2.defaultExperiment.stepSize


def _co_simulation(path):
    with zipfile.ZipFile(path) as z:
        md = z.read("modelDescription.xml").decode()
    return dict(re.findall(r'(\w+)="([^"]*)"', re.search(r"<CoSimulation([^>]*)>", md).group(1)))


@pytest.mark.parametrize("slave", ["LinearADRC", "AuvPlant", "Schedule"])
def test_fmi3_edition_declares_the_fmi2_capabilities(fmi3_dir, slave):
    cs2, cs3 = _co_simulation(fmi3_dir / f"{slave}.fmu"), _co_simulation(fmi3_dir / FMI3_FOLDER / f"{slave}.fmu")
    for flag in ("canHandleVariableCommunicationStepSize", "canGetAndSetFMUstate", "canSerializeFMUstate"):
        assert cs3[flag.replace("FMUstate", "FMUState")] == cs2[flag], flag


@pytest.mark.parametrize("slave, inputs", [("AuvPlant", {"tau[1]": 0.3, "tau[2]": -0.2}),
                                            ("LinearADRC", {"r": 1.0, "y": 0.2})])
def test_fmi3_edition_restores_its_state_exactly(fmi3_dir, slave, inputs):
    from fmpy import extract
    from fmpy.fmi3 import FMU3Slave

    path = fmi3_dir / FMI3_FOLDER / f"{slave}.fmu"
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Float64"]
    h = float(md.defaultExperiment.stepSize)
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=slave, instanceName="s")
    fmu.instantiate()
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    fmu.setFloat64([vr[n] for n in inputs], list(inputs.values()))

    def steps(k0, n):
        out = []
        for k in range(k0, k0 + n):
            fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            out.append(fmu.getFloat64(outputs))
        return out

    steps(0, 5)
    state = fmu.getFMUState()
    first = steps(5, 5)
    fmu.setFMUState(state)
    again = steps(5, 5)
    fmu.freeFMUState(state)
    fmu.terminate()
    fmu.freeInstance()
    assert again == first and first[0] != first[-1]


@pytest.mark.parametrize("slave", ["LinearADRC", "AuvPlant"])
def test_fmi3_edition_bundles_only_private_names(fmi3_dir, slave):
    with zipfile.ZipFile(fmi3_dir / FMI3_FOLDER / f"{slave}.fmu") as z:
        names = z.namelist()
        private = z.read("resources/slavemodule.txt").decode().strip()
        marker = z.read("resources/cosim_export_layer.txt").decode()
    tops = {n.split("/")[1] for n in names if n.startswith("resources/") and n.count("/") >= 1}
    assert private.startswith(PREFIX)
    assert tops == {f"{private}.py", "slavemodule.txt", "cosim_export_layer.txt", f"{private}_pythonfmu3",
                    f"{private}_pythonfmu", f"{private}_controllers_fmu"} | (
        {f"{private}_plants_fmu"} if slave == "AuvPlant" else set())
    assert export_layer.read_marker(marker) == export_layer.LAYER_VERSION3  # adrc-cosim's FMI 3.0 layer


def _shortened(scenario):
    """``scenario`` cut to about :data:`SECONDS` (a multiple of every component's ratio),
    its later events, metrics, figures and checks left out."""
    m = math.lcm(*[c.ratio for c in scenario.components])
    n = max(m, int(SECONDS / scenario.base_step) // m * m)
    return dataclasses.replace(scenario, stop=scenario.start + n * scenario.base_step, n_steps=n, metrics=(),
                               figures=(), checks=(), events=tuple(e for e in scenario.events if e.step <= n))


def _load(path, fmu_dir, tmp_path, fmi3):
    text = path.read_text()
    if fmi3:
        text = _HEADER.sub(r'\1\nfmi = "3.0"', text)
    copy = tmp_path / f"{path.stem}_fmi{'3' if fmi3 else '2'}.toml"  # the shipped scenarios name no files
    copy.write_text(text)
    return _shortened(load_scenario(copy, fmu_dir=fmu_dir))


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_paper_scenario_in_fmi3_editions_equals_fmi2_run(fmi3_dir, tmp_path, path):
    sc2 = _load(path, fmi3_dir, tmp_path, False)
    sc3 = _load(path, fmi3_dir, tmp_path, True)
    assert {c.fmi for c in sc2.components} == {"2.0"} and {c.fmi for c in sc3.components} == {"3.0"}
    r2 = run(sc2, out_dir=tmp_path / "out2", figures=False, size_check=False)
    r3 = run(sc3, out_dir=tmp_path / "out3", figures=False, size_check=False)
    assert r2.completed and r3.completed and r3.steps_done == r2.steps_done == sc2.n_steps
    a, b = r2.signals, r3.signals
    assert a.dtype.names == b.dtype.names
    worst, where = 0.0, None
    for name in a.dtype.names:
        if a[name].dtype.kind not in "fiub":
            assert list(a[name]) == list(b[name]), name
            continue
        x, y = a[name].astype(float), b[name].astype(float)
        diff = float(np.max(np.abs(x - y)) / max(1.0, float(np.max(np.abs(x)))))
        if diff >= worst:
            worst, where = diff, name
    print(f"\n{path.parent.name}/{path.stem}: {len(a)} rows, {len(a.dtype.names) - 1} signals, "
          f"largest difference FMI 3.0 - FMI 2.0: {worst:.3g} ({where if worst else 'every signal'})")
    assert worst <= 1e-12, where
    info = json.loads((tmp_path / "out3" / "run.json").read_text())
    assert info["native_step"] == json.loads((tmp_path / "out2" / "run.json").read_text())["native_step"]
    assert set(info["export_layer"].values()) == {export_layer.LAYER_VERSION3}


_TYPED_SLAVE = '''
from pythonfmu3 import Boolean, Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64, Int32, String


class Typed3(Fmi3Slave):
    """Int32, Boolean, String and Float64 through: k_out = k + 1, b_out = not b,
    s_out = s + "#" + steps done, y = 2 x."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time, self.n = 0.0, 0
        self.k, self.b, self.s, self.x = 0, False, "a", 0.0
        self.k_out, self.b_out, self.s_out, self.y = 1, True, "a#0", 0.0
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        for cls, name in ((Int32, "k"), (Boolean, "b"), (String, "s"), (Float64, "x")):
            var = {"variability": Fmi3Variability.discrete} if cls is not Float64 else {}
            self.register_variable(cls(name, causality=Fmi3Causality.input, start=getattr(self, name), **var))
        for cls, name in ((Int32, "k_out"), (Boolean, "b_out"), (String, "s_out"), (Float64, "y")):
            var = {"variability": Fmi3Variability.discrete} if cls is not Float64 else {}
            self.register_variable(cls(name, causality=Fmi3Causality.output, **var))

    def do_step(self, current_time, step_size):
        self.n += 1
        self.time = current_time + step_size
        self.k_out, self.b_out, self.s_out, self.y = self.k + 1, not self.b, f"{self.s}#{self.n}", 2 * self.x
        return True
'''

_TYPED_SCENARIO = '''
[experiment]
name = "typed3"
stop = 0.05
base_step = 0.01

[components.first]
fmu = "{fmu}"
fmi = "3.0"
inputs = {{ k = 5, b = true, s = "hello", x = 1.5 }}

[components.second]
fmu = "{fmu}"
fmi = "3.0"

[[connections]]
from = "first.k_out"
to = "second.k"
[[connections]]
from = "first.b_out"
to = "second.b"
[[connections]]
from = "first.s_out"
to = "second.s"
[[connections]]
from = "first.y"
to = "second.x"

[recording]
signals = ["first.k_out", "first.b_out", "first.s_out", "second.k_out", "second.b_out", "second.s_out", "second.y"]
'''


def _own_fmi3_scenario(tmp_path, name, slave, scenario):
    """The scenario ``scenario`` on the FMU built with pythonfmu3 from the script ``slave``."""
    from pythonfmu3.builder import FmuBuilder

    script = tmp_path / f"{name}.py"
    script.write_text(slave)
    fmu = FmuBuilder.build_FMU(script, dest=tmp_path)
    path = tmp_path / f"{name}.toml"
    path.write_text(scenario.format(fmu=fmu))
    return load_scenario(path, fmu_dir=tmp_path)


def test_int32_boolean_and_string_travel_between_fmi3_components(tmp_path):
    result = run(_own_fmi3_scenario(tmp_path, "typed3", _TYPED_SLAVE, _TYPED_SCENARIO))
    last = result.signals[-1]
    assert result.completed and len(result.signals) == 6
    assert (last["first.k_out"], last["first.b_out"], last["first.s_out"]) == (6, False, "hello#5")
    assert (last["second.k_out"], last["second.b_out"], last["second.s_out"], last["second.y"]) == \
        (7, True, "hello#5#5", 6.0)


_ARRAY_SLAVE = '''
import numpy as np
from pythonfmu3 import Dimension, Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64


class Gain3(Fmi3Slave):
    """Float64 arrays through: y = g * u (elementwise, 3 elements), total = sum(y)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.g = np.array([1.0, 2.0, 3.0])
        self.u = np.array([10.0, 20.0, 30.0])
        self.y = self.g * self.u
        self.total = float(np.sum(self.y))
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        self.register_variable(self._array("g", causality=Fmi3Causality.parameter,
                                           variability=Fmi3Variability.tunable, start=self.g))
        self.register_variable(self._array("u", causality=Fmi3Causality.input, start=self.u))
        self.register_variable(self._array("y", causality=Fmi3Causality.output))
        self.register_variable(Float64("total", causality=Fmi3Causality.output))

    def _array(self, name, **kw):
        # pythonfmu3 0.3.4's default array setter calls np.reshape(newshape=...), gone in numpy 2
        return Float64(name, dimensions=[Dimension(start="3")], getter=lambda: getattr(self, name).tolist(),
                       setter=lambda v: setattr(self, name, np.asarray(v, dtype=float)), **kw)

    def do_step(self, current_time, step_size):
        self.time = current_time + step_size
        self.y = self.g * self.u
        self.total = float(np.sum(self.y))
        return True
'''

_ARRAY_SCENARIO = '''
[experiment]
name = "gain3"
stop = 0.05
base_step = 0.01

[components.first]
fmu = "{fmu}"
fmi = "3.0"
parameters = {{ "g[2]" = 5.0 }}

[components.second]
fmu = "{fmu}"
fmi = "3.0"

[[connections]]
from = "first.y[3]"
to = "second.u[2]"

[[events]]
at = 0.02
set = {{ "first.u[1]" = 4.0 }}

[recording]
signals = ["first.y[1]", "first.y[2]", "first.y[3]", "first.total", "second.y[1]", "second.y[2]", "second.y[3]"]
'''


def test_float64_arrays_travel_element_by_element(tmp_path):
    scenario = _own_fmi3_scenario(tmp_path, "gain3", _ARRAY_SLAVE, _ARRAY_SCENARIO)
    assert scenario.component("first").variable("u[2]").element == (1, 3)
    result = run(scenario)
    first, last = result.signals[1], result.signals[-1]
    assert result.completed
    # g = [1, 5, 3] (one element set), u = [10, 20, 30] until t = 0.02, then u[1] = 4
    assert [first[f"first.y[{i}]"] for i in (1, 2, 3)] == [10.0, 100.0, 90.0]
    assert [last[f"first.y[{i}]"] for i in (1, 2, 3)] == [4.0, 100.0, 90.0] and last["first.total"] == 194.0
    # second: g = [1, 2, 3]; only u[2] is connected (first.y[3] = 90), u[1] and u[3] keep 10 and 30
    assert [last[f"second.y[{i}]"] for i in (1, 2, 3)] == [10.0, 180.0, 90.0]


_UNSUPPORTED_SLAVE = '''
import numpy as np
from pythonfmu3 import Dimension, Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64, {kind}


class Odd3(Fmi3Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time, self.n = 0.0, {value}
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        self.register_variable({kind}("n", causality=Fmi3Causality.input, variability=Fmi3Variability.discrete,
                                      start={value}{dims}))

    def do_step(self, current_time, step_size):
        return True
'''


@pytest.mark.parametrize("kind, value, dims, given", [
    ("Int64", "3", "", "3"),
    ("Int64", "np.array([1, 2])", ', dimensions=[Dimension(start="2")], getter=lambda: [1, 2]', None),
])
def test_fmi3_int64_variables_are_exchanged(tmp_path, kind, value, dims, given):
    """An Int64 input (refused before issue 22) loads and is set (a variable the master
    cannot exchange is refused only when used: tests/integration/test_fmi3_types_scenario.py)."""
    slave = _UNSUPPORTED_SLAVE.format(kind=kind, value=value, dims=dims)
    scenario = ('[experiment]\nstop = 0.1\nbase_step = 0.01\n\n[components.odd]\nfmu = "{fmu}"\nfmi = "3.0"\n'
                + (f"inputs = {{{{ n = {given} }}}}\n" if given else ""))  # the array has no setter: its start
    loaded = _own_fmi3_scenario(tmp_path, "odd3", slave, scenario)
    assert {v.type for v in loaded.component("odd").variables.values() if v.causality == "input"} == {"Int64"}
    assert run(loaded).completed


def test_bad_parameter_of_an_fmi3_edition_stops_the_run_with_its_message(fmi3_dir, write_scenario):
    from cosim.errors import RunFault

    path = write_scenario('[experiment]\nstop = 0.01\nbase_step = 0.001\n\n[components.block]\n'
                          'fmu = "LinearADRC"\nfmi = "3.0"\nparameters = { order = 5 }\n'
                          'inputs = { r = 1.0, y = 0.0 }\n')
    with pytest.raises(RunFault) as info:
        run(load_scenario(path, fmu_dir=fmi3_dir))
    text = str(info.value)
    assert "block" in text and "fmi3DoStep returned Discard" in text and "bad parameter" in text and "\n" not in text


@pytest.mark.parametrize("value, expected", [
    ('"4.0"', "components.plant.fmi: expected \"2.0\" or \"3.0\" (a string), got '4.0'"),
    ("3.0", "components.plant.fmi: expected \"2.0\" or \"3.0\" (a string), got 3.0"),
])
def test_bad_fmi_value_is_a_one_line_error(fmi3_dir, write_scenario, value, expected):
    path = write_scenario(f'[experiment]\nstop = 1.0\nbase_step = 0.001\n\n[components.plant]\nfmu = "DCMotor"\n'
                          f"fmi = {value}\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, fmu_dir=fmi3_dir)
    assert str(info.value) == f"{path}: {expected}" and "\n" not in str(info.value)


def test_fmi2_file_named_as_fmi3_is_a_one_line_error(fmi3_dir, write_scenario):
    fmu = fmi3_dir / "DCMotor.fmu"
    path = write_scenario(f'[experiment]\nstop = 1.0\nbase_step = 0.001\n\n[components.plant]\nfmu = "{fmu}"\n'
                          'fmi = "3.0"\n')
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, fmu_dir=fmi3_dir)
    assert str(info.value) == (f"{path}: components.plant.fmu: expected an FMI 3.0 co-simulation FMU, {fmu} is "
                               'an FMI 2.0 FMU (set fmi = "2.0" to run it)')
