"""Derivatives of a planar planet refine's shot from the judge's sensitivities.

The planar refine (PlanetTargets._refine_body) shoots z = x / s -> the numeric end state ->
the residuals of the Cartesian match with the planet at departure + t (and t / t_t - 1 with a
fixed time). Their derivatives with respect to x chain three parts:

* d(end state) / d(the Problem's inputs): heyoka's variational equations
  (astral.propagate.taylor_var.end_state_jac);
* d(the Problem's inputs) / dx: central differences of the cheap map x -> problem_at(x)
  (launch state from vinf and its angle, direction cosines, arc lengths in phi: closed forms,
  no propagation; step STEP (|x| + 1), good to ~1e-11 relative);
* d(residuals) / d(end state): closed form, the planet's motion from central differences of its
  ephemeris positions (step PLANET_H_DAYS: truncation ~(n h)^2 / 6 ~ 1e-9, rounding ~1e-12 of the
  velocity) -- not plan94's own velocity, which is off its positions' derivative by up to 3.6 m/s
  (5e-5 relative for Mars; PlanetTargets.set_conic).

Rendezvous targets (velocity residuals), spacecraft models, 3-D targets and the scipy judge
(numeric.integrator: scipy) are not covered: their refines take differences of the shot, as before."""
from __future__ import annotations

import math

import numpy as np

from ..constants import days_from_t
from ..propagate import judge
from ..propagate.taylor_var import covers, end_state_jac, problem_inputs
from .threed import target_polar_in

STEP = 1e-6          # the differences' step of x -> problem_at(x), times (|x_i| + 1)
PLANET_H_DAYS = 0.01  # the differences' step of the planet's ephemeris positions (days)


def input_jacobian(problem_of, x, step=STEP):
    """d problem_inputs(problem_of(x)) / dx by central differences (m, nx)."""
    x = np.asarray(x, float)
    cols = []
    for i in range(len(x)):
        h = step * (abs(x[i]) + 1.0)
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        cols.append((problem_inputs(problem_of(xp)) - problem_inputs(problem_of(xm))) / (xp[i] - xm[i]))
    return np.stack(cols, axis=1)


def planar_shot_jac(opt, xx, val, scn):
    """(d residuals / dxx (n_res, nx), d t / dxx (nx,)) of PlanetTargets._shoot at xx for a planar
    flyby (with or without a fixed time), or None where not covered (module doc) or the
    propagation does not reach its end."""
    sh = opt.shape
    if sh.mode == "rendezvous" or judge(opt.settings) != "heyoka":     # a scipy judge: its own differences
        return None
    pr = opt.problem_at(xx, val, scn)
    if not covers(pr):
        return None
    got = end_state_jac(pr, opt.settings)
    if got is None:
        return None
    (u, _du, _k, t, phi), Jp = got
    E = Jp @ input_jacobian(lambda x: opt.problem_at(x, val, scn), xx)   # d (u, du, k, t, phi) / dxx
    jd = val["jd_dep"] + float(days_from_t(t, val["r0_au"]))

    def planet(j):                                 # the planet's (x, y) [r0] in the departure frame's plane
        tp = target_polar_in(val, j)
        rp, php = float(tp.r_au) / val["r0_au"], float(tp.phi)
        return np.array([rp * math.cos(php), rp * math.sin(php)])
    vp = (planet(jd + PLANET_H_DAYS) - planet(jd - PLANET_H_DAYS)) / (2 * PLANET_H_DAYS) \
        * float(days_from_t(1.0, val["r0_au"]))    # d (x, y) / dt [r0 per time unit]
    c, s = math.cos(phi), math.sin(phi)
    r = 1.0 / u
    # res = (r cos phi - X_p(t), r sin phi - Y_p(t))
    D = np.array([[-c * r * r, 0.0, 0.0, -vp[0], -r * s],
                  [-s * r * r, 0.0, 0.0, -vp[1], r * c]])
    if sh.fixed_time:
        D = np.vstack([D, [0.0, 0.0, 0.0, 1.0 / val["t_t"], 0.0]])
    return D @ E, E[3]
