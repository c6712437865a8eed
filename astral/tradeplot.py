"""Trade-study plots that follow a scan's structure: one panel per value of a few-valued
or categorical scanned key (facets), the most continuous key on the x axis, a sequential
colour scale (numeric) or distinct colours and markers (categorical) for the third key;
keys scanned together (a ``scan.zip``) are one dimension.

    layout = choose_layout(df)                 # or choose_layout(df, x="target.radius", ...)
    fig = trade_study(df, layout, title="big-study")

Rows are drawn by kind, the same in every panel: valid optimum (filled), optimum outside
the analytic domain (``valid`` False: open), no solution (``infeasible``/``failed``: an x
in a band at the top of the panel, at its x; such rows have no meaningful objective).
"""
import dataclasses
import math

import numpy as np
import pandas as pd

from . import plotstyle as ps

#: keys that are continuous quantities, preferred for the x axis (in this order) on ties
X_PREFERENCE = ("target.radius", "target.days", "model.epsilon", "model.accel_mm_s2", "departure.vinf_kms",
                "thrust.angle_deg", "model.alpha")
MAX_FACETS = 12


class LayoutError(ValueError):
    """A requested layout key that is not a scanned column (message lists the scanned ones)."""


@dataclasses.dataclass(frozen=True)
class Dimension:
    """One scanned dimension: its columns (several for a zip) and distinct values in table order."""
    keys: tuple
    values: tuple               # tuples of cell values (one per key), first-appearance order
    numeric: bool               # one key whose values are all numbers
    r0: float | None = 1.0      # the table's reference radius (plotstyle.table_r0: epsilon's unit)

    @property
    def name(self):
        return " + ".join(ps.short_label(k) for k in self.keys)

    def label(self):
        return ps.label(self.keys[0], r0=self.r0) if len(self.keys) == 1 else self.name

    def value_label(self, value):
        return ", ".join(f"{ps.short_label(k)} {ps.format_value(k, v, self.r0)}" if len(self.keys) > 1
                         else ps.format_value(k, v, self.r0) for k, v in zip(self.keys, value))

    def codes(self, df):
        """Index into ``values`` of every row (array of int)."""
        index = {v: i for i, v in enumerate(self.values)}
        return np.array([index[v] for v in _tuples(df, self.keys)], dtype=int)


@dataclasses.dataclass(frozen=True)
class TradeLayout:
    """Which dimension goes where (None: not used)."""
    x: Dimension | None
    color: Dimension | None
    facet: Dimension | None


def scanned_columns(df):
    """A results table's scanned columns (those before ``case``: dotted grid keys), without
    departure/arrival -> list (empty for an optimize table)."""
    cols = list(df.columns)
    head = cols[:cols.index("case")] if "case" in cols else []
    return [c for c in head if c not in ("departure", "arrival")]


def _cell(v):
    if isinstance(v, float) and math.isnan(v):
        return ""
    return v


def _tuples(df, keys):
    return list(zip(*(df[k].map(_cell) for k in keys)))


def _is_numeric(s):
    return pd.to_numeric(s, errors="coerce").notna().all()


def dimensions(df):
    """The table's scanned dimensions: scanned columns with more than one value, columns that
    vary together (one-to-one, as a zip does) merged into one Dimension -> list."""
    cols = [c for c in scanned_columns(df) if df[c].map(_cell).nunique() > 1]
    groups = []
    for c in cols:
        for g in groups:
            # one determines the other (a zip; a grid product never does)
            n = len(set(_tuples(df, [g[0], c])))
            if n == max(df[g[0]].map(_cell).nunique(), df[c].map(_cell).nunique()):
                g.append(c)
                break
        else:
            groups.append([c])
    out, r0 = [], ps.table_r0(df)
    for g in groups:
        vals = tuple(dict.fromkeys(_tuples(df, g)))
        numeric = len(g) == 1 and _is_numeric(df[g[0]])
        if numeric:
            vals = tuple(sorted(vals, key=lambda t: float(t[0])))
        out.append(Dimension(tuple(g), vals, numeric, r0))
    return out


def merged_dimension(df):
    """All the table's scanned dimensions as one (their value combinations), or None."""
    return _merge(dimensions(df), df)


def _merge(dims, df):
    dims = [d for d in dims if d is not None]
    if not dims:
        return None
    if len(dims) == 1:
        return dims[0]
    keys = tuple(k for d in dims for k in d.keys)
    return Dimension(keys, tuple(dict.fromkeys(_tuples(df, keys))), False, dims[0].r0)


def choose_layout(df, x=None, color=None, facet=None):
    """The plot layout for a results table -> TradeLayout.

    Defaults: x = the numeric dimension with the most values (ties: ``X_PREFERENCE``);
    facet = a categorical dimension, else the numeric one with the fewest values (only when
    two or more dimensions remain besides x); colour = what is left (further dimensions are
    folded into the facets; overlaid with ``facet="none"``). x, color, facet: a scanned column name (any column of a zip
    selects the zip) or "none" to leave that role empty."""
    dims = dimensions(df)
    by_key = {k: d for d in dims for k in d.keys}
    scanned = scanned_columns(df)

    def pick(key, role):
        if key is None:
            return None
        if key == "none":
            return "none"
        if key in by_key:
            return by_key[key]
        if key in scanned:
            raise LayoutError(f"--{role} {key}: that scanned column has a single value in this table")
        raise LayoutError(f"--{role} {key}: not a scanned column of this table (scanned: "
                          f"{', '.join(scanned) if scanned else 'none'})")

    want = {"x": pick(x, "x"), "color": pick(color, "color"), "facet": pick(facet, "facet")}
    chosen = [d for d in want.values() if isinstance(d, Dimension)]
    if len(chosen) != len({id(d) for d in chosen}):
        raise LayoutError("--x, --color and --facet must name different scanned dimensions")
    free = [d for d in dims if all(d is not c for c in chosen)]

    def rank_x(d):
        k = d.keys[0]
        pref = X_PREFERENCE.index(k) if k in X_PREFERENCE else len(X_PREFERENCE)
        return (not d.numeric, -len(d.values), pref)

    if want["x"] is None:
        want["x"] = min(free, key=rank_x) if free else "none"
        free = [d for d in free if d is not want["x"]]
    if want["facet"] is None:
        if want["color"] is None and len(free) < 2:
            want["facet"] = "none"
        else:
            cands = [d for d in free if len(d.values) <= MAX_FACETS]
            want["facet"] = (min(cands, key=lambda d: (d.numeric, len(d.values))) if cands else "none")
            free = [d for d in free if d is not want["facet"]]
    if want["color"] is None:
        if free:
            want["color"] = min(free, key=lambda d: (not d.numeric, len(d.values)))
            free = [d for d in free if d is not want["color"]]
        else:
            want["color"] = "none"
    facet_off = want["facet"] == "none"
    got = {k: (None if v == "none" else v) for k, v in want.items()}
    if free and not facet_off:   # further dimensions: one panel per combination (else overlaid)
        got["facet"] = _merge([got["facet"], *free], df)
    return TradeLayout(**got)


def _positions(dim, df):
    """(x positions of the rows, tick labels or None) for the x dimension."""
    if dim is None:
        return np.arange(len(df), dtype=float), None
    if dim.numeric:
        return np.asarray(ps.display_values(dim.keys[0], pd.to_numeric(df[dim.keys[0]]), dim.r0), float), None
    return dim.codes(df).astype(float), [dim.value_label(v) for v in dim.values]


def _y(df):
    """(y values of the rows, y label)."""
    name = None
    if "objective_name" in df and df["objective_name"].notna().any():
        name = str(df["objective_name"].dropna().iloc[0])
    ok = (df["status"] == "optimal").to_numpy()
    obj = pd.to_numeric(df["objective"], errors="coerce") if "objective" in df else None
    if obj is not None and obj[ok].notna().any():
        y = obj.to_numpy(float)
        r0 = ps.table_r0(df)
        if name == "min_epsilon":
            y = ps.display_values("epsilon", y, r0)
        return y, ps.label("objective", name, r0)
    if "t_days" in df:
        return pd.to_numeric(df["t_days"], errors="coerce").to_numpy(float), ps.label("t_days")
    return np.full(len(df), np.nan), ps.label("objective", name)


def valid_mask(df):
    """Rows whose ``valid`` column is true (all rows when the table has no such column)."""
    if "valid" not in df:
        return np.ones(len(df), bool)
    return df["valid"].astype(str).str.lower().isin(["true", "1", "1.0"]).to_numpy()


def _grid(n):
    if n <= 3:
        return 1, n
    if n == 4:
        return 2, 2
    if n <= 6:
        return 2, 3
    return math.ceil(n / 4), 4


def _fixed_target(df):
    """'target r = 1.524 r0' when every optimal row ends at one radius and no planet is the target."""
    if "r_end" not in df or "target_body" in df or any(c.startswith("target.") for c in scanned_columns(df)):
        return ""
    ok = (df["status"] == "optimal").to_numpy()
    r = pd.to_numeric(df["r_end"], errors="coerce")[ok].dropna()
    r0 = ps.table_r0(df)
    if len(r) and np.ptp(r) <= 1e-6 * max(1.0, float(r.abs().max())):
        return (f"target radius {float(r.iloc[0]) * r0:.4g} AU (r0 = {r0:g} AU)" if r0 is not None else
                f"target radius {float(r.iloc[0]):.4g} r0")
    return ""


def counts_line(df):
    """'27 cases: 15 optimal (4 valid), 12 infeasible' for a subtitle."""
    ok = (df["status"] == "optimal").to_numpy()
    parts = [f"{ok.sum()} optimal ({(ok & valid_mask(df)).sum()} valid)"] if ok.any() else []
    for s, n in df.loc[~ok, "status"].value_counts().items():
        parts.append(f"{n} {s}")
    return f"{len(df)} cases: " + ", ".join(parts)


def trade_study(df, layout=None, title=""):
    """Faceted trade-study figure of a scan/optimize results table -> matplotlib Figure."""
    layout = layout or choose_layout(df)
    with ps.style():
        return _draw(df, layout, title)


def _draw(df, layout, title):
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.lines import Line2D

    n = len(df)
    x, xticks = _positions(layout.x, df)
    y, ylabel = _y(df)
    ok = (df["status"] == "optimal").to_numpy() & np.isfinite(y)
    nosol = ~(df["status"] == "optimal").to_numpy()
    valid = valid_mask(df)
    fdim, cdim = layout.facet, layout.color
    fcode = fdim.codes(df) if fdim else np.zeros(n, int)
    ccode = cdim.codes(df) if cdim else np.zeros(n, int)
    nf = len(fdim.values) if fdim else 1
    nc = len(cdim.values) if cdim else 1
    if cdim is None:
        colors, markers = [ps.CATEGORICAL[0]], ["o"]
    elif cdim.numeric:
        colors, markers = ps.sequential_colors(nc), ["o"] * nc
    else:
        colors = [ps.CATEGORICAL[i % len(ps.CATEGORICAL)] for i in range(nc)]
        markers = [ps.CATEGORY_MARKERS[i % len(ps.CATEGORY_MARKERS)] for i in range(nc)]

    nrows, ncols = _grid(nf)
    extra_w = 1.9 if (cdim is not None and cdim.numeric) else 0.3
    fig = ps.figure((max(6.4, ps.PANEL[0] * ncols + extra_w), ps.PANEL[1] * nrows + 1.6))
    axes = np.atleast_1d(fig.subplots(nrows, ncols, sharex=True, sharey=True, squeeze=False)).ravel()
    for ax in axes[nf:]:
        ax.set_visible(False)
    axes = axes[:nf]

    # y range: the optimal rows, with the no-solution band above them
    yo = y[ok]
    lo, hi = (float(np.min(yo)), float(np.max(yo))) if ok.any() else (0.0, 1.0)
    lo, top = ps.y_range_with_band(lo, hi, nosol.any())

    for i, ax in enumerate(axes):
        inf = fcode == i
        for j in range(nc):
            sel = inf & (ccode == j)
            m = sel & ok
            if m.sum() > 1:
                order = np.argsort(x[m], kind="stable")
                xs = x[m][order]
                if len(np.unique(xs)) == len(xs):
                    ax.plot(xs, y[m][order], "-", color=colors[j], lw=0.9, alpha=0.7, zorder=2)
            mv, mi = m & valid, m & ~valid
            if mv.any():
                ax.scatter(x[mv], y[mv], color=colors[j], marker=markers[j], s=ps.VALID_STYLE["s"], zorder=3)
            if mi.any():
                ax.scatter(x[mi], y[mi], edgecolors=[colors[j]], marker=markers[j], zorder=3,
                           **{k: v for k, v in ps.INVALID_STYLE.items() if k != "marker"})
            mb = sel & nosol
            if mb.any():
                frac = ps.BAND[0] + 0.01 + (ps.BAND[1] - ps.BAND[0] - 0.02) * (j + 0.5) / nc
                ax.scatter(x[mb], np.full(mb.sum(), frac), transform=ax.get_xaxis_transform(), zorder=3,
                           color=colors[j] if cdim is not None else ps.NOSOLUTION_COLOR,
                           marker="x", s=ps.NOSOLUTION_STYLE["s"], linewidths=ps.NOSOLUTION_STYLE["linewidths"],
                           clip_on=False)
        ax.set_ylim(lo, top)
        if fdim is not None:
            ax.set_title(f"{fdim.name} = {fdim.value_label(fdim.values[i])}" if len(fdim.keys) == 1
                         else fdim.value_label(fdim.values[i]))

    ax0 = axes[0]
    if nosol.any():
        for ax in axes:
            ps.draw_band(ax, lo, top)
    pos = x[np.isfinite(x)]
    if xticks is None and len(pos) and pos.min() > 0 and pos.max() >= 20 * pos.min():
        ax0.set_xscale("log")
        from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator
        uniq = np.unique(pos)
        eps_key = layout.x is not None and layout.x.keys[0] in ("model.epsilon", "epsilon")
        if len(uniq) <= 6:
            ax0.xaxis.set_major_locator(FixedLocator(uniq))
            ax0.xaxis.set_minor_locator(NullLocator())
        if eps_key and len(uniq) <= 6:   # the scenario's own number under the physical one
            per_eps = float(ps.display_values("epsilon", [1.0], layout.x.r0)[0])
            ax0.xaxis.set_major_formatter(FuncFormatter(lambda v, _p: f"{v:.3g}\neps {v / per_eps:.3g}"))
        else:
            ax0.xaxis.set_major_formatter(FuncFormatter(lambda v, _p: f"{v:.3g}"))
        span = np.log(pos.max() / pos.min())
        ax0.set_xlim(pos.min() * np.exp(-0.06 * span), pos.max() * np.exp(0.06 * span))
    elif xticks is None and len(pos):
        span = (pos.max() - pos.min()) or max(abs(pos.max()), 1.0)
        ax0.set_xlim(pos.min() - 0.05 * span, pos.max() + 0.05 * span)
    if xticks is not None:
        ax0.set_xticks(range(len(xticks)), xticks)
        ax0.set_xlim(-0.5, len(xticks) - 0.5)
    xlabel = layout.x.label() if layout.x is not None else "case (row of the table)"
    for ax in axes:
        if ax.get_subplotspec().is_last_row() or not axes[-1].get_subplotspec().is_last_row():
            ax.set_xlabel(xlabel)
        if ax.get_subplotspec().is_first_col():
            ax.set_ylabel(ylabel)
        if xticks is not None and max(len(t) for t in xticks) > 8:
            for t in ax.get_xticklabels():
                t.set_rotation(20)
                t.set_ha("right")

    # legend: kinds of rows (neutral proxies), categorical colour values; colour bar for numeric
    grey = "0.35"
    handles = []
    if (ok & valid).any():
        handles.append(Line2D([], [], ls="none", marker="o", color=grey, label=ps.VALID_LABEL))
    if (ok & ~valid).any():
        handles.append(Line2D([], [], ls="none", marker="o", mfc="none", mec=grey, label=ps.INVALID_LABEL))
    if nosol.any():
        handles.append(Line2D([], [], ls="none", marker="x", color=ps.NOSOLUTION_COLOR if cdim is None else grey,
                              label=ps.nosolution_label(df.loc[nosol, "status"])))
    if cdim is not None and not cdim.numeric:
        handles += [Line2D([], [], ls="-", lw=0.9, marker=markers[j], color=colors[j],
                           label=f"{cdim.name}: {cdim.value_label(v)}") for j, v in enumerate(cdim.values)]
    if handles:
        fig.legend(handles=handles, loc="outside lower center",
                   ncols=ps.legend_columns(fig, [h.get_label() for h in handles]))
    if cdim is not None and cdim.numeric:
        from matplotlib.cm import ScalarMappable
        sm = ScalarMappable(norm=BoundaryNorm(np.arange(nc + 1) - 0.5, nc), cmap=ListedColormap(colors))
        cb = fig.colorbar(sm, ax=list(axes), ticks=range(nc), aspect=max(20, 4 * nc), shrink=0.95)
        k = cdim.keys[0]
        cb.ax.set_yticklabels([f"{float(ps.display_values(k, [v[0]], cdim.r0)[0]):.3g}"
                               + (f" (eps {float(v[0]):g})" if k in ("model.epsilon", "epsilon") else "")
                               for v in cdim.values])
        cb.set_label(ps.bar_label(cdim.label()))
    sub = [counts_line(df)]
    fixed = _fixed_target(df)
    if fixed:
        sub.append(fixed)
    what = ylabel.split(" [")[0]
    if layout.x is not None:
        what += f" vs {layout.x.name}"
    if cdim is not None:
        what += f", colour: {cdim.name}"
    if fdim is not None:
        what += f", panels: {fdim.name}"
    fig.suptitle((f"{title}: " if title else "") + what + "\n" + "; ".join(sub))
    return fig
