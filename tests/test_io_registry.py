"""The reader registry: content sniffing, the choice of one reader, and clear errors for bad inputs."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import msdata
from msdata.errors import FormatError, MsdataError, ParameterError, UnknownFormatError
from msdata.io import formats, sniff

DATA = Path(__file__).parent / "data"


def test_registry_lists_the_readers() -> None:
    assert [r.name for r in formats()] == ["xsens", "columns", "rosbag", "mcap", "parquet"]
    for r in formats():
        assert r.options and r.description


@pytest.mark.parametrize(
    ("rel", "expected"),
    [
        ("xsens-opensim/MT46_01-000_00B42D4D.txt", "xsens"),
        ("xsens-opensim/MT2022_ACC_GYRO_ROT_MAT_COMMA_00B42D4B.txt", "xsens"),
        ("xsens-opensim/MT2022_ACC_GYRO_ROT_MAT_SPACE_00B42D4B.txt", "xsens"),
        ("ros1-robot_localization/test1.bag", "rosbag"),
        ("ros2-rosbags_rs/test_bag_sqlite3", "rosbag"),
        ("ros2-rosbags_rs/test_bag_sqlite3/test_bag_sqlite3.db3", "rosbag"),
        ("ros2-rosbags_rs/test_bag_mcap", "rosbag"),
        ("ros2-rosbags_rs/test_bag_mcap/test_bag_mcap.mcap", "rosbag"),
    ],
)
def test_every_real_file_is_claimed_by_exactly_one_reader(realdata: Path, rel: str, expected: str) -> None:
    assert sniff(realdata / rel) == [expected]


def test_sniffing_uses_content_not_the_suffix(realdata: Path, tmp_path: Path) -> None:
    fake = tmp_path / "recording.dat"  # an Xsens export under a neutral name
    shutil.copy(realdata / "xsens-opensim/test1_00B421E6.txt", fake)
    assert sniff(fake) == ["xsens"]
    bag = tmp_path / "looks_like_text.txt"  # a ROS1 bag named .txt
    shutil.copy(realdata / "ros1-robot_localization/test2.bag", bag)
    assert sniff(bag) == ["rosbag"]
    assert msdata.load_stream(bag).n_samples == 3061
    assert sniff(DATA / "ic3_logger.csv") == ["columns"]  # preset recognised from the header
    assert sniff(DATA / "head_acc.csv") == ["columns"]  # sidecar beside the file


def _garbage(p: Path) -> Path:
    p.write_bytes(bytes(range(256)) * 8)
    return p


def _empty(p: Path) -> Path:
    p.write_bytes(b"")
    return p


def _not_a_bag_dir(p: Path) -> Path:
    p.mkdir()
    (p / "notes.txt").write_text("hello")
    return p


def _plain_text(p: Path) -> Path:
    p.write_text("hello world\nthis is not a recording\n")
    return p


def _fake_bag_magic(p: Path) -> Path:
    p.write_bytes(b"#ROSBAG V2.0\n" + b"\x00" * 40)
    return p


def _fake_mcap_magic(p: Path) -> Path:
    p.write_bytes(b"\x89MCAP0\r\n" + b"\x01\x02\x03")
    return p


def _xsens_header_only(p: Path) -> Path:
    p.write_text("// Start Time: Unknown\n// Update Rate: 100.0Hz\nPacketCounter\tAcc_X\tAcc_Y\tAcc_Z\n")
    return p


@pytest.mark.parametrize(
    ("make", "exc", "match"),
    [
        (_empty, UnknownFormatError, r"no reader recognises.*an empty file \(0 bytes\).*Fix: pass format="),
        (_garbage, UnknownFormatError, r"binary data starting with 00 01 02"),
        (_not_a_bag_dir, UnknownFormatError, r"a folder without a rosbag2 metadata\.yaml.*notes\.txt"),
        (_plain_text, UnknownFormatError, r"text file whose first line is 'hello world'.*columns\.toml"),
        (_fake_bag_magic, FormatError, r"cannot read the bag"),
        (_fake_mcap_magic, FormatError, r"MCAP"),
        (_xsens_header_only, FormatError, r"header only: no data rows"),
    ],
    ids=[
        "empty-file",
        "binary-garbage",
        "dir-not-a-bag",
        "unknown-text",
        "broken-bag",
        "broken-mcap",
        "header-only",
    ],
)
def test_bad_inputs_get_one_clear_error(tmp_path: Path, make, exc: type, match: str) -> None:  # type: ignore[no-untyped-def]
    path = make(tmp_path / "input")
    with pytest.raises(exc, match=match) as info:
        msdata.load(path)
    assert isinstance(info.value, MsdataError)
    assert str(path) in str(info.value)


def test_missing_path() -> None:
    with pytest.raises(FormatError, match="no such file or directory"):
        msdata.load("/nonexistent/recording.bag")


def test_ambiguous_file_lists_candidates_and_options_settle_it(realdata: Path, tmp_path: Path) -> None:
    f = tmp_path / "MT_00B421E6.txt"
    shutil.copy(realdata / "xsens-opensim/test1_00B421E6.txt", f)
    (tmp_path / "MT_00B421E6.txt.columns.toml").write_text(
        '[[stream]]\nname = "x"\n[stream.acc]\ncolumns = ["Acc_X", "Acc_Y", "Acc_Z"]\n'
    )
    with pytest.raises(UnknownFormatError, match=r"several readers.*'xsens', 'columns'.*format="):
        msdata.load(f)
    assert msdata.load_stream(f, format="xsens").n_samples == 3
    # an option only one candidate accepts picks that reader
    s = msdata.load_stream(f, orientation="none")
    assert s.format == "xsens" and s.quat is None


def test_unknown_format_name_and_option() -> None:
    with pytest.raises(ParameterError, match=r"unknown format name.*'xsens'.*'mcap'"):
        msdata.load(DATA / "ic3_logger.csv", format="matlab")
    with pytest.raises(ParameterError, match=r"not accepted by the 'columns' reader.*topic"):
        msdata.load(DATA / "ic3_logger.csv", topic="/imu")
    assert msdata.load(DATA / "ic3_logger.csv", format="csv")[0].name == "intersense"  # alias


def test_load_stream_by_name() -> None:
    with pytest.raises(ParameterError, match=r"several streams.*'accelerometer', 'gyro', 'motion'"):
        msdata.load_stream(DATA / "sensorlog.csv")
    assert msdata.load_stream(DATA / "sensorlog.csv", stream="gyro").quantities == ("gyr",)
    with pytest.raises(ParameterError, match=r"no stream of that name.*'magnetometer'"):
        msdata.load_stream(DATA / "sensorlog.csv", stream="magnetometer")


def test_top_level_lazy_load() -> None:
    assert msdata.load is msdata.io.load
    assert msdata.load_stream is msdata.io.load_stream
