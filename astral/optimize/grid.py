"""The Optimizer's initial-guess grid: the numpy path of the NLP's own model (optimize.model)
evaluated on a grid over the free variables' box, all points in one call."""
from __future__ import annotations

import numpy as np

from ..core.kepler import coast_angle
from . import arrivals
from .model import constraints, endpoint, objective, planet_at, quantities
from .options import GRID_MAX


AXIS_POINTS = {"eps": 9, "e0": 4, "f0": 5, "w0": 8, "vinf": 4, "vang": 5}   # grid points of a free
AXIS_DEFAULT = 9                                                             # variable's axis (else 9)


def grid_plan(sh, n_len=31, dense_lengths=False):
    """Per free variable, its grid axis as (points, stride): np.linspace over its bounds with that
    many points, every stride-th kept; the last arc's length n_len points over 0.02 .. 1 of its
    bounds (length_axis; one point, the fixed time's coast, when the shape's time is fixed and it
    ends in a coast); a 3-D start's out-of-plane angles one point (planar starts). Past GRID_MAX
    points the largest axis other than the last arc's length is halved (dense_lengths: the other
    arcs' lengths count half), while it has more than 3 points. Optimizer.grid's and the
    batch's axes (BatchSearch.grid: the same to the bit)."""
    last = f"len{len(sh.arcs) - 1}"
    timed = sh.fixed_time and sh.arcs[-1] == "coast"
    plan = [[(1 if timed else n_len) if key == last else
             1 if sh.frame3d and (key.startswith("gamma") or key == "vdec") else
             AXIS_POINTS.get(key, AXIS_DEFAULT), 1] for key in sh.free]
    kept = lambda a: len(range(0, a[0], a[1]))
    while np.prod([kept(a) for a in plan]) > GRID_MAX:
        w = [kept(a) * (0.5 if dense_lengths and k.startswith("len") else 1.0) if k != last and kept(a) > 3
             else 0.0 for a, k in zip(plan, sh.free)]      # axes of 3 points or fewer stay whole
        j = int(np.argmax(w))
        if w[j] == 0.0:
            break
        plan[j][1] *= 2
    return [tuple(a) for a in plan]


def length_axis(lo, hi, n):
    """The last arc's grid lengths: n points over 0.02 .. 1 of [lo, hi] (lo, hi broadcast: the
    points on a new last axis)."""
    return lo + (hi - lo) * np.linspace(0.02, 1.0, n)


class GridGuess:
    """Optimizer methods: the grid over the box, its fixed-time rules, and the numpy evaluation."""

    def grid(self, val, bounds, n_len=31, with_n=False, dense_lengths=False, extra=None):
        """Vectorized grid over the free variables (numpy path of the same model, all points in
        one call; the last arc's length is the 'points' axis, so the slow solution is integrated
        once per combination of the other variables): (X (N, nx), objective (N,), violation (N,)).
        The axes: grid_plan's (past GRID_MAX points the largest axis is halved, the last arc's
        length never; dense_lengths: the other arcs' lengths count half); extra: a list that gets
        a radius target's apsis arrivals (arrivals.join)."""
        sh = self.shape
        last = f"len{len(sh.arcs) - 1}"
        timed = sh.fixed_time and sh.arcs[-1] == "coast"     # the last coast's length follows from the time
        axes = []
        for key, (points, stride) in zip(sh.free, grid_plan(sh, n_len, dense_lengths)):
            lo, hi = bounds[key]
            if key == last:
                axes.append(np.zeros(1) if timed else length_axis(lo, hi, n_len))
            elif points == 1:
                axes.append(np.array([min(max(0.0, lo), hi)]))       # 3-D: planar starts, IPOPT tilts
            else:
                axes.append(np.linspace(lo, hi, points)[::stride])
        il = sh.free.index(last)
        others = [a for k, a in zip(sh.free, axes) if k != last]
        mesh = np.meshgrid(*others, indexing="ij") if others else []
        cols = [m.ravel()[:, None] for m in mesh]
        no = cols[0].shape[0] if cols else 1
        cols.insert(il, axes[il][None, :])
        if timed:             # the thrust arcs' slow lengths within what the time allows, the coast on it
            self._thrust_within_time(cols, val, bounds)
            cols[il] = self._coast_for_time(cols, val, il, (no, 1), bounds[last])
        one = arrivals.covers(sh) and not with_n
        res = self.evaluate(cols, val, (no, len(axes[il])), with_n=with_n, signed=one, ends=one, along=not timed)
        if one:                                   # the first arrivals join the grid
            return arrivals.join(lambda c, shape, cases=None, **kw: self.evaluate(c, val, shape, **kw), cols, res, il, (),
                                 apsis=sh.target == "radius", extra=extra)
        X = np.stack([np.broadcast_to(c, (no, len(axes[il]))).ravel() for c in cols], axis=1)
        return (X,) + tuple(r.ravel() for r in res)

    def _thrust_within_time(self, cols, val, bounds):
        """A fixed time: the grid's thrust-arc slow lengths L = eps phi are spread over
        [lo, min(hi, eps phi_T)] (at each grid eps when eps is free) instead of the box's [lo, hi],
        phi_T the largest angle the time allows (t_t at the mean motion of the smallest radius:
        the departure's or the planet's perihelion, 10 % over): at eps = 1e-5 a slow length of 0.68
        would be 68 000 rad, and 70 % of a 700-day cell's grid lasted longer than its time."""
        sh = self.shape
        eps = np.exp(cols[sh.free.index("eps")]) if "eps" in sh.free else val["eps"]
        r_min = min(val["r_d"], val["pa"] * (1.0 - val["pe"])) if sh.target == "body" else \
            min(val.get("rf", 1.0), 1.0 / max(val["f0"] * (1.0 + val["e0"]), 1e-9))
        phi_t = 1.1 * val["t_t"] / r_min ** 1.5
        for i, kind in enumerate(sh.arcs[:-1]):
            key = f"len{i}"
            if kind == "thrust" and key in sh.free:
                j = sh.free.index(key)
                lo, hi = bounds[key]
                frac = (cols[j] - lo) / (hi - lo) if hi > lo else 0.0 * cols[j]
                cols[j] = lo + frac * (np.clip(eps * phi_t, lo, hi) - lo)

    def _coast_for_time(self, cols, val, il, shape, box_len):
        """A fixed time of flight ending in a coast: per grid point, the coast angle that ends the
        trajectory at the fixed time (core.kepler.coast_angle from the state and time where the
        coast starts), clipped to its bounds (the violation then shows the time missed); NaN where
        the earlier arcs already last longer. So every grid point meets the time (the grid needs
        no axis of coast lengths) and the other variables get the points (a 700-day porkchop cell
        had 2-3 values per variable beside 68 coast lengths)."""
        sh = self.shape
        pv = self.param_vector(val)
        c0 = list(cols)
        c0[il] = np.zeros(shape)
        with np.errstate(all="ignore"):
            z = endpoint(sh, quantities(sh, c0, list(pv)))     # the last coast of length 0: its start
            L = coast_angle(z["u"], z["du"], z["k"], val["t_t"] - z["t"])
        return np.broadcast_to(np.clip(L, *box_len), shape)

    def evaluate(self, cols, val, shape=None, with_n=False, pv=None, signed=False, ends=False, along=False):
        """numpy path: objective and scaled constraint violation at decision vectors given as
        broadcastable columns (one per free variable) or an (N, nx) array. Body targets: the
        planet's revolution offset N is the nearest one per point (returned with with_n).
        pv: the parameter vector (default param_vector(val)); rows of arrays evaluate many cases.
        signed: the first constraint's value (the target residual) is returned last too;
        ends: then also the end states (u, du, k, phi), each of the shape; along: the last axis of
        the columns is the last arc's length (model.endpoint's along: the grids)."""
        sh = self.shape
        if isinstance(cols, np.ndarray):
            shape = (len(cols),)
            cols = [cols[:, i] for i in range(cols.shape[1])]
        pv = self.param_vector(val) if pv is None else pv
        with np.errstate(all="ignore"):
            q = quantities(sh, cols, list(pv))
            z = endpoint(sh, q, along=along)
            if sh.target == "body":
                N = np.broadcast_to(np.round((z["lon"] - planet_at(q, z["t"])[1]) / (2 * np.pi)), shape)
                q["pN"] = 2 * np.pi * N
            cons = constraints(sh, q, z)
            obj = np.broadcast_to(objective(sh, q, z), shape).astype(float)
            viol = np.zeros(shape)
            for g, lo, hi in cons:
                g = np.broadcast_to(g, shape)
                viol = np.maximum(viol, np.maximum(lo - g, 0.0) + np.maximum(g - hi, 0.0))
        bad = ~np.isfinite(obj) | ~np.isfinite(viol)
        out = (np.where(bad, np.inf, obj), np.where(bad, np.inf, viol))
        if with_n:
            out += (np.where(bad, 0.0, N) if sh.target == "body" else np.zeros(shape),)
        if signed:
            out += (np.broadcast_to(cons[0][0], shape).astype(float),)
        if ends:
            out += (tuple(np.broadcast_to(z[k], shape).astype(float) for k in ("u", "du", "k", "phi")),)
        return out

