"""Benchmark (not a test): the Mars flyby launch window (scenarios/sep-mars-2030.yaml, refine on)
solved by astral against the same problem solved by numeric shooting with heyoka in the loop from
the same grid guess, in one run.  Writes benchmarks/reports/window.md.

astral: `CaseSolver.solve_many` one departure date at a time after the NLP is built (the
marginal cost of a date): grid guess, the analytic (semi3) NLP, the numeric re-check, the refine
(heyoka shooting against the real ephemeris).  The exact answer is the refined row.

Baseline, written the way a user without astral would: the planar equations of motion in time
(r, theta, v_r, v_t; thrust eps r^-alpha at the angle beta from the transverse direction), one
compiled heyoka integrator (tol 1e-12) reused for every propagation, the thrust arc ended by an
event at the polar angle theta0 + 2 pi revs, the coast (fixed 0.2 revs, as in the scenario) by a
second event; scipy SLSQP minimizes the arrival time subject to the Cartesian position match with
Mars (the same ephemeris, ecliptic-projected as the scenario is planar), bounds as the scenario's,
finite-difference gradients, after a least-squares step onto the match (trf).  Its starts are astral's grid guess for the date (the grid point the
planet path starts from, see grid_starts), converted to the
physical variables (angle, revs, vinf km/s, vinf angle).

    python benchmarks/bench_window.py [N_DATES] [N_DOP853]

N_DOP853 dates (default 1, spread over the window) are also solved by the same shooting with
scipy's DOP853 in the loop (Dop853Shooting), from the same starts.
"""
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

from astral import ephemeris
from astral.constants import speed_unit_m_s, time_unit_days
from astral.optimize import CaseSolver, OptimizerCache
from astral.optimize.options import N_TRY
from astral.scan import expand_cases
from astral.scenario import validate_mapping

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "sep-mars-2030.yaml"


KEYS = ("beta0", "len0", "vinf", "vang", "len1")


def grid_starts(solver, scn, n_try):
    """astral's grid starts of a date, the planet path's rule (grid points within 0.05 of the least
    violation; per revolution count of the planet, the lowest-objective and the closest point;
    the n_try counts of lowest objective): physical (beta rad, thrust revs, vinf km/s, vang rad,
    coast revs) starts and bounds."""
    opt = solver.cache.for_scenario(scn)
    val, bounds = opt.case_values(scn)
    X, obj, viol, Ns = opt.grid(val, bounds, with_n=True)
    near = viol <= np.min(viol) + 0.05
    cands = []
    for N in np.unique(Ns[near]):
        j = np.nonzero(near & (Ns == N))[0]
        jo, jv = j[np.argmin(obj[j])], j[np.argmin(viol[j])]
        cands.append((float(obj[jo]), [X[jo]] + ([X[jv]] if jv != jo else [])))
    cands.sort(key=lambda c: c[0])
    scale = {"beta0": 1.0, "len0": 1.0 / (val["eps"] * 2 * math.pi), "vinf": val["V_kms"], "vang": 1.0,
             "len1": 1.0 / (2 * math.pi)}
    phys = lambda x: np.array([opt.values(x, val)[k] * scale[k] for k in KEYS])
    starts = [phys(x) for _o, xs in cands[:n_try] for x in xs]
    return starts, [(bounds[k][0] * scale[k], bounds[k][1] * scale[k]) for k in KEYS]


class HeyokaShooting:
    """The baseline: heyoka + SLSQP shooting for a planar Earth -> Mars flyby, min time."""

    def __init__(self, alpha, eps):
        import heyoka as hy
        r, th, vr, vt = hy.make_vars("r", "th", "vr", "vt")
        beta, on, th_stop = hy.par[0], hy.par[1], hy.par[2]
        a = on * eps * r ** (-alpha)
        sys_ = [(r, vr), (th, vt / r), (vr, vt * vt / r - 1.0 / (r * r) + a * hy.sin(beta)),
                (vt, -vr * vt / r + a * hy.cos(beta))]
        self.ta = hy.taylor_adaptive(sys_, [1.0, 0.0, 0.0, 1.0], tol=1e-12, pars=[0.0, 1.0, 1.0],
                                     t_events=[hy.t_event(th - th_stop)])
        self.n_prop = 0
        self.time_limit = hy.taylor_outcome.time_limit

    def end(self, x, start, t_stop=1e4):
        """(t, x, y) at the end of thrust + coast for x = (beta, revs, vinf_kms, vang, coast revs)."""
        beta, revs, vinf, vang, coast = x
        r0, th0, vr0, vt0, V = start
        ta = self.ta
        ta.time = 0.0
        ta.state[:] = [r0, th0, vr0 + vinf / V * math.sin(vang), vt0 + vinf / V * math.cos(vang)]
        ta.pars[:] = [beta, 1.0, th0 + 2 * math.pi * revs]
        ok = ta.propagate_until(t_stop)[0] != self.time_limit
        ta.pars[1], ta.pars[2] = 0.0, th0 + 2 * math.pi * (revs + coast)
        ok = ok and ta.propagate_until(t_stop)[0] != self.time_limit
        self.n_prop += 1
        if not ok:                                 # not there within t_stop (e.g. an escape)
            return None
        r, th = ta.state[0], ta.state[1]
        return ta.time, r * math.cos(th), r * math.sin(th)

    def solve(self, starts, bounds, jd_dep, tmax_days, r0_au=1.0):
        """From each start in turn: least squares onto the position match (trf, bounds), then SLSQP
        on the arrival time with the match as equalities and t <= max_days -> the best converged
        (t_days, miss, result)."""
        from scipy.optimize import least_squares, minimize
        rE = ephemeris.state("earth", jd_dep)
        x, y = rE[0][0] / r0_au, rE[0][1] / r0_au
        h = 0.25                                   # velocity: central difference of the ephemeris
        v = (ephemeris.state("earth", jd_dep + h)[0] - ephemeris.state("earth", jd_dep - h)[0]) / (2 * h)
        V = speed_unit_m_s(r0_au) / 1e3            # km/s: sqrt(mu_sun / r0)
        vx, vy = v[0] * ephemeris.AU_PER_DAY_KMS / V, v[1] * ephemeris.AU_PER_DAY_KMS / V
        r = math.hypot(x, y)
        start = (r, math.atan2(y, x), (x * vx + y * vy) / r, (x * vy - y * vx) / r, V)
        day = time_unit_days(r0_au)
        memo = {}

        def ev(z):
            k = tuple(z)
            if k not in memo:
                e = self.end(z, start, 2 * tmax_days / day)
                if e is None:
                    memo[k] = (2 * tmax_days / day, np.array([10.0, 10.0]))
                else:
                    t, xs, ys = e
                    pm = ephemeris.state("mars", jd_dep + t * day)[0]
                    memo[k] = (t, np.array([xs - pm[0] / r0_au, ys - pm[1] / r0_au]))
            return memo[k]
        best = None
        lo, hi = np.array(bounds).T
        for x0 in starts:
            x0 = least_squares(lambda z: ev(z)[1], np.clip(x0, lo, hi), bounds=(lo, hi), method="trf",
                               xtol=1e-12, ftol=1e-12, max_nfev=200).x
            res = minimize(lambda z: ev(z)[0], x0, method="SLSQP", bounds=bounds,
                           constraints=[{"type": "eq", "fun": lambda z: ev(z)[1]},
                                        {"type": "ineq", "fun": lambda z: tmax_days / day - ev(z)[0]}],
                           options={"ftol": 1e-12, "maxiter": 200})
            t, miss = ev(res.x)
            rec = (not (res.success and np.linalg.norm(miss) < 1e-8), float(t * day), float(np.linalg.norm(miss)), res)
            if best is None or rec[:2] < best[:2]:
                best = rec
        return best[1:]


class Dop853Shooting(HeyokaShooting):
    """The same shooting with scipy's DOP853 (rtol = atol = 1e-12, Python right-hand side) in
    place of heyoka: the user's other plain choice."""

    def __init__(self, alpha, eps):
        self.alpha, self.eps, self.n_prop = alpha, eps, 0

    def end(self, x, start, t_stop=1e4):
        from scipy.integrate import solve_ivp
        beta, revs, vinf, vang, coast = x
        r0, th0, vr0, vt0, V = start
        sb, cb, al, ep = math.sin(beta), math.cos(beta), self.alpha, self.eps
        self.n_prop += 1
        y = [r0, th0, vr0 + vinf / V * math.sin(vang), vt0 + vinf / V * math.cos(vang)]
        t0 = 0.0
        for on, th_stop in ((1.0, th0 + 2 * math.pi * revs), (0.0, th0 + 2 * math.pi * (revs + coast))):
            def rhs(t, z, on=on):
                r, _th, vr, vt = z
                a = on * ep * r ** (-al)
                return [vr, vt / r, vt * vt / r - 1.0 / (r * r) + a * sb, -vr * vt / r + a * cb]

            def hit(t, z, th_stop=th_stop):
                return z[1] - th_stop
            hit.terminal = True
            sol = solve_ivp(rhs, (t0, t_stop), y, method="DOP853", rtol=1e-12, atol=1e-12, events=hit)
            if sol.status != 1:
                return None
            t0, y = float(sol.t_events[0][0]), sol.y_events[0][0]
        return t0, y[0] * math.cos(y[1]), y[0] * math.sin(y[1])


def build_times(cache, scn):
    """(model, IPOPT solver, the starts' linear screen) build seconds of scn's shape in cache."""
    t = time.perf_counter()
    opt = cache.for_scenario(scn)
    t_model = time.perf_counter() - t
    opt.solver                                   # the IPOPT solver (its derivatives), built on first use
    t_solver = time.perf_counter() - t - t_model
    screen = opt._pre()                          # the starts' linear screen (planet._solve_body), its own NLP
    t = time.perf_counter()
    if screen is not None:
        screen.solver
    return t_model, t_solver, time.perf_counter() - t


def main(n_dates=19, n_dop=1):
    import yaml
    raw = yaml.safe_load(SCENARIO.read_text())
    cases = expand_cases(raw)
    step = max(1, len(cases) // n_dates)
    cases = cases[::step][:n_dates]
    scns = [validate_mapping(c.scenario, str(SCENARIO)) for c in cases]
    solver = CaseSolver()
    # the build in this process, then the same shape built again in a fresh cache: its build
    # without the process's one-time parts (the table lookups' SX functions, analytic.semi._symbolic)
    t_build = (build_times(solver.cache, scns[0]), build_times(OptimizerCache(), scns[0]))
    alpha, eps = raw["model"]["alpha"], raw["model"]["epsilon"]
    base = HeyokaShooting(alpha, eps)
    rows = []
    for c, scn in zip(cases, scns):
        t = time.perf_counter()
        row = solver.solve_many([scn])[0]
        ta = time.perf_counter() - t
        starts, bounds = grid_starts(solver, scn, N_TRY)
        jd = ephemeris.julian_date(c.scanned["departure"])
        n0 = base.n_prop
        t = time.perf_counter()
        tb_days, miss_b, res = base.solve(starts, bounds, jd, raw["target"]["max_days"])
        tb = time.perf_counter() - t
        rows.append(dict(date=c.scanned["departure"], astral_s=ta, t_ref=row.get("t_days_refined"),
                         status=row.get("status"), miss_ref=row.get("miss_numeric_refined"), base_s=tb, t_base=tb_days, miss_base=miss_b,
                         base_ok=bool(res.success) and miss_b < 1e-8, n_prop=base.n_prop - n0))
        print(rows[-1], file=sys.stderr)
    # scipy in the loop on n_dop dates spread over the window (it is slow), the same starts
    dop, pick = Dop853Shooting(alpha, eps), np.unique(np.linspace(0, len(cases) - 1, n_dop + 2)[1:-1].round().astype(int))
    for i in pick:
        starts, bounds = grid_starts(solver, scns[i], N_TRY)
        t = time.perf_counter()
        td, miss_d, res = dop.solve(starts, bounds, ephemeris.julian_date(cases[i].scanned["departure"]),
                                    raw["target"]["max_days"])
        rows[i].update(dop_s=time.perf_counter() - t, t_dop=td, dop_ok=bool(res.success) and miss_d < 1e-8)
        print(rows[i], file=sys.stderr)
    write(rows, t_build, n_dates, n_dop)


def write(rows, t_build, n_dates, n_dop):
    med = lambda k: float(np.median([r[k] for r in rows]))
    same = [r for r in rows if r["base_ok"] and r["t_ref"] is not None and np.isfinite(r["t_ref"])]
    agree = [abs(r["t_base"] - r["t_ref"]) / r["t_ref"] for r in same]
    lines = ["# Mars flyby window: astral against numeric shooting with heyoka in the loop", "",
             f"Machine: {platform.machine()}, Python {platform.python_version()}, 2 cores shared with other work "
             "during the run: the ratio (same run) is the number.", "",
             f"Scenario `scenarios/sep-mars-2030.yaml` ({len(rows)} departure dates; alpha 1.4, eps 0.03, thrust "
             "arc + 0.2-rev coast, vinf <= 2 km/s, min time, refine on). astral's NLP build (once per shape, "
             f"not in the per-date times): {sum(t_build[0]):.2f} s = the model {t_build[0][0]:.2f} s (SX graph and "
             f"functions) + the IPOPT solver {t_build[0][1]:.2f} s (CasADi's derivatives) + the starts' linear screen "
             f"(model and solver) {t_build[0][2]:.2f} s; the same shape built again in a fresh cache (without the "
             f"process's one-time tracing of the table lookups' SX functions): {sum(t_build[1]):.2f} s = "
             f"{t_build[1][0]:.2f} + {t_build[1][1]:.2f} + {t_build[1][2]:.2f} s.", "",
             "| departure | astral s (analytic NLP + re-check + refine) | astral refined t_days | astral refined miss AU | "
             "baseline s | baseline t_days | baseline miss AU | baseline converged | baseline propagations |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['date']} | {r['astral_s']:.3f} | {r['t_ref']:.3f} | {r['miss_ref']:.1e} | {r['base_s']:.3f} | "
                     f"{r['t_base']:.3f} | {r['miss_base']:.1e} | {'yes' if r['base_ok'] else 'no'} | {r['n_prop']} |")
    ratio = med("base_s") / med("astral_s")
    both = [r for r in same]
    ratio_both = (float(np.median([r["base_s"] for r in both])) / float(np.median([r["astral_s"] for r in both]))
                  if both else float("nan"))
    lines += ["", f"Median per date: astral {med('astral_s'):.3f} s, baseline {med('base_s'):.3f} s: astral runs at "
              f"**{ratio:.3g} x** the baseline's speed ({ratio_both:.3g} x over the {len(both)} dates the baseline "
              f"solved); target of the brief: >= 5 x faster: {'met' if ratio >= 5 else 'not met'}. The baseline "
              f"reached Mars (miss < 1e-8 AU) from the grid starts on {len(same)} of {len(rows)} dates; astral's "
              f"refine reached it on {sum(1 for r in rows if r['miss_ref'] is not None and r['miss_ref'] < 1e-8)}.", "",
              f"Agreement where the baseline converged ({len(same)} of {len(rows)} dates): flight time relative "
              f"difference to astral's refined optimum median {np.median(agree) if agree else float('nan'):.2e}, "
              f"max {max(agree) if agree else float('nan'):.2e}; a large difference is another local optimum "
              "(the baseline starts from the grid guess, astral refines its analytic optimum).", "",
              ] + [f"scipy DOP853 in the loop (the same shooting, rtol = atol = 1e-12, Python right-hand side) on "
                   f"{r['date']}: {r['dop_s']:.1f} s against heyoka's {r['base_s']:.3f} s and astral's {r['astral_s']:.3f} s "
                   f"in this run: astral **{r['dop_s'] / r['astral_s']:.0f} x** faster (t_days {r['t_dop']:.3f}, "
                   f"{'converged' if r['dop_ok'] else 'not converged'}; heyoka's {r['t_base']:.3f})." for r in rows if "dop_s" in r
                   ] + ["", f"Run: `python benchmarks/bench_window.py {n_dates} {n_dop}`."]
    out = ROOT / "benchmarks" / "reports" / "window.md"
    out.write_text("\n".join(lines) + "\n")
    print(out)


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:]))
