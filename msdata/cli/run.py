"""``msdata run`` and ``msdata report``: the batch runner on a session folder. No science here."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from msdata.cli import app


def _fail(message: str, code: int = 2) -> None:
    typer.echo(f"msdata: {message}", err=True)
    raise typer.Exit(code)


@app.command("run")
def run_cmd(
    session: Annotated[
        Path | None,
        typer.Argument(help="Session folder (or its session.toml). Default: the bundled sample session."),
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Output folder. Default: ./msdata-out/<session>.")
    ] = None,
    params: Annotated[
        list[str] | None,
        typer.Option(
            "--params",
            "-p",
            metavar="SET[,SET...]",
            help="SVC parameter sets, comma-separated (or the option repeated). "
            "Default: the manifest's, else wada2018,wada2018_driver.",
        ),
    ] = None,
    rate_hz: Annotated[float | None, typer.Option(help="Common rate of the aligned signals, Hz.")] = None,
    jobs: Annotated[int, typer.Option("--jobs", "-j", min=1, help="Local worker processes.")] = 1,
    scheduler: Annotated[
        str | None,
        typer.Option(
            help="Dask distributed scheduler address, e.g. tcp://host:8786 (pip install 'msdata[dask]')."
        ),
    ] = None,
    force: Annotated[bool, typer.Option(help="Recompute drives even when cached results exist.")] = False,
    reports: Annotated[bool, typer.Option(help="Write the PDF reports.")] = True,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No summary table.")] = False,
) -> None:
    """Analyse a session: tables, signals, statistics, PDF reports, provenance.

    Validates the manifest, imports, aligns, segments, computes frames, metrics, the SVC MSI and
    the statistics, and writes tables, signals, PDF reports and provenance.json.

    Exit code 0 on success, 1 when any run had a critical finding (everything else is still
    written), 2 on usage or manifest errors.
    """
    from msdata.errors import MsdataError
    from msdata.runner import (
        RunConfig,
        default_out_dir,
        progress_wanted,
        run_session,
        sample_session_path,
    )
    from msdata.session import load_session

    try:
        src = session if session is not None else sample_session_path()
        if src.is_file() and src.suffix != ".toml":
            _fail(
                f"{src} is a recording, not a session: a session is a folder with a session.toml "
                f"(msdata init {src.parent} proposes one; msdata inspect or msdata plot look at a file)"
            )
        sess = load_session(src)
        out_dir = out if out is not None else default_out_dir(sess.name)
        config = RunConfig(
            session=Path(src),
            out_dir=out_dir,
            params=tuple(p for value in params for p in value.split(",") if p.strip()) if params else None,
            rate_hz=rate_hz,
            jobs=jobs,
            scheduler=scheduler,
            force=force,
            reports=reports,
            progress=progress_wanted(),
            command_line=("msdata", *sys.argv[1:]),
        )
        outcome = run_session(config)
    except MsdataError as err:
        _fail(str(err))
        return
    except OSError as err:
        _fail(f"{err.filename or ''}: {err.strerror or err}")
        return
    if not quiet:
        from msdata.runner import summary_text

        typer.echo(summary_text(outcome))
    if outcome.critical:
        raise typer.Exit(1)


@app.command("report")
def report_cmd(
    out: Annotated[Path, typer.Argument(help="An output folder written by `msdata run`.")],
    jobs: Annotated[int, typer.Option("--jobs", "-j", min=1, help="Local worker processes.")] = 1,
) -> None:
    """Regenerate the PDF reports from existing outputs, without recomputing anything."""
    from msdata.errors import MsdataError
    from msdata.runner import write_reports

    try:
        paths = write_reports(out, jobs=jobs)
    except MsdataError as err:
        _fail(str(err))
        return
    for p in paths:
        typer.echo(str(p))
