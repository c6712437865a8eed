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


def join(evaluate, cols, res, il, lead, **kw):
    """The grid's (X, objective, violation) with its first arrivals appended after the grid's
    points. cols: the grid's columns (broadcastable to lead + (n_other, n_len)); res: evaluate's
    outputs on it with signed=True (objective, violation, residual); evaluate(cols, shape): the
    Optimizer's numpy evaluation. Returns X (lead + (points, nx)), objective and violation
    (lead + (points,))."""
    s = res[-1]
    ac = arrival_columns(cols, s, il)
    oa, va = evaluate(ac, s.shape[:-1] + (1,))

    def points(cs, shape):
        return np.stack([np.broadcast_to(c, shape).reshape(lead + (-1,)) for c in cs], axis=-1)

    def cat(a, b):
        return np.concatenate([a.reshape(lead + (-1,)), b.reshape(lead + (-1,))], axis=-1)

    X = np.concatenate([points(cols, s.shape), points(ac, s.shape[:-1] + (1,))], axis=-2)
    return X, cat(res[0], oa), cat(res[1], va)
