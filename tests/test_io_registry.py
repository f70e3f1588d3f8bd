"""The reader registry: content sniffing, the choice of one reader, and clear errors for bad inputs."""

from __future__ import annotations

import dataclasses
import shutil
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import msdata
from msdata.errors import FormatError, ManifestError, MsdataError, ParameterError, UnknownFormatError
from msdata.io import format_names, formats, reader_options, register, registry, sniff, unregister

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


# ------------------------------------------------------------------------------- readers as plugins
@dataclass(frozen=True)
class ToyOptions:
    """A plugin reader's options: each field is an accepted keyword."""

    gain: float = 1.0
    """Factor applied to the accelerations."""
    label: str | None = None
    """Stream name."""


TOY_MAGIC = b"TOYIMU1\n"


def _toy_sniff(path: Path, head: bytes, options: Mapping[str, Any]) -> bool:
    return head.startswith(TOY_MAGIC)


def _toy_read(path: Path, options: ToyOptions) -> list[msdata.Stream]:
    values = np.loadtxt(path, skiprows=1, ndmin=2)  # t_s, ax, ay, az
    return [
        msdata.build_stream(
            name=options.label or path.stem, t_s=values[:, 0], acc=values[:, 1:4] * options.gain, format="toy"
        )
    ]


@pytest.fixture
def toy(tmp_path: Path) -> Iterator[Path]:
    """A plugin reader registered for one test, and a file only it recognises."""
    register("toy", "a test plugin", options=ToyOptions, sniff=_toy_sniff, read=_toy_read, aliases=("toy1",))
    path = tmp_path / "rec.toy"
    path.write_bytes(TOY_MAGIC + b"0.0 0 0 9.8\n0.01 0 0 9.8\n0.02 1 0 9.8\n")
    try:
        yield path
    finally:
        unregister("toy")


def test_a_plugin_reader_takes_its_options_from_its_dataclass(toy: Path) -> None:
    assert sniff(toy) == ["toy"]
    assert reader_options("toy") == reader_options("TOY1") == ("gain", "label")
    assert "toy" in format_names(aliases=False) and "toy1" in format_names()
    s = msdata.load_stream(toy, gain=2.0, label="head")
    assert s.name == "head" and s.format == "toy"
    np.testing.assert_array_equal(s.acc[:, 2], [19.6, 19.6, 19.6])  # 2 × the file's 9.8
    with pytest.raises(ParameterError, match=r"rec\.toy.*'toy' reader.*gian=2.*did you mean 'gain'\?"):
        msdata.load(toy, gian=2.0)


def test_a_new_field_of_a_real_reader_is_accepted_everywhere(
    realdata: Path, request: pytest.FixtureRequest, tmp_path: Path
) -> None:
    """An Xsens option added as a field (nothing else edited) is accepted by ``load``, by the manifest
    check and by ``reader_options``; a misspelt one gets a "did you mean" in both."""
    from msdata.io import xsens

    @dataclass(frozen=True)
    class Extended(xsens.XsensOptions):
        trim_s: float = 0.0
        """A new option: seconds dropped at the start."""

    seen: list[Any] = []

    def read(path: Path, options: Extended) -> list[msdata.Stream]:
        seen.append(options)
        base = {f.name: getattr(options, f.name) for f in dataclasses.fields(xsens.XsensOptions)}
        return xsens.read(path, xsens.XsensOptions(**base))

    # the reader as xsens.py would register it with the new field (the test edits no file)
    info = registry.reader_by_name("xsens")
    request.addfinalizer(lambda: _reregister(info))
    _reregister(info, options=Extended, read=read)
    assert [r.name for r in formats()] == ["xsens", "columns", "rosbag", "mcap", "parquet"]  # same place
    path = realdata / "xsens-opensim" / "test1_00B421E6.txt"
    assert "trim_s" in reader_options("xsens")
    assert msdata.load_stream(path, trim_s=1.5).n_samples == 3
    assert seen == [Extended(trim_s=1.5)]
    with pytest.raises(ParameterError, match=r"trim=1.*did you mean 'trim_s'"):
        msdata.load(path, trim=1.0)
    _manifest_options(tmp_path, path, {"trim_s": 1.5})  # accepted
    with pytest.raises(ManifestError, match=r"option 'trim' is not accepted .*did you mean 'trim_s'"):
        _manifest_options(tmp_path, path, {"trim": 1.5})


def _reregister(info: registry.ReaderInfo[Any], **changes: Any) -> None:
    """Register ``info`` again, in its place, with ``changes``."""
    fields = {
        "options": info.options_type,
        "sniff": info.sniff,
        "read": info.read,
        "write": info.write,
        "suffixes": info.suffixes,
        "aliases": info.aliases,
    }
    register(info.name, info.description, **{**fields, **changes}, replace=True)


def _manifest_options(root: Path, data_file: Path, options: dict[str, Any]) -> None:
    """Check a manifest whose vehicle IMU is read by the Xsens reader with ``options``."""
    from msdata.session import parse_manifest

    head, head2 = root / "head.csv", root / "head2.csv"
    shutil.copy(DATA / "ic3_logger.csv", head)
    shutil.copy(DATA / "ic3_logger.csv", head2)
    manifest = {
        "session": {"name": "s"},
        "sensors": [
            {"id": "veh", "kind": "vehicle_imu", "format": "xsens", "options": options},
            {"id": "ic3", "kind": "head_orientation", "clock": "xcorr"},
        ],
        "participants": [{"id": "P1"}, {"id": "P2"}],
        "drives": [
            {
                "id": "d1",
                "condition": "mild",
                "runs": [1],
                "driver": "P1",
                "passenger": "P2",
                "vehicle_imu": {"sensor": "veh", "file": str(data_file)},
                "head_orientation": {
                    "driver": {"sensor": "ic3", "file": str(head)},
                    "passenger": {"sensor": "ic3", "file": str(head2)},
                },
            }
        ],
    }
    parse_manifest(manifest, root)


# ------------------------------------------------------------------------------- library errors
def test_a_library_error_is_a_format_error_naming_the_file(tmp_path: Path) -> None:
    """What rosbags and mcap raise on a damaged file (their own errors, or their ``assert`` and
    ``struct`` errors deep inside) becomes a FormatError naming the file and what failed."""
    bag = tmp_path / "damaged.bag"
    data = bytearray(_fixture_bag(tmp_path))
    data[len(data) // 2 :] = bytes(len(data) - len(data) // 2)  # the second half zeroed
    bag.write_bytes(bytes(data))
    with pytest.raises(FormatError, match=r"damaged\.bag: cannot read the bag") as info:
        msdata.load(bag)
    assert info.value.__cause__ is not None  # chained to the library's exception
    mcap = tmp_path / "cut.mcap"
    mcap.write_bytes(b"\x89MCAP0\r\n" + b"\x01" * 20)
    with pytest.raises(FormatError, match=r"cut\.mcap: "):
        msdata.load(mcap)


def _fixture_bag(tmp_path: Path) -> bytes:
    from msdata.io import write_rosbag1

    n = 200
    s = msdata.build_stream(name="imu", t_s=np.arange(n) / 100.0, acc=np.tile([0.0, 0.0, 9.81], (n, 1)))
    return write_rosbag1(tmp_path / "ok.bag", {"/imu": s}).read_bytes()


@pytest.mark.parametrize(
    "error", [TypeError, ValueError, KeyError], ids=["TypeError", "ValueError", "KeyError"]
)
def test_a_bug_in_msdata_is_never_reported_as_a_bad_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, error: type[Exception]
) -> None:
    """An exception raised by msdata's own code while a library reads (here in the IMU-row extraction
    the bag and MCAP readers share) propagates unchanged: not a FormatError, not an undecodable
    channel, not a truncated file."""
    from msdata.io import imu, mcapfile, rosbag, write_mcap

    def broken(m: Any) -> Any:
        raise error("a bug in msdata")

    monkeypatch.setattr(imu, "imu_row", broken)
    monkeypatch.setattr(mcapfile, "imu_row", broken)
    bag = tmp_path / "ok.bag"
    bag.write_bytes(_fixture_bag(tmp_path))
    with pytest.raises(error, match="a bug in msdata"):
        msdata.load(bag)
    n = 50
    s = msdata.build_stream(name="imu", t_s=np.arange(n) / 100.0, acc=np.tile([0.0, 0.0, 9.81], (n, 1)))
    path = write_mcap(tmp_path / "ok.mcap", {"/imu": s})
    with pytest.raises(error, match="a bug in msdata"):
        msdata.load(path)
    assert rosbag.ROSBAGS.failed_on_file(error("x")) is False  # raised here, in msdata's test


def test_the_adapter_tells_library_errors_from_bugs() -> None:
    """``Library.failed_on_file``: the library's own exception classes, and built-in ones raised inside
    the library (as rosbags' ``assert`` on a damaged record), but not the same types raised by msdata."""
    import json
    import types

    from mcap.exceptions import EndOfFile

    from msdata.io._common import Library
    from msdata.io.imu import imu_row_from_json
    from msdata.io.mcapfile import MCAP
    from msdata.io.rosbag import ROSBAGS

    with pytest.raises(ValueError) as decoding:
        json.loads("{not json")
    assert Library(("json",)).failed_on_file(decoding.value)
    with pytest.raises(ValueError) as own:
        imu_row_from_json({"linear_acceleration": ["x", 0, 0]})  # a ValueError raised by msdata's code
    assert not Library(("json",)).failed_on_file(own.value)
    fake = types.ModuleType("fakebags")
    exec("def read_record(size):\n    assert size == 47\n", fake.__dict__)
    with pytest.raises(AssertionError) as asserted:
        fake.read_record(3)
    assert Library(("fakebags",)).failed_on_file(asserted.value)  # an assert inside the library
    assert not ROSBAGS.failed_on_file(asserted.value)  # ... but not inside rosbags
    assert MCAP.failed_on_file(EndOfFile())  # an exception class of the library's own
    assert not MCAP.failed_on_file(TypeError("bug"))


def test_register_refuses_what_it_cannot_use(toy: Path) -> None:
    """Options that are no frozen dataclass with defaults, and names already taken, are refused."""

    @dataclass
    class Mutable:
        gain: float = 1.0

    @dataclass(frozen=True)
    class Required:
        gain: float

    for bad in (Mutable, Required, dict):
        with pytest.raises(TypeError, match="'other'"):
            register("other", "x", options=bad, sniff=_toy_sniff, read=_toy_read)
    for name, aliases in (("toy", ()), ("other", ("toy1",)), ("other", ("csv",))):
        with pytest.raises(ValueError, match="already registered"):
            register(name, "x", options=ToyOptions, sniff=_toy_sniff, read=_toy_read, aliases=aliases)
    assert "other" not in format_names()


@pytest.mark.parametrize("fmt", [None, "xsens", "columns", "rosbag", "mcap", "parquet"])
def test_a_fifo_is_refused_at_once_whatever_the_format(tmp_path: Path, fmt: str | None) -> None:
    """Reading a named pipe would block forever: every route refuses it before opening it."""
    import os

    fifo = tmp_path / "log.txt"
    os.mkfifo(fifo)
    with pytest.raises(FormatError, match=r"log\.txt: not a regular file.*FIFO"):
        msdata.load(fifo, format=fmt)


@pytest.mark.parametrize("where", ["head", "late"])
def test_a_bit_flip_in_a_text_recording_names_its_line(tmp_path: Path, where: str) -> None:
    """A byte that is not UTF-8 (a flipped high bit) in the head (sniffed) or past it (read by pandas)
    is a format error naming the line and column of the byte, never a UnicodeDecodeError."""
    from msdata.runner import sample_session_path

    data = bytearray((sample_session_path() / "raw" / "P01-mild" / "mtig.txt").read_bytes())
    lines = data.split(b"\n")
    no = 6 if where == "head" else len(lines) - 20
    pos = sum(len(x) + 1 for x in lines[: no - 1]) + 3  # line `no`, column 4
    data[pos] = 0xB8
    path = tmp_path / "mtig.txt"
    path.write_bytes(bytes(data))
    for fmt in (None, "xsens"):
        with pytest.raises(FormatError, match=rf"not UTF-8 \(0xb8\) on line {no}, column 4") as err:
            msdata.load(path, format=fmt)
        assert "mtig.txt" in str(err.value)
