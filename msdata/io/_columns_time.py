"""The time columns of a column-map CSV (:mod:`msdata.io.columns`) as integer ns.

Numbers in ``s | ms | us | ns`` (integer ns and µs read as text, kept exact), date-times (the map's
``format`` or ISO 8601, naive ones in the map's ``timezone`` or in UTC with a ``time_zone_assumed``
warning), a fine elapsed-time column anchored to a coarse clock, or the row index at ``rate_hz``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from msdata.errors import Finding, FormatError, describe
from msdata.findings import Code
from msdata.io._common import TIME_UNITS
from msdata.io.columnmap import StreamSpec, TimeSpec, map_error

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["TIME_ZONE_FIX", "stream_times"]

FloatArray = NDArray[np.float64]


def stream_times(
    path: Path,
    df: pd.DataFrame,
    *,
    spec: StreamSpec,
    resolved: Mapping[str, list[str]],
    log: list[str],
    sname: str,
    findings: list[Finding],
    row_at: Callable[[int], str] = lambda i: f"in data row {i + 1}",
) -> tuple[FloatArray, int, str]:
    """(t_s relative to the epoch, epoch_ns, clock name); findings about the time columns are appended;
    ``row_at(i)`` says where data row ``i`` is in the file."""
    n = len(df)
    if spec.time is None:
        if not spec.rate_hz:
            raise FormatError(
                describe(
                    f"stream {sname!r} has no time column and no rate",
                    file=path,
                    field="time",
                    expected="a time column in the map, or rate_hz",
                    found="neither",
                    fix="add time = {column = ..., unit = ...} or rate_hz = ... to the column map",
                )
            )
        log.append(f"no time column: times from the row index at {spec.rate_hz:g} Hz")
        return np.arange(n, dtype=np.float64) / spec.rate_hz, 0, "row index"
    col = resolved["time"][0]
    ts = spec.time
    ns, valid = _time_ns(path, df[col], col, ts.unit, ts, sname, log, row_at, findings)
    clock = f"{col} (UTC)" if ts.unit == "datetime" else col
    log.append(f"times from {col!r} ({ts.unit})")
    fine = resolved.get("time_fine")
    if fine:
        f_ns, f_valid = _time_ns(path, df[fine[0]], fine[0], ts.fine_unit, ts, sname, log, row_at)
        ns, valid = _combine_coarse_fine(
            ns, valid, f_ns, f_valid, path=path, coarse=col, fine=fine[0], log=log, findings=findings
        )
        clock = f"{clock} + {fine[0]}"
    if not valid.any():
        raise FormatError(
            describe(
                "time column is empty", file=path, field=col, expected="time values", found="no valid value"
            )
        )
    epoch = int(ns[valid][0])
    t = np.where(valid, (ns - epoch).astype(np.float64) / 1e9, np.nan)
    return t, epoch, clock


def _combine_coarse_fine(
    c_ns: NDArray[np.int64],
    c_ok: NDArray[np.bool_],
    f_ns: NDArray[np.int64],
    f_ok: NDArray[np.bool_],
    *,
    path: Path,
    coarse: str,
    fine: str,
    log: list[str],
    findings: list[Finding],
) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """Fine elapsed times anchored to a coarse clock (e.g. a date-time with 1 s resolution).

    A clock written with a coarse resolution r (≥ 0.1 s, or one value over the whole stream)
    truncates: coarse = floor_r(true), so coarse − fine lies in (offset − r, offset] for the true
    offset = true − fine; the largest coarse − fine is therefore the offset to within the smallest
    fraction of r seen (with many samples, a fraction of one sample interval). A finer coarse clock
    (r < 0.1 s, e.g. a logging time in ms) differs from the fine one by its latency and jitter: the
    median of coarse − fine is used. Times = fine + the offset. When coarse − fine spreads by more
    than r + 0.1 s (the fine clock jumps or drifts against the coarse one), a
    ``time_columns_disagree`` warning is added to ``findings``.
    """
    ok = c_ok & f_ok
    if not ok.any():
        raise FormatError(
            describe(
                "no row has both time columns",
                file=path,
                field=f"{coarse}, {fine}",
                expected="rows with a coarse and a fine time",
                found="none",
            )
        )
    d = c_ns[ok] - f_ns[ok]
    steps = np.diff(np.unique(c_ns[ok]))
    res = int(steps.min()) if steps.size else 0
    truncating = res == 0 or res >= 100_000_000  # one distinct coarse value: coarser than the stream
    # the median relative to one difference: float64 cannot hold ns since 1970 exactly (256 ns steps)
    offset = int(d.max()) if truncating else int(d[0]) + round(float(np.median(d - d[0])))
    spread = int(d.max() - d.min())
    if spread > res + 100_000_000:
        findings.append(
            Code.TIME_COLUMNS_DISAGREE.finding(
                f"{coarse!r} − {fine!r} varies by {spread / 1e9:.3g} s, more than the coarse resolution "
                f"{res / 1e9:.3g} s: the fine clock jumps or drifts against the coarse one; the times "
                "follow the fine column with one offset",
                source=str(path),
            )
        )
    how = "max (coarse − fine), a truncating clock" if truncating else "median (coarse − fine)"
    log.append(
        f"times: {fine!r} anchored to {coarse!r} (resolution {res / 1e9:.3g} s): offset = {how}, spread "
        f"{spread / 1e9:.3g} s"
    )
    return f_ns + offset, ok


def _time_ns(
    path: Path,
    raw: pd.Series,
    col: str,
    unit: str,
    ts: TimeSpec,
    sname: str,
    log: list[str],
    row_at: Callable[[int], str] = lambda i: f"in data row {i + 1}",
    findings: list[Finding] | None = None,
) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """Integer ns (UTC for date-times) of one time column, and which rows have a time (date-time
    findings are appended to ``findings``)."""
    import pandas as pd

    if unit == "datetime":
        return _datetime_ns(path, raw, col, ts, sname, log, row_at, findings)
    if unit in ("ns", "us"):
        num = pd.Series(pd.to_numeric(raw, errors="coerce"))
        valid = np.asarray(num.notna().to_numpy(), dtype=bool)
        bad = (~valid) & np.asarray(raw.notna().to_numpy(), dtype=bool)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise FormatError(
                describe(
                    "non-numeric time",
                    file=path,
                    field=col,
                    expected=f"numbers in {unit}",
                    found=f"{raw.iloc[i]!r} {row_at(i)}",
                )
            )
        mult = 1 if unit == "ns" else 1000
        if pd.api.types.is_integer_dtype(num.dtype):
            return num.to_numpy(dtype=np.int64) * mult, valid
        v = num.to_numpy(dtype=np.float64)
        return np.rint(np.nan_to_num(v) * mult).astype(np.int64), valid
    v = raw.to_numpy(dtype=np.float64)
    f = TIME_UNITS[unit]
    whole = np.floor(np.nan_to_num(v))
    ns = whole.astype(np.int64) * round(f * 1e9) + np.rint((np.nan_to_num(v) - whole) * f * 1e9).astype(
        np.int64
    )
    return ns, np.isfinite(v)


def _datetime_ns(
    path: Path,
    raw: pd.Series,
    col: str,
    ts: TimeSpec,
    sname: str,
    log: list[str],
    row_at: Callable[[int], str] = lambda i: f"in data row {i + 1}",
    findings: list[Finding] | None = None,
) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """Integer ns (UTC) of a date-time column and which rows have one: parsed with the map's ``format``
    (fractional seconds accepted without ``%f``, :func:`_parse_datetimes`), else as ISO 8601; naive
    date-times taken in ``timezone``, or in UTC with a ``time_zone_assumed`` warning when none is given."""
    dt = _parse_datetimes(path, raw, col, ts, row_at)
    if getattr(dt.dt, "tz", None) is None:
        tz = ts.timezone or "UTC"
        try:
            dt = dt.dt.tz_localize(tz)
        except (LookupError, ValueError) as err:  # zoneinfo's ZoneInfoNotFoundError is a KeyError
            raise map_error(
                "unknown time zone",
                str(path),
                f"{sname}.time.timezone",
                "an IANA name such as 'UTC' or 'Europe/Berlin'",
                tz,
            ) from err
        if ts.timezone is None and findings is not None:
            findings.append(_zone_assumed(path, col, sname))
        log.append(f"date-times without a zone taken in {tz}" + ("" if ts.timezone else " (assumed)"))
    ns = dt.dt.tz_convert("UTC").to_numpy(dtype="datetime64[ns]").astype(np.int64)
    return ns, ~dt.isna().to_numpy()


TIME_ZONE_FIX = (
    "set timezone = \"Europe/Berlin\" (the zone the logger's clock ran in) in the column map's time table"
)
"""How to say in which zone naive date-times are (the fix of ``time_zone_assumed``)."""


def _zone_assumed(path: Path, col: str, sname: str) -> Finding:
    """The ``time_zone_assumed`` warning: naive date-times read as UTC because the map names no zone."""
    return Code.TIME_ZONE_ASSUMED.finding(
        f"stream {sname!r}: the date-times of {col!r} carry no time zone and the column map gives none: "
        f'read as UTC; {TIME_ZONE_FIX} (timezone = "UTC" if they are UTC)',
        source=str(path),
    )


def _fraction_formats(fmt: str) -> list[str]:
    """``fmt``, then (without ``%f``) ``fmt`` with fractional seconds after ``%S`` (``.`` or ``,``)."""
    if "%f" in fmt or "%S" not in fmt:
        return [fmt]
    return [fmt, fmt.replace("%S", "%S.%f", 1), fmt.replace("%S", "%S,%f", 1)]


def _parse_datetimes(
    path: Path, raw: pd.Series, col: str, ts: TimeSpec, row_at: Callable[[int], str]
) -> pd.Series:
    """The date-times of a column (``NaT`` where the cell is empty): every non-empty cell must parse
    with the map's ``format`` (or one of :func:`_fraction_formats`), else as ISO 8601; the first cell
    that does not is refused naming the row, the format, the value and the fix."""

    formats = _fraction_formats(ts.format) if ts.format else ["ISO8601"]
    dt = _to_datetime(path, raw, col, ts, formats[0])
    for fmt in formats[1:]:
        todo = dt.isna() & raw.notna()
        if not todo.any():
            break
        dt = dt.where(dt.notna(), _to_datetime(path, raw.where(todo), col, ts, fmt))
    bad = (dt.isna() & raw.notna()).to_numpy()
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise _datetime_error(path, col, ts, f"{raw.iloc[i]!r} {row_at(i)}")
    return dt


def _to_datetime(path: Path, raw: pd.Series, col: str, ts: TimeSpec, fmt: str) -> pd.Series:
    """``pd.to_datetime`` in one format (``NaT`` where it does not parse), naive ones in ns."""
    import pandas as pd

    try:
        got = pd.to_datetime(raw, format=fmt, errors="coerce")
    except (ValueError, TypeError) as err:
        raise _datetime_error(path, col, ts, str(err)) from err
    return got if getattr(got.dt, "tz", None) is not None else got.astype("datetime64[ns]")


def _datetime_error(path: Path, col: str, ts: TimeSpec, found: str) -> FormatError:
    """A date-time cell that does not parse: the column, the format, what was found and the fix."""
    if ts.format:
        expected = f"date-times in format {ts.format!r} (fractional seconds after %S accepted)"
        fix = (
            "correct time.format in the column map to the layout of the values (strptime codes, e.g. "
            "'%d.%m.%Y %H:%M:%S'), or remove it to parse ISO 8601"
        )
    else:
        expected = "date-times in ISO 8601 (e.g. '2018-04-08 10:31:37.370')"
        fix = "give time.format in the column map, e.g. format = '%d.%m.%Y %H:%M:%S'"
    return FormatError(
        describe(
            "cannot parse the date-time column", file=path, field=col, expected=expected, found=found, fix=fix
        )
    )
