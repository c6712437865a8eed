"""Refine: polish an analytic optimum into an exact one by numeric shooting."""
from __future__ import annotations

import math

import numpy as np

from ..constants import days_from_t
from .model import constraints, end_values, quantities
from .options import REFINE_TOL


class Refine:
    """Optimizer methods: Refine: polish an analytic optimum into an exact one by numeric shooting."""

    @staticmethod
    def _refine_done(row, not_optimal=None):
        """A converged refine: `valid` keeps describing the analytic numbers of the contract columns;
        validity names both, the refined trajectory (the *_refined columns) being exact. not_optimal:
        why the refined objective is not certified optimal, said in validity (the trajectory is
        exact, so the row stays valid_refined; objective_refined is an exact trajectory's value)."""
        row["valid_refined"] = True
        row["validity"] = f"analytic: {row.get('validity', 'ok')} ; refined: exact (numeric)" + (
            f", its objective not certified optimal: {not_optimal}" if not_optimal else "")
        row["message"] = ""

    def _refine_failed(self, row, why):
        """A refine that did not converge: the row is failed, the analytic optimum kept in its columns."""
        row["status"] = "failed"
        row["valid"] = row["valid_refined"] = False
        row["message"] = f"refine failed: {why} (the analytic optimum is in the unrefined columns)"
        row["refine_message"] = row["message"]

    def _refine(self, row, x, val, scn, pv):
        """Least-squares shooting on the numeric propagator from the analytic optimum."""
        from scipy.optimize import least_squares
        sh = self.shape
        g0 = np.array(self.g_fun(x, pv)).ravel()
        active = [i for i in range(len(g0)) if self.lbg[i] == self.ubg[i]
                  or (abs(g0[i] - self.ubg[i]) < 1e-6) or (abs(g0[i] - self.lbg[i]) < 1e-6)]
        if not active:
            row["refine_message"] = "nothing to refine (no active target constraint)"
            return
        def res(xx):
            end, msg = self._numeric_end(xx, val, scn)
            if end is None:
                return np.full(len(active), 1e3)
            u, du, k, t, phi = end
            z = end_values(u, du, k, t, phi, 0.0)
            q = quantities(sh, list(xx), list(pv))
            g = np.array([c[0] for c in constraints(sh, q, z)], float)
            return g[active]
        try:
            sol = least_squares(res, x, method="trf", xtol=1e-15, ftol=1e-15, gtol=1e-15,
                                max_nfev=60, x_scale=np.maximum(np.abs(x), 1e-2))
            xr = sol.x
        except Exception as exc:  # noqa: BLE001
            row["refine_message"] = f"refine failed: {type(exc).__name__}: {exc}"
            return
        end, msg = self._numeric_end(xr, val, scn)
        if end is None:
            row["refine_message"] = f"refine: {msg}"
            return
        u, du, k, t, phi = end
        q = self.values(xr, val)
        first = next(i for i, kk in enumerate(sh.arcs) if kk == "thrust")
        row["miss_numeric_refined"] = self._miss(u, du, k, t, phi, val)
        row["angle_deg_refined"] = math.degrees(q[f"beta{first}"])
        row["epsilon_refined"] = q["eps"]
        row["phi_end_refined"] = phi
        row["t_days_refined"] = float(days_from_t(t, scn.model.model.r0_au))
        row["r_end_refined"] = 1.0 / u
        row["refine_message"] = sol.message if hasattr(sol, "message") else ""
        if not row["miss_numeric_refined"] < REFINE_TOL:
            self._refine_failed(row, f"numeric miss {row['miss_numeric_refined']:.3g} after shooting "
                                f"(tolerance {REFINE_TOL:g}); {row['refine_message']}")
        else:
            self._refine_done(row)
