"""`astral compare`: the error of every analytic method against the numeric propagator."""
import click


def register(main, _run, _warn):
    @main.command()
    @click.argument("scenario", type=click.Path(dir_okay=False))
    @click.option("-o", "--output", type=click.Path(dir_okay=False), help="write the CSV here")
    @click.option("--points", type=click.IntRange(min=2), help="override propagate.points (>= 2)")
    @_run
    def compare(scenario, output, points):
        """Error table of every method vs the numeric propagator for SCENARIO
        (max and rms relative error in r, error in t at the end, validity)."""
        from .api import compare_scenario
        from .tables import write_csv
        df = compare_scenario(scenario, points=points)
        if output is None:
            with __import__("pandas").option_context("display.width", 200, "display.max_columns", 20):
                click.echo(df.drop(columns=["message"]).to_string(index=False,
                                                                float_format=lambda v: f"{v:.4g}"))
            notes = [(row["method"], row["message"]) for _, row in df.iterrows() if row["message"]]
            if notes:
                click.echo("\nwarnings:")
                for method, msg in notes:
                    click.echo(f"  {method}: {msg}")
        else:
            write_csv(df, output)
