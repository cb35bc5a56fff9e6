"""Your own plant as an FMU (issue 21): ``cosim build FILE.py`` and ``fmu = "thermal.py"``.

The worked example of ``docs/own_plant.md`` is built and run from the docs' own files
(``docs/examples/thermal/``), copied into tmp_path so that nothing is written into the
checkout.
"""
from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim.cli import main

EXAMPLE = Path(__file__).parents[2] / "docs" / "examples" / "thermal"

#: the example plant's defaults (thermal.py)
C, R, T_AMB = 200.0, 0.5, 293.15


@pytest.fixture
def example(tmp_path):
    """A copy of docs/examples/thermal/ in tmp_path."""
    folder = tmp_path / "thermal"
    shutil.copytree(EXAMPLE, folder, ignore=shutil.ignore_patterns("*.fmu", "fmi3", "__pycache__"))
    return folder


def _model_description(fmu):
    with zipfile.ZipFile(fmu) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


def _units(fmu):
    md = _model_description(fmu)
    if md.get("fmiVersion") == "2.0":
        return {sv.get("name"): next(iter(sv)).get("unit") for sv in md.iter("ScalarVariable")}
    return {v.get("name"): v.get("unit") for v in md.find("ModelVariables")}


def _heated(t, power, t0=T_AMB):
    """The exact temperature of the example plant at ``t`` under constant ``power``."""
    t_inf = T_AMB + R * power
    return t_inf + (t0 - t_inf) * math.exp(-t / (R * C))


def _one_error_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cosim: error: ") and "Traceback" not in err[0], err
    return err[0]


@pytest.mark.parametrize("fmi3", [False, True], ids=["fmi2", "fmi2+fmi3"])
def test_build_gives_a_valid_fmu_with_the_files_units(example, capsys, fmi3):
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    assert main(["build", str(example / "thermal.py"), *(["--fmi3"] if fmi3 else [])]) == 0
    fmus = [example / "ThermalPlant.fmu"] + ([example / "fmi3" / "ThermalPlant.fmu"] if fmi3 else [])
    assert capsys.readouterr().out.split() == [w for f in fmus for w in ("built:", str(f))]
    for fmu in fmus:
        assert validate_fmu(str(fmu)) == []
        units = _units(fmu)
        assert {k: units[k] for k in ("C", "R", "T_amb", "T0", "P", "T")} == {
            "C": "J/K", "R": "K/W", "T_amb": "K", "T0": "K", "P": "W", "T": "K"}
        with zipfile.ZipFile(fmu) as z:
            assert "resources/cosim_export_layer.txt" in z.namelist()
            assert z.read("resources/slavemodule.txt").decode().startswith("_adrc_ThermalPlant_")
        res = simulate_fmu(str(fmu), stop_time=50.0, output_interval=1.0, start_values={"P": 20.0})
        assert res["T"][-1] == pytest.approx(_heated(50.0, 20.0), abs=1e-9)


def test_the_example_scenario_runs_with_the_plant_built_on_the_fly(example, fmu_dir, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(example / "thermal.toml"), "--out", str(out), "--fmu-dir", str(fmu_dir),
                 "--no-figures"]) == 0
    header = (out / "signals.csv").read_text().splitlines()[0]
    assert header.startswith("time [s],plant.T [K],")
    import json

    metrics = json.loads((out / "metrics.json").read_text())
    # order 1 with b0 = 1/C: the loop settles like (s + omega_c) without overshoot, and the
    # first control after the 10 K step is omega_c * 10 K * C = 400 W
    assert metrics["settling_s"] is not None and metrics["settling_s"] < 4.5 / 0.2
    assert metrics["T_peak_K"] < 303.15 + 0.05
    assert metrics["power_peak_W"] == pytest.approx(0.2 * 10.0 * C, rel=1e-6)
    assert list((fmu_dir / "user").glob("*/ThermalPlant.fmu"))
    assert not list(example.glob("*.fmu"))  # the scenario's build goes to the cache, not beside the file


def test_the_cache_builds_once_and_again_when_the_file_changes(example, fmu_dir, tmp_path):
    from cosim.engine.scenario import load_scenario

    scenario = example / "thermal.toml"
    (tmp_path / "fmus").mkdir()
    shutil.copy(fmu_dir / "LinearADRC.fmu", tmp_path / "fmus")
    first = load_scenario(scenario, fmu_dir=tmp_path / "fmus")
    plant = next(c for c in first.components if c.name == "plant").fmu_path
    stamp = os.stat(plant).st_mtime_ns
    again = load_scenario(scenario, fmu_dir=tmp_path / "fmus")
    assert next(c for c in again.components if c.name == "plant").fmu_path == plant
    assert os.stat(plant).st_mtime_ns == stamp  # not rebuilt
    source = example / "thermal.py"
    source.write_text(source.read_text().replace("self.C = 200.0", "self.C = 300.0"))
    changed = load_scenario(scenario, fmu_dir=tmp_path / "fmus")
    new = next(c for c in changed.components if c.name == "plant").fmu_path
    assert new != plant and plant.is_file()  # the old build is left in place
    starts = {sv.get("name"): next(iter(sv)).get("start") for sv in _model_description(new).iter("ScalarVariable")}
    assert starts["C"] == "300"


PLANT_WITH_HELPER = '''
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Real

from law import GAIN

UNITS = {"u": "V", "y": "m"}


class ThermalPlant(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input, description="input"))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial=Fmi2Initial.exact,
                                    description="output"))

    def do_step(self, current_time, step_size):
        self.y = GAIN * self.u
        return True
'''


def test_two_same_named_classes_with_same_named_helpers_live_in_one_process(tmp_path, capsys):
    """Private names: ``ThermalPlant`` and its helper ``law`` twice, of different content,
    simulated one after the other in this process; each FMU computes with its own helper."""
    from fmpy import simulate_fmu

    fmus = []
    for gain in (2.0, 5.0):
        folder = tmp_path / f"gain{gain:g}"
        folder.mkdir()
        (folder / "plant.py").write_text(PLANT_WITH_HELPER)
        (folder / "law.py").write_text(f"GAIN = {gain}\n")
        assert main(["build", str(folder)]) == 0
        fmus.append(folder / "ThermalPlant.fmu")
    for fmu, gain in zip(fmus + fmus, (2.0, 5.0, 2.0, 5.0)):
        res = simulate_fmu(str(fmu), stop_time=0.3, step_size=0.1, start_values={"u": 1.5})
        assert res["y"][-1] == pytest.approx(gain * 1.5)
    assert "law" not in sys.modules and "plant" not in sys.modules
    with zipfile.ZipFile(fmus[0]) as z:
        private = z.read("resources/slavemodule.txt").decode().strip()
        assert f"resources/{private}_law/__init__.py" in z.namelist()


#: pythonfmu's own README example (pythonfmu 0.7), verbatim apart from this comment
PYTHONFMU_README = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Boolean, Integer, Real, String


class PythonSlave(Fmi2Slave):

    author = "John Doe"
    description = "A simple description"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)

        self.intOut = 1
        self.realOut = 3.0
        self.booleanVariable = True
        self.stringVariable = "Hello World!"
        self.register_variable(Integer("intOut", causality=Fmi2Causality.output))
        self.register_variable(Real("realOut", causality=Fmi2Causality.output))
        self.register_variable(Boolean("booleanVariable", causality=Fmi2Causality.local))
        self.register_variable(String("stringVariable", causality=Fmi2Causality.local))

    def do_step(self, current_time, step_size):
        return True
'''


def test_pythonfmus_own_example_builds_valid_in_both_editions(tmp_path, capsys):
    """pythonfmu writes its Integer, Boolean and String variables without a variability
    (continuous: invalid) and its outputs without InitialUnknowns; the build repairs both."""
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    (tmp_path / "pythonslave.py").write_text(PYTHONFMU_README)
    assert main(["build", str(tmp_path / "pythonslave.py"), "--fmi3"]) == 0
    assert capsys.readouterr().err.splitlines() == [
        "note: pythonslave.py: Real variables without a unit: realOut (declare them in UNITS if they have one)"]
    for fmu in (tmp_path / "PythonSlave.fmu", tmp_path / "fmi3" / "PythonSlave.fmu"):
        assert validate_fmu(str(fmu)) == []
        res = simulate_fmu(str(fmu), stop_time=1.0, step_size=0.5)
        assert (res["realOut"][-1], res["intOut"][-1]) == (3.0, 1)


KIT_PLANT = '''
"""A first-order lag written on the slave kit: tau y' = K u - y."""
import math

from controllers_fmu.slavekit import INPUT, OUTPUT, PARAMETER, ModelSlave, scalar


class Lag:
    def __init__(self, K, tau):
        self.K, self.tau, self.y = K, tau, 0.0

    def step(self, u, h):
        self.y = self.K * u + (self.y - self.K * u) * math.exp(-h / self.tau)
        return self.y


class FirstOrderLag(ModelSlave):
    UNITS = {"u": "V"}
    VARIABLES = (
        scalar("K", 2.0, "static gain [m/V]", PARAMETER),
        scalar("tau", 0.5, "time constant [s]", PARAMETER),
        scalar("u", 0.0, "input", INPUT),
        scalar("y", 0.0, "output [m]", OUTPUT),
    )

    def make_model(self):
        return Lag(self.K, self.tau)

    def advance(self, current_time, step_size):
        self.y = self.model.step(self.u, step_size)
'''


def test_a_slave_kit_file_builds_in_both_editions(tmp_path, capsys):
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    (tmp_path / "lag.py").write_text(KIT_PLANT)
    assert main(["build", str(tmp_path / "lag.py"), "--fmi3", "--out", str(tmp_path / "out")]) == 0
    for fmu in (tmp_path / "out" / "FirstOrderLag.fmu", tmp_path / "out" / "fmi3" / "FirstOrderLag.fmu"):
        assert validate_fmu(str(fmu)) == []
        assert {k: _units(fmu)[k] for k in ("K", "tau", "u", "y")} == {"K": "m/V", "tau": "s", "u": "V", "y": "m"}
        res = simulate_fmu(str(fmu), stop_time=1.0, step_size=0.1, start_values={"u": 1.0})
        assert res["y"][-1] == pytest.approx(2.0 * (1 - math.exp(-1.0 / 0.5)), abs=1e-12)


PLAIN = EXAMPLE / "thermal.py"


def _with_line(text, after, line):
    return text.replace(after, after + "\n" + line, 1)


@pytest.mark.parametrize("edit, expected", [
    (lambda t: _with_line(t, "import math", "import pandas"), "thermal.py: line 14: imports 'pandas'"),
    (lambda t: _with_line(t, "import math", "from cosim.engine.run import run"), "thermal.py: line 14: imports 'cosim.engine.run'"),
    (lambda t: t.replace("        return True", "        import requests\n        return True"),
     "imports 'requests'"),
    (lambda t: _with_line(t, "import math", "from controllers_fmu.adrc import linear_adrc"),
     "imports 'controllers_fmu.adrc'"),
    (lambda t: t.replace('"T": "K"}', '"T": "K", "Tx": "K"}'), "UNITS names 'Tx', which is not a variable of ThermalPlant"),
    (lambda t: t.replace('UNITS = {', 'UNITS = dict(a="K") or {'), "line 18: UNITS must be a literal dict"),
    (lambda t: t.replace('"T": "K"}', '"T": "furlong"}'), "UNITS gives 'T' the unit 'furlong': unknown unit symbol"),
    (lambda t: t.replace("(Fmi2Slave)", "(object)"), "expected exactly one class derived from Fmi2Slave or ModelSlave"),
    (lambda t: t + "\ndef broken(:\n", "invalid syntax"),
], ids=["pandas", "cosim", "import-in-a-method", "pure-package", "units-typo", "units-not-literal", "unit-unreadable",
        "no-class",
        "syntax"])
def test_a_bad_file_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, edit, expected):
    (tmp_path / "thermal.py").write_text(edit(PLAIN.read_text()))
    assert main(["build", str(tmp_path / "thermal.py"), "--fmi3"]) == 2
    assert expected in _one_error_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["thermal.py"]


def test_a_bad_import_in_a_local_module_names_that_module(tmp_path, capsys):
    (tmp_path / "plant.py").write_text(PLANT_WITH_HELPER)
    (tmp_path / "law.py").write_text("import yaml\nGAIN = 1.0\n")
    assert main(["build", str(tmp_path / "plant.py")]) == 2
    assert f"{tmp_path / 'law.py'}: line 1: imports 'yaml'" in _one_error_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["law.py", "plant.py"]


def test_a_file_it_did_not_write_is_not_replaced(example, capsys):
    foreign = example / "ThermalPlant.fmu"
    foreign.write_bytes(b"the user's own file")
    assert main(["build", str(example / "thermal.py")]) == 2
    assert "was not built by cosim build" in _one_error_line(capsys)
    assert foreign.read_bytes() == b"the user's own file"
    assert main(["build", str(example / "thermal.py")]) == 2  # and again: still refused, unchanged
    capsys.readouterr()
    assert main(["build", str(example / "thermal.py"), "--force"]) == 0
    assert zipfile.is_zipfile(foreign)
    capsys.readouterr()
    assert main(["build", str(example / "thermal.py")]) == 0  # its own file is rebuilt


def test_a_scenario_naming_a_bad_file_names_the_key(example, fmu_dir, tmp_path, capsys):
    (example / "thermal.py").write_text(_with_line(PLAIN.read_text(), "import math", "import pandas"))
    assert main(["run", str(example / "thermal.toml"), "--out", str(tmp_path / "run"), "--fmu-dir", str(fmu_dir)]) == 2
    line = _one_error_line(capsys)
    assert "components.plant.fmu:" in line and "line 14: imports 'pandas'" in line
    assert not (tmp_path / "run").exists()


def test_the_docs_commands_run(example, fmu_dir, tmp_path):
    """The shell commands of docs/own_plant.md, in the example's folder (``--set`` when
    ``cosim run`` has it; issue 21's ux part)."""
    doc = (Path(__file__).parents[2] / "docs" / "own_plant.md").read_text()
    blocks = [b.split("```", 1)[0] for b in doc.split("```sh\n")[1:]]
    commands = [line for b in blocks for line in b.splitlines() if line.startswith("cosim ")]
    assert any(c.startswith("cosim build") for c in commands) and any(c.startswith("cosim run") for c in commands)
    has_set = "--set" in subprocess.run([sys.executable, "-m", "cosim", "run", "--help"], capture_output=True,
                                        text=True).stdout
    env = {**os.environ, "COSIM_FMU_DIR": str(fmu_dir), "COSIM_RESULTS_DIR": str(tmp_path / "results")}
    ran = 0
    for command in commands:
        if "--set" in command and not has_set:
            continue
        argv = command.replace("docs/examples/thermal/", "").split()
        done = subprocess.run([sys.executable, "-m", "cosim", *argv[1:]], cwd=example, env=env,
                              capture_output=True, text=True)
        assert done.returncode == 0, (command, done.stderr)
        ran += 1
    assert ran >= 2
    if not has_set:
        pytest.skip("cosim run has no --set on this branch yet: the doc's --set commands were not run")
    import csv
    import json

    with open(example / "runs" / "sweep" / "summary.csv", newline="") as f:
        swept = {float(row["controller.omega_c"]): float(row["settling_s"]) for row in csv.DictReader(f)}
    assert swept == pytest.approx({0.1: 41.1, 0.2: 20.0, 0.4: 9.8}, abs=0.05)
    for wc, settling in ((0.1, 41.1), (0.2, 20.0), (0.4, 9.8)):  # the doc's table, from its own runs
        run = example / "runs" / f"wc_{wc}"
        assert json.loads((run / "run.json").read_text())["overrides"] == {"controller.omega_c": wc}
        assert json.loads((run / "metrics.json").read_text())["settling_s"] == pytest.approx(settling, abs=0.05)


def test_the_docs_python_runs(example, fmu_dir, monkeypatch, capsys):
    """The doc's Python example (load_scenario with set=, run, to_pandas), in the example's folder."""
    pytest.importorskip("pandas")
    doc = (Path(__file__).parents[2] / "docs" / "own_plant.md").read_text()
    code = next(b.split("```", 1)[0] for b in doc.split("```python\n") if "to_pandas" in b)
    monkeypatch.chdir(example)
    monkeypatch.setenv("COSIM_FMU_DIR", str(fmu_dir))
    exec(compile(code.replace("docs/examples/thermal/", ""), "own_plant.md", "exec"), {})
    units, peak = capsys.readouterr().out.split()[-2:]
    assert units == "K" and float(peak) == pytest.approx(303.15, abs=1e-3)


DOC = Path(__file__).parents[2] / "docs" / "own_plant.md"


def _variant(example, order=1, b0=0.005, omega_c=0.2):
    """The example scenario with LinearADRC's order, b0 and omega_c replaced."""
    text = (example / "thermal.toml").read_text()
    old = "order = 1, b0 = 0.005, omega_c = 0.2,"
    assert old in text
    path = example / f"variant_{order}_{b0:g}_{omega_c:g}.toml"
    path.write_text(text.replace(old, f"order = {order}, b0 = {b0!r}, omega_c = {omega_c!r},"))
    return path


@pytest.mark.parametrize("order, b0, omega_c, settling_s, peak_K, power_W", [
    (1, 0.005, 0.1, 41.1, 303.15, 200.0),
    (1, 0.005, 0.2, 20.0, 303.15, 400.0),
    (1, 0.005, 0.4, 9.8, 303.15, 800.0),
    (2, 0.005, 0.2, 69.9, 304.49, None),   # LinearADRC's default order on this first-order plant
    (1, 0.05, 0.2, 89.6, 306.06, None),    # b0 ten times too large
])
def test_the_docs_numbers_hold(example, fmu_dir, order, b0, omega_c, settling_s, peak_K, power_W):
    """Each number docs/own_plant.md states about the example's loop, measured."""
    import cosim

    result = cosim.run(cosim.load_scenario(_variant(example, order, b0, omega_c), fmu_dir=fmu_dir),
                       figures=False)
    assert result.metrics["settling_s"] == pytest.approx(settling_s, abs=0.05)
    assert result.metrics["T_peak_K"] == pytest.approx(peak_K, abs=0.005)
    if power_W is not None:
        assert result.metrics["power_peak_W"] == pytest.approx(power_W, rel=1e-9)
    doc = DOC.read_text()
    assert f"{settling_s}" in doc


def test_the_docs_slave_kit_plant_computes_as_the_plain_one(tmp_path, capsys):
    """The slave-kit version of the plant in docs/own_plant.md builds, validates and gives
    the plain pythonfmu file's temperatures."""
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    kit = next(b.split("```", 1)[0] for b in DOC.read_text().split("```python\n") if "ModelSlave)" in b)
    (tmp_path / "kit").mkdir()
    (tmp_path / "kit" / "mass.py").write_text(kit)
    (tmp_path / "plain").mkdir()
    shutil.copy(PLAIN, tmp_path / "plain")
    assert main(["build", str(tmp_path / "kit"), str(tmp_path / "plain")]) == 0
    runs = []
    for fmu in (tmp_path / "kit" / "ThermalMass.fmu", tmp_path / "plain" / "ThermalPlant.fmu"):
        assert validate_fmu(str(fmu)) == []
        assert _units(fmu)["T"] == "K" and _units(fmu)["C"] == "J/K"
        runs.append(simulate_fmu(str(fmu), stop_time=50.0, output_interval=1.0, start_values={"P": 20.0})["T"])
    np.testing.assert_array_equal(runs[0], runs[1])


def test_a_scenario_runs_the_fmi3_edition_of_the_file(example, fmu_dir, tmp_path, capsys):
    """``fmi = "3.0"`` on a component naming ``thermal.py``: its FMI 3.0 edition is built into
    ``<fmu-dir>/fmi3/user/`` and gives the FMI 2.0 edition's signals."""
    text = (example / "thermal.toml").read_text()
    old = 'fmu = "thermal.py"\nstep'
    assert old in text
    (example / "thermal3.toml").write_text(text.replace(old, 'fmu = "thermal.py"\nfmi = "3.0"\nstep'))
    for name in ("thermal", "thermal3"):
        assert main(["run", str(example / f"{name}.toml"), "--out", str(tmp_path / name), "--fmu-dir", str(fmu_dir),
                     "--no-figures", "--quiet"]) == 0
    assert list((fmu_dir / "fmi3" / "user").glob("*/ThermalPlant.fmu"))
    assert (tmp_path / "thermal3" / "signals.csv").read_text() == (tmp_path / "thermal" / "signals.csv").read_text()


@pytest.mark.parametrize("argv, expected", [
    (["build", "{tmp}/nosuch.py"], "nosuch.py: no such file"),
    (["build", "{tmp}/notes.txt"], "notes.txt: expected a Python file ending in .py"),
    (["build", "{tmp}/empty"], "empty: no .py file in this folder defines a class derived from Fmi2Slave"),
    (["build", "{tmp}/thermal.py", "--fmu-dir", "{tmp}/fmus"], "--fmu-dir is for the shipped slaves"),
    (["build", "--out", "{tmp}/out"], "--out and --fmi3 need FILE"),
    (["build", "--fmi3"], "--out and --fmi3 need FILE"),
    (["build", "{tmp}/thermal.py", "--out", "{tmp}/notes.txt"], "notes.txt exists and is not a folder"),
    (["build", "{tmp}/thermal.py", "{tmp}/again"], "two files define the class ThermalPlant"),
], ids=["missing", "not-python", "folder-without-slaves", "fmu-dir", "out-without-file", "fmi3-without-file",
        "out-a-file", "same-class-twice"])
def test_bad_build_arguments_are_one_line_exit_2(tmp_path, capsys, argv, expected):
    (tmp_path / "notes.txt").write_text("not python")
    (tmp_path / "empty").mkdir()
    (tmp_path / "again").mkdir()
    shutil.copy(PLAIN, tmp_path)
    shutil.copy(PLAIN, tmp_path / "again")
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    assert main([a.format(tmp=tmp_path) for a in argv] + (["--out", str(tmp_path / "out")]
                                                         if argv[-1].endswith("again") else [])) == 2
    assert expected in _one_error_line(capsys)
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before
