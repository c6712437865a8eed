"""Revolution averages and the general-alpha averaged rates of the first approximation.

Thesis section V (eqs. (25)-(31) generalized to any alpha, all e < 1), as re-derived in
docs/notes/thesis-check.md §2. With theta = phi - omega and <.> the mean over theta:

    M_nu(e)   = <(1 + e cos th)^nu> = 2F1(-nu/2, (1-nu)/2; 1; e^2)          (eq. (25), any nu)
    df/dphit  = -2 eta f^(alpha-1) M_(alpha-3)                              (eq. (26), (35), (41), (47), (53))
    de/dphit  =  eta f^(alpha-2) e Ge(e),  domega/dphit = -zeta f^(alpha-2) Gw(e)
    Ge = <(1+ec)^(alpha-3) (1 + c^2)> + 2 (alpha-3) <(1+ec)^(alpha-4) s^2>
    Gw = (alpha-2) <(1+ec)^(alpha-3) s^2>

Ge and Gw come from <(1+ec)^nu c> = nu e <(1+ec)^(nu-1) s^2> (integration by parts),
so they have no 1/e and no cancellation at small e. They are even in e.

Quadrature: the trapezoid rule on the half circle (equivalent to N = 2 * N_HALF
equispaced nodes on the full circle) is spectrally accurate for these periodic
analytic integrands; the error decays like exp(-N acosh(1/e)). With N_HALF = 64 the
measured error against mpmath is < 3e-15 for e <= 0.9 (tests/test_averages.py).

Series (the fast path): M_(alpha-3), Ge and Gw are power series in z = e^2 with
coefficients computed once per alpha (Ge in coefficient space from M_(alpha-1) and
M_(alpha-3), so no 1/e^2 cancellation; Gw from its 2F1 form), summed by Horner with the
number of terms chosen in Python so that the neglected tail is < SERIES_TOL relative to
the sum of the moduli of the terms. On numpy the degree comes from the largest e actually
present in the array (so there is nothing to "check" afterwards); e > E_SERIES_MAX
(where the series would need > ~100 terms) falls back to the quadrature, element by
element. On CasADi the series is used only when a Python bound e_max is given (else the
quadrature): a polynomial in z = ec^2 + es^2, no sqrt, no pow.

Every function broadcasts over numpy arrays of e (cases) and evaluates on CasADi
SX/MX scalars (1x1 symbols): one formula, two backends.
"""
import bisect
import functools

import numpy as np

import casadi as _ca

N_HALF = 64            # half-circle trapezoid intervals (N = 128 nodes on the circle)
E_SMOOTH2 = 1e-30      # e = sqrt(ec^2 + es^2 + E_SMOOTH2): finite derivatives at e = 0
E_SERIES_MAX = 0.8     # series in e^2 up to this e (<= ~100 terms at alpha = 0), quadrature beyond
SERIES_TOL = 1e-16     # neglected series tail / sum of |terms| (tests/test_averages.py)
_K_TAB = 400           # coefficients kept per series (tail estimate reaches far beyond the degree used)


_AI = getattr(_ca, "ArrayInterface", ())
_SYM = (_ca.SX, _ca.MX) + ((_AI,) if _AI else ())


def _is_symbolic(x):
    """CasADi SX/MX, or the wrapper numpy ufuncs return on them in numpy mode."""
    return isinstance(x, _SYM)


def unwrap(x):
    """The plain CasADi object behind a numpy-mode wrapper (np.sqrt(SX) etc.); else x."""
    return x._v if _AI and isinstance(x, _AI) else x


@functools.lru_cache(maxsize=8)
def _nodes(n_half):
    """Half-circle trapezoid nodes (cos th, sin^2 th, weights) for n_half intervals."""
    th = np.pi * np.arange(n_half + 1) / n_half
    w = np.full(n_half + 1, 1.0 / n_half)
    w[0] = w[-1] = 0.5 / n_half
    c, s2 = np.cos(th), np.sin(th) ** 2
    for a in (c, s2, w):
        a.flags.writeable = False
    return c, s2, w


def _mean(fun, e, n_half=None):
    """<fun(1 + e cos th, cos th, sin^2 th)> by the trapezoid rule; e: array (...) or CasADi 1x1."""
    c, s2, w = _nodes(N_HALF if n_half is None else int(n_half))
    if _is_symbolic(e):
        e = unwrap(e)
        if e.numel() != 1:
            raise ValueError("CasADi path: averages take 1x1 symbols (map over cases)")
        cc, ss = _ca.DM(c), _ca.DM(s2)
        return _ca.dot(_ca.DM(w), fun(1.0 + e * cc, cc, ss))
    e = np.asarray(e, dtype=float)[..., None]
    return np.sum(fun(1.0 + e * c, c, s2) * w, axis=-1)


# --- power series in z = e^2 (fast path) --------------------------------------------

def _hyp_coefs(a, b, c, scale, n):
    """scale * coefficients of z^j in 2F1(a, b; c; z), j = 0..n-1 (floats)."""
    out, t = [], float(scale)
    for j in range(n):
        out.append(t)
        t *= (a + j) * (b + j) / ((c + j) * (j + 1.0))
    return out


def _M_coefs(nu, n=_K_TAB):
    """Coefficients of z^j in M_nu = 2F1(-nu/2, (1-nu)/2; 1; z)."""
    return _hyp_coefs(-nu / 2.0, (1.0 - nu) / 2.0, 1.0, 1.0, n)


@functools.lru_cache(maxsize=64)
def series3(alpha):
    """(3, _K_TAB) coefficients in z = e^2 of (M_(alpha-3), Ge, Gw):
    Ge z = M_(alpha-1) - (1-z) M_(alpha-3) term by term; Gw = ((alpha-2)/2) 2F1((3-alpha)/2, (4-alpha)/2; 2; z)."""
    alpha = float(alpha)
    m3 = _M_coefs(alpha - 3.0, _K_TAB + 1)
    m1 = _M_coefs(alpha - 1.0, _K_TAB + 1)
    ge = [m1[j + 1] - m3[j + 1] + m3[j] for j in range(_K_TAB)]
    gw = _hyp_coefs((3.0 - alpha) / 2.0, (4.0 - alpha) / 2.0, 2.0, (alpha - 2.0) / 2.0, _K_TAB)
    return np.array([m3[:_K_TAB], ge, gw])


@functools.lru_cache(maxsize=64)
def _degree_table(key, kind, tol=SERIES_TOL):
    """(z thresholds, degrees): degree K is enough for z <= threshold[K] (tail < SERIES_TOL)."""
    C = np.abs(np.atleast_2d(series3(key) if kind == 3 else np.array(_M_coefs(key))))
    zs = np.linspace(0.0, E_SERIES_MAX ** 2, 1025)[1:]
    pw = zs[:, None] ** np.arange(C.shape[1])[None, :]          # (nz, n)
    terms = np.max(C[None, :, :] * pw[:, None, :], axis=1)      # worst series, (nz, n)
    total = np.sum(terms, axis=1)
    tail = np.cumsum(terms[:, ::-1], axis=1)[:, ::-1]            # tail[j] = sum_{i >= j}
    ok = tail <= tol * total[:, None]
    deg = np.argmax(ok, axis=1) - 1                             # last term kept
    deg = np.maximum.accumulate(np.maximum(deg, 0))
    if not ok[-1].any() or deg[-1] > C.shape[1] // 2:
        raise RuntimeError("series table too short for E_SERIES_MAX")  # pragma: no cover
    return zs, deg


def series_degree(key, zmax, kind=3, tol=None):
    """Horner degree for |z| <= zmax (key: alpha for kind 3, nu for kind 1), neglected tail < tol
    (default SERIES_TOL) relative to the sum of |terms|; None beyond E_SERIES_MAX^2."""
    zmax = float(zmax)
    if not zmax <= E_SERIES_MAX ** 2:          # also NaN
        return None
    if zmax <= 0.0:
        return 0
    zs, deg = _degree_table(float(key), kind, SERIES_TOL if tol is None else float(tol))
    return int(deg[min(bisect.bisect_left(zs, zmax), len(zs) - 1)])


def _horner(c, z, K):
    """sum_{j <= K} c[j] z^j (numpy array or CasADi scalar z)."""
    p = float(c[K]) + 0.0 * z
    for j in range(K - 1, -1, -1):
        p = p * z + float(c[j])
    return p


def _zmax(z):
    z = np.asarray(z, dtype=float)
    ok = np.isfinite(z) & (z <= E_SERIES_MAX ** 2)
    zm = float(np.max(z, where=ok, initial=0.0)) if z.size else 0.0
    return z, ok, zm


def averages3_z(alpha, z, e_max=None, tol=None):
    """(M_(alpha-3), Ge, Gw) from z = e^2 (>= 0): series where e <= E_SERIES_MAX (numpy: degree
    from max z present; CasADi: from the Python bound e_max, quadrature when None), else quadrature."""
    alpha = float(alpha)
    if _is_symbolic(z):
        K = None if e_max is None else series_degree(alpha, float(e_max) ** 2, tol=tol)
        if K is None:
            return averages3(alpha, np.sqrt(z + E_SMOOTH2), series=False)
        C = series3(alpha)
        return tuple(_horner(C[i], unwrap(z), K) for i in range(3))
    z, ok, zm = _zmax(z)
    K = series_degree(alpha, zm, tol=tol)
    C = series3(alpha)
    out = [_horner(C[i], z, K) for i in range(3)]
    if not ok.all():                       # large e (or NaN): quadrature on those elements only
        bad = ~ok
        out = [np.array(np.broadcast_to(o, z.shape), dtype=float) for o in out]
        q = averages3(alpha, np.sqrt(z[bad]), series=False)
        for o, v in zip(out, q):
            o[bad] = v
    return tuple(out)


def _series_or_quad(nu_key, kind_index, e, n_half, quad):
    """Series of one average (numpy, n_half None) with quadrature fallback; else quad(e)."""
    if n_half is not None or _is_symbolic(e):
        return quad(e)
    e = np.asarray(e, dtype=float)
    z, ok, zm = _zmax(e * e)
    if kind_index is None:
        K, c = series_degree(nu_key, zm, kind=1), _M_coefs(nu_key)
    else:
        K, c = series_degree(nu_key, zm), series3(nu_key)[kind_index]
    out = np.asarray(_horner(c, z, K), dtype=float)
    if not ok.all():
        bad = ~ok
        out = np.array(np.broadcast_to(out, z.shape), dtype=float)
        out[bad] = quad(e[bad])
    return out


def M(nu, e, n_half=None):
    """M_nu(e) = <(1 + e cos th)^nu>, shape of e; eq. (25) generalized (numpy: series, n_half: quadrature)."""
    return _series_or_quad(float(nu), None, e, n_half,
                           lambda x: _mean(lambda X, c, s2: X ** nu, x, n_half))


def Ge(alpha, e, n_half=None):
    """Ge = (de/dphit) / (eta e f^(alpha-2)), finite and even in e; Ge(0) = alpha - 3/2."""
    return _series_or_quad(float(alpha), 1, e, n_half,
                           lambda x: averages3(alpha, x, n_half, series=False)[1])


def Gw(alpha, e, n_half=None):
    """Gw = -(domega/dphit) / (zeta f^(alpha-2)), finite and even in e; Gw(0) = (alpha-2)/2."""
    return _series_or_quad(float(alpha), 2, e, n_half,
                           lambda x: averages3(alpha, x, n_half, series=False)[2])


def averages3(alpha, e, n_half=None, series=None, e_max=None):
    """(M_(alpha-3), Ge, Gw) at e: the power series in e^2 (numpy default; CasADi when e_max is
    given), else the trapezoid rule with a single power per node. series=False forces quadrature."""
    if series is None:
        series = n_half is None and (e_max is not None or not _is_symbolic(e))
    if series:
        e = unwrap(e)
        return averages3_z(alpha, e * e, e_max)
    c, s2, w = _nodes(N_HALF if n_half is None else int(n_half))
    a3 = alpha - 3.0
    if _is_symbolic(e):                       # one formula; only the weighted sum differs
        e = unwrap(e)
        c, s2, w = _ca.DM(c), _ca.DM(s2), _ca.DM(w)

        def wsum(v):
            return _ca.dot(w, v)
    else:
        e = np.asarray(e, dtype=float)[..., None]

        def wsum(v):
            return v @ w
    x = 1.0 + e * c
    p4 = x ** (alpha - 4.0)
    p3 = p4 * x
    m3 = wsum(p3)
    return m3, wsum(p3 * c * c) + m3 + 2.0 * a3 * wsum(p4 * s2), (alpha - 2.0) * wsum(p3 * s2)


def rates(alpha, eta, zeta, f, e, n_half=None):
    """(df, de, domega)/dphit of the first approximation for all e < 1; docs/notes/thesis-check.md eq. 2.2."""
    fa2 = f ** (alpha - 2.0)
    df = -2.0 * eta * f * fa2 * M(alpha - 3.0, e, n_half)       # eq. (25)-(26) generalized
    de = eta * fa2 * e * Ge(alpha, e, n_half)                   # eq. (31) generalized
    dw = -zeta * fa2 * Gw(alpha, e, n_half)                     # eq. (30) generalized
    return df, de, dw


def ecc(ec, es):
    """e = |(ec, es)|, smoothed by E_SMOOTH2 so derivatives stay finite at e = 0 (the averages
    are even in e, so the smoothing changes them by O(E_SMOOTH2))."""
    return np.sqrt(ec * ec + es * es + E_SMOOTH2)


def rates_fecc(alpha, eta, zeta, f, ec, es, n_half=None, e_max=None):
    """(df, dec, des)/dphit for ec = e cos omega, es = e sin omega: singularity-free at e = 0.
    e_max: Python bound on e for the series on CasADi (numpy picks the series degree itself)."""
    fa2 = f ** (alpha - 2.0)
    if n_half is None and (e_max is not None or not _is_symbolic(ec * ec + es * es)):
        m3, ge, gw = averages3_z(alpha, ec * ec + es * es, e_max)
    else:
        m3, ge, gw = averages3(alpha, ecc(ec, es), n_half, series=False)
    df = -2.0 * eta * f * fa2 * m3
    dec = fa2 * (eta * ge * ec + zeta * gw * es)
    des = fa2 * (eta * ge * es - zeta * gw * ec)
    return df, dec, des


# --- small-e series (from the hypergeometric series of M_nu) ------------------------

def _a(nu, n):
    """Coefficient of e^(2n) in M_nu = 2F1(-nu/2, (1-nu)/2; 1; e^2) (0 for n < 0)."""
    return _M_coefs(nu, n + 1)[n] if n >= 0 else 0.0


def M_series(nu, e, order=4):
    """M_nu to O(e^(2 order + 2)): 1 + nu(nu-1) e^2/4 + ..."""
    e2 = e * e
    return sum(_a(nu, n) * e2 ** n for n in range(order + 1))


def Ge_series(alpha, e, order=4):
    """Ge = [M_(alpha-1) - (1-e^2) M_(alpha-3)]/e^2 as a series: alpha - 3/2 + ..."""
    e2 = e * e
    return sum((_a(alpha - 1, n) - _a(alpha - 3, n) + _a(alpha - 3, n - 1)) * e2 ** (n - 1)
               for n in range(1, order + 2))


def Gw_series(alpha, e, order=4):
    """Gw = [M_(alpha-1) - M_(alpha-2)]/e^2 as a series: (alpha-2)/2 + ..."""
    e2 = e * e
    return sum((_a(alpha - 1, n) - _a(alpha - 2, n)) * e2 ** (n - 1) for n in range(1, order + 2))
