"""The drive pipeline (msdata.pipeline) on hand-made frames and on synthetic drives written to disk.

The synthetic drive: the car stands still for 5 s, accelerates forward, then slaloms three times
(a_y = A sin(2π f (t − a)) over 6 half periods from each start a) at constant speed, with road
vibration while it moves; the head sensors (InterSense-like, NED / FRD, their own drifting heading and a
1.7 s clock offset) show a driver tilting into the curve (φ_h = −0.03 a_y) and a passenger rolling
passively with the car, 0.3 s late.
"""

from __future__ import annotations

import math
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.ndimage import uniform_filter1d
from scipy.spatial.transform import Rotation
from svc_reference import reference_exposure

from msdata import build_stream
from msdata.frames import HeadFrames, VehicleFrames
from msdata.pipeline import DriveOptions, analyse_drive, resolve_options
from msdata.pipeline.frames import gravity_in_head
from msdata.pipeline.run_metrics import measure_run
from msdata.schema import HEAD_INPUT_COLUMNS, drive_columns, metric_columns, msi_column
from msdata.segment import RunSegment
from msdata.session import load_session

G = 9.80665
FS = 100.0
SETS = ["wada2018", "wada2018_driver"]


# ---------------------------------------------------------------------- one run, hand-made frames
def _frames(phi_h: np.ndarray, a_y: np.ndarray, t: np.ndarray) -> tuple[VehicleFrames, HeadFrames]:
    n = t.size
    acc = np.column_stack([np.zeros(n), a_y, np.full(n, G)])
    ident = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    vf = VehicleFrames(t, ident, acc, np.zeros((n, 3)), np.zeros(n))
    q = Rotation.from_euler("x", phi_h[:, None]).as_quat()
    hf = HeadFrames(
        t,
        q,
        q,
        phi_h,
        phi_h,
        np.zeros((n, 3)),
        acc,
        np.zeros(n),
        omega_source="orientation",
        f_source="vehicle",
    )
    return vf, hf


def test_run_metrics_of_a_driver_tilting_into_the_curve() -> None:
    t = np.arange(0, 60, 1 / FS)
    f, amp, gain = 0.21, 2.6, np.radians(1.5)  # 1.5° per m/s², toward the centre
    a_y = amp * np.sin(2 * np.pi * f * t)
    vf, hf = _frames(-gain * a_y, a_y, t)
    seg = RunSegment(1, 10.0, 10.0 + 10 / f, "windows", 20, f, 0.0)
    vals, sig, findings, ok = measure_run(vf, hf, gravity_in_head(hf.earth_from_head, G), seg, DriveOptions())
    assert ok and not findings
    assert vals["rms_head_roll_deg"] == pytest.approx(math.degrees(gain) * amp / math.sqrt(2), rel=1e-3)
    assert vals["rms_head_roll_demeaned_deg"] == pytest.approx(vals["rms_head_roll_deg"], rel=1e-3)
    assert vals["corr_lat_acc_head_roll"] == pytest.approx(-1.0, abs=1e-9)
    assert vals["xcorr_peak"] == pytest.approx(-1.0, abs=1e-6)
    assert vals["xcorr_lag_s"] == pytest.approx(0.0, abs=0.5 / FS)
    assert vals["rms_lat_acc_m_s2"] == pytest.approx(amp / math.sqrt(2), rel=1e-3)
    assert vals["duration_s"] == pytest.approx(10 / f, abs=1 / FS)
    assert sig["t_run_s"].iloc[0] == 0.0 and len(sig) == pytest.approx(10 / f * FS, abs=2)
    # gravity in head axes: a head rolled by φ sees (0, g sin φ, g cos φ)
    phi = np.radians(sig["head_roll_deg"].to_numpy())
    g = sig[list(HEAD_INPUT_COLUMNS["g"])].to_numpy()
    np.testing.assert_allclose(g, np.column_stack([0 * phi, G * np.sin(phi), G * np.cos(phi)]), atol=1e-9)


def test_run_window_is_inclusive_at_both_edges() -> None:
    """Samples exactly on start_s and end_s belong to the run (an exclusive end would drop one)."""
    t = np.arange(0, 20, 1 / FS)
    vf, hf = _frames(0.01 * np.sin(t), np.sin(t), t)
    seg = RunSegment(1, 5.0, 9.0, "windows", 2, 0.16, 0.0)
    _vals, sig, _f, _ok = measure_run(vf, hf, gravity_in_head(hf.earth_from_head, G), seg, DriveOptions())
    assert sig["t_s"].iloc[0] == pytest.approx(5.0) and sig["t_s"].iloc[-1] == pytest.approx(9.0)
    assert len(sig) == 401


def test_low_head_coverage_leaves_head_metrics_empty() -> None:
    t = np.arange(0, 20, 1 / FS)
    a_y = np.sin(t)
    phi = 0.01 * a_y
    phi[: t.size // 2] = np.nan
    vf, hf = _frames(phi, a_y, t)
    seg = RunSegment(1, 0.0, 19.99, "whole", 5, 0.16, 0.0)
    vals, _sig, findings, ok = measure_run(
        vf, hf, gravity_in_head(hf.earth_from_head, G), seg, DriveOptions()
    )
    assert not ok and math.isnan(vals["rms_head_roll_deg"]) and math.isnan(vals["rms_head_roll_demeaned_deg"])
    assert vals["rms_lat_acc_m_s2"] == pytest.approx(float(np.sqrt(np.mean(a_y**2))))
    assert [f.code for f in findings] == ["head_coverage"]


@pytest.mark.parametrize(("n_masked", "ok"), [(200, True), (201, False)], ids=["at-limit", "below"])
def test_head_coverage_limit_is_inclusive(n_masked: int, ok: bool) -> None:
    """``min_coverage`` is the smallest valid fraction that still counts: 1800 of 2000 samples valid is
    exactly 0.9 (the default) and gives head metrics, one sample fewer does not."""
    t = np.arange(0, 20, 1 / FS)
    a_y = np.sin(t)
    phi = 0.01 * a_y
    phi[:n_masked] = np.nan
    vf, hf = _frames(phi, a_y, t)
    seg = RunSegment(1, 0.0, 19.99, "whole", 5, 0.16, 0.0)
    vals, _sig, findings, usable = measure_run(
        vf, hf, gravity_in_head(hf.earth_from_head, G), seg, DriveOptions()
    )
    assert vals["head_coverage"] == (t.size - n_masked) / t.size
    assert usable is ok
    assert math.isfinite(vals["rms_head_roll_deg"]) is ok
    assert ("head_coverage" in [f.code for f in findings]) is not ok


def test_a_head_fixed_to_the_car_has_no_relative_correlation() -> None:
    t = np.arange(0, 30, 1 / FS)
    a_y = 2.0 * np.sin(2 * np.pi * 0.3 * t)
    phi_v = 0.01 * a_y
    vf, hf = _frames(phi_v, a_y, t)
    rel = np.full(t.size, 0.0) + 1e-17 * np.sin(7 * t)  # relative roll: constant up to rounding
    hf = HeadFrames(
        hf.t,
        hf.earth_from_head,
        hf.vehicle_from_head,
        phi_v,
        rel,
        hf.omega,
        hf.f,
        hf.heading_offset_rad,
        "orientation",
        "vehicle",
    )
    seg = RunSegment(1, 2.0, 28.0, "windows", 12, 0.3, 0.0)
    vals, _sig, findings, ok = measure_run(
        vf,
        hf,
        gravity_in_head(hf.earth_from_head, G),
        seg,
        DriveOptions(),
        drive="d",
        run=1,
        role="passenger",
    )
    assert ok and math.isnan(vals["corr_lat_acc_head_roll_rel"])
    assert vals["corr_lat_acc_head_roll"] == pytest.approx(1.0)
    (f,) = [f for f in findings if f.code == "correlation_undefined"]
    assert (f.drive, f.run, f.role) == ("d", 1, "passenger") and "relative" in f.message


def _harmonic_slalom_run(c_head: float, *, f: float = 0.37, lag_s: float = 0.5) -> tuple[Any, ...]:
    """A hard slalom whose left and right curves differ (a_y = A (sin ωt + 0.2 sin 2ωt)) and a head that
    follows the fundamental ``lag_s`` late with the second harmonic inverted (c_head): within ±1 s the
    lobe half a period earlier, with the opposite sign, has the larger |r| (tests/test_metrics.py gives
    the closed form)."""
    t = np.arange(0, 70, 1 / FS)
    w = 2 * np.pi * f
    a_y = 2.5 * (np.sin(w * t) + 0.2 * np.sin(2 * w * t))
    phi = np.radians(2.0) * (np.sin(w * (t - lag_s)) - c_head * np.sin(2 * w * (t - lag_s)))
    vf, hf = _frames(phi, a_y, t)
    seg = RunSegment(1, 5.0, 5.0 + 20 / f, "windows", 40, f, 0.0)
    return vf, hf, gravity_in_head(hf.earth_from_head, G), seg


def test_the_lag_is_searched_within_a_quarter_period_by_default() -> None:
    vf, hf, g, seg = _harmonic_slalom_run(0.3)
    ctx = {"drive": "d", "run": 1, "role": "passenger"}
    vals, _sig, findings, ok = measure_run(vf, hf, g, seg, DriveOptions(), **ctx)
    assert ok and DriveOptions().xcorr_max_lag_s == "quarter_period"
    assert vals["lat_freq_hz"] == 0.37  # the run's dominant frequency sets the range: ±0.676 s
    assert vals["xcorr_lag_s"] == pytest.approx(0.5, abs=1 / FS) and vals["xcorr_peak"] > 0.8
    assert not [f for f in findings if f.code == "xcorr_lobes_ambiguous"]  # |r| 0.83 vs 0.97
    # a number in [analysis] is a fixed range: ±1 s takes the other lobe (the old rule)
    fixed, _sig, _f, _ok = measure_run(vf, hf, g, seg, DriveOptions(xcorr_max_lag_s=1.0), **ctx)
    assert fixed["xcorr_lag_s"] == pytest.approx(0.5 - 0.5 / 0.37, abs=1 / FS) and fixed["xcorr_peak"] < -0.9
    # every other metric is the same
    same = {k: v for k, v in vals.items() if k not in ("xcorr_lag_s", "xcorr_peak")}
    assert same == {k: v for k, v in fixed.items() if k not in ("xcorr_lag_s", "xcorr_peak")}


def test_nearly_equal_lobes_give_an_info_with_both() -> None:
    vf, hf, g, seg = _harmonic_slalom_run(0.1)  # |r| 0.956 vs 0.995: within 0.05
    vals, _sig, findings, ok = measure_run(vf, hf, g, seg, DriveOptions(), drive="d", run=2, role="driver")
    assert ok and vals["xcorr_lag_s"] == pytest.approx(0.5, abs=1 / FS)
    (f,) = [f for f in findings if f.code == "xcorr_lobes_ambiguous"]
    assert f.severity == "info" and (f.drive, f.run, f.role) == ("d", 2, "driver")
    for text in ("L = -0.85 s", "r = -0.995", "L = +0.50 s", "r = +0.956", "±1 s", "±0.676 s"):
        assert text in f.message, (text, f.message)


def test_a_stronger_lobe_beyond_the_quarter_period_gives_an_info() -> None:
    """The head 0.75 s late, beyond T/4 = 0.676 s, its second harmonic in step (c_head = −0.3): r(L) =
    [cos ω(L − L₀) + 0.06 cos 2ω(L − L₀)]/N, +0.996 at 0.75 s and −0.883 at 0.75 − T/2 = −0.60 s. The
    quarter-period range takes −0.60 s and says that a stronger lobe lies outside."""
    vf, hf, g, seg = _harmonic_slalom_run(-0.3, lag_s=0.75)
    vals, _sig, findings, ok = measure_run(vf, hf, g, seg, DriveOptions(), drive="d", run=3, role="passenger")
    n = math.sqrt(1.04 * 1.09)
    assert ok and vals["xcorr_lag_s"] == pytest.approx(0.75 - 0.5 / 0.37, abs=1 / FS)
    assert vals["xcorr_peak"] == pytest.approx(-0.94 / n, abs=3e-3)
    (f,) = [f for f in findings if f.code.startswith("xcorr_lob")]
    assert f.code == "xcorr_lobe_outside_range" and f.severity == "info"
    for text in ("L = +0.75 s, r = +0.99", "±0.676 s", "took L = -0.60 s, r = -0.88"):
        assert text in f.message, (text, f.message)
    fixed, _sig, findings, _ok = measure_run(vf, hf, g, seg, DriveOptions(xcorr_max_lag_s=1.0))
    assert fixed["xcorr_lag_s"] == pytest.approx(0.75, abs=1 / FS) and fixed["xcorr_peak"] > 0.99
    assert not [f for f in findings if f.code.startswith("xcorr_lob")]


def test_without_a_dominant_frequency_the_lag_range_is_the_fixed_second() -> None:
    """Smooth random a_y (no period), the head 0.9 s late: lat_freq_hz NaN → ±1 s finds 0.9 s; with a
    frequency of 0.37 Hz the range would be ±0.676 s and could not."""
    rng = np.random.default_rng(5)
    t = np.arange(0, 60, 1 / FS)
    a_y = uniform_filter1d(rng.normal(size=t.size), 80) * 10
    phi = np.radians(1.5) * np.interp(t - 0.9, t, a_y)
    vf, hf = _frames(phi, a_y, t)
    g = gravity_in_head(hf.earth_from_head, G)
    seg = RunSegment(1, 5.0, 55.0, "windows", 0, float("nan"), 0.0)
    vals, _sig, _f, ok = measure_run(vf, hf, g, seg, DriveOptions())
    assert ok and math.isnan(vals["lat_freq_hz"])
    assert vals["xcorr_lag_s"] == pytest.approx(0.9, abs=1 / FS)
    assert vals["xcorr_peak"] == pytest.approx(1.0, abs=1e-3)
    seg37 = RunSegment(1, 5.0, 55.0, "windows", 0, 0.37, 0.0)
    vals37, _sig, _f, _ok = measure_run(vf, hf, g, seg37, DriveOptions())
    assert abs(vals37["xcorr_lag_s"]) <= 0.25 / 0.37 + 1e-9


def test_xcorr_max_lag_s_in_the_manifest() -> None:
    from msdata.errors import ManifestError, ParameterError
    from msdata.pipeline.options import resolve_options
    from msdata.session import parse_manifest

    base: dict[str, Any] = {
        "session": {"name": "s"},
        "sensors": [{"id": "v", "kind": "vehicle_imu"}],
        "participants": [{"id": "A"}],
        "drives": [
            {
                "id": "d",
                "condition": "mild",
                "runs": [1],
                "driver": "A",
                "vehicle_imu": {"sensor": "v", "file": "v"},
            }
        ],
    }

    def parsed(**analysis: Any) -> Any:
        return parse_manifest({**base, "analysis": analysis}, "/nowhere", check_files=False)

    assert parsed().analysis.xcorr_max_lag_s == "quarter_period"
    assert parsed(xcorr_max_lag_s="quarter_period").analysis.xcorr_max_lag_s == "quarter_period"
    assert parsed(xcorr_max_lag_s=2).analysis.xcorr_max_lag_s == 2.0
    assert resolve_options(parsed()).xcorr_max_lag_s == "quarter_period"
    assert resolve_options(parsed(xcorr_max_lag_s=0.5)).xcorr_max_lag_s == 0.5
    assert resolve_options(parsed(), xcorr_max_lag_s=1.5).xcorr_max_lag_s == 1.5
    for bad, words in (
        ("quarter-period", "did you mean 'quarter_period'"),
        (0, "found integer 0"),
        (-1.0, "positive number"),
        (True, "found boolean"),
    ):
        with pytest.raises(ManifestError, match="xcorr_max_lag_s") as err:
            parsed(xcorr_max_lag_s=bad)
        assert words in str(err.value), str(err.value)
    with pytest.raises(ParameterError, match="xcorr_max_lag_s"):
        resolve_options(parsed(), xcorr_max_lag_s="half")


# ---------------------------------------------------------------------- a synthetic drive on disk
def _make_drive(
    *, starts: tuple[float, ...] = (20.0, 50.0, 80.0), f: float = 0.3, amp: float = 2.0, T: float = 110.0
) -> dict[str, Any]:
    """Vehicle kinematics (see the module notes); vibration while moving (vertical 0.3 m/s² SD)."""
    rng = np.random.default_rng(11)
    t = np.arange(0, T, 1 / FS)
    ay = np.zeros_like(t)
    for a in starts:
        m = (t >= a) & (t <= a + 6 / (2 * f))
        ay[m] = amp * np.sin(2 * np.pi * f * (t[m] - a))
    ax = np.where((t > 5) & (t < 8), 2.5, 0.0)  # still 0–5 s, then drives off
    v = np.where(t > 5, np.maximum(np.cumsum(ax) / FS, 0.5), 0.0)
    r = np.where(v > 0.1, ay / np.maximum(v, 0.1), 0.0)
    psi = np.cumsum(r) / FS + 0.4
    phi_v = 0.01 * ay
    R_ev = Rotation.from_euler("ZYX", np.column_stack([psi, 0 * t, phi_v]))
    f_v = Rotation.from_euler("x", phi_v[:, None]).inv().apply(np.column_stack([ax, ay, np.full_like(t, G)]))
    f_v[:, 2] += np.where(v > 0.1, 0.3, 0.0) * rng.normal(size=t.size)  # road vibration
    w = (R_ev[:-1].inv() * R_ev[1:]).as_rotvec() * FS
    gyr = np.vstack([w[:1], 0.5 * (w[1:] + w[:-1]), w[-1:]])
    return {"t": t, "ay": ay, "v": v, "psi": psi, "phi_v": phi_v, "R_ev": R_ev, "f_v": f_v, "gyr": gyr}


NED_FROM_ENU = Rotation.from_matrix([[0, 1, 0], [1, 0, 0], [0, 0, -1]])
FRD = Rotation.from_matrix(np.diag([1.0, -1.0, -1.0]))
HEAD_OFFSET_S = 1.7  # the head sensors' clock: an event at τ happens at τ + 1.7 s on the vehicle clock
DRIVER_GAIN = -0.03  # rad per m/s²: tilts toward the centre
PASSENGER_LAG_S = 0.3


def _write_session(
    root: Path,
    *,
    vehicle_mount: Rotation,
    extra: str = "",
    sensors_extra: str = "",
    head_mount: str = "",
    cube_on_head: Rotation | None = None,
    vehicle_mount_spec: str = '"estimate"',
) -> dict[str, Any]:
    from msdata.io import write_columns_csv, write_xsens

    D = _make_drive()
    t = D["t"]
    sens_from_v = vehicle_mount.inv()
    veh = build_stream(
        name="mtig",
        t_s=t,
        acc=sens_from_v.apply(D["f_v"]),
        gyr=sens_from_v.apply(D["gyr"]),
        quat=(D["R_ev"] * vehicle_mount).as_quat(),
        reference_frame="ENU",
        nominal_rate_hz=FS,
    )
    (root / "raw").mkdir()
    write_xsens(root / "raw" / "vehicle.txt", veh, update_rate_hz=FS)
    th = np.arange(0, 105, 1 / 180.0)
    tref = th + HEAD_OFFSET_S
    psi_h = np.interp(tref, t, D["psi"]) + 0.2 + 0.001 * tref  # the cube's own, drifting, heading
    heads = {
        "driver": DRIVER_GAIN * np.interp(tref, t, D["ay"]),
        "passenger": 3.0 * np.interp(tref - PASSENGER_LAG_S, t, D["phi_v"]),  # passive, lagging
    }
    for role, phi in heads.items():
        r_eh = Rotation.from_euler("ZYX", np.column_stack([psi_h, 0 * th, phi]))
        r_es = r_eh if cube_on_head is None else r_eh * cube_on_head  # earth_from_sensor (FLU)
        q = NED_FROM_ENU * r_es * FRD  # ned_from_sensor(FRD)
        s = build_stream(name=role, t_s=th, quat=q.as_quat(), reference_frame="NED", sensor_axes="FRD")
        write_columns_csv(root / "raw" / f"ic3_{role}.csv", s, "intersense_ic3")
    (root / "session.toml").write_text(
        f"""
[session]
name = "synthetic"

[analysis]
params = ["wada2018", "wada2018_driver"]

[[sensors]]
id = "mtig"
kind = "vehicle_imu"
mounting = {vehicle_mount_spec}

[[sensors]]
id = "ic3"
kind = "head_orientation"
clock = {{ method = "xcorr", max_lag_s = 5.0 }}
{head_mount}
{sensors_extra}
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
vehicle_imu = {{ sensor = "mtig", file = "raw/vehicle.txt" }}
head_orientation.driver = {{ sensor = "ic3", file = "raw/ic3_driver.csv" }}
head_orientation.passenger = {{ sensor = "ic3", file = "raw/ic3_passenger.csv" }}
{extra}
""",
        encoding="utf-8",
    )
    return D


@pytest.fixture(scope="module")
def drive_result(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, dict[str, Any]]:
    pytest.importorskip("msdata.io")
    root = tmp_path_factory.mktemp("session")
    D = _write_session(root, vehicle_mount=Rotation.from_euler("xyz", [3, -2, 30], degrees=True))
    session = load_session(root)
    return analyse_drive(session, "d1"), D


def test_analyse_drive_metrics_table(drive_result: tuple[Any, dict[str, Any]]) -> None:
    res, _D = drive_result
    m = res.metrics
    assert list(m.columns) == metric_columns(SETS)
    assert m[["run", "role", "participant"]].values.tolist() == [
        [r, role, who] for r in (1, 2, 3) for role, who in (("driver", "A"), ("passenger", "B"))
    ]
    drv, pas = m[m.role == "driver"], m[m.role == "passenger"]
    # runs: 6 half periods at 0.3 Hz = 10 s each
    assert np.allclose(drv.duration_s, 10.0, atol=0.1)
    assert np.allclose(drv.start_s, [20.0, 50.0, 80.0], atol=0.1)
    assert np.allclose(drv.lat_freq_hz, 0.3, rtol=0.02)
    # a_y (vehicle axes) = a cos φ + g sin φ with φ_v = 0.01 a: RMS ≈ (1 + 0.01 g) A / √2
    assert np.allclose(drv.rms_lat_acc_m_s2, (1 + 0.01 * G) * 2.0 / math.sqrt(2), rtol=0.01)
    # driver: φ_h = −0.03 a  → r = −1 and RMS = 0.03 A/√2 about zero and about the mean (mean ≈ 0)
    assert np.all(drv.corr_lat_acc_head_roll < -0.999)
    for col in ("rms_head_roll_deg", "rms_head_roll_demeaned_deg"):
        assert np.allclose(drv[col], math.degrees(0.03 * 2.0 / math.sqrt(2)), rtol=0.01)
    assert np.allclose(drv.xcorr_lag_s, 0.0, atol=1 / FS)
    # passenger: 3 φ_v lagging 0.3 s → in-phase correlation cos(2π f lag), lag 0.3 s
    assert np.allclose(pas.corr_lat_acc_head_roll, math.cos(2 * math.pi * 0.3 * PASSENGER_LAG_S), atol=0.03)
    assert np.allclose(pas.xcorr_lag_s, PASSENGER_LAG_S, atol=1 / FS)
    assert set(m.head_roll_zero) == {"mounting"}  # given (identity) head mountings
    # the model ran: MSI positive, the driver gains predict less
    assert np.all(m["msi_peak_pct__wada2018"] > 0)
    assert np.all(m["msi_end_pct__wada2018_driver"] < m["msi_end_pct__wada2018"])
    assert np.all(m.omega_source == "orientation")


def test_analyse_drive_alignment_and_mounting(drive_result: tuple[Any, dict[str, Any]]) -> None:
    res, _D = drive_result
    a = res.alignment.set_index("stream")
    for role in ("driver", "passenger"):
        row = a.loc[f"head_orientation[{role}]"]
        assert row.method == "xcorr" and row.signal == "yaw_rate"
        assert row.offset_s == pytest.approx(HEAD_OFFSET_S, abs=1 / FS)
        assert row.quality > 0.99
        # heading offset: the cube's heading was 0.2 rad + 0.001 rad/s off: about −0.2 − 0.001·t
        assert row.heading_offset_mean_deg == pytest.approx(-math.degrees(0.2 + 0.001 * 55), abs=1.0)
        assert row.mounting == "identity" and row.mount_roll_deg == 0.0
    v = a.loc["vehicle_imu"]
    assert (v.mount_roll_deg, v.mount_pitch_deg, v.mount_yaw_deg) == (
        pytest.approx(3.0, abs=0.2),
        pytest.approx(-2.0, abs=0.2),
        pytest.approx(30.0, abs=0.5),
    )
    assert v.mounting == "estimate" and v.mount_stills == 1  # the one stop; no still while moving
    assert list(res.runs.run) == [1, 2, 3]
    assert list(res.runs.peak_count) == [6, 6, 6]


def test_run_msi_from_the_signals_file_matches_an_independent_integration(
    drive_result: tuple[Any, dict[str, Any]],
) -> None:
    """The signals hold exactly what the model got (ω, f, gravity in head axes): the independent
    high-accuracy reference with the physical boundaries (start at the rest of g[0], rest at g[-1] for
    1500 s) reproduces the table's run MSI to 1e-6."""
    res, _D = drive_result
    sig = res.signals[(2, "driver")]
    row = res.metrics[(res.metrics.run == 2) & (res.metrics.role == "driver")].iloc[0]
    om, f, g = (sig[list(HEAD_INPUT_COLUMNS[k])].to_numpy() for k in ("omega", "f", "g"))
    t = sig.t_run_s.to_numpy()
    end, peak = reference_exposure(t, om, f, "wada2018", g0=g[0], rest_f=g[-1], rest_s=1500.0)
    assert row.msi_end_pct__wada2018 == pytest.approx(end, rel=1e-6)
    assert row.msi_peak_pct__wada2018 == pytest.approx(peak, rel=1e-6)
    assert row.msi_peak_pct__wada2018 > 20 * row.msi_end_pct__wada2018
    assert 400 < row.msi_peak_time_s__wada2018 - t[-1] < 1000  # ≈ τ_I = 720 s after the run
    # g is gravity in head axes: |g| = the local gravity, and its tilt is the head roll
    assert np.allclose(np.linalg.norm(g, axis=1), G, rtol=1e-3)
    assert np.allclose(np.degrees(np.arctan2(g[:, 1], g[:, 2])), sig.head_roll_deg, atol=1e-6)
    # the driver's head roll w.r.t. earth is −0.03 a_y (deg in the table)
    ay = sig.vehicle_acc_y_m_s2.to_numpy() / (1 + 0.01 * G)
    assert np.allclose(sig.head_roll_deg, np.degrees(DRIVER_GAIN * ay), atol=0.1)


def test_drive_msi_table_and_signals(drive_result: tuple[Any, dict[str, Any]]) -> None:
    res, _D = drive_result
    d = res.drives
    assert list(d.columns) == drive_columns(SETS) and list(d.role) == ["driver", "passenger"]
    assert (d.start_s < 5.0).all() and (d.end_s > 100.0).all()  # from the first still sample to the end
    sig = res.drive_signals["passenger"]
    motion = sig[sig.phase == "motion"]
    om, f, g = (motion[list(HEAD_INPUT_COLUMNS[k])].to_numpy() for k in ("omega", "f", "g"))
    end, peak = reference_exposure(
        motion.t_run_s.to_numpy(), om, f, "wada2018_driver", g0=g[0], rest_f=g[-1], rest_s=1500.0
    )
    row = d[d.role == "passenger"].iloc[0]
    assert row[msi_column("drive_end", "wada2018_driver")] == pytest.approx(end, rel=1e-6)
    assert row[msi_column("drive_peak", "wada2018_driver")] == pytest.approx(peak, rel=1e-6)
    rest = sig[sig.phase == "rest"]
    assert rest.t_s.iloc[-1] == pytest.approx(row.end_s + 1500.0, abs=1.0)
    assert float(rest[msi_column("signal", "wada2018")].max()) == pytest.approx(
        row[msi_column("drive_peak", "wada2018")], rel=1e-3
    )


def test_drive_msi_does_not_depend_on_the_run_windows(tmp_path: Path) -> None:
    """Explicit windows moved by ±0.5 s change the runs (and their MSI) but not the drive MSI."""
    pytest.importorskip("msdata.io")
    out = {}
    for shift in (-0.5, 0.0, 0.5):
        root = tmp_path / f"s{shift}"
        root.mkdir()
        wins = ", ".join(
            f"{{ run = {k}, start_s = {a + shift}, end_s = {a + 10.0 - shift} }}"
            for k, a in ((1, 20.0), (2, 50.0), (3, 80.0))
        )
        _write_session(
            root, vehicle_mount=Rotation.identity(), extra=f"[drives.segmentation]\nwindows = [{wins}]\n"
        )
        out[shift] = analyse_drive(load_session(root), "d1")
    base = out[0.0]
    for shift in (-0.5, 0.5):
        for p in SETS:
            for q in ("drive_end", "drive_peak"):
                col = msi_column(q, p)
                np.testing.assert_allclose(out[shift].drives[col], base.drives[col], rtol=1e-9, atol=0)
        assert not np.allclose(out[shift].metrics.duration_s, base.metrics.duration_s)
    change = base.metrics[msi_column("run_window_change", "wada2018")]
    assert (change >= 0).all() and np.isfinite(change).all()


def test_drive_result_pickles(drive_result: tuple[Any, dict[str, Any]]) -> None:
    res, _D = drive_result
    back = pickle.loads(pickle.dumps(res))
    assert back.metrics.equals(res.metrics) and back.drives.equals(res.drives)
    assert back.signals[(1, "passenger")].equals(res.signals[(1, "passenger")])
    assert [f.code for f in back.findings] == [f.code for f in res.findings]


def test_findings_carry_their_context(drive_result: tuple[Any, dict[str, Any]]) -> None:
    res, _D = drive_result
    assert all(f.drive == "d1" for f in res.findings)
    heading = [f for f in res.findings if f.code == "heading_offset"]
    assert {(f.stream, f.role) for f in heading} == {
        ("head_orientation[driver]", "driver"),
        ("head_orientation[passenger]", "passenger"),
    }


def test_a_broken_file_is_a_critical_finding_not_an_exception(tmp_path: Path) -> None:
    pytest.importorskip("msdata.io")
    _write_session(tmp_path, vehicle_mount=Rotation.identity())
    (tmp_path / "raw" / "ic3_passenger.csv").write_bytes(b"\x00\x01garbage\xff" * 50)
    session = load_session(tmp_path)
    res = analyse_drive(session, "d1", resolve_options(session, svc=False))
    crit = [f for f in res.findings if f.severity == "critical"]
    assert crit and crit[0].code == "file_unreadable" and crit[0].source is not None
    assert crit[0].source.endswith("ic3_passenger.csv") and crit[0].role == "passenger"
    assert res.critical
    m = res.metrics
    assert len(m) == 6
    assert m[m.role == "passenger"].rms_head_roll_deg.isna().all()
    assert (m[m.role == "driver"].corr_lat_acc_head_roll < -0.99).all()  # the driver is still analysed
    # now the vehicle file: every row NaN, still no exception
    (tmp_path / "raw" / "vehicle.txt").write_text("not an IMU file\n")
    res = analyse_drive(session, "d1", resolve_options(session, svc=False))
    assert len(res.metrics) == 6 and res.metrics.rms_lat_acc_m_s2.isna().all()
    codes = [f.code for f in res.findings if f.severity == "critical"]
    assert {"file_unreadable", "drive_not_analysed"} <= set(codes)
    # the load stage's findings, then the clocks stage's (its own result, not appended to the load's)
    assert codes[-1] == "drive_not_analysed" and codes.index("file_unreadable") < len(codes) - 1


def test_the_vehicle_acceleration_is_rotated_once(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every vector array of a drive is rotated into body axes once: the mountings stage rotates the
    vehicle acc (for the local gravity and the head mountings' up), and the frames and the runs read
    that rotation (one ``compute_vehicle_frames`` per drive); no array goes through ``body_vectors``
    twice."""
    import msdata.frames as mf
    import msdata.frames._vehicle as mv
    import msdata.pipeline.frames as pf
    import msdata.pipeline.mountings as pm

    _write_session(tmp_path, vehicle_mount=Rotation.identity())
    frames_made: list[int] = []
    rotated: list[Any] = []  # the arrays themselves (kept alive, so that identities are not reused)
    make, rotate = mf.compute_vehicle_frames, mf.body_vectors

    def counted(*args: Any, **kwargs: Any) -> Any:
        frames_made.append(1)
        return make(*args, **kwargs)

    def traced(vectors: Any, **kwargs: Any) -> Any:
        if vectors is not None:
            rotated.append(vectors)
        return rotate(vectors, **kwargs)

    monkeypatch.setattr(pf, "compute_vehicle_frames", counted)  # the stages' names, bound at import
    monkeypatch.setattr(pm, "body_vectors", traced)
    monkeypatch.setattr(mv, "body_vectors", traced)
    session = load_session(tmp_path)
    res = analyse_drive(session, "d1", resolve_options(session, svc=False))
    assert len(frames_made) == 1 and rotated
    twice = [i for i, v in enumerate(rotated) if any(v is w for w in rotated[:i])]
    assert twice == []
    assert len(res.runs) == 3 and not res.critical


def test_windows_from_the_manifest_and_missing_run(tmp_path: Path) -> None:
    pytest.importorskip("msdata.io")
    extra = """
[drives.segmentation]
windows = [
    { run = 1, start_s = 19.0, end_s = 31.0 },
    { run = 2, start_s = 49.0, end_s = 61.0 },
    { run = 3, start_s = 200.0, end_s = 210.0 },
]
"""
    _write_session(tmp_path, vehicle_mount=Rotation.identity(), extra=extra)
    session = load_session(tmp_path)
    res = analyse_drive(session, "d1", resolve_options(session, svc=False))
    m = res.metrics
    assert np.allclose(m[m.run == 1].duration_s, 12.0, atol=0.02)
    assert m[m.run == 3].rms_lat_acc_m_s2.isna().all()
    missing = [f for f in res.findings if f.code == "run_not_found"]
    assert [f.run for f in missing] == [3]
    assert "window_outside_data" in {f.code for f in res.findings}


def test_head_accelerometer_clock_mounting_and_gia(tmp_path: Path) -> None:
    """A head accelerometer on its own clock (0.8 s behind), turned on the cap, noisy: its clock comes
    from |f| cross-correlation, its mounting from the still period, and the GIA it gives in head axes
    matches the vehicle accelerometer rotated into the head frame."""
    from msdata.io import write_columns_csv

    D = _write_session(
        tmp_path,
        vehicle_mount=Rotation.identity(),
        sensors_extra="""
[[sensors]]
id = "waa"
kind = "head_acc"
format = "columns"
options = { time = "time_s", time_unit = "s", acc = ["ax_g", "ay_g", "az_g"], acc_unit = "g" }
mounting = "estimate"
clock = { method = "xcorr", signal = "acc", max_lag_s = 3.0 }
""",
        extra='head_acc.driver = { sensor = "waa", file = "raw/waa_driver.csv" }\n',
    )
    rng = np.random.default_rng(4)
    ta = np.arange(0.0, 100.0, 1 / 50.0)  # own clock, 50 Hz
    tref = ta + 0.8
    t = D["t"]
    f_earth = D["R_ev"].apply(D["f_v"])  # specific force in ENU (gravity + vehicle acceleration)
    f_e = np.column_stack([np.interp(tref, t, f_earth[:, j]) for j in range(3)])
    psi = np.interp(tref, t, D["psi"])
    phi = DRIVER_GAIN * np.interp(tref, t, D["ay"])
    r_eh = Rotation.from_euler("ZYX", np.column_stack([psi, 0 * ta, phi]))
    mount = Rotation.from_euler("ZYX", [25.0, 8.0, -12.0], degrees=True)  # head_from_sensor
    acc = (r_eh * mount).inv().apply(f_e) + 0.05 * rng.normal(size=(ta.size, 3))
    waa = build_stream(name="waa", t_s=ta, acc=acc)
    cmap = {
        "stream": [
            {
                "name": "waa",
                "time": {"column": "time_s", "unit": "s"},
                "acc": {"columns": ["ax_g", "ay_g", "az_g"], "unit": "g"},
            }
        ]
    }
    write_columns_csv(tmp_path / "raw" / "waa_driver.csv", waa, cmap)
    session = load_session(tmp_path)
    res_v = analyse_drive(session, "d1", resolve_options(session, svc=False))
    res_h = analyse_drive(session, "d1", resolve_options(session, svc=False, gia_source="head_acc"))
    a = res_h.alignment.set_index("stream").loc["head_acc[driver]"]
    assert a.signal == "acc" and a.offset_s == pytest.approx(0.8, abs=1 / FS)
    assert (a.mount_roll_deg, a.mount_pitch_deg, a.mount_yaw_deg) == (
        pytest.approx(-12.0, abs=1.0),
        pytest.approx(8.0, abs=1.0),
        pytest.approx(25.0, abs=2.0),
    )
    for run in (1, 2, 3):
        fv = res_v.signals[(run, "driver")][list(HEAD_INPUT_COLUMNS["f"])].to_numpy()
        fh = res_h.signals[(run, "driver")][list(HEAD_INPUT_COLUMNS["f"])].to_numpy()
        # 0.25 s moving means (the road vibration is sampled differently by the two devices): noise
        # 0.05 m/s² + the 1° mounting tolerance
        d = uniform_filter1d(fv - fh, 25, axis=0)
        assert np.sqrt(np.nanmean(d**2)) < 0.15
    assert set(res_h.metrics.f_source[res_h.metrics.role == "driver"]) == {"head_acc"}
    # the passenger has no head accelerometer: vehicle GIA for that role, with a warning
    assert set(res_h.metrics.f_source[res_h.metrics.role == "passenger"]) == {"vehicle"}
    assert any(f.code == "gia_fallback" and f.role == "passenger" for f in res_h.findings)
    assert not res_h.critical


@pytest.mark.parametrize("how", ["estimate", "calibration"])
def test_estimated_head_mounting_relative_to_the_vehicle(tmp_path: Path, how: str) -> None:
    """The cap sensor sits rolled 4° and pitched −3° on the head. Estimated from the still period (the
    head at rest taken as upright in the car) or from a declared calibration posture, the mounting is
    recovered, the head roll is right, and ``head_roll_zero`` and the session's default RMS say which."""
    pytest.importorskip("msdata.io")
    cube = Rotation.from_euler("ZYX", [0.0, -3.0, 4.0], degrees=True)  # head_from_sensor
    mount = 'mounting = "estimate"' if how == "estimate" else "mounting = { calibration_s = [0.5, 4.5] }"
    _write_session(tmp_path, vehicle_mount=Rotation.identity(), head_mount=mount, cube_on_head=cube)
    session = load_session(tmp_path)
    res = analyse_drive(session, "d1", resolve_options(session, svc=False))
    a = res.alignment.set_index("stream").loc["head_orientation[driver]"]
    assert (a.mount_roll_deg, a.mount_pitch_deg) == (
        pytest.approx(4.0, abs=0.05),
        pytest.approx(-3.0, abs=0.05),
    )
    m = res.metrics
    assert set(m.head_roll_zero) == {"stills" if how == "estimate" else "calibration"}
    drv = m[m.role == "driver"]
    assert np.allclose(drv.rms_head_roll_deg, math.degrees(0.03 * 2.0 / math.sqrt(2)), rtol=0.01)
    assert session.head_roll_rms == ("demeaned" if how == "estimate" else "absolute")


def test_a_cambered_stop_cancels_in_the_head_mounting(tmp_path: Path) -> None:
    """The car stands on a road cambered 3° (rolled right side down) in its still period: an
    earth-referenced estimate would take the head's 3° tilt as the sensor's mounting; relative to the
    vehicle (the head upright in the car) the mounting comes out right. (The vehicle IMU's mounting is
    given: estimated on the same cambered stop it would absorb the camber itself.)"""
    pytest.importorskip("msdata.io")
    from msdata.io import write_xsens

    cube = Rotation.from_euler("x", 2.0, degrees=True)
    D = _write_session(
        tmp_path,
        vehicle_mount=Rotation.identity(),
        head_mount='mounting = "estimate"',
        cube_on_head=cube,
        vehicle_mount_spec='"identity"',
    )
    # re-write the vehicle with the camber during the still period (and the head rolled with the car)
    t = D["t"]
    camber = np.radians(3.0) * np.clip((6.0 - t) / 1.0, 0.0, 1.0)  # 3° until 5 s, gone at 6 s
    R_ev = Rotation.from_euler("ZYX", np.column_stack([D["psi"], 0 * t, D["phi_v"] + camber]))
    f_v = R_ev.inv().apply(D["R_ev"].apply(D["f_v"]))
    veh = build_stream(
        name="mtig",
        t_s=t,
        acc=f_v,
        gyr=D["gyr"],
        quat=R_ev.as_quat(),
        reference_frame="ENU",
        nominal_rate_hz=FS,
    )
    write_xsens(tmp_path / "raw" / "vehicle.txt", veh, update_rate_hz=FS)
    from msdata.io import write_columns_csv

    th = np.arange(0, 105, 1 / 180.0)
    tref = th + HEAD_OFFSET_S
    psi_h = np.interp(tref, t, D["psi"]) + 0.2
    phi = DRIVER_GAIN * np.interp(tref, t, D["ay"]) + np.interp(tref, t, camber)
    r_es = Rotation.from_euler("ZYX", np.column_stack([psi_h, 0 * th, phi])) * cube
    s = build_stream(
        name="driver",
        t_s=th,
        quat=(NED_FROM_ENU * r_es * FRD).as_quat(),
        reference_frame="NED",
        sensor_axes="FRD",
    )
    write_columns_csv(tmp_path / "raw" / "ic3_driver.csv", s, "intersense_ic3")
    session = load_session(tmp_path)
    res = analyse_drive(session, "d1", resolve_options(session, svc=False))
    a = res.alignment.set_index("stream").loc["head_orientation[driver]"]
    assert a.mount_roll_deg == pytest.approx(2.0, abs=0.1)  # not 5°
