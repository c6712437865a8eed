"""The NLP's out-of-plane part for 3-D planet targets (Shape.frame3d, target.planar: false): the
out-of-plane angle psi at arrival (semi, semi3: carried by the arc kernel, analytic.semi_psi;
the other methods: section VII, psi_thrust = analytic.outofplane.psi; each the same function on
numpy and CasADi), chained over the arcs, and the constraint psi(arrival) = the planet's
ecliptic latitude seen from the departure frame; a rendezvous also matches dpsi/dphi to the
latitude's rate along the planet's orbit (planet_latitude_rate: the out-of-plane velocity).

Variables added to a planar flyby's: the elevation gamma{i} of every thrust arc and, for a
launch with an excess speed, the elevation 'vdec' of that velocity out of the departure frame's plane (its
in-plane part vinf cos(vdec) is model.launch_state's; its normal part is the initial
dpsi/dphi = vinf sin(vdec) / v_t). Coasts: psi'' + psi = 0 (eq. (15c) without thrust), a
rotation by the coast angle. The planet's latitude on the symbols: tan(lat) = tan(i)
sin(lambda - node) on its osculating 3-D orbit (parameters ptan_i = tan i and pnode = lon0 -
node, set with the conic), lambda = the planet's ecliptic longitude = phi_planet + lon0.
"""
from __future__ import annotations

import math
import re

import numpy as np

from ..analytic import outofplane

PARAMS_3D = ["ptan_i", "pnode"]


def free3d(free, kinds, launch):
    """A planar flyby's free keys plus the 3-D ones (gamma{i} per thrust arc, vdec for a launch)."""
    out = set(free) | {f"gamma{i}" for i, k in enumerate(kinds) if k == "thrust"}
    if launch:
        out.add("vdec")
    order = lambda k: (re.sub(r"\d+$", "", k), int(re.sub(r"^\D+", "", k) or 0))
    return tuple(sorted(out, key=order))


def launch_psi(q, vt):
    """(psi0, dpsi0) of the launch: psi0 = 0, dpsi0 = vinf sin(vdec) / v_t (numpy or CasADi)."""
    return 0.0 * vt, q["vinf"] * np.sin(q["vdec"]) / vt if "vdec" in q else 0.0 * vt


def plane_state(u, du, k, psi, dpsi):
    """The launch state in the orbit's own plane (numpy or CasADi): eq. (15)'s in-plane part with
    cos psi = 1 keeps only the angular momentum about the ecliptic pole, H_z = r v_t, and drops the
    out-of-plane velocity's r^2 psi_dot^2 from the centrifugal term, so its conic is that of
    H_z = H cos i: p short by i^2 (0.45 % at a 2 km/s launch 3.8 deg out of the ecliptic), the period
    and the arrival drift with it. In the orbit plane the planar equations are exact (a coast: a
    conic in the in-plane angle; the thrust elevation only turns the plane), so the arc kernels take
    H^2 = H_z^2 (1 + dpsi^2) (k / s^2, du / s, dpsi / s, s^2 = 1 + dpsi^2: psi0 = 0 at a launch),
    and their flight angle is the in-plane one (longitude() maps it back). Measured on the 3-D Mars
    window (scenarios/sep-mars-2030-3d.yaml) against the exact 3-D judge: the analytic optima's
    misses 0.0135-0.0199 AU -> 0.0058-0.0086 AU on the 780-day family, 0.0084 -> 0.0011 AU on
    2030-09-09 (tests/test_threed.py::test_3d_launch_in_the_orbit_plane)."""
    s2 = 1.0 + dpsi * dpsi
    s = np.sqrt(s2)
    return u, du / s, k / s2, psi, dpsi / s


def longitude(phi, psi, dpsi):
    """The ecliptic longitude (from the departure, a node: psi0 = 0) of in-plane angle phi on an
    orbit of small inclination i: atan2(cos i sin w, cos w) = w - (i^2 / 4) sin 2w + O(i^4), with
    psi = i sin w, dpsi = i cos w: phi - psi dpsi / 2 (numpy or CasADi)."""
    return phi - 0.5 * psi * dpsi


def psi_thrust(sh, eps, eta, zeta, xi, u, du, k, psi, dpsi, phi):
    """psi, dpsi at the end of a thrust arc of flight angle phi from the arc-start state (section VII;
    the thrust frame sh.thrust_frame; no longitude drift: these methods are first order)."""
    s = outofplane.psi(sh.alpha, eps, eta, zeta, xi, u, du, k, psi, dpsi, phi, frame=sh.thrust_frame)
    return s.psi, s.dpsi


def psi_coast(psi, dpsi, L):
    """psi'' + psi = 0 over a coast of angle L (exact in eq. (15c))."""
    c, s = np.cos(L), np.sin(L)
    return psi * c + dpsi * s, -psi * s + dpsi * c


def planet_latitude(q, php):
    """The planet's ecliptic latitude at its unwrapped polar angle php (from the departure radius)."""
    return np.arctan(q["ptan_i"] * np.sin(php + q["pnode"]))


def planet_latitude_rate(q, php):
    """d(latitude)/d(polar angle) of the planet at php: a rendezvous matches the spacecraft's
    dpsi/dphi to it (with r, v_r, v_t and psi matched, the same out-of-plane velocity to O(i^2))."""
    s, c = np.sin(php + q["pnode"]), np.cos(php + q["pnode"])
    T = q["ptan_i"]
    return T * c / (1.0 + T * T * s * s)


def latitude_params(r_au, v_au_d, mu, lon0):
    """ptan_i, pnode of the planet's osculating 3-D orbit from its ecliptic state (r [au], v [au/d])."""
    from .. import ephemeris
    el = ephemeris.elements_from_vectors(r_au, v_au_d, mu)
    return {"ptan_i": math.tan(float(el.i_rad)), "pnode": lon0 - float(el.node_rad)}


def bounds3d(sh):
    """Bounds of the launch elevation (the thrust elevations' are the optimizer's gamma bounds)."""
    return {"vdec": (-0.5 * math.pi, 0.5 * math.pi)} if "vdec" in sh.free else {}
