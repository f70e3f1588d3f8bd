"""Stage 4, frames: the vehicle frames and, per role, the head frames and gravity in head axes.

The vehicle IMU is rotated into vehicle axes once, by :func:`vehicle_frames`: the runs stage cuts the runs
on its a_y (``frames.vehicle.acc``) and the head frames build on it."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata.errors import Finding, MsdataError, with_context
from msdata.findings import Code
from msdata.frames import (
    compute_head_frames,
    compute_rigid_head_frames,
    compute_vehicle_frames,
    invert,
    rotate,
)
from msdata.session import stream_label

if TYPE_CHECKING:
    from msdata.frames import HeadFrames, VehicleFrames
    from msdata.pipeline.clocks import Aligned
    from msdata.pipeline.load import Loaded
    from msdata.pipeline.mountings import Mountings
    from msdata.pipeline.options import DriveOptions
    from msdata.session import DriveSpec

__all__ = ["Frames", "compute_frames", "gravity_in_head", "vehicle_frames"]

FloatArray = NDArray[np.float64]


@dataclass
class Frames:
    """Head-frame signals of a drive on the common grid.

    Attributes
    ----------
    vehicle
        Vehicle frames (vehicle axes x fwd, y left, z up).
    heads
        Role → head frames (head axes), or ``None`` when the role has no usable head orientation.
    gravity
        Role → gravity (upward) in head axes, (n, 3), m/s²: ``head_from_earth · (0, 0, g)`` with the
        local gravity g, NaN where the head orientation is missing.
    findings
    """

    vehicle: VehicleFrames
    heads: dict[str, HeadFrames | None]
    gravity: dict[str, FloatArray]
    findings: list[Finding] = field(default_factory=list)


def gravity_in_head(earth_from_head: FloatArray, g_m_s2: float) -> FloatArray:
    """Gravity (upward, magnitude ``g_m_s2``) in head axes from ``earth_from_head`` (n, 4) xyzw, m/s²."""
    return rotate(invert(earth_from_head), np.array([0.0, 0.0, g_m_s2]))


def _head(
    drive: DriveSpec,
    role: str,
    aligned: Aligned,
    mountings: Mountings,
    vf: VehicleFrames,
    options: DriveOptions,
) -> tuple[HeadFrames | None, list[Finding]]:
    lo, la = stream_label("head_orientation", role), stream_label("head_acc", role)
    ctx: dict[str, Any] = {"drive": drive.id, "role": role, "stream": lo}
    if role in drive.vehicle_heads:
        return compute_rigid_head_frames(vf), []
    if lo not in aligned.streams:
        if lo in drive_labels(drive):
            return None, []  # declared but unreadable or not aligned: a critical finding says why
        msg = f"no head orientation stream for the {role}: head metrics are empty"
        return None, [Code.NO_HEAD_ORIENTATION.finding(msg, **ctx)]
    findings: list[Finding] = []
    gia = options.gia_source
    if gia == "head_acc" and la not in aligned.streams:
        gia = "vehicle"
        msg = (
            f"gia_source 'head_acc' but the {role} has no usable head accelerometer: the GIA comes from "
            "the vehicle accelerometer for this role"
        )
        findings.append(Code.GIA_FALLBACK.finding(msg, **ctx))
    try:
        hf = compute_head_frames(
            vf,
            aligned.streams[lo],
            head_from_sensor=mountings.rotations[lo],
            head_acc=aligned.streams.get(la),
            head_from_acc_sensor=mountings.rotations.get(la),
            gia_source=gia,
            heading_window_s=options.heading_window_s,
            label=lo,
        )
    except MsdataError as err:
        return None, [*findings, Code.HEAD_FRAMES_FAILED.finding(str(err), **ctx)]
    return hf, [*findings, *with_context(hf.findings, **ctx)]


def drive_labels(drive: DriveSpec) -> set[str]:
    """Labels of every stream the drive declares."""
    return {s.label for s in drive.streams()}


def vehicle_frames(aligned: Aligned, mountings: Mountings) -> VehicleFrames:
    """The vehicle IMU on the grid in vehicle axes (x fwd, y left, z up; :func:`msdata.frames.
    compute_vehicle_frames` with its mounting ``vehicle_from_sensor``): the specific force (m/s²) the
    runs are cut on, the angular velocity and the orientation the head frames use.

    Raises
    ------
    msdata.errors.DataQualityError
        When the vehicle IMU has no acceleration (raised by :func:`msdata.frames.compute_vehicle_frames`).
    """
    v = aligned.streams["vehicle_imu"]
    rotation = mountings.rotations["vehicle_imu"]
    return compute_vehicle_frames(v, vehicle_from_sensor=rotation, acc=mountings.vehicle_acc)


def compute_frames(
    drive: DriveSpec,
    loaded: Loaded,
    aligned: Aligned,
    mountings: Mountings,
    options: DriveOptions,
    *,
    vehicle: VehicleFrames | None = None,
) -> Frames:
    """Vehicle frames (``vehicle``, or :func:`vehicle_frames` when not given) and, per role, head frames
    (:func:`msdata.frames.compute_head_frames`; :func:`msdata.frames.compute_rigid_head_frames` for a
    head declared rigid with the car, ``head_orientation.<role> = "vehicle"``) over the whole grid, with
    gravity in head axes."""
    vf = vehicle if vehicle is not None else vehicle_frames(aligned, mountings)
    out = Frames(vf, {}, {}, with_context(vf.findings, drive=drive.id, stream="vehicle_imu"))
    for role in drive.roles:
        hf, fnd = _head(drive, role, aligned, mountings, vf, options)
        out.findings.extend(fnd)
        out.heads[role] = hf
        if hf is not None:
            out.gravity[role] = gravity_in_head(hf.earth_from_head, mountings.gravity_m_s2)
    return out
