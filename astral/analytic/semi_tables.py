"""Second-order averaging for all e (--method semi): the spectral scheme and its tables.

Notation of /work/shared/notes/second-order-averaging.md (the notes): elements x = (f, he, ge),
he = e cos w, ge = e sin w (ge is NOT the thesis k = 1/H^2), u = f q, q = 1 + he cos(phi) + ge sin(phi).
The exact osculating equations are dx/dphi = eps F(x, phi), dt/dphi = G(x, phi) (notes §1).

Two providers of the same quantities, used by the one scheme in semi.py:

* `Spectral` (slow reference): averages and periodic parts by N-point FFTs in phi at every call
  (notes §2), directional derivatives by complex step (F and G are real-analytic);
* `tables(alpha)` (the shipped form): the structure of notes §6 -- rates are powers of f times
  functions of W = rho^2 (rho = e/(1 + sqrt(1 - e^2))), linear/bilinear in (eta, zeta); periodic
  parts are harmonics in theta = phi - w. Every harmonic is written as
      D_m(W) z^m,   z = rho exp(i theta) = b (C + i S),   b = 1/(1 + sqrt(1 - e^2)),
  C = e cos(theta), S = e sin(theta): the factor rho^m of the m-th coefficient is taken out
  analytically, so the tables are polynomials in W and the whole form is smooth in (he, ge) at
  e = 0 (no exp(i w) = E/e; CasADi-safe, Hessian included). D_m are fitted by least squares in
  the absolute sense (basis rho^m T_n(x(W))) from spectral passes at Chebyshev nodes in W.
  Built once per alpha (functools.lru_cache), domain e <= E_TABLE (callers flag beyond).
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


W_MAX = float(rho_of_e2(E_TABLE ** 2)[0])   # 0.3929


# ----------------------------------------------------------------------------- exact forcing
def forcing(alpha, f, he, ge, eta, zeta, phi):
    """eps^-1 dx/dphi = (Ff, Fh, Fg) of the osculating elements (notes §1; checked there against a
    Cartesian integration). Real-analytic: also evaluates at complex (f, he, ge) (complex step)."""
    c, s = np.cos(phi), np.sin(phi)
    q = 1.0 + he * c + ge * s
    qp = -he * s + ge * c                     # u'/f
    W = f ** (alpha - 2.0) * q ** (alpha - 3.0)
    S = zeta * q + eta * qp
    return (-2.0 * eta * f * W,
            W * (2.0 * eta * (c + he) + S * s),
            W * (2.0 * eta * (s + ge) - S * c))


def clock(f, he, ge, phi):
    """G = dt/dphi = f^(-3/2) q^(-2) (notes §1)."""
    q = 1.0 + he * np.cos(phi) + ge * np.sin(phi)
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


def spectral_terms(alpha, f, he, ge, eta, zeta, N=N_SPECTRAL):
    """Every term of the scheme at mean elements y = (f, he, ge) (arrays; a trailing axis of N
    samples phi_j = 2 pi j/N is added), notes §2:
        G1 = <F>, w1 = A[F], G2 = <DF.w1>, H0 = <G>, H1 = <DG.w1>, v0 = A[G],
        v1 = A[DG.w1 - A[DG.G1]].
    Returns a dict of averages (shape of y) and samples (shape of y + (N,))."""
    phi = 2.0 * np.pi * np.arange(N) / N
    y = tuple(np.asarray(v, float)[..., None] for v in (f, he, ge))
    eta, zeta = (np.asarray(v, float)[..., None] for v in (eta, zeta))
    F = lambda a, b, c: forcing(alpha, a, b, c, eta, zeta, phi)
    Gc = lambda a, b, c: clock(a, b, c, phi)
    Fj = F(*y)
    G1 = tuple(np.mean(v, axis=-1) for v in Fj)
    w1 = tuple(antiderivative(v) for v in Fj)
    G2 = tuple(np.mean(v, axis=-1) for v in _jvp(F, y, w1))
    Gj = Gc(*y)
    DGw1 = _jvp(Gc, y, w1)
    DGG1 = _jvp(Gc, y, tuple(v[..., None] for v in G1))
    return dict(G1=G1, G2=G2, H0=np.mean(Gj, axis=-1), H1=np.mean(DGw1, axis=-1),
                w1=w1, v0=antiderivative(Gj), v1=antiderivative(DGw1 - antiderivative(DGG1)))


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
    ~1-2 ms per case). Same interface as Tables; numpy only."""

    def __init__(self, alpha, N=64):
        self.alpha, self.N = float(alpha), int(N)

    def rates(self, eps, eta, zeta, f, he, ge):
        s = spectral_terms(self.alpha, f, he, ge, eta, zeta, self.N)
        G1, G2 = s["G1"], s["G2"]
        return (G1[0] + eps * G2[0], G1[1] + eps * G2[1], G1[2] + eps * G2[2], s["H0"] / eps + s["H1"])

    def periodic(self, eps, eta, zeta, f, he, ge, phi, time=True):
        s = spectral_terms(self.alpha, f, he, ge, eta, zeta, self.N)
        w1 = tuple(fourier_eval(v, phi) for v in s["w1"])
        if not time:
            return w1, None, None
        return w1, fourier_eval(s["v0"], phi), fourier_eval(s["v1"], phi)


# ----------------------------------------------------------------------------- tables
class Tables(NamedTuple):
    """Per-alpha tables (read-only arrays). rates: matrix (rows x DEGREE+1) of Chebyshev
    coefficients in x = 2 W/W_MAX - 1, rate_rows[i] = (quantity, monomial); periodic[name] =
    (matrix (rows x DEGREE_PERIODIC+1), rows) with rows (monomial, m, part): part 0/1 = real/imaginary coefficient of z^m
    (m < 0: of conj(z)^|m|, the E functions only). Monomials: 'e' eta, 'z' zeta, 'ee', 'zz', 'ez'."""
    alpha: float
    rates: np.ndarray
    rate_rows: tuple
    periodic: tuple             # ((name, matrix, rows), ...)
    fit_error: dict             # max abs fit residual per quantity at the nodes (diagnostic)

    def periodic_table(self, name):
        for n, mat, rows in self.periodic:
            if n == name:
                return mat, rows
        raise KeyError(name)


def _nodes(n=N_NODES):
    x = np.cos(np.pi * (np.arange(n) + 0.5) / n)
    W = 0.5 * W_MAX * (x + 1.0)
    rho = np.sqrt(W)
    return x, W, rho, 2.0 * rho / (1.0 + W)      # e = 2 rho/(1 + rho^2)


def _fit(x, rho, m, vals, degree):
    """Least-squares D(W) with rho^m D(W) ~ vals in the absolute sense (basis rho^m T_n(x))."""
    V = np.polynomial.chebyshev.chebvander(x, degree) * (rho ** m)[:, None]
    scale = np.max(np.abs(V), axis=0)
    c = np.linalg.lstsq(V / scale, vals, rcond=1e-15)[0] / scale
    return c, float(np.max(np.abs(V @ c - vals)))


def _basis_runs(alpha, e, N):
    """spectral_terms at f = 1, w = 0 for the (eta, zeta) bases (1,0), (0,1), (1,1)."""
    return [spectral_terms(alpha, 1.0, e, 0.0, np.full_like(e, a), np.full_like(e, b), N)
            for a, b in ((1.0, 0.0), (0.0, 1.0), (1.0, 1.0))]


def _monomials(runs, get, bilinear):
    """Coefficients of the (eta, zeta) monomials of a linear or bilinear quantity."""
    a, b, c = (get(r) for r in runs)
    return {"ee": a, "zz": b, "ez": c - a - b} if bilinear else {"e": a, "z": b}


@functools.lru_cache(maxsize=16)
def tables(alpha, harmonics=HARMONICS, degree=DEGREE, degree_periodic=DEGREE_PERIODIC, N=N_SPECTRAL):
    """Build the tables of notes §6 for one alpha (cached per argument tuple)."""
    alpha = float(alpha)
    x, W, rho, e = _nodes()
    runs = _basis_runs(alpha, e, N)
    zero = 1e-13
    rows, mats, err = [], [], {}
    rate_defs = [("G1f", lambda r: r["G1"][0], False), ("G1Er", lambda r: r["G1"][1] / e, False),
                 ("G1Ei", lambda r: r["G1"][2] / e, False), ("G2f", lambda r: r["G2"][0], True),
                 ("G2Er", lambda r: r["G2"][1] / e, True), ("G2Ei", lambda r: r["G2"][2] / e, True),
                 ("H1", lambda r: r["H1"], False)]
    for name, get, bil in rate_defs:
        for mon, vals in _monomials(runs, get, bil).items():
            if np.max(np.abs(vals)) < zero:
                continue                      # vanishes identically (notes §6)
            c, r = _fit(x, rho, 0, vals, degree)
            rows.append((name, mon)), mats.append(c)
            err[name] = max(err.get(name, 0.0), r)
    periodic = []
    M = int(harmonics)
    for name, get in (("w1f", lambda r: r["w1"][0]), ("v1", lambda r: r["v1"]),
                      ("w1E", lambda r: (r["w1"][1] + 1j * r["w1"][2]) * np.exp(-2j * np.pi * np.arange(N) / N))):
        prow, pmat = [], []
        for mon, samp in _monomials(runs, get, False).items():
            if name == "w1E":
                c = np.fft.fft(samp, axis=-1) / N                 # Q = exp(-i theta) P_E = sum q_m e^{im theta}
                ms = list(range(-M, M + 1))
                coef = {m: c[:, m % N] for m in ms}
            else:
                c = 2.0 * np.fft.rfft(samp, axis=-1) / N          # g = Re sum_k c_k e^{ik theta}
                coef = {m: c[:, m] for m in range(1, M + 1)}
            for m, cm in coef.items():
                for part, vals in ((0, cm.real), (1, cm.imag)):
                    if np.max(np.abs(vals)) < zero:
                        continue
                    cc, r = _fit(x, rho, abs(m), vals, degree_periodic)
                    prow.append((mon, m, part)), pmat.append(cc)
                    err[name] = max(err.get(name, 0.0), r)
        mat = np.array(pmat).reshape(len(pmat), degree_periodic + 1)
        mat.flags.writeable = False
        periodic.append((name, mat, tuple(prow)))
    R = np.array(mats)
    R.flags.writeable = False
    return Tables(alpha, R, tuple(rows), tuple(periodic), err)
