"""``msdata plot``: a recording (or a drive of a session) over time, with the runs and still periods the
pipeline finds, to choose or check run windows. No science here: :mod:`msdata.pipeline.overview` and
:mod:`msdata.report` do the work."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from msdata.cli._app import app


def _fail(message: str, code: int = 2) -> typer.Exit:
    typer.echo(f"msdata: {message}", err=True)
    return typer.Exit(code)


def _session_of(target: Path, topic: str | None, drive: str | None) -> tuple[Any, bool]:
    """The session to plot: the folder's (or the manifest's), or a one-drive session of a recording.
    A manifest whose participants are not filled in yet (``msdata init``) still plots its drives."""
    from msdata.errors import ManifestError
    from msdata.session import MANIFEST_NAME, load_session, parse_manifest
    from msdata.template import one_drive_session, single_file_manifest

    manifest = target / MANIFEST_NAME if target.is_dir() else target
    if manifest.suffix != ".toml" or not manifest.is_file():
        return parse_manifest(single_file_manifest(target, stream=topic), target.parent), True
    try:
        return load_session(manifest), False
    except ManifestError as err:
        from msdata.io import toml_loads

        try:
            data = toml_loads(manifest.read_text(encoding="utf-8"))
        except ValueError:  # not TOML (or not UTF-8): load_session's error says so
            raise err from None
        ids = [str(d.get("id")) for d in data.get("drives", []) if isinstance(d, dict)]
        try:
            return one_drive_session(data, manifest.parent, drive or ids[0]), False
        except (ManifestError, IndexError):
            pass
        raise


@app.command("plot")
def plot_cmd(
    target: Annotated[
        Path, typer.Argument(help="A recording file (or ROS2 bag folder), or a session folder.")
    ],
    drive: Annotated[
        str | None, typer.Option("--drive", "-d", help="Drive of a session (default: its first drive).")
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Figure file, .png or .pdf (default: <name>.png here).")
    ] = None,
    topic: Annotated[
        str | None, typer.Option("--topic", "-t", help="The vehicle IMU stream of a recording with several.")
    ] = None,
) -> None:
    """Plot a recording over time with its runs and still periods, to choose or check windows.

    Panels: a_y, yaw rate, speed (where present), vehicle roll and head roll, the runs the
    pipeline cuts shaded orange and the still periods grey.

    A recording is read as the vehicle IMU of a one-drive session and its runs are detected
    automatically; a session folder's drive is cut as its manifest says. The caption lists every run
    window in seconds.
    """
    from msdata.errors import MsdataError
    from msdata.pipeline.overview import overview_drive
    from msdata.report import write_recording_figure

    if out is not None and out.suffix.lower() not in (".png", ".pdf"):
        raise _fail(f"--out must end in .png or .pdf, found {out.name!r}")
    try:
        session, single = _session_of(target, topic, drive)
        drives = list(session.drives)
        did = drive if drive is not None else drives[0]
        if did not in drives:
            raise _fail(f"no drive {did!r} in {target}: expected one of {', '.join(drives)}")
        ov = overview_drive(session, did)
    except MsdataError as err:
        raise _fail(str(err)) from err
    except OSError as err:
        raise _fail(f"{err.filename or ''}: {err.strerror or err}") from err
    what = f"{target.name}" if single else f"drive {did} of {session.name}"
    path = out if out is not None else Path.cwd() / f"{did}.png"
    try:
        write_recording_figure(
            path, ov.signals, ov.runs, ov.stills, title=f"{what}: vehicle signals, runs and still periods"
        )
    except OSError as err:
        raise _fail(f"{err.filename or path}: {err.strerror or err}") from err
    typer.echo(f"{path}")
    for run, a, b in ov.runs:
        typer.echo(f"  run {run}: {a:.2f} - {b:.2f} s")
    for a, b in ov.stills:
        typer.echo(f"  still: {a:.2f} - {b:.2f} s")
    if single and not ov.runs:
        typer.echo("  no run detected", err=True)
    _say_missing(ov)


def _say_missing(ov: Any) -> None:
    """The panels left out (no valid sample) and, when any is, the findings that may say why."""
    from msdata.report import missing_panels

    missing = missing_panels(ov.signals)
    if not missing:
        return
    typer.echo(f"  not drawn (no valid sample): {', '.join(missing)}", err=True)
    for f in ov.findings:
        if f.severity in ("critical", "error", "warning"):
            typer.echo(f"  {f.severity} {f.code}: {f.message}", err=True)
