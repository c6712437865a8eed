"""The analytic dispatcher (astral.analytic.propagate): arcs, coasts, stop_radius,
escape, and the domain-of-validity flags that keep a confident wrong number out of
the tables."""
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from astral import analytic
from astral.propagate import numeric
from astral.cli import main
from astral.core.elements import elements_from_state, state_from_elements
from astral.problem import Arc, Direction, Problem, State, single_arc
from astral.scenario import load

ROOT = Path(__file__).resolve().parents[1]


def circ(alpha, eps, angle, phi_end, **kw):
    return single_arc(alpha, eps, Direction.from_angles(angle), State(1.0, 0.0, 1.0), phi_end, **kw)


def test_fig8_first_flagged_second_trusted():
    prob = load(str(ROOT / "scenarios" / "thesis-fig8.yaml")).to_problem()
    first = analytic.propagate(prob, points=100, method="first")
    second = analytic.propagate(prob, points=100, method="second")
    # eps r^(2-alpha) = 0.05 at alpha = 2: above the first approximation's 0.02 (its error
    # here is 25 %, docs/notes/thesis-check.md §7.1); within the second's 0.05 for r (error 4 %), but its
    # time of flight is first order (11 % off here): flagged for the time, not for r
    assert not first.valid.any() and any("exceeds 0.02" in w for w in first.warnings)
    assert not second.valid.any()
    assert [w for w in second.warnings if "time of flight" in w] and \
        not [w for w in second.warnings if "expansion is not accurate" in w]


def test_linear_flags_large_eccentricity():
    u0, du0, k0 = state_from_elements(1.0, 0.3, 0.0)
    prob = single_arc(1.4, 0.005, Direction.from_angles(0), State(u0, du0, k0), 20.0)
    tr = analytic.propagate(prob, points=50, method="linear")
    assert not tr.valid.any() and any("e^2 > eps" in w for w in tr.warnings)
    assert analytic.propagate(prob, points=50, method="first").valid.all()


def test_escape_is_reported_and_table_ends():
    # alpha = 0, transverse: the averaged f reaches 0 at phit = 0.25 (docs/notes/thesis-check.md §2.3)
    prob = circ(0.0, 0.01, 0, 0.4 / 0.01)
    tr = analytic.propagate(prob, points=400, method="first")
    assert tr.status == "escape"
    assert tr.phi[-1] < 0.26 / 0.01
    assert not tr.valid[-1]


def test_stop_radius_located_on_the_analytic_arc():
    prob = circ(1.4, 0.005, 0, 400.0, stop_radius=1.524)
    tr = analytic.propagate(prob, points=300, method="second")
    num = numeric.propagate(prob, points=300)
    assert tr.status == "stop_radius" and tr.r[-1] == pytest.approx(1.524, abs=1e-10)
    assert (tr.r[:-1] < 1.524).all()
    # second approximation, e0 = 0: the event angle agrees with the numeric one to O(eps)
    # relative (measured 3e-4 here)
    assert abs(tr.phi[-1] - num.phi[-1]) / num.phi[-1] < 2 * 0.005


def test_multi_arc_chaining_and_coast():
    d = Direction.from_angles(20)
    arcs = (Arc(1.5 * 2 * math.pi, d), Arc(math.pi, None), Arc(2 * math.pi, Direction.from_angles(-10)))
    prob = Problem(alpha=1.4, eps=0.005, arcs=arcs, initial=State(1.0, 0.0, 1.0), phi_end=4.5 * 2 * math.pi)
    b = prob.arc_bounds
    phi = np.array([b[1] - 1e-9, b[1], b[1] + 1.0, b[2] - 1e-9, b[2]])
    tr = analytic.propagate(prob, phi=phi, method="second")
    # continuous across the boundaries (to the 1e-9 step)
    assert abs(tr.u[1] - tr.u[0]) < 1e-8 and abs(tr.t[1] - tr.t[0]) < 1e-8
    assert abs(tr.u[4] - tr.u[3]) < 1e-8
    # the coast is an exact Kepler arc: osculating elements constant
    f1, e1, w1 = elements_from_state(tr.u[1], tr.du[1], tr.k[1], tr.phi[1])
    f2, e2, w2 = elements_from_state(tr.u[2], tr.du[2], tr.k[2], tr.phi[2])
    assert (f1, e1) == pytest.approx((f2, e2), rel=1e-12) and w1 == pytest.approx(w2, abs=1e-10)
    # and the whole chain stays within the second approximation's error of the truth
    num = numeric.propagate(prob, phi=phi)
    assert np.max(np.abs(tr.r - num.r) / num.r) < 50 * 0.005 ** 2


def test_cli_warns_once_on_stderr(tmp_path):
    res = CliRunner().invoke(main, ["propagate", str(ROOT / "scenarios" / "thesis-fig8.yaml"),
                                    "--method", "first", "--points", "20"])
    assert res.exit_code == 0
    warn = [ln for ln in res.stderr.splitlines() if "warning" in ln]
    assert len(warn) == 1 and "exceeds 0.02" in warn[0]
    assert "False" in res.stdout.splitlines()[1]     # the valid column


def test_out_of_plane_psi_and_its_domain():
    from astral.problem import Direction
    d = Direction.from_angles(0, 20)          # xi = sin 20 deg
    ok = single_arc(1.4, 0.005, d, State(1.0, 0.0, 1.0), 40.0)
    tr = analytic.propagate(ok, points=200, method="second")
    num = numeric.propagate(ok, points=200)
    # psi = O(eps) displaced orbit; section VII at e0 = 0 is accurate to O(eps^2) in psi
    # (tests/test_outofplane.py); here |dpsi| is compared with 10 eps^2
    assert tr.valid.all() and np.max(np.abs(num.psi)) > 1e-3
    assert np.max(np.abs(tr.psi - num.psi)) < 10 * 0.005 ** 2
    u0, du0, k0 = state_from_elements(1.0, 0.3, 0.0)
    bad = single_arc(1.4, 0.005, d, State(u0, du0, k0), 40.0)
    tr = analytic.propagate(bad, points=50, method="first")
    assert not tr.valid.any() and any("out of the ecliptic" in w for w in tr.warnings)


def test_table_ends_where_the_analytic_solution_breaks_down(tmp_path):
    """Fig. 9 alpha = 1.4 over 4 revolutions without stop_radius: the hybrid second
    approximation runs past its escape; the table must end there: no negative radii, no
    NaN, status escape with the reason (reviewer: 81 rows with r < 0 before the fix)."""
    sc = load(str(ROOT / "scenarios" / "thesis-fig9-alpha1.4.yaml"))
    prob = sc.to_problem().with_(phi_end=8 * math.pi, stop_radius=None)
    tr = analytic.propagate(prob, points=486, method="second")
    assert tr.status == "escape" and "leaves its domain" in tr.message
    assert (tr.u > 0).all() and np.isfinite(tr.t).all() and np.isfinite(tr.extra["eps_local"]).all()
    assert tr.phi[-1] < 8 * math.pi


def test_hyperbolic_start_with_analytic_method_is_bad_input(tmp_path):
    p = tmp_path / "hyp.yaml"
    p.write_text("name: hyp\nmodel: {alpha: 1.4, epsilon: 0.01}\nthrust: {angle_deg: 0}\n"
                 "initial: {state: {r: 1.0, vr: 0.0, vt: 1.5}}\npropagate: {revs: 1, points: 5}\n")
    res = CliRunner().invoke(main, ["propagate", str(p)])
    assert res.exit_code == 2 and f"{p}: initial: the initial orbit is not an ellipse" in res.stderr
    res = CliRunner().invoke(main, ["propagate", str(p), "--method", "numeric"])
    assert res.exit_code == 0 and "escape" in res.stderr
