"""Stage 6, run metrics: per run × role the head-roll and vehicle metrics, and the run's signals table.

A run is the inclusive window [start_s, end_s] of the grid. The maths are :mod:`msdata.metrics`; this
stage slices the frames, checks the head coverage, sets each run's lag range (:func:`xcorr_lag_range_s`)
and raises the findings (``head_coverage``, ``correlation_undefined``, ``xcorr_lobes_ambiguous``,
``xcorr_lobe_outside_range``) with their drive, run and role.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata._arrays import finite_rows
from msdata.errors import Finding
from msdata.findings import Code
from msdata.metrics import (
    LOBE_TOLERANCE,
    XCORR_FIXED_LAG_S,
    ambiguous_lobes,
    circular_mean_deg,
    head_roll_metrics,
    quarter_period_lag_s,
    vehicle_run_metrics,
    xcorr_lobes,
)
from msdata.pipeline.model_input import head_input, run_slice, why_head_invalid
from msdata.schema import (
    CORR_LAT_ACC_HEAD_ROLL,
    CORR_LAT_ACC_HEAD_ROLL_REL,
    F_SOURCE,
    HEAD_COVERAGE,
    HEAD_INPUT_COLUMNS,
    HEAD_METRIC_COLUMNS,
    HEAD_ROLL_DEG,
    HEAD_ROLL_REL_DEG,
    HEAD_ROLL_ZERO,
    HEAD_VALID,
    HEADING_OFFSET_DEG,
    LAT_FREQ_HZ,
    MSDV_Z_M_S1_5,
    OMEGA_SOURCE,
    PEAK_COUNT,
    RMS_VEHICLE_ROLL_DEG,
    T_RUN_S,
    VEHICLE_ACC_COLUMNS,
    VEHICLE_ROLL_DEG,
    XCORR_LAG_S,
    XCORR_PEAK,
)
from msdata.session import MOUNTING_ESTIMATE

if TYPE_CHECKING:
    import pandas as pd

    from msdata.frames import HeadFrames, VehicleFrames
    from msdata.pipeline.frames import Frames
    from msdata.pipeline.options import DriveOptions
    from msdata.pipeline.runs import Runs
    from msdata.segment import RunSegment
    from msdata.session import DriveSpec

__all__ = [
    "RunMetrics",
    "compute_run_metrics",
    "head_roll_zero",
    "lobe_findings",
    "measure_run",
    "xcorr_lag_range_s",
]

FloatArray = NDArray[np.float64]


@dataclass
class RunMetrics:
    """Metric values and signals per (run, role).

    Attributes
    ----------
    values
        ``(run, role)`` → the value columns (:data:`msdata.schema.METRIC_COLUMNS` names) of that row.
    signals
        ``(run, role)`` → the run's signals table (:data:`msdata.schema.SIGNAL_COLUMNS`).
    usable
        The ``(run, role)`` pairs whose head data cover enough of the run for head metrics and the MSI.
    findings
    """

    values: dict[tuple[int, str], dict[str, Any]]
    signals: dict[tuple[int, str], pd.DataFrame]
    usable: set[tuple[int, str]]
    findings: list[Finding] = field(default_factory=list)


def head_roll_zero(drive: DriveSpec, role: str) -> str:
    """What the absolute head roll of a role is measured about: ``"mounting"`` (a given mounting: the
    sensor's own upright), ``"calibration"`` (a declared calibration posture), ``"stills"`` (the resting
    posture in the still periods, taken as upright), ``"vehicle"`` (a head rigid with the car: the vehicle
    IMU's upright), ``""`` without a head orientation stream."""
    if role in drive.vehicle_heads:
        return "vehicle"
    spec = drive.head_orientation.get(role)
    if spec is None:
        return ""
    return {MOUNTING_ESTIMATE: "stills", "calibration": "calibration"}.get(spec.mounting.kind, "mounting")


def _vehicle_part(
    vf: VehicleFrames, seg: RunSegment, sl: slice, fs: float
) -> tuple[dict[str, Any], dict[str, Any]]:
    tt = vf.t[sl]
    vals: dict[str, Any] = {
        "duration_s": float(tt[-1] - tt[0]) if tt.size else float("nan"),
        "start_s": float(seg.start_s),
        "end_s": float(seg.end_s),
        PEAK_COUNT: int(seg.peak_count),
        LAT_FREQ_HZ: float(seg.dominant_freq_hz),
        **vehicle_run_metrics(vf.acc[sl], vf.roll_rad[sl], fs),
    }
    sig: dict[str, Any] = {"t_s": tt, T_RUN_S: tt - tt[0] if tt.size else tt}
    sig.update({c: vf.acc[sl, j] for j, c in enumerate(VEHICLE_ACC_COLUMNS)})
    sig[VEHICLE_ROLL_DEG] = np.degrees(vf.roll_rad[sl])
    return vals, sig


def _head_part(
    hf: HeadFrames | None,
    gravity: FloatArray | None,
    a_y: FloatArray,
    sl: slice,
    fs: float,
    options: DriveOptions,
    max_lag_s: float,
) -> tuple[dict[str, Any], dict[str, Any], float]:
    n = a_y.size
    vals: dict[str, Any] = dict.fromkeys(HEAD_METRIC_COLUMNS, float("nan"))
    vals.update({HEAD_COVERAGE: 0.0, OMEGA_SOURCE: "", F_SOURCE: ""})
    sig: dict[str, Any] = {HEAD_ROLL_DEG: np.full(n, np.nan), HEAD_ROLL_REL_DEG: np.full(n, np.nan)}
    for cols in HEAD_INPUT_COLUMNS.values():
        sig.update({c: np.full(n, np.nan) for c in cols})
    sig[HEAD_VALID] = np.zeros(n, dtype=bool)
    if hf is None or gravity is None:
        return vals, sig, 0.0
    inp = head_input(hf, gravity, sl)
    cov = float(inp.valid.mean()) if n else 0.0
    vals.update({HEAD_COVERAGE: cov, OMEGA_SOURCE: hf.omega_source, F_SOURCE: hf.f_source})
    sig[HEAD_ROLL_DEG] = np.degrees(hf.roll_rad[sl])
    sig[HEAD_ROLL_REL_DEG] = np.degrees(hf.roll_rel_rad[sl])
    sig.update(inp.signal_columns())
    sig[HEAD_VALID] = inp.valid
    if cov >= options.min_coverage:
        lobes_only = options.xcorr_max_lag_s == "quarter_period"
        vals.update(
            head_roll_metrics(
                a_y, hf.roll_rad[sl], hf.roll_rel_rad[sl], fs, max_lag_s=max_lag_s, lobes_only=lobes_only
            )
        )
        vals[HEADING_OFFSET_DEG] = circular_mean_deg(hf.heading_offset_rad[sl])
    return vals, sig, cov


def _findings(
    vals: dict[str, Any], cov: float, ok: bool, options: DriveOptions, rigid: bool, why: str = "", **ctx: Any
) -> list[Finding]:
    out = []
    if not ok and cov > 0:
        msg = (
            f"only {100 * cov:.0f} % of the run has valid head data (< {100 * options.min_coverage:.0f} "
            f"%){why}: head metrics and MSI left empty"
        )
        out.append(Code.HEAD_COVERAGE.finding(msg, **ctx))
    for col in (CORR_LAT_ACC_HEAD_ROLL, CORR_LAT_ACC_HEAD_ROLL_REL):
        relative = col == CORR_LAT_ACC_HEAD_ROLL_REL
        if rigid and relative:
            continue  # a head declared rigid with the car has no relative roll by definition
        if ok and not math.isfinite(vals[col]):
            which = "relative to the vehicle" if relative else "w.r.t. the earth vertical"
            msg = (
                f"{col} is undefined (NaN): the head roll {which} or a_y is constant over the run (a head "
                "fixed to the car has a constant relative roll)"
            )
            out.append(Code.CORRELATION_UNDEFINED.finding(msg, **ctx))
    return out


def xcorr_lag_range_s(options: DriveOptions, seg: RunSegment) -> float:
    """The lag range of a run's head-roll vs a_y cross-correlation, s: the fixed ``xcorr_max_lag_s`` when
    it is a number, else (``"quarter_period"``) a quarter of the run's dominant period 1/``lat_freq_hz``,
    capped at 1 s, and 1 s when the dominant frequency is undefined
    (:func:`msdata.metrics.quarter_period_lag_s`). With ``"quarter_period"`` the lag is the strongest
    lobe inside that range (``lobes_only`` of :func:`msdata.metrics.lagged_xcorr`)."""
    if isinstance(options.xcorr_max_lag_s, int | float):
        return float(options.xcorr_max_lag_s)
    return quarter_period_lag_s(float(seg.dominant_freq_hz))


def lobe_findings(
    a_y: FloatArray, roll_rad: FloatArray, fs: float, max_lag_s: float, vals: dict[str, Any], **ctx: Any
) -> list[Finding]:
    """What the lobes of r(a_y(t), φ_h(t + L)) within ± max(1 s, ``max_lag_s``) say about the lag the
    range ``max_lag_s`` took (``vals``: the run's metric values), as info findings:

    - ``xcorr_lobes_ambiguous``: a positive and a negative lobe whose |r| differ by at most 0.05
      (:func:`msdata.metrics.ambiguous_lobes`), with both lags and r values;
    - ``xcorr_lobe_outside_range``: the strongest lobe lies outside the range and its |r| exceeds that
      of the lag taken by more than 0.05 (a head response more than a quarter period from zero lag, read
      by the quarter-period range as the weaker opposite-sign response half a period nearer).
    """
    span = max(XCORR_FIXED_LAG_S, max_lag_s)
    lobes = xcorr_lobes(a_y, roll_rad, fs, max_lag_s=span)
    taken = f"L = {vals[XCORR_LAG_S]:+.2f} s, r = {vals[XCORR_PEAK]:+.3f}"
    out = []
    pair = ambiguous_lobes(lobes)
    if pair is not None:
        a, b = pair
        diff = abs(abs(a.r) - abs(b.r))
        msg = (
            f"{XCORR_LAG_S}: r(a_y(t), head roll(t + L)) has two lobes of opposite sign within ±{span:g} s "
            f"whose |r| differ by {diff:.3f} (≤ {LOBE_TOLERANCE:g}): L = {a.lag_s:+.2f} s, r = {a.r:+.3f} "
            f"and L = {b.lag_s:+.2f} s, r = {b.r:+.3f}; the search within ±{max_lag_s:.3f} s took {taken}. "
            "For a periodic slalom both describe the same response half a period apart, with opposite sign"
        )
        out.append(Code.XCORR_LOBES_AMBIGUOUS.finding(msg, **ctx))
    best = lobes[0] if lobes else None
    if (
        best is not None
        and abs(best.lag_s) > max_lag_s
        and abs(best.r) > abs(vals[XCORR_PEAK]) + LOBE_TOLERANCE
    ):
        msg = (
            f"{XCORR_LAG_S}: the strongest lobe of r(a_y(t), head roll(t + L)) within ±{span:g} s, "
            f"L = {best.lag_s:+.2f} s, r = {best.r:+.3f}, lies outside the search range ±{max_lag_s:.3f} s, "
            f"which took {taken}: a head response more than a quarter period from zero lag is read there as "
            "the weaker opposite-sign response half a period nearer (a fixed range, xcorr_max_lag_s = "
            f"{span:g}, reaches the stronger lobe)"
        )
        out.append(Code.XCORR_LOBE_OUTSIDE_RANGE.finding(msg, **ctx))
    return out


def measure_run(
    vehicle: VehicleFrames,
    head: HeadFrames | None,
    gravity: FloatArray | None,
    seg: RunSegment,
    options: DriveOptions,
    *,
    rigid: bool = False,
    **context: Any,
) -> tuple[dict[str, Any], pd.DataFrame, list[Finding], bool]:
    """One run × role: the metric values, the signals table, the findings (with ``context``: drive, run,
    role) and whether the head data cover enough of the run for head metrics and the MSI.

    Parameters
    ----------
    vehicle, head
        Vehicle and head frames on the common grid (``head`` ``None``: head values NaN).
    gravity
        Gravity in head axes on the grid, (n, 3), m/s² (:func:`msdata.pipeline.frames.gravity_in_head`).
    seg
        The run (its window is inclusive at both edges, :func:`run_slice`).
    options
        The drive's options (grid rate, lag range, minimum coverage); the lag range of this run is
        :func:`xcorr_lag_range_s`.
    rigid
        The head is declared rigid with the car: no ``correlation_undefined`` for its (zero) relative roll.
    """
    import pandas as pd

    fs = options.rate_hz
    sl = run_slice(vehicle.t, seg)
    vvals, vsig = _vehicle_part(vehicle, seg, sl, fs)
    max_lag_s = xcorr_lag_range_s(options, seg)
    a_y = vehicle.acc[sl, 1]
    hvals, hsig, cov = _head_part(head, gravity, a_y, sl, fs, options, max_lag_s)
    ok = head is not None and cov >= options.min_coverage
    why = ""
    if head is not None and gravity is not None and not ok:
        why = why_head_invalid(vehicle, head, gravity, sl)
    findings = _findings(hvals, cov, ok, options, rigid, why, **context)
    if ok and head is not None and math.isfinite(hvals[XCORR_PEAK]):
        findings += lobe_findings(a_y, head.roll_rad[sl], fs, max_lag_s, hvals, **context)
    return {**vvals, **hvals}, pd.DataFrame({**vsig, **hsig}), findings, ok


_LAT_METRICS = "rms_lat_acc_m_s2, lat_freq_hz, msdv_y_m_s1_5, the head-roll correlations and the runs"
_HEAD_ROLL_METRICS = "the head-roll RMS, mean and correlations"


def needed_signals(frames: Frames, role: str | None) -> list[tuple[str, FloatArray, str]]:
    """(signal, values on the grid, what needs it) for the vehicle (``role`` None) or one role's head."""
    vf = frames.vehicle
    if role is None:
        out = [
            ("vehicle lateral acceleration a_y", vf.acc[:, 1], _LAT_METRICS),
            ("vehicle vertical acceleration a_z", vf.acc[:, 2], MSDV_Z_M_S1_5),
        ]
        if vf.orientation_source == "orientation":
            out.append(("vehicle roll", vf.roll_rad, RMS_VEHICLE_ROLL_DEG))
        return out
    hf = frames.heads.get(role)
    if hf is None:
        return []
    return [
        ("head roll", hf.roll_rad, _HEAD_ROLL_METRICS),
        ("head angular velocity ω", hf.omega, "the MSI"),
        ("head specific force f", hf.f, "the MSI"),
    ]


def missing_signal_findings(drive: DriveSpec, frames: Frames, runs: Runs) -> list[Finding]:
    """A critical ``signal_missing`` finding for every signal a metric needs that is NaN throughout: once
    for the drive when it is NaN over the whole recording (an axis not recorded, earth-axis data that
    could not be rotated, ...), else per run where it is NaN over the whole run."""
    out: list[Finding] = []
    t = frames.vehicle.t
    for role in (None, *drive.roles):
        stream = "vehicle_imu" if role is None else None
        for name, x, what in needed_signals(frames, role):
            fin = finite_rows(x)
            if not fin.any():
                msg = f"{name} is NaN throughout the drive (not recorded or not usable): {what} are NaN"
                out.append(Code.SIGNAL_MISSING.finding(msg, drive=drive.id, stream=stream, role=role))
                continue
            for seg in runs.segments:
                if not fin[run_slice(t, seg)].any():
                    run = int(seg.run) if seg.run is not None else None
                    msg = f"{name} is NaN throughout the run: {what} are NaN for this run"
                    out.append(
                        Code.SIGNAL_MISSING.finding(
                            msg,
                            drive=drive.id,
                            stream=stream,
                            run=run,
                            role=role,
                        )
                    )
    return out


def compute_run_metrics(drive: DriveSpec, frames: Frames, runs: Runs, options: DriveOptions) -> RunMetrics:
    """Metrics and signals of every found run × role (rows of missing runs are added by the drive), and a
    ``signal_missing`` critical finding for every signal a metric needs that is NaN throughout."""
    out = RunMetrics({}, {}, set(), missing_signal_findings(drive, frames, runs))
    for seg in runs.segments:
        run = int(seg.run) if seg.run is not None else -1
        for role in drive.roles:
            vals, sig, fnd, ok = measure_run(
                frames.vehicle,
                frames.heads.get(role),
                frames.gravity.get(role),
                seg,
                options,
                rigid=role in drive.vehicle_heads,
                drive=drive.id,
                run=run,
                role=role,
            )
            out.values[(run, role)] = {**vals, HEAD_ROLL_ZERO: head_roll_zero(drive, role)}
            out.signals[(run, role)] = sig
            out.findings.extend(fnd)
            if ok:
                out.usable.add((run, role))
    return out
