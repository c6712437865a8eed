"""Benchmark (not a test): the porkchop map of bench_porkchop.py against Mars' real, inclined
position (target.planar: false, thrust.frame: orbit: the 3-D NLP with the thrust arc's and the
launch's elevations free, the exact 3-D re-check and the 3-D refine), against the same map by
numeric shooting in 3-D with heyoka in the loop, written the way a user without astral would, in
one run; and the cost of one exact 3-D end state (the refine's unit of work) with and without
heyoka's dense output. Writes benchmarks/reports/porkchop-3d.md.

Baseline, plainly: Cartesian two-body + thrust eps r^-alpha in the osculating orbit's frame (the
angle beta from the transverse direction toward radial, the elevation gamma toward the angular
momentum), a thrust arc of duration t1 then a coast to the fixed time T (heyoka.taylor_adaptive,
tol 1e-12, compiled once, eps, beta and gamma as parameters); Earth's state at departure plus the
2 km/s launch at the in-plane angle vang and the elevation vdec (Earth's orbit frame), Mars'
position at departure + T (the same ephemeris astral uses, inclination included); scipy SLSQP
(finite differences) minimizes log eps over (log eps, beta, gamma, t1/T, vang, vdec) subject to
the three position equations, from 6 starts (beta -30, 0, 30 deg x t1/T 0.3, 0.7; gamma, vang,
vdec 0; eps 0.05); the best converged start (residual < 1e-8 AU) is the cell's answer.

    python benchmarks/bench_porkchop3d.py [N_DATES] [N_DAYS] [N_BASELINE] [N_SCIPY]
"""
import math
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from astral import ephemeris
from astral.constants import t_from_days, time_unit_days

from bench_porkchop import (ALPHA, VINF_KMS, answer_line, lm_lines, min_log_eps, polish_line, run_maps, study, thrust_then_coast,
                            write_report_lines)

REPORT = Path(__file__).resolve().parent / "reports" / "porkchop-3d.md"


def study3d(n_dates, n_days, hessian="exact"):
    return study(n_dates, n_days, hessian, sections={"target": {"planar": False}, "thrust": {"frame": "orbit"}})


def heyoka_shooter3d():
    """end(launch state (6,), [eps, beta, gamma], t1, T) -> end position (3,), one compiled integrator."""
    import heyoka as hy
    x, y, z, vx, vy, vz = hy.make_vars("x", "y", "z", "vx", "vy", "vz")
    eps, beta, gam = hy.par[0], hy.par[1], hy.par[2]
    r = hy.sqrt(x * x + y * y + z * z)
    hx, hy_, hz = y * vz - z * vy, z * vx - x * vz, x * vy - y * vx          # h = r x v
    h = hy.sqrt(hx * hx + hy_ * hy_ + hz * hz)
    rx, ry, rz = x / r, y / r, z / r
    nx, ny, nz = hx / h, hy_ / h, hz / h
    tx, ty, tz = ny * rz - nz * ry, nz * rx - nx * rz, nx * ry - ny * rx     # t = h_hat x r_hat
    a = eps * r ** (-ALPHA)
    cg, sg, cb, sb = hy.cos(gam), hy.sin(gam), hy.cos(beta), hy.sin(beta)
    acc = [a * (cg * (cb * t + sb * q) + sg * n) for t, q, n in ((tx, rx, nx), (ty, ry, ny), (tz, rz, nz))]
    g = [-c / r ** 3 for c in (x, y, z)]
    ta = hy.taylor_adaptive([(x, vx), (y, vy), (z, vz), (vx, g[0] + acc[0]), (vy, g[1] + acc[1]),
                             (vz, g[2] + acc[2])], [1.0, 0.0, 0.0, 0.0, 1.0, 0.0], tol=1e-12, pars=[0.0] * 3)
    return thrust_then_coast(ta, 3)


def baseline_cell3d(end, dep_date, days):
    """min eps for one cell by SLSQP over (log eps, beta, gamma, t1/T, vang, vdec) -> (eps, s, propagations)."""
    t0 = time.perf_counter()
    jd = ephemeris.julian_date(dep_date)
    r_e, v_e = ephemeris.state("earth", jd)
    tu = float(time_unit_days())
    pos, vel = np.array(r_e), np.array(v_e) * tu                        # AU, AU / T1
    rm = np.array(ephemeris.state("mars", jd + days)[0])
    T = float(t_from_days(days))
    vinf = VINF_KMS / ephemeris.AU_PER_DAY_KMS * tu
    rhat = pos / np.linalg.norm(pos)
    nhat = np.cross(pos, vel) / np.linalg.norm(np.cross(pos, vel))
    that = np.cross(nhat, rhat)
    n = [0]
    memo = {}

    def shoot(zz):
        key = tuple(zz)
        if key not in memo:
            n[0] += 1
            le, b, gm, f1, va, vd = zz
            v0 = vel + vinf * (math.cos(vd) * (math.cos(va) * that + math.sin(va) * rhat) + math.sin(vd) * nhat)
            memo[key] = end(np.concatenate([pos, v0]), [math.exp(le), b, gm], min(max(f1, 0.0), 1.0) * T, T) - rm
        return memo[key]
    half = math.pi / 2
    bounds = [(math.log(1e-3), math.log(0.3)), (-half, half), (-half, half), (0.0, 1.0), (-half, half), (-half, half)]
    starts = [np.array([math.log(0.05), b0, 0.0, f0, 0.0, 0.0]) for b0 in (-0.5236, 0.0, 0.5236) for f0 in (0.3, 0.7)]
    return min_log_eps(shoot, starts, bounds), time.perf_counter() - t0, n[0]


def end_state_cost(reps=200):
    """ms of one exact 3-D end state of a Mars-flyby-like problem (thrust ~1 revolution in the
    orbit frame, then a coast) as astral's refine runs it, and of the same two heyoka segments
    with dense output (as every one was built before: the segment's c_output)."""
    from astral.core.elements import state_from_elements
    from astral.problem import Arc, Direction, Problem, State
    from astral.propagate import end_state_3d
    from astral.propagate.cartesian import initial_state
    from astral.propagate.taylor_time import power_law_segment
    from astral.settings import DEFAULT
    u, du, k = (float(v) for v in state_from_elements(1.0, 0.02, 0.0))
    d = Direction.from_angles(-55.0, -1.4, "orbit")
    pr = Problem(alpha=ALPHA, eps=0.038, arcs=(Arc(6.1, d), Arc(1.0, None)), initial=State(u, du, k, 0.0), phi_end=7.1)
    end_state_3d(pr)
    t = time.perf_counter()
    for _ in range(reps):
        e = end_state_3d(pr)
    t_end = (time.perf_counter() - t) / reps
    seg = power_law_segment(ALPHA, 0.038)
    y0 = initial_state(u, du, k, 0.0, 0.0, 0.0, 1.0)
    cost = {}
    for dense in (False, True):
        t = time.perf_counter()
        for _ in range(reps):
            a = seg(d, y0, 0.0, None, 6.1, DEFAULT, None, dense=dense)
            seg(None, a.ye, a.te, None, 7.1, DEFAULT, None, dense=dense)
        cost[dense] = (time.perf_counter() - t) / reps
    es = end_state_3d(pr, integrator="scipy")
    t = time.perf_counter()
    for _ in range(max(1, reps // 20)):
        end_state_3d(pr, integrator="scipy")
    t_scipy = (time.perf_counter() - t) / max(1, reps // 20)
    dr = float(np.linalg.norm(es.r - e.r))
    return 1e3 * t_end, 1e3 * cost[False], 1e3 * cost[True], e.status, 1e3 * t_scipy, dr


def scipy_shooter3d():
    """The 3-D baseline's end(...) on scipy's DOP853 (rtol = atol = 1e-12, a Python right-hand side,
    the same equations as heyoka_shooter3d): the user's other numeric choice."""
    from scipy.integrate import solve_ivp

    def rhs(_t, y, e, b, gm):
        r = y[:3]
        rn = np.linalg.norm(r)
        h = np.cross(r, y[3:])
        nh, rh = h / np.linalg.norm(h), r / rn
        a = e * rn ** (-ALPHA) * (math.cos(gm) * (math.cos(b) * np.cross(nh, rh) + math.sin(b) * rh) + math.sin(gm) * nh)
        return np.concatenate([y[3:], -r / rn ** 3 + a])

    def end(s0, pars, t1, T):
        y = np.asarray(s0, float)
        if t1 > 0:
            y = solve_ivp(rhs, (0.0, t1), y, method="DOP853", rtol=1e-12, atol=1e-12, args=tuple(pars)).y[:, -1]
        if T > t1:
            y = solve_ivp(rhs, (t1, T), y, method="DOP853", rtol=1e-12, atol=1e-12, args=(0.0, 0.0, 0.0)).y[:, -1]
        return y[:3].copy()
    return end


def reconcile(cases, df, end, n_max=10):
    """astral's refined answers flown through the baseline's own integrator and constraints: the
    cells' refines are re-run with the exact 3-D judge's calls recorded (astral.propagate.end_state_3d),
    the refined trajectory's launch state, thrust direction, eps and arc times are read off its
    judge Problem (departure frame -> ecliptic by the departure longitude), and the baseline's
    end(...) flies them to the fixed time -> per cell (|baseline end - Mars(jd + T)| AU,
    |baseline end - astral's x/y/z_end_au| AU, launch excess speed km/s, baseline eps / astral eps)."""
    import astral.propagate as AP
    from astral.optimize import CaseSolver
    from astral.propagate.cartesian import initial_state
    from astral.propagate.exact3d import trajectory_3d
    rec, inner = [], AP.end_state_3d

    def recording(problem, *a, **k):
        e = inner(problem, *a, **k)
        rec.append((problem, e))
        return e
    out = []
    ok = [c for c in cases if bool(df.loc[c.id].get("valid_refined", False))][:n_max]
    tu = float(time_unit_days())
    AP.end_state_3d = recording
    try:
        for c in ok:
            rec.clear()
            row = CaseSolver()(c.scenario)
            xyz = np.array([row["x_end_au"], row["y_end_au"], row["z_end_au"]])
            r0 = float(row["r0_au"])
            pr, e = min(rec, key=lambda pe: abs(np.linalg.norm(pe[1].r) * r0 - np.linalg.norm(xyz))
                        if pe[1].status == "ok" else np.inf)
            # astral's departure frame (orbit thrust frame): Earth's own orbit plane at departure, x along
            # its radius vector, z along r x v -- written here from the ephemeris, as the baseline's
            re_, ve_ = (np.asarray(a, float) for a in ephemeris.state("earth", ephemeris.julian_date(c.scanned["departure"])))
            ex, ez = re_ / np.linalg.norm(re_), np.cross(re_, ve_) / np.linalg.norm(np.cross(re_, ve_))
            R = np.array([ex, np.cross(ez, ex), ez]).T                    # departure frame -> ecliptic
            y0 = initial_state(pr.initial.u, pr.initial.du, pr.initial.k, pr.initial.psi, pr.initial.dpsi)
            t_unit = r0 ** 1.5 / 1.0                                 # T1(r0) in T1(1 AU)
            s0 = np.concatenate([R @ y0[:3] * r0, R @ y0[3:6] / math.sqrt(r0)])
            d = pr.arcs[0].direction
            t1 = float(trajectory_3d(pr, np.array([pr.arc_bounds[1]])).t[-1]) * t_unit
            T = float(e.t) * t_unit
            eps_b = pr.eps * r0 ** (ALPHA - 2.0)                     # eps r^-alpha in 1 AU units
            rb = end(s0, [eps_b, math.atan2(d.zeta, d.eta), math.asin(d.xi)], t1, T)
            jd = ephemeris.julian_date(c.scanned["departure"]) + c.scanned["target.days"]
            _re, ve = ephemeris.state("earth", ephemeris.julian_date(c.scanned["departure"]))
            vinf = np.linalg.norm(s0[3:] - np.array(ve) * tu) / tu * ephemeris.AU_PER_DAY_KMS
            out.append((float(np.linalg.norm(rb - ephemeris.state("mars", jd)[0])), float(np.linalg.norm(rb - xyz)),
                        float(vinf), float(eps_b / row["epsilon_refined"]), float(T / t_from_days(c.scanned["target.days"]))))
    finally:
        AP.end_state_3d = inner
    return out


def main(n_dates=10, n_days=10, n_base=100, n_scipy=2):
    t_end, seg_plain, seg_dense, st, t_scipy, dr_scipy = end_state_cost()
    print(f"end state {t_end:.3f} ms (DOP853 {t_scipy:.1f} ms); segments {seg_plain:.3f} ms, with dense output "
          f"{seg_dense:.3f} ms ({st})")
    cases, (df, wall, counts, build), lm_cases, lm, end, pick, base, bt = run_maps(
        study3d, heyoka_shooter3d, baseline_cell3d, n_dates, n_days, n_base, "astral 3-D")
    n = len(cases)
    sp = [pick[i] for i in np.unique(np.linspace(0, len(pick) - 1, min(n_scipy, len(pick))).round().astype(int))]
    send = scipy_shooter3d()
    sres = [(c.id, *baseline_cell3d(send, c.scanned["departure"], c.scanned["target.days"])) for c in sp]
    s_ms = 1e3 * sum(x[2] for x in sres) / len(sres)
    bmap = {x[0]: x[1] for x in base}
    s_agree = max((abs(x[1] / bmap[x[0]] - 1.0) for x in sres if np.isfinite(x[1]) and np.isfinite(bmap[x[0]])),
                  default=float("nan"))
    print(f"baseline on DOP853: {len(sp)} cells, {s_ms:.0f} ms per cell", flush=True)
    rc = np.array(reconcile(pick, df, end))
    ms_cell = 1e3 * wall / n
    b = pd.DataFrame(base, columns=["case", "eps", "sec", "nprop"]).set_index("case")
    b_ms = 1e3 * bt / len(b)
    opt = df[df.status == "optimal"]
    ref_ok = opt[opt.valid_refined.fillna(False).astype(bool)]
    parts = {k: float(df[k].fillna(0).sum()) / 1e3 for k in ("solve_ms", "nlp_solve_ms", "refine_ms")}
    cells = 100 * 100
    L = ["# Porkchop map benchmark in 3-D (Mars' real, inclined position)", "",
         f"Machine: {os.cpu_count()} cores ({platform.machine()}, Python {platform.python_version()}), shared with "
         "other work during the run: times are indicative; everything below ran in the same run.", "",
         f"Map: {n_dates} departure dates (from 2030-07-01) x {n_days} fixed times of flight (450 .. 900 days) = "
         f"{n} cells of `scenarios/sep-mars-2030-porkchop.yaml` with `target.planar: false` and `thrust.frame: "
         "orbit` (min_epsilon; the 3-D NLP frees the thrust arc's and the launch's elevations).", "",
         "## One exact 3-D end state (the refine's and the re-check's unit of work)", "",
         f"- `astral.propagate.end_state_3d` of a thrust arc of ~1 revolution (orbit frame) and a coast: "
         f"**{t_end:.3f} ms** ({st}).",
         f"- its two heyoka segments alone: {seg_plain:.3f} ms; with heyoka's dense output (`c_output`, which "
         f"every segment built before commit 5714b52, an end state included): {seg_dense:.3f} ms, "
         f"**{seg_dense / seg_plain:.1f}x**. The trajectory judge still builds it where an arc has output "
         "points inside it.",
         f"- the same end state on scipy's DOP853 (the second opinion, Python right-hand side): {t_scipy:.1f} ms "
         f"({t_scipy / t_end:.0f}x heyoka's); the two ends agree to {dr_scipy:.1e} r0.", "",
         "## astral (scan in-process: 3-D analytic optimum, exact 3-D re-check, 3-D refine by heyoka shooting)", "",
         f"- {n} cells in {wall:.1f} s = **{ms_cell:.0f} ms per cell** on one core (statuses: {counts}); of the "
         f"{parts['solve_ms']:.1f} s of solve time, IPOPT {parts['nlp_solve_ms']:.1f} s, refine "
         f"{parts['refine_ms']:.1f} s.",
         polish_line(df),
         f"- refined exactly (3-D numeric miss < 1e-8 AU from the real Mars): {len(ref_ok)} of {len(opt)} optimal "
         f"cells; valid: {int(opt.valid.astype(bool).sum())}.",
         *[f"- cell {i} ({r['departure']}, {r['target.days']} d): {r['status']}: {r['message']}"
           for i, r in df[df.status != "optimal"].iterrows()],
         f"- **100 x 100 map, extrapolated** at the measured per-cell time: {cells * ms_cell / 1e3 / 3600:.1f} h "
         f"on one core, {cells * ms_cell / 1e3 / 3600 / 2:.1f} h with `--workers 2` (not measured at that size).", "",
         "## Baseline: numeric shooting in 3-D with heyoka in the loop (SLSQP from 6 starts per cell)", "",
         f"- {len(b)} of the cells in {bt:.1f} s = **{b_ms:.0f} ms per cell** ({b.nprop.mean():.0f} propagations "
         f"per cell); 100 x 100 extrapolated: {cells * b_ms / 1e3 / 3600:.1f} h on one core.",
         f"- time ratio astral / baseline per cell: **{ms_cell / b_ms:.2f}**.",
         f"- the same baseline with scipy's DOP853 in the loop (rtol = atol = 1e-12, Python right-hand side) on "
         f"{len(sres)} of the cells: **{s_ms:.0f} ms per cell**, astral / it: **{ms_cell / s_ms:.3g}** (astral {s_ms / ms_cell:.3g}x faster; its minima "
         + (f"against the heyoka baseline's where both solve: {s_agree:.1e} relative in eps)." if np.isfinite(s_agree)
            else "and the heyoka baseline's: neither solved both of these cells, the integrators agree above)."),
         answer_line(df, b), "",
         f"- astral's refined answers flown through the baseline's own integrator and constraints ({len(rc)} "
         "cells: the refined trajectory's launch state, thrust direction, eps and arc times read off its exact "
         f"judge's Problem): Mars reached to {rc[:, 0].max():.1e} AU (astral's own end to {rc[:, 1].max():.1e} AU), "
         f"eps the same (ratio {rc[:, 3].min():.12g} .. {rc[:, 3].max():.12g}), the flight time "
         f"{rc[:, 4].min():.12g} .. {rc[:, 4].max():.12g} of the cell's; the launch excess speed against the "
         f"baseline's (erfa's) Earth velocity {rc[:, 2].min():.9f} .. {rc[:, 2].max():.9f} km/s (astral departs "
         "from Earth's real state, in its own orbit plane, in the orbit thrust frame: commit 7a68143; from its "
         "ecliptic projection before, 1.997 .. 2.002 km/s here). The two codes pose the same problem.", "",
         *lm_lines(df, (lm[0], lm[1], lm[3]), [c.id for c in cases], [c.id for c in lm_cases], ms_cell, b_ms, build, n),
         "## What the numbers say", "",
         f"astral is {'slower' if ms_cell > b_ms else 'faster'} per cell than the plain 3-D baseline (the ratio "
         "above): most of a cell is IPOPT on the 3-D semi3 model (the split above); the refine's exact 3-D end "
         "states are now a small part. What astral adds is coverage (the cells only it solves) and the "
         "analytic check of each cell; where both solve, either code can land on the lower of several minima "
         "(the counts above). `optimize.hessian: limited-memory` cuts the map's time (the ratio in the "
         "section above) at the price of a different local search (the section above).", "",
         f"Command: `python benchmarks/bench_porkchop3d.py {n_dates} {n_days} {len(b)} {len(sres)}`.", ""]
    write_report_lines(REPORT, L)


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:]))
