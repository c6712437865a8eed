"""The expected-error constants of semi and semi3 (astral/optimize/options.py ERR_SEMI_R,
ERR_SEMI3_R): on a sweep of single thrust arcs, the largest relative r error over the arc
against the numeric judge, per the arc's largest local thrust/gravity ratio
lam = max eps u^(alpha-2) (the validity's eps_local_max, from the method's own propagation) to
the method's order, and per eps to the order (the model before 2026-12-24), by alpha.

Run from the repository root:  python scripts/semi_error_sweep.py
"""
import itertools

import numpy as np

from astral import analytic
from astral.api import compare_problem
from astral.scenario import validate_mapping

ALPHAS = (0.0, 0.7, 1.0, 1.4, 2.0, 2.6, 3.0, 4.0)
LAM_MAX = 0.05             # the local-ratio check's limit (Settings.local_eps_max): beyond it the row says so


def sweep():
    rows = []
    for alpha, e0, ang, tau, eps in itertools.product(ALPHAS, (0.0, 0.2, 0.4), (0, 45), (0.1, 0.2, 0.3),
                                                      (0.0025, 0.005, 0.01, 0.02)):
        init = {"circular": True} if e0 == 0 else {"elements": {"f": 1.0, "e": e0, "omega_deg": 30}}
        d = {"name": "sweep", "model": {"alpha": alpha, "epsilon": eps}, "thrust": {"angle_deg": ang},
             "initial": init, "propagate": {"phi_end": tau / eps}}
        pr = validate_mapping(d, "sweep.yaml").to_problem()
        cmp = {r["method"]: r for r in compare_problem(pr, methods=["semi", "semi3"], points=200)}
        if cmp["numeric"]["status"] != "ok":
            continue
        for m, p in (("semi", 2), ("semi3", 3)):
            if cmp[m]["status"] != "ok":
                continue
            lam = float(np.nanmax(analytic.propagate(pr, points=200, method=m).extra["eps_local"]))
            if lam <= LAM_MAX:
                rows.append((m, alpha, cmp[m]["max_rel_err_r"] / lam ** p, cmp[m]["max_rel_err_r"] / eps ** p))
    return rows


def main():
    rows = sweep()
    print(f"{len(rows)} arcs with lam <= {LAM_MAX}")
    for m in ("semi", "semi3"):
        per_lam = {a: max(r[2] for r in rows if r[0] == m and r[1] == a) for a in ALPHAS}
        per_eps = {a: max(r[3] for r in rows if r[0] == m and r[1] == a) for a in ALPHAS}
        print(m, "max r error / lam^p by alpha:", {a: round(v, 1) for a, v in per_lam.items()})
        print(m, "max r error / eps^p by alpha:", {a: round(v, 1) for a, v in per_eps.items()})


if __name__ == "__main__":
    main()
