"""First arrivals on the initial-guess grid (radius and orbit-p targets: one target equality).

The grid samples the last arc's length at fixed fractions of its bounds, so where the target's
residual changes fast (strong thrust, an eccentric spiral) no grid point lies near the target
and the start rule (lowest objective among the points within 0.05 of the least violation) can
pick a point on a later crossing, from which the local solver converges to a later arrival
(alpha 2, eps 0.04, r 2.2 AU: 2141.6 d at the angle bound, where the first arrival takes
1024.7 d). Along each grid line of the other variables, the first sign change of the target
residual is interpolated linearly in the length: these points, nearly on the target, join the
grid, for the IPOPT path (Optimizer.grid) and the batch (BatchSearch.grid) alike."""
from __future__ import annotations

import numpy as np

from .options import ARRIVE_GAIN, ARRIVE_VIOL


def covers(sh):
    """The shapes with one target equality whose residual crosses zero along the last arc."""
    return (sh.target == "radius" or (sh.target == "orbit" and tuple(sh.orbit_keys) == ("p",))) \
        and not sh.fixed_time


def first_arrival(L, s):
    """Along the last axis (lengths L increasing), the first sign change of the residual s,
    interpolated linearly: the lengths (shape s.shape[:-1]), NaN where s never changes sign."""
    s = np.asarray(s, float)
    L = np.broadcast_to(L, s.shape)
    a, b = s[..., :-1], s[..., 1:]
    with np.errstate(invalid="ignore"):
        ch = (np.sign(a) * np.sign(b) < 0) & np.isfinite(a) & np.isfinite(b)
    j = np.argmax(ch, axis=-1)[..., None]
    s0, s1 = np.take_along_axis(a, j, -1)[..., 0], np.take_along_axis(b, j, -1)[..., 0]
    L0 = np.take_along_axis(L[..., :-1], j, -1)[..., 0]
    L1 = np.take_along_axis(L[..., 1:], j, -1)[..., 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        La = L0 + s0 / (s0 - s1) * (L1 - L0)
    return np.where(ch.any(axis=-1), La, np.nan)


def arrival_columns(cols, s, il):
    """Grid columns (one per free variable, broadcastable to s.shape = (..., n_len), the last
    arc's length, index il, along the last axis) and the target residual s on the grid -> the
    columns of the first-arrival points, shape s.shape[:-1] + (1,) (NaN length: no arrival)."""
    shape = s.shape
    out = [np.broadcast_to(c, shape)[..., :1] for c in cols]
    out[il] = first_arrival(np.broadcast_to(cols[il], shape), s)[..., None]
    return out


E_APSIS = 0.02        # osculating eccentricity from which a grid line is searched for apsis arrivals ...
APSIS_SWING = 0.4     # ... when its radial swing e p exceeds this fraction of p's growth per revolution
                      # (the radius benchmark's spirals: at most 0.39; the seed-16 audit's r50 needs 0.42)
APSIS_PASSES = 4      # apsis passages tried, from 1.5 revolutions before the first grid length that reaches
APSIS_BISECT = 10     # bisections of the half revolution before the reaching apsis (2^-10 of pi: a start)


def apsis_columns(evaluate, cols, s, ends, il):
    """Radius targets: the arrivals at an apsis passage, which the grid's lengths step over on
    an eccentric orbit (the target is crossed for a short time around the apoapsis of an outward
    arc, the periapsis of an inward one, at the first passages that reach it: an eccentric start
    with e free reached r 1.569 at 559 days by the analytic model and the judge, the grid's first
    arrivals only at 968 days, measured). Per grid line: the first length at which the osculating
    apsis (k (1 -+ e) from the end state u, du, k: e cos theta = u/k - 1, e sin theta = -du'/k)
    reaches the target; from 1.5 revolutions before it (the osculating apsis varies along a
    revolution), the next passages of that apsis (phi advancing by the angle to it; the length by
    dphi / (dphi/dL), read off the line) until one is beyond the target, at most APSIS_PASSES;
    then bisection on the residual's sign over the half revolution before it. Returns the columns
    of these points (lead + (n_other, 1); NaN length where a line has none), or None when no line
    needs the search (E_APSIS, APSIS_SWING). The target radius is read off the residual s = u rf - 1
    (model.constraints' radius equality), which the apsis's u is put into too."""
    u, du, k, phi = ends
    shape = s.shape
    L = np.broadcast_to(cols[il], shape)
    with np.errstate(all="ignore"):
        ec, es = u / k - 1.0, -du / k
        e = np.hypot(ec, es)
        s0 = s[..., :1]
        inward = s0 < 0.0                                       # u rf - 1 < 0: the target inside
        u_aps = np.where(inward, k * (1.0 + e), k * (1.0 - e))
        rf_u = (s + 1.0) / u                                    # rf, from the residual u rf - 1
        reach = ((u_aps * rf_u - 1.0) * s0 <= 0.0) & np.isfinite(u_aps) & (e >= E_APSIS)
    has = reach.any(axis=-1)
    if not has.any():
        return None
    j0 = np.argmax(reach, axis=-1)[..., None]
    with np.errstate(all="ignore"):
        jd = np.minimum(j0, shape[-1] - 2)
        rate = np.take_along_axis(np.diff(phi, axis=-1) / np.diff(L, axis=-1), jd, -1)[..., 0]
        # the passages matter where the radial swing e p outgrows the semi-latus rectum's growth per
        # revolution (a spiral from a near-circular start crosses over whole turns: none searched)
        grow = np.abs(np.take_along_axis(np.diff(1.0 / k, axis=-1) / np.diff(L, axis=-1), jd, -1)[..., 0]) \
            * 2 * np.pi / rate
        swing = np.take_along_axis(e / k, j0, -1)[..., 0]
        has &= swing > APSIS_SWING * grow
    if not has.any():
        return None
    # the search runs on the selected lines only, as points of their own (cases: each point's case
    # on the batch's lead axis, for its parameters)
    lead = shape[:-1]
    flat = np.flatnonzero(has)
    cases = np.unravel_index(flat, lead)[0] if len(lead) > 1 else None
    pick = lambda a: np.broadcast_to(a, lead).reshape(-1)[flat]
    sub = [pick(np.broadcast_to(c, shape)[..., 0]) for c in cols]
    rate, inward_s, s_in = pick(rate), pick(inward[..., 0]), pick(s0[..., 0])
    L0, l_max = pick(L[..., 0]), pick(L[..., -1])
    Lp = np.maximum(pick(np.take_along_axis(L, j0, -1)[..., 0]) - 3 * np.pi / rate, 1e-3 * L0)
    m = len(flat)

    def at(Lx, **kw):
        c = list(sub)
        c[il] = Lx
        return evaluate([a[:, None] for a in c], (m, 1), cases=cases, **kw)

    # from 1.5 revolutions before the first grid length that reaches (the osculating apsis varies
    # along a revolution: f76's first arrival lies before the first grid point whose apsis reaches
    # the target), or the arc's start
    up, dup, kp = (a[:, 0] for a in at(Lp, ends=True)[-1][:3])
    with np.errstate(all="ignore"):
        th = np.arctan2(-dup / kp, up / kp - 1.0)
        Lc = Lp + np.mod(np.where(inward_s, 0.0, np.pi) - th, 2 * np.pi) / rate

    def beyond(Lx):
        r = at(Lx, signed=True)[-1][:, 0]
        with np.errstate(invalid="ignore"):
            return r * s_in <= 0.0

    got = np.zeros(m, bool)
    for _ in range(APSIS_PASSES):
        live = ~got & (Lc <= l_max)
        if not live.any():
            break
        b = beyond(np.where(live, Lc, L0))
        got |= live & b
        Lc = np.where(live & ~b, Lc + 2 * np.pi / rate, Lc)
    got &= Lc <= l_max
    if not got.any():
        return None
    lo, hi = np.maximum(Lc - np.pi / rate, 1e-3 * L0), Lc.copy()
    for _ in range(APSIS_BISECT):
        mid = 0.5 * (lo + hi)
        b = beyond(np.where(got, mid, L0))
        hi, lo = np.where(b, mid, hi), np.where(b, lo, mid)
    out = [np.broadcast_to(c, shape)[..., :1] for c in cols]
    length = np.full(int(np.prod(lead)), np.nan)
    length[flat] = np.where(got, hi, np.nan)
    out[il] = length.reshape(lead + (1,))
    return out


def with_extra(X, obj, viol, extra):
    """The grid's (X, objective, violation) with join's extra points (if any) appended."""
    for Xe, oe, ve in extra:
        X, obj, viol = (np.concatenate([a, b], axis=-2 if a.ndim == X.ndim else -1)
                        for a, b in ((X, Xe), (obj, oe), (viol, ve)))
    return X, obj, viol


def join(evaluate, cols, res, il, lead, **kw):
    """The grid's (X, objective, violation) with its first arrivals appended after the grid's
    points. cols: the grid's columns (broadcastable to lead + (n_other, n_len)); res: evaluate's
    outputs on it with signed=True and ends=True (objective, violation, residual, end states);
    evaluate(cols, shape, signed=, ends=): the Optimizer's numpy evaluation. Returns X (lead +
    (points, nx)), objective and violation (lead + (points,)). With apsis=True (radius targets)
    and a list extra=, the apsis arrivals of the eccentric lines (apsis_columns) are appended to
    it as (X, objective, violation), not to the grid: the start rule's choice is the grid's own,
    and they are more starts only where they promise an earlier arrival."""
    s, ends = res[2], res[3]
    ac = arrival_columns(cols, s, il)
    oa, va = evaluate(ac, s.shape[:-1] + (1,))
    extra = kw.get("extra")
    if kw.get("apsis") and extra is not None:
        pc = apsis_columns(evaluate, cols, s, ends, il)
        if pc is not None:           # kept apart: more starts where they promise better (better_start)
            op, vp = evaluate(pc, s.shape[:-1] + (1,))
            extra.append((np.stack([np.broadcast_to(c, s.shape[:-1] + (1,)).reshape(lead + (-1,)) for c in pc],
                                   axis=-1), op.reshape(lead + (-1,)), vp.reshape(lead + (-1,))))

    def points(cs, shape):
        return np.stack([np.broadcast_to(c, shape).reshape(lead + (-1,)) for c in cs], axis=-1)

    def cat(a, b):
        return np.concatenate([a.reshape(lead + (-1,)), b.reshape(lead + (-1,))], axis=-1)

    X = np.concatenate([points(cols, s.shape), points(ac, s.shape[:-1] + (1,))], axis=-2)
    return X, cat(res[0], oa), cat(res[1], va)


def better_start(sh, X, t_grid, viol, t_opt, tried=()):
    """The grid point to start once more from, or None: a min_time radius / orbit-p target whose
    optimum found (time t_opt) is later than a grid point on the target (violation <= ARRIVE_VIOL,
    its first and apsis arrivals included) by more than ARRIVE_GAIN of it -- the earliest such
    point, if it is not among the starts tried. t_grid and t_opt: times in the same units.

    The start rule (lowest objective within 0.05 of the least violation) can pick a short arc off
    the target, from which the solve converges to a later arrival: an eccentric start with e free
    ended at 1406.6 days where the grid's arrivals and the judge give 559 days (measured).
    ARRIVE_GAIN is 5 %: a spiral's grid point 1 % short of the radius is 2-3 % early, and a 2 %
    gain sent many of the radius benchmark's optima to a second Newton that found nothing better
    (+1.1 ms per case, measured)."""
    if sh.objective != "min_time" or not covers(sh) or not np.isfinite(t_opt):
        return None
    with np.errstate(invalid="ignore"):
        good = (viol <= ARRIVE_VIOL) & (t_grid > 0) & (t_grid < (1.0 - ARRIVE_GAIN) * t_opt)
    if not good.any():
        return None
    x0 = X[int(np.argmin(np.where(good, t_grid, np.inf)))]
    if any(np.max(np.abs(x0 - s)) <= 1e-9 for s in tried):
        return None
    return x0
