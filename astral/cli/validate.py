"""`astral validate SCENARIO...`: report every problem of each file; exit 2 if any."""
import sys

import click

from .app import main, run


@main.command()
@click.argument("scenarios", nargs=-1, required=True, type=click.Path(dir_okay=False))
@run
def validate(scenarios):
    """Check scenario files; report every problem with its file and key; exit 2 if any."""
    from ..scenario import ScenarioError, load
    bad = 0
    for path in scenarios:
        try:
            load(path)
            click.echo(f"{path}: ok")
        except ScenarioError as exc:
            bad += 1
            click.echo(exc.format(), err=True)
    if bad:
        sys.exit(2)
