"""Fixed-step RK4: order of convergence, substep counting and time grid, validation."""

import math

import numpy as np
import pytest

from plants_fmu.models.integrators import integrate_rk4, rk4_step, substep_count


def _decay(t, x):
    return -x


def _oscillator(t, x):
    return np.array([x[1], -x[0]])


def _solve(f, x0, T, n):
    x = np.array(x0, dtype=float)
    h = T / n
    for i in range(n):
        x = rk4_step(f, i * h, x, h)
    return x


def _orders(errors):
    return [math.log2(a / b) for a, b in zip(errors, errors[1:])]


def test_rk4_order_four_on_exponential_decay():
    errs = [abs(_solve(_decay, [1.0], 1.0, n)[0] - math.exp(-1.0)) for n in (5, 10, 20, 40)]
    for p in _orders(errs):
        assert 3.85 < p < 4.15
    assert errs[1] < 1e-6


def test_rk4_order_four_on_harmonic_oscillator():
    T = 2.0 * math.pi
    exact = np.array([math.cos(T), -math.sin(T)])
    errs = [np.linalg.norm(_solve(_oscillator, [1.0, 0.0], T, n) - exact) for n in (20, 40, 80, 160)]
    for p in _orders(errs):
        assert 3.85 < p < 4.15


def test_integrate_rk4_converges_with_order_four_in_dt_max():
    T = 2.0
    exact = np.array([math.cos(T), -math.sin(T)])
    errs = [np.linalg.norm(integrate_rk4(_oscillator, 0.0, [1.0, 0.0], T, T / n) - exact)
            for n in (10, 20, 40)]
    for p in _orders(errs):
        assert 3.85 < p < 4.15


def test_rk4_step_time_dependent_rhs_is_exact_for_cubic():
    # x' = 4 t^3 -> x = t^4; RK4 (Simpson in t) is exact for polynomials up to degree 3 in t.
    x = rk4_step(lambda t, x: np.array([4.0 * t**3]), 1.0, [1.0], 0.5)
    assert x[0] == pytest.approx(1.5**4, rel=1e-14)


def test_rk4_step_does_not_modify_its_input():
    x0 = np.array([1.0, 2.0])
    rk4_step(_oscillator, 0.0, x0, 0.1)
    assert x0.tolist() == [1.0, 2.0]


@pytest.mark.parametrize(
    ("H", "dt_max", "n"),
    [(0.01, 0.002, 5), (0.1, 0.1 / 3, 3), (0.01, 0.003, 4), (0.002, 0.01, 1),
     (1.0, 0.1, 10), (0.0, 0.002, 0)],
)
def test_substep_count(H, dt_max, n):
    assert substep_count(H, dt_max) == n


def test_integrate_rk4_substep_times_are_products_not_sums():
    calls = []

    def f(t, x):
        calls.append(t)
        return -x

    t0, H, dt_max = 1.0, 0.1, 0.1 / 7
    integrate_rk4(f, t0, [1.0], H, dt_max)
    n = 7
    h = H / n
    assert len(calls) == 4 * n
    starts = calls[0::4]
    ends = calls[3::4]
    assert starts == [t0 + i * h for i in range(n)]
    assert ends == [t0 + i * h + h for i in range(n)]


def test_integrate_rk4_equals_manual_steps():
    x_a = integrate_rk4(_oscillator, 0.3, [1.0, 0.5], 0.05, 0.01)
    x_b = np.array([1.0, 0.5])
    for i in range(5):
        x_b = rk4_step(_oscillator, 0.3 + i * 0.01, x_b, 0.01)
    np.testing.assert_array_equal(x_a, x_b)


def test_integrate_rk4_zero_interval_returns_copy_without_calls():
    def f(t, x):
        raise AssertionError("must not be called")

    x0 = np.array([1.0, 2.0])
    x = integrate_rk4(f, 0.0, x0, 0.0, 0.01)
    assert x.tolist() == [1.0, 2.0] and x is not x0


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"dt_max": 0.0}, "dt_max"), ({"dt_max": -1.0}, "dt_max"), ({"dt_max": math.nan}, "dt_max"),
     ({"dt_max": math.inf}, "dt_max"), ({"H": -0.01}, "H"), ({"H": math.nan}, "H"),
     ({"t0": math.inf}, "t0"), ({"dt_max": "x"}, "dt_max")],
)
def test_integrate_rk4_rejects_bad_arguments(kwargs, name):
    args = {"t0": 0.0, "H": 0.01, "dt_max": 0.002} | kwargs
    with pytest.raises(ValueError, match=name):
        integrate_rk4(_decay, args["t0"], [1.0], args["H"], args["dt_max"])


@pytest.mark.parametrize("dt", [1e-300, 1e-9, 0.01 / 2e6])
def test_substep_count_refuses_more_than_a_million_substeps(dt):
    """A tiny dt_internal would keep one doStep running practically forever (every plant:
    AGV, AUV, manipulator counts its substeps here)."""
    from plants_fmu.models.integrators import MAX_SUBSTEPS, substep_count

    with pytest.raises(ValueError, match=r"dt_internal = .* expected at least step/1e6 = 1e-08 s"):
        substep_count(0.01, dt)
    assert substep_count(0.01, 0.01 / MAX_SUBSTEPS) == MAX_SUBSTEPS
