"""Every FMU: zero validation problems, units on every Real, and self-contained.

The self-containment test creates a fresh virtual environment with numpy, scipy and fmpy
only (not this project) and runs each FMU there with ``fmpy.simulate_fmu``.
"""
from __future__ import annotations

import json
import subprocess
import venv
import zipfile
import xml.etree.ElementTree as ET

import pytest

EXPECTED = {"AuvAttitudeController", "AuvPlant", "Schedule", "AgvGuidance", "AgvPlant", "AgvSpeedController",
            "AgvSteeringADRC", "AgvSteeringTestPlant", "JointADRC", "JointPID", "ManipulatorPlant",
            "ManipulatorTrajectory", "AgvPaperPlant", "LinearADRC", "NonlinearADRC", "DCMotor", "MassSpringDamper"}


def _fmus(fmu_dir):
    return sorted(fmu_dir.glob("*.fmu"))


def test_all_slaves_are_built(fmu_dir):
    assert EXPECTED <= {p.stem for p in _fmus(fmu_dir)}


def test_validation_has_zero_problems(fmu_dir):
    from fmpy.validation import validate_fmu

    for p in _fmus(fmu_dir):
        assert list(validate_fmu(str(p))) == [], p.name


def test_every_variable_documented_with_unit(fmu_dir):
    for p in _fmus(fmu_dir):
        with zipfile.ZipFile(p) as z:
            md = ET.fromstring(z.read("modelDescription.xml"))
            assert "documentation/index.html" in z.namelist()
            assert any(n.startswith("resources/") and n.endswith("/__init__.py") for n in z.namelist())
        units = {u.get("name") for u in md.iter("Unit")}
        assert md.find("DefaultExperiment") is not None
        for sv in md.iter("ScalarVariable"):
            assert sv.get("description"), (p.name, sv.get("name"))
            typ = next(iter(sv))
            if typ.tag == "Real":  # a general block's signals are in its plant's units, and say so
                assert typ.get("unit") in units or (typ.get("unit") is None and sv.get("description").endswith(
                    "(in the plant's units)")), (p.name, sv.get("name"))


def test_rebuild_only_when_sources_change(fmu_dir):
    from cosim.fmubuild.build import build_all

    assert all(not rebuilt for _, _, rebuilt in build_all(fmu_dir))


# One FMU per process: fmpy.simulate_fmu unloads the FMU's library (dlclose) when it is
# done, and pythonfmu's library cannot be loaded again after that in the same process
# (the next instantiation fails). cosim's master never unloads them.
SCRIPT = r"""
import json, sys
import fmpy
from fmpy.validation import validate_fmu
try:
    import controllers_fmu  # noqa: F401
    have_project = True
except ImportError:
    have_project = False
path = sys.argv[1]
problems = validate_fmu(path)
res = fmpy.simulate_fmu(path, stop_time=0.5, output_interval=0.01)
print(json.dumps({"have_project": have_project, "problems": list(problems), "rows": int(len(res)),
                  "t_end": float(res["time"][-1]),
                  "finite": bool(all(all(float(v) == float(v) for v in row) for row in res))}), flush=True)
"""


@pytest.fixture(scope="module")
def bare_venv(tmp_path_factory):
    d = tmp_path_factory.mktemp("venv")
    venv.EnvBuilder(with_pip=True, clear=True).create(d)
    py = d / "bin" / "python"
    subprocess.run([str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check",
                    "numpy", "scipy", "fmpy"], check=True)
    return py


def test_fmus_run_in_a_fresh_venv_without_the_project(fmu_dir, bare_venv, tmp_path):
    for path in map(str, _fmus(fmu_dir)):
        proc = subprocess.run([str(bare_venv), "-c", SCRIPT, path], capture_output=True, text=True,
                              cwd=tmp_path, timeout=300)
        assert proc.returncode == 0, (path, proc.stderr[-2000:])
        r = json.loads(proc.stdout.strip().splitlines()[-1])
        assert r["have_project"] is False
        assert r["problems"] == [], path
        assert r["rows"] >= 50 and abs(r["t_end"] - 0.5) < 1e-9 and r["finite"], (path, r)
