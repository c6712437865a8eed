"""The `astral` command line: thin click commands that call the library.

Library errors become click errors in one place (`_run`): bad input (ScenarioError,
BadInput) -> message on stderr, exit status 2, nothing written; anything else -> exit 1.
"""
import functools
import sys

import click

from . import __version__


class BadInput(Exception):
    """Bad command-line input (not a scenario-file problem)."""


def _run(fn):
    """Map library exceptions to exit codes (0 ok, 2 bad input, 1 other failure)."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        from .scenario import ScenarioError
        try:
            return fn(*args, **kwargs)
        except ScenarioError as exc:
            click.echo(exc.format(), err=True)
            sys.exit(2)
        except BadInput as exc:
            click.echo(f"astral: {exc}", err=True)
            sys.exit(2)
        except KeyboardInterrupt:
            click.echo("astral: interrupted", err=True)
            sys.exit(130)
    return wrapper


def _warn(lines):
    for line in lines:
        click.echo(f"astral: warning: {line}", err=True)


scenario_arg = click.argument("scenario", type=click.Path(dir_okay=False))
output_opt = click.option("-o", "--output", type=click.Path(dir_okay=False),
                          help="write the CSV table here (atomically) instead of standard output")


def _config(ctx, param, value):
    if value is not None:
        from .config import load
        from .scenario import ScenarioError
        try:
            load(value)
        except ScenarioError as exc:
            click.echo(exc.format(), err=True)
            ctx.exit(2)
    return value


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="astral")
@click.option("--config", type=click.Path(dir_okay=False), callback=_config, expose_value=False,
              is_eager=True, help="tolerances and validity thresholds (see configs/defaults.yaml)")
def main():
    """astral: low-thrust trajectories from the two-variable asymptotic expansion
    (Stavro 1969), optimized with CasADi/IPOPT and checked against numerical integration."""


@main.command()
@scenario_arg
@click.option("--method", type=click.Choice(["numeric", "first", "linear", "second", "semi"]),
              help="numeric (exact eq. 15), first (all e), linear (VI.b), second (VI.c), "
                   "semi (second-order averaging, all e); "
                   "default: the scenario's propagate.method, else the most accurate analytic method")
@output_opt
@click.option("--points", type=click.IntRange(min=2), help="override propagate.points (>= 2)")
@_run
def propagate(scenario, method, output, points):
    """Propagate SCENARIO and write one row per output point."""
    from .api import propagate_scenario
    df, warnings = propagate_scenario(scenario, method=method, points=points)
    _warn(warnings)
    from .tables import write_csv
    write_csv(df, output)


@main.command()
@click.argument("scenarios", nargs=-1, required=True, type=click.Path(dir_okay=False))
@_run
def validate(scenarios):
    """Check scenario files; report every problem with its file and key; exit 2 if any."""
    from .scenario import ScenarioError, load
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


def _register_optional():
    """Commands living in their own modules (one module per command)."""
    import importlib
    for mod in ("cli_compare", "cli_optimize", "cli_scan", "cli_figures", "cli_plot"):
        try:
            m = importlib.import_module(f"astral.{mod}")
        except ModuleNotFoundError as exc:
            if exc.name != f"astral.{mod}":
                raise
            continue
        m.register(main, _run, _warn)


_register_optional()

if __name__ == "__main__":  # pragma: no cover
    main()
