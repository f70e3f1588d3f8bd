"""Stage 5, runs: the slalom runs on the vehicle timeline (manifest windows or detected on a_y)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from msdata.errors import Finding, with_context
from msdata.findings import Code
from msdata.frames import vehicle_speed
from msdata.segment import segment_drive

if TYPE_CHECKING:
    from msdata.pipeline.clocks import Aligned
    from msdata.segment import RunSegment
    from msdata.session import DriveSpec
    from msdata.stream import Stream

__all__ = ["Runs", "find_runs", "window_origin_s"]


@dataclass
class Runs:
    """The runs of one drive.

    Attributes
    ----------
    segments
        The runs found, in time order, with their manifest run numbers.
    missing
        Run numbers of the manifest that were not found (their rows are NaN).
    findings
    """

    segments: list[RunSegment]
    missing: list[int]
    findings: list[Finding] = field(default_factory=list)

    def by_run(self) -> dict[int, RunSegment]:
        """Run number → segment."""
        return {int(s.run): s for s in self.segments if s.run is not None}


_UTC_CLOCKS = ("header.stamp", "log_time")
_YEAR_2000_NS, _YEAR_2100_NS = 946_684_800 * 10**9, 4_102_444_800 * 10**9


def window_origin_s(
    drive: DriveSpec, vehicle: Stream, stills: list[tuple[float, float]]
) -> tuple[float | None, str]:
    """Where t = 0 of the manifest windows lies on the vehicle timeline, s (``None`` when it cannot be
    known), and how it was found.

    ``"timeline"``: 0. ``"file_start"``: the first sample of the vehicle IMU file. ``"vehicle_start"``:
    the end of the drive's first still period (the car starts moving). ``"utc"``: the windows are s since
    1970-01-01 UTC, so the origin is −(vehicle epoch) — the vehicle clock must be UTC (its name says so,
    it is a ROS wall clock, or its epoch lies between 2000 and 2100).
    """
    origin = drive.segmentation.origin
    if origin == "timeline":
        return 0.0, "the vehicle IMU timeline"
    if origin == "file_start":
        return float(vehicle.t[0]), f"the vehicle IMU file's first sample ({float(vehicle.t[0]):.3f} s)"
    if origin == "vehicle_start":
        if not stills:
            return None, "no still period: the moment the vehicle starts moving is unknown"
        return stills[0][
            1
        ], f"the end of the first still period ({stills[0][1]:.3f} s): the car starts moving"
    utc = "UTC" in vehicle.clock or vehicle.clock in _UTC_CLOCKS
    if not (utc or _YEAR_2000_NS <= vehicle.epoch_ns <= _YEAR_2100_NS):
        return None, (
            f"the vehicle IMU clock {vehicle.clock!r} is not UTC (epoch {vehicle.epoch_ns} ns is no date "
            "between 2000 and 2100)"
        )
    return -vehicle.epoch_ns * 1e-9, f"UTC (vehicle clock {vehicle.clock!r})"


RECORDING_END_S = 0.5
"""A run detected within this many seconds of the vehicle data's last sample reaches the end of the
recording: the recording may stop inside it (``run_at_recording_end``)."""


def _runs_at_recording_end(
    t: NDArray[np.float64], a_y: NDArray[np.float64], segs: list[RunSegment]
) -> list[Finding]:
    """A ``run_at_recording_end`` warning for a detected run that reaches the vehicle data's end."""
    ok = np.isfinite(a_y)
    if not ok.any():
        return []
    t_end = float(t[ok][-1])
    return [
        Code.RUN_AT_RECORDING_END.finding(
            f"run {s.run} reaches the end of the vehicle recording (it ends at {s.end_s:.2f} s, the data at "
            f"{t_end:.2f} s): the recording may stop inside the run, whose values then cover only its "
            "recorded part",
            run=int(s.run) if s.run is not None else None,
        )
        for s in segs
        if s.end_s >= t_end - RECORDING_END_S
    ]


def find_runs(
    drive: DriveSpec,
    aligned: Aligned,
    acc_vehicle: NDArray[np.float64],
    *,
    vehicle: Stream | None = None,
    stills: list[tuple[float, float]] | None = None,
) -> Runs:
    """Cut the runs as the manifest asks (:func:`msdata.segment.segment_drive` on a_y, vehicle axes:
    ``acc_vehicle`` is the vehicle specific force on the grid, (n, 3), m/s², of the vehicle frames,
    :func:`msdata.pipeline.frames.vehicle_frames`).

    Manifest windows are moved from their time origin onto the vehicle timeline first
    (:func:`window_origin_s`; ``vehicle`` is the vehicle stream as read, ``stills`` the drive's still
    periods); an origin that cannot be known is a critical ``window_origin_unknown`` finding.
    """
    speed = vehicle_speed(aligned.streams["vehicle_imu"])
    seg_spec = drive.segmentation
    pre: list[Finding] = []
    if seg_spec.method == "windows" and seg_spec.origin != "timeline":
        origin, how = window_origin_s(drive, vehicle or aligned.streams["vehicle_imu"], stills or [])
        if origin is None:
            msg = f"windows given relative to {seg_spec.origin!r}, but {how}: the runs cannot be placed"
            pre.append(Code.WINDOW_ORIGIN_UNKNOWN.finding(msg))
            seg_spec = dataclasses.replace(seg_spec, windows=())
        else:
            seg_spec = dataclasses.replace(
                seg_spec,
                windows=tuple(
                    dataclasses.replace(w, start_s=w.start_s + origin, end_s=w.end_s + origin)
                    for w in seg_spec.windows
                ),
            )
            pre.append(Code.WINDOW_ORIGIN.finding(f"windows relative to {how}: shifted by {origin:+.3f} s"))
    segs, fnd = segment_drive(aligned.t, acc_vehicle[:, 1], seg_spec, drive.runs, speed_m_s=speed)
    if seg_spec.method == "auto":
        fnd = [*fnd, *_runs_at_recording_end(aligned.t, acc_vehicle[:, 1], segs)]
    out = Runs(segs, [], with_context([*pre, *fnd], drive=drive.id, stream="vehicle_imu"))
    found = {int(s.run) for s in segs if s.run is not None}
    for run in drive.runs:
        if run not in found:
            out.missing.append(int(run))
            out.findings.append(
                Code.RUN_NOT_FOUND.finding(
                    f"run {run} was not found in the recording",
                    drive=drive.id,
                    run=int(run),
                )
            )
    return out
