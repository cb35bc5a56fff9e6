"""Rectangle LSPB path and closed-loop Jacobian IK of paper B (pure code)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from controllers_fmu.adrc.trajectory import (
    JacobianIK,
    RectangleLSPBPath,
    TrajectoryGenerator,
    forward_kinematics,
    jacobian,
)

H = 0.0011


def _sample(path, t):
    return np.array([path.evaluate(ti) for ti in t])


def test_paper_rectangle_and_corners():
    path = RectangleLSPBPath()
    # pytest >= 9.2 refuses nested data in approx: compare the corners as one array
    assert np.asarray(path.corners) == pytest.approx(
        np.array([(0.175, -0.25), (0.325, -0.25), (0.325, 0.25), (0.175, 0.25)]))
    assert path.blend_time == pytest.approx(0.25) and path.section_time == pytest.approx(1.5)
    for k, t in enumerate((0.0, 1.5, 3.0, 4.5, 6.0)):
        assert path.evaluate(t)[:2] == pytest.approx(path.corners[k % 4])


def test_lspb_profile_values():
    path = RectangleLSPBPath()
    t = np.arange(0.0, 6.0, 1e-4)
    s = _sample(path, t)
    speed = np.hypot(s[:, 2], s[:, 3])
    bottom, right = s[:, 4] == 1, s[:, 4] == 2
    assert np.max(speed[bottom]) == pytest.approx(0.15 / 1.25)   # V = d/(Tsec - Tb)
    assert np.max(speed[right]) == pytest.approx(0.5 / 1.25)
    acc = np.abs(np.diff(speed)) / 1e-4
    assert np.max(acc[right[1:]]) == pytest.approx(0.4 / 0.25, rel=1e-3)  # a = V/Tb
    # the velocity is the derivative of the position, the position continuous
    dx = np.gradient(s[:, 0], 1e-4)
    assert np.max(np.abs(dx - s[:, 2])) < 2e-3
    assert np.max(np.hypot(np.diff(s[:, 0]), np.diff(s[:, 1]))) < 0.4 * 1e-4 * 1.01
    # at rest at every corner
    for tc in (0.0, 1.5, 3.0, 4.5):
        assert path.evaluate(tc)[2:4] == pytest.approx((0.0, 0.0), abs=1e-12)


def test_points_stay_on_the_rectangle_and_sides_run_counter_clockwise():
    path = RectangleLSPBPath()
    t = np.arange(0.0, 18.0, 0.01)
    s = _sample(path, t)
    on_x = np.isclose(s[:, 0], 0.175) | np.isclose(s[:, 0], 0.325)
    on_y = np.isclose(s[:, 1], -0.25) | np.isclose(s[:, 1], 0.25)
    assert np.all(on_x | on_y)
    order = [int(s[np.searchsorted(t, tt), 4]) for tt in (0.7, 2.2, 3.7, 5.2)]
    assert order == [1, 2, 3, 4]
    phi = np.unwrap(np.arctan2(s[:, 1], s[:, 0] - 0.25))
    assert phi[-1] - phi[0] > 3 * 2 * math.pi - 0.5  # three turns, increasing


def test_rest_after_the_cycles_and_before_start():
    path = RectangleLSPBPath(n_cycles=1, t_start=2.0)
    assert path.evaluate(0.5) == pytest.approx((0.175, -0.25, 0.0, 0.0, 1))
    assert path.evaluate(8.0)[:4] == pytest.approx((0.175, -0.25, 0.0, 0.0))
    assert path.evaluate(30.0)[:4] == pytest.approx((0.175, -0.25, 0.0, 0.0))


def test_clockwise_from_another_corner():
    path = RectangleLSPBPath(start_corner=2, direction=-1)
    assert path.evaluate(0.0)[:2] == pytest.approx((0.325, 0.25))
    x, y, vx, vy, side = path.evaluate(0.75)
    assert side == 2 and vy < 0 and vx == pytest.approx(0.0)  # down the right side
    assert path.evaluate(1.5)[:2] == pytest.approx((0.325, -0.25))


@pytest.mark.parametrize("kwargs", [{"size": (0.0, 0.5)}, {"blend_time": 1.0}, {"start_corner": 4},
                                    {"direction": 0}, {"n_cycles": -1}, {"cycle_time": math.nan}])
def test_invalid_path(kwargs):
    with pytest.raises(ValueError):
        RectangleLSPBPath(**kwargs)


def test_kinematics_and_jacobian():
    L1, L2 = 0.25, 0.18
    assert forward_kinematics(0.0, 0.0, L1, L2) == pytest.approx((0.0, -0.43))
    rng = np.random.default_rng(0)
    for q1, q2 in rng.uniform(-3, 3, (10, 2)):
        J = np.array(jacobian(q1, q2, L1, L2))
        eps = 1e-7
        num = np.column_stack([
            (np.array(forward_kinematics(q1 + eps, q2, L1, L2)) - forward_kinematics(q1 - eps, q2, L1, L2)) / (2 * eps),
            (np.array(forward_kinematics(q1, q2 + eps, L1, L2)) - forward_kinematics(q1, q2 - eps, L1, L2)) / (2 * eps)])
        assert J == pytest.approx(num, abs=1e-7)
        assert np.linalg.det(J) == pytest.approx(L1 * L2 * math.sin(q2), abs=1e-12)


def _run(n_steps, **ik):
    gen = TrajectoryGenerator(path=RectangleLSPBPath(), ik=JacobianIK(**ik))
    rows = []
    for k in range(n_steps + 1):
        rows.append((gen.t, gen.x_d, gen.y_d, gen.x_ik, gen.y_ik, *gen.q_d, *gen.qd_dot, gen.singular))
        gen.step(k * H, H)
    return np.array(rows, dtype=float)


def test_clik_leaves_the_singular_start_and_converges():
    r = _run(int(6.0 / H))
    t, err = r[:, 0], np.hypot(r[:, 1] - r[:, 3], r[:, 2] - r[:, 4])
    assert r[0, 9] == 1.0 and r[0, 5:7] == pytest.approx((0.0, 0.0))  # starts singular at q = 0
    assert r[0, 7:9] == pytest.approx((0.0, 0.0))     # ... and at rest
    held = r[:, 9] == 1.0
    assert 0.3 < t[held].max() < 0.5                  # the hold lasts ~0.42 s
    assert np.all(r[held][1:, 7:9] == r[1, 7:9])       # constant joint velocity while held
    assert r[1, 7] > 0 and r[1, 8] > 0                 # the DLS start bends the elbow to q2 > 0
    assert err[np.searchsorted(t, 1.5)] < 1e-3
    assert np.max(err[t > 2.0]) < 3e-4                 # Euler drift, corrected by the CLIK term
    assert np.min(r[t > 0.5, 6]) > 0.3                 # stays in the q2 > 0 elbow configuration


def test_euler_step_uses_the_stored_velocity():
    gen = TrajectoryGenerator(path=RectangleLSPBPath(), ik=JacobianIK(q0=(0.4, 1.5)))
    assert gen.qd_dot == (0.0, 0.0)                    # at rest at t0
    gen.step(0.0, H)
    q, qd = gen.q_d, gen.qd_dot
    assert qd != (0.0, 0.0)
    gen.step(H, H)
    assert gen.q_d == pytest.approx((q[0] + H * qd[0], q[1] + H * qd[1]), abs=1e-15)
    assert gen.t == pytest.approx(2 * H)


def test_time_is_rounded_to_nanoseconds():
    """Hosts computing t as k*h, from integer nanoseconds or by accumulation agree bitwise."""
    def run(times):
        gen = TrajectoryGenerator(path=RectangleLSPBPath(), ik=JacobianIK())
        for t in times:
            gen.step(t, H)
        return gen.q_d, gen.x_d, gen.y_d

    n = 3000
    acc, t = [], 0.0
    for _ in range(n):
        acc.append(t)
        t += H
    assert run([k * H for k in range(n)]) == run([(k * 1100000) / 1e9 for k in range(n)]) == run(acc)


def test_regular_velocity_solves_the_clik_law():
    ik = JacobianIK(q0=(0.5, 1.2))
    xd, yd, vx, vy = 0.2, -0.2, 0.1, -0.3
    qd = np.array(ik.velocity(xd, yd, vx, vy))
    x, y = forward_kinematics(0.5, 1.2, 0.25, 0.18)
    J = np.array(jacobian(0.5, 1.2, 0.25, 0.18))
    assert J @ qd == pytest.approx([vx + 5.0 * (xd - x), vy + 5.0 * (yd - y)])
    assert not ik.singular


def test_singular_region_holds_the_last_regular_velocity():
    ik = JacobianIK(q0=(0.5, 1.2))
    regular = ik.velocity(0.2, -0.2, 0.1, -0.3)
    ik.reset(q0=(0.5, 0.01))                      # deep in the singular region
    ik._held = regular                            # as if the regular value came just before
    assert ik.velocity(0.3, 0.0, 0.0, 0.0) == regular and ik.singular


def test_state_roundtrip():
    ik = JacobianIK()
    ik.velocity(0.175, -0.25, 0.0, 0.0)
    ik.advance(H)
    st = ik.get_state()
    other = JacobianIK()
    other.set_state(st)
    assert other.get_state() == st
    with pytest.raises(ValueError):
        other.set_state({"q": [0.0]})
