"""The thesis's closed-form first approximations for alpha in {0, 1, 1.5, 2, 3} (eqs. (32)-(58)).

Corrected where the thesis is wrong (tests/test_closed.py proves each against the
general averaged path): (34) integration limits (sign), (40) the bracket is
sqrt(1-e^2) + e^2/2, (46) log[1 - c phit/sqrt(f0)], (49) numerator
sqrt(1-e^2) - (1-e^2), (51) f = f0 [(1 - sqrt(1-e0^2))/(1 - sqrt(1-e^2))]^2.
Where the thesis gives phit(e) (alpha = 0, 1, 2), e(phit) is found by vectorized
bisection (monotone, 80 halvings: exact to rounding). Needs e0 > 0 and eta != 0 where
it divides by them (alpha = 0, 1, 2 invert phit(e); alpha = 1.5 divides by eta and e0).
numpy only (the optimizer uses averaged.slow_solution).
"""
from typing import NamedTuple, Any

import numpy as np
from scipy.special import beta as _beta, betainc, ellipe, ellipk


class ClosedSolution(NamedTuple):
    """Mean elements at phit from the closed forms; arrays broadcast over cases x points."""
    f: Any
    e: Any
    omega: Any


def _one_minus_s(e):
    """1 - sqrt(1 - e^2) without cancellation."""
    return e * e / (1.0 + np.sqrt(1.0 - e * e))


def _invert(phit_of_e, phit, lo, hi, increasing):
    """e with phit_of_e(e) = phit by bisection on [lo, hi] (arrays, broadcast)."""
    lo, hi = np.broadcast_arrays(np.asarray(lo, float), np.asarray(hi, float), np.asarray(phit, float))[:2]
    lo, hi = lo.copy(), hi.copy()
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        g = phit_of_e(mid) - phit
        up = (g < 0) if increasing else (g > 0)
        lo, hi = np.where(up, mid, lo), np.where(up, hi, mid)
    return 0.5 * (lo + hi)


def _int_e53(e):
    """int_0^e x^(5/3)/sqrt(1-x^2) dx = (1/2) B(4/3, 1/2) I_(e^2)(4/3, 1/2)."""
    return 0.5 * _beta(4 / 3, 0.5) * betainc(4 / 3, 0.5, e * e)


def phit_alpha0(eta, f0, e0, e):
    """Eq. (34), corrected limits: phit = 2 f0^2 (1-e0^2)^2/(3 eta e0^(8/3)) int_e^e0 x^(5/3)/sqrt(1-x^2) dx."""
    return 2 * f0 ** 2 * (1 - e0 ** 2) ** 2 / (3 * eta * e0 ** (8 / 3)) * (_int_e53(e0) - _int_e53(e))


def phit_alpha1(eta, f0, e0, e):
    """Eq. (40), corrected: phit = f0(1-e0^2)/(eta (1-s0)^2) {[s + e^2/2] - [s0 + e0^2/2]}, s = sqrt(1-e^2)."""
    c = f0 * (1 - e0 ** 2) / (eta * _one_minus_s(e0) ** 2)
    return c * ((np.sqrt(1 - e * e) + e * e / 2) - (np.sqrt(1 - e0 * e0) + e0 * e0 / 2))


def phit_alpha2(eta, e0, e):
    """Eq. (52): phit = (1/eta) [log((1-s)/(1-s0)) + s - s0], s = sqrt(1-e^2)."""
    return (np.log(_one_minus_s(e) / _one_minus_s(e0)) + np.sqrt(1 - e * e) - np.sqrt(1 - e0 * e0)) / eta


def closed_form(alpha, eta, zeta, f0, e0, omega0, phit):
    """(f, e, omega) at phit for alpha in {0, 1, 1.5, 2, 3}; eqs. (32)-(58), corrected."""
    alpha = float(alpha)
    eta, zeta, f0, e0, omega0, phit = (np.asarray(v, float) for v in (eta, zeta, f0, e0, omega0, phit))
    if alpha == 0.0:
        e = _invert(lambda x: phit_alpha0(eta, f0, e0, x), phit, 0.0 * e0, e0, increasing=False)
        f = f0 * (1 - e0 ** 2) / (1 - e ** 2) * (e / e0) ** (4 / 3)              # eq. (33)
        omega = omega0 - (2 / 3) * zeta / eta * np.log(e / e0)                   # eq. (32)
    elif alpha == 1.0:
        e = _invert(lambda x: phit_alpha1(eta, f0, e0, x), phit, 0.0 * e0, e0, increasing=False)
        f = (f0 * (1 - e0 ** 2) / _one_minus_s(e0) ** 2
             * _one_minus_s(e) ** 2 / (1 - e ** 2))                              # eq. (39)
        omega = omega0 - zeta / eta * np.log(e / e0)                             # eq. (38)
    elif alpha == 1.5:
        m = 2 * e0 / (1 + e0)                                                    # k^2, k = modulus
        K, E = ellipk(m), ellipe(m)
        c = 2 * eta * E / (np.pi * (1 - e0) * np.sqrt(1 + e0))
        e = e0 + 0.0 * phit                                                      # eq. (44)
        f = (np.sqrt(f0) - c * phit) ** 2                                        # eq. (45)
        omega = omega0 + (zeta / eta * (1 - e0) / (e0 * E) * (K - (1 + e0) / e0 * (K - E))
                          * np.log(1 - c * phit / np.sqrt(f0)))                  # eq. (46), corrected
    elif alpha == 2.0:
        e = _invert(lambda x: phit_alpha2(eta, e0, x), phit, e0, 1.0 + 0.0 * e0, increasing=True)
        f = f0 * (_one_minus_s(e0) / _one_minus_s(e)) ** 2                       # eq. (51), corrected
        omega = omega0 + 0.0 * phit                                              # eq. (50)
    elif alpha == 3.0:
        g = 1 + 2 * eta * f0 * phit
        f = f0 / g                                                               # eq. (56)
        omega = omega0 - 0.25 * zeta / eta * np.log(g)                           # eq. (57)
        e = e0 * g ** 0.75                                                       # eq. (58)
    else:
        raise ValueError(f"no closed form for alpha = {alpha}; use averaged.slow_solution")
    return ClosedSolution(*np.broadcast_arrays(f, e, omega))


def printed(alpha, eta, zeta, f0, e0, omega0, phit):
    """The formulas as printed where they differ (for the errata tests): (34) sign, (40), (46), (51)."""
    eta, zeta, f0, e0, omega0, phit = (np.asarray(v, float) for v in (eta, zeta, f0, e0, omega0, phit))
    if alpha == 0.0:     # eq. (34) as printed: limits e0 .. e
        return lambda e: -phit_alpha0(eta, f0, e0, e)
    if alpha == 1.0:     # eq. (40) as printed: (2/3)(e^2 + 2) sqrt(1-e^2) + e^2/2, with the leading minus
        c = f0 * (1 - e0 ** 2) / (eta * _one_minus_s(e0) ** 2)
        b = lambda x: (2 / 3) * (x * x + 2) * np.sqrt(1 - x * x) + x * x / 2
        return lambda e: -c * (b(e0) - b(e))
    if alpha == 1.5:     # eq. (46) as printed: log[sqrt(f0) - c phit]
        m = 2 * e0 / (1 + e0)
        K, E = ellipk(m), ellipe(m)
        c = 2 * eta * E / (np.pi * (1 - e0) * np.sqrt(1 + e0))
        return omega0 + (zeta / eta * (1 - e0) / (e0 * E) * (K - (1 + e0) / e0 * (K - E))
                         * np.log(np.sqrt(f0) - c * phit))
    if alpha == 2.0:     # eq. (51) as printed: the ratio (1 - s0)/(1 - s0) = 1
        return f0 + 0.0 * phit
    raise ValueError(alpha)
