"""The maths of the per-run metrics (no orchestration: :mod:`msdata.pipeline` applies them to a drive).

Definitions (signals on the common grid of rate fs over the run's samples, NaN samples left out; a_y =
vehicle lateral specific force in vehicle axes, y left, > 0 toward the centre of a left turn; φ_h = head
roll w.r.t. the earth vertical, φ > 0 = right side down; ``docs/session.md`` §5):

- :func:`rms` about zero or about the mean: ``rms_head_roll_deg`` = √(mean φ_h²) about the head-roll
  zero (the declared upright, or the resting posture in the still periods when the mounting is
  estimated), ``rms_head_roll_demeaned_deg`` about the run mean, ``mean_head_roll_deg``;
- :func:`pearson` r(a_y, φ_h): > 0 the head rolls outward with the centrifugal direction (a passive
  passenger), < 0 it tilts into the curve (drivers); NaN when either series is constant;
- :func:`lagged_xcorr`: the lag L (|L| ≤ max) maximising |r(a_y(t), φ_h(t + L))|, > 0 = head after
  vehicle, and r there (sign kept); the pipeline's default range is :func:`quarter_period_lag_s` of the
  run's dominant lateral frequency (one lobe of a periodic r(L)), and :func:`xcorr_lobes` with
  :func:`ambiguous_lobes` tell when two lobes of opposite sign are nearly equal;
- ``rms_lat_acc_m_s2`` = √(mean a_y²); ``msdv_*`` = ISO 2631-1 MSDV (W_f) of a_y and a_z
  (:mod:`msdata.sickness`; lateral MSDV is not standard ISO usage).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.schema import (
    CORR_LAT_ACC_HEAD_ROLL,
    CORR_LAT_ACC_HEAD_ROLL_REL,
    MEAN_HEAD_ROLL_DEG,
    MEAN_HEAD_ROLL_REL_DEG,
    MSDV_Y_M_S1_5,
    MSDV_Z_M_S1_5,
    RMS_HEAD_ROLL_DEG,
    RMS_HEAD_ROLL_DEMEANED_DEG,
    RMS_HEAD_ROLL_REL_DEG,
    RMS_HEAD_ROLL_REL_DEMEANED_DEG,
    RMS_LAT_ACC_M_S2,
    RMS_VEHICLE_ROLL_DEG,
    XCORR_LAG_S,
    XCORR_PEAK,
)

__all__ = [
    "LOBE_TOLERANCE",
    "XCORR_FIXED_LAG_S",
    "XcorrLobe",
    "ambiguous_lobes",
    "circular_mean_deg",
    "fill_nan",
    "head_roll_metrics",
    "is_constant",
    "lagged_xcorr",
    "msdv_of",
    "pearson",
    "quarter_period_lag_s",
    "rms",
    "vehicle_run_metrics",
    "xcorr_lobes",
]

FloatArray = NDArray[np.float64]

XCORR_FIXED_LAG_S: Final = 1.0
"""The fixed lag range of the head-roll vs a_y cross-correlation, s: the cap of the quarter-period range,
its fallback when the dominant frequency is undefined, and the range the lobes are compared over."""

LOBE_TOLERANCE: Final = 0.05
"""Two lobes of opposite sign whose |r| differ by at most this are nearly equal (:func:`ambiguous_lobes`)."""


def rms(x: ArrayLike, *, remove_mean: bool = False) -> float:
    """Root mean square of the finite samples of ``x`` (about zero, or about the mean).

    >>> t = np.arange(0, 10, 0.001)
    >>> round(rms(3.0 * np.sin(2 * np.pi * t)), 6), round(3.0 / 2**0.5, 6)
    (2.12132, 2.12132)
    """
    a = np.asarray(x, dtype=np.float64)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return float("nan")
    if remove_mean:
        a = a - a.mean()
    return float(np.sqrt(np.mean(a * a)))


def is_constant(x: ArrayLike, *, rtol: float = 1e-9, atol: float = 1e-12) -> bool:
    """True when the finite samples of ``x`` vary by no more than rounding: peak-to-peak ≤ atol + rtol·max|x|.

    A series computed through rotations is never exactly constant (a head rigidly fixed to the car gives
    a relative roll varying at 1e-16 rad); its correlation with anything is meaningless.

    >>> is_constant([0.1, 0.1 + 1e-17, 0.1]), is_constant([0.0, 1e-6])
    (True, False)
    """
    a = np.asarray(x, dtype=np.float64)
    a = a[np.isfinite(a)]
    if a.size < 2:
        return True
    return float(np.ptp(a)) <= atol + rtol * float(np.max(np.abs(a)))


def pearson(x: ArrayLike, y: ArrayLike) -> float:
    """Pearson correlation of the pairs where both are finite (NaN for < 3 pairs or a constant series,
    :func:`is_constant`).

    >>> pearson([1, 2, 3, 4], [-2, -4, -6, -8])
    -1.0
    >>> pearson([1, 2, 3, 4], [5, 5, 5, 5])
    nan
    """
    a = np.asarray(x, dtype=np.float64)
    b = np.asarray(y, dtype=np.float64)
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 3 or is_constant(a[ok]) or is_constant(b[ok]):
        return float("nan")
    a = a[ok] - a[ok].mean()
    b = b[ok] - b[ok].mean()
    den = math.sqrt(float(a @ a) * float(b @ b))
    if den == 0:
        return float("nan")
    return float(np.clip(float(a @ b) / den, -1.0, 1.0))


def lagged_xcorr(
    x: ArrayLike, y: ArrayLike, fs_hz: float, *, max_lag_s: float = 1.0, lobes_only: bool = False
) -> tuple[float, float]:
    """Lag maximising |r(x(t), y(t + L))| within ±``max_lag_s`` and the correlation there.

    Exact Pearson r on the overlapping finite pairs of each lag (:func:`msdata.align.normalized_xcorr`)
    at every whole sample lag |L| ≤ ``max_lag_s``, peak refined by parabolic interpolation of |r|. A
    positive lag means ``y`` follows ``x``. NaN, NaN when either series is constant.

    Parameters
    ----------
    x, y
        Samples on one uniform grid (NaN: missing).
    fs_hz
        Sample rate, Hz.
    max_lag_s
        Search range, s.
    lobes_only
        Take the strongest lobe inside the range (:func:`xcorr_lobes`: a maximum of |r| not on the
        range's edge), the edge only when there is none. Without it the largest |r| may sit on the edge
        while |r| still rises toward a lobe beyond it: with a quarter-period range (one lobe of a
        periodic r(L)) the flank of the neighbouring lobe, of the opposite sign, half a period away.

    Returns
    -------
    lag_s, peak
        Lag, s, and r at the best integer lag (sign kept).

    Examples
    --------
    >>> t = np.arange(0, 30, 0.01)
    >>> x = np.sin(2 * np.pi * 0.3 * t)
    >>> lag, r = lagged_xcorr(x, np.sin(2 * np.pi * 0.3 * (t - 0.25)), 100.0)
    >>> round(lag, 2), round(r, 3)
    (0.25, 1.0)
    """
    from msdata.align import correlation_peak

    xc = _xcorr(x, y, fs_hz, max_lag_s)
    if xc is None:
        return float("nan"), float("nan")
    lags, r = xc
    if lobes_only:
        lobes = _lobes(lags, r, fs_hz)
        if lobes:
            return lobes[0].lag_s, lobes[0].r
    lag, peak = correlation_peak(lags, r, absolute=True)
    return lag / fs_hz, peak


def _xcorr(
    x: ArrayLike, y: ArrayLike, fs_hz: float, max_lag_s: float
) -> tuple[NDArray[np.int64], FloatArray] | None:
    """Lags (samples, |L| ≤ ``max_lag_s``, at least one) and r at each; ``None`` for a constant series."""
    from msdata.align import normalized_xcorr

    if is_constant(x) or is_constant(y):
        return None
    max_lag = max(1, math.floor(max_lag_s * fs_hz + 1e-6))  # within the range (1e-6: rounding of the product)
    return normalized_xcorr(x, y, max_lag)


def quarter_period_lag_s(freq_hz: float, *, max_lag_s: float = XCORR_FIXED_LAG_S) -> float:
    """The lag range that holds one lobe of a periodic cross-correlation: a quarter of the period,
    1 / (4 f), s, capped at ``max_lag_s``; ``max_lag_s`` when ``freq_hz`` is NaN or not positive.

    For a_y = sin(2π f t) and a head roll lagging by L₀, r(L) = cos(2π f (L − L₀)): its lobes (|r| = 1)
    are half a period apart with alternating sign, so within ±T/4 there is exactly one (the
    representative of L₀ with |L| ≤ T/4).

    Parameters
    ----------
    freq_hz
        The dominant frequency of a_y (``lat_freq_hz``), Hz.
    max_lag_s
        The cap and the fallback, s.

    >>> round(quarter_period_lag_s(0.37), 4), quarter_period_lag_s(0.2), quarter_period_lag_s(float("nan"))
    (0.6757, 1.0, 1.0)
    """
    if not (math.isfinite(freq_hz) and freq_hz > 0):
        return float(max_lag_s)
    return float(min(0.25 / freq_hz, max_lag_s))


@dataclass(frozen=True)
class XcorrLobe:
    """One lobe of r(L) = r(x(t), y(t + L)): a local maximum of |r|.

    Attributes
    ----------
    lag_s
        Lag of the maximum of |r|, s (parabolic refinement; > 0: ``y`` follows ``x``).
    r
        Pearson r at the best integer lag (sign kept).
    """

    lag_s: float
    r: float


def xcorr_lobes(
    x: ArrayLike, y: ArrayLike, fs_hz: float, *, max_lag_s: float = XCORR_FIXED_LAG_S
) -> list[XcorrLobe]:
    """The lobes of r(x(t), y(t + L)) within ±``max_lag_s``, strongest |r| first.

    A lobe is an integer lag strictly inside the range where |r| is at least its neighbours' and above
    one of them (a maximum at the edge of the range is not a lobe: its peak may lie beyond). Lags and r
    as :func:`lagged_xcorr` (exact Pearson r per lag, parabolic refinement of |r|). Empty when either
    series is constant.

    Examples
    --------
    >>> t = np.arange(0, 60, 0.01)
    >>> x = np.sin(2 * np.pi * 0.37 * t)
    >>> lobes = xcorr_lobes(x, np.sin(2 * np.pi * 0.37 * (t - 0.5)), 100.0)
    >>> [(round(b.lag_s, 2), round(b.r, 3)) for b in lobes]
    [(0.5, 1.0), (-0.85, -1.0)]
    """
    xc = _xcorr(x, y, fs_hz, max_lag_s)
    return [] if xc is None else _lobes(*xc, fs_hz)


def _lobes(lags: NDArray[np.int64], r: FloatArray, fs_hz: float) -> list[XcorrLobe]:
    """The interior local maxima of |r| (≥ both neighbours, > one), refined as
    :func:`msdata.align.correlation_peak`, strongest first (ties: the earlier lag)."""
    score = np.abs(r)
    a, b, c = score[:-2], score[1:-1], score[2:]
    with np.errstate(invalid="ignore"):
        peak = (b >= a) & (b >= c) & (b > np.minimum(a, c))  # NaN compares False
    out = []
    for k in np.flatnonzero(peak) + 1:
        a_, b_, c_ = score[k - 1], score[k], score[k + 1]
        den = a_ - 2 * b_ + c_
        frac = float(np.clip(0.5 * (a_ - c_) / den, -0.5, 0.5)) if den < 0 else 0.0
        out.append(XcorrLobe((float(lags[k]) + frac) / fs_hz, float(r[k])))
    return sorted(out, key=lambda lobe: -abs(lobe.r))


def ambiguous_lobes(
    lobes: list[XcorrLobe], *, tolerance: float = LOBE_TOLERANCE
) -> tuple[XcorrLobe, XcorrLobe] | None:
    """The strongest positive and the strongest negative lobe, strongest first, when their |r| differ by
    at most ``tolerance``; ``None`` when they do not, or when there are not lobes of both signs.

    For a periodic slalom the two are the same response read half a period apart (r(L) repeats with
    alternating sign): which one maximises |r| is then decided by the run's edges and noise.

    >>> ambiguous_lobes([XcorrLobe(0.57, -0.906), XcorrLobe(-0.74, 0.904)])
    (XcorrLobe(lag_s=0.57, r=-0.906), XcorrLobe(lag_s=-0.74, r=0.904))
    >>> ambiguous_lobes([XcorrLobe(0.3, 0.95), XcorrLobe(-1.0, -0.7)]) is None
    True
    """
    pos = max((b for b in lobes if b.r > 0), key=lambda b: b.r, default=None)
    neg = min((b for b in lobes if b.r < 0), key=lambda b: b.r, default=None)
    if pos is None or neg is None or abs(abs(pos.r) - abs(neg.r)) > tolerance:
        return None
    return (pos, neg) if pos.r >= -neg.r else (neg, pos)


def fill_nan(a: ArrayLike) -> FloatArray:
    """A copy of ``a`` ((n,) or (n, k)) with NaN samples bridged linearly per column (edges held).

    >>> fill_nan([1.0, np.nan, 3.0]).tolist()
    [1.0, 2.0, 3.0]
    """
    out = np.array(a, dtype=np.float64, copy=True)
    cols = out.reshape(out.shape[0], -1)
    idx = np.arange(cols.shape[0])
    for j in range(cols.shape[1]):
        ok = np.isfinite(cols[:, j])
        if ok.any() and not ok.all():
            cols[:, j] = np.interp(idx, idx[ok], cols[ok, j])
    return out


def msdv_of(a: ArrayLike, fs_hz: float) -> list[float]:
    """W_f-weighted MSDV of each column of ``a`` (n, k), m/s^1.5 (masked samples bridged linearly; NaN
    for a column without data)."""
    from msdata.sickness import msdv

    arr = np.asarray(a, dtype=np.float64)
    ok = np.isfinite(arr).sum(axis=0) >= 2
    out = [float("nan")] * arr.shape[1]
    if ok.any():
        vals = np.asarray(msdv(fill_nan(arr[:, ok]), fs_hz, weighted=True, axis=0), dtype=np.float64)
        for j, v in zip(np.flatnonzero(ok), vals.reshape(-1), strict=True):
            out[int(j)] = float(v)
    return out


def circular_mean_deg(x_rad: ArrayLike) -> float:
    """Circular mean of angles (rad) in degrees (NaN when none is finite)."""
    x = np.asarray(x_rad, dtype=np.float64)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan")
    return float(np.degrees(np.angle(np.mean(np.exp(1j * x)))))


def head_roll_metrics(
    a_y: ArrayLike,
    roll_rad: ArrayLike,
    roll_rel_rad: ArrayLike,
    fs_hz: float,
    *,
    max_lag_s: float = 1.0,
    lobes_only: bool = False,
) -> dict[str, float]:
    """The head-roll columns of one run × role (see the module notes), degrees and dimensionless.

    Parameters
    ----------
    a_y
        Vehicle lateral specific force, m/s², vehicle axes (y left).
    roll_rad, roll_rel_rad
        Head roll w.r.t. the earth vertical and relative to the vehicle, rad (> 0 right side down).
    fs_hz
        Sample rate, Hz.
    max_lag_s, lobes_only
        Lag search range of :func:`lagged_xcorr`, s, and whether it takes the strongest lobe inside
        it (the pipeline's quarter-period range) or the largest |r|, edges included (a fixed range).
    """
    roll = np.asarray(roll_rad, dtype=np.float64)
    rel = np.asarray(roll_rel_rad, dtype=np.float64)
    lag, peak = lagged_xcorr(a_y, roll, fs_hz, max_lag_s=max_lag_s, lobes_only=lobes_only)
    return {
        RMS_HEAD_ROLL_DEG: math.degrees(rms(roll)),
        RMS_HEAD_ROLL_DEMEANED_DEG: math.degrees(rms(roll, remove_mean=True)),
        MEAN_HEAD_ROLL_DEG: math.degrees(float(np.nanmean(roll))),
        CORR_LAT_ACC_HEAD_ROLL: pearson(a_y, roll),
        XCORR_LAG_S: lag,
        XCORR_PEAK: peak,
        RMS_HEAD_ROLL_REL_DEG: math.degrees(rms(rel)),
        RMS_HEAD_ROLL_REL_DEMEANED_DEG: math.degrees(rms(rel, remove_mean=True)),
        MEAN_HEAD_ROLL_REL_DEG: math.degrees(float(np.nanmean(rel))),
        CORR_LAT_ACC_HEAD_ROLL_REL: pearson(a_y, rel),
    }


def vehicle_run_metrics(
    acc_vehicle: ArrayLike, roll_vehicle_rad: ArrayLike, fs_hz: float, *, msdv: bool = True
) -> dict[str, float]:
    """The vehicle columns of one run: RMS a_y (m/s²), MSDV of a_y and a_z (m/s^1.5), RMS vehicle roll
    (deg); ``acc_vehicle`` (n, 3) in vehicle axes, m/s²."""
    acc = np.asarray(acc_vehicle, dtype=np.float64)
    out = {
        RMS_LAT_ACC_M_S2: rms(acc[:, 1]),
        RMS_VEHICLE_ROLL_DEG: math.degrees(rms(roll_vehicle_rad)),
        MSDV_Y_M_S1_5: float("nan"),
        MSDV_Z_M_S1_5: float("nan"),
    }
    if msdv and acc.shape[0] >= 2:
        out[MSDV_Y_M_S1_5], out[MSDV_Z_M_S1_5] = msdv_of(acc[:, 1:3], fs_hz)
    return out
