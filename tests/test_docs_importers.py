"""Every example of ``docs/importers.md`` runs as written (issue 22, item 10).

The ```toml and ```python blocks are taken from the markdown, each named by its section heading and its
index within the section (``Complete examples#2``), so a failure says which example broke. Each is run
on files generated in ``tmp_path`` with the traits of the real layouts (microsecond local date-times, an
irregular 11–12 Hz CAN rate, one SensorLog file with three streams, per-sensor Android files in earth axes,
an event table with other column names): column maps through the ``columns`` reader, manifests through
``load_session`` and the drive analysis (SVC off), python blocks ``exec``'d beside the files they name.
The checks are the generated values in SI units, the sample counts and no critical finding. A block
without a case here (and not listed in ``ILLUSTRATIVE`` with a reason) fails the coverage test.
"""

from __future__ import annotations

import ast
import re
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from car_drive import RUN_S, RUN_STARTS, G, make_drive
from logger_layouts import ANDROID_T0_NS, CAN_START, PHONE_MOUNT, write_android, write_can, write_sensorlog
from scipy.spatial.transform import Rotation

import msdata
from msdata.pipeline import analyse_drive, resolve_options
from msdata.session import load_session

DOC = Path(__file__).resolve().parents[1] / "docs" / "importers.md"
EPOCH_NS = 1_714_564_800_000_000_000  # 2024-05-01T12:00:00Z


@dataclass(frozen=True)
class Block:
    case: str  # "<section heading>#<index within the section>"
    lang: str
    text: str


def doc_blocks() -> list[Block]:
    """The fenced ```toml and ```python blocks of the doc, named by heading + index."""
    heading, counts, out = "", dict[str, int](), []
    fence = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)
    pos, text = 0, DOC.read_text(encoding="utf-8")
    for m in re.finditer(r"^(#+) ([^\n]+)$|" + fence.pattern, text, re.S | re.M):
        pos = m.end()
        if m.group(2):
            heading = m.group(2).strip().replace("`", "")
        elif m.group(3) in ("toml", "python"):
            counts[heading] = counts.get(heading, 0) + 1
            out.append(Block(f"{heading}#{counts[heading]}", m.group(3), m.group(4)))
    assert pos > 0
    return out


def _block(case: str) -> str:
    (b,) = [b for b in doc_blocks() if b.case == case]
    return b.text


def _codes(streams: Any) -> dict[str, str]:
    items = streams if isinstance(streams, list) else [streams]
    return {f.code: f.severity for s in items for f in s.findings}


def _no_critical(streams: Any) -> None:
    crit = [c for c, sev in _codes(streams).items() if sev == "critical"]
    assert not crit, crit


def _drive(fs: float = 100.0) -> Any:
    return make_drive(fs, T=40.0 if fs > 100 else 120.0)


# ------------------------------------------------------------------------------------------ column maps
def _write_rows(path: Path, frame: pd.DataFrame, *, sep: str, comments: str = "") -> None:
    path.write_text(comments + frame.to_csv(index=False, sep=sep, float_format="%.7f"), encoding="utf-8")


def case_ic3(tmp: Path) -> None:
    """InertiaCube3 logger columns, ';' and two '%' comment lines, read through the sidecar the block
    names; once with the optional gyro and once without it."""
    text = _block("Complete examples#1")
    sidecar = text.splitlines()[0].lstrip("# ").strip()
    rng = np.random.default_rng(1)
    n = 720
    t = 3.0 + np.cumsum(rng.uniform(0.9, 1.1, n) / 180.0)
    ypr = np.column_stack([170 * np.sin(t / 3), 20 * np.sin(t), 30 * np.cos(t / 2)])
    w = rng.normal(size=(n, 3))
    for with_gyr in (True, False):
        folder = tmp / ("gyr" if with_gyr else "nogyr")
        folder.mkdir()
        cols = {"t_sec": t, "heading_deg": ypr[:, 0], "pitch_deg": ypr[:, 1], "roll_deg": ypr[:, 2]}
        if with_gyr:
            cols |= {"wx": w[:, 0], "wy": w[:, 1], "wz": w[:, 2]}
        data = folder / sidecar.removesuffix(".columns.toml")
        _write_rows(data, pd.DataFrame(cols), sep=";", comments="% IC3 logger\n% station 1\n")
        (folder / sidecar).write_text(text, encoding="utf-8")
        (s,) = msdata.load(data)
        assert s.name == "ic3_driver" and s.n_samples == n
        assert s.reference_frame == "NED" and s.sensor_axes == "FRD"  # from the preset
        np.testing.assert_allclose(np.asarray(s.t) + s.epoch_ns / 1e9 - t[0], t - t[0], atol=1e-6)
        truth = Rotation.from_euler("ZYX", ypr, degrees=True)
        assert np.degrees((truth.inv() * s.rotation()).magnitude()).max() < 1e-4
        if with_gyr:
            np.testing.assert_allclose(s.gyr, w, atol=1e-6)
        else:
            assert s.gyr is None
        _no_critical(s)


def case_head_acc(tmp: Path) -> None:
    """A wireless head accelerometer: ms clock, g, deg/s, ';' — the sidecar the block names."""
    text = _block("Complete examples#2")
    sidecar = text.splitlines()[0].lstrip("# ").strip()
    D = make_drive(100.0, T=30.0)
    frame = pd.DataFrame({"time_ms": np.round(D.t * 1000 + 12_345.0, 3)})
    for k, ax in enumerate("xyz"):
        frame[f"a{ax}_g"] = D.f[:, k] / G
    for k, ax in enumerate("xyz"):
        frame[f"g{ax}_dps"] = np.degrees(D.omega[:, k])
    data = tmp / sidecar.removesuffix(".columns.toml")
    _write_rows(data, frame, sep=";")
    (tmp / sidecar).write_text(text, encoding="utf-8")
    (s,) = msdata.load(data)
    assert s.name == "head" and s.n_samples == D.t.size and s.sensor_axes == "FLU"
    np.testing.assert_allclose(s.acc, D.f, atol=1e-6 * G)
    np.testing.assert_allclose(s.gyr, D.omega, atol=1e-6)
    np.testing.assert_allclose(np.diff(np.asarray(s.t)), 0.01, atol=1e-6)
    _no_critical(s)


def case_phone_map(tmp: Path) -> None:
    """The three-sensor phone map on a SensorLog file (raw gyro, attitude) with a location speed."""
    D = _drive()
    data = tmp / "sensorlog.csv"
    write_sensorlog(data, D)
    frame = pd.read_csv(data)
    assert "gyroRotationX(rad/s)" in frame and "locationSpeed(m/s)" not in frame
    speed = np.round(D.v, 3)
    frame["locationSpeed(m/s)"] = speed
    frame.to_csv(data, index=False)
    (tmp / "phone.columns.toml").write_text(_block("Complete examples#3"), encoding="utf-8")
    got = {s.name: s for s in msdata.load(data, columns=str(tmp / "phone.columns.toml"))}
    assert set(got) == {"accelerometer", "gyro", "motion"}
    assert all(s.n_samples == D.t.size for s in got.values())
    phone_from_vehicle = PHONE_MOUNT.inv()
    np.testing.assert_allclose(got["accelerometer"].acc, phone_from_vehicle.apply(D.f), atol=0.15)
    np.testing.assert_allclose(got["gyro"].gyr, phone_from_vehicle.apply(D.omega), atol=0.01)
    att = Rotation.from_euler("z", 1.1) * D.R * PHONE_MOUNT
    assert np.degrees((att.inv() * got["motion"].rotation()).magnitude()).max() < 1e-3
    np.testing.assert_allclose(got["motion"].extras["speed"], speed, atol=1e-9)
    _no_critical(list(got.values()))


def case_dash(tmp: Path) -> None:
    """Local date-times with µs (Europe/Berlin, summer time), mg, Euler deg; irregular 11–12 Hz."""
    rng = np.random.default_rng(4)
    n = 500
    t = np.round(np.cumsum(rng.uniform(1 / 12, 1 / 11, n)), 6)
    local = pd.Timestamp("2024-07-01 14:05:09.123456") + pd.to_timedelta(t - t[0], unit="s")
    acc_mg = rng.normal(0.0, 300.0, (n, 3)) + np.array([0.0, 0.0, 1000.0])
    ypr = np.column_stack([90 * np.sin(t / 7), 5 * np.sin(t), 3 * np.cos(t)])
    frame = pd.DataFrame({"Timestamp": local.strftime("%d.%m.%Y %H:%M:%S.%f")})
    frame[["AccX", "AccY", "AccZ"]] = acc_mg
    frame[["Yaw", "Pitch", "Roll"]] = ypr
    data = tmp / "dash.csv"
    _write_rows(data, frame, sep=",")
    (tmp / "dash.columns.toml").write_text(_block("Complete examples#4"), encoding="utf-8")
    s = msdata.load_stream(data, columns=str(tmp / "dash.columns.toml"))
    assert s.name == "dash" and s.n_samples == n and s.reference_frame == "ENU"
    utc0 = (pd.Timestamp("2024-07-01 12:05:09.123456", tz="UTC")).value  # CEST = UTC + 2 h
    got_ns = s.epoch_ns + np.round(np.asarray(s.t) * 1e9).astype(np.int64)
    np.testing.assert_allclose((got_ns - utc0) / 1e9, t - t[0], atol=2e-6)
    np.testing.assert_allclose(s.acc, acc_mg * 1e-3 * G, atol=1e-6)
    truth = Rotation.from_euler("ZYX", ypr, degrees=True)
    assert np.degrees((truth.inv() * s.rotation()).magnitude()).max() < 1e-4
    assert "time_zone_assumed" not in _codes(s) and "rate_mismatch" not in _codes(s)
    _no_critical(s)


def case_can_map(tmp: Path) -> None:
    """The CAN map on an export with local µs date-times, elapsed seconds and an irregular 11–12 Hz rate."""
    D = _drive()
    text = _block("Phone loggers and CAN exports: layouts and sign conventions#1")
    zone = tomllib.loads(text)["stream"][0]["time"]["timezone"]
    t = write_can(tmp / "can.csv", D)
    (tmp / "can.columns.toml").write_text(text, encoding="utf-8")
    s = msdata.load_stream(tmp / "can.csv", columns=str(tmp / "can.columns.toml"))
    assert s.name == "can" and s.n_samples == t.size
    utc0 = pd.Timestamp(CAN_START, tz=zone).tz_convert("UTC").value
    got_ns = s.epoch_ns + np.round(np.asarray(s.t) * 1e9).astype(np.int64)
    np.testing.assert_allclose((got_ns - utc0) / 1e9, t - t[0], atol=2e-6)
    np.testing.assert_allclose(s.acc[:, 0], np.interp(t, D.t, D.f[:, 0]), atol=1e-4)
    np.testing.assert_allclose(s.acc[:, 1], np.interp(t, D.t, D.f[:, 1]), atol=1e-4)  # y left
    assert np.isnan(s.acc[:, 2]).all()
    np.testing.assert_allclose(s.extras["speed"], np.interp(t, D.t, D.v) / 0.44704, atol=1e-3)
    codes = _codes(s)
    assert codes.get("axis_not_recorded") == "info"
    assert "time_zone_assumed" not in codes and "rate_mismatch" not in codes
    _no_critical(s)


# -------------------------------------------------------------------------------------------- manifests
def _raw_folder(tmp: Path, D: Any, *, can: bool) -> Path:
    raw = tmp / "raw"
    raw.mkdir()
    write_sensorlog(raw / "sensorlog.csv", D)
    if can:
        write_can(raw / "can.csv", D)
        can_map = _block("Phone loggers and CAN exports: layouts and sign conventions#1")
        (raw / "can.columns.toml").write_text(can_map, encoding="utf-8")
    return raw


def _check_drive(tmp: Path, D: Any, *, role: str) -> Any:
    session = load_session(tmp)
    (drive_id,) = session.drives
    res = analyse_drive(session, drive_id, resolve_options(session, svc=False))
    assert not res.critical, [str(f) for f in res.findings if f.severity == "critical"]
    np.testing.assert_allclose(res.runs.start_s, RUN_STARTS, atol=0.2)
    m = res.metrics
    assert list(m.role) == [role] * 3
    for k in range(len(RUN_STARTS)):  # the lateral specific force of the slalom
        w = (D.t >= res.runs.start_s.iloc[k]) & (D.t <= res.runs.end_s.iloc[k])
        rms = float(np.sqrt(np.mean(D.f[w, 1] ** 2)))  # specific force: a_y + g·roll
        np.testing.assert_allclose(m.rms_lat_acc_m_s2.iloc[k], rms, rtol=0.05)
    assert np.isfinite(m.rms_head_roll_deg).all()
    return res


def case_phone_only(tmp: Path) -> None:
    D = _drive()
    _raw_folder(tmp, D, can=False)
    (tmp / "session.toml").write_text(
        _block("Phone loggers and CAN exports: layouts and sign conventions#2"), encoding="utf-8"
    )
    _check_drive(tmp, D, role="passenger")


def _cli_run(root: Path) -> pd.DataFrame:
    """``msdata run --no-reports`` on the manifest as a user would: exit 0, three runs, no critical
    finding; its metrics table."""
    from typer.testing import CliRunner

    from msdata.cli import _register, app

    _register()
    out = root / "out"
    res = CliRunner().invoke(app, ["run", str(root), "--no-reports", "-q", "--out", str(out)])
    assert res.exit_code == 0, res.output
    metrics = pd.read_csv(out / "metrics.csv")
    assert list(metrics.run) == [1, 2, 3] and np.isfinite(metrics.rms_lat_acc_m_s2).all()
    findings = pd.read_csv(out / "findings.csv")
    assert "critical" not in set(findings.severity), findings[findings.severity == "critical"]
    return metrics


def case_phone_can(tmp: Path) -> None:
    """Phone + CAN as written (events ``start,end,label``), then with an event table of other column
    names in ms read through the events column map of ``docs/session.md``."""
    D = _drive()
    raw = _raw_folder(tmp, D, can=True)
    still_end = 4.0  # vehicle_start: the end of the declared still period
    runs = [(a - still_end, a - still_end + RUN_S, k + 1) for k, a in enumerate(RUN_STARTS)]
    rows = "".join(f"{a:.2f},{b:.2f},slalom {k}\n" for a, b, k in runs)
    (raw / "events.csv").write_text("start,end,label\n" + rows, encoding="utf-8")
    text = _block("Phone loggers and CAN exports: layouts and sign conventions#3")
    (tmp / "session.toml").write_text(text, encoding="utf-8")
    res = _check_drive(tmp, D, role="driver")
    row = res.alignment.set_index("stream").loc["vehicle_imu#4"]
    assert row.ok and row.quality > 0.9
    cli = _cli_run(tmp)  # the same drive through the command line, SVC on
    np.testing.assert_allclose(cli.rms_lat_acc_m_s2, res.metrics.rms_lat_acc_m_s2, rtol=1e-9)
    rows = "".join(f"{a * 1000:.0f};{b * 1000:.0f};Slalom {k}\n" for a, b, k in runs)
    (raw / "trip_events.csv").write_text("Begin;Finish;What\n" + rows, encoding="utf-8")
    other = (
        'events = { file = "raw/trip_events.csv", start = "begin", end = "finish", label = "what", '
        'unit = "ms" }'
    )
    assert 'events = "raw/events.csv"' in text
    text = text.replace('events = "raw/events.csv"', other).replace('"^slalom"', '"(?i)^slalom"')
    (tmp / "session.toml").write_text(text, encoding="utf-8")
    session = load_session(tmp)
    (drive,) = session.drives.values()
    seg = drive.segmentation
    assert [w.start_s for w in seg.windows] == pytest.approx([a - still_end for a in RUN_STARTS])


# ------------------------------------------------------------------------------------------ python blocks
def _exec(src: str, ns: dict[str, Any]) -> list[Any]:
    """Run ``src`` statement by statement in ``ns``; the values of its bare expressions, in order."""
    values = []
    for node in ast.parse(src).body:
        if isinstance(node, ast.Expr):
            values.append(eval(compile(ast.Expression(node.value), "<doc>", "eval"), ns))
        else:
            exec(compile(ast.Module([node], []), "<doc>", "exec"), ns)
    return values


def case_intro(tmp: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The first block: an Xsens export, a ROS1 bag, an InertiaCube3 file and a Parquet export."""
    rng = np.random.default_rng(2)
    n = 200
    kw: dict[str, Any] = {"t_s": np.arange(n) / 100.0, "epoch_ns": EPOCH_NS}
    acc, gyr = rng.normal(size=(n, 3)) + np.array([0, 0, G]), rng.normal(size=(n, 3))
    quat = Rotation.from_euler("ZYX", rng.uniform(-1.0, 1.0, (n, 3))).as_quat()
    imu = msdata.build_stream(name="imu", acc=acc, gyr=gyr, quat=quat, reference_frame="ENU", **kw)
    (tmp / "drive1").mkdir()
    msdata.io.write_xsens(tmp / "drive1" / "mtig.txt", imu, update_rate_hz=100.0)
    msdata.io.write_rosbag1(tmp / "drive1" / "run.bag", {"/imu/data": imu})
    ic3 = msdata.build_stream(name="intersense", quat=quat, **kw)
    msdata.io.write_columns_csv(tmp / "ic3.csv", ic3, "intersense_ic3")
    msdata.io.write_parquet(tmp / "some_file", imu)
    monkeypatch.chdir(tmp)
    ns: dict[str, Any] = {}
    registry, sniffed = _exec(_block("Importers: recording files → msdata.Stream#1"), ns)
    (xs,) = ns["streams"]
    for s in (xs, ns["imu"]):
        assert s.n_samples == n
        np.testing.assert_allclose(s.acc, acc, atol=1e-5)
        np.testing.assert_allclose(s.gyr, gyr, atol=1e-5)
        assert np.degrees((Rotation.from_quat(quat).inv() * s.rotation()).magnitude()).max() < 1e-3
    assert ns["imu"].format.startswith("rosbag") and xs.format == "xsens"
    head = ns["head"]
    assert head.n_samples == n and head.reference_frame == "NED"
    assert np.degrees((Rotation.from_quat(quat).inv() * head.rotation()).magnitude()).max() < 1e-3
    assert {"xsens", "columns", "rosbag", "mcap", "parquet"} <= {r.name for r in registry}
    assert sniffed == ["parquet"]


def case_plugin(tmp: Path) -> None:
    """The plugin block, given the ``sniff``, ``read`` and ``write_mylogger`` it refers to: the reader is
    registered under its name and alias, reads a ``.log`` file with its option, and is removed again."""

    def sniff(path: Path, head: bytes, options: Any) -> bool:
        return head.startswith(b"MYLOG")

    def read(path: Path, options: Any) -> list[msdata.Stream]:
        rows = np.loadtxt(path, skiprows=1, delimiter=",", ndmin=2)
        return [msdata.build_stream(name="mine", t_s=rows[:, 0], acc=rows[:, 1:4] * options.gain)]

    def write_mylogger(path: Path, stream: msdata.Stream) -> Path:
        raise NotImplementedError

    ns: dict[str, Any] = {"sniff": sniff, "read": read, "write_mylogger": write_mylogger}
    _exec(_block("Readers as plugins#1"), ns)
    try:
        assert "mylogger" in {r.name for r in msdata.io.formats()}
        assert "gain" in msdata.io.reader_options("mylogger")
        path = tmp / "d.log"
        path.write_text("MYLOG v1\n0.0,1,2,3\n0.1,1,2,4\n", encoding="utf-8")
        assert msdata.io.sniff(path) == ["mylogger"]
        (s,) = msdata.load(path, format="mine", gain=2.0)
        np.testing.assert_allclose(s.acc, [[2, 4, 6], [2, 4, 8]])
    finally:
        msdata.io.unregister("mylogger")


def case_flat(tmp: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Flat options: a ms clock, g and deg/s, irregular 11–12 Hz."""
    rng = np.random.default_rng(5)
    n = 300
    t_ms = np.round(np.cumsum(rng.uniform(1000 / 12, 1000 / 11, n)), 3)
    a, w = rng.normal(size=(n, 3)), rng.normal(0.0, 30.0, (n, 3))
    frame = pd.DataFrame({"t_ms": t_ms})
    frame[["ax", "ay", "az"]] = a
    frame[["gx", "gy", "gz"]] = w
    _write_rows(tmp / "logger.csv", frame, sep=",")
    monkeypatch.chdir(tmp)
    ns: dict[str, Any] = {"msdata": msdata}
    (s,) = _exec(_block("Generic CSV files with a column map (columns)#1"), ns)
    assert s.n_samples == n
    np.testing.assert_allclose(np.asarray(s.t) - np.asarray(s.t)[0], (t_ms - t_ms[0]) / 1000, atol=1e-9)
    np.testing.assert_allclose(s.acc, a * G, atol=1e-6)
    np.testing.assert_allclose(s.gyr, np.radians(w), atol=1e-7)
    _no_critical(s)


CASES: dict[str, Callable[..., None]] = {
    "Importers: recording files → msdata.Stream#1": case_intro,
    "Readers as plugins#1": case_plugin,
    "Generic CSV files with a column map (columns)#1": case_flat,
    "Complete examples#1": case_ic3,
    "Complete examples#2": case_head_acc,
    "Complete examples#3": case_phone_map,
    "Complete examples#4": case_dash,
    "Phone loggers and CAN exports: layouts and sign conventions#1": case_can_map,
    "Phone loggers and CAN exports: layouts and sign conventions#2": case_phone_only,
    "Phone loggers and CAN exports: layouts and sign conventions#3": case_phone_can,
}
ILLUSTRATIVE: dict[str, str] = {}  # case → why it cannot run as written


def test_every_block_is_covered() -> None:
    cases = [b.case for b in doc_blocks()]
    assert len(cases) == len(set(cases))
    missing = [c for c in cases if c not in CASES and c not in ILLUSTRATIVE]
    assert not missing, f"docs/importers.md blocks without a test case here: {missing}"
    stale = sorted((set(CASES) | set(ILLUSTRATIVE)) - set(cases))
    assert not stale, f"cases of blocks no longer in docs/importers.md: {stale}"


@pytest.mark.parametrize("case", list(CASES))
def test_doc_example_runs_as_written(case: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    fn = CASES[case]
    if "monkeypatch" in fn.__code__.co_varnames[: fn.__code__.co_argcount]:
        fn(tmp_path, monkeypatch)
    else:
        fn(tmp_path)


def test_the_android_options_of_the_prose(tmp_path: Path) -> None:
    """The inline Android options of "Phone + CAN" (not a fenced block), on per-sensor files written in
    earth axes, with the ``vector_frame = "earth"`` the text asks for."""
    text = DOC.read_text(encoding="utf-8")
    written = 'options\n= { time = "time", time_unit = "ns", acc = ["z", "y", "x"], acc_order = "zyx" }'
    assert written in text
    D = make_drive(100.0, T=30.0, roll_gain=0.0)
    write_android(tmp_path, D)
    options: dict[str, Any] = tomllib.loads("o " + written.removeprefix("options\n"))["o"]
    s = msdata.load_stream(
        tmp_path / "TotalAcceleration.csv", **options, vector_frame="earth", reference_frame="ENU"
    )
    assert s.n_samples == D.t.size and s.vector_frame == "earth" and s.reference_frame == "ENU"
    assert s.epoch_ns + round(float(np.asarray(s.t)[0]) * 1e9) == ANDROID_T0_NS
    np.testing.assert_allclose(s.acc, D.R.apply(D.f), atol=0.2)  # 0.03 m/s² of noise
    _no_critical(s)
