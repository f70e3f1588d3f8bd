"""Reader for Xsens MT Manager ASCII exports (``.txt`` / ``.csv``).

Layout (checked on real exports, see ``docs/importers.md``)::

    // Start Time: Unknown            <- 4, 5 ("short" header) or 12 ("long" header) comment lines
    // Update Rate: 100.0Hz           <- only in the short header: never assume a rate
    // ...
    PacketCounter<TAB>SampleTimeFine<TAB>Acc_X<TAB>...    <- one header line
    03583<TAB><TAB>3.030769<TAB>...                       <- data; empty or NaN cells

Columns are found by name through an alias table (:data:`ALIASES`), never by position.

Conventions
-----------
- ``Acc_*``: specific force, m/s², sensor axes (gravity included: +9.81 on z when the case lies flat).
- ``Gyr_*``: rad/s, sensor axes. ``FreeAcc_*``: earth frame, gravity removed (kept as extras).
- ``Quat_q0..q3``: q0 = w, the rotation sensor → local (``local_from_sensor``).
- ``Roll, Pitch, Yaw``: degrees, Z-Y-X (intrinsic yaw, then pitch, then roll):
  ``R = Rz(yaw) · Ry(pitch) · Rx(roll)`` = ``local_from_sensor``.
- ``Mat[i][j]``: element (row i, column j) of ``local_from_sensor``; MT Manager writes the matrix
  column by column, the reader maps every element by its name.
- Local frame: ENU on current devices (the long header states ``Coordinate system``); the
  first-generation MTi-G defaulted to North-West-Up: pass ``reference_frame="NWU"``.
- ``PacketCounter``: 16-bit, wraps at 65536; jumps are lost packets (finding ``lost_packets``).
- ``SampleTimeFine``: device clock in 0.1 ms ticks, uint32 (wraps at 2³²).

This module holds the options, the sniffing and the reading (times, orientation, extras); the header,
the column names and the table are in :mod:`msdata.io._xsens_format`, the writer :func:`write_xsens`
in :mod:`msdata.io._xsens_write` (re-exported here).
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata._arrays import finite_rows
from msdata.errors import Finding, FormatError, ParameterError, describe
from msdata.findings import Code
from msdata.io._common import (
    check_choice,
    check_reference_frame,
    cut_last_row,
    decode_text,
    mask_angles,
    require_finite_positive,
    sanitize_name,
    truncated_row_finding,
)
from msdata.io._xsens_format import (
    ALIAS_LOOKUP,
    ALIASES,
    COORDINATE_SYSTEMS,
    COUNTER_MODULUS,
    STF_MODULUS,
    STF_TICK_NS,
    XSENS_COMMENT_KEYS,
    Header,
    has_columns,
    map_columns,
    norm_name,
    parse_header,
    parse_rate,
    read_data,
    read_header,
)
from msdata.io._xsens_write import write_xsens
from msdata.io.registry import register

if TYPE_CHECKING:
    import pandas as pd

    from msdata.stream import Stream

__all__ = [
    "ALIASES",
    "COORDINATE_SYSTEMS",
    "READER",
    "XsensOptions",
    "parse_header",
    "read",
    "repair_clock_jumps",
    "sniff",
    "write_xsens",
]

FloatArray = NDArray[np.float64]


# known extra columns: normalised name -> (extra key, unit)
_EXTRA_UNITS: dict[str, tuple[str, str]] = {
    **{f"freeacc{a}": (f"free_acc_{a}", "m_s2") for a in "xyzenu"},
    **{f"vel{a}": (f"vel_{a}", "m_s") for a in "xyzenu"},
    **{f"mag{a}": (f"mag_{a}", "au") for a in "xyz"},
    **{f"deltav{a}": (f"delta_v_{a}", "m_s") for a in "xyz"},
    "latitude": ("latitude", "deg"),
    "longitude": ("longitude", "deg"),
    "altitude": ("altitude", "m"),
    "altitudeellipsoid": ("altitude_ellipsoid", "m"),
    "temperature": ("temperature", "degC"),
    "temp": ("temperature", "degC"),
    "pressure": ("pressure", "Pa"),
    "statusword": ("status_word", ""),
    "status": ("status", ""),
    "rssi": ("rssi", "dBm"),
}
_DATE_PARTS = {"year", "month", "day", "hour", "minute", "second", "utcvalid", "utcnano"}
_UTC = ("UTC_Nano", "UTC_Year", "UTC_Month", "UTC_Day", "UTC_Hour", "UTC_Minute", "UTC_Second")


def sniff(path: Path, head: bytes, options: Mapping[str, Any]) -> bool:
    """Recognise an export by its ``//`` header lines or its Xsens column names (header bytes only)."""
    text = decode_text(head)
    if text is None:
        return False
    _, meta, cols = parse_header(text)
    if any(any(k.startswith(key) for key in XSENS_COMMENT_KEYS) for k in meta):
        return True
    if cols is None:
        return False
    names = {ALIAS_LOOKUP.get(norm_name(c)) for c in re.split(r"[\t;, ]+", cols)}
    if {"PacketCounter", "SampleTimeFine"} & names:
        return True
    return bool({"Quat_q0", "Mat[1][1]"} & names and {"Acc_X", "Gyr_X"} & names)


def _unwrap(counter: FloatArray, modulus: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Unwrap a wrapping counter; returns (unwrapped values, steps between rows).

    A step is taken modulo ``modulus``; steps above half the modulus count as backward steps.
    """
    c = counter.astype(np.int64)
    d = np.diff(c) % modulus
    d = np.where(d > modulus // 2, d - modulus, d)
    out = np.empty_like(c)
    out[0] = c[0]
    np.cumsum(d, out=out[1:])
    out[1:] += c[0]
    return out, d


# ---------------------------------------------------------------------------------------- options
ORIENTATIONS = ("auto", "quat", "matrix", "euler", "none")
"""Values of the ``orientation`` option."""


@dataclass(frozen=True)
class XsensOptions:
    """Options of the ``xsens`` reader."""

    rate_hz: float | None = None
    """Sample rate, Hz, for files whose header has no ``Update Rate`` line and whose ``SampleTimeFine``
    column is absent or empty. Overrides the header when given (finding ``rate_override``)."""
    reference_frame: str | None = None
    """Local (earth) frame of the orientation: ``"ENU"`` (default of current devices, or what the long
    header's ``Coordinate system`` line says), ``"NWU"`` (first-generation MTi-G), ``"NED"``."""
    delimiter: str | None = None
    """Column delimiter; by default detected from the header line (tab, semicolon, comma, space)."""
    orientation: str = "auto"
    """Which orientation columns become ``Stream.quat``: ``"auto"`` (Quat, else Mat, else Euler; rows
    whose Quat is all zero take Mat or Euler), ``"quat"``, ``"matrix"``, ``"euler"`` or ``"none"``."""
    name: str | None = None
    """Stream name; default the device id (header ``DeviceId`` or the ``_00B4xxxx`` file-name suffix)."""


def _checked(options: XsensOptions, where: str) -> XsensOptions:
    """The options with their values checked (canonical spellings, a positive rate)."""
    return dataclasses.replace(
        options,
        orientation=check_choice(options.orientation, ORIENTATIONS, "orientation", where),
        rate_hz=None
        if options.rate_hz is None
        else require_finite_positive(options.rate_hz, "rate_hz", where),
        reference_frame=None
        if options.reference_frame is None
        else check_reference_frame(options.reference_frame, where),
    )


# ---------------------------------------------------------------------------------------- reader
def read(path: Path, options: XsensOptions) -> list[Stream]:
    """Read an Xsens MT Manager ASCII export as one stream.

    The steps: the header (``//`` lines and the column line), the column mapping (:data:`ALIASES`), the
    table, the rate and the times (SampleTimeFine, else PacketCounter, else the row index; a UTC epoch
    from the ``UTC_*`` columns), the orientation, the extras.

    Parameters
    ----------
    path
        The export file.
    options
        :class:`XsensOptions`.

    Returns
    -------
    list of Stream
        One stream: ``acc`` (m/s², sensor axes, gravity included), ``gyr`` (rad/s), ``quat``
        (``local_from_sensor``), extras (packet counter, free acceleration, velocity, GNSS ...).
    """
    from msdata.stream import build_stream

    where = str(path)
    opts = _checked(options, where)
    header = read_header(path, opts.delimiter)
    canon = map_columns(path, header)
    df, non_numeric = read_data(path, header, canon)
    log = [
        f"xsens: {header.n_skip} header lines, delimiter {header.delimiter!r}, {len(header.columns)} columns"
    ]
    findings: list[Finding] = []
    cut = cut_last_row(path, header.delimiter, len(header.columns))
    if cut is not None and len(df) > 1:
        df = df.iloc[:-1].reset_index(drop=True)
        findings.append(truncated_row_finding(path, cut))
    data = _data(path, df, header, canon, opts, findings, log)
    log += [f"column {c!r} is not numeric ({msg}): not kept" for c, msg in non_numeric.items()]
    del df  # everything needed was copied out: free the table before the stream is built
    device = _device(header.meta, path)
    stream = build_stream(
        name=opts.name or device or path.stem,
        t_ns=data.clock.t_ns,
        acc=data.acc,
        gyr=data.gyr,
        quat=data.quat,
        quat_order="xyzw",
        findings=findings,
        log=log,
        extras=data.extras,
        extras_units=data.units,
        source=where,
        format="xsens",
        device=device,
        clock=data.clock.name,
        nominal_rate_hz=data.nominal,
        reference_frame=data.reference_frame,
        sensor_axes="FLU",
    )
    return [stream]


@dataclass(frozen=True)
class _Data:
    """What the reader takes out of the table: the clock, the stated rate, the vectors, the orientation,
    its frame and the extras (with their units)."""

    clock: _Clock
    nominal: float | None
    acc: FloatArray | None
    gyr: FloatArray | None
    quat: FloatArray | None
    reference_frame: str
    extras: dict[str, FloatArray]
    units: dict[str, str]


def _data(
    path: Path,
    df: pd.DataFrame,
    header: Header,
    canon: Mapping[str, str],
    opts: XsensOptions,
    findings: list[Finding],
    log: list[str],
) -> _Data:
    """The table's content: the rate and the times, acc and gyr, the orientation and its frame, the
    extras."""
    where = str(path)
    nominal = _nominal_rate(path, header.meta, opts.rate_hz, findings)
    counter = _packet_counter(df, canon, where, findings, log)
    clock = _times(path, df, canon, counter, nominal, findings, log)
    clock = _utc_epoch(df, header.columns, clock, log)
    acc = (
        _block(df, canon, ["Acc_X", "Acc_Y", "Acc_Z"])
        if has_columns(canon, "Acc_X", "Acc_Y", "Acc_Z")
        else None
    )
    gyr = (
        _block(df, canon, ["Gyr_X", "Gyr_Y", "Gyr_Z"])
        if has_columns(canon, "Gyr_X", "Gyr_Y", "Gyr_Z")
        else None
    )
    quat = _quaternions(path, df, canon, header.columns, opts.orientation, findings, log)
    reference_frame = _reference_frame(opts.reference_frame, header.meta, quat is not None, log)
    extras, units = _extras(df, canon, counter, clock)
    return _Data(clock, nominal, acc, gyr, quat, reference_frame, extras, units)


# ---------------------------------------------------------------------------------------- rate and time
def _nominal_rate(
    path: Path, meta: Mapping[str, str], rate_hz: float | None, findings: list[Finding]
) -> float | None:
    """``rate_hz`` if given (a finding when it differs from the header's Update Rate), else the header's."""
    header_rate = parse_rate(meta["update rate"], path) if "update rate" in meta else None
    if rate_hz is None:
        return header_rate
    if header_rate is not None and abs(header_rate - rate_hz) > 1e-9 * rate_hz:
        findings.append(
            Code.RATE_OVERRIDE.finding(
                f"rate_hz={rate_hz:g} overrides the header's Update Rate of {header_rate:g} Hz",
                None,
                str(path),
            )
        )
    return rate_hz


def _packet_counter(
    df: pd.DataFrame, canon: Mapping[str, str], where: str, findings: list[Finding], log: list[str]
) -> NDArray[np.int64] | None:
    """The unwrapped PacketCounter (``None`` when absent or with empty cells), its jumps as findings."""
    if "PacketCounter" not in canon:
        return None
    pc = _col(df, canon["PacketCounter"])
    ok = np.isfinite(pc)
    if not ok.all():
        log.append(f"PacketCounter has {int((~ok).sum())} empty cells: not used")
        return None
    counter, steps = _unwrap(pc, COUNTER_MODULUS)
    findings += _counter_findings(steps, where)
    wraps = int(np.sum(np.diff(pc) < 0))
    if wraps:
        log.append(f"PacketCounter wrapped {wraps} times at {COUNTER_MODULUS}")
    return counter


def _counter_findings(steps: NDArray[np.int64], where: str) -> list[Finding]:
    """Lost packets (jumps), repeated counters and backward steps of the PacketCounter."""
    out = []
    lost = steps[steps > 1] - 1
    if lost.size:
        out.append(
            Code.LOST_PACKETS.finding(
                f"{int(lost.sum())} packet{'s' if int(lost.sum()) != 1 else ''} lost in {lost.size} "
                f"gap{'s' if lost.size != 1 else ''} (PacketCounter jumps; "
                f"largest {int(lost.max())})",
                int(lost.sum()),
                where,
            )
        )
    if np.any(steps == 0):
        n = int(np.sum(steps == 0))
        out.append(Code.DUPLICATE_PACKETS.finding(f"{n} rows repeat the previous PacketCounter", n, where))
    if np.any(steps < 0):
        n = int(np.sum(steps < 0))
        out.append(Code.COUNTER_BACKWARDS.finding(f"PacketCounter steps backwards {n} times", n, where))
    return out


@dataclass(frozen=True)
class _Clock:
    """The times (absolute ns on the clock), the clock's name and the SampleTimeFine column."""

    t_ns: NDArray[np.int64]
    name: str
    stf: FloatArray | None


def _times(
    path: Path,
    df: pd.DataFrame,
    canon: Mapping[str, str],
    counter: NDArray[np.int64] | None,
    nominal: float | None,
    findings: list[Finding],
    log: list[str],
) -> _Clock:
    """Times from a complete SampleTimeFine, else the PacketCounter at the rate, else the row index at
    the rate; without a rate and SampleTimeFine, the error asks for ``rate_hz=``."""
    stf = _col(df, canon["SampleTimeFine"]) if "SampleTimeFine" in canon else None
    if stf is not None and np.isfinite(stf).all():
        return _Clock(_stf_times(stf, counter, nominal, str(path), findings, log), "SampleTimeFine", stf)
    if nominal is not None:
        t_ns, clock = _rate_times(len(df), counter, nominal, str(path), findings, log)
        return _Clock(t_ns, clock, stf)
    raise FormatError(
        describe(
            "sample rate unknown",
            file=path,
            field="Update Rate",
            expected="an 'Update Rate' header line, a filled SampleTimeFine column, or rate_hz=",
            found="none of them"
            + (" (SampleTimeFine is empty)" if stf is not None else " (no SampleTimeFine column)"),
            fix="pass rate_hz=<Hz> (CLI: --rate-hz); the export's settings in MT Manager show the rate",
        )
    )


def _stf_times(
    stf: FloatArray,
    counter: NDArray[np.int64] | None,
    nominal: float | None,
    where: str,
    findings: list[Finding],
    log: list[str],
) -> NDArray[np.int64]:
    """Absolute ns of the device clock SampleTimeFine (unwrapped at 2³²; jumps the PacketCounter
    contradicts repaired, finding ``clock_jump``); the rate is measured when none is stated."""
    ticks, tsteps = _unwrap(stf, STF_MODULUS)
    if counter is not None:
        ticks, jump = repair_clock_jumps(ticks, counter)
        if jump is not None:
            findings.append(Code.CLOCK_JUMP.finding(jump[0], jump[1], where))
            log.append(jump[0])
            tsteps = np.diff(ticks)
    t_ns = ticks * STF_TICK_NS  # absolute on the device clock (shared by MTw in one recording)
    wraps = int(np.sum(np.diff(stf) < 0))
    if wraps:
        log.append(f"SampleTimeFine wrapped at 2^32 ticks {wraps} times")
    if nominal is None and stf.size >= 2:
        med = float(np.median(tsteps[tsteps > 0])) if np.any(tsteps > 0) else float("nan")
        log.append(f"rate not stated: measured from SampleTimeFine ({1e4 / med:.6g} Hz)")
    return t_ns


def _rate_times(
    n: int,
    counter: NDArray[np.int64] | None,
    nominal: float,
    where: str,
    findings: list[Finding],
    log: list[str],
) -> tuple[NDArray[np.int64], str]:
    """(ns, clock name) from the PacketCounter at the rate, else from the row index (finding
    ``times_from_rows``)."""
    if counter is not None:
        index, clock = counter, "PacketCounter"  # absolute counter: devices of one recording share it
        log.append(f"times from PacketCounter at {nominal:g} Hz")
    else:
        index, clock = np.arange(n, dtype=np.int64), "row index"
        log.append(f"no PacketCounter or SampleTimeFine: times from the row index at {nominal:g} Hz")
        findings.append(
            Code.TIMES_FROM_ROWS.finding(
                "no PacketCounter or SampleTimeFine column: times assume no lost rows",
                None,
                where,
            )
        )
    return np.rint(index.astype(np.float64) * (1e9 / nominal)).astype(np.int64), clock


def _utc_epoch(df: pd.DataFrame, columns: list[str], clock: _Clock, log: list[str]) -> _Clock:
    """With every ``UTC_*`` column, the first valid row anchors the device clock to UTC (clock
    ``UTC+<clock>``); the log says how much UTC and the device clock drift apart."""
    if not all(u in columns for u in _UTC):
        return clock
    utc = _utc_ns(df, columns)
    valid = utc >= 0
    if "UTC_Valid" in columns:
        flags = df["UTC_Valid"].to_numpy(dtype=np.float64)
        valid &= np.isfinite(flags) & ((np.nan_to_num(flags).astype(np.int64) & 0x03) == 0x03)
    if not valid.any():
        return clock
    i0 = int(np.flatnonzero(valid)[0])
    i1 = int(np.flatnonzero(valid)[-1])
    t_ns = clock.t_ns + (utc[i0] - clock.t_ns[i0])
    drift_ms = ((utc[i1] - utc[i0]) - (t_ns[i1] - t_ns[i0])) / 1e6  # t_ns shifted: same diffs
    log.append(
        f"epoch from UTC_* columns (row {i0 + 1}); UTC minus device clock changes by "
        f"{drift_ms:.3f} ms over {(t_ns[i1] - t_ns[i0]) / 1e9:.4g} s"
    )
    return _Clock(t_ns, f"UTC+{clock.name}", clock.stf)


# ---------------------------------------------------------------------------------------- orientation
_ORIENTATION_COLUMNS = {
    "quat": "Quat_q0..Quat_q3",
    "matrix": "Mat[1][1]..Mat[3][3]",
    "euler": "Roll, Pitch, Yaw",
}


def _quaternions(
    path: Path,
    df: pd.DataFrame,
    canon: Mapping[str, str],
    columns: list[str],
    orientation: str,
    findings: list[Finding],
    log: list[str],
) -> FloatArray | None:
    """``Stream.quat`` (x, y, z, w, ``local_from_sensor``) from the representation ``orientation``
    chooses; with ``"auto"``, all-zero Quat rows take the same row's Mat or Euler."""
    sources = {
        "quat": has_columns(canon, *(f"Quat_q{i}" for i in range(4))),
        "matrix": has_columns(canon, *(f"Mat[{i}][{j}]" for i in (1, 2, 3) for j in (1, 2, 3))),
        "euler": has_columns(canon, "Roll", "Pitch", "Yaw"),
    }
    if orientation == "auto":
        chosen = next((k for k in ("quat", "matrix", "euler") if sources[k]), None)
    elif orientation == "none":
        chosen = None
    elif not sources[orientation]:
        raise ParameterError(
            describe(
                f"orientation={orientation!r} but the columns are missing",
                file=path,
                field="orientation",
                expected=_ORIENTATION_COLUMNS[orientation],
                found="columns " + ", ".join(columns),
            )
        )
    else:
        chosen = orientation
    where = str(path)
    quat = None if chosen is None else _orientation(df, canon, chosen, where, findings, log)
    if chosen == "quat" and orientation == "auto":
        quat = _fallback_orientation(df, canon, quat, sources, where, findings, log)
    others = [k for k, v in sources.items() if v and k != chosen]
    if others:
        log.append(f"orientation columns also present, not used: {', '.join(others)}")
    return quat


def _reference_frame(option: str | None, meta: Mapping[str, str], has_quat: bool, log: list[str]) -> str:
    """``reference_frame=``, else the long header's Coordinate system, else ENU (current devices)."""
    if option is not None:
        return option
    cs = meta.get("coordinate system", "").strip().upper()
    if cs in COORDINATE_SYSTEMS:
        log.append(f"reference frame {cs} from the header's Coordinate system line")
        return cs
    if has_quat:
        log.append(
            "reference frame ENU (current Xsens default; pass reference_frame='NWU' for a "
            "first-generation MTi-G)"
        )
    return "ENU"


# ---------------------------------------------------------------------------------------- extras
def _extras(
    df: pd.DataFrame, canon: Mapping[str, str], counter: NDArray[np.int64] | None, clock: _Clock
) -> tuple[dict[str, FloatArray], dict[str, str]]:
    """Extras and their units: the unwrapped packet counter, SampleTimeFine when it gave the times, and
    every other numeric column with a value (known columns with their unit, :data:`_EXTRA_UNITS`)."""
    used = set(canon.values())
    extras: dict[str, FloatArray] = {}
    units: dict[str, str] = {}
    if counter is not None:
        extras["packet_counter"] = counter.astype(np.float64)
        units["packet_counter"] = "count"
    if clock.name.endswith("SampleTimeFine") and clock.stf is not None:
        extras["sample_time_fine"] = np.asarray(clock.stf, dtype=np.float64)
        units["sample_time_fine"] = "ticks_100us"
    for c0 in df.columns:
        c = str(c0)
        if c in used or c in _UTC or norm_name(c) in _DATE_PARTS:
            continue
        v = df[c].to_numpy(dtype=np.float64, copy=True)
        if not np.isfinite(v).any():
            continue
        key, unit = _EXTRA_UNITS.get(norm_name(c), (sanitize_name(c), ""))
        while key in extras:
            key += "_"
        extras[key] = v
        units[key] = unit
    return extras, units


def _device(meta: Mapping[str, str], path: Path) -> str:
    """The device id: the header's ``DeviceId``, else the ``_00B4xxxx`` suffix of the file name."""
    device = meta.get("deviceid", "").strip()
    if not device:
        m_dev = re.search(r"_([0-9A-Fa-f]{8})$", path.stem)
        device = m_dev.group(1).upper() if m_dev else ""
    return device


def repair_clock_jumps(
    ticks: NDArray[np.int64], counter: NDArray[np.int64]
) -> tuple[NDArray[np.int64], tuple[str, int] | None]:
    """Repair SampleTimeFine jumps that PacketCounter contradicts.

    Each step of the (unwrapped) SampleTimeFine ``ticks`` should be the counter's step times the ticks
    per packet (the median ratio, e.g. 100 at 100 Hz), up to a whole number of counter wraps (65536
    packets lost at once). A step off by more than half a packet is a clock jump: it is replaced by the
    counter's step times the ticks per packet. Steps where the counter repeats or goes backwards are
    left alone (findings of their own). Returns the repaired ticks and ``(message, count)`` or ``None``.

    >>> t, msg = repair_clock_jumps(np.array([0, 100, 200, 6_000_300, 6_000_400]), np.arange(5))
    >>> t.tolist(), msg[1]
    ([0, 100, 200, 300, 400], 1)
    """
    if ticks.size < 3:
        return ticks, None
    dc = np.diff(counter)
    ds = np.diff(ticks)
    ok = dc > 0
    if not ok.any():
        return ticks, None
    per = float(np.median(ds[ok] / dc[ok]))
    if not np.isfinite(per) or per <= 0:
        return ticks, None
    resid = ds - dc * per
    wrap = COUNTER_MODULUS * per
    k = np.maximum(np.round(resid / wrap), 0.0)
    wrapped = (k >= 1) & (np.abs(resid - k * wrap) <= 0.5 * per)  # the counter wrapped during a loss
    jump = ok & ~wrapped & (np.abs(resid) > 0.5 * per)
    if not jump.any():
        return ticks, None
    fixed = ds.astype(np.int64).copy()
    fixed[jump] = np.rint(dc[jump] * per).astype(np.int64)
    out = np.empty_like(ticks)
    out[0] = ticks[0]
    np.cumsum(fixed, out=out[1:])
    out[1:] += ticks[0]
    big = int(np.argmax(np.abs(resid) * jump))
    size_s = float(resid[big]) * STF_TICK_NS / 1e9
    msg = (
        f"SampleTimeFine jumps {int(jump.sum())} time(s) where PacketCounter is continuous (the largest "
        f"{size_s:+.6g} s after data row {big + 1}): times repaired from PacketCounter "
        f"({per:g} ticks of 0.1 ms per packet)"
    )
    return out, (msg, int(jump.sum()))


def _orientation(
    df: pd.DataFrame, canon: Mapping[str, str], kind: str, where: str, findings: list[Finding], log: list[str]
) -> FloatArray:
    """Quaternions (x, y, z, w, ``local_from_sensor``) from the Quat, Mat or Euler columns, with
    impossible values masked (a finding)."""
    n = len(df)
    if kind == "quat":
        log.append("orientation from Quat_q0..q3 (q0 = w), local_from_sensor")
        return _block(df, canon, [f"Quat_q{i}" for i in (1, 2, 3, 0)])  # x, y, z, w
    if kind == "matrix":
        m = _block(df, canon, [f"Mat[{i}][{j}]" for i in (1, 2, 3) for j in (1, 2, 3)]).reshape(n, 3, 3)
        q, bad = _quat_from_matrix(m)
        if bad:
            findings.append(
                Code.IMPOSSIBLE_VALUES.finding(
                    f"{bad} rows of Mat[i][j] are not rotation matrices (elements beyond ±1, or not "
                    "orthonormal): masked (NaN)",
                    bad,
                    where,
                )
            )
        log.append("orientation from Mat[i][j] (element row i, column j of local_from_sensor)")
        return q
    rpy = _block(df, canon, ["Roll", "Pitch", "Yaw"])
    found = mask_angles(rpy, "Roll/Pitch/Yaw", where, degrees=True)
    if found is not None:
        findings.append(found)
    log.append("orientation from Roll/Pitch/Yaw (deg, intrinsic Z-Y-X), local_from_sensor")
    return _quat_from_euler(rpy)


def _fallback_orientation(
    df: pd.DataFrame,
    canon: Mapping[str, str],
    quat: FloatArray | None,
    sources: Mapping[str, bool],
    where: str,
    findings: list[Finding],
    log: list[str],
) -> FloatArray | None:
    """Rows whose Quat_q0..q3 are all zero ("no orientation") take the Mat, else the Euler columns of
    the same export where those hold a valid orientation."""
    if quat is None:
        return None
    empty = np.all(quat == 0.0, axis=1) | np.isnan(quat).all(axis=1)
    alternatives = [k for k in ("matrix", "euler") if sources[k]]
    if not empty.any() or not alternatives:
        return quat
    out = quat.copy()
    used = []
    for kind in alternatives:
        alt = _orientation(df, canon, kind, where, [], [])
        take = empty & finite_rows(alt)
        if take.any():
            out[take] = alt[take]
            empty &= ~take
            used.append((kind, int(take.sum())))
    if used:
        names = {"matrix": "Mat[i][j]", "euler": "Roll/Pitch/Yaw"}
        what = ", ".join(f"{c} from {names[k]}" for k, c in used)
        total = sum(c for _, c in used)
        msg = (
            f"Quat_q0..q3 are all zero or empty (no orientation) in {total} of {len(quat)} rows: "
            f"the orientation there comes from the same export's other columns ({what})"
        )
        findings.append(Code.ORIENTATION_FALLBACK.finding(msg, total, where))
        log.append(msg)
    return out


def _col(df: pd.DataFrame, name: str) -> FloatArray:
    """One column as a new float64 array (a copy: no view that would keep the whole table alive)."""
    return df[name].to_numpy(dtype=np.float64, copy=True)


def _block(df: pd.DataFrame, canon: Mapping[str, str], keys: list[str]) -> FloatArray:
    """Columns (canonical names) as a new contiguous (n, k) float64 array."""
    return np.ascontiguousarray(df[[canon[k] for k in keys]].to_numpy(dtype=np.float64))


def _utc_ns(df: pd.DataFrame, columns: list[str]) -> NDArray[np.int64]:
    """ns since 1970 of each row from the UTC_* columns; -1 where a part is missing."""
    import pandas as pd

    parts = {u: df[u].to_numpy(dtype=np.float64) for u in _UTC}
    ok = np.all([np.isfinite(v) for v in parts.values()], axis=0)
    out = np.full(len(df), -1, dtype=np.int64)
    if not ok.any():
        return out
    frame = pd.DataFrame(
        {
            "year": parts["UTC_Year"][ok].astype(np.int64),
            "month": parts["UTC_Month"][ok].astype(np.int64),
            "day": parts["UTC_Day"][ok].astype(np.int64),
            "hour": parts["UTC_Hour"][ok].astype(np.int64),
            "minute": parts["UTC_Minute"][ok].astype(np.int64),
            "second": parts["UTC_Second"][ok].astype(np.int64),
        }
    )
    try:
        stamps = pd.to_datetime(frame, errors="coerce", utc=True)
    except (ValueError, OverflowError):
        return out
    ns = stamps.to_numpy(dtype="datetime64[ns]").astype(np.int64)
    good = ~pd.isna(stamps).to_numpy()
    vals = np.where(good, ns + parts["UTC_Nano"][ok].astype(np.int64), -1)
    out[ok] = vals
    return out


def _quat_from_matrix(m: NDArray[np.float64]) -> tuple[FloatArray, int]:
    """Quaternions of rotation matrices, NaN where a row is not one (elements beyond ±1 + 1e-3, or
    ``MᵀM`` off the identity by more than 0.05, or det ≤ 0); and how many finite rows were not."""
    from scipy.spatial.transform import Rotation

    q = np.full((m.shape[0], 4), np.nan)
    finite: NDArray[np.bool_] = np.asarray(np.isfinite(m).all(axis=(1, 2)), dtype=bool)
    ok: NDArray[np.bool_] = finite.copy()
    if finite.any():
        mf = m[finite]
        with np.errstate(over="ignore", invalid="ignore"):
            gram = np.einsum("nji,njk->nik", mf, mf) - np.eye(3)
            good = (np.abs(mf) <= 1 + 1e-3).all(axis=(1, 2)) & (np.abs(gram) <= 0.05).all(axis=(1, 2))
            good &= np.linalg.det(np.where(good[:, None, None], mf, np.eye(3))) > 0
        ok[finite] = good
    if ok.any():
        q[ok] = Rotation.from_matrix(m[ok]).as_quat()
    return q, int(finite.sum() - ok.sum())


def _quat_from_euler(rpy_deg: FloatArray) -> FloatArray:
    from scipy.spatial.transform import Rotation

    q = np.full((rpy_deg.shape[0], 4), np.nan)
    ok = finite_rows(rpy_deg)
    if ok.any():
        ypr = rpy_deg[ok][:, [2, 1, 0]]
        q[ok] = Rotation.from_euler("ZYX", ypr, degrees=True).as_quat()
    return q


READER = register(
    "xsens",
    "Xsens MT Manager ASCII export (// header lines, PacketCounter, SampleTimeFine, Acc_X ...)",
    options=XsensOptions,
    sniff=sniff,
    read=read,
    write=write_xsens,
    suffixes=(".txt", ".csv"),
    aliases=("mt", "mtmanager"),
)
