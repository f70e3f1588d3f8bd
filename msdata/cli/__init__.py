"""The ``msdata`` command line. It holds no science: every command calls the public API.

Each command group lives in its own module of this package and registers itself on :data:`app`
(defined in :mod:`msdata.cli._app`); heavy imports happen inside the command functions so that
``msdata --help`` is instant.
"""

from __future__ import annotations

from msdata.cli._app import app

__all__ = ["app", "main"]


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
