"""Reader for ROS bags through rosbags' ``AnyReader``: ROS1 ``.bag``, ROS2 bag folders (sqlite3
``.db3`` or ``.mcap`` storage) and single ROS2 storage files.

Every ``sensor_msgs/Imu`` topic becomes a stream (or the topics chosen with ``topic=``); the message
fields are mapped as in :mod:`msdata.io.imu` (REP-103 / REP-145: orientation reference ENU by default,
option ``reference_frame=``; covariance[0] = −1 = not provided; an all-zero quaternion means no
orientation; ``clock="header"`` or ``"log"``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from msdata.errors import Finding, FormatError, ParameterError, describe
from msdata.fileio import atomic_path
from msdata.findings import Code
from msdata.io._common import (
    Library,
    PathLike,
    check_choice,
    check_reference_frame,
    error_text,
    library_errors,
    same_topic,
    topic_list,
)
from msdata.io.imu import (
    CLOCKS,
    IMU_TYPES,
    ImuArrays,
    ImuFields,
    check_topics,
    extract_imu,
    imu_stream,
    merged_order,
    message_plan,
)
from msdata.io.registry import register

if TYPE_CHECKING:
    from msdata.stream import Stream

__all__ = ["READER", "RosbagOptions", "in_rosbag2_folder", "read", "sniff", "write_rosbag1"]

ROS1_MAGIC = b"#ROSBAG V"
SQLITE_MAGIC = b"SQLite format 3\x00"
MCAP_MAGIC = b"\x89MCAP0\r\n"


def in_rosbag2_folder(path: Path) -> bool:
    """Whether a storage file sits in a rosbag2 folder whose ``metadata.yaml`` lists it."""
    meta = path.parent / "metadata.yaml"
    if not meta.is_file():
        return False
    try:
        text = meta.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return False
    return "rosbag2_bagfile_information" in text and path.name in text


def sniff(path: Path, head: bytes, options: Mapping[str, Any]) -> bool:
    """ROS1 magic, a rosbag2 folder, a ``.db3`` SQLite file, or an MCAP file inside a rosbag2 folder."""
    if path.is_dir():
        return (path / "metadata.yaml").is_file()
    if head.startswith(ROS1_MAGIC):
        return True
    if head.startswith(SQLITE_MAGIC):
        return path.suffix == ".db3"
    if head.startswith(MCAP_MAGIC):
        return in_rosbag2_folder(path)
    return False


# ------------------------------------------------------------------------------------------ options
@dataclass(frozen=True)
class RosbagOptions:
    """Options of the ``rosbag`` reader."""

    topic: str | Sequence[str] | None = None
    """A topic or a list of topics (leading slash optional); default every sensor_msgs/Imu topic."""
    clock: str = "header"
    """``"header"`` (``header.stamp``) or ``"log"`` (the time the bag recorded the message)."""
    typestore: Any = "ros2_humble"
    """rosbags typestore for ROS2 bags without message definitions (before ROS2 Iron): a rosbags
    ``Stores`` name (``"ros2_foxy"``, ``"ros2_jazzy"`` ...) or a Typestore object."""
    reference_frame: str = "ENU"
    """Earth frame of the orientation quaternions: ``"ENU"`` (REP-145), ``"NWU"``, ``"NED"`` ..."""
    allow_unsorted: bool = False
    """Sort samples whose ``header.stamp`` goes backwards (a finding) instead of raising."""


def _checked(options: RosbagOptions, where: str) -> RosbagOptions:
    """The options with their values checked: canonical clock and frame, the typestore object."""
    return dataclasses.replace(
        options,
        clock=check_choice(options.clock, CLOCKS, "clock", where),
        typestore=_typestore(options.typestore, where),
        reference_frame=check_reference_frame(options.reference_frame, where),
        allow_unsorted=bool(options.allow_unsorted),
    )


def _typestore(value: Any, where: str) -> Any:
    from rosbags.typesys import Stores, get_typestore

    if not isinstance(value, str):
        return value  # a Typestore object
    names = [s.name.lower() for s in Stores]
    key = value.lower()
    if key not in names:
        raise ParameterError(
            describe(
                "unknown typestore",
                file=where,
                field="typestore",
                expected=" / ".join(names),
                found=repr(value),
            )
        )
    return get_typestore(Stores[key.upper()])


# ------------------------------------------------------------------------------------------- topics
def _select(conns: Sequence[Any], topic: str | Sequence[str] | None, where: str) -> dict[str, list[Any]]:
    """The connections of the wanted Imu topics, by topic (every Imu topic when ``topic`` is None)."""
    by_topic: dict[str, list[Any]] = {}
    for c in conns:
        by_topic.setdefault(c.topic, []).append(c)
    listing = ", ".join(f"{t} ({cs[0].msgtype})" for t, cs in sorted(by_topic.items())[:12])
    if len(by_topic) > 12:
        listing += f", ... ({len(by_topic)} topics)"
    imu_topics = [t for t, cs in sorted(by_topic.items()) if cs[0].msgtype in IMU_TYPES]
    wanted = topic_list(topic)
    if wanted is None:
        if not imu_topics:
            raise FormatError(
                describe(
                    "no sensor_msgs/Imu topic in the bag",
                    file=where,
                    field="topic",
                    expected="at least one topic of type sensor_msgs/msg/Imu",
                    found=listing or "no topics at all",
                )
            )
        return {t: by_topic[t] for t in imu_topics}
    sel = {}
    for w in wanted:
        t = _wanted_topic(by_topic, w, imu_topics, listing, where)
        sel[t] = by_topic[t]
    return sel


def _wanted_topic(
    by_topic: Mapping[str, list[Any]], wanted: str, imu_topics: list[str], listing: str, where: str
) -> str:
    """The bag's topic named ``wanted`` (leading slash optional), which must be an Imu topic."""
    hit = [t for t in by_topic if same_topic(t, wanted)]
    if not hit:
        raise ParameterError(
            describe(
                "topic not in the bag",
                file=where,
                field="topic",
                expected="one of " + (", ".join(imu_topics) or "(no Imu topics)"),
                found=f"{wanted!r}; the bag holds {listing}",
            )
        )
    t = hit[0]
    if by_topic[t][0].msgtype not in IMU_TYPES:
        raise ParameterError(
            describe(
                "topic is not sensor_msgs/Imu",
                file=where,
                field="topic",
                expected="a sensor_msgs/msg/Imu topic (" + (", ".join(imu_topics) or "none here") + ")",
                found=f"{t!r} of type {by_topic[t][0].msgtype}",
            )
        )
    return t


# ------------------------------------------------------------------------------------------- errors
def _rosbags_errors() -> tuple[type[BaseException], ...]:
    """The errors after which the bag is read again with the Imu topics' own definitions."""
    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag1 import ReaderError as Reader1Error
    from rosbags.rosbag2 import ReaderError as Reader2Error
    from rosbags.serde import SerdeError
    from rosbags.typesys import TypesysError

    return (AnyReaderError, Reader1Error, Reader2Error, SerdeError, TypesysError)


def _io_errors() -> tuple[type[BaseException], ...]:
    return (OSError, EOFError)


ROSBAGS = Library(("rosbags",), _io_errors)
"""rosbags: its own errors, I/O and decompression errors (bz2, lz4), and what it raises inside on
corrupt bags (its ``assert`` statements, ``struct`` errors, lookups of ids a damaged index points to)."""

_BAG_EXPECTED = "a readable ROS1 bag or ROS2 bag (rosbags)"


def _bag_fix(err: BaseException) -> str | None:
    low = (str(err).strip() or type(err).__name__).lower()
    if any(k in low for k in ("index", "truncat", "unexpected end", "could not read", "eof")):
        return "the bag looks truncated or unindexed: run `rosbag reindex` (ROS1) or re-record"
    if "no type definitions" in low or "typestore" in low:
        return "pass typestore=<name> (e.g. 'ros2_foxy') for the ROS distribution that recorded the bag"
    return None


@contextlib.contextmanager
def _bag_path(path: Path) -> Iterator[Path]:
    """AnyReader tells ROS1 from ROS2 by the ``.bag`` suffix: give ROS1 files without it a symlink."""
    if path.is_file() and path.suffix != ".bag":
        with path.open("rb") as fh:
            ros1 = fh.read(len(ROS1_MAGIC)) == ROS1_MAGIC
        if ros1:
            with tempfile.TemporaryDirectory(prefix="msdata-bag-") as d:
                link = Path(d) / (path.stem + ".bag")
                link.symlink_to(path.resolve())
                yield link
                return
    yield path


# ------------------------------------------------------------------------------------------- reader
def read(path: Path, options: RosbagOptions) -> list[Stream]:
    """Read the sensor_msgs/Imu topics of a ROS1 or ROS2 bag, one stream per topic.

    Parameters
    ----------
    path
        ROS1 ``.bag`` file, ROS2 bag folder (``metadata.yaml`` + storage), or one ``.db3``/``.mcap``
        storage file of a ROS2 bag.
    options
        :class:`RosbagOptions`.

    Returns
    -------
    list of Stream
        One stream per topic (named by the topic): acc (specific force, m/s², sensor frame), gyr
        (rad/s), quat (``reference_from_sensor``), extra ``log_minus_stamp`` (s).
    """
    opts = _checked(options, str(path))
    with (
        _bag_path(path) as bag,
        library_errors(path, ROSBAGS, "cannot read the bag (reading)", expected=_BAG_EXPECTED, fix=_bag_fix),
    ):
        try:
            return _read_any(path, bag, opts)
        except _rosbags_errors() as err:  # AnyReader cannot open the bag or register all its types
            return _read_subset(path, bag, opts, err)


def _read_any(path: Path, bag: Path, opts: RosbagOptions) -> list[Stream]:
    from rosbags.highlevel import AnyReader

    with AnyReader([bag], default_typestore=opts.typestore) as reader:
        fmt = "rosbag2" if reader.is2 else "rosbag1"
        sel = _select(reader.connections, opts.topic, str(path))
        collected = _collect(reader, sel, reader.deserialize)
    # the reader (and its message index) is closed before the streams are built
    return _streams(path, collected, fmt, opts)


def _read_subset(path: Path, bag: Path, opts: RosbagOptions, first: BaseException) -> list[Stream]:
    """Fallback when AnyReader cannot register every type of the bag (e.g. one broken definition of an
    unrelated topic): the low-level reader and the Imu topics' own definitions only. When that fails
    too, the error reports AnyReader's (the ``first``) error."""
    from rosbags.rosbag1 import Reader as Reader1
    from rosbags.rosbag2 import Reader as Reader2

    failed = "cannot read the bag (opening)"
    with library_errors(
        path,
        ROSBAGS,
        failed,
        expected=_BAG_EXPECTED,
        found=lambda _: error_text(first),
        fix=lambda _: _bag_fix(first),
    ):
        is1 = bag.suffix == ".bag"
        rd: Any = Reader1(bag) if is1 else Reader2(bag)
        with rd:
            sel = _select(rd.connections, opts.topic, str(path))
            collected = _collect(rd, sel, _own_deserializer(sel, opts.typestore, is1))
    note = Code.UNDECODABLE_CHANNEL.finding(
        f"the bag's message types could not all be registered ({type(first).__name__}: "
        f"{str(first)[:200]}); the Imu topics were read with their own definitions",
        None,
        str(path),
    )
    return _streams(path, collected, "rosbag1" if is1 else "rosbag2", opts, [note])


def _own_deserializer(sel: Mapping[str, list[Any]], default: Any, is1: bool) -> Callable[[bytes, str], Any]:
    """A deserializer knowing only the message definitions the selected connections carry."""
    from rosbags.interfaces import MessageDefinitionFormat
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

    typs: dict[str, Any] = {}
    for conns in sel.values():
        c = conns[0]
        if c.msgdef.format == MessageDefinitionFormat.MSG:
            typs.update(get_types_from_msg(c.msgdef.data, c.msgtype))
        elif c.msgdef.format == MessageDefinitionFormat.IDL:
            typs.update(get_types_from_idl(c.msgdef.data))
        else:
            typs.update(default.fielddefs)
    store = get_typestore(Stores.EMPTY)
    store.register(typs)
    return store.deserialize_ros1 if is1 else store.deserialize_cdr


def _collect(
    reader: Any, sel: Mapping[str, list[Any]], deser: Callable[[bytes, str], Any]
) -> dict[str, ImuArrays]:
    """Each selected topic's messages, deserialised into :class:`~msdata.io.imu.ImuArrays`."""
    collected = {}
    for t, conns in sel.items():
        msgs = ((deser(raw, c.msgtype), ts) for c, ts, raw in reader.messages(connections=conns))
        collected[t] = extract_imu(msgs, sum(c.msgcount for c in conns))
    return collected


def _streams(
    path: Path,
    collected: dict[str, ImuArrays],
    fmt: str,
    opts: RosbagOptions,
    findings: Sequence[Finding] = (),
) -> list[Stream]:
    """One stream per collected topic (the arrays are released as the streams are built)."""
    return [
        imu_stream(
            collected.pop(t),
            name=t,
            source=str(path),
            fmt=fmt,
            clock=opts.clock,
            reference_frame=opts.reference_frame,
            allow_unsorted=opts.allow_unsorted,
            findings=findings,
        )
        for t in list(collected)
    ]


# ------------------------------------------------------------------------------------------- writer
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

    check_topics(streams)
    store = get_typestore(Stores.ROS1_NOETIC)
    delay, data, stamps, frames = message_plan(streams, frame_id, log_delay_s)
    out = Path(path)
    with atomic_path(out) as tmp:
        tmp.unlink()
        w = Writer(tmp)
        if compression:
            w.set_compression(_compression(Writer, compression))
        w.open()
        try:
            conns = {t: w.add_connection(t, "sensor_msgs/msg/Imu", typestore=store) for t in streams}
            seq = dict.fromkeys(streams, 0)
            for log_ns, topic, i in merged_order(streams, delay):
                msg = _imu_message(store, data[topic], i, int(stamps[topic][i]), frames[topic], seq[topic])
                seq[topic] += 1
                w.write(conns[topic], log_ns, bytes(store.serialize_ros1(msg, "sensor_msgs/msg/Imu")))
        finally:
            w.close()
    return out


def _compression(writer: Any, compression: str) -> Any:
    """rosbags' chunk compression format for ``"bz2"`` or ``"lz4"``."""
    fmt = {"bz2": writer.CompressionFormat.BZ2, "lz4": writer.CompressionFormat.LZ4}.get(compression)
    if fmt is None:
        raise ParameterError(
            describe(
                "invalid compression",
                field="compression",
                expected="None, 'bz2' or 'lz4'",
                found=repr(compression),
            )
        )
    return fmt


def _imu_message(store: Any, fields: ImuFields, i: int, stamp_ns: int, frame_id: str, seq: int) -> Any:
    """Sample ``i`` as a ROS1 sensor_msgs/Imu message (covariance[0] only, −1 = not provided)."""
    T = store.types
    q, g, a, c0 = fields
    cov = np.zeros((3, 9))
    cov[:, 0] = c0[i]
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    return T["sensor_msgs/msg/Imu"](
        header=T["std_msgs/msg/Header"](
            seq=seq, stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec), frame_id=frame_id
        ),
        orientation=T["geometry_msgs/msg/Quaternion"](x=q[i, 0], y=q[i, 1], z=q[i, 2], w=q[i, 3]),
        orientation_covariance=cov[0],
        angular_velocity=T["geometry_msgs/msg/Vector3"](x=g[i, 0], y=g[i, 1], z=g[i, 2]),
        angular_velocity_covariance=cov[1],
        linear_acceleration=T["geometry_msgs/msg/Vector3"](x=a[i, 0], y=a[i, 1], z=a[i, 2]),
        linear_acceleration_covariance=cov[2],
    )


READER = register(
    "rosbag",
    "ROS1 .bag, ROS2 bag folder (.db3 / .mcap storage) with sensor_msgs/Imu topics (rosbags)",
    options=RosbagOptions,
    sniff=sniff,
    read=read,
    write=write_rosbag1,
    suffixes=(".bag", ".db3", ""),
    aliases=("bag", "ros", "ros1", "ros2", "rosbag1", "rosbag2", "db3"),
)
