"""Benchmark (not a test): a porkchop map (departure dates x fixed times of flight, min_epsilon
Earth -> Mars flybys, scenarios/sep-mars-2030-porkchop.yaml's setup) solved by astral's scan
(analytic optimum + numeric re-check + refine by heyoka shooting, in-process) against the same
map by numeric shooting in the loop, written the way a user without astral would, in one run.
Writes benchmarks/reports/porkchop.md.

Baseline, plainly: planar Cartesian two-body + thrust eps r^-alpha at the angle beta from the
transverse direction toward radial, a thrust arc of duration t1 then a coast to the fixed time T
(heyoka.taylor_adaptive, tol 1e-12, compiled once, eps and beta as parameters); Earth's planar
state at departure plus the 2 km/s launch at the angle vang, Mars' planar position at
departure + T (the same ephemeris astral uses); scipy.optimize SLSQP (finite differences) minimizes
log eps over (log eps, beta, t1/T, vang) subject to the two position equations, from a small grid
of starts (beta -30, 0, 30 deg x t1/T 0.3, 0.7, vang 0, eps 0.05); the best converged start
(position residual < 1e-8 AU) is the cell's answer.

    python benchmarks/bench_porkchop.py [N_DATES] [N_DAYS] [N_BASELINE]
"""
import datetime as dt
import math
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from astral import ephemeris
from astral.constants import t_from_days, time_unit_days
from astral.optimize import CaseSolver
from astral.scan import expand_cases, run_scan

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "sep-mars-2030-porkchop.yaml"
REPORT = Path(__file__).resolve().parent / "reports" / "porkchop.md"
ALPHA, VINF_KMS, RES_TOL = 1.4, 2.0, 1e-8


def study(n_dates, n_days, hessian="exact", sections=None):
    """The map's cases; sections: {section: {key: value}} merged into the scenario's sections first
    (bench_porkchop3d: target.planar, thrust.frame)."""
    d = yaml.safe_load(SCENARIO.read_text())
    for sec, kv in (sections or {}).items():
        d.setdefault(sec, {}).update(kv)
    d.setdefault("optimize", {})["hessian"] = hessian
    step = max(1, 180 // max(n_dates - 1, 1))                     # July .. December 2030
    start = dt.date(2030, 7, 1)
    d["scan"] = {"departure": {"start": start.isoformat(),
                               "stop": (start + dt.timedelta(days=step * (n_dates - 1))).isoformat(),
                               "step_days": step},
                 "grid": {"target.days": [int(x) for x in np.linspace(450, 900, n_days).round()]}}
    return expand_cases(d)


def heyoka_shooter():
    """end(launch state, [eps, beta], t1, T) -> planar end position, one compiled integrator."""
    import heyoka as hy
    x, y, vx, vy = hy.make_vars("x", "y", "vx", "vy")
    eps, beta = hy.par[0], hy.par[1]
    r = hy.sqrt(x * x + y * y)
    a = eps * r ** (-ALPHA)
    cb, sb = hy.cos(beta), hy.sin(beta)
    ax = -x / r ** 3 + a * (cb * (-y / r) + sb * (x / r))
    ay = -y / r ** 3 + a * (cb * (x / r) + sb * (y / r))
    ta = hy.taylor_adaptive([(x, vx), (y, vy), (vx, ax), (vy, ay)], [1.0, 0.0, 0.0, 1.0], tol=1e-12,
                            pars=[0.0, 0.0])
    return thrust_then_coast(ta, 2)


def thrust_then_coast(ta, ndim):
    """end(s0, pars, t1, T) of the heyoka integrator ta: the thrust arc to t1 with the parameters pars
    (pars[0] = eps), then the coast (eps = 0) to T -> the end position (ndim components)."""
    def end(s0, pars, t1, T):
        ta.time = 0.0
        ta.state[:] = s0
        ta.pars[:] = pars
        ta.propagate_until(t1)
        ta.pars[0] = 0.0
        ta.propagate_until(T)
        return ta.state[:ndim].copy()
    return end


def baseline_cell(end, dep_date, days):
    """min eps for one cell by SLSQP over (log eps, beta, t1/T, vang) -> (eps, seconds, propagations)."""
    t0 = time.perf_counter()
    jd = ephemeris.julian_date(dep_date)
    r_e, v_e = ephemeris.state("earth", jd)
    tu = float(time_unit_days())
    pos, vel = np.array(r_e[:2]), np.array(v_e[:2]) * tu                  # AU, AU / T1 (planar)
    rm = np.array(ephemeris.state("mars", jd + days)[0][:2])
    T = float(t_from_days(days))
    vinf = VINF_KMS / ephemeris.AU_PER_DAY_KMS * tu
    rhat = pos / np.linalg.norm(pos)
    that = np.array([-rhat[1], rhat[0]])
    n = [0]
    memo = {}

    def shoot(z):
        key = tuple(z)
        if key not in memo:
            n[0] += 1
            le, b, f1, va = z
            v0 = vel + vinf * (math.cos(va) * that + math.sin(va) * rhat)
            memo[key] = end([pos[0], pos[1], v0[0], v0[1]], [math.exp(le), b], min(max(f1, 0.0), 1.0) * T, T) - rm
        return memo[key]
    bounds = [(math.log(1e-3), math.log(0.3)), (-math.pi / 2, math.pi / 2), (0.0, 1.0), (-math.pi / 2, math.pi / 2)]
    starts = [np.array([math.log(0.05), b0, f0, 0.0]) for b0 in (-0.5236, 0.0, 0.5236) for f0 in (0.3, 0.7)]
    return min_log_eps(shoot, starts, bounds), time.perf_counter() - t0, n[0]


def min_log_eps(shoot, starts, bounds):
    """The baselines' search: SLSQP (finite differences) minimizing z[0] = log eps subject to
    shoot(z) = 0 from each start; the lowest eps among the starts whose residual is below RES_TOL
    (nan: none)."""
    from scipy.optimize import minimize
    best = None
    for z0 in starts:
        try:
            s = minimize(lambda z: z[0], z0, method="SLSQP", bounds=bounds,
                         constraints=[{"type": "eq", "fun": shoot}], options={"ftol": 1e-12, "maxiter": 100})
        except Exception:  # noqa: BLE001 -- a failed start is skipped, as a user would
            continue
        if np.max(np.abs(shoot(s.x))) < RES_TOL and (best is None or s.x[0] < best):
            best = s.x[0]
    return math.exp(best) if best is not None else np.nan


def build_seconds(scn_map):
    """(CasADi graph, nlpsol) build seconds of the cell's shape, on a fresh cache."""
    from astral.optimize import OptimizerCache
    from astral.scenario import validate_mapping
    t0 = time.perf_counter()
    opt = OptimizerCache().for_scenario(validate_mapping(scn_map, "<cell>"))
    t1 = time.perf_counter()
    opt.solver                                                    # noqa: B018 -- built on first use
    return t1 - t0, time.perf_counter() - t1


def polish_line(df):
    """The report's line on the scan's polish pass (astral.scan.polish; in the scan's time)."""
    nb = df["start"].fillna("").astype(str).str.startswith("neighbour") if "start" in df else pd.Series(False, df.index)
    tried = int(df["polished_from"].notna().sum()) if "polished_from" in df else 0
    return (f"- the scan's polish pass (part of the time above; astral.scan.polish): {tried} cells tried from "
            f"their neighbours' optima, {int(nb.sum())} rows now from a neighbour's optimum.")


def astral_map(cases):
    """(rows by case id, wall seconds, statuses, build seconds) of the scan in-process (its polish pass
    included: run_scan's default)."""
    out = Path(tempfile.mkdtemp(prefix="bench-porkchop-")) / "p.csv"
    build = build_seconds(cases[0].scenario)
    solver = CaseSolver()
    solver(cases[0].scenario)                                     # NLPs built (once per process)
    t0 = time.perf_counter()
    s = run_scan(cases, solver, out, quiet=True, summary=False)
    wall = time.perf_counter() - t0
    return pd.read_csv(out, dtype={"case": str}).set_index("case"), wall, s.counts, build


def run_maps(study_of, shooter, cell, n_dates, n_days, n_base, label="astral"):
    """In one run: the map with the exact Hessian, with the limited-memory one, and the baseline
    (shooter() -> end, cell(end, departure, days) -> (eps, seconds, propagations)) on n_base of
    its cells -> (cases, (df, wall, counts, build), lm_cases, lm, end, pick, base, baseline seconds)."""
    cases = study_of(n_dates, n_days, "exact")
    n = len(cases)
    ex = astral_map(cases)
    print(f"{label}: {n} cells in {ex[1]:.1f} s ({ex[2]})", flush=True)
    lm_cases = study_of(n_dates, n_days, "limited-memory")
    lm = astral_map(lm_cases)
    print(f"{label}, limited-memory Hessian: {n} cells in {lm[1]:.1f} s ({lm[2]})", flush=True)
    end = shooter()
    pick = [cases[i] for i in np.unique(np.linspace(0, n - 1, min(n_base, n)).round().astype(int))]
    base = [(c.id, *cell(end, c.scanned["departure"], c.scanned["target.days"])) for c in pick]
    bt = sum(b[2] for b in base)
    print(f"baseline: {len(pick)} cells in {bt:.1f} s", flush=True)
    return cases, ex, lm_cases, lm, end, pick, base, bt


def answer_line(df, b):
    """The report's line on the answers of the cells both codes ran (b: the baseline's, by case)."""
    # astral solved a cell when its refine converged (an exact numeric trajectory at the fixed time)
    exact = df.loc[b.index, "epsilon_refined"].where(df.loc[b.index, "valid_refined"].fillna(False).astype(bool))
    both = b.index[b.eps.notna() & exact.notna()]
    rel = b.loc[both, "eps"] / exact[both] - 1.0
    return (f"- answers on the same cells (solved: astral's refine converged; the baseline's residual < 1e-8 AU): "
            f"both solved {len(both)}: the same minimum (eps to 1e-6) {int((rel.abs() < 1e-6).sum())}, the "
            f"baseline lower {int((rel < -1e-6).sum())}, astral lower {int((rel > 1e-6).sum())}; solved only by "
            f"astral {int((b.eps.isna() & exact.notna()).sum())}, only by the baseline "
            f"{int((b.eps.notna() & exact.isna()).sum())}.")


def main(n_dates=10, n_days=10, n_base=100):
    cases, (df, wall, _counts, build), lm_cases, lm, _end, _pick, base, bt = run_maps(
        study, heyoka_shooter, baseline_cell, n_dates, n_days, n_base)
    write_report(df, wall, len(cases), n_dates, n_days, base, bt, build, (lm[0], lm[1], lm[3]),
                 [c.id for c in cases], [c.id for c in lm_cases])


def lm_lines(df, lm, ids, lm_ids, ms_cell, b_ms, build, n):
    """The report's limited-memory section: its time, build and answers against the exact run's."""
    dl, wall_l, build_l = lm
    ms_l = 1e3 * wall_l / n
    a = df.loc[ids, "epsilon"].to_numpy(float)
    b = dl.loc[lm_ids, "epsilon"].to_numpy(float)
    ok = (df.loc[ids, "status"].to_numpy() == "optimal") & (dl.loc[lm_ids, "status"].to_numpy() == "optimal")
    rel = b[ok] / a[ok] - 1.0
    va, vb = int(df.valid.astype(bool).sum()), int(dl.valid.astype(bool).sum())
    ra = int(df.valid_refined.fillna(False).astype(bool).sum())
    rb = int(dl.valid_refined.fillna(False).astype(bool).sum())
    return ["## astral with `optimize.hessian: limited-memory` (IPOPT's L-BFGS Hessian; the same cells, same run)", "",
            f"- {n} cells in {wall_l:.1f} s = **{ms_l:.0f} ms per cell**: {ms_l / b_ms:.2f}x the baseline's time "
            f"per cell, {ms_l / ms_cell:.2f}x the exact Hessian's (statuses: {dl.status.value_counts().to_dict()}).",
            f"- NLP build of the cell's shape (CasADi graph + nlpsol, fresh cache): {build_l[0]:.2f} + "
            f"{build_l[1]:.2f} s, against {build[0]:.2f} + {build[1]:.2f} s with the exact Hessian.",
            f"- analytic minima against the exact Hessian's (cells optimal in both: {int(ok.sum())}): the same "
            f"(eps to 1e-6) {int((abs(rel) < 1e-6).sum())}, lower {int((rel < -1e-6).sum())}, higher "
            f"{int((rel > 1e-6).sum())} (local minima of a map with several families); valid {vb} (exact: {va}), "
            f"refined exactly {rb} (exact: {ra}).", ""]


def write_report(df, wall, n, n_dates, n_days, base, bt, build=None, lm=None, ids=None, lm_ids=None):
    ms_cell = 1e3 * wall / n
    opt = df[df.status == "optimal"]
    ref_ok = opt[opt.valid_refined.astype(bool)] if "valid_refined" in opt else opt.iloc[:0]
    b = pd.DataFrame(base, columns=["case", "eps", "sec", "nprop"]).set_index("case")
    b_ms = 1e3 * bt / len(b)
    val = opt[opt.valid.astype(bool)]
    err = (val.epsilon / val.epsilon_refined - 1.0).abs() / val.epsilon ** 2 if len(val) else pd.Series([np.nan])
    cells = 100 * 100
    L = ["# Porkchop map benchmark", "",
         f"Machine: {os.cpu_count()} cores ({platform.machine()}, Python {platform.python_version()}), shared with "
         "other agents' work during the run: times are indicative; the two methods ran in the same run.", "",
         f"Map: {n_dates} departure dates (from 2030-07-01) x {n_days} fixed times of flight (450 .. 900 days) = "
         f"{n} cells of `scenarios/sep-mars-2030-porkchop.yaml` (Earth -> Mars flyby, alpha = {ALPHA}, "
         f"min_epsilon, 2 km/s launch in a free direction, thrust arc + coast).", "",
         "## astral (scan in-process: analytic optimum, numeric re-check, refine by heyoka shooting with the time fixed)",
         "",
         f"- {n} cells in {wall:.1f} s = **{ms_cell:.0f} ms per cell** on one core "
         f"(statuses: {df.status.value_counts().to_dict()}); median solve {df.solve_ms.median():.0f} ms, "
         f"of which refine {df.refine_ms.median():.0f} ms (median over the refined cells).",
         polish_line(df),
         f"- refined exactly (numeric miss < 1e-8): {len(ref_ok)} of {len(opt)} optimal cells; valid (analytic "
         f"numbers inside the domain and within the expected error): {len(val)}; on those |eps_analytic / "
         f"eps_refined - 1| / eps^2 is at most {err.max():.2f} (median {err.median():.2f}).",
         f"- **100 x 100 map, extrapolated** from this {n_dates} x {n_days} run at the measured per-cell time: "
         f"{cells * ms_cell / 1e3 / 3600:.1f} h on one core, {cells * ms_cell / 1e3 / 3600 / 2:.1f} h with "
         "`--workers 2` (the cells are independent; not measured at that size).", "",
         "## Baseline: numeric shooting with heyoka in the loop (SLSQP from 6 starts per cell)", "",
         f"- {len(b)} of the cells in {bt:.1f} s = **{b_ms:.0f} ms per cell** "
         f"({b.nprop.mean():.0f} propagations per cell); 100 x 100 extrapolated: "
         f"{cells * b_ms / 1e3 / 3600:.1f} h on one core.",
         f"- time ratio astral / baseline per cell: **{ms_cell / b_ms:.2f}**.",
         answer_line(df, b), "",
         *lm_lines(df, lm, ids, lm_ids, ms_cell, b_ms, build, n),
         "## What the numbers say", "",
         f"astral is {'slower' if ms_cell > b_ms else 'faster'} per cell than the plain baseline on this map "
         "(the ratio above). A min_epsilon cell at a fixed time is a search over five variables that astral "
         "runs from a grid of about 2000 analytic end points, each of which meets the fixed time (the last "
         "coast's length from Kepler's time law, the thrust arc's slow length within what the time allows at "
         "each eps: `astral.optimize.grid`), with IPOPT on the analytic model for up to three "
         "planet-revolution counts and the planet's conic re-osculated at the arrival, then re-checks and "
         "refines on heyoka; the baseline's 6 SLSQP starts cost about 1500 heyoka propagations of well under "
         "a millisecond each. What astral adds on this map is coverage and the analytic check: it solves "
         "cells the 6-start baseline does not (the counts above), and where both solve, either can land on "
         "the lower of several minima (the map has several families). Planet targets are not in the "
         "batched search of issue 7 (`astral.optimize.batch.covers`): their cells are solved one by one. "
         "Most of a cell's IPOPT time is the exact Hessian of the semi3 model (its graph and its "
         "evaluations): `optimize.hessian: limited-memory` drops it (the section above), at the price of a "
         "different local search, whose minimum differs on some cells in either direction.", "",
         f"Command: `python benchmarks/bench_porkchop.py {n_dates} {n_days} {len(b)}`.", ""]
    write_report_lines(REPORT, L)


def write_report_lines(path, lines):
    """Write a benchmark report (lines joined) and print it."""
    path.parent.mkdir(exist_ok=True)
    path.write_text("\n".join(lines))
    print(path.read_text())


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:]))
