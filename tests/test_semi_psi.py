"""psi for all e (analytic.semi_psi, carried by arc_semi(psi=...)) against numeric integrations:
second order in eps on the equations it approximates (eq. (15c) with the in-plane eq. (16), the
thesis's decoupling), fitted orders bounded on both sides and error coefficients bounded; against
the full eq. (15) (the numeric propagator, the (dpsi/dphi)^2 coupling included) within the same
term plus the coupling's measured share; agreement with section VII's psi where e0 = O(eps); one
formula on numpy and CasADi."""
import numpy as np
import casadi as ca
import pytest
from scipy.integrate import solve_ivp

from astral.analytic import outofplane as O
from astral.analytic import semi as S
from astral.analytic import semi_tables as ST
from astral.core.elements import state_from_elements
from astral.problem import Direction, State, single_arc
from astral.propagate.numeric import propagate

EPS = (0.0025, 0.005, 0.01)
EPS_ORDER = (0.00125,) + EPS           # alpha = 0.7 reaches its asymptotic order below eps = 0.005
TAU = 0.3                              # fixed slow time eps phi


def decoupled(alpha, eps, d, y0, phi):
    """eq. (15) without the (dpsi/dphi)^2 term of (15a) (eq. (16) + (15c)), DOP853 at 1e-12."""
    def f(_p, y):
        u, du, k, _t, psi, dpsi = y
        a = eps * u ** alpha
        return [du, k - u - a * k / (u * u) * (d.zeta + d.eta * du / u), -2 * a * d.eta * k * k / u ** 3,
                k ** 0.5 / u ** 2, dpsi, -psi + a * k / u ** 3 * (d.xi - d.eta * dpsi)]
    return solve_ivp(f, (0.0, phi[-1]), y0, t_eval=phi, method="DOP853", rtol=1e-12, atol=1e-14).y


def case(alpha, eps, e0, d):
    u0, du0, k0 = state_from_elements(1.0, e0, np.pi / 3)
    phi = np.linspace(0.0, TAU / eps, int(8 * TAU / eps) + 2)
    psi0, dpsi0 = 0.3 * eps, 0.2 * eps
    s = S.arc_semi(alpha, eps, d.eta, d.zeta, u0, du0, k0, phi, psi=(d.xi, psi0, dpsi0))
    return s, (u0, du0, k0, 0.0, psi0, dpsi0), phi


def order(errs, eps=EPS):
    return np.polyfit(np.log(eps), np.log(errs), 1)[0]


# (alpha, e0, (angle, elevation) [deg]): radial components of both signs, non-integer alpha.
# Measured (eps 0.00125-0.01, tau = 0.3, max over the arc): orders 1.75-2.00, err/eps^2 0.4-6.1;
# the two alpha = 0.7 rows are the low end (1.75 / 1.78, coefficients 6.1 / 3.0)
CASES = [(1.4, 0.1, (-45.0, 30.0)), (1.4, 0.3, (30.0, 20.0)), (1.4, 0.5, (-45.0, 30.0)),
         (2.6, 0.5, (30.0, 20.0)), (0.7, 0.1, (30.0, 20.0)), (0.7, 0.3, (30.0, 20.0))]


@pytest.mark.parametrize("alpha,e0,angles", CASES)
def test_psi_is_second_order_for_every_e(alpha, e0, angles):
    d = Direction.from_angles(*angles)
    errs, derrs = [], []
    for eps in EPS_ORDER:
        s, y0, phi = case(alpha, eps, e0, d)
        y = decoupled(alpha, eps, d, y0, phi)
        errs.append(float(np.max(np.abs(s.psi - y[4]))))
        derrs.append(float(np.max(np.abs(s.dpsi - y[5]))))
    p = order(errs, EPS_ORDER)
    assert 1.65 <= p <= 2.4, (p, errs)
    assert max(e / eps ** 2 for e, eps in zip(errs, EPS_ORDER)) < 10.0, errs
    assert 1.65 <= order(derrs, EPS_ORDER) <= 2.4, derrs


@pytest.mark.parametrize("alpha,e0,angles", [CASES[1], CASES[2]])
def test_psi_against_the_full_equations(alpha, e0, angles):
    """The full eq. (15) adds the (dpsi/dphi)^2 coupling that section VII (and semi_psi) neglect:
    measured, it adds at most 8.2 amp^3 to the psi error (amp = max|psi|; every row of the grid
    above: 0.3-8.2), which does not shrink with eps. Asserted: err <= 10 eps^2 + 10 amp^3, and
    the new psi beats section VII's (outofplane.psi) by at least 5x at these e0 (measured
    8-16x at eps = 0.0025)."""
    d = Direction.from_angles(*angles)
    for eps in EPS:
        s, y0, phi = case(alpha, eps, e0, d)
        tr = propagate(single_arc(alpha, eps, d, State(*y0), phi[-1]), phi=phi, rtol=1e-12, atol=1e-13)
        n = len(tr.psi)
        err = float(np.max(np.abs(s.psi[:n] - tr.psi)))
        amp = float(np.max(np.abs(tr.psi)))
        assert err <= 10 * eps ** 2 + 10 * amp ** 3, (eps, err, amp)
        old = O.psi(alpha, eps, d.eta, d.zeta, d.xi, *y0[:3], y0[4], y0[5], phi[:n])
        assert float(np.max(np.abs(old.psi - tr.psi))) > 5 * err


def test_small_e_agrees_with_section_seven():
    """e0 = O(eps): section VII with the U1 forcing is second order there (test_outofplane), so
    the two must agree to O(eps^2): measured difference order 1.9-2.0."""
    d = Direction.from_angles(30.0, 20.0)
    diffs = []
    for eps in EPS:
        u0, du0, k0 = state_from_elements(1.0, 2.0 * eps, np.pi / 3)
        phi = np.linspace(0.0, 0.25 / eps, 200)
        s = S.arc_semi(1.4, eps, d.eta, d.zeta, u0, du0, k0, phi, psi=(d.xi, 0.0, 0.0))
        o = O.psi(1.4, eps, d.eta, d.zeta, d.xi, u0, du0, k0, 0.0, 0.0, phi)
        diffs.append(float(np.max(np.abs(s.psi - o.psi))))
    assert 1.7 <= order(diffs) <= 2.4, diffs


def test_psi_starts_exactly_and_leaves_the_plane_alone():
    """psi, dpsi at phi = 0 are the initial values (the fixed point's residual is carried), and
    asking for psi does not change the in-plane solution by a bit."""
    d = Direction.from_angles(20.0, 25.0)
    u0, du0, k0 = state_from_elements(1.05, 0.3, 0.4)
    phi = np.array([0.0, 3.0, 40.0])
    a = S.arc_semi(1.4, 0.02, d.eta, d.zeta, u0, du0, k0, phi, order=3, psi=(d.xi, 0.01, -0.004))
    b = S.arc_semi(1.4, 0.02, d.eta, d.zeta, u0, du0, k0, phi, order=3)
    assert a.psi[0] == pytest.approx(0.01, abs=1e-15) and a.dpsi[0] == pytest.approx(-0.004, abs=1e-15)
    for name in ("u", "du", "k", "t"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert b.psi is None
    with pytest.raises(ValueError, match="table provider"):
        S.arc_semi(1.4, 0.02, d.eta, d.zeta, u0, du0, k0, phi, psi=(d.xi, 0.0, 0.0), provider=ST.Spectral(1.4))


def test_psi_casadi_matches_numpy(backends_agree):
    """One formula, two backends: values to rounding, the Jacobian against central differences
    (h = 1e-6: measured 3.8e-10 relative)."""
    def num(v):
        s = S.arc_semi(1.4, *v[:6], v[9], n_steps=4, psi=(v[6], v[7], v[8]))
        return np.array([s.psi, s.dpsi, s.u], float).ravel()

    def build(x):
        s = S.arc_semi(1.4, *[x[i] for i in range(6)], x[9], n_steps=4, psi=(x[6], x[7], x[8]))
        return ca.vertcat(s.psi, s.dpsi, s.u)
    backends_agree(build, num, [0.01, 0.8, 0.5, 1.1, 0.05, 1.0, 0.33, 0.003, 0.001, 20.0])
