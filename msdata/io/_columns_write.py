"""The writer of column-map CSVs, :func:`write_columns_csv` (the inverse of :mod:`msdata.io.columns`).

Units, signs, axis orders and scales of the map are applied in reverse (SI → g, deg/s, deg ...),
Euler angles computed from the quaternions, times written in the map's unit or as date-times.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata._arrays import finite_rows
from msdata.errors import ParameterError, describe
from msdata.fileio import atomic_path
from msdata.io._common import (
    ACC_UNITS,
    ANGLE_UNITS,
    GYR_UNITS,
    TIME_UNITS,
    PathLike,
    absolute_ns,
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
    parse_column_map,
)

if TYPE_CHECKING:
    from msdata.stream import Stream

__all__ = ["write_columns_csv"]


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

        ok = finite_rows(qx)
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
