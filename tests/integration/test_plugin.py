"""The pytest plugin (cosim.pytest_plugin): our own tests through its ``cosim_run`` fixture,
and user sessions in a temporary folder outside the project, run as a user runs them
(``python -m pytest`` in a subprocess, the plugin loaded through its ``pytest11`` entry
point, no conftest)."""
from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import cosim
from cosim.errors import ScenarioError
from cosim.locations import scenario_root

TRANSITION = scenario_root() / "auv" / "transition_leso_on.toml"


# ---- our own tests, written with the plugin's fixture -------------------------------------

def test_doubling_the_observer_bandwidth_about_halves_the_transition_error(cosim_run):
    """The LESO's estimation error of a slowly varying disturbance scales with 1/omega_o."""
    nominal = cosim_run(TRANSITION)
    fast = cosim_run(TRANSITION, set={"controller.omega_o": 3.0})
    assert nominal.run_info["completed"] and fast.run_info["completed"]
    assert fast.result.scenario.component("controller").parameters["omega_o"] == 3.0
    assert fast.metrics["error"] < 0.6 * nominal.metrics["error"]
    assert (nominal.folder / "signals.csv").is_file()


def test_cosim_run_takes_a_scenario_object_and_a_coupling(cosim_run, cosim_fmu_dir):
    scenario = cosim.load_scenario(TRANSITION, fmu_dir=cosim_fmu_dir)
    done = cosim_run(scenario, coupling="jacobi")
    assert done.run_info["coupling"] == "jacobi"
    assert done.signals.dtype.names[0] == "time"
    assert done["time"][-1] == pytest.approx(scenario.stop)


def test_a_bad_override_is_one_line_naming_it(cosim_run):
    with pytest.raises(ScenarioError, match=r"set\.controller\.omega_oo: ") as info:
        cosim_run(TRANSITION, set={"controller.omega_oo": 3.0})
    assert "\n" not in str(info.value)


# ---- user sessions ------------------------------------------------------------------------

def _pytest(folder, *args, timeout=600):
    """``python -m pytest ARGS`` in ``folder``, as a user runs it (none of this session's
    pytest or xdist variables); returns the completed process."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTEST_", "COSIM_"))}
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-q",
                           f"--basetemp={folder / 'basetemp'}", *args],
                          cwd=folder, env=env, capture_output=True, text=True, timeout=timeout)


def _write(folder, name, text):
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(text))
    return path


def test_the_shipped_scenario_checks_pass(tmp_path, fmu_dir):
    """``pytest --cosim-scenarios scenarios``: one item per check of every shipped scenario."""
    files = [p for p in sorted(scenario_root().rglob("*.toml")) if "sweeps" not in p.parts]
    n_checks = sum(len(cosim.load_scenario(p, fmu_dir=fmu_dir).checks) for p in files)
    assert n_checks >= 20
    proc = _pytest(tmp_path, "--cosim-scenarios", str(scenario_root()))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert re.search(rf"\b{n_checks} passed\b", proc.stdout), proc.stdout


def test_a_failing_check_names_value_bound_window_file_and_kept_folder(tmp_path):
    text = TRANSITION.read_text() + textwrap.dedent("""
        [[checks]]
        name = "too_tight"
        metric = "error"
        max = 0.001
        [[checks]]
        name = "tau_tiny"
        signals = ["controller.tau[2]"]
        window = [10.0, 20.0]
        max = 0.01
        """)
    scenario = _write(tmp_path, "mine/transition.toml", text)
    proc = _pytest(tmp_path, "--cosim-scenarios", "mine", "--cosim-keep")
    out = proc.stdout
    assert proc.returncode == 1, out + proc.stderr
    assert "2 failed" in out and "passed" in out  # the file's own checks pass
    assert re.search(r"measured: error = 0\.004\d+\n  bound:    value <= 0\.001\n"
                     r"  window:   \[10, 25\] s\n", out), out  # the metric's window
    assert re.search(r"measured: min -?[\d.e-]+ N\.m \(controller\.tau\[2\] at t = [\d.]+ s\), max 0\.0[1-9]\d* N\.m "
                     r"\(controller\.tau\[2\] at t = 1\d(\.\d+)? s\)", out), out  # with the signal's unit
    assert f"scenario: {scenario}" in out
    kept = {Path(p) for p in re.findall(r"run kept in: (\S+)", out)}
    assert len(kept) == 1  # the file's checks share one run
    folder = kept.pop()
    assert (folder / "run.json").is_file() and list(folder.glob("*.png"))


def test_xdist_workers_share_each_scenario_run(tmp_path):
    """Under ``-n 2`` (default scheduling, which splits a file's checks between the
    workers) each scenario file is run once: into the session's shared ``cosim-runs``."""
    checks = "".join(f'\n[[checks]]\nname = "tau_{i}"\nsignals = ["controller.tau[{i}]"]\nmin = -0.2\nmax = 0.2\n'
                     for i in (1, 2, 3))
    for name in ("one", "two"):
        text = TRANSITION.read_text().replace('name = "transition_leso_on"', f'name = "{name}"')
        _write(tmp_path, f"mine/{name}.toml", text + checks)
    proc = _pytest(tmp_path, "--cosim-scenarios", "mine", "--cosim-keep", "-n", "2", "-p", "xdist")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "10 passed" in proc.stdout  # 2 x (2 shipped + 3 added) checks
    shared = sorted(p.parent.name for p in (tmp_path / "basetemp").rglob("run.json"))
    assert [n.rsplit("-", 1)[0] for n in shared] == ["one", "two"]
    assert all((tmp_path / "basetemp" / "cosim-runs" / n).is_dir() for n in shared)


def test_a_bad_check_is_a_one_line_collection_error(tmp_path):
    """... reported after building only the two FMUs the scenario names (issue 21: every FMU
    was built first, 42 s)."""
    _write(tmp_path, "mine/bad.toml", TRANSITION.read_text() + '\n[[checks]]\nmetric = "error"\nmaxx = 1.0\n')
    proc = _pytest(tmp_path, "--cosim-scenarios", "mine")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert re.search(re.escape(f"{tmp_path / 'mine' / 'bad.toml'}: checks[") + r"\d+" +
                     re.escape("].maxx: unknown key (expected one of: max, metric, min, name)\n"), proc.stdout)
    assert "Traceback" not in proc.stdout + proc.stderr
    built = sorted(p.name for p in (tmp_path / "basetemp" / "cosim-fmus").glob("*.fmu"))
    assert built == ["AuvAttitudeController.fmu", "AuvPlant.fmu"]


def test_cosim_fmu_dir_leaves_the_rootdir_alone(tmp_path):
    """An FMU folder inside a project with its own pytest configuration: the user's items are
    still named from the user's folder, and the project's ini file is not used."""
    project = tmp_path / "project"
    _write(tmp_path, "project/pyproject.toml", '[tool.pytest.ini_options]\ntestpaths = ["tests"]\n')
    (project / "fmus").mkdir()  # pytest reads an existing folder among the arguments as a test path
    user = tmp_path / "user"
    _write(user, "p/transition.toml", TRANSITION.read_text())
    proc = _pytest(user, "--cosim-scenarios", "p", "--cosim-fmu-dir", str(project / "fmus"), "--collect-only")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    ids = [line for line in proc.stdout.splitlines() if "::" in line]
    # before: the rootdir was the project (its ini file), the items ../user/p/transition.toml::...
    assert ids == ["p/transition.toml::error", "p/transition.toml::torque_bounded"], proc.stdout
    assert sorted(p.name for p in (project / "fmus").glob("*.fmu")) == ["AuvAttitudeController.fmu", "AuvPlant.fmu"]


def test_a_missing_scenario_folder_is_a_usage_error(tmp_path):
    proc = _pytest(tmp_path, "--cosim-scenarios", "nowhere")
    assert proc.returncode == 4
    assert "--cosim-scenarios: expected a folder or a scenario file, 'nowhere' does not exist" in proc.stderr


USER_TESTS = f"""
    import os
    from pathlib import Path

    import pytest

    SCENARIO = {str(TRANSITION)!r}


    @pytest.mark.parametrize("omega_o", [1.5, 3.0])
    def test_transition(cosim_run, cosim_fmu_dir, omega_o):
        run = cosim_run(SCENARIO, set={{"controller.omega_o": omega_o}})
        worker = os.environ.get("PYTEST_XDIST_WORKER", "none")
        Path(f"fmu_dir_{{omega_o}}_{{worker}}.txt").write_text(str(cosim_fmu_dir))
        assert run.metrics["error"] < 0.01
    """


def test_a_user_suite_under_xdist_shares_one_fmu_build(tmp_path):
    _write(tmp_path, "test_mine.py", USER_TESTS)
    proc = _pytest(tmp_path, "-n", "2", "-p", "xdist")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "2 passed" in proc.stdout
    records = sorted(tmp_path.glob("fmu_dir_*.txt"))
    assert len({p.name.rsplit("_", 1)[1] for p in records}) == 2  # both workers ran a test
    assert {p.read_text() for p in records} == {str(tmp_path / "basetemp" / "cosim-fmus")}
    assert not list((tmp_path / "basetemp").rglob("signals.csv"))  # run folders removed


def test_a_failing_user_test_names_its_kept_runs(tmp_path):
    _write(tmp_path, "test_mine.py", USER_TESTS.replace("< 0.01", "< 0.003"))
    proc = _pytest(tmp_path, "--cosim-keep")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "1 failed, 1 passed" in proc.stdout
    section = proc.stdout.split("cosim runs kept", 1)[1].splitlines()
    folder = Path(section[1].strip())
    assert folder.is_relative_to(tmp_path / "basetemp") and list(folder.glob("*.png"))


def test_the_plugin_costs_nothing_unused(tmp_path):
    _write(tmp_path, "test_plain.py", """
        import sys

        def test_plain():
            assert not {"cosim.fmubuild.build", "cosim.engine.run", "cosim.engine.run", "cosim.engine.scenario"} & set(sys.modules)
        """)
    proc = _pytest(tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert not (tmp_path / "basetemp" / "cosim-fmus").exists()
