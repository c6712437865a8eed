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
points, in cache-sized chunks) and on CasADi SX/MX 1x1 symbols (the table lookups, in
semi_lookup, branch on the backend in four small primitives); alpha is a Python float.

Cost (numpy, 1e5 vectorized endpoints, OMP_NUM_THREADS=1): 8.4-10 us per endpoint, flat in
revolutions (scripts/semi_measure.py cost); a small batch's fixed cost: semi_lookup's doc. The table lookup is a small matrix product (BLAS):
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
from ..heap import keep_large_blocks
from . import averages as av
from .common import ArcSolution
from .semi_lookup import Elements, is_sym, monomials, periodic, rate_monomials, rates, stack, table_plans
from .semi_tables import E_TABLE, tier_tables

H_TAU = 0.1          # DOP853 step in tau = eps phi (numpy default: ceil(max|tau|/H_TAU) steps, >= 2).
                     # Measured at tau = 0.3 (3 steps) against 16 steps: the change is <= 2e-6 of the
                     # method error in r and <= 4.4e-5 in t (alpha 0.7-2.6, e0 0-0.5, eps 1.25e-3..1e-2;
                     # the step error goes like (tau/n)^8/eps); tests/test_semi.py::test_slow_steps_converged
N_MIN = 2
S_FREE = 3.0         # the step rule follows the arc: the slow flow's rate scales like the local thrust/gravity
                     # ratio, (f/f0)^(alpha-2) of its start, and the step error like (rate h)^8, so where the
                     # ratio grows by s > S_FREE along the arc (toward the escape at alpha < 2, inward at
                     # alpha > 2) the steps shrink by s/S_FREE. Measured (order 3, against 128 steps): the tau
                     # rule alone is off by 0.1-1.1x the method error 120 eps^3 at s = 4-8.5 (alpha 0, 0.7,
                     # 1.0 toward the escape), the rule with S_FREE = 3 by 0.02-0.9 % of it (S_FREE^8 = 6561
                     # times the tau rule's measured step error, 2e-6 of the method's (H_TAU), is 1.3 %).
                     # tests/test_semi.py::test_slow_steps_follow_the_arc
N_MAX = 400          # most default steps (an arc past the escape is flagged, not resolved)
N_STEPS_SYM = 4      # CasADi default (tau is symbolic): enough for tau <= 0.4; pass n_steps for longer arcs
F_STOP = 1e-2        # escape flag once f < F_STOP f0 (the averaged f reaches 0 at finite tau)
CHUNK = 4096         # cases x points per block on the numpy path (measured: 4096 is 10-20 % faster than 8192 or 2048)
BLAS_ONE_MIN = 2048  # blocks of at least this many cases x points run with one BLAS thread (module doc)
_NS = _dop.N_STAGES
_A = tuple(tuple(float(a) for a in _dop.A[i, :i]) for i in range(_NS))
_B = tuple(float(b) for b in _dop.B)


def one_blas_thread(size):
    """Context: the BLAS pool limited to one thread for a numpy block of `size` elements
    (nothing for small blocks, where the limit's ~0.1 ms would cost more than it saves; a
    scan's rows are computed under astral.blas.one_thread() whatever the size)."""
    return one_thread() if size >= BLAS_ONE_MIN else nullcontext()


class TableProvider:
    """The shipped provider: tables(alpha) and the lookups of semi_lookup (numpy and CasADi). On CasADi
    symbols (clip=False) the rates and periodic parts are small SX Functions (_symbolic), built
    once per (alpha, harmonics, order) and called on the arc's symbols: the expression graph is
    that of tracing the lookups there (the semi3 endpoint: 141465 instructions against 141461,
    values and Hessian within 3.3e-16 relative; the Mars window's rows unchanged to every digit),
    but each use costs one C++ call instead of ~300 (rates) to ~3000 (periodic) CasADi
    operations from Python at ~60 us each: the semi3 Mars flyby's Optimizer (its SX model and
    functions, not the nlpsol) builds in 0.19 s instead of 2.1 s, 0.70 s instead of 2.3 s with
    the tables built first (measured in one process)."""

    def __init__(self, alpha, harmonics=None, clip=True, order=2, frame="ecliptic", tier=None):
        """harmonics: of the full tables (semi_tables.FULL's domain and degrees); tier: a
        semi_tables.Tier instead (its harmonics, domain e <= e_max and degrees: optimize.tiers)."""
        from .semi_tables import FULL, HARMONICS
        self.alpha = float(alpha)
        self.frame = frame              # the thrust frame of psi (semi_psi: the eta psi' coupling or not)
        self.tier = tier if tier is not None else FULL._replace(
            harmonics=HARMONICS if harmonics is None else int(harmonics))
        self.order = int(order)
        self.tab = tier_tables(self.alpha, self.tier, self.order)
        self.plans = table_plans(self.alpha, self.tier, self.order)
        self.degree = self.tab.rates.shape[1] - 1
        self.clip = clip

    def _el(self, f, ec, es):
        return Elements(self.alpha, f, ec, es, self.degree, self.clip, self.tab.w_max)

    def rates(self, eps, eta, zeta, f, ec, es):
        if not self.clip and is_sym(eps, eta, zeta, f, ec, es):
            return tuple(_symbolic(self.alpha, self.tier, self.order, "rates")(eps, eta, zeta, f, ec, es))
        return rates(self.tab, eps, eta, zeta, self._el(f, ec, es), self.plans[0])

    def rate_function(self, eps, eta, zeta, like):
        """rates(eps, eta, zeta, .) as a function of the stack (f, ec, es, ...) for one arc (numpy:
        the rows' monomials computed once; like: a value with the arc's points)."""
        if not self.clip and is_sym(eps, eta, zeta, like):
            return lambda ys: self.rates(eps, eta, zeta, ys[0], ys[1], ys[2])
        mono = rate_monomials(self.tab, self.plans[0], eta, zeta, like)
        return lambda ys: rates(self.tab, eps, eta, zeta, self._el(ys[0], ys[1], ys[2]), self.plans[0], mono)

    def periodic(self, eps, eta, zeta, f, ec, es, phi, time=True):
        if not self.clip and is_sym(eps, eta, zeta, f, ec, es, phi):
            out = _symbolic(self.alpha, self.tier, self.order, "periodic" if time else "w")(
                eps, eta, zeta, f, ec, es, phi)
            return (tuple(out[:3]), out[3], out[4]) if time else (tuple(out), None, None)
        return periodic(self.tab, eps, eta, zeta, self._el(f, ec, es), phi, self.plans, time)

    @functools.cached_property
    def psi_tab(self):
        from .semi_psi import psi_tables
        t = self.tier
        return psi_tables(self.alpha, t.harmonics, t.degree, coupling=1.0 if self.frame == "ecliptic" else 0.0,
                          e_max=t.e_max)

    def rates_psi(self, eps, eta, zeta, xi, f, ec, es, Br, Bi):
        """rates() and psi_rates() at one point, the elements computed once (numpy)."""
        if not self.clip and is_sym(eps, eta, zeta, xi, f, ec, es, Br, Bi):
            return self.rates(eps, eta, zeta, f, ec, es) + self.psi_rates(eps, eta, zeta, xi, f, ec, es, Br, Bi)
        from .semi_psi import psi_rates
        el = self._el(f, ec, es)
        return rates(self.tab, eps, eta, zeta, el, self.plans[0]) + psi_rates(self.psi_tab, monomials(eta, zeta), eps, xi, el,
                                                             Br, Bi)

    def periodic_psi(self, eps, eta, zeta, xi, f, ec, es, phi, Br, Bi):
        """periodic() and psi_periodic() at one point, the elements computed once (numpy)."""
        if not self.clip and is_sym(eps, eta, zeta, xi, f, ec, es, phi, Br, Bi):
            return self.periodic(eps, eta, zeta, f, ec, es, phi), self.psi_periodic(eta, xi, f, ec, es, phi, Br, Bi)
        from .semi_psi import psi_periodic
        el = self._el(f, ec, es)
        return (periodic(self.tab, eps, eta, zeta, el, phi, self.plans),
                psi_periodic(self.psi_tab, eta, xi, el, phi, Br, Bi))

    def psi_rates(self, eps, eta, zeta, xi, f, ec, es, Br, Bi):
        """dBm/dtau of the mean out-of-plane amplitude (semi_psi.psi_rates)."""
        if not self.clip and is_sym(eps, eta, zeta, xi, f, ec, es, Br, Bi):
            return tuple(_symbolic(self.alpha, self.tier, self.order, "psi_rates", self.frame)(
                eps, eta, zeta, xi, f, ec, es, Br, Bi))
        from .semi_psi import psi_rates
        return psi_rates(self.psi_tab, monomials(eta, zeta), eps, xi, self._el(f, ec, es), Br, Bi)

    def psi_periodic(self, eta, xi, f, ec, es, phi, Br, Bi):
        """Q = w1_B e^(i phi) (semi_psi.psi_periodic)."""
        if not self.clip and is_sym(eta, xi, f, ec, es, phi, Br, Bi):
            return tuple(_symbolic(self.alpha, self.tier, self.order, "psi_periodic", self.frame)(
                eta, xi, f, ec, es, phi, Br, Bi))
        from .semi_psi import psi_periodic
        return psi_periodic(self.psi_tab, eta, xi, self._el(f, ec, es), phi, Br, Bi)


@functools.lru_cache(maxsize=32)
def _symbolic(alpha, tier, order, what, frame="ecliptic"):
    """casadi.Function of the rates (eps, eta, zeta, f, ec, es) -> (df, dec, des, dT), or of the
    periodic parts (..., phi) -> (w_f, w_h, w_g, v0, v1) ("periodic") or (w_f, w_h, w_g) ("w"),
    traced once from SX symbols (TableProvider; frame: the thrust frame of the psi parts)."""
    import casadi as ca
    prov = TableProvider(alpha, clip=False, order=order, frame=frame, tier=tier)
    if what.startswith("psi"):
        from . import semi_psi as SP
        names = (["eps", "eta", "zeta", "xi", "f", "ec", "es"] if what == "psi_rates" else
                 ["eta", "xi", "f", "ec", "es", "phi"]) + ["Br", "Bi"]
        x = {n: ca.SX.sym(n) for n in names}
        el = prov._el(x["f"], x["ec"], x["es"])
        if what == "psi_rates":
            out = SP.psi_rates(prov.psi_tab, monomials(x["eta"], x["zeta"]), x["eps"], x["xi"], el,
                               x["Br"], x["Bi"])
        else:
            out = SP.psi_periodic(prov.psi_tab, x["eta"], x["xi"], el, x["phi"],
                                  x["Br"], x["Bi"])
        return ca.Function(f"semi_{what}", list(x.values()), [ca.SX(av.unwrap(o)) for o in out])
    names = ["eps", "eta", "zeta", "f", "ec", "es"] + ([] if what == "rates" else ["phi"])
    x = [ca.SX.sym(n) for n in names]
    el = prov._el(*x[3:6])
    if what == "rates":
        out = rates(prov.tab, *x[:3], el, prov.plans[0])
    else:
        w, v0, v1 = periodic(prov.tab, *x[:3], el, x[6], prov.plans, time=what == "periodic")
        out = list(w) + ([v0, v1] if what == "periodic" else [])
    return ca.Function(f"semi_{what}", x, [ca.SX(av.unwrap(o)) for o in out])


# ----------------------------------------------------------------------------- the scheme
def _step(rate, Z, H):
    """One DOP853 step (8th order, 12 stages) of dZ/dtau = rate(Z) on the stack Z (T, row 3,
    enters no rate)."""
    K = []
    for i in range(_NS):
        ys = Z + H * sum(a * k for a, k in zip(_A[i], K) if a != 0.0) if i else Z
        K.append(stack(rate(ys)))
    return Z + H * sum(b * k for b, k in zip(_B, K) if b != 0.0)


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


def _start(prov, eps, eta, zeta, u0, du0, k0, iterations):
    """The arc start: (f0, the mean elements y0, the offset d0, the slow state [y0, T(0)])."""
    f0, ec0, es0 = k0, u0 / k0 - 1.0, du0 / k0          # osculating elements at phi = 0
    y0 = mean_initial(prov, eps, eta, zeta, f0, ec0, es0, iterations)
    w00, v00, v10 = prov.periodic(eps, eta, zeta, *y0, 0.0)
    # the fixed point's residual (O(eps^(iterations+1))) is carried as a constant offset of x, so
    # that the arc starts exactly at (u0, du0, k0) (the kernel contract) at no asymptotic cost
    d0 = (f0 - y0[0] - eps * w00[0], ec0 - y0[1] - eps * w00[1], es0 - y0[2] - eps * w00[2])
    return f0, y0, d0, [y0[0], y0[1], y0[2], -v00 - eps * v10]   # T(0) = t0 - v0(y0, 0) - eps v1(y0, 0)


def _plane_rate(prov, eps, eta, zeta, f0):
    """dZ/dtau of the in-plane slow state as a function of the stack (rates)."""
    bind = getattr(prov, "rate_function", None)         # Spectral has none
    return bind(eps, eta, zeta, f0 + 0.0 * (eps + eta)) if bind else \
        (lambda ys: prov.rates(eps, eta, zeta, ys[0], ys[1], ys[2]))


def _solve(prov, eps, eta, zeta, u0, du0, k0, phi, n_steps, iterations, sym, psi=None):
    f0, y0, d0, Z = _start(prov, eps, eta, zeta, u0, du0, k0, iterations)
    if psi is None:
        rate = _plane_rate(prov, eps, eta, zeta, f0)
    else:                                                # + the mean out-of-plane amplitude (semi_psi)
        xi, psi0, dpsi0 = psi
        B0 = mean_amplitude(prov, eps, eta, zeta, xi, y0, psi0, dpsi0)
        Z += list(B0)
        if prov.frame == "orbit":                        # the longitude drift, 0 at the arc start
            Z.append(-eps * prov.psi_periodic(eta, xi, *y0, 0.0, B0[0], B0[1])[2])
        rate = lambda ys: tuple(prov.rates_psi(eps, eta, zeta, xi, ys[0], ys[1], ys[2], ys[4], ys[5]))
    Z = stack(Z)
    H = eps * phi / n_steps
    esc = False
    for _ in range(n_steps):
        Zn = _step(rate, Z, H)
        if sym:
            Z = Zn
        else:
            esc = esc | _escaped(Zn[:4], f0)
            Z = np.where(esc, Z, Zn)
    Z = [Z[j] for j in range(Z.shape[0])]
    f, ec, es, T = Z[:4]
    if psi is None:
        return _osculating(prov, eps, eta, zeta, f, ec, es, T, phi, d0, esc)
    else:
        (w, v0, v1), (Qr, Qi, *Lp) = prov.periodic_psi(eps, eta, zeta, xi, f, ec, es, phi, Z[4], Z[5])
    out = _osculating(prov, eps, eta, zeta, f, ec, es, T, phi, d0, esc, (w, v0, v1))
    c, s = np.cos(phi), np.sin(phi)
    Br, Bi = Z[4], Z[5]
    Pr, Pi = Br * c - Bi * s + eps * Qr, Br * s + Bi * c + eps * Qi     # B e^(i phi) + eps Q
    out = out + (Pr, -Pi)
    return out + (Z[6] + eps * Lp[0],) if Lp else out


def _osculating(prov, eps, eta, zeta, f, ec, es, T, phi, d0, esc, parts=None):
    """The arc's output at phi from the mean elements (f, ec, es) and T there: x = y + eps w1 + d0,
    u, du, k = f x, t = T + v0 + eps v1 (parts: the periodic parts when already computed)."""
    w, v0, v1 = prov.periodic(eps, eta, zeta, f, ec, es, phi) if parts is None else parts
    fx, ecx, esx = (y + eps * wi + d for y, wi, d in zip((f, ec, es), w, d0))   # osculating elements at phi
    c, s = np.cos(phi), np.sin(phi)
    u = fx * (1.0 + ecx * c + esx * s)                   # u = f q (notes §1)
    du = fx * (esx * c - ecx * s)                        # u' = f qp
    t = T + v0 + eps * v1
    e = np.sqrt(ec * ec + es * es)
    return (u, du, fx, t, f, e, np.arctan2(es, ec), esc)


def _solve_along(prov, eps, eta, zeta, u0, du0, k0, phi, iterations):
    """_solve for rows of points along ONE trajectory each: eps .. k0 (B,), phi (B, m) ascending
    along each row. The slow flow is integrated once per row, one DOP853 step from each point to
    the next (from 0 to the first) instead of N steps from 0 for every point, and the fixed
    point, T(0) and d0 are computed once per row; the periodic parts at the points go in CHUNK
    blocks. -> the output columns, (B, m) each."""
    f0, _y0, d0, Z = _start(prov, eps, eta, zeta, u0, du0, k0, iterations)
    rate = _plane_rate(prov, eps, eta, zeta, f0)
    Z = stack(Z)
    B, m = phi.shape
    slow = np.empty((4, B, m))
    escm = np.zeros((B, m), bool)
    esc = np.zeros(B, bool)
    tau_prev = np.zeros(B)
    for j in range(m):
        tau = eps * phi[:, j]
        Zn = _step(rate, Z, tau - tau_prev)
        esc = esc | _escaped(Zn, f0)
        Z = np.where(esc, Z, Zn)
        slow[:, :, j] = Z
        escm[:, j] = esc
        tau_prev = np.where(esc, tau_prev, tau)
    flat = lambda a: np.repeat(a, m) if a.ndim == 1 else a.ravel()
    cols = [flat(a) for a in (eps, eta, zeta, slow[0], slow[1], slow[2], slow[3], phi, *d0)]
    parts = []
    for i in range(0, B * m, CHUNK):
        c = [a[i:i + CHUNK] for a in cols]
        parts.append(_osculating(prov, *c[:8], tuple(c[8:]), escm.ravel()[i:i + CHUNK]))
    return [np.concatenate([p[j] for p in parts]).reshape(B, m) for j in range(len(parts[0]))]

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
             iterations=None, provider=None, order=2, psi=None, frame="ecliptic", along=False, tier=None):
    """Second-order averaging on one arc (contract of docs/architecture.md) -> ArcSolution.

    u, du, k (= osculating f) and t at phi (from the arc start); f, e, omega are the MEAN
    elements y at phi (omega from the arc-start radius vector); escape: the mean flow reached
    f < F_STOP f0 or e > E_TABLE (0.9, the table domain) before phi (values frozen there).
    n_steps: DOP853 steps over [0, eps phi] (default: slow_steps -- ceil(max|eps phi|/H_TAU), at
    least N_MIN, more where the local thrust/gravity ratio grows along the arc (S_FREE);
    N_STEPS_SYM on symbols -- pass n_steps >= tau_max/H_TAU there); harmonics: table harmonics
    (default semi_tables.HARMONICS); provider: semi_tables.Spectral(alpha, N, order) for the slow
    spectral reference. order 3: third-order averaging (x = y + eps w1 + eps^2 w2, rates to
    eps^3 G3, time to eps^2 v2, H2; r O(eps^3), absolute t O(eps^2)); iterations of the initial
    fixed point default to the order (its residual is carried as a constant offset of x, so
    u, du, k at phi = 0 equal u0, du0, k0 exactly; more iterations change the errors by < 1 %
    at eps <= 0.01, measured). eps, eta, zeta, u0, du0, k0, phi may be CasADi 1x1 symbols.
    psi = (xi, psi0, dpsi0): also the out-of-plane angle and dpsi/dphi (semi_psi: second order
    for all e, the amplitude a slow state of the same steps), returned as .psi, .dpsi; frame: the
    thrust frame (Direction.frame) of xi, eta there (the default provider's; semi_psi module doc);
    the orbit frame also returns .dlon, the arc's longitude drift (semi_psi module doc).
    along (numpy, no psi): the points of the last axis lie on one trajectory each (every other
    argument constant along it, phi ascending): the slow flow is integrated once per trajectory,
    one DOP853 step from point to point (_solve_along: the grid's arc lengths, ~5x cheaper); the
    values then differ from the per-point ones by the step errors of either (otherwise, or when
    the arguments do not qualify, the per-point solve). tier: a semi_tables.Tier for the tables
    instead of the full ones (optimize.tiers: the search's smaller tables on e <= 0.4)."""
    alpha = float(alpha)
    order = int(order)
    if order not in (2, 3):
        raise ValueError(f"semi: order must be 2 or 3, not {order}")
    iterations = order if iterations is None else int(iterations)
    if psi is not None and provider is not None and not hasattr(provider, "rates_psi"):
        raise ValueError(f"semi: psi needs the table provider (TableProvider), not {type(provider).__name__}")
    sym = is_sym(eps, eta, zeta, u0, du0, k0, phi, *(psi or ()))
    if n_steps is not None:
        n = int(n_steps)
    elif sym:
        n = N_STEPS_SYM
    else:
        n = slow_steps(alpha, eps, phi)
    if sym:
        prov = provider or TableProvider(alpha, harmonics, clip=False, order=order, frame=frame, tier=tier)
        out = _solve(prov, eps, eta, zeta, u0, du0, k0, phi, n, iterations, True, psi)
        u, du, k, t, f, e, om, _, *ps = (av.unwrap(v) for v in out)
        return ArcSolution(u, du, k, t, f, e, om, False, *ps)
    keep_large_blocks()
    prov = provider or TableProvider(alpha, harmonics, order=order, frame=frame, tier=tier)
    args = [np.asarray(v, float) for v in (eps, eta, zeta, u0, du0, k0, phi, *(psi or ()))]
    full = np.broadcast_shapes(*[a.shape for a in args])
    if along and psi is None and len(full) >= 1 and full[-1] > 1:
        rows = [np.broadcast_to(a, full).reshape(-1, full[-1]) for a in args]
        if all(np.all(a == a[:, :1]) for a in rows[:6]) and np.all(np.diff(rows[6], axis=1) >= 0.0):
            with np.errstate(all="ignore"), one_blas_thread(rows[6].size):
                cols = _solve_along(prov, *[a[:, 0] for a in rows[:6]], rows[6], iterations)
            u, du, k, t, f, e, om, esc = (c.reshape(full) for c in cols)
            return ArcSolution(u, du, k, t, f, e, om, esc.astype(bool))
    flat = [np.broadcast_to(a, full).ravel() for a in args]
    cols = _solve_numpy(prov, flat, full, n, iterations)
    if n_steps is None:                  # the rule follows the arc (S_FREE): more steps where the ratio grew
        need = slow_steps(alpha, eps, phi, np.where(cols[7], np.nan, cols[4] / np.broadcast_to(args[5], full)))
        if need > n:
            cols = _solve_numpy(prov, flat, full, need, iterations)
    u, du, k, t, f, e, om, esc, *ps = cols
    return ArcSolution(u, du, k, t, f, e, om, esc.astype(bool), *ps)


def slow_steps(alpha, eps, phi, f_ratio=None, axis=None):
    """The default number of slow steps of arc_semi for points phi: ceil(max|eps phi| / H_TAU), at
    least N_MIN, times s/S_FREE where the local thrust/gravity ratio grows along the arc by
    s = max (f/f0)^(alpha-2) > S_FREE (f_ratio: the mean f over the osculating f0 at the points,
    from a first solve; NaN ignored), at most N_MAX. One count for all the points (axis None:
    an int), or one per row of (case, point) arrays (axis -1: an int array)."""
    tau = np.max(np.abs(np.asarray(eps, float) * np.asarray(phi, float)), axis=axis, initial=0.0)
    grow = 1.0
    if f_ratio is not None:
        with np.errstate(all="ignore"):
            s = np.asarray(f_ratio, float) ** (float(alpha) - 2.0)
        s = np.where(np.isfinite(s), s, 0.0)
        grow = np.maximum(1.0, np.max(s, axis=axis, initial=0.0) / S_FREE)
    n = np.minimum(N_MAX, np.maximum(N_MIN, np.ceil(tau / H_TAU * grow))).astype(int)
    return int(n) if axis is None else n


def _solve_numpy(prov, flat, full, n, iterations):
    """_solve on flat numpy arguments in CHUNK blocks -> the output columns, shaped full."""
    size = int(np.prod(full))
    parts = []
    with np.errstate(all="ignore"), one_blas_thread(size):
        for i in range(0, max(size, 1), CHUNK):
            sl = [a[i:i + CHUNK] for a in flat]
            m = sl[0].shape
            if m == (1,):                # as two equal points: the stacks' row sums of one point
                sl = [np.repeat(a, 2) for a in sl]    # would round differently (pairwise)
            parts.append([np.broadcast_to(np.asarray(v), sl[0].shape)[:m[0]]
                          for v in _solve(prov, *sl[:7], n, iterations, False, sl[7:] or None)])
    return [np.concatenate([p[j] for p in parts]).reshape(full) for j in range(len(parts[0]))]


def endpoint_function(alpha, n_steps=N_STEPS_SYM, order=2, name="semi_endpoint"):
    """casadi.Function (eps, eta, zeta, u0, du0, k0, phi) -> (u, du, k, t) at the arc end, built
    once from SX symbols (for the optimizer: map it over arcs, or call it on MX). n_steps must
    cover the longest slow time: n_steps >= max|eps phi|/H_TAU."""
    import casadi as ca
    x = [ca.SX.sym(n) for n in ("eps", "eta", "zeta", "u0", "du0", "k0", "phi")]
    s = arc_semi(alpha, *x, n_steps=n_steps, order=order)
    return ca.Function(name, x, [s.u, s.du, s.k, s.t], ["eps", "eta", "zeta", "u0", "du0", "k0", "phi"],
                       ["u", "du", "k", "t"])
