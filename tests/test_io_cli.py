"""``msdata inspect`` and ``msdata export`` through typer's CliRunner."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

import msdata
from msdata.cli import _register, app

DATA = Path(__file__).parent / "data"
_register()
runner = CliRunner()


def _check_schema(doc: dict) -> None:
    """The JSON form of the issue: exact keys and types."""
    assert set(doc) == {"file", "format", "streams", "channels", "other_channels"}
    assert isinstance(doc["file"], str) and isinstance(doc["format"], str)
    for s in doc["streams"]:
        assert set(s) == {
            "name",
            "n_samples",
            "rate_hz",
            "nominal_rate_hz",
            "duration_s",
            "start_ns",
            "start_utc",
            "clock",
            "quantities",
            "frame_id",
            "sensor_axes",
            "reference_frame",
            "attitude",
            "findings",
        }
        assert isinstance(s["name"], str) and isinstance(s["n_samples"], int)
        assert isinstance(s["rate_hz"], float) and isinstance(s["duration_s"], float)
        assert s["nominal_rate_hz"] is None or isinstance(s["nominal_rate_hz"], float)
        assert isinstance(s["start_ns"], int) and isinstance(s["clock"], str)
        assert set(s["quantities"]) <= {"acc", "gyr", "orientation"}
        for f in s["findings"]:
            assert set(f) == {"severity", "code", "message", "count"}
            assert f["count"] is None or isinstance(f["count"], int)


def test_inspect_json_bag(realdata: Path) -> None:
    bag = realdata / "ros1-robot_localization/test1.bag"
    res = runner.invoke(app, ["inspect", str(bag), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    _check_schema(doc)
    assert doc["format"] == "rosbag"
    (s,) = doc["streams"]
    assert s["name"] == "/imu/data" and s["n_samples"] == 11865
    assert s["quantities"] == ["acc", "gyr", "orientation"] and s["clock"] == "header.stamp"
    assert s["rate_hz"] == pytest.approx(30, rel=0.01)
    assert s["start_utc"] == "2015-05-21T19:11:37.988949Z"  # 1432235497988949113 ns
    assert s["frame_id"] == "imu_link" and s["reference_frame"] == "ENU" and s["sensor_axes"] == "FLU"
    assert doc["other_channels"] == {"count": 2, "names": ["/fix", "/husky_velocity_controller/odom"]}


def test_inspect_lists_every_topic_of_a_bag(realdata: Path) -> None:
    res = runner.invoke(app, ["inspect", str(realdata / "ros2-rosbags_rs/test_bag_sqlite3")])
    assert res.exit_code == 0, res.output
    assert "1 IMU stream" in res.stdout and "94 topics, 93 not IMU:" in res.stdout
    assert "/test/geometry_msgs/accel  geometry_msgs/msg/Accel  2 messages  (not read)" in res.stdout


def test_inspect_notes_an_upside_down_sensor(realdata: Path) -> None:
    res = runner.invoke(
        app, ["inspect", str(realdata / "ros1-imu_tools/phidgets_imu_upside_down.bag"), "--json"]
    )
    att = json.loads(res.stdout)["streams"][0]["attitude"]
    assert att["z_from_up_deg"] > 170 and att["acc_at_rest_m_s2"][2] == pytest.approx(-9.87, abs=0.05)
    assert att["note"].startswith("upside down")


def test_inspect_json_xsens_with_findings(realdata: Path) -> None:
    f = realdata / "xsens-opensim/MT_012005D6-000_sit_to_stand-000_00B421ED.txt"
    res = runner.invoke(app, ["inspect", str(f), "--json"])
    assert res.exit_code == 0
    doc = json.loads(res.stdout)
    _check_schema(doc)
    lost = [x for x in doc["streams"][0]["findings"] if x["code"] == "lost_packets"]
    assert lost[0]["count"] == 68 and lost[0]["severity"] == "warning"
    assert doc["streams"][0]["quantities"] == ["orientation"]


def test_inspect_options_and_human_output(realdata: Path) -> None:
    f = realdata / "xsens-opensim/MT2022_ACC_00B42D4B.txt"
    res = runner.invoke(app, ["inspect", str(f)])
    assert res.exit_code == 2
    assert "sample rate unknown" in res.stderr and "--rate-hz" in res.stderr
    assert "Traceback" not in res.output + res.stderr
    assert len(res.stderr.strip().splitlines()) == 1  # one paragraph
    res = runner.invoke(app, ["inspect", str(f), "--rate-hz", "100"])
    assert res.exit_code == 0
    assert "00B42D4B: 5 samples, 100 Hz" in res.stdout
    res = runner.invoke(
        app, ["inspect", str(realdata / "ros2-rosbags_rs/test_bag_sqlite3"), "--clock", "log", "--json"]
    )
    assert json.loads(res.stdout)["streams"][0]["clock"] == "log_time"
    res = runner.invoke(
        app, ["inspect", str(realdata / "ros1-robot_localization/test1.bag"), "--topic", "/nope"]
    )
    assert res.exit_code == 2 and "topic not in the bag" in res.stderr


@pytest.mark.parametrize(
    "content",
    [b"", b"\x00\xff\x13garbage" * 50, b"#ROSBAG V2.0\n\x00\x00"],
    ids=["empty", "binary", "broken-bag"],
)
def test_inspect_bad_file_exit_2(tmp_path: Path, content: bytes) -> None:
    f = tmp_path / "bad.bin"
    f.write_bytes(content)
    res = runner.invoke(app, ["inspect", str(f)])
    assert res.exit_code == 2
    assert res.stderr.startswith("msdata: error: ") and str(f) in res.stderr
    assert "Traceback" not in res.stderr and res.stdout == ""


def test_inspect_column_map_option(tmp_path: Path) -> None:
    data = tmp_path / "rig.csv"
    data.write_text("t,ax,ay,az\n0,0,0,1\n0.01,0,0,1\n")
    cmap = tmp_path / "rig.toml"
    cmap.write_text(
        '[[stream]]\nname = "rig"\ntime = {column = "t"}\nacc = {columns = ["ax", "ay", "az"], unit = "g"}\n'
    )
    res = runner.invoke(app, ["inspect", str(data), "--columns", str(cmap), "--json"])
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["format"] == "columns" and doc["streams"][0]["name"] == "rig"


@pytest.mark.parametrize("to", ["parquet", "csv"])
def test_export_tables(realdata: Path, tmp_path: Path, to: str) -> None:
    bag = realdata / "ros1-robot_localization/test2.bag"
    res = runner.invoke(app, ["export", str(bag), "--to", to, "--out", str(tmp_path)])
    assert res.exit_code == 0, res.stderr
    out = tmp_path / f"test2__imu_data.{to}"
    assert res.stdout.strip() == str(out)
    df = pd.read_parquet(out) if to == "parquet" else pd.read_csv(out)
    s = msdata.load_stream(bag)
    assert len(df) == s.n_samples
    np.testing.assert_array_equal(df["time_ns"].to_numpy(), s.to_frame()["time_ns"].to_numpy())
    np.testing.assert_allclose(df["acc_y_m_s2"].to_numpy(), s.acc[:, 1])
    if to == "csv":  # the sidecar makes the export loadable with its metadata
        back = msdata.load_stream(out)
        assert back.name == "/imu/data" and back.clock == "header.stamp" and back.reference_frame == "ENU"
        assert back.start_ns == s.start_ns
        np.testing.assert_array_equal(back.acc, s.acc)


def test_export_rejects_unknown_table_format(tmp_path: Path) -> None:
    res = runner.invoke(app, ["export", str(DATA / "ic3_logger.csv"), "--to", "xlsx", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "parquet" in res.stderr
    assert not list(tmp_path.iterdir())


def test_inspect_json_is_strict_for_a_single_sample(tmp_path: Path) -> None:
    f = tmp_path / "one.csv"
    f.write_text("t,ax,ay,az\n0,0,0,1\n")
    cmap = tmp_path / "one.toml"
    cmap.write_text('[[stream]]\ntime = {column = "t"}\nacc = {columns = ["ax", "ay", "az"]}\n')
    res = runner.invoke(app, ["inspect", str(f), "--columns", str(cmap), "--json"])
    assert res.exit_code == 0, res.stderr
    assert "NaN" not in res.stdout
    s = json.loads(res.stdout)["streams"][0]
    assert s["n_samples"] == 1 and s["rate_hz"] is None  # no rate can be measured from one sample


def _stream_fields(s: msdata.Stream) -> dict:
    return {
        k: getattr(s, k)
        for k in (
            "name",
            "epoch_ns",
            "clock",
            "nominal_rate_hz",
            "reference_frame",
            "sensor_axes",
            "vector_frame",
            "device",
            "frame_id",
            "extras_units",
        )
    }


def test_parquet_export_reads_back_to_an_identical_stream(tmp_path: Path) -> None:
    """``msdata export --to parquet`` carries frames, clock, units and rate in the file metadata;
    ``msdata.load`` and ``msdata inspect`` read it back to the same stream, sample for sample."""
    rng = np.random.default_rng(4)
    n = 500
    t = 1.5 + np.arange(n) / 50.0 + rng.uniform(0, 1e-4, n)
    q = Rotation.from_rotvec(rng.normal(size=(n, 3))).as_quat()
    src = msdata.build_stream(
        name="phone/motion",
        t_s=t,
        epoch_ns=1_700_000_000_123_456_789,
        acc=rng.normal(size=(n, 3)),
        gyr=np.column_stack([rng.normal(size=(n, 2)), np.full(n, np.nan)]),  # z not recorded
        quat=q,
        extras={"speed": rng.uniform(0, 20, n), "course": rng.uniform(0, 360, n)},
        extras_units={"speed": "m_s", "course": "deg"},
        reference_frame="ZUP",
        sensor_axes="FLU",
        vector_frame="earth",
        clock="loggingTime (UTC) + motionTimestamp_sinceReboot(s)",
        nominal_rate_hz=50.0,
        device="iPhone",
        frame_id="phone",
        source="log.csv",
        format="columns",
    )
    out = tmp_path / "exp"
    direct = msdata.io.write_parquet(out / "direct.parquet", src)
    (back,) = msdata.load(direct)
    assert back.format == "parquet" and back.source == str(direct)
    assert _stream_fields(back) == _stream_fields(src)
    np.testing.assert_array_equal(back.t, src.t)
    for qn in ("acc", "gyr"):
        np.testing.assert_array_equal(getattr(back, qn), getattr(src, qn))
    np.testing.assert_allclose(back.quat, src.quat, rtol=0, atol=1e-15)
    assert set(back.extras) == {"speed", "course"}
    for k in src.extras:
        np.testing.assert_array_equal(back.extras[k], src.extras[k])
    # the metadata is plain JSON any tool can read
    import pyarrow.parquet as pq

    meta = json.loads(pq.read_schema(direct).metadata[b"msdata"])
    assert meta["reference_frame"] == "ZUP" and meta["units"]["acc_x_m_s2"] == "m/s2"
    assert meta["units"]["speed_m_s"] == "m_s" and meta["epoch_ns"] == 1_700_000_000_123_456_789
    # through the CLI: export a Parquet back to Parquet, and inspect it
    res = runner.invoke(app, ["export", str(direct), "--to", "parquet", "--out", str(out)])
    assert res.exit_code == 0, res.stderr
    (again,) = msdata.load(Path(res.stdout.strip()))
    assert _stream_fields(again) == _stream_fields(src)
    np.testing.assert_array_equal(again.t, src.t)
    res = runner.invoke(app, ["inspect", str(direct), "--json"])
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["format"] == "parquet" and doc["streams"][0]["start_ns"] == src.start_ns
    # a Parquet file from elsewhere: a clear error, no traceback
    pd.DataFrame({"a": [1.0]}).to_parquet(tmp_path / "other.parquet")
    res = runner.invoke(app, ["inspect", str(tmp_path / "other.parquet")])
    assert res.exit_code == 2 and "without msdata metadata" in res.stderr
