"""Infeasibility is a claim (issue 12): what the IPOPT path does before it states one.

* `rescue`: a solve whose best start did not converge is tried again from the closest grid
  point of each setting of the other free variables (each thrust angle of the grid, ...), in
  order of their violation, up to RESCUE_STARTS starts: the grid's first start is the lowest
  objective within 0.05 of the least violation, which on a nearly flat violation (a target the
  grid passes within 1e-3) may be far from the feasible set; IPOPT from there can end
  Infeasible_Problem_Detected while the target is reachable (the audit's false infeasibles,
  docs/audit-infeasible.md). The starts are projected onto the constraints together first
  (project_starts); a start whose projection stalls inside the box gets no IPOPT solve.
* `domain_limited`: a case still out of reach whose arc ends on the arc-length bound that keeps
  the analytic expansion in its domain (the escape bound of the slow angle, not a user bound)
  within max_days, short of the target and still moving toward it, is not shown to be
  infeasible -- the target may be reached past that bound, where the analytic model cannot
  say -- and becomes an `outside_domain` row saying so.
* `dense_lengths`: before a claim made because the grid's closest point misses by more than
  CLAIM_VMIN, the grid is evaluated again with DENSE_PER_REV arc lengths per revolution of the
  last arc (an eccentric start reaches a radius only at its perihelion passages, which 31
  lengths over tens of revolutions step over: the audit's r25); if it comes within CLAIM_VMIN,
  the rescue starts come from it.
* `certify_unreachable`: a radius (or orbit-p) target with one thrust arc and its angle free
  whose grid misses by more than CERT_VMIN is judged numerically first
  (optimize.reach.by_angle: CERT_ANGLES thrust angles over the bounds, heyoka, the stop at the
  target radius (p: the first crossing on a dense phi grid), the arc up to reach.EXT times the
  domain's bound): if no angle arrives within
  max_days even on the extended arc, the row is `infeasible` on that evidence -- the exact
  equations' verdict, stronger than a local NLP's -- with no IPOPT solve (measured on big-study's
  104 out-of-reach cases: ~12 ms per case against 213-3760 ms for IPOPT's
  Infeasible_Problem_Detected; docs/audit-infeasible.md). CERT_VMIN: the radius benchmark's
  1000 cases have grid misses of 0-0.0094 where optimal and 0.0024-0.089 where infeasible, so
  about one feasible case in ten pays the judge's ~12-40 ms before its IPOPT solve. A grid
  within CERT_VMIN is judged the same way once IPOPT's start has not converged, before the
  rescue starts. Any arrival sends the case on to IPOPT and the claims above, as before.
Both are used by the batch too (its unconverged and out-of-reach cases take the IPOPT path),
so the two paths state the same claims.
"""
from __future__ import annotations

import time
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from .fdiff import FDFunctions, model_fg, model_scales
from .newton import RESTORE_START_IT, project
from .reach import EXT, by_angle
from .report import target_label
from .shape import box, on_bound

RESCUE_STARTS = 8      # extra starts of a solve whose best start did not converge
CLAIM_VMIN = 0.05      # the grid's closest point misses by more than this: no rescue needed to claim
BOUND_FRAC = 0.97      # the closest approach is "on the domain bound" beyond this fraction of it
DENSE_PER_REV = 8      # arc lengths per revolution of the dense grid before a claim (dense_lengths)
DENSE_MAX = 1200       # at most this many lengths (about 150 revolutions)
N_LEN = 31             # the grid's own number of lengths (Optimizer.grid)
FIXED_T_REL = 1e-2     # a fixed-time planet solve whose end time is this far off (relative) missed the time
CERT_ANGLES = 41       # thrust angles of the numeric certificate (the audit judges it with 121)
CERT_VMIN = 2e-3       # ... tried before any NLP solve when the grid misses by more (module doc)
CERT_TOL = 1e-10       # its integration tolerance (the audit judge's)


def dense_lengths(sh, val, bounds):
    """Number of last-arc lengths for DENSE_PER_REV per revolution over its bounds (radius and
    orbit targets, eps fixed), or 0 when the grid's own N_LEN already resolve the revolutions."""
    if sh.target not in ("radius", "orbit") or "eps" in sh.free:
        return 0
    i = len(sh.arcs) - 1
    lo, hi = bounds[f"len{i}"]
    revs = (hi - lo) / (val["eps"] if sh.arcs[i] == "thrust" else 1.0) / (2 * np.pi)
    n = int(min(DENSE_MAX, np.ceil(DENSE_PER_REV * revs)))
    return n if n > N_LEN else 0


def dense_for(sh, val, bounds, viol):
    """The number of dense lengths a case's claims evaluate (dense_lengths) where its grid's
    closest point misses by more than CLAIM_VMIN, else 0: certify_unreachable's verdict and
    Optimizer._solve's claim after IPOPT's first start use them, and the batch evaluates them
    for the cases it leaves (BatchSearch.dense_grids)."""
    return dense_lengths(sh, val, bounds) if np.min(viol) > CLAIM_VMIN else 0


def certifiable(sh):
    """Whether certify_unreachable applies to the Shape: a radius target or an orbit target of p
    alone, within max_days, one thrust arc, the angle and the arc's length the free variables,
    min_time or feasible."""
    return (sh.target == "radius" or (sh.target == "orbit" and tuple(sh.orbit_keys) == ("p",))) \
        and bool(sh.tmax) and tuple(sh.arcs) == ("thrust",) \
        and tuple(sh.free) == ("beta0", "len0") and sh.objective in ("min_time", "feasible")


class Judged(NamedTuple):
    """certify_unreachable's verdict. unreachable: no arrival within max_days, even on the
    extended arc (X, viol: the grid the row describes; note: its message's end). Otherwise
    in_box: the decision vector (beta0, len0) of the judge's earliest arrival inside the box
    (None: it arrives only on the extended arc); best: that arrival's time [days] (else the
    earliest arrival's, on the extended arc)."""
    unreachable: bool
    X: np.ndarray = None
    viol: np.ndarray = None
    note: str = ""
    in_box: tuple = None
    best: float = np.inf


def certify_unreachable(opt, val, bounds, X, viol, scn, near=False, dense=None):
    """The numeric judge of a radius or orbit-p target out of the grid's reach (module doc) ->
    None (not judged) or Judged. Before any NLP solve (near False) only a grid missing by more
    than CERT_VMIN is judged (the dense lengths, where it misses by more than CLAIM_VMIN, then
    describe an unreachable verdict's row); near: after IPOPT's start did not converge, whatever
    the grid's miss. dense: n -> the grid with n lengths (X, objective, violation), by default
    opt.grid(val, bounds, n_len=n) (the IPOPT path's: once per case, BatchSearch's dense_grids)."""
    sh = opt.shape
    if not certifiable(sh) or not np.isfinite(viol).any() or (not near and np.min(viol) <= CERT_VMIN):
        return None
    settings = replace(opt.settings, rtol=CERT_TOL, atol=CERT_TOL)
    reach, reach_ext, best, _where, evals, in_box = by_angle(opt, val, bounds, scn, settings, CERT_ANGLES,
                                                             ext=EXT)
    what = (f"numeric judge (heyoka, {CERT_ANGLES} thrust angles over the bounds, the arc up to {EXT:g} x the "
            f"domain's bound, {evals} propagations)")
    if reach:
        return Judged(False, note=what, in_box=in_box[:2], best=in_box[2])
    if reach_ext:
        return Judged(False, note=what, best=best)
    n_dense = 0 if near else dense_for(sh, val, bounds, viol)
    if n_dense:
        Xd, _od, vd = dense(n_dense) if dense is not None else opt.grid(val, bounds, n_len=n_dense)
        if np.isfinite(vd).any():
            X, viol = Xd, vd
    how = (f"the earliest arrival, at {best:.6g} d, is after max_days" if np.isfinite(best)
           else "no angle arrives at all")
    return Judged(True, X, viol, f"; {what}: {how}")


def judge_start(opt, val, bounds, judged, best, starts, t_nlp):
    """IPOPT from the judge's arrival inside the box (Judged.in_box), for a solve whose starts did
    not converge -> (best record, starts, NLP seconds); the record is (not converged, violation,
    objective, x, stats) as in rescue."""
    lbx, ubx = box(opt.shape, bounds)
    x0 = np.clip(np.asarray(judged.in_box, float), lbx, ubx)
    xs, ok, v, fo, st, ms = opt._nlp(x0, val, lbx, ubx)
    rec = (not ok, 0.0 if ok else v, fo, xs, st)
    return (rec if rec[:3] < best[:3] else best), list(starts) + [x0], t_nlp + ms / 1e3


def judge_message(opt, val, judged, n_starts):
    """The outside_domain row's message of a target the judge reaches inside the box where the
    analytic optimizer found no feasible point."""
    b, ln = judged.in_box
    return (f"{target_label(opt.shape, val)} not reached by the analytic model from {n_starts} start(s) (the judge's "
            f"arrival among them), but reached numerically inside the box: {judged.note} arrives at {judged.best:.6g} d with the thrust "
            f"angle {np.degrees(b):.6g} deg (slow length {ln:.6g}): the case is outside the analytic method's "
            "accuracy (check with the numeric propagator)")


def rescue_starts(sh, X, viol, tried):
    """Rescue starts: per setting of the free variables other than the last arc's length (the
    grid's rows), the point of least violation; ordered by violation; not already tried."""
    last = sh.free.index(f"len{len(sh.arcs) - 1}")
    others = [i for i in range(X.shape[1]) if i != last]
    fin = np.isfinite(viol)
    if not fin.any():
        return []
    key = np.round(X[:, others], 12) if others else np.zeros((len(X), 1))
    _u, grp = np.unique(key, axis=0, return_inverse=True)
    grp = grp.ravel()
    best = {}
    for j in np.nonzero(fin)[0]:
        g = grp[j]
        if g not in best or viol[j] < viol[best[g]]:
            best[g] = j
    order = sorted(best.values(), key=lambda j: viol[j])
    out = []
    for j in order:
        if len(out) >= RESCUE_STARTS:
            break
        if all(np.max(np.abs(X[j] - s)) > 1e-9 for s in list(tried) + out):
            out.append(X[j])
    return out


def project_starts(opt, val, lbx, ubx, extra):
    """The rescue starts brought onto the constraints together (newton.project: minimum-norm
    Newton steps, finite-difference derivatives of the numpy model, one call for all starts) ->
    (projected points, feasible mask, interior-stall mask). An interior stall -- no clipped step
    reduces the violation and no variable is on a bound -- is a local minimum of the violation
    in the box (the clipping did not stop the step), the evidence IPOPT's restoration phase gives
    for Infeasible_Problem_Detected; a stall on a bound is not (the clipping may hide a way on)."""
    sh = opt.shape
    n = len(extra)
    F = FDFunctions(model_fg(sh), model_scales(sh), len(sh.free), len(opt.lbg))
    P = np.tile(opt.param_vector(val), (n, 1))
    lo, hi = np.tile(lbx, (n, 1)), np.tile(ubx, (n, 1))
    xp, feas, _its, stalled = project(F, np.array(extra, float), P, lo, hi, opt.lbg, opt.ubg, RESTORE_START_IT)
    at_lo, at_hi = on_bound(xp, lo, hi)
    return xp, feas, stalled & ~feas & ~np.any(at_lo | at_hi, axis=1)


def rescue(opt, val, bounds, X, viol, best, starts, t_nlp):
    """More starts for a solve whose best record did not converge (module doc) -> (best record,
    starts, NLP seconds, what the extra starts gave); the record is (not converged, violation,
    objective, x, stats). The starts are first projected onto the constraints together
    (project_starts): IPOPT runs from the projected point of a start that became feasible, from
    the start itself where the projection neither got there nor stalled inside the box, and not
    at all from a start whose projection stalled inside the box (a local minimum of the violation:
    that start gives no feasible point, as IPOPT's Infeasible_Problem_Detected from it would say;
    measured on the radius benchmark's infeasible cases: 8 of 8 starts stalled at violations
    within 1.05-2.3x of IPOPT's own, in 0.3 s against 2.5-4.2 s for the 8 IPOPT solves)."""
    sh = opt.shape
    lbx, ubx = box(sh, bounds)
    extra = rescue_starts(sh, X, viol, starts)
    info = {"extra": len(extra), "ipopt": 0, "stalled": 0}
    if not extra:
        return best, list(starts), t_nlp, info
    t0 = time.perf_counter()
    xp, feas, stall = project_starts(opt, val, lbx, ubx, extra)
    t_nlp += time.perf_counter() - t0
    for j, x0 in enumerate(extra):
        if stall[j]:
            info["stalled"] += 1
            continue
        xs, ok, v, fo, st, ms = opt._nlp(xp[j] if feas[j] else x0, val, lbx, ubx)
        info["ipopt"] += 1
        t_nlp += ms / 1e3
        rec = (not ok, 0.0 if ok else v, fo, xs, st)
        if rec[:3] < best[:3]:
            best = rec
    return best, list(starts) + extra, t_nlp, info


def rescue_note(info):
    """The infeasible row's account of its rescue starts ('' without any)."""
    if not info or not info["extra"]:
        return ""
    return (f"; {info['extra']} more start(s): IPOPT from {info['ipopt']}, {info['stalled']} projected onto "
            "the constraints stalled inside the box (a local minimum of the violation)")


def domain_limited(opt, val, bounds, X):
    """Whether a case out of reach is stopped by the analytic domain rather than shown infeasible:
    the last thrust arc's length bound is the domain's (the analytic escape of the slow angle, not
    optimize.bounds), and at some grid point on that bound the trajectory arrived within max_days
    with its slow variable f (= k, the inverse semi-latus rectum) still short of the target's
    (1/r_f for a radius, 1/p for an orbit p) and moving toward it from the start's f0. A target the
    arc moves away from, or that max_days cuts off inside the domain, stays infeasible."""
    sh = opt.shape
    i = len(sh.arcs) - 1
    if sh.arcs[i] != "thrust" or sh.target not in ("radius", "orbit") or \
            (sh.target == "orbit" and "p" not in sh.orbit_keys):
        return False
    key = f"len{i}"
    hi = bounds[key][1]
    if not hi >= BOUND_FRAC * opt.phit_max:       # the arc's upper bound is the user's
        return False
    f_t = 1.0 / (val["rf"] if sh.target == "radius" else val["p_t"])
    d0 = val["f0"] - f_t
    tmax = val["tmax"] if sh.tmax else np.inf
    on = X[X[:, sh.free.index(key)] >= (1.0 - 1e-9) * hi]
    for x in on:
        e = opt.end_values(x, val)
        d, t = e["k"] - f_t, e["t"]
        if np.isfinite(d) and np.isfinite(t) and t <= tmax and d * d0 > 0.0 and abs(d) < abs(d0):
            return True
    return False


def body_domain_limited(opt, bounds, xs, val):
    """Planet targets: a case out of reach whose final point has a thrust arc on the length
    bound the analytic domain sets (>= BOUND_FRAC of it, not optimize.bounds' revs). Not at a
    fixed time of flight the final point misses by more than FIXED_T_REL: the domain bound is not
    what stops it there ("a longer arc may reach it" was said of a 14-day Earth-Mars flyby whose
    best solve ended 269 days long)."""
    sh = opt.shape
    if sh.fixed_time and not abs(opt.end_values(xs, val)["t"] - val["t_t"]) <= FIXED_T_REL * val["t_t"]:
        return False
    for j, key in enumerate(sh.free):
        if key.startswith("len") and sh.arcs[int(key[3:])] == "thrust":
            hi = bounds[key][1]
            if hi >= BOUND_FRAC * opt.phit_max and xs[j] >= BOUND_FRAC * hi:
                return True
    return False


def domain_message(opt, val):
    """The outside_domain row's message of a domain-limited case."""
    sh = opt.shape
    what = target_label(sh, val)
    how = ("the best solve ends with a thrust arc on" if sh.target == "body" else
           "the arc ends within max_days, short of the target and still approaching it, on")
    return (f"{what} not reached inside the analytic domain: {how} the slow-angle bound eps*phi <= "
            f"{opt.phit_max:.4g} that keeps the expansion valid (analytic escape); a longer arc may reach "
            "it, which the analytic method cannot judge (check with the numeric propagator)")
