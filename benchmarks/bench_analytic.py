"""Benchmark (not a test): cost per case of each method's endpoint, 10 / 100 / 1000 revs.

For each number of revolutions N the slow time at the end is held fixed
(eps = PHIT_END / (2 pi N)), so every case is the same physical spiral; the analytic
endpoint is evaluated for CASES vectorized cases (alpha, angle, e0 varied), the numeric
propagator (DOP853, rtol = atol = 1e-12) on a few of the same cases. Everything is
timed in this one run, and the report gives per-case costs and ratios
(numeric / analytic), plus the analytic errors in r and t against numeric on the timed
cases. Time of flight is part of every row but the first (t is in every table).

    python benchmarks/bench_analytic.py [--cases 100000] [--out benchmarks/reports/analytic.md]
"""
import argparse
import math
import os
import platform
import time
from pathlib import Path

import numpy as np

from astral.analytic import averaged, linear, semi
from astral.core.elements import state_from_elements
from astral.propagate import numeric
from astral.problem import Direction, State, single_arc

PHIT_END = 0.3
REVS = (10, 100, 1000)
NUMERIC_CASES = {10: 20, 100: 6, 1000: 2}


def _cases(n, rng):
    alpha = rng.choice([0.7, 1.4, 2.0, 2.6, 3.0], n)   # one alpha per batch below
    ang = np.radians(rng.uniform(-30, 45, n))
    e0 = rng.uniform(0.0, 0.1, n)
    om = rng.uniform(-np.pi, np.pi, n)
    u0, du0, k0 = state_from_elements(np.ones(n), e0, om)
    return alpha, np.cos(ang), np.sin(ang), u0, du0, k0


def _best_of(fn, repeat=3):
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def run(n_cases=100_000, out="benchmarks/reports/analytic.md", alpha=1.4):
    load = os.getloadavg()[0]
    rng = np.random.default_rng(1)
    _, eta, zeta, u0, du0, k0 = _cases(n_cases, rng)
    kernels = {
        "linear (closed form, no time)": lambda eps, phi: linear.arc_linear(alpha, eps, eta, zeta, u0, du0, k0, phi,
                                                                           time=False),
        "linear (closed form + closed time)": lambda eps, phi: linear.arc_linear(alpha, eps, eta, zeta, u0, du0, k0,
                                                                                 phi),
        "second (closed form + closed time)": lambda eps, phi: linear.arc_second(alpha, eps, eta, zeta, u0, du0, k0,
                                                                                 phi),
        "first (all-e, RK6 slow ODE + time)": lambda eps, phi: averaged.arc(alpha, eps, eta, zeta, u0, du0, k0, phi),
        "second hybrid (all-e U0 + all-e time)": lambda eps, phi: linear.arc_second(alpha, eps, eta, zeta, u0, du0, k0,
                                                                                    phi, hybrid=True),
        "linear + all-e time (time='all-e')": lambda eps, phi: linear.arc_linear(alpha, eps, eta, zeta, u0, du0, k0, phi,
                                                                                 time="all-e"),
        "semi (2nd-order averaging, tables, 3 DOP853 steps)": lambda eps, phi: semi.arc_semi(alpha, eps, eta, zeta, u0,
                                                                                             du0, k0, phi),
        "semi order=3 (3rd-order averaging)": lambda eps, phi: semi.arc_semi(alpha, eps, eta, zeta, u0, du0, k0, phi,
                                                                             order=3),
        # + the out-of-plane amplitude as a slow state (semi_psi): its cost; xi = 0 and psi0 = 1e-3
        # keep the case planar to O(1e-6) so the r and t columns stay comparable (the in-plane
        # values are bit for bit those without psi: tests/test_semi_psi.py)
        "semi order=3 + psi (out-of-plane carried)": lambda eps, phi: semi.arc_semi(
            alpha, eps, eta, zeta, u0, du0, k0, phi, order=3, psi=(0.0, 1e-3, 0.0)),
    }
    rows = []
    for N in REVS:
        phi = 2 * math.pi * N
        eps = PHIT_END / phi
        # numeric on the first few cases
        m = NUMERIC_CASES[N]
        t0 = time.perf_counter()
        truth = []
        for i in range(m):
            prob = single_arc(alpha, eps, Direction(eta[i], zeta[i]), State(u0[i], du0[i], k0[i]), phi)
            truth.append(numeric.propagate(prob, phi=np.array([phi])))
        t_num = (time.perf_counter() - t0) / m
        r_true = np.array([1.0 / tr.u[-1] for tr in truth])
        t_true = np.array([tr.t[-1] for tr in truth])
        for name, fn in kernels.items():
            dt, sol = _best_of(lambda: fn(eps, phi))
            per = dt / n_cases
            r_a = 1.0 / np.asarray(sol.u)[:m]
            t_err = float(np.max(np.abs(np.broadcast_to(sol.t, np.shape(sol.u))[:m] - t_true)))
            rows.append((N, name, per * 1e6, t_num / per, float(np.max(np.abs(r_a - r_true) / r_true)), t_err))
        rows.append((N, f"numeric (DOP853, 1e-12); t_end = {np.max(t_true):.4g}", t_num * 1e6, 1.0, 0.0, 0.0))
    lines = [
        "# Analytic endpoint cost vs the numeric propagator",
        "",
        f"Generated by `python benchmarks/bench_analytic.py` on {platform.machine()} / Python "
        f"{platform.python_version()}, numpy {np.__version__} (OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}, "
        f"load average {load:.1f} at the start); {n_cases} vectorized cases, alpha = {alpha}, "
        f"thrust angle in [-30, 45] deg, e0 in [0, 0.1]; eps = {PHIT_END}/(2 pi N) so the slow time at the "
        "end is the same for every N. Numeric: the first few of the same cases, one at a time.",
        "",
        "| revs | method | us per case | numeric / this (speed-up) | max rel. error in r vs numeric "
        "| max abs. error in t (T1 units) |",
        "|---|---|---|---|---|---|",
    ]
    for N, name, us, ratio, err, terr in rows:
        tcol = "-" if np.isnan(terr) else f"{terr:.2e}"
        lines.append(f"| {N} | {name} | {us:.3g} | {ratio:.3g} | {err:.2e} | {tcol} |")
    lines += ["", "Per-case costs are from this one run on a shared machine; compare ratios, not seconds.",
              "Targets (issue 3): flat with revolutions, <= 1 us per case for the closed forms with time, "
              "<= 5 us for `first`; issue 10: <= 20 us for `semi` (O(eps^2) in r and O(eps) in absolute t "
              "for every e; its tables are built once per alpha before the timing). The psi row's r and t "
              "columns are the in-plane values, bit for bit semi3's (psi is checked in tests/test_semi_psi.py).",
              "The closed time (T0 to O(e0^2) and tau1 in closed form along the linearized elements) has an "
              "extra O(e0^4/eps) error: negligible inside the linearized methods' domain e0^2 << eps, visible "
              "here at 1000 revs where e0 <= 0.1 gives e0^4/eps up to 2 (outside that domain; time='all-e' "
              "is the all-e time at the cost of the RK6 slow ODE)."]
    text = "\n".join(lines) + "\n"
    p = Path(out)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text)
    print(text)
    return rows


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=100_000)
    ap.add_argument("--out", default="benchmarks/reports/analytic.md")
    a = ap.parse_args()
    run(a.cases, a.out)
