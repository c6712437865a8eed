"""Derivatives of a planet refine's shot from the judge's sensitivities (planar and 3-D flybys).

The planar refine (PlanetTargets._refine_body) shoots z = x / s -> the numeric end state ->
the residuals of the Cartesian match with the planet at departure + t (and t / t_t - 1 with a
fixed time). Their derivatives with respect to x chain three parts:

* d(end state) / d(the Problem's inputs): heyoka's variational equations
  (astral.propagate.taylor_var.end_state_jac);
* d(the Problem's inputs) / dx: exact, CasADi's derivatives of the same closed forms
  (model.judge_inputs: the launch state from vinf and its angle, direction cosines, arc lengths
  in phi; Optimizer.input_jac). Measured against the central differences that served before
  (shooting.input_jacobian, step (|x| + 1) 1e-6): 1.5e-10 apart (5e-12 of the largest entry),
  0.05 against 0.17 ms a call; the 3-D refine keeps the differences (threed.shot_jac_3d);
* d(residuals) / d(end state): closed form, the planet's motion from central differences of its
  ephemeris positions (shooting.time_rate, step PLANET_H_DAYS: truncation ~(n h)^2 / 6 ~ 1e-9, rounding ~1e-12 of the
  velocity) -- not plan94's own velocity, which is off its positions' derivative by up to 3.6 m/s
  (5e-5 relative for Mars; PlanetTargets.set_conic).

The 3-D refine the same way on the exact 3-D judge, rendezvous included: threed.shot_jac_3d.

A rendezvous adds the velocity match (v_r, v_t against the planet's, whose change in time is
differenced too). Spacecraft models and the scipy judge (numeric.integrator: scipy) are not
covered: their refines take differences of the shot, as before."""
from __future__ import annotations

import math

import numpy as np

from ..constants import days_from_t
from ..propagate import judge
from ..propagate.taylor_var import covers, end_state_jac
from .shooting import time_rate
from .threed import target_polar_in


def planar_shot_jac(opt, xx, val, scn):
    """(d residuals / dxx (n_res, nx), d t / dxx (nx,)) of PlanetTargets._shoot at xx for a planar
    flyby or rendezvous (with or without a fixed time), or None where not covered (module doc) or
    the propagation does not reach its end."""
    sh = opt.shape
    if judge(opt.settings) != "heyoka":          # a scipy judge: its own differences
        return None
    pr = opt.problem_at(xx, val, scn)
    if not covers(pr):
        return None
    got = end_state_jac(pr, opt.settings)
    if got is None:
        return None
    (u, du, k, t, phi), Jp = got
    E = Jp @ opt.input_jac(xx, val)                 # d (u, du, k, t, phi) / dxx
    jd = val["jd_dep"] + float(days_from_t(t, val["r0_au"]))

    def planet(j):         # the planet's (x, y) [r0] in the departure frame's plane, and (v_r, v_t) [speed unit]
        tp = target_polar_in(val, j)
        rp, php = float(tp.r_au) / val["r0_au"], float(tp.phi)
        return np.array([rp * math.cos(php), rp * math.sin(php),
                         float(tp.vr_kms) / val["V_kms"], float(tp.vt_kms) / val["V_kms"]])
    dp = time_rate(planet, jd, val["r0_au"])       # d / dt [per time unit]
    c, s = math.cos(phi), math.sin(phi)
    r = 1.0 / u
    # res = (r cos phi - X_p(t), r sin phi - Y_p(t))
    D = np.array([[-c * r * r, 0.0, 0.0, -dp[0], -r * s],
                  [-s * r * r, 0.0, 0.0, -dp[1], r * c]])
    if sh.mode == "rendezvous":                    # + (v_r - v_rp(t), v_t - v_tp(t)), v_r = -du/sqrt k, v_t = u/sqrt k
        sk = math.sqrt(k)
        D = np.vstack([D, [[0.0, -1.0 / sk, 0.5 * du / (k * sk), -dp[2], 0.0],
                           [1.0 / sk, 0.0, -0.5 * u / (k * sk), -dp[3], 0.0]]])
    if sh.fixed_time:
        D = np.vstack([D, [0.0, 0.0, 0.0, 1.0 / val["t_t"], 0.0]])
    return D @ E, E[3]

