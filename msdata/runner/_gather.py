"""The gather step: the session's tables from the drives' results (exposures, personal models,
statistics, findings) and their files."""

from __future__ import annotations

import contextlib
import hashlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from msdata.errors import Finding
from msdata.fileio import atomic_path, atomic_write_bytes
from msdata.findings import Code
from msdata.runner._encode import SignalKey, encode_frame, signal_frames, signal_path
from msdata.runner._follow import Followups
from msdata.runner._plan import RunPlan, _prune, _run_key, statistics_choices
from msdata.schema import (
    FINDING_COLUMNS,
    OutputLayout,
)

if TYPE_CHECKING:
    import pandas as pd

    from msdata.pipeline import DriveOptions, DriveResult, ExposureResult, PersonalModels
    from msdata.session import Session


@dataclass
class RunOutcome:
    """What a run did: tables, where it wrote them, and how it went."""

    out_dir: Path
    metrics: pd.DataFrame
    stats: pd.DataFrame
    findings: pd.DataFrame
    drives: pd.DataFrame
    written: list[Path] = field(default_factory=list)  # every file this run wrote, once each, in order
    computed: list[str] = field(default_factory=list)
    cached: list[str] = field(default_factory=list)
    failed: dict[str, str] = field(default_factory=dict)
    reports_skipped: bool = False
    seconds: float = 0.0
    timings: dict[str, float] = field(default_factory=dict)  # seconds since the start, per stage
    took_over: str | None = None  # the holder of a stale lock this run took over
    unchanged: bool = False  # nothing changed since the last complete run: its outputs were kept
    ratings: pd.DataFrame | None = None
    misc_fits: pd.DataFrame | None = None
    exposures: pd.DataFrame | None = None

    @property
    def critical(self) -> bool:
        """True when any run had a critical finding (exit code 1)."""
        return bool(self.failed) or bool(
            len(self.findings) and (self.findings["severity"] == "critical").any()
        )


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


def _failed_row(did: str, message: str) -> dict[str, Any]:
    return Code.DRIVE_FAILED.finding(message, drive=did).to_dict()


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


def _misc_outputs(
    session: Session,
    results: list[DriveResult],
    cache: Path,
    key: str,
    force: bool = False,
    follow: Followups | None = None,
) -> _Misc:
    """The ratings table of the session and, with ``[analysis] fit_misc``, its personal models
    (:func:`msdata.pipeline.fit_personal_models`), cached like the drives (``misc-<key>.zip``, keyed by
    the drives' keys; an entry that does not verify is refitted, with its info finding; ``force``
    refits; entries under other keys are deleted, as the drives' are)."""
    from msdata import __version__
    from msdata.cache import encode_frames, load_entry, save_entry

    if not session.analysis.fit_misc:
        parts = [r.ratings for r in results if len(r.ratings)]
        return _Misc(ratings=_concat(parts, []) if parts else None)
    path = cache / f"misc-{key}.zip"
    entry, why = (None, None) if force else load_entry(path, "misc", key, session.name, __version__)
    if entry is not None:
        with contextlib.suppress(KeyError, TypeError, ValueError):
            tables = {k: entry.tables.get(k) for k in _MISC_TABLES}
            found = [Finding(**f) for f in entry.values["findings"]]
            if set(entry.values["absent"]) == {k for k, v in tables.items() if v is None}:
                return _Misc(**tables, findings=found)
    pm = _personal_models(session, results, follow)
    misc = _Misc(
        ratings=pm.ratings if len(pm.ratings) else None,
        fits=pm.table,
        courses=pm.courses,
        findings=list(pm.findings) + ([why] if why is not None else []),
    )
    frames = {"ratings": misc.ratings, "fits": misc.fits, "courses": misc.courses}
    save_entry(path, "misc", key, session.name, __version__, encode_frames(frames, list(pm.findings)))
    _prune(cache, "misc", path)
    return misc


def _exposures(
    session: Session, results: dict[str, DriveResult], options: DriveOptions, follow: Followups | None = None
) -> ExposureResult:
    """Every exposure of the session from the drives analysed (as
    :func:`msdata.pipeline.analyse_exposures`), those computed as follow-ups taken from ``follow``."""
    from msdata.pipeline.exposures import assemble_exposures, exposure_cell, exposure_cells, exposure_order

    cells = exposure_cells(session)
    done = follow.exposures if follow is not None else {}
    parts = [
        done[k][0] if k in done else exposure_cell(session, k, cells[k], results, options)
        for k in exposure_order(cells)
    ]
    return assemble_exposures(parts, options)


def _personal_models(
    session: Session, results: list[DriveResult], follow: Followups | None
) -> PersonalModels:
    """The personal models (as :func:`msdata.pipeline.fit_personal_models`), those fitted as follow-ups
    to the same drives taken from ``follow``."""
    from msdata.pipeline.personal import assemble_personal_models, fit_group, personal_groups, personal_start

    groups = personal_groups(session, results)
    start = personal_start(session)
    done = []
    for g in groups:
        got = follow.model(g, results) if follow is not None else None
        done.append(got if got is not None else fit_group(session, results, g, start))
    return assemble_personal_models(session, results, groups, done)


def _fits_wanted(plan: RunPlan) -> bool:
    """Whether the personal models are to be fitted as follow-ups: ``[analysis] fit_misc``, and no
    cache entry of them that would be used if no drive fails (``--force``: never used)."""
    from msdata import __version__
    from msdata.cache import load_entry

    if not plan.session.analysis.fit_misc:
        return False
    if plan.config.force:
        return True
    key = _run_key(plan.drives.keys, {})
    entry, _ = load_entry(plan.cache / f"misc-{key}.zip", "misc", key, plan.session.name, __version__)
    return entry is None


def _statistics(
    metrics: pd.DataFrame,
    exposures: pd.DataFrame | None,
    session: Session,
    params: Sequence[str] | None,
    misc_fits: pd.DataFrame | None = None,
) -> tuple[pd.DataFrame, list[Finding]]:
    """The session's comparisons (:func:`statistics_choices`) of the MSI sets ``params`` (``None``: every
    set the metrics have) from the metrics and the exposures table;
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
            params=params,
            misc_fits=misc_fits,
            **statistics_choices(session),
        )
    except DataQualityError as err:
        return pd.DataFrame(), [Code.STATISTICS_FAILED.finding(str(err), source="statistics")]


def write_table_files(
    layout: OutputLayout, df: pd.DataFrame, stem: str, *, parquet: bool = True
) -> dict[Path, str]:
    """``<stem>.csv`` (floats written with their shortest round-trip representation, so that reading the
    CSV back gives the same float64 numbers) and ``<stem>.parquet``, atomically; returns the paths, each
    with the SHA-256 of the bytes written."""
    out = _write_bytes(layout.table(stem), df.to_csv(index=False).encode("utf-8"))
    if parquet:
        out |= _write_parquet(layout.table(stem, ".parquet"), df)
    return out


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


@dataclass
class DriveOutcomes:
    """What the drive tasks gave, declared in one place: filled while the tasks finish
    (:func:`msdata.runner._run.execute_drives`) and read by :func:`gather_models` and the end of the run."""

    results: dict[str, DriveResult]  # the cached drives' results first, then the computed ones
    failed: dict[str, str] = field(default_factory=dict)  # drive → why it failed
    run_findings: list[Finding] = field(default_factory=list)  # of the run itself (workers that died)
    written: list[Path] = field(default_factory=list)  # the files written so far
    sha256: dict[Path, str] = field(default_factory=dict)  # each file's SHA-256, of the bytes last written
    follow: Followups | None = None  # the follow-ups' results (exposures, personal models) so far

    def wrote(self, files: Mapping[Path, str]) -> None:
        """Files just written (path → SHA-256 of their bytes, as the writers here return them)."""
        self.written += list(files)
        self.sha256.update(files)


@dataclass
class Gathered:
    """The session's tables before the statistics (:func:`gather_models`): what the participant reports
    need (the exposures and the personal models), so that they can be drawn while this process computes
    the statistics and writes the tables (:func:`gather_statistics`)."""

    rows: list[dict[str, Any]]  # the findings' rows so far
    ok: list[DriveResult]  # the results of the drives that did not fail, in the manifest's order
    metrics: pd.DataFrame
    drives: pd.DataFrame
    exposures: ExposureResult
    misc: _Misc


def gather_models(plan: RunPlan, done: DriveOutcomes) -> Gathered:
    """The per-run and per-drive tables, the exposures and the personal models from the drives'
    results (the follow-ups' where they match), with the findings of each."""
    rows = []
    for did in plan.drive_ids:
        if did in done.failed:
            rows.append(_failed_row(did, done.failed[did]))
        else:
            rows.extend(_findings_rows(done.results[did].findings, drive=did))
    ok = [done.results[d] for d in plan.drive_ids if d not in done.failed]
    metrics = _concat([r.metrics for r in ok], ["condition", "drive", "run", "role"])
    drives = _concat([r.drives for r in ok], ["condition", "drive", "role"])
    rows.extend(_findings_rows([*plan.drives.rejected, *done.run_findings]))
    exposures = _exposures(plan.session, {r.drive: r for r in ok}, plan.options, done.follow)
    rows.extend(_findings_rows(exposures.findings))
    key = _run_key(plan.drives.keys, done.failed)
    misc = _misc_outputs(plan.session, ok, plan.cache, key, plan.config.force, done.follow)
    rows.extend(_findings_rows(misc.findings))
    return Gathered(rows=rows, ok=ok, metrics=metrics, drives=drives, exposures=exposures, misc=misc)


def gather_statistics(plan: RunPlan, g: Gathered) -> _Tables:
    """The session's tables: ``g``'s, the statistics and the findings table."""
    stats, stat_findings = _statistics(
        g.metrics, g.exposures.table, plan.session, plan.options.params, g.misc.fits
    )
    return _Tables(
        metrics=g.metrics,
        drives=g.drives,
        exposures=g.exposures,
        alignment=_concat([r.alignment for r in g.ok], []),
        stats=stats,
        findings=_findings_table([*g.rows, *_findings_rows(stat_findings)], plan.session.root),
        misc=g.misc,
    )


def write_tables(plan: RunPlan, t: _Tables, encoded: Mapping[str, bytes] | None = None) -> dict[Path, str]:
    """Every table of the session, the exposures' signals (their bytes taken from ``encoded``, exposure
    id → bytes, where it has them: encoded by the follow-up tasks, :meth:`Followups.exposure_files`) and
    ``stats.txt``, atomically; the paths, each with the SHA-256 of the bytes written."""
    layout = plan.layout
    have = encoded or {}
    written = write_table_files(layout, t.metrics, "metrics")
    written |= write_table_files(layout, t.drives, "drives")
    written |= write_table_files(layout, t.exposures.table, "exposures")
    for eid, sig in sorted(t.exposures.signals.items()):
        written |= _write_bytes(layout.exposure_signals(eid), have[eid] if eid in have else encode_frame(sig))
    if t.misc.ratings is not None:
        written |= write_table_files(layout, t.misc.ratings, "ratings")
    if t.misc.fits is not None and t.misc.courses is not None:
        written |= write_table_files(layout, t.misc.fits, "misc_fits")
        written |= _write_parquet(layout.misc_courses, t.misc.courses)
    written |= write_table_files(layout, t.findings, "findings", parquet=False)
    written |= write_table_files(layout, t.alignment, "alignment", parquet=False)
    written |= write_table_files(layout, t.stats, "stats")
    text = "\n".join(
        f"{r['family']} | {r['metric']} | {r['condition']} | {r['x_label']} vs {r['y_label']}: {r['text']}"
        for r in t.stats.to_dict("records")
    )
    scale = human_data_lines(plan.options.params) if text else []
    stats_text = "\n".join([text or "no statistics", *scale]) + "\n"
    data = stats_text.encode("utf-8")
    atomic_write_bytes(layout.stats_text, data)
    return written | {layout.stats_text: hashlib.sha256(data).hexdigest()}


def write_signals(
    layout: OutputLayout, did: str, res: DriveResult, encoded: Mapping[SignalKey, bytes] | None = None
) -> dict[Path, str]:
    """A drive's signal files (per run and role, and over the whole drive), atomically, in path order,
    their bytes taken from ``encoded`` (:func:`msdata.runner._encode.encode_signals`) where it has
    them; the paths, each with the SHA-256 of the bytes written."""
    files = [(signal_path(layout, did, key), key, sig) for key, sig in signal_frames(res)]
    have = encoded or {}
    out: dict[Path, str] = {}
    for path, key, sig in sorted(files, key=lambda x: str(x[0])):
        out |= _write_bytes(path, have[key] if key in have else encode_frame(sig))
    return out


def _write_parquet(path: Path, df: pd.DataFrame) -> dict[Path, str]:
    return _write_bytes(path, encode_frame(df))


def _write_bytes(path: Path, data: bytes) -> dict[Path, str]:
    """``data`` written atomically to ``path`` (no fsync, as the tables always were); ``{path: its SHA-256}``
    (hashed here so that the provenance need not read the file back)."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return {path: hashlib.sha256(data).hexdigest()}
