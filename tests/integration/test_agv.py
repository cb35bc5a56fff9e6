"""Paper A (AGV): orchestrated runs of the AGV scenarios (short versions), orchestrated ==
monolithic loop, bad parameters refused, the AGV FMUs, slaves in process, metric kinds, claims."""
from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.errors import RunFault

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from reference_loops_agv import cascade_loop, steering_loops  # noqa: E402

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios" / "agv"
AGV_FMUS = ("AgvGuidance", "AgvPaperPlant", "AgvPlant", "AgvSpeedController", "AgvSteeringADRC", "AgvSteeringTestPlant")


def _short(scn, stop):
    n = round((stop - scn.start) / scn.base_step)
    return dataclasses.replace(scn, stop=stop, n_steps=n)


# --------------------------------------------------------------------------- FMUs

def test_agv_fmus_are_built_and_validation_clean(fmu_dir):
    from fmpy.validation import validate_fmu

    for name in AGV_FMUS:
        path = fmu_dir / f"{name}.fmu"
        assert path.is_file(), name
        assert list(validate_fmu(str(path))) == [], name


# --------------------------------------------------------------------------- equivalence

@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("name", ["tracking", "tracking_vehicle"])
def test_cascade_orchestrated_equals_monolithic(name, coupling, fmu_dir):
    scn = _short(cosim.load_scenario(SCENARIOS / f"{name}.toml", fmu_dir=fmu_dir), 4.0)
    res = cosim.run(scn, coupling=coupling)
    ref = cascade_loop(scn, coupling)
    assert np.array_equal(res["time"], ref["time"])
    for field, key in (("plant.X", "X"), ("plant.Y", "Y"), ("plant.theta", "theta"),
                       ("speed.u_V", "u_V"), ("steer.u", "u"), ("guidance.e_pos", "e_pos")):
        np.testing.assert_allclose(res[field], ref[key], rtol=0, atol=1e-9, err_msg=field)
    assert np.max(np.abs(ref["u"])) > 0.1 and np.max(np.abs(ref["X"] - ref["X"][0])) > 0.05


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("name", ["eso_test", "eso_table2", "step"])
def test_eso_test_orchestrated_equals_monolithic(name, coupling, fmu_dir):
    scn = _short(cosim.load_scenario(SCENARIOS / f"{name}.toml", fmu_dir=fmu_dir), 1.0)
    res = cosim.run(scn, coupling=coupling)
    ref = steering_loops(scn, coupling)
    assert {"vpp", "fix", "vg"} <= set(ref)          # (eso_table2, step: more VGESO and seed loops)
    recorded = set(res.signals.dtype.names)
    for tag, r in ref.items():                         # every signal of every loop that is recorded
        np.testing.assert_allclose(res[f"plant_{tag}.theta"], r["theta"], rtol=0, atol=1e-9)
        if f"ctrl_{tag}.u" in recorded:
            np.testing.assert_allclose(res[f"ctrl_{tag}.u"], r["u"], rtol=0, atol=1e-9)
        for i in range(3):
            if f"ctrl_{tag}.x_hat[{i + 1}]" in recorded:
                np.testing.assert_allclose(res[f"ctrl_{tag}.x_hat[{i + 1}]"], r["x_hat"][:, i], rtol=0, atol=1e-9)


def test_couplings_differ_for_the_cascade(fmu_dir):
    scn = _short(cosim.load_scenario(SCENARIOS / "tracking_vehicle.toml", fmu_dir=fmu_dir), 2.0)
    a = cosim.run(scn, coupling="gauss-seidel")
    b = cosim.run(scn, coupling="jacobi")
    assert np.max(np.abs(a["plant.theta"] - b["plant.theta"])) > 1e-6


# --------------------------------------------------------------------------- scenario runs

def test_eso_test_scenario(fmu_dir):
    res = cosim.run(SCENARIOS / "eso_test.toml", fmu_dir=fmu_dir)
    m = res.metrics
    np.testing.assert_allclose(m["lq_gain"], [1.6188, 0.7541], atol=5e-4)
    for key in ("rms_vppeso", "rms_fixed", "rms_vgeso"):
        assert len(m[key]) == 3 and all(v > 0 for v in m[key])
    # the VGESO's gain is still low when the disturbance arrives: worse in every state
    assert all(a < b for a, b in zip(m["rms_vppeso"], m["rms_vgeso"]))
    # the VPPESO poles never exceed p0 and stay above p_min
    for i, (p0, pmin) in enumerate(zip((0.52, 0.53, 0.51), (0.40,) * 3), 1):
        p = res[f"ctrl_vpp.poles[{i}]"][1:]
        assert np.all(p <= p0 + 1e-12) and np.all(p >= pmin)
    assert 0.0 < m["pole_variation"] < 0.1
    # the estimated disturbance reaches the applied unit step
    assert abs(res["ctrl_vpp.x_hat[3]"][-1] - 1.0) < 1e-3


def test_step_scenarios(fmu_dir):
    res = cosim.run(SCENARIOS / "step.toml", fmu_dir=fmu_dir)
    for obs in ("vppeso", "fixed", "vgeso"):
        assert res.metrics[f"settling_{obs}"] is not None and res.metrics[f"settling_{obs}"] < 3.0
    assert abs(res["plant_vpp.theta"][-1] - 1.0) < 1e-3
    res = cosim.run(SCENARIOS / "step_pi_disturbance.toml", fmu_dir=fmu_dir)
    # the disturbance at 5 s is rejected: back at the reference by the end, with and without PI
    assert abs(res["plant_pi.theta"][-1] - 1.0) < 2e-3
    assert abs(res["plant_nopi.theta"][-1] - 1.0) < 2e-3
    i5 = int(np.searchsorted(res["time"], 5.0))
    assert np.all(res["plant_pi.f_total"][i5 + 1:] == 1.0) and np.all(res["plant_pi.f_total"][:i5] == 0.0)


def test_speed_steps_scenario(fmu_dir):
    res = cosim.run(SCENARIOS / "speed_steps.toml", fmu_dir=fmu_dir)
    m = res.metrics
    finals = [m[f"final_speed_k{k}"] for k in (40, 80, 160, 320)]
    assert all(a < b for a, b in zip(finals, finals[1:])) and finals[-1] < 0.05
    assert m["peak_u_k160"] == pytest.approx(160 * 0.05) and m["peak_u_k320"] == pytest.approx(12.0)


def test_tracking_short_run(fmu_dir, tmp_path):
    scn = _short(cosim.load_scenario(SCENARIOS / "tracking_vehicle.toml", fmu_dir=fmu_dir), 15.0)
    res = cosim.run(scn, out_dir=tmp_path, figures=False)
    assert res.completed
    # from 0.71 m off, the matched-b0 cascade closes the gap within 15 s
    assert res["guidance.e_pos"][-1] < 0.15
    assert (tmp_path / "signals.csv").is_file() and (tmp_path / "run.json").is_file()


# --------------------------------------------------------------------------- bad parameters

@pytest.mark.parametrize("component, fmu, params, inputs, needle", [
    ("steer", "AgvSteeringADRC", {"observer": 1, "fixed_poles": [1.2, 0.5, 0.5]}, {}, "fixed_poles"),
    ("steer", "AgvSteeringADRC", {"observer": 0, "p_min": 1.5}, {}, "p_min"),
    ("steer", "AgvSteeringADRC", {"observer": 2, "rate": -1.0}, {}, "rate"),
    ("steer", "AgvSteeringADRC", {"observer": 7}, {}, "observer"),
    ("steer", "AgvSteeringADRC", {"Ts": 0.0}, {}, "Ts"),
    ("speed", "AgvSpeedController", {"k": -160.0}, {}, "k must be"),
    ("guidance", "AgvGuidance", {"period": 0.0}, {}, "period"),
    ("plant", "AgvPlant", {"J": -0.005}, {}, "AgvParameters.J"),
    ("plant", "AgvPlant", {"dt_internal": 0.0}, {}, "dt_internal"),
    ("plant", "AgvSteeringTestPlant", {"b": 0.0}, {}, "SteeringTestParameters.b"),
    ("plant", "AgvPaperPlant", {"theta_noise_std": -1.0}, {}, "PaperAgvParameters.theta_noise_std"),
])
def test_bad_parameter_refused_at_first_step(component, fmu, params, inputs, needle, fmu_dir, write_scenario):
    def fmt(v):
        return "[" + ", ".join(str(x) for x in v) + "]" if isinstance(v, list) else repr(v).replace("'", '"')
    p = ", ".join(f"{k} = {fmt(v)}" for k, v in params.items())
    text = f"""
[experiment]
stop = 0.05
base_step = 0.01
[components.{component}]
fmu = "{fmu}"
parameters = {{ {p} }}
"""
    with pytest.raises(RunFault) as info:
        cosim.run(cosim.load_scenario(write_scenario(text), fmu_dir=fmu_dir))
    msg = str(info.value)
    assert component in msg and "bad parameter" in msg and needle in msg, msg
    assert info.value.result.steps_done == 0


# --------------------------------------------------------------------------- slaves in process

def _slave(cls):
    return cls(instance_name="s", resources=".")


def _vrs(slave):
    return {v.name: vr for vr, v in slave.vars.items()}


def _init(slave, reals=None, ints=None):
    ref = _vrs(slave)
    slave.setup_experiment(0.0, None, None)
    slave.enter_initialization_mode()
    for k, v in (reals or {}).items():
        slave.set_real([ref[k]], [v])
    for k, v in (ints or {}).items():
        slave.set_integer([ref[k]], [v])
    slave.exit_initialization_mode()
    return ref


def test_slaves_log_bad_parameters_and_refuse_the_first_step():
    from pythonfmu.enums import Fmi2Status

    from controllers_fmu.slaves.agv_steering_adrc_slave import AgvSteeringADRC
    from plants_fmu.slaves.agv_plant_slave import AgvPlant

    s = _slave(AgvSteeringADRC)
    _init(s, reals={"p0[2]": 1.0})  # a pole on the unit circle
    errors = [m.msg for m in s.log_queue if m.status == Fmi2Status.error]
    assert len(errors) == 1 and "bad parameter" in errors[0] and "p0" in errors[0]
    assert s.do_step(0.0, 0.01) is False
    assert s.do_step(0.01, 0.01) is False
    p = _slave(AgvPlant)
    _init(p, reals={"track": 0.0})
    assert p.do_step(0.0, 0.01) is False
    assert any("AgvParameters.track" in m.msg for m in p.log_queue if m.status == Fmi2Status.error)


def test_steering_slave_state_round_trip():
    from controllers_fmu.slaves.agv_steering_adrc_slave import AgvSteeringADRC

    s = _slave(AgvSteeringADRC)
    ref = _init(s, ints={"observer": 2})
    s.set_real([ref["theta_ref"]], [1.0])
    for k in range(20):
        assert s.do_step(k * 0.01, 0.01)
    state = s._fmu_state_from_bytes(s._fmu_state_to_bytes(s._get_fmu_state()))
    outs = []
    for k in range(20, 40):
        s.do_step(k * 0.01, 0.01)
        outs.append(s.get_real([ref["u"], ref["poles[1]"]]))
    s._set_fmu_state(state)
    again = []
    for k in range(20, 40):
        s.do_step(k * 0.01, 0.01)
        again.append(s.get_real([ref["u"], ref["poles[1]"]]))
    assert outs == again


def test_plant_slave_state_round_trip():
    from plants_fmu.slaves.agv_plant_slave import AgvPlant

    s = _slave(AgvPlant)
    ref = _init(s)
    s.set_real([ref["u_V"], ref["u_theta"]], [6.0, 1.0])
    for k in range(10):
        assert s.do_step(k * 0.01, 0.01)
    state = s._get_fmu_state()
    a = [s.do_step(k * 0.01, 0.01) and s.get_real([ref["X"], ref["theta"]]) for k in range(10, 20)]
    s._set_fmu_state(state)
    b = [s.do_step(k * 0.01, 0.01) and s.get_real([ref["X"], ref["theta"]]) for k in range(10, 20)]
    assert a == b


# --------------------------------------------------------------------------- metric kinds

def _data(t, **cols):
    names = ["time"] + list(cols)
    arr = np.zeros(len(t), dtype=[(n, float) for n in names])
    arr["time"] = t
    for k, v in cols.items():
        arr[k] = v
    return arr


def test_metric_kinds():
    from cosim.outputs.metrics import compute

    t = np.arange(0, 1.001, 0.01)
    e = np.exp(-t / 0.05)
    d = _data(t, est=1.0 - e, true=np.ones_like(t), p=0.5 - 0.002 * e)
    rms = compute({"kind": "error_rms", "signals": ["est"], "reference": ["true"], "window": [0, 1]}, d)
    assert rms == pytest.approx(math.sqrt(np.mean(e ** 2)))
    conv = compute({"kind": "error_convergence_time", "signals": ["est"], "reference": ["true"],
                    "since": 0.0, "window": [0, 1]}, d)
    assert conv == pytest.approx(0.15)  # first sample with exp(-t/0.05) <= 0.05 is t = 0.15
    conv10 = compute({"kind": "error_convergence_time", "signals": ["est"], "reference": ["true"],
                      "since": 0.0, "fraction": 0.1, "window": [0, 1]}, d)
    assert conv10 == pytest.approx(0.12)
    assert compute({"kind": "peak_to_peak", "signals": ["p"], "window": [0, 1]}, d) == pytest.approx(0.002, rel=1e-3)
    assert compute({"kind": "error_convergence_time", "signals": ["true"], "reference": ["true"],
                    "since": 0.0, "window": [0, 1]}, d) == 0.0


def test_metric_kind_keys_are_checked(fmu_dir, write_scenario):
    from cosim.errors import ScenarioError

    base = (SCENARIOS / "eso_test.toml").read_text()
    bad = base.replace('fraction = 0.05\nwindow = [0.0, 2.0]\n\n[[metrics]]\nname = "converge_fixed"',
                       'fraction = 1.5\nwindow = [0.0, 2.0]\n\n[[metrics]]\nname = "converge_fixed"')
    with pytest.raises(ScenarioError, match="fraction"):
        cosim.load_scenario(write_scenario(bad), fmu_dir=fmu_dir)
    bad = base.replace('reference = ["plant_vpp.theta", "plant_vpp.omega", "plant_vpp.f_total"]\nwindow',
                       'reference = ["plant_vpp.theta"]\nwindow', 1)
    with pytest.raises(ScenarioError, match="reference"):
        cosim.load_scenario(write_scenario(bad), fmu_dir=fmu_dir)


# --------------------------------------------------------------------------- claims

def test_claims_are_written_in_the_contract():
    from cosim.reproduction.papers.agv import CLAIMS, MEASURED, TOLERANCE

    ids = [c.id for c in CLAIMS]
    assert ids == ["agv.lq_gain", "agv.speed.k160_unsaturated", "agv.speed.faster_with_k",
                   "agv.speed.larger_u_with_k", "agv.eso.converge_s.vppeso", "agv.eso.faster_than_fixed",
                   "agv.eso.less_saturation", "agv.pole_variation", "agv.gain_variation", "agv.eso.transient_vs_vgeso", "agv.eso.rms.vppeso",
                   "agv.eso.rms.vgeso", "agv.eso.rms.ranking", "agv.eso.rms.vs_fixed", "agv.step.settling_gain_s",
                   "agv.fig10.pi_rejects_step", "agv.tracking.converges"]
    assert TOLERANCE == 0.25
    paper = {c.id: c.paper for c in CLAIMS}
    assert paper["agv.lq_gain"] == [1.6188, 0.7541]
    assert paper["agv.eso.rms.vppeso"] == [0.0007, 0.0386, 0.8885]
    assert paper["agv.eso.rms.vgeso"] == [0.0016, 0.0655, 1.0617]
    assert paper["agv.eso.converge_s.vppeso"] == 0.1 and paper["agv.pole_variation"] == 0.002
    assert paper["agv.step.settling_gain_s"] == 0.8
    # the VGESO rows test our constants of an observer the paper does not define
    assert {c.id for c in CLAIMS if c.not_comparable} == {
        "agv.speed.k160_unsaturated", "agv.eso.transient_vs_vgeso", "agv.eso.rms.vgeso", "agv.eso.rms.ranking",
        "agv.step.settling_gain_s"}
    assert {c.id for c in CLAIMS if c.calibrated} == {"agv.lq_gain", "agv.pole_variation", "agv.eso.rms.vppeso"}
    assert {c.id for c in CLAIMS if c.implied_by} == {"agv.gain_variation", "agv.speed.larger_u_with_k"}
    for c in CLAIMS:
        assert c.paper is not None and c.statement and c.source and c.rule and c.method and c.kind, c.id
        assert (SCENARIOS.parent / c.scenario).is_file()
    assert "agv.eso.rms.vppeso.seed_spread" in {m.id for m in MEASURED}
    for m in MEASURED:
        assert (SCENARIOS.parent / m.scenario).is_file() and m.what and m.unit


def test_claim_rules():
    from types import SimpleNamespace

    from cosim.reproduction.papers.agv import CLAIMS

    by = {c.id: c for c in CLAIMS}
    ctx = SimpleNamespace(claims={}, metrics={"agv/eso_table2": {"rms_vgeso": [0.002, 0.07, 1.0],
                                                                 "rms_fixed": [0.002, 0.07, 1.0]},
                                              "agv/eso_test": {"peak_u_fixed": 0.02},
                                              "agv/step_pi_disturbance": {"recovery_pi": 1.0}})
    assert by["agv.lq_gain"].holds([1.6190, 0.7544], ctx)
    assert not by["agv.lq_gain"].holds([2.1, 0.7541], ctx)                   # 30 % off
    assert by["agv.eso.rms.ranking"].holds([0.001, 0.05, 0.9], ctx)
    assert not by["agv.eso.rms.ranking"].holds([0.001, 0.08, 0.9], ctx)
    assert by["agv.eso.rms.vs_fixed"].holds([0.001, 0.05, 0.9], ctx)
    assert by["agv.eso.rms.vppeso"].holds([0.00085, 0.037, 0.95], ctx)
    assert not by["agv.eso.rms.vppeso"].holds([0.0009, 0.037, 0.95], ctx)
    assert by["agv.eso.converge_s.vppeso"].holds(0.125, ctx) and not by["agv.eso.converge_s.vppeso"].holds(0.13, ctx)
    assert by["agv.eso.faster_than_fixed"].holds(0.01, ctx) and not by["agv.eso.faster_than_fixed"].holds(0.0, ctx)
    assert by["agv.eso.less_saturation"].holds(0.01, ctx) and not by["agv.eso.less_saturation"].holds(0.03, ctx)
    assert by["agv.gain_variation"].holds(0.5, ctx) and not by["agv.gain_variation"].holds(0.44, ctx)
    assert by["agv.tracking.converges"].holds(0.009, ctx) and not by["agv.tracking.converges"].holds(0.027, ctx)
    assert by["agv.fig10.pi_rejects_step"].holds(1.01, ctx) and not by["agv.fig10.pi_rejects_step"].holds(1.06, ctx)
    assert by["agv.speed.faster_with_k"].holds([0.3, 0.2, 0.1, 0.05], ctx)
    assert not by["agv.speed.faster_with_k"].holds([0.3, 0.3, 0.1, 0.05], ctx)
    variants = {"settling_vppeso": 1.7, "settling_vgeso": 2.5, "settling_vgeso_rate2": 1.0,
                "settling_vgeso_rate20": 1.7, "settling_vgeso_noramp": 1.7}
    assert by["agv.step.settling_gain_s"].measure({"agv/step": variants}) == pytest.approx([-0.7, 0.8])
    m = {"agv/eso_test": {"converge_fixed": 0.16, "converge_vppeso": 0.12}}
    assert by["agv.eso.faster_than_fixed"].measure(m) == pytest.approx(0.04)


def test_table2_conditions_scenario(fmu_dir):
    """Heading noise + white disturbance: x1 error is noise-sized, the step is still estimated."""
    res = cosim.run(SCENARIOS / "eso_table2.toml", fmu_dir=fmu_dir)
    m = res.metrics
    n = res["plant_vpp.theta_meas"] - res["plant_vpp.theta"]
    assert np.std(n) == pytest.approx(3.8e-4, rel=0.15)
    # the three loops see the same noise realisation (same seed)
    np.testing.assert_allclose(n, res["plant_fix.theta_meas"] - res["plant_fix.theta"], rtol=0, atol=1e-12)
    # the noise makes x1's error about 2x the noise std, far above the noise-free run's 2e-5
    assert 3e-4 < m["rms_vppeso"][0] < 2e-3 and 3e-4 < m["rms_fixed"][0] < 2e-3
    # the VPPESO schedule reacts to the noise: its poles move ~15x more than noise-free
    assert m["pole_variation"] > 0.01
    # the disturbance estimate tracks the step on average over the last second
    tail = res["time"] > 1.0
    assert abs(np.mean(res["ctrl_vpp.x_hat[3]"][tail] - res["plant_vpp.f_total"][tail])) < 0.2
