"""The exact equations of motion with phi as the independent variable.

Thesis eq. (15), re-derived from (10) with u = 1/r, k = 1/H^2, H = r^2 dphi/dt:

    u''   + u (1 + psi'^2) = k - a k u^-2 (zeta + eta u'/u)
    k'    = -2 a eta k^2 u^-3
    psi'' + psi            = a k u^-3 (xi - eta psi')
    t'    = sqrt(k) / u^2

where a is the thrust acceleration in units of mu/r0^2; for the power law of the
thesis a = eps u^alpha (eq. (12)-(15)). Written once, numpy style, so the same function
evaluates on floats, arrays, CasADi symbols and heyoka expressions (design principle 1;
hence k ** 0.5, not np.sqrt, which heyoka expressions do not pass through).
"""
import numpy as np


def thrust_accel(u, alpha, eps):
    """Thrust acceleration eps * u^alpha (thesis eq. (12)-(15)), units mu_sun/r0^2."""
    return eps * u ** alpha


def rhs_accel(u, du, k, psi, dpsi, a, eta, zeta, xi, frame="ecliptic"):
    """Derivatives (u', u'', k', t', psi', psi'') for thrust acceleration a; eq. (15). frame
    'orbit' (Direction.frame): (eta, xi) along the osculating orbit's transverse direction and
    normal, i.e. eq. (15)'s (phi_hat, psi_hat) components turned by the heading chi out of the
    ecliptic, tan chi = psi' (cos psi = 1 as in eq. (15)): eta_s = (eta - xi psi')/s,
    xi_s = (xi + eta psi')/s, s = sqrt(1 + psi'^2); eq. (15c)'s forcing becomes xi s (no eta psi')."""
    if frame == "orbit":
        s = (1.0 + dpsi * dpsi) ** 0.5
        eta, xi = (eta - xi * dpsi) / s, (xi + eta * dpsi) / s
    ddu = k - u * (1.0 + dpsi * dpsi) - a * k / (u * u) * (zeta + eta * du / u)   # eq. (15a)
    dk = -2.0 * a * eta * k * k / (u * u * u)                                    # eq. (15b)
    ddpsi = -psi + a * k / (u * u * u) * (xi - eta * dpsi)                       # eq. (15c)
    dt = k ** 0.5 / (u * u)                                                      # t' = sqrt(k)/u^2
    return du, ddu, dk, dt, dpsi, ddpsi


def rhs(y, alpha, eps, eta, zeta, xi=0.0, frame="ecliptic"):
    """Right-hand side of eq. (15) for y = (u, du/dphi, k, t, psi, dpsi/dphi); frame: rhs_accel."""
    u, du, k, _t, psi, dpsi = y[0], y[1], y[2], y[3], y[4], y[5]
    return rhs_accel(u, du, k, psi, dpsi, thrust_accel(u, alpha, eps), eta, zeta, xi, frame)


def work_rate(u, du, k, a, eta, zeta):
    """dE/dphi from the thrust: (F . v) dt/dphi, for checking energy conservation."""
    sk = np.sqrt(k)
    vr, vt = -du / sk, u / sk
    return a * (zeta * vr + eta * vt) * sk / (u * u)
