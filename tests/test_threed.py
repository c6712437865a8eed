"""3-D planet targets (target.planar: false): the numeric re-check and the refine against the
planet's real (inclined) ephemeris position, checked by an independent propagation; planar
runs unchanged; the key refused where it does not belong."""
import copy
import math

import numpy as np
import pytest

from astral import ephemeris
from astral import optimize as O
from astral.constants import days_from_t
from astral.core.elements import (
    add_excess_velocity,
    physical_from_state,
    state_from_physical,
)
from astral.ephemeris import speed_unit_kms
from astral.problem import Arc, Direction, Problem, State
from astral.propagate import end_state, end_state_3d, taylor
from astral.propagate.cartesian import initial_state
from astral.settings import Settings

EPS = 0.03
# tests/test_optimize_body.py's Mars flyby with the launch free (2 km/s at most): a plane change
# by thrust alone at eps = 0.03 does not reach Mars' latitude (z = -0.027 AU at this arrival)
MARS = dict(name="mars-3d", model=dict(alpha=1.4, epsilon=EPS),
            thrust=dict(arcs=[dict(angle_deg=0, revs=0.3), dict(coast=True, revs=0.2)]),
            departure=dict(body="earth", date="2030-10-01", vinf_kms=2.0),
            target=dict(body="mars", mode="flyby", max_days=900),
            optimize=dict(objective="min_time", vary=["arcs[0].angle_deg", "arcs[0].revs", "vinf_kms",
                                                      "vinf_angle_deg"]))


def mars(planar=None, refine=False):
    d = copy.deepcopy(MARS)
    if planar is not None:
        d["target"]["planar"] = planar
    d["optimize"]["refine"] = refine
    return d


@pytest.fixture(scope="module")
def row3d():
    return O.solve_case(mars(planar=False, refine=True))


def _independent_arrival(row, integrator, scn=MARS, kinds=("thrust", "coast")):
    """Ecliptic J2000 position [AU] and velocity [km/s] at the end of the row's refined trajectory,
    rebuilt from its columns alone (the departure: in the ecliptic thrust frame the departure
    body's ecliptic projection, in the orbit frame the body's real state in its own orbit plane
    -- x along its radius vector, z along r x v, computed here from ephemeris.state --; the launch
    excess velocity at vinf_angle_deg in the plane and vinf_elevation_deg out of it, the arcs'
    angles, elevations and lengths) and propagated by the exact 3-D judge with `integrator`; the
    flight time [days]; the Problem."""
    body = scn["departure"].get("body", "earth")
    dep = ephemeris.departure_state(body, scn["departure"]["date"], r0_au=1.0)   # model.r0_au default
    r0_au = float(dep.r0_au)
    V = float(speed_unit_kms(r0_au))
    r, vr, vt = (float(c) for c in physical_from_state(dep.u, dep.du, dep.k))
    c, s = math.cos(float(dep.lon0_rad)), math.sin(float(dep.lon0_rad))
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])        # departure frame -> ecliptic
    if scn["thrust"].get("frame", "ecliptic") == "orbit":
        rb, vb = ephemeris.state(body, float(dep.jd))
        ex = rb / np.linalg.norm(rb)
        ez = np.cross(rb, vb) / np.linalg.norm(np.cross(rb, vb))
        rot = np.array([ex, np.cross(ez, ex), ez]).T
        vv = rot.T @ vb * ephemeris.AU_PER_DAY_KMS / V
        r, vr, vt = float(np.linalg.norm(rb)) / r0_au, float(vv[0]), float(vv[1])
    vinf, dec = row["vinf_kms_refined"] / V, math.radians(row["vinf_elevation_deg_refined"])
    vr, vt = add_excess_velocity(vr, vt, vinf * math.cos(dec), math.radians(row["vinf_angle_deg_refined"]))
    u, du, k = (float(c) for c in state_from_physical(r, vr, vt))
    init = State(u, du, k, 0.0, 0.0, vinf * math.sin(dec) / vt)
    frame = scn["thrust"].get("frame", "ecliptic")
    arcs = tuple(Arc(2 * math.pi * row[f"arc{i}_revs_refined"], None if kind == "coast" else Direction.from_angles(
        row[f"arc{i}_angle_deg_refined"], row[f"arc{i}_elevation_deg_refined"], frame)) for i, kind in enumerate(kinds))
    pr = Problem(alpha=scn["model"]["alpha"], eps=scn["model"]["epsilon"], arcs=arcs, initial=init,
                 phi_end=sum(a.phi_len for a in arcs), r0_au=r0_au)
    end = end_state_3d(pr, settings=Settings(integrator=integrator), integrator=integrator)
    assert end.status == "ok", end.message
    return rot @ end.r * r0_au, rot @ end.v * V, float(days_from_t(end.t, r0_au)), pr


def test_3d_refined_flyby_reaches_the_real_planet(row3d):
    """A refined 3-D flyby lands on Mars' real (inclined) position: the row's refined variables,
    propagated independently (scipy DOP853 on the Cartesian equations; the refine shoots on
    heyoka), end within 1e-9 AU of ephemeris.state('mars') at departure + the flight time; its
    z_end_au is Mars' ecliptic z at arrival_jd_refined (-0.0275 AU here: a planar solution
    misses by that much)."""
    row = row3d
    assert row["status"] == "optimal", row["message"]
    assert row["frame"] == "3-D"
    assert row["miss_numeric_refined"] < 1e-8                      # r0 (~AU), the refine's tolerance
    pos, _vel, t_days, _pr = _independent_arrival(row, "scipy")
    jd = ephemeris.julian_date(MARS["departure"]["date"]) + t_days
    assert float(jd) == pytest.approx(row["arrival_jd_refined"], abs=1e-7)
    mars_pos = ephemeris.state("mars", row["arrival_jd_refined"])[0]
    assert np.linalg.norm(pos - mars_pos) < 1e-9
    assert row["z_end_au"] == pytest.approx(float(mars_pos[2]), abs=1e-9)
    assert row["x_end_au"] == pytest.approx(float(mars_pos[0]), abs=1e-9)
    assert abs(row["z_end_au"]) > 0.01                             # out of the ecliptic for real
    assert row["valid_refined"]


def test_3d_analytic_optimum_carries_the_planet_latitude(row3d):
    """The 3-D NLP (section VII's psi with the thrust and launch elevations free): its analytic end
    is on Mars' real position at arrival_jd (miss < 1e-8 after the conic's re-osculation; psi_end
    = Mars' latitude), and it is honest: the exact 3-D re-propagation misses by 0.0023 AU
    (measured; < 0.01 AU and below semi3's expected error 0.006 AU at eps = 0.03), the flight
    time within 0.5 % of the refined one (measured 0.013 %), inside psi_domain (valid). The row's
    r_end_numeric is the same exact judge's radius (the analytic end is on Mars, so it is within
    miss_numeric of r_end: measured 0.01-0.63 miss_numeric over the 19 dates of sep-mars-2030-3d;
    from eq. (15), the judge before, it was 0.5-13 miss_numeric away, 0.019 AU at most)."""
    row = row3d
    assert row["miss"] < 1e-8
    assert abs(row["r_end_numeric"] - row["r_end"]) < row["miss_numeric"]
    p = ephemeris.state("mars", row["arrival_jd"])[0]
    assert math.degrees(math.asin(p[2] / np.linalg.norm(p))) == pytest.approx(row["psi_end_deg"], abs=1e-6)
    assert row["miss_numeric"] < min(0.01, row["expected_error"])
    assert abs(row["t_days"] - row["t_days_refined"]) < 0.005 * row["t_days_refined"]
    assert row["valid"], row["validity"]
    assert row["vinf_elevation_deg"] != 0.0 and row["arc0_elevation_deg"] != 0.0


VENUS = dict(name="venus-3d", model=dict(alpha=1.4, epsilon=EPS),
             thrust=dict(arcs=[dict(angle_deg=0, revs=0.3), dict(coast=True, revs=0.2)]),
             departure=dict(body="earth", date="2030-01-01", vinf_kms=1.5),
             target=dict(body="venus", mode="flyby", max_days=600, planar=False),
             optimize=dict(objective="min_time", vary=["arcs[0].angle_deg", "arcs[0].revs", "vinf_kms",
                                                       "vinf_angle_deg"], refine=True))


def test_3d_refined_venus_flyby_reaches_the_real_planet():
    """Venus (inclination 3.4 deg, inside Earth's orbit: the default bounds thrust against the
    motion) in 3-D with the default bounds: the refined controls, propagated independently
    (scipy DOP853, Cartesian), end within 1e-8 AU of ephemeris.state('venus') at the refined
    arrival, 0.0124 AU below the ecliptic (measured); the analytic optimum's exact re-propagation
    misses by 0.0035 AU, within semi3's expected error at eps = 0.03 (0.0041, measured), and its
    flight time is within 0.1 % of the refined one (426.25 vs 426.37 d, measured). 15 s."""
    row = O.solve_case(copy.deepcopy(VENUS))
    assert row["status"] == "optimal" and row["frame"] == "3-D", row["message"]
    assert row["valid"] and row["valid_refined"], row["validity"]
    assert row["miss_numeric"] < row["expected_error"]
    assert abs(row["t_days"] - row["t_days_refined"]) < 1e-3 * row["t_days_refined"]
    pos, _vel, t_days, _pr = _independent_arrival(row, "scipy", scn=VENUS)
    jd = ephemeris.julian_date(VENUS["departure"]["date"]) + t_days
    assert float(jd) == pytest.approx(row["arrival_jd_refined"], abs=1e-7)
    venus = ephemeris.state("venus", row["arrival_jd_refined"])[0]
    assert np.linalg.norm(pos - venus) < 1e-8
    assert row["z_end_au"] == pytest.approx(float(venus[2]), abs=1e-8) and abs(row["z_end_au"]) > 0.005


def test_exact_3d_judges_agree_and_match_eq15_in_the_plane():
    """end_state_3d on heyoka and on DOP853 agree to 1e-10 with the thrust out of the plane; with
    it in the plane the Cartesian end is eq. (15)'s (taylor judge) to 1e-10, and eq. (15)'s
    small-psi approximation is off the exact 3-D end by O(psi^2) when xi != 0 (> 1e-6 here), so
    the judge's end_state of that problem is the exact one (tests/test_exact_judge.py)."""
    arcs = (Arc(3.0, Direction.from_angles(10, 20)), Arc(1.5, None))
    pr = Problem(alpha=1.4, eps=0.03, arcs=arcs, initial=State(1.0, 0.02, 0.95), phi_end=4.5)
    a, b = end_state_3d(pr, integrator="heyoka"), end_state_3d(pr, integrator="scipy")
    assert np.max(np.abs(a.r - b.r)) < 1e-10 and abs(a.t - b.t) < 1e-10
    u, du, k, t, psi, dpsi, phi, _st = taylor.end_state(pr)
    assert abs(math.asin(a.r[2] / np.linalg.norm(a.r)) - psi) > 1e-6
    u, du, k, t, psi, dpsi, phi, _st = end_state(pr)
    np.testing.assert_allclose(a.r, initial_state(u, du, k, psi, dpsi, phi)[:3], atol=1e-10)
    assert a.t == pytest.approx(t, abs=1e-10)
    flat = pr.with_(arcs=(Arc(3.0, Direction.from_angles(10, 0)), Arc(1.5, None)))
    c = end_state_3d(flat)
    u, du, k, t, psi, dpsi, phi, _st = end_state(flat)
    np.testing.assert_allclose(c.r, initial_state(u, du, k, 0.0, 0.0, phi)[:3], atol=1e-10)
    assert c.t == pytest.approx(t, abs=1e-10)


def test_planar_rows_unchanged_and_in_the_ecliptic():
    """No target.planar key and planar: true give the same row (frame 'planar'); its arrival
    position x/y_end_au is the analytic end in the ecliptic (z_end_au = 0: the trajectory never
    leaves it), on Mars' ecliptic projection to the analytic miss."""
    a, b = O.solve_case(mars()), O.solve_case(mars(planar=True))
    assert a["status"] == "optimal", a["message"]
    keys = [k for k in a if "ms" not in k]
    np.testing.assert_equal({k: a[k] for k in keys}, {k: b[k] for k in keys})   # NaN == NaN
    assert a["frame"] == "planar" and a["z_end_au"] == 0.0
    assert "miss_numeric_planar" not in a
    p = ephemeris.state("mars", a["arrival_jd"])[0]
    assert math.hypot(a["x_end_au"] - p[0], a["y_end_au"] - p[1]) < 1e-6
    assert math.hypot(a["x_end_au"], a["y_end_au"]) == pytest.approx(a["r_end"], rel=1e-12)


def test_planar_key_needs_a_planet_target(tmp_path):
    """target.planar with a radius target: exit 2 naming the file and the key path."""
    import yaml
    from click.testing import CliRunner

    from astral.cli import main
    d = dict(name="bad", model=dict(alpha=1.4, epsilon=EPS), thrust=dict(angle_deg=0),
             target=dict(radius=1.5, planar=True), optimize=dict(objective="min_time", vary=["angle_deg"]))
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(d))
    for cmd in (["validate", str(f)], ["optimize", str(f)]):
        res = CliRunner().invoke(main, cmd)
        assert res.exit_code == 2
        assert "bad.yaml" in res.output and "target.planar" in res.output
    f.write_text(yaml.safe_dump(dict(d, target=dict(body="mars", planar="no"))))
    res = CliRunner().invoke(main, ["validate", str(f)])
    assert res.exit_code == 2 and "target.planar" in res.output


def test_out_of_plane_domain_is_in_validity():
    """Where section VII's psi leaves its domain (e^2 > eps with |xi| > eps: a 5 km/s launch, e up
    to 0.18, the thrust elevation held at >= 20 deg by its bounds) a `second` optimum stays optimal
    but is valid = False with outofplane.psi_domain's reason. The default method (semi3) takes psi
    from the all-e averaged solution (semi_psi), where that clause does not apply: the same case
    carries no section-VII reason (its row is invalid for its numeric miss, 0.0100 AU against the
    expected 0.0064 AU at eps = 0.03, the same as with section VII's psi: 0.0096 AU; the
    out-of-plane part is not what limits it)."""
    d = mars(planar=False)
    d["departure"]["vinf_kms"] = 5.0
    d["optimize"]["bounds"] = {"vinf_kms": [0, 5], "elevation_deg": [20, 60]}
    old = copy.deepcopy(d)
    old["optimize"]["method"] = "second"
    for scn, method in ((old, "second"), (d, "semi3")):
        row = O.solve_case(scn)
        assert row["status"] == "optimal", row["message"]
        assert row["arc0_elevation_deg"] == pytest.approx(20.0, abs=1e-6)
        assert row["method"] == method
        assert not row["valid"]
        assert ("neither e small" in row["validity"]) == (method == "second"), row["validity"]


def test_3d_rendezvous_nlp_and_refine_match_position_and_velocity(rendezvous_3d):
    """A 3-D Mars rendezvous (thrust-coast-thrust, eps = 0.05, launch up to 1 km/s). The NLP is
    3-D: the arcs' and the launch's elevations free, psi at arrival on Mars' latitude and dpsi/dphi
    on its rate (the out-of-plane velocity). Its analytic optimum's 3-D numeric miss (exact 3-D
    propagation against the real ephemeris) is within the method's expected error -- measured
    0.016 AU against 0.024 AU at this eps (eps_local above 0.05: `valid` is False there) -- and
    below Mars' distance from the ecliptic, which the planar NLP's optimum (the continuation's
    start) misses by at least. Then refined by shooting on the exact 3-D propagation, checked by
    an independent DOP853 propagation of the row's refined variables: the position within 1e-8 AU
    of Mars' real one, the velocity within 1e-7 km/s of the central difference (h = 0.25 d) of
    the ephemeris positions the refine matches (itself within 1e-4 km/s of their exact derivative)."""
    d = rendezvous_3d
    row = O.solve_case(d)
    assert row["status"] == "optimal", row["message"]
    assert row["frame"] == "3-D" and "miss_numeric_planar" not in row
    assert {"arc0_elevation_deg", "arc2_elevation_deg", "vinf_elevation_deg"} <= set(row)
    # the NLP's own match at its arrival (the planet's conic re-osculated there): position to its
    # convergence (measured 2.4e-9); velocity to the ephemeris' own inconsistency, plan94's velocity
    # against the derivative of its positions the conic is built from, up to 3.6 m/s (set_conic;
    # measured 1.8 m/s); psi on Mars' real latitude at that epoch (measured 1.5e-9 deg)
    assert row["miss"] < 1e-7 and row["miss_v_kms"] < 0.0036
    p = ephemeris.state("mars", row["arrival_jd"])[0]
    assert abs(row["psi_end_deg"] - math.degrees(math.asin(p[2] / np.linalg.norm(p)))) < 1e-6
    assert row["miss_numeric"] < row["expected_error"] and row["miss_numeric"] < abs(row["z_planet_au"])
    assert row["miss_numeric_refined"] < 1e-8 and row["miss_v_kms_numeric_refined"] < 1e-7
    pos, vel, _t, _pr = _independent_arrival(row, "scipy", d, ("thrust", "coast", "thrust"))
    jd = row["arrival_jd_refined"]
    assert np.linalg.norm(pos - ephemeris.state("mars", jd)[0]) < 1e-8
    h = 0.25
    v_cd = (ephemeris.state("mars", jd + h)[0] - ephemeris.state("mars", jd - h)[0]) / (2 * h) * ephemeris.AU_PER_DAY_KMS
    assert np.linalg.norm(vel - v_cd) < 1e-7
    v_rich = (4 * v_cd - (ephemeris.state("mars", jd + 2 * h)[0] - ephemeris.state("mars", jd - 2 * h)[0])
              / (4 * h) * ephemeris.AU_PER_DAY_KMS) / 3
    assert np.linalg.norm(v_cd - v_rich) < 1e-4


def test_3d_window_date_of_the_780_day_family_is_found():
    """sep-mars-2030-3d on 2030-08-20: the 780-day family in 3-D is an ill-conditioned NLP (IPOPT's
    dual infeasibility reaches 1e10-1e20 from most grid starts, with either psi). With semi_psi's
    psi every grid start failed there (a false 'infeasible', best solve 9.6e-4 off), while IPOPT
    from the section-VII optimum converges at once (787.08 d): a failed 3-D start is retried with
    its elevation set onto the planet's latitude (ThreeDTargets._fit_latitude), which finds it.
    Measured: 787.08 d analytic, 788.69 d refined (section VII's psi: 788.05 / 788.69)."""
    d = mars(planar=False)
    d["departure"]["date"] = "2030-08-20"
    d["model"]["epsilon"] = 0.03
    d["thrust"] = dict(arcs=[dict(angle_deg=0, revs=0.3), dict(coast=True, revs=0.2)])
    d["optimize"]["bounds"] = {"vinf_kms": [0, 2], "vinf_angle_deg": [-90, 90]}
    row = O.solve_case(d)
    assert row["status"] == "optimal", row["message"]
    assert row["t_days"] == pytest.approx(787.08, abs=0.5)


def test_3d_launch_in_the_orbit_plane():
    """model3d.plane_state / longitude against the exact 3-D judge on a coast after a launch 2 km/s
    out of the ecliptic (i = 3.8 deg, e ~ 0.1): eq. (15)'s in-plane part (cos psi = 1, H_z only) is off
    by 7.0e-3 in r and 0.048 T1 in t after 4 rad, 9.1e-3 and 0.14 T1 after 2.5 revolutions (measured);
    the conic of the orbit-plane H, read at the in-plane angle of the judge's longitude, by 2.2e-7 /
    2.9e-6 (the O(i^4) of longitude()) and to rounding where sin 2w = 0. Asserted: 10x those, and the
    old model still that far off (so the test sees the correction)."""
    from astral.core.elements import state_from_physical
    from astral.core.kepler import kepler_coast
    from astral.optimize import model3d
    from astral.problem import Arc, Problem, State
    from astral.propagate import end_state_3d
    vn = 2.0 / 29.78                         # 2 km/s normal to the ecliptic, in circular speeds at 1 AU
    u0, du0, k0 = (float(v) for v in state_from_physical(1.0, 0.02, 1.05))
    dpsi0 = vn / (u0 / k0 ** 0.5)
    for lam, r_tol, t_tol in ((4.0, 2.2e-6, 2.9e-5), (5.0 * np.pi, 1e-10, 1e-9)):
        pr = Problem(alpha=1.4, eps=0.01, arcs=(Arc(lam, None),), initial=State(u0, du0, k0, 0.0, 0.0, dpsi0),
                     phi_end=lam)
        ex = end_state_3d(pr)
        assert ex.status == "ok"
        r_ex = float(np.linalg.norm(ex.r))
        uo, _, _, to = kepler_coast(u0, du0, k0, lam)
        assert abs(1.0 / uo / r_ex - 1.0) > 3e-3 and abs(to - ex.t) > 0.03     # eq. (15)'s in-plane part
        u, du, k, psi, dpsi = model3d.plane_state(u0, du0, k0, 0.0, dpsi0)
        L = lam
        for _ in range(4):                   # the in-plane angle whose longitude is the judge's stop
            p, dp = model3d.psi_coast(psi, dpsi, L)
            L = lam + 0.5 * p * dp
        un, _, _, tn = kepler_coast(u, du, k, L)
        assert abs(1.0 / un / r_ex - 1.0) < r_tol and abs(tn - ex.t) < t_tol, (lam, 1.0 / un / r_ex - 1.0, tn - ex.t)


def mars3d_window_date(date, frame="ecliptic"):
    """scenarios/sep-mars-2030-3d.yaml as one case on date, refine off, the thrust in frame (the
    tests here measured the ecliptic frame's model; the scenario flies the orbit frame)."""
    import yaml
    from pathlib import Path
    raw = yaml.safe_load((Path(__file__).resolve().parents[1] / "scenarios" / "sep-mars-2030-3d.yaml").read_text())
    raw.pop("scan")
    raw["optimize"]["refine"] = False
    raw["departure"]["date"] = date
    raw["thrust"]["frame"] = frame
    return raw


def test_3d_mars_flyby_in_the_orbit_plane_is_within_its_error():
    """sep-mars-2030-3d on 2030-09-19 (refine off): with the arcs started in the orbit's own plane
    (model3d.plane_state) the analytic optimum misses the real Mars by 4.8e-4 AU in the exact 3-D
    judge, against 3.5e-3 AU with eq. (15)'s ecliptic-plane start (measured before the change); semi3's
    expected error there is 6.0e-3. Asserted: 2.5x the measured miss, so the old model fails it."""
    raw = mars3d_window_date("2030-09-19")
    row = O.solve_case(raw)
    assert row["status"] == "optimal" and row["frame"] == "3-D" and row["valid"], row["validity"]
    assert row["miss_numeric"] < 1.2e-3 < row["expected_error"], (row["miss_numeric"], row["expected_error"])


def test_multistart_never_worse_on_a_3d_flyby():
    """optimize.multistart runs the single start's search first (its candidates and rescue starts),
    then the dense grid's other starts (PlanetTargets._solve_body). Before, the dense grid's own
    window replaced the single start's: on sep-mars-2030-3d's 2030-09-19 one start gives 320.4 days
    and multistart 3 gave 390.2 (measured; 08-10 / 08-20: 789 / 787 against 826 / 830)."""
    raw = mars3d_window_date("2030-09-19")
    one = O.solve_case(copy.deepcopy(raw))
    raw["optimize"]["multistart"] = 3
    many = O.solve_case(raw)
    assert one["status"] == many["status"] == "optimal" and one["t_days"] < 330.0, one["t_days"]
    assert many["t_days"] <= one["t_days"] * (1.0 + 1e-9) and many["starts"] > one["starts"], (one["t_days"], many["t_days"])


def test_3d_cell_whose_refine_fails_is_solved_from_the_planar_optimum(solve_full):
    """A 3-D porkchop cell (sep-mars-2030-porkchop with target.planar: false, thrust.frame: orbit;
    2030-07-01 + 800 d, min_epsilon): its grid's analytic 3-D optimum is eps 0.27 with the thrust
    radial (on its bound), far outside the domain, and its refine did not converge (the row was
    `failed`, a blank cell: measured before the change, benchmarks/reports/porkchop-3d.md). A 3-D
    row that fails is now solved once more from the planar optimum (eps 0.0216 there): optimal,
    valid, refined at eps 0.0261 (measured), its refined columns reaching the real Mars, flown
    independently by DOP853 from Earth's real state. That path is the full harmonic tier's; on the
    default (fast) tier the first 3-D solve finds the domain's optimum itself (eps 0.0260, measured)
    and refines it to the same exact trajectory (eps_refined within 1e-4)."""
    import yaml
    from pathlib import Path
    raw = yaml.safe_load((Path(__file__).resolve().parents[1] / "scenarios" / "sep-mars-2030-porkchop.yaml").read_text())
    raw.pop("scan")
    raw["target"].update(planar=False, days=800)
    raw["thrust"]["frame"] = "orbit"
    raw["departure"]["date"] = "2030-07-01"
    row = solve_full(copy.deepcopy(raw))
    assert row["status"] == "optimal", row["message"]
    assert row["start"] == "planar optimum" and row["frame"] == "3-D"
    fast = O.solve_case(copy.deepcopy(raw))
    assert fast["status"] == "optimal" and fast["valid"] and fast["valid_refined"], fast["validity"]
    assert fast["epsilon_refined"] == pytest.approx(row["epsilon_refined"], rel=1e-4)
    assert row["valid"] and row["valid_refined"], row["validity"]
    assert 0.02 < row["epsilon_refined"] < 0.03 and row["miss_numeric_refined"] < 1e-8
    flown = dict(raw, model=dict(raw["model"], epsilon=row["epsilon_refined"]))
    pos, _vel, t_days, _pr = _independent_arrival(row, "scipy", scn=flown)
    assert t_days == pytest.approx(800.0, abs=1e-6)
    mars_pos = ephemeris.state("mars", row["arrival_jd_refined"])[0]
    assert np.linalg.norm(pos - mars_pos) < 1e-9
