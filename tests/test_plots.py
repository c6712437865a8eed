"""`astral plot`: launch windows from scan tables with dates, faceted trade studies from
scan tables without, trajectories / element histories from propagate tables, the
analytic-vs-numeric overlay from a scenario; bad input is exit 2.  Every figure is checked
for readability on the drawn matplotlib objects: labels with units, one legend entry per
marker kind, no text overlapping another text or leaving the figure, legends off the data."""
import datetime as dt
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from click.testing import CliRunner
from matplotlib.collections import PathCollection
from matplotlib.image import imread

from astral import plots, tradeplot
from astral.cli import main
from astral.scan import expand_cases, run_scan

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def fake_solve(sc):
    """A cheap stand-in for a planet scan's solver: flight time depends on the date and eps;
    eps = 0.01 with a departure in the second half of January is 'infeasible'."""
    d, eps = sc["departure"]["date"], sc["model"]["epsilon"]
    t = 300.0 + 3.0 * (d - dt.date(2030, 1, 1)).days - 5000.0 * eps
    if eps == 0.01 and d.day > 15:
        return {"status": "infeasible", "objective": float("nan"), "t_days": float("nan"),
                "message": "target not reachable"}
    return {"status": "optimal", "objective": t, "t_days": t, "epsilon": eps}


@pytest.fixture(scope="module")
def scan_csv(tmp_path_factory):
    sc = {"name": "pork", "model": {"alpha": 1.4, "epsilon": 0.02}, "thrust": {"angle_deg": 0},
          "departure": {"body": "earth"}, "target": {"radius": 1.524},
          "scan": {"departure": {"start": dt.date(2030, 1, 1), "stop": dt.date(2030, 1, 31), "step_days": 3},
                   "grid": {"model.epsilon": [0.01, 0.02, 0.03]}}}
    out = tmp_path_factory.mktemp("scan") / "pork.csv"
    s = run_scan(expand_cases(sc), fake_solve, out, quiet=True)
    assert s.total == 33 and s.counts == {"infeasible": 6, "optimal": 27}   # 11 dates x 3; eps 0.01 on 16..31 Jan
    return out


def capture_saves(monkeypatch, keep):
    """Patch plots.save: every figure saved is checked by readable() and keep(fig) (read before
    the figure is closed) is appended to the list returned."""
    out = []
    real = plots.save

    def save(fig, path):
        readable(fig)
        out.append(keep(fig))
        return real(fig, path)
    monkeypatch.setattr(plots, "save", save)
    return out


@pytest.fixture
def captured(monkeypatch):
    """The figures plot_file saves (their axes' data read before the figure is closed)."""
    return capture_saves(monkeypatch, lambda fig: [
        {"lines": [(ln.get_label(), ln.get_xdata(), ln.get_ydata()) for ln in ax.get_lines()],
         "offsets": [c.get_offsets() for c in ax.collections],
         "colors": [c.get_array() for c in ax.collections],
         "ylabel": ax.get_ylabel(), "xlabel": ax.get_xlabel(), "title": ax.get_title(),
         "visible": ax.get_visible(), "legend": legend_labels(fig)} for ax in fig.axes])


def assert_png(path):
    """A real, non-blank PNG image."""
    assert path.read_bytes()[:8] == PNG_MAGIC
    img = imread(path)
    assert img.ndim == 3 and min(img.shape[:2]) > 300
    rgb = img[..., :3]
    assert (rgb < 0.5).any() and rgb.std() > 0.01   # something is drawn on the white canvas


ROOT = Path(__file__).resolve().parent.parent


def texts(fig):
    """The visible, non-empty text artists of a drawn figure (labels, titles, legends, and the
    tick labels matplotlib draws: those of ticks inside the axis' view interval)."""
    from matplotlib.text import Text
    ticks, drawn = set(), []
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            tol = 1e-9 * max(abs(lo), abs(hi), 1.0)
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                ticks.update({id(tick.label1), id(tick.label2)})
                if ax.get_visible() and lo - tol <= tick.get_loc() <= hi + tol:
                    drawn += [lab for lab in (tick.label1, tick.label2) if lab.get_visible()]
    out = [t for t in drawn if t.get_text().strip()]
    for t in fig.findobj(Text):
        if id(t) in ticks or not t.get_visible() or not t.get_text().strip():
            continue
        if t.axes is not None and not t.axes.get_visible():
            continue
        out.append(t)
    return out


def legend_labels(fig):
    return [t.get_text() for lg in fig.legends + [a.get_legend() for a in fig.axes if a.get_legend()]
            for t in lg.get_texts()]


def readable(fig):
    """After drawing: no two texts overlap, every text is inside the figure, and no figure
    legend covers an axes (legends sit outside the data). Returns the texts."""
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    fb = fig.bbox
    boxes = [(t, t.get_window_extent(r)) for t in texts(fig)]
    for t, b in boxes:
        assert b.x0 >= fb.x0 - 1 and b.y0 >= fb.y0 - 1 and b.x1 <= fb.x1 + 1 and b.y1 <= fb.y1 + 1, \
            f"text {t.get_text()!r} leaves the figure"
    for i, (t1, b1) in enumerate(boxes):
        for t2, b2 in boxes[i + 1:]:
            ov = min(b1.x1, b2.x1) - max(b1.x0, b2.x0), min(b1.y1, b2.y1) - max(b1.y0, b2.y0)
            assert not (ov[0] > 1 and ov[1] > 1), f"texts overlap: {t1.get_text()!r} and {t2.get_text()!r}"
    for ax in fig.axes:   # every marker inside its axes (nothing clipped or off the limits)
        for c in ax.collections:
            offs = c.get_offsets()
            if not ax.get_visible() or not len(offs) or not isinstance(c, PathCollection):   # scatter
                continue
            pts = c.get_offset_transform().transform(offs)
            bb = ax.bbox
            inside = ((pts[:, 0] >= bb.x0 - 1) & (pts[:, 0] <= bb.x1 + 1) & (pts[:, 1] >= bb.y0 - 1)
                      & (pts[:, 1] <= bb.y1 + 1))
            assert inside.all(), f"{(~inside).sum()} markers outside the axes"
    for lg in fig.legends:
        lb = lg.get_window_extent(r)
        for ax in fig.axes:
            if ax.get_visible():
                assert not lb.overlaps(ax.bbox), "a figure legend covers an axes"
    return [t for t, _ in boxes]


def assert_units(label):
    assert "[" in label and label.endswith("]"), f"no unit in {label!r}"


MARKER_KINDS = {"optimum (analytic, valid)", "optimum outside the analytic domain (valid = False)",
                "infeasible / failed: no solution (top band, at its x)",
                "refined optimum (exact, numeric shooting)"}


def kinds(legend):
    got = [t for t in legend if t in MARKER_KINDS or t.endswith(": no solution (top band, at its x)")]
    assert len(got) == len(set(got)), "a marker kind appears twice in the legend"
    return set(got)


# ------------------------------------------------------------------ launch window (per date)

def test_window_plot_from_scan_table(scan_csv, tmp_path, captured):
    png = tmp_path / "window.png"
    res = cli("plot", scan_csv, "-o", png)
    assert res.exit_code == 0, res.output
    assert res.stdout.strip() == str(png)
    assert_png(png)
    df = pd.read_csv(scan_csv)
    ok = df["status"] == "optimal"
    ax = captured[0][0]
    assert ax["ylabel"] == "flight time [days]" and ax["xlabel"].startswith("departure date")
    good, bad = ax["offsets"][0], ax["offsets"][1]
    # every optimal case is a point at its flight time; every infeasible one an x in the top band
    assert len(good) == ok.sum() == 27 and len(bad) == (~ok).sum() == 6
    np.testing.assert_array_equal(good[:, 1], df.loc[ok, "t_days"].to_numpy())
    assert np.all((bad[:, 1] > 0.9) & (bad[:, 1] < 1.0))   # axes fraction: the band, not a fake time
    # the objective is the flight time already on the y axis: no colour bar repeating it
    assert len(captured[0]) == 1
    assert kinds(ax["legend"]) == {"optimum (analytic, valid)", "infeasible / failed: no solution (top band, at its x)"}
    # the grid beside the dates (model.epsilon: 0.01, 0.02, 0.03) is one series per value, in the legend
    series = [t for t in ax["legend"] if t.startswith("thrust: ")]
    assert series == [f"thrust: {plots.ps.format_value('model.epsilon', e)}" for e in (0.01, 0.02, 0.03)]
    # one line per series through its optimal dates
    assert sorted(len(x) for _lab, x, _y in ax["lines"]) == sorted(
        ok[df["model.epsilon"] == e].sum() for e in (0.01, 0.02, 0.03))
    # no-solution dates outside the optimal ones are still inside the axes (readable() checks)
    edge = df.copy()
    first = edge.index[edge["departure"] == edge["departure"].min()]
    edge.loc[first, ["status", "objective", "t_days"]] = ["infeasible", np.nan, np.nan]
    edge.to_csv(tmp_path / "edge.csv", index=False)
    res = cli("plot", tmp_path / "edge.csv", "-o", tmp_path / "edge.png")
    assert res.exit_code == 0, res.output
    captured.pop()
    # --kind window names it; --kind porkchop needs a departure x flight-time scan (tests/test_porkchop.py)
    res = cli("plot", scan_csv, "--kind", "window", "-o", tmp_path / "window.png")
    assert res.exit_code == 0, res.output
    assert captured[1][0]["ylabel"] == ax["ylabel"] and [len(o) for o in captured[1][0]["offsets"]] == [27, 6]
    res = cli("plot", scan_csv, "--kind", "porkchop", "-o", tmp_path / "porkchop.png")
    assert res.exit_code == 2 and "departure x flight-time scan" in res.stderr and "--kind window" in res.stderr
    assert not (tmp_path / "porkchop.png").exists()


def test_window_shows_refined_times_invalid_rows_and_colours_other_objectives(scan_csv, tmp_path, captured):
    df = pd.read_csv(scan_csv)
    ok = df["status"] == "optimal"
    df["t_days_refined"] = np.where(ok, df["t_days"] * 0.97, np.nan)
    df["valid"] = np.where(np.arange(len(df)) % 3 == 0, False, True)
    df["objective_name"] = "min_dv"
    df["objective"] = np.where(ok, 2.0 + 0.01 * np.arange(len(df)), np.nan)   # km/s, not the y axis
    p = tmp_path / "refined.csv"
    df.to_csv(p, index=False)
    res = cli("plot", p, "-o", tmp_path / "r.png")
    assert res.exit_code == 0, res.output
    ax, cbar = captured[0]
    valid = ok & df["valid"]
    # valid points, invalid open points, refined diamonds (one per optimal row), no-solution x
    assert [len(o) for o in ax["offsets"]] == [valid.sum(), (ok & ~df["valid"]).sum(), ok.sum(), (~ok).sum()]
    np.testing.assert_allclose(ax["offsets"][2][:, 1], df.loc[ok, "t_days_refined"])
    np.testing.assert_allclose(np.asarray(ax["colors"][0]), df.loc[valid, "objective"])
    assert kinds(ax["legend"]) == MARKER_KINDS
    assert cbar["ylabel"] == "delta-v [km/s]"


# ------------------------------------------------------------------ trade studies (facets)

def synthetic_table(scenario, seed=0):
    """A results table with the columns of a scan of `scenario` (its scan.grid / scan.zip
    in the scan's order): flight time falling with eps, rising with the target radius;
    weak thrust to far targets 'infeasible'; every third optimal row outside the domain."""
    sc = yaml.safe_load(Path(scenario).read_text())
    from astral.scan import expand_cases
    rows = []
    for i, c in enumerate(expand_cases(sc)):
        s = c.scenario
        eps, alpha, r = s["model"]["epsilon"], s["model"]["alpha"], s["target"]["radius"]
        t = 60.0 * (r - 0.9) / eps ** 0.8 * (1 + 0.1 * alpha)
        row = dict({k: (str(v) if isinstance(v, list) else v) for k, v in c.scanned.items()},
                   case=c.id, objective_name="min_time", r_end=r)
        if t > 3000:
            row.update(status="infeasible", objective=3000.0, t_days=3000.0, valid=False,
                       validity="no solution (infeasible)")
        else:
            bad = i % 3 == 0
            row.update(status="optimal", objective=t, t_days=t, valid=not bad,
                       validity=("time of flight: eps*r^(2-alpha) exceeds 0.02; t is first-order accurate "
                                 f"(r is second-order up to 0.05) (from phi = {i / 7:.4g})") if bad else "ok")
        rows.append(row)
    return pd.DataFrame(rows)


def test_big_study_layout_facets_colour_scale_and_band(tmp_path, captured):
    # source of truth for the structure: scenarios/big-study.yaml's grid (4 alpha x 12 eps x 12 radii)
    big = ROOT / "scenarios" / "big-study.yaml"
    grid = yaml.safe_load(big.read_text())["scan"]["grid"]
    df = synthetic_table(big)
    assert len(df) == 576 and 0 < (df["status"] != "optimal").sum() < 576
    lay = tradeplot.choose_layout(df)
    assert (lay.x.keys, lay.color.keys, lay.facet.keys) == (("target.radius",), ("model.epsilon",),
                                                            ("model.alpha",))
    csv = tmp_path / "big-study.csv"
    df.to_csv(csv, index=False)
    res = cli("plot", csv, "-o", tmp_path / "big.png")
    assert res.exit_code == 0, res.output
    assert_png(tmp_path / "big.png")
    *panels, cbar = captured[0]
    assert len(panels) == len(grid["model.alpha"]) == 4   # one facet per alpha
    assert [p["title"] for p in panels] == [f"alpha = {a:g}" for a in grid["model.alpha"]]
    for p in panels:
        assert p["xlabel"] in ("", "target radius [AU]") and p["ylabel"] in ("", "flight time [days]")
    assert panels[-1]["xlabel"] == "target radius [AU]" and panels[0]["ylabel"] == "flight time [days]"
    assert cbar["ylabel"] == "thrust acceleration at 1 AU [mm/s^2]"
    assert kinds(panels[0]["legend"]) == MARKER_KINDS - {"refined optimum (exact, numeric shooting)"}
    # every no-solution row is an x in its panel's top band (axes fraction), at its radius
    ok = df["status"] == "optimal"
    for p, a in zip(panels, grid["model.alpha"]):
        n_bad = (~ok & (df["model.alpha"] == a)).sum()
        bands = [o for o in p["offsets"] if len(o) and np.all((o[:, 1] > 0.9) & (o[:, 1] < 1.0))]
        assert sum(len(o) for o in bands) == n_bad
        drawn = sum(len(o) for o in p["offsets"]) - n_bad
        assert drawn == (ok & (df["model.alpha"] == a)).sum()


def test_trade_study_zip_is_one_categorical_dimension(tmp_path, captured):
    # scenarios/trade-alpha-eps.yaml: grid alpha x eps, zip (thrust.angle_deg, optimize.vary) = steering
    # (two of its three alphas and eps values: 12 cases, 4 NLP shapes instead of 6; eps = 0.002 keeps
    # its rows out of reach)
    sc = yaml.safe_load((ROOT / "scenarios" / "trade-alpha-eps.yaml").read_text())
    sc["scan"]["grid"] = {"model.alpha": [0, 2], "model.epsilon": [0.002, 0.05]}
    trade = tmp_path / "trade-alpha-eps.yaml"
    trade.write_text(yaml.safe_dump(sc, sort_keys=False))
    zipped = sc["scan"]["zip"]
    res = cli("scan", trade, "-o", tmp_path, "-q")
    assert res.exit_code == 0, res.output
    csv = tmp_path / "trade-alpha-eps.csv"
    df = pd.read_csv(csv)
    dims = tradeplot.dimensions(df)
    assert [d.keys for d in dims] == [("model.alpha",), ("model.epsilon",), ("thrust.angle_deg", "optimize.vary")]
    res = cli("plot", csv, "-o", tmp_path / "trade.png")
    assert res.exit_code == 0, res.output
    *panels, cbar = captured[0]
    assert len(panels) == len(zipped["thrust.angle_deg"]) == 3   # a panel per steering strategy
    assert [p["title"] for p in panels] == ["angle 0 deg, optimized angle_deg", "angle 30 deg, optimized none",
                                            "angle 60 deg, optimized none"]
    assert panels[0]["xlabel"] == "thrust acceleration at 1 AU [mm/s^2]"
    assert cbar["ylabel"] == "power law alpha (thrust ~ r^-alpha)"
    ok = (df["status"] == "optimal").to_numpy()
    # x positions are the accelerations of the rows (eps x 5.93 mm/s^2 at 1 AU)
    xs = np.concatenate([o[:, 0] for p in panels for o in p["offsets"] if len(o)])
    from astral.constants import accel_mm_s2_from_epsilon
    np.testing.assert_allclose(np.sort(xs), np.sort(accel_mm_s2_from_epsilon(df["model.epsilon"].to_numpy())))
    assert sum(len(o) for p in panels for o in p["offsets"]) == len(df) and (~ok).sum() > 0


def test_layout_options_and_their_errors(tmp_path, captured):
    df = synthetic_table(ROOT / "scenarios" / "big-study.yaml")
    csv = tmp_path / "big.csv"
    df.to_csv(csv, index=False)
    res = cli("plot", csv, "--x", "model.epsilon", "--color", "target.radius", "--facet", "none",
              "-o", tmp_path / "a.png")
    assert res.exit_code == 0, res.output
    panel, cbar = captured[0]
    # one panel (facets refused): the remaining key, alpha, is overlaid
    assert panel["xlabel"] == "thrust acceleration at 1 AU [mm/s^2]" and cbar["ylabel"] == "target radius [AU]"
    res = cli("plot", csv, "--x", "model.alpha", "--facet", "target.radius", "-o", tmp_path / "b.png")
    assert res.exit_code == 0, res.output
    assert sum(p["visible"] for p in captured[1][:-1]) == 12   # a panel per target radius
    res = cli("plot", csv, "--x", "nope", "-o", tmp_path / "c.png")
    assert res.exit_code == 2 and "not a scanned column" in res.stderr and "model.alpha" in res.stderr
    res = cli("plot", csv, "--x", "model.alpha", "--color", "model.alpha", "-o", tmp_path / "c.png")
    assert res.exit_code == 2 and "different" in res.stderr
    res = cli("plot", csv, "--kind", "window", "--x", "model.alpha", "-o", tmp_path / "c.png")
    assert res.exit_code == 2
    assert not (tmp_path / "c.png").exists()


def test_no_solution_marker_names_other_statuses(tmp_path, captured):
    # contract extension: status outside_domain is never optimal; it is a no-solution row too
    df = synthetic_table(ROOT / "scenarios" / "trade-alpha-eps.yaml")
    df.loc[0, "status"] = "outside_domain"
    df.to_csv(tmp_path / "t.csv", index=False)
    res = cli("plot", tmp_path / "t.csv", "-o", tmp_path / "t.png")
    assert res.exit_code == 0, res.output
    # eps = 0.002 rows are infeasible in the synthetic table (t > 3000 days), row 0 outside_domain
    assert "infeasible / outside_domain: no solution (top band, at its x)" in kinds(captured[0][0]["legend"])


def test_objective_plot_from_optimize_table(tmp_path, captured):
    # an `astral optimize` table: no scanned column, so the objective against the row
    sc = {"name": "opt", "model": {"alpha": 1.4, "epsilon": 0.05}, "thrust": {"angle_deg": 0},
          "initial": {"circular": True}, "target": {"radius": 1.524, "max_days": 2500},
          "optimize": {"objective": "min_time", "vary": ["angle_deg"], "bounds": {"angle_deg": [-60, 60]}}}
    y = tmp_path / "opt.yaml"
    y.write_text(yaml.safe_dump(sc))
    csv = tmp_path / "opt.csv"
    res = cli("optimize", y, "-o", csv)
    assert res.exit_code == 0, res.output
    df = pd.read_csv(csv)
    assert "departure" not in df and df["status"].eq("optimal").all()
    bad = pd.concat([df, df.assign(status="failed", objective=np.nan, t_days=np.nan)], ignore_index=True)
    bad.to_csv(tmp_path / "bad.csv", index=False)
    res = cli("plot", tmp_path / "bad.csv", "-o", tmp_path / "bad.png")
    assert res.exit_code == 0, res.output
    assert_png(tmp_path / "bad.png")
    (ax,) = captured[0]
    assert ax["xlabel"].startswith("case") and ax["ylabel"] == "flight time [days]"
    pts = np.concatenate([o for o in ax["offsets"]])
    # the optimum at row 0 (its objective); the failed row an x in the top band at row 1
    assert sorted(map(tuple, pts[:, :1])) == [(0.0,), (1.0,)]
    assert pts[pts[:, 0] == 0.0][0, 1] == df["objective"].iloc[0] and 0.9 < pts[pts[:, 0] == 1.0][0, 1] < 1.0
    res = cli("plot", csv, "--kind", "porkchop", "-o", tmp_path / "p.png")
    assert res.exit_code == 2 and "departure" in res.stderr


# ------------------------------------------------------------------ trajectories, elements

def propagate_scenario(tmp_path):
    sc = {"name": "spiral", "model": {"alpha": 1.4, "epsilon": 0.005}, "thrust": {"angle_deg": 0},
          "initial": {"circular": True}, "propagate": {"revs": 3, "points": 300}}
    p = tmp_path / "spiral.yaml"
    p.write_text(yaml.safe_dump(sc))
    return p


def test_trajectory_and_elements_from_propagate_table(tmp_path, captured):
    csv = tmp_path / "spiral.csv"
    res = cli("propagate", propagate_scenario(tmp_path), "--method", "numeric", "-o", csv)
    assert res.exit_code == 0, res.output
    df = pd.read_csv(csv)
    res = cli("plot", csv, "-o", tmp_path / "traj.png")
    assert res.exit_code == 0, res.output
    assert_png(tmp_path / "traj.png")
    ax = captured[0][0]
    (_label, x, y), = [ln for ln in ax["lines"] if ln[0] == "spiral"]
    # the drawn curve is the table's r(phi) in the plane, in AU (r0 = 1 AU here: x = r cos phi)
    np.testing.assert_allclose(x, df["r_au"] * np.cos(df["phi"]), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(y, df["r_au"] * np.sin(df["phi"]), rtol=1e-12, atol=1e-12)
    assert_units(ax["xlabel"].split(" (")[0]) and assert_units(ax["ylabel"])
    res = cli("plot", csv, "--kind", "elements", "-o", tmp_path / "el.png")
    assert res.exit_code == 0, res.output
    assert_png(tmp_path / "el.png")
    el = captured[1]
    assert [a["ylabel"] for a in el] == ["eccentricity e", "argument of periapsis omega [deg]",
                                         "inverse semi-latus rectum f [1/r0]"]
    assert el[-1]["xlabel"] == "polar angle phi [rad]"
    np.testing.assert_array_equal(el[0]["lines"][0][2], df["e"].to_numpy())


def test_overlay_from_scenario(tmp_path, captured):
    png = tmp_path / "overlay.png"
    res = cli("plot", propagate_scenario(tmp_path), "-o", png)
    assert res.exit_code == 0, res.output
    assert_png(png)
    lines = {lab: (x, y) for lab, x, y in captured[0][0]["lines"]}
    num = lines["numeric (exact equations)"]
    (ana_label,) = [k for k in lines if k.startswith("analytic")]
    ana = lines[ana_label]
    r_num, r_ana = np.hypot(*num), np.hypot(*ana)
    assert len(r_num) == len(r_ana) == 300
    # the analytic curve is drawn on the numeric phi grid: second approximation, error
    # O(eps^2) in r/r_num; measured max 3.6e-4 = 14 eps^2 at eps = 0.005 over 3 revs
    # (1.5e-3 at eps 0.01, 7.3e-3 at 0.02: ~4x per doubling of eps); bound 1e-3 = 40 eps^2.
    # A curve on another grid, or not from this scenario, misses by O(r - 1) ~ 0.1.
    assert np.max(np.abs(r_ana - r_num) / r_num) < 1e-3
    assert 1.15 < r_num[-1] < 1.3   # it spirals out: r = 1.2215 at 3 revs (numeric, same run)
    # the Earth's orbit (1 AU) is drawn as a reference circle, named in the legend
    assert np.allclose(np.hypot(*lines["Earth orbit (1 AU)"]), 1.0)
    assert "Earth orbit (1 AU)" in captured[0][0]["legend"]


def test_planet_scenario_shows_departure_and_arrival_planets(tmp_path, captured):
    # scenarios/sep-mars-2030.yaml departs from the Earth on 2030-07-01 with a launch excess
    # speed (velocity only): the Earth marker sits at the trajectory's first point
    res = cli("plot", ROOT / "scenarios" / "sep-mars-2030.yaml", "-o", tmp_path / "m.png")
    assert res.exit_code == 0, res.output
    ax = captured[0][0]
    lines = {lab: (x, y) for lab, x, y in ax["lines"]}
    (earth,) = [k for k in lines if k.startswith("Earth at departure 2030-07-01")]
    (mars,) = [k for k in lines if k.startswith("Mars at ")]
    x0, y0 = lines["numeric (exact equations)"][0][0], lines["numeric (exact equations)"][1][0]
    np.testing.assert_allclose([lines[earth][0][0], lines[earth][1][0]], [x0, y0], atol=1e-9)
    # the Mars marker lies on Mars' orbit (1.38-1.67 AU: a = 1.524, e = 0.093)
    assert 1.38 < np.hypot(lines[mars][0][0], lines[mars][1][0]) < 1.67
    assert {"Earth orbit (1 AU)", "Mars orbit (1.524 AU)", "Sun"} <= set(ax["legend"])
    assert_units(ax["ylabel"])


def test_body_labels_on_the_drawing_do_not_overlap():
    # departure and arrival planets a few pixels apart, one at the Sun's side, one at the edge:
    # each named at its marker, no label over another, the Sun or the axes' edge (readable)
    from astral.problem import Trajectory
    phi = np.linspace(0, 3, 50)
    tr = Trajectory(phi=phi, u=1 / (1 + 0.2 * phi), du=0 * phi, k=0 * phi + 1, t=phi, psi=0 * phi, dpsi=0 * phi,
                    method="x")
    bodies = [("Earth at departure", 1.0, 0.0, "earth", "Earth 2030-07-01"),
              ("Mars at arrival", 1.0, 0.03, "mars", "Mars 2031-01-01"), ("Venus", 0.05, 0.0, "venus")]
    fig = plots.trajectory([("t", tr)], 1.0, ["earth", "mars"], bodies=bodies)
    drawn = {t.get_text(): t for t in readable(fig) if t in fig.axes[0].texts}
    assert set(drawn) == {"Earth 2030-07-01", "Mars 2031-01-01", "Venus"}
    assert [drawn[b[-1] if len(b) == 5 else "Venus"].xy for b in bodies] == [(1.0, 0.0), (1.0, 0.03), (0.05, 0.0)]


# ------------------------------------------------------------------ thesis figures

def test_thesis_figures_have_units_titles_and_notes():
    from astral import figures
    fig = figures.fig_elements(2, 0.0, False)
    texts_ = [t.get_text() for t in readable(fig)]
    axes = fig.axes
    assert [a.get_ylabel() for a in axes] == ["eccentricity e", "argument of periapsis omega [deg]",
                                              "f = 1/p, inverse semi-latus rectum [1/r0]"]
    assert all(a.get_xlabel() == "slow angle phitilde = eps phi [rad]" for a in axes)
    assert fig.get_suptitle().startswith("Fig. 2.") and "e0 = 0.1" in fig.get_suptitle()
    # transverse thrust: omega is flat for every alpha, and the panel says why
    assert any("transverse thrust (zeta = 0)" in t for t in texts_)
    assert all(np.allclose(ln.get_ydata()[np.isfinite(ln.get_ydata())], 0.0) for ln in axes[1].get_lines())
    fig3 = figures.fig_elements(3, 45.0, False)
    readable(fig3)
    assert any("alpha = 2: omega constant" in t.get_text() for t in fig3.axes[1].texts)
    fig8 = figures.fig_trajectories(8, [ROOT / "scenarios" / "thesis-fig8.yaml"], "first", "test")
    readable(fig8)
    ax = fig8.axes[0]
    assert ax.get_xlabel() == "x = r cos phi [r0]" and ax.get_ylabel() == "y = r sin phi [r0]"
    assert "thesis-fig8" in ax.get_title() and fig8.get_suptitle().startswith("Fig. 8.")


def test_bad_input_is_exit_2_and_writes_nothing(tmp_path, scan_csv):
    png = tmp_path / "x.png"
    res = cli("plot", tmp_path / "missing.csv", "-o", png)
    assert res.exit_code == 2 and "no such file" in res.stderr
    other = tmp_path / "other.csv"
    other.write_text("a,b\n1,2\n")
    res = cli("plot", other, "-o", png)
    assert res.exit_code == 2 and "not a scan/optimize or propagate table" in res.stderr
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    res = cli("plot", empty, "-o", png)
    assert res.exit_code == 2 and "cannot read" in res.stderr
    res = cli("plot", scan_csv, "--kind", "trajectory", "-o", png)
    assert res.exit_code == 2 and "propagate table" in res.stderr
    assert not png.exists()


def test_help_names_window_and_porkchop():
    res = cli("plot", "--help")
    text = " ".join(res.stdout.split())
    assert "window: flight time per departure date" in text and "porkchop: contours of the objective" in text
    assert "--y [arrival|days]" in text
    res = cli("--help")
    line = next(ln for ln in res.stdout.splitlines() if ln.strip().startswith("figures"))
    assert "Figs." not in line and "2-9" in line


def test_plot_library_does_not_import_the_cli(tmp_path):
    # design standard: the library never imports the CLI; plot_file raises its own error
    import subprocess
    import sys
    code = ("import sys, astral.plots as p\n"
            "try:\n    p.plot_file(sys.argv[1])\nexcept p.PlotInputError as e:\n    print('error:', e)\n"
            "print('astral.cli' in sys.modules)")
    bad = tmp_path / "x.csv"
    bad.write_text("a,b\n1,2\n")
    out = subprocess.run([sys.executable, "-c", code, str(bad)], capture_output=True, text=True, cwd=ROOT,
                         check=True).stdout.split("\n")
    assert out[0].startswith("error:") and "not a scan/optimize or propagate table" in out[0]
    assert out[1] == "False"


def test_style_is_applied_per_figure_not_globally(scan_csv):
    # standards: no module-level mutable state; astral's rcParams only inside its figures
    import matplotlib

    from astral import plotstyle
    before = dict(matplotlib.rcParams)
    fig = plots.window(pd.read_csv(scan_csv))
    assert dict(matplotlib.rcParams) == before
    ax = fig.axes[0]
    assert ax.xaxis.label.get_fontsize() == plotstyle.RC["axes.labelsize"]
    assert ax.xaxis.get_gridlines()[0].get_visible()   # the style's grid, drawn in this figure
    with pytest.raises(TypeError):
        plotstyle.RC["font.size"] = 20   # the style tables are read-only
