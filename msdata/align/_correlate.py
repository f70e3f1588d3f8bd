"""Cross-correlation: the exact Pearson correlation at every lag (:func:`normalized_xcorr`), its peak
(:func:`correlation_peak`) and the offset between two signals (:func:`estimate_offset`)."""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.align._grid import FloatArray, _interp_nan, _lowpass, make_grid


def normalized_xcorr(x: ArrayLike, y: ArrayLike, max_lag: int) -> tuple[NDArray[np.int64], FloatArray]:
    """Pearson correlation of ``x[i]`` with ``y[i + L]`` for every lag ``L`` in ``[-max_lag, max_lag]``.

    Exact Pearson r on the overlapping, non-NaN pairs of each lag (not the biased FFT estimate), from
    six FFT cross-correlations of the masked sums (n, Σx, Σy, Σx², Σy², Σxy), so the cost is
    O(n log n). A positive lag means ``y`` follows ``x`` (``y(t) ≈ x(t − L·Δt)``).

    Parameters
    ----------
    x, y
        Samples on the same uniform grid, shape (..., n) and (..., m) (leading axes: a batch of
        independent pairs, e.g. windows); NaN marks a missing sample.
    max_lag
        Largest lag, samples.

    Returns
    -------
    lags, r
        Lags (samples), shape (2·max_lag + 1,), and the correlation at each lag, shape
        (..., 2·max_lag + 1) (NaN where fewer than 3 pairs overlap or a variance is zero).

    Examples
    --------
    >>> t = np.arange(500) / 50.0
    >>> x = np.sin(2 * np.pi * 0.3 * t) + 0.3 * np.sin(2 * np.pi * 1.1 * t)
    >>> lags, r = normalized_xcorr(x[:-7], x[7:], 20)   # y leads x by 7 samples
    >>> int(lags[np.nanargmax(r)])
    -7
    """
    xa = np.asarray(x, dtype=np.float64)
    ya = np.asarray(y, dtype=np.float64)
    lags = np.arange(-max_lag, max_lag + 1, dtype=np.int64)
    mx = np.isfinite(xa)
    my = np.isfinite(ya)
    n, sx, sy, sxx, syy, sxy = _lagged_sums(xa, ya, mx, my, lags, max_lag)
    num = n * sxy - sx * sy
    den = (n * sxx - sx * sx) * (n * syy - sy * sy)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = num / np.sqrt(den)
    r[(n < 3) | ~(den > 1e-10 * np.maximum(n, 1) ** 2)] = np.nan
    return lags, np.clip(r, -1.0, 1.0)


def _standardised(a: FloatArray, m: NDArray[np.bool_]) -> FloatArray:
    """``(a − mean) / SD`` along the last axis over the finite samples ``m`` (SD 0 taken as 1), 0 elsewhere:
    standardised first against the cancellation in n·Sxy − Sx·Sy."""
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows
        sd = np.nanstd(a, axis=-1, keepdims=True)
        s = np.where(m, (a - np.nanmean(a, axis=-1, keepdims=True)) / np.where(sd > 0, sd, 1.0), 0.0)
    return np.asarray(np.nan_to_num(s))


def _lagged_sums(
    xa: FloatArray,
    ya: FloatArray,
    mx: NDArray[np.bool_],
    my: NDArray[np.bool_],
    lags: NDArray[np.int64],
    max_lag: int,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """The masked sums over the overlapping pairs ``x[i]``, ``y[i + L]`` at every lag L: n, Σx, Σy, Σx²,
    Σy², Σxy of the standardised samples (:func:`_standardised`), from FFT cross-correlations."""
    from scipy import fft

    xs = _standardised(xa, mx)
    ys = _standardised(ya, my)
    fx = mx.astype(np.float64)
    fy = my.astype(np.float64)
    N = fft.next_fast_len(max(xa.shape[-1] + ya.shape[-1] - 1, 2 * max_lag + 1), real=True)
    X = [fft.rfft(a, N, axis=-1).conj() for a in (fx, xs, xs * xs)]
    Y = [fft.rfft(b, N, axis=-1) for b in (fy, ys, ys * ys)]
    idx = np.mod(lags, N)

    def corr(a: Any, b: Any) -> FloatArray:
        # Σ_i a_i b_{i+L} = irfft(conj(A)·B)[L mod N] (no wrap-around: N ≥ n + m − 1)
        return np.asarray(fft.irfft(a * b, N, axis=-1)[..., idx])

    n = np.round(corr(X[0], Y[0]))
    return n, corr(X[1], Y[0]), corr(X[0], Y[1]), corr(X[2], Y[0]), corr(X[0], Y[2]), corr(X[1], Y[1])


def correlation_peak(
    lags: NDArray[np.int64], r: FloatArray, *, absolute: bool = False
) -> tuple[float, float]:
    """Lag (fractional samples, parabolic interpolation) and value of the maximum of r (or |r|).

    >>> correlation_peak(np.arange(-2, 3), np.array([0.1, 0.5, 0.9, 0.5, 0.1]))
    (0.0, 0.9)
    """
    score = np.abs(r) if absolute else r
    if not np.any(np.isfinite(score)):
        return float("nan"), float("nan")
    k = int(np.nanargmax(score))
    frac = 0.0
    if 0 < k < r.size - 1 and np.all(np.isfinite(score[k - 1 : k + 2])):
        a, b, c = score[k - 1], score[k], score[k + 1]
        den = a - 2 * b + c
        if den < 0:
            frac = float(np.clip(0.5 * (a - c) / den, -0.5, 0.5))
    return float(lags[k] + frac), float(r[k])


def estimate_offset(
    t_ref: ArrayLike,
    x_ref: ArrayLike,
    t: ArrayLike,
    x: ArrayLike,
    *,
    rate_hz: float = 100.0,
    max_lag_s: float = 10.0,
    initial_offset_s: float = 0.0,
    lowpass_hz: float | None = 5.0,
    runner_up: list[tuple[float, float]] | None = None,
    signed: bool = True,
) -> tuple[float, float]:
    """Offset that best aligns signal ``x(t)`` with the reference ``x_ref(t_ref)``, by cross-correlation.

    Both signals are interpolated onto one uniform grid at ``rate_hz`` (with ``x`` shifted by
    ``initial_offset_s``), low-passed, and the exact Pearson correlation is computed for every lag
    within ±``max_lag_s`` (:func:`normalized_xcorr`); the peak is refined by parabolic interpolation.
    The best lag maximises r (``signed``, the default) or, with ``signed=False`` (for signals whose sign
    follows an axis that may point the other way, such as a sensor's own y axis), −r when the most
    negative correlation beats the most positive by :data:`INVERSION_MARGIN`; the peak returned keeps
    its sign, so a negative one says the signals are inverted.

    Returns
    -------
    offset_s, peak
        ``t + offset_s`` is on the reference timeline; ``peak`` is the correlation at the best lag
        (the quality of the estimate, in [-1, 1]). When ``runner_up`` is a list, the offset and
        correlation of the second-best local maximum (≥ 0.25 s away; of the same sign as the peak) are
        appended to it.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> tr = np.arange(0, 120, 0.01); xr = np.convolve(rng.normal(size=tr.size), np.ones(50), "same")
    >>> ts = tr[::2] - 3.21                 # the stream's clock is 3.21 s behind
    >>> xs = np.interp(ts + 3.21, tr, xr)
    >>> off, q = estimate_offset(tr, xr, ts, xs, max_lag_s=5.0)
    >>> round(off, 2), q > 0.99
    (3.21, True)
    """
    tr = np.asarray(t_ref, dtype=np.float64)
    xr = np.asarray(x_ref, dtype=np.float64)
    ts = np.asarray(t, dtype=np.float64) + initial_offset_s
    xs = np.asarray(x, dtype=np.float64)
    t0 = max(tr[0], ts[0]) - max_lag_s
    t1 = min(tr[-1], ts[-1]) + max_lag_s
    if t1 - t0 <= 2 * max_lag_s + 1.0 / rate_hz:
        return float("nan"), float("nan")
    a, b = _on_grid(make_grid(t0, t1, rate_hz), tr, xr, ts, xs, rate_hz, lowpass_hz)
    max_lag = math.ceil(max_lag_s * rate_hz)
    lags, r = normalized_xcorr(a, b, max_lag)
    sign = 1.0 if signed else _dominant_sign(r)
    lag, peak = correlation_peak(lags, sign * r)
    if runner_up is not None:
        off2, r2 = _runner_up(lags, sign * r, lag, rate_hz, initial_offset_s)
        runner_up.append((off2, sign * r2))
    # b follows a by `lag` samples: its events are late, so subtract
    return initial_offset_s - lag / rate_hz, sign * peak


def _on_grid(
    grid: FloatArray,
    tr: FloatArray,
    xr: FloatArray,
    ts: FloatArray,
    xs: FloatArray,
    rate_hz: float,
    lowpass_hz: float | None,
) -> tuple[FloatArray, FloatArray]:
    """Both signals on ``grid`` (:func:`_interp_nan`), low-passed at ``lowpass_hz`` unless it is ``None``."""
    a = _interp_nan(grid, tr, xr)
    b = _interp_nan(grid, ts, xs)
    if lowpass_hz is not None:
        a = _lowpass(a, rate_hz, lowpass_hz)
        b = _lowpass(b, rate_hz, lowpass_hz)
    return a, b


INVERSION_MARGIN = 0.2
"""An unsigned search takes the negative peak only when its magnitude exceeds the positive peak by this
much: the correlation of a periodic signal (a slalom) has a negative lobe half a period away almost as
large as its peak, which must not win."""


def _dominant_sign(r: FloatArray) -> float:
    """−1 when the most negative correlation beats the most positive one by :data:`INVERSION_MARGIN`."""
    finite = r[np.isfinite(r)]
    if finite.size == 0:
        return 1.0
    return -1.0 if -finite.min() >= finite.max() + INVERSION_MARGIN else 1.0


def _runner_up(
    lags: NDArray[np.int64], r: FloatArray, best: float, rate_hz: float, initial: float
) -> tuple[float, float]:
    """The second-highest local maximum of r at least 0.25 s from the best one: (offset_s, r)."""
    from scipy.signal import find_peaks

    if not np.isfinite(best):
        return float("nan"), float("nan")
    rr = np.where(np.isfinite(r), r, -np.inf)
    pk, _ = find_peaks(rr)
    pk = pk[np.abs(lags[pk] - best) > 0.25 * rate_hz]
    if pk.size == 0:
        return float("nan"), float("nan")
    k = int(pk[np.argmax(rr[pk])])
    return initial - float(lags[k]) / rate_hz, float(r[k])
