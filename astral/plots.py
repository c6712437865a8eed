"""Plots (matplotlib, Agg): porkchop-style scan maps, trajectories, element histories."""
from pathlib import Path

import numpy as np
import pandas as pd

# mean orbital radii in AU (semi-major axes, J2000; for drawing reference circles only)
PLANET_A_AU = {"mercury": 0.387, "venus": 0.723, "earth": 1.0, "mars": 1.524, "jupiter": 5.203,
               "saturn": 9.537, "uranus": 19.19, "neptune": 30.07}


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def porkchop(df, title=""):
    """Departure date vs flight time, coloured by the objective; non-optimal cases marked x."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 5.5))
    dep = pd.to_datetime(df["departure"])
    ok = df["status"] == "optimal"
    y = df["t_days"] if "t_days" in df else df["objective"]
    sc = ax.scatter(dep[ok], y[ok], c=df.loc[ok, "objective"], cmap="viridis", s=28)
    if ok.any():
        fig.colorbar(sc, ax=ax, label="objective")
    if "t_days_refined" in df and df.loc[ok, "t_days_refined"].notna().any():
        ax.scatter(dep[ok], df.loc[ok, "t_days_refined"], facecolors="none", edgecolors="k", s=40,
                   label="refined (exact, numeric shooting)")
    if "valid" in df:
        inval = ok & ~df["valid"].astype(str).str.lower().isin(["true", "1"])
        if inval.any():
            ax.scatter(dep[inval], y[inval], marker="s", facecolors="none", edgecolors="orange", s=70,
                       label="outside the analytic domain (valid = False)")
    bad = ~ok
    if bad.any():
        yb = np.where(np.isfinite(y[bad]), y[bad], np.nanmax(y[ok]) if ok.any() else 0.0)
        ax.scatter(dep[bad], yb, marker="x", color="red", s=22, label="infeasible / failed")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize=8)
    ax.set_xlabel("departure date")
    ax.set_ylabel("flight time [days]" if "t_days" in df else "objective")
    ax.grid(alpha=0.3)
    ax.set_title(title or "launch opportunities")
    fig.autofmt_xdate()
    fig.tight_layout()
    return fig


def scanned_columns(df):
    """A results table's scanned columns (those before `case`, dotted grid keys), without
    departure/arrival -> list (empty for an optimize table)."""
    cols = list(df.columns)
    head = cols[:cols.index("case")] if "case" in cols else []
    return [c for c in head if c not in ("departure", "arrival")]


def _positions(values):
    """Column values -> (x positions, tick labels or None): numbers as they are, anything
    else as categories 0, 1, ... in order of first appearance."""
    num = pd.to_numeric(values, errors="coerce")
    if num.notna().all():
        return num.to_numpy(float), None
    cats = list(dict.fromkeys(values.astype(str)))
    return values.astype(str).map({c: i for i, c in enumerate(cats)}).to_numpy(float), cats


def results(df, title=""):
    """Objective (or t_days) against the first scanned column, one series per value of
    the second (else against the row index); infeasible / failed rows marked x."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 5.5))
    ok = (df["status"] == "optimal").to_numpy()
    use_obj = "objective" in df and pd.to_numeric(df["objective"], errors="coerce")[ok].notna().any()
    ycol = "objective" if use_obj or "t_days" not in df else "t_days"
    y = pd.to_numeric(df[ycol], errors="coerce").to_numpy(float) if ycol in df else np.full(len(df), np.nan)
    scanned = scanned_columns(df)
    if scanned:
        x, ticks = _positions(df[scanned[0]])
        xlabel = scanned[0]
    else:
        x, ticks, xlabel = np.arange(len(df), dtype=float), None, "case (row of the table)"
    groups = ([(None, np.ones(len(df), bool))] if len(scanned) < 2 else
              [(v, (df[scanned[1]].astype(str) == v).to_numpy())
               for v in dict.fromkeys(df[scanned[1]].astype(str))])
    for v, sel in groups:
        m = sel & ok
        if not m.any() and v is not None:   # a series with no optimal row: only its x markers
            continue
        order = np.argsort(x[m], kind="stable")
        xs, ys = x[m][order], y[m][order]
        line = "-" if len(np.unique(xs)) == len(xs) else "none"   # repeated x (zip, more keys): points
        ax.plot(xs, ys, marker="o", linestyle=line, ms=5,
                label="optimal" if v is None else f"{scanned[1]} = {v}")
    bad = ~ok
    if bad.any():
        top = np.nanmax(y[ok]) if np.isfinite(y[ok]).any() else 0.0
        ax.scatter(x[bad], np.where(np.isfinite(y[bad]), y[bad], top), marker="x", color="red", s=30,
                   zorder=3, label="infeasible / failed (no value: drawn at the top)")
    pos = x[np.isfinite(x)]
    if ticks is None and len(pos) and pos.min() > 0 and pos.max() >= 20 * pos.min():
        ax.set_xscale("log")
    if ticks is not None:
        ax.set_xticks(range(len(ticks)), ticks)
    ax.legend(loc="best", fontsize=8)
    ax.set_xlabel(xlabel)
    name = df["objective_name"].dropna().iloc[0] if ycol == "objective" and "objective_name" in df \
        and df["objective_name"].notna().any() else None
    ax.set_ylabel("flight time [days]" if ycol == "t_days" else f"objective ({name})" if name else "objective")
    ax.grid(alpha=0.3)
    ax.set_title(title or "results")
    fig.tight_layout()
    return fig


def trajectory(trajs, r0_au=1.0, planets=(), title=""):
    """x-y plot of trajectories (list of (label, Trajectory)) with planets' circular orbits."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    for name in planets:
        a = PLANET_A_AU[name] / r0_au
        th = np.linspace(0, 2 * np.pi, 361)
        ax.plot(a * np.cos(th), a * np.sin(th), ":", color="0.6", lw=0.8)
        ax.annotate(name, (a, 0), fontsize=7, color="0.4")
    styles = ["k-", "r--", "b-.", "g:"]
    for (label, tr), st in zip(trajs, styles * 4):
        ax.plot(np.cos(tr.phi) / tr.u, np.sin(tr.phi) / tr.u, st, lw=1.1, label=label)
    ax.plot([0], [0], "o", color="orange")
    ax.set_aspect("equal")
    ax.set_xlabel("x [r0]")
    ax.set_ylabel("y [r0]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    return fig


def elements(df, title=""):
    """Osculating e, omega, f vs phi from a propagate table."""
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for ax, col in zip(axes, ("e", "omega_deg", "f")):
        ax.plot(df["phi"], df[col], lw=1)
        ax.set_ylabel(col)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("phi [rad]")
    axes[0].set_title(title or "osculating elements")
    fig.tight_layout()
    return fig


def save(fig, path):
    """Save a figure atomically (temporary file + rename)."""
    import os
    path = Path(path)
    from .tables import temp_beside
    fd, tmp = temp_beside(path, suffix=path.suffix)     # mode honours the umask
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=110)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
        _plt().close(fig)
    return path


def plot_file(path, output=None, kind=None):
    """Plot a results CSV (scan/optimize with departure dates: porkchop; without: objective
    vs the scanned columns or the row; propagate: trajectory or elements) or a scenario YAML
    (analytic and numeric trajectories overlaid). Returns the PNG path."""
    from .errors import BadInput
    p = Path(path)
    out = Path(output) if output else p.with_suffix(".png")
    if p.suffix in (".yaml", ".yml"):
        from .api import propagate_problem
        from .scenario import load
        sc = load(str(p))
        prob = sc.to_problem()
        num = propagate_problem(prob, "numeric", points=sc.model.propagate.points)
        ana = propagate_problem(prob, None, phi=num.phi)
        rmax = float(np.max(num.r)) * prob.r0_au
        planets = [n for n, a in PLANET_A_AU.items() if a <= 1.3 * rmax]
        fig = trajectory([("numeric", num), (f"analytic ({ana.method})", ana)], prob.r0_au, planets,
                         title=sc.name)
        return save(fig, out)
    try:
        df = pd.read_csv(p)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise BadInput(f"{p}: cannot read a CSV table: {exc}") from None
    is_results = "status" in df.columns and ("objective" in df.columns or "t_days" in df.columns)
    if kind is None:
        kind = ("porkchop" if "departure" in df.columns else "objective" if is_results
                else "trajectory" if "phi" in df.columns else None)
    if kind == "porkchop":
        if "departure" not in df.columns or "status" not in df.columns:
            raise BadInput(f"{p}: a porkchop plot needs the scan columns departure, status, objective")
        fig = porkchop(df, title=p.stem)
    elif kind == "objective":
        if not is_results:
            raise BadInput(f"{p}: an objective plot needs a scan/optimize table (status, objective or t_days)")
        fig = results(df, title=p.stem)
    elif kind in ("trajectory", "elements"):
        if "phi" not in df.columns:
            raise BadInput(f"{p}: a trajectory plot needs a propagate table (phi, r, ...)")
        if kind == "elements":
            fig = elements(df, title=p.stem)
        else:
            from .problem import Trajectory
            z = np.zeros(len(df))
            tr = Trajectory(phi=df.phi.values, u=df.u.values, du=z, k=df.k.values, t=df.t.values,
                            psi=z, dpsi=z, method="table")
            fig = trajectory([(p.stem, tr)], title=p.stem)
    else:
        raise BadInput(f"{p}: not a scan/optimize or propagate table (no departure or phi column)")
    return save(fig, out)
