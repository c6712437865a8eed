"""The variable-mass, general-power-law model (astral.propagate.spacecraft, time domain) against
the phi-domain propagator (astral.propagate.numeric, eq. 15) and exact closed forms.

Both integrators run DOP853 at rtol = atol = 1e-12; their difference over a few
revolutions is their global error, ~1e-11 (tests/test_cartesian.py), so 1e-9 leaves
>10x margin everywhere below (measured values next to each assertion)."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from astral.constants import G0_M_S2, accel_unit_m_s2, time_unit_s
from astral.core.dynamics import rhs_accel
from astral.propagate import propagate
from astral.problem import Direction, Spacecraft, State, single_arc
from astral.propagate.spacecraft import propagate_spacecraft

TWO_PI = 2.0 * np.pi
MASS, THRUST = 1200.0, 0.04           # kg, N: a = 0.033 mm/s^2, eps = 0.0126 at 1.5 AU


def _problem(alpha, sc, rev=3.0, r0_au=1.5, angle=30.0, **kw):
    init = State(1.0, 0.05, 1.0 / 1.1)
    eps = THRUST / MASS / accel_unit_m_s2(r0_au)
    return single_arc(alpha, eps, Direction.from_angles(angle), init, TWO_PI * rev,
                      r0_au=r0_au, spacecraft=sc, **kw)


def test_constant_mass_power_law_matches_numeric():
    """isp -> inf: constant mass, thrust ~ (r0/r)^alpha, so the model is eq. (15) with
    eps = thrust/(m g_sun(r0)); r0 = 1.5 AU also checks the unit conversions."""
    sc = Spacecraft(MASS, THRUST, isp_s=1e30, power_alpha=1.4)
    pr = _problem(1.4, sc)
    assert 0.01 < pr.eps < 0.05
    s = propagate(pr, points=151)                    # dispatches to the spacecraft model
    n = propagate(pr.with_(spacecraft=None), points=151)
    assert s.method == "spacecraft" and s.status == n.status == "ok"
    assert s.extra["eps_equivalent"] == pytest.approx(pr.eps, rel=1e-15)
    # measured |dr|/r 1.5e-11, |dk|/k 1.5e-11, |dt|/t 2.8e-12; mass exactly constant
    assert np.max(np.abs(s.u / n.u - 1)) < 1e-9
    assert np.max(np.abs(s.k / n.k - 1)) < 1e-9
    assert np.max(np.abs(s.t - n.t)) < 1e-9 * n.t[-1]
    assert np.max(np.abs(s.extra["mass_kg"] / MASS - 1)) < 1e-15


def _phi_domain_variable_mass(pr, phi):
    """Reference in the other independent variable: eq. (15) planar with a = a0 P(r)/m and
    dm/dphi = -mdot0 P(r) dt/dphi, constant power P = 1 (alpha = 0)."""
    sc, d = pr.spacecraft, pr.arcs[0].direction
    a0 = sc.thrust_n / sc.mass_kg / accel_unit_m_s2(pr.r0_au)
    mdot0 = sc.thrust_n / (G0_M_S2 * sc.isp_s) * time_unit_s(pr.r0_au) / sc.mass_kg

    def fun(p, y):
        u, du, k, t, m = y
        d1, d2, d3, d4, _, _ = rhs_accel(u, du, k, 0.0, 0.0, a0 / m, d.eta, d.zeta, 0.0)
        return [d1, d2, d3, d4, -mdot0 * d4]
    s0 = pr.initial
    sol = solve_ivp(fun, (0.0, phi[-1]), [s0.u, s0.du, s0.k, s0.t, 1.0], method="DOP853",
                    rtol=1e-12, atol=1e-12, t_eval=phi)
    return sol.y


def test_variable_mass_rocket_equation_and_phi_reference():
    isp = 6000.0
    sc = Spacecraft(MASS, THRUST, isp_s=isp, power_alpha=0.0)
    pr = _problem(0.0, sc, rev=2.0)
    s = propagate_spacecraft(pr, points=201)
    assert s.status == "ok"
    # constant power: m(t) = m0 - thrust/(g0 isp) t exactly (dm/dt is constant, DOP853
    # integrates it exactly; the residual is t's round-off): measured 4.4e-16 relative
    mdot_kg_s = THRUST / (G0_M_S2 * isp)
    m_exact = MASS - mdot_kg_s * s.t * time_unit_s(pr.r0_au)
    assert np.max(np.abs(s.extra["mass_kg"] / m_exact - 1)) < 1e-12
    assert s.extra["mass_kg"][-1] < 0.9 * MASS      # the mass really changed (by 12 %)
    # against the same physics integrated in phi (eq. 15 + mass): measured |dr|/r
    # 1.6e-11, |dt| 6.5e-12 relative, |dm| 8.9e-13 relative
    ref = _phi_domain_variable_mass(pr, s.phi)
    assert np.max(np.abs(s.u / ref[0] - 1)) < 1e-9
    assert np.max(np.abs(s.t - ref[3])) < 1e-9 * s.t[-1]
    assert np.max(np.abs(s.extra["mass_kg"] / (MASS * ref[4]) - 1)) < 1e-9


def test_variable_mass_reaches_radius_sooner():
    """Same thrust, lighter spacecraft -> larger acceleration -> reaches r = 2 r0 sooner,
    in time and in phi; the constant-mass run is the isp -> inf limit."""
    runs = {}
    for isp in (3000.0, 1e30):
        sc = Spacecraft(MASS, THRUST, isp_s=isp, power_alpha=0.0)
        pr = _problem(0.0, sc, rev=40.0, stop_radius=2.0)
        runs[isp] = propagate_spacecraft(pr, points=400)
    v, c = runs[3000.0], runs[1e30]
    assert v.status == c.status == "stop_radius"
    assert abs(v.r[-1] - 2.0) < 1e-12 and abs(c.r[-1] - 2.0) < 1e-12
    # measured: t 16.7 vs 23.8 T1 (-30 %), phi 10.3 vs 13.1 rad, 17 % of the mass used
    assert v.t[-1] < 0.97 * c.t[-1]
    assert v.phi[-1] < c.phi[-1]


def test_table_and_polynomial_equal_power_law():
    """Log-log table sampled from a power law, and polynomials that are power laws,
    reproduce the power-law runs to round-off (same ODE, different arithmetic): measured
    |dr|/r 4.7e-15 (table), 1.2e-14 (r^2 polynomial), 0 (constant)."""
    alpha = 1.7
    r_tab = np.geomspace(0.3, 10.0, 9)
    runs = []
    for law in (dict(power_alpha=alpha),
                dict(power_r_au=tuple(r_tab), power_factor=tuple(3.0 * r_tab ** -alpha))):
        sc = Spacecraft(MASS, THRUST, isp_s=3000.0, **law)
        runs.append(propagate_spacecraft(_problem(alpha, sc, rev=2.0), points=101))
    assert not runs[1].warnings                     # stayed inside the table
    assert np.max(np.abs(runs[0].u / runs[1].u - 1)) < 1e-12
    assert np.max(np.abs(runs[0].extra["mass_kg"] / runs[1].extra["mass_kg"] - 1)) < 1e-12
    # P(r) = r^2 (thrust growing with distance) is the power law alpha = -2, normalized
    # at r0 = 2 AU; P = const is alpha = 0.
    # (the r^2 thrust exhausts the propellant after ~0.9 rev: run 0.75 rev)
    for poly, a, rev in (((5.0, 0.0, 0.0), -2.0, 0.75), ((7.0,), 0.0, 1.5)):
        out = []
        for law in (dict(power_alpha=a), dict(power_poly=poly)):
            sc = Spacecraft(MASS, THRUST, isp_s=3000.0, **law)
            out.append(propagate_spacecraft(_problem(a, sc, rev=rev, r0_au=2.0), points=101))
        assert out[0].status == out[1].status == "ok"
        assert np.max(np.abs(out[0].u / out[1].u - 1)) < 1e-12
    # and a different law really gives a different trajectory (the test can fail)
    assert np.max(np.abs(out[0].u / runs[0].u - 1)) > 1e-3


def test_table_extrapolation_warns_and_bad_laws_raise():
    sc = Spacecraft(MASS, THRUST, isp_s=3000.0, power_r_au=(1.4, 1.6), power_factor=(1.0, 0.9))
    tr = propagate_spacecraft(_problem(1.0, sc, rev=2.0), points=51)
    assert tr.status == "ok" and any("power table" in w for w in tr.warnings)
    with pytest.raises(ValueError, match="only one"):
        propagate_spacecraft(_problem(1.0, Spacecraft(MASS, THRUST, 3000.0, power_poly=(1.0,),
                                                      power_alpha=1.0)))
    with pytest.raises(ValueError, match="increasing"):
        propagate_spacecraft(_problem(1.0, Spacecraft(MASS, THRUST, 3000.0,
                                                      power_r_au=(2.0, 1.0),
                                                      power_factor=(1.0, 1.0))))
    with pytest.raises(ValueError, match="isp"):
        propagate_spacecraft(_problem(1.0, Spacecraft(MASS, THRUST, 0.0, power_alpha=1.0)))


def test_propellant_exhaustion_is_a_failed_row():
    """alpha = 0, isp = 2000 s: a/m grows without bound, m -> 0 within 3 rev; the run ends
    with status 'failed' and a message, not an exception (failures are data)."""
    sc = Spacecraft(MASS, THRUST, isp_s=2000.0, power_alpha=0.0)
    tr = propagate_spacecraft(_problem(0.0, sc, rev=3.0), points=100)
    assert tr.status == "failed" and "mass exhausted" in tr.message
    assert tr.extra["mass_kg"][-1] < 1e-5 * MASS
    assert len(tr.phi) == len(tr.extra["mass_kg"]) and tr.phi[-1] < 3 * TWO_PI


def test_dry_mass_burnout_then_coast():
    """With a dry mass the engine stops when the propellant is gone and the rest is a Kepler
    coast (not a failed trajectory): constant power (alpha = 0), so the burn-out time is the
    rocket equation's t_b = (m0 - m_dry)/mdot exactly; after it the mass stays at the dry
    mass and the osculating elements stay constant (to the integrator's 1e-12 tolerance)."""
    from astral.core.elements import elements_from_state
    m0, dry, F, isp = 1000.0, 900.0, 0.5, 1000.0
    sc = Spacecraft(mass_kg=m0, thrust_n=F, isp_s=isp, power_alpha=0.0, dry_mass_kg=dry)
    prob = single_arc(0.0, 0.0, Direction.from_angles(0), State(1.0, 0.0, 1.0), 6 * np.pi,
                      spacecraft=sc)
    tr = propagate_spacecraft(prob, points=600)
    assert tr.status == "ok" and tr.extra["burnout_phi"] is not None
    assert any("propellant exhausted" in w for w in tr.warnings)
    t_b = (m0 - dry) / (F / (G0_M_S2 * isp)) / time_unit_s(1.0)       # rocket equation, T1 units
    m = tr.extra["mass_kg"]
    after = tr.t > t_b
    assert after.any() and (~after).any()
    np.testing.assert_allclose(m[after], dry, rtol=1e-12)
    assert (m[~after] > dry).all()
    f, e, w = elements_from_state(tr.u[after], tr.du[after], tr.k[after], tr.phi[after])
    assert np.ptp(f) < 1e-9 and np.ptp(e) < 1e-9
    # without a dry mass the same burn keeps thrusting past t_b (the mass keeps falling)
    tr2 = propagate_spacecraft(prob.with_(spacecraft=Spacecraft(mass_kg=m0, thrust_n=F, isp_s=isp,
                                                                power_alpha=0.0)), points=600)
    assert tr2.extra["mass_kg"][-1] < dry
