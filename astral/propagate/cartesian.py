"""Independent cross-check: the exact 3-D equations in Cartesian coordinates with TIME
as the independent variable,

    r'' = -r/|r|^3 + a(|r|, m) (zeta r_hat + eta phi_hat + xi psi_hat),   m' = -mdot(|r|),

integrated with scipy's DOP853. The local frame is the thesis's spherical frame of
eq. (2)-(3), x = r cos psi cos phi, y = r cos psi sin phi, z = r sin psi:

    r_hat   = ( cos psi cos phi,  cos psi sin phi, sin psi)
    phi_hat = (-sin phi,          cos phi,         0      )    (d r_hat/d phi / cos psi)
    psi_hat = (-sin psi cos phi, -sin psi sin phi, cos psi)    (d r_hat/d psi)

and the thrust components (zeta, eta, xi) are F_r, F_phi, F_psi of eq. (7)-(12); with
Direction.frame 'orbit' they are taken in the osculating orbit's frame instead (orbit_thrust). No
small-psi approximation is made here (eq. (10) and hence eq. (15) set sin psi = psi,
cos psi = 1), so for xi != 0 the two models differ at O(psi^2).

The state also carries phi (the quadrature phi' = (x vy - y vx)/(x^2 + y^2), used only
to unwrap atan2) and the mass ratio m/m0 (constant for the power-law model; the
variable-mass model of astral.propagate.spacecraft uses the same engine). Output at given phi
is found by vectorized Newton iteration on the dense output.
"""
import math
from typing import NamedTuple

import numpy as np
from scipy.integrate import solve_ivp

from ..problem import Trajectory, default_grid
from ..settings import DEFAULT

T_MAX = 1e8          # per-arc time limit in T1; arcs normally end at their phi event
R_MIN = 1e-3         # |r| < 1e-3 r0: fell into the sun, integration stopped ('failed')
M_MIN = 1e-6         # mass ratio m/m0 below this: propellant exhausted ('failed')
NEWTON_ITER = 30


class PolarState(NamedTuple):
    """Thesis variables of a Cartesian state; arrays of shape (n,)."""
    phi: np.ndarray
    u: np.ndarray
    du: np.ndarray
    k: np.ndarray
    t: np.ndarray
    psi: np.ndarray
    dpsi: np.ndarray
    m: np.ndarray


def frame(x, y, z):
    """Local spherical unit vectors r_hat, phi_hat, psi_hat of eq. (2), each a tuple of 3 arrays."""
    rho = np.hypot(x, y)
    r = np.sqrt(rho * rho + z * z)
    cph, sph, cps, sps = x / rho, y / rho, rho / r, z / r
    r_hat = (cps * cph, cps * sph, sps)
    phi_hat = (-sph, cph, 0.0 * x)
    psi_hat = (-sps * cph, -sps * sph, cps)
    return r_hat, phi_hat, psi_hat


def initial_state(u0, du0, k0, psi0=0.0, dpsi0=0.0, phi0=0.0, m0=1.0):
    """(u, du/dphi, k, psi, dpsi/dphi) at phi0 -> y0 = (x, y, z, vx, vy, vz, phi, m), shape (8,).

    dphi/dt = u^2/sqrt(k) (k = 1/H^2, H = r^2 dphi/dt, eq. (11)), dr/dt = -du/sqrt(k),
    dpsi/dt = dpsi u^2/sqrt(k); in the plane: x = 1/u0, vx = -du0/sqrt(k0), vy = u0/sqrt(k0)."""
    r = 1.0 / u0
    sk = math.sqrt(k0)
    phidot = u0 * u0 / sk
    rdot = -du0 / sk
    psidot = dpsi0 * phidot
    (rx, ry, rz), (px, py, pz), (qx, qy, qz) = frame(
        math.cos(psi0) * math.cos(phi0), math.cos(psi0) * math.sin(phi0), math.sin(psi0))
    vt, vn = r * math.cos(psi0) * phidot, r * psidot      # eq. (3)
    return np.array([r * rx, r * ry, r * rz,
                     rdot * rx + vt * px + vn * qx,
                     rdot * ry + vt * py + vn * qy,
                     rdot * rz + vt * pz + vn * qz, phi0, m0])


def _unwrapped_phi(x, y, phi_q):
    """Geometric azimuth atan2(y, x), unwrapped to the branch of the quadrature phi_q."""
    p = np.arctan2(y, x)
    return p + 2.0 * np.pi * np.round((phi_q - p) / (2.0 * np.pi))


def radii(x, y, z):
    """(rho^2, rho, r) of a position; ** 0.5 so that heyoka expressions pass too."""
    rho2 = x * x + y * y
    return rho2, rho2 ** 0.5, (rho2 + z * z) ** 0.5


def orbit_thrust(x, y, z, vx, vy, vz, r, ar, ap, aq):
    """The thrust acceleration (ar radial, ap transverse, aq normal) in the osculating orbit's frame
    (Direction.frame 'orbit'): r_hat, t_hat = h_hat x r_hat, h_hat = r x v / |r x v|. In the ecliptic
    plane (z = vz = 0, h_z > 0) this is eq. (2)'s frame; out of it eq. (2)'s (phi_hat, psi_hat) are
    the orbit's (t_hat, h_hat) turned by the heading chi out of the ecliptic (tan chi = psi' / cos psi,
    psi' = dpsi/dphi): an ecliptic-frame xi has a part xi sin(chi) along t_hat."""
    hx, hy, hz = y * vz - z * vy, z * vx - x * vz, x * vy - y * vx
    hn = (hx * hx + hy * hy + hz * hz) ** 0.5
    hx, hy, hz = hx / hn, hy / hn, hz / hn
    rx, ry, rz = x / r, y / r, z / r
    tx, ty, tz = hy * rz - hz * ry, hz * rx - hx * rz, hx * ry - hy * rx
    return (ar * rx + ap * tx + aq * hx, ar * ry + ap * ty + aq * hy, ar * rz + ap * tz + aq * hz)


def cartesian_rhs(x, y, z, vx, vy, vz, a, eta, zeta, xi, dm, frame="ecliptic"):
    """d/dt (x, y, z, vx, vy, vz, phi, m): gravity plus the thrust acceleration a along
    (eta, zeta, xi) in the local frame of eq. (2), eq. (12), or in the osculating orbit's frame
    (frame 'orbit', orbit_thrust); dm the mass rate. Written once: floats (make_rhs) and heyoka
    expressions (astral.propagate.taylor_time); a = None: none."""
    rho2, rho, r = radii(x, y, z)
    g = -1.0 / (r * r * r)
    ax, ay, az = g * x, g * y, g * z
    if a is not None and frame == "orbit":
        fx, fy, fz = orbit_thrust(x, y, z, vx, vy, vz, r, a * zeta, a * eta, a * xi)
        ax, ay, az = ax + fx, ay + fy, az + fz
    elif a is not None:
        cph, sph, cps, sps = x / rho, y / rho, rho / r, z / r
        ar, ap, aq = a * zeta, a * eta, a * xi
        ax = ax + ar * cps * cph - ap * sph - aq * sps * cph       # eq. (12) in the frame of (2)
        ay = ay + ar * cps * sph + ap * cph - aq * sps * sph
        az = az + ar * sps + aq * cps
    return (vx, vy, vz, ax, ay, az, (x * vy - y * vx) / rho2, dm)


def make_rhs(accel, mdot, eta, zeta, xi, frame="ecliptic"):
    """d/dt of y = (x, y, z, vx, vy, vz, phi, m) for accel(r, m) and mdot(r) (nondimensional)."""
    def fun(t, s):
        x, y, z, vx, vy, vz, _phi, m = s
        if accel is None:
            return cartesian_rhs(x, y, z, vx, vy, vz, None, eta, zeta, xi, 0.0)
        r = math.sqrt(x * x + y * y + z * z)
        return cartesian_rhs(x, y, z, vx, vy, vz, accel(r, m), eta, zeta, xi,
                             0.0 if mdot is None else -mdot(r), frame)
    return fun


def polar_from_cartesian(Y, t):
    """Cartesian states Y (8, n) at times t (n,) -> PolarState (thesis variables, phi unwrapped)."""
    x, y, z, vx, vy, vz, phi_q, m = Y
    rho2 = x * x + y * y
    r = np.sqrt(rho2 + z * z)
    rdot = (x * vx + y * vy + z * vz) / r
    phidot = (x * vy - y * vx) / rho2
    psi = np.arcsin(z / r)
    psidot = (vz * r - z * rdot) / (r * np.sqrt(rho2))   # z = r sin psi
    u = 1.0 / r
    k = 1.0 / (r * r * phidot) ** 2                       # k = 1/H^2, H = r^2 dphi/dt (eq. (11))
    du = -rdot * u * u / phidot                           # du/dphi = -(dr/dt)/(r^2 dphi/dt)
    return PolarState(_unwrapped_phi(x, y, phi_q), u, du, k, np.asarray(t, float), psi,
                      psidot / phidot, m)


def solve(accel, direction, y0, t_span, mdot=None, events=(), rtol=DEFAULT.rtol, atol=DEFAULT.atol,
          t_eval=None):
    """DOP853 over t_span from y0 (8,) with thrust accel(r, m) along direction (None: coast).

    Returns scipy's OdeResult with dense output (sol.sol(t) -> (8, n))."""
    if direction is None:
        fun = make_rhs(None, None, 0.0, 0.0, 0.0)
    else:
        fun = make_rhs(accel, mdot, direction.eta, direction.zeta, direction.xi, direction.frame)
    return solve_ivp(fun, t_span, y0, method="DOP853", rtol=rtol, atol=atol, dense_output=True,
                     events=list(events) or None, t_eval=t_eval)


def states_at_times(sol, t):
    """Solution at times t (n,) -> PolarState; t inside the integrated span."""
    t = np.atleast_1d(np.asarray(t, float))
    return polar_from_cartesian(sol.sol(t), t)


def times_at_phi(sol, phi):
    """Times at which the unwrapped azimuth equals phi (n,): vectorized Newton on the dense
    output, started from interpolation between the integrator's steps (phi(t) increasing)."""
    phi = np.atleast_1d(np.asarray(phi, float))
    steps = polar_from_cartesian(sol.y, sol.t).phi
    t = np.interp(phi, steps, sol.t)
    t0, t1 = sol.t[0], sol.t[-1]
    for _ in range(NEWTON_ITER):
        x, y, z, vx, vy, vz, phi_q, _m = sol.sol(t)
        dt = (_unwrapped_phi(x, y, phi_q) - phi) * (x * x + y * y) / (x * vy - y * vx)
        t = np.clip(t - dt, t0, t1)
        if np.all(np.abs(dt) <= 4e-16 * np.maximum(1.0, np.abs(t))):
            break
    return t


def polar_at_phi(sol, phi):
    """PolarState (u, du/dphi, k, t, psi, dpsi/dphi, m) at the unwrapped azimuths phi (n,)."""
    t = times_at_phi(sol, phi)
    s = states_at_times(sol, t)
    return s._replace(phi=np.atleast_1d(np.asarray(phi, float)))


def power_law_accel(alpha, eps):
    """a(r, m) = eps u^alpha (eq. (12)-(15)), constant mass."""
    return lambda r, m: eps * r ** (-alpha)


def _events(stop_radius, phi_end_arc, escape_radius, m_min=None):
    evs = []
    if stop_radius is not None:
        def stop(t, s):
            return math.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]) - stop_radius
        stop.terminal, stop.direction, stop.kind = True, 0, "stop_radius"
        evs.append(stop)

    def escape(t, s):
        return math.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]) - escape_radius
    escape.terminal, escape.direction, escape.kind = True, 1, "escape"

    def fall(t, s):
        return math.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]) - R_MIN
    fall.terminal, fall.direction, fall.kind = True, -1, "failed"

    m_stop = M_MIN if m_min is None else m_min

    def burnout(t, s):
        return s[7] - m_stop
    burnout.terminal, burnout.direction, burnout.kind = True, -1, "burnout"

    def arc_end(t, s):
        return float(_unwrapped_phi(s[0], s[1], s[6])) - phi_end_arc
    arc_end.terminal, arc_end.direction, arc_end.kind = True, 1, "arc_end"
    return evs + [escape, fall, burnout, arc_end]


class Segment(NamedTuple):
    """One integration from (y, t) to the first terminal event: kind ('arc_end', 'stop_radius',
    'escape', 'failed' = fell below R_MIN, 'burnout') or None (integrator failure or no event
    within T_MAX, message says which); te, ye the event; sol with .t, .y (8, n) at the steps and
    .sol(t) -> (8, n) dense output (None when the segment was asked for no dense output: heyoka's);
    nfev, nsteps the cost."""
    kind: str | None
    te: float
    ye: np.ndarray
    sol: object
    nfev: int
    nsteps: int
    message: str = ""


def scipy_segment(accel, mdot):
    """The DOP853 segment (solve with the events of _events) for accel(r, m), mdot(r)."""
    def segment(direction, y, t, stop_radius, phi_end_arc, settings, m_min, dense=True):
        evs = _events(stop_radius, phi_end_arc, settings.escape_radius, m_min)
        sol = solve(accel, direction, y, (t, t + T_MAX), mdot=mdot, events=evs,
                    rtol=settings.rtol, atol=settings.atol)
        fired = [(e, te, ye) for e, te, ye in zip(evs, sol.t_events, sol.y_events) if len(te)]
        if sol.status < 0 or not fired:
            msg = f"integrator: {sol.message}" if sol.status < 0 else ""
            return Segment(None, math.nan, None, sol, sol.nfev, len(sol.t) - 1, msg)
        ev, te, ye = fired[0]
        return Segment(ev.kind, te[0], ye[0], sol, sol.nfev, len(sol.t) - 1)
    return segment


def propagate_time_domain(problem, accel, mdot=None, phi=None, points=400, m0=1.0,
                          settings=DEFAULT, method="cartesian", m_dry=None, segment=None):
    """Integrate problem's arcs in time (Cartesian + mass) with accel(r, m), mdot(r); map to
    the phi grid. Same contract as astral.propagate.numeric.propagate; extra['m'] is the mass ratio.
    m_dry (mass ratio): when the mass reaches it the engine stops and the rest is a coast
    (extra['burnout_phi']); without it, running out of mass is a failed trajectory.
    segment: the integrator (default scipy_segment(accel, mdot); taylor_time: heyoka's)."""
    segment = scipy_segment(accel, mdot) if segment is None else segment
    coast_after_burnout = m_dry is not None
    burned, burnout_phi = False, None
    phi = default_grid(problem, points) if phi is None else np.asarray(phi, float)
    s0 = problem.initial
    y = initial_state(s0.u, s0.du, s0.k, s0.psi, s0.dpsi, 0.0, m0)
    t = s0.t
    bounds = problem.arc_bounds
    rows, status, message, nfev, nsteps = [], "ok", "", 0, 0
    for i, arc in enumerate(problem.arcs):
        a, b = bounds[i], min(bounds[i + 1], problem.phi_end)
        if b <= a and i > 0:
            break
        last = i == len(problem.arcs) - 1 or bounds[i + 1] >= problem.phi_end
        sel = (phi >= a) & ((phi < b) | (last & (phi <= b)))
        if b <= a:
            rows.append(polar_at_phi_const(y, t, phi[sel]))
            continue
        stop_all = False
        while True:                            # once more after a burn-out: the rest as a coast
            coast = burned or arc.direction is None
            # dense output only for output points inside the arc (at its end: the event state);
            # heyoka's continuous output costs ~25x its steps (end_state_3d: 0.84 against 0.03 ms)
            seg = segment(None if coast else arc.direction, y, t, problem.stop_radius, b, settings,
                          -1.0 if burned else m_dry, dense=bool(np.any(sel & (phi < b))))
            nfev += seg.nfev
            nsteps += seg.nsteps
            if seg.kind is None:
                status = "failed"
                message = seg.message or f"arc {i} did not reach phi = {b:.6g} within t = {T_MAX:g}"
                stop_all = True
                break
            sol, te, ye = seg.sol, np.array([seg.te]), np.asarray(seg.ye)[None, :]
            end = polar_from_cartesian(ye[:1].T, te[:1])
            pts = phi[sel & (phi <= end.phi[0])]
            if seg.kind == "arc_end":
                pts = phi[sel]
                at_b = pts >= b        # the grid point at the arc end: the event state itself
                if (~at_b).any():      # (scipy's dense output of no point fails)
                    rows.append(polar_at_phi(sol, pts[~at_b]))
                if at_b.any():
                    rows.append(polar_at_phi_const(ye[0], te[0], pts[at_b]))
                y, t = ye[0].copy(), te[0]
                break
            if seg.kind == "burnout" and coast_after_burnout:
                if len(pts):
                    rows.append(polar_at_phi(sol, pts))
                sel = sel & (phi > end.phi[0])
                y, t = ye[0].copy(), te[0]
                burned = True
                burnout_phi = float(end.phi[0])
                continue
            if len(pts):
                rows.append(polar_at_phi(sol, pts))
            status = "failed" if seg.kind == "burnout" else seg.kind
            message = {"failed": f"fell below r = {R_MIN:g} at phi = {end.phi[0]:.6g}",
                       "burnout": f"mass exhausted (m/m0 < {M_MIN:g}) at phi = {end.phi[0]:.6g}"
                       }.get(seg.kind, f"{seg.kind} at phi = {end.phi[0]:.6g}")
            if not len(pts) or pts[-1] < end.phi[0]:
                rows.append(end)
            stop_all = True
            break
        if stop_all:
            break
    if rows:
        P = PolarState(*[np.concatenate([np.atleast_1d(r[j]) for r in rows]) for j in range(8)])
    else:
        P = PolarState(*[np.zeros(0)] * 8)
    return Trajectory(phi=P.phi, u=P.u, du=P.du, k=P.k, t=P.t, psi=P.psi, dpsi=P.dpsi,
                      method=method, status=status, message=message,
                      valid=np.ones(len(P.phi), bool),
                      extra={"nfev": nfev, "nsteps": nsteps, "m": P.m, "burnout_phi": burnout_phi})


def polar_at_phi_const(y, t, phi):
    """A zero-length arc: the state y at time t repeated at each phi (n,)."""
    s = polar_from_cartesian(y[:, None], np.array([t]))
    return PolarState(*[np.repeat(c, len(phi)) for c in s])._replace(phi=np.asarray(phi, float))


def propagate_cartesian(problem, phi=None, points=400, settings=DEFAULT, accel=None):
    """Constant-mass cross-check of astral.propagate.numeric.propagate: same Problem, same output contract.

    accel(r, m) overrides the power law eps r^-alpha (units mu/r0^2)."""
    acc = power_law_accel(problem.alpha, problem.eps) if accel is None else accel
    tr = propagate_time_domain(problem, acc, None, phi=phi, points=points, settings=settings)
    tr.extra.pop("m")
    return tr
