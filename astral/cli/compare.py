"""`astral compare SCENARIO [-o OUT.csv] [--points N]`: every analytic method vs numeric."""
import click

from .app import main, points_opt, run, scenario_arg, settings


@main.command()
@scenario_arg
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="write the CSV here")
@points_opt
@run
def compare(scenario, output, points):
    """Error table of every method vs the numeric propagator for SCENARIO
    (max and rms relative error in r, error in t at the end, validity)."""
    import pandas as pd

    from ..api import compare_scenario
    from ..tables import write_csv
    df = compare_scenario(scenario, points=points, settings=settings())
    if output is None:
        with pd.option_context("display.width", 200, "display.max_columns", 20):
            click.echo(df.drop(columns=["message"]).to_string(index=False,
                                                            float_format=lambda v: f"{v:.4g}"))
        notes = [(row["method"], row["message"]) for _, row in df.iterrows() if row["message"]]
        if notes:
            click.echo("\nwarnings:")
            for method, msg in notes:
                click.echo(f"  {method}: {msg}")
    else:
        write_csv(df, output)
