"""Stage 8, ratings: the participants' MISC ratings of the drive, on the vehicle timeline, beside the
MISC the model predicts at each rating's time.

A rating's time is the file's ``time_s`` (vehicle timeline) or its ``clock_time`` converted with the
vehicle IMU's clock (``t = clock − epoch``; the vehicle clock must be a wall clock). The prediction is
the drive's MISC exposure of each MISC set (model from the first still sample, then the rest: stage 7)
read at the nearest model sample (:meth:`msdata.svc.Exposure.at`), so a rating may fall in the rest
after the recording, where MISC keeps developing.

Phases: ``"motion"`` (within the model's span), ``"rest"`` (after it, up to ``msi_rest_s``),
``"before"`` (before the model's start: no prediction, ``rating_before_model_start`` warning) and
``"outside"`` (before the recording or after the rest: no prediction, ``rating_outside_recording``
error naming the file, the lines, the expected range and the times found).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from msdata.errors import Finding, describe
from msdata.findings import Code
from msdata.schema import MISC_RATING, T_DRIVE_S, msi_column, rating_columns
from msdata.stream import WALL_CLOCK_MIN_NS  # before it a vehicle clock is a device clock: no clock times

if TYPE_CHECKING:
    import pandas as pd

    from msdata.pipeline.model import DriveModel
    from msdata.pipeline.options import DriveOptions
    from msdata.ratings import Rating
    from msdata.session import DriveSpec

__all__ = ["Ratings", "rate_drive", "unplaced_ratings"]


@dataclass
class Ratings:
    """The ratings of one drive (one row per rating, :func:`msdata.schema.rating_columns`) and the
    findings about them."""

    table: pd.DataFrame
    findings: list[Finding] = field(default_factory=list)


def _role_of(drive: DriveSpec, pid: str) -> str:
    return "driver" if pid == drive.driver else "passenger"


def _times(
    drive: DriveSpec, rows: tuple[Rating, ...], epoch_ns: int | None, t0: float, out: Ratings
) -> list[float]:
    """Vehicle-timeline time of each rating (NaN where a clock time cannot be placed)."""
    spec = drive.ratings
    assert spec is not None
    if spec.time == "time_s":
        return [float(r.time_s) for r in rows]  # type: ignore[arg-type]
    start_ns = None if epoch_ns is None else epoch_ns + round(t0 * 1e9)
    if start_ns is None or start_ns < WALL_CLOCK_MIN_NS:
        msg = describe(
            "ratings given as clock times, but the vehicle IMU has no wall clock",
            file=spec.path,
            field="clock_time",
            expected="a vehicle IMU whose times are UTC (e.g. Xsens UTC, ROS time)",
            found="a device clock" if start_ns is not None else "no vehicle IMU",
            fix="give the ratings as time_s on the vehicle timeline",
        )
        out.findings.append(Code.RATING_CLOCK_UNUSABLE.finding(msg, len(rows), source=str(spec.path)))
        return [math.nan] * len(rows)
    return [(int(r.clock_ns) - int(epoch_ns)) * 1e-9 for r in rows]  # type: ignore[arg-type]


def _phase(tau: float, start: float, end: float, rest_s: float, t0: float, t1: float, half: float) -> str:
    if not math.isfinite(tau):
        return "outside"
    if math.isfinite(start) and start - half <= tau <= end + half:
        return "motion"
    if math.isfinite(end) and end < tau <= end + rest_s:
        return "rest"
    if t0 - half <= tau < start:
        return "before"
    if not math.isfinite(start) and t0 - half <= tau <= t1 + half:
        return "motion"  # inside the recording, but no model for this role: predictions stay NaN
    return "outside"


def _report(out: Ratings, drive: DriveSpec, rows: list[dict[str, Any]], options: DriveOptions) -> None:
    spec = drive.ratings
    assert spec is not None
    checks: tuple[tuple[str, Code, str], ...] = (
        ("outside", Code.RATING_OUTSIDE_RECORDING, "outside the recording and its rest"),
        ("before", Code.RATING_BEFORE_MODEL_START, "before the model's start (no prediction)"),
    )
    for phase, code, what in checks:
        for role in drive.roles:
            bad = [r for r in rows if r["phase"] == phase and r["role"] == role]
            if not bad:
                continue
            lines = ", ".join(str(r["line"]) for r in bad[:10]) + (", ..." if len(bad) > 10 else "")
            found = ", ".join(f"{r['time_s']:.6g}" for r in bad[:10])
            lo, hi = bad[0]["_range"]
            msg = describe(
                f"{len(bad)} rating{'s' if len(bad) > 1 else ''} of the {role} {what}, "
                f"line{'s' if len(bad) > 1 else ''} {lines}",
                file=spec.path,
                field=spec.time,
                expected=f"times in [{lo:.6g}, {hi:.6g}] s on the vehicle timeline (the model from its first "
                f"still sample, then {options.msi_rest_s:g} s of rest)",
                found=f"{found} s",
                fix=None if phase == "before" else "check the time column and its time base",
            )
            out.findings.append(code.finding(msg, len(bad), source=str(spec.path), drive=drive.id, role=role))


def rate_drive(
    session: str,
    drive: DriveSpec,
    grid_t: np.ndarray,
    model: DriveModel,
    epoch_ns: int | None,
    options: DriveOptions,
) -> Ratings:
    """The drive's ratings table (empty when it has none) with the predicted MISC of every MISC set.

    Parameters
    ----------
    session
        Session name (the ``session`` column).
    drive
        The drive (its ``ratings``).
    grid_t
        The drive's common grid, s on the vehicle timeline (the recording).
    model
        Stage 7's result: the MISC exposures and the model's start per role.
    epoch_ns
        The vehicle IMU's epoch (ns on its clock), to place clock times; ``None`` when it could not be
        read.
    options
        ``misc_params`` and ``msi_rest_s``.
    """
    import pandas as pd

    cols = rating_columns(options.misc_params)
    out = Ratings(pd.DataFrame([], columns=cols))
    if drive.ratings is None:
        return out
    spec = drive.ratings
    t0, t1 = (float(grid_t[0]), float(grid_t[-1])) if len(grid_t) else (math.nan, math.nan)
    half = 0.5 / options.rate_hz
    times = _times(drive, spec.rows, epoch_ns, t0, out)
    rows = [
        _rating_row(session, drive, r, tau, model, options, (t0, t1, half))
        for r, tau in zip(spec.rows, times, strict=True)
    ]
    _report(out, drive, rows, options)
    table = pd.DataFrame([{k: v for k, v in r.items() if k != "_range"} for r in rows], columns=cols)
    out.table = table.astype({"line": "int64"})
    return out


def _rating_row(
    session: str,
    drive: DriveSpec,
    r: Rating,
    tau: float,
    model: DriveModel,
    options: DriveOptions,
    grid: tuple[float, float, float],
) -> dict[str, Any]:
    """The table row of rating ``r`` at ``tau`` (s, vehicle timeline), with its phase and the predicted
    MISC of every MISC set; ``grid``: the grid's first and last time and half its step, s. Its
    ``_range`` (the times a rating may take, for the findings) is not a column."""
    t0, t1, half = grid
    role = _role_of(drive, r.participant)
    start = model.starts.get(role, math.nan)
    vals = model.drive_values.get(role, {})
    end = float(vals.get("end_s", math.nan))
    phase = _phase(tau, start, end, options.msi_rest_s, t0, t1, half)
    row: dict[str, Any] = {
        "session": session,
        "drive": drive.id,
        "condition": drive.condition,
        "role": role,
        "participant": r.participant,
        "line": r.line,
        "time_s": tau,
        "clock_time": r.clock_time,
        T_DRIVE_S: tau - start,
        "phase": phase,
        MISC_RATING: r.misc,
        "note": r.note,
        "_range": (t0 if not math.isfinite(start) else start, max(t1, end + options.msi_rest_s)),
    }
    for p in options.misc_params:
        e = model.misc.get((role, p))
        ok = e is not None and phase in ("motion", "rest")
        row[msi_column("misc_at_rating", p)] = float(e.at([tau - start])[0]) if ok else math.nan  # type: ignore[union-attr]
    return row


def unplaced_ratings(session: str, drive: DriveSpec, options: DriveOptions) -> pd.DataFrame:
    """The ratings table of a drive that could not be analysed: the ratings as given, phase ``""`` and no
    time or prediction (the drive's critical findings say why)."""
    import pandas as pd

    cols = rating_columns(options.misc_params)
    if drive.ratings is None:
        return pd.DataFrame([], columns=cols)
    rows = [
        {
            "session": session,
            "drive": drive.id,
            "condition": drive.condition,
            "role": _role_of(drive, r.participant),
            "participant": r.participant,
            "line": r.line,
            "time_s": r.time_s if r.time_s is not None else math.nan,
            "clock_time": r.clock_time,
            T_DRIVE_S: math.nan,
            "phase": "",
            MISC_RATING: r.misc,
            "note": r.note,
        }
        for r in drive.ratings.rows
    ]
    return pd.DataFrame(rows, columns=cols).astype({"line": "int64"})
