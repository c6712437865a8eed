"""Central differences: the one implementation of the derivatives astral takes numerically (the
planets' ephemeris velocities, the maps from a refine's variables to the judge's inputs, the
refine's fallback Jacobians where the judge has no sensitivities)."""
from __future__ import annotations

import numpy as np


def central_difference(fun, x, h):
    """(fun(x + h) - fun(x - h)) / (2 h): the derivative at a scalar x of fun (array values)."""
    return (np.asarray(fun(x + h)) - np.asarray(fun(x - h))) / (2 * h)


def central_jacobian(fun, x, h):
    """d fun / dx (n_out, n_x) by central differences of step h (a number, or one per variable),
    each column divided by the step as represented, x[i] + h_i - (x[i] - h_i), not by 2 h_i."""
    x = np.asarray(x, float)
    hs = np.broadcast_to(np.asarray(h, float), x.shape)
    cols = []
    for i in range(len(x)):
        xp, xm = x.copy(), x.copy()
        xp[i] += hs[i]
        xm[i] -= hs[i]
        cols.append((np.atleast_1d(np.asarray(fun(xp), float)) - np.atleast_1d(np.asarray(fun(xm), float)))
                    / (xp[i] - xm[i]))
    return np.stack(cols, axis=1)
