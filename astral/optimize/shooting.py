"""The shooting solver of planet-target refines (planar and 3-D): when the variables outnumber the
equations, Newton steps on the first-order conditions of the refine's objective (the numeric flight
time for min_time, the decision variable for min_epsilon / min_vinf) subject to the numeric planet
match, on the judge's exact derivatives (newton_kkt), and SLSQP on the same problem where they do
not converge to a certified minimum; then a least-squares
(trf) polish of the match where it is above the judge's floor (MATCH_FLOOR; a polish that ends
worse is dropped), and Gauss-Newton steps where that stalls above GN_FROM
(gauss_newton_match). One implementation for both frames."""
from __future__ import annotations

import time

import numpy as np

from ..constants import days_from_t
from ..core.numdiff import central_difference, central_jacobian
from .options import (
    GN_FROM,
    GN_IT,
    GN_STEP,
    KKT_STEP,
    KKT_TOL,
    MATCH_FLOOR,
    NEWTON_GTOL,
    NEWTON_H,
    NEWTON_IT,
    NEWTON_STEP_TOL,
    REFINE_MAXITER,
    STALL_DF,
    STALL_ITERS,
    STALL_ITERS_EXACT,
    STALL_VIOL_SUM,
)


BOUND_AT = 1e-9      # a variable this close to its bound (scaled) is at it
SR1_SKIP = 1e-8     # an SR1 update is skipped where |r . s| is below this fraction of |r| |s|
BOUND_MULT_TOL = 1e-9  # a bound's multiplier wrong-signed by more than this: the bound is left
INPUT_STEP = 1e-6    # the differences' step of x -> problem_at(x), times (|x_i| + 1)
PLANET_H_DAYS = 0.01  # the differences' step of the planet's ephemeris positions (days)


def input_jacobian(problem_of, inputs, x, step=INPUT_STEP):
    """d inputs(problem_of(x)) / dx by central differences (m, nx): the map from a refine's
    variables to the judge's Problem inputs (closed forms, no propagation; inputs:
    taylor_var.problem_inputs or exact3d_var.problem_inputs_3d)."""
    x = np.asarray(x, float)
    return central_jacobian(lambda xx: inputs(problem_of(xx)), x, step * (np.abs(x) + 1.0))


def time_rate(planet, jd, r0_au, h=PLANET_H_DAYS):
    """d planet(jd) / dt per the model's time unit by central differences of step h days (planet: an
    array of the target's ephemeris quantities at a TDB Julian date; truncation ~(n h)^2 / 6)."""
    return central_difference(planet, jd, h) * float(days_from_t(1.0, r0_au))


def scaled_jac(jac_x, s):
    """A shot's jac in the refine's z = x / s from jac_x(x) -> (d res / dx, d t / dx) or None."""
    def jac(z):
        J = jac_x(z * s)
        return None if J is None else (J[0] * s, J[1] * s)
    return jac


class Memo:
    """shoot(z) memoized on the exact vector (SLSQP, its finite differences and the polish share
    propagations); `count` is the number of propagations run (plain and with sensitivities).
    jac: z -> (d residuals / dz (n_eq, nz), d time / dz (nz,)) or None, the derivatives of the
    same shot (the judge's variational equations, astral.propagate.taylor_var); without it, or
    where it returns None, the solvers take differences of shoot."""

    def __init__(self, shoot, jac=None):
        self.shoot, self.memo, self.count = shoot, {}, 0
        self._jac, self._jmemo = jac, {}

    def __call__(self, z):
        key = tuple(np.asarray(z, float))
        if key not in self.memo:
            self.count += 1
            self.memo[key] = self.shoot(np.asarray(z, float))
        return self.memo[key]

    @property
    def has_jac(self):
        return self._jac is not None

    def jac(self, z):
        """(d residuals / dz, d time / dz) at z, or None (no derivatives there: the shot failed,
        or the shot has no jac)."""
        if self._jac is None:
            return None
        key = tuple(np.asarray(z, float))
        if key not in self._jmemo:
            if self(z)[0] is None:
                self._jmemo[key] = None
            else:
                self.count += 1
                self._jmemo[key] = self._jac(np.asarray(z, float))
        return self._jmemo[key]


class NoiseFloor:
    """SLSQP callback that ends the run once its iterates sit on the propagator's noise floor: the
    objective changed by less than STALL_DF for STALL_ITERS iterations in a row with the match's
    residuals summing below STALL_VIOL_SUM. scipy's SLSQP also asks for a step below ftol, which
    steps driven by the finite differences' noise never give (measured on Mars 2030-07-21: the
    objective stationary to 1e-14 and the match at 5e-12 from iteration ~30, then 170 iterations
    of 1e-8 steps up to the iteration limit)."""

    def __init__(self, fobj, res, iters=STALL_ITERS):
        self.fobj, self.res, self.iters = fobj, res, iters
        self.it, self.calm, self.last, self.stopped = 0, 0, None, False

    def __call__(self, zk):
        self.it += 1
        f = float(self.fobj(zk))
        calm = self.last is not None and abs(f - self.last) < STALL_DF and \
            float(np.sum(np.abs(self.res(zk)))) < STALL_VIOL_SUM
        self.calm = self.calm + 1 if calm else 0
        self.last = f
        if self.calm >= self.iters:
            self.stopped = True
            raise StopIteration


def gauss_newton_match(res, z, zl, zu, it=GN_IT, h=GN_STEP, jac=None):
    """Minimum-norm Gauss-Newton steps on the match res(z) = 0 over the variables off their bounds
    [zl, zu] (the Jacobian by central differences of step h (|z| + 1e-2)), each clipped to the box
    -> (z with the smallest max |res| met, that max, the step it was met after); z itself when no
    step lowers it. A step that a bound clips fixes that variable for the next ones (its match may
    rise meanwhile). Where the least-squares polish (trf) stops on its step tolerance above the
    refine's: measured on a 100 x 100 porkchop of sep-mars-2030-porkchop
    (benchmarks/reports/porkchop-map.md), trf ended at 1.0e-8 .. 7e-7 r0 with a variable just
    inside its bound (the rows failed their refine); on 2030-11-07 + 495 d the first step clips it
    onto the bound (the match 9.9e-9 -> 4.6e-8) and the next two reach 2e-14. jac: d res / dz
    (the shot's sensitivities) instead of the differences."""
    z = np.asarray(z, float)
    r = np.atleast_1d(np.asarray(res(z), float))
    best, r_best, at = z, float(np.max(np.abs(r))), 0
    for k in range(1, it + 1):
        free = (z > zl) & (z < zu)
        if r_best < 1e-13 or not free.any():
            break
        zf = z.copy()

        def res_free(x):                            # the match over the free variables alone
            zf[free] = x
            return res(zf.copy())
        J = central_jacobian(res_free, z[free], h * (np.abs(z[free]) + 1e-2)) if jac is None \
            else np.atleast_2d(jac(z))[:, free]
        dz = np.zeros(len(z))
        dz[free] = -np.linalg.lstsq(J, r, rcond=None)[0]
        z = np.clip(z + dz, zl, zu)
        r = np.atleast_1d(np.asarray(res(z), float))
        rk = float(np.max(np.abs(r)))
        if not np.isfinite(rk) or rk > 1e3 * max(r_best, 1e-12):
            break                                   # diverging: keep the best point met
        if rk < r_best:
            best, r_best, at = z, rk, k
    return best, r_best, at


def kkt_residual(fobj, res, ineq, z, zl, zu, h=KKT_STEP, grads=None):
    """The first-order optimality residual of min fobj(z) s.t. res(z) = 0, the active ones of
    the inequalities ineq (SLSQP's dicts, >= 0) and the bounds [zl, zu], at z: the largest
    component of the Lagrangian's gradient over the free variables after least-squares
    multipliers, plus the wrong-signed parts at active bounds and inequalities (within 1e-9; central
    differences of step h). Measured on the Mars window's refines: 1.4e-7 .. 4e-5 at the 18
    optima SLSQP certified itself, 1.8e-6 at 2030-07-21's, 2.3e-4 at its analytic start.
    grads: (gradient of fobj, Jacobian of res) callables (the shot's sensitivities; the
    inequalities' then from their "jac") instead of the differences."""
    z = np.asarray(z, float)
    g = central_jacobian(fobj, z, h)[0] if grads is None else np.asarray(grads[0](z), float)
    blocks = [central_jacobian(res, z, h) if grads is None else np.atleast_2d(grads[1](z))]
    act = [c for c in ineq if np.all(np.asarray(c["fun"](z)) < 1e-9)]
    for c in act:
        blocks.append(central_jacobian(c["fun"], z, h) if grads is None or "jac" not in c
                      else np.atleast_2d(c["jac"](z)))
    J = np.vstack(blocks)
    n_eq = len(blocks[0])
    at_u, at_l = z >= zu - BOUND_AT, z <= zl + BOUND_AT
    free = ~(at_u | at_l)
    lam, L = lagrangian_gradient(g, J, free)
    parts = [L[free], wrong_signed(L, at_l, at_u), np.maximum(-lam[n_eq:], 0.0)]
    return float(np.max(np.abs(np.concatenate(parts)), initial=0.0))


def lagrangian_gradient(g, J, free):
    """(the least-squares multipliers over the free variables, the Lagrangian's gradient g - J^T lam)
    of min f s.t. c = 0 at a point with d f / dz = g and d c / dz = J."""
    lam = np.linalg.lstsq(J[:, free].T, g[free], rcond=None)[0] if free.any() else np.zeros(len(J))
    return lam, g - J.T @ lam


def wrong_signed(L, at_l, at_u):
    """Per variable, its bound's multiplier's wrong-signed part (>= 0; 0 off the bounds; a minimum
    has none): the Lagrangian's gradient L pointing into the box at the variables on their lower
    (mask at_l) or upper (at_u) bound."""
    return np.where(at_l, np.maximum(-L, 0.0), 0.0) + np.where(at_u, np.maximum(L, 0.0), 0.0)


def refine_objective(sh, x0, s, shot, time_of, dtime=None):
    """The refine's SLSQP objective of z = x / s (None: the match alone): the numeric flight time
    (min_time without a fixed time), or the decision variable the objective is (min_epsilon: log
    eps; min_vinf: vinf), scaled by its start x0 -> (objective, its gradient or None). dtime: d
    time / dz (derivatives(...)[1]); None (a shot without sensitivities): no gradient, SLSQP takes
    its own differences of every objective, as before the sensitivities."""
    if sh.objective == "min_time" and not sh.fixed_time:
        t_ref = max(float(time_of(shot(np.asarray(x0) / s)[1])), 1e-3)
        return (lambda zz: time_of(shot(zz)[1]) / t_ref if shot(zz)[0] is not None else 1e3), \
            (None if dtime is None else lambda zz: dtime(zz) / t_ref)
    iv = {"min_epsilon": "eps", "min_vinf": "vinf"}.get(sh.objective)
    if iv is None:
        return None, None
    j = sh.free.index(iv)
    c = np.zeros(len(x0))
    c[j] = s[j] / (abs(x0[j]) + 1e-2)
    return (lambda zz: zz[j] * c[j]), (None if dtime is None else lambda zz: c.copy())


def derivatives(shot, n_eq, time_of, h=KKT_STEP):
    """(d residuals / dz, d time / dz) callables from shot.jac (the judge's sensitivities), or
    (None, None) when the shot has none. Where the shot fails: zeros (its residuals are the
    constant 1e3 there); where it succeeds without sensitivities: central differences of step h."""
    if not getattr(shot, "has_jac", False):
        return None, None

    def both(z):
        z = np.asarray(z, float)
        J = shot.jac(z)
        if J is not None:
            return J
        if shot(z)[0] is None:
            return np.zeros((n_eq, len(z))), np.zeros(len(z))
        fun = lambda zz: np.append(shot(zz)[0] if shot(zz)[0] is not None else np.full(n_eq, 1e3),
                                   time_of(shot(zz)[1]) if shot(zz)[0] is not None else 0.0)
        D = central_jacobian(fun, z, h)
        return D[:n_eq], D[n_eq]
    return (lambda z: both(z)[0]), (lambda z: both(z)[1])


def newton_kkt(fgrad, res, dres, z, zl, zu, it=NEWTON_IT, h=NEWTON_H, step_tol=NEWTON_STEP_TOL,
               grad_tol=NEWTON_GTOL, valid=None):
    """Newton steps on the first-order conditions of min f(z) s.t. res(z) = 0 in the box [zl, zu]
    from a point near a local optimum (the analytic one), on the exact first derivatives fgrad
    (d f / dz) and dres (d res / dz). The variables within BOUND_AT of a bound start on it. The
    Lagrangian's Hessian over the variables off their bounds is taken at z with its least-squares
    multipliers, by forward differences of the Lagrangian's exact gradient (step h (|z_i| + 1)),
    then kept current by SR1 updates from the steps' gradient changes; each step solves the KKT
    system [[H, -J^T], [J, 0]] [dz, lam] = [-g, -res]. A primal active set: a step that would cross a bound stops on it and fixes that variable there; at a converged
    point a bound whose multiplier has the wrong sign is released (its Hessian column differenced
    then) and the steps go on. Returns (z, steps, the largest component of the Lagrangian's
    gradient over the free variables, the smallest eigenvalue of the reduced Hessian) once the
    match is at or below MATCH_FLOOR and a full step is below step_tol or that gradient below
    grad_tol (the 3-D judge's derivatives floor it near 1e-11, and its steps near 1e-9), every
    bound's multiplier right-signed; None where the reduced Hessian is not positive definite there
    (no minimum), it has not converged in `it` steps, or a point it needs is not valid(z) (the shot
    fails there: its residuals are a constant, its derivatives zeros): SLSQP then solves it."""
    z = np.asarray(z, float).copy()
    at_l, at_u = z <= zl + BOUND_AT, z >= zu - BOUND_AT
    z[at_l], z[at_u] = zl[at_l], zu[at_u]    # onto the bound it is at (the analytic optimum: within 1e-10)
    free = ~(at_l | at_u)
    if not free.any():
        return None

    def first_order(zz):
        if valid is not None and not valid(zz):
            return None, None, None, False
        g, J, c = np.asarray(fgrad(zz), float), np.atleast_2d(dres(zz)), np.asarray(res(zz), float)
        ok = np.all(np.isfinite(g)) and np.all(np.isfinite(J)) and np.all(np.isfinite(c))
        return g, J, c, ok

    def columns(H, cols, z, g, J, lam):
        """H's columns cols (and their rows) by forward differences of the Lagrangian's gradient at z;
        False where a difference point has no derivatives."""
        cols = list(cols)
        gl0 = g - J.T @ lam
        C = np.empty((len(z), len(cols)))
        for k, i in enumerate(cols):
            zk = z.copy()
            zk[i] += h * (abs(z[i]) + 1.0)
            gk, Jk, _ck, okk = first_order(zk)
            if not okk:
                return False
            C[:, k] = ((gk - Jk.T @ lam) - gl0) / (zk[i] - z[i])
        H[:, cols], H[cols, :] = C, C.T            # symmetric: the new rows are the new columns,
        H[np.ix_(cols, cols)] = 0.5 * (C[cols] + C[cols].T)    # their own block averaged
        return True

    g, J, c, ok = first_order(z)
    m = len(c)
    if not ok or m > int(free.sum()):
        return None
    n = len(z)
    lam = lagrangian_gradient(g, J, free)[0]
    H = np.zeros((n, n))
    if not columns(H, np.nonzero(free)[0], z, g, J, lam):
        return None
    for step in range(1, it + 1):
        idx = np.nonzero(free)[0]
        nf = len(idx)
        if m > nf:
            return None                      # more conditions than free variables: no step
        Jf = J[:, idx]
        K = np.zeros((nf + m, nf + m))
        K[:nf, :nf], K[:nf, nf:], K[nf:, :nf] = H[np.ix_(idx, idx)], -Jf.T, Jf
        try:
            sol = np.linalg.solve(K, np.concatenate([-g[idx], -c]))
        except np.linalg.LinAlgError:
            return None
        dz = np.zeros(n)
        dz[idx], lam = sol[:nf], sol[nf:]
        with np.errstate(divide="ignore", invalid="ignore"):
            room = np.where(dz < 0, (zl - z) / dz, np.where(dz > 0, (zu - z) / dz, np.inf))
        a = min(1.0, float(np.min(room[idx])))
        if a < 1.0:                          # stop on the bound that blocks, and keep the variable there
            j = idx[int(np.argmin(room[idx]))]
            dz *= a
            free[j] = False
        z_new = z + dz
        if a < 1.0:
            z_new[j] = zl[j] if dz[j] < 0 else zu[j]
        g1, J1, c1, ok = first_order(z_new)
        if not ok:
            return None
        size = float(np.max(np.abs(dz)))
        # SR1 update of the Lagrangian's Hessian from the step's change of its exact gradient
        sk = (z_new - z)[idx]
        yk = ((g1 - J1.T @ lam) - (g - J.T @ lam))[idx]
        rk = yk - H[np.ix_(idx, idx)] @ sk
        if abs(rk @ sk) > SR1_SKIP * np.linalg.norm(rk) * np.linalg.norm(sk):
            H[np.ix_(idx, idx)] += np.outer(rk, rk) / (rk @ sk)
        z, g, J, c = z_new, g1, J1, c1
        if a < 1.0 or np.max(np.abs(c)) > MATCH_FLOOR:
            continue
        idx = np.nonzero(free)[0]
        lam, gl = lagrangian_gradient(g, J, free)
        if size <= step_tol or np.max(np.abs(gl[idx])) <= grad_tol:
            wrong = wrong_signed(gl, ~free & (z <= zl + BOUND_AT), ~free & (z >= zu - BOUND_AT))
            if np.max(wrong) > BOUND_MULT_TOL:      # the bound's multiplier says leave it: release it
                j = int(np.argmax(wrong))
                free[j] = True
                if not columns(H, [j], z, g, J, lam):
                    return None
                continue
            Z = _null_space(J[:, idx])
            low = float(np.min(np.linalg.eigvalsh(Z.T @ H[np.ix_(idx, idx)] @ Z))) if Z.shape[1] else np.inf
            if not low > 0.0:
                return None                  # a stationary point, not a minimum
            return z, step, float(np.max(np.abs(gl[idx]))), low
    return None


def _null_space(A):
    """An orthonormal basis (columns) of A's null space (A full row rank here)."""
    _u, _s, vt = np.linalg.svd(A)
    return vt[A.shape[0]:].T


def shoot_solve(shot, z0, zl, zu, n_eq, fobj, tmax, time_of, maxiter=REFINE_MAXITER, fgrad=None, dres=None,
                dtime=None):
    """Shooting from z0 in the box [zl, zu]. shot(z) -> (residuals or None, end or message), a
    Memo whose shot(z0) succeeded; time_of(end) the numeric flight time; n_eq the number of
    residuals; fobj: the objective minimized first (SLSQP, refine_objective) when the variables
    outnumber the equations (None: the match alone); tmax: the time limit (inf: none); maxiter:
    each solver's iteration limit. Returns (z, note, limited); the solvers' errors are in note;
    limited: why the objective is not certified optimal ("" when it is): SLSQP stopped at its
    iteration limit or on the noise floor with the first-order conditions failing, or SLSQP
    failed (the match may still be exact). fgrad, dres, dtime: the gradients of fobj, the residuals and the time
    (refine_objective, derivatives); None: each solver takes its own differences of shot."""
    from scipy.optimize import least_squares, minimize

    def res(z):
        r, _e = shot(z)
        return r if r is not None else np.full(n_eq, 1e3)

    note, z, limited = "", np.asarray(z0, float), ""
    t_ref = max(float(time_of(shot(z)[1])), 1e-3)
    newton = None
    if fobj is not None and len(z) > n_eq and fgrad is not None and dres is not None:
        newton = newton_kkt(fgrad, res, dres, z, zl, zu, valid=lambda zz: shot(zz)[0] is not None)
        if newton is not None and not (time_of(shot(newton[0])[1]) < tmax):
            newton = None                    # the time limit binds there: SLSQP's case
    if newton is not None:
        z, steps, kkt, low = newton
        curv = (f"the reduced Hessian's least eigenvalue {low:.2g}" if np.isfinite(low) else
                "no free direction: the match and the bounds fix the point")
        note = (f"Newton-KKT: converged in {steps} step(s) (the Lagrangian's Hessian from differences of the "
                f"judge's exact gradient; {curv}); first-order conditions hold to {kkt:.2g}")
    elif fobj is not None and len(z) > n_eq:
        cons = [{"type": "eq", "fun": res} | ({} if dres is None else {"jac": dres})]
        if np.isfinite(tmax):
            cons.append({"type": "ineq", "fun": lambda zz: np.array([
                (tmax - time_of(shot(zz)[1])) / t_ref if shot(zz)[0] is not None else -1.0])}
                | ({} if dtime is None else {"jac": lambda zz: -dtime(zz)[None, :] / t_ref}))
        floor = NoiseFloor(fobj, res, STALL_ITERS if dres is None else STALL_ITERS_EXACT)
        try:
            sol = minimize(fobj, z, method="SLSQP", jac=fgrad, bounds=list(zip(zl, zu)), constraints=cons,
                           options={"ftol": 1e-12, "maxiter": maxiter}, callback=floor)
            if np.all(np.isfinite(sol.x)) and shot(sol.x)[0] is not None:
                z = sol.x
            note = f"SLSQP: {sol.message} ({sol.nit} iterations)"
            limited = f"SLSQP stopped at its iteration limit ({maxiter})" if sol.status == 9 else ""   # scipy's 9
            if floor.stopped:
                note = (f"SLSQP: stopped on the numeric noise floor after {floor.it} iterations (the objective "
                        f"stationary to {STALL_DF:g} over {floor.iters}, the match to {STALL_VIOL_SUM:g})")
            if floor.stopped or limited:           # not SLSQP's own test: the first-order conditions
                kkt = kkt_residual(fobj, res, cons[1:], z, zl, zu, grads=None if dres is None else (fgrad, dres))
                limited = "" if kkt <= KKT_TOL else (limited or "SLSQP stopped on the propagator's noise floor") + \
                    f" where the first-order conditions fail to {kkt:.2g}"
                note += f"; first-order conditions {'hold' if not limited else 'fail'} to {kkt:.2g} (tolerance {KKT_TOL:g})"
        except Exception as exc:  # noqa: BLE001 -- reported in the row
            note = f"SLSQP: {type(exc).__name__}: {exc}"
            limited = f"SLSQP failed ({type(exc).__name__}), the match alone was solved"
    r_start = float(np.max(np.abs(res(z))))
    if r_start <= MATCH_FLOOR:             # SLSQP met the match to the judge's floor: nothing to polish
        note = (note + "; " if note else "") + f"least squares: not needed (the match {r_start:.2g} r0)"
    else:
        try:
            ls = least_squares(res, z, jac="2-point" if dres is None else dres, bounds=(zl, zu), method="trf",
                               xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=maxiter)
            if float(np.max(np.abs(res(ls.x)))) < r_start:      # never a worse match
                z = ls.x
            note = (note + "; " if note else "") + f"least squares: {ls.message}"
        except Exception as exc:  # noqa: BLE001
            note = (note + "; " if note else "") + f"least squares: {type(exc).__name__}: {exc}"
    r_ls = float(np.max(np.abs(res(z))))
    if not r_ls < GN_FROM:
        z, r_gn, steps = gauss_newton_match(res, z, zl, zu, jac=dres)
        note += f"; Gauss-Newton: the match {r_ls:.2g} -> {r_gn:.2g} in {steps} step(s)"
    return z, note, limited


def shoot_refine(row, t_start, sh, shot, x0, s, zl, zu, n_eq, tmax, time_of):
    """A planet-target refine from the analytic optimum x0 (z = x / s, shot(x0 / s) succeeded):
    the refine's objective (refine_objective), shoot_solve in [zl, zu], and the row's refine_ms
    (since t_start, a perf_counter reading) and refine_propagations. Returns (z, residuals or
    None, end or message, note, limited: shoot_solve's)."""
    dres, dtime = derivatives(shot, n_eq, time_of)
    fobj, fgrad = refine_objective(sh, x0, s, shot, time_of, dtime)
    z, note, limited = shoot_solve(shot, np.asarray(x0) / s, zl, zu, n_eq, fobj, tmax, time_of,
                                   fgrad=fgrad, dres=dres, dtime=dtime)
    r, got = shot(z)
    row["refine_ms"] = 1e3 * (time.perf_counter() - t_start)
    row["refine_propagations"] = shot.count
    return z, r, got, note, limited
