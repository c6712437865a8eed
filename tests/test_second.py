"""--method second (thesis VI.c, corrected per docs/notes/thesis-check.md §5) against the numeric propagator:
second order for e0 = O(eps), the printed lambda only first order (the erratum), hybrid at
e0 = 0.1 versus the all-e first approximation, and the initial state."""
import numpy as np
import pytest

from astral.analytic import averaged
from astral.analytic import linear as L
from astral.core.elements import state_from_elements
from astral.propagate.numeric import propagate
from astral.problem import Direction, State, single_arc


def run(alpha, eps, angle, e0, w0, phit_end):
    u0, du0, k0 = state_from_elements(1.0, e0, w0)
    d = Direction.from_angles(angle)
    pe = phit_end / eps
    phi = np.linspace(0.0, pe, int(16 * pe) + 2)
    tr = propagate(single_arc(alpha, eps, d, State(u0, du0, k0), pe), phi=phi)
    return d, (u0, du0, k0), phi, tr


def rel_err(s, tr):
    return float(np.max(np.abs(1.0 / s.u - tr.r) * tr.u))


def order(eps, errs):
    return np.polyfit(np.log(eps), np.log(errs), 1)[0]


# alpha = 0 on the window f >= f0/2 (r <= 2: linearized f(0.18) = 0.53 for eta = 1), where
# the local ratio eps r^2 stays small; docs/notes/thesis-check.md §5.2 uses the same window and eps <= 0.0025
# (at eps = 0.01 alpha = 0 is not yet asymptotic: order 1.7 over 0.0025..0.01).
CASES = [(0.0, 0.18, (0.000625, 0.00125, 0.0025)), (1.4, 0.25, (0.005, 0.01, 0.02)),
         (2.0, 0.25, (0.005, 0.01, 0.02)), (2.6, 0.25, (0.005, 0.01, 0.02)),
         (3.0, 0.25, (0.005, 0.01, 0.02))]


@pytest.mark.parametrize("alpha,phit_end,eps_list", CASES)
@pytest.mark.parametrize("angle", [0.0, 45.0])
@pytest.mark.parametrize("e0_over_eps", [0.0, 2.0])
def test_second_order(alpha, phit_end, eps_list, angle, e0_over_eps):
    # corrected second approximation: error O(eps^2) when e0 = O(eps) (neglected terms O(eps e),
    # O(e^2) = O(eps^2)). Measured orders 1.88-2.22 (docs/notes/thesis-check.md §5.2: 1.82-2.20); >= 1.8.
    errs = []
    for eps in eps_list:
        d, (u0, du0, k0), phi, tr = run(alpha, eps, angle, e0_over_eps * eps, np.pi / 3, phit_end)
        errs.append(rel_err(L.arc_second(alpha, eps, d.eta, d.zeta, u0, du0, k0, phi, time=False), tr))
    assert order(eps_list, errs) >= 1.8, errs


@pytest.mark.parametrize("alpha", [1.4, 2.0])
@pytest.mark.parametrize("angle", [0.0, 45.0])
def test_printed_lambda_is_first_order(alpha, angle):
    # ERRATUM (100)-(101): with the printed lam = -((2alpha-5)/2) eta f^(alpha-2) the second
    # approximation is only first order (measured 0.93-0.99) and 10-80x worse than the corrected
    # one at eps = 0.005 (measured 7.2e-3 vs 9.8e-5 at alpha = 2, 0 deg).
    eps_list = (0.005, 0.01, 0.02)
    ep, ec = [], []
    for eps in eps_list:
        d, (u0, du0, k0), phi, tr = run(alpha, eps, angle, 0.0, 0.0, 0.25)
        ep.append(rel_err(L.arc_second(alpha, eps, d.eta, d.zeta, u0, du0, k0, phi, printed=True, time=False), tr))
        ec.append(rel_err(L.arc_second(alpha, eps, d.eta, d.zeta, u0, du0, k0, phi, time=False), tr))
    assert order(eps_list, ep) < 1.2, ep
    assert ep[0] > 10 * ec[0], (ep, ec)


def test_printed_equals_corrected_at_alpha3():
    # at alpha = 3 the printed and corrected lam coincide (-eta f/2), the diagnosis's check
    assert L.lam_coef(3.0, 0.7, printed=True) == L.lam_coef(3.0, 0.7)


@pytest.mark.parametrize("alpha", [1.4, 2.0])
@pytest.mark.parametrize("angle", [0.0, 45.0])
def test_hybrid_beats_first_at_e01(alpha, angle):
    # e0 = 0.1 fixed: the linearized U0 has an O(e0^2) floor; hybrid (all-e U0 + corrected e^0
    # U1) leaves O(eps e). docs/notes/thesis-check.md §5.2: ~10x below the linearized first approximation;
    # measured at eps = 0.0025: 8.4-14.5x below `linear`, 3.8-11.5x below the all-e `first`
    # (averaged.arc; 1.5e-3 vs 5.7e-3 at alpha = 1.4, 0 deg). Asserted: 5x and 3x.
    eps = 0.0025
    d, (u0, du0, k0), phi, tr = run(alpha, eps, angle, 0.1, np.pi / 3, 0.25)
    eh = rel_err(L.arc_second(alpha, eps, d.eta, d.zeta, u0, du0, k0, phi, hybrid=True, time=False), tr)
    ef = rel_err(averaged.arc(alpha, eps, d.eta, d.zeta, u0, du0, k0, phi), tr)
    el = rel_err(L.arc_linear(alpha, eps, d.eta, d.zeta, u0, du0, k0, phi, time=False), tr)
    assert eh < ef / 3 and eh < el / 5, (eh, ef, el)


@pytest.mark.parametrize("hybrid", [False, True])
def test_initial_state(hybrid):
    # corrected ICs f1(0) = 0, U1(0) = 0, U0_phit(0) + U1_phi(0) = 0: u, k exact at phi = 0 and
    # du(0) = du0 exactly (the eps^2 U1_phit term is not carried: du is O(eps^2)-accurate)
    u0, du0, k0 = state_from_elements(0.95, 0.05, 0.7)
    d = Direction.from_angles(30.0)
    s = L.arc_second(1.4, 0.01, d.eta, d.zeta, u0, du0, k0, np.array([0.0]), hybrid=hybrid, time=False)
    assert abs(s.u[0] - u0) < 1e-15 and abs(s.k[0] - k0) < 1e-15 and abs(s.du[0] - du0) < 1e-15


def test_du_second_order():
    # du/dphi = U0_phi + eps (U0_phit + U1_phi): error O(eps^2) like u (measured order 1.97)
    eps_list = (0.005, 0.01, 0.02)
    errs = []
    for eps in eps_list:
        d, (u0, du0, k0), phi, tr = run(2.0, eps, 45.0, 2 * eps, np.pi / 3, 0.25)
        s = L.arc_second(2.0, eps, d.eta, d.zeta, u0, du0, k0, phi, time=False)
        errs.append(float(np.max(np.abs(s.du - tr.du))))
    assert order(eps_list, errs) >= 1.8, errs


def test_time_of_flight():
    # t from timing.py (all-e T0/eps + Kepler periodic part + tau1): at e0 = 0 the absolute
    # error is O(eps) (docs/notes/thesis-check.md §6.2: order 1.03-1.10 with tau1) while t_end ~ 1/eps.
    eps_list = (0.005, 0.01, 0.02)
    errs = []
    for eps in eps_list:
        d, (u0, du0, k0), phi, tr = run(1.4, eps, 45.0, 0.0, 0.0, 0.25)
        s = L.arc_second(1.4, eps, d.eta, d.zeta, u0, du0, k0, phi)
        errs.append(float(np.max(np.abs(s.t - tr.t))))
    assert order(eps_list, errs) >= 0.8, errs


def test_time_modes():
    # time=True picks 'closed' for the linearized U0 and 'all-e' for the hybrid (whose e0^2 is not
    # small against eps, where the closed T0's O(e0^4/eps) remainder would grow); False gives NaN;
    # an unknown mode is an error. The closed and all-e times agree to O(e0^4/eps) (test_linear.py).
    u0, du0, k0 = state_from_elements(0.95, 0.1, 0.7)
    d = Direction.from_angles(30.0)
    phi = np.linspace(0.0, 40.0, 5)
    args = (1.4, 0.01, d.eta, d.zeta, u0, du0, k0, phi)
    for hybrid, mode in ((False, "closed"), (True, "all-e")):
        np.testing.assert_array_equal(L.arc_second(*args, hybrid=hybrid).t,
                                      L.arc_second(*args, hybrid=hybrid, time=mode).t)
    assert np.all(np.isnan(L.arc_second(*args, time=False).t))
    assert not np.allclose(L.arc_second(*args, time="closed").t, L.arc_second(*args, time="all-e").t, rtol=1e-12)
    with pytest.raises(ValueError):
        L.arc_second(*args, time="fast")
