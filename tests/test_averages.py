"""Revolution averages and general-alpha rates (thesis section V, docs/notes/thesis-check.md §2)."""
import casadi as ca
import mpmath as mp
import numpy as np
import pytest
from scipy.special import hyp2f1

import astral  # noqa: F401  (sets casadi numpy mode)
from astral.analytic import averages as av

E = np.array([0.0, 0.01, 0.1, 0.3, 0.5, 0.7, 0.9])
NUS = [-4.4, -3.0, -2.6, -1.6, -1.5, -1.0, -0.3, 0.5, 1.0]
ALPHAS = [0.0, 0.7, 1.0, 1.4, 1.5, 2.0, 2.6, 3.0, 4.0]


@pytest.mark.parametrize("nu", NUS)
def test_M_vs_hyp2f1(nu):
    # M_nu = 2F1(-nu/2, (1-nu)/2; 1; e^2); the trapezoid rule (128 nodes) is spectrally
    # accurate, measured 1.4e-15 relative for e <= 0.9: tolerance 1e-13 (rounding of ~100 terms).
    ref = hyp2f1(-nu / 2, (1 - nu) / 2, 1.0, E * E)
    np.testing.assert_allclose(av.M(nu, E), ref, rtol=1e-13)


@pytest.mark.parametrize("nu", [-4.4, -1.6, 0.5])
def test_M_vs_mpmath_quadrature_and_legendre(nu):
    # Independent truths: mpmath quadrature of the mean and Laplace's integral
    # M_nu = (1-e^2)^(nu/2) P_nu(1/sqrt(1-e^2)) for non-integer nu (thesis eq. 25 "only
    # integer alpha" is false). 30-digit references; same 1e-13 tolerance as above.
    mp.mp.dps = 30
    for e in (0.2, 0.6, 0.9):
        q = mp.quad(lambda t: (1 + e * mp.cos(t)) ** nu, [0, mp.pi]) / mp.pi
        x = 1 / mp.sqrt(1 - e * e)
        leg = (1 - e * e) ** (nu / 2) * mp.legenp(nu, 0, x, type=3)
        assert abs(float(av.M(nu, e)) / float(q) - 1) < 1e-13
        assert abs(float(leg) / float(q) - 1) < 1e-13


@pytest.mark.parametrize("alpha", ALPHAS)
def test_Ge_Gw_closed_forms(alpha):
    # Ge e^2 = M_(alpha-1) - (1-e^2) M_(alpha-3); Gw = ((alpha-2)/2) 2F1((3-alpha)/2, (4-alpha)/2; 2; e^2)
    # (docs/notes/thesis-check.md §2.2). Ge is tested where e^2 cancellation is mild (e >= 0.1): 1e-12.
    e = E[2:]
    ge_ref = (hyp2f1(-(alpha - 1) / 2, (2 - alpha) / 2, 1, e * e)
              - (1 - e * e) * hyp2f1(-(alpha - 3) / 2, (4 - alpha) / 2, 1, e * e)) / (e * e)
    np.testing.assert_allclose(av.Ge(alpha, e), ge_ref, rtol=1e-11, atol=1e-12)
    gw_ref = (alpha - 2) / 2 * hyp2f1((3 - alpha) / 2, (4 - alpha) / 2, 2, E * E)
    np.testing.assert_allclose(av.Gw(alpha, E), gw_ref, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("alpha", ALPHAS)
def test_direct_mean_of_gauss_integrand(alpha):
    # de/dphit = eta f^(alpha-2) <(1+ec)^(alpha-3)(e + 2c + e c^2)> (Gauss equations averaged),
    # domega/dphit = -(zeta/e) f^(alpha-2) <(1+ec)^(alpha-2) c>, by mpmath quadrature.
    mp.mp.dps = 25
    f, eta, zeta = 0.8, 0.6, 0.8
    for e in (0.05, 0.4, 0.85):
        de_ref = eta * f ** (alpha - 2) * float(mp.quad(
            lambda t: (1 + e * mp.cos(t)) ** (alpha - 3) * (e + 2 * mp.cos(t) + e * mp.cos(t) ** 2),
            [0, mp.pi]) / mp.pi)
        dw_ref = -zeta / e * f ** (alpha - 2) * float(mp.quad(
            lambda t: (1 + e * mp.cos(t)) ** (alpha - 2) * mp.cos(t), [0, mp.pi]) / mp.pi)
        df, de, dw = av.rates(alpha, eta, zeta, f, e)
        assert abs(de - de_ref) < 1e-13 * max(1, abs(de_ref))
        assert abs(dw - dw_ref) < 1e-13 * max(1, abs(dw_ref))


def test_alpha_15_de_zero_and_alpha_2_dw_zero():
    # thesis eq. (43): de = 0 for every e at alpha = 1.5 (Legendre symmetry); eq. (48): dw = 0 at 2.
    e = np.linspace(0, 0.95, 40)
    assert np.abs(av.Ge(1.5, e)).max() < 1e-13
    assert np.abs(av.Gw(2.0, e)).max() == 0.0
    # and alpha = 1.5 is special: nearby alphas have a nonzero rate
    assert np.all(np.abs(av.Ge(1.45, e)) > 0.04) and np.all(np.abs(av.Ge(1.55, e)) > 0.04)


@pytest.mark.parametrize("alpha", [0.0, 0.7, 1.0, 1.4, 1.6, 2.0, 2.6, 3.0, 4.0])
def test_signs(alpha):
    # thesis section V remarks (docs/notes/thesis-check.md §2.3): de < 0 for alpha < 1.5, > 0 above;
    # domega > 0 (zeta > 0) for alpha < 2, = 0 at 2, < 0 above.
    e = np.linspace(0.01, 0.95, 30)
    _, de, dw = av.rates(alpha, 1.0, 1.0, 0.9, e)
    assert np.all(np.sign(de) == np.sign(alpha - 1.5))
    assert np.all(np.sign(dw) == np.sign(2.0 - alpha))


def test_alpha3_equals_linearized():
    # alpha = 3: all-e rates equal the linearized ones exactly (eqs. 53-55): df = -2 eta f^2,
    # de = 3/2 eta e f, dw = -zeta f/2.
    e = np.linspace(0, 0.9, 10)
    df, de, dw = av.rates(3.0, 0.6, 0.8, 0.7, e)
    np.testing.assert_allclose(df, -2 * 0.6 * 0.49, rtol=1e-14)
    np.testing.assert_allclose(de, 1.5 * 0.6 * e * 0.7, rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(dw, -0.8 * 0.7 / 2, rtol=1e-14)


@pytest.mark.parametrize("alpha", ALPHAS)
def test_small_e_series(alpha):
    # docs/notes/thesis-check.md §2.2: M_(alpha-3) = 1 + (alpha-3)(alpha-4)e^2/4, Ge = alpha - 3/2 + O(e^2),
    # Gw = (alpha-2)/2 + O(e^2); the order-6 series truncates at O(e^14), coefficient <~ 100
    # (measured: order 4 leaves 1.6e-9 at e = 0.1 for alpha = 0), so 1e-11 at e <= 0.1.
    e = np.array([0.0, 1e-3, 0.05, 0.1])
    assert av.Ge(alpha, 0.0) == pytest.approx(alpha - 1.5, abs=1e-14)
    assert av.Gw(alpha, 0.0) == pytest.approx((alpha - 2) / 2, abs=1e-14)
    np.testing.assert_allclose(av.M_series(alpha - 3, e, 1), 1 + (alpha - 3) * (alpha - 4) * e ** 2 / 4,
                               rtol=1e-15)
    for fs, fq in ((lambda x: av.M_series(alpha - 3, x, 6), lambda x: av.M(alpha - 3, x)),
                   (lambda x: av.Ge_series(alpha, x, 6), lambda x: av.Ge(alpha, x)),
                   (lambda x: av.Gw_series(alpha, x, 6), lambda x: av.Gw(alpha, x))):
        assert np.abs(fs(e) - fq(e)).max() < 1e-11
    # de/dphit = (alpha - 3/2) eta e f^(alpha-2) [1 + (alpha-3)(alpha-4) e^2/8 + O(e^4)]
    x = 1e-2
    _, de, _ = av.rates(alpha, 1.0, 0.0, 1.0, x)
    # remainder O(e^4) relative, coefficient <~ 30 (measured 2e-8 relative at alpha = 0): 1e-6
    assert de == pytest.approx((alpha - 1.5) * x * (1 + (alpha - 3) * (alpha - 4) * x * x / 8), abs=1e-6 * x)


def test_casadi_matches_numpy_and_jacobian_vs_fd():
    # One formula, two backends: rates_fecc on SX equals numpy to 1e-12, and the CasADi
    # jacobian agrees with central differences (step 1e-6: truncation ~1e-12, rounding
    # ~1e-10 relative), tolerance 1e-7.
    f, h, k = ca.SX.sym("f"), ca.SX.sym("h"), ca.SX.sym("k")
    for alpha in (0.0, 1.4, 2.6):
        out = ca.vertcat(*av.rates_fecc(alpha, 0.6, 0.8, f, h, k))
        F = ca.Function("F", [f, h, k], [out, ca.jacobian(out, ca.vertcat(f, h, k))])
        for x in ((0.9, 0.1, -0.2), (1.2, 0.5, 0.3), (0.8, 0.0, 0.0)):
            val, jac = (np.array(v) for v in F(*x))
            ref = np.array(av.rates_fecc(alpha, 0.6, 0.8, *x))
            np.testing.assert_allclose(val.ravel(), ref, rtol=1e-12, atol=1e-14)
            fd = np.zeros((3, 3))
            for j in range(3):
                dx = np.zeros(3)
                dx[j] = 1e-6
                fd[:, j] = (np.array(av.rates_fecc(alpha, 0.6, 0.8, *(np.array(x) + dx)))
                            - np.array(av.rates_fecc(alpha, 0.6, 0.8, *(np.array(x) - dx)))) / 2e-6
            assert np.all(np.isfinite(jac))          # finite at e = 0 too (smoothed e)
            np.testing.assert_allclose(jac, fd, rtol=1e-7, atol=1e-8)


def test_broadcast_shapes():
    e = np.linspace(0, 0.5, 6).reshape(2, 3)
    assert av.M(-1.6, e).shape == (2, 3)
    df, dh, dk = av.rates_fecc(1.4, 1.0, 0.0, np.ones((2, 1)), e, 0.0)
    assert df.shape == dh.shape == (2, 3)


@pytest.mark.parametrize("alpha", ALPHAS)
def test_averages3_hot_path(alpha):
    # The one-power hot path of the slow ODE equals the separate averages (rounding, 1e-13
    # relative: terms up to (1-e)^(alpha-4) ~ 1e4 at e = 0.9 lose ~4 digits of 1e-16).
    m, g, w = av.averages3(alpha, E)
    np.testing.assert_allclose(m, av.M(alpha - 3, E), rtol=1e-13)
    np.testing.assert_allclose(g, av.Ge(alpha, E), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(w, av.Gw(alpha, E), rtol=1e-13, atol=1e-14)
    x = ca.SX.sym("x")
    F = ca.Function("F", [x], list(av.averages3(alpha, x)))
    for ev in (0.0, 0.4):
        np.testing.assert_allclose([float(v) for v in F(ev)], [float(v) for v in av.averages3(alpha, ev)],
                                   rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("alpha", ALPHAS)
def test_series_vs_hyp2f1_and_quadrature(alpha):
    # The fast path: M_(alpha-3), Ge, Gw as power series in e^2 (degree from the largest e in the
    # array, tail < SERIES_TOL = 1e-16 of the sum of |terms|). References: scipy hyp2f1 for M and
    # Gw, and the 128-node quadrature (n_half given: forced quadrature, 3e-15 accurate) for Ge.
    # Measured agreement: 6e-16 (M), 4e-16 (Gw) relative, 1.3e-15 (Ge, relative to max(1, |Ge|));
    # tolerance 1e-13 (the quadrature's own rounding at e = 0.8 is ~1e-14).
    e = np.array([0.0, 1e-3, 0.05, 0.1, 0.3, 0.5, 0.7, 0.8])
    m, g, w = av.averages3(alpha, e)
    np.testing.assert_allclose(m, hyp2f1(-(alpha - 3) / 2, (4 - alpha) / 2, 1.0, e * e), rtol=1e-13)
    np.testing.assert_allclose(w, (alpha - 2) / 2 * hyp2f1((3 - alpha) / 2, (4 - alpha) / 2, 2, e * e),
                               rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(g, av.Ge(alpha, e, n_half=av.N_HALF), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(av.M(alpha - 1.0, e), av.M(alpha - 1.0, e, n_half=av.N_HALF), rtol=1e-13)
    # the series are really used below E_SERIES_MAX, quadrature above (element by element)
    assert av.series_degree(alpha, 0.8 ** 2) is not None and av.series_degree(alpha, 0.81 ** 2) is None
    mixed = np.array([0.1, 0.95, 0.5])
    for a, b in zip(av.averages3(alpha, mixed), av.averages3(alpha, mixed, series=False)):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13)


def test_series_degree_grows_with_e_and_tail_is_small():
    # degree chosen from the bound on e: monotone in e; the first neglected term is below the
    # tolerance (checked directly on the coefficients for alpha = 0, the slowest series).
    C = av.series3(0.0)
    ks = [av.series_degree(0.0, e * e) for e in (0.0, 0.05, 0.1, 0.3, 0.5, 0.8)]
    assert ks[0] == 0 and ks == sorted(ks) and ks[-1] < 150      # measured 8, 29, 94 at e = 0.1, 0.5, 0.8
    for e, K in zip((0.1, 0.5, 0.8), ks[2::2]):
        z = e * e
        total = np.abs(C[:, :K + 1] * z ** np.arange(K + 1)).sum(axis=1)
        assert np.all(np.abs(C[:, K + 1]) * z ** (K + 1) < 2 * av.SERIES_TOL * total)


def test_series_on_casadi_with_bound():
    # CasADi: the series (a polynomial in h^2 + k^2) when a Python bound e_max is given, else the
    # quadrature; both equal numpy to 1e-12 and the jacobian matches central differences (1e-7).
    f, h, k = ca.SX.sym("f"), ca.SX.sym("h"), ca.SX.sym("k")
    for alpha in (0.7, 2.6):
        for e_max in (None, 0.6):
            out = ca.vertcat(*av.rates_fecc(alpha, 0.6, 0.8, f, h, k, e_max=e_max))
            F = ca.Function("F", [f, h, k], [out, ca.jacobian(out, ca.vertcat(f, h, k))])
            for x in ((0.9, 0.1, -0.2), (0.8, 0.0, 0.0), (1.1, 0.4, 0.3)):
                val, jac = (np.array(v) for v in F(*x))
                np.testing.assert_allclose(val.ravel(), np.array(av.rates_fecc(alpha, 0.6, 0.8, *x)),
                                           rtol=1e-12, atol=1e-14)
                fd = np.column_stack([(np.array(av.rates_fecc(alpha, 0.6, 0.8, *(np.array(x) + d)))
                                       - np.array(av.rates_fecc(alpha, 0.6, 0.8, *(np.array(x) - d)))) / 2e-6
                                      for d in np.eye(3) * 1e-6])
                np.testing.assert_allclose(jac, fd, rtol=1e-7, atol=1e-8)
