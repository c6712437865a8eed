"""`astral plot`: porkchops, launch windows, trade studies, trajectories and element histories as PNG."""
from pathlib import Path

import click

from ..errors import BadInput
from .app import main, run


@main.command()
@click.argument("source", type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="PNG path (default: SOURCE with .png)")
@click.option("--kind", type=click.Choice(["window", "porkchop", "objective", "trajectory", "elements"]),
              help="porkchop: contours of the objective over departure x arrival date (or flight "
                   "time, --y days) of a departure x target.days scan (its default); window: flight "
                   "time per departure date (default for other tables with a departure column); "
                   "objective: trade study over the scanned keys (default for tables without dates); "
                   "trajectory (default for propagate tables), elements")
@click.option("--x", "x_key", metavar="KEY", help="objective plots: scanned key on the x axis "
              "(default: the numeric key with the most values)")
@click.option("--color", "color_key", metavar="KEY", help="objective plots: scanned key shown by colour "
              "(numeric: ordered colour scale; categorical: colours and markers); 'none' for one colour. "
              "porkchop: the result column contoured (default: the objective, in physical units)")
@click.option("--facet", "facet_key", metavar="KEY", help="objective plots: one panel per value of this "
              "scanned key (default: a categorical or few-valued key); 'none' for one panel")
@click.option("--y", "y_axis", type=click.Choice(["arrival", "days"]),
              help="porkchop: arrival date (default; lines of constant flight time) or flight time [days] "
                   "on the y axis")
@run
def plot(source, output, kind, x_key, color_key, facet_key, y_axis):
    """Plot a results CSV (scan with dates x target.days: porkchop; with dates: launch
    window; scan/optimize without: the objective over the scanned keys in panels) or a
    propagate table (trajectory, elements), or a scenario YAML (analytic and numeric
    trajectories, planets)."""
    if not Path(source).exists():
        raise BadInput(f"{source}: no such file")
    from ..plots import plot_file
    click.echo(str(plot_file(source, output, kind, x=x_key, color=color_key, facet=facet_key,
                             y=y_axis)))
