"""How a command ends when interrupted (SIGINT, SIGTERM): SIGTERM unwinds like Ctrl-C
(:func:`signals_interrupt`), and :func:`say_interrupted` prints what the command left and exits
128 + the signal number. No science here."""

from __future__ import annotations

import contextlib
import signal
import sys
from collections.abc import Iterator
from typing import Any

import typer


class Interrupted(KeyboardInterrupt):
    """SIGTERM (or SIGINT) received by a command: unwinds like Ctrl-C, remembering the signal."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


@contextlib.contextmanager
def signals_interrupt() -> Iterator[None]:
    """Within the block SIGTERM raises :class:`Interrupted` (SIGINT raises KeyboardInterrupt as
    usual), so that a command stops its workers and writes nothing more."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, _frame: Any) -> None:
        raise Interrupted(signum)

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def say_interrupted(err: KeyboardInterrupt, what: str) -> None:
    """``msdata: interrupted (SIGINT): <what>`` on stderr, then exit 128 + the signal number."""
    signum = int(getattr(err, "signum", signal.SIGINT))
    typer.echo(f"msdata: interrupted ({signal.Signals(signum).name}): {what}", err=True)
    end_interrupted(128 + signum)


def end_interrupted(code: int) -> None:
    """Exit with ``code``; at once (``os._exit``, the output streams flushed) when a thread that the
    interpreter's exit would wait for is still running. That happened when a worker was killed while it
    sent its result: the process pool's manager thread waited for the rest of the message forever
    (CPython 3.11), and so did the exit. The executor now ends that thread itself (it kills every child
    of the fork server and closes this process's end of the results pipe); this stays for any thread
    it cannot end. Every output is closed by then (the run unwound: atomic writes, lock released), so
    nothing is lost."""
    import os
    import threading

    main = threading.main_thread()
    if any(t is not main and not t.daemon and t.is_alive() for t in threading.enumerate()):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    raise typer.Exit(code)
