"""`astral plot --kind porkchop`: a departure x flight-time scan (target.days) as a contour
map. Synthetic scan tables with a known structure (12 departures x 10 flight times, two
launch periods, an infeasible corner, cells outside the analytic domain) are drawn and the
drawn matplotlib objects checked: labels with units, contour labels in the quantity's unit,
hatching exactly on the outside-domain cells, nothing drawn on infeasible cells, one marker
per launch period on its best cell, nothing overlapping or clipped (test_plots.readable)."""
import datetime as dt

import matplotlib
import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import PathCollection, PolyCollection
from matplotlib.dates import date2num
from test_plots import assert_png, assert_units, capture_saves, cli, readable

from astral.constants import accel_mm_s2_from_epsilon, kms_from_v
from astral.porkchop import launch_periods, porkchop, porkchop_grid

D0 = dt.date(2030, 6, 1)
DEPS = [D0 + dt.timedelta(days=10 * i) for i in range(12)]
DAYS = [150.0 + 50.0 * j for j in range(10)]
GAP = 6                                   # no feasible cell on this departure: two launch periods
BEST = [(3, 5), (9, 3)]                   # (departure index, days index) of each period's minimum
OUTSIDE = [(1, 9), (2, 9), (3, 9)]        # status outside_domain
INVALID = (2, 8)                          # optimal, valid = False


def eps_of(i, j):
    """A smooth min_epsilon surface with one minimum per launch period (at BEST)."""
    (i1, j1), (i2, j2) = BEST
    if i < GAP:
        return 0.010 + 0.02 * ((i - i1) / 6) ** 2 + 0.03 * ((j - j1) / 6) ** 2
    return 0.012 + 0.02 * ((i - i2) / 4) ** 2 + 0.02 * ((j - j2) / 6) ** 2


def infeasible(i, j):
    return i == GAP or (i >= 8 and j <= 1)


def synthetic(objective="min_epsilon"):
    rows = []
    for i, d in enumerate(DEPS):
        for j, t in enumerate(DAYS):
            e = eps_of(i, j)
            row = {"departure": d.isoformat(), "target.days": t, "case": f"c{i}_{j}", "status": "optimal",
                   "objective": e, "epsilon": e, "t_days": t, "miss_numeric": 1e-5, "valid": True,
                   "validity": "ok", "objective_name": objective, "target_body": "mars",
                   "arrival": (d + dt.timedelta(days=t)).isoformat()}
            if infeasible(i, j):
                row.update(status="infeasible", objective=np.nan, epsilon=np.nan, t_days=np.nan, valid=False,
                           validity="no solution (infeasible)")
            elif (i, j) in OUTSIDE:
                row.update(status="outside_domain", objective=np.nan, valid=False, validity="e >= 1")
            elif (i, j) == INVALID:
                row.update(valid=False, validity="eps r^(2-alpha) exceeds 0.05")
            rows.append(row)
    return pd.DataFrame(rows)


@pytest.fixture
def figs(monkeypatch):
    """The figures plot_file saves (checked by readable() first)."""
    return capture_saves(monkeypatch, lambda fig: fig)


def xy(i, j, arrival=True):
    x = date2num(np.datetime64(DEPS[i]))
    return x, (x + DAYS[j] if arrival else DAYS[j])


def filled_at(ax, x, y):
    """Whether a filled contour covers the data point (x, y)."""
    from matplotlib.contour import ContourSet
    (cf,) = [c for c in ax.collections if isinstance(c, ContourSet) and c.filled]
    return any(p.contains_point((x, y)) for p in cf.get_paths() if len(p.vertices))


def legend(fig):
    return [t.get_text() for lg in fig.legends for t in lg.get_texts()]


def stars(ax):
    """Offsets of the launch-period markers."""
    return np.concatenate([c.get_offsets() for c in ax.collections
                           if isinstance(c, PathCollection) and c.get_gid() == "launch-period-best"])


def test_porkchop_departure_x_arrival(tmp_path, figs):
    csv = tmp_path / "pc.csv"
    synthetic().to_csv(csv, index=False)
    before = dict(matplotlib.rcParams)
    res = cli("plot", csv, "-o", tmp_path / "pc.png")        # the default kind for a departure x days scan
    assert res.exit_code == 0, res.output
    assert dict(matplotlib.rcParams) == before
    assert_png(tmp_path / "pc.png")
    fig = figs[0]
    ax, cbar = fig.axes
    assert ax.get_xlabel() == "departure date [UTC]" and ax.get_ylabel() == "arrival date [UTC]"
    assert cbar.get_ylabel() == "thrust acceleration at 1 AU [mm/s^2]"
    assert_units(ax.get_xlabel()) and assert_units(cbar.get_ylabel())
    # contour labels are values in mm/s^2 (epsilon x 5.93 at 1 AU), not epsilon
    mm = accel_mm_s2_from_epsilon(synthetic()["objective"].dropna().to_numpy())
    labels = [float(t.get_text()) for t in ax.texts if t.get_gid() == "contour-label"]
    assert len(labels) >= 3
    assert all(mm.min() <= v <= mm.max() for v in labels) and max(labels) > 2 * synthetic()["objective"].max()
    # hatched: exactly the outside_domain cells and the optimal cell with valid = False
    (hatch,) = [c for c in ax.collections if isinstance(c, PolyCollection) and c.get_hatch()]
    centres = sorted(tuple(np.round(p.vertices[:4].mean(axis=0), 6)) for p in hatch.get_paths())
    assert centres == sorted(tuple(np.round(xy(i, j), 6)) for i, j in OUTSIDE + [INVALID])
    # blank where infeasible or outside the domain; filled on feasible cells
    assert not any(filled_at(ax, *xy(i, j)) for i in range(12) for j in range(10) if infeasible(i, j))
    assert not any(filled_at(ax, *xy(i, j)) for i, j in OUTSIDE)
    assert all(filled_at(ax, *xy(i, j)) for i, j in BEST + [(1, 1), (10, 7), (2, 6)])   # interior nodes
    # a feasible cell without the neighbours to be contoured (7, 0) is a marker coloured by its value
    (lone,) = [c for c in ax.collections if c.get_gid() == "isolated-cells"]
    np.testing.assert_allclose(lone.get_offsets(), [xy(7, 0)])
    np.testing.assert_allclose(lone.get_array(), [accel_mm_s2_from_epsilon(eps_of(7, 0))])
    # one marker per launch period, on its minimum
    np.testing.assert_allclose(stars(ax), [xy(i, j) for i, j in BEST])
    periods = [t for t in legend(fig) if "launch period" in t]
    assert len(periods) == 2
    assert periods[0].startswith("1: launch period 2030-06-01 .. 2030-07-21: best 0.0593 mm/s^2 "
                                 "(departure 2030-07-01, 400 days)")
    assert periods[1].startswith("2: launch period 2030-08-10 .. 2030-09-19")
    assert "(departure 2030-08-30, 300 days)" in periods[1]
    # dashed lines of constant flight time, each labelled in days at its own line
    dashed = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]
    tof = {float(t.get_text().split()[0]): t for t in ax.texts if t.get_gid() == "flight-time-label"}
    assert len(dashed) == len(tof) >= 3
    for ln in dashed:
        (x0, x1), (y0, y1) = ln.get_xdata(), ln.get_ydata()
        assert y0 - x0 == pytest.approx(y1 - x1) and DAYS[0] <= y0 - x0 <= DAYS[-1]
        tx, ty = tof[round(y0 - x0)].get_position()
        assert ty - tx == pytest.approx(y0 - x0)
        assert tof[round(y0 - x0)].get_text().endswith(" d")
    want = {"constant flight time [days]", "outside the analytic domain (outside_domain, or valid = False)",
            "blank: infeasible (no solution)", "contours of thrust acceleration at 1 AU, labelled in mm/s^2"}
    assert want <= set(legend(fig))
    assert "porkchop to Mars" in fig.get_suptitle()


def test_porkchop_flight_time_axis_refined_and_partial_scan(tmp_path, figs):
    df = synthetic()
    # an exact refinement (valid_refined) replaces the analytic value: it becomes period 2's best
    # (hatched all the same: the analytic numbers are outside the domain)
    i, j = 10, 5
    k = df.index[(df["case"] == f"c{i}_{j}")][0]
    df["objective_refined"] = np.nan
    df["valid_refined"] = False
    df.loc[k, ["objective_refined", "valid_refined", "valid"]] = [0.005, True, False]
    # a resumed / partial scan: cells missing
    gone = [(0, 0), (4, 3), (11, 9), (7, 4)]
    df = df[~df["case"].isin([f"c{a}_{b}" for a, b in gone])].sample(frac=1.0, random_state=1)
    csv = tmp_path / "partial.csv"
    df.to_csv(csv, index=False)
    res = cli("plot", csv, "--kind", "porkchop", "--y", "days", "-o", tmp_path / "p.png")
    assert res.exit_code == 0, res.output
    fig = figs[0]
    ax = fig.axes[0]
    assert ax.get_ylabel() == "time of flight (fixed) [days]"
    assert not [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]   # constant days: horizontal
    np.testing.assert_allclose(stars(ax), [xy(*BEST[0], arrival=False), xy(i, j, arrival=False)])
    assert f"best {accel_mm_s2_from_epsilon(0.005):.3g} mm/s^2" in next(t for t in legend(fig) if t.startswith("2:"))
    assert not any(filled_at(ax, *xy(a, b, arrival=False)) for a, b in gone)
    (hatch,) = [c for c in ax.collections if isinstance(c, PolyCollection) and c.get_hatch()]
    assert len(hatch.get_paths()) == len(OUTSIDE) + 2
    assert "1 cell refined (exact values)" in fig.get_suptitle()
    assert "blank: infeasible / not computed (no solution)" in legend(fig)
    assert "4 of 120 cells not computed" in fig.get_suptitle()
    # a date missing altogether breaks a launch period
    g = porkchop_grid(df[~df["departure"].isin([DEPS[2].isoformat()])])
    assert [(str(p.first), str(p.last)) for p in launch_periods(g)] == [
        ("2030-06-01", "2030-06-11"), ("2030-07-01", "2030-07-21"), ("2030-08-10", "2030-09-19")]


def _fig(df):
    fig = porkchop(df, title="t")
    readable(fig)
    return fig


def test_porkchop_units_of_other_objectives():
    df = synthetic("min_dv")
    fig = _fig(df)
    assert fig.axes[1].get_ylabel() == "delta-v [km/s]"
    g = porkchop_grid(df)
    np.testing.assert_allclose(np.nanmax(g.value), kms_from_v(df["objective"].max()))
    df["propellant_kg"] = df["objective"] * 1000.0
    assert _fig(df).axes[1].get_ylabel() == "propellant [kg]"
    df = synthetic("min_vinf")
    df["vinf_kms"] = df["objective"] * 100.0
    fig = _fig(df)
    assert fig.axes[1].get_ylabel() == "launch excess speed [km/s]"
    assert "best 1 km/s" in next(t for t in legend(fig) if t.startswith("1:"))
    # feasible: the feasible region (no colour scale); the mark is each period's shortest flight
    fig = _fig(synthetic("feasible"))
    assert len(fig.axes) == 1
    assert "feasible (a solution exists)" in legend(fig)
    np.testing.assert_allclose(stars(fig.axes[0]), [xy(0, 0), xy(7, 0)])
    (cells,) = [c for c in fig.axes[0].collections if c.get_gid() == "feasible-cells"]
    assert len(cells.get_paths()) == sum(not infeasible(i, j) and (i, j) not in OUTSIDE
                                         for i in range(12) for j in range(10))
    # a few cells far above the rest: levels end at the 90 % quantile, those cells in the top colour
    df = synthetic()
    df.loc[df["case"].isin(["c0_0", "c0_1", "c1_0"]), "objective"] = 1.0
    cf = next(c for c in _fig(df).axes[0].collections if getattr(c, "filled", False))
    assert cf.extend == "max" and cf.levels[-1] < accel_mm_s2_from_epsilon(0.1)
    # --color: another result column, in its unit
    fig = porkchop(synthetic(), column="epsilon")
    assert fig.axes[1].get_ylabel() == "thrust acceleration at 1 AU [mm/s^2]"


def test_physical_units_follow_the_tables_r0(tmp_path, figs):
    """Rows carry r0_au (optimize rows): at r0 = 1.524 AU the porkchop, the window plot and the
    findings convert eps and dv at that r0 (gravity mu/r0^2 is 2.32x weaker than at 1 AU) and
    say so; rows of different r0 have no one physical scale: drawn as eps, saying so."""
    df = synthetic()
    df["r0_au"] = 1.524
    fig = _fig(df)
    assert fig.axes[1].get_ylabel() == "thrust acceleration [mm/s^2]\nat 1.524 AU"
    g = porkchop_grid(df)
    np.testing.assert_allclose(np.nanmax(g.value), accel_mm_s2_from_epsilon(df["objective"].max(), 1.524))
    assert np.nanmax(g.value) < np.nanmax(porkchop_grid(synthetic()).value) / 2.3
    dv = synthetic("min_dv")
    dv["r0_au"] = 1.524
    np.testing.assert_allclose(np.nanmax(porkchop_grid(dv).value), kms_from_v(dv["objective"].max(), 1.524))
    df.to_csv(tmp_path / "w.csv", index=False)
    res = cli("plot", tmp_path / "w.csv", "--kind", "window", "-o", tmp_path / "w.png")
    assert res.exit_code == 0, res.output
    ax, cbar = figs[-1].axes
    assert cbar.get_ylabel() == "thrust acceleration [mm/s^2]\nat 1.524 AU"
    good = (df["status"] == "optimal") & df["valid"]
    np.testing.assert_allclose(ax.collections[0].get_array(),
                               accel_mm_s2_from_epsilon(df.loc[good, "objective"], 1.524))
    from astral.findings import summarize, summary_lines
    best = next(line for line in summary_lines(summarize(df)) if line.startswith("best valid row"))
    assert "thrust acceleration at 1.524 AU" in best
    # a trade study at that r0: target radii (r0 units) drawn in AU, facets and legends too
    from astral import plots
    rows = [{"model.epsilon": e, "target.radius": r, "case": f"{e}-{r}", "status": "optimal", "valid": True,
             "objective_name": "min_time", "objective": 100 * r / e, "t_days": 100 * r / e, "r0_au": 1.524}
            for e in (0.01, 0.02) for r in (1.2, 1.5, 1.8)]
    tfig = plots.trade(pd.DataFrame(rows))
    readable(tfig)
    tax = tfig.axes[0]
    assert tax.get_xlabel() == "target radius [AU]"
    np.testing.assert_allclose(sorted(set(np.concatenate([ln.get_xdata() for ln in tax.lines]))),
                               [1.2 * 1.524, 1.5 * 1.524, 1.8 * 1.524])
    df.loc[df.index[::2], "r0_au"] = 1.0                      # rows of two r0
    g = porkchop_grid(df)
    assert g.quantity.unit == "" and "r0 differs between rows" in g.quantity.label
    assert np.nanmax(g.value) <= df["objective"].max()            # eps itself, not mm/s^2


def test_porkchop_bad_input_is_exit_2_naming_file_and_column(tmp_path):
    png = tmp_path / "x.png"

    def run(df, *opts):
        p = tmp_path / "t.csv"
        df.to_csv(p, index=False)
        res = cli("plot", p, "--kind", "porkchop", *opts, "-o", png)
        assert res.exit_code == 2 and isinstance(res.exception, SystemExit), res.output
        assert str(p) in res.stderr and "Traceback" not in res.stderr
        return " ".join(res.stderr.split())
    window = synthetic()[lambda d: d["target.days"] == 400.0].drop(columns="target.days")
    err = run(window)
    assert "no target.days (or scanned target.arrival) column" in err and "departure x flight-time scan" in err and "--kind window" in err
    err = run(synthetic().drop(columns="departure"))
    assert "no departure column" in err
    bad = synthetic().astype({"target.days": object})
    bad.loc[5, "target.days"] = "soon"
    assert "column target.days, row 7: 'soon'" in run(bad)
    grid = pd.concat([synthetic().assign(**{"model.alpha": a}) for a in (0.0, 1.4)], ignore_index=True)
    grid = grid[["model.alpha"] + [c for c in grid.columns if c != "model.alpha"]]
    assert "also scans model.alpha (2 values)" in run(grid)
    assert "--color nope: not a numeric column" in run(synthetic(), "--color", "nope")
    one = synthetic()[lambda d: d["departure"] == DEPS[0].isoformat()]
    assert "at least 2 departure dates" in run(one)
    res = cli("plot", tmp_path / "t.csv", "--kind", "window", "--y", "days", "-o", png)
    assert res.exit_code == 2 and "--y applies to --kind porkchop" in res.stderr
    assert not png.exists()


def test_window_of_a_porkchop_scan_colours_in_mm_s2(tmp_path, figs):
    # --kind window keeps the per-date plot: one series per flight time, min_epsilon's colour
    # scale in the colour bar's unit (mm/s^2 at 1 AU), not epsilon
    df = synthetic()
    df.to_csv(tmp_path / "w.csv", index=False)
    res = cli("plot", tmp_path / "w.csv", "--kind", "window", "-o", tmp_path / "w.png")
    assert res.exit_code == 0, res.output
    ax, cbar = figs[0].axes
    assert cbar.get_ylabel() == "thrust acceleration at 1 AU [mm/s^2]"
    good = (df["status"] == "optimal") & df["valid"]
    np.testing.assert_allclose(ax.collections[0].get_array(), accel_mm_s2_from_epsilon(df.loc[good, "objective"]))


def test_porkchop_of_a_scan_written_by_run_scan(tmp_path, figs):
    # the table layout the scan writes for scenarios/sep-mars-2030-porkchop.yaml (departure x
    # target.days, scanned columns first), solved by a cheap stand-in: min_epsilon falls with the
    # flight time; the last departure has no solution
    import yaml
    from test_plots import ROOT

    from astral.scan import expand_cases, run_scan
    sc = yaml.safe_load((ROOT / "scenarios" / "sep-mars-2030-porkchop.yaml").read_text())

    def solve(s):
        d, t = s["departure"]["date"], s["target"]["days"]
        if d >= dt.date(2030, 12, 1):          # the scenario's last departure, 2030-12-28
            return {"status": "infeasible", "objective": float("nan"), "message": "not reachable"}
        e = 0.02 + 10.0 / t + 1e-4 * abs((d - dt.date(2030, 9, 29)).days)
        return {"status": "optimal", "objective": e, "epsilon": e, "t_days": float(t), "valid": True,
                "objective_name": "min_epsilon", "target_body": "mars"}
    out = tmp_path / "pc.csv"
    s = run_scan(expand_cases(sc), solve, out, quiet=True)
    df = pd.read_csv(out)
    assert s.total == len(df) == 7 * 4 and list(df.columns[:2]) == ["departure", "target.days"]
    res = cli("plot", out, "-o", tmp_path / "pc.png")
    assert res.exit_code == 0, res.output
    assert_png(tmp_path / "pc.png")
    ax = figs[0].axes[0]
    best = df.loc[pd.to_numeric(df["objective"]).idxmin()]
    x = date2num(np.datetime64(best["departure"]))
    np.testing.assert_allclose(stars(ax), [(x, x + best["target.days"])])
    assert best["departure"] == "2030-09-29" and best["target.days"] == 800


ARRS = [D0 + dt.timedelta(days=100 + 40 * k) for k in range(8)]     # the first ones precede late departures


def arrival_scan():
    """A departure x target.arrival scan (as astral scan writes it): pairs whose arrival is not
    after the departure are failed rows; eps smooth with its minimum at departure 5, arrival 5."""
    rows = []
    for i, d in enumerate(DEPS):
        for k, a in enumerate(ARRS):
            tof = (a - d).days
            row = {"departure": d.isoformat(), "target.arrival": a.isoformat(), "case": f"a{i}_{k}",
                   "status": "optimal", "objective": 0.01 + 0.002 * (i - 5) ** 2 + 0.003 * (k - 5) ** 2,
                   "t_days": float(tof), "valid": True, "validity": "ok", "objective_name": "min_epsilon",
                   "target_body": "mars", "arrival": a.isoformat()}
            if tof <= 0:
                row.update(status="failed", objective=np.nan, t_days=np.nan, valid=False,
                           message=f"ScenarioError: target.arrival: {a} is not after the departure date")
            rows.append(row)
    return pd.DataFrame(rows)


def test_porkchop_of_a_departure_x_arrival_scan(tmp_path, figs):
    """scan.grid: {target.arrival: [...]}: the cells are departure x arrival date, each one's
    flight time arrival - departure; on the arrival map the cells are rectangles (on the
    flight-time map sheared), the failed pairs (arrival not after departure) blank, the best cell
    marked with its flight time."""
    df = arrival_scan()
    g = porkchop_grid(df)
    assert g.axis == "arrival" and g.tof.shape == (12, 8)
    assert g.tof[3, 2] == (ARRS[2] - DEPS[3]).days
    assert not g.feasible[g.tof <= 0].any() and g.feasible[g.tof > 0].all()
    (lp,) = launch_periods(g)
    assert lp.best == (5, 5)
    csv = tmp_path / "arr.csv"
    df.to_csv(csv, index=False)
    for y, shear in (("arrival", 0.0), ("days", -1.0)):
        figs.clear()
        res = cli("plot", csv, "--y", y, "-o", tmp_path / f"arr_{y}.png")     # porkchop is the default kind
        assert res.exit_code == 0, res.output
        assert_png(tmp_path / f"arr_{y}.png")
        ax = figs[0].axes[0]
        x5, a5 = date2num(np.datetime64(DEPS[5])), date2num(np.datetime64(ARRS[5]))
        np.testing.assert_allclose(stars(ax), [(x5, a5 if y == "arrival" else a5 - x5)])
        (best,) = [t for t in legend(figs[0]) if "launch period" in t]
        assert f"(departure {DEPS[5]}, {(ARRS[5] - DEPS[5]).days} days)" in best
        assert filled_at(ax, *stars(ax)[0])
        # a failed pair (arrival before departure) is not filled
        x11, a0 = date2num(np.datetime64(DEPS[11])), date2num(np.datetime64(ARRS[0]))
        assert not filled_at(ax, x11, a0 if y == "arrival" else a0 - x11)
        assert any("blank: failed" in t for t in legend(figs[0]))
        assert ax.get_ylabel() == ("arrival date [UTC]" if y == "arrival" else "time of flight (fixed) [days]")


def test_porkchop_title_says_a_3d_map():
    """A map against the planet's real position (frame 3-D rows, target.planar: false) says so in
    its title; a planar one does not."""
    df = synthetic()
    assert "3-D" not in _fig(df).get_suptitle()
    df["frame"] = "3-D"
    assert "porkchop to Mars (3-D: its real position)" in _fig(df).get_suptitle()
