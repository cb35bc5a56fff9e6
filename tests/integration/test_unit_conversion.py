"""A connection's declared unit conversion reaches the input: ``input = scale * output + offset``,
the same in the master's Python loop and its C helper, for both couplings."""
from __future__ import annotations

import numpy as np
import pytest

import cosim

LOOP = """
[experiment]
stop = 0.5
base_step = 0.01
coupling = "{coupling}"

[components.controller]
fmu = "AuvAttitudeController"
[components.plant]
fmu = "AuvPlant"

[[connections]]
from = "plant.xi"
to = "controller.xi"
[[connections]]
from = "plant.omega"
to = "controller.omega"
[[connections]]
from = "controller.tau"
to = "plant.tau"
{conversion}

[recording]
signals = ["controller.tau", "plant.tau_applied", "plant.xi_true"]
"""


def _run(write_scenario, fmu_dir, coupling, conversion, options=None):
    path = write_scenario(LOOP.format(coupling=coupling, conversion=conversion))
    return cosim.run(cosim.load_scenario(path, fmu_dir=fmu_dir), options=options).signals


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_declared_conversion_reaches_the_input(coupling, stepping, write_scenario, fmu_dir):
    s = _run(write_scenario, fmu_dir, coupling, "scale = 0.5\noffset = 0.01")
    if coupling == "gauss-seidel":  # the plant stepped with the controller's latest tau
        for i in (1, 2, 3):
            tau, applied = s[f"controller.tau[{i}]"][1:], s[f"plant.tau_applied[{i}]"][1:]
            assert np.abs(tau).max() > 0.01  # the loop is doing something
            np.testing.assert_allclose(applied, 0.5 * tau + 0.01, rtol=0, atol=1e-15)
    identity = _run(write_scenario, fmu_dir, coupling, "scale = 1.0\noffset = 0.0")
    plain = _run(write_scenario, fmu_dir, coupling, "")
    assert identity.tobytes() == plain.tobytes()
    assert not np.array_equal(s["plant.xi_true[1]"], plain["plant.xi_true[1]"])


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_native_and_python_loops_convert_alike(coupling, write_scenario, fmu_dir):
    import cosim.engine.native
    from cosim.engine.options import RunOptions

    assert cosim.engine.native.step_function() is not None
    runs = []
    for native in (True, False):
        runs.append(_run(write_scenario, fmu_dir, coupling, "scale = 0.7\noffset = -0.02", RunOptions(native=native)))
    assert runs[0].tobytes() == runs[1].tobytes()
