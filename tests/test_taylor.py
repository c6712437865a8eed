"""The heyoka numeric judge (astral.propagate.taylor, eq. 15, Taylor tol = 1e-12) against the
scipy DOP853 propagator (astral.propagate.numeric, rtol = atol = 1e-12), its events, the
Trajectory contract, arc chaining and the reuse of the compiled integrator.

Tolerances: on bounded trajectories the difference heyoka - DOP853 is DOP853's own global
error: heyoka at 1e-12 agrees with heyoka at 1e-15 to <= 2.4e-13 in r (measured below),
while DOP853 is off by 5e-12..1e-10, growing ~linearly with the revolutions (1e-11 at
1.5-5 rev, 5.4e-11 at 15.5 rev, 9.7e-11 at 32 rev). Hence 1e-10 in r and t (relative),
2e-10 in r at 32 rev, and 1e-12 for heyoka's self-convergence."""
import numpy as np
import pytest

from astral.core.elements import elements_from_state, state_from_elements
from astral.problem import Arc, Direction, Problem, State, single_arc
from astral.propagate import end_state, numeric, propagate, taylor, taylor_batch
from astral.settings import DEFAULT, Settings

TWO_PI = 2.0 * np.pi
FINE = DEFAULT.with_(rtol=1e-15)
CASES = [  # alpha, angle_deg, elevation_deg, e0, eps, revolutions
    (0.0, 0.0, 0.0, 0.0, 0.01, 4.0),
    (1.4, 45.0, 0.0, 0.3, 0.05, 1.5),
    (2.0, 45.0, 0.0, 0.1, 0.05, 2.6),
    (3.0, 0.0, 0.0, 0.3, 0.0025, 32.0),
    (1.5, 45.0, 0.0, 0.5, 0.005, 15.5),
    (1.37, -30.0, 0.0, 0.5, 0.01, 3.0),      # non-integer alpha, inward radial component
    (1.0, 20.0, 90.0, 0.1, 0.01, 2.0),       # out of plane
    (2.5, 60.0, 30.0, 0.2, 0.02, 5.0),
    (0.5, 10.0, -20.0, 0.5, 0.003, 6.0),
]


def _problem(alpha, angle, elevation, e0, eps, revs, **kw):
    u, du, k = state_from_elements(1.0 / (1.0 + e0), e0, 0.0)   # u0 = 1 at periapsis
    return single_arc(alpha, eps, Direction.from_angles(angle, elevation),
                      State(float(u), float(du), float(k)), TWO_PI * revs, **kw)


def _multi_arc():
    u, du, k = state_from_elements(1.0, 0.2, 0.7)
    return Problem(alpha=1.0, eps=0.02, arcs=(Arc(3.0, Direction.from_angles(30.0)), Arc(5.0, None),
                                              Arc(4.0, Direction.from_angles(-60.0, 10.0))),
                   initial=State(float(u), float(du), float(k)), phi_end=12.0)


def _errors(a, b):
    return (np.max(np.abs(a.u / b.u - 1.0)), np.max(np.abs(a.t - b.t)) / b.t[-1],
            np.max(np.abs(a.psi - b.psi)))


@pytest.mark.parametrize("case", CASES, ids=lambda c: "a{}-{}deg-el{}-e{}-eps{}-rev{}".format(*c))
def test_agrees_with_dop853(case):
    pr = _problem(*case)
    pts = int(50 * case[-1]) + 1
    h = taylor.propagate(pr, points=pts)
    s = numeric.propagate(pr, points=pts)
    f = taylor.propagate(pr, points=pts, settings=FINE)
    assert h.status == s.status == "ok" and h.method == s.method == "numeric"
    np.testing.assert_array_equal(h.phi, s.phi)
    er, et, ep = _errors(h, s)
    assert er < 1e-10 * max(1.0, case[-1] / 16.0)        # measured <= 9.7e-11 (32 rev), see doc
    assert et < 1e-10                                    # measured <= 1.5e-11 (of t_end)
    assert ep < 1e-11                                    # |dpsi|, measured <= 5.5e-13
    # heyoka's own error: vs heyoka at 1e-15, measured <= 2.4e-13 (r), 2.2e-13 (t)
    fr, ft, fp = _errors(h, f)
    assert fr < 1e-12 and ft < 1e-12 and fp < 1e-13


def test_multi_arc_coast_agrees_and_chains():
    """thrust - coast - thrust (out of plane on the last arc): vs DOP853 (measured 7e-12 in r),
    the coast keeps (f, e, omega) to heyoka's error, and chaining single-arc runs from the
    previous end state reproduces the multi-arc run (the same steps: measured exactly 0)."""
    pr = _multi_arc()
    b = np.cumsum((0.0,) + tuple(a.phi_len for a in pr.arcs))
    phi = np.linspace(0.0, pr.phi_end, 241)
    h, s = taylor.propagate(pr, phi=phi), numeric.propagate(pr, phi=phi)
    assert h.status == s.status == "ok" and len(h.phi) == len(phi)
    er, et, ep = _errors(h, s)
    assert er < 1e-10 and et < 1e-10 and ep < 1e-11
    f, e, om = elements_from_state(h.u, h.du, h.k, h.phi)
    c = (h.phi > b[1]) & (h.phi < b[2])
    assert np.ptp(f[c]) == 0.0                           # k' = 0 exactly on a coast
    assert np.ptp(e[c]) < 1e-12 and np.ptp(np.unwrap(om[c])) < 1e-12    # measured 4e-16, 2e-15
    y = pr.initial
    for arc, a0, a1 in zip(pr.arcs, b[:-1], b[1:]):
        sub = Problem(alpha=1.0, eps=0.02, arcs=(arc,), initial=y, phi_end=arc.phi_len)
        sel = (phi >= a0) & (phi <= a1)
        part = taylor.propagate(sub, phi=phi[sel] - a0)
        assert np.max(np.abs(part.u - h.u[sel])) < 1e-12
        assert np.max(np.abs(part.t - h.t[sel])) < 1e-12 * (1 + h.t[-1])
        y = State(*(float(v) for v in taylor.end_state(sub)[:6]))


def test_zero_thrust_is_kepler():
    """e0 = 0.9 over 3 rev: t vs Kepler's equation (measured 3.4e-14 relative, DOP853 6e-12;
    |de| 5.6e-16)."""
    e0, om0 = 0.9, -2.5
    f0 = 1.0 / (1.0 + e0 * np.cos(om0))
    u, du, k = state_from_elements(f0, e0, om0, 0.0)
    pr = single_arc(1.5, 0.0, Direction(1.0, 0.0), State(float(u), float(du), float(k)), 3 * TWO_PI)
    tr = taylor.propagate(pr, points=301)
    beta, n = e0 / (1.0 + np.sqrt(1.0 - e0 * e0)), (f0 * (1.0 - e0 * e0)) ** 1.5

    def M(nu):
        E = nu - 2.0 * np.arctan(beta * np.sin(nu) / (1.0 + beta * np.cos(nu)))
        return E - e0 * np.sin(E)
    tk = (M(tr.phi - om0) - M(-om0)) / n
    assert np.max(np.abs(tr.t - tk)) / tk[-1] < 1e-12
    f, e, _om = elements_from_state(tr.u, tr.du, tr.k, tr.phi)
    assert np.all(f == f0) and np.max(np.abs(e - e0)) < 1e-12


def _bracketed(pr, phi_event, value, settings=DEFAULT):
    """The event root on heyoka's own trajectory lies within [phi_event -+ 1e-12]:
    u - value changes sign there (the same run without the terminal event)."""
    free = pr.with_(stop_radius=None)
    tr = taylor.propagate(free, phi=[0.0, phi_event - 1e-12, phi_event + 1e-12],
                          settings=settings.with_(escape_radius=1e12))
    g = tr.u[1:] - value
    return g[0] * g[1] <= 0.0


def test_stop_radius_event():
    pr = single_arc(2.0, 0.05, Direction(1.0, 0.0), State(1.0, 0.0, 1.0), 20 * TWO_PI, stop_radius=1.5)
    phi = np.linspace(0.0, pr.phi_end, 2001)
    h, s = taylor.propagate(pr, phi=phi), numeric.propagate(pr, phi=phi)
    assert h.status == s.status == "stop_radius" and h.message.startswith("stop_radius at phi")
    assert abs(h.r[-1] - 1.5) < 1e-13                    # the event row: measured 0.0
    assert _bracketed(pr, h.phi[-1], 1.0 / 1.5)           # located to 1e-12 in phi
    # vs DOP853's event: measured 4.0e-12 in phi (both trajectories' error, not the root finding)
    assert abs(h.phi[-1] - s.phi[-1]) < 1e-10
    n = len(h.phi) - 1                                   # grid rows, then the event row
    np.testing.assert_array_equal(h.phi[:-1], phi[:n])
    assert phi[n] > h.phi[-1] > phi[n - 1] and np.all(h.r[:-1] < 1.5)
    assert len(h.phi) == len(s.phi)
    e = end_state(pr)
    assert e[-1] == "stop_radius" and e[6] == h.phi[-1] and e[0] == h.u[-1]


@pytest.mark.parametrize("radius,which", [(1e4, "u"), (1e8, "k")])
def test_escape_event(radius, which):
    """alpha = 0, eps = 0.2: escape at r = escape_radius (u event) or, with a far escape
    radius, at k = 1e-14 (the k event fires first). Located to 1e-12 on heyoka's own
    trajectory. Against DOP853 the escape phi differs by 4.0e-5 (u event) and 1.3e-4 (k):
    out there u ~ 1e-4, k ~ 1e-11, t ~ 500 and the thrust is 1e7 x gravity; heyoka's error
    control is relative to the state's largest component (t), absolute for the small u, k,
    so this tail is resolved to ~1e-4 only at tol 1e-12 (measured: heyoka moves onto
    DOP853's phi, which is stable to 1e-12 under tol changes, as its tol goes to 1e-14:
    1.3e-8, 4e-8, and 1e-15: 1e-9, 0). We allow 5e-4; use integrator='scipy' or
    rtol=1e-15 when the escape tail itself matters."""
    st = DEFAULT.with_(escape_radius=radius)
    pr = single_arc(0.0, 0.2, Direction(1.0, 0.0), State(1.0, 0.0, 1.0), 10 * TWO_PI)
    h, s = taylor.propagate(pr, points=200, settings=st), numeric.propagate(pr, points=200, settings=st)
    assert h.status == s.status == "escape" and h.message.startswith("escape at phi")
    assert np.all(np.diff(h.phi) > 0) and h.phi[-1] < pr.phi_end
    if which == "u":
        assert h.u[-1] == pytest.approx(st.escape_u, rel=1e-12)
        assert _bracketed(pr, h.phi[-1], st.escape_u)
    else:
        assert h.k[-1] == pytest.approx(taylor.K_ESCAPE, rel=1e-12) and h.u[-1] > st.escape_u
    assert abs(h.phi[-1] - s.phi[-1]) < 5e-4


def test_trajectory_contract():
    """Default grid, any phi order (rows in the caller's order), phi beyond phi_end dropped,
    end_state equal to the last grid row (same steps), extra['integrator']."""
    pr = _problem(*CASES[1])
    tr = propagate(pr, points=57)
    np.testing.assert_array_equal(tr.phi, np.linspace(0.0, pr.phi_end, 57))
    assert tr.status == "ok" and tr.message == "" and tr.valid.all() and tr.extra["integrator"] == "heyoka"
    rng = np.random.default_rng(1)
    phi = rng.permutation(tr.phi)
    sh = propagate(pr, phi=np.concatenate([phi, [pr.phi_end + 1.0]]))
    np.testing.assert_array_equal(sh.phi, phi)
    order = np.argsort(phi)
    assert np.max(np.abs(sh.u[order] - tr.u)) < 1e-15
    e = end_state(pr)
    assert e[-1] == "ok" and e[6] == pr.phi_end
    assert np.max(np.abs(np.array(e[:6]) - [tr.u[-1], tr.du[-1], tr.k[-1], tr.t[-1], 0, 0])) < 1e-13   # measured 0


def test_failure_is_a_status_not_an_exception():
    for init in (State(0.0, 0.0, 1.0), State(1.0, 0.0, -1.0)):       # u = 0; k < 0 (sqrt)
        pr = single_arc(0.0, 0.2, Direction(1.0, 0.0), init, TWO_PI)
        with np.errstate(all="ignore"):
            tr = taylor.propagate(pr, points=20)
        assert tr.status == "failed" and tr.message.startswith("integrator: non-finite state")
        assert taylor.end_state(pr)[-1] == "failed"


def test_compiled_once_and_reused():
    """A fresh cache compiles one integrator per shape (planar / out of plane, with / without
    the stop_radius event, tolerance); other eps, angles, alpha, stop and escape radii and
    coasts reuse it (runtime parameters)."""
    cache = taylor.TaylorCache()
    a = taylor.propagate(_problem(*CASES[0]), points=20, cache=cache)
    assert cache.compiles == 1
    taylor.end_state(_problem(*CASES[5]), cache=cache)
    taylor.propagate(_problem(*CASES[2]), points=20, cache=cache, settings=DEFAULT.with_(escape_radius=50.0))
    assert cache.compiles == 1
    b = taylor.propagate(_problem(1.37, -30.0, 0.0, 0.5, 0.02, 1.0, stop_radius=5.0), points=20, cache=cache)
    taylor.propagate(_problem(2.0, 10.0, 0.0, 0.1, 0.03, 1.0, stop_radius=1.2), points=20, cache=cache)
    assert cache.compiles == 2 and a.status == b.status == "ok"
    taylor.propagate(_multi_arc(), points=20, cache=cache)             # xi != 0: out of plane
    taylor.propagate(_problem(*CASES[6]), points=20, cache=cache)
    assert cache.compiles == 3
    taylor.propagate(_problem(*CASES[0]), points=20, cache=cache, settings=FINE)   # another tol
    assert cache.compiles == 4


def test_integrator_choice_and_scipy_fallback(monkeypatch, tmp_path):
    pr = _problem(*CASES[1])
    assert propagate(pr, points=5).extra["integrator"] == "heyoka"
    s1 = propagate(pr, points=5, integrator="scipy")
    s2 = propagate(pr, points=5, settings=DEFAULT.with_(integrator="scipy"))
    assert s1.extra["integrator"] == "scipy" and "nfev" in s1.extra and np.array_equal(s1.u, s2.u)
    with pytest.raises(ValueError, match="integrator"):
        propagate(pr, points=5, integrator="rk4")
    cfg = tmp_path / "c.yaml"
    cfg.write_text("numeric: {integrator: scipy}\n")
    assert Settings.from_file(cfg).integrator == "scipy"
    cfg.write_text("numeric: {integrator: euler}\n")
    with pytest.raises(Exception, match="numeric.integrator"):
        Settings.from_file(cfg)
    # heyoka not importable: one RuntimeWarning, scipy's answer
    import astral.propagate as ap
    monkeypatch.setitem(__import__("sys").modules, "heyoka", None)
    ap.heyoka_available.cache_clear()
    try:
        with pytest.warns(RuntimeWarning, match="falls back to scipy"):
            tr = propagate(pr, points=5)
        assert "nfev" in tr.extra and np.array_equal(tr.u, s1.u)
        assert end_state(pr)[-1] == "ok"                 # no second warning (filterwarnings = error)
    finally:
        ap.heyoka_available.cache_clear()


def test_batch_end_states_equal_the_scalar_judge():
    """taylor_batch.end_states: the same equations in SIMD lanes; every case (planar and out of
    plane, multi-arc, stop_radius and escape events firing in some lanes while the others go on,
    a failing lane) gives end_state's result: measured identical to ~1e-16."""
    probs = [_problem(*c) for c in CASES] + [
        _multi_arc(),
        single_arc(2.0, 0.05, Direction(1.0, 0.0), State(1.0, 0.0, 1.0), 20 * TWO_PI, stop_radius=1.5),
        single_arc(1.5, 0.01, Direction(1.0, 0.0), State(1.0, 0.0, 1.0), 10 * TWO_PI, stop_radius=1.2),
        single_arc(0.0, 0.2, Direction(1.0, 0.0), State(1.0, 0.0, 1.0), 10 * TWO_PI)]
    probs = probs + probs[::-1]
    cache = taylor.TaylorCache()
    batch = taylor_batch.end_states(probs, cache=cache)
    assert len(batch) == len(probs)
    for p, e in zip(probs, batch):
        s = taylor.end_state(p, cache=cache)
        assert e[-1] == s[-1]
        assert np.max(np.abs(np.array(e[:7]) - np.array(s[:7])) / np.maximum(1.0, np.abs(s[:7]))) < 1e-14
    assert {e[-1] for e in batch} == {"ok", "stop_radius", "escape"}


SC_MASS, SC_THRUST = 1200.0, 0.04
SC_TABLE = dict(power_r_au=(0.7, 1.0, 1.5, 2.0, 3.0), power_factor=(2.5, 1.6, 1.0, 0.62, 0.3))


@pytest.mark.parametrize("law,kw,bound", [
    (dict(power_alpha=1.4), {}, 1e-10),                                   # measured 1.9e-11
    (SC_TABLE, {}, 1e-9),                                                 # 2.4e-10, see below
    (SC_TABLE, dict(thrust=5.0, angle=-60.0), 1e-10),                     # 3.2e-11
    (dict(power_poly=(0.05, -0.6, 2.0)), {}, 1e-10),                      # 5.5e-11
    (dict(power_alpha=1.0, dry_mass_kg=1100.0), dict(thrust=20.0, isp=1500.0), 1e-10),   # 3.9e-11
    (dict(power_alpha=1.4), dict(thrust=3.0, stop_radius=1.6), 1e-10),    # 7.7e-12
], ids=["power-law", "table", "table-inward", "poly", "dry-mass-coast", "stop-radius"])
def test_spacecraft_model_on_heyoka_agrees_with_dop853(law, kw, bound):
    """The variable-mass time-domain model (same engine, heyoka segments) vs DOP853: r, t, mass,
    status, message and warnings. The table's power factor has kinks at its nodes: heyoka stops
    and restarts there (exact), DOP853 steps across them; measured heyoka - DOP853 2.4e-10 in r,
    heyoka vs heyoka at 1e-15 2e-12, DOP853 at 1e-13 vs heyoka at 1e-15 2e-11 -- DOP853's error."""
    from astral.constants import accel_unit_m_s2
    from astral.problem import Spacecraft
    from astral.propagate.spacecraft import propagate_spacecraft
    r0_au = 1.5
    sc = Spacecraft(SC_MASS, SC_THRUST * kw.get("thrust", 1.0), isp_s=kw.get("isp", 3000.0), **law)
    pr = single_arc(1.4, SC_THRUST / SC_MASS / accel_unit_m_s2(r0_au), Direction.from_angles(kw.get("angle", 20.0)),
                    State(1.0, 0.05, 1.0 / 1.1), 4 * TWO_PI, r0_au=r0_au, spacecraft=sc,
                    stop_radius=kw.get("stop_radius"))
    s = propagate_spacecraft(pr, points=200)
    h = propagate(pr, points=200)                        # the dispatch: heyoka
    assert h.extra["integrator"] == "heyoka" and s.extra["integrator"] == "scipy"
    assert h.status == s.status and h.message == s.message and h.warnings == s.warnings
    np.testing.assert_allclose(h.phi, s.phi, rtol=0, atol=1e-10)
    assert np.max(np.abs(h.u / s.u - 1.0)) < bound
    assert np.max(np.abs(h.t - s.t)) < bound * s.t[-1]
    assert np.max(np.abs(h.extra["mass_kg"] - s.extra["mass_kg"])) < bound * SC_MASS
