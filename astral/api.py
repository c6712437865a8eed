"""Library entry points behind the CLI commands; a notebook can call them too."""
from . import numeric
from .scenario import load
from .tables import trajectory_frame


def propagate_problem(problem, method="numeric", points=400, phi=None):
    """Trajectory of a Problem by `method` (numeric | first | linear | second | semi | None = default)."""
    if method == "numeric":
        return numeric.propagate(problem, phi=phi, points=points)
    from . import analytic
    return analytic.propagate(problem, phi=phi, points=points, method=method)


def propagate_scenario(path_or_scenario, method=None, points=None):
    """Propagate a scenario file (or Scenario): (DataFrame with the contract's columns,
    list of warning lines)."""
    sc = load(path_or_scenario) if isinstance(path_or_scenario, str) else path_or_scenario
    prob = sc.to_problem()
    method = method or sc.model.propagate.method
    n = sc.model.propagate.points if points is None else points
    if method != "numeric":
        from .elements import elements_from_state
        e0 = float(elements_from_state(prob.initial.u, prob.initial.du, prob.initial.k)[1])
        if not e0 < 1.0:
            from .scenario import ScenarioError
            key = "departure" if sc.model.departure is not None else "initial"
            raise ScenarioError(sc.path, [(key, f"the initial orbit is not an ellipse (e = {e0:.4g}); the "
                                           "analytic methods need e < 1: use --method numeric")])
    traj = propagate_problem(prob, method=method, points=n)
    warnings = list(traj.warnings)
    if sc.model.departure is not None:
        warnings.append(f"planar run: {sc.model.departure.body}'s state is projected onto the ecliptic "
                        "(its inclination is dropped)")
    if traj.status in ("escape", "failed"):
        warnings.append(f"{traj.method}: {traj.message}")
    df = trajectory_frame(traj, prob.r0_au)
    return df, warnings


def compare_problem(problem, methods=("first", "linear", "second", "semi"), points=400):
    """Error of each analytic method against the numeric propagator on the same grid
    (thesis section VIII made reproducible). Returns a list of row dicts."""
    import numpy as np
    from .constants import days_from_t
    num = numeric.propagate(problem, points=points)
    rows = [{"method": "numeric", "status": num.status, "points": len(num.phi),
             "phi_end": float(num.phi[-1]), "r_end": float(num.r[-1]),
             "t_days_end": float(days_from_t(num.t[-1], problem.r0_au)),
             "max_rel_err_r": 0.0, "rms_rel_err_r": 0.0, "err_t_end_days": 0.0,
             "rel_err_t_end": 0.0, "valid_fraction": 1.0, "message": num.message}]
    for m in methods:
        tr = propagate_problem(problem, method=m, phi=num.phi)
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
            "valid_fraction": float(np.mean(tr.valid)),
            "message": "; ".join(msg),
        })
    return rows


def compare_scenario(path_or_scenario, methods=("first", "linear", "second", "semi"), points=None):
    """compare_problem for a scenario file: a DataFrame, one row per method."""
    import pandas as pd
    sc = load(path_or_scenario) if isinstance(path_or_scenario, str) else path_or_scenario
    rows = compare_problem(sc.to_problem(), methods, sc.model.propagate.points if points is None else points)
    df = pd.DataFrame(rows)
    df.insert(0, "scenario", sc.name)
    return df


def scan_cases(path_or_scenario):
    """(Scenario, cases) for a scan scenario; every per-case scenario is validated, so a
    grid value out of range is bad input naming the scanned key (nothing runs)."""
    from .scan import expand_cases
    from .scenario import ScenarioError, validate_mapping
    sc = load(path_or_scenario) if isinstance(path_or_scenario, str) else path_or_scenario
    if sc.model.scan is None:
        raise ScenarioError(sc.path, [("scan", "a scan needs a scan section (departure dates and/or grid)")])
    raw = dict(sc.raw)
    if sc.model.scan.departure is not None and "departure" not in raw:
        raw["departure"] = {"body": "earth", "date": sc.model.scan.departure.start}
    try:
        cases = expand_cases(raw)
    except ValueError as exc:   # e.g. repeated grid values -> identical cases: bad input, exit 2
        raise ScenarioError(sc.path, [("scan", str(exc))]) from None
    problems = []
    for c in cases:
        try:
            validate_mapping(c.scenario, sc.path)
        except ScenarioError as exc:
            where = ", ".join(f"{k}={v}" for k, v in c.scanned.items())
            problems += [(k, f"{m} (in the case {where})") for k, m in exc.problems]
            if len(problems) > 20:
                break
    if problems:
        raise ScenarioError(sc.path, problems)
    return sc, cases


def scan_scenario(path_or_scenario, outdir="results", **kw):
    """Run a scan: cases from scan_cases, solved by astral.optimize.solve_case, rows
    streamed to OUTDIR/<name>.csv (scan.run_scan). Returns the ScanSummary."""
    from pathlib import Path
    from .optimize import solve_case
    from .scan import run_scan
    sc, cases = scan_cases(path_or_scenario)
    out = Path(outdir) / f"{sc.name}.csv"
    if kw.get("chunk_size") is None and sc.model.scan.chunk_size:
        kw["chunk_size"] = sc.model.scan.chunk_size
    return run_scan(cases, solve_case, out, **kw)
