"""The master's FMI 3.0 path on FMI 3.0 co-simulation FMUs written in C (``tests/c_fmus3.py``,
``tests/integration/c_fmus3/README.md``): arrays of every exchanged type (Float64, Int32,
Enumeration, Boolean, String) as parameters, inputs, events, connections and recorded
signals, an FMU that ends the run with ``terminateSimulation``, one that returns a warning,
and the scenarios the master refuses.

The references are independent of the master:

* ``fmpy.simulate_fmu`` of one Arrays3 with the same start values (fmpy sets and records
  whole arrays; it records no Strings);
* :func:`arrays3`, the README's equations of Arrays3 in Python, over the master's row
  semantics: the row at ``t_j`` holds the outputs after the step that ended at ``t_j``
  (the initial outputs at ``t_0``), so it sees the events of the base steps before ``j``;
  under Gauss-Seidel the second component gets the first one's outputs of the same row,
  under Jacobi those of the row before (at ``t_0``: the same row, set in Initialization
  Mode); a second component at twice the base step shows its outputs of its last
  communication point (:func:`reference_chain`).
"""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import cosim
from toml_text import toml_value
from c_fmus3 import NAMES, c_fmus3  # noqa: F401  (c_fmus3: the session fixture)
from cosim.errors import ScenarioError

STOP, STEP = 0.06, 0.01
N_ROWS = 7

#: Arrays3's parameters and inputs at their start values, by element (README)
ARRAYS3_STARTS = {"k[1]": 1.0, "k[2]": 2.0, "k[3]": 3.0, "shift": 10, "suffix": "!",
                  "u[1]": 0.5, "u[2]": 1.5, "u[3]": 2.5, "v": 0.0,
                  "n[1,1]": 1, "n[1,2]": 2, "n[2,1]": 3, "n[2,2]": 4, "e[1]": 1, "e[2]": 3,
                  "b[1]": False, "b[2]": True, "b[3]": True, "s[1]": "a", "s[2]": "b"}

#: Arrays3's outputs, by element
ARRAYS3_OUTPUTS = ("y[1]", "y[2]", "y[3]", "total", "m[1,1]", "m[1,2]", "m[2,1]", "m[2,2]", "steps",
                   "e_out[1]", "e_out[2]", "c[1]", "c[2]", "c[3]", "r[1]", "r[2]")


def arrays3(x, t, steps):
    """Arrays3's outputs (README) from its parameters and inputs ``x`` (by element), its time
    ``t`` and the steps done."""
    y = [x[f"k[{i}]"] * x[f"u[{i}]"] + x["v"] * t for i in (1, 2, 3)]
    out = {f"y[{i}]": y[i - 1] for i in (1, 2, 3)}
    out["total"] = y[0] + y[1] + y[2]
    out.update({f"m[{i},{j}]": x[f"n[{j},{i}]"] + x["shift"] for i in (1, 2) for j in (1, 2)})
    out["steps"] = steps
    out.update({f"e_out[{i}]": x[f"e[{3 - i}]"] for i in (1, 2)})
    out.update({f"c[{i}]": not x[f"b[{4 - i}]"] for i in (1, 2, 3)})
    out.update({f"r[{i}]": x[f"s[{3 - i}]"] + x["suffix"] for i in (1, 2)})
    return out


def _values_at(j, given, events):
    """A component's parameters and inputs seen by its row ``j``: the starts, the scenario's
    values ``given``, and the events ``[(base step, {element: value})]`` of the steps < j."""
    x = {**ARRAYS3_STARTS, **given}
    for step, values in events:
        if step < j:
            x.update(values)
    return x


def reference_chain(first, second, wiring, coupling, ratio=1):
    """The rows ``[(t_j, {"a.<output>": value, "b.<output>": value})]`` of the chain a -> b
    by :func:`arrays3`. ``first``/``second``: ``(given, events)`` of each; ``wiring``:
    ``{b input element: a output element}``; b steps every ``ratio`` base steps, and its
    row ``j`` holds its outputs at its last communication point ``c <= j``: after its step
    from base step ``c - ratio``, which saw b's events up to that step and a's outputs of
    the row after it (Gauss-Seidel: a has stepped first) or of that row (Jacobi)."""
    a_rows = [arrays3(_values_at(j, *first), j * STEP, j) for j in range(N_ROWS)]
    rows = []
    for j in range(N_ROWS):
        c = j - j % ratio
        began = c - ratio
        source = a_rows[0] if c == 0 else a_rows[began + 1 if coupling == "gauss-seidel" else began]
        x = _values_at(0 if c == 0 else began + 1, *second)
        x.update({dst: source[src] for dst, src in wiring.items()})
        b = arrays3(x, c * STEP, c // ratio)
        rows.append((j * STEP, {**{f"a.{k}": v for k, v in a_rows[j].items()},
                                **{f"b.{k}": v for k, v in b.items()}}))
    return rows




def scenario_text(components, connections=(), events=(), signals=(), stop=STOP):
    """A scenario file's text: ``components`` ``{name: {"fmu": path, key: value}}``,
    ``connections`` ``[(from, to)]``, ``events`` ``[(at, {ref: value})]``."""
    parts = [f'[experiment]\nname = "c3"\nstop = {stop!r}\nbase_step = {STEP!r}\n']
    for name, table in components.items():
        body = "".join(f"{k} = {toml_value(str(v) if k == 'fmu' else v)}\n" for k, v in table.items())
        parts.append(f'[components.{name}]\nfmi = "3.0"\n{body}')
    parts += [f"[[connections]]\nfrom = {json.dumps(s)}\nto = {json.dumps(d)}\n" for s, d in connections]
    parts += [f"[[events]]\nat = {at!r}\nset = {toml_value(values)}\n" for at, values in events]
    parts.append(f"[recording]\nsignals = {toml_value(list(signals))}\n")
    return "\n".join(parts)


def write_scenario(tmp_path, text, name="c3.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


# ---- the FMUs themselves --------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_c_fmu3_validates_with_no_problem(c_fmus3, name):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(c_fmus3[name])) == []
    md = read_model_description(str(c_fmus3[name]))
    assert md.fmiVersion == "3.0" and md.coSimulation.modelIdentifier == name
    assert all(v.description for v in md.modelVariables)  # every variable documented (unit in it)


# ---- one Arrays3 against fmpy -----------------------------------------------------------

SINGLE_CASES = {  # start values of whole arrays (fmpy's start_values and the scenario's) and
    # a step of the input v: (time, value) as fmpy's input signal and the scenario's event
    "starts": ({}, None),
    "set": ({"k": [2.0, -1.0, 0.25], "shift": -3, "u": [1.0, 2.0, 4.0], "v": 0.5,
             "n": [5, 6, 7, 8], "e": [2, 1], "b": [True, False, False]}, None),
    "v steps": ({"k": [1.0, 4.0, -2.0], "n": [-1, 0, 1, 2]}, (0.02, 1.5)),
}


def _fmpy_input(v_step):
    """fmpy's input signal for v: 0, then the step's value from its time on."""
    if v_step is None:
        return None
    at, value = v_step
    return np.array([(0.0, 0.0), (at, 0.0), (at, value), (STOP, value)], dtype=[("time", float), ("v", float)])


@pytest.mark.parametrize("case", sorted(SINGLE_CASES))
def test_one_arrays3_equals_fmpy_row_by_row(c_fmus3, tmp_path, case):
    from fmpy import simulate_fmu

    values, v_step = SINGLE_CASES[case]
    params = {k: v for k, v in values.items() if k in ("k", "shift")}
    inputs = {k: v for k, v in values.items() if k not in params}
    table = {"fmu": c_fmus3["Arrays3"], "parameters": params, "inputs": inputs}
    events = [(v_step[0], {"a.v": v_step[1]})] if v_step else []
    names = [n for n in ARRAYS3_OUTPUTS if not n.startswith("r[")]  # fmpy records no String
    path = write_scenario(tmp_path, scenario_text({"a": table}, events=events, signals=[f"a.{n}" for n in names]))
    got = cosim.run(cosim.load_scenario(path)).signals
    ref = simulate_fmu(str(c_fmus3["Arrays3"]), stop_time=STOP, step_size=STEP, output_interval=STEP,
                       start_values=values, input=_fmpy_input(v_step), timeout=30)
    assert len(got) == len(ref) == N_ROWS
    np.testing.assert_array_equal(got["time"], ref["time"])
    for name in names:
        array, _, index = name.partition("[")
        column = ref[array].reshape(N_ROWS, -1)  # row-major, as FMI 3.0 serialises arrays
        k = 0 if not index else np.ravel_multi_index([int(i) - 1 for i in index[:-1].split(",")],
                                                     ref[array].shape[1:])
        np.testing.assert_allclose(got[f"a.{name}"], column[:, k], rtol=1e-15, atol=1e-15, err_msg=name)
    if v_step:  # the step reached the rows after its time, in fmpy and in the master alike
        assert got["a.total"][3] != got["a.total"][2] == got["a.total"][0]


# ---- Arrays3 -> Arrays3: every type's elements connected, parameters and events ---------

WHOLE = {f"{i}": o for i, o in [("u[1]", "y[1]"), ("u[2]", "y[2]"), ("u[3]", "y[3]"),
                                ("n[1,1]", "m[1,1]"), ("n[1,2]", "m[1,2]"), ("n[2,1]", "m[2,1]"),
                                ("n[2,2]", "m[2,2]"), ("e[1]", "e_out[1]"), ("e[2]", "e_out[2]"),
                                ("b[1]", "c[1]"), ("b[2]", "c[2]"), ("b[3]", "c[3]"),
                                ("s[1]", "r[1]"), ("s[2]", "r[2]")]}
#: one element of each array connected, crosswise; the others keep their values and take events
CROSSED = {"u[1]": "y[3]", "n[1,2]": "m[2,1]", "e[2]": "e_out[1]", "b[3]": "c[1]", "s[1]": "r[2]"}

A_GIVEN = {"k[3]": 5.0, "shift": 100, "suffix": "?", "v": 2.0, "u[1]": 1.0, "u[2]": 2.0, "u[3]": 3.0,
           "n[1,2]": 7, "s[2]": "hello world", "b[1]": True, "e[1]": 2, "e[2]": 2}
A_EVENTS = [(0.02, {"u[2]": 4.0, "n[2,1]": -5, "b[3]": False, "s[1]": "x y", "k[1]": 3.0, "e[1]": 3,
                    "shift": 50, "suffix": "#"}),
            (0.04, {"v": -1.0, "n[1,1]": 9, "b[2]": False, "s[2]": "z"})]
B_GIVEN = {"k[2]": 0.5}
B_EVENTS = [(0.03, {"k[1]": -2.0, "suffix": ""})]
#: events on the second component's unconnected elements (crossed wiring only)
B_UNCONNECTED_EVENTS = [(0.01, {"u[2]": 8.0, "n[2,2]": -1, "e[1]": 2, "b[1]": True, "s[2]": "q"})]


def _chain(c_fmus3, tmp_path, wiring, coupling, ratio=1):
    b_events = B_EVENTS + (B_UNCONNECTED_EVENTS if wiring is CROSSED else [])
    b_inputs = {} if wiring is WHOLE else {"u[3]": -1.5, "s[2]": "start"}
    fmu = c_fmus3["Arrays3"]
    a_params = {k: v for k, v in A_GIVEN.items() if k in ("k[3]", "shift", "suffix")}
    a_inputs = {k: v for k, v in A_GIVEN.items() if k not in a_params}
    components = {"a": {"fmu": fmu, "parameters": a_params, "inputs": a_inputs},
                  "b": {"fmu": fmu, "step": ratio * STEP, "parameters": B_GIVEN, "inputs": b_inputs}}
    if not b_inputs:
        del components["b"]["inputs"]
    events = [(at, {f"a.{k}": v for k, v in values.items()}) for at, values in A_EVENTS]
    events += [(at, {f"b.{k}": v for k, v in values.items()}) for at, values in b_events]
    signals = [f"{c}.{n}" for c in "ab" for n in ARRAYS3_OUTPUTS]
    text = scenario_text(components, [(f"a.{o}", f"b.{i}") for i, o in wiring.items()], events, signals)
    path = write_scenario(tmp_path, text)
    steps = lambda evs: [(round(at / STEP), values) for at, values in evs]  # noqa: E731
    ref = reference_chain((A_GIVEN, steps(A_EVENTS)), ({**B_GIVEN, **b_inputs}, steps(b_events)), wiring,
                          coupling, ratio)
    return path, signals, ref


@pytest.mark.parametrize("ratio", [1, 2], ids=["single-rate", "b-at-twice-the-step"])
@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("wiring", [WHOLE, CROSSED], ids=["whole-arrays", "crossed-elements"])
def test_chained_arrays3_equal_the_documented_functions_row_by_row(c_fmus3, tmp_path, wiring, coupling, ratio):
    path, signals, ref = _chain(c_fmus3, tmp_path, wiring, coupling, ratio)
    result = cosim.run(cosim.load_scenario(path), coupling=coupling)
    assert result.completed and len(result.signals) == N_ROWS == len(ref)
    for row, (t, want) in zip(result.signals, ref):
        assert row["time"] == pytest.approx(t, abs=1e-15)
        for name in signals:
            got = row[name]
            if isinstance(want[name], float):
                assert got == pytest.approx(want[name], rel=1e-14, abs=1e-14), (t, name)
            else:
                assert got == want[name] and type(want[name])(got) == want[name], (t, name)


def test_chained_arrays3_signals_csv_names_every_element(c_fmus3, tmp_path):
    path, signals, ref = _chain(c_fmus3, tmp_path, CROSSED, "gauss-seidel")
    cosim.run(cosim.load_scenario(path), out_dir=tmp_path / "out", figures=False)
    with open(tmp_path / "out" / "signals.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert [h.split(" [")[0] for h in rows[0]] == ["time"] + signals
    assert rows[0][signals.index("a.y[2]") + 1] == "a.y[2] [m]"
    last = dict(zip(["time"] + signals, rows[-1]))
    t, want = ref[-1]
    assert (last["b.r[1]"], last["b.r[2]"]) == (want["b.r[1]"], want["b.r[2]"])
    assert int(last["a.m[1,1]"]) == want["a.m[1,1]"] and int(last["b.m[2,2]"]) == want["b.m[2,2]"]


def test_a_whole_2d_array_name_sets_its_elements_row_major(c_fmus3, tmp_path):
    table = {"fmu": c_fmus3["Arrays3"], "inputs": {"n": [11, 12, 13, 14]}}
    path = write_scenario(tmp_path, scenario_text({"a": table}, signals=["a.m"]))
    scenario = cosim.load_scenario(path)
    assert scenario.components[0].inputs == {"n[1,1]": 11, "n[1,2]": 12, "n[2,1]": 13, "n[2,2]": 14}
    assert scenario.components[0].variable("n[2,1]").element == (2, 4)
    row = cosim.run(scenario).signals[-1]
    assert [row[f"a.m[{i},{j}]"] for i in (1, 2) for j in (1, 2)] == [21, 23, 22, 24]  # transpose + 10


# ---- terminateSimulation and a warning ----------------------------------------------------


def test_terminate_simulation_ends_the_run_cleanly(c_fmus3, tmp_path):
    table = {"fmu": c_fmus3["Terminator3"], "parameters": {"stop_after": 4}}
    path = write_scenario(tmp_path, scenario_text({"term": table}, signals=["term.x", "term.steps"], stop=0.1))
    result = cosim.run(cosim.load_scenario(path), out_dir=tmp_path / "out", figures=False)
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    # the step from t = 0.03 s (the 4th) sets terminateSimulation: its outputs at its
    # lastSuccessfulTime, 0.04 s, are the last row
    assert result.completed and result.steps_done == 4 and info["error"] is None
    assert info["ended_by"].startswith("term ended the simulation at t = 0.04 s")
    assert result.signals["term.steps"].tolist() == [0, 1, 2, 3, 4]
    np.testing.assert_allclose(result.signals["term.x"], [0.0, 0.01, 0.02, 0.03, 0.04], rtol=1e-15)
    np.testing.assert_allclose(result.signals["time"], [0.0, 0.01, 0.02, 0.03, 0.04], rtol=1e-15)


def test_a_warning_of_fmi3_do_step_is_kept_and_the_run_goes_on(c_fmus3, tmp_path):
    table = {"fmu": c_fmus3["Warner3"], "parameters": {"warn_at": 2}, "inputs": {"u": 1.5}}
    path = write_scenario(tmp_path, scenario_text({"w": table}, signals=["w.y", "w.steps"]))
    result = cosim.run(cosim.load_scenario(path), out_dir=tmp_path / "out", figures=False)
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert result.completed and result.steps_done == N_ROWS - 1 and info["error"] is None
    assert result.signals["w.steps"].tolist() == list(range(N_ROWS))
    assert result.signals["w.y"].tolist() == [3.0] * N_ROWS
    warnings = info["fmu_warnings"]["w"]
    assert len(warnings) == 1 and "Warner3: step 2 is only approximate" in str(warnings[0])


# ---- scenarios the master refuses: one line naming the variable ----------------------------

def _bad(c_fmus3, kind):
    """``(components, connections, events)`` of a bad scenario and the words its error has."""
    a = {"fmu": c_fmus3["Arrays3"]}
    two = {"a": a, "b": dict(a)}
    return {
        "element out of range (connection)": (two, [("a.y[4]", "b.u[1]")], [],
                                              "unknown variable 'y[4]' of component 'a' (array 'y' "
                                              "has elements y[1] to y[3])"),
        "element out of range (2-D, input)": ({"a": {**a, "inputs": {"n[3,1]": 1}}}, [], [],
                                              "unknown variable 'n[3,1]' of component 'a' (array 'n' "
                                              "has elements n[1,1] to n[2,2])"),
        "element out of range (event)": ({"a": a}, [], [(0.01, {"a.s[3]": "x"})],
                                         "unknown variable 's[3]' of component 'a' (array 's' has "
                                         "elements s[1] to s[2])"),
        "type mismatch Int32 -> Float64": (two, [("a.m[1,1]", "b.u[1]")], [],
                                           "expected both ends of one type, 'a.m[1,1]' is Integer and "
                                           "'b.u[1]' is Real"),
        "type mismatch Boolean -> String": (two, [("a.c[1]", "b.s[1]")], [],
                                            "expected both ends of one type, 'a.c[1]' is Boolean and "
                                            "'b.s[1]' is String"),
        "type mismatch String -> Boolean": (two, [("a.r[2]", "b.b[3]")], [],
                                            "expected both ends of one type, 'a.r[2]' is String and "
                                            "'b.b[3]' is Boolean"),
        "type mismatch Enumeration -> Int32": (two, [("a.e_out[1]", "b.n[2,2]")], [],
                                               "expected both ends of one type, 'a.e_out[1]' is Enumeration "
                                               "and 'b.n[2,2]' is Integer"),
        "Boolean element set to a number": ({"a": a}, [], [(0.01, {"a.b[2]": 1})],
                                            "expected true or false for Boolean variable b[2], got 1"),
        "whole array given too few values": ({"a": {**a, "inputs": {"n": [1, 2, 3]}}}, [], [],
                                             "expected a list of 4 values for vector 'n', got 3"),
    }[kind]


BAD_KINDS = ["element out of range (connection)", "element out of range (2-D, input)",
             "element out of range (event)", "type mismatch Int32 -> Float64",
             "type mismatch Boolean -> String", "type mismatch String -> Boolean",
             "type mismatch Enumeration -> Int32", "Boolean element set to a number",
             "whole array given too few values"]


@pytest.mark.parametrize("kind", BAD_KINDS)
def test_bad_array_scenario_is_a_one_line_scenario_error(c_fmus3, tmp_path, kind):
    components, connections, events, words = _bad(c_fmus3, kind)
    path = write_scenario(tmp_path, scenario_text(components, connections, events))
    with pytest.raises(ScenarioError) as info:
        cosim.load_scenario(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}: ")
    assert words in message
