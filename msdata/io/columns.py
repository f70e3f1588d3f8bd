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

This module holds the options, the sniffing, the map's resolution, the plan (which columns each stream
needs) and the quantities; the table's layout and reading are in :mod:`msdata.io._columns_layout`, the
time columns in :mod:`msdata.io._columns_time`, the writer :func:`write_columns_csv` in
:mod:`msdata.io._columns_write` (re-exported here).
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata._arrays import finite_rows
from msdata.errors import Finding, FormatError, ParameterError, describe
from msdata.findings import Code
from msdata.io._columns_layout import Layout, Lookup, file_layout, read_table, where_row
from msdata.io._columns_time import TIME_ZONE_FIX, stream_times
from msdata.io._columns_write import write_columns_csv
from msdata.io._common import (
    ACC_UNITS,
    ANGLE_UNITS,
    GYR_UNITS,
    HEAD_BYTES,
    cut_last_row,
    decode_text,
    mask_angles,
    not_text_error,
    read_head,
    sanitize_name,
    truncated_row_finding,
    unit_factor,
)
from msdata.io.columnmap import (
    PRESETS,
    ColumnMap,
    QuantitySpec,
    StreamSpec,
    TimeSpec,
    apply_flat_options,
    detect_preset,
    map_error,
    parse_column_map,
    sidecar_path,
)
from msdata.io.registry import register

if TYPE_CHECKING:
    import pandas as pd

    from msdata.stream import Stream

__all__ = [
    "PRESETS",
    "READER",
    "STREAM_OPTIONS",
    "TIME_ZONE_FIX",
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
    layout = file_layout(path, text, cm, complete=len(head) < HEAD_BYTES)
    plan, needed = _plan(path, cm, layout, log)
    df = read_table(path, layout=layout, cm=cm, needed=needed)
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


def _plan(path: Path, cm: ColumnMap, layout: Layout, log: list[str]) -> tuple[list[_Planned], dict[str, str]]:
    """The streams of the map that the file holds (optional ones without their columns are skipped,
    logged) and the columns to read, each ``"num"`` or ``"str"`` (integer ns and date-times)."""
    look = Lookup(layout.columns)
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
    path: Path, spec: StreamSpec, look: Lookup, layout: Layout, log: list[str]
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


def _choose_source(path: Path, spec: StreamSpec, look: Lookup) -> tuple[StreamSpec, list[Finding]]:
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
    spec: StreamSpec, look: Lookup, resolved: dict[str, list[str]], missing: list[str], log: list[str]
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
    look: Lookup,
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
    spec: StreamSpec, look: Lookup, columns: list[str], resolved: Mapping[str, list[str]], missing: list[str]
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


def _missing_error(path: Path, spec: StreamSpec, missing: list[str], layout: Layout) -> FormatError:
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
    layout: Layout,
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
    t_s, epoch_ns, clock = stream_times(
        path,
        df,
        spec=spec,
        resolved=resolved,
        log=log,
        sname=sname,
        findings=findings,
        row_at=lambda i: where_row(path, cm, layout.header_index, i),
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
    ok = finite_rows(ang)
    if ok.any():
        q[ok] = Rotation.from_euler(order, ang[ok]).as_quat()
    return q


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
