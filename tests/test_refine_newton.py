"""The refine's Newton steps on the first-order conditions (astral.optimize.shooting.newton_kkt):
closed-form problems with known optima, the cases it hands to SLSQP, and the Mars window's
refines against SLSQP's on the same exact judge."""
import copy
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from astral import optimize as O
from astral.optimize import options, shooting
from astral.optimize.shooting import kkt_residual, newton_kkt

ROOT = Path(__file__).resolve().parents[1]


def _circle():
    """min z0 + 2 z1 + z2^2 s.t. z0^2 + z1^2 = 5: the minimum (-1, -2, 0), f = -5 (its
    Lagrangian's Hessian 2 lam I on the circle, lam = -1/2: positive on the tangent); the maximum
    (1, 2, 0) is a stationary point with negative curvature along the circle."""
    f = lambda z: z[0] + 2.0 * z[1] + z[2] ** 2
    g = lambda z: np.array([1.0, 2.0, 2.0 * z[2]])
    res = lambda z: np.array([z[0] ** 2 + z[1] ** 2 - 5.0])
    dres = lambda z: np.array([[2.0 * z[0], 2.0 * z[1], 0.0]])
    return f, g, res, dres


# how far from the optimum the stop may be: the Lagrangian's gradient at NEWTON_GTOL over the reduced
# Hessian's least eigenvalue (1 here) along the constraint, the match at MATCH_FLOOR over |grad res|
# (>= 2 here) across it; measured 5e-13 and 1.4e-13
STOP_BOUND = options.NEWTON_GTOL / 1.0 + options.MATCH_FLOOR / 2.0


def test_newton_reaches_a_constrained_minimum():
    """From 1e-2 off the minimum the steps reach it within STOP_BOUND in at most 6 (the Hessian from
    one set of differences, SR1-updated; 4 measured), the first-order conditions hold (and to 1e-9 by
    kkt_residual's own central differences), and the reduced Hessian's least eigenvalue is the
    closed form's: L = f - lam res with lam = -1/2 has the Hessian diag(1, 1, 2), so 1 along the
    circle's tangent (and 2 along z2)."""
    f, g, res, dres = _circle()
    zl, zu = np.full(3, -10.0), np.full(3, 10.0)
    out = newton_kkt(g, res, dres, np.array([-1.01, -1.99, 0.01]), zl, zu)
    assert out is not None
    z, steps, kkt, low = out
    assert np.max(np.abs(z - [-1.0, -2.0, 0.0])) < STOP_BOUND, z
    assert 1 <= steps <= 6, steps
    assert kkt <= options.NEWTON_GTOL and abs(res(z)[0]) <= options.MATCH_FLOOR
    assert kkt_residual(f, res, [], z, zl, zu) < 1e-9
    # the reduced Hessian over (z0, z1) along the circle's tangent and z2: eigenvalues 1 and 2
    assert low == pytest.approx(1.0, rel=1e-4)


def test_newton_hands_a_maximum_to_slsqp():
    """Started near the circle's maximum (1, 2, 0) the steps converge to that stationary point,
    whose reduced Hessian is negative along the circle: no minimum, None (SLSQP's case)."""
    _f, g, res, dres = _circle()
    zl, zu = np.full(3, -10.0), np.full(3, 10.0)
    assert newton_kkt(g, res, dres, np.array([1.01, 1.99, 0.01]), zl, zu) is None


def test_newton_stops_on_a_bound_and_releases_a_wrong_signed_one():
    """With z2 >= 0.5 the minimum of the circle problem has z2 on that bound (f's z2-slope 1 > 0
    there: the bound's multiplier has the right sign): a step that crosses it stops on it and
    keeps z2 there, and the rest converge to (-1, -2, 0.5). With z2 >= -0.5 started on that bound
    the multiplier says leave it (f decreases towards z2 = 0): the bound is released and the steps
    go on to the interior minimum (-1, -2, 0)."""
    _f, g, res, dres = _circle()
    zl, zu = np.array([-10.0, -10.0, 0.5]), np.full(3, 10.0)
    out = newton_kkt(g, res, dres, np.array([-1.01, -1.99, 0.7]), zl, zu)
    assert out is not None
    z, _steps, kkt, _low = out
    assert np.max(np.abs(z - [-1.0, -2.0, 0.5])) < STOP_BOUND and z[2] == 0.5, z
    assert kkt <= options.NEWTON_GTOL
    zl, zu = np.array([-10.0, -10.0, -0.5]), np.full(3, 10.0)
    out = newton_kkt(g, res, dres, np.array([-1.01, -1.99, -0.5]), zl, zu)
    assert out is not None
    z, _steps, kkt, low = out
    assert np.max(np.abs(z - [-1.0, -2.0, 0.0])) < STOP_BOUND, z
    assert kkt <= options.NEWTON_GTOL and low == pytest.approx(1.0, rel=1e-3)


def test_newton_gives_up_without_convergence():
    """A start too far for the steps to converge within `it` steps returns None (the 3-step run
    from 0.5 off, which 12 steps do solve)."""
    _f, g, res, dres = _circle()
    zl, zu = np.full(3, -10.0), np.full(3, 10.0)
    z0 = np.array([-1.5, -1.5, 0.4])
    assert newton_kkt(g, res, dres, z0, zl, zu, it=3) is None
    assert newton_kkt(g, res, dres, z0, zl, zu) is not None


def test_newton_hands_over_where_the_shot_fails():
    """A step onto a point where the shot fails (valid(z) False there: a propagation that escaped,
    whose residuals are a constant and derivatives zeros) hands the problem to SLSQP; the same
    start without that region converges."""
    _f, g, res, dres = _circle()
    zl, zu = np.full(3, -10.0), np.full(3, 10.0)
    z0 = np.array([-1.01, -1.99, 0.01])
    assert newton_kkt(g, res, dres, z0, zl, zu, valid=lambda z: z[1] > -1.995) is None
    assert newton_kkt(g, res, dres, z0, zl, zu, valid=lambda z: z[1] > -2.5) is not None


def _mars(date):
    raw = yaml.safe_load((ROOT / "scenarios" / "sep-mars-2030.yaml").read_text())
    raw.pop("scan")
    d = copy.deepcopy(raw)
    d["departure"]["date"] = date
    return d


@pytest.mark.parametrize("date", ["2030-07-11", "2030-10-19"])
def test_mars_refines_by_newton_end_at_or_below_slsqps(date, monkeypatch):
    """The Mars window's refines (min time, vinf on its upper bound): Newton's steps on the judge's
    exact derivatives end where SLSQP from the same analytic optimum ends, or lower, with fewer
    propagations. SLSQP here: newton_kkt made to hand over. 2030-10-19: SLSQP's own test stopped
    it 1.38e-4 d higher (35 iterations, 270.189196 against 270.189059 d), the coast 0.0014 revs
    off its lower bound 0, where Newton's step stops and the bound's multiplier holds it."""
    row = O.solve_case(_mars(date))
    assert row["refine_message"].startswith("Newton-KKT: converged"), row["refine_message"]
    monkeypatch.setattr(shooting, "newton_kkt", lambda *a, **k: None)
    ref = O.solve_case(_mars(date))
    assert ref["refine_message"].startswith("SLSQP"), ref["refine_message"]
    for r in (row, ref):
        assert r["status"] == "optimal" and r["valid_refined"], r["validity"]
        assert r["miss_numeric_refined"] < 1e-11
    assert row["t_days_refined"] <= ref["t_days_refined"] + 1e-8, (row["t_days_refined"], ref["t_days_refined"])
    assert row["refine_propagations"] < ref["refine_propagations"]
    if date == "2030-07-11":                 # the same optimum (10-19: SLSQP stops short of the coast's bound)
        assert abs(row["t_days_refined"] - ref["t_days_refined"]) < 1e-8
        for k in ("angle_deg", "vinf_angle_deg", "arc0_revs", "arc1_revs", "vinf_kms"):
            assert math.isclose(row[f"{k}_refined"], ref[f"{k}_refined"], rel_tol=1e-6, abs_tol=1e-6), k
