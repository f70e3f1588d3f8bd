"""Write a small phone-only example session: one iPhone SensorLog CSV of a simulated pylon slalom, no head
sensor, one passenger whose head moves with the car (docs/importers.md, "Phone loggers and CAN exports").

    python pipelines/make_phone_example.py [FOLDER]      # default ./phone-example
    msdata run FOLDER

The car is msdata's single-track slalom model (``msdata.simulate.simulate_slalom``: 30 km/h, pylons 15 m
apart); the phone sits in a holder on the dashboard (screen toward the driver, rotated as
``PHONE_MOUNT``) and logs at 50 Hz what CoreMotion gives: acceleration in g with the opposite sign of
specific force, the gyro, and its attitude in a z-vertical frame of arbitrary heading. The manifest gives
the phone's mounting in its holder: the simulated car never stops and has no speed channel, and for an
IMU a car driving straight at a constant speed is indistinguishable from one standing still, so
``mounting = "estimate"`` would need a real stop (or a speed) to find the phone's yaw.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from msdata import build_stream
from msdata.io import write_columns_csv
from msdata.simulate import simulate_slalom

RATE_HZ = 50.0
REBOOT_S = 86_400.0  # SensorLog's times count from the phone's reboot
PHONE_MOUNT = Rotation.from_euler("xyz", [80.0, 0.0, -90.0], degrees=True)  # vehicle_from_phone

MANIFEST = """# A phone-only drive: written by pipelines/make_phone_example.py
schema = 1

[session]
name = "phone-example"
description = "One iPhone SensorLog CSV of a simulated pylon slalom; no head sensor."

[analysis]
params = ["wada2018"]

[[sensors]]
id = "iphone"
kind = "vehicle_imu"
format = "columns"
options = { preset = "sensorlog" }
mounting = { euler_deg = [80.0, 0.0, -90.0], sequence = "xyz" }   # vehicle_from_phone (PHONE_MOUNT)

[[participants]]
id = "P01"

[[drives]]
id = "P01-slalom"
condition = "mild"
runs = [1]
passenger = "P01"
vehicle_imu = [
  { sensor = "iphone", file = "sensorlog.csv", stream = "accelerometer" },
  { sensor = "iphone", file = "sensorlog.csv", stream = "gyro" },
  { sensor = "iphone", file = "sensorlog.csv", stream = "motion" },
]
head_orientation.passenger = "vehicle"
"""


def make_phone_example(folder: Path) -> Path:
    """Write ``sensorlog.csv`` and ``session.toml`` into ``folder``; returns the manifest path."""
    car = simulate_slalom(n_pylons=9, lead_out_s=6.0, rate_hz=RATE_HZ)
    world_from_vehicle = Rotation.from_euler(
        "ZYX", np.column_stack([car.yaw_rad, car.pitch_rad, car.roll_rad])
    )
    phone_from_vehicle = PHONE_MOUNT.inv()
    t = car.t + REBOOT_S
    zup_from_world = Rotation.from_euler("z", 2.1)  # CoreMotion's arbitrary heading
    streams = {
        "accelerometer": build_stream(name="accelerometer", t_s=t, acc=phone_from_vehicle.apply(car.acc)),
        "gyro": build_stream(name="gyro", t_s=t, gyr=phone_from_vehicle.apply(car.gyr)),
        "motion": build_stream(
            name="motion",
            t_s=t,
            quat=(zup_from_world * world_from_vehicle * PHONE_MOUNT).as_quat(),
            reference_frame="ZUP",
        ),
    }
    folder.mkdir(parents=True, exist_ok=True)
    write_columns_csv(folder / "sensorlog.csv", streams, "sensorlog", decimals=7)
    manifest = folder / "session.toml"
    manifest.write_text(MANIFEST, encoding="utf-8")
    return manifest


if __name__ == "__main__":
    out = make_phone_example(Path(sys.argv[1] if len(sys.argv) > 1 else "phone-example"))
    print(out)
