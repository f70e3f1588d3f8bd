"""Real-world logs through the whole drive pipeline: phone loggers, CAN exports, rigs without head sensors.

Every file is written by the project's own writers in the layout the logger really produces (iOS
SensorLog: one CSV, one time column per sensor, acceleration in g with the opposite sign of specific
force; a CAN export: lateral acceleration positive to the right, no vertical axis, a date-time in whole
seconds beside an elapsed-seconds column; an Android sensor app: one file per sensor, nanosecond UNIX
times, axes written z, y, x, values in earth axes), from the exact kinematics of ``car_drive.make_drive``.
The tests compare what the pipeline finds with that truth.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from car_drive import RUN_S, RUN_STARTS, G, make_drive
from scipy.spatial.transform import Rotation

import msdata
from msdata import build_stream
from msdata.io import write_columns_csv
from msdata.pipeline import analyse_drive, resolve_options
from msdata.schema import HEAD_INPUT_COLUMNS, msi_column
from msdata.session import load_session

FS = 100.0
REBOOT_S = 5000.0  # SensorLog times are seconds since the phone's reboot
PHONE_MOUNT = Rotation.from_euler("xyz", [75.0, 0.0, -90.0], degrees=True)  # vehicle_from_phone: in a holder
ZUP_HEADING = Rotation.from_euler("z", 1.1)  # CoreMotion's x-arbitrary, z-vertical reference frame


def _manifest(root: Path, sensors: str, drive: str, analysis: str = "") -> None:
    (root / "session.toml").write_text(
        f"""
[session]
name = "real-logs"

[analysis]
params = ["wada2018"]
{analysis}

{sensors}

[[participants]]
id = "P1"

[[drives]]
id = "d1"
condition = "city"
runs = [1, 2, 3]
{drive}
""",
        encoding="utf-8",
    )


def _sensorlog(path: Path, D: Any, *, mount: Rotation = PHONE_MOUNT) -> None:
    """An iPhone SensorLog CSV: accelerometer (g, CoreMotion sign), gyro and attitude quaternion
    (reference x arbitrary, z vertical), each with its own ``*_sinceReboot(s)`` column."""
    phone_from_vehicle = mount.inv()
    t = D.t + REBOOT_S
    acc = build_stream(name="accelerometer", t_s=t, acc=phone_from_vehicle.apply(D.f))
    gyr = build_stream(name="gyro", t_s=t, gyr=phone_from_vehicle.apply(D.omega))
    att = (ZUP_HEADING * D.R * mount).as_quat()  # zup_from_phone
    motion = build_stream(name="motion", t_s=t, quat=att, reference_frame="ZUP")
    write_columns_csv(path, {"accelerometer": acc, "gyro": gyr, "motion": motion}, "sensorlog")


PHONE_SENSOR = f"""
[[sensors]]
id = "iphone"
kind = "vehicle_imu"
format = "columns"
options = {{ preset = "sensorlog" }}
mounting = {{ quat_xyzw = {[float(x) for x in PHONE_MOUNT.as_quat()]} }}
"""

PHONE_ROLE = """vehicle_imu = [
  { sensor = "iphone", file = "sensorlog.csv", stream = "accelerometer" },
  { sensor = "iphone", file = "sensorlog.csv", stream = "gyro" },
  { sensor = "iphone", file = "sensorlog.csv", stream = "motion" },
]"""


# ---------------------------------------------------------------------------------------------- phone only
@pytest.fixture(scope="module")
def phone_only(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Any]:
    root = tmp_path_factory.mktemp("phone")
    D = make_drive(FS)
    _sensorlog(root / "sensorlog.csv", D)
    _manifest(
        root,
        PHONE_SENSOR,
        f"""passenger = "P1"
still = {{ start_s = 0.0, end_s = 4.0 }}
{PHONE_ROLE}
head_orientation.passenger = "vehicle"
""",
    )
    return analyse_drive(load_session(root), "d1"), D


def test_phone_only_drive_gives_finite_metrics(phone_only: tuple[Any, Any]) -> None:
    """One SensorLog CSV (acc in g, gyro, quaternion), no head sensor, only a passenger whose head is
    rigid with the car: every metric is finite and equals the truth of the rigid head."""
    res, D = phone_only
    assert not res.critical, [str(f) for f in res.findings if f.severity == "critical"]
    m = res.metrics
    assert list(m.role) == ["passenger"] * 3 and list(m.participant) == ["P1"] * 3
    assert list(res.drives.role) == ["passenger"]
    for col in (
        "rms_head_roll_deg",
        "corr_lat_acc_head_roll",
        "rms_lat_acc_m_s2",
        "lat_freq_hz",
        "msdv_y_m_s1_5",
        "msdv_z_m_s1_5",
        "rms_vehicle_roll_deg",
        msi_column("run_peak", "wada2018"),
    ):
        assert np.isfinite(m[col]).all(), col
    assert np.allclose(m.start_s, RUN_STARTS, atol=0.15)
    for k, row in enumerate(m.itertuples()):
        sel = (D.t >= row.start_s - 1e-9) & (D.t <= row.end_s + 1e-9)
        # the head rolls with the car: φ_h = φ_v, RMS and a perfect positive correlation with a_y
        assert row.rms_head_roll_deg == pytest.approx(
            math.degrees(np.sqrt(np.mean(D.phi[sel] ** 2))), rel=1e-6
        )
        assert row.rms_vehicle_roll_deg == pytest.approx(row.rms_head_roll_deg, rel=1e-9)
        f_y = D.f[sel, 1]  # vehicle-axes a_y
        assert row.rms_lat_acc_m_s2 == pytest.approx(float(np.sqrt(np.mean(f_y**2))), rel=1e-6), k
        assert row.corr_lat_acc_head_roll > 0.999
        assert row.head_roll_zero == "vehicle" and row.omega_source == "gyro" and row.f_source == "vehicle"
    assert "correlation_undefined" not in {f.code for f in res.findings}  # zero relative roll by definition


def test_phone_only_drive_msi_is_the_model_on_the_head_frame_inputs(phone_only: tuple[Any, Any]) -> None:
    """The drive MSI equals ``svc.simulate_exposure`` on the head-frame inputs of a rigid head computed
    from the truth (ω and f in vehicle axes, gravity in vehicle axes), with the pipeline's boundaries: the
    rest equilibrium of gravity in head axes at the first still sample, the rest at the last one."""
    from msdata import svc

    res, D = phone_only
    row = res.drives.iloc[0]
    assert row.start_s == 0.0 and row.end_s == pytest.approx(D.t[-1])
    g_head = D.R.inv().apply([0.0, 0.0, G])
    exp = svc.simulate_exposure(D.t, D.omega, D.f, g0=g_head[0], rest_f=g_head[-1], params="wada2018")
    assert row[msi_column("drive_peak", "wada2018")] == pytest.approx(exp.msi_peak, rel=1e-6)
    assert row[msi_column("drive_end", "wada2018")] == pytest.approx(exp.msi_end, rel=1e-6)
    assert exp.msi_peak > 0.01
    # and the run MSI from the run's window of the same inputs
    m = res.metrics.iloc[1]
    sel = (D.t >= m.start_s - 1e-9) & (D.t <= m.end_s + 1e-9)
    run = svc.simulate_exposure(
        D.t[sel] - D.t[sel][0],
        D.omega[sel],
        D.f[sel],
        g0=g_head[sel][0],
        rest_f=g_head[sel][-1],
        params="wada2018",
    )
    assert m[msi_column("run_peak", "wada2018")] == pytest.approx(run.msi_peak, rel=1e-6)
    # the signals hold exactly these inputs
    sig = res.drive_signals["passenger"]
    motion = sig[sig.phase == "motion"]
    np.testing.assert_allclose(motion[list(HEAD_INPUT_COLUMNS["f"])].to_numpy(), D.f, atol=1e-6)
    np.testing.assert_allclose(motion[list(HEAD_INPUT_COLUMNS["omega"])].to_numpy(), D.omega, atol=1e-7)
    np.testing.assert_allclose(motion[list(HEAD_INPUT_COLUMNS["g"])].to_numpy(), g_head, atol=1e-6)


def test_the_sensorlog_streams_are_merged_onto_one_timeline(phone_only: tuple[Any, Any]) -> None:
    res, _D = phone_only
    a = res.alignment.set_index("stream")
    assert {"vehicle_imu", "vehicle_imu#2", "vehicle_imu#3"} <= set(a.index)
    assert a.loc["vehicle_imu#2", "method"] == "shared" and a.loc["vehicle_imu#3", "offset_s"] == 0.0
    assert a.loc["vehicle_imu#3", "sensor"] == "iphone"
    assert any("vehicle_imu#3 ('motion', sensorlog.csv): orientation" in line for line in res.log)


# ---------------------------------------------------------------------------------------------- CAN export
CAN_MAP = """
[[stream]]
name = "can"
rate_hz = 20.0
time = { column = "Time", unit = "datetime", format = "%Y-%m-%d %H:%M:%S", fine = "Seconds" }
acc = { columns = ["Acceleration Gs", "-Lateral Gs", ""], unit = "g" }
extras = { speed = { column = "Speed (MPH)", unit = "mph" } }
"""


CAN_SENSOR = """
[[sensors]]
id = "can"
kind = "vehicle_imu"
format = "columns"
options = { columns = "can.columns.toml" }
"""


def _can_csv(path: Path, D: Any, *, fs: float = 20.0, start: str = "2018-04-08 10:31:37.37") -> None:
    """A CAN export (BMW M235i-like): Time in whole seconds, Seconds elapsed, Speed (MPH), Lateral Gs
    positive to the right, Acceleration Gs; no vertical acceleration."""
    step = round(FS / fs)
    sel = slice(None, None, step)
    epoch = pd.Timestamp(start, tz="UTC").value
    s = build_stream(
        name="can",
        t_s=D.t[sel],
        epoch_ns=epoch,
        acc=np.column_stack([D.f[sel, 0], D.f[sel, 1], np.full(D.t[sel].size, np.nan)]),
        extras={"speed": D.v[sel] / 0.44704},
    )
    (path.parent / "can.columns.toml").write_text(CAN_MAP, encoding="utf-8")
    write_columns_csv(path, s, path.parent / "can.columns.toml", decimals=6)


def test_can_log_with_negated_lateral_and_blank_vertical(tmp_path: Path) -> None:
    """A CAN export with lateral acceleration positive to the right and no vertical axis: a_y (left) has
    no NaN after resampling, the three runs are detected, and the metrics that need a_z or a head-frame
    specific force are NaN with a critical finding saying why."""
    from msdata.align import make_grid, resample

    D = make_drive(FS)
    _can_csv(tmp_path / "can.csv", D)
    header = (tmp_path / "can.csv").read_text().splitlines()[:3]
    assert header[0] == "Time,Seconds,Acceleration Gs,Lateral Gs,Speed (MPH)"
    assert header[1].startswith("2018-04-08 10:31:37,0,")  # whole seconds, truncated
    can = msdata.load_stream(tmp_path / "can.csv", columns=str(tmp_path / "can.columns.toml"))
    assert can.acc is not None and np.isnan(can.acc[:, 2]).all()
    g = resample(can, make_grid(float(can.t[0]), float(can.t[-1]), 100.0))
    assert g.acc is not None and np.isfinite(g.acc[:, :2]).all() and np.isnan(g.acc[:, 2]).all()
    np.testing.assert_allclose(g.acc[::5, 1], D.f[: g.t.size : 5, 1], atol=2e-5 * G)

    _manifest(
        tmp_path,
        """
[[sensors]]
id = "can"
kind = "vehicle_imu"
format = "columns"
options = { columns = "can.columns.toml" }
""",
        """driver = "P1"
vehicle_imu = { sensor = "can", file = "can.csv" }
head_orientation.driver = "vehicle"
""",
    )
    res = analyse_drive(load_session(tmp_path), "d1")
    assert list(res.runs.run) == [1, 2, 3]
    np.testing.assert_allclose(res.runs.start_s, RUN_STARTS, atol=0.15)
    np.testing.assert_allclose(res.runs.end_s, np.add(RUN_STARTS, RUN_S), atol=0.15)
    for run in (1, 2, 3):
        assert np.isfinite(res.signals[(run, "driver")].vehicle_acc_y_m_s2).all()
    m = res.metrics
    truth = [float(np.sqrt(np.mean(D.f[D.run_mask(k), 1] ** 2))) for k in range(3)]
    np.testing.assert_allclose(m.rms_lat_acc_m_s2, truth, rtol=0.01)
    assert np.isfinite(m.msdv_y_m_s1_5).all() and m.msdv_z_m_s1_5.isna().all()
    assert m[msi_column("run_peak", "wada2018")].isna().all()
    missing = {f.message.split(" is NaN")[0] for f in res.findings if f.code == "signal_missing"}
    # no a_z, and no orientation: the rigid head's roll is the (unknown) vehicle roll; no gyro either:
    # its ω is not measured (omega_source "none", not differentiated from a constant heading)
    head = {"head specific force f", "head roll", "head angular velocity ω"}
    assert missing == {"vehicle vertical acceleration a_z", *head}
    assert set(m.omega_source) == {"none"}
    # what the CAN export does not record is info (docs/session.md §7): as complete as the data allows
    assert all(
        f.severity == "info" and f.drive == "d1" and "as complete as the data allows" in f.message
        for f in res.findings
        if f.code == "signal_missing"
    )
    assert "runs_missing" not in {f.code for f in res.findings}


# ---------------------------------------------------------------------------------------------- Android
ANDROID_TIME0_NS = 1_698_501_144_401_773_000


def _android(root: Path, D: Any, *, orientation: bool, location: bool) -> str:
    """A Sensor-Logger-like Android export: one CSV per sensor, ``time`` in UNIX ns and
    ``seconds_elapsed``, the axes written z, y, x, values in earth axes (ENU); the phone is held in the
    same holder. Returns the manifest's vehicle_imu role."""
    t_ns = ANDROID_TIME0_NS + np.rint(D.t * 1e9).astype(np.int64)
    # seconds_elapsed follows time: written as the fine clock (seconds since the first sample)
    vec_map = {"time": {"column": "time", "unit": "ns", "fine": "seconds_elapsed"}}
    enu = {"acc": D.R.apply(D.f), "gyr": D.R.apply(D.omega)}  # earth axes
    for name, q in (("TotalAcceleration", "acc"), ("Gyroscope", "gyr")):
        s = build_stream(name=name, t_ns=t_ns, **{q: enu[q]})
        cmap = {"stream": [{"name": name, **vec_map, q: {"columns": ["z", "y", "x"], "order": "zyx"}}]}
        write_columns_csv(root / f"{name}.csv", s, cmap)
    if orientation:
        s = build_stream(name="Orientation", t_ns=t_ns, quat=(D.R * PHONE_MOUNT).as_quat())
        cmap = {
            "stream": [
                {"name": "o", **vec_map, "quat": {"columns": ["qz", "qy", "qx", "qw"], "order": "zyxw"}}
            ]
        }
        write_columns_csv(root / "Orientation.csv", s, cmap)
    if location:
        sel = slice(None, None, round(FS))  # GNSS at 1 Hz
        bearing = np.where(D.v[sel] > 0.5, D.course_deg[sel], -1.0)  # negative: invalid
        s = build_stream(name="Location", t_ns=t_ns[sel], extras={"speed": D.v[sel], "bearing": bearing})
        cols = {"speed": "speed", "bearing": "bearing"}
        write_columns_csv(root / "Location.csv", s, {"stream": [{"name": "l", **vec_map, "extras": cols}]})
    opts = 'options = { time = "time", time_unit = "ns", %s = ["x", "y", "z"] }'
    role = [
        f'{{ sensor = "android", file = "TotalAcceleration.csv", {opts % "acc"} }}',
        f'{{ sensor = "android", file = "Gyroscope.csv", {opts % "gyr"} }}',
    ]
    if orientation:
        role.append(
            '{ sensor = "android", file = "Orientation.csv", '
            'options = { time = "time", time_unit = "ns", quat = ["qw", "qx", "qy", "qz"] } }'
        )
    if location:
        role.append(
            '{ sensor = "android", file = "Location.csv", quantities = ["speed", "bearing"], '
            'options = { time = "time", time_unit = "ns", extras = { '
            'speed = { column = "speed", unit = "m/s" }, bearing = { column = "bearing", unit = "deg" } } } }'
        )
    return "vehicle_imu = [\n  " + ",\n  ".join(role) + ",\n]"


def _vehicle_acc_on_the_grid(root: Path) -> Any:
    """The vehicle specific force in vehicle axes over the whole drive, through the pipeline's stages."""
    from msdata.pipeline.clocks import Aligned, align_streams
    from msdata.pipeline.frames import vehicle_frames
    from msdata.pipeline.load import load_streams
    from msdata.pipeline.mountings import estimate_mountings
    from msdata.pipeline.options import resolve_options

    session = load_session(root)
    drive = session.drive("d1")
    opts = resolve_options(session)
    loaded = load_streams(drive, max_gap_s=opts.max_gap_s)
    aligned = align_streams(drive, loaded, opts)
    assert isinstance(aligned, Aligned)
    return vehicle_frames(aligned, estimate_mountings(drive, loaded, aligned)).acc


ANDROID_SENSOR = """
[[sensors]]
id = "android"
kind = "vehicle_imu"
format = "columns"
reference_frame = "ENU"
vector_frame = "earth"
mounting = "%s"
"""


@pytest.mark.parametrize("how", ["orientation", "course", "neither"])
def test_android_earth_axis_values(tmp_path: Path, how: str) -> None:
    """Earth-axis accelerations are rotated into vehicle axes with the phone's orientation, with the GNSS
    course, or with neither with a heading estimated from the data (never numbers from the wrong axes:
    the former 2.4–3.3 m/s² of 'lateral acceleration' while braking)."""
    D = make_drive(FS, roll_gain=0.0)  # level car: the course frame is the vehicle frame
    role = _android(tmp_path, D, orientation=how == "orientation", location=how == "course")
    mount = "identity" if how != "orientation" else "estimate"
    # a rigid head needs the vehicle's orientation for its roll: only with the orientation file
    head = 'head_orientation.driver = "vehicle"' if how == "orientation" else ""
    _manifest(
        tmp_path,
        ANDROID_SENSOR % mount,
        f'driver = "P1"\nstill = {{ start_s = 0.0, end_s = 4.5 }}\n{role}\n{head}\n',
    )
    header = (tmp_path / "TotalAcceleration.csv").read_text().splitlines()[0]
    assert header == "time,seconds_elapsed,z,y,x"
    session = load_session(tmp_path)
    res = analyse_drive(session, "d1", resolve_options(session, svc=False))
    codes = {f.code: f for f in res.findings}
    braking = (D.t > 100.5) & (D.t < 103.5)
    if how == "neither":
        assert codes["heading_estimated"].severity == "info", codes["heading_estimated"].message
        assert "spread" in codes["heading_estimated"].message
    assert "earth_axes_not_rotated" not in codes and not res.critical
    assert list(res.runs.run) == [1, 2, 3]
    np.testing.assert_allclose(res.runs.start_s, RUN_STARTS, atol=0.2)
    # a_y equals the truth in the runs, and is ≈ 0 while braking straight
    m = res.metrics
    truth = [float(np.sqrt(np.mean(D.a_y[D.run_mask(k)] ** 2))) for k in range(3)]
    np.testing.assert_allclose(m.rms_lat_acc_m_s2, truth, rtol=0.02)
    acc = _vehicle_acc_on_the_grid(tmp_path)
    brk = braking[: acc.shape[0]]
    assert np.nanmax(np.abs(acc[brk, 1])) < 0.1 and np.allclose(acc[brk, 0], -2.5, atol=0.1)
    if how in ("course", "neither"):
        assert "vehicle axes" in res.alignment.set_index("stream").loc["vehicle_imu", "mounting"]


def _earth_axis_drive(root: Path, D: Any, how: str) -> Any:
    role = _android(root, D, orientation=how == "orientation", location=how == "course")
    mount = "identity" if how != "orientation" else "estimate"
    still = "still = { start_s = 0.0, end_s = 4.5 }"
    drive = f'driver = "P1"\n{still}\n{role}\nhead_orientation.driver = "vehicle"\n'
    _manifest(root, ANDROID_SENSOR % mount, drive)
    return analyse_drive(load_session(root), "d1")


@pytest.fixture(scope="module")
def earth_axis_drives(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The level car's drive logged in earth axes (ENU) with its orientation, with a GNSS course only,
    and with neither (heading estimated); the driver rigid with the car; the SVC model run."""
    D = make_drive(FS, roll_gain=0.0)
    out = {
        how: _earth_axis_drive(tmp_path_factory.mktemp(how), D, how)
        for how in ("orientation", "course", "neither")
    }
    return {"D": D, **out}


@pytest.mark.parametrize("how", ["course", "neither"])
def test_earth_axis_logs_without_orientation_give_a_y_head_roll_and_the_msi(
    earth_axis_drives: dict[str, Any], tmp_path: Path, how: str
) -> None:
    """Acceptance (issue 22, item 3): earth-axis acc + gyro with a GNSS course or with a heading estimated
    from the data give a_y (correlated with the true yaw rate, r > 0.6: a_y = v·r), the head roll of a
    driver rigid with the (level) car (≈ 0) and the drive MSI, within 2 % of the drive with its
    orientation file."""
    from msdata.schema import RMS_HEAD_ROLL_DEG, VEHICLE_ACC_Y_M_S2, msi_column

    D, res, ref = earth_axis_drives["D"], earth_axis_drives[how], earth_axis_drives["orientation"]
    assert not res.critical, [str(f) for f in res.findings if f.severity == "critical"]
    codes = {f.code for f in res.findings}
    assert ("heading_estimated" in codes) == (how == "neither")
    sig = pd.concat([res.signals[(k, "driver")] for k in (1, 2, 3)])
    r_true = np.interp(sig.t_s, D.t, D.omega[:, 2])
    assert np.corrcoef(r_true, sig[VEHICLE_ACC_Y_M_S2])[0, 1] > 0.6
    roll = res.metrics[RMS_HEAD_ROLL_DEG].to_numpy()
    assert np.isfinite(roll).all() and np.all(roll < 0.5)
    col = msi_column("drive_end", "wada2018")
    msi, msi_ref = float(res.drives[col].iloc[0]), float(ref.drives[col].iloc[0])
    assert msi_ref > 0 and msi == pytest.approx(msi_ref, rel=0.02)


# ---------------------------------------------------------------------------------------------- phone + CAN
def test_phone_and_can_merged_with_a_cross_correlated_clock(tmp_path: Path) -> None:
    """A SensorLog phone and a CAN export of the same drive, on unrelated clocks (the phone's seconds
    since reboot, the CAN's UTC) and started 3 s apart: the CAN's speed joins the phone's stream on the
    phone's timeline, its clock found by cross-correlating a_y (the phone's through its mounting, the
    CAN's in vehicle axes)."""
    D = make_drive(FS)
    _sensorlog(tmp_path / "sensorlog.csv", D)
    late = D.t >= 3.0  # the CAN logger started 3 s after the phone
    sub = make_drive(FS)
    for k in ("t", "f", "omega", "v", "a_x", "a_y", "psi", "phi"):
        setattr(sub, k, getattr(D, k)[late])
    _can_csv(tmp_path / "can.csv", sub)
    _manifest(
        tmp_path,
        PHONE_SENSOR
        + """
[[sensors]]
id = "can"
kind = "vehicle_imu"
format = "columns"
options = { columns = "can.columns.toml" }
""",
        'passenger = "P1"\n'
        + PHONE_ROLE.replace(
            "\n]",
            '\n  { sensor = "can", file = "can.csv", quantities = ["speed"], '
            'clock = { method = "xcorr", signal = "a_y", initial = "start", max_lag_s = 8.0 } },\n]',
        )
        + '\nhead_orientation.passenger = "vehicle"\n',
    )
    session = load_session(tmp_path)
    res = analyse_drive(session, "d1", resolve_options(session, svc=False))
    row = res.alignment.set_index("stream").loc["vehicle_imu#4"]
    assert row.method == "xcorr" and row.signal == "a_y" and row.quality > 0.95 and row.ok
    assert row.sensor == "can" and row.file.endswith("can.csv")
    # the CAN's first sample is 3 s into the phone's timeline: the "start" guess was 3 s off
    assert row.offset_s - row.initial_offset_s == pytest.approx(3.0, abs=0.02)
    from msdata.pipeline.load import load_streams

    loaded = load_streams(load_session(tmp_path).drive("d1"))
    s = loaded.streams["vehicle_imu"]
    speed = s.extras["speed"] * 0.44704  # mph → m/s
    ok = np.isfinite(speed)
    assert ok.sum() > 0.95 * s.n_samples and not ok[: int(2.9 * FS)].any()  # NaN before the CAN starts
    np.testing.assert_allclose(speed[ok], D.v[ok], atol=0.05)
    assert s.extras_units["speed"] == "mph" and s.acc is not None and s.quat is not None
    assert not res.critical


def test_a_phone_mounting_estimated_on_a_tilted_stop(tmp_path: Path) -> None:
    """The one stop before the drive is on a road tilted 2.6°: the estimated phone mounting takes its
    tilt from the drive's mean specific force instead, and the alignment table says so."""
    D = make_drive(FS, tilt_deg=-2.6)
    _sensorlog(tmp_path / "sensorlog.csv", D)
    _manifest(
        tmp_path,
        PHONE_SENSOR.replace(
            f"mounting = {{ quat_xyzw = {[float(x) for x in PHONE_MOUNT.as_quat()]} }}",
            'mounting = "estimate"',
        ),
        f'passenger = "P1"\nstill = {{ start_s = 0.0, end_s = 4.99 }}\n{PHONE_ROLE}\n'
        'head_orientation.passenger = "vehicle"\n',
    )
    session = load_session(tmp_path)
    res = analyse_drive(session, "d1", resolve_options(session, svc=False))
    (tilt,) = [f for f in res.findings if f.code == "mounting_road_tilt"]
    assert (tilt.severity, tilt.drive, tilt.stream) == ("warning", "d1", "vehicle_imu")
    row = res.alignment.set_index("stream").loc["vehicle_imu"]
    assert row.mount_source == "drive" and row.mount_residual_deg == pytest.approx(2.6, abs=0.1)
    est = Rotation.from_euler(
        "ZYX", [row.mount_yaw_deg, row.mount_pitch_deg, row.mount_roll_deg], degrees=True
    )
    assert np.degrees((est * PHONE_MOUNT.inv()).magnitude()) < 0.2


# ---------------------------------------------------------------------------------------------- windows
def test_window_origins() -> None:
    from msdata.pipeline.runs import window_origin_s
    from msdata.session import DriveSpec, SegmentationSpec, StreamSpec

    def drive(origin: str) -> DriveSpec:
        v = StreamSpec(kind="vehicle_imu", role=None, sensor="v", path=Path("v.csv"))
        seg = SegmentationSpec(method="windows", origin=origin)  # type: ignore[arg-type]
        return DriveSpec("d", "c", (1,), "P1", None, v, segmentation=seg)

    t = np.arange(12.3, 60.0, 0.01)
    dev = build_stream(name="v", t_s=t, acc=np.zeros((t.size, 3)), clock="uptime")
    assert window_origin_s(drive("timeline"), dev, [])[0] == 0.0
    assert window_origin_s(drive("file_start"), dev, [])[0] == pytest.approx(12.3)
    assert window_origin_s(drive("vehicle_start"), dev, [(12.3, 17.5), (30.0, 31.0)])[0] == 17.5
    off, why = window_origin_s(drive("vehicle_start"), dev, [])
    assert off is None and "no still period" in why
    off, why = window_origin_s(drive("utc"), dev, [])
    assert off is None and "not UTC" in why
    utc = dev.replace(epoch_ns=1_525_775_497_370_000_000, clock="Time (UTC) + Seconds")
    assert window_origin_s(drive("utc"), utc, [])[0] == pytest.approx(-1_525_775_497.37)


def test_runs_from_an_event_table_relative_to_the_vehicle_start(tmp_path: Path) -> None:
    """An experimenter's event table counts from the moment the car drives off (the end of the first
    still period): the runs land where they are on the vehicle timeline."""
    D = make_drive(FS)
    _sensorlog(tmp_path / "sensorlog.csv", D)
    rows = [f"{a - 5.0:.2f},{a - 5.0 + RUN_S:.2f},slalom {k + 1}" for k, a in enumerate(RUN_STARTS)]
    (tmp_path / "events.csv").write_text("start,end,label\n0,2,horn\n" + "\n".join(rows) + "\n")
    _manifest(
        tmp_path,
        PHONE_SENSOR,
        f'passenger = "P1"\nstill = {{ start_s = 0.0, end_s = 5.0 }}\n{PHONE_ROLE}\n'
        'head_orientation.passenger = "vehicle"\n'
        '[drives.segmentation]\nevents = "events.csv"\nevent_label = "slalom"\norigin = "vehicle_start"\n',
    )
    session = load_session(tmp_path)
    res = analyse_drive(session, "d1", resolve_options(session, svc=False))
    np.testing.assert_allclose(res.runs.start_s, RUN_STARTS, atol=1e-9)
    np.testing.assert_allclose(res.runs.end_s, np.add(RUN_STARTS, RUN_S), atol=1e-9)
    (how,) = [f for f in res.findings if f.code == "window_origin"]
    assert "+5.000 s" in how.message and not res.critical


def test_utc_windows_need_a_utc_clock(tmp_path: Path) -> None:
    """UTC windows on a CAN log anchored to UTC land on its runs; on a phone clock counting from its
    reboot they cannot be placed: a critical finding, and the runs are missing."""
    D = make_drive(FS)
    _can_csv(tmp_path / "can.csv", D, start="2018-04-08 10:31:37.37")
    t0 = pd.Timestamp("2018-04-08 10:31:37.37", tz="UTC")
    wins = ", ".join(
        f'{{ run = {k + 1}, start = "{(t0 + pd.Timedelta(seconds=a)).isoformat()}", '
        f'end = "{(t0 + pd.Timedelta(seconds=a + RUN_S)).isoformat()}" }}'
        for k, a in enumerate(RUN_STARTS)
    )
    seg = f'[drives.segmentation]\norigin = "utc"\nwindows = [{wins}]\n'
    sensors = CAN_SENSOR
    _manifest(
        tmp_path, sensors, f'driver = "P1"\nvehicle_imu = {{ sensor = "can", file = "can.csv" }}\n{seg}'
    )
    session = load_session(tmp_path)
    res = analyse_drive(session, "d1", resolve_options(session, svc=False))
    # the CAN's UTC anchor is its truncated 'Time' column refined by 'Seconds': within one 20 Hz sample
    np.testing.assert_allclose(res.runs.start_s, RUN_STARTS, atol=0.05)
    _sensorlog(tmp_path / "sensorlog.csv", D)
    _manifest(tmp_path, PHONE_SENSOR, f'driver = "P1"\n{PHONE_ROLE}\n{seg}')
    session = load_session(tmp_path)
    res = analyse_drive(session, "d1", resolve_options(session, svc=False))
    (bad,) = [f for f in res.findings if f.code == "window_origin_unknown"]
    assert bad.severity == "critical" and "accelerometerTimestamp_sinceReboot(s)" in bad.message
    assert len(res.runs) == 0 and res.metrics.rms_lat_acc_m_s2.isna().all()


# ---------------------------------------------------------------------------------------------- the docs
def _doc_block(marker: str) -> str:
    import re

    text = (Path(__file__).resolve().parents[1] / "docs" / "importers.md").read_text(encoding="utf-8")
    (block,) = [b for b in re.findall(r"```toml\n(.*?)```", text, re.S) if b.startswith(marker)]
    return block


@pytest.mark.parametrize("example", ["# session.toml: a phone-only drive", "# session.toml: phone + CAN"])
def test_the_documented_example_manifests_run(tmp_path: Path, example: str) -> None:
    """docs/importers.md's complete manifests, on files in the layouts the section describes."""
    D = make_drive(FS)
    raw = tmp_path / "raw"
    raw.mkdir()
    _sensorlog(raw / "sensorlog.csv", D, mount=Rotation.from_euler("xyz", [75.0, 0.0, -90.0], degrees=True))
    _can_csv(raw / "can.csv", D)
    (raw / "can.columns.toml").write_text(_doc_block("# can.columns.toml"), encoding="utf-8")
    rows = [f"{a - 4.0:.2f},{a - 4.0 + RUN_S:.2f},slalom {k + 1}" for k, a in enumerate(RUN_STARTS)]
    (raw / "events.csv").write_text("start,end,label\n" + "\n".join(rows) + "\n", encoding="utf-8")
    (tmp_path / "session.toml").write_text(_doc_block(example), encoding="utf-8")
    session = load_session(tmp_path)
    (drive_id,) = session.drives
    res = analyse_drive(session, drive_id)
    assert not res.critical, [str(f) for f in res.findings if f.severity == "critical"]
    np.testing.assert_allclose(res.runs.start_s, RUN_STARTS, atol=0.15)
    assert np.isfinite(res.metrics.rms_head_roll_deg).all()
    assert np.isfinite(res.drives[msi_column("drive_peak", "wada2018")]).all()
    if "CAN" in example:
        row = res.alignment.set_index("stream").loc["vehicle_imu#4"]
        assert row.ok and row.quality > 0.95


def test_the_phone_example_script(tmp_path: Path) -> None:
    """pipelines/make_phone_example.py writes a phone-only session that runs without critical findings
    and finds the slalom's one run."""
    import runpy

    script = Path(__file__).resolve().parents[1] / "pipelines" / "make_phone_example.py"
    manifest = runpy.run_path(str(script))["make_phone_example"](tmp_path / "phone")
    session = load_session(manifest)
    res = analyse_drive(session, "P01-slalom")
    assert not res.critical and list(res.runs.run) == [1]
    m = res.metrics.iloc[0]
    assert m.role == "passenger" and m.head_roll_zero == "vehicle" and m.corr_lat_acc_head_roll > 0.95
    assert np.isfinite(res.drives[msi_column("drive_peak", "wada2018")]).all()
