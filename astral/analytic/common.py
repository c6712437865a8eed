"""Shared types and helpers of the analytic arc kernels (docs/architecture.md)."""
from typing import NamedTuple, Any


class ArcSolution(NamedTuple):
    """One analytic arc evaluated at phi (measured from the arc start), arrays that
    broadcast over cases x points. t from the arc start; omega relative to the
    arc-start radius vector; escape: the analytic solution left its domain (f <= 0).
    psi, dpsi: None unless the kernel was asked for them (arc_semi(psi=...))."""
    u: Any
    du: Any
    k: Any
    t: Any
    f: Any
    e: Any
    omega: Any
    escape: Any = False
    psi: Any = None          # out-of-plane angle and dpsi/dphi (kernels that carry them: semi)
    dpsi: Any = None
    dlon: Any = None         # the orbit frame's longitude drift over the arc (semi_psi module doc)


def cmul(a, b):
    """Product of two complex numbers given as (re, im) pairs (numpy or CasADi: one formula)."""
    return a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0]
