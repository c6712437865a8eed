"""`astral plot`: porkchop maps, trajectories and element histories as PNG."""
from pathlib import Path

import click

from ..errors import BadInput
from .app import main, run


@main.command()
@click.argument("source", type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="PNG path (default: SOURCE with .png)")
@click.option("--kind", type=click.Choice(["porkchop", "objective", "trajectory", "elements"]),
              help="default: porkchop for scan/optimize tables with a departure column; objective "
                   "(objective or t_days vs the first scanned column, a series per value of the "
                   "second, or vs the row) for those without; trajectory for propagate tables")
@run
def plot(source, output, kind):
    """Plot a results CSV (scan/optimize: porkchop over departure dates, or the objective
    against the scanned values; propagate: trajectory/elements) or a scenario YAML
    (analytic and numeric trajectories overlaid, planets' orbits)."""
    if not Path(source).exists():
        raise BadInput(f"{source}: no such file")
    from ..plots import plot_file
    click.echo(str(plot_file(source, output, kind)))
