"""Clocks: the mapping of a stream onto the vehicle IMU timeline (:class:`ClockEstimate`,
:func:`apply_clock`) and its estimate from a manifest :class:`~msdata.session.ClockSpec`
(:func:`estimate_clock`: cross-correlation of a shared signal, its checks, the drift fit)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from msdata.align._correlate import correlation_peak, estimate_offset, normalized_xcorr
from msdata.align._grid import FloatArray, _interp_nan, _lowpass, make_grid
from msdata.align._signals import Signal, choose_signal, lateral_basis, shared_signal, to_estimate
from msdata.errors import Finding
from msdata.findings import Code
from msdata.stream import Stream

if TYPE_CHECKING:
    from msdata.session import ClockSpec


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


@dataclass(frozen=True)
class _Xcorr:
    """What the cross-correlation of one stream against the reference works on: the stream's label,
    its clock spec, the grid rate (Hz), the starting guess (s), the shared signal and its samples
    ``(t_r, x_r)`` of the reference and ``(t_s, x_s)`` of the stream, both on the reference epoch; for
    ``a_y``, how each side's lateral axis was read (:func:`~msdata.align._signals.lateral_basis`)."""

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
    bases: tuple[str, str] = ("own", "own")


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
    mounted = mountings[1] is not None and not to_estimate(mountings[1])
    bases = (lateral_basis(reference, mountings[0]), lateral_basis(stream, mountings[1]))
    return _Xcorr(name, spec, rate_hz, initial, sig, t_r, x_r, t_s, x_s, mounted, bases), findings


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
    if xc.sig == "a_y" and xc.bases[1] == "own" and xc.bases[0] != "own":
        return Code.CLOCK_SIGN_INVERTED.finding(
            head + ": this stream's y axis points right in vehicle axes (a CAN export's lateral acceleration "
            "is often positive to the right): negate its y column in the column map (acc = [x, \"-y\", z]) "
            "or check its mounting", source=xc.name,
        )  # fmt: skip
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
                f"(offset {off:+.3f} s, {off - initial:+.3f} s from the starting guess)"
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
    by ``"a_y"`` (``None``: the sensor's own y axis; :data:`~msdata.session.MOUNTING_ESTIMATE`, a mounting
    still to be estimated: the provisional left axis of :func:`~msdata.align._signals.provisional_left`,
    the sensor's own y axis without a gyro).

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
