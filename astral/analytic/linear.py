"""Linearized-eccentricity first approximation (thesis VI.b) and the corrected second
approximation (VI.c), --method linear / second (hybrid: all-e U0 + corrected U1).

Everything is written in the slow "clock" I(phit) = int_0^phit f^(alpha-2) dphit', for
which the linearized slow equations (79), (88), (89), (102) and the corrected A, B
equations (docs/notes/thesis-check.md §5.1) are linear with constant coefficients:

    f  = f0 exp(-2 eta I)                    (eq. (79): d ln f/dI = -2 eta)
    e  = e0 exp((alpha - 3/2) eta I)         (eq. (89))
    omega = omega0 - ((alpha-2)/2) zeta I    (eq. (88))
    f1 = 2(alpha-3) zeta eta f^(alpha-1) I   (eq. (102) with f1(0) = 0; = corrected (109), (110))
    I  = f0^(alpha-2) phit g(x),  x = 2(2-alpha) eta f0^(alpha-2) phit,  g(x) = -log1p(-x)/x

so eqs. (80), (81), (90), (91), (109) and the corrected alpha = 2 forms are one formula
(g(0) = 1 is the alpha = 2 / eta = 0 limit, no cancellation near alpha = 2). The
analytic escape (alpha < 2) is x -> 1.

Second approximation, U = U0 + eps U1, K = f + eps f1 (docs/notes/thesis-check.md §5.1, corrected):
    U1 = (1 - cos phi) P + A sin(phi-omega) + B cos(phi-omega),  P = f1 - zeta f^(alpha-1)
    dA/dphit = lam A + mu P cos w + W sin w,  dB/dphit = lam B + mu P sin w - W cos w
    lam = ((2alpha-7)/2) eta f^(alpha-2)   [printed (100)-(101): -((2alpha-5)/2) eta f^(alpha-2)]
With Z = (A + iB) e^(-i omega0) this is dZ/dI = lam' Z + f0^(alpha-1) (c0 + c1 I) e^(nu' I),
solved in closed form with the entire functions E1(z) = (e^z-1)/z, E2(z) = (e^z(z-1)+1)/z^2.
Initial conditions (corrected): f1(0) = 0, U1(0) = 0, U0_phit(0) + U1_phi(0) = 0, so the mean
elements equal the osculating ones and Z(0) = -D0, D0 = U0_phit(0).

Numpy path: every argument broadcasts (cases x points). CasADi path: eps, eta, zeta,
u0, du0, k0, phi may be SX/MX (no branch on their values; smooth forms, if_else only
between two equal analytic expressions).
"""
import math

import numpy as np

from . import averages as av
from ..core.elements import ecc_vector
from .common import ArcSolution
from .common import cmul as _cmul

import casadi as _ca

X_SERIES = 1e-3     # |x| below which g(x) = -log1p(-x)/x is summed as a series (error < x^6)
Z_SERIES2 = 1.0     # |z|^2 below which E1, E2 are summed as Taylor series (error < 1/20!)
N_SERIES = 18


def _sym(*xs):
    return any(av._is_symbolic(x) for x in xs)


def _where(c, a, b):
    """Elementwise select; casadi if_else on symbols."""
    if _sym(c, a, b):
        return _ca.if_else(c, a, b)
    return np.where(c, a, b)


# --- slow clock ---------------------------------------------------------------------

def _g(x):
    """g(x) = -log1p(-x)/x = 1 + x/2 + x^2/3 + ..., smooth through x = 0."""
    small = np.abs(x) < X_SERIES
    ser = 1.0 + x * (1 / 2 + x * (1 / 3 + x * (1 / 4 + x * (1 / 5 + x / 6))))
    xs = _where(small, 0.5, x)
    return _where(small, ser, -np.log1p(-xs) / xs)


def slow_clock(alpha, eta, f0, phit):
    """(I, x): I = int_0^phit f^(alpha-2) (linearized f, eq. (79)), x = 2(2-alpha) eta f0^(alpha-2) phit.

    The analytic solution exists for x < 1 (x -> 1: f -> 0 for alpha < 2, f -> inf for alpha > 2)."""
    fa = f0 ** (alpha - 2.0)
    x = 2.0 * (2.0 - alpha) * eta * fa * phit
    if not _sym(x):
        x = np.where(x < 1.0, x, np.nan)      # beyond the analytic escape: NaN, flagged
    return fa * phit * _g(x), x


def slow_linear(alpha, eta, zeta, f0, ec0, es0, phit):
    """Linearized mean elements at phit: (f, ec, es, I, escape), ec + i es = e e^(i omega); eqs. (80), (81), (90), (91)."""
    alpha = float(alpha)
    I, x = slow_clock(alpha, eta, f0, phit)
    f = f0 * np.exp(-2.0 * eta * I)                       # eq. (80), (81)
    E = np.exp((alpha - 1.5) * eta * I)                   # eq. (91): e/e0
    dw = -0.5 * (alpha - 2.0) * zeta * I                  # eq. (90): omega - omega0
    c, s = np.cos(dw), np.sin(dw)
    ec, es = E * (ec0 * c - es0 * s), E * (es0 * c + ec0 * s)
    esc = False if _sym(x) else ~(x < 1.0)
    return f, ec, es, I, esc


def linear_rates(alpha, eta, zeta, f, ec, es):
    """(df, dh, dk)/dphit of the linearized first approximation (eqs. (79), (88), (89))."""
    fa2 = f ** (alpha - 2.0)
    ge, gw = (alpha - 1.5) * eta, 0.5 * (alpha - 2.0) * zeta
    return -2.0 * eta * f * fa2, fa2 * (ge * ec + gw * es), fa2 * (ge * es - gw * ec)


# --- complex helpers on (re, im) pairs, so that one formula also runs on CasADi ---------

def _cexp(a):
    m = np.exp(a[0])
    return m * np.cos(a[1]), m * np.sin(a[1])


def _E12(z):
    """(E1(z), E2(z)) as (re, im) pairs: E1 = (e^z-1)/z = sum z^n/(n+1)!, E2 = (e^z(z-1)+1)/z^2 = sum z^n/(n!(n+2))."""
    zr, zi = z
    r2 = zr * zr + zi * zi
    small = r2 < Z_SERIES2
    # Taylor series (Horner)
    c1 = [1.0 / math.factorial(n + 1) for n in range(N_SERIES + 1)]
    c2 = [1.0 / (math.factorial(n) * (n + 2)) for n in range(N_SERIES + 1)]
    s1, s2 = (c1[-1] + 0 * zr, 0 * zr), (c2[-1] + 0 * zr, 0 * zr)
    for n in range(N_SERIES - 1, -1, -1):
        s1 = _cmul(s1, z)
        s1 = (s1[0] + c1[n], s1[1])
        s2 = _cmul(s2, z)
        s2 = (s2[0] + c2[n], s2[1])
    # direct formulas with a safe denominator where the series is used
    zsr, zsi = _where(small, 1.0, zr), _where(small, 0.0, zi)
    d = zsr * zsr + zsi * zsi
    inv = (zsr / d, -zsi / d)
    ez = _cexp((zsr, zsi))
    n1 = (ez[0] - 1.0, ez[1])
    d1 = _cmul(n1, inv)
    n2 = _cmul(ez, (zsr - 1.0, zsi))
    d2 = _cmul(_cmul((n2[0] + 1.0, n2[1]), inv), inv)
    E1 = (_where(small, s1[0], d1[0]), _where(small, s1[1], d1[1]))
    E2 = (_where(small, s2[0], d2[0]), _where(small, s2[1], d2[1]))
    return E1, E2


# --- second approximation: f1, A, B -------------------------------------------------

def lam_coef(alpha, eta, printed=False):
    """lam / f^(alpha-2): corrected (2alpha-7)/2 eta; printed eqs. (100)-(101): -(2alpha-5)/2 eta."""
    return (-(2.0 * alpha - 5.0) if printed else (2.0 * alpha - 7.0)) * 0.5 * eta


def D0_linear(alpha, eta, zeta, f0, ec0, es0, printed=False):
    """D0 = U0_phit at phi = 0 (linearized rates); printed: the thesis's sign of the omega' term."""
    fa1 = f0 ** (alpha - 1.0)
    sw = -1.0 if printed else 1.0
    return fa1 * (-2.0 * eta * (1.0 + ec0) + (alpha - 1.5) * eta * ec0 + sw * 0.5 * (alpha - 2.0) * zeta * es0)


def f1_AB(alpha, eta, zeta, f0, I, D0, printed=False):
    """(f1, P, Zr, Zi): eq. (102) and the corrected A, B equations solved in the clock I;
    Z = (A + iB) e^(-i omega0), Z(0) = -D0 (IC U1(0) = 0, U0_phit(0) + U1_phi(0) = 0)."""
    fa1 = f0 ** (alpha - 1.0) * np.exp(-2.0 * (alpha - 1.0) * eta * I)        # f^(alpha-1)
    f1 = 2.0 * (alpha - 3.0) * zeta * eta * fa1 * I                           # eq. (109)/(110) corrected, a = 0
    P = f1 - zeta * fa1
    lam = lam_coef(alpha, eta, printed)
    # (mu P - i W)/(f^(alpha-2) f^(alpha-1)) = c0 + c1 I
    c0 = (-0.5 * (alpha - 2.0) * zeta * zeta, 0.5 * (10.0 * alpha - 23.0) * zeta * eta)
    c1 = ((alpha - 2.0) * (alpha - 3.0) * zeta * zeta * eta, -(6.0 * alpha - 11.0) * (alpha - 3.0) * zeta * eta * eta)
    # exponent of the forcing relative to e^(lam I): kappa - lam, kappa = -2(alpha-1) eta - i (alpha-2) zeta/2
    nu = (-2.0 * (alpha - 1.0) * eta - lam, -0.5 * (alpha - 2.0) * zeta)
    z = (nu[0] * I, nu[1] * I)
    E1, E2 = _E12(z)
    F = (c0[0] * E1[0] - c0[1] * E1[1], c0[0] * E1[1] + c0[1] * E1[0])
    G = (c1[0] * E2[0] - c1[1] * E2[1], c1[0] * E2[1] + c1[1] * E2[0])
    a = f0 ** (alpha - 1.0)
    el = np.exp(lam * I)
    Zr = el * (-D0 + a * (F[0] * I + G[0] * I * I))
    Zi = el * (a * (F[1] * I + G[1] * I * I))
    return f1, P, Zr, Zi


def _u1(P, Zr, Zi, dw, phi):
    """U1 and dU1/dphi: (1-cos phi) P + Re[-i Z e^(i(phi - dw))], P sin phi + Re[Z e^(i(phi-dw))]."""
    c, s = np.cos(phi - dw), np.sin(phi - dw)
    re = Zr * c - Zi * s
    im = Zr * s + Zi * c
    return (1.0 - np.cos(phi)) * P + im, P * np.sin(phi) + re


# --- time ----------------------------------------------------------------------------

W_DIVDIFF = 1e-4     # |v - u| below which (E1(v) - E1(u))/(v - u) is E2((u+v)/2) (error < w^2/24 relative)
TIME_MODES = ("closed", "all-e")


def _E1(z):
    """E1(z) = (e^z - 1)/z = int_0^1 e^(z t) dt for real z (numpy or CasADi): _E12's real part."""
    return _E12((z, 0.0 * z))[0][0]


def _E2(z):
    """E2(z) = (e^z (z-1) + 1)/z^2 = int_0^1 t e^(z t) dt = E1'(z) for real z: _E12's real part."""
    return _E12((z, 0.0 * z))[1][0]


def _divdiff_E1(u, v):
    """(E1(v) - E1(u))/(v - u) = int_0^1 t e^(u t) E1((v-u) t) dt, smooth through v = u."""
    w = v - u
    small = np.abs(w) < W_DIVDIFF
    ws = _where(small, 1.0, w)
    return _where(small, _E2(0.5 * (u + v)), (_E1(v) - _E1(u)) / ws)


def slow_times_closed(alpha, eta, zeta, f0, ec0, es0, I, e2_terms=True):
    """(T0, tau1) in closed form along the linearized solution, in the clock I (module doc).

    T0 = int f^(-3/2) (1-e^2)^(-3/2) dphit with the all-e f to O(e0^2): ln f = ln f_L + delta,
    d delta/dI = -2 eta (alpha-2) delta - 2 eta m1 e^2, m1 = (alpha-3)(alpha-4)/4 (M_(alpha-3) = 1 + m1 e^2),
    e^2 = e0^2 exp((2alpha-3) eta I); so dT0/dI = f_L^(1/2-alpha) (1 - 3 delta/2 + 3 e^2/2) + O(e0^4):
        T0 = f0^(1/2-alpha) [I E1((2a-1) eta I) + (3/2) e0^2 I E1((4a-4) eta I)
                             + 3 m1 eta e0^2 I^2 (E1((4a-4) eta I) - E1(3 eta I)) / ((4a-7) eta I)].
    tau1 (e^0 level, f1 of eq. (102) along f_L): dtau1/dI = zeta f_L^(-3/2) (2 - 3(alpha-3) eta I),
        tau1 = zeta f0^(-3/2) [2 I E1(3 eta I) - 3(alpha-3) eta I^2 E2(3 eta I)].
    The neglected terms are O(e0^4) relative in T0 (time error O(e0^4/eps)) and O(e0^2) in tau1.
    e2_terms=False: the e^0 T0 alone (error O(e0^2/eps), docs/notes/thesis-check.md §6.2; for comparison)."""
    a = float(alpha)
    z0 = ec0 * ec0 + es0 * es0
    eI = eta * I
    T0 = I * _E1((2.0 * a - 1.0) * eI)
    if e2_terms:
        m1 = 0.25 * (a - 3.0) * (a - 4.0)
        u, v = 3.0 * eI, (4.0 * a - 4.0) * eI
        T0 = T0 + z0 * I * (1.5 * _E1(v) + 3.0 * m1 * eI * _divdiff_E1(u, v))
    T0 = f0 ** (0.5 - a) * T0
    tau1 = zeta * f0 ** -1.5 * I * (2.0 * _E1(3.0 * eI) - 3.0 * (a - 3.0) * eI * _E2(3.0 * eI))
    return T0, tau1


def _time(alpha, eps, eta, zeta, f0, ec0, es0, phi, slow=None, mode="all-e", lin=None):
    """t from the arc start by timing.time_of_flight_ecc: T0/eps + Kepler periodic part + tau1
    (docs/notes/thesis-check.md §6.1, 6.3). mode 'all-e': T0, tau1 (and f, e, omega in the periodic part) from the
    all-e slow solution (RK6); 'closed': slow_times_closed along the linearized elements lin = (f, ec, es, I)."""
    from .timing import time_of_flight_ecc
    if mode == "closed":
        from .averaged import SlowSolution
        f, ec, es, I = lin
        T0, tau1 = slow_times_closed(alpha, eta, zeta, f0, ec0, es0, I)
        s = SlowSolution(f, None, None, T0, tau1, ec, es)
        return time_of_flight_ecc(eps, phi, s, f0, ec0, es0)
    if mode != "all-e":
        raise ValueError(f"time must be True, False or one of {TIME_MODES}, not {mode!r}")
    from .averaged import slow_solution_ecc
    s = slow_solution_ecc(alpha, eta, zeta, f0, ec0, es0, eps * phi) if slow is None else slow
    return time_of_flight_ecc(eps, phi, s, f0, ec0, es0)


# --- kernels -------------------------------------------------------------------------

def _time_mode(time, default):
    return default if time is True else time


def arc_linear(alpha, eps, eta, zeta, u0, du0, k0, phi, time=True):
    """--method linear: U0 = f(1 + e cos(phi-omega)) with eqs. (80), (81), (90), (91); -> ArcSolution.

    time: True (= 'closed': T0, tau1 in closed form along the linearized elements, O(1) flops),
    'all-e' (T0, tau1 from the all-e slow ODE), or False (t = NaN)."""
    alpha = float(alpha)
    f0, ec0, es0 = ecc_vector(u0, du0, k0)
    f, ec, es, I, esc = slow_linear(alpha, eta, zeta, f0, ec0, es0, eps * phi)
    c, s = np.cos(phi), np.sin(phi)
    u = f * (1.0 + ec * c + es * s)                 # eq. (74)
    du = f * (es * c - ec * s)                      # U0_phi = -f e sin(phi - omega)
    t = (_time(alpha, eps, eta, zeta, f0, ec0, es0, phi, mode=_time_mode(time, "closed"), lin=(f, ec, es, I))
         if time is not False else np.nan * phi)
    return ArcSolution(u=u, du=du, k=f, t=t, f=f, e=np.sqrt(ec * ec + es * es), omega=np.arctan2(es, ec),
                       escape=esc)


def arc_second(alpha, eps, eta, zeta, u0, du0, k0, phi, hybrid=False, printed=False, time=True):
    """--method second: U = U0 + eps U1, K = f + eps f1 (thesis VI.c corrected); -> ArcSolution.

    hybrid: U0 from the all-e slow solution (averaged.slow_solution), U1 at the e^0 level.
    printed: the thesis's lam = -((2alpha-5)/2) eta f^(alpha-2) and its IC sign (to test the erratum).
    time: True (= 'all-e' if hybrid else 'closed', see arc_linear), 'closed', 'all-e' or False.
    du = U0_phi + eps (U0_phit + U1_phi) (error O(eps^2)); f, e, omega are the mean U0 elements."""
    alpha = float(alpha)
    f0, ec0, es0 = ecc_vector(u0, du0, k0)
    phit = eps * phi
    fL, ecL, esL, I, esc = slow_linear(alpha, eta, zeta, f0, ec0, es0, phit)
    if hybrid:
        from .averaged import slow_solution_ecc
        sl = slow_solution_ecc(alpha, eta, zeta, f0, ec0, es0, phit)
        f, ec, es = sl.f, sl.ec, sl.es
        esc = esc | sl.escape
        df, dec, des = av.rates_fecc(alpha, eta, zeta, f, ec, es)
        df0, dec0, _des0 = av.rates_fecc(alpha, eta, zeta, f0, ec0, es0)
        D0 = df0 * (1.0 + ec0) + f0 * dec0                            # U0_phit(0), all-e rates
    else:
        f, ec, es = fL, ecL, esL
        df, dec, des = linear_rates(alpha, eta, zeta, f, ec, es)
        D0 = D0_linear(alpha, eta, zeta, f0, ec0, es0, printed)
    f1, P, Zr, Zi = f1_AB(alpha, eta, zeta, f0, I, D0, printed)
    dw = -0.5 * (alpha - 2.0) * zeta * I                            # omega - omega0 (e^0-level U1)
    U1, U1p = _u1(P, Zr, Zi, dw, phi)
    c, s = np.cos(phi), np.sin(phi)
    U0 = f * (1.0 + ec * c + es * s)
    U0p = f * (es * c - ec * s)
    U0t = df * (1.0 + ec * c + es * s) + f * (dec * c + des * s)        # U0_phit
    u = U0 + eps * U1
    du = U0p + eps * (U0t + U1p)
    mode = _time_mode(time, "all-e" if hybrid else "closed")
    t = (_time(alpha, eps, eta, zeta, f0, ec0, es0, phi, sl if hybrid else None, mode, (fL, ecL, esL, I))
         if time is not False else np.nan * phi)
    return ArcSolution(u=u, du=du, k=f + eps * f1, t=t, f=f, e=np.sqrt(ec * ec + es * es),
                       omega=np.arctan2(es, ec), escape=esc)
