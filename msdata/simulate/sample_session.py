"""A realistic, seeded sample session of the paper's experiment (Wada, Fujisawa & Doi 2018, Section 4).

:func:`make_sample_session` writes a session folder in the formats users really have, with the
imperfections real recordings have, plus ``truth.json`` with the true values the analysis should
recover:

- Design: 6 participants, each once driver and once front passenger (6 pairings: P01 drives P02, P02
  drives P03, …, P06 drives P01); conditions mild (30 km/h, 20 m pylon gap) and hard (40 km/h, 15 m);
  3 runs per condition through 5 pylons. One drive = one continuous recording of a pairing in one
  condition (its runs separated by stops); one run is recorded as a ROS1 bag and one as an MCAP file
  (JSON channels) instead.
- Each run: standstill (for mounting estimation), acceleration, the slalom (the vehicle model of
  :mod:`msdata.simulate.vehicle` with its preview driver, run-to-run variation of speed and path
  amplitude), braking, standstill. The return to the start between runs is not simulated: the car waits.
- Vehicle IMU (Xsens MTi-G near the shift lever, 40 Hz): MT Manager ASCII export with PacketCounter,
  SampleTimeFine, Acc, Gyr and Euler orientation (ENU); a few lost packets; noise, bias, road vibration,
  orientation-filter errors; mounted rotated by −90° about the vertical plus a small unknown tilt.
- Head orientation (InterSense InertiaCube3 on a cap, 60 Hz): a lab logger CSV ``TimeStamp, Yaw, Pitch,
  Roll`` (s with ms resolution; degrees, NED, x fwd / y right / z down) on its own clock, boresighted at
  the logger's start with slow yaw drift, a cap mounting tilt, jitter, dropped rows.
- Head accelerometer (wireless, on the cap, 10 Hz): a CSV ``time_ms, ax_g, ay_g, az_g`` on its own clock,
  with a sidecar column map; noisy, biased, arbitrarily mounted, with a burst of lost samples.
- Rates and printed decimals are chosen to keep the whole folder under 5 MB (the ROS recordings carry
  the vehicle IMU at 40 Hz and the head sensors at 30 Hz).
- Clocks: every device has its own offset and drift; in the ROS recordings all topics carry the laptop's
  receive time with device-specific latencies.
- Heads: drivers tilt toward the curve centre with individual gain and lag, passengers move passively
  with lag and variance (:class:`~msdata.simulate.head.HeadBehaviour`).

Everything derives from one seed through ``numpy.random.default_rng``; the output is byte-for-byte
reproducible with the same library versions (the MCAP library string is pinned by the writer's JSON
encoding; chunk compression uses zstd / bz2 whose output is fixed for a given library version).
"""

from __future__ import annotations

import itertools
import json
import math
import os
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata.errors import ParameterError, describe
from msdata.fileio import atomic_write_text
from msdata.simulate.head import HeadBehaviour, draw_head_behaviour, simulate_behaviour_roll, smooth_noise
from msdata.simulate.sample_misc import CONVENTION as MISC_CONVENTION
from msdata.simulate.sample_misc import draw_misc_participant, ratings_of_drive
from msdata.simulate.vehicle import SEDAN, simulate_slalom, slalom_amplitude_m

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

    from msdata.pipeline.exposures import Recording
    from msdata.stream import Stream

__all__ = [
    "SAMPLE_SEED",
    "TRUTH_CONVENTIONS",
    "SampleDesign",
    "TruthSignals",
    "make_sample_session",
    "truth_drive_metrics",
    "truth_inputs",
    "truth_run_metrics",
]

FloatArray = NDArray[np.float64]

SAMPLE_SEED = 20180612
"""Seed of the committed sample session."""

TRUTH_RATE_HZ = 200.0
VEHICLE_RTOL = 1e-11
"""Tolerance of the vehicle simulation: tight, so that a regeneration with other SciPy releases (whose
adaptive LSODA steps differ) reproduces the sample's values to ~1e-9 relative (tests/sample_compare.py)."""
G_LOCAL_M_S2 = 9.7976  # local gravity at ≈ 34° N
ROAD_HEADING_DEG = 72.0  # the test road's direction in ENU, counter-clockwise from east
EPOCH_UTC_NS = 1_528_786_800_000_000_000  # 2018-06-12T07:00:00Z, the ROS laptop clock at the first drive
EPOCH_UTC_S = EPOCH_UTC_NS // 1_000_000_000  # whole seconds: exact as an int and as a float

# positions relative to the sprung-mass CG, vehicle axes (x fwd, y left, z up), m. Right-hand drive.
IMU_POSITION_M = (0.45, -0.05, -0.12)  # near the shift lever
HEAD_PIVOT_M = {"driver": (-0.30, -0.37, 0.55), "passenger": (-0.30, 0.37, 0.55)}
CAP_SENSOR_M = np.array([0.03, 0.0, 0.20])  # head accelerometer on the cap, head axes, from the neck pivot
PASSENGER_BRACING_HARD = 0.25  # °/(m/s²) less outward head roll for passengers in the hard slalom
PITCH_PER_ACC_RAD = math.radians(0.35)  # quasi-static body pitch per m/s² of longitudinal acceleration

R_NED_FROM_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


@dataclass(frozen=True)
class SampleDesign:
    """What the sample session contains (defaults: the paper's design at file sizes of a few MB).

    Attributes
    ----------
    n_participants
        Participants; pairing i has P_i driving and P_(i+1) riding.
    runs_per_condition, n_pylons
        Runs per condition and pylons per run.
    conditions
        ``(name, speed m/s, pylon gap m)`` per condition.
    vehicle_rate_hz, head_orientation_rate_hz, head_acc_rate_hz
        Nominal device rates, Hz.
    ros_vehicle_rate_hz, ros_head_rate_hz
        Topic rates of the ROS recordings, Hz.
    rosbag_run, mcap_run
        ``(pairing, condition, run)`` recorded as a ROS1 bag / an MCAP file instead of the text files.
    session_name, date
        Manifest ``[session]`` name and date.
    """

    n_participants: int = 6
    runs_per_condition: int = 3
    n_pylons: int = 5
    conditions: tuple[tuple[str, float, float], ...] = (("mild", 30 / 3.6, 20.0), ("hard", 40 / 3.6, 15.0))
    vehicle_rate_hz: float = 40.0
    head_orientation_rate_hz: float = 60.0
    head_acc_rate_hz: float = 10.0
    ros_vehicle_rate_hz: float = 40.0
    ros_head_rate_hz: float = 30.0
    rosbag_run: tuple[int, str, int] = (2, "hard", 1)
    mcap_run: tuple[int, str, int] = (5, "hard", 3)
    session_name: str = "slalom-sample"
    date: str = "2018-06-12"


# ================================================================================ vehicle timeline


@dataclass
class _Segment:
    """Truth of one piece of a drive at TRUTH_RATE_HZ, road frame (x along the road, y left)."""

    x: FloatArray
    y: FloatArray
    psi: FloatArray
    theta: FloatArray
    phi: FloatArray
    speed: FloatArray
    ax: FloatArray
    omega: FloatArray  # body angular velocity, vehicle axes
    acc: dict[str, FloatArray]  # inertial acceleration (no gravity) of body points, road frame
    lat_acc: FloatArray  # lateral acceleration of the CG, heading-aligned axes

    def head(self, n: int) -> _Segment:
        """The first ``n`` samples."""
        return _Segment(
            x=self.x[:n],
            y=self.y[:n],
            psi=self.psi[:n],
            theta=self.theta[:n],
            phi=self.phi[:n],
            speed=self.speed[:n],
            ax=self.ax[:n],
            omega=self.omega[:n],
            acc={k: v[:n] for k, v in self.acc.items()},
            lat_acc=self.lat_acc[:n],
        )


_POINTS: dict[str, tuple[float, float, float]] = {
    "cg": (0.0, 0.0, 0.0),
    "imu": IMU_POSITION_M,
    "driver": HEAD_PIVOT_M["driver"],
    "passenger": HEAD_PIVOT_M["passenger"],
}


def _straight(n: int, state: dict[str, float], a: FloatArray, a_dot: FloatArray) -> _Segment:
    """Straight driving along the current heading with longitudinal acceleration a(t) (quasi-static pitch)."""
    from scipy.integrate import cumulative_trapezoid

    dt = 1.0 / TRUTH_RATE_HZ
    v = state["v"] + cumulative_trapezoid(a, dx=dt, initial=0.0)
    s = cumulative_trapezoid(v, dx=dt, initial=0.0)
    c, sn = math.cos(state["psi"]), math.sin(state["psi"])
    theta = -PITCH_PER_ACC_RAD * a
    omega = np.column_stack([np.zeros(n), -PITCH_PER_ACC_RAD * a_dot, np.zeros(n)])
    acc_road = np.column_stack([a * c, a * sn, np.zeros(n)])
    return _Segment(
        x=state["x"] + s * c,
        y=state["y"] + s * sn,
        psi=np.full(n, state["psi"]),
        theta=theta,
        phi=np.zeros(n),
        speed=v,
        ax=a,
        omega=omega,
        acc=dict.fromkeys(_POINTS, acc_road),
        lat_acc=np.zeros(n),
    )


def _accel_profile(n: int, peak: float, ramp_s: float) -> tuple[FloatArray, FloatArray]:
    """Raised-cosine ramps up and down around a plateau: a(t) and da/dt, for n samples."""
    dt = 1.0 / TRUTH_RATE_HZ
    t = np.arange(n) * dt
    dur = n * dt
    a = np.full(n, peak)
    ad = np.zeros(n)
    up = t < ramp_s
    dn = t > dur - ramp_s
    a[up] = peak * 0.5 * (1 - np.cos(np.pi * t[up] / ramp_s))
    ad[up] = peak * 0.5 * np.pi / ramp_s * np.sin(np.pi * t[up] / ramp_s)
    td = dur - t[dn]
    a[dn] = peak * 0.5 * (1 - np.cos(np.pi * td / ramp_s))
    ad[dn] = -peak * 0.5 * np.pi / ramp_s * np.sin(np.pi * td / ramp_s)
    return a, ad


def _speed_change(state: dict[str, float], dv: float, peak: float, ramp_s: float = 0.6) -> _Segment:
    n = max(round((abs(dv) / peak + ramp_s) * TRUTH_RATE_HZ), 4)
    dt = 1.0 / TRUTH_RATE_HZ
    # peak so that ∫a dt = dv exactly for the sampled profile
    a1, ad1 = _accel_profile(n, 1.0, ramp_s)
    scale = dv / (float(np.sum(a1)) * dt)
    return _straight(n, state, a1 * scale, ad1 * scale)


def _still(state: dict[str, float], duration_s: float) -> _Segment:
    n = round(duration_s * TRUTH_RATE_HZ)
    zeros = np.zeros(n)
    return _straight(n, {**state, "v": 0.0}, zeros, zeros)


def _slalom(
    state: dict[str, float], speed: float, gap: float, *, n_pylons: int, amplitude: float, side: int
) -> tuple[_Segment, tuple[float, float]]:
    """The vehicle model through the pylons; returns the segment and the local times (start, end) of the
    run: from the start of the entry ramp to the end of the exit ramp."""
    from scipy.spatial.transform import Rotation

    m = simulate_slalom(
        speed,
        gap,
        n_pylons=n_pylons,
        amplitude_m=amplitude,
        lead_in_m=0.3 * speed,
        lead_out_s=0.1,
        first_side=side,
        rate_hz=TRUTH_RATE_HZ,
        vehicle=SEDAN,
        rtol=VEHICLE_RTOL,
    )
    c, sn = math.cos(state["psi"]), math.sin(state["psi"])
    rot = Rotation.from_euler("z", state["psi"])
    acc = {}
    for name, pos in _POINTS.items():
        f = m.specific_force_at(pos, frame="world")
        f[:, 2] -= 9.81  # the vehicle module's gravity; the sample session adds G_LOCAL later
        acc[name] = np.asarray(rot.apply(f), dtype=np.float64)
    n = m.n_samples
    seg = _Segment(
        x=state["x"] + c * m.x_m - sn * m.y_m,
        y=state["y"] + sn * m.x_m + c * m.y_m,
        psi=state["psi"] + m.yaw_rad,
        theta=np.zeros(n),
        phi=np.asarray(m.roll_rad, dtype=np.float64),
        speed=np.asarray(m.speed_m_s, dtype=np.float64),
        ax=np.zeros(n),
        omega=np.asarray(m.gyr, dtype=np.float64),
        acc=acc,
        lat_acc=m.specific_force_at((0.0, 0.0, 0.0), frame="yaw")[:, 1],
    )
    assert m.track is not None
    window = (
        float(np.interp(m.track.start_x_m, m.x_m, m.t)),
        float(np.interp(m.track.end_x_m, m.x_m, m.t)),
    )
    return seg, window


@dataclass
class _Drive:
    """Truth of one drive at TRUTH_RATE_HZ (world ENU)."""

    t: FloatArray
    world_from_vehicle: Rotation
    omega_vehicle: FloatArray
    acc_world: dict[str, FloatArray]
    lat_acc: FloatArray
    ax: FloatArray
    speed: FloatArray
    roll: FloatArray
    yaw_world: FloatArray
    runs: list[dict[str, Any]]
    stills: list[tuple[float, float]]


@dataclass
class _Track:
    """A drive being built: its pieces so far, the vehicle's state at the end of the last one (road frame),
    the time, and the runs' and still periods' truth."""

    state: dict[str, float] = field(default_factory=lambda: {"x": 0.0, "y": 0.0, "psi": 0.0, "v": 0.0})
    segs: list[_Segment] = field(default_factory=list)
    runs: list[dict[str, Any]] = field(default_factory=list)
    stills: list[tuple[float, float]] = field(default_factory=list)
    t_now: float = 0.0

    def push(self, seg: _Segment, last: bool = False) -> None:
        """Append a piece (without its last sample, the next piece's first, unless it is the ``last``)."""
        keep = seg.x.size if last else seg.x.size - 1
        self.segs.append(seg.head(keep))
        self.state.update(
            x=float(seg.x[-1]), y=float(seg.y[-1]), psi=float(seg.psi[-1]), v=float(seg.speed[-1])
        )
        self.t_now += keep / TRUTH_RATE_HZ

    def cat(self, name: str) -> FloatArray:
        """One quantity of every piece, concatenated."""
        return np.concatenate([getattr(s, name) for s in self.segs])


@dataclass(frozen=True)
class _Course:
    """A condition's slalom: nominal speed (m/s), pylon gap (m), pylons, and the run-to-run SD of the
    path amplitude (relative)."""

    speed: float
    gap: float
    n_pylons: int
    amp_sd: float


def _simulate_drive(
    speed: float,
    gap: float,
    run_numbers: Sequence[int],
    n_pylons: int,
    rng: np.random.Generator,
    *,
    hard: bool,
) -> _Drive:
    """A drive: per run a still period, the speed-up, the slalom and the braking; then a last still."""
    course = _Course(speed, gap, n_pylons, amp_sd=0.15 if hard else 0.08)
    track = _Track()
    for i, run in enumerate(run_numbers):
        _drive_run(track, int(run), course, rng, first=(i == 0))
    track.stills.append((track.t_now + 0.2, track.t_now + 1.3))
    track.push(_still(track.state, 1.5), last=True)
    return _assemble_drive(track)


def _drive_run(track: _Track, run: int, course: _Course, rng: np.random.Generator, *, first: bool) -> None:
    """One run: stand still, speed up (±1.5 % of the nominal speed), the slalom (a varied amplitude, a
    random first side), brake to a stop."""
    still_s = (2.5 if first else 1.0) + float(rng.uniform(0.0, 0.5))
    track.stills.append((track.t_now + 0.2, track.t_now + still_s - 0.2))
    track.push(_still(track.state, still_s))
    v_run = course.speed * (1.0 + float(rng.normal(0.0, 0.015)))
    track.push(_speed_change(track.state, v_run, float(rng.uniform(3.2, 3.7))))
    amp0 = slalom_amplitude_m(course.speed, course.gap)
    amp = amp0 * max(0.5, 1.0 + float(rng.normal(0.0, course.amp_sd)))
    side = 1 if rng.uniform() < 0.5 else -1
    v = track.state["v"]
    seg, (w0, w1) = _slalom(track.state, v, course.gap, n_pylons=course.n_pylons, amplitude=amp, side=side)
    track.runs.append(
        {
            "run": run,
            "T_start": track.t_now + w0,
            "T_end": track.t_now + w1,
            "speed_m_s": v,
            "amplitude_m": amp,
            "first_side": side,
        }
    )
    track.push(seg)
    track.push(_speed_change(track.state, -track.state["v"], float(rng.uniform(4.2, 4.8))))


def _assemble_drive(track: _Track) -> _Drive:
    """The drive's truth in the world: the road frame turned to ROAD_HEADING_DEG."""
    from scipy.spatial.transform import Rotation

    road = math.radians(ROAD_HEADING_DEG)
    rot_road = Rotation.from_euler("z", road)
    psi = track.cat("psi")
    theta = track.cat("theta")
    phi = track.cat("phi")
    n = psi.size
    acc_world = {
        k: np.asarray(rot_road.apply(np.concatenate([s.acc[k] for s in track.segs])), dtype=np.float64)
        for k in _POINTS
    }
    return _Drive(
        t=np.arange(n) / TRUTH_RATE_HZ,
        world_from_vehicle=Rotation.from_euler("ZYX", np.column_stack([road + psi, theta, phi])),
        omega_vehicle=track.cat("omega"),
        acc_world=acc_world,
        lat_acc=track.cat("lat_acc"),
        ax=track.cat("ax"),
        speed=track.cat("speed"),
        roll=phi,
        yaw_world=road + psi,
        runs=track.runs,
        stills=track.stills,
    )


# ==================================================================================== head truth


@dataclass
class _Head:
    world_from_head: Rotation
    roll: FloatArray
    omega: FloatArray  # head axes
    f_cap: FloatArray  # specific force at the cap accelerometer, head axes
    run_gains: dict[int, float]


def _body_rate(tt: FloatArray, rot: Rotation) -> FloatArray:
    """Body angular velocity from a sampled orientation (central differences of SciPy rotations)."""
    dt = float(tt[1] - tt[0])
    w = np.empty((tt.size, 3))
    w[1:-1] = (rot[:-2].inv() * rot[2:]).as_rotvec() / (2 * dt)
    w[0] = (rot[0].inv() * rot[1]).as_rotvec() / dt
    w[-1] = (rot[-2].inv() * rot[-1]).as_rotvec() / dt
    return w


def _simulate_head(
    drive: _Drive, role: str, behaviour: HeadBehaviour, rng: np.random.Generator, *, bracing: float = 0.0
) -> _Head:
    """Head truth of one role. ``bracing`` (°/(m/s²)) lowers a passenger's gain (the paper's discussion:
    in the hard slalom passengers control their posture against the lateral acceleration)."""
    from scipy.spatial.transform import Rotation

    tt = drive.t
    n = tt.size
    gains = np.full(n, behaviour.gain_deg_per_m_s2)
    run_gains: dict[int, float] = {}
    bounds = (
        [0.0]
        + [0.5 * (a["T_end"] + b["T_start"]) for a, b in zip(drive.runs[:-1], drive.runs[1:], strict=True)]
        + [tt[-1] + 1]
    )
    for r, lo, hi in zip(drive.runs, bounds[:-1], bounds[1:], strict=True):
        if role == "driver":
            k = behaviour.gain_deg_per_m_s2 * max(0.2, 1.0 + float(rng.normal(0.0, behaviour.run_gain_sd)))
        else:
            k = behaviour.gain_deg_per_m_s2 + float(rng.normal(0.0, behaviour.run_gain_sd)) - bracing
        gains[(tt >= lo) & (tt < hi)] = k
        run_gains[int(r["run"])] = k
    roll = simulate_behaviour_roll(tt, drive.lat_acc, drive.roll, behaviour, rng, gain_deg_per_m_s2=gains)
    yaw = drive.yaw_world + np.radians(
        smooth_noise(n, TRUTH_RATE_HZ, 2.5 if role == "driver" else 3.5, 0.3, rng)
    )
    pitch_gain = 0.3 if role == "driver" else 0.7  # forward head pitch per m/s² of braking, deg
    vehicle_pitch = drive.world_from_vehicle.as_euler("ZYX")[:, 1]
    pitch = (
        vehicle_pitch
        + math.radians(float(rng.normal(4.0, 2.0)))
        + np.radians(smooth_noise(n, TRUTH_RATE_HZ, 1.5, 0.3, rng) - pitch_gain * drive.ax)
    )
    r_wh = Rotation.from_euler("ZYX", np.column_stack([yaw, pitch, roll]))
    omega = _body_rate(tt, r_wh)
    dt = 1.0 / TRUTH_RATE_HZ
    lever = r_wh.apply(CAP_SENSOR_M)
    lever_acc = np.gradient(np.gradient(lever, dt, axis=0, edge_order=2), dt, axis=0, edge_order=2)
    acc = drive.acc_world[role] + lever_acc
    f_cap = r_wh.inv().apply(acc + np.array([0.0, 0.0, G_LOCAL_M_S2]))
    return _Head(world_from_head=r_wh, roll=roll, omega=omega, f_cap=np.asarray(f_cap), run_gains=run_gains)


# =============================================================================== device sampling


@dataclass(frozen=True)
class _Clock:
    """Device clock τ = start + (1 + drift) · T (true time T, s)."""

    start_s: float
    drift_ppm: float

    def tau(self, T: FloatArray | float) -> FloatArray:
        return np.asarray(self.start_s + (1.0 + 1e-6 * self.drift_ppm) * np.asarray(T), dtype=np.float64)

    def true_time(self, tau: FloatArray) -> FloatArray:
        return np.asarray((tau - self.start_s) / (1.0 + 1e-6 * self.drift_ppm), dtype=np.float64)


def _sample_times(
    clock: _Clock,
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


def _mapping(dev: _Clock, ref: _Clock, tau0: float) -> dict[str, float]:
    """The manifest's clock convention: t_ref = τ + offset_s + drift_ppm·1e-6·(τ − τ0)."""
    slope = (1.0 + 1e-6 * ref.drift_ppm) / (1.0 + 1e-6 * dev.drift_ppm)
    offset = float(ref.tau(dev.true_time(np.array([tau0]))[0]) - tau0)
    return {"offset_s": offset, "drift_ppm": (slope - 1.0) * 1e6, "tau0_s": tau0}


def _quat_wxyz(rot: Rotation) -> list[float]:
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


# ================================================================================ the generator


def _stream(name: str, tau_s: FloatArray, *, epoch_ns: int = 0, **kw: Any) -> Stream:
    """A stream whose absolute times are ``epoch_ns`` + τ (τ in s on the device's clock)."""
    from msdata.stream import build_stream

    t_ns = epoch_ns + np.rint(tau_s * 1e9).astype(np.int64)
    return build_stream(name=name, t_ns=t_ns, **kw)


def _round(a: FloatArray | None, decimals: int) -> FloatArray | None:
    return None if a is None else np.round(a, decimals)


def _jsonable(x: Any) -> Any:
    """Plain JSON values: every float as is (``json`` writes the shortest repr, which reads back bit for
    bit), a non-finite float as ``None``."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if isinstance(x, float | np.floating):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def _dump_json(x: Any) -> str:
    return json.dumps(_jsonable(x), indent=1, ensure_ascii=False, allow_nan=False) + "\n"


def _toml_float(x: float) -> str:
    """A TOML float that reads back bit for bit (Python's shortest repr is valid TOML)."""
    v = float(x)
    if not math.isfinite(v):
        raise ValueError(f"not a finite float: {v!r}")
    return repr(v)


def _waa_map() -> str:
    return (
        "# Column map of the wireless head accelerometer logger (msdata.io.columns)\n"
        'delimiter = ","\n\n[[stream]]\nname = "waa"\n'
        'time = { column = "time_ms", unit = "ms" }\n'
        'acc = { columns = ["ax_g", "ay_g", "az_g"], unit = "g" }\n'
    )


def make_sample_session(
    out_dir: str | os.PathLike[str],
    seed: int = SAMPLE_SEED,
    *,
    design: SampleDesign | None = None,
    signals: dict[str, dict[str, TruthSignals]] | None = None,
) -> dict[str, Any]:
    """Write the sample session (``session.toml``, ``truth.json`` and the recordings) into ``out_dir``.

    Parameters
    ----------
    out_dir
        Output folder (created; existing files of the same names are replaced atomically).
    seed
        Seed of every random choice (default :data:`SAMPLE_SEED`, the committed ``sample_data/``).
    design
        What to generate (default :class:`SampleDesign`: the paper's design).
    signals
        When given, filled with the truth signals the true metrics come from: drive id → role →
        :class:`TruthSignals` (for tests and figures; tens of MB for the default design).

    Returns
    -------
    dict
        The truth written to ``truth.json`` (true clock mappings, mountings, biases, lost packets, run
        windows, head behaviours, per-run and per-drive true metrics), with ``files`` listing every
        written path relative to ``out_dir``; every float exactly as in the file (NaN as ``None``).
    """
    d = design or SampleDesign()
    if d.n_participants < 2:
        raise ParameterError(
            describe(
                "too few participants", field="n_participants", expected="≥ 2", found=repr(d.n_participants)
            )
        )
    s = _start_session(Path(out_dir), d, seed, signals)
    for pi, (driver, passenger) in enumerate(s.pairings(), start=1):
        for plan in _pairing_drives(s, pi, driver, passenger):
            _make_drive(s, plan)
    return _finish_session(s)


@dataclass
class _Session:
    """The session being generated: the folder, design and seed, the random streams (the MISC ratings
    have their own, so that the recordings do not depend on them), the participants, the vehicle IMU,
    the ROS laptop's clock, and what has been written so far (files, truth.json's drives, the
    manifest's ``[[drives]]``, the truth signals if asked for)."""

    out: Path
    d: SampleDesign
    seed: int
    rng: np.random.Generator
    rng_misc: np.random.Generator
    pids: list[str]
    behaviours: dict[str, dict[str, HeadBehaviour]]
    ages: dict[str, int]
    misc: dict[str, dict[str, Any]]
    rig: _Rig
    laptop_drift_ppm: float
    signals: dict[str, dict[str, TruthSignals]] | None
    t_laptop: float = 0.0  # laptop seconds since EPOCH_UTC_NS at the start of the next drive
    files: list[str] = field(default_factory=list)
    truth_drives: dict[str, Any] = field(default_factory=dict)
    manifest_drives: list[str] = field(default_factory=list)
    recorded: dict[str, _Recorded] = field(default_factory=dict)  # drive id → the drive, in time order

    def pairings(self) -> list[tuple[str, str]]:
        """(driver, passenger) per pairing: P_i drives P_(i+1), the last drives the first."""
        return [(p, self.pids[(i + 1) % len(self.pids)]) for i, p in enumerate(self.pids)]


@dataclass(frozen=True)
class _DrivePlan:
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
class _Recorded:
    """A drive simulated and written: its plan, truth, folder (relative) and files, and the drive on the
    vehicle timeline (seconds since the first sample of the vehicle stream as msdata reads it): the
    vehicle stream's epoch, the truth signals per role, the run windows and the still periods."""

    plan: _DrivePlan
    dr: _Drive
    heads: dict[str, _Head]
    rel: Path
    info: _DriveInfo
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


def _start_session(
    out: Path, d: SampleDesign, seed: int, signals: dict[str, dict[str, TruthSignals]] | None
) -> _Session:
    """The folder, the random streams, the participants (head behaviours, ages, MISC parameters) and the
    session's fixed mountings: the Xsens on the console, rotated −90° about z, with an unknown tilt."""
    from scipy.spatial.transform import Rotation

    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    pids = [f"P{i + 1:02d}" for i in range(d.n_participants)]
    behaviours = {p: {role: draw_head_behaviour(role, rng) for role in ("driver", "passenger")} for p in pids}
    ages = {p: int(rng.integers(22, 25)) for p in pids}
    rng_misc = np.random.default_rng([seed, 16])
    misc = {p: draw_misc_participant(rng_misc) for p in pids}
    mtig_nominal = Rotation.from_euler("z", -90.0, degrees=True)
    mtig_tilt = Rotation.from_euler("xyz", rng.normal(0.0, 1.2, 3), degrees=True)
    rig = _Rig(
        nominal=mtig_nominal,
        vehicle_from_mtig=mtig_nominal * mtig_tilt,
        acc_bias=rng.normal(0.0, 0.03, 3),
        gyr_bias=rng.normal(0.0, 0.002, 3),
    )
    return _Session(
        out=out, d=d, seed=seed, rng=rng, rng_misc=rng_misc, pids=pids, behaviours=behaviours, ages=ages,
        misc=misc, rig=rig, laptop_drift_ppm=float(rng.uniform(-20, 20)), signals=signals,
    )  # fmt: skip


def _pairing_drives(s: _Session, pairing: int, driver: str, passenger: str) -> list[_DrivePlan]:
    """The drives of one pairing (numbered from 1): the conditions in a random order, each one drive, or
    several when a run of it is recorded through ROS."""
    cond_order = list(s.d.conditions)
    if s.rng.uniform() < 0.5:
        cond_order.reverse()
    plans = []
    for cname, speed, gap in cond_order:
        groups = _recording_groups(s.d, pairing, cname)
        for runs, fmt in groups:
            if fmt == "text" and len(groups) == 1:
                drive_id = f"{driver}-{cname}"
            elif len(runs) == 1:
                drive_id = f"{driver}-{cname}-run{runs[0]}"
            else:
                drive_id = f"{driver}-{cname}-runs{runs[0]}-{runs[-1]}"
            plans.append(_DrivePlan(drive_id, driver, passenger, cname, speed, gap, runs, fmt))
    return plans


def _recording_groups(d: SampleDesign, pairing: int, condition: str) -> list[tuple[list[int], str]]:
    """The runs of a condition as recordings, in time order: the runs before a ROS run (text files), the
    ROS run (``rosbag`` / ``mcap``), the runs after it."""
    runs = list(range(1, d.runs_per_condition + 1))
    special: dict[int, str] = {}
    for fmt, (sp, sc, sr) in (("rosbag", d.rosbag_run), ("mcap", d.mcap_run)):
        if sp == pairing and sc == condition and sr in runs:
            special[sr] = fmt
    groups: list[tuple[list[int], str]] = []
    cur: list[int] = []
    for r in runs:
        if r in special:
            if cur:
                groups.append((cur, "text"))
                cur = []
            groups.append(([r], special[r]))
        else:
            cur.append(r)
    if cur:
        groups.append((cur, "text"))
    return groups


def _make_drive(s: _Session, plan: _DrivePlan) -> None:
    """Simulate and write one drive, its true metrics and ratings; its truth.json and manifest entries."""
    rec = _record_drive(s, plan)
    _link_previous(s, rec)
    run_truth, drive_truth = _truth_metrics(
        rec.dr,
        rec.heads,
        rec.sigs,
        driver=plan.driver,
        passenger=plan.passenger,
        speed=plan.speed,
        gap=plan.gap,
        behaviours=s.behaviours,
    )
    if s.signals is not None:
        s.signals[plan.drive_id] = rec.sigs
    ratings = _write_ratings(s, rec, span=(drive_truth[0]["start_s"], drive_truth[0]["end_s"]))
    s.truth_drives[plan.drive_id] = _drive_truth(rec, run_truth, drive_truth, ratings)
    s.manifest_drives.append(_manifest_drive(rec, ratings=ratings["file"]))


def _record_drive(s: _Session, plan: _DrivePlan) -> _Recorded:
    """The drive's truth (vehicle, both heads) and its recordings; the laptop clock moves on to the
    next drive (1–4 minutes later)."""
    hard = plan.condition == "hard"
    dr = _simulate_drive(plan.speed, plan.gap, plan.runs, s.d.n_pylons, s.rng, hard=hard)
    heads = {
        role: _simulate_head(
            dr, role, s.behaviours[who][role], s.rng, bracing=PASSENGER_BRACING_HARD if hard else 0.0
        )
        for role, who in plan.occupants()
    }
    rel = Path("raw") / plan.drive_id
    laptop_start = s.t_laptop
    (s.out / rel).mkdir(parents=True, exist_ok=True)
    info = _write_drive(
        s.out, rel, fmt=plan.fmt, d=s.d, dr=dr, heads=heads, rng=s.rng, rig=s.rig,
        laptop=_Clock(start_s=s.t_laptop, drift_ppm=s.laptop_drift_ppm),
    )  # fmt: skip
    s.t_laptop += float(dr.t[-1]) + float(s.rng.uniform(60.0, 240.0))
    s.files.extend(info.files)
    rec = _on_vehicle_timeline(s.out, plan, dr, heads, rel, info)
    rec.laptop_start_s, rec.laptop_scale = laptop_start, 1.0 + 1e-6 * s.laptop_drift_ppm
    s.recorded[plan.drive_id] = rec
    return rec


def _link_previous(s: _Session, rec: _Recorded) -> None:
    """A drive that continues the exposure of the drive before it (same condition and occupants) and
    has, or follows, a recording without a wall clock (an Xsens export on its own clock) gets the
    manifest's ``after`` and ``gap_before_s``: the laptop time from that drive's last vehicle sample to
    this one's first."""
    earlier = [r for r in s.recorded.values() if r is not rec and _cell(r.plan) == _cell(rec.plan)]
    if not earlier:
        return
    prev = earlier[-1]
    if prev.plan.fmt != "text" and rec.plan.fmt != "text":
        return
    last = prev.laptop_time(prev.vehicle_true_time(prev.vehicle_end_s))
    first = rec.laptop_time(rec.vehicle_true_time(0.0))
    rec.after, rec.gap_before_s = prev.plan.drive_id, first - last


def _cell(plan: _DrivePlan) -> tuple[str, str, str]:
    return plan.condition, plan.driver, plan.passenger


def _on_vehicle_timeline(
    out: Path, plan: _DrivePlan, dr: _Drive, heads: dict[str, _Head], rel: Path, info: _DriveInfo
) -> _Recorded:
    """The drive on the vehicle timeline, seconds since the first sample of the vehicle stream as msdata
    reads it: t_v = τ_v(T) − τ_v(first sample) = (start − τ_first) + (1 + drift)·T."""
    from msdata.io import load_stream

    vstream = load_stream(out / info.vehicle_file, stream=info.vehicle_stream)
    clk_v = info.vehicle_clock
    sigs = {
        role: _truth_signals(
            dr,
            heads[role],
            vehicle_offset_s=clk_v.start_s - info.vehicle_first_tau_s,  # = vstream.start_ns on τ's zero
            vehicle_scale=1.0 + 1e-6 * clk_v.drift_ppm,
        )
        for role in heads
    }
    tv = sigs["driver"].to_vehicle_time
    windows = [
        {"run": r["run"], "start_s": float(tv(r["T_start"])), "end_s": float(tv(r["T_end"]))} for r in dr.runs
    ]
    stills = [{"start_s": float(tv(a)), "end_s": float(tv(b))} for a, b in dr.stills]
    end = float(vstream.t[-1] - vstream.t[0])
    return _Recorded(plan, dr, heads, rel, info, vstream.epoch_ns, sigs, windows, stills, end)


def _write_ratings(s: _Session, rec: _Recorded, span: tuple[float, float]) -> dict[str, Any]:
    """Both occupants' MISC ratings of the drive (``span``: the drive MSI's start and end on the vehicle
    timeline); returns truth.json's ``misc_ratings``."""
    plan = rec.plan
    ratings_text, misc_truth = ratings_of_drive(
        rec.sigs, dict(plan.occupants()), s.misc, span, s.rng_misc,
        fmt=plan.fmt, epoch_ns=rec.epoch_ns, rest_s=TRUTH_REST_S,
    )  # fmt: skip
    ratings_file = (rec.rel / "ratings.csv").as_posix()
    atomic_write_text(s.out / ratings_file, ratings_text)
    s.files.append(ratings_file)
    return {"file": ratings_file, **misc_truth}


def _drive_truth(
    rec: _Recorded,
    run_truth: list[dict[str, Any]],
    drive_truth: list[dict[str, Any]],
    misc_ratings: dict[str, Any],
) -> dict[str, Any]:
    """truth.json's entry of one drive."""
    plan, info = rec.plan, rec.info
    return {
        "condition": plan.condition,
        "runs": plan.runs,
        "driver": plan.driver,
        "passenger": plan.passenger,
        "format": plan.fmt,
        "speed_nominal_m_s": plan.speed,
        "gap_m": plan.gap,
        "lat_freq_nominal_hz": plan.speed / (2 * plan.gap),
        "vehicle_file": info.vehicle_file,
        "vehicle_epoch_ns": rec.epoch_ns,
        "run_windows_s": rec.windows,
        "still_windows_s": rec.stills,
        "runs_detail": [{k: v for k, v in r.items() if not k.startswith("T_")} for r in rec.dr.runs],
        "clocks": info.clocks,
        "mountings": info.mountings,
        "sensor_errors": info.errors,
        "lost_samples": info.lost,
        "run_metrics": run_truth,
        "drive_metrics": drive_truth,
        "head_run_gains_deg_per_m_s2": {
            role: {str(k): v for k, v in head.run_gains.items()} for role, head in rec.heads.items()
        },
        "misc_ratings": misc_ratings,
    }


def _finish_session(s: _Session) -> dict[str, Any]:
    """The manifest, truth.json and the README; returns the truth (with ``files``)."""
    atomic_write_text(s.out / "session.toml", _manifest(s.d, s.pids, s.ages, s.manifest_drives))
    s.files.append("session.toml")
    truth = _jsonable(_session_truth(s))
    s.files.extend(["truth.json", "README.md"])
    truth["files"] = sorted(set(s.files))
    atomic_write_text(
        s.out / "README.md", _readme(s.d, s.seed, truth["drives"], list(truth), truth["participants"])
    )
    atomic_write_text(s.out / "truth.json", _dump_json(truth))
    return truth


GENERATION_PACKAGES = ("numpy", "scipy", "pandas", "numba", "pyarrow", "rosbags", "mcap", "mcap-ros2-support")
"""The packages whose releases can change the generator's last bits (truth.json ``generated_with``)."""


def generation_environment() -> dict[str, Any]:
    """What the generator's floats depend on besides the seed: Python, the package releases of
    :data:`GENERATION_PACKAGES`, the machine and the SIMD features NumPy uses on this CPU.

    truth.json records it as ``generated_with``; a regeneration in the same environment reproduces the
    sample byte for byte, in another one value by value (``tests/test_sample_session.py``)."""
    import platform
    from importlib import metadata

    try:
        from numpy._core._multiarray_umath import __cpu_features__ as features
    except ImportError:  # NumPy < 2
        from numpy.core._multiarray_umath import __cpu_features__ as features  # type: ignore[no-redef]
    return {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "packages": {p: metadata.version(p) for p in GENERATION_PACKAGES},
        "numpy_cpu_features": sorted(k for k, on in features.items() if on),
    }


def _session_truth(s: _Session) -> dict[str, Any]:
    """truth.json (before ``files``): the environment it was generated in, the conventions, the design,
    the participants, the vehicle IMU's mounting and biases, the drives."""
    d, rig = s.d, s.rig
    return {
        "generator": "msdata.simulate.sample_session.make_sample_session",
        "generated_with": generation_environment(),
        "seed": s.seed,
        "conventions": {**TRUTH_CONVENTIONS, "gravity_m_s2": G_LOCAL_M_S2},
        "design": {
            "n_participants": d.n_participants,
            "runs_per_condition": d.runs_per_condition,
            "n_pylons": d.n_pylons,
            "conditions": {c: {"speed_m_s": sp, "gap_m": g} for c, sp, g in d.conditions},
            "rates_hz": {
                "vehicle_imu": d.vehicle_rate_hz,
                "head_orientation": d.head_orientation_rate_hz,
                "head_acc": d.head_acc_rate_hz,
                "ros_vehicle_imu": d.ros_vehicle_rate_hz,
                "ros_head_orientation": d.ros_head_rate_hz,
            },
        },
        "participants": {
            p: {"age": s.ages[p], **{r: b.to_dict() for r, b in s.behaviours[p].items()}, "misc": s.misc[p]}
            for p in s.pids
        },
        "vehicle_imu_mounting": {
            "nominal_quat_wxyz": _quat_wxyz(rig.nominal),
            "true_quat_wxyz": _quat_wxyz(rig.vehicle_from_mtig),
            "acc_bias_m_s2": rig.acc_bias.tolist(),
            "gyr_bias_rad_s": rig.gyr_bias.tolist(),
        },
        "drives": s.truth_drives,
        "exposures": _truth_exposures(s),
    }


def _truth_recording(rec: _Recorded, role: str) -> Recording:
    """One drive × role of the truth as a part of an exposure: the truth signals' model input on the
    vehicle timeline, the true run windows."""
    from msdata.pipeline.exposures import Recording

    sig = rec.sigs[role]
    inp = truth_inputs(sig)
    return Recording(
        drive=rec.plan.drive_id,
        t=sig.t_vehicle_s,
        omega=inp["omega"],
        f=inp["f"],
        g=inp["g"],
        valid=np.ones(sig.t_s.size, dtype=bool),
        windows=tuple((w["start_s"], w["end_s"]) for w in rec.windows),
        epoch_ns=rec.epoch_ns,
        gravity_m_s2=sig.gravity_m_s2,
    )


def _truth_exposures(s: _Session) -> dict[str, Any]:
    """The true exposures: per participant × condition × role, the drives in time order, the true gaps
    between them (laptop clock, last truth sample to the next first one) and the exposure and slalom MSI
    of every truth set from the generator's own head inputs (:func:`msdata.pipeline.chain_exposure`,
    the analysis' definitions)."""
    from msdata.pipeline.exposures import chain_exposure
    from msdata.pipeline.options import DriveOptions
    from msdata.schema import EXPOSURE_MSI_QUANTITIES, exposure_id, msi_column

    # the rest in fixed RK4 steps, as the committed sample's truth was made (_truth_exposure)
    opts = DriveOptions(
        params=TRUTH_PARAMS, rate_hz=TRUTH_RATE_HZ, msi_rest_s=TRUTH_REST_S, rest_scheme="fixed"
    )
    cells: dict[str, list[tuple[_Recorded, str]]] = {}
    for rec in s.recorded.values():
        for role, who in rec.plan.occupants():
            cells.setdefault(exposure_id(who, rec.plan.condition, role), []).append((rec, role))
    out: dict[str, Any] = {}
    for eid, parts in sorted(cells.items()):
        recs = [_truth_recording(r, role) for r, role in parts]
        gaps = [
            b.laptop_time(float(b.sigs[rb].t_s[0])) - a.laptop_time(float(a.sigs[ra].t_s[-1]))
            for (a, ra), (b, rb) in itertools.pairwise(parts)
        ]
        values, _ = chain_exposure(recs, gaps, opts)
        keep = [msi_column(q, p) for p in TRUTH_PARAMS for q in EXPOSURE_MSI_QUANTITIES]
        out[eid] = {
            "drives": [r.plan.drive_id for r, _ in parts],
            "gaps_s": gaps,
            **{k: values[k] for k in keep},
        }
    return out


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
    dr: _Drive,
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
    head: _Head,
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
class _Rig:
    """The vehicle IMU as mounted for the whole session: nominal and true vehicle_from_sensor, biases."""

    nominal: Rotation
    vehicle_from_mtig: Rotation
    acc_bias: FloatArray
    gyr_bias: FloatArray


@dataclass
class _DriveInfo:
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
    vehicle_clock: _Clock = _Clock(0.0, 0.0)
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
    dr: _Drive
    rng: np.random.Generator
    laptop: _Clock
    info: _DriveInfo = field(default_factory=_DriveInfo)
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
    head: _Head
    mount_h: Rotation
    mount_a: Rotation
    yaw_ref_deg: float
    yaw_drift_deg_min: float


def _write_drive(
    out: Path,
    rel: Path,
    *,
    fmt: str,
    d: SampleDesign,
    dr: _Drive,
    heads: Mapping[str, _Head],
    rng: np.random.Generator,
    rig: _Rig,
    laptop: _Clock,
) -> _DriveInfo:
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


def _cap_mountings(w: _DriveWriter, rig: _Rig) -> tuple[dict[str, Rotation], dict[str, Rotation]]:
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
    w.info.mountings["vehicle_imu"] = {"quat_wxyz": _quat_wxyz(rig.vehicle_from_mtig)}
    for role in ("driver", "passenger"):
        w.info.mountings[f"head_orientation.{role}"] = {"quat_wxyz": _quat_wxyz(mount_h[role])}
        w.info.mountings[f"head_acc.{role}"] = {"quat_wxyz": _quat_wxyz(mount_a[role])}
    return mount_h, mount_a


def _write_mtig(w: _DriveWriter, rig: _Rig) -> None:
    """The Xsens MT Manager export on the Xsens' own clock, with a few lost packets."""
    from msdata.io import write_xsens

    rng, d = w.rng, w.d
    T0, T1 = w.span()
    clk_v = _Clock(start_s=round(float(rng.uniform(200.0, 4000.0)), 4), drift_ppm=float(rng.uniform(-15, 15)))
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


def _ros_vehicle(w: _DriveWriter, rig: _Rig) -> None:
    """The ``/vehicle/imu`` topic: the Xsens samples on its own clock, stamped by the ROS driver with the
    laptop's receive time; the vehicle timeline is the laptop clock minus the latency."""
    rng, d = w.rng, w.d
    T0, T1 = w.span()
    lat_v = 0.008
    clk_x = _Clock(start_s=float(rng.uniform(200.0, 4000.0)), drift_ppm=float(rng.uniform(-15, 15)))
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
    w.info.vehicle_clock = _Clock(start_s=w.laptop.start_s + lat_v, drift_ppm=w.laptop.drift_ppm)
    w.info.vehicle_first_tau_s = float(stamp_v[0])


def _cap(w: _DriveWriter, role: str, head: _Head, mount_h: Rotation, mount_a: Rotation) -> _Cap:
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
    clk = _Clock(start_s=round(float(rng.uniform(0.5, 20.0)), 4), drift_ppm=float(rng.uniform(-60, 60)))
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
    clk_i = _Clock(start_s=float(rng.uniform(0.5, 20.0)), drift_ppm=float(rng.uniform(-60, 60)))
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
    clk_stamp = _Clock(start_s=w.laptop.start_s + lat_h, drift_ppm=w.laptop.drift_ppm)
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
    clk_a = _Clock(start_s=float(rng.uniform(30.0, 900.0)), drift_ppm=float(rng.uniform(-120, 120)))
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


# ================================================================================ truth metrics

TRUTH_PARAMS = ("wada2018", "wada2018_driver")
"""SVC parameter sets of the truth MSI (those of the sample manifest's ``[analysis] params``)."""
TRUTH_REST_S = 1500.0
"""Rest after every truth exposure, s (the analysis default ``msi_rest_s``)."""
TRUTH_XCORR_MAX_LAG_S = 1.0
"""Cap of the truth's lag range, s: the analysis default ``xcorr_max_lag_s = "quarter_period"``, ± a
quarter of the run's dominant period (``msdata.segment.dominant_frequency`` of the true a_y), at most
this, the lag at the strongest lobe inside."""


@dataclass(frozen=True, eq=False)
class TruthSignals:
    """The generator's noise-free signals of one drive × role on its uniform true-time grid.

    Nothing of a sensor (noise, bias, vibration, filter errors, mounting, clock, sampling) is in them:
    the true vehicle motion at the vehicle IMU and the participant's true head orientation and angular
    velocity (the behaviour's random head movements are part of the head's true motion).

    Attributes
    ----------
    t_s
        True time, s, uniform at :data:`TRUTH_RATE_HZ` from the drive's start.
    vehicle_offset_s, vehicle_scale
        The vehicle timeline of the same instants: ``t_v = vehicle_offset_s + vehicle_scale · t_s``
        (the vehicle IMU's clock zeroed at its first sample as msdata reads it; ``vehicle_scale`` = 1 +
        the clock's drift against true time).
    world_from_vehicle, world_from_head
        SciPy ``Rotation`` (n): vehicle and head orientation, earth ENU from vehicle / head axes (x fwd,
        y left, z up).
    f_imu_world
        Specific force at the vehicle IMU's position, (n, 3), m/s², ENU, gravity included
        (magnitude ``gravity_m_s2`` at rest).
    omega_head
        Head angular velocity, (n, 3), rad/s, head axes.
    gravity_m_s2
        Local gravity, m/s².
    runs
        ``(run, T_start, T_end)`` per run, true time, s: the true run windows.
    stills
        ``(T_start, T_end)`` per still period, true time, s.
    """

    t_s: FloatArray
    vehicle_offset_s: float
    vehicle_scale: float
    world_from_vehicle: Rotation
    world_from_head: Rotation
    f_imu_world: FloatArray
    omega_head: FloatArray
    gravity_m_s2: float
    runs: tuple[tuple[int, float, float], ...]
    stills: tuple[tuple[float, float], ...]

    def to_vehicle_time(self, t_s: FloatArray | float) -> FloatArray:
        """True time → vehicle timeline, s."""
        return np.asarray(self.vehicle_offset_s + self.vehicle_scale * np.asarray(t_s), dtype=np.float64)

    @property
    def t_vehicle_s(self) -> FloatArray:
        """The samples' times on the vehicle timeline, s."""
        return self.to_vehicle_time(self.t_s)


def truth_inputs(sig: TruthSignals) -> dict[str, FloatArray]:
    """The quantities of the metric definitions, from the truth signals (every sample).

    ``acc_vehicle`` (n, 3): the IMU's specific force in vehicle axes (``a_y`` its y column);
    ``vehicle_roll``, ``head_roll``, ``head_roll_rel``: :func:`msdata.frames.roll_angle` of
    earth_from_vehicle, earth_from_head and vehicle_from_head, rad; ``omega``: head angular velocity
    (head axes); ``f``: the IMU's specific force in head axes (head_from_earth · f_earth, the paper's
    choice); ``g``: gravity in head axes, head_from_earth · (0, 0, g).
    """
    from msdata.frames import roll_angle

    head_from_world = sig.world_from_head.inv()
    acc_v = np.asarray(sig.world_from_vehicle.inv().apply(sig.f_imu_world), dtype=np.float64)
    return {
        "acc_vehicle": acc_v,
        "a_y": acc_v[:, 1],
        "vehicle_roll": roll_angle(sig.world_from_vehicle),
        "head_roll": roll_angle(sig.world_from_head),
        "head_roll_rel": roll_angle(sig.world_from_vehicle.inv() * sig.world_from_head),
        "omega": np.asarray(sig.omega_head, dtype=np.float64),
        "f": np.asarray(head_from_world.apply(sig.f_imu_world), dtype=np.float64),
        "g": np.asarray(head_from_world.apply([0.0, 0.0, sig.gravity_m_s2]), dtype=np.float64),
    }


def _truth_exposure(t: FloatArray, inp: Mapping[str, FloatArray], sel: slice) -> dict[str, Any]:
    """simulate_exposure over the samples ``sel``: the model from the rest equilibrium of gravity in head
    axes at the first sample, through the motion, then TRUTH_REST_S at rest with f = gravity in head
    axes at the last sample (in fixed RK4 steps of 0.05 s, ``rest_scheme="fixed"``: the committed sample
    was made with them, and its truth stays reproducible to the bit; the analysis' adaptive rest agrees
    to a few 1e-8)."""
    from msdata.svc import simulate_exposure

    tt = t[sel]
    g = inp["g"][sel]
    return {
        p: simulate_exposure(
            tt - tt[0],
            inp["omega"][sel],
            inp["f"][sel],
            g0=g[0],
            rest_f=g[-1],
            params=p,
            rest_s=TRUTH_REST_S,
            rest_scheme="fixed",
        )
        for p in TRUTH_PARAMS
    }


def truth_run_metrics(
    sig: TruthSignals, run: int, inputs: Mapping[str, FloatArray] | None = None
) -> dict[str, Any]:
    """The per-run quantities of the metrics table, from the truth signals over the true run window
    (inclusive at both edges; the definitions of :mod:`msdata.metrics` and :mod:`msdata.pipeline`)."""
    from msdata.metrics import head_roll_metrics, quarter_period_lag_s, vehicle_run_metrics
    from msdata.schema import msi_column
    from msdata.segment import dominant_frequency

    inp = truth_inputs(sig) if inputs is None else inputs
    _, t0, t1 = next(r for r in sig.runs if r[0] == run)
    idx = np.flatnonzero((sig.t_s >= t0) & (sig.t_s <= t1))
    sel = slice(int(idx[0]), int(idx[-1]) + 1)
    fs = TRUTH_RATE_HZ
    start_v, end_v = (float(x) for x in sig.to_vehicle_time(np.array([t0, t1])))
    out: dict[str, Any] = {
        "start_s": start_v,
        "end_s": end_v,
        "duration_s": end_v - start_v,
        "n_samples": int(idx.size),
        **vehicle_run_metrics(inp["acc_vehicle"][sel], inp["vehicle_roll"][sel], fs),
        **head_roll_metrics(
            inp["a_y"][sel],
            inp["head_roll"][sel],
            inp["head_roll_rel"][sel],
            fs,
            max_lag_s=quarter_period_lag_s(
                dominant_frequency(inp["a_y"][sel], fs), max_lag_s=TRUTH_XCORR_MAX_LAG_S
            ),
            lobes_only=True,
        ),
    }
    for p, e in _truth_exposure(sig.t_s, inp, sel).items():
        out[msi_column("run_end", p)] = e.msi_end
        out[msi_column("run_peak", p)] = e.msi_peak
        out[msi_column("run_peak_time", p)] = e.peak_time_s * sig.vehicle_scale
    return out


def truth_drive_metrics(sig: TruthSignals, inputs: Mapping[str, FloatArray] | None = None) -> dict[str, Any]:
    """The drive MSI from the truth signals: the model run continuously from the first sample to the
    last, then TRUTH_REST_S at rest; also the resting head posture (mean head roll, earth and relative
    to the vehicle, over the still periods' samples)."""
    from msdata.schema import msi_column

    inp = truth_inputs(sig) if inputs is None else inputs
    t = sig.t_s
    i0 = 0
    sel = slice(i0, t.size)
    still = np.zeros(t.size, dtype=bool)
    for a, b in sig.stills:
        still |= (t >= a) & (t <= b)
    start_v, end_v = (float(x) for x in sig.to_vehicle_time(np.array([t[i0], t[-1]])))
    out: dict[str, Any] = {
        "start_s": start_v,
        "end_s": end_v,
        "duration_s": end_v - start_v,
        "rest_s": TRUTH_REST_S,
        "gravity_m_s2": sig.gravity_m_s2,
        "head_roll_at_rest_deg": math.degrees(float(np.mean(inp["head_roll"][still]))),
        "head_roll_rel_at_rest_deg": math.degrees(float(np.mean(inp["head_roll_rel"][still]))),
    }
    for p, e in _truth_exposure(t, inp, sel).items():
        out[msi_column("drive_end", p)] = e.msi_end
        out[msi_column("drive_peak", p)] = e.msi_peak
        out[msi_column("drive_peak_time", p)] = float(sig.to_vehicle_time(t[i0] + e.peak_time_s))
    return out


TRUTH_CONVENTIONS: dict[str, str] = {
    "frames": "vehicle and head x forward, y left, z up; earth ENU; roll > 0 right side down; a_y > 0 "
    "left; specific force includes gravity",
    "vehicle_timeline": "seconds since the first sample of the vehicle IMU stream as msdata.load reads "
    "it; every time in truth.json (windows, stills, peak times) is on it",
    "clocks": "t_ref = tau + offset_s + drift_ppm*1e-6*(tau - tau0_s); tau = the stream's time on its own "
    "clock as msdata.load reads it (t + epoch), tau0_s = its first sample, t_ref on the vehicle IMU's "
    "clock (docs/session.md 1.6)",
    "mountings": "quat_wxyz of vehicle_from_sensor / head_from_sensor in (FLU-converted) sensor axes",
    "run_windows": "from the start of the entry ramp (one gap before the first pylon) to the end of the "
    "exit ramp (one gap after the last pylon); a run is every sample inside, both edges inclusive",
    "still_windows": "the car stopped: from 0.2 s after it stops to 0.2 s before it moves off",
    "numbers": "every float is the generator's float64 value, written as its shortest repr (reads back bit "
    "for bit); null = undefined (NaN)",
    "truth_signals": "run_metrics and drive_metrics come from the generator's noise-free signals: the "
    "vehicle motion at the vehicle IMU's position and the participant's true head orientation and angular "
    "velocity (the behaviours' random head movements are head motion, so they are in; sensor noise, bias, "
    "vibration, orientation-filter errors, mountings, clocks and sampling are not), on the generator's "
    "uniform true-time grid at 200 Hz (not resampled to the analysis' 100 Hz); a window's times map to "
    "the vehicle timeline by t_v = offset + (1 + drift)*T (|drift| <= 20 ppm)",
    "a_y": "lateral specific force of the vehicle IMU in vehicle axes (y of vehicle_from_earth * "
    "f_earth), m/s2",
    "head_roll": "phi_h = msdata.frames.roll_angle(earth_from_head) (the X angle of the Z-Y-X "
    "decomposition) about the true earth vertical; phi_rel = roll_angle(vehicle_from_head), "
    "vehicle_from_head = earth_from_vehicle^-1 * earth_from_head",
    "head_roll_metrics": "msdata.metrics.head_roll_metrics(a_y, phi_h, phi_rel, 200 Hz, max_lag_s=T/4 "
    "(a quarter of the period of msdata.segment.dominant_frequency(a_y), at most 1 s), lobes_only=True) "
    "over the run: rms_head_roll_deg = sqrt(mean phi_h^2) (about the true vertical; an analysis that "
    "takes the resting posture as upright measures about head_roll_at_rest_deg instead), "
    "rms_head_roll_demeaned_deg about the run mean, mean_head_roll_deg, corr_lat_acc_head_roll = "
    "pearson(a_y, phi_h) (null for a constant series), xcorr_lag_s / xcorr_peak = lagged_xcorr(a_y, "
    "phi_h) (lag > 0: the head after the vehicle; peak = r at the best integer lag), and the *_rel_* "
    "columns the same with phi_rel",
    "vehicle_metrics": "msdata.metrics.vehicle_run_metrics over the run: rms_lat_acc_m_s2 = sqrt(mean "
    "a_y^2), rms_vehicle_roll_deg (roll_angle(earth_from_vehicle)), msdv_y_m_s1_5 / msdv_z_m_s1_5 (W_f "
    "MSDV of the IMU's a_y, a_z in vehicle axes)",
    "run_msi": "msi_end_pct__<set> (at the window's last sample), msi_peak_pct__<set>, "
    "msi_peak_time_s__<set> (s after the window's first sample, vehicle clock): "
    "msdata.svc.simulate_exposure over the run's samples with omega = head angular velocity (head axes), "
    "f = head_from_earth * f_earth of the vehicle IMU (its specific force in head axes: the paper's "
    "choice), g0 = head_from_earth * (0, 0, g) at the first sample, rest_f = the same at the last sample, "
    "rest 1500 s, rk4; sets wada2018 and wada2018_driver",
    "drive_msi": "drive_metrics, per role: msi_drive_end_pct__<set> (at the last sample), "
    "msi_drive_peak_pct__<set>, msi_drive_peak_time_s__<set> (vehicle timeline): the same model run "
    "continuously from the start of the first still period (start_s) to the drive's last sample (end_s) "
    "with the same boundaries, then 1500 s of rest",
    "head_roll_at_rest": "head_roll_at_rest_deg / head_roll_rel_at_rest_deg: mean phi_h / phi_rel over "
    "the samples of every still period of the drive (the resting posture)",
    "behaviour": "head_lag_s and head_gain_deg_per_m_s2 are the generator's parameters (the behaviour's "
    "lag and the run's gain, docs/simulation.md), not measured; lat_freq_hz = the run's speed / (2 gap), "
    "lat_freq_nominal_hz = the condition's speed / (2 gap)",
    "misc_ratings": MISC_CONVENTION,
}
"""The definitions of truth.json (its ``conventions``), also listed in the sample's README."""


def _truth_signals(dr: _Drive, head: _Head, *, vehicle_offset_s: float, vehicle_scale: float) -> TruthSignals:
    return TruthSignals(
        t_s=dr.t,
        vehicle_offset_s=vehicle_offset_s,
        vehicle_scale=vehicle_scale,
        world_from_vehicle=dr.world_from_vehicle,
        world_from_head=head.world_from_head,
        f_imu_world=dr.acc_world["imu"] + np.array([0.0, 0.0, G_LOCAL_M_S2]),
        omega_head=head.omega,
        gravity_m_s2=G_LOCAL_M_S2,
        runs=tuple((int(r["run"]), float(r["T_start"]), float(r["T_end"])) for r in dr.runs),
        stills=tuple((float(a), float(b)) for a, b in dr.stills),
    )


def _truth_metrics(
    dr: _Drive,
    heads: Mapping[str, _Head],
    sigs: Mapping[str, TruthSignals],
    *,
    driver: str,
    passenger: str,
    speed: float,
    gap: float,
    behaviours: Mapping[str, Mapping[str, HeadBehaviour]],
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """truth.json's ``run_metrics`` (per run × role) and ``drive_metrics`` (per role) of one drive."""
    rows: list[dict[str, Any]] = []
    drive_rows: list[dict[str, Any]] = []
    inputs = {role: truth_inputs(sig) for role, sig in sigs.items()}
    for r in dr.runs:
        for role, who in (("driver", driver), ("passenger", passenger)):
            run = int(r["run"])
            rows.append(
                {
                    "run": run,
                    "role": role,
                    "participant": who,
                    **truth_run_metrics(sigs[role], run, inputs[role]),
                    "lat_freq_hz": r["speed_m_s"] / (2 * gap),
                    "lat_freq_nominal_hz": speed / (2 * gap),
                    "head_lag_s": behaviours[who][role].lag_s,
                    "head_gain_deg_per_m_s2": heads[role].run_gains[run],
                }
            )
    for role, who in (("driver", driver), ("passenger", passenger)):
        drive_rows.append({"role": role, "participant": who, **truth_drive_metrics(sigs[role], inputs[role])})
    return rows, drive_rows


# ================================================================================ manifest


def _toml_str(s: str) -> str:
    return json.dumps(s, ensure_ascii=False)


def _manifest_drive(rec: _Recorded, *, ratings: str | None = None) -> str:
    """The manifest's ``[[drives]]`` entry of one drive (its ratings file, if any)."""
    lines = (
        _drive_table(rec, ratings)
        + _drive_sensors(rec)
        + ["", "[drives.segmentation]", _drive_segmentation(rec)]
    )
    return "\n".join(lines) + "\n"


def _drive_table(rec: _Recorded, ratings: str | None) -> list[str]:
    """The ``[[drives]]`` table: id, condition, runs, occupants, ratings; for a ROS drive a note and its
    first still period, declared."""
    plan = rec.plan
    lines = [
        "[[drives]]",
        f"id = {_toml_str(plan.drive_id)}",
        f"condition = {_toml_str(plan.condition)}",
        f"runs = [{', '.join(str(r) for r in plan.runs)}]",
        f"driver = {_toml_str(plan.driver)}",
        f"passenger = {_toml_str(plan.passenger)}",
    ]
    if ratings is not None:
        lines.append(f"ratings = {_toml_str(ratings)}")
    if rec.after is not None and rec.gap_before_s is not None:
        lines.append(f"after = {_toml_str(rec.after)}")
        lines.append(f"gap_before_s = {_toml_float(rec.gap_before_s)}")
    if plan.fmt != "text":
        note = f"recorded with the ROS logger ({plan.fmt}); head accelerometers on their own loggers"
        lines.append(f"notes = {_toml_str(note)}")
        st0, st1 = _toml_float(rec.stills[0]["start_s"]), _toml_float(rec.stills[0]["end_s"])
        lines.append(f"still = {{ start_s = {st0}, end_s = {st1} }}")
    return lines


def _drive_sensors(rec: _Recorded) -> list[str]:
    """The drive's sensor tables: the vehicle IMU, the head orientation sensors (their own files, or
    topics of the ROS recording), the head accelerometers."""
    fmt, info = rec.plan.fmt, rec.info
    lines = ["", "[drives.vehicle_imu]", 'sensor = "mtig"', f"file = {_toml_path(info.vehicle_file)}"]
    if fmt != "text":
        lines += [f"format = {_toml_str(fmt)}", 'stream = "/vehicle/imu"']
    for role in ("driver", "passenger"):
        lines += ["", f"[drives.head_orientation.{role}]"]
        if fmt == "text":
            lines += [f'sensor = "ic3_{role}"', f"file = {_toml_path(info.ic3_files[role])}"]
        else:
            lines += [
                f'sensor = "ic3_ros_{role}"',
                f"file = {_toml_path(info.binary_file)}",
                f"format = {_toml_str(fmt)}",
                f'stream = "/{role}/head/imu"',
            ]
    for role in ("driver", "passenger"):
        lines += [
            "",
            f"[drives.head_acc.{role}]",
            f'sensor = "waa_{role}"',
            f"file = {_toml_path(info.waa_files[role])}",
        ]
    return lines


def _drive_segmentation(rec: _Recorded) -> str:
    """``[drives.segmentation]``: found automatically in the text drives, the true windows for ROS."""
    if rec.plan.fmt == "text":
        return 'method = "auto"'
    wins = ", ".join(
        f"{{ run = {w['run']}, start_s = {_toml_float(w['start_s'])}, end_s = {_toml_float(w['end_s'])} }}"
        for w in rec.windows
    )
    return f"windows = [{wins}]"


def _toml_path(path: str) -> str:
    """A file path as a TOML string, with forward slashes."""
    return _toml_str(Path(path).as_posix())


def _manifest(d: SampleDesign, pids: Sequence[str], ages: Mapping[str, int], drives: Sequence[str]) -> str:
    """The manifest ``session.toml``: the session and analysis, the sensors, the participants, the
    drives (their ``[[drives]]`` entries)."""
    sensors = (
        [_ic3_sensor(d, role) for role in ("driver", "passenger")]
        + [_ic3_ros_sensor(role) for role in ("driver", "passenger")]
        + [_waa_sensor(d, role) for role in ("driver", "passenger")]
    )
    parts = [f'\n[[participants]]\nid = "{p}"\nage = {ages[p]}\nsex = "male"\n' for p in pids]
    return _manifest_head(d) + "".join(sensors) + "".join(parts) + "\n" + "\n".join(drives)


def _manifest_head(d: SampleDesign) -> str:
    """The manifest's start: ``[session]``, ``[analysis]`` and the vehicle IMU's ``[[sensors]]``."""
    conds = ", ".join(f"{c} ({s * 3.6:.0f} km/h, {g:.0f} m)" for c, s, g in d.conditions)
    description = (
        f"Pylon slalom, {d.n_participants} participants, each once as driver and once as passenger; "
        f"conditions {conds}; {d.runs_per_condition} runs each through {d.n_pylons} pylons. Simulated data."
    )
    site = f"straight road with {d.n_pylons} pylons (simulated)"
    vehicle = "simulated compact sedan, 2.37 m wheelbase, right-hand drive"
    metadata = (
        f'{{ generator = "msdata.simulate.make_sample_session", site = {_toml_str(site)}, '
        f"vehicle = {_toml_str(vehicle)} }}"
    )
    return f"""# The bundled sample session of msdata: a simulated replica of the real-car experiment of
# Wada, Fujisawa & Doi (2018), Section 4. Generated by pipelines/make_sample_session.py
# (msdata.simulate.make_sample_session); the true values are in truth.json. Reference: docs/session.md.
schema = 1

[session]
name = {_toml_str(d.session_name)}
date = {d.date}
description = {_toml_str(description)}
metadata = {metadata}

[analysis]
rate_hz = 100.0
max_gap_s = 0.1
params = ["wada2018", "wada2018_driver"]
gia_source = "vehicle"
fit_misc = true                 # a personal MISC model per participant, from the ratings

# Vehicle IMU: Xsens MTi-G near the shift lever, x axis pointing to the car's right (−90° about z);
# the small tilt of the console is not known.
[[sensors]]
id = "mtig"
kind = "vehicle_imu"
format = "xsens"
mounting = {{ euler_deg = [-90.0], sequence = "z" }}
"""


def _ic3_sensor(d: SampleDesign, role: str) -> str:
    """The ``[[sensors]]`` entry of a cap's InertiaCube3 as the lab logger writes it."""
    return f"""
# InertiaCube3 on the {role}'s cap, logged by the lab logger (TimeStamp s, Yaw/Pitch/Roll deg)
[[sensors]]
id = "ic3_{role}"
kind = "head_orientation"
format = "columns"
options = {{ preset = "intersense_ic3" }}
rate_hz = {d.head_orientation_rate_hz:.1f}
reference_frame = "NED"
sensor_axes = "FRD"
mounting = "estimate"
clock = {{ method = "xcorr", signal = "yaw_rate", initial = "start", max_lag_s = 5.0 }}
"""


def _ic3_ros_sensor(role: str) -> str:
    """The ``[[sensors]]`` entry of a cap's InertiaCube3 published through ROS."""
    return f"""
# the same cap sensor published through ROS (ENU / FLU), laptop receive stamps
[[sensors]]
id = "ic3_ros_{role}"
kind = "head_orientation"
reference_frame = "ENU"
sensor_axes = "FLU"
mounting = "estimate"
clock = {{ method = "xcorr", signal = "yaw_rate", initial = "shared", max_lag_s = 1.0 }}
"""


def _waa_sensor(d: SampleDesign, role: str) -> str:
    """The ``[[sensors]]`` entry of a cap's wireless accelerometer."""
    return f"""
# wireless accelerometer on the {role}'s cap: own clock (ms), column map in a sidecar file
[[sensors]]
id = "waa_{role}"
kind = "head_acc"
format = "columns"
rate_hz = {d.head_acc_rate_hz:.1f}
mounting = "estimate"
clock = {{ method = "xcorr", signal = "acc", initial = "start", max_lag_s = 5.0 }}
"""


def _wrap(text: str, indent: str = "") -> str:
    import textwrap

    return textwrap.fill(
        text, width=110, initial_indent=indent, subsequent_indent=" " * len(indent), break_on_hyphens=False
    )


def _names(row: Iterable[str]) -> str:
    return ", ".join(f"`{k}`" for k in row)


def _readme(
    d: SampleDesign,
    seed: int,
    drives: Mapping[str, Any],
    top: Sequence[str],
    people: Mapping[str, Any] | None = None,
) -> str:
    """The sample's README: the folder, the design and drives, the MISC raters, truth.json's fields
    and definitions (``top``: its top-level keys; ``people``: truth.json's participants)."""
    return _readme_intro(d, seed, drives) + _readme_misc(people or {}) + _readme_truth(drives, top)


def _files_kind(fmt: str) -> str:
    """The files of a drive recorded as ``fmt``, for the README's table."""
    return "Xsens .txt + IC3 .csv + accelerometer .csv" if fmt == "text" else f"{fmt} + accelerometer .csv"


def _readme_intro(d: SampleDesign, seed: int, drives: Mapping[str, Any]) -> str:
    """The README's start: what the folder holds, how to regenerate it, the design, the drives."""
    rows = "\n".join(
        f"| `{k}` | {v['condition']} | {', '.join(str(r) for r in v['runs'])} | {v['driver']} | "
        f"{v['passenger']} | {_files_kind(v['format'])} |"
        for k, v in drives.items()
    )
    conds = ", ".join(f"{c} ({sp * 3.6:.0f} km/h, {g:.0f} m)" for c, sp, g in d.conditions)
    return f"""# msdata sample session (simulated)

A seeded, simulated replica of the real-car experiment of Wada, Fujisawa & Doi (2018), Section 4, in the
file formats such experiments really produce. It is the default session of `msdata run`. Regenerate it
with `python pipelines/make_sample_session.py` (seed {seed}); `tests/test_sample_session.py` checks that
this reproduces every file: byte for byte with the Python, package releases, machine and NumPy SIMD
features recorded in `truth.json` (`generated_with`), and with any others value by value (text
identical, every number to 1e-9 relative or one unit of its last printed digit).

- `session.toml`: the manifest (`docs/session.md`).
- `truth.json`: the true values: clock offsets and drifts in the manifest's convention, mountings,
  sensor biases, lost samples, run windows and still periods on the vehicle timeline, the participants'
  head behaviours, and the true metrics per run × role and the true drive MSI per drive × role, under
  the definitions of the analysis (below).
- `raw/<drive>/`: `mtig.txt` (Xsens MT Manager export, {d.vehicle_rate_hz:g} Hz), `ic3_<role>.csv`
  (InertiaCube3 logger, {d.head_orientation_rate_hz:g} Hz, degrees, NED / FRD), `waa_<role>.csv` (head
  accelerometer, {d.head_acc_rate_hz:g} Hz, g, own clock, with a `.columns.toml` column map), or
  `drive.bag` / `drive.mcap` (ROS `sensor_msgs/Imu` topics `/vehicle/imu`, `/driver/head/imu`,
  `/passenger/head/imu`), and `ratings.csv` (both occupants' MISC ratings, 0–10: `time_s` on the
  vehicle timeline, or `clock_time` in UTC for the ROS drive).

Design: {d.n_participants} participants, each once driver and once front passenger; conditions
{conds}; {d.runs_per_condition} runs each
through {d.n_pylons} pylons. The car is right-hand drive (driver on the right). Simulation details:
`docs/simulation.md`.

| drive | condition | runs | driver | passenger | files |
|---|---|---|---|---|---|
{rows}
"""


def _readme_misc(people: Mapping[str, Any]) -> str:
    """The README's MISC section: how the ratings come about, each participant's parameters."""
    misc_rows = "\n".join(
        f"| {p} | {v['misc']['params']['b_m_s2']:g} | {v['misc']['params']['K']:g} | "
        f"{v['misc']['params']['beta1_s']:g} | {v['misc']['params']['beta2_s']:g} | "
        f"{v['misc']['rating_noise_sd']:g} |"
        for p, v in people.items()
    )
    return f"""
## MISC ratings

Both occupants rate their MISC every minute, from a random moment 5–65 s after the drive's start
until 8 minutes after its end (the car parked, the occupants seated), as integers 0–10: the MISC
variant of the SVC model (`inoue2025_misc`) with each participant's own b, K, β₁, β₂ on their true head
motion, plus the participant's rating noise, rounded and clipped. `msdata run` fits a personal model
per participant to these ratings (`fit_misc = true`).

| participant | b [m/s²] | K | β₁ [s] | β₂ [s] | rating noise SD |
|---|---|---|---|---|---|
{misc_rows}

These participants are fictional and far faster and more susceptible than the paper's average
(b = 1.9 m/s², K = 5.97, β₁ = 23.9 s, β₂ = 277 s), with which these 20–70-s drives predict MISC ≤ 0.03:
integer ratings would all be 0. The ranges (b 0.4–0.9 m/s², K 30–70, β₁ 40–80 s, β₂ 12–30 s) make MISC
peak at 2–9 about a minute after a drive and decay over minutes, so that minute ratings identify the
four parameters (`msdata/simulate/sample_misc.py` explains the choice).
"""


def _readme_truth(drives: Mapping[str, Any], top: Sequence[str]) -> str:
    """The README's truth.json section: its fields and definitions (TRUTH_CONVENTIONS)."""
    first = next(iter(drives.values()))
    fields = "\n\n".join(
        [
            _wrap(f"Top level: {_names(top)}."),
            _wrap(f"Per drive (`drives.<id>`): {_names(first)}."),
            _wrap(f"`run_metrics`, one row per run × role: {_names(first['run_metrics'][0])}.", "- ")
            + "\n"
            + _wrap(f"`drive_metrics`, one row per role: {_names(first['drive_metrics'][0])}.", "- "),
        ]
    )
    conventions = "\n".join(_wrap(f"`{k}`: {v}", "- ") for k, v in TRUTH_CONVENTIONS.items())
    return f"""
## truth.json

{fields}

`<set>` is `wada2018` or `wada2018_driver`. Definitions (truth.json's `conventions`):

{conventions}
"""
