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


def test_a_long_near_escape_arc_is_solved_again_with_finer_slow_steps():
    """alpha = 0, a fixed 80-degree thrust over tau = eps phi = 1.1 (near its escape bound): the
    NLP's 6 slow steps are off the converged solution by 1.46e-4 relative, above MODEL_FRAC of the
    semi3 expected error (1.36e-4 there), so the optimum is solved again by the 12-step NLP, whose
    end is the method's to 7.4e-6 (measured). The 6-step optimum's flight time differs by 3.7e-3 d."""
    d = radius(alpha=0.0, eps=0.02, rf=4.1371, angle=80)
    row = solve_case(d)
    assert row["status"] == "optimal" and row["nlp_slow_steps"] == 2 * options.N_SEMI
    limit = options.MODEL_FRAC * row["expected_error"] / row["r_end"]
    assert row["model_diff"] <= 0.1 * limit
    scn = validate_mapping(d, "md.yaml")
    opt = OptimizerCache().for_scenario(scn)
    val, bounds = opt.case_values(scn)
    x = np.array([{"beta0": math.radians(row["angle_deg"]), "len0": row["epsilon"] * row["phi_end"]}[k]
                  for k in opt.shape.free])                        # the finer optimum on the 6-step NLP
    e = opt.end_values(x, val)
    coarse = dict(row, r_end=1.0 / e["u"], t_end=e["t"])
    opt.validity(coarse, x, val, scn)
    assert opt.steps_short(coarse) and coarse["model_diff"] > limit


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
