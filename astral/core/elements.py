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


def direction_cosines(beta, gamma=0.0):
    """Thrust direction (eta, zeta, xi) = (cos b cos g, sin b cos g, sin g) in the local frame from
    the angle beta (transverse toward radial) and the elevation gamma, radians (contract; thesis
    eq. (12)); numpy or CasADi."""
    cg = np.cos(gamma)
    return np.cos(beta) * cg, np.sin(beta) * cg, np.sin(gamma)


def anomaly_vector(u, du, k):
    """(e cos theta, e sin theta) of the state, theta = phi - omega the true anomaly; eq. (23)."""
    return u / k - 1.0, -du / k


def ecc_vector(u, du, k, phi=0.0):
    """(f, e cos omega, e sin omega) of the state at polar angle phi: the osculating elements in
    the pair (ec, es) = e (cos omega, sin omega) that is smooth at e = 0 (numpy or CasADi)."""
    C, S = anomaly_vector(u, du, k)
    c, s = np.cos(phi), np.sin(phi)
    return k, C * c + S * s, C * s - S * c


def elements_from_state(u, du, k, phi=0.0):
    """(u, du/dphi, k) at phi -> osculating (f, e, omega); inverse of eq. (23).

    omega is returned in (-pi, pi] relative to the unwrapped phi; e = 0 gives omega = 0
    modulo phi (any omega describes a circle)."""
    C, S = anomaly_vector(u, du, k)      # e cos, e sin of theta = phi - omega
    e = np.hypot(C, S)
    theta = np.arctan2(S, C)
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
