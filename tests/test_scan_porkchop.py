"""A porkchop scan (scan.departure x scan.grid: {target.days: [...]}) end to end through the
CLI: a small version of the bundled scenarios/sep-mars-2030-porkchop.yaml (2 dates x 2 flight
times, min_epsilon), every cell a row with its arrival date, stable case ids, resume, and the
rows against the numeric judge (heyoka)."""
import datetime as dt
from pathlib import Path

import pandas as pd
import yaml
from click.testing import CliRunner

from astral.cli import main
from astral.optimize import options

ROOT = Path(__file__).resolve().parent.parent
PORKCHOP = ROOT / "scenarios" / "sep-mars-2030-porkchop.yaml"
NAME = "sep-mars-2030-porkchop"


def cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def test_porkchop_scan_rows_against_the_numeric_judge(tmp_path):
    """4 cells -> 4 rows, the scanned columns first (departure, target.days, then arrival =
    departure + days), stable case ids (--resume recomputes them and solves nothing), every optimal row refined exactly with the time fixed (numeric miss below
    REFINE_TOL at t_days_refined = target.days), and on the valid rows the analytic numbers
    within the method's error: miss_numeric <= expected_error and the analytic epsilon within
    7.5 eps^2 of the refined one (semi3's O(eps^2) time error; measured 0.5 eps^2 here, at
    most 6.01 eps^2 (median 0.17) over the 70 valid cells of benchmarks/bench_porkchop.py's
    10 x 10 map since the fixed-time grid (2.56 over its 29 valid cells before): bound 7.5 eps^2)."""
    d = yaml.safe_load(PORKCHOP.read_text())
    d["scan"] = {"departure": {"start": "2030-08-30", "stop": "2030-11-28", "step_days": 90},
                 "grid": {"target.days": [500, 600]}}
    p = tmp_path / f"{NAME}.yaml"
    p.write_text(yaml.safe_dump(d))
    res = cli("scan", p, "-o", tmp_path / "a", "-q")
    assert res.exit_code == 0, res.output
    df = pd.read_csv(tmp_path / "a" / f"{NAME}.csv")
    assert len(df) == 4 and list(df.columns[:4]) == ["departure", "target.days", "arrival", "case"]
    assert sorted(zip(df.departure, df["target.days"])) == [
        ("2030-08-30", 500), ("2030-08-30", 600), ("2030-11-28", 500), ("2030-11-28", 600)]
    for dep, days, arr in zip(df.departure, df["target.days"], df.arrival):
        assert (dt.date.fromisoformat(arr) - dt.date.fromisoformat(dep)).days == days
    assert df.case.is_unique
    # the ids are recomputed from the cases: resume finds all of them, solves nothing, one row per case
    res = cli("scan", p, "-o", tmp_path / "a", "--resume", "-q")
    assert res.exit_code == 0 and "0 solved now" in res.output + (res.stderr or ""), res.output
    assert len(pd.read_csv(tmp_path / "a" / f"{NAME}.csv")) == 4
    opt = df[df.status == "optimal"]
    assert len(opt) >= 3, df[["departure", "target.days", "status", "message"]]
    assert (opt.objective_name == "min_epsilon").all() and (opt.objective == opt.epsilon).all()
    assert (opt.t_days - opt["target.days"]).abs().max() < 1e-9 * 600
    assert opt.valid_refined.all() and (opt.miss_numeric_refined < options.REFINE_TOL).all()
    assert ((opt.t_days_refined / opt["target.days"] - 1).abs() < 1e-8).all()
    val = opt[opt.valid]
    assert len(val) >= 3, opt[["departure", "target.days", "validity"]]
    assert (val.miss_numeric <= val.expected_error).all()
    assert ((val.epsilon_refined / val.epsilon - 1).abs() < 7.5 * val.epsilon ** 2).all()
