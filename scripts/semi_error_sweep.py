"""The expected-error constants of semi and semi3 (astral/optimize/options.py ERR_SEMI_*): on a
sweep of single thrust arcs, against the numeric judge,

* r: the largest relative r error over the arc, per the arc's largest local thrust/gravity ratio
  lam = max eps u^(alpha-2) (the validity's eps_local_max, from the method's own propagation) to
  the method's order p, and per eps^p (the model before 2026-12-24), by alpha;
* t: the position miss relative to r that the time error at the arc's end makes at circular speed,
  |dt| r^-1.5 (T1 units: the along-track offset v |dt| over r, v = r^-0.5), per lam^(p-1) and per
  eps^(p-1), by alpha.

Run from the repository root:  python scripts/semi_error_sweep.py
"""
import itertools

import numpy as np

from astral import analytic
from astral.api import compare_problem
from astral.constants import t_from_days
from astral.scenario import validate_mapping

ALPHAS = (0.0, 0.7, 1.0, 1.4, 2.0, 2.6, 3.0, 4.0)
LAM_MAX = 0.05             # the local-ratio check's limit (Settings.local_eps_max): beyond it the row says so


def sweep():
    """Rows (method, alpha, r / lam^p, r / eps^p, t / lam^(p-1), t / eps^(p-1))."""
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
                er = cmp[m]["max_rel_err_r"]
                et = abs(float(t_from_days(cmp[m]["err_t_end_days"], pr.r0_au))) * cmp["numeric"]["r_end"] ** -1.5
                rows.append((m, alpha, er / lam ** p, er / eps ** p, et / lam ** (p - 1), et / eps ** (p - 1)))
    return rows


def main():
    rows = sweep()
    print(f"{len(rows)} arcs with lam <= {LAM_MAX}")
    for m in ("semi", "semi3"):
        for j, what in ((2, "r error / lam^p"), (3, "r error / eps^p"), (4, "t term / lam^(p-1)"),
                        (5, "t term / eps^(p-1)")):
            worst = {a: max(r[j] for r in rows if r[0] == m and r[1] == a) for a in ALPHAS}
            print(m, f"max {what} by alpha:", {a: round(v, 1) for a, v in worst.items()})


if __name__ == "__main__":
    main()
