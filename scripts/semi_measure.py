"""Measurements behind --method semi (issue 10): the numbers quoted in astral/analytic/semi.py,
analytic/__init__.py (default_method), analytic/validity.py and tests/test_semi.py.

Run from the repository root:  python scripts/semi_measure.py orders|vs-second|eps05|local|casadi|cost
"""
import itertools
import sys
import time

import numpy as np

from astral import analytic
from astral.analytic import kernel
from astral.analytic.semi import arc_semi
from astral.core.elements import state_from_elements
from astral.problem import Direction, State, single_arc
from astral.propagate import numeric


def _run(alpha, eps, angle, e0, tau, per_rad=8, w0=np.pi / 3):
    u0, du0, k0 = state_from_elements(1.0, e0, w0)
    d = Direction.from_angles(angle)
    pe = tau / eps
    phi = np.linspace(0.0, pe, int(per_rad * pe) + 2)
    return d, (u0, du0, k0), phi, numeric.propagate(single_arc(alpha, eps, d, State(u0, du0, k0), pe), phi=phi)


def _err(s, tr):
    n = len(tr.phi)
    return (float(np.max(np.abs(1.0 / s.u[:n] - tr.r) * tr.u)), float(np.max(np.abs(s.t[:n] - tr.t))))


def orders():
    """Fitted orders (eps 0.00125..0.01, max over the arc) in r and absolute t, and the coefficients."""
    E = np.array((0.00125, 0.0025, 0.005, 0.01))
    o = lambda x: np.polyfit(np.log(E), np.log(x), 1)[0]
    for alpha, e0, ang in itertools.product((0.7, 1.4, 2.6), (0.0, 0.1, 0.3, 0.5), (0.0, 35.0)):
        tau = 0.15 if alpha < 1 else 0.3
        er, et = zip(*[_err(arc_semi(alpha, eps, d.eta, d.zeta, *st, phi), tr)
                       for eps in E for d, st, phi, tr in [_run(alpha, eps, ang, e0, tau)]])
        print(f"alpha {alpha} e0 {e0} beta {ang}: r order {o(er):.2f} max err/eps^2 {max(np.array(er) / E ** 2):.2f}"
              f" | t order {o(et):.2f} max err/eps {max(np.array(et) / E):.2f}", flush=True)


def vs_second():
    """semi against the corrected second approximation (hybrid where e0^2 > eps/10)."""
    cases = [(0.0, 0.18, (0.00125, 0.0025)), (1.4, 0.25, (0.005, 0.02)), (2.0, 0.25, (0.005, 0.02)),
             (2.6, 0.25, (0.005, 0.02)), (3.0, 0.25, (0.005, 0.02))]
    for (alpha, te, el), ang, e0r in itertools.product(cases, (0.0, 45.0), (0.0, 2.0, "0.1", "0.3")):
        for eps in el:
            e0 = float(e0r) if isinstance(e0r, str) else e0r * eps
            d, st, phi, tr = _run(alpha, eps, ang, e0, te, per_rad=12)
            (r2, t2), (rs, ts) = (_err(kernel(m, e0, eps)(alpha, eps, d.eta, d.zeta, *st, phi), tr)
                                  for m in ("second", "semi"))
            print(f"alpha {alpha} beta {ang} e0 {e0:.4f} eps {eps}: second r {r2:.2e} t {t2:.2e} | "
                  f"semi r {rs:.2e} t {ts:.2e} | ratio r {r2 / rs:.2f} t {t2 / ts:.2f}", flush=True)


def eps05(eps=0.05, r_stop=5.0):
    """eps = 0.05 from r = 1 to 5: max relative error in r and max |dt|/t_end, first/second/semi."""
    for alpha, e0, ang in itertools.product((1.4, 2.0), (0.0, 0.1), (0.0, 30.0)):
        u0, du0, k0 = state_from_elements(1.0, e0, 0.0)
        prob = single_arc(alpha, eps, Direction.from_angles(ang), State(u0, du0, k0), 2000.0, stop_radius=r_stop)
        num = numeric.propagate(prob, points=4000)
        line = f"alpha {alpha} e0 {e0} beta {ang}: phi_end {num.phi[-1]:.1f} t_end {num.t[-1]:.2f} |"
        for m in ("first", "second", "semi", "semi order 3"):
            if m == "semi order 3":       # one arc: the kernel directly
                d = prob.arcs[0].direction
                tr = arc_semi(alpha, eps, d.eta, d.zeta, u0, du0, k0, num.phi[:-1], order=3)
                r_a, t_a = 1.0 / tr.u, tr.t
            else:
                tr = analytic.propagate(prob, phi=num.phi[:-1], method=m)
                r_a, t_a = tr.r, tr.t
            n = min(len(r_a), len(num.phi) - 1)
            rel = np.abs(r_a[:n] - num.r[:n]) / num.r[:n]
            dt = np.abs(t_a[:n] - num.t[:n]) / num.t[-1]
            line += f" {m}: r {rel.max():.2e} t {dt.max():.2e} |"
        print(line, flush=True)


def local():
    """Errors against the local ratio eps r^(2-alpha) (alpha = 2: the ratio is eps), tau = 0.6."""
    for eps, e0, ang in itertools.product((0.03, 0.05, 0.08, 0.1), (0.0, 0.3), (0.0, 30.0)):
        u0, du0, k0 = state_from_elements(1.0, e0, 0.0)
        prob = single_arc(2.0, eps, Direction.from_angles(ang), State(u0, du0, k0), 0.6 / eps)
        num = numeric.propagate(prob, points=2000)
        tr = analytic.propagate(prob, phi=num.phi, method="semi")
        n = min(len(tr.phi), len(num.phi))
        rel = np.abs(tr.r[:n] - num.r[:n]) / num.r[:n]
        print(f"eps {eps} e0 {e0} beta {ang}: r {rel.max():.2e} t/t_end "
              f"{(np.abs(tr.t[:n] - num.t[:n]) / num.t[n - 1]).max():.2e}", flush=True)


def casadi(alpha=1.4, n_steps=3):
    """Instruction counts of the symbolic endpoint, its jacobian and the hessian of k."""
    import casadi as ca
    x = ca.SX.sym("x", 7)
    s = arc_semi(alpha, *(x[i] for i in range(7)), n_steps=n_steps)
    out = ca.vertcat(s.u, s.du, s.k, s.t)
    for name, expr in (("k", s.k), ("(u, du, k, t)", out), ("jacobian of (u, du, k, t)", ca.jacobian(out, x)),
                       ("hessian of k", ca.hessian(s.k, x)[0])):
        print(f"alpha {alpha}, {n_steps} steps: {name}: {ca.Function('f', [x], [expr]).n_instructions()} instructions")


def cost(order=2, n=100_000):
    order = int(order)
    n = int(n)
    """Seconds per endpoint over n vectorized cases (e0 0..0.5, beta -45..45 deg), tau = 0.3."""
    rng = np.random.default_rng(1)
    e0, w0, b = rng.uniform(0, 0.5, n), rng.uniform(-3, 3, n), np.radians(rng.uniform(-45, 45, n))
    u0, du0, _ = state_from_elements(1.0, e0, w0)
    k0 = np.ones(n)
    arc_semi(1.4, 0.01, np.cos(b[:8]), np.sin(b[:8]), u0[:8], du0[:8], k0[:8], 30.0, order=order)
    for eps, phi in ((0.01, 30.0), (0.001, 300.0)):
        t = time.perf_counter()
        arc_semi(1.4, eps, np.cos(b), np.sin(b), u0, du0, k0, phi, order=order)
        print(f"{phi / (2 * np.pi):.0f} revolutions: {(time.perf_counter() - t) / n * 1e6:.1f} us per endpoint")


if __name__ == "__main__":
    {"orders": orders, "vs-second": vs_second, "eps05": eps05, "local": local, "casadi": casadi,
     "cost": cost}[sys.argv[1]](*[float(a) for a in sys.argv[2:]])
