"""Stage 4, runs: the slalom runs on the vehicle timeline (manifest windows or detected on a_y)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from msdata.errors import DataQualityError, Finding, describe, with_context

if TYPE_CHECKING:
    from msdata.pipeline.clocks import Aligned
    from msdata.pipeline.mountings import Mountings
    from msdata.segment import RunSegment
    from msdata.session import DriveSpec

__all__ = ["Runs", "find_runs", "vehicle_acc"]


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


def vehicle_acc(aligned: Aligned, mountings: Mountings) -> NDArray[np.float64]:
    """The vehicle specific force in vehicle axes (x fwd, y left, z up), (n, 3), m/s², on the grid."""
    from msdata.frames import body_vectors

    v = aligned.streams["vehicle_imu"]
    acc = body_vectors(v.acc, body_from_sensor=mountings.rotations["vehicle_imu"], sensor_axes=v.sensor_axes)
    if acc is None:
        raise DataQualityError(
            describe(
                "the vehicle IMU has no acceleration",
                file=v.source or v.name,
                field="acc",
                expected="specific force (m/s²) for the runs and the GIA",
                found="quantities " + ", ".join(v.quantities),
            )
        )
    return acc


def find_runs(drive: DriveSpec, aligned: Aligned, acc_vehicle: NDArray[np.float64]) -> Runs:
    """Cut the runs as the manifest asks (:func:`msdata.segment.segment_drive` on a_y, vehicle axes)."""
    from msdata.frames import vehicle_speed
    from msdata.segment import segment_drive

    speed = vehicle_speed(aligned.streams["vehicle_imu"])
    segs, fnd = segment_drive(aligned.t, acc_vehicle[:, 1], drive.segmentation, drive.runs, speed_m_s=speed)
    out = Runs(segs, [], with_context(fnd, drive=drive.id, stream="vehicle_imu"))
    found = {int(s.run) for s in segs if s.run is not None}
    for run in drive.runs:
        if run not in found:
            out.missing.append(int(run))
            out.findings.append(
                Finding(
                    "critical",
                    "run_not_found",
                    f"run {run} was not found in the recording",
                    drive=drive.id,
                    run=int(run),
                )
            )
    return out
