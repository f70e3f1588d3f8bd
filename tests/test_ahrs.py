"""Orientation from acc + gyro (msdata.ahrs): the filter against closed forms, and a generated drive given
to msdata as acc + gyro only against the same drive with its orientation."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from car_drive import G, make_drive
from scipy.spatial.transform import Rotation

from msdata.ahrs import estimate_orientation, needs_orientation, with_estimated_orientation
from msdata.frames import earth_from_body, roll_angle
from msdata.stream import build_stream

FS = 100.0


def _rate(R: Rotation, fs: float) -> np.ndarray:
    """Body angular velocity of a sampled orientation (central differences), rad/s, body axes."""
    w = (R[:-1].inv() * R[1:]).as_rotvec() * fs
    return np.vstack([w[:1], 0.5 * (w[1:] + w[:-1]), w[-1:]])


def test_a_still_tilted_sensor_settles_on_its_tilt_and_the_offset_is_removed() -> None:
    """At rest the specific force is up: roll and pitch are atan2 of its components (closed form), and a
    constant gyroscope offset (0.3 °/s) is the median rate of the still period, subtracted."""
    t = np.arange(0, 20, 1 / FS)
    R = Rotation.from_euler("ZYX", [0.7, math.radians(-4.0), math.radians(6.0)])
    acc = np.tile(R.inv().apply([0.0, 0.0, G]), (t.size, 1))
    offset = np.radians([0.3, -0.2, 0.1])
    est = estimate_orientation(t, acc, np.tile(offset, (t.size, 1)))
    assert est.stills == 1 and np.allclose(est.offset_rad_s, offset, atol=1e-12)
    q = earth_from_body(est.quat, reference_frame="ZUP")
    e = Rotation.from_quat(q[-1]).as_euler("ZYX", degrees=True)
    assert e[2] == pytest.approx(math.degrees(math.atan2(acc[0, 1], acc[0, 2])), abs=0.01)
    assert e[1] == pytest.approx(-math.degrees(math.asin(acc[0, 0] / G)), abs=0.01)
    assert np.isfinite(est.quat).all() and "no magnetometer" in est.describe()


def test_the_roll_follows_the_gyroscope_through_a_leaning_manoeuvre() -> None:
    """A car-like roll oscillation (φ = 3° sin 2π·0.4 t) under a lateral acceleration of 3 m/s² that
    would lean a plain accelerometer tilt by 17°, on irregular sample times (10 ms ± 3 ms): the
    estimated roll stays within 0.3° of φ (the leaning samples are rejected; the gyroscope carries the
    roll). Rates in closed form: with ψ̇ = 0.1 rad/s and θ = 0, ω_body = (φ̇, ψ̇ sin φ, ψ̇ cos φ)."""
    rng = np.random.default_rng(5)
    t = np.cumsum(0.01 + rng.uniform(-0.003, 0.003, 4000))
    moving = t >= 5.0
    w0, amp = 2 * np.pi * 0.4, math.radians(3.0)
    phi = np.where(moving, amp * np.sin(w0 * (t - 5.0)), 0.0)
    phi_dot = np.where(moving, amp * w0 * np.cos(w0 * (t - 5.0)), 0.0)
    a_y = np.where(moving, 3.0 * np.sin(w0 * (t - 5.0)), 0.0)
    gyr = np.column_stack([phi_dot, 0.1 * np.sin(phi), 0.1 * np.cos(phi)])
    # the horizontal acceleration a_y along the level left axis, gravity up, in body axes
    f = Rotation.from_euler("x", phi[:, None]).inv().apply(np.column_stack([0 * t, a_y, np.full_like(t, G)]))
    est = estimate_orientation(t, f, gyr)
    roll = roll_angle(earth_from_body(est.quat, reference_frame="ZUP"))
    err = np.degrees(roll - phi)[t >= 5.0]
    assert np.max(np.abs(err)) < 0.3, np.max(np.abs(err))
    assert est.ignored_share > 0.5


def test_a_log_that_starts_moving_settles_and_a_magnetometer_steadies_the_yaw() -> None:
    """No still period at the start: imufusion's start-up (3 s) brings the tilt in; a magnetometer (the
    earth field, 45° dip, in sensor axes) is used and holds the yaw against a gyroscope offset that no
    still period can measure (the yaw stays within 2° of its start instead of drifting 0.5 °/s × 60 s)."""
    t = np.arange(0, 60, 1 / FS)
    phi = math.radians(2.0) * np.sin(2 * np.pi * 0.5 * t)
    R = Rotation.from_euler("ZYX", np.column_stack([np.full_like(t, 0.5), 0 * t, phi]))
    acc = R.inv().apply([0.0, 0.0, G])
    gyr = _rate(R, FS) + np.radians([0.0, 0.0, 0.5])
    mag = R.inv().apply([0.0, 20.0, -20.0])
    est = estimate_orientation(t, acc, gyr, mag)
    assert est.settle_s == 3.0 and est.stills == 0 and est.magnetometer
    assert "3 s settling" in est.describe() and "with the magnetometer" in est.describe()
    q = earth_from_body(est.quat, reference_frame="ZUP")
    yaw = np.unwrap(Rotation.from_quat(q).as_euler("ZYX")[:, 0])
    assert np.ptp(np.degrees(yaw[t >= 10.0])) < 2.0
    roll = roll_angle(q)
    assert np.max(np.abs(np.degrees(roll - phi)[t >= 5.0])) < 0.5
    drift = estimate_orientation(t, acc, gyr)
    yaw_free = np.unwrap(
        Rotation.from_quat(earth_from_body(drift.quat, reference_frame="ZUP")).as_euler("ZYX")[:, 0]
    )
    assert np.degrees(yaw_free[-1] - yaw_free[0]) > 0.9 * 0.5 * 60  # without it: the offset integrated


def test_only_streams_without_an_orientation_get_one() -> None:
    t = np.arange(0, 5, 1 / FS)
    acc, gyr = np.tile([0.0, 0.0, G], (t.size, 1)), np.zeros((t.size, 3))
    s = build_stream(name="imu", t_s=t, acc=acc, gyr=gyr, source="imu.csv")
    assert needs_orientation(s)
    out, found = with_estimated_orientation(s, "vehicle_imu")
    assert out.reference_frame == "ZUP" and out.quat is not None
    assert [f.code for f in found] == ["orientation_estimated"] and found[0].severity == "info"
    assert "gain 0.5" in found[0].message and "no magnetometer" in found[0].message
    assert "1 still period" in found[0].message and "initial tilt from the still period" in found[0].message
    assert with_estimated_orientation(s, "head_acc") == (s, [])  # its orientation is never used
    assert not needs_orientation(out)
    no_gyro_z = build_stream(
        name="imu", t_s=t, acc=acc, gyr=np.column_stack([gyr[:, :2], np.full(t.size, np.nan)])
    )
    assert not needs_orientation(no_gyro_z)  # an axis never recorded: no orientation from it


# ---------------------------------------------------------------------------- a drive, acc + gyro only
DRIVER_GAIN = -0.03  # rad per m/s²: the driver tilts toward the curve's centre
PASSENGER_GAIN = 3.0  # passive: three times the vehicle roll, 0.3 s late
PASSENGER_LAG_S = 0.3


def _imu(name: str, D: Any, R_es: Rotation, *, seed: int, with_quat: bool) -> Any:
    """An IMU rigid at the vehicle IMU's point with orientation ``R_es`` (ENU from sensor, FLU axes):
    specific force and rate from the drive's kinematics, with noise and a gyroscope offset."""
    rng = np.random.default_rng(seed)
    f = R_es.inv().apply(D.R.apply(D.f)) + 0.03 * rng.normal(size=(D.t.size, 3))
    w = _rate(R_es, FS) + np.radians([0.2, -0.15, 0.1]) + 0.002 * rng.normal(size=(D.t.size, 3))
    quat = R_es.as_quat() if with_quat else None
    return build_stream(
        name=name,
        t_s=D.t,
        acc=f,
        gyr=w,
        quat=quat,
        reference_frame="ENU",
        sensor_axes="FLU",
        nominal_rate_hz=FS,
    )


def _session(root: Path, *, with_quat: bool) -> None:
    from msdata.io import write_xsens

    D = make_drive(FS, vibration=0.3)
    heads = {
        "driver": DRIVER_GAIN * D.a_y,
        "passenger": PASSENGER_GAIN * np.interp(D.t - PASSENGER_LAG_S, D.t, D.phi),
    }
    (root / "raw").mkdir(parents=True)
    write_xsens(
        root / "raw" / "vehicle.txt", _imu("mtig", D, D.R, seed=1, with_quat=with_quat), update_rate_hz=FS
    )
    for k, (role, phi) in enumerate(heads.items()):
        R_eh = Rotation.from_euler("ZYX", np.column_stack([D.psi + 0.3, 0 * D.t, phi]))
        s = _imu(role, D, R_eh, seed=2 + k, with_quat=with_quat)
        write_xsens(root / "raw" / f"head_{role}.txt", s, update_rate_hz=FS)
    (root / "session.toml").write_text(
        """
[session]
name = "acc-gyro"

[analysis]
params = ["wada2018"]

[[sensors]]
id = "mtig"
kind = "vehicle_imu"

[[sensors]]
id = "cap"
kind = "head_orientation"

[[participants]]
id = "A"
[[participants]]
id = "B"

[[drives]]
id = "d1"
condition = "mild"
runs = [1, 2, 3]
driver = "A"
passenger = "B"
vehicle_imu = { sensor = "mtig", file = "raw/vehicle.txt" }
head_orientation.driver = { sensor = "cap", file = "raw/head_driver.txt" }
head_orientation.passenger = { sensor = "cap", file = "raw/head_passenger.txt" }
""",
        encoding="utf-8",
    )


@pytest.fixture(scope="module")
def two_drives(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    from msdata.pipeline import analyse_drive
    from msdata.session import load_session

    out = {}
    for key, with_quat in (("orientation", True), ("acc_gyro", False)):
        root = tmp_path_factory.mktemp(key)
        _session(root, with_quat=with_quat)
        out[key] = analyse_drive(load_session(root), "d1")
    return out


def test_acc_gyro_only_gives_the_head_roll_and_msi_of_the_recorded_orientation(
    two_drives: dict[str, Any],
) -> None:
    """Acceptance (issue 22, item 2): head roll RMS (every run, both roles) and the drive MSI from acc +
    gyro only are within 3 % of those from the recorded orientations, and the findings say why."""
    from msdata.schema import RMS_HEAD_ROLL_DEG, msi_column

    ref, est = two_drives["orientation"], two_drives["acc_gyro"]
    codes = [f.code for f in est.findings]
    assert codes.count("orientation_estimated") == 3, codes
    assert "vehicle_orientation" not in codes and not est.critical, [str(f) for f in est.findings]
    assert len(est.metrics) == len(ref.metrics) == 6
    a, b = ref.metrics[RMS_HEAD_ROLL_DEG].to_numpy(), est.metrics[RMS_HEAD_ROLL_DEG].to_numpy()
    assert np.all(a > 1.0) and np.allclose(b, a, rtol=0.03), (a, b)
    col = msi_column("drive_end", "wada2018")
    m_ref, m_est = ref.drives[col].to_numpy(), est.drives[col].to_numpy()
    assert np.all(m_ref > 0.05) and np.allclose(m_est, m_ref, rtol=0.03), (m_ref, m_est)


# ---------------------------------------------------------------------------- heading of earth-axis data
def test_the_heading_of_earth_axis_data_is_found_from_speeding_up_and_braking() -> None:
    """The generated drive's specific force and rate in ENU (truth ψ₀ = 0.4 rad + ∫r): the estimated
    heading follows the true one within 1° everywhere the car moves, forward (not backward), and a
    gyroscope offset on the vertical (0.2 °/s) is taken out at the stops; the spread is small."""
    from msdata.ahrs import estimate_heading

    D = make_drive(FS, roll_gain=0.0)
    f_enu, w_enu = D.R.apply(D.f), D.R.apply(D.omega) + np.radians([0.0, 0.0, 0.2])
    est = estimate_heading(D.t, f_enu, w_enu)
    assert est is not None and est.sign_from == "turns" and est.spread_deg < 1.0
    err = np.degrees(np.angle(np.exp(1j * (est.heading_rad - D.psi))))[D.v > 1.0]
    assert np.max(np.abs(err)) < 1.0, np.max(np.abs(err))
    assert 7.0 < est.straight_s < 10.0  # speeding up 5–9 s and braking 100–104 s (1 s means: edges blur)
    assert "spread" in est.describe()


def test_earth_axis_data_without_straight_line_acceleration_say_what_is_missing() -> None:
    """No speeding up or braking (a car circling at constant speed): no heading, and the critical
    finding names what the estimate needed."""
    from msdata.pipeline.load import to_body_axes

    t = np.arange(0, 60, 1 / FS)
    r = 0.2
    psi = r * t
    acc = np.column_stack([-2.0 * np.sin(psi + np.pi / 2), 2.0 * np.cos(psi + np.pi / 2), np.full_like(t, G)])
    gyr = np.column_stack([0 * t, 0 * t, np.full_like(t, r)])
    s = build_stream(name="phone", t_s=t, acc=acc, gyr=gyr, reference_frame="ENU", vector_frame="earth")
    out, _, found = to_body_axes(s, vehicle=True)
    assert [f.code for f in found] == ["earth_axes_not_rotated"] and found[0].severity == "critical"
    assert "straight-line speeding up or braking" in found[0].message
    assert np.isnan(out.acc[:, :2]).all() and np.allclose(out.acc[:, 2], G)
    _, _, head = to_body_axes(s, vehicle=False)
    assert "only for the vehicle IMU" in head[0].message


def test_a_missing_vehicle_orientation_is_named_in_the_coverage_finding(tmp_path: Path) -> None:
    """A vehicle IMU with acc and a yaw rate only (no full gyroscope: no orientation can be estimated)
    and a driver rigid with the car: the head roll is unknown, and the finding says the model needs a
    vehicle orientation."""
    from msdata.io import write_xsens
    from msdata.pipeline import analyse_drive
    from msdata.session import load_session

    D = make_drive(FS)
    gyr = np.column_stack([np.full(D.t.size, np.nan), np.full(D.t.size, np.nan), D.omega[:, 2]])
    s = build_stream(name="can", t_s=D.t, acc=D.f, gyr=gyr, sensor_axes="FLU", nominal_rate_hz=FS)
    (tmp_path / "raw").mkdir()
    write_xsens(tmp_path / "raw" / "vehicle.txt", s, update_rate_hz=FS)
    (tmp_path / "session.toml").write_text(
        '[session]\nname = "no-orientation"\n[analysis]\nparams = ["wada2018"]\n'
        '[[sensors]]\nid = "can"\nkind = "vehicle_imu"\n[[participants]]\nid = "A"\n'
        '[[drives]]\nid = "d1"\ncondition = "c"\nruns = [1, 2, 3]\ndriver = "A"\n'
        'vehicle_imu = { sensor = "can", file = "raw/vehicle.txt" }\nhead_orientation.driver = "vehicle"\n',
        encoding="utf-8",
    )
    res = analyse_drive(load_session(tmp_path), "d1")
    codes = [f.code for f in res.findings]
    assert "vehicle_orientation" in codes and "orientation_estimated" not in codes
    cov = [f for f in res.findings if f.code == "head_coverage"]
    assert cov and all("the model needs a vehicle orientation" in f.message for f in cov), [
        f.message for f in cov
    ]


def test_already_loaded_streams_get_an_orientation_too(tmp_path: Path) -> None:
    """``analyse_drive(..., streams=...)``: a stream given already loaded goes through the same load
    stage as a file (once a ``file_unreadable``: the stage's findings were never set for it)."""
    import msdata
    from msdata.pipeline.load import load_streams
    from msdata.session import load_session

    _session(tmp_path, with_quat=False)
    drive = load_session(tmp_path).drive("d1")
    given = msdata.load_stream(tmp_path / "raw" / "vehicle.txt")
    loaded = load_streams(drive, {"vehicle_imu": given})
    codes = [(f.code, f.stream) for f in loaded.findings]
    assert ("file_unreadable", "vehicle_imu") not in codes
    assert ("orientation_estimated", "vehicle_imu") in codes
    assert loaded.streams["vehicle_imu"].reference_frame == "ZUP"
