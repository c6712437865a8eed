"""Scan engine: case expansion, ids, executors, atomic streaming CSV, resume, Ctrl-C."""
import csv
import datetime as dt
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest

import scan_worker_dummy as dummy
from astral import scan
from astral.scan import ScanError, case_id, expand_cases, run_scan, write_summary

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def scenario(**scan_section):
    """A small valid-looking scenario with a scan section."""
    return {
        "name": "t",
        "model": {"alpha": 2.0, "epsilon": 0.05},
        "thrust": {"angle_deg": 45},
        "initial": {"elements": {"f": 1.0, "e": 0.1, "omega_deg": 0.0}},
        "propagate": {"revs": 2, "points": 10},
        "target": {"radius": 1.524},
        "scan": scan_section,
    }


DEP = {"start": dt.date(2030, 1, 1), "stop": dt.date(2030, 1, 31), "step_days": 5}
GRID = {"model.alpha": [0, 1.4, 2], "model.epsilon": [0.02, 0.05]}


def read(path):
    """CSV -> list of string dicts (exact text)."""
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def reverse_keys(obj):
    """Same mapping with every level's keys in reverse order."""
    if isinstance(obj, dict):
        return {k: reverse_keys(obj[k]) for k in reversed(list(obj))}
    return obj


# ------------------------------------------------------------------ expansion

def test_departure_dates_inclusive_stop():
    # 1, 6, ..., 31 Jan: the stop is hit exactly and included; with step 7 it is not hit.
    d5 = scan.departure_dates(DEP)
    assert [d.day for d in d5] == [1, 6, 11, 16, 21, 26, 31]
    d7 = scan.departure_dates({**DEP, "step_days": 7, "start": "2030-01-01"})
    assert [d.day for d in d7] == [1, 8, 15, 22, 29]
    assert all(type(d) is dt.date for d in d5 + d7)
    with pytest.raises(ValueError, match="step_days"):
        scan.departure_dates({**DEP, "step_days": 0})
    with pytest.raises(ValueError, match="stop is before start"):
        scan.departure_dates({**DEP, "stop": dt.date(2029, 1, 1)})


def test_expansion_counts_and_scenarios():
    cases = expand_cases(scenario(departure=DEP, grid=GRID))
    assert len(cases) == 7 * 3 * 2
    assert [c.index for c in cases] == list(range(42))
    assert len({c.id for c in cases}) == 42
    # dates innermost, grid outer (first key slowest)
    assert [c.scanned["departure"] for c in cases[:7]] == [d.isoformat() for d in scan.departure_dates(DEP)]
    assert list(cases[0].scanned) == ["departure", "model.alpha", "model.epsilon"]
    assert [(c.scanned["model.alpha"], c.scanned["model.epsilon"]) for c in cases[::7]] == [
        (0, 0.02), (0, 0.05), (1.4, 0.02), (1.4, 0.05), (2, 0.02), (2, 0.05)]
    c = cases[7 * 3 + 2]   # alpha 1.4, eps 0.05, 11 Jan
    assert c.scenario["model"] == {"alpha": 1.4, "epsilon": 0.05}
    assert c.scenario["departure"]["date"] == dt.date(2030, 1, 11)
    assert "scan" not in c.scenario and c.scenario["thrust"] == {"angle_deg": 45}
    assert c.id == case_id(c.scenario)

    zipped = expand_cases(scenario(departure=DEP, grid={"model.epsilon": [0.02, 0.05]},
                                   zip={"model.alpha": [0, 2], "model.r0_au": [1.0, 1.5]}))
    assert len(zipped) == 7 * 2 * 2
    pairs = {(c.scenario["model"]["alpha"], c.scenario["model"]["r0_au"]) for c in zipped}
    assert pairs == {(0, 1.0), (2, 1.5)}
    assert list(zipped[0].scanned) == ["departure", "model.epsilon", "model.alpha", "model.r0_au"]

    assert len(expand_cases(scenario())) == 1            # no scan: the scenario itself
    assert len(expand_cases(scenario(grid=GRID))) == 6   # no dates
    with pytest.raises(ValueError, match="same length"):
        expand_cases(scenario(zip={"model.alpha": [0, 2], "model.r0_au": [1.0]}))
    with pytest.raises(ValueError, match="identical"):
        expand_cases(scenario(grid={"model.alpha": [1, 1.0]}))


def test_dotted_keys_exclusive_and_list_index():
    sc = scenario(grid={"model.epsilon": [0.01], "thrust.arcs.1.angle_deg": [5]})
    sc["model"] = {"alpha": 2.0, "accel_mm_s2": 0.1}
    sc["thrust"] = {"arcs": [{"angle_deg": 20, "revs": 1}, {"angle_deg": -10, "revs": 1}]}
    (c,) = expand_cases(sc)
    assert c.scenario["model"] == {"alpha": 2.0, "epsilon": 0.01}   # accel_mm_s2 removed
    assert c.scenario["thrust"]["arcs"][1] == {"angle_deg": 5, "revs": 1}
    assert sc["thrust"]["arcs"][1]["angle_deg"] == -10                # input untouched


def test_ids_stable_across_runs_orderings_and_types():
    sc = scenario(departure=DEP, grid=GRID)
    ids = {tuple(sorted(c.scanned.items())): c.id for c in expand_cases(sc)}
    # another interpreter, other hash seed, keys in reverse order at every level
    code = textwrap.dedent(f"""
        import datetime, json
        from astral.scan import expand_cases
        sc = {reverse_keys(sc)!r}
        print(json.dumps([[sorted(c.scanned.items()), c.id] for c in expand_cases(sc)]))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONHASHSEED": "12345"}, cwd=ROOT).stdout
    other = {tuple(tuple(kv) for kv in k): v for k, v in json.loads(out)}
    assert other == ids
    # 2 vs 2.0, a date vs its ISO string, another name/description: same ids
    sc2 = scenario(departure={**DEP, "start": "2030-01-01", "stop": "2030-01-31"},
                   grid={"model.alpha": [0.0, 1.4, 2.0], "model.epsilon": [0.02, 0.05]})
    sc2["name"], sc2["description"] = "other", "words"
    sc2["propagate"]["revs"] = 2.0
    assert {c.id for c in expand_cases(sc2)} == set(ids.values())
    # any other value -> every id changes
    for path, value in [(("initial", "elements", "e"), 0.1000000001), (("thrust", "angle_deg"), 44),
                        (("target", "radius"), 1.5)]:
        sc3 = json.loads(json.dumps(sc, default=str))
        node = sc3
        for p in path[:-1]:
            node = node[p]
        node[path[-1]] = value
        assert not {c.id for c in expand_cases(sc3)} & set(ids.values()), path


# ------------------------------------------------------------------ running

def expected_row(c):
    """What solve_fast gives for a case (the dummy's formula)."""
    m = c.scenario["model"]
    return dummy.objective(m["alpha"], m["epsilon"], c.scenario["departure"]["date"])


def test_in_process_rows_columns_and_summary(tmp_path):
    cases = expand_cases(scenario(departure=DEP, grid=GRID))
    out = tmp_path / "t.csv"
    s = run_scan(cases, dummy.solve_flaky, out, quiet=True)
    assert not s.interrupted and s.total == s.solved == 42 and s.skipped == 0
    hdr = next(csv.reader(open(out)))
    # scanned keys, arrival, all the contract's columns (those this solver does not give are
    # empty), the solver's extras, message
    assert hdr == ["departure", "model.alpha", "model.epsilon", "arrival", *scan.RESULT_COLUMNS,
                   "iters", "message"]
    df = pd.read_csv(out, dtype={"case": str})
    assert len(df) == 42 and df["case"].is_unique and set(df["case"]) == {c.id for c in cases}
    # the failing case is a row and the others went on
    failed = df[df["status"] == "failed"]
    assert len(failed) == 2 and set(failed["departure"]) == {"2030-01-06"}   # alpha 1.4, both eps
    assert set(failed["message"]) == { "ValueError: dummy failure with a second line, and a comma"}
    assert s.counts == {"failed": 2, "infeasible": 7, "optimal": 33}
    # objective written exactly (repr round-trip)
    by_id = {c.id: c for c in cases}
    ok = df[df["status"] == "optimal"]
    assert all(o == expected_row(by_id[i]) for i, o in zip(ok["case"], ok["objective"]))
    # best = lowest objective among 'optimal' (alpha 1.4 closest to 1, eps 0.02, 1 Jan)
    best = min((c for c in cases if c.scanned["model.alpha"] != 0 or c.scanned["model.epsilon"] < 0.04),
               key=expected_row)
    assert s.best["case"] == best.id
    js = json.loads(Path(s.summary_json).read_text())
    assert js["best"]["case"] == best.id and js["counts"] == s.counts and js["rows"] == 42
    assert write_summary(out)["best"]["objective"] == expected_row(best)
    assert not (tmp_path / ".t.csv.parts").exists() or not list((tmp_path / ".t.csv.parts").iterdir())


def test_missing_values_are_empty_cells_and_contract_columns_always_present(tmp_path):
    import numpy as np
    cases = expand_cases(scenario(departure=DEP, grid={"model.alpha": [2]}))[:4]
    tricky = [0.1 + 0.2, np.float64(1) / 3, 1e-300, -2.5e17]

    def solve(sc):
        i = [c.scenario for c in cases].index(sc)
        return {"status": "optimal" if i else "infeasible", "objective": tricky[i],
                "t_days": [float("nan"), np.float64("nan"), None, 7.0][i], "zeta": np.nan}

    out = tmp_path / "m.csv"
    run_scan(cases, solve, out, quiet=True)
    rows = read(out)
    # NaN (float or numpy) and None are empty cells, like an `astral optimize` table; never "nan"
    assert [r["t_days"] for r in rows] == ["", "", "", "7.0"] and {r["zeta"] for r in rows} == {""}
    assert "nan" not in out.read_text().lower()
    df = pd.read_csv(out, dtype={"case": str})
    assert df["t_days"].isna().tolist() == [True, True, True, False] and df["zeta"].isna().all()
    # finite floats still round-trip exactly (repr), through the text and through pandas
    assert [float(r["objective"]) for r in rows] == [float(x) for x in tricky]
    assert df["objective"].tolist() == [float(x) for x in tricky]

    # every case fails: still the scanned columns, then every contract column in order, message
    def boom(sc):
        raise RuntimeError("no")

    run_scan(cases, boom, tmp_path / "f.csv", quiet=True)
    hdr = next(csv.reader(open(tmp_path / "f.csv")))
    assert hdr == ["departure", "model.alpha", *scan.RESULT_COLUMNS, "message"]
    f = read(tmp_path / "f.csv")
    assert {r["status"] for r in f} == {"failed"} and {r["objective"] for r in f} == {""}
    # and a table without any scanned column (one case, no scan section)
    run_scan(expand_cases(scenario()), boom, tmp_path / "g.csv", quiet=True)
    assert next(csv.reader(open(tmp_path / "g.csv"))) == [*scan.RESULT_COLUMNS, "message"]


def test_solve_many_matches_per_case(tmp_path):
    cases = expand_cases(scenario(departure=DEP, grid=GRID))
    run_scan(cases, dummy.solve_flaky, tmp_path / "a.csv", quiet=True)
    dummy.Batched.calls = 0
    run_scan(cases, dummy.Batched(), tmp_path / "b.csv", quiet=True, chunk_size=7)
    assert dummy.Batched.calls == 6            # one call per chunk of 7
    drop = ["solve_ms"]
    a = pd.read_csv(tmp_path / "a.csv", dtype={"case": str}).drop(columns=drop)
    b = pd.read_csv(tmp_path / "b.csv", dtype={"case": str}).drop(columns=drop)
    pd.testing.assert_frame_equal(a, b)


def test_default_chunks_of_one_when_no_case_is_batched(tmp_path):
    """A solver that says none of the scan's cases gains from sharing a call (CaseSolver.batches:
    planet targets, refine, multistart) gets one case per chunk by default -- long cases then
    spread over the workers -- and the same rows; an explicit --chunk-size still rules."""
    cases = expand_cases(scenario(departure=DEP, grid=GRID))
    run_scan(cases, dummy.Batched(), tmp_path / "a.csv", quiet=True)
    dummy.Unbatched.calls = 0
    run_scan(cases, dummy.Unbatched(), tmp_path / "b.csv", quiet=True)
    assert dummy.Unbatched.calls == 0          # chunks of one: solved one by one, never solve_many
    run_scan(cases, dummy.Unbatched(), tmp_path / "c.csv", quiet=True, chunk_size=7)
    assert dummy.Unbatched.calls == 6
    assert scan.default_chunk_size(42, 2, batched=False) == 1 and scan.default_chunk_size(42, None) == 42
    # batched: in-process one chunk up to CHUNK_MAX; with workers a multiple of their count, >= 2 each
    assert scan.default_chunk_size(10_000, None) == 2000 and scan.default_chunk_size(10_000, 2) == 1667
    for n, w in [(10_000, 2), (10_000, 5), (1000, 2), (42, 3), (7, 2)]:
        k = -(-n // scan.default_chunk_size(n, w))
        assert k % w == 0 or scan.default_chunk_size(n, w) == 1, (n, w, k)
    drop = ["solve_ms"]
    a = pd.read_csv(tmp_path / "a.csv", dtype={"case": str}).drop(columns=drop)
    for name in ("b.csv", "c.csv"):
        pd.testing.assert_frame_equal(a, pd.read_csv(tmp_path / name, dtype={"case": str}).drop(columns=drop))


def _sorted_rows(path):
    return sorted(({k: v for k, v in r.items() if k != "solve_ms"} for r in read(path)),
                  key=lambda r: r["case"])


def test_executors_give_the_same_rows(tmp_path):
    cases = expand_cases(scenario(departure=DEP, grid=GRID))
    run_scan(cases, dummy.solve_flaky, tmp_path / "inline.csv", quiet=True)
    run_scan(cases, dummy.solve_flaky, tmp_path / "pool.csv", workers=2, quiet=True)
    run_scan(cases, dummy.solve_flaky, tmp_path / "dask.csv", scheduler="local", quiet=True)
    ref = _sorted_rows(tmp_path / "inline.csv")
    assert len(ref) == 42
    assert _sorted_rows(tmp_path / "pool.csv") == ref
    assert _sorted_rows(tmp_path / "dask.csv") == ref


def test_pool_workers_are_gone_when_the_scan_returns(tmp_path):
    """The pool's idle workers are terminated at the end, not waited for while they tear their
    interpreters down: workers whose exit takes 60 s (solve_slow_exit) do not hold the scan, which
    returns with every row written and no child process left."""
    import multiprocessing
    cases = expand_cases(scenario(departure=DEP, grid=GRID))
    before = set(multiprocessing.active_children())        # (another test's, in the same process)
    t0 = time.monotonic()
    run_scan(cases, dummy.solve_slow_exit, tmp_path / "pool.csv", workers=2, quiet=True)
    assert time.monotonic() - t0 < 45.0
    assert len(read(tmp_path / "pool.csv")) == 42
    assert set(multiprocessing.active_children()) <= before


def test_local_cluster_workers_exit_without_tearing_down(tmp_path, monkeypatch):
    """At the end of a scan astral's own LocalCluster's workers exit at once (dask_plugin.FastExit),
    not tearing their interpreters down (CasADi's and LLVM's objects: 0.4-1.5 s): no worker's atexit
    hook runs (solve_teardown_marker), and every row is in. (The nanny waited ~4 s for a worker whose
    teardown takes 60 s before, then killed it; with the plugin the same scan took 2.3 s against
    6.3 s, measured.) The pool's workers are terminated instead
    (test_pool_workers_are_gone_when_the_scan_returns): one that has already taken the pool's exit
    sentinel may begin a normal exit first, so there a quick atexit hook can still run."""
    marks = tmp_path / "marks"
    marks.mkdir()
    monkeypatch.setenv("SCAN_DUMMY_MARKER_DIR", str(marks))
    monkeypatch.delenv("SCAN_DUMMY_MARKED", raising=False)
    cases = expand_cases(scenario(departure=DEP, grid=GRID))
    run_scan(cases, dummy.solve_teardown_marker, tmp_path / "t.csv", quiet=True, scheduler="local")
    assert len(read(tmp_path / "t.csv")) == 42
    time.sleep(0.5)                          # (a teardown still running would have written by now)
    assert not list(marks.iterdir())


def test_local_cluster_close_keeps_dask_chatter_off_stderr(tmp_path, monkeypatch):
    """A worker that exits at once (FastExit) while the scheduler still sends it a message makes
    the scheduler log "Batched Comm Closed" at INFO with a CommClosedError traceback: it reached
    the scan's stderr after its summary in 1 of 6 CLI runs (400 radius cases, --scheduler local).
    The race is emulated by logging that record while the cluster closes: it is held back, an
    ERROR record still gets through, and the logger's level is restored afterwards."""
    import logging

    import distributed
    seen = []

    class Catch(logging.Handler):
        def emit(self, record):
            seen.append((record.levelno, record.getMessage()))

    log = logging.getLogger("distributed")
    level = log.level
    handler = Catch(logging.DEBUG)
    log.addHandler(handler)
    close = distributed.LocalCluster.close

    def noisy_close(self, *a, **kw):
        logging.getLogger("distributed.batched").info("Batched Comm Closed (emulated)")
        logging.getLogger("distributed.batched").error("a real error (emulated)")
        return close(self, *a, **kw)

    monkeypatch.setattr(distributed.LocalCluster, "close", noisy_close)
    try:
        cases = expand_cases(scenario(departure=DEP, grid={"model.alpha": [2]}))
        run_scan(cases, dummy.solve_env, tmp_path / "q.csv", quiet=True, scheduler="local", chunk_size=2)
    finally:
        log.removeHandler(handler)
    assert len(read(tmp_path / "q.csv")) == 7
    msgs = [m for _lv, m in seen]
    assert "a real error (emulated)" in msgs
    assert "Batched Comm Closed (emulated)" not in msgs
    assert log.level == level


@pytest.mark.parametrize("executor", [{"workers": 2}, {"scheduler": "local"}])
def test_a_worker_keeps_its_solver_for_all_its_chunks(tmp_path, executor):
    """The pool and the LocalCluster give every worker one copy of the solver for all the chunks
    it runs (its caches -- one NLP build per shape -- are not rebuilt per chunk): per pool worker
    process, the copy's count of solved cases runs 1, 2, ..., over its 21 chunks of 2 cases. (Dask
    may deserialize the scattered solver once more on a worker under load -- seen once in CI, a
    count of 9 twice -- so there the test asks that copies serve several chunks: a count above 2.)"""
    cases = expand_cases(scenario(departure=DEP, grid=GRID))
    run_scan(cases, dummy.CountingSolver(), tmp_path / "c.csv", quiet=True, chunk_size=2, **executor)
    rows = read(tmp_path / "c.csv")
    assert len(rows) == 42
    by_pid = {}
    for r in rows:
        by_pid.setdefault(r["pid"], []).append(int(r["solved_by_copy"]))
    assert 1 <= len(by_pid) <= 2
    assert max(max(c) for c in by_pid.values()) > 2          # a copy served more than one chunk
    if "workers" in executor:
        for counts in by_pid.values():
            assert sorted(counts) == list(range(1, len(counts) + 1))


def test_local_cluster_workers_do_not_trim_malloc(tmp_path, monkeypatch):
    """LocalCluster workers start without Dask's MALLOC_TRIM_THRESHOLD_=65536 (the model's numpy
    temporaries cost 17-24 % more with it, measured), keeping Dask's one BLAS thread."""
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    cases = expand_cases(scenario(departure=DEP, grid={"model.alpha": [2]}))
    run_scan(cases, dummy.solve_env, tmp_path / "e.csv", quiet=True, scheduler="local", chunk_size=2)
    rows = read(tmp_path / "e.csv")
    assert rows and all(r["malloc_trim"] == "" and r["omp"] == "1" for r in rows)


def test_existing_output_refused_force_and_lock(tmp_path):
    cases = expand_cases(scenario(departure=DEP, grid={"model.alpha": [2]}))
    out = tmp_path / "t.csv"
    run_scan(cases, dummy.solve_fast, out, quiet=True)
    before = out.read_bytes()
    with pytest.raises(ScanError, match="--resume"):
        run_scan(cases, dummy.solve_fast, out, quiet=True)
    assert out.read_bytes() == before
    s = run_scan(cases[:3], dummy.solve_fast, out, quiet=True, force=True)
    assert s.solved == 3 and len(read(out)) == 3
    # resume of a complete scan does nothing
    s = run_scan(cases[:3], dummy.solve_fast, out, quiet=True, resume=True)
    assert s.solved == 0 and s.skipped == 3
    # another scan holding the lock
    st = scan.ResultStore(out, [])
    st.lock()
    try:
        with pytest.raises(ScanError, match="another scan"):
            run_scan(cases, dummy.solve_fast, out, quiet=True, resume=True)
    finally:
        st.unlock()


def test_resume_refuses_rows_of_another_scenario(tmp_path):
    # r1 and r2 share the name (so the output path) but not the target and eps: no case in
    # common. Resuming r2 into r1's table must refuse, say how many rows are foreign and
    # the ways out, and leave the CSV and a leftover part file byte for byte as they were.
    r1 = expand_cases(scenario(departure=DEP, grid={"model.alpha": [2]}))
    sc2 = scenario(departure=DEP, grid={"model.alpha": [2], "model.epsilon": [0.03]})
    sc2["target"] = {"radius": 1.3}
    r2 = expand_cases(sc2)
    assert not {c.id for c in r1} & {c.id for c in r2}
    out = tmp_path / "t.csv"
    run_scan(r1[:5], dummy.solve_fast, out, quiet=True)
    parts = tmp_path / ".t.csv.parts"
    parts.mkdir(exist_ok=True)
    run_scan(r1[5:6], dummy.solve_fast, tmp_path / "u.csv", quiet=True)
    (parts / "part-1.csv").write_text((tmp_path / "u.csv").read_text())   # one unfolded row
    before = out.read_bytes(), (parts / "part-1.csv").read_bytes()
    with pytest.raises(ScanError) as exc:
        run_scan(r2, dummy.solve_fast, out, quiet=True, resume=True)
    msg = str(exc.value)
    assert "6 row(s)" in msg and "--force" in msg and "-o" in msg
    assert (out.read_bytes(), (parts / "part-1.csv").read_bytes()) == before
    # once r1 is complete its 7 rows are all foreign to r2
    run_scan(r1, dummy.solve_fast, out, quiet=True, resume=True)
    with pytest.raises(ScanError, match="7 row"):
        run_scan(r2, dummy.solve_fast, out, quiet=True, resume=True)
    # a superset of the file's cases is an ordinary resume; --force replaces the table
    s = run_scan(r1 + r2, dummy.solve_fast, out, quiet=True, resume=True)
    assert (s.skipped, s.solved) == (7, 7)
    s = run_scan(r2, dummy.solve_fast, out, quiet=True, force=True)
    assert s.solved == 7 and {r["case"] for r in read(out)} == {c.id for c in r2}


def test_keyboard_interrupt_keeps_rows_and_resume_finishes(tmp_path, capsys):
    cases = expand_cases(scenario(departure=DEP, grid={"model.alpha": [1.4, 2]}))
    out = tmp_path / "t.csv"
    s = run_scan(cases, dummy.solve_interrupt, out, quiet=True, chunk_size=2)
    # dates 1, 6, 11 of the first grid point are done before Ctrl-C on 16 Jan
    assert s.interrupted and s.done == 3
    assert "3 of 14 cases done" in s.message and "--resume" in s.message
    assert capsys.readouterr().err == ""          # the library prints nothing: the CLI prints the message once
    assert [r["departure"] for r in read(out)] == ["2030-01-01", "2030-01-06", "2030-01-11"]
    s = run_scan(cases, dummy.solve_fast, out, quiet=True, resume=True)
    assert (s.skipped, s.solved, s.interrupted) == (3, 11, False)
    rows = read(out)
    assert sorted(r["case"] for r in rows) == sorted(c.id for c in cases)


def test_leftover_parts_are_folded_without_duplicates(tmp_path):
    # a kill between the CSV rename and the deletion of the folded parts leaves
    # parts whose rows are already in the CSV; plus one unfolded part
    cases = expand_cases(scenario(departure=DEP, grid={"model.alpha": [2]}))
    out = tmp_path / "t.csv"
    run_scan(cases[:4], dummy.solve_fast, out, quiet=True)
    parts = tmp_path / ".t.csv.parts"
    parts.mkdir(exist_ok=True)
    text = out.read_text().splitlines()
    (parts / "part-1.csv").write_text("\n".join(text[:3]) + "\n")          # duplicates
    run_scan(cases[4:5], dummy.solve_fast, tmp_path / "u.csv", quiet=True)
    (parts / "part-2.csv").write_text((tmp_path / "u.csv").read_text())     # not folded yet
    assert {r["case"] for r in scan.read_rows(out)} == {c.id for c in cases[:5]}
    s = run_scan(cases, dummy.solve_fast, out, quiet=True, resume=True)
    assert (s.skipped, s.solved) == (5, 2)
    df = pd.read_csv(out, dtype={"case": str})
    assert len(df) == 7 and df["case"].is_unique and not list(parts.glob("part-*.csv"))


def test_retry_failed(tmp_path):
    cases = expand_cases(scenario(departure=DEP, grid=GRID))
    out = tmp_path / "t.csv"
    run_scan(cases, dummy.solve_flaky, out, quiet=True)
    s = run_scan(cases, dummy.solve_fast, out, quiet=True, resume=True, retry_failed=True)
    assert s.solved == 2   # the two failed rows
    df = pd.read_csv(out, dtype={"case": str})
    assert len(df) == 42 and df["case"].is_unique and "failed" not in set(df["status"])


KILL_SCRIPT = """
import datetime
import sys
sys.path.insert(0, {here!r})
import scan_worker_dummy as dummy
from astral.scan import expand_cases, run_scan
sc = {sc!r}
s = run_scan(expand_cases(sc), dummy.solve_slow, {out!r}, quiet=True, resume=True, chunk_size=3,
             workers={workers!r})
print(s.message, file=sys.stderr)
"""


@pytest.mark.parametrize("workers", [None, 2])
def test_sigkill_then_resume(tmp_path, workers):
    # 31 dates x 4 = 124 cases, 0.05 s each: 3-6 s to the end, so the kills (after 4 and 20 rows,
    # polled every 10 ms) land mid-way on a loaded machine too
    sc = scenario(departure={**DEP, "step_days": 1}, grid={"model.alpha": [1.4, 1.7, 2, 2.3]})
    cases = expand_cases(sc)
    out = tmp_path / "k.csv"
    code = KILL_SCRIPT.format(here=str(HERE), sc=sc, out=str(out), workers=workers)
    env = {**os.environ, "SCAN_DUMMY_SLEEP": "0.05"}
    counts = []
    for kill_after in (4, 20):        # rows seen on disk before the kill
        p = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, env=env, start_new_session=True)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 30:
            n = len(scan.read_rows(out)) if (out.exists() or (tmp_path / ".k.csv.parts").exists()) else 0
            if n >= kill_after or p.poll() is not None:
                break
            time.sleep(0.01)
        os.killpg(p.pid, signal.SIGKILL)   # the whole group: pool workers too
        p.wait()
        # the CSV as the kill left it: complete rows only, unique ids, all ours
        if out.exists():
            df = pd.read_csv(out, dtype={"case": str})
            assert df["case"].is_unique and set(df["case"]) <= {c.id for c in cases}
            assert df["status"].eq("optimal").all() and df["objective"].notna().all()
        counts.append(len(scan.read_rows(out)))
    assert 0 < counts[0] <= counts[1] < len(cases), counts   # really killed mid-way
    s = run_scan(cases, dummy.solve_fast, out, quiet=True, resume=True)
    assert s.skipped == counts[1] and s.solved == len(cases) - counts[1]
    df = pd.read_csv(out, dtype={"case": str})
    assert len(df) == len(cases) and df["case"].is_unique
    assert set(df["case"]) == {c.id for c in cases}
    assert out.read_bytes().endswith(b"\n") and df["status"].eq("optimal").all()


def test_ctrl_c_with_process_pool(tmp_path):
    # a terminal Ctrl-C sends SIGINT to the whole process group: workers ignore it,
    # the parent stops submitting, keeps finished rows, exits 0 with the message. 124 cases at
    # 0.25 s on 2 workers take 15 s, the interrupt comes after 6 rows, about 1 s in (at 0.08 s
    # per case, 5 s, a full suite run with -n 2 on a loaded machine once ended "scan complete:
    # 124 of 124" before the interrupt; with 62 cases, 2.5 s, once too)
    sc = scenario(departure={**DEP, "step_days": 1}, grid={"model.alpha": [1.4, 1.7, 2, 2.3]})
    cases = expand_cases(sc)
    out = tmp_path / "k.csv"
    code = KILL_SCRIPT.format(here=str(HERE), sc=sc, out=str(out), workers=2) + "print('DONE', flush=True)\n"
    p = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, start_new_session=True, text=True,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         env={**os.environ, "SCAN_DUMMY_SLEEP": "0.25"})   # margin on a loaded machine
    t0 = time.monotonic()
    while time.monotonic() - t0 < 30 and len(scan.read_rows(out)) < 6 and p.poll() is None:
        time.sleep(0.01)
    os.killpg(p.pid, signal.SIGINT)
    stdout, stderr = p.communicate(timeout=30)
    assert p.returncode == 0 and "DONE" in stdout, stderr
    assert "scan interrupted:" in stderr and "--resume" in stderr, stderr
    df = pd.read_csv(out, dtype={"case": str})
    assert 6 <= len(df) < len(cases) and df["case"].is_unique, (len(df), stderr)
    assert f"{len(df)} of {len(cases)} cases done" in stderr, stderr


def test_bad_solver_rows_are_failed_not_silent(tmp_path):
    cases = expand_cases(scenario(departure=DEP, grid={"model.alpha": [2]}))[:3]

    def no_status(sc):
        return {"objective": 1.0}

    def not_a_row(sc):
        return 42

    run_scan(cases, no_status, tmp_path / "a.csv", quiet=True)
    run_scan(cases, not_a_row, tmp_path / "b.csv", quiet=True)
    a, b = read(tmp_path / "a.csv"), read(tmp_path / "b.csv")
    assert {r["status"] for r in a + b} == {"failed"}
    assert {r["message"] for r in a} == {"solver returned no status"}
    assert {r["message"] for r in b} == {"TypeError: solver returned int, not a mapping"}
    ok = run_scan(cases, dummy.solve_fast, tmp_path / "c.csv", quiet=True, parquet=True)
    assert next(csv.reader(open(tmp_path / "c.csv")))[-1] == "message"   # always present
    js = json.loads(Path(ok.summary_json).read_text())
    assert js["counts"] == {"optimal": 3}
    pq = write_summary(tmp_path / "c.csv", parquet=True)["parquet"]
    import importlib.util
    if any(importlib.util.find_spec(m) for m in ("pyarrow", "fastparquet")):
        assert len(pd.read_parquet(pq)) == 3
    else:   # no Parquet engine installed: the summary says why
        assert pq.startswith("not written") and not (tmp_path / "c.parquet").exists()


def test_interrupt_swallowed_by_the_solver_stops_the_scan(tmp_path):
    """CasADi swallows a KeyboardInterrupt raised inside an IPOPT callback and returns a failed
    solve; the engine still stops at that first press and the interrupted case is not a row."""
    cases = expand_cases(scenario(departure={**DEP, "step_days": 1}, grid={"model.alpha": [2]}))
    out = tmp_path / "s.csv"
    s = run_scan(cases, dummy.solve_swallowing_interrupt, out, quiet=True, chunk_size=4)
    assert s.interrupted and "interrupted" in s.message
    rows = read(out)
    dates = sorted(r["departure"] for r in rows)
    assert dates == [f"2030-01-{d:02d}" for d in range(1, 10)], dates    # 2030-01-10 not written
    assert {r["status"] for r in rows} == {"optimal"}


def test_dead_pool_worker_is_survived(tmp_path):
    """A pool worker killed mid-scan (SIGKILL, as the OOM killer does): its chunk is retried on a
    fresh pool, the scan ends normally with every case present; a case that kills its worker every
    time becomes a failed row saying so, after bounded retries."""
    cases = expand_cases(scenario(departure={**DEP, "stop": dt.date(2030, 1, 24), "step_days": 1},
                                  grid={"model.alpha": [2]}))
    marker = tmp_path / "killed-once"
    env = {"SCAN_DUMMY_KILL_ONCE": str(marker), "SCAN_DUMMY_KILL_ALWAYS": "2030-01-20"}
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        out = tmp_path / "w.csv"
        s = run_scan(cases, dummy.solve_killing_worker, out, quiet=True, workers=2, chunk_size=3)
    finally:
        for k, v in old.items():
            os.environ.pop(k) if v is None else os.environ.__setitem__(k, v)
    assert marker.exists()                           # a worker really was killed once
    assert not s.interrupted and s.done == len(cases)
    rows = {(r["departure"], r["model.alpha"]): r for r in read(out)}
    assert len(rows) == len(cases)
    dead = [r for r in rows.values() if r["status"] == "failed"]
    assert {r["departure"] for r in dead} == {"2030-01-20"} and len(dead) == 1
    assert all("worker process died 2 times while solving this case alone" in r["message"] for r in dead), dead
    assert all(r["status"] == "optimal" for r in rows.values() if r["departure"] != "2030-01-20")


def test_sigkill_of_a_pool_scan_leaves_no_process(tmp_path):
    """kill -9 of a --workers scan: the pool workers die with it (PR_SET_PDEATHSIG), no orphans."""
    psutil = pytest.importorskip("psutil")
    sc = scenario(departure={**DEP, "step_days": 1}, grid={"model.alpha": [1.4, 2]})
    out = tmp_path / "o.csv"
    code = KILL_SCRIPT.format(here=str(HERE), sc=sc, out=str(out), workers=2)
    p = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, start_new_session=True,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         env={**os.environ, "SCAN_DUMMY_SLEEP": "0.2"})
    parent = psutil.Process(p.pid)
    t0 = time.monotonic()
    kids = []
    while time.monotonic() - t0 < 60 and p.poll() is None:
        kids = parent.children(recursive=True)
        if len(kids) >= 2 and len(scan.read_rows(out)) >= 1:
            break
        time.sleep(0.05)
    assert len(kids) >= 2, "the pool never started"
    os.kill(p.pid, signal.SIGKILL)                     # the parent only, not its process group
    p.wait()
    _gone, alive = psutil.wait_procs(kids, timeout=10)
    assert not alive, [(k.pid, k.cmdline()[:3]) for k in alive]


def test_result_rows_are_kept_as_csv_records_and_read_back_the_same():
    """scan.store.Rows (the store's compact table): rows of different columns, with commas,
    quotes, line breaks and empty cells, read back as their cells, and each record under a
    header is the line tables.csv_text writes for it."""
    from astral.scan.store import Rows
    from astral.tables import cell, csv_text
    rows = [{"case": "a", "status": "optimal", "message": 'say "hi", then\nstop', "t_days": "1.5"},
            {"case": "b", "status": "failed", "message": "", "t_days": ""},
            {"case": "c", "status": "optimal", "x": "1,2", "t_days": None}]
    st = Rows()
    for r in rows:
        st[r["case"]] = r
    st["b"] = dict(rows[1], status="infeasible")                  # a newer row replaces, keeps its place
    assert list(st) == ["a", "b", "c"] and len(st) == 3 and "c" in st and "z" not in st
    want = [r if r["case"] != "b" else dict(r, status="infeasible") for r in rows]
    for r in want:
        assert st[r["case"]] == {k: cell(v) for k, v in r.items()}
    header = ("case", "status", "t_days", "x", "message")
    text = csv_text(want, list(header))
    assert text.splitlines(keepends=True)[1:] == [st.record(c, header) for c in ("a", "b", "c")]
    assert st.record("b", tuple(rows[1])) == csv_text([want[1]], list(rows[1])).splitlines(keepends=True)[1]


def test_the_store_holds_an_index_not_the_table(tmp_path):
    """ResultStore keeps a small index and at most max_pending unfolded rows in memory, never
    the table: 4000 rows of 75 columns (1.43 KB each on disk) arriving in shuffled chunks of
    100. Measured (tracemalloc): 111-123 B per row held after the scan; peak 0.57 of the file
    here, 5.5 MB at 20 000 rows (0.19 of the file: it does not grow with the table). The store
    before this change held 1645 B per row and peaked at 91.5 MB at 20 000 rows (3.2x the file:
    the fold's whole text). Bounds: held < 250 B per row, peak < the file's size. The CSV is
    the rows in case order, every row once, as tables.csv_text writes them; a resume with a
    newer row for some cases replaces them in place."""
    import gc
    import random
    import tracemalloc
    from astral.tables import RESULT_COLUMNS, csv_text
    n = 4000
    cols = scan.order_columns(list(RESULT_COLUMNS) + [f"x{i}" for i in range(74 - len(RESULT_COLUMNS))] + ["message"])
    ids = [f"{i:016x}" for i in range(n)]
    order = {c: i for i, c in enumerate(ids)}
    rnd = random.Random(0)
    shuffled = list(range(n))
    rnd.shuffle(shuffled)
    status = {}

    def row(i, st=None):                 # the same row from i every time: nothing kept by the test
        st = status.get(i, "optimal") if st is None else st
        return {c: (ids[i] if c == "case" else st if c == "status" else repr((i * 7919 + j * 104729) % 1000003 / 7.0))
                for j, c in enumerate(cols)}
    out = tmp_path / "t.csv"
    gc.collect()
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        st = scan.ResultStore(out, [], order, max_pending=500)
        st.lock()
        st.load()
        for k in range(0, n, 100):
            st.add([row(i) for i in shuffled[k:k + 100]])
        st.fold(force=True)
        st.unlock()
        gc.collect()
        held, peak = (m - base for m in tracemalloc.get_traced_memory())
    finally:
        tracemalloc.stop()
    size = out.stat().st_size
    assert out.read_text() == csv_text([row(i) for i in range(n)], cols)
    print(f"held {held / n:.0f} B/row, peak {peak / size:.2f} of the file")
    assert held / n < 250, held / n
    assert peak < size, (peak, size)
    # resume: newer rows for two cases (another status) replace theirs, in case order
    st = scan.ResultStore(out, [], order)
    st.lock()
    st.load()
    assert len(st) == n and st.statuses()[ids[7]] == "optimal"
    status.update({7: "failed", 3: "infeasible"})
    st.add([row(7), row(3)])
    st.fold(force=True)
    st.unlock()
    assert out.read_text() == csv_text([row(i) for i in range(n)], cols)
    assert [r["status"] for r in scan.read_rows(out)][:8] == ["optimal"] * 3 + ["infeasible"] + ["optimal"] * 3 + ["failed"]


def test_a_case_record_is_small():
    """A Case keeps the scan's shared key tuple, its grid point's values and its date, not a
    dict of scanned values and a tuple of (key, value) pairs of its own: 20 000 cases of a
    3-key grid hold 254 B per case (tracemalloc; 631 B before), bound 350. Its scanned values,
    items and scenario read back as before (departure first), and it pickles (pool workers)."""
    import gc
    import pickle
    import tracemalloc
    sc = scenario(grid={"model.alpha": [0, 1, 1.4, 2], "model.epsilon": [0.01 + 1e-4 * i for i in range(50)],
                                        "target.radius": [1.1 + 0.01 * i for i in range(100)]})
    gc.collect()
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        cases = expand_cases(sc)
        held = tracemalloc.get_traced_memory()[0] - base
    finally:
        tracemalloc.stop()
    assert len(cases) == 20000 and held / len(cases) < 350, held / len(cases)
    c = cases[123]
    # case 123 of the alpha x epsilon x radius product (4 x 50 x 100): alpha[0], epsilon[1], radius[23]
    assert c.scanned == {"model.alpha": 0, "model.epsilon": 0.01 + 1e-4 * 1, "target.radius": 1.1 + 0.01 * 23}
    assert c.scenario["target"]["radius"] == c.scanned["target.radius"] and "scan" not in c.scenario
    assert pickle.loads(pickle.dumps(c)).scanned == c.scanned
    dated = expand_cases(scenario(departure=DEP, grid={"model.alpha": [2]}))
    assert list(dated[1].scanned) == ["departure", "model.alpha"]
    assert dated[1].items[-1] == ("departure.date", scan.departure_dates(DEP)[1])


def test_ctrl_c_during_a_worker_submit_is_not_lost():
    """A Ctrl-C that arrives while the scan submits a chunk to its process pool (SIGINT blocked in
    the main thread there, so a worker spawned then never sees it) reaches the scan. With
    SIGINT ignored during submits instead, the press was lost: a full test run on a loaded machine
    saw a 2-worker scan run to the end after its Ctrl-C (test_ctrl_c_with_process_pool, "scan
    complete: 124 of 124")."""
    from astral.scan import executors
    seen = []
    old = signal.signal(signal.SIGINT, lambda *_a: seen.append(1))   # this test's own handler (an xdist
    try:                                                            # worker may ignore SIGINT)
        with executors._sigint_held():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
        time.sleep(0.05)
    finally:
        signal.signal(signal.SIGINT, old)
    # delivered, inside (another thread took it: the interpreter runs the handler in the main thread
    # anyway) or right after: never lost, as SIG_IGN lost it
    assert seen == [1], seen
