"""The report step: a solved decision vector -> the row's numbers, the numeric re-check
(miss_numeric), the domain of validity and the expected error."""
from __future__ import annotations

import dataclasses
import re
import time

import numpy as np

from ..constants import days_from_t, kms_from_v, propellant_kg, time_unit_days
from ..core.elements import direction_cosines, elements_from_state, state_from_elements
from ..problem import Arc, Direction, Problem, State
from .model import arc_inputs
from .model3d import launch_psi, plane_state
from .options import (
    ERR_SEMI3_R,
    ERR_SEMI3_T,
    ERR_SEMI_R,
    ERR_SEMI_T,
    ERR_HYBRID_EPS_E,
    ERR_LIN_E2,
    ERR_SECOND,
    ERR_SECOND_E2,
    MODEL_FRAC,
    VALIDITY_POINTS,
)
from .shape import err_first, err_semi, on_bound
from . import tiers


class Report:
    """Optimizer methods: The report step: a solved decision vector -> the row's numbers, the numeric re-check"""

    def expected_error(self, eps, e_max, scale, eps_local=None):
        """The method's expected numeric miss [target units] at eps with eccentricity up to e_max on
        the arc, at distance scale `scale` (module constants ERR_*; docs/notes/thesis-check.md §4, 5.2).
        semi and semi3's r term is at least its measure in the largest local thrust/gravity ratio
        eps r^(2-alpha) on the arc (eps_local; eps where unknown), the expansion's own small
        parameter, with coefficients measured per alpha (shape.err_semi, options.ERR_SEMI3_R_LAM)."""
        m = self.shape.method
        lam = float(eps_local) if eps_local is not None and np.isfinite(eps_local) else eps
        if m == "first":
            rel = err_first(e_max) * eps
        elif m == "linear":
            rel = err_first(e_max) * eps + ERR_LIN_E2 * e_max ** 2
        elif m == "semi":
            rel = max(ERR_SEMI_R * eps ** 2, err_semi(2, self.shape.alpha) * lam ** 2) + ERR_SEMI_T * eps
        elif m == "semi3":
            rel = max(ERR_SEMI3_R * eps ** 3, err_semi(3, self.shape.alpha) * lam ** 3) + ERR_SEMI3_T * eps ** 2
        elif self.shape.hybrid:
            rel = ERR_SECOND * eps ** 2 + ERR_HYBRID_EPS_E * eps * e_max
        else:
            rel = ERR_SECOND * eps ** 2 + ERR_SECOND_E2 * e_max ** 2
        return rel * scale

    def _domain(self, x, val, scn):
        """(warnings, e_max, eps_local_max or None, end or None) of the optimum's analytic
        re-propagation; end = (r, t) where it reached the optimum's phi_end (the method's own step
        rule, not the NLP's fixed slow steps: validity compares the two)."""
        from .. import analytic
        reasons, e_max, eps_local, end = [], 0.0, None, None
        try:
            pr = self.problem_at(x, val, scn)
            if self.shape.frame3d:           # the NLP's launch in the orbit plane (model3d.plane_state)
                s0 = pr.initial
                _u, du, k, _psi, dpsi = plane_state(s0.u, s0.du, s0.k, s0.psi, s0.dpsi)
                pr = dataclasses.replace(pr, initial=dataclasses.replace(s0, du=du, k=k, dpsi=dpsi))
            tr = analytic.propagate(pr, points=VALIDITY_POINTS, method=self.shape.method, settings=self.settings)
            reasons += list(tr.warnings)
            if tr.status == "escape":
                reasons.append(tr.message)
            if len(tr.u):
                e_max = float(np.nanmax(elements_from_state(tr.u, tr.du, tr.k, tr.phi)[1]))
                eps_local = float(np.nanmax(tr.extra["eps_local"]))
                if tr.phi[-1] == pr.phi_end:
                    end = (1.0 / float(tr.u[-1]), float(tr.t[-1]))
        except Exception as exc:  # noqa: BLE001 -- a failed check is reported, not raised
            reasons.append(f"domain check failed: {type(exc).__name__}: {exc}")
        return reasons, e_max, eps_local, end

    def validity(self, row, x, val, scn, domain=None):
        """Columns valid (bool) and validity (text) of an optimal row: the method's domain checks on
        the optimum (astral.analytic.propagate: local thrust/gravity ratio above Settings.local_eps_max,
        e^2 > eps for the linearized methods, analytic escape) and miss_numeric against the
        method's expected error (expected_error). The status stays optimal (the NLP converged).
        domain: the domain checks' (warnings, e_max, eps_local_max, end) computed already for many
        optima at once (batch_validity.domain_columns), instead of the re-propagation here.
        model_diff: the relative difference of the row's analytic end (r_end, t_end: the NLP's
        model, its slow solution in a fixed number of steps, options.N_SEMI / N_FIRST) from the
        re-propagation's (the method's own step rule); above MODEL_FRAC of the method's expected
        error the row's analytic numbers are not the method's and the row is not valid.
        On the fast table tier the row also keeps the trajectory's largest e (tiers.E_KEY, for
        tiers.certified; removed before the row leaves the optimizer)."""
        sh = self.shape
        reasons = []
        if domain is None:
            domain = self._domain(x, val, scn)
        warnings, e_max, eps_local, end = domain
        if tiers.is_fast(sh):
            row[tiers.E_KEY] = float(e_max)
        reasons += warnings
        if eps_local is not None:
            row["eps_local_max"] = eps_local
        if sh.method == "second" and not sh.hybrid and e_max ** 2 > row["epsilon"]:
            reasons.append(f"eccentricity too large for the linearized U0 of the second approximation: "
                           f"e^2 > eps (e up to {e_max:.3g}, eps = {row['epsilon']:.3g}); use --method first")
        scale = row.get("r_end", 1.0) if sh.target in ("radius", "point", "body") else 1.0
        scale = max(float(scale), 1.0) if np.isfinite(scale) else 1.0
        exp = self.expected_error(float(row["epsilon"]), e_max, scale, eps_local)
        row["expected_error"] = exp
        if end is not None and np.isfinite(row.get("r_end", np.nan)) and np.isfinite(row.get("t_end", np.nan)):
            d = max(abs(float(row["r_end"]) - end[0]) / scale, abs(float(row["t_end"]) - end[1]) / max(abs(end[1]), 1e-300))
            row["model_diff"] = d
            if sh.steps:                # the search's coarse steps: certified on this (optimize.tiers)
                row[tiers.STEPS_KEY] = d / (exp / scale) if exp > 0 else np.inf
            if not d <= MODEL_FRAC * exp / scale:
                reasons.append(f"the NLP's analytic end (its slow solution in a fixed number of steps) differs "
                               f"from the {sh.method} method's converged one by {d:.2g} (relative), more than "
                               f"{MODEL_FRAC:g} of the method's expected error: the analytic numbers are not "
                               f"the method's here (a long or near-escape thrust arc)")
        mn = row.get("miss_numeric", np.inf)
        big = not (mn <= exp)
        if big:
            reasons.append(f"miss_numeric {mn:.3g} exceeds the {sh.method} method's expected error "
                           f"{exp:.3g} at eps = {row['epsilon']:.3g}, e up to {e_max:.2g}")
        sc = scn.model.spacecraft
        if sc is not None and sc.dry_mass_kg is not None and row.get("propellant_kg", 0.0) > sc.mass_kg - sc.dry_mass_kg:
            reasons.append(f"the propellant {row['propellant_kg']:.4g} kg exceeds mass_kg - dry_mass_kg = "
                           f"{sc.mass_kg - sc.dry_mass_kg:.4g} kg: the engine would stop before the end")
        row["valid"] = not reasons
        row["validity"] = "; ".join(reasons) if reasons else "ok"
        if big:
            row["message"] = (row.get("message", "") + "; the analytic optimum is off the real trajectory "
                              "by more than the method's error: use --refine (numeric shooting)").lstrip("; ")

    def _infeasible_reason(self, scn, val, X, viol, vmin, status, solver=None):
        """A user-readable reason why the target is out of reach (solver: who found it; the
        Shape's NLP solver by default)."""
        sh = self.shape
        what = target_label(sh, val)
        lim = [f"the free variables' bounds ({', '.join(sh.free)})",
               "the analytic domain (slow angle eps*phi below the analytic escape, "
               f"eta*phit <= {self.phit_esc:.4g}, phit <= {self.phit_max:.4g})"]
        if sh.tmax:
            lim.append(f"max_days = {scn.model.target.max_days:g}")
        return (f"{what} not reachable within {', '.join(lim)}: the closest grid point misses the "
                f"scaled target by {vmin:.3g}; {solver or sh.solver}: {status or 'no feasible point'}")

    def problem_at(self, x, val, scn):
        """The Problem (numeric propagator input) at the decision vector x."""
        sh = self.shape
        q = self.values(x, val)
        arcs = [Arc(phi_len, None if d is None else Direction(*(float(c) for c in d), frame=sh.thrust_frame))
                for d, phi_len in arc_inputs(sh, q)]
        dpsi0 = 0.0
        if sh.target == "body":
            u, du, k = q["u0"], q["du0"], q["k0"]
            dpsi0 = float(launch_psi(q, u / k ** 0.5)[1])     # a launch out of the ecliptic (model3d)
        else:
            u, du, k = (float(v) for v in state_from_elements(q["f0"], q["e0"], q["w0"]))
        phi_end = sum(a.phi_len for a in arcs)
        return Problem(alpha=sh.alpha, eps=q["eps"], arcs=tuple(arcs), initial=State(u, du, k, 0.0, 0.0, dpsi0),
                       phi_end=phi_end, r0_au=scn.model.model.r0_au, name=scn.name)

    def _miss(self, u, du, k, t, phi, val):
        """Distance from the target (r0 units for radius/point, elements for orbits)."""
        if self.shape.target == "body":
            return self.body_miss(u, du, k, t, phi, val)[0]
        return float(miss_of(self.shape, u, du, k, phi, val))

    def _describe(self, x, val, scn):
        sh = self.shape
        q = self.values(x, val)
        e = self.end_values(x, val)
        miss = self._miss(e["u"], e["du"], e["k"], e["t"], e["lon"], val)     # lon: phi unless 3-D
        row = {k: float(v) for k, v in describe_columns(sh, q, e, time_unit_days(scn.model.model.r0_au), miss,
                                                                 scn.model.model.r0_au).items()}
        sc, r0_au = scn.model.spacecraft, scn.model.model.r0_au
        if sh.objective == "min_dv" and sc is not None:      # the propellant of the thrust's delta-v
            row["dv_kms"] = float(kms_from_v(row["dv"], r0_au))
            row["propellant_kg"] = float(propellant_kg(row["dv"], sc.mass_kg, sc.isp_s, r0_au))
        return row

    def _numeric_end(self, x, val, scn):
        return numeric_end_states([self.problem_at(x, val, scn)], self.settings)[0]

    def _numeric_check(self, row, x, val, scn):
        try:
            end, msg = self._numeric_end(x, val, scn)
        except Exception as exc:  # noqa: BLE001 -- a failed check is reported, not raised
            end, msg = None, f"{type(exc).__name__}: {exc}"
        if end is None:
            row["miss_numeric"] = np.inf
            row["message"] = (row.get("message", "") + f"; numeric re-propagation: {msg}").lstrip("; ")
            return
        u, du, k, t, phi = end
        row["miss_numeric"] = self._miss(u, du, k, t, phi, val)
        row["r_end_numeric"] = 1.0 / u
        row["t_days_numeric"] = float(days_from_t(t, scn.model.model.r0_au))


def target_label(sh, val):
    """The target as the rows' messages name it ("radius 1.5", "orbit p", "flyby of mars", ...)."""
    if sh.target in ("radius", "point"):
        return f"radius {val['rf']:g}" if sh.target == "radius" else f"point r = {val['rf']:g}"
    if sh.target == "orbit":
        return "orbit " + ", ".join(sh.orbit_keys)
    return f"{sh.mode} of {val.get('body')}" if sh.target == "body" else "target"


def miss_of(sh, u, du, k, phi, q):
    """Distance from a radius, point or orbit target (r0 units for radius/point, elements for
    orbits) of end states (numbers or arrays; q: the target's values, numbers or arrays)."""
    with np.errstate(all="ignore"):
        if sh.target == "radius":
            return np.abs(1.0 / u - q["rf"])
        if sh.target == "point":
            r = 1.0 / u
            d = (r - q["rf"]) ** 2 + 4 * r * q["rf"] * np.sin(0.5 * (phi - q["phi_t"])) ** 2
            return np.sqrt(np.maximum(d, 0.0))
        if sh.target == "orbit":
            f, e, om = elements_from_state(u, du, k, phi)
            res = []
            if "p" in sh.orbit_keys:
                res.append(1.0 / f - q["p_t"])
            if "a" in sh.orbit_keys:
                res.append(1.0 / (f * (1 - e * e)) - q["a_t"])
            if "e" in sh.orbit_keys:
                res.append(e - q["e_t"])
            if "omega" in sh.orbit_keys:
                c = np.cos(om - q["w_t"])
                res.append(np.where((np.abs(c) > 0) & ~(c < 0), e * np.sin(om - q["w_t"]), e))
            return np.sqrt(sum(np.square(r_) for r_ in res))
        return 0.0 * u


def describe_columns(sh, q, e, day, miss, r0_au):
    """The row's numbers of optima (numbers or arrays, one per case): q the quantities (values),
    e the analytic end states (u, du, k, t, phi, dv), day the time unit in days
    (constants.time_unit_days of r0), miss (miss_of), r0_au the reference radius (the row's
    r0_au column: the physical scale of every nondimensional column, e.g. for plots)."""
    first = next(i for i, k in enumerate(sh.arcs) if k == "thrust") if "thrust" in sh.arcs else None
    b = q.get(f"beta{first}", 0.0 * e["u"])
    g = q.get(f"gamma{first}", 0.0 * e["u"])
    f_end, e_end, w_end = elements_from_state(e["u"], e["du"], e["k"], e["phi"])
    t_days = e["t"] * day          # constants.days_from_t
    obj = {"min_time": lambda: t_days, "min_epsilon": lambda: q["eps"], "max_radius": lambda: 1.0 / e["u"],
           "min_dv": lambda: e["dv"], "min_vinf": lambda: q["vinf"] * q["V_kms"],
           "feasible": lambda: 0.0 * e["u"]}[sh.objective]()
    eta, zeta, xi = direction_cosines(b, g)
    row = {"objective": obj, "angle_deg": np.degrees(b), "eta": eta, "zeta": zeta, "xi": xi, "epsilon": q["eps"],
           "alpha": sh.alpha + 0.0 * e["u"], "f0": q["f0"], "e0": q["e0"], "omega0_deg": np.degrees(q["w0"]),
           "phi_end": e["phi"], "revs": e["phi"] / (2 * np.pi), "t_end": e["t"],
           "t_days": t_days, "r_end": 1.0 / e["u"], "miss": miss,
           "elevation_deg": np.degrees(g), "p_end": 1.0 / f_end, "e_end": e_end,
           "omega_end_deg": np.degrees(w_end), "r0_au": r0_au + 0.0 * e["u"],
           # the thrust's delta-v is part of the model only for min_dv; otherwise not computed
           "dv": e["dv"] if sh.objective == "min_dv" else np.nan + 0.0 * e["u"]}
    if len(sh.arcs) > 1:
        for i, kind in enumerate(sh.arcs):
            L = q[f"len{i}"] / q["eps"] if kind == "thrust" else q[f"len{i}"]
            row[f"arc{i}_revs"] = L / (2 * np.pi)
            if kind == "thrust":
                row[f"arc{i}_angle_deg"] = np.degrees(q[f"beta{i}"])
    return row


def numeric_end_states(problems, settings):
    """The numeric judge of optima: [(end (u, du, k, t, phi) or None, message)] of Problems at
    their phi_end (astral.propagate.end_state: heyoka by default). One problem at a time on
    purpose: the SIMD batch (propagate.taylor_batch) agrees to 1e-14 but not bit for bit, and a
    row must not depend on which cases share its chunk."""
    from ..propagate import end_state
    out = []
    for pr in problems:
        try:
            u, du, k, t, _psi, _dpsi, phi, status = end_state(pr, settings=settings)
        except Exception as exc:  # noqa: BLE001 -- a failed check is reported, not raised
            out.append((None, f"{type(exc).__name__}: {exc}"))
            continue
        if status != "ok":
            out.append((None, f"{status} at phi = {phi:.6g}" if np.isfinite(phi) else status))
        else:
            out.append(((u, du, k, t, phi), ""))
    return out


def _iso_date(jd):
    """TDB Julian date -> ISO calendar date (nearest day)."""
    import erfa
    y, mo, d, _f = erfa.jd2cal(round(jd - 0.5) + 0.5, 0.0)
    return f"{int(y):04d}-{int(mo):02d}-{int(d):02d}"


def _row_fail(base, status, msg, t0):
    row = dict(base, status=status, message=msg, valid=False, validity=f"no solution ({status})")
    for k in ("objective", "angle_deg", "eta", "zeta", "xi", "epsilon", "alpha", "f0", "e0", "omega0_deg",
              "phi_end", "revs", "t_end", "t_days", "r_end", "miss", "miss_numeric"):
        row.setdefault(k, np.nan)
    row["solve_ms"] = (time.perf_counter() - t0) * 1e3
    return row


def outside_domain(row):
    """Why an optimum the NLP reports is not a physical answer of the model, or "" (contract:
    status outside_domain, never optimal): a flight time that is not positive and finite, an
    end orbit that is not an ellipse, a radius that is not positive. The analytic formulas are
    smooth continuations beyond their domain, so IPOPT can converge there (epsilon near 1 or
    e0 near 1 gave 'optimal' rows with t_days -4607 and -2015)."""
    t, e, r = row.get("t_end", np.nan), row.get("e_end", 0.0), row.get("r_end", np.nan)
    why = []
    if not (np.isfinite(t) and t > 0.0):
        why.append(f"the flight time is not positive (t_days = {row.get('t_days', np.nan):.4g})")
    if np.isfinite(e) and e >= 1.0:
        why.append(f"the end orbit is not an ellipse (e = {e:.4g})")
    if not (np.isfinite(r) and r > 0.0):
        why.append(f"the end radius is not positive (r = {r:.4g})")
    if not why:
        return ""
    return ("outside the model's domain: " + "; ".join(why) + " (the analytic solution was continued "
            "past its domain; check epsilon, e0 and the bounds)")


def mark_outside_domain(row):
    """An 'optimal' row whose answer is outside the model's domain becomes outside_domain."""
    why = outside_domain(row) if row.get("status") == "optimal" else ""
    if why:
        row.update(status="outside_domain", message=why, valid=False, validity=why)
    return bool(why)


#: internal decision-variable keys -> the optimize.vary / optimize.bounds names users give
_VARY_NAMES = {"vinf": "vinf_kms", "vang": "vinf_angle_deg", "vdec": "vinf_elevation_deg", "eps": "epsilon",
               "e0": "e", "w0": "omega_deg", "f0": "f"}
def vary_name(sh, key):
    """The user's name of a free variable (optimize.vary): beta{i} -> angle_deg (one arc) or
    arcs[i].angle_deg, gamma{i} -> elevation_deg, len{i} -> revs (the last arc) or arcs[i].revs."""
    m = re.fullmatch(r"(beta|gamma|len)(\d+)", key)
    if m is None:
        return _VARY_NAMES.get(key, key)
    what = {"beta": "angle_deg", "gamma": "elevation_deg", "len": "revs"}[m.group(1)]
    return what if len(sh.arcs) == 1 else f"arcs[{m.group(2)}].{what}"


def on_bounds(sh, x, lo, hi, domain_hi=()):
    """The `on_bounds` column: the free variables on a bound of their box at x, as
    'name (lower|upper)' joined by '; ' ('' for none). An optimum on a bound is the box's: a
    wider optimize.bounds entry may give a better objective -- except on a thrust arc's upper
    bound that is the analytic domain's (the escape bound of its slow angle, keys in domain_hi:
    Optimizer._bounds), which no optimize.bounds widens: 'name (upper: analytic domain)'."""
    at_lo, at_hi = on_bound(x, lo, hi)
    return "; ".join(f"{vary_name(sh, k)} ({'lower' if a else 'upper: analytic domain' if k in domain_hi else 'upper'})"
                     for k, a, b in zip(sh.free, at_lo, at_hi) if a or b)
