"""Reader for generic IMU CSV files described by a *column map*.

A column map says, for each stream of the file, which columns hold the time, the acceleration, the
angular velocity and the orientation (quaternion or Euler angles), in which units and order. It comes
from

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

import copy
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata.errors import Finding, FormatError, ParameterError, describe
from msdata.io._common import (
    ACC_UNITS,
    ANGLE_UNITS,
    COLUMN_STREAM_OPTIONS,
    GYR_UNITS,
    HEAD_BYTES,
    RESAVE_UTF8,
    TIME_UNITS,
    check_choice,
    data_line,
    decode_text,
    detect_delimiter,
    mask_angles,
    not_text_error,
    read_csv_checked,
    read_head,
    require_finite_positive,
    sanitize_name,
    utf16_text,
)
from msdata.stream import REFERENCE_FRAMES, VECTOR_FRAMES

if TYPE_CHECKING:
    import pandas as pd

    from msdata.stream import Stream

__all__ = [
    "PRESETS",
    "ColumnMap",
    "QuantitySpec",
    "StreamSpec",
    "TimeSpec",
    "parse_column_map",
    "read",
    "sidecar_path",
    "sniff",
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
                "name": "gyro",
                "optional": True,
                "time": {"column": "gyroTimestamp_sinceReboot(s)", "unit": "s"},
                "gyr": {"columns": [f"gyroRotation{a}(rad/s)" for a in "XYZ"], "unit": "rad/s"},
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
    ``timezone`` apply: naive date-times are taken in ``timezone``, default UTC).

    ``fine`` names a fine elapsed / uptime column (unit s, ms, us or ns) that refines a coarse
    ``column`` (e.g. a date-time with 1 s resolution): the times are the fine column, anchored to the
    coarse clock (:func:`_combine_coarse_fine`)."""

    column: str
    unit: str = "s"
    format: str | None = None
    timezone: str = "UTC"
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


@dataclass
class ColumnMap:
    """A parsed column map: file layout and one or more streams."""

    streams: list[StreamSpec]
    delimiter: str | None = None
    comment: str | None = None
    skip_rows: int = 0
    source: str = "options"


# ------------------------------------------------------------------------------------------ parsing
def _err(
    what: str, where: str, fld: str | None = None, expected: str | None = None, found: Any = None
) -> ParameterError:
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
}
_TOP_KEYS = {"delimiter", "comment", "skip_rows", "preset", "stream", "format", "streams"}


def _as_columns(v: Any, n: int, where: str, fld: str) -> list[str]:
    if isinstance(v, str):
        v = [v]
    if not isinstance(v, Sequence) or len(v) != n or not all(isinstance(c, str) for c in v):
        raise _err(f"{fld} needs {n} column names", where, fld, f"a list of {n} column names", v)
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
        raise _err(
            "invalid scale", where, f"{fld}.scale", f"a number or a list of {n} numbers", raw
        ) from None


def _signed(columns: list[str], q: str, where: str, fld: str) -> tuple[list[str], tuple[float, ...]]:
    """Split ``-name`` (negated) from the names; only acc, gyr and euler columns may be negated."""
    names, signs = [], []
    for c in columns:
        neg = c.startswith("-") and len(c.strip()) > 1
        if neg and q == "quat":
            raise _err(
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
        raise _err(
            "invalid quantity entry", where, fld, "a table with columns = [...] (and unit, order)", raw
        )
    extra = set(raw) - {"columns", "unit", "scale", "order", "optional"}
    if extra:
        raise _err(
            "unknown keys in the column map",
            where,
            f"{fld}.{sorted(extra)[0]}",
            "columns, unit, scale, order, optional",
            sorted(extra),
        )
    q = fld.rsplit(".", 1)[-1]
    names, signs = _signed(_as_columns(raw.get("columns"), n, where, f"{fld}.columns"), q, where, fld)
    order = str(raw.get("order", ""))
    if q in ("acc", "gyr") and order and sorted(order.lower()) != ["x", "y", "z"]:
        raise _err(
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


def _stream_spec(raw: Mapping[str, Any], where: str, index: int) -> StreamSpec:
    extra = set(raw) - _STREAM_KEYS
    if extra:
        raise _err(
            "unknown keys in the column map",
            where,
            f"stream[{index}].{sorted(extra)[0]}",
            ", ".join(sorted(_STREAM_KEYS)),
            sorted(extra),
        )
    name = str(raw.get("name", f"stream{index}" if index else ""))
    time = None
    if "time" in raw and raw["time"] is not None:
        tr = raw["time"]
        if isinstance(tr, str):
            tr = {"column": tr}
        if not isinstance(tr, Mapping) or not isinstance(tr.get("column"), str):
            raise _err(
                "invalid time entry",
                where,
                f"stream[{index}].time",
                "a table with column = '...' and unit",
                tr,
            )
        unit = str(tr.get("unit", "s")).lower()
        if unit not in (*TIME_UNITS, "datetime"):
            raise _err(
                "unknown time unit", where, f"stream[{index}].time.unit", "s / ms / us / ns / datetime", unit
            )
        extra = set(tr) - {"column", "unit", "format", "timezone", "fine"}
        if extra:
            raise _err(
                "unknown keys in the column map",
                where,
                f"stream[{index}].time.{sorted(extra)[0]}",
                "column, unit, format, timezone, fine",
                sorted(extra),
            )
        time = TimeSpec(str(tr["column"]), unit, tr.get("format"), str(tr.get("timezone", "UTC")))
        if tr.get("fine") is not None:
            time.fine, time.fine_unit = _fine_time(tr["fine"], where, f"stream[{index}].time.fine")
    spec = StreamSpec(name=name, time=time)
    for q, n in (("acc", 3), ("gyr", 3), ("quat", 4), ("euler", 3)):
        if raw.get(q) is not None:
            setattr(spec, q, _quantity(raw[q], n, where, f"stream[{index}].{q}"))
    if spec.quat is not None and spec.euler is not None:
        raise _err(
            "both quat and euler given", where, f"stream[{index}]", "one orientation source", "quat and euler"
        )
    spec.reference_frame = check_choice(
        raw.get("reference_frame", "unknown"), REFERENCE_FRAMES, "reference_frame", where
    )
    spec.sensor_axes = check_choice(
        raw.get("sensor_axes", "unknown"), ("FLU", "FRD", "unknown"), "sensor_axes", where
    )
    spec.vector_frame = check_choice(raw.get("vector_frame", "sensor"), VECTOR_FRAMES, "vector_frame", where)
    if raw.get("rate_hz") is not None:
        spec.rate_hz = require_finite_positive(raw["rate_hz"], "rate_hz", where)
    ex = raw.get("extras", {})
    if ex == "*":
        spec.extras = "*"
    elif isinstance(ex, Mapping):
        out: dict[str, tuple[str, str, float]] = {}
        for k, v0 in ex.items():
            v = {"column": v0} if isinstance(v0, str) else v0
            if not isinstance(v, Mapping) or not isinstance(v.get("column"), str):
                raise _err(
                    "invalid extras entry",
                    where,
                    f"stream[{index}].extras.{k}",
                    "column = '...' (and unit, scale)",
                    v,
                )
            out[str(k)] = (str(v["column"]), str(v.get("unit", "")), float(v.get("scale", 1.0)))
        spec.extras = out
    else:
        raise _err(
            "invalid extras",
            where,
            f"stream[{index}].extras",
            "a table name = {column = ..., unit = ...}",
            ex,
        )
    spec.optional = bool(raw.get("optional", False))
    if raw.get("clock") is not None:
        spec.clock = str(raw["clock"])
    return spec


def _fine_time(raw: Any, where: str, fld: str) -> tuple[str, str]:
    """``fine = "column"`` (seconds) or ``fine = { column = "...", unit = "s" | "ms" | "us" | "ns" }``."""
    if isinstance(raw, str):
        raw = {"column": raw}
    if (
        not isinstance(raw, Mapping)
        or not isinstance(raw.get("column"), str)
        or set(raw) - {"column", "unit"}
    ):
        raise _err(
            "invalid fine time column", where, fld, "a column name or { column = ..., unit = ... }", raw
        )
    unit = str(raw.get("unit", "s")).lower()
    if unit not in TIME_UNITS:
        raise _err("unknown time unit", where, f"{fld}.unit", "s / ms / us / ns", unit)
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
        raise _err("unknown column-map preset", where, "preset", " / ".join(PRESETS), name)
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
        import tomllib

        p = Path(raw)
        if not p.is_file():
            raise ParameterError(
                describe("column map file not found", file=p, expected="a TOML file", found="no such file")
            )
        try:
            raw = tomllib.loads(p.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
            wide = utf16_text(p.read_bytes()[:4096])
            if wide is not None or isinstance(err, UnicodeDecodeError):
                found = wide or f"bytes that are not UTF-8 ({err})"
                raise ParameterError(
                    describe("the column map is not UTF-8 text", file=p, found=found, fix=RESAVE_UTF8)
                ) from err
            raise ParameterError(describe("invalid TOML in the column map", file=p, found=str(err))) from err
        where = str(p)
        source = str(p)
    if not isinstance(raw, Mapping):
        raise _err("invalid column map", where, None, "a TOML table / dict", type(raw).__name__)
    extra = set(raw) - _TOP_KEYS
    if extra:
        raise _err(
            "unknown keys in the column map",
            where,
            sorted(extra)[0],
            ", ".join(sorted(_TOP_KEYS - {"streams", "format"})),
            sorted(extra),
        )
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
        raise _err("invalid stream list", where, "stream", "[[stream]] tables", given)
    for s in given:
        if not isinstance(s, Mapping):
            raise _err("invalid stream entry", where, "stream", "a table", s)
        names = [b.get("name") for b in streams_raw]
        if "name" in s and s["name"] in names:
            i = names.index(s["name"])
            streams_raw[i] = _merge(streams_raw[i], s)
        elif len(streams_raw) == 1 and len(given) == 1:
            streams_raw[0] = _merge(streams_raw[0], s)
        else:
            streams_raw.append(dict(s))
    top.update({k: raw[k] for k in ("delimiter", "comment", "skip_rows") if k in raw})
    specs = [_stream_spec(s, where, i) for i, s in enumerate(streams_raw)]
    if not specs:
        raise _err("column map defines no stream", where, "stream", "at least one [[stream]] table", "none")
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        raise _err("stream names repeat in the column map", where, "stream.name", "unique names", names)
    delim = top.get("delimiter")
    if delim is not None and (not isinstance(delim, str) or len(delim.replace("\\t", "\t")) != 1):
        raise _err("invalid delimiter", where, "delimiter", "one character such as ',' ';' '\\t' ' '", delim)
    try:
        skip = int(top.get("skip_rows", 0))
    except (TypeError, ValueError):
        raise _err("invalid skip_rows", where, "skip_rows", "an integer", top.get("skip_rows")) from None
    return ColumnMap(
        streams=specs,
        delimiter=None if delim is None else delim.replace("\\t", "\t"),
        comment=top.get("comment"),
        skip_rows=skip,
        source=source,
    )


def sidecar_path(path: Path) -> Path:
    """The sidecar column map of a data file: ``<file>.columns.toml`` beside it."""
    return path.with_name(path.name + ".columns.toml")


def _header_line(text: str, comment: str | None, skip_rows: int) -> str | None:
    """The first line after ``skip_rows`` that is neither empty nor a comment (default ``#``)."""
    lines = text.splitlines()[skip_rows:]
    mark = comment or "#"
    for ln in lines:
        if not ln.strip() or ln.lstrip().startswith(mark):
            continue
        return ln
    return None


def _split_header(line: str, delimiter: str) -> list[str]:
    if delimiter == " ":
        return line.split()
    return [c.strip().strip('"') for c in line.split(delimiter)]


def _detect_preset(text: str) -> str | None:
    line = _header_line(text, "#", 0)
    if line is None:
        return None
    cols = set(_split_header(line, detect_delimiter(line)))
    for name, sig in _SIGNATURES:
        if all(s in cols for s in sig):
            return name
    return None


def sniff(path: Path, head: bytes, options: Mapping[str, Any]) -> bool:
    """A text file with a column map: from options, a sidecar, or a recognised preset header."""
    if path.is_dir() or decode_text(head) is None:
        return False
    if any(k in options for k in ("columns", "preset", "time", "acc", "gyr", "quat", "euler")):
        return True
    if sidecar_path(path).is_file():
        return True
    return _detect_preset(decode_text(head) or "") is not None


# ------------------------------------------------------------------------------------------ reading
def _resolve_map(path: Path, text: str, options: Mapping[str, Any]) -> tuple[ColumnMap, list[str]]:
    log: list[str] = []
    where = str(path)
    columns = options.get("columns")
    preset = options.get("preset")
    if columns is not None:
        cm = parse_column_map(columns, where if isinstance(columns, Mapping) else str(columns))
        log.append(f"column map from {cm.source}")
    elif sidecar_path(path).is_file() and preset is None:
        cm = parse_column_map(sidecar_path(path))
        log.append(f"column map from sidecar {sidecar_path(path).name}")
    else:
        name = preset or _detect_preset(text)
        flat_given = any(k in options for k in ("time", "acc", "gyr", "quat", "euler"))
        if name is None and not flat_given:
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
        if name is not None:
            cm = parse_column_map({"preset": name}, where)
            log.append(f"column map from preset {name!r}")
        else:
            cm = ColumnMap(streams=[StreamSpec(name="")])
    # flat options
    flat = {k: options[k] for k in COLUMN_STREAM_OPTIONS if k in options}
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
        cm.streams[0] = _apply_flat(cm.streams[0], flat, where, options)
        log.append("column options: " + ", ".join(sorted(flat)))
    for k in ("delimiter", "comment", "skip_rows"):
        if k in options and options[k] is not None:
            setattr(cm, k, options[k] if k != "skip_rows" else int(options[k]))
    return cm, log


def _apply_flat(
    spec: StreamSpec, flat: Mapping[str, Any], where: str, options: Mapping[str, Any]
) -> StreamSpec:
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
        if options.get("timezone"):
            base["time"]["timezone"] = options["timezone"]
    for k in ("reference_frame", "sensor_axes", "vector_frame", "rate_hz", "extras"):
        if k in flat:
            base[k] = flat[k]
    base["name"] = raw["name"]
    return _stream_spec(base, where, 0)


def _stream_to_raw(spec: StreamSpec) -> dict[str, Any]:
    out: dict[str, Any] = {
        "name": spec.name,
        "reference_frame": spec.reference_frame,
        "sensor_axes": spec.sensor_axes,
        "vector_frame": spec.vector_frame,
    }
    if spec.time:
        out["time"] = {"column": spec.time.column, "unit": spec.time.unit, "timezone": spec.time.timezone}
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
    return out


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


def read(path: Path, **options: Any) -> list[Stream]:
    """Read a CSV through its column map; one stream per ``[[stream]]`` of the map.

    See :mod:`msdata.io.columns` and ``docs/importers.md`` for the options and the TOML format.
    ``allow_unsorted=True`` sorts samples whose times go backwards (reported as a finding).
    """

    from msdata.stream import build_stream

    where = str(path)
    head = read_head(path)
    text = decode_text(head)
    if text is None:
        raise not_text_error(path, head, "a delimited text (CSV) file")
    cm, log0 = _resolve_map(path, text, options)
    header = _header_line(text, cm.comment, cm.skip_rows)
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
    columns = _split_header(header, delim)
    lines = text.splitlines()
    header_index = cm.skip_rows + next(i for i, ln in enumerate(lines[cm.skip_rows :]) if ln == header)
    _check_row_lengths(
        path,
        text,
        header_index=header_index,
        ncols=len(columns),
        delim=delim,
        complete=len(head) < HEAD_BYTES,
    )
    if delim != " ":
        long_row = _first_long_row(
            path, header_index=header_index, ncols=len(columns), delim=delim, comment=cm.comment
        )
        if long_row is not None:
            raise FormatError(
                describe(
                    "rows do not match the header",
                    file=path,
                    expected=f"{len(columns)} cells per row separated by {delim!r}, like the header",
                    found=f"{long_row[1]} cells on line {long_row[0]}",
                    fix="check the delimiter (option delimiter=) and repair merged rows",
                )
            )
    look = _Lookup(columns)
    listing = ", ".join(repr(c) for c in columns)
    if len(columns) > 40:
        listing = ", ".join(repr(c) for c in columns[:40]) + f", ... ({len(columns)} columns)"

    # resolve the needed columns for every stream
    plan: list[tuple[StreamSpec, dict[str, list[str]]]] = []
    needed: dict[str, str] = {}  # file column -> kind ("num" or "str" or "int")
    for spec in cm.streams:
        resolved: dict[str, list[str]] = {}
        missing: list[str] = []
        if spec.time is not None:
            c = look.get(spec.time.column)
            if c is None:
                if spec.optional:
                    log0.append(
                        f"stream {spec.name!r}: time column {spec.time.column!r} absent, stream skipped"
                    )
                    continue
                missing.append(spec.time.column)
            else:
                resolved["time"] = [c]
            if spec.time.fine is not None:
                cf = look.get(spec.time.fine)
                if cf is None:
                    missing.append(spec.time.fine)
                else:
                    resolved["time_fine"] = [cf]
        for q in ("acc", "gyr", "quat", "euler"):
            qs: QuantitySpec | None = getattr(spec, q)
            if qs is None:
                continue
            # acc/gyr: an empty column name marks an axis the logger does not record (NaN)
            blank_ok = q in ("acc", "gyr")
            found_cols = [("" if (blank_ok and c == "") else look.get(c)) for c in qs.columns]
            ok_cols = [c for c in found_cols if c is not None]
            if ok_cols and not any(ok_cols):
                raise _err(
                    "every axis is blank",
                    where,
                    f"{spec.name}.{q}.columns",
                    "at least one column name",
                    qs.columns,
                )
            if len(ok_cols) == len(found_cols):
                resolved[q] = ok_cols
            elif qs.optional and not ok_cols:
                log0.append(f"stream {spec.name!r}: {q} columns absent (optional)")
            else:
                missing += [c for c, r in zip(qs.columns, found_cols, strict=True) if r is None]
        extras_spec: dict[str, tuple[str, str, float]] = {}
        if spec.extras == "*":
            used = {c for v in resolved.values() if v for c in v} | {"t_s"}
            extras_spec = {c: (c, "", 1.0) for c in columns if c not in used}
        elif isinstance(spec.extras, dict):
            extras_spec = dict(spec.extras)
        for k, (c, u, sc) in list(extras_spec.items()):
            rc = look.get(c)
            if rc is None:
                missing.append(c)
            else:
                extras_spec[k] = (rc, u, sc)
        if missing:
            raise FormatError(
                describe(
                    f"columns missing for stream {spec.name or path.stem!r}",
                    file=path,
                    field=", ".join(missing),
                    expected="the columns named in the column map",
                    found=(
                        "a single column " + repr(columns[0][:80]) + f": is the delimiter {delim!r} right?"
                    )
                    if len(columns) == 1
                    else "the columns " + listing,
                    fix="correct the column names in the map (they must match the header exactly, "
                    "case aside) or pass delimiter=",
                )
            )
        if not any(k in resolved for k in ("acc", "gyr", "quat", "euler")) and not extras_spec:
            if spec.optional:
                continue
            raise FormatError(
                describe(
                    f"stream {spec.name or path.stem!r} has no data columns",
                    file=path,
                    expected="acc, gyr, quat, euler or extras columns in the map that exist in the file",
                    found="the columns " + listing,
                )
            )
        plan.append((spec, resolved))
        spec.extras = extras_spec
        for k, cols in resolved.items():
            kind = "num"
            if k == "time" and spec.time is not None and spec.time.unit in ("datetime", "ns", "us"):
                kind = "str"
            if k == "time_fine" and spec.time is not None and spec.time.fine_unit in ("ns", "us"):
                kind = "str"
            for c in cols:
                if c:
                    needed[c] = "str" if needed.get(c) == "str" or kind == "str" else "num"
        for _k, (c, _u, _s) in extras_spec.items():
            needed.setdefault(c, "num")
    if not plan:
        raise FormatError(
            describe(
                "no stream of the column map matches this file",
                file=path,
                expected="the columns of at least one stream",
                found="the columns " + listing,
            )
        )

    df = _read_csv(path, delim=delim, cm=cm, header_index=header_index, needed=needed, columns=columns)
    if len(df) == 0:
        raise FormatError(
            describe(
                "header only: no data rows",
                file=path,
                expected="at least one data row",
                found="only the header",
            )
        )
    multi = len(plan) > 1
    streams: list[Stream] = []
    for spec, resolved in plan:
        log = [*log0, f"columns: delimiter {delim!r}, {len(columns)} columns, {len(df)} rows"]
        findings: list[Finding] = []
        sname = spec.name or path.stem
        rows = np.ones(len(df), dtype=bool)
        t_s, epoch_ns, clock = _times(
            path,
            df,
            spec=spec,
            resolved=resolved,
            log=log,
            sname=sname,
            findings=findings,
            row_at=lambda i: _where_row(path, cm, header_index, i),
        )
        if multi and spec.time is not None:
            # several streams share the file: rows without this stream's time belong to others
            rows = np.isfinite(t_s)
            if not rows.all():
                log.append(
                    f"{int((~rows).sum())} rows without a {spec.time.column!r} value belong to other streams"
                )
        arrays: dict[str, FloatArray | None] = {"acc": None, "gyr": None, "quat": None}
        for q, table in (("acc", ACC_UNITS), ("gyr", GYR_UNITS)):
            qs = getattr(spec, q)
            if resolved.get(q):
                unit = qs.unit or ("m/s2" if q == "acc" else "rad/s")
                arrays[q] = _axes_block(df, resolved[q], qs, _unit(unit, table, q, where, sname), path)
                log.append(f"{q} from {_describe_columns(resolved[q], qs)} in {unit}")
        if resolved.get("quat"):
            qs = spec.quat
            assert qs is not None
            order = (qs.order or "wxyz").lower()
            if sorted(order) != sorted("wxyz"):
                raise _err(
                    "invalid quaternion order",
                    where,
                    f"{sname}.quat.order",
                    "a permutation of 'wxyz' such as 'wxyz' or 'xyzw'",
                    qs.order,
                )
            qv = _num_block(df, resolved["quat"], path)
            arrays["quat"] = qv[:, [order.index(c) for c in "xyzw"]]
            log.append(f"orientation from quaternion columns {', '.join(resolved['quat'])} (order {order})")
        if resolved.get("euler"):
            qs = spec.euler
            assert qs is not None
            arrays["quat"] = _euler_to_quat(df, resolved["euler"], qs, path, sname, findings)
            log.append(
                f"orientation from Euler angles {', '.join(resolved['euler'])} "
                f"({qs.unit or 'deg'}, sequence {qs.order or 'ZYX'})"
            )
        extras: dict[str, FloatArray] = {}
        units: dict[str, str] = {}
        assert isinstance(spec.extras, dict)
        for k, (c, u, s) in spec.extras.items():
            key = sanitize_name(k)
            extras[key] = _num_block(df, [c], path)[:, 0] * s
            units[key] = u.replace("/", "_").replace("^", "").replace(" ", "")
        if multi and not rows.all():
            t_s = t_s[rows]
            arrays = {k: (None if v is None else v[rows]) for k, v in arrays.items()}
            extras = {k: v[rows] for k, v in extras.items()}
        stream = build_stream(
            name=sname,
            t_s=t_s,
            epoch_ns=epoch_ns,
            acc=arrays["acc"],
            gyr=arrays["gyr"],
            quat=arrays["quat"],
            quat_order="xyzw",
            allow_unsorted=bool(options.get("allow_unsorted", False)),
            findings=findings,
            log=log,
            extras=extras,
            extras_units=units,
            source=where,
            format="columns",
            device=sname,
            clock=spec.clock or clock,
            nominal_rate_hz=spec.rate_hz,
            reference_frame=spec.reference_frame,
            sensor_axes=spec.sensor_axes,
            vector_frame=spec.vector_frame,
        )
        streams.append(stream)
    return streams


def _unit(unit: str, table: Mapping[str, float], q: str, where: str, sname: str) -> float:
    key = str(unit).strip().lower().replace(" ", "")
    if key not in table:
        raise _err(
            f"unknown unit for {q}", where, f"{sname}.{q}.unit", " / ".join(dict.fromkeys(table)), unit
        )
    return table[key]


def _read_csv(
    path: Path, *, delim: str, cm: ColumnMap, header_index: int, needed: Mapping[str, str], columns: list[str]
) -> pd.DataFrame:
    import pandas as pd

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
    resolved: Mapping[str, list[str] | None],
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
    cols = resolved["time"]
    assert cols is not None
    col = cols[0]
    ts = spec.time
    ns, valid = _time_ns(path, df[col], col, ts.unit, ts, sname, log, row_at)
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
    offset = int(d.max()) if truncating else int(np.median(d))
    spread = int(d.max() - d.min())
    if spread > res + 100_000_000:
        findings.append(
            Finding(
                "warning",
                "time_columns_disagree",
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
) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """Integer ns (UTC for date-times) of one time column, and which rows have a time."""
    import pandas as pd

    if unit == "datetime":
        return _datetime_ns(path, raw, col, ts, sname, log, row_at)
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
) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    import pandas as pd

    try:
        if ts.format:
            dt = pd.to_datetime(raw, format=ts.format, errors="coerce")
        else:
            dt = pd.to_datetime(raw, format="ISO8601", errors="coerce")
    except (ValueError, TypeError) as err:
        raise FormatError(
            describe(
                "cannot parse the date-time column",
                file=path,
                field=col,
                expected="date-times" + (f" in format {ts.format!r}" if ts.format else " (ISO 8601)"),
                found=str(err),
            )
        ) from err
    bad = dt.isna() & raw.notna()
    if bad.all() and raw.notna().any():
        i = int(np.flatnonzero(bad.to_numpy())[0])
        raise FormatError(
            describe(
                "cannot parse the date-time column",
                file=path,
                field=col,
                expected="date-times"
                + (
                    f" in format {ts.format!r}"
                    if ts.format
                    else " (ISO 8601; or give format = '%d.%m.%Y %H:%M:%S.%f')"
                ),
                found=f"{raw.iloc[i]!r} {row_at(i)}",
            )
        )
    if getattr(dt.dt, "tz", None) is None:
        try:
            dt = dt.dt.tz_localize(ts.timezone)
        except Exception as err:
            raise _err(
                "unknown time zone",
                str(path),
                f"{sname}.time.timezone",
                "an IANA name such as 'UTC' or 'Europe/Berlin'",
                ts.timezone,
            ) from err
        log.append(f"date-times without a zone taken in {ts.timezone}")
    ns = dt.dt.tz_convert("UTC").to_numpy(dtype="datetime64[ns]").astype(np.int64)
    return ns, ~dt.isna().to_numpy()


def _euler_to_quat(
    df: pd.DataFrame, cols: list[str], qs: QuantitySpec, path: Path, sname: str, findings: list[Finding]
) -> FloatArray:
    from scipy.spatial.transform import Rotation

    order = qs.order or "ZYX"
    if not re.fullmatch(r"[XYZ]{3}|[xyz]{3}", order):
        raise _err(
            "invalid Euler sequence",
            str(path),
            f"{sname}.euler.order",
            "three axes, upper case = intrinsic (e.g. 'ZYX' = yaw, pitch, roll), lower case = extrinsic",
            order,
        )
    f = _unit(qs.unit or "deg", ANGLE_UNITS, "euler", str(path), sname)
    ang = _num_block(df, cols, path) * (f * qs.factors())
    found = mask_angles(ang, f"the Euler angles {', '.join(cols)}", str(path), degrees=False)
    if found is not None:
        findings.append(found)
    q = np.full((len(df), 4), np.nan)
    ok = np.isfinite(ang).all(axis=1)
    if ok.any():
        q[ok] = Rotation.from_euler(order, ang[ok]).as_quat()
    return q
