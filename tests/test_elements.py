"""Elements <-> state <-> physical round trips (astral.core.elements), checked on a seeded
random sample (phi anywhere incl. many revolutions, e in [0, 0.95], omega anywhere)
and against the classical closed forms of the Kepler conic (vis-viva, r v_t = H,
v_r = sqrt(mu/p) e sin nu). All maps are a few flops, so round-off is the only error:
tolerances are a few hundred ulps scaled by the condition number of the map."""
import numpy as np
import pytest

from astral.core.elements import (elements_from_state, energy, physical_from_state,
                             semi_major_axis, state_from_elements, state_from_physical)

ULP = np.finfo(float).eps
N = 20000


@pytest.fixture(scope="module")
def sample():
    rng = np.random.default_rng(20240611)
    f = rng.uniform(0.05, 5.0, N)
    e = rng.uniform(0.0, 0.95, N)
    e[:200] = 0.0                                  # exact circles
    e[200:400] = 0.95                              # the edge of the range
    omega = rng.uniform(-40.0, 40.0, N)            # omega anywhere, not reduced
    phi = rng.uniform(-60.0, 60.0, N)              # phi anywhere (unwrapped)
    return f, e, omega, phi


def _angle_diff(a, b):
    return np.angle(np.exp(1j * (a - b)))


def test_elements_state_elements_round_trip(sample):
    f, e, omega, phi = sample
    u, du, k = state_from_elements(f, e, omega, phi)
    f2, e2, om2 = elements_from_state(u, du, k, phi)
    # f = k is copied: exact.
    assert np.array_equal(f2, f)
    # e from (u/k - 1, -du/k): absolute round-off ~ (1+e) ulp times |phi - omega| (the
    # argument reduction of cos/sin at |theta| <= 100 rad loses log2(100) bits).
    assert np.max(np.abs(e2 - e)) < 200 * ULP * 100
    # omega is defined modulo 2 pi and only where e > 0; its error is (error in e sin, e cos)/e.
    m = e > 1e-3
    assert np.max(np.abs(_angle_diff(om2[m], omega[m])) * e[m]) < 200 * ULP * 100
    # contract: omega in (-pi, pi]; a circle gives e == 0 exactly.
    assert np.all((om2 > -np.pi) & (om2 <= np.pi))
    assert np.all(e2[e == 0.0] == 0.0)


def test_state_elements_state_round_trip(sample):
    f, e, omega, phi = sample
    u, du, k = state_from_elements(f, e, omega, phi)
    u2, du2, k2 = state_from_elements(*elements_from_state(u, du, k, phi), phi)
    scale = f * (1.0 + e)                          # |u|, |du| <= f (1 + e)
    assert np.max(np.abs(u2 - u) / scale) < 200 * ULP * 100
    assert np.max(np.abs(du2 - du) / scale) < 200 * ULP * 100
    assert np.array_equal(k2, k)


def test_state_physical_round_trip(sample):
    f, e, omega, phi = sample
    u, du, k = state_from_elements(f, e, omega, phi)
    r, vr, vt = physical_from_state(u, du, k)
    u2, du2, k2 = state_from_physical(r, vr, vt)
    # 3-6 multiplications and one sqrt each way: <= 16 ulp relative; du is relative to u
    # (du itself may be ~0).
    assert np.max(np.abs(u2 / u - 1)) < 16 * ULP
    assert np.max(np.abs(k2 / k - 1)) < 16 * ULP
    assert np.max(np.abs(du2 - du) / u) < 16 * ULP


def test_physical_matches_kepler_conic(sample):
    """r = p/(1 + e cos nu), v_r = sqrt(mu/p) e sin nu, v_t = sqrt(mu/p)(1 + e cos nu),
    H = r v_t = sqrt(mu p), energy = -mu/(2a) (vis-viva); mu = 1, p = 1/f, nu = phi - omega."""
    f, e, omega, phi = sample
    p, nu = 1.0 / f, phi - omega
    r, vr, vt = physical_from_state(*state_from_elements(f, e, omega, phi))
    vp = np.sqrt(1.0 / p)
    assert np.max(np.abs(r * (1 + e * np.cos(nu)) / p - 1)) < 64 * ULP
    assert np.max(np.abs(vr - vp * e * np.sin(nu)) / vp) < 64 * ULP
    assert np.max(np.abs(vt / (vp * (1 + e * np.cos(nu))) - 1)) < 64 * ULP
    assert np.max(np.abs(r * vt / np.sqrt(p) - 1)) < 64 * ULP
    # vis-viva: E = -1/(2a); the subtraction v^2/2 - 1/r cancels by a factor
    # (1/r)/|E| <= 2(1+e)/(1-e^2) <= 40 at e = 0.95.
    E = energy(*state_from_elements(f, e, omega, phi))
    a = semi_major_axis(f, e)
    assert np.max(np.abs(E * 2 * a + 1)) < 40 * 64 * ULP


def test_semi_major_axis_limits():
    f = np.array([1.0, 1.0, 0.5])
    a = semi_major_axis(f, np.array([0.0, 1.0, 2.0]))
    assert a[0] == 1.0 and a[1] == np.inf
    assert a[2] == pytest.approx(-2.0 / 3.0, rel=1e-15)


def test_semi_major_axis_parabola_python_float():
    assert semi_major_axis(1.0, 1.0) == np.inf


def test_direction_cosines_follow_the_contract():
    """Contract: angle_deg beta from transverse toward radial, elevation gamma out of plane:
    eta = cos b cos g, zeta = sin b cos g, xi = sin g (unit length); the thesis's '45 degree'
    case is eta = zeta = 1/sqrt 2. One formula for Direction.from_angles and the optimizer."""
    import math
    from astral.core.elements import direction_cosines
    from astral.problem import Direction
    eta, zeta, xi = direction_cosines(math.radians(45.0), 0.0)
    assert eta == pytest.approx(2 ** -0.5, rel=1e-15) and zeta == pytest.approx(2 ** -0.5, rel=1e-15) and xi == 0.0
    b, g = np.radians([-170.0, -30.0, 0.0, 60.0, 120.0]), np.radians([-80.0, -10.0, 0.0, 20.0, 85.0])
    eta, zeta, xi = direction_cosines(b, g)
    np.testing.assert_allclose(eta * eta + zeta * zeta + xi * xi, 1.0, rtol=1e-15)
    np.testing.assert_allclose(np.arctan2(zeta, eta), b, rtol=1e-14)
    np.testing.assert_allclose(np.arcsin(xi), g, rtol=1e-14)
    d = Direction.from_angles(60.0, 20.0)
    assert (d.angle_deg, d.elevation_deg) == (pytest.approx(60.0, rel=1e-14), pytest.approx(20.0, rel=1e-14))
