"""ROS1/ROS2 bags through rosbags: the real bags, and edge cases in fixture bags written with rosbags."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

import msdata
from msdata.errors import FormatError, ParameterError

# (path, topic, samples, rate Hz, frame_id) as documented in ../shared/realdata/PROVENANCE.md
REAL = [
    ("ros1-robot_localization/test1.bag", "/imu/data", 11865, 30.0, "imu_link"),
    ("ros1-robot_localization/test2.bag", "/imu/data", 3061, 50.0, "base_link"),
    ("ros1-imu_tools/ardrone_imu.bag", "/ardrone/imu", 4308, 50.0, "ardrone_base_link"),
    ("ros1-imu_tools/phidgets_imu_upside_down.bag", "/imu/data_raw", 13964, 250.0, "imu"),
    ("ros1-imu_tools/sparkfun_razor.bag", "/imu/data_raw", 2144, 69.0, "imu"),
    ("ros2-rosbags_rs/test_bag_sqlite3", "/test/sensor_msgs/imu", 2, None, "test_frame"),
    ("ros2-rosbags_rs/test_bag_mcap", "/test/sensor_msgs/imu", 2, None, "test_frame"),
]


@pytest.mark.parametrize("case", REAL, ids=[r[0].split("/")[-1] for r in REAL])
def test_real_bags_load_in_place(realdata: Path, case: tuple[str, str, int, float | None, str]) -> None:
    rel, topic, n, rate, frame = case
    streams = msdata.load(realdata / rel)
    assert [s.name for s in streams] == [topic]  # every Imu topic, and only those
    (s,) = streams
    assert s.n_samples == n
    assert s.frame_id == frame
    assert s.clock == "header.stamp"
    if rate is not None:
        assert s.measured_rate_hz == pytest.approx(rate, rel=0.02)
    assert s.format in ("rosbag1", "rosbag2")


def test_test1_imu_is_mounted_with_gravity_on_y(realdata: Path) -> None:
    s = msdata.load_stream(realdata / "ros1-robot_localization/test1.bag")
    np.testing.assert_allclose(s.acc[0], [0.5428, 9.6082, 0.2059], atol=1e-3)  # first message, PROVENANCE
    med = np.median(s.acc, axis=0)
    assert med[1] > 9.0 and abs(med[0]) < 1 and abs(med[2]) < 1
    # the bag recorded each message ≈ 25 ms after its header stamp
    assert np.median(s.extras["log_minus_stamp"]) == pytest.approx(0.025, abs=0.005)
    assert s.quantities == ("acc", "gyr", "orientation") and s.reference_frame == "ENU"


def test_phidgets_has_no_orientation_and_is_upside_down(realdata: Path) -> None:
    s = msdata.load_stream(realdata / "ros1-imu_tools/phidgets_imu_upside_down.bag")
    assert s.quat is None and s.quantities == ("acc", "gyr")
    assert np.median(s.acc[:, 2]) == pytest.approx(-9.87, abs=0.05)


def test_sparkfun_frame_slash_stripped_and_constant_orientation_flagged(realdata: Path) -> None:
    s = msdata.load_stream(realdata / "ros1-imu_tools/sparkfun_razor.bag")
    assert s.frame_id == "imu"
    assert "orientation_constant" in [f.code for f in s.findings]
    assert "irregular_rate" in [f.code for f in s.findings] or s.measured_rate_hz < 70


def test_ardrone_gap_is_reported(realdata: Path) -> None:
    s = msdata.load_stream(realdata / "ros1-imu_tools/ardrone_imu.bag")
    assert np.diff(s.t).max() == pytest.approx(1.0, abs=0.05)
    gaps = [f for f in s.findings if f.code == "gap"]
    assert gaps and "longest 0.99" in gaps[0].message


def test_ros2_clock_choice(realdata: Path) -> None:
    bag = realdata / "ros2-rosbags_rs/test_bag_sqlite3"
    h = msdata.load_stream(bag)
    lg = msdata.load_stream(bag, clock="log")
    assert lg.clock == "log_time"
    # PROVENANCE: log time ≈ 8.7 s after header.stamp (median of the two messages)
    assert np.median(h.extras["log_minus_stamp"]) == pytest.approx(8.7, abs=0.1)
    np.testing.assert_allclose((lg.start_ns - h.start_ns) / 1e9, h.extras["log_minus_stamp"][0], atol=1e-9)
    np.testing.assert_allclose(h.acc[0], [0.1, 0.2, 9.8])


def test_ros2_typestore_option(realdata: Path) -> None:
    bag = realdata / "ros2-rosbags_rs/test_bag_mcap"
    a = msdata.load_stream(bag, typestore="ros2_foxy")
    assert a.n_samples == 2
    with pytest.raises(ParameterError, match="unknown typestore"):
        msdata.load(bag, typestore="ros2_bogus")


def test_topic_selection(realdata: Path) -> None:
    bag = realdata / "ros1-robot_localization/test1.bag"
    assert msdata.load_stream(bag, topic="imu/data").name == "/imu/data"  # leading slash optional
    with pytest.raises(ParameterError, match=r"not sensor_msgs/Imu.*nav_msgs/msg/Odometry"):
        msdata.load(bag, topic="/husky_velocity_controller/odom")
    with pytest.raises(ParameterError, match=r"topic not in the bag.*expected one of /imu/data"):
        msdata.load(bag, topic="/imu/nope")


# ------------------------------------------------------------------------------------ fixture bags
def _imu_msg(store: Any, stamp_ns: int, frame: str = "imu", **kw: Any) -> Any:
    T = store.types
    cov = {k: np.zeros(9) for k in ("o", "g", "a")}
    for k in ("o", "g", "a"):
        if kw.get(f"{k}_missing"):
            cov[k][0] = -1.0
    q = kw.get("q", (0.0, 0.0, 0.0, 1.0))
    return T["sensor_msgs/msg/Imu"](
        header=T["std_msgs/msg/Header"](
            seq=0,
            stamp=T["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9),
            frame_id=frame,
        ),
        orientation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
        orientation_covariance=cov["o"],
        angular_velocity=T["geometry_msgs/msg/Vector3"](x=0.1, y=0.0, z=0.0),
        angular_velocity_covariance=cov["g"],
        linear_acceleration=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=9.81),
        linear_acceleration_covariance=cov["a"],
    )


def _write_bag(path: Path, messages: list[tuple[str, int, int, dict[str, Any]]], extra: bool = False) -> Path:
    """ROS1 bag of Imu messages (topic, stamp ns, log ns, fields); ``extra`` adds a broken definition."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    with Writer(path) as w:
        conns = {}
        for topic, stamp, log, kw in messages:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, "sensor_msgs/msg/Imu", typestore=store)
            raw = store.serialize_ros1(_imu_msg(store, stamp, **kw), "sensor_msgs/msg/Imu")
            w.write(conns[topic], log, bytes(raw))
        if extra:
            c = w.add_connection(
                "/weird", "my_pkg/msg/Weird", msgdef="this is ### not a msg def", md5sum="0" * 32
            )
            w.write(c, messages[0][2], b"\x00\x01\x02")
    return path


T0 = 1_700_000_000_000_000_000


def test_partial_not_provided_and_frame_slash(tmp_path: Path) -> None:
    msgs = [
        ("/imu", T0 + i * 10_000_000, T0 + i * 10_000_000 + 5_000_000, {"frame": "/imu_link"})
        for i in range(10)
    ]
    msgs[3][3]["o_missing"] = True
    msgs[4][3]["g_missing"] = True
    s = msdata.load_stream(_write_bag(tmp_path / "a.bag", msgs))
    assert s.frame_id == "imu_link"
    assert np.isnan(s.quat[3]).all() and np.isfinite(s.quat[[0, 1, 2, 4]]).all()
    assert np.isnan(s.gyr[4]).all()
    codes = [f.code for f in s.findings]
    assert codes.count("not_provided") == 2
    np.testing.assert_allclose(s.extras["log_minus_stamp"], 0.005)
    lg = msdata.load_stream(tmp_path / "a.bag", clock="log")
    assert lg.start_ns - s.start_ns == 5_000_000


def test_all_zero_quaternion_means_no_orientation(tmp_path: Path) -> None:
    msgs = [("/imu", T0 + i * 10_000_000, T0 + i * 10_000_000, {"q": (0.0, 0.0, 0.0, 0.0)}) for i in range(5)]
    s = msdata.load_stream(_write_bag(tmp_path / "z.bag", msgs))
    assert s.quat is None


def test_zero_header_stamps_need_log_clock(tmp_path: Path) -> None:
    msgs = [("/imu", 0, T0 + i * 10_000_000, {}) for i in range(5)]
    bag = _write_bag(tmp_path / "zero.bag", msgs)
    with pytest.raises(FormatError, match=r"header stamps are all zero.*clock='log'"):
        msdata.load(bag)
    assert msdata.load_stream(bag, clock="log").n_samples == 5


def test_backwards_and_duplicate_stamps(tmp_path: Path) -> None:
    stamps = [0, 10, 20, 15, 30, 30, 40]
    msgs = [("/imu", T0 + s * 1_000_000, T0 + i * 10_000_000, {}) for i, s in enumerate(stamps)]
    bag = _write_bag(tmp_path / "back.bag", msgs)
    with pytest.raises(FormatError, match=r"times go backwards.*allow_unsorted"):
        msdata.load(bag)
    s = msdata.load_stream(bag, allow_unsorted=True)
    codes = {f.code: f.count for f in s.findings}
    assert codes["unsorted_times"] == 1 and codes["duplicate_times"] == 1
    assert s.n_samples == 6


def test_several_imu_topics_and_load_stream(tmp_path: Path) -> None:
    msgs = []
    for i in range(6):
        msgs.append(("/b/imu", T0 + i * 10_000_000, T0 + i * 10_000_000, {}))
        msgs.append(("/a/imu", T0 + i * 20_000_000, T0 + i * 20_000_000 + 1, {}))
    bag = _write_bag(tmp_path / "two.bag", msgs)
    streams = msdata.load(bag)
    assert [s.name for s in streams] == ["/a/imu", "/b/imu"]
    with pytest.raises(ParameterError, match=r"several streams.*'/a/imu', '/b/imu'"):
        msdata.load_stream(bag)
    assert msdata.load_stream(bag, stream="a/imu").measured_rate_hz == pytest.approx(50)


def test_broken_unrelated_definition_does_not_stop_the_import(tmp_path: Path) -> None:
    msgs = [("/imu", T0 + i * 10_000_000, T0 + i * 10_000_000, {}) for i in range(5)]
    bag = _write_bag(tmp_path / "weird.bag", msgs, extra=True)
    s = msdata.load_stream(bag)
    assert s.n_samples == 5
    # the note says the fallback ran: only when rosbags' AnyReader refuses the broken definition
    # (releases before 0.11.9 register definitions lazily and open the bag)
    from rosbags.highlevel import AnyReader, AnyReaderError

    try:
        with AnyReader([bag]):
            refused = False
    except AnyReaderError:
        refused = True
    assert [f.severity for f in s.findings if f.code == "undecodable_channel"] == (
        ["info"] if refused else []
    )


def test_ros1_bag_without_bag_suffix(tmp_path: Path) -> None:
    msgs = [("/imu", T0 + i * 10_000_000, T0 + i * 10_000_000, {}) for i in range(5)]
    bag = _write_bag(tmp_path / "rec.bag", msgs)
    other = bag.rename(tmp_path / "recording.ros1")
    assert msdata.load_stream(other).n_samples == 5


@pytest.mark.parametrize("fraction", [0.5, 0.05], ids=["half", "head-only"])
def test_truncated_bag_is_a_clear_error(realdata: Path, tmp_path: Path, fraction: float) -> None:
    data = (realdata / "ros1-robot_localization/test2.bag").read_bytes()
    cut = tmp_path / "cut.bag"
    cut.write_bytes(data[: int(len(data) * fraction)])
    with pytest.raises(FormatError, match=r"cut\.bag: cannot read the bag"):
        msdata.load(cut)


def test_bag_without_imu_lists_topics(tmp_path: Path) -> None:
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    path = tmp_path / "str.bag"
    with Writer(path) as w:
        c = w.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        w.write(
            c,
            T0,
            bytes(store.serialize_ros1(store.types["std_msgs/msg/String"](data="hi"), "std_msgs/msg/String")),
        )
    with pytest.raises(FormatError, match=r"no sensor_msgs/Imu topic.*/chatter \(std_msgs/msg/String\)"):
        msdata.load(path)
