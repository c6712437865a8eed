"""The table lookups of --method semi (semi.py's scheme): rates and periodic parts from the
per-alpha tables of semi_tables, on numpy arrays and on CasADi SX symbols alike.

Every lookup is written once on "stacks" -- a column of per-point values: on numpy a (k, n)
array (points on the last axis), on CasADi an SX k x 1 column -- with four backend primitives
(stack, combine, take, colsum), so the numpy path makes a few array calls per table instead
of a few per table row (575 rows at order 3). Measured (2026-12-22, one process, best of 5, a
semi3 arc at alpha 1.4 over tau <= 0.45): 6.2 ms for 2 points against 13.9 ms with the row
loops, 9.5 against 18.8 ms for 50, 17.5 against 21.3 us per point for 20000 (with astral.heap's
malloc thresholds; without them the large stacks cost page faults). The sums run in a fixed
order, the same for every number of points >= 2 (numpy reduces a (k, n >= 2) stack along axis 0
sequentially; arc_semi never hands it one point), so a case's bits do not depend on its block.
"""
import functools
from typing import NamedTuple

import numpy as np

from ..core.kepler import kepler_periodic
from . import averages as av
from .semi_tables import E_TABLE, W_MAX, rho_of_e2, tier_tables


def is_sym(*xs):
    return any(av._is_symbolic(x) for x in xs)


def stack(xs):
    """Stack of per-point values (numpy arrays or floats broadcast together; SX scalars)."""
    if is_sym(*xs):
        import casadi as ca
        return ca.vertcat(*[av.unwrap(x) for x in xs])
    if all(isinstance(x, np.ndarray) for x in xs) and len({x.shape for x in xs}) == 1:
        return np.stack(xs)
    return np.stack(np.broadcast_arrays(*[np.asarray(x, float) for x in xs]))


def take(S, idx):
    """Rows idx (a constant index array) of a stack."""
    return S[list(map(int, idx))] if not isinstance(S, np.ndarray) else S[idx]


def weighted(S, w):
    """The stack's rows times the constant weights w (one per row)."""
    if not isinstance(S, np.ndarray):
        import casadi as ca
        return S * ca.DM(w)
    return S * np.reshape(w, (-1,) + (1,) * (S.ndim - 1))


def colsum(S):
    """Sum of a stack's rows (in row order)."""
    if not isinstance(S, np.ndarray):
        import casadi as ca
        return ca.sum1(S)
    return np.add.reduce(S, axis=0)


def _cheb(W, degree, w_max=W_MAX):
    """Chebyshev basis T_0..T_degree at x = 2 W/w_max - 1 (a stack), by doubling:
    T_(k+i) = 2 T_k T_i - T_(k-i), i = 1..min(k, degree - k), k = 1, 2, 4, ... (numpy: three
    array calls per doubling)."""
    x = W * (2.0 / w_max) - 1.0
    if is_sym(x):
        T = [1.0 + 0.0 * x, x]
        k = 1
        while k < degree:
            t2 = 2.0 * T[k]
            T += [t2 * T[i] - T[k - i] for i in range(1, min(k, degree - k) + 1)]
            k = len(T) - 1
        return stack(T[:degree + 1])
    x = np.asarray(x, float)
    T = np.empty((degree + 1,) + x.shape)
    T[0] = 1.0 + 0.0 * x
    if degree:
        T[1] = x
    k = 1
    while k < degree:
        j = min(k, degree - k)
        out = T[k + 1:k + j + 1]
        np.multiply(2.0 * T[k], T[1:j + 1], out=out)
        np.subtract(out, T[k - j:k][::-1], out=out)
        k += j
    return T


def combine(mat, basis):
    """mat (constant) times the first mat.shape[1] rows of the stack basis: the table lookup
    (a stack of mat.shape[0] rows)."""
    B = basis[:mat.shape[1]]
    if not isinstance(B, np.ndarray):
        import casadi as ca
        return ca.mtimes(ca.sparsify(ca.DM(mat)), B)
    B2 = B.reshape(B.shape[0], -1)
    # one point: numpy's product would be a matrix-vector product, whose sums round differently
    # from the matrix product of two or more points (measured: 3 of 3 values of a one-case batch
    # differed in the last bit) -- computed as two equal points, so that a case's bits do not
    # depend on how many cases share the call
    out = np.dot(mat, np.repeat(B2, 2, axis=1))[:, :1] if B2.shape[1] == 1 else np.dot(mat, B2)
    return out.reshape((mat.shape[0],) + B.shape[1:])


MONOMIALS = ("e", "z", "ee", "zz", "ez", "eee", "eez", "ezz", "zzz")


def monomials(eta, zeta, order=2):
    m = {"e": eta, "z": zeta, "ee": eta * eta, "zz": zeta * zeta, "ez": eta * zeta}
    if order >= 3:
        m.update(eee=m["ee"] * eta, eez=m["ee"] * zeta, ezz=m["zz"] * eta, zzz=m["zz"] * zeta)
    return m


def _mono_stack(mono, like):
    """The monomials in MONOMIALS order (those of order 2 only: zeros after), broadcast to the
    points of `like` (a per-point value)."""
    z = 0.0 * like
    return stack([mono[k] + z if k in mono else z for k in MONOMIALS])


class _Plan(NamedTuple):
    """The rows of one table arranged for the lookup. Rates: mono = each row's monomial (index in
    MONOMIALS), groups = ((rate name, first row, end row), ...). Periodic tables: mat = the
    coefficient rows sorted by (monomial, part, m) with zero rows filling the gaps, so that each
    block multiplies a contiguous run of z powers; blocks = ((monomial, ((part, first row, end
    row, first m), ...)), ...)."""
    mono: np.ndarray = None
    groups: tuple = ()
    mat: np.ndarray = None
    blocks: tuple = ()


def _periodic_plan(mat, rows):
    order = list(dict.fromkeys(mon for mon, _, _ in rows))
    by = {}
    for (mon, m, part), coef in zip(rows, mat):
        by.setdefault((mon, part), {})[m] = coef
    out, blocks = [], []
    for mon in order:
        parts = []
        for part in (0, 1):
            ms = by.get((mon, part))
            if not ms:
                continue
            lo, hi = min(ms), max(ms)
            parts.append((part, len(out), len(out) + hi - lo + 1, lo))
            out += [ms.get(m, np.zeros(mat.shape[1])) for m in range(lo, hi + 1)]
        blocks.append((mon, tuple(parts)))
    K = np.array(out).reshape(len(out), mat.shape[1])
    K.flags.writeable = False
    return _Plan(mat=K, blocks=tuple(blocks))


@functools.lru_cache(maxsize=32)
def table_plans(alpha, tier, order):
    """The tables' plans and the highest harmonic (once per table set: a semi_tables.Tier)."""
    tab = tier_tables(alpha, tier, order)
    mi = {k: i for i, k in enumerate(MONOMIALS)}
    names = [n for n, _ in tab.rate_rows]
    groups = tuple((n, names.index(n), len(names) - names[::-1].index(n)) for n in dict.fromkeys(names))
    assert all(set(names[a:b]) == {n} for n, a, b in groups), "a rate's table rows must be consecutive"
    plans = {"rates": _Plan(mono=np.array([mi[m] for _, m in tab.rate_rows]), groups=groups)}
    plans.update((name, _periodic_plan(mat, rows)) for name, mat, rows in tab.periodic if rows)
    M = max([abs(m) for _, _, rows in tab.periodic for _, m, _ in rows], default=0)
    return plans, M


class Elements:
    """Powers of f and the e-functions shared by the rates and the periodic parts."""

    def __init__(self, alpha, f, ec, es, degree, clip, w_max=W_MAX):
        """w_max: the tables' fit variable x = 2 W/w_max - 1 (Tables.w_max). numpy clips e at
        E_TABLE whatever the tables' domain: beyond a smaller one (semi_tables.FAST) the fits
        extrapolate, smoothly, as on CasADi symbols (which are never clipped)."""
        if clip:                                            # numpy: stay inside the domain
            f = np.maximum(f, 1e-300)
        e2 = ec * ec + es * es
        if clip:
            e2 = np.minimum(e2, E_TABLE ** 2)
        lf = np.log(f)
        self.f, self.ec, self.es, self.e2 = f, ec, es, e2
        self.fa2 = np.exp(lf * (alpha - 2.0))               # f^(alpha-2)
        self.f15 = np.exp(lf * -1.5)                        # f^(-3/2)
        self.W, self.b = rho_of_e2(e2)
        self.s2 = 1.0 - e2
        self.T = _cheb(self.W, degree, w_max)


def rates(tab, eps, eta, zeta, el, plans, row_mono=None):
    """dZ/dtau = (G1 + eps G2, H0/eps + H1) from the tables (notes §6):
    G1_f = f^(a-1) eta a1, G1_E = f^(a-2) E (eta b1 + i zeta c1),
    G2_f = f^(2a-3) eta zeta a2, G2_E = f^(2a-4) E (eta zeta b2 + i (eta^2 c2 + zeta^2 d2)),
    H0 = f^(-3/2) (1-e^2)^(-3/2), H1 = f^(a-7/2) zeta h1 (a = alpha, E = ec + i es).
    plans: table_plans(...)[0]; row_mono: rate_monomials(...) (computed here when not given)."""
    plan = plans["rates"]
    if row_mono is None:
        row_mono = rate_monomials(tab, plans, eta, zeta, el.W)
    terms = combine(tab.rates, el.T) * row_mono
    acc = {name: terms[a] if b == a + 1 else colsum(terms[a:b]) for name, a, b in plan.groups}
    g = lambda n: acc.get(n, 0.0)
    fa2, f, ec, es = el.fa2, el.f, el.ec, el.es
    p1, p2 = fa2, (eps * fa2) * fa2                      # f^(a-2), eps f^(2a-4)
    Rf, R1, I1 = (p1 * g(q + "1" + c) + p2 * g(q + "2" + c) for q, c in (("G", "f"), ("G", "Er"), ("G", "Ei")))
    H = fa2 * g("H1")
    if tab.order >= 3:                                   # eps^2 G3 ~ eps^2 f^(3a-6); eps H2 ~ eps f^(2a-11/2)
        p3 = (eps * fa2) * p2
        Rf, R1, I1 = Rf + p3 * g("G3f"), R1 + p3 * g("G3Er"), I1 + p3 * g("G3Ei")
        H = H + p2 * g("H2")
    df = f * Rf
    dec = ec * R1 - es * I1
    des = es * R1 + ec * I1
    dT = el.f15 * (1.0 / (eps * el.s2 * np.sqrt(el.s2)) + H)
    return df, dec, des, dT


def rate_monomials(tab, plans, eta, zeta, like):
    """The (eta, zeta) monomial of each rate table row, at the points of `like` (a stack: it
    depends on the thrust direction only, so an arc computes it once for all its rate calls)."""
    return take(_mono_stack(monomials(eta, zeta, tab.order), like), plans["rates"].mono)


def zpowers(z, M):
    """[(Re z^m, Im z^m)] for m = 0..M."""
    zr, zi = z
    P = [(1.0 + 0.0 * zr, 0.0 * zr), (zr, zi)]
    for _ in range(M - 1):
        a, c = P[-1]
        P.append((a * zr - c * zi, a * zi + c * zr))
    return P


def zfull(z, M):
    """The z powers for m = -M..M as two stacks (row m + M): Re z^|m| and s Im z^|m|, s = sign(m)
    (conj(z)^|m| for m < 0). numpy: by doubling, z^(k+j) = z^k z^j for j = 1..k, a few array
    calls for all M powers."""
    zr, zi = z
    if is_sym(zr, zi):
        P = zpowers(z, M)
        return (stack([P[abs(m)][0] for m in range(-M, M + 1)]),
                stack([-P[-m][1] if m < 0 else P[m][1] for m in range(-M, M + 1)]))
    zr, zi = np.broadcast_arrays(np.asarray(zr, float), np.asarray(zi, float))
    R, I = np.empty((M + 1,) + zr.shape), np.empty((M + 1,) + zr.shape)
    R[0], I[0] = 1.0, 0.0
    if M:
        R[1], I[1] = zr, zi
    k = 1
    while k < M:
        j = min(k, M - k)
        a, b, c, d = R[k], I[k], R[1:j + 1], I[1:j + 1]
        R[k + 1:k + j + 1] = a * c - b * d
        I[k + 1:k + j + 1] = a * d + b * c
        k += j
    return np.concatenate([R[:0:-1], R]), np.concatenate([-I[:0:-1], I])


def _series(tab, name, mono, el, Z, plans):
    """sum over the rows of one periodic table: (Re, Im) of sum D_m z^m (+ conj(z)^|m|, m < 0);
    mono: monomials, Z: zfull. A row's coefficient c (part 0) or i c (part 1) adds
    part 0: (c Re z^m, c Im z^m), part 1: (-c Im z^m, c Re z^m); the sums of each monomial's
    blocks are multiplied by the monomial once."""
    if name not in plans:               # vanishes identically (w1_f at alpha = 3: F_f = -2 eta f^2)
        return 0.0, 0.0
    plan = plans[name]
    ZR, ZI = Z
    M = (ZR.shape[0] - 1) // 2
    V = combine(plan.mat, el.T)
    re = im = 0.0
    for mon, parts in plan.blocks:
        rk = ik = 0.0
        for part, a, b, lo in parts:
            Vb, zr, zi = V[a:b], ZR[lo + M:lo + M + b - a], ZI[lo + M:lo + M + b - a]
            if part == 0:
                rk, ik = rk + colsum(Vb * zr), ik + colsum(Vb * zi)
            else:
                rk, ik = rk - colsum(Vb * zi), ik + colsum(Vb * zr)
        re, im = re + mono[mon] * rk, im + mono[mon] * ik
    return re, im


def periodic(tab, eps, eta, zeta, el, phi, plans, time=True):
    """w1 (and v0, v1 when time) at the mean elements el and phi (notes §6):
    w1_f = f^(a-1) Re P_f, w1_E = f^(a-2) exp(i phi) P_E, v1 = f^(a-7/2) Re P_1, each P a series
    in z = rho exp(i theta) = b (C + i S); v0 = kepler_periodic (closed form of A[G]).
    plans: table_plans(...)."""
    plans, M = plans
    c, s = np.cos(phi), np.sin(phi)
    C = el.ec * c + el.es * s                  # e cos(theta)
    S = el.ec * s - el.es * c                  # e sin(theta)
    Zs = zfull((el.b * C, el.b * S), M)
    mono = monomials(eta, zeta, tab.order)
    fa2 = el.fa2
    wf = (el.f * fa2) * _series(tab, "w1f", mono, el, Zs, plans)[0]
    Pr, Pi = _series(tab, "w1E", mono, el, Zs, plans)
    if tab.order >= 3:                  # w1 + eps w2: w2_f ~ f^(2a-3), w2_E ~ f^(2a-4) exp(i phi) P2
        p = eps * fa2
        wf = wf + (p * el.f * fa2) * _series(tab, "w2f", mono, el, Zs, plans)[0]
        P2r, P2i = _series(tab, "w2E", mono, el, Zs, plans)
        Pr, Pi = Pr + p * P2r, Pi + p * P2i
    wh, wg = fa2 * (c * Pr - s * Pi), fa2 * (s * Pr + c * Pi)
    if not time:
        return (wf, wh, wg), None, None
    v0 = kepler_periodic(el.f, C, S)
    v1 = _series(tab, "v1", mono, el, Zs, plans)[0]
    if tab.order >= 3:                  # v1 + eps v2, v2 ~ f^(2a-11/2)
        v1 = v1 + (eps * fa2) * _series(tab, "v2", mono, el, Zs, plans)[0]
    return (wf, wh, wg), v0, (fa2 * el.f15) * v1
