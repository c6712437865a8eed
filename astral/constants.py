"""Physical constants and the conversion between the thesis's nondimensional units
and physical units (AU, days, km/s, mm/s^2).

Nondimensional units: length r0, time T1 = sqrt(r0^3/mu_sun), speed sqrt(mu_sun/r0),
acceleration mu_sun/r0^2. Everything inside astral is nondimensional; this module is
the only place that knows metres and seconds.
"""
import math

import numpy as np

MU_SUN_M3_S2 = 1.32712440018e20
AU_M = 149597870700.0
DAY_S = 86400.0
G0_M_S2 = 9.80665  # standard gravity, for specific impulse


def length_unit_m(r0_au=1.0):
    """r0 in metres."""
    return r0_au * AU_M


def time_unit_s(r0_au=1.0):
    """T1 = sqrt(r0^3/mu_sun) in seconds (thesis section III.d)."""
    return math.sqrt(length_unit_m(r0_au) ** 3 / MU_SUN_M3_S2)


def time_unit_days(r0_au=1.0):
    return time_unit_s(r0_au) / DAY_S


def speed_unit_m_s(r0_au=1.0):
    """sqrt(mu_sun/r0) in m/s (r0_au may be an array)."""
    return np.sqrt(MU_SUN_M3_S2 / length_unit_m(np.asarray(r0_au, float)))


def accel_unit_m_s2(r0_au=1.0):
    """Solar gravity at r0, mu_sun/r0^2, in m/s^2."""
    return MU_SUN_M3_S2 / length_unit_m(r0_au) ** 2


def epsilon_from_accel_mm_s2(accel_mm_s2, r0_au=1.0):
    """Thesis eq. (15): epsilon = thrust acceleration at r0 / solar gravity at r0."""
    return accel_mm_s2 * 1e-3 / accel_unit_m_s2(r0_au)


def epsilon_from_thrust(thrust_n, mass_kg, r0_au=1.0):
    """epsilon of an engine of thrust_n on mass_kg: (thrust/mass) / solar gravity at r0."""
    return thrust_n / mass_kg / accel_unit_m_s2(r0_au)


def accel_mm_s2_from_epsilon(eps, r0_au=1.0):
    return eps * accel_unit_m_s2(r0_au) * 1e3


def days_from_t(t, r0_au=1.0):
    return t * time_unit_days(r0_au)


def t_from_days(t_days, r0_au=1.0):
    return t_days / time_unit_days(r0_au)


def kms_from_v(v, r0_au=1.0):
    return v * speed_unit_m_s(r0_au) * 1e-3


def v_from_kms(v_kms, r0_au=1.0):
    return v_kms * 1e3 / speed_unit_m_s(r0_au)


def propellant_kg(dv, mass_kg, isp_s, r0_au=1.0):
    """Propellant [kg] of a delta-v dv (speed units) from an initial mass by the rocket equation,
    m0 (1 - exp(-dv / (g0 Isp)))."""
    return mass_kg * -math.expm1(-dv * speed_unit_m_s(r0_au) / (G0_M_S2 * isp_s))
