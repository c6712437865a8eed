"""The shooting solver of planet-target refines (planar and 3-D): SLSQP on the refine's objective
(the numeric flight time for min_time, the decision variable for min_epsilon / min_vinf) subject
to the numeric planet match, when the variables outnumber the equations; then a least-squares
(trf) polish of the match. One implementation for both frames."""
from __future__ import annotations

import time

import numpy as np

from .options import REFINE_MAXITER


class Memo:
    """shoot(z) memoized on the exact vector (SLSQP, its finite differences and the polish share
    propagations); `count` is the number of propagations run."""

    def __init__(self, shoot):
        self.shoot, self.memo, self.count = shoot, {}, 0

    def __call__(self, z):
        key = tuple(np.asarray(z, float))
        if key not in self.memo:
            self.count += 1
            self.memo[key] = self.shoot(np.asarray(z, float))
        return self.memo[key]


def refine_objective(sh, x0, s, shot, time_of):
    """The refine's SLSQP objective of z = x / s (None: the match alone): the numeric flight time
    (min_time without a fixed time), or the decision variable the objective is (min_epsilon: log
    eps; min_vinf: vinf), scaled by its start x0."""
    if sh.objective == "min_time" and not sh.fixed_time:
        t_ref = max(float(time_of(shot(np.asarray(x0) / s)[1])), 1e-3)
        return lambda zz: time_of(shot(zz)[1]) / t_ref if shot(zz)[0] is not None else 1e3
    iv = {"min_epsilon": "eps", "min_vinf": "vinf"}.get(sh.objective)
    if iv is None:
        return None
    j = sh.free.index(iv)
    return lambda zz: zz[j] * s[j] / (abs(x0[j]) + 1e-2)


def shoot_solve(shot, z0, zl, zu, n_eq, fobj, tmax, time_of, maxiter=REFINE_MAXITER):
    """Shooting from z0 in the box [zl, zu]. shot(z) -> (residuals or None, end or message), a
    Memo whose shot(z0) succeeded; time_of(end) the numeric flight time; n_eq the number of
    residuals; fobj: the objective minimized first (SLSQP, refine_objective) when the variables
    outnumber the equations (None: the match alone); tmax: the time limit (inf: none); maxiter:
    each solver's iteration limit. Returns (z, note, limited); the solvers' errors are in note;
    limited: SLSQP stopped at its iteration limit (the match may be exact, its objective is not
    certified optimal)."""
    from scipy.optimize import least_squares, minimize

    def res(z):
        r, _e = shot(z)
        return r if r is not None else np.full(n_eq, 1e3)

    note, z, limited = "", np.asarray(z0, float), False
    t_ref = max(float(time_of(shot(z)[1])), 1e-3)
    if fobj is not None and len(z) > n_eq:
        cons = [{"type": "eq", "fun": res}]
        if np.isfinite(tmax):
            cons.append({"type": "ineq", "fun": lambda zz: np.array([
                (tmax - time_of(shot(zz)[1])) / t_ref if shot(zz)[0] is not None else -1.0])})
        try:
            sol = minimize(fobj, z, method="SLSQP", bounds=list(zip(zl, zu)), constraints=cons,
                           options={"ftol": 1e-12, "maxiter": maxiter})
            if np.all(np.isfinite(sol.x)) and shot(sol.x)[0] is not None:
                z = sol.x
            note = f"SLSQP: {sol.message} ({sol.nit} iterations)"
            limited = sol.status == 9              # scipy SLSQP: "Iteration limit reached"
        except Exception as exc:  # noqa: BLE001 -- reported in the row
            note = f"SLSQP: {type(exc).__name__}: {exc}"
    try:
        ls = least_squares(res, z, bounds=(zl, zu), method="trf", xtol=1e-15, ftol=1e-15, gtol=1e-15,
                           max_nfev=maxiter)
        z = ls.x
        note = (note + "; " if note else "") + f"least squares: {ls.message}"
    except Exception as exc:  # noqa: BLE001
        note = (note + "; " if note else "") + f"least squares: {type(exc).__name__}: {exc}"
    return z, note, limited


def shoot_refine(row, t_start, sh, shot, x0, s, zl, zu, n_eq, tmax, time_of):
    """A planet-target refine from the analytic optimum x0 (z = x / s, shot(x0 / s) succeeded):
    the refine's objective (refine_objective), shoot_solve in [zl, zu], and the row's refine_ms
    (since t_start, a perf_counter reading) and refine_propagations. Returns (z, residuals or
    None, end or message, note, limited: shoot_solve's)."""
    fobj = refine_objective(sh, x0, s, shot, time_of)
    z, note, limited = shoot_solve(shot, np.asarray(x0) / s, zl, zu, n_eq, fobj, tmax, time_of)
    r, got = shot(z)
    row["refine_ms"] = 1e3 * (time.perf_counter() - t_start)
    row["refine_propagations"] = shot.count
    return z, r, got, note, limited
