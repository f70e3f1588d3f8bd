"""The *column map* of the ``columns`` reader: which columns of a delimited text file hold, for each
stream, the time, the acceleration, the angular velocity and the orientation (quaternion or Euler
angles), in which units, signs and axis orders.

A map is a TOML file (or a dict of the same structure; :func:`parse_column_map`), a built-in preset
(:data:`PRESETS`: ``intersense_ic3``, ``sensorlog``, ``msdata``, recognised from the header line by
:func:`detect_preset`), or flat keyword options over a single-stream map (:func:`apply_flat_options`).
The format is documented with complete examples in ``docs/importers.md``.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from msdata.errors import ParameterError, describe
from msdata.io._common import (
    RESAVE_UTF8,
    TIME_UNITS,
    TomlTooDeepError,
    check_choice,
    check_reference_frame,
    detect_delimiter,
    require_finite_positive,
    toml_loads,
    utf16_text,
)
from msdata.stream import VECTOR_FRAMES

__all__ = [
    "PRESETS",
    "PRESET_ALIASES",
    "ColumnMap",
    "QuantitySpec",
    "StreamSpec",
    "TimeSpec",
    "apply_flat_options",
    "detect_preset",
    "header_line",
    "map_error",
    "parse_column_map",
    "sidecar_path",
    "split_header",
]

FloatArray = NDArray[np.float64]

# ------------------------------------------------------------------------------------------ presets
PRESETS: dict[str, dict[str, Any]] = {
    # InterSense InertiaCube3 through a lab logger: the SDK's ISD_TRACKING_DATA gives Euler[0..2] =
    # yaw, pitch, roll in degrees and TimeStamp in s; AngularVelBodyFrame in rad/s (about x, y, z).
    # Body x forward, y right, z down; navigation frame x north, y east, z down (NED); the Euler
    # sequence is yaw about Z, then pitch about the new Y, then roll about the new X (intrinsic Z-Y-X),
    # so yaw > 0 is clockwise seen from above.
    "intersense_ic3": {
        "stream": [
            {
                "name": "intersense",
                "time": {"column": "TimeStamp", "unit": "s"},
                "euler": {"columns": ["Yaw", "Pitch", "Roll"], "order": "ZYX", "unit": "deg"},
                "gyr": {"columns": ["AngVelX", "AngVelY", "AngVelZ"], "unit": "rad/s", "optional": True},
                "acc": {"columns": ["AccelX", "AccelY", "AccelZ"], "unit": "m/s2", "optional": True},
                "reference_frame": "NED",
                "sensor_axes": "FRD",
            }
        ]
    },
    # SensorLog (iOS) CSV: one row per update, each sensor with its own time column (s since reboot).
    # CoreMotion reports acceleration in g with the opposite sign of specific force (a phone lying
    # face up reads z = -1 g), hence scale = -1. The attitude quaternion's reference frame has z
    # vertical and x arbitrary or north, depending on the app setting: reference_frame "ZUP" (z up,
    # heading arbitrary) holds for every setting.
    "sensorlog": {
        "stream": [
            {
                "name": "accelerometer",
                "optional": True,
                "time": {"column": "accelerometerTimestamp_sinceReboot(s)", "unit": "s"},
                "acc": {
                    "columns": [f"accelerometerAcceleration{a}(G)" for a in "XYZ"],
                    "unit": "g",
                    "scale": -1.0,
                },
            },
            {
                # ω: CoreMotion's device-motion rotation rate (gyro bias removed) where the file has
                # it, else the raw gyro (its bias at rest, ~0.01 rad/s, stays in ω)
                "name": "gyro",
                "optional": True,
                "time": {"column": "motionTimestamp_sinceReboot(s)", "unit": "s"},
                "gyr": {"columns": [f"motionRotationRate{a}(rad/s)" for a in "XYZ"], "unit": "rad/s"},
                "fallback": {
                    "time": {"column": "gyroTimestamp_sinceReboot(s)", "unit": "s"},
                    "gyr": {"columns": [f"gyroRotation{a}(rad/s)" for a in "XYZ"], "unit": "rad/s"},
                    "note": "motionRotationRate is CoreMotion's bias-corrected rotation rate (device "
                    "motion); gyroRotation is the raw gyro, whose bias at rest stays in ω",
                },
            },
            {
                "name": "motion",
                "optional": True,
                "time": {"column": "motionTimestamp_sinceReboot(s)", "unit": "s"},
                "quat": {"columns": [f"motionQuaternion{a}(R)" for a in "XYZW"], "order": "xyzw"},
                "gyr": {
                    "columns": [f"motionRotationRate{a}(rad/s)" for a in "XYZ"],
                    "unit": "rad/s",
                    "optional": True,
                },
                "reference_frame": "ZUP",
            },
        ]
    },
    # msdata's own CSV export (Stream.to_frame()): time_ns is integer ns on the stream's clock.
    "msdata": {
        "stream": [
            {
                "name": "",
                "time": {"column": "time_ns", "unit": "ns"},
                "acc": {"columns": [f"acc_{a}_m_s2" for a in "xyz"], "unit": "m/s2", "optional": True},
                "gyr": {"columns": [f"gyr_{a}_rad_s" for a in "xyz"], "unit": "rad/s", "optional": True},
                "quat": {"columns": [f"quat_{c}" for c in "wxyz"], "order": "wxyz", "optional": True},
                "extras": "*",
            }
        ]
    },
}
PRESET_ALIASES = {"inertiacube3": "intersense_ic3", "intersense": "intersense_ic3", "ic3": "intersense_ic3"}

# header signatures of the presets (all of these columns present)
_SIGNATURES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("msdata", ("t_s", "time_ns")),
    ("sensorlog", ("accelerometerAccelerationX(G)",)),
    ("sensorlog", ("gyroRotationX(rad/s)",)),
    ("sensorlog", ("motionQuaternionX(R)",)),
    ("intersense_ic3", ("TimeStamp", "Yaw", "Pitch", "Roll")),
)


# ------------------------------------------------------------------------------------------ spec types
@dataclass
class TimeSpec:
    """Time column: ``unit`` is ``s``, ``ms``, ``us``, ``ns`` or ``datetime`` (then ``format`` and
    ``timezone`` apply: naive date-times are taken in ``timezone``; ``None``, not given, reads them as
    UTC with a ``time_zone_assumed`` finding). A ``format`` without ``%f`` also accepts fractional
    seconds after ``%S``.

    ``fine`` names a fine elapsed / uptime column (unit s, ms, us or ns) that refines a coarse
    ``column`` (e.g. a date-time with 1 s resolution): the times are the fine column, anchored to the
    coarse clock (:func:`_combine_coarse_fine`)."""

    column: str
    unit: str = "s"
    format: str | None = None
    timezone: str | None = None
    fine: str | None = None
    fine_unit: str = "s"


@dataclass
class QuantitySpec:
    """Columns of one quantity, in axis order (x, y, z) or in the order named by ``order``.

    ``columns`` are the file's column names (``""``: an axis the logger does not record); a name written
    with a leading ``-`` in the map is negated, which ``signs`` records (-1.0 for that column). ``scale``
    is one factor or one per column. For ``acc``/``gyr``, ``order`` (a permutation of ``"xyz"``) names
    the axis each column holds; for ``quat`` the component order; for ``euler`` the SciPy sequence.
    """

    columns: list[str]
    unit: str = ""
    scale: float | tuple[float, ...] = 1.0
    order: str = ""
    optional: bool = False
    signs: tuple[float, ...] = ()

    def factors(self) -> FloatArray:
        """Per column: sign × scale (what the column's values are multiplied by after the unit)."""
        n = len(self.columns)
        sc = np.broadcast_to(np.asarray(self.scale, dtype=np.float64), (n,))
        sg = np.asarray(self.signs, dtype=np.float64) if self.signs else np.ones(n)
        return np.asarray(sc * sg, dtype=np.float64)

    def axis_order(self) -> list[int]:
        """The axis (0 = x, 1 = y, 2 = z) each column holds (``order``, default ``"xyz"``)."""
        return ["xyz".index(a) for a in (self.order or "xyz").lower()]

    def map_columns(self) -> list[str]:
        """The columns as a map writes them (``-name`` for a negated column)."""
        signs = self.signs or (1.0,) * len(self.columns)
        return [("-" + c if sg < 0 and c else c) for c, sg in zip(self.columns, signs, strict=True)]


@dataclass
class StreamSpec:
    """One stream of a column map."""

    name: str
    time: TimeSpec | None = None
    acc: QuantitySpec | None = None
    gyr: QuantitySpec | None = None
    quat: QuantitySpec | None = None
    euler: QuantitySpec | None = None
    reference_frame: str = "unknown"
    sensor_axes: str = "unknown"
    vector_frame: str = "sensor"
    rate_hz: float | None = None
    extras: dict[str, tuple[str, str, float]] | str = field(default_factory=dict)
    optional: bool = False
    clock: str | None = None
    fallback: StreamSpec | None = None
    """The stream read instead when the file lacks this one's time or gyr columns (the map's
    ``fallback`` table: other ``time`` and ``gyr`` over this stream's keys)."""
    note: str = ""
    """Why the first choice is preferred over the fallback (said in the ``rotation_rate_source``
    finding)."""


@dataclass
class ColumnMap:
    """A parsed column map: file layout and one or more streams."""

    streams: list[StreamSpec]
    delimiter: str | None = None
    comment: str | None = None
    skip_rows: int = 0
    source: str = "options"


# ------------------------------------------------------------------------------------------ parsing
def map_error(
    what: str, where: str, fld: str | None = None, expected: str | None = None, found: Any = None
) -> ParameterError:
    """The error for a bad entry of a column map (or of the reader's options): ``found`` is shown as
    its ``repr``."""
    return ParameterError(
        describe(what, file=where, field=fld, expected=expected, found=None if found is None else repr(found))
    )


_STREAM_KEYS = {
    "name",
    "time",
    "acc",
    "gyr",
    "quat",
    "euler",
    "reference_frame",
    "sensor_axes",
    "vector_frame",
    "rate_hz",
    "extras",
    "optional",
    "clock",
    "fallback",
}
_FALLBACK_KEYS = ("time", "gyr", "note")
_TOP_KEYS = {"delimiter", "comment", "skip_rows", "preset", "stream", "format", "streams"}


def _as_columns(v: Any, n: int, where: str, fld: str) -> list[str]:
    if isinstance(v, str):
        v = [v]
    if not isinstance(v, Sequence) or len(v) != n or not all(isinstance(c, str) for c in v):
        raise map_error(f"{fld} needs {n} column names", where, fld, f"a list of {n} column names", v)
    return list(v)


def _scale(raw: Any, n: int, where: str, fld: str) -> float | tuple[float, ...]:
    """``scale``: one number, or one per column (e.g. ``[1, -1, 1]``)."""
    try:
        if isinstance(raw, (list, tuple)):
            vals = tuple(float(v) for v in raw)
            if len(vals) != n or not all(np.isfinite(vals)):
                raise ValueError
            return vals
        v = float(raw)
        if not np.isfinite(v):
            raise ValueError
        return v
    except (TypeError, ValueError):
        raise map_error(
            "invalid scale", where, f"{fld}.scale", f"a number or a list of {n} numbers", raw
        ) from None


def _signed(columns: list[str], q: str, where: str, fld: str) -> tuple[list[str], tuple[float, ...]]:
    """Split ``-name`` (negated) from the names; only acc, gyr and euler columns may be negated."""
    names, signs = [], []
    for c in columns:
        neg = c.startswith("-") and len(c.strip()) > 1
        if neg and q == "quat":
            raise map_error(
                "a quaternion component cannot be negated",
                where,
                fld,
                "plain column names (negating one component is no rotation; use order = ...)",
                c,
            )
        names.append(c[1:].strip() if neg else c)
        signs.append(-1.0 if neg else 1.0)
    return names, tuple(signs)


def _quantity(raw: Any, n: int, where: str, fld: str) -> QuantitySpec:
    if isinstance(raw, (list, tuple, str)):
        raw = {"columns": raw}
    if not isinstance(raw, Mapping):
        raise map_error(
            "invalid quantity entry", where, fld, "a table with columns = [...] (and unit, order)", raw
        )
    keys = ("columns", "unit", "scale", "order", "optional")
    _check_keys(raw, keys, where, f"{fld}.", ", ".join(keys))
    q = fld.rsplit(".", 1)[-1]
    names, signs = _signed(_as_columns(raw.get("columns"), n, where, f"{fld}.columns"), q, where, fld)
    order = str(raw.get("order", ""))
    if q in ("acc", "gyr") and order and sorted(order.lower()) != ["x", "y", "z"]:
        raise map_error(
            "invalid axis order",
            where,
            f"{fld}.order",
            "a permutation of 'xyz' naming the axis each column holds, e.g. 'zyx'",
            order,
        )
    return QuantitySpec(
        columns=names,
        unit=str(raw.get("unit", "")),
        scale=_scale(raw.get("scale", 1.0), n, where, fld),
        order=order,
        optional=bool(raw.get("optional", False)),
        signs=signs,
    )


def _check_keys(
    raw: Mapping[str, Any], allowed: Iterable[str], where: str, prefix: str, expected: str
) -> None:
    """Keys of a map table that are not ``allowed``: an error naming the first (``prefix`` + key)."""
    extra = set(raw) - set(allowed)
    if extra:
        first = sorted(extra)[0]
        raise map_error("unknown keys in the column map", where, f"{prefix}{first}", expected, sorted(extra))


def _stream_spec(raw: Mapping[str, Any], where: str, index: int) -> StreamSpec:
    """One ``[[stream]]`` table: time, quantities, frames, rate, extras, ``optional``, ``clock``."""
    fld = f"stream[{index}]"
    _check_keys(raw, _STREAM_KEYS, where, f"{fld}.", ", ".join(sorted(_STREAM_KEYS)))
    name = str(raw.get("name", f"stream{index}" if index else ""))
    time = _time_spec(raw["time"], where, f"{fld}.time") if raw.get("time") is not None else None
    spec = StreamSpec(name=name, time=time)
    for q, n in (("acc", 3), ("gyr", 3), ("quat", 4), ("euler", 3)):
        if raw.get(q) is not None:
            setattr(spec, q, _quantity(raw[q], n, where, f"{fld}.{q}"))
    if spec.quat is not None and spec.euler is not None:
        raise map_error("both quat and euler given", where, fld, "one orientation source", "quat and euler")
    spec.reference_frame = check_reference_frame(raw.get("reference_frame", "unknown"), where)
    spec.sensor_axes = check_choice(
        raw.get("sensor_axes", "unknown"), ("FLU", "FRD", "unknown"), "sensor_axes", where
    )
    spec.vector_frame = check_choice(raw.get("vector_frame", "sensor"), VECTOR_FRAMES, "vector_frame", where)
    if raw.get("rate_hz") is not None:
        spec.rate_hz = require_finite_positive(raw["rate_hz"], "rate_hz", where)
    spec.extras = _extras_spec(raw.get("extras", {}), where, f"{fld}.extras")
    spec.optional = bool(raw.get("optional", False))
    if raw.get("clock") is not None:
        spec.clock = str(raw["clock"])
    if raw.get("fallback") is not None:
        _fallback_spec(spec, raw, where, index)
    return spec


def _fallback_spec(spec: StreamSpec, raw: Mapping[str, Any], where: str, index: int) -> None:
    """``fallback = { time = ..., gyr = ..., note = "..." }``: the stream read when the file lacks the
    first choice's time or gyr columns (e.g. a phone's raw gyro where its bias-corrected rate is absent)."""
    fld = f"stream[{index}].fallback"
    fb = raw["fallback"]
    if not isinstance(fb, Mapping) or not fb.get("gyr"):
        raise map_error("invalid fallback", where, fld, "a table with gyr (and time, note)", fb)
    _check_keys(fb, _FALLBACK_KEYS, where, f"{fld}.", ", ".join(_FALLBACK_KEYS))
    base = {k: v for k, v in raw.items() if k != "fallback"}
    alt = {**base, **{k: v for k, v in fb.items() if k != "note"}}
    spec.fallback = _stream_spec(alt, where, index)
    spec.note = str(fb.get("note", ""))


def _time_spec(tr: Any, where: str, fld: str) -> TimeSpec:
    """``time = "column"`` or ``{ column, unit, format, timezone, fine }``."""
    if isinstance(tr, str):
        tr = {"column": tr}
    if not isinstance(tr, Mapping) or not isinstance(tr.get("column"), str):
        raise map_error("invalid time entry", where, fld, "a table with column = '...' and unit", tr)
    unit = str(tr.get("unit", "s")).lower()
    if unit not in (*TIME_UNITS, "datetime"):
        raise map_error("unknown time unit", where, f"{fld}.unit", "s / ms / us / ns / datetime", unit)
    keys = ("column", "unit", "format", "timezone", "fine")
    _check_keys(tr, keys, where, f"{fld}.", ", ".join(keys))
    tz = tr.get("timezone")
    time = TimeSpec(str(tr["column"]), unit, tr.get("format"), None if tz is None else str(tz))
    if tr.get("fine") is not None:
        time.fine, time.fine_unit = _fine_time(tr["fine"], where, f"{fld}.fine")
    return time


def _extras_spec(ex: Any, where: str, fld: str) -> dict[str, tuple[str, str, float]] | str:
    """``extras = "*"`` or ``{ key = "column" | { column, unit, scale } }``: key → (column, unit, scale)."""
    if ex == "*":
        return "*"
    if not isinstance(ex, Mapping):
        raise map_error("invalid extras", where, fld, "a table name = {column = ..., unit = ...}", ex)
    out: dict[str, tuple[str, str, float]] = {}
    for k, v0 in ex.items():
        v = {"column": v0} if isinstance(v0, str) else v0
        if not isinstance(v, Mapping) or not isinstance(v.get("column"), str):
            raise map_error(
                "invalid extras entry", where, f"{fld}.{k}", "column = '...' (and unit, scale)", v
            )
        out[str(k)] = (str(v["column"]), str(v.get("unit", "")), float(v.get("scale", 1.0)))
    return out


def _fine_time(raw: Any, where: str, fld: str) -> tuple[str, str]:
    """``fine = "column"`` (seconds) or ``fine = { column = "...", unit = "s" | "ms" | "us" | "ns" }``."""
    if isinstance(raw, str):
        raw = {"column": raw}
    if (
        not isinstance(raw, Mapping)
        or not isinstance(raw.get("column"), str)
        or set(raw) - {"column", "unit"}
    ):
        raise map_error(
            "invalid fine time column", where, fld, "a column name or { column = ..., unit = ... }", raw
        )
    unit = str(raw.get("unit", "s")).lower()
    if unit not in TIME_UNITS:
        raise map_error("unknown time unit", where, f"{fld}.unit", "s / ms / us / ns", unit)
    return str(raw["column"]), unit


def _merge(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _merge(dict(out[k]), v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _preset(name: str, where: str) -> dict[str, Any]:
    key = PRESET_ALIASES.get(name.lower(), name.lower())
    if key not in PRESETS:
        raise map_error("unknown column-map preset", where, "preset", " / ".join(PRESETS), name)
    return copy.deepcopy(PRESETS[key])


def parse_column_map(raw: Mapping[str, Any] | str | Path, where: str = "column map") -> ColumnMap:
    """Parse a column map given as a TOML file path, or a dict of the TOML structure.

    >>> cm = parse_column_map({"stream": [{"name": "head", "time": {"column": "t", "unit": "ms"},
    ...                                    "acc": {"columns": ["ax", "ay", "az"], "unit": "g"}}]})
    >>> cm.streams[0].time.unit, cm.streams[0].acc.unit
    ('ms', 'g')
    """
    source = "options"
    if isinstance(raw, (str, Path)):
        path = Path(raw)
        raw = _load_toml(path)
        where = source = str(path)
    if not isinstance(raw, Mapping):
        raise map_error("invalid column map", where, None, "a TOML table / dict", type(raw).__name__)
    _check_keys(raw, _TOP_KEYS, where, "", ", ".join(sorted(_TOP_KEYS - {"streams", "format"})))
    streams_raw, top = _stream_tables(raw, where)
    specs = [_stream_spec(s, where, i) for i, s in enumerate(streams_raw)]
    if not specs:
        raise map_error(
            "column map defines no stream", where, "stream", "at least one [[stream]] table", "none"
        )
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        raise map_error("stream names repeat in the column map", where, "stream.name", "unique names", names)
    delim = top.get("delimiter")
    if delim is not None and (not isinstance(delim, str) or len(delim.replace("\\t", "\t")) != 1):
        raise map_error(
            "invalid delimiter", where, "delimiter", "one character such as ',' ';' '\\t' ' '", delim
        )
    try:
        skip = int(top.get("skip_rows", 0))
    except (TypeError, ValueError):
        raise map_error("invalid skip_rows", where, "skip_rows", "an integer", top.get("skip_rows")) from None
    return ColumnMap(
        streams=specs,
        delimiter=None if delim is None else delim.replace("\\t", "\t"),
        comment=top.get("comment"),
        skip_rows=skip,
        source=source,
    )


def _load_toml(p: Path) -> Any:
    """A column-map TOML file as a dict (a missing file, text that is not UTF-8 or not TOML refused)."""
    import tomllib

    if not p.is_file():
        raise ParameterError(
            describe("column map file not found", file=p, expected="a TOML file", found="no such file")
        )
    try:
        return toml_loads(p.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError, TomlTooDeepError) as err:
        wide = utf16_text(p.read_bytes()[:4096])
        if wide is not None or isinstance(err, UnicodeDecodeError):
            found = wide or f"bytes that are not UTF-8 ({err})"
            raise ParameterError(
                describe("the column map is not UTF-8 text", file=p, found=found, fix=RESAVE_UTF8)
            ) from err
        raise ParameterError(describe("invalid TOML in the column map", file=p, found=str(err))) from err


def _stream_tables(raw: Mapping[str, Any], where: str) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The ``[[stream]]`` tables (a preset's, overridden by name, or the single one by the single
    given table) and the top-level layout keys (the preset's, overridden by the map's)."""
    streams_raw: list[dict[str, Any]] = []
    top: dict[str, Any] = {}
    if raw.get("preset"):
        pre = _preset(str(raw["preset"]), where)
        streams_raw = list(pre.get("stream", []))
        top = {k: v for k, v in pre.items() if k != "stream"}
    given = raw.get("stream", raw.get("streams", []))
    if isinstance(given, Mapping):
        given = [given]
    if not isinstance(given, list):
        raise map_error("invalid stream list", where, "stream", "[[stream]] tables", given)
    for s in given:
        if not isinstance(s, Mapping):
            raise map_error("invalid stream entry", where, "stream", "a table", s)
        names = [b.get("name") for b in streams_raw]
        if "name" in s and s["name"] in names:
            i = names.index(s["name"])
            streams_raw[i] = _merge(streams_raw[i], s)
        elif len(streams_raw) == 1 and len(given) == 1:
            streams_raw[0] = _merge(streams_raw[0], s)
        else:
            streams_raw.append(dict(s))
    top.update({k: raw[k] for k in ("delimiter", "comment", "skip_rows") if k in raw})
    return streams_raw, top


def sidecar_path(path: Path) -> Path:
    """The sidecar column map of a data file: ``<file>.columns.toml`` beside it."""
    return path.with_name(path.name + ".columns.toml")


def header_line(text: str, comment: str | None, skip_rows: int) -> str | None:
    """The first line after ``skip_rows`` that is neither empty nor a comment (default ``#``)."""
    lines = text.splitlines()[skip_rows:]
    mark = comment or "#"
    for ln in lines:
        if not ln.strip() or ln.lstrip().startswith(mark):
            continue
        return ln
    return None


def split_header(line: str, delimiter: str) -> list[str]:
    """The column names of a header line (quotes and surrounding spaces stripped)."""
    if delimiter == " ":
        return line.split()
    return [c.strip().strip('"') for c in line.split(delimiter)]


def detect_preset(text: str) -> str | None:
    """The preset whose columns the header line of ``text`` holds (:data:`PRESETS`), or ``None``."""
    line = header_line(text, "#", 0)
    if line is None:
        return None
    cols = set(split_header(line, detect_delimiter(line)))
    for name, sig in _SIGNATURES:
        if all(s in cols for s in sig):
            return name
    return None


def apply_flat_options(
    spec: StreamSpec, flat: Mapping[str, Any], where: str, timezone: str | None = None
) -> StreamSpec:
    """The stream ``spec`` with the reader's flat options over it (``time=``, ``acc=``, ``acc_unit=``
    ...: the ``flat`` mapping of option name → value) and ``timezone`` for its date-times."""
    raw: dict[str, Any] = {"name": spec.name}
    if "name" in flat:
        raw["name"] = str(flat["name"])
    base = _stream_to_raw(spec)
    for q, n in (("acc", 3), ("gyr", 3), ("quat", 4), ("euler", 3)):
        if q in flat:
            entry: dict[str, Any] = {"columns": _as_columns(flat[q], n, where, q)}
            if f"{q}_unit" in flat:
                entry["unit"] = flat[f"{q}_unit"]
            if f"{q}_order" in flat:
                entry["order"] = flat[f"{q}_order"]
            base[q] = entry
        else:
            for suffix in ("unit", "order"):
                if f"{q}_{suffix}" in flat and q in base:
                    base[q][suffix] = flat[f"{q}_{suffix}"]
        if q in ("quat", "euler") and q in flat:
            base.pop("euler" if q == "quat" else "quat", None)
    if "time" in flat:
        base["time"] = {"column": flat["time"]}
    if "time" in base and base["time"] is not None:
        for k, key in (("time_unit", "unit"), ("time_format", "format")):
            if k in flat:
                base["time"][key] = flat[k]
        if "time_fine" in flat:
            base["time"]["fine"] = {"column": flat["time_fine"], "unit": flat.get("time_fine_unit", "s")}
        if timezone:
            base["time"]["timezone"] = timezone
    for k in ("reference_frame", "sensor_axes", "vector_frame", "rate_hz", "extras"):
        if k in flat:
            base[k] = flat[k]
    base["name"] = raw["name"]
    if any(k in flat for k in ("time", "gyr")):
        base.pop("fallback", None)  # the options name the columns: no other choice
    return _stream_spec(base, where, 0)


def _stream_to_raw(spec: StreamSpec) -> dict[str, Any]:
    out: dict[str, Any] = {
        "name": spec.name,
        "reference_frame": spec.reference_frame,
        "sensor_axes": spec.sensor_axes,
        "vector_frame": spec.vector_frame,
    }
    if spec.time:
        out["time"] = {"column": spec.time.column, "unit": spec.time.unit}
        if spec.time.timezone is not None:
            out["time"]["timezone"] = spec.time.timezone
        if spec.time.format:
            out["time"]["format"] = spec.time.format
        if spec.time.fine:
            out["time"]["fine"] = {"column": spec.time.fine, "unit": spec.time.fine_unit}
    for q in ("acc", "gyr", "quat", "euler"):
        qs: QuantitySpec | None = getattr(spec, q)
        if qs is not None:
            out[q] = {
                "columns": qs.map_columns(),
                "unit": qs.unit,
                "scale": list(qs.scale) if isinstance(qs.scale, tuple) else qs.scale,
                "order": qs.order,
                "optional": qs.optional,
            }
    if spec.rate_hz:
        out["rate_hz"] = spec.rate_hz
    if spec.extras == "*":
        out["extras"] = "*"
    elif isinstance(spec.extras, dict):
        out["extras"] = {k: {"column": c, "unit": u, "scale": sc} for k, (c, u, sc) in spec.extras.items()}
    out["optional"] = spec.optional
    if spec.clock:
        out["clock"] = spec.clock
    if spec.fallback is not None:
        alt = _stream_to_raw(spec.fallback)
        out["fallback"] = {k: alt[k] for k in ("time", "gyr") if k in alt} | {"note": spec.note}
    return out
