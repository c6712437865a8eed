"""The row's analytic numbers are the method's: Report.validity compares the NLP's analytic end
(its slow solution in a fixed number of steps, options.N_SEMI) with the method's converged
re-propagation (model_diff) and says so when they differ by more than MODEL_FRAC of the expected
error."""
import math

import numpy as np
import pytest

from astral.optimize import OptimizerCache, options, solve_case
from astral.scenario import validate_mapping


def radius(alpha=1.4, eps=0.02, rf=1.6, angle=None, **opt):
    return {"name": "md", "model": {"alpha": alpha, "epsilon": eps},
            "thrust": {"angle_deg": 0 if angle is None else angle}, "initial": {"circular": True},
            "target": {"radius": rf, "max_days": 36000},
            "optimize": {"objective": "min_time", "vary": ["angle_deg"] if angle is None else ["revs"], **opt}}


@pytest.mark.parametrize("case", [dict(eps=0.008, rf=1.3), dict(eps=0.03, rf=1.8), dict(eps=0.02, rf=1.6, multistart=2)])
def test_model_diff_is_negligible_where_the_steps_resolve_the_arc(case):
    """Radius optima of the search benchmark's family (batch path, and the IPOPT path with
    multistart): the NLP's end equals the converged one to <= 1e-5 of the expected error
    (measured at most 3.3e-7 on 46 benchmark optima and 8e-10 on the Mars window's 19)."""
    row = solve_case(radius(**case))
    assert row["status"] == "optimal" and row["valid"], row["validity"]
    rel_exp = row["expected_error"] / max(row["r_end"], 1.0)
    assert row["model_diff"] <= 1e-5 * rel_exp


def test_model_diff_sees_the_fixed_steps_on_a_long_near_escape_arc():
    """alpha = 0, a fixed 80-degree thrust over tau = eps phi = 1.1 (near its escape bound): the
    NLP's 6 slow steps are measurably off the method's converged solution (1.46e-4 relative;
    the method's own step rule follows the arc there: analytic.semi.slow_steps). The arc is far
    outside the local-ratio domain (eps_local_max 0.34), so the expected error in that ratio is
    large and the difference stays below MODEL_FRAC of it."""
    row = solve_case(radius(alpha=0.0, eps=0.02, rf=4.1371, angle=80))
    assert row["status"] == "optimal"
    assert 3e-5 < row["model_diff"] < 1e-3
    assert row["eps_local_max"] > 0.05 and "local thrust/gravity ratio" in row["validity"]


def test_validity_says_when_the_analytic_end_is_not_the_methods():
    """An optimum whose analytic end is moved by 2 MODEL_FRAC of the expected error is not valid,
    with the reason; unmoved it is valid."""
    d = radius()
    scn = validate_mapping(d, "md.yaml")
    cache = OptimizerCache()
    opt = cache.for_scenario(scn)
    row = opt.solve(scn)
    assert row["status"] == "optimal" and row["valid"]
    val, _bounds = opt.case_values(scn)
    x = np.array([{"beta0": math.radians(row["angle_deg"]), "len0": row["epsilon"] * row["phi_end"]}[k]
                  for k in opt.shape.free])
    good = dict(row)
    opt.validity(good, x, val, scn)
    assert good["valid"] and good["model_diff"] == pytest.approx(row["model_diff"], rel=1e-6, abs=1e-15)
    bad = dict(row, r_end=row["r_end"] + 2 * options.MODEL_FRAC * row["expected_error"])
    opt.validity(bad, x, val, scn)
    assert not bad["valid"] and "differs from the semi3 method's converged one" in bad["validity"]


@pytest.mark.parametrize("alpha,eps,e0,angle,tau", [(0.0, 0.01, 0.2, 45, 0.2), (0.0, 0.005, 0.0, 0, 0.2),
                                                    (0.7, 0.01, 0.0, 0, 0.3), (4.0, 0.01, 0.4, 45, 0.3)])
def test_semi_expected_error_follows_the_local_ratio(alpha, eps, e0, angle, tau):
    """The semi3 r error over an arc is bounded by c3(alpha) lam^3 (shape.err_semi: twice the
    largest measured by scripts/semi_error_sweep.py), lam the arc's largest local thrust/gravity
    ratio eps r^(2-alpha) (the validity's eps_local_max). Measured: 8-29 times 120 eps^3 (the single
    constant in eps used before) at alpha 0 and 0.7, 1.4 times it at alpha 4 with e0 = 0.4; 0.06-0.35
    of c3 lam^3."""
    from astral import analytic
    from astral.api import compare_problem
    from astral.optimize.shape import err_semi
    init = {"circular": True} if e0 == 0 else {"elements": {"f": 1.0, "e": e0, "omega_deg": 30}}
    d = {"name": "lam", "model": {"alpha": alpha, "epsilon": eps}, "thrust": {"angle_deg": angle},
         "initial": init, "propagate": {"phi_end": tau / eps}}
    pr = validate_mapping(d, "lam.yaml").to_problem()
    err = {r["method"]: r for r in compare_problem(pr, methods=["semi3"], points=200)}["semi3"]["max_rel_err_r"]
    lam = float(np.nanmax(analytic.propagate(pr, points=200, method="semi3").extra["eps_local"]))
    assert lam <= 0.05                                        # inside the local-ratio check
    assert err > 1.2 * options.ERR_SEMI3_R * eps ** 3         # the eps model alone would call it out of bounds
    assert err <= 0.5 * err_semi(3, alpha) * lam ** 3         # within the measured maximum (c3 is twice it)


def test_expected_error_coefficients_by_alpha():
    """err_semi is the measured table at its alphas and the larger neighbour between them."""
    from astral.optimize.shape import err_semi
    assert err_semi(3, 1.4) == options.ERR_SEMI3_R_LAM[3] and err_semi(2, 0.0) == options.ERR_SEMI_R_LAM[0]
    assert err_semi(3, 1.9) == max(options.ERR_SEMI3_R_LAM[3], options.ERR_SEMI3_R_LAM[4])
    assert err_semi(3, 4.0) == options.ERR_SEMI3_R_LAM[-1]


def test_nuclear_electric_radius_optimum_is_valid_within_its_error():
    """big-study's alpha = 0, eps = 0.007, r_f = 2.35 (min time, angle free): inside the local-ratio
    domain (eps_local_max 0.039), miss_numeric 4.1e-3; with the expected error in eps (2.1e-4) the
    row was invalid, in the local ratio it is valid with the miss at about 0.2 of it."""
    row = solve_case(radius(alpha=0.0, eps=0.007, rf=2.35))
    assert row["status"] == "optimal" and row["valid"], row["validity"]
    assert 1e-3 < row["miss_numeric"] < 0.5 * row["expected_error"]
    assert row["eps_local_max"] < 0.05
