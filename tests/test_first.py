"""First approximation for all e, any alpha (averaged.py) against the numeric propagator."""
import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import astral  # noqa: F401
from astral.analytic import averaged as A, averages as av
from astral.core.elements import state_from_elements
from astral.propagate.numeric import propagate
from astral.problem import Direction, State, single_arc

EPS = (0.0025, 0.005, 0.01)


def _window(alpha, d, f0, e0, w0, frac, pmax=0.25):
    """Largest phit <= pmax with f >= frac f0 on the analytic solution (same for every eps)."""
    p = np.linspace(0, pmax, 501)
    s = A.slow_solution(alpha, d.eta, d.zeta, f0, e0, w0, p)
    bad = (s.f < frac * f0) | s.escape
    return p[np.argmax(bad) - 1] if bad.any() else pmax


def _errors(alpha, ang, e0, eps, pend, w0=0.0):
    d = Direction.from_angles(ang)
    f0 = 1 / (1 + e0)
    u0, du0, k0 = state_from_elements(f0, e0, w0)
    phi = np.linspace(0, pend / eps, int(pend / eps * 16) + 2)   # ~100 points per revolution
    tr = propagate(single_arc(alpha, eps, d, State(u0, du0, k0), phi[-1]), phi=phi)
    assert tr.status == "ok"
    s = A.arc(alpha, eps, d.eta, d.zeta, u0, du0, k0, phi)
    assert not np.any(s.escape)
    return np.abs(tr.u / s.u - 1).max()


@pytest.mark.parametrize("alpha,ang", [(a, g) for a in (0.0, 0.7, 1.4, 2.6, 3.0) for g in (0, 45)])
def test_convergence_order_one(alpha, ang):
    # docs/notes/thesis-check.md §4: the first approximation's error is O(eps) at fixed slow time.
    # Window: f >= f0/2 (alpha = 0: f >= 0.7 f0, because there the local parameter
    # eps f^(alpha-2) reaches 4 eps at f0/2 and the fitted order is 0.74-1.31 (measured, and
    # section 4 reports the same spread); at f >= 0.7 f0 it is 0.81-1.10). Fitted orders
    # measured: 0.81-1.11 overall; accepted band 0.8-1.25. Coefficient: error/eps < 25.
    frac = 0.7 if alpha == 0.0 else 0.5
    for e0 in ((0.0, 0.5) if alpha == 3.0 else (0.0, 0.1, 0.3, 0.5)):
        d = Direction.from_angles(ang)
        pend = _window(alpha, d, 1 / (1 + e0), e0, 0.0, frac)
        err = np.array([_errors(alpha, ang, e0, eps, pend) for eps in EPS])
        order = np.polyfit(np.log(EPS), np.log(err), 1)[0]
        assert 0.8 <= order <= 1.25, (e0, order, err)
        assert err[0] < 25 * EPS[0], (e0, err)


def _ref_slow(alpha, eta, zeta, f0, e0, w0, pts):
    """DOP853 (rtol 1e-12) on the unregularized (f, h, k, T0, f1, tau1) system, up to f = f0/2."""
    def fun(p, y):
        f, h, k, T0, f1, tau1 = y
        df, dh, dk = av.rates_fecc(alpha, eta, zeta, f, h, k)
        return [df, dh, dk, f ** -1.5 * (1 - h * h - k * k) ** -1.5,
                -2 * (alpha - 1) * eta * f ** (alpha - 2) * f1 + 2 * (alpha - 3) * zeta * eta * f ** (2 * alpha - 3),
                f ** -2.5 * (2 * zeta * f ** (alpha - 1) - 1.5 * f1)]
    ev = lambda p, y: y[0] - 0.5 * f0
    ev.terminal = True
    s = solve_ivp(fun, (0, pts[-1]), [f0, e0 * np.cos(w0), e0 * np.sin(w0), 0, 0, 0],
                  method="DOP853", rtol=1e-12, atol=1e-14, events=ev, dense_output=True)
    pts = pts[pts <= s.t[-1]]
    return s.sol(pts), pts


def _slow_err(s, R):
    return max(np.abs(s.f / R[0] - 1).max(), np.abs(s.ec - R[1]).max(), np.abs(s.es - R[2]).max(),
               np.abs(s.T0 / R[3] - 1).max(), np.abs(s.tau1 - R[5]).max() / max(1, np.abs(R[5]).max()))


def test_slow_ode_error_vs_solve_ivp():
    # The fixed-step RK6 (default step count) against DOP853 at rtol 1e-12 on the
    # unregularized (f, h, k, T0, f1, tau1) system: measured worst 6e-11 with H_RK = 0.1
    # (2e-10 with the former rule at 0.015, which took 1.5-10x more steps), incl. both the
    # direct and the grid + one-step paths; requirement 1e-9.
    ref = _ref_slow
    worst = 0.0
    for alpha, pend in [(0.0, 0.18), (0.7, 0.25), (1.4, 0.4), (2.0, 0.5), (3.0, 0.5)]:
        for e0 in (0.0, 0.6):
            for ang in (0, 45, -60):
                eta, zeta = np.cos(np.radians(ang)), np.sin(np.radians(ang))
                f0 = 1 / (1 + e0)
                R, pts = ref(alpha, eta, zeta, f0, e0, 0.3, np.linspace(0, pend, 101)[1:])
                for s in (A.slow_solution(alpha, eta, zeta, f0, e0, 0.3, pts),
                          A.slow_solution(alpha, eta + 0 * pts, zeta, f0, e0, 0.3, pts)):
                    worst = max(worst, _slow_err(s, R))
    assert worst < 1e-9


# the four cases (of 58 random ones: alpha in [0, 4], any angle, e0 <= 0.75, phit <= 0.6 or
# f = f0/2) that need the most steps relative to the step rule (averaged.time_scale)
HARD = [(2.6, 0.4624, 0.8867, 0.05, -2.253, 0.4535), (1.8, 0.9768, -0.2144, 0.4, 2.204, 0.2717),
        (1.5, 0.8343, -0.5513, 0.05, -1.122, 0.3366), (2.6, 0.7608, 0.6489, 0.75, 0.247, 0.2023)]


def test_step_rule_hard_cases():
    # Over the 58 random cases the default step count gave a worst error of 1.3e-10 (these four:
    # 1.3e-10, 1.0e-10, 7.6e-11 and below); requirement 1e-9 like above. Also: the rule is not
    # wasteful here: half the steps already exceed 1e-10 on at least one case (the rule is tight).
    worst, worst_half = 0.0, 0.0
    for alpha, eta, zeta, e0, w0, pend in HARD:
        f0 = 1 / (1 + e0)
        R, pts = _ref_slow(alpha, eta, zeta, f0, e0, w0, np.linspace(0, pend, 61)[1:])
        n = A.default_steps(alpha, eta, zeta, f0, pts[-1], None, e0)
        worst = max(worst, _slow_err(A.slow_solution(alpha, eta + 0 * pts, zeta, f0, e0, w0, pts), R))
        s = A.slow_solution(alpha, eta + 0 * pts, zeta, f0, e0, w0, pts, n_steps=max(2, n // 2))
        worst_half = max(worst_half, _slow_err(s, R))
    assert worst < 1e-9 and worst_half > 1e-10, (worst, worst_half)


def test_chunked_cases_equal_unchunked(monkeypatch):
    # The numpy direct path integrates cache-sized blocks of cases (averaged.CHUNK) with the same
    # step count: identical to one block up to rounding (series degree per block: < 1e-15).
    rng = np.random.default_rng(3)
    n = 50
    eta, zeta = np.cos(rng.uniform(-1, 1, n)), np.sin(rng.uniform(-1, 1, n))
    e0, w0 = rng.uniform(0, 0.5, n), rng.uniform(-3, 3, n)
    one = A.slow_solution(1.4, eta, zeta, 1 / (1 + e0), e0, w0, 0.2)
    monkeypatch.setattr(A, "CHUNK", 7)
    blocks = A.slow_solution(1.4, eta, zeta, 1 / (1 + e0), e0, w0, 0.2)
    for a, b in zip(one[:8], blocks[:8]):
        np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-15)


def test_rk6_is_sixth_order():
    # The tableau: halving the step divides the error by ~64 (alpha = 0.7, e0 = 0.5).
    ref = A.slow_solution(0.7, 1.0, 0.3, 1.0, 0.5, 0.2, 0.15, n_steps=400)
    errs = [abs(A.slow_solution(0.7, 1.0, 0.3, 1.0, 0.5, 0.2, 0.15, n_steps=n).e - ref.e) for n in (4, 8)]
    assert 40 < errs[0] / errs[1] < 100


def test_circular_stays_circular_and_radial_thrust():
    # e0 = 0 stays 0 (h = k = 0 is a fixed point); radial thrust leaves f and e unchanged
    # (only zeta enters omega); exact to rounding.
    p = np.linspace(0, 0.3, 50)
    s = A.slow_solution(1.4, 1.0, 0.0, 1.0, 0.0, 0.0, p)
    assert np.abs(s.e).max() == 0.0
    s = A.slow_solution(1.4, 0.6, 0.8, 1.0, 0.0, 0.0, p)
    assert np.abs(s.e).max() == 0.0
    s = A.slow_solution(2.6, 0.0, 1.0, 0.9, 0.3, 0.4, p)
    np.testing.assert_allclose(s.f, 0.9, rtol=1e-14)
    np.testing.assert_allclose(s.e, 0.3, rtol=1e-13)
    assert np.all(np.diff(s.omega) < 0)          # alpha > 2: omega decreases for zeta > 0


def test_cost_independent_of_revolutions(monkeypatch):
    # Count rate evaluations: the same phit_end with eps 10x smaller (10x more revolutions)
    # and 10x more output points costs the same number of (vectorized) evaluations.
    calls = []
    orig = A.slow_rhs
    monkeypatch.setattr(A, "slow_rhs", lambda *a, **k: calls.append(1) or orig(*a, **k))
    counts = []
    for eps, npts in ((0.01, 200), (0.001, 2000)):
        calls.clear()
        u0, du0, k0 = state_from_elements(0.9, 0.2, 0.3)
        A.arc(1.4, eps, 0.8, 0.6, u0, du0, k0, np.linspace(0, 0.3 / eps, npts))
        counts.append(len(calls))
    assert counts[0] == counts[1]


def test_escape_flag_alpha0():
    # alpha = 0, eta = 1, f0 = 1: the averaged f reaches 0 at phit = 0.25 (e0 = 0, thesis-check
    # 2.3); the flag must be set beyond, never before, and f stays finite and positive.
    p = np.linspace(0, 0.4, 81)
    s = A.slow_solution(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, p)
    assert not s.escape[p < 0.2499].any() and s.escape[p > 0.2501].all()
    assert np.all(np.isfinite(s.f)) and np.all(s.f > 0)


def test_casadi_endpoint_matches_numpy_and_fd():
    # The arc endpoint on CasADi symbols equals the numpy path to 1e-12 (same n_steps), and
    # its jacobian matches central differences (step 1e-6, tolerance 1e-6 relative), also at e0 = 0.
    x = ca.SX.sym("x", 6)   # eta, zeta, u0, du0, k0, phi
    eps, alpha, n = 0.01, 1.4, 12
    s = A.arc(alpha, eps, x[0], x[1], x[2], x[3], x[4], x[5], n_steps=n)
    out = ca.vertcat(s.u, s.du, s.k, s.t)
    F = ca.Function("F", [x], [out, ca.jacobian(out, x)])

    def num(v):
        r = A.arc(alpha, eps, *v, n_steps=n)
        return np.array([r.u, r.du, r.k, r.t], float)
    for v in (np.array([0.8, 0.6, 1.1, 0.05, 1.0, 20.0]), np.array([0.8, 0.6, 1.0, 0.0, 1.0, 20.0])):
        val, jac = (np.array(w) for w in F(v))
        np.testing.assert_allclose(val.ravel(), num(v), rtol=1e-12, atol=1e-12)
        fd = np.array([(num(v + dv) - num(v - dv)) / 2e-6 for dv in np.eye(6) * 1e-6]).T
        assert np.all(np.isfinite(jac))
        np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-6)


def test_casadi_series_averages_with_e_max():
    # With a Python bound e_max the symbolic slow ODE uses the series averages (a polynomial in
    # h^2 + k^2): same values as numpy to 1e-12 (both are < 1e-14 from the exact averages) and a
    # jacobian equal to central differences (step 1e-6, 1e-6 relative), e0 = 0.05 and 0.
    x = ca.SX.sym("x", 6)
    s = A.arc(1.4, 0.01, x[0], x[1], x[2], x[3], x[4], x[5], n_steps=12, e_max=0.3)
    out = ca.vertcat(s.u, s.du, s.k, s.t)
    F = ca.Function("F", [x], [out, ca.jacobian(out, x)])

    def num(v):
        r = A.arc(1.4, 0.01, *v, n_steps=12)
        return np.array([r.u, r.du, r.k, r.t], float)
    for v in (np.array([0.8, 0.6, 1.05, 0.02, 1.0, 20.0]), np.array([0.8, 0.6, 1.0, 0.0, 1.0, 20.0])):
        val, jac = (np.array(w) for w in F(v))
        np.testing.assert_allclose(val.ravel(), num(v), rtol=1e-12, atol=1e-12)
        fd = np.array([(num(v + dv) - num(v - dv)) / 2e-6 for dv in np.eye(6) * 1e-6]).T
        np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-6)
