"""The out-of-plane angle psi (thesis section VII), linearized eccentricity.

psi'' + psi = eps u^(alpha-3) k (xi - eta psi')   (eq. (15c)).  Two-variable expansion:

    Psi0 = A1(phit) cos phi + A2(phit) sin phi                          (eq. (112))
    2 A1' + eta a0 A1 + xi a1 = 0,   2 A2' + eta a0 A2 - xi b1 = 0      (eq. (116))
    Psi1 = xi a0 (the displaced orbit: constant normal thrust tilts the plane by eps xi f^(alpha-2))

with f^(alpha-2)(1 + e cos(phi-omega))^(alpha-3) = a0 + a1 sin phi + b1 cos phi + ... (eq. (114)),
a0 = f^(alpha-2), a1 = (alpha-3) f^(alpha-2) e sin omega, b1 = (alpha-3) f^(alpha-2) e cos omega.

Added here (not in the thesis): the first harmonic of eps U1 (second approximation,
linear.f1_AB) also forces (116) through the O(eps^2) term xi (alpha-3) f^(alpha-3) U1 of
eq. (22). At e0 = 0 it is the same size as a1, b1 (the thrust induces an O(eps)
eccentricity), so without it psi has an O(eps) absolute error, as large as psi itself.
With it: |psi error| = O(eps^2) for e0 = O(eps), psi0, dpsi0 = O(eps).

In the slow clock I (linear.slow_clock) eq. (116) reads dY/dI = -(eta/2) Y + F(I),
Y = A2 - i A1, F = (xi/2)(alpha-3)(h_eff + i k_eff); it is solved by Duhamel's integral
with a fixed Gauss-Legendre rule on [0, I] (cost per point independent of phi).
Initial conditions: psi(0) = A1(0) + eps xi f0^(alpha-2), dpsi(0) = A2(0) + eps A1'(0).
Neglected: O(eps e A) terms of Psi1 and O(e^2) couplings (a2, b2 of eq. (114)).

frame 'orbit' (Direction.frame: the thrust in the osculating orbit's frame): eq. (15c)'s forcing is
xi sqrt(1 + psi'^2), without the eta psi' term (semi_psi's module doc), so the eta a0 A terms of
eq. (116) go (Y decays no more); the in-plane rates keep eta.
"""
from typing import NamedTuple, Any

import numpy as np

from ..core.elements import ecc_vector
from . import linear as L

N_GAUSS = 20
_XG, _WG = np.polynomial.legendre.leggauss(N_GAUSS)
_SG, _WG = 0.5 * (_XG + 1.0), 0.5 * _WG          # nodes and weights on [0, 1]


class PsiSolution(NamedTuple):
    """psi and dpsi/dphi at phi; A1, A2 the slow amplitudes of eq. (112). Arrays broadcast."""
    psi: Any
    dpsi: Any
    A1: Any
    A2: Any


def _forcing(alpha, eps, eta, zeta, xi, f0, ec0, es0, D0, I, u1=True):
    """F(I) = (xi/2)(alpha-3)(h_eff + i k_eff) as (re, im): U0 and eps*U1 first harmonics over f."""
    fa = f0 * np.exp(-2.0 * eta * I)
    E = np.exp((alpha - 1.5) * eta * I)
    dw = -0.5 * (alpha - 2.0) * zeta * I
    c, s = np.cos(dw), np.sin(dw)
    ec, es = E * (ec0 * c - es0 * s), E * (es0 * c + ec0 * s)            # eqs. (90), (91)
    _f1, P, Zr, Zi = L.f1_AB(alpha, eta, zeta, f0, I, D0)
    Wr, Wi = Zr * c + Zi * s, Zi * c - Zr * s                       # Z e^(-i dw)
    g = 0.5 * xi * (alpha - 3.0)
    eps = eps if u1 else 0.0
    return g * (ec + eps * (Wi - P) / fa), g * (es + eps * Wr / fa)


def psi(alpha, eps, eta, zeta, xi, u0, du0, k0, psi0, dpsi0, phi, u1_forcing=True, frame="ecliptic"):
    """psi(phi), dpsi/dphi from the exact state (u0, du0, k0, psi0, dpsi0) at phi = 0; -> PsiSolution.

    numpy arrays broadcast (cases x points); CasADi symbols allowed (alpha a float).
    u1_forcing=False: the thesis's (116) with the U0 harmonics only (to test the addition).
    frame: the thrust frame (module doc: 'orbit' has no eta psi' coupling)."""
    alpha = float(alpha)
    ce = eta if frame == "ecliptic" else 0.0 * eta        # the coupling's eta (eq. (116)'s eta a0 A)
    f0, ec0, es0 = ecc_vector(u0, du0, k0)
    D0 = L.D0_linear(alpha, eta, zeta, f0, ec0, es0)
    I, _x = L.slow_clock(alpha, eta, f0, eps * phi)
    fa2 = f0 ** (alpha - 2.0) * np.exp(-2.0 * (alpha - 2.0) * eta * I)     # f^(alpha-2)
    # initial amplitudes from psi(0), dpsi(0)
    F0r, F0i = _forcing(alpha, eps, eta, zeta, xi, f0, ec0, es0, D0, 0.0 * I, u1_forcing)
    A1_0 = psi0 - eps * xi * f0 ** (alpha - 2.0)
    dA1_0 = f0 ** (alpha - 2.0) * (-0.5 * ce * A1_0 - F0i)                # eq. (116), A1' at 0
    A2_0 = dpsi0 - eps * dA1_0
    # Duhamel: Y(I) = e^(-eta I/2) Y0 + I sum_j w_j e^(-eta I (1 - s_j)/2) F(s_j I)
    Yr, Yi = 0.0, 0.0
    for sj, wj in zip(_SG, _WG):
        Fr, Fi = _forcing(alpha, eps, eta, zeta, xi, f0, ec0, es0, D0, sj * I, u1_forcing)
        m = wj * np.exp(-0.5 * ce * I * (1.0 - sj))
        Yr, Yi = Yr + m * Fr, Yi + m * Fi
    d = np.exp(-0.5 * ce * I)
    Yr, Yi = d * A2_0 + I * Yr, -d * A1_0 + I * Yi
    A2, A1 = Yr, -Yi
    Fr, Fi = _forcing(alpha, eps, eta, zeta, xi, f0, ec0, es0, D0, I, u1_forcing)
    dA1 = fa2 * (-0.5 * ce * A1 - Fi)                                      # eq. (116)
    dA2 = fa2 * (-0.5 * ce * A2 + Fr)
    c, s = np.cos(phi), np.sin(phi)
    ps = A1 * c + A2 * s + eps * xi * fa2                                  # eq. (112) + Psi1
    dps = -A1 * s + A2 * c + eps * (dA1 * c + dA2 * s)
    return PsiSolution(ps, dps, A1, A2)


def psi_domain(alpha, eps, eta, zeta, xi, u0, du0, k0, psi0, dpsi0, phi_end, all_e=False):
    """(ok, reason): section VII holds when e is small (e^2 <= eps, eq. (72)) or xi = O(eps)
    (|xi| <= eps), and psi stays small enough that the neglected (dpsi/dphi)^2 coupling of
    eq. (15a) is below the first approximation's O(eps): amplitude^2 <= eps. Scalars.
    all_e: psi from the all-e averaged solution (semi_psi), where the e condition does not
    apply; the coupling condition does (measured: the coupling's psi error does not shrink
    with eps, tests/test_semi_psi.py)."""
    alpha = float(alpha)
    f0, ec0, es0 = ecc_vector(u0, du0, k0)
    phit = eps * phi_end
    f, ec, es, I, esc = L.slow_linear(alpha, eta, zeta, f0, ec0, es0, phit)
    e_max = max(float(np.hypot(ec0, es0)), float(np.hypot(ec, es)))       # e is monotone in phit
    growth = abs(0.5 * xi * (alpha - 3.0)) * e_max * float(I)          # secular |A| from eq. (116)
    amp = abs(psi0) + abs(dpsi0) + growth + eps * abs(xi) * max(f0 ** (alpha - 2.0), float(f) ** (alpha - 2.0))
    why = []
    if bool(esc) or not np.isfinite(float(I)):
        why.append("the analytic solution escapes (f -> 0) before phi_end")
    if not all_e and e_max * e_max > eps and abs(xi) > eps:
        why.append(f"neither e small (e up to {e_max:.3g}, e^2 > eps = {eps:.3g}) nor xi = O(eps) "
                   f"(|xi| = {abs(xi):.3g}): the out-of-plane torques do not cancel over a revolution")
    if amp * amp > eps:
        why.append(f"psi grows to ~{amp:.3g} (secular part {growth:.3g}), amplitude^2 > eps: "
                   "the (dpsi/dphi)^2 coupling of eq. (15a) is no longer negligible")
    return (not why), "; ".join(why) if why else "ok"
