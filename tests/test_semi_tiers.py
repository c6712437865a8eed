"""The semi methods' harmonic tier inside the search (astral.optimize.tiers): the truncated tables
are a build with fewer harmonics, their truncation error is what the module states (bounded on
both sides), and every row of the fast tier is the full model's row to TIER_TOL -- solved again
on the full model where the truncation moves the optimum by more."""
import numpy as np
import pytest

from astral.analytic import semi_tables as st
from astral.analytic.semi import TableProvider
from astral.optimize import CaseSolver, OptimizerCache, shape_of, tiers
from astral.scenario import validate_mapping
from astral.settings import DEFAULT

TIMING = ("solve_ms", "nlp_solve_ms", "t_nlp_eval_ms")


def radius(e0, rf, name="h"):
    return validate_mapping({"name": name, "model": {"alpha": 1.4, "epsilon": 0.02}, "thrust": {"angle_deg": 0},
                             "initial": {"elements": {"f": 1.0, "e": e0, "omega_deg": 0.0}},
                             "target": {"radius": rf, "max_days": 3000},
                             "optimize": {"objective": "min_time", "vary": ["angle_deg"],
                                          "bounds": {"angle_deg": [-60, 60]}}}, "test")


def same(a, b):
    keys = (set(a) | set(b)) - set(TIMING)
    return {k: (a.get(k), b.get(k)) for k in keys if not (a.get(k) == b.get(k) or
                                                        (isinstance(a.get(k), float) and np.isnan(a[k]) and
                                                         isinstance(b.get(k), float) and np.isnan(b[k])))}


@pytest.mark.parametrize("order", [2, 3])
def test_truncated_tables_are_a_build_with_fewer_harmonics(order):
    a, b = st.tables(1.4, tiers.HARMONICS_FAST, order=order), st.build_tables(1.4, tiers.HARMONICS_FAST, order=order)
    assert np.array_equal(a.rates, b.rates) and a.rate_rows == b.rate_rows
    assert [(n, r) for n, _m, r in a.periodic] == [(n, r) for n, _m, r in b.periodic]
    assert all(np.array_equal(m1, m2) for (_a, m1, _r), (_b, m2, _s) in zip(a.periodic, b.periodic))
    assert max(abs(m) for _n, _m, rows in a.periodic for _mon, m, _p in rows) == tiers.HARMONICS_FAST


def truncation_error(alpha, e_max, n=20000, seed=1):
    """Max abs difference of the periodic parts (w_f, w_h, w_g, v0, v1) with HARMONICS_FAST
    harmonics from the full tables', over random points with e <= e_max (order 3, eps 0.03)."""
    rng = np.random.default_rng(seed)
    e, w, phi = rng.uniform(0, e_max, n), rng.uniform(0, 2 * np.pi, n), rng.uniform(0, 2 * np.pi, n)
    f = rng.uniform(0.5, 2.0, n)
    b = rng.uniform(-1.5, 1.5, n)
    args = (0.03, np.cos(b), np.sin(b), f, e * np.cos(w), e * np.sin(w), phi)
    full = TableProvider(alpha, order=3).periodic(*args)
    fast = TableProvider(alpha, tiers.HARMONICS_FAST, order=3).periodic(*args)
    flat = lambda p: list(p[0]) + [p[1], p[2]]
    return max(float(np.max(np.abs(np.asarray(x) - np.asarray(y)))) for x, y in zip(flat(full), flat(fast)))


@pytest.mark.parametrize("alpha, e_max, lo, hi", [
    (1.4, 0.2, 0.0, 1e-13),      # measured 1.8e-15: below the rounding of the O(1) parts
    (1.4, 0.3, 3e-13, 3e-11),    # 2.4e-12 (tiers module doc)
    (1.4, 0.5, 5e-9, 5e-7),      # 5.5e-8: the high harmonics matter, the tier check is needed
    (0.0, 0.3, 5e-10, 5e-8),     # 5.0e-9
])
def test_truncation_error_is_the_measured_one(alpha, e_max, lo, hi):
    assert lo <= truncation_error(alpha, e_max) <= hi


def test_low_eccentricity_rows_are_the_full_models():
    """e0 = 0.05: the fast tier's optimum is certified (gap <= TIER_TOL) and its row is the full
    model's row, batch and IPOPT path alike."""
    scn = radius(0.05, 1.5)
    sh = shape_of(scn)
    assert tiers.is_fast(sh) and sh.harmonics == tiers.HARMONICS_FAST
    fast = OptimizerCache().batch(sh).solve([scn], ["h"], DEFAULT)[0]
    assert fast[tiers.GAP_KEY] <= tiers.TIER_TOL
    row = CaseSolver().solve_many([scn])[0]
    full = OptimizerCache().batch(tiers.full(sh)).solve([scn], ["h"], DEFAULT)[0]
    assert row["status"] == "optimal" and row["solver_status"] == "batch_newton: converged"
    assert tiers.GAP_KEY not in row and tiers.GAP_KEY not in full
    assert abs(row["t_days"] / full["t_days"] - 1.0) <= tiers.TIER_TOL
    ipopt_fast = OptimizerCache().get(sh).solve(scn, case="h")
    ipopt_full = OptimizerCache().get(tiers.full(sh)).solve(scn, case="h")
    assert tiers.GAP_KEY not in ipopt_fast
    assert abs(ipopt_fast["t_days"] / ipopt_full["t_days"] - 1.0) <= tiers.TIER_TOL


def test_an_optimum_the_truncation_moves_is_solved_on_the_full_model():
    """e0 = 0.6 (rho^16 = 9e-5): the batch's fast-tier optimum is off the full model's by more than
    TIER_TOL, so CaseSolver solves the case again on the full model: its row is the full model's
    row, every non-timing column."""
    scn = radius(0.6, 4.5)
    sh = shape_of(scn)
    fast = OptimizerCache().batch(sh).solve([scn], ["h"], DEFAULT)[0]
    assert fast["status"] == "optimal" and fast[tiers.GAP_KEY] > tiers.TIER_TOL
    row = CaseSolver().solve_many([scn])[0]
    full = OptimizerCache().batch(tiers.full(sh)).solve([scn], ["h"], DEFAULT)[0]
    assert same(row, full) == {}
    assert fast["t_days"] != full["t_days"]


def test_ipopt_path_falls_back_to_the_full_model():
    """The same case on the IPOPT path (Optimizer.solve of the fast shape): solved again on the
    full model, the row is that model's IPOPT row."""
    scn = radius(0.6, 4.5)
    sh = shape_of(scn)
    cache = OptimizerCache()
    row = cache.get(sh).solve(scn, case="h")
    full = OptimizerCache().get(tiers.full(sh)).solve(scn, case="h")
    assert tiers.GAP_KEY not in row
    assert same(row, full) == {}
    assert len(cache) == 2            # the fast shape's Optimizer and the full one's
