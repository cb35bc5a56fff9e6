"""Invariant: an orchestrated run equals the plain in-process loop to 1e-9, per coupling."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import cosim

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from reference_loops import auv_loop  # noqa: E402

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios" / "auv"


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("name", ["hover", "transition_leso_on", "tracking"])
def test_orchestrated_equals_monolithic(name, coupling, fmu_dir, stepping):
    scn = cosim.load_scenario(SCENARIOS / f"{name}.toml", fmu_dir=fmu_dir)
    if name == "tracking":  # 0-60 s covers the LESO switch at 55 s
        import dataclasses

        scn = dataclasses.replace(scn, stop=60.0, n_steps=6000)
    res = cosim.run(scn, coupling=coupling)
    ref = auv_loop(scn, coupling)
    assert res.signals.shape[0] == ref["time"].shape[0]
    assert np.array_equal(res["time"], ref["time"])
    fields = [(f, k) for f, k in (("plant.xi_true", "xi_true"), ("controller.tau", "tau"),
                                  ("controller.d_e", "d_e"), ("plant.xi", "xi"),
                                  ("plant.omega_true", "omega_true"), ("plant.d", "d"))
              if f"{f}[1]" in res.signals.dtype.names]
    assert len(fields) >= 3 + 3 * (name == "hover")  # hover records all six
    for i in range(3):
        for field, key in fields:
            np.testing.assert_allclose(res[f"{field}[{i + 1}]"], ref[key][:, i], rtol=0, atol=1e-9)
    # the LESO switch shows in the record, so the comparison covers both phases
    assert np.max(np.abs(ref["d_e"])) > 1e-3


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_multirate_orchestrated_equals_monolithic(coupling, fmu_dir, write_scenario, stepping):
    """Plant at 5 ms under a 10 ms controller: the plant steps twice per controller sample."""
    text = (SCENARIOS / "transition_leso_on.toml").read_text()
    text = text.replace("base_step = 0.01", "base_step = 0.005")
    text = text.replace('fmu = "AuvPlant"\nstep = 0.01', 'fmu = "AuvPlant"\nstep = 0.005')
    scn = cosim.load_scenario(write_scenario(text), fmu_dir=fmu_dir)
    assert [c.ratio for c in scn.components] == [2, 1]
    res = cosim.run(scn, coupling=coupling)
    ref = auv_loop(scn, coupling)
    assert np.array_equal(res["time"], ref["time"])
    for i in range(3):
        np.testing.assert_allclose(res[f"plant.xi_true[{i + 1}]"], ref["xi_true"][:, i], rtol=0, atol=1e-9)
        np.testing.assert_allclose(res[f"controller.tau[{i + 1}]"], ref["tau"][:, i], rtol=0, atol=1e-9)


def test_couplings_differ(fmu_dir):
    """Jacobi delays the torque by one step: the runs must not be identical."""
    scn = cosim.load_scenario(SCENARIOS / "transition_leso_on.toml", fmu_dir=fmu_dir)
    a = cosim.run(scn, coupling="gauss-seidel")
    b = cosim.run(scn, coupling="jacobi")
    assert np.max(np.abs(a["plant.xi_true[2]"] - b["plant.xi_true[2]"])) > 1e-6


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_native_and_python_stepping_are_bit_identical(coupling, fmu_dir, write_scenario, monkeypatch):
    """The compiled per-step helper and the Python loop give the same bits, also multi-rate
    and with inputs gathered from several sources (the manipulator's joints)."""
    import cosim.engine.native
    from cosim.engine.options import RunOptions

    if cosim.engine.native.step_function() is None:
        pytest.skip("no C compiler: the master steps in Python only")
    text = (SCENARIOS / "transition_leso_on.toml").read_text()
    text = text.replace("base_step = 0.01", "base_step = 0.005")
    text = text.replace('fmu = "AuvPlant"\nstep = 0.01', 'fmu = "AuvPlant"\nstep = 0.005')
    manip = cosim.load_scenario(SCENARIOS.parent / "manipulator" / "e2_adrc.toml", fmu_dir=fmu_dir)
    import dataclasses

    manip = dataclasses.replace(manip, stop=manip.start + 500 * manip.base_step, n_steps=500, metrics=())
    for scn in (cosim.load_scenario(write_scenario(text), fmu_dir=fmu_dir), manip):
        runs = {}
        for native in (True, False):
            runs[native] = cosim.run(scn, coupling=coupling, options=RunOptions(native=native)).signals
        assert runs[True].dtype == runs[False].dtype
        for name in runs[True].dtype.names:
            assert np.array_equal(runs[True][name], runs[False][name]), name
