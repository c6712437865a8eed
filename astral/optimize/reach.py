"""Numeric reachability of a radius or orbit-p target over the thrust angle (the judge).

For a target with one thrust arc and its angle free (free variables (beta0, len0)): a grid of
thrust angles over the bounds, each propagated numerically (astral.propagate, heyoka) with the
event stop at the target radius (orbit p: a dense phi grid, the first sign change of
k p_t - 1) up to `ext` times the largest arc the box allows; the first arrival's flight time
t(angle) is then minimized (bounded scalar search) around the three best grid angles.
Reachable when some angle arrives before max_days with its arc inside the box; reachable_ext
when it does within the extended arc (`ext` times the box's bound).

Two users: the false-infeasible audit (astral.audit, 121 angles), and the IPOPT path's
numeric certificate of an out-of-reach radius target (optimize.claims.certify_unreachable,
CERT_ANGLES angles), which then states `infeasible` without an NLP solve.
"""
from __future__ import annotations

import numpy as np

EXT = 3.0             # extended box: the arc-length bound times EXT
PHI_POINTS = 64       # orbit targets: judge points per revolution of the flight angle
T_TOL = 1e-9          # relative slack on max_days


def by_angle(opt, val, bounds, scn, settings, angles, ext=EXT):
    """(reachable, reachable_ext, best [days], where, evals, in_box) of a radius or orbit-p target
    with one thrust arc and its angle free (module doc); where: (angle, slow length) of the best
    arrival; in_box: (angle, slow length, time [days]) of the earliest arrival inside the box
    (None without one) -- (angle, slow length) are decision vectors (beta0, len0); settings: the
    judge's (its tolerances)."""
    from scipy.optimize import minimize_scalar

    from ..constants import time_unit_days
    from ..propagate import end_state, propagate
    sh = opt.shape
    if sh.free != ("beta0", "len0"):
        raise ValueError(f"the angle judge needs free (beta0, len0), not {sh.free}")
    blo, bhi = bounds["beta0"]
    llo, lhi = bounds["len0"]
    ext = ext * lhi
    tmax = val["tmax"] if sh.tmax else np.inf
    day = float(time_unit_days(scn.model.model.r0_au))
    n = [0]

    def first(beta):
        """(t, slow angle) of the first arrival at the target along the thrust arc (inf if none)."""
        n[0] += 1
        pr = opt.problem_at(np.array([beta, ext]), val, scn)
        if sh.target == "radius":
            pr = pr.with_(stop_radius=float(val["rf"]))
            u, _du, _k, t, _p, _d, phi, status = end_state(pr, settings=settings)
            return (t, phi * val["eps"]) if status == "stop_radius" else (np.inf, np.inf)
        npt = max(64, int(PHI_POINTS * pr.phi_end / (2 * np.pi)))
        tr = propagate(pr, phi=np.linspace(0.0, pr.phi_end, npt), settings=settings)
        c = tr.k * val["p_t"] - 1.0
        s = np.nonzero(np.sign(c[1:]) != np.sign(c[:-1]))[0]
        if not len(s):
            return np.inf, np.inf
        j = s[0]
        w = c[j] / (c[j] - c[j + 1])
        return tr.t[j] + w * (tr.t[j + 1] - tr.t[j]), (tr.phi[j] + w * (tr.phi[j + 1] - tr.phi[j])) * val["eps"]

    betas = np.linspace(blo, bhi, angles)
    res = [first(b) for b in betas]
    T = np.array([r[0] for r in res])
    L = np.array([r[1] for r in res])
    inbox = lambda t, ln: t <= tmax * (1 + T_TOL) and ln <= lhi * (1 + 1e-12) and ln >= llo
    best_box = [(t, b, ln) for t, ln, b in zip(T, L, betas) if inbox(t, ln)]
    # the smallest arrival time over the angle: bounded searches around the best grid angles
    for j in np.argsort(T)[:3]:
        if not np.isfinite(T[j]):
            break
        a, b = betas[max(j - 1, 0)], betas[min(j + 1, angles - 1)]
        r = minimize_scalar(lambda x: first(x)[0], bounds=(a, b), method="bounded",
                            options={"xatol": 1e-7})
        t, ln = first(r.x)
        T, L, betas = np.append(T, t), np.append(L, ln), np.append(betas, r.x)
        if inbox(t, ln):
            best_box.append((t, r.x, ln))
    jb = int(np.argmin(T))
    reach_ext = bool(T[jb] <= tmax * (1 + T_TOL))
    tb = min(best_box) if best_box else None
    return bool(best_box), reach_ext, float(T[jb] * day), (float(betas[jb]), float(L[jb])), n[0], \
        None if tb is None else (float(tb[1]), float(tb[2]), float(tb[0] * day))
