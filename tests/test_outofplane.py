"""psi (thesis section VII) against the numeric propagator, which integrates eq. (15c) with
the psi coupling: O(eps^2) absolute error for e0 = O(eps), the U1 forcing it needs, the
secular growth when e is not small, the domain check and the CasADi path."""
import numpy as np
import casadi as ca
import pytest

from astral.analytic import outofplane as O
from astral.core.elements import state_from_elements
from astral.propagate.numeric import propagate
from astral.problem import Direction, State, single_arc

EPS = (0.005, 0.01, 0.02)
D = Direction.from_angles(30.0, 20.0)     # xi = sin 20 deg


def run(alpha, eps, e0, psi0=0.0, dpsi0=0.0, phit_end=0.25, **kw):
    u0, du0, k0 = state_from_elements(1.0, e0, np.pi / 3)
    pe = phit_end / eps
    phi = np.linspace(0.0, pe, int(16 * pe) + 2)
    tr = propagate(single_arc(alpha, eps, D, State(u0, du0, k0, 0.0, psi0, dpsi0), pe), phi=phi)
    s = O.psi(alpha, eps, D.eta, D.zeta, D.xi, u0, du0, k0, psi0, dpsi0, phi, **kw)
    return s, tr, (u0, du0, k0)


def order(errs):
    return np.polyfit(np.log(EPS), np.log(errs), 1)[0]


@pytest.mark.parametrize("alpha", [1.4, 2.0, 3.0])
@pytest.mark.parametrize("e0_over_eps,psi_ic", [(0.0, 0.0), (2.0, 1.0)])
def test_psi_second_order_small_e(alpha, e0_over_eps, psi_ic):
    # e0 = O(eps), psi0, dpsi0 = O(eps): psi = O(eps xi) and the neglected terms are O(eps^2)
    # (O(eps e A), second-order corrections to (116)). Measured: absolute order 1.94-2.16, error
    # 1e-5..2e-5 against max|psi| ~ 3.4e-3 at eps = 0.005. Asserted: order >= 1.8 and the
    # error below 2% of max|psi| (measured 0.3-0.7%).
    errs, amps = [], []
    for eps in EPS:
        s, tr, _ = run(alpha, eps, e0_over_eps * eps, 0.5 * eps * psi_ic, 0.3 * eps * psi_ic)
        errs.append(float(np.max(np.abs(s.psi - tr.psi))))
        amps.append(float(np.max(np.abs(tr.psi))))
        assert float(np.max(np.abs(s.dpsi - tr.dpsi))) < 0.05 * amps[-1]
    assert order(errs) >= 1.8, errs
    assert errs[0] < 0.02 * amps[0], (errs, amps)


def test_u1_forcing_is_needed():
    # (116) with the U0 harmonics only: at e0 = 0 the thrust-induced O(eps) eccentricity (U1)
    # forces psi resonantly and is missed, an O(eps) absolute error (measured order 1.05,
    # 19% of max|psi| at eps = 0.005) instead of O(eps^2).
    errs, amps = [], []
    for eps in EPS:
        s, tr, _ = run(1.4, eps, 0.0, u1_forcing=False)
        errs.append(float(np.max(np.abs(s.psi - tr.psi))))
        amps.append(float(np.max(np.abs(tr.psi))))
    assert order(errs) < 1.3, errs
    assert errs[0] > 0.1 * amps[0], (errs, amps)
    s2, tr2, _ = run(1.4, EPS[0], 0.0)
    assert float(np.max(np.abs(s2.psi - tr2.psi))) < errs[0] / 10


def test_growth_when_e_not_small():
    # section VII: with e = O(1) the out-of-plane torques do not cancel and psi grows secularly,
    # |A| ~ |xi (alpha-3)/2| e I (eq. 116). Truth at e0 = 0.2, eps = 0.005: max|psi| = 1.7e-2,
    # 5x the e0 = 0 value; the formula gets it to 5.5% (O(e^2) couplings neglected). The
    # domain check must refuse this case and accept e0 = 0.
    eps = 0.005
    s, tr, (u0, du0, k0) = run(1.4, eps, 0.2)
    s0, tr0, (a0, b0, c0) = run(1.4, eps, 0.0)
    big, small = float(np.max(np.abs(tr.psi))), float(np.max(np.abs(tr0.psi)))
    assert big > 3 * small
    assert abs(float(np.max(np.abs(s.psi))) - big) < 0.1 * big
    ok, why = O.psi_domain(1.4, eps, D.eta, D.zeta, D.xi, u0, du0, k0, 0.0, 0.0, 0.25 / eps)
    assert not ok and "e small" in why
    ok0, why0 = O.psi_domain(1.4, eps, D.eta, D.zeta, D.xi, a0, b0, c0, 0.0, 0.0, 0.25 / eps)
    assert ok0, why0


def test_domain_xi_small():
    # xi = O(eps) is the thesis's other escape clause: accepted even at e0 = 0.2
    u0, du0, k0 = state_from_elements(1.0, 0.2, 0.0)
    ok, why = O.psi_domain(1.4, 0.01, 0.99, 0.0, 0.005, u0, du0, k0, 0.0, 0.0, 25.0)
    assert ok, why


def test_psi_casadi_matches_numpy(backends_agree):
    # one formula, two backends (rounding-level agreement); Jacobian vs central differences
    # (h = 1e-6, error ~1e-10 relative)
    phi = 20.0

    def num(v):
        s = O.psi(1.4, v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8], phi)
        return np.array([s.psi, s.dpsi], float)

    def build(x):
        s = O.psi(1.4, *[x[i] for i in range(9)], phi)
        return ca.vertcat(s.psi, s.dpsi)
    backends_agree(build, num, [0.01, 0.8, 0.5, 0.33, 1.02, 0.01, 1.0, 0.003, 0.001])
