"""``msdata init``: a commented ``session.toml`` proposed for the recordings in a folder. No science
here: :mod:`msdata.template` reads the files and proposes the sensors and drives."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from msdata.cli._app import app


@app.command("init")
def init_cmd(
    folder: Annotated[Path, typer.Argument(help="The folder holding the recordings.")] = Path(),
    force: Annotated[bool, typer.Option(help="Overwrite an existing session.toml.")] = False,
    detect_runs: Annotated[
        bool, typer.Option(help="Count each drive's runs with the pipeline's run detection.")
    ] = True,
) -> None:
    """Propose a commented session.toml for the recordings in a folder.

    Writes FOLDER/session.toml: formats sniffed, sensors and drives proposed (one drive per
    sub-folder, its runs counted by the pipeline), every guess marked CONFIRM and what only you
    know marked FILL IN (the participants, and who drove and rode each drive). Fill those in,
    then run: msdata run FOLDER.

    Phone loggers (one file with several streams, or one file per sensor) and CAN exports are
    recognised by their columns (docs/importers.md, "Phone loggers and CAN exports"); folders written
    by msdata run are skipped.

    Exit code 2 when the folder does not exist, holds no vehicle recording (the message says what
    each file holds and which doc section to read), or already has a session.toml (without --force).
    """
    from msdata.errors import MsdataError
    from msdata.fileio import atomic_write_text
    from msdata.session import MANIFEST_NAME
    from msdata.template import (
        detect_run_counts,
        has_vehicle,
        no_vehicle_message,
        propose_manifest,
        scan_folder,
    )

    target = folder / MANIFEST_NAME
    if not folder.is_dir():
        typer.echo(f"msdata: {folder}: not a folder", err=True)
        raise typer.Exit(2)
    if target.exists() and not force:
        typer.echo(f"msdata: {target} exists: pass --force to replace it", err=True)
        raise typer.Exit(2)
    try:
        recs, skipped = scan_folder(folder)
        if not has_vehicle(recs):
            typer.echo(no_vehicle_message(folder, recs, skipped), err=True)
            raise typer.Exit(2)
        text = propose_manifest(folder)
        if detect_runs:
            text = propose_manifest(folder, runs=detect_run_counts(folder, text))
        atomic_write_text(target, text)
    except MsdataError as err:
        typer.echo(f"msdata: {err}", err=True)
        raise typer.Exit(2) from err
    n_drives = text.count("[[drives]]")
    typer.echo(f"wrote {target}: {n_drives} drives, {text.count('[[sensors]]')} sensors")
    typer.echo(f"  {text.count('CONFIRM')} choices to confirm, {text.count('FILL IN')} entries to fill in")
    for s in skipped:
        typer.echo(f"  not read: {s}")
