"""The numeric judge of a problem with out-of-plane motion is the exact 3-D motion.

eq. (15) sets sin psi = psi, cos psi = 1 (eq. (10)): exact in the ecliptic, O(psi^2) off it. A
problem with an elevation (or psi0, dpsi0 != 0) is therefore judged by the Cartesian equations
in time (astral.propagate.exact_3d: heyoka's time-domain integrator, or DOP853), and `astral
compare` measures every method against that.

Measured (alpha 1.4, eps 0.01, e0 = 0.2, 30 deg in-plane, 3 revolutions, 200 points):
eq. (15)'s largest |r/r_exact - 1| is 6.1e-6, 2.4e-5, 9.6e-5, 3.7e-4 at 2.5, 5, 10, 20 deg of
elevation (ecliptic frame; orbit frame 6.3e-6 .. 3.8e-4): order 1.99 in sin(elevation),
coefficient 3.1e-3 (3.2e-3). The judge on heyoka against DOP853: r 2.4e-11, t 1.5e-10, psi 6e-13.
On scenarios/out-of-plane.yaml (10 deg) in the orbit frame, semi3 is 1.65e-5 off the exact
motion in r; against eq. (15) it had read 9.3e-5 (the judge's own error). In the ecliptic frame
it is 1.0e-4 off (first order in the elevation's coupling); against eq. (15) it had read 7.8e-6.
"""
import numpy as np
import pytest

from astral.api import compare_scenario, propagate_problem
from astral.core.elements import state_from_elements
from astral.problem import Direction, State, single_arc
from astral.propagate import exact_3d, is_planar, propagate, taylor
from astral.propagate.cartesian import propagate_cartesian
from astral.scenario import read_yaml, validate_mapping

U0, DU0, K0 = (float(v) for v in state_from_elements(1.0, 0.2, np.radians(60.0)))


def _problem(elevation_deg, frame="ecliptic", angle_deg=30.0):
    return single_arc(1.4, 0.01, Direction.from_angles(angle_deg, elevation_deg, frame), State(U0, DU0, K0, 0.0),
                      6.0 * np.pi)


@pytest.mark.parametrize("frame", ["ecliptic", "orbit"])
def test_out_of_plane_judge_is_the_exact_motion(frame):
    """propagate() of a 3-D problem: the Cartesian equations on heyoka, equal to the independent
    DOP853 Cartesian run (propagate_cartesian) to 1e-10 in r and 1e-9 in t (measured 2.4e-11,
    1.5e-10), psi to 1e-11 rad (6e-13)."""
    pr = _problem(10.0, frame)
    assert not is_planar(pr)
    h = propagate(pr, points=200)
    assert h.extra["equations"] == "cartesian" and h.extra["integrator"] == "heyoka" and h.status == "ok"
    s = propagate_cartesian(pr, points=200)
    assert np.array_equal(h.phi, s.phi)
    assert np.max(np.abs(h.r / s.r - 1.0)) < 1e-10
    assert np.max(np.abs(h.t - s.t)) < 1e-9
    assert np.max(np.abs(h.psi - s.psi)) < 1e-11
    d = propagate(pr, points=200, integrator="scipy")
    assert d.extra["integrator"] == "scipy" and np.max(np.abs(d.r / s.r - 1.0)) < 1e-12


def test_planar_judge_is_still_eq15():
    """Without out-of-plane motion eq. (15) is exact and stays the judge (bit for bit taylor's)."""
    pr = _problem(0.0)
    assert is_planar(pr)
    h = propagate(pr, points=50)
    assert "equations" not in h.extra
    assert np.array_equal(h.r, taylor.propagate(pr, points=50).r)


@pytest.mark.parametrize("frame", ["ecliptic", "orbit"])
def test_eq15_is_second_order_off_the_plane(frame):
    """eq. (15) against the exact judge: O(sin^2 elevation), fitted over 2.5-20 deg (order 1.99,
    coefficient 3.1e-3 / 3.2e-3): order in [1.9, 2.1], coefficient in [1.5e-3, 6e-3]. This is what
    the exact judge removes from every 3-D error."""
    els = np.array([2.5, 5.0, 10.0, 20.0])
    err = []
    for el in els:
        pr = _problem(el, frame)
        ex = exact_3d(pr, points=200)
        err.append(np.max(np.abs(taylor.propagate(pr, points=200).r / ex.r - 1.0)))
    p = np.polyfit(np.log(np.sin(np.radians(els))), np.log(err), 1)
    assert 1.9 < p[0] < 2.1
    assert 1.5e-3 < np.exp(p[1]) < 6e-3


def test_compare_measures_against_the_exact_motion():
    """`astral compare` on out-of-plane.yaml: semi3's max_rel_err_r is its error against the exact
    motion (the independent DOP853 Cartesian run), not against eq. (15): orbit frame 1.65e-5
    (read 9.3e-5 before), ecliptic 1.0e-4 (read 7.8e-6)."""
    got = {}
    for frame in ("orbit", "ecliptic"):
        m = read_yaml("scenarios/out-of-plane.yaml")
        m.setdefault("thrust", {})["frame"] = frame
        scn = validate_mapping(m, "out-of-plane.yaml")
        df = compare_scenario(scn).set_index("method")
        pr = scn.to_problem()
        ex = propagate_cartesian(pr, points=scn.model.propagate.points)
        tr = propagate_problem(pr, method="semi3", phi=ex.phi)
        indep = float(np.max(np.abs(tr.r / ex.r - 1.0)))
        assert abs(df.loc["semi3", "max_rel_err_r"] / indep - 1.0) < 1e-5
        got[frame] = indep
    assert 1e-5 < got["orbit"] < 3e-5
    assert 6e-5 < got["ecliptic"] < 2e-4


def test_end_state_without_dense_output_is_the_trajectorys_end():
    """An end state needs no dense output: the time-domain judge asks heyoka's segments for it
    only when the arc has output points inside it (0.84 ms per 15-step segment with it against
    0.03 without; end_state_3d of a Mars flyby 2.1 -> 0.16 ms). The end is the arc-end event's
    state either way: bit for bit the end of a 200-point run, thrust then coast, both frames, and
    on DOP853; a segment asked for no dense output returns none, and the same event state."""
    from astral.problem import Arc, Problem
    from astral.propagate import end_state_3d
    from astral.propagate.cartesian import initial_state
    from astral.propagate.exact3d import trajectory_3d
    from astral.propagate.taylor_time import power_law_segment
    from astral.settings import DEFAULT
    for frame in ("ecliptic", "orbit"):
        d = Direction.from_angles(35.0, 8.0, frame)
        pr = Problem(alpha=1.4, eps=0.03, arcs=(Arc(6.1, d), Arc(1.0, None)), initial=State(U0, DU0, K0, 0.0),
                     phi_end=7.1)
        for integrator in ("heyoka", "scipy"):
            e = end_state_3d(pr, integrator=integrator)
            tr = trajectory_3d(pr, points=200, integrator=integrator)
            y = initial_state(tr.u[-1], tr.du[-1], tr.k[-1], tr.psi[-1], tr.dpsi[-1], tr.phi[-1])
            assert e.status == "ok" and tr.phi[-1] == 7.1
            assert np.array_equal(e.r, y[:3]) and np.array_equal(e.v, y[3:6]) and e.t == tr.t[-1]
        seg = power_law_segment(1.4, 0.03)
        y0 = initial_state(U0, DU0, K0, 0.0, 0.0, 0.0, 1.0)
        a, b = (seg(d, y0, 0.0, None, 6.1, DEFAULT, None, dense=flag) for flag in (True, False))
        assert a.kind == b.kind == "arc_end" and a.sol is not None and b.sol is None
        assert a.te == b.te and np.array_equal(a.ye, b.ye) and a.nsteps == b.nsteps
        r = seg(d, y0, 0.0, 1.05, 6.1, DEFAULT, None, dense=False)    # an earlier event: the same, no output
        assert r.kind == "stop_radius" and r.sol is None and abs(np.linalg.norm(r.ye[:3]) - 1.05) < 1e-12
