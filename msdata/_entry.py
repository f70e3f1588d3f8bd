"""The ``msdata`` console script: ``msdata --version`` (and ``msdata version``) answered without
importing the command line's libraries (typer, click), everything else handed to :func:`msdata.cli.main`."""

from __future__ import annotations

import sys

_VERSION_ARGS = (["--version"], ["version"])


def main() -> None:
    """Entry point of the ``msdata`` console script and of ``python -m msdata``."""
    if sys.argv[1:] in _VERSION_ARGS:
        from msdata import __version__

        sys.stdout.write(__version__ + "\n")
        return
    from msdata.cli import main as cli_main

    cli_main()
