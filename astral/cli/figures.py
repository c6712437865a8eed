"""`astral figures [-o DIR]`: the thesis's Figs. 2-9, recomputed as PNG files."""
import click

from .app import main, run


@main.command()
@click.option("-o", "--outdir", default="figures", show_default=True, type=click.Path(file_okay=False))
@click.option("--scenarios", "scenarios_dir", type=click.Path(file_okay=False),
              help="folder with the thesis-fig8/9 scenarios (default: the bundled ones)")
@run
def figures(outdir, scenarios_dir):
    """Recompute the thesis's figures 2-9 (element histories, trajectories vs numeric) as PNG."""
    from ..figures import make_all
    from ..resources import scenarios_dir as bundled
    for p in make_all(outdir, scenarios_dir or bundled()):
        click.echo(str(p))
