"""Porkchop plots: a departure x flight-time scan (``scan.departure`` x ``scan.grid:
{target.days: [...]}``) or a departure x arrival-date scan (``scan.departure`` x ``scan.grid:
{target.arrival: [...]}``; a pair whose arrival is not after its departure is a failed row, a
blank cell), one row per cell, as a launch-period contour map.

    grid = porkchop_grid(df)                      # PorkchopError (a ValueError) on a table without
    fig = porkchop(df, title="mars", y="arrival")  # the departure x target.days structure

Filled contours of the quantity (the objective in physical units: thrust acceleration
[mm/s^2 at r0] for min_epsilon, delta-v [km/s] or propellant [kg] for min_dv, launch
excess speed [km/s] for min_vinf, flight time [days] otherwise) over departure x arrival
date (arrival = departure + target.days) or departure x flight time, with labelled contour
lines, dashed lines of constant flight time (arrival map), infeasible / failed / missing
cells blank, cells outside the analytic domain (status outside_domain, or valid False:
the analytic numbers) hatched, and the best cell of every launch period (a run of
consecutive departure dates with a feasible cell) marked and numbered. Where a row was
refined to an exact trajectory (valid_refined True) its refined value is drawn.

Speeds and accelerations are converted at the table's reference radius (its rows' r0_au:
plotstyle.table_r0; 1 AU, the scenario default, labelled "at 1 AU"); a table whose rows have
different r0 is drawn in the nondimensional eps (and dv) instead, saying so.
"""
import dataclasses

import numpy as np
import pandas as pd

from . import plotstyle as ps
from .constants import kms_from_v
from .tables import FRAME_3D
from .tradeplot import counts_line, scanned_columns, valid_mask

DAYS = "target.days"
ARRIVAL = "target.arrival"      # a departure x arrival-date scan (scan.grid: {target.arrival: [...]})
Y_AXES = ("arrival", "days")
HATCH = "////"
FEASIBLE_COLOR = "#9ecae1"      # the fill of a `feasible` map (no quantity to contour)
MARKER = {"marker": "*", "s": 170, "c": "#D55E00", "edgecolors": "k", "linewidths": 0.8, "zorder": 6}
N_LEVELS = 10                   # about this many filled contour levels (nice numbers)
CAP_QUANTILE, CAP_RATIO = 0.9, 2.0   # levels end at the 90 % quantile when the range is > 2x its span


class PorkchopError(ValueError):
    """A table that is not a departure x flight-time scan (message names the column)."""


@dataclasses.dataclass(frozen=True)
class Quantity:
    """What the map shows: a table column, its refined twin, a factor to the label's unit."""
    column: str | None           # None: a `feasible` map (feasible region only)
    label: str
    unit: str
    factor: float = 1.0

    @property
    def refined(self):
        return None if self.column is None else f"{self.column}_refined"


@dataclasses.dataclass(frozen=True)
class PorkchopGrid:
    """A scan as cells (departure i, second axis j): sorted axes and per-cell arrays. The second
    axis is the scanned flight time (axis "days": target.days) or arrival date (axis "arrival":
    target.arrival); tof is every cell's flight time [days] either way."""
    departures: np.ndarray       # datetime64[D], sorted, unique
    second: np.ndarray           # float days or datetime64[D] arrival dates, sorted, unique
    axis: str                    # "days" or "arrival": what `second` is
    tof: np.ndarray              # (n_dep, n_second) flight time [days] of each cell
    value: np.ndarray            # (n_dep, n_second) shown value in the quantity's unit; NaN: none
    status: np.ndarray           # (n_dep, n_second) object: the row's status, "" for a missing cell
    feasible: np.ndarray         # optimal with a value (the contoured cells)
    outside: np.ndarray          # outside_domain, or optimal with valid False (the analytic numbers)
    trusted: np.ndarray          # feasible and valid (or refined exact)
    refined: np.ndarray          # the value drawn is the exact refined one
    quantity: Quantity

    @property
    def days(self):
        """The scanned flight times (a departure x target.days scan; None for an arrival scan)."""
        return self.second if self.axis == "days" else None

    @property
    def blank(self):
        """Cells with no solution drawn: infeasible, failed, missing (not computed)."""
        return ~self.feasible & ~self.outside

    @property
    def missing(self):
        return self.status == ""


def _objective_name(df):
    if "objective_name" in df and df["objective_name"].notna().any():
        return str(df["objective_name"].dropna().iloc[0])
    return None


def choose_quantity(df, column=None):
    """The Quantity drawn for a table (``column``: a result column chosen by the user)."""
    r0 = ps.table_r0(df)                       # the table's r0: epsilon's and dv's physical scale
    eps_factor, eps_label, eps_unit = ps.eps_unit(r0)
    dv = ("delta-v", "km/s", float(kms_from_v(1.0, r0))) if r0 is not None else \
        ("delta-v (in units of the circular speed at r0; r0 differs between rows)", "", 1.0)
    name = _objective_name(df)
    if column is not None:
        if column not in df or pd.to_numeric(df[column], errors="coerce").notna().sum() == 0:
            numeric = [c for c in df.columns if c not in scanned_columns(df)
                       and pd.to_numeric(df[c], errors="coerce").notna().any()]
            raise PorkchopError(f"--color {column}: not a numeric column of this table (e.g. "
                                f"{', '.join(numeric[:8])})")
        if column in ("epsilon", "model.epsilon") or (column == "objective" and name == "min_epsilon"):
            return Quantity(column, eps_label, eps_unit, eps_factor)
        if column == "dv" or (column == "objective" and name == "min_dv"):
            return Quantity(column, *dv)
        if column == "objective":
            q, u = ps.OBJECTIVES.get(name or "", (f"objective ({name})" if name else "objective", ""))
            return Quantity(column, q, u)
        q, u = ps.COLUMNS.get(column, (column, ""))
        return Quantity(column, q, u)
    if name == "min_epsilon":
        return Quantity("objective", eps_label, eps_unit, eps_factor)
    if name == "min_dv":
        if "propellant_kg" in df:
            return Quantity("propellant_kg", "propellant", "kg")
        if "dv_kms" in df:
            return Quantity("dv_kms", "delta-v", "km/s")
        return Quantity("objective", *dv)
    if name == "min_vinf":           # the objective is the launch excess speed in km/s
        return Quantity("vinf_kms" if "vinf_kms" in df else "objective", "launch excess speed", "km/s")
    if name == "feasible":
        return Quantity(None, "feasible", "")
    if "t_days" in df:
        return Quantity("t_days", "flight time", "days")
    q, u = ps.OBJECTIVES.get(name or "", ("objective", ""))
    return Quantity("objective", q, u)


def _truthy(s):
    return s.astype(str).str.lower().isin(["true", "1", "1.0"]).to_numpy()


def _dates(col):
    d = pd.to_datetime(col, errors="coerce")
    return d, (d.dt.tz_localize(None) if d.dt.tz is not None else d)


def porkchop_grid(df, column=None):
    """The cells of a departure x target.days (or departure x target.arrival) scan ->
    PorkchopGrid. Irregular grids (missing cells of a partial scan, uneven steps) are cells of
    the union of the axes; a cell given twice keeps its last row. Raises PorkchopError naming the
    missing or bad column."""
    need = (f"a departure x flight-time scan (scan.departure x scan.grid: {{{DAYS}: [...]}}) or a departure x "
            f"arrival-date scan (scan.departure x scan.grid: {{{ARRIVAL}: [...]}})")
    if "departure" not in df:
        raise PorkchopError(f"no departure column: a porkchop needs {need}")
    scanned = scanned_columns(df)
    key = DAYS if DAYS in df else ARRIVAL if ARRIVAL in df and ARRIVAL in scanned else None
    if key is None:
        raise PorkchopError(f"no {DAYS} (or scanned {ARRIVAL}) column: a porkchop needs {need}; this table has "
                            "one row per departure date: use --kind window")
    dep, dep_naive = _dates(df["departure"])
    if key == DAYS:
        days = pd.to_numeric(df[DAYS], errors="coerce")
        checks = (("departure", dep.isna(), "an ISO date"), (DAYS, ~(days > 0), "a flight time > 0 [days]"))
    else:
        arr, arr_naive = _dates(df[ARRIVAL])
        checks = (("departure", dep.isna(), "an ISO date"), (ARRIVAL, arr.isna(), "an ISO date"))
    for col, bad, what in checks:
        if bad.any():
            i = int(np.flatnonzero(bad.to_numpy())[0])
            raise PorkchopError(f"column {col}, row {i + 2}: {df[col].iloc[i]!r} is not {what}")
    other = [c for c in scanned if c != key and df[c].astype(str).nunique() > 1]
    if other:
        raise PorkchopError(f"a porkchop is one departure x {key} map; the table also scans "
                            + ", ".join(f"{c} ({df[c].astype(str).nunique()} values)" for c in other)
                            + ": plot the rows of one value (or --kind objective)")
    q = choose_quantity(df, column)
    dep = dep_naive.to_numpy().astype("datetime64[D]")
    deps, di = np.unique(dep, return_inverse=True)
    if key == DAYS:
        tofs, ti = np.unique(days.to_numpy(float), return_inverse=True)
        tof = np.broadcast_to(tofs[None, :], (len(deps), len(tofs))).astype(float)
    else:
        tofs, ti = np.unique(arr_naive.to_numpy().astype("datetime64[D]"), return_inverse=True)
        tof = (tofs[None, :] - deps[:, None]).astype(float)          # days (arrival - departure)
    if len(deps) < 2 or len(tofs) < 2:
        raise PorkchopError(f"a porkchop needs at least 2 departure dates and 2 values of {key} "
                            f"(this table: {len(deps)} and {len(tofs)}); use --kind window")
    status = df["status"].astype(str).to_numpy()
    ok = status == "optimal"
    if q.column is None:
        val = np.where(ok, 1.0, np.nan)
    else:
        val = pd.to_numeric(df[q.column], errors="coerce").to_numpy(float) * q.factor
    # refined and exact: valid_refined (and status_refined optimal, where given) with a refined value
    exact = np.zeros(len(df), bool)
    if q.refined in df and "valid_refined" in df:
        vr = pd.to_numeric(df[q.refined], errors="coerce").to_numpy(float) * q.factor
        exact = _truthy(df["valid_refined"]) & np.isfinite(vr)
        if "status_refined" in df:
            exact = exact & (df["status_refined"].astype(str) == "optimal").to_numpy()
        val = np.where(exact, vr, val)
    valid = valid_mask(df)
    shape = (len(deps), len(tofs))
    grid = {k: np.full(shape, fill, dtype) for k, fill, dtype in
            (("value", np.nan, float), ("status", "", object), ("valid", False, bool), ("exact", False, bool))}
    for k, arr in (("value", val), ("status", status), ("valid", valid), ("exact", exact)):
        grid[k][di, ti] = arr          # a repeated cell: numpy keeps the last write
    value, st = grid["value"], grid["status"]
    feasible = (st == "optimal") & np.isfinite(value)
    value = np.where(feasible, value, np.nan)
    outside = (st == "outside_domain") | (feasible & ~grid["valid"])
    trusted = feasible & (grid["valid"] | grid["exact"])
    return PorkchopGrid(deps, tofs, "days" if key == DAYS else "arrival", tof, value, st, feasible, outside,
                        trusted, feasible & grid["exact"], q)


@dataclasses.dataclass(frozen=True)
class LaunchPeriod:
    """A run of consecutive departure dates with a feasible cell, and its best cell."""
    first: np.datetime64
    last: np.datetime64
    best: tuple                  # (i, j) cell index
    value: float                 # the quantity at the best cell (flight time for a feasible map)
    trusted: bool                # the best cell is valid (or refined exact)


def launch_periods(grid):
    """The launch periods of a grid -> list of LaunchPeriod, by departure. Consecutive: the
    next departure of the grid, not further than 1.5 median steps (a date missing from a
    partial scan breaks a period). Best: the minimum of the quantity (a feasible map: the
    shortest flight) over the period's valid cells, else over all its feasible cells."""
    cols = grid.feasible.any(axis=1)
    step = np.median(np.diff(grid.departures).astype(float))
    runs, cur = [], []
    for i, f in enumerate(cols):
        near = not cur or (grid.departures[i] - grid.departures[cur[-1]]).astype(float) <= 1.5 * step
        if f and near:
            cur.append(i)
            continue
        if cur:
            runs.append(cur)
        cur = [i] if f else []
    if cur:
        runs.append(cur)
    score = grid.value if grid.quantity.column is not None else grid.tof
    out = []
    for run in runs:
        sub = np.zeros_like(grid.feasible)
        sub[run] = True
        pool = sub & grid.trusted if (sub & grid.trusted).any() else sub & grid.feasible
        s = np.where(pool, score, np.inf)
        i, j = np.unravel_index(int(np.argmin(s)), s.shape)
        out.append(LaunchPeriod(grid.departures[run[0]], grid.departures[run[-1]], (int(i), int(j)),
                                float(s[i, j]), bool(grid.trusted[i, j])))
    return out


def _edges(x):
    """Cell edges around sorted centres x (midpoints; half a step beyond the ends)."""
    x = np.asarray(x, float)
    mid = (x[1:] + x[:-1]) / 2
    return np.concatenate([[x[0] - (mid[0] - x[0])], mid, [x[-1] + (x[-1] - mid[-1])]])


def contoured(feasible):
    """Cells a filled contour covers (matplotlib's corner_mask: a grid quad is drawn when at
    least 3 of its 4 corners are feasible) -> bool array like feasible."""
    f = feasible.astype(int)
    quad = (f[:-1, :-1] + f[1:, :-1] + f[:-1, 1:] + f[1:, 1:]) >= 3
    near = np.zeros_like(feasible)
    for a in (slice(None, -1), slice(1, None)):
        for b in (slice(None, -1), slice(1, None)):
            near[a, b] |= quad
    return feasible & near


def _fmt(v):
    return f"{v:.3g}"


def porkchop(df, title="", y="arrival", column=None):
    """The porkchop figure of a departure x target.days (or x target.arrival) scan (y: 'arrival'
    date or flight time 'days'; column: the quantity, default the objective) -> matplotlib Figure."""
    if y not in Y_AXES:
        raise PorkchopError(f"--y {y}: one of {', '.join(Y_AXES)}")
    grid = porkchop_grid(df, column)
    with ps.style():
        return _draw(df, grid, title, y)


def _draw(df, grid, title, y):
    import matplotlib
    from matplotlib.collections import PolyCollection
    from matplotlib.dates import AutoDateLocator, ConciseDateFormatter, date2num
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from matplotlib.ticker import MaxNLocator
    q = grid.quantity
    unit = f" {q.unit}" if q.unit else ""
    fig = ps.figure(ps.SIZE_SQUARE)
    ax = fig.subplots()
    xd = date2num(grid.departures.astype("datetime64[s]"))
    arrival = y == "arrival"
    X = np.repeat(xd[:, None], len(grid.second), axis=1)
    T = grid.tof
    Y = X + T if arrival else T
    Z = np.ma.masked_invalid(grid.value)
    handles, marks = [], []                     # marks: drawn markers (data coordinates)
    # the scanned axis s (flight time, or arrival as a date number) and the shear that maps a
    # cell's (x, s) corners to the plot: y = s + b x (a flight-time scan on the arrival map: b = 1;
    # an arrival scan on the flight-time map: b = -1)
    sv = grid.second.astype(float) if grid.axis == "days" else date2num(grid.second.astype("datetime64[s]"))
    b = (1.0 if arrival else 0.0) if grid.axis == "days" else (0.0 if arrival else -1.0)
    ex, es = _edges(xd), _edges(sv)             # cell edges (between centres)

    def cells(mask):
        """Cell outlines (rectangles on the scanned axes, parallelograms on the other map)."""
        out = []
        for i, j in zip(*np.nonzero(mask)):
            x0, x1, s0, s1 = ex[i], ex[i + 1], es[j], es[j + 1]
            out.append([(x0, s0 + b * x0), (x1, s0 + b * x1), (x1, s1 + b * x1), (x0, s1 + b * x0)])
        return out
    if grid.feasible.any() and q.column is None:     # a feasible map: the feasible cells themselves
        ax.add_collection(PolyCollection(cells(grid.feasible), facecolors=FEASIBLE_COLOR, edgecolors="none",
                                         zorder=1, gid="feasible-cells"))
        handles.append(Patch(fc=FEASIBLE_COLOR, label="feasible (a solution exists)"))
    elif grid.feasible.any():
        lo, hi = float(np.nanmin(grid.value)), float(np.nanmax(grid.value))
        # a few cells far above the rest (near the edge of feasibility) would flatten the scale:
        # levels up to the CAP_QUANTILE, the cells above in the top colour (colour bar arrow)
        top = float(np.nanquantile(grid.value, CAP_QUANTILE))
        extend = "max" if hi - lo > CAP_RATIO * (top - lo) > 0 else "neither"
        hi_lev = top if extend == "max" else hi
        if hi - lo <= 1e-12 * max(abs(hi), 1.0):
            levels = np.array([lo - 0.5 * max(abs(lo), 1.0), hi + 0.5 * max(abs(hi), 1.0)])
        else:
            levels = MaxNLocator(N_LEVELS).tick_values(lo, hi_lev)
            step = levels[1] - levels[0]
            levels = levels[(levels > lo - step) & (levels < hi_lev + step)]
        cmap = matplotlib.colormaps[ps.SEQUENTIAL_CMAP]
        cf = ax.contourf(X, Y, Z, levels=levels, cmap=cmap, zorder=1, extend=extend)
        if len(levels) > 2:
            cs = ax.contour(X, Y, Z, levels=levels, colors="k", linewidths=0.6, alpha=0.75, zorder=2)
            labels = ax.clabel(cs, levels=cs.levels[::2] if len(cs.levels) > 6 else cs.levels, fmt=_fmt,
                               fontsize=7, inline=False)
            for t in labels:
                t.set_bbox({"fc": "white", "ec": "none", "alpha": 0.7, "pad": 0.4})
                t.set_gid("contour-label")
            handles.append(Line2D([], [], color="k", lw=0.6, label=f"contours of {q.label}, labelled in{unit}"))
        fig.colorbar(cf, ax=ax, label=ps.bar_label(f"{q.label} [{q.unit}]" if q.unit else q.label), shrink=0.9)
        lone = grid.feasible & ~contoured(grid.feasible)
        if lone.any():   # feasible cells without enough feasible neighbours to be contoured
            marks += list(zip(xd[np.nonzero(lone)[0]], Y[lone]))
            ax.scatter(xd[np.nonzero(lone)[0]], Y[lone], c=grid.value[lone], cmap=cmap, norm=cf.norm, marker="s",
                       s=22, edgecolors="k", linewidths=0.5, zorder=5, gid="isolated-cells")
            handles.append(Line2D([], [], ls="none", marker="s", ms=5, mfc="0.6", mec="k", mew=0.5,
                                  label="feasible cell too isolated to contour (coloured by value)"))
    if grid.outside.any():
        ax.add_collection(PolyCollection(cells(grid.outside), facecolors="none", edgecolors="0.3", linewidths=0.0,
                                         hatch=HATCH, zorder=3, gid="outside-domain"))
        handles.append(Patch(fc="none", ec="0.3", hatch=HATCH,
                             label="outside the analytic domain (outside_domain, or valid = False)"))
    if grid.blank.any():
        what = sorted({s for s in grid.status[grid.blank].ravel() if s} | ({"not computed"} if grid.missing.any()
                                                                           else set()))
        handles.append(Patch(fc="white", ec="0.5", lw=0.6, label=f"blank: {' / '.join(what)} (no solution)"))
    ax.set_xlim(ex[0], ex[-1])
    corners = [s + b * x for s in (es[0], es[-1]) for x in (ex[0], ex[-1])]
    if grid.axis == "arrival" and not arrival:   # a flight time of 0 or less is no cell
        corners = [max(c, 0.0) for c in corners]
    ax.set_ylim((es[0], es[-1]) if b == 0.0 else (min(corners), max(corners)))
    periods = launch_periods(grid)
    if arrival:
        shown = grid.feasible | grid.outside
        tofs = grid.second if grid.axis == "days" else np.unique(grid.tof[shown if shown.any() else grid.tof > 0])
        _flight_time_lines(ax, tofs, ex, handles, marks + [(xd[p.best[0]], Y[p.best]) for p in periods])
    for k, lp in enumerate(periods, start=1):
        i, j = lp.best
        px, py = xd[i], Y[i, j]
        style = dict(MARKER, **({} if lp.trusted else {"c": "white"}))
        ax.scatter([px], [py], gid="launch-period-best", **style)
        fx = (px - ex[0]) / (ex[-1] - ex[0])
        fy = (py - ax.get_ylim()[0]) / (ax.get_ylim()[1] - ax.get_ylim()[0])
        ax.annotate(str(k), (px, py), xytext=(-9 if fx > 0.85 else 9, -9 if fy > 0.85 else 7),
                    textcoords="offset points", ha="right" if fx > 0.85 else "left", va="center",
                    fontsize=8, fontweight="bold", zorder=7,
                    bbox={"fc": "white", "ec": "0.4", "lw": 0.5, "pad": 0.25, "boxstyle": "round"})
        what = (f"{_fmt(lp.value)}{unit}" if q.column is not None else f"shortest flight {lp.value:g} days")
        span = f"{lp.first}" if lp.first == lp.last else f"{lp.first} .. {lp.last}"
        handles.append(Line2D([], [], ls="none", marker="*", ms=10, mfc=style["c"], mec="k",
                              label=f"{k}: launch period {span}: best {what} (departure {grid.departures[i]}, "
                                    f"{grid.tof[i, j]:g} days{'' if lp.trusted else ', valid = False'})"))
    loc = AutoDateLocator()
    ax.xaxis.set_major_locator(loc)
    ax.xaxis.set_major_formatter(ConciseDateFormatter(loc))
    ax.set_xlabel(ps.label("departure") + " [UTC]")
    if arrival:
        yloc = AutoDateLocator()
        ax.yaxis.set_major_locator(yloc)
        ax.yaxis.set_major_formatter(ConciseDateFormatter(yloc))
        ax.set_ylabel(ps.label("arrival") + " [UTC]")
    else:
        ax.set_ylabel(ps.label(DAYS))
    ax.grid(True, alpha=0.25)
    fig.legend(handles=handles, loc="outside lower center", ncols=1)
    body = (f" to {df['target_body'].dropna().iloc[0].capitalize()}" if "target_body" in df
            and df["target_body"].notna().any() else "")
    if body and "frame" in df and (df["frame"] == FRAME_3D).any():      # the real, inclined planet
        body += " (3-D: its real position)"
    n_miss = int(grid.missing.sum())
    n_ref = int(grid.refined.sum())
    fig.suptitle(f"{title + ': ' if title else ''}porkchop{body}\n{q.label} over departure x "
                 f"{'arrival date' if arrival else 'flight time'}"
                 + (f"; {n_ref} cell{'s' if n_ref != 1 else ''} refined (exact values)" if n_ref else "")
                 + f"\n{counts_line(df)}" + (f"; {n_miss} of {grid.missing.size} cells not computed" if n_miss
                                             else ""))
    _declutter(fig, ax)
    return fig


def _flight_time_lines(ax, days, ex, handles, avoid):
    """Dashed lines arrival = departure + T at the scanned T (nice values when more than 6),
    labelled in days at the first of a few departures where the label is clear of the points
    ``avoid`` (markers, data coordinates)."""
    from matplotlib.lines import Line2D
    from matplotlib.ticker import MaxNLocator
    ts = list(days) if len(days) <= 6 else [t for t in MaxNLocator(5).tick_values(days[0], days[-1])
                                            if days[0] <= t <= days[-1]]
    x0, x1 = ex[0], ex[-1]
    y0, y1 = ax.get_ylim()
    for t in ts:
        if x1 + t < y0 or x0 + t > y1:           # the whole line is off the map
            continue
        ax.plot([x0, x1], [x0 + t, x1 + t], ls="--", color="0.25", lw=0.8, zorder=4)
        inside = [x0 + f * (x1 - x0) for f in (0.06, 0.3, 0.55, 0.8)
                  if y0 <= x0 + f * (x1 - x0) + t <= y1]
        if not inside:                           # no label position on the map
            continue
        for xa in inside:
            clear = all(abs(px - xa) / (x1 - x0) > 0.12 or abs(py - xa - t) / (y1 - y0) > 0.05 for px, py in avoid)
            if clear:
                break
        ax.text(xa, xa + t, f"{t:g} d", fontsize=7, color="0.15", ha="left", va="center", zorder=5,
                rotation=0, bbox={"fc": "white", "ec": "none", "pad": 0.5, "alpha": 0.85}, gid="flight-time-label")
    if ts:
        handles.append(Line2D([], [], ls="--", color="0.25", lw=0.8, label="constant flight time [days]"))


def _declutter(fig, ax):
    """Drop contour labels that overlap another text or leave the axes (after a draw); the
    contour lines stay."""
    from matplotlib.text import Text
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    labels = [t for t in ax.texts if t.get_gid() == "contour-label"]
    fixed = [t.get_window_extent(r) for t in fig.findobj(Text)
             if t.get_visible() and t.get_text().strip() and t not in labels]
    kept = []
    box = ax.bbox
    for t in labels:
        b = t.get_window_extent(r)
        inside = b.x0 >= box.x0 and b.x1 <= box.x1 and b.y0 >= box.y0 and b.y1 <= box.y1
        if not inside or any(b.overlaps(o) for o in fixed + kept):
            t.remove()
        else:
            kept.append(b)
