"""Second-order averaging for all e (--method semi): the spectral scheme and its tables.

Notation of docs/notes/second-order-averaging.md (the notes): elements x = (f, ec, es),
ec = e cos w, es = e sin w (es is NOT the thesis k = 1/H^2), u = f q, q = 1 + ec cos(phi) + es sin(phi).
The exact osculating equations are dx/dphi = eps F(x, phi), dt/dphi = G(x, phi) (notes §1).

Two providers of the same quantities, used by the one scheme in semi.py:

* `Spectral` (slow reference): averages and periodic parts by N-point FFTs in phi at every call
  (notes §2), directional derivatives by complex step (F and G are real-analytic);
* `tables(alpha)` (the shipped form): the structure of notes §6 -- rates are powers of f times
  functions of W = rho^2 (rho = e/(1 + sqrt(1 - e^2))), linear/bilinear in (eta, zeta); periodic
  parts are harmonics in theta = phi - w. Every harmonic is written as
      D_m(W) z^m,   z = rho exp(i theta) = b (C + i S),   b = 1/(1 + sqrt(1 - e^2)),
  C = e cos(theta), S = e sin(theta): the factor rho^m of the m-th coefficient is taken out
  analytically, so the tables are polynomials in W and the whole form is smooth in (ec, es) at
  e = 0 (no exp(i w) = E/e; CasADi-safe, Hessian included). D_m are fitted by least squares in
  the absolute sense (basis rho^m T_n(x(W))) from spectral passes at Chebyshev nodes in W.
  Built once per alpha (functools.lru_cache), domain e <= E_TABLE (callers flag beyond).
  order=3 adds the third-order terms (G3, H2, w2, v2; see spectral_terms) in the same forms.
"""
import functools
from typing import NamedTuple

import numpy as np

E_TABLE = 0.9                  # table domain e <= 0.9 (notes §6); the kernel flags escape beyond
N_SPECTRAL = 256               # samples per revolution for the tables (notes §6: N = 256)
N_NODES = 48                   # Chebyshev nodes in W for the fits
DEGREE = 20                    # Chebyshev degree in W of the rates: 1e-12 relative (alpha 0.7; a rate
                               # error d moves t by ~d tau/eps, so the rates must be the most accurate)
DEGREE_PERIODIC = 14           # of the periodic parts: at 14 the fit error (< 1e-9 for e <= 0.6) stays below
                               # the 32-harmonic truncation near e = 0.9 (w1 1.4e-6, v1 3.4e-6 of max(1, |.|),
                               # alpha 0.7; the same as degree 20); 12 would lose a factor 10 in v1
HARMONICS = 32                 # harmonics of the periodic parts (notes §6: 32 for e <= 0.9)
_H_CS = 1e-30                  # complex step


def rho_of_e2(e2):
    """rho^2 = W from e^2, and b = 1/(1 + sqrt(1 - e^2)) (rho = b e); numpy style."""
    b = 1.0 / (1.0 + np.sqrt(1.0 - e2))
    return e2 * b * b, b


def w_max_of(e_max):
    """The fits' W range W <= rho^2(e_max) of tables spanning e <= e_max."""
    return float(rho_of_e2(float(e_max) ** 2)[0])


W_MAX = w_max_of(E_TABLE)   # 0.3929


class Tier(NamedTuple):
    """A table set's reach and size: harmonics of the periodic parts, the eccentricity domain
    e <= e_max its Chebyshev fits in W span (the table domain E_TABLE, or less), their degrees."""
    harmonics: int = HARMONICS
    e_max: float = E_TABLE
    degree: int = DEGREE
    degree_periodic: int = DEGREE_PERIODIC

    @property
    def w_max(self):
        return w_max_of(self.e_max)


FULL = Tier()
# the search's tier (optimize.tiers): the fits over e <= 0.4, W <= 0.0435 (9x less than the table
# domain), where the Chebyshev series converge ~10x faster per degree (the nearest singularity,
# e = 1, is at x = 45 instead of 4.1) and the harmonics above m = 19 fall below the rows' threshold
# (rho^m <= 0.2^m). Measured against the spectral reference (Spectral, N = 256) on random points
# with e <= 0.4, relative to 1 + |value| (tests/test_semi_tiers.py): rates 1.6e-10 / 2.5e-14 /
# 9.3e-15 at alpha 0 / 1.4 / 2.6, periodic parts 1.6e-7 / 5.2e-10 / 2.7e-10 -- FULL there: rates
# 1.2e-8 / 2.6e-14 / 8.6e-15, periodic parts 6.3e-5 / 1.4e-8 / 3.7e-9 (its fits span e <= 0.9,
# where alpha 0's averages grow like (1 - e^2)^-k). Degrees 10 / 8 gave 5e-13 / 6e-9 at alpha 0
# (unweighted fits) for a 16 % larger NLP graph (the Mars flyby's hess_l 709k against 611k).
FAST = Tier(harmonics=HARMONICS, e_max=0.4, degree=8, degree_periodic=6)


# ----------------------------------------------------------------------------- exact forcing
def forcing(alpha, f, ec, es, eta, zeta, phi):
    """eps^-1 dx/dphi = (Ff, Fh, Fg) of the osculating elements (notes §1; checked there against a
    Cartesian integration). Real-analytic: also evaluates at complex (f, ec, es) (complex step)."""
    c, s = np.cos(phi), np.sin(phi)
    q = 1.0 + ec * c + es * s
    qp = -ec * s + es * c                     # u'/f
    W = f ** (alpha - 2.0) * q ** (alpha - 3.0)
    S = zeta * q + eta * qp
    return (-2.0 * eta * f * W,
            W * (2.0 * eta * (c + ec) + S * s),
            W * (2.0 * eta * (s + es) - S * c))


def clock(f, ec, es, phi):
    """G = dt/dphi = f^(-3/2) q^(-2) (notes §1)."""
    q = 1.0 + ec * np.cos(phi) + es * np.sin(phi)
    return f ** -1.5 / (q * q)


def antiderivative(g):
    """Zero-mean antiderivative in phi of samples g (last axis, N equispaced over 2 pi), notes §2."""
    N = g.shape[-1]
    c = np.fft.rfft(g, axis=-1)
    k = np.arange(c.shape[-1])
    c[..., 0] = 0.0
    c[..., 1:] /= 1j * k[1:]
    if N % 2 == 0:
        c[..., -1] = 0.0
    return np.fft.irfft(c, n=N, axis=-1)


def _jvp(fun, y, v):
    """Directional derivative D fun(y) . v by complex step (exact to rounding)."""
    out = fun(*(yi + 1j * _H_CS * vi for yi, vi in zip(y, v)))
    return tuple(np.imag(o) / _H_CS for o in out) if isinstance(out, tuple) else np.imag(out) / _H_CS


_W45 = np.exp(0.25j * np.pi)


def _d2(fun, y, a, b=None, h=1e-4):
    """Second directional derivative D2 fun(y)[a, b] by the 45-degree complex step
    Im[g(y + h w v) + g(y - h w v)]/h^2, w = exp(i pi/4) (error O(h^4), no cancellation of the
    h^2 term); mixed by polarization (D2[a+b] - D2[a-b])/4. h is scaled by the size of v."""
    if b is not None:
        p = _d2(fun, y, tuple(x + z for x, z in zip(a, b)), None, h)
        m = _d2(fun, y, tuple(x - z for x, z in zip(a, b)), None, h)
        return tuple((x - z) / 4.0 for x, z in zip(p, m)) if isinstance(p, tuple) else (p - m) / 4.0
    sc = 1.0 + sum(np.abs(v) for v in a)
    hh = h / sc
    up = fun(*(yi + _W45 * hh * vi for yi, vi in zip(y, a)))
    dn = fun(*(yi - _W45 * hh * vi for yi, vi in zip(y, a)))
    if isinstance(up, tuple):
        return tuple(np.imag(p + q) / hh ** 2 for p, q in zip(up, dn))
    return np.imag(up + dn) / hh ** 2


def spectral_terms(alpha, f, ec, es, eta, zeta, N=N_SPECTRAL, order=2):
    """Every term of the scheme at mean elements y = (f, ec, es) (arrays; a trailing axis of N
    samples phi_j = 2 pi j/N is added), notes §2:
        G1 = <F>, w1 = A[F], G2 = <DF.w1>, H0 = <G>, H1 = <DG.w1>, v0 = A[G],
        v1 = A[DG.w1 - A[DG.G1]];
    order 3 adds (the next order of the same near-identity transformation; issue-10 report):
        w2 = A[DF.w1 - Dw1.G1],  Dw1.G1 = A[DF.G1],  G3 = <DF.w2 + D2F[w1, w1]/2>,
        H2 = <DG.w2 + D2G[w1, w1]/2>,  v2 = A[DG.w2 + D2G[w1, w1]/2 - A[DG.G2] - Dv1.G1],
        Dv1.G1 = A[D2G[w1, G1] + DG.A[DF.G1] - A[D2G[G1, G1] + DG.<DF.G1>]].
    Returns a dict of averages (shape of y) and samples (shape of y + (N,))."""
    phi = 2.0 * np.pi * np.arange(N) / N
    y = tuple(np.asarray(v, float)[..., None] for v in (f, ec, es))
    eta, zeta = (np.asarray(v, float)[..., None] for v in (eta, zeta))
    F = lambda a, b, c: forcing(alpha, a, b, c, eta, zeta, phi)
    Gc = lambda a, b, c: clock(a, b, c, phi)
    Fj = F(*y)
    G1 = tuple(np.mean(v, axis=-1) for v in Fj)
    w1 = tuple(antiderivative(v) for v in Fj)
    G2 = tuple(np.mean(v, axis=-1) for v in _jvp(F, y, w1))
    Gj = Gc(*y)
    DGw1 = _jvp(Gc, y, w1)
    G1b = tuple(v[..., None] for v in G1)
    DGG1 = _jvp(Gc, y, G1b)
    A = antiderivative
    out = dict(G1=G1, G2=G2, H0=np.mean(Gj, axis=-1), H1=np.mean(DGw1, axis=-1),
               w1=w1, v0=A(Gj), v1=A(DGw1 - A(DGG1)))
    if order < 3:
        return out
    DFG1 = _jvp(F, y, G1b)
    Dw1G1 = tuple(A(v) for v in DFG1)
    w2 = tuple(A(a - b) for a, b in zip(_jvp(F, y, w1), Dw1G1))
    G3 = tuple(np.mean(a + 0.5 * b, axis=-1) for a, b in zip(_jvp(F, y, w2), _d2(F, y, w1)))
    q = _jvp(Gc, y, w2) + 0.5 * _d2(Gc, y, w1)
    DG1G1 = tuple(np.mean(v, axis=-1)[..., None] for v in DFG1)        # D<F>.G1 = <DF.G1>
    Dv1G1 = A(_d2(Gc, y, w1, G1b) + _jvp(Gc, y, Dw1G1) - A(_d2(Gc, y, G1b) + _jvp(Gc, y, DG1G1)))
    G2b = tuple(v[..., None] for v in G2)
    out.update(w2=w2, G3=G3, H2=np.mean(q, axis=-1), v2=A(q - A(_jvp(Gc, y, G2b)) - Dv1G1))
    return out


def fourier_eval(samples, phi):
    """Trigonometric interpolant of equispaced samples (last axis) at phi (broadcasts with the
    leading axes); Nyquist term dropped (zero for antiderivative() output)."""
    N = samples.shape[-1]
    c = np.fft.rfft(samples, axis=-1) / N
    k = np.arange(1, (N + 1) // 2)
    ph = np.asarray(phi, float)[..., None]
    return c[..., 0].real + 2.0 * np.sum((c[..., 1:len(k) + 1] * np.exp(1j * k * ph)).real, axis=-1)


class Spectral:
    """Slow reference provider: every average and periodic part by FFTs at each call (notes §2;
    ~1-2 ms per case). Same interface as semi.TableProvider; numpy only. order 3: the next
    order (spectral_terms), returned as rates G1 + eps G2 + eps^2 G3, H0/eps + H1 + eps H2 and
    periodic parts w1 + eps w2, v1 + eps v2 (so the scheme is unchanged)."""

    def __init__(self, alpha, N=64, order=2):
        self.alpha, self.N, self.order = float(alpha), int(N), int(order)

    def rates(self, eps, eta, zeta, f, ec, es):
        s = spectral_terms(self.alpha, f, ec, es, eta, zeta, self.N, self.order)
        G1, G2 = s["G1"], s["G2"]
        G = [G1[i] + eps * G2[i] for i in range(3)]
        T = s["H0"] / eps + s["H1"]
        if self.order >= 3:
            G = [g + (eps * eps) * g3 for g, g3 in zip(G, s["G3"])]
            T = T + eps * s["H2"]
        return (*G, T)

    def periodic(self, eps, eta, zeta, f, ec, es, phi, time=True):
        s = spectral_terms(self.alpha, f, ec, es, eta, zeta, self.N, self.order)
        ev = lambda v: fourier_eval(v, phi)
        w = tuple(ev(v) for v in s["w1"])
        if self.order >= 3:
            w = tuple(a + eps * ev(b) for a, b in zip(w, s["w2"]))
        if not time:
            return w, None, None
        v1 = ev(s["v1"]) + (eps * ev(s["v2"]) if self.order >= 3 else 0.0)
        return w, ev(s["v0"]), v1


# ----------------------------------------------------------------------------- tables
class Tables(NamedTuple):
    """Per-alpha tables (read-only arrays). rates: matrix (rows x DEGREE+1) of Chebyshev
    coefficients in x = 2 W/w_max - 1 (w_max = W_MAX: the table domain), rate_rows[i] = (quantity, monomial); periodic[name] =
    (matrix (rows x DEGREE_PERIODIC+1), rows) with rows (monomial, m, part): part 0/1 = real/imaginary coefficient of z^m
    (m < 0: of conj(z)^|m|, the E functions only). Monomials: 'e' eta, 'z' zeta, 'ee', 'zz', 'ez'
    (order 3 also 'eee', 'eez', 'ezz', 'zzz')."""
    alpha: float
    rates: np.ndarray
    rate_rows: tuple
    periodic: tuple             # ((name, matrix, rows), ...)
    fit_error: tuple            # ((quantity, max abs fit residual at the nodes), ...) (diagnostic)
    order: int = 2
    w_max: float = W_MAX        # the fits' variable x = 2 W/w_max - 1 (their domain: Tier.w_max)

    def periodic_table(self, name):
        for n, mat, rows in self.periodic:
            if n == name:
                return mat, rows
        raise KeyError(name)


def _nodes(n=N_NODES, w_max=W_MAX):
    x = np.cos(np.pi * (np.arange(n) + 0.5) / n)
    W = 0.5 * w_max * (x + 1.0)
    rho = np.sqrt(W)
    return x, W, rho, 2.0 * rho / (1.0 + W)      # e = 2 rho/(1 + rho^2)


def _fit(x, rho, m, vals, degree):
    """Least-squares D(W) with rho^m D(W) ~ vals, each node weighted by 1/(1 + |vals|) (basis
    rho^m T_n(x)): the error relative to 1 + |value| is even over the domain. Unweighted (the
    absolute sense, before 2026-12-25) the large values near e = 0.9 set the fit: at alpha 0 the
    rates were 4.7e-5 and the periodic parts 8.2e-2 off the spectral reference at e <= 0.4, 1.2e-8
    and 6.3e-5 weighted (measured; tests/test_semi_tiers.py). Returns (coefficients, the largest
    absolute residual at the nodes)."""
    V = np.polynomial.chebyshev.chebvander(x, degree) * (rho ** m)[:, None]
    w = 1.0 / (1.0 + np.abs(vals))
    Vw = V * w[:, None]
    scale = np.max(np.abs(Vw), axis=0)
    c = np.linalg.lstsq(Vw / scale, vals * w, rcond=1e-15)[0] / scale
    return c, float(np.max(np.abs(V @ c - vals)))


_BASES = ((1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, -1.0))


def _basis_runs(alpha, e, N, order):
    """spectral_terms at f = 1, w = 0 for the (eta, zeta) bases (1,0), (0,1), (1,1) (and (1,-1)
    for the cubic rates of order 3)."""
    return [spectral_terms(alpha, 1.0, e, 0.0, np.full_like(e, a), np.full_like(e, b), N, order)
            for a, b in _BASES[:4 if order >= 3 else 3]]


def _monomials(runs, get, kind):
    """Coefficients of the (eta, zeta) monomials of a linear, bilinear or cubic quantity."""
    if kind == "lin":
        return {"e": get(runs[0]), "z": get(runs[1])}
    a, b, c = (get(r) for r in runs[:3])
    if kind == "bil":
        return {"ee": a, "zz": b, "ez": c - a - b}
    d = get(runs[3])                          # p(1,0) = eee, p(0,1) = zzz, p(1,+-1) = eee +- eez + ezz +- zzz
    ezz = 0.5 * (c + d) - a
    return {"eee": a, "zzz": b, "ezz": ezz, "eez": c - a - b - ezz}


_RATES2 = (("G1f", 0, 0, "lin"), ("G1Er", 1, 0, "lin"), ("G1Ei", 2, 0, "lin"), ("G2f", 0, 1, "bil"),
           ("G2Er", 1, 1, "bil"), ("G2Ei", 2, 1, "bil"))
_RATES3 = (("G3f", 0, 2, "cub"), ("G3Er", 1, 2, "cub"), ("G3Ei", 2, 2, "cub"))
_THETA = lambda N: np.exp(-2j * np.pi * np.arange(N) / N)


@functools.lru_cache(maxsize=16)
def tables(alpha, harmonics=HARMONICS, degree=DEGREE, degree_periodic=DEGREE_PERIODIC, N=N_SPECTRAL, order=2,
           e_max=E_TABLE):
    """Build the tables of notes §6 for one alpha (cached per argument tuple); order 3 adds
    G3 (cubic in eta, zeta), H2, w2, v2 (bilinear). e_max: the fits span e <= e_max (W <=
    rho^2(e_max); Tier)."""
    alpha = float(alpha)
    w_max = w_max_of(e_max)
    x, _W, rho, e = _nodes(w_max=w_max)
    runs = _basis_runs(alpha, e, N, order)
    # rows below `zero` x the quantity's scale vanish identically (notes §6: parity); the
    # third-order terms carry the 45-degree complex step's rounding (~1e-12 relative)
    rel = lambda name: 1e-9 if name[-1] == "2" or name[:2] in ("G3", "w2") else 1e-12
    rows, mats, err = [], [], {}
    G = ("G1", "G2", "G3")
    rate_defs = [(nm, (lambda r, g=G[o], i=i: r[g][i] if i == 0 else r[g][i] / e), k) for nm, i, o, k in _RATES2]
    rate_defs.append(("H1", lambda r: r["H1"], "lin"))
    if order >= 3:
        rate_defs += [(nm, (lambda r, g=G[o], i=i: r[g][i] if i == 0 else r[g][i] / e), k) for nm, i, o, k in _RATES3]
        rate_defs.append(("H2", lambda r: r["H2"], "bil"))
    for name, get, kind in rate_defs:
        mons = _monomials(runs, get, kind)
        scale = max(1.0, max(np.max(np.abs(v)) for v in mons.values()))
        for mon, vals in mons.items():
            if np.max(np.abs(vals)) < rel(name) * scale:
                continue
            c, r = _fit(x, rho, 0, vals, degree)
            rows.append((name, mon)), mats.append(c)
            err[name] = max(err.get(name, 0.0), r)
    periodic = []
    M = int(harmonics)
    pdefs = [("w1f", lambda r: r["w1"][0], "lin"), ("v1", lambda r: r["v1"], "lin"),
             ("w1E", lambda r: (r["w1"][1] + 1j * r["w1"][2]) * _THETA(N), "lin")]
    if order >= 3:
        pdefs += [("w2f", lambda r: r["w2"][0], "bil"), ("v2", lambda r: r["v2"], "bil"),
                  ("w2E", lambda r: (r["w2"][1] + 1j * r["w2"][2]) * _THETA(N), "bil")]
    for name, get, kind in pdefs:
        prow, pmat = [], []
        mons = _monomials(runs, get, kind)
        scale = max(1.0, max(np.max(np.abs(v)) for v in mons.values()))
        for mon, samp in mons.items():
            if name.endswith("E"):
                c = np.fft.fft(samp, axis=-1) / N                 # Q = exp(-i theta) P_E = sum q_m e^{im theta}
                coef = {m: c[:, m % N] for m in range(-M, M + 1)}
            else:
                c = 2.0 * np.fft.rfft(samp, axis=-1) / N          # g = Re sum_k c_k e^{ik theta}
                coef = {m: c[:, m] for m in range(1, M + 1)}
            for m, cm in coef.items():
                for part, vals in ((0, cm.real), (1, cm.imag)):
                    if np.max(np.abs(vals)) < rel(name) * scale:
                        continue
                    cc, r = _fit(x, rho, abs(m), vals, degree_periodic)
                    prow.append((mon, m, part)), pmat.append(cc)
                    err[name] = max(err.get(name, 0.0), r)
        mat = np.array(pmat).reshape(len(pmat), degree_periodic + 1)
        mat.flags.writeable = False
        periodic.append((name, mat, tuple(prow)))
    R = np.array(mats)
    R.flags.writeable = False
    return Tables(alpha, R, tuple(rows), tuple(periodic), tuple(err.items()), int(order), w_max)


def tier_tables(alpha, tier=FULL, order=2):
    """The tables of one Tier."""
    return tables(alpha, tier.harmonics, tier.degree, tier.degree_periodic, order=order, e_max=tier.e_max)
