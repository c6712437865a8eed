"""`astral validate` checks what the run would refuse: the scan's case count (computed
without building the cases, capped unless --max-cases), grid values per case, and reports
`path: ok (N cases)`."""
import time
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from astral.cli import main
from astral.scan import case_id, expand_cases
from astral.scenario import MAX_CASES, case_count, validate_mapping

ROOT = Path(__file__).resolve().parents[1]


def run(*args):
    return CliRunner().invoke(main, list(args))


def test_bundled_case_counts():
    files = sorted((ROOT / "scenarios").glob("*.yaml"))
    res = run("validate", *map(str, files))
    assert res.exit_code == 0, res.output
    lines = dict(line.split(": ", 1) for line in res.output.splitlines())
    sc = ROOT / "scenarios"
    assert lines[str(sc / "big-study.yaml")] == "ok (576 cases)"
    assert lines[str(sc / "sep-mars-2030.yaml")] == "ok (19 cases)"
    assert lines[str(sc / "trade-alpha-eps.yaml")] == "ok (27 cases)"
    assert lines[str(sc / "thesis-fig8.yaml")] == "ok"


HUGE = """name: huge
model: {alpha: 1.4, epsilon: 0.03}
thrust: {arcs: [{angle_deg: 0, revs: 0.3}, {coast: true, revs: 0.2}]}
departure: {body: earth, date: 2030-07-01}
target: {body: mars, max_days: 900}
optimize: {vary: ["arcs[0].angle_deg", "arcs[0].revs"]}
scan:
  departure: {start: 1900-01-01, stop: 2099-12-31, step_days: 1}
  grid: {model.epsilon: [%s]}
"""


def test_huge_scan_refused_fast_unless_max_cases(tmp_path):
    p = tmp_path / "huge.yaml"
    p.write_text(HUGE % ", ".join(f"{0.001 * (i + 1):.3f}" for i in range(200)))   # 14.6 million cases
    # the bound is on this process's CPU time (the CLI runs in-process), so a loaded machine
    # (CI runs the suite on 2 workers) does not fail it: 3.5 s of wall alone, 7.5 s beside another suite
    t0 = time.process_time()
    res = run("validate", str(p))
    assert time.process_time() - t0 < 5
    assert res.exit_code == 2
    assert f"scan: 14609800 cases (73049 dates x 200 grid points x 1 zip tuples) is more than the limit of " \
           f"{MAX_CASES}; give --max-cases 14609800 to run it" in res.output
    for cmd in (["scan", str(p), "-o", str(tmp_path / "o")], ["optimize", str(p)]):
        out = run(*cmd)
        assert out.exit_code == 2 and out.output == res.output
    t0 = time.process_time()
    ok = run("validate", "--max-cases", "20000000", str(p))
    assert ok.exit_code == 0 and ok.output == f"{p}: ok (14609800 cases)\n", ok.output
    assert time.process_time() - t0 < 10


def test_bad_grid_combination_found_before_running(tmp_path):
    # each value is fine alone; a combination is not (thrust / mass above the Sun's gravity)
    p = tmp_path / "combo.yaml"
    p.write_text("name: combo\nmodel: {alpha: 1.4}\nthrust: {angle_deg: 0}\npropagate: {revs: 1}\n"
                 "spacecraft: {mass_kg: 1000, thrust_n: 0.1, isp_s: 3000}\n"
                 "scan: {grid: {spacecraft.mass_kg: [1000, 100], spacecraft.thrust_n: [0.1, 1.0]}}\n")
    res = run("validate", str(p))
    assert res.exit_code == 2
    assert "spacecraft.thrust_n: thrust/mass is" in res.output
    assert "(in the case spacecraft.mass_kg=100, spacecraft.thrust_n=1.0)" in res.output


@settings(max_examples=25, deadline=2000, derandomize=True, database=None)
@given(sizes=st.lists(st.integers(1, 4), max_size=3), zip_len=st.integers(0, 3), days=st.integers(0, 40),
       step=st.integers(1, 9))
def test_case_count_is_the_expansion_length(sizes, zip_len, days, step):
    keys = ["model.alpha", "model.epsilon", "target.radius"]
    grid = {k: [0.5 + 0.25 * i for i in range(n)] for k, n in zip(keys, sizes)}
    grid = {k: ([v * 0.01 for v in vals] if k == "model.epsilon" else vals) for k, vals in grid.items()}
    scan = {"departure": {"start": "2030-01-01", "stop": f"2030-02-{1 + days % 28:02d}", "step_days": step},
            "grid": grid}
    if zip_len:
        scan["zip"] = {"thrust.angle_deg": [10 * i for i in range(zip_len)]}
    raw = {"name": "n", "model": {"alpha": 1.4, "epsilon": 0.01}, "thrust": {"angle_deg": 0},
           "departure": {"body": "earth", "date": "2030-01-01"}, "target": {"radius": 1.5}, "scan": scan}
    sc = validate_mapping(raw)
    cases = expand_cases(raw)
    assert case_count(sc.model)[0] == len(cases)
    # ids as case_id of each case's own mapping (the expansion builds them from one text per point)
    assert all(c.id == case_id(c.scenario) for c in cases)
    # each case's scenario has its own departure mapping: changing one changes no other case
    scns = [c.scenario for c in cases]
    assert len({id(s["departure"]) for s in scns}) == len(cases)
    scns[0]["departure"]["date"] = "2099-01-01"
    assert all(c.scenario["departure"]["date"] != "2099-01-01" for c in cases)


def test_cap_boundary():
    from astral.scenario.checks import check_scenario
    raw = {"name": "n", "model": {"alpha": 1.4, "epsilon": 0.01}, "thrust": {"angle_deg": 0},
           "target": {"radius": 1.5}, "scan": {"departure": {"start": "1900-01-01", "stop": "2099-12-31",
                                                              "step_days": 1},
                                               "grid": {"target.radius": [1.1, 1.2]}}}
    sc = validate_mapping(raw)
    assert case_count(sc.model)[0] == 146098
    assert check_scenario(sc, max_cases=146098) == 146098
    from astral.scenario import ScenarioError
    with pytest.raises(ScenarioError, match="--max-cases 146098"):
        check_scenario(sc, max_cases=146097)
