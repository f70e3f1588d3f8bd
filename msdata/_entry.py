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
    _no_collection_at_exit()
    from msdata._malloc import keep_freed_memory

    keep_freed_memory()  # this process's drives (--jobs 1) and tables; the fork server sets its own
    from msdata.cli import main as cli_main

    cli_main()


def _no_collection_at_exit() -> None:
    """At exit, after every other exit handler (it is registered before them), move every object to the
    garbage collector's permanent generation (:func:`gc.freeze`). The interpreter's shutdown then no
    longer searches the imported libraries' objects for reference cycles again and again while it
    clears the modules: that took 0.4 s of every ``msdata run`` (0.9 s of a process that only imports
    the science libraries), after the command was done. Memory is the system's to reclaim at exit, and
    nothing msdata writes depends on it: every output is written and closed before."""
    import atexit
    import gc

    atexit.register(gc.freeze)
