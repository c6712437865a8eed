"""No false `infeasible` (issue 12): the issue's reproducers, the cases the audit found (each
checked by the brute-force numeric judge, astral.audit.judge), a fixed-seed subset of the audit
with every infeasible row judged, and the judge itself checked on optima. The full >= 1000-case
audit is scripts/audit_infeasible.py (docs/audit-infeasible.md)."""
import pytest

from astral import audit
from astral.optimize import CaseSolver, OptimizerCache, solve_scenario
from astral.scenario import validate_mapping

JUDGE_ANGLES = 31     # CI: a coarser angle grid than the audit's 121 (its bounded search refines the best)


def radius(alpha, eps, rf, max_days, r0=1.0, bounds=(-60.0, 60.0), initial=None, name="c"):
    return {"name": name, "model": {"alpha": alpha, "epsilon": eps, "r0_au": r0}, "thrust": {"angle_deg": 0},
            "initial": initial or {"circular": True}, "target": {"radius": rf, "max_days": max_days},
            "optimize": {"objective": "min_time", "vary": ["angle_deg"], "bounds": {"angle_deg": list(bounds)}}}


def both_paths(d):
    """(batch row via CaseSolver, IPOPT-path row via solve_scenario) of one mapping."""
    scn = validate_mapping(d, "t")
    return CaseSolver()(scn), solve_scenario(scn)


def test_issue_reproducer_max_days_not_binding():
    """Issue 12: alpha 1.2, eps 0.01, r0 1.06, r 1.2, +-60 deg was infeasible with max_days 2000
    and optimal (650.2 d) with 2010. Both limits are far above the optimum: the same optimal row
    (to 1e-9) on both paths, and the judge's numeric minimum time within 1 % of it (semi3's time
    error at eps 0.01 is ~1e-4 relative: docs/validation.md)."""
    rows = [r for md in (2000.0, 2010.0) for r in both_paths(radius(1.2, 0.01, 1.2, md, r0=1.06))]
    assert all(r["status"] == "optimal" for r in rows), [r["message"] for r in rows]
    t = [r["t_days"] for r in rows]
    assert max(t) - min(t) <= 1e-9 * t[0]
    scn = validate_mapping(radius(1.2, 0.01, 1.2, 2000.0, r0=1.06), "t")
    v = audit.judge(scn, OptimizerCache(), angles=JUDGE_ANGLES)
    assert v.reachable and abs(v.best - t[0]) <= 0.01 * t[0], (v, t[0])


@pytest.mark.parametrize("alpha,eps,rf,eps_weaker", [(1.4, 0.01, 1.2, 0.008), (2.0, 0.04, 2.2, 0.033)])
def test_big_study_rows(alpha, eps, rf, eps_weaker):
    """big-study's two false infeasibles (alpha 1.4, r 1.2, eps 0.01; alpha 2, r 2.2, eps 0.04,
    max_days 3000): optimal on both paths, at the same time (the IPOPT path once converged from
    the grid's start to a later crossing, 2141.6 d at the angle bound, where the batch found
    1024.7 d: optimize.arrivals), the judge's numeric minimum time within 0.3 eps^2 relative
    (semi3's relative time error is O(eps^2): measured 1.3e-6 at eps 0.01 and 1.5e-4 at eps 0.04,
    at most 0.1 eps^2; a 3x margin), and faster than with the weaker thruster."""
    rows = both_paths(radius(alpha, eps, rf, 3000.0))
    weak = CaseSolver()(validate_mapping(radius(alpha, eps_weaker, rf, 3000.0), "t"))
    assert [r["status"] for r in rows] == ["optimal", "optimal"], [r["message"] for r in rows]
    t = [r["t_days"] for r in rows]
    assert abs(t[1] - t[0]) <= 1e-6 * t[0], t
    v = audit.judge(validate_mapping(radius(alpha, eps, rf, 3000.0), "t"), OptimizerCache(), angles=JUDGE_ANGLES)
    assert v.reachable and abs(v.best - t[0]) <= 0.3 * eps ** 2 * t[0], (v, t)
    assert weak["status"] == "optimal" and rows[0]["t_days"] < weak["t_days"]


# the audit's false infeasibles on main 98b106f (IPOPT: Infeasible_Problem_Detected from the grid's
# lowest-objective start while the grid passed within 1e-3 of the target; Mars flybys out of the
# planet path's three starts), now optimal; the judge's minimum time of the inward case: 410.10 d
INWARD = radius(0.038262962122220405, 0.012722891931779768, 0.864885563804185, 1346.478749369825,
                bounds=(107.40947321256843, 180.0), name="r37")
MARS = {"name": "p24", "model": {"alpha": 1.4, "epsilon": 0.034832422230194615},
        "thrust": {"arcs": [{"angle_deg": 0.0, "revs": 0.3}, {"coast": True, "revs": 0.2}]},
        "departure": {"body": "earth", "date": "2034-08-27", "vinf_kms": 2.0, "vinf_angle_deg": 0.0},
        "target": {"body": "mars", "mode": "flyby", "max_days": 928.7518303552717},
        "optimize": {"objective": "min_time",
                     "vary": ["arcs[0].angle_deg", "arcs[0].revs", "arcs[1].revs", "vinf_angle_deg"],
                     "bounds": {"arcs[0].angle_deg": [-60.0, 60.0]}}}


def test_found_false_infeasibles_are_optimal():
    rows = both_paths(INWARD)
    assert [r["status"] for r in rows] == ["optimal", "optimal"], [r["message"] for r in rows]
    assert abs(rows[0]["t_days"] - 410.10) <= 0.01 * 410.10
    row = CaseSolver()(validate_mapping(MARS, "t"))
    assert row["status"] == "optimal", row["message"]
    assert row["miss_numeric"] < 0.01                    # the analytic optimum, numerically checked


# the audit's one false infeasible after the first fixes (seed 13, docs/audit-infeasible.md): an
# eccentric start (e0 0.19) spiralling inward at eps 0.003 reaches r 0.635 only at perihelion
# passages; the grid's 31 arc lengths (about one per revolution here) missed those dips (closest
# point 0.089 off, above the 0.05 that triggers the rescue starts) and IPOPT stopped
# Infeasible_Problem_Detected, while the judge reaches it in 1335.31 d at the 180 deg bound.
# Fixed by the dense grid before a claim (optimize/claims.dense_lengths).
R25 = radius(2.6, 0.0030238574815381726, 0.6346782432244324, 1663.8571316474292,
             bounds=(118.2129604274231, 180.0), name="r25",
             initial={"elements": {"f": 1.1237400967874258, "e": 0.18773302291355484,
                                   "omega_deg": -72.42771010465202}})


def test_eccentric_inward_spiral_reached_at_perihelion_is_not_infeasible():
    for row in both_paths(R25):
        assert row["status"] == "optimal", row["message"]
        assert abs(row["t_days"] - 1335.31) <= 0.01 * 1335.31     # the judge's numeric minimum time


# reachable by the judge only past the arc bound that keeps the expansion valid (analytic escape):
# inward below the bound's radius, and an eccentric start (e0 0.26) to r 2.98 at alpha 0
DOMAIN = [radius(0.1997795031720305, 0.0106989027826088, 0.5216066099052045, 3325.703013184214,
                 r0=0.9164248740618239, bounds=(105.47575522138676, 180.0), name="r21"),
          radius(0.0, 0.017875211265732167, 2.9763950032708846, 3753.087426563248,
                 bounds=(-93.31889806100236, 86.68110193899764), name="r15",
                 initial={"elements": {"f": 0.9517944233236573, "e": 0.26320363337815633,
                                       "omega_deg": 154.8883383654358}})]


@pytest.mark.parametrize("d", DOMAIN, ids=lambda d: d["name"])
def test_domain_limited_cases_are_outside_domain(d):
    """Not a confident infeasible: outside_domain on both paths, saying the arc bound stops it; the
    judge confirms (not reachable in the box, reachable on the extended arc)."""
    rows = both_paths(d)
    assert [r["status"] for r in rows] == ["outside_domain"] * 2, [r["message"] for r in rows]
    assert "not reached inside the analytic domain" in rows[0]["message"] and rows[0]["valid"] is False
    v = audit.judge(validate_mapping(d, "t"), OptimizerCache(), angles=JUDGE_ANGLES)
    assert not v.reachable and v.reachable_ext


def test_no_false_infeasible_on_a_fixed_seed_subset():
    """A fixed-seed subset of the audit (radius and orbit-p targets, circular and eccentric starts,
    alpha 1.4): every infeasible row is checked by the judge; none is reachable. The subset
    has infeasible rows to check (a test that cannot fail otherwise)."""
    cases = audit.random_cases({"radius": 24, "orbit": 10}, seed=7, alphas=(1.4,))
    recs = audit.run(cases, chunk=50, angles=JUDGE_ANGLES)
    c = audit.counts(recs)
    n_inf = sum(k["infeasible"] for k in c.values())
    assert n_inf >= 5 and sum(k["optimal"] for k in c.values()) >= 10, c
    assert [r["case"] for r in recs if r["class"] == "false"] == [], c
    assert [r["case"] for r in recs if r["class"] == "bad_optimal"] == [], c


def test_the_judge_finds_known_optima():
    """The judge checked: on optimal rows it reaches the target, with a minimum time at most the
    optimum's (it searches the numeric problem itself) and within 1 % of it (semi3's time error)."""
    cases = audit.random_cases({"radius": 8}, seed=7, alphas=(1.4,))
    scns = [validate_mapping(m, m["name"]) for _k, m in cases]
    rows = CaseSolver().solve_many(scns)
    cache = OptimizerCache()
    n = 0
    for scn, row in zip(scns, rows):
        if row["status"] != "optimal" or scn.model.optimize.objective != "min_time":
            continue
        v = audit.judge(scn, cache, angles=JUDGE_ANGLES)
        assert v.reachable, (row["case"], v)
        assert abs(v.best - row["t_days"]) <= 0.01 * row["t_days"], (row["case"], v.best, row["t_days"])
        n += 1
    assert n >= 2


def test_near_miss_claim_is_certified_numerically_and_its_rescue_starts_stall():
    """The radius benchmark's eps 0.008, r 1.91795 within 3000 d: the grid passes within 0.05, so
    IPOPT is tried from its start and ends without a solution. The claim is then the numeric
    certificate's (claims.certify_unreachable: no thrust angle reaches r 1.91795 within max_days,
    even on the extended arc), stated the same on both paths, without the rescue starts; the
    audit's judge agrees. The rescue starts' projection onto the constraints (claims.rescue's
    evidence for shapes the certificate does not cover) stalls inside the box for every start."""
    import numpy as np

    from astral.optimize import claims
    from astral.optimize.shape import box
    d = radius(1.4, 0.008, 1.91795, 3000.0)
    rows = both_paths(d)
    assert [r["status"] for r in rows] == ["infeasible", "infeasible"], [r["message"] for r in rows]
    assert rows[0]["message"] == rows[1]["message"]
    assert "numeric judge (heyoka, 41 thrust angles" in rows[0]["message"], rows[0]["message"]
    assert rows[0]["solver_status"].startswith("numeric certificate (IPOPT: ")
    scn = validate_mapping(d, "t")
    v = audit.judge(scn, OptimizerCache(), angles=JUDGE_ANGLES)
    assert not v.reachable and not v.reachable_ext, v
    opt = OptimizerCache().for_scenario(scn)
    val, bounds = opt.case_values(scn)
    X, _obj, viol = opt.grid(val, bounds)
    assert 0 < np.min(viol) <= claims.CLAIM_VMIN
    extra = claims.rescue_starts(opt.shape, X, viol, [])
    opt.set_refs(val, X[int(np.argmin(viol))])
    _xp, feas, stalled = claims.project_starts(opt, val, *box(opt.shape, bounds), extra)
    assert len(extra) == claims.RESCUE_STARTS and not feas.any() and stalled.all(), (feas, stalled)


def test_far_miss_claim_needs_no_nlp_solve():
    """A target the grid misses by more than CLAIM_VMIN (big-study's alpha 1.4, eps 0.005, r 2.5):
    the numeric certificate alone, before any NLP solve (no starts, no iterations), on both paths;
    the row describes the grid's closest point, numerically re-checked (its numeric end is short
    of the target)."""
    d = radius(1.4, 0.005, 2.5, 3000.0)
    rows = both_paths(d)
    for r in rows:
        assert r["status"] == "infeasible" and r["solver_status"] == "numeric certificate (IPOPT: not run)", r
        assert r["starts"] == 0 and r["iterations"] == 0 and r["r_end_numeric"] < 2.5
    assert rows[0]["message"] == rows[1]["message"]


ORBIT_LATE = {"name": "o3", "model": {"alpha": 0.0, "epsilon": 0.006508368468157914, "r0_au": 0.760276347731642},
              "thrust": {"angle_deg": 0}, "initial": {"circular": True},
              "optimize": {"objective": "feasible", "vary": ["angle_deg"],
                           "bounds": {"angle_deg": [-92.83759125141795, 87.16240874858205]}},
              "target": {"orbit": {"p": 1.427428262781352}, "max_days": 926.9425107420366}}


def test_orbit_p_claim_is_certified_and_confirmed():
    """An orbit-p target (the audit's seed-15 o3) that every thrust angle reaches only after max_days
    (the judge: at 965.5 d against 926.9): certified numerically on both paths, the same message,
    no NLP solve; the audit's judge confirms (not reachable, not even on the extended arc) and
    would reach it with max_days 5 % longer (so the certificate is about the time limit)."""
    rows = both_paths(ORBIT_LATE)
    for r in rows:
        assert r["status"] == "infeasible" and r["solver_status"] == "numeric certificate (IPOPT: not run)", r
    assert rows[0]["message"] == rows[1]["message"] and "after max_days" in rows[0]["message"]
    v = audit.judge(validate_mapping(ORBIT_LATE, "t"), OptimizerCache(), angles=JUDGE_ANGLES)
    assert not v.reachable and not v.reachable_ext and 926.94 < v.best < 975.0, v
    longer = dict(ORBIT_LATE, target=dict(ORBIT_LATE["target"], max_days=1.05 * 926.9425107420366))
    assert audit.judge(validate_mapping(longer, "t"), OptimizerCache(), angles=JUDGE_ANGLES).reachable_ext


# the audit's false infeasible on seed 16 (2026-12-22, after the numeric certificate): an eccentric
# start (e0 0.18) spiralling inward at alpha 2.3 to r 0.648; IPOPT from the grid's start and 8
# rescue starts found no feasible point, while the judge arrives inside the box (2538 d at the
# 180 deg bound). Fixed by IPOPT from the judge's arrival (claims.judge_start).
R89 = radius(2.3, 0.007764242072795529, 0.6481011880580588, 2846.8905270049836, r0=1.3088177573541064,
             bounds=(126.66775362142424, 180.0), name="r89",
             initial={"elements": {"f": 0.8586819098566797, "e": 0.18488071747577287, "omega_deg": 95.10335922734993}})
R89["optimize"]["objective"] = "feasible"


def test_judge_arrival_starts_the_nlp_where_the_grid_starts_fail():
    """r89: optimal on both paths, a feasible point the numeric propagator confirms (miss_numeric
    9.3e-7 and 9.4e-7 measured; asserted < 1e-4, the order of semi3's r error bound 120 eps^3 =
    5.6e-5 at eps 0.0078 that held when the test was written) within max_days; the judge agrees
    that the target is reachable inside the box. Its grid starts had all failed, and the judge's
    arrival (claims.judge_start) was the start that reached it (2603.7 d). Since the grid has its
    apsis arrivals (optimize.arrivals.apsis_columns: this eccentric inward spiral crosses the
    target around a periapsis) one grid start reaches it on either path; the objective is
    `feasible`, so the batch's Newton (2679.9 d) and IPOPT (2603.7 d) may end at different points
    of the target, both answers."""
    rows = both_paths(R89)
    for r in rows:
        assert r["status"] == "optimal", r["message"]
        assert r["miss_numeric"] < 1e-4 and r["t_days"] <= 2846.8905270049836, r
    assert audit.judge(validate_mapping(R89, "t"), OptimizerCache(), angles=JUDGE_ANGLES).reachable


def test_timed_porkchop_cells_judged_alpha_1_4():
    """Fixed-time flybys (the audit's "timed" kind: porkchop cells at a fixed thrust level, Mars
    and Venus, alpha 1.4): every infeasible row is judged and none is reachable, and the judge
    itself reaches the optimal rows' targets (its search is over the position miss with the
    coast on the time, then the residuals' least squares: a time penalty under Powell had left
    it short on 8 of 8 optima, measured). The subset has both kinds of row."""
    cases = audit.random_cases({"timed": 8}, seed=15, alphas=(1.4,))
    recs = audit.run(cases, chunk=50)
    c = audit.counts(recs)["timed"]
    assert c["infeasible"] >= 2 and c["optimal"] >= 2, c
    assert [r["case"] for r in recs if r["class"] == "false"] == [], c
    cache = OptimizerCache()
    for r in [r for r in recs if r["status"] == "optimal"][:2]:
        v = audit.judge(validate_mapping(r["mapping"], r["case"]), cache)
        assert v.reachable and v.best < audit.PLANET_REACH, (r["case"], v)


def test_judge_arrival_the_nlp_cannot_follow_is_outside_domain():
    """big-study's alpha 0, eps 0.022, r_f 2.5 (local ratio eps r^2 = 0.14, far beyond the analytic
    method's accuracy): the numeric judge arrives inside the box (1016.46 d at 8.12 deg, measured)
    but IPOPT finds no feasible point even from that arrival. The row is outside_domain, never
    infeasible, on both paths, with the judge's arrival in the message; the brute-force judge
    confirms the target is reachable within max_days."""
    d = radius(0.0, 0.022, 2.5, 3000.0)
    rows = both_paths(d)
    for r in rows:
        assert r["status"] == "outside_domain", r["message"]
        assert "reached numerically inside the box" in r["message"] and "the judge's arrival among them" in r["message"]
        assert "arrives at 1016.46 d" in r["message"], r["message"]
    assert rows[0]["message"] == rows[1]["message"]
    v = audit.judge(validate_mapping(d, "t"), OptimizerCache(), angles=JUDGE_ANGLES)
    assert v.reachable and v.best <= 3000.0


def test_free_kind_subset_no_false_infeasible_and_no_late_optimum():
    """The audit's `free` kind (radius targets with free e, omega, f or a thrust-coast-thrust
    schedule; astral.audit.free_case and its judge): on a fixed-seed subset no infeasible row is
    reachable by the judge, and no valid min-time optimum is later than the judge's earliest
    numeric arrival by more than 1 % (audit.late_optimal). The subset has infeasible rows and
    checked optima; on the full run (120 cases, docs/audit-infeasible.md) 10 of 52 optima were
    later (9 by 3.8-336 %, one 94.9 d against 0) before the apsis arrivals, the later-arrival and
    the seam starts, none after."""
    cases = audit.random_cases({"free": 14}, seed=20)
    recs = audit.run(cases, chunk=50, min_time=True)
    c = audit.counts(recs)["free"]
    assert c["infeasible"] >= 2 and c["min_time_checked"] >= 4, c
    assert [r["case"] for r in recs if r["class"] in ("false", "late_optimal", "bad_optimal")] == [], c
