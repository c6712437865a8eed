"""One plotting style for astral's plots and the thesis figures: sizes, fonts, grid,
colour maps, marker kinds and the axis label (quantity [unit]) of every table column.

Nothing here changes matplotlib's global state: ``figure()`` creates a figure inside
``matplotlib.rc_context(RC)`` (the Agg canvas, no pyplot window manager), so a user's
own rcParams are untouched and two figures never share state.
"""
import contextlib
from types import MappingProxyType

import numpy as np

#: matplotlib rcParams of every astral figure (applied per figure by ``style()``).
RC = MappingProxyType({
    "font.size": 9.0,
    "axes.titlesize": 9.5,
    "axes.labelsize": 9.0,
    "xtick.labelsize": 8.0,
    "ytick.labelsize": 8.0,
    "legend.fontsize": 8.0,
    "figure.titlesize": 11.0,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.6,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "lines.linewidth": 1.3,
    "lines.markersize": 5.0,
    "legend.frameon": False,
    "savefig.dpi": 110,
    "image.cmap": "viridis",
})

#: sizes in inches
SIZE_SINGLE = (8.0, 5.0)
SIZE_SQUARE = (7.6, 6.4)
PANEL = (3.6, 3.0)          # one facet of a trade-study plot

#: perceptually ordered (sequential) map for a numeric colour key
SEQUENTIAL_CMAP = "viridis"
#: distinct colours and markers for a categorical key (colour-blind safe, Okabe-Ito)
CATEGORICAL = ("#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#D55E00", "#F0E442", "#000000")
CATEGORY_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")

#: how each kind of row is drawn (matplotlib marker keywords; colour comes from the colour key)
VALID_STYLE = {"marker": "o", "s": 30}
INVALID_STYLE = {"marker": "o", "s": 34, "facecolors": "none", "linewidths": 1.2}
NOSOLUTION_STYLE = {"marker": "x", "s": 30, "linewidths": 1.3}
REFINED_STYLE = {"marker": "D", "s": 26, "facecolors": "none", "edgecolors": "k", "linewidths": 0.9}
NOSOLUTION_COLOR = "#D55E00"

VALID_LABEL = "optimum (analytic, valid)"
INVALID_LABEL = "optimum outside the analytic domain (valid = False)"
NOSOLUTION_LABEL = "infeasible / failed: no solution (top band, at its x)"


def nosolution_label(statuses):
    """Legend text of the no-solution marker naming the statuses present (NOSOLUTION_LABEL
    for infeasible and/or failed)."""
    names = sorted({str(s) for s in statuses} - {"optimal"})
    if set(names) <= {"infeasible", "failed"}:
        return NOSOLUTION_LABEL
    return f"{' / '.join(names)}: no solution (top band, at its x)"
REFINED_LABEL = "refined optimum (exact, numeric shooting)"
BAND = (0.90, 1.0)          # axes fraction of the top band holding the no-solution markers

#: column -> (quantity, unit); unit "" for a pure number. Lengths in r0 units (target.radius) are
#: drawn in AU and epsilon as a thrust acceleration, both at the table's own r0 (table_r0:
#: optimize rows carry r0_au; display_values, eps_unit).
COLUMNS = MappingProxyType({
    "model.alpha": ("power law alpha (thrust ~ r^-alpha)", ""),
    "alpha": ("power law alpha (thrust ~ r^-alpha)", ""),
    "model.epsilon": ("thrust acceleration at 1 AU", "mm/s^2"),
    "epsilon": ("thrust acceleration at 1 AU", "mm/s^2"),
    "model.accel_mm_s2": ("thrust acceleration at r0", "mm/s^2"),
    "model.r0_au": ("reference radius r0", "AU"),
    "target.radius": ("target radius", "AU"),
    "target.days": ("time of flight (fixed)", "days"),
    "target.max_days": ("flight-time limit", "days"),
    "target.body": ("target body", ""),
    "thrust.angle_deg": ("thrust angle from transverse", "deg"),
    "angle_deg": ("thrust angle from transverse", "deg"),
    "thrust.elevation_deg": ("thrust elevation", "deg"),
    "departure.vinf_kms": ("launch excess speed", "km/s"),
    "vinf_kms": ("launch excess speed", "km/s"),
    "initial.elements.e": ("initial eccentricity e0", ""),
    "initial.elements.omega_deg": ("initial periapsis omega0", "deg"),
    "optimize.vary": ("free variables (optimize.vary)", ""),
    "optimize.objective": ("objective", ""),
    "departure": ("departure date", ""),
    "arrival": ("arrival date", ""),
    "t_days": ("flight time", "days"),
    "t_days_refined": ("flight time (refined)", "days"),
    "r_end": ("final radius", "r0"),
    "miss_numeric": ("numeric miss of the analytic optimum", "r0"),
    "dv": ("delta-v", "km/s"),
    "phi": ("polar angle phi", "rad"),
    "e": ("eccentricity e", ""),
    "omega_deg": ("argument of periapsis omega", "deg"),
    "f": ("inverse semi-latus rectum f", "1/r0"),
})

#: objective_name -> (quantity, unit) of the objective column
OBJECTIVES = MappingProxyType({
    "min_time": ("flight time", "days"),
    "min_epsilon": ("thrust acceleration at 1 AU", "mm/s^2"),
    "max_radius": ("final radius", "r0"),
    "min_dv": ("delta-v", "km/s"),
    "min_vinf": ("launch excess speed", "km/s"),
    "feasible": ("flight time", "days"),
})

EPS_COLUMNS = ("model.epsilon", "epsilon", "min_epsilon")   # drawn as a thrust acceleration (eps_unit)
R0_LENGTHS = ("target.radius",)     # lengths in r0 units, drawn in AU at the table's r0 (display_values)


def table_r0(df):
    """The one reference radius r0 [AU] of a results table: its rows' r0_au (optimize rows carry
    it), else a scanned model.r0_au, else the default 1 AU; None when the rows differ."""
    import pandas as pd
    for col in ("r0_au", "model.r0_au"):
        if df is not None and col in df:
            r = pd.to_numeric(df[col], errors="coerce").dropna().unique()
            if len(r) > 1:
                return None
            if len(r) == 1:
                return float(r[0])
    return 1.0


def eps_unit(r0=1.0):
    """(factor from eps, quantity, unit) of epsilon as drawn for a table of reference radius r0
    [AU] (table_r0): the thrust acceleration at r0 in mm/s^2 (eps times the gravity mu/r0^2
    there, labelled "at 1.524 AU"), or eps itself for r0 None (rows of different r0: no
    one physical scale)."""
    from .constants import accel_mm_s2_from_epsilon
    if r0 is None:
        return 1.0, "thrust/gravity ratio eps at r0 (r0 differs between rows)", ""
    return float(accel_mm_s2_from_epsilon(1.0, r0)), f"thrust acceleration at {r0:g} AU", "mm/s^2"


def display_values(column, values, r0=1.0):
    """Values of a column as drawn (its label's unit): epsilon -> the thrust acceleration at the
    table's r0 in mm/s^2 (eps_unit); a length in r0 units (R0_LENGTHS) -> AU (r0 None: as it
    is, labelled r0); others as they are."""
    if column in EPS_COLUMNS:
        return np.asarray(values, float) * eps_unit(r0)[0]
    if column in R0_LENGTHS and r0 is not None:           # r0 units -> AU
        return np.asarray(values, float) * r0
    return values


def label(column, objective_name=None, r0=1.0):
    """Axis label 'quantity [unit]' of a table column (the objective by objective_name);
    an unknown column is its own name; epsilon in the unit of a table of reference radius r0
    (eps_unit)."""
    if column in EPS_COLUMNS or (column == "objective" and objective_name == "min_epsilon"):
        _f, q, u = eps_unit(r0)
    elif column == "objective":
        q, u = OBJECTIVES.get(objective_name or "", (f"objective ({objective_name})" if objective_name
                                                     else "objective", ""))
    else:
        q, u = COLUMNS.get(column, (column, ""))
        if column in R0_LENGTHS and r0 is None:          # rows of different r0: drawn in r0 units
            u = "r0"
    return f"{q} [{u}]" if u else q


def bar_label(text, width=36):
    """A colour bar's label, broken before its last ' at ' when longer than `width` characters
    (a vertical label longer than the bar leaves the figure): 'thrust acceleration at 1.524 AU
    [mm/s^2]' -> 'thrust acceleration [mm/s^2]' over 'at 1.524 AU'."""
    if len(text) <= width or " at " not in text:
        return text
    head, _sep, tail = text.rpartition(" at ")
    where, _b, unit = tail.partition(" [")
    return f"{head}{' [' + unit if unit else ''}\nat {where}"


#: short names for facet titles and legends
SHORT = MappingProxyType({"model.alpha": "alpha", "alpha": "alpha", "model.epsilon": "thrust", "epsilon": "thrust",
         "thrust.angle_deg": "angle", "optimize.vary": "optimized", "target.radius": "target r",
         "departure.vinf_kms": "v_inf", "target.days": "flight time"})


def short_label(column):
    """Facet / legend name of a column: a short name, else its quantity without the parenthesis."""
    return SHORT.get(column) or COLUMNS.get(column, (column, ""))[0].split(" (")[0]


def format_value(column, value, r0=1.0):
    """One value for a facet title or legend: numbers with %g and the unit (epsilon also as eps,
    in the table's unit: eps_unit)."""
    if column == "optimize.vary":
        free = str(value).strip("[] ").replace("'", "").replace('"', "")
        return free or "none"
    try:
        v = float(value)
    except (TypeError, ValueError):
        return str(value)
    if column in ("model.epsilon", "epsilon"):
        f, _q, unit = eps_unit(r0)
        return f"{v * f:.3g} {unit} (eps = {v:g})" if unit else f"eps = {v:g}"
    if column in R0_LENGTHS:
        return f"{float(display_values(column, [v], r0)[0]):.4g} AU" if r0 is not None else f"{v:g} r0"
    u = COLUMNS.get(column, ("", ""))[1]
    return f"{v:g} {u}".strip() if u and u != "r0" else f"{v:g}"


@contextlib.contextmanager
def style():
    """Context in which astral's rcParams apply (matplotlib.rc_context; nothing global)."""
    import matplotlib
    with matplotlib.rc_context(RC):
        yield


def figure(figsize=SIZE_SINGLE, layout="constrained"):
    """A new matplotlib Figure in astral's style on the Agg canvas (not registered with pyplot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    with style():
        fig = Figure(figsize=figsize, layout=layout)
    FigureCanvasAgg(fig)
    return fig


def subplots(nrows=1, ncols=1, figsize=SIZE_SINGLE, **kw):
    """(Figure, axes) like pyplot.subplots, in astral's style; axes created inside the style."""
    fig = figure(figsize)
    with style():
        axes = fig.subplots(nrows, ncols, **kw)
    return fig, axes


def sequential_colors(n):
    """n colours along the sequential map (ordered light-to-dark by value rank)."""
    import matplotlib
    cmap = matplotlib.colormaps[SEQUENTIAL_CMAP]
    return [cmap(x) for x in (np.linspace(0.0, 0.9, n) if n > 1 else [0.45])]


def legend_columns(fig, labels, char_in=0.062):
    """How many columns of a figure legend of these labels fit the figure's width (>= 1)."""
    width = max((len(str(lab)) for lab in labels), default=1) * char_in + 0.5
    return max(1, min(len(labels), int(fig.get_figwidth() * 0.95 // width)))


def y_range_with_band(lo, hi, band):
    """(bottom, top) of a y axis holding data in [lo, hi] (5 % margins) and, when band, the
    no-solution band above it (BAND, axes fraction)."""
    pad = 0.05 * (hi - lo if hi > lo else max(abs(hi), 1.0))
    lo, hi = lo - pad, hi + pad
    return lo, (lo + (hi - lo) / (BAND[0] - 0.02) if band else hi)


def draw_band(ax, lo, top):
    """Shade the no-solution band of an axes with y range (lo, top) and keep the y tick labels
    off it (it holds markers, not values). Call after the y limits are final."""
    y0 = lo + (top - lo) * BAND[0]
    ax.axhspan(y0, top, color="0.92", zorder=0, lw=0)
    from matplotlib.ticker import FixedLocator
    ticks = [t for t in ax.get_yticks() if lo <= t <= y0]
    ax.yaxis.set_major_locator(FixedLocator(ticks))


def save(fig, path, dpi=None):
    """Write a figure (format by suffix) inside the style (so savefig uses its dpi)."""
    with style():
        fig.savefig(path, dpi=dpi or RC["savefig.dpi"])
