"""First-order sensitivities of the exact 3-D judge's end state (astral.propagate.exact3d on heyoka).

The 3-D judge integrates the Cartesian equations in time (taylor_time: state x, y, z, vx, vy, vz,
the azimuth ph, the mass m), each arc ended by the event ph = its end azimuth b. Here heyoka
integrates them with their first-order variational equations (heyoka.var_ode_sys) with respect to
the arc's initial position, velocity and azimuth and the thrust parameters (a0 = eps, eta, zeta,
xi) -- constant mass only (MD0 = 0: m stays 1) -- one compiled integrator per tolerance and
thrust frame, and the arcs are chained on the augmented state Y = (x, y, z, vx, vy, vz, ph, t):

* at an arc's end event ph = b, V = d y(t_e) / d(arc start, parameters) at the event's time;
  the event moves with them: d t_e / dq = -V_ph,q / ph', so d Y_e / dq = V_q - f V_ph,q / ph' (the
  t row: -V_ph,q / ph'; a later start time only delays the arc: d t_e / d t_start = 1);
* moving the arc's end b: d Y_e / db = (f, 1) / ph' (f the arc's right-hand side at the event);
* chained: A_i = Phi_{n-1} ... Phi_{i+1}; an arc length len_j moves every later end b.

Inputs (`problem_inputs_3d`): u0, du0, k0, psi0, dpsi0, eps, then per arc (eta, zeta, xi, phi_len);
the start's Cartesian state by central differences of cartesian.initial_state (closed form).
The end state's value is the same propagation's (the variational steps also control the
sensitivities' error: within ~1e-13 of the plain judge's); the refine takes its values from the
plain judge. Checked against central differences of end_state_3d (tests/test_taylor_var.py)."""
from __future__ import annotations

import math

import numpy as np

from ..settings import DEFAULT
from .cartesian import R_MIN, cartesian_rhs, initial_state
from .taylor import default_cache, frame_key

N_Y = 7                       # x, y, z, vx, vy, vz, ph (the mass stays 1: no mass flow)
N_ARGS = N_Y + 4              # the variational arguments: those, then a0 (eps), eta, zeta, xi
STEP = 1e-7                   # central-difference step of initial_state (times |input| + 1)


def build_var_integrator_3d(tol, frame="ecliptic"):
    """The constant-mass power-law Cartesian integrator (taylor_time.build_integrator's equations,
    its parameters) and its first-order variational equations, events: the arc end (ph = PHI_END,
    increasing), escape (r = 1/R_ESC) and the fall (r = R_FALL)."""
    import heyoka as hy
    from .cartesian import radii
    from .taylor_time import A0, ETA, MD0, N_PARS, PC, PHI_END, PS, R_ESC, R_FALL, XI, ZETA
    x, y, z, vx, vy, vz, ph, m = hy.make_vars("x", "y", "z", "vx", "vy", "vz", "ph", "m")
    p = [hy.par[i] for i in range(N_PARS)]
    _rho2, _rho, r = radii(x, y, z)
    factor = p[PC] * r ** p[PS]
    d = cartesian_rhs(x, y, z, vx, vy, vz, p[A0] * factor / m, p[ETA], p[ZETA], p[XI], -p[MD0] * factor, frame)
    sys_ = list(zip((x, y, z, vx, vy, vz, ph, m), d))
    args = [x, y, z, vx, vy, vz, ph, p[A0], p[ETA], p[ZETA], p[XI]]
    vs = hy.var_ode_sys(sys_, args, order=1)
    pos = hy.event_direction.positive
    events = [hy.t_event(ph - p[PHI_END], direction=pos), hy.t_event(r * p[R_ESC] - 1.0, direction=pos),
              hy.t_event(p[R_FALL] / r - 1.0, direction=pos)]
    return hy.taylor_adaptive(vs, [1.0] * 8, tol=float(tol), pars=[0.0] * (PHI_END + 1), t_events=events,
                              compact_mode=True)


def covers_3d(problem):
    """Whether end_state_3d_jac applies: constant mass (no spacecraft model), no stop event, the last
    arc ending at phi_end."""
    return problem.spacecraft is None and problem.stop_radius is None \
        and abs(problem.arc_bounds[-1] - problem.phi_end) <= 1e-15 * max(1.0, abs(problem.phi_end))


def problem_inputs_3d(problem):
    """[u0, du0, k0, psi0, dpsi0, eps] + [eta_i, zeta_i, xi_i, phi_len_i per arc] (a coast's 0, 0, 0)."""
    s = problem.initial
    v = [s.u, s.du, s.k, s.psi, s.dpsi, problem.eps]
    for a in problem.arcs:
        d = a.direction
        v += [0.0, 0.0, 0.0] if d is None else [d.eta, d.zeta, d.xi]
        v.append(a.phi_len)
    return np.array(v, float)


def _start_jacobian(s):
    """d (x, y, z, vx, vy, vz, ph) / d (u0, du0, k0, psi0, dpsi0) of cartesian.initial_state."""
    v0 = np.array([s.u, s.du, s.k, s.psi, s.dpsi], float)
    J = np.empty((N_Y, 5))
    for j in range(5):
        h = STEP * (abs(v0[j]) + 1.0)
        vp, vm = v0.copy(), v0.copy()
        vp[j] += h
        vm[j] -= h
        J[:, j] = (initial_state(*vp)[:N_Y] - initial_state(*vm)[:N_Y]) / (vp[j] - vm[j])
    return J


def end_state_3d_jac(problem, settings=DEFAULT, cache=None):
    """(r (3,), v (3,), t, phi, J (8, len(problem_inputs_3d))) of the exact 3-D end of a problem
    covers_3d accepts -- J the derivatives of (x, y, z, vx, vy, vz, ph, t) -- or None where it does
    not apply or an arc does not reach its end (an escape, a fall, a failure)."""
    import heyoka as hy
    from .taylor_time import A0, ETA, M_STOP, PC, PHI_END, PS, R_ESC, R_FALL, XI, ZETA
    from .cartesian import M_MIN, T_MAX
    if not covers_3d(problem):
        return None
    cache = default_cache() if cache is None else cache
    s0 = problem.initial
    y = initial_state(s0.u, s0.du, s0.k, s0.psi, s0.dpsi, 0.0, 1.0)
    t = float(s0.t)
    eye = np.hstack([np.eye(N_Y), np.zeros((N_Y, N_ARGS - N_Y))])
    bounds = problem.arc_bounds
    phis, dbs, sens = [], [], []
    for i, arc in enumerate(problem.arcs):
        d = arc.direction
        frame = "ecliptic" if d is None else d.frame
        frame, fk = frame_key(frame)
        ta = cache.get(("var3d", float(settings.rtol)) + fk, lambda: build_var_integrator_3d(settings.rtol, frame))
        pars = np.zeros(PHI_END + 1)            # (the segment radii R_LO, R_HI: not in the system)
        if d is not None:
            pars[[A0, ETA, ZETA, XI]] = problem.eps, d.eta, d.zeta, d.xi
        pars[PC], pars[PS] = 1.0, -float(problem.alpha)
        pars[R_ESC], pars[R_FALL], pars[M_STOP] = 1.0 / settings.escape_radius, R_MIN, M_MIN
        pars[PHI_END] = bounds[i + 1]
        try:
            ta.time = t
            ta.state[:8] = y
            V0 = np.zeros((8, N_ARGS))
            V0[:N_Y] = eye
            ta.state[8:] = V0.ravel()
            ta.pars[:] = pars
            ta.reset_cooldowns()
            out = ta.propagate_until(t + T_MAX)[0]
        except Exception:  # noqa: BLE001 -- no sensitivities: the caller falls back to differences
            return None
        if out == hy.taylor_outcome.time_limit or int(out) != -1:     # not the arc-end event
            return None
        y = np.array(ta.state[:8], float)
        t = float(ta.time)
        V = np.array(ta.state[8:], float).reshape(8, N_ARGS)[:N_Y]
        f = np.array(cartesian_rhs(*y[:6], pars[A0] * math.hypot(*y[:3]) ** pars[PS] if d is not None else None,
                                   pars[ETA], pars[ZETA], pars[XI], 0.0, frame)[:N_Y], float)
        phd = f[6]
        if not (np.isfinite(phd) and phd > 0):
            return None
        ft = np.append(f, 1.0)                                        # (f, dt/dt) of Y
        Phi = np.zeros((N_Y + 1, N_Y + 1))                            # d Y_e / d Y_start
        Phi[:, :N_Y] = np.vstack([V[:, :N_Y], np.zeros((1, N_Y))]) - np.outer(ft, V[6, :N_Y]) / phd
        Phi[N_Y, N_Y] = 1.0
        S = np.vstack([V[:, N_Y:], np.zeros((1, 4))]) - np.outer(ft, V[6, N_Y:]) / phd
        phis.append(Phi)
        sens.append(S if d is not None else None)
        dbs.append(ft / phd)
    if not np.all(np.isfinite(y)):
        return None
    n = len(problem.arcs)
    A = [None] * n
    A[n - 1] = np.eye(N_Y + 1)
    for i in range(n - 2, -1, -1):
        A[i] = A[i + 1] @ phis[i + 1]
    J = np.zeros((N_Y + 1, 6 + 4 * n))
    J[:, :5] = (A[0] @ phis[0])[:, :N_Y] @ _start_jacobian(s0)
    ends = [A[i] @ dbs[i] for i in range(n)]                           # d Y_end / d b_{i+1}
    for i in range(n):
        if sens[i] is not None:
            G = A[i] @ sens[i]
            J[:, 5] += G[:, 0]
            J[:, 6 + 4 * i:9 + 4 * i] = G[:, 1:]
        J[:, 9 + 4 * i] = sum(ends[i:])
    return y[:3].copy(), y[3:6].copy(), t, float(y[6]), J
