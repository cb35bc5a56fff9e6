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
from cosim.crossrun import run_ecos, run_fmpy_ssp, run_libcosim
from cosim.ssp import export_ssp, validate_ssd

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
