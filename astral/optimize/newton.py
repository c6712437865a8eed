"""A vectorized Newton-SQP over many small NLPs of one Shape (the cases on the array axis).

1. `project`: the start is brought onto the constraints by minimum-norm Newton steps (the
   equalities and the violated inequalities; clipped to the bounds; backtracking on the
   violation). A start it cannot make feasible is not converged; `stalled` says the violation
   has a local minimum in the box there (the caller's infeasibility evidence).
2. `_iterate`: each case's KKT system with its own working set (equalities, inequalities at or
   beyond their bound or kept with a multiplier of the right sign, variables at a bound that the
   gradient pushes out), inertia correction (H + delta I until the KKT matrix has exactly one
   negative eigenvalue per active constraint: a minimum, not a saddle), the step capped at
   STEP_CAP of the box, then backtracking on the objective along the constraints (every trial
   point projected back onto them), and its own convergence test (a small step, or a step the
   line search rejects that could not change the objective by more than STALL_OBJ: the noise
   floor of the finite-difference derivatives on a flat optimum).
A case that does not converge is reported as such (per-case masks): it never slows or changes
the others; the caller solves it on the IPOPT path.

Derivatives (F): by default finite differences of the model's numpy path (optimize.fdiff:
the one formula, ~1e-10 of the exact derivatives, one numpy call for all cases and stencil
points); with jit, KKTFunctions below -- CasADi functions of (x, p) built from the model's SX
expressions, compiled to C and evaluated over the cases with Function.map(n, "serial"). Either
way every value is computed from the case's own inputs only, so a case's numbers do not depend
on the batch it is in; when few cases are left, a line search tries all its step lengths in
one call (_spec), which gives each case the step length it would take trying them one by one."""
from __future__ import annotations

import casadi as ca
import numpy as np

MAX_IT = 20          # SQP iterations (from the projected grid start: 4-8 are typical; the rest fall back)
LS_MAX = 10          # step halvings of the line search along the constraints
LS_RESTORE = 8       # step halvings of a projection step (a trial point it cannot project is rejected)
STEP_TOL = 1e-9      # converged: |dx| <= STEP_TOL (1 + |x|) (quadratic convergence: the error after it
                     # is then ~ |H| STEP_TOL^2; IPOPT's reference tolerance is 1e-10 on the scaled KKT)
STEP_CAP = 0.25      # longest SQP step, as a fraction of each variable's bounds
FLAT_STEP = 1e-6     # converged also: a step below FLAT_STEP whose model decrease |dx.H.dx| is below
OBJ_TOL = 1e-14      # OBJ_TOL |f| (a flat objective whose gradient's rounding fixes x to ~1e-8 only)
VIOL_TOL = 1e-12     # converged: scaled constraint violation (the IPOPT path accepts FEAS_TOL = 1e-7)
SMALL_STEP = 1e-8    # a full step this small is taken without the descent test (quadratic region)
STALL_STEP = 1e-5    # converged also: a step of at most this (relative) that the line search rejects
STALL_OBJ = 1e-12    # and whose first-order change of the objective is at most STALL_OBJ |f| (_iterate)
RESTORE_START_IT = 30  # minimum-norm Newton steps from the grid's start to a feasible point
RESTORE_IT = 6       # minimum-norm Newton steps that bring a trial point back onto the constraints
ACT_TOL = 1e-7       # an inequality within this of its bound (or beyond) is in the working set (scaled;
                     # a projected trial point ends up to ~1e-7 inside the bound it was pulled back to)


class KKTFunctions:
    """(x, p) -> f, g and (x, p, lam) -> f, g, grad f, dg/dx, Hessian of f + lam.g, evaluated
    on (n, .) arrays of cases by cached Function.map(n, 'serial')."""

    spec_points = 0      # per-case evaluations: a line search tries its step lengths one per call (_spec)

    def __init__(self, x, p, f, g, feasible=False, jit=False):
        """jit: compile the functions to C (CasADi jit, the system C compiler, -O1): seconds once
        per Shape, then each evaluation ~5x faster than CasADi's virtual machine (measured on the
        radius shape: 26 -> 5 us per case for the KKT function)."""
        lam = ca.SX.sym("lam", g.shape[0])
        self.nx, self.np_, self.ng = x.shape[0], p.shape[0], g.shape[0]
        H = ca.SX.eye(self.nx) if feasible else ca.hessian(f + ca.dot(lam, g), x)[0]
        opts = {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O1"], "verbose": False}} if jit else {}
        self._fg = ca.Function("fg", [x, p], [f, g], opts)
        self._gj = ca.Function("gj", [x, p], [g, ca.jacobian(g, x)], opts)
        self._kkt = ca.Function("kkt", [x, p, lam], [f, g, ca.gradient(f, x), ca.jacobian(g, x), H], opts)
        self._maps = {}

    def _map(self, fun, n):
        key = (fun.name(), n)
        m = self._maps.get(key)
        if m is None:
            m = self._maps[key] = fun.map(n, "serial")
        return m

    def fg(self, X, P):
        n = len(X)
        f, g = self._map(self._fg, n)(X.T, P.T)
        return np.array(f).reshape(n), np.array(g).T.reshape(n, self.ng)

    def gj(self, X, P):
        """Constraints and their Jacobian only (the restoration's steps)."""
        n, nx, ng = len(X), self.nx, self.ng
        g, J = self._map(self._gj, n)(X.T, P.T)
        return np.array(g).T.reshape(n, ng), np.array(J).reshape(ng, n, nx).transpose(1, 0, 2)

    def fgj(self, X, P):
        """Objective, constraints and their Jacobian (two evaluations)."""
        return (self.fg(X, P)[0],) + tuple(self.gj(X, P))

    def kkt(self, X, P, L):
        n, nx, ng = len(X), self.nx, self.ng
        f, g, gf, J, H = self._map(self._kkt, n)(X.T, P.T, L.T)
        return (np.array(f).reshape(n), np.array(g).T.reshape(n, ng), np.array(gf).T.reshape(n, nx),
                np.array(J).reshape(ng, n, nx).transpose(1, 0, 2),
                np.array(H).reshape(nx, n, nx).transpose(1, 0, 2))


def _viol(g, lbg, ubg):
    with np.errstate(invalid="ignore"):
        return np.sum(np.maximum(lbg - g, 0.0) + np.maximum(g - ubg, 0.0), axis=-1)


def max_violation(g, lbg, ubg):
    """The largest constraint violation of g against [lbg, ubg] along the last axis (0 without
    constraints; NaN where g is NaN): the acceptance test of every solve, batch and IPOPT alike."""
    with np.errstate(invalid="ignore"):
        return np.max(np.maximum(lbg - g, 0.0) + np.maximum(g - ubg, 0.0), axis=-1, initial=0.0)


def _step(H, J, gf, g, lam, act, side, fixed, lbg, ubg):
    """KKT step of each case: (dx, new multipliers, number of negative eigenvalues, expected)."""
    n, nx = gf.shape
    ng = g.shape[1]
    m = nx + ng
    M = np.zeros((n, m, m))
    M[:, :nx, :nx] = H
    Ja = J * act[:, :, None]
    M[:, nx:, :nx] = Ja
    M[:, :nx, nx:] = Ja.transpose(0, 2, 1)
    ii = np.arange(ng)
    M[:, nx + ii, nx + ii] = np.where(act, 0.0, 1.0)
    cf, rf = np.nonzero(fixed)
    M[cf, rf, :] = 0.0
    M[cf, :, rf] = 0.0
    M[cf, rf, rf] = 1.0
    target = np.where(side > 0, ubg, lbg)
    rhs = np.concatenate([np.where(fixed, 0.0, -gf), np.where(act, -(g - target), 0.0)], axis=1)
    neg = np.sum(np.linalg.eigvalsh(M) < 0.0, axis=1)
    return M, rhs, neg, np.sum(act, axis=1)


def _spec(F, n, left):
    """Step lengths of a line search tried in one call: all `left` ones when the n cases still
    searching times `left` fit F.spec_points (a numpy call's fixed cost dominates; each case then
    takes its first acceptable step length, exactly as when they are tried one per call), else 1."""
    return left if n * left <= F.spec_points else 1


def newton(F, X0, P, lbx, ubx, lbg, ubg):
    """Vectorized Newton-SQP from X0 (n, nx) with parameters P (n, np), bounds lbx, ubx (n, nx)
    and constraint bounds lbg, ubg (ng,) -> (X, multipliers, converged mask, iterations, stalled
    mask). First the start is projected onto the constraints (minimum-norm Newton steps: the grid's
    start may miss the target by 0.05), then the SQP runs from there along the constraints.
    stalled: the projection of the start ended where no clipped minimum-norm step (halved
    LS_RESTORE times) reduces the violation -- a local minimum of the violation in the box."""
    X, ok1, its, stalled = project(F, X0, P, lbx, ubx, lbg, ubg, RESTORE_START_IT)
    lam, ok = np.zeros((len(X), len(lbg))), np.zeros(len(X), bool)
    r = np.nonzero(ok1)[0]                       # a start it cannot make feasible: not converged
    if len(r):
        X[r], lam[r], ok[r], its2 = _iterate(F, X[r], P[r], lbx[r], ubx[r], lbg, ubg)
        its[r] += its2
    return X, lam, ok, its, stalled


def project(F, X0, P, lbx, ubx, lbg, ubg, max_it, hold=None, with_f=False):
    """Minimum-norm Newton steps onto the constraints (equalities, violated inequalities),
    clipped to the bounds, backtracking on the violation -> (X, feasible mask, iterations,
    stalled mask: no step reduced the violation) and with_f the objective at X. hold (n, ng):
    +1 / -1 where an inequality is kept on its upper / lower bound (the SQP step's working set),
    0 elsewhere."""
    X = np.clip(np.array(X0, float), lbx, ubx)
    n, nx = X.shape
    ng = len(lbg)
    eq = lbg == ubg
    ok, its, stalled = np.zeros(n, bool), np.zeros(n, int), np.zeros(n, bool)
    with np.errstate(all="ignore"):
        fx, g, J = F.fgj(X, P) if with_f else (None,) + tuple(F.gj(X, P))
    A = np.arange(n)
    hold = np.zeros((n, ng), int) if hold is None else hold
    for _ in range(max_it + 1):
        h = hold[A]
        with np.errstate(invalid="ignore"):
            v = _viol(g, lbg, ubg) + np.sum(np.where(h != 0, np.abs(g - np.where(h > 0, ubg, lbg)), 0.0), 1)
        fin = np.all(np.isfinite(g), 1) & np.all(np.isfinite(J), (1, 2))
        conv = fin & (v <= VIOL_TOL)
        ok[A[conv]] = True
        keep = fin & ~conv
        A, g, J, v = A[keep], g[keep], J[keep], v[keep]
        h = hold[A]
        if not len(A) or _ == max_it:
            break
        with np.errstate(invalid="ignore"):
            c = np.where(eq, g - lbg, np.maximum(g - ubg, 0.0) + np.minimum(g - lbg, 0.0))
            c = np.where(h > 0, g - ubg, np.where(h < 0, g - lbg, c))
        act = eq | (c != 0.0) | (h != 0)
        Ja = J * act[:, :, None]
        G = np.einsum("mik,mjk->mij", Ja, Ja) + np.eye(ng) * (~act)[:, :, None]
        try:
            y = np.linalg.solve(G, c[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            y = np.full_like(c, np.nan)
            for j in range(len(A)):
                try:
                    y[j] = np.linalg.solve(G[j], c[j])
                except np.linalg.LinAlgError:
                    pass
        dx = -np.einsum("mij,mi->mj", Ja, y)
        alpha = np.ones(len(A))
        acc = np.zeros(len(A), bool)
        gn, Jn = g.copy(), J.copy()
        tried = 0
        while tried < LS_RESTORE:
            r = np.nonzero(~acc & np.all(np.isfinite(dx), 1))[0]
            if not len(r):
                break
            spec = _spec(F, len(r), LS_RESTORE - tried)
            tried += spec
            a = alpha[r][None, :] * 0.5 ** np.arange(spec)[:, None]              # (spec, len(r))
            xt = np.clip(X[A[r]][None] + a[:, :, None] * dx[r][None], lbx[A[r]][None], ubx[A[r]][None])
            with np.errstate(all="ignore"):
                if with_f:
                    ft, gt, Jt = F.fgj(xt.reshape(-1, nx), np.tile(P[A[r]], (spec, 1)))
                    ft = ft.reshape(spec, len(r))
                else:
                    gt, Jt = F.gj(xt.reshape(-1, nx), np.tile(P[A[r]], (spec, 1)))
            gt, Jt = gt.reshape(spec, len(r), ng), Jt.reshape(spec, len(r), ng, nx)
            ht = hold[A[r]][None]
            with np.errstate(invalid="ignore"):
                vt = _viol(gt, lbg, ubg) + np.sum(np.where(ht != 0, np.abs(gt - np.where(ht > 0, ubg, lbg)), 0.0), -1)
            ok_k = np.isfinite(vt) & ((vt <= (1.0 - 1e-4 * a) * v[r][None]) | (vt <= VIOL_TOL))
            first = np.argmax(ok_k, axis=0)
            yes = ok_k[first, np.arange(len(r))]
            w = r[yes]
            kk = first[yes]
            X[A[w]], gn[w], Jn[w] = xt[kk, yes], gt[kk, yes], Jt[kk, yes]
            if with_f:
                fx[A[w]] = ft[kk, yes]
            acc[w] = True
            alpha[r[~yes]] *= 0.5 ** spec
        its[A] += 1
        stalled[A[~acc]] = True
        A, g, J = A[acc], gn[acc], Jn[acc]
    return (X, ok, its, stalled, fx) if with_f else (X, ok, its, stalled)


def _iterate(F, X0, P, lbx, ubx, lbg, ubg, max_it=MAX_IT):
    """The SQP iterations from feasible points: KKT steps, searched along the constraints."""
    X = np.clip(np.array(X0, float), lbx, ubx)
    n, nx = X.shape
    ng = len(lbg)
    eq = lbg == ubg
    lam = np.zeros((n, ng))
    its = np.zeros(n, int)
    done = np.zeros(n, bool)
    ok = np.zeros(n, bool)
    wact = np.zeros((n, ng), bool)
    span = np.maximum(ubx - lbx, 1e-300)
    for _ in range(max_it):
        A = np.nonzero(~done)[0]
        if not len(A):
            break
        x, pa = X[A], P[A]
        with np.errstate(all="ignore"):
            f, g, gf, J, H = F.kkt(x, pa, lam[A])
        finite = np.isfinite(f) & np.all(np.isfinite(g), 1) & np.all(np.isfinite(gf), 1) \
            & np.all(np.isfinite(J), (1, 2)) & np.all(np.isfinite(H), (1, 2))
        gf, J, H, g = (np.where(finite.reshape((-1,) + (1,) * (a.ndim - 1)), a, 0.0) for a in (gf, J, H, g))
        gl = gf + np.einsum("mij,mi->mj", J, lam[A])
        at_lo = x <= lbx[A] + 1e-14 * span[A]
        at_hi = x >= ubx[A] - 1e-14 * span[A]
        fixed = (at_lo & (gl > 0)) | (at_hi & (gl < 0))
        with np.errstate(invalid="ignore"):       # the working set: at or beyond the bound, or
            la = lam[A]                           # kept from the last step with a multiplier of the right sign
            hi_act = ~eq & np.isfinite(ubg) & ((g >= ubg - ACT_TOL) | (wact[A] & (la > 0)))
            lo_act = ~eq & np.isfinite(lbg) & ((g <= lbg + ACT_TOL) | (wact[A] & (la < 0)))
        act = eq | hi_act | lo_act
        side = np.where(hi_act, 1, np.where(lo_act, -1, 0))
        sol, good, delta = _solve_kkt(H, J, gf, g, lam[A], act, side, fixed, finite, lbg, ubg)
        # an inequality outside the working set that the step would cross (its linearization
        # beyond the bound at the full step) blocks it: it joins the working set on that bound
        # and the step is solved again (without this a min_epsilon case whose max_days binds
        # zigzagged across it, its target's multiplier flipping sign, until MAX_IT)
        with np.errstate(invalid="ignore"):
            lin = g + np.einsum("mij,mj->mi", J, sol[:, :nx])
        up, down = ~eq & ~act & (lin > ubg + ACT_TOL), ~eq & ~act & (lin < lbg - ACT_TOL)
        redo = np.nonzero(good & (up | down).any(1))[0]
        if len(redo):
            act[redo] |= (up | down)[redo]
            side[redo] = np.where(up[redo], 1, np.where(down[redo], -1, side[redo]))
            sol[redo], good[redo], delta[redo] = _solve_kkt(H[redo], J[redo], gf[redo], g[redo], lam[A][redo],
                                                            act[redo], side[redo], fixed[redo], good[redo],
                                                            lbg, ubg)
        for _pass in range(2):                   # an inequality whose multiplier has the wrong sign
            lm = sol[:, nx:]                     # leaves the working set, and the step is solved again
            out = (side > 0) & (lm < -1e-12) | (side < 0) & (lm > 1e-12)
            redo = np.nonzero(good & out.any(1))[0]
            if not len(redo):
                break
            act[redo] &= ~out[redo]
            side[redo] = np.where(act[redo], side[redo], 0)
            sol[redo], good[redo], delta[redo] = _solve_kkt(H[redo], J[redo], gf[redo], g[redo], lam[A][redo],
                                                            act[redo], side[redo], fixed[redo], good[redo],
                                                            lbg, ubg)
        dx, lam_new = sol[:, :nx], sol[:, nx:]
        # a multiplier of the wrong sign: the inequality leaves the working set next iteration
        wrong_sign = np.any((side > 0) & (lam_new < -1e-12) | (side < 0) & (lam_new > 1e-12), 1)
        lam_new = np.where((side > 0) & (lam_new < 0) | (side < 0) & (lam_new > 0), 0.0, lam_new)
        v0 = _viol(g, lbg, ubg)
        # converged: a step below STEP_TOL, or one below FLAT_STEP whose model decrease dx.H.dx is
        # below OBJ_TOL |f| (a flat objective: the angle of a min-time transfer is fixed to ~1e-8
        # only, the rounding of its gradient; the objective is then exact to ~1e-15)
        curv = np.abs(np.einsum("mi,mij,mj->m", dx, H, dx))
        small = (np.max(np.abs(dx) / (1.0 + np.abs(x)), 1) <= STEP_TOL) | \
            ((np.max(np.abs(dx), 1) <= FLAT_STEP) & (curv <= OBJ_TOL * np.maximum(1.0, np.abs(f))))
        conv = good & small & (v0 <= VIOL_TOL) & (delta == 0.0) & ~wrong_sign
        # converged cases
        ci = A[conv]
        X[ci] = np.clip(x[conv] + dx[conv], lbx[ci], ubx[ci])
        lam[ci] = lam_new[conv]
        ok[ci] = done[ci] = True
        its[ci] += 1
        bad = A[~good]
        done[bad] = True
        its[bad] += 1
        # the others: backtracking along the constraints
        mv = good & ~conv
        B = A[mv]
        if not len(B):
            continue
        # a step longer than STEP_CAP of the box (a nearly flat reduced Hessian) is shortened
        dxm = dx[mv] * np.minimum(1.0, np.min(STEP_CAP * span[B] / np.maximum(np.abs(dx[mv]), 1e-300), 1))[:, None]
        acc, xnew = _feasible_search(F, X[B], P[B], dxm, f[mv], gf[mv], lbx[B], ubx[B], lbg, ubg,
                                     np.where(act[mv] & ~eq, side[mv], 0))
        X[B[acc]] = xnew[acc]
        lam[B[acc]] = lam_new[mv][acc]
        wact[B[acc]] = act[mv][acc] & (lam_new[mv][acc] != 0.0)
        its[B] += 1
        # no descent along a step that could change the objective by at most STALL_OBJ |f|: the
        # optimum to the derivatives' noise (the step is their rounding: it stays ~1e-7..2e-6 rad
        # on a flat min-time optimum where IPOPT's lies within 1e-9 rad), certified where it
        # stands; any other step without descent: not converged (the caller falls back)
        stall = ~acc & (v0[mv] <= VIOL_TOL) & (delta[mv] == 0.0) & ~wrong_sign[mv] & \
            (np.max(np.abs(dx[mv]) / (1.0 + np.abs(x[mv])), 1) <= STALL_STEP) & \
            (np.abs(np.einsum("mi,mi->m", gf[mv], dx[mv])) <= STALL_OBJ * np.maximum(1.0, np.abs(f[mv])))
        lam[B[stall]] = lam_new[mv][stall]
        ok[B[stall]] = True
        done[B[~acc]] = True
    return X, lam, ok, its


def _solve_kkt(H, J, gf, g, lam, act, side, fixed, finite, lbg, ubg):
    """KKT steps with inertia correction: H + delta I on the free variables (delta from 0, then
    1e-8 |H| x 10^k) until the KKT matrix has one negative eigenvalue per active constraint and
    is regular -> (solution (dx, multipliers), solved mask, delta)."""
    n, nx = gf.shape
    ng = g.shape[1]
    delta = np.zeros(n)
    scale = np.maximum(1.0, np.max(np.abs(H), axis=(1, 2)))
    sol = np.zeros((n, nx + ng))
    pending = finite.copy()
    for _k in range(14):
        idx = np.nonzero(pending)[0]
        if not len(idx):
            break
        Hd = H[idx] + (delta[idx][:, None, None] * np.eye(nx)) * (~fixed[idx])[:, :, None]
        M, rhs, neg, want = _step(Hd, J[idx], gf[idx], g[idx], lam[idx], act[idx], side[idx], fixed[idx], lbg, ubg)
        right = neg == want
        rj = np.nonzero(right)[0]
        try:
            sol[idx[rj]] = np.linalg.solve(M[rj], rhs[rj][:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:        # a singular system (a zero reduced Hessian: a linear
            for j in rj:                     # objective, no multipliers yet): regularized as if
                try:                         # the inertia were wrong
                    sol[idx[j]] = np.linalg.solve(M[j], rhs[j])
                except np.linalg.LinAlgError:
                    right[j] = False
        pending[idx[right]] = False
        wrong = idx[~right]
        delta[wrong] = np.where(delta[wrong] == 0.0, 1e-8 * scale[wrong], delta[wrong] * 10.0)
    good = finite & ~pending & np.all(np.isfinite(sol), 1)
    return sol, good, delta


def _feasible_search(F, X, P, dx, f0, gf, lbx, ubx, lbg, ubg, hold):
    """Backtracking on the objective along the constraints: each trial point x + a dx is first
    brought back onto the constraints (minimum-norm Newton) -> (accepted mask, new points)."""
    n, nx = X.shape
    D = np.minimum(np.einsum("mi,mi->m", gf, dx), 0.0)
    alpha = np.ones(n)
    acc = np.max(np.abs(dx), 1) <= SMALL_STEP
    xnew = np.clip(X + dx, lbx, ubx)
    tried = 0
    while tried < LS_MAX:
        r = np.nonzero(~acc)[0]
        if not len(r):
            break
        spec = _spec(F, len(r), LS_MAX - tried)
        tried += spec
        a = alpha[r][None, :] * 0.5 ** np.arange(spec)[:, None]                  # (spec, len(r))
        xt = np.clip(X[r][None] + a[:, :, None] * dx[r][None], lbx[r][None], ubx[r][None]).reshape(-1, nx)
        t = lambda M: np.tile(M, (spec,) + (1,) * (M.ndim - 1))
        xp, okp, _i, _s, ft = project(F, xt, t(P[r]), t(lbx[r]), t(ubx[r]), lbg, ubg, RESTORE_IT, t(hold[r]),
                                      with_f=True)
        ok_k = (okp & np.isfinite(ft)).reshape(spec, len(r)) & \
            (ft.reshape(spec, len(r)) <= f0[r][None] + 1e-4 * a * D[r][None])
        first = np.argmax(ok_k, axis=0)
        yes = ok_k[first, np.arange(len(r))]
        xnew[r[yes]] = xp.reshape(spec, len(r), nx)[first[yes], yes]
        acc[r[yes]] = True
        alpha[r[~yes]] *= 0.5 ** spec
    return acc, xnew


