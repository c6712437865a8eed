"""Library entry points behind the CLI commands (load -> convert -> call -> table);
a notebook can call them too. Every function takes `settings` (astral.settings.Settings,
default: the built-in values)."""
from .errors import ScenarioError
from .propagate import propagate as numeric_propagate
from .scenario import load
from .settings import DEFAULT
from .tables import trajectory_frame


def _scenario(path_or_scenario):
    return load(path_or_scenario) if isinstance(path_or_scenario, str) else path_or_scenario


def propagate_problem(problem, method="numeric", points=400, phi=None, settings=DEFAULT):
    """Trajectory of a Problem by `method` ('numeric' or an analytic method; None = the
    default analytic method)."""
    if method == "numeric":
        return numeric_propagate(problem, phi=phi, points=points, settings=settings)
    from . import analytic
    return analytic.propagate(problem, phi=phi, points=points, method=method, settings=settings)


def propagate_scenario(path_or_scenario, method=None, points=None, settings=DEFAULT):
    """Propagate a scenario file (or Scenario): (DataFrame with the contract's columns,
    list of warning lines)."""
    sc = _scenario(path_or_scenario)
    prob = sc.to_problem()
    method = method or sc.model.propagate.method
    n = sc.model.propagate.points if points is None else points
    if method != "numeric":
        from .core.elements import elements_from_state
        e0 = float(elements_from_state(prob.initial.u, prob.initial.du, prob.initial.k)[1])
        if not e0 < 1.0:
            key = "departure" if sc.model.departure is not None else "initial"
            raise ScenarioError(sc.path, [(key, f"the initial orbit is not an ellipse (e = {e0:.4g}); the "
                                           "analytic methods need e < 1: use --method numeric")])
    traj = propagate_problem(prob, method=method, points=n, settings=settings)
    warnings = list(traj.warnings)
    if sc.model.departure is not None:
        warnings.append(f"planar run: {sc.model.departure.body}'s state is projected onto the ecliptic "
                        "(its inclination is dropped)")
    if traj.status in ("escape", "failed"):
        warnings.append(f"{traj.method}: {traj.message}")
    df = trajectory_frame(traj, prob.r0_au)
    return df, warnings


def compare_problem(problem, methods=None, points=400, settings=DEFAULT):
    """Error of each analytic method against the numeric propagator on the same grid
    (thesis section VIII made reproducible); methods default to every analytic method.
    Returns a list of row dicts."""
    import numpy as np

    from .analytic import METHODS
    from .constants import days_from_t
    methods = METHODS if methods is None else methods
    num = numeric_propagate(problem, points=points, settings=settings)
    rows = [{"method": "numeric", "status": num.status, "points": len(num.phi),
             "phi_end": float(num.phi[-1]), "r_end": float(num.r[-1]),
             "t_days_end": float(days_from_t(num.t[-1], problem.r0_au)),
             "max_rel_err_r": 0.0, "rms_rel_err_r": 0.0, "err_t_end_days": 0.0,
             "rel_err_t_end": 0.0, "max_abs_err_psi_deg": 0.0, "valid_fraction": 1.0, "message": num.message}]
    for m in methods:
        tr = propagate_problem(problem, method=m, phi=num.phi, settings=settings)
        # compare at the phi both tables share (an analytic event row has its own phi)
        ia = np.nonzero(np.isin(tr.phi, num.phi))[0]
        ib = np.searchsorted(num.phi, tr.phi[ia])
        rel = np.abs(tr.r[ia] - num.r[ib]) / num.r[ib]
        if tr.status == num.status == "stop_radius":
            dt, t_ref, where = float(tr.t[-1] - num.t[-1]), float(num.t[-1]), "at the stop_radius events"
        else:
            dt, t_ref, where = float(tr.t[ia[-1]] - num.t[ib[-1]]), float(num.t[ib[-1]]), "at the last common phi"
        msg = tr.warnings + ([tr.message] if tr.message else [])
        if tr.status != num.status:
            msg.append(f"ends '{tr.status}' at phi = {tr.phi[-1]:.6g} where numeric ends '{num.status}' "
                       f"at phi = {num.phi[-1]:.6g}; t error {where}")
        rows.append({
            "method": m, "status": tr.status, "points": len(ia), "phi_end": float(tr.phi[-1]),
            "r_end": float(tr.r[-1]), "t_days_end": float(days_from_t(tr.t[-1], problem.r0_au)),
            "max_rel_err_r": float(rel.max()), "rms_rel_err_r": float(np.sqrt(np.mean(rel ** 2))),
            "err_t_end_days": float(days_from_t(dt, problem.r0_au)),
            "rel_err_t_end": abs(dt) / t_ref if t_ref else 0.0,
            "max_abs_err_psi_deg": float(np.degrees(np.max(np.abs(tr.psi[ia] - num.psi[ib])))),
            "valid_fraction": float(np.mean(tr.valid)),
            "message": "; ".join(msg),
        })
    return rows


def compare_scenario(path_or_scenario, methods=None, points=None, settings=DEFAULT):
    """compare_problem for a scenario file: a DataFrame, one row per method."""
    import pandas as pd
    sc = _scenario(path_or_scenario)
    rows = compare_problem(sc.to_problem(), methods, sc.model.propagate.points if points is None else points,
                           settings=settings)
    df = pd.DataFrame(rows)
    df.insert(0, "scenario", sc.name)
    return df


def scan_cases(path_or_scenario):
    """(Scenario, cases) for a scan scenario (astral.scenario.expand.scan_cases: light records;
    every grid x zip combination validated before anything runs, so a grid value out of range
    is bad input naming the scanned key)."""
    from .scenario.expand import scan_cases as expand
    sc = _scenario(path_or_scenario)
    return sc, expand(sc)


def scan_scenario(path_or_scenario, outdir="results", settings=DEFAULT, method=None, refine=None, **kw):
    """Run a scan: cases from scan_cases, solved by astral.optimize.CaseSolver, rows
    streamed to OUTDIR/<name>.csv (astral.scan.run_scan; keyword arguments go there).
    Returns the ScanSummary."""
    from pathlib import Path

    from .optimize import CaseSolver
    from .scan import run_scan
    sc, cases = scan_cases(path_or_scenario)
    out = Path(outdir) / f"{sc.name}.csv"
    if kw.get("chunk_size") is None and sc.model.scan.chunk_size:
        kw["chunk_size"] = sc.model.scan.chunk_size
    return run_scan(cases, CaseSolver(method=method, refine=refine, settings=settings), out, **kw)
