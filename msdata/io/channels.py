"""Every topic or channel a container file holds (ROS1/ROS2 bags, MCAP), IMU or not, with its message
type and count: what ``msdata inspect`` lists beside the IMU streams it reads."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from msdata.io._common import library_failure
from msdata.io.imu import IMU_TYPES
from msdata.io.mcapfile import MCAP
from msdata.io.rosbag import ROSBAGS

__all__ = ["IMU_TYPES", "list_channels"]


def list_channels(path: str | Path) -> list[dict[str, Any]] | None:
    """``[{"name", "type", "count", "imu"}]`` for every topic of a bag or channel of an MCAP file, in
    name order (``count`` ``None`` when the file has no index of its messages); ``None`` for any other
    file (a table has no channels)."""
    p = Path(path)
    if p.is_dir() or p.suffix in {".bag", ".db3"}:
        return _bag(p)
    if p.suffix == ".mcap":
        return _mcap(p)
    return None


def _row(name: str, kind: str, count: int | None) -> dict[str, Any]:
    return {"name": name, "type": kind, "count": count, "imu": kind.replace("/msg/", "/") in IMU_TYPES}


def _bag(path: Path) -> list[dict[str, Any]] | None:
    from rosbags.highlevel import AnyReader

    by: dict[str, dict[str, Any]] = {}
    with library_failure(ROSBAGS) as failure, AnyReader([path]) as reader:
        for c in reader.connections:
            row = by.setdefault(c.topic, _row(c.topic, c.msgtype, 0))
            row["count"] += int(c.msgcount)
    if failure.error is not None:
        return None  # an unreadable index: the stream reader reports the error itself
    return [by[k] for k in sorted(by)]


def _mcap(path: Path) -> list[dict[str, Any]] | None:
    from mcap.reader import make_reader

    summary = None
    with library_failure(MCAP), path.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    if summary is None:
        return None  # no summary: the stream reader reads linearly and says so
    counts = summary.statistics.channel_message_counts if summary.statistics else {}
    rows = []
    for ch in summary.channels.values():
        schema = summary.schemas.get(ch.schema_id)
        rows.append(_row(ch.topic, schema.name if schema else ch.message_encoding, counts.get(ch.id)))
    return sorted(rows, key=lambda r: r["name"])
