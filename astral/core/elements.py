"""Osculating elements in the thesis convention <-> state.

Thesis eq. (23): u = f (1 + e cos(phi - omega)), k = f, so that
du/dphi = -f e sin(phi - omega). f is the inverse semi-latus rectum, omega the
argument of periapsis measured from the initial radius vector. All functions are
numpy-style and broadcast over arrays.
"""
import numpy as np


def state_from_elements(f, e, omega, phi=0.0):
    """(f, e, omega) at polar angle phi -> (u, du/dphi, k); eq. (23)."""
    theta = phi - omega
    u = f * (1.0 + e * np.cos(theta))
    du = -f * e * np.sin(theta)
    return u, du, f


def elements_from_state(u, du, k, phi=0.0):
    """(u, du/dphi, k) at phi -> osculating (f, e, omega); inverse of eq. (23).

    omega is returned in (-pi, pi] relative to the unwrapped phi; e = 0 gives omega = 0
    modulo phi (any omega describes a circle)."""
    ec = u / k - 1.0          # e cos(phi - omega)
    es = -du / k              # e sin(phi - omega)
    e = np.hypot(ec, es)
    theta = np.arctan2(es, ec)
    omega = np.mod(phi - theta + np.pi, 2.0 * np.pi) - np.pi
    return k, e, omega


def physical_from_state(u, du, k):
    """(u, du/dphi, k) -> (r, v_r, v_t), nondimensional: r = 1/u, v_r = -du/sqrt(k),
    v_t = u/sqrt(k) (from H = r^2 dphi/dt = 1/sqrt(k))."""
    sk = np.sqrt(k)
    return 1.0 / u, -du / sk, u / sk


def state_from_physical(r, vr, vt):
    """(r, v_r, v_t) -> (u, du/dphi, k); inverse of physical_from_state. Needs vt > 0."""
    u = 1.0 / r
    k = 1.0 / (r * vt) ** 2
    du = -vr * np.sqrt(k)
    return u, du, k


def add_excess_velocity(vr, vt, vinf, angle):
    """(v_r, v_t) plus a launch excess speed vinf at `angle` (rad) from the transverse
    direction toward the outward radial one (numpy style, CasADi symbols too)."""
    return vr + vinf * np.sin(angle), vt + vinf * np.cos(angle)


def semi_major_axis(f, e):
    """a = p/(1-e^2) = 1/(f (1-e^2)); negative for hyperbolae, inf for parabolae."""
    with np.errstate(divide="ignore"):
        return 1.0 / np.asarray(f * (1.0 - e * e), float)


def energy(u, du, k):
    """Specific orbital energy v^2/2 - 1/r in units of mu/r0."""
    r, vr, vt = physical_from_state(u, du, k)
    return 0.5 * (vr * vr + vt * vt) - u


def kepler_periodic(f, C, S):
    """Bounded part of Kepler's time law P(theta) = [E - e sin E - theta]/n at (f, e), from
    C = e cos(theta), S = e sin(theta) (smooth at e = 0, CasADi-safe): odd in theta, zero mean.
    n = f^(3/2) (1-e^2)^(3/2); E - theta = -2 atan[b S / (1 + b C)], b = 1/(1 + sqrt(1-e^2))."""
    e2 = C * C + S * S
    r = np.sqrt(1.0 - e2)
    b = 1.0 / (1.0 + r)
    X = -2.0 * np.arctan(b * S / (1.0 + b * C))          # E - theta (eccentric minus true anomaly)
    n = f ** 1.5 * r ** 3                                # mean motion
    return (X - (S * np.cos(X) + C * np.sin(X))) / n     # [E - e sin E - theta]/n


def kepler_coast(u, du, k, dphi):
    """Exact Kepler arc (no thrust) over dphi from the state (u, du, k): (u, du, k, dt).
    Numpy style, broadcasts, smooth at e = 0, evaluates on CasADi symbols; ellipses (e < 1)."""
    C0, S0 = u / k - 1.0, -du / k                 # e cos theta, e sin theta at the start
    c, s = np.cos(dphi), np.sin(dphi)
    C1, S1 = C0 * c - S0 * s, S0 * c + C0 * s
    n = k ** 1.5 * (1.0 - C0 * C0 - S0 * S0) ** 1.5
    dt = dphi / n + kepler_periodic(k, C1, S1) - kepler_periodic(k, C0, S0)
    return k * (1.0 + C1), -k * S1, k + 0.0 * dphi, dt
