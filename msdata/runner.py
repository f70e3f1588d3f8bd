"""The batch runner behind ``msdata run``: orchestration only, no science.

It validates the manifest, hands every drive to :func:`msdata.pipeline.analyse_drive` as an independent
task (in this process, on local processes with ``jobs > 1``, or on a Dask distributed cluster with
``scheduler=``), gathers the per-run and per-drive tables, runs :func:`msdata.stats.session_comparisons`
on the MSI quantity and head-roll RMS the manifest chooses, and writes
every output atomically (temporary name, then rename), so that an interrupted run never leaves a
partial file. Finished drives are cached under ``<out>/.cache`` keyed by the SHA-256 of their input
files and the resolved configuration: a second run with the same inputs reuses them (unless
``force``) and gives the same numbers.

Outputs in ``out_dir``::

    metrics.csv, metrics.parquet      per-run × role metrics (msdata.schema)
    drives.csv, drives.parquet        per-drive × role: the drive MSI (model over the whole drive)
    stats.csv, stats.parquet, stats.txt
    ratings.csv, ratings.parquet      per rating (drives with ratings): the rated and predicted MISC
    misc_fits.csv, misc_fits.parquet  per participant (``fit_misc``): the personal MISC model
    misc_courses.parquet              the personal models' MISC time courses per drive × role
    findings.csv                      every data-quality finding, with drive/run/role
    alignment.csv                     clock-alignment estimates per drive and stream
    signals/<drive>/run<k>_<role>.parquet   the aligned head-frame signals fed to the model per run
    signals/<drive>/drive_<role>.parquet    the same over the whole drive, with the rest
    reports/<participant>.pdf, reports/group.pdf
    provenance.json                   versions, command line, configuration, SHA-256 of inputs
"""

from __future__ import annotations

import contextlib
import functools
import glob
import hashlib
import json
import os
import platform
import re
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from msdata.errors import Finding, ManifestError, OutputWriteError, ParameterError, describe
from msdata.fileio import atomic_path, atomic_write_bytes, atomic_write_text
from msdata.findings import Code
from msdata.schema import (
    CORR_LAT_ACC_HEAD_ROLL,
    FINDING_COLUMNS,
    LOO_RMSE_MISC,
    RMS_HEAD_ROLL_DEG,
    RMS_HEAD_ROLL_DEMEANED_DEG,
    RMS_LAT_ACC_M_S2,
    RMSE_MISC,
    OutputLayout,
)

if TYPE_CHECKING:
    import pandas as pd

    from msdata.pipeline import DriveResult, ExposureResult
    from msdata.session import Session

__all__ = [
    "RunConfig",
    "RunOutcome",
    "default_out_dir",
    "run_session",
    "sample_session_path",
    "sha256_file",
]

CACHE_VERSION = 1
PACKAGES = (
    "numpy",
    "pandas",
    "scipy",
    "numba",
    "rosbags",
    "mcap",
    "mcap-ros2-support",
    "pingouin",
    "matplotlib",
    "pyarrow",
    "typer",
    "tqdm",
)


def sample_session_path() -> Path:
    """The bundled sample session folder.

    Installed from a wheel it is the data package ``msdata/sample_data`` inside site-packages; in an
    editable install (or a source checkout) it is ``sample_data/`` beside the ``msdata`` package.
    """
    pkg = Path(__file__).resolve().parent
    for cand in (pkg / "sample_data", pkg.parent / "sample_data"):
        if (cand / "session.toml").is_file():
            return cand
    raise ManifestError(
        describe(
            "the bundled sample session is not installed",
            file=pkg / "sample_data",
            expected="session.toml",
            found="no such file",
            fix="reinstall msdata (pip install .) or pass a session folder",
        )
    )


def default_out_dir(session_name: str) -> Path:
    """``./msdata-out/<session>``."""
    return Path.cwd() / "msdata-out" / session_name


def sha256_file(path: str | os.PathLike[str], chunk: int = 1 << 20) -> str:
    """SHA-256 hex digest of a file (read in 1 MiB chunks); a directory hashes its files in order."""
    p = Path(path)
    h = hashlib.sha256()
    files = sorted(x for x in p.rglob("*") if x.is_file()) if p.is_dir() else [p]
    for f in files:
        if p.is_dir():
            h.update(str(f.relative_to(p)).encode())
        with f.open("rb") as fh:
            while block := fh.read(chunk):
                h.update(block)
    return h.hexdigest()


ProgressMode = Literal["off", "bar", "lines"]
"""How a run shows its progress: nothing, a tqdm bar (a terminal), or one line on stderr per finished
task and stage with the elapsed time and the drives left (a log file, CI)."""


@dataclass(frozen=True)
class RunConfig:
    """Everything that determines the outputs of a run (hashed into the cache keys)."""

    session: Path
    out_dir: Path
    params: tuple[str, ...] | None = None
    rate_hz: float | None = None
    jobs: int = 1
    scheduler: str | None = None
    force: bool = False
    wait: bool = False
    reports: bool = True
    progress: ProgressMode = "off"
    command_line: tuple[str, ...] = ()

    def resolved(self, session: Session) -> dict[str, Any]:
        """The configuration that shapes the numbers (not how they were computed)."""
        analysis = session.analysis
        return {
            "params": list(self.params) if self.params else list(analysis.params),
            "rate_hz": float(self.rate_hz) if self.rate_hz is not None else float(analysis.rate_hz),
        }


@dataclass
class RunOutcome:
    """What a run did: tables, where it wrote them, and how it went."""

    out_dir: Path
    metrics: pd.DataFrame
    stats: pd.DataFrame
    findings: pd.DataFrame
    drives: pd.DataFrame
    written: list[Path] = field(default_factory=list)
    computed: list[str] = field(default_factory=list)
    cached: list[str] = field(default_factory=list)
    failed: dict[str, str] = field(default_factory=dict)
    reports_skipped: bool = False
    seconds: float = 0.0
    timings: dict[str, float] = field(default_factory=dict)  # seconds since the start, per stage
    took_over: str | None = None  # the holder of a stale lock this run took over
    ratings: pd.DataFrame | None = None
    misc_fits: pd.DataFrame | None = None
    exposures: pd.DataFrame | None = None

    @property
    def critical(self) -> bool:
        """True when any run had a critical finding (exit code 1)."""
        return bool(self.failed) or bool(
            len(self.findings) and (self.findings["severity"] == "critical").any()
        )


# ---------------------------------------------------------------------- tasks
def _analyse_task(session: Session, drive_id: str, options: dict[str, Any]) -> DriveResult:
    """One independent task: analyse one drive. Module-level so processes and Dask can pickle it."""
    from msdata.pipeline import analyse_drive

    return analyse_drive(session, drive_id, **options)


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
    "msdata.report",
    "msdata.stats",
    "pyarrow.parquet",
    "matplotlib.pyplot",
    "matplotlib.backends.backend_pdf",
    "scipy.signal",
    "scipy.stats",
    "msdata._warmup",  # loads the SVC kernels and warms matplotlib once, in the fork server
]


class Executor:
    """Runs independent tasks in this process, on local processes, or on a Dask cluster.

    One pool (or one Dask client) serves the whole run, so the workers' start-up and imports are paid
    once; with local processes the fork server preloads the science modules (``PRELOAD``), so each
    worker starts with them imported. :meth:`map` yields ``(index, result or exception)`` in
    completion order: a failing task is reported, the others go on.
    """

    def __init__(self, jobs: int = 1, scheduler: str | None = None) -> None:
        self.jobs = max(1, int(jobs))
        self.scheduler = scheduler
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
            ctx = mp.get_context("forkserver")
            ctx.set_forkserver_preload(PRELOAD)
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
            if interrupted:
                self._kill_workers()
            self._pool.shutdown(wait=not interrupted, cancel_futures=True)
        if self._client is not None:
            if interrupted:
                with contextlib.suppress(Exception):
                    self._client.cancel(list(self._futures), force=True)
            self._client.close()

    def _kill_workers(self) -> None:
        """SIGKILL every worker process of the pool (the tasks they run are abandoned)."""
        procs = getattr(self._pool, "_processes", None) or {}
        for proc in list(procs.values()):
            with contextlib.suppress(Exception):
                proc.kill()
        for proc in list(procs.values()):
            with contextlib.suppress(Exception):
                proc.join(timeout=5)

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


# ---------------------------------------------------------------------- helpers
def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for pkg in PACKAGES:
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def _json_bytes(obj: Any) -> bytes:
    return (json.dumps(obj, indent=2, sort_keys=True, default=str) + "\n").encode()


@functools.cache
def msdata_source_digest() -> str:
    """SHA-256 of msdata's own source files (every ``*.py`` of the package, in order): changes with
    any code change, also in an editable install where the version number stays the same."""
    pkg = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for f in sorted(pkg.rglob("*.py")):
        h.update(str(f.relative_to(pkg)).encode() + b"\0")
        h.update(f.read_bytes())
    return h.hexdigest()


def _identity(session: Session, options: dict[str, Any]) -> dict[str, Any]:
    """What, besides a drive's own definition and files, determines its numbers: the msdata version and
    source, the package versions, the resolved drive options and the values of every parameter set."""
    import dataclasses

    import msdata
    from msdata.pipeline.options import resolve_options
    from msdata.svc.params import get_msi_params

    opts = resolve_options(session, **options)
    return {
        "cache": CACHE_VERSION,
        "msdata": msdata.__version__,
        "source": msdata_source_digest(),
        "packages": _versions(),
        "options": dataclasses.asdict(opts),
        "parameter_sets": {p: dataclasses.asdict(get_msi_params(p)) for p in opts.params},
    }


def _drive_key(identity: dict[str, Any], drive_def: Any, hashes: dict[str, str]) -> str:
    """The cache key of one drive: everything its result depends on (``identity``, the drive's
    definition in the manifest, the SHA-256 of every file its readers read: data, sidecars, maps)."""
    blob = json.dumps(
        {"identity": identity, "drive": drive_def, "inputs": hashes}, sort_keys=True, default=str
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def _drive_entry(cache: Path, drive_id: str, key: str) -> Path:
    """The cache entry of a drive under a key (:mod:`msdata.cache`: a ZIP of Parquet and JSON)."""
    return cache / f"drive-{drive_id}-{key}.zip"


def _write_cache(cache: Path, drive_id: str, key: str, result: Any) -> None:
    """Store a drive's result under its key (:func:`msdata.cache.save_entry`, data only) and delete that
    drive's entries under other keys (only entries msdata made: ``drive-<id>-<20 hex>.zip`` files its
    ledger lists, :func:`msdata.fileio.made_by_msdata`)."""
    from msdata import __version__
    from msdata.cache import encode_drive, save_entry
    from msdata.fileio import made_by_msdata

    path = _drive_entry(cache, drive_id, key)
    save_entry(path, "drive", key, drive_id, __version__, encode_drive(result))
    own = re.compile(rf"^drive-{re.escape(drive_id)}-[0-9a-f]{{20}}\.zip$")
    for old in cache.glob(f"drive-{glob.escape(drive_id)}-*.zip"):
        if own.match(old.name) and old.name != path.name and made_by_msdata(old):
            with contextlib.suppress(OSError):
                old.unlink()


def _findings_rows(findings: Iterable[Finding], drive: str | None = None) -> list[dict[str, Any]]:
    """Findings as rows of ``findings.csv`` (:data:`msdata.schema.FINDING_COLUMNS`), the drive set where
    the finding has none."""
    return [f.at(drive=drive).to_dict() for f in findings]


def _findings_table(rows: list[dict[str, Any]], root: Path) -> pd.DataFrame:
    """Findings as a table; file sources relative to the session folder."""
    import pandas as pd

    for r in rows:
        src = r.get("source")
        if isinstance(src, str):
            p = Path(src)
            if p.is_absolute() and p.is_relative_to(root):
                r["source"] = str(p.relative_to(root))
    df = pd.DataFrame(rows, columns=list(FINDING_COLUMNS))
    df["count"] = df["count"].astype("Int64")
    df["run"] = df["run"].astype("Int64")
    return df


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


def run_session(config: RunConfig, notify: Callable[[str], None] | None = None) -> RunOutcome:
    """Run the whole analysis of one session folder; see the module docstring for the outputs.

    Every drive is an independent task (:func:`msdata.pipeline.analyse_drive`), and so is every
    report; they run in this process (``jobs=1``), on ``jobs`` local processes, or on the Dask
    cluster at ``scheduler``. Results are identical whichever runs them.

    Everything that can be checked is checked before the output folder is touched: the manifest and
    its files, the parameter sets and options, and the output folder itself
    (:func:`msdata.outdir.check_out_dir`). Then the folder is locked (:class:`msdata.outdir.OutputLock`)
    for the whole run. ``notify`` receives sentences worth telling the user at once (waiting for the
    lock, a stale lock taken over).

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
    import msdata
    from msdata.fileio import clean_temporaries
    from msdata.outdir import OutputLock, check_folders, check_out_dir, mark_output, refuse_escaping_links
    from msdata.session import load_session

    t_start = time.perf_counter()
    session = load_session(config.session)  # validated up front, before any worker starts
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
        refuse_escaping_links(out)
        check_folders(OutputLayout(out))
        mark_output(out, msdata.__version__)
        clean_temporaries(out)
        if config.jobs > 1 or config.scheduler:
            import threading

            threading.Thread(target=_preload_statistics, name="msdata-preload", daemon=True).start()
        with Executor(config.jobs, config.scheduler) as ex:
            outcome = _run_session(config, ex, session, options, hashes, t_start)
        outcome.took_over = lock.stale.describe() if lock.stale else None
        return outcome


def checked_options(config: RunConfig, session: Session) -> dict[str, Any]:
    """The drive options of this run (:meth:`RunConfig.resolved`), checked the way every drive will use
    them: unknown parameter sets (with a "did you mean") and options raise before anything runs."""
    from msdata.pipeline.options import check_params, resolve_options

    resolved = config.resolved(session)
    where = "--params" if config.params else f"{session.path}: [analysis] params"
    problems = check_params(resolved["params"])
    if problems:
        raise ParameterError(f"{where}: " + "; ".join(problems))
    options = {k: (tuple(v) if isinstance(v, list) else v) for k, v in resolved.items() if v is not None}
    resolve_options(session, **options)  # unknown options, invalid values
    return options


@dataclass
class _Plan:
    """Which drives need computing. ``keys``: each drive's cache key (its input files, the resolved
    configuration, the version); ``files_of``: its input files; ``results``: the drives found in the
    cache; ``todo``: the drives to compute, in manifest order."""

    keys: dict[str, str] = field(default_factory=dict)
    files_of: dict[str, list[str]] = field(default_factory=dict)
    results: dict[str, Any] = field(default_factory=dict)
    todo: list[str] = field(default_factory=list)
    rejected: list[Finding] = field(default_factory=list)  # cache entries found and not used, and why


def _drive_files(drive: Any, inputs: dict[str, str]) -> dict[str, str]:
    """A drive's input files (its streams' files, events and ratings tables) with their SHA-256."""
    files = {str(m): inputs[str(m)] for spec in drive.streams() for m in spec.input_files()}
    for extra in (drive.segmentation.events, drive.ratings.path if drive.ratings is not None else None):
        if extra is not None:
            files[str(extra)] = inputs[str(extra)]
    return files


def _cached_result(cache: Path, drive_id: str, key: str) -> tuple[Any | None, Finding | None]:
    """A cached drive result that verifies (:func:`msdata.cache.load_entry`), or ``None`` and the reason
    a present entry was not used (an info finding: the drive is recomputed)."""
    from msdata import __version__
    from msdata.cache import decode_drive, load_entry

    entry, why = load_entry(_drive_entry(cache, drive_id, key), "drive", key, drive_id, __version__)
    if entry is None:
        return None, why.at(drive=drive_id) if why is not None else None
    try:
        return decode_drive(entry), None
    except (KeyError, TypeError, ValueError) as err:
        msg = f"cache entry of {drive_id} not used: its content is not a drive result ({err}); recomputed"
        return None, Code.CACHE_ENTRY_REJECTED.finding(msg, drive=drive_id, source="cache")


def _plan_drives(
    session: Session,
    session_dict: dict[str, Any],
    identity: dict[str, Any],
    inputs: dict[str, str],
    cache: Path,
    force: bool,
) -> _Plan:
    """The cache keys of the session's drives (``session_dict``: its resolved manifest), the results
    already cached and the drives to compute."""
    plan = _Plan()
    for did, d in session.drives.items():
        files = _drive_files(d, inputs)
        drive_def = {
            "drive": session_dict["drives"][did],
            "analysis": session_dict["analysis"],
            "sensors": session_dict["sensors"],
        }
        plan.keys[did] = _drive_key(identity, drive_def, files)
        plan.files_of[did] = list(files)
        cached, why = (None, None) if force else _cached_result(cache, did, plan.keys[did])
        if why is not None:
            plan.rejected.append(why)
        if cached is not None:
            plan.results[did] = cached
        else:
            plan.todo.append(did)
    return plan


def _provenance(
    config: RunConfig,
    session: Session,
    session_dict: dict[str, Any],
    identity: dict[str, Any],
    inputs: dict[str, str],
) -> dict[str, Any]:
    """The provenance record as written first (``"complete": false`` until the run's last write)."""
    import msdata

    return {
        "complete": False,
        "msdata_version": msdata.__version__,
        "msdata_source_sha256": identity["source"],
        "packages": identity["packages"],
        "command_line": list(config.command_line) or sys.argv,
        "session": {"name": session.name, "manifest": str(session.path), "date": session.date},
        "resolved_manifest": session_dict,
        "configuration": {
            **config.resolved(session),
            **statistics_choices(session),
            "jobs": config.jobs,
            "scheduler": config.scheduler,
            "reports": config.reports,
        },
        "drive_options": identity["options"],
        "parameter_sets": identity["parameter_sets"],
        "inputs": {
            str(Path(p).relative_to(session.root)) if Path(p).is_relative_to(session.root) else p: h
            for p, h in sorted(inputs.items())
        },
    }


def _previous_provenance(path: Path) -> dict[str, Any]:
    """The provenance of the previous run into the same folder (empty when none or unreadable)."""
    try:
        prev = json.loads(path.read_text(encoding="utf-8")) if path.is_file() else {}
    except (OSError, ValueError):
        return {}
    return prev if isinstance(prev, dict) else {}


@dataclass
class _Tables:
    """The session's tables, as written once the last drive is done."""

    metrics: pd.DataFrame
    drives: pd.DataFrame
    exposures: ExposureResult
    alignment: pd.DataFrame
    stats: pd.DataFrame
    findings: pd.DataFrame
    misc: _Misc


class _SessionRun:
    """One run of a session's tasks on an executor, and the state its steps share.

    Every drive is a task; a participant's report is submitted as soon as all their drives are done
    (with ``fit_misc``, once the personal models are fitted); when the last drive is done, this process
    gathers the tables, runs the statistics, writes the outputs and submits the group report, while the
    workers go on with the participants' reports. Only a few drives are in flight at once, participant
    by participant (:func:`drive_order`).
    """

    def __init__(
        self,
        config: RunConfig,
        ex: Executor,
        session: Session,
        options: dict[str, Any],
        inputs: dict[str, str],
        t_start: float,
    ) -> None:
        self.config, self.ex, self.session, self.options = config, ex, session, options
        self.inputs = inputs
        self.t_start = t_start
        self.timings: dict[str, float] = {}
        self.out = Path(config.out_dir)
        self.layout = OutputLayout(self.out)
        self.cache = self.out / ".cache"
        self.prov_path = self.out / "provenance.json"
        self.drive_ids = list(session.drives)
        identity = _identity(session, options)
        session_dict = session.to_dict()
        self.prov = _provenance(config, session, session_dict, identity, inputs)
        self.plan = _plan_drives(session, session_dict, identity, inputs, self.cache, config.force)
        self.results = self.plan.results
        self.people_of = {
            did: sorted({p for p in (d.driver, d.passenger) if p}) for did, d in session.drives.items()
        }
        self.people = sorted({p for ps in self.people_of.values() for p in ps})
        self.failed: dict[str, str] = {}
        self.report_errors: list[str] = []
        self.made: list[Path] = []
        self.written: list[Path] = []
        self.pending: dict[Any, tuple[str, str]] = {}
        self.deferred: list[str] = []  # participants whose reports wait for the exposures and fits
        self.retry: list[str] = []  # drives whose worker died: analysed again, one at a time
        self.retried: set[tuple[str, str]] = set()  # (kind, key) of the tasks run again
        self.report_args: dict[str, tuple[Any, ...]] = {}
        self.run_findings: list[Finding] = []  # findings of this run itself (workers that died)
        self.tables: _Tables | None = None

    # ---- before the first task

    def start(self) -> None:
        """Mark the output set incomplete (the first write), decide whether the reports can be kept,
        and queue the drives to compute."""
        self.prev = _previous_provenance(self.prov_path)
        atomic_write_bytes(self.prov_path, _json_bytes(self.prov))
        self.cache.mkdir(exist_ok=True)
        self.expected = [self.out / "reports" / "group.pdf"] + [
            self.out / "reports" / f"{p}.pdf" for p in self.people
        ]
        self.reports_skipped = self._reports_current()
        self.make_reports = self.config.reports and not self.reports_skipped
        self.timings["start_tasks"] = time.perf_counter() - self.t_start
        self.waiting = {p: {d for d, ps in self.people_of.items() if p in ps} for p in self.people}
        total = len(self.plan.todo) + (len(self.people) + 1 if self.make_reports else 0)
        self.bar = _Progress(self.config.progress, total, len(self.plan.todo), self.t_start)
        self.bar.line(
            f"{len(self.plan.todo)} of {len(self.drive_ids)} drives to analyse"
            + (f", {len(self.people) + 1} reports to write" if self.make_reports else "")
        )
        size = {d: sum(Path(f).stat().st_size for f in self.plan.files_of[d]) for d in self.plan.todo}
        self.queue = drive_order(self.plan.todo, self.people_of, size)

    def _reports_current(self) -> bool:
        """The previous run's reports are complete and from the same inputs: they are kept."""
        prev, out = self.prev, self.out
        return bool(
            self.config.reports
            and not self.config.force
            and not self.plan.todo
            and prev.get("complete") is True
            and prev.get("run_key") == _run_key(self.plan.keys, {})
            and prev.get("reports") == sorted(str(p.relative_to(out)) for p in self.expected)
            and all(p.is_file() for p in self.expected)
        )

    # ---- the task loop

    def run(self) -> None:
        """Submit the drives, take the cached ones as done, and handle every finished task."""
        self._submit_drives()
        drives_left = len(self.plan.todo)
        for did in self.drive_ids:
            if did not in self.plan.todo:
                self._drive_done(did)
        if not drives_left:
            self._all_drives_done()
        while self.pending:
            for fut in self.ex.wait_first(self.pending):
                kind, key = self.pending.pop(fut)
                res = self.ex.result(fut)
                if self.ex.worker_died(res) and (kind, key) not in self.retried:
                    self.retried.add((kind, key))
                    self._retry(kind, key, res)
                    continue
                self.bar.update(kind, key)
                if kind == "drive":
                    self._drive_finished(key, res)
                    drives_left -= 1
                    if not drives_left:
                        self._all_drives_done()
                else:
                    self._report_finished(key, res)
            self._submit_drives()
        self.bar.close()
        self.timings["reports_done"] = time.perf_counter() - self.t_start

    def _submit_drives(self) -> None:
        in_flight = sum(k == "drive" for k, _ in self.pending.values())
        if self.retry:  # after a worker died: the drives it took along run one at a time, so that a
            if not in_flight:  # drive that kills its worker again fails alone
                did = self.retry.pop(0)
                self.pending[self.ex.submit(_analyse_task, self.session, did, self.options)] = ("drive", did)
            return
        while self.queue and in_flight < self.ex.in_flight:
            did = self.queue.pop(0)
            self.pending[self.ex.submit(_analyse_task, self.session, did, self.options)] = ("drive", did)
            in_flight += 1

    def _retry(self, kind: str, key: str, res: BaseException) -> None:
        """A task whose worker died runs once more (a drive: with a ``worker_died`` warning)."""
        why = f"({type(res).__name__}: killed from outside or by the system, e.g. out of memory)"
        if kind == "report":
            self._submit_report(key, *self.report_args[key])
            return
        self.retry.append(key)
        msg = f"the worker process analysing the drive died {why}; the drive was analysed again"
        self.run_findings.append(Code.WORKER_DIED.finding(msg, drive=key))

    def _drive_finished(self, did: str, res: Any) -> None:
        if self.ex.worker_died(res):
            self.failed[did] = (
                "the worker process analysing the drive died twice (killed from outside or by the system, "
                "e.g. out of memory: try fewer --jobs or more memory); it was retried once"
            )
        elif isinstance(res, BaseException):
            self.failed[did] = f"{type(res).__name__}: {res}"
        else:
            changed = _changed_inputs(self.plan.files_of[did], self.inputs)
            if changed:
                from msdata.pipeline import with_finding

                for name, (before, after) in changed.items():
                    res = with_finding(res, _input_changed(did, name, before, after))
                self.prov.setdefault("inputs_changed_during_run", {}).update(
                    {name: after for name, (_b, after) in changed.items()}
                )
            else:  # nothing is cached from a file that changed while it was read
                _write_cache(self.cache, did, self.plan.keys[did], res)
            self.results[did] = res
        self._drive_done(did)

    def _report_finished(self, key: str, res: Any) -> None:
        if isinstance(res, OutputWriteError):
            raise res  # a report could not be written: the set stays incomplete (exit 3)
        if self.ex.worker_died(res):
            self.report_errors.append(f"report {key}: its worker process died twice (retried once)")
        elif isinstance(res, BaseException):
            self.report_errors.append(f"report {key}: {type(res).__name__}: {res}")
        else:
            self.made += [Path(p) for p in res]

    def _drive_done(self, did: str) -> None:
        if did in self.results:
            self._write_signals(did)
        for pid in self.people_of[did]:
            self.waiting[pid].discard(did)
            if not self.waiting[pid]:
                self._participant_ready(pid)

    def _participant_ready(self, pid: str) -> None:
        if not self.make_reports:
            return
        if self.tables is None:  # the report needs the exposures (and the personal models)
            self.deferred.append(pid)
            return
        outputs = _participant_outputs(
            pid,
            self.out,
            self.drive_ids,
            self.people_of,
            self.results,
            self.failed,
            self.prov,
            self.session.root,
            self.tables.misc,
            self.tables.exposures,
        )
        self._submit_report(pid, "participant", str(self.out), pid, outputs)

    # ---- after the last drive

    def _all_drives_done(self) -> None:
        self.timings["drives_done"] = time.perf_counter() - self.t_start
        self.bar.line("all drives done: exposures, personal models and statistics")
        tables = self._gather()
        self._write_tables(tables)
        self.bar.line("tables written")
        self.prov.update(
            {
                "drive_keys": self.plan.keys,
                "run_key": _run_key(self.plan.keys, self.failed),
                "computed": self.plan.todo,
                "failed": self.failed,
            }
        )
        if self.reports_skipped:
            self.prov["reports"] = self.prev.get("reports")
        atomic_write_bytes(self.prov_path, _json_bytes(self.prov))
        self.written.append(self.prov_path)
        self.tables = tables
        for pid in self.deferred:
            self._participant_ready(pid)
        if self.make_reports:
            self._submit_group_report(tables)
        self.timings["tables_written"] = time.perf_counter() - self.t_start

    def _gather(self) -> _Tables:
        """The session's tables from the drives' results, the personal models and the statistics."""
        rows = []
        for did in self.drive_ids:
            if did in self.failed:
                rows.append(_failed_row(did, self.failed[did]))
            else:
                rows.extend(_findings_rows(self.results[did].findings, drive=did))
        ok = [self.results[d] for d in self.drive_ids if d not in self.failed]
        metrics = _concat([r.metrics for r in ok], ["condition", "drive", "run", "role"])
        drives = _concat([r.drives for r in ok], ["condition", "drive", "role"])
        rows.extend(_findings_rows([*self.plan.rejected, *self.run_findings]))
        exposures = _exposures(self.session, {r.drive: r for r in ok}, self.options)
        rows.extend(_findings_rows(exposures.findings))
        misc = _misc_outputs(self.session, ok, self.cache, _run_key(self.plan.keys, self.failed))
        rows.extend(_findings_rows(misc.findings))
        stats, stat_findings = _statistics(metrics, exposures.table, self.session, self.options, misc.fits)
        rows.extend(_findings_rows(stat_findings))
        return _Tables(
            metrics=metrics,
            drives=drives,
            exposures=exposures,
            alignment=_concat([r.alignment for r in ok], []),
            stats=stats,
            findings=_findings_table(rows, self.session.root),
            misc=misc,
        )

    def _write_tables(self, t: _Tables) -> None:
        self._write_table(t.metrics, "metrics")
        self._write_table(t.drives, "drives")
        self._write_table(t.exposures.table, "exposures")
        for eid, sig in sorted(t.exposures.signals.items()):
            path = self.layout.exposure_signals(eid)
            with atomic_path(path) as tmp:
                sig.to_parquet(tmp, index=False)
            self.written.append(path)
        if t.misc.ratings is not None:
            self._write_table(t.misc.ratings, "ratings")
        if t.misc.fits is not None and t.misc.courses is not None:
            self._write_table(t.misc.fits, "misc_fits")
            with atomic_path(self.layout.misc_courses) as tmp:
                t.misc.courses.to_parquet(tmp, index=False)
            self.written.append(self.layout.misc_courses)
        self._write_table(t.findings, "findings", parquet=False)
        self._write_table(t.alignment, "alignment", parquet=False)
        self._write_table(t.stats, "stats")
        text = "\n".join(
            f"{r['family']} | {r['metric']} | {r['condition']} | {r['x_label']} vs {r['y_label']}: "
            f"{r['text']}"
            for r in t.stats.to_dict("records")
        )
        scale = human_data_lines(self.options.get("params") or self.session.analysis.params) if text else []
        atomic_write_text(self.layout.stats_text, "\n".join([text or "no statistics", *scale]) + "\n")
        self.written.append(self.layout.stats_text)

    def _write_table(self, df: pd.DataFrame, stem: str, parquet: bool = True) -> None:
        self.written.extend(write_table_files(self.layout, df, stem, parquet=parquet))

    def _write_signals(self, did: str) -> None:
        res = self.results[did]
        files = [(self.layout.run_signals(did, n, role), sig) for (n, role), sig in res.signals.items()]
        files += [(self.layout.drive_signals(did, role), sig) for role, sig in res.drive_signals.items()]
        for path, sig in sorted(files, key=lambda x: str(x[0])):
            with atomic_path(path) as tmp:
                sig.to_parquet(tmp, index=False)
            self.written.append(path)

    def _submit_group_report(self, t: _Tables) -> None:
        from msdata.report import Outputs

        group = Outputs(
            out_dir=self.out,
            metrics=t.metrics,
            stats=t.stats,
            findings=t.findings,
            alignment=t.alignment,
            provenance=self.prov,
            drives=t.drives,
            ratings=t.misc.ratings,
            misc_fits=t.misc.fits,
            exposures=t.exposures.table,
        )
        self._submit_report("group", "group", str(self.out), None, group)

    def _submit_report(self, key: str, *args: Any) -> None:
        self.report_args[key] = args
        self.pending[self.ex.submit(_report_task, *args)] = ("report", key)

    # ---- the end

    def finish(self) -> RunOutcome:
        """Record report failures as critical findings, write the provenance last (the set is
        complete) and describe the run."""
        assert self.tables is not None  # the last drive was done
        t = self.tables
        if self.report_errors:
            old = [{str(k): v for k, v in r.items()} for r in t.findings.to_dict("records")]
            rows = _findings_rows(Code.REPORT_FAILED.finding(m, source="reports") for m in self.report_errors)
            t.findings = _findings_table([*old, *rows], self.session.root)
            self._write_table(t.findings, "findings", parquet=False)
        elif self.make_reports:
            self.prov["reports"] = sorted(str(p.relative_to(self.out)) for p in self.made)
        self.prov["complete"] = True
        atomic_write_bytes(self.prov_path, _json_bytes(self.prov))
        if self.make_reports:
            self.written += sorted(self.made)
        elif self.reports_skipped:
            self.written += self.expected
        return RunOutcome(
            out_dir=self.out,
            metrics=t.metrics,
            stats=t.stats,
            findings=t.findings,
            drives=t.drives,
            written=self.written,
            computed=[d for d in self.plan.todo if d not in self.failed],
            cached=[d for d in self.drive_ids if d not in self.plan.todo],
            failed=self.failed,
            reports_skipped=self.reports_skipped,
            seconds=time.perf_counter() - self.t_start,
            timings={**self.timings, "end": time.perf_counter() - self.t_start},
            ratings=t.misc.ratings,
            misc_fits=t.misc.fits,
            exposures=t.exposures.table,
        )


def _run_session(
    config: RunConfig,
    ex: Executor,
    session: Session,
    options: dict[str, Any],
    inputs: dict[str, str],
    t_start: float,
) -> RunOutcome:
    """The run inside the locked output folder: plan, tasks, tables, provenance (:class:`_SessionRun`)."""
    run = _SessionRun(config, ex, session, options, inputs, t_start)
    run.start()
    run.run()
    return run.finish()


def drive_order(todo: Sequence[str], people_of: dict[str, list[str]], size: dict[str, int]) -> list[str]:
    """The order drives are submitted in: participant by participant (each one's remaining drives,
    largest first), so that participants' reports become ready one after another."""
    left = list(todo)
    order: list[str] = []
    for person in sorted({p for d in todo for p in people_of.get(d, [])}):
        mine = sorted((d for d in left if person in people_of.get(d, [])), key=lambda d: (-size[d], d))
        order += mine
        left = [d for d in left if d not in mine]
    return order + sorted(left, key=lambda d: (-size[d], d))


def _preload_statistics() -> None:
    """Import the statistics while the workers analyse the drives."""
    with contextlib.suppress(ImportError):
        import msdata.stats  # noqa: F401


def _run_key(keys: dict[str, str], failed: dict[str, str]) -> str:
    blob = json.dumps({"drives": keys, "failed": sorted(failed)}, sort_keys=True).encode()
    return hashlib.sha256(blob).hexdigest()[:20]


def _changed_inputs(files: Iterable[str], hashes: dict[str, str]) -> dict[str, tuple[str, str]]:
    """The drive's input files whose SHA-256 now differs from the one taken under the lock at the
    start: name → (before, now). A file that changed while it was read may have given either version's
    numbers (or a mix)."""
    changed = {}
    for f in files:
        before = hashes.get(str(f))
        try:
            now = sha256_file(Path(f))
        except OSError:
            now = "unreadable"
        if before is not None and now != before:
            changed[str(f)] = (before, now)
    return changed


def _input_changed(did: str, name: str, before: str, now: str) -> Finding:
    msg = (
        f"{name} changed while the drive was analysed (SHA-256 {before[:12]}… at the start, {now[:12]}… "
        "after): its numbers may come from either version, so they are marked unsound and not cached; "
        "run again once the file stays as it is"
    )
    return Code.INPUT_CHANGED.finding(msg, drive=did, source=name)


def _failed_row(did: str, message: str) -> dict[str, Any]:
    return Code.DRIVE_FAILED.finding(message, drive=did).to_dict()


def statistics_choices(session: Session) -> dict[str, Any]:
    """What the statistics use (recorded in the provenance; the options of
    :func:`msdata.stats.session_comparisons`): the manifest's ``msi_quantity`` and resolved
    ``head_roll_rms``; driver and passenger paired as ``[analysis] role_pairing`` says (by participant,
    the paper's design, by default); rows of a drive with a critical finding left out unless
    ``stats_unsound = "include"`` (each test names the pairs it dropped); Holm's correction within each
    family of tests."""
    a = session.analysis
    return {
        "msi_quantity": a.msi_quantity,
        "head_roll_rms": session.head_roll_rms,
        "pairing": a.role_pairing,
        "include_unsound": a.stats_unsound == "include",
        "holm": True,
    }


def _concat(parts: list[pd.DataFrame], order: list[str]) -> pd.DataFrame:
    import pandas as pd

    parts = [p for p in parts if len(p)]
    df = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()
    return df.sort_values(order, kind="stable", ignore_index=True) if len(df) and order else df


@dataclass
class _Misc:
    """The session's ratings and personal MISC models, as written (``None``: the session has none)."""

    ratings: pd.DataFrame | None = None
    fits: pd.DataFrame | None = None
    courses: pd.DataFrame | None = None
    findings: list[Finding] = field(default_factory=list)


_MISC_TABLES = ("ratings", "fits", "courses")


def _misc_outputs(session: Session, results: list[DriveResult], cache: Path, key: str) -> _Misc:
    """The ratings table of the session and, with ``[analysis] fit_misc``, its personal models
    (:func:`msdata.pipeline.fit_personal_models`), cached like the drives (``misc-<key>.zip``, keyed by
    the drives' keys; an entry that does not verify is refitted, with its info finding)."""
    from msdata import __version__
    from msdata.cache import encode_frames, load_entry, save_entry

    if not session.analysis.fit_misc:
        parts = [r.ratings for r in results if len(r.ratings)]
        return _Misc(ratings=_concat(parts, []) if parts else None)
    path = cache / f"misc-{key}.zip"
    entry, why = load_entry(path, "misc", key, session.name, __version__)
    if entry is not None:
        with contextlib.suppress(KeyError, TypeError, ValueError):
            tables = {k: entry.tables.get(k) for k in _MISC_TABLES}
            found = [Finding(**f) for f in entry.values["findings"]]
            if set(entry.values["absent"]) == {k for k, v in tables.items() if v is None}:
                return _Misc(**tables, findings=found)
    from msdata.pipeline import fit_personal_models

    pm = fit_personal_models(session, results)
    misc = _Misc(
        ratings=pm.ratings if len(pm.ratings) else None,
        fits=pm.table,
        courses=pm.courses,
        findings=list(pm.findings) + ([why] if why is not None else []),
    )
    frames = {"ratings": misc.ratings, "fits": misc.fits, "courses": misc.courses}
    save_entry(path, "misc", key, session.name, __version__, encode_frames(frames, list(pm.findings)))
    return misc


def _exposures(session: Session, results: dict[str, DriveResult], options: dict[str, Any]) -> ExposureResult:
    """Every exposure of the session from the drives analysed (:func:`msdata.pipeline.analyse_exposures`)."""
    from msdata.pipeline import analyse_exposures, resolve_options

    return analyse_exposures(session, results, resolve_options(session, **options))


def _statistics(
    metrics: pd.DataFrame,
    exposures: pd.DataFrame | None,
    session: Session,
    options: dict[str, Any],
    misc_fits: pd.DataFrame | None = None,
) -> tuple[pd.DataFrame, list[Finding]]:
    """The session's comparisons (:func:`statistics_choices`) from the metrics and the exposures table;
    comparisons that cannot run are findings, not failures, and so is an exposures table the statistics
    cannot use (two rows for one participant × condition × role: a critical ``statistics_failed``)."""
    import pandas as pd

    from msdata import stats
    from msdata.errors import DataQualityError

    if not len(metrics):
        return pd.DataFrame(), [Code.NO_RUNS.finding("no run could be analysed", source="statistics")]
    try:
        return stats.session_comparisons(
            metrics,
            exposures,
            params=options.get("params"),
            misc_fits=misc_fits,
            **statistics_choices(session),
        )
    except DataQualityError as err:
        return pd.DataFrame(), [Code.STATISTICS_FAILED.finding(str(err), source="statistics")]


def write_table_files(
    layout: OutputLayout, df: pd.DataFrame, stem: str, *, parquet: bool = True
) -> list[Path]:
    """``<stem>.csv`` (floats written with their shortest round-trip representation, so that reading the
    CSV back gives the same float64 numbers) and ``<stem>.parquet``, atomically; returns the paths."""
    paths = [layout.table(stem)]
    with atomic_path(paths[0]) as tmp:
        df.to_csv(tmp, index=False)
    if parquet:
        paths.append(layout.table(stem, ".parquet"))
        with atomic_path(paths[1]) as tmp:
            df.to_parquet(tmp, index=False)
    return paths


def _participant_outputs(
    pid: str,
    out: Path,
    drive_ids: list[str],
    people_of: dict[str, list[str]],
    results: dict[str, Any],
    failed: dict[str, str],
    prov: dict[str, Any],
    root: Path,
    misc: _Misc | None = None,
    exposures: ExposureResult | None = None,
) -> Any:
    """In memory, what one participant's report needs (the same as the files ``msdata report``
    reads, restricted to their drives)."""
    import pandas as pd

    from msdata.report import Outputs

    mine = [d for d in drive_ids if pid in people_of[d]]
    rows: list[dict[str, Any]] = []
    signals: dict[tuple[str, int, str], pd.DataFrame] = {}
    drive_signals: dict[tuple[str, str], pd.DataFrame] = {}
    ok = []
    for did in mine:
        if did in failed:
            rows.append(_failed_row(did, failed[did]))
            continue
        res = results[did]
        ok.append(res)
        rows.extend(_findings_rows(res.findings, drive=did))
        signals.update({(did, int(run_no), role): sig for (run_no, role), sig in res.signals.items()})
        drive_signals.update({(did, role): sig for role, sig in res.drive_signals.items()})
    return Outputs(
        out_dir=out,
        metrics=_concat([r.metrics for r in ok], ["condition", "drive", "run", "role"]),
        stats=pd.DataFrame(),
        findings=_findings_table(rows, root),
        alignment=pd.DataFrame(),
        provenance=prov,
        signals_data=signals,
        drives=_concat([r.drives for r in ok], ["condition", "drive", "role"]),
        drive_signals_data=drive_signals,
        ratings=_mine(misc.ratings if misc else None, pid),
        misc_fits=_mine(misc.fits if misc else None, pid),
        misc_courses=_mine(misc.courses if misc else None, pid),
        exposures=_mine(exposures.table if exposures else None, pid),
        exposure_signals_data=_exposure_signals_of(exposures, pid),
    )


def _exposure_signals_of(exposures: ExposureResult | None, pid: str) -> dict[str, pd.DataFrame] | None:
    """The signals of the participant's exposures (``None`` without exposures)."""
    if exposures is None:
        return None
    mine = set(exposures.table.loc[exposures.table["participant"] == pid, "exposure"])
    return {e: s for e, s in exposures.signals.items() if e in mine}


def _mine(table: pd.DataFrame | None, pid: str) -> pd.DataFrame | None:
    """The participant's rows of a table (``None`` stays ``None``)."""
    if table is None or "participant" not in table:
        return table
    return table[table["participant"] == pid].reset_index(drop=True)


def write_reports(
    out_dir: Path,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    participants: Sequence[str] | None = None,
    executor: Executor | None = None,
    progress: ProgressMode = "off",
) -> list[Path]:
    """(Re)generate the PDF reports from the outputs already in ``out_dir`` (one task per report,
    on ``executor`` or a new one made from ``jobs`` / ``scheduler``), showing ``progress``."""

    from msdata.outdir import OutputLock, refuse_escaping_links

    check_complete(Path(out_dir))
    with OutputLock(Path(out_dir)):
        check_complete(Path(out_dir))  # a run may have started in between
        refuse_escaping_links(Path(out_dir))
        metrics = _read_metrics(Path(out_dir) / "metrics.parquet")
        return _write_reports(metrics, out_dir, jobs, scheduler, participants, executor, progress)


def _read_metrics(path: Path) -> pd.DataFrame:
    """``metrics.parquet`` of an output set; a damaged file is a :class:`ParameterError` naming it."""
    import pandas as pd

    try:
        return pd.read_parquet(path)
    except (OSError, ValueError) as err:  # pyarrow: ArrowInvalid (a ValueError), ArrowIOError (OSError)
        raise ParameterError(
            describe(
                "cannot read the output table",
                file=path,
                expected="the Parquet file an msdata run wrote",
                found=f"{type(err).__name__}: {str(err)[:200]}",
                fix="run `msdata run SESSION --out DIR` again to rewrite the outputs",
            )
        ) from err


def check_complete(out_dir: Path) -> None:
    """Raise :class:`ParameterError` unless ``out_dir`` holds a complete output set (a run wrote it to
    the end: ``provenance.json`` with ``"complete": true``, written last, and ``metrics.parquet``)."""
    fix = "run `msdata run SESSION --out DIR` (again) to complete it"
    prov_path = Path(out_dir) / "provenance.json"
    if not (Path(out_dir) / "metrics.parquet").is_file() or not prov_path.is_file():
        missing = [n for n in ("metrics.parquet", "provenance.json") if not (Path(out_dir) / n).is_file()]
        raise ParameterError(
            describe(
                "no complete analysis outputs to report on",
                file=out_dir,
                field=", ".join(missing),
                expected="the outputs of `msdata run`",
                found="missing",
                fix=fix,
            )
        )
    try:
        complete = json.loads(prov_path.read_text(encoding="utf-8")).get("complete")
    except (OSError, ValueError, AttributeError):
        complete = None
    if complete is not True:
        raise ParameterError(
            describe(
                "the output set is incomplete",
                file=prov_path,
                field="complete",
                expected="true (the run that wrote these outputs finished)",
                found=f"{json.dumps(complete)}: the last run stopped before it finished (interrupted, "
                "killed, or a write failed), so the tables may not belong together",
                fix=fix,
            )
        )


def _write_reports(
    metrics: pd.DataFrame,
    out_dir: Path,
    jobs: int,
    scheduler: str | None,
    participants: Sequence[str] | None,
    executor: Executor | None,
    progress: ProgressMode = "off",
) -> list[Path]:
    if participants:
        people = list(participants)
    else:
        people = sorted(metrics["participant"].dropna().unique()) if "participant" in metrics else []
    # the group report (the longest) first
    tasks = [("group", str(out_dir), None)] + [("participant", str(out_dir), p) for p in people]
    paths: list[Path] = []
    errors: list[str] = []
    bar = _Progress(progress, len(tasks), 0, time.perf_counter())
    with contextlib.ExitStack() as stack:
        stack.callback(bar.close)
        ex = executor if executor is not None else stack.enter_context(Executor(jobs, scheduler))
        for i, res in ex.map(_report_task, tasks):
            bar.update("report", tasks[i][2] or "group")
            if isinstance(res, OutputWriteError):
                raise res
            if isinstance(res, BaseException):
                errors.append(f"{tasks[i][0]} {tasks[i][2] or ''}: {type(res).__name__}: {res}")
            else:
                paths += [Path(p) for p in res]
    if errors:
        raise ParameterError("report generation failed:\n" + "\n".join(errors))
    return sorted(paths)


def summary_text(outcome: RunOutcome) -> str:
    """The end-of-run summary: means by condition and role (over participants: one value per participant
    × condition × role, the statistics' unit), the statistics, counts and paths."""
    lines = [
        f"msdata run: {len(outcome.computed)} drives computed, {len(outcome.cached)} reused "
        f"from cache, {len(outcome.failed)} failed"
        + (", reports unchanged" if outcome.reports_skipped else "")
        + f", {outcome.seconds:.1f} s"
    ]
    lines += _summary_metrics(outcome.metrics)
    lines += _summary_msi(outcome)
    lines += _summary_stats(outcome.stats)
    lines += _summary_fits(outcome.misc_fits)
    lines += _summary_findings(outcome.findings)
    for did, msg in outcome.failed.items():
        lines.append(f"  FAILED {did}: {msg}")
    lines.append("")
    lines.append(f"outputs in {outcome.out_dir}")
    return "\n".join(lines)


def _number(v: float) -> str:
    """A table number of the summary: three significant digits."""
    return f"{v:.3g}"


def _summary_metrics(m: pd.DataFrame) -> list[str]:
    """The head-roll and a_y means per condition × role over the participants, each participant's value
    the mean over their runs (nothing without runs)."""
    if not len(m):
        return []
    shown = (RMS_HEAD_ROLL_DEG, RMS_HEAD_ROLL_DEMEANED_DEG, CORR_LAT_ACC_HEAD_ROLL, RMS_LAT_ACC_M_S2)
    cols = [c for c in shown if c in m.columns]
    title = "means over participants, each the mean over their runs (roll > 0 right side down; a_y > 0 left):"
    return _means(m, cols, title)


def _summary_msi(outcome: RunOutcome) -> list[str]:
    """The means of the statistics' MSI quantity per condition × role and set, over the exposures
    (participant × condition × role): the exposure or slalom MSI from the exposures table (when the run
    has one), the run MSI as each participant's mean over their runs."""
    from msdata.schema import EXPOSURE_MSI, STATISTIC_MSI, parse_msi_column

    exposures = getattr(outcome, "exposures", None)
    quantity = _stats_msi(outcome.stats) or STATISTIC_MSI[0]
    table = exposures if quantity in EXPOSURE_MSI else outcome.metrics
    if table is None or not len(table):
        return []
    cols = [c for c in table.columns if (parsed := parse_msi_column(str(c))) and parsed[0] == quantity]
    if not cols:
        return []
    unit = "each one exposure" if quantity in EXPOSURE_MSI else "each the mean over their runs"
    title = f"MSI {quantity.replace('_', ' ')} [%], means over participants ({unit}):"
    sets = [parse_msi_column(str(c)) for c in cols]
    return _means(table, cols, title) + human_data_lines([s[1] for s in sets if s is not None])


def human_data_lines(sets: Sequence[str]) -> list[str]:
    """The absolute scale of each MSI set, for every text that shows its MSI: its error against the
    McCauley 1976 2-h incidence grid (:func:`msdata.svc.validation.human_data_error_text`)."""
    from msdata.svc.validation import human_data_error_text

    if not sets:
        return []
    return [
        "the sets against human data (compare MSI between people and conditions, not as incidences):",
        *(f"  {human_data_error_text(p)}" for p in dict.fromkeys(sets)),
    ]


def _stats_msi(s: pd.DataFrame) -> str | None:
    """The MSI quantity the statistics table compared (from its MSI rows' ``metric``), if any."""
    from msdata.schema import MSI_BY_ROLE, MSI_COLUMNS, parse_msi_column

    if not len(s) or "metric" not in s:
        return None
    stems = {stem: q for q, stem in MSI_COLUMNS.items()}
    for family, metric in zip(s["family"], s["metric"], strict=True):
        parsed = parse_msi_column(str(metric))
        if family == MSI_BY_ROLE and parsed:
            return parsed[0]
        if str(metric) in stems:
            return stems[str(metric)]
    return None


def _means(df: pd.DataFrame, cols: list[str], title: str) -> list[str]:
    """``title`` and the means of ``cols`` per condition × role over the participants' cells
    (:func:`msdata.stats.cell_means`: sound cells, as the statistics), with how many."""
    from msdata.stats import cell_means

    table = cell_means(df, cols).reset_index()
    left_out = int(table.pop("unsound").sum())
    table = table.rename(columns={"cells": "participants"})
    text = table.to_string(index=False, float_format=_number, na_rep="-")
    note = f"  ({left_out} participant × condition × role cells from drives with a critical finding left out)"
    return ["", title, text, *([note] if left_out else [])]


def _summary_stats(s: pd.DataFrame) -> list[str]:
    """One line per comparison of the statistics table, in columns as wide as their longest entry (a
    line saying there is none without comparisons)."""
    lines = [
        "",
        "Wilcoxon signed-rank (paper convention; z > 0: the first-named group tends to be higher; "
        "exact p beside the normal p; Holm within each family):",
    ]
    if not len(s):
        return [*lines, "  no comparison could be computed (the findings say why)"]
    cols = ["family", "metric", "condition"]
    cells = [[str(v) for v in s[c]] for c in cols]
    cells.append([f"{x} vs {y}" for x, y in zip(s["x_label"], s["y_label"], strict=True)])
    widths = [max(len(h), *(len(v) for v in col)) for h, col in zip([*cols, "x vs y"], cells, strict=True)]
    head = "  ".join(h.ljust(w) for h, w in zip([*cols, "x vs y"], widths, strict=True))
    lines.append(f"  {head}  result")
    for k, text in enumerate(s["text"]):
        row = "  ".join(col[k].ljust(w) for col, w in zip(cells, widths, strict=True))
        lines.append(f"  {row}  {text}")
    return lines


def _summary_fits(fits: pd.DataFrame | None) -> list[str]:
    """The personal MISC models' parameters and RMSEs (nothing without a fit)."""
    if fits is None or not len(fits):
        return []
    shown = [c for c in ("b_m_s2", "K", "beta1_s", "beta2_s", RMSE_MISC, LOO_RMSE_MISC) if c in fits]
    table = fits.set_index(["participant", "role"])[shown]
    return [
        "",
        "personal MISC models (fitted to the ratings; RMSE and leave-one-drive-out RMSE, MISC points):",
        table.to_string(float_format=_number),
    ]


def _summary_findings(f: pd.DataFrame) -> list[str]:
    """The findings per severity and every critical one (nothing without findings)."""
    if not len(f):
        return []
    counts = f["severity"].value_counts()
    tally = ", ".join(f"{counts.get(k, 0)} {k}" for k in ("critical", "error", "warning", "info"))
    lines = ["", f"findings: {tally}"]
    for r in f[f["severity"] == "critical"].itertuples():
        where = next((x for x in (r.drive, r.source) if isinstance(x, str) and x), "session")
        lines.append(f"  CRITICAL {where}: {r.message}")
    return lines
