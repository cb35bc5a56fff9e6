"""Paper B on the built FMUs: short orchestrated runs, orchestrated == monolithic, claims, report."""
from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.errors import RunFault

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from reference_loops_manipulator import manipulator_loop  # noqa: E402

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios" / "manipulator"
NAMES = ("e1_adrc", "e1_pid", "e2_adrc", "e2_pid")


def _short(scn, stop):
    n = round((stop - scn.start) / scn.base_step)
    return dataclasses.replace(scn, stop=scn.start + n * scn.base_step, n_steps=n)


@pytest.fixture(scope="module")
def short_runs(fmu_dir):
    """2.2 s of each scenario (approach and the first section and a half)."""
    out = {}
    for name in NAMES:
        scn = _short(cosim.load_scenario(SCENARIOS / f"{name}.toml", fmu_dir=fmu_dir), 2.2)
        out[f"manipulator/{name}"] = cosim.run(scn)
    return out


@pytest.mark.parametrize("name", NAMES)
def test_scenarios_load(name, fmu_dir):
    scn = cosim.load_scenario(SCENARIOS / f"{name}.toml", fmu_dir=fmu_dir)
    assert scn.base_step == 0.0011 and scn.n_steps == 16364
    assert scn.stop == pytest.approx(16364 * 0.0011)
    assert [c.name for c in scn.components] == ["joint1", "joint2", "plant", "trajectory"]
    j1, j2 = scn.component("joint1"), scn.component("joint2")
    assert j1.fmu_path == j2.fmu_path  # one FMU, two instances, behaviour by parameters
    payload = scn.component("plant").parameters["m_payload"]
    assert payload == (0.2 if name.startswith("e2") else 0.0)


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("name", ["e1_adrc", "e2_pid"])
def test_orchestrated_equals_monolithic(name, coupling, fmu_dir):
    scn = _short(cosim.load_scenario(SCENARIOS / f"{name}.toml", fmu_dir=fmu_dir), 1.0)
    res = cosim.run(scn, coupling=coupling)
    ref = manipulator_loop(scn, coupling)
    assert res.signals.shape[0] == ref["time"].shape[0] == scn.n_steps + 1
    assert np.array_equal(res["time"], ref["time"])
    for field, key in (("plant.x", "x"), ("plant.y", "y"), ("trajectory.x_d", "x_d"),
                       ("trajectory.y_d", "y_d")):
        np.testing.assert_allclose(res[field], ref[key], rtol=0, atol=1e-9)
    for i in range(2):
        np.testing.assert_allclose(res[f"plant.q_true[{i + 1}]"], ref["q_true"][:, i], rtol=0, atol=1e-9)
        np.testing.assert_allclose(res[f"trajectory.q_d[{i + 1}]"], ref["q_d"][:, i], rtol=0, atol=1e-9)
        np.testing.assert_allclose(res[f"joint{i + 1}.u"], ref["u"][:, i], rtol=0, atol=1e-9)
    assert np.max(np.abs(ref["u"])) > 1.0  # the comparison covers a moving, driven arm


def test_couplings_differ(short_runs, fmu_dir):
    scn = _short(cosim.load_scenario(SCENARIOS / "e1_pid.toml", fmu_dir=fmu_dir), 0.5)
    a, b = cosim.run(scn, coupling="gauss-seidel"), cosim.run(scn, coupling="jacobi")
    assert np.max(np.abs(a["plant.x"] - b["plant.x"])) > 1e-7


@pytest.mark.parametrize("key", [f"manipulator/{n}" for n in NAMES])
def test_short_runs_reach_the_path(key, short_runs):
    res = short_runs[key]
    assert res.completed
    t = res["time"]
    assert res["plant.x"][0] == pytest.approx(0.0) and res["plant.y"][0] == pytest.approx(-0.43)
    err = np.hypot(res["plant.x"] - res["trajectory.x_d"], res["plant.y"] - res["trajectory.y_d"])
    assert err[0] > 0.2                              # starts 0.25 m from the first corner
    assert np.max(err[t > 1.5]) < 0.03               # on the path within 3 cm after the approach
    for j in (1, 2):
        assert np.max(np.abs(res[f"joint{j}.u"])) <= 12.0
    assert res.metrics["u2_saturated_fraction"] is not None
    assert res.metrics["cpe_rms_mm_from_1.5s"] < 30.0
    assert res.metrics["cpe_rms_mm"] is None         # window 6-18 s not reached


def test_adrc_disturbance_estimate_tracks_gravity(short_runs):
    """In the slow middle of the bottom side the joint-1 estimate carries the gravity load."""
    res = short_runs["manipulator/e1_adrc"]
    f = res["joint1.f_hat"]
    assert np.all(np.isfinite(f)) and np.max(np.abs(f)) > 1.0


def test_joint_controllers_accept_other_communication_steps(fmu_dir):
    """The controllers keep their own 1.1 ms clock: a 10 ms host step runs 9-10 samples.

    fmpy.simulate_fmu runs in a subprocess, which must end normally (exit code 0) after fmpy
    unloaded the library (the export layer survives dlclose and a normal interpreter exit)."""
    import json
    import subprocess
    import sys

    code = ("import fmpy, json, sys, numpy as np\n"
            "r = fmpy.simulate_fmu(sys.argv[1], stop_time=0.5, output_interval=0.01, start_values={'q_d': 0.01})\n"
            "print(json.dumps([len(r), float(r['time'][-1]), bool(np.all(np.isfinite(r['u']))),"
            " float(np.max(np.abs(r['u'])))]), flush=True)\n")
    for name in ("JointADRC", "JointPID"):
        p = subprocess.run([sys.executable, "-c", code, str(fmu_dir / f"{name}.fmu")],
                           capture_output=True, text=True, timeout=120)
        assert p.returncode == 0, p.stderr[-1500:]
        n, t_end, finite, umax = json.loads(p.stdout.strip().splitlines()[-1])
        assert n == 51 and t_end == pytest.approx(0.5)
        assert finite and umax > 0.0


def test_bad_parameter_is_a_run_fault(fmu_dir, write_scenario):
    text = (SCENARIOS / "e1_adrc.toml").read_text().replace("method = 2", "method = 7", 1)
    scn = _short(cosim.load_scenario(write_scenario(text), fmu_dir=fmu_dir), 0.011)
    with pytest.raises(RunFault, match="method"):
        cosim.run(scn)


def test_zoh_observer_variant_runs(fmu_dir, write_scenario):
    text = (SCENARIOS / "e1_adrc.toml").read_text().replace("method = 2", "method = 0")
    scn = _short(cosim.load_scenario(write_scenario(text), fmu_dir=fmu_dir), 0.5)
    res = cosim.run(scn)
    assert res.completed and np.all(np.isfinite(res["joint2.u"]))


CLAIM_IDS = ["manipulator.E1.cpe_rms_mm.pid", "manipulator.E1.cpe_rms_mm.adrc",
             "manipulator.E2.cpe_rms_mm.pid", "manipulator.E2.cpe_rms_mm.adrc",
             "manipulator.E2.pid_u2_saturated_fraction", "manipulator.E2.adrc_phase_error_rad"]


def test_claims_cover_every_manipulator_row():
    from types import SimpleNamespace

    from cosim.report import SCENARIO_ROOT, claims_for

    claims = claims_for("manipulator")
    assert [c.id for c in claims] == CLAIM_IDS
    assert [c.paper for c in claims] == [4.86, 3.55, 47.12, 9.06, None, [-0.2, 0.11]]
    for c in claims:
        assert (SCENARIO_ROOT / c.scenario).is_file()

    def evaluate(ms):
        got, out = {}, {}
        for c in claims:
            v = c.measure(ms)
            out[c.id] = c.holds(v, SimpleNamespace(claims=got, metrics=ms))
            got[c.id] = v
        return out

    def ms(e1p, e1a, e2p, e2a):
        base = {"u2_saturated_fraction": 0.5, "e_phi_range_rad": [-0.1, 0.1]}
        return {k: {**base, "cpe_rms_mm": v} for k, v in (
            ("manipulator/e1_pid", e1p), ("manipulator/e1_adrc", e1a),
            ("manipulator/e2_pid", e2p), ("manipulator/e2_adrc", e2a))}

    assert all(evaluate(ms(4.86, 3.55, 47.12, 9.06)).values())        # the paper's numbers hold
    bad = evaluate(ms(12.0, 13.0, 20.0, 11.0))
    assert [bad[i] for i in CLAIM_IDS[:4]] == [False, False, False, False]


def test_report_section_draws_the_papers_figures(short_runs, tmp_path):
    from cosim.claims_manipulator import report_section

    metrics = {k: r.metrics for k, r in short_runs.items()}
    lines = report_section(tmp_path, short_runs, metrics)
    for exp in ("e1", "e2"):
        for kind in ("xy", "cpe_mm", "e_rho", "e_phi", "voltages"):
            name = f"manipulator_{exp}_{kind}.png"
            assert (tmp_path / name).stat().st_size > 1000
            assert f"![{name}]({name})" in lines
    text = "\n".join(lines)
    assert "Plant parameters" in text and "b_hat = 2" in text
