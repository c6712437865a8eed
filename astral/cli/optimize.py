"""`astral optimize SCENARIO [-o OUT.csv] [--refine] [--method M]`."""
import click

from ..analytic import METHODS
from .app import main, max_cases_opt, output_opt, run, scenario_arg, settings, warn


@main.command()
@scenario_arg
@output_opt
@click.option("--refine/--no-refine", default=None,
              help="polish the analytic optimum by shooting with the numeric propagator")
@click.option("--method", type=click.Choice(METHODS),
              help="analytic model inside the NLP (default: optimize.method, else the most accurate)")
@max_cases_opt
@run
def optimize(scenario, output, refine, method, max_cases):
    """Optimize SCENARIO's target and objective; one row per case (scan.grid expands cases)."""
    from ..optimize import optimize_table
    from ..scenario import MAX_CASES, load
    from ..tables import write_csv
    df, warnings = optimize_table(load(scenario, max_cases=max_cases or MAX_CASES), method=method, refine=refine, settings=settings())
    warn(warnings)
    write_csv(df, output)
