"""First-order sensitivities of the heyoka judge's planar end state (variational equations).

The refine's shooting (astral.optimize.shooting) needs d(end state)/d(decision variables). By
finite differences of the judge each derivative costs a propagation and carries its
rounding (steps ~1e-8: derivatives good to ~1e-5 of their size), which left the refine's SLSQP
taking dozens of steps on that noise. Here heyoka integrates eq. (15) together with its
first-order variational equations (heyoka.var_ode_sys) with respect to the arc's initial state
and the thrust parameters (eps, eta, zeta), one compiled integrator per tolerance (the
TaylorCache of astral.propagate.taylor), and the arcs are chained:

    y_end = F_{n-1}(... F_0(y_0; p_0) ...; p_{n-1}),   arc i over [b_i, b_{i+1}]

* d y_end / d y_0 = A_{-1},  A_i = Phi_{n-1} ... Phi_{i+1} (A_{n-1} = I), Phi_i = d y(b_{i+1}) / d y(b_i);
* d y_end / d p_i = A_i S_i,  S_i = d y(b_{i+1}) / d p_i  (eps enters through every thrust arc);
* a boundary b_{i+1} between arcs i and i + 1 moved: A_i (f_i - f_{i+1}) at y(b_{i+1}) (f the
  right-hand side with the arc's parameters; the last boundary, phi_end: f_{n-1}(y_end)), so
  d y_end / d len_j = sum over the boundaries b_{m+1}, m >= j.

The inputs (`problem_inputs`, `INPUTS`): u0, du0, k0, eps, then per arc (eta, zeta, phi_len)
(a coast's eta, zeta are 0 and its derivatives with respect to them are not used). The end
state's value is the same propagation's (the variational integrator's steps also control the
sensitivities' error, so it is not bit for bit the plain judge's end: within ~1e-13); callers
that need the judge's own value take it from astral.propagate.end_state, as the refine does.
Checked against central differences of the plain judge (tests/test_taylor_var.py)."""
from __future__ import annotations

import numpy as np

from ..core.dynamics import rhs
from ..settings import DEFAULT
from .taylor import EPS, ETA, N_PARS, NO_STOP, ZETA, default_cache, is_planar, system_and_events

N_STATE = 4                   # u, du, k, t (planar)
N_ARGS = N_STATE + 3          # the variational arguments: the state, then par[EPS], par[ETA], par[ZETA]


def build_var_integrator(tol):
    """The planar integrator of eq. (15) and its first-order variational equations with respect to
    the state and (eps, eta, zeta), with the escape events (no stop_radius). Compiled once per
    tolerance (TaylorCache key ('var', tol)); heyoka's disk cache makes later processes' builds cheap."""
    import heyoka as hy
    sys_, specs = system_and_events(True, stop=False)
    args = [v for v, _d in sys_] + [hy.par[EPS], hy.par[ETA], hy.par[ZETA]]
    vs = hy.var_ode_sys(sys_, args, order=1)
    return hy.taylor_adaptive(vs, [1.0, 0.0, 1.0, 0.0], tol=float(tol), pars=[0.0] * N_PARS,
                              t_events=[hy.t_event(e, direction=d) for e, d in specs])


def chainable(problem):
    """Whether a problem's end is its arcs chained to phi_end, each run to its own end: constant
    mass (no spacecraft model), no stop event, the last arc ending at phi_end (the condition of
    end_state_jac here and of exact3d_var.end_state_3d_jac)."""
    return problem.spacecraft is None and problem.stop_radius is None \
        and abs(problem.arc_bounds[-1] - problem.phi_end) <= 1e-15 * max(1.0, abs(problem.phi_end))


def covers(problem):
    """Whether end_state_jac applies: a planar problem that is chainable."""
    return is_planar(problem) and chainable(problem)


def problem_inputs(problem):
    """The Problem's inputs end_state_jac differentiates with respect to: [u0, du0, k0, eps] +
    [eta_i, zeta_i, phi_len_i per arc] (a coast's direction 0, 0)."""
    s = problem.initial
    v = [s.u, s.du, s.k, problem.eps]
    for a in problem.arcs:
        d = a.direction
        v += [0.0 if d is None else d.eta, 0.0 if d is None else d.zeta, a.phi_len]
    return np.array(v, float)


def later_products(phis, n):
    """A_i = Phi_{m-1} ... Phi_{i+1} for i = 0 .. m-1 (A_{m-1} = the n x n identity): d (the end
    state) / d (the state at arc i's end), from the arcs' transition matrices phis (m of them)."""
    A = [np.eye(n)] * len(phis)
    for i in range(len(phis) - 2, -1, -1):
        A[i] = A[i + 1] @ phis[i + 1]
    return A


def _f(y, alpha, p):
    """The right-hand side (u, du, k, t)' with arc parameters p = (eps, eta, zeta)."""
    return np.array(rhs(np.concatenate([y, [0.0, 0.0]]), alpha, *p)[:N_STATE], float)


def end_state_jac(problem, settings=DEFAULT, cache=None):
    """(end (u, du, k, t, phi), J (5, len(problem_inputs))) of a problem end_state_jac covers, or
    None where it does not apply or the propagation does not reach phi_end (an escape, a failure)."""
    import heyoka as hy
    if not covers(problem):
        return None
    ta = (default_cache() if cache is None else cache).get(("var", float(settings.rtol)),
                                                             lambda: build_var_integrator(settings.rtol))
    eye = np.hstack([np.eye(N_STATE), np.zeros((N_STATE, N_ARGS - N_STATE))]).ravel()
    y = problem.initial.as_array()[:N_STATE].astype(float)
    bounds = problem.arc_bounds
    base = (problem.alpha, NO_STOP, settings.escape_u)
    phis, sens, ends, pars = [], [], [], []
    try:
        ta.time = 0.0
        for i, arc in enumerate(problem.arcs):
            d = arc.direction
            p = (0.0, 0.0, 0.0) if d is None else (problem.eps, d.eta, d.zeta)
            ta.state[:N_STATE] = y
            ta.state[N_STATE:] = eye
            ta.pars[:] = (*p, 0.0) + base
            ta.reset_cooldowns()
            if bounds[i + 1] > bounds[i]:
                out = ta.propagate_until(bounds[i + 1])[0]
                if out != hy.taylor_outcome.time_limit:
                    return None
            y = np.array(ta.state[:N_STATE], float)
            V = np.array(ta.state[N_STATE:], float).reshape(N_STATE, N_ARGS)
            phis.append(V[:, :N_STATE])
            sens.append(V[:, N_STATE:])
            ends.append(y)
            pars.append(p)
    except Exception:  # noqa: BLE001 -- no sensitivities: the caller falls back to differences
        return None
    if not np.all(np.isfinite(y)):
        return None
    n = len(problem.arcs)
    alpha = problem.alpha
    A = later_products(phis, N_STATE)            # A[i]: d y_end / d y(b_{i+1})
    J = np.zeros((N_STATE + 1, 4 + 3 * n))
    J[:N_STATE, :3] = (A[0] @ phis[0])[:, :3]     # t0 = 0 is not an input
    jump = [A[i] @ (_f(ends[i], alpha, pars[i]) - _f(ends[i], alpha, pars[i + 1])) for i in range(n - 1)]
    jump.append(_f(ends[-1], alpha, pars[-1]))
    for i in range(n):
        if problem.arcs[i].direction is not None:
            G = A[i] @ sens[i]
            J[:N_STATE, 3] += G[:, 0]
            J[:N_STATE, 4 + 3 * i] = G[:, 1]
            J[:N_STATE, 5 + 3 * i] = G[:, 2]
        J[:N_STATE, 6 + 3 * i] = sum(jump[i:])
        J[N_STATE, 6 + 3 * i] = 1.0              # phi_end = the sum of the arcs' lengths
    return (*(float(v) for v in y), float(ta.time)), J
