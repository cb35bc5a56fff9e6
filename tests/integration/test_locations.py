"""Where things go never depends on the working directory (cosim.locations, B9).

A relative ``$COSIM_FMU_DIR`` or ``$COSIM_RESULTS_DIR`` is refused with one line and exit
code 2 (it would build or write under the working directory); a relative
``$XDG_CACHE_HOME`` / ``$XDG_DATA_HOME`` is ignored, as the XDG specification says.
"""
from __future__ import annotations

import pytest

import cosim
from cosim import locations
from cosim.cli import main
from cosim.errors import CosimError
from conftest import AUV_CONNECTIONS

SCENARIO = """
[experiment]
name = "located"
stop = 0.03
base_step = 0.01

[components.controller]
fmu = "AuvAttitudeController"
[components.plant]
fmu = "AuvPlant"

""" + AUV_CONNECTIONS + """
[recording]
signals = ["plant.xi_true"]
"""


@pytest.fixture
def cwd(tmp_path, monkeypatch):
    """An empty working folder (the test checks that it stays empty)."""
    d = tmp_path / "cwd"
    d.mkdir()
    monkeypatch.chdir(d)
    return d


@pytest.fixture
def scenario_file(tmp_path):
    p = tmp_path / "located.toml"
    p.write_text(SCENARIO)
    return p


def cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return code, out, err


@pytest.mark.parametrize("variable, function", [("COSIM_FMU_DIR", locations.default_fmu_dir),
                                                ("COSIM_RESULTS_DIR", locations.default_results_dir)])
@pytest.mark.parametrize("value", ["nonsense", "./nonsense", "~/nonsense", "../x"])
def test_relative_override_is_refused_by_the_locations(variable, function, value, monkeypatch, cwd):
    monkeypatch.setenv(variable, value)
    with pytest.raises(locations.LocationError) as info:
        function()
    assert str(info.value) == f"{variable}: expected an absolute path, got {value!r}"
    assert isinstance(info.value, CosimError) and info.value.exit_code == 2
    assert list(cwd.iterdir()) == []


@pytest.mark.parametrize("variable, function", [("COSIM_FMU_DIR", locations.default_fmu_dir),
                                                ("COSIM_RESULTS_DIR", locations.default_results_dir)])
def test_absolute_or_empty_override(variable, function, monkeypatch, tmp_path):
    monkeypatch.setenv(variable, str(tmp_path / "mine"))
    assert function() == tmp_path / "mine"
    monkeypatch.setenv(variable, "")  # empty: as if unset
    assert function().is_absolute()


@pytest.mark.parametrize("argv", [["build"], ["validate"], ["run", "{scenario}"],
                                  ["export-ssp", "{scenario}", "--out", "{tmp}/x.ssp"],
                                  ["reproduce", "--only", "auv", "--out", "{tmp}/repro"]])
def test_cli_with_a_relative_fmu_dir_is_one_line_exit_2(argv, monkeypatch, capsys, cwd, tmp_path, scenario_file):
    monkeypatch.setenv("COSIM_FMU_DIR", "nonsense")
    argv = [a.format(scenario=scenario_file, tmp=tmp_path) for a in argv]
    code, out, err = cli(capsys, *argv)
    assert code == 2
    assert err.splitlines() == ["cosim: error: COSIM_FMU_DIR: expected an absolute path, got 'nonsense'"]
    assert list(cwd.iterdir()) == []
    assert not (tmp_path / "x.ssp").exists() and not (tmp_path / "repro").exists()


def test_cli_run_with_a_relative_results_dir_is_one_line_exit_2(fmu_dir, monkeypatch, capsys, cwd, scenario_file):
    monkeypatch.setenv("COSIM_RESULTS_DIR", "results")
    code, out, err = cli(capsys, "run", scenario_file, "--fmu-dir", fmu_dir, "--no-figures")
    assert code == 2
    assert err.splitlines() == ["cosim: error: COSIM_RESULTS_DIR: expected an absolute path, got 'results'"]
    assert list(cwd.iterdir()) == []


def test_cli_run_with_out_does_not_consult_the_results_variable(fmu_dir, monkeypatch, capsys, cwd,
                                                                 scenario_file, tmp_path):
    monkeypatch.setenv("COSIM_RESULTS_DIR", "results")
    code, out, err = cli(capsys, "run", scenario_file, "--fmu-dir", fmu_dir, "--no-figures",
                         "--out", tmp_path / "out")
    assert code == 0, err
    assert (tmp_path / "out" / "signals.csv").is_file()
    assert list(cwd.iterdir()) == []


def test_python_api_raises_the_location_error(monkeypatch, cwd, scenario_file):
    monkeypatch.setenv("COSIM_FMU_DIR", "nonsense")
    with pytest.raises(locations.LocationError, match=r"^COSIM_FMU_DIR: expected an absolute path, got 'nonsense'$"):
        cosim.load_scenario(scenario_file)
    assert list(cwd.iterdir()) == []


@pytest.mark.parametrize("value", ["relcache", "./rel", "~/rel"])
def test_relative_xdg_folders_are_ignored(value, monkeypatch, cwd, tmp_path):
    """An installed copy: the user folders come from $XDG_*_HOME only when absolute."""
    monkeypatch.delenv("COSIM_FMU_DIR", raising=False)
    monkeypatch.delenv("COSIM_RESULTS_DIR", raising=False)
    monkeypatch.setattr(locations, "checkout_root", lambda: None)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.setenv("XDG_CACHE_HOME", value)
    monkeypatch.setenv("XDG_DATA_HOME", value)
    assert locations.default_fmu_dir().is_relative_to(tmp_path / "home" / ".cache" / "adrc-cosim")
    assert locations.default_results_dir() == tmp_path / "home" / ".local" / "share" / "adrc-cosim" / "results"
    assert locations.xdg_dir("XDG_CACHE_HOME", ".cache") == tmp_path / "home" / ".cache"


def test_a_relative_home_is_refused_when_it_is_needed(monkeypatch, cwd, tmp_path):
    monkeypatch.delenv("COSIM_FMU_DIR", raising=False)
    monkeypatch.setattr(locations, "checkout_root", lambda: None)
    monkeypatch.setenv("HOME", "relhome")
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    with pytest.raises(locations.LocationError, match=r"^HOME: expected an absolute path, got 'relhome'"):
        locations.default_fmu_dir()
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))  # not needed: fine
    assert locations.default_fmu_dir().is_relative_to(tmp_path / "cache")
