"""The sample session's recordings: the true motion (:mod:`msdata.simulate.sample_motion`) sampled by
each device on its own clock, with its noise, biases, mounting and lost samples, and written in its
format (Xsens MT Manager text, the InterSense logger's and the wireless accelerometer's CSV with a
column map, a ROS1 bag, an MCAP file), with what was written (:class:`DriveInfo`, :class:`RecordedDrive`)
for the manifest and ``truth.json``."""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata.fileio import atomic_write_text
from msdata.simulate.head import smooth_noise
from msdata.simulate.sample_motion import (
    EPOCH_UTC_NS,
    EPOCH_UTC_S,
    G_LOCAL_M_S2,
    R_NED_FROM_ENU,
    FloatArray,
    SampleDesign,
    TrueDrive,
    TrueHead,
)
from msdata.simulate.sample_truth import TruthSignals

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

    from msdata.stream import Stream


__all__ = [
    "DeviceClock",
    "DriveInfo",
    "DrivePlan",
    "RecordedDrive",
    "Rig",
    "quat_wxyz",
    "write_drive",
]


# =============================================================================== device sampling


@dataclass(frozen=True)
class DeviceClock:
    """Device clock τ = start + (1 + drift) · T (true time T, s)."""

    start_s: float
    drift_ppm: float

    def tau(self, T: FloatArray | float) -> FloatArray:
        return np.asarray(self.start_s + (1.0 + 1e-6 * self.drift_ppm) * np.asarray(T), dtype=np.float64)

    def true_time(self, tau: FloatArray) -> FloatArray:
        return np.asarray((tau - self.start_s) / (1.0 + 1e-6 * self.drift_ppm), dtype=np.float64)


def _sample_times(
    clock: DeviceClock,
    T0: float,
    T1: float,
    rate_hz: float,
    rng: np.random.Generator,
    *,
    jitter_s: float = 0.0,
    quantum_s: float | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Device times τ_k = τ(T0) + k/rate (+ jitter, quantised) within [T0, T1]; returns (τ, T)."""
    tau0 = float(clock.tau(T0))
    n = math.floor((float(clock.tau(T1)) - tau0) * rate_hz) + 1
    tau = tau0 + np.arange(n) / rate_hz
    if jitter_s:
        tau = tau + rng.normal(0.0, jitter_s, n)
    if quantum_s:
        # k / (1/q) with an integer 1/q is the float nearest the decimal the device prints (k · q is not)
        per_s = round(1.0 / quantum_s)
        tau = (
            np.round(tau * per_s) / per_s
            if abs(per_s * quantum_s - 1.0) < 1e-12
            else np.round(tau / quantum_s) * quantum_s
        )
    tau = np.maximum.accumulate(tau)
    ok = np.concatenate([[True], np.diff(tau) > 0])
    tau = tau[ok]
    T = clock.true_time(tau)
    inside = (T >= T0) & (T <= T1)
    return tau[inside], T[inside]


def _interp_vec(T_new: FloatArray, T: FloatArray, v: FloatArray) -> FloatArray:
    return np.column_stack([np.interp(T_new, T, v[:, i]) for i in range(v.shape[1])])


def _interp_rot(T_new: FloatArray, T: FloatArray, rot: Rotation) -> Rotation:
    from scipy.spatial.transform import Slerp

    return Slerp(T, rot)(np.clip(T_new, T[0], T[-1]))


def _mapping(dev: DeviceClock, ref: DeviceClock, tau0: float) -> dict[str, float]:
    """The manifest's clock convention: t_ref = τ + offset_s + drift_ppm·1e-6·(τ − τ0)."""
    slope = (1.0 + 1e-6 * ref.drift_ppm) / (1.0 + 1e-6 * dev.drift_ppm)
    offset = float(ref.tau(dev.true_time(np.array([tau0]))[0]) - tau0)
    return {"offset_s": offset, "drift_ppm": (slope - 1.0) * 1e6, "tau0_s": tau0}


def quat_wxyz(rot: Rotation) -> list[float]:
    q = rot.as_quat()
    return [float(q[3]), float(q[0]), float(q[1]), float(q[2])]


def _drop(n: int, rng: np.random.Generator, singles: int, burst: int = 0) -> NDArray[np.intp]:
    """Indices of lost samples: ``singles`` isolated ones and one burst of ``burst`` consecutive ones."""
    idx: set[int] = set()
    lo, hi = max(5, n // 20), n - max(5, n // 20)
    if hi - lo <= singles + burst + 2:
        return np.zeros(0, dtype=np.intp)
    for k in rng.choice(np.arange(lo, hi), size=singles, replace=False):
        idx.add(int(k))
    if burst:
        start = int(rng.integers(lo, hi - burst))
        idx.update(range(start, start + burst))
    return np.array(sorted(idx), dtype=np.intp)


def _stream(name: str, tau_s: FloatArray, *, epoch_ns: int = 0, **kw: Any) -> Stream:
    """A stream whose absolute times are ``epoch_ns`` + τ (τ in s on the device's clock)."""
    from msdata.stream import build_stream

    t_ns = epoch_ns + np.rint(tau_s * 1e9).astype(np.int64)
    return build_stream(name=name, t_ns=t_ns, **kw)


def _waa_map() -> str:
    return (
        "# Column map of the wireless head accelerometer logger (msdata.io.columns)\n"
        'delimiter = ","\n\n[[stream]]\nname = "waa"\n'
        'time = { column = "time_ms", unit = "ms" }\n'
        'acc = { columns = ["ax_g", "ay_g", "az_g"], unit = "g" }\n'
    )


@dataclass(frozen=True)
class DrivePlan:
    """One drive to generate: its id, occupants, condition (name, speed m/s, pylon gap m), runs, and how
    it is recorded (``text``, ``rosbag`` or ``mcap``)."""

    drive_id: str
    driver: str
    passenger: str
    condition: str
    speed: float
    gap: float
    runs: list[int]
    fmt: str

    def occupants(self) -> tuple[tuple[str, str], tuple[str, str]]:
        """(role, participant) of the driver and the passenger."""
        return (("driver", self.driver), ("passenger", self.passenger))


@dataclass
class RecordedDrive:
    """A drive simulated and written: its plan, truth, folder (relative) and files, and the drive on the
    vehicle timeline (seconds since the first sample of the vehicle stream as msdata reads it): the
    vehicle stream's epoch, the truth signals per role, the run windows and the still periods."""

    plan: DrivePlan
    dr: TrueDrive
    heads: dict[str, TrueHead]
    rel: Path
    info: DriveInfo
    epoch_ns: int
    sigs: dict[str, TruthSignals]
    windows: list[dict[str, Any]]
    stills: list[dict[str, float]]
    vehicle_end_s: float = math.nan  # the vehicle stream's last sample, vehicle timeline
    laptop_start_s: float = math.nan  # the laptop clock at the drive's true time 0
    laptop_scale: float = 1.0  # laptop seconds per true second
    after: str | None = None  # the drive recorded just before in the same exposure cell
    gap_before_s: float | None = None  # laptop time from its vehicle's last sample to this one's first

    def laptop_time(self, T: float) -> float:
        """The laptop clock at true time ``T`` of this drive (one clock for the whole session)."""
        return self.laptop_start_s + self.laptop_scale * T

    def vehicle_true_time(self, t_v: float) -> float:
        """True time of a vehicle-timeline instant."""
        sig = self.sigs["driver"]
        return (t_v - sig.vehicle_offset_s) / sig.vehicle_scale


# ================================================================================ writing a drive


def _orientation_errors(
    n: int,
    rate_hz: float,
    rng: np.random.Generator,
    *,
    tilt_deg: float,
    yaw_deg: float,
    yaw_offset_deg: float,
) -> Rotation:
    """Slowly varying orientation-filter errors (earth side): yaw offset + drift-like noise, tilt noise."""
    from scipy.spatial.transform import Rotation

    yaw = yaw_offset_deg + smooth_noise(n, rate_hz, yaw_deg, 0.02, rng)
    pitch = smooth_noise(n, rate_hz, tilt_deg, 0.05, rng)
    roll = smooth_noise(n, rate_hz, tilt_deg, 0.05, rng)
    return Rotation.from_euler("ZYX", np.column_stack([yaw, pitch, roll]), degrees=True)


def _vehicle_samples(
    dr: TrueDrive,
    T_k: FloatArray,
    *,
    vehicle_from_mtig: Rotation,
    acc_bias: FloatArray,
    gyr_bias: FloatArray,
    rng: np.random.Generator,
    rate_hz: float,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Xsens acc (m/s²), gyr (rad/s) in sensor axes and orientation ENU_from_sensor (xyzw) at times T_k."""
    g = np.array([0.0, 0.0, G_LOCAL_M_S2])
    mtig_from_vehicle = vehicle_from_mtig.inv()
    rot = _interp_rot(T_k, dr.t, dr.world_from_vehicle)
    f_body = rot.inv().apply(_interp_vec(T_k, dr.t, dr.acc_world["imu"]) + g)
    w_body = _interp_vec(T_k, dr.t, dr.omega_vehicle)
    n = T_k.size
    moving = np.clip(np.interp(T_k, dr.t, dr.speed) / 11.0, 0.0, 1.2)[:, None]
    acc = (
        mtig_from_vehicle.apply(f_body)
        + acc_bias
        + rng.normal(0.0, 0.012, (n, 3))
        + moving * rng.normal(0.0, 1.0, (n, 3)) * np.array([0.05, 0.05, 0.15])  # road and engine vibration
    )
    gyr = (
        mtig_from_vehicle.apply(w_body)
        + gyr_bias
        + rng.normal(0.0, 0.003, (n, 3))
        + moving * rng.normal(0.0, 0.006, (n, 3))
    )
    err = _orientation_errors(
        n, rate_hz, rng, tilt_deg=0.15, yaw_deg=0.5, yaw_offset_deg=float(rng.normal(0.0, 2.0))
    )
    quat = (err * rot * vehicle_from_mtig).as_quat()
    return acc, gyr, np.asarray(quat, dtype=np.float64)


def _ic3_samples(
    head: TrueHead,
    T: FloatArray,
    T_k: FloatArray,
    *,
    mount: Rotation,
    yaw_ref_deg: float,
    yaw_drift_deg_min: float,
    rng: np.random.Generator,
    frd: bool,
) -> tuple[FloatArray, FloatArray]:
    """InertiaCube3 orientation reference_from_sensor (xyzw; NED/FRD for the logger, ENU/FLU via ROS)
    and angular velocity in sensor axes (rad/s) at true times T_k."""
    from scipy.spatial.transform import Rotation

    r_wh = _interp_rot(T_k, T, head.world_from_head)
    yaw_ref = np.radians(yaw_ref_deg + yaw_drift_deg_min * T_k / 60.0)
    noise = Rotation.from_rotvec(rng.normal(0.0, math.radians(0.03), (T_k.size, 3)))
    sensor_in_world = r_wh * mount * noise  # ENU_from_FLU-sensor
    if frd:
        ref = Rotation.from_euler("z", yaw_ref[:, None]) * Rotation.from_matrix(R_NED_FROM_ENU)
        q = ref * sensor_in_world * Rotation.from_euler("x", 180.0, degrees=True)
    else:
        q = Rotation.from_euler("z", -yaw_ref[:, None]) * sensor_in_world
    w = mount.inv().apply(_interp_vec(T_k, T, head.omega)) + rng.normal(0.0, 0.004, (T_k.size, 3))
    return np.asarray(q.as_quat(), dtype=np.float64), w


@dataclass(frozen=True)
class Rig:
    """The vehicle IMU as mounted for the whole session: nominal and true vehicle_from_sensor, biases."""

    nominal: Rotation
    vehicle_from_mtig: Rotation
    acc_bias: FloatArray
    gyr_bias: FloatArray


@dataclass
class DriveInfo:
    """What writing a drive produced: the files (in writing order), truth.json's clock mappings,
    mountings, sensor errors and lost samples per sensor key (``head_acc.driver``), the sensors' files
    for the manifest, and the vehicle stream's clock and first device time."""

    files: list[str] = field(default_factory=list)
    clocks: dict[str, dict[str, Any]] = field(default_factory=dict)
    mountings: dict[str, dict[str, Any]] = field(default_factory=dict)
    errors: dict[str, dict[str, Any]] = field(default_factory=dict)
    lost: dict[str, dict[str, Any]] = field(default_factory=dict)
    vehicle_file: str = ""
    vehicle_stream: str | None = None  # the ROS topic of the vehicle IMU in a binary file
    ic3_files: dict[str, str] = field(default_factory=dict)  # role → the logger's csv
    waa_files: dict[str, str] = field(default_factory=dict)  # role → the accelerometer's csv
    binary_file: str = ""  # the ROS recording, if any
    vehicle_clock: DeviceClock = DeviceClock(0.0, 0.0)
    vehicle_first_tau_s: float = math.nan


@dataclass
class _DriveWriter:
    """A drive being written: the session folder and the drive's (relative), the format (``text``,
    ``rosbag``, ``mcap``), the design, the drive's truth, the random stream, the ROS laptop's clock, and
    what has been written so far (``info``, the ROS topics)."""

    out: Path
    rel: Path
    fmt: str
    d: SampleDesign
    dr: TrueDrive
    rng: np.random.Generator
    laptop: DeviceClock
    info: DriveInfo = field(default_factory=DriveInfo)
    streams: dict[str, Stream] = field(default_factory=dict)

    @property
    def text(self) -> bool:
        """Recorded as text files (else as one ROS recording plus the accelerometer files)."""
        return self.fmt == "text"

    def span(self) -> tuple[float, float]:
        """The drive's first and last true time, s."""
        return float(self.dr.t[0]), float(self.dr.t[-1])

    def add_file(self, rel: Path) -> str:
        """Record a written file (relative to the session folder)."""
        self.info.files.append(str(rel))
        return str(rel)


@dataclass(frozen=True)
class _Cap:
    """One occupant's cap sensors: the head truth, the orientation sensor's and the accelerometer's
    mountings (head_from_sensor), the orientation sensor's yaw reference (deg) and drift (deg/min)."""

    role: str
    head: TrueHead
    mount_h: Rotation
    mount_a: Rotation
    yaw_ref_deg: float
    yaw_drift_deg_min: float


def write_drive(
    out: Path,
    rel: Path,
    *,
    fmt: str,
    d: SampleDesign,
    dr: TrueDrive,
    heads: Mapping[str, TrueHead],
    rng: np.random.Generator,
    rig: Rig,
    laptop: DeviceClock,
) -> DriveInfo:
    """Write one drive's recordings into ``out / rel``: the vehicle IMU, both caps' orientation sensors
    and accelerometers (text files, or a ROS bag / MCAP file with the accelerometers beside it)."""
    w = _DriveWriter(out, rel, fmt, d, dr, rng, laptop)
    mount_h, mount_a = _cap_mountings(w, rig)
    if w.text:
        _write_mtig(w, rig)
    else:
        _ros_vehicle(w, rig)
    for role in ("driver", "passenger"):
        cap = _cap(w, role, heads[role], mount_h[role], mount_a[role])
        if w.text:
            _write_ic3(w, cap)
        else:
            _ros_head(w, cap)
        _write_waa(w, cap)
    if not w.text:
        _write_ros(w)
    return w.info


def _cap_mountings(w: _DriveWriter, rig: Rig) -> tuple[dict[str, Rotation], dict[str, Rotation]]:
    """The caps' sensors as mounted for this drive (orientation sensors, then accelerometers, each in any
    of four directions); the mountings' truth, with the vehicle IMU's."""
    from scipy.spatial.transform import Rotation

    rng = w.rng
    mount_h = {
        role: Rotation.from_euler(
            "ZYX", [rng.normal(0, 5.0), rng.normal(0, 6.0), rng.normal(0, 3.0)], degrees=True
        )
        for role in ("driver", "passenger")
    }
    mount_a = {
        role: Rotation.from_euler(
            "ZYX",
            [90.0 * int(rng.integers(0, 4)) + rng.normal(0, 5.0), rng.normal(0, 8.0), rng.normal(0, 4.0)],
            degrees=True,
        )
        for role in ("driver", "passenger")
    }
    w.info.mountings["vehicle_imu"] = {"quat_wxyz": quat_wxyz(rig.vehicle_from_mtig)}
    for role in ("driver", "passenger"):
        w.info.mountings[f"head_orientation.{role}"] = {"quat_wxyz": quat_wxyz(mount_h[role])}
        w.info.mountings[f"head_acc.{role}"] = {"quat_wxyz": quat_wxyz(mount_a[role])}
    return mount_h, mount_a


def _write_mtig(w: _DriveWriter, rig: Rig) -> None:
    """The Xsens MT Manager export on the Xsens' own clock, with a few lost packets."""
    from msdata.io import write_xsens

    rng, d = w.rng, w.d
    T0, T1 = w.span()
    clk_v = DeviceClock(
        start_s=round(float(rng.uniform(200.0, 4000.0)), 4), drift_ppm=float(rng.uniform(-15, 15))
    )
    tau_v, T_v = _sample_times(clk_v, T0, T1, d.vehicle_rate_hz, rng, quantum_s=1e-4)
    acc, gyr, quat = _vehicle_samples(
        w.dr, T_v, vehicle_from_mtig=rig.vehicle_from_mtig, acc_bias=rig.acc_bias, gyr_bias=rig.gyr_bias,
        rng=rng, rate_hz=d.vehicle_rate_hz,
    )  # fmt: skip
    lost = _drop(tau_v.size, rng, singles=3, burst=2)
    vs = _stream(
        "mtig", tau_v, acc=acc, gyr=gyr, quat=quat, reference_frame="ENU", nominal_rate_hz=d.vehicle_rate_hz
    )
    vfile = w.rel / "mtig.txt"
    write_xsens(
        w.out / vfile, vs, orientation="euler", decimals=3, drop_packets=lost,
        packet_counter_start=int(rng.integers(0, 65536)), update_rate_hz=d.vehicle_rate_hz,
    )  # fmt: skip
    w.info.vehicle_file = w.add_file(vfile)
    w.info.lost["vehicle_imu"] = {"count": int(lost.size), "device_times_s": tau_v[lost].tolist()}
    w.info.vehicle_clock = clk_v
    keep = np.setdiff1d(np.arange(tau_v.size), lost)
    w.info.vehicle_first_tau_s = float(tau_v[keep[0]])


def _ros_vehicle(w: _DriveWriter, rig: Rig) -> None:
    """The ``/vehicle/imu`` topic: the Xsens samples on its own clock, stamped by the ROS driver with the
    laptop's receive time; the vehicle timeline is the laptop clock minus the latency."""
    rng, d = w.rng, w.d
    T0, T1 = w.span()
    lat_v = 0.008
    clk_x = DeviceClock(start_s=float(rng.uniform(200.0, 4000.0)), drift_ppm=float(rng.uniform(-15, 15)))
    _, T_v = _sample_times(clk_x, T0, T1, d.ros_vehicle_rate_hz, rng)
    acc, gyr, quat = _vehicle_samples(
        w.dr, T_v, vehicle_from_mtig=rig.vehicle_from_mtig, acc_bias=rig.acc_bias, gyr_bias=rig.gyr_bias,
        rng=rng, rate_hz=d.ros_vehicle_rate_hz,
    )  # fmt: skip
    stamp_v = w.laptop.tau(T_v) + lat_v + rng.normal(0.0, 0.001, T_v.size)
    stamp_v = np.maximum.accumulate(stamp_v) + 1e-7 * np.arange(T_v.size)
    w.streams["/vehicle/imu"] = _stream(
        "/vehicle/imu",
        stamp_v,
        epoch_ns=EPOCH_UTC_NS,
        acc=acc,
        gyr=gyr,
        quat=quat,
        reference_frame="ENU",
        frame_id="mtig",
    )
    # the offsets of the other devices are relative to this clock
    w.info.vehicle_clock = DeviceClock(start_s=w.laptop.start_s + lat_v, drift_ppm=w.laptop.drift_ppm)
    w.info.vehicle_first_tau_s = float(stamp_v[0])


def _cap(w: _DriveWriter, role: str, head: TrueHead, mount_h: Rotation, mount_a: Rotation) -> _Cap:
    """One cap's sensors; the orientation sensor boresighted when its logger starts (yaw ≈ 0 with the
    head looking along the car's heading), with a slow yaw drift."""
    heading0 = math.degrees(float(w.dr.yaw_world[0]))
    boresight = float(w.rng.normal(0.0, 3.0))
    yaw_ref = (heading0 - 90.0 if w.text else heading0) + boresight
    yaw_drift = float(w.rng.uniform(-0.5, 0.5))
    w.info.errors[f"head_orientation.{role}"] = {
        "yaw_reference_deg": yaw_ref,
        "yaw_drift_deg_per_min": yaw_drift,
    }
    return _Cap(role, head, mount_h, mount_a, yaw_ref, yaw_drift)


def _write_ic3(w: _DriveWriter, cap: _Cap) -> None:
    """The InertiaCube3 logger's csv (NED / FRD, degrees) on its own clock, with jitter and dropped rows."""
    from msdata.io import write_columns_csv

    rng, role = w.rng, cap.role
    T0, T1 = w.span()
    clk = DeviceClock(start_s=round(float(rng.uniform(0.5, 20.0)), 4), drift_ppm=float(rng.uniform(-60, 60)))
    a0, a1 = T0 + float(rng.uniform(0.2, 0.8)), T1 - float(rng.uniform(0.1, 0.4))
    tau, T_h = _sample_times(clk, a0, a1, w.d.head_orientation_rate_hz, rng, jitter_s=3e-4, quantum_s=1e-3)
    q, _w = _ic3_samples(
        cap.head,
        w.dr.t,
        T_h,
        mount=cap.mount_h,
        yaw_ref_deg=cap.yaw_ref_deg,
        yaw_drift_deg_min=cap.yaw_drift_deg_min,
        rng=rng,
        frd=True,
    )
    lost = _drop(tau.size, rng, singles=int(rng.integers(0, 4)))
    keep = np.setdiff1d(np.arange(tau.size), lost)
    hs = _stream(f"ic3_{role}", tau[keep], quat=q[keep], reference_frame="NED", sensor_axes="FRD")
    f = w.rel / f"ic3_{role}.csv"
    write_columns_csv(w.out / f, hs, "intersense_ic3", decimals=2)
    w.info.ic3_files[role] = w.add_file(f)
    w.info.lost[f"head_orientation.{role}"] = {"count": int(lost.size), "device_times_s": tau[lost].tolist()}
    w.info.clocks[f"head_orientation.{role}"] = _mapping(clk, w.info.vehicle_clock, float(tau[keep[0]]))


def _ros_head(w: _DriveWriter, cap: _Cap) -> None:
    """The ``/<role>/head/imu`` topic (ENU / FLU): the cap sensor on its own clock, stamped with the
    laptop's receive time (latency 20–35 ms, jitter 3 ms)."""
    rng, role = w.rng, cap.role
    T0, T1 = w.span()
    lat_h = float(rng.uniform(0.02, 0.035))
    clk_i = DeviceClock(start_s=float(rng.uniform(0.5, 20.0)), drift_ppm=float(rng.uniform(-60, 60)))
    a0, a1 = T0 + float(rng.uniform(0.2, 0.8)), T1 - float(rng.uniform(0.1, 0.4))
    _, T_h = _sample_times(clk_i, a0, a1, w.d.ros_head_rate_hz, rng)
    q, gyr = _ic3_samples(
        cap.head,
        w.dr.t,
        T_h,
        mount=cap.mount_h,
        yaw_ref_deg=cap.yaw_ref_deg,
        yaw_drift_deg_min=cap.yaw_drift_deg_min,
        rng=rng,
        frd=False,
    )
    stamp = w.laptop.tau(T_h) + lat_h + rng.normal(0.0, 0.003, T_h.size)
    stamp = np.maximum.accumulate(stamp) + 1e-7 * np.arange(T_h.size)
    topic = f"/{role}/head/imu"
    w.streams[topic] = _stream(
        topic, stamp, epoch_ns=EPOCH_UTC_NS, quat=q, gyr=gyr, reference_frame="ENU", frame_id=f"ic3_{role}"
    )
    clk_stamp = DeviceClock(start_s=w.laptop.start_s + lat_h, drift_ppm=w.laptop.drift_ppm)
    tau0 = float(stamp[0])
    w.info.clocks[f"head_orientation.{role}"] = {
        **_mapping(clk_stamp, w.info.vehicle_clock, tau0),
        "tau0_s": tau0 + EPOCH_UTC_S,  # the ROS stamps' absolute time
        "note": "laptop receive stamps; jitter 3 ms",
    }


def _write_waa(w: _DriveWriter, cap: _Cap) -> None:
    """The head accelerometer's csv and column map (always its own logger and clock): noisy, biased,
    with a burst of lost samples."""
    from msdata.io import write_columns_csv

    rng, role = w.rng, cap.role
    T0, T1 = w.span()
    clk_a = DeviceClock(start_s=float(rng.uniform(30.0, 900.0)), drift_ppm=float(rng.uniform(-120, 120)))
    a0, a1 = T0 + float(rng.uniform(0.2, 1.0)), T1 - float(rng.uniform(0.1, 0.5))
    tau_a, T_a = _sample_times(clk_a, a0, a1, w.d.head_acc_rate_hz, rng, quantum_s=1e-3)
    f_head = _interp_vec(T_a, w.dr.t, cap.head.f_cap)
    bias = rng.normal(0.0, 0.08, 3)
    acc = cap.mount_a.inv().apply(f_head) + bias + rng.normal(0.0, 0.25, (T_a.size, 3))
    lost = _drop(tau_a.size, rng, singles=2, burst=int(rng.integers(8, 20)))
    keep = np.setdiff1d(np.arange(tau_a.size), lost)
    hs = _stream(f"waa_{role}", tau_a[keep], acc=acc[keep])
    f = w.rel / f"waa_{role}.csv"
    cmap = _waa_map()
    atomic_write_text(w.out / (str(f) + ".columns.toml"), cmap)
    write_columns_csv(w.out / f, hs, tomllib.loads(cmap), decimals=2)
    w.info.waa_files[role] = w.add_file(f)
    w.add_file(Path(str(f) + ".columns.toml"))
    w.info.lost[f"head_acc.{role}"] = {"count": int(lost.size), "device_times_s": tau_a[lost].tolist()}
    w.info.clocks[f"head_acc.{role}"] = _mapping(clk_a, w.info.vehicle_clock, float(tau_a[keep[0]]))
    w.info.errors[f"head_acc.{role}"] = {"acc_bias_m_s2": bias.tolist(), "noise_m_s2": 0.25}


def _write_ros(w: _DriveWriter) -> None:
    """The ROS recording (bag or MCAP) of the topics; the accelerometers' clocks mapped onto its absolute
    timeline (the ROS stamps count from EPOCH_UTC_NS)."""
    from msdata.io import write_mcap, write_rosbag1

    for key, m in w.info.clocks.items():
        if key.startswith("head_acc."):
            m["offset_s"] += EPOCH_UTC_S
    bfile = w.rel / f"drive.{'bag' if w.fmt == 'rosbag' else 'mcap'}"
    if w.fmt == "rosbag":
        write_rosbag1(w.out / bfile, w.streams, log_delay_s=0.003, compression="bz2")
    else:
        write_mcap(w.out / bfile, w.streams, encoding="json", log_delay_s=0.003, compression="zstd")
    w.info.vehicle_file = w.info.binary_file = w.add_file(bfile)
    w.info.vehicle_stream = "/vehicle/imu"
