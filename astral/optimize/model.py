"""The optimizer's model (the "leg"): the end state of a multi-arc trajectory from the analytic
kernels (numpy arrays or CasADi symbols), the constraints of each target and the objectives."""
from __future__ import annotations

import numpy as np

from ..analytic import averaged, linear, semi
from ..analytic import averages as av
from ..core.elements import (add_excess_velocity, anomaly_vector, direction_cosines, ecc_vector, state_from_elements,
                             state_from_physical)
from ..core.kepler import eccentric_anomaly, kepler_coast, true_anomaly
from ..analytic.methods import METHODS, SEMI_PSI
from ..errors import OptimizeInputError
from . import model3d, tiers
from .options import N_FIRST, N_GAUSS, N_SEMI


def _kernel(sh):
    if sh.method == "first":
        return lambda *a: averaged.arc(*a, n_steps=N_FIRST)
    if sh.method == "linear":
        return linear.arc_linear
    if sh.method == "second":
        return lambda *a: linear.arc_second(*a, hybrid=sh.hybrid)
    if sh.method in ("semi", "semi3"):
        order = 3 if sh.method == "semi3" else 2
        return lambda *a, **kw: semi.arc_semi(*a, n_steps=sh.steps or N_SEMI, order=order, tier=tiers.tier_of(sh), **kw)
    raise OptimizeInputError("method", f"unknown method {sh.method!r}; expected one of {', '.join(METHODS)}")


def _slow_fe(sh, eta, zeta, u0, du0, k0, phit):
    """(f, e) of the method's slow solution at phit (for the dv quadrature)."""
    f0, ec0, es0 = ecc_vector(u0, du0, k0)
    if sh.method in ("first", "semi", "semi3") or sh.hybrid:     # the all-e mean elements
        s = averaged.slow_solution_ecc(sh.alpha, eta, zeta, f0, ec0, es0, phit, n_steps=N_FIRST)
        return s.f, np.sqrt(s.ec * s.ec + s.es * s.es + av.E_SMOOTH2)
    f, ec, es, _I, _esc = linear.slow_linear(sh.alpha, eta, zeta, f0, ec0, es0, phit)
    return f, np.sqrt(ec * ec + es * es + av.E_SMOOTH2)


def _dv_arc(sh, eta, zeta, u0, du0, k0, phit):
    """dv = int_0^phit f^(alpha-3/2) M_(alpha-2)(e) dphit' (module doc), Gauss-Legendre."""
    xg, wg = np.polynomial.legendre.leggauss(N_GAUSS)
    dv = 0.0
    for x, w in zip(0.5 * (xg + 1.0), 0.5 * wg):
        f, e = _slow_fe(sh, eta, zeta, u0, du0, k0, x * phit)
        dv = dv + w * f ** (sh.alpha - 1.5) * av.M(sh.alpha - 2.0, e)
    return dv * phit




def launch_state(q):
    """Initial (u, du, k) of a launch: the departure body's planar state (r_d, vr_d, vt_d) plus
    the excess speed vinf at vang from transverse toward radial (numpy or CasADi)."""
    vinf = q["vinf"] * np.cos(q["vdec"]) if "vdec" in q else q["vinf"]      # 3-D: the in-plane part (model3d)
    vr, vt = add_excess_velocity(q["vr_d"], q["vt_d"], vinf, q["vang"])
    return state_from_physical(q["r_d"], vr, vt)


def planet_at(q, t):
    """Target planet on its planar osculating conic (q: pa, pe, pw, pM, pn, pmu, pt_ref) at time t
    since departure (numpy or CasADi): r, phi (unwrapped, from the departure radius), v_r, v_t.
    Kepler's equation by core.kepler.eccentric_anomaly (fixed Newton steps, smooth)."""
    e = q["pe"]
    E = eccentric_anomaly(q["pM"] + q["pn"] * (t - q["pt_ref"]), e)
    nu = true_anomaly(E, e)                                               # unwrapped
    w = np.sqrt(q["pmu"] / (q["pa"] * (1.0 - e * e)))                     # sqrt(mu/p)
    return q["pa"] * (1.0 - e * np.cos(E)), q["pw"] + nu, w * e * np.sin(nu), w * (1.0 + e * np.cos(nu))


def endpoint(sh, q, along=False):
    """End state of the trajectory for quantities q (dict of numpy arrays or CasADi SX):
    dict u, du, k, t, phi (total flight angle), dv, ec, es (osculating e cos/sin omega), e2.
    along (numpy, the grids): the last axis is the last arc's length, so a planar semi / semi3
    last thrust arc is integrated once per trajectory (analytic.semi.arc_semi(along=True))."""
    eps = q["eps"]
    u, du, k = start_state(sh, q)
    t, phi, dv = 0.0 * eps, 0.0 * eps, 0.0 * eps
    kern = _kernel(sh)
    drift = None                            # the orbit frame's longitude drift over the thrust arcs
    if sh.frame3d:
        psi, dpsi = model3d.launch_psi(q, u / np.sqrt(k))
        u, du, k, psi, dpsi = model3d.plane_state(u, du, k, psi, dpsi)
    for i, kind in enumerate(sh.arcs):
        L = q[f"len{i}"]
        if kind == "coast":
            if sh.frame3d:
                psi, dpsi = model3d.psi_coast(psi, dpsi, L)
            u, du, k, dt = kepler_coast(u, du, k, L)
            t, phi = t + dt, phi + L
            continue
        b, g = q[f"beta{i}"], q[f"gamma{i}"]
        eta, zeta, xi = direction_cosines(b, g)
        if sh.objective == "min_dv":
            dv = dv + _dv_arc(sh, eta, zeta, u, du, k, L)
        if sh.frame3d and sh.method in SEMI_PSI:        # psi from the same averaged solution
            sol = kern(sh.alpha, eps, eta, zeta, u, du, k, L / eps, psi=(xi, psi, dpsi), frame=sh.thrust_frame)
            psi, dpsi = sol.psi, sol.dpsi
            if sol.dlon is not None:                    # the orbit frame's longitude drift (semi_psi)
                drift = sol.dlon if drift is None else drift + sol.dlon
        else:
            if sh.frame3d:
                psi, dpsi = model3d.psi_thrust(sh, eps, eta, zeta, xi, u, du, k, psi, dpsi, L / eps)
            last = along and i == len(sh.arcs) - 1 and sh.method in SEMI_PSI and not sh.frame3d
            sol = kern(sh.alpha, eps, eta, zeta, u, du, k, L / eps, **({"along": True} if last else {}))
        u, du, k, t, phi = sol.u, sol.du, sol.k, t + sol.t, phi + L / eps
    z = end_values(u, du, k, t, phi, dv)
    z["lon"] = phi                          # the ecliptic longitude from the departure radius
    if sh.frame3d:                          # phi is the in-plane angle (model3d.plane_state)
        lon = model3d.longitude(phi, psi, dpsi)
        z.update(psi=psi, dpsi=dpsi, lon=lon if drift is None else lon + drift)
    return z


def start_state(sh, q):
    """The trajectory's start (u, du, k) at quantities q (numpy or CasADi): the launch state of a
    planet departure, else the initial orbit's (the shape's fixed circular start or q's elements)."""
    if sh.target == "body":
        return launch_state(q)
    return state_from_elements(*(sh.start or (q["f0"], q["e0"], q["w0"])))


def arc_inputs(sh, q):
    """Per arc of the shape at quantities q: (its thrust direction cosines (eta, zeta, xi), or None
    for a coast; its length in phi, a thrust arc's slow length L over eps) -- the arcs the exact
    judge flies (report.problem_at) and whose inputs it is differentiated in (judge_inputs)."""
    out = []
    for i, kind in enumerate(sh.arcs):
        L = q[f"len{i}"]
        out.append((None, L) if kind == "coast" else
                   (direction_cosines(q[f"beta{i}"], q[f"gamma{i}"]), L / q["eps"]))
    return out


def judge_inputs(sh, q):
    """The planar exact judge's inputs at quantities q, in taylor_var.problem_inputs' layout (u0,
    du0, k0, eps, then per arc eta, zeta, phi_len; a coast's 0, 0, its length): start_state and
    arc_inputs, numpy or CasADi (refine_jac: their exact derivatives in the decision vector,
    Optimizer.input_jac)."""
    eps = q["eps"]
    out = [*start_state(sh, q), eps]
    for d, phi_len in arc_inputs(sh, q):
        out += [0.0 * eps, 0.0 * eps, phi_len] if d is None else [d[0], d[1], phi_len]
    return out


def end_values(u, du, k, t, phi, dv):
    """The end-state dict the constraints read: the state, t, the total flight angle phi, dv,
    the osculating ec, es = e (cos omega, sin omega) and e2 = e^2 (numpy or CasADi)."""
    C, S = anomaly_vector(u, du, k)
    _f, ec, es = ecc_vector(u, du, k, phi)
    return dict(u=u, du=du, k=k, t=t, phi=phi, dv=dv, ec=ec, es=es, e2=C * C + S * S)


def constraints(sh, q, z):
    """Scaled constraints [(g, lo, hi)]: target equalities first, then inequalities."""
    out = []
    if sh.target == "radius":
        out.append((z["u"] * q["rf"] - 1.0, 0.0, 0.0))
    elif sh.target == "orbit":
        if "p" in sh.orbit_keys:
            out.append((z["k"] * q["p_t"] - 1.0, 0.0, 0.0))
        if "a" in sh.orbit_keys:
            out.append((z["k"] * (1.0 - z["e2"]) * q["a_t"] - 1.0, 0.0, 0.0))
        if "e" in sh.orbit_keys:
            out.append((z["e2"] - q["e_t"] ** 2, 0.0, 0.0))
        if "omega" in sh.orbit_keys:
            out.append((z["ec"] * np.sin(q["w_t"]) - z["es"] * np.cos(q["w_t"]), 0.0, 0.0))
            out.append((z["ec"] * np.cos(q["w_t"]) + z["es"] * np.sin(q["w_t"]), 0.0, np.inf))
    elif sh.target == "point":
        out.append((z["u"] * q["rf"] - 1.0, 0.0, 0.0))
        out.append(((z["phi"] - q["phi_t"]) / (2 * np.pi), 0.0, 0.0))
    elif sh.target == "body":
        rp, php, vrp, vtp = planet_at(q, z["t"])
        if sh.frame3d:        # projected distances r cos(psi) = r_planet; psi = the planet's latitude
            out.append((z["u"] * rp / np.cos(z["psi"]) - 1.0, 0.0, 0.0))
            out.append((z["psi"] - model3d.planet_latitude(q, php), 0.0, 0.0))
        else:
            out.append((z["u"] * rp - 1.0, 0.0, 0.0))                        # r = r_planet
        out.append(((z["lon"] - php - q["pN"]) / (2 * np.pi), 0.0, 0.0))     # longitude = the planet's + 2 pi N
        if sh.mode == "rendezvous":
            sk = np.sqrt(z["k"])
            vc = np.sqrt(q["pmu"] / rp)
            out.append(((-z["du"] / sk - vrp) / vc, 0.0, 0.0))               # v_r = v_r,planet
            out.append(((z["u"] / sk - vtp) / vc, 0.0, 0.0))                 # v_t = v_t,planet
            if sh.frame3d:                                                   # the out-of-plane velocity
                out.append((z["dpsi"] - model3d.planet_latitude_rate(q, php), 0.0, 0.0))
    if sh.fixed_time:                                                        # t = target.days
        out.append((z["t"] / q["t_t"] - 1.0, 0.0, 0.0))
    if sh.tmax:
        out.append((z["t"] / q["tmax"] - 1.0, -np.inf, 0.0))
    # free angles keep the transverse escape bound on the slow angle (options.ETA_FLOOR_FREE = 1),
    # which is inside the domain for every angle: no per-angle escape constraint is needed
    return out


def objective(sh, q, z):
    o = sh.objective
    if o == "min_time":
        return z["t"] / q["t_ref"]
    if o == "min_epsilon":
        return q["logeps"]
    if o == "max_radius":
        return -1.0 / (z["u"] * q["r_ref"])
    if o == "min_dv":
        return z["dv"] / q["dv_ref"]
    if o == "min_vinf":
        return q["vinf"] / q["vinf_ref"]
    return 0.0 * z["u"]


def refs_of(e):
    """Objective scales t_ref, r_ref, dv_ref from the end state e of a guess (numbers or arrays)."""
    with np.errstate(all="ignore"):
        t, u, dv = (np.asarray(e[k], float) for k in ("t", "u", "dv"))
        return {"t_ref": np.where(np.isfinite(t), np.maximum(np.abs(t), 1e-3), 1.0),
                "r_ref": np.where(np.isfinite(u), np.maximum(1.0 / np.abs(u), 1e-3), 1.0),
                "dv_ref": np.where(np.isfinite(dv), np.maximum(np.abs(dv), 1e-6), 1.0)}


def _param_keys(sh):
    qk = ["f0", "e0", "w0", "logeps"]
    for i, kind in enumerate(sh.arcs):
        qk += [f"len{i}"] + ([f"beta{i}", f"gamma{i}"] if kind == "thrust" else [])
    qk = [k if k != "logeps" else "eps" for k in qk]
    if sh.target == "body":
        qk = ["r_d", "vr_d", "vt_d", "vinf", "vang"] + (["vdec"] if "vdec" in sh.free else []) + qk[3:]
    fixed = [k for k in qk if k not in sh.free]
    extra = ["rf", "p_t", "a_t", "e_t", "w_t", "phi_t", "t_t", "tmax", "t_ref", "r_ref", "dv_ref", "vinf_ref",
             "phit_esc"]
    if sh.target == "body":
        extra += ["pa", "pe", "pw", "pM", "pn", "pmu", "pt_ref", "pN"] + (model3d.PARAMS_3D if sh.frame3d else [])
    return fixed + extra


def quantities(sh, x, p):
    """dict of quantities from the decision vector x and parameters p (same order as Shape.free
    and _param_keys); eps is log-parametrized when free."""
    q = {}
    for i, key in enumerate(sh.free):
        q[key] = x[i]
    for j, key in enumerate(_param_keys(sh)):
        q[key] = p[j]
    if "eps" in sh.free:
        q["logeps"] = q["eps"]
        q["eps"] = np.exp(q["logeps"])
    else:
        q["logeps"] = np.log(q["eps"])
    return q


# --------------------------------------------------------------------------- the optimizer
