"""``msdata run`` and ``msdata report``: the batch runner on a session folder. No science here.

Exit codes (``msdata.errors``): 0 success; 1 a run had a critical finding (everything else is still
written); 2 usage or manifest error, a refused or locked output folder (nothing written); 3 an output
could not be written (the message names the file; the output set stays marked incomplete); 130 / 143
interrupted by SIGINT / SIGTERM (a rerun resumes).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from msdata.cli._app import app
from msdata.cli._interrupt import say_interrupted, signals_interrupt

if TYPE_CHECKING:
    import pandas as pd

    from msdata.runner import RunConfig, RunOutcome
    from msdata.session import Session


def _fail(message: str, code: int = 2) -> None:
    typer.echo(f"msdata: {message}", err=True)
    raise typer.Exit(code)


def _notify(message: str) -> None:
    typer.echo(f"msdata: {message}", err=True)


def _given(value: Any) -> bool:
    """A context field of the findings table that is set (not None, NaN or an empty string)."""
    import pandas as pd

    return value is not None and not (isinstance(value, float | int) and pd.isna(value)) and str(value) != ""


def _critical_lines(findings: pd.DataFrame) -> list[str]:
    """One line per critical finding of a run's findings table: ``CRITICAL <drive or source>[ run N][
    role][ stream]: <code>: <message>``."""
    if not len(findings):
        return []
    lines = []
    for row in findings[findings["severity"] == "critical"].to_dict("records"):
        r = {str(k): v for k, v in row.items()}
        where = next((str(r[k]) for k in ("drive", "source") if _given(r.get(k))), "session")
        if _given(r.get("run")):
            where += f" run {int(r['run'])}"
        where += "".join(f" {r[k]}" for k in ("role", "stream") if _given(r.get(k)))
        lines.append(f"CRITICAL {where}: {r['code']}: {r['message']}")
    return lines


def _exit_reason(findings: pd.DataFrame, out_dir: Path) -> str:
    """Why ``msdata run`` exits 1: how many critical findings, in which drives, and where they all are."""
    crit = findings[findings["severity"] == "critical"] if len(findings) else findings
    drives = sorted({str(d) for d in crit["drive"] if _given(d)}) if len(crit) else []
    n = len(crit)
    where = (
        f" in {len(drives)} drive{'s' if len(drives) != 1 else ''} ({', '.join(drives)})" if drives else ""
    )
    return (
        f"exit 1: {n} critical finding{'s' if n != 1 else ''}{where}; everything else was written "
        f"(all findings: {out_dir / 'findings.csv'})"
    )


def _session_source(session: Path | None) -> tuple[Path, str | None]:
    """The session to analyse and, when none was given, the sentence saying which one is used: the
    current folder's, else the nearest parent folder's (run from inside a session, like git), else the
    bundled sample."""
    from msdata.runner import sample_session_path

    if session is not None:
        return session, None
    here = Path.cwd()
    if (here / "session.toml").is_file():
        return here, f"msdata run: no SESSION given: analysing ./session.toml ({here / 'session.toml'})"
    for up, folder in enumerate(here.parents, start=1):
        if (folder / "session.toml").is_file():
            rel = "/".join([".."] * up) + "/session.toml"
            return folder, (
                f"msdata run: no SESSION given and no ./session.toml here: analysing the session of a parent "
                f"folder, {rel} ({folder / 'session.toml'}); its outputs go to {folder / 'msdata-out'}"
            )
    sample = sample_session_path()
    return sample, (
        "msdata run: no SESSION given and no session.toml here or in a parent folder: analysing the bundled "
        f"sample session ({sample})"
    )


SessionArg = Annotated[
    Path | None,
    typer.Argument(
        help="Session folder (or its session.toml). Default: ./session.toml when there is one, "
        "else the nearest parent folder's session.toml, else the bundled sample session."
    ),
]
OutOpt = Annotated[
    Path | None,
    typer.Option(
        "--out",
        "-o",
        help="Output folder. Default: ./msdata-out/<session>. Must be new, empty or an earlier "
        "msdata output (not the session folder or a folder holding inputs) unless --force.",
    ),
]
ParamsOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--params",
        "-p",
        metavar="SET[,SET...]",
        help="SVC parameter sets, comma-separated (or the option repeated). "
        "Default: the manifest's, else wada2018,wada2018_driver.",
    ),
]
RateOpt = Annotated[float | None, typer.Option(help="Common rate of the aligned signals, Hz.")]
JobsOpt = Annotated[
    int | None,
    typer.Option(
        "--jobs", "-j", min=1, help="Local worker processes. Default: the cores this process may use."
    ),
]
SchedulerOpt = Annotated[
    str | None,
    typer.Option(
        help="Dask distributed scheduler address, e.g. tcp://host:8786 (pip install 'msdata[dask]')."
    ),
]
ForceOpt = Annotated[
    bool,
    typer.Option(
        help="Recompute drives even when cached results exist, and write into an --out folder that "
        "would otherwise be refused."
    ),
]
WaitOpt = Annotated[
    bool, typer.Option(help="When another run writes into --out, wait for it instead of exiting.")
]
ReportsOpt = Annotated[bool, typer.Option(help="Write the PDF reports.")]
QuietOpt = Annotated[
    bool,
    typer.Option(
        "--quiet",
        "-q",
        help="No summary table; only the critical findings and the exit reason (on stderr) when "
        "the run exits 1.",
    ),
]


@app.command("run")
def run_cmd(
    session: SessionArg = None,
    out: OutOpt = None,
    params: ParamsOpt = None,
    rate_hz: RateOpt = None,
    jobs: JobsOpt = None,
    scheduler: SchedulerOpt = None,
    force: ForceOpt = False,
    wait: WaitOpt = False,
    reports: ReportsOpt = True,
    quiet: QuietOpt = False,
) -> None:
    """Analyse a session: tables, signals, statistics, PDF reports, provenance.

    Validates the manifest, imports, aligns, segments, computes frames, metrics, the SVC MSI and
    the statistics, and writes tables, signals, PDF reports and provenance.json.

    Exit code 0 on success, 1 when any run had a critical finding (everything else is still
    written), 2 on usage or manifest errors and refused or locked output folders (nothing written),
    3 when an output cannot be written (disk full ...), 130 / 143 when interrupted (a rerun resumes).
    """
    from msdata.errors import EXIT_WRITE_ERROR, MsdataError, OutputWriteError
    from msdata.runner import available_cores, prestart_workers, run_session

    out_dir: Path | None = out
    n_jobs = jobs or available_cores()
    try:
        prestart_workers(n_jobs, scheduler, reports)  # the workers' imports while this process plans
        src, sess = _load(session)
        out_dir = _out_dir(out, session, src, sess.name)
        config = _config(src, out_dir, params, rate_hz, n_jobs, scheduler, force, wait, reports, quiet)
        with signals_interrupt():
            outcome = run_session(config, notify=_notify, session=sess)
    except KeyboardInterrupt as err:
        _interrupted(err, out_dir)
        return
    except OutputWriteError as err:
        _fail(f"{err} The outputs are marked incomplete.", EXIT_WRITE_ERROR)
        return
    except MsdataError as err:
        _fail(str(err))
        return
    except OSError as err:
        _fail(f"{err.filename or ''}: {err.strerror or err}")
        return
    _tell_outcome(outcome, quiet)


def _load(session: Path | None) -> tuple[Path, Session]:
    """The session to analyse (:func:`_session_source`, its sentence printed) and its manifest loaded;
    a recording given instead of a session exits 2."""
    from msdata.session import load_session

    src, first_line = _session_source(session)
    if first_line:
        typer.echo(first_line)
    if src.is_file() and src.suffix != ".toml":
        _fail(
            f"{src} is a recording, not a session: a session is a folder with a session.toml "
            f"(msdata init {src.parent} proposes one; msdata inspect or msdata plot look at a file)"
        )
    return src, load_session(src)


def _out_dir(out: Path | None, session: Path | None, src: Path, name: str) -> Path:
    """``--out``, else ``./msdata-out/<session>``; for a session found in a parent folder, its
    ``msdata-out/<session>`` beside its session.toml, not in a sub-folder."""
    from msdata.runner import default_out_dir

    if out is not None:
        return out
    if session is None and Path(src).resolve() in Path.cwd().resolve().parents:
        return Path(src) / "msdata-out" / name
    return default_out_dir(name)


def _config(
    src: Path,
    out_dir: Path,
    params: list[str] | None,
    rate_hz: float | None,
    jobs: int,
    scheduler: str | None,
    force: bool,
    wait: bool,
    reports: bool,
    quiet: bool,
) -> RunConfig:
    """The run's configuration from ``msdata run``'s options (in its order; ``jobs`` resolved):
    ``--params`` split at commas, the progress by the terminal."""
    from msdata.runner import RunConfig, progress_wanted

    return RunConfig(
        session=Path(src),
        out_dir=out_dir,
        params=tuple(p for value in params for p in value.split(",") if p.strip()) if params else None,
        rate_hz=rate_hz,
        jobs=jobs,
        scheduler=scheduler,
        force=force,
        wait=wait,
        reports=reports,
        progress=progress_wanted(quiet),
        command_line=("msdata", *sys.argv[1:]),
    )


def _interrupted(err: KeyboardInterrupt, out_dir: Path | None) -> None:
    """Exit 128 + the signal number, saying what the interrupted run left and how to resume."""
    where = f"what it wrote in {out_dir} is marked incomplete" if out_dir else "nothing was written"
    say_interrupted(
        err,
        f"the run stopped before it finished; {where}. Run the same command again to resume: the drives "
        "that finished are reused.",
    )


def _reports_interrupted(err: KeyboardInterrupt, out_dir: Path) -> None:
    """Exit 128 + the signal number, saying what the interrupted ``msdata report`` left."""
    from msdata.schema import OutputLayout

    say_interrupted(
        err,
        f"the reports stopped before they were all written; each PDF in {OutputLayout(out_dir).reports} is "
        "whole (written at once or not at all: some regenerated, the others as they were), and the "
        "tables are untouched. Run the same command again to regenerate them all.",
    )


def _tell_outcome(outcome: RunOutcome, quiet: bool) -> None:
    """The summary (unless ``quiet``); with a critical finding, those findings (when ``quiet``) and the
    exit reason on stderr, then exit 1."""
    if not quiet:
        from msdata.runner import summary_text

        typer.echo(summary_text(outcome))
    if outcome.critical:
        if quiet:  # the summary lists them otherwise
            for line in _critical_lines(outcome.findings):
                _notify(line)
        _notify(_exit_reason(outcome.findings, outcome.out_dir))
        raise typer.Exit(1)


@app.command("report")
def report_cmd(
    out: Annotated[Path, typer.Argument(help="An output folder written by `msdata run`.")],
    jobs: JobsOpt = None,
) -> None:
    """Regenerate the PDF reports from existing outputs, without recomputing anything.

    Refuses an output set that a run did not complete (exit 2). Exit 130 / 143 when interrupted (each
    PDF written is whole; run it again to regenerate them all).
    """
    from msdata.errors import EXIT_WRITE_ERROR, MsdataError, OutputWriteError
    from msdata.runner import available_cores, prestart_workers, progress_wanted, write_reports

    n_jobs = jobs or available_cores()
    try:
        prestart_workers(n_jobs)  # the workers' imports while this process checks the outputs
        with signals_interrupt():
            paths = write_reports(out, jobs=n_jobs, progress=progress_wanted())
    except KeyboardInterrupt as err:
        _reports_interrupted(err, out)
        return
    except OutputWriteError as err:
        _fail(str(err), EXIT_WRITE_ERROR)
        return
    except MsdataError as err:
        _fail(str(err))
        return
    for p in paths:
        typer.echo(str(p))
