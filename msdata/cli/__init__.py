"""The ``msdata`` command line. It holds no science: every command calls the public API.

Each command group lives in its own module of this package and registers itself on :data:`app`;
heavy imports happen inside the command functions so that ``msdata --help`` is instant.
"""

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


def _register() -> None:
    # Command modules: each defines its commands with ``@app.command()`` on import.
    from msdata.cli import init as _init  # noqa: F401
    from msdata.cli import inspect as _inspect  # noqa: F401
    from msdata.cli import plot as _plot  # noqa: F401
    from msdata.cli import run as _run  # noqa: F401
    from msdata.cli import simulate as _simulate  # noqa: F401
    from msdata.cli import validate as _validate  # noqa: F401
    from msdata.cli import version as _version  # noqa: F401


def main() -> None:
    """Entry point of the ``msdata`` console script."""
    _register()
    app()
