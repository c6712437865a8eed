"""The variable-mass spacecraft model (astral.propagate.spacecraft) on heyoka.

Same model, same engine: astral.propagate.cartesian.propagate_time_domain (arcs, burn-out
and coast, events, the Newton map to the phi grid) with its segment integrator replaced by
a heyoka Taylor integrator of the ONE Cartesian right-hand side (cartesian.cartesian_rhs),
state (x, y, z, vx, vy, vz, phi, m), time the independent variable, tolerance settings.rtol.

The power factor P(r)/P(r0) on heyoka:
* power law (r0/r)^alpha: C r^s with C = 1, s = -alpha (runtime parameters);
* table: piecewise linear in (log r, log P), i.e. a power law C_j r^s_j on each segment
  (end segments extrapolate). A Taylor step must not straddle a kink, so the segment's
  bounds are terminal events (r = R_LO decreasing, r = R_HI increasing) and the integration
  restarts there with the next segment's (C, s): exact, no smoothing;
* polynomial in r_au clipped at 0: compiled in (relu), one integrator per polynomial.
"""
import math

import numpy as np

from ..settings import DEFAULT
from .cartesian import M_MIN, R_MIN, T_MAX, Segment, cartesian_rhs, radii
from .taylor import default_cache, frame_key

#: runtime parameters (radii of the events: R_STOP, R_ESC, R_HI as 1/R; R_FALL, R_LO as R)
A0, MD0, ETA, ZETA, XI, PC, PS, R_STOP, R_ESC, R_FALL, M_STOP, PHI_END, R_LO, R_HI = range(14)
N_PARS = 14
KINDS = ("stop_radius", "escape", "failed", "burnout", "arc_end", "segment", "segment")
VAR_PARS = (A0, ETA, ZETA, XI)    # the parameters of the variational integrator's arguments (after the 7 states)


def build_integrator(tol, poly=None, frame="ecliptic", variational=False):
    """The time-domain Taylor integrator; poly = (coefficients, r0_au, p0) compiles a clipped
    polynomial power factor in, None = the power-law factor C r^s of the parameters; frame: the
    thrust frame (Direction.frame), compiled in (one integrator per frame). variational: the same
    system with its first-order variational equations with respect to the position, velocity and
    azimuth and the parameters A0, ETA, ZETA, XI (VAR_ARGS: astral.propagate.exact3d_var; heyoka's
    compact mode, which compiles it in ~2 s instead of 17-68 s)."""
    import heyoka as hy
    x, y, z, vx, vy, vz, ph, m = hy.make_vars("x", "y", "z", "vx", "vy", "vz", "ph", "m")
    p = [hy.par[i] for i in range(N_PARS)]
    _rho2, _rho, r = radii(x, y, z)
    if poly is None:
        factor = p[PC] * r ** p[PS]
    else:
        coef, r0_au, p0 = poly
        r_au, acc = r * r0_au, 0.0
        for c in coef:                                   # Horner, numpy.polyval order
            acc = acc * r_au + c
        factor = hy.relu(acc) / p0
    d = cartesian_rhs(x, y, z, vx, vy, vz, p[A0] * factor / m, p[ETA], p[ZETA], p[XI],
                      -p[MD0] * factor, frame)
    # event functions of order 1 (heyoka's step control sees their Taylor coefficients: an
    # event r - 1e4 would loosen every step): r/R - 1 for an upper radius, R/r - 1 for a
    # lower one, both increasing at the crossing; the parameter is 1/R resp. R, 0 = never
    pos = hy.event_direction.positive
    events = [hy.t_event(r * p[R_STOP] - 1.0), hy.t_event(r * p[R_ESC] - 1.0, direction=pos),
              hy.t_event(p[R_FALL] / r - 1.0, direction=pos),
              hy.t_event(m - p[M_STOP], direction=hy.event_direction.negative),
              hy.t_event(ph - p[PHI_END], direction=pos),
              hy.t_event(p[R_LO] / r - 1.0, direction=pos), hy.t_event(r * p[R_HI] - 1.0, direction=pos)]
    sys_ = list(zip((x, y, z, vx, vy, vz, ph, m), d))
    if variational:
        sys_ = hy.var_ode_sys(sys_, [x, y, z, vx, vy, vz, ph] + [p[i] for i in VAR_PARS], order=1)
    return hy.taylor_adaptive(sys_, [1.0] * 8, tol=float(tol), pars=[0.0] * N_PARS, t_events=events,
                              compact_mode=variational)


def table_segments(spacecraft, r0_au):
    """[(r_lo, r_hi, C, s)] in r0 units: the table's power factor C r^s per segment."""
    r = np.asarray(spacecraft.power_r_au, float)
    lr, lp = np.log(r), np.log(np.asarray(spacecraft.power_factor, float))
    s = np.diff(lp) / np.diff(lr)
    x0 = math.log(r0_au)
    j0 = int(np.clip(np.searchsorted(lr, x0, side="right") - 1, 0, len(s) - 1))
    L0 = lp[j0] + s[j0] * (x0 - lr[j0])                  # log P(r0)
    out = []
    for j in range(len(s)):
        lo = 0.0 if j == 0 else r[j] / r0_au
        hi = math.inf if j == len(s) - 1 else r[j + 1] / r0_au
        out.append((lo, hi, math.exp(lp[j] - L0 + s[j] * (x0 - lr[j])), float(s[j])))
    return out


def _segment_pars(pars, sg):
    """Set the table segment sg = (r_lo, r_hi, C, s) (0 / inf: no such bound)."""
    pars[R_LO], pars[R_HI] = sg[0], 1.0 / sg[1]
    pars[PC], pars[PS] = sg[2], sg[3]


class Dense:
    """Dense output of a segment made of heyoka continuous outputs (one per restart): the
    .t, .y, .sol(t) that cartesian.polar_at_phi reads."""

    def __init__(self, pieces):
        self.pieces = pieces
        self.starts = np.array([c.times[0] for c in pieces])
        self.t = np.unique(np.concatenate([np.asarray(c.times) for c in pieces]))
        self.y = self.sol(self.t)

    def sol(self, t):
        t = np.atleast_1d(np.asarray(t, float))
        out = np.empty((8, len(t)))
        which = np.clip(np.searchsorted(self.starts, t, side="right") - 1, 0, len(self.pieces) - 1)
        for j in np.unique(which):
            sel = which == j
            out[:, sel] = np.atleast_2d(self.pieces[j](t[sel])).reshape(-1, 8).T
        return out


def heyoka_segment(problem, a0, mdot0, settings=DEFAULT, cache=None):
    """The segment integrator for cartesian.propagate_time_domain of problem.spacecraft, whose
    power law the caller has validated (spacecraft.model); a0, mdot0: spacecraft.scales."""
    sc = problem.spacecraft
    cache = default_cache() if cache is None else cache
    if len(sc.power_poly):
        c = tuple(float(v) for v in sc.power_poly)
        p0 = float(np.polyval(c, problem.r0_au))
        if p0 <= 0:
            raise ValueError("spacecraft: power_poly must be > 0 at r0")
        poly = (c, float(problem.r0_au), p0)
        segments = [(0.0, math.inf, 1.0, 0.0)]
    else:
        poly = None
        segments = table_segments(sc, problem.r0_au) if len(sc.power_r_au) else \
            [(0.0, math.inf, 1.0, -float(problem.alpha if sc.power_alpha is None else sc.power_alpha))]
    return _segment_runner(_integrators(cache, settings.rtol, poly), segments, a0, mdot0)


def power_law_segment(alpha, eps, settings=DEFAULT, cache=None, variational=False):
    """The segment integrator for cartesian.propagate_time_domain of the constant-mass power law
    a = eps r^-alpha (eq. (12)-(15); the exact 3-D equations, no small-psi approximation): the
    same compiled integrator as the spacecraft model's, factor C r^s = r^-alpha, no mass flow.
    variational: on build_integrator's variational system (its state y: the 8 states, then their
    derivatives, build_integrator's layout; exact3d_var.end_state_3d_jac)."""
    cache = default_cache() if cache is None else cache
    return _segment_runner(_integrators(cache, settings.rtol, None, variational),
                           [(0.0, math.inf, 1.0, -float(alpha))], float(eps), 0.0)


def _integrators(cache, tol, poly, variational=False):
    """frame -> the cached integrator of that thrust frame (compiled when first asked for)."""
    def get(frame):
        key = ("time-var" if variational else "time", float(tol), poly) + frame_key(frame)[1]
        return cache.get(key, lambda: build_integrator(tol, poly, frame, variational))
    return get


def _segment_runner(integrator, segments, a0, mdot0):
    """segment(direction, y, t, stop_radius, phi_end_arc, settings, m_min, dense=True) on the integrators
    integrator(frame) with the power-factor segments [(r_lo, r_hi, C, s)] and the scales a0, mdot0
    (a coast runs on the ecliptic frame's: without thrust the frames agree)."""
    import heyoka as hy

    def set_segment(pars, r):
        j = next((i for i, sg in enumerate(segments) if r < sg[1]), len(segments) - 1)
        _segment_pars(pars, segments[j])
        return j

    def segment(*args, **kw):
        try:
            return run(*args, **kw)
        except Exception as exc:  # noqa: BLE001 -- a failed integration is a status, not a raise
            return Segment(None, math.nan, None, None, 0, 0, f"heyoka: {type(exc).__name__}: {exc}")

    def run(direction, y, t, stop_radius, phi_end_arc, st, m_min, dense=True):
        pars = np.zeros(N_PARS)
        if direction is not None:
            pars[[A0, MD0, ETA, ZETA, XI]] = a0, mdot0, direction.eta, direction.zeta, direction.xi
        pars[R_STOP] = 0.0 if stop_radius is None else 1.0 / stop_radius
        pars[R_ESC], pars[R_FALL] = 1.0 / st.escape_radius, R_MIN
        pars[M_STOP] = M_MIN if m_min is None else m_min
        pars[PHI_END] = phi_end_arc
        j = set_segment(pars, float(np.sqrt(np.dot(y[:3], y[:3]))))
        ta = integrator("ecliptic" if direction is None else direction.frame)
        ta.time = t
        ta.state[:] = y
        ta.pars[:] = pars
        ta.reset_cooldowns()
        pieces, nsteps = [], 0
        while True:
            res = ta.propagate_until(t + T_MAX, c_output=dense)
            nsteps += res[3]
            if res[4] is not None:
                pieces.append(res[4])
            out = res[0]
            if out == hy.taylor_outcome.time_limit or not -len(KINDS) <= int(out) < 0:
                msg = "" if out == hy.taylor_outcome.time_limit else f"integrator: {out}"
                return Segment(None, math.nan, None, None, 0, nsteps, msg)
            kind = KINDS[-int(out) - 1]
            if kind != "segment":
                return Segment(kind, float(ta.time), ta.state.copy(), Dense(pieces) if dense else None, 0, nsteps)
            j += 1 if int(out) == -len(KINDS) else -1     # R_HI (the last event): outward
            _segment_pars(pars, segments[j])
            ta.pars[:] = pars
    return segment
