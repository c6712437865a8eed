"""The judge's sensitivities (astral.propagate.taylor_var: heyoka's variational equations, arcs
chained) and the planar refine's shot derivatives built on them (astral.optimize.refine_jac),
against central differences of the plain judge (astral.propagate.end_state).

Tolerances: central differences of step h = 1e-6 (|v| + 1) have a truncation error ~h^2 |y'''|
~1e-12 and a rounding error ~(judge noise 1e-13 .. 1e-12) / h ~ 1e-7 .. 1e-6 of the derivative:
measured 1.5e-10 .. 7.8e-9 (relative to each column's largest entry) on the thrust + coast problem
below, so 1e-6 bounds them. The end state itself is the same propagation's as the plain judge's
to within its tolerance: measured 8e-14 in t, bound 1e-12."""
import math

import numpy as np
import pytest

from astral.constants import days_from_t
from astral.optimize import CaseSolver
from astral.optimize.refine_jac import planar_shot_jac
from astral.optimize.threed import target_polar_in
from astral.problem import Arc, Direction, Problem, Spacecraft, State
from astral.propagate import end_state
from astral.propagate.taylor_var import covers, end_state_jac, problem_inputs

H = 1e-6


def _problem(v, kinds):
    """A Problem from its inputs v (problem_inputs' layout) and the arcs' kinds."""
    u, du, k, eps = v[:4]
    arcs = []
    for i, kind in enumerate(kinds):
        eta, zeta, L = v[4 + 3 * i:7 + 3 * i]
        arcs.append(Arc(L, Direction(eta, zeta) if kind == "thrust" else None))
    return Problem(alpha=1.4, eps=eps, arcs=tuple(arcs), initial=State(u, du, k),
                   phi_end=float(sum(a.phi_len for a in arcs)))


def _end(pr):
    y = end_state(pr)
    assert y[-1] == "ok"
    return np.array([y[0], y[1], y[2], y[3], y[6]], float)


def _differences(v, kinds, cols):
    J = np.zeros((5, len(v)))
    for j in cols:
        h = H * (abs(v[j]) + 1.0)
        vp, vm = v.copy(), v.copy()
        vp[j] += h
        vm[j] -= h
        J[:, j] = (_end(_problem(vp, kinds)) - _end(_problem(vm, kinds))) / (2 * h)
    return J


CASES = {
    # the Mars window's shape: one thrust arc (~1.4 rev) and a coast
    "thrust+coast": (("thrust", "coast"),
                     [1.0, 0.05, 1.08, 0.03, math.cos(0.4), math.sin(0.4), 9.0, 0.0, 0.0, 1.3]),
    # two thrust arcs of different directions around a coast: eps enters through both
    "thrust+coast+thrust": (("thrust", "coast", "thrust"),
                            [0.95, -0.02, 0.97, 0.02, math.cos(-0.3), math.sin(-0.3), 4.0, 0.0, 0.0, 2.0,
                             math.cos(1.0), math.sin(1.0), 3.0]),
}


@pytest.mark.parametrize("name", CASES)
def test_sensitivities_agree_with_differences_of_the_judge(name):
    kinds, v = CASES[name]
    v = np.array(v, float)
    pr = _problem(v, kinds)
    np.testing.assert_array_equal(problem_inputs(pr), v)
    end, J = end_state_jac(pr)
    y = _end(pr)
    assert abs(end[3] - y[3]) < 1e-12 * y[3] and np.allclose(end[:3], y[:3], rtol=1e-12, atol=1e-13)
    assert end[4] == y[4]
    # every input but a coast's direction (the coast has none: its columns are not used)
    cols = [j for j in range(len(v)) if j < 4 or kinds[(j - 4) // 3] == "thrust" or (j - 4) % 3 == 2]
    D = _differences(v, kinds, cols)
    for j in cols:
        scale = np.max(np.abs(D[:, j]))
        assert scale > 0
        assert np.max(np.abs(J[:, j] - D[:, j])) < 1e-6 * scale, (j, J[:, j], D[:, j])
    # phi_end = the sum of the arcs: d phi / d len = 1, nothing else moves it
    assert all(J[4, 6 + 3 * i] == 1.0 for i in range(len(kinds))) and not J[4, :6].any()


def test_what_the_sensitivities_do_not_cover_is_said():
    """A stop event, a spacecraft model, an out-of-plane start, a truncated end: None (the refine
    then takes differences of the shot)."""
    kinds, v = CASES["thrust+coast"]
    pr = _problem(np.array(v, float), kinds)
    assert covers(pr)
    assert not covers(pr.with_(stop_radius=1.3)) and end_state_jac(pr.with_(stop_radius=1.3)) is None
    assert not covers(pr.with_(spacecraft=Spacecraft(mass_kg=1000.0, thrust_n=0.2, isp_s=3000.0)))
    assert not covers(pr.with_(initial=State(1.0, 0.05, 1.08, 0.0, 0.0, 0.01)))
    assert not covers(pr.with_(phi_end=pr.phi_end - 1.0))


@pytest.fixture(scope="module")
def mars_date():
    import yaml
    from pathlib import Path
    from astral.scenario import validate_mapping
    path = Path(__file__).resolve().parents[1] / "scenarios" / "sep-mars-2030.yaml"
    raw = yaml.safe_load(path.read_text())
    raw.pop("scan")
    raw["departure"]["date"] = "2030-11-18"
    scn = validate_mapping(raw, str(path))
    opt = CaseSolver().cache.for_scenario(scn)
    val, bounds = opt.case_values(scn)
    X, _obj, viol, _n = opt.grid(val, bounds, with_n=True)
    return opt, scn, val, X[int(np.argmin(viol))]


def _match(opt, x, val, scn):
    """The flyby's residuals (the refine's), written out here from public pieces: the judge's end,
    the planet's ecliptic-projected position at departure + t."""
    y = _end(opt.problem_at(x, val, scn))
    jd = val["jd_dep"] + float(days_from_t(y[3], val["r0_au"]))
    tp = target_polar_in(val, jd)
    r, rp = 1.0 / y[0], float(tp.r_au) / val["r0_au"]
    return np.array([r * math.cos(y[4]) - rp * math.cos(float(tp.phi)),
                     r * math.sin(y[4]) - rp * math.sin(float(tp.phi)), y[3]])


def test_the_refine_shots_derivatives_agree_with_differences(mars_date):
    """planar_shot_jac (sensitivities x the closed-form planet motion) against central differences
    of the match and the flight time on the Mars window's 2030-11-18 at its grid start. The match's
    differences carry the judge's and the ephemeris' noise, ~1e-12 r0 / h (measured: errors growing
    as 1 / h from 1e-5 down, 2e-8 of the Jacobian's largest entry at h = 1e-5): 1e-6 of it bounds them."""
    opt, scn, val, x = mars_date
    dres, dt = planar_shot_jac(opt, x, val, scn)
    scale = np.max(np.abs(np.vstack([dres, dt])))
    for j in range(len(x)):
        h = 1e-5 * (abs(x[j]) + 1.0)
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        d = (_match(opt, xp, val, scn) - _match(opt, xm, val, scn)) / (2 * h)
        got = np.append(dres[:, j], dt[j])
        assert np.max(np.abs(got - d)) < 1e-6 * scale, (opt.shape.free[j], got, d)


def test_the_refines_input_map_is_differentiated_exactly(mars_date):
    """Optimizer.input_jac (CasADi's derivatives of model.judge_inputs) against central differences
    of problem_inputs(problem_at(x)), the Problem the judge flies, on the Mars window's 2030-11-18
    at its grid start and at a moved point. The differences are good to
    ~1e-11 (step (|x| + 1) 1e-6: rounding 1e-16 / 1e-6 times the entries up to 33; measured 5e-12
    of the largest entry), so 1e-8 of it bounds them. The map itself (model.judge_inputs on numbers)
    is the Problem's inputs to rounding."""
    from astral.optimize.model import judge_inputs, quantities
    from astral.optimize.shooting import input_jacobian
    opt, scn, val, x = mars_date
    for xx in (x, x + 0.01):
        q = quantities(opt.shape, list(xx), list(opt.param_vector(val)))
        np.testing.assert_allclose(np.array(judge_inputs(opt.shape, q), float),
                                   problem_inputs(opt.problem_at(xx, val, scn)), rtol=1e-13, atol=1e-15)
        exact = opt.input_jac(xx, val)
        diff = input_jacobian(lambda xp: opt.problem_at(xp, val, scn), problem_inputs, xx)   # step (|x| + 1) 1e-6
        assert exact.shape == diff.shape
        assert np.max(np.abs(exact - diff)) < 1e-8 * np.max(np.abs(diff))


def _problem_3d(v, kinds, frame):
    u, du, k, psi, dpsi, eps = v[:6]
    arcs = []
    for i, kind in enumerate(kinds):
        eta, zeta, xi, L = v[6 + 4 * i:10 + 4 * i]
        arcs.append(Arc(L, Direction(eta, zeta, xi, frame=frame) if kind == "thrust" else None))
    return Problem(alpha=1.4, eps=eps, arcs=tuple(arcs), initial=State(u, du, k, 0.0, psi, dpsi),
                   phi_end=float(sum(a.phi_len for a in arcs)))


def _end_3d(pr):
    from astral.propagate import end_state_3d
    e = end_state_3d(pr)
    assert e.status == "ok", e
    return np.concatenate([e.r, e.v, [e.phi, e.t]])


@pytest.mark.parametrize("frame", ["ecliptic", "orbit"])
def test_3d_sensitivities_agree_with_differences_of_the_3d_judge(frame):
    """The exact 3-D judge's sensitivities (exact3d_var: Cartesian, time-domain, arcs ended by
    azimuth events) against central differences of end_state_3d, for a start out of the ecliptic,
    a thrust arc with an elevation, a coast and a second thrust arc: every input (the coast's
    direction aside). Measured: 2e-10 .. 2e-7 of each column's largest entry (the differences'
    rounding, ~1e-13 / h, largest on the columns with the smallest derivatives); bound 1e-6."""
    from astral.propagate.exact3d_var import end_state_3d_jac, problem_inputs_3d
    b, g = 0.4, 0.2
    kinds = ("thrust", "coast", "thrust")
    v = np.array([1.0, 0.05, 1.08, 0.01, 0.02, 0.03,
                  math.cos(b) * math.cos(g), math.sin(b) * math.cos(g), math.sin(g), 6.0,
                  0.0, 0.0, 0.0, 1.3,
                  math.cos(-0.5), math.sin(-0.5), 0.0, 2.0])
    pr = _problem_3d(v, kinds, frame)
    np.testing.assert_array_equal(problem_inputs_3d(pr), v)
    r, vel, t, phi, J = end_state_3d_jac(pr)
    y = _end_3d(pr)
    assert np.max(np.abs(np.concatenate([r, vel, [phi, t]]) - y)) < 1e-10
    cols = [j for j in range(len(v)) if j < 6 or kinds[(j - 6) // 4] == "thrust" or (j - 6) % 4 == 3]
    for j in cols:
        h = H * (abs(v[j]) + 1.0)
        vp, vm = v.copy(), v.copy()
        vp[j] += h
        vm[j] -= h
        d = (_end_3d(_problem_3d(vp, kinds, frame)) - _end_3d(_problem_3d(vm, kinds, frame))) / (2 * h)
        assert np.max(np.abs(J[:, j] - d)) < 1e-6 * np.max(np.abs(d)), (j, J[:, j], d)


def test_what_the_3d_sensitivities_do_not_cover_is_said():
    from astral.propagate.exact3d_var import covers_3d, end_state_3d_jac
    v = np.array([1.0, 0.05, 1.08, 0.0, 0.0, 0.03, 1.0, 0.0, 0.0, 6.0, 0.0, 0.0, 0.0, 1.3])
    pr = _problem_3d(v, ("thrust", "coast"), "orbit")
    assert covers_3d(pr)
    assert not covers_3d(pr.with_(stop_radius=1.3)) and end_state_3d_jac(pr.with_(stop_radius=1.3)) is None
    assert not covers_3d(pr.with_(spacecraft=Spacecraft(mass_kg=1000.0, thrust_n=0.2, isp_s=3000.0)))
    assert not covers_3d(pr.with_(phi_end=pr.phi_end - 1.0))


def _agree_with_differences(got, match, x, names):
    """Each column of got (a shot's derivatives, the time's last) within 1e-6 of the whole
    matrix's largest entry of central differences (step 1e-5 (|x| + 1)) of match (the residuals,
    then the time) -- the match carries the judge's and the ephemeris' noise, ~1e-12 / h."""
    scale = np.max(np.abs(got))
    for j in range(len(x)):
        h = 1e-5 * (abs(x[j]) + 1.0)
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        dj = (match(xp) - match(xm)) / (2 * h)
        assert np.max(np.abs(got[:, j] - dj)) < 1e-6 * scale, (names[j], got[:, j], dj)


def test_the_3d_rendezvous_shots_derivatives_agree_with_differences(rendezvous_3d):
    """threed.shot_jac_3d (the exact 3-D judge's sensitivities x the planet's motion, position and
    velocity rows) against central differences of the match written out from public pieces (the
    judge's Problem, end_state_3d, planet_in_frame) and of the flight time, on the 3-D Mars
    rendezvous of tests/test_threed.py at its closest grid point with arcs of some length (the NLP
    frees the elevations: no extra refine variables). Bound as for the planar shot: 1e-6 of the Jacobian's largest entry."""
    from astral.optimize.threed import planet_in_frame, shot_jac_3d
    from astral.propagate import end_state_3d
    from astral.scenario import validate_mapping
    d = rendezvous_3d
    scn = validate_mapping(d, "test")
    opt = CaseSolver().cache.for_scenario(scn)
    val, bounds = opt.case_values(scn)
    if opt.shape.frame3d:                    # as the refine: the judge's arcs as written
        val = dict(val, lon_shift=(0.0,) * len(opt.shape.arcs))
    X, _obj, viol, _n = opt.grid(val, bounds, with_n=True)
    judge_problem = lambda z: opt.judge_problem(z, val, scn) if opt.shape.frame3d else opt.problem_at(z, val, scn)
    # the closest grid point whose arcs all have a length and which the judge flies to its end
    x = next(X[i] for i in np.argsort(viol) if min(a.phi_len for a in judge_problem(X[i]).arcs) > 0.05
             and end_state_3d(judge_problem(X[i])).status == "ok")

    def match(z):
        e = end_state_3d(judge_problem(z))
        assert e.status == "ok", e
        rp, vp = planet_in_frame(val, val["jd_dep"] + float(days_from_t(e.t, val["r0_au"])))
        return np.concatenate([e.r - rp, e.v - vp, [e.t]])
    dres, dt = shot_jac_3d(opt, x, val, scn)
    assert dres.shape == (6, len(x))
    _agree_with_differences(np.vstack([dres, dt]), match, x, opt.shape.free)


def test_the_planar_rendezvous_shots_derivatives_agree_with_differences(rendezvous_3d):
    """planar_shot_jac of a planar rendezvous (the same mapping with target.planar: true): the
    position rows, the velocity rows (v_r = -du / sqrt k, v_t = u / sqrt k against the planet's
    ephemeris v_r, v_t) and the flight time, against central differences of the match written out
    from public pieces, at the closest grid point with arcs of some length. Bound: 1e-6 of the
    Jacobian's largest entry, as above."""
    from astral.core.elements import physical_from_state
    from astral.scenario import validate_mapping
    d = dict(rendezvous_3d, target=dict(rendezvous_3d["target"], planar=True))
    scn = validate_mapping(d, "test")
    opt = CaseSolver().cache.for_scenario(scn)
    assert opt.shape.mode == "rendezvous" and not opt.shape.frame3d
    val, bounds = opt.case_values(scn)
    X, _obj, viol, _n = opt.grid(val, bounds, with_n=True)
    x = next(X[i] for i in np.argsort(viol) if min(a.phi_len for a in opt.problem_at(X[i], val, scn).arcs) > 0.05
             and end_state(opt.problem_at(X[i], val, scn))[-1] == "ok")

    def match(z):
        u, du, k, t, phi = _end(opt.problem_at(z, val, scn))
        tp = target_polar_in(val, val["jd_dep"] + float(days_from_t(t, val["r0_au"])))
        r, rp = 1.0 / u, float(tp.r_au) / val["r0_au"]
        _r, vr, vt = physical_from_state(u, du, k)
        return np.array([r * math.cos(phi) - rp * math.cos(float(tp.phi)), r * math.sin(phi) - rp * math.sin(float(tp.phi)),
                         vr - float(tp.vr_kms) / val["V_kms"], vt - float(tp.vt_kms) / val["V_kms"], t])
    dres, dt = planar_shot_jac(opt, x, val, scn)
    assert dres.shape == (4, len(x))
    _agree_with_differences(np.vstack([dres, dt]), match, x, opt.shape.free)
