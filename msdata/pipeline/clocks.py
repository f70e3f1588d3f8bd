"""Stage 2, clocks: map every stream onto the vehicle IMU's timeline and resample all onto one grid."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata.align import ClockEstimate, apply_clock, estimate_clock, make_grid, resample
from msdata.errors import Finding, MsdataError, with_context
from msdata.findings import Code
from msdata.session import MOUNTING_ESTIMATE

if TYPE_CHECKING:
    from msdata.align import ClockEstimate, Signal
    from msdata.pipeline.load import Loaded
    from msdata.pipeline.options import DriveOptions
    from msdata.session import DriveSpec
    from msdata.stream import Stream

__all__ = ["Aligned", "ClockFailure", "align_streams"]

_RESAMPLE_CODES = (Code.GAP_INTERPOLATED, Code.GAP_MASKED, Code.PARTIAL_COVERAGE)


@dataclass
class Aligned:
    """Every usable stream of a drive on one uniform grid of the vehicle IMU timeline.

    Attributes
    ----------
    t
        The grid, s since the vehicle stream's epoch (``t = k / rate_hz``).
    rate_hz
        Grid rate, Hz.
    streams
        Label → resampled stream (``"vehicle_imu"`` first), NaN where masked.
    clocks
        Label → the clock mapping used (:class:`msdata.align.ClockEstimate`).
    findings, log
        Clock, resampling and gap findings; processing steps.
    """

    t: NDArray[np.float64]
    rate_hz: float
    streams: dict[str, Stream]
    clocks: dict[str, ClockEstimate]
    findings: list[Finding] = field(default_factory=list)
    log: list[str] = field(default_factory=list)


@dataclass
class ClockFailure:
    """A drive whose streams cannot be put on one grid: the vehicle IMU, the reference timeline, is
    missing, too short or cannot be resampled.

    Attributes
    ----------
    findings
        The clock and resampling findings raised before the failure, then the critical
        ``drive_not_analysed`` saying why (in that order).
    """

    findings: list[Finding]


def _default_signal(kind: str) -> Signal:
    """What a stream of sensor ``kind`` is aligned on by default: a head orientation sensor on the yaw
    rate, any other on the acceleration."""
    return "yaw_rate" if kind == "head_orientation" else "acc"


def _given(loaded: Loaded, label: str) -> Any:
    """The mounting of a stream when the manifest gives it (identity for vectors already in body axes),
    :data:`~msdata.session.MOUNTING_ESTIMATE` when it is to be estimated (later, from the aligned data;
    ``a_y`` then reads a
    provisional left axis, :func:`msdata.align.provisional_left`)."""
    from scipy.spatial.transform import Rotation

    if label in loaded.body_axes:
        return Rotation.identity()
    m = loaded.specs[label].mounting
    return MOUNTING_ESTIMATE if m.estimate else m.rotation()


def align_streams(drive: DriveSpec, loaded: Loaded, options: DriveOptions) -> Aligned | ClockFailure:
    """Clock estimates (:func:`msdata.align.estimate_clock`) and resampling (:func:`msdata.align.resample`).

    Returns a :class:`ClockFailure` (its findings end with a critical ``drive_not_analysed``) when the
    vehicle IMU is unusable; a stream that cannot be aligned is left out with a ``stream_not_aligned``
    critical finding. ``loaded`` is only read.
    """
    fs = options.rate_hz
    vehicle = loaded.streams.get("vehicle_imu")
    vctx: dict[str, Any] = {"drive": drive.id, "stream": "vehicle_imu"}
    if vehicle is None:
        return ClockFailure([Code.DRIVE_NOT_ANALYSED.finding("the vehicle IMU could not be read", **vctx)])
    t = make_grid(float(vehicle.t[0]), float(vehicle.t[-1]), fs)
    if t.size < 2:
        return ClockFailure([Code.DRIVE_NOT_ANALYSED.finding("the vehicle IMU holds < 2 samples", **vctx)])
    out = Aligned(t, fs, {}, {"vehicle_imu": ClockEstimate("vehicle_imu", "reference", 0.0)})
    for label, s in loaded.streams.items():
        spec = loaded.specs[label]
        ctx: dict[str, Any] = {"drive": drive.id, "stream": label, "role": spec.role}
        try:
            mapped = s
            if label != "vehicle_imu":
                est, fnd = estimate_clock(
                    vehicle,
                    s,
                    spec.clock,
                    label=label,
                    rate_hz=fs,
                    default_signal=_default_signal(spec.kind),
                    mountings=(_given(loaded, "vehicle_imu"), _given(loaded, label)),
                )
                mapped = apply_clock(s, vehicle.epoch_ns, est.offset_s, est.drift_ppm)
                mapped = mapped.replace(clock=vehicle.clock)
                out.clocks[label] = est
                out.findings.extend(with_context(fnd, **ctx))
            g = resample(mapped, t, max_gap_s=options.max_gap_s, label=label)
        except MsdataError as err:
            code = Code.DRIVE_NOT_ANALYSED if label == "vehicle_imu" else Code.STREAM_NOT_ALIGNED
            out.findings.append(code.finding(f"cannot align this stream: {err}", **ctx))
            out.clocks.pop(label, None)
            if label == "vehicle_imu":
                return ClockFailure(out.findings)
            continue
        out.streams[label] = g
        out.findings.extend(with_context((f for f in g.findings if f.code in _RESAMPLE_CODES), **ctx))
        out.log.extend(f"{label}: {line}" for line in g.log)
    return out
