"""The scenario schema: the pydantic models of every section and the constant tables
(bodies, methods, objectives, exclusive keys) that the rest of astral reads from here.

The YAML schema is the contract's (shared/spec/contract.md), extended where noted.
"""
from __future__ import annotations

import datetime as _dt
import math
from typing import Annotated, Any, Literal, Optional

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, field_validator, model_validator

from .. import constants
from ..analytic.methods import METHODS as ANALYTIC_METHODS
from ..ephemeris import BODIES
from .flight_time import MAX_DAYS, _fixed_time_problems, _scan_arrival_problems

METHODS = ("numeric",) + ANALYTIC_METHODS
OBJECTIVES = ("min_time", "min_epsilon", "max_radius", "min_dv", "min_vinf", "feasible")


class _M(BaseModel):
    # strict: no boolean or text where a number goes (epsilon: true is not 1.0), no float
    # where a whole number goes; dates are checked by _date (Date)
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


def _date(v):
    """A date from YAML: a date, a datetime at midnight or ISO text YYYY-MM-DD."""
    if isinstance(v, _dt.datetime):
        if v.time() != _dt.time(0) or v.tzinfo is not None:
            raise ValueError(f"{v.isoformat()} has a time of day; give a date YYYY-MM-DD")
        return v.date()
    if isinstance(v, _dt.date):
        return v
    if isinstance(v, str):
        try:
            return _dt.date.fromisoformat(v.strip())
        except ValueError:
            raise ValueError(f"{v[:60]!r} is not a date; give YYYY-MM-DD") from None
    raise ValueError(f"expected a date YYYY-MM-DD, got {str(v)[:60]!r}")


Date = Annotated[_dt.date, BeforeValidator(_date)]
#: names the output files: letters, digits, -, _ and . but not first (no '.', '..', hidden files)
NAME_PATTERN = r"^[A-Za-z0-9_\-][A-Za-z0-9_\-.]*$"




def _one_of(obj, names, where, required=True):
    present = [n for n in names if getattr(obj, n) is not None]
    if len(present) > 1:
        raise ValueError(f"give only one of {', '.join(names)} (found {', '.join(present)})")
    if required and not present:
        raise ValueError(f"one of {', '.join(names)} is required in {where}")
    return present[0] if present else None


Finite = Annotated[float, Field(allow_inf_nan=False)]


class ModelSection(_M):
    alpha: Annotated[float, Field(ge=0.0, le=4.0, allow_inf_nan=False)]
    epsilon: Optional[Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)]] = None
    accel_mm_s2: Optional[Annotated[float, Field(ge=0.0, allow_inf_nan=False)]] = None
    r0_au: Annotated[float, Field(gt=0.0, allow_inf_nan=False)] = 1.0


class Components(_M):
    eta: Finite = 0.0
    zeta: Finite = 0.0
    xi: Finite = 0.0

    @model_validator(mode="after")
    def _nonzero(self):
        if self.eta == 0.0 and self.zeta == 0.0 and self.xi == 0.0:
            raise ValueError("thrust direction (eta, zeta, xi) is the zero vector; "
                             "give a nonzero direction or use a coast arc")
        return self


class ArcSpec(_M):
    angle_deg: Optional[Annotated[float, Field(ge=-180.0, le=180.0)]] = None
    elevation_deg: Optional[Annotated[float, Field(ge=-90.0, le=90.0)]] = None
    components: Optional[Components] = None
    coast: bool = False
    revs: Optional[Annotated[float, Field(gt=0.0, allow_inf_nan=False)]] = None
    phi: Optional[Annotated[float, Field(gt=0.0, allow_inf_nan=False)]] = None

    @model_validator(mode="after")
    def _check(self):
        _one_of(self, ("revs", "phi"), "each arc (its length: revs or phi in radians)")
        if self.coast:
            if self.angle_deg is not None or self.components is not None or self.elevation_deg is not None:
                raise ValueError("a coast arc takes no thrust direction")
        else:
            _one_of(self, ("angle_deg", "components"), "a thrust arc (or coast: true)")
            if self.components is not None and self.elevation_deg is not None:
                raise ValueError("elevation_deg goes with angle_deg, not with components")
        return self

    @property
    def phi_len(self):
        return self.phi if self.phi is not None else 2.0 * math.pi * self.revs


class ThrustSection(_M):
    angle_deg: Optional[Annotated[float, Field(ge=-180.0, le=180.0)]] = None
    elevation_deg: Optional[Annotated[float, Field(ge=-90.0, le=90.0)]] = None
    components: Optional[Components] = None
    arcs: Optional[Annotated[list[ArcSpec], Field(min_length=1)]] = None
    frame: Literal["ecliptic", "orbit"] = "ecliptic"      # the local frame of every arc (problem.Direction)

    @model_validator(mode="after")
    def _check(self):
        _one_of(self, ("angle_deg", "components", "arcs"), "thrust")
        if self.elevation_deg is not None and self.angle_deg is None:
            raise ValueError("elevation_deg goes with angle_deg")
        return self


class ElementsSpec(_M):
    f: Optional[Annotated[float, Field(gt=0.0, allow_inf_nan=False)]] = None
    p: Optional[Annotated[float, Field(gt=0.0, allow_inf_nan=False)]] = None
    e: Annotated[float, Field(ge=0.0, lt=1.0)] = 0.0
    omega_deg: Finite = 0.0

    @model_validator(mode="after")
    def _check(self):
        _one_of(self, ("f", "p"), "initial.elements (f = 1/p, the inverse semi-latus rectum)")
        return self


class StateSpec(_M):
    r: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    vr: Finite = 0.0
    vt: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]


class InitialSection(_M):
    elements: Optional[ElementsSpec] = None
    state: Optional[StateSpec] = None
    circular: Optional[Literal[True]] = None

    @model_validator(mode="after")
    def _check(self):
        _one_of(self, ("elements", "state", "circular"), "initial")
        return self


class PropagateSection(_M):
    revs: Optional[Annotated[float, Field(gt=0.0, le=1e5, allow_inf_nan=False)]] = None
    phi_end: Optional[Annotated[float, Field(gt=0.0, le=1e6, allow_inf_nan=False)]] = None
    points: Annotated[int, Field(ge=2, le=10_000_000)] = 400
    stop_radius: Optional[Annotated[float, Field(gt=0.0, allow_inf_nan=False)]] = None
    method: Optional[Literal[METHODS]] = None

    @model_validator(mode="after")
    def _check(self):
        _one_of(self, ("revs", "phi_end"), "propagate", required=False)
        return self


EPHEMERIS_START, EPHEMERIS_STOP = _dt.date(1900, 1, 1), _dt.date(2099, 12, 31)   # pyerfa plan94/epv00


def _in_ephemeris(d):
    if not EPHEMERIS_START <= d <= EPHEMERIS_STOP:
        raise ValueError(f"{d} is outside the planet ephemeris' span {EPHEMERIS_START} .. {EPHEMERIS_STOP}")
    return d


class DepartureSection(_M):
    body: Literal[BODIES] = "earth"
    date: Date

    @field_validator("date")
    @classmethod
    def _span(cls, v):
        return _in_ephemeris(v)
    vinf_kms: Annotated[float, Field(ge=0.0, le=30.0, allow_inf_nan=False)] = 0.0
    vinf_angle_deg: Annotated[float, Field(ge=-180.0, le=180.0)] = 0.0


class OrbitTarget(_M):
    p: Optional[Annotated[float, Field(gt=0.0, allow_inf_nan=False)]] = None
    a: Optional[Annotated[float, Field(gt=0.0, allow_inf_nan=False)]] = None
    e: Optional[Annotated[float, Field(ge=0.0, lt=1.0)]] = None
    omega_deg: Optional[Finite] = None

    @model_validator(mode="after")
    def _check(self):
        _one_of(self, ("p", "a"), "target.orbit", required=False)
        if all(getattr(self, n) is None for n in ("p", "a", "e", "omega_deg")):
            raise ValueError("target.orbit needs at least one of p (or a), e, omega_deg")
        return self


class PointTarget(_M):
    r: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    phi_deg: Finite
    t_days: Optional[Annotated[float, Field(gt=0.0, allow_inf_nan=False)]] = None


class TargetSection(_M):
    radius: Optional[Annotated[float, Field(gt=0.0, allow_inf_nan=False)]] = None
    orbit: Optional[OrbitTarget] = None
    point: Optional[PointTarget] = None
    body: Optional[Literal[BODIES]] = None
    mode: Optional[Literal["flyby", "rendezvous"]] = None
    max_days: Optional[Annotated[float, Field(gt=0.0, le=MAX_DAYS, allow_inf_nan=False)]] = None
    days: Optional[Annotated[float, Field(gt=0.0, le=MAX_DAYS, allow_inf_nan=False)]] = None
    # a fixed arrival date (planet and point targets): the time of flight is arrival - departure.date
    arrival: Optional[Date] = None
    # planet targets: true (the default) = the planet projected onto the ecliptic; false = its real
    # 3-D position (numeric re-check and refine in 3-D: astral/optimize/threed.py)
    planar: Optional[bool] = None

    @field_validator("arrival")
    @classmethod
    def _span(cls, v):
        return _in_ephemeris(v)

    @model_validator(mode="after")
    def _check(self):
        _one_of(self, ("radius", "orbit", "point", "body"), "target")
        if self.mode is not None and self.body is None:
            raise ValueError("mode (flyby | rendezvous) goes with target.body")
        if self.planar is not None and self.body is None:
            raise ValueError("target.planar (the planet's ecliptic projection or its 3-D position) goes "
                             "with target.body (a planet target)")
        return self

    @property
    def fixed_days(self):
        """The fixed time of flight [days] given as such (target.days, or a point target's t_days),
        or None; ScenarioModel.fixed_days also converts target.arrival."""
        if self.days is not None:
            return self.days
        return self.point.t_days if self.point is not None else None


class OptimizeSection(_M):
    objective: Literal[OBJECTIVES] = "min_time"
    vary: list[str] = Field(default_factory=lambda: ["angle_deg"])
    bounds: dict[str, Annotated[list[Finite], Field(min_length=2, max_length=2)]] = Field(default_factory=dict)
    method: Optional[Literal[ANALYTIC_METHODS]] = None
    solver: Literal["ipopt", "sqpmethod"] = "ipopt"
    # IPOPT's Hessian of the Lagrangian: exact (CasADi's second derivatives) or limited-memory
    # (L-BFGS from the first derivatives: no Hessian graph to build or evaluate; docs/scenario.md)
    hessian: Literal["exact", "limited-memory"] = "exact"
    multistart: Annotated[int, Field(ge=1, le=100)] = 1
    refine: bool = False

    @field_validator("bounds")
    @classmethod
    def _bounds(cls, v):
        for k, (lo, hi) in v.items():
            if not lo < hi:
                raise ValueError(f"bounds.{k}: lower bound {lo} must be below upper bound {hi}")
        return v


class ScanDeparture(_M):
    start: Date
    stop: Date
    # departure.date is a date: a step is a whole number of days (1 day at least; at most
    # 73 000 dates in the ephemeris' span)
    step_days: Annotated[float, Field(ge=1.0, le=73_000.0, allow_inf_nan=False)]

    @field_validator("start", "stop")
    @classmethod
    def _span(cls, v):
        return _in_ephemeris(v)

    @field_validator("step_days")
    @classmethod
    def _whole(cls, v):
        if v != int(v):
            raise ValueError(f"{v!r} is not a whole number of days (scan dates are whole days)")
        return v

    @model_validator(mode="after")
    def _check(self):
        if self.stop < self.start:
            raise ValueError(f"stop ({self.stop}) is before start ({self.start})")
        return self


class ScanSection(_M):
    departure: Optional[ScanDeparture] = None
    # arrival dates {start, stop, step_days} (whole days): the same cases as
    # scan.grid: {target.arrival: [the dates]} -- a departure x arrival-date porkchop with scan.departure
    arrival: Optional[ScanDeparture] = None
    grid: dict[str, Annotated[list[Any], Field(min_length=1)]] = Field(default_factory=dict)
    zip: dict[str, Annotated[list[Any], Field(min_length=1)]] = Field(default_factory=dict)
    chunk_size: Optional[Annotated[int, Field(ge=1)]] = None

    @model_validator(mode="after")
    def _check(self):
        lens = {len(v) for v in self.zip.values()}
        if len(lens) > 1:
            raise ValueError("scan.zip lists must all have the same length "
                             f"(found {sorted(lens)})")
        both = set(self.grid) & set(self.zip)
        if both:
            raise ValueError(f"keys in both scan.grid and scan.zip: {', '.join(sorted(both))}")
        return self


class PowerSpec(_M):
    alpha: Optional[Annotated[float, Field(ge=0.0, le=4.0)]] = None
    table: Optional[dict[Literal["r_au", "factor"], list[Annotated[float, Field(ge=0.0, allow_inf_nan=False)]]]] = None
    poly: Optional[list[Finite]] = None

    @model_validator(mode="after")
    def _check(self):
        _one_of(self, ("alpha", "table", "poly"), "spacecraft.power")
        if self.table is not None:
            r, fac = self.table.get("r_au"), self.table.get("factor")
            if r is None or fac is None or len(r) != len(fac) or len(r) < 2:
                raise ValueError("power.table needs r_au and factor lists of equal length >= 2")
            if any(b <= a for a, b in zip(r, r[1:])):
                raise ValueError("power.table.r_au must be strictly increasing")
        return self


class SpacecraftSection(_M):
    mass_kg: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    thrust_n: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    isp_s: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    dry_mass_kg: Optional[Annotated[float, Field(gt=0.0, allow_inf_nan=False)]] = None
    power: Optional[PowerSpec] = None

    @model_validator(mode="after")
    def _dry(self):
        if self.dry_mass_kg is not None and not self.dry_mass_kg < self.mass_kg:
            raise ValueError(f"dry_mass_kg ({self.dry_mass_kg:g}) must be below mass_kg ({self.mass_kg:g})")
        return self


class ScenarioModel(_M):
    name: Annotated[str, Field(pattern=NAME_PATTERN, min_length=1, max_length=120)]
    description: Optional[str] = None
    model: ModelSection
    thrust: ThrustSection
    initial: Optional[InitialSection] = None
    propagate: PropagateSection = Field(default_factory=PropagateSection)
    departure: Optional[DepartureSection] = None
    target: Optional[TargetSection] = None
    optimize: Optional[OptimizeSection] = None
    scan: Optional[ScanSection] = None
    spacecraft: Optional[SpacecraftSection] = None

    @property
    def fixed_days(self):
        """The fixed time of flight [days]: target.days, a point target's t_days, or target.arrival
        - departure.date (whole days, both dates at 0h as every departure date); None without
        one (or, for target.arrival, before a scan gives the case its departure date)."""
        tg = self.target
        if tg is None:
            return None
        if tg.arrival is not None:
            return float((tg.arrival - self.departure.date).days) if self.departure is not None else None
        return tg.fixed_days

    @model_validator(mode="after")
    def _check(self):
        problems = []
        m = self.model
        if self.spacecraft is None:
            try:
                _one_of(m, ("epsilon", "accel_mm_s2"), "model")
            except ValueError as exc:
                problems.append(("model", str(exc)))
            if m.accel_mm_s2 is not None:
                eps = constants.epsilon_from_accel_mm_s2(m.accel_mm_s2, m.r0_au)
                if eps > 1.0:
                    problems.append(("model.accel_mm_s2", f"{m.accel_mm_s2!r} is out of range: it is "
                                     f"{eps:.3g} times the Sun's gravity at r0 (at most 1, i.e. "
                                     f"{constants.accel_mm_s2_from_epsilon(1.0, m.r0_au):.4g} mm/s^2)"))
        else:
            sc = self.spacecraft
            eps = constants.epsilon_from_thrust(sc.thrust_n, sc.mass_kg, m.r0_au)
            if eps > 1.0:
                problems.append(("spacecraft.thrust_n", f"thrust/mass is {eps:.3g} times the Sun's gravity at "
                                 "r0 (at most 1)"))
        if self.spacecraft is not None and (m.epsilon is not None or m.accel_mm_s2 is not None):
            problems.append(("model", "with a spacecraft section the thrust acceleration comes from "
                             "spacecraft.thrust_n / mass_kg; drop model.epsilon / accel_mm_s2"))
        if self.departure is not None and self.initial is not None:
            problems.append(("initial", "give either initial (an orbit) or departure (a body's state at "
                             "a date), not both"))
        p = self.propagate
        arcs_len = (sum(a.phi_len for a in self.thrust.arcs) if self.thrust.arcs else None)
        span = p.phi_end if p.phi_end is not None else (2 * math.pi * p.revs if p.revs else None)
        if span is None and arcs_len is None and self.target is None:
            problems.append(("propagate", "give revs or phi_end (how far to propagate)"))
        if span is not None and arcs_len is not None and span > arcs_len * (1 + 1e-12):
            problems.append(("propagate", f"the span ({span / (2 * math.pi):.6g} revs) is longer than "
                             f"thrust.arcs ({arcs_len / (2 * math.pi):.6g} revs); add an arc or shorten it"))
        if self.target is not None and self.target.body is not None and self.departure is None and self.scan is None:
            problems.append(("target.body", "a planet target needs a departure (body and date) or a scan "
                             "over departure dates"))
        if self.optimize is not None and self.target is None:
            problems.append(("target", "optimize needs a target (radius, orbit, point or body)"))
        if self.target is not None and self.target.planar is False and self.departure is not None \
                and self.departure.body != "earth" and self.thrust.frame == "ecliptic":
            problems.append(("thrust.frame", f"a 3-D target (target.planar: false) from {self.departure.body} "
                             "needs thrust.frame: orbit: the ecliptic frame's departure is the body's ecliptic "
                             "projection, off the body by up to r sin(i) (0.05 AU at Mars); in the orbit frame "
                             "the departure is the body itself, in its own orbit plane"))
        problems += _fixed_time_problems(self)
        if self.scan is not None and self.scan.arrival is not None:
            problems += _scan_arrival_problems(self)
        if self.scan is not None:      # (a scan over dates without departure departs from earth)
            for key in list(self.scan.grid) + list(self.scan.zip):
                if not _known_path(key):
                    problems.append((f"scan.grid.{key}" if key in self.scan.grid else f"scan.zip.{key}",
                                     "not a scenario key that can be scanned; use a dotted path such as "
                                     "model.alpha, model.epsilon, thrust.angle_deg, initial.elements.e, "
                                     "target.radius, departure.vinf_kms"))
        if problems:
            raise _Problems(problems)
        return self


class _Problems(ValueError):
    def __init__(self, problems):
        self.problems = problems
        super().__init__("; ".join(f"{k}: {m}" for k, m in problems))


def _known_path(dotted):
    """Is `dotted` (e.g. 'model.alpha') a key path of the scenario schema?"""
    model = ScenarioModel
    parts = dotted.split(".")
    for i, part in enumerate(parts):
        fields = getattr(model, "model_fields", None)
        if fields is None or part not in fields:
            return False
        ann = fields[part].annotation
        model = _unwrap_model(ann)
        if model is None:
            return i == len(parts) - 1
    return True


def _unwrap_model(ann):
    """The BaseModel class inside Optional[...] / Annotated[...], or None."""
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return ann
    for a in getattr(ann, "__args__", ()) or ():
        m = _unwrap_model(a)
        if m is not None:
            return m
    return None


def _allowed_keys(loc):
    """Allowed keys of the mapping at key path `loc` (tuple) of the schema."""
    model = ScenarioModel
    for part in loc:
        if isinstance(part, int):
            continue
        fields = getattr(model, "model_fields", None)
        if not fields or part not in fields:
            return None
        model = _unwrap_model(fields[part].annotation)
        if model is None:
            return None
    return list(model.model_fields)


#: Keys of one mapping that exclude each other (section -> names): the loader reports two of
#: them given together; a scan setting one of them drops the others (exclusive_paths).
EXCLUSIVE = {
    "model": ("epsilon", "accel_mm_s2"),
    "thrust": ("angle_deg", "components", "arcs"),
    "initial": ("elements", "state", "circular"),
    "propagate": ("revs", "phi_end"),
    "target": ("radius", "orbit", "point", "body"),
}
#: Exclusions for scanned keys beyond EXCLUSIVE: dotted key -> keys it drops too.
_SCAN_EXTRA_EXCLUSIVE = {
    "thrust.components": ("thrust.elevation_deg",),
    "target.orbit.p": ("target.orbit.a",),
    "target.orbit.a": ("target.orbit.p",),
}


def exclusive_paths():
    """Dotted key -> the dotted keys (same parent) that setting it removes, for scans:
    setting model.epsilon drops model.accel_mm_s2, and so on."""
    out = {}
    for sec, names in EXCLUSIVE.items():
        for n in names:
            out[f"{sec}.{n}"] = tuple(f"{sec}.{m}" for m in names if m != n)
    for k, extra in _SCAN_EXTRA_EXCLUSIVE.items():
        out[k] = out.get(k, ()) + extra
    return out
