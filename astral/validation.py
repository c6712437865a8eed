"""Accuracy of the analytic methods against the numeric propagator, at fixed slow time.

`convergence(...)` measures the max relative error in r (and the error in t at the end)
of a method over a range of eps with the slow time eps*phi_end held fixed, and fits the
order (least-squares slope of log error vs log eps): the thesis's claims made
measurable (first approximation O(eps), second O(eps^2) for e0 = O(eps)).
"""
import math

import numpy as np

from .propagate import propagate as numeric_propagate
from .core.elements import state_from_elements
from .problem import Direction, State, single_arc


def fitted_order(eps, err):
    """Least-squares slope of log(err) against log(eps)."""
    return float(np.polyfit(np.log(eps), np.log(err), 1)[0])


def convergence(method, alpha, angle_deg, e0=0.0, omega0_deg=0.0, eps_list=(0.0025, 0.005, 0.01),
                phit_end=0.25, f0=1.0, e0_over_eps=None, pts_per_rev=64):
    """Errors of `method` vs numeric for each eps at fixed slow time phit_end.

    e0_over_eps: if given, e0 = e0_over_eps * eps (the second approximation's domain).
    Returns dict(eps, err_r, err_t, order_r, order_t)."""
    from . import analytic
    d = Direction.from_angles(angle_deg)
    err_r, err_t = [], []
    for eps in eps_list:
        e = e0_over_eps * eps if e0_over_eps is not None else e0
        u0, du0, k0 = state_from_elements(f0, e, math.radians(omega0_deg))
        phi_end = phit_end / eps
        prob = single_arc(alpha, eps, d, State(float(u0), float(du0), float(k0)), phi_end)
        n = int(max(50, pts_per_rev * phi_end / (2 * math.pi)))
        truth = numeric_propagate(prob, points=n)
        ana = analytic.propagate(prob, phi=truth.phi, method=method)
        m = min(len(ana.phi), len(truth.phi))
        err_r.append(float(np.max(np.abs(ana.r[:m] - truth.r[:m]) / truth.r[:m])))
        err_t.append(float(abs(ana.t[m - 1] - truth.t[m - 1])))
    eps = np.asarray(eps_list, float)
    return {"eps": list(eps_list), "err_r": err_r, "err_t": err_t,
            "order_r": fitted_order(eps, err_r), "order_t": fitted_order(eps, np.maximum(err_t, 1e-300))}
