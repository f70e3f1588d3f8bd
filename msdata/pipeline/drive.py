"""How one drive is analysed: the stages of :mod:`msdata.pipeline`, composed (:func:`analyse_drive`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from msdata.errors import Finding, MsdataError
from msdata.findings import Code
from msdata.metrics import circular_mean_deg
from msdata.pipeline.clocks import Aligned, ClockFailure, align_streams
from msdata.pipeline.frames import Frames, compute_frames
from msdata.pipeline.grade import grade_findings, not_recorded_roles
from msdata.pipeline.load import Loaded, load_streams
from msdata.pipeline.model import DriveModel, run_drive_model
from msdata.pipeline.mountings import Mountings, estimate_mountings
from msdata.pipeline.options import DriveOptions, options_or_defaults
from msdata.pipeline.ratings import rate_drive, unplaced_ratings
from msdata.pipeline.run_metrics import RunMetrics, compute_run_metrics, head_roll_zero
from msdata.pipeline.runs import Runs, find_runs
from msdata.schema import (
    ALIGNMENT_COLUMNS,
    F_SOURCE,
    HEAD_COVERAGE,
    HEAD_ROLL_ZERO,
    HEADING_OFFSET_MEAN_DEG,
    HEADING_OFFSET_RANGE_DEG,
    MOUNT_PITCH_DEG,
    MOUNT_RESIDUAL_DEG,
    MOUNT_ROLL_DEG,
    MOUNT_SOURCE,
    MOUNT_SPREAD_DEG,
    MOUNT_STILLS,
    MOUNT_YAW_DEG,
    OMEGA_SOURCE,
    PEAK_COUNT,
    RUN_COLUMNS,
    SOUND,
    STARTED_MOVING,
    UNSOUND_REASON,
    VEHICLE_EPOCH_NS,
    drive_columns,
    metric_columns,
    msi_column,
)

if TYPE_CHECKING:  # pandas is imported in the table builders: `import msdata.pipeline` does not load it
    import pandas as pd

    from msdata.session import DriveSpec, Session
    from msdata.stream import Stream

__all__ = ["DriveResult", "analyse_drive", "with_finding"]


def _empty_frame() -> pd.DataFrame:
    import pandas as pd

    return pd.DataFrame()


@dataclass
class DriveResult:
    """Everything :func:`analyse_drive` found for one drive (picklable).

    Attributes
    ----------
    session, drive
        Names.
    metrics
        One row per run × role (:func:`msdata.schema.metric_columns`); NaN where a run or a head stream
        could not be analysed.
    drives
        One row per role (:func:`msdata.schema.drive_columns`): the drive MSI.
    signals
        ``(run, role)`` → the run's signals (:data:`msdata.schema.SIGNAL_COLUMNS` + MSI).
    drive_signals
        role → the whole drive's model input and MSI, with the rest.
    alignment, runs
        One row per stream (:data:`msdata.schema.ALIGNMENT_COLUMNS`); one row per run found.
    findings, log
        Every finding (with drive, stream, run, role set) and the processing steps.
    ratings
        One row per MISC rating of the drive (:func:`msdata.schema.rating_columns`): on the vehicle
        timeline, with the predicted MISC of every MISC set; empty when the drive has no ratings.
    not_recorded
        The roles whose head data the vehicle IMU does not record (a head rigid with the car where the
        IMU lacks an axis or an orientation, :func:`msdata.pipeline.grade.not_recorded_roles`): their
        missing metrics and drive model are as complete as the data allows.
    """

    session: str
    drive: str
    metrics: pd.DataFrame
    drives: pd.DataFrame
    signals: dict[tuple[int, str], pd.DataFrame]
    drive_signals: dict[str, pd.DataFrame]
    alignment: pd.DataFrame
    runs: pd.DataFrame
    findings: list[Finding] = field(default_factory=list)
    log: list[str] = field(default_factory=list)
    ratings: pd.DataFrame = field(default_factory=_empty_frame)
    not_recorded: tuple[str, ...] = ()

    @property
    def critical(self) -> bool:
        """True when a finding is critical (a file or a run could not be analysed)."""
        return any(f.severity == "critical" for f in self.findings)

    def for_followups(self, roles: Collection[str] | None = None) -> DriveResult:
        """This result as the exposures and the personal models read it (:mod:`msdata.pipeline.exposures`,
        :mod:`msdata.pipeline.personal`, which never read the per-run signals): without ``signals``, and
        with the drive signals of ``roles`` only (every role when ``None``). Sent to their worker
        processes instead of the whole result: about a third to two thirds less to pickle."""
        keep = (
            self.drive_signals
            if roles is None
            else {r: s for r, s in self.drive_signals.items() if r in roles}
        )
        return dataclasses.replace(self, signals={}, drive_signals=keep)


def analyse_drive(
    session: Session,
    drive_id: str,
    options: DriveOptions | None = None,
    *,
    streams: Mapping[str, Stream] | None = None,
) -> DriveResult:
    """Analyse one drive: load → clocks → mountings → frames → runs → run metrics → drive model → ratings,
    then the findings graded for this drive (:func:`msdata.pipeline.grade.grade_findings`).

    Parameters
    ----------
    session
        The validated session (:func:`msdata.session.load_session`).
    drive_id
        Which drive.
    options
        The analysis options (:class:`~msdata.pipeline.DriveOptions`), as
        :func:`~msdata.pipeline.resolve_options` makes them from the manifest's ``[analysis]`` and
        overrides (``resolve_options(session, svc=False)``); ``None``: the manifest's.
    streams
        Already-loaded streams by label (``"vehicle_imu"``, ``"head_orientation[driver]"``, ...) used
        instead of reading those files.

    Returns
    -------
    DriveResult
        Rows for every run × role (NaN where impossible). Unreadable files and unusable data are
        ``critical`` findings, not exceptions, so that a batch runner goes on.
    """
    drive = session.drive(drive_id)
    opts = options_or_defaults(session, options)
    loaded = load_streams(drive, streams, max_gap_s=opts.max_gap_s)
    aligned = align_streams(drive, loaded, opts)
    if isinstance(aligned, ClockFailure):
        failed = [*loaded.findings, *aligned.findings]
        return _empty(session, drive, opts, grade_findings(failed, drive, opts), loaded.log)
    mountings = estimate_mountings(drive, loaded, aligned)
    try:
        frames = compute_frames(drive, loaded, aligned, mountings, opts)
    except MsdataError as err:
        crit = Code.VEHICLE_FRAMES_FAILED.finding(str(err), drive=drive.id, stream="vehicle_imu")
        found = [*loaded.findings, *aligned.findings, *mountings.findings, crit]
        return _empty(session, drive, opts, grade_findings(found, drive, opts), [])
    return _analysed(session, drive, opts, loaded, aligned, mountings, frames)


def _analysed(
    session: Session,
    drive: DriveSpec,
    opts: DriveOptions,
    loaded: Loaded,
    aligned: Aligned,
    mountings: Mountings,
    frames: Frames,
) -> DriveResult:
    """The stages after the frames (runs → run metrics → drive model → ratings) and the drive's result,
    with every stage's findings in stage order, graded for this drive."""
    runs = find_runs(
        drive, aligned, frames.vehicle.acc, vehicle=loaded.streams["vehicle_imu"], stills=mountings.stills
    )
    metrics = compute_run_metrics(drive, frames, runs, opts)
    model = run_drive_model(drive, frames, runs, metrics.usable, mountings, opts)
    vehicle = loaded.streams.get("vehicle_imu")
    epoch = vehicle.epoch_ns if vehicle else None
    rated = rate_drive(session.name, drive, frames.vehicle.t, model, epoch, opts)
    findings = [
        *loaded.findings,
        *aligned.findings,
        *mountings.findings,
        *frames.findings,
        *runs.findings,
        *metrics.findings,
        *model.findings,
        *rated.findings,
    ]
    return _with_soundness(
        DriveResult(
            session.name,
            drive.id,
            metrics=_metrics_table(session, drive, opts, metrics, model, runs),
            drives=_drives_table(session, drive, opts, model, epoch or 0),
            signals=_signals(metrics, model),
            drive_signals=model.drive_signals,
            alignment=_alignment_table(session, drive, loaded, aligned, mountings, frames),
            runs=_runs_table(runs),
            findings=grade_findings(findings, drive, opts),
            log=[*loaded.log, *aligned.log, *mountings.log],
            ratings=rated.table,
            not_recorded=not_recorded_roles(findings, drive),
        )
    )


def with_finding(result: DriveResult, finding: Finding) -> DriveResult:
    """The result with one more finding (its drive set), its rows' soundness marked again: what the
    runner adds after a drive was analysed (``input_changed``: a file changed meanwhile)."""
    import dataclasses

    extra = dataclasses.replace(finding, drive=finding.drive or result.drive)
    return _with_soundness(
        dataclasses.replace(
            result,
            metrics=result.metrics.copy(),
            drives=result.drives.copy(),
            findings=[*result.findings, extra],
        )
    )


def _with_soundness(result: DriveResult) -> DriveResult:
    """The result with its metrics and drives rows marked: ``sound`` False when the drive has a critical
    finding, ``unsound_reason`` naming the drive and the critical codes (the statistics leave such rows
    out by default)."""
    codes = sorted({f.code for f in result.findings if f.severity == "critical"})
    reason = f"{result.drive}: critical {', '.join(codes)}" if codes else ""
    for table in (result.metrics, result.drives):
        table[SOUND] = not codes
        table[UNSOUND_REASON] = reason
    return result


# ---------------------------------------------------------------------------------------- tables
def _ids(session: Session, drive: DriveSpec, role: str) -> dict[str, Any]:
    return {
        "session": session.name,
        "drive": drive.id,
        "condition": drive.condition,
        "role": role,
        "participant": drive.participant(role),
    }


def _metrics_table(
    session: Session, drive: DriveSpec, opts: DriveOptions, metrics: RunMetrics, model: DriveModel, runs: Runs
) -> pd.DataFrame:
    import pandas as pd

    cols = metric_columns(opts.params)
    rows = []
    for run in drive.runs:
        for role in drive.roles:
            row: dict[str, Any] = dict.fromkeys(cols, np.nan)
            row.update(_ids(session, drive, role), run=int(run))
            row.update(
                {
                    PEAK_COUNT: 0,
                    HEAD_COVERAGE: 0.0,
                    HEAD_ROLL_ZERO: head_roll_zero(drive, role),
                    OMEGA_SOURCE: "",
                    F_SOURCE: "",
                }
            )
            row.update(metrics.values.get((int(run), role), {}))
            row.update(model.run_values.get((int(run), role), {}))
            rows.append(row)
    return pd.DataFrame(rows, columns=cols).astype({"run": "int64", PEAK_COUNT: "int64"})


def _drives_table(
    session: Session, drive: DriveSpec, opts: DriveOptions, model: DriveModel, epoch_ns: int
) -> pd.DataFrame:
    import pandas as pd

    cols = drive_columns(opts.params, opts.misc_params)
    rows = []
    for role in drive.roles:
        row: dict[str, Any] = dict.fromkeys(cols, np.nan)
        row.update(_ids(session, drive, role), rest_s=opts.msi_rest_s)
        row.update({HEAD_COVERAGE: 0.0, VEHICLE_EPOCH_NS: int(epoch_ns), STARTED_MOVING: False})
        row.update(model.drive_values.get(role, {}))
        rows.append(row)
    return pd.DataFrame(rows, columns=cols).astype({VEHICLE_EPOCH_NS: "int64", STARTED_MOVING: bool})


def _signals(metrics: RunMetrics, model: DriveModel) -> dict[tuple[int, str], pd.DataFrame]:
    out = {}
    for key, base in metrics.signals.items():
        sig = base.copy()
        for p, msi in model.run_msi.get(key, {}).items():
            sig[msi_column("signal", p)] = msi
        out[key] = sig
    return out


def _alignment_table(
    session: Session, drive: DriveSpec, loaded: Loaded, aligned: Aligned, mountings: Mountings, frames: Frames
) -> pd.DataFrame:
    import pandas as pd

    rows = []
    for label, est in aligned.clocks.items():
        spec = loaded.specs[label]
        roll, pitch, yaw = mountings.angles_deg(label) if label in mountings.rotations else (np.nan,) * 3
        m = mountings.estimates.get(label)
        hf = frames.heads.get(spec.role) if spec.kind == "head_orientation" and spec.role else None
        d = hf.heading_offset_rad[np.isfinite(hf.heading_offset_rad)] if hf is not None else np.empty(0)
        rows.append(
            {
                "session": session.name,
                "drive": drive.id,
                "stream": label,
                "sensor": spec.sensor,
                "file": str(spec.path),
                **{k: v for k, v in est.to_dict().items() if k != "stream"},
                MOUNT_ROLL_DEG: roll,
                MOUNT_PITCH_DEG: pitch,
                MOUNT_YAW_DEG: yaw,
                "mounting": mountings.specs.get(label, ""),
                MOUNT_STILLS: len(m.stills_s) if m else 0,
                MOUNT_SPREAD_DEG: m.spread_deg if m else np.nan,
                MOUNT_SOURCE: m.source if m else "",
                MOUNT_RESIDUAL_DEG: m.residual_deg if m else np.nan,
                HEADING_OFFSET_MEAN_DEG: circular_mean_deg(d) if d.size else np.nan,
                HEADING_OFFSET_RANGE_DEG: float(np.degrees(np.ptp(np.unwrap(d)))) if d.size else np.nan,
            }
        )
    rows += _source_rows(session, drive, loaded)
    return pd.DataFrame(rows, columns=list(ALIGNMENT_COLUMNS))


def _source_rows(session: Session, drive: DriveSpec, loaded: Loaded) -> list[dict[str, Any]]:
    """One alignment row per further source of a role: its clock mapping onto the first source."""
    rows = []
    for spec in loaded.specs.values():
        for i, src in enumerate(spec.sources, start=1):
            est = loaded.source_clocks.get(spec.source_label(i))
            if est is None:
                continue
            rows.append(
                {
                    "session": session.name,
                    "drive": drive.id,
                    "stream": spec.source_label(i),
                    "sensor": src.sensor,
                    "file": str(src.path),
                    **{k: v for k, v in est.to_dict().items() if k != "stream"},
                    "mounting": f"that of {spec.label}",
                    MOUNT_STILLS: 0,
                }
            )
    return rows


def _runs_table(runs: Runs) -> pd.DataFrame:
    import pandas as pd

    return pd.DataFrame([s.to_dict() for s in runs.segments], columns=list(RUN_COLUMNS))


def _empty(
    session: Session, drive: DriveSpec, opts: DriveOptions, findings: Sequence[Finding], log: list[str]
) -> DriveResult:
    """The result of a drive that could not be analysed: NaN rows, and the findings saying why."""
    empty_runs = Runs([], list(drive.runs))
    return _with_soundness(
        DriveResult(
            session.name,
            drive.id,
            metrics=_metrics_table(session, drive, opts, RunMetrics({}, {}, set()), DriveModel(), empty_runs),
            drives=_drives_table(session, drive, opts, DriveModel(), 0),
            signals={},
            drive_signals={},
            alignment=_alignment_frame_empty(),
            runs=_runs_table(empty_runs),
            findings=list(findings),
            log=log,
            ratings=unplaced_ratings(session.name, drive, opts),
        )
    )


def _alignment_frame_empty() -> pd.DataFrame:
    import pandas as pd

    return pd.DataFrame([], columns=list(ALIGNMENT_COLUMNS))
