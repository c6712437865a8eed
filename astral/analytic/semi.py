"""Second-order averaging in phi for osculating elements, all e < 1 (--method semi, issue 10).

Scheme (docs/notes/second-order-averaging.md §2, "the notes"; derivation re-checked):

    x = (f, ec, es) = y + eps w1(y, phi),        dy/dphi = eps G1(y) + eps^2 G2(y)
    t = T + v0(y, phi) + eps v1(y, phi),         dT/dphi = H0(y) + eps H1(y)
    y0: two fixed-point iterations y <- x0 - eps w1(y, 0) (the residual, O(eps^3), is carried as a
        constant offset of x so that the arc starts exactly at x0);   T(0) = -v0(y0, 0) - eps v1(y0, 0)

with ec = e cos w, es = e sin w (the names main uses; the notes call them he, ge; not the thesis k = 1/H^2). The slow system
Z = (f, ec, es, T), dZ/dtau = (G1 + eps G2, H0/eps + H1), tau = eps phi, is integrated with a
FIXED number of DOP853 steps (8th order, scipy's tableau) from 0 to eps*phi for every output
point: the cost per endpoint is independent of the number of revolutions and the result is a
smooth function of phi (no dense-output seams). r is O(eps^2) and the absolute time O(eps) over
tau = O(1) for every e <= E_TABLE (measured in tests/test_semi.py).

order=3 adds the next order of the same transformation (w2, G3, H2, v2; semi_tables.spectral_terms,
docs/errata.md): r O(eps^3), absolute t O(eps^2), at about 2x the cost and 2.5x the CasADi graph.

The rates, w1 and v1 come from per-alpha tables (semi_tables.tables: notes §6, written in
z = rho exp(i theta), smooth at e = 0); v0 is Kepler's periodic time term in closed form
(elements.kepler_periodic; it is A[G] exactly). The same code runs on numpy arrays (cases x
points, in cache-sized chunks) and on CasADi SX/MX 1x1 symbols (only the matrix product of
the table lookup branches on the backend); alpha is a Python float.

Cost (numpy, 1e5 vectorized endpoints, OMP_NUM_THREADS=1): 8.4-10 us per endpoint, flat in
revolutions (scripts/semi_measure.py cost). The table lookup is a small matrix product (BLAS):
on an oversubscribed machine multithreaded OpenBLAS makes it ~5x slower (measured 180 vs 35 us
per endpoint at load 9 on 2 cores). The numpy path therefore runs its large blocks with the
BLAS pool limited to one thread (threadpoolctl; the matrices are 16-192 x 15-21 times a block:
measured on this machine at load 4, one thread 0.6 / 4.5 ms per 8192-column product against
0.8-19 / 26-48 ms multithreaded, and the grid of a radius batch 80 -> 25 ms per case). One
thread also gives the same bits whatever the block size (checked in tests/test_semi.py).
"""
from contextlib import nullcontext

import functools

import numpy as np
from scipy.integrate._ivp import dop853_coefficients as _dop

from ..blas import one_thread
from ..core.kepler import kepler_periodic
from . import averages as av
from .common import ArcSolution
from .semi_tables import E_TABLE, W_MAX, rho_of_e2, tables

H_TAU = 0.1          # DOP853 step in tau = eps phi (numpy default: ceil(max|tau|/H_TAU) steps, >= 2).
                     # Measured at tau = 0.3 (3 steps) against 16 steps: the change is <= 2e-6 of the
                     # method error in r and <= 4.4e-5 in t (alpha 0.7-2.6, e0 0-0.5, eps 1.25e-3..1e-2;
                     # the step error goes like (tau/n)^8/eps); tests/test_semi.py::test_slow_steps_converged
N_MIN = 2
N_STEPS_SYM = 4      # CasADi default (tau is symbolic): enough for tau <= 0.4; pass n_steps for longer arcs
F_STOP = 1e-2        # escape flag once f < F_STOP f0 (the averaged f reaches 0 at finite tau)
CHUNK = 8192         # cases x points per block on the numpy path
BLAS_ONE_MIN = 2048  # blocks of at least this many cases x points run with one BLAS thread (module doc)
_NS = _dop.N_STAGES
_A = tuple(tuple(float(a) for a in _dop.A[i, :i]) for i in range(_NS))
_B = tuple(float(b) for b in _dop.B)


def one_blas_thread(size):
    """Context: the BLAS pool limited to one thread for a numpy block of `size` elements
    (nothing for small blocks, where the limit's ~0.1 ms would cost more than it saves; a
    scan's rows are computed under astral.blas.one_thread() whatever the size)."""
    return one_thread() if size >= BLAS_ONE_MIN else nullcontext()


def _is_sym(*xs):
    return any(av._is_symbolic(x) for x in xs)


# ----------------------------------------------------------------------------- table lookup
def _cheb(W, degree):
    """Chebyshev basis T_0..T_degree at x = 2 W/W_MAX - 1 (list; numpy or SX)."""
    x = W * (2.0 / W_MAX) - 1.0
    T = [1.0 + 0.0 * x, x]
    x2 = 2.0 * x
    for _ in range(degree - 1):
        T.append(x2 * T[-1] - T[-2])
    return T[:degree + 1]


def _combine(mat, basis):
    """Rows of mat (constant) times the first mat.shape[1] basis functions: the one
    backend-dependent primitive."""
    basis = basis[:mat.shape[1]]
    if _is_sym(*basis):
        import casadi as ca
        v = ca.mtimes(ca.DM(mat), ca.vertcat(*[av.unwrap(b) for b in basis]))
        return [v[i] for i in range(mat.shape[0])]
    shapes = {np.shape(b) for b in basis}
    B = np.stack(basis) if len(shapes) == 1 and all(isinstance(b, np.ndarray) for b in basis) else \
        np.stack(np.broadcast_arrays(*[np.asarray(b, float) for b in basis]))
    B2 = B.reshape(B.shape[0], -1)
    # one point: numpy's product would be a matrix-vector product, whose sums round differently
    # from the matrix product of two or more points (measured: 3 of 3 values of a one-case batch
    # differed in the last bit) -- computed as two equal points, so that a case's bits do not
    # depend on how many cases share the call
    out = np.dot(mat, np.repeat(B2, 2, axis=1))[:, :1] if B2.shape[1] == 1 else np.dot(mat, B2)
    return list(out.reshape((mat.shape[0],) + B.shape[1:]))


def _mono(eta, zeta, order=2):
    m = {"e": eta, "z": zeta, "ee": eta * eta, "zz": zeta * zeta, "ez": eta * zeta}
    if order >= 3:
        m.update(eee=m["ee"] * eta, eez=m["ee"] * zeta, ezz=m["zz"] * eta, zzz=m["zz"] * zeta)
    return m


class _Elements:
    """Powers of f and the e-functions shared by the rates and the periodic parts."""

    def __init__(self, alpha, f, ec, es, degree, clip):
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
        self.T = _cheb(self.W, degree)


def rates(tab, eps, eta, zeta, el):
    """dZ/dtau = (G1 + eps G2, H0/eps + H1) from the tables (notes §6):
    G1_f = f^(a-1) eta a1, G1_E = f^(a-2) E (eta b1 + i zeta c1),
    G2_f = f^(2a-3) eta zeta a2, G2_E = f^(2a-4) E (eta zeta b2 + i (eta^2 c2 + zeta^2 d2)),
    H0 = f^(-3/2) (1-e^2)^(-3/2), H1 = f^(a-7/2) zeta h1 (a = alpha, E = ec + i es)."""
    vals = _combine(tab.rates, el.T)
    mono = _mono(eta, zeta, tab.order)
    acc = {}
    for (name, mon), v in zip(tab.rate_rows, vals):
        term = mono[mon] * v
        acc[name] = term if name not in acc else acc[name] + term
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


def _zpowers(z, M):
    """[(Re z^m, Im z^m)] for m = 0..M."""
    zr, zi = z
    P = [(1.0 + 0.0 * zr, 0.0 * zr), (zr, zi)]
    for _ in range(M - 1):
        a, c = P[-1]
        P.append((a * zr - c * zi, a * zi + c * zr))
    return P


def _series(tab, name, mono, el, Z):
    """sum over the rows of one periodic table: (Re, Im) of sum D_m z^m (+ conj(z)^|m|, m < 0)."""
    mat, rows = tab.periodic_table(name)
    re = im = 0.0
    if not rows:                        # vanishes identically (w1_f at alpha = 3: F_f = -2 eta f^2)
        return re, im
    vals = _combine(mat, el.T)
    for (mon, m, part), v in zip(rows, vals):
        c = mono[mon] * v
        zr, zi = Z[abs(m)]
        if m < 0:
            zi = -zi
        if part == 0:                   # real coefficient c: c z^m
            re, im = re + c * zr, im + c * zi
        else:                           # imaginary coefficient i c: i c z^m
            re, im = re - c * zi, im + c * zr
    return re, im


def periodic(tab, eps, eta, zeta, el, phi, time=True):
    """w1 (and v0, v1 when time) at the mean elements el and phi (notes §6):
    w1_f = f^(a-1) Re P_f, w1_E = f^(a-2) exp(i phi) P_E, v1 = f^(a-7/2) Re P_1, each P a series
    in z = rho exp(i theta) = b (C + i S); v0 = kepler_periodic (closed form of A[G])."""
    c, s = np.cos(phi), np.sin(phi)
    C = el.ec * c + el.es * s                  # e cos(theta)
    S = el.ec * s - el.es * c                  # e sin(theta)
    Z = _zpowers((el.b * C, el.b * S), max(abs(m) for _, _, rows in tab.periodic for _, m, _ in rows))
    mono = _mono(eta, zeta, tab.order)
    fa2 = el.fa2
    wf = (el.f * fa2) * _series(tab, "w1f", mono, el, Z)[0]
    Pr, Pi = _series(tab, "w1E", mono, el, Z)
    if tab.order >= 3:                  # w1 + eps w2: w2_f ~ f^(2a-3), w2_E ~ f^(2a-4) exp(i phi) P2
        p = eps * fa2
        wf = wf + (p * el.f * fa2) * _series(tab, "w2f", mono, el, Z)[0]
        P2r, P2i = _series(tab, "w2E", mono, el, Z)
        Pr, Pi = Pr + p * P2r, Pi + p * P2i
    wh, wg = fa2 * (c * Pr - s * Pi), fa2 * (s * Pr + c * Pi)
    if not time:
        return (wf, wh, wg), None, None
    v0 = kepler_periodic(el.f, C, S)
    v1 = _series(tab, "v1", mono, el, Z)[0]
    if tab.order >= 3:                  # v1 + eps v2, v2 ~ f^(2a-11/2)
        v1 = v1 + (eps * fa2) * _series(tab, "v2", mono, el, Z)[0]
    return (wf, wh, wg), v0, (fa2 * el.f15) * v1


class TableProvider:
    """The shipped provider: tables(alpha) and the lookups above (numpy and CasADi). On CasADi
    symbols (clip=False) the rates and periodic parts are small SX Functions (_symbolic), built
    once per (alpha, harmonics, order) and called on the arc's symbols: the expression graph is
    that of tracing the lookups there (the semi3 endpoint: 141465 instructions against 141461,
    values and Hessian within 3.3e-16 relative; the Mars window's rows unchanged to every digit),
    but each use costs one C++ call instead of ~300 (rates) to ~3000 (periodic) CasADi
    operations from Python at ~60 us each: the semi3 Mars flyby's Optimizer (its SX model and
    functions, not the nlpsol) builds in 0.19 s instead of 2.1 s, 0.70 s instead of 2.3 s with
    the tables built first (measured in one process)."""

    def __init__(self, alpha, harmonics=None, clip=True, order=2):
        from .semi_tables import HARMONICS
        self.alpha = float(alpha)
        self.harmonics = HARMONICS if harmonics is None else int(harmonics)
        self.order = int(order)
        self.tab = tables(self.alpha, self.harmonics, order=self.order)
        self.degree = self.tab.rates.shape[1] - 1
        self.clip = clip

    def _el(self, f, ec, es):
        return _Elements(self.alpha, f, ec, es, self.degree, self.clip)

    def rates(self, eps, eta, zeta, f, ec, es):
        if not self.clip and _is_sym(eps, eta, zeta, f, ec, es):
            return tuple(_symbolic(self.alpha, self.harmonics, self.order, "rates")(eps, eta, zeta, f, ec, es))
        return rates(self.tab, eps, eta, zeta, self._el(f, ec, es))

    def periodic(self, eps, eta, zeta, f, ec, es, phi, time=True):
        if not self.clip and _is_sym(eps, eta, zeta, f, ec, es, phi):
            out = _symbolic(self.alpha, self.harmonics, self.order, "periodic" if time else "w")(
                eps, eta, zeta, f, ec, es, phi)
            return (tuple(out[:3]), out[3], out[4]) if time else (tuple(out), None, None)
        return periodic(self.tab, eps, eta, zeta, self._el(f, ec, es), phi, time)

    @functools.cached_property
    def psi_tab(self):
        from .semi_psi import psi_tables
        return psi_tables(self.alpha, self.harmonics)

    def rates_psi(self, eps, eta, zeta, xi, f, ec, es, Br, Bi):
        """rates() and psi_rates() at one point, the elements computed once (numpy)."""
        if not self.clip and _is_sym(eps, eta, zeta, xi, f, ec, es, Br, Bi):
            return self.rates(eps, eta, zeta, f, ec, es) + self.psi_rates(eps, eta, zeta, xi, f, ec, es, Br, Bi)
        from .semi_psi import psi_rates
        el = self._el(f, ec, es)
        return rates(self.tab, eps, eta, zeta, el) + psi_rates(self.psi_tab, _combine, _mono(eta, zeta), eps, xi, el,
                                                             Br, Bi)

    def periodic_psi(self, eps, eta, zeta, xi, f, ec, es, phi, Br, Bi):
        """periodic() and psi_periodic() at one point, the elements computed once (numpy)."""
        if not self.clip and _is_sym(eps, eta, zeta, xi, f, ec, es, phi, Br, Bi):
            return self.periodic(eps, eta, zeta, f, ec, es, phi), self.psi_periodic(eta, xi, f, ec, es, phi, Br, Bi)
        from .semi_psi import psi_periodic
        el = self._el(f, ec, es)
        return (periodic(self.tab, eps, eta, zeta, el, phi),
                psi_periodic(self.psi_tab, _combine, _zpowers, eta, xi, el, phi, Br, Bi))

    def psi_rates(self, eps, eta, zeta, xi, f, ec, es, Br, Bi):
        """dBm/dtau of the mean out-of-plane amplitude (semi_psi.psi_rates)."""
        if not self.clip and _is_sym(eps, eta, zeta, xi, f, ec, es, Br, Bi):
            return tuple(_symbolic(self.alpha, self.harmonics, self.order, "psi_rates")(
                eps, eta, zeta, xi, f, ec, es, Br, Bi))
        from .semi_psi import psi_rates
        return psi_rates(self.psi_tab, _combine, _mono(eta, zeta), eps, xi, self._el(f, ec, es), Br, Bi)

    def psi_periodic(self, eta, xi, f, ec, es, phi, Br, Bi):
        """Q = w1_B e^(i phi) (semi_psi.psi_periodic)."""
        if not self.clip and _is_sym(eta, xi, f, ec, es, phi, Br, Bi):
            return tuple(_symbolic(self.alpha, self.harmonics, self.order, "psi_periodic")(
                eta, xi, f, ec, es, phi, Br, Bi))
        from .semi_psi import psi_periodic
        return psi_periodic(self.psi_tab, _combine, _zpowers, eta, xi, self._el(f, ec, es), phi, Br, Bi)


@functools.lru_cache(maxsize=32)
def _symbolic(alpha, harmonics, order, what):
    """casadi.Function of the rates (eps, eta, zeta, f, ec, es) -> (df, dec, des, dT), or of the
    periodic parts (..., phi) -> (w_f, w_h, w_g, v0, v1) ("periodic") or (w_f, w_h, w_g) ("w"),
    traced once from SX symbols (TableProvider)."""
    import casadi as ca
    prov = TableProvider(alpha, harmonics, clip=False, order=order)
    if what.startswith("psi"):
        from . import semi_psi as SP
        names = (["eps", "eta", "zeta", "xi", "f", "ec", "es"] if what == "psi_rates" else
                 ["eta", "xi", "f", "ec", "es", "phi"]) + ["Br", "Bi"]
        x = {n: ca.SX.sym(n) for n in names}
        el = prov._el(x["f"], x["ec"], x["es"])
        if what == "psi_rates":
            out = SP.psi_rates(prov.psi_tab, _combine, _mono(x["eta"], x["zeta"]), x["eps"], x["xi"], el,
                               x["Br"], x["Bi"])
        else:
            out = SP.psi_periodic(prov.psi_tab, _combine, _zpowers, x["eta"], x["xi"], el, x["phi"],
                                  x["Br"], x["Bi"])
        return ca.Function(f"semi_{what}", list(x.values()), [ca.SX(av.unwrap(o)) for o in out])
    names = ["eps", "eta", "zeta", "f", "ec", "es"] + ([] if what == "rates" else ["phi"])
    x = [ca.SX.sym(n) for n in names]
    el = prov._el(*x[3:6])
    if what == "rates":
        out = rates(prov.tab, *x[:3], el)
    else:
        w, v0, v1 = periodic(prov.tab, *x[:3], el, x[6], time=what == "periodic")
        out = list(w) + ([v0, v1] if what == "periodic" else [])
    return ca.Function(f"semi_{what}", x, [ca.SX(av.unwrap(o)) for o in out])


# ----------------------------------------------------------------------------- the scheme
def _step(rate, Z, H):
    """One DOP853 step (8th order, 12 stages) of dZ/dtau = rate(Z); T (Z[3]) enters no rate."""
    K = []
    n = len(Z)
    for i in range(_NS):
        if i:
            ys = [Z[j] if j == 3 else Z[j] + H * sum(a * k[j] for a, k in zip(_A[i], K) if a != 0.0)
                  for j in range(n)]
        else:
            ys = Z
        K.append(rate(ys))
    return [Z[j] + H * sum(b * k[j] for b, k in zip(_B, K) if b != 0.0) for j in range(n)]


def _escaped(Z, f0):
    f, ec, es, T = Z
    ok = np.isfinite(f + ec + es + T) & (f > F_STOP * f0) & (ec * ec + es * es <= E_TABLE ** 2)
    return ~ok


def mean_initial(prov, eps, eta, zeta, f0, ec0, es0, iterations=2):
    """y0 from x0 = y0 + eps w1(y0, 0) by fixed-point iteration (notes §2: two are converged in
    the error; the residual after n is O(eps^(n+1)): measured at eps = 0.05, e0 <= 0.6,
    |u(0) - u0| = 5e-4..1.3e-3 after 2, 6e-5..6.5e-4 after 3, 3e-6..2.3e-5 after 4)."""
    y = (f0, ec0, es0)
    for _ in range(iterations):
        w, _, _ = prov.periodic(eps, eta, zeta, *y, 0.0, time=False)
        y = (f0 - eps * w[0], ec0 - eps * w[1], es0 - eps * w[2])
    return y


def _solve(prov, eps, eta, zeta, u0, du0, k0, phi, n_steps, iterations, sym, psi=None):
    f0, ec0, es0 = k0, u0 / k0 - 1.0, du0 / k0          # osculating elements at phi = 0
    y0 = mean_initial(prov, eps, eta, zeta, f0, ec0, es0, iterations)
    w00, v00, v10 = prov.periodic(eps, eta, zeta, *y0, 0.0)
    # the fixed point's residual (O(eps^(iterations+1))) is carried as a constant offset of x, so
    # that the arc starts exactly at (u0, du0, k0) (the kernel contract) at no asymptotic cost
    d0 = (f0 - y0[0] - eps * w00[0], ec0 - y0[1] - eps * w00[1], es0 - y0[2] - eps * w00[2])
    Z = [y0[0], y0[1], y0[2], -v00 - eps * v10]          # T(0) = t0 - v0(y0, 0) - eps v1(y0, 0)
    if psi is None:
        rate = lambda ys: prov.rates(eps, eta, zeta, *ys[:3])
    else:                                                # + the mean out-of-plane amplitude (semi_psi)
        xi, psi0, dpsi0 = psi
        B0 = mean_amplitude(prov, eps, eta, zeta, xi, y0, psi0, dpsi0)
        Z += list(B0)
        rate = lambda ys: tuple(prov.rates_psi(eps, eta, zeta, xi, *ys[:3], ys[4], ys[5]))
    H = eps * phi / n_steps
    esc = False
    for _ in range(n_steps):
        Zn = _step(rate, Z, H)
        if sym:
            Z = Zn
        else:
            esc = esc | _escaped(Zn[:4], f0)
            Z = [np.where(esc, zo, zn) for zo, zn in zip(Z, Zn)]
    f, ec, es, T = Z[:4]
    if psi is None:
        w, v0, v1 = prov.periodic(eps, eta, zeta, f, ec, es, phi)
    else:
        (w, v0, v1), (Qr, Qi) = prov.periodic_psi(eps, eta, zeta, xi, f, ec, es, phi, Z[4], Z[5])
    fx, ecx, esx = (y + eps * wi + d for y, wi, d in zip((f, ec, es), w, d0))   # osculating elements at phi
    c, s = np.cos(phi), np.sin(phi)
    u = fx * (1.0 + ecx * c + esx * s)                   # u = f q (notes §1)
    du = fx * (esx * c - ecx * s)                        # u' = f qp
    t = T + v0 + eps * v1
    e = np.sqrt(ec * ec + es * es)
    out = (u, du, fx, t, f, e, np.arctan2(es, ec), esc)
    if psi is None:
        return out
    Br, Bi = Z[4], Z[5]
    Pr, Pi = Br * c - Bi * s + eps * Qr, Br * s + Bi * c + eps * Qi     # B e^(i phi) + eps Q
    return out + (Pr, -Pi)


def mean_amplitude(prov, eps, eta, zeta, xi, y0, psi0, dpsi0):
    """Bm(0) from B(0) = A1 - i A2 = psi0 - i dpsi0 = Bm + eps w1_B(y0, Bm, 0): Q = w1_B at phi = 0
    is affine in Bm (Q(0) + L Bm, L from Q(1) and Q(i)), so the 2 x 2 real system
    (I + eps L) Bm = B(0) - eps Q(0) is solved exactly (no fixed-point residual, so psi and dpsi
    start at psi0, dpsi0 to rounding) -> (Re Bm, Im Bm)."""
    z = 0.0 * y0[0]
    q0 = prov.psi_periodic(eta, xi, *y0, 0.0, z, z)
    q1 = prov.psi_periodic(eta, xi, *y0, 0.0, z + 1.0, z)
    qi = prov.psi_periodic(eta, xi, *y0, 0.0, z, z + 1.0)
    a, c = 1.0 + eps * (q1[0] - q0[0]), eps * (q1[1] - q0[1])        # (I + eps L), columns B = 1, i
    b, d = eps * (qi[0] - q0[0]), 1.0 + eps * (qi[1] - q0[1])
    r1, r2 = psi0 - eps * q0[0], -dpsi0 - eps * q0[1]
    det = a * d - b * c
    return (d * r1 - b * r2) / det, (a * r2 - c * r1) / det


def arc_semi(alpha, eps, eta, zeta, u0, du0, k0, phi, n_steps=None, harmonics=None,
             iterations=None, provider=None, order=2, psi=None):
    """Second-order averaging on one arc (contract of docs/architecture.md) -> ArcSolution.

    u, du, k (= osculating f) and t at phi (from the arc start); f, e, omega are the MEAN
    elements y at phi (omega from the arc-start radius vector); escape: the mean flow reached
    f < F_STOP f0 or e > E_TABLE (0.9, the table domain) before phi (values frozen there).
    n_steps: DOP853 steps over [0, eps phi] (default: ceil(max|eps phi|/H_TAU), at least N_MIN;
    N_STEPS_SYM on symbols -- pass n_steps >= tau_max/H_TAU there); harmonics: table harmonics
    (default semi_tables.HARMONICS); provider: semi_tables.Spectral(alpha, N, order) for the slow
    spectral reference. order 3: third-order averaging (x = y + eps w1 + eps^2 w2, rates to
    eps^3 G3, time to eps^2 v2, H2; r O(eps^3), absolute t O(eps^2)); iterations of the initial
    fixed point default to the order (its residual is carried as a constant offset of x, so
    u, du, k at phi = 0 equal u0, du0, k0 exactly; more iterations change the errors by < 1 %
    at eps <= 0.01, measured). eps, eta, zeta, u0, du0, k0, phi may be CasADi 1x1 symbols.
    psi = (xi, psi0, dpsi0): also the out-of-plane angle and dpsi/dphi (semi_psi: second order
    for all e, the amplitude a slow state of the same steps), returned as .psi, .dpsi."""
    alpha = float(alpha)
    order = int(order)
    if order not in (2, 3):
        raise ValueError(f"semi: order must be 2 or 3, not {order}")
    iterations = order if iterations is None else int(iterations)
    if psi is not None and provider is not None and not hasattr(provider, "rates_psi"):
        raise ValueError(f"semi: psi needs the table provider (TableProvider), not {type(provider).__name__}")
    sym = _is_sym(eps, eta, zeta, u0, du0, k0, phi, *(psi or ()))
    if n_steps is not None:
        n = int(n_steps)
    elif sym:
        n = N_STEPS_SYM
    else:
        tau = np.max(np.abs(np.asarray(eps, float) * np.asarray(phi, float)), initial=0.0)
        n = max(N_MIN, int(np.ceil(tau / H_TAU)))
    if sym:
        prov = provider or TableProvider(alpha, harmonics, clip=False, order=order)
        out = _solve(prov, eps, eta, zeta, u0, du0, k0, phi, n, iterations, True, psi)
        u, du, k, t, f, e, om, _, *ps = (av.unwrap(v) for v in out)
        return ArcSolution(u, du, k, t, f, e, om, False, *ps)
    prov = provider or TableProvider(alpha, harmonics, order=order)
    args = [np.asarray(v, float) for v in (eps, eta, zeta, u0, du0, k0, phi, *(psi or ()))]
    full = np.broadcast_shapes(*[a.shape for a in args])
    flat = [np.broadcast_to(a, full).ravel() for a in args]
    size = int(np.prod(full))
    parts = []
    with np.errstate(all="ignore"), one_blas_thread(size):
        for i in range(0, max(size, 1), CHUNK):
            sl = [a[i:i + CHUNK] for a in flat]
            parts.append([np.broadcast_to(np.asarray(v), sl[0].shape)
                          for v in _solve(prov, *sl[:7], n, iterations, False, sl[7:] or None)])
    cols = [np.concatenate([p[j] for p in parts]).reshape(full) for j in range(len(parts[0]))]
    u, du, k, t, f, e, om, esc, *ps = cols
    return ArcSolution(u, du, k, t, f, e, om, esc.astype(bool), *ps)


def endpoint_function(alpha, n_steps=N_STEPS_SYM, order=2, name="semi_endpoint"):
    """casadi.Function (eps, eta, zeta, u0, du0, k0, phi) -> (u, du, k, t) at the arc end, built
    once from SX symbols (for the optimizer: map it over arcs, or call it on MX). n_steps must
    cover the longest slow time: n_steps >= max|eps phi|/H_TAU."""
    import casadi as ca
    x = [ca.SX.sym(n) for n in ("eps", "eta", "zeta", "u0", "du0", "k0", "phi")]
    s = arc_semi(alpha, *x, n_steps=n_steps, order=order)
    return ca.Function(name, x, [s.u, s.du, s.k, s.t], ["eps", "eta", "zeta", "u0", "du0", "k0", "phi"],
                       ["u", "du", "k", "t"])
