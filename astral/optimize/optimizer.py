"""The Optimizer: one CasADi NLP for one Shape, built once and solved for each case
(grid initial guess, starts, IPOPT or sqpmethod); planet targets, the report and refine
are its parts in planet.py, report.py and refine.py."""
from __future__ import annotations

import functools
import math
import time

import casadi as ca
import numpy as np

from ..analytic import averages as av
from ..constants import days_from_t, t_from_days
from ..core.elements import (
    elements_from_state,
    physical_from_state,
    state_from_physical,
)
from ..ephemeris import speed_unit_kms
from ..scenario.convert import direction_of
from . import arrivals, claims, nlp, tiers
from .model import (
    _param_keys,
    constraints,
    endpoint,
    judge_inputs,
    launch_state,
    objective,
    quantities,
    refs_of,
)
from .model3d import bounds3d
from .options import (
    ESC_MARGIN,
    FEAS_TOL,
    PHIT_MAX_A2,
    POINT_REVS_MAX,
    SCREEN,
)
from .grid import GridGuess
from .planet import PlanetTargets
from .refine import Refine
from .report import Report, _iso_date, _row_fail, mark_outside_domain, on_bounds
from .shape import _vinf_bounds_kms, box, eta_min, seam_start, sense
from .newton import max_violation
from .stallstop import StallStop
from .threed import ThreeDTargets, departure_frame, on_departure_plane


def refine_of(scn, refine=None):
    """Whether a case is refined: the caller's refine, else its scenario's optimize.refine."""
    return scn.model.optimize.refine if refine is None and scn.model.optimize else bool(refine)


class Optimizer(GridGuess, PlanetTargets, ThreeDTargets, Report, Refine):
    """One NLP for one Shape, built once; `solve(scenario)` for each case (a row dict)."""
    def __init__(self, shape, cache, ipopt_options=None):
        """cache: the OptimizerCache that owns this Optimizer (its settings, the screening
        optimizer of planet shapes); build Optimizers through it."""
        self.cache, self.settings = cache, cache.settings
        self.shape = sh = shape
        nx, npar = len(sh.free), len(_param_keys(sh))
        x = ca.SX.sym("x", nx)
        p = ca.SX.sym("p", npar)
        q = quantities(sh, [x[i] for i in range(nx)], [p[j] for j in range(npar)])
        z = endpoint(sh, q)
        cons = constraints(sh, q, z)
        g = ca.vertcat(*[c[0] for c in cons]) if cons else ca.SX(0, 1)
        f = objective(sh, q, z)
        ends = ca.vertcat(z["u"], z["du"], z["k"], z["t"], z["phi"], z["dv"], z["ec"], z["es"], z.get("psi", 0.0),
                          z["lon"])
        self._x, self._p, self._f, self._g, self._jf, self._jg = x, p, f, g, None, None
        self._ij = None
        self.lbg = np.array([c[1] for c in cons], float)
        self.ubg = np.array([c[2] for c in cons], float)
        self.n_eq = int(np.sum(self.lbg == self.ubg))
        self.f_fun = ca.Function("obj", [x, p], [f])
        self.g_fun = ca.Function("cons", [x, p], [g])
        self.end_fun = ca.Function("ends", [x, p], [ends])
        problem = {"x": x, "p": p, "f": f, "g": g}
        opts = nlp.solver_options(sh, ipopt_options)
        if sh.solver == "ipopt" and sh.target == "body":    # planet targets: hopeless starts stopped
            self.stall_above, self._cb = None, StallStop(self, nx, len(cons), npar)
            opts["iteration_callback"] = self._cb
        self._nlpsol_args = (sh.solver, problem, opts)

    @property
    def nlp_built(self):
        """Whether the NLP solver has been built (inspection)."""
        return "solver" in self.__dict__

    @functools.cached_property
    def solver(self):
        """The IPOPT (or sqpmethod) NLP solver, built on first use: a shape whose cases the batch
        certifies never pays for it (nlpsol: 1.4 of the semi3 radius shape's 2.9 s build on an
        idle machine, 2.0 of 5.2 s under load; measured)."""
        return nlp.build_solver("astral_nlp", *self._nlpsol_args)

    @functools.cached_property
    def warm_solver(self):
        """IPOPT warm-started from a previous solve's point and multipliers, on the cold solver's
        own derivative functions (nlp.warm_solver)."""
        return nlp.warm_solver(self.solver, *self._nlpsol_args)

    @property
    def jac_fun(self):
        """(x, p) -> d(f, g)/dx, built on first use (tests; 0.8 s for the hybrid second kernel)."""
        if self._jf is None:
            self._jf = ca.Function("jac_fg", [self._x, self._p], [ca.jacobian(ca.vertcat(self._f, self._g), self._x)])
        return self._jf

    def input_jac(self, x, val):
        """d model.judge_inputs / dx at the decision vector x (planar shapes; exact, a CasADi
        function built on first use): refine_jac's map from the refine's variables to the judge's."""
        if self._ij is None:
            sh, x_, p_ = self.shape, self._x, self._p
            q = quantities(sh, [x_[i] for i in range(x_.numel())], [p_[j] for j in range(p_.numel())])
            self._ij = ca.Function("input_jac", [x_, p_], [ca.jacobian(ca.vertcat(*judge_inputs(sh, q)), x_)])
        return np.array(self._ij(np.asarray(x, float), self.param_vector(val)))

    def _pre(self):
        """The cheap screening Optimizer (linear method, same variables and parameters) of a
        planet-target shape, or None. It screens the starts of the expensive methods (first,
        second: solved from the screened point, skipped when it promises nothing) and, for every
        method, merges the starts whose screened optima coincide (planet._solve_body)."""
        sh = self.shape
        if not SCREEN or sh.method == "linear" or sh.target != "body":
            return None
        if sh.method in ("semi", "semi3") and sh.frame3d:   # 3-D linear screens part starts semi3 joins: the
            return None               # 3-D Mars window's 2030-08-20 lost its 786.8-day family (829.0 d)
        return self.cache.get(sh._replace(method="linear", hybrid=False, tier="", steps=0))   # (neither is linear's)

    # -- case values ---------------------------------------------------------------

    def case_values(self, scn):
        """(fixed quantities dict, bounds dict key -> (lo, hi), guess dict) for a scenario."""
        sh, m = self.shape, scn.model
        st = scn.initial_state()
        f0, e0, w0 = (float(v) for v in elements_from_state(st.u, st.du, st.k))
        eps = float(scn.epsilon)
        val = {"f0": f0, "e0": e0, "w0": w0, "eps": eps}
        th = m.thrust
        specs = th.arcs if th.arcs is not None else [th]
        phi_prop = scn.phi_end
        for i, kind in enumerate(sh.arcs):
            a = specs[i]
            if kind == "thrust":
                d = direction_of(a)                      # its angles (the same numbers in either frame)
                val[f"beta{i}"] = math.atan2(d.zeta, d.eta)
                val[f"gamma{i}"] = math.asin(max(-1.0, min(1.0, d.xi)))
            if th.arcs is not None:
                L = a.phi_len
            else:
                L = phi_prop if phi_prop is not None else 2 * math.pi
            val[f"len{i}"] = L * eps if kind == "thrust" else L
        tg = m.target
        r0_au = m.model.r0_au
        val.update(rf=1.0, p_t=1.0, a_t=1.0, e_t=0.0, w_t=0.0, phi_t=0.0, t_t=1.0, tmax=1.0,
                   t_ref=1.0, r_ref=1.0, dv_ref=1.0, vinf_ref=1.0, phit_esc=np.inf)
        if tg is not None:
            if tg.radius is not None:
                val["rf"] = tg.radius
            if tg.orbit is not None:
                o = tg.orbit
                val.update(p_t=o.p or 1.0, a_t=o.a or 1.0, e_t=o.e or 0.0,
                           w_t=math.radians(o.omega_deg or 0.0))
            if tg.point is not None:
                val.update(rf=tg.point.r, phi_t=math.radians(tg.point.phi_deg))
            if scn.model.fixed_days is not None:
                val["t_t"] = float(t_from_days(scn.model.fixed_days, r0_au))
            if tg.max_days is not None:
                val["tmax"] = float(t_from_days(tg.max_days, r0_au))
            if sh.target == "body":
                self._launch_values(scn, val)
        bounds = self._bounds(scn, val)
        return val, bounds

    def _launch_values(self, scn, val):
        """Departure (without vinf), launch, planet conic (at a Hohmann-time guess of the arrival)."""
        from .. import ephemeris
        m = scn.model
        d, r0_au = m.departure, m.model.r0_au
        dep = ephemeris.departure_state(d.body, d.date, 0.0, 0.0, r0_au)
        r, vr, vt = (float(v) for v in physical_from_state(dep.u, dep.du, dep.k))
        V = float(speed_unit_kms(r0_au))
        if on_departure_plane(scn):      # the real body in its own orbit plane (threed module doc)
            R, rr, vv = departure_frame(d.body, float(dep.jd))
            r, vr, vt = float(rr[0]) / r0_au, float(vv[0]) * ephemeris.AU_PER_DAY_KMS / V, \
                float(vv[1]) * ephemeris.AU_PER_DAY_KMS / V
            val["R_dep"] = tuple(float(c) for c in R.ravel())
        val.update(r_d=r, vr_d=vr, vt_d=vt, vinf=d.vinf_kms / V, vang=math.radians(d.vinf_angle_deg),
                   jd_dep=float(dep.jd), lon0=float(dep.lon0_rad), r0_au=r0_au, body=m.target.body,
                   V_kms=V, pN=0.0, departure=_iso_date(float(dep.jd)))
        if "vinf" in self.shape.free:         # the launch's widest orbit: escape bound of the slow angle
            vmax = _vinf_bounds_kms(scn)[1] / V
            val["f_lo"] = float(state_from_physical(r, vr, vt + vmax)[2])
            val["e_hi"] = val["e0"] + 2.0 * vmax / math.sqrt(1.0 / r)
        el = ephemeris.orbit_elements(m.target.body, dep.jd)
        # a target inside the departure orbit: the default angle bounds point against the motion
        val["inward"] = float(el.a_au) / r0_au < r
        if self.shape.objective == "min_vinf":
            val["vinf_ref"] = max(_vinf_bounds_kms(scn)[1], 1e-3) / V
        a_t = 0.5 * (r + float(el.a_au) / r0_au)
        days = float(days_from_t(math.pi * a_t ** 1.5, r0_au))
        if m.target.max_days is not None:
            days = min(days, m.target.max_days)
        if m.target.days is not None:
            days = m.target.days
        self.set_conic(val, val["jd_dep"] + days)

    def _bounds(self, scn, val):
        """Decision-variable bounds (internal units) that keep the expansion in its domain."""
        sh = self.shape
        ub = dict(scn.model.optimize.bounds) if scn.model.optimize else {}
        out = {}
        two_pi = 2 * math.pi
        ebounds = ub.get("epsilon", [1e-5, 0.3] if sh.objective == "min_epsilon"
                         else [val["eps"] / 20, min(0.5, val["eps"] * 20)])
        out["eps"] = (math.log(max(ebounds[0], 1e-8)), math.log(ebounds[1]))
        out["e0"] = tuple(ub.get("e", [0.0, 0.9]))
        out["w0"] = tuple(math.radians(v) for v in ub.get("omega_deg", [-180.0, 180.0]))
        fb = ub.get("f", [val["f0"] / 2, val["f0"] * 2])
        out["f0"] = (fb[0], fb[1])
        # analytic escape of the slow solution: q = f^(2-alpha) reaches 0 at
        # phit = f0^(2-alpha) / (2 |2-alpha| |eta| M_(alpha-3)(e)) (eq. (80) linearized, eq. (26) all e):
        # the transverse (eta = 1) value, divided per thrust arc by the smallest |eta| its angle
        # bounds (or fixed angle) allow, floored at ETA_FLOOR_FIXED / ETA_FLOOR_FREE (eta_min);
        # free angles also get the exact margin eta*phit <= phit_esc as a constraint (constraints)
        a = sh.alpha
        fmin = out["f0"][0] if "f0" in sh.free else val.get("f_lo", val["f0"])
        emax = out["e0"][1] if "e0" in sh.free else val.get("e_hi", val["e0"])
        if a == 2.0:
            phit_esc = PHIT_MAX_A2
        else:
            fq = fmin ** (2 - a) if a < 2 else (out["f0"][1] if "f0" in sh.free else val["f0"]) ** (2 - a)
            phit_esc = ESC_MARGIN * fq / (2 * abs(2 - a) * float(av.M(a - 3.0, min(max(emax, 0.05), 0.9))))
        # default thrust / launch directions: within 90 deg of the motion, or of its opposite when
        # the target planet is inside the departure orbit (an inward transfer brakes)
        ang = [90.0, 270.0] if val.get("inward") else [-90.0, 90.0]
        for i, kind in enumerate(sh.arcs):
            if kind == "thrust":
                bb = ub.get(f"arcs[{i}].angle_deg", ub.get("angle_deg", ang))
                out[f"beta{i}"] = tuple(math.radians(v) for v in bb)
                gb = ub.get(f"arcs[{i}].elevation_deg", ub.get("elevation_deg", [-60.0, 60.0]))
                out[f"gamma{i}"] = tuple(math.radians(v) for v in gb)
        phit_arc = {i: phit_esc / eta_min(sh, val, out, i) if a != 2.0 else phit_esc
                    for i, kind in enumerate(sh.arcs) if kind == "thrust"}
        self.phit_max = max(phit_arc.values()) if phit_arc else phit_esc
        self.phit_esc = val["phit_esc"] = phit_esc if a != 2.0 else np.inf   # eta*phit bound (constraint)
        if sh.target == "body":
            lo, hi = _vinf_bounds_kms(scn)
            out["vinf"] = (lo / val["V_kms"], hi / val["V_kms"])
            out["vang"] = tuple(math.radians(v) for v in ub.get("vinf_angle_deg", ang))
            out.update(bounds3d(sh))
        domain_hi = set()
        for i, kind in enumerate(sh.arcs):
            last = i == len(sh.arcs) - 1
            rb = None                                     # arc length bounds in radians of phi
            if f"arcs[{i}].revs" in ub:
                rb = [v * two_pi for v in ub[f"arcs[{i}].revs"]]
            elif last and "revs" in ub:
                rb = [v * two_pi for v in ub["revs"]]
            elif last and "phi_end" in ub:
                rb = list(ub["phi_end"])
            if kind == "thrust":
                lo, hi = 1e-6, phit_arc[i]
                if rb is not None and "eps" not in sh.free:
                    lo, hi = max(lo, rb[0] * val["eps"]), min(hi, rb[1] * val["eps"])
                if hi == phit_arc[i]:         # the analytic domain's bound, not the user's (on_bounds)
                    domain_hi.add(f"len{i}")
            else:        # a coast: up to a revolution, or (a fixed time t_t) the angle t_t swept at r >= 1
                lo, hi = (0.0, max(two_pi, val["t_t"] if sh.fixed_time else 0.0)) if rb is None else (rb[0], rb[1])
            out[f"len{i}"] = (lo, hi)
        val["domain_hi"] = frozenset(domain_hi)
        return out

    def param_vector(self, val):
        return np.array([float(val[k]) for k in _param_keys(self.shape)])

    # -- solve ---------------------------------------------------------------------

    def solve(self, scn, refine=None, case=0, grid=None):
        """Optimize one case (a validated Scenario of this shape) -> row dict. On the search's
        tiers (optimize.tiers) an optimum whose trajectory leaves the fast tables' domain is solved
        again on the full tables, one the coarse slow steps do not resolve with N_SEMI steps (the
        row's solve_ms: both solves). grid: the case's initial-guess grid (X, objective,
        violation, apsis extra, and None or the dense-length grid (X, objective, violation, its
        number of lengths)) as self.grid gives them, already evaluated (the batch's:
        BatchSearch.solve's grids), else evaluated here."""
        row = self._solve(scn, refine, case, grid)
        sh = tiers.retry(self.shape, row)
        if sh is None:
            return row
        again = self.cache.get(sh).solve(scn, refine=refine, case=case)
        again["solve_ms"] = again.get("solve_ms", 0.0) + row.get("solve_ms", 0.0)
        return again

    def _solve(self, scn, refine, case, grid=None):
        t0 = time.perf_counter()
        sh = self.shape
        base = {"case": case, "objective_name": sh.objective, "method": sh.method}
        if sh.objective in ("min_epsilon", "max_radius") and not (sh.tmax or sh.fixed_time):
            return _row_fail(base, "failed", f"{sh.objective} needs target.max_days (a time limit) "
                             "or target.days (a fixed time of flight)", t0)
        val, bounds = self.case_values(scn)
        refine = refine_of(scn, refine)
        if sh.target == "body":
            return self._solve_planet(scn, val, bounds, base, t0, refine)
        extra = []                              # the apsis arrivals (arrivals.join): more starts only
        if grid is None:
            X, obj, viol = self.grid(val, bounds, extra=extra)
            pre = None
        else:
            X, obj, viol, extra, pre = grid
        dense_of = {}                           # the dense-length grid (claims.dense_lengths), once

        def dense(n):
            if n not in dense_of:
                dense_of[n] = pre[:3] if pre is not None and pre[3] == n else self.grid(val, bounds, n_len=n)
            return dense_of[n]
        rescued = None                          # what the rescue starts gave (claims.rescue)
        judged = None                           # the numeric judge's verdict (claims.certify_unreachable)
        if sh.target == "point":
            # the target's polar angle is fixed modulo whole revolutions: solve for each
            # revolution count the grid reaches (fewest first) and keep the best
            nrev = np.round((self._phi_of(X, val) - val["phi_t"]) / (2 * np.pi))
            counts = sorted({int(n) for n in nrev[np.isfinite(nrev)] if n >= 0})[:POINT_REVS_MAX] or [0]
            tries = []
            for n in counts:
                vn = dict(val, phi_t=val["phi_t"] + 2 * np.pi * n)
                on, gn = self.evaluate(X, vn)
                if np.isfinite(gn).any():
                    tries.append((vn, on, gn) + self._solve_starts(vn, bounds, X, on, gn, scn)[:3])
            if not tries:
                return _row_fail(base, "failed", "the analytic model is undefined on the whole grid "
                                 "(check bounds and the initial orbit)", t0)
            sign = sense(sh.objective)
            val, obj, viol, best, starts, t_nlp = min(
                tries, key=lambda tr: (tr[3][0], sign * self._describe(tr[3][3], tr[0], scn)["objective"]))
        else:
            if not np.isfinite(viol).any():
                return _row_fail(base, "failed", "the analytic model is undefined on the whole grid "
                                 "(check bounds and the initial orbit)", t0)
            judged = claims.certify_unreachable(self, val, bounds, X, viol, scn, dense=dense)   # the numeric judge
            if judged is not None and judged.unreachable:
                return self._certified_row(base, scn, val, bounds, judged, t0)
            Xg, tg, vg = arrivals.with_extra(X, obj, viol, extra)   # the grid's times (t_ref 1 before set_refs)
            best, starts, t_nlp, one = self._solve_starts(val, bounds, X, obj, viol, scn)
            # `one`: what a single start has so far (the first start's record). The claims' steps
            # below run when it has not converged, whatever the other starts gave, and their best
            # joins the multistart's: more starts never end worse than one (a radius case measured:
            # one start failed, its rescue found 2511.6 days; with multistart 3 a second start
            # converged to 2529.2 days and no rescue ran)
            n_dense = claims.dense_for(sh, val, bounds, viol) if one[0] else 0
            if n_dense:                       # before a claim: the revolutions resolved (claims doc)
                Xd, _od, vd = dense(n_dense)
                if np.isfinite(vd).any() and np.min(vd) <= claims.CLAIM_VMIN:
                    X, viol = Xd, vd
            if one[0] and np.min(viol) <= claims.CLAIM_VMIN:    # the grid nearly reaches it: more starts
                if judged is None:
                    judged = claims.certify_unreachable(self, val, bounds, X, viol, scn, near=True)
                    if judged is not None and judged.unreachable and best[0]:
                        return self._certified_row(base, scn, val, bounds, judged, t0, (best, starts, t_nlp))
                one, more, t_nlp, rescued = claims.rescue(self, val, bounds, X, viol, one, starts[:1], t_nlp)
                starts = starts + more[1:]
            if one[0] and judged is not None and judged.in_box is not None:   # the judge arrives: from there
                one, more, t_nlp = claims.judge_start(self, val, bounds, judged, one, starts, t_nlp)
                starts = more
            best = min(best, one, key=lambda rec: rec[:3])
            if not best[0]:                   # a later arrival than the grid's: one more start
                x0 = arrivals.better_start(sh, Xg, tg, vg, best[2] * val["t_ref"], starts)
                if x0 is not None:
                    rec, starts, t_nlp = self._one_start(x0, val, bounds, starts, t_nlp)
                    best = min(best, rec, key=lambda r: r[:3])
            x0 = seam_start(sh, best[3], *box(sh, bounds)) if not best[0] else None
            if x0 is not None:                # an angle on the seam of its whole-turn box: across it
                rec, starts, t_nlp = self._one_start(x0, val, bounds, starts, t_nlp)
                best = min(best, rec, key=lambda r: r[:3])
        vmin = float(np.min(viol))
        pv = self.param_vector(val)
        bad, v, fo, xs, st = best
        row = dict(base)
        row.update(self._describe(xs, val, scn))
        row.update(self._solver_columns(xs, val, bounds, st, t_nlp, len(starts)))
        gv = np.array(self.g_fun(xs, pv)).ravel()
        viol_final = float(max_violation(gv, self.lbg, self.ubg))
        if bad:
            status = st.get("return_status", "")
            if status in ("Infeasible_Problem_Detected", "Restoration_Failed", "Local_Infeasibility") \
                    or vmin > 0.05 or viol_final > 1e-3:
                row["status"] = "infeasible"
                row["message"] = self._infeasible_reason(scn, val, X, viol, vmin, status) + \
                    claims.rescue_note(rescued)
                if claims.domain_limited(self, val, bounds, X):
                    row["status"] = "outside_domain"
                    row["message"] = claims.domain_message(self, val)
                if judged is not None and judged.in_box is not None:     # never infeasible where it arrives
                    row["status"] = "outside_domain"
                    row["message"] = claims.judge_message(self, val, judged, len(starts))
            else:
                row["status"] = "failed"
                row["message"] = f"{sh.solver}: {status or 'no convergence'} (constraint violation {viol_final:.2e})"
        else:
            row["status"] = "optimal"
            row["message"] = ""
        mark_outside_domain(row)
        self._numeric_check(row, xs, val, scn)
        if row["status"] == "optimal":
            self.validity(row, xs, val, scn)
        else:
            row.update(valid=False, validity=f"no solution ({row['status']})")
        if refine and row["status"] == "optimal":
            self._refine(row, xs, val, scn, pv)
        row["solve_ms"] = (time.perf_counter() - t0) * 1e3
        return row

    def _solver_columns(self, xs, val, bounds, st, t_nlp, n_starts):
        """The row's solver columns of the final point xs (st: IPOPT's stats, {} if not run)."""
        return {"iterations": int(st.get("iter_count", -1)), "solver_status": st.get("return_status", ""),
                "nlp_solve_ms": 1e3 * t_nlp, "starts": n_starts,
                "t_nlp_eval_ms": 1e3 * sum(float(v) for k, v in st.items() if k.startswith("t_proc_nlp")),
                "on_bounds": on_bounds(self.shape, xs, *box(self.shape, bounds), val.get("domain_hi", ()))}

    def _certified_row(self, base, scn, val, bounds, judged, t0, solved=None):
        """The infeasible row of a numerically certified out-of-reach case (claims.certify_unreachable):
        the closest point described -- the grid's, or IPOPT's where a start was solved (solved =
        (best record, starts, NLP seconds) of _solve_starts) -- and no rescue starts."""
        X, viol, note = judged.X, judged.viol, judged.note
        j = int(np.nanargmin(viol))
        if solved is None:
            xs, st, n_starts, t_nlp = X[j], {}, 0, 0.0
            self.set_refs(val, xs)
        else:
            (_bad, _v, _fo, xs, st), starts, t_nlp = solved
            n_starts = len(starts)
        status = st.get("return_status", "not run")
        row = dict(base)
        row.update(self._describe(xs, val, scn))
        row.update(self._solver_columns(xs, val, bounds, st, t_nlp, n_starts),
                   iterations=int(st.get("iter_count", 0)), solver_status=f"numeric certificate (IPOPT: {status})",
                   status="infeasible")
        row["message"] = self._infeasible_reason(scn, val, X, viol, float(viol[j]), status, solver="IPOPT") + note
        self._numeric_check(row, xs, val, scn)
        row.update(valid=False, validity="no solution (infeasible)")
        row["solve_ms"] = (time.perf_counter() - t0) * 1e3
        return row

    def _solve_starts(self, val, bounds, X, obj, viol, scn):
        """IPOPT from the best grid points (multistart) -> (best record, starts, NLP seconds, the
        first start's record: a single start's answer); record = (not converged, violation, scaled
        objective, x, solver stats). Sets val's scales."""
        sh = self.shape
        vmin = float(np.min(viol))
        cand = np.nonzero(viol <= vmin + 0.05)[0]
        order = cand[np.argsort(obj[cand])]
        starts = [X[order[0]]]
        ms = scn.model.optimize.multistart if scn.model.optimize else 1
        for j in order[1:]:
            if len(starts) >= ms:
                break
            if all(np.max(np.abs(X[j] - s)) > 1e-9 for s in starts):
                starts.append(X[j])
        self.set_refs(val, X[order[0]])
        lbx, ubx = box(sh, bounds)
        best = first = None
        t_nlp = 0.0
        for x0 in starts:
            xs, ok, v, fo, st, ms = self._nlp(x0, val, lbx, ubx)
            t_nlp += ms / 1e3
            rec = (not ok, 0.0 if ok else v, fo, xs, st)
            first = rec if first is None else first
            if best is None or rec[:3] < best[:3]:
                best = rec
        return best, starts, t_nlp, first

    def _one_start(self, x0, val, bounds, starts, t_nlp):
        """One more IPOPT start -> (its record, starts, NLP seconds)."""
        xs, ok, v, fo, st, ms = self._nlp(x0, val, *box(self.shape, bounds))
        return (not ok, 0.0 if ok else v, fo, xs, st), list(starts) + [x0], t_nlp + ms / 1e3

    # -- planet targets ------------------------------------------------------------

    def _nlp(self, x0, val, lbx, ubx, warm=None):
        """One IPOPT/sqpmethod solve -> (x, ok, violation, objective, stats, ms); stats["lam"]: the
        multipliers (lam_x, lam_g) at x, which warm hands back to warm_solver (IPOPT shapes only)."""
        pv = self.param_vector(val)
        ts = time.perf_counter()
        cb = getattr(self, "_cb", None)
        if cb is not None:
            cb.it, cb.interrupted, cb.f_min = 0, False, np.inf
        solver, more = (self.solver, {}) if warm is None else \
            (self.warm_solver, {"lam_x0": warm[0], "lam_g0": warm[1]})
        r = solver(x0=np.clip(x0, lbx, ubx), p=pv, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg, **more)
        if cb is not None and cb.interrupted:
            # Ctrl-C inside the iteration callback: CasADi swallows the KeyboardInterrupt (the
            # callback asked IPOPT to stop); re-raise it here so the case is not a row
            raise KeyboardInterrupt
        ms = 1e3 * (time.perf_counter() - ts)
        st = dict(solver.stats(), lam=(np.array(r["lam_x"]).ravel(), np.array(r["lam_g"]).ravel()))
        gv = np.array(r["g"]).ravel()
        v = float(max_violation(gv, self.lbg, self.ubg))
        ok = st.get("success", False) or st.get("return_status") in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        return np.array(r["x"]).ravel(), bool(ok and v < FEAS_TOL), v, float(r["f"]), st, ms

    def _phi_of(self, X, val):
        sh = self.shape
        q = quantities(sh, [X[:, i] for i in range(X.shape[1])],
                        [np.full(len(X), v) for v in self.param_vector(val)])
        phi = 0.0
        for i, kind in enumerate(sh.arcs):
            phi = phi + (q[f"len{i}"] / q["eps"] if kind == "thrust" else q[f"len{i}"])
        return np.broadcast_to(phi, (len(X),))

    def set_refs(self, val, x0):
        """Objective scales from the guess (parameters, so one NLP serves every case)."""
        e = self.end_values(x0, dict(val, t_ref=1.0, r_ref=1.0, dv_ref=1.0))
        val.update({k: float(v) for k, v in refs_of(e).items()})

    def end_values(self, x, val):
        v = np.array(self.end_fun(x, self.param_vector(val))).ravel()
        return dict(zip(("u", "du", "k", "t", "phi", "dv", "ec", "es", "psi", "lon"), v))

    def values(self, x, val):
        """All quantities (numbers) at the decision vector x."""
        q = dict(val)
        for i, key in enumerate(self.shape.free):
            q[key] = float(x[i])
        if "eps" in self.shape.free:
            q["eps"] = math.exp(q["eps"])
        if self.shape.target == "body":
            u, du, k = (float(v) for v in launch_state(q))
            f0, e0, w0 = (float(v) for v in elements_from_state(u, du, k))
            q.update(u0=u, du0=du, k0=k, f0=f0, e0=e0, w0=w0)
        return q
