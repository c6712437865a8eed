"""The `astral` click group, and the one place where library errors become exit codes.

Exit status: 0 success (an infeasible or failed case is a row, not an error); 2 bad input
(BadInput, ScenarioError: one line per problem naming the file and the key path, nothing
written); 1 a run that could not go on (ScanError, any other AstralError); 130 Ctrl-C.
"""
import functools
import sys

import click

from .. import __version__
from ..errors import AstralError, BadInput, ScenarioError
from ..settings import Settings, from_environment


def run(fn):
    """Decorator of every command: library exceptions -> message on stderr + exit code."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except ScenarioError as exc:
            click.echo(exc.format(), err=True)
            sys.exit(2)
        except BadInput as exc:
            click.echo(f"astral: {exc}", err=True)
            sys.exit(2)
        except AstralError as exc:
            click.echo(f"astral: {exc}", err=True)
            sys.exit(1)
        except KeyboardInterrupt:
            click.echo("astral: interrupted", err=True)
            sys.exit(130)
    return wrapper


def warn(lines):
    """Warnings on stderr, one line each."""
    for line in lines:
        click.echo(f"astral: warning: {line}", err=True)


def settings():
    """The Settings of this invocation (`--config FILE`, else ASTRAL_CONFIG, else defaults)."""
    ctx = click.get_current_context()
    obj = ctx.find_root().obj
    return obj if isinstance(obj, Settings) else Settings()


def _config(ctx, param, value):
    """Build the invocation's Settings once; a bad config file is bad input (exit 2)."""
    try:
        ctx.obj = Settings.from_file(value) if value is not None else from_environment()
    except ScenarioError as exc:
        what = "" if value is not None else "ASTRAL_CONFIG: "
        click.echo(what + exc.format(), err=True)
        ctx.exit(2)
    return value


scenario_arg = click.argument("scenario", type=click.Path(dir_okay=False))
output_opt = click.option("-o", "--output", type=click.Path(dir_okay=False),
                          help="write the CSV table here (atomically) instead of standard output")
max_cases_opt = click.option("--max-cases", type=click.IntRange(min=1), default=None,
                             help="allow scans of up to N cases (default: 1000000; the count is "
                                  "dates x grid x zip)")
points_opt = click.option("--points", type=click.IntRange(min=2), help="override propagate.points (>= 2)")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="astral")
@click.option("--config", type=click.Path(dir_okay=False), callback=_config, expose_value=False,
              is_eager=True, help="tolerances and validity thresholds (see configs/defaults.yaml); "
                                  "default: the file named by ASTRAL_CONFIG, else the built-in values")
def main():
    """astral: low-thrust trajectories from the two-variable asymptotic expansion
    (Stavro 1969), optimized with CasADi/IPOPT and checked against numerical integration."""
