"""``msdata inspect`` on the bundled recordings and on made-up ones: ISO-8601 start times, every topic,
frames and orientation reference in the JSON, a tilted or upside-down sensor, errors as JSON."""

from __future__ import annotations

import datetime as dt
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import msdata
from msdata.cli import _register, app
from msdata.inspection import attitude, iso_utc
from msdata.runner import sample_session_path
from msdata.stream import build_stream

SAMPLE = sample_session_path()
_register()
runner = CliRunner()


def test_iso_utc_against_datetime() -> None:
    ns = 1528787310988552529
    expected = dt.datetime.fromtimestamp(ns // 10**9, tz=dt.UTC).strftime("%Y-%m-%dT%H:%M:%S")
    assert iso_utc(ns) == f"{expected}.{(ns // 1000) % 10**6:06d}Z"
    assert iso_utc(4_342_000_000) is None  # a logger counter, not a date


def test_inspect_a_bag_json_and_text() -> None:
    bag = SAMPLE / "raw" / "P02-hard-run1" / "drive.bag"
    res = runner.invoke(app, ["inspect", str(bag), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    names = [s["name"] for s in doc["streams"]]
    assert [c["name"] for c in doc["channels"]] == sorted(names)
    assert doc["other_channels"] == {"count": 0, "names": []}
    for s, stream in zip(doc["streams"], msdata.load(bag), strict=True):
        assert s["start_utc"] == iso_utc(stream.start_ns) and s["start_utc"].startswith("2018-06-12T")
        assert s["frame_id"] == stream.frame_id and s["reference_frame"] == "ENU"
    text = runner.invoke(app, ["inspect", str(bag)]).stdout
    assert "3 IMU streams" in text and "3 topics, 0 not IMU" in text
    assert f"({doc['streams'][0]['start_ns']} ns)" in text and doc["streams"][0]["start_utc"] in text


def stream_with_gravity(acc_at_rest: list[float], axes: str = "FLU") -> msdata.Stream:
    n = 400
    t = np.arange(n) * 0.01
    rng = np.random.default_rng(1)
    acc = np.asarray(acc_at_rest) + 0.02 * rng.standard_normal((n, 3))
    return build_stream(name="imu", t_s=t, acc=acc, gyr=np.zeros((n, 3)), sensor_axes=axes)


@pytest.mark.parametrize(
    ("acc", "axes", "note"),
    [
        ([0.0, 0.0, 9.81], "FLU", None),
        ([0.0, 0.0, -9.81], "FRD", None),  # z down by convention: upright
        ([0.0, 0.0, -9.87], "FLU", "upside down"),
        ([0.0, 9.81 * np.sin(0.5), 9.81 * np.cos(0.5)], "FLU", "tilted 29°"),
    ],
)
def test_attitude_of_a_sensor(acc: list[float], axes: str, note: str | None) -> None:
    att = attitude(stream_with_gravity(acc, axes))
    assert att is not None
    if note is None:
        assert att["note"] is None and att["z_from_up_deg"] < 2
    else:
        assert att["note"].startswith(note)


def test_inspect_errors_are_json_with_exit_2(tmp_path: Path) -> None:
    bad = tmp_path / "bad.bin"
    bad.write_bytes(b"\x00\xff\x13garbage" * 50)
    res = runner.invoke(app, ["inspect", str(bad), "--json"])
    assert res.exit_code == 2
    doc = json.loads(res.stdout)
    assert doc["file"] == str(bad) and doc["error"]["type"] == "UnknownFormatError"
    assert "no reader recognises this file" in doc["error"]["message"]


def test_one_sample_findings_are_singular() -> None:
    t = np.arange(5) * 0.01
    acc = np.zeros((5, 3))
    acc[2, 0] = np.nan
    s = build_stream(name="x", t_s=t, acc=acc)
    (f,) = [f for f in s.findings if f.code == "nan_values"]
    assert f.message.startswith("1 sample has missing")
