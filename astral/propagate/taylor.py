"""The numeric judge on heyoka: eq. (15) integrated by an adaptive Taylor method.

Same contract as astral.propagate.numeric (scipy DOP853, kept as the independent second
opinion and the fallback when heyoka is not importable): arcs chained (the state carries
across arc boundaries; a coast is eps = 0), terminal events `stop_radius` (u = 1/r_stop)
and escape (u = Settings.escape_u or k = 1e-14, both decreasing), output on the requested
phi (default: the contract grid), the event row appended.

The right-hand side is the ONE formula of astral.core.dynamics (`rhs`, `thrust_accel`)
evaluated on heyoka expressions. Every case value is a runtime parameter (PARS below),
alpha included: `u ** par` costs ~10 % more per propagation than an exponent compiled in,
while a compilation costs ~0.2-0.3 s (~0.01-0.03 s from heyoka's own disk cache), as much
as ~3000 end states (benchmarks/reports/numeric.md): one integrator per alpha would not pay
in a scan over alpha. So one integrator per equation shape (planar: 4 states, out of
plane: 6), stop event or not (a problem without stop_radius skips that event's cost) and
tolerance is compiled once and reused for every case, thrust or coast. The integrators
live in a TaylorCache the caller may own; `default_cache()` is the process's one (an
lru_cache factory). An integrator is mutable, so the cache keys it by thread as well.

Tolerance: heyoka has one, settings.rtol (settings.atol is DOP853's only). On bounded
trajectories heyoka at 1e-12 is within ~1e-13 of its 1e-15 solution, 100x closer than
DOP853 at rtol = atol = 1e-12; in the escape tail (u ~ 1e-4, k ~ 1e-11, thrust >> gravity)
its error control, relative to the largest state component (t), resolves the escape phi
to ~1e-4 only (tests/test_taylor.py): use integrator='scipy' or rtol=1e-15 for that tail.
"""
import functools
import threading

import numpy as np

from ..core.dynamics import rhs
from ..problem import Trajectory, default_grid
from ..settings import DEFAULT

#: runtime parameters (heyoka.par indices), PARS
EPS, ETA, ZETA, XI, ALPHA, U_STOP, U_ESCAPE = range(7)
N_PARS = 7
K_ESCAPE = 1e-14          # escape when k = 1/H^2 falls below this (as numeric.py)
NO_STOP = -1.0            # U_STOP when the problem has no stop_radius: u > 0 never reaches it

def event_kinds(stop):
    """The terminal events' kinds, in the integrator's order."""
    return ("stop_radius", "escape", "escape") if stop else ("escape", "escape")


def equations(planar, alpha=None, frame="ecliptic"):
    """eq. (15) as heyoka (variable, derivative) pairs, parameters as in PARS: planar
    (u, du, k, t) or out-of-plane (u, du, k, t, psi, dpsi); phi is heyoka's time. alpha:
    None = the runtime parameter ALPHA (the judge's choice), or a number compiled in (only
    for benchmarks/bench_numeric.py, which measures that this gains nothing). frame: the thrust
    frame (Direction.frame; compiled in, out of plane only: in the plane the frames agree)."""
    import heyoka as hy
    names = ("u", "du", "k", "t") if planar else ("u", "du", "k", "t", "psi", "dpsi")
    v = hy.make_vars(*names)
    p = [hy.par[i] for i in range(N_PARS)]
    y = list(v) + [0.0, 0.0] if planar else list(v)
    d = rhs(y, p[ALPHA] if alpha is None else float(alpha), p[EPS], p[ETA], p[ZETA],
            0.0 if planar else p[XI], "ecliptic" if planar else frame)
    return list(zip(v, d[:len(v)]))


def build_integrator(planar, tol, stop=True, frame="ecliptic"):
    """Compile the Taylor integrator of eq. (15) with tolerance tol and the terminal events
    stop_radius (u = par U_STOP; only if stop: the events cost ~15 % each per step),
    escape (u = par U_ESCAPE decreasing, k = K_ESCAPE decreasing). Not cached: see TaylorCache."""
    import heyoka as hy
    sys_, specs = system_and_events(planar, stop, frame)
    events = [hy.t_event(e, direction=d) for e, d in specs]
    return hy.taylor_adaptive(sys_, [1.0] * len(sys_), tol=float(tol), pars=[0.0] * N_PARS,
                              t_events=events)


def system_and_events(planar, stop=True, frame="ecliptic"):
    """The equations and the terminal events' (expression, direction): stop_radius (u = par
    U_STOP, either direction; only if stop), escape (u = par U_ESCAPE and k = K_ESCAPE, both
    decreasing). One list for the scalar and the batch integrators."""
    import heyoka as hy
    sys_ = equations(planar, frame=frame)
    u, k = sys_[0][0], sys_[2][0]
    neg, anyd = hy.event_direction.negative, hy.event_direction.any
    specs = [(u - hy.par[U_STOP], anyd)] if stop else []
    specs += [(u - hy.par[U_ESCAPE], neg), (k - K_ESCAPE, neg)]
    return sys_, specs


def frame_key(frame, planar=False):
    """(frame, its part of an integrator's cache key): the ecliptic frame's is empty, so its keys
    (and compiled integrators) are those from before the orbit frame existed; in the plane the
    frames agree, so a planar integrator is the ecliptic frame's."""
    frame = "ecliptic" if planar else frame
    return frame, (() if frame == "ecliptic" else (frame,))


class TaylorCache:
    """Compiled integrators by (shape, stop event, tol, thread); `compiles` counts the compilations."""

    def __init__(self):
        self._store = {}
        self.compiles = 0

    def get(self, key, build):
        """The integrator of `key` (immutable) in this thread, build() the first time."""
        key = (key, threading.get_ident())
        ta = self._store.get(key)
        if ta is None:
            ta = build()
            self._store[key] = ta
            self.compiles += 1
        return ta

    def integrator(self, planar, tol, stop=False, frame="ecliptic"):
        frame, fk = frame_key(frame, planar)
        return self.get((bool(planar), bool(stop), float(tol)) + fk, lambda: build_integrator(planar, tol, stop, frame))


@functools.lru_cache(maxsize=1)
def default_cache():
    """The process's TaylorCache (callers that want their own pass cache=TaylorCache())."""
    return TaylorCache()


def is_planar(problem):
    s = problem.initial
    return s.psi == 0.0 and s.dpsi == 0.0 and all(a.direction is None or a.direction.xi == 0.0
                                                  for a in problem.arcs)


def _arcs(problem):
    """(a, b, last, (eps, eta, zeta, xi)) per arc to integrate, in order (numeric.py's rules)."""
    bounds = problem.arc_bounds
    out = []
    for i, arc in enumerate(problem.arcs):
        a, b = bounds[i], min(bounds[i + 1], problem.phi_end)
        if b <= a and i > 0:
            break
        last = i == len(problem.arcs) - 1 or bounds[i + 1] >= problem.phi_end
        d = arc.direction
        vals = (0.0, 0.0, 0.0, 0.0) if d is None else (problem.eps, d.eta, d.zeta, d.xi)
        out.append((a, b, last, vals))
    return out


def _start(problem, settings, cache):
    """The integrator, set to the problem's initial state and case parameters."""
    planar, stop = is_planar(problem), problem.stop_radius is not None
    ta = (default_cache() if cache is None else cache).integrator(planar, settings.rtol, stop, problem.frame)
    n = 4 if planar else 6
    ta.time = 0.0
    ta.state[:] = problem.initial.as_array()[:n]
    base = (problem.alpha, 1.0 / problem.stop_radius if stop else NO_STOP, settings.escape_u)
    return ta, n, base, event_kinds(stop)


def _check(problem):
    if problem.spacecraft is not None:
        raise ValueError("taylor.propagate integrates eq. (15); a problem with a spacecraft model "
                         "goes to astral.propagate.propagate")


def _set_arc(ta, vals, base):
    ta.pars[:] = vals + base
    ta.reset_cooldowns()


def _outcome(out, ta, kinds):
    """(status, message) of a heyoka outcome: None for reaching the end."""
    import heyoka as hy
    if out == hy.taylor_outcome.time_limit:
        return None
    code = int(out)
    if -len(kinds) <= code < 0:
        kind = kinds[-code - 1]
        return kind, f"{kind} at phi = {ta.time:.6g}"
    where = f" at phi = {ta.time:.6g}" if np.isfinite(ta.time) else ""
    if out == hy.taylor_outcome.err_nf_state:
        return "failed", f"integrator: non-finite state{where}"
    return "failed", f"integrator: {out}{where}"


def _full(states):
    """States (m, 4) planar or (m, 6) -> (m, 6) (psi = dpsi = 0 in the plane)."""
    states = np.atleast_2d(states)
    return np.hstack([states, np.zeros((len(states), 6 - states.shape[1]))])


def propagate(problem, phi=None, points=400, settings=DEFAULT, cache=None):
    """Integrate eq. (15) over the problem's arcs on heyoka; returns a Trajectory at `phi`
    (default: the contract grid of `points` values). A terminal event ends the table at the
    event, whose row is appended. Tolerance: settings.rtol (heyoka's one mixed tolerance).
    A failed integration (heyoka error, non-finite state) is status 'failed' with a message."""
    _check(problem)
    phi = default_grid(problem, points) if phi is None else np.asarray(phi, float)
    out_phi, out_y = [], []
    status, message, nsteps = "ok", "", 0
    try:
        ta, n, base, kinds = _start(problem, settings, cache)
        for a, b, last, vals in _arcs(problem):
            _set_arc(ta, vals, base)
            sel = (phi >= a) & ((phi < b) | (last & (phi <= b)))
            if b <= a:
                out_phi.append(phi[sel])
                out_y.append(np.repeat(_full(ta.state), sel.sum(), axis=0))
                continue
            pts, inv = np.unique(phi[sel], return_inverse=True)
            grid = np.concatenate([[a], pts[pts > a], [b] if not len(pts) or pts[-1] < b else []])
            res = ta.propagate_grid(grid)
            nsteps += res[3]
            ended = _outcome(res[0], ta, kinds)
            # the rows of res[-1] are the grid's up to where the integration stopped
            first = 0 if len(pts) and pts[0] == a else 1
            rows = np.full((len(pts), n), np.nan)
            got = res[-1][first:first + len(pts)]
            rows[:len(got)] = got
            rows = _full(rows)[inv]
            if ended is None:
                out_phi.append(phi[sel])
                out_y.append(rows)
                continue
            keep = np.isfinite(rows[:, 0]) & (phi[sel] <= ta.time)
            out_phi.append(phi[sel][keep])
            out_y.append(rows[keep])
            status, message = ended
            if status != "failed" and (not keep.any() or phi[sel][keep].max() < ta.time):
                out_phi.append(np.array([ta.time]))
                out_y.append(_full(ta.state))
            break
    except Exception as exc:  # noqa: BLE001 -- a failed integration is a Trajectory, not a raise
        status, message = "failed", f"heyoka: {type(exc).__name__}: {exc}"
    P = np.concatenate(out_phi) if out_phi else np.zeros(0)
    Y = np.concatenate(out_y) if out_y else np.zeros((0, 6))
    return Trajectory(phi=P, u=Y[:, 0], du=Y[:, 1], k=Y[:, 2], t=Y[:, 3], psi=Y[:, 4],
                      dpsi=Y[:, 5], method="numeric", status=status, message=message,
                      valid=np.ones(len(P), bool), extra={"nsteps": int(nsteps), "integrator": "heyoka"})


def end_state(problem, settings=DEFAULT, cache=None):
    """The state where the propagation ends (phi_end, or the terminal event):
    (u, du, k, t, psi, dpsi, phi, status) with status 'ok', 'stop_radius', 'escape' or
    'failed' -- the optimizer's cheap call (no output grid)."""
    _check(problem)
    try:
        ta, _n, base, kinds = _start(problem, settings, cache)
        status = "ok"
        for a, b, _last, vals in _arcs(problem):
            _set_arc(ta, vals, base)
            if b <= a:
                continue
            ended = _outcome(ta.propagate_until(b)[0], ta, kinds)
            if ended is not None:
                status = ended[0]
                break
        y = _full(ta.state)[0]
        return (*(float(v) for v in y), float(ta.time), status)
    except Exception:  # noqa: BLE001 -- a failed integration is a status, not a raise
        nan = float("nan")
        return (nan,) * 7 + ("failed",)
