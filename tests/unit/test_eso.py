import json
import math

import numpy as np
import pytest
from scipy.signal import place_poles

from controllers_fmu.adrc.discretize import ADRCParameterError, backward_euler, forward_euler, zoh
from controllers_fmu.adrc.eso import (
    ContinuousLinearESO,
    LinearESO,
    bandwidth_observer_gains,
    canonical_model,
    observer_gain,
)

METHODS = ["zoh_current", "forward_euler", "backward_euler"]
ORDERS = [(1, 1), (1, 2), (2, 1), (2, 2), (3, 1), (3, 2)]
EPS = np.finfo(float).eps


def _bw_pole(method, wo, Ts):
    return {"zoh_current": math.exp(-wo * Ts), "forward_euler": 1 - wo * Ts,
            "backward_euler": 1 / (1 + wo * Ts)}[method]


def _random_distinct_poles(rng, N, sep=0.15):
    while True:
        p = np.sort(rng.uniform(-0.9, 0.95, N))
        if N == 1 or np.min(np.diff(p)) > sep:
            return p


# --------------------------------------------------------------------- poles
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("n,m", ORDERS)
@pytest.mark.parametrize("wo,Ts", [(20.0, 0.01), (3.0, 0.001)])
def test_bandwidth_error_poles(method, n, m, wo, Ts):
    eso = LinearESO(order=n, n_ext=m, b0=2.0, Ts=Ts, bandwidth=wo, method=method)
    N = n + m
    z = _bw_pole(method, wo, Ts)
    # The characteristic polynomial is exact to rounding ...
    np.testing.assert_allclose(np.poly(eso.error_matrix()), np.poly(np.full(N, z)),
                               rtol=0, atol=1e-11)
    # ... the eigenvalues of an N-fold pole only to ~eps**(1/N) (intrinsic).
    tol = 10 * EPS ** (1.0 / N) if N > 1 else 1e-12
    np.testing.assert_allclose(eso.error_poles(), np.full(N, z), rtol=0, atol=tol)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("n,m", ORDERS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_explicit_real_poles(method, n, m, seed):
    rng = np.random.default_rng(100 * seed + 10 * n + m)
    p = _random_distinct_poles(rng, n + m)
    eso = LinearESO(order=n, n_ext=m, b0=-1.5, Ts=0.01, poles=p, method=method)
    np.testing.assert_allclose(np.sort(eso.error_poles().real), p, rtol=0, atol=1e-8)


@pytest.mark.parametrize("method", METHODS)
def test_explicit_complex_poles(method):
    p = [0.5 + 0.3j, 0.5 - 0.3j, 0.8]
    eso = LinearESO(order=2, b0=1.0, Ts=0.01, poles=p, method=method)
    np.testing.assert_allclose(eso.error_poles(), np.sort_complex(np.array(p)), atol=1e-8)


def test_deadbeat_zoh():
    eso = LinearESO(order=2, b0=1.0, Ts=0.01, poles=[0, 0, 0])
    M = eso.error_matrix()
    np.testing.assert_allclose(np.linalg.matrix_power(M, 3), 0, atol=1e-9)


@pytest.mark.parametrize("Ts,wo", [(0.01, 20.0), (0.001, 150.0)])
def test_zoh_gains_match_herbst_closed_form(Ts, wo):
    b = math.exp(-wo * Ts)
    e2 = LinearESO(order=2, b0=1.0, Ts=Ts, bandwidth=wo)
    np.testing.assert_allclose(
        e2.L, [1 - b ** 3, 1.5 * (1 - b) ** 2 * (1 + b) / Ts, (1 - b) ** 3 / Ts ** 2], rtol=1e-9)
    e1 = LinearESO(order=1, b0=1.0, Ts=Ts, bandwidth=wo)
    np.testing.assert_allclose(e1.L, [1 - b ** 2, (1 - b) ** 2 / Ts], rtol=1e-9)


@pytest.mark.parametrize("method", ["forward_euler", "backward_euler"])
def test_euler_bandwidth_uses_continuous_gains(method):
    eso = LinearESO(order=2, n_ext=2, b0=1.0, Ts=0.01, bandwidth=10.0, method=method)
    np.testing.assert_allclose(eso.L, [40.0, 600.0, 4000.0, 10000.0], rtol=1e-14)


# ------------------------------------------------------- observer_gain helper
def test_observer_gain_repeated_poles_exact():
    A, _, C = canonical_model(3, 2)
    L = observer_gain(A, C, [-4.0] * 5)
    np.testing.assert_allclose(L, bandwidth_observer_gains(4.0, 5), rtol=1e-13)


def test_observer_gain_matches_place_poles():
    rng = np.random.default_rng(5)
    A = rng.normal(size=(4, 4))
    C = rng.normal(size=(1, 4))
    poles = [-4.0, -3.0, -2.0, -1.0]
    L = observer_gain(A, C, poles)
    Lref = place_poles(A.T, C.T, poles).gain_matrix.T[:, 0]
    np.testing.assert_allclose(L, Lref, rtol=1e-7)
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(A - np.outer(L, C)).real), poles,
                               atol=1e-9)


def test_observer_gain_rejects_unobservable_and_bad_poles():
    with pytest.raises(ADRCParameterError, match="observable"):
        observer_gain(np.diag([1.0, 2.0]), [1.0, 0.0], [0.1, 0.2])
    with pytest.raises(ADRCParameterError, match="conjugate"):
        observer_gain(np.eye(2, k=1), [1.0, 0.0], [0.1 + 0.1j, 0.2])
    with pytest.raises(ADRCParameterError, match="exactly 2"):
        observer_gain(np.eye(2, k=1), [1.0, 0.0], [0.1])


# --------------------------------------------------- disturbance estimation
def _simulate(eso, Ad, Bd, n, m, f, steps=2000, u_fun=None):
    N = n + m
    x = np.zeros(N)
    x[0] = 0.3
    x[n] = f
    Ts = eso.Ts
    if u_fun is None:
        u_fun = lambda k: 0.4 * math.sin(0.7 * k * Ts) - 0.5  # noqa: E731
    for k in range(steps):
        xh = eso.update(x[0])[0].copy()
        u = u_fun(k)
        eso.predict(u)
        err = xh - x
        x = Ad @ x + Bd[:, 0] * u
    return err


@pytest.mark.parametrize("n,m", ORDERS)
def test_zoh_observer_exact_on_zoh_plant(n, m):
    # The exact ZOH of y^(n) = f + b0 u with constant f is the observer's own
    # model (higher extended states are 0), so the error decays exactly.
    Ts, b0, f = 0.01, 2.0, 1.5
    Ac, B, _ = canonical_model(n, m, b0)
    Ad, Bd = zoh(Ac, B, Ts)
    eso = LinearESO(order=n, n_ext=m, b0=b0, Ts=Ts, bandwidth=30.0)
    err = _simulate(eso, Ad, Bd, n, m, f)
    assert abs(err[n]) < 1e-6
    assert np.max(np.abs(err)) < 1e-6


@pytest.mark.parametrize("method,disc", [("forward_euler", forward_euler),
                                         ("backward_euler", backward_euler)])
@pytest.mark.parametrize("n,m", ORDERS)
def test_euler_observer_exact_on_matching_euler_plant(method, disc, n, m):
    Ts, b0, f = 0.01, 2.0, 1.5
    Ac, B, _ = canonical_model(n, m, b0)
    Ad, Bd = disc(Ac, B, Ts)
    eso = LinearESO(order=n, n_ext=m, b0=b0, Ts=Ts, bandwidth=30.0, method=method)
    err = _simulate(eso, Ad, Bd, n, m, f)
    assert abs(err[n]) < 1e-6
    assert np.max(np.abs(err)) < 1e-6


@pytest.mark.parametrize("method", ["forward_euler", "backward_euler"])
@pytest.mark.parametrize("m", [1, 2])
def test_euler_observer_on_zoh_plant(method, m):
    # First order: the Euler models coincide with the ZOH one for constant f -> exact.
    Ts, b0, f = 0.01, 2.0, 1.5
    Ac, B, _ = canonical_model(1, m, b0)
    Ad, Bd = zoh(Ac, B, Ts)
    eso = LinearESO(order=1, n_ext=m, b0=b0, Ts=Ts, bandwidth=30.0, method=method)
    assert abs(_simulate(eso, Ad, Bd, 1, m, f)[1]) < 1e-6
    # Second order: the Euler models miss the Ts^2/2 (f + b0 u) term of the ZOH
    # plant, which biases f_hat by about 1.5 Ts (f + b0 u)/wo (m = 1). Exact
    # only when the plant acceleration f + b0 u tends to 0 ...
    Ac, B, _ = canonical_model(2, m, b0)
    Ad, Bd = zoh(Ac, B, Ts)
    eso = LinearESO(order=2, n_ext=m, b0=b0, Ts=Ts, bandwidth=30.0, method=method)
    err = _simulate(eso, Ad, Bd, 2, m, f,
                    u_fun=lambda k: -f / b0 + 0.4 * math.exp(-k * Ts) * math.sin(3 * k * Ts))
    assert abs(err[2]) < 1e-6
    # ... otherwise biased by O(Ts) (documented limitation, not a bug).
    eso.reset()
    err = _simulate(eso, Ad, Bd, 2, m, f)
    assert 1e-6 < abs(err[2]) < 1e-2 * f


# ------------------------------------------------------ step semantics
def test_zoh_current_equations():
    eso = LinearESO(order=2, b0=3.0, Ts=0.01, bandwidth=25.0)
    rng = np.random.default_rng(0)
    xpred = rng.normal(size=(1, 3))
    eso.set_state({"x_hat": np.zeros((1, 3)).tolist(), "x_pred": xpred.tolist(),
                   "y": [0.0], "u": [0.0]})
    y, u = 0.7, -0.2
    xh = eso.update(y).copy()
    np.testing.assert_allclose(xh[0], xpred[0] + eso.L * (y - xpred[0, 0]), rtol=1e-14)
    xp = eso.predict(u)
    np.testing.assert_allclose(xp[0], eso.Ad @ xh[0] + eso.Bd[0] * u, rtol=1e-14)


def test_forward_euler_equations():
    Ts = 0.01
    eso = LinearESO(order=2, b0=3.0, Ts=Ts, bandwidth=25.0, method="forward_euler")
    Ac, B, C = canonical_model(2, 1, 3.0)
    rng = np.random.default_rng(1)
    x = rng.normal(size=3)
    eso.set_state({"x_hat": [x.tolist()], "x_pred": [x.tolist()], "y": [0.0], "u": [0.0]})
    y, u = 0.4, 0.9
    xh = eso.update(y)
    np.testing.assert_array_equal(xh[0], x)           # no current correction
    xnext = eso.predict(u)[0]
    ref = x + Ts * (Ac @ x + B[:, 0] * u + eso.L * (y - x[0]))
    np.testing.assert_allclose(xnext, ref, rtol=1e-13)
    np.testing.assert_allclose(eso.update(123.0)[0], ref)   # update ignores y for output


def test_backward_euler_equations_match_implicit_solve():
    Ts = 0.01
    eso = LinearESO(order=2, n_ext=2, b0=3.0, Ts=Ts, bandwidth=25.0, method="backward_euler")
    Ac, B, C = canonical_model(2, 2, 3.0)
    L = eso.L
    N = 4
    rng = np.random.default_rng(2)
    x_prev = rng.normal(size=N)
    eso.set_state({"x_hat": [x_prev.tolist()], "x_pred": [[0.0] * N], "y": [0.0], "u": [0.0]})
    for _ in range(5):
        u, y = rng.normal(), rng.normal()
        eso.predict(u)
        xk = eso.update(y)[0].copy()
        # x(k) = x(k-1) + Ts (Ac x(k) + B u(k-1) + L (y(k) - C x(k)))
        M = np.eye(N) - Ts * (Ac - np.outer(L, C[0]))
        ref = np.linalg.solve(M, x_prev + Ts * (B[:, 0] * u + L * y))
        np.testing.assert_allclose(xk, ref, rtol=1e-11, atol=1e-12)
        x_prev = xk


@pytest.mark.parametrize("method", METHODS)
def test_initialize_is_bumpless_and_reset_zeroes(method):
    eso = LinearESO(order=2, n_ext=2, b0=1.0, Ts=0.01, bandwidth=20.0, method=method, channels=2)
    eso.update([1.0, 2.0])
    eso.predict([0.5, 0.5])
    eso.initialize([0.3, -0.4])
    xh = eso.update([0.3, -0.4])
    np.testing.assert_array_equal(xh, [[0.3, 0, 0, 0], [-0.4, 0, 0, 0]])
    np.testing.assert_array_equal(eso.disturbance, [0.0, 0.0])
    eso.predict([1.0, 1.0])
    eso.reset()
    for arr in (eso.x_hat, eso.x_pred):
        np.testing.assert_array_equal(arr, 0.0)
    assert all(v == 0.0 for v in eso.get_state()["y"] + eso.get_state()["u"])


def test_update_returns_read_only_view():
    eso = LinearESO(order=1, b0=1.0, Ts=0.01, bandwidth=5.0)
    xh = eso.update(1.0)
    with pytest.raises(ValueError):
        xh[0, 0] = 5.0
    assert eso.x_hat.shape == (1, 2) and eso.disturbance.shape == (1,)


@pytest.mark.parametrize("method", METHODS)
def test_channels_equal_independent_observers(method):
    b0 = [1.0, -2.0, 5.0]
    vec = LinearESO(order=2, b0=b0, Ts=0.01, bandwidth=15.0, method=method, channels=3)
    singles = [LinearESO(order=2, b0=b, Ts=0.01, bandwidth=15.0, method=method) for b in b0]
    rng = np.random.default_rng(3)
    for _ in range(50):
        y, u = rng.normal(size=3), rng.normal(size=3)
        xv = vec.update(y).copy()
        vec.predict(u)
        for i, s in enumerate(singles):
            np.testing.assert_allclose(xv[i], s.update(y[i])[0], rtol=1e-13, atol=1e-14)
            s.predict(u[i])


@pytest.mark.parametrize("method", METHODS)
def test_state_roundtrip_json(method):
    eso = LinearESO(order=2, b0=2.0, Ts=0.01, bandwidth=20.0, method=method, channels=2)
    rng = np.random.default_rng(4)
    for _ in range(10):
        eso.update(rng.normal(size=2))
        eso.predict(rng.normal(size=2))
    eso.update([0.1, 0.2])      # mid-sample state (y stored, not yet predicted)
    st = json.loads(json.dumps(eso.get_state()))
    other = LinearESO(order=2, b0=2.0, Ts=0.01, bandwidth=20.0, method=method, channels=2)
    other.set_state(st)
    for _ in range(5):
        u, y = rng.normal(size=2), rng.normal(size=2)
        eso.predict(u)
        other.predict(u)
        np.testing.assert_array_equal(eso.update(y), other.update(y))


def test_set_state_validation():
    eso = LinearESO(order=1, b0=1.0, Ts=0.01, bandwidth=5.0)
    st = eso.get_state()
    with pytest.raises(ADRCParameterError, match="x_hat"):
        eso.set_state({**st, "x_hat": [[0.0, 0.0, 0.0]]})
    with pytest.raises(ADRCParameterError, match="missing"):
        eso.set_state({"x_hat": st["x_hat"]})
    with pytest.raises(ADRCParameterError, match="method"):
        eso.set_state({**st, "method": "forward_euler"})


# ------------------------------------------------------------- validation
@pytest.mark.parametrize("kwargs,match", [
    (dict(), "exactly one"),
    (dict(bandwidth=5.0, poles=[0.5, 0.5]), "exactly one"),
    (dict(poles=[0.5, 1.2]), "unit circle"),
    (dict(poles=[0.5, -1.0]), "unit circle"),
    (dict(poles=[0.5, 0.5, 0.5]), "exactly 2"),
    (dict(poles=[0.5 + 0.1j, 0.5]), "conjugate"),
    (dict(poles=[0.5, math.nan]), "finite"),
    (dict(bandwidth=-1.0), "bandwidth"),
    (dict(bandwidth=math.inf), "bandwidth"),
    (dict(bandwidth=5.0, Ts=0.0), "Ts"),
    (dict(bandwidth=5.0, Ts=-0.01), "Ts"),
    (dict(bandwidth=5.0, Ts=math.nan), "Ts"),
    (dict(bandwidth=5.0, b0=0.0), "b0"),
    (dict(bandwidth=5.0, b0=[1.0, 2.0]), "b0"),
    (dict(bandwidth=5.0, b0=math.inf), "b0"),
    (dict(bandwidth=5.0, order=0), "order"),
    (dict(bandwidth=5.0, n_ext=0), "n_ext"),
    (dict(bandwidth=5.0, order=1.5), "order"),
    (dict(bandwidth=5.0, channels=0), "channels"),
    (dict(bandwidth=5.0, method="tustin"), "method"),
    (dict(bandwidth=300.0, method="forward_euler"), "bandwidth\\*Ts"),
    (dict(poles=[0.0, 0.5], method="backward_euler"), "pole at 0"),
])
def test_constructor_validation(kwargs, match):
    base = dict(order=1, b0=1.0, Ts=0.01)
    base.update(kwargs)
    with pytest.raises(ADRCParameterError, match=match):
        LinearESO(**base)


def test_keyword_only():
    with pytest.raises(TypeError):
        LinearESO(1, 1, 1.0, 0.01, 5.0)  # noqa


# ---------------------------------------------------------- continuous ESO
def test_continuous_eso_gains_and_poles():
    ceso = ContinuousLinearESO(order=2, b0=2.0, bandwidth=10.0)
    np.testing.assert_allclose(ceso.L, [30.0, 300.0, 1000.0])
    np.testing.assert_allclose(np.poly(ceso.Ac - np.outer(ceso.L, ceso.C)), np.poly([-10.0] * 3),
                               rtol=1e-12)
    np.testing.assert_allclose(ceso.error_poles().real, -10.0, atol=1e-3)


def test_continuous_eso_derivative_formula():
    ceso = ContinuousLinearESO(order=2, n_ext=2, b0=2.0, bandwidth=4.0)
    Ac, B, C = canonical_model(2, 2, 2.0)
    rng = np.random.default_rng(6)
    x, y, u = rng.normal(size=4), 0.3, -1.1
    ref = Ac @ x + B[:, 0] * u + ceso.L * (y - C[0] @ x)
    np.testing.assert_allclose(ceso.derivative(x, y, u), ref, rtol=1e-14)
    vec = ContinuousLinearESO(order=2, n_ext=2, b0=[2.0, 3.0], bandwidth=4.0, channels=2)
    X = np.vstack([x, 2 * x])
    d = vec.derivative(X, [y, y], [u, u])
    np.testing.assert_allclose(d[0], ref, rtol=1e-14)
    assert d.shape == (2, 4)


def test_continuous_eso_converges_to_constant_disturbance():
    # plant y'' = f + b0 u, observer integrated together with RK4
    b0, f, wo = 2.0, -0.8, 8.0
    ceso = ContinuousLinearESO(order=2, b0=b0, bandwidth=wo)

    def rhs(s, t):
        u = math.sin(t)
        dp = np.array([s[1], f + b0 * u])
        return np.concatenate([dp, ceso.derivative(s[2:], s[0], u)])

    s, h, t = np.zeros(5), 0.005, 0.0
    for _ in range(1600):
        k1 = rhs(s, t)
        k2 = rhs(s + h / 2 * k1, t + h / 2)
        k3 = rhs(s + h / 2 * k2, t + h / 2)
        k4 = rhs(s + h * k3, t + h)
        s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
    assert abs(s[4] - f) < 1e-6
    np.testing.assert_allclose(s[2:4], s[:2], atol=1e-6)


def test_continuous_eso_validation():
    with pytest.raises(ADRCParameterError, match="negative real part"):
        ContinuousLinearESO(order=1, b0=1.0, poles=[-1.0, 0.5])
    with pytest.raises(ADRCParameterError, match="exactly one"):
        ContinuousLinearESO(order=1, b0=1.0)
    with pytest.raises(ADRCParameterError, match="b0"):
        ContinuousLinearESO(order=1, b0=0.0, bandwidth=1.0)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("n,m", [(1, 1), (2, 1), (2, 2), (3, 1)])
def test_one_channel_float_path_equals_the_array_path(method, n, m):
    """A one-channel observer runs in plain floats (update_values/predict_values); the same
    sequence through a 2-channel observer (numpy arrays) gives the same estimates."""
    rng = np.random.default_rng(n * 10 + m)
    kw = dict(order=n, n_ext=m, Ts=0.01, bandwidth=20.0, method=method)
    one = LinearESO(b0=3.0, **kw)
    two = LinearESO(b0=[3.0, 3.0], channels=2, **kw)
    y0 = 0.3
    one.initialize(y0)
    two.initialize([y0, y0])
    for k in range(200):
        y, u = math.sin(0.05 * k) + 0.01 * rng.standard_normal(), float(rng.uniform(-1, 1))
        a = list(one.update_values(y)) if k % 2 else one.update(y)[0].tolist()
        b = two.update([y, y])
        assert np.allclose(a, b[0], rtol=1e-12, atol=1e-12) and np.allclose(one.x_hat, b[:1])
        p = list(one.predict_values(u)) if k % 3 else one.predict(u)[0].tolist()
        q = two.predict([u, u])
        assert np.allclose(p, q[0], rtol=1e-12, atol=1e-12) and np.allclose(one.x_pred, q[:1])
    assert np.allclose(one.disturbance, two.disturbance[:1])
    state = json.loads(json.dumps(one.get_state()))
    x = one.update_values(0.7)[:]
    one.predict_values(0.1)
    one.set_state(state)
    assert one.update_values(0.7) == x  # restored exactly
    one.reset()
    assert one.x_hat.tolist() == [[0.0] * (n + m)] and one.x_pred.tolist() == [[0.0] * (n + m)]


def test_float_path_refused_for_several_channels():
    eso = LinearESO(order=2, b0=[1.0, 2.0], Ts=0.01, bandwidth=10.0, channels=2)
    with pytest.raises(ADRCParameterError, match="one-channel"):
        eso.update_values(0.0)
    with pytest.raises(ADRCParameterError, match="one-channel"):
        eso.predict_values(0.0)
