"""Benchmark (not a test): the numeric judges of eq. (15) -- heyoka's Taylor integrator
(astral.propagate.taylor, tol 1e-12, the default) and scipy's DOP853 (astral.propagate.numeric,
rtol = atol = 1e-12, the second opinion) -- and the independent Cartesian time-domain
integration (DOP853), same cases, one run, ratios from the same run.

    python benchmarks/bench_numeric.py      # writes benchmarks/reports/numeric.md (~1-2 min)
"""
import math
import platform
import time
from pathlib import Path

import numpy as np

from astral.core.elements import state_from_elements
from astral.problem import Direction, State, single_arc
from astral.propagate import cartesian, numeric, taylor, taylor_batch

# the thesis-check §1 cases (alpha, angle, e0, eps, revolutions)
CASES = [(0.0, 0, 0.0, 0.01, 4.0), (1.4, 45, 0.3, 0.05, 1.5), (2.0, 45, 0.1, 0.05, 2.6),
         (3.0, 0, 0.3, 0.0025, 32.0), (1.5, 45, 0.3, 0.005, 15.5), (0.0, 45, 0.1, 0.0025, 17.8)]
# per-propagation cost at 1, 10, 32 revolutions: an outward spiral (alpha, angle, e0, eps)
SPIRAL = (2.0, 30, 0.1, 0.002)
N_BATCH = 64


def _timed(fn, repeat=5):
    best, out = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _problem(alpha, ang, e0, eps, revs, elevation=0.0):
    u0, du0, k0 = state_from_elements(1.0 / (1.0 + e0), e0, 0.0)
    return single_arc(alpha, eps, Direction.from_angles(ang, elevation),
                      State(float(u0), float(du0), float(k0)), 2 * math.pi * revs)


def _compile_rows():
    """Compilation of one integrator: cold (heyoka's in-memory and on-disk caches of compiled
    code bypassed) and warm (heyoka >= 7 keeps compiled code on disk, ~/.cache/heyoka: a
    new process with the same equations loads it; the in-memory cache is cleared first)."""
    import heyoka as hy
    st = hy.llvm_state
    disk = st.get_diskcache_enabled()
    rows = []
    try:
        for planar, what in ((True, "planar (u, du, k, t)"), (False, "out of plane (+ psi, dpsi)")):
            times = []
            for enabled in (False, True):
                st.clear_memcache()
                st.set_diskcache_enabled(enabled)
                t0 = time.perf_counter()
                taylor.build_integrator(planar, 1e-12)
                times.append(time.perf_counter() - t0)
            rows.append(f"| {what} | {1e3 * times[0]:.0f} | {1e3 * times[1]:.0f} |")
    finally:
        st.set_diskcache_enabled(disk)
    return rows


def _batch_rows():
    """End states of N_BATCH cases (eps and angle varied): a loop of end_state (the
    optimizer's call) vs taylor_batch.end_states (heyoka's SIMD batch integrator, events on)."""
    revs = 10.0
    probs = [_problem(SPIRAL[0], SPIRAL[1] + 10 * (i % 4), SPIRAL[2], SPIRAL[3] * (1 + 0.01 * i), revs)
             for i in range(N_BATCH)]
    cache = taylor.TaylorCache()
    taylor.end_state(probs[0], cache=cache)
    t_seq, seq = _timed(lambda: [taylor.end_state(p, cache=cache) for p in probs], repeat=3)
    t0 = time.perf_counter()
    taylor_batch.end_states(probs[:1], cache=cache)
    t_compile = time.perf_counter() - t0
    t_batch, ends = _timed(lambda: taylor_batch.end_states(probs, cache=cache), repeat=3)
    err = max(abs(e[0] / s[0] - 1.0) for e, s in zip(ends, seq))
    t_ens, err_ens = _ensemble(probs, cache, seq)
    return [f"| loop of taylor.end_state | {1e3 * t_seq / N_BATCH:.3f} | 1 | |",
            f"| heyoka.ensemble_propagate_until (threads; one integrator copy per case) | "
            f"{1e3 * t_ens / N_BATCH:.3f} | {t_seq / t_ens:.2f} | {err_ens:.1e} |",
            f"| taylor_batch.end_states (SIMD width {hy_simd()}, first call incl. compilation "
            f"{1e3 * t_compile:.0f} ms) | {1e3 * t_batch / N_BATCH:.3f} | {t_seq / t_batch:.1f} | {err:.1e} |"]


def _optimizer_rows():
    """The optimizer with --refine (every numeric re-check and shooting step through
    propagate.end_state) with either judge: solve_ms of the row, the second solve of the
    same case with the same OptimizerCache (the first builds the NLP)."""
    import yaml

    from astral.optimize import OptimizerCache, solve_scenario
    from astral.scenario import validate_mapping
    from astral.settings import DEFAULT
    rows = []
    for path, date in (("scenarios/sep-mars-radius.yaml", None), ("scenarios/sep-mars-2030.yaml", "2030-10-09")):
        raw = yaml.safe_load(Path(path).read_text())
        if date is not None:                      # one departure of the window
            raw.pop("scan", None)
            raw["departure"]["date"] = date
        scn = validate_mapping(raw, path)
        ms = {}
        for integ in ("scipy", "heyoka"):
            cache = OptimizerCache(DEFAULT.with_(integrator=integ))
            solve_scenario(scn, refine=True, cache=cache)
            row = solve_scenario(scn, refine=True, cache=cache)
            ms[integ] = (row["solve_ms"], row.get("miss_numeric_refined", float("nan")))
        name = path.split("/")[-1] + (f" ({date})" if date else "")
        rows.append(f"| {name} | {ms['scipy'][0]:.0f} | {ms['heyoka'][0]:.0f} | "
                    f"{ms['scipy'][0] / ms['heyoka'][0]:.1f} | {ms['scipy'][1]:.1e} | {ms['heyoka'][1]:.1e} |")
        print(rows[-1], flush=True)
    return rows


def _alpha_rows():
    """alpha as a runtime parameter (u ** par, the judge) vs compiled in (one integrator per
    alpha): cold compile time (heyoka's caches bypassed) and cost per propagation (end state,
    10 rev; no events in both)."""
    import heyoka as hy
    disk = hy.llvm_state.get_diskcache_enabled()
    hy.llvm_state.set_diskcache_enabled(False)
    try:
        return [_alpha_row(hy, alpha) for alpha in (1.5, 2.0, 1.37)]
    finally:
        hy.llvm_state.set_diskcache_enabled(disk)


def _alpha_row(hy, alpha):
    prob = _problem(alpha, 30, 0.1, 0.002, 10.0)
    d = prob.arcs[0].direction
    cost = {}
    for how, fixed in (("parameter", None), ("compiled in", alpha)):
        hy.llvm_state.clear_memcache()
        t0 = time.perf_counter()
        ta = hy.taylor_adaptive(taylor.equations(True, fixed), [1.0] * 4, tol=1e-12,
                                pars=[0.0] * (taylor.ALPHA + 1 if fixed is None else 3))   # planar: no XI
        t_c = time.perf_counter() - t0
        ta.pars[:3] = [prob.eps, d.eta, d.zeta]
        if fixed is None:
            ta.pars[taylor.ALPHA] = alpha

        def once():
            ta.time = 0.0
            ta.state[:] = prob.initial.as_array()[:4]
            ta.propagate_until(prob.phi_end)
            return ta.state[0]
        t_run, u_end = _timed(once, repeat=7)
        cost[how] = (t_c, t_run, u_end)
    return (f"| {alpha:g} | {1e3 * cost['parameter'][0]:.0f} | {1e3 * cost['compiled in'][0]:.0f} | "
            f"{1e3 * cost['parameter'][1]:.3f} | {1e3 * cost['compiled in'][1]:.3f} | "
            f"{abs(cost['parameter'][2] - cost['compiled in'][2]):.1e} |")


def _ensemble(probs, cache, seq):
    """heyoka's thread ensemble over the cases (no stop event), timed once; (seconds, max dr/r)."""
    import heyoka as hy
    ta = cache.integrator(True, 1e-12, False)

    def gen(tc, i):
        p, d = probs[i], probs[i].arcs[0].direction
        tc.time = 0.0
        tc.state[:] = p.initial.as_array()[:4]
        tc.pars[:] = (p.eps, d.eta, d.zeta, 0.0, p.alpha, taylor.NO_STOP, 1e-4)
        return tc
    t0 = time.perf_counter()
    res = hy.ensemble_propagate_until(ta, probs[0].phi_end, len(probs), gen, algorithm="thread")
    t = time.perf_counter() - t0
    return t, max(abs(r[0].state[0] / s[0] - 1.0) for r, s in zip(res, seq))


def _spacecraft_rows():
    """The variable-mass time-domain model (propagate.spacecraft): DOP853 vs heyoka segments,
    4 rev, 200 points, r0 = 1.5 AU."""
    from astral.constants import accel_unit_m_s2
    from astral.problem import Spacecraft
    from astral.propagate.spacecraft import propagate_spacecraft
    laws = [("power law alpha = 1.4", dict(power_alpha=1.4)),
            ("table (5 nodes, 0.7-3 AU)", dict(power_r_au=(0.7, 1.0, 1.5, 2.0, 3.0),
                                               power_factor=(2.5, 1.6, 1.0, 0.62, 0.3))),
            ("polynomial", dict(power_poly=(0.05, -0.6, 2.0)))]
    rows, cache = [], taylor.TaylorCache()
    for name, law in laws:
        sc = Spacecraft(1200.0, 0.04, isp_s=3000.0, **law)
        pr = single_arc(1.4, 0.04 / 1200.0 / accel_unit_m_s2(1.5), Direction.from_angles(20.0),
                        State(1.0, 0.05, 1.0 / 1.1), 8 * math.pi, r0_au=1.5, spacecraft=sc)
        t0 = time.perf_counter()
        propagate_spacecraft(pr, points=200, integrator="heyoka", cache=cache)
        t_first = time.perf_counter() - t0
        ts, s = _timed(lambda: propagate_spacecraft(pr, points=200), repeat=3)
        th, h = _timed(lambda: propagate_spacecraft(pr, points=200, integrator="heyoka", cache=cache))
        err = float(np.max(np.abs(h.u / s.u - 1.0)))
        rows.append(f"| {name} | {1e3 * ts:.1f} | {1e3 * th:.2f} | {ts / th:.0f} | {1e3 * t_first:.0f} | {err:.1e} |")
    return rows


def hy_simd():
    import heyoka as hy
    return hy.recommended_simd_size()


def run(out="benchmarks/reports/numeric.md"):
    t_start = time.perf_counter()
    compile_rows = _compile_rows()
    lines = ["# Numeric judges of eq. (15): heyoka (Taylor) vs scipy DOP853, cost and agreement", "",
             f"Generated by `python benchmarks/bench_numeric.py` ({platform.machine()}, Python "
             f"{platform.python_version()}); heyoka tol = 1e-12, DOP853 rtol = atol = 1e-12; same cases, one run, "
             "best of 5. Costs are from a shared 2-core machine: compare the ratios.", "",
             "## Compile time (once per process and equation shape; alpha, eps, angles, events are "
             "runtime parameters)", "", "| integrator | cold ms | warm ms (heyoka's disk cache) |", "|---|---|---|"] + compile_rows
    lines += ["", "## Per propagation (200-point grid, and the end state only), outward spiral "
              f"alpha = {SPIRAL[0]}, angle {SPIRAL[1]} deg, e0 = {SPIRAL[2]}, eps = {SPIRAL[3]}", "",
              "| revs | status | scipy grid ms | heyoka grid ms | ratio | scipy end ms | heyoka end_state ms | "
              "ratio | max dr/r heyoka-scipy |", "|---|---|---|---|---|---|---|---|---|"]
    cache = taylor.TaylorCache()
    for revs in (1.0, 10.0, 32.0):
        prob = _problem(*SPIRAL, revs)
        phi = np.linspace(0, prob.phi_end, 200)
        end = np.array([prob.phi_end])
        ts, s = _timed(lambda: numeric.propagate(prob, phi=phi))
        th, h = _timed(lambda: taylor.propagate(prob, phi=phi, cache=cache))
        tse, _ = _timed(lambda: numeric.propagate(prob, phi=end))
        the, _ = _timed(lambda: taylor.end_state(prob, cache=cache))
        err = float(np.max(np.abs(h.u / s.u - 1.0)))
        lines.append(f"| {revs:g} | {h.status} | {1e3 * ts:.2f} | {1e3 * th:.3f} | {ts / th:.0f} | "
                     f"{1e3 * tse:.2f} | {1e3 * the:.3f} | {tse / the:.0f} | {err:.1e} |")
        print(lines[-1], flush=True)
    lines += ["", "## Cost per revolution (thesis-check §1 cases, 200-point grid)", "",
              "| alpha | angle | e0 | eps | revs | DOP853 nfev/rev | heyoka steps/rev | DOP853 ms/rev | "
              "heyoka ms/rev | DOP853 / heyoka | Cartesian / DOP853 | max dr/r heyoka-DOP853 | "
              "max dr/r Cartesian-DOP853 |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for alpha, ang, e0, eps, revs in CASES:
        prob = _problem(alpha, ang, e0, eps, revs)
        phi = np.linspace(0, prob.phi_end, 200)
        t_phi, tr = _timed(lambda: numeric.propagate(prob, phi=phi), repeat=3)
        t_hy, hr = _timed(lambda: taylor.propagate(prob, phi=phi, cache=cache))
        t_cart, cr = _timed(lambda: cartesian.propagate_cartesian(prob, phi=phi), repeat=2)
        n = min(len(tr.phi), len(cr.phi), len(hr.phi))
        err_c = float(np.max(np.abs(tr.r[:n] - cr.r[:n]) / tr.r[:n]))
        err_h = float(np.max(np.abs(tr.r[:n] - hr.r[:n]) / tr.r[:n]))
        lines.append(f"| {alpha:g} | {ang} | {e0:g} | {eps:g} | {revs:g} | {tr.extra['nfev'] / revs:.0f} | "
                     f"{hr.extra['nsteps'] / revs:.1f} | {1e3 * t_phi / revs:.3g} | {1e3 * t_hy / revs:.3g} | "
                     f"{t_phi / t_hy:.0f} | {t_cart / t_phi:.2f} | {err_h:.1e} | {err_c:.1e} |")
        print(lines[-1], flush=True)
    lines += ["", f"## Many cases: {N_BATCH} end states at 10 revolutions (eps and angle varied)", "",
              "| how | ms per case | speed-up | max dr/r vs sequential |", "|---|---|---|---|"] + _batch_rows()
    lines += ["", "## alpha: runtime parameter (u ** par) or compiled in (one integrator per alpha), "
              "end state at 10 rev, no events", "",
              "| alpha | compile ms, parameter | compile ms, compiled in | ms/propagation, parameter | "
              "ms/propagation, compiled in | end u difference |", "|---|---|---|---|---|---|"] + _alpha_rows()
    lines += ["", "## Variable-mass spacecraft model (time domain, 4 rev, 200 points)", "",
              "| power law | DOP853 ms | heyoka ms | ratio | heyoka first call ms (incl. compile) | "
              "max dr/r heyoka-DOP853 |", "|---|---|---|---|---|---|"] + _spacecraft_rows()
    lines += ["", "## The optimizer with --refine (numeric re-check and shooting on either judge)", "",
              "| scenario | solve ms, scipy | solve ms, heyoka | ratio | miss_numeric_refined scipy | heyoka |",
              "|---|---|---|---|---|---|"] + _optimizer_rows()
    lines += ["", "The agreement columns heyoka-DOP853 are DOP853's own global error: heyoka at 1e-12 agrees "
              "with heyoka at 1e-15 to <= 2.4e-13 in r on these kinds of cases (tests/test_taylor.py). "
              f"Whole run: {time.perf_counter() - t_start:.0f} s."]
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines[:12]))


if __name__ == "__main__":
    run()
