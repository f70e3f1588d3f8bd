"""A drive at a glance, for choosing or checking run windows (``msdata plot``): the first stages of the
pipeline (load → clocks → mountings → runs → frames), without the metrics and the model.

The signals are the pipeline's own, on its grid: the vehicle's a_y and yaw rate in vehicle axes (after
its mounting), its speed where the stream has one, its roll, and each role's head roll against the
earth vertical; the runs are what :func:`~msdata.pipeline.runs.find_runs` cuts and the still periods
what :func:`~msdata.pipeline.mountings.estimate_mountings` uses.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from msdata.errors import DataQualityError, Finding, MsdataError
from msdata.findings import Code
from msdata.pipeline.clocks import ClockFailure, align_streams
from msdata.pipeline.frames import compute_frames, vehicle_frames
from msdata.pipeline.load import load_streams
from msdata.pipeline.mountings import estimate_mountings
from msdata.pipeline.options import DriveOptions, options_or_defaults
from msdata.pipeline.runs import find_runs
from msdata.schema import (
    OVERVIEW_COLUMNS,
    VEHICLE_ACC_Y_M_S2,
    VEHICLE_ROLL_DEG,
    VEHICLE_SPEED_M_S,
    VEHICLE_YAW_RATE_DEG_S,
    overview_head_roll_column,
)

if TYPE_CHECKING:
    import pandas as pd

    from msdata.session import Session

__all__ = ["DriveOverview", "overview_drive"]


@dataclass
class DriveOverview:
    """What :func:`overview_drive` found.

    Attributes
    ----------
    drive
        The drive id.
    signals
        One row per grid sample (:data:`msdata.schema.OVERVIEW_COLUMNS`, then
        :func:`msdata.schema.overview_head_roll_column` per role with a head orientation).
    runs
        ``(run, start_s, end_s)`` on the vehicle timeline, in time order.
    stills
        ``(start_s, end_s)`` still periods (declared or detected).
    findings
    """

    drive: str
    signals: pd.DataFrame
    runs: list[tuple[int, float, float]]
    stills: list[tuple[float, float]]
    findings: list[Finding] = field(default_factory=list)


def overview_drive(session: Session, drive_id: str, options: DriveOptions | None = None) -> DriveOverview:
    """The vehicle (and head) signals of one drive, its runs and its still periods.

    Parameters
    ----------
    session, drive_id, options
        As for :func:`msdata.pipeline.analyse_drive` (``options``: a
        :class:`~msdata.pipeline.DriveOptions`, such as ``resolve_options(session, rate_hz=50)``;
        ``None``: the manifest's).

    Raises
    ------
    msdata.errors.DataQualityError
        When the vehicle IMU cannot be read or aligned (the findings say why).
    """
    drive = session.drive(drive_id)
    opts = options_or_defaults(session, options)
    loaded = load_streams(drive, None)
    aligned = align_streams(drive, loaded, opts)
    if isinstance(aligned, ClockFailure):
        failed = [*loaded.findings, *aligned.findings]
        why = "; ".join(f.message for f in failed if f.severity == "critical") or "no vehicle data"
        raise DataQualityError(f"drive {drive_id}: the vehicle IMU could not be read or aligned: {why}")
    mountings = estimate_mountings(drive, loaded, aligned)
    vf = vehicle_frames(aligned, mountings)
    runs = find_runs(drive, aligned, vf.acc)
    findings = [*loaded.findings, *aligned.findings, *mountings.findings, *runs.findings]
    try:
        frames = compute_frames(drive, loaded, aligned, mountings, opts, vehicle=vf)
    except MsdataError as err:
        frames = None
        findings.append(Code.FRAMES_FAILED.finding(str(err), drive=drive.id))
    table = _table(aligned.t, vf.acc, frames)
    segs = [(int(s.run), float(s.start_s), float(s.end_s)) for s in runs.segments if s.run is not None]
    return DriveOverview(drive.id, table, segs, [tuple(map(float, s)) for s in mountings.stills], findings)  # type: ignore[misc]


def _table(t: np.ndarray, acc: np.ndarray, frames: Any) -> pd.DataFrame:
    import pandas as pd

    nan = np.full(len(t), np.nan)
    vf = frames.vehicle if frames is not None else None
    gyr = vf.gyr if vf is not None and vf.gyr is not None else None
    cols = dict.fromkeys(OVERVIEW_COLUMNS, nan)
    cols.update(
        {
            "t_s": t,
            VEHICLE_ACC_Y_M_S2: acc[:, 1],
            VEHICLE_YAW_RATE_DEG_S: np.degrees(gyr[:, 2]) if gyr is not None else nan,
            VEHICLE_SPEED_M_S: vf.speed_m_s if vf is not None and vf.speed_m_s is not None else nan,
            VEHICLE_ROLL_DEG: np.degrees(vf.roll_rad) if vf is not None else nan,
        }
    )
    for role, head in frames.heads.items() if frames is not None else []:
        if head is not None:
            cols[overview_head_roll_column(role)] = np.degrees(head.roll_rad)
    return pd.DataFrame(cols)
