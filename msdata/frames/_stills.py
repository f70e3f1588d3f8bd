"""Still periods of a sensor: quiet acc and gyro, slow, upright and the least accelerated of the
candidates (``docs/session.md`` §4.6)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata._arrays import finite_rows
from msdata.frames._axes import FloatArray

Span = tuple[float, float]


def _still_mask(
    acc: FloatArray | None, gyr: FloatArray | None, n: int, *, w: int, acc_std_m_s2: float, gyr_rad_s: float
) -> NDArray[np.bool_]:
    from scipy.ndimage import uniform_filter1d

    still = np.ones(n, dtype=bool)
    if acc is not None:
        acc = _recorded_axes(acc)
        ok = finite_rows(acc)
        a0 = np.where(ok[:, None], acc, 0.0)
        m1 = uniform_filter1d(a0, w, axis=0, mode="nearest")
        m2 = uniform_filter1d(a0 * a0, w, axis=0, mode="nearest")
        sd = np.sqrt(np.maximum(m2 - m1 * m1, 0.0))
        bad = uniform_filter1d((~ok).astype(np.float64), w, mode="nearest") > 0
        still &= np.all(sd < acc_std_m_s2, axis=1) & ~bad
    if gyr is not None:
        gyr = _recorded_axes(gyr)
        ok = finite_rows(gyr)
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
    finite = finite_rows(acc)
    increasing = t.size < 2 or bool(np.all(t[1:] > t[:-1]))  # a stream's times always are
    norms = []
    for a0, b0 in spans:
        rows = _rows_within(t, acc, finite, increasing, a0, b0)
        norms.append(float(np.linalg.norm(rows.mean(axis=0))) if len(rows) else np.inf)
    ref = min(norms)
    return [sp for sp, n in zip(spans, norms, strict=True) if n - ref <= excess]


def _rows_within(
    t: FloatArray, acc: FloatArray, finite: NDArray[np.bool_], increasing: bool, a0: float, b0: float
) -> FloatArray:
    """The finite rows of ``acc`` whose time is within [a0, b0], in sample order: found by bisection
    when ``t`` is ``increasing`` (the time over every span is then linear in the drive's length, not
    quadratic), else by comparing every time."""
    if increasing:
        i, j = int(np.searchsorted(t, a0, "left")), int(np.searchsorted(t, b0, "right"))
        return acc[i:j][finite[i:j]]
    return acc[(t >= a0) & (t <= b0) & finite]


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


def _unit_rows(v: FloatArray) -> FloatArray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray(v / np.linalg.norm(v, axis=1, keepdims=True), dtype=np.float64)
