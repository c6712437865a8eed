"""Benchmark (not a test): the batched analytic search (astral.optimize.batch through
CaseSolver.solve_many) in a radius scan through run_scan, in-process, the numeric re-check of
every optimum included, against a user's numerical integration in the loop, in one run.
Writes benchmarks/reports/search.md.

Cases: min-time radius targets from a circular 1 AU orbit, alpha = 1.4, the thrust angle free in
[-60, 60] deg, max_days = 3000, a grid of eps (log-spaced 0.008 .. 0.04) x r_f (1.2 .. 2.0).
Baselines, written plainly as without astral (polar equations in time, thrust eps r^-alpha at
the angle beta from transverse toward radial; the time of arrival at r_f, a terminal event, is
the objective; scipy.optimize.minimize_scalar bounded Brent over beta, xatol 1e-6 rad):
  (a) heyoka.taylor_adaptive (tol 1e-12) compiled once, eps / beta / r_f as parameters;
  (b) scipy solve_ivp DOP853 (rtol = atol = 1e-12), Python right-hand side.

    python benchmarks/bench_search.py [N_EPS] [N_RADII] [N_HEYOKA] [N_DOP853] [N_IPOPT] [JIT (1|0)]
"""
import math
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from astral.constants import days_from_t, t_from_days
from astral.optimize import CaseSolver, OptimizerCache, shape_of, solve_scenario
from astral.scan import default_chunk_size
from astral.optimize import batch as batch_mod
from astral.scan import expand_cases, run_scan
from astral.scenario import validate_mapping

ALPHA, MAX_DAYS, BOUNDS_DEG = 1.4, 3000.0, (-60.0, 60.0)


def study(n_eps, n_rf, method=None):
    eps = [float(f"{e:.6g}") for e in np.geomspace(0.008, 0.04, n_eps)]
    rf = [float(f"{r:.6g}") for r in np.linspace(1.2, 2.0, n_rf)]
    return {"name": "bench-search", "model": {"alpha": ALPHA, "epsilon": 0.01}, "thrust": {"angle_deg": 0},
            "initial": {"circular": True}, "target": {"radius": 1.524, "max_days": MAX_DAYS},
            "optimize": {"objective": "min_time", "vary": ["angle_deg"], "bounds": {"angle_deg": list(BOUNDS_DEG)}},
            "scan": {"grid": {"model.epsilon": eps, "target.radius": rf}}} | (
        {} if method is None else {"optimize": {"objective": "min_time", "vary": ["angle_deg"], "method": method,
                                                "bounds": {"angle_deg": list(BOUNDS_DEG)}}})


def brent(t_of):
    from scipy.optimize import minimize_scalar
    lo, hi = (math.radians(b) for b in BOUNDS_DEG)
    res = minimize_scalar(t_of, bounds=(lo, hi), method="bounded", options={"xatol": 1e-6})
    return math.degrees(res.x), float(days_from_t(res.fun)), res.nfev


def heyoka_solver():
    """Brent over the angle around one compiled heyoka integrator -> solve(eps, rf)."""
    import heyoka as hy
    r, vr, vt = hy.make_vars("r", "vr", "vt")
    eps, beta, rf = hy.par[0], hy.par[1], hy.par[2]
    a = eps * r ** (-ALPHA)
    sys_ = [(r, vr), (vr, vt * vt / r - 1.0 / (r * r) + a * hy.sin(beta)), (vt, -vr * vt / r + a * hy.cos(beta))]
    ta = hy.taylor_adaptive(sys_, [1.0, 0.0, 1.0], tol=1e-12, pars=[0.01, 0.0, 1.5],
                            t_events=[hy.t_event(r - rf)])
    t_max = float(t_from_days(MAX_DAYS))

    def solve(e, r_f):
        def t_of(b):
            ta.time = 0.0
            ta.state[:] = [1.0, 0.0, 1.0]
            ta.pars[:] = [e, b, r_f]
            oc = ta.propagate_until(t_max)[0]
            return ta.time if oc != hy.taylor_outcome.time_limit else 1e9
        return brent(t_of)
    return solve


def dop853_solve(e, r_f):
    """Brent over the angle around scipy's DOP853 with a Python right-hand side."""
    from scipy.integrate import solve_ivp
    t_max = float(t_from_days(MAX_DAYS))

    def t_of(b):
        sb, cb = math.sin(b), math.cos(b)

        def rhs(t, y):
            r, vr, vt = y
            a = e * r ** (-ALPHA)
            return [vr, vt * vt / r - 1.0 / (r * r) + a * sb, -vr * vt / r + a * cb]

        def hit(t, y):
            return y[0] - r_f
        hit.terminal = True
        sol = solve_ivp(rhs, (0.0, t_max), [1.0, 0.0, 1.0], method="DOP853", rtol=1e-12, atol=1e-12, events=hit)
        return float(sol.t_events[0][0]) if sol.status == 1 else 1e9
    return brent(t_of)


def stage_profile(scns):
    """Where a case's time goes inside solve_many: the batch's stages timed by wrapping them."""
    T = {}

    def timed(name, fn):
        def w(*a, **k):
            t = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                T[name] = T.get(name, 0.0) + time.perf_counter() - t
        return w
    solver = CaseSolver()
    solver.solve_many(scns[:3])                          # NLP / functions built
    b = solver.cache.batch(shape_of(scns[0]))
    saved = (batch_mod.newton, batch_mod.numeric_end_states, batch_mod.domain_columns)
    batch_mod.newton = timed("Newton-SQP (batched)", batch_mod.newton)
    batch_mod.domain_columns = timed("validity domain checks (batched analytic propagation)", batch_mod.domain_columns)
    batch_mod.numeric_end_states = timed("numeric re-check (loop over propagate)", batch_mod.numeric_end_states)
    opt = b.opt
    opt.case_values = timed("case values (per case)", opt.case_values)
    opt.validity = timed("validity rows (per case; re-propagates only what the batch check does not cover)",
                         opt.validity)
    b.grid = timed("grid (batched)", b.grid)
    opt.solve = timed("IPOPT fallback (uncertified cases)", opt.solve)    # CaseSolver's IPOPT path
    try:
        t0 = time.perf_counter()
        solver.solve_many(scns)
        total = time.perf_counter() - t0
    finally:
        batch_mod.newton, batch_mod.numeric_end_states, batch_mod.domain_columns = saved
        for k in ("case_values", "validity", "grid", "solve"):
            (opt if k != "grid" else b).__dict__.pop(k, None)
    T["other (rows, ends, Python)"] = total - sum(T.values())
    return total, T


class IpoptPerCase:
    """The per-case IPOPT path (astral before the batch: solve_scenario one case at a time)."""

    def __init__(self):
        self.cache = OptimizerCache()

    def __call__(self, payload):
        scn = validate_mapping(payload, "bench")
        return solve_scenario(scn, case=scn.name, cache=self.cache)


def scan_rate(cases, solver, **kw):
    out = Path(tempfile.mkdtemp(prefix="bench-search-")) / "s.csv"
    t0 = time.perf_counter()
    s = run_scan(cases, solver, out, quiet=True, summary=False, **kw)
    wall = time.perf_counter() - t0
    df = pd.read_csv(out, dtype={"case": str}).set_index("case")
    return wall, s, df


def main(n_eps=25, n_rf=40, n_hey=200, n_dop=8, n_ipopt=200, jit=1):
    cases = expand_cases(study(n_eps, n_rf))
    n = len(cases)
    runs = {}
    for label, solver, kw in [("batch, default chunks (%d)" % default_chunk_size(n, None), CaseSolver(), {}),
                              ("batch, chunks of 250", CaseSolver(), {"chunk_size": 250})] + ([
                              ("batch, chunks of 250, jit (C-compiled KKT functions)", CaseSolver(jit=True),
                               {"chunk_size": 250})] if jit else []):
        wall, s, d = scan_rate(cases, solver, **kw)
        runs[label] = (wall, s, d)
        print(f"{label}: {n} cases in {wall:.1f} s = {n / wall:.1f} cases/s {s.counts}", flush=True)
    label0 = next(iter(runs))
    wall, s, df = runs[label0]
    rate = n / wall
    n_batch = int((df["solver_status"].astype(str) == "batch_newton: converged").sum())
    n_binf = int((df["solver_status"].astype(str) == "batch_newton: infeasible").sum())
    in_solve = float(df["solve_ms"].sum()) / 1e3
    ref = runs[label0][2]
    same = all(((d["status"] == ref.loc[d.index, "status"]).all() and
                np.allclose(d["objective"], ref.loc[d.index, "objective"], rtol=1e-12, equal_nan=True))
               for _w, _s, d in runs.values())
    pick_i = np.unique(np.linspace(0, n - 1, n_ipopt).round().astype(int))
    wall_i, _s, df_i = scan_rate([cases[i] for i in pick_i], IpoptPerCase())
    rate_i = len(pick_i) / wall_i
    common = [c for c in df_i.index if df_i.loc[c, "status"] == "optimal"]
    d_ip = float(np.max(np.abs(df_i.loc[common, "objective"] / df.loc[common, "objective"] - 1.0)))
    print(f"IPOPT per case: {len(pick_i)} cases, {rate_i:.1f} cases/s", flush=True)

    hey = heyoka_solver()
    hey(0.01, 1.5)
    pick_h = np.unique(np.linspace(0, n - 1, n_hey).round().astype(int))
    pick_d = pick_h[np.unique(np.linspace(0, len(pick_h) - 1, n_dop).round().astype(int))]   # of the heyoka subsample
    res = {}
    for label, fn, pick in [("heyoka", hey, pick_h), ("dop853", dop853_solve, pick_d)]:
        tt, agree, nfev = 0.0, [], []
        for i in pick:
            c = cases[i]
            e, rf = c.scenario["model"]["epsilon"], c.scenario["target"]["radius"]
            t1 = time.perf_counter()
            ang, days, nf = fn(e, rf)
            tt += time.perf_counter() - t1
            nfev.append(nf)
            row = df.loc[c.id]
            agree.append((i, ang, days, row["status"], row["angle_deg"], row["t_days"], row.get("t_days_numeric")))
        res[label] = dict(rate=len(pick) / tt, ms=1e3 * tt / len(pick), agree=agree, n=len(pick),
                          nfev=float(np.mean(nfev)))
        print(f"{label}: {len(pick)} cases, {res[label]['ms']:.2f} ms per case", flush=True)
    # agreement: astral's analytic optimum vs the exact one; the two baselines with each other
    a = [x for x in res["heyoka"]["agree"] if x[3] == "optimal" and x[2] < 1e8]
    dt = np.array([abs(x[5] - x[2]) / x[2] for x in a])
    dang = np.array([abs(x[4] - x[1]) for x in a])
    hmap = {x[0]: x for x in res["heyoka"]["agree"]}
    bb = [(abs(x[2] - hmap[x[0]][2]) / x[2], abs(x[1] - hmap[x[0]][1])) for x in res["dop853"]["agree"]
          if x[0] in hmap and x[2] < 1e8]
    unreach_h = sum(1 for x in res["heyoka"]["agree"] if x[2] >= 1e8)
    mis = [x for x in res["heyoka"]["agree"] if (x[2] >= 1e8) != (x[3] != "optimal")]
    stat_mis = len(mis)
    mis_txt = "; ".join(f"eps {cases[x[0]].scenario['model']['epsilon']:g}, r_f {cases[x[0]].scenario['target']['radius']:g}: "
                        f"astral {x[3]} (t_days {x[5]:.1f}), baseline "
                        + ("unreachable" if x[2] >= 1e8 else f"{x[2]:.1f} days") for x in mis)

    # the analytic method inside the search: its cost against its accuracy (the same cases, this run)
    methods = [("semi3 (default)", wall, df)]
    for m in ("semi", "second"):
        w_m, _s_m, d_m = scan_rate(expand_cases(study(n_eps, n_rf, m)), CaseSolver())
        methods.append((m, w_m, d_m))
        print(f"method {m}: {n / w_m:.1f} cases/s", flush=True)
    scns = [validate_mapping(c.scenario, "bench") for c in cases[:: max(1, n // 200)]]
    total, T = stage_profile(scns)

    rh, rd = res["heyoka"], res["dop853"]
    judge = T.get("numeric re-check (loop over propagate)", 0.0) / len(scns)        # s per case
    best_label = min(runs, key=lambda k: runs[k][0])
    best = n / runs[best_label][0]
    one_prop = rh["ms"] / rh["nfev"] / 1e3                                          # s per heyoka propagation
    L = ["# Batched analytic search benchmark", "",
         f"Machine: {os.cpu_count()} cores ({platform.machine()}, Python {platform.python_version()}), shared "
         "with other agents' work during the run: rates are indicative, the ratios (same run) are the numbers.", "",
         f"Cases: {n} min-time radius targets (circular 1 AU start, alpha = {ALPHA}, angle free in "
         f"{list(BOUNDS_DEG)} deg, max_days = {MAX_DAYS:g}, eps log-spaced 0.008 .. 0.04 x r_f 1.2 .. 2.0). astral: "
         "`run_scan(cases, CaseSolver(), ...)` in-process: `CaseSolver.solve_many` per chunk -> the batched "
         "search (grid, Newton-SQP, analytic ends, batched domain checks, rows) + the numeric re-check of every "
         "optimum (`numeric_end_states`: one heyoka end state per optimum, astral.propagate.end_state); cases the batch "
         "does not certify on the IPOPT path. Wall time of run_scan (NLP and function builds, CSV streaming included).", "",
         f"Statuses: {s.counts}; {n_batch} of {int((df['status'] == 'optimal').sum())} optima certified by the batch, "
         f"{n_binf} of {int((df['status'] == 'infeasible').sum())} infeasibilities found by it (the rest through the "
         "IPOPT path). The three astral runs give the same "
         f"statuses and objectives (rel. 1e-12): {same}; the per-case IPOPT path's optima agree with the batch's to "
         f"{d_ip:.1e} (max rel. objective difference, {len(common)} optimal cases).", "",
         "| solver | cases timed | ms per case | cases / s | astral (default chunks) / solver |", "|---|---|---|---|---|"]
    for k, (w, _s, _d) in runs.items():
        L.append(f"| astral scan, {k} | {n} | {1e3 * w / n:.2f} | {n / w:.1f} | {rate * w / n:.3g} x |")
    L += [f"| astral scan, per-case IPOPT path (before this change) | {len(pick_i)} (subsample) | "
          f"{1e3 / rate_i:.2f} | {rate_i:.1f} | {rate / rate_i:.3g} x |",
          f"| Brent + heyoka (taylor_adaptive, tol 1e-12; {rh['nfev']:.0f} propagations per case) | {rh['n']} (subsample) | "
          f"{rh['ms']:.2f} | {rh['rate']:.1f} | {rate / rh['rate']:.3g} x |",
          f"| Brent + scipy DOP853 (1e-12, Python rhs; {rd['nfev']:.0f} propagations per case) | {rd['n']} (subsample of "
          f"the heyoka one) | {rd['ms']:.1f} | {rd['rate']:.2f} | {rate / rd['rate']:.3g} x |", "",
          f"Targets of the brief (best astral run, {best_label}: {best:.1f} cases/s): >= 3 x Brent + heyoka: "
          f"**{'met' if best >= 3 * rh['rate'] else 'not met'}** ({best / rh['rate']:.3g} x); >= 100 x Brent + "
          f"DOP853: **{'met' if best >= 100 * rd['rate'] else 'not met'}** ({best / rd['rate']:.3g} x). The numeric "
          f"re-check (heyoka, one end state per optimum) costs {1e3 * judge:.3f} ms per case (profile below), "
          f"about one baseline propagation ({1e3 * one_prop:.3f} ms): the analytic search itself (Newton, the "
          "validity rows, the grid, the IPOPT fallback of the optima the batch does not certify -- in the "
          "profile mostly its one NLP build, ~0.6 s per process on the coarse slow steps; the infeasible cases are certified by the "
          "numeric judge, solver_status 'numeric certificate') is the bottleneck.", "",
          "Agreement (cases of the heyoka subsample that both call reachable; the baseline optimum is exact "
          "to the integrator and xatol 1e-6 rad, astral's is the default analytic method's (semi3: time error "
          f"O(eps^2) absolute, growing with eps and r_f)): optimal time relative difference median {np.median(dt):.2e}, "
          f"max {np.max(dt):.2e}; angle difference median {np.median(dang):.3f} deg, max {np.max(dang):.3f} deg. "
          f"Reachability: {unreach_h} of the {rh['n']} unreachable by the baseline within max_days, {stat_mis} status "
          f"disagreement(s) with astral{(' (' + mis_txt + f'; max_days = {MAX_DAYS:g})') if mis else ''}. "
          f"heyoka vs DOP853 baselines ({len(bb)} common cases): time rel. diff max {max(x[0] for x in bb):.1e}, "
          f"angle max {max(x[1] for x in bb):.1e} deg.", "",
          "## The analytic method inside the search (`optimize.method`; the same cases, this run)", "",
          "| method | cases / s | vs Brent + heyoka | optimal | abs(t_days - t_days_numeric) median / max [days] | valid |",
          "|---|---|---|---|---|---|",
          *[f"| {m} | {n / w_m:.1f} | {n / w_m / rh['rate']:.3g} x | {int((d_m.status == 'optimal').sum())} | "
            f"{(d_m.t_days - d_m.t_days_numeric)[d_m.status == 'optimal'].abs().median():.3g} / "
            f"{(d_m.t_days - d_m.t_days_numeric)[d_m.status == 'optimal'].abs().max():.3g} | "
            f"{int(d_m.valid.astype(bool).sum())} |" for m, w_m, d_m in methods], "",
          "A cheaper model is not the way to the target either: the closed-form second approximation is "
          "faster in the search but its flight times are days off the exact ones, and most of its rows are "
          "flagged invalid. semi3's endpoint costs about a third of one heyoka propagation (analytic.md), and "
          "the search evaluates on the order of a thousand endpoints per case (grid, finite-difference Newton, "
          "line searches).", "",
          f"Scan engine and CSV (default chunks): {wall - in_solve:.2f} s of the {wall:.2f} s wall "
          f"({100 * (wall - in_solve) / wall:.0f} %), the rest inside solve_many.", "",
          f"## Where a case's time goes now (solve_many on {len(scns)} of the cases in one call, VM, stages timed by "
          "wrapping)", "", "| stage | ms per case | share |", "|---|---|---|"]
    for k, v in sorted(T.items(), key=lambda kv: -kv[1]):
        L.append(f"| {k} | {1e3 * v / len(scns):.3f} | {100 * v / total:.1f} % |")
    L += ["", f"Run: `python benchmarks/bench_search.py {n_eps} {n_rf} {n_hey} {n_dop} {n_ipopt} {jit}` "
          "(the last argument 0 skips the jit run: its C compilation takes minutes)."]
    rep = Path(__file__).parent / "reports" / "search.md"
    rep.write_text("\n".join(L) + "\n")
    print("\n".join(L))


if __name__ == "__main__":
    main(*[int(a) for a in sys.argv[1:]])
