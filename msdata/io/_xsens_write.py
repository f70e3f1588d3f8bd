"""The writer of Xsens MT Manager ASCII exports, :func:`write_xsens` (read back by :mod:`msdata.io.xsens`).

The short (``Update Rate``) or long (``DeviceId``, ``Coordinate system``) ``//`` header, PacketCounter
and SampleTimeFine from the stream's clock, Acc, Gyr, the orientation as Quat, Euler or Mat columns and
the known extras.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata._arrays import finite_rows
from msdata.errors import ParameterError, describe
from msdata.fileio import atomic_path
from msdata.io._common import PathLike, absolute_ns, write_table
from msdata.io._xsens_format import COORDINATE_SYSTEMS, COUNTER_MODULUS, STF_MODULUS, STF_TICK_NS

if TYPE_CHECKING:
    from msdata.stream import Stream

__all__ = ["write_xsens"]

FloatArray = NDArray[np.float64]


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


def _quat_rows(stream: Stream) -> FloatArray | None:
    return None if stream.quat is None else np.asarray(stream.quat, dtype=np.float64)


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
    orientation = _writer_orientation(stream, header, delimiter, orientation)
    rate = _export_rate(stream, update_rate_hz)
    cols = _export_columns(
        stream, orientation, rate, packet_counter_start, drop_packets, sample_time_fine, decimals
    )
    return _write_export(path, _header_lines(stream, header, rate, device_id), cols, delimiter, nan)


def _export_columns(
    stream: Stream,
    orientation: str | None,
    rate: float,
    counter_start: int,
    drop_packets: Sequence[int] | NDArray[np.integer] | None,
    sample_time_fine: bool,
    decimals: int,
) -> dict[str, Any]:
    """The columns of the export, the dropped packets left out: PacketCounter and SampleTimeFine, Acc,
    Gyr, the orientation and the known extras (:data:`_XSENS_EXTRA_NAMES`), rounded to ``decimals``."""
    keep = np.ones(stream.n_samples, dtype=bool)
    if drop_packets is not None and len(drop_packets):
        keep[np.asarray(drop_packets, dtype=np.intp)] = False
    cols = _clock_columns(stream, rate, keep, counter_start, sample_time_fine)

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
        put(*_orientation_columns(q, orientation))
    for key, col in _XSENS_EXTRA_NAMES.items():
        if key in stream.extras:
            put([col], np.asarray(stream.extras[key])[:, None])
    return cols


def _write_export(path: PathLike, lines: list[str], cols: dict[str, Any], delimiter: str, nan: str) -> Path:
    """The ``//`` lines, then the table, written atomically."""
    out = Path(path)
    with atomic_path(out) as tmp, tmp.open("wb") as fh:
        fh.write(("\n".join(lines) + "\n").encode())
        write_table(fh, cols, delimiter, nan)
    return out


def _writer_orientation(stream: Stream, header: str, delimiter: str, orientation: str | None) -> str | None:
    """Check the writer's options; the orientation to write (``"auto"``: Quat when the stream has one)."""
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
    return orientation


def _export_rate(stream: Stream, update_rate_hz: float | None) -> float:
    """The rate of the export, Hz: given, else the stream's nominal rate, else its measured rate."""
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
    return float(rate)


def _clock_columns(
    stream: Stream, rate: float, keep: NDArray[np.bool_], counter_start: int, sample_time_fine: bool
) -> dict[str, Any]:
    """PacketCounter (advancing with time at ``rate``, wrapping at 65536, zero-padded as MT Manager
    writes it) and SampleTimeFine (0.1 ms ticks of the absolute clock, modulo 2³²) of the kept rows."""
    t = np.asarray(stream.t)
    k = np.rint((t - t[0]) * rate).astype(np.int64) + int(counter_start)
    counter = np.char.zfill((k[keep] % COUNTER_MODULUS).astype(str), 5).tolist()
    cols: dict[str, Any] = {"PacketCounter": counter}
    if sample_time_fine:
        ticks = (np.floor_divide(absolute_ns(stream), STF_TICK_NS) % STF_MODULUS).astype(np.int64)
        cols["SampleTimeFine"] = ticks[keep]
    return cols


def _orientation_columns(q: FloatArray, orientation: str) -> tuple[list[str], FloatArray]:
    """The orientation columns (names, values) of quaternions x, y, z, w (``local_from_sensor``):
    Quat_q0..q3 (q0 = w), Roll/Pitch/Yaw (degrees, Z-Y-X) or Mat[i][j] (written column by column)."""
    from scipy.spatial.transform import Rotation

    if orientation == "quat":
        return ["Quat_q0", "Quat_q1", "Quat_q2", "Quat_q3"], q[:, [3, 0, 1, 2]]
    n = q.shape[0]
    ok = finite_rows(q)
    if orientation == "euler":
        e = np.full((n, 3), np.nan)
        if ok.any():
            e[ok] = Rotation.from_quat(q[ok]).as_euler("ZYX", degrees=True)[:, [2, 1, 0]]
        return ["Roll", "Pitch", "Yaw"], e
    m = np.full((n, 3, 3), np.nan)
    if ok.any():
        m[ok] = Rotation.from_quat(q[ok]).as_matrix()
    names = [f"Mat[{i}][{j}]" for j in (1, 2, 3) for i in (1, 2, 3)]  # column by column
    return names, np.stack([m[:, i - 1, j - 1] for j in (1, 2, 3) for i in (1, 2, 3)], axis=1)


def _header_lines(stream: Stream, header: str, rate: float, device_id: str | None) -> list[str]:
    """The ``//`` lines: the short header (with Update Rate) or the long one (DeviceId, Coordinate
    system, no rate)."""
    if header == "short":
        return [
            "// Start Time: Unknown",
            f"// Update Rate: {rate:.1f}Hz"
            if abs(rate * 10 - round(rate * 10)) < 1e-9
            else f"// Update Rate: {rate!r}Hz",
            "// Filter Profile: human (46.1)",
            "// Option Flags: AHS Disabled ICC Disabled ",
            "// Firmware Version: 4.0.2",
        ]
    frame = stream.reference_frame if stream.reference_frame in COORDINATE_SYSTEMS else "ENU"
    return [
        "// General information: ",
        "//  MT Manager version: 2022.2.0 ",
        "//  XDA version: 2022.2.0 build 7381 rev 124627 built on 2023-07-19",
        "// Device information: ",
        f"//  DeviceId: {device_id or stream.device or stream.name}",
        "//  ProductCode: MTW2-3A7G6",
        "//  Firmware Version: 4.4.0",
        "//  Hardware Version: 1.1.0",
        "// Device settings: ",
        "//  Filter Profile: human(46.1)",
        "//  Option Flags: Orientation Smoother Disabled, AHS Disabled, ICC Disabled",
        f"// Coordinate system: {frame}",
    ]
