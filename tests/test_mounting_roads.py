"""Mounting estimation that survives real roads: a stop on a tilted road, stills that disagree, no still
at all, the yaw from braking and accelerating or from the turns (``msdata.frames.estimate_mounting`` with
``from_drive``), against a car whose kinematics are exact (``car_drive.make_drive``)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from car_drive import G, make_drive
from scipy.spatial.transform import Rotation

from msdata.frames import estimate_mounting

FS = 100.0
MOUNT = Rotation.from_euler("xyz", [3.0, -2.0, 30.0], degrees=True)  # vehicle_from_sensor


def _sensor(D: Any) -> tuple[np.ndarray, np.ndarray]:
    return MOUNT.inv().apply(D.f), MOUNT.inv().apply(D.omega)


def _error_deg(est: Any) -> float:
    return float(np.degrees((est.rotation() * MOUNT.inv()).magnitude()))


def _straight_bias(D: Any, est: Any, acc: np.ndarray) -> float:
    """Mean a_y (vehicle axes, as estimated) while the car drives straight at constant speed."""
    straight = (D.t > 10.0) & (D.t < 19.0)
    return float(np.mean(est.rotation().apply(acc[straight])[:, 1]))


def test_one_stop_on_a_tilted_road() -> None:
    """One stop on a road tilted 2.6°: the stills alone take the road as level (a_y bias g sin 2.6° =
    0.445 m/s²); the drive's mean specific force finds the tilt, warns, and removes the bias."""
    D = make_drive(FS, tilt_deg=-2.6)
    acc, gyr = _sensor(D)
    kw: dict[str, Any] = {"acc": acc, "gyr": gyr, "rate_hz": FS, "stills": [(0.0, 4.99)]}
    naive, _ = estimate_mounting(D.t, **kw)
    assert abs(_straight_bias(D, naive, acc)) == pytest.approx(G * math.sin(math.radians(2.6)), rel=0.02)
    est, fnd = estimate_mounting(D.t, **kw, from_drive=True, speed_m_s=D.v)
    (tilt,) = [f for f in fnd if f.code == "mounting_road_tilt"]
    assert tilt.severity == "warning" and "2.6°" in tilt.message and "drive's mean is used" in tilt.message
    assert est.source == "drive" and est.residual_deg == pytest.approx(2.6, abs=0.1)
    assert abs(_straight_bias(D, est, acc)) < 0.02
    assert _error_deg(est) < 0.1 and est.yaw_source == "stills"


def test_stills_that_disagree_give_way_to_the_drive() -> None:
    """The first stop on a road tilted 5°, the last one level: the stills' postures disagree by more than
    2°, so the drive's mean specific force sets the tilt."""
    D = make_drive(FS, tilt_deg=5.0)
    acc, gyr = _sensor(D)
    stills = [(0.0, 4.99), (105.0, 119.0)]
    est, fnd = estimate_mounting(
        D.t, acc=acc, gyr=gyr, rate_hz=FS, stills=stills, from_drive=True, speed_m_s=D.v
    )
    (dis,) = [f for f in fnd if f.code == "mounting_stills_disagree"]
    assert "drive's mean specific force is used" in dis.message
    # the stills' mean posture (weighted by samples) is 5° · 500/1900 off the level, each still further
    assert est.spread_deg == pytest.approx(5.0 * 1400 / 1900, abs=0.05)
    assert est.residual_deg == pytest.approx(5.0 * 500 / 1900, abs=0.05)
    assert est.source == "drive" and _error_deg(est) < 0.1
    naive, _ = estimate_mounting(D.t, acc=acc, gyr=gyr, rate_hz=FS, stills=stills)
    assert _error_deg(naive) > 1.0


def test_agreeing_stills_are_kept() -> None:
    """Level stops: the stills are used, the residual against the drive's mean is small, no warning."""
    D = make_drive(FS, vibration=0.3)
    acc, gyr = _sensor(D)
    est, fnd = estimate_mounting(
        D.t, acc=acc, gyr=gyr, rate_hz=FS, stills=[(0.0, 4.5), (105.0, 119.0)], from_drive=True, speed_m_s=D.v
    )
    assert est.source == "stills" and est.residual_deg < 0.2
    assert not {"mounting_road_tilt", "mounting_stills_disagree"} & {f.code for f in fnd}
    assert _error_deg(est) < 0.05


@pytest.mark.parametrize("speed", [True, False])
def test_no_still_at_all_the_drive_gives_tilt_and_yaw(speed: bool) -> None:
    """Without any still period: the tilt from the mean specific force, the yaw from the speed's
    derivative (braking and accelerating) or, without a speed, from the turns (a_y = v·r)."""
    D = make_drive(FS, vibration=0.3)
    acc, gyr = _sensor(D)
    est, fnd = estimate_mounting(
        D.t, acc=acc, gyr=gyr, rate_hz=FS, stills=[], from_drive=True, speed_m_s=D.v if speed else None
    )
    (warn,) = [f for f in fnd if f.code == "mounting_from_drive"]
    assert warn.severity == "warning"
    assert est.source == "drive" and est.yaw_source == ("speed" if speed else "turns")
    assert est.yaw_deg == pytest.approx(30.0, abs=1.0)
    assert _error_deg(est) < 1.0
    # without the drive fallback: identity and an error, as before
    ident, fnd = estimate_mounting(D.t, acc=acc, gyr=gyr, rate_hz=FS, stills=[])
    assert _error_deg(ident) > 30 and [f.code for f in fnd] == ["still_missing"]
