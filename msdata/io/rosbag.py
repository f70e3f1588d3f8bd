"""Reader for ROS bags through rosbags' ``AnyReader``: ROS1 ``.bag``, ROS2 bag folders (sqlite3
``.db3`` or ``.mcap`` storage) and single ROS2 storage files.

Every ``sensor_msgs/Imu`` topic becomes a stream (or the topics chosen with ``topic=``).

Conventions (REP-103 / REP-145)
-------------------------------
- ``linear_acceleration``: specific force, m/s², gravity included, sensor frame (``header.frame_id``);
  ``angular_velocity``: rad/s; ``orientation``: quaternion x, y, z, w = ``reference_from_sensor``,
  reference ENU by default (REP-145; option ``reference_frame=``).
- ``*_covariance[0] == -1``: the quantity is not provided (→ ``None``, or NaN where only some messages
  lack it); an all-zero quaternion means no orientation.
- Times: ``clock="header"`` (default) uses ``header.stamp``, ``clock="log"`` the time the bag recorded
  the message. The difference log − header is kept as the extra ``log_minus_stamp`` (s).
- ``frame_id`` has its leading slash stripped (ROS1 tf prefixes).
"""

from __future__ import annotations

import contextlib
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata.errors import Finding, FormatError, MsdataError, ParameterError, describe
from msdata.io._common import check_choice
from msdata.stream import REFERENCE_FRAMES

if TYPE_CHECKING:
    from msdata.stream import Stream

__all__ = ["IMU_TYPES", "ImuArrays", "extract_imu", "imu_stream", "in_rosbag2_folder", "read", "sniff"]

IMU_TYPES = ("sensor_msgs/msg/Imu", "sensor_msgs/Imu")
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


# ------------------------------------------------------------------------------------------- arrays
class ImuArrays:
    """sensor_msgs/Imu fields of one topic collected into preallocated numpy arrays (grown if needed).

    ``vals`` columns: orientation x y z w, angular velocity x y z, linear acceleration x y z. The
    covariance[0] values are not stored: only the rows where one is −1 ("not provided"), per quantity,
    and whether any orientation covariance[0] is non-zero. This keeps the buffer at 96 bytes a message.
    """

    def __init__(self, capacity: int) -> None:
        cap = max(int(capacity), 1)
        self.stamp = np.empty(cap, dtype=np.int64)
        self.logt = np.empty(cap, dtype=np.int64)
        self.vals = np.empty((cap, 10), dtype=np.float64)
        self.n = 0
        self.frame_ids: dict[str, int] = {}
        self.not_provided: tuple[list[int], list[int], list[int]] = ([], [], [])
        self.orientation_cov_nonzero = False

    def grow(self) -> None:
        """Double the capacity."""
        m = 2 * self.stamp.size
        self.stamp = np.resize(self.stamp, m)
        self.logt = np.resize(self.logt, m)
        self.vals = np.resize(self.vals, (m, 10))

    def add(
        self, stamp_ns: int, log_ns: int, row: Sequence[float], cov0: Sequence[float], frame_id: str
    ) -> None:
        """Append one message: header stamp (ns), log time (ns), the 10 values, the 3 covariance[0]."""
        i = self.n
        if i == self.stamp.size:
            self.grow()
        self.stamp[i] = stamp_ns
        self.logt[i] = log_ns
        self.vals[i] = row
        self.n = i + 1
        self.frame_ids[frame_id] = self.frame_ids.get(frame_id, 0) + 1
        c_o, c_w, c_a = cov0
        if c_o:
            if c_o == -1.0:
                self.not_provided[0].append(i)
            else:
                self.orientation_cov_nonzero = True
        if c_w == -1.0:
            self.not_provided[1].append(i)
        if c_a == -1.0:
            self.not_provided[2].append(i)

    def release(self) -> None:
        """Drop the buffers (after their contents were copied out)."""
        self.stamp = np.empty(0, dtype=np.int64)
        self.logt = np.empty(0, dtype=np.int64)
        self.vals = np.empty((0, 10), dtype=np.float64)
        self.n = 0


def extract_imu(messages: Iterator[tuple[Any, int]], capacity: int) -> ImuArrays:
    """Collect deserialised Imu messages ``(message, log_time_ns)`` into :class:`ImuArrays`.

    The loop writes straight into the preallocated arrays (no per-message Python containers).
    """
    out = ImuArrays(capacity)
    stamp, logt, vals = out.stamp, out.logt, out.vals
    cap = stamp.size
    frames = out.frame_ids
    miss_o, miss_w, miss_a = out.not_provided
    cov_nonzero = False
    i = 0
    for m, log_ns in messages:
        if i == cap:
            out.n = i
            out.grow()
            stamp, logt, vals = out.stamp, out.logt, out.vals
            cap = stamp.size
        h = m.header
        st = h.stamp
        o = m.orientation
        w = m.angular_velocity
        a = m.linear_acceleration
        stamp[i] = st.sec * 1_000_000_000 + st.nanosec
        logt[i] = log_ns
        vals[i] = (o.x, o.y, o.z, o.w, w.x, w.y, w.z, a.x, a.y, a.z)
        c = m.orientation_covariance[0]
        if c:
            if c == -1.0:
                miss_o.append(i)
            else:
                cov_nonzero = True
        if m.angular_velocity_covariance[0] == -1.0:
            miss_w.append(i)
        if m.linear_acceleration_covariance[0] == -1.0:
            miss_a.append(i)
        fid = h.frame_id
        frames[fid] = frames.get(fid, 0) + 1
        i += 1
    out.n = i
    out.orientation_cov_nonzero = cov_nonzero
    return out


def imu_stream(
    arrays: ImuArrays,
    *,
    name: str,
    source: str,
    fmt: str,
    clock: str,
    reference_frame: str,
    allow_unsorted: bool,
    findings: Sequence[Finding] = (),
    log: Sequence[str] = (),
) -> Stream:
    """Build the stream of one Imu topic from its arrays (shared by the bag and MCAP readers)."""
    from msdata.stream import build_stream

    n = arrays.n
    stamp, logt, v = arrays.stamp[:n], arrays.logt[:n], arrays.vals[:n]
    frame_counts = dict(arrays.frame_ids)
    not_provided = arrays.not_provided
    cov_nonzero = arrays.orientation_cov_nonzero
    fnd = list(findings)
    lg = list(log)
    if n == 0:
        raise FormatError(
            describe(
                "topic has no messages",
                file=source,
                field=name,
                expected="at least one sensor_msgs/Imu message",
                found="0",
            )
        )
    if n < arrays.stamp.size:  # over-allocated: keep exact-size copies
        stamp, logt = stamp.copy(), logt.copy()
    parts: dict[str, NDArray[np.float64] | None] = {
        "orientation": np.ascontiguousarray(v[:, 0:4]),
        "angular_velocity": np.ascontiguousarray(v[:, 4:7]),
        "linear_acceleration": np.ascontiguousarray(v[:, 7:10]),
    }
    del v
    arrays.release()  # the (n, 13) buffer is no longer needed: keep the peak memory low
    for key, rows in zip(list(parts), not_provided, strict=True):
        arr = parts[key]
        if len(rows) == n:
            parts[key] = None
            lg.append(f"{key}: covariance[0] = -1 in every message (not provided)")
        elif rows and arr is not None:
            arr[np.asarray(rows, dtype=np.intp)] = np.nan
            fnd.append(
                Finding(
                    "warning",
                    "not_provided",
                    f"{key} is marked not provided (covariance[0] = -1) in {len(rows)} messages",
                    len(rows),
                    source,
                )
            )
    q = parts["orientation"]
    constant = q is not None and n > 1 and not cov_nonzero and not not_provided[0]
    if constant and q is not None and np.all(q[:, 3] == 1.0) and not np.any(q[:, :3]):
        fnd.append(
            Finding(
                "warning",
                "orientation_constant",
                "orientation is the identity quaternion with zero covariance in every message: the "
                "driver probably does not estimate orientation",
                int(stamp.size),
                source,
            )
        )
    frame_ids: dict[str, int] = {}
    for f, c in frame_counts.items():
        frame_ids[f.lstrip("/")] = frame_ids.get(f.lstrip("/"), 0) + c
    frame_id = max(frame_ids, key=lambda k: frame_ids[k]) if frame_ids else ""
    if any(f.startswith("/") for f in frame_counts):
        lg.append("frame_id: leading slash stripped")
    if len(frame_ids) > 1:
        fnd.append(
            Finding(
                "warning",
                "frame_id_changes",
                "messages carry several frame ids: " + ", ".join(f"{k!r} ×{c}" for k, c in frame_ids.items()),
                len(frame_ids),
                source,
            )
        )
    if clock == "header":
        if np.all(stamp == 0):
            raise FormatError(
                describe(
                    "header stamps are all zero",
                    file=source,
                    field=f"{name} header.stamp",
                    expected="time stamps set by the driver",
                    found="0 in every message",
                    fix="read with clock='log' (CLI: --clock log) to use the record times",
                )
            )
        t_ns = stamp
        clock_name = "header.stamp"
    else:
        t_ns = logt
        clock_name = "log_time"
    off = (logt - stamp).astype(np.float64) / 1e9
    if np.any(stamp != 0):
        lg.append(
            f"log time − header.stamp: median {1e3 * float(np.median(off)):.3f} ms "
            f"(min {1e3 * float(off.min()):.3f}, max {1e3 * float(off.max()):.3f})"
        )
    lg.append(f"times from {clock_name}")
    return build_stream(
        name=name,
        t_ns=t_ns,
        acc=parts["linear_acceleration"],
        gyr=parts["angular_velocity"],
        quat=q,
        quat_order="xyzw",
        allow_unsorted=allow_unsorted,
        findings=fnd,
        log=lg,
        extras={"log_minus_stamp": off},
        extras_units={"log_minus_stamp": "s"},
        source=source,
        format=fmt,
        device=name,
        frame_id=frame_id,
        clock=clock_name,
        nominal_rate_hz=None,
        reference_frame=reference_frame if q is not None else "unknown",
        sensor_axes="FLU",
    )


# ------------------------------------------------------------------------------------------- reader
@dataclass(frozen=True)
class _Options:
    topic: str | Sequence[str] | None
    clock: str
    default_typestore: Any
    reference_frame: str
    allow_unsorted: bool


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


def _select(conns: Sequence[Any], topic: str | Sequence[str] | None, where: str) -> dict[str, list[Any]]:
    by_topic: dict[str, list[Any]] = {}
    for c in conns:
        by_topic.setdefault(c.topic, []).append(c)
    listing = ", ".join(f"{t} ({cs[0].msgtype})" for t, cs in sorted(by_topic.items())[:12])
    if len(by_topic) > 12:
        listing += f", ... ({len(by_topic)} topics)"
    imu_topics = [t for t, cs in sorted(by_topic.items()) if cs[0].msgtype in IMU_TYPES]
    if topic is None:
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
    wanted = [topic] if isinstance(topic, str) else list(topic)
    sel = {}
    for w in wanted:
        hit = [t for t in by_topic if t == w or t.lstrip("/") == str(w).lstrip("/")]
        if not hit:
            raise ParameterError(
                describe(
                    "topic not in the bag",
                    file=where,
                    field="topic",
                    expected="one of " + (", ".join(imu_topics) or "(no Imu topics)"),
                    found=f"{w!r}; the bag holds {listing}",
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
        sel[t] = by_topic[t]
    return sel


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


def _rosbags_errors() -> tuple[type[BaseException], ...]:
    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag1 import ReaderError as Reader1Error
    from rosbags.rosbag2 import ReaderError as Reader2Error
    from rosbags.serde import SerdeError
    from rosbags.typesys import TypesysError

    return (AnyReaderError, Reader1Error, Reader2Error, SerdeError, TypesysError)


def _bag_error(path: Path, err: BaseException, during: str) -> FormatError:
    msg = str(err).strip() or type(err).__name__
    fix = None
    low = msg.lower()
    if any(k in low for k in ("index", "truncat", "unexpected end", "could not read", "eof")):
        fix = "the bag looks truncated or unindexed: run `rosbag reindex` (ROS1) or re-record"
    elif "no type definitions" in low or "typestore" in low:
        fix = "pass typestore=<name> (e.g. 'ros2_foxy') for the ROS distribution that recorded the bag"
    return FormatError(
        describe(
            f"cannot read the bag ({during})",
            file=path,
            expected="a readable ROS1 bag or ROS2 bag (rosbags)",
            found=f"{type(err).__name__}: {msg}",
            fix=fix,
        )
    )


def read(
    path: Path,
    *,
    topic: str | Sequence[str] | None = None,
    clock: str = "header",
    typestore: Any = "ros2_humble",
    reference_frame: str = "ENU",
    allow_unsorted: bool = False,
) -> list[Stream]:
    """Read the sensor_msgs/Imu topics of a ROS1 or ROS2 bag, one stream per topic.

    Parameters
    ----------
    path
        ROS1 ``.bag`` file, ROS2 bag folder (``metadata.yaml`` + storage), or one ``.db3``/``.mcap``
        storage file of a ROS2 bag.
    topic
        A topic or a list of topics (leading slash optional); default every sensor_msgs/Imu topic.
    clock
        ``"header"`` (``header.stamp``, default) or ``"log"`` (the bag's record time).
    typestore
        rosbags typestore used when a ROS2 bag carries no message definitions (before ROS2 Iron),
        e.g. ``"ros2_humble"`` (default), ``"ros2_foxy"``, ``"ros2_jazzy"``; or a Typestore object.
    reference_frame
        Earth frame of the orientation quaternions: ``"ENU"`` (REP-145, default), ``"NWU"``, ``"NED"``.
    allow_unsorted
        Sort samples whose ``header.stamp`` goes backwards (reported) instead of raising.

    Returns
    -------
    list of Stream
        One stream per topic (named by the topic): acc (specific force, m/s², sensor frame), gyr
        (rad/s), quat (``reference_from_sensor``), extra ``log_minus_stamp`` (s).
    """
    where = str(path)
    opts = _Options(
        topic=topic,
        clock=check_choice(clock, ("header", "log"), "clock", where),
        default_typestore=_typestore(typestore, where),
        reference_frame=check_choice(reference_frame, REFERENCE_FRAMES, "reference_frame", where),
        allow_unsorted=bool(allow_unsorted),
    )
    errors = _rosbags_errors()
    with _bag_path(path) as bag:
        try:
            return _read_any(path, bag, opts)
        except MsdataError:
            raise
        except errors as err:
            first = _bag_error(path, err, "opening")
            try:
                return _read_subset(path, bag, opts, err)
            except MsdataError:
                raise
            except Exception:  # report the first (AnyReader) error
                raise first from err
        except (OSError, EOFError, ValueError, KeyError, IndexError, RuntimeError, AssertionError) as err:
            raise _bag_error(path, err, "reading") from err


def _read_any(path: Path, bag: Path, opts: _Options) -> list[Stream]:
    from rosbags.highlevel import AnyReader

    with AnyReader([bag], default_typestore=opts.default_typestore) as reader:
        fmt = "rosbag2" if reader.is2 else "rosbag1"
        sel = _select(reader.connections, opts.topic, str(path))
        deser = reader.deserialize
        collected = {}
        for t, conns in sel.items():
            msgs = ((deser(raw, c.msgtype), ts) for c, ts, raw in reader.messages(connections=conns))
            collected[t] = extract_imu(msgs, sum(c.msgcount for c in conns))
    # the reader (and its message index) is closed before the streams are built
    return [
        imu_stream(
            collected.pop(t),
            name=t,
            source=str(path),
            fmt=fmt,
            clock=opts.clock,
            reference_frame=opts.reference_frame,
            allow_unsorted=opts.allow_unsorted,
        )
        for t in list(collected)
    ]


def _read_subset(path: Path, bag: Path, opts: _Options, first_error: BaseException) -> list[Stream]:
    """Fallback when AnyReader cannot register every type of the bag (e.g. one broken definition of an
    unrelated topic): read with the low-level reader and the Imu topics' own definitions only."""
    from rosbags.interfaces import MessageDefinitionFormat
    from rosbags.rosbag1 import Reader as Reader1
    from rosbags.rosbag2 import Reader as Reader2
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

    is1 = bag.suffix == ".bag"
    rd: Any = Reader1(bag) if is1 else Reader2(bag)
    with rd:
        sel = _select(rd.connections, opts.topic, str(path))
        typs: dict[str, Any] = {}
        for conns in sel.values():
            c = conns[0]
            if c.msgdef.format == MessageDefinitionFormat.MSG:
                typs.update(get_types_from_msg(c.msgdef.data, c.msgtype))
            elif c.msgdef.format == MessageDefinitionFormat.IDL:
                typs.update(get_types_from_idl(c.msgdef.data))
            else:
                typs.update(opts.default_typestore.fielddefs)
        store = get_typestore(Stores.EMPTY)
        store.register(typs)
        deser: Callable[[bytes, str], Any] = store.deserialize_ros1 if is1 else store.deserialize_cdr
        note = Finding(
            "info",
            "undecodable_channel",
            f"the bag's message types could not all be registered ({type(first_error).__name__}: "
            f"{str(first_error)[:200]}); the Imu topics were read with their own definitions",
            None,
            str(path),
        )
        out = []
        for t, conns in sel.items():
            msgs = ((deser(raw, c.msgtype), ts) for c, ts, raw in rd.messages(connections=conns))
            arrays = extract_imu(msgs, sum(c.msgcount for c in conns))
            out.append(
                imu_stream(
                    arrays,
                    name=t,
                    source=str(path),
                    fmt="rosbag1" if is1 else "rosbag2",
                    clock=opts.clock,
                    reference_frame=opts.reference_frame,
                    allow_unsorted=opts.allow_unsorted,
                    findings=[note],
                )
            )
        return out
