"""The head frames of one role (:class:`HeadFrames`, :func:`compute_head_frames`): the head orientation on
the vehicle IMU's heading reference, head roll absolute and relative to the vehicle, head ω and the GIA
in head axes; and those of a head rigid with the car (:func:`compute_rigid_head_frames`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata._arrays import finite_rows
from msdata.errors import Finding, ParameterError, describe
from msdata.findings import Code
from msdata.frames._axes import (
    _IDENTITY,
    FloatArray,
    _rot,
    body_vectors,
    compose,
    earth_from_body,
    invert,
    roll_angle,
    rotate,
)
from msdata.frames._motion import _heading_offset_on_subgrid, _yaw_rotation, angular_velocity_from_orientation
from msdata.frames._vehicle import VehicleFrames, _where

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

    from msdata.stream import Stream


@dataclass
class HeadFrames:
    """Head signals of one role on the common grid (head axes x fwd, y left, z up).

    Attributes
    ----------
    earth_from_head
        (n, 4) xyzw, ENU, on the vehicle IMU's heading reference (heading offset removed).
    vehicle_from_head
        (n, 4) xyzw: head orientation relative to the vehicle.
    roll_rad, roll_rel_rad
        Head roll φ_h w.r.t. the earth vertical and relative to the vehicle, rad (φ > 0 right side down).
    omega
        Head angular velocity, (n, 3), rad/s, head axes.
    f
        GIA (specific force, gravity included), (n, 3), m/s², head axes.
    heading_offset_rad
        δ(t) applied to the head sensor's heading, rad.
    omega_source, f_source
        ``"gyro"`` / ``"orientation"`` / ``"none"`` (:func:`compute_rigid_head_frames`);
        ``"vehicle"`` / ``"head_acc"``.
    """

    t: FloatArray
    earth_from_head: FloatArray
    vehicle_from_head: FloatArray
    roll_rad: FloatArray
    roll_rel_rad: FloatArray
    omega: FloatArray
    f: FloatArray
    heading_offset_rad: FloatArray
    omega_source: str
    f_source: str
    findings: list[Finding] = field(default_factory=list)


@dataclass(frozen=True)
class _HeadSensor:
    """The head orientation sensor as :func:`compute_head_frames` works on it: the grid ``t`` (s) and its
    median step ``dt`` (s), the mounting ``m`` (``head_from_sensor``, FLU sensor axes) and the file's
    sensor ``axes``, the samples ``sel`` with a valid orientation (and within ``where``) and ``q_raw``:
    ``earth_from_head`` (ENU, (n, 4) xyzw, NaN outside ``sel``) still on the head sensor's own heading
    reference (no heading offset applied)."""

    t: FloatArray
    dt: float
    m: Rotation
    axes: str
    sel: NDArray[np.bool_]
    q_raw: FloatArray

    @property
    def rate(self) -> float:
        """Grid rate, Hz."""
        return 1.0 / self.dt


def _check_head_orientation(orientation: Stream) -> str:
    """The earth reference frame of the head orientation stream; a stream without an orientation or with
    an ``"unknown"`` frame raises :class:`ParameterError`."""
    if orientation.quat is None:
        raise orientation.missing(
            "head orientation stream has no orientation",
            field="orientation",
            expected="quaternions or Euler angles",
            error=ParameterError,
        )
    frame = orientation.reference_frame
    if frame == "unknown":
        raise ParameterError(
            describe(
                "head orientation has an unknown earth reference frame",
                file=orientation.source or orientation.name,
                field="reference_frame",
                expected="'ENU', 'NWU', 'NED' or 'ZUP' (z up, heading arbitrary)",
                found="'unknown'",
                fix="set reference_frame in the sensor's manifest entry (InterSense: 'NED')",
            )
        )
    return frame


def _head_sensor(
    orientation: Stream, head_from_sensor: Rotation | None, sensor_axes: str | None, where: ArrayLike | None
) -> _HeadSensor:
    """The head sensor's ``earth_from_head`` on its own heading reference (:func:`earth_from_body`: the
    file's reference frame turned to ENU, its sensor axes to FLU, the mounting removed), on the samples
    within ``where`` that have a valid orientation; the mounting defaults to the identity."""
    frame = _check_head_orientation(orientation)
    axes = sensor_axes or orientation.sensor_axes
    m = head_from_sensor if head_from_sensor is not None else _rot().identity()
    t = np.asarray(orientation.t)
    n = t.size
    dt = float(np.median(np.diff(t)))
    quat = np.asarray(orientation.quat)
    sel = _where(where, n) & finite_rows(quat)
    q_raw = np.full((n, 4), np.nan)
    if sel.any():
        q_raw[sel] = earth_from_body(quat[sel], reference_frame=frame, body_from_sensor=m, sensor_axes=axes)
    return _HeadSensor(t, dt, m, axes, sel, q_raw)


def _estimated_heading_offset(
    head: _HeadSensor, vehicle: VehicleFrames, window_s: float, label: str
) -> tuple[FloatArray, list[Finding]]:
    """δ(t), rad, per sample, that puts the head sensor's heading on the vehicle IMU's:
    ``Rz(δ) · earth_from_head``, δ the circular mean of ψ_vehicle − ψ_head over ``window_s``
    (:func:`_heading_offset_on_subgrid`; NaN where it has too few samples). A ``heading_offset`` finding
    (info, source ``label``) gives its mean and its spread (°) when δ is anywhere known."""
    delta = _heading_offset_on_subgrid(head.q_raw, vehicle.earth_from_vehicle, head.rate, window_s)
    d_ok = np.isfinite(delta)
    if not d_ok.any():
        return delta, []
    ud = np.unwrap(delta[d_ok])
    finding = Code.HEADING_OFFSET.finding(
        f"heading offset between the head sensor and the vehicle IMU: mean "
        f"{np.degrees(np.angle(np.mean(np.exp(1j * delta[d_ok])))):+.1f}°, varying by "
        f"{np.degrees(np.ptp(ud)):.1f}° over the drive ({window_s:g} s window; head "
        "assumed to face forward on average)",
        source=label,
    )
    return delta, [finding]


def _given_heading_offset(heading_offset_rad: ArrayLike, n: int) -> FloatArray:
    """δ(t) given by the caller, rad, one per sample (same sign as :func:`estimate_heading_offset`); another
    shape than ``(n,)`` raises :class:`ParameterError`."""
    delta = np.asarray(heading_offset_rad, dtype=np.float64)
    if delta.shape != (n,):
        raise ParameterError(
            describe(
                "heading offset does not match the samples",
                field="heading_offset_rad",
                expected=f"({n},)",
                found=str(delta.shape),
            )
        )
    return delta


def _head_orientations(
    q_raw: FloatArray, earth_from_vehicle: FloatArray, delta: FloatArray, sel: NDArray[np.bool_]
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``earth_from_head = Rz(δ) · q_raw`` (ENU, on the vehicle IMU's heading reference), ``vehicle_from_head
    = earth_from_vehicle⁻¹ · earth_from_head`` ((n, 4) xyzw) and their rolls φ_h (earth vertical) and
    φ_rel (relative to the vehicle), rad, φ > 0 right side down; on ``sel``, NaN elsewhere."""
    n = q_raw.shape[0]
    q_head = np.full((n, 4), np.nan)
    q_rel = np.full((n, 4), np.nan)
    roll = np.full(n, np.nan)
    roll_rel = np.full(n, np.nan)
    if sel.any():
        q_head[sel] = compose(_yaw_rotation(delta[sel]), q_raw[sel])
        q_rel[sel] = compose(invert(earth_from_vehicle[sel]), q_head[sel])
        roll[sel] = roll_angle(q_head[sel])
        roll_rel[sel] = roll_angle(q_rel[sel])
    return q_head, q_rel, roll, roll_rel


def _head_omega(orientation: Stream, head: _HeadSensor, sel: NDArray[np.bool_]) -> tuple[FloatArray, str]:
    """Head ω, (n, 3), rad/s, head axes, and its source: the sensor's gyro rotated by the mounting
    (``"gyro"``, every sample), else :func:`angular_velocity_from_orientation` of ``q_raw`` on ``sel``
    (``"orientation"``; NaN elsewhere and across gaps over 1.5 grid steps). ``q_raw`` has no heading offset:
    body-axes ω does not depend on a constant earth-side rotation."""
    if orientation.gyr is not None:
        omega = body_vectors(orientation.gyr, body_from_sensor=head.m, sensor_axes=head.axes)
        assert omega is not None
        return omega, "gyro"
    omega = np.full((head.t.size, 3), np.nan)
    if sel.sum() >= 2:
        omega[sel] = angular_velocity_from_orientation(head.t[sel], head.q_raw[sel], max_dt_s=1.5 * head.dt)
    return omega, "orientation"


def _gia_from_head_acc(
    head_acc: Stream | None, head_from_acc_sensor: Rotation | None, acc_sensor_axes: str | None
) -> FloatArray:
    """GIA f, (n, 3), m/s², head axes, from the head accelerometer rotated by its mounting
    (``head_from_acc_sensor``, FLU sensor axes); no head accelerometer raises :class:`ParameterError`."""
    if head_acc is None or head_acc.acc is None:
        raise ParameterError(
            describe(
                "GIA from the head accelerometer asked for, but there is none",
                field="gia_source",
                expected="a head_acc stream for this role",
                found="none",
                fix="use gia_source = 'vehicle' or add the head accelerometer to the drive",
            )
        )
    fa = body_vectors(
        head_acc.acc,
        body_from_sensor=head_from_acc_sensor,
        sensor_axes=acc_sensor_axes or head_acc.sensor_axes,
    )
    assert fa is not None
    return fa


def _head_gia(
    gia_source: str,
    vehicle: VehicleFrames,
    q_rel: FloatArray,
    sel: NDArray[np.bool_],
    head_acc: Stream | None,
    head_from_acc_sensor: Rotation | None,
    acc_sensor_axes: str | None,
) -> tuple[FloatArray, str]:
    """GIA f (specific force, gravity included), (n, 3), m/s², head axes, and its source:
    ``head_from_vehicle · f_vehicle`` on ``sel``, NaN elsewhere (``"vehicle"``, with ``q_rel`` =
    ``vehicle_from_head``), or :func:`_gia_from_head_acc` (``"head_acc"``); another source raises
    :class:`ParameterError`."""
    if gia_source == "vehicle":
        f = np.full((q_rel.shape[0], 3), np.nan)
        if sel.any():
            f[sel] = rotate(invert(q_rel[sel]), vehicle.acc[sel])
        return f, "vehicle"
    if gia_source == "head_acc":
        return _gia_from_head_acc(head_acc, head_from_acc_sensor, acc_sensor_axes), "head_acc"
    raise ParameterError(
        describe(
            "unknown GIA source",
            field="gia_source",
            expected="'vehicle' or 'head_acc'",
            found=repr(gia_source),
        )
    )


def compute_head_frames(
    vehicle: VehicleFrames,
    orientation: Stream,
    *,
    head_from_sensor: Rotation | None = None,
    sensor_axes: str | None = None,
    head_acc: Stream | None = None,
    head_from_acc_sensor: Rotation | None = None,
    acc_sensor_axes: str | None = None,
    gia_source: Literal["vehicle", "head_acc"] = "vehicle",
    heading_window_s: float = 30.0,
    heading_offset_rad: ArrayLike | None = None,
    where: ArrayLike | None = None,
    label: str = "head",
) -> HeadFrames:
    """Head frames of one role from the resampled head streams and the vehicle frames.

    1. ``earth_from_head`` from the head orientation sensor (:func:`earth_from_body`); its heading
       is put on the vehicle IMU's heading reference with δ(t) (:func:`estimate_heading_offset`).
    2. Head roll φ_h (earth vertical) and ``vehicle_from_head = earth_from_vehicle⁻¹ · earth_from_head``
       with its roll (relative roll).
    3. ω in head axes: the sensor's gyro rotated by the mounting when present, else
       :func:`angular_velocity_from_orientation` of the (uncorrected) head orientation.
    4. f in head axes: ``head_from_vehicle · f_vehicle`` (``gia_source="vehicle"``, what the paper does)
       or the head accelerometer rotated by its mounting (``"head_acc"``).

    ``heading_offset_rad`` gives δ(t) (one per sample) instead of estimating it here; ``where`` (boolean
    per sample) limits the orientation-dependent outputs to those samples (NaN elsewhere). Both let a
    caller estimate δ on the whole drive and compute the frames only where they are used.
    """
    head = _head_sensor(orientation, head_from_sensor, sensor_axes, where)
    findings: list[Finding] = []
    if heading_offset_rad is None:
        delta, findings = _estimated_heading_offset(head, vehicle, heading_window_s, label)
    else:
        delta = _given_heading_offset(heading_offset_rad, head.t.size)
    sel = head.sel & np.isfinite(delta)
    q_head, q_rel, roll, roll_rel = _head_orientations(head.q_raw, vehicle.earth_from_vehicle, delta, sel)
    omega, omega_source = _head_omega(orientation, head, sel)
    f, f_source = _head_gia(gia_source, vehicle, q_rel, sel, head_acc, head_from_acc_sensor, acc_sensor_axes)
    return HeadFrames(
        head.t, q_head, q_rel, roll, roll_rel, omega, f, delta, omega_source, f_source, findings
    )


def compute_rigid_head_frames(vehicle: VehicleFrames) -> HeadFrames:
    """Head frames of a head that moves rigidly with the car (the passive extreme, or a rig without head
    sensors): head axes = vehicle axes.

    ``earth_from_head = earth_from_vehicle``, ``vehicle_from_head`` the identity, head roll φ_h = the
    vehicle roll φ_v (NaN where the vehicle orientation is unknown), relative roll 0, ω = the vehicle gyro
    (vehicle axes, ``omega_source`` ``"gyro"``; without a gyro, from a recorded vehicle orientation,
    ``"orientation"``; with neither, NaN and ``"none"``: a level vehicle's constant heading is no
    measurement of ω), f = the vehicle specific force, no heading offset.
    """
    n = vehicle.t.size
    if vehicle.gyr is not None:
        omega, source = np.array(vehicle.gyr, dtype=np.float64), "gyro"
    elif vehicle.orientation_source == "orientation":
        omega = angular_velocity_from_orientation(vehicle.t, vehicle.earth_from_vehicle)
        source = "orientation"
    else:
        omega, source = np.full((n, 3), np.nan), "none"
    valid = np.isfinite(vehicle.roll_rad)
    return HeadFrames(
        vehicle.t,
        np.array(vehicle.earth_from_vehicle, dtype=np.float64),
        np.tile(_IDENTITY, (n, 1)),
        np.array(vehicle.roll_rad, dtype=np.float64),
        np.where(valid, 0.0, np.nan),
        omega,
        np.array(vehicle.acc, dtype=np.float64),
        np.where(valid, 0.0, np.nan),
        source,
        "vehicle",
    )
