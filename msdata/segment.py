"""Run segmentation: cut a drive into slalom runs, from manifest windows or automatically.

Automatic detection (:func:`detect_runs`) works on the vehicle's lateral specific force a_y (vehicle
axes, m/s², a_y > 0 = left) on the common grid. A run is the slalom from the start of its entry ramp
(one pylon gap before the first pylon, where the path leaves the straight line) to the end of its exit
ramp (one gap after the last pylon), the convention of the sample session's ``truth.json``.

1. a_y is band-passed: 2nd-order zero-phase Butterworth high-pass at 0.05 Hz (removes the bias of a
   tilted mounting or a cambered road) and 4th-order low-pass at 2 Hz (removes vibration);
2. the envelope is its moving RMS over ``window_s``;
3. samples where the envelope exceeds ``threshold_m_s2`` (and the speed exceeds ``min_speed_m_s``
   when the stream has a speed channel) are active; active stretches closer than ``window_s`` are
   merged, shorter than ``min_duration_s`` dropped;
4. each stretch is refined to the slalom by its **rhythm**. Passing the pylons, a_y is a near-sinusoid
   whose extremes fall at the pylons (steady state: a_y = −Ω² y, y the lateral offset), half a period
   h = 1 / (2 f) = gap / speed apart. A sinusoid A cos(2π f t − θ) + c is fitted by least squares
   (f within ±15 % of the periodogram peak) to the core of the run: first from the first to the last
   of the cluster of peaks of at least half the largest, then, iterating, between the first and last
   pylon found less half a period on each side (the steady part: the entry and exit half-waves and
   the first and last pylons are distorted by the ramps). The extremes of the fit, t_k = t_0 + k h,
   are the candidate pylons; t_k is a pylon when a_y there, with the sign the fit expects, reaches
   half of A; the pylons are the contiguous block around the core. The run is
   ``[first pylon − h, last pylon + h]``: one entry and one exit ramp of one gap each;
5. an edge moves inward only when the rhythm window would begin (end) with more than h/3 of quiet
   driving, i.e. the slalom started (ended) more abruptly than over one gap. *Quiet*: at least h/4 of
   a_y smoothed by a Gaussian of 80 ms (no high-pass, no overshoot) within ± the *quiet band* of the
   straight-driving level beside the run (the median there). The quiet band is ``quiet_sigma`` (3)
   robust standard deviations (1.4826 × MAD) of that smoothed a_y about its 5-s moving median over
   the inactive samples of the drive (noise, vibration residue, slow wander; ≈ 0.03 m/s² on the sample
   session), at least 0.05 × ``threshold_m_s2``. The new edge is where a_y leaves the quiet level for
   good, refined by extrapolating the tangent at a rise of ``rel_height`` × A back to that level.

Why not the onset of a_y alone: a driver anticipates the path (preview), so a_y leaves the quiet band
≈ 0.3 s *before* the path leaves the straight line on the sample session, and a smooth (C²) ramp makes
a_y rise so gently that any threshold crossing moves with the amplitude of the driving. The pylon
rhythm is the same for a gentle and a harsh driver, is found from the large half-waves alone, and
does not depend on the amplitude scale; the trim only ever shortens the rhythm window, and only where
a_y shows a long quiet stretch inside it (on the bundled sample session it never applies).
Why not "a quarter period around the peaks ≥ half the largest" (the rule before): the entry and exit
half-waves of a ramped slalom are smaller than the rest and were dropped, cutting runs short. When no
rhythm is found (fewer than three pylons, a fit explaining < 50 % of the variance), the window is the
one from the outermost peaks of at least ``rel_height`` of the largest, extended by half a period and
trimmed in the same way.

NaN gaps: the band-pass bridges them; the fit leaves out the gap and 0.2 s on each side, a candidate
pylon inside a gap is judged by a least-squares amplitude from the samples within h/4 on both sides of
it, or else counts as a pylon only between two pylons; a quiet stretch ending in a gap moves no edge.
So a gap up to about h/2 long may lie anywhere; a longer one hiding the first or last pylon shortens
the run by h.

What was detected (start, end, peak count: lateral peaks ≥ a quarter of the largest, i.e. the pylons
plus the entry and exit half-waves; dominant frequency; RMS a_y) is reported; a number of runs
different from the manifest's gives findings.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.errors import Finding
from msdata.findings import Code

if TYPE_CHECKING:
    from msdata.session import RunWindowSpec, SegmentationSpec

__all__ = [
    "RunSegment",
    "bandpass_lateral",
    "count_peaks",
    "detect_runs",
    "dominant_frequency",
    "segment_drive",
]

FloatArray = NDArray[np.float64]

QUIET_SMOOTH_S = 0.08
"""Standard deviation of the Gaussian smoothing of a_y for the quiet test, s."""
PYLON_LEVEL = 0.5
"""An extreme of the fitted rhythm is a pylon when a_y there reaches this fraction of the fit's amplitude."""
QUIET_HALF_PERIODS = 0.25
"""A quiet stretch lasts at least this many half periods (h/4)."""
TRIM_HALF_PERIODS = 1.0 / 3.0
"""An edge moves to the quiet-band onset (offset) when the rhythm window would begin (end) with more
than this many half periods (h/3) of quiet driving."""
QUIET_LEVEL_S = 5.0
"""Window of the moving median taken as the straight-driving level when estimating the quiet band, s."""
QUIET_FLOOR = 0.05
"""Smallest estimated quiet band, as a fraction of the envelope threshold (0.025 m/s² by default)."""
GAP_MARGIN_S = 0.2
"""Samples this close to a NaN gap (s) are left out of the rhythm fit: the band-pass bridged the gap."""
MIN_PYLONS = 3
"""Fewest pylons for the rhythm rule (fewer: the peak rule of the module notes)."""
MIN_FIT_R2 = 0.5
"""Smallest share of the core's variance the fitted sinusoid must explain."""


@dataclass(frozen=True)
class RunSegment:
    """One run on the vehicle timeline.

    Attributes
    ----------
    run
        Run number from the manifest (``None`` for an unassigned detection).
    start_s, end_s
        Bounds, s on the vehicle IMU timeline.
    method
        ``"auto"``, ``"windows"`` or ``"whole"``.
    peak_count
        Lateral-acceleration peaks (both signs) of at least a quarter of the largest: the pylons passed
        plus the entry and exit half-waves (:func:`count_peaks`).
    dominant_freq_hz
        Dominant frequency of a_y, Hz.
    rms_lat_acc_m_s2
        RMS of a_y (about zero), m/s².
    """

    run: int | None
    start_s: float
    end_s: float
    method: str
    peak_count: int
    dominant_freq_hz: float
    rms_lat_acc_m_s2: float

    @property
    def duration_s(self) -> float:
        """``end_s − start_s``, s."""
        return self.end_s - self.start_s

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON representation (with ``duration_s``)."""
        return {**asdict(self), "duration_s": self.duration_s}


def _fill(x: FloatArray) -> FloatArray:
    ok = np.isfinite(x)
    if ok.all() or not ok.any():
        return np.where(ok, x, 0.0)
    idx = np.arange(x.size)
    return np.interp(idx, idx[ok], x[ok])


def bandpass_lateral(
    a_y: ArrayLike, fs_hz: float, *, high_hz: float = 0.05, low_hz: float = 2.0
) -> FloatArray:
    """a_y band-passed for segmentation (zero-phase Butterworth: 2nd-order high-pass, 4th-order low-pass).

    NaN samples are linearly bridged for filtering and NaN again in the output.
    """
    from scipy import signal

    x = np.asarray(a_y, dtype=np.float64)
    ok = np.isfinite(x)
    y = _fill(x)
    if y.size > 30:
        if high_hz > 0:
            y = signal.sosfiltfilt(signal.butter(2, high_hz, "highpass", fs=fs_hz, output="sos"), y)
        if low_hz < 0.5 * fs_hz:
            y = signal.sosfiltfilt(signal.butter(4, low_hz, fs=fs_hz, output="sos"), y)
    y = np.asarray(y, dtype=np.float64)
    y[~ok] = np.nan
    return y


def _smooth_lateral(a_y: ArrayLike, fs_hz: float, *, sigma_s: float = QUIET_SMOOTH_S) -> FloatArray:
    """a_y smoothed for the quiet test: Gaussian kernel of standard deviation ``sigma_s`` (s), m/s².

    No high-pass, so a constant bias stays a constant, and a kernel without overshoot, so a sudden
    start or stop does not ring (at 0.08 s, 12 Hz vibration is attenuated by e⁻¹⁸, 2 Hz by 0.6).
    NaN samples are bridged for smoothing and NaN again in the output.
    """
    from scipy.ndimage import gaussian_filter1d

    x = np.asarray(a_y, dtype=np.float64)
    y = np.asarray(gaussian_filter1d(_fill(x), sigma_s * fs_hz, mode="nearest"), dtype=np.float64)
    y[~np.isfinite(x)] = np.nan
    return y


def dominant_frequency(x: ArrayLike, fs_hz: float, *, fmin_hz: float = 0.05, fmax_hz: float = 2.0) -> float:
    """Frequency of the largest periodogram peak of ``x`` within [fmin_hz, fmax_hz], Hz.

    The mean is removed, the record Hann-windowed and zero-padded to ≥ 16 × its length (resolution
    better than fs/16n), and the peak refined by parabolic interpolation. NaN samples are bridged
    linearly. NaN for fewer than 8 samples or a flat record.

    >>> t = np.arange(0, 12, 0.01)
    >>> round(dominant_frequency(np.sin(2 * np.pi * 0.37 * t), 100.0), 3)
    0.37
    """
    a = np.asarray(x, dtype=np.float64)
    if np.isfinite(a).sum() < 8:
        return float("nan")
    a = _fill(a)
    a = a - a.mean()
    if not np.any(a):
        return float("nan")
    n = a.size
    nfft = 1 << math.ceil(math.log2(16 * n))
    spec = np.abs(np.fft.rfft(a * np.hanning(n), nfft)) ** 2
    freqs = np.fft.rfftfreq(nfft, 1.0 / fs_hz)
    band = (freqs >= fmin_hz) & (freqs <= fmax_hz)
    if not band.any():
        return float("nan")
    idx = np.flatnonzero(band)
    k = int(idx[np.argmax(spec[idx])])
    if 0 < k < spec.size - 1:
        la, lb, lc = np.log(spec[k - 1 : k + 2] + 1e-300)
        den = la - 2 * lb + lc
        frac = 0.5 * (la - lc) / den if den < 0 else 0.0
        return float(freqs[k] + np.clip(frac, -0.5, 0.5) * (freqs[1] - freqs[0]))
    return float(freqs[k])


def count_peaks(
    a_y: ArrayLike,
    fs_hz: float,
    *,
    threshold_m_s2: float = 0.5,
    min_separation_s: float = 0.4,
    rel_height: float = 0.25,
) -> tuple[NDArray[np.int64], int]:
    """Lateral peaks (both signs) of a band-passed a_y: indices and count.

    A peak is a local maximum of |a_y| at least ``rel_height`` × the largest one and at least
    ``threshold_m_s2`` (m/s²), separated from others of the same sign by ``min_separation_s`` (s).
    With the default quarter, a ramped slalom through n pylons has n + 2 peaks: the pylons and the
    entry and exit half-waves (the small counter-swing before the entry half-wave stays below).
    """
    from scipy.signal import find_peaks

    x = _fill(np.asarray(a_y, dtype=np.float64))
    if x.size < 3:
        return np.zeros(0, dtype=np.int64), 0
    height = max(threshold_m_s2, rel_height * float(np.max(np.abs(x))))
    dist = max(1, round(min_separation_s * fs_hz))
    p1, _ = find_peaks(x, height=height, distance=dist)
    p2, _ = find_peaks(-x, height=height, distance=dist)
    idx = np.sort(np.concatenate([p1, p2])).astype(np.int64)
    return idx, int(idx.size)


def _stats(
    a_bp: FloatArray, a_raw: FloatArray, i0: int, i1: int, *, fs: float, thr: float
) -> tuple[int, float, float]:
    seg = a_bp[i0:i1]
    _, n_peaks = count_peaks(seg, fs, threshold_m_s2=thr)
    f = dominant_frequency(seg, fs)
    raw = a_raw[i0:i1]
    rms = float(np.sqrt(np.nanmean(raw * raw))) if np.isfinite(raw).any() else float("nan")
    return n_peaks, f, rms


@dataclass(frozen=True)
class _Rhythm:
    """A fitted sinusoid A cos(2π f (t − t_peak)) + offset: frequency (Hz), amplitude (m/s²), a time of
    a positive extreme (s) and the share of the variance explained."""

    freq_hz: float
    amp_m_s2: float
    t_peak_s: float
    r2: float

    @property
    def half_period_s(self) -> float:
        """h = 1 / (2 f), s: the time between pylons."""
        return 0.5 / self.freq_hz


def _fit_rhythm(t: FloatArray, x: FloatArray, f0_hz: float) -> _Rhythm | None:
    """Least-squares sinusoid (+ offset) through the finite samples of ``x``, f within ±15 % of f0."""
    from scipy.optimize import minimize_scalar

    ok = np.isfinite(x)
    if ok.sum() < 8:
        return None
    tt, xx = t[ok], x[ok]
    tc = float(tt.mean())

    def solve(f: float) -> tuple[FloatArray, float]:
        w = 2.0 * np.pi * f * (tt - tc)
        m = np.column_stack([np.cos(w), np.sin(w), np.ones_like(w)])
        c = np.linalg.lstsq(m, xx, rcond=None)[0]
        return c, float(np.sum((m @ c - xx) ** 2))

    res = minimize_scalar(
        lambda f: solve(f)[1], bounds=(0.85 * f0_hz, 1.15 * f0_hz), method="bounded", options={"xatol": 1e-6}
    )
    f = float(res.x)
    c, ssr = solve(f)
    sst = float(np.sum((xx - xx.mean()) ** 2))
    amp = float(np.hypot(c[0], c[1]))
    if amp <= 0 or sst <= 0:
        return None
    t_peak = tc + float(np.arctan2(c[1], c[0])) / (2.0 * np.pi * f)
    return _Rhythm(f, amp, t_peak, 1.0 - ssr / sst)


def _candidate_levels(
    t: FloatArray, x: FloatArray, rh: _Rhythm, tk: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Signed level of a_y at the candidate pylons ``tk`` (s), in units of the fitted amplitude, and
    which side it was seen from (0: at t_k or both sides, −1: only before, +1: only after, NaN: not).

    At a known sample: (−1)^k x(t_k) / A. In a gap: the least-squares amplitude of the carrier
    (−1)^k A cos(2π f (t − t_k)) through the known samples within h/4 of t_k.
    """
    h = rh.half_period_s
    idx = np.clip(np.searchsorted(t, tk), 0, t.size - 1)
    sign = np.where(np.rint((tk - rh.t_peak_s) / h).astype(np.int64) % 2 == 0, 1.0, -1.0)
    level = x[idx] * sign / rh.amp_m_s2
    side = np.where(np.isfinite(level), 0.0, np.nan)
    for j in np.flatnonzero(~np.isfinite(level)):
        m = (np.abs(t - tk[j]) <= 0.25 * h) & np.isfinite(x)
        if m.any():
            c = np.cos(np.pi * (t[m] - tk[j]) / h)
            level[j] = float(np.sum(x[m] * c) / np.sum(c * c)) * sign[j] / rh.amp_m_s2
            before, after = bool((t[m] < tk[j]).any()), bool((t[m] > tk[j]).any())
            side[j] = 0.0 if before and after else (-1.0 if before else 1.0)
    return np.asarray(level, dtype=np.float64), np.asarray(side, dtype=np.float64)


def _pylons(t: FloatArray, x: FloatArray, rh: _Rhythm, centre_s: float) -> tuple[float, float, int]:
    """First and last pylon (s) of the block of pylons around ``centre_s``, and their number (0: none).

    Candidates are the extremes t_k = t_peak + k h of the fit within ``t``; t_k is a pylon when its
    level (:func:`_candidate_levels`; ``x``: band-passed a_y, NaN in gaps) is at least PYLON_LEVEL.
    A candidate in a gap seen from one side only, or not at all, is unknown (one side alone may show
    the entry or exit half-wave next to it): it is a pylon when the nearest known candidates on both
    sides are, so a gap hiding the first or last pylon (≳ h/2 long) shortens the run by h.
    """
    h = rh.half_period_s
    k = np.arange(math.ceil((t[0] - rh.t_peak_s) / h), math.floor((t[-1] - rh.t_peak_s) / h) + 1)
    if k.size == 0:
        return math.nan, math.nan, 0
    tk = rh.t_peak_s + k * h
    level, side = _candidate_levels(t, x, rh, tk)
    known = np.flatnonzero(side == 0)
    pylon = (level >= PYLON_LEVEL) & (side == 0)
    for j in np.flatnonzero(side != 0):  # unseen or one-sided: bridged between pylons
        left, right = known[known < j], known[known > j]
        pylon[j] = bool(left.size and right.size and pylon[left[-1]] and pylon[right[0]])
    i = int(np.argmin(np.abs(tk - centre_s)))
    if not pylon[i]:
        return math.nan, math.nan, 0
    a, b = i, i
    while a > 0 and pylon[a - 1]:
        a -= 1
    while b < k.size - 1 and pylon[b + 1]:
        b += 1
    return float(tk[a]), float(tk[b]), b - a + 1


def _rhythm_window(
    t: FloatArray, x: FloatArray, x_fit: FloatArray, core: tuple[float, float], f0_hz: float
) -> tuple[float, float, float, float] | None:
    """Rhythm rule: ``(first pylon − h, last pylon + h, h)`` in s and the fitted amplitude (m/s²), or
    ``None`` without a rhythm.

    The fit starts on ``core`` (s) and is repeated on the steady part between the pylons found.
    ``x``: band-passed a_y, NaN where unknown; ``x_fit``: the same with the gaps widened (next to a gap
    the filter saw the bridge), for the fit.
    """
    lo, hi = core
    found = (math.nan, math.nan)
    for _ in range(4):
        m = (t >= lo) & (t <= hi)
        rh = _fit_rhythm(t[m], x_fit[m], f0_hz)
        if rh is None or rh.r2 < MIN_FIT_R2:
            return None
        p0, p1, n = _pylons(t, x, rh, 0.5 * (lo + hi))
        if n < MIN_PYLONS:
            return None
        h = rh.half_period_s
        result = (p0 - h, p1 + h, h, rh.amp_m_s2)
        if abs(p0 - found[0]) < 1e-9 and abs(p1 - found[1]) < 1e-9:
            break
        found = (p0, p1)
        q = 0.5 * h if n >= 4 else 0.0  # the steady part: first and last pylons are distorted by the ramps
        lo, hi = p0 + q, p1 - q
    return result


def _quiet(x: FloatArray, level: float, band: float, n: int) -> NDArray[np.bool_]:
    """Whether the ``n`` samples up to each sample all lie within ±``band`` of ``level`` (no NaN)."""
    from scipy.ndimage import maximum_filter1d

    n = max(1, n)
    dev = np.where(np.isfinite(x), np.abs(x - level), np.inf)
    return np.asarray(maximum_filter1d(dev, n, origin=(n - 1) // 2, mode="nearest") <= band, dtype=bool)


def _onset_index(x: FloatArray, level: float, band: float, n: int, rise: float) -> tuple[float, float] | None:
    """Where ``x`` leaves its quiet ``level`` for good: the sample after the last quiet one
    (:func:`_quiet`), and a refined fractional index (``None``: never quiet, or the quiet stretch ends in
    a gap).

    Refinement: from the first later sample deviating from the level by ``rise`` or more, the tangent
    is extrapolated back to the level (a zero-phase low-pass smears a sudden start symmetrically, so
    the tangent finds where it began); it is kept within n samples of the first estimate.
    """
    quiet = np.flatnonzero(_quiet(x, level, band, n)) if np.isfinite(level) else np.zeros(0, np.int64)
    if quiet.size == 0:
        return None
    q = int(quiet[-1]) + 1
    if q < x.size and not np.isfinite(x[q]):
        return None  # the quiet stretch ends in a gap: where the motion began is unknown
    hit = np.flatnonzero(np.abs(x[q:] - level) >= rise)
    if hit.size == 0 or q + int(hit[0]) < 1:
        return float(q), float(q)
    i = q + int(hit[0])
    slope = x[i] - x[i - 1]
    back = (x[i] - level) / slope if np.isfinite(slope) and slope * (x[i] - level) > 0 else 0.0
    return float(q), float(np.clip(i - back, q - n, q + n))


def _quiet_edges(
    t: FloatArray,
    x: FloatArray,
    first_s: float,
    last_s: float,
    levels: tuple[float, float],
    *,
    band: float,
    min_s: float,
    rise: float,
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Where a_y leaves its quiet level for good before ``first_s``, and settles after ``last_s`` (s).

    Quiet: ``min_s`` of samples within ±``band`` of the straight-driving level before / after the run
    (``levels``, m/s², NaN: unknown). Onset and offset (the same backwards in time) by
    :func:`_onset_index`, each as (first non-quiet sample, tangent refinement with ``rise``); ∓inf
    without a quiet stretch.
    """
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    n = round(min_s / dt) + 1
    i_first, i_last = (int(i) for i in np.searchsorted(t, [first_s, last_s]))
    on = _onset_index(x[:i_first], levels[0], band, n, rise)
    off = _onset_index(x[i_last:][::-1], levels[1], band, n, rise)
    onset = (float(t[0] + on[0] * dt), float(t[0] + on[1] * dt)) if on else (-math.inf, -math.inf)
    offset = (float(t[-1] - off[0] * dt), float(t[-1] - off[1] * dt)) if off else (math.inf, math.inf)
    return onset, offset


def _active_stretches(
    t: FloatArray, env: FloatArray, veto: NDArray[np.bool_], threshold_m_s2: float, window_s: float
) -> list[tuple[int, int]]:
    """Index ranges [i0, i1) where the envelope exceeds the threshold (not vetoed), merged when closer
    than ``window_s``."""
    active = (env > threshold_m_s2) & ~veto
    d = np.diff(np.concatenate([[False], active, [False]]).astype(np.int8))
    spans = zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True)
    merged: list[list[int]] = []
    for s0, s1 in spans:
        if merged and (t[s0] - t[merged[-1][1] - 1]) < window_s:
            merged[-1][1] = s1
        else:
            merged.append([s0, s1])
    return [(a, b) for a, b in merged]


def _quiet_band(
    x: FloatArray, inactive: NDArray[np.bool_], fs: float, *, k: float, level_s: float, fallback: float
) -> float:
    """``k`` robust standard deviations (1.4826 × MAD) of ``x`` about its moving median over
    ``level_s`` (s), taken over the ``inactive`` samples, m/s² (``fallback`` with less than 2 s of them).

    The moving median is the local straight-driving level, as the quiet test uses it; deviations from it
    are noise, vibration residue and slow wander (e.g. braking seen through a tilted mounting).
    """
    from scipy.ndimage import median_filter

    ok = inactive & np.isfinite(x)
    if ok.sum() < 2.0 * fs:
        return fallback
    step = max(1, round(fs / 10.0))  # the median on a 10 Hz sub-grid: the level varies slowly
    sub = _fill(x)[::step]
    level = np.repeat(median_filter(sub, max(1, round(level_s * fs / step)), mode="nearest"), step)
    d = (x - level[: x.size])[ok]
    return float(k * 1.4826 * np.median(np.abs(d - np.median(d))))


def _search_region(
    j: int, spans: list[tuple[int, int]], veto: NDArray[np.bool_], ext: int
) -> tuple[int, int]:
    """Samples [lo, hi) where the edges of stretch ``j`` may lie: ``ext`` samples beyond it, not past
    half-way to its neighbours, nor past a sample vetoed by the speed."""
    s0, s1 = spans[j]
    lo = max(0, s0 - ext)
    hi = min(veto.size, s1 + ext)
    if j > 0:
        lo = max(lo, (spans[j - 1][1] + s0) // 2)
    if j + 1 < len(spans):
        hi = min(hi, (s1 + spans[j + 1][0]) // 2)
    v = np.flatnonzero(veto[lo:s0])
    if v.size:
        lo += int(v[-1]) + 1
    v = np.flatnonzero(veto[s1:hi])
    if v.size:
        hi = s1 + int(v[0])
    return lo, hi


def _run_edges(
    t: FloatArray,
    x: FloatArray,
    x_lp: FloatArray,
    stretch: tuple[int, int],
    *,
    fs: float,
    band: float,
    rel_height: float,
) -> tuple[float, float] | None:
    """Edges (s) of the slalom whose active stretch is ``stretch``; see the module notes.

    ``t``, ``x`` (band-passed a_y) and ``x_lp`` (:func:`_smooth_lateral`, for the quiet test) cover
    the search region, ``stretch`` indexes into them. ``None`` when the stretch holds no slalom.
    """
    s0, s1 = stretch
    f0 = dominant_frequency(x[s0:s1], fs)
    if not np.isfinite(f0):
        return None
    core = _core(t[s0:s1], x[s0:s1], fs=fs, band=band, f0_hz=f0)
    if core is None:
        return None
    win = _rhythm_window(t, x, _widen_gaps(x, round(GAP_MARGIN_S * fs)), core, f0)
    if win is None:  # no rhythm: outermost peaks ≥ rel_height of the largest, ± half a period
        pk, _ = count_peaks(x[s0:s1], fs, threshold_m_s2=band, rel_height=rel_height)
        first, last, h = float(t[s0 + pk[0]]), float(t[s0 + pk[-1]]), 0.5 / f0
        start, end, amp = first - h, last + h, float(np.nanmax(np.abs(x[s0:s1])))
    else:
        start, end, h, amp = win
        first, last = start + h, end - h
    levels = (_level(x_lp[:s0]), _level(x_lp[s1:]))
    onset, offset = _quiet_edges(
        t, x_lp, first, last, levels, band=band, min_s=QUIET_HALF_PERIODS * h, rise=rel_height * amp
    )
    if onset[0] - start > TRIM_HALF_PERIODS * h:
        start = onset[1]
    if end - offset[0] > TRIM_HALF_PERIODS * h:
        end = offset[1]
    return max(start, float(t[0])), min(end, float(t[-1]))


def _widen_gaps(x: FloatArray, n: int) -> FloatArray:
    """``x`` with every NaN gap widened by ``n`` samples on each side."""
    from scipy.ndimage import binary_dilation

    bad = ~np.isfinite(x)
    if not bad.any() or n < 1:
        return x
    return np.where(binary_dilation(bad, iterations=n), np.nan, x)


def _level(x: FloatArray) -> float:
    """Straight-driving level of the low-passed a_y beside a run: the median, m/s² (NaN if empty)."""
    ok = x[np.isfinite(x)]
    return float(np.median(ok)) if ok.size else math.nan


def _core(
    t: FloatArray, x: FloatArray, *, fs: float, band: float, f0_hz: float
) -> tuple[float, float] | None:
    """First and last (s) of the cluster of peaks ≥ half the largest around the largest one, peaks
    closer than 1.6 half periods belonging together (an isolated transient is left out)."""
    big, n_big = count_peaks(x, fs, threshold_m_s2=band, rel_height=0.5)
    if n_big == 0:
        return None
    tp = t[big]
    i = int(np.argmax(np.abs(x[big])))
    a, b = i, i
    gap = 1.6 * 0.5 / f0_hz
    while a > 0 and tp[a] - tp[a - 1] <= gap:
        a -= 1
    while b < tp.size - 1 and tp[b + 1] - tp[b] <= gap:
        b += 1
    return float(tp[a]), float(tp[b])


def detect_runs(
    t: ArrayLike,
    a_y: ArrayLike,
    *,
    speed_m_s: ArrayLike | None = None,
    threshold_m_s2: float = 0.5,
    window_s: float = 4.0,
    min_duration_s: float = 5.0,
    min_speed_m_s: float = 2.0,
    quiet_sigma: float = 3.0,
    quiet_band_m_s2: float | None = None,
    rel_height: float = 0.25,
) -> list[RunSegment]:
    """Detect slalom runs, entry ramp to exit ramp, from a_y (and speed); see the module notes.

    Parameters
    ----------
    t
        Uniform grid, s (vehicle timeline).
    a_y
        Vehicle lateral specific force, m/s², vehicle axes (y left, a_y > 0 towards the left); NaN
        allowed (a gap inside a run is bridged for the pylon test, never counted as quiet).
    speed_m_s
        Vehicle speed, m/s, or ``None``.
    threshold_m_s2, window_s, min_duration_s, min_speed_m_s
        Envelope threshold (m/s²), moving-RMS window (s), shortest run (s), minimum speed (m/s).
    quiet_sigma
        Half-width of the quiet band in robust standard deviations of the smoothed a_y about its
        straight-driving level, over the inactive samples (module notes, step 5).
    quiet_band_m_s2
        The quiet band's half-width itself, m/s², overriding the estimate (e.g. for a record with
        less than 2 s of straight driving, where it defaults to 0.1 × ``threshold_m_s2``).
    rel_height
        Relative level (fraction of the largest |a_y|) of the peaks counted in ``peak_count``, of those
        bounding a run when no rhythm is found, and of the rise the trimmed edges are refined at.

    Returns
    -------
    list of RunSegment
        In time order, ``run=None``, ``method="auto"``.
    """
    tt = np.asarray(t, dtype=np.float64)
    raw = np.asarray(a_y, dtype=np.float64)
    if tt.size < 10:
        return []
    fs, a, a_lp, w, env = _lateral_signals(tt, raw, window_s)
    veto = np.zeros(tt.size, dtype=bool)
    if speed_m_s is not None:
        veto = np.asarray(speed_m_s, dtype=np.float64) < min_speed_m_s  # NaN speed does not veto
    spans = _active_stretches(tt, env, veto, threshold_m_s2, window_s)
    spans = [(s0, s1) for s0, s1 in spans if tt[s1 - 1] - tt[s0] >= min_duration_s]
    band = quiet_band_m_s2
    if band is None:
        band = _estimated_quiet_band(a_lp, env, veto, fs, threshold_m_s2, quiet_sigma)
    return _trimmed_runs(
        tt, a, raw, a_lp, spans, veto, w, fs, band, rel_height, min_duration_s, threshold_m_s2
    )


def _lateral_signals(
    tt: FloatArray, raw: FloatArray, window_s: float
) -> tuple[float, FloatArray, FloatArray, int, FloatArray]:
    """The signals :func:`detect_runs` reads from the raw a_y on the grid ``tt``: the sample rate (Hz),
    the band-passed a_y, the smoothed a_y, the moving-RMS window (samples) and the envelope (m/s²)."""
    from scipy.ndimage import uniform_filter1d

    fs = float(1.0 / np.median(np.diff(tt)))
    a = bandpass_lateral(raw, fs)
    w = max(1, round(window_s * fs))
    env = np.sqrt(uniform_filter1d(np.where(np.isfinite(a), a * a, 0.0), w, mode="nearest"))
    a_lp = _smooth_lateral(raw, fs)  # for the quiet test: no high-pass (a bias is quiet), no ringing
    return fs, a, a_lp, w, env


def _estimated_quiet_band(
    a_lp: FloatArray, env: FloatArray, veto: NDArray[np.bool_], fs: float, thr: float, quiet_sigma: float
) -> float:
    """The quiet band's half-width estimated over the inactive samples (envelope ≤ ``thr``, not vetoed),
    m/s², at least ``QUIET_FLOOR`` × ``thr`` (module notes, step 5)."""
    quiet = (env <= thr) & ~veto
    band = _quiet_band(a_lp, quiet, fs, k=quiet_sigma, level_s=QUIET_LEVEL_S, fallback=0.1 * thr)
    return max(band, QUIET_FLOOR * thr)


def _trimmed_runs(
    tt: FloatArray,
    a: FloatArray,
    raw: FloatArray,
    a_lp: FloatArray,
    spans: list[tuple[int, int]],
    veto: NDArray[np.bool_],
    w: int,
    fs: float,
    band: float,
    rel_height: float,
    min_duration_s: float,
    thr: float,
) -> list[RunSegment]:
    """The runs of the active ``spans``: each trimmed to its edges within its search region, kept when
    it lasts ``min_duration_s`` or more, with its statistics (``thr``: the envelope threshold, m/s²)."""
    out = []
    for j, (s0, s1) in enumerate(spans):
        lo, hi = _search_region(j, spans, veto, w)
        edges = _run_edges(
            tt[lo:hi], a[lo:hi], a_lp[lo:hi], (s0 - lo, s1 - lo), fs=fs, band=band, rel_height=rel_height
        )
        if edges is None or edges[1] - edges[0] < min_duration_s:
            continue
        start, end = edges
        i0 = int(np.searchsorted(tt, start, side="left"))
        i1 = int(np.searchsorted(tt, end, side="right"))
        n_p, fd, rms = _stats(a, raw, i0, i1, fs=fs, thr=thr)
        out.append(RunSegment(None, start, end, "auto", n_p, fd, rms))
    return out


@dataclass(frozen=True)
class _Lateral:
    """The drive's a_y as :func:`segment_drive` cuts it: the grid ``t`` (s), the raw and the band-passed
    a_y (m/s²), the sampling rate ``fs`` (Hz) and the peak threshold ``thr`` (m/s²)."""

    t: FloatArray
    raw: FloatArray
    a_bp: FloatArray
    fs: float
    thr: float

    @classmethod
    def of(cls, t: ArrayLike, a_y: ArrayLike, thr: float) -> _Lateral:
        tt = np.asarray(t, dtype=np.float64)
        raw = np.asarray(a_y, dtype=np.float64)
        fs = float(1.0 / np.median(np.diff(tt)))
        return cls(tt, raw, bandpass_lateral(raw, fs), fs, thr)

    def segment(self, run: int, start: float, end: float, method: str) -> RunSegment:
        """The run ``[start, end]`` (s) with its peak count, dominant frequency and RMS a_y."""
        i0 = int(np.searchsorted(self.t, start, side="left"))
        i1 = int(np.searchsorted(self.t, end, side="right"))
        n_p, f, rms = _stats(self.a_bp, self.raw, i0, i1, fs=self.fs, thr=self.thr)
        return RunSegment(run, float(start), float(end), method, n_p, f, rms)


def _whole_run(
    lat: _Lateral, runs: tuple[int, ...], source: str | None
) -> tuple[list[RunSegment], list[Finding]]:
    """``method = "whole"``: the recorded span of a_y is run ``runs[0]``."""
    ok = np.isfinite(lat.raw)
    if not ok.any():
        return [], [
            Code.RUNS_MISSING.finding("no vehicle data for the run", source=source, severity="critical")
        ]
    seg = lat.segment(runs[0], float(lat.t[ok][0]), float(lat.t[ok][-1]), "whole")
    finding = Code.RUNS_DETECTED.finding(
        f"whole recording as run {runs[0]}: {seg.start_s:.2f}–{seg.end_s:.2f} s, "
        f"{seg.peak_count} lateral peaks, {seg.dominant_freq_hz:.3f} Hz",
        source=source,
        run=int(runs[0]),
    )
    return [seg], [finding]


def _window_runs(
    lat: _Lateral, windows: Sequence[RunWindowSpec], source: str | None
) -> tuple[list[RunSegment], list[Finding]]:
    """``method = "windows"``: the manifest windows in time order, clipped to the data; a window
    outside the data is left out (``window_outside_data``), a clipped one (``window_clipped``) or one
    without a lateral peak above the threshold (``window_no_slalom``) is kept with a warning."""
    out = []
    findings: list[Finding] = []
    for w in sorted(windows, key=lambda x: x.start_s):
        bounds, clipped = _clip_window(lat.t, w, source)
        findings.extend(clipped)
        if bounds is None:
            continue
        seg = lat.segment(w.run, bounds[0], bounds[1], "windows")
        if seg.peak_count == 0:
            findings.append(_no_slalom(w, lat.thr, source))
        out.append(seg)
    return out, findings


def _no_slalom(w: RunWindowSpec, thr: float, source: str | None) -> Finding:
    """``window_no_slalom`` for a window without a lateral peak above ``thr`` (m/s²): a warning, or
    ``info`` when the window's label (an event table's) names something else than a slalom (``"braking"``,
    ``"stop"``): such a window is not meant to hold one."""
    msg = f"run {w.run}: no lateral-acceleration peak above {thr:g} m/s² in its window"
    if w.label and "slalom" not in w.label.lower():
        msg += f" (its label {w.label!r} names no slalom)"
        return Code.WINDOW_NO_SLALOM.finding(msg, source=source, run=int(w.run), severity="info")
    return Code.WINDOW_NO_SLALOM.finding(msg, source=source, run=int(w.run))


def _clip_window(
    tt: FloatArray, w: RunWindowSpec, source: str | None
) -> tuple[tuple[float, float] | None, list[Finding]]:
    """Window ``w`` clipped to the grid ``tt`` (s), ``None`` when nothing is left, and the finding
    saying so or that it was clipped."""
    a, b = max(w.start_s, float(tt[0])), min(w.end_s, float(tt[-1]))
    if b <= a:
        return None, [
            Code.WINDOW_OUTSIDE_DATA.finding(
                f"run {w.run}: window {w.start_s:g}–{w.end_s:g} s lies outside the vehicle data "
                f"({tt[0]:.2f}–{tt[-1]:.2f} s)",
                source=source,
                run=int(w.run),
            )
        ]
    if a > w.start_s or b < w.end_s:
        clipped = Code.WINDOW_CLIPPED.finding(
            f"run {w.run}: window {w.start_s:g}–{w.end_s:g} s clipped to the data ({a:.2f}–{b:.2f} s)",
            source=source,
            run=int(w.run),
        )
        return (a, b), [clipped]
    return (a, b), []


def _auto_runs(
    lat: _Lateral,
    spec: SegmentationSpec,
    runs: tuple[int, ...],
    speed_m_s: ArrayLike | None,
    source: str | None,
) -> tuple[list[RunSegment], list[Finding]]:
    """``method = "auto"``: :func:`detect_runs`, then the detections matched to the run numbers
    (:func:`_match_runs`)."""
    det = detect_runs(
        lat.t,
        lat.raw,
        speed_m_s=speed_m_s,
        threshold_m_s2=lat.thr,
        window_s=spec.window_s,
        min_duration_s=spec.min_duration_s,
        min_speed_m_s=spec.min_speed_m_s,
    )
    desc = "; ".join(
        f"{s.start_s:.1f}–{s.end_s:.1f} s ({s.peak_count} peaks, {s.dominant_freq_hz:.3f} Hz, "
        f"RMS a_y {s.rms_lat_acc_m_s2:.2f} m/s²)"
        for s in det
    )
    findings = [
        Code.RUNS_DETECTED.finding(
            f"detected {len(det)} run{'' if len(det) == 1 else 's'}, expected {len(runs)}"
            + (f": {desc}" if det else ""),
            len(det),
            source,
        )
    ]
    det, more = _match_runs(det, runs, source)
    findings.extend(more)
    out = [
        RunSegment(r, s.start_s, s.end_s, "auto", s.peak_count, s.dominant_freq_hz, s.rms_lat_acc_m_s2)
        for r, s in zip(runs, det, strict=False)
    ]
    return out, findings


def _match_runs(
    det: list[RunSegment], runs: tuple[int, ...], source: str | None
) -> tuple[list[RunSegment], list[Finding]]:
    """The detections to number in time order: with more than ``len(runs)``, the ``len(runs)`` with
    the largest ∫a_y² (``runs_extra``); with fewer, all of them, the last run numbers missing
    (``runs_missing``)."""
    if len(det) > len(runs):
        energy = [s.rms_lat_acc_m_s2**2 * s.duration_s for s in det]
        keep = sorted(np.argsort(energy)[::-1][: len(runs)].tolist())
        dropped = [det[i] for i in range(len(det)) if i not in keep]
        extra = Code.RUNS_EXTRA.finding(
            f"{len(det)} runs detected but the manifest lists {len(runs)}: kept the {len(runs)} with the "
            "most lateral-acceleration energy, dropped "
            + ", ".join(f"{s.start_s:.1f}–{s.end_s:.1f} s" for s in dropped)
            + " (give windows in the manifest to choose)",
            len(dropped),
            source,
        )
        return [det[i] for i in keep], [extra]
    if len(det) < len(runs):
        missing = list(runs[len(det) :])
        absent = Code.RUNS_MISSING.finding(
            f"only {len(det)} of {len(runs)} runs detected: runs {missing} have no data (the detected "
            "runs were numbered in time order; give windows in the manifest or lower "
            "segmentation.threshold_m_s2)",
            len(missing),
            source,
        )
        return det, [absent]
    return det, []


def segment_drive(
    t: ArrayLike,
    a_y: ArrayLike,
    spec: SegmentationSpec,
    runs: tuple[int, ...],
    *,
    speed_m_s: ArrayLike | None = None,
    source: str | None = None,
) -> tuple[list[RunSegment], list[Finding]]:
    """Cut the runs of one drive as the manifest asks; findings say what was detected and what is missing.

    - ``windows``: the manifest windows (clipped to the data; a window without data or without any
      lateral peak gives a finding);
    - ``whole``: the whole grid is the drive's one run;
    - ``auto``: :func:`detect_runs`. When it finds exactly ``len(runs)`` runs they are numbered in
      time order. More: the ``len(runs)`` with the largest ∫a_y² are kept (``runs_extra``, warning).
      Fewer: the detected ones take the first run numbers in time order and the others are missing
      (``runs_missing``, error).

    Returns
    -------
    segments, findings
        Segments with their run numbers, in time order.
    """
    lat = _Lateral.of(t, a_y, spec.threshold_m_s2)
    if spec.method == "whole":
        return _whole_run(lat, runs, source)
    if spec.method == "windows":
        return _window_runs(lat, spec.windows, source)
    return _auto_runs(lat, spec, runs, speed_m_s, source)
