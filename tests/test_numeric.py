"""The numeric propagator (astral.propagate.numeric.propagate, eq. 15, DOP853 rtol = atol = 1e-12)
against exact closed forms and conservation laws, its events, its arc chaining, and its
psi equation against the exact 3-D Cartesian integration (astral.propagate.cartesian).

Tolerances: the integrator's local tolerance is 1e-12, and the global error of DOP853
grows ~linearly with the number of revolutions, so over 2-3 revolutions we allow
1e-10 relative (measured values are quoted next to each assertion)."""
import numpy as np
import pytest

from astral.propagate.cartesian import propagate_cartesian
from astral.core.dynamics import thrust_accel, work_rate
from astral.core.elements import elements_from_state, energy, state_from_elements
from astral.propagate.numeric import propagate
from astral.settings import DEFAULT
from astral.problem import Arc, Direction, Problem, State, single_arc

TWO_PI = 2.0 * np.pi


def _initial(f, e, omega):
    u, du, k = state_from_elements(f, e, omega, 0.0)
    return State(float(u), float(du), float(k))


def _kepler_time(phi, f, e, omega):
    """t(phi) - t(0) on a fixed conic: Kepler's equation with the unwrapped eccentric
    anomaly E = nu - 2 atan(beta sin nu / (1 + beta cos nu)), beta = e/(1 + sqrt(1-e^2))."""
    beta = e / (1.0 + np.sqrt(1.0 - e * e))
    n = (f * (1.0 - e * e)) ** 1.5                  # mean motion, a = 1/(f (1 - e^2))

    def M(nu):
        E = nu - 2.0 * np.arctan(beta * np.sin(nu) / (1.0 + beta * np.cos(nu)))
        return E - e * np.sin(E)
    return (M(phi - omega) - M(-omega)) / n


@pytest.mark.parametrize("e0,omega0", [(0.0, 0.0), (0.5, 2.0), (0.9, -2.5)])
def test_zero_thrust_is_kepler(e0, omega0):
    f0 = 1.0 / (1.0 + e0 * np.cos(omega0))          # u0 = 1
    pr = single_arc(1.5, 0.0, Direction(1.0, 0.0), _initial(f0, e0, omega0), 3 * TWO_PI)
    tr = propagate(pr, points=301)
    assert tr.status == "ok" and tr.phi[-1] == pr.phi_end
    f, e, om = elements_from_state(tr.u, tr.du, tr.k, tr.phi)
    assert np.all(f == f0)                          # k' = 0 identically without thrust
    # e and omega: DOP853 global error after 3 rev; measured |de| 7e-12 (e0 = 0.5),
    # 6e-12 (e0 = 0.9), e |domega| 3e-12, 2e-12; exactly 0 for the circle.
    assert np.max(np.abs(e - e0)) < 1e-10
    if e0 > 0:
        assert np.max(np.abs(np.angle(np.exp(1j * (om - omega0))))) * e0 < 1e-10
    # time vs Kepler's equation, relative to the elapsed time (t grows to ~3 periods);
    # measured 1e-15 (circle), 3e-12 (e0 = 0.5), 6e-12 (e0 = 0.9).
    tk = _kepler_time(tr.phi, f0, e0, omega0)
    assert np.max(np.abs(tr.t - tk)) / tk[-1] < 1e-10


def _gauss_grid(phi_end, panels, nodes=10):
    """Gauss-Legendre nodes/weights on `panels` equal panels of [0, phi_end] (panels, nodes)."""
    x, w = np.polynomial.legendre.leggauss(nodes)
    edges = np.linspace(0.0, phi_end, panels + 1)
    h = np.diff(edges)[:, None] / 2.0
    return edges, (edges[:-1, None] + h * (x + 1.0)), h * w


@pytest.mark.parametrize("alpha,angle,e0,omega0", [(1.5, 45.0, 0.2, 1.0), (0.0, -30.0, 0.6, 0.0)])
def test_energy_and_angular_momentum_rates(alpha, angle, e0, omega0):
    """E(phi) - E(0) = int work_rate dphi and H(phi) - H(0) = int r a eta dt/dphi dphi;
    quadrature: 10-point Gauss-Legendre on 60 panels per revolution (error ~ round-off:
    the integrands are analytic, the panel is 0.1 rad)."""
    eps, d = 0.01, Direction.from_angles(angle)
    pr = single_arc(alpha, eps, d, _initial(1.0, e0, omega0), 2 * TWO_PI)
    edges, nodes, weights = _gauss_grid(pr.phi_end, 120)
    q = propagate(pr, phi=nodes.ravel())
    a = thrust_accel(q.u, alpha, eps)
    dE = work_rate(q.u, q.du, q.k, a, d.eta, d.zeta).reshape(nodes.shape)
    dH = (a * d.eta / q.u * np.sqrt(q.k) / q.u ** 2).reshape(nodes.shape)   # torque * dt/dphi
    E_quad = np.concatenate([[0.0], np.cumsum((dE * weights).sum(1))])
    H_quad = np.concatenate([[0.0], np.cumsum((dH * weights).sum(1))])
    tr = propagate(pr, phi=edges)
    E = energy(tr.u, tr.du, tr.k)
    H = 1.0 / np.sqrt(tr.k)
    # the thrust changed E by O(eps * 4 pi) ~ 0.1; the balance holds to the integrator's
    # global error: measured |dE| 1.4e-12, 4.2e-12 and |dH| 8e-14, 3.7e-12 (absolute,
    # E ~ -0.5, H ~ 1) for the two cases.
    assert np.ptp(E) > 0.01
    assert np.max(np.abs(E - E[0] - E_quad)) < 1e-10
    assert np.max(np.abs(H - H[0] - H_quad)) < 1e-10


def test_stop_radius_event_ends_table():
    pr = single_arc(2.0, 0.05, Direction(1.0, 0.0), State(1.0, 0.0, 1.0), 20 * TWO_PI,
                    stop_radius=1.5)
    phi = np.linspace(0.0, pr.phi_end, 2001)
    tr = propagate(pr, phi=phi)
    assert tr.status == "stop_radius"
    # the last row is the event: r = stop_radius to the event root-finder's precision
    # (scipy's root-finder on the dense output, to ~ulp in phi): measured 0.0.
    assert abs(tr.r[-1] - 1.5) < 1e-12
    assert tr.phi[-1] < pr.phi_end
    # everything before it is the requested grid, strictly before the event, inside r < 1.5
    n = len(tr.phi) - 1
    np.testing.assert_array_equal(tr.phi[:-1], phi[:n])
    assert phi[n] > tr.phi[-1] > phi[n - 1]
    assert np.all(tr.r[:-1] < 1.5)
    assert tr.message.startswith("stop_radius at phi")


def test_escape_event_alpha0_strong_thrust():
    """alpha = 0, eps = 0.2 transverse: thrust/gravity grows like eps r^2, the orbit
    opens and the escape event (r = Settings.escape_radius, or k -> 0) fires."""
    pr = single_arc(0.0, 0.2, Direction(1.0, 0.0), State(1.0, 0.0, 1.0), 10 * TWO_PI)
    tr = propagate(pr, points=200)
    assert tr.status == "escape"
    assert tr.phi[-1] < pr.phi_end
    assert tr.u[-1] == pytest.approx(DEFAULT.escape_u, rel=1e-9) or tr.k[-1] < 1e-13
    assert energy(tr.u[-1], tr.du[-1], tr.k[-1]) > 0          # hyperbolic at the end
    assert np.all(np.diff(tr.phi) > 0)


def test_multi_arc_continuity_and_coast():
    """thrust - coast - thrust: the state is continuous at the boundaries (equal to
    chaining single-arc runs), and the coast conserves (f, e, omega) exactly up to the
    integrator's error."""
    d1, d2 = Direction.from_angles(30.0), Direction.from_angles(-60.0)
    L = (3.0, 5.0, 4.0)
    init = _initial(1.0, 0.2, 0.7)
    pr = Problem(alpha=1.0, eps=0.02, arcs=(Arc(L[0], d1), Arc(L[1], None), Arc(L[2], d2)),
                 initial=init, phi_end=sum(L))
    b = np.cumsum((0.0,) + L)
    delta = 1e-7
    phi = np.sort(np.concatenate([np.linspace(0.0, b[-1], 121), b[1:3] - delta, b[1:3] + delta]))
    tr = propagate(pr, phi=phi)
    assert tr.status == "ok" and len(tr.phi) == len(phi)
    # continuity: |y(b+delta) - y(b-delta)| = O(delta |y'|), |y'| <= 1
    for bb in b[1:3]:
        i, j = np.searchsorted(phi, bb - delta), np.searchsorted(phi, bb + delta)
        for name in ("u", "du", "k", "t"):
            v = getattr(tr, name)
            assert abs(v[j] - v[i]) < 4 * delta, name
    # chaining: arc by arc from the previous end state reproduces the multi-arc run
    y = init
    for arc, a0, a1 in zip(pr.arcs, b[:-1], b[1:]):
        sub = Problem(alpha=1.0, eps=0.02, arcs=(Arc(arc.phi_len, arc.direction),),
                      initial=y, phi_end=arc.phi_len)
        sel = (phi >= a0) & (phi <= a1)
        s = propagate(sub, phi=phi[sel] - a0)
        # the same integration restarted at the arc start: measured |du| <= 1.3e-14,
        # |dt| <= 8.5e-14
        assert np.max(np.abs(s.u - tr.u[sel])) < 1e-11
        assert np.max(np.abs(s.t - tr.t[sel])) < 1e-11 * (1 + tr.t[-1])   # State carries t
        y = s.end_state()
    # coast: osculating elements constant to the integrator's global error (measured
    # ptp(e) 1.0e-11, ptp(omega) 5.2e-12 over the 5-rad coast); thrust arcs change them
    f, e, om = elements_from_state(tr.u, tr.du, tr.k, tr.phi)
    c = (tr.phi > b[1]) & (tr.phi < b[2])
    t1 = tr.phi < b[1]
    assert np.ptp(f[c]) == 0.0
    assert np.ptp(e[c]) < 1e-10 and np.ptp(np.unwrap(om[c])) < 1e-10
    assert np.ptp(f[t1]) > 1e-3 and np.ptp(e[t1]) > 1e-3


@pytest.mark.parametrize("elevation", [90.0, 30.0])
def test_psi_equation_against_cartesian(elevation):
    """Eq. (15) sets sin psi = psi, cos psi = 1 (eq. 10) and H = r^2 phi'; the exact 3-D
    Cartesian run differs by O(psi^3) in psi and O(psi^2) in r. Measured over 2 rev,
    alpha = 1, e0 = 0.1, for eps = 0.01 and 0.005:
      elevation 90: |dpsi|/psimax^3 = 5.71, 5.72;  |dr/r|/psimax^2 = 2.66, 2.67
      elevation 30: |dpsi|/psimax^3 = 5.24, 5.58;  |dr/r|/psimax^2 = 2.53, 2.61
    The test checks those bounds (with ~40 % margin) and the fitted orders 3 and 2."""
    err_psi, err_r, pmax = [], [], []
    for eps in (0.01, 0.005):
        pr = single_arc(1.0, eps, Direction.from_angles(20.0, elevation),
                        State(1.0, 0.0, 1.0 / 1.1), 2 * TWO_PI)
        n = propagate(pr, points=200)
        c = propagate_cartesian(pr, points=200)
        pmax.append(np.max(np.abs(n.psi)))
        err_psi.append(np.max(np.abs(c.psi - n.psi)))
        err_r.append(np.max(np.abs(c.u / n.u - 1.0)))
    pmax, err_psi, err_r = map(np.array, (pmax, err_psi, err_r))
    assert np.all(pmax > 5e-3)                      # psi really is excited by xi != 0
    assert np.all(err_psi < 8.0 * pmax ** 3)
    assert np.all(err_r < 4.0 * pmax ** 2)
    order_psi = np.log(err_psi[0] / err_psi[1]) / np.log(pmax[0] / pmax[1])
    order_r = np.log(err_r[0] / err_r[1]) / np.log(pmax[0] / pmax[1])
    assert 2.8 < order_psi < 3.2
    assert 1.8 < order_r < 2.2
