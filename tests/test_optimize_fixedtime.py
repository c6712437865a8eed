"""Fixed times of flight (target.days) for planet and point targets: the min_epsilon,
min_vinf, min_dv and feasible objectives with the time fixed, their numeric re-check and
refine (heyoka shooting with the time fixed), the validation of the new keys, and inner-planet
targets (Venus) with the default bounds."""
import copy
import datetime as dt
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from click.testing import CliRunner

from astral import optimize as O
from astral.cli import main
from astral.constants import G0_M_S2, kms_from_v
from astral.optimize import options
from astral.optimize.shooting import Memo, kkt_residual, gauss_newton_match, shoot_solve

MARS = dict(name="mars-fixed", model=dict(alpha=1.4, epsilon=0.03),
            thrust=dict(arcs=[dict(angle_deg=0, revs=0.3), dict(coast=True, revs=0.2)]),
            departure=dict(body="earth", date="2030-10-29", vinf_kms=2.0),
            target=dict(body="mars", mode="flyby", days=600),
            optimize=dict(objective="min_epsilon", vary=["arcs[0].angle_deg", "arcs[0].revs", "vinf_angle_deg"]))


def mars(model=None, departure=None, target=None, **opt):
    d = copy.deepcopy(MARS)
    d["model"].update(model or {})
    d["departure"].update(departure or {})
    d["target"].update(target or {})
    d["optimize"].update(opt)
    return d


def days_between(a, b):
    return (dt.date.fromisoformat(b) - dt.date.fromisoformat(a)).days


@pytest.fixture(scope="module")
def min_eps_row():
    return O.solve_case(mars(refine=True))


def test_min_epsilon_at_a_fixed_time_is_refined_exactly(min_eps_row):
    """Mars in exactly 600 days from 2030-10-29: the analytic optimum arrives at departure + 600 d
    on the planet (miss < MISS_TOL), its numeric re-check is within the method's expected error
    (valid), and the refine (SLSQP on log eps subject to the numeric match, time fixed) reaches
    the real planet at 600 days. Analytic vs refined epsilon: measured 1.1e-3 relative
    (0.96 eps^2) on this cell, at most 6.01 eps^2 (median 0.17) over the 70 valid cells of
    benchmarks/bench_porkchop.py's 10 x 10 map; bound 7.5 eps^2 (semi3's O(eps^2) time error)."""
    r = min_eps_row
    assert r["status"] == "optimal", r["message"]
    assert r["objective_name"] == "min_epsilon" and r["objective"] == r["epsilon"]
    assert r["t_days"] == pytest.approx(600.0, rel=1e-9)
    assert days_between(r["departure"], r["arrival"]) == 600
    assert r["miss"] < options.MISS_TOL
    assert r["valid"], r["validity"]
    assert r["miss_numeric"] <= r["expected_error"]
    assert r["valid_refined"] and r["miss_numeric_refined"] < options.REFINE_TOL
    assert r["t_days_refined"] == pytest.approx(600.0, rel=1e-8)
    eps = r["epsilon"]
    assert r["objective_refined"] == r["epsilon_refined"]
    assert abs(r["epsilon_refined"] / eps - 1.0) < 7.5 * eps ** 2


def test_min_epsilon_is_the_smallest_thrust_that_makes_it(min_eps_row):
    """The same cell with epsilon fixed 3 % below the minimum (objective feasible) is infeasible,
    naming the fixed time, with the fixed arrival in the row. (Above the minimum the feasible
    search from the grid is not reliable: at 1.03 and 1.1 x the minimum it found the cell
    with some start settings and not with others -- a known limit, in the report.)"""
    eps = min_eps_row["epsilon"]
    lo = O.solve_case(mars(model=dict(epsilon=0.97 * eps), objective="feasible"))
    assert lo["status"] == "infeasible" and "fixed time of flight 600 days" in lo["message"]
    assert days_between(lo["departure"], lo["arrival"]) == 600


def test_a_limited_memory_hessian_finds_the_same_minimum_without_second_derivatives(min_eps_row):
    """optimize.hessian: limited-memory: IPOPT's L-BFGS approximation, so the NLP builds no
    Hessian of the Lagrangian (no nlp_hess_l function; its build took 0.45 s against 1.04 s on the
    porkchop shape, measured), and on this cell it ends at the exact Hessian's analytic minimum
    (measured 9e-13 relative, 0.74 s against 1.6 s). It is a local search like the exact one, not
    the same one: on benchmarks/bench_porkchop.py's 10 x 10 map 91 of 100 cells end at the same
    minimum, and where they differ either one can be lower (the report) -- hence tol 1e-9 on this
    cell, and the default stays exact."""
    from astral.scenario import validate_mapping
    d = mars(hessian="limited-memory")
    opt = O.OptimizerCache().for_scenario(validate_mapping(copy.deepcopy(d), "<lm>"))
    assert opt.shape.hessian == "limited-memory"
    assert not opt.solver.has_function("nlp_hess_l") and opt.solver.has_function("nlp_grad")
    r = O.solve_case(d)
    assert r["status"] == "optimal" and r["valid"], r["message"]
    assert r["epsilon"] == pytest.approx(min_eps_row["epsilon"], rel=1e-9)
    exact = O.OptimizerCache().for_scenario(validate_mapping(mars(), "<exact>"))
    assert exact.solver.has_function("nlp_hess_l")                  # the default: exact second derivatives


def test_fixed_time_at_the_min_time_flight_time_is_the_min_time_trajectory():
    """A min-time Mars flyby (2 free variables and the last arc: 3 unknowns for r, phi) gives t*;
    the feasible case with target.days = t* (1 + 1e-5) (3 equations) is the same trajectory. t*
    is the minimum of t along the curve of flybys, so t = t* touches that curve (a double root)
    and t* (1 + d) has two roots O(sqrt(d)) apart: measured 7.7e-4 relative in the angle at
    d = 1e-5, bound 1e-2 (arc lengths: 1e-2 of the revolutions); the arrival (r, phi) agrees to 1e-4."""
    base = mars(departure=dict(date="2030-10-01", vinf_kms=0.0), target=dict(max_days=900),
                objective="min_time", vary=["arcs[0].angle_deg", "arcs[0].revs"])
    del base["target"]["days"]
    r0 = O.solve_case(base)
    assert r0["status"] == "optimal", r0["message"]
    d = copy.deepcopy(base)
    d["target"] = dict(body="mars", mode="flyby", days=r0["t_days"] * (1 + 1e-5))
    d["optimize"]["objective"] = "feasible"
    r1 = O.solve_case(d)
    assert r1["status"] == "optimal", r1["message"]
    assert r1["miss"] < options.MISS_TOL and r1["t_days"] == pytest.approx(r0["t_days"] * (1 + 1e-5), rel=1e-12)
    for k in ("phi_end", "r_end"):
        assert r1[k] == pytest.approx(r0[k], rel=1e-4), k
    assert r1["angle_deg"] == pytest.approx(r0["angle_deg"], rel=1e-2)
    for k in ("arc0_revs", "arc1_revs"):              # measured 4.5e-3 revs (of 0.81) apart
        assert r1[k] == pytest.approx(r0[k], abs=1e-2 * r0["revs"]), k


def test_min_vinf_at_a_fixed_time():
    """min_vinf: the launch excess speed is free and minimized (epsilon 0.04, above the 0.034 the
    2 km/s launch needs): below 2 km/s, refined exactly with the time fixed (vinf to 1e-3
    relative: the analytic time error moves it by O(eps^2)), and 5 % less launch speed, fixed,
    does not make it."""
    r = O.solve_case(mars(model=dict(epsilon=0.04), departure=dict(vinf_kms=3.0), objective="min_vinf",
                          refine=True))
    assert r["status"] == "optimal", r["message"]
    assert r["objective"] == r["vinf_kms"] and 0.0 < r["vinf_kms"] < 2.0
    assert r["valid_refined"] and r["miss_numeric_refined"] < options.REFINE_TOL
    assert r["t_days_refined"] == pytest.approx(600.0, rel=1e-8)
    assert r["objective_refined"] == pytest.approx(r["vinf_kms"], rel=1e-3)
    lo = O.solve_case(mars(model=dict(epsilon=0.04), departure=dict(vinf_kms=0.95 * r["vinf_kms"]),
                           objective="feasible"))
    assert lo["status"] == "infeasible"


def test_min_dv_at_a_fixed_time_reports_the_propellant():
    """min_dv with a spacecraft section at a fixed time: the thrust's delta-v and the rocket
    equation's propellant m0 (1 - exp(-dv / (g0 Isp))), recomputed here from dv_kms."""
    d = mars(objective="min_dv", method="linear")     # linear: the dv quadrature builds fast (semi3: 80 s)
    del d["model"]["epsilon"]
    d["spacecraft"] = dict(mass_kg=1000.0, thrust_n=0.25, isp_s=3000.0)
    r = O.solve_case(d)
    assert r["status"] == "optimal", r["message"]
    assert r["t_days"] == pytest.approx(600.0, rel=1e-9) and r["miss"] < options.MISS_TOL
    assert r["dv_kms"] == pytest.approx(kms_from_v(r["dv"]), rel=1e-12) and 1.0 < r["dv_kms"] < 20.0
    assert r["propellant_kg"] == pytest.approx(1000.0 * (1 - math.exp(-r["dv_kms"] * 1e3 / (G0_M_S2 * 3000.0))),
                                               rel=1e-12)


def test_point_target_days_is_point_t_days():
    """target.days on a point target is the same case as target.point.t_days."""
    # the point: where eps = 0.02 transverse thrust from a circular orbit is after 0.8 revs
    # (numeric: r = 1.2850, t = 340.2 days), so min_epsilon is reachable (linear: a fast build)
    d = dict(name="pt", model=dict(alpha=1.4, epsilon=0.02), thrust=dict(angle_deg=0),
             initial=dict(circular=True), target=dict(point=dict(r=1.285, phi_deg=288.0, t_days=340.0),
                                                      max_days=2000),
             optimize=dict(objective="min_epsilon", vary=["angle_deg"], method="linear"))
    r0 = O.solve_case(d)
    d["target"] = dict(point=dict(r=1.285, phi_deg=288.0), days=340.0, max_days=2000)
    r1 = O.solve_case(d)
    assert r0["status"] == "optimal", r0["message"]
    assert r0["t_days"] == pytest.approx(340.0, rel=1e-9) and r0["miss"] < 1e-8
    for k in ("epsilon", "angle_deg", "t_days", "miss"):
        assert r1[k] == r0[k], k


BAD = [
    ("target: {radius: 1.5, days: 300}", "target.days", "planet (target.body) or a point"),
    ("target: {point: {r: 1.3, phi_deg: 20, t_days: 300}, days: 300}", "target.days", "not both"),
    ("target: {radius: 1.5, max_days: 900}\noptimize: {objective: min_vinf}", "optimize.objective",
     "needs a departure section"),
    ("target: {radius: 1.5, max_days: 900}\noptimize: {hessian: lbfgs}", "optimize.hessian",
     "expected 'exact' or 'limited-memory'"),
]


@pytest.mark.parametrize("extra,key,what", BAD)
def test_bad_fixed_time_input_is_refused_alike(tmp_path, extra, key, what):
    """Bad input: exit 2, the file and the key path, no traceback, the same message from
    validate, optimize, scan and plot."""
    p = tmp_path / "bad.yaml"
    p.write_text("name: bad\nmodel: {alpha: 1.4, epsilon: 0.02}\nthrust: {angle_deg: 0}\n"
                 "initial: {circular: true}\n" + extra + "\n")
    outs = []
    for cmd in (["validate", str(p)], ["optimize", str(p)], ["scan", str(p), "-o", str(tmp_path / "o")],
                ["plot", str(p), "-o", str(tmp_path / "x.png")]):
        res = CliRunner().invoke(main, cmd)
        assert res.exit_code == 2, (cmd, res.output)
        assert "Traceback" not in res.output
        outs.append(res.output)
    assert f"{p}" in outs[0] and key in outs[0] and what in outs[0], outs[0]
    assert all(o == outs[0] for o in outs), outs


def test_venus_flyby_with_the_default_bounds():
    """Venus is inside Earth's orbit: the default thrust and launch angles point against the
    motion ([90, 270] deg), so a Venus flyby with v-infinity up to 1.5 km/s is optimal without
    bounds (it was infeasible with [-90, 90]); the numeric re-check is within the method's error
    and the refine reaches Venus (the real ephemeris, planar) to REFINE_TOL."""
    d = dict(name="venus", model=dict(alpha=1.4, epsilon=0.03),
             thrust=dict(arcs=[dict(angle_deg=0, revs=0.3), dict(coast=True, revs=0.2)]),
             departure=dict(body="earth", date="2030-01-01", vinf_kms=1.5),
             target=dict(body="venus", mode="flyby", max_days=600),
             optimize=dict(objective="min_time", vary=["arcs[0].angle_deg", "arcs[0].revs", "vinf_kms",
                                                       "vinf_angle_deg"], refine=True))
    r = O.solve_case(d)
    assert r["status"] == "optimal", r["message"]
    assert 90.0 < r["angle_deg"] < 270.0 and 90.0 <= r["vinf_angle_deg"] <= 270.0
    assert r["r_end"] < 0.75 and r["t_days"] <= 600.0
    assert r["miss_numeric"] <= r["expected_error"] and r["valid"], r["validity"]
    assert r["valid_refined"] and r["miss_numeric_refined"] < options.REFINE_TOL
    assert r["t_days_refined"] == pytest.approx(r["t_days"], rel=1e-2)


def test_a_fixed_arrival_date_is_the_time_of_flight_to_it(tmp_path):
    """target.arrival with scan.departure: each date's row arrives on that date (t_days =
    arrival - departure), and the 2030-10-29 row is, to the bit, the target.days = 600 case's."""
    d = mars()
    del d["target"]["days"]
    d["target"]["arrival"] = "2032-06-20"
    d["scan"] = dict(departure=dict(start="2030-10-19", stop="2030-10-29", step_days=10))
    p = tmp_path / "arr.yaml"
    p.write_text(yaml.safe_dump(d))
    res = CliRunner().invoke(main, ["scan", str(p), "-o", str(tmp_path / "out")])
    assert res.exit_code == 0, res.output
    rows = pd.read_csv(tmp_path / "out" / "mars-fixed.csv").set_index("departure")
    assert list(rows.index) == ["2030-10-19", "2030-10-29"]
    assert (rows["arrival"] == "2032-06-20").all() and (rows["status"] == "optimal").all()
    assert rows["t_days"].tolist() == pytest.approx([610.0, 600.0], rel=1e-9)
    ref = O.solve_case(mars())
    for k in ("epsilon", "angle_deg", "t_days", "vinf_angle_deg", "miss"):
        assert rows.loc["2030-10-29", k] == pytest.approx(ref[k], rel=1e-12, abs=1e-15), k


ARRIVAL_BAD = [
    ("arrival: 2030-10-25", "target.arrival", "is not after the departure date departure.date (2030-10-29)"),
    ("arrival: 2032-06-20, days: 300", "target.arrival", "target.arrival or target.days, not both"),
    ("arrival: 2032-06-20, max_days: 500", "target.max_days", "below the fixed time of flight, 600 days"),
    ("arrival: 2032-02-30", "target.arrival", "not a valid date"),
]


@pytest.mark.parametrize("extra,key,what", ARRIVAL_BAD)
def test_bad_arrival_dates_are_refused_alike(tmp_path, extra, key, what):
    """target.arrival before (or on) the departure, given with target.days, beyond max_days or
    not a date: exit 2 from every command, the file, the key and the reason, no traceback."""
    p = tmp_path / "bad.yaml"
    p.write_text("name: bad\nmodel: {alpha: 1.4, epsilon: 0.03}\n"
                 "thrust: {arcs: [{angle_deg: 0, revs: 0.3}, {coast: true, revs: 0.2}]}\n"
                 "departure: {body: earth, date: 2030-10-29}\n"
                 f"target: {{body: mars, mode: flyby, {extra}}}\noptimize: {{objective: min_epsilon}}\n")
    outs = []
    for cmd in (["validate", str(p)], ["optimize", str(p)], ["scan", str(p), "-o", str(tmp_path / "o")]):
        res = CliRunner().invoke(main, cmd)
        assert res.exit_code == 2 and "Traceback" not in res.output, (cmd, res.output)
        outs.append(res.output)
    assert f"{p}" in outs[0] and key in outs[0] and what in outs[0], outs[0]
    assert all(o == outs[0] for o in outs), outs
    assert not (tmp_path / "o").exists()


def test_shooting_says_when_slsqp_stops_at_its_iteration_limit():
    """shoot_solve's `limited`: min z0^2 + z1^2 subject to z0 + 2 z1 = 1 (a residual, like the
    planet match): 1 SLSQP iteration is not enough (limited, though the polish then satisfies
    the match), the default limit reaches the optimum (0.2, 0.4) and is not limited."""
    shot = Memo(lambda z: (np.array([z[0] + 2.0 * z[1] - 1.0]), ("end", float(z[0]))))
    fobj = lambda z: z[0] ** 2 + z[1] ** 2
    args = (shot, np.array([0.9, 0.9]), np.array([-2.0, -2.0]), np.array([2.0, 2.0]), 1, fobj, np.inf,
            lambda end: 1.0)
    z1, note1, lim1 = shoot_solve(*args, maxiter=1)
    assert lim1 and "Iteration limit" in note1
    assert abs(z1[0] + 2 * z1[1] - 1.0) < 1e-12                     # the match alone is exact
    z, note, lim = shoot_solve(*args)
    assert not lim and np.allclose(z, [0.2, 0.4], atol=1e-6), note


def test_the_650_day_porkchop_cell_finds_the_low_thrust_family_and_refines_it(porkchop_cell):
    """2030-07-01 + 650 days of the porkchop scenario (min_epsilon). With a grid of coast lengths
    (before the grid met the time: Optimizer._coast_for_time) it ended in a family at eps 0.199
    whose refine needed 50 SLSQP iterations (it failed at the old 40-iteration limit); every grid
    point now meets the time, and the search finds a family 2.8x lower: analytic 0.0741, refined
    exactly 0.0713 in 16 iterations (measured). The analytic eps is outside the domain there
    (eps_local 0.095 > 0.05, valid False, and said so) and within 4 % of the refined one."""
    r = O.solve_case(porkchop_cell("2030-07-01", 650))
    assert r["status"] == "optimal" and r["valid_refined"], r["message"]
    assert r["miss_numeric_refined"] < options.REFINE_TOL
    assert "not certified optimal" not in r["validity"]          # SLSQP converged
    assert r["epsilon_refined"] < 0.08                            # not the 0.199 family
    assert r["epsilon"] == pytest.approx(r["epsilon_refined"], rel=0.05)    # 0.0741 vs 0.0713
    assert not r["valid"] and "eps_local" in r["validity"]


def test_the_porkchop_cell_once_called_infeasible_is_reached(porkchop_cell):
    """2030-12-28 + 700 days of the bundled porkchop was `infeasible` (10 IPOPT starts at their
    150-iteration limit from a grid of coast lengths): a false claim. From the grid that meets the
    time it is optimal at eps 0.0246 (numeric miss 1.3e-4 AU) and refined to an exact trajectory
    (measured), the evidence that the target is reachable."""
    r = O.solve_case(porkchop_cell("2030-12-28", 700))
    assert r["status"] == "optimal", r["message"]
    assert r["valid_refined"] and r["miss_numeric_refined"] < options.REFINE_TOL
    assert r["epsilon_refined"] == pytest.approx(0.0246, rel=0.02)


def _move_solver_ends(monkeypatch, slsqp, least_squares):
    """The refine's SLSQP (scipy.optimize.minimize) and least squares made to end the given
    fractions of the way from their real ends to their box's centre; the refine's Newton steps
    (shooting.newton_kkt, which converge on this cell) made to hand over to SLSQP, the path these
    ends are on."""
    import scipy.optimize
    from astral.optimize import shooting
    monkeypatch.setattr(shooting, "newton_kkt", lambda *a, **k: None)

    def moved(real, frac, bounds_of):
        def solve(*a, **k):
            sol = real(*a, **k)
            lo, hi = bounds_of(k)
            sol.x = sol.x + frac * (0.5 * (np.asarray(lo, float) + np.asarray(hi, float)) - sol.x)
            return sol
        return solve
    monkeypatch.setattr(scipy.optimize, "minimize", moved(scipy.optimize.minimize, slsqp,
                                                          lambda k: np.array(k["bounds"]).T))
    monkeypatch.setattr(scipy.optimize, "least_squares", moved(scipy.optimize.least_squares, least_squares,
                                                               lambda k: k["bounds"]))


def test_a_refine_that_least_squares_leaves_just_off_the_planet_is_polished(porkchop_cell, monkeypatch):
    """2030-11-07 + 495 days of the porkchop scenario once had least squares (trf) stop on its step
    tolerance with the match at 9.9e-9 r0, the refined miss 1.04e-8 -- over REFINE_TOL, a `failed`
    row (6 such cells of a 100 x 100 map, benchmarks/reports/porkchop-map.md); Gauss-Newton steps
    from there (shooting.gauss_newton_match) reached 2e-14 in 3. Which cells stop short depends on
    the analytic start to the last bit (the path moved with the tables' fits), so the stop is made
    here: least squares' point is moved off its end by 1e-8 of the way to the box's centre (with the
    shot's exact derivatives two of its evaluations already meet the match, so a short run is no
    longer such a stop), its match is then above GN_FROM, and the refine must finish it -- exact,
    at the optimum the unhindered refine reaches (eps_refined 0.028103). SLSQP's end is moved off
    by 1e-6 of the way first: SLSQP meets the match to the judge's floor here (2e-15), and from
    there no least squares runs (MATCH_FLOOR)."""
    free = O.solve_case(porkchop_cell("2030-11-07", 495))
    assert "least squares: not needed" in free["refine_message"], free["refine_message"]
    _move_solver_ends(monkeypatch, slsqp=1e-6, least_squares=1e-8)
    r = O.solve_case(porkchop_cell("2030-11-07", 495))
    assert r["status"] == "optimal", r["message"]
    assert "Gauss-Newton" in r["refine_message"], r["refine_message"]
    assert r["valid_refined"] and r["miss_numeric_refined"] < 1e-12
    assert free["valid_refined"] and free["miss_numeric_refined"] < options.REFINE_TOL
    assert r["epsilon_refined"] == pytest.approx(free["epsilon_refined"], rel=1e-5)
    assert r["epsilon_refined"] == pytest.approx(0.028103, rel=1e-4)


def test_a_least_squares_polish_that_ends_worse_is_dropped(porkchop_cell, monkeypatch):
    """The same cell with SLSQP's end moved 1e-6 of the way to the box's centre (its match then
    above MATCH_FLOOR, so least squares runs) and least squares made to end 1e-2 of the way off:
    the refine keeps SLSQP's point, the better match (Gauss-Newton then starts from it: its note's
    first match below 1e-4 r0; least squares' point misses by ~1e-2), and ends exact."""
    import re
    _move_solver_ends(monkeypatch, slsqp=1e-6, least_squares=1e-2)
    r = O.solve_case(porkchop_cell("2030-11-07", 495))
    m = re.search(r"Gauss-Newton: the match ([0-9.e+-]+) ->", r["refine_message"])
    assert m is not None, r["refine_message"]
    assert float(m.group(1)) < 1e-4, r["refine_message"]
    assert r["valid_refined"] and r["miss_numeric_refined"] < options.REFINE_TOL


def test_gauss_newton_match_reaches_the_root_past_a_bound():
    """gauss_newton_match on res(z) = (z0 + z1 + z2 - 1, z0 - z1^2) from 1e-7 off a root, z2 free 1e-12
    below its upper bound 0.1: the first step pushes z2 past it and is clipped (the match 3.3e-8,
    measured), the next ones hold z2 on the bound and reach the match to 1e-13; a point on the
    root is returned as it is."""
    res = lambda z: np.array([z[0] + z[1] + z[2] - 1.0, z[0] - z[1] ** 2])
    zl, zu = np.array([-2.0, -2.0, -2.0]), np.array([2.0, 2.0, 0.1])
    z1 = (-1.0 + math.sqrt(1.0 + 4.0 * 0.9)) / 2.0                 # z2 = 0.1: z1^2 + z1 - 0.9 = 0
    z0 = np.array([z1 * z1 - 5e-8, z1 - 5e-8, 0.1 - 1e-12])
    z, r, steps = gauss_newton_match(res, z0, zl, zu)
    assert r < 1e-13 and steps >= 2 and np.max(np.abs(res(z))) == r, (r, steps)
    assert z[2] == 0.1
    zr = np.array([z1 * z1, z1, 0.1])
    same, r0, k0 = gauss_newton_match(res, zr, zl, zu)
    assert k0 == 0 and np.array_equal(same, zr) and r0 < 1e-15


def test_a_fixed_time_grid_meets_the_time_at_its_points():
    """A fixed time of flight ending in a coast: the grid's coast length comes from the time
    (no axis of coast lengths), and with eps free the thrust arc's slow length is spread within
    what the time allows at each eps, so most grid points (1577 of 2025 measured; 608 before the
    second rule, when 70 % of the points' thrust arcs outlasted the time) end at target.days:
    checked on 60 of them through the CasADi model (the NLP's end state)."""
    from astral.optimize import OptimizerCache, shape_of
    from astral.scenario import validate_mapping
    scn = validate_mapping(mars(target=dict(days=700)), "t")
    opt = OptimizerCache().get(shape_of(scn))
    val, bounds = opt.case_values(scn)
    X, _obj, viol, _N = opt.grid(val, bounds, with_n=True)
    last = f"len{len(opt.shape.arcs) - 1}"
    j = opt.shape.free.index(last)
    lo, hi = bounds[last]
    inside = np.nonzero(np.isfinite(viol) & (X[:, j] > lo) & (X[:, j] < hi))[0]
    assert len(inside) > 0.6 * len(X)
    for i in inside[:: max(1, len(inside) // 60)]:
        val_i = dict(val, pN=0.0)
        assert opt.end_values(X[i], val_i)["t"] == pytest.approx(val["t_t"], rel=1e-9)


def test_arrival_given_and_scanned_is_refused_by_key(tmp_path):
    """target.arrival given and also scanned: exit 2 naming scan.grid (it used to blame target.days)."""
    from click.testing import CliRunner
    from astral.cli import main
    p = tmp_path / "a.yaml"
    p.write_text("""name: a
model: {alpha: 1.4, epsilon: 0.03}
thrust: {arcs: [{angle_deg: 0, revs: 0.3}, {coast: true, revs: 0.2}]}
departure: {body: earth, date: 2030-07-01, vinf_kms: 2.0}
target: {body: mars, mode: flyby, arrival: 2031-06-01}
optimize: {objective: min_epsilon, vary: ["arcs[0].angle_deg", "arcs[0].revs", vinf_angle_deg, epsilon]}
scan:
  departure: {start: 2030-07-01, stop: 2030-08-01, step_days: 30}
  grid: {target.arrival: [2031-06-01, 2031-08-01]}
""")
    r = CliRunner().invoke(main, ["validate", str(p)])
    assert r.exit_code == 2
    assert "scan.grid: target.arrival is given and also scanned" in r.output
    assert "target.days" not in r.output


def test_an_impossible_fixed_time_is_infeasible_not_outside_the_domain():
    """A 14-day Earth -> Mars flyby (target.arrival two weeks after departure): the best solve ends
    with the thrust arc on the slow-angle bound but 269 days long; "outside the analytic domain, a
    longer arc may reach it" would be wrong for a fixed time it does not meet: infeasible, naming
    the fixed time of flight."""
    from astral.optimize import solve_scenario
    from astral.scenario import validate_mapping
    d = {"name": "d14", "model": {"alpha": 1.4, "epsilon": 0.03},
         "thrust": {"arcs": [{"angle_deg": 0, "revs": 0.3}, {"coast": True, "revs": 0.2}]},
         "departure": {"body": "earth", "date": "2030-07-01", "vinf_kms": 2.0},
         "target": {"body": "mars", "mode": "flyby", "arrival": "2030-07-15"},
         "optimize": {"objective": "min_epsilon",
                      "vary": ["arcs[0].angle_deg", "arcs[0].revs", "vinf_kms", "vinf_angle_deg", "epsilon"]}}
    row = solve_scenario(validate_mapping(d, "d14"))
    assert row["status"] == "infeasible", row["message"]
    assert "the fixed time of flight 14 days" in row["message"]


ARRIVAL_SCAN = """name: arr
model: {alpha: 1.4, epsilon: 0.03}
thrust: {arcs: [{angle_deg: 0, revs: 0.3}, {coast: true, revs: 0.2}]}
departure: {body: earth, date: 2030-07-01, vinf_kms: 2.0}
target: {body: mars, mode: flyby}
optimize: {objective: min_epsilon, vary: ["arcs[0].angle_deg", "arcs[0].revs", vinf_angle_deg, epsilon]}
scan:
  departure: {start: 2030-07-01, stop: 2030-09-01, step_days: 20}
  arrival: {start: 2031-03-01, stop: 2031-06-01, step_days: 30}
"""


def _scan_file(tmp_path, text, name="a.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_scan_arrival_is_the_grid_of_arrival_dates(tmp_path):
    """scan.arrival {start, stop, step_days} gives exactly the cases of scan.grid: {target.arrival:
    [its dates]} -- same ids, order and scanned values (so resume, the porkchop and the summary treat
    both alike) -- and the case count says dates x arrival dates."""
    from astral.scenario import load
    from astral.scenario.expand import scan_cases
    a = _scan_file(tmp_path, ARRIVAL_SCAN)
    b = _scan_file(tmp_path, ARRIVAL_SCAN.replace(
        "  arrival: {start: 2031-03-01, stop: 2031-06-01, step_days: 30}",
        "  grid: {target.arrival: [2031-03-01, 2031-03-31, 2031-04-30, 2031-05-30]}"), "b.yaml")
    sa, sb = load(a), load(b)
    assert sa.n_cases == sb.n_cases == 4 * 4
    ca_, cb = scan_cases(sa), scan_cases(sb)
    assert [c.id for c in ca_] == [c.id for c in cb]
    assert [c.scanned for c in ca_] == [c.scanned for c in cb]
    assert ca_[5].scanned == {"departure": "2030-07-21", "target.arrival": dt.date(2031, 3, 31)}
    assert ca_[5].scenario["target"]["arrival"] == dt.date(2031, 3, 31)
    r = CliRunner().invoke(main, ["validate", str(a)])
    assert r.exit_code == 0 and "16 cases" in r.output, r.output


@pytest.mark.parametrize("edit, message", [
    (("target: {body: mars, mode: flyby}", "target: {body: mars, mode: flyby, arrival: 2031-06-01}"),
     "scan.arrival: target.arrival is given and also scanned here"),
    (("  arrival: {", "  grid: {target.arrival: [2031-07-01]}\n  arrival: {"),
     "scan.arrival: target.arrival is scanned twice (scan.arrival and scan.grid)"),
    (("target: {body: mars, mode: flyby}", "target: {body: mars, mode: flyby, days: 200}"),
     "scan.arrival: the arrival dates fix the time of flight: do not give target.days"),
    (("target: {body: mars, mode: flyby}", "target: {radius: 1.5, max_days: 900}"),
     "scan.arrival: arrival dates go with a planet (target.body) or a point (target.point) target"),
    (("stop: 2031-06-01", "stop: 2030-06-01"), "scan.arrival: stop (2030-06-01) is before start"),
    (("start: 2031-03-01", "start: 2030-06-01"),
     "target.arrival: 2030-06-01 is not after the departure date departure.date (2030-07-01) (in the case "
     "target.arrival=2030-06-01)"),
    (("step_days: 30", "step_days: 0.5"), "scan.arrival.step_days: 0.5 is out of range"),
    (("step_days: 30}", "step_days: 30, every: 2}"), "scan.arrival.every: unknown key"),
])
def test_scan_arrival_bad_input_names_the_key(tmp_path, edit, message):
    """Bad scan.arrival: exit 2 from validate with the key and what is wrong (dates as written)."""
    p = _scan_file(tmp_path, ARRIVAL_SCAN.replace(*edit))
    assert p.read_text() != ARRIVAL_SCAN
    r = CliRunner().invoke(main, ["validate", str(p)])
    assert r.exit_code == 2, r.output
    assert message in r.output, r.output
    assert "Traceback" not in r.output


@pytest.fixture(scope="module")
def window_min_time_row():
    """The bundled Mars window's 2030-10-09 departure (min_time at eps = 0.03, no refine)."""
    d = yaml.safe_load((Path(__file__).resolve().parent.parent / "scenarios" / "sep-mars-2030.yaml").read_text())
    d.pop("scan")
    d["optimize"]["refine"] = False
    d["departure"]["date"] = dt.date(2030, 10, 9)
    row = O.solve_case(d)
    assert row["status"] == "optimal", row["message"]
    return d, row


def _min_epsilon_at(d, days):
    d = copy.deepcopy(d)
    d["target"]["days"] = days
    d["optimize"]["objective"] = "min_epsilon"
    d["optimize"]["vary"] = d["optimize"]["vary"] + ["epsilon"]
    return O.solve_case(d)


def test_min_epsilon_at_the_min_time_flight_time_is_the_min_time_trajectory(window_min_time_row):
    """Duality on a window date: the min-time flyby at eps = 0.03 takes t*; the least thrust that
    makes the flyby in exactly t* is eps = 0.03 again, on the same trajectory (measured 2e-10 in
    epsilon, 1e-7 revs in the arcs; bounds 1e-6 and 1e-5 revs)."""
    d, r0 = window_min_time_row
    r = _min_epsilon_at(d, r0["t_days"])
    assert r["status"] == "optimal" and r["valid"], r["message"] + r["validity"]
    assert r["epsilon"] == pytest.approx(r0["epsilon"], rel=1e-6)
    assert r["planet_revs"] == r0["planet_revs"]
    for k in ("arc0_revs", "arc1_revs"):
        assert r[k] == pytest.approx(r0[k], abs=1e-5), k


def test_min_epsilon_decreases_with_the_flight_time_along_the_family(window_min_time_row):
    """min_epsilon at t* (1 + d), d = 0, 5 %, 10 %, stays on the min-time row's family (same planet
    revolutions, the thrust arc growing) and needs less thrust the longer the flight: measured
    0.03, 0.02558, 0.02267 (each step 0.85-0.89 of the last; bounds 0.8-0.95)."""
    d, r0 = window_min_time_row
    rows = [_min_epsilon_at(d, r0["t_days"] * (1 + f)) for f in (0.0, 0.05, 0.10)]
    assert all(r["status"] == "optimal" for r in rows), [r["message"] for r in rows]
    assert {r["planet_revs"] for r in rows} == {r0["planet_revs"]}
    arcs = [r["arc0_revs"] for r in rows]
    assert arcs[0] < arcs[1] < arcs[2]
    eps = [r["epsilon"] for r in rows]
    for a, b in zip(eps, eps[1:]):
        assert 0.8 < b / a < 0.95


def test_a_thrust_arc_on_the_domain_bound_is_said_to_be_on_it():
    """An inward flyby (Earth -> Mercury, min_time) in its family of long braking arcs (the user's
    bounds 3.4 .. 10 revs; with the default box the search now reaches a 564.8-day flyby at 3.11
    revs, refined exact, from the warm-started conic re-solve -- 644.4 days before): the braking
    arc ends on the slow-angle bound that keeps the expansion valid (for braking arcs the outward
    escape bound mirrored), which no optimize.bounds widens: on_bounds says 'upper: analytic
    domain' there, and plain 'upper' for the launch speed's user-visible bound (measured 644.4
    days, valid). With the arc capped by the user below the domain bound (3.5 revs) the bound is
    the user's ("upper")."""
    d = dict(name="mercury", model=dict(alpha=1.4, epsilon=0.03),
             thrust=dict(arcs=[dict(angle_deg=180, revs=0.5), dict(coast=True, revs=0.2)]),
             departure=dict(body="earth", date="2031-03-01", vinf_kms=1.5),
             target=dict(body="mercury", mode="flyby", max_days=1500),
             optimize=dict(objective="min_time", vary=["arcs[0].angle_deg", "arcs[0].revs", "arcs[1].revs",
                                                       "vinf_kms", "vinf_angle_deg"]))
    d["optimize"]["bounds"] = {"arcs[0].revs": [3.4, 10.0]}      # the upper one beyond the domain's
    r = O.solve_case(d)
    assert r["status"] == "optimal" and r["valid"], r["message"] + r["validity"]
    assert r["on_bounds"] == "arcs[0].revs (upper: analytic domain); vinf_kms (upper)"
    d["optimize"]["bounds"] = {"arcs[0].revs": [3.4, 3.5]}        # a user bound below the domain's
    r2 = O.solve_case(d)
    assert r2["status"] == "optimal" and "arcs[0].revs (upper)" in r2["on_bounds"]
    assert "analytic domain" not in r2["on_bounds"]


def test_inward_planet_targets_keep_the_arc_lengths_dense():
    """Inward flybys (the target inside the departure orbit: a braking arc) thin their initial-guess
    grid's angles and launch speeds before the thrust arc's length. Before, the grid kept 3 arc
    lengths and the search ended in local optima: Earth-Mercury 2031-03-01 699.8 days (then 644.36,
    refined by numeric shooting to 644.364: 2.3e-6 relative; numeric miss of the analytic optimum
    2.2e-4 AU; 564.78 since the warm-started conic re-solve, refined 564.78), Earth-Venus 2031-07-01 1207.6 days (now 416.35, refined 416.37). Bounds: below 650
    and 420 days (the old answers 7 % and 3x longer), valid and valid_refined, refined time within
    1e-4 of the analytic one (the semi3 error at eps 0.03: 2e-6..5e-5 measured)."""
    d = dict(name="inward", model=dict(alpha=1.4, epsilon=0.03),
             thrust=dict(arcs=[dict(angle_deg=180, revs=0.5), dict(coast=True, revs=0.2)]),
             departure=dict(body="earth", date="2031-03-01", vinf_kms=1.5),
             target=dict(body="mercury", mode="flyby", max_days=1500),
             optimize=dict(objective="min_time", refine=True, vary=["arcs[0].angle_deg", "arcs[0].revs",
                                                                    "arcs[1].revs", "vinf_kms", "vinf_angle_deg"]))
    for body, date, most in (("mercury", "2031-03-01", 650.0), ("venus", "2031-07-01", 420.0)):
        d["target"]["body"], d["departure"]["date"] = body, date
        r = O.solve_case(d)
        assert r["status"] == "optimal" and r["valid"] and r["t_days"] < most, (body, r["t_days"], r["message"])
        assert r["valid_refined"] and abs(r["t_days_refined"] / r["t_days"] - 1.0) < 1e-4, (body, r["t_days_refined"])


def test_multistart_on_a_planet_target_keeps_the_faster_family():
    """optimize.multistart >= 2 also keeps an outward target's arc lengths dense. On the Mars
    window's 2030-09-09 the denser grid alone brings an 888-day flyby closest to Mars (scaled miss
    0.05 on the grid) and the search ended there (measured 887.8 days); the farther start of each
    revolution count (within 0.3 of the least miss, promising >= 25 % shorter) keeps the 345-day
    family the default finds: the same optimum to 1e-6 relative."""
    d = yaml.safe_load(open(Path(__file__).parent.parent / "scenarios" / "sep-mars-2030.yaml"))
    d.pop("scan")
    d["departure"]["date"], d["optimize"]["refine"] = "2030-09-09", False
    r1 = O.solve_case(d)
    d["optimize"]["multistart"] = 2
    r2 = O.solve_case(d)
    assert r1["status"] == r2["status"] == "optimal" and r1["t_days"] < 350.0, r1["t_days"]
    assert abs(r2["t_days"] / r1["t_days"] - 1.0) < 1e-6, (r1["t_days"], r2["t_days"])


def _noisy_match(z):
    """The residual z0 + 2 z1 - 1 with a deterministic 5e-12 noise (a propagator's floor)."""
    noise = 5e-12 * math.sin(1e11 * z[0] + 3e10 * z[1])
    return np.array([z[0] + 2.0 * z[1] - 1.0 + noise]), ("end", float(z[0]))


def test_shooting_stops_on_the_noise_floor_and_checks_the_first_order_conditions():
    """A match with a 5e-12 noise (a propagator's floor): SLSQP alone takes 64 iterations and 632
    evaluations to meet its own test (a step below ftol while the noise drives its steps; on Mars
    2030-07-21 it never did, see test_optimize_body); shoot_solve stops once the objective is
    stationary on the floor (NoiseFloor: 23 iterations, measured) and certifies the point by the
    first-order conditions (kkt_residual): the optimum (0.2, 0.4) to the noise's 1e-6."""
    from scipy.optimize import minimize
    fobj = lambda z: z[0] ** 2 + z[1] ** 2
    z0 = np.array([0.9, 0.9])
    alone = minimize(fobj, z0, method="SLSQP", constraints=[{"type": "eq", "fun": lambda z: _noisy_match(z)[0]}],
                     bounds=[(-2.0, 2.0)] * 2, options={"ftol": 1e-12, "maxiter": options.REFINE_MAXITER})
    shot = Memo(_noisy_match)
    z, note, lim = shoot_solve(shot, z0, np.array([-2.0, -2.0]), np.array([2.0, 2.0]), 1, fobj, np.inf,
                               lambda end: 1.0)
    assert not lim and "noise floor" in note and "first-order conditions hold" in note, note
    assert np.allclose(z, [0.2, 0.4], atol=1e-5)
    assert shot.count < 0.5 * alone.nfev


def test_first_order_residual_of_known_optima():
    """kkt_residual: 0 at the optimum of min z0 + z1 on the circle z0^2 + z1^2 = 2, (-1, -1), and
    the gradient's tangential part (1) at (sqrt 2, 0); with the lower bound z0 >= 1 active, 0 for
    min z0 (the bound's multiplier has the right sign) and the wrong-signed gradient (1) for
    min -z0."""
    circle = lambda z: np.array([z[0] ** 2 + z[1] ** 2 - 2.0])
    lo, hi = np.array([-5.0, -5.0]), np.array([5.0, 5.0])
    assert kkt_residual(lambda z: z[0] + z[1], circle, [], np.array([-1.0, -1.0]), lo, hi) < 1e-8
    assert kkt_residual(lambda z: z[0] + z[1], circle, [], np.array([math.sqrt(2.0), 0.0]), lo, hi) == \
        pytest.approx(1.0, rel=1e-6)
    line = lambda z: np.array([z[1] - 1.0])
    lo, hi = np.array([1.0, -5.0]), np.array([2.0, 5.0])
    assert kkt_residual(lambda z: z[0], line, [], np.array([1.0, 1.0]), lo, hi) < 1e-8
    assert kkt_residual(lambda z: -z[0], line, [], np.array([1.0, 1.0]), lo, hi) == pytest.approx(1.0, rel=1e-6)
