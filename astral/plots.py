"""Plots (matplotlib, Agg; style from astral.plotstyle): launch windows over departure
dates, trade studies over the scanned keys (astral.tradeplot), trajectories with the
planets' orbits and positions, element histories."""
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pandas as pd

from . import plotstyle as ps
from .errors import BadInput
from .porkchop import ARRIVAL, DAYS, PorkchopError, porkchop
from .tradeplot import (  # noqa: F401
    LayoutError,
    choose_layout,
    merged_dimension,
    scanned_columns,
    trade_study,
    valid_mask,
)

# mean orbital radii in AU (semi-major axes, J2000; for drawing reference circles only)
PLANET_A_AU = MappingProxyType({"mercury": 0.387, "venus": 0.723, "earth": 1.0, "mars": 1.524, "jupiter": 5.203,
               "saturn": 9.537, "uranus": 19.19, "neptune": 30.07})
PLANET_COLORS = MappingProxyType({"mercury": "#8c8c8c", "venus": "#E69F00", "earth": "#0072B2", "mars": "#D55E00",
                 "jupiter": "#A0522D", "saturn": "#C9A227", "uranus": "#56B4E9", "neptune": "#3F51B5"})
KINDS = ("window", "porkchop", "objective", "trajectory", "elements")


class PlotInputError(BadInput):
    """A file or option plot_file cannot plot (the message names the file and what is needed)."""


def window(df, title=""):
    """Launch window: flight time against the departure date, one point per date; kinds of
    rows as in every astral plot (valid / outside the domain / refined / no solution)."""
    with ps.style():
        return _window(df, title)




def _window(df, title):
    from matplotlib.colors import to_rgba
    from matplotlib.dates import AutoDateLocator, ConciseDateFormatter
    from matplotlib.lines import Line2D
    fig = ps.figure(ps.SIZE_SINGLE)
    ax = fig.subplots()
    dep = pd.to_datetime(df["departure"]).to_numpy()
    ok = (df["status"] == "optimal").to_numpy()
    has_t = "t_days" in df
    y = pd.to_numeric(df["t_days"] if has_t else df["objective"], errors="coerce").to_numpy(float)
    ok = ok & np.isfinite(y)
    nosol = ~(df["status"] == "optimal").to_numpy()
    valid = valid_mask(df)
    name = (str(df["objective_name"].dropna().iloc[0]) if "objective_name" in df
            and df["objective_name"].notna().any() else None)
    obj = pd.to_numeric(df["objective"], errors="coerce").to_numpy(float) if "objective" in df else y
    r0 = ps.table_r0(df)
    if name == "min_epsilon":       # drawn in the colour bar's unit (mm/s^2 at the table's r0)
        obj = np.asarray(ps.display_values("epsilon", obj, r0), float)
    # colour by the objective only when it is not the flight time already on the y axis
    colour_by = has_t and ok.any() and not np.allclose(obj[ok], y[ok], equal_nan=True)
    handles = []
    okv, oki = ok & valid, ok & ~valid
    # further scanned keys (a grid beside the dates): one series per value, by colour
    sdim = merged_dimension(df)
    codes = sdim.codes(df) if sdim is not None else np.zeros(len(df), int)
    ns = len(sdim.values) if sdim is not None else 1
    if sdim is None:
        scol = [ps.CATEGORICAL[0]]
    elif sdim.numeric:
        scol = ps.sequential_colors(ns)
    else:
        scol = [ps.CATEGORICAL[i % len(ps.CATEGORICAL)] for i in range(ns)]
    scol = np.array([to_rgba(c) for c in scol])
    col = ps.CATEGORICAL[0] if sdim is None else "0.35"   # legend proxies of the row kinds
    norm = cmap = None
    if colour_by:
        import matplotlib
        from matplotlib.colors import Normalize
        norm, cmap = Normalize(np.nanmin(obj[ok]), np.nanmax(obj[ok])), matplotlib.colormaps[ps.SEQUENTIAL_CMAP]
    for j in range(ns):
        m = ok & (codes == j)
        if m.sum() > 1:
            order = np.argsort(dep[m])
            ax.plot(dep[m][order], y[m][order], "-", color="0.6" if colour_by or sdim is None else scol[j],
                    lw=0.8, zorder=1)
    if okv.any():
        kv = {"c": obj[okv], "cmap": cmap, "norm": norm} if colour_by else {"color": scol[codes[okv]]}
        ax.scatter(dep[okv], y[okv], marker="o", s=ps.VALID_STYLE["s"], zorder=3, **kv)
        handles.append(Line2D([], [], ls="none", marker="o", color=col, label=ps.VALID_LABEL))
    if oki.any():
        ec = cmap(norm(obj[oki])) if colour_by else scol[codes[oki]]
        ax.scatter(dep[oki], y[oki], marker="o", s=ps.INVALID_STYLE["s"], zorder=3, facecolors="none",
                   edgecolors=ec, linewidths=1.2)
        handles.append(Line2D([], [], ls="none", marker="o", mfc="none", mec=col, label=ps.INVALID_LABEL))
    if "t_days_refined" in df:
        tr = pd.to_numeric(df["t_days_refined"], errors="coerce").to_numpy(float)
        mr = ok & np.isfinite(tr)
        if mr.any():
            ax.scatter(dep[mr], tr[mr], zorder=4, **ps.REFINED_STYLE)
            handles.append(Line2D([], [], ls="none", marker="D", mfc="none", mec="k", label=ps.REFINED_LABEL))
    lo, hi = (float(np.nanmin(y[ok])), float(np.nanmax(y[ok]))) if ok.any() else (0.0, 1.0)
    if "t_days_refined" in df and ok.any():
        tr = pd.to_numeric(df["t_days_refined"], errors="coerce")[ok].dropna()
        if len(tr):
            lo, hi = min(lo, float(tr.min())), max(hi, float(tr.max()))
    lo, top = ps.y_range_with_band(lo, hi, nosol.any())
    ax.set_ylim(lo, top)
    if nosol.any():
        ps.draw_band(ax, lo, top)
        frac = ps.BAND[0] + 0.01 + (ps.BAND[1] - ps.BAND[0] - 0.02) * (codes[nosol] + 0.5) / ns
        ax.scatter(dep[nosol], frac, transform=ax.get_xaxis_transform(), zorder=3, marker="x",
                   color=ps.NOSOLUTION_COLOR if sdim is None else scol[codes[nosol]],
                   s=ps.NOSOLUTION_STYLE["s"], linewidths=ps.NOSOLUTION_STYLE["linewidths"])
        handles.append(Line2D([], [], ls="none", marker="x", color=ps.NOSOLUTION_COLOR if sdim is None else col,
                              label=ps.nosolution_label(df.loc[nosol, "status"])))
    if sdim is not None:
        handles += [Line2D([], [], marker="o", lw=0.8, color=scol[j], label=f"{sdim.name}: {sdim.value_label(v)}")
                    for j, v in enumerate(sdim.values)]
    ax.set_ylim(lo, top)
    d0, d1 = dep.min(), dep.max()
    margin = max((d1 - d0) * 0.03, np.timedelta64(1, "D"))
    ax.set_xlim(d0 - margin, d1 + margin)   # every date, also those without a solution (top band)
    if colour_by:
        from matplotlib.cm import ScalarMappable
        fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, label=ps.bar_label(ps.label("objective", name, r0)))
    loc = AutoDateLocator()
    ax.xaxis.set_major_locator(loc)
    ax.xaxis.set_major_formatter(ConciseDateFormatter(loc))
    ax.set_xlabel(ps.label("departure") + " [UTC]")
    ax.set_ylabel(ps.label("t_days") if has_t else ps.label("objective", name))
    if handles:
        fig.legend(handles=handles, loc="outside lower center",
                   ncols=ps.legend_columns(fig, [h.get_label() for h in handles]))
    from .tradeplot import counts_line
    body = (f" to {df['target_body'].dropna().iloc[0].capitalize()}" if "target_body" in df
            and df["target_body"].notna().any() else "")
    fig.suptitle(f"{title + ': ' if title else ''}launch window{body}, flight time per departure date\n"
                 f"{counts_line(df)}")
    return fig


def trade(df, title="", x=None, color=None, facet=None):
    """The objective over the scanned keys (astral.tradeplot.trade_study with choose_layout);
    an optimize table without scanned keys: the objective against the row."""
    return trade_study(df, choose_layout(df, x=x, color=color, facet=facet), title=title)


results = trade


def _xy_au(tr, r0_au):
    return r0_au * np.cos(tr.phi) / tr.u, r0_au * np.sin(tr.phi) / tr.u


def trajectory(trajs, r0_au=1.0, planets=(), title="", bodies=()):
    """x-y plot [AU] of trajectories (list of (label, Trajectory); x along the initial radius
    vector) with the planets' mean circular orbits (legend entries, no labels on the drawing)
    and bodies: (label, x_au, y_au, planet name[, tag]) markers such as the departure and
    arrival planets at their epochs, in the legend (label) and named on the drawing (tag,
    default the planet's name) by labels that overlap nothing."""
    with ps.style():
        fig = ps.figure((9.4, 6.2))
        ax = fig.subplots()
        extent = 0.0
        th = np.linspace(0, 2 * np.pi, 361)
        for name in planets:
            a = PLANET_A_AU[name]
            ax.plot(a * np.cos(th), a * np.sin(th), ":", color=PLANET_COLORS[name], lw=1.0,
                    label=f"{name.capitalize()} orbit ({a:g} AU)")
            extent = max(extent, a)
        styles = ["-", "--", "-.", ":"]
        colors = ["k", "#CC79A7", "#009E73", "#56B4E9"]
        for i, (label, tr) in enumerate(trajs):
            x, y = _xy_au(tr, r0_au)
            ax.plot(x, y, styles[i % 4], color=colors[i % 4], lw=1.3 if i == 0 else 1.1, label=label)
            extent = max(extent, float(np.nanmax(np.hypot(x, y))))
        tags = []
        for label, bx, by, body, *tag in bodies:
            ax.plot([bx], [by], "o", ms=8, mec="k", mew=0.8, color=PLANET_COLORS.get(body, "0.5"), label=label,
                    zorder=5)
            extent = max(extent, float(np.hypot(bx, by)))
            tags.append((tag[0] if tag else body.capitalize(), bx, by))
        ax.plot([0], [0], "o", color="#F0C000", mec="#B08000", ms=9, label="Sun", zorder=5)
        lim = 1.08 * (extent or 1.0)
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_box_aspect(1.0)   # square box + equal limits = equal scales (constrained layout keeps labels in)
        ax.set_xlabel("x [AU] (along the initial radius vector)")
        ax.set_ylabel("y [AU]")
        fig.legend(loc="outside right center")
        fig.suptitle(title)
        _label_bodies(fig, ax, tags)
    return fig


def _label_bodies(fig, ax, tags):
    """Name the body markers on the drawing ((text, x, y): 'Earth 2030-07-01'): each label at the
    first of a few offsets (radially outward first) inside the axes and clear of the labels
    placed before and of the Sun."""
    if not tags:
        return
    fig.canvas.draw()                       # final layout: the offsets below are in display space
    r = fig.canvas.get_renderer()
    from matplotlib.transforms import Bbox
    sun = ax.transData.transform((0.0, 0.0))
    taken = [Bbox([sun - 8.0, sun + 8.0])]       # the Sun marker
    box = ax.bbox
    for text, bx, by in tags:
        px = ax.transData.transform((bx, by))
        d = px - sun
        d = d / (np.hypot(*d) or 1.0)
        cands = [d, -d, np.array([0.0, 1.0]), np.array([0.0, -1.0]), np.array([1.0, 0.0]), np.array([-1.0, 0.0])]
        ann = None
        for k, u in enumerate(cands * 2):
            dist = 9.0 if k < len(cands) else 22.0
            if ann is not None:
                ann.remove()
            ann = ax.annotate(text, (bx, by), xytext=(dist * u[0], dist * u[1]), textcoords="offset points",
                              ha="left" if u[0] > 0.3 else "right" if u[0] < -0.3 else "center",
                              va="bottom" if u[1] > 0.3 else "top" if u[1] < -0.3 else "center", fontsize=8,
                              zorder=6, bbox={"fc": "white", "ec": "none", "alpha": 0.8, "pad": 0.3})
            ann.set_in_layout(False)
            b = ann.get_window_extent(r)
            inside = b.x0 >= box.x0 and b.x1 <= box.x1 and b.y0 >= box.y0 and b.y1 <= box.y1
            if inside and not any(b.overlaps(t) for t in taken):
                break
        taken.append(ann.get_window_extent(r))


def elements(df, title=""):
    """Osculating e, omega, f vs phi from a propagate table."""
    with ps.style():
        fig = ps.figure((8.0, 7.5))
        axes = fig.subplots(3, 1, sharex=True)
        for ax, col in zip(axes, ("e", "omega_deg", "f")):
            ax.plot(df["phi"], df[col], lw=1.1)
            ax.set_ylabel(ps.label(col))
        axes[-1].set_xlabel(ps.label("phi"))
        fig.suptitle(f"{title + ': ' if title else ''}osculating elements along the trajectory")
    return fig


def save(fig, path):
    """Save a figure atomically (temporary file + rename) in astral's style."""
    import os
    path = Path(path)
    from .tables import temp_beside
    fd, tmp = temp_beside(path, suffix=path.suffix)     # mode honours the umask
    os.close(fd)
    try:
        ps.save(fig, tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def _planets_for(rmax_au, rmin_au=0.0):
    """Planets whose orbits fall in the drawing: out to 1.3 x the trajectory's reach, and not
    far inside it (an orbit under 1/12 of the drawing is a smudge at the Sun)."""
    return [n for n, a in PLANET_A_AU.items() if a <= 1.3 * rmax_au and (a >= rmax_au / 12 or a >= rmin_au)]


def scenario_figure(path):
    """A scenario's numeric and analytic trajectories overlaid, the planets' orbits, and the
    departure planet at the departure date and the target planet at the trajectory's end."""
    import datetime as dt

    from .api import propagate_problem
    from .scenario import load
    sc = load(str(path))
    prob = sc.to_problem()
    num = propagate_problem(prob, "numeric", points=sc.model.propagate.points)
    ana = propagate_problem(prob, None, phi=num.phi)
    r_au = prob.r0_au / num.u
    bodies = []
    dep = sc.model.departure
    if dep is not None:
        from . import ephemeris
        geo = sc.departure_geometry()
        lon0 = float(geo.lon0_rad)
        p0 = ephemeris.target_polar(dep.body, dep.date, lon0)
        bodies.append((f"{dep.body.capitalize()} at departure {dep.date.isoformat()}",
                       float(p0.r_au * np.cos(p0.phi)), float(p0.r_au * np.sin(p0.phi)), dep.body,
                       f"{dep.body.capitalize()} {dep.date.isoformat()}"))
        tgt = sc.model.target.body if sc.model.target is not None else None
        if tgt:
            end = dep.date + dt.timedelta(days=_days(num.t[-1], prob.r0_au))
            p1 = ephemeris.target_polar(tgt, end, lon0)
            bodies.append((f"{tgt.capitalize()} at {end.isoformat()} (end of the numeric trajectory)",
                           float(p1.r_au * np.cos(p1.phi)), float(p1.r_au * np.sin(p1.phi)), tgt,
                           f"{tgt.capitalize()} {end.isoformat()}"))
    planets = _planets_for(float(np.max(r_au)), float(np.min(r_au)))
    for _l, _x, _y, b, _t in bodies:
        if b in PLANET_A_AU and b not in planets:
            planets.append(b)
    planets.sort(key=PLANET_A_AU.get)
    what = (f"alpha = {prob.alpha:g}, thrust {ps.format_value('epsilon', prob.eps, prob.r0_au)}, "
            f"{len(num.phi)} points to phi = {num.phi[-1]:.3g} rad")
    if sc.model.target is not None:
        what += "\nthe scenario's own thrust program as written (astral optimize finds the optimum)"
    return trajectory([("numeric (exact equations)", num), (f"analytic ({ana.method})", ana)], prob.r0_au,
                      planets, title=f"{sc.name}: trajectory\n{what}", bodies=bodies)


def _days(t, r0_au):
    from .constants import days_from_t
    return float(days_from_t(t, r0_au))


def plot_file(path, output=None, kind=None, x=None, color=None, facet=None, y=None):
    """Plot a results CSV (scan with departure dates x target.days: porkchop; with departure
    dates only: launch window; scan/optimize without: trade study over the scanned keys;
    propagate: trajectory or elements) or a scenario YAML (analytic and numeric trajectories
    overlaid). x, color, facet choose the trade-study layout (kind objective); color the
    porkchop's quantity and y its y axis ('arrival' or 'days'). Returns the PNG path; bad
    input raises PlotInputError."""
    p = Path(path)
    out = Path(output) if output else p.with_suffix(".png")
    if p.suffix in (".yaml", ".yml"):
        return save(scenario_figure(p), out)
    try:
        df = pd.read_csv(p)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise PlotInputError(f"{p}: cannot read a CSV table: {exc}") from None
    is_results = "status" in df.columns and ("objective" in df.columns or "t_days" in df.columns)
    if kind is None:
        two_d = any(k in df.columns and df[k].nunique() > 1 for k in (DAYS, ARRIVAL))
        kind = ("porkchop" if "departure" in df.columns and is_results and two_d
                else "window" if "departure" in df.columns and is_results
                else "objective" if is_results else "trajectory" if "phi" in df.columns else None)
    if (x or facet) and kind != "objective":
        raise PlotInputError("--x and --facet apply to --kind objective (a trade-study plot)")
    if color and kind not in ("objective", "porkchop"):
        raise PlotInputError("--color applies to --kind objective (a trade-study plot) and --kind porkchop")
    if y and kind != "porkchop":
        raise PlotInputError("--y applies to --kind porkchop")
    if kind == "porkchop":
        if not is_results:
            raise PlotInputError(f"{p}: a porkchop needs a departure x flight-time (or x arrival-date) scan "
                                 "table (columns departure, target.days or target.arrival, status, objective)")
        try:
            fig = porkchop(df, title=p.stem, y=y or "arrival", column=color)
        except PorkchopError as exc:
            raise PlotInputError(f"{p}: {exc}") from None
    elif kind == "window":
        if "departure" not in df.columns or not is_results:
            raise PlotInputError(f"{p}: a launch-window plot needs the scan columns departure, status, objective")
        fig = window(df, title=p.stem)
    elif kind == "objective":
        if not is_results:
            raise PlotInputError(f"{p}: an objective plot needs a scan/optimize table (status, objective or t_days)")
        try:
            fig = trade(df, title=p.stem, x=x, color=color, facet=facet)
        except LayoutError as exc:
            raise PlotInputError(f"{p}: {exc}") from None
    elif kind in ("trajectory", "elements"):
        if "phi" not in df.columns:
            raise PlotInputError(f"{p}: a trajectory plot needs a propagate table (phi, r, ...)")
        if kind == "elements":
            fig = elements(df, title=p.stem)
        else:
            from .problem import Trajectory
            z = np.zeros(len(df))
            tr = Trajectory(phi=df.phi.values, u=df.u.values, du=z, k=df.k.values, t=df.t.values,
                            psi=z, dpsi=z, method="table")
            r0 = float(np.median(df["r_au"] / df["r"])) if "r_au" in df else 1.0
            r_au = r0 / df.u.values
            fig = trajectory([(p.stem, tr)], r0, _planets_for(float(np.max(r_au)), float(np.min(r_au))),
                             title=f"{p.stem}: trajectory ({len(df)} points)")
    else:
        raise PlotInputError(f"{p}: not a scan/optimize or propagate table (no departure or phi column)")
    return save(fig, out)
