"""Vehicle slalom model: frequency, lateral acceleration, roll sign, steady-state closed forms and
rigid-body kinematics, each against an independent reference (closed forms, the paper's numbers,
finite differences, SciPy Rotation)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import periodogram
from scipy.spatial.transform import Rotation
from scipy.special import ellipe

from msdata.errors import ParameterError
from msdata.simulate import (
    GRAVITY_M_S2,
    SEDAN,
    PreviewDriver,
    VehicleParams,
    make_slalom_track,
    simulate_slalom,
    simulate_vehicle,
    slalom_amplitude_m,
    slalom_frequency_hz,
)

MILD = (30 / 3.6, 20.0, 1.83)  # speed m/s, gap m, the paper's RMS lateral acceleration m/s² (Sec. 4.1.3)
HARD = (40 / 3.6, 15.0, 3.45)


@pytest.fixture(scope="module")
def mild():
    return simulate_slalom(MILD[0], MILD[1], duration_s=150.0)


@pytest.fixture(scope="module")
def hard():
    return simulate_slalom(HARD[0], HARD[1], duration_s=150.0)


def _peak_frequency(x: np.ndarray, fs: float) -> float:
    # zero-padded periodogram: resolution fs / nfft well below the tolerance
    f, p = periodogram(x - x.mean(), fs=fs, nfft=2**20)
    return float(f[np.argmax(p)])


@pytest.mark.parametrize("case", ["mild", "hard"])
def test_lateral_frequency_is_v_over_two_gaps(case, request):
    motion = request.getfixturevalue(case)
    speed, gap, _ = MILD if case == "mild" else HARD
    steady = motion.steady_mask
    f_peak = _peak_frequency(motion.lat_acc_m_s2[steady], 100.0)
    nominal = speed / (2 * gap)  # the paper: 0.21 Hz (mild), 0.37 Hz (hard)
    # the weaving path is longer than the road, so the car passes the pylons slightly slower: at speed v
    # along y = A cos(πx/gap) one gap takes L/v, L = gap·(2/π)·√(1+k²)·E(k²/(1+k²)), k = πA/gap (arc
    # length, complete elliptic integral E), 1.4 % (mild) and 1.1 % (hard) more than the gap. The car's
    # own path is 10–20 % narrower than the target (docs/simulation.md); the excess goes with A², so it
    # is 20–36 % smaller (f 0.3–0.4 % above v/(2L)), and the periodogram resolves 1e-4 Hz: f within 1 %
    # of v/(2L), and below v/(2 gap)
    k = math.pi * slalom_amplitude_m(speed, gap) / gap
    arc = gap * 2 / math.pi * math.sqrt(1 + k * k) * float(ellipe(k * k / (1 + k * k)))
    assert f_peak == pytest.approx(speed / (2 * arc), rel=0.01)
    assert f_peak < nominal
    assert slalom_frequency_hz(speed, gap) == pytest.approx(nominal)
    assert round(nominal, 2) == (0.21 if case == "mild" else 0.37)


@pytest.mark.parametrize("case", ["mild", "hard"])
def test_rms_lateral_acceleration_plausible(case, request):
    motion = request.getfixturevalue(case)
    _, _, paper_rms = MILD if case == "mild" else HARD
    rms = float(np.sqrt(np.mean(motion.lat_acc_m_s2[motion.steady_mask] ** 2)))
    # paper: 1.83 (SD 0.16) and 3.45 (SD 0.64) m/s². The default amplitude rule is calibrated on these
    # means (docs/simulation.md: 1.82 and 3.47 m/s²), so the model reproduces them within 1 %; the
    # paper's SDs are the spread of its drivers and runs, not a tolerance of the calibration
    assert rms == pytest.approx(paper_rms, rel=0.03)


def test_five_pylon_run_rms_plausible():
    for speed, gap, paper_rms in (MILD, HARD):
        m = simulate_slalom(speed, gap, n_pylons=5)
        px = m.track.pylon_x_m
        sel = (m.x_m >= px[0]) & (m.x_m <= px[-1])
        rms = float(np.sqrt(np.mean(m.lat_acc_m_s2[sel] ** 2)))
        assert rms == pytest.approx(paper_rms, rel=0.03)  # calibrated (see above): within 1.2 %
        assert len(px) == 5
        assert np.allclose(np.diff(px), gap)


def test_roll_sign_outward_in_a_left_turn(mild):
    # a_y > 0 (left turn) -> body rolls outward: right side down, roll > 0
    s = mild.steady_mask
    r = np.corrcoef(mild.lat_acc_m_s2[s], mild.roll_rad[s])[0, 1]
    assert r > 0.95
    left = s & (mild.lat_acc_m_s2 > 2.0)
    assert left.any()
    assert np.all(mild.roll_rad[left] > 0)
    # and the car turns left there: positive yaw rate about +z
    assert np.mean(mild.yaw_rate_rad_s[left]) > 0


def test_quasi_static_roll_gradient_and_yaw_gain():
    """A very slow slalom is a sequence of steady turns: textbook closed forms apply."""
    speed = 20 / 3.6
    m = simulate_slalom(speed, 150.0, duration_s=200.0, amplitude_m=2.0)
    s = m.steady_mask
    a_y = (m.lateral_acceleration_dot_m_s2 + speed * m.yaw_rate_rad_s)[s]  # of O, yaw frame
    p = SEDAN
    roll_gradient = (
        p.sprung_mass_kg
        * p.roll_arm_m
        / (p.roll_stiffness_n_m_rad - p.sprung_mass_kg * GRAVITY_M_S2 * p.roll_arm_m)
    )
    slope = np.polyfit(a_y, m.roll_rad[s], 1)[0]
    # quasi-static: the dynamic terms are O((f/f_n)²) ≈ 1e-4 at this 0.019 Hz slalom (observed 6e-5)
    assert slope == pytest.approx(roll_gradient, rel=1e-3)
    assert np.degrees(roll_gradient * GRAVITY_M_S2) == pytest.approx(5.5, abs=0.5)  # ≈ 5.5 deg/g
    # steady-state yaw-rate gain r/δ = u / (ℓ + K_us u²), K_us = (m/ℓ)(b/C_f − a/C_r)
    k_us = (p.mass_kg / p.wheelbase_m) * (
        p.cg_to_rear_axle_m / p.cornering_stiffness_front_n_rad
        - p.cg_to_front_axle_m / p.cornering_stiffness_rear_n_rad
    )
    gain = np.polyfit(m.steer_rad[s], m.yaw_rate_rad_s[s], 1)[0]
    assert gain == pytest.approx(speed / (p.wheelbase_m + k_us * speed**2), rel=1e-3)  # (observed 3e-5)


def test_specific_force_matches_finite_differences():
    """acc = R_vehicle_from_world (d²p/dt² + g ẑ) for the sensor point p, by finite differences."""
    sensor = np.array([0.4, 0.25, 0.3])
    m = simulate_slalom(40 / 3.6, 15.0, n_pylons=5, rate_hz=400.0, sensor_position_m=sensor)
    rot = m.world_from_vehicle
    h = m.vehicle.roll_arm_m
    pos = np.column_stack([m.x_m, m.y_m, np.zeros(m.n_samples)]) + rot.apply(sensor + np.array([0.0, 0.0, h]))
    dt = 1.0 / 400.0
    acc_world = np.gradient(np.gradient(pos, dt, axis=0), dt, axis=0)
    f_ref = rot.inv().apply(acc_world + np.array([0.0, 0.0, GRAVITY_M_S2]))
    inner = slice(10, -10)
    err = np.abs(f_ref[inner] - m.acc[inner])
    assert err.max() < 2e-3
    assert np.abs(m.acc[:, 1]).max() > 3.0  # a real manoeuvre, not a trivial comparison


def test_gyro_matches_orientation_derivative(hard):
    """gyr (vehicle axes) equals the body rate of world_from_vehicle from SciPy rotations."""
    rot = hard.world_from_vehicle
    dt = float(hard.t[1] - hard.t[0])
    rel = (rot[:-1].inv() * rot[1:]).as_rotvec() / dt  # body rate at mid-steps
    mid = 0.5 * (hard.gyr[:-1] + hard.gyr[1:])
    assert np.abs(rel - mid).max() < 1e-3  # midpoint rule, O(dt²)
    assert np.abs(hard.gyr[:, 2]).max() > 0.3


def test_straight_driving_is_at_rest():
    m = simulate_vehicle(None, 10.0, 5.0, rate_hz=50)
    assert np.allclose(m.acc, [0.0, 0.0, GRAVITY_M_S2], atol=1e-12)
    assert np.allclose(m.gyr, 0.0, atol=1e-12)
    assert np.allclose(m.x_m, 10.0 * m.t)
    df = m.to_frame()
    assert {"t_s", "acc_y_m_s2", "gyr_z_rad_s", "roll_rad", "steer_rad", "speed_m_s"} <= set(df.columns)
    assert len(df) == m.n_samples == 251


def test_orientation_is_zyx_euler(mild):
    e = Rotation.from_quat(mild.quat).as_euler("ZYX")
    assert np.allclose(np.unwrap(e[:, 0]), mild.yaw_rad, atol=1e-9)
    assert np.allclose(e[:, 2], mild.roll_rad, atol=1e-9)


def test_track_geometry():
    tr = make_slalom_track(30 / 3.6, 20.0, n_pylons=5, amplitude_m=1.5)
    px = tr.pylon_x_m
    y = tr.target_y(px)
    assert np.allclose(y, 1.5 * np.array([1, -1, 1, -1, 1]))  # alternately left and right
    assert tr.target_y(np.array([tr.start_x_m - 1.0, tr.end_x_m + 1.0])).tolist() == [0.0, 0.0]
    xs = np.linspace(tr.start_x_m - 5, tr.end_x_m + 5, 777)
    assert np.allclose([tr.target_y_scalar(x) for x in xs], tr.target_y(xs), atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"wheelbase_m": -1.0}, "wheelbase_m"),
        ({"cg_to_front_axle_m": 3.0}, "cg_to_front_axle_m"),
        ({"roll_stiffness_n_m_rad": 100.0}, "roll_stiffness_n_m_rad"),
    ],
    ids=["negative-wheelbase", "cg-outside", "soft-roll"],
)
def test_bad_vehicle_parameters(kwargs, field):
    with pytest.raises(ParameterError, match=field):
        VehicleParams(**kwargs)


def test_bad_inputs_name_the_field():
    with pytest.raises(ParameterError, match="preview_s"):
        PreviewDriver(preview_s=0.0)
    with pytest.raises(ParameterError, match="n_pylons / duration_s"):
        make_slalom_track(8.0, 15.0, n_pylons=5, duration_s=60.0)
    with pytest.raises(ParameterError, match="speed_m_s"):
        simulate_slalom(-1.0, 15.0)
    with pytest.raises(ParameterError, match="sensor_position_m"):
        simulate_vehicle(None, 8.0, 1.0, sensor_position_m=(0.0, 1.0))
