"""Issue 22, items 4 and 9: date-times with fractional seconds and time zones, irregular logs without a
rate, the SensorLog rotation-rate choice and bit-identical Parquet round trips.

The references are independent of msdata's parsing: numpy's ``datetime64`` and the standard library's
``zoneinfo`` for the times, numpy for the interval counts."""

from __future__ import annotations

import datetime as dt
import re
import tomllib
from pathlib import Path
from zoneinfo import ZoneInfo

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

import msdata
from msdata.cli import _register, app
from msdata.errors import FormatError
from msdata.io import write_parquet

ROOT = Path(__file__).resolve().parents[1]
G0 = 9.80665
NY = ZoneInfo("America/New_York")


def _utc_ns(text: str) -> int:
    """ns since 1970 of a naive ISO-like date-time string taken as UTC (numpy's own parser)."""
    return int(np.datetime64(text.replace(" ", "T"), "ns").astype(np.int64))


def _codes(s: msdata.Stream) -> list[str]:
    return [f.code for f in s.findings]


# ---------------------------------------------------------------------------------- fractional seconds
def test_a_format_without_f_accepts_fractional_seconds_exactly(tmp_path: Path) -> None:
    stamps = [
        "2018-04-08 10:31:37.370001",
        "2018-04-08 10:31:38",
        "2018-04-08 10:31:38.5",
        "2018-04-08 10:31:39.123456789",
        "2018-04-08 10:31:40,25",
    ]
    p = tmp_path / "log.csv"
    p.write_text("Time;ax\n" + "".join(f"{t};{i}\n" for i, t in enumerate(stamps)), encoding="utf-8")
    s = msdata.load_stream(
        p,
        time="Time",
        time_unit="datetime",
        time_format="%Y-%m-%d %H:%M:%S",
        timezone="UTC",
        acc=["ax", "ax", "ax"],
    )
    want = [_utc_ns(t.replace(",", ".")) for t in stamps]
    got = [s.epoch_ns + round(float(x) * 1e9) for x in s.t]
    assert got == want  # to the ns: microseconds and nanoseconds kept
    assert "time_zone_assumed" not in _codes(s)


def test_a_wrong_format_names_file_column_row_format_value_and_fix(tmp_path: Path) -> None:
    p = tmp_path / "log.csv"
    p.write_text("Time,ax\n2018-04-08 10:31:37.1,0\n08.04.2018 10:31:38,0\n", encoding="utf-8")
    with pytest.raises(FormatError) as err:
        msdata.load_stream(
            p, time="Time", time_unit="datetime", time_format="%Y-%m-%d %H:%M:%S", acc=["ax"] * 3
        )
    msg = str(err.value)
    for part in ("log.csv", "'Time'", "'%Y-%m-%d %H:%M:%S'", "'08.04.2018 10:31:38'", "line 3", "Fix:"):
        assert part in msg, (part, msg)


# ---------------------------------------------------------------------------------- time zones
def _naive_log(p: Path) -> list[str]:
    stamps = [f"2018-04-08 10:31:{37 + i * 0.25:09.6f}" for i in range(8)]
    p.write_text("Time,ax\n" + "".join(f"{t},0\n" for t in stamps), encoding="utf-8")
    return stamps


def test_naive_date_times_without_a_zone_are_a_finding_not_silently_utc(tmp_path: Path) -> None:
    p = tmp_path / "can.csv"
    stamps = _naive_log(p)
    kw = {"time": "Time", "time_unit": "datetime", "acc": ["ax"] * 3}
    s = msdata.load_stream(p, **kw)
    (f,) = [f for f in s.findings if f.code == "time_zone_assumed"]
    assert (
        f.severity == "warning" and "read as UTC" in f.message and 'timezone = "Europe/Berlin"' in f.message
    )
    assert "can" in f.message and "'Time'" in f.message
    assert s.start_ns == _utc_ns(stamps[0])
    # with the zone: no finding, and the times are the zone's (zoneinfo as the reference)
    ny = msdata.load_stream(p, timezone="America/New_York", **kw)
    assert "time_zone_assumed" not in _codes(ny)
    ref = dt.datetime.strptime(stamps[0], "%Y-%m-%d %H:%M:%S.%f").replace(tzinfo=NY)
    assert ny.start_ns == round(ref.timestamp() * 1e6) * 1000
    assert ny.start_ns - s.start_ns == 4 * 3600 * 10**9  # EDT on 8 April 2018: UTC−4


def test_the_zone_is_required_when_another_source_has_absolute_times(tmp_path: Path) -> None:
    from msdata.pipeline.load import load_streams
    from msdata.session import load_session

    can = tmp_path / "can.csv"
    stamps = _naive_log(can)
    n = 400
    imu = msdata.build_stream(
        name="xs",
        t_s=np.arange(n) / 100.0,
        epoch_ns=_utc_ns(stamps[0]),
        acc=np.tile([0, 0, G0], (n, 1)),
        quat=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
    )
    write_parquet(tmp_path / "imu.parquet", imu)  # absolute times: ns since 1970, UTC
    (tmp_path / "can.csv.columns.toml").write_text(
        '[[stream]]\nname = "can"\ntime = { column = "Time", unit = "datetime" }\n'
        'acc = { columns = ["ax", "ax", "ax"], unit = "g" }\n',
        encoding="utf-8",
    )
    sensors = "".join(
        f'[[sensors]]\nid = "{i}"\nkind = "{k}"\nformat = "{f}"\n\n'
        for i, k, f in (
            ("xs", "vehicle_imu", "parquet"),
            ("head", "head_orientation", "parquet"),
            ("can", "head_acc", "columns"),
        )
    )
    drive = (
        'driver = "P1"\nvehicle_imu = { sensor = "xs", file = "imu.parquet" }\n'
        'head_acc.driver = { sensor = "can", file = "can.csv" }\n'
        'head_orientation.driver = { sensor = "head", file = "imu.parquet" }\n'
    )
    (tmp_path / "session.toml").write_text(
        f'[session]\nname = "tz"\n\n{sensors}\n[[participants]]\nid = "P1"\n\n'
        f'[[drives]]\nid = "d1"\ncondition = "city"\nruns = [1]\n{drive}',
        encoding="utf-8",
    )
    session = load_session(tmp_path)
    loaded = load_streams(session.drives["d1"])
    (f,) = [f for f in loaded.findings if f.code == "time_zone_required"]
    assert f.severity == "critical" and f.stream == "head_acc[driver]" and "vehicle_imu" in f.message
    assert 'timezone = "Europe/Berlin"' in f.message
    assert not [f for f in loaded.findings if f.code == "time_zone_assumed"]


# ---------------------------------------------------------------------------------- the docs' CAN map
def _doc_can_map() -> str:
    text = (ROOT / "docs" / "importers.md").read_text(encoding="utf-8")
    (block,) = [b for b in re.findall(r"```toml\n(.*?)```", text, re.S) if b.startswith("# can.columns.toml")]
    return block


def _can_export(
    path: Path, *, rng: np.random.Generator, n: int = 4000, tz: ZoneInfo = NY
) -> NDArray[np.int64]:
    """A CAN export as the docs describe it: local date-times with microseconds, elapsed seconds, an
    irregular 11–12 Hz rate and one 0.6 s dropout. Returns the true UTC ns of every row."""
    dt_s = 1.0 / rng.uniform(11.0, 12.0, n - 1)
    dt_s[n // 2] = 0.6
    t_us = np.concatenate([[0], np.cumsum(np.round(dt_s * 1e6))]).astype(np.int64)
    start = dt.datetime(2018, 4, 8, 10, 31, 37, 370000, tzinfo=tz)
    rows = ["Time,Seconds,Latitude / Y Position (Degrees),Acceleration Gs,Lateral Gs,Speed (MPH)"]
    utc = []
    for k, us in enumerate(t_us):
        when = start + dt.timedelta(microseconds=int(us))
        utc.append(round(when.timestamp() * 1e6) * 1000)
        ax, ay = 0.1 * np.sin(k / 50), -0.2 * np.cos(k / 40)
        rows.append(
            f"{when.strftime('%Y-%m-%d %H:%M:%S.%f')},{us / 1e6:.6f},40.7,{ax:.6f},{ay:.6f},{30 + k % 7}"
        )
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return np.asarray(utc, dtype=np.int64)


def test_the_documented_can_map_reads_a_local_microsecond_irregular_export(tmp_path: Path) -> None:
    block = _doc_can_map()
    assert "rate_hz" not in block and "timezone" in block
    zone = tomllib.loads(block)["stream"][0]["time"]["timezone"]
    (tmp_path / "can.columns.toml").write_text(block, encoding="utf-8")
    truth = _can_export(tmp_path / "can.csv", rng=np.random.default_rng(22), tz=ZoneInfo(zone))
    s = msdata.load_stream(tmp_path / "can.csv", columns=str(tmp_path / "can.columns.toml"))
    assert s.n_samples == truth.size
    got = s.epoch_ns + np.round(np.asarray(s.t) * 1e9).astype(np.int64)
    assert np.abs(got - truth).max() <= 1  # to the ns: the µs of the strings kept, no float rounding
    codes = _codes(s)
    assert "time_zone_assumed" not in codes and "rate_mismatch" not in codes
    d = np.diff(truth) / 1e9
    n_gaps = int((d > 1.5 * np.median(d)).sum())
    assert n_gaps == 1
    (gap,) = [f for f in s.findings if f.code == "gap"]
    assert gap.count == n_gaps and "median" in gap.message
    np.testing.assert_allclose(s.acc[:3, 1], [0.2 * np.cos(k / 40) * G0 for k in range(3)], atol=1e-5)


def test_a_rate_far_from_the_data_is_one_finding_not_thousands_of_gaps(tmp_path: Path) -> None:
    block = _doc_can_map().replace('name = "can"', 'name = "can"\nrate_hz = 20.0')
    (tmp_path / "can.columns.toml").write_text(block, encoding="utf-8")
    truth = _can_export(tmp_path / "can.csv", rng=np.random.default_rng(5))
    s = msdata.load_stream(tmp_path / "can.csv", columns=str(tmp_path / "can.columns.toml"))
    d = np.diff(truth) / 1e9
    (mm,) = [f for f in s.findings if f.code == "rate_mismatch"]
    assert "20 Hz" in mm.message and f"{1 / np.median(d):.4g} Hz" in mm.message and "median" in mm.message
    (gap,) = [f for f in s.findings if f.code == "gap"]
    assert gap.count == int((d > 1.5 * np.median(d)).sum()) == 1
    assert int((d > 1.5 / 20.0).sum()) > 3000  # what judging against 20 Hz would have reported
    # the stream's rate is the log's (median interval), not the stated 20 Hz; inspect says both
    assert s.rate_hz == pytest.approx(1 / np.median(d), rel=1e-9) and s.nominal_rate_hz == 20.0
    _register()
    cmd = ["inspect", str(tmp_path / "can.csv"), "--columns", str(tmp_path / "can.columns.toml")]
    res = CliRunner().invoke(app, cmd)
    assert res.exit_code == 0, res.output
    assert f"{1 / np.median(d):.4g} Hz (median interval; the file states 20 Hz)" in res.output


def test_a_regular_log_keeps_judging_gaps_against_its_stated_rate() -> None:
    t = np.arange(1000) / 100.0
    t = np.delete(t, [500, 501])  # a gap of 3 intervals: 1.5 × 1/100 s
    s = msdata.build_stream(name="x", t_s=t * 1.01, acc=np.zeros((t.size, 3)), nominal_rate_hz=100.0)
    # 1 % slower than stated (within 20 %): every interval 10.1 ms, gaps still against 1/100 s
    (gap,) = [f for f in s.findings if f.code == "gap"]
    assert gap.count == 1 and "nominal" in gap.message
    assert "rate_mismatch" not in _codes(s)


# ---------------------------------------------------------------------------------- SensorLog
def _sensorlog_csv(path: Path, *, corrected: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A SensorLog-like CSV with the raw gyro (true ω + a bias) and, if ``corrected``, the
    bias-corrected motionRotationRate (true ω) on the motion rows (2 ms later)."""
    n = 300
    rng = np.random.default_rng(9)
    t = 5000.0 + np.arange(n) / 100.0
    omega = rng.normal(scale=0.3, size=(n, 3))
    raw = omega + np.array([0.002, -0.004, 0.012])
    q = Rotation.from_euler("z", np.linspace(0, 1, n)[:, None]).as_quat()
    cols = ["loggingTime(txt)", "accelerometerTimestamp_sinceReboot(s)"]
    cols += [f"accelerometerAcceleration{a}(G)" for a in "XYZ"]
    cols += ["gyroTimestamp_sinceReboot(s)", *[f"gyroRotation{a}(rad/s)" for a in "XYZ"]]
    cols += ["motionTimestamp_sinceReboot(s)", *[f"motionQuaternion{a}(R)" for a in "XYZW"]]
    if corrected:
        cols += [f"motionRotationRate{a}(rad/s)" for a in "XYZ"]
    lines = [",".join(cols)]
    for k in range(n):
        cells = [f"2024-05-01T12:00:{k / 100:06.3f}+02:00", f"{t[k]:.6f}", "0", "0", "-1"]
        cells += [f"{t[k] + 0.001:.6f}", *(f"{v:.9f}" for v in raw[k])]
        cells += [f"{t[k] + 0.002:.6f}", *(f"{v:.9f}" for v in q[k])]
        if corrected:
            cells += [f"{v:.9f}" for v in omega[k]]
        lines.append(",".join(cells))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return t, omega, raw


@pytest.mark.parametrize("corrected", [True, False])
def test_sensorlog_prefers_the_bias_corrected_rotation_rate(tmp_path: Path, corrected: bool) -> None:
    t, omega, raw = _sensorlog_csv(tmp_path / "sensorlog.csv", corrected=corrected)
    gyro = msdata.load_stream(tmp_path / "sensorlog.csv", stream="gyro")
    want, dt_s = (omega, 0.002) if corrected else (raw, 0.001)
    np.testing.assert_allclose(gyro.gyr, want, atol=1e-9)
    assert abs(gyro.start_ns - round((t[0] + dt_s) * 1e9)) <= 1
    (f,) = [f for f in gyro.findings if f.code == "rotation_rate_source"]
    assert f.severity == "info"
    first = "gyr from 'motionRotationRateX(rad/s)'"
    assert (first if corrected else "gyr from the fallback 'gyroRotationX(rad/s)'") in f.message
    assert "bias" in f.message
    if corrected:  # the mean yaw rate no longer carries the raw gyro's 0.012 rad/s bias
        assert abs(gyro.gyr[:, 2].mean() - omega[:, 2].mean()) < 1e-9


# ---------------------------------------------------------------------------------- Parquet
def test_parquet_exports_read_back_bit_identical(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    n = 3419
    q = Rotation.from_euler("ZYX", rng.uniform(-3, 3, (n, 3))).as_quat()
    q = q / np.linalg.norm(q, axis=1)[:, None]  # unit to rounding: norms of 1 ± 1 ULP
    assert (np.linalg.norm(q, axis=1) != 1.0).any()  # renormalising again would change some rows
    s = msdata.build_stream(
        name="imu",
        t_s=np.cumsum(rng.uniform(0.009, 0.011, n)),
        epoch_ns=1_523_183_497_370_001_000,
        acc=rng.normal(size=(n, 3)),
        gyr=rng.normal(size=(n, 3)),
        quat=q,
        extras={"speed": rng.uniform(0, 30, n)},
        extras_units={"speed": "m_s"},
    )
    assert np.array_equal(s.quat, q)  # built as given: already unit within 1e-6
    r = msdata.load_stream(write_parquet(tmp_path / "imu.parquet", s))
    a, b = s.to_frame(), r.to_frame()
    assert list(a.columns) == list(b.columns)
    for c in a.columns:
        assert np.array_equal(a[c].to_numpy(), b[c].to_numpy()), c
    assert r.epoch_ns == s.epoch_ns and np.array_equal(r.t, s.t)


def test_quaternions_off_unit_length_are_still_normalised() -> None:
    q = np.array([[0.0, 0.0, 0.0, 1.0 + 1e-4], [0.0, 0.0, 0.0, 1.0 + 1e-8], [0.0, 0.0, 0.0, 2.0]])
    s = msdata.build_stream(name="q", t_s=np.arange(3.0), quat=q)
    np.testing.assert_array_equal(s.quat[:, 3], [1.0, 1.0 + 1e-8, 1.0])  # within 1e-6: kept as given
    (f,) = [f for f in s.findings if f.code == "quat_not_unit"]
    assert f.count == 1  # only the one > 1e-3 off is a finding
