"""Head and vehicle frames: orientation w.r.t. the earth vertical and the vehicle, head roll, head ω,
and the gravito-inertial acceleration (GIA) in head axes.

All rotations are SciPy ``Rotation`` objects (or (n, 4) scalar-last quaternion arrays with NaN rows
for missing samples) named ``target_from_source``. Axes: vehicle and head x forward, y left, z up;
earth ENU. Roll φ is the third angle of the intrinsic Z-Y-X (yaw-pitch-roll) decomposition of
``earth_from_body``: the rotation of the body's y axis about its own x axis away from the horizontal,
φ > 0 = right-hand about +x = right side down, left side up (``docs/session.md`` §4).

Chain for a head orientation sensor whose file gives ``reference_from_sensor`` (ENU, NWU or NED)::

    earth_from_head = enu_from_reference · reference_from_sensor · flu_from_axes⁻¹ · head_from_sensor⁻¹

(``flu_from_axes`` turns x fwd / y right / z down sensor axes, e.g. InterSense, into x fwd / y left /
z up; ``head_from_sensor`` is the manifest mounting in FLU sensor axes.)
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.errors import Finding, ParameterError, describe
from msdata.findings import Code

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

    from msdata.stream import Stream

__all__ = [
    "GRAVITY_M_S2",
    "HeadFrames",
    "MountingEstimate",
    "VehicleFrames",
    "angular_velocity_from_orientation",
    "body_vectors",
    "compose",
    "compute_head_frames",
    "compute_rigid_head_frames",
    "compute_vehicle_frames",
    "course_heading",
    "detect_still",
    "detect_stills",
    "earth_from_body",
    "earth_vectors_to_sensor",
    "earth_vectors_to_vehicle",
    "enu_from_reference",
    "estimate_heading_offset",
    "estimate_mounting",
    "flu_from_axes",
    "invert",
    "roll_angle",
    "rotate",
    "vehicle_speed",
    "yaw_angle",
]

GRAVITY_M_S2 = 9.80665
FloatArray = NDArray[np.float64]
_IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


# ====================================================================== NaN-aware rotation helpers
def _rot() -> type[Rotation]:
    from scipy.spatial.transform import Rotation

    return Rotation


def _valid(q: FloatArray) -> NDArray[np.bool_]:
    return np.all(np.isfinite(q), axis=1)


def _as_quat(r: Rotation | ArrayLike) -> FloatArray:
    R = _rot()
    if isinstance(r, R):
        q = np.asarray(r.as_quat(), dtype=np.float64)
        return q.reshape(-1, 4)
    return np.asarray(r, dtype=np.float64).reshape(-1, 4)


def _from_valid(q: FloatArray) -> tuple[Rotation, NDArray[np.bool_]]:
    """Rotation of all rows (invalid rows replaced by the identity) and the validity mask.

    A single row gives a single (broadcasting) rotation.
    """
    ok = _valid(q)
    qq = np.where(ok[:, None], q, _IDENTITY)
    if qq.shape[0] == 1:
        return _rot().from_quat(qq[0]), ok
    return _rot().from_quat(qq), ok


def compose(*rotations: Rotation | ArrayLike) -> FloatArray:
    """Product ``r1 · r2 · …`` (apply the last first) of rotations or (n, 4) xyzw arrays with NaN rows.

    Single rotations broadcast against arrays; a NaN row in any factor gives a NaN row.

    >>> from scipy.spatial.transform import Rotation as R
    >>> q = compose(R.from_euler("z", 90, degrees=True), np.array([[0, 0, 0, 1.0], [np.nan] * 4]))
    >>> np.round(q[0], 6).tolist(), bool(np.isnan(q[1]).all())
    ([0.0, 0.0, 0.707107, 0.707107], True)
    """
    qs = [_as_quat(r) for r in rotations]
    n = max(q.shape[0] for q in qs)
    # merge neighbouring single rotations and drop identities first: every product with a stack
    # costs a pass over all samples
    merged: list[FloatArray] = []
    for q in qs:
        if q.shape[0] == 1 and merged and merged[-1].shape[0] == 1:
            merged[-1] = np.asarray((_rot().from_quat(merged[-1][0]) * _rot().from_quat(q[0])).as_quat())[
                None, :
            ]
        else:
            merged.append(q)
    ident = [
        q.shape[0] == 1 and bool(np.all(np.isfinite(q))) and abs(abs(q[0, 3]) - 1.0) < 1e-15 for q in merged
    ]
    kept = [q for q, i in zip(merged, ident, strict=True) if not i] or [merged[0]]
    ok = np.ones(n, dtype=bool)
    out: Rotation | None = None
    for q in kept:
        r, v = _from_valid(q)
        ok &= v if v.size == n else bool(v.all())
        out = r if out is None else out * r
    assert out is not None
    res = np.array(out.as_quat(), dtype=np.float64).reshape(-1, 4)
    if res.shape[0] != n:
        res = np.broadcast_to(res, (n, 4)).copy()
    res[~ok] = np.nan
    return res


def rotate(rotation: Rotation | ArrayLike, vectors: ArrayLike) -> FloatArray:
    """Apply rotations (Rotation or (n, 4) xyzw array, NaN rows allowed) to vectors, shape (n, 3).

    One rotation broadcasts over many vectors and one vector over many rotations; a NaN rotation or
    vector gives a NaN row, except that one rotation applied to a vector with some NaN (unrecorded)
    components leaves NaN only in the components those feed (:func:`_rotate_partial`).
    """
    v = np.asarray(vectors, dtype=np.float64).reshape(-1, 3)
    q = _as_quat(rotation)
    r, ok = _from_valid(q)
    vok = np.all(np.isfinite(v), axis=1)
    out = np.asarray(r.apply(np.where(vok[:, None], v, 0.0)), dtype=np.float64).reshape(-1, 3)
    n = out.shape[0]
    bad = ~(np.broadcast_to(ok, (n,)) if ok.size in (1, n) else ok) | ~np.broadcast_to(vok, (n,))
    out[bad] = np.nan
    partial = ~vok & np.any(np.isfinite(v), axis=1)
    if q.shape[0] == 1 and ok.all() and partial.any():
        out[partial] = _rotate_partial(r.as_matrix().reshape(3, 3), v[partial])
    return out


def _rotate_partial(m: FloatArray, v: FloatArray) -> FloatArray:
    """``m @ v`` for vectors with unrecorded (NaN) components: an output component is NaN only when a
    NaN input component contributes to it (so a rotation that keeps the z axis keeps x and y of a
    vector without z)."""
    nan = ~np.isfinite(v)
    out = np.where(nan, 0.0, v) @ m.T
    out[(nan.astype(np.float64) @ (np.abs(m.T) > 1e-12).astype(np.float64)) > 0] = np.nan
    return np.asarray(out, dtype=np.float64)


def invert(q: Rotation | ArrayLike) -> FloatArray:
    """Inverse rotations as an (n, 4) xyzw array (NaN rows kept)."""
    q = _as_quat(q)
    r, ok = _from_valid(q)
    out = np.asarray(r.inv().as_quat(), dtype=np.float64).reshape(-1, 4)
    out[~ok] = np.nan
    return out


def _euler_zyx(q: FloatArray) -> FloatArray:
    r, ok = _from_valid(q)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock at ±90° pitch
        e = np.asarray(r.as_euler("ZYX"), dtype=np.float64).reshape(-1, 3)
    e[~ok] = np.nan
    return e


def roll_angle(earth_from_body: Rotation | ArrayLike) -> FloatArray:
    """Roll φ of a body w.r.t. the earth vertical, rad: the X angle of the intrinsic Z-Y-X decomposition.

    φ > 0 is a right-hand rotation about the body's +x (forward) axis: right side down, left side up.
    It is the rotation about the body's own x axis that takes its y axis out of the horizontal plane
    (``atan2(y_b·up, z_b·up)``), so it depends neither on the heading nor on the pitch. NaN rows give
    NaN.

    >>> from scipy.spatial.transform import Rotation as R
    >>> r = R.from_euler("ZYX", [[40, 15, 10]], degrees=True)   # yaw 40°, pitch 15°, roll 10°
    >>> round(float(np.degrees(roll_angle(r))[0]), 9)
    10.0
    """
    return _euler_zyx(_as_quat(earth_from_body))[:, 2]


def yaw_angle(earth_from_body: Rotation | ArrayLike) -> FloatArray:
    """Yaw (heading) ψ, rad, counter-clockwise from the reference x axis seen from above (Z of Z-Y-X)."""
    return _euler_zyx(_as_quat(earth_from_body))[:, 0]


# ====================================================================== reference frames and axes
def enu_from_reference(frame: str) -> Rotation:
    """Rotation ``enu_from_<frame>`` for an earth frame ``"ENU"``, ``"NWU"``, ``"NED"`` or ``"ZUP"``.

    NED (north, east, down): x_E = y_N... i.e. E = NED y, N = NED x, U = −NED z.
    NWU (north, west, up): E = −W, N = N, U = U (90° about z).
    ZUP (z up, heading arbitrary): identity, i.e. taken as ENU with an unknown constant heading; the
    vertical (roll, pitch, gravity) is exact, headings are only meaningful relative to each other.

    >>> np.round(enu_from_reference("NED").apply([1.0, 0.0, 0.0]), 12).tolist()   # north
    [0.0, 1.0, 0.0]
    """
    R = _rot()
    mats = {
        "ENU": np.eye(3),
        "ZUP": np.eye(3),
        "NED": np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]),
        "NWU": np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
    }
    if frame not in mats:
        raise ParameterError(
            describe(
                "unknown earth reference frame",
                field="reference_frame",
                expected="'ENU', 'NWU', 'NED' or 'ZUP' (z up, heading arbitrary)",
                found=repr(frame),
                fix="set reference_frame in the sensor's manifest entry",
            )
        )
    return R.from_matrix(mats[frame])


def flu_from_axes(axes: str) -> Rotation:
    """Rotation from a sensor-axes convention to x forward / y left / z up.

    ``"FLU"`` (or ``"unknown"``, taken as FLU) → identity; ``"FRD"`` (x fwd, y right, z down) → 180°
    about x.
    """
    R = _rot()
    if axes in ("FLU", "unknown"):
        return R.identity()
    if axes == "FRD":
        return R.from_matrix(np.diag([1.0, -1.0, -1.0]))
    raise ParameterError(
        describe("unknown sensor axes", field="sensor_axes", expected="'FLU' or 'FRD'", found=repr(axes))
    )


def earth_from_body(
    reference_from_sensor: Rotation | ArrayLike,
    *,
    reference_frame: str,
    body_from_sensor: Rotation | None = None,
    sensor_axes: str = "FLU",
) -> FloatArray:
    """``enu_from_body`` from a sensor's ``reference_from_sensor`` orientation, (n, 4) xyzw (NaN rows kept).

    ``earth_from_body = enu_from_reference · reference_from_sensor · flu_from_axes⁻¹ · body_from_sensor⁻¹``.

    Parameters
    ----------
    reference_from_sensor
        Sensor orientation in its reference frame.
    reference_frame
        ``"ENU"``, ``"NWU"`` or ``"NED"``.
    body_from_sensor
        Mounting (head_from_sensor / vehicle_from_sensor) in FLU sensor axes; identity when ``None``.
    sensor_axes
        ``"FLU"`` or ``"FRD"``: the axes the stored orientation refers to.
    """
    R = _rot()
    m = body_from_sensor if body_from_sensor is not None else R.identity()
    return compose(
        enu_from_reference(reference_frame),
        reference_from_sensor,
        flu_from_axes(sensor_axes).inv(),
        m.inv(),
    )


def body_vectors(
    vectors: ArrayLike | None, *, body_from_sensor: Rotation | None = None, sensor_axes: str = "FLU"
) -> FloatArray | None:
    """Sensor-axes vectors (acc, gyr) in body axes: ``body_from_sensor · flu_from_axes · v``."""
    if vectors is None:
        return None
    R = _rot()
    m = body_from_sensor if body_from_sensor is not None else R.identity()
    return rotate(m * flu_from_axes(sensor_axes), vectors)


# ====================================================================== derived quantities
def angular_velocity_from_orientation(
    t: ArrayLike, earth_from_body: Rotation | ArrayLike, *, max_dt_s: float | None = None
) -> FloatArray:
    """Angular velocity in body axes from an orientation time series, rad/s, shape (n, 3).

    Between samples k and k+1 the body-frame increment ``R_k⁻¹ R_{k+1}`` is a rotation by the
    rotation vector ``ω_{k+½}·Δt`` about body axes (exact for a constant ω over the interval), so
    ``ω_{k+½} = rotvec(R_k⁻¹ R_{k+1}) / Δt`` at the midpoints. The midpoint values are put back on
    the samples by linear interpolation (the mean of the two neighbouring intervals; the end samples
    take their one interval). NaN orientations, and intervals longer than ``max_dt_s`` (default 1.5 ×
    the median interval: gaps), give NaN around them.

    >>> from scipy.spatial.transform import Rotation as R
    >>> t = np.arange(5) * 0.01
    >>> rot = R.from_rotvec(np.outer(t, [0.0, 0.0, 0.5]))   # 0.5 rad/s about z
    >>> np.round(angular_velocity_from_orientation(t, rot)[2], 9).tolist()
    [0.0, 0.0, 0.5]
    """
    tt = np.asarray(t, dtype=np.float64)
    q = _as_quat(earth_from_body)
    n = tt.size
    out = np.full((n, 3), np.nan)
    if n < 2:
        return out
    r, ok = _from_valid(q)
    inc = np.asarray((r[:-1].inv() * r[1:]).as_rotvec(), dtype=np.float64)
    dt = np.diff(tt)
    mid = inc / dt[:, None]
    limit = 1.5 * float(np.median(dt)) if max_dt_s is None else max_dt_s
    bad = ~(ok[:-1] & ok[1:]) | (dt > limit)
    mid[bad] = np.nan
    # a sample takes the mean of its two intervals, or the one valid interval at an edge or a gap
    left = np.vstack([np.full((1, 3), np.nan), mid])
    right = np.vstack([mid, np.full((1, 3), np.nan)])
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        out = np.nanmean(np.stack([left, right]), axis=0)
    out[~ok] = np.nan
    return out


def estimate_heading_offset(
    earth_from_head: Rotation | ArrayLike,
    earth_from_vehicle: Rotation | ArrayLike,
    *,
    rate_hz: float,
    window_s: float = 30.0,
) -> FloatArray:
    """Slowly varying heading offset δ(t) between the vehicle's and the head sensor's yaw references, rad.

    The two devices agree on the vertical (both use gravity) but not on the heading (magnetometer or
    gyro drift). Assuming the head faces forward **on average**, δ is the circular moving mean (over
    ``window_s``) of ψ_vehicle − ψ_head; ``Rz(δ) · earth_from_head`` is then the head orientation on
    the vehicle IMU's heading reference. A persistent real head yaw (e.g. a passenger looking out of
    the side window for a whole window) is absorbed too. NaN where fewer than 10 valid pairs lie in the
    window.
    """
    from scipy.ndimage import uniform_filter1d

    d = yaw_angle(earth_from_vehicle) - yaw_angle(earth_from_head)
    ok = np.isfinite(d)
    c = np.where(ok, np.cos(d), 0.0)
    s = np.where(ok, np.sin(d), 0.0)
    w = max(1, round(window_s * rate_hz))
    mc = uniform_filter1d(c, w, mode="nearest")
    ms = uniform_filter1d(s, w, mode="nearest")
    mw = uniform_filter1d(ok.astype(np.float64), w, mode="nearest")
    out = np.arctan2(ms, mc)
    out[mw * w < min(10.0, 0.5 * w)] = np.nan  # fewer than 10 valid samples in the window
    return out


def _heading_offset_on_subgrid(
    earth_from_head: FloatArray, earth_from_vehicle: FloatArray, rate_hz: float, window_s: float
) -> FloatArray:
    """:func:`estimate_heading_offset` on a 2 Hz sub-grid (the offset varies over tens of seconds),
    interpolated (unwrapped, linear) back onto every sample; NaN where the sub-grid estimate is NaN."""
    step = max(1, round(rate_hz / 2.0))
    n = earth_from_head.shape[0]
    idx = np.arange(0, n, step)
    sub = estimate_heading_offset(
        earth_from_head[idx], earth_from_vehicle[idx], rate_hz=rate_hz / step, window_s=window_s
    )
    ok = np.isfinite(sub)
    out = np.full(n, np.nan)
    if ok.sum() < 2:
        out[idx[ok]] = sub[ok]
        return out
    full = np.interp(np.arange(n), idx[ok], np.unwrap(sub[ok]))
    span = (np.arange(n) >= idx[ok][0] - step) & (np.arange(n) <= idx[ok][-1] + step)
    valid = _valid(earth_from_head) & span
    out[valid] = np.angle(np.exp(1j * full[valid]))
    return out


def _yaw_rotation(delta: FloatArray) -> FloatArray:
    ok = np.isfinite(delta)
    q = np.full((delta.size, 4), np.nan)
    q[ok] = _rot().from_euler("Z", delta[ok][:, None]).as_quat()
    return q


# ====================================================================== still periods and mountings
Span = tuple[float, float]


def _still_mask(
    acc: FloatArray | None, gyr: FloatArray | None, n: int, *, w: int, acc_std_m_s2: float, gyr_rad_s: float
) -> NDArray[np.bool_]:
    from scipy.ndimage import uniform_filter1d

    still = np.ones(n, dtype=bool)
    if acc is not None:
        acc = _recorded_axes(acc)
        ok = np.all(np.isfinite(acc), axis=1)
        a0 = np.where(ok[:, None], acc, 0.0)
        m1 = uniform_filter1d(a0, w, axis=0, mode="nearest")
        m2 = uniform_filter1d(a0 * a0, w, axis=0, mode="nearest")
        sd = np.sqrt(np.maximum(m2 - m1 * m1, 0.0))
        bad = uniform_filter1d((~ok).astype(np.float64), w, mode="nearest") > 0
        still &= np.all(sd < acc_std_m_s2, axis=1) & ~bad
    if gyr is not None:
        gyr = _recorded_axes(gyr)
        ok = np.all(np.isfinite(gyr), axis=1)
        gn = np.where(ok, np.linalg.norm(np.where(ok[:, None], gyr, 0.0), axis=1), 1e3)
        still &= uniform_filter1d(gn, w, mode="nearest") < gyr_rad_s
    return still


def _recorded_axes(v: FloatArray) -> FloatArray:
    """The columns of ``v`` that hold any value (an axis NaN throughout is not recorded)."""
    rec = ~np.all(np.isnan(v), axis=0)
    return v if rec.all() else v[:, rec]


def _spans(t: FloatArray, mask: NDArray[np.bool_], min_duration_s: float) -> list[Span]:
    m = np.concatenate([[False], mask, [False]])
    d = np.diff(m.astype(np.int8))
    out = []
    for a, b in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True):
        if t[b - 1] - t[a] >= min_duration_s:
            out.append((float(t[a]), float(t[b - 1])))
    return out


def detect_stills(
    t: ArrayLike,
    acc: ArrayLike | None = None,
    gyr: ArrayLike | None = None,
    *,
    rate_hz: float,
    speed_m_s: ArrayLike | None = None,
    up_in_sensor: ArrayLike | None = None,
    acc_std_m_s2: float = 0.15,
    gyr_rad_s: float = 0.03,
    max_speed_m_s: float = 0.3,
    max_tilt_deg: float = 1.0,
    max_excess_m_s2: float = 0.03,
    min_duration_s: float = 0.5,
    window_s: float = 0.5,
) -> list[Span]:
    """Every still interval of a sensor (≥ ``min_duration_s``), as (start_s, end_s) in time order.

    Still = the moving standard deviation (over ``window_s``, centred) of every acc axis below
    ``acc_std_m_s2`` and the moving mean gyro norm below ``gyr_rad_s``; when a speed is given, the speed
    below ``max_speed_m_s`` (NaN speed does not veto); when the sensor's own up direction is known
    (``up_in_sensor``, sensor axes, from its orientation), the specific force within ``max_tilt_deg`` of
    it (a car speeding up or braking smoothly has a steady, quiet specific force too, but tilted by
    atan(a/g): 1 m/s² is 5.8°); and the mean |f| within ``max_excess_m_s2`` of the smallest among the
    candidates (|f|² = g² + a² at a steady horizontal acceleration a: 0.03 m/s² ↔ 0.8 m/s²). The window
    is shorter than the stops between slalom runs (≈ 1 s), so those count too. Without speed and
    orientation, gentle steady acceleration cannot be told from standing still: declare the still
    periods then.
    """
    tt = np.asarray(t, dtype=np.float64)
    if acc is None and gyr is None:
        return []
    w = max(2, round(window_s * rate_hz))
    a = None if acc is None else np.asarray(acc, dtype=np.float64)
    g = None if gyr is None else np.asarray(gyr, dtype=np.float64)
    still = _still_mask(a, g, tt.size, w=w, acc_std_m_s2=acc_std_m_s2, gyr_rad_s=gyr_rad_s)
    if speed_m_s is not None:
        still &= ~(np.asarray(speed_m_s, dtype=np.float64) > max_speed_m_s)
    if a is not None and up_in_sensor is not None:
        still &= _tilt_deg(a, np.asarray(up_in_sensor, dtype=np.float64), w) < max_tilt_deg
    spans = _spans(tt, still, min_duration_s)
    return _least_accelerated(tt, a, spans, max_excess_m_s2) if a is not None else spans


def _least_accelerated(t: FloatArray, acc: FloatArray, spans: list[Span], excess: float) -> list[Span]:
    """The spans whose mean |f| is within ``excess`` of the smallest one: at rest |f| = g, and any
    steady horizontal acceleration a raises it (|f|² = g² + a²: 1 m/s² adds 0.05 m/s²)."""
    if len(spans) < 2:
        return spans
    acc = _recorded_axes(acc)
    norms = []
    for a0, b0 in spans:
        sel = (t >= a0) & (t <= b0) & np.all(np.isfinite(acc), axis=1)
        norms.append(float(np.linalg.norm(acc[sel].mean(axis=0))) if sel.any() else np.inf)
    ref = min(norms)
    return [sp for sp, n in zip(spans, norms, strict=True) if n - ref <= excess]


def _tilt_deg(acc: FloatArray, up: FloatArray, w: int) -> FloatArray:
    """Moving mean (over ``w`` samples) of the angle between the specific force and the up direction, deg
    (NaN samples count as tilted)."""
    from scipy.ndimage import uniform_filter1d

    cos = np.sum(_unit_rows(acc) * _unit_rows(up), axis=1)
    ang = np.degrees(np.arccos(np.clip(np.where(np.isfinite(cos), cos, -1.0), -1.0, 1.0)))
    return np.asarray(uniform_filter1d(ang, w, mode="nearest"), dtype=np.float64)


def detect_still(
    t: ArrayLike,
    acc: ArrayLike | None = None,
    gyr: ArrayLike | None = None,
    *,
    rate_hz: float,
    acc_std_m_s2: float = 0.15,
    gyr_rad_s: float = 0.03,
    min_duration_s: float = 2.0,
    window_s: float = 1.0,
) -> Span | None:
    """The first still interval (≥ ``min_duration_s``, default 2 s, 1 s window) of :func:`detect_stills`,
    or ``None``."""
    spans = detect_stills(
        t,
        acc,
        gyr,
        rate_hz=rate_hz,
        acc_std_m_s2=acc_std_m_s2,
        gyr_rad_s=gyr_rad_s,
        min_duration_s=min_duration_s,
        window_s=window_s,
    )
    return spans[0] if spans else None


@dataclass(frozen=True)
class MountingEstimate:
    """A mounting rotation estimated from still periods.

    Attributes
    ----------
    stream
        Stream label.
    quat_xyzw
        ``body_from_sensor`` (FLU sensor axes), scalar last.
    stills_s
        The still periods it came from, (start, end) s each (those rejected for motion left out).
    roll_deg, pitch_deg, yaw_deg
        Z-Y-X angles of ``body_from_sensor``, degrees.
    yaw_estimated
        Whether the yaw came from the car's forward acceleration (else 0).
    spread_deg
        Largest angle between the posture of one still period and the estimate, degrees (0 for one).
    rejected
        Still periods left out because the sensor moved during them.
    source
        Where the tilt (roll, pitch) came from: ``"stills"``, ``"drive"`` (the drive's mean specific
        force, where stills are few or disagree) or ``"calibration"``.
    residual_deg
        Angle between the still periods' gravity direction and the drive's mean specific force, degrees
        (NaN when either is unavailable): large on a tilted road or with a sustained acceleration.
    yaw_source
        Where the yaw came from: ``"stills"`` (speeding up after and braking before the still periods),
        ``"speed"`` (the horizontal specific force along the speed's derivative over the drive),
        ``"turns"`` (the lateral axis from the turns: a_y = v·r follows the yaw rate), or ``""``.
    """

    stream: str
    quat_xyzw: tuple[float, float, float, float]
    stills_s: tuple[Span, ...]
    roll_deg: float
    pitch_deg: float
    yaw_deg: float
    yaw_estimated: bool
    spread_deg: float = 0.0
    rejected: int = 0
    source: str = "stills"
    residual_deg: float = float("nan")
    yaw_source: str = ""

    @property
    def still_s(self) -> Span | None:
        """The first still period used, or ``None``."""
        return self.stills_s[0] if self.stills_s else None

    def rotation(self) -> Rotation:
        """``body_from_sensor`` as a SciPy ``Rotation``."""
        return _rot().from_quat(np.asarray(self.quat_xyzw))


def _unit_rows(v: FloatArray) -> FloatArray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray(v / np.linalg.norm(v, axis=1, keepdims=True), dtype=np.float64)


@dataclass(frozen=True)
class _Still:
    span: Span
    up_sensor: FloatArray  # mean up, sensor axes (unit)
    up_body: FloatArray  # mean up, body axes (unit)
    motion: float  # acc SD (m/s²) or tilt SD (deg)
    gnorm: float  # |mean f| (m/s²) or NaN
    n: int
    noise: float = 0.0  # the sensor's own noise in the same unit (from differences over a short lag)


def _still_stats(
    sel: NDArray[np.bool_], acc: FloatArray | None, up_s: FloatArray, up_b: FloatArray, lag: int = 1
) -> _Still | None:
    """Mean up directions, motion (acc SD, m/s², or up-direction RMS, deg), |mean f| and the sensor's
    noise in the same unit: the SD of differences over ``lag`` samples / √2 (white noise of SD σ gives
    σ; a slow movement hardly any)."""
    ok = sel & np.all(np.isfinite(up_s), axis=1) & np.all(np.isfinite(up_b), axis=1)
    if ok.sum() < 3:
        return None
    us = up_s[ok].mean(axis=0)
    ub = up_b[ok].mean(axis=0)
    idx = np.flatnonzero(ok)
    pair = np.flatnonzero(np.isin(idx + lag, idx))
    if acc is not None:
        vals = acc[ok]
        motion, gnorm = float(np.max(np.std(vals, axis=0))), float(np.linalg.norm(vals.mean(axis=0)))
        diff = acc[idx[pair] + lag] - acc[idx[pair]]
        noise = float(np.max(np.std(diff, axis=0)) / np.sqrt(2.0)) if pair.size > 2 else 0.0
    else:
        ang = np.degrees(np.arccos(np.clip(up_s[ok] @ (us / np.linalg.norm(us)), -1.0, 1.0)))
        motion, gnorm = float(np.sqrt(np.mean(ang**2))), float("nan")
        cos = np.sum(up_s[idx[pair] + lag] * up_s[idx[pair]], axis=1)
        d = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
        noise = float(np.sqrt(np.mean(d**2)) / np.sqrt(2.0)) if pair.size > 2 else 0.0
    return _Still(
        (0.0, 0.0), us / np.linalg.norm(us), ub / np.linalg.norm(ub), motion, gnorm, int(ok.sum()), noise
    )


def _forward_yaw(
    tt: FloatArray, acc: FloatArray, tilt: Rotation, stills: Sequence[Span], window_s: float, min_m_s2: float
) -> tuple[float, float]:
    """Mounting yaw from the car's forward acceleration after each still and its braking before it:
    (yaw rad, the largest mean horizontal specific force of a window, m/s²). Windows whose mean horizontal
    specific force is below ``min_m_s2`` (the car not speeding up or braking there) are left out; the
    others' directions (braking turned around) are averaged, weighted by their size."""
    h = np.zeros(2)
    best = 0.0
    for a, b in stills:
        for sign, lo, hi in ((1.0, b, b + window_s), (-1.0, a - window_s, a)):
            win = (tt > lo) & (tt <= hi) & np.all(np.isfinite(acc), axis=1)
            if win.sum() < 3:
                continue
            hk = sign * np.mean(tilt.apply(acc[win])[:, :2], axis=0)
            size = float(np.hypot(hk[0], hk[1]))
            best = max(best, size)
            if size >= min_m_s2:
                h += hk
    if not np.any(h):
        return 0.0, best
    return float(np.arctan2(h[1], h[0])), best


def estimate_mounting(
    t: ArrayLike,
    *,
    acc: ArrayLike | None = None,
    gyr: ArrayLike | None = None,
    up_in_sensor: ArrayLike | None = None,
    up_in_body: ArrayLike | None = None,
    rate_hz: float,
    stills: Sequence[Span] | None = None,
    still_s: Span | None = None,
    declared: bool = False,
    accel_window_s: float = 3.0,
    min_forward_m_s2: float = 0.3,
    max_motion_m_s2: float = 0.3,
    max_motion_deg: float = 1.5,
    max_spread_deg: float = 2.0,
    from_drive: bool = False,
    speed_m_s: ArrayLike | None = None,
    min_stills: int = 3,
    min_motion_s: float = 60.0,
    max_road_tilt_deg: float = 1.5,
    source_rate_hz: float | None = None,
    label: str = "",
) -> tuple[MountingEstimate, list[Finding]]:
    """Estimate ``body_from_sensor`` from every still period, and the yaw from the car's forward motion.

    In each still period the specific force is gravity, pointing up: the sensor's mean up direction
    (its mean acc, or ``up_in_sensor`` from its orientation) must map onto the body's up direction
    there (``up_in_body``: +z for the vehicle IMU on a level road; for a head sensor the vehicle's up in
    vehicle axes at that moment, so that the head's resting posture is taken *relative to the vehicle*
    and a cambered road cancels). Each still gives the smallest rotation doing so; periods in which the
    sensor moved (acc SD > ``max_motion_m_s2``, |f| off the others' by > 0.5 m/s², or its up direction
    varying by > ``max_motion_deg`` RMS, in both cases beyond the sensor's own noise: the motion counted
    is √(SD² − σ²) with σ the sensor's noise, the median over the periods of the SD of its differences
    over two of its own sample intervals / √2) are rejected; the estimate is the mean rotation of the others,
    weighted by their samples. The yaw about the vertical is not observable from gravity: with acc, the
    mean horizontal specific force of the levelled sensor over ``accel_window_s`` after each still (the
    car accelerating) minus before it (braking) points forward (+x); without acc it stays 0.

    **From the drive itself** (``from_drive``, for a vehicle IMU whose body up is +z): over at least
    ``min_motion_s`` of motion (outside the stills) the mean specific force is gravity plus the mean
    acceleration, which is ≈ 0 from rest to rest (Δv / T) and over balanced turns. The angle between
    it and the stills' gravity direction is ``residual_deg``; above ``max_road_tilt_deg`` it gives
    ``mounting_road_tilt`` (a stop on a tilted road, or a sustained acceleration). The tilt comes from
    the drive's mean (``source = "drive"``) where the stills disagree (spread > ``max_spread_deg``), where
    there is none, or where fewer than ``min_stills`` are usable and the residual is above
    ``max_road_tilt_deg`` (a few stops on a tilted road); else from the stills, which are the more
    precise when they agree with the drive. Where the stills give no yaw, the yaw comes from the drive:
    the levelled horizontal specific force along the derivative of ``speed_m_s`` (braking and
    accelerating) when a speed is given, else the lateral axis from the turns (a_y = v·r correlates with
    the yaw rate of ``gyr``).

    Parameters
    ----------
    t
        Times on the common grid, s.
    acc, gyr
        Sensor-axes (FLU) specific force, m/s², and angular velocity, rad/s, on ``t``.
    up_in_sensor
        (n, 3) up direction in sensor axes (orientation-only sensors).
    up_in_body
        (n, 3) or (3,) up direction in body axes (default +z).
    rate_hz
        Grid rate, Hz.
    stills, still_s
        The still periods (``still_s``: one); detected with :func:`detect_stills` when neither is given.
    declared
        The periods are a declared calibration posture: never rejected for motion (a finding instead).
    max_spread_deg
        Still periods whose postures differ from the estimate by more than this give a finding.
    from_drive, speed_m_s, min_stills, min_motion_s, max_road_tilt_deg
        The estimate from the drive itself (above); ``speed_m_s`` on ``t``, m/s.
    source_rate_hz
        The sensor's own rate, Hz (before resampling onto ``t``): sets the lag of the noise estimate
        (two of its samples; 0.05 s when not given).

    Returns
    -------
    estimate, findings
        ``still_missing`` (error, identity returned), ``still_moving`` (warning), ``mounting_stills_disagree``
        (warning), ``mounting_road_tilt`` (warning), ``mounting_from_drive`` (warning: no still period at
        all), ``mounting_yaw``.
    """
    if from_drive and up_in_body is not None:
        raise ParameterError(
            describe(
                "the mounting from the drive's mean specific force needs +z as the body's up",
                field="up_in_body",
                expected="None with from_drive=True (a vehicle IMU)",
                found="an up direction",
            )
        )
    tt = np.asarray(t, dtype=np.float64)
    a = None if acc is None else np.asarray(acc, dtype=np.float64)
    g = None if gyr is None else np.asarray(gyr, dtype=np.float64)
    if a is not None:
        up_s = _unit_rows(a)
    elif up_in_sensor is not None:
        up_s = _unit_rows(np.asarray(up_in_sensor, dtype=np.float64))
    else:
        return _identity(label, "no acc or orientation to estimate the mounting from")
    up_b = _up_body(up_in_body, tt.size)
    spans = _stills_for(tt, a, g, up_s, rate_hz, stills, still_s)
    drive = _drive_up(tt, a, spans, min_motion_s) if from_drive and a is not None else None
    found = []
    lag = max(1, int(np.ceil(2.0 * rate_hz / source_rate_hz)) if source_rate_hz else round(0.05 * rate_hz))
    for sp in spans:
        st = _still_stats((tt >= sp[0]) & (tt <= sp[1]), a, up_s, up_b, lag)
        if st is not None:
            found.append(_Still(sp, st.up_sensor, st.up_body, st.motion, st.gnorm, st.n, st.noise))
    if not found and drive is None:
        return _identity(
            label,
            "no still period found (≥ 0.5 s with acc SD < 0.15 m/s² and gyro < 0.03 rad/s) to estimate "
            "the mounting"
            + (" (or one without valid samples of this sensor)" if spans else "")
            + ": identity used; give still = { start_s, end_s } in the drive",
        )
    used, findings = (
        _reject_moving(found, a is not None, declared, max_motion_m_s2, max_motion_deg, label)
        if found
        else ([], [])
    )
    opts = _MountOptions(
        accel_window_s, min_forward_m_s2, max_spread_deg, min_stills, max_road_tilt_deg, rate_hz, from_drive
    )
    return _combine(tt, a, g, speed_m_s, used, len(found) - len(used), drive, label, findings, opts)


def _identity(label: str, msg: str) -> tuple[MountingEstimate, list[Finding]]:
    est = MountingEstimate(label, (0.0, 0.0, 0.0, 1.0), (), 0.0, 0.0, 0.0, False)
    return est, [Code.STILL_MISSING.finding(msg, stream=label or None)]


def _up_body(up_in_body: ArrayLike | None, n: int) -> FloatArray:
    if up_in_body is None:
        return np.tile([0.0, 0.0, 1.0], (n, 1))
    ub = np.asarray(up_in_body, dtype=np.float64)
    return _unit_rows(np.tile(ub, (n, 1)) if ub.shape == (3,) else ub)


def _stills_for(
    tt: FloatArray,
    a: FloatArray | None,
    g: FloatArray | None,
    up_s: FloatArray,
    rate_hz: float,
    stills: Sequence[Span] | None,
    still_s: Span | None,
) -> list[Span]:
    if stills is not None:
        return list(stills)
    if still_s is not None:
        return [still_s]
    if a is not None or g is not None:
        return detect_stills(tt, a, g, rate_hz=rate_hz)
    dup = np.linalg.norm(np.gradient(up_s, axis=0), axis=1) * rate_hz  # orientation only: up at rest
    return detect_stills(tt, None, np.column_stack([dup, 0 * dup, 0 * dup]), rate_hz=rate_hz)


def _reject_moving(
    found: list[_Still], has_acc: bool, declared: bool, max_m_s2: float, max_deg: float, label: str
) -> tuple[list[_Still], list[Finding]]:
    gref = float(np.median([s.gnorm for s in found])) if has_acc else float("nan")
    noise = float(np.median([s.noise for s in found]))

    def excess(s: _Still) -> float:
        """The motion beyond the sensor's own noise."""
        return float(np.sqrt(max(s.motion**2 - noise**2, 0.0)))

    def moving(s: _Still) -> bool:
        if has_acc:
            return excess(s) > max_m_s2 or abs(s.gnorm - gref) > 0.5 or abs(s.gnorm - GRAVITY_M_S2) > 1.0
        return excess(s) > max_deg

    bad = [s for s in found if moving(s)]
    what = (
        "acc SD up to {:.2f} m/s² beyond its own noise of " + f"{noise:.2f} m/s²"
        if has_acc
        else "its up direction varying by {:.1f}° RMS beyond its own noise of " + f"{noise:.1f}°"
    )
    findings = []
    if bad and (declared or len(bad) == len(found)):
        worst = max(excess(s) for s in bad)
        findings.append(
            Code.STILL_MOVING.finding(
                f"the sensor moved during {'the declared calibration' if declared else 'every still period'}"
                + " ("
                + what.format(worst)
                + "): the mounting estimate may be off",
                stream=label or None,
            )
        )
        return found, findings
    if bad:
        findings.append(
            Code.STILL_REJECTED.finding(
                f"{len(bad)} of {len(found)} still periods left out of the mounting estimate (the sensor "
                + "moved: "
                + ", ".join(f"{s.span[0]:.1f}–{s.span[1]:.1f} s" for s in bad)
                + ")",
                len(bad),
                stream=label or None,
            )
        )
    return [s for s in found if not moving(s)], findings


@dataclass(frozen=True)
class _MountOptions:
    accel_window_s: float
    min_forward_m_s2: float
    max_spread_deg: float
    min_stills: int
    max_road_tilt_deg: float
    rate_hz: float
    from_drive: bool


@dataclass(frozen=True)
class _DriveUp:
    up_sensor: FloatArray  # unit mean specific force over the motion, sensor axes
    duration_s: float


def _drive_up(tt: FloatArray, a: FloatArray, spans: Sequence[Span], min_motion_s: float) -> _DriveUp | None:
    """The mean specific force direction over the motion (outside the stills), if there is enough."""
    moving = np.all(np.isfinite(a), axis=1)
    for s0, s1 in spans:
        moving &= ~((tt >= s0) & (tt <= s1))
    dur = float(moving.sum()) * float(np.median(np.diff(tt))) if tt.size > 1 else 0.0
    if dur < min_motion_s:
        return None
    m = a[moving].mean(axis=0)
    n = float(np.linalg.norm(m))
    return _DriveUp(m / n, dur) if np.isfinite(n) and n > 5.0 else None


def _still_tilt(used: list[_Still]) -> tuple[Rotation, list[Rotation]]:
    R = _rot()
    tilts = [R.align_vectors([s.up_body], [s.up_sensor])[0] for s in used]
    return R.concatenate(tilts).mean(weights=[s.n for s in used]), tilts


def _pick_tilt(
    used: list[_Still], drive: _DriveUp | None, label: str, findings: list[Finding], o: _MountOptions
) -> tuple[Rotation, float, str, float]:
    """(tilt, spread deg, source, residual deg): the stills' mean tilt, or the drive's where the stills
    are few or disagree; findings on disagreeing stills and on a tilted road."""
    R = _rot()
    z = np.array([0.0, 0.0, 1.0])
    spread = 0.0
    tilt_s = None
    if used:
        tilt_s, tilts = _still_tilt(used)
        spread = max(float(np.degrees((t * tilt_s.inv()).magnitude())) for t in tilts)
        if spread > o.max_spread_deg:
            msg = (
                f"the sensor's resting posture differs by up to {spread:.1f}° between the {len(used)} still "
                f"periods (> {o.max_spread_deg:g}°): "
                + (
                    "the drive's mean specific force is used"
                    if drive is not None
                    else "the mean posture is used"
                )
            )
            findings.append(Code.MOUNTING_STILLS_DISAGREE.finding(msg, stream=label or None))
    if drive is None:
        assert tilt_s is not None
        return tilt_s, spread, "stills", float("nan")
    tilt_d = R.align_vectors([z], [drive.up_sensor])[0]
    if tilt_s is None:
        msg = (
            f"no still period: the mounting's tilt comes from the drive's mean specific force "
            f"({drive.duration_s:.0f} s of motion; exact when the car ends at the speed it started with)"
        )
        findings.append(Code.MOUNTING_FROM_DRIVE.finding(msg, stream=label or None))
        return tilt_d, spread, "drive", float("nan")
    u_still = tilt_s.inv().apply(z)
    residual = float(np.degrees(np.arccos(np.clip(u_still @ drive.up_sensor, -1.0, 1.0))))
    tilted = residual > o.max_road_tilt_deg
    few = (len(used) < o.min_stills and tilted) or spread > o.max_spread_deg
    if tilted:
        spans = ", ".join(f"{s.span[0]:.1f}–{s.span[1]:.1f} s" for s in used)
        what = (
            f"the {len(used)} still period(s) ({spans})"
            f" differ by {residual:.1f}° from the drive's mean specific force ({drive.duration_s:.0f} s of "
            "motion): a stop on a tilted road or slope, or a sustained acceleration; "
        )
        use = "the drive's mean is used" if few else f"the {len(used)} agreeing still periods are used"
        findings.append(Code.MOUNTING_ROAD_TILT.finding(what + use, stream=label or None))
    return (tilt_d if few else tilt_s), spread, ("drive" if few else "stills"), residual


def _drive_yaw(
    tt: FloatArray, a: FloatArray, gyr: FloatArray | None, speed: FloatArray | None, tilt: Rotation, fs: float
) -> tuple[float, str] | None:
    """Mounting yaw from the drive: the levelled horizontal specific force along dv/dt (braking and
    accelerating) when a speed is given, else the lateral axis from the turns (a_y = v·r follows the yaw
    rate r); ``None`` when the relation is weak (|r| < 0.5)."""
    from scipy.ndimage import uniform_filter1d

    w = max(1, round(fs))
    lev = np.asarray(tilt.apply(np.where(np.isfinite(a), a, 0.0)), dtype=np.float64)
    ok = np.all(np.isfinite(a), axis=1)
    h = uniform_filter1d(lev[:, :2], w, axis=0, mode="nearest")
    if speed is not None and np.isfinite(speed).sum() > 10 * w:
        v = np.interp(tt, tt[np.isfinite(speed)], speed[np.isfinite(speed)])
        ref, how, turn = np.gradient(uniform_filter1d(v, w, mode="nearest"), tt), "speed", 0.0
    elif gyr is not None and np.all(np.isfinite(gyr[:, :]), axis=1).sum() > 10 * w:
        r = np.asarray(tilt.apply(np.nan_to_num(gyr)), dtype=np.float64)[:, 2]
        ref, how, turn = uniform_filter1d(r, w, mode="nearest"), "turns", np.pi / 2
        ok &= np.all(np.isfinite(gyr), axis=1)
    else:
        return None
    hc, rc = h[ok] - h[ok].mean(axis=0), ref[ok] - ref[ok].mean()
    d = hc.T @ rc
    if not np.any(d):
        return None
    proj = hc @ (d / np.linalg.norm(d))
    corr = float(proj @ rc / np.sqrt((proj @ proj) * (rc @ rc)))
    if not corr >= 0.5:
        return None
    return float(np.arctan2(d[1], d[0]) - turn), how


def _combine(
    tt: FloatArray,
    a: FloatArray | None,
    g: FloatArray | None,
    speed: ArrayLike | None,
    used: list[_Still],
    rejected: int,
    drive: _DriveUp | None,
    label: str,
    findings: list[Finding],
    o: _MountOptions,
) -> tuple[MountingEstimate, list[Finding]]:
    R = _rot()
    tilt, spread, source, residual = _pick_tilt(used, drive, label, findings, o)
    yaw, yaw_src = 0.0, ""
    if a is not None:
        yaw, h = _forward_yaw(tt, a, tilt, [s.span for s in used], o.accel_window_s, o.min_forward_m_s2)
        yaw_src = "stills" if h >= o.min_forward_m_s2 else ""
        sp = None if speed is None else np.asarray(speed, dtype=np.float64)
        dy = _drive_yaw(tt, a, g, sp, tilt, o.rate_hz) if not yaw_src and o.from_drive else None
        if dy is not None:
            yaw, yaw_src = dy
        if not yaw_src:
            yaw = 0.0
            findings.append(
                Code.MOUNTING_YAW.finding(
                    "no forward acceleration around the still periods (mean horizontal specific force "
                    f"{h:.2f} m/s² < {o.min_forward_m_s2:g} m/s² within {o.accel_window_s:g} s)"
                    + (" nor a clear relation to the speed or turns over the drive" if o.from_drive else "")
                    + ": mounting yaw not estimated (0)",
                    stream=label or None,
                )
            )
    else:
        findings.append(
            Code.MOUNTING_YAW.finding(
                "an orientation-only sensor cannot tell its mounting yaw: roll and pitch estimated, yaw 0 "
                "(the head-vehicle heading offset absorbs a constant yaw; give the yaw in the manifest if "
                "the sensor is turned on the head)",
                stream=label or None,
                severity="info",
            )
        )
    rot = R.from_euler("Z", [[-yaw]])[0] * tilt
    e = np.degrees(np.asarray(rot.as_euler("ZYX")))
    qa = np.asarray(rot.as_quat(), dtype=np.float64)
    q = (float(qa[0]), float(qa[1]), float(qa[2]), float(qa[3]))
    spans = tuple(s.span for s in used)
    est = MountingEstimate(
        label,
        q,
        spans,
        float(e[2]),
        float(e[1]),
        float(e[0]),
        bool(yaw_src),
        spread,
        rejected,
        source,
        residual,
        yaw_src,
    )
    return est, findings


# ====================================================================== frames of a drive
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
        ``"gyro"`` / ``"orientation"``; ``"vehicle"`` / ``"head_acc"``.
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
) -> VehicleFrames:
    """Vehicle axes signals from the (resampled) vehicle IMU stream.

    ``acc``/``gyr`` are rotated by ``vehicle_from_sensor · flu_from_axes``; the orientation becomes
    ``earth_from_vehicle`` (:func:`earth_from_body`). Without an orientation (the load stage estimates
    one from acc + gyro where it can, :mod:`msdata.ahrs`) the vehicle is taken as level with the
    heading integrated from the yaw rate (finding ``vehicle_orientation``):
    the vehicle roll is then unknown (NaN) and the head roll relative to the vehicle is relative to
    the level. ``where`` (boolean per sample) limits the recorded-orientation outputs to those samples
    (NaN elsewhere), to save work where they are not needed.
    """
    R = _rot()
    axes = sensor_axes or stream.sensor_axes
    m = vehicle_from_sensor if vehicle_from_sensor is not None else R.identity()
    findings: list[Finding] = []
    t = np.asarray(stream.t)
    if stream.acc is None:
        raise_missing = describe(
            "the vehicle IMU has no acceleration",
            file=stream.source or stream.name,
            field="acc",
            expected="specific force (m/s²)",
            found="quantities " + ", ".join(stream.quantities),
        )
        from msdata.errors import DataQualityError

        raise DataQualityError(raise_missing)
    acc = body_vectors(stream.acc, body_from_sensor=m, sensor_axes=axes)
    assert acc is not None
    gyr = body_vectors(stream.gyr, body_from_sensor=m, sensor_axes=axes)
    source = "orientation"
    if (
        stream.quat is not None
        and _valid(np.asarray(stream.quat)).any()
        and stream.reference_frame != "unknown"
    ):
        sel = _where(where, t.size) & _valid(np.asarray(stream.quat))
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
    else:
        source = "level"
        yaw_rate = np.nan_to_num(gyr[:, 2]) if gyr is not None else np.zeros(t.size)
        yaw = np.concatenate([[0.0], np.cumsum(0.5 * (yaw_rate[1:] + yaw_rate[:-1]) * np.diff(t))])
        yaw = np.where(np.isfinite(yaw), yaw, 0.0)
        q = np.asarray(R.from_euler("Z", yaw[:, None]).as_quat(), dtype=np.float64)
        roll = np.full(t.size, np.nan)
        why = "no orientation" if stream.quat is None else "an orientation in an unknown reference frame"
        findings.append(
            Code.VEHICLE_ORIENTATION.finding(
                f"the vehicle IMU has {why}: the vehicle is taken as level (roll, pitch 0) with the heading "
                "integrated from the yaw rate; vehicle roll is unknown and head roll relative to the "
                "vehicle is relative to the level",
                source="vehicle_imu",
            )
        )
    return VehicleFrames(t, q, acc, gyr, roll, source, vehicle_speed(stream), findings)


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
        raise ParameterError(
            describe(
                "head orientation stream has no orientation",
                file=orientation.source or orientation.name,
                field="orientation",
                expected="quaternions or Euler angles",
                found="quantities " + ", ".join(orientation.quantities),
            )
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
    sel = _where(where, n) & _valid(quat)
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
    (vehicle axes; from the vehicle orientation without a gyro), f = the vehicle specific force, no
    heading offset.
    """
    n = vehicle.t.size
    if vehicle.gyr is not None:
        omega, source = np.array(vehicle.gyr, dtype=np.float64), "gyro"
    else:
        omega = angular_velocity_from_orientation(vehicle.t, vehicle.earth_from_vehicle)
        source = "orientation"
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
