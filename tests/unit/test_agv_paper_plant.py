"""Paper A's own AGV model (AgvPaperPlant): exact inner loops, kinematics, seeded noise, state."""
import dataclasses
import math

import numpy as np
import pytest

from plants_fmu.models.agv_paper import PaperAgvModel, PaperAgvParameters, parameter_table

DEFAULT = PaperAgvParameters()


def _steps(model, n, u_V=0.0, u_theta=0.0, h=0.01):
    for k in range(n):
        model.step(k * h, h, u_V, u_theta)


def test_parameters_are_documented_and_the_papers():
    rows = {r["name"]: r for r in parameter_table()}
    assert set(rows) == {f.name for f in dataclasses.fields(PaperAgvParameters)}
    assert rows["b0"]["value"] == 100.0 and rows["b0"]["source"] == "paper"
    assert rows["b_V"]["value"] == pytest.approx(1.0 / 20.0)
    assert all(r["unit"] and len(r["doc"]) > 20 for r in rows.values())


@pytest.mark.parametrize("u, f_step", [(0.01, 0.0), (-0.02, 1.0), (0.0, 1.0)])
def test_steering_is_the_exact_double_integrator(u, f_step):
    m = PaperAgvModel(params=dataclasses.replace(DEFAULT, f_step=f_step))
    _steps(m, 50, u_theta=u)
    a = 100.0 * u + f_step
    t = 0.5
    assert m.state[2] == pytest.approx(0.5 * a * t * t, rel=1e-12, abs=1e-15)
    assert m.state[3] == pytest.approx(a * t, rel=1e-12, abs=1e-15)
    assert m.f_total == pytest.approx(f_step)


def test_speed_is_an_integrator_and_the_kinematics_follow_the_heading():
    m = PaperAgvModel(params=DEFAULT, theta0=math.pi / 3, dt_internal=0.0025)
    _steps(m, 100, u_V=2.0)  # V = 0.05 * 2 * t
    X, Y, th, om, V = m.state
    assert V == pytest.approx(0.1, rel=1e-12)
    dist = 0.5 * 0.1 * 1.0  # integral of 0.1 t over 1 s
    assert X == pytest.approx(dist * math.cos(math.pi / 3), rel=1e-9)
    assert Y == pytest.approx(dist * math.sin(math.pi / 3), rel=1e-9)


def test_noises_are_seeded_white_and_of_the_given_std():
    p = dataclasses.replace(DEFAULT, theta_noise_std=4e-4, f_noise_std=0.6, noise_seed=3)
    a, b = PaperAgvModel(params=p), PaperAgvModel(params=p)
    c = PaperAgvModel(params=dataclasses.replace(p, noise_seed=4))
    na, nb, nc, fa = [], [], [], []
    for k in range(4000):
        for m, out in ((a, na), (b, nb), (c, nc)):
            m.step(k * 0.01, 0.01, 0.0, 0.0)
            out.append(m.theta_meas - m.state[2])
        fa.append(a.f)
    assert na == nb and na != nc
    assert np.std(na) == pytest.approx(4e-4, rel=0.05) and np.std(fa) == pytest.approx(0.6, rel=0.05)
    assert abs(np.corrcoef(na[:-1], na[1:])[0, 1]) < 0.05


def test_state_round_trip_includes_the_noise_generator():
    p = dataclasses.replace(DEFAULT, theta_noise_std=1e-3, f_noise_std=0.5)
    m = PaperAgvModel(params=p)
    _steps(m, 10, 1.0, 0.01)
    snap = m.get_state()
    a = [(m.step(0.1 + k * 0.01, 0.01, 1.0, 0.0), m.theta_meas)[1] for k in range(10)]
    m.set_state(snap)
    b = [(m.step(0.1 + k * 0.01, 0.01, 1.0, 0.0), m.theta_meas)[1] for k in range(10)]
    assert a == b


@pytest.mark.parametrize("field, value, needle", [
    ("theta_noise_std", -1.0, "theta_noise_std"), ("f_noise_std", float("nan"), "f_noise_std"),
    ("noise_seed", -1, "noise_seed"), ("b0", float("inf"), "b0")])
def test_bad_parameters_name_the_field(field, value, needle):
    with pytest.raises(ValueError, match=needle):
        PaperAgvParameters(**{field: value})
