"""The sample session's design and its true motion: the car through the slalom (the vehicle model of
:mod:`msdata.simulate.vehicle` with its preview driver) on a uniform true-time grid, and the occupants'
heads on it (:class:`~msdata.simulate.head.HeadBehaviour`). No sensor and no file here: what the
devices would measure is :mod:`msdata.simulate.sample_files`, the true metrics
:mod:`msdata.simulate.sample_truth` (the generator is :func:`msdata.simulate.make_sample_session`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from msdata.simulate.head import HeadBehaviour, simulate_behaviour_roll, smooth_noise
from msdata.simulate.vehicle import SEDAN, simulate_slalom, slalom_amplitude_m

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation


__all__ = [
    "SAMPLE_SEED",
    "SampleDesign",
    "TrueDrive",
    "TrueHead",
    "simulate_drive",
    "simulate_head",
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
class TrueDrive:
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


def simulate_drive(
    speed: float,
    gap: float,
    run_numbers: Sequence[int],
    n_pylons: int,
    rng: np.random.Generator,
    *,
    hard: bool,
) -> TrueDrive:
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


def _assemble_drive(track: _Track) -> TrueDrive:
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
    return TrueDrive(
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
class TrueHead:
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


def simulate_head(
    drive: TrueDrive, role: str, behaviour: HeadBehaviour, rng: np.random.Generator, *, bracing: float = 0.0
) -> TrueHead:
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
    return TrueHead(
        world_from_head=r_wh, roll=roll, omega=omega, f_cap=np.asarray(f_cap), run_gains=run_gains
    )
