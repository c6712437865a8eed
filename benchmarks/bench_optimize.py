"""Benchmark (not a test): astral optimize per-case cost, IPOPT overhead, and the speed ratio
against the same problem solved by scipy around the numeric propagator, in one run.

Problem: min-time radius target from a circular orbit, alpha = 1.4, free thrust angle and
flight angle; cases vary eps and r_f. Baseline: scipy.optimize.minimize_scalar (bounded
Brent) over the angle, each evaluation a numeric DOP853 run with a stop_radius event (the
time at which r = r_f), i.e. numeric-in-the-loop. Writes benchmarks/reports/optimize.md.

    python benchmarks/bench_optimize.py [N_CASES] [N_BASELINE]
"""
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from astral import optimize as O
from astral.constants import days_from_t
from astral.propagate.numeric import propagate
from astral.problem import Direction, State, single_arc
from astral.scenario import validate_mapping


def scenario(eps, rf, method):
    return validate_mapping(dict(name="bench", model=dict(alpha=1.4, epsilon=eps), thrust=dict(angle_deg=0),
                                 initial=dict(circular=True), target=dict(radius=rf),
                                 optimize=dict(objective="min_time", vary=["angle_deg"], method=method)))


def baseline(eps, rf):
    """min over beta of the numeric time to reach r_f (Brent, bounded)."""
    from scipy.optimize import minimize_scalar

    def t_of(beta):
        pr = single_arc(1.4, eps, Direction.from_angles(math.degrees(beta)), State(1.0, 0.0, 1.0),
                        phi_end=2 * math.pi * 200, stop_radius=rf)
        tr = propagate(pr, phi=np.array([pr.phi_end]))
        return float(tr.t[-1]) if tr.status == "stop_radius" else 1e9
    res = minimize_scalar(t_of, bounds=(-0.5, 0.5), method="bounded", options={"xatol": 1e-6})
    return res.x, res.fun, res.nfev


def main(n_cases=50, n_base=6):
    rng = np.random.default_rng(1)
    eps = 10 ** rng.uniform(np.log10(0.004), np.log10(0.03), n_cases)
    rf = rng.uniform(1.2, 2.5, n_cases)
    lines = ["# astral optimize benchmark", "",
             f"min-time radius target, alpha = 1.4, circular start, {n_cases} cases "
             "(eps log-uniform in [0.004, 0.03], r_f uniform in [1.2, 2.5]); one process, "
             "this machine (2 shared cores).", ""]
    res = {}
    cache = O.OptimizerCache()
    for method in ("first", "linear", "second"):
        t0 = time.perf_counter()
        cache.for_scenario(scenario(0.01, 1.5, method))
        build = time.perf_counter() - t0
        rows = [O.solve_scenario(scenario(e, r, method), cache=cache) for e, r in zip(eps, rf)]
        ok = [r for r in rows if r["status"] == "optimal"]
        res[method] = dict(build_s=build, rows=rows,
                           solve=statistics.median(r["solve_ms"] for r in rows),
                           nlp=statistics.median(r["nlp_solve_ms"] for r in rows),
                           evals=statistics.median(r["t_nlp_eval_ms"] for r in rows),
                           miss=statistics.median(r["miss_numeric"] / r["r_end"] for r in ok),
                           miss_eps=statistics.median(r["miss_numeric"] / r["r_end"] / r["epsilon"] for r in ok),
                           n_ok=len(ok))
    lines += ["| method | build (s, once per shape) | median solve_ms (grid + NLP + numeric check) | "
              "median NLP solve ms | of which CasADi function evaluations ms | IPOPT's own share | "
              "median miss_numeric / r_f | median (miss_numeric / r_f) / eps | optimal |",
              "|---|---|---|---|---|---|---|---|---|"]
    for m, v in res.items():
        share = 1 - v["evals"] / v["nlp"]
        lines.append(f"| {m} | {v['build_s']:.2f} | {v['solve']:.1f} | {v['nlp']:.2f} | {v['evals']:.2f} | "
                     f"{100 * share:.0f} % | {v['miss']:.2e} | {v['miss_eps']:.3f} | {v['n_ok']}/{n_cases} |")
    # baseline on a subset
    tb, agree = [], []
    for e, r, row in list(zip(eps, rf, res["second"]["rows"]))[:n_base]:
        t0 = time.perf_counter()
        b, t, nfev = baseline(e, r)
        tb.append((time.perf_counter() - t0) * 1e3)
        agree.append(abs(days_from_t(t) - row["t_days"]) / days_from_t(t))
    med_b = statistics.median(tb)
    lines += ["", f"Baseline (scipy bounded Brent over the angle around the DOP853 numeric propagator "
              f"with a stop_radius event, {n_base} of the cases): median {med_b:.0f} ms per case.", "",
              "| method | speed ratio baseline / astral (median solve_ms) | ratio baseline / NLP alone |",
              "|---|---|---|"]
    for m, v in res.items():
        lines.append(f"| {m} | {med_b / v['solve']:.1f} x | {med_b / v['nlp']:.0f} x |")
    lines += ["", f"Relative difference of the optimal time, second-approximation NLP vs numeric baseline: "
              f"median {statistics.median(agree):.2e}, max {max(agree):.2e}.", "",
              "solve_ms includes the vectorized initial-guess grid (numpy path of the same model), "
              "the NLP solve and the numeric re-propagation of the optimum (miss_numeric)."]
    lines += planet_section()
    text = "\n".join(lines) + "\n"
    out = Path(__file__).parent / "reports" / "optimize.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(text)


def planet_section(dates=("2030-09-09", "2030-10-09", "2030-11-08", "2030-12-08")):
    """The bundled Mars flyby window scenario on a few dates, without and with refine (same run)."""
    import copy
    import yaml
    raw = yaml.safe_load((Path(__file__).resolve().parents[1] / "scenarios" / "sep-mars-2030.yaml").read_text())
    raw.pop("scan")
    t0 = time.perf_counter()
    cache = O.OptimizerCache()
    cache.for_scenario(validate_mapping(dict(raw, departure=dict(raw["departure"], date=dates[0]))))
    build = time.perf_counter() - t0
    out = ["", "## Planet target: Mars flyby (scenarios/sep-mars-2030.yaml), same run", "",
           f"NLP build once per shape: {build:.1f} s. Per departure date, the analytic optimum and its "
           "numeric re-check, then with refine (numeric shooting against the real ephemeris):", "",
           "| departure | status | t_days analytic | solve_ms | miss_numeric analytic [r0] | valid | "
           "t_days refined | miss_numeric refined [r0] | refine_ms |", "|---|---|---|---|---|---|---|---|---|"]
    for d in dates:
        rows = []
        for refine in (False, True):
            sc = copy.deepcopy(raw)
            sc["departure"]["date"] = d
            sc["optimize"]["refine"] = refine
            rows.append(O.solve_scenario(validate_mapping(sc), cache=cache))
        a, r = rows
        out.append(f"| {d} | {a['status']} | {a['t_days']:.1f} | {a['solve_ms']:.0f} | {a['miss_numeric']:.3g} | "
                   f"{a.get('valid')} | {r.get('t_days_refined', float('nan')):.1f} | {r.get('miss_numeric_refined', float('nan')):.2g} | "
                   f"{r.get('refine_ms', float('nan')):.0f} |")
        print(out[-1], flush=True)
    return out


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
