"""The numeric reference propagator: eq. (15) integrated with scipy's DOP853.

This is the judge every analytic result is measured against. It integrates arc by
arc (the state carries across arc boundaries; a coast has zero thrust), with events
for `stop_radius` and escape, and evaluates the dense output at the requested phi.
"""
import numpy as np
from scipy.integrate import solve_ivp

from ..core.dynamics import rhs
from ..problem import Trajectory, default_grid
from ..settings import DEFAULT


def _events(problem, escape_u):
    evs = []
    if problem.stop_radius is not None:
        target_u = 1.0 / problem.stop_radius

        def stop(phi, y):
            return y[0] - target_u
        stop.terminal = True
        stop.direction = 0
        stop.kind = "stop_radius"
        evs.append(stop)

    def escape(phi, y):
        return min(y[0] - escape_u, y[2] - 1e-14)
    escape.terminal = True
    escape.direction = -1
    escape.kind = "escape"
    evs.append(escape)
    return evs



def propagate(problem, phi=None, points=400, settings=DEFAULT, rtol=None, atol=None):
    """Integrate eq. (15) over the problem's arcs; returns a Trajectory at `phi`
    (default: the contract grid of `points` values). A terminal event (stop_radius,
    escape at settings.escape_radius) ends the table at the event, whose row is
    appended. Tolerances: settings.rtol/atol unless rtol/atol are given. The constant-
    mass power law only: astral.propagate.propagate dispatches a spacecraft model."""
    rtol = settings.rtol if rtol is None else rtol
    atol = settings.atol if atol is None else atol
    if problem.spacecraft is not None:
        raise ValueError("numeric.propagate integrates eq. (15); a problem with a spacecraft model "
                         "goes to astral.propagate.propagate")
    phi = default_grid(problem, points) if phi is None else np.asarray(phi, float)
    y = problem.initial.as_array()
    bounds = problem.arc_bounds
    events = _events(problem, settings.escape_u)
    out_phi, out_y = [], []
    status, message = "ok", ""
    nfev = 0
    for i, arc in enumerate(problem.arcs):
        a, b = bounds[i], min(bounds[i + 1], problem.phi_end)
        if b <= a and i > 0:
            break
        d = arc.direction
        eta, zeta, xi = (0.0, 0.0, 0.0) if d is None else (d.eta, d.zeta, d.xi)
        eps = 0.0 if d is None else problem.eps
        alpha = problem.alpha
        frame = "ecliptic" if d is None else d.frame

        def fun(p, yy):
            return rhs(yy, alpha, eps, eta, zeta, xi, frame)

        last = i == len(problem.arcs) - 1 or bounds[i + 1] >= problem.phi_end
        sel = (phi >= a) & ((phi < b) | (last & (phi <= b)))
        if b > a:
            sol = solve_ivp(fun, (a, b), y, method="DOP853", rtol=rtol, atol=atol,
                            dense_output=True, events=events)
            nfev += sol.nfev
            if sol.status < 0:
                status, message = "failed", f"integrator: {sol.message}"
                break
            end = sol.t[-1]
            fired = [(e, te) for e, te in zip(events, sol.t_events) if len(te)]
            pts = phi[sel & (phi <= end)]
            if len(pts):
                out_phi.append(pts)
                out_y.append(sol.sol(pts).T)
            y = sol.y[:, -1]
            if sol.status == 1 and fired:
                ev, te = fired[0]
                status = ev.kind
                message = f"{ev.kind} at phi = {te[0]:.6g}"
                if not len(pts) or pts[-1] < te[0]:
                    out_phi.append(np.array([te[0]]))
                    out_y.append(sol.y_events[events.index(ev)][:1])
                break
        else:
            out_phi.append(phi[sel])
            out_y.append(np.repeat(y[None, :], sel.sum(), axis=0))
    P = np.concatenate(out_phi) if out_phi else np.zeros(0)
    Y = np.concatenate(out_y) if out_y else np.zeros((0, 6))
    return Trajectory(phi=P, u=Y[:, 0], du=Y[:, 1], k=Y[:, 2], t=Y[:, 3], psi=Y[:, 4],
                      dpsi=Y[:, 5], method="numeric", status=status, message=message,
                      valid=np.ones(len(P), bool), extra={"nfev": nfev, "integrator": "scipy"})
