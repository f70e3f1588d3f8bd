"""Reader (and writer) for generic IMU CSV files described by a *column map*.

A column map (:mod:`msdata.io.columnmap`) says, for each stream of the file, which columns hold the
time, the acceleration, the angular velocity and the orientation (quaternion or Euler angles), in which
units and order. It comes from

1. the ``columns=`` option: a TOML file path, or a dict of the same structure;
2. else a sidecar ``<file>.columns.toml`` beside the data file;
3. else a built-in preset recognised from the header line (:data:`PRESETS`: ``intersense_ic3``,
   ``sensorlog``, ``msdata``) or named by ``preset=``;

and flat keyword options (``time=``, ``acc=``, ``acc_unit=``, ...) override a single-stream map.
The format is documented with complete examples in ``docs/importers.md``.

Units are converted to SI: acceleration ``m/s2 | g | mg`` (g = 9.80665 m/s²), angular velocity
``rad/s | deg/s``, angles ``rad | deg``, time ``s | ms | us | ns | datetime``.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata.errors import Finding, FormatError, ParameterError, describe
from msdata.fileio import atomic_path
from msdata.findings import Code
from msdata.io._common import (
    ACC_UNITS,
    ANGLE_UNITS,
    GYR_UNITS,
    HEAD_BYTES,
    TIME_UNITS,
    PathLike,
    absolute_ns,
    cut_last_row,
    data_line,
    decode_text,
    detect_delimiter,
    mask_angles,
    not_text_error,
    read_csv_checked,
    read_head,
    sanitize_name,
    truncated_row_finding,
    unit_factor,
    write_table,
)
from msdata.io.columnmap import (
    PRESET_ALIASES,
    PRESETS,
    ColumnMap,
    QuantitySpec,
    StreamSpec,
    TimeSpec,
    apply_flat_options,
    detect_preset,
    header_line,
    map_error,
    parse_column_map,
    sidecar_path,
    split_header,
)
from msdata.io.registry import register

if TYPE_CHECKING:
    import pandas as pd

    from msdata.stream import Stream

__all__ = [
    "PRESETS",
    "READER",
    "STREAM_OPTIONS",
    "ColumnMap",
    "ColumnsOptions",
    "QuantitySpec",
    "StreamSpec",
    "TimeSpec",
    "parse_column_map",
    "read",
    "sidecar_path",
    "sniff",
    "write_columns_csv",
]

FloatArray = NDArray[np.float64]


# ------------------------------------------------------------------------------------------ options
def _flat() -> Any:
    """A stream option that doubles as a flat single-stream option (``time=``, ``acc=`` ...)."""
    return field(default=None, metadata={"flat": True})


@dataclass(frozen=True)
class ColumnsOptions:
    """Options of the ``columns`` reader: the column map and the file layout, then flat stream options
    that override a single-stream map (the keys of a ``[[stream]]`` table, see ``docs/importers.md``)."""

    columns: str | Path | Mapping[str, Any] | None = None
    """The column map: a TOML file, or a dict of the same structure (default the sidecar
    ``<file>.columns.toml``, else a preset recognised from the header)."""
    preset: str | None = None
    """Start from a built-in map (:data:`PRESETS`, e.g. ``"intersense_ic3"``)."""
    delimiter: str | None = None
    """Column delimiter (default the map's, else detected from the header line)."""
    comment: str | None = None
    """Comment marker: lines starting with it are skipped (default ``#`` before the header)."""
    skip_rows: int | None = None
    """Lines to skip before looking for the header."""
    timezone: str | None = None
    """IANA time zone of naive date-times (over the flat options, or of every stream whose map gives
    none); without it naive date-times are read as UTC with a ``time_zone_assumed`` warning."""
    name: str | None = _flat()
    """Stream name (default the file stem)."""
    time: str | None = _flat()
    """Time column."""
    time_unit: str | None = _flat()
    """``"s"``, ``"ms"``, ``"us"``, ``"ns"`` or ``"datetime"``."""
    time_format: str | None = _flat()
    """``strptime`` format of date-times (default ISO 8601)."""
    time_fine: str | None = _flat()
    """A fine elapsed-time column refining a coarse time column."""
    time_fine_unit: str | None = _flat()
    """Unit of ``time_fine`` (default ``"s"``)."""
    acc: str | Sequence[str] | None = _flat()
    """Acceleration columns x, y, z (``-name`` negated, ``""`` an axis not recorded)."""
    acc_unit: str | None = _flat()
    """``"m/s2"``, ``"g"`` or ``"mg"``."""
    acc_order: str | None = _flat()
    """The axis each acceleration column holds, a permutation of ``"xyz"``."""
    gyr: str | Sequence[str] | None = _flat()
    """Angular-velocity columns x, y, z (as for ``acc``)."""
    gyr_unit: str | None = _flat()
    """``"rad/s"`` or ``"deg/s"``."""
    gyr_order: str | None = _flat()
    """The axis each angular-velocity column holds."""
    quat: str | Sequence[str] | None = _flat()
    """Quaternion columns (``reference_from_sensor``)."""
    quat_order: str | None = _flat()
    """Their component order, e.g. ``"wxyz"`` or ``"xyzw"``."""
    euler: str | Sequence[str] | None = _flat()
    """Euler-angle columns, in the order of the sequence ``euler_order``."""
    euler_order: str | None = _flat()
    """SciPy sequence, e.g. ``"ZYX"`` (yaw, pitch, roll, intrinsic)."""
    euler_unit: str | None = _flat()
    """``"deg"`` or ``"rad"``."""
    reference_frame: str | None = _flat()
    """Earth frame of the orientation (``"ENU"``, ``"NWU"``, ``"NED"``, ``"ZUP"``, ``"unknown"``)."""
    sensor_axes: str | None = _flat()
    """``"FLU"``, ``"FRD"`` or ``"unknown"``."""
    vector_frame: str | None = _flat()
    """``"sensor"`` or ``"earth"``: the axes of acc and gyr."""
    rate_hz: float | None = _flat()
    """Nominal rate, Hz (required without a time column)."""
    extras: Mapping[str, Any] | str | None = _flat()
    """Further channels: ``{key: column}`` or ``{key: {column, unit, scale}}``."""
    allow_unsorted: bool = False
    """Sort samples whose times go backwards (a finding) instead of raising."""


STREAM_OPTIONS = tuple(f.name for f in dataclasses.fields(ColumnsOptions) if f.metadata.get("flat"))
"""The flat stream options (the fields of :class:`ColumnsOptions` marked as such)."""

_QUANTITY_OPTIONS = ("time", "acc", "gyr", "quat", "euler")


def sniff(path: Path, head: bytes, options: Mapping[str, Any]) -> bool:
    """A text file with a column map: from options, a sidecar, or a recognised preset header."""
    if path.is_dir() or decode_text(head) is None:
        return False
    if any(k in options for k in ("columns", "preset", *_QUANTITY_OPTIONS)):
        return True
    if sidecar_path(path).is_file():
        return True
    return detect_preset(decode_text(head) or "") is not None


# ------------------------------------------------------------------------------------------ the map
def _flat_options(options: ColumnsOptions) -> dict[str, Any]:
    """The flat stream options given (not ``None``), by name."""
    return {k: getattr(options, k) for k in STREAM_OPTIONS if getattr(options, k) is not None}


def _resolve_map(path: Path, text: str, options: ColumnsOptions) -> tuple[ColumnMap, list[str]]:
    """The column map the file is read with (options, sidecar or preset, then the flat options and
    the layout options over it) and the log lines saying where it came from."""
    cm, log = _base_map(path, text, options)
    flat = _flat_options(options)
    if flat:
        if len(cm.streams) != 1:
            raise ParameterError(
                describe(
                    "flat column options need a single-stream map",
                    file=path,
                    field=", ".join(flat),
                    expected="one stream",
                    found=f"{len(cm.streams)} streams ({', '.join(s.name for s in cm.streams)})",
                    fix="put the settings in a TOML column map with [[stream]] tables",
                )
            )
        cm.streams[0] = apply_flat_options(cm.streams[0], flat, str(path), options.timezone)
        log.append("column options: " + ", ".join(sorted(flat)))
    elif options.timezone is not None:
        for spec in cm.streams:
            if spec.time is not None and spec.time.timezone is None:
                spec.time.timezone = options.timezone
    if options.delimiter is not None:
        cm.delimiter = options.delimiter
    if options.comment is not None:
        cm.comment = options.comment
    if options.skip_rows is not None:
        cm.skip_rows = int(options.skip_rows)
    return cm, log


def _base_map(path: Path, text: str, options: ColumnsOptions) -> tuple[ColumnMap, list[str]]:
    """The map from ``columns=``, else the sidecar (unless ``preset=``), else the preset named or
    recognised, else an empty single-stream map for flat options; no map at all is refused."""
    where, columns, preset = str(path), options.columns, options.preset
    if columns is not None:
        cm = parse_column_map(columns, where if isinstance(columns, Mapping) else str(columns))
        return cm, [f"column map from {cm.source}"]
    if sidecar_path(path).is_file() and preset is None:
        return parse_column_map(sidecar_path(path)), [f"column map from sidecar {sidecar_path(path).name}"]
    name = preset or detect_preset(text)
    if name is not None:
        return parse_column_map({"preset": name}, where), [f"column map from preset {name!r}"]
    if any(getattr(options, k) is not None for k in _QUANTITY_OPTIONS):
        return ColumnMap(streams=[StreamSpec(name="")]), []
    raise ParameterError(
        describe(
            "no column map for this CSV",
            file=path,
            expected="columns='map.toml', a sidecar "
            + repr(sidecar_path(path).name)
            + ", preset=, or time=/acc=/gyr= options",
            found="none of them and no known header (presets: " + ", ".join(PRESETS) + ")",
        )
    )


class _Lookup:
    """Column-name lookup: exact (after stripping), else a unique case-insensitive match."""

    def __init__(self, columns: list[str]) -> None:
        self.columns = columns
        self.exact = {c.strip(): c for c in columns}
        low: dict[str, list[str]] = {}
        for c in columns:
            low.setdefault(c.strip().lower(), []).append(c)
        self.low = low

    def get(self, name: str) -> str | None:
        if name.strip() in self.exact:
            return self.exact[name.strip()]
        cands = self.low.get(name.strip().lower(), [])
        return cands[0] if len(cands) == 1 else None


def _check_row_lengths(
    path: Path, text: str, *, header_index: int, ncols: int, delim: str, complete: bool
) -> None:
    """Compare the cell count of the first data lines with the header (the head bytes only).

    Space-delimited lines with another count mean collapsed empty cells (refused); longer lines with a
    real delimiter mean shifted cells (refused; pandas would drop them silently with ``usecols``).
    """
    lines = text.splitlines()[header_index + 1 : header_index + 500]
    if not complete and lines:
        lines = lines[:-1]  # the last line of the head bytes may be cut
    for i, ln in enumerate(lines):
        if not ln.strip():
            continue
        line_no = header_index + 2 + i
        if delim == " ":
            if len(ln.split()) != ncols:
                raise FormatError(
                    describe(
                        "space-delimited file with empty cells",
                        file=path,
                        field="delimiter",
                        expected=f"{ncols} values on every line, like the header",
                        found=f"{len(ln.split())} values on line {line_no} (empty cells collapse when the "
                        "delimiter is a space, so values cannot be assigned to their columns)",
                        fix="write the file with a comma, semicolon or tab delimiter, or fill the empty "
                        "cells with NaN",
                    )
                )
            continue
        cells = ln.split(delim)
        if len(cells) > ncols and any(c.strip() for c in cells[ncols:]):
            raise FormatError(
                describe(
                    "rows do not match the header",
                    file=path,
                    expected=f"{ncols} cells per row separated by {delim!r}, like the header",
                    found=f"{len(cells)} cells on line {line_no}",
                    fix="check the delimiter (option delimiter=) and repair merged rows",
                )
            )


def _first_long_row(
    path: Path, *, header_index: int, ncols: int, delim: str, comment: str | None
) -> tuple[int, int] | None:
    """(1-based line, cells) of the first data line of the whole file with non-empty cells beyond the
    header's ``ncols``, or ``None``. pandas drops such cells silently when it reads only some columns, so
    every line is checked (delimiters counted with NumPy; only the longer lines are split)."""
    if len(delim) != 1 or ord(delim) > 127:
        return None
    data = path.read_bytes()
    b = np.frombuffer(data, dtype=np.uint8)
    ends = np.append(np.flatnonzero(b == 10), b.size)
    per_line = np.diff(np.concatenate([[0], np.searchsorted(np.flatnonzero(b == ord(delim)), ends)]))
    for k in np.flatnonzero(per_line > ncols - 1):
        if k <= header_index:
            continue
        start = 0 if k == 0 else int(ends[k - 1]) + 1
        cells = data[start : int(ends[k])].decode("utf-8", errors="replace").rstrip("\r").split(delim)
        if comment and cells[0].lstrip().startswith(comment):
            continue
        if any(c.strip() for c in cells[ncols:]):
            return int(k) + 1, len(cells)
    return None


def read(path: Path, options: ColumnsOptions) -> list[Stream]:
    """Read a CSV through its column map; one stream per ``[[stream]]`` of the map.

    The steps: the column map (options, sidecar or preset), the layout (header line, delimiter, rows
    as long as the header), the plan (which columns each stream needs), the table, then each stream's
    times, quantities and extras. See :mod:`msdata.io.columns` and ``docs/importers.md``.

    Parameters
    ----------
    path
        The text file.
    options
        :class:`ColumnsOptions`; ``allow_unsorted=True`` sorts samples whose times go backwards
        (reported as a finding).
    """
    head = read_head(path)
    text = decode_text(head)
    if text is None:
        raise not_text_error(path, head, "a delimited text (CSV) file")
    cm, log = _resolve_map(path, text, options)
    layout = _layout(path, text, cm, complete=len(head) < HEAD_BYTES)
    plan, needed = _plan(path, cm, layout, log)
    df = _read_csv(path, layout=layout, cm=cm, needed=needed)
    if len(df) == 0:
        raise FormatError(
            describe(
                "header only: no data rows",
                file=path,
                expected="at least one data row",
                found="only the header",
            )
        )
    cut = cut_last_row(path, layout.delimiter, len(layout.columns))
    if cut is not None and len(df) > 1:
        df = df.iloc[:-1].reset_index(drop=True)
    multi = len(plan) > 1
    streams = [
        _stream(path, df, p, layout, cm, log, multi=multi, allow_unsorted=bool(options.allow_unsorted))
        for p in plan
    ]
    if cut is None:
        return streams
    return [s.replace(findings=(truncated_row_finding(path, cut), *s.findings)) for s in streams]


# ------------------------------------------------------------------------------------------ layout
@dataclass(frozen=True)
class _Layout:
    """Where the table is: the header's columns, its delimiter and its line (0-based)."""

    columns: list[str]
    delimiter: str
    header_index: int

    def listing(self) -> str:
        """The header's columns for error messages (the first 40)."""
        if len(self.columns) > 40:
            return ", ".join(repr(c) for c in self.columns[:40]) + f", ... ({len(self.columns)} columns)"
        return ", ".join(repr(c) for c in self.columns)


def _layout(path: Path, text: str, cm: ColumnMap, *, complete: bool) -> _Layout:
    """The header line (after ``skip_rows``, empty and comment lines), the delimiter (the map's or
    detected) and the check that no row is longer than the header."""
    header = header_line(text, cm.comment, cm.skip_rows)
    if header is None:
        raise FormatError(
            describe(
                "no header line",
                file=path,
                expected="a line of column names",
                found="only empty or comment lines",
            )
        )
    delim = cm.delimiter or detect_delimiter(header)
    columns = split_header(header, delim)
    lines = text.splitlines()
    header_index = cm.skip_rows + next(i for i, ln in enumerate(lines[cm.skip_rows :]) if ln == header)
    ncols = len(columns)
    _check_row_lengths(path, text, header_index=header_index, ncols=ncols, delim=delim, complete=complete)
    if delim != " ":
        long_row = _first_long_row(
            path, header_index=header_index, ncols=ncols, delim=delim, comment=cm.comment
        )
        if long_row is not None:
            raise FormatError(
                describe(
                    "rows do not match the header",
                    file=path,
                    expected=f"{ncols} cells per row separated by {delim!r}, like the header",
                    found=f"{long_row[1]} cells on line {long_row[0]}",
                    fix="check the delimiter (option delimiter=) and repair merged rows",
                )
            )
    return _Layout(columns, delim, header_index)


# ------------------------------------------------------------------------------------------ plan
@dataclass
class _Planned:
    """One stream to read: its spec, the file columns of each of its quantities (``"time"``,
    ``"time_fine"``, ``"acc"`` ..., ``""`` for an axis not recorded) and its extras
    (key → (file column, unit, scale))."""

    spec: StreamSpec
    resolved: dict[str, list[str]]
    extras: dict[str, tuple[str, str, float]] = field(default_factory=dict)
    findings: list[Finding] = field(default_factory=list)


def _plan(
    path: Path, cm: ColumnMap, layout: _Layout, log: list[str]
) -> tuple[list[_Planned], dict[str, str]]:
    """The streams of the map that the file holds (optional ones without their columns are skipped,
    logged) and the columns to read, each ``"num"`` or ``"str"`` (integer ns and date-times)."""
    look = _Lookup(layout.columns)
    plan: list[_Planned] = []
    needed: dict[str, str] = {}
    for spec in cm.streams:
        planned = _plan_stream(path, spec, look, layout, log)
        if planned is None:
            continue
        plan.append(planned)
        planned.spec.extras = planned.extras
        _add_needed(planned, needed)
    if not plan:
        raise FormatError(
            describe(
                "no stream of the column map matches this file",
                file=path,
                expected="the columns of at least one stream",
                found="the columns " + layout.listing(),
            )
        )
    return plan, needed


def _plan_stream(
    path: Path, spec: StreamSpec, look: _Lookup, layout: _Layout, log: list[str]
) -> _Planned | None:
    """The file columns of one stream, or ``None`` for an optional stream the file does not hold;
    columns missing for a stream that is not optional are refused."""
    resolved: dict[str, list[str]] = {}
    missing: list[str] = []
    spec, chosen = _choose_source(path, spec, look)
    if not _resolve_time(spec, look, resolved, missing, log):
        return None
    _resolve_quantities(str(path), spec, look, resolved, missing, log)
    extras = _resolve_extras(spec, look, layout.columns, resolved, missing)
    if missing:
        raise _missing_error(path, spec, missing, layout)
    if not any(k in resolved for k in ("acc", "gyr", "quat", "euler")) and not extras:
        if spec.optional:
            return None
        raise FormatError(
            describe(
                f"stream {spec.name or path.stem!r} has no data columns",
                file=path,
                expected="acc, gyr, quat, euler or extras columns in the map that exist in the file",
                found="the columns " + layout.listing(),
            )
        )
    return _Planned(spec, resolved, extras, chosen)


def _choose_source(path: Path, spec: StreamSpec, look: _Lookup) -> tuple[StreamSpec, list[Finding]]:
    """A stream with a ``fallback`` (the SensorLog preset's ``gyro``: the bias-corrected rotation rate,
    else the raw gyro): the first choice when the file has its time and gyr columns, else the fallback,
    with the ``rotation_rate_source`` info finding saying which (and the map's ``note`` why)."""
    alt = spec.fallback
    if alt is None or spec.gyr is None or alt.gyr is None:
        return spec, []

    def cols(s: StreamSpec) -> str:
        names = ", ".join(repr(c) for c in (s.gyr.columns if s.gyr else []))
        return names + (f" (time {s.time.column!r})" if s.time else "")

    wanted = [*(c for c in spec.gyr.columns if c), *([spec.time.column] if spec.time else [])]
    first = all(look.get(c) is not None for c in wanted)
    name = spec.name or path.stem
    if first:
        msg = f"stream {name!r}: gyr from {cols(spec)}; the fallback {cols(alt)} is not used"
    else:
        msg = f"stream {name!r}: gyr from the fallback {cols(alt)}: the file has no {cols(spec)}"
    msg += f" ({spec.note})" if spec.note else ""
    chosen = spec if first else alt
    out = dataclasses.replace(chosen, fallback=None, note="")
    return out, [Code.ROTATION_RATE_SOURCE.finding(msg, source=str(path))]


def _resolve_time(
    spec: StreamSpec, look: _Lookup, resolved: dict[str, list[str]], missing: list[str], log: list[str]
) -> bool:
    """The time (and fine time) columns; ``False`` when an optional stream's time column is absent."""
    if spec.time is None:
        return True
    c = look.get(spec.time.column)
    if c is None:
        if spec.optional:
            log.append(f"stream {spec.name!r}: time column {spec.time.column!r} absent, stream skipped")
            return False
        missing.append(spec.time.column)
    else:
        resolved["time"] = [c]
    if spec.time.fine is not None:
        cf = look.get(spec.time.fine)
        if cf is None:
            missing.append(spec.time.fine)
        else:
            resolved["time_fine"] = [cf]
    return True


def _resolve_quantities(
    where: str,
    spec: StreamSpec,
    look: _Lookup,
    resolved: dict[str, list[str]],
    missing: list[str],
    log: list[str],
) -> None:
    """The columns of acc, gyr, quat and euler (an empty acc/gyr name: an axis not recorded)."""
    for q in ("acc", "gyr", "quat", "euler"):
        qs: QuantitySpec | None = getattr(spec, q)
        if qs is None:
            continue
        blank_ok = q in ("acc", "gyr")
        found_cols = [("" if (blank_ok and c == "") else look.get(c)) for c in qs.columns]
        ok_cols = [c for c in found_cols if c is not None]
        if ok_cols and not any(ok_cols):
            raise map_error(
                "every axis is blank",
                where,
                f"{spec.name}.{q}.columns",
                "at least one column name",
                qs.columns,
            )
        if len(ok_cols) == len(found_cols):
            resolved[q] = ok_cols
        elif qs.optional and not ok_cols:
            log.append(f"stream {spec.name!r}: {q} columns absent (optional)")
        else:
            missing += [c for c, r in zip(qs.columns, found_cols, strict=True) if r is None]


def _resolve_extras(
    spec: StreamSpec, look: _Lookup, columns: list[str], resolved: Mapping[str, list[str]], missing: list[str]
) -> dict[str, tuple[str, str, float]]:
    """The extras' file columns (``extras = "*"``: every column no quantity uses, but ``t_s``)."""
    extras: dict[str, tuple[str, str, float]] = {}
    if spec.extras == "*":
        used = {c for v in resolved.values() if v for c in v} | {"t_s"}
        extras = {c: (c, "", 1.0) for c in columns if c not in used}
    elif isinstance(spec.extras, dict):
        extras = dict(spec.extras)
    for k, (c, u, sc) in list(extras.items()):
        rc = look.get(c)
        if rc is None:
            missing.append(c)
        else:
            extras[k] = (rc, u, sc)
    return extras


def _missing_error(path: Path, spec: StreamSpec, missing: list[str], layout: _Layout) -> FormatError:
    one = len(layout.columns) == 1
    return FormatError(
        describe(
            f"columns missing for stream {spec.name or path.stem!r}",
            file=path,
            field=", ".join(missing),
            expected="the columns named in the column map",
            found=(
                "a single column "
                + repr(layout.columns[0][:80])
                + f": is the delimiter {layout.delimiter!r} right?"
            )
            if one
            else "the columns " + layout.listing(),
            fix="correct the column names in the map (they must match the header exactly, "
            "case aside) or pass delimiter=",
        )
    )


def _add_needed(planned: _Planned, needed: dict[str, str]) -> None:
    """Record the columns a stream reads: as text (``"str"``) for date-times and integer ns or µs (kept
    exact), else as numbers (``"num"``); a column read as text by any stream stays text."""
    ts = planned.spec.time
    for k, cols in planned.resolved.items():
        kind = "num"
        if k == "time" and ts is not None and ts.unit in ("datetime", "ns", "us"):
            kind = "str"
        if k == "time_fine" and ts is not None and ts.fine_unit in ("ns", "us"):
            kind = "str"
        for c in cols:
            if c:
                needed[c] = "str" if needed.get(c) == "str" or kind == "str" else "num"
    for c, _u, _s in planned.extras.values():
        needed.setdefault(c, "num")


# ------------------------------------------------------------------------------------------ streams
def _stream(
    path: Path,
    df: pd.DataFrame,
    planned: _Planned,
    layout: _Layout,
    cm: ColumnMap,
    log0: list[str],
    *,
    multi: bool,
    allow_unsorted: bool,
) -> Stream:
    """One stream of the table: times, then acc, gyr and orientation, then extras; with several
    streams in the file, the rows without this stream's time belong to the others."""
    from msdata.stream import build_stream

    spec, resolved = planned.spec, planned.resolved
    log = [*log0, f"columns: delimiter {layout.delimiter!r}, {len(layout.columns)} columns, {len(df)} rows"]
    findings: list[Finding] = list(planned.findings)
    sname = spec.name or path.stem
    t_s, epoch_ns, clock = _times(
        path,
        df,
        spec=spec,
        resolved=resolved,
        log=log,
        sname=sname,
        findings=findings,
        row_at=lambda i: _where_row(path, cm, layout.header_index, i),
    )
    rows = _own_rows(t_s, spec, log) if multi else None
    arrays = _quantities(path, df, spec, resolved, sname, findings, log)
    extras, units = _extra_columns(df, planned.extras)
    if rows is not None and not rows.all():
        t_s = t_s[rows]
        arrays = {k: (None if v is None else v[rows]) for k, v in arrays.items()}
        extras = {k: v[rows] for k, v in extras.items()}
    return build_stream(
        name=sname,
        t_s=t_s,
        epoch_ns=epoch_ns,
        acc=arrays["acc"],
        gyr=arrays["gyr"],
        quat=arrays["quat"],
        quat_order="xyzw",
        allow_unsorted=allow_unsorted,
        findings=findings,
        log=log,
        extras=extras,
        extras_units=units,
        source=str(path),
        format="columns",
        device=sname,
        clock=spec.clock or clock,
        nominal_rate_hz=spec.rate_hz,
        reference_frame=spec.reference_frame,
        sensor_axes=spec.sensor_axes,
        vector_frame=spec.vector_frame,
    )


def _own_rows(t_s: FloatArray, spec: StreamSpec, log: list[str]) -> NDArray[np.bool_] | None:
    """The rows with this stream's time (``None`` for a stream timed by its row index)."""
    if spec.time is None:
        return None
    rows = np.isfinite(t_s)
    if not rows.all():
        log.append(f"{int((~rows).sum())} rows without a {spec.time.column!r} value belong to other streams")
    return rows


def _quantities(
    path: Path,
    df: pd.DataFrame,
    spec: StreamSpec,
    resolved: Mapping[str, list[str]],
    sname: str,
    findings: list[Finding],
    log: list[str],
) -> dict[str, FloatArray | None]:
    """acc and gyr in SI (signs, scales, axis order), and the orientation as quaternions (x, y, z, w)
    from quaternion or Euler columns."""
    where = str(path)
    arrays: dict[str, FloatArray | None] = {"acc": None, "gyr": None, "quat": None}
    for q, table, default in (("acc", ACC_UNITS, "m/s2"), ("gyr", GYR_UNITS, "rad/s")):
        qs: QuantitySpec | None = getattr(spec, q)
        if qs is not None and resolved.get(q):
            unit = qs.unit or default
            factor = unit_factor(unit, table, q, where, field=f"{sname}.{q}.unit")
            arrays[q] = _axes_block(df, resolved[q], qs, factor, path)
            log.append(f"{q} from {_describe_columns(resolved[q], qs)} in {unit}")
    if spec.quat is not None and resolved.get("quat"):
        arrays["quat"] = _quat_columns(df, resolved["quat"], spec.quat, where, sname, path)
        log.append(
            f"orientation from quaternion columns {', '.join(resolved['quat'])} "
            f"(order {(spec.quat.order or 'wxyz').lower()})"
        )
    if spec.euler is not None and resolved.get("euler"):
        arrays["quat"] = _euler_to_quat(df, resolved["euler"], spec.euler, path, sname, findings)
        log.append(
            f"orientation from Euler angles {', '.join(resolved['euler'])} "
            f"({spec.euler.unit or 'deg'}, sequence {spec.euler.order or 'ZYX'})"
        )
    return arrays


def _quat_columns(
    df: pd.DataFrame, cols: list[str], qs: QuantitySpec, where: str, sname: str, path: Path
) -> FloatArray:
    """Quaternion columns in the map's component order, as (x, y, z, w)."""
    order = (qs.order or "wxyz").lower()
    if sorted(order) != sorted("wxyz"):
        raise map_error(
            "invalid quaternion order",
            where,
            f"{sname}.quat.order",
            "a permutation of 'wxyz' such as 'wxyz' or 'xyzw'",
            qs.order,
        )
    qv = _num_block(df, cols, path)
    return qv[:, [order.index(c) for c in "xyzw"]]


def _extra_columns(
    df: pd.DataFrame, extras_spec: Mapping[str, tuple[str, str, float]]
) -> tuple[dict[str, FloatArray], dict[str, str]]:
    """The extras (each column times its scale) and their units (``m/s`` → ``m_s``)."""
    extras: dict[str, FloatArray] = {}
    units: dict[str, str] = {}
    for k, (c, u, s) in extras_spec.items():
        key = sanitize_name(k)
        extras[key] = df[c].to_numpy(dtype=np.float64) * s
        units[key] = u.replace("/", "_").replace("^", "").replace(" ", "")
    return extras, units


def _read_csv(path: Path, *, layout: _Layout, cm: ColumnMap, needed: Mapping[str, str]) -> pd.DataFrame:
    """The needed columns of the table (numbers as float64, text columns as str); a non-numeric cell in
    a numeric column is refused with its line."""
    import pandas as pd

    delim, header_index, columns = layout.delimiter, layout.header_index, layout.columns

    dtype: dict[str, Any] = {c: (str if k == "str" else np.float64) for c, k in needed.items()}
    kw: dict[str, Any] = {
        "sep": r"\s+" if delim == " " else delim,
        "skiprows": header_index,
        "header": 0,
        "engine": "c",
        "index_col": False,
        "usecols": list(needed),
        "na_values": ["NaN", "nan", "NA", "N/A", ""],
        "keep_default_na": False,
        "comment": cm.comment if cm.comment and len(cm.comment) == 1 else None,
        "skipinitialspace": True,
    }

    df, as_text = read_csv_checked(
        path,
        kw,
        dtype,
        empty="no header line",
        expected=f"{len(columns)} cells per row separated by {delim!r}",
        fix="check the delimiter (option delimiter=) and repair truncated or merged rows",
    )
    if not as_text:
        return df
    text_df = df
    for c, kind in needed.items():
        if kind != "num":
            continue
        num = pd.to_numeric(text_df[c], errors="coerce")
        bad = num.isna() & text_df[c].notna()
        if bad.any():
            i = int(np.flatnonzero(bad.to_numpy())[0])
            raise FormatError(
                describe(
                    "non-numeric value in a numeric column",
                    file=path,
                    field=c,
                    expected="numbers (empty or NaN for missing)",
                    found=f"{text_df[c].iloc[i]!r} {_where_row(path, cm, header_index, i)}",
                    fix="check the delimiter and the decimal separator",
                )
            )
        text_df[c] = num.astype(np.float64)
    return text_df


def _where_row(path: Path, cm: ColumnMap, header_index: int, row: int) -> str:
    """``"on line L (data row r)"`` for data row ``row`` (0-based) of the table."""
    comment = cm.comment if cm.comment and len(cm.comment) == 1 else None
    line = data_line(path, header_index + 1, row, comment)
    return f"on line {line} (data row {row + 1})" if line else f"in data row {row + 1}"


def _num_block(df: pd.DataFrame, cols: list[str], path: Path) -> FloatArray:
    """The columns as an (n, len(cols)) float64 array; a blank name is an axis not recorded (NaN)."""
    if all(cols):
        return np.ascontiguousarray(df[cols].to_numpy(dtype=np.float64))
    out = np.full((len(df), len(cols)), np.nan)
    for j, c in enumerate(cols):
        if c:
            out[:, j] = df[c].to_numpy(dtype=np.float64)
    return out


def _axes_block(
    df: pd.DataFrame, cols: list[str], qs: QuantitySpec, unit_si: float, path: Path
) -> FloatArray:
    """acc/gyr columns in SI, each multiplied by its sign and scale and put on the axis ``order`` names
    (a blank column's axis stays NaN)."""
    raw = _num_block(df, cols, path) * (unit_si * qs.factors())
    out = np.full_like(raw, np.nan)
    out[:, qs.axis_order()] = raw
    return out


def _describe_columns(cols: list[str], qs: QuantitySpec) -> str:
    """``'ax' → x, −'ay' → y, (not recorded) → z`` plus the scale, for the stream log."""
    parts = []
    for c, axis, f in zip(cols, qs.axis_order(), qs.factors(), strict=True):
        src = "(not recorded: NaN)" if not c else (f"{c!r}" if f == 1 else f"{f:g} × {c!r}")
        parts.append(f"{src} → {'xyz'[axis]}")
    return ", ".join(parts)


def _times(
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


def _euler_to_quat(
    df: pd.DataFrame, cols: list[str], qs: QuantitySpec, path: Path, sname: str, findings: list[Finding]
) -> FloatArray:
    from scipy.spatial.transform import Rotation

    order = qs.order or "ZYX"
    if not re.fullmatch(r"[XYZ]{3}|[xyz]{3}", order):
        raise map_error(
            "invalid Euler sequence",
            str(path),
            f"{sname}.euler.order",
            "three axes, upper case = intrinsic (e.g. 'ZYX' = yaw, pitch, roll), lower case = extrinsic",
            order,
        )
    f = unit_factor(qs.unit or "deg", ANGLE_UNITS, "euler", str(path), field=f"{sname}.euler.unit")
    ang = _num_block(df, cols, path) * (f * qs.factors())
    found = mask_angles(ang, f"the Euler angles {', '.join(cols)}", str(path), degrees=False)
    if found is not None:
        findings.append(found)
    q = np.full((len(df), 4), np.nan)
    ok = np.isfinite(ang).all(axis=1)
    if ok.any():
        q[ok] = Rotation.from_euler(order, ang[ok]).as_quat()
    return q


# ------------------------------------------------------------------------------------------ writer
def _resolve_streams(
    streams: Stream | Sequence[Stream] | Mapping[str, Stream], specs: Sequence[Any]
) -> list[tuple[Any, Stream]]:
    from msdata.stream import Stream

    if isinstance(streams, Stream):
        streams = [streams]
    pairs: list[tuple[Any, Stream]] = []
    if isinstance(streams, Mapping):
        for spec in specs:
            if spec.name in streams:
                pairs.append((spec, streams[spec.name]))
            elif not spec.optional:
                raise ParameterError(
                    describe(
                        "no stream for a column-map stream",
                        field=spec.name,
                        expected="a stream under every non-optional name of the map",
                        found="streams " + ", ".join(repr(k) for k in streams),
                    )
                )
        return pairs
    seq = list(streams)
    if len(seq) > len(specs):
        raise ParameterError(
            describe(
                "more streams than the column map describes",
                field="streams",
                expected=f"at most {len(specs)}",
                found=str(len(seq)),
            )
        )
    return list(zip(specs[: len(seq)], seq, strict=True))


def write_columns_csv(
    path: PathLike,
    streams: Stream | Sequence[Stream] | Mapping[str, Stream],
    column_map: Any,
    *,
    delimiter: str | None = None,
    decimals: int | None = 9,
) -> Path:
    """Write streams as a delimited text file laid out by a column map (the reader's inverse).

    Parameters
    ----------
    path
        Output file (written atomically).
    streams
        One stream, a list (matched to the map's streams in order) or a mapping ``{map stream name: stream}``.
        Streams of different lengths share rows from the top; shorter ones leave empty cells.
    column_map
        A TOML path, a dict of the TOML structure, a :class:`~msdata.io.columnmap.ColumnMap`, or a preset
        name (``"intersense_ic3"``, ``"sensorlog"``, ``"msdata"``). Units, signs (``-name``), axis orders
        and scales of the map are applied in reverse (SI → g, deg/s, deg ...); blank columns are not
        written; Euler angles are computed from ``quat``; a ``time.fine`` column gets the time since the
        stream's first sample (a date-time ``format`` without ``%f`` truncates, as loggers do).
    delimiter
        Override the map's delimiter (default ``","``).
    decimals
        Round values to this many decimals (``None``: full precision).
    """
    cm = _writer_map(column_map)
    pairs = _resolve_streams(streams, cm.streams)
    if not pairs:
        raise ParameterError(
            describe("nothing to write", field="streams", expected="at least one stream", found="none")
        )
    table = _OutTable(max(s.n_samples for _, s in pairs), decimals)
    for spec0, s in pairs:
        spec = spec0.fallback or spec0  # SensorLog's gyro: the raw gyro; motion writes the corrected rate
        _put_time(table, spec, s)
        _put_vectors(table, spec, s)
        _put_orientation(table, spec, s)
        _put_extras(table, spec, s)
    if not table.cols:
        raise ParameterError(
            describe("the column map selects no column", field="column_map", expected="columns", found="none")
        )
    out = Path(path)
    with atomic_path(out) as tmp, tmp.open("wb") as fh:
        write_table(fh, table.cols, delimiter or cm.delimiter or ",", "")
    return out


def _writer_map(column_map: Any) -> ColumnMap:
    """The map to write by: a :class:`ColumnMap`, a preset name (when no file has that name), a TOML
    path or a dict."""
    if isinstance(column_map, ColumnMap):
        return column_map
    if (
        isinstance(column_map, str)
        and column_map.lower() in (*PRESETS, *PRESET_ALIASES)
        and not Path(column_map).is_file()
    ):
        return parse_column_map({"preset": column_map})
    return parse_column_map(column_map)


class _OutTable:
    """The columns being written: each padded to the longest stream (NaN, or empty text), rounded."""

    def __init__(self, nrows: int, decimals: int | None) -> None:
        self.nrows = nrows
        self.decimals = decimals
        self.cols: dict[str, Any] = {}

    def pad(self, a: NDArray[Any]) -> NDArray[Any]:
        """``a`` padded to :attr:`nrows` rows (integers become floats, so that NaN can pad them)."""
        if a.shape[0] == self.nrows:
            return a
        if a.dtype.kind in "iu":
            a = a.astype(np.float64)
        out = np.full((self.nrows, *a.shape[1:]), np.nan, dtype=a.dtype if a.dtype.kind == "f" else object)
        out[: a.shape[0]] = a
        return out

    def put(self, column: str, values: NDArray[Any]) -> None:
        """A numeric column, rounded to the table's decimals and padded."""
        self.cols[column] = self.pad(values if self.decimals is None else np.round(values, self.decimals))


def _put_time(table: _OutTable, spec: StreamSpec, s: Stream) -> None:
    """The time column in the map's unit (date-times as text) and a fine elapsed column."""
    if spec.time is None:
        return
    ns = absolute_ns(s)
    ts = spec.time
    if ts.unit == "datetime":
        vals: Any = table.pad(np.asarray(_datetime_text(ns, ts), dtype=object))
        table.cols[ts.column] = [None if (isinstance(v, float) and np.isnan(v)) else v for v in vals]
    elif ts.unit == "ns":
        table.cols[ts.column] = (
            table.pad(ns) if s.n_samples == table.nrows else table.pad(ns.astype(np.float64))
        )
    else:
        f = TIME_UNITS[ts.unit]
        # exact integer part and rounded fraction, so large epochs keep their precision
        table.cols[ts.column] = table.pad(np.round(ns.astype(np.float64) * (1e-9 / f), 9))
    if ts.fine:
        # a fine elapsed clock: time since the stream's first sample, in its unit
        fine = (ns - ns[0]).astype(np.float64) * (1e-9 / TIME_UNITS[ts.fine_unit])
        table.cols[ts.fine] = table.pad(np.round(fine, 9))


def _datetime_text(ns: NDArray[np.int64], ts: TimeSpec) -> Any:
    """Date-time strings of absolute ns in the map's time zone and format (default ISO 8601 with µs)."""
    import pandas as pd

    dt = pd.to_datetime(ns, unit="ns", utc=True).tz_convert(ts.timezone or "UTC")
    if ts.format:
        return dt.strftime(ts.format)
    return dt.tz_localize(None).strftime("%Y-%m-%dT%H:%M:%S.%f")


def _missing(spec: StreamSpec, q: str, expected: str, what: str) -> ParameterError:
    return ParameterError(
        describe(
            f"stream has no {what} for the map", field=f"{spec.name}.{q}", expected=expected, found="None"
        )
    )


def _put_vectors(table: _OutTable, spec: StreamSpec, s: Stream) -> None:
    """acc and gyr in the map's units, signs, scales and axis order (blank columns not written)."""
    for q, units, default, arr in (("acc", ACC_UNITS, "m/s2", s.acc), ("gyr", GYR_UNITS, "rad/s", s.gyr)):
        qs: QuantitySpec | None = getattr(spec, q)
        if qs is None:
            continue
        if arr is None:
            if qs.optional:
                continue
            raise _missing(spec, q, q, q)
        f = unit_factor(qs.unit or default, units, q, field=f"{spec.name}.{q}.unit") * qs.factors()
        for i, (c, axis) in enumerate(zip(qs.columns, qs.axis_order(), strict=True)):
            if c:  # a blank column is an axis the logger does not record
                table.put(c, np.asarray(arr[:, axis]) / f[i])


def _put_orientation(table: _OutTable, spec: StreamSpec, s: Stream) -> None:
    """Quaternion columns in the map's component order, or Euler angles of the map's sequence."""
    for q in ("quat", "euler"):
        qs: QuantitySpec | None = getattr(spec, q)
        if qs is not None and s.quat is None and not qs.optional:
            raise _missing(spec, q, "quat", "orientation")
    if s.quat is None:
        return
    qx = np.asarray(s.quat)
    if spec.quat is not None:
        order = (spec.quat.order or "wxyz").lower()
        for c, comp in zip(spec.quat.columns, order, strict=True):
            table.put(c, qx[:, "xyzw".index(comp)])
    if spec.euler is not None:
        from scipy.spatial.transform import Rotation

        ok = np.isfinite(qx).all(axis=1)
        ang = np.full((s.n_samples, 3), np.nan)
        if ok.any():
            ang[ok] = Rotation.from_quat(qx[ok]).as_euler(spec.euler.order or "ZYX")
        unit = spec.euler.unit or "deg"
        f = unit_factor(unit, ANGLE_UNITS, "euler", field=f"{spec.name}.euler.unit") * spec.euler.factors()
        for i, c in enumerate(spec.euler.columns):
            table.put(c, ang[:, i] / f[i])


def _put_extras(table: _OutTable, spec: StreamSpec, s: Stream) -> None:
    """The map's extras (divided by their scale), or every extra as ``<key>_<unit>`` for ``"*"``."""
    if isinstance(spec.extras, dict):
        for key, (c, _u, sc) in spec.extras.items():
            if key in s.extras:
                table.put(c, np.asarray(s.extras[key]) / sc)
    elif spec.extras == "*":
        for key, v in s.extras.items():
            unit = s.extras_units.get(key)
            table.cols[f"{key}_{unit}" if unit and not key.endswith(unit) else key] = table.pad(np.asarray(v))


READER = register(
    "columns",
    "generic IMU CSV with a column map (columns=map.toml, a <file>.columns.toml sidecar or a preset)",
    options=ColumnsOptions,
    sniff=sniff,
    read=read,
    write=write_columns_csv,
    suffixes=(".csv", ".txt", ".tsv"),
    aliases=("csv", "column", "intersense"),
)
