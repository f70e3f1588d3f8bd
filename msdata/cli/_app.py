"""The ``msdata`` Typer application the command modules of :mod:`msdata.cli` register their commands on
(its own module, so that a command module and the package importing it do not import each other)."""

from __future__ import annotations

from typing import Annotated

import typer

app = typer.Typer(
    name="msdata",
    help="Real-car IMU recordings to motion-sickness evidence (6-DOF SVC model, Wilcoxon statistics).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help is plain text: brackets such as msdata[dask] are shown as written
)


def _version(value: bool) -> None:
    if value:
        import msdata

        typer.echo(msdata.__version__)
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Print the msdata version and exit."
        ),
    ] = False,
) -> None:
    """msdata: import IMU logs, compute head frames and metrics, predict MSI, compare roles."""
