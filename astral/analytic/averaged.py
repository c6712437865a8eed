"""First approximation for all eccentricities and any alpha (thesis section V, --method first).

The slow solution integrates the averaged equations (averages.rates_fecc) in
y = (q, ec, es, T0, f1, tau1) over phitilde = eps*phi with a fixed-step sixth-order
Runge-Kutta (Butcher 1964, 7 stages), written numpy style so that the same code
runs vectorized over cases and on CasADi symbols:

    q = f^(2-alpha)  (alpha != 2),  q = log f  (alpha = 2)
        dq/dphit = -2 eta (2-alpha) M_(alpha-3)(e)   [or -2 eta M_(-1)]   (eq. (26), (35), (41), (47), (53))
    ec = e cos omega, es = e sin omega                                   (eq. (30), (31) generalized)
    dT0/dphit  = f^(-3/2) (1-e^2)^(-3/2)                                 (docs/notes/thesis-check.md §6.1)
    df1/dphit  = -2(alpha-1) eta f^(alpha-2) f1 + 2(alpha-3) zeta eta f^(2alpha-3), f1(0) = 0  (eq. (102))
    dtau1/dphit = f^(-5/2) (2 zeta f^(alpha-1) - (3/2) f1)              (docs/notes/thesis-check.md §6.3)

q makes the f equation regular up to the analytic escape f -> 0 (alpha < 2), which is
q -> 0 at finite phit. The integration stops (per case) once f < F_STOP * f0 and flags
escape; inside a step q is bounded below so no NaN appears.

Mean initial elements are the osculating elements of the state: f0 = k0,
ec0 = u0/k0 - 1, es0 = du0/k0 (core.elements.ecc_vector; docs/notes/thesis-check.md §1).
"""
import math
from typing import NamedTuple, Any

import numpy as np

from . import averages as av
from ..core.elements import ecc_vector
from .common import ArcSolution

F_STOP = 1e-2      # escape flag once f < F_STOP * f0 (the averaged f reaches 0 at finite phit)
H_RK = 0.1         # RK6 step in units of the slow time scale (time_scale): slow-ODE error < 1e-10 measured
N_MIN = 4          # fewest default steps
N_MAX = 2000       # cap on the default step count (cases that run into the analytic escape)
SERIES_TOL_ODE = 1e-14   # series tail of the averages inside the slow ODE (far below its 1e-10 error)
CHUNK = 16384      # cases per block on the numpy direct path (arrays stay in cache)

# Butcher's 7-stage sixth-order method (order verified in tests/test_first.py)
_A = ((), (1 / 3,), (0.0, 2 / 3), (1 / 12, 1 / 3, -1 / 12), (-1 / 16, 9 / 8, -3 / 16, -3 / 8),
      (0.0, 9 / 8, -3 / 8, -3 / 4, 1 / 2), (9 / 44, -9 / 11, 63 / 44, 18 / 11, 0.0, -16 / 11))
_B = (11 / 120, 0.0, 27 / 40, 27 / 40, -4 / 15, -4 / 15, 11 / 120)


class SlowSolution(NamedTuple):
    """Slow variables at phit (arrays broadcast over cases x points). f, e, omega: mean
    elements; T0: secular time (t ~ T0/eps); tau1: second-order slow time drift;
    ec, es = e cos omega, e sin omega; f1: eq. (102); escape: f fell below F_STOP*f0."""
    f: Any
    e: Any
    omega: Any
    T0: Any
    tau1: Any
    ec: Any = None
    es: Any = None
    f1: Any = None
    escape: Any = False


def _is_sym(*xs):
    return any(av._is_symbolic(x) for x in xs)


def f_from_q(alpha, q, qmin=0.0):
    """f from the regularized variable q (q bounded below by qmin > 0 when given)."""
    if alpha == 2.0:
        return np.exp(q)
    if not (isinstance(qmin, (int, float)) and qmin == 0.0):
        q = np.maximum(q, qmin)
    return q ** (1.0 / (2.0 - alpha))


def q_from_f(alpha, f):
    return np.log(f) if alpha == 2.0 else f ** (2.0 - alpha)


def slow_rhs(alpha, eta, zeta, y, qmin=0.0, e_max=None):
    """d/dphit of y = (q, ec, es, T0, f1, tau1); tuple of 6 arrays (or CasADi scalars).

    One power per evaluation (f from q; f^(alpha-2) = 1/q, the other powers are products),
    the averages as series in e^2 = ec^2 + es^2 (averages.averages3_z; e_max: CasADi bound)."""
    q, ec, es, _T0, f1, _tau1 = y
    if alpha == 2.0:
        lf = q
        f, fa2 = np.exp(q), 1.0
    else:
        if not (isinstance(qmin, (int, float)) and qmin == 0.0):
            q = np.maximum(q, qmin)
        lf = np.log(q) * (1.0 / (2.0 - alpha))                     # log f
        f, fa2 = np.exp(lf), 1.0 / q                                # f^(alpha-2) = 1/q
    e2 = ec * ec + es * es
    m3, ge, gw = av.averages3_z(alpha, e2, e_max, tol=SERIES_TOL_ODE)
    dq = (m3 * eta) * (-2.0 if alpha == 2.0 else -2.0 * (2.0 - alpha))             # eq. (26) gen.
    A, B = (fa2 * eta) * ge, (fa2 * zeta) * gw
    dec = A * ec + B * es                                                             # eq. (30)-(31) gen.
    des = A * es - B * ec
    w = 1.0 - e2
    f15 = np.exp(lf * -1.5)                                                        # f^(-3/2)
    dT0 = f15 / (w * np.sqrt(w))
    fa1 = f * fa2                                                                  # f^(alpha-1)
    df1 = (fa2 * eta) * (f1 * (-2.0 * (alpha - 1.0)) + (zeta * fa1) * (2.0 * (alpha - 3.0)))  # eq. (102)
    dtau1 = np.exp(lf * -2.5) * ((zeta * fa1) * 2.0 - f1 * 1.5)
    return dq, dec, des, dT0, df1, dtau1


_COUPLED = (0, 1, 2, 4)   # q, ec, es, f1 feed the rates; T0 and tau1 are quadratures


def _rk6_step(alpha, eta, zeta, y, H, qmin, e_max=None):
    """One RK6 step; stage values only for the coupled variables (T0, tau1 enter no rate).
    A scalar step H is folded into the tableau coefficients (fewer array operations)."""
    fold = np.ndim(H) == 0 and not _is_sym(H)
    A_, B_ = ((tuple(tuple(a * H for a in row) for row in _A), tuple(b * H for b in _B)) if fold
              else (_A, _B))
    K = []
    for s in range(7):
        if s:
            ys = list(y)
            for i in _COUPLED:
                acc = None
                for a0, a, Kj in zip(_A[s], A_[s], K):
                    if a0 != 0.0:
                        acc = a * Kj[i] if acc is None else acc + a * Kj[i]
                ys[i] = y[i] + (acc if fold else H * acc)
        else:
            ys = y
        K.append(slow_rhs(alpha, eta, zeta, ys, qmin, e_max))
    out = []
    for i, yi in enumerate(y):
        acc = None
        for b0, b, Kj in zip(_B, B_, K):
            if b0 != 0.0:
                acc = b * Kj[i] if acc is None else acc + b * Kj[i]
        out.append(yi + (acc if fold else H * acc))
    return tuple(out), K[0]


def time_scale(alpha, eta, zeta, f0, e0=0.0, phit_max=0.0):
    """Smallest slow time scale 1/lam over the cases on [0, phit_max] (numpy), lam the sum of the
    logarithmic rates of the slow variables at their worst point, estimated from the start:
      q (alpha != 2): q' = -2 eta (2-alpha) M_(alpha-3)(e0), q_min = min(q0, q0 + q' phit_max)
        (floored at 0.02 q0): |q'|/q_min (distance to the analytic escape, or to f -> inf when
        braking at alpha > 2) and 2|eta| M f^(alpha-2) with f^(alpha-2) <= 1/q_min;
      e: |eta Ge| f^(alpha-2) e/(1-e) at the estimated largest e (e -> 1 is singular);
      omega: |zeta Gw| f^(alpha-2).
    With H_RK the measured step count for 1e-10 is 5-11.5 / lam (tests/test_first.py)."""
    eta, zeta, f0, e0 = (np.asarray(v, float) for v in (eta, zeta, f0, e0))
    p = abs(float(phit_max))
    e0c = np.minimum(e0, 0.95)
    M0 = av.M(alpha - 3.0, e0c)
    if alpha == 2.0:
        fa2 = np.ones_like(f0 + eta)
        lam = 2.0 * np.abs(eta) * M0
    else:
        q0 = f0 ** (2.0 - alpha)
        qp = -2.0 * eta * (2.0 - alpha) * M0
        qmin = np.maximum(np.minimum(q0, q0 + qp * p), 0.02 * q0)
        fa2 = 1.0 / qmin
        lam = np.abs(qp) * fa2
    ee = np.minimum(0.95, e0c * np.exp(np.clip(eta * av.Ge(alpha, e0c) * p * fa2, 0.0, 50.0)))
    ee = np.maximum(ee, e0c)
    lam = lam + fa2 * (2.0 * np.abs(eta) * av.M(alpha - 3.0, ee)
                       + np.abs(eta * av.Ge(alpha, ee)) * ee / (1.0 - ee) + np.abs(zeta * av.Gw(alpha, ee)))
    return float(1.0 / max(np.max(lam), 1e-300))


def default_steps(alpha, eta, zeta, f0, phit_max, h=None, e0=0.0, n_max=N_MAX):
    """RK6 step count so that the slow-ODE error is < 1e-9 (tests/test_first.py)."""
    h = H_RK if h is None else h
    ts = time_scale(alpha, eta, zeta, f0, e0, phit_max)
    return int(min(n_max, max(N_MIN, math.ceil(abs(phit_max) / (h * ts)))))


def _initial(alpha, f0, ec0, es0):
    z = 0.0 * f0 * ec0 * es0
    return (q_from_f(alpha, f0) + z, ec0 + z, es0 + z, z, z, z)


def _qmin(alpha, f0):
    # lower bound on q inside a step (alpha < 2): f >= F_STOP^2 f0, so no pow of a negative
    return (F_STOP ** 2 * f0) ** (2.0 - alpha) if alpha < 2.0 else 0.0


def _escaped(alpha, y, f0):
    """Left the domain: f < F_STOP f0 (alpha < 2), f -> infinity (alpha > 2, braking),
    e >= 1, or a non-finite value."""
    q, ec, es = y[0], y[1], y[2]
    ok = np.isfinite(sum(y)) & (ec * ec + es * es < 1.0)
    if alpha < 2.0:
        ok &= q >= (F_STOP * f0) ** (2.0 - alpha)
    elif alpha > 2.0:
        ok &= q > 0.0
    return ~ok


def _integrate(alpha, eta, zeta, f0, ec0, es0, phit, n, e_max=None):
    """y(phit) by n RK6 steps of size phit/n per element (direct path)."""
    y = _initial(alpha, f0, ec0, es0)
    H = phit / n
    sym = _is_sym(eta, zeta, f0, ec0, es0, phit)
    qmin = _qmin(alpha, f0)
    with np.errstate(all="ignore"):
        return _loop(alpha, eta, zeta, y, H, qmin, n, f0, sym, e_max)


def _loop(alpha, eta, zeta, y, H, qmin, n, f0, sym, e_max=None):
    esc = False
    for _ in range(n):
        ynew, _k0 = _rk6_step(alpha, eta, zeta, y, H, qmin, e_max)
        if sym:
            y = ynew
        else:
            esc = esc | _escaped(alpha, ynew, f0)
            y = tuple(np.where(esc, yo, yn) for yo, yn in zip(y, ynew))
    return y, esc


def _integrate_grid(alpha, eta, zeta, f0, ec0, es0, pmax, n):
    """Nodes and rates on a uniform grid 0..pmax: arrays (n+1, 6, *cases), escape (n+1, *cases)."""
    y = tuple(np.asarray(v, float) for v in _initial(alpha, f0, ec0, es0))
    H = pmax / n
    qmin = _qmin(alpha, f0)
    Y, D, E = [], [], []
    esc = np.zeros(np.shape(y[0]), bool)
    with np.errstate(all="ignore"):
        return _grid_loop(alpha, eta, zeta, y, H, qmin, n, f0, Y, D, E, esc)


def _grid_loop(alpha, eta, zeta, y, H, qmin, n, f0, Y, D, E, esc):
    for _ in range(n):
        ynew, d = _rk6_step(alpha, eta, zeta, y, H, qmin)
        Y.append(y), D.append(d), E.append(esc)
        esc = esc | _escaped(alpha, ynew, f0)
        y = tuple(np.where(esc, yo, yn) for yo, yn in zip(y, ynew))
    d = slow_rhs(alpha, eta, zeta, y, qmin)
    Y.append(y), D.append(d), E.append(esc)
    shp = np.broadcast_shapes(*[np.shape(v) for yy in Y for v in yy])
    Y = np.array([[np.broadcast_to(v, shp) for v in yy] for yy in Y])
    D = np.array([[np.broadcast_to(np.asarray(v, float), shp) for v in dd] for dd in D])
    # frozen (escaped) nodes must not carry rates into the interpolation
    E = np.array([np.broadcast_to(v, shp) for v in E])
    D = np.where(E[:, None], 0.0, D)
    return Y, D, E


def _from_nodes(alpha, eta, zeta, f0, Y, E, H, phit):
    """y at phit: one RK6 step of size phit - j H from the grid node j = floor(phit/H)
    (vectorized over points; 7 rate evaluations per point whatever phit)."""
    n = Y.shape[0] - 1
    cases = Y.shape[2:]
    shp = np.broadcast_shapes(cases, np.shape(phit))
    p = np.broadcast_to(phit, shp)
    j = np.clip(np.floor(p / H).astype(int), 0, n)
    lead = (n + 1,) + (1,) * (len(shp) - len(cases)) + cases
    take = lambda A: np.take_along_axis(np.broadcast_to(A.reshape(lead), (n + 1,) + shp), j[None], axis=0)[0]
    y = tuple(take(Y[:, i]) for i in range(Y.shape[1]))
    esc = take(E)
    with np.errstate(all="ignore"):
        ynew, _ = _rk6_step(alpha, eta, zeta, y, p - j * H, _qmin(alpha, f0))
        esc = esc | _escaped(alpha, ynew, f0)
    return tuple(np.where(esc, yo, yn) for yo, yn in zip(y, ynew)), esc


def slow_solution(alpha, eta, zeta, f0, e0, omega0, phit, n_steps=None):
    """Mean elements and slow times at phit = eps*phi; all but alpha broadcast (numpy) or
    are CasADi 1x1 symbols. n_steps: RK6 steps over [0, max phit] (default: error < 1e-9).

    numpy with several points per case: one integration on a grid of n_steps nodes, then one
    RK6 step from the nearest node below each point (cost per point independent of phit and
    of the number of revolutions)."""
    return slow_solution_ecc(alpha, eta, zeta, f0, e0 * np.cos(omega0), e0 * np.sin(omega0),
                            phit, n_steps)


def slow_solution_ecc(alpha, eta, zeta, f0, ec0, es0, phit, n_steps=None, e_max=None):
    """slow_solution with the initial (ec0, es0) = e0 (cos omega0, sin omega0): smooth at e0 = 0.
    e_max: CasADi path only, a Python bound on e along the arc: the averages as series in e^2
    (a polynomial, no quadrature; valid only while e <= e_max); numpy picks the series itself."""
    alpha = float(alpha)
    sym = _is_sym(eta, zeta, f0, ec0, es0, phit)
    if sym:
        n = 40 if n_steps is None else int(n_steps)
        y, esc = _integrate(alpha, eta, zeta, f0, ec0, es0, phit, n, e_max)
        return _pack(alpha, y, False, f0)
    eta, zeta, f0, ec0, es0, phit = (np.asarray(v, float) for v in (eta, zeta, f0, ec0, es0, phit))
    cases = np.broadcast_shapes(eta.shape, zeta.shape, f0.shape, ec0.shape, es0.shape)
    full = np.broadcast_shapes(cases, phit.shape)
    pmax = float(np.max(np.abs(phit))) if phit.size else 0.0
    many = int(np.prod(full)) > int(np.prod(cases)) and np.min(phit) >= 0.0 and pmax > 0.0
    if many:
        n = n_steps or default_steps(alpha, eta, zeta, f0, pmax, None, np.sqrt(ec0 * ec0 + es0 * es0))
        Y, D, E = _integrate_grid(alpha, eta, zeta, f0, ec0, es0, pmax, n)
        y, esc = _from_nodes(alpha, eta, zeta, f0, Y, E, pmax / n, phit)
        return _pack(alpha, y, esc, f0)
    n = n_steps or default_steps(alpha, eta, zeta, f0, pmax, None, np.sqrt(ec0 * ec0 + es0 * es0))
    size = int(np.prod(full))
    if size > CHUNK:
        # cache-sized blocks of cases (same n for every block): ~1.5x faster on 1e5 cases
        args = [np.broadcast_to(v, full).ravel() for v in (eta, zeta, f0, ec0, es0, phit)]
        parts = [_integrate(alpha, *(a[i:i + CHUNK] for a in args), n) for i in range(0, size, CHUNK)]
        y = tuple(np.concatenate([np.broadcast_to(pt[0][j], (min(CHUNK, size - i),))
                                  for pt, i in zip(parts, range(0, size, CHUNK))]).reshape(full) for j in range(6))
        esc = np.concatenate([np.broadcast_to(pt[1], (min(CHUNK, size - i),))
                              for pt, i in zip(parts, range(0, size, CHUNK))]).reshape(full)
        return _pack(alpha, y, esc, np.broadcast_to(f0, full))
    y, esc = _integrate(alpha, eta, zeta, f0, ec0, es0, np.broadcast_to(phit, full), n)
    return _pack(alpha, tuple(np.broadcast_to(v, full) for v in y), np.broadcast_to(esc, full), f0)


def _pack(alpha, y, esc, f0):
    q, ec, es, T0, f1, tau1 = y
    f = f_from_q(alpha, q, _qmin(alpha, f0) if not _is_sym(q) else 0.0)
    e = np.sqrt(ec * ec + es * es)
    omega = np.arctan2(es, ec)
    return SlowSolution(*(av.unwrap(v) for v in (f, e, omega, T0, tau1, ec, es, f1)), esc)


def arc(alpha, eps, eta, zeta, u0, du0, k0, phi, n_steps=None, e_max=None):
    """First approximation on one arc (contract of docs/architecture.md), -> ArcSolution.

    u = f(1 + e cos(phi - omega)), du = -f e sin(phi - omega), k = f; t from timing.py.
    e_max: see slow_solution_ecc (CasADi series averages)."""
    from .timing import time_of_flight_ecc
    f0, ec0, es0 = ecc_vector(u0, du0, k0)
    s = slow_solution_ecc(alpha, eta, zeta, f0, ec0, es0, eps * phi, n_steps, e_max)
    C = s.ec * np.cos(phi) + s.es * np.sin(phi)     # e cos(phi - omega)
    S = s.ec * np.sin(phi) - s.es * np.cos(phi)     # e sin(phi - omega)
    u = s.f * (1.0 + C)                           # eq. (23)
    du = -s.f * S
    t = time_of_flight_ecc(eps, phi, s, f0, ec0, es0)
    u, du, t = (av.unwrap(v) for v in (u, du, t))
    return ArcSolution(u=u, du=du, k=s.f, t=t, f=s.f, e=s.e, omega=s.omega, escape=s.escape)
