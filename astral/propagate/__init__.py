"""Numeric propagators of the exact equations: the judges of every analytic result.

* `numeric`: eq. (15) in phi (DOP853, tolerances from Settings);
* `cartesian`: the exact 3-D equations in time, an independent cross-check;
* `spacecraft`: the variable-mass, tabulated-power model (time domain);
* `propagate(problem, ...)`: the dispatch a caller uses (a problem with a spacecraft
  model goes to `spacecraft`, every other one to `numeric`).
"""
from ..settings import DEFAULT


def propagate(problem, phi=None, points=400, settings=DEFAULT):
    """The numeric Trajectory of a Problem at `phi` (default: the contract grid)."""
    if problem.spacecraft is not None:
        from .spacecraft import propagate_spacecraft
        return propagate_spacecraft(problem, phi=phi, points=points, settings=settings)
    from .numeric import propagate as numeric_propagate
    return numeric_propagate(problem, phi=phi, points=points, settings=settings)
