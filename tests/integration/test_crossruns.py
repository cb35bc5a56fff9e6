"""Every shipped scenario (the papers' and scenarios/blocks/) exported as SSP and run in
libcosim, ecos and fmpy's SSP simulator, compared with ``cosim run --coupling jacobi`` of
the same scenario.

``blocks/manipulator_e1_linear_adrc`` is the one system with two instances of one FMU
(LinearADRC) whose Integer and Boolean parameters (order, method, error_source, feedforward)
are set by ParameterBindings: issue 21 saw 10 of its 15 outputs differ in libcosim; on this
tree all three tools agree with cosim to 1e-9 over the whole 18.0004 s (joint2.u ends at
0.58978 in each), and this test holds it.

Runs are shortened to keep CI fast: to 5 s past the last event (so every phase of the
experiment, including what the Schedule FMU switches, is covered), at least 15 s, at
most 60 s.

Tolerances, and why:

* libcosim, ecos: 1e-9 absolute. Both step with Jacobi coupling from the same initial
  outputs as cosim, so the signals agree to rounding. What remains is time: libcosim
  hands the FMUs ``t = k*h`` computed from integer nanoseconds, ecos accumulates
  ``t += h``; the reference (sin w t) and the transition disturbance read t, so results
  differ at the level of a few ulp of t (seen: <= 1e-10).
* fmpy.ssp: it starts every connected input at 0 instead of the source's initial output,
  so the controller's first sample sees xi = omega = 0 instead of the (noisy) initial
  measurement (noise std 3e-4 on xi, 3e-3 rad/s on omega): the first attitude error
  differs by that noise (up to ~1e-3 at 3.5 sigma), the first torque by about
  k1*3e-4 + k2*3e-3 = 3e-3 N.m, the rates by ~3e-3 * h / (J + I_A) = 4e-3 rad/s, and the
  difference then decays with the closed loop. So: over the whole run 1e-3 (attitude xi)
  and 1e-2 (rates, torques); over the second half of the run, 1e-8.
"""
from __future__ import annotations

import dataclasses
import zipfile
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.interop.crossrun import run_ecos, run_fmpy_ssp, run_libcosim
from cosim.interop.ssp import export_ssp, validate_ssd

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
SHIPPED_SCENARIOS = sorted(p for p in SCENARIOS.glob("*/*.toml")
                           if p.parent.name in ("auv", "agv", "manipulator", "blocks"))


def _short(scn):
    last = max((ev.time for ev in scn.events), default=scn.start)
    stop = min(scn.stop, max(last + 5.0, scn.start + 15.0), scn.start + 60.0)
    n = round((stop - scn.start) / scn.base_step)
    return dataclasses.replace(scn, stop=scn.start + n * scn.base_step, n_steps=n)


@pytest.fixture(scope="module", params=SHIPPED_SCENARIOS, ids=lambda p: f"{p.parent.name}/{p.stem}")
def exported(request, fmu_dir, tmp_path_factory):
    scn = _short(cosim.load_scenario(request.param, fmu_dir=fmu_dir))
    ssp = export_ssp(scn, tmp_path_factory.mktemp("ssp") / f"{scn.name}.ssp", fmu_dir=fmu_dir)
    ref = cosim.run(scn, coupling="jacobi")
    signals = [n for n in ref.signals.dtype.names if n != "time"]
    return scn, ssp, ref.signals, signals


def _compare(got, ref, signals, tol, since=None):
    n = len(got)
    assert n == len(ref) - 1
    np.testing.assert_allclose(got["time"], ref["time"][1:], rtol=0, atol=1e-9)
    sel = slice(None) if since is None else got["time"] >= since
    for s in signals:
        tol_s = tol(s) if callable(tol) else tol
        err = np.max(np.abs(got[s][sel] - ref[s][1:][sel]))
        assert err <= tol_s, f"{s}: max |difference| {err:.3g} > {tol_s}"


def test_archive_is_schema_valid_and_holds_the_built_fmus(exported, fmu_dir):
    scn, ssp, _, _ = exported
    with zipfile.ZipFile(ssp) as z:
        assert validate_ssd(z.read("SystemStructure.ssd")) == []
        for c in scn.components:
            assert z.read(f"resources/{c.fmu_path.name}") == c.fmu_path.read_bytes()
        if scn.events:
            assert z.read("resources/Schedule.fmu") == (fmu_dir / "Schedule.fmu").read_bytes()


def test_libcosim_agrees(exported):
    scn, ssp, ref, signals = exported
    _compare(run_libcosim(ssp, scn, signals), ref, signals, 1e-9)


def test_ecos_agrees(exported):
    from conftest import require_system_library

    require_system_library("libtbb.so.12")
    scn, ssp, ref, signals = exported
    _compare(run_ecos(ssp, scn, signals), ref, signals, 1e-9)


def _converts_units(scn):
    return any((c.scale, c.offset) != (1.0, 0.0) for c in scn.connections)


def test_fmpy_ssp_agrees(exported):
    scn, ssp, ref, signals = exported
    if _converts_units(scn):
        # fmpy 0.3's simulate_ssp never applies a connection's ssc:LinearTransformation (its
        # ssd.py looks for it in the ssd namespace and simulation.py does not use it): such
        # a system is compared with libcosim and ecos only, which apply it
        assert b"LinearTransformation" in zipfile.ZipFile(ssp).read("SystemStructure.ssd")
        return
    got = run_fmpy_ssp(ssp, scn, signals)
    _compare(got, ref, signals, lambda s: 1e-3 if ".xi" in s else 1e-2)
    _compare(got, ref, signals, 1e-8, since=scn.start + 0.5 * (scn.stop - scn.start))


def test_export_ssp_cli(fmu_dir, tmp_path):
    from cosim.cli import main

    out = tmp_path / "hover.ssp"
    assert main(["export-ssp", str(SCENARIOS / "auv" / "hover.toml"), "--out", str(out),
                 "--fmu-dir", str(fmu_dir)]) == 0
    with zipfile.ZipFile(out) as z:
        assert "SystemStructure.ssd" in z.namelist()


DOC = Path(__file__).resolve().parents[2] / "docs" / "ssp_handoff.md"


def _run_in_child(code, tmp_path, fmu_dir):
    """Run ``code`` in its own process (fmpy unloads the FMUs it ran: see cosim/interop/crossrun.py)."""
    import os
    import subprocess
    import sys

    script = tmp_path / "snippet.py"
    script.write_text(code)
    proc = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True,
                          env={**os.environ, "COSIM_FMU_DIR": str(fmu_dir)}, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def _docs_fmpy_block():
    text = DOC.read_text()
    block = text.split("```python\n", 1)[1].split("```", 1)[0]
    return block.replace('"scenarios/', f'"{SCENARIOS}/')


def test_the_docs_fmpy_example_agrees_with_cosim_run(fmu_dir, tmp_path):
    """docs/ssp_handoff.md's block, run as written: simulate_ssp with parameter_set equals
    cosim run --coupling jacobi (fmpy's row k is cosim's row k + 1)."""
    code = _docs_fmpy_block() + "\nimport numpy\nnumpy.save('fmpy.npy', result)\n"
    out = _run_in_child(code, tmp_path, fmu_dir)
    got = np.load(tmp_path / "fmpy.npy")
    ref = cosim.run(cosim.load_scenario(SCENARIOS / "blocks" / "dc_motor_speed.toml", fmu_dir=fmu_dir),
                    coupling="jacobi").signals
    n = len(ref) - 1
    assert len(got) >= n
    for name in ("plant.omega", "controller.u", "controller.f_hat"):
        np.testing.assert_allclose(got[name][:n], ref[name][1:], rtol=0, atol=1e-9 * max(1.0, np.ptp(ref[name])))
    assert abs(float(out.split()[-1]) - 200.0) < 1e-3  # the block's printed line, "200.0 rad/s"


def test_without_the_parameter_set_fmpy_gives_every_column_zero(fmu_dir, tmp_path):
    """What the export's note warns of: the ParameterBindings ignored, the Schedule empty."""
    code = _docs_fmpy_block().replace(", parameter_set=fmpy_parameter_set(scenario)", "")
    code += "\nimport numpy\nnumpy.save('fmpy.npy', result)\n"
    _run_in_child(code, tmp_path, fmu_dir)
    got = np.load(tmp_path / "fmpy.npy")
    assert all(np.all(got[n] == 0) for n in got.dtype.names if n != "time")


def test_export_ssp_says_when_fmpy_would_ignore_its_bindings(fmu_dir, tmp_path, capsys):
    from cosim.cli import main

    out = tmp_path / "dc.ssp"
    assert main(["export-ssp", str(SCENARIOS / "blocks" / "dc_motor_speed.toml"), "--out", str(out),
                 "--fmu-dir", str(fmu_dir)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines == [str(out), "note: fmpy's simulate_ssp ignores the 15 parameter bindings of this archive, 2 of "
                     "them the Schedule's events; pass parameter_set=cosim.interop.ssp.fmpy_parameter_set(scenario) "
                     "(see docs/ssp_handoff.md)"]
    assert lines[1] in DOC.read_text()


def test_connectors_carry_units_defined_by_the_fmus_base_units(exported):
    import xml.etree.ElementTree as ET

    from fmpy import read_model_description

    from cosim.interop.ssp import NS

    scn, ssp, _, _ = exported
    root = ET.fromstring(zipfile.ZipFile(ssp).read("SystemStructure.ssd"))
    defined = {u.get("name"): u.find("ssc:BaseUnit", NS).attrib for u in root.iterfind("ssd:Units/ssc:Unit", NS)}
    checked = 0
    for comp in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS):
        if comp.get("name") == "schedule":
            continue
        c = scn.component(comp.get("name"))
        fmu_units = {u.name: u.baseUnit for u in read_model_description(str(c.fmu_path)).unitDefinitions}
        for con in comp.iterfind("ssd:Connectors/ssd:Connector", NS):
            var, real = c.variables[con.get("name")], con.find("ssc:Real", NS)
            if real is None:
                continue
            assert real.get("unit") == (var.unit if var.unit in fmu_units else None), con.get("name")
            if real.get("unit"):
                base = fmu_units[var.unit]
                want = {} if base is None else {k: str(getattr(base, k)) for k in
                                                ("kg", "m", "s", "A", "K", "mol", "cd", "rad") if getattr(base, k)}
                assert {k: v for k, v in defined[var.unit].items() if k not in ("factor", "offset")} == want
                checked += 1
    assert checked > 0 or not any(v.unit for c in scn.components for v in c.variables.values())


def test_export_ssp_refuses_a_folder_path_and_a_symlink_and_writes_nothing(fmu_dir, tmp_path, capsys):
    from cosim.cli import main

    scenario = str(SCENARIOS / "blocks" / "dc_motor_speed.toml")
    assert main(["export-ssp", scenario, "--out", f"{tmp_path}/exports/", "--fmu-dir", str(fmu_dir)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exports/: expected the path of an .ssp file, this is a folder" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no file named "exports"
    target = tmp_path / "mine.ssp"
    target.write_bytes(b"the user's")
    link = tmp_path / "link.ssp"
    link.symlink_to(target)
    assert main(["export-ssp", scenario, "--out", str(link), "--fmu-dir", str(fmu_dir)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is a symbolic link" in err[0]
    assert link.is_symlink() and target.read_bytes() == b"the user's"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.ssp", "mine.ssp"]


def test_export_names_the_components_fmpy_confuses(fmu_dir):
    """fmpy 0.3's simulate_ssp gives a parameter of ``ctrl_vg_rate2`` to ``ctrl_vg`` too (it
    matches component names by prefix) and fails with a KeyError; the note says so, and the
    cross-run above runs such a system with fmpy's matcher corrected."""
    from cosim.interop.ssp import fmpy_note, fmpy_prefix_clashes

    scn = cosim.load_scenario(SCENARIOS / "agv" / "step.toml", fmu_dir=fmu_dir)
    clashes = fmpy_prefix_clashes(scn)
    assert ("ctrl_vg", "ctrl_vg_rate2") in clashes and ("plant_vg", "plant_vg_noramp") in clashes
    assert all(b.startswith(a) and a != b for a, b in clashes)
    assert "matches component names by prefix" in fmpy_note(scn)
    hover = cosim.load_scenario(SCENARIOS / "auv" / "hover.toml", fmu_dir=fmu_dir)
    assert fmpy_prefix_clashes(hover) == [] and "prefix" not in fmpy_note(hover)
