"""``run_session``: plan → execute the drives → gather the tables → execute the reports → provenance."""

from __future__ import annotations

import contextlib
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from msdata.errors import OutputWriteError
from msdata.fileio import atomic_write_bytes
from msdata.findings import Code
from msdata.runner._executor import (
    Executor,
    _analyse_task,
    _Progress,
    _report_task,
    temporaries_cleaned_on_interrupt,
)
from msdata.runner._follow import Followups
from msdata.runner._gather import (
    DriveOutcomes,
    Gathered,
    RunOutcome,
    _findings_rows,
    _findings_table,
    _fits_wanted,
    _participant_outputs,
    _Tables,
    gather_models,
    gather_statistics,
    write_signals,
    write_table_files,
    write_tables,
)
from msdata.runner._plan import (
    RunConfig,
    RunPlan,
    _changed_inputs,
    _input_changed,
    _json_bytes,
    _output_hashes,
    _run_key,
    _write_cache,
    checked_options,
    plan_run,
    sha256_file,
)
from msdata.schema import OutputLayout

if TYPE_CHECKING:
    from msdata.session import Session


def run_session(
    config: RunConfig, notify: Callable[[str], None] | None = None, session: Session | None = None
) -> RunOutcome:
    """Run the whole analysis of one session folder; see the module docstring for the outputs.

    Every drive is an independent task (:func:`msdata.pipeline.analyse_drive`), and so is every
    report; they run in this process (``jobs=1``), on ``jobs`` local processes, or on the Dask
    cluster at ``scheduler``. Results are identical whichever runs them.

    Everything that can be checked is checked before the output folder is touched: the manifest and
    its files, the parameter sets and options, and the output folder itself
    (:func:`msdata.outdir.check_out_dir`). Then the folder is locked (:class:`msdata.outdir.OutputLock`)
    for the whole run. ``notify`` receives sentences worth telling the user at once (waiting for the
    lock, a stale lock taken over). ``session``: the session ``config.session`` names, when the caller
    has loaded it already (it is then not loaded again).

    A run that finds nothing changed since the last complete run into the same folder (the same
    tables key: drives, manifest, input files, configuration and msdata source; every table and
    signal file present with the SHA-256 recorded in ``provenance.json`` ``outputs``; the reports
    present when asked for) writes nothing and returns the tables read back (``unchanged``).

    Raises
    ------
    ManifestError
        When the manifest is invalid (every problem listed); nothing is computed or written then.
    ParameterError
        Unknown parameter set or option, or a refused output folder; nothing is written.
    OutputLockedError
        Another run holds the output folder (and ``config.wait`` is false).
    OutputWriteError
        An output could not be written (the message names it); the set stays marked incomplete.
    """
    from msdata.outdir import OutputLock, check_out_dir
    from msdata.session import load_session

    t_start = time.perf_counter()
    if session is None:  # validated up front, before any worker starts
        session = load_session(config.session)
    options = checked_options(config, session)
    out = Path(config.out_dir)
    inputs = session.input_files()
    check_out_dir(
        out,
        session_root=session.root,
        inputs=inputs,
        force=config.force,
        input_folders=session.input_folders(),
    )
    command = " ".join(config.command_line or sys.argv)
    with OutputLock(out, wait=config.wait, command=command, notify=notify) as lock:
        hashes = {str(p): sha256_file(p) for p in inputs}  # under the lock: no edit while --wait waited
        _claim(out)
        plan = plan_run(config, session, options, hashes, t_start)
        outcome = _kept(plan) if plan.unchanged else _computed(plan)
        outcome.took_over = lock.stale.describe() if lock.stale else None
        return outcome


def _computed(plan: RunPlan) -> RunOutcome:
    """A run with something to compute: the workers (no worker starts for a run that finds nothing
    changed), the statistics imported in a thread meanwhile, then :func:`_run_session`."""
    config = plan.config
    with (
        temporaries_cleaned_on_interrupt(plan.out),
        Executor(config.jobs, config.scheduler, reports=config.reports) as ex,
    ):
        if config.jobs > 1 or config.scheduler:
            _preload_statistics_meanwhile()
        return _run_session(plan, ex)


def _claim(out: Path) -> None:
    """The locked output folder made ready: no link out of it, its folders, msdata's marker, and the
    temporaries of runs that no longer exist deleted."""
    import msdata
    from msdata.fileio import clean_temporaries
    from msdata.outdir import check_folders, mark_output, refuse_escaping_links

    refuse_escaping_links(out)
    check_folders(OutputLayout(out))
    mark_output(out, msdata.__version__)
    clean_temporaries(out)


def _preload_statistics_meanwhile() -> None:
    """Start importing the statistics in a thread, while the workers analyse the drives."""
    import threading

    threading.Thread(target=_preload_statistics, name="msdata-preload", daemon=True).start()


def _preload_statistics() -> None:
    """Import the statistics (and what they load on first use) while the workers analyse the drives."""
    with contextlib.suppress(ImportError):
        import msdata.stats

        msdata.stats.warm_up()


@dataclass(frozen=True, eq=False)
class _Task:
    """One task for the executor: a drive's analysis or a report."""

    kind: Literal["drive", "report", "exposure", "fit", "ci"]
    key: Any  # the drive id, whose report ("group" for the group report), or the follow-up's key
    fn: Callable[..., Any]
    args: tuple[Any, ...]


def _execute(
    ex: Executor,
    tasks: Sequence[_Task],
    bar: _Progress,
    finished: Callable[[_Task, Any], None],
    meanwhile: Callable[[], None] | None = None,
    more: Callable[[], list[_Task]] | None = None,
) -> list[_Task]:
    """Run ``tasks`` on ``ex`` in order, at most ``ex.in_flight`` at once, and hand each result (or the
    exception it raised) to ``finished`` as it comes; ``meanwhile`` runs once when the first tasks are
    submitted, before any result is handed on (work of this process that need not hold the workers
    up); ``more`` gives the tasks that became ready (the follow-ups, :mod:`msdata.runner._follow`),
    queued before the others (their results are awaited at the end, the drives' are not), once
    ``meanwhile`` ran and after each result. A drive or report task
    whose worker process died runs once more, alone, so that a task that kills its worker again fails
    alone; returns the tasks run again."""
    queue: list[_Task] = list(tasks)
    retry: list[_Task] = []
    again: list[_Task] = []
    pending: dict[Any, _Task] = {}
    retried: set[tuple[str, str]] = set()
    while queue or retry or pending:
        if retry:
            if not pending:
                task = retry.pop(0)
                pending[ex.submit(task.fn, *task.args)] = task
        else:
            while queue and len(pending) < ex.in_flight:
                task = queue.pop(0)
                pending[ex.submit(task.fn, *task.args)] = task
        if meanwhile is not None:
            meanwhile()
            meanwhile = None
            queue[:0] = more() if more is not None else []
        for fut in ex.wait_first(pending):
            task = pending.pop(fut)
            res = ex.result(fut)
            main = task.kind in ("drive", "report")
            if main and ex.worker_died(res) and (task.kind, task.key) not in retried:
                retried.add((task.kind, task.key))
                again.append(task)
                retry.append(task)
                continue
            if main:
                bar.update(task.kind, task.key)
            finished(task, res)
            queue[:0] = more() if more is not None else []
    return again


def execute_drives(plan: RunPlan, ex: Executor, bar: _Progress) -> DriveOutcomes:
    """Analyse the drives to compute (in ``plan.queue`` order) and write every drive's signals (the
    cached drives' while the first tasks run); each computed drive is cached as soon as it is done, so
    an interrupted run resumes from there. The follow-ups (exposures, personal models) are submitted as
    soon as their drives are done (``done.follow``)."""
    done = DriveOutcomes(results=dict(plan.drives.results))
    follow = done.follow = Followups(
        plan.session, plan.options, plan.drive_ids, plan.people_of, fits=_fits_wanted(plan)
    )

    def write_cached() -> None:
        for did in plan.drive_ids:
            if did in done.results:
                done.wrote(write_signals(plan.layout, did, done.results[did]))

    tasks = [_Task("drive", d, _analyse_task, (plan.session, d, plan.options)) for d in plan.queue]

    def finished(task: _Task, res: Any) -> None:
        if task.kind == "drive":
            _drive_finished(plan, done, task.key, res)
        else:
            follow.finished(task.kind, task.key, res)

    def more() -> list[_Task]:
        return [_Task(*r) for r in follow.ready(done.results, done.failed)]

    again = _execute(ex, tasks, bar, finished, meanwhile=write_cached, more=more)
    if not tasks:
        write_cached()
    why = "(BrokenProcessPool: killed from outside or by the system, e.g. out of memory)"
    msg = f"the worker process analysing the drive died {why}; the drive was analysed again"
    done.run_findings += [Code.WORKER_DIED.finding(msg, drive=t.key) for t in again]
    return done


def _drive_finished(plan: RunPlan, done: DriveOutcomes, did: str, res: Any) -> None:
    """A drive's task is done: its result cached and its signals written, or why it failed."""
    if Executor.worker_died(res):
        done.failed[did] = (
            "the worker process analysing the drive died twice (killed from outside or by the system, "
            "e.g. out of memory: try fewer --jobs or more memory); it was retried once"
        )
        return
    if isinstance(res, BaseException):
        done.failed[did] = f"{type(res).__name__}: {res}"
        return
    res, members, encoded = res  # the result, encoded for the cache, its signal files (by the task)
    changed = _changed_inputs(plan.drives.files_of[did], plan.inputs)
    if changed:
        from msdata.pipeline import with_finding

        for name, (before, after) in changed.items():
            res = with_finding(res, _input_changed(did, name, before, after))
        plan.prov.setdefault("inputs_changed_during_run", {}).update(
            {name: after for name, (_b, after) in changed.items()}
        )
    else:  # nothing is cached from a file that changed while it was read
        _write_cache(plan.cache, did, plan.drives.keys[did], members)
    done.results[did] = res
    done.wrote(write_signals(plan.layout, did, res, encoded))


def execute_reports(
    plan: RunPlan,
    ex: Executor,
    bar: _Progress,
    done: DriveOutcomes,
    g: Gathered,
    tables: Callable[[], _Tables],
) -> tuple[list[Path], list[str], _Tables]:
    """Write every participant's report and the group report, from the tables in memory. ``tables``
    (the statistics, the tables written) runs in this process once the participant reports are
    submitted, while the workers draw them; the group report, which needs the statistics, is queued
    then, before the participant reports left. Returns the reports made, the errors of those that
    failed (a write error stops the run) and ``tables()``'s tables."""
    tasks = [
        _Task(
            "report",
            pid,
            _report_task,
            ("participant", str(plan.out), pid, _participant_of(plan, done, g, pid)),
        )
        for pid in plan.people
    ]
    made: list[Path] = []
    errors: list[str] = []
    group = _GroupReport()

    def finished(task: _Task, res: Any) -> None:
        if isinstance(res, OutputWriteError):
            raise res  # a report could not be written: the set stays incomplete (exit 3)
        if Executor.worker_died(res):
            errors.append(f"report {task.key}: its worker process died twice (retried once)")
        elif isinstance(res, BaseException):
            errors.append(f"report {task.key}: {type(res).__name__}: {res}")
        else:
            made.extend(Path(p) for p in res)

    def meanwhile() -> None:
        group.tables = tables()

    def queue_group() -> list[_Task]:
        if group.tables is None or group.queued:
            return []
        group.queued = True
        outputs = _group_of(plan, group.tables)
        return [_Task("report", "group", _report_task, ("group", str(plan.out), None, outputs))]

    if tasks:
        _execute(ex, tasks, bar, finished, meanwhile=meanwhile, more=queue_group)
    else:
        meanwhile()
        _execute(ex, queue_group(), bar, finished)
    return made, errors, group.computed()


@dataclass
class _GroupReport:
    """The group report in :func:`execute_reports`: the session's tables once computed (it needs the
    statistics), and whether its task is queued (once)."""

    tables: _Tables | None = None
    queued: bool = False

    def computed(self) -> _Tables:
        if self.tables is None:  # meanwhile() runs before any result is handed on
            raise RuntimeError("the session's tables were never computed")
        return self.tables


def _group_of(plan: RunPlan, t: _Tables) -> Any:
    """What the group report needs, in memory: the session's tables."""
    from msdata.report import Outputs

    return Outputs(
        out_dir=plan.out,
        metrics=t.metrics,
        stats=t.stats,
        findings=t.findings,
        alignment=t.alignment,
        provenance=plan.prov,
        drives=t.drives,
        ratings=t.misc.ratings,
        misc_fits=t.misc.fits,
        exposures=t.exposures.table,
    )


def _participant_of(plan: RunPlan, done: DriveOutcomes, g: Gathered, pid: str) -> Any:
    """What ``pid``'s report needs, in memory (:func:`msdata.runner._gather._participant_outputs`)."""
    return _participant_outputs(
        pid, plan.out, plan.drive_ids, plan.people_of, done.results, done.failed, plan.prov,
        plan.session.root, g.misc, g.exposures,
    )  # fmt: skip


def _run_session(plan: RunPlan, ex: Executor) -> RunOutcome:
    """The run inside the locked output folder, once planned: drives, tables, reports, provenance."""
    config, t_start = plan.config, plan.t_start
    timings = {"start_tasks": time.perf_counter() - t_start}
    atomic_write_bytes(plan.layout.provenance, _json_bytes(plan.prov))  # the set is incomplete from here
    plan.cache.mkdir(exist_ok=True)
    n_reports = len(plan.people) + 1 if plan.make_reports else 0
    bar = _Progress(config.progress, len(plan.queue) + n_reports, len(plan.queue), t_start)
    bar.line(
        f"{len(plan.queue)} of {len(plan.drive_ids)} drives to analyse"
        + (f", {n_reports} reports to write" if plan.make_reports else "")
    )
    try:
        done = execute_drives(plan, ex, bar)
        timings["drives_done"] = time.perf_counter() - t_start
        bar.line("all drives done: exposures, personal models and statistics")
        g = gather_models(plan, done)

        def tables() -> _Tables:
            t = gather_statistics(plan, g)
            done.wrote(write_tables(plan, t, done.follow.exposure_files() if done.follow else None))
            bar.line("tables written")
            _write_provenance(plan, done)
            timings["tables_written"] = time.perf_counter() - t_start
            return t

        if plan.make_reports:
            made, errors, t = execute_reports(plan, ex, bar, done, g, tables)
        else:
            made, errors, t = [], [], tables()
    finally:
        bar.close()
    timings["reports_done"] = time.perf_counter() - t_start
    return _finish(plan, done, t, made, errors, timings)


def _write_provenance(plan: RunPlan, done: DriveOutcomes) -> None:
    """The provenance once the tables are written (still ``"complete": false``)."""
    plan.prov.update(
        {
            "drive_keys": plan.drives.keys,
            "run_key": _run_key(plan.drives.keys, done.failed),
            "computed": plan.drives.todo,
            "failed": done.failed,
        }
    )
    if plan.reports_skipped:
        plan.prov["reports"] = plan.prev.get("reports")
    atomic_write_bytes(plan.layout.provenance, _json_bytes(plan.prov))
    done.written.append(plan.layout.provenance)


def _finish(
    plan: RunPlan,
    done: DriveOutcomes,
    t: _Tables,
    made: list[Path],
    errors: list[str],
    timings: dict[str, float],
) -> RunOutcome:
    """Record report failures as critical findings, write the provenance last (the set is complete)
    with the SHA-256 of every table and signal file, and describe the run."""
    if errors:
        old = [{str(k): v for k, v in r.items()} for r in t.findings.to_dict("records")]
        rows = _findings_rows(Code.REPORT_FAILED.finding(m, source="reports") for m in errors)
        t.findings = _findings_table([*old, *rows], plan.session.root)
        done.wrote(write_table_files(plan.layout, t.findings, "findings", parquet=False))
    elif plan.make_reports:
        plan.prov["reports"] = sorted(str(p.relative_to(plan.out)) for p in made)
    tables = [p for p in done.written if p != plan.layout.provenance and p.suffix != ".pdf"]
    plan.prov["outputs"] = _output_hashes(plan.out, tables, done.sha256)
    plan.prov["complete"] = True
    atomic_write_bytes(plan.layout.provenance, _json_bytes(plan.prov))
    kept = plan.expected if plan.reports_skipped else []
    # each file once, in the order first written (findings.csv is written again after a report failed)
    written = list(dict.fromkeys(done.written + (sorted(made) if plan.make_reports else kept)))
    end = time.perf_counter() - plan.t_start
    return RunOutcome(
        out_dir=plan.out,
        metrics=t.metrics,
        stats=t.stats,
        findings=t.findings,
        drives=t.drives,
        written=written,
        computed=[d for d in plan.drives.todo if d not in done.failed],
        cached=[d for d in plan.drive_ids if d not in plan.drives.todo],
        failed=done.failed,
        reports_skipped=plan.reports_skipped,
        seconds=end,
        timings={**timings, "end": end},
        ratings=t.misc.ratings,
        misc_fits=t.misc.fits,
        exposures=t.exposures.table,
    )


def _kept(plan: RunPlan) -> RunOutcome:
    """The outcome of a run that found nothing changed: the previous run's tables, read back."""
    from msdata.report import load_outputs

    timings = {"start_tasks": time.perf_counter() - plan.t_start}
    _Progress(plan.config.progress, 0, 0, plan.t_start).line(
        "nothing changed since the last run (inputs, configuration, version): outputs kept"
    )
    t = load_outputs(plan.out)
    end = time.perf_counter() - plan.t_start
    return RunOutcome(
        out_dir=plan.out,
        metrics=t.metrics,
        stats=t.stats,
        findings=t.findings,
        drives=t.drives if t.drives is not None else t.metrics.iloc[:0],
        cached=plan.drive_ids,
        reports_skipped=plan.config.reports,
        unchanged=True,
        seconds=end,
        timings={**timings, "end": end},
        ratings=t.ratings,
        misc_fits=t.misc_fits,
        exposures=t.exposures,
    )
