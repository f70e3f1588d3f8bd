"""What a recording holds, as ``msdata inspect`` shows it: its IMU streams (samples, rate, clock, start
as ISO-8601 UTC beside the epoch nanoseconds, frames, orientation reference, findings, how the sensor
sits), and every other topic or channel of a container file, counted and named.
"""

from __future__ import annotations

import datetime as dt
import math
from pathlib import Path
from typing import Any

import numpy as np

from msdata._arrays import finite_rows
from msdata.stream import WALL_CLOCK_MIN_NS

__all__ = ["attitude", "inspect_file", "iso_utc"]

EPOCH_1990_NS = WALL_CLOCK_MIN_NS  # earlier "epoch" times are counters from a logger's start
TILT_NOTE_DEG = 10.0
UPSIDE_DOWN_DEG = 150.0


def iso_utc(ns: int) -> str | None:
    """``ns`` (since 1970-01-01 UTC) as ISO-8601 UTC with microseconds, or ``None`` when the clock is
    not an absolute time (before 1990: a counter from the logger's start)."""
    if ns < EPOCH_1990_NS:
        return None
    t = dt.datetime(1970, 1, 1, tzinfo=dt.UTC) + dt.timedelta(microseconds=ns // 1000)
    return t.isoformat(timespec="microseconds").replace("+00:00", "Z")


def attitude(stream: Any, g_m_s2: float = 9.81) -> dict[str, Any] | None:
    """How the sensor sits, from its specific force where it reads about 1 g (at rest or nearly):
    the median in x forward / y left / z up sensor axes, the angle of +z from up, and a note when the
    sensor is tilted (> 10°) or upside down (> 150°). ``None`` without acceleration."""
    from msdata.frames import flu_from_axes

    if stream.acc is None or not len(stream.acc):
        return None
    acc = np.asarray(stream.acc, dtype=float)
    try:
        acc = flu_from_axes(stream.sensor_axes).apply(acc[finite_rows(acc)])
    except Exception:  # unknown axes convention: the reader's axes as they are
        acc = acc[finite_rows(acc)]
    norm = np.linalg.norm(acc, axis=1)
    rest = acc[np.abs(norm - g_m_s2) < 0.05 * g_m_s2]
    if not len(rest):
        return None
    up = np.median(rest, axis=0)
    tilt = math.degrees(math.acos(float(np.clip(up[2] / np.linalg.norm(up), -1.0, 1.0))))
    k = int(np.argmax(np.abs(up)))
    axis = ("-" if up[k] < 0 else "+") + "xyz"[k]
    note = None
    if tilt > UPSIDE_DOWN_DEG:
        note = f"upside down: +z points down (acc z = {up[2]:.2f} m/s² at rest)"
    elif tilt > TILT_NOTE_DEG:
        note = f"tilted {tilt:.0f}° from level: {axis} is nearest to up"
    return {
        "acc_at_rest_m_s2": [round(float(v), 3) for v in up],
        "axes": "FLU (x forward, y left, z up)",
        "z_from_up_deg": round(tilt, 1),
        "up_axis": axis,
        "note": note,
    }


def _stream(s: Any) -> dict[str, Any]:
    out = dict(s.summary())
    out["start_utc"] = iso_utc(int(s.start_ns))
    out["frame_id"] = s.frame_id or None
    out["sensor_axes"] = s.sensor_axes
    out["reference_frame"] = s.reference_frame if s.quat is not None else None
    out["attitude"] = attitude(s)
    return out


def inspect_file(path: str | Path, streams: list[Any], reader: str) -> dict[str, Any]:
    """The description of a recording already read into ``streams`` by ``reader``: the streams, and
    for a bag or MCAP file every topic / channel with its type and message count, the non-IMU ones
    counted and named apart."""
    from msdata.io.channels import list_channels

    channels = list_channels(path)
    others = [c for c in channels or [] if not c["imu"]]
    return {
        "file": str(path),
        "format": reader,
        "streams": [_stream(s) for s in streams],
        "channels": channels,
        "other_channels": {"count": len(others), "names": [c["name"] for c in others]},
    }
