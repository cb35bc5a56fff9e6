"""FMI 3.0 types in a run, against fmpy (issue 22): Float32, Int8 to UInt64 and Binary as
parameters, inputs, outputs, connections, events and recorded signals (Types3), an array
sized by a structural parameter (Structural3, also one set in Configuration Mode), and a
step that ends the simulation inside itself (EarlyStop3). The FMUs are the C test FMUs of
``tests/integration/c_fmus3/`` (README there).

The reference is ``fmpy.simulate_fmu`` of the same FMU at the same step with the same
values (:func:`fmpy_rows`): its ``step_finished`` callback reads every output with fmpy's
getters at each communication point (fmpy's recorder keeps no Binary), applies the events
and, for a chain, first sets the second FMU's inputs to the first one's outputs of that row
(Types3's outputs are computed from its inputs when read, so this is the master's
Gauss-Seidel row of a chain a -> b). :func:`largest_difference` compares two
columns exactly: integers as Python integers (a 64-bit value above 2^53 is no double),
Float32 as float32, Binary byte for byte (the number of rows that differ).
"""
from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

import cosim
from c_fmus3 import c_fmus3, scenario_text  # noqa: F401  (c_fmus3: the session fixture)
from cosim.outputs.results import read_signals




STEP, STOP = 0.01, 0.08
N_ROWS = 9

#: Types3's type suffixes and numpy types (README)
KINDS = {"f32": np.float32, "i8": np.int8, "u8": np.uint8, "i16": np.int16, "u16": np.uint16,
         "i32": np.int32, "u32": np.uint32, "i64": np.int64, "u64": np.uint64, "bin": object}
OUTPUTS = [f"y_{k}" for k in KINDS]

#: the scenario's parameters of Types3 (TOML values: a UInt64 above 2^63 - 1 as a string,
#: Binary as hex) and the same values for fmpy
PARAMETERS = {"p_f32": 2.5, "p_i8": -128, "p_u8": 200, "p_i16": -30000, "p_u16": 65000,
              "p_i32": -2000000000, "p_u32": 4000000000, "p_i64": 9007199254740993,
              "p_u64": "18446744073709551600", "p_bin": "0102"}
INPUTS = {"u_f32": 0.1, "u_u64": "18446744073709551615", "u_i64": -9007199254740995, "u_bin": "ff00ee"}
#: an event at t = 0.03 s on a tunable UInt64 and Binary parameter
EVENT_AT, EVENT = 0.03, {"p_u64": "9223372036854775809", "p_bin": "abcdef"}


def fmpy_value(name, value):
    """A scenario value as fmpy's setters take it: a UInt64 string as an int, Binary hex as
    bytes (fmpy's start values take Binary as hex: :func:`fmpy_start`)."""
    if name.endswith("_bin"):
        return value if isinstance(value, bytes) else bytes.fromhex(value)
    return int(value) if name.endswith("64") and isinstance(value, str) else value


def fmpy_rows(fmu, start_values, stop=STOP, step=STEP, events=(), inputs_by_row=None, outputs=OUTPUTS):
    """``{output: [value of each row], "time": [...]}`` of ``fmpy.simulate_fmu`` of ``fmu``
    at ``step``, each row's outputs read with fmpy's getters at that communication point
    (the first after initialisation): ``events`` ``[(t, {name: value})]`` are set after
    the row at ``t`` (so the next row sees them, as in the master); ``inputs_by_row(k)``
    gives the inputs set before row ``k`` is read."""
    from fmpy import read_model_description, simulate_fmu

    md = read_model_description(str(fmu))
    vr = {v.name: v for v in md.modelVariables}
    rows = {n: [] for n in outputs}
    times = []

    def set_values(fmu_instance, values):
        for name, value in values.items():
            getattr(fmu_instance, f"set{vr[name].type}")([vr[name].valueReference], [fmpy_value(name, value)])

    def read_row(fmu_instance, time):
        times.append(time)
        for n in outputs:
            rows[n].append(getattr(fmu_instance, f"get{vr[n].type}")([vr[n].valueReference])[0])

    def finished(time, recorder):
        k = round(time / step)
        if inputs_by_row is not None:
            set_values(recorder.fmu, inputs_by_row(k))
        read_row(recorder.fmu, time)
        for at, values in events:
            if math.isclose(time, at):
                set_values(recorder.fmu, values)
        return True

    starts = {n: fmpy_value(n, v) for n, v in start_values.items()}
    if inputs_by_row is not None:
        starts.update(inputs_by_row(0))
    starts = {n: v.hex() if isinstance(v, bytes) else v for n, v in starts.items()}  # fmpy's start: hex
    _initial_row(fmu, starts, read_row)
    simulate_fmu(str(fmu), start_values=starts, stop_time=stop, output_interval=step, step_finished=finished)
    return {**rows, "time": times}


def _initial_row(fmu, starts, read_row):
    """``read_row`` of an fmpy instance initialised with ``starts`` as ``simulate_fmu`` does
    (its ``step_finished`` comes after each step only)."""
    from fmpy import extract, instantiate_fmu, read_model_description
    from fmpy.simulation import apply_start_values, settable_in_initialization_mode, \
        settable_in_instantiated

    md = read_model_description(str(fmu))
    inst = instantiate_fmu(extract(str(fmu)), md)
    try:
        rest = apply_start_values(inst, md, starts, settable=settable_in_instantiated)
        inst.enterInitializationMode(startTime=0.0)
        apply_start_values(inst, md, rest, settable=settable_in_initialization_mode)
        inst.exitInitializationMode()
        read_row(inst, 0.0)
        inst.terminate()
    finally:
        inst.freeInstance()


def largest_difference(ours, theirs):
    """The largest absolute difference of two columns, exact: integers as Python integers,
    floats as they are; Binary: the number of rows whose bytes differ."""
    ours, theirs = list(ours), list(theirs)
    assert len(ours) == len(theirs)
    if ours and isinstance(theirs[0], bytes):
        return sum(a != b for a, b in zip(ours, theirs))
    return max(abs(a - b) for a, b in zip(ours, theirs))


def _run(tmp_path, components, options=None, **kw):
    path = tmp_path / "types3.toml"
    path.write_text(scenario_text(components, **{"stop": STOP, "step": STEP, **kw}))
    out = tmp_path / "out"
    result = cosim.run(cosim.load_scenario(path), out_dir=out, figures=False, options=options)
    return result, out


def _event_extra(component):
    from toml_text import toml_value

    values = {f"{component}.{k}": v for k, v in EVENT.items()}
    return f"\n[[events]]\nat = {EVENT_AT!r}\nset = {toml_value(values)}\n"


@pytest.fixture(scope="module")
def types3_run(c_fmus3, tmp_path_factory):
    """One Types3 with :data:`PARAMETERS`, :data:`INPUTS` and the event, every output
    recorded: ``(result, out_dir)``."""
    tmp = tmp_path_factory.mktemp("types3")
    table = {"fmu": c_fmus3["Types3"], "parameters": PARAMETERS, "inputs": INPUTS}
    return _run(tmp, {"t": table}, signals=[f"t.{n}" for n in OUTPUTS], extra=_event_extra("t"))


@pytest.fixture(scope="module")
def types3_reference(c_fmus3):
    return fmpy_rows(c_fmus3["Types3"], {**PARAMETERS, **INPUTS}, events=[(EVENT_AT, EVENT)])


@pytest.mark.parametrize("name", OUTPUTS)
def test_each_type_is_recorded_with_its_own_numpy_type(types3_run, name):
    result, _ = types3_run
    assert result.completed and len(result.signals) == N_ROWS
    assert result.signals[f"t.{name}"].dtype == np.dtype(KINDS[name[2:]])


@pytest.mark.parametrize("name", OUTPUTS)
def test_each_type_equals_fmpy_at_the_same_step(types3_run, types3_reference, name):
    result, _ = types3_run
    assert largest_difference(result.signals[f"t.{name}"].tolist(), types3_reference[name]) == 0


def test_values_beyond_a_double_and_an_int64_stay_exact(types3_run):
    result, _ = types3_run
    i64, u64 = result.signals["t.y_i64"].tolist(), result.signals["t.y_u64"].tolist()
    # y = u + p + steps, wrapping (README): odd values above 2^53, values above 2^63 - 1
    assert i64 == [((9007199254740993 - 9007199254740995 + k + 2 ** 63) % 2 ** 64) - 2 ** 63
                   for k in range(N_ROWS)]
    p_u64 = [18446744073709551600] * 4 + [9223372036854775809] * 5  # the event at step 3
    assert u64 == [(p + 18446744073709551615 + k) % 2 ** 64 for k, p in enumerate(p_u64)]
    assert max(u64) > 2 ** 63 - 1 and all(isinstance(v, int) for v in u64)


def test_binary_is_bytes_in_the_array_and_hex_in_the_csv(types3_run):
    result, out = types3_run
    y = result.signals["t.y_bin"].tolist()
    assert y[0] == bytes.fromhex("0102ff00ee00") and y[4] == bytes.fromhex("abcdefff00ee04")
    with open(out / "signals.csv", newline="") as f:
        rows = list(csv.reader(f))
    column = rows[0].index("t.y_bin")
    assert [r[column] for r in rows[1:]] == [v.hex() for v in y]


def test_the_csv_reads_back_with_every_type(types3_run):
    result, out = types3_run
    back = read_signals(out / "signals.csv")
    info = json.loads((out / "run.json").read_text())
    for name in OUTPUTS:
        assert back[f"t.{name}"].dtype == result.signals[f"t.{name}"].dtype, name
        assert back[f"t.{name}"].tolist() == result.signals[f"t.{name}"].tolist(), name
    assert info["signal_types"]["t.y_u64"] == "UInt64" and info["signal_types"]["t.y_bin"] == "Binary"


def test_float32_is_written_as_the_shortest_float32_text(types3_run):
    _, out = types3_run
    with open(out / "signals.csv", newline="") as f:
        rows = list(csv.reader(f))
    column = rows[0].index("t.y_f32 [1]")
    cells = [r[column] for r in rows[1:]]
    assert cells[0] == str(np.float32(2.5) * np.float32(0.1))  # no float64 digits
    assert [np.float32(c) for c in cells] == [np.float32(c) for c in cells]


def test_a_connection_of_every_type_equals_fmpy(c_fmus3, tmp_path):
    """a -> b, each y_X of a to u_X of b (Gauss-Seidel): b's row k sees a's row k."""
    fmu = c_fmus3["Types3"]
    connections = [(f"a.y_{k}", f"b.u_{k}") for k in KINDS]
    result, _ = _run(tmp_path, {"a": {"fmu": fmu, "parameters": PARAMETERS}, "b": {"fmu": fmu}},
                     connections=connections, signals=[f"b.{n}" for n in OUTPUTS])
    assert result.completed
    a = fmpy_rows(fmu, PARAMETERS)
    b = fmpy_rows(fmu, {}, inputs_by_row=lambda k: {f"u_{x}": a[f"y_{x}"][min(k, N_ROWS - 1)] for x in KINDS})
    for name in OUTPUTS:
        assert largest_difference(result.signals[f"b.{name}"].tolist(), b[name]) == 0, name


@pytest.mark.parametrize("kind, value, expected", [
    ("u8", 256, "expected an integer in [0, 255]"),
    ("i8", -129, "expected an integer in [-128, 127]"),
    ("u64", -1, "expected an integer in [0, 18446744073709551615]"),
    ("u64", "18446744073709551616", "expected an integer in [0, 18446744073709551615]"),
    ("u64", "12x", "expected an integer (a string of decimal digits for a UInt64)"),
    ("i64", 1.5, "expected an integer"),
    ("bin", "abc", "expected Binary as hex text (two digits a byte)"),
    ("f32", 1e39, "expected a number within Float32's range"),
])
def test_a_value_out_of_its_type_is_a_one_line_error(c_fmus3, tmp_path, kind, value, expected):
    from cosim.errors import ScenarioError

    path = tmp_path / "s.toml"
    path.write_text(scenario_text({"t": {"fmu": c_fmus3["Types3"], "parameters": {f"p_{kind}": value}}}))
    with pytest.raises(ScenarioError) as info:
        cosim.load_scenario(path)
    message = str(info.value)
    assert "\n" not in message and f"components.t.parameters.p_{kind}: {expected}" in message


# ---- arrays sized by a structural parameter ---------------------------------------------------


def _structural_reference(fmu, n):
    """fmpy's rows of Structural3 with ``n`` set in Configuration Mode (fmpy's simulate_fmu
    does not enter it: the instance is configured here and handed over)."""
    from fmpy import extract, instantiate_fmu, read_model_description, simulate_fmu

    md = read_model_description(str(fmu))
    size, y = (next(v for v in md.modelVariables if v.name == name) for name in ("n", "y"))
    size.start, y.shape = str(n), (n,)  # fmpy's recorder sizes y by the shape it read
    unzipped = extract(str(fmu))
    inst = instantiate_fmu(unzipped, md)
    inst.enterConfigurationMode()
    inst.setUInt64([size.valueReference], [n])
    inst.exitConfigurationMode()
    result = simulate_fmu(unzipped, model_description=md, fmu_instance=inst, stop_time=STOP,
                          output_interval=STEP, terminate=True)
    inst.freeInstance()
    return result


@pytest.mark.parametrize("n", [None, 5])
def test_an_array_sized_by_a_structural_parameter_equals_fmpy(c_fmus3, tmp_path, n):
    fmu = c_fmus3["Structural3"]
    table = {"fmu": fmu, **({"parameters": {"n": n}} if n else {})}
    size = n or 3
    result, _ = _run(tmp_path, {"s": table}, signals=["s.y", "s.total"])
    ref = _structural_reference(fmu, size)
    assert result.completed
    assert [f for f in result.signals.dtype.names if f.startswith("s.y")] == \
        [f"s.y[{i}]" for i in range(1, size + 1)]
    for i in range(size):
        assert largest_difference(result.signals[f"s.y[{i + 1}]"].tolist(), ref["y"][:, i].tolist()) == 0
    assert largest_difference(result.signals["s.total"].tolist(), ref["total"].tolist()) == 0


# ---- terminateSimulation inside a step --------------------------------------------------------


@pytest.mark.parametrize("native", [False, True])
def test_terminate_simulation_keeps_the_outputs_at_last_successful_time(c_fmus3, tmp_path, native):
    from cosim.engine.options import RunOptions
    from cosim.engine.native import step_function

    if native and step_function() is None:
        pytest.skip("the compiled step helper needs a C compiler")
    result, out = _run(tmp_path, {"e": {"fmu": c_fmus3["EarlyStop3"]}}, RunOptions(native=native),
                       signals=["e.x"], stop=1.0, step=0.1)
    info = json.loads((out / "run.json").read_text())
    from fmpy import simulate_fmu

    ref = simulate_fmu(str(c_fmus3["EarlyStop3"]), stop_time=1.0, output_interval=0.1)  # its recorder
    assert result.completed and info["error"] is None and info["ended_by"].startswith("e ended the simulation")
    assert info["native_step"] is native
    # the step from 0.2 s ends at stop_at = 0.25 s: its row is kept, at 0.25 s
    assert result.signals["time"].tolist() == [0.0, 0.1, 0.2, 0.25]
    # fmpy records the same values, its last row stamped with the step's end (0.3 s)
    assert ref["time"].tolist() == pytest.approx([0.0, 0.1, 0.2, 0.3], abs=1e-15)
    assert largest_difference(result.signals["e.x"].tolist(), ref["x"].tolist()) == 0
    back = read_signals(out / "signals.csv")
    assert back["time"].tolist() == [0.0, 0.1, 0.2, 0.25]
