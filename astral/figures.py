"""The thesis's Figs. 2-9, recomputed (matplotlib, Agg backend).

Figs. 2-5: e, omega, f vs phitilde for alpha = 0, 1, 1.5, 2, 3 (transverse and 45 deg
thrust; all-eccentricity and linearized). Figs. 6-7: e from the two, e0 = 0.1 and 0.5.
Fig. 8: the all-e first approximation vs the numeric propagator (thesis Fig. 8 case).
Fig. 9: the second approximation vs numeric for the Melbourne-Sauer initial orbit.
"""
import math
from pathlib import Path

import numpy as np

ALPHAS = (0.0, 1.0, 1.5, 2.0, 3.0)
PHIT = np.linspace(0.0, 0.5, 401)


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def slow_histories(alpha, angle_deg, e0, linearized, f0=1.0, omega0=0.0, phit=PHIT):
    """(f, e, omega_deg) of the first approximation vs phitilde; NaN after the analytic escape."""
    eta, zeta = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    if linearized:
        from .analytic.linear import slow_linear
        f, h, k, _I, esc = slow_linear(alpha, eta, zeta, f0, e0 * math.cos(omega0), e0 * math.sin(omega0), phit)
        e, om = np.hypot(h, k), np.arctan2(k, h)
    else:
        from .analytic.averaged import slow_solution
        s = slow_solution(alpha, eta, zeta, f0, e0, omega0, phit)
        f, e, om, esc = s.f, s.e, s.omega, s.escape
    f, e, om = (np.where(esc, np.nan, np.broadcast_to(x, phit.shape)) for x in (f, e, om))
    return f, e, np.degrees(np.unwrap(np.nan_to_num(om)) + 0 * om)


def _caption(fig, text):
    fig.text(0.01, 0.005, text, fontsize=7, ha="left", va="bottom", wrap=True)


def fig_elements(num, angle_deg, linearized, e0=0.1):
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2))
    for alpha in ALPHAS:
        f, e, om = slow_histories(alpha, angle_deg, e0, linearized)
        for ax, y in zip(axes, (e, om, f)):
            ax.plot(PHIT, y, label=f"alpha = {alpha:g}")
    for ax, lab in zip(axes, ("e", "omega [deg]", "f")):
        ax.set_xlabel("phitilde = eps phi")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    kind = "linearized eccentricity (eqs. (79)-(91))" if linearized else "all eccentricities (general-alpha averaged equations)"
    thrust = "transverse thrust" if angle_deg == 0 else f"{angle_deg:g} deg thrust"
    fig.suptitle(f"Fig. {num}. Variations of e, omega, f - {thrust}, {kind}")
    _caption(fig, f"astral figures: first approximation, f0 = 1, e0 = {e0}, omega0 = 0; curves end at the "
                  "analytic escape (f -> 0).")
    fig.tight_layout(rect=(0, 0.04, 1, 0.95))
    return fig


def fig_difference(num, e0):
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, angle in zip(axes, (0.0, 45.0)):
        for alpha in ALPHAS:
            _, e_all, _ = slow_histories(alpha, angle, e0, False)
            _, e_lin, _ = slow_histories(alpha, angle, e0, True)
            line, = ax.plot(PHIT, e_all, label=f"alpha = {alpha:g}, all e")
            ax.plot(PHIT, e_lin, "--", color=line.get_color())
        ax.set_title("transverse" if angle == 0 else "45 deg")
        ax.set_xlabel("phitilde")
        ax.set_ylabel("e")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"Fig. {num}. Linearized (dashed) vs all-eccentricity (solid), e0 = {e0}")
    _caption(fig, "astral figures: solid = general-alpha averaged equations, dashed = linearized closed forms "
                  "(79)-(91); alpha = 1.5 and 3 coincide (de = 0 / identical rates).")
    fig.tight_layout(rect=(0, 0.04, 1, 0.95))
    return fig


def _xy(tr):
    return np.cos(tr.phi) / tr.u, np.sin(tr.phi) / tr.u


def fig_trajectories(num, scenarios, method, title):
    from .api import propagate_problem
    from .scenario import load
    plt = _plt()
    fig, axes = plt.subplots(1, len(scenarios), figsize=(5.2 * len(scenarios), 5.2), squeeze=False)
    for ax, path in zip(axes[0], scenarios):
        sc = load(path)
        prob = sc.to_problem()
        num_tr = propagate_problem(prob, "numeric", points=sc.model.propagate.points)
        ana = propagate_problem(prob, method, phi=num_tr.phi)
        ax.plot(*_xy(num_tr), "k-", lw=1.2, label="numeric (eq. (15))")
        ax.plot(*_xy(ana), "r--", lw=1.0, label=f"analytic: {method}")
        n = min(len(ana.phi), len(num_tr.phi))
        err = np.max(np.abs(ana.r[:n] - num_tr.r[:n]) / num_tr.r[:n])
        ax.set_title(f"alpha = {prob.alpha:g}, eps = {prob.eps:g}\nmax |dr|/r = {err:.3g}", fontsize=9)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.plot([0], [0], "yo")
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f"Fig. {num}. {title}")
    _caption(fig, "astral figures: x = r cos phi, y = r sin phi in units of r0; numeric = DOP853 at "
                  "rtol 1e-12 on the exact equations.")
    fig.tight_layout(rect=(0, 0.04, 1, 0.93))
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
    plt = _plt()
    paths = []
    for name, make in figs.items():
        fig = make()
        p = out / f"{name}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths
