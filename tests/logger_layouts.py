"""Files in the layouts real loggers write (``docs/importers.md``, "Phone loggers and CAN exports"),
generated from the exact kinematics of a ``car_drive.make_drive`` drive with a little sensor noise: an
iOS SensorLog CSV (three streams in one file), a CAN export (irregular 11–12 Hz, local date-times with
microseconds and no zone, lateral acceleration positive to the right, speed in mph) and an Android app's
per-sensor files in earth axes (UNIX ns, axes written z, y, x). Shared by ``tests/test_init_layouts.py``
and ``tests/test_docs_importers.py``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from car_drive import G
from scipy.spatial.transform import Rotation

from msdata import build_stream
from msdata.io import write_columns_csv

PHONE_MOUNT = Rotation.from_euler("xyz", [75.0, 0.0, -90.0], degrees=True)  # vehicle_from_phone
HEAD_PHONE_MOUNT = Rotation.from_euler("xyz", [0.0, 80.0, 10.0], degrees=True)  # vehicle_from_head_phone
ANDROID_T0_NS = 1_698_501_144_401_773_000
CAN_START = "2018-04-08 10:31:37.370000"  # local time of the CAN's first row
CAN_DELAY_S = 0.6  # the CAN logger started this long after the phone


def noisy(x: Any, sd: float, seed: int) -> Any:
    return x + np.random.default_rng(seed).normal(0.0, sd, np.shape(x))


def write_sensorlog(path: Path, D: Any) -> None:
    """A SensorLog CSV: acc in g with CoreMotion's sign, gyro, attitude (z up, heading arbitrary)."""
    phone_from_vehicle = PHONE_MOUNT.inv()
    t = D.t + 5000.0  # seconds since the phone's reboot
    acc = build_stream(name="accelerometer", t_s=t, acc=noisy(phone_from_vehicle.apply(D.f), 0.03, 1))
    gyr = build_stream(name="gyro", t_s=t, gyr=noisy(phone_from_vehicle.apply(D.omega), 0.002, 2))
    att = (Rotation.from_euler("z", 1.1) * D.R * PHONE_MOUNT).as_quat()
    motion = build_stream(name="motion", t_s=t, quat=att, reference_frame="ZUP")
    write_columns_csv(path, {"accelerometer": acc, "gyro": gyr, "motion": motion}, "sensorlog")


def write_can(path: Path, D: Any) -> Any:
    """A CAN export: irregular 11–12 Hz, local date-times with microseconds and no zone, elapsed
    seconds, speed in mph, lateral acceleration in g positive to the right, no vertical axis. Returns
    the rows' times on the drive's clock (s)."""
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(1 / 12, 1 / 11, int(D.t[-1] * 12)))
    t = t[t < D.t[-1] - 1.0] + CAN_DELAY_S
    start = pd.Timestamp(CAN_START)
    frame = pd.DataFrame(
        {
            "Time": (start + pd.to_timedelta(t - t[0], unit="s")).strftime("%Y-%m-%d %H:%M:%S.%f"),
            "Seconds": np.round(t - t[0], 6),
            "Speed (MPH)": np.round(np.interp(t, D.t, D.v) / 0.44704, 3),
            "Steering Angle": np.round(np.interp(t, D.t, D.a_y) * 20.0, 2),
            "Lateral Gs": np.round(-np.interp(t, D.t, D.f[:, 1]) / G, 5),
            "Acceleration Gs": np.round(np.interp(t, D.t, D.f[:, 0]) / G, 5),
        }
    )
    frame.to_csv(path, index=False)
    return t


def write_android(root: Path, D: Any) -> None:
    """Android per-sensor files in earth axes (ENU), ``time`` in UNIX ns, ``seconds_elapsed``, z, y, x."""
    t_ns = ANDROID_T0_NS + np.rint(D.t * 1e9).astype(np.int64)
    up = np.array([0.0, 0.0, G])
    vectors = {
        "TotalAcceleration": noisy(D.R.apply(D.f), 0.03, 3),
        "Gyroscope": noisy(D.R.apply(D.omega), 0.002, 4),
        "Magnetometer": noisy(np.tile([0.0, 20.0, -40.0], (D.t.size, 1)), 0.5, 5),
        "Accelerometer": noisy(D.R.apply(D.f) - up, 0.03, 6),  # Sensor Logger: without gravity
    }
    for name, v in vectors.items():
        frame = pd.DataFrame(
            {"time": t_ns, "seconds_elapsed": np.round(D.t, 6), "z": v[:, 2], "y": v[:, 1], "x": v[:, 0]}
        )
        frame.to_csv(root / f"{name}.csv", index=False, float_format="%.6f")


def write_android_head(folder: Path, D: Any) -> None:
    """A second phone on the driver's head, rigid with the car (``HEAD_PHONE_MOUNT``), as an Android
    app writes it: per-sensor files (Accelerometer with gravity, Gyroscope) in the phone's own axes, no
    orientation file, UNIX ns, axes written z, y, x."""
    folder.mkdir(parents=True, exist_ok=True)
    t_ns = ANDROID_T0_NS + np.rint(D.t * 1e9).astype(np.int64)
    head_from_vehicle = HEAD_PHONE_MOUNT.inv()
    vectors = {
        "Accelerometer": noisy(head_from_vehicle.apply(D.f), 0.03, 8),
        "Gyroscope": noisy(head_from_vehicle.apply(D.omega), 0.002, 9),
    }
    for name, v in vectors.items():
        frame = pd.DataFrame(
            {"time": t_ns, "seconds_elapsed": np.round(D.t, 6), "z": v[:, 2], "y": v[:, 1], "x": v[:, 0]}
        )
        frame.to_csv(folder / f"{name}.csv", index=False, float_format="%.6f")
