"""The semi methods' table tier inside the search (astral.optimize.tiers, semi_tables.FAST): its
tables against the spectral reference, its arcs against the exact motion and the full tables,
and the rows: certified on their trajectory's eccentricity, solved again on the full tables
beyond the fast tables' domain; the coarse slow steps of planet targets, certified on model_diff."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from astral.analytic import semi_tables as st
from astral.analytic.semi import TableProvider, arc_semi
from astral.core.elements import state_from_elements
from astral.optimize import CaseSolver, OptimizerCache, shape_of, tiers
from astral.scenario import validate_mapping
from astral.settings import DEFAULT

TIMING = ("solve_ms", "nlp_solve_ms", "t_nlp_eval_ms", "refine_ms")


def radius(e0, rf, name="h"):
    return validate_mapping({"name": name, "model": {"alpha": 1.4, "epsilon": 0.02}, "thrust": {"angle_deg": 0},
                             "initial": {"elements": {"f": 1.0, "e": e0, "omega_deg": 0.0}},
                             "target": {"radius": rf, "max_days": 3000},
                             "optimize": {"objective": "min_time", "vary": ["angle_deg"],
                                          "bounds": {"angle_deg": [-60, 60]}}}, "test")


def differing(a, b):
    """The non-timing columns where two rows differ (NaN equal to NaN)."""
    def eq(x, y):
        return x == y or (isinstance(x, float) and isinstance(y, float) and np.isnan(x) and np.isnan(y))
    return {k: (a.get(k), b.get(k)) for k in (set(a) | set(b)) - set(TIMING) if not eq(a.get(k), b.get(k))}


@pytest.mark.parametrize("alpha, rate_tol, periodic_tol, full_periodic", [
    (0.0, 5e-10, 5e-7, 2e-5),       # measured: fast 1.6e-10, 1.6e-7; full 1.2e-8, 6.3e-5
    (1.4, 1e-13, 2e-9, 3e-9),       # fast 2.5e-14, 5.2e-10; full 2.6e-14, 1.4e-8
    (2.6, 3e-14, 1e-9, 1e-9),       # fast 9.3e-15, 2.7e-10; full 8.6e-15, 3.7e-9
])
def test_fast_tables_against_the_spectral_reference(alpha, rate_tol, periodic_tol, full_periodic):
    """On random points with e <= FAST.e_max (f 0.5 .. 2, any direction; eps 0.03), the fast
    tables' rates and periodic parts against the spectral averages (Spectral, N = 256), relative
    to 1 + |value|: within the bounds; the rates as accurate as the full tables' (to 2x) and the
    periodic parts more accurate (the full tables' error bounded below, so the comparison can
    fail): the claim of semi_tables.FAST."""
    rng = np.random.default_rng(3)
    n = 300
    e, w = rng.uniform(0, st.FAST.e_max, n), rng.uniform(0, 2 * np.pi, n)
    f, phi, b = rng.uniform(0.5, 2.0, n), rng.uniform(0, 2 * np.pi, n), rng.uniform(-1.5, 1.5, n)
    args = (0.03, np.cos(b), np.sin(b), f, e * np.cos(w), e * np.sin(w))
    spec = st.Spectral(alpha, 256, order=3)
    ref_r, ref_p = spec.rates(*args), spec.periodic(*args, phi)
    flat = lambda p: list(p[0]) + [p[1], p[2]]
    rel = lambda got, ref: max(float(np.max(np.abs(np.asarray(a) - np.asarray(c)) / (1 + np.abs(c))))
                               for a, c in zip(got, ref))
    fast, full = TableProvider(alpha, order=3, tier=st.FAST), TableProvider(alpha, order=3)
    fr, fp = rel(fast.rates(*args), ref_r), rel(flat(fast.periodic(*args, phi)), flat(ref_p))
    assert fr <= rate_tol and fp <= periodic_tol
    assert fr <= 2.0 * max(rel(full.rates(*args), ref_r), 1e-14)
    assert rel(flat(full.periodic(*args, phi)), flat(ref_p)) >= max(full_periodic, fp)


def test_full_tables_against_the_spectral_reference():
    """The full tables over their whole domain (e <= 0.88) at alpha 0, the hardest case (the
    averages grow like (1 - e^2)^-k): their fits weighted by 1/(1 + |value|) (semi_tables._fit)
    keep the error relative to 1 + |value| below 3e-7 in the rates and 3e-3 in the periodic parts
    (measured 1.1e-7 and 1.1e-3 at e 0.7 .. 0.88; unweighted, 4.7e-5 and 8.2e-2 at e <= 0.4)."""
    rng = np.random.default_rng(4)
    n = 300
    e, w = rng.uniform(0, 0.88, n), rng.uniform(0, 2 * np.pi, n)
    f, phi, b = rng.uniform(0.5, 2.0, n), rng.uniform(0, 2 * np.pi, n), rng.uniform(-1.5, 1.5, n)
    args = (0.03, np.cos(b), np.sin(b), f, e * np.cos(w), e * np.sin(w))
    spec = st.Spectral(0.0, 256, order=3)
    flat = lambda p: list(p[0]) + [p[1], p[2]]
    rel = lambda got, ref: max(float(np.max(np.abs(np.asarray(a) - np.asarray(c)) / (1 + np.abs(c))))
                               for a, c in zip(got, ref))
    full = TableProvider(0.0, order=3)
    assert rel(full.rates(*args), spec.rates(*args)) <= 3e-7
    assert rel(flat(full.periodic(*args, phi)), flat(spec.periodic(*args, phi))) <= 3e-3


def test_fast_tables_are_smaller():
    """The point of the tier: fewer table rows and Chebyshev terms (harmonics m <= 19 kept by the
    rows' own threshold) -- the CasADi graph of a semi3 arc's end state (the NLP's model: 6 slow
    steps) on either table set (measured 45161 against 139588 SX instructions)."""
    import casadi as ca
    x = ca.SX.sym("x", 6)

    def size(tier):
        s = arc_semi(1.4, 0.03, x[0], x[1], x[2], x[3], x[4], x[5], n_steps=6, order=3, tier=tier)
        return ca.Function("end", [x], [ca.vertcat(s.u, s.du, s.k, s.t)]).n_instructions()
    fast, full = size(st.FAST), size(None)
    assert fast <= 0.4 * full, (fast, full)
    tab = st.tier_tables(1.4, st.FAST, 3)
    assert 12 <= max(abs(m) for _n, _m, rows in tab.periodic for _mon, m, _p in rows) <= 24


def exact(alpha, eps, beta, u0, du0, k0, phi_end):
    """(u, t) at phi_end of the exact planar motion (polar equations in phi, DOP853 at 1e-13)."""
    h = np.sqrt(k0)

    def rhs(_phi, y):
        r, vr, vt, _t = y
        a = eps * r ** (-alpha)
        w = vt / r
        return [vr / w, (vt * vt / r - 1 / (r * r) + a * np.sin(beta)) / w, (-vr * vt / r + a * np.cos(beta)) / w, 1 / w]
    s = solve_ivp(rhs, (0, phi_end), [1 / u0, -h * du0, h * u0, 0.0], method="DOP853", rtol=1e-13, atol=1e-13)
    return 1 / s.y[0, -1], s.y[3, -1]


@pytest.mark.parametrize("alpha, frac", [(0.0, 2e-4), (1.4, 2e-5)])
def test_fast_arcs_have_the_methods_error(alpha, frac):
    """semi3 arcs from e0 = 0, 0.2, 0.4 (thrust 17 deg from transverse, tau = 0.1 at alpha 0 --
    before its escape -- and 0.3 at 1.4; eps 0.004 .. 0.001): on the fast tables the error
    against the exact motion is the full tables' to `frac` of it, in r and t (measured: 4.5e-5
    at alpha 0, 3.2e-6 at 1.4; 2.6e-2 and 1.2e-4 with the full tables' unweighted fits, whose
    own error that was)."""
    tau = 0.1 if alpha == 0.0 else 0.3
    worst = 0.0
    for e0 in (0.0, 0.2, 0.4):
        u0, du0, k0 = (float(v) for v in state_from_elements(1.0, e0, 0.0))
        for eps in (0.004, 0.002, 0.001):
            phi = tau / eps
            u_x, t_x = exact(alpha, eps, 0.3, u0, du0, k0, phi)
            a = arc_semi(alpha, eps, np.cos(0.3), np.sin(0.3), u0, du0, k0, phi, order=3)
            b = arc_semi(alpha, eps, np.cos(0.3), np.sin(0.3), u0, du0, k0, phi, order=3, tier=st.FAST)
            for full, fast, ex in ((float(a.u), float(b.u), u_x), (float(a.t), float(b.t), t_x)):
                worst = max(worst, abs(fast - full) / abs(full - ex))
    assert worst <= frac


def test_low_eccentricity_rows_stand():
    """e0 = 0.05 to r = 1.5: the fast tier's optimum stays at e <= 0.12 (the key tiers.certified
    reads), its row is optimal on the batch and within 1e-4 of the method's expected error of the
    full tables' row (they are two fits of the same averages: the method's error is the same)."""
    scn = radius(0.05, 1.5)
    sh = shape_of(scn)
    assert tiers.is_fast(sh)
    fast = OptimizerCache().batch(sh).solve([scn], ["h"], DEFAULT)[0]
    assert 0.05 <= fast[tiers.E_KEY] <= 0.15
    row = CaseSolver().solve_many([scn])[0]
    full = OptimizerCache().batch(tiers.full(sh)).solve([scn], ["h"], DEFAULT)[0]
    assert row["status"] == "optimal" and row["solver_status"] == "batch_newton: converged"
    assert tiers.E_KEY not in row and tiers.E_KEY not in full
    assert row["valid"] and abs(row["t_days"] - full["t_days"]) <= 1e-4 * row["expected_error"] * row["t_days"]
    assert row["t_days"] != full["t_days"]          # two tables: the test can tell them apart


def test_an_optimum_beyond_the_fast_domain_is_solved_on_the_full_tables():
    """e0 = 0.39 to r = 1.5 (the guess, 0.39, inside FAST.e_max = 0.4): the batch's fast-tier
    optimum reaches e = 0.44 (measured), so it is not certified and CaseSolver solves the case
    again on the full tables: the row is the full tables' row, every non-timing column."""
    scn = radius(0.39, 1.5)
    sh = shape_of(scn)
    assert tiers.is_fast(sh)
    fast = OptimizerCache().batch(sh).solve([scn], ["h"], DEFAULT)[0]
    assert fast["status"] == "optimal" and fast[tiers.E_KEY] > st.FAST.e_max
    row = CaseSolver().solve_many([scn])[0]
    full = OptimizerCache().batch(tiers.full(sh)).solve([scn], ["h"], DEFAULT)[0]
    assert tiers.retry(tiers.full(sh), full) is None     # it stands (its internal keys removed)
    assert differing(row, full) == {}


def test_ipopt_path_falls_back_to_the_full_tables():
    """The same case on the IPOPT path (Optimizer.solve of the fast shape): solved again on the
    full tables, the row is theirs."""
    scn = radius(0.39, 1.5)
    sh = shape_of(scn)
    cache = OptimizerCache()
    row = cache.get(sh).solve(scn, case="h")
    full = OptimizerCache().get(tiers.full(sh)).solve(scn, case="h")
    assert tiers.E_KEY not in row
    assert differing(row, full) == {}
    assert len(cache) == 2            # the fast shape's Optimizer and the full one's


@pytest.mark.parametrize("case, fast", [
    ({"e0": 0.6, "rf": 1.5}, False),              # the start beyond the fast domain
    ({"e0": 0.0, "rf": 4.5}, False),              # the ellipse from 1 to 4.5: e = 0.64
    ({"e0": 0.0, "rf": 2.0}, True),               # 0.33
    ({"body": "jupiter"}, False),                 # the Earth-Jupiter ellipse: 0.68
    ({"body": "mars"}, True),                     # 0.21 (the launch's 2 km/s: e0 <= 0.13)
])
def test_cases_guessed_beyond_the_fast_domain_start_on_the_full_tables(case, fast, porkchop_cell):
    """A case whose start or target already lies beyond FAST.e_max is searched on the full
    tables from the start (shape.e_guess), not solved twice."""
    if "body" in case:
        d = porkchop_cell("2030-07-01", 600)
        d["target"]["body"] = case["body"]
        scn = validate_mapping(d, "test")
    else:
        scn = radius(case["e0"], case["rf"])
    assert tiers.is_fast(shape_of(scn)) == fast


def mars_flyby(date="2030-11-18", alpha=None):
    import yaml
    from pathlib import Path
    raw = yaml.safe_load((Path(__file__).resolve().parents[1] / "scenarios" / "sep-mars-2030.yaml").read_text())
    raw.pop("scan")
    raw["departure"]["date"] = date
    if alpha is not None:
        raw["model"]["alpha"] = alpha
    return validate_mapping(raw, "mars.yaml")


def test_the_coarse_slow_steps_converge_at_dop853s_order():
    """The search's coarse steps (options.N_SEMI_COARSE = 3) at alpha 1.4 over a Mars-like arc
    (eps 0.03, two revolutions: tau = 0.38, e0 0.1): the end's r and t against 64 steps are off
    by at most 1e-7 relative (measured 7.6e-9 over 20 random directions), and the error falls at
    DOP853's order 8 from 3 to 6 steps (a factor 2^8 = 256; measured orders 7.7 .. 8.1, bounded by
    2^6.5 .. 2^9.5)."""
    from astral.optimize import options
    rng = np.random.default_rng(3)
    for _ in range(5):
        ang = rng.uniform(-1.2, 1.2)
        u0, du0, k0 = (float(v) for v in state_from_elements(1.0, 0.1, rng.uniform(0, 2 * np.pi)))
        run = lambda n: arc_semi(1.4, 0.03, np.cos(ang), np.sin(ang), u0, du0, k0, 4 * np.pi, n_steps=n, order=3)
        ref = run(64)
        err = {n: max(abs(float(run(n).u) / float(ref.u) - 1.0), abs(float(run(n).t) / float(ref.t) - 1.0))
               for n in (options.N_SEMI_COARSE, 2 * options.N_SEMI_COARSE)}
        assert err[options.N_SEMI_COARSE] <= 1e-7, err
        order = np.log2(err[options.N_SEMI_COARSE] / err[2 * options.N_SEMI_COARSE])
        assert 6.5 <= order <= 9.5, (order, err)


def test_planet_targets_search_with_coarse_steps_and_reach_the_six_step_optimum():
    """The main job's Mars flyby (alpha 1.4) is searched with N_SEMI_COARSE slow steps; its row
    stands (model_diff far below COARSE_FRAC of the expected error: measured 2e-11 relative against
    0.006) and is the 6-step search's optimum: the analytic flight time within 1e-8 relative
    (measured 1.9e-10 over the window's 19 dates) and the refined one within 1e-8 (measured 2.3e-8
    days, 1e-10 relative, over the 19). An alpha-0 flyby keeps N_SEMI steps (options.N_SEMI_COARSE's measurement)."""
    from astral.optimize import options
    scn = mars_flyby()
    sh = shape_of(scn)
    assert sh.steps == options.N_SEMI_COARSE
    assert shape_of(mars_flyby(alpha=0.0)).steps == 0
    cache = OptimizerCache()
    row = cache.get(sh).solve(scn, case="m")
    six = cache.get(sh._replace(steps=0)).solve(scn, case="m")
    assert len(cache) == 3 and tiers.STEPS_KEY not in row      # (and the linear screen's Optimizer)
    assert row["status"] == six["status"] == "optimal" and row["valid"] and six["valid"]
    assert row["model_diff"] <= options.COARSE_FRAC * row["expected_error"] / max(row["r_end"], 1.0)
    assert abs(row["t_days"] / six["t_days"] - 1.0) <= 1e-8
    assert abs(row["t_days_refined"] / six["t_days_refined"] - 1.0) <= 1e-8
    assert row["t_days"] != six["t_days"]                       # two models: the test can tell them apart


def test_a_coarse_optimum_the_steps_do_not_resolve_is_solved_again_with_six(monkeypatch):
    """tiers.retry: a row whose model_diff exceeds COARSE_FRAC of the expected error is solved
    again with N_SEMI steps (here every row, COARSE_FRAC made negative): the row is the 6-step
    shape's, every non-timing column, and the internal key never leaves the optimizer."""
    scn = mars_flyby()
    sh = shape_of(scn)
    assert tiers.retry(sh, {tiers.STEPS_KEY: 0.5}) == sh._replace(steps=0)
    assert tiers.retry(sh, {tiers.STEPS_KEY: 1e-6}) is None
    monkeypatch.setattr(tiers, "COARSE_FRAC", -1.0)
    cache = OptimizerCache()
    row = cache.get(sh).solve(scn, case="m")
    six = OptimizerCache().get(sh._replace(steps=0)).solve(scn, case="m")
    assert tiers.STEPS_KEY not in row and tiers.STEPS_KEY not in six
    assert differing(row, six) == {}


def _radius_set():
    """Circular and slightly eccentric starts to 1.3-1.9 AU (alpha 1.4, the batch's shape)."""
    return [radius(e0, rf, name=f"h{i}") for i, (e0, rf) in enumerate([(0.0, 1.3), (0.0, 1.9), (0.02, 1.6),
                                                                     (0.05, 1.45)])]


def test_radius_targets_search_with_coarse_steps_on_the_batch():
    """Radius targets at alpha 1.4 are searched with N_SEMI_COARSE slow steps (shape.search_steps),
    on the batch: each row stands (model_diff within COARSE_FRAC of the expected error; measured
    on the radius benchmark's 980 batch optima: at most 4.8e-7 of it) and is the 6-step batch's
    optimum: the flight time within 1e-8 relative (measured there: 3.4e-10), the status and
    validity the same. At alpha 0 the radius shape keeps N_SEMI steps."""
    from astral.optimize import options
    scns = _radius_set()
    assert all(shape_of(s).steps == options.N_SEMI_COARSE for s in scns)
    assert shape_of(validate_mapping({"name": "a0", "model": {"alpha": 0.0, "epsilon": 0.02}, "thrust": {"angle_deg": 0},
                                      "initial": {"circular": True}, "target": {"radius": 1.5, "max_days": 3000},
                                      "optimize": {"objective": "min_time", "vary": ["angle_deg"]}}, "t")).steps == 0
    rows = CaseSolver().solve_many(scns)
    six = [OptimizerCache().batch(shape_of(s)._replace(steps=0)).solve([s], [s.name], DEFAULT)[0] for s in scns]
    for r, q in zip(rows, six):
        assert r["solver_status"] == q["solver_status"] == "batch_newton: converged", r["case"]
        assert tiers.STEPS_KEY not in r and r["valid"] == q["valid"]
        assert r["model_diff"] <= options.COARSE_FRAC * r["expected_error"] / max(r["r_end"], 1.0)
        assert abs(r["t_days"] / q["t_days"] - 1.0) <= 1e-8
        assert r["t_days"] != q["t_days"]                     # two models: the test can tell them apart


def test_a_coarse_batch_optimum_the_steps_do_not_resolve_is_solved_again_with_six(monkeypatch):
    """CaseSolver's batch follows tiers.retry: a batch row whose model_diff exceeds COARSE_FRAC of
    the expected error (here every row, COARSE_FRAC made negative) is solved again on the 6-step
    shape, whose rows it then is, every non-timing column."""
    scns = _radius_set()
    monkeypatch.setattr(tiers, "COARSE_FRAC", -1.0)
    rows = CaseSolver().solve_many(scns)
    six = [OptimizerCache().batch(shape_of(s)._replace(steps=0)).solve([s], [s.name], DEFAULT)[0] for s in scns]
    for r, q, s in zip(rows, six, scns):
        assert tiers.retry(shape_of(s)._replace(steps=0), q) is None      # it stands (internal keys removed)
        assert differing(r, q) == {}, r["case"]
