"""``msdata report``: the PDF reports regenerated from a complete output folder."""

from __future__ import annotations

import contextlib
import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from msdata.errors import OutputWriteError, ParameterError, describe
from msdata.runner._executor import Executor, _Progress, _report_task, temporaries_cleaned_on_interrupt
from msdata.runner._plan import ProgressMode

if TYPE_CHECKING:
    import pandas as pd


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
        stack.enter_context(temporaries_cleaned_on_interrupt(Path(out_dir)))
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
