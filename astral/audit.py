"""The false-infeasible audit (issue 12): random radius, orbit and planet cases solved by the
optimizer (`CaseSolver.solve_many`, the scan's path), and for every `infeasible` row a dense
brute-force search with the numeric judge (`astral.propagate.end_state`, heyoka) over the free
variables' box that decides whether the target is reachable within the bounds and max_days.

The judge (`judge`):
* radius targets (one thrust arc, the angle free): a fine grid of thrust angles over the
  bounds (ANGLES points), each propagated numerically with the event stop at the target radius
  up to the largest arc the box allows; the first crossing's flight time t(angle) is then
  minimized (bounded scalar search) around the best grid angles. Reachable when some angle's
  crossing comes before max_days.
* orbit p targets: the same angles, each propagated on a dense phi grid (reach.PHI_POINTS per
  revolution); reachable when k p_t - 1 changes sign before max_days.
* planet targets: the numeric miss from the planet's true (ecliptic-projected) position at
  the arrival epoch, minimized over the decision box (scipy Powell from the best MULTI of
  a random sample of SAMPLE points, the time limit -- or a fixed time's offset, kind "timed" --
  as a penalty); reachable when the miss is below PLANET_REACH.
Each judgement is made twice: in the optimizer's box (the user's bounds and the arc length's
upper bound that keeps the analytic expansion inside its domain) and in the extended box
(the arc length up to EXT times that bound): reachable only in the extended box is a case the
analytic method's domain explains (its row must not read as a plain `infeasible`).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .optimize.reach import EXT
from .settings import DEFAULT

ANGLES = 121          # grid angles over the bounds (0.5 deg at +-30 .. 1.5 deg at +-90)
SAMPLE = 256          # planet targets: random points of the box ...
MULTI = 6             # ... the best of which start a bounded local search of the numeric miss
LSQ_NFEV = 200        # fixed-time planet targets: residual evaluations of each least-squares polish
PLANET_REACH = 1e-6   # planet miss [r0] accepted as reached (the optimizer's numeric misses of
                      # analytic optima are 1e-4 .. 1e-2: a judge this strict cannot pass a miss)
JUDGE_TOL = 1e-10     # the judge's integration tolerance (reachability is decided at 1e-6 or coarser)
ALPHAS = (0.0, 0.4, 0.8, 1.2, 1.4, 1.7, 2.0, 2.3, 2.6)


@dataclass
class Verdict:
    """reachable: within the optimizer's box; reachable_ext: within the extended box; best: the
    judge's best flight time [days] (radius, orbit) or miss [r0] (planet) in the extended box;
    where: the decision vector (internal units) of that best; evals: numeric propagations."""
    reachable: bool
    reachable_ext: bool
    best: float
    where: tuple
    evals: int


# --------------------------------------------------------------------------- random cases

def _common(rng, i, kind, alphas):
    alpha = float(rng.choice(alphas))
    eps = float(np.exp(rng.uniform(np.log(0.003), np.log(0.06))))
    r0 = 1.0 if rng.random() < 0.5 else float(rng.uniform(0.7, 1.5))
    if rng.random() < 0.6:
        init = {"circular": True}
        e0 = 0.0
    else:
        e0 = float(rng.uniform(0.0, 0.3))
        init = {"elements": {"f": float(rng.uniform(0.85, 1.15)), "e": e0,
                             "omega_deg": float(rng.uniform(-180, 180))}}
    w = float(rng.choice([20.0, 45.0, 60.0, 80.0, 90.0]))
    c = float(rng.uniform(-10, 10))
    return {"name": f"{kind}{i}", "model": {"alpha": alpha, "epsilon": eps, "r0_au": r0},
            "thrust": {"angle_deg": 0}, "initial": init,
            "optimize": {"objective": "feasible" if rng.random() < 0.2 else "min_time",
                         "vary": ["angle_deg"], "bounds": {"angle_deg": [c - w, c + w]}}}, e0


def radius_case(rng, i, alphas=ALPHAS):
    """A random radius target: outward (85 %) or inward with a retrograde thrust box."""
    d, e0 = _common(rng, i, "r", alphas)
    if rng.random() < 0.15:
        d["target"] = {"radius": float(rng.uniform(0.5, 0.9) * (1 - e0))}
        d["optimize"]["bounds"] = {"angle_deg": [float(rng.uniform(100, 140)), 180.0]}
    else:
        d["target"] = {"radius": float(rng.uniform(1.05, 3.0) * (1 + e0))}
    d["target"]["max_days"] = float(rng.uniform(150.0, 4000.0))
    return d


def orbit_case(rng, i, alphas=ALPHAS):
    """A random orbit target of the semi-latus rectum p (outward)."""
    d, e0 = _common(rng, i, "o", alphas)
    f0 = d["initial"].get("elements", {}).get("f", 1.0)
    d["target"] = {"orbit": {"p": float(rng.uniform(1.05, 2.5) / f0)}, "max_days": float(rng.uniform(150, 4000))}
    return d


PLANETS = ("mars", "venus", "jupiter")


def planet_case(rng, i, alphas=ALPHAS):
    """A random Earth -> Mars / Venus / Jupiter flyby: a thrust arc then a coast (angle and both
    lengths free) and a launch angle, departures 2026-2036."""
    body = PLANETS[i % 3]
    day = int(rng.integers(0, 3650))
    date = str(np.datetime64("2026-01-01") + np.timedelta64(day, "D"))
    alpha = float(rng.choice(alphas)) if rng.random() < 0.5 else 1.4
    eps = float(rng.uniform(0.02, 0.08))
    inward = body == "venus"
    md = {"mars": (500, 1400), "venus": (200, 900), "jupiter": (800, 2200)}[body]
    rev = {"mars": 0.3, "venus": 0.3, "jupiter": 0.5}[body]
    vinf = {"mars": 2.0, "venus": 2.0, "jupiter": 6.0}[body]
    ang = [100.0, 180.0] if inward else [-60.0, 60.0]
    return {"name": f"p{i}", "model": {"alpha": alpha, "epsilon": eps},
            "thrust": {"arcs": [{"angle_deg": 150.0 if inward else 0.0, "revs": rev},
                                {"coast": True, "revs": 0.2}]},
            "departure": {"body": "earth", "date": date, "vinf_kms": vinf, "vinf_angle_deg": 0.0},
            "target": {"body": body, "mode": "flyby", "max_days": float(rng.uniform(*md))},
            "optimize": {"objective": "min_time",
                         "vary": ["arcs[0].angle_deg", "arcs[0].revs", "arcs[1].revs", "vinf_angle_deg"],
                         "bounds": {"arcs[0].angle_deg": ang}}}


def timed_case(rng, i, alphas=ALPHAS):
    """A random Earth -> Mars / Venus flyby at a fixed time of flight (target.days, a porkchop
    cell) with the thrust level fixed (objective feasible): a thrust arc then a coast (angle and
    both lengths free) and a launch angle, departures 2026-2036."""
    body = ("mars", "venus")[i % 2]
    day = int(rng.integers(0, 3650))
    date = str(np.datetime64("2026-01-01") + np.timedelta64(day, "D"))
    alpha = float(rng.choice(alphas)) if rng.random() < 0.5 else 1.4
    eps = float(rng.uniform(0.02, 0.08))
    inward = body == "venus"
    days = float(round(rng.uniform(*{"mars": (200, 900), "venus": (120, 600)}[body])))
    ang = [100.0, 180.0] if inward else [-60.0, 60.0]
    return {"name": f"t{i}", "model": {"alpha": alpha, "epsilon": eps},
            "thrust": {"arcs": [{"angle_deg": 150.0 if inward else 0.0, "revs": 0.3},
                                {"coast": True, "revs": 0.2}]},
            "departure": {"body": "earth", "date": date, "vinf_kms": 2.0, "vinf_angle_deg": 0.0},
            "target": {"body": body, "mode": "flyby", "days": days},
            "optimize": {"objective": "feasible",
                         "vary": ["arcs[0].angle_deg", "arcs[0].revs", "arcs[1].revs", "vinf_angle_deg"],
                         "bounds": {"arcs[0].angle_deg": ang}}}


def free_case(rng, i, alphas=ALPHAS):
    """A random radius target (radius_case's) with more free variables than the thrust angle:
    the initial orbit's e, omega or f (an elements start), or a thrust-coast-thrust schedule with
    both thrust angles and the first two arcs' lengths free (the last arc's length always is)."""
    d = radius_case(rng, i, alphas)
    d["name"] = f"f{i}"
    pick = i % 4
    if pick < 3:
        el = d["initial"].get("elements") or {"f": 1.0, "e": float(rng.uniform(0.0, 0.2)),
                                               "omega_deg": float(rng.uniform(-180, 180))}
        d["initial"] = {"elements": el}
        key, b = (("e", [0.0, 0.3]), ("omega_deg", [-180.0, 180.0]), ("f", [0.85, 1.15]))[pick]
        d["optimize"]["vary"] = ["angle_deg", key]
        d["optimize"]["bounds"][key] = b
    else:
        a = d["optimize"]["bounds"]["angle_deg"]
        mid = 0.5 * (a[0] + a[1])
        d["thrust"] = {"arcs": [{"angle_deg": mid, "revs": 0.5}, {"coast": True, "revs": 0.3},
                                {"angle_deg": mid, "revs": 1.0}]}
        d["optimize"]["vary"] = ["arcs[0].angle_deg", "arcs[0].revs", "arcs[1].revs", "arcs[2].angle_deg"]
        d["optimize"]["bounds"] = {"arcs[0].angle_deg": a, "arcs[2].angle_deg": a}
    return d


MAKERS = {"radius": radius_case, "orbit": orbit_case, "planet": planet_case, "timed": timed_case,
          "free": free_case}
# each kind's random stream is seeded by its index here: the first four in the order of the audits
# before "timed" and "free" were added (their sorted order), so those runs' cases stay the same
STREAMS = ("orbit", "planet", "radius", "timed", "free")


def random_cases(n_by_kind, seed=12, alphas=ALPHAS):
    """[(kind, mapping)] with n_by_kind = {kind: count}; one generator per kind (fixed seed):
    the first k cases of a kind are the same whatever the counts. alpha is drawn from `alphas`
    (one NLP is built per alpha and start kind: a continuous alpha would build one per case)."""
    per = {}
    for kind, n in sorted(n_by_kind.items()):
        rng = np.random.default_rng([seed, STREAMS.index(kind)])
        per[kind] = [(kind, MAKERS[kind](rng, i, alphas)) for i in range(n)]
    # interleaved (kinds in proportion) so that a partial run covers every kind
    n_all = sum(len(v) for v in per.values())
    keyed = [((i + 0.5) / len(v), kind, i) for kind, v in per.items() for i in range(len(v))]
    return [per[kind][i] for _f, kind, i in sorted(keyed)][:n_all]


# --------------------------------------------------------------------------- the judge

def _opt_and_box(scn, cache):
    opt = cache.for_scenario(scn)
    val, bounds = opt.case_values(scn)
    return opt, val, bounds


def judge(scn, cache, settings=DEFAULT, angles=ANGLES):
    """The brute-force Verdict of a validated Scenario (cache: an OptimizerCache; its Optimizer
    gives the box and the Problem of a decision vector -- the same numbers as the row's); angles:
    the grid of the angle judge (the bounded search refines its three best)."""
    opt, val, bounds = _opt_and_box(scn, cache)
    settings = replace(settings, rtol=JUDGE_TOL, atol=JUDGE_TOL)
    if opt.shape.target == "body":
        return _judge_planet(opt, val, bounds, scn, settings)
    if opt.shape.target == "radius" and opt.shape.free != ("beta0", "len0"):
        return _judge_free(opt, val, bounds, scn, settings)
    return _judge_angle(opt, val, bounds, scn, settings, angles)


def _judge_angle(opt, val, bounds, scn, settings, angles=ANGLES):
    """Radius and orbit-p targets with one thrust arc and its angle free (module doc;
    astral.optimize.reach.by_angle, also the IPOPT path's numeric certificate)."""
    from .optimize.reach import by_angle
    return Verdict(*by_angle(opt, val, bounds, scn, settings, angles, ext=EXT)[:5])


def _arrival_at(opt, val, scn, settings, y, length):
    """A radius target's first numeric arrival with the free variables other than the last arc's
    length at y and that thrust arc `length` long (the stop at the target radius) -> (t [T], the
    last arc's slow length at the arrival, u at the end, x): t and the length inf without an
    arrival; u None where the judge cannot propagate the point."""
    from .propagate import end_state
    sh = opt.shape
    last = sh.free.index(f"len{len(sh.arcs) - 1}")
    x = np.empty(len(sh.free))
    x[[j for j in range(len(sh.free)) if j != last]] = y
    x[last] = length
    try:
        pr = opt.problem_at(x, val, scn)
        before = sum(a.phi_len for a in pr.arcs[:-1])
        u, _du, _k, t, _p, _d, phi, status = end_state(pr.with_(stop_radius=float(val["rf"])), settings=settings)
    except Exception:  # noqa: BLE001 -- a point the judge cannot propagate arrives nowhere
        return np.inf, np.inf, None, x
    if status != "stop_radius":
        return np.inf, np.inf, u, x
    return t, (phi - before) * val["eps"], u, x


def _judge_free(opt, val, bounds, scn, settings):
    """Radius targets with more free variables than the angle (free_case): the last thrust arc
    runs EXT times its box's upper bound with the stop at the target radius, from SAMPLE random
    settings of the other free variables; the first arrival's time and the last arc's slow length
    at it decide (reachable in the box: before max_days with that length within its bound; in the
    extended box: within EXT times it). Where no sample is reachable in the box, Powell from the
    best MULTI minimizes the excess (over max_days and the bound, or the radius short of the
    target where it never arrives) over the other variables."""
    from scipy.optimize import minimize

    from .constants import time_unit_days
    from .optimize.shape import box
    sh = opt.shape
    lo, hi = box(sh, bounds)
    last = sh.free.index(f"len{len(sh.arcs) - 1}")
    if sh.arcs[-1] != "thrust":
        raise ValueError("the free judge needs a last thrust arc")
    others = [j for j in range(len(sh.free)) if j != last]
    cap = float(hi[last])
    tmax = val["tmax"] if sh.tmax else np.inf
    rf = float(val["rf"])
    day = float(time_unit_days(scn.model.model.r0_au))
    n = [0]
    best = {"in": (np.inf, None), "ext": (np.inf, None)}

    def shot(y):
        """(time [T], slow length of the last arc at the arrival, r short of the target) at y (the
        other variables)."""
        n[0] += 1
        t, slow, u, x = _arrival_at(opt, val, scn, settings, y, EXT * cap)
        if u is None:
            return np.inf, np.inf, np.inf
        if np.isfinite(t):
            for key, bound in (("in", cap), ("ext", EXT * cap)):
                if t <= tmax and slow <= bound * (1 + 1e-9) and t < best[key][0]:
                    best[key] = (t, tuple(map(float, x)))
            return t, slow, 0.0
        return np.inf, np.inf, abs(1.0 / u - rf) / rf if np.isfinite(u) and u > 0 else 1.0

    def excess(y):
        t, slow, short = shot(np.clip(y, lo[others], hi[others]))
        if not np.isfinite(t):
            return 10.0 + short
        return max(t / tmax - 1.0, 0.0) + max(slow / cap - 1.0, 0.0)

    rng = np.random.default_rng(0)
    Y = lo[others] + (hi[others] - lo[others]) * rng.random((SAMPLE, len(others)))
    m = np.array([excess(y) for y in Y])
    for j in np.argsort(m)[:MULTI]:
        if best["in"][1] is not None:
            break
        minimize(excess, Y[j], bounds=list(zip(lo[others], hi[others])), method="Powell",
                 options={"xtol": 1e-8, "ftol": 1e-12, "maxfev": 600})
    t_in, x_in = best["in"]
    t_ext, x_ext = best["ext"]
    where = x_in if x_in is not None else x_ext
    return Verdict(x_in is not None, x_ext is not None, float(min(t_in, t_ext)) * day,
                   where if where is not None else (), n[0])


def earliest_arrival(scn, cache, settings=DEFAULT, sample=128, multi=3):
    """A radius target's earliest numeric arrival [days] inside the optimizer's box (inf if none):
    the min-time check of an optimum (free_case's shapes, or one arc with its angle free). The
    last thrust arc runs to its box bound with the stop at the target radius; its first arrival
    within max_days (the last arc's slow length inside its bound) is minimized over the other free
    variables: `sample` random points, then Powell from the best `multi`."""
    from scipy.optimize import minimize

    from .constants import time_unit_days
    from .optimize.shape import box
    opt, val, bounds = _opt_and_box(scn, cache)
    settings = replace(settings, rtol=JUDGE_TOL, atol=JUDGE_TOL)
    sh = opt.shape
    if sh.target != "radius" or sh.arcs[-1] != "thrust":
        raise ValueError("earliest_arrival needs a radius target reached on a thrust arc")
    lo, hi = box(sh, bounds)
    last = sh.free.index(f"len{len(sh.arcs) - 1}")
    others = [j for j in range(len(sh.free)) if j != last]
    tmax = val["tmax"] if sh.tmax else np.inf
    day = float(time_unit_days(scn.model.model.r0_au))

    def t_of(y):
        t, slow, _u, _x = _arrival_at(opt, val, scn, settings, np.clip(y, lo[others], hi[others]), hi[last])
        ok = t <= tmax and slow <= hi[last] * (1 + 1e-9)
        return float(t * day) if ok else np.inf

    rng = np.random.default_rng(0)
    Y = lo[others] + (hi[others] - lo[others]) * rng.random((sample, len(others)))
    T = np.array([t_of(y) for y in Y])
    best = float(np.min(T))
    for j in np.argsort(T)[:multi]:
        if not np.isfinite(T[j]):
            break
        r = minimize(lambda y: min(t_of(y), 1e12), Y[j], method="Powell", bounds=list(zip(lo[others], hi[others])),
                     options={"xtol": 1e-7, "ftol": 1e-10, "maxfev": 300})
        best = min(best, float(r.fun))
    return best


def _judge_planet(opt, val, bounds, scn, settings):
    """Planet flybys: the numeric miss minimized over the decision box (module doc)."""
    from scipy.optimize import minimize

    from .core.kepler import coast_angle
    from .optimize.shape import box
    from .propagate import end_state
    sh = opt.shape
    lo, hi = box(sh, bounds)
    tmax = val["tmax"] if sh.tmax else np.inf
    thrust_len = [i for i, k in enumerate(sh.free) if k.startswith("len") and sh.arcs[int(k[3:])] == "thrust"]
    n = [0]

    timed = sh.fixed_time and sh.arcs[-1] == "coast"
    last = sh.free.index(f"len{len(sh.arcs) - 1}")

    def at_time(x):
        """A fixed time ending in a coast: the coast's angle that ends the numeric flight at the
        fixed time (the exact Kepler coast from the numeric state where it starts), so the
        search is over the position miss alone (a time penalty left Powell short of optima)."""
        x0 = np.array(x, float)
        x0[last] = 0.0
        try:
            u, du, k, t, _p, _d, _phi, status = end_state(opt.problem_at(x0, val, scn), settings=settings)
            x0[last] = float(coast_angle(u, du, k, val["t_t"] - t)) if status == "ok" else np.nan
        except Exception:  # noqa: BLE001 -- a start the judge cannot propagate: no coast on the time
            x0[last] = np.nan
        return x0

    def miss(x):
        n[0] += 1
        try:
            if timed:
                x = at_time(x)
                if not lo[last] <= x[last] <= hi[last]:         # NaN, or the coast outside its box
                    return 10.0
            pr = opt.problem_at(x, val, scn)
            u, du, k, t, _p, _d, phi, status = end_state(pr, settings=settings)
            if status != "ok" or not np.isfinite(u):
                return 10.0
            m = opt.body_miss(u, du, k, t, phi, val)[0]
        except Exception:  # noqa: BLE001 -- a point the judge cannot propagate is far off
            return 10.0
        off = abs(t / val["t_t"] - 1.0) if sh.fixed_time else max(t / tmax - 1.0, 0.0)
        return float(m + 10.0 * off)

    def shot(x):
        """The refine's numeric residuals (Cartesian position [r0], t / t_t - 1) at x."""
        n[0] += 1
        try:
            r, _end = opt._shoot(np.asarray(x, float), val, scn)
        except Exception:  # noqa: BLE001
            r = None
        return np.full(3, 10.0) if r is None or not np.all(np.isfinite(r)) else np.asarray(r, float)

    def polish(x0, lo_, hi_):
        """A fixed time: bounded least squares on the residuals from x0 (on the time) -> (miss, x)."""
        from scipy.optimize import least_squares
        x1 = at_time(x0)
        if not np.isfinite(x1[last]):                   # no coast ends on the time from there
            x1[last] = 0.5 * (lo_[last] + hi_[last])
        r = least_squares(shot, np.clip(x1, lo_, hi_), bounds=(lo_, hi_), xtol=1e-15, ftol=1e-15,
                          gtol=1e-15, max_nfev=LSQ_NFEV)
        res = shot(r.x)
        return float(np.hypot(res[0], res[1]) + 10.0 * abs(res[2])), r.x

    def search(lo_, hi_, rng):
        X = lo_ + (hi_ - lo_) * rng.random((SAMPLE, len(lo_)))
        m = np.array([miss(x) for x in X])
        best, bx = float(np.min(m)), (at_time(X[int(np.argmin(m))]) if timed else X[int(np.argmin(m))])
        for j in np.argsort(m)[:MULTI]:
            if timed:                       # the position miss alone, then the residuals' least squares
                fo, xo = polish(X[j], lo_, hi_)
            else:
                r = minimize(miss, X[j], bounds=list(zip(lo_, hi_)), method="Powell",
                             options={"xtol": 1e-10, "ftol": 1e-14, "maxfev": 1500})
                fo, xo = float(r.fun), r.x
            if fo < best:
                best, bx = fo, xo
            if best < PLANET_REACH:
                break
        return best, bx

    rng = np.random.default_rng(0)
    best, bx = search(lo, hi, rng)
    reach = best < PLANET_REACH
    if reach:
        return Verdict(True, True, best, tuple(map(float, bx)), n[0])
    hi_ext = hi.copy()
    hi_ext[thrust_len] *= EXT
    be, bxe = search(lo, hi_ext, rng)
    return Verdict(False, be < PLANET_REACH, min(best, be), tuple(map(float, bxe if be < best else bx)), n[0])


# --------------------------------------------------------------------------- the audit

def classify(row, verdict):
    """'confirmed' (the judge cannot reach it either), 'false' (reachable in the optimizer's box),
    'domain' (reachable only past the analytic domain's arc bound)."""
    if verdict.reachable:
        return "false"
    return "domain" if verdict.reachable_ext else "confirmed"


BAD_MISS = 0.01       # an optimal row whose numeric miss exceeds this (r0, or elements) misses badly


def bad_optimal(row):
    """An optimal row that says it is valid while its numeric re-check misses by more than
    BAD_MISS (an invalid row says itself that its numbers are approximate)."""
    mn = float(row.get("miss_numeric", np.inf))
    return row["status"] == "optimal" and bool(row.get("valid")) and not mn <= BAD_MISS


LATE_REL = 0.01      # a valid min-time optimum this much later than the judge's earliest arrival is late
LATE_DAYS = 0.1      # (and by this many days: a start on the target radius arrives at t = 0 or 0.02 d)


def late_optimal(row, earliest):
    """A valid min-time radius optimum later than the judge's earliest numeric arrival in the box
    by more than LATE_REL (and LATE_DAYS): a local optimum of a later family, stated as valid."""
    return row["status"] == "optimal" and bool(row.get("valid")) and \
        float(row["t_days"]) > (1.0 + LATE_REL) * earliest + LATE_DAYS


def run(cases, chunk=25, settings=DEFAULT, log=None, angles=ANGLES, sink=None, min_time=False):
    """Solve cases [(kind, mapping)] (grouped by shape) in chunks with CaseSolver.solve_many,
    judge every infeasible (and radius/orbit outside_domain) row -> list of dicts (kind, case, status, class, verdict,
    row); sink(records of a chunk) after each chunk (a partial run's records are kept).
    min_time: also check every optimal min-time radius row against earliest_arrival
    (record earliest_days; class late_optimal where late_optimal says so)."""
    import time

    from .optimize import CaseSolver, OptimizerCache, shape_of
    from .scenario import validate_mapping
    solver, cache = CaseSolver(settings=settings), OptimizerCache(settings)
    # cases of one shape together (rows do not depend on the chunking): the bounded caches
    # build each shape's NLP about once instead of once per chunk
    cases = sorted(cases, key=lambda km: repr(shape_of(validate_mapping(km[1], km[1]["name"]))))
    out = []
    for s in range(0, len(cases), chunk):
        part = cases[s:s + chunk]
        scns = [validate_mapping(m, m["name"]) for _k, m in part]
        t0 = time.perf_counter()
        rows = solver.solve_many(scns)
        ts = (time.perf_counter() - t0) / len(part)
        for (kind, m), scn, row in zip(part, scns, rows):
            rec = {"kind": kind, "case": m["name"], "status": row["status"], "row": row, "mapping": m,
                   "solve_s": ts, "class": "bad_optimal" if bad_optimal(row) else "", "verdict": None,
                   "judge_s": 0.0}
            if row["status"] in ("infeasible", "outside_domain") and kind not in ("planet", "timed") \
                    or row["status"] == "infeasible":
                t1 = time.perf_counter()
                v = judge(scn, cache, settings, angles)
                cls = classify(row, v) if row["status"] == "infeasible" else \
                    ("od_reachable" if v.reachable or v.reachable_ext else "od_unreachable")
                rec.update(verdict=v, judge_s=time.perf_counter() - t1, **{"class": cls})
            if min_time and row["status"] == "optimal" and row["objective_name"] == "min_time" \
                    and "radius" in m.get("target", {}) and cache.for_scenario(scn).shape.arcs[-1] == "thrust":
                t1 = time.perf_counter()
                rec["earliest_days"] = earliest_arrival(scn, cache, settings)
                rec["judge_s"] += time.perf_counter() - t1
                if not rec["class"] and late_optimal(row, rec["earliest_days"]):
                    rec["class"] = "late_optimal"
            out.append(rec)
        if sink is not None:
            sink(out[-len(part):])
        if log is not None:
            log(f"{min(s + chunk, len(cases))}/{len(cases)}")
    return out


def counts(records):
    """{kind: {cases, optimal, infeasible, confirmed, false, domain, outside_domain, od_reachable,
    od_unreachable, failed, bad_optimal}}: od_* are the outside_domain rows the judge can / cannot
    reach in the extended box."""
    out = {}
    for r in records:
        c = out.setdefault(r["kind"], {k: 0 for k in ("cases", "optimal", "infeasible", "confirmed", "false",
                                                       "domain", "outside_domain", "od_reachable", "od_unreachable", "failed",
                                                       "bad_optimal", "min_time_checked", "late_optimal")})
        c["cases"] += 1
        c["min_time_checked"] += int("earliest_days" in r)
        if r["status"] in c:
            c[r["status"]] += 1
        if r["class"]:
            c[r["class"]] += 1
    return out

