"""``msdata version``."""

from __future__ import annotations

import typer

from msdata.cli._app import app


@app.command("version")
def version_cmd() -> None:
    """Print the msdata version."""
    import msdata

    typer.echo(msdata.__version__)
