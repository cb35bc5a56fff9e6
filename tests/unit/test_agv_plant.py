"""AGV plant and the paper's steering test plant: parameters, closed forms, friction, seeds, numerics."""
import dataclasses
import json
import math
import re

import numpy as np
import pytest

from plants_fmu.models.agv import (
    STATE_NAMES,
    AgvDomainError,
    AgvParameters,
    AgvPlant,
    SteeringTestParameters,
    SteeringTestPlant,
    parameter_table,
)

DEFAULT = AgvParameters()
#: no friction, no load torque, no bearing drag: only motors, inertia and back-EMF
IDEAL = dataclasses.replace(DEFAULT, c_rr=0.0, load_torque=0.0, bearing_drag=0.0, payload_mass=0.0)


def _run(plant, T, u_V=0.0, u_theta=0.0, h=0.01, t0=0.0, **kw):
    for k in range(round(T / h)):
        plant.step(t0 + k * h, h, u_V, u_theta, **kw)


# --- parameters -----------------------------------------------------------------------------

def test_parameter_table_documents_every_field_and_keeps_table_1():
    rows = {r["name"]: r for r in parameter_table()}
    assert set(rows) == {f.name for f in dataclasses.fields(AgvParameters)}
    for r in rows.values():
        assert r["unit"] and r["source"] in ("paper", "chosen") and len(r["doc"]) > 20
    table1 = {"ke": 1.0, "kr": 0.1, "kR": 1.0, "r": 0.1, "J": 0.005, "m": 1.0, "M": 20.0}
    for k, v in table1.items():
        assert rows[k]["value"] == v and rows[k]["source"] == "paper"


def test_derived_gains():
    p = DEFAULT
    assert p.mass_eff == pytest.approx(23.0)
    assert p.Jz_eff == pytest.approx(1.017 + 2 * 0.04 + 2 * 0.5 * 0.04)
    assert p.force_per_volt == pytest.approx(1.0) and p.emf_damping == pytest.approx(10.0)
    assert p.b_speed == pytest.approx(2.0 / 23.0)
    assert p.b_theta == pytest.approx(0.4 / p.Jz_eff)
    # the paper's b0 = 100 is more than two orders of magnitude above the plant's gain
    assert 200 < 100.0 / p.b_theta < 400


@pytest.mark.parametrize("field, value", [
    ("J", -0.005), ("M", 0.0), ("track", 0.0), ("r", float("nan")), ("c_rr", -0.01),
    ("u_supply", 0.0), ("road_components", 0), ("disturbance_seed", -1), ("disturbance_seed", 1.5),
    ("v_s", True), ("b0_ref", 0.0), ("road_lambda_max", 0.1), ("load_freq_max", 0.01),
])
def test_bad_parameters_raise_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(DEFAULT, **{field: value})


def test_bad_constructor_arguments():
    with pytest.raises(ValueError, match="dt_internal"):
        AgvPlant(params=DEFAULT, dt_internal=0.0)
    with pytest.raises(ValueError, match="X0"):
        AgvPlant(params=DEFAULT, X0=float("inf"))
    with pytest.raises(ValueError, match="params"):
        AgvPlant(params=SteeringTestParameters())
    plant = AgvPlant(params=DEFAULT)
    with pytest.raises(ValueError, match="h"):
        plant.step(0.0, -0.01, 0.0, 0.0)
    with pytest.raises(ValueError, match="u_theta"):
        plant.step(0.0, 0.01, 0.0, float("nan"))
    assert plant.time == 0.0  # unchanged


# --- closed forms (ideal plant) --------------------------------------------------------------

def test_input_gains_at_rest_match_the_closed_forms():
    plant = AgvPlant(params=IDEAL)
    d = plant.derivative(0.0, np.zeros(7), u_V=3.0, u_theta=0.0)
    assert d[3] == pytest.approx(IDEAL.b_speed * 3.0) and d[4] == 0.0
    d = plant.derivative(0.0, np.zeros(7), u_V=0.0, u_theta=2.0)
    assert d[4] == pytest.approx(IDEAL.b_theta * 2.0) and d[3] == 0.0


def test_straight_run_is_first_order_with_the_back_emf_time_constant():
    """Ideal plant, constant u_V: V(t) = V_inf (1 - exp(-t/tau)), V_inf = r u/ke, tau = M_eff/(2 kr ke/(kR r^2))."""
    plant = AgvPlant(params=IDEAL, dt_internal=0.0025)
    u = 5.0
    v_inf = IDEAL.r * u / IDEAL.ke
    tau = IDEAL.mass_eff / (2.0 * IDEAL.emf_damping)
    T = 2.0
    _run(plant, T, u_V=u)
    X, Y, th, V, om = plant.state[:5]
    assert V == pytest.approx(v_inf * (1.0 - math.exp(-T / tau)), abs=1e-9)
    assert X == pytest.approx(v_inf * (T - tau * (1.0 - math.exp(-T / tau))), abs=1e-9)
    assert Y == 0.0 and th == 0.0 and om == 0.0


def test_turn_in_place_yaw_rate_approaches_b_over_d():
    plant = AgvPlant(params=IDEAL)
    u = 1.0
    _run(plant, 20.0, u_theta=u)
    d_theta = IDEAL.track ** 2 / 2 * IDEAL.emf_damping / IDEAL.Jz_eff
    om_inf = IDEAL.b_theta * u / d_theta
    assert plant.state[4] == pytest.approx(om_inf, rel=1e-6)
    assert abs(plant.state[3]) < 1e-12  # no forward motion
    assert plant.applied == (-1.0, 1.0)


def test_motor_voltages_are_clipped_to_the_supply():
    plant = AgvPlant(params=DEFAULT)
    assert plant.applied_voltages(20.0, 10.0) == (10.0, 24.0)
    assert plant.applied_voltages(-20.0, 10.0) == (-24.0, -10.0)
    plant.step(0.0, 0.01, 30.0, 0.0)
    assert plant.applied == (24.0, 24.0)


def test_kinematics_follow_the_heading():
    plant = AgvPlant(params=IDEAL, theta0=0.7, V0=0.5)
    _run(plant, 1.0)  # coasting against the back-EMF only
    X, Y = plant.state[:2]
    assert Y / X == pytest.approx(math.tan(0.7), rel=1e-12)


# --- friction and disturbances ---------------------------------------------------------------

def test_friction_stops_a_coasting_vehicle_without_reversing():
    p = dataclasses.replace(DEFAULT, payload_mass=0.0, load_torque=0.0, bearing_drag=0.0,
                            kr=1e-9)  # motors practically disconnected: friction only
    plant = AgvPlant(params=p, V0=0.2)
    Vs = []
    for k in range(300):
        plant.step(k * 0.01, 0.01, 0.0, 0.0)
        Vs.append(plant.state[3])
    Vs = np.array(Vs)
    assert Vs[-1] < 0.02 and Vs.min() > -1e-3
    # deceleration while rolling is the rolling resistance c_rr g (mean over the floor profile)
    decel = (0.2 - Vs[49]) / 0.5
    assert decel == pytest.approx(p.c_rr * p.g * (p.M + 2 * p.m) / p.mass_eff, rel=0.35)


def test_payload_step_raises_the_rolling_resistance():
    p = dataclasses.replace(DEFAULT, payload_time=5.0, payload_mass=10.0, road_amplitude=0.0,
                            load_amplitude=0.0)
    plant = AgvPlant(params=p, V0=0.3)
    before = plant.derivative(4.99, plant.state, u_V=3.0)
    after = plant.derivative(5.0, plant.state, u_V=3.0)
    extra = 2 * p.c_rr * 10.0 * p.g / 2 * math.tanh(0.3 / p.v_s) / p.mass_eff
    assert before[3] - after[3] == pytest.approx(extra, rel=1e-9)


def test_disturbance_is_seeded_and_deterministic():
    def run(seed):
        plant = AgvPlant(params=dataclasses.replace(DEFAULT, disturbance_seed=seed))
        _run(plant, 3.0, u_V=6.0, u_theta=0.3)
        return plant.state

    a, b, c = run(3), run(3), run(4)
    assert np.array_equal(a, b)
    assert np.max(np.abs(a - c)) > 1e-6


def test_floor_and_load_profiles_have_unit_rms():
    plant = AgvPlant(params=DEFAULT)
    s = np.linspace(0.0, 400.0, 40001)
    t = np.linspace(0.0, 2000.0, 40001)
    for wheel in (0, 1):
        rho = np.array([plant.road_factor(wheel, x) for x in s])
        sig = np.array([plant.load_factor(wheel, x) for x in t])
        assert np.sqrt(np.mean(rho ** 2)) == pytest.approx(1.0, abs=0.1)
        assert np.sqrt(np.mean(sig ** 2)) == pytest.approx(1.0, abs=0.15)
    # the two wheels see different floors: a yaw disturbance when driving straight
    assert plant.road_factor(0, 1.234) != plant.road_factor(1, 1.234)


@pytest.mark.parametrize("v", [0.5, -0.5, 0.003])
def test_the_load_torque_is_a_passive_drag_on_each_wheel(v):
    """The load part of each wheel's force never points along the wheel's motion (power <= 0).

    Measured through the force balance: forces with the default load torque minus forces
    with none, everything else equal. The grid includes the ~2 % of instants where
    1 + a sigma(t) < 0 (asserted), where an unclipped "drag" would push.
    """
    loaded = AgvPlant(params=DEFAULT)
    unloaded = AgvPlant(params=dataclasses.replace(DEFAULT, load_torque=0.0))
    state = np.array([0.0, 0.0, 0.0, v, 0.0, 1.0, 2.0])
    ts = np.linspace(0.0, 600.0, 12001)
    sig = np.array([[loaded.load_factor(w, t) for t in ts] for w in (0, 1)])
    assert np.mean(1.0 + DEFAULT.load_amplitude * sig < 0.0) > 0.005  # the case is exercised
    for t in ts:
        dG = np.subtract(loaded._forces(t, state, 3.0, 3.0), unloaded._forces(t, state, 3.0, 3.0))
        assert np.all(dG * v <= 0.0), (t, dG)
        for w in (0, 1):
            assert loaded.load_torque_on(w, t, v) * v >= 0.0


def test_straight_drive_on_the_uneven_floor_produces_a_steering_disturbance():
    plant = AgvPlant(params=DEFAULT)
    fs = []
    for k in range(500):
        plant.step(k * 0.01, 0.01, 6.0, 0.0)
        fs.append(plant.disturbances()["f_theta"])
    assert 1e-3 < np.max(np.abs(fs)) < 2.0
    assert abs(plant.state[2]) > 1e-4  # it drifts off its heading


def test_total_disturbance_outputs():
    plant = AgvPlant(params=DEFAULT)
    plant.step(0.0, 0.01, 4.0, 2.0)
    _, thdd = plant.accelerations()
    d = plant.disturbances()
    assert d["f_total"] == pytest.approx(thdd - 100.0 * 2.0)
    assert d["f_theta"] == pytest.approx(thdd - DEFAULT.b_theta * 2.0)


# --- numerics and state ----------------------------------------------------------------------

def test_rk4_substeps_converge():
    def run(dt):
        plant = AgvPlant(params=DEFAULT, dt_internal=dt)
        _run(plant, 2.0, u_V=8.0, u_theta=1.5)
        return plant.state

    a, b = run(0.0025), run(0.00125)
    assert np.max(np.abs(a - b)) < 1e-7


def test_state_round_trip_through_json():
    plant = AgvPlant(params=DEFAULT)
    _run(plant, 0.5, u_V=5.0, u_theta=0.5)
    snap = json.loads(json.dumps(plant.get_state()))
    _run(plant, 0.5, u_V=5.0, u_theta=0.5, t0=0.5)
    ref = plant.state
    plant.set_state(snap)
    assert plant.time == 0.5
    _run(plant, 0.5, u_V=5.0, u_theta=0.5, t0=0.5)
    assert np.array_equal(plant.state, ref)
    with pytest.raises(ValueError, match="format"):
        plant.set_state({**snap, "format": "x"})
    with pytest.raises(ValueError):
        plant.set_state({"format": snap["format"]})


def test_non_finite_state_raises_and_leaves_the_state():
    plant = AgvPlant(params=DEFAULT, dt_internal=10.0)
    before = plant.state
    with pytest.raises(AgvDomainError):
        plant.step(0.0, 10.0, 1.0, 1.0, F_ext=1e308)
    assert np.array_equal(plant.state, before) and plant.time == 0.0
    assert len(STATE_NAMES) == 7


# --- the paper's steering model -------------------------------------------------------------

def test_steering_test_plant_is_an_exact_double_integrator():
    p = SteeringTestParameters(b=100.0, f_step=1.0, t_step=0.05)
    plant = SteeringTestPlant(params=p)
    u = 0.01
    for k in range(10):
        plant.step(k * 0.01, 0.01, u)
    # acceleration b u = 1 on [0, 0.1], plus f = 1 on [0.05, 0.1]
    T, T2 = 0.1, 0.05
    assert plant.theta == pytest.approx(0.5 * 1.0 * T ** 2 + 0.5 * 1.0 * T2 ** 2, abs=1e-15)
    assert plant.omega == pytest.approx(1.0 * T + 1.0 * T2, abs=1e-14)
    assert plant.f == 1.0 and plant.f_total == 1.0


def test_steering_test_plant_total_disturbance_and_errors():
    plant = SteeringTestPlant(params=SteeringTestParameters(b=50.0, f_step=0.0))
    plant.step(0.0, 0.01, 2.0, f_ext=0.5)
    assert plant.f_total == pytest.approx(0.5 + (50.0 - 100.0) * 2.0)
    with pytest.raises(ValueError, match="SteeringTestParameters.b"):
        SteeringTestParameters(b=0.0)
    with pytest.raises(ValueError, match="dt_internal"):
        SteeringTestPlant(params=SteeringTestParameters(), dt_internal=-1.0)
    snap = plant.get_state()
    plant.step(0.01, 0.01, 1.0)
    th = plant.theta
    plant.set_state(snap)
    plant.step(0.01, 0.01, 1.0)
    assert plant.theta == th
    assert {r["name"] for r in parameter_table(SteeringTestParameters())} == {"b", "f_step", "t_step", "b0_ref"}


# --- B5: an internal step so small that one step would practically never end -------------

SUBSTEP_MESSAGE = ("dt_internal = {dt} s: expected at least step/1e6 = 1e-08 s for the communication step "
                   "0.01 s (at most 1e6 internal steps per communication step)")


def _plants(dt):
    return [AgvPlant(params=DEFAULT, dt_internal=dt),
            SteeringTestPlant(params=SteeringTestParameters(), dt_internal=dt)]


def _step(plant, t, h):
    if isinstance(plant, AgvPlant):
        plant.step(t, h, 1.0, 0.5)
    else:
        plant.step(t, h, 1.0)


@pytest.mark.parametrize("dt, shown", [(1e-300, "1e-300"), (5e-324, "5e-324"), (9.9e-9, "9.9e-09")])
def test_a_step_of_more_than_1e6_substeps_is_refused_before_any_work(dt, shown):
    import time

    from plants_fmu.models.parameters import SubstepLimitError

    for plant in _plants(dt):
        before = json.dumps(plant.get_state())
        t0 = time.perf_counter()
        with pytest.raises(SubstepLimitError) as info:
            _step(plant, 0.0, 0.01)
        assert time.perf_counter() - t0 < 0.5
        assert str(info.value) == SUBSTEP_MESSAGE.format(dt=shown)
        assert isinstance(info.value, ValueError) and not isinstance(info.value, AgvDomainError)
        assert json.dumps(plant.get_state()) == before  # the state is untouched
        _step(plant, 0.0, 0.0)  # an empty step needs no substep: fine


def test_the_substep_bound_is_the_rule_of_the_message():
    from plants_fmu.models.integrators import substep_count
    from plants_fmu.models.parameters import MAX_SUBSTEPS, SubstepLimitError, check_substeps

    assert MAX_SUBSTEPS == 10 ** 6
    for h in (0.01, 0.1, 1.0, 0.0011, 0.3, 1e-9, 1e300):
        least = h / MAX_SUBSTEPS
        check_substeps("dt_internal", least, h)  # at the limit: accepted
        assert substep_count(h, least) <= MAX_SUBSTEPS + 1  # +1 where h/least rounds up
        below = math.nextafter(least, 0.0)
        with pytest.raises(SubstepLimitError, match=rf"^dt_internal = {re.escape(repr(below))} s: expected "
                                                    rf"at least step/1e6 = "):
            check_substeps("dt_internal", below, h)
    check_substeps("dt_internal", 1e-300, 0.0)
    # the defaults are far from the limit
    for plant in _plants(0.0025):
        _step(plant, 0.0, 0.01)


@pytest.mark.parametrize("field", ["road_components", "load_components"])
def test_the_number_of_disturbance_sinusoids_is_bounded(field):
    from plants_fmu.models.agv import MAX_COMPONENTS

    dataclasses.replace(DEFAULT, **{field: MAX_COMPONENTS})
    with pytest.raises(ValueError, match=rf"^AgvParameters.{field} must be an integer <= 1000, got 2147483647$"):
        dataclasses.replace(DEFAULT, **{field: 2 ** 31 - 1})


@pytest.mark.parametrize("fmu, prefix", [("AgvSteeringTestPlant", "bad parameter: "), ("AgvPlant", "t = 0.0: ")])
def test_a_run_with_a_tiny_dt_internal_stops_at_once_with_one_line(fmu, prefix, fmu_dir, tmp_path):
    """Through cosim.cli.main: exit code 1, one line naming the parameter, no traceback.

    In a child process with a timeout: before the bound, the first doStep ran ~1e298 substeps.
    """
    import subprocess
    import sys

    scenario = tmp_path / "tiny_dt.toml"
    scenario.write_text(f"""
[experiment]
name = "tiny_dt"
stop = 0.05
base_step = 0.01
[components.plant]
fmu = "{fmu}"
parameters = {{ dt_internal = 1e-300 }}
""")
    code = "import sys\nfrom cosim.cli import main\nsys.exit(main(sys.argv[1:]))"
    proc = subprocess.run([sys.executable, "-c", code, "run", str(scenario), "--fmu-dir", str(fmu_dir),
                           "--out", str(tmp_path / "out"), "--no-figures"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("cosim: error: run stopped at t = 0 s (step 0): plant: "), lines[0]
    assert lines[0].endswith(prefix + SUBSTEP_MESSAGE.format(dt="1e-300")), lines[0]
    run = json.loads((tmp_path / "out" / "run.json").read_text())
    assert run["completed"] is False
