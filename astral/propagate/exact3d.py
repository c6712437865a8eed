"""The exact 3-D judge of planet targets: the power-law thrust problem integrated in
Cartesian coordinates with time as the independent variable (astral.propagate.cartesian's
equations and arc logic, no small-psi approximation), on heyoka (taylor_time's compiled
integrator, the default) or scipy's DOP853 (the independent second opinion).

eq. (15) with psi (taylor / numeric) sets sin psi = psi, cos psi = 1 (eq. (10)); at a
planet's latitude (psi ~ i ~ 0.03 rad at Mars) that is an O(psi^2) ~ 1e-3 relative
position error, far above a refine's 1e-8: a 3-D planet target is judged here.

The end state is returned as a Cartesian position and velocity in the problem's frame (x
along the initial radius vector, z normal to the initial orbit plane), nondimensional.
"""
from typing import NamedTuple

import numpy as np

from ..settings import DEFAULT
from .cartesian import initial_state, power_law_accel, propagate_time_domain


class End3D(NamedTuple):
    """Where the propagation ended: position r (3,), velocity v (3,) [r0, speed unit], time t [T1],
    the unwrapped azimuth phi, status ('ok' or why not) and message."""
    r: np.ndarray
    v: np.ndarray
    t: float
    phi: float
    status: str
    message: str = ""


def trajectory_3d(problem, phi=None, points=400, settings=DEFAULT, integrator="heyoka", cache=None,
                  method="cartesian"):
    """The Trajectory of a constant-mass power-law Problem in the exact 3-D equations
    (cartesian.propagate_time_domain) at phi (default: the contract grid): integrator 'heyoka'
    (taylor_time.power_law_segment, DOP853 when heyoka is missing) or 'scipy' (DOP853)."""
    segment = None
    if integrator == "heyoka":
        from . import heyoka_available
        if heyoka_available():
            from .taylor_time import power_law_segment
            segment = power_law_segment(problem.alpha, problem.eps, settings, cache)
    return propagate_time_domain(problem, power_law_accel(problem.alpha, problem.eps), None, phi=phi, points=points,
                                 settings=settings, method=method, segment=segment)


def end_state_3d(problem, settings=DEFAULT, integrator="heyoka", cache=None):
    """End3D of a constant-mass power-law Problem at its phi_end (azimuth in the initial orbit
    plane). integrator 'heyoka' (taylor_time.power_law_segment) or 'scipy' (DOP853)."""
    if problem.spacecraft is not None:
        raise ValueError("end_state_3d integrates the power-law model; a spacecraft model goes to "
                         "astral.propagate.propagate")
    tr = trajectory_3d(problem, np.array([problem.phi_end]), settings=settings, integrator=integrator, cache=cache)
    nan3 = np.full(3, np.nan)
    if tr.status != "ok" or not len(tr.phi):
        return End3D(nan3, nan3, float("nan"), float(tr.phi[-1]) if len(tr.phi) else float("nan"),
                     tr.status if tr.status != "ok" else "failed", tr.message)
    y = initial_state(tr.u[-1], tr.du[-1], tr.k[-1], tr.psi[-1], tr.dpsi[-1], tr.phi[-1])
    return End3D(y[:3].copy(), y[3:6].copy(), float(tr.t[-1]), float(tr.phi[-1]), "ok")
