"""Phone + CAN clocks and CAN-only findings (issue 22, items 5 and 6).

The files are those of ``tests/test_init_layouts.py`` (``docs/importers.md``, "Phone loggers and CAN
exports"): a SensorLog phone in a holder whose mounting is to be estimated, and a CAN export (irregular
11–12 Hz, local date-times, lateral acceleration positive to the right) that started 0.6 s after the
phone. The truth of the CAN clock is the generator's: its first sample is at drive time ``t_can[0]``.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from car_drive import make_drive
from logger_layouts import PHONE_MOUNT, write_can
from test_init_layouts import FS, _fill_in_participants, _init, _layout
from typer.testing import CliRunner

from msdata import build_stream
from msdata.align import estimate_clock, provisional_left
from msdata.cli import app
from msdata.pipeline.load import Loaded, load_streams
from msdata.session import ClockSpec, load_session
from msdata.stream import Stream


def _can_first_sample_s(D: Any, where: Path) -> float:
    """Drive time of the CAN export's first sample, as :func:`logger_layouts.write_can` draws it."""
    return float(write_can(where / "truth_can.csv", D)[0] - D.t[0])


def _load_phone_can(tmp_path: Path) -> Loaded:
    root = _layout(tmp_path, "phone_can")
    _init(root)
    manifest = root / "session.toml"
    _fill_in_participants(manifest)
    (drive,) = load_session(manifest).drives.values()
    return load_streams(drive)


def test_phone_can_clock_with_estimated_mounting(tmp_path: Path) -> None:
    """Item 5: a_y of a phone whose mounting is to be estimated is read along its provisional left axis
    (up from gravity, left from the yaw rate), so the CAN clock is found: within 0.05 s of the truth."""
    loaded = _load_phone_can(tmp_path)
    est = loaded.source_clocks["vehicle_imu#4"]
    (tmp_path / "truth").mkdir()
    truth = _can_first_sample_s(make_drive(FS, roll_gain=0.01), tmp_path / "truth")
    assert est.ok and est.signal == "a_y" and est.quality is not None and est.quality > 0.9
    # the starting guess puts the first samples together; the truth is t_can[0] later
    assert abs((est.offset_s - est.initial_offset_s) - truth) < 0.05, (est, truth)
    codes = {f.code for f in loaded.findings}
    assert not codes & {"clock_poor", "clock_sign_inverted", "clock_lag_at_edge"}, loaded.findings


def _phone_and_can(sign: float) -> tuple[Stream, Stream, float]:
    """A phone in its holder (acc + gyro, mounting unknown) and a CAN-like a_x, a_y log (no vertical, in
    vehicle axes, its lateral axis times ``sign``) 0.7 s late, on a non-periodic drive (lateral
    acceleration ``v·r`` of a random low-passed yaw rate r at v = 15 m/s)."""
    from scipy.signal import butter, sosfiltfilt

    t = np.arange(0.0, 120.0, 0.01)
    r = sosfiltfilt(butter(2, 0.5, fs=100.0, output="sos"), np.random.default_rng(3).normal(0, 1.0, t.size))
    r *= 0.2 / np.std(r)
    f = np.column_stack([np.zeros(t.size), 15.0 * r, np.full(t.size, 9.81)])
    phone_from_vehicle = PHONE_MOUNT.inv()
    phone = build_stream(
        name="phone",
        t_s=t,
        acc=phone_from_vehicle.apply(f),
        gyr=phone_from_vehicle.apply(np.column_stack([np.zeros((t.size, 2)), r])),
    )
    tc = t[::9] + 0.7
    lat = sign * np.interp(tc, t, f[:, 1])
    can = build_stream(
        name="can", t_s=tc - tc[0], acc=np.column_stack([np.zeros(tc.size), lat, np.full(tc.size, np.nan)])
    )
    return phone, can, float(tc[0])


def test_can_lateral_sign_inverted_is_a_warning_with_the_fix() -> None:
    """Item 5: the phone's provisional left axis (its sign from the yaw rate) against a CAN lateral
    acceleration left positive to the right: the clock is found (|r| maximised) and the warning says to
    negate the column; with the right sign there is no finding."""
    spec = ClockSpec(method="xcorr", signal="a_y", initial="start")
    for sign in (1.0, -1.0):
        phone, can, truth = _phone_and_can(sign)
        est, found = estimate_clock(phone, can, spec, rate_hz=100.0, mountings=("estimate", None))
        assert est.ok and abs((est.offset_s - est.initial_offset_s) - truth) < 0.05, (sign, est)
        inverted = [f for f in found if f.code == "clock_sign_inverted"]
        assert len(inverted) == (sign < 0)
        if sign < 0:
            assert inverted[0].severity == "warning" and "negate its y column" in inverted[0].message
        # the phone's own y axis (mostly up in this holder) sees almost nothing of a_y
        assert abs(np.dot(provisional_left(phone), PHONE_MOUNT.inv().apply([0.0, 1.0, 0.0])) - 1.0) < 1e-3


def test_can_only_drive_exits_0_with_findings_that_fit(tmp_path: Path) -> None:
    """Item 6: the CAN export alone (``msdata init`` proposes it as the vehicle IMU; no vertical axis, no
    gyro, no orientation) exits 0; what the data cannot give is info once, nothing describes a yaw rate
    the drive does not have, and the only warnings are ones a user can act on."""
    (tmp_path / "trip").mkdir()
    write_can(tmp_path / "trip" / "can.csv", make_drive(FS, roll_gain=0.01))
    _init(tmp_path)
    _fill_in_participants(tmp_path / "session.toml")
    out = tmp_path / "msdata-out"
    res = CliRunner().invoke(app, ["run", str(tmp_path), "--no-reports", "-q", "--out", str(out)])
    assert res.exit_code == 0, res.output
    found = pd.read_csv(out / "findings.csv")
    assert not (found["severity"] == "critical").any(), found
    dup = Counter(zip(found["code"], found["message"], strict=True))
    assert max(dup.values()) == 1, dup
    (orient,) = found[found["code"] == "vehicle_orientation"].itertuples()
    assert (
        orient.severity == "info" and "no yaw rate" in orient.message and "integrated" not in orient.message
    )
    missing = found[found["code"].isin(["signal_missing", "head_coverage"])]
    # a_z; the rigid head's roll, ω (no gyro, no orientation: omega_source "none") and f; its coverage
    assert len(missing) == 5 and (missing["severity"] == "info").all()
    lacks = "an axis not recorded: axis_not_recorded; no orientation: vehicle_orientation"
    assert missing["message"].str.contains(lacks).all()
    # no MSI is possible: the exposure says so as info, and one participant is compared with nobody
    (exposure,) = found[found["code"] == "exposure_incomplete"].itertuples()
    assert exposure.severity == "info" and "give no head motion" in exposure.message
    (skipped,) = found[found["code"] == "comparison_skipped"].itertuples()
    assert skipped.severity == "info" and "one participant" in skipped.message
    warnings = found[found["severity"] == "warning"]
    assert list(warnings["code"]) == ["time_zone_assumed"], warnings
    assert not (found["severity"] == "error").any(), found
    metrics = pd.read_csv(out / "metrics.csv")
    assert np.isfinite(metrics["rms_lat_acc_m_s2"]).all() and len(metrics) == 3
    assert (metrics["omega_source"] == "none").all()


def test_can_only_drive_records_its_rigid_head_as_not_recorded(tmp_path: Path) -> None:
    """The grading stage, which knows what the vehicle IMU does not record, records the roles whose
    head data it cannot give (``DriveResult.not_recorded``: the head rigid with the car); the exposure
    reads that field, and the cache keeps it."""
    from msdata.cache import decode_drive, encode_drive
    from msdata.pipeline import analyse_drive, analyse_exposures, resolve_options

    (tmp_path / "trip").mkdir()
    write_can(tmp_path / "trip" / "can.csv", make_drive(FS, roll_gain=0.01))
    _init(tmp_path)
    _fill_in_participants(tmp_path / "session.toml")
    session = load_session(tmp_path / "session.toml")
    (drive,) = session.drives.values()
    result = analyse_drive(session, drive.id)
    assert drive.vehicle_heads and result.not_recorded == drive.vehicle_heads
    assert decode_drive(encode_drive(result)).not_recorded == result.not_recorded
    ex = analyse_exposures(session, {drive.id: result}, resolve_options(session))
    assert [f.severity for f in ex.findings if f.code == "exposure_incomplete"] == ["info"]
