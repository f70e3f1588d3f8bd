"""Orientation from an accelerometer and a gyroscope (and a magnetometer when the stream has one): an
AHRS (attitude and heading reference system) for the streams whose logger records no orientation.

The filter is the revised Madgwick complementary filter of the ``imufusion`` library (x-io
Technologies' Fusion, C with Python bindings): the orientation follows the gyroscope, and is pulled
toward the accelerometer's "up" (and the magnetometer's north) with a gain :data:`AHRS_GAIN` (rad/s per
rad of error: a time constant of 1 / gain = 2 s). What makes it usable in a car:

- **acceleration rejection**: a car's specific force leans away from gravity in every curve and every
  braking (2 m/s² sideways is 11.5°). A sample whose accelerometer disagrees with the filter's up by more
  than :data:`ACC_REJECTION_DEG` is ignored: the gyroscope alone carries the orientation through the
  manoeuvre, and the accelerometer corrects it on the straights, at stops and where a slalom's lateral
  acceleration crosses zero. :data:`REJECTION_TIMEOUT_S` is long, so that a slalom never trips the
  filter's recovery (accepting every sample again);
- **gyroscope offset**: the gyroscope's offset is the median rate over each still period
  (:func:`msdata.frames.detect_stills`: every stop), followed linearly from one stop to the next and
  held before the first and after the last, and subtracted before the filter: a car's IMU drifts by
  0.1–0.3 °/s, which the rejected accelerometer could not correct for minutes. Without a still period
  the offset is taken as zero (the finding says so);
- **initial settling**: a log that starts still (a still period within :data:`START_STILL_S` of the
  first sample) starts from that period's mean tilt, without imufusion's start-up; otherwise the filter
  starts level with a gain of 10 falling to :data:`AHRS_GAIN` over the first :data:`SETTLE_S`
  (accelerometer always used: a car that moves off within those seconds leans the tilt into its
  acceleration).

The output is ``reference_from_sensor`` in the stream's own sensor axes (scalar-last quaternions) in the
``"ZUP"`` frame: z up, heading arbitrary (the gyroscope's integrated yaw), with or without a magnetometer
(a magnetometer's north is magnetic, and disturbed by a car's steel and currents, so it is never taken
for a true heading: it only keeps the yaw from drifting). Units inside SI (m/s², rad/s); imufusion's
(g, °/s) only at the call. Accuracy: ``docs/importers.md`` §"Orientation from acc + gyro".

:func:`estimate_heading` gives the heading of a car whose vectors are logged in earth axes without an
orientation or a GNSS course (the horizontal direction of the acceleration while speeding up and
braking in a straight line, followed through the turns by the integrated vertical rotation rate).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata._arrays import finite_rows
from msdata.errors import Finding
from msdata.findings import Code

if TYPE_CHECKING:
    from msdata.stream import Stream

__all__ = [
    "ACC_REJECTION_DEG",
    "AHRS_GAIN",
    "AHRS_KINDS",
    "HEADING_MAX_YAW_RATE_RAD_S",
    "HEADING_MIN_ACC_M_S2",
    "HEADING_MIN_S",
    "REJECTION_TIMEOUT_S",
    "SETTLE_S",
    "START_STILL_S",
    "AhrsEstimate",
    "HeadingEstimate",
    "estimate_heading",
    "estimate_orientation",
    "gyro_offset",
    "initial_tilt",
    "needs_orientation",
    "with_estimated_orientation",
]

FloatArray = NDArray[np.float64]

AHRS_GAIN = 0.5
"""Complementary-filter gain (imufusion's default): the accelerometer's correction, rad/s per rad."""
ACC_REJECTION_DEG = 3.0
"""Samples whose specific force leans more than this from the filter's up are not used for the tilt
(3° ≈ 0.5 m/s² of horizontal acceleration). On the sample's vehicle IMU 3–4° do best (2° rejects too
much of its noisy accelerometer, 5° and more let the slaloms' GIA pull the tilt; ``pipelines/
bench_ahrs.py``)."""
REJECTION_TIMEOUT_S = 600.0
"""How long the accelerometer may be rejected before the filter accepts it again: longer than any
slalom or curve of a drive (a shorter one makes the filter lean into a long slalom's GIA)."""
SETTLE_S = 3.0
"""imufusion's start-up: the gain falls from 10 to :data:`AHRS_GAIN` over these first seconds."""
START_STILL_S = 1.0
"""A still period starting within this of the first sample gives the initial tilt (no settling)."""
_G = 9.80665  # m/s² per g: imufusion's accelerometer unit

AHRS_KINDS = frozenset({"vehicle_imu", "head_orientation"})
"""The sensor kinds whose orientation the analysis uses, so that one is estimated when missing."""


@dataclass(frozen=True)
class AhrsEstimate:
    """An orientation estimated by :func:`estimate_orientation`.

    Attributes
    ----------
    quat
        ``reference_from_sensor``, (n, 4) xyzw, reference ``"ZUP"`` (z up, heading arbitrary), sensor
        axes as given; NaN where the gyroscope is missing.
    gain, rejection_deg
        The filter gain (rad/s per rad) and the acceleration rejection (°).
    magnetometer
        Whether a magnetometer was used.
    settle_s
        The start-up period, s: :data:`SETTLE_S`, or 0 when the initial tilt came from a still period
        at the start (:func:`initial_tilt`).
    ignored_share
        Share of the samples (0–1) whose accelerometer was ignored (leaning beyond ``rejection_deg``).
    offset_rad_s
        The gyroscope offset subtracted, (n, 3), rad/s, sensor axes.
    stills
        Number of still periods the offset comes from (0: no offset subtracted).
    """

    quat: FloatArray
    gain: float
    rejection_deg: float
    magnetometer: bool
    settle_s: float
    ignored_share: float
    offset_rad_s: FloatArray
    stills: int

    def describe(self) -> str:
        """What the filter did, in words (for the findings)."""
        mag = "with the magnetometer (it only steadies the yaw)" if self.magnetometer else "no magnetometer"
        if self.stills:
            top = float(np.degrees(np.max(np.linalg.norm(self.offset_rad_s, axis=1))))
            offset = f"gyroscope offset from {self.stills} still period(s) subtracted (up to {top:.2f} °/s)"
        else:
            offset = "no still period: the gyroscope offset is not corrected, the tilt may drift"
        start = (
            f"the first {self.settle_s:g} s settling (gain falling from 10)"
            if self.settle_s
            else "the initial tilt from the still period at the start"
        )
        return (
            f"imufusion AHRS, gain {self.gain:g}, {mag}, accelerometer ignored where it leans more than "
            f"{self.rejection_deg:g}° from the filter's up ({100 * self.ignored_share:.0f} % of the "
            "samples), "
            f"{offset}, {start}; heading arbitrary (reference 'ZUP')"
        )


def _ahrs(rate_hz: float, magnetometer: bool, gain: float, rejection_deg: float) -> Any:
    import imufusion

    settings = imufusion.AhrsSettings(
        sample_rate=rate_hz,
        convention=imufusion.CONVENTION_ENU,
        gain=gain,
        acceleration_rejection=rejection_deg,
        magnetic_rejection=10.0 if magnetometer else 0.0,
        rejection_timeout=REJECTION_TIMEOUT_S,
    )
    return imufusion.Ahrs().set_settings(settings)


def gyro_offset(
    t_s: FloatArray, acc: FloatArray, gyr: FloatArray, rate_hz: float
) -> tuple[FloatArray, list[tuple[float, float]]]:
    """The gyroscope's offset per sample, (n, 3), rad/s, sensor axes: the median rate over each still
    period (:func:`msdata.frames.detect_stills`), linear between the periods' middles, held beyond;
    zero without a still period. Also returns the still periods used, (start_s, end_s)."""
    from msdata.frames import detect_stills

    used, values = [], []
    for a, b in detect_stills(t_s, acc, gyr, rate_hz=rate_hz):
        sel = (t_s >= a) & (t_s <= b) & finite_rows(gyr)
        if sel.sum() >= 3:
            used.append((a, b))
            values.append(np.median(gyr[sel], axis=0))
    if not used:
        return np.zeros((t_s.size, 3)), []
    mids, v = [0.5 * (a + b) for a, b in used], np.asarray(values)
    return np.column_stack([np.interp(t_s, mids, v[:, k]) for k in range(3)]), used


def initial_tilt(t_s: FloatArray, acc: FloatArray, stills: list[tuple[float, float]]) -> FloatArray | None:
    """``reference_from_sensor`` (xyzw, yaw zero) that puts the mean specific force of a still period
    starting within :data:`START_STILL_S` of the first sample on +z, or ``None`` (no such period)."""
    from scipy.spatial.transform import Rotation

    if not stills or stills[0][0] - t_s[0] > START_STILL_S:
        return None
    a, b = stills[0]
    up = np.nanmean(acc[(t_s >= a) & (t_s <= b)], axis=0)
    if not np.isfinite(up).all():
        return None
    rot, _ = Rotation.align_vectors([[0.0, 0.0, 1.0]], [up])
    return np.asarray(rot.as_quat(), dtype=np.float64)


def estimate_orientation(
    t_s: FloatArray,
    acc: FloatArray,
    gyr: FloatArray,
    mag: FloatArray | None = None,
    *,
    gain: float = AHRS_GAIN,
    rejection_deg: float = ACC_REJECTION_DEG,
) -> AhrsEstimate:
    """The orientation of an IMU from its specific force and angular velocity (module notes).

    Parameters
    ----------
    t_s
        Sample times, (n,), s, increasing (irregular steps are used as they are).
    acc
        Specific force, (n, 3), m/s², sensor axes (right-handed), gravity included: upright at rest
        reads (0, 0, +g). NaN rows are ignored (the gyroscope alone carries the orientation).
    gyr
        Angular velocity, (n, 3), rad/s, sensor axes. NaN rows give NaN orientations (the filter keeps
        its state and goes on at the next valid sample).
    mag
        Magnetic field, (n, 3), any unit, sensor axes, or ``None``.
    gain, rejection_deg
        Filter gain (rad/s per rad) and acceleration rejection (°).
    """
    t = np.asarray(t_s, dtype=np.float64)
    acc_m = np.asarray(acc, dtype=np.float64)
    w = np.asarray(gyr, dtype=np.float64)
    ok = finite_rows(w)
    rate_hz = float(1.0 / np.median(np.diff(t))) if t.size > 1 else 100.0
    offset, stills = gyro_offset(t, acc_m, w, rate_hz)
    w_deg = np.degrees(w - offset)
    a_g = np.nan_to_num(acc_m / _G)  # a zero vector: imufusion ignores the accelerometer there
    m = None if mag is None else np.nan_to_num(np.asarray(mag, dtype=np.float64))
    ahrs = _ahrs(rate_hz, m is not None, gain, rejection_deg)
    q0 = initial_tilt(t, acc_m, stills)
    if q0 is not None:  # standing at the start: no settling
        ahrs.set_quaternion(q0[[3, 0, 1, 2]]).skip_startup()
    wxyz = np.full((t.size, 4), np.nan)
    ignored = 0
    step = 1.0 / rate_hz
    idx = np.flatnonzero(ok)
    steps = np.diff(t[idx], prepend=t[idx[0]] - step) if idx.size else idx
    for i, dt in zip(idx, steps, strict=True):
        if abs(dt - step) > 1e-6 * step:  # irregular: the filter takes every step as it is
            step = float(dt)
            ahrs.set_sample_period(step)
        if m is None:
            ahrs.update_no_magnetometer(w_deg[i], a_g[i])
        else:
            ahrs.update(w_deg[i], a_g[i], m[i])
        ignored += ahrs.get_internal_states().accelerometer_ignored
        wxyz[i] = ahrs.get_quaternion()
    quat = wxyz[:, [1, 2, 3, 0]]  # imufusion: w, x, y, z
    share = ignored / max(int(ok.sum()), 1)
    settle = 0.0 if q0 is not None else SETTLE_S
    return AhrsEstimate(quat, gain, rejection_deg, m is not None, settle, share, offset, len(stills))


def _magnetometer(s: Stream) -> FloatArray | None:
    """The stream's magnetometer, (n, 3), from extras named ``mag_x``, ``mag_y``, ``mag_z`` (any case),
    or ``None`` (also when one axis is not recorded)."""
    names = {k.lower(): k for k in s.extras}
    keys = [names.get(f"mag_{a}") for a in "xyz"]
    if any(k is None for k in keys):
        return None
    mag = np.column_stack([np.asarray(s.extras[k], dtype=np.float64) for k in keys if k is not None])
    return mag if finite_rows(mag).any() else None


def needs_orientation(s: Stream) -> bool:
    """True when the stream has no usable orientation but a specific force and a full angular velocity
    in sensor axes (every axis recorded somewhere)."""
    has_quat = s.quat is not None and bool(finite_rows(s.quat).any())
    if has_quat or s.acc is None or s.gyr is None or s.vector_frame != "sensor":
        return False
    return bool(np.isfinite(s.gyr).any(axis=0).all() and np.isfinite(s.acc).any(axis=0).all())


def with_estimated_orientation(s: Stream, kind: str) -> tuple[Stream, list[Finding]]:
    """The stream with an orientation estimated from its acc + gyro (+ magnetometer) when it has none and
    its kind uses one (:data:`AHRS_KINDS`), and an ``orientation_estimated`` info finding saying what the
    filter did; else the stream unchanged."""
    if kind not in AHRS_KINDS or not needs_orientation(s):
        return s, []
    assert s.acc is not None and s.gyr is not None
    est = estimate_orientation(s.t, s.acc, s.gyr, _magnetometer(s))
    msg = (
        f"the {kind} stream has no orientation: it is estimated from its accelerometer and gyroscope "
        f"({est.describe()}). Accuracy on the sample's vehicle IMU: docs/importers.md, "
        "'Orientation from acc + gyro'"
    )
    finding = Code.ORIENTATION_ESTIMATED.finding(msg, source=s.source)
    out = s.replace(quat=est.quat, reference_frame="ZUP").with_log(f"orientation estimated: {est.describe()}")
    return out, [finding]


# ================================================================ heading of earth-axis vectors
HEADING_MIN_ACC_M_S2 = 0.8
"""Horizontal acceleration (1 s mean) above which a straight-line sample tells the heading, m/s²."""
HEADING_MAX_YAW_RATE_RAD_S = 0.03
"""Yaw rate (1 s mean) below which a sample counts as straight-line driving, rad/s (at 10 m/s a lateral
acceleration of 0.3 m/s², against ≥ 0.8 m/s² along the car)."""
HEADING_MIN_S = 1.0
"""Straight-line speeding up or braking needed in all for a heading estimate, s."""


@dataclass(frozen=True)
class HeadingEstimate:
    """A vehicle heading estimated from earth-axis vectors by :func:`estimate_heading`.

    Attributes
    ----------
    heading_rad
        Heading of the direction of travel, (n,), rad, counter-clockwise from the frame's x axis.
    spread_deg
        Circular standard deviation of the per-sample headings of the straight-line samples about the
        estimate, degrees (how well speeding up and braking agree on one heading).
    straight_s
        Duration of the straight-line speeding up and braking used, s.
    sign_from
        How forward was told from backward: ``"turns"`` (a_y = v·r > 0 with the yaw rate) or
        ``"speed"`` (the integrated forward acceleration is a forward speed).
    """

    heading_rad: FloatArray
    spread_deg: float
    straight_s: float
    sign_from: str

    def describe(self) -> str:
        """What the estimate rests on, in words (for the findings)."""
        how = {"turns": "a_y = v·r with the yaw rate", "speed": "the speed integrated from a_x"}[
            self.sign_from
        ]
        return (
            f"heading estimated from {self.straight_s:.1f} s of straight-line speeding up and braking "
            f"(horizontal acceleration ≥ {HEADING_MIN_ACC_M_S2:g} m/s², yaw rate < "
            f"{HEADING_MAX_YAW_RATE_RAD_S:g} rad/s), followed through the turns by the integrated vertical "
            f"rotation rate; spread {self.spread_deg:.1f}°; forward told from backward by {how}"
        )


def _moving_mean(x: FloatArray, w: int) -> FloatArray:
    from scipy.ndimage import uniform_filter1d

    return np.asarray(uniform_filter1d(np.nan_to_num(x), size=max(w, 1), axis=0, mode="nearest"))


def estimate_heading(t_s: FloatArray, acc_up: FloatArray, gyr_up: FloatArray) -> HeadingEstimate | None:
    """The heading of a car from its specific force and angular velocity in earth axes (z up).

    The yaw rate (vertical rotation rate, offset from the still periods removed) integrated gives the
    heading up to a constant; where the car drives straight (|r| < :data:`HEADING_MAX_YAW_RATE_RAD_S`)
    and speeds up or brakes (|a_h| ≥ :data:`HEADING_MIN_ACC_M_S2`), the horizontal acceleration points
    along (or against) the heading: the constant is their axial mean (angles doubled, weights |a_h|²).
    Forward is then told from backward by a_y = v·r > 0 (in the turns, the lateral acceleration and the
    yaw rate share their sign), else by the forward speed integrated from a_x. ``None`` with less than
    :data:`HEADING_MIN_S` of such samples.

    Parameters
    ----------
    t_s
        Times, (n,), s.
    acc_up, gyr_up
        Specific force (m/s²) and angular velocity (rad/s), (n, 3), in an earth frame with z up.
    """
    t = np.asarray(t_s, dtype=np.float64)
    if t.size < 3:
        return None
    rate = float(1.0 / np.median(np.diff(t)))
    offset, _ = gyro_offset(t, acc_up, gyr_up, rate)
    r = np.nan_to_num(gyr_up[:, 2] - offset[:, 2])
    psi_int = np.concatenate([[0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) * np.diff(t))])
    w = round(rate)
    h = _moving_mean(acc_up[:, :2], w)
    mag = np.hypot(h[:, 0], h[:, 1])
    straight = (mag >= HEADING_MIN_ACC_M_S2) & (np.abs(_moving_mean(r, w)) < HEADING_MAX_YAW_RATE_RAD_S)
    if straight.sum() < HEADING_MIN_S * rate:
        return None
    delta = np.arctan2(h[straight, 1], h[straight, 0]) - psi_int[straight]
    weights = mag[straight] ** 2
    mean2 = np.sum(weights * np.exp(2j * delta)) / np.sum(weights)
    psi = psi_int + 0.5 * float(np.angle(mean2))
    spread = float(np.degrees(np.sqrt(-2.0 * np.log(max(abs(mean2), 1e-12))) / 2.0))
    psi, sign_from = _forward(t, psi, acc_up, r)
    return HeadingEstimate(psi, spread, float(straight.sum() / rate), sign_from)


def _forward(t: FloatArray, psi: FloatArray, acc_up: FloatArray, r: FloatArray) -> tuple[FloatArray, str]:
    """``psi`` or ``psi + π``, whichever points forward (see :func:`estimate_heading`)."""
    c, s = np.cos(psi), np.sin(psi)
    a_x = np.nan_to_num(c * acc_up[:, 0] + s * acc_up[:, 1])
    a_y = np.nan_to_num(-s * acc_up[:, 0] + c * acc_up[:, 1])
    turning = np.abs(r) > HEADING_MAX_YAW_RATE_RAD_S
    if turning.sum() >= 3 and np.std(a_y[turning]) > 0 and np.std(r[turning]) > 0:
        corr = float(np.corrcoef(a_y[turning], r[turning])[0, 1])
        if abs(corr) > 0.3:
            return (psi if corr > 0 else psi + np.pi), "turns"
    v = np.concatenate([[0.0], np.cumsum(0.5 * (a_x[1:] + a_x[:-1]) * np.diff(t))])
    return (psi if np.mean(v) >= 0 else psi + np.pi), "speed"
