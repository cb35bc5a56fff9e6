"""Scenario features on the real FMUs: vector shorthand, checks, events, multi-rate,
decimation, FMU paths, and what a run writes to disk."""
from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

import cosim
from cosim.errors import ScenarioError
from cosim.outputs.results import read_signals

HEAD = """
[experiment]
start = {start}
stop = {stop}
base_step = {base}
{experiment}
"""

LOOP = """
[components.controller]
fmu = "AuvAttitudeController"
{controller}

[components.plant]
fmu = "{plant_fmu}"
{plant}

[[connections]]
from = "plant.xi"
to = "controller.xi"
[[connections]]
from = "plant.omega"
to = "controller.omega"
[[connections]]
from = "controller.tau"
to = "plant.tau"
"""


def scenario_text(*, start=0.0, stop=0.1, base=0.01, experiment="", controller="", plant="",
                  plant_fmu="AuvPlant", extra="", recording='signals = ["plant.xi_true"]'):
    return (HEAD.format(start=start, stop=stop, base=base, experiment=experiment)
            + LOOP.format(controller=controller, plant=plant, plant_fmu=plant_fmu)
            + extra + "\n[recording]\n" + recording + "\n")


@pytest.fixture
def load(fmu_dir, write_scenario):
    def _load(text, name="scenario.toml"):
        return cosim.load_scenario(write_scenario(text, name), fmu_dir=fmu_dir)
    return _load


@pytest.fixture
def refused(load):
    def _refused(text):
        with pytest.raises(ScenarioError) as info:
            load(text)
        return info.value
    return _refused


# --------------------------------------------------------------------------- vectors

def test_vector_shorthand_expands_parameters_and_connections(load):
    scn = load(scenario_text(plant="parameters = { d_hang = [0.01, -0.02, 0.03], noise_seed = 5 }",
                             controller="parameters = { k1 = 2.0, tau_max = [1.0, 2.0, 0.2] }"))
    plant = scn.component("plant")
    assert plant.parameters == {"d_hang[1]": 0.01, "d_hang[2]": -0.02, "d_hang[3]": 0.03,
                                "noise_seed": 5}
    assert isinstance(plant.parameters["noise_seed"], int)
    assert scn.component("controller").parameters == {
        "k1": 2.0, "tau_max[1]": 1.0, "tau_max[2]": 2.0, "tau_max[3]": 0.2}
    got = [(c.src, c.src_var, c.dst, c.dst_var) for c in scn.connections]
    want = ([("plant", f"xi[{i}]", "controller", f"xi[{i}]") for i in (1, 2, 3)]
            + [("plant", f"omega[{i}]", "controller", f"omega[{i}]") for i in (1, 2, 3)]
            + [("controller", f"tau[{i}]", "plant", f"tau[{i}]") for i in (1, 2, 3)])
    assert got == want
    assert scn.record == tuple(("plant", f"xi_true[{i}]") for i in (1, 2, 3))


def test_single_elements_connect_alone(load):
    text = scenario_text().replace('from = "plant.xi"\nto = "controller.xi"',
                                   'from = "plant.xi_true[2]"\nto = "controller.xi[1]"')
    scn = load(text + '\n[components.controller.inputs]\n"xi[2]" = 0.0\n"xi[3]" = 0.0\n')
    first = scn.connections[0]
    assert (first.src, first.src_var, first.dst, first.dst_var) == ("plant", "xi_true[2]",
                                                                    "controller", "xi[1]")
    assert len(scn.connections) == 7
    assert scn.component("controller").inputs == {"xi[2]": 0.0, "xi[3]": 0.0}


@pytest.mark.parametrize("value", ["[0.1, 0.2]", "[0.1, 0.2, 0.3, 0.4]", "[]"])
def test_vector_of_wrong_length_is_refused(refused, value):
    err = refused(scenario_text(plant=f"parameters = {{ d_hang = {value} }}"))
    assert err.key == "components.plant.parameters.d_hang"
    assert "3 values" in str(err)


def test_scalar_for_a_vector_is_refused(refused):
    err = refused(scenario_text(plant="parameters = { d_hang = 0.1 }"))
    assert err.key == "components.plant.parameters.d_hang"


def test_list_for_a_scalar_is_refused(refused):
    err = refused(scenario_text(controller="parameters = { k1 = [1.0, 2.0] }"))
    assert err.key == "components.controller.parameters.k1"


def test_connection_of_unequal_vectors_is_refused(refused):
    text = scenario_text().replace('from = "plant.xi"\nto = "controller.xi"',
                                   'from = "plant.xi[1]"\nto = "controller.xi"')
    err = refused(text)
    assert err.key == "connections[0]"
    assert "equal lengths" in str(err)


# --------------------------------------------------------------------------- checks

@pytest.mark.parametrize("order", ['["controller"]', '["controller", "plant", "plant"]',
                                   '["controller", "plant", "probe"]',
                                   '["controller", "controller"]', "[]"])
def test_order_must_list_every_component_once(refused, order):
    err = refused(scenario_text(experiment=f"order = {order}"))
    assert err.key == "experiment.order"
    assert "exactly once" in str(err)


def test_order_sets_the_component_order(load):
    assert [c.name for c in load(scenario_text()).components] == ["controller", "plant"]
    scn = load(scenario_text(experiment='order = ["plant", "controller"]'))
    assert [c.name for c in scn.components] == ["plant", "controller"]


def test_input_driven_twice_is_refused(refused):
    extra = '[[connections]]\nfrom = "plant.xi_true[1]"\nto = "controller.xi[1]"\n'
    err = refused(scenario_text(extra=extra))
    assert err.key == "connections[3].to"
    assert "controller.xi[1]" in str(err) and "already driven" in str(err)
    assert "plant.xi[1]" in str(err)  # names the first driver


@pytest.mark.parametrize("signal", ["plant.J", "plant.d_hang[1]", "controller.k1",
                                    "controller.xi", "plant.tau[2]"])
def test_recording_a_non_output_is_refused(refused, signal):
    err = refused(scenario_text(recording=f'signals = ["plant.xi_true", "{signal}"]'))
    assert err.key == "recording.signals[1]"
    assert "expected a Real, Integer, Enumeration, Boolean or String output" in str(err)


def test_event_on_a_connected_input_is_refused(refused):
    extra = '[[events]]\nat = 0.05\nset = { "controller.xi" = [0.0, 0.0, 0.0] }\n'
    err = refused(scenario_text(extra=extra))
    assert err.key == "events[0].set.controller.xi"
    assert "connected" in str(err)


def test_event_on_a_fixed_parameter_is_refused(refused):
    err = refused(scenario_text(extra='[[events]]\nat = 0.05\nset = { "controller.k1" = 1.0 }\n'))
    assert err.key == "events[0].set.controller.k1"


@pytest.mark.parametrize("at, step", [(0.0, 0), (0.01, 1), (0.015, 2), (0.02, 2), (0.0200001, 3),
                                      (0.03, 3), (0.1, 10)])
def test_event_time_goes_to_the_first_base_step_at_or_after_it(load, at, step):
    scn = load(scenario_text(extra=f'[[events]]\nat = {at}\nset = {{ "controller.leso_on" = true }}\n'))
    (ev,) = scn.events
    assert ev.step == step
    assert ev.time == at
    assert (ev.component, ev.variable, ev.value) == ("controller", "leso_on", True)
    assert scn.time_at(ev.step) >= at - 1e-12


def test_event_time_is_counted_from_start(load):
    text = scenario_text(start=1.0, stop=1.1,
                         extra='[[events]]\nat = 1.015\nset = { "controller.leso_on" = true }\n')
    assert load(text).events[0].step == 2


def test_events_are_sorted_by_step(load):
    extra = ('[[events]]\nat = 0.08\nset = { "controller.leso_on" = true }\n'
             '[[events]]\nat = 0.02\nset = { "controller.leso_on" = false }\n')
    assert [e.step for e in load(scenario_text(extra=extra)).events] == [2, 8]


# --------------------------------------------------------------------------- runs

def test_multirate_time_column_is_exact_products(load):
    start, base = 0.3, 0.005
    scn = load(scenario_text(start=start, stop=0.5, base=base, controller="step = 0.01",
                             plant="step = 0.005",
                             recording='signals = ["plant.xi_true", "controller.tau"]'))
    assert scn.n_steps == 40
    assert [(c.name, c.ratio) for c in scn.components] == [("controller", 2), ("plant", 1)]
    res = cosim.run(scn)
    assert res.completed
    t = res.signals["time"]
    assert np.array_equal(t, start + np.arange(41) * base)
    assert not np.array_equal(t, np.cumsum(np.r_[start, np.full(40, base)]))  # not accumulated
    # the controller steps at even base steps only: a row in mid-step holds its outputs at
    # its last communication point, so each value shows at t_k and t_k + base
    tau = res.signals["controller.tau[1]"]
    assert np.array_equal(tau[0:-1:2], tau[1::2])
    assert not np.array_equal(tau[0:-2:2], tau[2::2])  # and it does change between its steps
    # the plant steps every base step
    assert np.all(np.diff(res.signals["plant.xi_true[1]"][1:]) != 0.0)


def test_decimation_records_every_nth_step_and_the_last(load):
    text = scenario_text(stop=1.05, plant="parameters = { noise_seed = 3 }",
                         recording='signals = ["plant.xi_true", "controller.tau"]')
    full = cosim.run(load(text, "full.toml")).signals
    dec = cosim.run(load(text.replace("[recording]", "[recording]\ndecimation = 10"), "dec.toml"))
    assert dec.scenario.decimation == 10
    rows = list(range(0, 106, 10)) + [105]
    assert np.array_equal(dec.signals["time"], np.array(rows) * 0.01)
    assert len(full) == 106
    for name in full.dtype.names:
        assert np.array_equal(dec.signals[name], full[name][rows]), name


def test_decimation_equal_to_the_step_count_keeps_first_and_last(load):
    text = scenario_text(stop=0.1, recording='signals = ["plant.xi_true"]\ndecimation = 10')
    res = cosim.run(load(text))
    assert np.array_equal(res.signals["time"], np.array([0.0, 10]) * 0.01)


def test_fmu_by_relative_path_is_found(fmu_dir, write_scenario, tmp_path, monkeypatch):
    sub = tmp_path / "fmus_here"
    sub.mkdir()
    shutil.copy(fmu_dir / "AuvPlant.fmu", sub / "CopiedPlant.fmu")
    path = write_scenario(scenario_text(plant_fmu="fmus_here/CopiedPlant.fmu"))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # relative to the scenario file, not to the cwd
    scn = cosim.load_scenario(path, fmu_dir=fmu_dir)  # the controller is named by class
    assert scn.component("plant").fmu_path.resolve() == (sub / "CopiedPlant.fmu").resolve()
    assert scn.component("plant").model_identifier == "AuvPlant"
    res = cosim.run(scn)
    assert res.completed and len(res.signals) == 11
    # a relative path that does not exist is refused naming the key
    bad = write_scenario(scenario_text(plant_fmu="fmus_here/Missing.fmu"), "bad.toml")
    with pytest.raises(ScenarioError) as info:
        cosim.load_scenario(bad, fmu_dir=fmu_dir)
    assert info.value.key == "components.plant.fmu"


RECORDED = ["plant.xi_true", "controller.tau", "controller.d_e", "plant.tilt"]


def test_run_writes_signals_csv_that_reads_back_exactly(load, tmp_path):
    scn = load(scenario_text(stop=0.2, plant="parameters = { noise_seed = 7 }",
                             recording=f"signals = {json.dumps(RECORDED)}"))
    out = tmp_path / "out"
    res = cosim.run(scn, out_dir=out)
    header = (out / "signals.csv").read_text().splitlines()[0]
    expected = (["time [s]"] + [f"plant.xi_true[{i}] [1]" for i in (1, 2, 3)]
                + [f"controller.tau[{i}] [N.m]" for i in (1, 2, 3)]
                + [f"controller.d_e[{i}] [N.m]" for i in (1, 2, 3)] + ["plant.tilt [rad]"])
    assert header == ",".join(expected)
    assert header.startswith("time [s],plant.xi_true[1] [1],")
    back = read_signals(out / "signals.csv")
    assert back.dtype.names == res.signals.dtype.names
    assert len(back) == len(res.signals) == 21
    for name in res.signals.dtype.names:
        assert np.array_equal(back[name], res.signals[name]), name
    assert np.any(res.signals["controller.tau[1]"] != 0.0)  # not a trivially zero file


def test_rerun_into_the_same_out_dir_removes_stale_files(load, tmp_path):
    figure = ('\n[[figures]]\nname = "attitude"\n[[figures.panels]]\nsignals = ["plant.xi_true"]\n')
    metric = ('\n[[metrics]]\nname = "peak"\nkind = "max_abs"\nsignals = ["plant.xi_true[1]"]\n'
              'window = [0.0, 0.2]\n')
    out = tmp_path / "out"
    first = load(scenario_text(stop=0.2, recording='signals = ["plant.xi_true"]' + metric + figure),
                 "first.toml")
    cosim.run(first, out_dir=out)
    assert (out / "attitude.png").is_file()
    assert set(json.loads((out / "metrics.json").read_text())) == {"peak"}

    second = load(scenario_text(stop=0.1, recording='signals = ["plant.xi_true"]'), "second.toml")
    res = cosim.run(second, out_dir=out)
    assert not (out / "attitude.png").exists()
    assert json.loads((out / "metrics.json").read_text()) == {}
    assert len(read_signals(out / "signals.csv")) == len(res.signals) == 11
    assert json.loads((out / "run.json").read_text())["name"] == "second"
    assert not list(out.glob("*.tmp"))


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_run_json_records_completion_coupling_versions_and_seeds(load, tmp_path, coupling):
    scn = load(scenario_text(stop=0.1, plant="parameters = { noise_seed = 11 }"))
    out = tmp_path / "out"
    res = cosim.run(scn, out_dir=out, coupling=coupling)
    info = json.loads((out / "run.json").read_text())
    assert info["completed"] is True
    assert info["error"] is None
    assert info["coupling"] == coupling == res.coupling
    assert info["steps_done"] == 10 == info["steps"]
    assert info["seeds"] == {"plant.noise_seed": 11}
    for name in ("python", "numpy", "scipy", "fmpy", "pythonfmu", "adrc-cosim"):
        assert isinstance(info["versions"].get(name), str) and info["versions"][name], name
    import fmpy
    import numpy
    assert info["versions"]["numpy"] == numpy.__version__
    assert info["versions"]["fmpy"] == fmpy.__version__
    assert info["scenario"] == str(scn.path)
    assert isinstance(info["wall_time_s"], float) and info["wall_time_s"] >= 0.0


def test_run_json_default_seed_is_an_integer(load, tmp_path):
    out = tmp_path / "out"
    cosim.run(load(scenario_text(stop=0.02)), out_dir=out)
    assert json.loads((out / "run.json").read_text())["seeds"] == {"plant.noise_seed": 0}
