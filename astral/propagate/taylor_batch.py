"""Many end states at once: eq. (15) on heyoka's SIMD batch integrator.

`end_states(problems, settings)` returns, for each Problem, what `taylor.end_state` returns
(u, du, k, t, psi, dpsi, phi, status), integrating `heyoka.recommended_simd_size()` cases
per call in lock-step lanes (each lane its own alpha, eps, angles, arcs, initial state;
terminal events per lane). Same equations (taylor.equations), same parameters, same
events as the scalar judge; the lanes' results agree with it to ~1e-15 (tests/test_taylor.py).
Measured 10-15x the throughput of a loop of end_state (benchmarks/reports/numeric.md):
for scans and finite-difference Jacobians over many cases, not for one propagation.
"""
import numpy as np

from ..settings import DEFAULT
from .taylor import (
    ALPHA,
    N_PARS,
    NO_STOP,
    U_ESCAPE,
    U_STOP,
    _arcs,
    default_cache,
    system_and_events,
    event_kinds,
    frame_key,
    is_planar,
)

MAX_RESTARTS = 64        # propagate_until calls per arc (each terminal event in a lane: one more)


def build_batch_integrator(planar, tol, stop, size, frame="ecliptic"):
    """The batch twin of taylor.build_integrator (same equations, parameters and events)."""
    import heyoka as hy
    sys_, specs = system_and_events(planar, stop, frame)
    events = [hy.t_event_batch(e, direction=d) for e, d in specs]
    return hy.taylor_adaptive_batch(sys_, np.ones((len(sys_), size)), tol=float(tol),
                                    pars=np.zeros((N_PARS, size)), t_events=events)


def _integrator(cache, planar, tol, stop, size, frame="ecliptic"):
    frame, fk = frame_key(frame, planar)
    return cache.get(("batch", bool(planar), float(tol), bool(stop), int(size)) + fk,
                     lambda: build_batch_integrator(planar, tol, stop, size, frame))


def _run_chunk(ta, chunk, n, kinds, settings):
    """Integrate up to `size` problems of one shape in the lanes of ta; -> list of end tuples."""
    import heyoka as hy
    size = ta.batch_size
    lanes = list(chunk) + [chunk[-1]] * (size - len(chunk))        # pad with a copy
    arcs = [_arcs(p) for p in lanes]
    ta.set_time(0.0)
    ta.state[:] = np.array([p.initial.as_array()[:n] for p in lanes]).T
    pars = np.zeros((N_PARS, size))
    pars[ALPHA] = [p.alpha for p in lanes]
    pars[U_STOP] = [NO_STOP if p.stop_radius is None else 1.0 / p.stop_radius for p in lanes]
    pars[U_ESCAPE] = settings.escape_u
    status = ["ok"] * size
    for j in range(max(len(a) for a in arcs)):
        target = np.array(ta.time, float)
        for i, a in enumerate(arcs):
            if status[i] == "ok" and j < len(a) and a[j][1] > a[j][0]:
                target[i] = a[j][1]
                pars[:4, i] = a[j][3]
        ta.pars[:] = pars
        ta.reset_cooldowns()
        for _again in range(MAX_RESTARTS):
            # a terminal event in one lane interrupts all of them (outcome 'success' in the
            # others): that lane is held at its event time, the others go on
            ta.propagate_until(target)
            interrupted = False
            for i, res in enumerate(ta.propagate_res):
                out = res[0]
                if status[i] != "ok" or out == hy.taylor_outcome.time_limit:
                    continue
                if out == hy.taylor_outcome.success:
                    interrupted = interrupted or ta.time[i] < target[i]
                    continue
                code = int(out)
                status[i] = kinds[-code - 1] if -len(kinds) <= code < 0 else "failed"
                target[i] = ta.time[i] if np.isfinite(ta.time[i]) else 0.0
            if not interrupted:
                break
        else:
            raise RuntimeError("batch: too many event restarts")
    Y = np.vstack([ta.state, np.zeros((6 - n, size))])
    phi = np.array(ta.time, float)
    nan = (float("nan"),) * 7
    return [(*(float(v) for v in Y[:, i]), float(phi[i]), status[i]) if status[i] != "failed"
            or np.all(np.isfinite(Y[:, i])) else nan + ("failed",) for i in range(len(chunk))]


def end_states(problems, settings=DEFAULT, cache=None):
    """[(u, du, k, t, psi, dpsi, phi, status)] of each problem (see taylor.end_state), the
    problems grouped by equation shape and integrated SIMD-width at a time."""
    import heyoka as hy
    cache = default_cache() if cache is None else cache
    problems = list(problems)
    out = [None] * len(problems)
    groups = {}
    for i, p in enumerate(problems):
        if p.spacecraft is not None:
            raise ValueError("end_states integrates eq. (15); a spacecraft model goes to "
                             "astral.propagate.propagate")
        planar = is_planar(p)
        groups.setdefault((planar, p.stop_radius is not None, frame_key(p.frame, planar)[0]), []).append(i)
    size = hy.recommended_simd_size()
    for (planar, stop, frame), idx in groups.items():
        ta = _integrator(cache, planar, settings.rtol, stop, size, frame)
        n = 4 if planar else 6
        for c in range(0, len(idx), size):
            part = idx[c:c + size]
            try:
                ends = _run_chunk(ta, [problems[i] for i in part], n, event_kinds(stop), settings)
            except Exception:  # noqa: BLE001 -- a failed chunk: each case alone on the scalar judge
                from .taylor import end_state
                ends = [end_state(problems[i], settings, cache) for i in part]
            for i, e in zip(part, ends):
                out[i] = e
    return out
