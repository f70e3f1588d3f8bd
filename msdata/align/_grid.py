"""Uniform grids, the zero-phase low-pass and the interpolation without bridging long holes that the clock
estimate and the resampling share."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from msdata._arrays import finite_rows
from msdata.errors import ParameterError, describe

FloatArray = NDArray[np.float64]


def make_grid(t0_s: float, t1_s: float, rate_hz: float) -> FloatArray:
    """Uniform grid ``k / rate_hz`` for every integer k with ``t0_s ≤ k/rate_hz ≤ t1_s`` (s).

    Grid points are integer multiples of the sample interval, so two grids at one rate share points.

    >>> make_grid(0.013, 0.05, 100.0).tolist()
    [0.02, 0.03, 0.04, 0.05]
    """
    if not rate_hz > 0:
        raise ParameterError(
            describe("rate must be positive", field="rate_hz", expected="> 0", found=str(rate_hz))
        )
    k0 = math.ceil(t0_s * rate_hz - 1e-9)
    k1 = math.floor(t1_s * rate_hz + 1e-9)
    return np.arange(k0, k1 + 1, dtype=np.float64) / rate_hz


def _lowpass(x: FloatArray, fs_hz: float, cutoff_hz: float, order: int = 4) -> FloatArray:
    """Zero-phase Butterworth low-pass of the finite samples (NaN kept; NaN runs split segments)."""
    from scipy import signal

    if cutoff_hz >= 0.5 * fs_hz:
        return x
    sos = signal.butter(order, cutoff_hz, fs=fs_hz, output="sos")
    out = np.array(x, dtype=np.float64, copy=True)
    fin: NDArray[np.bool_] = finite_rows(x)
    for a, b in _finite_runs(fin):
        seg = x[a:b]
        padlen = 3 * (2 * sos.shape[0] + 1)
        if seg.shape[0] > padlen:
            out[a:b] = signal.sosfiltfilt(sos, seg, axis=0)
    return out


def _finite_runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """[start, stop) index pairs of the runs of True in ``mask``."""
    m = np.concatenate([[False], mask, [False]])
    d = np.diff(m.astype(np.int8))
    starts = np.flatnonzero(d == 1)
    stops = np.flatnonzero(d == -1)
    return list(zip(starts.tolist(), stops.tolist(), strict=True))


def _interp_nan(grid: FloatArray, t: FloatArray, x: FloatArray) -> FloatArray:
    ok = np.isfinite(x)
    if ok.sum() < 2:
        return np.full(grid.size, np.nan)
    tt, xx = t[ok], x[ok]
    out = np.interp(grid, tt, xx, left=np.nan, right=np.nan)
    # do not bridge holes longer than 1 s in the source
    dt = np.diff(tt)
    big = np.flatnonzero(dt > 1.0)
    for k in big:
        out[(grid > tt[k]) & (grid < tt[k + 1])] = np.nan
    return out
