"""First-order sensitivities of the exact 3-D judge's end state (astral.propagate.exact3d on heyoka).

The 3-D judge integrates the Cartesian equations in time (taylor_time: state x, y, z, vx, vy, vz,
the azimuth ph, the mass m), each arc ended by the event ph = its end azimuth b. Here heyoka
integrates them with their first-order variational equations (heyoka.var_ode_sys) with respect to
the arc's initial position, velocity and azimuth and the thrust parameters (a0 = eps, eta, zeta,
xi) -- constant mass only (MD0 = 0: m stays 1) -- on the judge's own system, events and segments
(taylor_time.build_integrator(variational=True), one per tolerance and thrust frame), and the
arcs are chained on the augmented state Y = (x, y, z, vx, vy, vz, ph, t):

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

from ..core.numdiff import central_jacobian
from ..settings import DEFAULT
from .cartesian import cartesian_rhs, initial_state, power_law_accel
from .taylor_time import power_law_segment
from .taylor_var import chainable, later_products

N_Y = 7                       # x, y, z, vx, vy, vz, ph (the mass stays 1: no mass flow)
N_ARGS = N_Y + 4              # the variational arguments: those, then a0 (eps), eta, zeta, xi (taylor_time.VAR_PARS)
STEP = 1e-7                   # central-difference step of initial_state (times |input| + 1)


def covers_3d(problem):
    """Whether end_state_3d_jac applies: taylor_var.chainable (constant mass, no stop event, the last
    arc ending at phi_end), in or out of the plane."""
    return chainable(problem)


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
    return central_jacobian(lambda v: initial_state(*v)[:N_Y], v0, STEP * (np.abs(v0) + 1.0))


def end_state_3d_jac(problem, settings=DEFAULT, cache=None):
    """(r (3,), v (3,), t, phi, J (8, len(problem_inputs_3d))) of the exact 3-D end of a problem
    covers_3d accepts -- J the derivatives of (x, y, z, vx, vy, vz, ph, t) -- or None where it does
    not apply or an arc does not reach its end (an escape, a fall, a failure). Each arc is the
    judge's own segment (taylor_time.power_law_segment: its parameters, events and arc end) on
    the variational system."""
    if not covers_3d(problem):
        return None
    segment = power_law_segment(problem.alpha, problem.eps, settings, cache, variational=True)
    accel = power_law_accel(problem.alpha, problem.eps)
    s0 = problem.initial
    y = initial_state(s0.u, s0.du, s0.k, s0.psi, s0.dpsi, 0.0, 1.0)
    t = float(s0.t)
    V0 = np.zeros((8, N_ARGS))
    V0[:N_Y, :N_Y] = np.eye(N_Y)
    phis, dbs, sens = [], [], []
    for arc, b in zip(problem.arcs, problem.arc_bounds[1:]):
        d = arc.direction
        seg = segment(d, np.concatenate([y, V0.ravel()]), t, None, b, settings, None, dense=False)
        if seg.kind != "arc_end":                                     # an escape, a fall, a failure
            return None
        y, t = np.array(seg.ye[:8], float), float(seg.te)
        V = np.array(seg.ye[8:], float).reshape(8, N_ARGS)[:N_Y]
        a = None if d is None else accel(math.sqrt(float(np.dot(y[:3], y[:3]))), 1.0)
        f = np.array(cartesian_rhs(*y[:6], a, *((0.0,) * 3 if d is None else (d.eta, d.zeta, d.xi)), 0.0,
                                   "ecliptic" if d is None else d.frame)[:N_Y], float)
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
    A = later_products(phis, N_Y + 1)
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
