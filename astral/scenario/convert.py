"""A validated Scenario and its conversion to the nondimensional Problem: the one unit
boundary (AU, mm/s^2, degrees, dates -> the thesis's units)."""
from __future__ import annotations

import math

from .. import constants
from ..errors import ScenarioError
from ..problem import Arc, Direction, Problem, Spacecraft, State
from .schema import ScenarioModel


class Scenario:
    """A validated scenario: `model` (the pydantic tree), `raw` (the mapping), `path`."""

    def __init__(self, model: ScenarioModel, raw: dict, path: str):
        self.model = model
        self.raw = raw
        self.path = path
        self.n_cases = None     # a loaded scan's case count (astral.scenario.load)

    @property
    def name(self):
        return self.model.name

    @property
    def epsilon(self):
        m, sc = self.model.model, self.model.spacecraft
        if sc is not None:
            return constants.epsilon_from_thrust(sc.thrust_n, sc.mass_kg, m.r0_au)
        if m.epsilon is not None:
            return m.epsilon
        return constants.epsilon_from_accel_mm_s2(m.accel_mm_s2, m.r0_au)

    def arcs(self, phi_end=None):
        """The thrust arcs as Arc objects; a single direction spans phi_end."""
        th = self.model.thrust
        if th.arcs is None:
            return (Arc(phi_end if phi_end is not None else math.inf, direction_of(th, th.frame)),)
        return tuple(Arc(a.phi_len, None if a.coast else direction_of(a, th.frame)) for a in th.arcs)

    @property
    def phi_end(self):
        p = self.model.propagate
        if p.phi_end is not None:
            return p.phi_end
        if p.revs is not None:
            return 2.0 * math.pi * p.revs
        if self.model.thrust.arcs is not None:
            return sum(a.phi_len for a in self.model.thrust.arcs)
        return None

    def initial_state(self):
        """The nondimensional State at phi = 0 (departure handled by ephemeris)."""
        m = self.model
        if m.departure is not None:
            dep = self.departure_geometry()
            return State(float(dep.u), float(dep.du), float(dep.k))
        ini = m.initial
        from ..core.elements import state_from_elements, state_from_physical
        if ini is None or ini.circular:
            return State(1.0, 0.0, 1.0)
        if ini.elements is not None:
            el = ini.elements
            f = el.f if el.f is not None else 1.0 / el.p
            u, du, k = state_from_elements(f, el.e, math.radians(el.omega_deg))
            return State(float(u), float(du), float(k))
        s = ini.state
        u, du, k = state_from_physical(s.r, s.vr, s.vt)
        return State(float(u), float(du), float(k))

    def departure_geometry(self):
        """ephemeris.DepartureState of the departure body at the departure date (planar:
        the inclination is dropped), in units of model.r0_au; None without departure."""
        d = self.model.departure
        if d is None:
            return None
        from .. import ephemeris
        return ephemeris.departure_state(d.body, d.date, vinf_kms=d.vinf_kms,
                                         vinf_angle_deg=d.vinf_angle_deg, r0_au=self.model.model.r0_au)

    def spacecraft(self):
        sc = self.model.spacecraft
        if sc is None:
            return None
        pw = sc.power
        kw = {}
        if pw is None:
            kw["power_alpha"] = self.model.model.alpha
        elif pw.alpha is not None:
            kw["power_alpha"] = pw.alpha
        elif pw.table is not None:
            kw["power_r_au"] = tuple(pw.table["r_au"])
            kw["power_factor"] = tuple(pw.table["factor"])
        else:
            kw["power_poly"] = tuple(pw.poly)
        return Spacecraft(mass_kg=sc.mass_kg, thrust_n=sc.thrust_n, isp_s=sc.isp_s,
                          dry_mass_kg=sc.dry_mass_kg, **kw)

    def to_problem(self, phi_end=None):
        """The nondimensional Problem (design: Scenario -> Problem)."""
        phi_end = phi_end if phi_end is not None else self.phi_end
        if phi_end is None:
            raise ScenarioError(self.path, [("propagate", "give revs or phi_end")])
        return Problem(alpha=self.model.model.alpha, eps=self.epsilon, arcs=self.arcs(phi_end),
                       initial=self.initial_state(), phi_end=phi_end,
                       stop_radius=self.model.propagate.stop_radius, r0_au=self.model.model.r0_au,
                       spacecraft=self.spacecraft(), name=self.name)


def direction_of(spec, frame="ecliptic"):
    """The Direction of a thrust spec (thrust or one of thrust.arcs): its components or angles."""
    if spec.components is not None:
        c = spec.components
        return Direction.from_components(c.eta, c.zeta, c.xi, frame)
    return Direction.from_angles(spec.angle_deg, spec.elevation_deg or 0.0, frame)
