"""The batched Newton-SQP's derivatives by finite differences of the numpy model.

The NLP's f (objective) and g (scaled constraints) are one formula (optimize.model) for numpy and
CasADi. Evaluated by CasADi's virtual machine, the semi3 radius shape's KKT function (f, g, their
derivatives and the Lagrangian's Hessian: 1.1M SX instructions) costs about 5 ms per case; the
numpy model costs about 6 us per point on a few thousand points plus ~3.5 ms per call (the radius
shape on its coarse slow steps; 5 ms and 8 us on 6 steps; measured 2026-12-25), so the
stencil of a case's derivatives (1 + 4 nx + nx (nx - 1) points, all cases and points in one
numpy call) costs a fraction of one CasADi evaluation (benchmarks/reports/search.md). Compiling
the CasADi functions to C instead takes 48 s (-O0) to 6 min (-O1) per shape (measured).

Steps h_i = rel s_i, s_i the variable's scale (model_scales: eps for a thrust arc's slow length,
1 / (1 + phi) for log eps, 1 otherwise), rel = FD_REL = 1e-3 in `kkt`, FD_REL_GJ = 1e-6 in `gj`:
* gradient of f and Jacobian of g in `kkt`: fourth-order central differences (x +- h, x +- 2h),
  measured 2e-11..2e-10 of the largest entry (tests/test_fdiff.py) -- the stationary point the
  SQP converges to moves by that much (the optima agree with the CasADi path's to 5e-12 and
  with IPOPT's to 1e-8, tests/test_batch.py);
* Hessian of the Lagrangian: second central differences on the diagonal, the mixed terms from
  x +- (h_i e_i + h_j e_j), measured 3e-6..8e-5: it shapes the steps (and the inertia test), not
  the point they converge to;
* `gj` / `fgj` (the projection's steps onto the constraints): forward differences, 2e-7..5e-7
  -- the projection iterates on the exact g, to VIOL_TOL.
Every value is computed from the case's own inputs only (the numpy kernels are elementwise over
points, analytic.semi_lookup.combine included), so a case's numbers do not depend on its batch."""
from __future__ import annotations

import numpy as np

from .model import _param_keys, constraints, endpoint, objective, quantities

FD_REL = 1e-3          # kkt's finite-difference step, times the variable's scale (module doc)
FD_REL_GJ = 1e-6       # gj's (forward differences)


def model_fg(sh):
    """(X (n, nx), P (n, np)) -> f (n,), g (n, ng): the NLP's objective and constraints by the
    numpy path of optimize.model (the SX NLP's formula)."""
    def fg(X, P):
        n = len(X)
        with np.errstate(all="ignore"):
            q = quantities(sh, [X[:, i] for i in range(X.shape[1])], list(P.T))
            z = endpoint(sh, q)
            cons = constraints(sh, q, z)
            f = np.broadcast_to(objective(sh, q, z), (n,)).astype(float)
            g = np.stack([np.broadcast_to(c[0], (n,)) for c in cons], axis=1).astype(float) if cons \
                else np.zeros((n, 0))
        return f, g
    return fg


def model_scales(sh):
    """(X, P) -> (n, nx): each free variable's length scale for the steps: eps for a thrust arc's
    length (its slow angle eps phi: the osculating radius oscillates once per 2 pi eps of it);
    1 / (1 + phi) for log eps (the thrust arcs' total angle phi moves by -phi per unit of it at
    fixed slow lengths); 1 for the others (angles and coast lengths in radians, the initial
    elements)."""
    pk = _param_keys(sh)
    thrust_len = [k.startswith("len") and sh.arcs[int(k[3:])] == "thrust" for k in sh.free]

    def scales(X, P):
        eps = np.exp(X[:, sh.free.index("eps")]) if "eps" in sh.free else P[:, pk.index("eps")]
        S = np.where(np.array(thrust_len)[None, :], eps[:, None], 1.0)
        if "eps" in sh.free:         # at fixed slow lengths L, phi = L / eps: dphi / dlog eps = -phi
            lengths = [X[:, sh.free.index(f"len{i}")] if f"len{i}" in sh.free else P[:, pk.index(f"len{i}")]
                       for i, kind in enumerate(sh.arcs) if kind == "thrust"]
            S[:, sh.free.index("eps")] = 1.0 / (1.0 + np.abs(sum(lengths)) / eps)
        return S
    return scales


class FDFunctions:
    """newton.KKTFunctions' interface (fg, gj, kkt on (n, .) arrays of cases) from a numpy
    fg(X, P) by finite differences (module doc) with steps rel scales(X, P) (gj: rel_gj). feasible: the
    objective is constant, the Hessian the identity (as KKTFunctions')."""

    # a numpy call costs ~3.5 ms whatever its size plus ~6 us per point (module doc): when few
    # cases are left, newton evaluates all step lengths of a line search in one call, up to this
    # many (cases x step lengths); the results are those of trying them one at a time (the rows
    # identical). 300 against 64: test_batch's 200 random min_epsilon cases in 714 calls against
    # 1520, 8.3-10.6 s of CPU against 10.7-14.7; its orbit and the radius benchmark's cases as
    # before (1000: 481 calls, 10.0-10.6 s)
    spec_points = 300

    def __init__(self, fg, scales, nx, ng, feasible=False, rel=FD_REL, rel_gj=FD_REL_GJ):
        self._f, self._scales, self.nx, self.ng, self.feasible = fg, scales, nx, ng, feasible
        self.rel, self.rel_gj = rel, rel_gj

    def fg(self, X, P):
        return self._f(X, P)

    def _stencil(self, X, P, offsets):
        """f, g at X + offsets (k, n, nx) -> (k, n), (k, n, ng), all k n points in one call."""
        k, n = offsets.shape[0], len(X)
        pts = (X[None] + offsets).reshape(k * n, self.nx)
        f, g = self._f(pts, np.broadcast_to(P[None], (k,) + P.shape).reshape(k * n, -1))
        return f.reshape(k, n), g.reshape(k, n, self.ng)

    def fgj(self, X, P):
        """Objective, constraints and the constraints' Jacobian (forward differences) -> (n,),
        (n, ng), (n, ng, nx): one call (the objective is the stencil's centre value)."""
        n, nx = X.shape
        h = self.rel_gj * self._scales(X, P)
        off = np.zeros((nx + 1, n, nx))
        for i in range(nx):
            off[i + 1, :, i] = h[:, i]
        f, g = self._stencil(X, P, off)
        J = (g[1:] - g[0][None]) / h.T[:, :, None]            # (nx, n, ng)
        return f[0], g[0], J.transpose(1, 2, 0)

    def gj(self, X, P):
        """Constraints and their Jacobian (forward differences) -> (n, ng), (n, ng, nx)."""
        _f, g, J = self.fgj(X, P)
        return g, J

    def kkt(self, X, P, L):
        """f, g, grad f and dg/dx (fourth-order central differences) and the Hessian of f + L.g
        (second-order: the diagonal from x +- h e_i, the mixed terms from x +- (h e_i + h e_j))."""
        n, nx = X.shape
        h = self.rel * self._scales(X, P)
        pairs = [(i, j) for i in range(nx) for j in range(i + 1, nx)]
        E = np.eye(nx)[:, None, :] * h[None]                  # (nx, n, nx): h_i e_i per case
        off = [np.zeros((1, n, nx)), E, -E, 2 * E, -2 * E]
        off += [np.stack([E[i] + E[j] for i, j in pairs]), -np.stack([E[i] + E[j] for i, j in pairs])] if pairs else []
        f, g = self._stencil(X, P, np.concatenate(off))
        lag = f + np.einsum("knc,nc->kn", g, L)             # the Lagrangian at every point
        hT = h.T                                              # (nx, n)
        s = [slice(1 + m * nx, 1 + (m + 1) * nx) for m in range(4)]          # +h, -h, +2h, -2h
        gf = ((8.0 * (f[s[0]] - f[s[1]]) - (f[s[2]] - f[s[3]])) / (12.0 * hT)).T
        J = ((8.0 * (g[s[0]] - g[s[1]]) - (g[s[2]] - g[s[3]])) / (12.0 * hT[:, :, None])).transpose(1, 2, 0)
        if self.feasible:
            return f[0], g[0], gf, J, np.broadcast_to(np.eye(nx), (n, nx, nx)).copy()
        H = np.zeros((n, nx, nx))
        lp, lm, l0 = lag[s[0]], lag[s[1]], lag[0]
        for i in range(nx):
            H[:, i, i] = (lp[i] - 2.0 * l0 + lm[i]) / (hT[i] * hT[i])
        k0 = 1 + 4 * nx
        for m, (i, j) in enumerate(pairs):                  # (L(++) - L(+i) - L(+j) + 2 L - L(-i) - L(-j) + L(--)) / 2
            d = lag[k0 + m] - lp[i] - lp[j] + 2.0 * l0 - lm[i] - lm[j] + lag[k0 + len(pairs) + m]
            H[:, i, j] = H[:, j, i] = d / (2.0 * hT[i] * hT[j])
        return f[0], g[0], gf, J, H
