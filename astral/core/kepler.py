"""Kepler's problem, once: the eccentric anomaly from the mean anomaly (Newton steps that run
on numpy arrays and CasADi symbols alike), the true anomaly from it, and the exact Kepler
coast in the thesis's state (u, du/dphi, k) with its time law (thesis eq. (23) conic)."""
import numpy as np

from .elements import anomaly_vector

#: Newton steps of the smooth fixed-step solver (from E = M + e sin M the error goes like
#: e^(2^n): 8 steps are at rounding level for the planets, e < 0.21)
KEPLER_NEWTON = 8


def kepler_step(E, M, e):
    """One Newton step on E - e sin E = M."""
    return E - (E - e * np.sin(E) - M) / (1.0 - e * np.cos(E))


def eccentric_anomaly(M, e, steps=KEPLER_NEWTON):
    """E of E - e sin E = M by `steps` Newton steps from E = M + e sin M: smooth in (M, e), no
    branch, so it runs on CasADi symbols (the optimizer's planet conic); for small e."""
    E = M + e * np.sin(M)
    for _ in range(steps):
        E = kepler_step(E, M, e)
    return E


def solve_kepler(M, e, tol=1e-15, maxiter=30):
    """Elliptic Kepler equation E - e sin E = M for E (broadcast arrays, radians, 0 <= e < 1),
    iterated to `tol`. Newton from Danby's start E0 = M + 0.85 e sign(sin M) on M reduced to
    [-pi, pi), which converges for every e < 1; the 2 pi multiple of M is restored."""
    M = np.asarray(M, dtype=float)
    e = np.asarray(e, dtype=float)
    if np.any((e < 0.0) | (e >= 1.0)):
        raise ValueError("solve_kepler needs 0 <= e < 1")
    turns = np.floor((M + np.pi) / (2.0 * np.pi))
    m = M - 2.0 * np.pi * turns                       # in [-pi, pi)
    E = m + 0.85 * e * np.sign(np.sin(m))
    for _ in range(maxiter):
        E_new = kepler_step(E, m, e)
        done = np.all(np.abs(E_new - E) <= tol * (1.0 + np.abs(E_new)))
        E = E_new
        if done:
            break
    return E + 2.0 * np.pi * turns


def true_anomaly(E, e):
    """True anomaly from the eccentric one, unwrapped with E (no atan2 branch jump)."""
    beta = e / (1.0 + np.sqrt(1.0 - e * e))
    return E + 2.0 * np.arctan2(beta * np.sin(E), 1.0 - beta * np.cos(E))


def eccentric_minus_true(C, S):
    """E - theta (eccentric minus true anomaly) from C = e cos(theta), S = e sin(theta), and
    sqrt(1 - e^2): -2 atan[b S / (1 + b C)], b = 1/(1 + sqrt(1-e^2)) (smooth at e = 0, CasADi-safe)."""
    r = np.sqrt(1.0 - (C * C + S * S))
    b = 1.0 / (1.0 + r)
    return -2.0 * np.arctan(b * S / (1.0 + b * C)), r


def kepler_periodic(f, C, S):
    """Bounded part of Kepler's time law P(theta) = [E - e sin E - theta]/n at (f, e), from
    C = e cos(theta), S = e sin(theta) (smooth at e = 0, CasADi-safe): odd in theta, zero mean.
    n = f^(3/2) (1-e^2)^(3/2); E - theta = -2 atan[b S / (1 + b C)], b = 1/(1 + sqrt(1-e^2))."""
    X, r = eccentric_minus_true(C, S)
    n = f ** 1.5 * r ** 3                                # mean motion
    return (X - (S * np.cos(X) + C * np.sin(X))) / n     # [E - e sin E - theta]/n


def kepler_coast(u, du, k, dphi):
    """Exact Kepler arc (no thrust) over dphi from the state (u, du, k): (u, du, k, dt).
    Numpy style, broadcasts, smooth at e = 0, evaluates on CasADi symbols; ellipses (e < 1): an
    open orbit's time is NaN (as on arrays; a Python float's negative ** 1.5 would be complex)."""
    u, du, k = (np.float64(v) if isinstance(v, (float, int)) else v for v in (u, du, k))
    C0, S0 = anomaly_vector(u, du, k)            # e cos theta, e sin theta at the start
    c, s = np.cos(dphi), np.sin(dphi)
    C1, S1 = C0 * c - S0 * s, S0 * c + C0 * s
    n = k ** 1.5 * (1.0 - C0 * C0 - S0 * S0) ** 1.5
    dt = dphi / n + kepler_periodic(k, C1, S1) - kepler_periodic(k, C0, S0)
    return k * (1.0 + C1), -k * S1, k + 0.0 * dphi, dt


def coast_angle(u, du, k, dt):
    """The angle dphi of an exact Kepler coast from the state (u, du, k) that lasts dt: the inverse
    of kepler_coast's time law (numpy arrays; ellipses; dt >= 0). The mean anomaly advances by
    n dt; Kepler's equation (solve_kepler) gives the eccentric, then the true anomaly, unwrapped,
    so dphi grows through whole revolutions. NaN where the orbit is open or dt < 0."""
    u, du, k, dt = (np.asarray(v, float) for v in (u, du, k, dt))
    C0, S0 = anomaly_vector(u, du, k)
    e2 = C0 * C0 + S0 * S0
    ok = (e2 < 1.0) & (k > 0.0) & (dt >= 0.0) & np.isfinite(dt)
    C0, S0 = np.where(ok, C0, 0.0), np.where(ok, S0, 0.0)
    e = np.sqrt(C0 * C0 + S0 * S0)
    th0 = np.arctan2(S0, C0)
    X, r = eccentric_minus_true(C0, S0)
    E0 = th0 + X                                                # the eccentric anomaly
    n = np.where(ok, k, 1.0) ** 1.5 * r ** 3
    E1 = solve_kepler(E0 - e * np.sin(E0) + n * np.where(ok, dt, 0.0), e)
    return np.where(ok, true_anomaly(E1, e) - th0, np.nan)
