"""The shipped scenarios that use issue 23's ``[[figures]]`` keys load (their figure tables
pass :func:`cosim.outputs.plots.check_figure`) and keep the keys that make them readable."""
from pathlib import Path

import pytest

from cosim.engine.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _figure(scenario, name):
    return next(f for f in scenario.figures if f["name"] == name)


def test_hover_tells_x_from_y_and_labels_the_switch(fmu_dir):
    sc = load_scenario(SCENARIOS / "auv" / "hover.toml", fmu_dir=fmu_dir)
    for name in ("attitude", "torque", "disturbance"):
        assert _figure(sc, name)["mark_labels"] == ["LESO switched on (30 s)"]
    attitude = _figure(sc, "attitude")["panels"][0]
    assert attitude["styles"][:2] == ["-", "--"] and attitude["markers"][0] == "o"
    torque = _figure(sc, "torque")["panels"]
    assert [p["signals"] for p in torque] == [[f"controller.tau[{i}]"] for i in (1, 2, 3)]


@pytest.mark.parametrize("stem", ["e1_adrc", "e1_pid", "e2_adrc", "e2_pid"])
def test_manipulator_voltages_draw_the_limit(fmu_dir, stem):
    sc = load_scenario(SCENARIOS / "manipulator" / f"{stem}.toml", fmu_dir=fmu_dir)
    for panel in _figure(sc, "voltages")["panels"]:
        assert sorted(line["y"] for line in panel["lines"]) == [-12.0, 12.0]


def test_agv_tracking_has_an_equal_axes_path_and_a_zoomed_transient(fmu_dir):
    sc = load_scenario(SCENARIOS / "agv" / "tracking.toml", fmu_dir=fmu_dir)
    path = _figure(sc, "path")["panels"][0]
    assert path["equal"] is True and path["x"] == ["guidance.X_d", "plant.X"]
    inputs = _figure(sc, "inputs")["panels"]
    assert any(p.get("xlim") == [0.0, 3.0] for p in inputs)
    assert all(p["ylabel"].endswith("]") and not p["ylabel"].startswith("[") for p in inputs)
