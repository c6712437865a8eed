"""thrust.frame: 'orbit' (the osculating orbit's own radial / transverse / normal frame) against the
thesis's 'ecliptic' spherical frame: the exact judges, semi3's out-of-plane model and a 3-D Mars flyby.

Measured (scripts in the tests themselves): one thrust arc from a circular orbit, alpha 1.4, beta
20 deg, elevation 30 deg, tau = eps phi = 0.3, the largest position error over the arc of semi3
(in-plane kernel + semi_psi + the longitude drift) against the exact 3-D Cartesian judge:

    eps              0.0025   0.005    0.01     0.02     fitted order
    orbit frame      1.09e-5  4.06e-5  1.75e-4  5.39e-4  1.90
    ecliptic frame   3.64e-4  6.75e-4  1.65e-3  2.42e-3  0.95
    orbit, no drift  2.37e-4  4.81e-4  1.01e-3  1.86e-3

(the ecliptic frame's in-plane kernel misses the elevation's part xi sin(chi) along the orbit's
transverse direction, a first-order error; without the drift the longitude keeps a first-order one).
"""
import copy
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from astral import ephemeris
from astral import optimize as O
from astral.analytic.semi import arc_semi
from astral.problem import Direction, State, single_arc
from astral.propagate import end_state_3d, heyoka_available
from astral.propagate.cartesian import initial_state, make_rhs, polar_from_cartesian, power_law_accel, propagate_cartesian
from astral.scenario import validate_mapping

from test_threed import VENUS, _independent_arrival, mars3d_window_date

ALPHA = 1.4
EPS = (0.0025, 0.005, 0.01, 0.02)


def _judge_with_theta(eps, d, phi_end, n=400):
    """The exact 3-D motion (DOP853, 1e-12) from the circular orbit with the in-plane angle theta
    (dtheta/dt = |r x v| / r^2) as a quadrature: (states (9, n) along the arc, end state (9,), end time)."""
    f = make_rhs(power_law_accel(ALPHA, eps), None, d.eta, d.zeta, d.xi, d.frame)

    def rhs(t, s):
        r = math.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2])
        h = np.cross(s[:3], s[3:6])
        return list(f(t, s[:8])) + [math.sqrt(float(h @ h)) / (r * r)]

    def end(t, s):
        return s[6] - phi_end
    end.terminal, end.direction = True, 1
    sol = solve_ivp(rhs, (0.0, 1e4), list(initial_state(1.0, 0.0, 1.0)) + [0.0], method="DOP853",
                    rtol=1e-12, atol=1e-12, events=[end], dense_output=True)
    ts = np.linspace(0.0, sol.t[-1], n)[1:]
    return sol.sol(ts), sol.y_events[0][0], sol.t_events[0][0]


def _model_position(eps, d, theta, drift=True):
    """semi3's position at in-plane angles theta: r, latitude psi, longitude theta - psi psi'/2 + drift."""
    s = arc_semi(ALPHA, eps, d.eta, d.zeta, 1.0, 0.0, 1.0, theta, order=3, psi=(d.xi, 0.0, 0.0), frame=d.frame)
    lon = theta - 0.5 * s.psi * s.dpsi + (s.dlon if drift and s.dlon is not None else 0.0)
    r = 1.0 / s.u
    return np.array([r * np.cos(s.psi) * np.cos(lon), r * np.cos(s.psi) * np.sin(lon), r * np.sin(s.psi)])


def _arc_error(eps, frame, drift=True, elevation=30.0):
    d = Direction.from_angles(20.0, elevation, frame=frame)
    Y, _end, _t = _judge_with_theta(eps, d, 0.3 / eps)
    return float(np.max(np.linalg.norm(_model_position(eps, d, Y[8], drift) - Y[:3], axis=0)))


def test_orbit_frame_in_plane_motion_is_exactly_the_planar_one():
    """With the thrust in the orbit frame the elevation only turns the plane: r and t at the in-plane
    angle theta equal the planar motion's with the in-plane components (eta, zeta) to the judge's
    tolerance (measured 2e-12 in r, 5e-12 in t; asserted 1e-9, the judge's 1e-12 over 10 rad). In
    the ecliptic frame they differ by 3.5e-3 in r and 9.4e-3 in t (the elevation's transverse part;
    asserted within [1e-3, 1e-2] and [1e-3, 2e-2])."""
    eps = 0.03
    for frame, (r_lo, r_hi), (t_lo, t_hi) in (("orbit", (0.0, 1e-9), (0.0, 1e-9)),
                                              ("ecliptic", (1e-3, 1e-2), (1e-3, 2e-2))):
        d = Direction.from_angles(20.0, 30.0, frame=frame)
        _Y, end, te = _judge_with_theta(eps, d, 10.0)
        P = polar_from_cartesian(end[:8, None], np.array([te]))
        flat = single_arc(ALPHA, eps, Direction(d.eta, d.zeta, 0.0), State(1.0, 0.0, 1.0), end[8])
        tp = propagate_cartesian(flat, phi=np.array([end[8]]))
        dr, dt = abs(1.0 / P.u[0] - 1.0 / tp.u[-1]), abs(P.t[0] - tp.t[-1])
        assert r_lo <= dr <= r_hi and t_lo <= dt <= t_hi, (frame, dr, dt)


@pytest.mark.skipif(not heyoka_available(), reason="heyoka not installed")
def test_heyoka_and_scipy_judges_agree_in_the_orbit_frame():
    """end_state_3d on heyoka (the compiled orbit-frame integrator) against scipy DOP853 (1e-12):
    measured 2e-12 in r and 5e-11 in t (relative); asserted 1e-10 in position, 1e-9 in t."""
    d = Direction.from_angles(-15.0, 40.0, frame="orbit")
    pr = single_arc(ALPHA, 0.02, d, State(1.1, 0.03, 0.95), 12.0)
    a, b = end_state_3d(pr, integrator="heyoka"), end_state_3d(pr, integrator="scipy")
    assert a.status == b.status == "ok"
    assert np.linalg.norm(a.r - b.r) < 1e-10 and abs(a.t - b.t) < 1e-9 * a.t, (np.linalg.norm(a.r - b.r), a.t - b.t)
    e = end_state_3d(single_arc(ALPHA, 0.02, Direction(d.eta, d.zeta, d.xi), State(1.1, 0.03, 0.95), 12.0))
    assert np.linalg.norm(e.r - a.r) > 1e-3      # the ecliptic frame is another trajectory


def test_semi3_in_the_orbit_frame_is_second_order_against_the_exact_judge():
    """The module doc's table: the orbit frame's largest position error over the arc fits eps^p with p
    in [1.7, 2.2] and error / eps^2 in [0.5, 3] (measured 1.90, 1.35-1.75); the ecliptic frame's is first
    order (p in [0.7, 1.3]) and at eps = 0.01 over 5x the orbit frame's (9.4x), and the longitude drift
    (semi_psi) takes a first-order error off (without it 5.8x at eps = 0.01)."""
    orbit = np.array([_arc_error(e, "orbit") for e in EPS])
    p, _c = np.polyfit(np.log(EPS), np.log(orbit), 1)
    assert 1.7 <= p <= 2.2, (p, orbit)
    assert np.all((0.5 <= orbit / np.square(EPS)) & (orbit / np.square(EPS) <= 3.0)), orbit / np.square(EPS)
    ecl = np.array([_arc_error(e, "ecliptic") for e in EPS])
    q, _c = np.polyfit(np.log(EPS), np.log(ecl), 1)
    assert 0.7 <= q <= 1.3, (q, ecl)
    assert ecl[2] > 5.0 * orbit[2], (ecl[2], orbit[2])
    assert _arc_error(0.01, "orbit", drift=False) > 4.0 * orbit[2]


def _mars3d(date, frame):
    return mars3d_window_date(date, frame)


def test_3d_mars_flyby_on_the_780_day_family_is_valid_in_the_orbit_frame():
    """sep-mars-2030-3d on 2030-07-21 (refine off): in the ecliptic frame the analytic optimum misses
    the real Mars by 7.5e-3 AU in the exact 3-D judge, above semi3's expected error 6.9e-3 (invalid);
    in the orbit frame by 1.6e-3 (valid). Asserted: the orbit frame below 2.5x its measured miss and
    below the expected error, the ecliptic frame above that bound."""
    ecl, orb = (O.solve_case(_mars3d("2030-07-21", f)) for f in ("ecliptic", "orbit"))
    assert ecl["status"] == orb["status"] == "optimal" and orb["frame"] == "3-D"
    assert (ecl["thrust_frame"], orb["thrust_frame"]) == ("ecliptic", "orbit")
    assert orb["valid"] and orb["miss_numeric"] < 4e-3 < orb["expected_error"], (orb["miss_numeric"], orb["validity"])
    assert ecl["miss_numeric"] > 4e-3 and not ecl["valid"], ecl["miss_numeric"]
    # r_end_numeric is the exact judge's too: within miss_numeric of the analytic end on Mars
    # (measured 0.011 of it in the orbit frame; from eq. (15), the judge before, 2.8 of it)
    for row in (ecl, orb):
        assert abs(row["r_end_numeric"] - row["r_end"]) < row["miss_numeric"], (row["r_end_numeric"], row["r_end"])
    assert "thrust.frame: orbit" in ecl["validity"] and "thrust.frame" not in orb["validity"], ecl["validity"]


def test_a_failed_conic_re_solve_continues_in_the_conic_epoch():
    """2030-08-10 in the orbit frame: the winning start converged at 787 days on a planet conic
    osculating at 1173 days, 0.012 AU from the real Mars there; re-solving on the conic at the arrival
    stopped at IPOPT's iteration limit, and the row kept the stale optimum: optimal, analytic miss
    0.0119 AU from Mars (measured). The epoch continuation (planet.epoch_continuation) reaches it:
    analytic miss below 1e-8, the exact judge's 1.8e-3 AU (asserted < 4e-3)."""
    row = O.solve_case(_mars3d("2030-08-10", "orbit"))
    assert row["status"] == "optimal" and row["miss"] < 1e-8, (row["miss"], row["conic_updates"])
    assert row["valid"] and row["miss_numeric"] < 4e-3, row["miss_numeric"]


def test_an_optimum_left_off_the_real_planet_is_not_valid(monkeypatch):
    """The same date with the conic never re-osculated at the arrival (set_conic's outer-iteration
    calls, keep=..., left out; as when the re-solve and the epoch continuation both fail): the row
    keeps the optimum on the conic of the start's arrival epoch, 0.0129 AU from the real Mars
    (measured; 0.0128 with the departure at Earth's ecliptic projection, as before the departure
    frame; the previous version of this test disabled the epoch continuation alone, which no
    longer leaves it stale: the direct re-solve now converges), and says so: not valid, the validity names the conic (STALE_MISS; before, only the exact judge's
    miss flagged it, for the wrong reason)."""
    from astral.optimize.planet import PlanetTargets
    first = PlanetTargets.set_conic
    monkeypatch.setattr(PlanetTargets, "set_conic",
                        lambda self, val, jd_ref, keep=None: first(self, val, jd_ref) if keep is None else None)
    row = O.solve_case(_mars3d("2030-08-10", "orbit"))
    assert row["status"] == "optimal" and row["miss"] > 1e-3 and not row["valid"], row["miss"]
    assert "from the real planet" in row["validity"] and "conic" in row["validity"], row["validity"]


def test_3d_venus_flyby_at_eps_001_in_the_orbit_frame():
    """Issue 11's check at eps = 0.01: a 3-D Venus flyby (test_threed's, eps 0.01, max_days 1500) in
    the orbit frame: the analytic optimum's exact 3-D miss 7.5e-5 AU within semi3's expected error
    2.2e-4 (valid; the ecliptic frame's optimum misses by 0.0169 AU, invalid: measured), and the
    refined controls, propagated independently in the orbit frame (scipy DOP853, Cartesian), end
    within 1e-8 AU of the real Venus. 16 s."""
    d = copy.deepcopy(VENUS)
    d["model"]["epsilon"], d["target"]["max_days"], d["thrust"]["frame"] = 0.01, 1500, "orbit"
    row = O.solve_case(d)
    assert row["status"] == "optimal" and row["valid"] and row["valid_refined"], row["validity"]
    assert row["miss_numeric"] < min(2e-4, row["expected_error"]), (row["miss_numeric"], row["expected_error"])
    pos, _vel, t_days, _pr = _independent_arrival(row, "scipy", scn=d)
    jd = ephemeris.julian_date(d["departure"]["date"]) + t_days
    assert float(jd) == pytest.approx(row["arrival_jd_refined"], abs=1e-7)
    assert np.linalg.norm(pos - ephemeris.state("venus", row["arrival_jd_refined"])[0]) < 1e-8


def test_thrust_frame_key_checked():
    raw = _mars3d("2030-07-21", "sideways")
    with pytest.raises(Exception) as exc:
        validate_mapping(raw, "x.yaml")
    assert "thrust.frame" in str(exc.value) and "x.yaml" in str(exc.value)


def test_section_vii_psi_in_the_orbit_frame_has_no_coupling():
    """outofplane.psi (the first-order methods' psi) in the orbit frame: eq. (116) without the eta a0 A
    terms. From psi0 = 0.01 with no normal thrust (xi = 0) the ecliptic frame's amplitude decays as
    exp(-eta I / 2) over the arc while the orbit frame's keeps |A| = 0.01 (a tilted plane stays tilted
    when the thrust lies in it)."""
    from astral.analytic.outofplane import psi
    ecl, orb = (psi(ALPHA, 0.02, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.01, 0.0, 15.0, frame=f) for f in ("ecliptic", "orbit"))
    amp = lambda s: math.hypot(float(s.A1), float(s.A2))
    assert amp(orb) == pytest.approx(0.01, rel=1e-12) and amp(ecl) < 0.9 * 0.01, (amp(orb), amp(ecl))


MARS_TO_EARTH = dict(name="mars-earth-3d", model=dict(alpha=1.4, epsilon=0.03),
                     thrust=dict(frame="orbit", arcs=[dict(angle_deg=0, revs=0.3), dict(coast=True, revs=0.2)]),
                     departure=dict(body="mars", date="2030-07-01", vinf_kms=2.0),
                     target=dict(body="earth", mode="flyby", max_days=900, planar=False),
                     optimize=dict(objective="min_time", vary=["arcs[0].angle_deg", "arcs[0].revs", "vinf_kms",
                                                               "vinf_angle_deg"],
                                   bounds=dict(vinf_kms=[0, 2], vinf_angle_deg=[-90, 90]), refine=True))


def test_3d_departure_from_an_inclined_body_starts_at_the_body():
    """A 3-D target in the orbit thrust frame departs from the real body, in its own orbit plane:
    Mars on 2030-07-01 is 0.0275 AU off the ecliptic, and the departure was its ecliptic projection
    (0.0275 AU = 4.1e6 km from Mars, 7 Mars spheres of influence). The refined Mars -> Earth flyby's
    columns, flown independently from Mars' real state (scipy DOP853, the frame computed in the
    test), end on the real Earth to 1e-9 AU (measured 1e-12; from the projection the same controls
    miss by 0.03 AU: the previous code's row, checked, fails here). The ecliptic thrust frame keeps
    the projection, so a non-Earth departure there is refused."""
    row = O.solve_case(MARS_TO_EARTH)
    assert row["status"] == "optimal" and row["valid_refined"], row["message"]
    assert row["miss_numeric_refined"] < 1e-8
    pos, _vel, t_days, _pr = _independent_arrival(row, "scipy", scn=MARS_TO_EARTH)
    assert ephemeris.julian_date("2030-07-01") + t_days == pytest.approx(row["arrival_jd_refined"], abs=1e-7)
    assert np.linalg.norm(pos - ephemeris.state("earth", row["arrival_jd_refined"])[0]) < 1e-9
    bad = copy.deepcopy(MARS_TO_EARTH)
    bad["thrust"]["frame"] = "ecliptic"
    with pytest.raises(Exception, match="thrust.frame"):
        validate_mapping(bad, "<mars-earth>")
