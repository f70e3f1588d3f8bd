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
never stops the import. A file without a readable summary is read linearly; when reading stops early
(a truncated file), the complete chunks are kept. Conventions as in :mod:`msdata.io.imu`
(covariance[0] = −1 = not provided, leading slash of frame_id stripped, ``clock="header"`` or
``"log"``).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO

import numpy as np
from numpy.typing import NDArray

from msdata.errors import Finding, FormatError, ParameterError, describe
from msdata.fileio import atomic_path
from msdata.findings import Code
from msdata.io._common import (
    DecodeError,
    Failure,
    Library,
    PathLike,
    check_choice,
    check_reference_frame,
    library_errors,
    library_failure,
    same_topic,
    topic_list,
)
from msdata.io.imu import (
    CLOCKS,
    IMU_TYPES,
    ImuArrays,
    ImuFields,
    ImuRow,
    check_topics,
    imu_row,
    imu_row_from_json,
    imu_stream,
    looks_like_imu,
    merged_order,
    message_plan,
)
from msdata.io.registry import register
from msdata.io.rosbag import MCAP_MAGIC, in_rosbag2_folder

if TYPE_CHECKING:
    from msdata.stream import Stream

__all__ = ["READER", "McapOptions", "read", "sniff", "write_mcap"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class McapOptions:
    """Options of the ``mcap`` reader."""

    topic: str | Sequence[str] | None = None
    """A topic or a list of topics (leading slash optional); default every IMU channel."""
    clock: str = "header"
    """``"header"`` (``header.stamp``) or ``"log"`` (the MCAP message ``log_time``)."""
    reference_frame: str = "ENU"
    """Earth frame of the orientation quaternions (``"ENU"`` by default, REP-145)."""
    allow_unsorted: bool = False
    """Sort samples whose times go backwards (a finding) instead of raising."""


def sniff(path: Path, head: bytes, options: Mapping[str, Any]) -> bool:
    """An MCAP file (magic bytes) that is not the storage of a rosbag2 folder."""
    return not path.is_dir() and head.startswith(MCAP_MAGIC) and not in_rosbag2_folder(path)


# ------------------------------------------------------------------------------------ library errors
def _file_errors() -> tuple[type[BaseException], ...]:
    return (OSError, EOFError)


def _decode_errors() -> tuple[type[BaseException], ...]:
    return (DecodeError,)


MCAP = Library(("mcap", "zstandard"), _file_errors)
"""mcap reading a file: its own errors (``McapError``: bad magic, end of file, record lengths), I/O and
decompression errors (zstd, lz4), and what it raises inside on a damaged file (``struct`` and UTF-8
decoding, record ids that point nowhere)."""
DECODERS = Library(("mcap", "mcap_ros2", "rosbags", "json"), _decode_errors)
"""What decodes a channel's schema and messages: mcap-ros2-support (and its vendored schema parser),
rosbags' typestore, ``json``; and msdata's own :class:`~msdata.io._common.DecodeError` (a message that
is no sensor_msgs/Imu)."""


# ------------------------------------------------------------------------------------------- channels
class _Channel:
    """Decoding state of one candidate channel."""

    def __init__(self, topic: str, kind: str, decode: Callable[[bytes], Any]) -> None:
        self.topic = topic
        self.kind = kind  # "ros2", "json", or "json?" (taken if its first message looks like an Imu)
        self.decode = decode
        self.failed: str | None = None


def _ros2_decoder(schema: Any) -> Callable[[bytes], Any]:
    """A CDR decoder for an Imu schema: mcap-ros2-support, else rosbags' typestore."""
    if schema.encoding == "ros2msg":
        from mcap_ros2.decoder import DecoderFactory

        with library_failure(DECODERS):  # a schema mcap-ros2 cannot parse: try rosbags
            dec = DecoderFactory().decoder_for("cdr", schema)
            if dec is not None:
                return dec
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

    try:
        text = schema.data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise DecodeError(f"schema {schema.name!r} is not UTF-8 text: {err}") from err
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


# ------------------------------------------------------------------------------------------- scanning
class _Scan:
    """What reading one MCAP file collects: the IMU arrays by topic, the channels skipped and why, every
    channel's type (for error messages), findings about the file, and why reading stopped early."""

    def __init__(self, where: str, wanted: list[str] | None) -> None:
        self.where = where
        self.wanted = wanted
        self.findings: list[Finding] = []
        self.channels: dict[int, _Channel | None] = {}
        self.skipped: dict[str, str] = {}
        self.arrays: dict[str, ImuArrays] = {}
        self.all_topics: dict[str, str] = {}
        self.capacity: dict[int, int] = {}
        self.truncated: str | None = None

    def match(self, topic: str) -> bool:
        """Whether the ``topic=`` option asks for this channel's topic."""
        return self.wanted is None or any(same_topic(topic, w) for w in self.wanted)

    def plan(self, summary: Any) -> list[str] | None:
        """The topics to read, from the summary (``None``: no summary, every channel is looked at)."""
        if summary is None:
            return None
        for ch in summary.channels.values():
            sc = summary.schemas.get(ch.schema_id)
            self.all_topics[ch.topic] = sc.name if sc is not None else ch.message_encoding
        topics = []
        for ch in summary.channels.values():
            if not self.match(ch.topic):
                continue
            kind, reason = _classify(ch, summary.schemas.get(ch.schema_id))
            if kind is None:
                self.skipped[ch.topic] = reason
            else:
                topics.append(ch.topic)
        if summary.statistics is not None:
            self.capacity = dict(summary.statistics.channel_message_counts)
        return topics

    def collect(self, messages: Iterator[tuple[Any, Any, Any]]) -> None:
        """Decode the messages of the candidate channels into arrays; reading errors of the file stop
        the iteration (:attr:`truncated`), decoding errors skip their channel."""
        for schema, channel, message in self._until_error(messages):
            state = self._channel(schema, channel)
            if state is None or state.failed:
                continue
            row = self._row(state, channel, message.data)
            if row is None:
                continue
            buf = self.arrays.get(channel.topic)
            if buf is None:
                buf = self.arrays[channel.topic] = ImuArrays(self.capacity.get(channel.id, 1024))
            buf.add(int(message.log_time), row)

    def _until_error(self, messages: Iterator[tuple[Any, Any, Any]]) -> Iterator[tuple[Any, Any, Any]]:
        """The messages until the end of the file, or until mcap fails to read on (:attr:`truncated`)."""
        while True:
            with library_failure(MCAP) as failure:
                item = next(messages, None)
            if failure.error is not None:
                self.truncated = failure.text()
                return
            if item is None:
                return
            yield item

    def _channel(self, schema: Any, channel: Any) -> _Channel | None:
        """The decoding state of a message's channel (opened on its first message)."""
        if channel.id not in self.channels:
            kind = schema.name if schema is not None else channel.message_encoding
            self.all_topics.setdefault(channel.topic, kind)
            self.channels[channel.id] = self._open(channel, schema)
        return self.channels[channel.id]

    def _open(self, channel: Any, schema: Any) -> _Channel | None:
        if not self.match(channel.topic):
            return None
        kind, reason = _classify(channel, schema)
        if kind is None:
            self.skipped[channel.topic] = reason
            return None
        if kind != "ros2":
            return _Channel(channel.topic, kind, json.loads)
        with library_failure(DECODERS) as failure:
            return _Channel(channel.topic, "ros2", _ros2_decoder(schema))
        self._note(
            f"channel {channel.topic!r}: schema {schema.name!r} ({schema.encoding}) could not be "
            f"parsed and the channel was skipped: {_short(failure)}"
        )
        return None

    def _row(self, state: _Channel, channel: Any, data: bytes) -> ImuRow | None:
        """One message as an :data:`~msdata.io.imu.ImuRow`, or ``None`` (channel skipped or failed)."""
        with library_failure(DECODERS) as failure:
            obj = state.decode(data)
            if state.kind == "ros2":
                return imu_row(obj)
            if state.kind == "json?":
                if not looks_like_imu(obj):
                    self.skipped[channel.topic] = "json, not sensor_msgs/Imu-like"
                    self.channels[channel.id] = None
                    return None
                state.kind = "json"
            return imu_row_from_json(obj)
        state.failed = _short(failure)
        self._note(
            f"channel {channel.topic!r} ({channel.message_encoding}) could not be decoded and was "
            f"skipped: {state.failed}"
        )
        self.arrays.pop(channel.topic, None)
        return None

    def _note(self, message: str) -> None:
        self.findings.append(Code.UNDECODABLE_CHANNEL.finding(message, None, self.where))


def _short(failure: Failure) -> str:
    """``"TypeName: message"`` of a decoding failure, the message cut at 160 characters."""
    return f"{type(failure.error).__name__}: {str(failure.error)[:160]}"


# ------------------------------------------------------------------------------------------- reader
def read(path: Path, options: McapOptions) -> list[Stream]:
    """Read the IMU channels of a plain MCAP file, one stream per topic (sorted).

    Parameters
    ----------
    path
        The ``.mcap`` file.
    options
        :class:`McapOptions`.
    """
    where = str(path)
    clock = check_choice(options.clock, CLOCKS, "clock", where)
    reference_frame = check_reference_frame(options.reference_frame, where)
    scan = _Scan(where, topic_list(options.topic))
    with path.open("rb") as fh:
        reader, summary = _open(path, fh, scan.findings)
        topics = scan.plan(summary)
        # the linear reader would sort everything in memory before yielding: keep file order and
        # sort each channel by log time afterwards, so complete chunks survive truncation
        scan.collect(iter(reader.iter_messages(topics=topics, log_time_order=summary is not None)))
    if summary is None:
        for buf in scan.arrays.values():
            buf.sort_by_log_time()
    _report(path, scan)
    return [
        imu_stream(
            scan.arrays[t],
            name=t,
            source=where,
            fmt="mcap",
            clock=clock,
            reference_frame=reference_frame,
            allow_unsorted=options.allow_unsorted,
            findings=scan.findings,
        )
        for t in sorted(scan.arrays)
    ]


def _open(path: Path, fh: BinaryIO, findings: list[Finding]) -> tuple[Any, Any]:
    """(reader, summary): a seeking reader with the file's summary, or a linear reader when the summary
    cannot be read (a ``no_summary`` finding), e.g. in a recording cut short."""
    from mcap.reader import NonSeekingReader, make_reader

    with library_errors(path, MCAP, "not a readable MCAP file", expected="an MCAP file"):
        reader = make_reader(fh)
    with library_failure(MCAP) as failure:
        return reader, reader.get_summary()
    findings.append(
        Code.NO_SUMMARY.finding(
            f"MCAP summary unreadable ({type(failure.error).__name__}); read linearly",
            None,
            str(path),
        )
    )
    fh.seek(0)
    return NonSeekingReader(fh), None


def _report(path: Path, scan: _Scan) -> None:
    """Findings about the whole file (reading stopped early, channels skipped), and the errors: nothing
    readable, a wanted topic that is no readable IMU channel, no IMU channel at all."""
    if scan.truncated is not None:
        n_read = sum(b.n for b in scan.arrays.values())
        if n_read == 0:
            raise FormatError(
                describe(
                    "cannot read the MCAP messages",
                    file=path,
                    expected="a complete MCAP file",
                    found=scan.truncated,
                    fix="the file looks truncated or damaged; `mcap recover` can rebuild a readable file",
                )
            )
        scan.findings.append(
            Code.TRUNCATED.finding(
                f"reading stopped early ({scan.truncated}); {n_read} IMU messages were read before that",
                n_read,
                str(path),
            )
        )
    if scan.skipped:
        names = sorted(scan.skipped)
        scan.findings.append(
            Code.SKIPPED_CHANNELS.finding(
                f"{len(names)} channels are not sensor_msgs/Imu and were skipped: "
                + ", ".join(names[:8])
                + (" ..." if len(names) > 8 else ""),
                len(names),
                str(path),
            )
        )
    _check_topics(path, scan)


def _check_topics(path: Path, scan: _Scan) -> None:
    for w in scan.wanted or ():
        if not any(same_topic(t, w) for t in scan.arrays):
            raise ParameterError(
                describe(
                    "topic is not a readable IMU channel of this MCAP",
                    file=path,
                    field="topic",
                    expected="one of " + (", ".join(sorted(scan.arrays)) or "(no IMU channels)"),
                    found=repr(w) + (f" (skipped: {scan.skipped[w]})" if w in scan.skipped else ""),
                )
            )
    if not scan.arrays:
        listing = ", ".join(f"{t} ({s})" for t, s in sorted(scan.all_topics.items())[:30]) or "no channels"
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


# ------------------------------------------------------------------------------------------- writer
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


def _imu_dict(fields: ImuFields, i: int, st: int, frame: str) -> dict[str, Any]:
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
    check_topics(streams)
    if encoding not in ("ros2", "json"):
        raise ParameterError(
            describe("invalid encoding", field="encoding", expected="'ros2' or 'json'", found=repr(encoding))
        )
    comp = _compression(compression)
    plan = message_plan(streams, frame_id, log_delay_s)
    out = Path(path)
    with atomic_path(out) as tmp, tmp.open("wb") as fh:
        if encoding == "ros2":
            _write_cdr(fh, streams, plan, comp, chunk_size)
        else:
            _write_json(fh, streams, plan, comp, chunk_size)
    return out


def _compression(compression: str) -> Any:
    """mcap's chunk compression for ``"zstd"``, ``"lz4"`` or ``"none"``."""
    from mcap.writer import CompressionType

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
    return comp


_Plan = tuple[int, dict[str, ImuFields], dict[str, NDArray[np.int64]], dict[str, str]]


def _write_cdr(fh: BinaryIO, streams: Mapping[str, Stream], plan: _Plan, comp: Any, chunk_size: int) -> None:
    """CDR messages with a ros2msg schema (``mcap_ros2`` writer, profile ``ros2``); NaN stays NaN."""
    from mcap_ros2.writer import Writer as Ros2Writer
    from rosbags.typesys import Stores, get_typestore

    delay, data, stamps, frames = plan
    msgdef, _ = get_typestore(Stores.ROS2_HUMBLE).generate_msgdef("sensor_msgs/msg/Imu", ros_version=2)
    w2 = Ros2Writer(fh, compression=comp, chunk_size=chunk_size)
    schema = w2.register_msgdef("sensor_msgs/msg/Imu", msgdef)
    for log_ns, topic, i in merged_order(streams, delay):
        msg = _imu_dict(data[topic], i, int(stamps[topic][i]), frames[topic])
        for k in ("angular_velocity", "linear_acceleration"):
            msg[k] = {c: (float("nan") if v is None else v) for c, v in msg[k].items()}
        w2.write_message(topic, schema, msg, log_time=log_ns, publish_time=log_ns)
    w2.finish()


def _write_json(fh: BinaryIO, streams: Mapping[str, Stream], plan: _Plan, comp: Any, chunk_size: int) -> None:
    """JSON objects with a jsonschema schema named ``sensor_msgs/msg/Imu`` (``mcap`` writer); NaN is
    written as ``null``."""
    from mcap.writer import Writer as McapWriter

    delay, data, stamps, frames = plan
    w = McapWriter(fh, compression=comp, chunk_size=chunk_size)
    w.start(profile="", library="msdata")
    sid = w.register_schema(
        name="sensor_msgs/msg/Imu", encoding="jsonschema", data=json.dumps(_IMU_JSON_SCHEMA).encode()
    )
    chans = {t: w.register_channel(topic=t, message_encoding="json", schema_id=sid) for t in streams}
    seq = dict.fromkeys(streams, 0)
    for log_ns, topic, i in merged_order(streams, delay):
        payload = json.dumps(_imu_dict(data[topic], i, int(stamps[topic][i]), frames[topic]), allow_nan=False)
        w.add_message(
            channel_id=chans[topic],
            log_time=log_ns,
            data=payload.encode(),
            publish_time=log_ns,
            sequence=seq[topic],
        )
        seq[topic] += 1
    w.finish()


READER = register(
    "mcap",
    "plain MCAP file with sensor_msgs/Imu channels (ros2msg/CDR or JSON encoding)",
    options=McapOptions,
    sniff=sniff,
    read=read,
    write=write_mcap,
    suffixes=(".mcap",),
)
