"""3-D planet targets (issue 11 item 4, `target.planar: false`): the numeric re-check and the
refine against the planet's real (inclined) ephemeris position.

The departure frame of a 3-D target flown in the orbit thrust frame (thrust.frame: orbit) is the
departure body's own orbit plane at the departure epoch (departure_frame: x along its real
radius vector, z along r x v), so the launch starts at the real body (psi0 = 0 there by
construction): Mars, Venus or Mercury lie up to 0.05 / 0.04 / 0.05 AU off the ecliptic, and a
departure from a body's ecliptic projection is that far from the body. In the ecliptic thrust
frame (xi normal to the ecliptic, the contract's definition) the frame stays the ecliptic rotated by
the departure longitude lon0 and the departure the body's ecliptic projection: Earth's, whose z is
<= 1e-4 AU (the scenario check refuses other departure bodies there). A 3-D flyby's or rendezvous' NLP carries psi
(model3d.py; a rendezvous also its rate). The judge is the exact 3-D propagation
(propagate.end_state_3d: Cartesian, no small-psi approximation; eq. (15) with psi is off by
O(psi^2) ~ 1e-3 relative at a planet's latitude). The refine's free variables are the NLP's
plus the elevation gamma of every thrust arc whose elevation is not free already (bounds
optimize.bounds elevation_deg / arcs[i].elevation_deg, default [-60, 60] deg) and, for a
launch with an excess speed, that velocity's elevation out of the departure frame's plane (vdec,
[-90, 90] deg; column vinf_elevation_deg_refined), so the trajectory can climb to the planet's
latitude (thrust alone at eps = 0.03 cannot: the 2030-10-01 flyby without a launch speed
stalls 0.026 AU off Mars); the match is the Cartesian position (and, for a rendezvous,
velocity) against the ephemeris at departure + the numeric flight time.
"""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ..constants import days_from_t
from ..core.numdiff import central_difference
from ..tables import FRAME_3D, FRAME_PLANAR
from . import model3d
from .model import planet_at
from .shooting import Memo, input_jacobian, scaled_jac, shoot_refine, time_rate

H_DAYS = 0.25       # central-difference step of the planet's velocity (planet_in_frame, PlanetTargets.set_conic)
FIT_ITERATIONS = 8    # secant steps of a 3-D start's elevation onto the planet's latitude (_fit_latitude)
HOMOTOPY = (0.5, 0.75)   # the 3-D continuation's intermediate planet inclinations (tan i, fraction of the real)


def is_3d(scn):
    """True for a planet target with target.planar: false (the default is planar)."""
    tg = scn.model.target
    return tg is not None and tg.body is not None and getattr(tg, "planar", None) is False


def on_departure_plane(scn):
    """True for a 3-D planet target in the orbit thrust frame: its departure frame is the departure
    body's orbit plane (departure_frame; module doc)."""
    return is_3d(scn) and scn.model.departure is not None and scn.model.thrust.frame == "orbit"


def departure_frame(body, jd):
    """(R, r, v): the ecliptic -> departure frame rotation (3 x 3, rows x, y, z) of a 3-D target in
    the orbit thrust frame -- x along the departure body's real radius vector, z along its orbit
    normal r x v (ephemeris.state, the state its launch starts from), y = z x x -- and that state
    in the frame [au, au/d], where z = vz = 0."""
    from .. import ephemeris
    r, v = (np.asarray(a, float) for a in ephemeris.state(body, jd))
    x = r / np.linalg.norm(r)
    h = np.cross(r, v)
    z = h / np.linalg.norm(h)
    R = np.array([x, np.cross(z, x), z])
    return R, R @ r, R @ v


def rotation(val):
    """ecliptic -> departure frame of a planet target's values: val['R_dep'] (departure_frame's,
    9 numbers) where set, else the ecliptic rotated by the departure longitude lon0."""
    if "R_dep" in val:
        return np.reshape(np.asarray(val["R_dep"], float), (3, 3))
    c, s_ = math.cos(val["lon0"]), math.sin(val["lon0"])
    return np.array([[c, s_, 0.0], [-s_, c, 0.0], [0.0, 0.0, 1.0]])


def end_xyz_columns(xyz, val):
    """x_end_au, y_end_au, z_end_au: a position in the departure frame [r0] (rotation(val)) as
    heliocentric J2000 ecliptic AU (R^T p summed in row order: for the lon0 rotation exactly
    c x - s y, s x + c y, z)."""
    R = rotation(val).tolist()
    p = [float(v) * val["r0_au"] for v in xyz]
    e = [R[0][i] * p[0] + R[1][i] * p[1] + R[2][i] * p[2] for i in range(3)]
    return {"x_end_au": e[0], "y_end_au": e[1], "z_end_au": e[2]}


def target_polar_in(val, jd):
    """The target's polar state in the departure frame's plane (ephemeris.TargetPolar: its
    projection onto that plane, phi from the departure radius in [0, 2 pi)): ephemeris.target_polar
    (the ecliptic projection) without val['R_dep']."""
    from .. import ephemeris
    if "R_dep" not in val:
        return ephemeris.target_polar(val["body"], jd, val["lon0"])
    R = rotation(val)
    return ephemeris.TargetPolar(*ephemeris.polar_projection(*(R @ np.asarray(a, float)
                                                               for a in ephemeris.state(val["body"], jd))))


def planet_in_frame(val, jd):
    """The target planet's real position [r0] and velocity [speed unit] at jd in the departure frame
    (rotation(val); velocity: central difference of the ephemeris positions, H_DAYS; see set_conic)."""
    from .. import ephemeris
    name, r0_au = val["body"], val["r0_au"]
    rot = rotation(val)                                                  # ecliptic -> departure frame
    r = ephemeris.state(name, jd)[0]
    v = central_difference(lambda j: ephemeris.state(name, j)[0], jd, H_DAYS)
    return rot @ r / r0_au, rot @ v * ephemeris.AU_PER_DAY_KMS / val["V_kms"]


def analytic_miss3d(u, phi, psi, val, jd):
    """Distance [r0] of the analytic 3-D end (r = 1/u, azimuth phi, latitude psi from the departure
    frame) from the planet's real position at jd."""
    r = 1.0 / u
    pos = np.array([r * math.cos(psi) * math.cos(phi), r * math.cos(psi) * math.sin(phi), r * math.sin(psi)])
    return float(np.linalg.norm(pos - planet_in_frame(val, jd)[0]))


class ThreeDTargets:
    """Optimizer methods: the 3-D numeric re-check, validity note and refine of planet targets."""

    def _extra_keys(self, val):
        """The refine's variables beyond the NLP's: the elevations gamma{i} of the thrust arcs the NLP
        does not vary, and the launch excess velocity's elevation 'vdec' (out of the departure frame's plane) when
        the launch has an excess speed (free or fixed > 0)."""
        sh = self.shape
        out = [f"gamma{i}" for i, k in enumerate(sh.arcs) if k == "thrust" and f"gamma{i}" not in sh.free]
        if "vdec" not in sh.free and ("vinf" in sh.free or val.get("vinf", 0.0) > 0.0):
            out.append("vdec")
        return out

    def _split(self, xe, val):
        """Extended vector (NLP variables, then the extra keys) -> (x, val with the extra values)."""
        nx = len(self.shape.free)
        return np.asarray(xe[:nx], float), dict(val, **{k: float(g) for k, g in
                                                      zip(self._extra_keys(val), xe[nx:])})

    def lon_shifts(self, x, val):
        """The model's ecliptic longitude minus its in-plane angle at each arc's end (model.endpoint's
        lon - phi: -psi psi'/2 and the orbit frame's drift, semi_psi), at decision vector x."""
        from .model import endpoint
        sh, q = self.shape, self.values(x, val)
        out = []
        for i in range(len(sh.arcs)):
            z = endpoint(sh._replace(arcs=sh.arcs[:i + 1]), q)
            out.append(float(z["lon"] - z["phi"]))
        return tuple(out)

    def judge_problem(self, x, val, scn):
        """The exact 3-D judge's Problem at x: problem_at's, its arcs ending at the ecliptic azimuths
        where the model's arcs end (the judge's phi is the ecliptic longitude, the model's the in-plane
        angle: lon_shifts, or val['lon_shift'] when set -- the refine sets 0: its variables, and so the
        *_refined columns, are the judge's azimuth lengths, which a re-propagation of them reads)."""
        pr = self.problem_at(x, val, scn)
        shifts = val.get("lon_shift") or self.lon_shifts(x, val)
        ends = [b + s for b, s in zip(pr.arc_bounds[1:], shifts)]
        lens = np.diff([0.0] + ends)
        return dataclasses.replace(pr, arcs=tuple(dataclasses.replace(a, phi_len=float(L))
                                                  for a, L in zip(pr.arcs, lens)), phi_end=float(ends[-1]))

    def _end3d(self, x, val, scn):
        """(End3D, arrival JD) of the exact 3-D propagation of decision vector x, or (None, message)."""
        from ..propagate import end_state_3d
        try:
            end = end_state_3d(self.judge_problem(x, val, scn) if self.shape.frame3d else self.problem_at(x, val, scn),
                               settings=self.settings)
        except Exception as exc:  # noqa: BLE001 -- a failed check is reported, not raised
            return None, f"{type(exc).__name__}: {exc}"
        if end.status != "ok":
            return None, end.message or end.status
        return end, val["jd_dep"] + float(days_from_t(end.t, val["r0_au"]))

    def _miss3d(self, end, jd, val):
        """(position miss [r0], velocity miss [km/s], residual vector) of an End3D vs the planet."""
        rp, vp = planet_in_frame(val, jd)
        dr, dv = end.r - rp, end.v - vp
        res = np.concatenate([dr, dv]) if self.shape.mode == "rendezvous" else dr
        return float(np.linalg.norm(dr)), float(np.linalg.norm(dv)) * val["V_kms"], res

    def _solve_planet(self, scn, val, bounds, base, t0, refine):
        """A planet target's row (PlanetTargets._solve_body); a 3-D flyby the grid's starts do not
        solve -- infeasible, or failed: its refine did not converge -- is solved once more from the
        planar optimum (continuation: the same flyby with target.planar: true, its elevations 0),
        and that row is kept when it is optimal (refined, with refine on). Measured on the 3-D
        porkchop (benchmarks/reports/porkchop-3d.md): the two failed cells of 100 had analytic 3-D
        optima at eps 0.18 / 0.27 with the thrust radial (on its bound), far outside the domain,
        whose refines did not converge; the planar optimum of one of them is eps 0.0216, valid."""
        sh = self.shape
        row = self._solve_body(scn, val, bounds, base, t0, refine)
        if not sh.frame3d or row["status"] not in ("infeasible", "failed"):
            return row
        flat = sh._replace(frame3d=False, free=tuple(k for k in sh.free if k not in self._added3d()))
        po = self.cache.get(flat)
        pval, pbounds = po.case_values(scn)
        prow = po._solve_body(scn, pval, pbounds, dict(base), t0, False)
        if prow["status"] != "optimal":
            return row
        xp = dict(zip(flat.free, po.cache.last_optimum[flat]))
        x0 = np.array([xp.get(k, 0.0 if k == "vdec" else val.get(k, 0.0)) for k in sh.free])
        again = self._solve_body(scn, dict(val), bounds, base, t0, refine, start=(x0, prow["planet_revs"]))
        if again["status"] == "optimal":
            again["start"] = "planar optimum"
            return again
        # homotopy in the planet's inclination: the flyby of the planet with tan(i) scaled by each
        # of HOMOTOPY (planet.set_conic: incl_scale), each from the previous optimum, then the real one
        x, revs = x0, prow["planet_revs"]
        for scale in HOMOTOPY:
            mid = self._solve_body(scn, dict(val, incl_scale=scale), bounds, dict(base), t0, False, start=(x, revs))
            if mid["status"] != "optimal":
                return row
            x, revs = self.cache.last_optimum[sh], mid["planet_revs"]
        again = self._solve_body(scn, dict(val), bounds, base, t0, refine, start=(x, revs))
        if again["status"] == "optimal":
            again["start"] = "planar optimum, inclination homotopy"
            return again
        return row

    def _fit_latitude(self, x0, val, lbx, ubx):
        """A 3-D start with its first thrust arc's elevation (else the launch elevation) set so that
        psi at arrival is the planet's latitude, the other variables held (secant steps on the
        model's own end state; at most FIT_ITERATIONS). A grid start has elevations 0, psi 0 at
        arrival, so IPOPT starts off the latitude constraint by the planet's full latitude (1.8 deg at
        Mars); on the ill-conditioned 780-day Mars family that is where starts fail."""
        sh = self.shape
        keys = [k for k in sh.free if k.startswith("gamma")] + (["vdec"] if "vdec" in sh.free else [])
        if not keys:
            return x0
        j = sh.free.index(keys[0])

        def res(g):
            x = np.array(x0, float)
            x[j] = g
            e = self.end_values(x, val)
            if not (np.isfinite(e["t"]) and np.isfinite(e["psi"])):
                return np.nan
            php = planet_at(val, e["t"])[1]
            return e["psi"] - float(model3d.planet_latitude(val, float(php)))

        a = float(x0[j])
        fa = f0 = res(a)
        b = a + 0.05 if a + 0.05 <= ubx[j] else max(a - 0.05, lbx[j])
        fb = res(b)
        for _ in range(FIT_ITERATIONS):
            if not (np.isfinite(fa) and np.isfinite(fb)) or fb == fa:
                break
            c = min(max(b - fb * (b - a) / (fb - fa), lbx[j]), ubx[j])
            a, fa, b, fb = b, fb, c, res(c)
            if np.isfinite(fb) and abs(fb) < 1e-10:
                break
        if not np.isfinite(fb) or not abs(fb) < abs(f0):
            return x0
        x = np.array(x0, float)
        x[j] = b
        return x

    def _added3d(self):
        """The free keys model3d.free3d added to the planar flyby's (the user's own elevations stay)."""
        return {"vdec"} | {f"gamma{i}" for i, k in enumerate(self.shape.arcs) if k == "thrust"}

    def _describe3d(self, row, x, val, miss):
        """A 3-D NLP optimum's columns: its 3-D analytic miss, psi at arrival, the elevations."""
        q = self.values(x, val)
        row["miss"] = miss
        row["psi_end_deg"] = math.degrees(self.end_values(x, val)["psi"])
        for i, kind in enumerate(self.shape.arcs):
            if kind == "thrust":
                row[f"arc{i}_elevation_deg"] = math.degrees(q[f"gamma{i}"])
        if "vdec" in q:
            row["vinf_elevation_deg"] = math.degrees(q["vdec"])

    def _numeric_check3d(self, row, x, val, scn):
        """miss_numeric (and miss_v_kms_numeric) measured in 3-D against the real planet; the planar
        measure of a planar NLP's optimum stays as miss_numeric_planar."""
        if not self.shape.frame3d:
            row["miss_numeric_planar"] = row.get("miss_numeric", np.nan)
        end, jd = self._end3d(x, val, scn)
        if end is None:
            row["miss_numeric"] = np.inf
            row["message"] = (row.get("message", "") + f"; 3-D numeric re-propagation: {jd}").lstrip("; ")
            return
        miss, dv_kms, _res = self._miss3d(end, jd, val)
        row["miss_numeric"] = miss
        if self.shape.mode == "rendezvous":
            row["miss_v_kms_numeric"] = dv_kms
        row["z_planet_au"] = float(planet_in_frame(val, jd)[0][2]) * val["r0_au"]

    def _validity3d(self, row):
        """validity of a 3-D row whose NLP is planar (rendezvous): said to be planar where its 3-D
        miss exceeds the method's error; of a 3-D NLP's in the ecliptic thrust frame: said so there.
        (A 3-D flyby's out-of-plane domain, outofplane.psi_domain, is among the analytic
        propagation's checks: Report.validity.)"""
        if not self.shape.frame3d and "miss_numeric" in row.get("validity", "") and not row.get("valid", False):
            row["validity"] += (f"; 3-D target: the analytic optimum is planar (in the ecliptic), the planet "
                                f"is {row.get('z_planet_au', np.nan):.3g} AU out of it at arrival (refine "
                                "reaches it with the thrust elevation free)")
        elif self.shape.frame3d and self.shape.thrust_frame == "ecliptic" and "miss_numeric" in row.get(
                "validity", "") and not row.get("valid", False):
            row["validity"] += ("; the thrust elevation is in the ecliptic frame, where the 3-D model is first "
                                "order in it (thrust.frame: orbit is second order, docs/scenario.md)")

    def _refine_body3d(self, row, x0, val, scn, bounds):
        """--refine of a 3-D planet target: shooting (shooting.shoot_solve) on the exact 3-D
        propagation over the NLP's variables plus the thrust arcs' elevations (module doc)."""
        sh = self.shape
        t_start = time.perf_counter()
        if sh.frame3d:                  # the refine's arcs are the judge's own (ecliptic azimuths): the
            val = dict(val, lon_shift=(0.0,) * len(sh.arcs))      # *_refined columns fly as written
        extra = self._extra_keys(val)
        xe0 = np.concatenate([x0, [val.get(k, 0.0) for k in extra]])
        bounds = dict(bounds, vdec=(-0.5 * math.pi, 0.5 * math.pi))
        keys = list(sh.free) + extra
        lb = np.array([bounds[k][0] for k in keys])
        ub = np.array([bounds[k][1] for k in keys])
        s = np.maximum(np.abs(xe0), 1e-2)

        def shoot(z):
            x, v = self._split(z * s, val)
            end, jd = self._end3d(x, v, scn)
            if end is None:
                return None, jd
            try:
                res = self._miss3d(end, jd, v)[2]
            except ValueError as exc:          # an arrival outside the ephemeris' years: no shot
                return None, str(exc)
            if sh.fixed_time:                      # target.days: the time of flight too
                res = np.append(res, float(end.t) / val["t_t"] - 1.0)
            return res, (end, jd)

        shot = Memo(shoot, scaled_jac(lambda x: shot_jac_3d(self, x, val, scn), s))   # the shot's sensitivities
        z0 = xe0 / s
        if shot(z0)[0] is None:
            self._refine_failed(row, f"3-D numeric propagation of the analytic optimum: {shot(z0)[1]}")
            return
        n_eq = (6 if sh.mode == "rendezvous" else 3) + int(sh.fixed_time)
        tmax = val["tmax"] if sh.tmax else np.inf
        z, r, got, note, limited = shoot_refine(row, t_start, sh, shot, xe0, s, lb / s, ub / s, n_eq, tmax,
                                       lambda e: e[0].t)
        if r is None:
            self._refine_failed(row, f"3-D numeric propagation: {got}; {note}")
            return
        end, jd = got
        x, v = self._split(z * s, val)
        miss, dv_kms, _res = self._miss3d(end, jd, v)
        q = self.values(x, v)
        first = next(i for i, kk in enumerate(sh.arcs) if kk == "thrust")
        row["elevation_deg_refined"] = math.degrees(q[f"gamma{first}"])
        for i, kind in enumerate(sh.arcs):
            if kind == "thrust":
                row[f"arc{i}_elevation_deg_refined"] = math.degrees(q[f"gamma{i}"])
        if "vdec" in q:
            row["vinf_elevation_deg_refined"] = math.degrees(q["vdec"])
        self._refined_columns(row, x, v, scn, miss, dv_kms, jd, end.t, end.phi,
                              float(np.linalg.norm(end.r)), end.r, note, limited)
        row["z_planet_au_refined"] = float(planet_in_frame(v, jd)[0][2]) * val["r0_au"]


def shot_jac_3d(opt, xe, val, scn):
    """(d residuals / dxe (n_res, nxe), d t / dxe (nxe,)) of the 3-D refine's shot at the extended
    vector xe (the NLP's variables, then ThreeDTargets._extra_keys) for a flyby or a rendezvous (with
    or without a fixed time) from the exact 3-D judge's sensitivities (astral.propagate.exact3d_var:
    the Cartesian end position -- and velocity -- minus the planet's real ones at departure + t;
    their motion by central differences of planet_in_frame, shooting.time_rate), or None -- the
    scipy judge, a propagation that does not reach its end: the refine then takes differences."""
    sh = opt.shape
    from ..propagate import judge
    if judge(opt.settings) != "heyoka":
        return None

    def problem_of(z):
        x, v = opt._split(z, val)
        return opt.judge_problem(x, v, scn) if sh.frame3d else opt.problem_at(x, v, scn)
    from ..propagate.exact3d_var import covers_3d, end_state_3d_jac, problem_inputs_3d
    pr = problem_of(xe)
    if not covers_3d(pr):
        return None
    got = end_state_3d_jac(pr, opt.settings)
    if got is None:
        return None
    _r, _v, t, _phi, Jp = got
    E = Jp @ input_jacobian(problem_of, problem_inputs_3d, xe)          # d (x, y, z, vx, vy, vz, ph, t) / dxe
    v = opt._split(xe, val)[1]
    jd = val["jd_dep"] + float(days_from_t(t, val["r0_au"]))
    rate = time_rate(lambda j: np.concatenate(planet_in_frame(v, j)), jd, val["r0_au"])   # d (r_p, v_p) / dt
    D = np.hstack([np.eye(3), np.zeros((3, 4)), -rate[:3, None]])                 # r - r_planet(t)
    if sh.mode == "rendezvous":                                                 # v - v_planet(t)
        D = np.vstack([D, np.hstack([np.zeros((3, 3)), np.eye(3), np.zeros((3, 1)), -rate[3:, None]])])
    if sh.fixed_time:
        D = np.vstack([D, np.append(np.zeros(7), 1.0 / val["t_t"])])
    return D @ E, E[7]


__all__ = ["FRAME_3D", "FRAME_PLANAR", "ThreeDTargets", "departure_frame", "end_xyz_columns", "is_3d",
           "on_departure_plane", "planet_in_frame", "rotation", "target_polar_in"]
