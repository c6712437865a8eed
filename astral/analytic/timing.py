"""Time of flight of the first approximation at O(1) cost per point (docs/notes/thesis-check.md §6.1, 6.3).

    t(phi) = T0(phit)/eps + P(theta; f, e) - P(-omega0; f0, e0) + tau1(phit)

T0 and tau1 are slow variables integrated with the slow solution (averaged.py):
dT0/dphit = f^(-3/2) (1-e^2)^(-3/2), dtau1/dphit = f^(-5/2) (2 zeta f^(alpha-1) - 3/2 f1).
tau1 enters as it is (an O(1) time: t' = sqrt(K)/U^2 with K = f + eps f1 and
<U> = f + eps (f1 - zeta f^(alpha-1)) gives t' = f^(-3/2) + eps dtau1/dphit at e = 0).

P is the bounded part of Kepler's time law at frozen slow variables,
P(theta) = [E - e sin E - theta]/n, n = f^(3/2) (1-e^2)^(3/2),
E - theta = -2 atan[b e sin(theta) / (1 + b e cos(theta))], b = 1/(1 + sqrt(1-e^2)),
written in C = e cos theta, S = e sin theta so it is smooth at e = 0 (CasADi-safe).
"""
import numpy as np

from ..core.kepler import kepler_periodic


def time_of_flight_ecc(eps, phi, slow, f0, ec0, es0, tau1=True):
    """t(phi) from the arc start; slow: averaged.SlowSolution at eps*phi, (f0, ec0, es0) the initial
    mean elements with ec0 = e0 cos omega0, es0 = e0 sin omega0. Broadcasts like slow."""
    C = slow.ec * np.cos(phi) + slow.es * np.sin(phi)       # e cos(phi - omega)
    S = slow.ec * np.sin(phi) - slow.es * np.cos(phi)       # e sin(phi - omega)
    t = slow.T0 / eps + kepler_periodic(slow.f, C, S) - kepler_periodic(f0, ec0, -es0)
    return t + slow.tau1 if tau1 else t


def time_of_flight(eps, phi, slow, f0, e0, omega0, tau1=True):
    """t(phi) = T0/eps + P(phi - omega; f, e) - P(-omega0; f0, e0) + tau1; see module doc."""
    return time_of_flight_ecc(eps, phi, slow, f0, e0 * np.cos(omega0), e0 * np.sin(omega0), tau1)
