"""Quantities derived from an orientation series: the angular velocity in body axes, and the slowly varying
heading offset between two devices that agree on the vertical only."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from msdata import _quat
from msdata._arrays import finite_rows
from msdata.frames._axes import FloatArray, _as_quat, _rot, _unit_rows, yaw_angle

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation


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
    r, ok = _unit_rows(q)
    step = _quat.product(_quat.inverse(r[:-1]), r[1:])  # R_k⁻¹ R_{k+1}, as Rotation computes it
    inc = _quat.rotation_vectors(step)
    dt = np.diff(tt)
    mid = inc / dt[:, None]
    limit = 1.5 * float(np.median(dt)) if max_dt_s is None else max_dt_s
    bad = ~(ok[:-1] & ok[1:]) | (dt > limit)
    mid[bad] = np.nan
    out = _mean_of_neighbours(mid)
    out[~ok] = np.nan
    return out


def _mean_of_neighbours(mid: FloatArray) -> FloatArray:
    """Each sample's mean of its two intervals' values (``mid``, one row fewer than the samples), or the
    one valid interval's at an edge or a gap, NaN where neither is: ``np.nanmean`` of the two,
    computed as it does (NaN taken as +0 in the sum of the interval before and the one after, divided
    by the count of values: the same bits), without stacking them into one array three times the
    size of the stream."""
    have = ~np.isnan(mid)
    filled = np.where(have, mid, 0.0)
    zero = np.zeros((1, 3))
    before = np.concatenate([zero, filled])  # the interval before each sample (+0: none)
    after = np.concatenate([filled, zero])
    count = np.concatenate([zero, have]) + np.concatenate([have, zero])
    with np.errstate(invalid="ignore"):
        return np.asarray(((0.0 + before) + after) / count, dtype=np.float64)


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
    valid = finite_rows(earth_from_head) & span
    out[valid] = np.angle(np.exp(1j * full[valid]))
    return out


def _yaw_rotation(delta: FloatArray) -> FloatArray:
    ok = np.isfinite(delta)
    q = np.full((delta.size, 4), np.nan)
    q[ok] = _rot().from_euler("Z", delta[ok][:, None]).as_quat()
    return q
