"""Batched analytic search: the cases of one Shape solved together as arrays.

For each case of a chunk: its values and bounds (`Optimizer.case_values`), then for all cases
at once the initial-guess grid (`Optimizer.evaluate` on a (case, point) array), the start (the
rule of the IPOPT path: lowest objective among the points within 0.05 of the least violation),
the objective scales (`refs_of`), a vectorized Newton-SQP (`newton.newton`) to a certified local
optimum (constraints met to 1e-12, Newton step below 1e-11, multiplier signs right, KKT inertia
of a minimum; a case whose start's projection stalls starts once more from its grid point of
least violation), the analytic end states, the numeric re-check of every optimum
(`report.numeric_end_states`) and the row columns (`report.describe_columns`, `miss_of`).

A case the batch does not cover or does not certify (no convergence, a wrong inertia, the
grid undefined, out of reach, refine, several starts) is solved by the IPOPT path (`Optimizer.solve`) alone;
its status and reason are then exactly that path's. It is handed the batch's grids (the grid, its
apsis arrivals and, where its claims will want them, the dense lengths of claims.dense_lengths, all
cases' at once), which are that path's own to the bit, so its row is that of a lone solve
(measured on the 10^4 radius scan's first 2000 cases: 0 differences, 21.5 -> 13.0 s). No case's numbers depend on the others
in the batch (no warm start; the derivatives -- optimize.fdiff's finite differences of the
numpy model, or with jit the compiled CasADi functions -- are computed per case from its own
inputs).
"""
from __future__ import annotations

import time

import numpy as np

from ..constants import time_unit_days
from .model import _param_keys, refs_of
from . import arrivals, claims
from .batch_validity import domain_columns
from .fdiff import FDFunctions, model_fg, model_scales
from .newton import KKTFunctions, max_violation, newton
from .grid import grid_plan, length_axis
from .options import FEAS_TOL
from .report import describe_columns, miss_of, numeric_end_states, on_bounds
from .shape import box, seam_start

# What the batch covers, measured against IPOPT on random cases (tests/test_batch.py):
#  * radius targets: min_time, feasible, min_epsilon (within max_days; the batch certifies 184 of
#    test_batch's 200 optima, 173 before the least-violation start and 144 before newton's blocking
#    inequalities; the rest take the IPOPT path); max_radius (target none, within max_days);
#  * orbit targets of the semi-latus rectum p alone (one equality): min_time, feasible.
# Not covered (the IPOPT path): orbit targets with two equalities -- (p, omega) with one free
# angle is a square system whose isolated roots the batch and IPOPT pick differently from the
# same start (7 of 30 differ, either one lower), (p, e) or (p, omega) with a free initial element
# (1-2 of 25 differ, 4 where the batch found a feasible optimum IPOPT called infeasible) --, min_dv,
# point and planet targets, sqpmethod, multistart and refine.
COVERED_TARGETS = ("radius", "none", "orbit")
COVERED_OBJECTIVES = ("min_time", "max_radius", "feasible", "min_epsilon")
COVERED_ORBITS = (("p",),)
END_KEYS = ("u", "du", "k", "t", "phi", "dv", "h", "kk", "psi", "lon")   # Optimizer.end_fun (psi: 3-D flybys, else 0)


def covers(sh):
    """Whether the batch solves this Shape (else every case goes to the IPOPT path)."""
    return sh.target in COVERED_TARGETS and sh.solver == "ipopt" and sh.objective in COVERED_OBJECTIVES \
        and (sh.target != "orbit" or sh.orbit_keys in COVERED_ORBITS) \
        and (sh.target != "none" or sh.objective == "max_radius") \
        and (sh.target != "orbit" or sh.objective in ("min_time", "feasible")) \
        and not (sh.objective in ("max_radius", "min_epsilon") and not sh.tmax)


def takes(scn):
    """Whether the batch alone solves this case of a Shape it covers: not with optimize.multistart
    > 1 or optimize.refine (those take the IPOPT path)."""
    op = scn.model.optimize
    return not (op and (op.multistart > 1 or op.refine))


def baseline(scn):
    """Whether the batch solves this case at all: also with optimize.multistart > 1, as the single
    start's answer that the IPOPT path's multistart must beat (CaseSolver keeps the better row)."""
    op = scn.model.optimize
    return not (op and op.refine)


def other_columns(sh, lo, hi, plan):
    """The grid columns of the free variables other than the last arc's length, per case (rows
    of lo, hi) Optimizer.grid's axes -- np.linspace(lo, hi, points)[::stride] of `plan`'s (points,
    stride) per free variable (grid.grid_plan; the batch's shapes have no one-point axes) --
    meshed -> (columns (None at the last arc's length; the others (n, no, 1)), no, the last
    arc's length's index)."""
    last = sh.free.index(f"len{len(sh.arcs) - 1}")
    others = [i for i in range(len(sh.free)) if i != last]
    axes = [np.linspace(lo[:, i], hi[:, i], plan[i][0], axis=1)[:, ::plan[i][1]] for i in others]
    sizes = [a.shape[1] for a in axes]
    mesh = np.meshgrid(*[np.arange(m) for m in sizes], indexing="ij") if others else []
    cols = [None] * len(sh.free)
    for i, a, m in zip(others, axes, mesh):
        cols[i] = a[:, m.ravel()][:, :, None]
    return cols, int(np.prod(sizes)) if others else 1, last


class BatchSearch:
    """The batched solver of one Shape (built once, owned by the OptimizerCache with its Optimizer)."""

    def __init__(self, opt, jit=False):
        self.opt = opt
        self.shape = sh = opt.shape
        # derivatives: finite differences of the numpy model (fdiff: the same formula, ~1e-11 of
        # the exact ones, a fraction of the CasADi virtual machine's cost), or with jit the CasADi
        # functions compiled to C (minutes of compilation per shape)
        feas = sh.objective == "feasible"
        self.F = KKTFunctions(opt._x, opt._p, opt._f, opt._g, feasible=feas, jit=True) if jit else \
            FDFunctions(model_fg(sh), model_scales(sh), len(sh.free), len(opt.lbg), feasible=feas)
        self._ends = {}

    def ends(self, X, P):
        """Analytic end states dict (u, du, k, t, phi, dv, h, kk) of (n, nx) decision vectors."""
        n = len(X)
        m = self._ends.get(n)
        if m is None:
            m = self._ends[n] = self.opt.end_fun.map(n, "serial")
        E = np.array(m(X.T, P.T)).reshape(len(END_KEYS), n)
        return dict(zip(END_KEYS, E))

    def grid(self, P, lo, hi, extra=None):
        """All cases' grids at once: (X (n, N, nx), objective (n, N), violation (n, N)); extra:
        a list that gets the radius targets' apsis arrivals (arrivals.join). A case's points are
        Optimizer.grid's to the bit (its axes np.linspace(lo, hi, k) per case, the last arc's
        length lo + (hi - lo) linspace(0.02, 1, 31)), so its grid can serve the IPOPT path
        (solve's grids)."""
        sh = self.shape
        plan = grid_plan(sh)
        n = len(P)
        cols, no, last = other_columns(sh, lo, hi, plan)
        shape = (n, no, plan[last][0])
        cols[last] = length_axis(lo[:, last, None, None], hi[:, last, None, None], plan[last][0])
        one = arrivals.covers(sh)
        res = self.opt.evaluate(cols, None, shape, pv=P.T[:, :, None, None], signed=one, ends=one, along=True)
        if one:                                   # the first arrivals join the grid
            # cases: the points' cases (arrivals.apsis_columns' search on selected grid lines)
            ev = lambda c, shp, cases=None, **kw: self.opt.evaluate(
                c, None, shp, pv=P.T[:, :, None, None] if cases is None else P.T[:, cases, None], **kw)
            return arrivals.join(ev,
                                 cols, res, last, (n,), apsis=sh.target == "radius", extra=extra)
        X = np.stack([np.broadcast_to(c, shape).reshape(n, -1) for c in cols], axis=2)
        return X, res[0].reshape(n, -1), res[1].reshape(n, -1)

    def dense_grids(self, vals, P, lo, hi, ns):
        """The dense-length grids (claims.dense_lengths) of some cases at once: ns maps a case's
        row k (of P, lo, hi; vals[k] its values) to its number of lengths -> {k: (X, objective,
        violation, n)}, each Optimizer.grid(val, bounds, n_len=n)'s to the bit. The cases of one
        axis plan share one call along their lengths, each row padded after its own last length
        with that length (the slow flow is integrated forward point to point: what follows a
        point never changes it); its first arrivals are then joined case by case."""
        sh = self.shape
        il = sh.free.index(f"len{len(sh.arcs) - 1}")
        groups = {}                                  # by the axes' plan (the last length's aside)
        for k, n in ns.items():
            groups.setdefault(tuple(a for i, a in enumerate(grid_plan(sh, n)) if i != il), []).append(k)
        out = {}
        for key, ks in groups.items():
            ks = np.array(ks)
            m = max(ns[k] for k in ks)
            plan = list(key)
            plan.insert(il, (m, 1))
            cols, no, _il = other_columns(sh, lo[ks], hi[ks], plan)
            L = np.empty((len(ks), m))
            for b, k in enumerate(ks):
                n = ns[k]
                L[b, :n] = length_axis(lo[k, il], hi[k, il], n)
                L[b, n:] = L[b, n - 1]
            cols[il] = L[:, None, :]
            res = self.opt.evaluate(cols, None, (len(ks), no, m), pv=P[ks].T[:, :, None, None], signed=True,
                                    ends=True, along=True)
            for b, k in enumerate(ks):
                n, val = ns[k], vals[k]
                cb = [c[b][:, :n] for c in cols]
                rb = tuple(r[b][:, :n] for r in res[:3]) + (tuple(e[b][:, :n] for e in res[3]),)
                X, o, v = arrivals.join(lambda c, shp, cases=None, val=val, **kw: self.opt.evaluate(c, val, shp, **kw),
                                        cb, rb, il, (), apsis=sh.target == "radius", extra=None)
                out[int(k)] = (X, o, v, n)
        return out

    def _newton_from(self, idx, X1, P, lo, hi):
        """The Newton-SQP from X1 for the cases idx (rows of P, lo, hi), on X1's own objective
        scales (refs_of, as for the first start) -> (X, converged mask, iterations, the cases'
        parameters with those scales)."""
        P1 = P[idx].copy()
        pkeys = _param_keys(self.shape)
        for k, v in refs_of(self.ends(X1, P1)).items():
            P1[:, pkeys.index(k)] = v
        Xm, _lam, okm, itsm, _stalled = newton(self.F, X1, P1, lo[idx], hi[idx], self.opt.lbg, self.opt.ubg)
        return Xm, okm, itsm, P1

    def _least_violation_start(self, Xs, ok, its, stalled, X, viol, X0, P, lo, hi):
        """A case whose start's projection stalled (a local minimum of the violation: the start
        rule's lowest objective near the least violation can lie where the target is out of
        reach -- min_epsilon's weakest eps) is started once more from its grid point of least
        violation, kept where the Newton certifies it (in place: Xs, ok, its). Measured on
        test_batch's 200 random min_epsilon cases: 26 of 27 cases left to IPOPT had stalled."""
        idx = np.nonzero(stalled & ~ok)[0]
        if not len(idx):
            return
        X1 = X[idx, np.argmin(viol[idx], axis=1)]
        far = np.max(np.abs(X1 - X0[idx]), axis=1) > 1e-9
        idx, X1 = idx[far], X1[far]
        if not len(idx):
            return
        Xm, okm, itsm, P1 = self._newton_from(idx, X1, P, lo, hi)
        _f, g = self.F.fg(Xm, P1)
        good = okm & (max_violation(g, self.opt.lbg, self.opt.ubg) < FEAS_TOL)
        Xs[idx[good]] = Xm[good]
        its[idx] += itsm
        ok[idx[good]] = True
        P[idx[good]] = P1[good]

    def _later_arrivals(self, Xs, ok, its, X, obj, viol, X0, P, lo, hi):
        """Certified optima later than an arrival on the grid (arrivals.better_start; obj is the
        grid's time, t_ref 1): one more Newton start from it, kept where it converges earlier --
        as the IPOPT path's extra start (in place: Xs, its)."""
        sh = self.shape
        if sh.objective != "min_time" or not arrivals.covers(sh) or not ok.any():
            return
        t_opt = np.where(ok, self.ends(Xs, P)["t"], np.nan)
        more = [(i, x0) for i in np.nonzero(ok)[0]
                if (x0 := arrivals.better_start(sh, X[i], obj[i], viol[i], t_opt[i], (X0[i],))) is not None]
        if more:
            # a promising start whose Newton does not certify (an arrival near a tangency of the
            # target, where IPOPT converges: the free audit's r151, 769.06 -> 698.80 d) takes the
            # IPOPT path, which tries the same start
            failed = self._more_starts(Xs, its, np.array([i for i, _x in more]), np.array([x for _i, x in more]),
                                       P, lo, hi)
            ok[failed] = False

    def _more_starts(self, Xs, its, idx, X1, P, lo, hi):
        """Newton from X1 for the cases idx, kept where it converges to a lower objective (in place).
        Its objective scales are X1's own (refs_of, as for the first start; with the first start's,
        a 10 % different t_ref, the free audit's r151 did not certify the earlier arrival it
        reached: measured), the objectives compared at the first start's."""
        f0 = self.F.fg(Xs[idx], P[idx])[0]
        Xm, okm, itsm, _P1 = self._newton_from(idx, X1, P, lo, hi)
        f, g = self.F.fg(Xm, P[idx])
        vf = max_violation(g, self.opt.lbg, self.opt.ubg)
        failed = []
        for j, i in enumerate(idx):
            if okm[j] and vf[j] < FEAS_TOL:
                if f[j] < f0[j]:
                    Xs[i] = Xm[j]
                    its[i] += itsm[j]
            else:
                failed.append(i)
        return failed

    def _across_seams(self, Xs, ok, its, P, lo, hi):
        """Certified optima with an angle on the seam of its whole-turn box (shape.seam_start): one
        more Newton start across it, kept where lower -- as the IPOPT path's (in place)."""
        more = [(i, x0) for i in np.nonzero(ok)[0] if (x0 := seam_start(self.shape, Xs[i], lo[i], hi[i])) is not None]
        if more:                      # a seam start the Newton does not certify: the IPOPT path's
            failed = self._more_starts(Xs, its, np.array([i for i, _x in more]), np.array([x for _i, x in more]),
                                       P, lo, hi)
            ok[failed] = False

    def solve(self, scns, names, settings, grids=None):
        """Rows of cases of this Shape (None where the IPOPT path must solve the case). grids: a
        dict that gets, for each case left to the IPOPT path, its grid (X, objective, violation,
        apsis extra): Optimizer.grid's own points and values (BatchSearch.grid), which that
        path's solve then takes instead of evaluating them again."""
        t0 = time.perf_counter()
        opt, sh = self.opt, self.shape
        n = len(scns)
        rows = [None] * n
        vals, lo, hi, bnds = [], [], [], []
        for scn in scns:
            val, bounds = opt.case_values(scn)
            vals.append(val)
            bnds.append(bounds)
            lo_i, hi_i = box(sh, bounds)
            lo.append(lo_i)
            hi.append(hi_i)
        use = [i for i, s in enumerate(scns) if baseline(s)]
        if not use:
            return rows
        pkeys = _param_keys(sh)
        P = np.array([[float(vals[i][k]) for k in pkeys] for i in use])
        lo, hi = np.array(lo, float)[use], np.array(hi, float)[use]
        extra = []
        X, obj, viol = self.grid(P, lo, hi, extra)
        finite = np.isfinite(viol).any(axis=1)
        vmin = np.min(viol, axis=1)
        cand = viol <= vmin[:, None] + 0.05
        j0 = np.argmin(np.where(cand, obj, np.inf), axis=1)
        X0 = X[np.arange(len(use)), j0]
        P_grid = P.copy()                  # the grid's parameters (before the objective scales)
        refs = refs_of(self.ends(X0, P))
        for k, v in refs.items():
            P[:, pkeys.index(k)] = v
        lbg, ubg = opt.lbg, opt.ubg
        Xs, _lam, ok, its, stalled = newton(self.F, X0, P, lo, hi, lbg, ubg)
        _f, g = self.F.fg(Xs, P)
        vf = max_violation(g, lbg, ubg)
        ok &= finite & (vf < FEAS_TOL)
        self._least_violation_start(Xs, ok, its, stalled & finite, X, viol, X0, P, lo, hi)
        self._later_arrivals(Xs, ok, its, *arrivals.with_extra(X, obj, viol, extra), X0, P, lo, hi)
        self._across_seams(Xs, ok, its, P, lo, hi)
        if grids is not None:
            left = np.nonzero(~ok)[0]
            # the cases whose claims will want the dense lengths (their grid misses by more than
            # CLAIM_VMIN: claims.certify_unreachable's verdict, or Optimizer._solve's claim after
            # IPOPT's first start -- which from such a grid all but always fails), evaluated together
            ns = {int(k): n for k in left if (n := claims.dense_for(sh, vals[use[k]], bnds[use[k]], viol[k]))}
            dense = self.dense_grids([vals[i] for i in use], P_grid, lo, hi, ns) if ns else {}
            for k in left:
                grids[use[k]] = (X[k], obj[k], viol[k], [(Xe[k], oe[k], ve[k]) for Xe, oe, ve in extra
                                                         if np.isfinite(Xe[k]).all(axis=-1).any()], dense.get(int(k)))
        # a case the batch does not certify -- out of reach included -- takes the IPOPT path, whose
        # claims are earned there (more starts, the domain bound: optimize.claims): the batch states
        # no infeasibility of its own, so both paths give every case the same status and reason
        sel = np.nonzero(ok)[0]
        if not len(sel):
            return rows
        Xs, P = Xs[sel], P[sel]
        idx = [use[i] for i in sel]
        E = self.ends(Xs, P)
        q = {k: np.array([float(vals[i][k]) for i in idx]) for k in pkeys}
        for j, key in enumerate(sh.free):
            q[key] = Xs[:, j]
        if "eps" in sh.free:
            q["eps"] = np.exp(q["eps"])
        r0 = np.array([scns[i].model.model.r0_au for i in idx], float)
        day = np.array([time_unit_days(scns[i].model.model.r0_au) for i in idx])
        cols = describe_columns(sh, q, E, day, miss_of(sh, E["u"], E["du"], E["k"], E["phi"], q), r0)
        # numeric re-check of every optimum (one judge call for the batch)
        probs = [opt.problem_at(Xs[j], vals[i], scns[i]) for j, i in enumerate(idx)]
        num = numeric_end_states(probs, settings)
        got = np.array([e is not None for e, _m in num])
        NE = np.array([e if e is not None else (np.nan,) * 5 for e, _m in num]).reshape(len(idx), 5)
        mn = np.where(got, miss_of(sh, NE[:, 0], NE[:, 1], NE[:, 2], NE[:, 4], q), np.inf)
        tdn = NE[:, 3] * day               # constants.days_from_t
        q["gamma0"] = q.get("gamma0", np.zeros(len(idx)))
        dom = domain_columns(opt, q, settings)
        ms = 1e3 * (time.perf_counter() - t0) / len(idx)
        for j, i in enumerate(idx):
            row = {"case": names[i], "objective_name": sh.objective, "method": sh.method}
            row.update({k: float(v[j]) for k, v in cols.items()})
            # iterations: projection + SQP steps; nlp_solve_ms: the batch's time per case
            row.update(iterations=int(its[sel[j]]), solver_status="batch_newton: converged",
                       nlp_solve_ms=ms, starts=1, t_nlp_eval_ms=np.nan, status="optimal", message="",
                       on_bounds=on_bounds(sh, Xs[j], lo[sel[j]], hi[sel[j]], vals[i].get("domain_hi", ())))
            if got[j]:
                row.update(miss_numeric=float(mn[j]), r_end_numeric=float(1.0 / NE[j, 0]),
                           t_days_numeric=float(tdn[j]))
            else:
                row["miss_numeric"] = np.inf
                row["message"] = f"numeric re-propagation: {num[j][1]}"
            # on the fast table tier the row keeps its trajectory's largest e (tiers.E_KEY): CaseSolver
            # solves the cases beyond the fast tables' domain again on the full ones
            opt.validity(row, Xs[j], vals[i], scns[i], domain=dom[j])
            rows[i] = row
        return rows
