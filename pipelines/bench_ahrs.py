"""Accuracy of the orientation estimated from acc + gyro (:mod:`msdata.ahrs`) against the generator's truth;
prints JSON.

The sample-session generator (:func:`msdata.simulate.make_sample_session`, the sample's seed) writes its
vehicle IMU files (Xsens MTi-G export, 40 Hz: noise, bias, road vibration, lost packets, mounted −90°
about z plus a small tilt) and keeps the noise-free truth. Each drive's vehicle IMU is read as a user's
file is (``msdata.load_stream``), its orientation columns dropped, and its acc + gyro given to
:func:`msdata.ahrs.estimate_orientation`. The estimate, turned into vehicle axes with the true mounting
(``earth_from_vehicle = earth_from_sensor · vehicle_from_sensor⁻¹``), is compared with the true
``world_from_vehicle`` at the same instants: roll φ and pitch θ of the Z-Y-X decomposition (heading
free), errors in degrees, RMS and max over every sample of every drive (the first ``SETTLE_S`` of each
log, the filter's start-up, included). The file's own orientation (the simulated MTi-G filter, with
its errors) is scored the same way, for comparison.

Usage::

    python pipelines/bench_ahrs.py [--participants 6]

``--participants 6`` (the default) is the sample's design (24 drives' worth of files, a few minutes);
fewer is quicker and has other drives.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

import msdata
from msdata.ahrs import estimate_orientation
from msdata.frames import earth_from_body
from msdata.simulate import SAMPLE_SEED, SampleDesign, make_sample_session


def _angles_deg(earth_from_vehicle: Rotation) -> np.ndarray:
    """Roll and pitch (Z-Y-X), degrees, (n, 2)."""
    e = earth_from_vehicle.as_euler("ZYX", degrees=True)
    return np.column_stack([e[:, 2], e[:, 1]])


def _errors(out: Path, truth: dict[str, Any], signals: dict[str, Any]) -> dict[str, list[np.ndarray]]:
    errs: dict[str, list[np.ndarray]] = {"ahrs": [], "file": []}
    for drive, info in truth["drives"].items():
        sig = next(iter(signals[drive].values()))
        path = out / info["vehicle_file"]
        s = msdata.load_stream(path, "/vehicle/imu" if path.suffix in (".bag", ".mcap") else None)
        w, x, y, z = info["mountings"]["vehicle_imu"]["quat_wxyz"]
        vehicle_from_sensor = Rotation.from_quat([x, y, z, w])
        T = (s.t - sig.vehicle_offset_s) / sig.vehicle_scale
        ok = (sig.t_s[0] <= T) & (sig.t_s[-1] >= T)
        true = _angles_deg(Slerp(sig.t_s, sig.world_from_vehicle)(T[ok]))
        assert s.acc is not None and s.gyr is not None and s.quat is not None
        est = estimate_orientation(s.t, s.acc, s.gyr)
        q_est = earth_from_body(est.quat, reference_frame="ZUP", sensor_axes=s.sensor_axes)
        q_file = earth_from_body(s.quat, reference_frame=s.reference_frame, sensor_axes=s.sensor_axes)
        for key, q in (("ahrs", q_est), ("file", q_file)):
            fin = np.isfinite(q).all(axis=1) & ok
            ang = _angles_deg(Rotation.from_quat(q[fin]) * vehicle_from_sensor.inv())
            errs[key].append(ang - true[fin[ok]])
    return errs


def _summary(errs: list[np.ndarray]) -> dict[str, float]:
    e = np.vstack(errs)
    out = {}
    for i, name in enumerate(("roll", "pitch")):
        out[f"{name}_rms_deg"] = round(float(np.sqrt(np.mean(e[:, i] ** 2))), 3)
        out[f"{name}_max_deg"] = round(float(np.max(np.abs(e[:, i]))), 3)
    out["samples"] = int(e.shape[0])
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--participants", type=int, default=6)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        design = replace(SampleDesign(), n_participants=args.participants)
        signals: dict[str, Any] = {}
        truth = make_sample_session(Path(tmp), seed=SAMPLE_SEED, design=design, signals=signals)
        errs = _errors(Path(tmp), truth, signals)
    result = {
        "what": "roll and pitch error (deg) of the vehicle IMU's orientation against the generator's truth",
        "participants": args.participants,
        "drives": len(errs["ahrs"]),
        "ahrs_from_acc_gyro": _summary(errs["ahrs"]),
        "file_orientation": _summary(errs["file"]),
        "wall_s": round(time.perf_counter() - t0, 1),
    }
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
