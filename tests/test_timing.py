"""Time of flight at O(1) cost per point (timing.py) against the numeric propagator."""
import numpy as np
import pytest

from astral.analytic import averaged as A
from astral.analytic.timing import time_of_flight, time_of_flight_ecc
from astral.core.elements import ecc_vector, state_from_elements
from astral.propagate.numeric import propagate
from astral.problem import Direction, State, single_arc

EPS = (0.0025, 0.005, 0.01)


def _dt(alpha, ang, e0, eps, pend=0.25, tau1=True):
    d = Direction.from_angles(ang)
    f0 = 1 / (1 + e0)
    u0, du0, k0 = state_from_elements(f0, e0, 0.0)
    phi = np.linspace(0, pend / eps, int(pend / eps * 4) + 2)
    tr = propagate(single_arc(alpha, eps, d, State(u0, du0, k0), phi[-1]), phi=phi)
    m = ecc_vector(u0, du0, k0)
    s = A.slow_solution_ecc(alpha, d.eta, d.zeta, *m, eps * phi)
    return np.abs(tr.t - time_of_flight_ecc(eps, phi, s, *m, tau1=tau1)).max()


@pytest.mark.parametrize("e", [0.0, 0.3, 0.7])
def test_kepler_limit_exact(e):
    # Frozen elements (zero thrust): T0 = phit/n and P reproduce Kepler's time law exactly;
    # numeric truth at rtol 1e-12 over 3 revolutions (t ~ 20-200): 1e-9 relative.
    f, w = 0.9, 0.7
    phi = np.linspace(0, 6 * np.pi, 301)
    u0, du0, k0 = state_from_elements(f, e, w)
    tr = propagate(single_arc(2.0, 0.0, Direction(1.0, 0.0), State(u0, du0, k0), phi[-1]), phi=phi)
    eps = 1e-3
    n = f ** 1.5 * (1 - e * e) ** 1.5
    slow = A.SlowSolution(f, e, w, eps * phi / n, 0.0, e * np.cos(w), e * np.sin(w))
    t = time_of_flight(eps, phi, slow, f, e, w)
    np.testing.assert_allclose(t, tr.t, rtol=1e-9, atol=1e-10)


@pytest.mark.parametrize("alpha,e0", [(1.4, 0.0), (1.4, 0.3), (2.6, 0.0), (2.6, 0.3)])
def test_transverse_from_periapsis_order_one(alpha, e0):
    # docs/notes/thesis-check.md §6.2: transverse thrust from periapsis, |dt| = O(eps). Measured orders
    # 0.92-1.06 for these cases (0.024-0.086 T1 at eps = 0.0025, t_end ~ 60-100); band 0.8-1.25.
    err = np.array([_dt(alpha, 0, e0, eps) for eps in EPS])
    order = np.polyfit(np.log(EPS), np.log(err), 1)[0]
    assert 0.8 <= order <= 1.25, (order, err)


@pytest.mark.parametrize("alpha", [0.7, 2.0])
def test_tau1_makes_45deg_circular_order_one(alpha):
    # docs/notes/thesis-check.md §6.2/6.3: at 45 deg, e0 = 0, without tau1 the error is O(1) (measured order
    # 0.01-0.05, 0.55-1.0 T1); tau1 enters as an O(1) time, t = T0/eps + P - P0 + tau1, and makes
    # it O(eps) (measured order 1.00-1.04, 0.017-0.021 T1 at eps = 0.0025). At finite e the
    # O(e) terms remain (alpha 1.4, 45 deg, e0 = 0.1: 0.16 T1, order 0.19; not tested).
    with_tau = np.array([_dt(alpha, 45, 0.0, eps) for eps in EPS])
    without = np.array([_dt(alpha, 45, 0.0, eps, tau1=False) for eps in EPS])
    o1 = np.polyfit(np.log(EPS), np.log(with_tau), 1)[0]
    o0 = np.polyfit(np.log(EPS), np.log(without), 1)[0]
    assert 0.8 <= o1 <= 1.25, (o1, with_tau)
    assert o0 < 0.3 and without[0] > 10 * with_tau[0], (o0, without)


def test_kepler_coast_exact_and_nan_on_an_open_orbit():
    """kepler_coast from Python floats: an ellipse's (u, t) equal the numeric propagator's
    unthrusted arc (1e-9); from an open orbit (e = 1.5) the time is a real NaN -- a Python float's
    negative ** 1.5 used to make it complex, and analytic.propagate then warned "casting complex
    values to real" on a launch scan's validity check -- and the arc says it left the domain."""
    import warnings

    from astral import analytic
    from astral.core.kepler import kepler_coast
    from astral.problem import Arc, Problem
    f, e, w = 0.9, 0.3, 0.7
    u0, du0, k0 = (float(v) for v in state_from_elements(f, e, w))
    dphi = 2.5
    u, du, k, dt = kepler_coast(u0, du0, k0, dphi)
    tr = propagate(single_arc(2.0, 0.0, Direction(1.0, 0.0), State(u0, du0, k0), dphi), phi=np.array([0.0, dphi]))
    assert abs(u - tr.u[-1]) < 1e-9 and abs(dt - tr.t[-1]) < 1e-9 * tr.t[-1]
    u1, du1, k1 = (float(v) for v in state_from_elements(1.0, 1.5, 0.0))
    with np.errstate(invalid="ignore"):
        out = kepler_coast(u1, du1, k1, 0.3)
    assert not any(np.iscomplexobj(v) for v in out) and np.isnan(out[3])
    pr = Problem(alpha=1.4, eps=0.01, arcs=(Arc(1.0, None),), initial=State(u1, du1, k1), phi_end=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        traj = analytic.propagate(pr, points=11, method="semi3")
    assert traj.status == "escape" and len(traj.phi) == 0 and "table ends there" in traj.message
