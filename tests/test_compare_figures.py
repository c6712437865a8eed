"""astral compare and astral figures through the CLI."""
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from astral.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_compare_fig8_reproduces_thesis_check_errors(tmp_path):
    out = tmp_path / "cmp.csv"
    res = CliRunner().invoke(main, ["compare", str(ROOT / "scenarios" / "thesis-fig8.yaml"), "-o", str(out)])
    assert res.exit_code == 0, res.output
    df = pd.read_csv(out).set_index("method")
    assert list(df.index) == ["numeric", "first", "linear", "second", "semi", "semi3"]
    # docs/notes/thesis-check.md §7.1 (independent check, phi <= 8 pi): first 25.1 %, linearized 26.1 %,
    # corrected second / hybrid 5.7 % / 4.3 %. Same case, same window: agree to 1 % abs.
    assert abs(df.loc["first", "max_rel_err_r"] - 0.251) < 0.01
    assert abs(df.loc["linear", "max_rel_err_r"] - 0.261) < 0.01
    assert df.loc["second", "max_rel_err_r"] < 0.06
    assert df.loc["numeric", "r_end"] > 5.6   # r_true(8 pi) = 5.628 (docs/notes/thesis-check.md §7.1)
    # semi (second-order averaging, issue 10), eps = 0.05: measured 1.79 % in r and 2.22 % in the
    # end time (second: 4.2 % and 10.8 %); asserted with 1.4x margin
    assert df.loc["semi", "max_rel_err_r"] < 0.025 and df.loc["semi", "rel_err_t_end"] < 0.031
    # semi3 (third order): measured 0.123 % in r and 0.207 % in the end time; asserted 1.4x
    assert df.loc["semi3", "max_rel_err_r"] < 0.0018 and df.loc["semi3", "rel_err_t_end"] < 0.0029


def test_compare_shows_semis_psi_beside_section_seven(tmp_path):
    """scenarios/out-of-plane.yaml (alpha 1.4, eps 0.01, e0 0.2, 10 deg out of the ecliptic): section
    VII's psi (first, linear, second) is outside its domain there and says so (valid 0); semi's
    all-e psi is inside it. Measured max |psi error|: 0.0256 deg (section VII), 0.0025 deg (semi),
    0.0027 deg (semi3: psi is second order in both; the rest is eq. (15a)'s (dpsi/dphi)^2 coupling,
    about 8 max|psi|^3). Asserted: semi's and semi3's below 0.004 deg and 5x below section VII's."""
    out = tmp_path / "cmp.csv"
    res = CliRunner().invoke(main, ["compare", str(ROOT / "scenarios" / "out-of-plane.yaml"), "-o", str(out)])
    assert res.exit_code == 0, res.output
    df = pd.read_csv(out).set_index("method")
    old = df.loc[["first", "linear", "second"], "max_abs_err_psi_deg"]
    for m in ("semi", "semi3"):
        assert df.loc[m, "max_abs_err_psi_deg"] < 0.004
        assert 5 * df.loc[m, "max_abs_err_psi_deg"] < old.min()
        assert df.loc[m, "valid_fraction"] == 1.0
    assert (df.loc[["first", "second"], "valid_fraction"] == 0.0).all()


def test_compare_prints_table_to_terminal():
    res = CliRunner().invoke(main, ["compare", str(ROOT / "scenarios" / "thesis-fig8.yaml"), "--points", "50"])
    assert res.exit_code == 0, res.output
    assert "max_rel_err_r" in res.stdout and "second" in res.stdout


def test_figures_written(tmp_path):
    res = CliRunner().invoke(main, ["figures", "-o", str(tmp_path)])
    assert res.exit_code == 0, res.output
    for n in range(2, 10):
        p = tmp_path / f"fig{n}.png"
        assert p.exists() and p.stat().st_size > 10_000
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_compare_matches_events_not_grid_rows(tmp_path):
    """An inward spiral to stop_radius 0.7: first ends at its own event (earlier phi than the
    numeric one); the time error must be event vs event (reviewer: -5 days reported when the
    events differ by -38 days), and r errors only at the phi both tables share."""
    from astral import analytic
    from astral.propagate import propagate
    from astral.api import compare_scenario
    p = tmp_path / "inward.yaml"
    p.write_text("name: inward\nmodel: {alpha: 1.4, epsilon: 0.01}\nthrust: {angle_deg: 180}\n"
                 "initial: {circular: true}\npropagate: {revs: 8, points: 200, stop_radius: 0.7}\n")
    df = compare_scenario(str(p)).set_index("method")
    from astral.scenario import load
    prob = load(str(p)).to_problem()
    num = propagate(prob, points=200)           # the judge compare uses (heyoka)
    fst = analytic.propagate(prob, phi=num.phi, method="first")
    assert num.status == fst.status == "stop_radius" and fst.phi[-1] < num.phi[-1]
    from astral.constants import days_from_t
    assert df.loc["first", "err_t_end_days"] == pytest.approx(days_from_t(fst.t[-1] - num.t[-1]), rel=1e-12)
    assert df.loc["first", "points"] == len(fst.phi) - 1     # the event row is not a grid row


def test_compare_table_then_warnings_with_trailing_newline():
    res = CliRunner().invoke(main, ["compare", str(ROOT / "scenarios" / "thesis-fig8.yaml"), "--points", "50"])
    assert res.exit_code == 0, res.output
    out = res.stdout
    assert out.endswith("\n")
    table, _, notes = out.partition("\n\nwarnings:\n")
    header, *rows = table.splitlines()
    # source of truth: the library's table (compare_scenario), one printed row per method
    from astral.api import compare_scenario
    df = compare_scenario(str(ROOT / "scenarios" / "thesis-fig8.yaml"), points=50)
    assert "message" not in header and [r.split()[1] for r in rows] == list(df["method"])
    # the messages are printed under the table, one line per method that has one
    # (thesis-fig8, eps = 0.05, is outside the analytic methods' domains)
    noted = [m for m, msg in zip(df["method"], df["message"]) if msg]
    assert len(noted) >= 3 and [ln.split(":")[0].strip() for ln in notes.splitlines()] == noted
