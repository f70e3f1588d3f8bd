"""A synthetic car drive with exact kinematics, for the tests of real-world logs (phones, CAN exports).

The car stands still for 5 s, speeds up to 10 m/s, slaloms three times (a_y = A sin(2π f (t − a)) over
six half periods from each start a), brakes to a stop at 104 s and stands until the end. Everything
follows from the speed v(t) and the lateral acceleration a_y(t): the yaw rate r = a_y / v, the heading
ψ = ψ₀ + ∫r dt, the vehicle roll φ = roll_gain · a_y and

    earth_from_vehicle = Rz(ψ) · Rx(φ),   f_vehicle = Rx(φ)⁻¹ · (a_x, a_y, g)

(specific force in vehicle axes x fwd, y left, z up; a_x = dv/dt). The speed ends where it started, so
the mean longitudinal acceleration over the motion is zero. ``tilt_deg`` stands the car on a road
cambered about its x axis during the first stop (the road, not the car's suspension: the specific
force tilts in vehicle axes, φ stays the road's), the trap of a mounting estimated from one still.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

G = 9.80665
RUN_STARTS = (20.0, 50.0, 80.0)
SLALOM_HZ = 0.3
RUN_S = 6 / (2 * SLALOM_HZ)  # six half periods: 10 s


@dataclass
class CarDrive:
    """Truth on the sample times ``t`` (s): ``f`` specific force and ``omega`` angular velocity in
    vehicle axes, ``R`` earth (ENU) from vehicle, ``v`` speed m/s, ``a_x``/``a_y`` the horizontal
    accelerations along / left of the direction of travel, ``psi`` the heading (ENU, rad), ``course``
    degrees clockwise from north."""

    t: NDArray[np.float64]
    f: NDArray[np.float64]
    omega: NDArray[np.float64]
    R: Rotation
    v: NDArray[np.float64]
    a_x: NDArray[np.float64]
    a_y: NDArray[np.float64]
    psi: NDArray[np.float64]
    phi: NDArray[np.float64]

    @property
    def course_deg(self) -> NDArray[np.float64]:
        return np.asarray(np.mod(90.0 - np.degrees(self.psi), 360.0))

    def run_mask(self, k: int) -> NDArray[np.bool_]:
        a = RUN_STARTS[k]
        return (self.t >= a) & (self.t <= a + RUN_S)


def make_drive(
    fs: float = 100.0,
    *,
    T: float = 120.0,
    amp: float = 2.0,
    roll_gain: float = 0.01,
    psi0: float = 0.4,
    vibration: float = 0.0,
    tilt_deg: float = 0.0,
    seed: int = 3,
) -> CarDrive:
    """The drive sampled at ``fs`` (see the module notes); ``vibration`` adds that much Gaussian noise
    (m/s², SD) to the vertical specific force while the car moves."""
    t = np.arange(0.0, T, 1.0 / fs)
    dt = 1.0 / fs
    a_x = np.where((t >= 5.0) & (t < 9.0), 2.5, 0.0) + np.where((t >= 100.0) & (t < 104.0), -2.5, 0.0)
    v = np.concatenate([[0.0], np.cumsum(0.5 * (a_x[1:] + a_x[:-1])) * dt])
    v = np.clip(v, 0.0, None)
    a_y = np.zeros_like(t)
    for a in RUN_STARTS:
        m = (t >= a) & (t <= a + RUN_S)
        a_y[m] = amp * np.sin(2 * np.pi * SLALOM_HZ * (t[m] - a))
    r = np.where(v > 0.5, a_y / np.maximum(v, 0.5), 0.0)
    psi = psi0 + np.concatenate([[0.0], np.cumsum(0.5 * (r[1:] + r[:-1])) * dt])
    phi = roll_gain * a_y
    R = Rotation.from_euler("ZYX", np.column_stack([psi, 0 * t, phi]))
    f = Rotation.from_euler("x", phi[:, None]).inv().apply(np.column_stack([a_x, a_y, np.full_like(t, G)]))
    if tilt_deg:
        first_stop = t < 5.0
        f[first_stop] = Rotation.from_euler("x", np.radians(tilt_deg)).inv().apply(f[first_stop])
        R_road = Rotation.from_euler("ZYX", [[psi0, 0.0, np.radians(tilt_deg)]])
        quats = R.as_quat()
        quats[first_stop] = R_road.as_quat()
        R = Rotation.from_quat(quats)
    if vibration:
        rng = np.random.default_rng(seed)
        f[:, 2] += np.where(v > 0.1, vibration, 0.0) * rng.normal(size=t.size)
    w = (R[:-1].inv() * R[1:]).as_rotvec() * fs
    omega = np.vstack([w[:1], 0.5 * (w[1:] + w[:-1]), w[-1:]])
    return CarDrive(t, f, omega, R, v, a_x, a_y, psi, phi)
