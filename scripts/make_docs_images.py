"""Regenerate the README's example images under docs/img/ (about 15 s on one core, plus
the porkchop's scan: 91 cases at about 1.4 s each, benchmarks/reports/porkchop.md).

    python scripts/make_docs_images.py [--porkchop SCENARIO.yaml | --no-porkchop]

docs/img/trade-study.png: `astral scan scenarios/big-study.yaml` (576 cases, ~8 s) then
`astral plot` (faceted trade study); docs/img/trajectory.png: `astral plot
scenarios/sep-mars-2030.yaml` (numeric and analytic trajectories, Earth at departure, Mars
at the trajectory's end); docs/img/porkchop.png: the porkchop scenario
(scenarios/sep-mars-2030-porkchop.yaml: min_epsilon at fixed times of flight) scanned on a
denser grid than the scenario's own (PORKCHOP_GRID: departures every 15 days x target.days
500..800 by 50, 91 cases) then `astral plot --kind porkchop`. Images are
written at 80 dpi as palette PNGs to stay small (< 200 kB).
"""
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from astral import plots, plotstyle
from astral.api import scan_scenario

DPI = 80
PORKCHOP = ROOT / "scenarios" / "sep-mars-2030-porkchop.yaml"
#: the README porkchop's grid (replaces the scenario's scan.departure step and target.days values)
PORKCHOP_GRID = {"step_days": 15, "days": [500, 550, 600, 650, 700, 750, 800]}


def save_small(fig, path):
    """Save at DPI, then re-encode as a 256-colour palette PNG (a third of the size)."""
    from PIL import Image
    plotstyle.save(fig, path, dpi=DPI)
    with Image.open(path) as im:
        small = im.convert("RGB").quantize(256)
    small.save(path, optimize=True)


def porkchop_image(scenario, path, csv=None, keep=None):
    """Scan a departure x target.days scenario on PORKCHOP_GRID (or read csv, such a scan's
    table) and save its porkchop plot; keep: a directory for the scan's table."""
    import pandas as pd
    import yaml
    sc = yaml.safe_load(Path(scenario).read_text())
    if csv is None:
        sc["scan"]["departure"]["step_days"] = PORKCHOP_GRID["step_days"]
        sc["scan"]["grid"]["target.days"] = PORKCHOP_GRID["days"]
        with tempfile.TemporaryDirectory() as tmp:
            y = Path(tmp) / Path(scenario).name
            y.write_text(yaml.safe_dump(sc, sort_keys=False))
            s = scan_scenario(str(y), keep or tmp, quiet=True, force=True)
            df = pd.read_csv(s.out_csv)
    else:
        df = pd.read_csv(csv)
    save_small(plots.porkchop(df, title=sc["name"]), path)


def main(argv=None):
    import argparse

    import pandas as pd
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--porkchop", default=str(PORKCHOP), help="porkchop scenario (departure x target.days)")
    ap.add_argument("--no-porkchop", action="store_true", help="skip the porkchop (its scan takes minutes)")
    ap.add_argument("--porkchop-csv", help="plot this scan table of the porkchop scenario instead of scanning")
    ap.add_argument("--keep", help="directory for the porkchop scan's table (default: a temporary one)")
    args = ap.parse_args(argv)
    out = ROOT / "docs" / "img"
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        s = scan_scenario(str(ROOT / "scenarios" / "big-study.yaml"), tmp, quiet=True, force=True)
        df = pd.read_csv(s.out_csv)
    fig = plots.trade(df, title="big-study")
    save_small(fig, out / "trade-study.png")
    fig = plots.scenario_figure(ROOT / "scenarios" / "sep-mars-2030.yaml")
    save_small(fig, out / "trajectory.png")
    if not args.no_porkchop:
        porkchop_image(args.porkchop, out / "porkchop.png", csv=args.porkchop_csv, keep=args.keep)
    for p in sorted(out.glob("*.png")):
        print(f"{p.relative_to(ROOT)}: {p.stat().st_size // 1024} kB")


if __name__ == "__main__":
    main()
