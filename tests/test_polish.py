"""The polish pass of planet-target scans (astral.scan.polish): cases worse than a neighbour in
the scan's grid solved again from the neighbours' optima (CaseSolver.solve_seeded, starts read
back from the rows: astral.optimize.seeds.start_of_row)."""
import copy
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
import yaml
from click.testing import CliRunner

from astral.cli import main
from astral.optimize import CaseSolver, options
from astral.optimize.seeds import start_of_row
from astral.scan.polish import MAX_AXES, POLISH_GAIN, POLISH_SEEDS, grid_neighbours, plan, polish, value
from astral.scenario import validate_mapping

ROOT = Path(__file__).resolve().parent.parent
PORKCHOP = ROOT / "scenarios" / "sep-mars-2030-porkchop.yaml"
TIMING = ("solve_ms", "nlp_solve_ms", "refine_ms")


def cases_grid(deps, days):
    return [SimpleNamespace(id=f"{d}/{t}", scanned={"departure": d, "target.days": t}) for d in deps for t in days]


def row(v, status="optimal", body="mars", tried=""):
    return {"status": status, "objective": v, "objective_refined": v, "target_body": body, "polished_from": tried,
            "objective_name": "min_epsilon", "solve_ms": 1.0}


def test_neighbours_are_one_step_along_every_scanned_axis():
    cs = cases_grid(["2030-07-01", "2030-07-03", "2030-07-05"], [500.0, 505.0, 510.0])
    nb = grid_neighbours(cs)
    assert sorted(nb["2030-07-03/505.0"]) == sorted(c.id for c in cs if c.id != "2030-07-03/505.0")
    assert sorted(nb["2030-07-01/500.0"]) == ["2030-07-01/505.0", "2030-07-03/500.0", "2030-07-03/505.0"]
    line = [SimpleNamespace(id=str(i), scanned={"departure": f"2030-07-{i:02d}"}) for i in (1, 11, 21)]
    assert grid_neighbours(line) == {"1": ["11"], "11": ["1", "21"], "21": ["11"]}
    # numbers sort by value, not by their text (9 < 10)
    num = [SimpleNamespace(id=str(t), scanned={"target.days": t}) for t in (10.0, 9.0, 100.0)]
    assert grid_neighbours(num)["10.0"] == ["9.0", "100.0"]
    many = [SimpleNamespace(id=str(i), scanned={f"k{j}": float(i) for j in range(MAX_AXES + 1)}) for i in range(3)]
    assert grid_neighbours(many) == {"0": [], "1": [], "2": []}          # too many axes: no polish


def test_plan_seeds_worse_local_optima_and_unsolved_cells_not_slopes():
    cs = cases_grid(["a", "b", "c"], [1.0, 2.0])
    nb = grid_neighbours(cs)
    rows = {"a/1.0": row(0.030), "a/2.0": row(0.031), "b/1.0": row(0.090),        # 3x its neighbours' median
            "b/2.0": row(0.031 * (1 + POLISH_GAIN) * 0.999),                        # just inside the gain
            "c/1.0": row(math.nan, status="failed"), "c/2.0": row(0.029, body="")}  # not a planet row: no seed
    got = dict(plan(rows, nb))
    assert got["b/1.0"] == ["a/1.0", "a/2.0"][:POLISH_SEEDS]
    assert "b/2.0" not in got and "a/1.0" not in got
    assert got["c/1.0"] == ["b/2.0", "b/1.0"][:POLISH_SEEDS]          # no solution: its solved neighbours
    assert "c/2.0" not in got                     # its own row is not a planet target's
    rows["b/1.0"] = row(0.090, tried="a/1.0 a/2.0")      # tried already (a resumed scan): not again
    assert dict(plan(rows, nb))["b/1.0"] == ["b/2.0"]
    assert value(row(0.5, status="infeasible")) == math.inf
    # a steep slope (25 % a step: every cell has a neighbour better by more than the gain) is no
    # worse local optimum: no inner cell is above its neighbours' median; the top end sees one side
    # of the slope only, and is tried once from it
    line = cases_grid([f"d{i}" for i in range(5)], [1.0])
    slope = {c.id: row(0.02 * 1.25 ** i) for i, c in enumerate(line)}
    assert plan(slope, grid_neighbours(line)) == [("d4/1.0", ["d3/1.0"])]


def test_polish_keeps_the_better_row_and_marks_what_it_tried():
    cs = cases_grid(list("abcdef"), [1.0])
    nb = grid_neighbours(cs)
    rows = {c.id: row(v) for c, v in zip(cs, (0.030, 0.031, 0.300, 0.300, 0.033, 0.034))}
    calls, written = [], []

    def execute(tasks, result):
        calls.append([(cid, [float(s["objective"]) for s in seeds]) for cid, seeds in tasks])
        # d comes down from e; c does not from b (first pass), then does from d's new optimum in the
        # second pass -- the seeds are the rows before each pass, whatever the order of the results
        out = {0.031: 0.5, 0.033: 0.032, 0.032: 0.033}
        for cid, seeds in reversed(tasks):
            result(cid, row(out[float(seeds[0]["objective"])]))

    n = polish(rows, nb, execute, lambda cid, r: dict(r, case=cid), written.append)
    assert n == 2 and calls == [[("c/1.0", [0.031]), ("d/1.0", [0.033])], [("c/1.0", [0.032])]]
    assert rows["d/1.0"]["objective"] == 0.032 and rows["d/1.0"]["case"] == "d/1.0"
    assert rows["d/1.0"]["polished_from"] == "e/1.0"
    assert rows["c/1.0"]["objective"] == 0.033 and rows["c/1.0"]["polished_from"] == "b/1.0 d/1.0"
    assert all(not rows[k]["polished_from"] for k in ("a/1.0", "b/1.0", "e/1.0", "f/1.0"))
    # solve_ms is every solve of the case: its first one's and the pass's (3 of c, 2 of d)
    assert rows["c/1.0"]["solve_ms"] == 3.0 and rows["d/1.0"]["solve_ms"] == 2.0
    assert [w[0]["objective"] for w in written[:2]] == [0.032, 0.300]  # the first pass kept c's old row
    # nothing left to try: a second polish of the same table solves nothing
    assert polish(rows, nb, execute, lambda cid, r: r, written.append) == 0 and len(calls) == 2


@pytest.mark.parametrize("three_d", [False, True])
def test_start_of_row_is_the_optimum_the_row_describes(three_d, porkchop_cell):
    """The decision vector read back from a solved porkchop cell's row (its CSV text) is the
    optimizer's own optimum to the rounding of its degree columns (an ulp or two), planar and in 3-D (the elevations of the thrust and the
    launch, in the orbit frame); a row without a solution gives no start."""
    s = CaseSolver()
    d = porkchop_cell("2030-11-19", 530.0)
    if three_d:
        d["target"]["planar"], d["thrust"]["frame"] = False, "orbit"
    scn = validate_mapping(d, "t")
    r = s(scn)
    assert r["status"] == "optimal"
    opt = s.cache.for_scenario(scn)
    val, _b = opt.case_values(scn)
    assert ("gamma0" in opt.shape.free and "vdec" in opt.shape.free) == three_d
    x = start_of_row(opt.shape, {k: str(v) for k, v in r.items()}, val)
    xo = s.cache.last_optimum[opt.shape]
    # the angles go through degrees in the row: radians(degrees(b)) is b to an ulp or two
    assert np.all(np.abs(x - xo) <= 2.0 * np.finfo(float).eps * np.abs(xo)), (x, xo)
    assert start_of_row(opt.shape, {k: ("nan" if k == "epsilon" else str(v)) for k, v in r.items()}, val) is None


@pytest.fixture(scope="module")
def two_cells(tmp_path_factory):
    """2030-09-07 and 2030-09-24 + 800 days of the Mars porkchop: alone, the 09-07 cell's grid
    starts end on a worse local optimum (eps 0.0837, refined 0.0849, outside the domain) than its
    neighbour's 0.0112 (measured; which cell's path ends worse moves with any change of the model:
    2030-11-19 + 535 d, then 09-07 + 750 d before the tables' fits were weighted)."""
    tmp = tmp_path_factory.mktemp("polish")
    d = yaml.safe_load(PORKCHOP.read_text())
    d["name"] = "two"
    d["scan"] = {"departure": {"start": "2030-09-07", "stop": "2030-09-24", "step_days": 17},
                 "grid": {"target.days": [800]}}
    p = tmp / "two.yaml"
    p.write_text(yaml.safe_dump(d))
    run = lambda out, *a: CliRunner().invoke(main, ["scan", str(p), "-o", str(tmp / out), "-q", *a],
                                             catch_exceptions=False)
    return tmp, run


def test_a_worse_local_optimum_is_solved_from_its_neighbours_optimum(two_cells):
    tmp, run = two_cells
    res = run("raw", "--no-polish")
    assert res.exit_code == 0, res.output
    raw = pd.read_csv(tmp / "raw" / "two.csv").set_index("departure")
    res = run("pol")
    assert res.exit_code == 0 and "1 improved from a neighbour's optimum" in res.output, res.output
    pol = pd.read_csv(tmp / "pol" / "two.csv").set_index("departure")
    bad, good = "2030-09-07", "2030-09-24"
    assert raw.loc[bad, "status"] == "optimal" and raw.loc[bad, "epsilon_refined"] > 0.05   # the worse optimum
    a, b = pol.loc[good], pol.loc[bad]
    assert b.status == "optimal" and b.start == f"neighbour {a.case}" and b.polished_from == a.case
    # the neighbour's family: no longer an outlier by the polish's own rule (within POLISH_GAIN of its
    # neighbour; measured 0.01229 against 0.01119, the map's slope there ~0.002 per 17 days), refined
    # exactly with the time fixed, and inside the analytic domain now
    assert b.epsilon_refined <= (1 + POLISH_GAIN) * a.epsilon_refined, (a.epsilon_refined, b.epsilon_refined)
    assert b.valid_refined and b.miss_numeric_refined < options.REFINE_TOL
    assert abs(b.t_days_refined / 800 - 1) < 1e-8 and b.valid and b.miss_numeric <= b.expected_error
    cols = [c for c in raw.columns if c not in TIMING]
    assert raw.loc[good, cols].astype(str).equals(a[cols].astype(str))        # the better cell is untouched
    # a resume of the polished table solves and tries nothing again
    res = run("pol", "--resume")
    assert res.exit_code == 0 and "0 solved now)" in res.output, res.output
    again = pd.read_csv(tmp / "pol" / "two.csv").set_index("departure")
    keep = [c for c in pol.columns if c not in TIMING]
    assert again[keep].astype(str).equals(pol[keep].astype(str))


def test_polished_rows_do_not_depend_on_the_executor(two_cells):
    tmp, run = two_cells
    if not (tmp / "pol" / "two.csv").exists():
        assert run("pol").exit_code == 0
    res = run("w2", "--workers", "2")
    assert res.exit_code == 0, res.output
    a = pd.read_csv(tmp / "pol" / "two.csv").sort_values("case")
    b = pd.read_csv(tmp / "w2" / "two.csv").sort_values("case")
    keep = [c for c in a.columns if c not in TIMING]
    assert list(a.columns) == list(b.columns)
    assert a[keep].astype(str).reset_index(drop=True).equals(b[keep].astype(str).reset_index(drop=True))


def test_solve_seeded_needs_a_seed_with_a_solution(porkchop_cell):
    s = CaseSolver()
    r = s.solve_seeded(copy.deepcopy(porkchop_cell("2030-11-19", 535.0)), [{"status": "failed", "epsilon": ""}])
    assert r["status"] == "failed" and "no seed gives a start" in r["message"]
