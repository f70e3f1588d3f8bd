"""Mountings from still periods (``docs/session.md`` §4.6): :func:`estimate_mounting` and its steps.

The method (the parameters named are those of :func:`estimate_mounting`):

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
car accelerating) minus before it (braking) points forward (+x), except the two windows of a trip between
consecutive stills that point against each other (one of the two was a steady cruise, not a stop);
without acc it stays 0.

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
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata._arrays import finite_rows
from msdata.errors import Finding, ParameterError, describe
from msdata.findings import Code
from msdata.frames._axes import GRAVITY_M_S2, FloatArray, _rot
from msdata.frames._stills import Span, _unit_rows, detect_stills

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation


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
    ok = sel & finite_rows(up_s) & finite_rows(up_b)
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
) -> tuple[float, float, int]:
    """Mounting yaw from the car's forward acceleration after each still and its braking before it:
    (yaw rad: from the levelled sensor's +x to the car's forward direction, about +z; the largest mean
    horizontal specific force of a window kept, m/s²; the number of windows left out as inconsistent).

    Each window's mean horizontal specific force (levelled sensor axes; braking turned around) should
    point forward. Windows below ``min_m_s2`` (the car not speeding up or braking there) are left out, and
    so are the two windows of a trip between consecutive stills that point against each other (negative
    dot product): the car then sped up at both ends or braked at both, so one of the two was no stop but
    a steady cruise (which acc and gyro without a speed cannot tell from a stop) and the sign rule fails
    there. The others' directions are averaged, weighted by their size."""
    wins: list[list[FloatArray | None]] = []
    for a, b in stills:
        fa, fb = _window_force(tt, acc, tilt, b, b + window_s), _window_force(tt, acc, tilt, a - window_s, a)
        wins.append([fa, None if fb is None else -fb])  # [after, before turned around]

    def big(v: FloatArray | None) -> bool:
        return v is not None and float(np.hypot(v[0], v[1])) >= min_m_s2

    order = sorted(range(len(stills)), key=lambda k: stills[k][0])
    left_out = 0
    for k0, k1 in pairwise(order):
        fa, fb = wins[k0][0], wins[k1][1]
        if fa is not None and fb is not None and big(fa) and big(fb) and float(fa @ fb) < 0.0:
            wins[k0][0] = wins[k1][1] = None
            left_out += 2
    h = np.zeros(2)
    best = 0.0
    for hk in (v for pair in wins for v in pair if v is not None):
        best = max(best, float(np.hypot(hk[0], hk[1])))
        if big(hk):
            h += hk
    if not np.any(h):
        return 0.0, best, left_out
    return float(np.arctan2(h[1], h[0])), best, left_out


def _window_force(tt: FloatArray, acc: FloatArray, tilt: Rotation, lo: float, hi: float) -> FloatArray | None:
    """Mean horizontal specific force (x, y) of the levelled sensor over (lo, hi], m/s², or ``None`` with
    fewer than 3 valid samples there."""
    win = (tt > lo) & (tt <= hi) & finite_rows(acc)
    if win.sum() < 3:
        return None
    return np.asarray(np.mean(tilt.apply(acc[win])[:, :2], axis=0), dtype=np.float64)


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
    """Estimate ``body_from_sensor`` from still periods and the car's motion (:mod:`msdata.frames._mounting`).

    Parameters
    ----------
    t, acc, gyr, speed_m_s
        Grid times, s; on them sensor-axes (FLU) specific force, m/s², angular velocity, rad/s, speed, m/s.
    up_in_sensor, up_in_body
        Up direction (n, 3) in sensor axes (orientation-only sensors); in body axes (n, 3) or (3,), +z.
    rate_hz, source_rate_hz
        The grid's rate; the sensor's own before resampling (noise lag: two of its samples, else 0.05 s), Hz.
    stills, still_s, declared
        Still periods, s (``still_s``: one; else :func:`detect_stills`); a declared calibration: kept.
    accel_window_s, min_forward_m_s2, max_motion_m_s2, max_motion_deg, max_spread_deg
        The yaw's window, s, and least forward force, m/s²; the most motion, m/s² or ° RMS, and spread, °.
    from_drive, min_stills, min_motion_s, max_road_tilt_deg
        The estimate from the drive itself (the fewest stills trusted, the least motion, s, road tilt, °).

    Returns
    -------
    estimate, findings
        ``still_missing`` (error, identity returned), ``still_moving``, ``mounting_stills_disagree``,
        ``mounting_road_tilt``, ``mounting_from_drive`` (warnings), ``mounting_yaw``.
    """
    tt, a, g, up_s = _mounting_inputs(t, acc, gyr, up_in_sensor, from_drive, up_in_body)
    if up_s is None:
        return _identity(label, "no acc or orientation to estimate the mounting from")
    spans = _stills_for(tt, a, g, up_s, rate_hz, stills, still_s)
    drive = _drive_up(tt, a, spans, min_motion_s) if from_drive and a is not None else None
    found = _found_stills(tt, a, up_s, up_in_body, spans, _noise_lag(rate_hz, source_rate_hz))
    if not found and drive is None:
        return _no_still(label, spans)
    used, findings = _reject_moving(found, a is not None, declared, max_motion_m_s2, max_motion_deg, label)
    opts = _MountOptions(
        accel_window_s, min_forward_m_s2, max_spread_deg, min_stills, max_road_tilt_deg, rate_hz, from_drive
    )
    return _combine(tt, a, g, speed_m_s, used, len(found) - len(used), drive, label, findings, opts)


def _mounting_inputs(
    t: ArrayLike,
    acc: ArrayLike | None,
    gyr: ArrayLike | None,
    up_in_sensor: ArrayLike | None,
    from_drive: bool,
    up_in_body: ArrayLike | None,
) -> tuple[FloatArray, FloatArray | None, FloatArray | None, FloatArray | None]:
    """Times, acc and gyro as float arrays and the sensor's up direction (:func:`_up_sensor`); the estimate
    from the drive with an up direction other than +z raises :class:`ParameterError`."""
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
    return tt, a, g, _up_sensor(a, up_in_sensor)


def _up_sensor(a: FloatArray | None, up_in_sensor: ArrayLike | None) -> FloatArray | None:
    """The sensor's up direction per sample (unit rows, sensor axes): its acc, else ``up_in_sensor``
    (from its orientation), else ``None``."""
    if a is not None:
        return _unit_rows(a)
    if up_in_sensor is not None:
        return _unit_rows(np.asarray(up_in_sensor, dtype=np.float64))
    return None


def _noise_lag(rate_hz: float, source_rate_hz: float | None) -> int:
    """The lag of the noise estimate, grid samples: two of the sensor's own samples, else 0.05 s."""
    return max(1, int(np.ceil(2.0 * rate_hz / source_rate_hz)) if source_rate_hz else round(0.05 * rate_hz))


def _found_stills(
    tt: FloatArray,
    a: FloatArray | None,
    up_s: FloatArray,
    up_in_body: ArrayLike | None,
    spans: list[Span],
    lag: int,
) -> list[_Still]:
    """The statistics of every still period with enough valid samples (:func:`_still_stats`), the body's
    up direction from ``up_in_body`` (:func:`_up_body`)."""
    up_b = _up_body(up_in_body, tt.size)
    found = []
    for sp in spans:
        st = _still_stats((tt >= sp[0]) & (tt <= sp[1]), a, up_s, up_b, lag)
        if st is not None:
            found.append(_Still(sp, st.up_sensor, st.up_body, st.motion, st.gnorm, st.n, st.noise))
    return found


def _no_still(label: str, spans: list[Span]) -> tuple[MountingEstimate, list[Finding]]:
    """The identity and ``still_missing``: no still period (or none with valid samples of this sensor)."""
    return _identity(
        label,
        "no still period found (≥ 0.5 s with acc SD < 0.15 m/s² and gyro < 0.03 rad/s) to estimate "
        "the mounting"
        + (" (or one without valid samples of this sensor)" if spans else "")
        + ": identity used; give still = { start_s, end_s } in the drive",
    )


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
    """The still periods in which the sensor did not move (all of them, with ``still_moving``, when it moved
    in every one or in a declared calibration); ``still_rejected`` names those left out."""
    if not found:
        return [], []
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
    moving = finite_rows(a)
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
    ok = finite_rows(a)
    h = uniform_filter1d(lev[:, :2], w, axis=0, mode="nearest")
    if speed is not None and np.isfinite(speed).sum() > 10 * w:
        v = np.interp(tt, tt[np.isfinite(speed)], speed[np.isfinite(speed)])
        ref, how, turn = np.gradient(uniform_filter1d(v, w, mode="nearest"), tt), "speed", 0.0
    elif gyr is not None and finite_rows(gyr[:, :]).sum() > 10 * w:
        r = np.asarray(tilt.apply(np.nan_to_num(gyr)), dtype=np.float64)[:, 2]
        ref, how, turn = uniform_filter1d(r, w, mode="nearest"), "turns", np.pi / 2
        ok &= finite_rows(gyr)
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
    """The estimate from the still periods used (or the drive): the tilt (:func:`_pick_tilt`), then the yaw
    about the vertical (:func:`_mounting_yaw`); their findings appended to ``findings``."""
    R = _rot()
    tilt, spread, source, residual = _pick_tilt(used, drive, label, findings, o)
    yaw, yaw_src = _mounting_yaw(tt, a, g, speed, used, tilt, label, findings, o)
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


def _mounting_yaw(
    tt: FloatArray,
    a: FloatArray | None,
    g: FloatArray | None,
    speed: ArrayLike | None,
    used: list[_Still],
    tilt: Rotation,
    label: str,
    findings: list[Finding],
    o: _MountOptions,
) -> tuple[float, str]:
    """The mounting yaw, rad, and where it came from (``"stills"``, ``"speed"``, ``"turns"``, or ``""`` and
    0 with a ``mounting_yaw`` finding appended to ``findings``): the forward acceleration around the
    stills (:func:`_forward_yaw`), else (``from_drive``) the drive (:func:`_drive_yaw`)."""
    yaw, yaw_src = 0.0, ""
    if a is not None:
        yaw, h, left_out = _forward_yaw(
            tt, a, tilt, [s.span for s in used], o.accel_window_s, o.min_forward_m_s2
        )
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
                    f"{h:.2f} m/s² < {o.min_forward_m_s2:g} m/s² within {o.accel_window_s:g} s"
                    + (
                        f"; {left_out} windows left out: a trip sped up, or braked, at both ends"
                        if left_out
                        else ""
                    )
                    + ")"
                    + (" nor a clear relation to the speed or turns over the drive" if o.from_drive else "")
                    + ": mounting yaw not estimated (0)",
                    stream=label or None,
                )
            )
    else:
        findings.append(
            Code.MOUNTING_YAW.finding(
                "an orientation-only sensor cannot tell its mounting yaw: roll and pitch estimated, yaw 0 "
                "(the sensor taken as facing forward; turned by ψ, it would measure the roll scaled by "
                "about cos ψ with sin ψ of the pitch mixed in, 1.5 % less roll at 10°; the heading offset "
                "absorbs the heading only; give the mounting in the manifest if the sensor is turned)",
                stream=label or None,
                severity="info",
            )
        )
    return yaw, yaw_src
