"""The validity check of many optima at once: one vectorized analytic re-propagation (the
kernel of `astral.analytic.propagate` on a (case, point) array) and the domain checks of
`astral.analytic.validity.DomainReport`, for single in-plane thrust arcs of the second, semi
and semi3 methods. Returns None for a case it does not reproduce exactly (other shapes, points
beyond the analytic domain or an escape): `Report.validity` then checks that case alone.

A case's numbers never depend on the others: semi/semi3 take their number of slow steps from
each case's own points (analytic.semi's default rule, slow_steps, as the per-case path), so the
cases are evaluated in groups of equal step count."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from ..analytic import kernel
from ..analytic.semi import slow_steps
from ..analytic.validity import DomainReport
from ..problem import Direction
from ..core.elements import direction_cosines, elements_from_state, state_from_elements
from .options import VALIDITY_POINTS


def covers(sh):
    return sh.arcs == ("thrust",) and sh.method in ("linear", "second", "semi", "semi3") \
        and "gamma0" not in sh.free and sh.target != "body"


def _solve_kernel(kern, semi, alpha, eps, eta, zeta, u0, du0, k0, phi):
    """The kernel on (case, point) arrays; semi kernels per group of equal step count, each case's
    count by analytic.semi's default rule on its own points (slow_steps: from the tau of its end,
    then from the growth of its local thrust/gravity ratio along the first solve)."""
    if not semi:
        return kern(alpha, eps, eta, zeta, u0, du0, k0, phi)
    m = len(eps)
    full = [np.broadcast_to(a, (m,) + a.shape[1:]) for a in (eps, eta, zeta, u0, du0, k0)]
    steps = slow_steps(alpha, full[0], phi, axis=-1)
    out = None
    todo = np.arange(m)
    for final in (False, True):
        grown = []
        for n in np.unique(steps[todo]):
            i = todo[steps[todo] == n]
            part = kern(alpha, *(a[i] for a in full), phi[i], n_steps=int(n))
            cols = {k: np.broadcast_to(np.asarray(getattr(part, k)), phi[i].shape) for k in ("u", "du", "k", "t", "e")}
            cols["escape"] = np.broadcast_to(np.asarray(part.escape, bool), phi[i].shape)
            if out is None:
                out = {k: np.empty(phi.shape, v.dtype) for k, v in cols.items()}
            for k, v in cols.items():
                out[k][i] = v
            if not final:
                ratio = np.where(cols["escape"], np.nan, np.asarray(part.f) / np.asarray(full[5][i]))
                need = slow_steps(alpha, full[0][i], phi[i], ratio, axis=-1)
                steps[i] = np.maximum(steps[i], need)
                grown.append(i[need > n])
        todo = np.concatenate(grown) if grown else np.zeros(0, int)
        if not len(todo):
            break
    return SimpleNamespace(**out)


def domain_columns(opt, q, settings):
    """Per case (reasons list, e_max, eps_local_max, end (r, t) at phi_end) or None, for quantities q (arrays, one per
    case: f0, e0, w0, eps, beta0, gamma0, len0) -- the numbers analytic.propagate and
    Report.validity give for the optimum's Problem."""
    sh = opt.shape
    n = len(q["eps"])
    out = [None] * n
    if not covers(sh) or np.any(q["gamma0"] != 0.0):
        return out
    eps = np.asarray(q["eps"], float)[:, None]
    b = np.asarray(q["beta0"], float)[:, None]
    eta, zeta, _xi = direction_cosines(b, 0.0)
    u0, du0, k0 = (np.asarray(v, float)[:, None] for v in state_from_elements(q["f0"], q["e0"], q["w0"]))
    phi_end = np.asarray(q["len0"], float) / eps[:, 0]
    phi = np.linspace(0.0, phi_end, VALIDITY_POINTS, axis=1)      # analytic.propagate's points
    e0 = elements_from_state(u0, du0, k0, 0.0)[1]
    hybrid = sh.method == "second" and sh.hybrid
    semi = sh.method in ("semi", "semi3")
    kern = kernel(sh.method, 1.0 if hybrid else 0.0, 0.0)
    with np.errstate(all="ignore"):
        sol = _solve_kernel(kern, semi, sh.alpha, eps, eta, zeta, u0, du0, k0, phi)
        U, DU, K = (np.broadcast_to(np.asarray(a, float), phi.shape) for a in (sol.u, sol.du, sol.k))
        T = np.broadcast_to(np.asarray(sol.t, float), phi.shape)
        E = np.broadcast_to(np.asarray(sol.e, float), phi.shape)
        ESC = np.broadcast_to(np.asarray(sol.escape, bool), phi.shape)
        broken = ~np.isfinite(U) | ~np.isfinite(np.where(phi == 0.0, 0.0, T)) | (U <= 0) | (K <= 0) | (E >= 1)
        loc = eps * U ** (sh.alpha - 2.0)
        e_pts = elements_from_state(U, DU, K, phi)[1]
    simple = ~(broken.any(1) | ESC.any(1))
    if sh.method == "linear" or (sh.method == "second" and hybrid != bool(sh.hybrid)):
        simple[:] = False                      # (the linear method's e check: the per-case path)
    idx = np.arange(phi.shape[1])
    for i in np.nonzero(simple)[0]:
        if not semi and float(e0[i, 0]) ** 2 > float(eps[i, 0]):
            continue                           # a note of DomainReport: the per-case path
        # the one implementation of the domain checks (DomainReport), on this case's points
        report = DomainReport(settings)
        report.check_arc(sh.method, sh.alpha, float(eps[i, 0]), Direction(float(eta[i, 0]), float(zeta[i, 0])),
                         float(e0[i, 0]), U[i], E[i], ESC[i], phi[i], idx)
        out[i] = (report.messages(), float(np.nanmax(e_pts[i])), float(np.nanmax(loc[i])),
                  (1.0 / float(U[i, -1]), float(T[i, -1])))
    return out
