"""Clock alignment and resampling: known offsets and drifts recovered, gaps, filters, SLERP."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from msdata import build_stream
from msdata.align import (
    apply_clock,
    estimate_clock,
    estimate_offset,
    make_grid,
    normalized_xcorr,
    resample,
    shared_signal,
)
from msdata.session import ClockSpec

FS = 100.0


def _smooth_noise(n: int, seed: int, width: int = 40) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.convolve(rng.normal(size=n + width), np.hanning(width), "same")[:n]


def _vehicle_and_head(
    T: float, offset_s: float, drift_ppm: float, *, head_rate: float = 180.0, seed: int = 1
) -> tuple:
    """Vehicle with a random smooth yaw; head sensor (orientation only) on its own clock.

    Head samples at own times τ correspond to vehicle times τ + offset + drift·1e-6·(τ − τ₀).
    """
    t = np.arange(0.0, T, 1 / FS)
    psi = np.cumsum(0.3 * _smooth_noise(t.size, seed) / 10) / FS * 10
    rot_v = Rotation.from_euler("ZYX", np.column_stack([psi, 0 * t, 0.01 * np.sin(t)]))
    inc = (rot_v[:-1].inv() * rot_v[1:]).as_rotvec() * FS
    gyr = np.vstack([inc[:1], 0.5 * (inc[1:] + inc[:-1]), inc[-1:]])
    acc = rot_v.inv().apply(np.tile([0.0, 0.0, 9.81], (t.size, 1)))
    veh = build_stream(name="veh", t_s=t, acc=acc, gyr=gyr, quat=rot_v.as_quat(), reference_frame="ENU")
    tau = np.arange(0.0, T - 2 * abs(offset_s) - 5.0, 1 / head_rate) + 3.0
    t_true = tau + offset_s + drift_ppm * 1e-6 * (tau - tau[0])
    psi_h = np.interp(t_true, t, psi) + 0.7  # another heading reference
    rot_h = Rotation.from_euler("ZYX", np.column_stack([psi_h, 0.1 + 0 * tau, -0.05 * np.sin(2 * tau)]))
    head = build_stream(name="head", t_s=tau, quat=rot_h.as_quat(), reference_frame="ENU")
    return veh, head, tau, t_true


# ---------------------------------------------------------------------- cross-correlation core
def test_normalized_xcorr_is_pearson_at_every_lag() -> None:
    rng = np.random.default_rng(3)
    x = _smooth_noise(400, 4)
    y = np.roll(x, 5) + 0.3 * rng.normal(size=400)
    x[[10, 50, 51]] = np.nan
    y[[200, 333]] = np.nan
    lags, r = normalized_xcorr(x, y, 12)
    for L, rl in zip(lags, r, strict=True):
        a = x[: x.size - L] if L >= 0 else x[-L:]
        b = y[L:] if L >= 0 else y[: y.size + L]
        ok = np.isfinite(a) & np.isfinite(b)
        assert rl == pytest.approx(np.corrcoef(a[ok], b[ok])[0, 1], abs=1e-9)
    assert lags[np.nanargmax(r)] == 5


@settings(max_examples=25, deadline=None)
@given(offset=st.floats(-4.0, 4.0), seed=st.integers(0, 1000))
def test_estimate_offset_recovers_a_shift(offset: float, seed: int) -> None:
    t = np.arange(0, 90, 1 / FS)
    x = _smooth_noise(t.size, seed)
    ts = np.arange(0, 80, 1 / 60.0) + 5.0  # another rate
    xs = np.interp(ts + offset, t, x)  # the stream's event at ts happens at ts + offset
    off, q = estimate_offset(t, x, ts, xs, rate_hz=FS, max_lag_s=5.0)
    assert abs(off - offset) < 1 / FS
    assert q > 0.95


# ---------------------------------------------------------------------- clocks
@pytest.mark.parametrize(("offset", "drift"), [(2.345, 40.0), (-1.25, -60.0), (0.4, 0.0)], ids=str)
def test_xcorr_recovers_offset_and_drift_within_one_sample(offset: float, drift: float) -> None:
    veh, head, _tau, t_true = _vehicle_and_head(900.0, offset, drift)
    est, findings = estimate_clock(veh, head, ClockSpec(method="xcorr", max_lag_s=5.0, drift=True))
    assert est.signal == "yaw_rate"
    assert est.ok and est.quality is not None and est.quality > 0.9
    assert est.n_windows >= 10
    mapped = apply_clock(head, veh.epoch_ns, est.offset_s, est.drift_ppm)
    assert np.max(np.abs(mapped.t - t_true)) < 1 / FS  # within one 100 Hz sample everywhere
    assert est.drift_ppm == pytest.approx(drift, abs=5.0)
    assert not [f for f in findings if f.severity in ("warning", "error")]


def test_xcorr_without_drift_on_a_short_recording() -> None:
    veh, head, _tau, _t_true = _vehicle_and_head(120.0, -0.83, 0.0)
    est, _ = estimate_clock(veh, head, ClockSpec(method="xcorr", max_lag_s=3.0))  # drift "auto": < 300 s
    assert est.n_windows == 0 and est.drift_ppm == 0.0
    assert abs(est.offset_s - (-0.83)) < 1 / FS


def test_xcorr_on_acceleration_norm_of_a_tilted_head_accelerometer() -> None:
    rng = np.random.default_rng(5)
    t = np.arange(0, 200, 1 / FS)
    a_lat = 2.0 * _smooth_noise(t.size, 6, 80)
    f_v = np.column_stack([0.3 * _smooth_noise(t.size, 7, 80), a_lat, 9.81 + 0.2 * _smooth_noise(t.size, 8)])
    veh = build_stream(name="veh", t_s=t, acc=f_v)
    # head accelerometer: mounted rotated, head tilting, own clock 1.6 s behind, 50 Hz, noisy
    ts = np.arange(5, 190, 1 / 50.0)
    tilt = Rotation.from_euler("xyz", [20, -10, 75], degrees=True) * Rotation.from_euler(
        "x", 0.2 * np.sin(0.5 * ts)[:, None]
    )
    f_true = np.column_stack([np.interp(ts + 1.6, t, f_v[:, j]) for j in range(3)])
    acc = tilt.inv().apply(f_true) + 0.05 * rng.normal(size=(ts.size, 3))
    head = build_stream(name="waa", t_s=ts, acc=acc)
    est, _ = estimate_clock(veh, head, ClockSpec(method="xcorr", signal="acc", max_lag_s=4.0))
    assert est.signal == "acc"
    assert abs(est.offset_s - 1.6) < 1 / FS


def test_poor_correlation_is_a_finding_and_keeps_the_guess() -> None:
    rng = np.random.default_rng(9)
    t = np.arange(0, 100, 1 / FS)
    veh = build_stream(name="veh", t_s=t, gyr=rng.normal(size=(t.size, 3)))
    head = build_stream(name="h", t_s=t, gyr=rng.normal(size=(t.size, 3)))
    est, findings = estimate_clock(veh, head, ClockSpec(method="xcorr", max_lag_s=2.0, offset_s=0.5))
    assert not est.ok
    assert est.offset_s == 0.5
    assert [f.code for f in findings] == ["clock_poor"]
    assert findings[0].severity == "error"


def test_known_start_and_shared_clocks() -> None:
    t = np.arange(0, 10, 0.01)
    veh = build_stream(
        name="v",
        t_ns=(np.arange(t.size) * 10_000_000 + 5_000_000_000).astype(np.int64),
        acc=np.ones((t.size, 3)),
    )
    dev = build_stream(name="d", t_s=np.arange(0, 8, 0.02) + 100.0, acc=np.ones((400, 3)))
    e1, _ = estimate_clock(veh, dev, ClockSpec(method="known", offset_s=0.25, drift_ppm=100.0))
    assert (e1.offset_s, e1.drift_ppm) == (0.25, 100.0)
    m = apply_clock(dev, veh.epoch_ns, e1.offset_s, e1.drift_ppm)
    tau = dev.t - 5.0  # the device epoch is 0, the vehicle epoch 5 s
    assert np.allclose(m.t, tau + 0.25 + 100e-6 * (tau - tau[0]), atol=1e-12)
    assert m.epoch_ns == veh.epoch_ns
    assert "offset +0.250000 s" in m.log[-1]
    e2, _ = estimate_clock(veh, dev, ClockSpec(method="start", offset_s=0.1))
    assert apply_clock(dev, veh.epoch_ns, e2.offset_s).t[0] == pytest.approx(veh.t[0] + 0.1)
    e3, _ = estimate_clock(veh, dev, ClockSpec())
    assert e3.method == "shared" and e3.offset_s == 0.0


def test_shared_yaw_rate_is_mounting_independent() -> None:
    t = np.arange(0, 20, 0.01)
    w = np.column_stack([0.1 * np.sin(t), 0.05 * np.cos(2 * t), 0.3 * np.sin(0.7 * t)])  # earth frame
    rot = Rotation.from_rotvec(np.cumsum(w, axis=0) * 0.01)  # approximately integrated, only shape matters
    mount = Rotation.from_euler("xyz", [30, 50, -100], degrees=True)
    s1 = build_stream(name="a", t_s=t, quat=rot.as_quat(), reference_frame="ENU")
    s2 = build_stream(name="b", t_s=t, quat=(rot * mount).as_quat(), reference_frame="ENU")
    ned = Rotation.from_matrix([[0, 1, 0], [1, 0, 0], [0, 0, -1]])  # ned_from_enu
    s3 = build_stream(name="c", t_s=t, quat=(ned * rot * mount).as_quat(), reference_frame="NED")
    _, y1 = shared_signal(s1, "yaw_rate")
    _, y2 = shared_signal(s2, "yaw_rate")
    _, y3 = shared_signal(s3, "yaw_rate")
    assert np.allclose(y1, y2, atol=1e-9)
    assert np.allclose(y1, y3, atol=1e-9)


# ---------------------------------------------------------------------- resampling
def test_make_grid_is_integer_multiples() -> None:
    g = make_grid(0.013, 1.0, 100.0)
    assert g[0] == pytest.approx(0.02) and g[-1] == pytest.approx(1.0)
    assert np.allclose(g * 100, np.round(g * 100))


def test_upsampling_is_linear_and_slerp() -> None:
    t = np.arange(0, 5, 1 / 40.0)
    acc = np.column_stack([np.sin(t), np.cos(t), t])
    rot = Rotation.from_rotvec(np.column_stack([0.3 * t, 0.1 * np.sin(t), 0.2 * t]))
    s = build_stream(name="s", t_s=t, acc=acc, quat=rot.as_quat(), reference_frame="ENU")
    g = make_grid(t[0], t[-1], 100.0)
    r = resample(s, g)
    assert np.allclose(r.acc[:, 0], np.interp(g, t, acc[:, 0]))
    ref = Slerp(t, rot)(g)
    assert np.max((Rotation.from_quat(r.quat) * ref.inv()).magnitude()) < 1e-9
    assert "without filter" in r.log[-1]


def test_gaps_short_interpolated_long_masked() -> None:
    t = np.arange(0, 10, 0.01)
    keep = np.ones(t.size, dtype=bool)
    keep[200:205] = False  # 0.06 s lost packets
    keep[500:550] = False  # 0.51 s gap
    s = build_stream(name="s", t_s=t[keep], acc=np.column_stack([t, t, t])[keep])
    g = make_grid(0, 9.99, 100.0)
    r = resample(s, g, max_gap_s=0.1)
    assert np.allclose(r.acc[200:205, 0], g[200:205])  # interpolated
    assert np.isnan(r.acc[500:550]).all()  # masked
    assert np.isfinite(r.acc[:500]).all() and np.isfinite(r.acc[550:]).all()
    codes = {f.code: f for f in r.findings}
    assert codes["gap_interpolated"].count == 1 and codes["gap_masked"].count == 1
    assert codes["gap_masked"].severity == "warning"


def test_a_gap_every_channel_shares_counts_once() -> None:
    """A lost packet is a gap of acc, gyr and the orientation alike: one gap, not three (the counts were
    summed over the channels); a gap of one channel only is a gap of its own; a gap between two target
    samples masks nothing and is not reported (a further source resampled at the first's samples)."""
    t = np.arange(0, 10, 0.01)
    keep = np.ones(t.size, dtype=bool)
    keep[200:203] = False  # 0.04 s: bridged
    keep[500:550] = False  # 0.51 s: masked
    n = int(keep.sum())
    gyr = np.zeros((n, 3))
    gyr[700:720] = np.nan  # 0.21 s of the gyro alone
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    s = build_stream(name="s", t_s=t[keep], acc=np.ones((n, 3)), gyr=gyr, quat=quat)
    r = resample(s, make_grid(0, 9.99, 100.0), max_gap_s=0.1)
    codes = {f.code: f for f in r.findings}
    assert codes["gap_interpolated"].count == 1 and "1 gap up to 0.1 s" in codes["gap_interpolated"].message
    assert codes["gap_masked"].count == 2 and "(0.72 s in total)" in codes["gap_masked"].message
    # at the stream's own sample times its time gaps hold no target sample: only the gyro's NaN stretch
    # (whose times are targets) is masked
    (masked,) = [f for f in resample(s, np.asarray(s.t), max_gap_s=0.1).findings if f.code == "gap_masked"]
    assert masked.count == 1 and "(0.21 s in total)" in masked.message


def test_downsampling_filter_passes_band_and_stops_alias() -> None:
    t = np.arange(0, 20, 1 / 400.0)
    low = np.sin(2 * np.pi * 5 * t)
    high = np.sin(2 * np.pi * 190 * t)  # would alias to 10 Hz at 100 Hz without the filter
    s = build_stream(name="s", t_s=t, acc=np.column_stack([low, high, low + high]))
    g = make_grid(1, 19, 100.0)
    r = resample(s, g)
    assert np.max(np.abs(r.acc[:, 0] - np.sin(2 * np.pi * 5 * g))) < 0.02
    assert np.max(np.abs(r.acc[:, 1])) < 0.01
    assert "Butterworth order 4 at 40 Hz" in r.log[-1]


@settings(max_examples=20, deadline=None)
@given(rv=st.lists(st.floats(-3, 3), min_size=3, max_size=3), rate=st.sampled_from([50.0, 100.0, 180.0]))
def test_resampling_onto_own_grid_and_constant_rotation(rv: list[float], rate: float) -> None:
    t = np.arange(0, 2, 1 / rate)
    q = np.tile(Rotation.from_rotvec(rv).as_quat(), (t.size, 1))
    s = build_stream(name="s", t_s=t, quat=q, reference_frame="ENU")
    r = resample(s, make_grid(0, t[-1], 100.0))
    ang = (Rotation.from_quat(r.quat) * Rotation.from_rotvec(rv).inv()).magnitude()
    assert np.max(ang) < 1e-6


def test_orientation_where_matches_the_full_resampling() -> None:
    t = np.arange(0, 10, 1 / 180.0) + 0.0037
    rot = Rotation.from_rotvec(np.column_stack([0.3 * np.sin(t), 0.1 * t, 0.2 * np.cos(0.5 * t)]))
    s = build_stream(name="s", t_s=t, quat=rot.as_quat(), reference_frame="ENU")
    g = make_grid(0.1, 9.9, 100.0)
    where = np.zeros(g.size, dtype=bool)
    where[100:300] = True
    where[::50] = True
    full = resample(s, g)
    part = resample(s, g, orientation_where=where)
    assert np.allclose(part.quat[where], full.quat[where], atol=1e-12)
    assert np.isnan(part.quat[~where]).all()


def test_samples_on_the_grid_are_taken_unchanged() -> None:
    t = np.arange(0, 5, 0.01)
    rot = Rotation.from_rotvec(np.column_stack([0.3 * t, 0 * t, 0 * t]))
    s = build_stream(name="s", t_s=t, quat=rot.as_quat(), reference_frame="ENU")
    r = resample(s, make_grid(0, 4.99, 100.0))
    assert np.array_equal(r.quat, s.quat)


def test_a_periodic_signal_gives_an_ambiguity_finding() -> None:
    t = np.arange(0, 120, 1 / FS)
    x = np.sin(2 * np.pi * 0.3 * t)  # a pure slalom: peaks every 3.33 s
    veh = build_stream(name="veh", t_s=t, gyr=np.column_stack([0 * t, 0 * t, x]))
    head = build_stream(name="h", t_s=t[:-500], gyr=np.column_stack([0 * t, 0 * t, x])[500:])
    est, findings = estimate_clock(veh, head, ClockSpec(method="xcorr", max_lag_s=8.0))
    assert "clock_ambiguous" in [f.code for f in findings]
    # a non-periodic signal of the same kind is not ambiguous
    y = _smooth_noise(t.size, 2)
    veh = build_stream(name="veh", t_s=t, gyr=np.column_stack([0 * t, 0 * t, y]))
    head = build_stream(name="h", t_s=t[:-500], gyr=np.column_stack([0 * t, 0 * t, y])[500:])
    est, findings = estimate_clock(veh, head, ClockSpec(method="xcorr", max_lag_s=8.0))
    assert abs(est.offset_s - 5.0) < 1 / FS and not findings  # the head's clock is 5 s ahead


# ------------------------------------------------------------------------------ logs without vertical
def _lateral_logs(offset_s: float, *, T: float = 120.0) -> tuple:
    """A vehicle IMU (full acc, gyro) and a CAN export of the same car (a_x, a_y in vehicle axes, no
    vertical, speed), the CAN's events ``offset_s`` later on the vehicle clock."""
    t = np.arange(0.0, T, 1 / FS)
    a_y = 2.0 * _smooth_noise(t.size, 5, 200)
    a_x = 1.5 * _smooth_noise(t.size, 6, 300)
    v = 10.0 + np.cumsum(a_x) / FS
    veh = build_stream(
        name="v",
        t_s=t,
        acc=np.column_stack([a_x, a_y, np.full(t.size, 9.81)]),
        gyr=np.column_stack([0 * t, 0 * t, a_y / v]),
        extras={"speed": v},
    )
    tc = np.arange(0.0, T - 10.0, 1 / 20.0)  # the CAN's own clock
    at = tc + offset_s
    can = build_stream(
        name="can",
        t_s=tc,
        acc=np.column_stack([np.interp(at, t, a_x), np.interp(at, t, a_y), np.full(tc.size, np.nan)]),
        extras={"speed": np.interp(at, t, v)},
    )
    return veh, can


@pytest.mark.parametrize("signal", ["a_y", "speed", "auto"])
def test_clock_of_a_log_without_vertical_structure(signal: str) -> None:
    """|f| needs all three axes: a CAN log with only a_x, a_y aligns on a_y or on the speed; 'auto' falls
    back from |f| to a_y and says so."""
    veh, can = _lateral_logs(2.37)
    est, fnd = estimate_clock(
        veh, can, ClockSpec(method="xcorr", signal=signal, max_lag_s=5.0), rate_hz=FS, default_signal="acc"
    )
    assert est.offset_s == pytest.approx(2.37, abs=0.02) and est.quality is not None and est.quality > 0.98
    assert est.signal == ("a_y" if signal == "auto" else signal)
    codes = {f.code: f for f in fnd}
    if signal == "auto":
        assert (
            codes["clock_signal"].severity == "info"
            and "axis z not recorded" in codes["clock_signal"].message
        )
    assert "clock_lag_at_edge" not in codes
    with pytest.raises(Exception, match="acceleration axis z not recorded"):
        shared_signal(can, "acc")


def test_a_mounting_text_other_than_the_estimate_is_refused() -> None:
    """``body_from_sensor`` takes a rotation, ``None`` or :data:`msdata.session.MOUNTING_ESTIMATE` (a
    mounting still to be estimated); any other text is a ParameterError naming it, not an estimate."""
    from msdata.errors import ParameterError
    from msdata.session import MOUNTING_ESTIMATE

    t = np.arange(0.0, 20.0, 0.01)
    acc = np.column_stack([np.zeros(t.size), np.sin(t), np.full(t.size, 9.81)])
    s = build_stream(name="phone", t_s=t, acc=acc, gyr=np.column_stack([np.zeros((t.size, 2)), np.cos(t)]))
    _, y = shared_signal(s, "a_y", body_from_sensor=MOUNTING_ESTIMATE)
    assert np.allclose(np.abs(y), np.abs(np.sin(t)), atol=0.1)
    with pytest.raises(ParameterError, match=r"body_from_sensor.*found 'estimated'"):
        shared_signal(s, "a_y", body_from_sensor="estimated")


def _flipped_y(can):  # type: ignore[no-untyped-def]
    """The CAN log as a landscape phone sees it: its own y axis points right (y and x negated: a
    sensor turned 180° about its vertical)."""
    acc = np.asarray(can.acc).copy()
    acc[:, :2] *= -1.0
    return build_stream(name="phone", t_s=can.t, acc=acc)


def test_an_inverted_lateral_axis_still_gives_the_clock() -> None:
    """The sensor's own y axis points right (mounting still to be estimated): the search maximises |r|,
    finds the true offset with the full correlation, and says so in an info finding; with a given
    mounting that leaves y pointing right, the same is a warning naming the mounting."""
    from scipy.spatial.transform import Rotation

    veh, can = _lateral_logs(2.37)
    phone = _flipped_y(can)
    spec = ClockSpec(method="xcorr", signal="a_y", max_lag_s=5.0)
    est, fnd = estimate_clock(veh, phone, spec, rate_hz=FS)
    assert est.offset_s == pytest.approx(2.37, abs=0.02) and est.ok
    assert est.quality is not None and est.quality > 0.98
    (inv,) = [f for f in fnd if f.code == "clock_sign_inverted"]
    assert inv.severity == "info" and "r = -1.00" in inv.message and "clock_poor" not in {f.code for f in fnd}
    est, fnd = estimate_clock(veh, phone, spec, rate_hz=FS, mountings=(None, Rotation.identity()))
    (inv,) = [f for f in fnd if f.code == "clock_sign_inverted"]
    assert inv.severity == "warning" and "check the mounting" in inv.message
    assert est.offset_s == pytest.approx(2.37, abs=0.02)
    # the same stream the right way round: no finding
    _, fnd = estimate_clock(veh, can, spec, rate_hz=FS)
    assert "clock_sign_inverted" not in {f.code for f in fnd}


def test_an_inverted_yaw_rate_is_a_warning_and_a_norm_is_never_inverted() -> None:
    t = np.arange(0, 120, 1 / FS)
    y = _smooth_noise(t.size, 2)
    veh = build_stream(name="veh", t_s=t, gyr=np.column_stack([0 * t, 0 * t, y]))
    head = build_stream(name="h", t_s=t[:-500], gyr=np.column_stack([0 * t, 0 * t, -y])[500:])
    est, fnd = estimate_clock(veh, head, ClockSpec(method="xcorr", signal="yaw_rate", max_lag_s=8.0))
    assert abs(est.offset_s - 5.0) < 1 / FS
    (inv,) = [f for f in fnd if f.code == "clock_sign_inverted"]
    assert inv.severity == "warning" and "sensor_axes" in inv.message
    # |f| cannot be inverted: an anti-correlated norm stays a poor estimate
    a = 9.81 + 0.5 * y
    veh = build_stream(name="veh", t_s=t, acc=np.column_stack([0 * t, 0 * t, a]))
    head = build_stream(name="h", t_s=t, acc=np.column_stack([0 * t, 0 * t, 19.62 - a]))
    est, fnd = estimate_clock(veh, head, ClockSpec(method="xcorr", signal="acc", max_lag_s=8.0))
    codes = {f.code for f in fnd}
    assert "clock_sign_inverted" not in codes and "clock_poor" in codes


def test_a_slalom_negative_lobe_does_not_win_the_unsigned_search() -> None:
    """A periodic yaw rate has a negative lobe half a period from its peak, nearly as large: the
    unsigned search keeps the positive peak (the true offset), not the lobe."""
    t = np.arange(0, 120, 1 / FS)
    x = np.sin(2 * np.pi * 0.3 * t) + 0.05 * _smooth_noise(t.size, 3)
    veh = build_stream(name="veh", t_s=t, gyr=np.column_stack([0 * t, 0 * t, x]))
    head = build_stream(name="h", t_s=t[:-150], gyr=np.column_stack([0 * t, 0 * t, x])[150:])
    est, fnd = estimate_clock(veh, head, ClockSpec(method="xcorr", signal="yaw_rate", max_lag_s=2.0))
    assert abs(est.offset_s - 1.5) < 2 / FS and "clock_sign_inverted" not in {f.code for f in fnd}


def test_a_lag_at_the_edge_of_the_search_range_is_a_finding() -> None:
    """The true offset (5.3 s) lies just outside ±5 s: the correlation still rises toward it, the best
    lag sits at the edge with a good peak, and only the edge finding says the estimate is wrong."""
    veh, can = _lateral_logs(5.3)
    est, fnd = estimate_clock(veh, can, ClockSpec(method="xcorr", signal="a_y", max_lag_s=5.0), rate_hz=FS)
    (edge,) = [f for f in fnd if f.code == "clock_lag_at_edge"]
    assert edge.severity == "warning" and "±5 s" in edge.message
    assert est.offset_s == pytest.approx(5.0, abs=0.02) and est.quality is not None and est.quality > 0.5
    # with room to find it, no finding and the right offset
    est, fnd = estimate_clock(veh, can, ClockSpec(method="xcorr", signal="a_y", max_lag_s=8.0), rate_hz=FS)
    assert est.offset_s == pytest.approx(5.3, abs=0.02) and "clock_lag_at_edge" not in {f.code for f in fnd}


def test_resampling_keeps_unrecorded_axes_apart() -> None:
    """A blank vertical axis stays NaN and the recorded ones stay whole through resampling (also when
    downsampling), and a gap in a recorded axis masks only the grid points inside it."""
    t = np.arange(0.0, 10.0, 1 / 200.0)
    acc = np.column_stack([np.sin(t), np.cos(t), np.full(t.size, np.nan)])
    acc[1000:1100, :2] = np.nan  # a 0.5 s hole in the recorded axes
    s = build_stream(name="can", t_s=t, acc=acc)
    g = resample(s, make_grid(0.0, t[-1], FS), max_gap_s=0.1)
    assert g.acc is not None and np.isnan(g.acc[:, 2]).all()
    hole = (g.t > 5.0) & (g.t < 5.5)
    assert np.isnan(g.acc[hole, :2]).all()
    ok = np.abs(g.t - 5.25) > 0.5
    ok &= (g.t > 0.1) & (g.t < 9.8)
    np.testing.assert_allclose(g.acc[ok, 0], np.sin(g.t[ok]), atol=1e-3)
    np.testing.assert_allclose(g.acc[ok, 1], np.cos(g.t[ok]), atol=1e-3)
