"""The phi-domain propagator (astral.propagate.numeric, eq. 15/16) against the independent
time-domain Cartesian integration (astral.propagate.cartesian), both DOP853 rtol = atol = 1e-12.

Cases: the table of docs/notes/thesis-check.md §1 (alpha, thrust angle, e0, eps), with shorter
spans. Measured max |dr|/r over the span (50 points per revolution, start at periapsis):

    alpha angle e0   eps     rev  |dr|/r    |dk|/k    |dt|      nfev/rev phi  time  ratio
    0     0     0    0.01    4    6.4e-11   7.5e-11   1.4e-9    274     676   0.41
    1.4   45    0.3  0.05    1.5  1.8e-11   3.3e-11   5.8e-10   543     811   0.67
    2     45    0.1  0.05    2.6  1.2e-11   1.0e-11   2.6e-10   388     728   0.53
    3     0     0.3  0.0025  8    6.8e-11   4.7e-11   2.3e-9    418     775   0.54
    1.5   45    0.3  0.005   6    4.4e-11   3.1e-11   1.3e-9    422     741   0.57
    0     45    0.1  0.0025  6    1.6e-11   1.1e-11   8.0e-11   338     665   0.51

Both integrators' global errors grow ~linearly with the revolutions (thesis-check:
1.3e-8 after 32 rev, the Cartesian run's own error); over <= 8 rev we require 1e-9,
>10x the largest measured value. The phi-domain run needs 0.4-0.7x the function
evaluations of the Cartesian one (4-vs-8 states, but mainly: phi is the natural clock
of an orbit, time is not at e0 = 0.3)."""
import numpy as np
import pytest

from astral.propagate.cartesian import (frame, initial_state, polar_at_phi, polar_from_cartesian,
                              power_law_accel, propagate_cartesian, solve, states_at_times,
                              times_at_phi)
from astral.core.elements import elements_from_state, state_from_elements
from astral.propagate.numeric import propagate
from astral.problem import Arc, Direction, Problem, State, single_arc

TWO_PI = 2.0 * np.pi
CASES = [  # alpha, angle_deg, e0, eps, revolutions (docs/notes/thesis-check.md §1, shorter spans)
    (0.0, 0.0, 0.0, 0.01, 4.0),
    (1.4, 45.0, 0.3, 0.05, 1.5),
    (2.0, 45.0, 0.1, 0.05, 2.6),
    (3.0, 0.0, 0.3, 0.0025, 8.0),
    (1.5, 45.0, 0.3, 0.005, 6.0),
    (0.0, 45.0, 0.1, 0.0025, 6.0),
]


def _problem(alpha, angle, e0, eps, rev, **kw):
    u, du, k = state_from_elements(1.0 / (1.0 + e0), e0, 0.0)   # u0 = 1 at periapsis
    return single_arc(alpha, eps, Direction.from_angles(angle), State(u, du, k),
                      TWO_PI * rev, **kw)


@pytest.mark.parametrize("case", CASES, ids=lambda c: "a{}-{}deg-e{}-eps{}".format(*c))
def test_numeric_matches_cartesian(case):
    pr = _problem(*case)
    points = int(50 * case[4]) + 1
    n = propagate(pr, points=points)
    c = propagate_cartesian(pr, points=points)
    assert n.status == c.status == "ok"
    np.testing.assert_array_equal(n.phi, c.phi)
    assert np.max(np.abs(c.u / n.u - 1.0)) < 1e-9            # |dr|/r (table above)
    assert np.max(np.abs(c.k / n.k - 1.0)) < 1e-9
    assert np.max(np.abs(c.du - n.du)) < 1e-9                 # measured <= 4.4e-11
    assert np.max(np.abs(c.t - n.t)) < 1e-9 * n.t[-1]         # measured <= 2.3e-11 relative
    assert np.all(c.psi == 0.0) and np.all(n.psi == 0.0)
    # cost: the phi-domain propagator is the cheaper one (measured ratio 0.41-0.67)
    assert n.extra["nfev"] < 0.8 * c.extra["nfev"]


def test_solution_at_given_times():
    """The other way round: the Cartesian solution evaluated at the numeric run's times
    has the numeric run's phi and r (thesis-check compares 'at the same times')."""
    alpha, angle, e0, eps, rev = CASES[2]
    pr = _problem(alpha, angle, e0, eps, rev)
    n = propagate(pr, points=131)
    s0 = pr.initial
    sol = solve(power_law_accel(alpha, eps), pr.arcs[0].direction,
                initial_state(s0.u, s0.du, s0.k), (0.0, n.t[-1]))
    c = states_at_times(sol, n.t)
    # measured max |dphi| 6.1e-11, |dr|/r 1.9e-11 (thesis-check: 3.3e-11, 1.6e-11)
    assert np.max(np.abs(c.phi - n.phi)) < 1e-9
    assert np.max(np.abs(c.u / n.u - 1.0)) < 1e-9


def test_multi_arc_and_stop_radius_agree():
    """Arcs (incl. a coast) and the stop_radius event: same status, same event phi."""
    d = Direction.from_angles(20.0)
    pr = Problem(alpha=2.0, eps=0.02, arcs=(Arc(4.0, d), Arc(3.0, None), Arc(100.0, d)),
                 initial=State(1.0, 0.0, 1.0), phi_end=107.0, stop_radius=1.6)
    phi = np.linspace(0.0, pr.phi_end, 800)
    n = propagate(pr, phi=phi)
    c = propagate_cartesian(pr, phi=phi)
    assert n.status == c.status == "stop_radius"
    assert len(n.phi) == len(c.phi)
    assert n.phi[-1] > 7.0                          # the event is in the third arc
    # event phi: both root-finders converge to ~ulp; the difference is the two runs'
    # global error divided by |dr/dphi|: measured 7.3e-11 (event at phi = 15.9),
    # |dr|/r 1.2e-11 before it
    assert abs(n.phi[-1] - c.phi[-1]) < 1e-8
    assert abs(c.r[-1] - 1.6) < 1e-12
    assert np.max(np.abs(c.u[:-1] / n.u[:-1] - 1.0)) < 1e-9


def test_zero_thrust_cartesian_is_kepler():
    """Independent of eq. (15): the Cartesian run without thrust keeps the conic
    (f = k, e, omega) over 3 rev at e = 0.5. In time, DOP853 does not conserve H
    exactly (eq. 15 does, k' = 0): measured |dk|/k 1.1e-10, |de| 5e-11, |domega| 1.0e-10,
    the Cartesian run's own global error (10x that of the phi run at this e)."""
    u, du, k = state_from_elements(1.0 / 1.5, 0.5, 1.0)
    pr = single_arc(1.0, 0.0, None, State(float(u), float(du), float(k)), 3 * TWO_PI)
    c = propagate_cartesian(pr, points=301)
    f, e, om = elements_from_state(c.u, c.du, c.k, c.phi)
    assert np.max(np.abs(f / k - 1.0)) < 1e-9
    assert np.max(np.abs(e - 0.5)) < 1e-9
    assert np.max(np.abs(np.angle(np.exp(1j * (om - 1.0))))) < 1e-9


def test_frame_and_state_conversion():
    """The local frame of eq. (2) is orthonormal and right-handed (r x phi = psi), and
    initial_state / polar_from_cartesian are inverse maps, also out of the plane."""
    rng = np.random.default_rng(7)
    x, y, z = rng.normal(size=(3, 50))
    rh, ph, qh = (np.array(v) for v in frame(x, y, z))
    for v in (rh, ph, qh):
        assert np.allclose((v * v).sum(0), 1.0, atol=1e-15)
    assert np.allclose((rh * ph).sum(0), 0.0, atol=1e-15)
    assert np.allclose((rh * qh).sum(0), 0.0, atol=1e-15)
    assert np.allclose(np.cross(rh.T, ph.T).T, qh, atol=1e-15)
    assert np.allclose(rh * np.sqrt(x * x + y * y + z * z), (x, y, z), atol=1e-14)
    u0, du0, k0, psi0, dpsi0, phi0 = 1.3, -0.2, 0.8, 0.3, -0.1, 2.0
    s = polar_from_cartesian(initial_state(u0, du0, k0, psi0, dpsi0, phi0)[:, None], [0.0])
    got = np.array([s.phi[0], s.u[0], s.du[0], s.k[0], s.psi[0], s.dpsi[0]])
    np.testing.assert_allclose(got, [phi0, u0, du0, k0, psi0, dpsi0], rtol=1e-14, atol=1e-15)


def test_newton_finds_phi():
    """times_at_phi: the azimuth at the returned times equals the request to ~ulp."""
    alpha, angle, e0, eps, rev = CASES[1]
    pr = _problem(alpha, angle, e0, eps, rev)
    s0 = pr.initial
    sol = solve(power_law_accel(alpha, eps), pr.arcs[0].direction,
                initial_state(s0.u, s0.du, s0.k), (0.0, 15.0))
    phi = np.linspace(0.0, 0.95 * states_at_times(sol, [15.0]).phi[0], 777)
    t = times_at_phi(sol, phi)
    assert np.max(np.abs(states_at_times(sol, t).phi - phi)) < 1e-14 * (1 + phi[-1])
    assert np.all(np.diff(t) > 0)
    p = polar_at_phi(sol, phi)
    np.testing.assert_array_equal(p.t, t)
