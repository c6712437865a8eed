"""--method linear (thesis VI.b, eqs. 79-91) against the numeric propagator, the alpha -> 2
limit, alpha = 3 = all-e rates, and the CasADi path of linear.arc_linear / arc_second."""
import numpy as np
import casadi as ca
import pytest

from astral.analytic import linear as L
from astral.analytic.averaged import slow_solution_ecc
from astral.core.elements import state_from_elements
from astral.propagate.numeric import propagate
from astral.problem import Direction, State, single_arc

EPS = (0.005, 0.01, 0.02)


def rel_err_r(fn, alpha, eps, angle, e0, w0, phit_end, **kw):
    """max |r_a - r|/r over phi in [0, phit_end/eps], ~16 points per radian (truth: DOP853 1e-12)."""
    u0, du0, k0 = state_from_elements(1.0, e0, w0)
    d = Direction.from_angles(angle)
    pe = phit_end / eps
    phi = np.linspace(0.0, pe, int(16 * pe) + 2)
    tr = propagate(single_arc(alpha, eps, d, State(u0, du0, k0), pe), phi=phi)
    s = fn(alpha, eps, d.eta, d.zeta, u0, du0, k0, phi, time=False, **kw)
    return float(np.max(np.abs(1.0 / s.u - tr.r) * tr.u))


def order(errs, eps=EPS):
    return np.polyfit(np.log(eps), np.log(errs), 1)[0]


@pytest.mark.parametrize("alpha", [0.7, 1.4, 2.0, 2.6, 3.0])
@pytest.mark.parametrize("e0_over_eps", [0.0, 2.0])
def test_linear_first_order(alpha, e0_over_eps):
    # first approximation: error O(eps) at fixed slow time (phit = 0.25) when e0 = O(eps)
    # (e0^2 << eps, eq. 72). Measured (eps = 0.005, 0.01, 0.02): orders 0.90-1.02, errors
    # (1.25-1.95)e-2 = 2.5-3.9 eps at eps = 0.005 (largest at alpha = 0.7; docs/notes/thesis-check.md §4:
    # coefficient 2-11). The band 0.8-1.25 tolerates the O(eps^2) curvature; the bound 5 eps
    # leaves 28 % over the measured worst coefficient 3.9.
    errs = [rel_err_r(L.arc_linear, alpha, eps, 45.0, e0_over_eps * eps, np.pi / 3, 0.25) for eps in EPS]
    assert 0.8 <= order(errs) <= 1.25, errs
    assert errs[0] < 5 * EPS[0], errs


def test_linear_alpha3_equals_all_e():
    # docs/notes/thesis-check.md §2.3: at alpha = 3 the linearized rates (79), (88), (89) are the all-e rates
    # exactly, for any e; the all-e RK6 slow solution is accurate to < 1e-9 (averaged.py).
    f0, h0, k0 = 0.9, 0.3 * np.cos(1.0), 0.3 * np.sin(1.0)
    eta, zeta = np.cos(0.6), np.sin(0.6)
    phit = np.linspace(0.0, 0.4, 9)
    f, h, k, _I, _esc = L.slow_linear(3.0, eta, zeta, f0, h0, k0, phit)
    s = slow_solution_ecc(3.0, eta, zeta, f0, h0, k0, phit)
    for a, b in ((f, s.f), (h, s.ec), (k, s.es)):
        assert np.max(np.abs(a - b)) < 1e-8


@pytest.mark.parametrize("fn", [L.arc_linear, L.arc_second])
def test_alpha2_limit(fn):
    # one formula for all alpha (g(x) = -log1p(-x)/x, g(0) = 1): the alpha = 2 branch is the
    # alpha -> 2 limit, the difference is O(|alpha - 2|) with an O(1) coefficient and no
    # cancellation blow-up even at |alpha - 2| = 1e-12.
    d = Direction.from_angles(45.0)
    u0, du0, k0 = state_from_elements(1.0, 0.02, 1.0)
    phi = np.linspace(0.0, 30.0, 61)
    ref = fn(2.0, 0.01, d.eta, d.zeta, u0, du0, k0, phi, time=False)
    for da in (1e-12, 1e-8, 1e-5):
        for a in (2.0 - da, 2.0 + da):
            s = fn(a, 0.01, d.eta, d.zeta, u0, du0, k0, phi, time=False)
            for x, y in ((s.u, ref.u), (s.du, ref.du), (s.k, ref.k)):
                assert np.max(np.abs(x - y)) < 10 * da + 1e-14


def test_escape_flag():
    # alpha < 2, eta > 0: linearized f reaches 0 at x = 2(2-alpha) eta f0^(alpha-2) phit = 1
    # (eq. 80), i.e. phit = 0.25 for alpha = 0, eta = 1, f0 = 1
    phi = np.array([0.0, 24.0, 26.0])          # eps = 0.01: phit = 0, 0.24, 0.26
    s = L.arc_linear(0.0, 0.01, 1.0, 0.0, 1.0, 0.0, 1.0, phi, time=False)
    assert list(np.asarray(s.escape)) == [False, False, True]


VALS = np.array([0.01, 0.8, 0.6, 1.05, 0.02, 1.0, 25.0])   # eps, eta, zeta, u0, du0, k0, phi


@pytest.mark.parametrize("alpha", [0.7, 2.0, 2.6])
@pytest.mark.parametrize("fn", [L.arc_linear, L.arc_second])
def test_casadi_matches_numpy_and_fd(alpha, fn):
    # one formula, two backends: SX evaluation equals numpy to rounding (1e-12), and the
    # exact CasADi Jacobian matches central differences (h = 1e-6: truncation ~h^2*|f'''|
    # ~1e-10, rounding ~1e-16/h ~1e-10; measured 2e-10..1e-9 relative). time=False: the
    # symbolic time path is in averaged/timing (not this module).
    x = ca.SX.sym("x", 7)
    s = fn(alpha, *[x[i] for i in range(7)], time=False)
    out = ca.vertcat(s.u, s.du, s.k)
    F = ca.Function("F", [x], [out, ca.jacobian(out, x)])
    val, jac = (np.array(v) for v in F(VALS))
    sn = fn(alpha, *VALS, time=False)
    num = lambda v: np.array([getattr(fn(alpha, *v, time=False), n) for n in ("u", "du", "k")], float)
    assert np.max(np.abs(val.ravel() - num(VALS))) < 1e-12
    h = 1e-6
    fd = np.column_stack([(num(VALS + h * np.eye(7)[i]) - num(VALS - h * np.eye(7)[i])) / (2 * h)
                          for i in range(7)])
    assert np.max(np.abs(jac - fd) / (1 + np.abs(fd))) < 1e-8
    assert np.isfinite(sn.u)


@pytest.mark.parametrize("alpha", [0.0, 0.7, 1.75, 2.0, 2.6])
@pytest.mark.parametrize("angle", [45.0, -30.0])
def test_closed_slow_times_vs_all_e(alpha, angle):
    # linear.slow_times_closed: T0 and tau1 in closed form in the clock I. At e0 = 0 the linearized
    # f is the all-e f, so T0 and tau1 equal the all-e RK6 integrals (n_steps = 200: 1e-14) exactly:
    # measured 6e-14; tolerance 1e-11. At e0 > 0 the e0^2 terms leave O(e0^4): halving e0 divides the
    # T0 difference by 16 (measured 16.2-16.4), while the e^0 T0 (e2_terms=False, docs/notes/thesis-check.md §6.2's
    # "linearized T0") leaves O(e0^2) (ratio 4.05-4.08) and is 37-64x larger at e0 = 0.1.
    # alpha = 1.75 is the removable 0/0 of the divided difference (4 alpha - 7 = 0).
    eta, zeta = np.cos(np.radians(angle)), np.sin(np.radians(angle))
    phit = np.linspace(0.0, 0.2 if alpha == 0.0 else 0.3, 31)
    d, d0 = {}, {}
    for e0 in (0.0, 0.05, 0.1):
        f0, h0, k0 = 1.0, e0 * np.cos(0.7), e0 * np.sin(0.7)
        I, _x = L.slow_clock(alpha, eta, f0, phit)
        T0, tau1 = L.slow_times_closed(alpha, eta, zeta, f0, h0, k0, I)
        T00, _ = L.slow_times_closed(alpha, eta, zeta, f0, h0, k0, I, e2_terms=False)
        s = slow_solution_ecc(alpha, eta, zeta, f0, h0, k0, phit, n_steps=200)
        d[e0], d0[e0] = np.abs(T0 - s.T0).max(), np.abs(T00 - s.T0).max()
        if e0 == 0.0:
            assert d[e0] < 1e-11 and np.abs(tau1 - s.tau1).max() < 1e-11
    assert 12 < d[0.1] / d[0.05] < 20, d
    assert 3.2 < d0[0.1] / d0[0.05] < 5, d0
    assert d0[0.1] > 15 * d[0.1], (d0, d)


def _t_err(alpha, angle, e0, eps, **kw):
    u0, du0, k0 = state_from_elements(1.0, e0, np.pi / 3)
    d = Direction.from_angles(angle)
    pe = 0.25 / eps
    phi = np.linspace(0.0, pe, int(4 * pe) + 2)
    tr = propagate(single_arc(alpha, eps, d, State(u0, du0, k0), pe), phi=phi)
    return {m: float(np.max(np.abs(L.arc_linear(alpha, eps, d.eta, d.zeta, u0, du0, k0, phi, time=m).t - tr.t)))
            for m in ("closed", "all-e")}


def test_closed_time_vs_numeric():
    # time='closed' (the default of linear and non-hybrid second) against the numeric propagator:
    # at e0 = 2 eps it equals the all-e time up to the O(e0^4/eps) = O(eps^3) remainder (measured
    # difference 1.2e-6 on an error of 0.0156; bound 3e-4 of it); at e0 = 0.1, eps = 0.0025 (100 revs) it is within 1.5x of
    # the all-e time (measured 0.167 vs 0.123 T1; the e^0 T0 gives 2.6 T1, docs/notes/thesis-check.md §6.2),
    # because the O(e) terms of the first-order time dominate both.
    eps = 0.0025
    a = _t_err(1.4, 45.0, 2 * eps, eps)
    assert abs(a["closed"] - a["all-e"]) < 3e-4 * a["all-e"], a
    b = _t_err(1.4, 45.0, 0.1, eps)
    assert b["closed"] < 1.5 * b["all-e"] and b["closed"] < 0.25, b


@pytest.mark.parametrize("fn", [L.arc_linear, L.arc_second])
def test_casadi_closed_time(fn):
    # The closed-form time evaluates on CasADi symbols: t equals numpy to 1e-10 relative (t ~ 25)
    # and its jacobian matches central differences (h = 1e-6; measured 2e-9 relative): 1e-7.
    x = ca.SX.sym("x", 7)
    s = fn(2.6, *[x[i] for i in range(7)])
    F = ca.Function("F", [x], [s.t, ca.jacobian(s.t, x)])
    val, jac = (np.array(v) for v in F(VALS))
    num = lambda v: float(fn(2.6, *v).t)
    assert abs(val.item() - num(VALS)) < 1e-10 * abs(num(VALS))
    fd = np.array([(num(VALS + 1e-6 * e) - num(VALS - 1e-6 * e)) / 2e-6 for e in np.eye(7)])
    assert np.max(np.abs(jac.ravel() - fd) / (1 + np.abs(fd))) < 1e-7
