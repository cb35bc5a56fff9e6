"""A fault mid-run stops the run naming component, variable and time; results are kept."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

import cosim
from cosim.outputs.results import read_signals

HERE = Path(__file__).parent

SCENARIO = """
[experiment]
stop = 1.0
base_step = 0.01

[components.controller]
fmu = "AuvAttitudeController"

[components.plant]
fmu = "AuvPlant"

[components.probe]
fmu = "{fmu}"
parameters = {{ t_fault = 0.5, mode = {mode} }}

[[connections]]
from = "plant.xi"
to = "controller.xi"
[[connections]]
from = "plant.omega"
to = "controller.omega"
[[connections]]
from = "controller.tau"
to = "plant.tau"
[[connections]]
from = "plant.xi_true[1]"
to = "probe.u"

[recording]
signals = ["plant.xi_true", "probe.y"]
"""


@pytest.fixture(scope="module")
def injector(tmp_path_factory):
    from pythonfmu.builder import FmuBuilder

    from cosim.fmubuild import export_layer

    d = tmp_path_factory.mktemp("injector")
    stock = FmuBuilder.build_FMU(HERE / "fault_injector_slave.py", dest=d)
    return export_layer.rewrite_fmu(stock, d / "FaultInjectorLayer.fmu")  # the layer cosim build puts in


# mode 2 (an exception escaping do_step, fmi2Fatal) is not run: pythonfmu's C++ error path
# leaves the embedded interpreter in a state that crashes a later garbage collection in
# the same process, so our slaves never let an exception escape (tested in tests/slaves).
@pytest.mark.parametrize("mode, detail", [(0, "non-finite"), (1, "Discard")])
def test_fault_stops_run_and_keeps_results(mode, detail, injector, fmu_dir, write_scenario, tmp_path,
                                           stepping):
    path = write_scenario(SCENARIO.format(fmu=str(injector), mode=mode))
    out = tmp_path / "out"
    with pytest.raises(cosim.RunFault) as info:
        cosim.run(path, out_dir=out, fmu_dir=fmu_dir)
    fault = info.value
    assert fault.component == "probe"
    assert detail in str(fault)
    if mode == 0:
        assert fault.variable == "y"
    assert fault.time == pytest.approx(0.5, abs=0.011)
    run = json.loads((out / "run.json").read_text())
    assert run["completed"] is False and "probe" in run["error"]
    assert run["native_step"] is (stepping == "native")
    data = read_signals(out / "signals.csv")
    assert len(data) == fault.result.signals.shape[0] >= 50
    assert data["time"][-1] == pytest.approx(0.5, abs=0.011)
    assert (data["plant.xi_true[1]"] == fault.result.signals["plant.xi_true[1]"]).all()


def test_fault_through_cli_exits_nonzero(injector, fmu_dir, write_scenario, tmp_path, capsys):
    from cosim.cli import main

    path = write_scenario(SCENARIO.format(fmu=str(injector), mode=0))
    code = main(["run", str(path), "--out", str(tmp_path / "o"), "--fmu-dir", str(fmu_dir)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1
    assert "probe.y" in err[0] and "t = 0.5" in err[0]


PLANT_ONLY = """
[experiment]
stop = 20.0
base_step = 0.01
[components.plant]
fmu = "AuvPlant"
parameters = { d_hang = [0.0, 0.0, 0.0] }
inputs = { "tau[3]" = 0.3 }
[recording]
signals = ["plant.xi_true"]
"""


def test_rodrigues_singularity_stops_the_run(fmu_dir, write_scenario, tmp_path, stepping):
    """A constant yaw torque spins the free yaw axis towards a rotation of pi."""
    with pytest.raises(cosim.RunFault) as info:
        cosim.run(write_scenario(PLANT_ONLY), out_dir=tmp_path / "o", fmu_dir=fmu_dir)
    msg = str(info.value)
    assert info.value.component == "plant" and "xi_limit" in msg and "Rodrigues" in msg
    data = read_signals(tmp_path / "o" / "signals.csv")
    assert abs(data["plant.xi_true[3]"][-1]) > 5.0


def test_bad_controller_parameter_is_reported(fmu_dir, write_scenario, tmp_path):
    text = SCENARIO.replace('[components.probe]\nfmu = "{fmu}"\nparameters = {{ t_fault = 0.5, mode = {mode} }}\n', "")
    text = text.replace('[[connections]]\nfrom = "plant.xi_true[1]"\nto = "probe.u"\n', "")
    text = text.replace('"probe.y"', '"plant.xi"').replace("{{", "{").replace("}}", "}")
    text = text.replace('fmu = "AuvAttitudeController"', 'fmu = "AuvAttitudeController"\nparameters = { omega_o = -1.5 }')
    with pytest.raises(cosim.RunFault) as info:
        cosim.run(write_scenario(text), fmu_dir=fmu_dir)
    assert info.value.component == "controller" and "omega" in str(info.value)
    assert info.value.time == 0.0


def test_hostile_fmu_is_refused_before_anything_is_written(fmu_dir, write_scenario, tmp_path, capsys):
    import shutil
    import zipfile

    from cosim.cli import main

    bad = tmp_path / "Hostile.fmu"
    shutil.copy(fmu_dir / "AuvPlant.fmu", bad)
    with zipfile.ZipFile(bad, "a") as z:
        z.writestr("../../escaped.txt", "x")
    path = write_scenario(PLANT_ONLY.replace('fmu = "AuvPlant"', f'fmu = "{bad}"').replace("stop = 20.0", "stop = 0.1"))
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out), "--fmu-dir", str(fmu_dir)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "escapes the target folder" in err[0]
    assert not out.exists() and not (tmp_path.parent / "escaped.txt").exists()
