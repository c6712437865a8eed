"""Planet targets in the optimizer (flyby, rendezvous) and launch variables: the Kepler
conic on CasADi symbols, the flyby's geometric identity at the optimum, honesty against
the numeric propagator, vinf as a variable, infeasible targets, a mini scan."""
import copy
import math

import numpy as np

from astral.core.kepler import solve_kepler
import pytest

from astral import ephemeris
from astral import optimize as O
from astral.errors import OptimizeInputError
from astral.optimize import model, options, shape
from astral.constants import days_from_t
from astral.scenario import validate_mapping

EPS = 0.03
MARS = dict(name="mars-flyby", model=dict(alpha=1.4, epsilon=EPS),
            thrust=dict(arcs=[dict(angle_deg=0, revs=0.3), dict(coast=True, revs=0.2)]),
            departure=dict(body="earth", date="2030-10-01", vinf_kms=0.0),
            target=dict(body="mars", mode="flyby", max_days=900),
            optimize=dict(objective="min_time", vary=["arcs[0].angle_deg", "arcs[0].revs"]))


def mars(**kw):
    d = copy.deepcopy(MARS)
    for k, v in kw.items():
        d[k] = v
    return d


@pytest.fixture(scope="module")
def mars_row():
    scn = validate_mapping(mars())
    opt = O.OptimizerCache().for_scenario(scn)
    return opt, scn, opt.solve(scn)


def test_kepler_on_sx_matches_kepler_of_the_same_elements():
    """planet_at on CasADi SX (KEPLER_NEWTON fixed Newton steps) = the same osculating planar
    elements propagated with core.kepler.solve_kepler (iterated to 1e-15) to 1e-10; at the
    reference epoch the conic is the ephemeris itself (to rounding), and its departure from
    plan94 grows like dt^2 (perturbations; the conic's velocity is the central difference of
    plan94's positions: plan94's own velocity made it grow like dt, 1 m/s), which is why the
    optimizer re-osculates it at the arrival epoch."""
    import casadi as ca
    scn = validate_mapping(mars())
    opt = O.OptimizerCache().for_scenario(scn)
    val, _b = opt.case_values(scn)
    t = ca.SX.sym("t")
    fun = ca.Function("p", [t], [ca.SX(v) for v in model.planet_at(val, t)])
    ts = val["pt_ref"] + np.linspace(-4.0, 4.0, 9)            # +-230 days around the epoch
    a, e = val["pa"], val["pe"]
    E = solve_kepler(val["pM"] + val["pn"] * (ts - val["pt_ref"]), np.full_like(ts, e))
    x, y = a * (np.cos(E) - e), a * math.sqrt(1 - e * e) * np.sin(E)
    r_ref, lon_ref = np.hypot(x, y), np.arctan2(y, x) + val["pw"]
    r_sx = np.array([float(fun(tt)[0]) for tt in ts])
    phi_sx = np.array([float(fun(tt)[1]) for tt in ts])
    np.testing.assert_allclose(r_sx, r_ref, rtol=0, atol=1e-10)
    np.testing.assert_allclose(np.angle(np.exp(1j * (phi_sx - lon_ref))), 0.0, atol=1e-10)
    # against the ephemeris: exact at the epoch, O(dt^2) away from it
    def dev(dt):
        tt = val["pt_ref"] + dt
        r, ph, _vr, _vt = (float(v) for v in model.planet_at(val, tt))
        tp = ephemeris.target_polar("mars", val["jd_dep"] + float(days_from_t(tt)), val["lon0"])
        return math.hypot(r * math.cos(ph) - float(tp.r_au) * math.cos(tp.phi),
                          r * math.sin(ph) - float(tp.r_au) * math.sin(tp.phi))
    assert dev(0.0) < 1e-12
    ratio = dev(0.2) / dev(0.1)       # 6 and 12 days
    assert 3.0 < ratio < 5.0          # dt^2 growth: 4 (measured 4.2 for Mars, 4.0 for Jupiter in 2031)
    assert dev(0.1) < 1e-6            # 6 days off the epoch: 4e-7 r0 (60 km); the NLP's arrival moves less


def test_flyby_geometric_identity_and_numeric_honesty(mars_row):
    """Mars on a real date: at the optimum the analytic (r, phi) is the planet's conic position at
    the analytic arrival time (NLP tolerance 1e-10), the re-osculated conic puts it on the true
    ephemeris position (miss < MISS_TOL), the arrival date is departure + t_days, and the numeric
    re-propagation lands within the method's measured error: |dr| ~ eps^2 plus the along-track
    error of the time of flight (measured 1% of t at eps = 0.03, so miss_numeric = 1.3 eps); bound 3 eps."""
    opt, scn, row = mars_row
    assert row["status"] == "optimal", row["message"]
    assert row["miss"] < options.MISS_TOL
    val, _b = opt.case_values(scn)
    tp = ephemeris.target_polar("mars", row["arrival_jd"], val["lon0"])
    assert row["r_end"] == pytest.approx(float(tp.r_au), abs=1e-8)
    dphi = row["phi_end"] - float(tp.phi)
    assert abs(math.remainder(dphi, 2 * math.pi)) < 1e-8
    assert row["arrival_jd"] == pytest.approx(val["jd_dep"] + row["t_days"], abs=1e-9)
    import datetime as dt
    assert (dt.date.fromisoformat(row["arrival"]) - dt.date.fromisoformat(row["departure"])).days \
        == pytest.approx(row["t_days"], abs=1.0)
    assert row["t_days"] <= 900.0 * (1 + 1e-9)
    assert 0.0 < row["miss_numeric"] < 3 * EPS * row["r_end"]
    # contract columns present and finite
    for k in ("angle_deg", "eta", "zeta", "xi", "epsilon", "alpha", "f0", "e0", "omega0_deg",
              "phi_end", "revs", "t_end", "t_days", "r_end", "miss", "miss_numeric", "solve_ms"):
        assert np.isfinite(row[k]), k
    # f0, e0 are Earth's planar osculating elements at departure (e ~ 0.0167)
    assert row["e0"] == pytest.approx(0.0167, abs=2e-3) and row["f0"] == pytest.approx(1.0, abs=0.04)


def test_vinf_as_a_variable_does_not_lengthen_the_flight(mars_row):
    """With vinf free in [0, 2 km/s] (vinf = 0, the fixed case, is feasible for it) the minimum
    flight time is not longer than with vinf = 0; measured: 2 km/s at the bound, 325 (first) vs 361 (second) days."""
    _opt, _scn, row0 = mars_row
    d = mars(optimize=dict(objective="min_time", method="first",
                           vary=["arcs[0].angle_deg", "arcs[0].revs", "vinf_kms", "vinf_angle_deg"],
                           bounds={"vinf_kms": [0.0, 2.0]}))
    row = O.solve_case(d)
    assert row["status"] == "optimal", row["message"]
    assert row["t_days"] < row0["t_days"]
    assert 0.0 <= row["vinf_kms"] <= 2.0 + 1e-9
    assert row["vinf_kms"] == pytest.approx(2.0, abs=1e-6) and "vinf_kms (upper)" in row["on_bounds"]
    # the launch enters the initial state: e0 moves off Earth's 0.0167
    assert abs(row["e0"] - 0.0167) > 0.01


def test_impossible_targets_are_infeasible_rows():
    """Jupiter in 200 days is out of reach (Hohmann: 1000 days): infeasible naming max_days;
    a rendezvous with 2 free variables cannot match 4 conditions: infeasible naming what to free."""
    d = mars(target=dict(body="jupiter", mode="flyby", max_days=200),
             optimize=dict(objective="min_time", method="linear", vary=["arcs[0].angle_deg", "arcs[0].revs"]))
    row = O.solve_case(d)
    assert row["status"] == "infeasible" and "max_days = 200" in row["message"]
    d = mars(target=dict(body="mars", mode="rendezvous"))
    row = O.solve_case(d)
    assert row["status"] == "infeasible"
    assert "4 conditions" in row["message"] and "vinf_kms" in row["message"]


def test_launch_variables_need_a_departure():
    """vinf_kms without a departure section is bad input (OptimizeInputError names the key)."""
    d = dict(name="x", model=dict(alpha=1.4, epsilon=0.01), thrust=dict(angle_deg=0),
             initial=dict(circular=True), target=dict(radius=1.5),
             optimize=dict(objective="min_time", vary=["angle_deg", "vinf_kms"]))
    with pytest.raises(OptimizeInputError, match="departure"):
        shape.shape_of(validate_mapping(d))


def test_mini_scan_rows_have_dates(tmp_path):
    """Two dates through astral.api.scan_scenario: one row per date, departure and arrival ISO
    columns first, arrival = departure + t_days (the second date warm-starts from the first)."""
    import yaml
    import pandas as pd
    from astral.api import scan_scenario
    d = mars()
    d["name"] = "mini"
    d["scan"] = dict(departure=dict(start="2030-10-01", stop="2030-10-11", step_days=10))
    p = tmp_path / "mini.yaml"
    p.write_text(yaml.safe_dump(d))
    scan_scenario(str(p), outdir=str(tmp_path / "out"), progress=False)
    df = pd.read_csv(tmp_path / "out" / "mini.csv")
    assert len(df) == 2 and list(df.columns[:2]) == ["departure", "arrival"]   # contract: scanned columns first
    assert list(df.departure) == ["2030-10-01", "2030-10-11"]
    assert (df.status == "optimal").all()
    days = (pd.to_datetime(df.arrival) - pd.to_datetime(df.departure)).dt.days
    np.testing.assert_allclose(days, df.t_days, atol=1.0)


def test_refine_flyby_is_exact(mars_row):
    """--refine on the Mars flyby: numeric shooting from the analytic optimum lands on the real
    ephemeris position at the numeric arrival epoch to < 1e-8 r0 (checked here against
    ephemeris.target_polar at departure + t_days_refined); the refined time is within the method's
    time error of the analytic one (default method semi3: O(eps^2) relative, measured 0.02 % on the
    window; the bound 3 eps is the first-order one of older methods and holds a fortiori)."""
    opt, scn, row0 = mars_row
    d = mars()
    d["optimize"] = dict(d["optimize"], refine=True)
    row = O.solve_case(d)
    assert row["status"] == "optimal", row["message"]
    assert row["miss_numeric"] == pytest.approx(row0["miss_numeric"], rel=1e-6)  # the analytic optimum's ...
    assert row["miss_numeric"] > 1e-5                          # ... numeric miss is nonzero ...
    assert row["miss_numeric_refined"] < 1e-8                  # ... the refined one is exact
    val, _b = opt.case_values(scn)
    jd = val["jd_dep"] + row["t_days_refined"]
    assert row["arrival_jd_refined"] == pytest.approx(jd, abs=1e-9)
    tp = ephemeris.target_polar("mars", jd, val["lon0"])
    r, ph = row["r_end_refined"], row["phi_end_refined"]
    dist = math.hypot(r * math.cos(ph) - float(tp.r_au) * math.cos(tp.phi),
                      r * math.sin(ph) - float(tp.r_au) * math.sin(tp.phi))
    assert dist < 1e-8
    assert abs(row["t_days_refined"] - row["t_days"]) < 3 * EPS * row["t_days"]
    assert row["valid_refined"] and row["validity"].endswith(" ; refined: exact (numeric)")
    assert row["valid"] == row0["valid"] and row["validity"].startswith(f"analytic: {row0['validity']}")


def test_validity_flags():
    """valid/validity: a radius target at Jupiter's distance with eps = 0.05 leaves the domain
    (local thrust/gravity eps r^(2-alpha) = 0.05 * 5.2^0.6 = 0.13 > Settings.local_eps_max_second); a small-eps
    radius case (eps = 0.005, r_f = 1.5) is inside it and its miss_numeric is within the second
    approximation's expected error."""
    from astral.settings import DEFAULT
    base = dict(name="v", model=dict(alpha=1.4, epsilon=0.05), thrust=dict(angle_deg=0),
                initial=dict(circular=True), target=dict(radius=5.2),
                optimize=dict(objective="min_time", vary=["angle_deg"]))
    row = O.solve_case(base)
    assert row["status"] == "optimal", row["message"]
    assert row["eps_local_max"] == pytest.approx(0.05 * 5.2 ** 0.6, rel=0.02)   # at r_end = 5.2
    assert row["eps_local_max"] > DEFAULT.local_eps_max("second")
    assert not row["valid"] and "local thrust/gravity" in row["validity"]
    small = copy.deepcopy(base)
    small["model"]["epsilon"], small["target"]["radius"] = 0.005, 1.5
    row = O.solve_case(small)
    assert row["status"] == "optimal"
    assert row["valid"], row["validity"]
    assert row["miss_numeric"] <= row["expected_error"]


def test_large_numeric_miss_is_flagged(mars_row):
    """An optimal row whose miss_numeric exceeds the method's expected error is valid = False
    (status stays optimal: the NLP did converge) with the reason and a --refine hint; the same
    row with its true miss_numeric (1.3 eps r, below the expected error) carries no miss reason
    (at eps = 0.03 it is flagged for the time of flight's eps r^(2-alpha) > 0.02 only)."""
    opt, scn, row0 = mars_row
    val, _b = opt.case_values(scn)
    x = np.array(opt.cache.last_optimum[opt.shape])   # the optimum of mars_row's solve
    row = dict(row0)
    opt.validity(row, x, dict(val, **_conic_at(opt, val, row0)), scn)
    assert "miss_numeric" not in row["validity"] and "--refine" not in row["message"], row["validity"]
    big = dict(row0, miss_numeric=10 * row["expected_error"])
    opt.validity(big, x, dict(val, **_conic_at(opt, val, row0)), scn)
    assert big["status"] == "optimal" and not big["valid"]
    assert "exceeds" in big["validity"] and "--refine" in big["message"]


def _conic_at(opt, val, row):
    v = dict(val)
    opt.set_conic(v, row["arrival_jd"])
    return v


def test_bundled_mars_window_first_date_is_reached_and_refined():
    """The README's main job, scenarios/sep-mars-2030.yaml, on its first date (2030-07-01): a
    wider free-angle escape box made this date 'infeasible' (and two others fail to refine);
    it must be optimal and refine to an exact numeric flyby (< 1e-8 r0 vs the real ephemeris)."""
    import yaml
    from pathlib import Path
    raw = yaml.safe_load((Path(__file__).resolve().parents[1] / "scenarios" / "sep-mars-2030.yaml").read_text())
    raw.pop("scan")
    row = O.solve_case(raw)
    assert row["status"] == "optimal", row["message"]
    assert row["miss_numeric_refined"] < 1e-8


def test_mars_window_analytic_flight_times_within_half_a_percent_of_the_refined():
    """Issue 10's check on the README's main job (scenarios/sep-mars-2030.yaml, eps = 0.03,
    launch e0 up to 0.13): with the default method (semi3, third-order averaging for every e) the
    analytic optimum's flight time is within 0.5 % of the exact refined one and its numeric miss
    within 0.01 AU, rows valid. Measured over all 19 dates: 0.00-0.02 % and 7e-5 .. 6.6e-4 AU
    (second: 2-8 % and 0.035-0.24 AU, every row invalid). Dates: one per solution family."""
    import yaml
    from pathlib import Path
    raw = yaml.safe_load((Path(__file__).resolve().parents[1] / "scenarios" / "sep-mars-2030.yaml").read_text())
    raw.pop("scan")
    cache = O.OptimizerCache()
    for date in ("2030-07-01", "2030-08-20", "2030-09-09", "2030-12-28"):
        d = copy.deepcopy(raw)
        d["departure"]["date"] = date
        row = O.solve_scenario(validate_mapping(d), cache=cache)
        assert row["status"] == "optimal" and row["valid"], (date, row["message"], row["validity"])
        assert abs(row["t_days"] / row["t_days_refined"] - 1.0) < 0.005, (date, row["t_days"], row["t_days_refined"])
        assert row["miss_numeric"] < 0.01, (date, row["miss_numeric"])


def test_mars_2030_07_21_refine_is_certified_optimal():
    """The main job's 2030-07-21 refine: SLSQP's own test never held there (the match sits on
    heyoka's 3-5e-12 floor and the finite differences' noise keeps its steps at 1e-8), so it ran
    to its 200-iteration limit (1641 propagations) and the row said "not certified optimal",
    although the objective was stationary to 1e-14 from iteration ~30. Now SLSQP stops on the
    floor and the first-order conditions certify the point (measured residual 1.8e-6, tolerance
    KKT_TOL); the refined flight time is the 200-iteration run's, 779.920589810 d, to 1e-8. Which
    of the two stops ends the run depends on the machine's rounding (heyoka compiles for the host
    CPU): on an AMD EPYC host SLSQP's own test holds after 30 iterations (256 propagations, 779.92059065
    d); either way the row must be certified, exact and at that time (the noise-floor stop itself:
    tests/test_optimize_fixedtime.py::test_shooting_stops_on_the_noise_floor_and_checks_the_first_order_conditions).
    Since the refine's Newton steps on the exact derivatives (shooting.newton_kkt) it converges
    in 5 steps, 20 propagations, at 779.920589678 d (tests/test_refine_newton.py)."""
    import yaml
    from pathlib import Path
    raw = yaml.safe_load((Path(__file__).resolve().parents[1] / "scenarios" / "sep-mars-2030.yaml").read_text())
    raw.pop("scan")
    raw["departure"]["date"] = "2030-07-21"
    row = O.solve_case(raw)
    assert row["status"] == "optimal" and row["valid_refined"], row["validity"]
    assert "not certified optimal" not in row["validity"], row["validity"]
    msg = row["refine_message"]
    assert ("noise floor" in msg and "first-order conditions hold" in msg) or \
        msg.startswith("SLSQP: Optimization terminated successfully") or \
        msg.startswith("Newton-KKT: converged"), msg
    assert row["miss_numeric_refined"] < 1e-8
    assert abs(row["t_days_refined"] / 779.920589810 - 1.0) < 1e-8
    assert row["refine_propagations"] < 1000


def test_the_conic_re_solve_is_warm_started():
    """After the planet's conic is re-osculated at the arrival epoch, the re-solve starts from the
    last optimum and its multipliers (Optimizer.warm_solver: 4-6 IPOPT iterations on the Mars
    window's long dates against 11-31 cold) and reaches the cold re-solve's optimum: the main
    job's 2030-07-01 against the same solve with the cold solver in the warm one's place (it
    ignores the multipliers)."""
    import yaml
    from pathlib import Path
    raw = yaml.safe_load((Path(__file__).resolve().parents[1] / "scenarios" / "sep-mars-2030.yaml").read_text())
    raw.pop("scan")
    scn = validate_mapping(raw)
    rows = []
    for cold in (False, True):
        cache = O.OptimizerCache()
        if cold:
            opt = cache.for_scenario(scn)
            opt.__dict__["warm_solver"] = opt.solver
        rows.append(O.solve_scenario(scn, cache=cache, refine=False))
    warm, cold = rows
    assert warm["status"] == cold["status"] == "optimal"
    assert warm["conic_updates"] >= 1 and cold["conic_updates"] >= 1
    assert warm["iterations"] <= 8 < cold["iterations"], (warm["iterations"], cold["iterations"])
    # both converged to IPOPT's tol 1e-10 (scaled KKT) on the same optimum: measured 3e-13 apart
    assert abs(warm["t_days"] / cold["t_days"] - 1.0) < 1e-10
    assert warm["miss"] < options.MISS_TOL and cold["miss"] < options.MISS_TOL    # the outer loop's test


def test_starts_whose_screens_coincide_are_solved_once(monkeypatch):
    """The main job's 2030-11-18: both grid starts' linear screens land on one point (measured
    8e-16 apart), so semi3's NLP is solved once (docs/scenario.md, SCREEN_SAME), and the row is the
    one two solves give: the same analytic optimum (measured 4e-11 relative; IPOPT's tol is 1e-10
    scaled) and the same refined time (1.4e-12)."""
    import yaml
    from pathlib import Path
    from astral.optimize import planet
    raw = yaml.safe_load((Path(__file__).resolve().parents[1] / "scenarios" / "sep-mars-2030.yaml").read_text())
    raw.pop("scan")
    raw["departure"]["date"] = "2030-11-18"
    scn, cache = validate_mapping(raw), O.OptimizerCache()
    merged = O.solve_scenario(scn, cache=cache)
    monkeypatch.setattr(planet, "SCREEN_SAME", -1.0)          # no two screens coincide
    both = O.solve_scenario(scn, cache=cache)
    assert merged["status"] == both["status"] == "optimal"
    assert (merged["screens"], merged["starts"]) == (2, 1) and (both["screens"], both["starts"]) == (2, 2)
    assert abs(merged["t_days"] / both["t_days"] - 1.0) < 1e-9
    assert abs(merged["t_days_refined"] / both["t_days_refined"] - 1.0) < 1e-9
    assert merged["miss_numeric_refined"] < 1e-8
