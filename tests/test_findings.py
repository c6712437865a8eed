"""The scan's closing lines (astral.findings): counts by status, optimal rows outside the
analytic domain with the most common reason, the best valid row; and `astral scan` printing
them.  Source of truth: the results table itself, counted here with pandas."""
from pathlib import Path

import pandas as pd
from click.testing import CliRunner

from astral.cli import main
from astral.findings import summarize, summary_lines, validity_reasons

ROOT = Path(__file__).resolve().parent.parent
TIME_REASON = ("time of flight: eps*r^(2-alpha) exceeds 0.02; t is first-order accurate "
               "(r is second-order up to 0.05) (from phi = {})")
LOCAL_REASON = ("local thrust/gravity ratio eps*r^(2-alpha) exceeds 0.05 for --method second (column "
                "eps_local); the expansion is not accurate there (from phi = 0.05)")


def table():
    rows = [
        # case, status, objective, valid, validity, model.alpha
        ("a", "optimal", 300.0, True, "ok", 0.0),
        ("b", "optimal", 250.0, False, TIME_REASON.format(1.5), 1.4),
        ("c", "optimal", 200.0, False, LOCAL_REASON + "; " + TIME_REASON.format(0), 2.0),
        ("d", "optimal", 280.0, True, "ok", 2.0),
        ("e", "infeasible", 2500.0, False, "no solution (infeasible)", 0.0),
        ("f", "failed", float("nan"), False, "no solution (failed)", 1.4),
        ("g", "optimal", 150.0, False, LOCAL_REASON, 0.0),
        ("h", "optimal", 100.0, False, TIME_REASON.format(3), 1.4),
    ]
    df = pd.DataFrame(rows, columns=["case", "status", "objective", "valid", "validity", "model.alpha"])
    df = df[["model.alpha", "case", "status", "objective", "valid", "validity"]]
    df["objective_name"] = "min_time"
    return df


def test_validity_reasons_short_names():
    assert validity_reasons("ok") == [] and validity_reasons(float("nan")) == []
    assert validity_reasons(LOCAL_REASON + "; " + TIME_REASON.format(2)) == [
        "local thrust/gravity ratio eps*r^(2-alpha) above the method's limit",
        "flight time only first-order accurate (eps*r^(2-alpha) above 0.02)"]
    # a refined row: only the analytic part counts
    assert validity_reasons("analytic: " + TIME_REASON.format(1) + " ; refined: exact (numeric)") == [
        "flight time only first-order accurate (eps*r^(2-alpha) above 0.02)"]
    # an unknown text: its first clause without the numbers in parentheses
    assert validity_reasons("something new (at 3.2); more") == ["something new"]


def test_summary_counts_invalid_rows_reason_and_best_valid_row():
    df = table()
    f = summarize(df)
    ok = df["status"] == "optimal"
    assert f.counts == {"optimal": 6, "failed": 1, "infeasible": 1} == {
        s: int(n) for s, n in df["status"].value_counts().items()}
    assert f.optimal == ok.sum() and f.invalid == (ok & ~df["valid"]).sum() == 4
    # rows b, c, h name the flight-time reason; c and g the local ratio
    assert f.reasons[0] == ("flight time only first-order accurate (eps*r^(2-alpha) above 0.02)", 3)
    assert f.reasons[1][1] == 2
    # best valid row: the lowest objective among optimal & valid (d: 280), not h (100, invalid)
    assert f.best["case"] == "d"
    lines = summary_lines(f)
    assert lines[0] == "statuses: 6 optimal, 1 failed, 1 infeasible"
    assert lines[1] == ("outside the analytic domain: 4 of 6 optimal rows (valid = False); most common reason "
                        "(3 of 4): flight time only first-order accurate (eps*r^(2-alpha) above 0.02)")
    assert lines[2] == "best valid row: flight time 280 days at model.alpha = 2 (case d)"


def test_summary_when_no_row_is_valid_names_the_refined_best():
    df = table()
    df["valid"] = False
    df.loc[df["status"] == "optimal", "validity"] = "analytic: " + TIME_REASON.format(0) + " ; refined: exact"
    df["valid_refined"] = df["status"] == "optimal"
    df["objective_refined"] = df["objective"] + 10.0
    f = summarize(df)
    assert f.best is None and f.best_refined["case"] == "h" and f.invalid == 6
    last = summary_lines(f)[-1]
    assert last.startswith("best valid row: none (no optimal row is inside the analytic domain); "
                           "best refined (exact, valid_refined) row: flight time 110 days")


def test_summary_without_solutions():
    df = table()
    df["status"] = "infeasible"
    lines = summary_lines(summarize(df))
    assert lines == ["statuses: 8 infeasible", "best valid row: none (no case found a solution)"]


def test_scan_cli_prints_what_it_found(tmp_path):
    trade = ROOT / "scenarios" / "trade-alpha-eps.yaml"
    res = CliRunner().invoke(main, ["scan", str(trade), "-o", str(tmp_path), "-q"], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    df = pd.read_csv(tmp_path / "trade-alpha-eps.csv", dtype={"case": str})
    ok = df["status"] == "optimal"
    valid = df["valid"].astype(bool)
    err = res.stderr.splitlines()
    assert err[0].startswith("scan complete: 27 of 27 cases")
    counts = ", ".join(f"{n} {s}" for s, n in sorted(df["status"].value_counts().items(),
                                                     key=lambda kv: (-kv[1], kv[0])))
    assert err[1] == f"statuses: {counts}"
    # the invalid rows are a warning, like optimize's
    assert err[2].startswith(f"astral: warning: outside the analytic domain: {(ok & ~valid).sum()} of "
                             f"{ok.sum()} optimal rows (valid = False); most common reason")
    best = df[ok & valid].sort_values("objective").iloc[0]
    assert err[3].startswith(f"best valid row: flight time {best['objective']:.4g} days at") \
        and err[3].endswith(f"(case {best['case']})")
    assert res.stdout.strip() == str(tmp_path / "trade-alpha-eps.csv")
    # summary.json carries the same findings (a batch job reads them without parsing stderr)
    import json
    js = json.loads((tmp_path / "trade-alpha-eps.summary.json").read_text())["findings"]
    assert js["optimal"] == ok.sum() and js["optimal_outside_domain"] == (ok & ~valid).sum()
    assert js["lines"][0] == err[1] and js["lines"][-1] == err[3]
    assert sum(r["rows"] for r in js["reasons"]) >= js["optimal_outside_domain"] > 0


def test_summary_counts_the_optimal_rows_on_a_bound():
    """on_bounds of optimal rows (not of the others) counted per variable and bound, most first."""
    df = table()
    df["on_bounds"] = ""
    ok = df.index[df["status"] == "optimal"]
    df.loc[ok[:3], "on_bounds"] = "vinf_kms (upper)"
    df.loc[ok[3], "on_bounds"] = "vinf_angle_deg (lower); vinf_kms (upper)"
    df.loc[df["status"] != "optimal", "on_bounds"] = "angle_deg (lower)"      # not counted
    f = summarize(df)
    assert f.on_bounds == (("vinf_kms (upper)", 4), ("vinf_angle_deg (lower)", 1))
    line = [x for x in summary_lines(f) if x.startswith("optimal rows on a bound")]
    assert line == ["optimal rows on a bound of their box (on_bounds; wider optimize.bounds may do better, "
                    "but not on the analytic domain's): "
                    "vinf_kms (upper) 4, vinf_angle_deg (lower) 1 of 6"]
    assert summary_lines(f)[-1].startswith("best valid row:")
