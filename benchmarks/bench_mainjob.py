"""Benchmark (not a test): the README's main job end to end (issue 9's target: <= 10 s on 2 cores),
`astral scan scenarios/sep-mars-2030.yaml` as a user runs it (a fresh process: imports, NLP
build, 19 dates, refine, CSV and summary), in one process and with `--workers 2`, against the
whole window solved by the baseline of bench_window.py (numeric shooting with heyoka in the
loop from astral's grid guess of each date, one process: its integrator's compilation and every
date's shooting; the grid guesses themselves are not counted), in one run. Writes
benchmarks/reports/mainjob.md.

    python benchmarks/bench_mainjob.py
"""
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_window import SCENARIO, HeyokaShooting, grid_starts   # noqa: E402

from astral import ephemeris                                      # noqa: E402
from astral.optimize import CaseSolver                           # noqa: E402
from astral.optimize.options import N_TRY                        # noqa: E402
from astral.scan import expand_cases                              # noqa: E402
from astral.scenario import validate_mapping                      # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TIMING = ["solve_ms", "nlp_solve_ms", "refine_ms"]


def astral_run(extra):
    """Wall time of `astral scan` in a fresh process, and its table."""
    out = Path(tempfile.mkdtemp(prefix="bench-mainjob-"))
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "astral.cli", "scan", str(SCENARIO), "-o", str(out), "--force", "-q", *extra],
                   check=True, env=dict(os.environ))
    wall = time.perf_counter() - t
    return wall, pd.read_csv(out / "sep-mars-2030.csv")


def baseline_run():
    """The baseline over the window: (wall s including the integrator's compilation, dates reached)."""
    import yaml
    raw = yaml.safe_load(SCENARIO.read_text())
    cases = expand_cases(raw)
    scns = [validate_mapping(c.scenario, str(SCENARIO)) for c in cases]
    solver = CaseSolver()
    starts = [grid_starts(solver, s, N_TRY) for s in scns]           # astral's guesses: not timed
    t = time.perf_counter()
    base = HeyokaShooting(raw["model"]["alpha"], raw["model"]["epsilon"])
    reached = 0
    for c, (st, bounds) in zip(cases, starts):
        _t, miss, res = base.solve(st, bounds, ephemeris.julian_date(c.scanned["departure"]), raw["target"]["max_days"])
        reached += bool(res.success) and miss < 1e-8
    return time.perf_counter() - t, reached, len(cases)


def main():
    w1, d1 = astral_run([])
    w2, d2 = astral_run(["--workers", "2"])
    wb, reached, n = baseline_run()
    same = d1.drop(columns=TIMING).equals(d2.drop(columns=TIMING))
    ok = int((d1["status"] == "optimal").sum())
    valid = int(d1["valid_refined"].astype(str).eq("True").sum())
    lines = ["# The README's main job end to end", "",
             f"Machine: {platform.machine()}, Python {platform.python_version()}, {os.cpu_count()} cores, shared "
             "with other work: the ratios (same run) are the numbers.", "",
             f"`astral scan scenarios/sep-mars-2030.yaml` ({n} departure dates, refine on) in a fresh process "
             "(imports, NLP build, the dates, CSV and summary); the baseline is bench_window.py's numeric "
             "shooting with heyoka in the loop from astral's grid guess of each date, in one process (its "
             "integrator's compilation included, the guesses not).", "",
             "| run | wall s | dates optimal / reached exactly | astral one process / run |",
             "|---|---|---|---|",
             f"| astral, one process | {w1:.1f} | {ok} optimal, {valid} refined exact | 1 x |",
             f"| astral, `--workers 2` | {w2:.1f} | the same rows: {same} | {w1 / w2:.2f} x |",
             f"| baseline: heyoka shooting, one process | {wb:.1f} | {reached} of {n} reach Mars (1e-8 AU) | "
             f"{w1 / wb:.2f} x |", "",
             f"Issue 9's target, <= 10 s on 2 cores: {'met' if w2 <= 10 else 'not met'} ({w2:.1f} s with "
             f"`--workers 2`). astral with 2 workers against the one-process baseline: {wb / w2:.2f} x (the "
             "baseline reaches the planet on fewer dates; see window.md for the per-date comparison).", "",
             "Run: `python benchmarks/bench_mainjob.py`."]
    out = ROOT / "benchmarks" / "reports" / "mainjob.md"
    out.write_text("\n".join(lines) + "\n")
    print(out)


if __name__ == "__main__":
    main()
