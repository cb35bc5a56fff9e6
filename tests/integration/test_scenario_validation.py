"""Bad scenario input that used to be accepted silently or end in a traceback is refused
at load time: one line naming file and key, exit code 2, nothing written (cosim.engine.scenario,
cosim.outputs.metrics.check_spec, cosim.outputs.plots.check_figure)."""
from __future__ import annotations

import os
import zipfile

import pytest

import cosim
from cosim.cli import main
from cosim.errors import ScenarioError
from cosim.engine.scenario import with_values
from conftest import AUV_CONNECTIONS

BASE = """
[experiment]
start = 0.0
stop = 0.1
base_step = 0.01

[components.controller]
fmu = "AuvAttitudeController"
[components.controller.parameters]
k1 = 3.2

[components.plant]
fmu = "AuvPlant"

""" + AUV_CONNECTIONS + """
[recording]
signals = ["plant.xi_true"]
"""

METRIC = """
[[metrics]]
name = "peak"
kind = "max_abs"
signals = ["plant.xi_true[1]"]
window = [0.0, 0.1]
"""

SETTLING = """
[[metrics]]
name = "settle"
kind = "settling_time"
signals = ["plant.xi_true[1]"]
reference = 0.0
tolerance = 0.1
since = 0.0
window = [0.0, 0.1]
"""

FIGURE = """
[[figures]]
name = "attitude"
[[figures.panels]]
signals = ["plant.xi_true"]
"""

EVENT = '\n[[events]]\nat = {at}\nset = {{ "{ref}" = {value} }}\n'

#: the AUV plant's modelDescription with extra variables that no project FMU has (the FMU
#: is only loaded, never instantiated): Integer input and tunable parameter, an
#: Enumeration parameter, Real inputs without a unit and with the unit of a declared type
EXTRA_TYPES = """
  <TypeDefinitions>
    <SimpleType name="Speed"><Real unit="rad/s"/></SimpleType>
    <SimpleType name="Mode"><Enumeration><Item name="slow" value="1"/><Item name="fast" value="2"/></Enumeration></SimpleType>
  </TypeDefinitions>"""
EXTRA_VARIABLES = """
    <ScalarVariable name="count" valueReference="9001" causality="input" variability="discrete"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="level" valueReference="9002" causality="parameter" variability="tunable"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="mode" valueReference="9003" causality="parameter" variability="fixed"><Enumeration declaredType="Mode" start="1"/></ScalarVariable>
    <ScalarVariable name="u_free" valueReference="9004" causality="input"><Real start="0.0"/></ScalarVariable>
    <ScalarVariable name="u_typed" valueReference="9005" causality="input"><Real declaredType="Speed" start="0.0"/></ScalarVariable>
"""

MD3 = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Fake3" instantiationToken="{00000000-0000-0000-0000-000000000003}">
  <CoSimulation modelIdentifier="Fake3"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="y" valueReference="1" causality="output" variability="continuous"/>
  </ModelVariables>
  <ModelStructure><Output valueReference="1"/></ModelStructure>
</fmiModelDescription>
"""

MD1 = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="1.0" modelName="Fake1" modelIdentifier="Fake1" guid="{00000000-0000-0000-0000-000000000001}" numberOfContinuousStates="0" numberOfEventIndicators="0">
  <ModelVariables>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous"><Real/></ScalarVariable>
  </ModelVariables>
  <Implementation><CoSimulation_StandAlone><Capabilities/></CoSimulation_StandAlone></Implementation>
</fmiModelDescription>
"""

MD2 = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Fake2" guid="{00000000-0000-0000-0000-000000000002}" numberOfEventIndicators="0">
  <KIND modelIdentifier="Fake2"/>
  <ModelVariables>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1"/></Outputs></ModelStructure>
</fmiModelDescription>
"""


@pytest.fixture(scope="module")
def fakes(fmu_dir, tmp_path_factory):
    """Foreign FMU files the loader must refuse, and ``Extra.fmu`` (see EXTRA_VARIABLES)."""
    d = tmp_path_factory.mktemp("fakes")
    for name, md in {"fmi3": MD3, "fmi1": MD1, "me_only": MD2.replace("KIND", "ModelExchange"),
                     "no_binary": MD2.replace("KIND", "CoSimulation")}.items():
        with zipfile.ZipFile(d / f"{name}.fmu", "w") as z:
            z.writestr("modelDescription.xml", md)
    with zipfile.ZipFile(d / "no_md.fmu", "w") as z:
        z.writestr("resources/readme.txt", "no modelDescription.xml here")
    (d / "not_zip.fmu").write_text("not a zip archive")
    (d / "folder.fmu").mkdir()
    os.mkfifo(d / "fifo.fmu")
    with zipfile.ZipFile(fmu_dir / "AuvPlant.fmu") as src, zipfile.ZipFile(d / "Extra.fmu", "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                text = text.replace("</UnitDefinitions>", "</UnitDefinitions>" + EXTRA_TYPES, 1)
                text = text.replace("</ModelVariables>", EXTRA_VARIABLES + "  </ModelVariables>", 1)
                data = text.encode()
            dst.writestr(item, data)
    return d


def _plant(fmu):
    return BASE.replace('fmu = "AuvPlant"', f'fmu = "{fmu}"')


def _controller_parameters(text):
    return BASE.replace("k1 = 3.2", text)


def _plant_table(text):
    return BASE.replace('fmu = "AuvPlant"\n', f'fmu = "AuvPlant"\n{text}\n')


def _connection(i, text):
    """BASE with ``text`` added to connection ``i`` (after its ``to`` line)."""
    parts = BASE.split("[[connections]]")
    head, to_line, rest = parts[i + 1].partition("\nto = ")
    line, _, tail = rest.partition("\n")
    parts[i + 1] = f"{head}{to_line}{line}\n{text}\n{tail}"
    return "[[connections]]".join(parts)


def _recording(text):
    return BASE.replace('signals = ["plant.xi_true"]', text)


def _figure(text="", panel=""):
    return BASE + FIGURE.replace('name = "attitude"\n', f'name = "attitude"\n{text}\n').rstrip("\n") \
        + "\n" + panel + "\n"


SWAPPED_UNITS = BASE.replace('from = "plant.xi"\nto = "controller.xi"', 'from = "plant.xi"\nto = "controller.OMEGA"') \
    .replace('from = "plant.omega"\nto = "controller.omega"', 'from = "plant.omega"\nto = "controller.xi"') \
    .replace("controller.OMEGA", "controller.omega")

#: case -> (scenario text, key in the message, text in the message); {fakes} is the
#: folder of the fake FMUs
CASES = {
    # 1. Integer values in the FMI Integer range
    "integer_parameter_above_range": (_plant_table("parameters = { noise_seed = 4294967297 }"),
                                      "components.plant.parameters.noise_seed",
                                      "FMI Integer range [-2147483648, 2147483647], got 4294967297"),
    "integer_parameter_2_31": (_plant_table("parameters = { noise_seed = 2147483648 }"),
                               "components.plant.parameters.noise_seed", "got 2147483648"),
    "integer_parameter_below_range": (_plant_table("parameters = { noise_seed = -2147483649 }"),
                                      "components.plant.parameters.noise_seed", "FMI Integer range"),
    "integer_input_start": (_plant("{fakes}/Extra.fmu") + "[components.plant.inputs]\ncount = 9999999999\n",
                            "components.plant.inputs.count", "FMI Integer range"),
    "integer_event": (_plant("{fakes}/Extra.fmu") + EVENT.format(at=0.05, ref="plant.level", value=-2**40),
                      "events[0].set.plant.level", "FMI Integer range"),
    "huge_integer_for_a_real": (_controller_parameters("k1 = " + "9" * 400),
                                "components.controller.parameters.k1", "expected a finite number"),
    # 2. units of connected variables
    "unit_mismatch": (SWAPPED_UNITS, "connections[0]",
                      "unit mismatch: 'plant.xi[1]' is [1], 'controller.omega[1]' is [rad/s]; "
                      "declare a conversion with scale/offset"),
    "unit_mismatch_declared_type": (
        _plant("{fakes}/Extra.fmu") + '[[connections]]\nfrom = "controller.tau[1]"\nto = "plant.u_typed"\n',
        "connections[3]", "'controller.tau[1]' is [N.m], 'plant.u_typed' is [rad/s]"),
    "scale_zero": (_connection(2, "scale = 0"), "connections[2].scale", "expected a nonzero number"),
    "scale_infinite": (_connection(2, "scale = inf"), "connections[2].scale", "expected a finite number"),
    "scale_string": (_connection(2, 'scale = "2"'), "connections[2].scale", "expected a number"),
    "offset_nan": (_connection(2, "offset = nan"), "connections[2].offset", "expected a finite number"),
    "connection_unknown_key": (_connection(2, "gain = 2.0"), "connections[2].gain", "unknown key"),
    # 3. a connected input with a start value
    "connected_input_with_start": (
        BASE + "[components.controller.inputs]\nxi = [0.0, 0.0, 0.0]\n", "components.controller.inputs.xi",
        "expected a start value only for an unconnected input, 'controller.xi[1]' is driven by "
        "plant.xi[1] (connections[0])"),
    "connected_element_with_start": (
        BASE + '[components.plant.inputs]\n"tau[2]" = 0.1\n', "components.plant.inputs.tau[2]",
        "'plant.tau[2]' is driven by controller.tau[2] (connections[2])"),
    # 4. metric times within the run
    "window_after_the_run": (BASE + METRIC.replace("[0.0, 0.1]", "[5.0, 6.0]"), "metrics[0].window",
                             "expected a window within the run [0, 0.1] s, got [5, 6]"),
    "window_past_stop": (BASE + METRIC.replace("[0.0, 0.1]", "[0.05, 0.2]"), "metrics[0].window",
                         "within the run"),
    "window_before_start": (BASE.replace("start = 0.0", "start = 1.0").replace("stop = 0.1", "stop = 1.1")
                            + METRIC, "metrics[0].window", "within the run [1, 1.1] s"),
    "since_after_the_run": (BASE + SETTLING.replace("since = 0.0", "since = 5.0"), "metrics[0].since",
                            "expected a time within the run [0, 0.1] s, got 5"),
    "window_without_a_recorded_sample": (
        _recording('signals = ["plant.xi_true"]\ndecimation = 4') + METRIC.replace("[0.0, 0.1]", "[0.01, 0.03]"),
        "metrics[0].window", "expected a window holding a recorded sample (one every 0.04 s"),
    "metric_name_is_a_path": (BASE + METRIC.replace('"peak"', '"../peak"'), "metrics[0].name",
                              "expected a file name"),
    "metric_names_repeated": (BASE + METRIC + METRIC, "metrics[1].name",
                              "expected unique metric names, 'peak' is also metrics[0].name"),
    "metric_signal_not_recorded": (_recording("signals = []") + METRIC, "metrics[0].signals",
                                   "'plant.xi_true[1]' is not recorded"),
    # 5. figures
    "labels_a_number": (_figure(panel="labels = 5"), "figures[0].panels[0].labels",
                        "expected a list of strings, got int"),
    "labels_numbers": (_figure(panel="labels = [1, 2]"), "figures[0].panels[0].labels",
                       "expected a list of strings, got a list holding int"),
    "figure_title_a_number": (_figure("title = 3"), "figures[0].title", "expected a string, got int 3"),
    "figure_xlabel_a_list": (_figure('xlabel = ["t"]'), "figures[0].xlabel", "expected a string"),
    "panel_ylabel_a_number": (_figure(panel="ylabel = 1.5"), "figures[0].panels[0].ylabel", "expected a string"),
    "panel_title_a_boolean": (_figure(panel="title = true"), "figures[0].panels[0].title", "expected a string"),
    "marks_a_string": (_figure('marks = "30"'), "figures[0].marks", "expected a list of times, got str"),
    "marks_strings": (_figure('marks = ["a"]'), "figures[0].marks", "expected a number"),
    "marks_nan": (_figure("marks = [nan]"), "figures[0].marks", "expected a finite number"),
    "figure_kind": (_figure('kind = "xy"'), "figures[0].kind", "unknown key"),
    "panel_x_not_recorded": (_figure(panel='x = "plant.nope"'), "figures[0].panels[0].x",
                             "expected a recorded scalar signal"),
    "panel_scale": (_figure(panel='scale = "log"'), "figures[0].panels[0].scale", "unknown key"),
    "figure_unknown_key": (_figure('colour = "red"'), "figures[0].colour", "unknown key"),
    "figure_name_a_path": (_figure().replace('name = "attitude"', 'name = "../attitude"'), "figures[0].name",
                           "expected a file name"),
    "figure_name_hidden": (_figure().replace('name = "attitude"', 'name = ".attitude"'), "figures[0].name",
                           "expected a file name"),
    "figure_name_a_number": (_figure().replace('name = "attitude"', "name = 5"), "figures[0].name",
                             "expected a string"),
    "figure_names_repeated": (BASE + FIGURE + FIGURE, "figures[1].name",
                              "'attitude' is also figures[0].name"),
    "panels_empty": (BASE + '[[figures]]\nname = "a"\npanels = []\n', "figures[0].panels", "non-empty"),
    "panel_without_signals": (BASE + '[[figures]]\nname = "a"\n[[figures.panels]]\nsignals = []\n',
                              "figures[0].panels[0].signals", "expected at least one recorded signal"),
    "panel_signal_not_recorded": (BASE + FIGURE.replace('["plant.xi_true"]', '["plant.omega_true"]'),
                                  "figures[0].panels[0].signals", "'plant.omega_true' is not recorded"),
    "experiment_name_a_path": (BASE.replace("[experiment]", '[experiment]\nname = "a/b"'), "experiment.name",
                               "expected a file name"),
    # 6. FMI 2.0 co-simulation FMUs only
    # a path's edition is read from the file: this one is FMI 3.0 (its binary folder)
    "fmi3_fmu": (_plant("{fakes}/fmi3.fmu"), "components.plant.fmu",
                 "expected an FMU with a binary for this platform (binaries/x86_64-linux/Fake3.so)"),
    "fmi3_fmu_said_fmi2": (_plant("{fakes}/fmi3.fmu").replace('fmu = "{fakes}/fmi3.fmu"',
                                                              'fmu = "{fakes}/fmi3.fmu"\nfmi = "2.0"'),
                           "components.plant.fmu",
                           "expected an FMI 2.0 co-simulation FMU, {fakes}/fmi3.fmu is an FMI 3.0 FMU"),
    "fmi1_fmu": (_plant("{fakes}/fmi1.fmu"), "components.plant.fmu", "is an FMI 1.0 FMU"),
    "model_exchange_only_fmu": (_plant("{fakes}/me_only.fmu"), "components.plant.fmu",
                                "expected an FMI 2.0 co-simulation FMU, {fakes}/me_only.fmu is a "
                                "model-exchange-only FMU"),
    "no_binary_for_this_platform": (_plant("{fakes}/no_binary.fmu"), "components.plant.fmu",
                                    "expected an FMU with a binary for this platform"),
    "no_model_description": (_plant("{fakes}/no_md.fmu"), "components.plant.fmu", "modelDescription.xml"),
    "not_a_zip": (_plant("{fakes}/not_zip.fmu"), "components.plant.fmu", "not a zip file"),
    "fmu_a_folder": (_plant("{fakes}/folder.fmu"), "components.plant.fmu", "is a directory"),
    "fmu_a_fifo": (_plant("{fakes}/fifo.fmu"), "components.plant.fmu", "is not a regular file"),
    # an Enumeration is set as an Integer (FMI 2): a name is not a value
    "enumeration_parameter": (_plant("{fakes}/Extra.fmu").replace('fmu = "{fakes}/Extra.fmu"',
                                                                  'fmu = "{fakes}/Extra.fmu"\nparameters = { mode = "fast" }'),
                              "components.plant.parameters.mode", "expected an integer"),
    # 8. control characters
    "nul_in_fmu": (_plant("a\\u0000b.fmu"), "components.plant.fmu",
                   "expected text without control characters, got 'a\\x00b.fmu'"),
    "nul_in_component_name": (BASE.replace("[components.plant]", '[components."pl\\u0000ant"]'),
                              "components.pl\\x00ant", "expected a key without control characters"),
    "escape_in_reference": (BASE.replace('to = "plant.tau"', 'to = "plant.t\\u001bau"'), "connections[2].to",
                            "expected text without control characters"),
    "newline_in_recorded_signal": (_recording('signals = ["plant.xi_true\\n"]'), "recording.signals[0]",
                                   "without control characters"),
    "nul_in_parameter_name": (_controller_parameters('"k\\u00001" = 3.2'),
                              "components.controller.parameters.k\\x001", "key without control characters"),
    "escape_in_a_title": (_figure('title = "\\u001b[31mred"'), "figures[0].title", "control characters"),
    "nul_in_experiment_name": (BASE.replace("[experiment]", '[experiment]\nname = "a\\u0000"'),
                               "experiment.name", "control characters"),
    # 9. other careless input
    "fmu_empty": (_plant(""), "components.plant.fmu",
                  "expected an FMU class name (letters, digits and '_') or a path ending in '.fmu', got ''"),
    "fmu_class_with_a_folder": (_plant("sub/AuvPlant"), "components.plant.fmu", "got 'sub/AuvPlant'"),
    "unknown_fmu_class": (_plant("NoSuchPlant"), "components.plant.fmu",
                          "FMU class 'NoSuchPlant' not found"),
    "events_at_the_same_step": (BASE + EVENT.format(at=0.05, ref="controller.leso_on", value="true")
                                + EVENT.format(at=0.05, ref="controller.leso_on", value="false"),
                                "events[1].set.controller.leso_on",
                                "events[0] also sets 'controller.leso_on' at base step 5 (t = 0.05 s)"),
    "events_rounded_to_the_same_step": (BASE + EVENT.format(at=0.015, ref="controller.leso_on", value="true")
                                        + EVENT.format(at=0.02, ref="controller.leso_on", value="false"),
                                        "events[1].set.controller.leso_on", "at base step 2"),
    "event_sets_nothing": (BASE + "\n[[events]]\nat = 0.05\nset = {}\n", "events[0].set", "expected at least one"),
    "vector_and_element_both_set": (_controller_parameters('k1 = 3.2\ntau_max = [1.0, 2.0, 3.0]\n"tau_max[2]" = 5.0'),
                                    "components.controller.parameters.tau_max[2]",
                                    "expected each variable once, 'tau_max[2]' is also set by 'tau_max'"),
    "order_with_a_repeat": (BASE.replace("base_step = 0.01", 'base_step = 0.01\norder = ["plant", "plant"]'),
                            "experiment.order", "'plant' repeated, 'controller' missing"),
    "step_longer_than_the_run": (_plant_table("step = 1.0"), "components.plant.step",
                                 "expected a step of at most the run length 0.1 s, got 1 s"),
    "step_not_dividing_the_run": (BASE.replace("stop = 0.1", "stop = 1.0").replace(
                                      'fmu = "AuvPlant"', 'fmu = "AuvPlant"\nstep = 0.03'),
                                  "components.plant.step",
                                  "expected a step that divides the run length 1 s (stop - start), got 0.03 s"),
    "metric_without_signals": (BASE + METRIC.replace('["plant.xi_true[1]"]', "[]"), "metrics[0].signals",
                               "expected at least one signal"),
    "metric_vector_as_one_signal": (BASE + '\n[[metrics]]\nname = "lag"\nkind = "lag"\nsignal = "plant.xi_true"\n'
                                    'reference = "plant.xi_true[2]"\nmax_lag = 0.05\nwindow = [0.0, 0.1]\n',
                                    "metrics[0].signal",
                                    "expected a recorded scalar signal, 'plant.xi_true' is a vector: name its "
                                    "elements, e.g. 'plant.xi_true[1]'"),
    "too_many_base_steps": (BASE.replace("stop = 0.1", "stop = 1e300").replace("base_step = 0.01", "base_step = 1e-10"),
                            "experiment.stop", "too many base steps"),
    "component_name_not_a_name": (BASE.replace("[components.plant]", '[components."my plant"]'),
                                  "components.my plant", "got 'my plant'"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_is_refused_at_load(case, fmu_dir, fakes, write_scenario, tmp_path, capsys):
    text, key, message = (s.replace("{fakes}", str(fakes)) for s in CASES[case])
    path = write_scenario(text)
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out), "--fmu-dir", str(fmu_dir)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    assert len(err) == 1, err
    assert err[0].startswith(f"cosim: error: {path}: {key}: "), err[0]
    assert message in err[0], err[0]
    assert "Traceback" not in err[0]
    assert not out.exists()


def test_default_experiment_name_must_be_a_file_name(fmu_dir, write_scenario, tmp_path, capsys):
    path = write_scenario(BASE, "my scenario.toml")
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--fmu-dir", str(fmu_dir)]) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert f"{path}: experiment.name: " in err and "the file stem 'my scenario'" in err
    assert not out.exists()
    named = write_scenario(BASE.replace("[experiment]", '[experiment]\nname = "mine"'), "my other.toml")
    assert cosim.load_scenario(named, fmu_dir=fmu_dir).name == "mine"


# --------------------------------------------------------------------------- the Python API

def refused(path, fmu_dir):
    with pytest.raises(ScenarioError) as info:
        cosim.load_scenario(path, fmu_dir=fmu_dir)
    assert "\n" not in str(info.value)
    return info.value


def test_missing_fmu_says_how_to_build_it(write_scenario, tmp_path):
    empty = tmp_path / "no_fmus"
    empty.mkdir()
    err = refused(write_scenario(BASE), empty)
    assert err.key == "components.controller.fmu"
    assert err.expected == (f"FMU 'AuvAttitudeController' not found (looked for {empty}/AuvAttitudeController.fmu): "
                            f"build it with 'cosim build --fmu-dir {empty}' or cosim.build_all('{empty}')")


def test_unknown_fmu_class_lists_the_classes(fmu_dir, write_scenario):
    err = refused(write_scenario(_plant("AuvPlnat")), fmu_dir)
    assert err.key == "components.plant.fmu"
    assert "FMU class 'AuvPlnat' not found" in err.expected
    assert "AuvAttitudeController, " in err.expected and "AuvPlant, " in err.expected
    assert "or a path to a .fmu file" in err.expected


@pytest.mark.parametrize("value", [2**31, -2**31 - 1, 10**30])
def test_with_values_refuses_integers_outside_the_fmi_range(fmu_dir, write_scenario, value):
    scn = cosim.load_scenario(write_scenario(BASE), fmu_dir=fmu_dir)
    with pytest.raises(ScenarioError) as info:
        with_values(scn, {"plant.noise_seed": value})
    assert info.value.key == "parameters.plant.noise_seed"
    assert "FMI Integer range" in info.value.expected
    edge = with_values(scn, {"plant.noise_seed": 2**31 - 1})
    assert edge.component("plant").parameters["noise_seed"] == 2**31 - 1


@pytest.mark.parametrize("values, key, message", [
    ({"controller.xi": [0.0, 0.0, 0.0]}, "parameters.controller.xi", "is driven by plant.xi[1]"),
    ({"controller.tau_max": 1.0, "controller.tau_max[1]": 2.0}, "parameters.controller.tau_max[1]",
     "'controller.tau_max[1]' is also set by 'controller.tau_max'"),
])
def test_with_values_refuses_connected_inputs_and_repeats(fmu_dir, write_scenario, values, key, message):
    scn = cosim.load_scenario(write_scenario(BASE), fmu_dir=fmu_dir)
    with pytest.raises(ScenarioError) as info:
        with_values(scn, values)
    assert info.value.key == key and message in info.value.expected


# --------------------------------------------------------------------------- what still loads

def test_declared_conversion_allows_different_units_and_is_stored(fmu_dir, write_scenario):
    text = SWAPPED_UNITS.replace('to = "controller.omega"', 'to = "controller.omega"\nscale = 2.0\noffset = -0.5') \
        .replace('from = "plant.omega"\nto = "controller.xi"', 'from = "plant.omega"\nto = "controller.xi"\nscale = 1.0')
    scn = cosim.load_scenario(write_scenario(text), fmu_dir=fmu_dir)
    conv = {(c.src_var, c.dst_var): (c.scale, c.offset) for c in scn.connections}
    assert conv[("xi[1]", "omega[1]")] == (2.0, -0.5) and conv[("xi[3]", "omega[3]")] == (2.0, -0.5)
    assert conv[("omega[2]", "xi[2]")] == (1.0, 0.0)
    assert conv[("tau[1]", "tau[1]")] == (1.0, 0.0)  # no conversion declared


def test_connection_keeps_its_positional_fields():
    from cosim.engine.scenario import Connection

    c = Connection("plant", "xi[1]", "controller", "xi[1]")
    assert (c.scale, c.offset) == (1.0, 0.0)


def test_a_unit_declared_on_one_end_only_is_not_compared(fmu_dir, fakes, write_scenario):
    text = _plant(f"{fakes}/Extra.fmu") + '[[connections]]\nfrom = "controller.tau[1]"\nto = "plant.u_free"\n'
    scn = cosim.load_scenario(write_scenario(text), fmu_dir=fmu_dir)
    assert scn.connections[-1].dst_var == "u_free"
    assert scn.component("plant").variables["u_typed"].unit == "rad/s"  # from its declared type
    assert scn.component("plant").variables["u_free"].unit is None


def test_integer_range_edges_load(fmu_dir, fakes, write_scenario):
    text = (_plant(f"{fakes}/Extra.fmu").replace(f'fmu = "{fakes}/Extra.fmu"',
                                                  f'fmu = "{fakes}/Extra.fmu"\nparameters = {{ noise_seed = 2147483647 }}')
            + "[components.plant.inputs]\ncount = -2147483648\n"
            + EVENT.format(at=0.05, ref="plant.level", value=-2147483648))
    scn = cosim.load_scenario(write_scenario(text), fmu_dir=fmu_dir)
    plant = scn.component("plant")
    assert plant.parameters["noise_seed"] == 2**31 - 1 and plant.inputs["count"] == -2**31
    assert scn.events[0].value == -2**31


def test_free_text_may_hold_line_breaks_and_edges_of_the_run_load(fmu_dir, write_scenario):
    text = (BASE.replace("[experiment]", '[experiment]\ndescription = """two\nlines\tand a tab"""')
            .replace('signals = ["plant.xi_true"]', 'signals = ["plant.xi_true"]\ndecimation = 4')
            + METRIC.replace("[0.0, 0.1]", "[0.09, 0.1]")  # holds only the last row
            + SETTLING
            + FIGURE.replace('name = "attitude"', 'name = "attitude"\ntitle = "two\\nlines"\nmarks = [0.05]')
            + 'labels = ["x", "y"]\nylabel = "xi [1]"\ntitle = "panel"\n'
            + EVENT.format(at=0.05, ref="controller.leso_on", value="true")
            + EVENT.format(at=0.06, ref="controller.leso_on", value="false"))
    scn = cosim.load_scenario(write_scenario(text), fmu_dir=fmu_dir)
    assert scn.description == "two\nlines\tand a tab"
    assert scn.figures[0]["title"] == "two\nlines"
    assert [m["name"] for m in scn.metrics] == ["peak", "settle"]
    assert [e.step for e in scn.events] == [5, 6]
