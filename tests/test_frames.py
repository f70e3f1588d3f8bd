"""Frames with SciPy ``Rotation`` as the oracle: reference frames, roll sign, head ω, GIA, mountings."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from msdata import build_stream
from msdata.frames import (
    GRAVITY_M_S2,
    angular_velocity_from_orientation,
    compose,
    compute_head_frames,
    compute_vehicle_frames,
    detect_still,
    earth_from_body,
    enu_from_reference,
    estimate_heading_offset,
    estimate_mounting,
    flu_from_axes,
    invert,
    roll_angle,
    rotate,
    yaw_angle,
)

G = GRAVITY_M_S2
angle = st.floats(-170.0, 170.0)
small = st.floats(-60.0, 60.0)
rotvec = st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3)


# ---------------------------------------------------------------------- reference frames
def test_ned_and_nwu_to_enu() -> None:
    ned = enu_from_reference("NED")
    assert np.allclose(ned.apply([1, 0, 0]), [0, 1, 0])  # north
    assert np.allclose(ned.apply([0, 1, 0]), [1, 0, 0])  # east
    assert np.allclose(ned.apply([0, 0, 1]), [0, 0, -1])  # down
    nwu = enu_from_reference("NWU")
    assert np.allclose(nwu.apply([0, 1, 0]), [-1, 0, 0])  # west
    assert np.allclose(nwu.apply([1, 0, 0]), [0, 1, 0])
    assert np.allclose(flu_from_axes("FRD").apply([0, 1, 0]), [0, -1, 0])
    assert np.linalg.det(ned.as_matrix()) == pytest.approx(1.0)


@settings(max_examples=40, deadline=None)
@given(yaw=angle, pitch=st.floats(-70.0, 70.0), roll=st.floats(-80.0, 80.0))
def test_intersense_ned_frd_euler_to_enu_head(yaw: float, pitch: float, roll: float) -> None:
    """An InterSense reports yaw (clockwise from north), pitch (nose up) and roll (right side down) of
    its x fwd / y right / z down axes in NED. In ENU / FLU the roll keeps its sign (right side down is
    positive in both), the pitch flips sign (nose up is a negative rotation about a left-pointing y) and
    the heading becomes 90° − yaw counter-clockwise from east."""
    q_ned_frd = Rotation.from_euler("ZYX", [yaw, pitch, roll], degrees=True)
    q = earth_from_body(q_ned_frd.as_quat()[None, :], reference_frame="NED", sensor_axes="FRD")
    e = Rotation.from_quat(q[0]).as_euler("ZYX", degrees=True)
    assert roll_angle(q)[0] == pytest.approx(np.radians(roll), abs=1e-9)
    assert e[1] == pytest.approx(-pitch, abs=1e-9)
    assert (e[0] - (90.0 - yaw) + 180.0) % 360.0 - 180.0 == pytest.approx(0.0, abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(
    r1=rotvec, r2=rotvec, frame=st.sampled_from(["ENU", "NWU", "NED"]), axes=st.sampled_from(["FLU", "FRD"])
)
def test_earth_from_body_round_trip(r1: list[float], r2: list[float], frame: str, axes: str) -> None:
    ref_from_sensor = Rotation.from_rotvec(r1)
    mount = Rotation.from_rotvec(r2)  # body_from_sensor(FLU)
    q = earth_from_body(
        ref_from_sensor.as_quat()[None, :], reference_frame=frame, body_from_sensor=mount, sensor_axes=axes
    )
    oracle = enu_from_reference(frame) * ref_from_sensor * flu_from_axes(axes).inv() * mount.inv()
    assert (Rotation.from_quat(q[0]) * oracle.inv()).magnitude() < 1e-9
    # and back: the sensor orientation is recovered from the body orientation
    back = enu_from_reference(frame).inv() * Rotation.from_quat(q[0]) * mount * flu_from_axes(axes)
    assert (back * ref_from_sensor.inv()).magnitude() < 1e-9


def test_nan_rows_propagate() -> None:
    q = np.array([[0, 0, 0, 1.0], [np.nan] * 4])
    out = compose(Rotation.from_euler("x", 10, degrees=True), q)
    assert np.isfinite(out[0]).all() and np.isnan(out[1]).all()
    v = rotate(q, np.array([[1.0, 0, 0], [1.0, 0, 0]]))
    assert np.allclose(v[0], [1, 0, 0]) and np.isnan(v[1]).all()
    assert np.isnan(invert(q)[1]).all() and np.isnan(roll_angle(q)[1])


# ---------------------------------------------------------------------- roll
@settings(max_examples=50, deadline=None)
@given(yaw=angle, pitch=st.floats(-80.0, 80.0), roll=st.floats(-85.0, 85.0), turn=angle)
def test_roll_is_independent_of_heading_and_pitch(yaw: float, pitch: float, roll: float, turn: float) -> None:
    r = Rotation.from_euler("ZYX", [yaw, pitch, roll], degrees=True)
    assert np.degrees(roll_angle(r)[0]) == pytest.approx(roll, abs=1e-7)
    turned = Rotation.from_euler("z", turn, degrees=True) * r  # another heading reference
    assert np.degrees(roll_angle(turned)[0]) == pytest.approx(roll, abs=1e-7)
    assert np.degrees(yaw_angle(r)[0]) == pytest.approx(yaw, abs=1e-7)


def test_known_tilt_right_side_down_is_positive() -> None:
    r = Rotation.from_euler("x", 15, degrees=True)  # right-hand about +x: y (left) rises
    left_axis_in_earth = r.apply([0, 1, 0])
    assert left_axis_in_earth[2] > 0  # left side up = right side down
    assert np.degrees(roll_angle(r)[0]) == pytest.approx(15.0)


def _turn(direction: int, head: str) -> tuple:
    """A steady turn, direction +1 = left, −1 = right. Returns (vehicle frames, head frames)."""
    t = np.arange(0, 20, 0.01)
    a_y = direction * 3.0 * np.sin(np.pi * t / 20) ** 2  # builds up and fades, sign of the turn
    phi_v = 0.01 * a_y  # the body rolls outward: right side down in a left turn
    psi = np.cumsum(a_y / 10.0) * 0.01
    r_ev = Rotation.from_euler("ZYX", np.column_stack([psi, 0 * t, phi_v]))
    f_v = (
        Rotation.from_euler("x", phi_v[:, None])
        .inv()
        .apply(np.column_stack([0 * t, a_y, np.full_like(t, G)]))
    )
    veh = build_stream(name="v", t_s=t, acc=f_v, quat=r_ev.as_quat(), reference_frame="ENU")
    vf = compute_vehicle_frames(veh)
    phi_h = {"compliant": phi_v, "driver": -0.03 * a_y}[head]  # driver tilts into the curve
    r_eh = Rotation.from_euler("ZYX", np.column_stack([psi + 0.3, 0 * t, phi_h]))
    hs = build_stream(name="h", t_s=t, quat=r_eh.as_quat(), reference_frame="ENU")
    hf = compute_head_frames(vf, hs, heading_window_s=5.0)
    return t, a_y, vf, hf


@pytest.mark.parametrize("direction", [1, -1], ids=["left-turn", "right-turn"])
def test_head_roll_sign_in_turns(direction: int) -> None:
    _t, a_y, vf, hf = _turn(direction, "compliant")
    mid = slice(900, 1100)
    assert np.sign(a_y[mid]).tolist() == [direction] * 200  # a_y > 0 in a left turn
    assert np.all(np.sign(vf.roll_rad[mid]) == direction)  # vehicle rolls outward
    assert np.all(np.sign(hf.roll_rad[mid]) == direction)  # compliant head rolls with it: φ_h > 0 left
    assert np.allclose(hf.roll_rel_rad[mid], 0.0, atol=1e-9)  # head fixed to the car
    _t, _a, _vf, hd = _turn(direction, "driver")
    assert np.all(np.sign(hd.roll_rad[mid]) == -direction)  # driver tilts toward the centre: φ_h < 0
    # relative to the car the driver's head rolls by φ_h − φ_v (small angles): further into the curve
    # than w.r.t. the earth, since the car itself rolls outward
    expected = hd.roll_rad[mid] - vf.roll_rad[mid]
    assert np.all(np.sign(hd.roll_rel_rad[mid]) == -direction)
    np.testing.assert_allclose(hd.roll_rel_rad[mid], expected, atol=1e-4)
    assert np.corrcoef(a_y, hd.roll_rad)[0, 1] < -0.99
    assert np.corrcoef(a_y, hf.roll_rad)[0, 1] > 0.99


# ---------------------------------------------------------------------- heading offset
def test_heading_offset_removed_and_reported() -> None:
    _t, _a_y, vf, hf = _turn(1, "compliant")
    assert np.allclose(hf.heading_offset_rad, -0.3, atol=1e-6)
    assert np.allclose(yaw_angle(hf.earth_from_head), yaw_angle(vf.earth_from_vehicle), atol=1e-6)
    assert any(f.code == "heading_offset" and "-17.2°" in f.message for f in hf.findings)


def test_heading_offset_follows_a_slow_drift() -> None:
    t = np.arange(0, 300, 0.1)
    yaw_v = 0.4 * np.sin(0.3 * t)
    drift = np.radians(0.05) * t  # 15° over 5 min
    rv = Rotation.from_euler("Z", yaw_v[:, None])
    rh = Rotation.from_euler("Z", (yaw_v - drift + 0.05 * np.sin(2.0 * t))[:, None])  # head looks around
    d = estimate_heading_offset(rh, rv, rate_hz=10.0, window_s=30.0)
    inner = slice(200, -200)
    assert np.max(np.abs(d[inner] - drift[inner])) < np.radians(1.0)


# ---------------------------------------------------------------------- angular velocity
@settings(max_examples=30, deadline=None)
@given(w=st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3), r0=rotvec)
def test_angular_velocity_from_orientation_constant_rate(w: list[float], r0: list[float]) -> None:
    t = np.arange(0, 1, 0.01)
    body = Rotation.from_rotvec(r0) * Rotation.from_rotvec(np.outer(t, w))  # R(t) = R0 exp(t [ω]×), body ω
    om = angular_velocity_from_orientation(t, body)
    assert np.allclose(om, w, atol=1e-9)
    # a rate given in earth axes comes out rotated into body axes
    space = Rotation.from_rotvec(np.outer(t, w)) * Rotation.from_rotvec(r0)
    om2 = angular_velocity_from_orientation(t, space)
    assert np.allclose(om2, Rotation.from_rotvec(r0).inv().apply(w), atol=1e-9)


def test_a_sample_s_rate_is_numpys_nanmean_of_its_two_intervals_to_the_bit() -> None:
    """Each sample's rate is the mean of the interval before and the one after it, NaN intervals left
    out (one at the edges and gaps, none: NaN), exactly as ``np.nanmean`` over the two gives it:
    the same bits, signed zeros and infinities included; and a gap's neighbours take their one side."""
    import warnings

    from msdata.frames._motion import _mean_of_neighbours

    rng = np.random.default_rng(5)
    mid = rng.normal(size=(4000, 3))
    mid[rng.random(4000) < 0.05] = np.nan
    for value, share in ((-0.0, 0.05), (0.0, 0.05), (np.inf, 0.01)):
        mid[rng.random(mid.shape) < share] = value
    mid[10:13] = np.nan  # a gap: the sample inside it has no interval
    left = np.vstack([np.full((1, 3), np.nan), mid])
    right = np.vstack([mid, np.full((1, 3), np.nan)])
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        expected = np.nanmean(np.stack([left, right]), axis=0)
    got = _mean_of_neighbours(mid)
    assert got.shape == (4001, 3) and got.tobytes() == expected.tobytes()
    assert np.isnan(got[11:13]).all() and (got[10] == mid[9]).all() and (got[13] == mid[13]).all()
    assert (got[0] == mid[0]).all() and (got[-1] == mid[-1]).all()


def test_head_omega_from_gyro_is_rotated_by_the_mounting() -> None:
    t = np.arange(0, 5, 0.01)
    vf = compute_vehicle_frames(
        build_stream(
            name="v",
            t_s=t,
            acc=np.tile([0, 0, G], (t.size, 1)),
            quat=np.tile([0, 0, 0, 1.0], (t.size, 1)),
            reference_frame="ENU",
        )
    )
    mount = Rotation.from_euler("z", 90, degrees=True)  # head_from_sensor
    gyr = np.tile([0.0, 0.2, 0.0], (t.size, 1))
    hs = build_stream(
        name="h", t_s=t, gyr=gyr, quat=np.tile(mount.inv().as_quat(), (t.size, 1)), reference_frame="ENU"
    )
    hf = compute_head_frames(vf, hs, head_from_sensor=mount)
    assert hf.omega_source == "gyro"
    assert np.allclose(hf.omega, mount.apply([0.0, 0.2, 0.0]), atol=1e-12)
    assert np.allclose(roll_angle(hf.earth_from_head), 0.0, atol=1e-9)


# ---------------------------------------------------------------------- GIA in head axes
@settings(max_examples=30, deadline=None)
@given(phi=st.floats(-40.0, 40.0), a_y=st.floats(-5.0, 5.0), phi_v=st.floats(-5.0, 5.0))
def test_gia_in_head_axes(phi: float, a_y: float, phi_v: float) -> None:
    t = np.arange(0, 1, 0.01)
    n = t.size
    r_ev = Rotation.from_euler("x", phi_v, degrees=True)
    f_earth = np.array([0.0, a_y, G])
    f_v = r_ev.inv().apply(f_earth)
    vf = compute_vehicle_frames(
        build_stream(
            name="v",
            t_s=t,
            acc=np.tile(f_v, (n, 1)),
            quat=np.tile(r_ev.as_quat(), (n, 1)),
            reference_frame="ENU",
        )
    )
    r_eh = Rotation.from_euler("x", phi, degrees=True)
    hf = compute_head_frames(
        vf, build_stream(name="h", t_s=t, quat=np.tile(r_eh.as_quat(), (n, 1)), reference_frame="ENU")
    )
    assert np.allclose(
        hf.f, r_eh.inv().apply(f_earth), atol=1e-9
    )  # oracle: the specific force seen by the head
    # upright-at-rest check: a head rolled right side down by φ sees gravity with +y
    if a_y == 0.0:
        assert np.allclose(
            hf.f[0], [0.0, G * np.sin(np.radians(phi)), G * np.cos(np.radians(phi))], atol=1e-9
        )
    assert hf.f_source == "vehicle"


def test_gia_from_head_accelerometer() -> None:
    t = np.arange(0, 1, 0.01)
    n = t.size
    vf = compute_vehicle_frames(
        build_stream(
            name="v",
            t_s=t,
            acc=np.tile([0, 0, G], (n, 1)),
            quat=np.tile([0, 0, 0, 1.0], (n, 1)),
            reference_frame="ENU",
        )
    )
    hs = build_stream(name="h", t_s=t, quat=np.tile([0, 0, 0, 1.0], (n, 1)), reference_frame="ENU")
    mount = Rotation.from_euler("y", 90, degrees=True)
    acc = build_stream(name="a", t_s=t, acc=np.tile(mount.inv().apply([0.1, 0.2, G]), (n, 1)))
    hf = compute_head_frames(vf, hs, head_acc=acc, head_from_acc_sensor=mount, gia_source="head_acc")
    assert np.allclose(hf.f, [0.1, 0.2, G], atol=1e-9)
    assert hf.f_source == "head_acc"


# ---------------------------------------------------------------------- mounting from a still period
def _still_then_go(mount: Rotation, fs: float = 100.0, noise: float = 0.02, seed: int = 0) -> tuple:
    rng = np.random.default_rng(seed)
    t = np.arange(0, 20, 1 / fs)
    a_x = np.where((t > 6) & (t < 9), 2.0, 0.0)
    a_y = np.where(t > 10, 2.0 * np.sin(t), 0.0)
    f_body = np.column_stack([a_x, a_y, np.full_like(t, G)])
    f_body[:, 2] += np.where(t > 6, 0.3, 0.0) * rng.normal(size=t.size)  # road vibration while moving
    acc = mount.inv().apply(f_body) + noise * rng.normal(size=(t.size, 3))
    gyr = 0.002 * rng.normal(size=(t.size, 3))
    return t, acc, gyr


@settings(max_examples=25, deadline=None)
@given(roll=st.floats(-45, 45), pitch=st.floats(-45, 45), yaw=st.floats(-175, 175))
def test_estimate_mounting_recovers_rotation(roll: float, pitch: float, yaw: float) -> None:
    mount = Rotation.from_euler("ZYX", [yaw, pitch, roll], degrees=True)
    t, acc, gyr = _still_then_go(mount)
    est, findings = estimate_mounting(t, acc=acc, gyr=gyr, rate_hz=100.0)
    assert est.yaw_estimated
    assert (est.rotation() * mount.inv()).magnitude() < np.radians(0.5)
    assert est.still_s is not None and est.still_s[1] <= 6.1
    assert not [f for f in findings if f.severity != "info"]


def test_estimate_mounting_findings_missing_and_moving() -> None:
    t = np.arange(0, 10, 0.01)
    rng = np.random.default_rng(1)
    acc = np.column_stack([np.sin(3 * t), np.cos(2 * t), G + np.sin(5 * t)]) + 0.1 * rng.normal(
        size=(t.size, 3)
    )
    est, findings = estimate_mounting(t, acc=acc, rate_hz=100.0)
    assert [f.code for f in findings] == ["still_missing"]
    assert np.allclose(est.quat_xyzw, [0, 0, 0, 1])
    est, findings = estimate_mounting(t, acc=acc, rate_hz=100.0, still_s=(0.0, 3.0))
    assert "still_moving" in [f.code for f in findings]


def test_detect_still_finds_the_first_quiet_stretch() -> None:
    t = np.arange(0, 20, 0.01)
    acc = np.tile([0.0, 0.0, G], (t.size, 1))
    door = (t > 3) & (t < 4)
    acc[door, 0] += np.sin(20 * t[door])  # a door closing
    s = detect_still(t, acc, rate_hz=100.0)
    assert s is not None and s[0] == pytest.approx(0.0) and 2.3 < s[1] < 3.1
    acc[t < 2.5, 0] += np.sin(30 * t[t < 2.5])  # now too short before the door: the next stretch
    s = detect_still(t, acc, rate_hz=100.0)
    assert s is not None and 3.9 < s[0] < 4.7


def test_the_least_accelerated_stills_are_chosen_by_each_span_s_own_samples() -> None:
    """The stills kept (mean |f| within 0.03 m/s² of the quietest) are those a plain time mask picks,
    with times in order (found by bisection) and out of order, and with missing samples: a stop and a
    steady 1 m/s² stretch (|f| 0.05 m/s² above g) are both quiet, only the stop is kept."""
    from msdata.frames._stills import _least_accelerated

    rng = np.random.default_rng(3)
    t = np.arange(0, 30, 0.01)
    acc = np.tile([0.0, 0.0, G], (t.size, 1)) + 0.01 * rng.normal(size=(t.size, 3))
    acc[(t >= 10) & (t <= 14), 0] += 1.0  # steady speeding up: quiet, tilted, |f| above g
    acc[rng.random(t.size) < 0.05] = np.nan  # dropped samples
    spans = [(1.0, 4.0), (10.5, 13.5), (20.0, 22.0), (25.0, 25.005)]

    def reference(tt: np.ndarray, aa: np.ndarray) -> list[tuple[float, float]]:
        norms = []
        for a0, b0 in spans:
            sel = (tt >= a0) & (tt <= b0) & np.all(np.isfinite(aa), axis=1)
            norms.append(float(np.linalg.norm(aa[sel].mean(axis=0))) if sel.any() else np.inf)
        return [sp for sp, n in zip(spans, norms, strict=True) if n - min(norms) <= 0.03]

    kept = _least_accelerated(t, acc, spans, 0.03)
    assert kept == reference(t, acc) == [(1.0, 4.0), (20.0, 22.0), (25.0, 25.005)]
    order = rng.permutation(t.size)  # the same samples out of time order
    assert _least_accelerated(t[order], acc[order], spans, 0.03) == kept
    acc[(t >= 25.0) & (t <= 25.005)] = np.nan  # a span with no sample left: never the reference
    assert _least_accelerated(t, acc, spans, 0.03) == reference(t, acc) == kept[:2]


def test_orientation_only_mounting_uses_the_up_vector() -> None:
    mount = Rotation.from_euler("ZYX", [0, -7, 12], degrees=True)  # head_from_sensor, yaw 0
    t = np.arange(0, 6, 0.01)
    r_es = Rotation.from_quat(np.tile(mount.as_quat(), (t.size, 1)))  # earth_from_sensor, head upright
    up = r_es.inv().apply([0.0, 0.0, 1.0])
    est, findings = estimate_mounting(t, up_in_sensor=up, rate_hz=100.0)
    # the sensor's up maps onto the head's +z; the yaw about it is not observable (the smallest rotation
    # is taken: its yaw is small; the sensor is taken as facing forward)
    assert np.allclose(est.rotation().apply(up[0]), [0.0, 0.0, 1.0], atol=1e-9)
    assert (est.roll_deg, est.pitch_deg) == (pytest.approx(12.0, abs=0.2), pytest.approx(-7.0, abs=0.2))
    assert abs(est.yaw_deg) < 1.0 and not est.yaw_estimated
    assert [f.code for f in findings] == ["mounting_yaw"]


def _roll(r: Rotation) -> float:
    return float(np.asarray(roll_angle(r)).reshape(-1)[0])


@pytest.mark.parametrize("psi_deg", [10.0, 30.0])
def test_a_sensor_turned_on_the_head_scales_the_roll_by_cos_yaw(psi_deg: float) -> None:
    """What the mounting_yaw finding and docs/session.md say yaw 0 means for a sensor turned by ψ about
    the head's vertical: the roll it measures is about φ cos ψ + θ sin ψ (small tilts), 1.5 % less roll
    at 10°; the heading offset (an earth-side yaw) changes no roll."""
    phi, theta = np.radians(8.0), np.radians(-3.0)
    earth_from_head = Rotation.from_euler("ZYX", [35.0, np.degrees(theta), np.degrees(phi)], degrees=True)
    earth_from_sensor = earth_from_head * Rotation.from_euler("Z", psi_deg, degrees=True)
    psi = np.radians(psi_deg)
    measured = _roll(earth_from_sensor)
    assert measured == pytest.approx(phi * np.cos(psi) + theta * np.sin(psi), rel=0.02)
    assert _roll(earth_from_head) == pytest.approx(phi, abs=1e-12)
    offset = Rotation.from_euler("Z", 50.0, degrees=True)
    assert _roll(offset * earth_from_sensor) == pytest.approx(measured, abs=1e-12)
    pure = _roll(Rotation.from_euler("X", phi) * Rotation.from_euler("Z", psi))
    assert 1 - pure / phi == pytest.approx(1 - np.cos(psi), rel=0.05)  # 1.5 % at 10°, 13 % at 30°


def test_angular_velocity_is_nan_across_a_gap_only() -> None:
    t = np.concatenate([np.arange(0, 1, 0.01), np.arange(2, 3, 0.01)])
    rot = Rotation.from_rotvec(np.outer(t, [0.0, 0.4, 0.0]))
    om = angular_velocity_from_orientation(t, rot)
    assert np.allclose(om, [0.0, 0.4, 0.0], atol=1e-9)  # each side of the gap uses its own interval
    q = rot.as_quat()
    q[50] = np.nan
    om = angular_velocity_from_orientation(t, q)
    assert (
        np.isnan(om[50]).all()
        and np.allclose(om[49], [0.0, 0.4, 0.0])
        and np.allclose(om[51], [0.0, 0.4, 0.0])
    )


def test_where_limits_head_frames_without_changing_them() -> None:
    _t, _a_y, vf, hf = _turn(1, "driver")
    t = hf.t
    hs = build_stream(name="h", t_s=t, quat=hf.earth_from_head, reference_frame="ENU")
    full = compute_head_frames(vf, hs, heading_offset_rad=np.zeros(t.size))
    where = np.zeros(t.size, dtype=bool)
    where[500:900] = True
    part = compute_head_frames(vf, hs, heading_offset_rad=np.zeros(t.size), where=where)
    for name in ("roll_rad", "roll_rel_rad"):
        assert np.allclose(getattr(part, name)[where], getattr(full, name)[where], atol=1e-12)
        assert np.isnan(getattr(part, name)[~where]).all()
    assert np.allclose(part.f[where], full.f[where], atol=1e-12)
    assert np.allclose(part.omega[501:899], full.omega[501:899], atol=1e-9)


def test_mounting_of_a_real_bag_mounted_y_up(realdata: Path) -> None:
    """robot_localization test1.bag: /imu/data reads ≈ (0.54, 9.61, 0.21) at rest (mounted y up)."""
    from msdata.io import load_stream

    s = load_stream(realdata / "ros1-robot_localization" / "test1.bag", "/imu/data")
    est, findings = estimate_mounting(s.t, acc=s.acc, gyr=s.gyr, rate_hz=s.rate_hz)
    assert est.still_s is not None
    sel = (s.t >= est.still_s[0]) & (s.t <= est.still_s[1])
    up = est.rotation().apply(np.mean(s.acc[sel], axis=0))
    assert np.degrees(np.arccos(up[2] / np.linalg.norm(up))) < 0.5  # gravity now on +z
    assert est.roll_deg == pytest.approx(90.0, abs=5.0)
    assert not [f for f in findings if f.code in ("still_missing", "still_moving")]
