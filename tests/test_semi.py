"""--method semi (second-order averaging for all e, issue 10) against the numeric propagator:
orders in r (2) and in absolute time (1) at finite e0, the tables against the spectral
reference, e0 = 0 exactly, agreement with the corrected second approximation at e0 = O(eps),
the CasADi path (values, jacobian, hessian), escape flags and multi-arc propagation."""
import casadi as ca
import numpy as np
import pytest

from astral import analytic
from astral.analytic import linear as L
from astral.analytic import semi as S
from astral.analytic import semi_tables as ST
from astral.core.elements import state_from_elements
from astral.problem import Arc, Direction, Problem, State, single_arc
from astral.propagate.numeric import propagate

EPS = np.array((0.00125, 0.0025, 0.005, 0.01))


def run(alpha, eps, angle, e0, tau, w0=np.pi / 3, per_rad=8):
    u0, du0, k0 = state_from_elements(1.0, e0, w0)
    d = Direction.from_angles(angle)
    pe = tau / eps
    phi = np.linspace(0.0, pe, int(per_rad * pe) + 2)
    tr = propagate(single_arc(alpha, eps, d, State(u0, du0, k0), pe), phi=phi)
    return d, (u0, du0, k0), phi, tr


def errors(s, tr):
    """max over the arc of |dr|/r and of |dt| (pitfall 3 of the notes: never the end point)."""
    return float(np.max(np.abs(1.0 / s.u - tr.r) * tr.u)), float(np.max(np.abs(s.t - tr.t)))


def order(eps, errs):
    return np.polyfit(np.log(eps), np.log(errs), 1)[0]


def fitted(alpha, e0, angle, tau, eps_list, order_=2, per_rad=8):
    """(r order, t order, r errors, t errors) of arc_semi at order_ against the numeric propagator."""
    er, et = [], []
    for eps in eps_list:
        d, st, phi, tr = run(alpha, eps, angle, e0, tau, per_rad=per_rad)
        r_err, t_err = errors(S.arc_semi(alpha, eps, d.eta, d.zeta, *st, phi, order=order_), tr)
        er.append(r_err), et.append(t_err)
    return order(eps_list, er), order(eps_list, et), np.array(er), np.array(et)


# Measured (fit over eps = 0.00125..0.01, max over the arc, 8 points per radian):
# (alpha, e0, angle): r order, max err_r/eps^2, t order, max err_t/eps
#   alpha 0.7 (tau = 0.15: prograde thrust at alpha < 1 nears the analytic escape, r -> 3.3 at
#   e0 = 0.5; notes §3 cap arcs below the escape too): r 1.90-2.05, C_r 12.0-85.0; t 0.86-1.17, C_t 1.3-15
#   alpha 1.4 (tau = 0.3): r 1.97-2.03, C_r 2.2-16.1; t 0.99-1.39, C_t 0.5-14.2
#   alpha 2.6 (tau = 0.3): r 2.00-2.01, C_r 6.0-23.3; t 1.04-1.10, C_t 2.6-25.7
# Asserted: 1.8 <= r order <= 2.3, 0.8 <= t order <= 1.5, coefficients <= 1.5x the measured maximum
# per alpha (the order is the claim; the coefficient keeps a constant-factor regression visible).
C_MAX = {0.7: (130.0, 23.0), 1.4: (25.0, 22.0), 2.6: (35.0, 40.0)}


@pytest.mark.parametrize("alpha", [0.7, 1.4, 2.6])
@pytest.mark.parametrize("e0", [0.1, 0.3, 0.5])
@pytest.mark.parametrize("angle", [0.0, 35.0])
def test_orders_in_r_and_time(alpha, e0, angle):
    o_r, o_t, er, et = fitted(alpha, e0, angle, 0.15 if alpha < 1.0 else 0.3, EPS)
    assert 1.8 <= o_r <= 2.3, (o_r, er)
    assert 0.8 <= o_t <= 1.5, (o_t, et)
    cr, ct = C_MAX[alpha]
    assert max(er / EPS ** 2) <= cr, er
    assert max(et / EPS) <= ct, et


@pytest.mark.parametrize("order", [2, 3])
def test_arc_starts_exactly_at_the_state(order):
    # contract: u, du, k at phi = 0 are the arc-start state (the fixed point's residual, measured
    # 5e-4..1.3e-3 in u at eps = 0.05 after two iterations, is carried as an offset); t(0) = 0
    u0, du0, k0 = state_from_elements(1.1, 0.6, 0.7)
    s = S.arc_semi(1.4, 0.05, np.cos(0.6), np.sin(0.6), u0, du0, k0, 0.0, order=order)
    np.testing.assert_allclose([s.u, s.du, s.k, s.t], [u0, du0, k0, 0.0], rtol=0, atol=1e-14)


def test_e0_zero_exactly():
    # e0 = 0: exp(i w) is undefined but the tables are series in z = rho exp(i theta) (smooth);
    # same orders as above (measured r 1.98, t 0.94 at alpha 1.4, 35 deg) and continuous in e0:
    # e0 = 1e-9 moves u and t by O(1e-9) (measured 1.0e-9 and 4.4e-9).
    er, et = [], []
    for eps in EPS:
        d, st, phi, tr = run(1.4, eps, 35.0, 0.0, 0.3)
        s = S.arc_semi(1.4, eps, d.eta, d.zeta, *st, phi)
        assert np.all(np.isfinite(s.u)) and np.all(np.isfinite(s.t))
        r_err, t_err = errors(s, tr)
        er.append(r_err), et.append(t_err)
    assert 1.8 <= order(EPS, er) <= 2.3 and 0.8 <= order(EPS, et) <= 1.5, (er, et)
    d = Direction.from_angles(35.0)
    phi = np.linspace(0.0, 30.0, 50)
    a = S.arc_semi(1.4, 0.01, d.eta, d.zeta, 1.0, 0.0, 1.0, phi)
    b = S.arc_semi(1.4, 0.01, d.eta, d.zeta, *state_from_elements(1.0, 1e-9, 0.7), phi)
    assert np.max(np.abs(a.u - b.u)) < 1e-8 and np.max(np.abs(a.t - b.t)) < 1e-8


@pytest.mark.parametrize("alpha", [0.7, 2.6])
def test_tables_equal_the_spectral_scheme(alpha):
    # notes §6: the tables reproduce the spectral averages and periodic parts. At random mean
    # elements (e <= 0.85), rates to 1e-9 relative, w1 and v1 to 1e-7 of their scale (measured
    # fit residuals 1e-12 .. 2e-12 at the nodes; 32 harmonics truncate w1 at ~1e-7 near e = 0.9).
    rng = np.random.default_rng(7)
    n = 40
    f = rng.uniform(0.3, 2.0, n)
    e = rng.uniform(0.0, 0.85, n)
    w = rng.uniform(-np.pi, np.pi, n)
    ec, es = e * np.cos(w), e * np.sin(w)
    b = np.radians(rng.uniform(-60, 60, n))
    eta, zeta = np.cos(b), np.sin(b)
    phi = rng.uniform(0, 50, n)
    eps = 0.01
    tab, spec = S.TableProvider(alpha), ST.Spectral(alpha, 256)
    for x, y in zip(tab.rates(eps, eta, zeta, f, ec, es), spec.rates(eps, eta, zeta, f, ec, es)):
        np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-9 * np.max(np.abs(y)))
    (w1, v0, v1), (w1s, v0s, v1s) = (p.periodic(eps, eta, zeta, f, ec, es, phi) for p in (tab, spec))
    for x, y in list(zip(w1, w1s)) + [(v0, v0s), (v1, v1s)]:
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-7 * max(1.0, np.max(np.abs(y))))


def test_error_ratio_tables_over_spectral():
    # The shipped form and the slow spectral reference (N = 128) have the same errors
    # (notes §6: ratio 1.000 in r, 0.99-1.01 in t); asserted 0.97..1.03 (measured 1.00).
    d, st, phi, tr = run(1.4, 0.005, 35.0, 0.5, 0.3, per_rad=1)
    a = errors(S.arc_semi(1.4, 0.005, d.eta, d.zeta, *st, phi), tr)
    b = errors(S.arc_semi(1.4, 0.005, d.eta, d.zeta, *st, phi, provider=ST.Spectral(1.4, 128)), tr)
    assert 0.97 <= a[0] / b[0] <= 1.03 and 0.97 <= a[1] / b[1] <= 1.03, (a, b)


def test_slow_steps_converged():
    # default steps (3 at tau = 0.3) against 16: the change is < 1 % of the method error in r
    # and in t (measured 1.0e-7 and 2.4e-6 of it at alpha 2.6, e0 = 0.5, eps = 0.0025).
    d, st, phi, tr = run(2.6, 0.0025, 0.0, 0.5, 0.3, per_rad=2)
    s4 = S.arc_semi(2.6, 0.0025, d.eta, d.zeta, *st, phi)     # 3 steps
    s16 = S.arc_semi(2.6, 0.0025, d.eta, d.zeta, *st, phi, n_steps=16)
    er, et = errors(s16, tr)
    assert np.max(np.abs(s4.u - s16.u) / s16.u) < 0.01 * er
    assert np.max(np.abs(s4.t - s16.t)) < 0.01 * et


@pytest.mark.parametrize("alpha,eps,tau,e0", [(0.0, 0.005, 0.19, 0.0), (0.0, 0.005, 0.22, 0.0),
                                              (0.7, 0.005, 0.34, 0.0), (1.0, 0.01, 0.4, 0.3)])
def test_slow_steps_follow_the_arc(alpha, eps, tau, e0):
    # toward the escape the local thrust/gravity ratio grows by s = 4-8.5 along the arc: the tau
    # rule's steps alone (2-4) are off 128 steps by 0.11-1.1 of the method error 120 eps^3
    # (measured 1.7e-6 .. 2.8e-5), the default rule (slow_steps, S_FREE) by 0.02-0.9 % of it
    u0, du0, k0 = state_from_elements(1.0, e0, 0.3)
    phi = np.array([tau / eps])
    ref = S.arc_semi(alpha, eps, 1.0, 0.0, u0, du0, k0, phi, n_steps=128, order=3)

    def off(n):
        a = S.arc_semi(alpha, eps, 1.0, 0.0, u0, du0, k0, phi, n_steps=n, order=3)
        return max(abs(a.u[0] / ref.u[0] - 1.0), abs(a.t[0] / ref.t[0] - 1.0))
    bound = 120.0 * eps ** 3
    assert (ref.f[0] / k0) ** (alpha - 2.0) > 4.0                           # the ratio grew by s > 4
    assert off(S.slow_steps(alpha, eps, phi)) > 0.1 * bound                # the tau rule alone
    assert off(None) < 0.01 * bound


@pytest.mark.parametrize("alpha,angle", [(1.4, 0.0), (2.6, 45.0)])
def test_agrees_with_second_at_small_e(alpha, angle):
    # e0 = 2 eps: the corrected second approximation is O(eps^2) in r there (tests/test_second.py),
    # so semi - second = O(eps^2): fitted order of max |d r|/r measured 1.98-1.99, coefficient
    # 23.7 (alpha 1.4) and 3.5 (alpha 2.6); asserted order >= 1.8 and difference <= 40 eps^2.
    eps_list = np.array((0.005, 0.01, 0.02))
    diff = []
    for eps in eps_list:
        d = Direction.from_angles(angle)
        u0, du0, k0 = state_from_elements(1.0, 2 * eps, np.pi / 3)
        phi = np.linspace(0.0, 0.25 / eps, 200)
        a = S.arc_semi(alpha, eps, d.eta, d.zeta, u0, du0, k0, phi)
        b = L.arc_second(alpha, eps, d.eta, d.zeta, u0, du0, k0, phi, hybrid=analytic.use_hybrid(2 * eps, eps))
        diff.append(float(np.max(np.abs(a.u - b.u) / a.u)))
    assert order(eps_list, diff) >= 1.8, diff
    assert max(np.array(diff) / eps_list ** 2) <= 40.0, diff


def _casadi_endpoint(alpha, order=2):
    x = ca.SX.sym("x", 7)   # eps, eta, zeta, u0, du0, k0, phi
    s = S.arc_semi(alpha, *(x[i] for i in range(7)), n_steps=3, order=order)
    out = ca.vertcat(s.u, s.du, s.k, s.t)
    return x, s, out


#: (eps, eta, zeta, u0, du0, k0, phi): an eccentric start and e0 = 0 exactly
CASADI_POINTS = (np.array([0.01, 0.8, 0.6, 1.3, 0.2, 1.0, 20.0]), np.array([0.01, 0.8, 0.6, 1.0, 0.0, 1.0, 20.0]))


def _check_values_and_jacobian(alpha, order, x, out):
    """CasADi values equal numpy to 1e-12 and the jacobian equals central differences of numpy
    (step 1e-6: truncation ~1e-10, rounding ~1e-9 relative) at CASADI_POINTS; -> the numpy function."""
    F = ca.Function("F", [x], [out, ca.jacobian(out, x)])

    def num(v):
        r = S.arc_semi(alpha, *v, n_steps=3, order=order)
        return np.array([r.u, r.du, r.k, r.t], float).ravel()
    for v in CASADI_POINTS:
        val, jac = (np.array(w) for w in F(v))
        np.testing.assert_allclose(val.ravel(), num(v), rtol=1e-12, atol=1e-12)
        fd = np.array([(num(v + dv) - num(v - dv)) / 2e-6 for dv in np.eye(7) * 1e-6]).T
        np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("alpha", [1.4, 2.6])
def test_casadi_matches_numpy_and_fd(alpha):
    # Values equal numpy to 1e-12 (measured 2e-15); the jacobian equals central differences of
    # numpy (step 1e-6: truncation ~1e-10, rounding ~1e-9 relative; measured 3e-8), also at e0 = 0
    # exactly (the z-series are polynomials in (ec, es): no 0/0); the hessian of k is finite there
    # and equals differences of the jacobian. Graph size with 3 slow steps (measured at alpha 1.4 and
    # 2.6: 30.1k instructions for k, 44.9k for (u, du, k, t), 534k for the hessian of k) bounded by 1.5x.
    x, s, out = _casadi_endpoint(alpha)
    Hk = ca.Function("H", [x], [ca.hessian(s.k, x)[0]])
    Jk = ca.Function("J", [x], [ca.jacobian(s.k, x)])
    assert ca.Function("k", [x], [s.k]).n_instructions() < 44000
    assert ca.Function("a", [x], [out]).n_instructions() < 60000
    _check_values_and_jacobian(alpha, 2, x, out)
    for v in CASADI_POINTS:
        H = np.array(Hk(v))
        fdH = np.array([(np.array(Jk(v + dv)) - np.array(Jk(v - dv))).ravel() / 2e-6 for dv in np.eye(7) * 1e-6])
        assert np.all(np.isfinite(H))
        np.testing.assert_allclose(H, fdH, rtol=1e-5, atol=1e-5 * np.max(np.abs(H)))


def test_endpoint_function():
    # the ready-made casadi.Function for the optimizer equals the numpy kernel (1e-12)
    F = S.endpoint_function(1.4, n_steps=3)
    v = (0.01, 0.8, 0.6, 1.3, 0.2, 1.0, 20.0)
    r = S.arc_semi(1.4, *v, n_steps=3)
    np.testing.assert_allclose([float(o) for o in F(*v)], [r.u, r.du, r.k, r.t], rtol=1e-12)


def test_escape_flags():
    # alpha = 0 prograde from a circle: the averaged f reaches 0 near tau = 0.25 (thesis-check
    # 2.3): flagged after, never well before (f < F_STOP f0 is reached slightly earlier);
    # e0 = 0.95 is outside the table domain (e <= 0.9): flagged at once, no extrapolation.
    eps = 0.01
    phi = np.linspace(0.0, 0.4 / eps, 81)
    s = S.arc_semi(0.0, eps, 1.0, 0.0, 1.0, 0.0, 1.0, phi)
    assert not s.escape[phi * eps < 0.2].any() and s.escape[phi * eps > 0.26].all()
    u0, du0, k0 = state_from_elements(1.0, 0.95, 0.0)
    assert S.arc_semi(1.4, eps, 1.0, 0.0, u0, du0, k0, np.array([0.0, 10.0])).escape.all()


def test_multi_arc_with_coast_through_the_dispatcher():
    # thrust (30 deg) - coast - thrust (-20 deg), e0 = 0.2, alpha 1.4, eps = 0.005, via
    # analytic.propagate: every arc restarts from the previous end state (phi, omega shifted).
    # Measured max |dr|/r = 6.8e-5, |dt| = 8.2e-4 (first: 2.0e-2, 0.25; second: 1.2e-2, 0.36);
    # asserted 2x.
    u0, du0, k0 = state_from_elements(1.0, 0.2, 0.5)
    arcs = (Arc(20.0, Direction.from_angles(30.0)), Arc(5.0, None), Arc(25.0, Direction.from_angles(-20.0)))
    prob = Problem(alpha=1.4, eps=0.005, arcs=arcs, initial=State(u0, du0, k0), phi_end=50.0)
    phi = np.linspace(0.0, 50.0, 401)
    num = propagate(prob, phi=phi)
    tr = analytic.propagate(prob, phi=phi, method="semi")
    assert tr.method == "semi" and tr.status == "ok" and tr.valid.all()
    assert np.max(np.abs(tr.r - num.r) / num.r) < 1.4e-4
    assert np.max(np.abs(tr.t - num.t)) < 1.7e-3
    # semi3 (third order) through the same chaining: measured 7.2e-7 in r, 2.7e-5 in t; asserted 2x
    tr3 = analytic.propagate(prob, phi=phi, method="semi3")
    assert tr3.method == "semi3" and tr3.status == "ok" and tr3.valid.all()
    assert np.max(np.abs(tr3.r - num.r) / num.r) < 1.5e-6
    assert np.max(np.abs(tr3.t - num.t)) < 5.5e-5


def test_default_method_is_semi3():
    """The default is the most accurate method (contract): third-order averaging inside the
    table domain (its errors are one order below semi's: tests above), second beyond it."""
    u0, du0, k0 = state_from_elements(1.0, 0.1, 0.0)
    prob = single_arc(1.4, 0.01, Direction.from_angles(0.0), State(u0, du0, k0), 10.0)
    assert analytic.default_method(prob) == "semi3"
    assert {"semi", "semi3"} <= set(analytic.METHODS)
    u0, du0, k0 = state_from_elements(1.0, 0.95, 0.0)
    assert analytic.default_method(single_arc(1.4, 0.01, Direction.from_angles(0.0), State(u0, du0, k0), 1.0)) == "second"


# Third order (order=3: w2, G3, H2, v2), eps = 0.00625, 0.0125, 0.025, 4 points per radian.
# Measured: (alpha, e0, angle, tau): r order, max err_r/eps^3, t order, max err_t/eps^2
#   (1.4, 0.1, 30, 0.5): 3.05, 40.9, 1.99, 30.0      (2.6, 0.5, 0, 0.3): 3.14, 76.2, 2.56, 126
#   (0.7, 0.3, 35, 0.15): 2.94, 111, 2.00, 25.3      (1.4, 0.5, 35, 0.3): 2.89, 80.3, 2.47, 108
#   (alpha 2, e0 = 0, 0 deg: r 4.0, t 2.9 -- better than the order, not used as a bound)
# Asserted: 2.7 <= r order <= 3.5, 1.8 <= t order <= 2.8, coefficients <= 1.5x measured.
ORDER3 = [(1.4, 0.1, 30.0, 0.5, 61.0, 45.0), (2.6, 0.5, 0.0, 0.3, 115.0, 190.0),
          (0.7, 0.3, 35.0, 0.15, 166.0, 38.0), (1.4, 0.5, 35.0, 0.3, 120.0, 162.0)]


@pytest.mark.parametrize("alpha,e0,angle,tau,cr,ct", ORDER3)
def test_third_order_orders(alpha, e0, angle, tau, cr, ct):
    E3 = np.array((0.00625, 0.0125, 0.025))
    o_r, o_t, er, et = fitted(alpha, e0, angle, tau, E3, order_=3, per_rad=4)
    assert 2.7 <= o_r <= 3.5, er
    assert 1.8 <= o_t <= 2.8, et
    assert max(er / E3 ** 3) <= cr and max(et / E3 ** 2) <= ct, (er, et)


# Issue 10's target grid for the default method (semi3): e0 = 0.1, 0.3, 0.5 x alpha 0.7, 1.4, 2.6
# x thrust angle 0 and 35 deg (a radial component), tau and eps as above. Measured (r order, t order;
# max err_r/eps^3, max err_t/eps^2 per alpha): alpha 0.7: r 2.33-2.99, t 1.62-3.27, C_r <= 468,
# C_t <= 129 (e0 = 0.5 near the escape: r -> 3.3, the order lowest there); alpha 1.4: r 2.85-2.92,
# t 2.15-2.49, 81, 108; alpha 2.6: r 3.06-3.14, t 2.42-2.73, 76, 126. The target is r order >= 1.8,
# absolute t order >= 0.9; asserted: 2.1 <= r order <= 3.5, 1.4 <= t order <= 3.5, coefficients
# <= 1.5x the measured maximum per alpha.
C3_MAX = {0.7: (703.0, 194.0), 1.4: (122.0, 162.0), 2.6: (115.0, 190.0)}


@pytest.mark.parametrize("alpha", [0.7, 1.4, 2.6])
@pytest.mark.parametrize("e0", [0.1, 0.3, 0.5])
@pytest.mark.parametrize("angle", [0.0, 35.0])
def test_third_order_orders_on_the_target_grid(alpha, e0, angle):
    E3 = np.array((0.00625, 0.0125, 0.025))
    o_r, o_t, er, et = fitted(alpha, e0, angle, 0.15 if alpha < 1.0 else 0.3, E3, order_=3, per_rad=4)
    assert 2.1 <= o_r <= 3.5, er
    assert 1.4 <= o_t <= 3.5, et
    cr, ct = C3_MAX[alpha]
    assert max(er / E3 ** 3) <= cr and max(et / E3 ** 2) <= ct, (er, et)


def test_third_order_tables_equal_spectral():
    # order-3 tables against the order-3 spectral provider at random mean elements (e <= 0.85):
    # rates to 1e-8 relative (the 45-degree complex step of D2F carries ~1e-12; fits 6e-9
    # absolute for G3), periodic parts to 1e-6 of max(1, |.|) (v2 fit 2.7e-5 absolute near
    # e = 0.9, multiplied by eps there).
    rng = np.random.default_rng(3)
    n = 30
    f, e, w = rng.uniform(0.5, 1.5, n), rng.uniform(0.0, 0.85, n), rng.uniform(-np.pi, np.pi, n)
    ec, es = e * np.cos(w), e * np.sin(w)
    b = np.radians(rng.uniform(-60, 60, n))
    eta, zeta, phi, eps = np.cos(b), np.sin(b), rng.uniform(0, 50, n), 0.02
    tab, spec = S.TableProvider(1.4, order=3), ST.Spectral(1.4, 256, order=3)
    for x, y in zip(tab.rates(eps, eta, zeta, f, ec, es), spec.rates(eps, eta, zeta, f, ec, es)):
        np.testing.assert_allclose(x, y, rtol=1e-8, atol=1e-8 * np.max(np.abs(y)))
    (w1, _v0, v1), (w1s, _v0s, v1s) = (p.periodic(eps, eta, zeta, f, ec, es, phi) for p in (tab, spec))
    for x, y in list(zip(w1, w1s)) + [(v1, v1s)]:
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-6 * max(1.0, np.max(np.abs(y))))


def test_third_order_casadi():
    # order 3 on CasADi symbols: values equal numpy to 1e-12, jacobian equals central differences
    # (as in the order-2 test), also at e0 = 0. Graph (measured, alpha 1.4, 3 steps): 77.9k
    # instructions for k, 115k for (u, du, k, t), 1.27M for the hessian of k: bounded by 1.5x.
    x, _s, out = _casadi_endpoint(1.4, order=3)
    assert ca.Function("a", [x], [out]).n_instructions() < 172000
    _check_values_and_jacobian(1.4, 3, x, out)


def test_validity_threshold():
    # semi is trusted (r and t) up to eps r^(2-alpha) = 0.05 (analytic/validity.py: measured
    # <= 3.5 % in r and 3.8 % in t there); alpha = 2 makes the local ratio eps everywhere
    for eps, valid in ((0.05, True), (0.06, False)):
        prob = single_arc(2.0, eps, Direction.from_angles(0.0), State(1.0, 0.0, 1.0), 0.3 / eps)
        tr = analytic.propagate(prob, points=50, method="semi")
        assert tr.valid.all() == valid and not [w for w in tr.warnings if "time of flight" in w]
        if not valid:
            assert any("exceeds 0.05 for --method semi" in w for w in tr.warnings)


@pytest.mark.parametrize("order", [2, 3])
def test_a_case_does_not_depend_on_its_block(order):
    """The numpy path gives every case the same bits in a small block of its own (16 copies) as
    inside a block of many (several CHUNKs, the one-thread BLAS limit on): a row must not depend
    on the cases evaluated with it. (Arrays under 8 elements take numpy's scalar loop tails,
    which may round the last bit differently; astral's rows come from >= 64-point arrays.)"""
    rng = np.random.default_rng(7)
    n = S.CHUNK + 3001                                  # two blocks, the second one partial
    e0, w0, b = rng.uniform(0, 0.5, n), rng.uniform(-np.pi, np.pi, n), rng.uniform(-1, 1, n)
    eps, phi = rng.uniform(0.005, 0.03, n), rng.uniform(0.5, 60.0, n)
    u0, du0, k0 = np.broadcast_arrays(*state_from_elements(1.0, e0, w0))
    args = (eps, np.cos(b), np.sin(b), u0, du0, k0, phi)
    big = S.arc_semi(1.4, *args, n_steps=4, order=order)
    for i in rng.choice(n, 12, replace=False):
        own = S.arc_semi(1.4, *(np.full(16, a[i]) for a in args), n_steps=4, order=order)
        for name in ("u", "du", "k", "t", "e"):
            assert np.all(getattr(own, name) == getattr(big, name)[i]), (name, i)


def test_heap_thresholds_taken_on_glibc():
    # astral.heap: semi's large stacks come from the heap, not fresh pages (the thresholds are
    # the measured fix of their page-fault cost); glibc must accept both settings
    import platform

    from astral.heap import keep_large_blocks
    if platform.libc_ver()[0] != "glibc":
        pytest.skip("mallopt is glibc's")
    assert keep_large_blocks() is True


def test_along_one_trajectory_per_row():
    """arc_semi(along=True): the points of each row on one trajectory (the grids' arc lengths),
    integrated point to point (one DOP853 step each) instead of N steps per point. Against a
    converged per-point solve (200 steps), e0 = 0.2, 31 lengths up to tau = 0.5: 4.7e-15 in u,
    9.8e-13 in t (measured; asserted 1e-12 and 1e-10); up to tau = 1: 1.6e-7 in u, where the
    optimizer's own per-point model (N_SEMI = 6 steps) is 1.6e-4 off -- along is never the
    worse of the two there (asserted per point, escaped points aside). Rows whose other
    arguments vary along the axis take the per-point solve (bit for bit)."""
    from astral.optimize.options import N_SEMI
    rng = np.random.default_rng(3)
    B, m = 40, 31
    for taumax in (0.5, 1.0):
        eps = rng.uniform(0.008, 0.04, (B, 1))
        ang = rng.uniform(-1.0, 1.0, (B, 1))
        phi = np.linspace(0.02, 1.0, m)[None, :] * taumax / eps
        args = (1.4, eps, np.cos(ang), np.sin(ang), 1.2, 0.0, 1.0, phi)
        a = S.arc_semi(*args, n_steps=N_SEMI, order=3, along=True)
        r = S.arc_semi(*args, n_steps=200, order=3)
        p = S.arc_semi(*args, n_steps=N_SEMI, order=3)
        ok = ~r.escape & ~a.escape
        assert ok.sum() > 0.5 * ok.size
        ea, ep = np.abs(a.u[ok] / r.u[ok] - 1.0), np.abs(p.u[ok] / r.u[ok] - 1.0)
        if taumax == 0.5:
            assert ea.max() < 1e-12 and np.max(np.abs(a.t[ok] - r.t[ok])) < 1e-10
        else:
            assert ea.max() < 1e-6 and np.all(ea <= ep + 1e-14)
    eps = np.full((3, 5), 0.02)
    eps[0, 2] = 0.03                                   # not one trajectory: the per-point solve
    phi = np.repeat(np.linspace(1.0, 10.0, 5)[None, :], 3, axis=0)
    x = S.arc_semi(1.4, eps, 1.0, 0.0, 1.0, 0.0, 1.0, phi, n_steps=N_SEMI, along=True)
    y = S.arc_semi(1.4, eps, 1.0, 0.0, 1.0, 0.0, 1.0, phi, n_steps=N_SEMI)
    assert np.array_equal(x.u, y.u) and np.array_equal(x.t, y.t)
