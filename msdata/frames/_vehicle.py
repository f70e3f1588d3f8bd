"""The vehicle frames of a drive (:class:`VehicleFrames`, :func:`compute_vehicle_frames`), the vehicle's
speed and course, and earth-axis vectors turned into sensor or vehicle axes."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata._arrays import finite_rows
from msdata.errors import Finding, ParameterError, describe
from msdata.findings import Code
from msdata.frames._axes import (
    FloatArray,
    _rot,
    body_vectors,
    earth_from_body,
    enu_from_reference,
    invert,
    roll_angle,
    rotate,
)

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

    from msdata.stream import Stream


@dataclass
class VehicleFrames:
    """Vehicle signals on the common grid (vehicle axes x fwd, y left, z up).

    Attributes
    ----------
    t
        Grid, s (vehicle timeline).
    earth_from_vehicle
        (n, 4) xyzw, ENU; NaN rows where missing.
    acc
        Specific force, (n, 3), m/s², vehicle axes (a_y > 0 = left).
    gyr
        Angular velocity, (n, 3), rad/s, vehicle axes.
    roll_rad
        Vehicle roll φ_v, rad (φ > 0 right side down); NaN when the orientation is missing.
    orientation_source
        ``"orientation"`` (recorded) or ``"level"`` (not recorded: level vehicle, yaw from the gyro).
    speed_m_s
        Speed, m/s, when the stream has a speed channel, else ``None``.
    """

    t: FloatArray
    earth_from_vehicle: FloatArray
    acc: FloatArray
    gyr: FloatArray | None
    roll_rad: FloatArray
    orientation_source: str = "orientation"
    speed_m_s: FloatArray | None = None
    findings: list[Finding] = field(default_factory=list)


def _where(where: ArrayLike | None, n: int) -> NDArray[np.bool_]:
    if where is None:
        return np.ones(n, dtype=bool)
    w = np.asarray(where, dtype=bool)
    if w.shape != (n,):
        raise ParameterError(
            describe(
                "'where' does not match the samples", field="where", expected=f"({n},)", found=str(w.shape)
            )
        )
    return w


def vehicle_speed(stream: Stream) -> FloatArray | None:
    """The speed channel of a stream, m/s (an extra named like ``speed``, or the norm of ``vel_e``/``vel_n``
    or ``vel_x``/``vel_y``), or ``None``. km/h and mph units are converted (:func:`msdata.align.
    stream_speed`)."""
    from msdata.align import stream_speed

    return stream_speed(stream)


def course_heading(stream: Stream, *, min_speed_m_s: float = 1.0) -> FloatArray | None:
    """Heading of the direction of travel from a GNSS course, rad (ENU, counter-clockwise from east), per
    sample; ``None`` when the stream has no valid course.

    The course is an extra named like ``course`` or ``bearing`` (degrees clockwise from north, as GNSS
    receivers, SensorLog's ``locationCourse(°)`` and Android's ``bearing`` give it; negative values mean
    invalid), else ``atan2(vel_n, vel_e)`` of ``vel_e``/``vel_n`` extras. Samples below
    ``min_speed_m_s`` (where the stream has a speed) are invalid: a course is noise when the car stands.
    Invalid samples take the last valid heading (the car does not turn while it stands), the first ones
    the first valid heading.
    """
    psi = None
    for k, v in stream.extras.items():
        if "course" in k.lower() or "bearing" in k.lower():
            c = np.asarray(v, dtype=np.float64)
            unit = stream.extras_units.get(k, "deg").lower()
            deg = np.degrees(c) if unit.startswith("rad") else c
            psi = np.where(np.isfinite(deg) & (deg >= 0), np.radians(90.0 - deg), np.nan)
            break
    names = {k.lower(): k for k in stream.extras}
    if psi is None and "vel_e" in names and "vel_n" in names:
        ve, vn = (np.asarray(stream.extras[names[a]], dtype=np.float64) for a in ("vel_e", "vel_n"))
        psi = np.arctan2(vn, ve)
    if psi is None:
        return None
    speed = vehicle_speed(stream)
    if speed is not None:
        psi = np.where(np.asarray(speed) >= min_speed_m_s, psi, np.nan)
    ok = np.isfinite(psi)
    if not ok.any():
        return None
    idx = np.where(ok, np.arange(psi.size), 0)
    np.maximum.accumulate(idx, out=idx)
    held = psi[idx]
    held[: int(np.argmax(ok))] = psi[int(np.argmax(ok))]
    return np.asarray(held, dtype=np.float64)


def earth_vectors_to_sensor(
    vectors: ArrayLike, reference_from_sensor: ArrayLike, *, reference_frame: str
) -> FloatArray:
    """Vectors given in the earth frame of an orientation back in the sensor's axes, (n, 3).

    ``v_sensor = reference_from_sensor⁻¹ · v_reference`` per sample: exact for any reference whose vectors
    and orientation share the frame, including ``"ZUP"`` (its arbitrary heading cancels). NaN where the
    orientation is missing.
    """
    if reference_frame == "unknown":
        raise ParameterError(
            describe(
                "earth-axis vectors in an unknown reference frame",
                field="reference_frame",
                expected="'ENU', 'NWU', 'NED' or 'ZUP', the frame of both the vectors and the orientation",
                found="'unknown'",
                fix="set reference_frame in the sensor's manifest entry",
            )
        )
    return rotate(invert(np.asarray(reference_from_sensor, dtype=np.float64)), vectors)


def earth_vectors_to_vehicle(
    vectors: ArrayLike, heading_rad: ArrayLike, *, reference_frame: str
) -> FloatArray:
    """Vectors in an earth frame with a true heading (``"ENU"``, ``"NWU"``, ``"NED"``) in the axes of a level
    vehicle heading ``heading_rad`` (ENU, counter-clockwise from east): ``Rz(−ψ) · enu_from_reference · v``.

    x is the direction of travel, y its left, z up; the vehicle's own roll and pitch are not known here,
    so a roll φ leaves a_y short of the vehicle-axes value by ``a(1 − cos φ) − g sin φ``.
    """
    if reference_frame not in ("ENU", "NWU", "NED"):
        raise ParameterError(
            describe(
                "a GNSS course needs vectors in a frame with a true heading",
                field="reference_frame",
                expected="'ENU', 'NWU' or 'NED'",
                found=repr(reference_frame),
            )
        )
    enu = rotate(enu_from_reference(reference_frame), vectors)
    psi = np.asarray(heading_rad, dtype=np.float64)
    return rotate(_rot().from_euler("z", -psi[:, None]), enu)


def compute_vehicle_frames(
    stream: Stream,
    *,
    vehicle_from_sensor: Rotation | None = None,
    sensor_axes: str | None = None,
    where: ArrayLike | None = None,
    acc: FloatArray | None = None,
) -> VehicleFrames:
    """Vehicle axes signals from the (resampled) vehicle IMU stream.

    ``acc``/``gyr`` are rotated by ``vehicle_from_sensor · flu_from_axes``; the orientation becomes
    ``earth_from_vehicle`` (:func:`earth_from_body`). Without an orientation (the load stage estimates
    one from acc + gyro where it can, :mod:`msdata.ahrs`) the vehicle is taken as level with the
    heading integrated from the yaw rate (finding ``vehicle_orientation``):
    the vehicle roll is then unknown (NaN) and the head roll relative to the vehicle is relative to
    the level. ``where`` (boolean per sample) limits the recorded-orientation outputs to those samples
    (NaN elsewhere), to save work where they are not needed. ``acc``: the stream's acceleration already
    rotated this way (as the mountings stage does, :class:`msdata.pipeline.mountings.Mountings`), used as
    it is instead of being rotated again.
    """
    R = _rot()
    axes = sensor_axes or stream.sensor_axes
    m = vehicle_from_sensor if vehicle_from_sensor is not None else R.identity()
    findings: list[Finding] = []
    t = np.asarray(stream.t)
    if stream.acc is None:
        raise stream.missing(
            "the vehicle IMU has no acceleration", field="acc", expected="specific force (m/s²)"
        )
    if acc is None:
        acc = body_vectors(stream.acc, body_from_sensor=m, sensor_axes=axes)
    assert acc is not None
    gyr = body_vectors(stream.gyr, body_from_sensor=m, sensor_axes=axes)
    source = "orientation"
    if (
        stream.quat is not None
        and finite_rows(np.asarray(stream.quat)).any()
        and stream.reference_frame != "unknown"
    ):
        q, roll = _recorded_orientation(stream, t, m, axes, where)
    else:
        source = "level"
        q, roll, finding = _level_orientation(stream, t, gyr)
        findings.append(finding)
    return VehicleFrames(t, q, acc, gyr, roll, source, vehicle_speed(stream), findings)


def _recorded_orientation(
    stream: Stream, t: FloatArray, m: Rotation, axes: str, where: ArrayLike | None
) -> tuple[FloatArray, FloatArray]:
    """``earth_from_vehicle`` ((n, 4) xyzw, ENU) and the vehicle roll (rad) from the stream's recorded
    orientation (:func:`earth_from_body`), on the samples within ``where`` that have one, NaN elsewhere."""
    sel = _where(where, t.size) & finite_rows(np.asarray(stream.quat))
    q = np.full((t.size, 4), np.nan)
    roll = np.full(t.size, np.nan)
    if sel.any():
        q[sel] = earth_from_body(
            np.asarray(stream.quat)[sel],
            reference_frame=stream.reference_frame,
            body_from_sensor=m,
            sensor_axes=axes,
        )
        roll[sel] = roll_angle(q[sel])
    return q, roll


def _level_orientation(
    stream: Stream, t: FloatArray, gyr: FloatArray | None
) -> tuple[FloatArray, FloatArray, Finding]:
    """``earth_from_vehicle`` of a level vehicle ((n, 4) xyzw) whose heading integrates the yaw rate (rad/s,
    vehicle axes; 0 without a gyro), an unknown (NaN) roll and the ``vehicle_orientation`` finding."""
    yaw_rate = np.nan_to_num(gyr[:, 2]) if gyr is not None else np.zeros(t.size)
    yaw = np.concatenate([[0.0], np.cumsum(0.5 * (yaw_rate[1:] + yaw_rate[:-1]) * np.diff(t))])
    yaw = np.where(np.isfinite(yaw), yaw, 0.0)
    q = np.asarray(_rot().from_euler("Z", yaw[:, None]).as_quat(), dtype=np.float64)
    roll = np.full(t.size, np.nan)
    why = "no orientation" if stream.quat is None else "an orientation in an unknown reference frame"
    has_yaw = gyr is not None and bool(np.isfinite(gyr[:, 2]).any())
    heading = "the heading integrated from the yaw rate" if has_yaw else "a constant heading (no yaw rate)"
    finding = Code.VEHICLE_ORIENTATION.finding(
        f"the vehicle IMU has {why}: the vehicle is taken as level (roll, pitch 0) with {heading}; "
        "vehicle roll is unknown and head roll relative to the vehicle is relative to the level",
        source="vehicle_imu",
        severity=None if has_yaw else "info",
    )
    return q, roll, finding
