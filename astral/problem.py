"""The nondimensional problem every propagator and the optimizer take.

A Problem is what a Scenario becomes once units, angles and the initial orbit have
been resolved (Scenario.to_problem()). It is a small frozen dataclass of numbers:
no I/O, no units, no YAML.
"""
from dataclasses import dataclass, field, replace
import math

import numpy as np


#: the thrust frames (Direction.frame; scenario key thrust.frame)
FRAMES = ("ecliptic", "orbit")


@dataclass(frozen=True)
class Direction:
    """Thrust direction in the local frame: eta transverse, zeta radial, xi normal
    (thesis eq. (12)), unit length. frame: which local frame (FRAMES) -- 'ecliptic', the thesis's
    spherical frame of eq. (2) (xi along psi_hat, normal to the ecliptic; eta along phi_hat), or
    'orbit', the osculating orbit's own frame (xi along the angular momentum, eta along h x r_hat).
    The two agree in the ecliptic plane; out of it the ecliptic frame's xi has a part psi' xi along
    the orbit's transverse direction (astral.propagate.cartesian.orbit_thrust)."""
    eta: float
    zeta: float
    xi: float = 0.0
    frame: str = "ecliptic"

    @classmethod
    def from_angles(cls, angle_deg, elevation_deg=0.0, frame="ecliptic"):
        """beta from transverse toward radial, gamma out of plane (contract)."""
        from .core.elements import direction_cosines
        return cls(*(float(c) for c in direction_cosines(math.radians(angle_deg), math.radians(elevation_deg))),
                   frame=frame)

    @classmethod
    def from_components(cls, eta, zeta, xi=0.0, frame="ecliptic"):
        n = math.sqrt(eta * eta + zeta * zeta + xi * xi)
        if n == 0.0:
            raise ValueError("thrust direction (eta, zeta, xi) is the zero vector")
        return cls(eta / n, zeta / n, xi / n, frame)

    @property
    def angle_deg(self):
        return math.degrees(math.atan2(self.zeta, self.eta))

    @property
    def elevation_deg(self):
        return math.degrees(math.asin(max(-1.0, min(1.0, self.xi))))


@dataclass(frozen=True)
class Arc:
    """One arc of constant thrust direction (direction None: a coast), phi_len radians."""
    phi_len: float
    direction: Direction | None

    @property
    def coast(self):
        return self.direction is None


@dataclass(frozen=True)
class State:
    """Nondimensional state at a polar angle phi: u = r0/r, du = du/dphi, k = 1/H^2,
    t in T1, psi the out-of-plane angle and dpsi = dpsi/dphi."""
    u: float
    du: float
    k: float
    t: float = 0.0
    psi: float = 0.0
    dpsi: float = 0.0

    def as_array(self):
        return np.array([self.u, self.du, self.k, self.t, self.psi, self.dpsi])


@dataclass(frozen=True)
class Spacecraft:
    """Optional variable-mass model for the time-domain reference (astral.propagate.spacecraft)."""
    mass_kg: float
    thrust_n: float            # thrust at r0
    isp_s: float
    power_r_au: tuple = ()     # table of solar-power factor vs distance (AU), or empty
    power_factor: tuple = ()
    power_poly: tuple = ()     # polynomial in r_au (numpy.polyval order), or empty
    power_alpha: float | None = None  # power-law exponent: factor = (r0/r)^alpha
    dry_mass_kg: float | None = None  # engine stops (coast) when the mass reaches it


@dataclass(frozen=True)
class Problem:
    """alpha, eps, arcs and the initial state, nondimensional (units: r0, T1)."""
    alpha: float
    eps: float
    arcs: tuple
    initial: State
    phi_end: float
    stop_radius: float | None = None
    r0_au: float = 1.0
    spacecraft: Spacecraft | None = None
    name: str = "problem"

    @property
    def arc_bounds(self):
        """phi at the start of each arc and at the end of the last one."""
        b = [0.0]
        for a in self.arcs:
            b.append(b[-1] + a.phi_len)
        return b

    @property
    def frame(self):
        """The thrust frame of the arcs (Direction.frame; 'ecliptic' for a coast alone)."""
        frames = {a.direction.frame for a in self.arcs if a.direction is not None}
        if len(frames) > 1:
            raise ValueError(f"the arcs' thrust frames differ: {sorted(frames)}")
        return frames.pop() if frames else "ecliptic"

    def with_(self, **kw):
        return replace(self, **kw)


def default_grid(problem, points):
    """The contract's output grid: linspace(0, phi_end, points), both ends included."""
    return np.linspace(0.0, problem.phi_end, int(points))


def single_arc(alpha, eps, direction, initial, phi_end, **kw):
    """A one-arc Problem."""
    return Problem(alpha=alpha, eps=eps, arcs=(Arc(phi_end, direction),), initial=initial,
                   phi_end=phi_end, **kw)


@dataclass
class Trajectory:
    """A propagated trajectory, arrays of equal length over phi.

    status: 'ok', 'stop_radius' (ended at the event), 'escape', 'failed'.
    valid: per-point bool (analytic methods: inside the domain of validity).
    """
    phi: np.ndarray
    u: np.ndarray
    du: np.ndarray
    k: np.ndarray
    t: np.ndarray
    psi: np.ndarray
    dpsi: np.ndarray
    method: str
    status: str = "ok"
    message: str = ""
    valid: np.ndarray | None = None
    warnings: list = field(default_factory=list)
    extra: dict = field(default_factory=dict)

    @property
    def r(self):
        return 1.0 / self.u

    def end_state(self):
        return State(float(self.u[-1]), float(self.du[-1]), float(self.k[-1]), float(self.t[-1]),
                     float(self.psi[-1]), float(self.dpsi[-1]))
