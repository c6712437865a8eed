"""Numeric propagators of the exact equations: the judges of every analytic result.

* `taylor`: eq. (15) in phi on heyoka (Taylor method, compiled once per process): the
  default numeric judge;
* `numeric`: eq. (15) in phi with scipy's DOP853: the independent second opinion, and
  the fallback when heyoka is not importable (one warning per process says so);
* `cartesian`: the exact 3-D equations in time, an independent cross-check;
* `spacecraft`: the variable-mass, tabulated-power model (time domain; on heyoka by
  `taylor_time`, or DOP853);
* `propagate(problem, ...)`: the dispatch a caller uses (a problem with a spacecraft
  model goes to `spacecraft`; a problem with out-of-plane motion -- an elevation xi != 0 on
  some arc, or psi0, dpsi0 != 0 -- to `cartesian`'s exact 3-D equations in time (heyoka's
  time-domain integrator, taylor_time, or DOP853); a planar one to eq. (15) on the judge of
  Settings.integrator or of the `integrator` keyword); `end_state(problem, ...)`: the end of
  the propagation only, the optimizer's call.

Why 3-D goes to the Cartesian equations: eq. (15) sets sin psi = psi, cos psi = 1 (eq. (10)),
exact in the ecliptic plane only. Measured on scenarios/out-of-plane.yaml (10 deg elevation,
e0 = 0.2, 3 revolutions): eq. (15) is 9.6e-5 off the exact motion in r and 2.5e-4 in t, which
is 6x semi3's own error there in the orbit frame (1.65e-5), so a judge on eq. (15) reported
the judge's error as the method's (tests/test_exact_judge.py).
"""
import functools
import warnings

import numpy as np

from ..settings import DEFAULT

INTEGRATORS = ("heyoka", "scipy")


@functools.lru_cache(maxsize=1)
def heyoka_available():
    """True when heyoka imports; otherwise False, with one RuntimeWarning per process."""
    try:
        import heyoka  # noqa: F401
        return True
    except ImportError as exc:
        warnings.warn(f"heyoka is not importable ({exc}): the numeric judge falls back to scipy's "
                      "DOP853 (~100x slower; pip install 'heyoka>=7')", RuntimeWarning, stacklevel=3)
        return False


def judge(settings=DEFAULT, integrator=None):
    """'heyoka' or 'scipy': the keyword, else settings.integrator, scipy if heyoka is missing."""
    name = settings.integrator if integrator is None else integrator
    if name not in INTEGRATORS:
        raise ValueError(f"integrator {name!r}: one of {', '.join(INTEGRATORS)}")
    return "heyoka" if name == "heyoka" and heyoka_available() else "scipy"


def propagate(problem, phi=None, points=400, settings=DEFAULT, integrator=None, cache=None):
    """The numeric Trajectory of a Problem at `phi` (default: the contract grid).
    integrator: 'heyoka' or 'scipy' (default: settings.integrator); cache: a
    taylor.TaylorCache (default: the process's)."""
    if problem.spacecraft is not None:
        from .spacecraft import propagate_spacecraft
        return propagate_spacecraft(problem, phi=phi, points=points, settings=settings,
                                    integrator=judge(settings, integrator), cache=cache)
    if not is_planar(problem):
        return exact_3d(problem, phi=phi, points=points, settings=settings, integrator=integrator, cache=cache)
    if judge(settings, integrator) == "heyoka":
        from .taylor import propagate as taylor_propagate
        return taylor_propagate(problem, phi=phi, points=points, settings=settings, cache=cache)
    from .numeric import propagate as numeric_propagate
    return numeric_propagate(problem, phi=phi, points=points, settings=settings)


def is_planar(problem):
    """True when the problem's motion stays in the ecliptic: psi0 = dpsi0 = 0 and no arc has
    an elevation (eq. (15) is exact there; otherwise the judge is exact_3d)."""
    from .taylor import is_planar as planar
    return planar(problem)


def exact_3d(problem, phi=None, points=400, settings=DEFAULT, integrator=None, cache=None):
    """The numeric Trajectory of a constant-mass power-law Problem from the exact 3-D equations
    (exact3d.trajectory_3d: Cartesian, time the independent variable, no small-psi approximation)
    on the judge of Settings.integrator or the keyword; the same output contract as eq. (15)'s
    judges (phi the ecliptic azimuth, psi the latitude)."""
    from .exact3d import trajectory_3d
    name = judge(settings, integrator)
    tr = trajectory_3d(problem, phi, points, settings, name, cache, method="numeric")
    for k in ("m", "burnout_phi"):
        tr.extra.pop(k, None)
    tr.extra.update(integrator=name, equations="cartesian")
    return tr


def end_state(problem, settings=DEFAULT, integrator=None, cache=None):
    """(u, du, k, t, psi, dpsi, phi, status) where the propagation ends (phi_end or the
    terminal event); status 'ok', 'stop_radius', 'escape' or 'failed' (states nan if the
    integration failed before producing one). No output grid: the optimizer's cheap call."""
    if problem.spacecraft is None and is_planar(problem) and judge(settings, integrator) == "heyoka":
        from .taylor import end_state as taylor_end
        return taylor_end(problem, settings=settings, cache=cache)
    tr = propagate(problem, phi=np.array([problem.phi_end]), settings=settings,
                   integrator="scipy" if problem.spacecraft is not None or is_planar(problem) else integrator,
                   cache=cache)
    if not len(tr.phi):
        return (float("nan"),) * 7 + (tr.status,)
    s = tr.end_state()
    return (s.u, s.du, s.k, s.t, s.psi, s.dpsi, float(tr.phi[-1]), tr.status)


def end_state_3d(problem, settings=DEFAULT, integrator=None, cache=None):
    """The exact 3-D end (exact3d.End3D: Cartesian r, v in the problem's frame, t, phi, status) of
    a power-law Problem: the judge of 3-D planet targets (Settings.integrator or the keyword)."""
    from .exact3d import end_state_3d as _end
    return _end(problem, settings=settings, integrator=judge(settings, integrator), cache=cache)
