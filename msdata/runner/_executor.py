"""Where the tasks run (:class:`Executor`: this process, local processes, a Dask cluster), the task
functions themselves, and the progress shown while they run."""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from msdata.errors import ParameterError, describe
from msdata.runner._plan import ProgressMode

if TYPE_CHECKING:
    from msdata.pipeline import DriveOptions, DriveResult
    from msdata.session import Session


# ---------------------------------------------------------------------- tasks
def _analyse_task(
    session: Session, drive_id: str, options: DriveOptions
) -> tuple[DriveResult, dict[str, bytes], dict[tuple[Any, ...], bytes]]:
    """One independent task: analyse one drive with the run's resolved options; the result, the result
    encoded for the cache (:func:`msdata.cache.encode_members`) and its signal files' bytes
    (:func:`msdata.runner._encode.encode_signals`): the costly parts of writing them, done here in
    parallel rather than in the main process. Module-level so processes and Dask can pickle it."""
    from msdata.cache import encode_drive, encode_members
    from msdata.pipeline import analyse_drive
    from msdata.runner._encode import encode_signals

    result = analyse_drive(session, drive_id, options)
    return result, encode_members(encode_drive(result)), encode_signals(result)


def _report_task(kind: str, out_dir: str, participant: str | None, outputs: Any = None) -> list[str]:
    """One report: ``outputs`` (an in-memory :class:`msdata.report.Outputs`) or the files of
    ``out_dir``."""
    from msdata import report

    if kind == "participant":
        if participant is None:
            raise ParameterError("a participant report needs a participant id")
        return [str(report.write_participant_report(Path(out_dir), participant, outputs=outputs))]
    return [str(report.write_group_report(Path(out_dir), outputs=outputs))]


PRELOAD = [
    "msdata._forkserver",  # first: the fork server dies with the main process (msdata._lifeline)
    "msdata.pipeline",
    "msdata.svc",
    "msdata.sickness",
    "msdata.io",
    "msdata.stats",
    "pyarrow.parquet",
    "scipy.signal",
    "scipy.stats",
    "msdata._warmup",  # loads the SVC kernels once, in the fork server
]
PRELOAD_REPORTS = [
    "msdata.report",
    "matplotlib.pyplot",
    "matplotlib.backends.backend_pdf",
    "msdata._warmup_report",  # warms matplotlib once, in the fork server
]
"""Preloaded too when the run writes reports (a run without them does not pay for matplotlib)."""


def prestart_workers(jobs: int, scheduler: str | None = None, reports: bool = True) -> None:
    """Start the local workers' fork server now (Linux, ``jobs`` > 1, no ``scheduler``; otherwise do
    nothing), so that it imports the science modules (``PRELOAD``, with ``PRELOAD_REPORTS`` when
    ``reports``) on another core while this process loads the session and plans; an :class:`Executor`
    entered later with the same ``reports`` finds it running. It takes no task by itself: when the run
    computes nothing (an unchanged rerun, a refused manifest) it stays idle and dies with this
    process."""
    if jobs > 1 and not scheduler and sys.platform.startswith("linux"):
        _start_fork_server(reports)


def _start_fork_server(reports: bool) -> Any:
    """The fork server's context, its preload set and the server started (it preloads now, not at the
    first task; :func:`multiprocessing.forkserver.ensure_running` does nothing when it runs already)."""
    import multiprocessing as mp
    from multiprocessing import forkserver

    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(PRELOAD + (PRELOAD_REPORTS if reports else []))
    forkserver.ensure_running()
    return ctx


class Executor:
    """Runs independent tasks in this process, on local processes, or on a Dask cluster.

    One pool (or one Dask client) serves the whole run, so the workers' start-up and imports are paid
    once; with local processes the fork server preloads the science modules (``PRELOAD``, and
    ``PRELOAD_REPORTS`` when ``reports``), so each worker starts with them imported. The fork server
    starts (and preloads) when the executor is entered, unless :func:`prestart_workers` started it
    earlier, while this process was still loading the session and planning.
    :meth:`map` yields ``(index, result or exception)`` in completion order: a failing task is
    reported, the others go on.

    One executor with local processes at a time in a process: left by an exception (Ctrl-C, SIGTERM),
    it kills every child of the fork server, its own workers and any whose start was cut short
    (``_unrecorded_workers``), so a second executor running at the same time would lose its workers.
    """

    def __init__(self, jobs: int = 1, scheduler: str | None = None, reports: bool = True) -> None:
        self.jobs = max(1, int(jobs))
        self.scheduler = scheduler
        self.reports = reports
        # tasks worth submitting ahead: one queued per local worker, everything on a cluster
        self.in_flight = 1 << 30 if scheduler else (self.jobs + 1 if self.jobs > 1 else 1)
        self._pool: Any = None
        self._client: Any = None
        self._futures: set[Any] = set()

    def __enter__(self) -> Executor:
        if self.scheduler:
            try:
                from dask.distributed import Client
            except ImportError as err:
                raise ParameterError(
                    describe(
                        "--scheduler needs Dask distributed",
                        field="scheduler",
                        expected="the 'dask' extra installed",
                        found="no dask.distributed",
                        fix="pip install 'msdata[dask]'",
                    )
                ) from err
            try:
                self._client = Client(self.scheduler, timeout=30)
            except (OSError, TimeoutError) as err:
                raise ParameterError(
                    describe(
                        "cannot reach the Dask scheduler",
                        field="scheduler",
                        expected="a running dask.distributed scheduler",
                        found=f"{self.scheduler!r}: {err}",
                    )
                ) from err
        elif self.jobs > 1:
            self._pool = self._new_pool()
        return self

    def _new_pool(self) -> Any:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        if sys.platform.startswith("linux"):
            ctx = _start_fork_server(self.reports)
        else:
            ctx = mp.get_context("spawn")
        from msdata._lifeline import worker_init

        return ProcessPoolExecutor(
            max_workers=self.jobs, mp_context=ctx, initializer=worker_init, initargs=(os.getpid(),)
        )

    @staticmethod
    def worker_died(result: Any) -> bool:
        """Whether a task's result says its worker process died (killed by a signal, e.g. by the
        kernel's out-of-memory killer): the local pool is then broken, and every task in flight fails."""
        from concurrent.futures.process import BrokenProcessPool

        return isinstance(result, BrokenProcessPool)

    def __exit__(self, exc_type: type[BaseException] | None, *exc: object) -> None:
        # the run ends early (Ctrl-C, SIGTERM, a write error): stop the workers at once, never wait for
        # their tasks, which would go on computing and writing reports
        interrupted = exc_type is not None
        if self._pool is not None:
            manager = getattr(self._pool, "_executor_manager_thread", None)
            results = getattr(self._pool, "_result_queue", None)
            if interrupted:
                self._kill_workers()
                _close_writer(results)
            self._pool.shutdown(wait=not interrupted, cancel_futures=True)
            if interrupted and manager is not None:
                # the workers are dead: the pool's thread ends at once. Waiting for it keeps CPython
                # 3.11's exit hook from waking it while it closes its pipe ("Bad file descriptor")
                manager.join(timeout=10)
        if self._client is not None:
            if interrupted:
                with contextlib.suppress(Exception):
                    self._client.cancel(list(self._futures), force=True)
            self._client.close()

    def _kill_workers(self) -> None:
        """SIGKILL every worker process of the pool (the tasks they run are abandoned), and every other
        child of the fork server (:func:`_unrecorded_workers`)."""
        procs = getattr(self._pool, "_processes", None) or {}
        for proc in list(procs.values()):
            with contextlib.suppress(Exception):
                proc.kill()
        for proc in list(procs.values()):
            with contextlib.suppress(Exception):
                proc.join(timeout=5)
        _kill_and_wait(_unrecorded_workers())

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        """Start ``fn(*args)``; returns a future (already finished when running in this process)."""
        if self._client is not None:
            remote = self._client.submit(fn, *args, pure=False)
            self._futures.add(remote)
            return remote
        if self._pool is not None:
            from concurrent.futures.process import BrokenProcessPool

            try:
                return self._pool.submit(fn, *args)
            except BrokenProcessPool:  # a worker died: a broken pool runs nothing more, start a new one
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = self._new_pool()
                return self._pool.submit(fn, *args)
        from concurrent.futures import Future

        fut: Future[Any] = Future()
        try:
            fut.set_result(fn(*args))
        except Exception as err:  # reported per task, the run goes on
            fut.set_exception(err)
        return fut

    def wait_first(self, futures: Iterable[Any]) -> list[Any]:
        """The futures among ``futures`` that have finished (waiting for at least one)."""
        futs = list(futures)
        if self._client is not None:
            from dask.distributed import wait as dask_wait

            done = list(dask_wait(futs, return_when="FIRST_COMPLETED").done)
            self._futures.difference_update(done)
            return done
        from concurrent.futures import FIRST_COMPLETED
        from concurrent.futures import wait as cf_wait

        return list(cf_wait(futs, return_when=FIRST_COMPLETED).done)

    @staticmethod
    def result(fut: Any) -> Any:
        """The task's result, or the exception it raised."""
        try:
            return fut.result()
        except Exception as err:
            return err

    def map(self, fn: Callable[..., Any], args: Sequence[tuple[Any, ...]]) -> Iterable[tuple[int, Any]]:
        """``(index, result or exception)`` for every argument tuple, in completion order."""
        pending = {self.submit(fn, *a): i for i, a in enumerate(args)}
        while pending:
            for fut in self.wait_first(pending):
                yield pending.pop(fut), self.result(fut)


@contextlib.contextmanager
def temporaries_cleaned_on_interrupt(out: Path) -> Iterator[None]:
    """Around an :class:`Executor`'s block, inside the output folder's lock: when the block ends by an
    exception (Ctrl-C, SIGTERM, a write error) the executor has killed its workers, and a worker killed
    while it wrote leaves its temporary; those of processes that are gone are deleted then
    (:func:`msdata.fileio.clean_temporaries`), not at the next run."""
    try:
        yield
    except BaseException:
        from msdata.fileio import clean_temporaries

        with contextlib.suppress(OSError):
            clean_temporaries(out)
        raise


def _unrecorded_workers() -> list[int]:
    """The fork server's children still alive (Linux): a worker whose start an interrupt cut short
    (forked, not yet recorded by the pool) is one of them. Such a worker holds the pool's task pipe
    open and, waiting for the pipe's lock that a killed worker held, never reads it: the pool's feeder
    thread then stays blocked in a send, the pool's manager thread waits for it, and so would the
    interpreter's exit. The fork server serves this process only, so all its children are our
    workers."""
    from multiprocessing import forkserver

    from msdata.fileio import process_parents

    server = getattr(getattr(forkserver, "_forkserver", None), "_forkserver_pid", None)
    parents = process_parents() if server else None
    return sorted(pid for pid, parent in (parents or {}).items() if parent == server)


def _kill_and_wait(pids: Sequence[int], timeout_s: float = 5.0) -> None:
    """SIGKILL ``pids`` and wait (at most ``timeout_s``) until they are gone (their parent, the fork
    server, reaps them)."""
    import signal

    from msdata.fileio import pid_alive

    for pid in pids:
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
    end = time.monotonic() + timeout_s
    while any(pid_alive(p) for p in pids) and time.monotonic() < end:
        time.sleep(0.01)


def _close_writer(results: Any) -> None:
    """Close this process's copy of the pool's results pipe's write end, once every worker is dead.
    A worker killed while it sent a result (a drive's, megabytes, written in pieces) leaves half a
    message in the pipe, and the pool's manager thread waits for the rest; while this process holds a
    write end it never reads EOF, so it waits forever (CPython 3.11), and so does the interpreter's exit.
    With no write end left it reads EOF, marks the pool broken and ends. This process never writes
    results, so nothing is lost."""
    writer = getattr(results, "_writer", None)
    if writer is not None:
        with contextlib.suppress(OSError):
            writer.close()


class _Progress:
    """The run's progress (:data:`ProgressMode`) over ``total`` tasks, ``drives`` of them drives."""

    def __init__(self, mode: ProgressMode, total: int, drives: int, t_start: float) -> None:
        self.bar: Any = None
        self.mode, self.total, self.done, self.t_start = mode, total, 0, t_start
        self.drives = self.drives_left = drives
        if mode == "bar" and total:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc="tasks", unit="task", leave=False)

    def update(self, kind: str, key: str) -> None:
        """One task finished: a drive (``key`` its id) or a report (``key`` whose)."""
        self.done += 1
        self.drives_left -= kind == "drive"
        if self.bar is not None:
            self.bar.set_postfix_str(key, refresh=False)
            self.bar.update(1)
        elif self.mode == "lines":
            what = f"drive {key}" if kind == "drive" else f"report {key}"
            left = (
                f"; {self.drives_left} drive{'' if self.drives_left == 1 else 's'} left"
                if self.drives
                else ""
            )
            self.line(f"{what} done ({self.done} of {self.total} tasks{left})")

    def line(self, text: str) -> None:
        """A stage's line (``lines`` mode only): ``[elapsed s] text``."""
        if self.mode == "lines":
            sys.stderr.write(f"[{time.perf_counter() - self.t_start:7.1f} s] {text}\n")
            sys.stderr.flush()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def available_cores() -> int:
    """The CPU cores this process may use (its affinity mask where the system has one), at least 1:
    the default of ``--jobs``."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - macOS, Windows
        return max(1, os.cpu_count() or 1)


def progress_wanted(quiet: bool = False) -> ProgressMode:
    """A bar on an interactive terminal (not under ``CI``), lines otherwise, nothing when ``quiet``."""
    if quiet:
        return "off"
    return "bar" if sys.stderr.isatty() and not os.environ.get("CI") else "lines"
