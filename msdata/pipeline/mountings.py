"""Stage 3, mountings: the drive's still periods, each sensor's mounting rotation, and the local gravity.

The still periods (the car stopped: declared in the manifest's ``still``, else detected on the vehicle
IMU before, between and after the runs) serve every estimated mounting (:func:`msdata.frames.
estimate_mounting`): the vehicle IMU's with +z as the up direction, the head sensors' with the
vehicle's up direction *in vehicle axes* at that moment (the head's resting posture relative to the
car, so that a cambered road cancels). The local gravity magnitude is the mean |f| of the vehicle IMU
over its still periods (GRAVITY_M_S2 when there is none); it sets the model's boundary conditions.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata._arrays import finite_rows
from msdata.errors import Finding, with_context
from msdata.findings import Code
from msdata.frames import (
    GRAVITY_M_S2,
    body_vectors,
    detect_stills,
    earth_from_body,
    estimate_mounting,
    flu_from_axes,
    invert,
    rotate,
    vehicle_speed,
)

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

    from msdata.frames import MountingEstimate
    from msdata.pipeline.clocks import Aligned
    from msdata.pipeline.load import Loaded
    from msdata.session import DriveSpec, StreamSpec
    from msdata.stream import Stream

__all__ = ["Mountings", "estimate_mountings"]

FloatArray = NDArray[np.float64]
Span = tuple[float, float]


@dataclass
class Mountings:
    """Mountings of every aligned stream of a drive.

    Attributes
    ----------
    rotations
        Label → ``body_from_sensor`` (FLU sensor axes; ``vehicle_from_sensor`` for the vehicle IMU,
        ``head_from_sensor`` for head sensors).
    estimates
        Label → the estimate, for estimated mountings.
    specs
        Label → how the mounting was given (``"identity"``, the manifest rotation text, ``"estimate"``,
        ``"calibration_s = [...]"``).
    stills
        The drive's still periods, s on the vehicle timeline (declared or detected).
    gravity_m_s2
        Local gravity magnitude, m/s².
    findings, log
    vehicle_acc
        The vehicle IMU's specific force on the grid in vehicle axes (x fwd, y left, z up; m/s²; f = −g at
        rest points up), rotated here once with ``rotations["vehicle_imu"]`` for the gravity and the head
        mountings' up, and used as it is by the frames (:func:`msdata.frames.compute_vehicle_frames`'s
        ``acc``); ``None`` without an acceleration.
    """

    rotations: dict[str, Rotation]
    estimates: dict[str, MountingEstimate]
    specs: dict[str, str]
    stills: list[Span]
    gravity_m_s2: float
    findings: list[Finding] = field(default_factory=list)
    log: list[str] = field(default_factory=list)
    vehicle_acc: FloatArray | None = None

    def angles_deg(self, label: str) -> tuple[float, float, float]:
        """Z-Y-X (roll, pitch, yaw) of a stream's mounting, degrees."""
        e = np.degrees(self.rotations[label].as_euler("ZYX"))
        return float(e[2]), float(e[1]), float(e[0])


def _flu(s: Stream, v: FloatArray | None) -> FloatArray | None:
    return None if v is None else rotate(flu_from_axes(s.sensor_axes), v)


def _up_in_sensor(s: Stream, where: NDArray[np.bool_] | None = None) -> FloatArray | None:
    """The earth's up in FLU sensor axes from a stream's orientation (no mounting); with ``where``,
    only at those samples (NaN elsewhere)."""
    if s.quat is None or s.reference_frame == "unknown":
        return None
    sel = np.ones(s.t.size, dtype=bool) if where is None else where
    out = np.full((s.t.size, 3), np.nan)
    if sel.any():
        q = earth_from_body(
            np.asarray(s.quat)[sel], reference_frame=s.reference_frame, sensor_axes=s.sensor_axes
        )
        out[sel] = rotate(invert(q), np.array([0.0, 0.0, 1.0]))
    return out


def _stills(drive: DriveSpec, t: FloatArray, vehicle: Stream, rate_hz: float) -> tuple[list[Span], str]:
    if drive.stills:
        return list(drive.stills), "declared in the manifest"
    spans = detect_stills(
        t,
        _flu(vehicle, vehicle.acc),
        _flu(vehicle, vehicle.gyr),
        rate_hz=rate_hz,
        speed_m_s=vehicle_speed(vehicle),
        up_in_sensor=_up_in_sensor(vehicle),
    )
    return spans, "detected on the vehicle IMU"


def _estimate(
    spec: StreamSpec,
    s: Stream,
    t: FloatArray,
    rate_hz: float,
    stills: list[Span],
    up_body: FloatArray | None,
    source_rate_hz: float | None = None,
) -> tuple[MountingEstimate, list[Finding]]:
    spans = [spec.mounting.calibration_s] if spec.mounting.calibration_s is not None else stills
    acc = _flu(s, s.acc)
    kw: dict[str, Any] = {"acc": acc, "gyr": _flu(s, s.gyr), "up_in_body": up_body, "label": spec.label}
    if acc is None:
        kw["up_in_sensor"] = _up_in_sensor(s, _inside(t, spans))
    declared = spec.mounting.kind == "calibration"
    if spec.kind == "vehicle_imu" and not declared and acc is not None and finite_rows(acc).any():
        # a vehicle IMU on real roads: the drive's mean specific force checks (or replaces) the stills
        kw.update(from_drive=True, speed_m_s=vehicle_speed(s))
    est, fnd = estimate_mounting(
        t, rate_hz=rate_hz, stills=spans, declared=declared, source_rate_hz=source_rate_hz, **kw
    )
    if declared:
        est = dataclasses.replace(est, source="calibration")
    return est, fnd


def _inside(t: FloatArray, spans: list[Span]) -> NDArray[np.bool_]:
    sel = np.zeros(t.size, dtype=bool)
    for a, b in spans:
        sel |= (t >= a) & (t <= b)
    return sel


def _gravity(vehicle_acc: FloatArray, t: FloatArray, stills: list[Span]) -> float:
    sel = _inside(t, stills)
    norms = np.linalg.norm(vehicle_acc[sel], axis=1)
    norms = norms[np.isfinite(norms)]
    return float(np.mean(norms)) if norms.size >= 3 else GRAVITY_M_S2


def _body_axes(out: Mountings, label: str, spec: StreamSpec, why: str, drive_id: str) -> None:
    """A stream whose vectors are already in body axes (earth-axis data rotated with a GNSS course): the
    identity, whatever the manifest says (an ``info`` finding when it said something else)."""
    from scipy.spatial.transform import Rotation

    out.rotations[label] = Rotation.identity()
    out.specs[label] = "identity (vectors already in vehicle axes)"
    out.log.append(f"{label}: {why}: mounting identity")
    if spec.mounting.kind != "identity":
        msg = f"{why}: the manifest mounting {spec.mounting.spec!r} does not apply (identity used)"
        out.findings.append(Code.MOUNTING_NOT_APPLIED.finding(msg, drive=drive_id, stream=label))


def estimate_mountings(drive: DriveSpec, loaded: Loaded, aligned: Aligned) -> Mountings:
    """Still periods, the vehicle IMU's mounting first, then every head sensor's (see the module notes)."""
    t, fs = aligned.t, aligned.rate_hz
    vehicle = aligned.streams["vehicle_imu"]
    stills, how = _stills(drive, t, vehicle, fs)
    out = Mountings({}, {}, {}, stills, 0.0)
    out.log.append(f"still periods {how}: " + (", ".join(f"{a:.2f}–{b:.2f} s" for a, b in stills) or "none"))
    up_body: FloatArray | None = None
    for label, s in aligned.streams.items():
        spec = loaded.specs[label]
        out.specs[label] = spec.mounting.spec
        if label in loaded.body_axes:
            _body_axes(out, label, spec, loaded.body_axes[label], drive.id)
        elif not spec.mounting.estimate:
            out.rotations[label] = spec.mounting.rotation()
        else:
            raw = loaded.streams.get(label)
            est, fnd = _estimate(
                spec,
                s,
                t,
                fs,
                stills,
                None if label == "vehicle_imu" else up_body,
                float(raw.rate_hz) if raw is not None and raw.n_samples > 1 else None,
            )
            out.findings.extend(with_context(fnd, drive=drive.id, stream=label, role=spec.role))
            out.rotations[label] = est.rotation()
            out.estimates[label] = est
            out.log.append(
                f"{label}: mounting estimated (tilt from {est.source}, {len(est.stills_s)} still period(s); "
                f"yaw from {est.yaw_source or 'nothing'}): roll {est.roll_deg:+.2f}°, pitch "
                f"{est.pitch_deg:+.2f}°, yaw {est.yaw_deg:+.2f}° (spread {est.spread_deg:.2f}°, residual "
                f"against the drive's mean specific force {est.residual_deg:.2f}°)"
            )
        if label == "vehicle_imu":
            acc_v = body_vectors(s.acc, body_from_sensor=out.rotations[label], sensor_axes=s.sensor_axes)
            out.vehicle_acc = acc_v
            if acc_v is not None:
                up_body = acc_v
                out.gravity_m_s2 = _gravity(acc_v, t, stills)
    if not out.gravity_m_s2:
        out.gravity_m_s2 = GRAVITY_M_S2
    out.log.append(
        f"local gravity {out.gravity_m_s2:.4f} m/s² (mean |f| of the vehicle IMU in the still periods)"
    )
    return out
