"""The Shape of an NLP (target kind, objective, free variables, arcs, method): what one NLP
is built for and reused across cases, and the per-case checks of what may vary."""
from __future__ import annotations

import math
import re
from typing import NamedTuple

import numpy as np

from ..core.elements import elements_from_state
from ..ephemeris import speed_unit_kms
from ..analytic import method_for
from ..analytic.semi_tables import FAST
from ..errors import OptimizeInputError
from .model3d import free3d
from .options import (
    COARSE_ALPHA_MIN,
    ERR_FIRST,
    ERR_FIRST_FIT,
    ERR_SEMI3_R_LAM,
    ERR_SEMI_ALPHA,
    ERR_SEMI_R_LAM,
    ETA_FLOOR_FIXED,
    ETA_FLOOR_FREE,
    N_SEMI_COARSE,
    VARY_HELP,
    VINF_MAX_KMS,
)


def err_first(e):
    """Coefficient c of the first approximation's expected error c*eps (relative in r) at
    eccentricity up to e: max(ERR_FIRST, c0 + c1 e + c2 e^2) (ERR_FIRST_FIT, measured)."""
    c0, c1, c2 = ERR_FIRST_FIT
    return max(ERR_FIRST, c0 + c1 * e + c2 * e * e)


def sense(objective):
    """+1 where a row's objective column is minimized, -1 where it is maximized (max_radius)."""
    return -1.0 if objective == "max_radius" else 1.0


def err_semi(order, alpha):
    """Coefficient c of semi's (order 2) or semi3's (order 3) expected r error c lam^order, lam the
    arc's largest local thrust/gravity ratio: the larger of the measured values (options.ERR_SEMI_R_LAM,
    ERR_SEMI3_R_LAM) at the grid alphas on either side of alpha (the end values outside the grid)."""
    table = ERR_SEMI3_R_LAM if order == 3 else ERR_SEMI_R_LAM
    a = float(alpha)
    j = int(np.searchsorted(ERR_SEMI_ALPHA, a))
    if j < len(ERR_SEMI_ALPHA) and ERR_SEMI_ALPHA[j] == a:
        return table[j]
    return max(table[max(j - 1, 0)], table[min(j, len(table) - 1)])


def search_tier(method, e):
    """The tables a Shape of this method is searched with: "fast" for semi / semi3 (optimize.tiers:
    semi_tables.FAST) when the case's eccentricity guess is inside the fast tables' domain, else ""
    (the full tables; the other methods have none)."""
    return "fast" if method in ("semi", "semi3") and e <= FAST.e_max else ""


COARSE_TARGETS = ("body", "radius", "orbit", "none")   # searched on coarse steps (search_steps)


def search_steps(method, target, alpha):
    """The slow steps a Shape's NLP is searched with (optimize.tiers): N_SEMI_COARSE for semi /
    semi3 planet, radius, orbit and max_radius targets at alpha >= COARSE_ALPHA_MIN (measured:
    options.N_SEMI_COARSE), else 0 (options.N_SEMI)."""
    coarse = method in ("semi", "semi3") and target in COARSE_TARGETS and alpha >= COARSE_ALPHA_MIN
    return N_SEMI_COARSE if coarse else 0


def e_guess(scn, st, target, e0):
    """The eccentricity a case's trajectories reach at least, before any solve: the start's (e0,
    a free launch speed's included) and that of the ellipse between the start radius and the
    target's radius (radius, point, planet: its mean semi-major axis; orbit: the target's e).
    Cases beyond the fast tables' domain are searched on the full ones from the start (a Jupiter
    flyby: 0.68) rather than solved twice (optimize.tiers certifies the others on their optimum)."""
    tg = scn.model.target
    r1, r2 = 1.0 / float(st.u), None
    if target == "radius":
        r2 = float(tg.radius)
    elif target == "point":
        r2 = float(tg.point.r)
    elif target == "body":
        from ..ephemeris import mean_table_row
        r2 = mean_table_row("emb" if tg.body == "earth" else tg.body)["a_au"] / float(scn.model.model.r0_au)
    elif target == "orbit" and tg.orbit.e is not None:
        e0 = max(e0, float(tg.orbit.e))
    return max(e0, abs(r2 - r1) / (r2 + r1)) if r2 else e0


# --------------------------------------------------------------------------- shape

class Shape(NamedTuple):
    """What fixes the NLP's structure: everything else is a parameter."""
    alpha: float
    method: str                 # an analytic method (analytic.methods.METHODS)
    hybrid: bool                # second: all-e U0
    arcs: tuple                 # ('thrust' | 'coast', ...)
    free: tuple                 # free quantity keys, e.g. ('beta0', 'len0')
    objective: str
    target: str                 # radius | orbit | point | body | none
    orbit_keys: tuple           # subset of ('p', 'a', 'e', 'omega')
    fixed_time: bool            # the time of flight is fixed (target.days, target.point.t_days)
    tmax: bool
    solver: str
    start: tuple = ()           # circular fixed start (f0, 0, 0): numbers, so CasADi folds the e = 0 averages
    mode: str = ""              # body targets: flyby | rendezvous
    frame3d: bool = False       # a 3-D planet target (target.planar: false): psi at arrival = the planet's
                                # latitude (a rendezvous: dpsi/dphi = its rate too)
    hessian: str = "exact"      # IPOPT's Hessian: exact | limited-memory (optimize.hessian)
    thrust_frame: str = "ecliptic"   # the thrust's local frame (thrust.frame, problem.Direction.frame)
    tier: str = ""              # semi / semi3: "fast" -- the search's smaller tables (optimize.tiers); "": the full ones
    steps: int = 0              # semi / semi3 NLP: the slow solution's DOP853 steps (0: options.N_SEMI; the
                                # search's coarse N_SEMI_COARSE, optimize.tiers)


def _arc_kinds(m):
    th = m.thrust
    if th.arcs is None:
        return ("thrust",)
    return tuple("coast" if a.coast else "thrust" for a in th.arcs)


def _free_keys(m, kinds):
    """Map optimize.vary names to internal quantity keys (the last arc's length is always free)."""
    opt = m.optimize
    thrust = [i for i, k in enumerate(kinds) if k == "thrust"]
    out = {f"len{len(kinds) - 1}"}
    for name in (opt.vary if opt else ["angle_deg"]):
        mm = re.fullmatch(r"arcs\[(\d+)\]\.(angle_deg|elevation_deg|revs|phi)", name)
        if mm:
            i, what = int(mm.group(1)), mm.group(2)
            if i >= len(kinds) or (what != "revs" and what != "phi" and kinds[i] == "coast"):
                raise OptimizeInputError("optimize.vary", f"{name!r}: no such thrust arc")
            out.add({"angle_deg": "beta", "elevation_deg": "gamma"}.get(what, "len") + str(i))
        elif name == "angle_deg":
            out.update(f"beta{i}" for i in thrust)
        elif name == "elevation_deg":
            out.update(f"gamma{i}" for i in thrust)
        elif name in ("revs", "phi_end"):
            pass
        elif name in ("e", "omega_deg", "f", "epsilon"):
            if name != "epsilon" and m.departure is not None:
                raise OptimizeInputError("optimize.vary", f"{name!r}: the initial orbit is the departure "
                                         "body's; vary the launch (vinf_kms, vinf_angle_deg) instead")
            out.add({"e": "e0", "omega_deg": "w0", "f": "f0", "epsilon": "eps"}[name])
        elif name in ("vinf_kms", "vinf_angle_deg"):
            if m.departure is None:
                raise OptimizeInputError("optimize.vary", f"{name!r} needs a departure section (a launch)")
            out.add({"vinf_kms": "vinf", "vinf_angle_deg": "vang"}[name])
        else:
            raise OptimizeInputError("optimize.vary", f"{name!r} is not a decision variable; "
                                     f"allowed: {VARY_HELP}")
    if opt is not None and opt.objective == "min_epsilon":
        out.add("eps")
    if opt is not None and opt.objective == "min_vinf":
        if m.departure is None:
            raise OptimizeInputError("optimize.objective", "min_vinf needs a departure section (a launch)")
        out.add("vinf")
    order = lambda k: (re.sub(r"\d+$", "", k), int(re.sub(r"^\D+", "", k) or 0))
    return tuple(sorted(out, key=order))


def shape_of(scn, method=None):
    """The Shape of a validated Scenario (method overrides optimize.method); semi methods on the
    fast tables where the case's e_guess allows (optimize.tiers: its optima certified on their e)."""
    m = scn.model
    opt = m.optimize
    kinds = _arc_kinds(m)
    tg = m.target
    method = method or (opt.method if opt and opt.method else None)
    target = "none"
    orbit_keys = ()
    if tg is not None:
        target = next(k for k in ("radius", "orbit", "point", "body") if getattr(tg, k) is not None)
        if tg.orbit is not None:
            orbit_keys = tuple(k for k, a in (("p", "p"), ("a", "a"), ("e", "e"), ("omega", "omega_deg"))
                               if getattr(tg.orbit, a) is not None)
    objective = opt.objective if opt else "feasible"
    if objective == "max_radius":
        target = "none"
    hybrid = False
    free = _free_keys(m, kinds)
    mode = ""
    if target == "body":
        mode = tg.mode or "flyby"
        if m.departure is None:
            raise OptimizeInputError("departure", "a planet target needs departure.date (or a scan over dates)")
        st = scn.initial_state()
        e0 = float(elements_from_state(st.u, st.du, st.k)[1])
        if "vinf" in free:             # a free launch speed: e up to e0 + 2 vinf_max / v_circ
            e0 += 2.0 * _vinf_bounds_kms(scn)[1] / float(speed_unit_kms(m.model.r0_au))
    else:
        st = scn.initial_state()
        e0 = float(elements_from_state(st.u, st.du, st.k)[1])
    method = method or method_for(e0)        # the most accurate analytic method for the start
    hybrid = method == "second" and bool(e0 * e0 > 0.1 * scn.epsilon)
    start = ()
    if target != "body" and not {"f0", "e0", "w0"} & set(free):
        f0_, e0_, _w = (float(v) for v in elements_from_state(st.u, st.du, st.k))
        if e0_ == 0.0:
            start = (f0_, 0.0, 0.0)
    frame3d = target == "body" and tg.planar is False
    if frame3d:                        # the out-of-plane variables (optimize/model3d.py)
        free = free3d(free, kinds, "vinf" in free or m.departure.vinf_kms > 0)
    return Shape(alpha=float(m.model.alpha), method=method, hybrid=hybrid, arcs=kinds, frame3d=frame3d,
                 free=free, start=start, objective=objective, target=target,
                 orbit_keys=orbit_keys, fixed_time=m.fixed_days is not None,
                 tmax=bool(tg is not None and tg.max_days is not None), solver=opt.solver if opt else "ipopt",
                 mode=mode, hessian=opt.hessian if opt else "exact", thrust_frame=m.thrust.frame,
                 tier=search_tier(method, e_guess(scn, st, target, e0)),
                 steps=search_steps(method, target, float(m.model.alpha)))


def box(sh, bounds):
    """(lower, upper) arrays of the free variables' bounds, in sh.free's order."""
    return (np.array([bounds[k][0] for k in sh.free], float), np.array([bounds[k][1] for k in sh.free], float))


BOUND_REL = 1e-7      # a variable within this fraction of its box width of a bound is on it


def on_bound(x, lo, hi):
    """(on the lower bound, on the upper bound) masks of x in [lo, hi] (BOUND_REL of the width)."""
    x, lo, hi = (np.asarray(a, float) for a in (x, lo, hi))
    tol = BOUND_REL * np.maximum(hi - lo, 1e-12)
    return x <= lo + tol, x >= hi - tol


def seam_start(sh, x, lo, hi):
    """A start across the seam of a periodic free variable, or None: where an angle whose box is
    a whole turn (omega_deg [-180, 180], the default; a launch or thrust angle given one) ends on
    a bound of it, the same point with that angle on the opposite bound -- the same trajectory
    (the model is periodic in it), from which the solve can move on past the seam that the box
    cut. (A min-time radius case with omega free ended at omega -180 deg, 160.4 days, where the
    judge arrives in 154.5 days, measured.)"""
    x, lo, hi = (np.asarray(a, float) for a in (x, lo, hi))
    at_lo, at_hi = on_bound(x, lo, hi)
    out = x.copy()
    moved = False
    for j, key in enumerate(sh.free):
        if (key == "w0" or key == "vang" or key.startswith("beta")) and hi[j] - lo[j] >= 2 * math.pi * (1 - 1e-12):
            if at_lo[j]:
                out[j], moved = hi[j], True
            elif at_hi[j]:
                out[j], moved = lo[j], True
    return out if moved else None


def abs_cos_min(lo, hi):
    """min |cos x| over x in [lo, hi] (rad): 0 when the interval holds an odd multiple of pi/2."""
    if math.floor((hi - math.pi / 2) / math.pi) >= math.ceil((lo - math.pi / 2) / math.pi):
        return 0.0
    return min(abs(math.cos(lo)), abs(math.cos(hi)))


def eta_min(sh, val, bounds, i):
    """Smallest |eta| = |cos(beta) cos(gamma)| thrust arc i can have: the fixed angles' value,
    or the minimum over the free angles' bounds; floored (ETA_FLOOR_FIXED, ETA_FLOOR_FREE)."""
    cb = abs_cos_min(*bounds[f"beta{i}"]) if f"beta{i}" in sh.free else abs(math.cos(val[f"beta{i}"]))
    cg = abs_cos_min(*bounds[f"gamma{i}"]) if f"gamma{i}" in sh.free else abs(math.cos(val[f"gamma{i}"]))
    free = f"beta{i}" in sh.free or f"gamma{i}" in sh.free
    return max(cb * cg, ETA_FLOOR_FREE if free else ETA_FLOOR_FIXED)


def _vinf_bounds_kms(scn):
    """Bounds of a free launch excess speed [km/s]: optimize.bounds.vinf_kms, else
    [0, departure.vinf_kms] (or [0, VINF_MAX_KMS] when that is 0)."""
    ub = scn.model.optimize.bounds if scn.model.optimize else {}
    if "vinf_kms" in ub:
        return tuple(float(v) for v in ub["vinf_kms"])
    d = scn.model.departure
    return (0.0, float(d.vinf_kms) if d is not None and d.vinf_kms > 0 else VINF_MAX_KMS)


# --------------------------------------------------------------------------- the model
