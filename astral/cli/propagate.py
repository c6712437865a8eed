"""`astral propagate SCENARIO [--method M] [-o OUT.csv] [--points N]`."""
import click

from ..scenario import METHODS
from .app import main, output_opt, points_opt, run, scenario_arg, settings, warn


@main.command()
@scenario_arg
@click.option("--method", type=click.Choice(METHODS),
              help="numeric (exact eq. (15)) or an analytic method: first (all e), linear (VI.b), "
                   "second (VI.c), semi (second-order averaging, all e), semi3 (third order); default: the scenario's "
                   "propagate.method, else the most accurate analytic method")
@output_opt
@points_opt
@run
def propagate(scenario, method, output, points):
    """Propagate SCENARIO and write one row per output point."""
    from ..api import propagate_scenario
    from ..tables import write_csv
    df, warnings = propagate_scenario(scenario, method=method, points=points, settings=settings())
    warn(warnings)
    write_csv(df, output)
