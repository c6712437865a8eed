"""`astral validate SCENARIO...`: report every problem of each file; exit 2 if any."""
import sys

import click

from .app import main, max_cases_opt, run


@main.command()
@click.argument("scenarios", nargs=-1, required=True, type=click.Path(dir_okay=False))
@max_cases_opt
@run
def validate(scenarios, max_cases):
    """Check scenario files as every command reads them (schema, the scan's cases, the
    optimize section); report every problem with its file and key; exit 2 if any."""
    from ..scenario import MAX_CASES, ScenarioError, load
    bad = 0
    for path in scenarios:
        try:
            sc = load(path, max_cases=max_cases or MAX_CASES)
            n = sc.n_cases
            click.echo(f"{path}: ok" + ("" if n is None else f" ({n} case{'s' if n != 1 else ''})"))
        except ScenarioError as exc:
            bad += 1
            click.echo(exc.format(), err=True)
    if bad:
        sys.exit(2)
