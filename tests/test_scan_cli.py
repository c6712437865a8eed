"""`astral scan` end to end on the bundled trade study: table layout, executors (in-process,
process pool, Dask LocalCluster) giving the same rows, kill-and-resume, refusal/force, bad
grid values.  The solver is the real optimizer (astral.optimize.solve_case)."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from click.testing import CliRunner

from astral import scan
from astral.api import scan_cases
from astral.cli import main
from astral.scan import RESULT_COLUMNS

ROOT = Path(__file__).resolve().parent.parent
TRADE = ROOT / "scenarios" / "trade-alpha-eps.yaml"
NAME = "trade-alpha-eps"
# columns whose values are wall-clock timings, not results
TIMING = {"solve_ms", "nlp_solve_ms", "t_nlp_eval_ms"}
NUMERIC = [c for c in RESULT_COLUMNS if c not in ("case", "status") and c not in TIMING]


def cli(*args):
    """`astral ARGS` in this process (click's CliRunner) -> Result."""
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def cli_subprocess(*args, timeout=120):
    """`python -m astral.cli ARGS` in a fresh process (spawn pools and Dask outside pytest)."""
    return subprocess.run([sys.executable, "-m", "astral.cli", *map(str, args)], cwd=ROOT, text=True,
                          capture_output=True, timeout=timeout)


def table(path):
    return pd.read_csv(path, dtype={"case": str})


def assert_same_rows(a, b):
    """Same cases, statuses and result numbers (order-independent)."""
    a, b = a.set_index("case").sort_index(), b.set_index("case").sort_index()
    assert list(a.index) == list(b.index)
    assert (a["status"] == b["status"]).all()
    # Same deterministic code (one IPOPT solve per case from the same grid guess, one NLP
    # per shape, no warm start across cases) in every executor: measured difference 0; 1e-9
    # relative leaves room only for a different floating-point summation order.
    for c in NUMERIC:
        np.testing.assert_allclose(a[c].to_numpy(float), b[c].to_numpy(float), rtol=1e-9, atol=1e-12,
                                   equal_nan=True, err_msg=c)


@pytest.fixture(scope="module")
def cases():
    return scan_cases(str(TRADE))[1]


@pytest.fixture(scope="module")
def inproc(tmp_path_factory):
    """The trade study scanned in-process through the CLI: (result, output dir)."""
    out = tmp_path_factory.mktemp("inproc")
    res = cli("scan", TRADE, "-o", out, "-q", "--parquet")
    return res, out


def test_trade_table_layout_statuses_and_summary(inproc, cases):
    res, out = inproc
    assert res.exit_code == 0, res.output
    csv = out / f"{NAME}.csv"
    assert str(csv) in res.stdout and "scan complete: 27 of 27" in res.stderr
    df = table(csv)
    assert len(cases) == 27 and len(df) == 27 and df["case"].is_unique
    assert set(df["case"]) == {c.id for c in cases}
    cols = list(df.columns)
    scanned = ["model.alpha", "model.epsilon", "thrust.angle_deg", "optimize.vary"]   # grid, then zip
    # the scanned keys by their dotted names first (contract), then the contract's columns
    # in order from the case id on
    assert cols[:len(scanned)] == scanned
    n = len(RESULT_COLUMNS)
    assert cols[len(scanned):len(scanned) + n] == list(RESULT_COLUMNS)
    assert cols[-1] == "message"
    # the scanned values are the per-case inputs, echoed by the solver's own columns
    by_id = {c.id: c for c in cases}
    for _, r in df.iterrows():
        sc = by_id[r["case"]].scanned
        assert r["model.alpha"] == sc["model.alpha"] == r["alpha"]
        assert r["model.epsilon"] == sc["model.epsilon"] == r["epsilon"]
    # every row optimal, or another status with its reason
    ok = df["status"] == "optimal"
    assert set(df["status"]) <= {"optimal", "infeasible", "failed", "max_iter"}
    assert df.loc[~ok, "message"].fillna("").str.len().gt(0).all()
    assert df.loc[ok, "objective"].notna().all() and (df.loc[ok, "objective"] == df.loc[ok, "t_days"]).all()
    # a failed case does not stop the scan: eps = 0.002 cannot reach 1.524 AU within
    # max_days = 2500: the energy -1/(2a) grows at most at v * eps u^alpha <= eps (r >= 1,
    # speed <= 1 on the nearly circular outward spiral), so t >= (1 - 1/1.524) / (2 eps)
    # = 86 T1 = 5.0e3 days (T1 = 58.13 days); the first case is one of them and every case
    # after it still ran
    weak = df["model.epsilon"] == 0.002
    assert df.loc[weak, "status"].eq("infeasible").all() and df["status"].iloc[0] == "infeasible"
    assert df.loc[weak, "message"].str.contains("not reachable").all()
    assert ok.sum() >= 12
    # the optimal constant angle is never slower than the fixed 30 and 60 degree strategies
    opt = df[df["optimize.vary"] == "['angle_deg']"].set_index(["model.alpha", "model.epsilon"])
    for ang in (30, 60):
        fix = df[df["thrust.angle_deg"] == ang].set_index(["model.alpha", "model.epsilon"])
        both = (opt["status"] == "optimal") & (fix["status"] == "optimal")
        assert both.sum() >= 3
        # IPOPT tolerance on the scaled time ~1e-8: the optimum is below within 1e-6 relative
        assert (opt.loc[both, "t_days"] <= fix.loc[both, "t_days"] * (1 + 1e-6)).all()
    # summary beside the CSV: counts by status and the best case
    import json
    js = json.loads((out / f"{NAME}.summary.json").read_text())
    assert js["rows"] == 27 and js["counts"] == df["status"].value_counts().to_dict()
    # --parquet: the same table as Parquet for large studies
    pq = pd.read_parquet(out / f"{NAME}.parquet")
    assert list(pq.columns) == list(df.columns) and list(pq["case"].astype(str)) == list(df["case"])
    assert js["parquet"] == str(out / f"{NAME}.parquet")
    trusted = ok & (df["valid"].astype(str) == "True")     # the best row is an optimal, valid one
    best = df[trusted].sort_values("objective").iloc[0]
    assert js["best"]["case"] == best["case"] and js["best"]["valid"] in (True, "True")


@pytest.mark.parametrize("executor", [["--workers", "2"], ["--scheduler", "local"]],
                         ids=["process-pool", "dask-localcluster"])
def test_executors_give_the_same_rows(inproc, tmp_path, executor):
    # the alpha = 1.4 slice of the trade study (9 cases, 2 NLP shapes per worker, to keep
    # the spawn/LocalCluster runs inside the time budget); a case id hashes the per-case
    # scenario only, so these cases are the same cases as in the full in-process table
    sub = small_trade(tmp_path, zip_too=True, **{"model.alpha": [1.4], "model.epsilon": [0.002, 0.01, 0.05]})
    res = cli_subprocess("scan", sub, "-o", tmp_path, "-q", "--chunk-size", "3", *executor)
    assert res.returncode == 0, res.stderr
    assert "scan complete: 9 of 9" in res.stderr
    got = table(tmp_path / f"{NAME}.csv")
    full = table(inproc[1] / f"{NAME}.csv")
    want = full[full["model.alpha"] == 1.4]
    assert len(got) == len(want) == 9
    assert_same_rows(got, want)
    assert list(got.columns) == list(full.columns)


def _rows_now(out):
    """Rows on disk now (CSV + unfolded parts); the CSV itself must be complete and readable."""
    csv = out / f"{NAME}.csv"
    if csv.exists():
        df = table(csv)   # never torn: replaced atomically
        assert df["case"].is_unique and df["status"].notna().all()
    return len(scan.read_rows(csv)) if (csv.exists() or (out / f".{NAME}.csv.parts").exists()) else 0


def test_kill_resume_refuse_and_force(inproc, tmp_path, cases):
    out = tmp_path
    csv = out / f"{NAME}.csv"
    p = subprocess.Popen([sys.executable, "-m", "astral.cli", "scan", str(TRADE), "-o", str(out), "-q",
                          "--workers", "2", "--chunk-size", "1"], cwd=ROOT, start_new_session=True,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.monotonic()
    n = 0
    while time.monotonic() - t0 < 60 and p.poll() is None:
        n = _rows_now(out)
        if n >= 4:
            break
        time.sleep(0.02)
    os.killpg(p.pid, signal.SIGKILL)    # the whole process group: the pool workers too
    p.wait()
    killed = _rows_now(out)
    assert 4 <= killed < len(cases), (n, killed)   # really killed mid-way
    if not csv.exists():   # rows only in part files so far: make the CSV (fold) first
        scan.done_ids(csv)
    # without --resume an existing table is refused, with the way out, and left untouched
    before = csv.read_bytes() if csv.exists() else None
    res = cli("scan", TRADE, "-o", out, "-q")
    assert res.exit_code == 1 and "--resume" in res.stderr and "--force" in res.stderr
    assert (csv.read_bytes() if csv.exists() else None) == before
    # resume: only the missing cases are solved; exactly one row per case, the same rows
    res = cli("scan", TRADE, "-o", out, "-q", "--resume")
    assert res.exit_code == 0, res.output
    assert f"({len(cases) - killed} solved now)" in res.stderr
    df = table(csv)
    assert len(df) == len(cases) and df["case"].is_unique
    assert_same_rows(df, table(inproc[1] / f"{NAME}.csv"))
    assert not any((out / f".{NAME}.csv.parts").glob("part-*.csv"))
    # resuming a complete table solves nothing and changes no row
    res = cli("scan", TRADE, "-o", out, "-q", "--resume")
    assert res.exit_code == 0 and "(0 solved now)" in res.stderr
    assert_same_rows(table(csv), df)


def small_trade(tmp_path, zip_too=False, **grid):
    """The trade study with another grid (and its zip, or none), written to tmp_path."""
    sc = yaml.safe_load(TRADE.read_text())
    sc["scan"] = {"grid": grid, **({"zip": sc["scan"]["zip"]} if zip_too else {})}
    p = tmp_path / "small.yaml"
    p.write_text(yaml.safe_dump(sc, sort_keys=False))
    return p


def test_force_replaces_an_existing_table(tmp_path):
    sc = small_trade(tmp_path, **{"model.alpha": [1.4], "model.epsilon": [0.01, 0.05]})
    out = tmp_path / "out"
    out.mkdir()
    csv = out / f"{NAME}.csv"
    csv.write_text("case,status,message\nbogus,optimal,\n")
    res = cli("scan", sc, "-o", out, "-q", "--force")
    assert res.exit_code == 0, res.output
    df = table(csv)
    assert len(df) == 2 and "bogus" not in set(df["case"]) and df["status"].eq("optimal").all()


def test_resume_with_another_scenario_is_refused(tmp_path):
    # r1.yaml and r2.yaml have the same name (so the same OUTDIR/<name>.csv) but another
    # target and eps: --resume with r2 must not merge its cases into r1's table
    out = tmp_path / "out"
    sc = yaml.safe_load(TRADE.read_text())
    sc["scan"] = {"grid": {"model.epsilon": [0.05]}}
    (tmp_path / "r1.yaml").write_text(yaml.safe_dump(sc, sort_keys=False))
    sc["target"]["radius"], sc["scan"]["grid"]["model.epsilon"] = 1.3, [0.01]
    (tmp_path / "r2.yaml").write_text(yaml.safe_dump(sc, sort_keys=False))
    res = cli("scan", tmp_path / "r1.yaml", "-o", out, "-q")
    assert res.exit_code == 0, res.output
    csv = out / f"{NAME}.csv"
    before = csv.read_bytes()
    res = cli("scan", tmp_path / "r2.yaml", "-o", out, "-q", "--resume")
    assert res.exit_code == 1
    err = res.stderr.strip()
    assert err.startswith("astral: ") and len(err.splitlines()) == 1
    assert "1 row(s) of cases that are not in this scan" in err and "--force" in err and "-o" in err
    assert csv.read_bytes() == before and len(table(csv)) == 1


def test_unreachable_scheduler_is_one_line_exit_1(tmp_path):
    # a loopback port that is bound but not listening: every connect is refused. Well-formed
    # input, so exit 1 (not 2), one line naming the address, nothing written; within the
    # connect timeout (scan.DASK_CONNECT_TIMEOUT_S = 10 s; distributed's default is 30 s and
    # then a raw OSError traceback), plus slack for importing distributed on a loaded machine.
    import socket
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    try:
        addr = f"tcp://127.0.0.1:{sock.getsockname()[1]}"
        out = tmp_path / "out"
        t0 = time.monotonic()
        res = cli("scan", TRADE, "-o", out, "-q", "--scheduler", addr)
        elapsed = time.monotonic() - t0
    finally:
        sock.close()
    assert res.exit_code == 1, res.output
    err = res.stderr.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in res.output
    assert err.startswith(f"astral: cannot connect to the Dask scheduler at {addr}: ")
    assert elapsed < 2 * scan.DASK_CONNECT_TIMEOUT_S + 5, elapsed
    assert not out.exists()


def test_grid_value_out_of_range_is_bad_input(tmp_path):
    sc = small_trade(tmp_path, **{"model.alpha": [1.4, 5]})
    out = tmp_path / "out"
    res = cli("scan", sc, "-o", out, "-q")
    assert res.exit_code == 2
    assert "model.alpha" in res.stderr and "model.alpha=5" in res.stderr   # the key and the case
    assert not out.exists() or not any(out.iterdir())                      # nothing written


def test_bad_scan_requests_are_bad_input(tmp_path):
    # an unknown key to scan names scan.grid.<key>; repeated grid values (identical cases)
    # and --workers with --scheduler are refused before anything runs
    out = tmp_path / "out"
    res = cli("scan", small_trade(tmp_path, **{"model.alfa": [1.4]}), "-o", out, "-q")
    assert res.exit_code == 2 and "scan.grid.model.alfa" in res.stderr
    res = cli("scan", small_trade(tmp_path, **{"model.alpha": [1.4, 1.4]}), "-o", out, "-q")
    assert res.exit_code == 2 and "identical" in res.stderr
    res = cli("scan", TRADE, "-o", out, "--workers", "2", "--scheduler", "local")
    assert res.exit_code == 2 and "not both" in res.stderr
    assert not out.exists()
