"""Stage 7, drive model: the SVC MSI of every run and of the whole drive, with physical boundaries.

Every exposure goes through :func:`msdata.svc.simulate_exposure`: the model starts at the rest
equilibrium of the *true* gravity in head axes at the first sample (from the head orientation against
the earth, magnitude the local gravity), runs on the head-frame input (ω, f) and goes on at rest (ω = 0,
f = gravity in head axes at the final head orientation) for ``msi_rest_s``.

- **Run MSI** (``msi_end_pct__<set>``, ``msi_peak_pct__<set>``): the model over the run's window only.
  It depends on the window; each edge is moved by ±``window_shift_s`` and the largest relative change of
  the peak is ``msi_peak_window_change_pct__<set>`` (``msi_window_sensitive`` above the limit).
- **Drive MSI** (``msi_drive_end_pct__<set>``, ``msi_drive_peak_pct__<set>``): the model run continuously
  over the whole recording, from its first sample with head data (``drive_start = "recording"``, the
  default; ``"first_still"``: from the first still period) to the last sample with head data, then the
  rest. No run window enters it. A recording that starts while the car moves gets
  ``drive_started_moving`` (how fast, for how long). The exposures (:mod:`msdata.pipeline.exposures`)
  chain these drive inputs per participant × condition × role.
- **Drive MISC** (``misc_drive_end__<set>``, ``misc_drive_peak__<set>``, the ``misc__<set>`` time course)
  for the MISC sets of ``misc_params``: the same exposure with a MISC set (0–10 misery scale).

Masked head samples inside a span with enough coverage are bridged linearly (``svc_input_filled``).
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata._arrays import finite_rows
from msdata.errors import Finding, Severity
from msdata.findings import Code
from msdata.pipeline.model_input import HeadInput, head_input, run_slice, why_head_invalid
from msdata.schema import (
    DRIVE_MISC_QUANTITIES,
    DRIVE_MSI_QUANTITIES,
    GRAVITY_M_S2,
    HEAD_COVERAGE,
    HEAD_ROLL_DEG,
    HEAD_VALID,
    RUN_STATISTIC_MSI,
    STARTED_MOVING,
    T_RUN_S,
    VEHICLE_END_S,
    msi_column,
)

if TYPE_CHECKING:
    import pandas as pd

    from msdata.pipeline.frames import Frames
    from msdata.pipeline.mountings import Mountings
    from msdata.pipeline.options import DriveOptions
    from msdata.pipeline.runs import Runs
    from msdata.session import DriveSpec
    from msdata.svc import Exposure

__all__ = ["DriveModel", "run_drive_model"]

FloatArray = NDArray[np.float64]
_REST_SIGNAL_STEP_S = 1.0


@dataclass
class DriveModel:
    """The MSI of a drive.

    Attributes
    ----------
    run_values
        ``(run, role)`` → the run MSI columns.
    run_msi
        ``(run, role)`` → set → the MSI time course over the run (the signals' ``msi_pct__<set>``).
    drive_values
        role → the drives-table values (span, rest, coverage, gravity and the drive MSI columns).
    drive_signals
        role → the whole drive's model input and MSI, with the rest (``phase``), one table.
    misc
        ``(role, MISC set)`` → the drive's MISC exposure (:class:`msdata.svc.Exposure`, time axis from
        the drive's start), for the ratings stage.
    starts
        role → the start of the drive's model span (its first still sample), s, vehicle timeline.
    findings
    """

    run_values: dict[tuple[int, str], dict[str, float]] = field(default_factory=dict)
    run_msi: dict[tuple[int, str], dict[str, FloatArray]] = field(default_factory=dict)
    drive_values: dict[str, dict[str, Any]] = field(default_factory=dict)
    drive_signals: dict[str, pd.DataFrame] = field(default_factory=dict)
    misc: dict[tuple[str, str], Exposure] = field(default_factory=dict)
    starts: dict[str, float] = field(default_factory=dict)
    findings: list[Finding] = field(default_factory=list)


def _expose(t: FloatArray, inp: HeadInput, params: str, options: DriveOptions) -> Exposure:
    return _expose_prefixes(t, inp, params, options, [t.size])[0]


def _expose_prefixes(
    t: FloatArray, inp: HeadInput, params: str, options: DriveOptions, ends: list[int]
) -> list[Exposure]:
    """The exposures over the first ``ends[j]`` samples of ``t`` (model input ``inp``), the motion
    integrated once (:func:`msdata.svc.simulate_exposure_ends`)."""
    from msdata.svc import simulate_exposure_ends  # lazy: msdata.svc (start-up)

    return simulate_exposure_ends(
        t - t[0],
        inp.omega,
        inp.f,
        g0=inp.g[0],
        ends=ends,
        rest_f=[inp.g[e - 1] for e in ends],
        params=params,
        rest_s=options.msi_rest_s,
        rest_scheme=options.rest_scheme,
    )


@dataclass
class _Windows:
    """A run window and the windows with one edge moved by ±``window_shift_s`` (clipped to the drive;
    those of fewer than 2 samples or equal to the run's dropped), arranged for the fewest integrations:
    the run and the moved windows that start with it whose input is a prefix of the longest of them
    (``inp`` over [``start``, ``stop``), prefix lengths ``ends``, the run's own ``base``) come from one
    integration; the ``others`` (an edge moved at the start, or masked samples bridged differently
    near a moved end) with their inputs are integrated each on its own."""

    start: int
    stop: int
    inp: HeadInput
    ends: list[int]
    base: int
    others: list[tuple[int, int, HeadInput]]


def _window_plan(
    t: FloatArray, frames: Frames, role: str, sl: slice, inp: HeadInput, options: DriveOptions
) -> _Windows:
    hf, g = frames.heads[role], frames.gravity[role]
    assert hf is not None
    k = round(options.window_shift_s * options.rate_hz)
    s0, s1 = sl.start, sl.stop
    moved = []
    for a0, b0 in ((s0 - k, s1), (s0 + k, s1), (s0, s1 - k), (s0, s1 + k)):
        a, b = max(0, a0), min(t.size, b0)
        if b - a < 2 or (a, b) == (sl.start, sl.stop):
            continue
        moved.append((a, b, head_input(hf, g, slice(a, b))))
    stop = max([s1] + [b for a, b, _ in moved if a == s0])
    long = head_input(hf, g, slice(s0, stop)) if stop > s1 else inp
    if not inp.starts(long):
        long, stop = inp, s1
    ends, others = [s1 - s0], []
    for a, b, w in moved:
        if a == s0 and b <= stop and w.starts(long):
            ends.append(b - s0)
        else:
            others.append((a, b, w))
    ends.sort()
    return _Windows(s0, stop, long, ends, ends.index(s1 - s0), others)


def _run_exposures(
    t: FloatArray, plan: _Windows, params: str, options: DriveOptions
) -> tuple[Exposure, float]:
    """The run's exposure and the largest relative change of its MSI peak over the moved windows, %."""
    shared = _expose_prefixes(t[plan.start : plan.stop], plan.inp, params, options, plan.ends)
    e = shared[plan.base]
    peaks = [x.msi_peak for j, x in enumerate(shared) if j != plan.base]
    peaks += [_expose(t[a:b], w, params, options).msi_peak for a, b, w in plan.others]
    peak = e.msi_peak
    worst = max((abs(q / peak - 1.0) for q in peaks), default=0.0) if peak > 0 else 0.0
    return e, 100.0 * worst


def _run_model(
    drive: DriveSpec, frames: Frames, run: int, role: str, sl: slice, options: DriveOptions, out: DriveModel
) -> None:
    hf, g = frames.heads[role], frames.gravity[role]
    assert hf is not None
    t = frames.vehicle.t
    inp = head_input(hf, g, sl)
    plan = _window_plan(t, frames, role, sl, inp, options)
    vals: dict[str, float] = {}
    msi: dict[str, FloatArray] = {}
    changes: dict[str, float] = {}
    for p in options.params:
        e, change = _run_exposures(t, plan, p, options)
        vals.update(
            {
                msi_column("run_end", p): e.msi_end,
                msi_column("run_peak", p): e.msi_peak,
                msi_column("run_peak_time", p): e.peak_time_s,
                msi_column("run_window_change", p): change,
            }
        )
        msi[p] = e.msi
        changes[p] = change
    _window_finding(changes, options, out, drive=drive.id, run=run, role=role)
    _filled(inp.valid, out, drive=drive.id, run=run, role=role)
    out.run_values[(run, role)] = vals
    out.run_msi[(run, role)] = msi


def _window_finding(changes: dict[str, float], options: DriveOptions, out: DriveModel, **ctx: Any) -> None:
    """One ``msi_window_sensitive`` finding per run × role whose peak moves by more than the limit:
    a warning when the statistics use a run MSI, info when they use the drive MSI (which no window
    enters)."""
    big = {p: c for p, c in changes.items() if c > 100.0 * options.window_change_limit}
    if not big:
        return
    what = ", ".join(f"{c:.0f} % ({p})" for p, c in big.items())
    msg = (
        f"the run's MSI peak changes by {what} when a window edge moves by ±{options.window_shift_s:g} s "
        f"(> {100 * options.window_change_limit:.0f} %): the run MSI depends on the window; the drive MSI "
        "does not"
    )
    severity: Severity = "warning" if options.msi_quantity in RUN_STATISTIC_MSI else "info"
    out.findings.append(Code.MSI_WINDOW_SENSITIVE.finding(msg, **ctx, severity=severity))


def _filled(valid: NDArray[np.bool_], out: DriveModel, **ctx: Any) -> None:
    n_bad = int((~valid).sum())
    if n_bad:
        msg = f"{n_bad} masked samples of head ω / f were interpolated linearly for the SVC model input"
        out.findings.append(Code.SVC_INPUT_FILLED.finding(msg, n_bad, **ctx))


def _drive_span(frames: Frames, role: str, mountings: Mountings, options: DriveOptions) -> slice:
    """From the first sample with head data (``drive_start = "recording"``), or from the first still
    period (``"first_still"``; the first sample without a still), to the last valid head sample."""
    hf = frames.heads[role]
    assert hf is not None
    t = frames.vehicle.t
    ok = np.isfinite(hf.roll_rad) & finite_rows(hf.omega) & finite_rows(hf.f)
    if not ok.any():
        return slice(0, 0)
    first = 0
    if options.drive_start == "first_still" and mountings.stills:
        first = int(np.searchsorted(t, mountings.stills[0][0] - 1e-9))
    valid = np.flatnonzero(ok)
    return slice(max(first, int(valid[0])), int(valid[-1]) + 1)


MOVING_SPEED_M_S = 0.5
"""A speed channel above this at the span's start: the car was moving."""
STILL_AT_START_S = 1.0
"""Without a speed channel: the car was still at the start when a still period begins within this."""


def _started_moving(frames: Frames, mountings: Mountings, t0: float) -> str | None:
    """Why the car was moving at ``t0`` (how fast, for how long), or ``None`` when it was still."""
    t, v = frames.vehicle.t, frames.vehicle.speed_m_s
    later = [a for a, _ in mountings.stills if a >= t0 - STILL_AT_START_S]
    until = f"until the first still period at {later[0]:.1f} s" if later else "with no still period after"
    if v is not None and np.isfinite(v).any():
        i = int(np.searchsorted(t, t0))
        speed = float(v[min(i, v.size - 1)]) if np.isfinite(v[min(i, v.size - 1)]) else math.nan
        if not speed > MOVING_SPEED_M_S:
            return None
        stop = np.flatnonzero((t > t0) & (v < 0.3 * MOVING_SPEED_M_S + 0.15))
        when = f"until it first stopped at {t[stop[0]]:.1f} s" if stop.size else "and did not stop"
        return f"at {speed:.1f} m/s ({3.6 * speed:.0f} km/h) {when}"
    if later and later[0] - t0 <= STILL_AT_START_S:
        return None
    return f"(no speed channel: not still by the still periods) {until}"


def _drive_model(
    drive: DriveSpec, frames: Frames, role: str, mountings: Mountings, options: DriveOptions, out: DriveModel
) -> None:
    """The drive row of ``role`` (``out.drive_values``) and, with enough head coverage, its MSI and MISC
    and the drive's signals (``out.drive_signals``)."""
    import pandas as pd

    hf, g = frames.heads[role], frames.gravity[role]
    assert hf is not None
    t = frames.vehicle.t
    sl = _drive_span(frames, role, mountings, options)
    inp = head_input(hf, g, sl) if sl.stop - sl.start >= 2 else None
    # coverage of the drive, from the span's start to the vehicle's last sample (a head stream that
    # stops early does not cover the drive)
    cov = float(inp.valid.sum()) / max(1, t.size - sl.start) if inp is not None else 0.0
    vals = _drive_row(t, sl, cov, mountings, options)
    out.drive_values[role] = vals
    if inp is None or cov < options.min_coverage:
        why = why_head_invalid(frames.vehicle, hf, g, slice(sl.start, t.size))
        msg = (
            f"only {100 * cov:.0f} % of the drive has valid head data (< {100 * options.min_coverage:.0f} "
            f"%){why}: drive MSI left empty"
        )
        out.findings.append(Code.HEAD_COVERAGE.finding(msg, drive=drive.id, role=role))
        return
    t0 = float(t[sl.start])
    sig: dict[str, Any] = {"t_s": t[sl], T_RUN_S: t[sl] - t[sl.start]}
    sig[HEAD_ROLL_DEG] = np.degrees(hf.roll_rad[sl])
    sig.update(inp.signal_columns())
    sig[HEAD_VALID] = inp.valid
    rest: dict[str, FloatArray] = {}
    run = (t[sl], t0, inp, options, vals, sig, rest)
    _, rest_t = _drive_outputs(options.params, DRIVE_MSI_QUANTITIES, "signal", *run)
    out.starts[role] = t0
    misc, misc_t = _drive_outputs(options.misc_params, DRIVE_MISC_QUANTITIES, "misc_signal", *run)
    out.misc.update({(role, p): e for p, e in misc.items()})
    rest_t = misc_t if misc_t is not None else rest_t
    _filled(inp.valid, out, drive=drive.id, role=role)
    motion = pd.DataFrame({"phase": "motion", **sig})
    tail = pd.DataFrame({"phase": "rest", "t_s": rest_t, **rest})
    tail.insert(2, T_RUN_S, tail["t_s"] - t0)
    out.drive_signals[role] = pd.concat([motion, tail], ignore_index=True)


def _drive_row(
    t: FloatArray, sl: slice, cov: float, mountings: Mountings, options: DriveOptions
) -> dict[str, Any]:
    """The drive row's values over the span ``sl``, with the MSI and MISC columns still NaN."""
    n = sl.stop - sl.start
    vals: dict[str, Any] = {
        VEHICLE_END_S: float(t[-1]) if t.size else float("nan"),
        "start_s": float(t[sl.start]) if n else float("nan"),
        "end_s": float(t[sl.stop - 1]) if n else float("nan"),
        "duration_s": float(t[sl.stop - 1] - t[sl.start]) if n else float("nan"),
        "rest_s": options.msi_rest_s,
        HEAD_COVERAGE: cov,
        GRAVITY_M_S2: mountings.gravity_m_s2,
    }
    for p in options.params:
        vals.update({msi_column(q, p): float("nan") for q in DRIVE_MSI_QUANTITIES})
    for p in options.misc_params:
        vals.update({msi_column(q, p): float("nan") for q in DRIVE_MISC_QUANTITIES})
    return vals


def _drive_outputs(
    sets: Sequence[str],
    quantities: Sequence[str],
    signal: str,
    t: FloatArray,
    t0: float,
    inp: HeadInput,
    options: DriveOptions,
    vals: dict[str, Any],
    sig: dict[str, Any],
    rest: dict[str, FloatArray],
) -> tuple[dict[str, Exposure], FloatArray | None]:
    """The drive model of every set of ``sets`` (samples ``t``, first at ``t0``): its end, peak and peak
    time (the column ``quantities``, :data:`msdata.schema.DRIVE_MSI_QUANTITIES` or
    :data:`~msdata.schema.DRIVE_MISC_QUANTITIES`) into the row ``vals``, its output (the ``signal``
    column) into the motion signals ``sig`` and the rest signals ``rest``. Returns the exposures by set
    and the rest's sample times (None without a set)."""
    end, peak, peak_time = quantities
    exposures: dict[str, Exposure] = {}
    rest_t: FloatArray | None = None
    for p in sets:
        e = exposures[p] = _expose(t, inp, p, options)
        vals[msi_column(end, p)] = e.end
        vals[msi_column(peak, p)] = e.peak
        vals[msi_column(peak_time, p)] = e.peak_time_s + t0
        sig[msi_column(signal, p)] = e.output
        rest_t, rest[msi_column(signal, p)] = _rest_samples(e, e.output_rest, t0)
    return exposures, rest_t


def _rest_samples(e: Exposure, values: FloatArray, t0: float) -> tuple[FloatArray, FloatArray]:
    """Every :data:`_REST_SIGNAL_STEP_S` of the rest of ``e``: the times (vehicle timeline, the exposure
    starting at ``t0``) and ``values`` there."""
    every = max(1, round(_REST_SIGNAL_STEP_S / e.rest_dt_s))
    return e.t_rest[every - 1 :: every] + t0, values[every - 1 :: every]


def run_drive_model(
    drive: DriveSpec,
    frames: Frames,
    runs: Runs,
    usable: Collection[tuple[int, str]],
    mountings: Mountings,
    options: DriveOptions,
) -> DriveModel:
    """Run MSI for every usable run × role (``usable``: the ``(run, role)`` pairs whose head data cover
    enough of the run, :attr:`msdata.pipeline.run_metrics.RunMetrics.usable`) and the drive MSI for every
    role with head frames."""
    out = DriveModel()
    if not options.svc:
        return out
    t = frames.vehicle.t
    for seg in runs.segments:
        run = int(seg.run) if seg.run is not None else -1
        for role in drive.roles:
            if (run, role) in usable:
                _run_model(drive, frames, run, role, run_slice(t, seg), options, out)
    for role in drive.roles:
        if frames.heads.get(role) is not None:
            _drive_model(drive, frames, role, mountings, options, out)
    _moving_finding(drive, frames, mountings, out)
    return out


def _moving_finding(drive: DriveSpec, frames: Frames, mountings: Mountings, out: DriveModel) -> None:
    """``drive_started_moving`` (warning) when the earliest drive span starts while the car moves; the
    drive rows record it (``started_moving``)."""
    starts = [float(v["start_s"]) for v in out.drive_values.values() if math.isfinite(float(v["start_s"]))]
    if not starts:
        return
    t0 = min(starts)
    why = _started_moving(frames, mountings, t0)
    for vals in out.drive_values.values():
        vals[STARTED_MOVING] = why is not None
    if why is not None:
        msg = (
            f"the recording starts while the car moves, {why}: the drive MSI starts at the first sample "
            f"({t0:.2f} s) from rest, so it misses the motion before the recording "
            '(drive_start = "first_still" starts it at the first still period instead)'
        )
        out.findings.append(Code.DRIVE_STARTED_MOVING.finding(msg, drive=drive.id))
