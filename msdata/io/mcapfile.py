"""Reader for plain MCAP files through ``mcap`` (+ ``mcap-ros2-support``).

Channels that become streams:

- ``cdr`` messages with a ``ros2msg`` schema named ``sensor_msgs/msg/Imu`` (decoded by mcap-ros2-support;
  ``ros2idl`` schemas, and ros2msg schemas that library cannot parse, fall back to rosbags' typestore);
- ``json`` messages holding sensor_msgs/Imu-like objects: ``{"header": {"stamp": {"sec", "nanosec"},
  "frame_id"}, "orientation": {"x","y","z","w"}, "angular_velocity": {...}, "linear_acceleration":
  {...}, "*_covariance": [9 numbers]}`` (vectors may also be lists; ROS1-style ``secs``/``nsecs`` and
  a float ``stamp`` in seconds are accepted). A JSON channel is taken when its schema is named like
  sensor_msgs/Imu or its first message looks like one.

Any other channel is skipped; a channel that cannot be decoded is skipped with an ``info`` finding and
never stops the import. Conventions as in :mod:`msdata.io.rosbag` (covariance[0] = −1 = not provided,
leading slash of frame_id stripped, ``clock="header"`` or ``"log"``).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from msdata.errors import Finding, FormatError, ParameterError, describe
from msdata.io._common import check_choice
from msdata.io.rosbag import IMU_TYPES, MCAP_MAGIC, ImuArrays, imu_stream, in_rosbag2_folder
from msdata.stream import REFERENCE_FRAMES

if TYPE_CHECKING:
    from msdata.stream import Stream

__all__ = ["imu_row_from_json", "read", "sniff"]


def sniff(path: Path, head: bytes, options: Mapping[str, Any]) -> bool:
    """An MCAP file (magic bytes) that is not the storage of a rosbag2 folder."""
    return not path.is_dir() and head.startswith(MCAP_MAGIC) and not in_rosbag2_folder(path)


# ------------------------------------------------------------------------------------------ JSON
def _num(x: Any) -> float:
    return float("nan") if x is None else float(x)


def _vec(v: Any, keys: str) -> tuple[float, ...] | None:
    if isinstance(v, Mapping):
        if not all(k in v for k in keys):
            return None
        return tuple(_num(v[k]) for k in keys)
    if isinstance(v, (list, tuple)) and len(v) == len(keys):
        return tuple(_num(x) for x in v)
    return None


def _stamp_ns(h: Any) -> int:
    if not isinstance(h, Mapping):
        return 0
    st = h.get("stamp", 0)
    if isinstance(st, Mapping):
        sec = st.get("sec", st.get("secs", 0))
        nsec = st.get("nanosec", st.get("nsec", st.get("nsecs", 0)))
        return int(sec) * 1_000_000_000 + int(nsec)
    if isinstance(st, (int, float)):
        return round(float(st) * 1e9)
    return 0


def looks_like_imu(obj: Any) -> bool:
    """Whether a decoded JSON object looks like a sensor_msgs/Imu message."""
    return isinstance(obj, Mapping) and any(
        _vec(obj.get(k), "xyz") is not None for k in ("linear_acceleration", "angular_velocity")
    )


def imu_row_from_json(obj: Mapping[str, Any]) -> tuple[int, tuple[float, ...], str]:
    """(header stamp ns, 10 values + 3 covariance[0] as in :class:`~msdata.io.rosbag.ImuArrays`, frame_id).

    A missing vector counts as "not provided" (covariance[0] = −1).

    >>> st, row, fid = imu_row_from_json({"header": {"stamp": {"sec": 1, "nanosec": 5}, "frame_id": "/imu"},
    ...     "linear_acceleration": [0, 0, 9.8]})
    >>> st, row[7:10], row[10:], fid
    (1000000005, (0.0, 0.0, 9.8), (-1.0, -1.0, 0.0), '/imu')
    """
    nan = float("nan")
    o = _vec(obj.get("orientation"), "xyzw")
    w = _vec(obj.get("angular_velocity"), "xyz")
    a = _vec(obj.get("linear_acceleration"), "xyz")

    def cov0(key: str, present: bool) -> float:
        if not present:
            return -1.0
        c = obj.get(key)
        return float(c[0]) if isinstance(c, (list, tuple)) and c else 0.0

    row = (
        *(o or (nan,) * 4),
        *(w or (nan,) * 3),
        *(a or (nan,) * 3),
        cov0("orientation_covariance", o is not None),
        cov0("angular_velocity_covariance", w is not None),
        cov0("linear_acceleration_covariance", a is not None),
    )
    h = obj.get("header", {})
    fid = h.get("frame_id", "") if isinstance(h, Mapping) else ""
    return _stamp_ns(h), row, str(fid)


# ------------------------------------------------------------------------------------------ channels
class _Channel:
    """Decoding state of one candidate channel."""

    def __init__(self, topic: str, kind: str, decode: Callable[[bytes], Any]) -> None:
        self.topic = topic
        self.kind = kind  # "ros2" or "json"
        self.decode = decode
        self.failed: str | None = None


def _ros2_decoder(schema: Any) -> Callable[[bytes], Any]:
    """A CDR decoder for an Imu schema: mcap-ros2-support, else rosbags' typestore."""
    if schema.encoding == "ros2msg":
        try:
            from mcap_ros2.decoder import DecoderFactory

            dec = DecoderFactory().decoder_for("cdr", schema)
            if dec is not None:
                return dec
        except Exception:
            pass
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

    text = schema.data.decode("utf-8")
    store = get_typestore(Stores.EMPTY)
    if schema.encoding == "ros2idl":
        sep = "=" * 80 + "\n"
        typs: dict[str, Any] = {}
        if text.startswith(f"{sep}IDL: "):
            for part in text.split(sep)[1:]:
                typs.update(get_types_from_idl(part.split("\n", 1)[1]))
        else:
            typs.update(get_types_from_idl(text))
    else:
        typs = dict(get_types_from_msg(text, schema.name))
    store.register(typs)
    name = schema.name if "/msg/" in schema.name else schema.name.replace("/", "/msg/", 1)
    return lambda raw: store.deserialize_cdr(raw, name)


def _classify(channel: Any, schema: Any) -> tuple[str | None, str]:
    """("ros2" | "json" | "json?" | None, reason)."""
    enc = (channel.message_encoding or "").lower()
    sname = schema.name if schema is not None else ""
    is_imu_name = sname in IMU_TYPES or sname.endswith(("/Imu", ".Imu")) or sname == "Imu"
    if enc == "cdr":
        if schema is not None and sname in IMU_TYPES and schema.encoding in ("ros2msg", "ros2idl"):
            return "ros2", ""
        return None, f"cdr {sname or '(no schema)'}"
    if enc == "json":
        return ("json" if is_imu_name else "json?"), ""
    return None, f"{enc or '(no encoding)'} {sname}".strip()


def read(
    path: Path,
    *,
    topic: str | Sequence[str] | None = None,
    clock: str = "header",
    reference_frame: str = "ENU",
    allow_unsorted: bool = False,
) -> list[Stream]:
    """Read the IMU channels of a plain MCAP file, one stream per topic.

    Parameters
    ----------
    path
        The ``.mcap`` file.
    topic
        A topic or a list of topics (leading slash optional); default every IMU channel.
    clock
        ``"header"`` (``header.stamp``, default) or ``"log"`` (the MCAP message ``log_time``).
    reference_frame
        Earth frame of the orientation quaternions (``"ENU"`` by default, REP-145).
    allow_unsorted
        Sort samples whose times go backwards (reported) instead of raising.
    """
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader, make_reader

    where = str(path)
    clock = check_choice(clock, ("header", "log"), "clock", where)
    reference_frame = check_choice(reference_frame, REFERENCE_FRAMES, "reference_frame", where)
    wanted = None if topic is None else ([topic] if isinstance(topic, str) else list(topic))
    file_findings: list[Finding] = []
    channels: dict[int, _Channel | None] = {}
    state: _Channel | None
    skipped: dict[str, str] = {}
    arrays: dict[str, ImuArrays] = {}
    all_topics: dict[str, str] = {}
    truncated: str | None = None

    def match(t: str) -> bool:
        return wanted is None or any(t == w or t.lstrip("/") == str(w).lstrip("/") for w in wanted)

    with path.open("rb") as fh:
        try:
            reader = make_reader(fh)
        except (McapError, OSError, ValueError) as err:
            raise FormatError(
                describe(
                    "not a readable MCAP file",
                    file=path,
                    expected="an MCAP file",
                    found=f"{type(err).__name__}: {err}",
                )
            ) from err
        try:
            summary = reader.get_summary()
        except Exception as err:
            # no readable footer/summary (e.g. a truncated recording): read the records linearly
            summary = None
            fh.seek(0)
            reader = NonSeekingReader(fh)
            file_findings.append(
                Finding(
                    "info",
                    "no_summary",
                    f"MCAP summary unreadable ({type(err).__name__}); read linearly",
                    None,
                    where,
                )
            )
        topics_arg = None
        capacity: dict[int, int] = {}
        if summary is not None:
            for ch in summary.channels.values():
                sc = summary.schemas.get(ch.schema_id)
                all_topics[ch.topic] = sc.name if sc is not None else ch.message_encoding
            cand = []
            for ch in summary.channels.values():
                if not match(ch.topic):
                    continue
                kind, reason = _classify(ch, summary.schemas.get(ch.schema_id))
                if kind is None:
                    skipped[ch.topic] = reason
                else:
                    cand.append(ch.topic)
            topics_arg = cand
            if summary.statistics is not None:
                capacity = dict(summary.statistics.channel_message_counts)
        try:
            # the linear reader would sort everything in memory before yielding: keep file order and
            # sort each channel by log time afterwards (below), so complete chunks survive truncation
            messages = reader.iter_messages(topics=topics_arg, log_time_order=summary is not None)
            for schema, channel, message in messages:
                if channel.id in channels:
                    state = channels[channel.id]
                else:
                    all_topics.setdefault(
                        channel.topic, schema.name if schema is not None else channel.message_encoding
                    )
                    state = _open_channel(
                        channel, schema, skipped=skipped, findings=file_findings, where=where, match=match
                    )
                    channels[channel.id] = state
                if state is None or state.failed:
                    continue
                try:
                    obj = state.decode(message.data)
                    if state.kind == "ros2":
                        h = obj.header
                        st = h.stamp
                        o, w, a = obj.orientation, obj.angular_velocity, obj.linear_acceleration
                        stamp = int(st.sec) * 1_000_000_000 + int(st.nanosec)
                        row: tuple[float, ...] = (
                            o.x, o.y, o.z, o.w, w.x, w.y, w.z, a.x, a.y, a.z,
                            obj.orientation_covariance[0],
                            obj.angular_velocity_covariance[0],
                            obj.linear_acceleration_covariance[0],
                        )  # fmt: skip
                        fid = h.frame_id
                    else:
                        if state.kind == "json?":
                            if not looks_like_imu(obj):
                                skipped[channel.topic] = "json, not sensor_msgs/Imu-like"
                                channels[channel.id] = None
                                continue
                            state.kind = "json"
                        stamp, row, fid = imu_row_from_json(obj)
                except Exception as err:
                    state.failed = f"{type(err).__name__}: {str(err)[:160]}"
                    file_findings.append(
                        Finding(
                            "info",
                            "undecodable_channel",
                            f"channel {channel.topic!r} ({channel.message_encoding}) could not be "
                            f"decoded and was skipped: {state.failed}",
                            None,
                            where,
                        )
                    )
                    arrays.pop(channel.topic, None)
                    continue
                buf = arrays.get(channel.topic)
                if buf is None:
                    buf = arrays[channel.topic] = ImuArrays(capacity.get(channel.id, 1024))
                buf.add(stamp, int(message.log_time), row[:10], row[10:], fid)
        except (McapError, EOFError, OSError, ValueError) as err:
            truncated = f"{type(err).__name__}: {err}"
        except Exception as err:
            truncated = f"{type(err).__name__}: {err}"
    if summary is None:
        for buf in arrays.values():
            order = np.argsort(buf.logt[: buf.n], kind="stable")
            if np.any(order != np.arange(buf.n)):
                buf.stamp[: buf.n] = buf.stamp[: buf.n][order]
                buf.logt[: buf.n] = buf.logt[: buf.n][order]
                buf.vals[: buf.n] = buf.vals[: buf.n][order]
                rank = np.empty_like(order)
                rank[order] = np.arange(buf.n)
                for rows in buf.not_provided:
                    rows[:] = sorted(int(rank[r]) for r in rows)
    if truncated is not None:
        n_read = sum(b.n for b in arrays.values())
        if n_read == 0:
            raise FormatError(
                describe(
                    "cannot read the MCAP messages",
                    file=path,
                    expected="a complete MCAP file",
                    found=truncated,
                    fix="the file looks truncated or damaged; `mcap recover` can rebuild a readable file",
                )
            )
        file_findings.append(
            Finding(
                "warning",
                "truncated",
                f"reading stopped early ({truncated}); {n_read} IMU messages were read before that",
                n_read,
                where,
            )
        )
    if skipped:
        names = sorted(skipped)
        file_findings.append(
            Finding(
                "info",
                "skipped_channels",
                f"{len(names)} channels are not sensor_msgs/Imu and were skipped: "
                + ", ".join(names[:8])
                + (" ..." if len(names) > 8 else ""),
                len(names),
                where,
            )
        )
    if wanted is not None:
        for w in wanted:
            if not any(t == w or t.lstrip("/") == str(w).lstrip("/") for t in arrays):
                raise ParameterError(
                    describe(
                        "topic is not a readable IMU channel of this MCAP",
                        file=path,
                        field="topic",
                        expected="one of " + (", ".join(sorted(arrays)) or "(no IMU channels)"),
                        found=repr(w) + (f" (skipped: {skipped[w]})" if w in skipped else ""),
                    )
                )
    if not arrays:
        listing = ", ".join(f"{t} ({s})" for t, s in sorted(all_topics.items())[:30]) or "no channels"
        raise FormatError(
            describe(
                "no sensor_msgs/Imu channel in the MCAP file",
                file=path,
                field="topic",
                expected="a cdr channel with schema sensor_msgs/msg/Imu or a JSON channel of "
                "Imu-like objects",
                found=listing,
            )
        )
    out = []
    for t in sorted(arrays):
        out.append(
            imu_stream(
                arrays[t],
                name=t,
                source=where,
                fmt="mcap",
                clock=clock,
                reference_frame=reference_frame,
                allow_unsorted=allow_unsorted,
                findings=file_findings,
            )
        )
    return out


def _open_channel(
    channel: Any,
    schema: Any,
    *,
    skipped: dict[str, str],
    findings: list[Finding],
    where: str,
    match: Callable[[str], bool],
) -> _Channel | None:
    if not match(channel.topic):
        return None
    kind, reason = _classify(channel, schema)
    if kind is None:
        skipped[channel.topic] = reason
        return None
    if kind == "ros2":
        try:
            dec = _ros2_decoder(schema)
        except Exception as err:
            findings.append(
                Finding(
                    "info",
                    "undecodable_channel",
                    f"channel {channel.topic!r}: schema {schema.name!r} ({schema.encoding}) could not be "
                    f"parsed and the channel was skipped: {type(err).__name__}: {str(err)[:160]}",
                    None,
                    where,
                )
            )
            return None
        return _Channel(channel.topic, "ros2", dec)
    return _Channel(channel.topic, kind, json.loads)
