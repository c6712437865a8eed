"""Benchmark (not a test): a full 100 x 100 porkchop map measured, not extrapolated -- `astral
scan` as a user runs it (a fresh process, `--workers 2`, refine on) over 100 departure dates x 100
fixed flight times of scenarios/sep-mars-2030-porkchop.yaml's Earth -> Mars flyby (min_epsilon),
against the same map by numeric shooting with heyoka in the loop (bench_porkchop's baseline, written
the way a user without astral would) on an even sample of its cells in the same run; the porkchop
plot of the whole map is drawn (`astral plot`) and saved beside the report. Writes
benchmarks/reports/porkchop-map.md and benchmarks/reports/porkchop-map.png.

    python benchmarks/bench_porkchop_map.py [N_DATES] [N_DAYS] [N_BASELINE] [WORKERS] [DIR]

DIR: the scan's output directory -- when it already holds the map's CSV and `wall_s` (the scan's
wall seconds, written by this script after its own scan, or by hand around the same `astral scan`
command: the report says which), the scan is not run again (an hour of two cores).
"""
import datetime as dt
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_porkchop import SCENARIO, answer_line, baseline_cell, heyoka_shooter, write_report_lines  # noqa: E402

HERE = Path(__file__).resolve().parent
REPORT, PLOT = HERE / "reports" / "porkchop-map.md", HERE / "reports" / "porkchop-map.png"
START, STEP_DAYS, DAYS0, DAYS_STEP = dt.date(2030, 6, 2), 2, 400, 5


def scenario(n_dates, n_days):
    """The map's scenario mapping: departures every STEP_DAYS from START, flight times DAYS0 + DAYS_STEP j."""
    d = yaml.safe_load(SCENARIO.read_text())
    d["name"] = "porkchop-map"
    d["scan"] = {"departure": {"start": START.isoformat(),
                               "stop": (START + dt.timedelta(days=STEP_DAYS * (n_dates - 1))).isoformat(),
                               "step_days": STEP_DAYS},
                 "grid": {"target.days": [float(DAYS0 + DAYS_STEP * j) for j in range(n_days)]}}
    return d


def run_scan_cli(path, out, workers):
    """`astral scan --no-polish` in a fresh process -> wall seconds (written to out/wall_s)."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "astral.cli", "scan", str(path), "-o", str(out), "--force", "-q",
                    "--no-polish", "--workers", str(workers)], check=True)
    wall = time.perf_counter() - t0
    (out / "wall_s").write_text(f"{wall:.1f}\n")
    return wall


def outliers(df):
    """Optimal cells whose exact epsilon is above 1.3x the median of their optimal neighbours' (8 in
    the departure x flight-time grid, at least 3 of them): the worse local optima, the map's speckle."""
    deps, days = sorted(df.departure.unique()), sorted(df["target.days"].unique())
    E = np.full((len(deps), len(days)), np.nan)
    di, ti = {v: i for i, v in enumerate(deps)}, {v: j for j, v in enumerate(days)}
    for dep, d, st, e in zip(df.departure, df["target.days"], df.status, df.epsilon_refined):
        if st == "optimal":
            E[di[dep], ti[d]] = e
    n = 0
    for i in range(len(deps)):
        for j in range(len(days)):
            if np.isnan(E[i, j]):
                continue
            nb = E[max(0, i - 1):i + 2, max(0, j - 1):j + 2].ravel()
            nb = nb[np.isfinite(nb)]
            nb = np.delete(nb, np.flatnonzero(nb == E[i, j])[:1])
            n += len(nb) >= 3 and E[i, j] > 1.3 * np.median(nb)
    return int(n)


def main(n_dates=100, n_days=100, n_base=200, workers=2, out=None):
    n = n_dates * n_days
    out = Path(out) if out else Path(os.environ.get("TMPDIR", "/tmp")) / "bench-porkchop-map"
    out.mkdir(parents=True, exist_ok=True)
    scn = out / "porkchop-map.yaml"
    raw = scenario(n_dates, n_days)
    csv = out / "porkchop-map.csv"
    reused = scn.exists() and csv.exists() and (out / "wall_s").exists() and yaml.safe_load(scn.read_text()) == raw
    if not reused:
        scn.write_text(yaml.safe_dump(raw, sort_keys=False))
        wall = run_scan_cli(scn, out, workers)
    else:
        wall = float((out / "wall_s").read_text())
    df = pd.read_csv(csv, dtype={"case": str}).set_index("case")
    retry = None
    if reused and (df.status == "failed").any():
        # a map from earlier code: its failed cells re-solved by this code, as a user would
        before = df.status.value_counts().to_dict()
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "astral.cli", "scan", str(scn), "-o", str(out), "--resume",
                        "--retry-failed", "--no-polish", "-q", "--workers", str(workers)], check=True)
        t_retry = time.perf_counter() - t0
        df_new = pd.read_csv(csv, dtype={"case": str}).set_index("case")
        was = df.index[df.status == "failed"]
        retry = (before, int(len(was)), t_retry, int((df_new.loc[was, "status"] == "optimal").sum()),
                 df_new.status.value_counts().to_dict())
        df = df_new
    # the polish pass (astral.scan.polish), as `astral scan` ends a scan (here resumed: the cells are done)
    pol = None
    if "polished_from" not in df or not df.polished_from.notna().any():
        st0, out0, fail0 = df.status.value_counts().to_dict(), outliers(df), int((df.status != "optimal").sum())
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "astral.cli", "scan", str(scn), "-o", str(out), "--resume", "-q",
                        "--workers", str(workers)], check=True)
        t_pol = time.perf_counter() - t0
        df_new = pd.read_csv(csv, dtype={"case": str}).set_index("case")
        fromnb = df_new.start.astype(str).str.startswith("neighbour") if "start" in df_new else pd.Series(False, df_new.index)
        tried = int(df_new.polished_from.notna().sum()) if "polished_from" in df_new else 0
        better = df_new.epsilon_refined < df.loc[df_new.index, "epsilon_refined"].fillna(np.inf) * (1 - 1e-9)
        gain = (df_new.epsilon_refined / df.loc[df_new.index, "epsilon_refined"])[fromnb & (df.loc[df_new.index, "status"] == "optimal")]
        pol = dict(t=t_pol, tried=tried, improved=int(fromnb.sum()), better=int(better.sum()),
                   solved=int(((df.loc[df_new.index, "status"] != "optimal") & (df_new.status == "optimal")).sum()),
                   out0=out0, out1=outliers(df_new), fail0=fail0, fail1=int((df_new.status != "optimal").sum()),
                   st0=st0, gain=float(gain.median()) if len(gain) else float("nan"))
        df = df_new
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "astral.cli", "plot", str(csv), "-o", str(PLOT)], check=True,
                   stdout=subprocess.DEVNULL)
    t_plot = time.perf_counter() - t0
    # the baseline on an even sample of the cells (one process; its integrator compiled once)
    end = heyoka_shooter()
    pick = df.iloc[np.unique(np.linspace(0, len(df) - 1, min(n_base, len(df))).round().astype(int))]
    base = []
    for cid, r in pick.iterrows():
        eps, sec, nprop = baseline_cell(end, r["departure"], float(r["target.days"]))
        base.append((cid, eps, sec, nprop))
    b = pd.DataFrame(base, columns=["case", "eps", "sec", "nprop"]).set_index("case")
    b_ms = 1e3 * b.sec.mean()
    opt = df[df.status == "optimal"]
    refined = int(opt.valid_refined.fillna(False).astype(bool).sum())
    valid = int(opt.valid.fillna(False).astype(bool).sum())
    cpu_ms = df.solve_ms.sum() / n
    base_map_h = n * b_ms / 1e3 / 3600
    wall_all = wall + (pol["t"] if pol else 0.0)
    ratio = wall_all / (n * b_ms / 1e3 / workers)
    rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    L = ["# A full porkchop map, measured", "",
         f"Machine: {os.cpu_count()} cores ({platform.machine()}, Python {platform.python_version()}); other work "
         "shared the machine at times: the times are what a user waits on such a machine.", "",
         f"Map: {n_dates} departure dates every {STEP_DAYS} days from {START} x {n_days} fixed flight times "
         f"{DAYS0} .. {DAYS0 + DAYS_STEP * (n_days - 1)} days = {n} cells of `scenarios/sep-mars-2030-porkchop.yaml` "
         "(Earth -> Mars flyby, alpha 1.4, min_epsilon, 2 km/s launch in a free direction, thrust arc + coast, "
         "planar, refine on).", "",
         "## astral", "",
         f"- `astral scan porkchop-map.yaml -o DIR --workers {workers}` (the scenario written by this script): "
         f"**{wall / 60:.1f} min wall** for the {n} cells ({1e3 * wall / n:.0f} ms of wall per cell with "
         f"{workers} workers; {cpu_ms:.0f} ms of solve time per cell){' -- a scan run before this report, timed by hand around the same command' if reused else ''}.",
         f"- statuses{' (after the retry and the polish below)' if retry and pol else ' (after the retry below)' if retry else ' (after the polish below)' if pol else ''} {df.status.value_counts().to_dict()}; refined exactly (numeric miss < 1e-8 AU at the fixed "
         f"time) {refined} of {len(opt)} optimal cells; analytic numbers valid {valid}.",
         *([f"- the scan's failed cells ({retry[1]}; statuses then {retry[0]}) re-solved by this commit's code: "
            f"`astral scan porkchop-map.yaml -o DIR --resume --retry-failed --workers {workers}` in "
            f"{retry[2]:.0f} s, {retry[3]} of them now optimal (statuses now {retry[4]})."] if retry else []),
         *([f"- the polish pass (`astral scan porkchop-map.yaml -o DIR --resume --workers {workers}`: the cells are "
            f"done, so only the pass runs; astral.scan.polish): **{pol['t'] / 60:.1f} min**, {pol['tried']} cells tried "
            f"from their neighbours' optima, {pol['improved']} rows now from a neighbour ({pol['solved']} of them "
            f"cells without a solution before; the others' exact epsilon {pol['gain']:.2f}x the old one at the "
            f"median). Worse local optima (optimal cells above 1.3x the median of their neighbours): "
            f"{pol['out0']} before, **{pol['out1']} after**; cells without a solution {pol['fail0']} before, "
            f"{pol['fail1']} after (statuses before {pol['st0']})."] if pol else []),
         f"- `astral plot` of the whole map: {t_plot:.1f} s (`porkchop-map.png` beside this report)."
         + (f" Peak memory of a child process of this script: {rss:.0f} MB." if not reused else ""), "",
         "## Baseline: numeric shooting with heyoka in the loop (SLSQP from 6 starts per cell; bench_porkchop.py)", "",
         f"- {len(b)} cells spread evenly over the map in {b.sec.sum():.1f} s = **{b_ms:.0f} ms per cell** on one "
         f"core ({b.nprop.mean():.0f} propagations per cell): the whole map {base_map_h:.2f} h on one core, "
         f"{base_map_h * 60 / workers:.1f} min on {workers} (ideal scaling).",
         f"- astral's map wall time{' (scan + polish)' if pol else ''} / the baseline's on {workers} cores: **{ratio:.1f}**.",
         answer_line(df, b), "",
         f"Command: `python benchmarks/bench_porkchop_map.py {n_dates} {n_days} {n_base} {workers} DIR`.", ""]
    write_report_lines(REPORT, L)


if __name__ == "__main__":
    a = sys.argv[1:]
    main(*(int(x) for x in a[:4]), *(a[4:5]))
