"""The out-of-plane angle psi for all e < 1, in the second-order averaging of semi.py (issue 10).

Eq. (15c), psi'' + psi = eps g (xi - eta psi'), g = u^(alpha-3) k = f^(alpha-2) q^nu (nu = alpha-3,
q = 1 + e cos(theta), theta = phi - w), by variation of parameters: psi = Re[B e^(i phi)],
psi' = Re[i B e^(i phi)] with the osculating amplitude B = A1 - i A2 (A1, A2 of eq. (112)),

    dB/dphi = eps F_B,   F_B = -i xi g e^(-i phi) - (eta/2) g B + (eta/2) g e^(-2 i phi) conj(B).

B joins the mean elements y = (f, ec, es) of semi.py as a slow state, with the same near-identity
transformation B = Bm + eps w1_B(y, Bm, phi):

    dBm/dtau = <F_B> + eps (<(Dg.w1_x / g) F_B> + <D_B F_B . w1_B>),    w1_B = A[F_B]

(w1_x: the in-plane periodic part of semi.py; A[.]: zero-mean antiderivative in phi). Rotating
the orbit by delta multiplies B and conj(E) = ec - i es by exp(-i delta), so, with
Eb = b conj(E) = rho exp(-i w) (b, rho of semi_tables), the mean rate has exactly the form

    dBm/dtau = f^(a-2) [xi Ra Eb + Rb Bm + Rc Eb^2 conj(Bm)],   R = R1(W) + eps f^(a-2) R2(W),

R1 from the harmonics gamma_m of q^nu = sum_m gamma_m exp(i m theta) (first order:
Ra1 = -i gamma_1/rho, Rb1 = -(eta/2) gamma_0, Rc1 = (eta/2) gamma_2/rho^2), R2 linear (Ra2: eta,
zeta) or bilinear (Rb2, Rc2: eta^2, eta zeta) in the direction cosines, fitted once per alpha
from FFT passes at Chebyshev nodes in W = rho^2 (psi_tables, as semi_tables.tables). The
periodic part in closed form from the same gamma_m (Q = w1_B e^(i phi), z = rho e^(i theta)):

    Q = f^(a-2) [-xi sum_{m != 1} gamma_m e^(im theta)/(m - 1)
                 + (eta/2) (-B e^(i phi) S0 + conj(B) e^(-i phi) S2)],
    S0 = sum_{m != 0} gamma_m e^(im theta)/(i m),   S2 = sum_{m != 2} gamma_m e^(im theta)/(i (m - 2)),

psi = Re[Bm e^(i phi) + eps Q], psi' = -Im[Bm e^(i phi) + eps Q]. Every term is smooth in (ec, es)
at e = 0 (gamma_m e^(i m theta) = (gamma_m/rho^|m|) z^m). Neglected, as in section VII: the
(dpsi/dphi)^2 coupling of eq. (15a) (outofplane.psi_domain bounds it). Error: psi O(eps^2 xi)
absolute over tau = eps phi = O(1), all e <= E_TABLE (tests/test_semi_psi.py).

The thrust frame (Direction.frame). The eta psi' term is the ecliptic frame's: its eta lies along
phi_hat, which leans out of the orbit plane by the heading chi (tan chi = psi'), and its xi along
psi_hat, which leans into it. In the orbit's own frame (frame 'orbit') the normal thrust is xi and
eq. (15c)'s forcing is xi sqrt(1 + psi'^2) = xi + O(xi psi'^2) (astral.core.dynamics.rhs_accel): no
coupling, so F_B = -i xi g e^(-i phi), Rb = Rc = 0 and the periodic part keeps its xi sum only
(psi_tables(coupling=0)). The in-plane kernels are exact there in the orbit plane; in the ecliptic
frame they miss the xi sin(chi) part along the orbit's transverse direction.

The longitude drift (orbit frame). The kernels' angle is the in-plane one, theta (dtheta/dt = H/r^2).
On the sphere dpsi/dtheta = sin chi and dlon/dtheta = cos chi / cos psi exactly, so
lon - theta = int (psi^2 - psi'^2)/2 dtheta + O(psi^4) = -[psi psi'/2] + (1/2) int psi F dtheta with
F = psi'' + psi = eps g xi: a coast's boundary term only (optimize.model3d.longitude), and a thrust
arc's secular drift Lambda = (1/2) int psi F dtheta, about (eps xi g)^2 theta / 2 for the displaced
orbit psi = eps xi g (1 - cos theta) (1.7e-3 rad after 10 rad at eps 0.03, 30 deg elevation). It is a
slow state of its own (no feedback), dLambda/dtau = (xi/2) <g psi>:

    <g psi> = f^(a-2) [ (gamma_1/rho) b (Br ec - Bi es) - eps xi f^(a-2) S(W) ],  S = sum_{m != 1} gamma_m^2/(m - 1)

(the first from Bm e^(i phi), the second from the periodic part's displaced-orbit term, eps Re Q),
with the periodic part eps (xi/2) f^(a-2) Re[B e^(i phi) sum_{m != -1} gamma_m e^(i m theta)/(i (m + 1))]
(Lambda(0) = 0; the O(eps^2 xi^2) periodic remainder neglected). Measured against the exact 3-D judge
(one arc, alpha 1.4, elevations 10-60 deg: the longitude within 0.5-6e-6 rad from a circular orbit and
4e-6-5e-5 from e0 = 0.2, where the drift is 7e-5-4e-3 rad; tests/test_thrust_frame.py bounds the
position error and its order).
"""
import functools
from typing import NamedTuple

import numpy as np

from .common import cmul as _cmul
from .semi_lookup import colsum, combine, take, weighted, zfull
from .semi_tables import (DEGREE, E_TABLE, HARMONICS, N_NODES, N_SPECTRAL, _fit, _monomials, _nodes, antiderivative,
                          spectral_terms, w_max_of)

RATE_ROWS = (("Ra2", "lin", 1), ("Rb2", "bil", 0), ("Rc2", "bil", 2))


class PsiTables(NamedTuple):
    """gamma: ((M+1) x (DEGREE+1)) Chebyshev coefficients of gamma_m/rho^m, m = 0..M; rates:
    (rows x (DEGREE+1)) of the second-order coefficients, rows[i] = (name, monomial, part)
    (part 0/1: real/imaginary); fit_error: max residual at the nodes (diagnostic)."""
    alpha: float
    gamma: np.ndarray
    rates: np.ndarray
    rows: tuple
    fit_error: float
    stack: np.ndarray = None     # gamma_0..2 rows (the orbit frame: and S) over the rates rows: psi_rates' lookup
    coupling: float = 1.0        # 1: eq. (15c)'s eta psi' term (the ecliptic frame); 0: the orbit frame
    drift: np.ndarray = None     # the orbit frame: Chebyshev coefficients of S(W) (module doc), else None


def _cmean(x):
    return np.mean(x, axis=-1)


def _canti(x):
    return antiderivative(x.real) + 1j * antiderivative(x.imag)


def spectral_psi(alpha, e, eta, zeta, N=N_SPECTRAL, coupling=1.0):
    """The mean rate's coefficients at f = 1, w = 0 (Eb = rho) by N-point FFTs, arrays over e:
    first order (Ra1, Rb1, Rc1) and second order (Ra2, Rb2, Rc2) as complex arrays, with
    Ra = rate(xi = 1, B = 0)/rho, Rb = (r(1) - i r(i))/2, Rc = (r(1) + i r(i))/(2 rho^2)
    (r(B): the rate at xi = 0); eta, zeta broadcast with e; coupling: the factor of the eta psi'
    term (1 the ecliptic frame, 0 the orbit frame; module doc)."""
    e = np.asarray(e, float)
    eta, zeta = (np.broadcast_to(np.asarray(v, float), e.shape) for v in (eta, zeta))
    phi = 2.0 * np.pi * np.arange(N) / N
    c, s = np.cos(phi), np.sin(phi)
    q = 1.0 + e[..., None] * c
    nu = alpha - 3.0
    g = q ** nu
    wf, wh, wg = spectral_terms(alpha, 1.0, e, 0.0, eta, zeta, N)["w1"]
    dlog = (alpha - 2.0) * wf + nu * (wh * c + wg * s) / q          # Dg.w1_x / g (f = 1)
    em1, em2 = np.exp(-1j * phi), np.exp(-2j * phi)
    et = eta[..., None]
    ec = coupling * et

    def rate(B, xi):
        F = -1j * xi * g * em1 - 0.5 * ec * g * B + 0.5 * ec * g * em2 * np.conj(B)
        w1 = _canti(F)
        G2 = _cmean(dlog * F) + _cmean(-0.5 * ec * g * w1 + 0.5 * ec * g * em2 * np.conj(w1))
        return _cmean(F), G2

    rho = e / (1.0 + np.sqrt(1.0 - e * e))
    (a1, a2), (p1, p2), (m1, m2) = rate(0.0, 1.0), rate(1.0, 0.0), rate(1j, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = dict(Ra1=a1 / rho, Ra2=a2 / rho, Rb1=0.5 * (p1 - 1j * m1), Rb2=0.5 * (p2 - 1j * m2),
                   Rc1=0.5 * (p1 + 1j * m1) / rho ** 2, Rc2=0.5 * (p2 + 1j * m2) / rho ** 2)
    raw = dict(Ra2=a2, Rb2=0.5 * (p2 - 1j * m2), Rc2=0.5 * (p2 + 1j * m2))    # rho^m R (for the fits)
    return out, raw


def gamma_harmonics(alpha, e, M=HARMONICS, N=N_SPECTRAL):
    """gamma_m(e), m = 0..M: q^nu = sum_m gamma_m exp(i m theta) (gamma_-m = gamma_m), by FFT."""
    theta = 2.0 * np.pi * np.arange(N) / N
    g = (1.0 + np.asarray(e, float)[..., None] * np.cos(theta)) ** (alpha - 3.0)
    return (np.fft.rfft(g, axis=-1) / N).real[..., :M + 1]


@functools.lru_cache(maxsize=16)
def psi_tables(alpha, harmonics=HARMONICS, degree=DEGREE, N=N_SPECTRAL, coupling=1.0, e_max=E_TABLE):
    """Build the psi tables for one alpha (cached): gamma_m/rho^m and the second-order rates;
    coupling 1.0 (the ecliptic frame) or 0.0 (the orbit frame: no eta psi' term, module doc);
    e_max: the fits' domain (semi_tables.Tier: the same as the in-plane tables')."""
    alpha, coupling = float(alpha), float(coupling)
    x, _W, rho, e = _nodes(N_NODES, w_max_of(e_max))
    gam = gamma_harmonics(alpha, e, harmonics, N)
    G, err = [], 0.0
    for m in range(harmonics + 1):
        cc, r = _fit(x, rho, m, gam[:, m], degree)
        G.append(cc)
        err = max(err, r)
    runs = [spectral_psi(alpha, e, a, b, N, coupling)[1] for a, b in ((1.0, 0.0), (0.0, 1.0), (1.0, 1.0))]
    rows, mats = [], []
    for name, kind, m in RATE_ROWS:
        mons = _monomials(runs, lambda r, n=name: r[n], kind)
        scale = max(1.0, max(np.max(np.abs(v)) for v in mons.values()))
        for mon, vals in mons.items():
            for part, v in ((0, vals.real), (1, vals.imag)):
                if np.max(np.abs(v)) < 1e-12 * scale:
                    continue
                cc, r = _fit(x, rho, m, v, degree)
                rows.append((name, mon, part)), mats.append(cc)
                err = max(err, r)
    gamma = np.array(G)
    rates = np.array(mats).reshape(len(mats), degree + 1)
    drift = None
    if coupling == 0.0:                  # S(W) = sum_{m != 1} gamma_m^2 / (m - 1), m = -M..M
        m = np.arange(-harmonics, harmonics + 1)
        g2 = gam[:, np.abs(m)] ** 2
        w = np.divide(1.0, m - 1.0, out=np.zeros(len(m)), where=m != 1)
        drift, r = _fit(x, rho, 0, g2 @ w, degree)
        err = max(err, r)
    stack = np.vstack([gamma[:3], rates] if drift is None else [gamma[:3], drift, rates])
    for a in (gamma, rates, stack) + (() if drift is None else (drift,)):
        a.flags.writeable = False
    return PsiTables(alpha, gamma, rates, tuple(rows), err, stack, coupling, drift)


def psi_rates(tab, mono, eps, xi, el, Br, Bi):
    """dBm/dtau = f^(a-2) [xi Ra Eb + Rb B + Rc Eb^2 conj(B)] as (re, im) at the mean elements el
    (semi_lookup.Elements) and Bm = Br + i Bi; mono: semi_lookup.monomials. The orbit frame's tables
    (tab.drift) add a third value, the longitude drift's dLambda/dtau (module doc)."""
    vals = combine(tab.stack, el.T)
    nd = 0 if tab.drift is None else 1
    gm, v = vals[:3], vals[3 + nd:]
    acc = {}
    for i, (name, mon, part) in enumerate(tab.rows):
        key = (name, part)
        term = mono[mon] * v[i]
        acc[key] = term if key not in acc else acc[key] + term
    p = eps * el.fa2
    R = lambda n: (p * acc.get((n, 0), 0.0), p * acc.get((n, 1), 0.0))
    eta = mono["e"] if tab.coupling == 1.0 else tab.coupling * mono["e"]
    Ra2, Rb2, Rc2 = R("Ra2"), R("Rb2"), R("Rc2")
    Ra = (Ra2[0], Ra2[1] - gm[1])                         # -i gamma_1/rho + eps f^(a-2) Ra2
    Rb = (Rb2[0] - 0.5 * eta * gm[0], Rb2[1])
    Rc = (Rc2[0] + 0.5 * eta * gm[2], Rc2[1])
    Eb = (el.b * el.ec, -el.b * el.es)
    Eb2 = _cmul(Eb, Eb)
    ta = _cmul(Ra, Eb)
    tb = _cmul(Rb, (Br, Bi))
    tc = _cmul(_cmul(Rc, Eb2), (Br, -Bi))
    out = (el.fa2 * (xi * ta[0] + tb[0] + tc[0]), el.fa2 * (xi * ta[1] + tb[1] + tc[1]))
    if tab.drift is None:
        return out
    mean = gm[1] * el.b * (Br * el.ec - Bi * el.es) - eps * xi * el.fa2 * vals[3]
    return out + (0.5 * xi * el.fa2 * mean,)


def psi_periodic(tab, eta, xi, el, phi, Br, Bi):
    """Q = w1_B e^(i phi) as (re, im) at the mean elements el, Bm = Br + i Bi and phi (module doc):
    the three sums over m = -M..M of gamma_m e^(i m theta) with the weights -1/(m-1), 1/(i m),
    1/(i (m-2)) (a term left out where its weight's denominator vanishes), on semi_lookup's
    stacks (a few array calls on numpy, not a few per m). The orbit frame's tables (tab.drift) add
    a third value, the longitude drift's periodic part over eps (module doc)."""
    M = tab.gamma.shape[0] - 1
    gm = combine(tab.gamma, el.T)                          # gamma_m / rho^m, m = 0..M
    c, s = np.cos(phi), np.sin(phi)
    C = el.ec * c + el.es * s
    S = el.ec * s - el.es * c
    ZR, ZI = zfull((el.b * C, el.b * S), M)                # z^m = rho^m e^(i m theta), m = -M..M
    G = take(gm, np.abs(np.arange(-M, M + 1)))
    gr, gi = G * ZR, G * ZI                                # gamma_m e^(i m theta)
    w1, w0, w2, wm = _psi_weights(M)
    q0r, q0i = -colsum(weighted(gr, w1)), -colsum(weighted(gi, w1))
    s0r, s0i = colsum(weighted(gi, w0)), -colsum(weighted(gr, w0))     # / (i m) = -i/m
    s2r, s2i = colsum(weighted(gi, w2)), -colsum(weighted(gr, w2))
    Be = _cmul((Br, Bi), (c, s))                           # B e^(i phi)
    Bce = (Br * c - Bi * s, -(Br * s + Bi * c))            # conj(B) e^(-i phi)
    t0 = _cmul(Be, (s0r, s0i))
    t2 = _cmul(Bce, (s2r, s2i))
    h = 0.5 * eta if tab.coupling == 1.0 else 0.5 * tab.coupling * eta
    out = (el.fa2 * (xi * q0r + h * (t2[0] - t0[0])), el.fa2 * (xi * q0i + h * (t2[1] - t0[1])))
    if tab.drift is None:
        return out
    smr, smi = colsum(weighted(gi, wm)), -colsum(weighted(gr, wm))     # sum_{m != -1} ... / (i (m + 1))
    return out + (0.5 * xi * el.fa2 * (Be[0] * smr - Be[1] * smi),)


@functools.lru_cache(maxsize=8)
def _psi_weights(M):
    """1/(m - 1), 1/m, 1/(m - 2), 1/(m + 1) for m = -M..M, 0 where the denominator vanishes (read-only)."""
    m = np.arange(-M, M + 1, dtype=float)
    out = []
    for k in (1.0, 0.0, 2.0, -1.0):
        d = m - k
        w = np.divide(1.0, d, out=np.zeros_like(d), where=d != 0)
        w.flags.writeable = False
        out.append(w)
    return tuple(out)
