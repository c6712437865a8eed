"""`astral scan`: cases = departure dates x grid, solved by the optimizer, streamed to CSV; then
what it found (astral.findings)."""
from pathlib import Path

import click

from ..errors import BadInput
from .app import main, max_cases_opt, run, scenario_arg, settings, warn


@main.command()
@scenario_arg
@click.option("-o", "--outdir", default="results", show_default=True, type=click.Path(file_okay=False),
              help="writes OUTDIR/<scenario name>.csv and a summary")
@click.option("--workers", type=click.IntRange(min=1), help="local process pool of N workers")
@click.option("--scheduler", help="Dask scheduler address (tcp://host:port), or 'local' for a LocalCluster")
@click.option("--resume", is_flag=True, help="continue a scan: skip the cases already in the table")
@click.option("--force", is_flag=True, help="replace an existing table")
@click.option("--retry-failed", is_flag=True, help="with --resume: solve the failed cases again")
@click.option("--chunk-size", type=click.IntRange(min=1), help="cases per task (default: automatic)")
@click.option("--no-polish", is_flag=True, help="planet targets: do not solve again from the neighbours' optima "
                                                "the cases worse than a neighbour (astral.scan.polish)")
@click.option("-q", "--quiet", is_flag=True, help="no progress bar")
@click.option("--parquet", is_flag=True, help="also write OUTDIR/<name>.parquet (needs pyarrow: "
                                              "pip install 'astral[parquet]')")
@max_cases_opt
@run
def scan(scenario, outdir, workers, scheduler, resume, force, retry_failed, chunk_size, no_polish, quiet, parquet,
         max_cases):
    """Scan SCENARIO over its departure dates and grid; one row per case."""
    from ..api import scan_scenario
    from ..scenario import MAX_CASES, load
    if workers and scheduler:
        raise BadInput("give --workers or --scheduler, not both")
    if parquet:
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise BadInput("--parquet needs pyarrow: pip install 'astral[parquet]'") from None
    sc = load(scenario, max_cases=max_cases or MAX_CASES)
    if (sc.n_cases or 0) > 100_000 and not quiet:
        click.echo(f"astral: preparing {sc.n_cases} cases ...", err=True)
    summary = scan_scenario(sc, outdir, workers=workers, scheduler=scheduler, resume=resume,
                            force=force, retry_failed=retry_failed, chunk_size=chunk_size,
                            quiet=quiet, parquet=parquet, polish=not no_polish, settings=settings())
    click.echo(summary.message, err=True)
    if Path(summary.out_csv).exists():
        import pandas as pd

        from ..findings import summarize, summary_lines
        found = summarize(pd.read_csv(summary.out_csv, dtype={"case": str}))
        for line in summary_lines(found):
            if found.invalid and line.startswith("outside the analytic domain"):
                warn([line])
            else:
                click.echo(line, err=True)
    click.echo(str(summary.out_csv))
    if summary.interrupted:
        raise SystemExit(130)
