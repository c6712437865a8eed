"""Planet targets (flyby, rendezvous): the planet's conic on the symbols, the outer
re-osculation loop and shooting against the real ephemeris."""
from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from ..constants import days_from_t, t_from_days
from ..core.elements import physical_from_state
from ..core.numdiff import central_difference
from .model import planet_at
from .model3d import latitude_params
from .newton import max_violation
from .options import (
    BODY_EQ,
    EPOCH_STEPS,
    FEAS_TOL,
    PROJ_IT,
    PROJ_MAX,
    PROJ_TOL,
    STALE_MISS,
    HOPELESS_VIOL,
    MISS_TOL,
    N_FEAS,
    NEAR_VIOL,
    LOOSE_GAIN,
    LOOSE_VIOL,
    N_TRY,
    OUTER_MAX,
    REFINE_TOL,
    SCREEN_MARGIN,
    SCREEN_SAME,
)
from .claims import body_domain_limited, domain_message, rescue_starts
from .report import _iso_date, _row_fail, mark_outside_domain, on_bounds
from .shape import box, on_bound
from .refine_jac import planar_shot_jac
from .shooting import Memo, scaled_jac, shoot_refine
from .threed import FRAME_3D, FRAME_PLANAR, H_DAYS, analytic_miss3d, end_xyz_columns, is_3d, rotation, target_polar_in


def n_match(sh):
    """Equality conditions of a planet target: flyby 2, rendezvous 4, plus the fixed time of flight."""
    return BODY_EQ[sh.mode] + int(sh.fixed_time)


class PlanetTargets:
    """Optimizer methods: Planet targets (flyby, rendezvous): the planet's conic on the symbols, the outer"""

    def epoch_continuation(self, x, v, jd, lbx, ubx):
        """Re-solve from the optimum x on v's conic onto the conic osculating at jd through the epochs
        EPOCH_STEPS of the way (each from the previous optimum): the outer iteration's re-solve when
        the direct one fails (a 780-day Mars flyby converged on a conic osculating 385 days off its
        arrival is 0.012 AU from the real Mars there, and IPOPT stops at its iteration limit going
        there at once). -> (x, ok, stats, seconds, solves); v ends on the last conic reached."""
        jd0, t_all, n = v["jd_ref"], 0.0, 0
        st = {}
        for frac in EPOCH_STEPS:
            e = self.end_values(x, v)
            self.set_conic(v, jd0 + frac * (jd - jd0), keep=(e["t"], float(planet_at(v, e["t"])[1])))
            x1, ok, _viol, _fo, st, dt = self._nlp(x, v, lbx, ubx)
            t_all, n = t_all + dt, n + 1
            if not ok:
                return x, False, st, t_all, n
            x = x1
        return x, True, st, t_all, n

    def set_conic(self, val, jd_ref, keep=None):
        """Planet conic osculating at jd_ref into val; phi unwrapped so that phi_planet(t=0) is in
        [0, 2 pi) (keep=None) or continuous at keep = (t, phi_planet(t)) of the previous conic."""
        from .. import ephemeris
        name, r0_au = val["body"], val["r0_au"]
        r = ephemeris.state(name, jd_ref)[0]
        # velocity: central difference of the ephemeris positions (H_DAYS = 0.25 d, error ~ v (n h)^2/6, cm/s),
        # not plan94's own velocity, which is off its positions' derivative by up to 3.6 m/s (Mars)
        v = central_difference(lambda j: ephemeris.state(name, j)[0], jd_ref, H_DAYS)
        V = val["V_kms"]
        lon_ref = val["lon0"]
        if "R_dep" in val:                     # a departure frame of its own: r, v in it (threed)
            R = rotation(val)
            r, v, lon_ref = R @ r, R @ v, 0.0
        x, y = r[0] / r0_au, r[1] / r0_au                       # the frame's plane (z dropped)
        vx, vy = v[0] * ephemeris.AU_PER_DAY_KMS / V, v[1] * ephemeris.AU_PER_DAY_KMS / V
        mu = 1.0 + 1.0 / ephemeris.SUN_MASS_RATIO[name]
        # the planar conic (nondimensional; incl = 0: node = 0, so node + peri is the longitude
        # of perihelion) by the one elements-from-vectors of ephemeris
        el = ephemeris.elements_from_vectors([x, y, 0.0], [vx, vy, 0.0], mu)
        a, e = float(el.a_au), float(el.e)
        varpi = float(el.node_rad + el.peri_rad)
        val.update(pa=a, pe=e, pw=varpi - lon_ref, pM=float(el.M_rad), pn=math.sqrt(mu / a ** 3),
                   pmu=mu, pt_ref=float(t_from_days(jd_ref - val["jd_dep"], r0_au)), jd_ref=jd_ref)
        if self.shape.frame3d:                    # the latitude of the planet's real orbit (model3d)
            val.update(latitude_params(r, v, ephemeris.MU_SUN_AU3_D2, lon_ref))
            val["ptan_i"] *= val.get("incl_scale", 1.0)      # < 1 only in threed's homotopy
        if keep is None:
            ph = float(planet_at(val, 0.0)[1])
            val["pw"] -= 2 * math.pi * math.floor(ph / (2 * math.pi))
        else:
            ph = float(planet_at(val, keep[0])[1])
            val["pw"] += 2 * math.pi * round((keep[1] - ph) / (2 * math.pi))

    def body_miss(self, u, du, k, t, phi, val, psi=None):
        """(position miss [r0], velocity miss [km/s], arrival JD) of the state (u, du, k) at flight
        angle phi and time t from the true (ephemeris, ecliptic-projected) planet at the arrival epoch;
        a 3-D flyby's analytic state (psi given, Shape.frame3d): from the planet's real position."""
        jd = val["jd_dep"] + float(days_from_t(t, val["r0_au"]))
        tp = target_polar_in(val, jd)
        _r, vr, vt = physical_from_state(u, du, k)
        dv = math.hypot(vr * val["V_kms"] - float(tp.vr_kms), vt * val["V_kms"] - float(tp.vt_kms))
        if psi is not None and self.shape.frame3d:       # the in-plane velocity miss (the NLP's model)
            return analytic_miss3d(u, phi, psi, val, jd), dv, jd
        r, rp = 1.0 / u, float(tp.r_au) / val["r0_au"]
        d2 = (r - rp) ** 2 + 4.0 * r * rp * math.sin(0.5 * (phi - float(tp.phi))) ** 2   # no cancellation
        return math.sqrt(max(d2, 0.0)), dv, jd

    def _jac_g(self):
        """(x, p) -> (g, dg/dx): IPOPT's own constraint Jacobian function (no second build)."""
        if self._jg is None:
            self._jg = self.solver.get_function("nlp_jac_g") if self.solver.has_function("nlp_jac_g") \
                else ca.Function("jg", [self._x, self._p], [self._g, ca.jacobian(self._g, self._x)])
        return self._jg

    def _project(self, x, v, lbx, ubx):
        """Newton projection of an optimum onto the constraints after a small change of the target
        (the planet's re-osculated conic): minimum-norm steps over the variables off their bounds on
        the equalities and active inequalities. The objective moves by the first-order amount a
        re-solve gives (-lambda . dg, sensitivity), so the point is optimal to O(|dg|^2).
        None when the change is not small (> PROJ_MAX) or Newton does not converge."""
        pv = self.param_vector(v)
        jg = self._jac_g()
        g, J = (np.array(a, float) for a in jg(x, pv))
        g = g.ravel()
        act = (self.lbg == self.ubg) | (np.abs(g - self.ubg) < 1e-7) | (np.abs(g - self.lbg) < 1e-7)
        res = lambda gg: np.where(self.lbg == self.ubg, gg - self.lbg, np.where(
            np.abs(gg - self.ubg) < np.abs(gg - self.lbg), gg - self.ubg, gg - self.lbg))[act]
        if not act.any() or np.max(np.abs(res(g))) > PROJ_MAX:
            return None
        at_lo, at_hi = on_bound(x, lbx, ubx)
        free = ~(at_lo | at_hi)
        for _ in range(PROJ_IT):
            r = res(g)
            if np.max(np.abs(r)) < PROJ_TOL:
                break
            dx = np.zeros_like(x)
            dx[free] = -np.linalg.lstsq(J[np.ix_(act, free)], r, rcond=None)[0]
            x = np.clip(x + dx, lbx, ubx)
            g, J = (np.array(a, float) for a in jg(x, pv))
            g = g.ravel()
        viol = np.maximum(self.lbg - g, 0) + np.maximum(g - self.ubg, 0)
        if not np.all(np.isfinite(g)) or np.max(np.abs(res(g))) >= PROJ_TOL or np.max(viol) > FEAS_TOL:
            return None
        return x

    def _solve_body(self, scn, val, bounds, base, t0, refine, start=None):
        """Flyby / rendezvous of a planet at the arrival epoch (module doc): grid -> revolution
        counts N -> per N, a screening solve of the cheap `linear` NLP, then the method's NLP from
        the screened point -> the planet's conic re-osculated at the arrival
        epoch, the optimum projected onto the new target (or re-solved when the change is large).
        start = (x, N): solve from x with N planet revolutions instead of the grid's candidates."""
        sh = self.shape
        name, need = val["body"], n_match(sh)
        three_d = is_3d(scn)
        base.update(departure=val["departure"], target_body=name, mode=sh.mode,
                    frame=FRAME_3D if three_d else FRAME_PLANAR)
        if three_d:                         # the frame the rows' elevations are in (thrust.frame)
            base["thrust_frame"] = sh.thrust_frame
        what = {"flyby": "position (r, phi)", "rendezvous": "position and velocity (r, phi, v_r, v_t)"}[sh.mode]
        if sh.fixed_time:                  # the arrival is fixed: departure + target.days
            jd_arr = val["jd_dep"] + float(days_from_t(val["t_t"], val["r0_au"]))
            base.update(arrival=_iso_date(jd_arr), arrival_jd=jd_arr)
            what = what[:-1] + ", t)"
        if len(sh.free) < need:
            hint = ("angle_deg, vinf_kms, vinf_angle_deg" if sh.mode == "flyby" else
                    "vinf_kms, vinf_angle_deg and thrust arcs with their own angles and lengths "
                    "(thrust.arcs thrust-coast-thrust; vary arcs[i].angle_deg, arcs[i].revs)")
            return _row_fail(base, "infeasible", f"a {sh.mode} of {name} matches {need} conditions ({what}) "
                             f"but only {len(sh.free)} variable(s) are free ({', '.join(sh.free)}); "
                             f"free more in optimize.vary, e.g. {hint}", t0)
        pre = self._pre()
        ms = scn.model.optimize.multistart if scn.model.optimize else 1
        # dense arc lengths with multistart, and for inward transfers (their braking arc's length
        # picks the family: Earth-Mercury 2031 flybys 8-23 % shorter, docs/scenario.md)
        inward = bool(val.get("inward"))
        X, obj, viol, Ns = self.grid(val, bounds, with_n=True, dense_lengths=ms > 1 or inward)
        if not np.isfinite(viol).any():
            return _row_fail(base, "failed", "the analytic model is undefined on the whole grid "
                             "(check bounds and the departure)", t0)
        vmin = float(np.min(viol))
        cands = self._candidates(X, obj, viol, Ns, ms)
        stages = [(cands, X, viol, Ns)]              # (starts, and the grid their rescue starts come from)
        if ms > 1 and not inward and start is None:
            # multistart first runs the single start's search (its candidates and, when none of them
            # converges, its rescue starts), then the dense grid's other starts: more starts never end
            # worse than one. (The dense grid's least violation is lower, so its window can leave out
            # the family the default grid starts in, and a worse dense start that converges skipped
            # the rescue that finds it: the 3-D Mars window's 2030-08-10 / 08-20 / 09-19 went from 789 /
            # 787 / 320 days with one start to 826 / 830 / 390 with multistart 3, measured)
            X1, obj1, viol1, Ns1 = self.grid(val, bounds, with_n=True)
            if np.isfinite(viol1).any():
                single = self._candidates(X1, obj1, viol1, Ns1, 1)
                seen = [x for c in single for x in c[2]]
                more = []
                for o, N, starts, extra in cands:    # the dense grid's starts not among them
                    keep = [k for k, x in enumerate(starts) if not any(np.array_equal(x, y) for y in seen)]
                    if keep:
                        more.append((o, N, [starts[k] for k in keep],
                                     {i: extra[k] for i, k in enumerate(keep) if k in extra}))
                stages = [(single, X1, viol1, Ns1), (more, X, viol, Ns)]
                cands = single + more
        if start is not None:                        # a given start (threed: the planar optimum), N
            cands = [(0.0, float(start[1]), [np.asarray(start[0], float)], {})]
            stages = [(cands, X, viol, Ns)]
        lbx, ubx = box(sh, bounds)
        unscaled = lambda v: {"min_time": v["t_ref"], "min_dv": v["dv_ref"], "min_vinf": v["vinf_ref"]}.get(
            sh.objective, 1.0)
        ranked = sh.objective in ("min_time", "min_dv")
        best, t_nlp, n_solves, n_screen, solved_n = None, 0.0, 0, 0, set()
        screened = []                                # (N, screened optimum) of the starts screened so far
        # semi and semi3 are solved from the start itself (from the screened point they land in other
        # families: the Mars window's 2030-08-30 458.7 against 769.2 days, and 07-11..07-31 infeasible)
        screen_only_merges = sh.method in ("semi", "semi3")

        def solve_from(x0, v, N):
            nonlocal best, t_nlp, n_solves
            e0 = self.end_values(x0, v)              # the conic osculating at this start's arrival epoch
            if np.isfinite(e0["t"]) and 0.0 < e0["t"]:
                v = dict(v)
                self.set_conic(v, v["jd_dep"] + float(days_from_t(e0["t"], v["r0_au"])),
                                keep=(e0["t"], float(planet_at(v, e0["t"])[1])))
            x, ok, viol_x, fo, st, dt = self._nlp(x0, v, lbx, ubx)
            t_nlp, n_solves = t_nlp + dt, n_solves + 1
            if sh.frame3d and not ok:            # again with the start's elevation on the latitude
                xf = self._fit_latitude(x0, v, lbx, ubx)
                if xf is not x0:
                    xr, okr, viol_r, fr, str_, dr = self._nlp(xf, v, lbx, ubx)
                    t_nlp, n_solves = t_nlp + dr, n_solves + 1
                    if okr or viol_r < viol_x:
                        x, ok, viol_x, fo, st = xr, okr, viol_r, fr, str_
            rec = (not ok, viol_x if not ok else 0.0, fo * unscaled(v), x, st, v, N)
            if best is None or rec[:3] < best[:3]:
                best = rec
            if ok:
                solved_n.add(N)

        for cands_g, Xg, viol_g, Ns_g in stages:
            vmin_g = float(np.min(viol_g))
            for o_grid, N, starts, extra in cands_g:
                have = best is not None and not best[0]
                if have and ranked and o_grid > 1.5 * best[2]:
                    continue                         # this N's grid best is clearly worse than an optimum found
                v = dict(val, pN=2 * np.pi * N)
                self.set_refs(v, starts[0])
                for k, x0 in enumerate(starts):
                    if k in extra and best is not None and not best[0] and ranked and extra[k] >= best[2]:
                        continue                     # a farther start that promises nothing better
                    if pre is not None:              # screen with the cheap model (ms), then the method's NLP
                        xl, okl, _vl, fl, _stl, dl = pre._nlp(x0, v, lbx, ubx)
                        t_nlp, n_screen = t_nlp + dl, n_screen + 1
                        if okl and any(n == N and np.max(np.abs(xl - y)) <= SCREEN_SAME for n, y in screened):
                            continue                 # the screen lands where an earlier start's did: one basin,
                                                     # solved already (the window's later dates: 2 starts -> 1)
                        if okl:
                            screened.append((N, xl))
                        have = best is not None and not best[0]
                        if screen_only_merges:
                            pass                     # the screen only merges: solved from x0 itself
                        elif okl and have and ranked and fl * unscaled(v) > (1.0 + SCREEN_MARGIN) * best[2]:
                            continue
                        elif okl:
                            x0 = xl                  # (the linear model fails where second succeeds: no skip otherwise)
                        elif not have and vmin_g > HOPELESS_VIOL:
                            continue                 # far from the target on the whole grid and unreachable by the screen
                    # exploratory start: stop early when it stalls off the target -- the expensive methods'
                    # whatever its objective; semi's (a cheap NLP: stopping its slow starts lost the
                    # 770-817-day family of the Mars window) only once an optimum is known and the start's
                    # objective has stayed SCREEN_MARGIN above it all along (the window's later N = 1 starts: at
                    # least 909-992 days in their first STALL_IT iterations against 770-813, and all ended
                    # infeasible after 32-133 iterations; its later N = 0 starts dip to 35-300 days)
                    have = best is not None and not best[0]
                    self.stall_above = -np.inf if sh.method not in ("semi", "semi3") else \
                        (1.0 + SCREEN_MARGIN) * best[2] / unscaled(v) if have and ranked and best[2] > 0 else None
                    solve_from(x0, v, N)
                    self.stall_above = None
            # no start converged, the grid nearly reaches it: more starts -- not again for a given start on
            # the same problem (threed's retry from the planar optimum: the full search's rescue starts
            # failed there already, deterministically; a homotopy step, incl_scale < 1, is another problem)
            again = start is not None and val.get("incl_scale", 1.0) == 1.0
            if (best is None or best[0]) and vmin_g <= HOPELESS_VIOL and not again:
                for x0 in rescue_starts(sh, Xg, viol_g, [s for c in cands_g for s in c[2]]):
                    i0 = int(np.argmin(np.max(np.abs(Xg - x0), axis=1)))
                    v = dict(val, pN=2 * np.pi * float(Ns_g[i0]))
                    self.set_refs(v, x0)
                    solve_from(x0, v, float(Ns_g[i0]))
        if best is None:                             # every start screened out: the grid's closest point, once
            o_grid, N, starts, _x = min(cands, key=lambda c: c[0]) if cands else (0.0, 0.0, [X[int(np.argmin(viol))]], {})
            v = dict(val, pN=2 * np.pi * N)
            self.set_refs(v, starts[-1])
            solve_from(starts[-1], v, N)
        # the winner: re-osculate the planet's conic at the arrival epoch, project (or re-solve)
        bad, _v, fo, x, st, v, N = best
        outer = projections = 0
        ok = not bad
        v = dict(v)
        while ok and outer < OUTER_MAX:
            e = self.end_values(x, v)
            miss, _dv, jd = self.body_miss(e["u"], e["du"], e["k"], e["t"], e["lon"], v, psi=e["psi"])
            if miss < MISS_TOL:
                break
            v_prev = dict(v)
            self.set_conic(v, jd, keep=(e["t"], float(planet_at(v, e["t"])[1])))
            outer += 1
            xp = self._project(x, v, lbx, ubx)
            if xp is not None:
                x, projections = xp, projections + 1
                continue
            # warm-started from the last solve's multipliers (IPOPT shapes); cold again where that fails
            lam = st.get("lam") if sh.solver == "ipopt" else None
            x1, ok1, viol1, fo1, st1, dt = self._nlp(x, v, lbx, ubx, warm=lam)
            t_nlp, n_solves = t_nlp + dt, n_solves + 1
            if not ok1 and lam is not None:
                x1, ok1, viol1, fo1, st1, dt = self._nlp(x, v, lbx, ubx)
                t_nlp, n_solves = t_nlp + dt, n_solves + 1
            if not ok1:              # continuation in the conic's epoch, from the previous one to jd
                x1, ok1, st1, dt, n = self.epoch_continuation(x, v_prev, jd, lbx, ubx)
                t_nlp, n_solves = t_nlp + dt, n_solves + n
                if not ok1:
                    break
                v = v_prev
            x, st = x1, st1
        bad, xs = not ok, x
        if bad:          # a failed solve's last iterate may lie off the analytic domain (t < 0, before 1900):
            e = self.end_values(xs, v)       # describe the grid's closest point instead
            try:
                ok_end = bool(np.isfinite(e["t"]) and e["t"] > 0) and np.isfinite(
                    self.body_miss(e["u"], e["du"], e["k"], e["t"], e["lon"], v, psi=e["psi"])[0])
            except ValueError:
                ok_end = False
            if not ok_end:
                xs = X[int(np.argmin(viol))]
        row = dict(base)
        row.update(self._describe(xs, v, scn))
        q = self.values(xs, v)
        e = self.end_values(xs, v)
        miss, dv_kms, jd = self.body_miss(e["u"], e["du"], e["k"], e["t"], e["lon"], v, psi=e["psi"])
        row.update(arrival=_iso_date(jd), arrival_jd=jd, vinf_kms=q["vinf"] * v["V_kms"],
                   vinf_angle_deg=math.degrees(q["vang"]), planet_revs=N, conic_updates=outer,
                   projections=projections, iterations=int(st.get("iter_count", -1)),
                   solver_status=st.get("return_status", ""), nlp_solve_ms=t_nlp, starts=n_solves,
                   screens=n_screen, grid_points=len(X), on_bounds=on_bounds(sh, xs, lbx, ubx, v.get("domain_hi", ())))
        if np.isfinite(e["u"]) and e["u"] > 0:        # the analytic arrival (planar: z = 0)
            cp, ps = math.cos(e["psi"]), e["psi"]
            row.update(end_xyz_columns((cp * math.cos(e["lon"]) / e["u"], cp * math.sin(e["lon"]) / e["u"],
                                        math.sin(ps) / e["u"]), v))
        if sh.frame3d:
            self._describe3d(row, xs, v, miss)
        if sh.mode == "rendezvous":
            row["miss_v_kms"] = dv_kms
        if sh.fixed_time:                  # the fixed arrival (the analytic end's, also when infeasible)
            row.update(arrival=base["arrival"], arrival_jd=base["arrival_jd"])
        if bad:
            status = st.get("return_status", "")
            gv = np.array(self.g_fun(xs, self.param_vector(v))).ravel()
            viol_final = float(max_violation(gv, self.lbg, self.ubg))
            if status in ("Infeasible_Problem_Detected", "Restoration_Failed", "Local_Infeasibility") \
                    or vmin > 0.05 or viol_final > 1e-3:
                lim = [f"the free variables' bounds ({', '.join(sh.free)})",
                       f"the analytic domain (eta*phit <= {self.phit_esc:.4g}, phit <= {self.phit_max:.4g})"]
                if sh.tmax:
                    lim.append(f"max_days = {scn.model.target.max_days:g}")
                if sh.fixed_time:
                    lim.append(f"the fixed time of flight {scn.model.fixed_days:g} days")
                row["status"] = "infeasible"
                row["message"] = (f"{sh.mode} of {name} ({what}) not reachable within {', '.join(lim)}: the "
                                  f"closest grid point misses by {vmin:.3g} (scaled), the best solve by "
                                  f"{viol_final:.3g}; {sh.solver}: {status or 'no feasible point'}")
                if body_domain_limited(self, bounds, xs, v):
                    row["status"], row["message"] = "outside_domain", domain_message(self, v)
            else:
                row["status"] = "failed"
                row["message"] = f"{sh.solver}: {status or 'no convergence'} (constraint violation {viol_final:.2e})"
        else:
            row["status"], row["message"] = "optimal", ""
            self.cache.last_optimum[sh] = xs.copy()
        row.update(valid=False, validity=f"no solution ({row['status']})")
        mark_outside_domain(row)
        self._numeric_check(row, xs, v, scn)
        if sh.mode == "rendezvous" and np.isfinite(row["miss_numeric"]):
            end, _m = self._numeric_end(xs, v, scn)
            row["miss_v_kms_numeric"] = self.body_miss(*end, v)[1]
        if three_d:
            self._numeric_check3d(row, xs, v, scn)         # miss_numeric in 3-D (module threed)
        if row["status"] == "optimal":
            self.validity(row, xs, v, scn)
            if three_d:
                self._validity3d(row)
            if not miss < STALE_MISS:       # the outer iteration ended off the real planet: say so
                row["valid"] = False
                row["validity"] = (row.get("validity", "") + f"; the analytic optimum is {miss:.3g} r0 from the real "
                                   f"planet: its NLP solved on the planet's conic osculating at another epoch, and "
                                   f"re-solving on the conic at the arrival failed ({outer} conic updates)").lstrip("; ")
            if refine and three_d:
                self._refine_body3d(row, xs, v, scn, bounds)
            elif refine:
                self._refine_body(row, xs, v, scn, lbx, ubx)
        row["solve_ms"] = (time.perf_counter() - t0) * 1e3
        return row

    def _candidates(self, X, obj, viol, Ns, ms):
        """The grid's starts [(grid objective, N, starts, extra)], best first, at most max(N_TRY, ms)
        revolution counts: per N its best-objective and its closest grid point near the least
        violation (multistart: and its best-objective point a little farther, extra: {start index:
        its grid objective}); objective feasible: the closest grid points."""
        sh = self.shape
        vmin = float(np.min(viol))
        near = viol <= vmin + NEAR_VIOL
        cands = []
        for N in np.unique(Ns[near]):
            j = np.nonzero(near & (Ns == N))[0]
            jo, jv = j[np.argmin(obj[j])], j[np.argmin(viol[j])]
            if sh.objective == "feasible":           # no objective to rank by: the closest grid points
                j = j[np.argsort(viol[j])][:max(N_FEAS, ms)]
                cands.append((float(viol[j[0]]), float(N), [X[i] for i in j], {}))
            else:
                starts, extra = [X[jo]] + ([X[jv]] if jv != jo else []), {}
                if ms > 1:
                    jl = np.nonzero((viol <= vmin + LOOSE_VIOL) & (Ns == N))[0]
                    jl = jl[np.argmin(obj[jl])]
                    if obj[jl] < obj[jo] - (1.0 - LOOSE_GAIN) * abs(obj[jo]):   # a much better family:
                        extra[len(starts)] = float(obj[jl])                  # start k's grid objective
                        starts.append(X[jl])
                cands.append((float(obj[jo]), float(N), starts, extra))
        cands.sort(key=lambda c: c[0])
        return cands[:max(N_TRY, ms)]

    # -- honesty: domain of validity, expected error, refine for planet targets -----------

    def _shoot(self, xx, val, scn):
        """Numeric end of the decision vector xx and its planet-match residuals (Cartesian
        position [r0] and, for rendezvous, velocity [speed unit]) against the real ephemeris at
        departure + t_numeric: (residuals, end) or (None, message)."""
        end, msg = self._numeric_end(np.asarray(xx, float), val, scn)
        if end is None:
            return None, msg
        u, du, k, t, phi = end
        jd = val["jd_dep"] + float(days_from_t(t, val["r0_au"]))
        try:
            tp = target_polar_in(val, jd)
        except ValueError as exc:             # an arrival outside the ephemeris' years: no shot
            return None, str(exc)
        r, rp, php = 1.0 / u, float(tp.r_au) / val["r0_au"], float(tp.phi)
        res = [r * math.cos(phi) - rp * math.cos(php), r * math.sin(phi) - rp * math.sin(php)]
        if self.shape.mode == "rendezvous":
            _r, vr, vt = physical_from_state(u, du, k)
            res += [float(vr) - float(tp.vr_kms) / val["V_kms"], float(vt) - float(tp.vt_kms) / val["V_kms"]]
        if self.shape.fixed_time:
            res.append(float(t) / val["t_t"] - 1.0)
        return np.array(res), end

    def _refine_body(self, row, x0, val, scn, lbx, ubx):
        """--refine for flyby / rendezvous: shooting with the numeric propagator from the analytic
        optimum x0 (shooting.shoot_solve: SLSQP on the numeric time subject to the numeric planet
        match for min_time with more free variables than equations, then a least-squares polish).
        Converged when the numeric miss from the real ephemeris is below REFINE_TOL; otherwise
        the row is failed with the reason."""
        sh = self.shape
        t_start = time.perf_counter()
        s = np.maximum(np.abs(x0), 1e-2)                   # work in z = x / s
        shot = Memo(lambda z: self._shoot(z * s, val, scn),
                    scaled_jac(lambda x: planar_shot_jac(self, x, val, scn), s))   # the shot's sensitivities
        z0, zl, zu = x0 / s, lbx / s, ubx / s
        if shot(z0)[0] is None:
            self._refine_failed(row, f"numeric propagation of the analytic optimum: {shot(z0)[1]}")
            return
        tmax = val["tmax"] if sh.tmax else np.inf
        z, r, end, note, limited = shoot_refine(row, t_start, sh, shot, x0, s, zl, zu, n_match(sh), tmax,
                                       lambda end: end[3])
        if r is None:
            self._refine_failed(row, f"numeric propagation: {end}; {note}")
            return
        u, du, k, t, phi = end
        miss, dv_kms, jd = self.body_miss(u, du, k, t, phi, val)
        xyz = (math.cos(phi) / u, math.sin(phi) / u, 0.0)
        self._refined_columns(row, z * s, val, scn, miss, dv_kms, jd, t, phi, 1.0 / u, xyz, note, limited)

    def _refined_columns(self, row, xr, val, scn, miss, dv_kms, jd, t, phi, r_end, xyz, note, limited=""):
        """The *_refined columns of a refined planet target (planar or 3-D: xyz the arrival position
        in the departure frame [r0]), the x/y/z_end_au of the refined trajectory, and the verdict."""
        sh = self.shape
        q = self.values(xr, val)
        r0_au = scn.model.model.r0_au
        tmax = val["tmax"] if sh.tmax else np.inf
        row["miss_numeric_refined"] = miss
        if sh.mode == "rendezvous":
            row["miss_v_kms_numeric_refined"] = dv_kms
        first = next(i for i, kk in enumerate(sh.arcs) if kk == "thrust")
        row["angle_deg_refined"] = math.degrees(q[f"beta{first}"])
        for i, kind in enumerate(sh.arcs):
            L = q[f"len{i}"] / q["eps"] if kind == "thrust" else q[f"len{i}"]
            row[f"arc{i}_revs_refined"] = L / (2 * math.pi)
            if kind == "thrust":
                row[f"arc{i}_angle_deg_refined"] = math.degrees(q[f"beta{i}"])
        row.update(vinf_kms_refined=q["vinf"] * val["V_kms"], vinf_angle_deg_refined=math.degrees(q["vang"]),
                   phi_end_refined=phi, t_days_refined=float(days_from_t(t, r0_au)), r_end_refined=r_end,
                   arrival_refined=_iso_date(jd), arrival_jd_refined=jd, epsilon_refined=q["eps"])
        row["objective_refined"] = {"min_time": row["t_days_refined"], "min_epsilon": q["eps"],
                                    "min_vinf": row["vinf_kms_refined"]}.get(sh.objective, np.nan)
        t_off = abs(t / val["t_t"] - 1.0) if sh.fixed_time else 0.0
        ok = miss < REFINE_TOL and t <= tmax * (1 + 1e-9) and t_off < REFINE_TOL
        if not ok:
            why = f"numeric miss {miss:.3g} r0 after shooting (tolerance {REFINE_TOL:g})" if miss >= REFINE_TOL \
                else "the refined flight time exceeds max_days" if t_off < REFINE_TOL \
                else f"the refined flight time is off target.days by {t_off:.3g} (relative)"
            self._refine_failed(row, f"{why}; {note}")
            return
        row["refine_message"] = note
        row.update(end_xyz_columns(xyz, val))             # the refined trajectory's arrival
        self._refine_done(row, limited or None)

