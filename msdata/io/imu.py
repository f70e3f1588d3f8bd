"""``sensor_msgs/Imu`` messages, shared by the ROS bag and MCAP readers: from a decoded message (rosbags
or mcap-ros2 object, or a JSON object) to one row, rows into preallocated arrays, arrays to a stream.

Conventions (REP-103 / REP-145)
-------------------------------
- ``linear_acceleration``: specific force, m/s², gravity included, sensor frame (``header.frame_id``);
  ``angular_velocity``: rad/s; ``orientation``: quaternion x, y, z, w = ``reference_from_sensor``.
- ``*_covariance[0] == -1``: the quantity is not provided (→ ``None``, or NaN where only some messages
  lack it).
- Times: ``clock="header"`` uses ``header.stamp``, ``clock="log"`` the time the bag or MCAP file
  recorded the message. The difference log − header is kept as the extra ``log_minus_stamp`` (s).
- ``frame_id`` has its leading slash stripped (ROS1 tf prefixes); the most frequent one is used.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata._arrays import finite_rows
from msdata.errors import Finding, FormatError, ParameterError, describe
from msdata.findings import Code
from msdata.io._common import DecodeError, absolute_ns

if TYPE_CHECKING:
    from msdata.stream import Stream

__all__ = [
    "CLOCKS",
    "IMU_TYPES",
    "ImuArrays",
    "ImuFields",
    "ImuRow",
    "check_topics",
    "extract_imu",
    "imu_row",
    "imu_row_from_json",
    "imu_stream",
    "looks_like_imu",
    "merged_order",
    "message_plan",
]

IMU_TYPES = ("sensor_msgs/msg/Imu", "sensor_msgs/Imu")
"""Message type names of ``sensor_msgs/Imu`` (ROS2 / ROS1 spelling)."""

CLOCKS = ("header", "log")
"""Values of the ``clock`` option: ``header.stamp`` or the record (log) time."""

FloatArray = NDArray[np.float64]

ImuFields = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]
"""What a writer sends of a stream: quaternions x y z w (zeros for none), angular velocity,
acceleration (zeros for none), covariance[0] of each quantity (−1: not provided), shapes (n, 4), (n, 3),
(n, 3), (n, 3)."""

ImuRow = tuple[int, tuple[float, ...], tuple[float, float, float], str]
"""One message: header stamp (ns), the 10 values (orientation x y z w, angular velocity x y z, linear
acceleration x y z), covariance[0] of orientation, angular velocity and linear acceleration, frame id."""


# ------------------------------------------------------------------------------------------------ rows
def imu_row(m: Any) -> ImuRow:
    """The :data:`ImuRow` of a deserialised sensor_msgs/Imu (a rosbags or mcap-ros2 message object).

    A message without the fields of sensor_msgs/Imu (a custom schema under that name) is an
    :class:`~msdata.io._common.DecodeError`.
    """
    try:
        h = m.header
        st = h.stamp
        o, w, a = m.orientation, m.angular_velocity, m.linear_acceleration
        return (
            int(st.sec) * 1_000_000_000 + int(st.nanosec),
            (o.x, o.y, o.z, o.w, w.x, w.y, w.z, a.x, a.y, a.z),
            (
                m.orientation_covariance[0],
                m.angular_velocity_covariance[0],
                m.linear_acceleration_covariance[0],
            ),
            h.frame_id,
        )
    except AttributeError as err:  # the library's message object lacks an Imu field
        raise DecodeError(f"not a sensor_msgs/Imu message: {err}") from err


def _number(x: Any) -> float:
    try:
        return float(x)
    except (TypeError, ValueError, OverflowError):
        raise DecodeError(f"not a number: {x!r}") from None


def _num(x: Any) -> float:
    return float("nan") if x is None else _number(x)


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
        return _integer(sec) * 1_000_000_000 + _integer(nsec)
    if isinstance(st, (int, float)):
        return _integer(st * 1e9, rounded=True)
    return 0


def _integer(x: Any, *, rounded: bool = False) -> int:
    try:
        return round(x) if rounded else int(x)
    except (TypeError, ValueError, OverflowError):
        raise DecodeError(f"not an integer: {x!r}") from None


def looks_like_imu(obj: Any) -> bool:
    """Whether a decoded JSON object looks like a sensor_msgs/Imu message."""
    return isinstance(obj, Mapping) and any(
        _vec(obj.get(k), "xyz") is not None for k in ("linear_acceleration", "angular_velocity")
    )


def imu_row_from_json(obj: Any) -> ImuRow:
    """The :data:`ImuRow` of a JSON sensor_msgs/Imu object (vectors as objects or lists).

    A missing vector counts as "not provided" (covariance[0] = −1); what is not a JSON object, or a value
    that is no number, is a :class:`~msdata.io._common.DecodeError`.

    >>> st, vals, cov0, fid = imu_row_from_json({"header": {"stamp": {"sec": 1, "nanosec": 5},
    ...     "frame_id": "/imu"}, "linear_acceleration": [0, 0, 9.8]})
    >>> st, vals[7:10], cov0, fid
    (1000000005, (0.0, 0.0, 9.8), (-1.0, -1.0, 0.0), '/imu')
    """
    if not isinstance(obj, Mapping):
        raise DecodeError(f"not a JSON object: {type(obj).__name__}")
    nan = float("nan")
    o = _vec(obj.get("orientation"), "xyzw")
    w = _vec(obj.get("angular_velocity"), "xyz")
    a = _vec(obj.get("linear_acceleration"), "xyz")

    def cov0(key: str, present: bool) -> float:
        if not present:
            return -1.0
        c = obj.get(key)
        return _number(c[0]) if isinstance(c, (list, tuple)) and c else 0.0

    vals = (*(o or (nan,) * 4), *(w or (nan,) * 3), *(a or (nan,) * 3))
    covs = (
        cov0("orientation_covariance", o is not None),
        cov0("angular_velocity_covariance", w is not None),
        cov0("linear_acceleration_covariance", a is not None),
    )
    h = obj.get("header", {})
    fid = h.get("frame_id", "") if isinstance(h, Mapping) else ""
    return _stamp_ns(h), vals, covs, str(fid)


# ---------------------------------------------------------------------------------------------- arrays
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

    def add(self, log_ns: int, row: ImuRow) -> None:
        """Append one message: its log (record) time, ns, and its :data:`ImuRow`."""
        stamp_ns, vals, (c_o, c_w, c_a), frame_id = row
        i = self.n
        if i == self.stamp.size:
            self.grow()
        self.stamp[i] = stamp_ns
        self.logt[i] = log_ns
        self.vals[i] = vals
        self.n = i + 1
        self.frame_ids[frame_id] = self.frame_ids.get(frame_id, 0) + 1
        if c_o:
            if c_o == -1.0:
                self.not_provided[0].append(i)
            else:
                self.orientation_cov_nonzero = True
        if c_w == -1.0:
            self.not_provided[1].append(i)
        if c_a == -1.0:
            self.not_provided[2].append(i)

    def sort_by_log_time(self) -> None:
        """Put the messages in log-time order (stable), e.g. after reading a file linearly."""
        n = self.n
        order = np.argsort(self.logt[:n], kind="stable")
        if not np.any(order != np.arange(n)):
            return
        self.stamp[:n] = self.stamp[:n][order]
        self.logt[:n] = self.logt[:n][order]
        self.vals[:n] = self.vals[:n][order]
        rank = np.empty_like(order)
        rank[order] = np.arange(n)
        for rows in self.not_provided:
            rows[:] = sorted(int(rank[r]) for r in rows)

    def release(self) -> None:
        """Drop the buffers (after their contents were copied out)."""
        self.stamp = np.empty(0, dtype=np.int64)
        self.logt = np.empty(0, dtype=np.int64)
        self.vals = np.empty((0, 10), dtype=np.float64)
        self.n = 0


def extract_imu(messages: Iterable[tuple[Any, int]], capacity: int) -> ImuArrays:
    """Collect deserialised Imu messages ``(message, log_time_ns)`` into :class:`ImuArrays`."""
    out = ImuArrays(capacity)
    add = out.add
    for m, log_ns in messages:
        add(log_ns, imu_row(m))
    return out


# ---------------------------------------------------------------------------------------------- stream
@dataclass(frozen=True)
class _Quantities:
    """The arrays of one topic after "not provided" was applied (``None``: in no message)."""

    quat: FloatArray | None
    gyr: FloatArray | None
    acc: FloatArray | None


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
    """Build the stream of one Imu topic from its arrays (the bag and MCAP readers' last step):
    quantities ("not provided" masked), a constant orientation flagged, the frame id, the clock."""
    from msdata.stream import build_stream

    n = arrays.n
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
    fnd, lg = list(findings), list(log)
    stamp, logt = arrays.stamp[:n], arrays.logt[:n]
    if n < arrays.stamp.size:  # over-allocated: keep exact-size copies
        stamp, logt = stamp.copy(), logt.copy()
    frame_counts = dict(arrays.frame_ids)
    q = _quantities(arrays, source, fnd, lg)  # releases the buffers
    frame_id = _frame_id(frame_counts, source, fnd, lg)
    t_ns, clock_name, off = _clock(stamp, logt, clock, name, source, lg)
    return build_stream(
        name=name,
        t_ns=t_ns,
        acc=q.acc,
        gyr=q.gyr,
        quat=q.quat,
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
        reference_frame=reference_frame if q.quat is not None else "unknown",
        sensor_axes="FLU",
    )


def _quantities(arrays: ImuArrays, source: str, findings: list[Finding], log: list[str]) -> _Quantities:
    """Orientation, angular velocity and acceleration with "not provided" applied (all messages:
    ``None``; some: NaN rows and a ``not_provided`` finding); a constant identity orientation flagged.
    The arrays' buffers are released."""
    n = arrays.n
    v = arrays.vals[:n]
    parts: dict[str, FloatArray | None] = {
        "orientation": np.ascontiguousarray(v[:, 0:4]),
        "angular_velocity": np.ascontiguousarray(v[:, 4:7]),
        "linear_acceleration": np.ascontiguousarray(v[:, 7:10]),
    }
    del v
    not_provided, cov_nonzero = arrays.not_provided, arrays.orientation_cov_nonzero
    arrays.release()  # the (n, 10) buffer is no longer needed: keep the peak memory low
    for key, rows in zip(list(parts), not_provided, strict=True):
        arr = parts[key]
        if len(rows) == n:
            parts[key] = None
            log.append(f"{key}: covariance[0] = -1 in every message (not provided)")
        elif rows and arr is not None:
            arr[np.asarray(rows, dtype=np.intp)] = np.nan
            findings.append(
                Code.NOT_PROVIDED.finding(
                    f"{key} is marked not provided (covariance[0] = -1) in {len(rows)} messages",
                    len(rows),
                    source,
                )
            )
    q = parts["orientation"]
    if q is not None and n > 1 and not cov_nonzero and not not_provided[0]:
        _flag_identity(q, source, findings)
    return _Quantities(q, parts["angular_velocity"], parts["linear_acceleration"])


def _flag_identity(q: FloatArray, source: str, findings: list[Finding]) -> None:
    """An identity quaternion in every message (with zero covariance): the ``orientation_constant``
    warning."""
    if np.all(q[:, 3] == 1.0) and not np.any(q[:, :3]):
        findings.append(
            Code.ORIENTATION_CONSTANT.finding(
                "orientation is the identity quaternion with zero covariance in every message: the "
                "driver probably does not estimate orientation",
                int(q.shape[0]),
                source,
            )
        )


def _frame_id(counts: Mapping[str, int], source: str, findings: list[Finding], log: list[str]) -> str:
    """The most frequent frame id (leading slash stripped); several are a ``frame_id_changes`` warning."""
    frame_ids: dict[str, int] = {}
    for f, c in counts.items():
        frame_ids[f.lstrip("/")] = frame_ids.get(f.lstrip("/"), 0) + c
    frame_id = max(frame_ids, key=lambda k: frame_ids[k]) if frame_ids else ""
    if any(f.startswith("/") for f in counts):
        log.append("frame_id: leading slash stripped")
    if len(frame_ids) > 1:
        findings.append(
            Code.FRAME_ID_CHANGES.finding(
                "messages carry several frame ids: " + ", ".join(f"{k!r} ×{c}" for k, c in frame_ids.items()),
                len(frame_ids),
                source,
            )
        )
    return frame_id


def _clock(
    stamp: NDArray[np.int64], logt: NDArray[np.int64], clock: str, name: str, source: str, log: list[str]
) -> tuple[NDArray[np.int64], str, FloatArray]:
    """(times in ns, clock name, log − header stamp in s): ``header.stamp`` or the log time."""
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
        t_ns, clock_name = stamp, "header.stamp"
    else:
        t_ns, clock_name = logt, "log_time"
    off = (logt - stamp).astype(np.float64) / 1e9
    if np.any(stamp != 0):
        log.append(
            f"log time − header.stamp: median {1e3 * float(np.median(off)):.3f} ms "
            f"(min {1e3 * float(off.min()):.3f}, max {1e3 * float(off.max()):.3f})"
        )
    log.append(f"times from {clock_name}")
    return t_ns, clock_name, off


# ---------------------------------------------------------------------------------------- writers
def _imu_fields(stream: Stream) -> ImuFields:
    """(quat xyzw with zeros for none, gyr, acc, covariance[0] per quantity) of a stream."""
    n = stream.n_samples
    cov0 = np.zeros((n, 3))
    if stream.quat is None:
        q = np.zeros((n, 4))
        cov0[:, 0] = -1.0
    else:
        q = np.array(stream.quat, dtype=np.float64)
        q[~finite_rows(q)] = 0.0  # "no orientation" in ROS terms
    gyr = np.zeros((n, 3)) if stream.gyr is None else np.asarray(stream.gyr, dtype=np.float64)
    acc = np.zeros((n, 3)) if stream.acc is None else np.asarray(stream.acc, dtype=np.float64)
    if stream.gyr is None:
        cov0[:, 1] = -1.0
    if stream.acc is None:
        cov0[:, 2] = -1.0
    return q, gyr, acc, cov0


def check_topics(streams: Mapping[str, Stream]) -> None:
    """A writer's ``{topic: stream}``: not empty, topics non-empty strings."""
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


def merged_order(streams: Mapping[str, Stream], delay_ns: int) -> list[tuple[int, str, int]]:
    """Every message of every topic as ``(log time ns, topic, sample index)``, in log-time order."""
    items: list[tuple[int, str, int]] = []
    for topic, s in streams.items():
        ns = absolute_ns(s) + delay_ns
        items.extend(zip(ns.tolist(), [topic] * s.n_samples, range(s.n_samples), strict=True))
    items.sort()
    return items


def message_plan(
    streams: Mapping[str, Stream], frame_id: str | Mapping[str, str] | None, log_delay_s: float
) -> tuple[int, dict[str, ImuFields], dict[str, NDArray[np.int64]], dict[str, str]]:
    """What the bag and MCAP writers share: the log delay in ns, each topic's message fields, its
    absolute header stamps (ns) and its frame id (``frame_id`` per topic, else the stream's, else
    ``"imu"``)."""
    delay = round(log_delay_s * 1e9)
    data = {t: _imu_fields(s) for t, s in streams.items()}
    stamps = {t: absolute_ns(s) for t, s in streams.items()}
    frames = {
        t: (
            frame_id.get(t, s.frame_id or "imu")
            if isinstance(frame_id, Mapping)
            else (frame_id or s.frame_id or "imu")
        )
        for t, s in streams.items()
    }
    return delay, data, stamps, frames
