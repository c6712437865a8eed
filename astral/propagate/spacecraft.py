"""The model with fewer assumptions: variable mass, thrust direction fixed in the local
frame, and a thrust-vs-radius law that need not be a power law.

    thrust(r) = thrust_n * P(r) / P(r0),   mdot = thrust(r) / (g0 isp),   a = thrust/m

with P the solar-power factor: a table (piecewise linear in log r - log P, so a table
sampled from a power law reproduces it exactly; end segments extrapolate), a polynomial
in r_au (clipped at 0), or a power law (r0/r)^power_alpha (default: problem.alpha).

Choice: integrated in TIME (the Cartesian engine of astral.propagate.cartesian, mass as the 8th
state; its segments on heyoka by astral.propagate.taylor_time, the default, or DOP853) and mapped to the phi grid by Newton on the dense output, rather than in phi
with mass as an extra state of eq. (15). Reasons: the mass flow is a rate per unit time;
the time-domain equations are exact in 3-D (eq. (15) sets sin psi = psi, cos psi = 1 and
assumes constant mass in eq. (9)), so this model is an independent check of numeric.py
rather than a copy of it; and it stays regular where phi stops being a good
independent variable (escape, H -> 0). Cost: ~2x the function evaluations per
revolution of the phi-domain propagator (tests/test_cartesian.py measures it).
The thesis's eq. (8) writes d/dt(m v) = F; for a rocket, F (the exhaust reaction)
acts on the current mass, m dv/dt = F, which is what is integrated here.
"""
import math

import numpy as np

from .cartesian import propagate_time_domain
from ..constants import G0_M_S2, epsilon_from_thrust, time_unit_s
from ..settings import DEFAULT


def power_law(spacecraft, problem_alpha):
    """The spacecraft's normalized power factor P(r_au)/P(r0_au) as a scalar function of r_au,
    plus a description; raises ValueError on an ill-posed law."""
    sc = spacecraft
    given = [bool(len(sc.power_r_au) or len(sc.power_factor)), bool(len(sc.power_poly)),
             sc.power_alpha is not None]
    if sum(given) > 1:
        raise ValueError("spacecraft: give only one of power table, power_poly, power_alpha")
    if given[0]:
        r = np.asarray(sc.power_r_au, float)
        p = np.asarray(sc.power_factor, float)
        if r.shape != p.shape or r.ndim != 1 or len(r) < 2:
            raise ValueError("spacecraft: power_r_au and power_factor need equal length >= 2")
        if np.any(np.diff(r) <= 0) or np.any(r <= 0) or np.any(p <= 0):
            raise ValueError("spacecraft: power table needs increasing r_au > 0 and factors > 0")
        lr, lp = np.log(r), np.log(p)
        slope0 = (lp[1] - lp[0]) / (lr[1] - lr[0])
        slope1 = (lp[-1] - lp[-2]) / (lr[-1] - lr[-2])

        def logp(r_au):
            x = math.log(r_au)
            if x < lr[0]:
                return lp[0] + slope0 * (x - lr[0])
            if x > lr[-1]:
                return lp[-1] + slope1 * (x - lr[-1])
            return float(np.interp(x, lr, lp))
        return (lambda r_au, r0_au: math.exp(logp(r_au) - logp(r0_au))), \
            ("table", float(r[0]), float(r[-1]))
    if given[1]:
        c = [float(v) for v in sc.power_poly]

        def poly(r_au, r0_au):
            p0 = np.polyval(c, r0_au)
            if p0 <= 0:
                raise ValueError("spacecraft: power_poly must be > 0 at r0")
            return max(float(np.polyval(c, r_au)) / p0, 0.0)
        return poly, ("poly",)
    alpha = float(problem_alpha if sc.power_alpha is None else sc.power_alpha)
    return (lambda r_au, r0_au: (r0_au / r_au) ** alpha), ("alpha", alpha)


def scales(problem):
    """(a0 [mu/r0^2], mdot0 [m0/T1]): thrust/(m0 g_sun(r0)) and the mass flow at r0."""
    sc = problem.spacecraft
    if not (sc.mass_kg > 0 and sc.thrust_n >= 0 and sc.isp_s > 0):
        raise ValueError("spacecraft: need mass_kg > 0, thrust_n >= 0, isp_s > 0")
    r0_au = problem.r0_au
    return (epsilon_from_thrust(sc.thrust_n, sc.mass_kg, r0_au),
            sc.thrust_n / (G0_M_S2 * sc.isp_s) * time_unit_s(r0_au) / sc.mass_kg)


def model(problem):
    """Nondimensional accel(r, m) [mu/r0^2], mdot(r) [m0/T1] and the law description for
    problem.spacecraft; r in r0, m = mass/mass_kg."""
    a0, mdot0 = scales(problem)
    r0_au = problem.r0_au
    factor, law = power_law(problem.spacecraft, problem.alpha)

    def accel(r, m):
        return a0 * factor(r * r0_au, r0_au) / m

    def mdot(r):
        return mdot0 * factor(r * r0_au, r0_au)
    return accel, mdot, law


def propagate_spacecraft(problem, phi=None, points=400, settings=DEFAULT, integrator="scipy",
                         cache=None):
    """Variable-mass time-domain propagation of problem (problem.eps is not used: the thrust
    comes from problem.spacecraft); same contract as numeric.propagate, plus
    extra['mass_kg'] (n,) and extra['eps_equivalent'] = thrust_n/(mass_kg g_sun(r0)).
    integrator: 'scipy' (DOP853) or 'heyoka' (astral.propagate.taylor_time, same engine)."""
    sc = problem.spacecraft
    accel, mdot, law = model(problem)
    m_dry = None if sc.dry_mass_kg is None else sc.dry_mass_kg / sc.mass_kg
    segment = None
    if integrator == "heyoka":
        from .taylor_time import heyoka_segment
        segment = heyoka_segment(problem, *scales(problem), settings, cache)
    tr = propagate_time_domain(problem, accel, mdot, phi=phi, points=points, m0=1.0,
                               settings=settings, method="spacecraft", m_dry=m_dry, segment=segment)
    tr.extra["integrator"] = integrator
    if tr.extra.get("burnout_phi") is not None:
        tr.warnings.append(f"propellant exhausted (dry mass {sc.dry_mass_kg:g} kg) at phi = "
                           f"{tr.extra['burnout_phi']:.6g}: coasting from there")
    m = tr.extra.pop("m")
    tr.extra["mass_kg"] = m * sc.mass_kg
    tr.extra["eps_equivalent"] = epsilon_from_thrust(sc.thrust_n, sc.mass_kg, problem.r0_au)
    tr.extra["power_law"] = law
    if law[0] == "table" and len(tr.u):
        r_au = tr.r * problem.r0_au
        if r_au.min() < law[1] or r_au.max() > law[2]:
            tr.warnings.append(f"r left the power table [{law[1]:g}, {law[2]:g}] AU "
                               f"(extrapolated): {r_au.min():.4g}..{r_au.max():.4g} AU")
    return tr
