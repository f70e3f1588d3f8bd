"""Generic CSV through column maps: InterSense preset, sidecar maps, multi-stream phone files, units."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import msdata
from msdata.errors import FormatError, ParameterError
from msdata.io import write_columns_csv
from msdata.io.columns import parse_column_map

DATA = Path(__file__).parent / "data"
ROOT = Path(__file__).resolve().parents[1]
G0 = 9.80665  # standard gravity, m/s²


def test_intersense_preset_angles_and_frames() -> None:
    s = msdata.load_stream(DATA / "ic3_logger.csv")
    assert s.name == "intersense"
    assert s.reference_frame == "NED" and s.sensor_axes == "FRD"
    assert s.quantities == ("gyr", "orientation")
    assert s.start_ns == 100_000_000_000  # TimeStamp 100.000000 s
    R = s.rotation()  # NED_from_body, body x forward / y right / z down
    x, y = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    # row 1: yaw +90° (clockwise from above): the nose points east
    np.testing.assert_allclose(R[1].apply(x), [0, 1, 0], atol=1e-12)
    # row 2: pitch +30°: nose up, i.e. negative down-component
    np.testing.assert_allclose(R[2].apply(x), [np.cos(np.pi / 6), 0, -0.5], atol=1e-12)
    # row 3: roll +45°: right side down, the right axis gets a positive down-component
    np.testing.assert_allclose(R[3].apply(y), [0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-12)
    np.testing.assert_allclose(s.gyr[1], [0, 0, 0.1])  # rad/s, unchanged


def test_sidecar_map_units_to_si() -> None:
    s = msdata.load_stream(DATA / "head_acc.csv")
    assert s.name == "head" and s.nominal_rate_hz == 100.0
    raw = np.loadtxt(DATA / "head_acc.csv", delimiter=";", skiprows=1)
    np.testing.assert_allclose(np.asarray(s.t), raw[:, 0] / 1000.0)
    np.testing.assert_allclose(s.acc, raw[:, 1:4] * G0)
    np.testing.assert_allclose(s.gyr, np.radians(raw[:, 4:7]))
    assert s.clock == "time_ms"
    assert any("sidecar" in line for line in s.log)


def test_sensorlog_file_gives_three_streams_with_own_clocks() -> None:
    streams = {s.name: s for s in msdata.load(DATA / "sensorlog.csv")}
    assert set(streams) == {"accelerometer", "gyro", "motion"}
    acc = streams["accelerometer"]
    # CoreMotion: a phone lying face up reads z = -1 g; specific force is +g up
    np.testing.assert_allclose(acc.acc[0], [0, 0, G0])
    assert acc.start_ns == 5_000_000_000_000
    gyro = streams["gyro"]
    assert gyro.start_ns - acc.start_ns == 3_000_000  # its own time column, 3 ms later
    motion = streams["motion"]
    assert motion.n_samples == 3  # the last row has no motion sample
    np.testing.assert_allclose(
        Rotation.from_quat(motion.quat[1]).as_euler("ZYX", degrees=True), [90, 0, 0], atol=1e-5
    )


def test_flat_options_and_datetime_time(tmp_path: Path) -> None:
    p = tmp_path / "logger.csv"
    p.write_text(
        "when,AX,AY,AZ,yaw_deg,pitch_deg,roll_deg\n"
        "2024-05-01T12:00:00.000,0,0,1000,10,0,0\n"
        "2024-05-01T12:00:00.020,0,0,1000,20,0,0\n"
        "2024-05-01T12:00:00.040,0,0,1000,30,0,0\n"
    )
    s = msdata.load_stream(
        p,
        time="when",
        time_unit="datetime",
        acc=["AX", "AY", "AZ"],
        acc_unit="mg",
        euler=["yaw_deg", "pitch_deg", "roll_deg"],
        euler_order="ZYX",
        euler_unit="deg",
        reference_frame="ENU",
        name="dash",
    )
    assert s.clock == "when (UTC)"
    assert s.start_ns == np.datetime64("2024-05-01T12:00:00", "ns").astype(np.int64)
    np.testing.assert_allclose(np.asarray(s.t), [0, 0.02, 0.04])
    np.testing.assert_allclose(s.acc[:, 2], G0)
    np.testing.assert_allclose(Rotation.from_quat(s.quat).as_euler("ZYX", degrees=True)[:, 0], [10, 20, 30])
    # a time zone for naive date-times
    s2 = msdata.load_stream(
        p, time="when", time_unit="datetime", timezone="Europe/Berlin", acc=["AX", "AY", "AZ"]
    )
    assert s.start_ns - s2.start_ns == 2 * 3600 * 10**9  # CEST = UTC+2


def test_toml_map_with_extras_and_ns_time(tmp_path: Path) -> None:
    data = tmp_path / "rig.tsv"
    data.write_text(
        "t_ns\tgx\tgy\tgz\tspeed_cm_s\n"
        "1700000000000000000\t1\t0\t0\t1000\n"
        "1700000000010000001\t2\t0\t0\t2000\n"
    )
    cmap = tmp_path / "rig.toml"
    cmap.write_text(
        'delimiter = "\\t"\n[[stream]]\nname = "rig"\n'
        '[stream.time]\ncolumn = "t_ns"\nunit = "ns"\n'
        '[stream.gyr]\ncolumns = ["gx", "gy", "gz"]\nunit = "deg/s"\n'
        '[stream.extras]\nspeed = { column = "speed_cm_s", unit = "m/s", scale = 0.01 }\n'
    )
    s = msdata.load_stream(data, columns=cmap)
    assert s.start_ns == 1_700_000_000_000_000_000  # exact integer ns
    assert s.t[1] == pytest.approx(0.010000001, abs=1e-12)
    np.testing.assert_allclose(s.extras["speed"], [10.0, 20.0])
    assert s.extras_units["speed"] == "m_s"


@pytest.mark.parametrize(
    ("text", "options", "exc", "match"),
    [
        (
            "t,ax,ay,az\n0,1,2,3\n",
            {"time": "t", "acc": ["ax", "ay", "AZZ"]},
            FormatError,
            r"columns missing.*AZZ.*'t', 'ax', 'ay', 'az'",
        ),
        (
            "t;ax;ay;az\n0;1;2;3\n",
            {"time": "t", "acc": ["ax", "ay", "az"], "delimiter": ","},
            FormatError,
            r"single column.*delimiter",
        ),
        ("t,ax,ay,az\n", {"time": "t", "acc": ["ax", "ay", "az"]}, FormatError, "header only"),
        (
            "t,ax,ay,az\n0,1,2,3\n1,1,x,3\n",
            {"time": "t", "acc": ["ax", "ay", "az"]},
            FormatError,
            r"non-numeric.*'x'",
        ),
        (
            "t,ax,ay,az\n0,1,2,3\n",
            {"time": "t", "acc": ["ax", "ay", "az"], "acc_unit": "furlong"},
            ParameterError,
            "unknown unit",
        ),
        (
            "t,ax,ay,az\n0,1,2,3\n",
            {"time": "t", "time_unit": "fortnight", "acc": ["ax", "ay", "az"]},
            ParameterError,
            "unknown time unit",
        ),
        (
            "t,ax,ay,az\n0,1,2,3\n-1,1,2,3\n",
            {"time": "t", "acc": ["ax", "ay", "az"]},
            FormatError,
            "times go backwards",
        ),
        (
            "t ax ay az\n0 1 2 3\n1  2 3\n",
            {"time": "t", "acc": ["ax", "ay", "az"]},
            FormatError,
            "space-delimited file with empty cells",
        ),
        ("t,ax,ay,az\n0,1,2,3\n", {"time": "t", "acc": ["ax", "ay"]}, ParameterError, "needs 3 column names"),
        (
            "t,ax,ay,az\n0,1,2,3,4,5\n",
            {"time": "t", "acc": ["ax", "ay", "az"]},
            FormatError,
            "rows do not match",
        ),
        ("a,b\n1,2\n", {}, ParameterError, "no column map"),
    ],
    ids=[
        "unknown-column",
        "wrong-delimiter",
        "header-only",
        "text-in-numbers",
        "bad-unit",
        "bad-time-unit",
        "non-monotonic",
        "space-empty-cells",
        "wrong-axis-count",
        "long-row",
        "no-map",
    ],
)
def test_bad_csv_inputs(tmp_path: Path, text: str, options: dict, exc: type, match: str) -> None:
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(exc, match=match):
        msdata.load(p, format="columns", **options)


def test_duplicate_and_nan_rows_are_findings(tmp_path: Path) -> None:
    p = tmp_path / "dups.csv"
    p.write_text("t,ax,ay,az\n0,1,2,3\n0.01,1,2,3\n0.01,5,5,5\n0.02,,,\n0.03,1,,3\n")
    s = msdata.load_stream(p, time="t", acc=["ax", "ay", "az"])
    codes = {f.code: f.count for f in s.findings}
    assert codes["duplicate_times"] == 1
    assert codes["nan_rows"] == 1
    assert codes["nan_values"] == 1
    np.testing.assert_allclose(np.asarray(s.t), [0, 0.01, 0.03])
    p.write_text("t,ax,ay,az\n0,1,2,3\n0.02,1,2,3\n0.01,5,5,5\n")
    u = msdata.load_stream(p, time="t", acc=["ax", "ay", "az"], allow_unsorted=True)
    np.testing.assert_allclose(u.acc[1], [5, 5, 5])
    assert [f.code for f in u.findings] == ["unsorted_times"]


def test_unknown_map_keys_are_named(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match=r"unknown keys.*acceleration"):
        parse_column_map({"stream": [{"name": "a", "acceleration": {"columns": ["x", "y", "z"]}}]})
    bad = tmp_path / "m.toml"
    bad.write_text("[[stream]\nname=")
    with pytest.raises(ParameterError, match="invalid TOML"):
        parse_column_map(bad)


def test_every_toml_example_of_the_docs_parses_and_works(tmp_path: Path) -> None:
    doc = ROOT / "docs" / "importers.md"
    if not doc.is_file():
        pytest.skip("docs/importers.md not present")
    blocks = re.findall(r"```toml\n(.*?)```", doc.read_text(), re.S)
    blocks = [b for b in blocks if "[[drives]]" not in b]  # the session manifests: tests/test_real_logs.py
    assert len(blocks) >= 3
    import tomllib

    for i, b in enumerate(blocks):
        raw = tomllib.loads(b)
        cm = parse_column_map(raw)
        assert cm.streams
        # and each example works: streams written through the map read back through it
        streams = {}
        for k, spec in enumerate(cm.streams):
            n = 20
            rng = np.random.default_rng(k)
            kw: dict = {"t_s": np.arange(n) / 50.0, "epoch_ns": 1_714_564_800_000_000_000}
            if spec.acc:
                kw["acc"] = rng.normal(size=(n, 3))
            if spec.gyr:
                kw["gyr"] = rng.normal(size=(n, 3))
            if spec.quat or spec.euler:
                kw["quat"] = Rotation.from_euler("ZYX", rng.uniform(-1.2, 1.2, (n, 3))).as_quat()
            if isinstance(spec.extras, dict) and spec.extras:
                kw["extras"] = {key: rng.normal(size=n) for key in spec.extras}
            streams[spec.name] = msdata.build_stream(name=spec.name, **kw)
        path = write_columns_csv(tmp_path / f"example{i}.csv", streams, raw, decimals=None)
        got = {s.name: s for s in msdata.load(path, columns=raw)}
        for name, s in streams.items():
            r = got[name]
            assert abs(r.start_ns - s.start_ns) < 1000  # µs-resolution date-times
            for q in ("acc", "gyr"):
                if getattr(s, q) is not None:
                    # a blank column is an axis the logger does not record: NaN on reading
                    qs = getattr(next(sp for sp in cm.streams if sp.name == name), q)
                    blank = [qs.axis_order()[j] for j, c in enumerate(qs.columns) if not c]
                    rec = [j for j in range(3) if j not in blank]
                    assert np.isnan(getattr(r, q)[:, blank]).all()
                    np.testing.assert_allclose(
                        getattr(r, q)[:, rec], getattr(s, q)[:, rec], rtol=1e-9, atol=1e-12
                    )
            if s.quat is not None:
                assert np.degrees((Rotation.from_quat(s.quat).inv() * r.rotation()).magnitude()).max() < 1e-6


@pytest.mark.parametrize("preset", ["intersense_ic3", "sensorlog"])
def test_writer_round_trip_with_presets(tmp_path: Path, preset: str) -> None:
    rng = np.random.default_rng(3)
    n = 50
    q = Rotation.from_euler("ZYX", rng.uniform(-1.2, 1.2, (n, 3))).as_quat()
    base = {"t_s": np.arange(n) / 180.0, "epoch_ns": 12_000_000_000}
    if preset == "intersense_ic3":
        s = msdata.build_stream(name="intersense", quat=q, gyr=rng.normal(size=(n, 3)), **base)
        streams: dict = {"intersense": s}
    else:
        acc = msdata.build_stream(name="accelerometer", acc=rng.normal(size=(n, 3)), **base)
        gyr = msdata.build_stream(
            name="gyro",
            gyr=rng.normal(size=(n - 5, 3)),
            t_s=np.arange(n - 5) / 100.0,
            epoch_ns=12_003_000_000,
        )
        streams = {
            "accelerometer": acc,
            "gyro": gyr,
            "motion": msdata.build_stream(name="motion", quat=q, **base),
        }
    path = write_columns_csv(tmp_path / "out.csv", streams, preset)
    got = {s.name: s for s in msdata.load(path)}
    assert set(got) == set(streams)
    for name, s in streams.items():
        r = got[name]
        assert r.n_samples == s.n_samples
        np.testing.assert_allclose(np.asarray(r.t), np.asarray(s.t), atol=2e-9)
        assert abs(r.start_ns - s.start_ns) <= 1
        for qn in ("acc", "gyr"):
            if getattr(s, qn) is not None:
                np.testing.assert_allclose(getattr(r, qn), getattr(s, qn), atol=1e-8)
        if s.quat is not None:
            ang = np.degrees((Rotation.from_quat(s.quat).inv() * r.rotation()).magnitude())
            assert ang.max() < 1e-6


def test_an_axis_the_logger_does_not_record_is_nan_not_missing(tmp_path: Path) -> None:
    """CAN-bus style logs carry only longitudinal and lateral acceleration (in g): a blank column
    name in the map marks the axis that is not recorded."""
    import numpy as np

    import msdata

    csv = tmp_path / "can.csv"
    rows = ["Seconds,Acceleration Gs,Lateral Gs,Speed (MPH)"]
    rows += [f"{0.1 * i:.1f},{0.01 * i:.3f},{-0.02 * i:.3f},30" for i in range(20)]
    csv.write_text("\n".join(rows) + "\n", encoding="utf-8")
    (s,) = msdata.load(
        csv,
        columns={
            "stream": [
                {
                    "name": "can",
                    "time": {"column": "Seconds", "unit": "s"},
                    "acc": {"columns": ["Acceleration Gs", "Lateral Gs", ""], "unit": "g"},
                    "extras": {"speed": {"column": "Speed (MPH)", "unit": "m_s", "scale": 0.44704}},
                }
            ]
        },
    )
    assert s.acc is not None
    np.testing.assert_allclose(s.acc[5, :2], [0.05 * 9.80665, -0.10 * 9.80665], rtol=1e-12)
    assert np.isnan(s.acc[:, 2]).all()
    codes = {f.code for f in s.findings}
    assert "axis_not_recorded" in codes and "nan_values" not in codes
    np.testing.assert_allclose(s.extras["speed"], 30 * 0.44704)
    with pytest.raises(msdata.ParameterError, match="every axis is blank"):
        msdata.load(csv, columns={"stream": [{"time": {"column": "Seconds"}, "acc": ["", "", ""]}]})


def test_negated_columns_free_axis_order_and_per_axis_scale(tmp_path: Path) -> None:
    """A CAN export with lateral acceleration positive to the right: ``-Lateral Gs`` turns it to y left;
    the columns may hold the axes in any order (``order``), and ``scale`` may be one factor per column."""
    csv = tmp_path / "can.csv"
    rows = ["Seconds,Lateral Gs,Acceleration Gs,yaw_cw_dps"]
    rows += [f"{0.1 * i:.1f},{0.02 * i:.3f},{0.01 * i:.3f},{0.5 * i:.2f}" for i in range(20)]
    csv.write_text("\n".join(rows) + "\n", encoding="utf-8")
    cmap = {
        "stream": [
            {
                "name": "can",
                "time": {"column": "Seconds", "unit": "s"},
                "acc": {"columns": ["-Lateral Gs", "Acceleration Gs", ""], "order": "yxz", "unit": "g"},
                "gyr": {"columns": ["", "", "yaw_cw_dps"], "unit": "deg/s", "scale": [1.0, 1.0, -1.0]},
            }
        ]
    }
    (s,) = msdata.load(csv, columns=cmap)
    assert s.acc is not None and s.gyr is not None
    i = 7
    # x forward = Acceleration Gs, y left = −(Lateral Gs, positive right), z not recorded
    np.testing.assert_allclose(s.acc[i, :2], [0.07 * G0, -0.14 * G0], rtol=1e-12)
    assert np.isnan(s.acc[:, 2]).all()
    # a clockwise yaw rate turned into the right-hand z rate
    np.testing.assert_allclose(s.gyr[i, 2], -np.radians(3.5), rtol=1e-12)
    assert np.isnan(s.gyr[:, :2]).all()
    assert any("-1 × 'Lateral Gs' → y" in line for line in s.log)
    # the writer is the inverse: the same map writes the file back with the CAN's own signs and order
    back = tmp_path / "back.csv"
    write_columns_csv(back, s, cmap)
    head = back.read_text().splitlines()
    assert head[0].split(",") == ["Seconds", "Lateral Gs", "Acceleration Gs", "yaw_cw_dps"]
    assert [float(v) for v in head[1 + i].split(",")[1:]] == pytest.approx([0.14, 0.07, 3.5])
    (r,) = msdata.load(back, columns=cmap)
    np.testing.assert_allclose(r.acc, s.acc, rtol=1e-9)
    # flat options accept the same spelling
    f = msdata.load_stream(
        csv, time="Seconds", acc=["-Lateral Gs", "Acceleration Gs", ""], acc_order="yxz", acc_unit="g"
    )
    np.testing.assert_allclose(f.acc, s.acc)


@pytest.mark.parametrize(
    ("acc", "match"),
    [
        ({"columns": ["a", "b", "c"], "order": "xxy"}, "invalid axis order"),
        ({"columns": ["a", "b", "c"], "scale": [1, 2]}, "invalid scale"),
        ({"columns": ["a", "b", "c"], "scale": "big"}, "invalid scale"),
    ],
)
def test_bad_axis_order_and_scale_are_named(acc: dict[str, object], match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        parse_column_map({"stream": [{"time": "t", "acc": acc}]})
    with pytest.raises(ParameterError, match="quaternion component cannot be negated"):
        parse_column_map({"stream": [{"time": "t", "quat": ["w", "-x", "y", "z"]}]})


def test_coarse_datetime_with_a_fine_elapsed_column(tmp_path: Path) -> None:
    """A CAN logger writes 'Time' with whole seconds and 'Seconds' elapsed: alone the date-time loses
    98 % of the 50 Hz samples (critical), combined with the fine column every sample keeps its time,
    anchored to UTC to within one sample interval."""
    import pandas as pd

    t0 = pd.Timestamp("2018-04-08 10:31:37.37", tz="UTC")  # the logger started 0.37 s into a second
    elapsed = np.arange(0, 60, 0.02)
    true = t0 + pd.to_timedelta(elapsed, unit="s")
    coarse = true.floor("s").strftime("%Y-%m-%d %H:%M:%S")  # truncated to whole seconds
    p = tmp_path / "can.csv"
    lateral = np.round(0.1 * np.sin(elapsed), 6)
    pd.DataFrame({"Time": coarse, "Seconds": np.round(elapsed + 12.5, 3), "Lateral Gs": lateral}).to_csv(
        p, index=False
    )
    base = {"name": "can", "acc": {"columns": ["", "-Lateral Gs", ""], "unit": "g"}}
    (coarse_only,) = msdata.load(
        p, columns={"stream": [{**base, "time": {"column": "Time", "unit": "datetime"}}]}
    )
    (dup,) = [f for f in coarse_only.findings if f.code == "duplicate_times"]
    n_seconds = len(set(coarse))
    assert dup.severity == "critical" and coarse_only.n_samples == n_seconds == 61
    assert dup.count == elapsed.size - n_seconds and "time.fine" in dup.message
    tspec = {"column": "Time", "unit": "datetime", "fine": {"column": "Seconds", "unit": "s"}}
    (s,) = msdata.load(p, columns={"stream": [{**base, "time": tspec}]})
    assert s.n_samples == elapsed.size
    assert "duplicate_times" not in {f.code for f in s.findings}
    np.testing.assert_allclose(np.diff(s.t), 0.02, atol=1e-9)
    assert s.clock == "Time (UTC) + Seconds"
    assert abs(s.start_ns - t0.value) <= 20_000_000  # within one sample interval of the true UTC start
    assert s.start_ns <= t0.value  # the largest coarse − fine is a lower bound of the true offset
    # flat options spell the same
    f = msdata.load_stream(
        p, time="Time", time_unit="datetime", time_fine="Seconds", acc=["", "-Lateral Gs", ""]
    )
    assert f.start_ns == s.start_ns and f.n_samples == s.n_samples
    # a fine clock that jumps against the coarse one is reported
    jumped = np.round(elapsed + 12.5 + np.where(elapsed > 30, 2.0, 0.0), 3)
    pd.DataFrame({"Time": coarse, "Seconds": jumped, "Lateral Gs": lateral}).to_csv(p, index=False)
    (j,) = msdata.load(p, columns={"stream": [{**base, "time": tspec}]})
    assert "time_columns_disagree" in {f.code for f in j.findings}
