"""Each FMU runs its own bundled code under private names (issue 13, "Private code per FMU").

Every check loads FMUs with ``fmpy.simulate_fmu`` in a fresh Python process of its own (the
test process has the project imported and many FMUs loaded already), which ends normally:
no ``os._exit``, so that a crash at exit is seen as the exit code, reported apart from the
results of the runs.
"""
from __future__ import annotations

import ast
import json
import random
import shutil
import subprocess
import sys
import zipfile

import pytest

from cosim.fmubuild.build import SlaveSource, build_one, discover_slaves
from cosim.fmubuild.private_names import PREFIX

#: every FMU of the project
N_FMUS = len(discover_slaves())

RUN_ALL = r"""
import json, sys
import fmpy
ok, failed = [], []
for path in sys.argv[1:]:
    md = fmpy.read_model_description(path)
    de = md.defaultExperiment
    start, step = float(de.startTime or 0.0), float(de.stepSize)
    try:
        res = fmpy.simulate_fmu(path, start_time=start, stop_time=start + 20 * step, output_interval=step)
        ok.append(path) if len(res) >= 20 else failed.append([path, f"{len(res)} rows"])
    except Exception as exc:
        failed.append([path, f"{type(exc).__name__}: {exc}"])
print(json.dumps({"ok": len(ok), "failed": failed}), flush=True)
"""

ORDERS = {
    "alphabetical": lambda names: sorted(names),
    "reversed": lambda names: sorted(names, reverse=True),
    "shuffled": lambda names: random.Random(13).sample(sorted(names), len(names)),
}


def _run(script, *args, cwd):
    proc = subprocess.run([sys.executable, "-c", script, *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, timeout=600)
    lines = proc.stdout.strip().splitlines()
    assert lines, (proc.returncode, proc.stderr[-3000:])
    return json.loads(lines[-1]), proc.returncode, proc.stderr


@pytest.fixture(scope="module")
def all_orders(fmu_dir, tmp_path_factory):
    """order -> (result, exit code, stderr) of one process running all 12 FMUs in that order."""
    fmus = {p.stem: p for p in fmu_dir.glob("*.fmu")}
    assert len(fmus) == N_FMUS
    cwd = tmp_path_factory.mktemp("orders")
    return {name: _run(RUN_ALL, *[fmus[n] for n in order(fmus)], cwd=cwd) for name, order in ORDERS.items()}


@pytest.mark.parametrize("order", ORDERS)
def test_all_12_fmus_run_in_one_process(all_orders, order):
    result, _, stderr = all_orders[order]
    assert result["failed"] == [], stderr[-2000:]
    assert result["ok"] == N_FMUS


@pytest.mark.parametrize("order", ORDERS)
def test_the_process_that_ran_all_12_exits_cleanly(all_orders, order):
    """Reported apart from the runs: pythonfmu's stock layer may abort at interpreter exit."""
    _, code, stderr = all_orders[order]
    assert code == 0, f"exit code {code}: {stderr[-1000:]}"


def test_resources_hold_only_private_names(fmu_dir):
    for path in sorted(fmu_dir.glob("*.fmu")):
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
            module = z.read("resources/slavemodule.txt").decode().strip()
        assert module.startswith(f"{PREFIX}{path.stem}_"), path.name
        tops = {n.split("/")[1] for n in names if n.startswith("resources/")}
        # slavemodule.txt and the export layer's marker are data files read by path, never imported
        data = {"slavemodule.txt", "cosim_export_layer.txt"}
        assert tops - data - {f"{module}.py"} == {f"{module}_{p}" for p in tops_of(tops, module)}
        assert f"{module}_pythonfmu" in tops, path.name


def tops_of(tops, module):
    return {t[len(module) + 1:] for t in tops if t.startswith(module + "_")}


SHARED = {"controllers_fmu", "plants_fmu", "pythonfmu"}


def test_no_bundled_file_imports_a_shared_name(fmu_dir):
    """pythonfmu's own csvbuilder and __main__ import 'pythonfmu' by name; the guard too."""
    for path in sorted(fmu_dir.glob("*.fmu")):
        with zipfile.ZipFile(path) as z:
            sources = {n: z.read(n).decode() for n in z.namelist() if n.startswith("resources/") and n.endswith(".py")}
        assert len(sources) > 10
        for name, text in sources.items():
            for node in ast.walk(ast.parse(text)):
                if isinstance(node, ast.Import):
                    assert not {a.name.split(".")[0] for a in node.names} & SHARED, (path.name, name, node.lineno)
                elif isinstance(node, ast.ImportFrom) and not node.level:
                    assert node.module.split(".")[0] not in SHARED, (path.name, name, node.lineno)


LEAVES_SYS_MODULES = r"""
import importlib.util, json, sys
import fmpy
shared = ("controllers_fmu", "plants_fmu", "pythonfmu")
origin = {name: importlib.util.find_spec(name).origin for name in shared}
before, path_before = dict(sys.modules), list(sys.path)
for path in sys.argv[1:]:
    fmpy.simulate_fmu(path, stop_time=0.05, output_interval=0.01)
changed = sorted(k for k, m in before.items() if sys.modules.get(k) is not m)
new = sorted(set(sys.modules) - set(before))
import controllers_fmu, plants_fmu, pythonfmu
from cosim.fmubuild.build import discover_slaves
added = [p for p in sys.path if p not in path_before]  # the FMUs' resources folders
files = {k: getattr(sys.modules[k], "__file__", None) or "" for k in new}
from_fmus = sorted(k for k, f in files.items() if any(f.startswith(p) for p in added))
print(json.dumps({"changed": changed, "new": new, "from_fmus": from_fmus, "added": added, "origin": origin,
                  "now": {m.__name__: m.__file__ for m in (controllers_fmu, plants_fmu, pythonfmu)},
                  "slaves": [s.class_name for s in discover_slaves()]}), flush=True)
"""


def test_an_fmu_leaves_sys_modules_and_the_project_alone(fmu_dir, tmp_path):
    paths = [fmu_dir / "JointADRC.fmu", fmu_dir / "AuvPlant.fmu"]
    r, _, stderr = _run(LEAVES_SYS_MODULES, *paths, cwd=tmp_path)
    with zipfile.ZipFile(paths[0]) as z1, zipfile.ZipFile(paths[1]) as z2:
        private = [z.read("resources/slavemodule.txt").decode().strip() for z in (z1, z2)]
    assert r["changed"] == []
    foreign = [k for k in r["new"] if not any(k == p or k.startswith(p + "_") or k.startswith(p + ".")
                                                  for p in private)]
    # the host's own imports (numpy, fmpy's lazy ones, ...) come from the host, never from an FMU
    assert not {k.split(".")[0] for k in foreign} & {"controllers_fmu", "plants_fmu", "pythonfmu"}
    assert len(r["added"]) == 2
    assert [k for k in r["from_fmus"] if k in foreign] == []
    assert any(k.startswith(private[0] + "_controllers_fmu.") for k in r["new"])
    assert any(k.startswith(private[1] + "_plants_fmu.") for k in r["new"])
    assert r["now"] == r["origin"]
    assert r["slaves"] == [s.class_name for s in discover_slaves()] and len(r["slaves"]) == N_FMUS


RUN_SPEED = r"""
import json, sys
import fmpy
out = []
for path in sys.argv[1:]:
    res = fmpy.simulate_fmu(path, stop_time=0.03, output_interval=0.01, output=["u_V"],
                            start_values={"V_d": 0.01, "V": 0.0})
    out.append(float(res["u_V"][-1]))
print(json.dumps(out), flush=True)
"""


def test_two_builds_with_different_code_each_run_their_own(tmp_path):
    """A copy of controllers_fmu whose speed law has a factor 2: both builds in one process."""
    original = next(s for s in discover_slaves() if s.class_name == "AgvSpeedController")
    pkg = tmp_path / "src" / "controllers_fmu"
    shutil.copytree(original.package_dir, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    law = pkg / "adrc" / "agv_control.py"
    old = "self._k * (float(V_d) - float(V))"
    assert law.read_text().count(old) == 1
    law.write_text(law.read_text().replace(old, "2.0 * " + old))
    changed = SlaveSource(original.class_name, pkg / "slaves" / original.script.name, pkg)
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    a = build_one(changed, tmp_path / "a" / "AgvSpeedController.fmu")
    b = build_one(original, tmp_path / "b" / "AgvSpeedController.fmu")
    import cosim.fmubuild.build as cb

    version = cb._pythonfmu_version()
    assert changed.digest(version) != original.digest(version)
    assert changed.private_name(version) != original.private_name(version)
    for order in ((a, b), (b, a)):
        values, _, stderr = _run(RUN_SPEED, *order, cwd=tmp_path)
        expect = {a: 2 * 160 * 0.01, b: 160 * 0.01}
        assert values == pytest.approx([expect[p] for p in order], rel=1e-12), stderr[-2000:]


BUILD_WHILE_LOADED = r"""
import json, sys
import fmpy
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from cosim.fmubuild.build import build_one, discover_slaves
from cosim.fmubuild.private_names import is_private
path, out = sys.argv[1], sys.argv[2]
md = read_model_description(path)
fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier="JointPID", instanceName="a")
fmu.instantiate()
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.exitInitializationMode()
private = open(f"{fmu.unzipDirectory}/resources/slavemodule.txt").read().strip()
before = {k: m for k, m in sys.modules.items() if is_private(k, private)}
slave = next(s for s in discover_slaves() if s.class_name == "JointPID")
build_one(slave, out)
after = {k: m for k, m in sys.modules.items() if is_private(k, private)}
fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.0011)
print(json.dumps({"private": private, "same": sorted(before) == sorted(after)
                  and all(after[k] is m for k, m in before.items()), "n": len(before)}), flush=True)
"""


def test_building_an_fmu_that_is_loaded_in_the_process_leaves_its_modules(fmu_dir, tmp_path):
    r, _, stderr = _run(BUILD_WHILE_LOADED, fmu_dir / "JointPID.fmu", tmp_path / "JointPID.fmu", cwd=tmp_path)
    assert r["n"] > 3 and r["same"], (r, stderr[-2000:])
    with zipfile.ZipFile(tmp_path / "JointPID.fmu") as z:
        assert z.read("resources/slavemodule.txt").decode().strip() == r["private"]


@pytest.mark.parametrize("content, message", [
    (b"import pythonfmu.enums\n", "'import pythonfmu.enums' binds the shared name 'pythonfmu'"),
    (b"x = '\xff'\n", "not UTF-8 text"),
])
def test_bundled_code_the_rewrite_cannot_rename_is_one_build_error(tmp_path, content, message):
    from cosim.errors import BuildError

    original = next(s for s in discover_slaves() if s.class_name == "AgvSpeedController")
    pkg = tmp_path / "controllers_fmu"
    shutil.copytree(original.package_dir, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    (pkg / "adrc" / "extra.py").write_bytes(content)
    slave = SlaveSource(original.class_name, pkg / "slaves" / original.script.name, pkg)
    with pytest.raises(BuildError, match=message) as err:
        build_one(slave, tmp_path / "AgvSpeedController.fmu")
    assert "\n" not in str(err.value) and str(pkg / "adrc" / "extra.py") in str(err.value)
    assert list(tmp_path.glob("*.fmu*")) == []
