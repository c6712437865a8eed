"""astral.ephemeris: pyerfa states vs the JPL mean-element table, known dates, the
planar departure / target geometry, Kepler's equation, input handling.

Measured (this file computes them; the tolerances are the sources' stated accuracy):
max |plan94/epv00 - Standish| over 1900-2050 (Table 1) / 1900-2100 (Table 2a+2b):
Mercury 6.8e3/5.7e3 km, Venus 1.4e4/1.9e4, EMB 1.6e4/3.0e4, Mars 1.0e5/1.8e5,
Jupiter 1.9e6/2.4e6, Saturn 4.9e6/8.9e6, Uranus 1.6e6/9.3e6, Neptune 1.7e6/7.7e6.
"""
import datetime as dt

import erfa
import numpy as np

from astral.core.kepler import coast_angle, kepler_coast, solve_kepler
import pytest

from astral import ephemeris as E
from astral.core.elements import elements_from_state, physical_from_state

ARCSEC = np.pi / 648000.0
PLANETS_EMB = ("mercury", "venus", "emb", "mars", "jupiter", "saturn", "uranus", "neptune")
GIANTS = ("jupiter", "saturn", "uranus", "neptune")
JD_1900 = 2415021.0                      # 1900-01-01.5, inside J2000 - 100 yr
JD_2050 = float(sum(erfa.cal2jd(2051, 1, 1))) - 1.0
JD_2100 = 2488069.0                      # 2099-12-31.5, inside J2000 + 100 yr


def _lon_deg(r):
    return np.degrees(np.arctan2(r[..., 1], r[..., 0])) % 360.0


@pytest.fixture(scope="module")
def sun_offset_km():
    """max |Sun - solar-system barycentre| over 1900-2100 from epv00 (pvb - pvh), km."""
    jd = np.arange(JD_1900, JD_2100, 10.0)
    pvh, pvb = erfa.epv00(E.J2000_JD, jd - E.J2000_JD)
    return np.linalg.norm(pvb["p"] - pvh["p"], axis=-1).max() * E.AU_KM


@pytest.mark.parametrize("table, jd_end", [("1", JD_2050), ("2", JD_2100)])
def test_plan94_vs_mean_elements(table, jd_end, sun_offset_km):
    # Two independent sources; the bound is the sum of their stated maximum errors,
    # turned into km at the planet's largest distance: Standish's (RA + Dec) arcsec
    # and r error, plan94's (L + B) arcsec and R error (1800-2100 vs DE200). For the
    # giants add the Sun's offset from the barycentre (<= 1.5e6 km): Table 1's Neptune
    # agrees with plan94 to 3.6e5 km once the offset is added and 1.7e6 km without, so
    # the mean-element fits absorb (part of) the Sun's reflex motion. Every 5 days.
    jd = np.arange(JD_1900, jd_end, 5.0)
    for body in PLANETS_EMB:
        r_erfa, _ = E.state(body, jd)
        r_mean, _ = E.mean_state(body, jd, table)
        diff_km = np.linalg.norm(r_erfa - r_mean, axis=-1).max() * E.AU_KM
        row = E.mean_table_row(body, table)
        rmax_km = np.linalg.norm(r_erfa, axis=-1).max() * E.AU_KM
        L94, B94, R94 = E.PLAN94_MAX_ERR[body]
        tol = (rmax_km * (row["err_ra_arcsec"] + row["err_dec_arcsec"] + L94 + B94) * ARCSEC
               + row["err_r_1000km"] * 1e3 + R94 + (sun_offset_km if body in GIANTS else 0.0))
        assert diff_km < tol, (body, table, diff_km, tol)
        # and the comparison is not vacuous: the sources differ by more than rounding
        assert diff_km > 1e-3 * tol, (body, diff_km)


def test_earth_is_not_emb():
    # Earth (epv00) - EMB (plan94) is the Moon's pull: <= 406700 km (lunar apogee
    # extreme) / (1 + 81.30057, Earth/Moon mass ratio) = 4.94e3 km, plus plan94's EMB
    # error ((9 + 1) arcsec at 1.017 au + 1300 km) and epv00's (11.2 km); measured 7.4e3 km.
    # It must also be clearly nonzero.
    jd = np.arange(2451545.0, 2451545.0 + 60.0, 0.25)
    d_km = np.linalg.norm(E.state("earth", jd)[0] - E.state("emb", jd)[0], axis=-1) * E.AU_KM
    L94, B94, R94 = E.PLAN94_MAX_ERR["emb"]
    plan94_km = 1.017 * E.AU_KM * (L94 + B94) * ARCSEC + R94
    assert d_km.max() < 406700.0 / 82.30057 + plan94_km + E.EPV00_MAX_ERR_KM
    assert d_km.max() > 4000.0  # the lunar offset is >= 356400/82.3 = 4.33e3 km


def test_velocity_vs_finite_difference():
    # epv00: its velocity is the derivative of its position; central difference with
    # h = 0.05 d has truncation v (n h)^2 / 6 = 3.7 mm/s (orbit) + 0.3 mm/s (Moon).
    # plan94 ignores the element rates in its velocity; the gap must stay below
    # 3x its stated RMS velocity error (a max of a few sinusoids is < 3 RMS); measured 1.5-2.1x.
    jd = np.linspace(JD_1900 + 1.0, JD_2100 - 1.0, 1501)
    h = 0.05
    for body in E.body_names():
        r, v = E.state(body, jd)
        fd = (E.state(body, jd + h)[0] - E.state(body, jd - h)[0]) / (2.0 * h)
        gap_ms = np.linalg.norm(fd - v, axis=-1).max() * E.AU_PER_DAY_KMS * 1e3
        tol = 5e-3 if body == "earth" else 3.0 * E.PLAN94_RMS_VEL_M_S[body]
        assert gap_ms < tol, (body, gap_ms)


def test_earth_distance_and_perihelion():
    # Perihelion falls on January 2-5 in 1990-2030 (USNO "Earth's seasons and apsides");
    # allow Jan 1-6. Perihelion/aphelion distances: Table 1's a(1 -+ e) = 0.98329 /
    # 1.01671 au, within 2e-4 au (Moon offset 3.3e-5 au + planetary perturbations, measured 5e-5).
    row = E.mean_table_row("emb", "1")
    q, Q = row["a_au"] * (1 - row["e"]), row["a_au"] * (1 + row["e"])
    jan1 = E.julian_date([f"{year}-01-01" for year in range(1990, 2031, 4)])[:, None]
    near_q = jan1 + np.arange(-10.0, 20.0, 0.02)          # one call for all years
    near_Q = jan1 + np.arange(170.0, 200.0, 0.02)         # aphelion: early July
    dq = np.linalg.norm(E.state("earth", near_q)[0], axis=-1)
    dQ = np.linalg.norm(E.state("earth", near_Q)[0], axis=-1)
    day = near_q[np.arange(len(jan1)), np.argmin(dq, axis=1)] - jan1[:, 0] + 1.0
    assert np.all((day >= 1.0) & (day < 7.0)), day
    assert np.all(np.abs(dq.min(axis=1) - q) < 2e-4) and np.all(np.abs(dQ.max(axis=1) - Q) < 2e-4)


def test_earth_longitude_vs_meeus():
    # Meeus, Astronomical Algorithms (2nd ed.), ch. 25 low-accuracy Sun (eqs. 25.2-25.4,
    # stated accuracy 0.01 deg), referred to J2000 by -0.01397 deg/yr (ch. 25); Earth's
    # heliocentric longitude = Sun's geocentric + 180. At 2000-01-01.5: 100.38 deg.
    # Tolerance 0.01 deg + 0.002 deg (Earth-EMB offset seen from the Sun).
    for year in (1950.0, 1975.0, 2000.0, 2025.0, 2050.0):
        jd = E.J2000_JD + (year - 2000.0) * 365.25
        T = (jd - E.J2000_JD) / 36525.0
        L0 = 280.46646 + 36000.76983 * T + 0.0003032 * T * T
        M = np.radians(357.52911 + 35999.05029 * T - 0.0001537 * T * T)
        C = ((1.914602 - 0.004817 * T - 0.000014 * T * T) * np.sin(M)
             + (0.019993 - 0.000101 * T) * np.sin(2 * M) + 0.000289 * np.sin(3 * M))
        lon_meeus = (L0 + C + 180.0 - 0.01397 * (year - 2000.0)) % 360.0
        lon = _lon_deg(E.state("earth", jd)[0])
        assert abs((lon - lon_meeus + 180.0) % 360.0 - 180.0) < 0.012, (year, lon, lon_meeus)
    assert abs(_lon_deg(E.state("earth", "2000-01-01T12:00")[0]) - 100.38) < 0.012


def test_mars_2003():
    # Opposition 2003-08-28 17:56 UT and closest approach 2003-08-27 09:51 UT at
    # 55,758,006 km (NASA/JPL, 2003). At opposition the heliocentric ecliptic longitudes
    # coincide; tolerance 0.02 deg = aberration + light time (< 0.01 deg) + ephemeris
    # error (plan94 26", epv00) + UT-TT (1 min x 0.44 deg/day relative rate).
    # Closest distance: within plan94's Mars error (9000 km) + Earth's (11 km); its time
    # within (9000 + 11) km / v_rel (an along-track error shifts the minimum by that
    # much; v_rel ~ 5.6 km/s -> 0.45 h) + 1 min of grid and UT-TT. Measured: 830 km, 9 min.
    t = "2003-08-28T17:56"
    dlon = _lon_deg(E.state("earth", t)[0]) - _lon_deg(E.state("mars", t)[0])
    assert abs(dlon) < 0.02
    jd0 = E.julian_date("2003-08-27T09:51")
    jd = jd0 + np.linspace(-2.0, 2.0, 5761)            # every minute
    d_km = np.linalg.norm(E.state("mars", jd)[0] - E.state("earth", jd)[0], axis=-1) * E.AU_KM
    assert abs(d_km.min() - 55758006.0) < 9000.0 + E.EPV00_MAX_ERR_KM
    v_rel_kms = np.linalg.norm(E.state_kms("mars", jd0)[1] - E.state_kms("earth", jd0)[1])
    assert abs(jd[np.argmin(d_km)] - jd0) * 86400.0 < (9000.0 + E.EPV00_MAX_ERR_KM) / v_rel_kms + 120.0


def test_dates_and_vectorization():
    # 2003-08-28T18:00 is JD 2452880.25 (erfa.dtf2d, an independent calendar routine)
    jd_ref = float(sum(erfa.dtf2d("TT", 2003, 8, 28, 18, 0, 0.0)))
    forms = ["2003-08-28T18:00", dt.datetime(2003, 8, 28, 18), np.datetime64("2003-08-28T18:00"),
             dt.datetime(2003, 8, 28, 20, tzinfo=dt.timezone(dt.timedelta(hours=2))),
             "2003-08-28T18:00:00Z", jd_ref]
    for w in forms:
        assert E.julian_date(w) == jd_ref, w
    assert E.julian_date(dt.date(2003, 8, 28)) == E.julian_date("2003-08-28") == jd_ref - 0.75
    assert np.array_equal(E.julian_date(["2003-08-28T18:00", "2003-08-28"]), [jd_ref, jd_ref - 0.75])
    assert np.array_equal(E.julian_date(np.array(["2003-08-28T18:00"], dtype="datetime64[m]")), [jd_ref])
    jd = jd_ref + np.arange(12.0).reshape(3, 4) * 37.0
    for body in E.body_names():
        r, v = E.state(body, jd)
        assert r.shape == v.shape == (3, 4, 3)
        r1, v1 = E.state(body, float(jd[2, 1]))
        assert r1.shape == (3,)
        # same numbers up to the last bits of the 3x3 rotation (matmul paths differ)
        assert np.allclose(r[2, 1], r1, rtol=1e-15, atol=1e-15)
        assert np.allclose(v[2, 1], v1, rtol=1e-15, atol=1e-17)
    rk, vk = E.state_kms("mars", jd)
    assert np.allclose(rk, E.state("mars", jd)[0] * E.AU_KM, rtol=1e-15)


def test_errors():
    with pytest.raises(ValueError, match="mercury, venus, earth, mars, jupiter, saturn, uranus, neptune"):
        E.state("pluto", "2000-01-01")
    for bad in ("1850-01-01", "2100-06-01", E.J2000_JD - 36526.0, np.nan):
        with pytest.raises(ValueError, match="outside"):
            E.state("earth", bad)
    with pytest.raises(ValueError, match="outside"):
        E.state("mars", [E.J2000_JD, E.J2000_JD + 40000.0])
    with pytest.raises(ValueError, match="ISO"):
        E.julian_date("28/08/2003")
    with pytest.raises(ValueError, match="emb"):
        E.mean_state("earth", E.J2000_JD)
    with pytest.raises(ValueError, match="validity"):
        E.mean_state("mars", "2075-01-01", "1")
    with pytest.raises(ValueError, match="prograde"):
        E.departure_state("earth", "2020-01-01", vinf_kms=40.0, vinf_angle_deg=180.0)


def test_solve_kepler():
    # exact residual of E - e sin E = M, every e in [0, 0.999], M over several turns;
    # rounding bound: a few ulp of |M| <= 20 -> 1e-13
    M = np.linspace(-20.0, 20.0, 2001)[:, None]
    e = np.array([0.0, 1e-3, 0.1, 0.5, 0.9, 0.99, 0.999])[None, :]
    Ek = solve_kepler(M, e)
    assert Ek.shape == (2001, 7)
    assert np.abs(Ek - e * np.sin(Ek) - M).max() < 1e-13
    with pytest.raises(ValueError):
        solve_kepler(1.0, 1.0)


def test_coast_angle_inverts_the_coast_time():
    """coast_angle is kepler_coast's time law inverted: random ellipses (e up to 0.9, any
    anomaly), coasts of 0-30 rad (several revolutions) -> the angle back from the time to
    3e-13 (measured; bound 1e-10); a circle: dphi = k^(3/2) dt exactly; an open orbit or a
    negative time: NaN."""
    rng = np.random.default_rng(1)
    k, e, th = rng.uniform(0.3, 2.0, 2000), rng.uniform(0.0, 0.9, 2000), rng.uniform(-np.pi, np.pi, 2000)
    u, du = k * (1.0 + e * np.cos(th)), -k * e * np.sin(th)
    dphi = rng.uniform(0.0, 30.0, 2000)
    dt = kepler_coast(u, du, k, dphi)[3]
    assert np.abs(coast_angle(u, du, k, dt) - dphi).max() < 1e-10
    assert coast_angle(1.2, 0.0, 1.2, 2.0) == pytest.approx(1.2 ** 1.5 * 2.0, rel=1e-14)
    assert np.isnan(coast_angle(1.0, 0.0, 1.0, -1.0)) and np.isnan(coast_angle(1.0, 2.0, 0.5, 1.0))


def test_mean_elements_round_trip():
    # state_from_elements3d and elements_from_vectors are inverses: elements -> (r, v)
    # -> elements -> (r, v) reproduces the state to rounding (1e-12 au, au/day); compared
    # as vectors because Table 1's EMB has i < 0 with node 0 (== i > 0, node 180 deg).
    jd = np.linspace(JD_1900, JD_2050, 97)
    for body in PLANETS_EMB:
        el, n = E.mean_elements(body, jd, "1")
        mu = n * n * el.a_au ** 3                  # the mu that makes n the Kepler mean motion
        r, v = E.state_from_elements3d(el, n)
        back = E.elements_from_vectors(r, v, mu)
        assert np.all(back.i_rad >= 0.0) and np.allclose(back.a_au, el.a_au, rtol=1e-11)
        assert np.allclose(back.e, el.e, rtol=0, atol=1e-11)
        r2, v2 = E.state_from_elements3d(back, n)
        assert np.allclose(r2, r, rtol=0, atol=1e-12 * el.a_au.max())
        assert np.allclose(v2, v, rtol=0, atol=1e-12 * np.abs(v).max())


def test_orbit_elements_and_period():
    # Osculating elements near Table 1's mean ones: a within 3e-3 relative (Jupiter and
    # Saturn's mutual short-period terms ~1e-3, Earth's lunar wobble 4e-4), e within 0.01.
    # The period (Table 1's fitted mean motion) matches Kepler III with Table 1's a to
    # 1e-3: a 250-year fit absorbs long-period perturbations of n, e.g. the great
    # inequality in Saturn, 0.8 deg x 2 pi / 900 yr against n = 12.2 deg/yr -> 5e-4;
    # measured max 4.9e-4 (Uranus).
    for body in E.BODIES:
        el = E.orbit_elements(body, np.linspace(2451545.0, 2451545.0 + 3650.0, 11))
        row = E.mean_table_row("emb" if body == "earth" else body, "1")
        assert np.all(np.abs(el.a_au / row["a_au"] - 1.0) < 3e-3), body
        assert np.all(np.abs(el.e - row["e"]) < 0.01), body
        mu = E.MU_SUN_AU3_D2 * (1.0 + 1.0 / E.SUN_MASS_RATIO[body])
        P_kepler = 2.0 * np.pi * np.sqrt(row["a_au"] ** 3 / mu)
        assert abs(E.period_days(body) / P_kepler - 1.0) < 1e-3, body
    assert abs(E.period_days("earth") - 365.256363) < 1e-4   # sidereal year (IERS)


def _planar_closed_form(body, jd):
    """p [au], eccentricity vector (complex), projected distance, from the 2-D state."""
    r, v = E.state(body, jd)
    x, y, vx, vy = r[..., 0], r[..., 1], v[..., 0], v[..., 1]
    mu = E.MU_SUN_AU3_D2
    h = x * vy - y * vx
    rho = np.hypot(x, y)
    v2, rv = vx * vx + vy * vy, x * vx + y * vy
    ex = ((v2 - mu / rho) * x - rv * vx) / mu
    ey = ((v2 - mu / rho) * y - rv * vy) / mu
    return h * h / mu, ex + 1j * ey, rho


def test_departure_state_round_trip():
    # vinf = 0: the thesis elements (f, e, omega) of the departure state are the body's
    # planar Kepler orbit (Sun's mu) -- exact closed form, rounding only.
    jd = np.linspace(2451545.0, 2451545.0 + 5000.0, 41)
    for body in E.BODIES:
        d = E.departure_state(body, jd)
        p, evec, rho = _planar_closed_form(body, jd)
        assert np.allclose(d.u, 1.0, rtol=0, atol=1e-14) and np.allclose(d.r0_au, rho, rtol=1e-15)
        f, e, omega = elements_from_state(d.u, d.du, d.k)
        assert np.allclose(d.r0_au / f, p, rtol=1e-12)
        assert np.allclose(e * np.exp(1j * (omega + d.lon0_rad)), evec, rtol=0, atol=1e-12)
        # with a fixed r0 = 1 au the same orbit in other units
        d1 = E.departure_state(body, jd, r0_au=1.0)
        assert np.allclose(1.0 / d1.u, rho, rtol=1e-14) and np.allclose(1.0 / d1.k, p, rtol=1e-12)
        # versus the 3-D osculating orbit: the projection keeps h_z = h cos i, so
        # p_planar / p_3d = cos^2 i (1 + m/M) exactly (mu_sun vs mu_sun (1 + m/M));
        # the eccentricity vector moves by O(sin^2 i) and O(m/M) (mu_sun vs mu_sun (1+m/M)):
        # bound 2 (sin^2 i + m/M) (1+e)/(1-e) (each term of e_vec changes by <= 2 (sin^2 i
        # + m/M) relative, and v^2 r/mu <= (1+e)/(1-e)); measured 1.2 sin^2 i (Mercury).
        el = E.orbit_elements(body, jd)
        ratio = (d.r0_au / f) / (el.a_au * (1.0 - el.e ** 2))
        assert np.allclose(ratio, np.cos(el.i_rad) ** 2 * (1.0 + 1.0 / E.SUN_MASS_RATIO[body]), rtol=1e-11)
        e3 = el.e * np.exp(1j * (el.node_rad + el.peri_rad))
        s2 = np.sin(el.i_rad) ** 2 + 1.0 / E.SUN_MASS_RATIO[body]
        assert np.all(np.abs(e * np.exp(1j * (omega + d.lon0_rad)) - e3)
                      <= 2.0 * s2 * (1 + el.e) / (1 - el.e) + 1e-12), body


def test_departure_vinf_and_target():
    jd = E.julian_date("2026-11-01") + np.arange(5.0) * 30.0
    base = E.departure_state("earth", jd)
    V = E.speed_unit_kms(base.r0_au)
    _, vr0, vt0 = physical_from_state(base.u, base.du, base.k)
    # the excess velocity lands in (v_r, v_t) as vinf (sin beta, cos beta): exact
    for vinf, beta in ((3.0, 0.0), (2.5, 30.0), (4.0, -90.0)):
        d = E.departure_state("earth", jd, vinf_kms=vinf, vinf_angle_deg=beta)
        _, vr, vt = physical_from_state(d.u, d.du, d.k)
        assert np.allclose((vr - vr0) * V, vinf * np.sin(np.radians(beta)), rtol=0, atol=1e-12)
        assert np.allclose((vt - vt0) * V, vinf * np.cos(np.radians(beta)), rtol=0, atol=1e-12)
        assert np.array_equal(d.lon0_rad, base.lon0_rad) and np.allclose(d.u, 1.0, atol=1e-14)
    # broadcasting: dates x vinf grid
    g = E.departure_state("earth", jd[:, None], vinf_kms=np.array([0.0, 1.0, 2.0])[None, :])
    assert g.u.shape == g.lon0_rad.shape == g.r0_au.shape == (5, 3)
    # the target at the departure date is the departure point itself (exact)
    tp = E.target_polar("earth", jd, base.lon0_rad)
    assert np.all(tp.phi == 0.0) and np.allclose(tp.r_au, base.r0_au, rtol=1e-15)
    u, du, k = E.thesis_state(tp.r_au, tp.vr_kms, tp.vt_kms, base.r0_au)
    assert np.allclose([u, du, k], [base.u, base.du, base.k], rtol=1e-13, atol=1e-15)
    # a quarter sidereal period later the Earth has moved 90 deg +- 4e rad
    # (the equation of centre 2e sin M changes by at most 4e), and phi is in [0, 2pi)
    P = E.period_days("earth")
    q = E.target_polar("earth", jd + P / 4.0, base.lon0_rad)
    assert np.all(np.abs(q.phi - np.pi / 2.0) < 4.0 * 0.0168)
    year = E.target_polar("mars", jd[0] + np.arange(0.0, 700.0, 7.0), base.lon0_rad[0])
    assert np.all((year.phi >= 0.0) & (year.phi < 2.0 * np.pi))
    assert np.ptp(year.phi) > 6.0              # Mars laps the full circle in 700 days
