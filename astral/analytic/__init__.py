"""Analytic propagators: `first` (all e, section V), `linear` (VI.b), `second` (VI.c,
corrected; hybrid all-e U0 when e0^2 is not small against eps), `semi` (second-order
averaging of the osculating elements, all e < 0.9, O(eps^2) in r and O(eps) in absolute t:
semi.py, issue 10).

`propagate(problem, ...)` chains the arcs of a Problem through the single-arc kernels
(docs/architecture.md), treats coasts as exact Kepler arcs, adds psi (section VII) for
thrust with a normal component, locates a `stop_radius` event, and flags every point
that leaves the method's domain of validity.
"""
import numpy as np
from scipy.optimize import brentq

from ..core.elements import elements_from_state
from ..core.kepler import kepler_coast
from ..problem import Trajectory
from ..settings import DEFAULT
from .methods import METHODS, SEMI_PSI
from .validity import DomainReport



def use_hybrid(e0, eps):
    """Second approximation: the all-e U0 (hybrid) unless e0^2 << eps (thesis eq. (72));
    'much smaller' is taken as e0^2 <= eps/10."""
    return bool(e0 * e0 > 0.1 * eps)


def kernel(method, e0=0.0, eps=0.0):
    """The single-arc kernel for a method (a Python-level branch, never symbolic)."""
    if method == "first":
        from .averaged import arc
        return arc
    if method == "linear":
        from .linear import arc_linear
        return arc_linear
    if method == "second":
        from .linear import arc_second
        hybrid = use_hybrid(e0, eps)
        return lambda *a, **kw: arc_second(*a, hybrid=hybrid, **kw)
    if method == "semi":
        from .semi import arc_semi
        return arc_semi
    if method == "semi3":
        from .semi import arc_semi
        return lambda *a, **kw: arc_semi(*a, order=3, **kw)
    raise ValueError(f"unknown analytic method {method!r}; expected one of {', '.join(METHODS)}")


def default_method(problem):
    """The most accurate analytic method: `semi` (second-order averaging) wherever its table
    domain holds (e0 < 0.9), else the corrected second approximation (all-e U0 hybrid).

    Measured against the numeric propagator (max over the arc; tau = 0.25, alpha 1.4/2/2.6/3,
    eps 0.005 and 0.02; alpha 0: tau = 0.18, eps 0.00125/0.0025; 0 and 45 deg; e0 = 0, 2 eps,
    0.1, 0.3; 80 rows: scripts/semi_measure.py vs-second): the absolute time error of semi is
    1.6-208x smaller than second's in every row (second's time is first order); in r semi is
    1.0-167x better in 66 rows (equal at alpha 3) and worse in 14, all at alpha 2-2.6 with small
    e0 where both are O(eps^2): 1.1-1.3x at alpha 2, e0 = 0; 1.5-2.8x at alpha 2.6, e0 <= 2 eps
    (e.g. 2.2e-4 vs 9.4e-5 at eps = 0.005); 1.4x and 6.6x at alpha 2.6, e0 = 0.1, eps = 0.02,
    where second (hybrid) is 7-11x worse in t. The time of flight being what missions
    optimize, semi is the default everywhere in its table domain.
    """
    return method_for(float(elements_from_state(problem.initial.u, problem.initial.du, problem.initial.k)[1]))


def method_for(e0):
    """The default analytic method for an arc starting at eccentricity e0 (default_method's rule;
    the optimizer uses it too): semi inside its table domain, else second."""
    from .semi_tables import E_TABLE
    return "semi3" if e0 < E_TABLE else "second"


class _Arc:
    """One arc of the chained solution: its start (phi, state) and an evaluator."""

    def __init__(self, method, problem, index, phi_a, phi_b, state):
        self.arc = problem.arcs[index]
        self.index, self.a, self.b = index, phi_a, phi_b
        self.state = state                   # (u, du, k, t, psi, dpsi) at phi_a
        self.problem = problem
        self.method = method
        u0, du0, k0 = state[:3]
        self.f0, self.e0, _ = elements_from_state(u0, du0, k0, 0.0)
        if self.arc.direction is not None:
            self.kern = kernel(method, self.e0, problem.eps)

    def __call__(self, loc):
        """u, du, k, t, e, escape, psi, dpsi at local phi `loc` (array, from the arc start)."""
        u0, du0, k0, t0, psi0, dpsi0 = self.state
        loc = np.asarray(loc, float)
        if self.arc.direction is None:         # coast: an exact Kepler arc
            e = elements_from_state(u0, du0, k0, 0.0)[1]
            with np.errstate(invalid="ignore"):     # an open orbit (e >= 1): NaN time, escape below
                u, du, k, dt = kepler_coast(u0, du0, k0, loc)
            t = t0 + dt
            esc = np.zeros(loc.shape, bool) | (e >= 1.0)
            # psi'' + psi = 0 when no thrust (eq. (15c), small psi)
            psi = psi0 * np.cos(loc) + dpsi0 * np.sin(loc)
            dpsi = -psi0 * np.sin(loc) + dpsi0 * np.cos(loc)
            return u, du, k, t, np.broadcast_to(e, loc.shape), esc, psi, dpsi
        d, p = self.arc.direction, self.problem
        out_of_plane = d.xi != 0.0 or psi0 != 0.0 or dpsi0 != 0.0
        if out_of_plane and self.method in SEMI_PSI:       # psi from the same averaged solution
            sol = self.kern(p.alpha, p.eps, d.eta, d.zeta, u0, du0, k0, loc, psi=(d.xi, psi0, dpsi0),
                            frame=d.frame)
        else:
            sol = self.kern(p.alpha, p.eps, d.eta, d.zeta, u0, du0, k0, loc)
        u, du, k = (np.broadcast_to(np.asarray(x, float), loc.shape) for x in (sol.u, sol.du, sol.k))
        # t(0) = 0 exactly (the Kepler terms P(theta0) - P(theta0) leave rounding residue)
        t = t0 + np.where(loc == 0.0, 0.0, np.broadcast_to(np.asarray(sol.t, float), loc.shape))
        e = np.broadcast_to(np.asarray(sol.e, float), loc.shape)
        esc = np.broadcast_to(np.asarray(sol.escape, bool), loc.shape)
        if sol.psi is not None:
            psi = np.broadcast_to(np.asarray(sol.psi, float), loc.shape)
            dpsi = np.broadcast_to(np.asarray(sol.dpsi, float), loc.shape)
        elif out_of_plane:
            from .outofplane import psi as psi_fn
            ps = psi_fn(p.alpha, p.eps, d.eta, d.zeta, d.xi, u0, du0, k0, psi0, dpsi0, loc, frame=d.frame)
            psi = np.broadcast_to(np.asarray(ps.psi, float), loc.shape)
            dpsi = np.broadcast_to(np.asarray(ps.dpsi, float), loc.shape)
        else:
            psi = dpsi = np.zeros(loc.shape)
        return u, du, k, t, e, esc, psi, dpsi


def _chain(problem, method):
    """The arcs with their start states (each arc starts at the previous arc's end)."""
    bounds = problem.arc_bounds
    st = problem.initial
    state = (st.u, st.du, st.k, st.t, st.psi, st.dpsi)
    arcs = []
    for i in range(len(problem.arcs)):
        a, b = bounds[i], min(bounds[i + 1], problem.phi_end)
        if i > 0 and b <= a:
            break
        arc = _Arc(method, problem, i, a, b, state)
        arcs.append(arc)
        if b >= problem.phi_end:
            break
        u, du, k, t, _e, esc, psi, dpsi = arc(np.array([b - a]))
        if esc[0] or not np.isfinite(u[0]):
            break
        state = (float(u[0]), float(du[0]), float(k[0]), float(t[0]), float(psi[0]), float(dpsi[0]))
    return arcs


def _arc_of(arcs, phi, last_end):
    """Index of the arc each phi falls in (-1: beyond the chained arcs)."""
    idx = np.full(len(phi), -1)
    for j, arc in enumerate(arcs):
        upper = (phi < arc.b) | ((j == len(arcs) - 1) & (arc.b >= last_end) & (phi <= arc.b))
        idx[(phi >= arc.a) & upper] = j
    return idx


def propagate(problem, phi=None, points=400, method=None, settings=DEFAULT):
    """Analytic trajectory of a Problem at `phi` (default: the contract grid). Returns a
    Trajectory whose `valid` marks the points inside the method's domain of validity and
    whose `warnings` say why the others are not (thresholds from `settings`)."""
    method = method or default_method(problem)
    if method not in METHODS:
        raise ValueError(f"unknown analytic method {method!r}; expected one of {', '.join(METHODS)}")
    phi = np.linspace(0.0, problem.phi_end, int(points)) if phi is None else np.asarray(phi, float)
    arcs = _chain(problem, method)
    n = len(phi)
    cols = [np.full(n, np.nan) for _ in range(8)]
    U, DU, K, T, E, ESC, PSI, DPSI = cols
    ESC = np.zeros(n, bool)
    which = _arc_of(arcs, phi, problem.phi_end)
    report = DomainReport(settings)
    for j, arc in enumerate(arcs):
        sel = np.nonzero(which == j)[0]
        if not len(sel):
            continue
        u, du, k, t, e, esc, psi, dpsi = arc(phi[sel] - arc.a)
        U[sel], DU[sel], K[sel], T[sel], E[sel], ESC[sel], PSI[sel], DPSI[sel] = u, du, k, t, e, esc, psi, dpsi
        if arc.arc.direction is not None:
            d = arc.arc.direction
            psi_check = None
            if d.xi != 0.0 or arc.state[4] != 0.0 or arc.state[5] != 0.0:
                from .outofplane import psi_domain
                u0, du0, k0, _t0, psi0, dpsi0 = arc.state
                psi_check = psi_domain(problem.alpha, problem.eps, d.eta, d.zeta, d.xi, u0, du0, k0,
                                       psi0, dpsi0, arc.b - arc.a, all_e=method in SEMI_PSI)
            report.check_arc(method, problem.alpha, problem.eps, d, arc.e0, u, e, esc, phi[sel], sel,
                             psi_check)
    status, message = "ok", ""
    # outside every analytic domain: no finite state, u <= 0 or k <= 0 (r "beyond infinity"),
    # or a mean eccentricity >= 1: the table ends before the first such point
    with np.errstate(invalid="ignore"):
        broken = ~np.isfinite(U) | ~np.isfinite(T) | (U <= 0) | (K <= 0) | (E >= 1) | (which < 0)
    keep = ~broken
    if broken.any() or ESC.any():
        status, message = "escape", "the analytic solution escapes (f -> 0) before the end"
        if broken.any():
            j = np.nonzero(broken)[0][0]
            keep[j:] = False
            if j < n and which[j] >= 0:
                message = (f"the analytic solution leaves its domain (u <= 0, f <= 0 or e >= 1) "
                           f"near phi = {phi[j]:.4g}; the table ends there")
        if ESC.any():
            keep[np.nonzero(ESC)[0][0] + 1:] = False
    # stop_radius: end the table at the event, located by root finding on the arc
    if problem.stop_radius is not None and keep.any():
        rs = problem.stop_radius
        r = 1.0 / U
        sign0 = np.sign(1.0 / problem.initial.u - rs)
        crossed = np.nonzero(keep & (np.sign(r - rs) != sign0))[0]
        if len(crossed) and sign0 != 0:
            jpt = crossed[0]
            arc = arcs[which[jpt]]
            lo = max(phi[jpt - 1] if jpt > 0 else arc.a, arc.a)

            def g(p):
                return 1.0 / arc(np.array([p - arc.a]))[0][0] - rs
            ph_ev = brentq(g, lo, phi[jpt], xtol=1e-13) if g(lo) * g(phi[jpt]) < 0 else phi[jpt]
            vals = arc(np.array([ph_ev - arc.a]))
            keep[jpt:] = False
            status, message = "stop_radius", f"stop_radius reached at phi = {ph_ev:.6g}"
            mask = report.valid_mask(n)
            phi = np.append(phi, ph_ev)
            U, DU, K, T, E, ESC, PSI, DPSI = (np.append(c, v[0]) for c, v in
                                              zip((U, DU, K, T, E, ESC, PSI, DPSI), vals))
            keep = np.append(keep, True)
            report_valid = np.append(mask, mask[jpt])
        else:
            report_valid = report.valid_mask(n)
    else:
        report_valid = report.valid_mask(n)
    valid = keep & ~ESC & report_valid
    warnings = report.messages(keep[:n])
    return Trajectory(phi=phi[keep], u=U[keep], du=DU[keep], k=K[keep], t=T[keep], psi=PSI[keep],
                      dpsi=DPSI[keep], method=method, status=status, message=message,
                      valid=valid[keep], warnings=warnings,
                      extra={"eps_local": problem.eps * U[keep] ** (problem.alpha - 2.0)})
