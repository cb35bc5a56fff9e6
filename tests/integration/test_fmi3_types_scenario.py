"""The scenario's reading of FMI 3.0 FMUs (issue 22): a variable the master cannot exchange
refuses the FMU only when the scenario uses it, and the error names it; the edition of an
FMU named by path is read from the file; an FMU with Scheduled Execution only is refused
naming it and its Clocks; an array sized by a structural parameter takes its start value.

The FMUs are the C test FMUs of ``tests/integration/c_fmus3/`` (README there), built by the
session fixture ``c_fmus3``; the FMI 2.0 twins of the load faults by ``fault_fmus2``.
"""
from __future__ import annotations

import pytest

import cosim
from c_fmus3 import FAULT_NAMES, FAULT_NAMES_FMI2, TYPE_CASE_NAMES, scenario_text
from c_fmus3 import c_fmus3, fault_fmus2  # noqa: F401  (session fixtures)
from cosim.errors import ScenarioError


def _load(tmp_path, components, **kw):
    path = tmp_path / "s.toml"
    path.write_text(scenario_text(components, **kw))
    return cosim.load_scenario(path)


def _error(tmp_path, components, **kw):
    with pytest.raises(ScenarioError) as info:
        _load(tmp_path, components, **kw)
    message = str(info.value)
    assert "\n" not in message and message.startswith(str(tmp_path / "s.toml"))
    return message


@pytest.mark.parametrize("name", TYPE_CASE_NAMES + FAULT_NAMES)
def test_new_c_fmu3_validates_with_no_problem(c_fmus3, name):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(c_fmus3[name])) == []


@pytest.mark.parametrize("name", FAULT_NAMES_FMI2)
def test_fmi2_fault_fmu_validates_with_no_problem(fault_fmus2, name):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fault_fmus2[name])) == []


# ---- the edition is read from the file ------------------------------------------------------


@pytest.mark.parametrize("fmi", [None, "3.0"])
def test_a_path_to_an_fmi3_fmu_needs_no_fmi_key(c_fmus3, tmp_path, fmi):
    table = {"fmu": c_fmus3["Arrays3"], **({"fmi": fmi} if fmi else {})}
    scenario = _load(tmp_path, {"a": table}, signals=["a.total"])
    assert scenario.component("a").fmi == "3.0"
    assert scenario.component("a").variable("y[3]").element == (2, 3)


def test_a_path_to_an_fmi2_fmu_stays_fmi2_without_the_key(fault_fmus2, tmp_path):
    scenario = _load(tmp_path, {"a": {"fmu": fault_fmus2["BadGuid2"]}}, signals=["a.t"])
    assert scenario.component("a").fmi == "2.0"


def test_an_fmi_key_that_contradicts_the_file_is_refused(c_fmus3, tmp_path):
    message = _error(tmp_path, {"a": {"fmu": c_fmus3["Arrays3"], "fmi": "2.0"}})
    assert "components.a.fmu: expected an FMI 2.0 co-simulation FMU" in message
    assert 'is an FMI 3.0 FMU (set fmi = "3.0" to run it)' in message


# ---- Scheduled Execution and Clocks ---------------------------------------------------------


def test_a_scheduled_execution_only_fmu_is_refused_naming_it_and_its_clocks(c_fmus3, tmp_path):
    message = _error(tmp_path, {"c": {"fmu": c_fmus3["Clocks3"]}})
    assert "components.c.fmu: expected an FMI 3.0 co-simulation FMU" in message
    assert "is a Scheduled Execution FMU (Clocks: tick), which the master does not run" in message


def test_an_unused_clock_does_not_refuse_its_fmu_and_a_used_one_is_named(c_fmus3, tmp_path):
    scenario = _load(tmp_path, {"t": {"fmu": c_fmus3["Types3"]}})
    assert "tick" not in scenario.component("t").variables
    message = _error(tmp_path, {"t": {"fmu": c_fmus3["Types3"]}}, signals=["t.tick"])
    assert ("recording.signals[0]: variable 'tick' of component 't' is of type Clock: expected a "
            "scalar or an array of known size of type") in message


@pytest.mark.parametrize("use", ["inputs", "parameters", "connection", "event"])
def test_each_use_of_a_variable_the_master_cannot_exchange_names_it(c_fmus3, tmp_path, use):
    t = {"fmu": c_fmus3["Types3"]}
    a = {"fmu": c_fmus3["Arrays3"]}
    cases = {
        "inputs": ({"t": {**t, "inputs": {"tick": 1}}}, {}, "components.t.inputs.tick"),
        "parameters": ({"t": {**t, "parameters": {"tick": 1}}}, {}, "components.t.parameters.tick"),
        "connection": ({"t": t, "a": a}, {"connections": [("a.steps", "t.tick")]}, "connections[0].to"),
        "event": ({"t": t}, {"extra": '[[events]]\nat = 0.01\nset = { "t.tick" = 1 }\n'},
                  "events[0].set.t.tick"),
    }
    components, kw, key = cases[use]
    message = _error(tmp_path, components, **kw)
    assert f"{key}: variable 'tick' of component 't' is of type Clock" in message


# ---- arrays sized by a structural parameter --------------------------------------------------


def test_an_array_sized_by_a_structural_parameter_takes_its_start_value(c_fmus3, tmp_path):
    scenario = _load(tmp_path, {"z": {"fmu": c_fmus3["Sized3"], "inputs": {"w": [3.0, 4.0]}},
                                "s": {"fmu": c_fmus3["Structural3"]}}, signals=["z.total", "s.y"])
    assert scenario.component("z").inputs == {"w[1]": 3.0, "w[2]": 4.0}
    assert [name for c, name in scenario.record if c == "s"] == ["y[1]", "y[2]", "y[3]"]
    message = _error(tmp_path, {"s": {"fmu": c_fmus3["Structural3"]}}, signals=["s.y[4]"])
    assert "unknown variable 'y[4]' of component 's' (array 'y' has elements y[1] to y[3])" in message


@pytest.mark.parametrize("value, expected", [(0, "expected an integer >= 1, got 0"),
                                             (2.5, "expected an integer")])
def test_a_structural_size_that_is_no_positive_integer_is_refused(c_fmus3, tmp_path, value, expected):
    message = _error(tmp_path, {"s": {"fmu": c_fmus3["Structural3"], "parameters": {"n": value}}})
    assert f"components.s.parameters.n: {expected}" in message
