"""The estimated mounting of a phone-only SensorLog recording (issue 22, "real-world logs").

The phone layout of ``tests/test_init_layouts.py`` (``logger_layouts.write_sensorlog``: a phone in a
holder, ``PHONE_MOUNT`` = vehicle_from_phone, on the ``car_drive.make_drive`` drive: a stop, speeding up
to 10 m/s, three slaloms at steady speed, braking, a stop). Without a speed and without vibration the
straight stretches at steady speed are as quiet as the stops, so the still periods the pipeline detects
include them. Their speeding up *before* and braking *after* them broke the rule that the car speeds up
after a still and brakes before it, cancelled the true stops' windows and left the mounting ≈ 100° off
in yaw, so run detection took the speed-up and the braking for runs. The truth here is the generator's.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from car_drive import RUN_S, RUN_STARTS, make_drive
from logger_layouts import PHONE_MOUNT, noisy, write_sensorlog
from scipy.spatial.transform import Rotation
from test_init_layouts import FS, _fill_in_participants, _init, _layout

from msdata.frames import detect_stills, estimate_mounting
from msdata.pipeline import analyse_drive, resolve_options
from msdata.session import load_session

# The drive is exact and the phone's noise (0.03 m/s², 0.002 rad/s) averages out over the stills and
# the slaloms (≈ 0.03° here); 1° leaves room for other library versions while staying far below the
# error this guards against, and leaks only sin 1° = 1.7 % of a_x into a_y.
TOL_DEG = 1.0
# Cutting 10 s only drops the first stop and part of the speed-up: tilt and yaw come from the same
# stills and turns otherwise (≈ 0.01° apart here).
CUT_TOL_DEG = 0.2


def _mounting(res: Any) -> Rotation:
    """The estimated vehicle_from_phone from the alignment table's Z-Y-X angles."""
    row = res.alignment.set_index("stream").loc["vehicle_imu"]
    angles = [row.mount_yaw_deg, row.mount_pitch_deg, row.mount_roll_deg]
    return Rotation.from_euler("ZYX", angles, degrees=True)


def _error_deg(est: Rotation, truth: Rotation = PHONE_MOUNT) -> float:
    return float(np.degrees((est.inv() * truth).magnitude()))


def _analyse(root: Path) -> Any:
    session = load_session(root)
    return analyse_drive(session, "trip", resolve_options(session, svc=False))


def _check_runs(res: Any, shift_s: float) -> None:
    """The three slaloms and nothing else (runs on the recording's timeline, which starts ``shift_s``
    after the drive's)."""
    runs = res.runs.sort_values("start_s")
    assert len(runs) == len(RUN_STARTS), runs
    np.testing.assert_allclose(runs.start_s, np.array(RUN_STARTS) - shift_s, atol=0.5)
    np.testing.assert_allclose(runs.end_s, np.array(RUN_STARTS) + RUN_S - shift_s, atol=0.5)


@pytest.fixture(scope="module")
def full(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Any]:
    root = _layout(tmp_path_factory.mktemp("phone"), "phone")
    _init(root)
    _fill_in_participants(root / "session.toml")
    return root, _analyse(root)


def test_phone_mounting_matches_the_truth_and_finds_three_runs(full: tuple[Path, Any]) -> None:
    _, res = full
    est = _mounting(res)
    assert _error_deg(est) < TOL_DEG, est.as_euler("ZYX", degrees=True)
    _check_runs(res, 0.0)


def test_phone_mounting_does_not_depend_on_where_the_recording_starts(
    full: tuple[Path, Any], tmp_path: Path
) -> None:
    """The same manifest on the recording without its first 10 s (the first stop and part of the
    speed-up): the same mounting, the same three runs."""
    root, res = full
    D = make_drive(FS, roll_gain=0.01)
    keep = D.t >= 10.0
    fields = {f.name: getattr(D, f.name)[keep] for f in dataclasses.fields(D)}
    (tmp_path / "trip").mkdir()
    write_sensorlog(tmp_path / "trip" / "sensorlog.csv", dataclasses.replace(D, **fields))
    shutil.copy(root / "session.toml", tmp_path / "session.toml")
    cut = _analyse(tmp_path)
    assert _error_deg(_mounting(cut), _mounting(res)) < CUT_TOL_DEG
    assert _error_deg(_mounting(cut)) < TOL_DEG
    _check_runs(cut, 10.0)


def test_a_steady_cruise_taken_for_a_still_does_not_turn_the_yaw() -> None:
    """``estimate_mounting`` on the phone's acc and gyro with the stills detected on them (the stops and
    the steady stretches): the windows around the stretches (speeding up before one, braking after
    one) are left out; only the stops' windows (speeding up after the first, braking before the last)
    give the yaw, and without the drive's turns a finding says why nothing was left."""
    D = make_drive(FS, roll_gain=0.01)
    acc = noisy(PHONE_MOUNT.inv().apply(D.f), 0.03, 1)
    gyr = noisy(PHONE_MOUNT.inv().apply(D.omega), 0.002, 2)
    stills = detect_stills(D.t, acc, gyr, rate_hz=FS)
    cruising = [s for s in stills if s[0] > 5.0 and s[1] < 100.0]
    assert len(cruising) >= 2  # the trap: steady stretches taken for stills
    est, fnd = estimate_mounting(D.t, acc=acc, gyr=gyr, rate_hz=FS, stills=stills)
    assert est.yaw_source == "" and not est.yaw_estimated
    (yaw,) = [f for f in fnd if f.code == "mounting_yaw"]
    assert "4 windows left out" in yaw.message
    est, _ = estimate_mounting(D.t, acc=acc, gyr=gyr, rate_hz=FS, stills=stills, from_drive=True)
    assert est.yaw_source == "turns" and _error_deg(est.rotation()) < TOL_DEG
    stops = [stills[0], stills[-1]]
    est, _ = estimate_mounting(D.t, acc=acc, gyr=gyr, rate_hz=FS, stills=stops)
    assert est.yaw_source == "stills" and _error_deg(est.rotation()) < TOL_DEG
