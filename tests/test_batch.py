"""The batched analytic search (astral.optimize.batch via CaseSolver.solve_many): the IPOPT
optimum on random cases of each covered target kind, and rows that do not depend on the
chunk, the order or the batch a case is solved in."""
import csv
import random
from contextlib import nullcontext
from pathlib import Path

import numpy as np
import pytest
import yaml
from threadpoolctl import threadpool_limits

from astral.optimize import CaseSolver, OptimizerCache
from astral.scan import expand_cases, run_scan
from astral.scenario import validate_mapping

TIMING = ("solve_ms", "nlp_solve_ms", "t_nlp_eval_ms")   # wall-clock columns: never reproducible
# the IPOPT reference stops at tol 1e-10 on the scaled KKT conditions; the batch's Newton steps
# end below 1e-11: the two optima agree to ~1e-10 in the variables (measured max below), the
# objective to ~1e-14; the test holds them to 1e-8 (the brief's bound)
TOL = 1e-8
REPEAT = 6     # rows of the IPOPT fallback solved again on their own (test_batch_reaches_the_ipopt_optimum)


def radius_case(rng, i):
    """Min-time (every third: feasible) radius target; every 10th case out of reach."""
    eps = float(np.exp(rng.uniform(np.log(0.008), np.log(0.04))))
    rf = float(rng.uniform(1.2, 2.0)) if i % 10 else float(rng.uniform(2.5, 4.0))
    days = 3000.0 if i % 10 else 900.0
    return {"name": f"r{i}", "model": {"alpha": 1.4, "epsilon": eps}, "thrust": {"angle_deg": 0},
            "initial": {"circular": True}, "target": {"radius": rf, "max_days": days},
            "optimize": {"objective": "feasible" if i % 3 == 2 else "min_time", "vary": ["angle_deg"],
                         "bounds": {"angle_deg": [-60, 60]}}}


def max_radius_case(rng, i):
    """Largest radius within max_days (target none)."""
    d = radius_case(rng, i)
    d["optimize"]["objective"] = "max_radius"
    d["target"]["max_days"] = float(rng.uniform(200.0, 1500.0))
    return d


def min_epsilon_case(rng, i):
    """Weakest thruster (eps and the angle free) reaching r_f within max_days."""
    d = radius_case(rng, i)
    d["optimize"] = {"objective": "min_epsilon", "vary": ["angle_deg", "epsilon"],
                     "bounds": {"epsilon": [0.001, 0.1], "angle_deg": [-60, 60]}}
    d["target"]["max_days"] = float(rng.uniform(800.0, 2500.0))
    return d


def orbit_case(rng, i):
    """Orbit target p from a slightly eccentric orbit (alpha = 2, e0^2 < eps/10: the linearized
    U0, not the slow-to-build hybrid one); every 10th p out of reach."""
    p = float(rng.uniform(1.05, 1.3)) if i % 10 else 0.5
    return {"name": f"o{i}", "model": {"alpha": 2.0, "epsilon": float(rng.uniform(0.003, 0.01))},
            "thrust": {"angle_deg": 0},
            "initial": {"elements": {"f": 1.0, "e": float(rng.uniform(0.001, 0.015)), "omega_deg": 0.0}},
            "target": {"orbit": {"p": p}},
            "optimize": {"objective": "feasible" if i % 3 == 2 else "min_time", "vary": ["angle_deg"],
                         "bounds": {"angle_deg": [-80, 80]}}}


def _vars(r):
    return np.array([r["angle_deg"] * np.pi / 180, r["revs"] * 2 * np.pi * r["epsilon"]])


N_RANDOM = 200     # random cases per target kind (issue 9's check: >= 200 of each kind)


@pytest.mark.parametrize("make,n_opt_min,batch_share", [
    (radius_case, 150, 0.9), (max_radius_case, 190, 0.9), (orbit_case, 150, 0.9),
    (min_epsilon_case, 190, 0.88)])         # min_epsilon: measured 184 of 200 certified by the batch
                                            # (173 before the least-violation start, 144 before
                                            # newton's blocking inequalities)
def test_batch_reaches_the_ipopt_optimum(make, n_opt_min, batch_share):
    """N_RANDOM random cases per covered target kind (radius, none: max_radius, orbit p; some out of
    reach): the same status; for the cases out of reach the same reason (the batch states no
    infeasibility itself: those cases take the IPOPT path, optimize.claims); the IPOPT optimum to 1e-8 in the
    objective (relative) or the variables (feasible: objective 0 = 0)."""
    rng = np.random.default_rng(9)
    scns = [validate_mapping(make(rng, i), "t") for i in range(N_RANDOM)]
    solver = CaseSolver()
    rows = solver.solve_many(scns)
    cache = solver.cache          # the same Optimizers (nothing is warm-started): one NLP build per shape
    # every batch row against its own IPOPT solve; a row the batch left to the IPOPT path is that
    # path's own answer, so only the first REPEAT of them are solved again (the fallback inside
    # solve_many gives what a lone solve gives), the rest are taken as they are
    back = [i for i, r in enumerate(rows) if not r["solver_status"].startswith("batch")][:REPEAT]
    ref = [cache.for_scenario(s).solve(s, case=s.name) if r["solver_status"].startswith("batch") or i in back
           else r for i, (s, r) in enumerate(zip(scns, rows))]
    n_batch, n_inf, worst = 0, 0, 0.0
    for r, q in zip(rows, ref):
        assert r["status"] == q["status"], (r["case"], r["message"], q["message"])
        if q["status"] != "optimal":
            assert r["message"] == q["message"]
            n_inf += r["solver_status"].startswith("batch")
            continue
        rel = abs(r["objective"] - q["objective"]) / max(abs(q["objective"]), 1e-300)
        dx = float(np.max(np.abs(_vars(r) - _vars(q))))
        assert rel <= TOL or dx <= TOL, (r["case"], rel, dx)
        worst = max(worst, min(rel, dx))
        n_batch += r["solver_status"].startswith("batch")
    n_opt = sum(q["status"] == "optimal" for q in ref)
    assert n_opt >= n_opt_min
    assert n_batch >= batch_share * n_opt          # the batch itself certifies most optima
    print(f"{make.__name__}: {n_opt} optimal, {n_batch} by the batch, worst agreement {worst:.2e}; "
          f"{N_RANDOM - n_opt} out of reach, {n_inf} of them found by the batch")


def _csv(path, timing=TIMING):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return sorted(tuple((k, v) for k, v in r.items() if k not in timing) for r in rows)


def test_scan_rows_do_not_depend_on_chunks_or_order(tmp_path):
    """A radius scan's CSV (every column but the wall-clock ones) is identical, character for
    character, for chunk sizes 1, 7 and 100 (12 cases: optimal and out of reach), a shuffled case order and a 2-process pool."""
    study = radius_case(np.random.default_rng(1), 1)
    study["scan"] = {"grid": {"model.epsilon": [0.008, 0.02, 0.04],
                              "target.radius": [1.2, 1.5, 2.0, 2.9]}}
    study["target"]["max_days"] = 1500.0
    cases = expand_cases(study)
    out = {}
    for label, cs, order, kw in [("c1", 1, cases, {}), ("c7", 7, cases, {}), ("c100", 100, cases, {}),
                                 ("shuffled", 7, random.Random(3).sample(cases, len(cases)), {}),
                                 ("pool", 4, cases, {"workers": 2})]:
        run_scan(order, CaseSolver(), tmp_path / label / "s.csv", chunk_size=cs, quiet=True, summary=False, **kw)
        out[label] = _csv(tmp_path / label / "s.csv")
    statuses = {dict(r)["status"] for r in out["c1"]}
    assert statuses == {"optimal", "infeasible"}
    for label in ("c7", "c100", "shuffled", "pool"):
        assert out[label] == out["c1"], label


@pytest.mark.parametrize("method,min_warn", [("second", 20), ("semi", 15), ("semi3", 15)])
def test_batched_domain_checks_are_the_per_case_checks(method, min_warn):
    """batch_validity.domain_columns (one vectorized analytic propagation of all optima) gives the
    per-case Report.validity the same warnings, e_max and eps_local_max: the rows' valid,
    validity and expected_error are the same, exactly, on 200 random optima-like points (semi:
    cases of different slow-step counts in one call, each with its own)."""
    from astral.optimize.batch_validity import domain_columns
    from astral.settings import DEFAULT
    rng = np.random.default_rng(4)
    scns = [validate_mapping(radius_case(rng, i + 1), "t") for i in range(200)]
    # method second: its first-order time flag (eps r^(2-alpha) > 0.02) flags many random points
    opt = OptimizerCache().for_scenario(scns[0], method)
    xs, vals, rows = [], [], []
    for s in scns:
        val, bounds = opt.case_values(s)
        x = np.array([rng.uniform(*bounds["beta0"]), rng.uniform(0.05, 0.6) * bounds["len0"][1]])
        q = opt.values(x, val)
        xs.append(x)
        vals.append(val)
        rows.append({"epsilon": q["eps"], "r_end": 1.5, "miss_numeric": 1e-3})
    q = {k: np.array([opt.values(x, v)[k] for x, v in zip(xs, vals)]) for k in ("f0", "e0", "w0", "eps", "beta0",
                                                                                 "gamma0", "len0")}
    dom = domain_columns(opt, q, DEFAULT)
    n_cov, n_warn = 0, 0
    for x, v, s, r, d in zip(xs, vals, scns, rows, dom):
        a, b = dict(r), dict(r)
        opt.validity(a, x, v, s)
        opt.validity(b, x, v, s, domain=d)
        assert a == b
        n_cov += d is not None
        n_warn += d is not None and bool(d[0])
    assert n_warn >= min_warn    # flagged points (eps_local above the limits) are among them
    assert n_cov >= 150          # the rest (escapes, points off the domain) on the per-case path


def test_the_nlp_solver_is_built_only_for_the_ipopt_path():
    """A shape whose cases the batch certifies never builds its IPOPT solver (about 2 s of a
    semi3 shape's build); a case sent to the IPOPT path builds it and gets the batch's optimum."""
    rng = np.random.default_rng(9)
    scns = [validate_mapping(radius_case(rng, i), "t") for i in range(8)]
    scns = [scns[i] for i in (3, 4, 7)]           # min-time, in reach, certified by the batch (measured)
    solver = CaseSolver()
    rows = solver.solve_many(scns)
    assert all(r["solver_status"].startswith("batch") for r in rows)
    opt = solver.cache.for_scenario(scns[0])
    assert not opt.nlp_built
    q = opt.solve(scns[0], case=scns[0].name)
    assert opt.nlp_built and q["status"] == "optimal"
    assert abs(q["objective"] - rows[0]["objective"]) <= TOL * abs(q["objective"])


def test_the_solver_says_which_cases_it_solves_batched():
    """CaseSolver.batches (the scan's default chunk size follows it): radius cases the batch
    covers say True; a planet target, a refine or a multistart -- solved one case at a time --
    say False, as does the solver with refine on; an unreadable case says True (it fails later,
    as its own row)."""
    rng = np.random.default_rng(3)
    d = radius_case(rng, 1)
    solver = CaseSolver()
    assert solver.batches(d) and solver.batches(validate_mapping(d, "t"))
    assert not CaseSolver(refine=True).batches(d)
    for opt in ({"refine": True}, {"multistart": 3}):
        assert not solver.batches(dict(d, optimize=dict(d["optimize"], **opt)))
    mars = yaml.safe_load((Path(__file__).resolve().parent.parent / "scenarios" / "sep-mars-2030.yaml").read_text())
    mars.pop("scan")
    assert not solver.batches(mars)
    assert solver.batches({"model": "nonsense"})


def test_planet_window_rows_do_not_depend_on_executor_chunks_or_order(tmp_path):
    """The README's Mars window (refine included) on 2030-07-31 and 08-10, the two dates that
    turned infeasible with --workers 2 in issue 12: the same CSV, character for character but
    the wall-clock columns, in-process in one chunk of 2 and on a 2-process pool with chunks of 1 in
    the reverse order (executor, chunking and order changed at once). The in-process run has its
    BLAS pools at one thread, the pool's fresh workers at the machine's default: the refine's
    rows differed so (SLSQP took 40 vs 23 iterations on 07-31) until rows were computed under
    astral.blas.one_thread(); a pytest worker had been left at one thread by a thread race."""
    sc = yaml.safe_load((Path(__file__).resolve().parent.parent / "scenarios" / "sep-mars-2030.yaml").read_text())
    sc["scan"]["departure"] = {"start": "2030-07-31", "stop": "2030-08-10", "step_days": 10}
    cases = expand_cases(sc)
    assert len(cases) == 2
    out = {}
    for label, cs, order, kw in [("inproc", 2, cases, {}), ("pool", 1, cases[::-1], {"workers": 2})]:
        with threadpool_limits(1, user_api="blas") if label == "inproc" else nullcontext():
            run_scan(order, CaseSolver(), tmp_path / label / "w.csv", chunk_size=cs, quiet=True, summary=False,
                     **kw)
        out[label] = {dict(r)["departure"]: dict(r) for r in _csv(tmp_path / label / "w.csv", TIMING + ("refine_ms",))}
    a, b = out["inproc"], out["pool"]
    assert [r["status"] for r in a.values()] == ["optimal", "optimal"]
    assert all(r["valid_refined"] == "True" for r in a.values())
    assert sorted(b) == sorted(a)
    diff = {d: {k: (v, b[d].get(k)) for k, v in a[d].items() if b[d].get(k) != v} for d in a}
    assert diff == {d: {} for d in a}      # {date: {column: (in-process, pool)}} where they differ


def _far_radius_case(rng, i):
    """A radius target out of reach (r_f 2.5-4 AU within 900 days: its grid misses by more than
    claims.CLAIM_VMIN, so its claims want the dense lengths) or, every third case, within it."""
    d = radius_case(rng, 10 * i if i % 3 else 10 * i + 1)
    d["name"] = f"far{i}"
    d["optimize"]["objective"] = "min_time"
    d["optimize"]["bounds"]["angle_deg"] = [-47.3, 61.9]     # a box not symmetric about 0
    return d


@pytest.mark.parametrize("make", [_far_radius_case, orbit_case])
def test_the_batch_grids_are_the_ipopt_paths_grids(make):
    """The grids the batch hands to the IPOPT path (BatchSearch.solve's grids: the initial-guess
    grid, its apsis arrivals, the dense lengths) are Optimizer.grid's, bit for bit, for every case
    the batch leaves -- so the fallback's rows are those of a lone solve (next test)."""
    from astral.optimize import claims
    from astral.optimize import shape_of
    rng = np.random.default_rng(4)
    scns = [validate_mapping(make(rng, i), "t") for i in range(20)]
    cache = OptimizerCache()
    sh = shape_of(scns[1 if make is _far_radius_case else 0])         # an out-of-reach case's
    scns = [s for s in scns if shape_of(s) == sh]
    b, opt = cache.batch(sh), cache.get(sh)
    grids = {}
    b.solve(scns, [s.name for s in scns], cache.settings, grids)
    assert grids                                   # some cases were left to the IPOPT path
    n_dense = 0
    for i, (X, obj, viol, extra, dense) in grids.items():
        val, bounds = opt.case_values(scns[i])
        ex = []
        ref = opt.grid(val, bounds, extra=ex)
        for a, r in zip((X, obj, viol), ref):
            np.testing.assert_array_equal(a, r)
        assert len(extra) == len(ex)
        for e, r in zip(extra, ex):
            for a, q in zip(e, r):
                np.testing.assert_array_equal(a, q)
        want = claims.dense_lengths(sh, val, bounds) if np.min(viol) > claims.CLAIM_VMIN else 0
        assert (dense is None) == (not want)
        if dense is not None:
            n_dense += 1
            assert dense[3] == want
            for a, r in zip(dense[:3], opt.grid(val, bounds, n_len=want)):
                np.testing.assert_array_equal(a, r)
    assert n_dense >= (4 if make is _far_radius_case else 1)


def test_fallback_rows_are_lone_solves():
    """Every row the batch leaves to the IPOPT path (out of reach: the numeric certificate on the
    handed-over grids) equals the row of the same case solved alone, in every column but the
    wall-clock ones."""
    rng = np.random.default_rng(4)
    scns = [validate_mapping(_far_radius_case(rng, i), "t") for i in range(9)]
    solver = CaseSolver()
    rows = solver.solve_many(scns)
    back = [i for i, r in enumerate(rows) if not r["solver_status"].startswith("batch")]
    assert len(back) >= 4 and {rows[i]["status"] for i in back} >= {"infeasible"}
    for i in back:
        alone = OptimizerCache().for_scenario(scns[i]).solve(scns[i], case=scns[i].name)
        assert {k: repr(v) for k, v in rows[i].items() if k not in TIMING} == \
            {k: repr(v) for k, v in alone.items() if k not in TIMING}, scns[i].name     # repr: nan == nan
