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


def _paper_like_metrics(**over):
    """Metrics of every run of both readings as the paper reports them (its numbers, or values
    its words imply), with ``over = {scenario_stem: {metric: value}}`` replacing some."""
    run = {"cpe_max_mm": 9.0, "e_rho_range_m": [-0.008, 0.009], "control_energy_v2s": 200.0,
           "reference_gap_max_mm": 0.1, "reference_gap_max_mm_first_section": 250.0,
           "e_phi_range_rad": [-0.1, 0.1], "e_phi_end_rad": [0.0, 0.0], "u2_saturated_fraction": 0.1,
           "e_phi_negative_fraction": 0.2, "polar_peaks_correlation": 0.8, "u_rate_rms_v_per_s": 100.0,
           "u1_rms_v": 5.0, "joint_error_crossings": 10, "eso_error_ratio": 0.2}
    ms = {}
    for suffix in ("tuned", "motor"):
        m = {k: dict(run) for k in ("e1_pid", "e1_adrc", "e2_pid", "e2_adrc")}
        m["e1_pid"].update(cpe_rms_mm=4.86, cpe_max_mm=9.5, e_rho_range_m=[-0.009, 0.009])
        m["e1_adrc"].update(cpe_rms_mm=3.55, cpe_max_mm=8.0, e_phi_negative_fraction=0.4, u_rate_rms_v_per_s=200.0,
                            e_rho_range_m=[-0.006, 0.006])
        m["e2_pid"].update(cpe_rms_mm=47.12, cpe_max_mm=81.0, e_rho_range_m=[-0.12, 0.05],
                           e_phi_end_rad=[0.3, 0.5], u2_saturated_fraction=0.8)
        m["e2_adrc"].update(cpe_rms_mm=9.06, cpe_max_mm=16.0, e_phi_range_rad=[-0.2, 0.11], e_rho_range_m=[-0.007, 0.007])
        ms.update({f"manipulator/{k}_{suffix}": v for k, v in m.items()})
        ms[f"manipulator/step_pid_{suffix}"] = {"overshoot": 0.08}
    for k, v in over.items():
        ms[f"manipulator/{k}"].update(v)
    return ms


def test_claims_cover_both_readings_on_the_motor_angle():
    from cosim.reproduction.report import SCENARIO_ROOT, claim_rows, claims_for, measured_for

    claims = claims_for("manipulator")
    ids = [c.id for c in claims]
    primary = [i for i in ids if not i.startswith("manipulator.literal.")]
    assert len(ids) == len(set(ids)) and len(primary) == len(ids) - len(primary) + 1  # + the Fig. 4 row
    assert {i.replace("manipulator.literal.", "manipulator.") for i in ids} == set(primary)
    for c in [*claims, *measured_for("manipulator")]:
        assert (SCENARIO_ROOT / c.scenario).is_file()
    for c in claims:
        assert c.statement and c.source and c.paper is not None and c.rule and c.kind
        stem = c.scenario.split("/")[1]
        assert stem.endswith(("_tuned.toml", "_motor.toml")), c.id      # the paper's controlled angle
        assert stem.endswith("_tuned.toml") or c.id.startswith("manipulator.literal."), c.id
    rows = claim_rows(claims, _paper_like_metrics())
    for r in rows:                                     # the paper's own numbers hold every rule
        assert r["status"] in ("reproduced", "implied"), (r["id"], r["measured"], r["rule"])


@pytest.mark.parametrize("claim, stem, metric, value", [
    ("manipulator.E1.cpe_max_mm.adrc", "e1_adrc_tuned", "cpe_max_mm", 23.1),
    ("manipulator.E1.cpe_rms_mm.adrc", "e1_adrc_tuned", "cpe_rms_mm", 7.2),
    ("manipulator.E1.cpe_rms_mm.pid", "e1_pid_tuned", "cpe_rms_mm", 0.37),     # our run
    ("manipulator.E1.e_rho_max_m.pid", "e1_pid_tuned", "e_rho_range_m", [-0.015, 0.0]),
    ("manipulator.literal.E1.energy_ratio_adrc_pid", "e1_adrc_motor", "control_energy_v2s", 400.0),
    ("manipulator.E2.cpe_rms_mm.pid", "e2_pid_tuned", "cpe_rms_mm", 0.96),    # our run
    ("manipulator.E2.cpe_rms_mm.pid", "e2_pid_tuned", "cpe_rms_mm", 28.0),    # below 47.12 x 0.6
    ("manipulator.E2.cpe_rms_mm.pid", "e2_pid_tuned", "cpe_rms_mm", 66.1),    # above 47.12 x 1.4
    ("manipulator.E2.cpe_max_mm.pid", "e2_pid_tuned", "cpe_max_mm", 22.0),
    ("manipulator.E2.cpe_max_ratio.adrc", "e2_adrc_tuned", "cpe_max_mm", 8.8),  # 1.1 x E1: no increase
    ("manipulator.E2.pid_third_cycle", "e2_pid_tuned", "e_phi_end_rad", [-0.01, 0.0]),
    ("manipulator.E2.pid_u2_saturated_fraction", "e2_pid_tuned", "u2_saturated_fraction", 0.01),
    ("manipulator.literal.E2.adrc_phase_error_rad", "e2_adrc_motor", "e_phi_range_rad", [-0.11, 0.35]),
    ("manipulator.E1.adrc_rugged", "e1_adrc_tuned", "u_rate_rms_v_per_s", 1.4),
    ("manipulator.literal.E2.no_link_oscillation", "e2_adrc_motor", "joint_error_crossings", 126),
])
def test_a_row_differs_when_its_rule_fails(claim, stem, metric, value):
    from cosim.reproduction.report import claim_rows, claims_for

    rows = {r["id"]: r for r in claim_rows(claims_for("manipulator"),
                                           _paper_like_metrics(**{stem: {metric: value}}))}
    assert rows[claim]["status"] == "differs"
    assert "Differs:" in rows[claim]["note"]


def test_the_primary_readings_selection_rows_are_implied():
    from cosim.reproduction.report import claims_for

    implied = {c.id for c in claims_for("manipulator") if c.implied_by}
    assert {"manipulator.E1.energy_ratio_adrc_pid", "manipulator.E1.cpe_ratio_adrc_pid",
            "manipulator.pid_overshoot", "manipulator.fig4.reference_gap_mm"} <= implied
    assert not any(i.startswith("manipulator.literal.") for i in implied)


def test_motor_angle_scenarios_scale_by_the_gear_ratio(fmu_dir):
    """The _motor scenarios feed q/eta (references, IK rates, encoder angles) to the joints."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu_dir / "ManipulatorPlant.fmu"), validate=False)
    eta = {v.name: float(v.start) for v in md.modelVariables if v.name.startswith("eta[")}
    for name in NAMES:
        joint = cosim.load_scenario(SCENARIOS / f"{name}.toml", fmu_dir=fmu_dir)
        motor = cosim.load_scenario(SCENARIOS / f"{name}_motor.toml", fmu_dir=fmu_dir)
        into = {f"{c.dst}.{c.dst_var}": c.scale for c in motor.connections if c.dst.startswith("joint")}
        assert {f"{c.dst}.{c.dst_var}" for c in joint.connections} == set(into) | {"plant.u[1]", "plant.u[2]"}
        for var, scale in into.items():
            j = var[len("joint")]
            assert scale == pytest.approx(1.0 / eta[f"eta[{j}]"], rel=1e-12), var
        assert all(c.scale == 1.0 for c in joint.connections)


def test_motor_angle_run_differs_from_the_joint_angle_run(fmu_dir):
    a = cosim.run(_short(cosim.load_scenario(SCENARIOS / "e1_pid.toml", fmu_dir=fmu_dir), 0.3))
    b = cosim.run(_short(cosim.load_scenario(SCENARIOS / "e1_pid_motor.toml", fmu_dir=fmu_dir), 0.3))
    assert np.max(np.abs(a["joint1.u"] - b["joint1.u"])) > 1.0   # 36x the error: a stiffer loop


def test_report_section_draws_the_papers_figures(short_runs, tmp_path):
    from cosim.reproduction.papers.manipulator import report_section

    runs = {**short_runs, **{f"{k}_tuned": r for k, r in short_runs.items()}}  # the figures draw the primary reading
    metrics = {k: r.metrics for k, r in runs.items()}
    lines = report_section(tmp_path, runs, metrics)
    for exp in ("e1", "e2"):
        for kind in ("xy", "cpe_mm", "e_rho", "e_phi", "voltages"):
            name = f"manipulator_{exp}_{kind}.png"
            assert (tmp_path / name).stat().st_size > 1000
            assert f"![{name}]({name})" in lines
    assert (tmp_path / "manipulator_fig4_reference.png").stat().st_size > 1000
    text = "\n".join(lines)
    assert "Plant parameters" in text and "b_hat = 2" in text
    assert "manipulator_cause_study.md" in text
