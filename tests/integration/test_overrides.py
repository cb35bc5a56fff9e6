"""Overrides: ``cosim run --set COMP.VAR=VALUE``, ``set=`` on :func:`cosim.run` and
:func:`cosim.load_scenario`; checked like the scenario's values, one line with the nearest
names for a typo, recorded in ``run.json``."""
from __future__ import annotations

import json

import numpy as np
import pytest

import cosim
from cosim.cli import main, parse_overrides
from cosim.errors import OptionError, ScenarioError
from cosim.outputs.results import read_signals

#: a short LinearADRC loop on the DC motor (scenarios/blocks/dc_motor_speed.toml, cut)
LOOP = """
[experiment]
name = "motor"
stop = 0.3
base_step = 0.001

[components.controller]
fmu = "LinearADRC"
parameters = {{ order = 1, b0 = 1250.0, omega_c = {omega_c}, k_eso = 5.0, Ts = 0.001, u_min = -24.0, u_max = 24.0 }}
inputs = {{ r = 200.0 }}

[components.plant]
fmu = "DCMotor"

[[connections]]
from = "plant.omega"
to = "controller.y"
[[connections]]
from = "controller.u"
to = "plant.V"

[recording]
signals = ["plant.omega", "controller.u"]

[[metrics]]
name = "peak_u"
kind = "max_abs"
signals = ["controller.u"]
window = [0.0, 0.3]
"""


def _run_cli(path, fmu_dir, out, *sets):
    args = ["run", str(path), "--out", str(out), "--fmu-dir", str(fmu_dir), "--no-figures", "--quiet"]
    for s in sets:
        args += ["--set", s]
    return main(args)


def test_set_on_the_command_line_equals_editing_the_file(fmu_dir, write_scenario, tmp_path, capsys):
    base = write_scenario(LOOP.format(omega_c=40.0), "base.toml")
    edited = write_scenario(LOOP.format(omega_c=80.0), "edited.toml")
    assert _run_cli(base, fmu_dir, tmp_path / "set", "controller.omega_c=80") == 0
    assert _run_cli(edited, fmu_dir, tmp_path / "edited") == 0
    assert _run_cli(base, fmu_dir, tmp_path / "plain") == 0
    by_set, by_file, plain = (read_signals(tmp_path / d / "signals.csv") for d in ("set", "edited", "plain"))
    assert by_set.tobytes() == by_file.tobytes()
    assert not np.array_equal(by_set["plant.omega"], plain["plant.omega"])
    info = json.loads((tmp_path / "set" / "run.json").read_text())
    assert info["overrides"] == {"controller.omega_c": 80}
    assert json.loads((tmp_path / "plain" / "run.json").read_text())["overrides"] == {}


@pytest.mark.parametrize("how", ["run", "load_scenario"])
def test_set_keyword_of_the_api(how, fmu_dir, write_scenario):
    base = write_scenario(LOOP.format(omega_c=40.0), "base.toml")
    edited = write_scenario(LOOP.format(omega_c=80.0), "edited.toml")
    values = {"controller.omega_c": 80.0}
    if how == "run":
        res = cosim.run(base, fmu_dir=fmu_dir, set=values)
    else:
        scn = cosim.load_scenario(base, fmu_dir=fmu_dir, set=values)
        assert scn.component("controller").parameters["omega_c"] == 80.0
        assert scn.overrides == values
        res = cosim.run(scn)
    ref = cosim.run(edited, fmu_dir=fmu_dir)
    assert res.signals.tobytes() == ref.signals.tobytes()


def test_a_vector_override(fmu_dir):
    from cosim.locations import scenario_root

    path = scenario_root() / "auv" / "hover.toml"
    scn = cosim.load_scenario(path, fmu_dir=fmu_dir, set={"plant.d_hang": [0.1, 0.2, 0.3]})
    params = scn.component("plant").parameters
    assert [params[f"d_hang[{i}]"] for i in (1, 2, 3)] == [0.1, 0.2, 0.3]
    with pytest.raises(ScenarioError, match=r"set\.plant\.d_hang: expected 3 values, got 2"):
        cosim.load_scenario(path, fmu_dir=fmu_dir, set={"plant.d_hang": [0.1, 0.2]})


def test_a_vector_on_the_command_line():
    assert parse_overrides(["p.v=[1, 2.5, 3]", "c.on=true", 'c.name="x y"', "c.word=abc"]) == \
        {"p.v": [1, 2.5, 3], "c.on": True, "c.name": "x y", "c.word": "abc"}


@pytest.mark.parametrize("text, message", [
    ("controller.b0", "expected COMP.VAR=VALUE"),
    ("b0=1", "expected COMP.VAR=VALUE"),
    ("controller.=1", "expected COMP.VAR=VALUE"),
    ("controller.omega_c=[1,2", "cannot read the value '[1,2'"),
])
def test_malformed_set_arguments(text, message):
    with pytest.raises(OptionError, match=message.replace("[", r"\[")):
        parse_overrides([text])


@pytest.mark.parametrize("value, message", [
    ("controller.omeg_c=1", "--set controller.omeg_c: unknown variable 'omeg_c' of component 'controller'; "
                            "did you mean 'omega_c' or 'omega_o'?"),
    ("contrller.b0=1", "--set contrller.b0: unknown component 'contrller' (expected one of: controller, "
                       "plant); did you mean 'controller'?"),
    ("plant.omega=1", "--set plant.omega: expected a parameter or an input, 'plant.omega' is output"),
    ("controller.y=1", "--set controller.y: expected a parameter or an unconnected input, 'controller.y' is "
                       "driven by plant.omega"),
    ("controller.omega_c=fast", "--set controller.omega_c: expected a number, got str 'fast'"),
    ("controller.order=1.5", "--set controller.order: expected an integer, got float 1.5"),
])
def test_a_bad_override_is_one_line_and_writes_nothing(value, message, fmu_dir, write_scenario, tmp_path,
                                                       capsys):
    path = write_scenario(LOOP.format(omega_c=40.0))
    out = tmp_path / "out"
    assert _run_cli(path, fmu_dir, out, value) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"cosim: error: {path}: {message}"]
    assert not out.exists()


def test_a_variable_typo_in_the_file_says_did_you_mean(fmu_dir, write_scenario):
    path = write_scenario(LOOP.format(omega_c=40.0).replace("k_eso = 5.0", "k_esso = 5.0"))
    with pytest.raises(ScenarioError, match=r"components\.controller\.parameters\.k_esso: unknown variable "
                                            r"'k_esso' of component 'controller'; did you mean 'k_eso'\?"):
        cosim.load_scenario(path, fmu_dir=fmu_dir)


def test_a_value_for_an_output_vector_names_its_causality(fmu_dir, write_scenario):
    """``parameters = { tau = 1.0 }`` on the controller's output vector tau: its causality,
    not 'expected a list of 3 values'."""
    from cosim.locations import scenario_root

    text = (scenario_root() / "auv" / "hover.toml").read_text()
    path = write_scenario(text.replace("parameters = { k1 = 3.2,", "parameters = { tau = 1.0, k1 = 3.2,"))
    with pytest.raises(ScenarioError) as info:
        cosim.load_scenario(path, fmu_dir=fmu_dir)
    assert str(info.value).endswith("components.controller.parameters.tau: expected a variable with "
                                    "causality parameter or structuralParameter, 'tau' is a vector of output")
