"""``[[checks]]`` tables are validated at load like every other table: a bad one is one
line naming the file and the key (cosim.engine.scenario._read_checks, cosim.outputs.checks.check_spec)."""
from __future__ import annotations

import pytest

import cosim
from cosim.errors import ScenarioError
from conftest import AUV_CONNECTIONS

BASE = """
[experiment]
start = 0.0
stop = 1.0
base_step = 0.01

[components.controller]
fmu = "AuvAttitudeController"

[components.plant]
fmu = "AuvPlant"

""" + AUV_CONNECTIONS + """
[recording]
signals = ["plant.xi_true", "plant.d"]
decimation = 10

[[metrics]]
name = "peak"
kind = "max_abs"
signals = ["plant.xi_true[1]"]
window = [0.5, 1.0]
"""


def _checks(*tables):
    return BASE + "".join(f"\n[[checks]]\n{t}\n" for t in tables)


BAD = {
    "unknown_key": (_checks('metric = "peak"\nmaxx = 1.0'), "checks[0].maxx: unknown key"),
    "key_of_another_kind": (_checks('metric = "peak"\nmax = 1.0\nwindow = [0.0, 1.0]'),
                            "checks[0].window: not a key of a metric check"),
    "no_kind": (_checks("max = 1.0"), "checks[0]: expected a check"),
    "unknown_metric": (_checks('metric = "peek"\nmax = 1.0'), "checks[0].metric: expected a metric of this scenario (peak)"),
    "no_bound": (_checks('metric = "peak"'), "checks[0]: expected a bound"),
    "min_above_max": (_checks('metric = "peak"\nmin = 2.0\nmax = 1.0'), "checks[0].min: expected min <= max"),
    "bound_not_a_number": (_checks('metric = "peak"\nmax = "small"'), "checks[0].max: expected a number"),
    "unrecorded_signal": (_checks('signals = ["plant.omega"]\nmax = 1.0'), "checks[0].signals: expected a recorded signal"),
    "empty_signals": (_checks("signals = []\nmax = 1.0"), "checks[0].signals: expected at least one signal"),
    "window_outside_run": (_checks('signals = ["plant.xi_true"]\nmax = 1.0\nwindow = [0.0, 2.0]'),
                           "checks[0].window: expected a time within the run [0, 1] s"),
    "window_without_sample": (_checks('signals = ["plant.xi_true"]\nmax = 1.0\nwindow = [0.42, 0.45]'),
                              "checks[0].window: expected a window holding a recorded sample"),
    "settling_without_band": (_checks('signals = ["plant.xi_true[1]"]\nreference = 0.0\nsettles_within = 1.0'),
                              "checks[0]: expected exactly one band"),
    "settling_both_bands": (_checks('signals = ["plant.xi_true[1]"]\nreference = 0.0\nsettles_within = 1.0\n'
                                    "percent = 5.0\ntolerance = 0.1"), "checks[0]: expected exactly one band"),
    "settling_negative_percent": (_checks('signals = ["plant.xi_true[1]"]\nreference = 1.0\nsettles_within = 1.0\n'
                                          "percent = -5.0"), "checks[0].percent: expected a positive number"),
    "settling_reference_count": (_checks('signals = ["plant.xi_true[1]"]\nreference = ["plant.d"]\n'
                                         "settles_within = 1.0\npercent = 5.0"),
                                 "checks[0].reference: expected one reference per signal (1), got 3"),
    "settling_since_after_window": (_checks('signals = ["plant.xi_true[1]"]\nreference = 0.0\nsettles_within = 1.0\n'
                                            "tolerance = 0.1\nwindow = [0.0, 0.5]\nsince = 0.8"),
                                    "checks[0].since: expected a time in the window"),
    "duplicate_name": (_checks('metric = "peak"\nmax = 1.0', 'metric = "peak"\nmin = 0.0'),
                       "checks[1].name: expected unique check names, 'peak' is also checks[0]'s name"),
    "name_with_a_space": (_checks('name = "my check"\nmetric = "peak"\nmax = 1.0'),
                          "checks[0].name: expected at most 100 letters, digits"),
    "not_an_array": (BASE + "\n[checks]\nmetric = \"peak\"\n", "checks: expected an array of tables"),
}


@pytest.mark.parametrize("text, expected", BAD.values(), ids=BAD.keys())
def test_bad_check_is_one_line_naming_the_key(fmu_dir, write_scenario, text, expected):
    path = write_scenario(text)
    with pytest.raises(ScenarioError) as info:
        cosim.load_scenario(path, fmu_dir=fmu_dir)
    message = str(info.value)
    assert message.startswith(f"{path}: ")
    assert expected in message
    assert "\n" not in message


def test_checks_are_read_with_their_kind_name_and_expanded_signals(fmu_dir, write_scenario):
    path = write_scenario(_checks('metric = "peak"\nmax = 0.1',
                                  'name = "small"\nsignals = ["plant.xi_true"]\nmin = -1.0\nmax = 1.0',
                                  'signals = ["plant.xi_true[1]"]\nreference = 0.0\nsettles_within = 1.0\n'
                                  "tolerance = 0.1"))
    checks = cosim.load_scenario(path, fmu_dir=fmu_dir).checks
    assert [(c["kind"], c["name"]) for c in checks] == [
        ("metric", "peak"), ("signal", "small"), ("settling", "plant.xi_true[1]_settles")]
    assert checks[0]["window"] == [0.5, 1.0]  # the metric's own window
    assert checks[1]["signals"] == ["plant.xi_true[1]", "plant.xi_true[2]", "plant.xi_true[3]"]
    assert checks[1]["window"] == [0.0, 1.0]
    assert checks[2]["since"] == 0.0


def test_a_scenario_without_checks_has_none(fmu_dir, write_scenario):
    assert cosim.load_scenario(write_scenario(BASE), fmu_dir=fmu_dir).checks == ()
