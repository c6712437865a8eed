"""Min-time radius targets from eccentric starts with free initial elements: the apsis arrivals
on the initial-guess grid (optimize.arrivals.apsis_columns) and the extra start where the grid
promises an earlier arrival than the optimum found (arrivals.better_start), checked against the
judge's earliest numeric arrival inside the box (astral.audit.earliest_arrival: heyoka, the stop
at the target radius, random starts and Powell over the other free variables).

The cases are the free-element audit's (scripts/audit_infeasible.py --free 120 --seed 20: f76,
f92, f1). Before, their optima were later arrivals -- 1406.61, 815.88 and 1295.31 days where the
judge arrives at 558.5, 187.3 and 339.7 days: the grid's 31 arc lengths step over the short
crossings around an apsis, and the start rule picked a short arc off the target. Bounds: the
optimum within 1 % of the judge's earliest arrival (semi3's time error is ~1e-4 relative here;
the judge's local search ends within 0.1 % of its minimum, measured), and the judge's earliest
below 0.6x the old answer, so each case tells the two apart."""
import copy

import pytest

from astral import audit
from astral import optimize as O
from astral.optimize import OptimizerCache
from astral.scenario import validate_mapping


def radius_case(name, alpha, eps, r0, e, w, vary, bounds, rf, max_days):
    return {"name": name, "model": {"alpha": alpha, "epsilon": eps, "r0_au": r0}, "thrust": {"angle_deg": 0},
            "initial": {"elements": {"f": 1.0, "e": e, "omega_deg": w}},
            "optimize": {"objective": "min_time", "vary": ["angle_deg", vary],
                         "bounds": {"angle_deg": bounds[0], vary: bounds[1]}},
            "target": {"radius": rf, "max_days": max_days}}


CASES = [
    # outward to an apoapsis crossing, e free (analytic 558.08 d, judge 558.5 d; before 1406.61 d)
    (radius_case("f76", 0.8, 0.008238403272377955, 0.9017913699347888, 0.1118131896643833, 15.003422164541064,
                 "e", ([-29.225390530514957, 10.774609469485041], [0.0, 0.3]), 1.56917015643776,
                 3526.2768195625354), 1406.61),
    # inward to the first periapsis passage, e free (187.14 d, judge 187.31 d; before 815.88 d)
    (radius_case("f92", 2.0, 0.011542584618500865, 1.0, 0.04255894302759416, 177.961185408743,
                 "e", ([111.13600716623318, 180.0], [0.0, 0.3]), 0.748616661198998, 3124.930872131328), 815.88),
    # an eccentric inward spiral with the angle alone free (the seed-16 radius audit's r50: 1083.95 d,
    # judge 1083.95 d; before 1150.64 d, a line whose swing is 0.42 of its growth per revolution)
    ({"name": "r50", "model": {"alpha": 2.3, "epsilon": 0.012629406247319001, "r0_au": 1.0}, "thrust": {"angle_deg": 0},
      "initial": {"elements": {"f": 0.9053913199158276, "e": 0.14133854367019766, "omega_deg": 31.337723852364235}},
      "optimize": {"objective": "min_time", "vary": ["angle_deg"], "bounds": {"angle_deg": [138.67697106230514, 180.0]}},
      "target": {"radius": 0.5439471770807797, "max_days": 2446.566304585314}}, 1150.64),
    # the same kind of spiral whose earlier arrival the batch's Newton does not certify (near a
    # tangency of the target) and IPOPT does: the seed-20 audit's r151 (698.82 d, judge 698.82 d;
    # before 769.06 d)
    ({"name": "r151", "model": {"alpha": 2.0, "epsilon": 0.010160358199595229, "r0_au": 1.0},
      "thrust": {"angle_deg": 0},
      "initial": {"elements": {"f": 1.0990040530591771, "e": 0.12725399960914388, "omega_deg": -30.89706705078177}},
      "optimize": {"objective": "min_time", "vary": ["angle_deg"], "bounds": {"angle_deg": [120.18822730049719, 180.0]}},
      "target": {"radius": 0.6132470828222792, "max_days": 3969.8762967097946}}, 769.06),
    # inward, omega free (339.70 d, judge 339.7 d; before 1295.31 d)
    (radius_case("f1", 1.4, 0.004957359193380965, 1.3751561583432323, 0.1589745000699326, 109.79827720726348,
                 "omega_deg", ([102.89556521875426, 180.0], [-180.0, 180.0]), 0.8300379540995241,
                 1820.7239011215254), 1295.31),
]


@pytest.mark.parametrize("d,before", CASES, ids=[c[0]["name"] for c in CASES])
def test_min_time_from_an_eccentric_start_is_the_earliest_arrival(d, before):
    r = O.solve_case(copy.deepcopy(d))
    assert r["status"] == "optimal" and r["valid"], (r["message"], r["validity"])
    earliest = audit.earliest_arrival(validate_mapping(copy.deepcopy(d), d["name"]), OptimizerCache())
    assert 1.01 * earliest < before, earliest                  # the old answer fails the bound
    assert 0.99 * earliest <= r["t_days"] <= 1.01 * earliest, (r["t_days"], earliest)


def test_an_angle_on_the_seam_of_its_whole_turn_box_crosses_it():
    """omega_deg free over a whole turn (the default box [-180, 180]): the min-time optimum had
    ended on the box's seam, omega -180 deg, 160.43 days (free audit f77), where omega = 145.7 deg
    arrives in 149.98 days. An angle on a bound of a whole-turn box now gets one more start on the
    opposite bound, the same trajectory (optimize.shape.seam_start), on either path. Bounds: the
    judge's earliest arrival (154.5 d: its random starts and Powell end above the optimum here)
    plus 1 %, and below the seam's 160.43 d."""
    d = radius_case("f77", 2.3, 0.013364983330201006, 1.0, 0.06094011570268403, -130.43513504435984,
                    "omega_deg", ([106.2701009406426, 180.0], [-180.0, 180.0]), 0.8886750209930531,
                    1940.2521575329367)
    r = O.solve_case(copy.deepcopy(d))
    assert r["status"] == "optimal" and r["valid"], (r["message"], r["validity"])
    assert "omega_deg" not in r["on_bounds"], r["on_bounds"]
    earliest = audit.earliest_arrival(validate_mapping(copy.deepcopy(d), d["name"]), OptimizerCache())
    assert r["t_days"] <= min(1.01 * earliest, 0.99 * 160.43), (r["t_days"], earliest)
