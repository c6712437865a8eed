"""The semi methods' harmonic tier inside the search: fewer harmonics where the orbit allows it.

The semi / semi3 periodic parts (w1, v1, w2, v2 of analytic.semi) are series in
z = rho exp(i theta), rho = e / (1 + sqrt(1 - e^2)), truncated at HARMONICS = 32 harmonics for
the tables' whole domain e <= 0.9; the m-th term is of order rho^m, so at the eccentricities of
most launches and transfers the high harmonics are far below the rounding. They are evaluated
only at the thrust arcs' ends (the start's mean elements and the end's osculating state; the slow
flow in between uses the rates, which do not depend on the harmonics), yet they are 61 % of the
semi3 NLP's expression graph (the Mars flyby's objective: 139518 SX instructions with 32
harmonics, 86518 with 12, 54k extrapolated to none; measured).

So the search runs on the model with HARMONICS_FAST harmonics (semi_tables.truncated: the full
tables' rows of |m| <= HARMONICS_FAST, bit for bit the rows a build with that many makes), and
every optimum it returns is certified against the full model: `end_gap`, the largest relative
difference of the end state (u, du, k, t, and psi, dpsi in 3-D) between the two at the optimum.
A row whose gap is above TIER_TOL is solved again on the full model (Optimizer.solve), so a
row's numbers are the full model's to TIER_TOL whatever the orbit.

Measured truncation error of the periodic parts (max abs over 20000 random points with e up to
the value, order 3; tests/test_semi_tiers.py bounds it):
    alpha 1.4, 16 harmonics: 1.8e-15 (e <= 0.2), 2.4e-12 (0.3), 4.3e-10 (0.4), 5.5e-08 (0.5)
    alpha 0,   16 harmonics: 1.0e-11 (e <= 0.2), 5.0e-09 (0.3), 1.9e-07 (0.4)
The periodic parts enter the state times eps, so TIER_TOL = 1e-10 in the end state is at most
1e-6 of semi3's own error in r (about 120 eps^3, 1.2e-7 at eps = 0.001) over the eps range the
validity check accepts, and below the batch's finite-difference floor (optimize.fdiff).
"""
from __future__ import annotations

import numpy as np

from .model import endpoint, quantities
from .options import HARMONICS_FAST, TIER_TOL
from .shape import fast_harmonics

__all__ = ["GAP_KEY", "HARMONICS_FAST", "TIER_TOL", "certified", "end_gap", "fast_harmonics", "full", "is_fast"]
GAP_KEY = "_tier_gap"      # the row key (internal, removed before a row leaves the optimizer)


def is_fast(sh):
    """Whether the Shape is searched on the fast tier (semi, semi3 with fewer harmonics)."""
    return 0 < sh.harmonics


def full(sh):
    """The same Shape on the full tables."""
    return sh._replace(harmonics=0)


def end_gap(sh, X, P):
    """(n,) largest relative end-state difference between the fast-tier model of Shape sh and
    the full one at the decision vectors X (n, nx) with parameters P (n, np), one numpy
    evaluation of each for all n: |du|, |du|, |dk| over max(|u|, |k|, 1), |dt| over max(|t|, 1),
    in 3-D also |dpsi|, |ddpsi|. NaN where either model is undefined (not certified)."""
    X, P = np.atleast_2d(np.asarray(X, float)), np.atleast_2d(np.asarray(P, float))
    with np.errstate(all="ignore"):
        q = quantities(sh, [X[:, i] for i in range(X.shape[1])], list(P.T))
        a, b = endpoint(sh, dict(q)), endpoint(full(sh), dict(q))
        scale = np.maximum(np.maximum(np.abs(b["u"]), np.abs(b["k"])), 1.0)
        gap = np.maximum.reduce([np.abs(a[k] - b[k]) / scale for k in ("u", "du", "k")] +
                                [np.abs(a["t"] - b["t"]) / np.maximum(np.abs(b["t"]), 1.0)] +
                                [np.abs(a[k] - b[k]) for k in ("psi", "dpsi") if k in b])
    return np.broadcast_to(np.where(np.isfinite(gap), gap, np.nan), (len(X),)).astype(float)


def certified(row):
    """Whether a row of the fast tier stands (its gap at most TIER_TOL, or no optimum to check);
    the row's internal gap key is removed."""
    gap = row.pop(GAP_KEY, None)
    return gap is None or bool(gap <= TIER_TOL)
