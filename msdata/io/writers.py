"""Writers: :class:`~msdata.Stream` → the file formats the readers understand.

Used by the sample-session generator and by the tests' fixtures. Every writer

- writes atomically (a temporary file beside the target, then a rename: :func:`msdata.fileio.atomic_path`),
- never modifies its input streams,
- produces files that :func:`msdata.load` reads back to the same samples (within the written precision).

The ROS writers use the libraries' own writers (rosbags ``rosbag1.Writer``, ``mcap`` / ``mcap_ros2``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata.errors import ParameterError, describe
from msdata.fileio import atomic_path

if TYPE_CHECKING:
    from msdata.stream import Stream

__all__ = [
    "PARQUET_METADATA_KEY",
    "parquet_metadata",
    "write_columns_csv",
    "write_mcap",
    "write_parquet",
    "write_rosbag1",
    "write_xsens",
]

FloatArray = NDArray[np.float64]
PathLike = str | os.PathLike[str]

# extras written by write_xsens under their Xsens column names
_XSENS_EXTRA_NAMES = {
    **{f"free_acc_{a}": f"FreeAcc_{a.upper()}" for a in "xyzenu"},
    **{f"vel_{a}": f"Vel_{a.upper()}" for a in "xyzenu"},
    **{f"mag_{a}": f"Mag_{a.upper()}" for a in "xyz"},
    "latitude": "Latitude",
    "longitude": "Longitude",
    "altitude": "Altitude",
    "temperature": "Temperature",
    "pressure": "Pressure",
}


def _abs_ns(stream: Stream) -> NDArray[np.int64]:
    return stream.epoch_ns + np.rint(np.asarray(stream.t) * 1e9).astype(np.int64)


def _quat_rows(stream: Stream) -> FloatArray | None:
    return None if stream.quat is None else np.asarray(stream.quat, dtype=np.float64)


def _write_table(fh: Any, columns: dict[str, Any], delimiter: str, nan: str) -> None:
    """Write columns (numpy arrays or lists of strings) as delimited text without quoting (pyarrow)."""
    import pyarrow as pa
    import pyarrow.csv as pcsv

    arrays = []
    for v in columns.values():
        if isinstance(v, np.ndarray) and v.dtype.kind == "f":
            arr = pa.array(v, from_pandas=True)  # NaN -> null
        else:
            arr = pa.array(v)
        arrays.append(arr)
    table = pa.Table.from_arrays(arrays, names=[f"c{i}" for i in range(len(arrays))])
    opts = pcsv.WriteOptions(include_header=False, delimiter=delimiter, quoting_style="none")
    if nan != "":
        import pyarrow.compute as pc

        table = pa.Table.from_arrays(
            [
                pc.fill_null(pc.cast(c, pa.string()), nan) if pa.types.is_floating(c.type) else c
                for c in table.columns
            ],
            names=table.column_names,
        )
    fh.write((delimiter.join(columns) + "\n").encode())
    pcsv.write_csv(table, fh, write_options=opts)


# --------------------------------------------------------------------------------------------- Xsens
def write_xsens(
    path: PathLike,
    stream: Stream,
    *,
    delimiter: str = "\t",
    header: str = "short",
    update_rate_hz: float | None = None,
    device_id: str | None = None,
    orientation: str | None = "auto",
    packet_counter_start: int = 0,
    drop_packets: Sequence[int] | NDArray[np.integer] | None = None,
    sample_time_fine: bool = True,
    decimals: int = 6,
    nan: str = "",
) -> Path:
    """Write a stream as an Xsens MT Manager ASCII export.

    Parameters
    ----------
    path
        Output file (written atomically).
    stream
        Data: ``acc`` (m/s², sensor axes), ``gyr`` (rad/s), ``quat`` (``local_from_sensor``); known
        extras (``free_acc_*``, ``vel_*``, ``mag_*``, ``latitude`` ...) become their Xsens columns.
    delimiter
        ``"\\t"`` (MT Manager default), ``","``, ``";"`` or ``" "`` (the reader refuses space-delimited
        files with empty cells, as MT Manager writes them).
    header
        ``"short"``: 5 ``//`` lines with ``Update Rate``; ``"long"``: 12 lines (MT Manager 2019+) with
        ``DeviceId`` and ``Coordinate system`` but no rate (the reader then needs SampleTimeFine).
    update_rate_hz
        Rate written in the short header and used for the packet counter, Hz; default the stream's
        nominal rate, else its measured rate rounded to 0.1 Hz.
    device_id
        Device id for the header (long) and nothing else; default ``stream.device`` or ``stream.name``.
    orientation
        ``"quat"`` (Quat_q0..q3, q0 = w), ``"euler"`` (Roll, Pitch, Yaw in degrees, Z-Y-X),
        ``"matrix"`` (Mat[i][j], written column by column), ``None``; ``"auto"`` = quat when present.
    packet_counter_start
        PacketCounter of the first sample; the counter advances with time at ``update_rate_hz`` and
        wraps at 65536.
    drop_packets
        Sample indices to leave out (simulated lost packets: the counter jumps over them).
    sample_time_fine
        Write the SampleTimeFine column (0.1 ms ticks of the stream's clock, modulo 2³²).
    decimals
        Decimals of the values (MT Manager writes 6).
    nan
        How NaN cells are written: ``""`` (empty, MT Manager's short exports) or ``"NaN"``.
    """
    from scipy.spatial.transform import Rotation

    if header not in ("short", "long"):
        raise ParameterError(
            describe("invalid header style", field="header", expected="'short' or 'long'", found=repr(header))
        )
    if delimiter not in ("\t", ",", ";", " "):
        raise ParameterError(
            describe(
                "invalid delimiter", field="delimiter", expected="tab, ',', ';' or ' '", found=repr(delimiter)
            )
        )
    if orientation == "auto":
        orientation = "quat" if stream.quat is not None else None
    if orientation not in (None, "quat", "euler", "matrix"):
        raise ParameterError(
            describe(
                "invalid orientation",
                field="orientation",
                expected="'quat', 'euler', 'matrix' or None",
                found=repr(orientation),
            )
        )
    if orientation is not None and stream.quat is None:
        raise ParameterError(
            describe(
                "stream has no orientation to write",
                field="orientation",
                expected="stream.quat",
                found="None",
            )
        )
    rate = update_rate_hz or stream.nominal_rate_hz or round(stream.measured_rate_hz, 1)
    if not np.isfinite(rate) or rate <= 0:
        raise ParameterError(
            describe(
                "no usable rate for the export",
                field="update_rate_hz",
                expected="a positive rate",
                found=repr(rate),
            )
        )
    n = stream.n_samples
    keep = np.ones(n, dtype=bool)
    if drop_packets is not None and len(drop_packets):
        keep[np.asarray(drop_packets, dtype=np.intp)] = False
    t = np.asarray(stream.t)
    k = np.rint((t - t[0]) * rate).astype(np.int64) + int(packet_counter_start)
    cols: dict[str, Any] = {}
    cols["PacketCounter"] = np.char.zfill((k[keep] % 65536).astype(str), 5).tolist()
    if sample_time_fine:
        ticks = (np.floor_divide(_abs_ns(stream), 100_000) % 2**32).astype(np.int64)
        cols["SampleTimeFine"] = ticks[keep]

    def put(names: Sequence[str], arr: FloatArray) -> None:
        a = np.round(np.asarray(arr, dtype=np.float64)[keep], decimals)
        for i, nm in enumerate(names):
            cols[nm] = np.ascontiguousarray(a[:, i])

    if stream.acc is not None:
        put(["Acc_X", "Acc_Y", "Acc_Z"], stream.acc)
    if stream.gyr is not None:
        put(["Gyr_X", "Gyr_Y", "Gyr_Z"], stream.gyr)
    q = _quat_rows(stream)
    if orientation is not None and q is not None:
        ok = np.isfinite(q).all(axis=1)
        if orientation == "quat":
            put(["Quat_q0", "Quat_q1", "Quat_q2", "Quat_q3"], q[:, [3, 0, 1, 2]])
        elif orientation == "euler":
            e = np.full((n, 3), np.nan)
            if ok.any():
                e[ok] = Rotation.from_quat(q[ok]).as_euler("ZYX", degrees=True)[:, [2, 1, 0]]
            put(["Roll", "Pitch", "Yaw"], e)
        else:
            m = np.full((n, 3, 3), np.nan)
            if ok.any():
                m[ok] = Rotation.from_quat(q[ok]).as_matrix()
            names = [f"Mat[{i}][{j}]" for j in (1, 2, 3) for i in (1, 2, 3)]  # column by column
            put(names, np.stack([m[:, i - 1, j - 1] for j in (1, 2, 3) for i in (1, 2, 3)], axis=1))
    for key, col in _XSENS_EXTRA_NAMES.items():
        if key in stream.extras:
            put([col], np.asarray(stream.extras[key])[:, None])

    dev = device_id or stream.device or stream.name
    if header == "short":
        lines = [
            "// Start Time: Unknown",
            f"// Update Rate: {rate:.1f}Hz"
            if abs(rate * 10 - round(rate * 10)) < 1e-9
            else f"// Update Rate: {rate!r}Hz",
            "// Filter Profile: human (46.1)",
            "// Option Flags: AHS Disabled ICC Disabled ",
            "// Firmware Version: 4.0.2",
        ]
    else:
        frame = stream.reference_frame if stream.reference_frame in ("ENU", "NWU", "NED") else "ENU"
        lines = [
            "// General information: ",
            "//  MT Manager version: 2022.2.0 ",
            "//  XDA version: 2022.2.0 build 7381 rev 124627 built on 2023-07-19",
            "// Device information: ",
            f"//  DeviceId: {dev}",
            "//  ProductCode: MTW2-3A7G6",
            "//  Firmware Version: 4.4.0",
            "//  Hardware Version: 1.1.0",
            "// Device settings: ",
            "//  Filter Profile: human(46.1)",
            "//  Option Flags: Orientation Smoother Disabled, AHS Disabled, ICC Disabled",
            f"// Coordinate system: {frame}",
        ]
    out = Path(path)
    with atomic_path(out) as tmp, tmp.open("wb") as fh:
        fh.write(("\n".join(lines) + "\n").encode())
        _write_table(fh, cols, delimiter, nan)
    return out


# --------------------------------------------------------------------------------------------- columns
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
        A TOML path, a dict of the TOML structure, a :class:`~msdata.io.columns.ColumnMap`, or a preset
        name (``"intersense_ic3"``, ``"sensorlog"``, ``"msdata"``). Units, signs (``-name``), axis orders
        and scales of the map are applied in reverse (SI → g, deg/s, deg ...); blank columns are not
        written; Euler angles are computed from ``quat``; a ``time.fine`` column gets the time since the
        stream's first sample (a date-time ``format`` without ``%f`` truncates, as loggers do).
    delimiter
        Override the map's delimiter (default ``","``).
    decimals
        Round values to this many decimals (``None``: full precision).
    """
    from scipy.spatial.transform import Rotation

    from msdata.io._common import ACC_UNITS, ANGLE_UNITS, GYR_UNITS, TIME_UNITS
    from msdata.io.columns import PRESETS, ColumnMap, parse_column_map

    if isinstance(column_map, ColumnMap):
        cm = column_map
    elif (
        isinstance(column_map, str)
        and column_map.lower() in (*PRESETS, "inertiacube3", "intersense", "ic3")
        and not Path(column_map).exists()
    ):
        cm = parse_column_map({"preset": column_map})
    else:
        cm = parse_column_map(column_map)
    pairs = _resolve_streams(streams, cm.streams)
    if not pairs:
        raise ParameterError(
            describe("nothing to write", field="streams", expected="at least one stream", found="none")
        )
    nrows = max(s.n_samples for _, s in pairs)
    cols: dict[str, Any] = {}

    def pad(a: NDArray[Any]) -> NDArray[Any]:
        if a.shape[0] == nrows:
            return a
        if a.dtype.kind in "iu":
            a = a.astype(np.float64)
        out = np.full((nrows, *a.shape[1:]), np.nan, dtype=a.dtype if a.dtype.kind == "f" else object)
        out[: a.shape[0]] = a
        return out

    def rnd(a: FloatArray) -> FloatArray:
        return a if decimals is None else np.round(a, decimals)

    for spec, s in pairs:
        if spec.time is not None:
            ns = _abs_ns(s)
            ts = spec.time
            if ts.unit == "datetime":
                import pandas as pd

                dt = pd.to_datetime(ns, unit="ns", utc=True).tz_convert(ts.timezone)
                if ts.format:
                    txt = dt.strftime(ts.format)
                else:
                    txt = dt.tz_localize(None).strftime("%Y-%m-%dT%H:%M:%S.%f")
                vals: Any = pad(np.asarray(txt, dtype=object))
                cols[ts.column] = [None if (isinstance(v, float) and np.isnan(v)) else v for v in vals]
            elif ts.unit == "ns":
                cols[ts.column] = pad(ns) if s.n_samples == nrows else pad(ns.astype(np.float64))
            else:
                f = TIME_UNITS[ts.unit]
                # exact integer part and rounded fraction, so large epochs keep their precision
                cols[ts.column] = pad(np.round(ns.astype(np.float64) * (1e-9 / f), 9))
            if ts.fine:
                # a fine elapsed clock: time since the stream's first sample, in its unit
                fine = (ns - ns[0]).astype(np.float64) * (1e-9 / TIME_UNITS[ts.fine_unit])
                cols[ts.fine] = pad(np.round(fine, 9))
        for q, table, arr in (("acc", ACC_UNITS, s.acc), ("gyr", GYR_UNITS, s.gyr)):
            qs = getattr(spec, q)
            if qs is None:
                continue
            if arr is None:
                if qs.optional:
                    continue
                raise ParameterError(
                    describe(
                        f"stream has no {q} for the map", field=f"{spec.name}.{q}", expected=q, found="None"
                    )
                )
            unit = (qs.unit or ("m/s2" if q == "acc" else "rad/s")).strip().lower().replace(" ", "")
            f = table[unit] * qs.factors()
            for i, (c, axis) in enumerate(zip(qs.columns, qs.axis_order(), strict=True)):
                if c:  # a blank column is an axis the logger does not record
                    cols[c] = pad(rnd(np.asarray(arr[:, axis]) / f[i]))
        if spec.quat is not None:
            if s.quat is None:
                if not spec.quat.optional:
                    raise ParameterError(
                        describe(
                            "stream has no orientation for the map",
                            field=f"{spec.name}.quat",
                            expected="quat",
                            found="None",
                        )
                    )
            else:
                order = (spec.quat.order or "wxyz").lower()
                qx = np.asarray(s.quat)
                for c, comp in zip(spec.quat.columns, order, strict=True):
                    cols[c] = pad(rnd(qx[:, "xyzw".index(comp)]))
        if spec.euler is not None:
            if s.quat is None:
                if not spec.euler.optional:
                    raise ParameterError(
                        describe(
                            "stream has no orientation for the map",
                            field=f"{spec.name}.euler",
                            expected="quat",
                            found="None",
                        )
                    )
            else:
                qx = np.asarray(s.quat)
                ok = np.isfinite(qx).all(axis=1)
                ang = np.full((s.n_samples, 3), np.nan)
                if ok.any():
                    ang[ok] = Rotation.from_quat(qx[ok]).as_euler(spec.euler.order or "ZYX")
                f = ANGLE_UNITS[(spec.euler.unit or "deg").strip().lower()] * spec.euler.factors()
                for i, c in enumerate(spec.euler.columns):
                    cols[c] = pad(rnd(ang[:, i] / f[i]))
        if isinstance(spec.extras, dict):
            for key, (c, _u, sc) in spec.extras.items():
                if key in s.extras:
                    cols[c] = pad(rnd(np.asarray(s.extras[key]) / sc))
        elif spec.extras == "*":
            for key, v in s.extras.items():
                unit = s.extras_units.get(key)
                cols[f"{key}_{unit}" if unit and not key.endswith(unit) else key] = pad(np.asarray(v))
    if not cols:
        raise ParameterError(
            describe("the column map selects no column", field="column_map", expected="columns", found="none")
        )
    delim = delimiter or cm.delimiter or ","
    out = Path(path)
    with atomic_path(out) as tmp, tmp.open("wb") as fh:
        _write_table(fh, cols, delim, "")
    return out


# --------------------------------------------------------------------------------------------- ROS
def _imu_fields(stream: Stream) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(quat xyzw with zeros for none, gyr, acc, covariance[0] per quantity) of a stream."""
    n = stream.n_samples
    cov0 = np.zeros((n, 3))
    if stream.quat is None:
        q = np.zeros((n, 4))
        cov0[:, 0] = -1.0
    else:
        q = np.array(stream.quat, dtype=np.float64)
        q[~np.isfinite(q).all(axis=1)] = 0.0  # "no orientation" in ROS terms
    gyr = np.zeros((n, 3)) if stream.gyr is None else np.asarray(stream.gyr, dtype=np.float64)
    acc = np.zeros((n, 3)) if stream.acc is None else np.asarray(stream.acc, dtype=np.float64)
    if stream.gyr is None:
        cov0[:, 1] = -1.0
    if stream.acc is None:
        cov0[:, 2] = -1.0
    return q, gyr, acc, cov0


def _check_topics(streams: Mapping[str, Stream]) -> None:
    if not streams:
        raise ParameterError(
            describe(
                "nothing to write", field="streams", expected="{topic: stream}", found="an empty mapping"
            )
        )
    for t in streams:
        if not isinstance(t, str) or not t:
            raise ParameterError(
                describe("invalid topic name", field="topic", expected="a non-empty string", found=repr(t))
            )


def _merged_order(streams: Mapping[str, Stream], delay_ns: int) -> list[tuple[int, str, int]]:
    items: list[tuple[int, str, int]] = []
    for topic, s in streams.items():
        ns = _abs_ns(s) + delay_ns
        items.extend(zip(ns.tolist(), [topic] * s.n_samples, range(s.n_samples), strict=True))
    items.sort()
    return items


def _message_plan(
    streams: Mapping[str, Stream], frame_id: str | Mapping[str, str] | None, log_delay_s: float
) -> tuple[int, dict[str, Any], dict[str, Any], dict[str, str]]:
    """What the bag and MCAP writers share: the log delay in ns, each topic's message fields, its
    absolute header stamps (ns) and its frame id (``frame_id`` per topic, else the stream's, else
    ``"imu"``)."""
    delay = round(log_delay_s * 1e9)
    data = {t: _imu_fields(s) for t, s in streams.items()}
    stamps = {t: _abs_ns(s) for t, s in streams.items()}
    frames = {
        t: (
            frame_id.get(t, s.frame_id or "imu")
            if isinstance(frame_id, Mapping)
            else (frame_id or s.frame_id or "imu")
        )
        for t, s in streams.items()
    }
    return delay, data, stamps, frames


def write_rosbag1(
    path: PathLike,
    streams: Mapping[str, Stream],
    *,
    frame_id: str | Mapping[str, str] | None = None,
    log_delay_s: float = 0.0,
    compression: str | None = None,
) -> Path:
    """Write streams as sensor_msgs/Imu topics of a ROS1 bag (rosbags ``rosbag1.Writer``).

    Parameters
    ----------
    path
        Output ``.bag`` file (written atomically).
    streams
        ``{topic: stream}``. ``header.stamp`` = the stream's absolute times (``epoch_ns`` + t).
        Absent quantities get covariance[0] = −1 ("not provided"); NaN orientation rows are written
        as the all-zero quaternion ("no orientation").
    frame_id
        ``header.frame_id`` (one for all topics, or per topic); default ``stream.frame_id`` or ``"imu"``.
    log_delay_s
        Record (log) time minus ``header.stamp``, s (real bags show a few ms).
    compression
        ``None``, ``"bz2"`` or ``"lz4"`` chunk compression.
    """
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    _check_topics(streams)
    store = get_typestore(Stores.ROS1_NOETIC)
    Imu = store.types["sensor_msgs/msg/Imu"]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    Quaternion = store.types["geometry_msgs/msg/Quaternion"]
    Vector3 = store.types["geometry_msgs/msg/Vector3"]
    delay, data, stamps, frames = _message_plan(streams, frame_id, log_delay_s)
    out = Path(path)
    with atomic_path(out) as tmp:
        tmp.unlink()
        w = Writer(tmp)
        if compression:
            fmt = {"bz2": Writer.CompressionFormat.BZ2, "lz4": Writer.CompressionFormat.LZ4}.get(compression)
            if fmt is None:
                raise ParameterError(
                    describe(
                        "invalid compression",
                        field="compression",
                        expected="None, 'bz2' or 'lz4'",
                        found=repr(compression),
                    )
                )
            w.set_compression(fmt)
        w.open()
        try:
            conns = {t: w.add_connection(t, "sensor_msgs/msg/Imu", typestore=store) for t in streams}
            seq = dict.fromkeys(streams, 0)
            for log_ns, topic, i in _merged_order(streams, delay):
                q, g, a, c0 = data[topic]
                st = int(stamps[topic][i])
                cq = np.zeros(9)
                cq[0] = c0[i, 0]
                cg = np.zeros(9)
                cg[0] = c0[i, 1]
                ca = np.zeros(9)
                ca[0] = c0[i, 2]
                msg = Imu(
                    header=Header(
                        seq=seq[topic],
                        stamp=Time(sec=st // 1_000_000_000, nanosec=st % 1_000_000_000),
                        frame_id=frames[topic],
                    ),
                    orientation=Quaternion(x=q[i, 0], y=q[i, 1], z=q[i, 2], w=q[i, 3]),
                    orientation_covariance=cq,
                    angular_velocity=Vector3(x=g[i, 0], y=g[i, 1], z=g[i, 2]),
                    angular_velocity_covariance=cg,
                    linear_acceleration=Vector3(x=a[i, 0], y=a[i, 1], z=a[i, 2]),
                    linear_acceleration_covariance=ca,
                )
                seq[topic] += 1
                w.write(conns[topic], log_ns, bytes(store.serialize_ros1(msg, "sensor_msgs/msg/Imu")))
        finally:
            w.close()
    return out


_IMU_JSON_SCHEMA = {
    "title": "sensor_msgs/msg/Imu",
    "type": "object",
    "properties": {
        "header": {
            "type": "object",
            "properties": {
                "stamp": {
                    "type": "object",
                    "properties": {"sec": {"type": "integer"}, "nanosec": {"type": "integer"}},
                },
                "frame_id": {"type": "string"},
            },
        },
        "orientation": {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}},
        "orientation_covariance": {"type": "array", "items": {"type": "number"}},
        "angular_velocity": {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}},
        "angular_velocity_covariance": {"type": "array", "items": {"type": "number"}},
        "linear_acceleration": {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}},
        "linear_acceleration_covariance": {"type": "array", "items": {"type": "number"}},
    },
}


def _imu_dict(
    fields: tuple[FloatArray, FloatArray, FloatArray, FloatArray], i: int, st: int, frame: str
) -> dict[str, Any]:
    q, g, a, c0 = fields

    def cov(v: float) -> list[float]:
        return [float(v)] + [0.0] * 8

    def num(x: float) -> float | None:
        return float(x) if np.isfinite(x) else None

    return {
        "header": {"stamp": {"sec": st // 1_000_000_000, "nanosec": st % 1_000_000_000}, "frame_id": frame},
        "orientation": {"x": float(q[i, 0]), "y": float(q[i, 1]), "z": float(q[i, 2]), "w": float(q[i, 3])},
        "orientation_covariance": cov(c0[i, 0]),
        "angular_velocity": {"x": num(g[i, 0]), "y": num(g[i, 1]), "z": num(g[i, 2])},
        "angular_velocity_covariance": cov(c0[i, 1]),
        "linear_acceleration": {"x": num(a[i, 0]), "y": num(a[i, 1]), "z": num(a[i, 2])},
        "linear_acceleration_covariance": cov(c0[i, 2]),
    }


def write_mcap(
    path: PathLike,
    streams: Mapping[str, Stream],
    *,
    encoding: str = "ros2",
    frame_id: str | Mapping[str, str] | None = None,
    log_delay_s: float = 0.0,
    compression: str = "zstd",
    chunk_size: int = 1024 * 1024,
) -> Path:
    """Write streams as sensor_msgs/Imu channels of a plain MCAP file.

    Parameters
    ----------
    path
        Output ``.mcap`` file (written atomically).
    streams
        ``{topic: stream}`` (see :func:`write_rosbag1` for the field mapping).
    encoding
        ``"ros2"``: CDR messages with a ros2msg schema (``mcap_ros2`` writer, profile ``ros2``);
        ``"json"``: JSON objects with a jsonschema schema named ``sensor_msgs/msg/Imu`` (``mcap`` writer).
        In JSON, NaN values are written as ``null``.
    frame_id, log_delay_s
        As in :func:`write_rosbag1`.
    compression
        Chunk compression: ``"zstd"``, ``"lz4"`` or ``"none"``.
    chunk_size
        Target chunk size, bytes.
    """
    from mcap.writer import CompressionType

    _check_topics(streams)
    if encoding not in ("ros2", "json"):
        raise ParameterError(
            describe("invalid encoding", field="encoding", expected="'ros2' or 'json'", found=repr(encoding))
        )
    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}.get(
        str(compression).lower()
    )
    if comp is None:
        raise ParameterError(
            describe(
                "invalid compression",
                field="compression",
                expected="'zstd', 'lz4' or 'none'",
                found=repr(compression),
            )
        )
    delay, data, stamps, frames = _message_plan(streams, frame_id, log_delay_s)
    out = Path(path)
    with atomic_path(out) as tmp, tmp.open("wb") as fh:
        if encoding == "ros2":
            from mcap_ros2.writer import Writer as Ros2Writer
            from rosbags.typesys import Stores, get_typestore

            msgdef, _ = get_typestore(Stores.ROS2_HUMBLE).generate_msgdef(
                "sensor_msgs/msg/Imu", ros_version=2
            )
            w2 = Ros2Writer(fh, compression=comp, chunk_size=chunk_size)
            schema = w2.register_msgdef("sensor_msgs/msg/Imu", msgdef)
            for log_ns, topic, i in _merged_order(streams, delay):
                st = int(stamps[topic][i])
                msg = _imu_dict(data[topic], i, st, frames[topic])
                for k in ("angular_velocity", "linear_acceleration"):
                    msg[k] = {c: (float("nan") if v is None else v) for c, v in msg[k].items()}
                w2.write_message(topic, schema, msg, log_time=log_ns, publish_time=log_ns)
            w2.finish()
        else:
            from mcap.writer import Writer as McapWriter

            w = McapWriter(fh, compression=comp, chunk_size=chunk_size)
            w.start(profile="", library="msdata")
            sid = w.register_schema(
                name="sensor_msgs/msg/Imu", encoding="jsonschema", data=json.dumps(_IMU_JSON_SCHEMA).encode()
            )
            chans = {t: w.register_channel(topic=t, message_encoding="json", schema_id=sid) for t in streams}
            seq = dict.fromkeys(streams, 0)
            for log_ns, topic, i in _merged_order(streams, delay):
                st = int(stamps[topic][i])
                payload = json.dumps(_imu_dict(data[topic], i, st, frames[topic]), allow_nan=False).encode()
                w.add_message(
                    channel_id=chans[topic],
                    log_time=log_ns,
                    data=payload,
                    publish_time=log_ns,
                    sequence=seq[topic],
                )
                seq[topic] += 1
            w.finish()
    return out


# --------------------------------------------------------------------------------------------- Parquet
PARQUET_METADATA_KEY = b"msdata"
"""Key of the JSON document in a Parquet export's file metadata (read by :mod:`msdata.io.parquetfile`)."""

_PARQUET_UNITS = {"t_s": "s", "time_ns": "ns"}


def parquet_metadata(stream: Stream, columns: Sequence[str]) -> dict[str, Any]:
    """The JSON document a Parquet export carries: the stream's metadata (frames, clock, rate, units) and
    which column holds which extra."""
    units = dict(_PARQUET_UNITS)
    units.update({c: "m/s2" for c in columns if c.startswith("acc_")})
    units.update({c: "rad/s" for c in columns if c.startswith("gyr_")})
    units.update({c: "1" for c in columns if c.startswith("quat_")})
    extras = {}
    for key in stream.extras:
        unit = stream.extras_units.get(key, "")
        col = f"{key}_{unit}" if unit and not key.endswith(unit) else key
        extras[col] = {"name": key, "unit": unit}
        units[col] = unit
    return {
        "schema": 1,
        "name": stream.name,
        "epoch_ns": int(stream.epoch_ns),
        "clock": stream.clock,
        "nominal_rate_hz": stream.nominal_rate_hz,
        "reference_frame": stream.reference_frame,
        "sensor_axes": stream.sensor_axes,
        "vector_frame": stream.vector_frame,
        "device": stream.device,
        "frame_id": stream.frame_id,
        "exported_from": {"source": stream.source, "format": stream.format},
        "quantities": list(stream.quantities),
        "quat_order": "wxyz",
        "units": units,
        "extras": extras,
    }


def write_parquet(path: PathLike, stream: Stream) -> Path:
    """Write one stream as a Parquet table (``Stream.to_frame()``) whose file metadata carries the frames,
    clock, units and rate, so that :func:`msdata.load` reads it back to an identical stream.

    The key ``msdata`` of the Parquet key-value metadata holds a JSON document
    (:func:`parquet_metadata`): ``name``, ``epoch_ns`` (integer ns of ``t_s = 0`` on ``clock``),
    ``clock``, ``nominal_rate_hz``, ``reference_frame``, ``sensor_axes``, ``vector_frame``, ``device``,
    ``frame_id``, ``units`` (column → unit), ``extras`` (column → extra name and unit) and
    ``exported_from`` (the original file and reader). ``t_s`` (float64 s since the epoch) is the time
    read back; ``time_ns`` (int64 ns on the clock) is there for other tools.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    df = stream.to_frame()
    table = pa.Table.from_pandas(df, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[PARQUET_METADATA_KEY] = json.dumps(parquet_metadata(stream, list(df.columns))).encode()
    table = table.replace_schema_metadata(meta)
    out = Path(path)
    with atomic_path(out) as tmp:
        pq.write_table(table, tmp)
    return out
