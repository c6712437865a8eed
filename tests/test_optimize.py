"""The optimizer (astral.optimize): known answers from the closed forms, derivatives,
honesty against the numeric propagator, refine, brute force, failures as rows, CLI."""
import copy
import math

import numpy as np
import pytest
from click.testing import CliRunner

from astral import optimize as O
from astral.optimize import model, options, shape
from astral.scenario import validate_mapping

BASE = dict(name="t", model=dict(alpha=1.4, epsilon=0.01), thrust=dict(angle_deg=0),
            initial=dict(circular=True), target=dict(radius=1.524),
            optimize=dict(objective="min_time", vary=["angle_deg"]))


def case(**kw):
    d = copy.deepcopy(BASE)
    for k, v in kw.items():
        if v is None:
            d.pop(k, None)
        else:
            d[k] = v
    return d


def solve(d, method=None, refine=None):
    return O.solve_scenario(validate_mapping(d), method=method, refine=refine)


def test_radius_min_time_is_transverse_and_matches_eq80():
    """Circular start, radius target, linear method: the optimum is transverse up to O(eps)
    (the radial component only enters the time through the O(1) drift tau1 against T0/eps,
    so beta* = O(eps) rad), and phi_end is the closed-form inverse of eq. (80),
    f^(2-alpha) = 1 - 2(2-alpha) eta phit at f = 1/r_f."""
    a, eps, rf = 1.4, 0.01, 1.524
    row = solve(case(), method="linear")
    assert row["status"] == "optimal"
    beta = math.radians(row["angle_deg"])
    assert abs(beta) < 5 * eps          # measured 0.029 rad = 2.9 eps
    eta = math.cos(beta)
    phit = (1.0 - rf ** -(2 - a)) / (2 * (2 - a) * eta)      # eq. (80) inverted
    # the NLP meets its constraint to 1e-10 and the kernel is eq. (80) itself
    assert row["phi_end"] == pytest.approx(phit / eps, rel=1e-9)


def test_min_epsilon_matches_closed_form_inverse():
    """min_epsilon, transverse thrust, circular start, linear method: at the optimum the
    arrival takes exactly max_days, and with e = zeta = 0 the time is T0/eps with
    T0 = int f^(-3/2) dphit, f^(2-alpha) = 1 - c phit (eq. 80, c = 2(2-alpha)):
    T0 = [1 - (1 - c phit)^(1-m)]/(c (1-m)), m = 3/(2(2-alpha)). So eps = T0(phit_f)/t_max."""
    from astral.constants import t_from_days
    a, rf, days = 1.4, 1.524, 1500.0
    d = case(target=dict(radius=rf, max_days=days),
             optimize=dict(objective="min_epsilon", vary=["epsilon"], bounds={"epsilon": [1e-3, 0.1]}))
    row = solve(d, method="linear")
    assert row["status"] == "optimal"
    c, m = 2 * (2 - a), 3 / (2 * (2 - a))
    phit = (1 - rf ** -(2 - a)) / c
    T0 = (1 - (1 - c * phit) ** (1 - m)) / (c * (1 - m))
    eps = T0 / float(t_from_days(days))
    # T0 inside the kernel comes from the RK6 slow solution (error < 1e-9, averaged.py)
    assert row["epsilon"] == pytest.approx(eps, rel=1e-7)
    assert row["t_days"] == pytest.approx(days, rel=1e-8)


def test_orbit_target_angle_from_eq90():
    """Target p and omega with the linear method: eq. (80)/(79) give ln(p_t/p0) = 2 eta I and
    eq. (90) gives omega - omega0 = (2-alpha)/2 zeta I, so tan(beta) = 4 dw / ((2-alpha) ln p_t)."""
    a, pt, dw_deg = 1.4, 1.3, 4.0
    d = case(initial=dict(elements=dict(f=1.0, e=0.05, omega_deg=0.0)),
             target=dict(orbit=dict(p=pt, omega_deg=dw_deg)),
             optimize=dict(objective="feasible", vary=["angle_deg"]))
    row = solve(d, method="linear")
    assert row["status"] == "optimal"
    beta = math.atan(4 * math.radians(dw_deg) / ((2 - a) * math.log(pt)))
    assert math.radians(row["angle_deg"]) == pytest.approx(beta, abs=1e-8)
    assert row["p_end"] == pytest.approx(pt, rel=1e-9)


def _numpy_fg(opt, x, val):
    """Objective and constraints on the numpy path of the same model."""
    pv = opt.param_vector(val)
    q = model.quantities(opt.shape, [np.array(v) for v in x], list(pv))
    z = model.endpoint(opt.shape, q)
    g = [c[0] for c in model.constraints(opt.shape, q, z)]
    return np.array([float(model.objective(opt.shape, q, z))] + [float(v) for v in g])


@pytest.mark.parametrize("method,objective", [("first", "min_time"), ("linear", "min_dv"),
                                              ("linear", "min_time")])
def test_casadi_derivatives_match_finite_differences(method, objective):
    """d(objective, constraints)/dx by CasADi vs central differences of the numpy path
    (h = 1e-5: truncation ~h^2 |f'''| ~ 1e-10, roundoff ~1e-16/h ~ 1e-11)."""
    d = case(target=dict(radius=1.524, max_days=2000),
             initial=dict(elements=dict(f=1.0, e=0.03, omega_deg=30.0)),
             optimize=dict(objective=objective, vary=["angle_deg", "e"]))
    scn = validate_mapping(d)
    opt = O.OptimizerCache().for_scenario(scn, method)
    val, bounds = opt.case_values(scn)
    x = np.array([{"beta0": 0.2, "len0": 0.15, "e0": 0.03}[k] for k in opt.shape.free])
    opt.set_refs(val, x)
    J = np.array(opt.jac_fun(x, opt.param_vector(val)))
    h = 1e-5
    for i in range(len(x)):
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        fd = (_numpy_fg(opt, xp, val) - _numpy_fg(opt, xm, val)) / (2 * h)
        # linear: the time's slow solution has 40 RK6 steps on symbols vs the default count on
        # numpy (both < 1e-9 from the exact slow ODE), hence the looser bound
        tol = 1e-6 if method == "first" else 1e-5
        np.testing.assert_allclose(J[:, i], fd, rtol=tol, atol=tol)


def test_min_dv_matches_numeric_quadrature():
    """dv = eps int u^alpha dt of the optimum, vs the same integral on the numeric trajectory
    (trapezoid on 40 points/rev, error < 1e-6); measured 5.9e-6 relative at eps = 0.01."""
    from astral.propagate.numeric import propagate
    eps = 0.01
    d = case(target=dict(radius=1.524, max_days=2000),
             optimize=dict(objective="min_dv", vary=["angle_deg"]))
    scn = validate_mapping(d)
    opt = O.OptimizerCache().for_scenario(scn, "linear")   # linear: the slow quadrature in closed form (fast build)
    row = opt.solve(scn)
    assert row["status"] == "optimal"
    val, _b = opt.case_values(scn)
    b = math.radians(row["angle_deg"])
    pr = opt.problem_at(np.array([{"beta0": b}.get(k, row["phi_end"] * eps) for k in opt.shape.free]), val, scn)
    phi = np.linspace(0, pr.phi_end, int(40 * pr.phi_end / (2 * np.pi)))
    tr = propagate(pr, phi=phi)
    integrand = eps * tr.u ** (1.4 - 2) * np.sqrt(tr.k)          # eps u^alpha dt/dphi, dt/dphi = sqrt(k)/u^2
    dv_num = np.trapezoid(integrand, tr.phi)
    # measured 5.9e-6 relative at eps = 0.01 (the revolution average of u^alpha dt is exact to
    # O(eps) per revolution and its oscillating part integrates to O(eps^2)); bound 1e-4
    assert row["dv"] == pytest.approx(dv_num, rel=1e-4)


@pytest.mark.parametrize("method", ["first", "second"])
def test_optimal_rows_within_measured_error(method):
    """Every optimal row's miss_numeric is within the method's measured error: first, (2-11) eps
    relative in r (docs/notes/thesis-check.md §4; measured here 0.36-2.2 eps); second, O(eps^2)
    (measured 0.7-12.8 eps^2, at most 0.26 eps, at eps = 0.005, 0.02 and r_f = 1.3, 2.0):
    bound 30 eps^2 (ERR_SECOND, docs/notes/thesis-check.md §5.2)."""
    for eps in (0.005, 0.02):
        for rf in (1.3, 2.0):
            d = case(model=dict(alpha=1.4, epsilon=eps), target=dict(radius=rf))
            row = solve(d, method=method)
            assert row["status"] == "optimal"
            assert row["miss"] < 1e-9
            if method == "first":
                assert row["miss_numeric"] / rf < 11 * eps
            else:
                assert row["miss_numeric"] / rf < 30 * eps ** 2


def test_fixed_angle_escape_bound_scales_with_eta():
    """The analytic escape phit scales as 1/eta (eq. 80: f^(2-alpha) = f0^(2-alpha) - 2(2-alpha) eta phit),
    so a fixed 60 deg arc (eta = 1/2) may run twice the transverse bound: alpha = 0, eps = 0.01 reaches
    r = 1.524 at phit = 0.27 > the transverse 0.2233 (the trade study's row was 'not reachable').
    Numeric reference: the first crossing of r = 1.524 by astral.propagate.numeric.propagate (DOP853, 1e-12)
    on a 5e-4 rad grid (time interpolation error ~1e-6 days). The second approximation's time is
    O(eps^2) relative (ERR_SECOND eps^2 = 30 eps^2; measured 2128.13 vs 2126.49 days = 7.7 eps^2)."""
    from astral.constants import days_from_t
    from astral.propagate.numeric import propagate
    from astral.problem import Direction, State, single_arc
    eps, rf = 0.01, 1.524
    d = case(model=dict(alpha=0.0, epsilon=eps), thrust=dict(angle_deg=60), target=dict(radius=rf, max_days=2500),
             optimize=dict(objective="min_time", vary=[], bounds={"angle_deg": [-60, 60]}))
    row = solve(d, method="second")
    assert row["status"] == "optimal", row["message"]
    pr = single_arc(0.0, eps, Direction.from_angles(60.0), State(1.0, 0.0, 1.0), 30.0)
    tr = propagate(pr, phi=np.linspace(20.0, 30.0, 20001))
    r = 1.0 / tr.u
    j = int(np.argmax(r >= rf))
    ph = np.interp(rf, r[j - 1:j + 1], tr.phi[j - 1:j + 1])
    t_num = float(days_from_t(np.interp(ph, tr.phi, tr.t)))
    assert abs(row["t_days"] - t_num) < options.ERR_SECOND * eps ** 2 * t_num


def test_escape_bound_floors():
    """min |eta| over angle bounds: a box holding +-90 deg has no finite escape (eta = 0), so the
    floor applies; otherwise the box's farthest angle from transverse."""
    assert shape.abs_cos_min(-math.pi / 2, math.pi / 2) == 0.0
    assert shape.abs_cos_min(math.radians(-60), math.radians(30)) == pytest.approx(0.5, rel=1e-12)
    assert shape.abs_cos_min(math.radians(100), math.radians(120)) == pytest.approx(math.cos(math.radians(100)) * -1)
    scn = validate_mapping(case(optimize=dict(objective="min_time", vary=["angle_deg"])))
    opt = O.OptimizerCache().for_scenario(scn, "linear")
    val, b = opt.case_values(scn)
    assert shape.eta_min(opt.shape, val, b, 0) == options.ETA_FLOOR_FREE


def test_expected_error_of_first_covers_eccentric_arcs():
    """expected_error for --method first grows with e: at e0 = 0.5 (alpha = 0, 45 deg, eps = 0.0025,
    window f >= 0.7 f0 as in tests/test_first.py) the measured relative error in r is 22.3 eps, twice
    the circular-orbit coefficient 11 the constant used to give; err_first(0.5) = 26.5 covers it."""
    from astral.analytic import averaged as A
    from astral.core.elements import state_from_elements
    from astral.propagate.numeric import propagate
    from astral.problem import Direction, State, single_arc
    alpha, eps, e0 = 0.0, 0.0025, 0.5
    d, f0 = Direction.from_angles(45.0), 1 / (1 + e0)
    p = np.linspace(0, 0.25, 501)
    s = A.slow_solution(alpha, d.eta, d.zeta, f0, e0, 0.0, p)
    pend = p[np.argmax((s.f < 0.7 * f0) | s.escape) - 1]
    u0, du0, k0 = state_from_elements(f0, e0, 0.0)
    phi = np.linspace(0, pend / eps, int(pend / eps * 16) + 2)
    tr = propagate(single_arc(alpha, eps, d, State(u0, du0, k0), phi[-1]), phi=phi)
    err = float(np.abs(tr.u / A.arc(alpha, eps, d.eta, d.zeta, u0, du0, k0, phi).u - 1).max())
    assert err > options.ERR_FIRST * eps                 # the old constant was below the measured error
    opt = O.OptimizerCache().for_scenario(validate_mapping(case()), "first")
    assert err <= opt.expected_error(eps, e0, 1.0)
    assert opt.expected_error(eps, 0.0, 1.0) == pytest.approx(options.ERR_FIRST * eps)


def test_refine_is_exact():
    """--refine: least-squares shooting on the numeric propagator closes the target to 1e-8
    (miss_numeric_refined); miss_numeric stays the numeric miss of the analytic optimum in the
    row (the same as without refine, to rounding of the identical propagation), valid keeps
    judging those analytic numbers and validity names both."""
    d = case(target=dict(radius=1.524, max_days=1500),
             optimize=dict(objective="min_epsilon", vary=["angle_deg", "epsilon"]))
    # method second: its optimum is O(eps^2) off the numeric one, so the refine has work to do
    # (semi3's is 5e-7 off here, already near the refine's target)
    plain = solve(d, method="second", refine=False)
    row = solve(d, method="second", refine=True)
    assert row["status"] == "optimal"
    assert row["miss_numeric"] > 1e-6                   # the analytic optimum is O(eps^2) off ...
    assert row["miss_numeric"] == pytest.approx(plain["miss_numeric"], rel=1e-9)
    assert row["miss_numeric_refined"] < 1e-8           # ... the refined one is exact
    assert row["t_days_refined"] == pytest.approx(1500.0, rel=1e-8)
    assert row["valid"] == plain["valid"] and row["valid_refined"]
    assert row["validity"] == f"analytic: {plain['validity']} ; refined: exact (numeric)"


def test_brute_force_grid_is_not_better():
    """Brute force over the same variables (angle grid; for each angle the exact phit of
    r = r_f by bisection on the numpy model): the optimizer's time is never worse."""
    scn = validate_mapping(case())
    opt = O.OptimizerCache().for_scenario(scn, "first")
    row = opt.solve(scn)
    val, bounds = opt.case_values(scn)
    betas = np.radians(np.linspace(-10, 10, 81))
    lo, hi = np.full_like(betas, 1e-3), np.full_like(betas, 0.5)
    ib = opt.shape.free.index("beta0")

    def ends(phit):
        X = np.empty((len(betas), 2))
        X[:, ib], X[:, 1 - ib] = betas, phit
        q = model.quantities(opt.shape, [X[:, 0], X[:, 1]], list(opt.param_vector(val)))
        return model.endpoint(opt.shape, q)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        far = 1.0 / ends(mid)["u"] > val["rf"]
        hi, lo = np.where(far, mid, hi), np.where(far, lo, mid)
    from astral.constants import days_from_t
    t_grid = days_from_t(np.min(ends(0.5 * (lo + hi))["t"]))
    assert row["objective"] <= t_grid * (1 + 1e-9)


@pytest.mark.parametrize("d,status,word", [
    # no time limit: the escape spiral reaches r = 1000 past the analytic arc bound (issue 12: the
    # domain stops it, not a proof of infeasibility)
    (case(target=dict(radius=1000.0)), "outside_domain", "not reached inside the analytic domain"),
    (case(target=dict(radius=3.0, max_days=300)), "infeasible", "max_days"),
    (case(target=dict(orbit=dict(p=1.01, e=0.5))), "infeasible", "not reachable"),
    (case(target=dict(body="mars", mode="rendezvous"), departure=dict(body="earth", date="2030-01-01"),
          initial=None), "infeasible", "free more"),
    (case(optimize=dict(objective="min_epsilon")), "failed", "max_days"),
])
def test_unreachable_targets_are_rows(d, status, word):
    """Unreachable or ill-posed targets: a row with status and message, never a crash or NaN status."""
    row = O.solve_case(d)
    assert row["status"] == status
    assert word in row["message"]


def test_cache_reuses_the_nlp():
    """One NLP per shape: cases differing only in numbers share the built optimizer."""
    solve = O.CaseSolver()
    solve(case(model=dict(alpha=1.4, epsilon=0.007)))
    n = len(solve.cache)
    row = solve(case(model=dict(alpha=1.4, epsilon=0.013), target=dict(radius=1.7)))
    assert len(solve.cache) == n == 1 and row["status"] == "optimal"


def test_cli(tmp_path):
    """astral optimize: exit 0 with the contract's columns first (also for infeasible rows),
    2 for bad input (unknown decision variable)."""
    import yaml
    from astral.cli import main
    from astral.tables import RESULT_COLUMNS
    import pandas as pd
    good = tmp_path / "good.yaml"
    good.write_text(yaml.safe_dump(case()))
    out = tmp_path / "out.csv"
    r = CliRunner().invoke(main, ["optimize", str(good), "-o", str(out), "--method", "first"])
    assert r.exit_code == 0, r.output
    df = pd.read_csv(out)
    assert list(df.columns[:len(RESULT_COLUMNS)]) == RESULT_COLUMNS and df.status[0] == "optimal"
    far = tmp_path / "far.yaml"
    far.write_text(yaml.safe_dump(case(target=dict(radius=3.0, max_days=300))))
    r = CliRunner().invoke(main, ["optimize", str(far), "--method", "first"])
    assert r.exit_code == 0 and "infeasible" in r.output
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(case(optimize=dict(objective="min_time", vary=["thrust_power"]))))
    r = CliRunner().invoke(main, ["optimize", str(bad)])
    assert r.exit_code == 2 and "thrust_power" in r.output


def test_optimize_grid_is_the_scan_expansion(tmp_path):
    """astral optimize expands scan.grid with astral.scan.expand_cases (the scan's own expansion):
    a grid over model.accel_mm_s2 replaces the base's epsilon (scan.EXCLUSIVE), the rows carry the
    grid column first (scan.order_columns) and eps is proportional to the acceleration."""
    import yaml
    from astral.cli import main
    from astral.tables import RESULT_COLUMNS
    import pandas as pd
    d = case(optimize=dict(objective="min_time", vary=["angle_deg"], method="linear"))
    d["scan"] = dict(grid={"model.accel_mm_s2": [0.06, 0.12]})
    p = tmp_path / "acc.yaml"
    p.write_text(yaml.safe_dump(d))
    df, _w = O.optimize_table(str(p))
    assert list(df.columns[:1 + len(RESULT_COLUMNS)]) == ["model.accel_mm_s2"] + RESULT_COLUMNS
    assert list(df["model.accel_mm_s2"]) == [0.06, 0.12] and (df.status == "optimal").all()
    assert df.epsilon[1] / df.epsilon[0] == pytest.approx(2.0, rel=1e-12)
    out = tmp_path / "acc.csv"
    r = CliRunner().invoke(main, ["optimize", str(p), "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert "model.accel_mm_s2" in pd.read_csv(out).columns


@pytest.mark.parametrize("method", ["linear", "second"])
def test_sqpmethod_finds_the_ipopt_optimum(method):
    """optimize.solver: sqpmethod (CasADi's SQP, regularized exact Hessian) solves the same
    NLP: same optimum as IPOPT to the solvers' tolerances (1e-8 on the scaled problem)."""
    d = case()
    ip = solve(d, method=method)
    d["optimize"] = dict(d["optimize"], solver="sqpmethod")
    sq = solve(d, method=method)
    assert ip["status"] == sq["status"] == "optimal"
    assert sq["t_days"] == pytest.approx(ip["t_days"], rel=1e-7)
    assert sq["angle_deg"] == pytest.approx(ip["angle_deg"], abs=1e-4)


def test_multistart_never_worse_than_one_start():
    """optimize.multistart: N starts from the best grid points; the best of them is kept, so
    the objective is never worse than the single-start one (IPOPT tolerance)."""
    one = solve(case(), method="second")
    d = case()
    d["optimize"] = dict(d["optimize"], multistart=4)
    many = solve(d, method="second")
    assert many["status"] == "optimal" and many["starts"] == 4
    assert many["objective"] <= one["objective"] * (1 + 1e-9)


def _analytic_at(angle_deg, phi, eps=0.01, alpha=1.4):
    from astral import analytic
    from astral.problem import Direction, State, single_arc
    prob = single_arc(alpha, eps, Direction.from_angles(angle_deg), State(1.0, 0.0, 1.0), float(np.max(phi)))
    return analytic.propagate(prob, phi=np.atleast_1d(phi), method="second")


def test_point_target_reached_no_slower_than_a_known_solution():
    """Point target (r, phi): a constant 25 deg thrust reaches (r*, phi* = 15 rad) by
    construction (same analytic model); min_time must reach the point (miss at NLP
    tolerance) no later than that known feasible solution."""
    known = _analytic_at(25.0, 15.0)
    d = case(target=dict(point=dict(r=float(known.r[0]), phi_deg=math.degrees(15.0))))
    d["optimize"] = dict(objective="min_time", vary=["angle_deg"])
    row = solve(d, method="second")
    assert row["status"] == "optimal" and row["miss"] < 1e-8
    from astral.constants import days_from_t
    assert row["t_days"] <= days_from_t(known.t[0]) * (1 + 1e-9)
    # the arrival angle is the target's, modulo whole revolutions
    assert abs(math.remainder(row["phi_end"] - 15.0, 2 * math.pi)) < 1e-8


def test_max_radius_within_max_days_beats_an_angle_grid():
    """max_radius with max_days: the optimum's r at t = t_max is not below the best of a
    1-degree grid of constant angles evaluated on the same analytic model (r(t_max) by
    interpolation on a fine phi grid, error << the grid's resolution effect)."""
    from astral.constants import t_from_days
    t_max = t_from_days(600.0)
    d = case(target=dict(radius=3.0, max_days=600.0))
    d["optimize"] = dict(objective="max_radius", vary=["angle_deg"])
    row = solve(d, method="second")
    assert row["status"] == "optimal" and row["t_days"] == pytest.approx(600.0, rel=1e-7)
    best = 0.0
    phi = np.linspace(0.0, 20.0, 4001)
    for ang in np.arange(-40.0, 40.5, 1.0):
        tr = _analytic_at(ang, phi)
        best = max(best, float(np.interp(t_max, tr.t, tr.r)))
    assert row["r_end"] >= best * (1 - 1e-6)
    assert row["r_end"] <= best * (1 + 1e-3)   # a 1-degree grid is within 1e-3 of a smooth optimum


@pytest.mark.parametrize("model,initial", [
    (dict(alpha=1.4, epsilon=1.0), dict(circular=True)),                          # t_days was -4607 .. -5367
    (dict(alpha=1.4, epsilon=0.01), dict(elements=dict(f=1.0, e=0.95, omega_deg=0.0))),  # was -1712 .. -2015
])
def test_impossible_optimum_is_outside_domain_not_optimal(model, initial):
    """The analytic formulas continue smoothly past their domain and IPOPT converges there: such
    a row is outside_domain with the reason (contract), never optimal with a negative time."""
    row = solve(case(model=model, initial=initial,
                     optimize=dict(objective="min_time", vary=["angle_deg"], bounds={"angle_deg": [-60, 60]})))
    if row["status"] == "optimal":                 # a genuine optimum is physical
        assert row["t_days"] > 0 and row["e_end"] < 1
    else:
        assert row["status"] in ("outside_domain", "infeasible", "failed"), row
        assert row["valid"] is False
    if row["status"] == "outside_domain":
        assert "outside the model's domain" in row["message"] and row["t_days"] <= 0 or row["e_end"] >= 1


def test_scan_summary_best_is_a_trusted_row(tmp_path):
    """The summary's best row is optimal and valid (or refined exact), never an invalid optimum."""
    from astral.scan import best_and_counts
    rows = [{"case": "a", "status": "optimal", "objective": "-2015.0", "valid": "False", "valid_refined": ""},
            {"case": "b", "status": "optimal", "objective": "700.0", "valid": "True"},
            {"case": "c", "status": "optimal", "objective": "650.0", "valid": "False", "valid_refined": "True"},
            {"case": "d", "status": "outside_domain", "objective": "-5000.0", "valid": "False"}]
    counts, best = best_and_counts(rows)
    assert best["case"] == "c" and counts == {"optimal": 3, "outside_domain": 1}


def test_optimizer_cache_is_bounded_and_eviction_changes_no_row():
    """OptimizerCache keeps at most max_shapes Optimizers (each 100-250 MB of CasADi graphs; an
    unbounded cache grew to 20 GB on the many-shape audit): the least recently used is evicted,
    and a case solved again after its shape was evicted gives the same row (no warm start)."""
    def case(alpha):
        return validate_mapping({"name": f"a{alpha}", "model": {"alpha": alpha, "epsilon": 0.02},
                                 "thrust": {"angle_deg": 0}, "initial": {"circular": True},
                                 "target": {"radius": 1.5, "max_days": 3000},
                                 "optimize": {"vary": ["angle_deg"], "bounds": {"angle_deg": [-60, 60]}}}, "t")
    keep = ("status", "objective", "angle_deg", "t_days", "r_end", "miss_numeric", "valid")
    cache = O.OptimizerCache(max_shapes=2)
    first = O.solve_scenario(case(0.0), cache=cache)
    for a in (1.0, 2.0, 1.0):                    # alpha 0's shape is evicted by alpha 2's
        O.solve_scenario(case(a), cache=cache)
    assert len(cache) == 2 and cache.evictions == 1
    again = O.solve_scenario(case(0.0), cache=cache)
    assert len(cache) == 2 and cache.evictions == 2       # alpha 2's went (1.0 was used last)
    assert first["status"] == "optimal"
    assert {k: first[k] for k in keep} == {k: again[k] for k in keep}
    with pytest.raises(ValueError, match="max_shapes"):
        O.OptimizerCache(max_shapes=0)


def test_on_bounds_names_the_variables_an_optimum_sits_on():
    """on_bounds: a min-time radius case whose optimal angle (5.6 deg with bounds +-60, measured)
    lies outside +-3 deg ends on the upper bound, and the row says so by the user's name; with
    +-60 (the batch's certified optimum) the column is empty."""
    d = {"name": "r", "model": {"alpha": 1.4, "epsilon": 0.02}, "thrust": {"angle_deg": 0},
         "initial": {"circular": True}, "target": {"radius": 1.5, "max_days": 3000},
         "optimize": {"objective": "min_time", "vary": ["angle_deg"], "bounds": {"angle_deg": [-60, 60]}}}
    wide = O.solve_case(d)
    assert wide["status"] == "optimal" and wide["on_bounds"] == ""
    assert 5.0 < wide["angle_deg"] < 6.0
    d["optimize"]["bounds"]["angle_deg"] = [-3, 3]
    tight = O.solve_case(d)
    assert tight["status"] == "optimal" and tight["on_bounds"] == "angle_deg (upper)"
    assert tight["angle_deg"] == pytest.approx(3.0, abs=1e-6) and tight["t_days"] > wide["t_days"]


def test_multistart_never_worse_than_one_start_on_the_ipopt_path():
    """A radius case on the IPOPT path (optimize.refine: the batch does not take it): alpha 1.4,
    eps 0.0233, e0 0.291, r 1.466. One start does not converge; its rescue starts (claims.rescue)
    find 466.75 days at -43.1 deg. With multistart 3, under the old rule (rescue only when no
    start converged) a second start converged to 1828.29 days, no rescue ran, and more starts gave
    a 3.9x slower answer (measured: 1 of 140 random such cases). The claims' steps now follow the
    single start's record, and their best joins the multistart's (Optimizer.solve)."""
    d = {"name": "ms-ipopt", "model": {"alpha": 1.4, "epsilon": 0.023311146473502783}, "thrust": {"angle_deg": 0.0},
         "initial": {"elements": {"f": 1.0, "e": 0.29090966942962404, "omega_deg": 242.54368650123996}},
         "target": {"radius": 1.4655328453121492, "max_days": 3000},
         "optimize": {"objective": "min_time", "vary": ["angle_deg"], "bounds": {"angle_deg": [-60, 60]},
                      "refine": True}}
    one = O.solve_case(copy.deepcopy(d))
    d["optimize"]["multistart"] = 3
    many = O.solve_case(d)
    assert one["status"] == many["status"] == "optimal"
    assert one["starts"] > 1 and one["t_days"] < 500.0, (one["starts"], one["t_days"])    # rescued
    assert many["t_days"] <= one["t_days"] * (1.0 + 1e-9), (one["t_days"], many["t_days"])


def test_multistart_never_worse_than_the_batch_single_start():
    """A radius case the batch covers (alpha 1.4, eps 0.00456, e0 0.1, r 1.154, angle in +-60 deg):
    one start is the batch's Newton, 977.96 days at -52.2 deg; IPOPT's multistart from the same best
    grid point ends at the -60 deg bound, 1115.40 days (measured, 1 of 2 such cases in 60 random
    radius cases). With optimize.multistart the batch's single-start optimum is kept where it is
    better (optimize.better_row), so more starts never give a slower answer."""
    d = {"name": "ms", "model": {"alpha": 1.4, "epsilon": 0.004563715764590159}, "thrust": {"angle_deg": 0.0},
         "initial": {"elements": {"f": 1.0, "e": 0.1, "omega_deg": 70.25742777491504}},
         "target": {"radius": 1.153706028651121, "max_days": 3000},
         "optimize": {"objective": "min_time", "vary": ["angle_deg"], "bounds": {"angle_deg": [-60, 60]}}}
    one = O.solve_case(copy.deepcopy(d))
    d["optimize"]["multistart"] = 3
    many = O.solve_case(d)
    assert one["status"] == many["status"] == "optimal" and one["t_days"] < 1000.0, one["t_days"]
    assert many["t_days"] <= one["t_days"] * (1.0 + 1e-9), (one["t_days"], many["t_days"])
