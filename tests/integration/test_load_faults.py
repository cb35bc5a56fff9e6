"""Faults while loading (issue 22): a binary that does not load and an instantiation that
fails, FMI 2.0 and FMI 3.0 alike, stop a run as one line naming the component and the
loader's reason, exit code 1, no traceback; ``run.json`` says what happened and nothing is
left in a staging folder.

The FMUs are C test FMUs (``tests/integration/c_fmus3/README.md``, "The FMUs the master
refuses or cannot load"): NoLoad3 and NoLoad2 need a symbol nothing defines, BadToken3 and
BadGuid2 carry a model description whose instantiationToken (guid) is not the binary's.
Each is the second component of a scenario whose first one loads (Counter, Arrays3), so the
fault comes after another component was instantiated.
"""
from __future__ import annotations

import json

import pytest

import cosim
from c_fmus import c_fmus  # noqa: F401  (session fixture)
from c_fmus3 import c_fmus3, fault_fmus2, scenario_text  # noqa: F401  (session fixtures)
from cosim.cli import main
from cosim.errors import RunFault
from cosim.outputs.outdir import STAGING_PREFIX




#: name -> (the edition's good first component, the loader's reason in the message)
CASES = {
    "NoLoad3": ("Arrays3", "undefined symbol: adrc_missing_runtime"),
    "BadToken3": ("Arrays3", "wrong instantiationToken"),
    "NoLoad2": ("Counter", "undefined symbol: adrc_missing_runtime"),
    "BadGuid2": ("Counter", "wrong guid"),
}


@pytest.fixture
def fmus(c_fmus, c_fmus3, fault_fmus2):
    return {**c_fmus, **c_fmus3, **fault_fmus2}


def _scenario(tmp_path, fmus, name):
    good, _ = CASES[name]
    path = tmp_path / "fault.toml"
    signal = "good.total" if good == "Arrays3" else "good.n"
    path.write_text(scenario_text({"good": {"fmu": fmus[good]}, "bad": {"fmu": fmus[name]}},
                                  signals=[signal]))
    return path


@pytest.mark.parametrize("name", list(CASES))
def test_a_load_fault_is_one_line_naming_the_component_and_the_reason(fmus, tmp_path, capsys, monkeypatch, name):
    _scenario(tmp_path, fmus, name)
    monkeypatch.chdir(tmp_path)  # relative paths: fmpy leaves a failed load in the binary's folder
    code = main(["run", "fault.toml", "--out", "out"])
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert code == 1
    assert len(err) == 1 and err[0].startswith("cosim: error: ") and "Traceback" not in err[0], err
    assert ": bad: " in err[0] and CASES[name][1] in err[0]
    assert json.loads((tmp_path / "out" / "run.json").read_text())["completed"] is False


@pytest.mark.parametrize("name", list(CASES))
def test_run_json_says_what_happened_and_nothing_stays_in_staging(fmus, tmp_path, name):
    path = _scenario(tmp_path, fmus, name)
    out = tmp_path / "out"
    with pytest.raises(RunFault) as info:
        cosim.run(cosim.load_scenario(path), out_dir=out, figures=False)
    assert ": bad: " in str(info.value) and "\n" not in str(info.value)
    run = json.loads((out / "run.json").read_text())
    assert run["completed"] is False and run["steps_done"] == 0
    assert ": bad: " in run["error"] and CASES[name][1] in run["error"]
    assert "killed" not in run["error"]
    assert not [p.name for p in out.iterdir() if p.name.startswith(STAGING_PREFIX)]
    header = (out / "signals.csv").read_text().splitlines()
    assert header[0].startswith("time [s],good.")  # the header, and no row: nothing was computed
