"""Clock alignment of a drive's streams onto the vehicle IMU timeline, resampling and gaps.

The vehicle IMU clock is the reference: ``t = 0`` is the vehicle stream's ``epoch_ns``. Every other
stream is mapped onto it with

    t_ref = τ + offset_s + drift_ppm·1e-6·(τ − τ₀)

where τ is the stream's own time expressed on the vehicle epoch and τ₀ its first sample (see
``docs/session.md``). The offset (and drift) are known from the manifest, or estimated by
cross-correlating a signal both devices see (:func:`estimate_clock`):

- ``"yaw_rate"``: the angular rate about the earth vertical (from the orientation, or the gyro
  projected on the measured gravity direction). It does not depend on how a sensor is mounted.
- ``"acc"``: the norm of the specific force |f|, low-passed, mean removed. A rotation does not change
  a norm, so the head accelerometer and the vehicle IMU agree however the head tilts.

Resampling (:func:`resample`) puts a stream onto a uniform grid: an anti-alias filter when
downsampling (zero-phase 4th-order Butterworth at 0.4 × the target rate, on a uniform copy of each
contiguous segment at the native rate), linear interpolation for vectors, SLERP (SciPy ``Slerp``) for
orientation; gaps up to ``max_gap_s`` are interpolated, longer ones are masked with NaN and reported.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.errors import DataQualityError, Finding, ParameterError, describe
from msdata.findings import Code
from msdata.stream import Stream

if TYPE_CHECKING:
    from msdata.session import ClockSpec

__all__ = [
    "SIGNALS",
    "ClockEstimate",
    "apply_clock",
    "choose_signal",
    "correlation_peak",
    "estimate_clock",
    "estimate_offset",
    "make_grid",
    "normalized_xcorr",
    "resample",
    "shared_signal",
    "signal_problem",
    "stream_speed",
]

FloatArray = NDArray[np.float64]

_Z_UP = {"ENU": 1.0, "NWU": 1.0, "NED": -1.0, "ZUP": 1.0, "unknown": 1.0}
"""Sign of the reference frame's z axis with respect to "up"."""


# ====================================================================== cross-correlation core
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
    from scipy import fft

    xa = np.asarray(x, dtype=np.float64)
    ya = np.asarray(y, dtype=np.float64)
    lags = np.arange(-max_lag, max_lag + 1, dtype=np.int64)
    mx = np.isfinite(xa)
    my = np.isfinite(ya)
    n_x, n_y = xa.shape[-1], ya.shape[-1]
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows
        # standardise first (cancellation in n·Sxy − Sx·Sy)
        sdx = np.nanstd(xa, axis=-1, keepdims=True)
        sdy = np.nanstd(ya, axis=-1, keepdims=True)
        xs = np.where(mx, (xa - np.nanmean(xa, axis=-1, keepdims=True)) / np.where(sdx > 0, sdx, 1.0), 0.0)
        ys = np.where(my, (ya - np.nanmean(ya, axis=-1, keepdims=True)) / np.where(sdy > 0, sdy, 1.0), 0.0)
    xs = np.nan_to_num(xs)
    ys = np.nan_to_num(ys)
    fx = mx.astype(np.float64)
    fy = my.astype(np.float64)
    N = fft.next_fast_len(max(n_x + n_y - 1, 2 * max_lag + 1), real=True)
    X = [fft.rfft(a, N, axis=-1).conj() for a in (fx, xs, xs * xs)]
    Y = [fft.rfft(b, N, axis=-1) for b in (fy, ys, ys * ys)]
    idx = np.mod(lags, N)

    def corr(a: Any, b: Any) -> FloatArray:
        # Σ_i a_i b_{i+L} = irfft(conj(A)·B)[L mod N] (no wrap-around: N ≥ n + m − 1)
        return np.asarray(fft.irfft(a * b, N, axis=-1)[..., idx])

    n = np.round(corr(X[0], Y[0]))
    sx = corr(X[1], Y[0])
    sy = corr(X[0], Y[1])
    sxx = corr(X[2], Y[0])
    syy = corr(X[0], Y[2])
    sxy = corr(X[1], Y[1])
    num = n * sxy - sx * sy
    den = (n * sxx - sx * sx) * (n * syy - sy * sy)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = num / np.sqrt(den)
    r[(n < 3) | ~(den > 1e-10 * np.maximum(n, 1) ** 2)] = np.nan
    return lags, np.clip(r, -1.0, 1.0)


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


# ====================================================================== shared signals
def _lowpass(x: FloatArray, fs_hz: float, cutoff_hz: float, order: int = 4) -> FloatArray:
    """Zero-phase Butterworth low-pass of the finite samples (NaN kept; NaN runs split segments)."""
    from scipy import signal

    if cutoff_hz >= 0.5 * fs_hz:
        return x
    sos = signal.butter(order, cutoff_hz, fs=fs_hz, output="sos")
    out = np.array(x, dtype=np.float64, copy=True)
    fin: NDArray[np.bool_] = np.isfinite(x) if x.ndim == 1 else np.all(np.isfinite(x), axis=1)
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


Signal = Literal["yaw_rate", "acc", "a_y", "speed"]
SIGNALS: tuple[Signal, ...] = ("yaw_rate", "a_y", "speed", "acc")
"""The shared signals, in the order :func:`choose_signal` falls back through them."""


def _recorded(a: FloatArray | None) -> NDArray[np.bool_]:
    """Which of the three axes of ``a`` hold any value (all False for ``None``)."""
    if a is None:
        return np.zeros(3, dtype=bool)
    return np.asarray(~np.all(np.isnan(a), axis=0), dtype=bool)


def stream_speed(stream: Stream) -> FloatArray | None:
    """The speed channel of a stream, m/s (an extra named like ``speed``, or the norm of ``vel_e``/``vel_n``
    or ``vel_x``/``vel_y``), or ``None``. km/h and mph units are converted."""
    for k, v in stream.extras.items():
        if "speed" in k.lower():
            unit = stream.extras_units.get(k, "m/s").replace("_", "/").lower()
            scale = {"km/h": 1 / 3.6, "kmh": 1 / 3.6, "kph": 1 / 3.6, "mph": 0.44704}.get(unit, 1.0)
            return np.asarray(v) * scale
    names = {k.lower(): k for k in stream.extras}
    for a, b in (("vel_e", "vel_n"), ("vel_x", "vel_y")):
        if a in names and b in names:
            return np.hypot(np.asarray(stream.extras[names[a]]), np.asarray(stream.extras[names[b]]))
    return None


def _lateral(acc: FloatArray, sensor_axes: str, body_from_sensor: Any) -> FloatArray:
    """The y (left) component in body axes of sensor-axes vectors: ``body_from_sensor · flu_from_axes · v``
    (FRD axes turned into FLU first); an unrecorded (NaN) axis counts only where it contributes."""
    m = np.diag([1.0, -1.0, -1.0]) if sensor_axes == "FRD" else np.eye(3)
    if body_from_sensor is not None:
        m = np.asarray(body_from_sensor.as_matrix(), dtype=np.float64).reshape(3, 3) @ m
    row = m[1]
    used = np.abs(row) > 1e-12
    return np.asarray(np.where(used, acc, 0.0) @ row, dtype=np.float64)


def signal_problem(stream: Stream, signal: Signal) -> str | None:
    """Why ``stream`` cannot give ``signal`` (``None`` when it can)."""
    if signal == "acc":
        rec = _recorded(stream.acc)
        if stream.acc is None:
            return "no acceleration"
        if not rec.all():
            return "acceleration axis " + ", ".join("xyz"[i] for i in np.flatnonzero(~rec)) + " not recorded"
        return None
    if signal == "a_y":
        return None if _recorded(stream.acc)[1] else "no lateral (y) acceleration"
    if signal == "speed":
        return None if stream_speed(stream) is not None else "no speed channel"
    if stream.quat is not None or _recorded(stream.gyr).any():
        return None
    return "neither orientation nor angular velocity"


def choose_signal(
    reference: Stream, stream: Stream, wanted: str, default: Signal | None = None
) -> tuple[Signal, str | None]:
    """The shared signal to cross-correlate: ``wanted`` unless it is ``"auto"``; for ``"auto"`` the
    ``default`` when both streams can give it, else the first of :data:`SIGNALS` both can give. Returns
    the signal and a note when ``"auto"`` had to fall back (``None`` otherwise)."""
    if wanted != "auto":
        return wanted, None  # type: ignore[return-value]
    order = ([default] if default else []) + [s for s in SIGNALS if s != default]
    for sig in order:
        if signal_problem(reference, sig) is None and signal_problem(stream, sig) is None:
            if default is None or sig == default:
                return sig, None
            why = signal_problem(reference, default) or signal_problem(stream, default)
            return sig, f"signal {default!r} unusable ({why}): cross-correlating {sig!r} instead"
    return default or "yaw_rate", None


def shared_signal(
    stream: Stream,
    signal: Signal,
    *,
    max_rate_hz: float | None = 25.0,
    body_from_sensor: Any = None,
) -> tuple[FloatArray, FloatArray]:
    """The mounting-independent signal a stream shares with the vehicle IMU, at its own samples.

    Parameters
    ----------
    stream
        Any stream (times on its own clock).
    signal
        ``"yaw_rate"``: angular rate about the earth vertical, rad/s (positive counter-clockwise seen
        from above). From the orientation when present: the space-frame increment
        ``rotvec(R_{k+1} R_k⁻¹)/Δt`` at the midpoints, z component (sign flipped for a z-down NED
        reference). Else from the gyro projected on the gravity direction (unit mean specific force,
        which points up in sensor axes), else the gyro z axis.
        ``"acc"``: the norm |f| of the specific force, m/s² (rotation-invariant; needs all three axes).
        ``"a_y"``: the lateral specific force, m/s²: the y component in body axes through
        ``body_from_sensor`` (the sensor's FLU y axis without it). For logs without vertical structure
        (a CAN export with a_x and a_y only).
        ``"speed"``: the speed channel, m/s (:func:`msdata.frames.vehicle_speed`).
    max_rate_hz
        The orientation-based yaw rate is computed over intervals of every k-th sample so that its
        rate is at most this (the mean rate over each interval, at its midpoint: a boxcar low-pass;
        enough for a cross-correlation low-passed at 5 Hz). ``None`` uses every sample.
    body_from_sensor
        A SciPy ``Rotation`` (the mounting, FLU sensor axes) for ``"a_y"``.

    Returns
    -------
    t, x
        Times (s, the stream's own axis) and values, shape (m,).
    """
    _check_signal(stream, signal)
    t = np.asarray(stream.t)
    if signal == "acc":
        return t, np.linalg.norm(np.asarray(stream.acc), axis=1)
    if signal == "a_y":
        return t, _lateral(np.asarray(stream.acc), stream.sensor_axes, body_from_sensor)
    if signal == "speed":
        speed = stream_speed(stream)
        assert speed is not None
        return t, np.asarray(speed, dtype=np.float64)
    if stream.gyr is not None and _recorded(stream.gyr).any():
        return t, _gyro_yaw_rate(stream)
    return _orientation_yaw_rate(stream, max_rate_hz)


def _check_signal(stream: Stream, signal: Signal) -> None:
    """A :class:`ParameterError` for an unknown signal, a :class:`DataQualityError` naming the stream
    when it does not record what ``signal`` needs."""
    if signal not in SIGNALS:
        raise ParameterError(
            describe(
                "unknown shared signal",
                field="signal",
                expected=" / ".join(map(repr, SIGNALS)),
                found=repr(signal),
            )
        )
    problem = signal_problem(stream, signal)
    if problem is not None:
        raise DataQualityError(
            describe(
                f"cannot cross-correlate {signal!r}",
                file=stream.source or stream.name,
                field="clock.signal",
                expected=f"a stream that records what signal {signal!r} needs",
                found=problem,
                fix="choose another clock.signal ('yaw_rate', 'a_y', 'speed', 'acc') or give a known offset",
            )
        )


def _gyro_yaw_rate(stream: Stream) -> FloatArray:
    """Yaw rate from the gyro (rad/s, sensor axes): projected on the gravity direction (the unit mean
    specific force, pointing up) when all three accelerometer axes are recorded, else the gyro z axis.
    Unrecorded gyro axes do not contribute."""
    assert stream.gyr is not None
    g = np.where(_recorded(stream.gyr), stream.gyr, 0.0)
    if stream.acc is not None and _recorded(stream.acc).all():
        up = np.nanmean(stream.acc, axis=0)
        norm = float(np.linalg.norm(up))
        if np.isfinite(norm) and norm > 1.0:
            return np.asarray(g @ (up / norm))
    return np.asarray(g[:, 2])


def _orientation_yaw_rate(stream: Stream, max_rate_hz: float | None) -> tuple[FloatArray, FloatArray]:
    """Yaw rate from the orientation: the space-frame increment ``rotvec(R_{k+1} R_k⁻¹)/Δt`` over every
    k-th sample (rate at most ``max_rate_hz``), z component (sign flipped for a z-down reference), at
    the intervals' midpoints; NaN where either end is missing."""
    from scipy.spatial.transform import Rotation

    if stream.quat is None:
        raise DataQualityError(
            describe(
                "no rotation signal to cross-correlate",
                file=stream.source or stream.name,
                field="clock.signal",
                expected="orientation or angular velocity for signal 'yaw_rate'",
                found="quantities " + ", ".join(stream.quantities),
                fix="use signal = 'acc' or a known offset",
            )
        )
    t = np.asarray(stream.t)
    step = 1
    if max_rate_hz is not None and t.size > 2:
        step = max(1, int(stream.measured_rate_hz // max_rate_hz))
    t = t[::step]
    q = stream.quat[::step]
    ok = np.all(np.isfinite(q), axis=1)
    pair = ok[:-1] & ok[1:]
    out = np.full(t.size - 1, np.nan)
    if pair.any():
        idx = np.flatnonzero(pair)
        r0 = Rotation.from_quat(q[idx])
        r1 = Rotation.from_quat(q[idx + 1])
        rv = (r1 * r0.inv()).as_rotvec()
        out[idx] = _Z_UP.get(stream.reference_frame, 1.0) * rv[:, 2] / np.diff(t)[idx]
    return 0.5 * (t[:-1] + t[1:]), out


# ====================================================================== clocks
@dataclass(frozen=True)
class ClockEstimate:
    """How one stream was put onto the vehicle timeline.

    Attributes
    ----------
    stream
        Stream label (e.g. ``"head_orientation[driver]"``).
    method
        ``"shared"``, ``"known"``, ``"start"`` or ``"xcorr"``.
    offset_s, drift_ppm
        The mapping ``t_ref = τ + offset_s + drift_ppm·1e-6·(τ − τ₀)``.
    initial_offset_s
        The starting guess (``xcorr``) or the given offset.
    signal
        Shared signal used by ``xcorr`` (``"yaw_rate"`` / ``"acc"``), else ``None``.
    quality
        Peak normalised correlation of the global estimate (``xcorr``), else ``None``.
    n_windows
        Windows used in the drift fit (``xcorr`` with drift), else 0.
    drift_se_ppm
        Standard error of the fitted drift, ppm (NaN when not fitted).
    ok
        False when the estimate was poor and the starting guess was kept.
    """

    stream: str
    method: str
    offset_s: float
    drift_ppm: float = 0.0
    initial_offset_s: float = 0.0
    signal: str | None = None
    quality: float | None = None
    n_windows: int = 0
    drift_se_ppm: float = float("nan")
    ok: bool = True

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON representation."""
        return asdict(self)


def _tau(stream: Stream, ref_epoch_ns: int) -> FloatArray:
    return np.asarray(stream.t) + (stream.epoch_ns - ref_epoch_ns) * 1e-9


def apply_clock(stream: Stream, ref_epoch_ns: int, offset_s: float, drift_ppm: float = 0.0) -> Stream:
    """A copy of ``stream`` with its times mapped onto the reference timeline.

    ``t_ref = τ + offset_s + drift_ppm·1e-6·(τ − τ₀)``, τ = the stream's time on the reference epoch
    ``ref_epoch_ns``, τ₀ = τ of its first sample. The copy has ``epoch_ns = ref_epoch_ns`` and a log line.
    """
    tau = _tau(stream, ref_epoch_ns)
    t_new = tau + offset_s + drift_ppm * 1e-6 * (tau - tau[0])
    return stream.replace(t=t_new, epoch_ns=int(ref_epoch_ns)).with_log(
        f"clock: mapped onto the reference timeline (epoch {ref_epoch_ns} ns) with offset "
        f"{offset_s:+.6f} s and drift {drift_ppm:+.3f} ppm"
    )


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
    grid = make_grid(t0, t1, rate_hz)
    a = _interp_nan(grid, tr, xr)
    b = _interp_nan(grid, ts, xs)
    if lowpass_hz is not None:
        a = _lowpass(a, rate_hz, lowpass_hz)
        b = _lowpass(b, rate_hz, lowpass_hz)
    max_lag = math.ceil(max_lag_s * rate_hz)
    lags, r = normalized_xcorr(a, b, max_lag)
    sign = 1.0 if signed else _dominant_sign(r)
    lag, peak = correlation_peak(lags, sign * r)
    if runner_up is not None:
        off2, r2 = _runner_up(lags, sign * r, lag, rate_hz, initial_offset_s)
        runner_up.append((off2, sign * r2))
    # b follows a by `lag` samples: its events are late, so subtract
    return initial_offset_s - lag / rate_hz, sign * peak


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


@dataclass(frozen=True)
class _Xcorr:
    """What the cross-correlation of one stream against the reference works on: the stream's label,
    its clock spec, the grid rate (Hz), the starting guess (s), the shared signal and its samples
    ``(t_r, x_r)`` of the reference and ``(t_s, x_s)`` of the stream, both on the reference epoch."""

    name: str
    spec: ClockSpec
    rate_hz: float
    initial: float
    sig: Signal
    t_r: FloatArray
    x_r: FloatArray
    t_s: FloatArray
    x_s: FloatArray
    mounted: bool = False


def _xcorr_inputs(
    reference: Stream,
    stream: Stream,
    spec: ClockSpec,
    *,
    name: str,
    initial: float,
    rate_hz: float,
    default_signal: Signal | None,
    mountings: tuple[Any, Any],
) -> tuple[_Xcorr, list[Finding]]:
    """The shared signal of both streams (:func:`choose_signal`, :func:`shared_signal`), the stream's
    times moved onto the reference epoch; a ``clock_signal`` finding says which signal ``"auto"`` took."""
    findings: list[Finding] = []
    sig, note = choose_signal(reference, stream, spec.signal, default_signal)
    if note:
        findings.append(Code.CLOCK_SIGNAL.finding(note, source=name))
    t_r, x_r = shared_signal(reference, sig, body_from_sensor=mountings[0])
    t_s, x_s = shared_signal(stream, sig, body_from_sensor=mountings[1])
    t_s = t_s + (stream.epoch_ns - reference.epoch_ns) * 1e-9
    mounted = mountings[1] is not None
    return _Xcorr(name, spec, rate_hz, initial, sig, t_r, x_r, t_s, x_s, mounted), findings


def _global_offset(xc: _Xcorr) -> tuple[float, float, list[Finding]]:
    """Offset and peak correlation of the whole overlap (:func:`estimate_offset`); a runner-up peak
    within 0.1 of a good best one gives ``clock_ambiguous``."""
    spec = xc.spec
    second: list[tuple[float, float]] = []
    off, peak = estimate_offset(
        xc.t_r,
        xc.x_r,
        xc.t_s,
        xc.x_s,
        rate_hz=xc.rate_hz,
        max_lag_s=spec.max_lag_s,
        initial_offset_s=xc.initial,
        runner_up=second,
        signed=xc.sig not in SIGNED_BY_AXES,
    )
    q, q2 = abs(peak), abs(second[0][1]) if second else float("nan")
    if np.isfinite(q2) and q >= spec.min_quality and q2 > q - 0.1:
        ambiguous = Code.CLOCK_AMBIGUOUS.finding(
            f"ambiguous clock estimate from {xc.sig}: the best offset {off:+.3f} s (r = {peak:.2f}) and "
            f"{second[0][0]:+.3f} s (r = {second[0][1]:.2f}) fit almost equally (periodic motion); "
            "narrow clock.max_lag_s around a better starting guess or give the offset",
            source=xc.name,
        )
        return off, peak, [ambiguous]
    return off, peak, []


SIGNED_BY_AXES: tuple[Signal, ...] = ("a_y", "yaw_rate")
"""Shared signals whose sign follows a sensor axis (its y axis, its vertical): their cross-correlation
maximises |r|, and a negative peak is the ``clock_sign_inverted`` finding."""


def _inverted(xc: _Xcorr, peak: float) -> Finding:
    """``clock_sign_inverted``: the stream's signal correlates with the vehicle's with the opposite sign
    (info where the mounting is still to be estimated and the signal is its own y axis, else warning)."""
    what = {"a_y": "lateral acceleration", "yaw_rate": "yaw rate"}.get(xc.sig, xc.sig)
    head = (
        f"the {what} of this stream correlates with the vehicle IMU's with the opposite sign "
        f"(r = {peak:.2f} at the best lag, offset estimated on the inverted signal)"
    )
    if xc.sig == "a_y" and not xc.mounted:
        return Code.CLOCK_SIGN_INVERTED.finding(
            head + ": the sensor's own y axis points right (a landscape phone, a sensor turned 180°); "
            "the mounting estimate sets its axes, nothing to do", source=xc.name, severity="info",
        )  # fmt: skip
    fix = (
        "check the mounting given for this stream (its y axis points right in vehicle axes: yaw 180° or roll "
        "180° off)"
        if xc.sig == "a_y"
        else "check the stream's sensor_axes / reference_frame (a z-down FRD or NED stream read as FLU / ENU)"
    )
    return Code.CLOCK_SIGN_INVERTED.finding(f"{head}: {fix}", source=xc.name)


def _no_overlap(xc: _Xcorr) -> Finding:
    """``clock_no_overlap``: nothing to cross-correlate, the starting guess is kept."""
    return Code.CLOCK_NO_OVERLAP.finding(
        f"cannot cross-correlate {xc.sig}: the stream does not overlap the vehicle IMU by more "
        f"than twice the search range ({2 * xc.spec.max_lag_s:g} s) with the starting guess "
        f"{xc.initial:+.3f} s; the starting guess is kept",
        source=xc.name,
    )


def _offset_checks(xc: _Xcorr, off: float, peak: float) -> tuple[list[Finding], bool]:
    """``clock_lag_at_edge`` (a lag within two samples or 2 % of the edge of the search range) and
    ``clock_poor`` (a peak below ``min_quality``); the flag is true when the peak is below half of it
    (the starting guess is then kept)."""
    spec, initial = xc.spec, xc.initial
    findings: list[Finding] = []
    edge = spec.max_lag_s - max(2.0 / xc.rate_hz, 0.02 * spec.max_lag_s)
    if abs(off - initial) >= edge:
        findings.append(
            Code.CLOCK_LAG_AT_EDGE.finding(
                f"the clock estimate from {xc.sig} ({off:+.3f} s, {off - initial:+.3f} s from the starting "
                f"guess) lies at the edge of the search range ±{spec.max_lag_s:g} s: the true offset may lie "
                "outside it; widen clock.max_lag_s or give a better starting guess (initial_offset_s)",
                source=xc.name,
            )
        )
    bad = False
    if not peak >= spec.min_quality:
        bad = not peak >= 0.5 * spec.min_quality
        findings.append(
            Code.CLOCK_POOR.finding(
                f"poor clock estimate from {xc.sig}: peak correlation {peak:.2f} < {spec.min_quality:.2f} "
                f"(offset {off:+.3f} s)"
                + ("; the starting guess is kept" if bad else "")
                + ": check the files belong together or give the offset in the manifest",
                source=xc.name,
                severity="error" if bad else "warning",
            )
        )
    return findings, bad


def _drift_stage(xc: _Xcorr, off: float) -> tuple[float, float, int, float, list[Finding]]:
    """Offset, drift (ppm), windows used and drift standard error (ppm) after the drift fit
    (:func:`_fit_drift`), when ``spec.drift`` asks for it or, left to ``None``, when the overlap is
    ≥ 300 s; too few good windows give ``clock_drift_not_fitted`` and the offset alone."""
    spec = xc.spec
    overlap = min(xc.t_r[-1], xc.t_s[-1] + off) - max(xc.t_r[0], xc.t_s[0] + off)
    fit = spec.drift if spec.drift is not None else overlap >= 300.0
    if not fit:
        return off, 0.0, 0, float("nan"), []
    res = _fit_drift(
        xc.t_r,
        xc.x_r,
        xc.t_s,
        xc.x_s,
        off,
        rate_hz=xc.rate_hz,
        window_s=spec.window_s,
        min_quality=spec.min_quality,
    )
    if res is None:
        not_fitted = Code.CLOCK_DRIFT_NOT_FITTED.finding(
            f"too few well-correlated {spec.window_s:g} s windows to fit a clock drift "
            f"(overlap {overlap:.0f} s); offset only",
            source=xc.name,
        )
        return off, 0.0, 0, float("nan"), [not_fitted]
    c, d, n_win, se_d = res
    # lag L(t') = c + d (t' − t'_0) with t' = τ + off and t'_0 = τ₀ + off
    return off - c, -d * 1e6, n_win, se_d * 1e6, []


def _xcorr_clock(xc: _Xcorr) -> tuple[ClockEstimate, list[Finding]]:
    """``method = "xcorr"``: the global offset, its checks, then the drift (:func:`estimate_clock`)."""
    name, initial, sig = xc.name, xc.initial, xc.sig
    off, peak, findings = _global_offset(xc)
    if np.isfinite(peak) and peak < 0 and xc.sig in SIGNED_BY_AXES:
        findings.append(_inverted(xc, peak))
        xc, peak = dataclasses.replace(xc, x_s=-xc.x_s), -peak
    if not np.isfinite(off):
        findings.append(_no_overlap(xc))
        return ClockEstimate(name, "xcorr", initial, 0.0, initial, sig, None, 0, ok=False), findings
    checks, bad = _offset_checks(xc, off, peak)
    findings.extend(checks)
    if bad:
        return ClockEstimate(name, "xcorr", initial, 0.0, initial, sig, peak, 0, ok=False), findings
    off, drift, n_win, se, more = _drift_stage(xc, off)
    findings.extend(more)
    return (
        ClockEstimate(name, "xcorr", float(off), float(drift), initial, sig, float(peak), n_win, se, True),
        findings,
    )


def estimate_clock(
    reference: Stream,
    stream: Stream,
    spec: ClockSpec,
    *,
    label: str | None = None,
    rate_hz: float = 100.0,
    default_signal: Signal | None = None,
    mountings: tuple[Any, Any] = (None, None),
) -> tuple[ClockEstimate, list[Finding]]:
    """Work out the clock mapping of ``stream`` onto ``reference``'s timeline from a :class:`ClockSpec`.

    ``shared`` / ``known`` / ``start`` give the mapping directly. ``xcorr`` estimates the offset
    around the starting guess within ±``spec.max_lag_s`` from the shared signal (:func:`shared_signal`)
    and, when asked (or, for ``drift = "auto"``, when the overlap is ≥ 300 s), a linear drift from
    windowed cross-correlation: windows of ``spec.window_s`` (half overlapping) each give a lag within
    ±1 s of the global estimate; windows with a peak ≥ ``spec.min_quality`` enter a least-squares line
    (iteratively dropping windows more than 3 robust standard deviations, at least one sample, off
    the line), whose intercept and slope give offset and drift.

    ``spec.signal = "auto"`` takes ``default_signal`` when both streams can give it, else the first of
    ``yaw_rate``, ``a_y``, ``speed``, ``acc`` they can (:func:`choose_signal`; a ``clock_signal`` info
    finding says so). ``mountings`` (reference, stream) are the given ``body_from_sensor`` rotations used
    by ``"a_y"`` (``None``: the sensor's own y axis).

    Returns
    -------
    estimate, findings
        A poor peak (< ``spec.min_quality``) gives a ``clock_poor`` finding (warning; error and the
        starting guess kept when below half of it); a lag within two samples (or 2 %) of the edge of the
        search range gives ``clock_lag_at_edge`` (warning: the true offset may lie outside it).
    """
    name = label or stream.name
    tau = _tau(stream, reference.epoch_ns)
    if spec.method == "shared":
        return ClockEstimate(name, "shared", 0.0), []
    if spec.method == "known":
        return (
            ClockEstimate(name, "known", spec.offset_s, spec.drift_ppm, initial_offset_s=spec.offset_s),
            [],
        )
    start_off = float(reference.t[0] - tau[0])
    if spec.method == "start":
        off = start_off + spec.offset_s
        return ClockEstimate(name, "start", off, 0.0, initial_offset_s=off), []
    initial = (start_off if spec.initial == "start" else 0.0) + spec.offset_s
    xc, findings = _xcorr_inputs(
        reference,
        stream,
        spec,
        name=name,
        initial=initial,
        rate_hz=rate_hz,
        default_signal=default_signal,
        mountings=mountings,
    )
    estimate, more = _xcorr_clock(xc)
    return estimate, findings + more


def _fit_drift(
    t_r: FloatArray,
    x_r: FloatArray,
    t_s: FloatArray,
    x_s: FloatArray,
    off: float,
    *,
    rate_hz: float,
    window_s: float,
    min_quality: float,
    local_lag_s: float = 1.0,
) -> tuple[float, float, int, float] | None:
    ts = t_s + off
    t_first = ts[0]
    t0 = max(t_r[0], ts[0])
    t1 = min(t_r[-1], ts[-1])
    if t1 - t0 < 2 * window_s:
        return None
    grid = make_grid(t0, t1, rate_hz)
    a = _lowpass(_interp_nan(grid, t_r, x_r), rate_hz, 5.0)
    b = _lowpass(_interp_nan(grid, ts, x_s), rate_hz, 5.0)
    w = round(window_s * rate_hz)
    step = max(1, w // 2)
    max_lag = math.ceil(local_lag_s * rate_hz)
    centers, lags = [], []
    for i0 in range(0, grid.size - w + 1, step):
        seg_a = a[i0 : i0 + w]
        seg_b = b[i0 : i0 + w]
        if np.isfinite(seg_a).mean() < 0.8 or np.isfinite(seg_b).mean() < 0.8:
            continue
        lg, r = normalized_xcorr(seg_a, seg_b, max_lag)
        lag, peak = correlation_peak(lg, r)
        if np.isfinite(lag) and peak >= min_quality and abs(lag) < max_lag:
            centers.append(grid[i0 + w // 2] - t_first)
            lags.append(lag / rate_hz)
    if len(centers) < 3:
        return None
    tc = np.asarray(centers)
    lv = np.asarray(lags)
    keep = np.ones(tc.size, dtype=bool)
    for _ in range(5):
        if keep.sum() < 3:
            return None
        A = np.column_stack([np.ones(keep.sum()), tc[keep]])
        coef, *_ = np.linalg.lstsq(A, lv[keep], rcond=None)
        resid = lv - (coef[0] + coef[1] * tc)
        mad = float(np.median(np.abs(resid[keep] - np.median(resid[keep])))) * 1.4826
        new = np.abs(resid) <= max(3 * mad, 1.0 / rate_hz)
        if np.array_equal(new, keep):
            break
        keep = new
    A = np.column_stack([np.ones(keep.sum()), tc[keep]])
    coef, *_ = np.linalg.lstsq(A, lv[keep], rcond=None)
    resid = lv[keep] - A @ coef
    dof = max(int(keep.sum()) - 2, 1)
    s2 = float(resid @ resid) / dof
    cov = s2 * np.linalg.inv(A.T @ A)
    return float(coef[0]), float(coef[1]), int(keep.sum()), float(math.sqrt(max(cov[1, 1], 0.0)))


# ====================================================================== resampling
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


def _gap_mask(
    grid: FloatArray, t: FloatArray, max_gap_s: float
) -> tuple[NDArray[np.bool_], int, int, float, float]:
    """Valid grid points for samples ``t``: inside the span and not inside a gap longer than max_gap_s.

    Returns the mask, the number of short gaps bridged, the number of long gaps, the longest bridged
    gap and the total length of long gaps (s).
    """
    valid = (grid >= t[0]) & (grid <= t[-1])
    if t.size < 2:
        return valid & (grid == t[0]), 0, 0, 0.0, 0.0
    dt = np.diff(t)
    nominal = float(np.median(dt))
    long_gap = dt > max(max_gap_s, 1.5 * nominal) + 1e-9
    short_gap = (dt > 1.5 * nominal + 1e-9) & ~long_gap
    if long_gap.any():
        k = np.searchsorted(t, grid, side="right") - 1  # interval index of each grid point
        k = np.clip(k, 0, dt.size - 1)
        inside = long_gap[k] & (grid > t[k]) & (grid < t[np.minimum(k + 1, t.size - 1)])
        valid &= ~inside
    n_short = int(short_gap.sum())
    return (
        valid,
        n_short,
        int(long_gap.sum()),
        float(dt[short_gap].max()) if n_short else 0.0,
        float(dt[long_gap].sum()),
    )


def _uniform_native(t: FloatArray, a: FloatArray, rate: float) -> tuple[FloatArray, FloatArray]:
    tu = np.arange(t[0], t[-1] + 0.5 / rate, 1.0 / rate)
    tu = tu[tu <= t[-1] + 1e-12]
    cols = [np.interp(tu, t, a[:, j]) for j in range(a.shape[1])]
    return tu, np.column_stack(cols)


def _hemisphere(q: FloatArray) -> FloatArray:
    """Quaternions made sign-continuous (q and −q are one rotation), for filtering the components."""
    if q.shape[0] < 2:
        return q
    d = np.einsum("ij,ij->i", q[1:], q[:-1])
    flips = np.concatenate([[1.0], np.where(d < 0, -1.0, 1.0)])
    return q * np.cumprod(flips)[:, None]


def resample(
    stream: Stream,
    grid: ArrayLike,
    *,
    max_gap_s: float = 0.1,
    antialias: bool = True,
    label: str | None = None,
    orientation_where: ArrayLike | None = None,
) -> Stream:
    """Resample ``stream`` onto the uniform ``grid`` (s on the stream's own time axis).

    - Vectors (acc, gyr, extras): linear interpolation; orientation: SLERP (SciPy ``Slerp``).
    - Downsampling (native rate > 1.05 × grid rate): each contiguous segment is first interpolated
      onto a uniform grid at its native rate, then low-passed with a zero-phase 4th-order Butterworth
      filter at 0.4 × the grid rate (``scipy.signal.sosfiltfilt``). Orientation is filtered the same
      way on sign-continuous quaternion components (renormalised; valid for the small rotations
      between samples), then SLERPed.
    - Gaps (between valid samples) up to ``max_gap_s`` are interpolated (lost packets); grid points
      inside longer gaps and outside the stream's span are NaN.

    ``orientation_where`` (boolean, one per grid point) limits the orientation to those points (NaN
    elsewhere), to save the SLERP work where no orientation is needed. Grid points that coincide with
    samples (within 1 ns) take the sample itself.

    Findings: ``gap_interpolated`` (info), ``gap_masked`` (warning), ``partial_coverage`` (info).
    The returned stream has ``t = grid``, ``nominal_rate_hz`` = grid rate and a log line per step.
    """
    g = np.asarray(grid, dtype=np.float64)
    if g.size < 2:
        raise ParameterError(
            describe("resampling grid too short", field="grid", expected="≥ 2 points", found=str(g.size))
        )
    where_o = _orientation_where(orientation_where, g)
    t = np.asarray(stream.t)
    rate = 1.0 / float(np.median(np.diff(g)))
    native = stream.measured_rate_hz if t.size > 1 else rate
    plan = _Plan(g, t, native, rate, antialias and native > 1.05 * rate, 0.4 * rate, max_gap_s)
    tally = _GapTally()
    acc = _resample_vectors(plan, stream.acc, tally)
    gyr = _resample_vectors(plan, stream.gyr, tally)
    extras = {k: _resample_vectors(plan, v, None) for k, v in stream.extras.items()}
    quat = _resample_quat(plan, stream.quat, where_o, tally)
    findings = _resample_findings(plan, tally, label or stream.name)
    return stream.replace(
        t=g,
        acc=acc,
        gyr=gyr,
        quat=quat,
        nominal_rate_hz=rate,
        extras={k: v for k, v in extras.items() if v is not None},
        log=(*stream.log, _resample_log(plan)),
        findings=(*stream.findings, *findings),
    )


@dataclass(frozen=True)
class _Plan:
    """What :func:`resample` does: the grid, the samples' times, the rates and the anti-alias filter."""

    g: FloatArray
    t: FloatArray
    native: float
    rate: float
    down: bool
    cutoff: float
    max_gap_s: float


@dataclass
class _GapTally:
    """Gaps met while resampling acc, gyr and orientation (extras are not counted)."""

    short: int = 0
    long: int = 0
    longest_short: float = 0.0
    masked_s: float = 0.0

    def add(self, ns: int, nl: int, ls: float, ms: float) -> None:
        self.short += ns
        self.long += nl
        self.longest_short = max(self.longest_short, ls)
        self.masked_s = max(self.masked_s, ms)


def _orientation_where(orientation_where: ArrayLike | None, g: FloatArray) -> NDArray[np.bool_] | None:
    if orientation_where is None:
        return None
    where_o = np.asarray(orientation_where, bool)
    if where_o.shape != g.shape:
        raise ParameterError(
            describe(
                "orientation_where does not match the grid",
                field="orientation_where",
                expected=f"{g.size} booleans",
                found=str(where_o.shape),
            )
        )
    return where_o


def _resample_vectors(plan: _Plan, a_in: FloatArray | None, tally: _GapTally | None) -> FloatArray | None:
    """A (n,) or (n, k) channel on the grid (linear; anti-aliased when downsampling). An axis NaN
    throughout is not recorded: it stays NaN and does not invalidate the others."""
    if a_in is None:
        return None
    a = np.asarray(a_in)
    g = plan.g
    a2 = a if a.ndim == 2 else a[:, None]
    full = np.full((g.size, a2.shape[1]), np.nan)
    rec = ~np.all(np.isnan(a2), axis=0)
    a2 = a2[:, rec]
    ok = np.all(np.isfinite(a2), axis=1)
    out = np.full((g.size, a2.shape[1]), np.nan)
    if ok.sum() < 2:
        return full if a.ndim == 2 else full[:, 0]
    tt, aa = plan.t[ok], a2[ok]
    valid, ns, nl, ls, ms = _gap_mask(g, tt, plan.max_gap_s)
    if tally is not None:
        tally.add(ns, nl, ls, ms)
    if plan.down:
        for s0, s1 in _segments(tt, plan.max_gap_s):
            if s1 - s0 < 2:
                continue
            tu, au = _uniform_native(tt[s0:s1], aa[s0:s1], plan.native)
            au = _lowpass(au, plan.native, plan.cutoff)
            sel = valid & (g >= tu[0]) & (g <= tu[-1])
            for j in range(a2.shape[1]):
                out[sel, j] = np.interp(g[sel], tu, au[:, j])
        valid &= np.all(np.isfinite(out), axis=1)
    else:
        for j in range(a2.shape[1]):
            out[valid, j] = np.interp(g[valid], tt, aa[:, j])
    out[~valid] = np.nan
    full[:, rec] = out
    return full if a.ndim == 2 else full[:, 0]


def _resample_quat(
    plan: _Plan, q_in: FloatArray | None, where_o: NDArray[np.bool_] | None, tally: _GapTally
) -> FloatArray | None:
    """The orientation on the grid: SLERP per contiguous segment (filtered first when downsampling)."""
    if q_in is None:
        return None
    g = plan.g
    q = np.asarray(q_in)
    ok = np.all(np.isfinite(q), axis=1)
    quat = np.full((g.size, 4), np.nan)
    if ok.sum() < 2:
        return quat
    tt, qq = plan.t[ok], _hemisphere(q[ok])
    valid, ns, nl, ls, ms = _gap_mask(g, tt, plan.max_gap_s)
    tally.add(ns, nl, ls, ms)
    for s0, s1 in _segments(tt, plan.max_gap_s):
        if s1 - s0 < 2:
            continue
        ts_, qs_ = tt[s0:s1], qq[s0:s1]
        if plan.down:
            ts_, qs_ = _uniform_native(ts_, qs_, plan.native)
            qs_ = _lowpass(qs_, plan.native, plan.cutoff)
        sel = valid & (g >= ts_[0]) & (g <= ts_[-1])
        if where_o is not None:
            sel &= where_o
        if sel.any():
            quat[sel] = _slerp_at(ts_, qs_, g[sel])
    quat[~valid] = np.nan
    if where_o is not None:
        quat[~where_o] = np.nan
    return quat


def _resample_log(plan: _Plan) -> str:
    if plan.down:
        return (
            f"resample: {plan.native:.4g} Hz → {plan.rate:.4g} Hz; anti-alias zero-phase Butterworth order 4 "
            f"at {plan.cutoff:.4g} Hz; linear interpolation (vectors), SLERP (orientation)"
        )
    return (
        f"resample: {plan.native:.4g} Hz → {plan.rate:.4g} Hz without filter (not downsampling); linear "
        "interpolation (vectors), SLERP (orientation)"
    )


def _resample_findings(plan: _Plan, tally: _GapTally, name: str) -> list[Finding]:
    findings = []
    gap = plan.max_gap_s
    if tally.short:
        msg = f"{tally.short} gaps up to {gap:g} s (longest {tally.longest_short:.3g} s) were interpolated"
        findings.append(Code.GAP_INTERPOLATED.finding(msg, tally.short, name))
    if tally.long:
        msg = (
            f"{tally.long} gaps longer than {gap:g} s ({tally.masked_s:.3g} s in total) are masked (NaN) "
            "and excluded from the metrics"
        )
        findings.append(Code.GAP_MASKED.finding(msg, tally.long, name))
    g, t = plan.g, plan.t
    span = (g >= t[0]) & (g <= t[-1])
    if span.mean() < 0.999:
        msg = (
            f"the stream covers {100 * span.mean():.1f} % of the common time grid "
            f"({t[0]:.2f}–{t[-1]:.2f} s of {g[0]:.2f}–{g[-1]:.2f} s); the rest is NaN"
        )
        findings.append(Code.PARTIAL_COVERAGE.finding(msg, int((~span).sum()), name))
    return findings


def _slerp_at(ts: FloatArray, qs: FloatArray, gs: FloatArray) -> FloatArray:
    """SLERP (SciPy ``Slerp``) of the orientations ``qs`` at times ``ts`` to the sorted times ``gs``.

    Only the samples bracketing ``gs`` enter the ``Slerp`` (same result, less work when ``gs`` is sparse);
    times that coincide with a sample (within 1 ns) take it unchanged.
    """
    from scipy.spatial.transform import Rotation, Slerp

    out = np.empty((gs.size, 4))
    pos = np.clip(np.searchsorted(ts, gs, side="right") - 1, 0, ts.size - 2)
    exact_lo = np.abs(ts[pos] - gs) <= 1e-9
    exact_hi = np.abs(ts[pos + 1] - gs) <= 1e-9
    out[exact_lo] = qs[pos[exact_lo]]
    out[exact_hi & ~exact_lo] = qs[pos[exact_hi & ~exact_lo] + 1]
    rest = ~(exact_lo | exact_hi)
    if rest.any():
        need = np.unique(np.concatenate([pos[rest], pos[rest] + 1]))
        slerp = Slerp(ts[need], Rotation.from_quat(qs[need]))
        out[rest] = slerp(gs[rest]).as_quat()
    return out


def _segments(t: FloatArray, max_gap_s: float) -> list[tuple[int, int]]:
    """[start, stop) index ranges of ``t`` split at gaps longer than ``max_gap_s``."""
    if t.size < 2:
        return [(0, t.size)]
    dt = np.diff(t)
    nominal = float(np.median(dt))
    cut = np.flatnonzero(dt > max(max_gap_s, 1.5 * nominal) + 1e-9) + 1
    edges = np.concatenate([[0], cut, [t.size]])
    return list(zip(edges[:-1].tolist(), edges[1:].tolist(), strict=True))
