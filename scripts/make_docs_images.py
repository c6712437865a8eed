"""Regenerate the README's example images under docs/img/ (about 15 s on one core).

    python scripts/make_docs_images.py

docs/img/trade-study.png: `astral scan scenarios/big-study.yaml` (576 cases, ~8 s) then
`astral plot` (faceted trade study); docs/img/trajectory.png: `astral plot
scenarios/sep-mars-2030.yaml` (numeric and analytic trajectories, Earth at departure, Mars
at the trajectory's end). Images are written at 80 dpi as palette PNGs to stay small (< 200 kB).
"""
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from astral import plots, plotstyle
from astral.api import scan_scenario

DPI = 80


def save_small(fig, path):
    """Save at DPI, then re-encode as a 256-colour palette PNG (a third of the size)."""
    from PIL import Image
    plotstyle.save(fig, path, dpi=DPI)
    with Image.open(path) as im:
        small = im.convert("RGB").quantize(256)
    small.save(path, optimize=True)


def main():
    import pandas as pd
    out = ROOT / "docs" / "img"
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        s = scan_scenario(str(ROOT / "scenarios" / "big-study.yaml"), tmp, quiet=True, force=True)
        df = pd.read_csv(s.out_csv)
    fig = plots.trade(df, title="big-study")
    save_small(fig, out / "trade-study.png")
    fig = plots.scenario_figure(ROOT / "scenarios" / "sep-mars-2030.yaml")
    save_small(fig, out / "trajectory.png")
    for p in sorted(out.glob("*.png")):
        print(f"{p.relative_to(ROOT)}: {p.stat().st_size // 1024} kB")


if __name__ == "__main__":
    main()
