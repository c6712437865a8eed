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
"""
import functools
from typing import NamedTuple

import numpy as np

from .common import cmul as _cmul
from .semi_lookup import colsum, combine, take, weighted, zfull
from .semi_tables import DEGREE, HARMONICS, N_NODES, N_SPECTRAL, _fit, _monomials, _nodes, antiderivative, spectral_terms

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
    stack: np.ndarray = None     # gamma_0..2 rows over the rates rows: the one lookup of psi_rates


def _cmean(x):
    return np.mean(x, axis=-1)


def _canti(x):
    return antiderivative(x.real) + 1j * antiderivative(x.imag)


def spectral_psi(alpha, e, eta, zeta, N=N_SPECTRAL):
    """The mean rate's coefficients at f = 1, w = 0 (Eb = rho) by N-point FFTs, arrays over e:
    first order (Ra1, Rb1, Rc1) and second order (Ra2, Rb2, Rc2) as complex arrays, with
    Ra = rate(xi = 1, B = 0)/rho, Rb = (r(1) - i r(i))/2, Rc = (r(1) + i r(i))/(2 rho^2)
    (r(B): the rate at xi = 0); eta, zeta broadcast with e."""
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

    def rate(B, xi):
        F = -1j * xi * g * em1 - 0.5 * et * g * B + 0.5 * et * g * em2 * np.conj(B)
        w1 = _canti(F)
        G2 = _cmean(dlog * F) + _cmean(-0.5 * et * g * w1 + 0.5 * et * g * em2 * np.conj(w1))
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
def psi_tables(alpha, harmonics=HARMONICS, degree=DEGREE, N=N_SPECTRAL):
    """Build the psi tables for one alpha (cached): gamma_m/rho^m and the second-order rates."""
    alpha = float(alpha)
    x, _W, rho, e = _nodes(N_NODES)
    gam = gamma_harmonics(alpha, e, harmonics, N)
    G, err = [], 0.0
    for m in range(harmonics + 1):
        cc, r = _fit(x, rho, m, gam[:, m], degree)
        G.append(cc)
        err = max(err, r)
    runs = [spectral_psi(alpha, e, a, b, N)[1] for a, b in ((1.0, 0.0), (0.0, 1.0), (1.0, 1.0))]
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
    stack = np.vstack([gamma[:3], rates])
    gamma.flags.writeable = rates.flags.writeable = stack.flags.writeable = False
    return PsiTables(alpha, gamma, rates, tuple(rows), err, stack)


def psi_rates(tab, mono, eps, xi, el, Br, Bi):
    """dBm/dtau = f^(a-2) [xi Ra Eb + Rb B + Rc Eb^2 conj(B)] as (re, im) at the mean elements el
    (semi_lookup.Elements) and Bm = Br + i Bi; mono: semi_lookup.monomials."""
    vals = combine(tab.stack, el.T)
    gm, v = vals[:3], vals[3:]
    acc = {}
    for i, (name, mon, part) in enumerate(tab.rows):
        key = (name, part)
        term = mono[mon] * v[i]
        acc[key] = term if key not in acc else acc[key] + term
    p = eps * el.fa2
    R = lambda n: (p * acc.get((n, 0), 0.0), p * acc.get((n, 1), 0.0))
    eta = mono["e"]
    Ra2, Rb2, Rc2 = R("Ra2"), R("Rb2"), R("Rc2")
    Ra = (Ra2[0], Ra2[1] - gm[1])                         # -i gamma_1/rho + eps f^(a-2) Ra2
    Rb = (Rb2[0] - 0.5 * eta * gm[0], Rb2[1])
    Rc = (Rc2[0] + 0.5 * eta * gm[2], Rc2[1])
    Eb = (el.b * el.ec, -el.b * el.es)
    Eb2 = _cmul(Eb, Eb)
    ta = _cmul(Ra, Eb)
    tb = _cmul(Rb, (Br, Bi))
    tc = _cmul(_cmul(Rc, Eb2), (Br, -Bi))
    return (el.fa2 * (xi * ta[0] + tb[0] + tc[0]), el.fa2 * (xi * ta[1] + tb[1] + tc[1]))


def psi_periodic(tab, eta, xi, el, phi, Br, Bi):
    """Q = w1_B e^(i phi) as (re, im) at the mean elements el, Bm = Br + i Bi and phi (module doc):
    the three sums over m = -M..M of gamma_m e^(i m theta) with the weights -1/(m-1), 1/(i m),
    1/(i (m-2)) (a term left out where its weight's denominator vanishes), on semi_lookup's
    stacks (a few array calls on numpy, not a few per m)."""
    M = tab.gamma.shape[0] - 1
    gm = combine(tab.gamma, el.T)                          # gamma_m / rho^m, m = 0..M
    c, s = np.cos(phi), np.sin(phi)
    C = el.ec * c + el.es * s
    S = el.ec * s - el.es * c
    ZR, ZI = zfull((el.b * C, el.b * S), M)                # z^m = rho^m e^(i m theta), m = -M..M
    G = take(gm, np.abs(np.arange(-M, M + 1)))
    gr, gi = G * ZR, G * ZI                                # gamma_m e^(i m theta)
    w1, w0, w2 = _psi_weights(M)
    q0r, q0i = -colsum(weighted(gr, w1)), -colsum(weighted(gi, w1))
    s0r, s0i = colsum(weighted(gi, w0)), -colsum(weighted(gr, w0))     # / (i m) = -i/m
    s2r, s2i = colsum(weighted(gi, w2)), -colsum(weighted(gr, w2))
    Be = _cmul((Br, Bi), (c, s))                           # B e^(i phi)
    Bce = (Br * c - Bi * s, -(Br * s + Bi * c))            # conj(B) e^(-i phi)
    t0 = _cmul(Be, (s0r, s0i))
    t2 = _cmul(Bce, (s2r, s2i))
    h = 0.5 * eta
    return (el.fa2 * (xi * q0r + h * (t2[0] - t0[0])), el.fa2 * (xi * q0i + h * (t2[1] - t0[1])))


@functools.lru_cache(maxsize=8)
def _psi_weights(M):
    """1/(m - 1), 1/m, 1/(m - 2) for m = -M..M, 0 where the denominator vanishes (read-only)."""
    m = np.arange(-M, M + 1, dtype=float)
    out = []
    for k in (1.0, 0.0, 2.0):
        d = m - k
        w = np.divide(1.0, d, out=np.zeros_like(d), where=d != 0)
        w.flags.writeable = False
        out.append(w)
    return tuple(out)
