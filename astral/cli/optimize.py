"""`astral optimize SCENARIO [-o OUT.csv] [--refine] [--method M]`."""
import click

from ..analytic import METHODS
from .app import main, output_opt, run, scenario_arg, settings, warn


@main.command()
@scenario_arg
@output_opt
@click.option("--refine/--no-refine", default=None,
              help="polish the analytic optimum by shooting with the numeric propagator")
@click.option("--method", type=click.Choice(METHODS),
              help="analytic model inside the NLP (default: optimize.method, else the most accurate)")
@run
def optimize(scenario, output, refine, method):
    """Optimize SCENARIO's target and objective; one row per case (scan.grid expands cases)."""
    from ..optimize import optimize_table
    from ..tables import write_csv
    df, warnings = optimize_table(scenario, method=method, refine=refine, settings=settings())
    warn(warnings)
    write_csv(df, output)
