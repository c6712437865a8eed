"""The batched Newton-SQP's finite-difference derivatives (astral.optimize.fdiff) against the
exact ones of the same formula (CasADi's derivatives of the NLP's f and g), and the line
search's one-call step lengths against trying them one by one."""
import casadi as ca
import numpy as np
import pytest

from astral.optimize import OptimizerCache, shape_of
from astral.optimize.fdiff import FD_REL, FDFunctions, model_fg, model_scales
from astral.optimize.newton import newton
from astral.optimize.shape import box
from astral.scenario import validate_mapping

# measured on 40 points per shape (fourth-order central differences at FD_REL = 1e-3 of each
# variable's scale): gradient and Jacobian 1.7e-11..2e-10 of their largest entry, Hessian
# 3.3e-6..8.3e-5, forward-difference Jacobian (gj) 2.1e-7..5.4e-7; the bounds hold them with a
# margin of 12-50x. A step 30x too long gives 2.2e-7..2.3e-6 and 6.6e-4..4.8e-3 (checked below).
GRAD_TOL, HESS_TOL, GJ_TOL = 1e-8, 1e-3, 1e-5


def _case(kind, eps=0.02):
    d = {"name": kind, "model": {"alpha": 1.4, "epsilon": eps}, "thrust": {"angle_deg": 0},
         "initial": {"circular": True}, "target": {"radius": 1.5, "max_days": 3000.0},
         "optimize": {"objective": "min_time", "vary": ["angle_deg"], "bounds": {"angle_deg": [-60, 60]}}}
    if kind == "min_epsilon":
        d["optimize"] = {"objective": "min_epsilon", "vary": ["angle_deg", "epsilon"],
                         "bounds": {"epsilon": [0.001, 0.1], "angle_deg": [-60, 60]}}
        d["target"]["max_days"] = 1500.0
    if kind == "orbit":
        d["model"]["alpha"] = 2.0
        d["initial"] = {"elements": {"f": 1.0, "e": 0.01, "omega_deg": 0.0}}
        d["target"] = {"orbit": {"p": 1.2}, "max_days": 3000.0}
    return validate_mapping(d, kind)


def _setup(kind, n=40, seed=3):
    scn = _case(kind)
    cache = OptimizerCache()
    sh = shape_of(scn)
    opt = cache.get(sh)
    val, bounds = opt.case_values(scn)
    lo, hi = box(sh, bounds)
    rng = np.random.default_rng(seed)
    X = lo + (hi - lo) * rng.uniform(0.05, 0.6, (n, len(lo)))
    opt.set_refs(val, X[0])
    P = np.tile(opt.param_vector(val), (n, 1))
    return sh, opt, X, P, np.tile(lo, (n, 1)), np.tile(hi, (n, 1))


def _exact(opt, X, P, L):
    x, p, lam = ca.SX.sym("x", X.shape[1]), ca.SX.sym("p", P.shape[1]), ca.SX.sym("l", L.shape[1])
    f, g = opt.f_fun(x, p), opt.g_fun(x, p)
    F = ca.Function("e", [x, p, lam], [ca.gradient(f, x), ca.jacobian(g, x), ca.hessian(f + ca.dot(lam, g), x)[0]])
    out = [F(X[i], P[i], L[i]) for i in range(len(X))]
    return [np.array([np.array(o[k]) for o in out]) for k in range(3)]


def _errors(kind, rel=FD_REL):
    """Largest relative errors (gradient, Jacobian, Hessian, gj's Jacobian) on 40 points."""
    sh, opt, X, P, _lo, _hi = _setup(kind)
    F = FDFunctions(model_fg(sh), model_scales(sh), X.shape[1], len(opt.lbg), rel=rel)
    L = np.random.default_rng(1).uniform(-1, 1, (len(X), len(opt.lbg)))
    f, g, gf, J, H = F.kkt(X, P, L)
    ok = np.isfinite(f) & np.all(np.isfinite(gf), 1)
    assert ok.sum() >= 30                       # the points are inside the analytic domain
    eg, eJ, eH = _exact(opt, X[ok], P[ok], L[ok])
    eg = eg.reshape(gf[ok].shape)
    rel = lambda a, b: float(np.max(np.abs(a - b)) / np.max(np.abs(b)))
    _g, Jg = F.gj(X[ok], P[ok])
    fe, _ge = model_fg(sh)(X[ok], P[ok])       # the numpy f is the NLP's f (same formula)
    assert np.allclose(fe, [float(opt.f_fun(X[i], P[i])) for i in np.nonzero(ok)[0]], rtol=1e-13, atol=0)
    # the Hessian (second differences, mixed ones over x +- (h_i e_i + h_j e_j)) per point
    return (rel(gf[ok], eg), rel(J[ok], eJ.reshape(J[ok].shape)),
            max(rel(H[ok][i], eH[i]) for i in range(ok.sum())), rel(Jg, eJ.reshape(Jg.shape)))


@pytest.mark.parametrize("kind", ["min_time", "min_epsilon", "orbit"])
def test_fd_derivatives_match_the_exact_ones(kind):
    eg, eJ, eH, eJg = _errors(kind)
    assert eg < GRAD_TOL and eJ < GRAD_TOL and eH < HESS_TOL and eJg < GJ_TOL


def test_fd_errors_grow_with_the_step():
    """The bounds are not vacuous: a 30x longer step breaks them (truncation ~ h^4, h^2)."""
    eg, eJ, eH, _ = _errors("min_time", rel=30 * FD_REL)
    assert eg > GRAD_TOL and eJ > GRAD_TOL and eH > HESS_TOL


def test_one_call_line_search_equals_one_step_length_per_call():
    sh, opt, X, P, lo, hi = _setup("min_time", n=24)
    res = []
    for spec in (0, 64, 10 ** 6):
        F = FDFunctions(model_fg(sh), model_scales(sh), X.shape[1], len(opt.lbg))
        F.spec_points = spec
        res.append(newton(F, X.copy(), P, lo, hi, opt.lbg, opt.ubg))
    assert res[0][2].sum() >= 12                # most random starts converge
    for r in res[1:]:
        for a, b in zip(res[0], r):
            assert np.array_equal(a, b)
