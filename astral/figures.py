"""The thesis's Figs. 2-9, recomputed (matplotlib, Agg backend).

Figs. 2-5: e, omega, f vs phitilde for alpha = 0, 1, 1.5, 2, 3 (transverse and 45 deg
thrust; all-eccentricity and linearized). Figs. 6-7: e from the two, e0 = 0.1 and 0.5.
Fig. 8: the all-e first approximation vs the numeric propagator (thesis Fig. 8 case).
Fig. 9: the second approximation vs numeric for the Melbourne-Sauer initial orbit.
"""
import math
from pathlib import Path

import numpy as np

from . import plotstyle as ps

ALPHAS = (0.0, 1.0, 1.5, 2.0, 3.0)
PHIT = np.linspace(0.0, 0.5, 401)


def slow_histories(alpha, angle_deg, e0, linearized, f0=1.0, omega0=0.0, phit=PHIT):
    """(f, e, omega_deg) of the first approximation vs phitilde; NaN after the analytic escape."""
    eta, zeta = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    if linearized:
        from .analytic.linear import slow_linear
        f, ec, es, _I, esc = slow_linear(alpha, eta, zeta, f0, e0 * math.cos(omega0), e0 * math.sin(omega0), phit)
        e, om = np.hypot(ec, es), np.arctan2(es, ec)
    else:
        from .analytic.averaged import slow_solution
        s = slow_solution(alpha, eta, zeta, f0, e0, omega0, phit)
        f, e, om, esc = s.f, s.e, s.omega, s.escape
    f, e, om = (np.where(esc, np.nan, np.broadcast_to(x, phit.shape)) for x in (f, e, om))
    return f, e, np.degrees(np.unwrap(np.nan_to_num(om)) + 0 * om)


PHIT_LABEL = "slow angle phitilde = eps phi [rad]"
ELEMENT_LABELS = {"e": "eccentricity e", "omega": "argument of periapsis omega [deg]",
                  "f": "f = 1/p, inverse semi-latus rectum [1/r0]"}


def _omega_note(angle_deg):
    """Why the omega panel is flat where theory makes it so (None where it is not)."""
    if angle_deg == 0:
        return ("omega = omega0 = 0 on every curve:\nwith transverse thrust (zeta = 0) the\n"
                "averaged d omega / d phitilde vanishes\nfor every alpha (odd in the anomaly)")
    return ("alpha = 2: omega constant by theory\n(the averaged radial-thrust term\n"
            "of d omega / d phitilde is 0 at alpha = 2)")


def fig_elements(num, angle_deg, linearized, e0=0.1):
    """Figs. 2-5: e, omega, f vs phitilde for each alpha (first approximation)."""
    with ps.style():
        fig = ps.figure((13.0, 4.8))
        axes = fig.subplots(1, 3)
        for i, alpha in enumerate(ALPHAS):
            f, e, om = slow_histories(alpha, angle_deg, e0, linearized)
            for ax, y in zip(axes, (e, om, f)):
                ax.plot(PHIT, y, color=ps.sequential_colors(len(ALPHAS))[i], label=f"alpha = {alpha:g}")
        for ax, key in zip(axes, ("e", "omega", "f")):
            ax.set_xlabel(PHIT_LABEL)
            ax.set_ylabel(ELEMENT_LABELS[key])
        if all(np.allclose(np.nan_to_num(ln.get_ydata()), 0.0) for ln in axes[1].get_lines()):
            axes[1].set_ylim(-10.0, 10.0)   # a flat omega = 0 panel: a readable scale, not +-0.05 deg
        axes[1].text(0.5, 0.62, _omega_note(angle_deg), transform=axes[1].transAxes, ha="center", va="center",
                     fontsize=7.5, bbox={"boxstyle": "round", "fc": "white", "ec": "0.7"})
        h, lab = axes[0].get_legend_handles_labels()
        fig.legend(h, lab, loc="outside lower center", ncols=len(ALPHAS), title="power law (thrust ~ r^-alpha)")
        kind = ("linearized eccentricity (eqs. (79)-(91))" if linearized
                else "all eccentricities (general-alpha averaged equations)")
        thrust = "transverse thrust" if angle_deg == 0 else f"thrust at {angle_deg:g} deg from transverse"
        fig.suptitle(f"Fig. {num}. Variations of e, omega, f: {thrust}, {kind}\n"
                     f"case: first approximation, f0 = 1, e0 = {e0}, omega0 = 0; curves end at the analytic "
                     "escape (f -> 0)")
    return fig


def fig_difference(num, e0):
    """Figs. 6-7: e from the all-eccentricity and the linearized first approximation."""
    from matplotlib.lines import Line2D
    with ps.style():
        fig = ps.figure((11.0, 4.8))
        axes = fig.subplots(1, 2, sharey=True)
        cols = ps.sequential_colors(len(ALPHAS))
        for ax, angle in zip(axes, (0.0, 45.0)):
            for i, alpha in enumerate(ALPHAS):
                _, e_all, _ = slow_histories(alpha, angle, e0, False)
                _, e_lin, _ = slow_histories(alpha, angle, e0, True)
                ax.plot(PHIT, e_all, color=cols[i])
                ax.plot(PHIT, e_lin, "--", color=cols[i])
            ax.set_title("transverse thrust" if angle == 0 else "thrust at 45 deg from transverse")
            ax.set_xlabel(PHIT_LABEL)
        axes[0].set_ylabel(ELEMENT_LABELS["e"])
        handles = [Line2D([], [], color=c, label=f"alpha = {a:g}") for c, a in zip(cols, ALPHAS)]
        handles += [Line2D([], [], color="0.3", label="all eccentricities"),
                    Line2D([], [], color="0.3", ls="--", label="linearized (79)-(91)")]
        fig.legend(handles=handles, loc="outside lower center",
                   ncols=ps.legend_columns(fig, [h.get_label() for h in handles]))
        fig.suptitle(f"Fig. {num}. Eccentricity: linearized (dashed) vs all-eccentricity (solid) first "
                     f"approximation\ncase: f0 = 1, e0 = {e0}, omega0 = 0; alpha = 1.5: de = 0; alpha = 3: the two "
                     "rates are identical, solid and dashed coincide")
    return fig


def _xy(tr):
    return np.cos(tr.phi) / tr.u, np.sin(tr.phi) / tr.u


def fig_trajectories(num, scenarios, method, title):
    """Figs. 8-9: analytic (method) vs numeric trajectories of the scenarios, one panel each."""
    from .api import propagate_problem
    from .scenario import load
    with ps.style():
        fig = ps.figure((4.6 * len(scenarios) + 0.6, 5.6))
        axes = np.atleast_1d(fig.subplots(1, len(scenarios)))
        for ax, path in zip(axes, scenarios):
            sc = load(str(path))
            prob = sc.to_problem()
            num_tr = propagate_problem(prob, "numeric", points=sc.model.propagate.points)
            ana = propagate_problem(prob, method, phi=num_tr.phi)
            ax.plot(*_xy(num_tr), "k-", lw=1.3, label="numeric (exact eq. (15), DOP853 rtol 1e-12)")
            ax.plot(*_xy(ana), "--", color="#D55E00", lw=1.1, label=f"analytic: {method} approximation")
            n = min(len(ana.phi), len(num_tr.phi))
            err = np.max(np.abs(ana.r[:n] - num_tr.r[:n]) / num_tr.r[:n])
            ax.plot([0], [0], "o", color="#F0C000", mec="#B08000", ms=7, label="Sun")
            ax.set_title(f"{sc.name}: alpha = {prob.alpha:g}, eps = {prob.eps:g}\n"
                         f"max |dr|/r = {err:.3g}")
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_xlabel("x = r cos phi [r0]")
            ax.set_ylabel("y = r sin phi [r0]")
        h, lab = axes[0].get_legend_handles_labels()
        fig.legend(h, lab, loc="outside lower center", ncols=ps.legend_columns(fig, lab))
        fig.suptitle(f"Fig. {num}. {title}\nlengths in units of r0; phi from the initial radius vector")
    return fig


def make_all(outdir, scenarios_dir):
    """Write fig2.png ... fig9.png into outdir; returns the paths."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    sd = Path(scenarios_dir)
    figs = {
        "fig2": lambda: fig_elements(2, 0.0, False),
        "fig3": lambda: fig_elements(3, 45.0, False),
        "fig4": lambda: fig_elements(4, 0.0, True),
        "fig5": lambda: fig_elements(5, 45.0, True),
        "fig6": lambda: fig_difference(6, 0.1),
        "fig7": lambda: fig_difference(7, 0.5),
        "fig8": lambda: fig_trajectories(8, [sd / "thesis-fig8.yaml"], "first",
                                         "All-eccentricity trajectory vs numerical integration"),
        "fig9": lambda: fig_trajectories(9, [sd / f"thesis-fig9-alpha{a}.yaml" for a in ("0", "1.4", "1.9")],
                                         "second", "Second approximation vs numerical integration "
                                                   "(Melbourne-Sauer initial orbit)"),
    }
    paths = []
    for name, make in figs.items():
        p = out / f"{name}.png"
        ps.save(make(), p)
        paths.append(p)
    return paths
