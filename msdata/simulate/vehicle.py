"""Single-track (bicycle) vehicle model with lateral, yaw and roll freedom, a preview driver and a
pylon slalom.

Frames and signs (CONTRIBUTING.md): world ENU with the slalom along world +x; vehicle axes x forward,
y left, z up. Lateral acceleration a_y > 0 points left. Roll φ > 0 is right-hand about +x (right side
down): in a left turn (a_y > 0) the body rolls outward, φ > 0. Accelerations are specific force
(gravity included): at rest upright the vehicle reads (0, 0, +9.81) m/s².

Model (linear tyres, constant forward speed u, small roll angle; Segel-type 3-DOF model)::

    m (v' + u r) − m_s h ṗ          = F_f + F_r                      (lateral)
    I_z r'                          = a F_f − b F_r                  (yaw)
    (I_xs + m_s h²) ṗ − m_s h (v' + u r) = −(K_φ − m_s g h) φ − C_φ p   (roll about the roll axis)
    F_f = −C_f ((v + a r)/u − δ),   F_r = −C_r (v − b r)/u           (linear tyres, per axle)
    X' = u cos ψ − v sin ψ,  Y' = u sin ψ + v cos ψ,  ψ' = r,  φ' = p

with v the lateral velocity (yaw-frame) of the roll-axis point O below the sprung-mass centre of
gravity, r = ψ' the yaw rate, h the height of the sprung-mass CG above the roll axis. The preview
driver (no dead time) steers the road wheels by the curvature that brings the vehicle, on a circular
arc, onto the target path at the preview point::

    e = y_target(X + L cos ψ) − (Y + L sin ψ),   L = u · T_p,
    δ = G · (ℓ + K_us u²) · 2 e / L²

(Kondo's single-point preview model with the steady-state inverse ℓ + K_us u² of the vehicle;
K_us = (m/ℓ)(b/C_f − a/C_r) the understeer gradient, rad/(m/s²)). See ``docs/simulation.md``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.errors import ParameterError, describe

if TYPE_CHECKING:
    import pandas as pd
    from scipy.spatial.transform import Rotation

__all__ = [
    "GRAVITY_M_S2",
    "SEDAN",
    "PreviewDriver",
    "SlalomTrack",
    "VehicleMotion",
    "VehicleParams",
    "make_slalom_track",
    "simulate_slalom",
    "simulate_vehicle",
    "slalom_amplitude_m",
    "slalom_frequency_hz",
]

FloatArray = NDArray[np.float64]

GRAVITY_M_S2 = 9.81
"""Gravity used throughout the simulation, m/s² (the SVC model's upright rest value)."""


@dataclass(frozen=True)
class VehicleParams:
    """Parameters of the single-track roll model (a compact sedan by default, see :data:`SEDAN`).

    Attributes
    ----------
    wheelbase_m
        Wheelbase ℓ, m (the paper's simulated sedan: 2.37 m).
    mass_kg
        Total mass m, kg.
    sprung_mass_kg
        Sprung mass m_s (body), kg.
    cg_to_front_axle_m
        Horizontal distance a from the centre of gravity to the front axle, m (b = ℓ − a).
    yaw_inertia_kg_m2
        Yaw moment of inertia I_z about the vertical axis through the CG, kg·m².
    roll_inertia_kg_m2
        Roll moment of inertia I_xs of the sprung mass about the longitudinal axis through its own CG,
        kg·m².
    cg_height_m
        Height of the sprung-mass centre of gravity above the ground, m.
    roll_axis_height_m
        Height of the roll axis above the ground below the CG, m.
    roll_stiffness_n_m_rad
        Total roll stiffness K_φ of the suspension and anti-roll bars, N·m/rad.
    roll_damping_n_m_s_rad
        Total roll damping C_φ, N·m·s/rad.
    cornering_stiffness_front_n_rad, cornering_stiffness_rear_n_rad
        Cornering stiffness per axle (two tyres) C_f and C_r of the linear tyre model, N/rad.
    """

    wheelbase_m: float = 2.37
    mass_kg: float = 1150.0
    sprung_mass_kg: float = 1000.0
    cg_to_front_axle_m: float = 0.948
    yaw_inertia_kg_m2: float = 1550.0
    roll_inertia_kg_m2: float = 350.0
    cg_height_m: float = 0.52
    roll_axis_height_m: float = 0.07
    roll_stiffness_n_m_rad: float = 50400.0
    roll_damping_n_m_s_rad: float = 4000.0
    cornering_stiffness_front_n_rad: float = 80000.0
    cornering_stiffness_rear_n_rad: float = 90000.0

    def __post_init__(self) -> None:
        for name in (
            "wheelbase_m",
            "mass_kg",
            "sprung_mass_kg",
            "cg_to_front_axle_m",
            "yaw_inertia_kg_m2",
            "roll_inertia_kg_m2",
            "cg_height_m",
            "roll_stiffness_n_m_rad",
            "roll_damping_n_m_s_rad",
            "cornering_stiffness_front_n_rad",
            "cornering_stiffness_rear_n_rad",
        ):
            val = getattr(self, name)
            if not (math.isfinite(val) and val > 0):
                raise ParameterError(
                    describe(
                        "invalid vehicle parameter", field=name, expected="a positive number", found=repr(val)
                    )
                )
        if not 0 < self.cg_to_front_axle_m < self.wheelbase_m:
            raise ParameterError(
                describe(
                    "CG outside the wheelbase",
                    field="cg_to_front_axle_m",
                    expected=f"0 < a < wheelbase ({self.wheelbase_m} m)",
                    found=repr(self.cg_to_front_axle_m),
                )
            )
        if self.sprung_mass_kg > self.mass_kg:
            raise ParameterError(
                describe(
                    "sprung mass larger than the total mass",
                    field="sprung_mass_kg",
                    expected=f"≤ mass_kg ({self.mass_kg})",
                    found=repr(self.sprung_mass_kg),
                )
            )
        tip = self.sprung_mass_kg * GRAVITY_M_S2 * self.roll_arm_m
        if self.roll_stiffness_n_m_rad <= tip:
            raise ParameterError(
                describe(
                    "roll stiffness too low: the body would fall over",
                    field="roll_stiffness_n_m_rad",
                    expected=f"> m_s g h = {tip:.0f} N·m/rad",
                    found=repr(self.roll_stiffness_n_m_rad),
                )
            )

    @property
    def cg_to_rear_axle_m(self) -> float:
        """Horizontal distance b from the CG to the rear axle, m."""
        return self.wheelbase_m - self.cg_to_front_axle_m

    @property
    def roll_arm_m(self) -> float:
        """Height h of the sprung-mass CG above the roll axis, m."""
        return self.cg_height_m - self.roll_axis_height_m

    @property
    def understeer_gradient_rad_s2_m(self) -> float:
        """Understeer gradient K_us = (m/ℓ)(b/C_f − a/C_r), rad road-wheel angle per m/s² (> 0 understeer)."""
        return (self.mass_kg / self.wheelbase_m) * (
            self.cg_to_rear_axle_m / self.cornering_stiffness_front_n_rad
            - self.cg_to_front_axle_m / self.cornering_stiffness_rear_n_rad
        )

    @property
    def roll_gradient_rad_s2_m(self) -> float:
        """Steady-state roll angle per lateral acceleration, m_s h / (K_φ − m_s g h), rad per m/s²."""
        msh = self.sprung_mass_kg * self.roll_arm_m
        return msh / (self.roll_stiffness_n_m_rad - msh * GRAVITY_M_S2)

    @property
    def roll_frequency_hz(self) -> float:
        """Undamped natural frequency of the body roll mode (vehicle held laterally), Hz."""
        ix = self.roll_inertia_kg_m2 + self.sprung_mass_kg * self.roll_arm_m**2
        k = self.roll_stiffness_n_m_rad - self.sprung_mass_kg * GRAVITY_M_S2 * self.roll_arm_m
        return math.sqrt(k / ix) / (2 * math.pi)

    @property
    def roll_damping_ratio(self) -> float:
        """Damping ratio of the body roll mode (vehicle held laterally), dimensionless."""
        ix = self.roll_inertia_kg_m2 + self.sprung_mass_kg * self.roll_arm_m**2
        k = self.roll_stiffness_n_m_rad - self.sprung_mass_kg * GRAVITY_M_S2 * self.roll_arm_m
        return self.roll_damping_n_m_s_rad / (2 * math.sqrt(k * ix))


SEDAN = VehicleParams()
"""A compact front-engined sedan with the paper's 2.37 m wheelbase (values in ``docs/simulation.md``):
60 % of the weight on the front axle, understeer gradient ≈ 2°/g, roll gradient ≈ 5.5°/g, roll mode
≈ 1.45 Hz with damping ratio ≈ 0.4."""


@dataclass(frozen=True)
class PreviewDriver:
    """Single-point preview steering controller (no dead time).

    Attributes
    ----------
    preview_s
        Preview time T_p, s (the paper's CarSim driver: 0.5 s). The preview distance is L = u·T_p.
    gain
        Gain G on the curvature demand 2e/L² (1 = the textbook model, dimensionless).
    max_steer_rad
        Saturation of the road-wheel angle, rad.
    """

    preview_s: float = 0.5
    gain: float = 1.0
    max_steer_rad: float = 0.6

    def __post_init__(self) -> None:
        for name in ("preview_s", "gain", "max_steer_rad"):
            val = getattr(self, name)
            if not (math.isfinite(val) and val > 0):
                raise ParameterError(
                    describe(
                        "invalid driver parameter", field=name, expected="a positive number", found=repr(val)
                    )
                )


def slalom_frequency_hz(speed_m_s: float, gap_m: float) -> float:
    """Nominal lateral frequency of a slalom, v / (2·gap), Hz.

    >>> round(slalom_frequency_hz(30 / 3.6, 20.0), 3), round(slalom_frequency_hz(40 / 3.6, 15.0), 3)
    (0.208, 0.37)
    """
    _check_positive("speed_m_s", speed_m_s)
    _check_positive("gap_m", gap_m)
    return speed_m_s / (2.0 * gap_m)


# Default path-amplitude rule: drivers choose a lateral offset near A0 at low lateral acceleration and
# limit the lateral acceleration demand of the path (tanh saturation at A_MAX). Calibrated so that the
# preview driver and SEDAN reproduce the paper's RMS lateral accelerations (1.83 m/s² at 30 km/h, 20 m;
# 3.45 m/s² at 40 km/h, 15 m) within a few percent (docs/simulation.md).
_AMP_A0_M = 1.64
_AMP_AMAX_M_S2 = 6.2


def slalom_amplitude_m(speed_m_s: float, gap_m: float) -> float:
    """Default lateral amplitude of the target path of a slalom, m.

    The target path is y = A cos(π x / gap) (spatial period 2·gap). Its peak lateral acceleration is
    A·Ω² with Ω = π·v/gap; the default A limits that demand like a driver would:
    ``A = a_max · tanh(A0 Ω² / a_max) / Ω²`` with A0 = 1.64 m and a_max = 6.2 m/s² (an empirical rule,
    calibrated on the paper's reported RMS lateral accelerations; see ``docs/simulation.md``).

    Parameters
    ----------
    speed_m_s
        Vehicle speed, m/s.
    gap_m
        Distance between pylons, m.

    Returns
    -------
    float
        Amplitude A, m.

    >>> round(slalom_amplitude_m(30 / 3.6, 20.0), 2), round(slalom_amplitude_m(40 / 3.6, 15.0), 2)
    (1.54, 1.02)
    """
    _check_positive("speed_m_s", speed_m_s)
    _check_positive("gap_m", gap_m)
    omega2 = (math.pi * speed_m_s / gap_m) ** 2
    return _AMP_AMAX_M_S2 * math.tanh(_AMP_A0_M * omega2 / _AMP_AMAX_M_S2) / omega2


def _smootherstep(s: FloatArray) -> FloatArray:
    s = np.clip(s, 0.0, 1.0)
    return s * s * s * (s * (6.0 * s - 15.0) + 10.0)


@dataclass(frozen=True)
class SlalomTrack:
    """A straight road with pylons every ``gap_m`` and the target path of a driver weaving through them.

    The target path is ``y = side · A · w(x) · cos(π (x − x_0)/gap)`` in world (ENU) metres along the
    road (+x): it passes pylon k at lateral offset ``side·(−1)^k·A`` (alternately left and right). The
    envelope ``w`` rises smoothly (C²) from 0 to 1 over the gap before the first pylon and falls over the
    gap after the last one; before and after that the path is the straight line y = 0.

    Attributes
    ----------
    gap_m
        Distance between pylons, m.
    amplitude_m
        Lateral amplitude A of the target path, m.
    n_pylons
        Number of pylons.
    first_pylon_x_m
        Position x_0 of the first pylon along the road, m (≥ one gap, so the entry ramp fits).
    first_side
        +1 to pass the first pylon with the vehicle on its left (y > 0), −1 on its right.
    """

    gap_m: float
    amplitude_m: float
    n_pylons: int
    first_pylon_x_m: float
    first_side: int = 1

    def __post_init__(self) -> None:
        _check_positive("gap_m", self.gap_m)
        if not (math.isfinite(self.amplitude_m) and self.amplitude_m >= 0):
            raise ParameterError(
                describe(
                    "invalid slalom amplitude",
                    field="amplitude_m",
                    expected="≥ 0 m",
                    found=repr(self.amplitude_m),
                )
            )
        if int(self.n_pylons) != self.n_pylons or self.n_pylons < 1:
            raise ParameterError(
                describe(
                    "invalid number of pylons",
                    field="n_pylons",
                    expected="an integer ≥ 1",
                    found=repr(self.n_pylons),
                )
            )
        if self.first_side not in (1, -1):
            raise ParameterError(
                describe(
                    "invalid first side", field="first_side", expected="+1 or -1", found=repr(self.first_side)
                )
            )

    @property
    def pylon_x_m(self) -> FloatArray:
        """Positions of the pylons along the road, m."""
        return self.first_pylon_x_m + self.gap_m * np.arange(self.n_pylons, dtype=np.float64)

    @property
    def start_x_m(self) -> float:
        """Where the target path leaves the straight line (one gap before the first pylon), m."""
        return self.first_pylon_x_m - self.gap_m

    @property
    def end_x_m(self) -> float:
        """Where the target path is straight again (one gap after the last pylon), m."""
        return self.first_pylon_x_m + self.gap_m * self.n_pylons

    def target_y(self, x: ArrayLike) -> FloatArray:
        """Lateral position of the target path at road positions ``x`` (m), m (world y, left > 0)."""
        xa = np.asarray(x, dtype=np.float64)
        last = self.first_pylon_x_m + self.gap_m * (self.n_pylons - 1)
        w = _smootherstep((xa - self.start_x_m) / self.gap_m) * (
            1.0 - _smootherstep((xa - last) / self.gap_m)
        )
        return (
            self.first_side * self.amplitude_m * w * np.cos(np.pi * (xa - self.first_pylon_x_m) / self.gap_m)
        )

    def target_y_scalar(self, x: float) -> float:
        """:meth:`target_y` for one position (fast path for the integrator), m."""
        s0 = (x - self.start_x_m) / self.gap_m
        if s0 <= 0.0 or x >= self.end_x_m:
            return 0.0
        s1 = (x - self.first_pylon_x_m) / self.gap_m - (self.n_pylons - 1)
        w = 1.0
        if s0 < 1.0:
            w = s0 * s0 * s0 * (s0 * (6.0 * s0 - 15.0) + 10.0)
        if s1 > 0.0:
            w *= 1.0 - s1 * s1 * s1 * (s1 * (6.0 * s1 - 15.0) + 10.0)
        return (
            self.first_side
            * self.amplitude_m
            * w
            * math.cos(math.pi * (x - self.first_pylon_x_m) / self.gap_m)
        )


def make_slalom_track(
    speed_m_s: float,
    gap_m: float,
    *,
    n_pylons: int | None = None,
    duration_s: float | None = None,
    amplitude_m: float | None = None,
    lead_in_m: float | None = None,
    lead_out_m: float = 0.0,
    first_side: int = 1,
) -> SlalomTrack:
    """Build a :class:`SlalomTrack` with a given number of pylons or one filling ``duration_s``.

    Parameters
    ----------
    speed_m_s
        Vehicle speed, m/s (used for the default amplitude and for ``duration_s``).
    gap_m
        Distance between pylons, m.
    n_pylons
        Number of pylons (e.g. 5 for the paper's experiment). Give this or ``duration_s``.
    duration_s
        Make the slalom (entry ramp, pylons, exit ramp) as long as the vehicle can drive it, along the
        weaving target path, in at most this time from x = ``lead_in_m`` (keeping ``lead_out_m``), s.
    amplitude_m
        Lateral amplitude of the target path, m; default :func:`slalom_amplitude_m`.
    lead_in_m
        Straight road before the entry ramp, m (default one gap, so that the driver's preview point starts
        on the straight).
    lead_out_m
        With ``duration_s``: straight road kept free after the exit ramp, m.
    first_side
        +1: the first pylon is passed with the vehicle on its left; −1: on its right.

    Returns
    -------
    SlalomTrack
    """
    _check_positive("speed_m_s", speed_m_s)
    _check_positive("gap_m", gap_m)
    _check_slalom_length(n_pylons, duration_s)
    amp = slalom_amplitude_m(speed_m_s, gap_m) if amplitude_m is None else float(amplitude_m)
    lead_in_m = float(gap_m) if lead_in_m is None else float(lead_in_m)
    if duration_s is not None:
        n_pylons = _pylons_for_duration(speed_m_s, gap_m, duration_s, amp, lead_in_m, lead_out_m)
    assert n_pylons is not None
    return SlalomTrack(
        gap_m=float(gap_m),
        amplitude_m=amp,
        n_pylons=int(n_pylons),
        first_pylon_x_m=float(lead_in_m) + float(gap_m),
        first_side=first_side,
    )


def _check_slalom_length(n_pylons: int | None, duration_s: float | None) -> None:
    """Raise :class:`ParameterError` unless exactly one of ``n_pylons`` and ``duration_s`` is given."""
    if (n_pylons is None) == (duration_s is None):
        raise ParameterError(
            describe(
                "slalom length is ambiguous",
                field="n_pylons / duration_s",
                expected="exactly one of n_pylons and duration_s",
                found=f"n_pylons={n_pylons!r}, duration_s={duration_s!r}",
            )
        )


def _pylons_for_duration(
    speed_m_s: float, gap_m: float, duration_s: float, amp: float, lead_in_m: float, lead_out_m: float
) -> int:
    """The pylons of amplitude ``amp`` that fit in ``duration_s`` (see :func:`make_slalom_track`); ≥ 1."""
    _check_positive("duration_s", duration_s)
    # the weaving path is longer than the road: arc length per metre of road of y = A cos(πx/gap)
    xs = np.linspace(0.0, gap_m, 513)
    arc = float(np.mean(np.sqrt(1.0 + (amp * math.pi / gap_m * np.sin(math.pi * xs / gap_m)) ** 2)))
    n_pylons = math.floor((speed_m_s * duration_s - lead_in_m - lead_out_m) / (gap_m * arc)) - 1
    need_s = (3 * gap_m + lead_in_m + lead_out_m) / speed_m_s
    if n_pylons < 1:
        raise ParameterError(
            describe(
                "slalom too short for one pylon",
                field="duration_s",
                expected=f"≥ {need_s:.3g} s at {speed_m_s:.3g} m/s",
                found=repr(duration_s),
            )
        )
    return n_pylons


@dataclass(frozen=True, eq=False)
class VehicleMotion:
    """Simulated vehicle motion sampled at ``t``.

    Attributes
    ----------
    t
        Sample times, shape (n,), s.
    x_m, y_m
        World (ENU) position of the reference point O (on the roll axis below the sprung-mass CG), m;
        the road runs along +x, y > 0 is left.
    target_y_m
        Lateral position of the driver's target path at ``x_m``, m.
    speed_m_s
        Forward speed u, shape (n,), m/s.
    steer_rad
        Road-wheel steering angle δ, rad (> 0 steers left).
    yaw_rad, roll_rad, pitch_rad
        Heading ψ (from world +x, counter-clockwise from above), body roll φ (> 0 right side down) and
        pitch θ (zero: the model has no pitch freedom), rad. Orientation ``world_from_vehicle`` =
        Rz(ψ)·Ry(θ)·Rx(φ) (intrinsic Z-Y-X).
    lateral_velocity_m_s, yaw_rate_rad_s, roll_rate_rad_s
        Model states v (yaw-frame lateral velocity of O), r = dψ/dt and p = dφ/dt.
    lateral_acceleration_dot_m_s2, yaw_acceleration_rad_s2, roll_acceleration_rad_s2
        Their time derivatives v', r', ṗ (used to compute the acceleration of any body point).
    acc
        Specific force at the sensor position, shape (n, 3), m/s², vehicle axes, gravity included.
    gyr
        Angular velocity of the body, shape (n, 3), rad/s, vehicle axes: (p, r sin φ, r cos φ).
    sensor_position_m
        Position of the sensor relative to the sprung-mass CG, vehicle axes, m.
    vehicle, driver, track
        The parameters used.
    """

    t: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    target_y_m: FloatArray
    speed_m_s: FloatArray
    steer_rad: FloatArray
    yaw_rad: FloatArray
    roll_rad: FloatArray
    pitch_rad: FloatArray
    lateral_velocity_m_s: FloatArray
    yaw_rate_rad_s: FloatArray
    roll_rate_rad_s: FloatArray
    lateral_acceleration_dot_m_s2: FloatArray
    yaw_acceleration_rad_s2: FloatArray
    roll_acceleration_rad_s2: FloatArray
    acc: FloatArray
    gyr: FloatArray
    sensor_position_m: tuple[float, float, float]
    vehicle: VehicleParams
    driver: PreviewDriver
    track: SlalomTrack | None = None
    log: tuple[str, ...] = field(default=())

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    @property
    def world_from_vehicle(self) -> Rotation:
        """Orientation of the vehicle body, SciPy ``Rotation`` (n samples), world (ENU) from vehicle axes."""
        from scipy.spatial.transform import Rotation

        return Rotation.from_euler("ZYX", np.column_stack([self.yaw_rad, self.pitch_rad, self.roll_rad]))

    @property
    def quat(self) -> FloatArray:
        """``world_from_vehicle`` as quaternions, shape (n, 4), scalar-last (x, y, z, w)."""
        return np.asarray(self.world_from_vehicle.as_quat(), dtype=np.float64)

    @property
    def steady_mask(self) -> NDArray[np.bool_]:
        """Samples of the steady slalom: between the second and the second-to-last pylon, shape (n,).

        Excludes the entry and exit ramps and their transients (all True without a track or with fewer
        than 4 pylons).
        """
        tr = self.track
        if tr is None or tr.n_pylons < 4:
            return np.ones(self.n_samples, dtype=bool)
        px = tr.pylon_x_m
        return (self.x_m >= px[1]) & (self.x_m <= px[-2])

    @property
    def lat_acc_m_s2(self) -> FloatArray:
        """Lateral specific force at the sensor, vehicle y axis, m/s² (> 0 toward the left)."""
        return self.acc[:, 1]

    def specific_force_at(
        self, position_m: Sequence[float] = (0.0, 0.0, 0.0), frame: str = "vehicle"
    ) -> FloatArray:
        """Specific force of a body-fixed point (gravity included), m/s².

        Parameters
        ----------
        position_m
            Point relative to the sprung-mass CG, vehicle axes, m (e.g. a head or sensor position).
        frame
            ``"vehicle"`` (vehicle axes), ``"yaw"`` (heading-aligned horizontal axes: x along the heading,
            y left, z up) or ``"world"`` (ENU).

        Returns
        -------
        numpy.ndarray
            Shape (n, 3).
        """
        return _specific_force(self, position_m, frame)

    def to_frame(self) -> pd.DataFrame:
        """Tidy table, one row per sample, units in the column names.

        Columns: ``t_s``, ``x_m``, ``y_m``, ``target_y_m``, ``speed_m_s``, ``steer_rad``, ``roll_rad``,
        ``pitch_rad``, ``yaw_rad`` (world_from_vehicle, Z-Y-X; roll > 0 right side down),
        ``acc_x_m_s2`` … ``acc_z_m_s2`` (specific force at the sensor, vehicle axes x fwd / y left / z up,
        gravity included), ``gyr_x_rad_s`` … ``gyr_z_rad_s`` (vehicle axes), ``yaw_rate_rad_s``,
        ``roll_rate_rad_s``, ``lateral_velocity_m_s``.
        """
        import pandas as pd

        data = {
            "t_s": self.t,
            "x_m": self.x_m,
            "y_m": self.y_m,
            "target_y_m": self.target_y_m,
            "speed_m_s": self.speed_m_s,
            "steer_rad": self.steer_rad,
            "roll_rad": self.roll_rad,
            "pitch_rad": self.pitch_rad,
            "yaw_rad": self.yaw_rad,
        }
        for i, ax in enumerate("xyz"):
            data[f"acc_{ax}_m_s2"] = self.acc[:, i]
        for i, ax in enumerate("xyz"):
            data[f"gyr_{ax}_rad_s"] = self.gyr[:, i]
        data["yaw_rate_rad_s"] = self.yaw_rate_rad_s
        data["roll_rate_rad_s"] = self.roll_rate_rad_s
        data["lateral_velocity_m_s"] = self.lateral_velocity_m_s
        return pd.DataFrame(data)


def _check_positive(name: str, value: float) -> None:
    if not (isinstance(value, int | float | np.floating | np.integer) and math.isfinite(value) and value > 0):
        raise ParameterError(
            describe("invalid value", field=name, expected="a positive finite number", found=repr(value))
        )


class _Dynamics:
    """Right-hand side of the closed-loop model; works on floats and on arrays of samples."""

    def __init__(
        self, vehicle: VehicleParams, driver: PreviewDriver, track: SlalomTrack | None, speed: float
    ):
        p = vehicle
        self.u = speed
        self.m = p.mass_kg
        self.ms = p.sprung_mass_kg
        self.a = p.cg_to_front_axle_m
        self.b = p.cg_to_rear_axle_m
        self.Iz = p.yaw_inertia_kg_m2
        self.h = p.roll_arm_m
        self.Cf = p.cornering_stiffness_front_n_rad
        self.Cr = p.cornering_stiffness_rear_n_rad
        self.Kroll = p.roll_stiffness_n_m_rad - p.sprung_mass_kg * GRAVITY_M_S2 * p.roll_arm_m
        self.Croll = p.roll_damping_n_m_s_rad
        ix = p.roll_inertia_kg_m2 + p.sprung_mass_kg * p.roll_arm_m**2
        mass = np.array([[self.m, 0.0, -self.ms * self.h], [0.0, self.Iz, 0.0], [-self.ms * self.h, 0.0, ix]])
        inv = np.linalg.inv(mass)
        self.i00, self.i02, self.i20, self.i22 = (
            float(inv[0, 0]),
            float(inv[0, 2]),
            float(inv[2, 0]),
            float(inv[2, 2]),
        )
        self.L = speed * driver.preview_s
        self.steer_gain = (
            driver.gain * (p.wheelbase_m + p.understeer_gradient_rad_s2_m * speed**2) * 2.0 / self.L**2
        )
        self.max_steer = driver.max_steer_rad
        self.track = track

    def steer(self, X: FloatArray, Y: FloatArray, psi: FloatArray) -> FloatArray:
        if self.track is None:
            target = np.zeros_like(np.asarray(X, dtype=np.float64))
        else:
            target = self.track.target_y(X + self.L * np.cos(psi))
        e = target - (Y + self.L * np.sin(psi))
        return np.clip(self.steer_gain * e, -self.max_steer, self.max_steer)

    def derivatives(self, state: FloatArray) -> tuple[FloatArray, ...]:
        X, Y, psi, v, r, phi, p = state
        u = self.u
        delta = self.steer(X, Y, psi)
        Ff = -self.Cf * ((v + self.a * r) / u - delta)
        Fr = -self.Cr * ((v - self.b * r) / u)
        q0 = Ff + Fr - self.m * u * r
        q1 = self.a * Ff - self.b * Fr
        q2 = -self.Kroll * phi - self.Croll * p + self.ms * self.h * u * r
        vd = self.i00 * q0 + self.i02 * q2
        rd = q1 / self.Iz
        pd = self.i20 * q0 + self.i22 * q2
        sp, cp = np.sin(psi), np.cos(psi)
        return (u * cp - v * sp, u * sp + v * cp, r, vd, rd, p, pd, delta)

    def __call__(self, _t: float, state: FloatArray) -> list[float]:
        # scalar fast path of derivatives() for the integrator (math instead of numpy on floats)
        X, Y, psi, v, r, phi, p = (float(c) for c in state)
        u = self.u
        sp, cp = math.sin(psi), math.cos(psi)
        target = 0.0 if self.track is None else self.track.target_y_scalar(X + self.L * cp)
        delta = min(max(self.steer_gain * (target - (Y + self.L * sp)), -self.max_steer), self.max_steer)
        Ff = -self.Cf * ((v + self.a * r) / u - delta)
        Fr = -self.Cr * ((v - self.b * r) / u)
        q0 = Ff + Fr - self.m * u * r
        q1 = self.a * Ff - self.b * Fr
        q2 = -self.Kroll * phi - self.Croll * p + self.ms * self.h * u * r
        return [
            u * cp - v * sp,
            u * sp + v * cp,
            r,
            self.i00 * q0 + self.i02 * q2,
            q1 / self.Iz,
            p,
            self.i20 * q0 + self.i22 * q2,
        ]


def simulate_vehicle(
    track: SlalomTrack | None,
    speed_m_s: float,
    duration_s: float,
    *,
    rate_hz: float = 100.0,
    vehicle: VehicleParams = SEDAN,
    driver: PreviewDriver | None = None,
    sensor_position_m: Sequence[float] = (0.0, 0.0, 0.0),
    rtol: float = 1e-7,
) -> VehicleMotion:
    """Simulate the closed-loop vehicle (driver + single-track roll model) at constant speed.

    The vehicle starts at x = 0 on the straight line y = 0, heading along +x, with all lateral states at
    rest. SciPy ``solve_ivp`` (LSODA, dense output) integrates the model; the outputs are sampled at
    ``rate_hz``.

    Parameters
    ----------
    track
        The target path (``None``: drive straight).
    speed_m_s
        Constant forward speed, m/s.
    duration_s
        Simulated time, s.
    rate_hz
        Output sample rate, Hz.
    vehicle
        Vehicle parameters (default :data:`SEDAN`).
    driver
        Preview driver (default 0.5 s preview, gain 1, no dead time).
    sensor_position_m
        IMU position relative to the sprung-mass CG, vehicle axes, m (the outputs ``acc`` are the specific
        force there).
    rtol
        Relative tolerance of the integrator (the absolute tolerance is ``min(1e-9, rtol / 100)``). The
        solution is defined to about ``rtol``: the adaptive steps, and so the last digits, depend on the
        SciPy release; a tight tolerance (the sample session uses 1e-11) makes a regeneration reproduce
        the values to ~1e-9 relative across releases.

    Returns
    -------
    VehicleMotion

    Examples
    --------
    >>> m = simulate_slalom(speed_m_s=30 / 3.6, gap_m=15.0, n_pylons=5, rate_hz=50)
    >>> bool(m.acc[:, 2].mean() > 9.7), m.gyr.shape[1]
    (True, 3)
    """
    _check_positive("speed_m_s", speed_m_s)
    _check_positive("duration_s", duration_s)
    _check_positive("rate_hz", rate_hz)
    sensor = _sensor_position(sensor_position_m)
    drv = PreviewDriver() if driver is None else driver
    dyn = _Dynamics(vehicle, drv, track, float(speed_m_s))
    t, state, nfev = _integrate(dyn, duration_s, rate_hz, rtol=rtol, max_step=max(drv.preview_s, 0.05))
    return _vehicle_motion(
        dyn, t, state, nfev, vehicle=vehicle, driver=drv, sensor=sensor, rtol=rtol, rate_hz=rate_hz
    )


def _vehicle_motion(
    dyn: _Dynamics,
    t: FloatArray,
    state: FloatArray,
    nfev: int,
    *,
    vehicle: VehicleParams,
    driver: PreviewDriver,
    sensor: tuple[float, float, float],
    rtol: float,
    rate_hz: float,
) -> VehicleMotion:
    """The :class:`VehicleMotion` of the model's 7 states at the times ``t`` (acc at ``sensor``)."""
    n = t.size
    X, Y, psi, v, r, phi, p = state
    d = dyn.derivatives(state)
    vd, rd, pd, delta = (np.asarray(d[3]), np.asarray(d[4]), np.asarray(d[6]), np.asarray(d[7]))
    target = np.zeros(n) if dyn.track is None else dyn.track.target_y(X)
    gyr = np.column_stack([p, r * np.sin(phi), r * np.cos(phi)])
    motion = VehicleMotion(
        t=t,
        x_m=X,
        y_m=Y,
        target_y_m=target,
        speed_m_s=np.full(n, dyn.u),
        steer_rad=delta,
        yaw_rad=psi,
        roll_rad=phi,
        pitch_rad=np.zeros(n),
        lateral_velocity_m_s=v,
        yaw_rate_rad_s=r,
        roll_rate_rad_s=p,
        lateral_acceleration_dot_m_s2=vd,
        yaw_acceleration_rad_s2=rd,
        roll_acceleration_rad_s2=pd,
        acc=np.zeros((n, 3)),
        gyr=gyr,
        sensor_position_m=sensor,
        vehicle=vehicle,
        driver=driver,
        track=dyn.track,
        log=(
            f"simulate_vehicle: single-track roll model, LSODA rtol={rtol:g}, {nfev} evaluations, "
            f"{n} samples at {rate_hz:g} Hz, speed {dyn.u:.4g} m/s, preview {driver.preview_s:g} s",
        ),
    )
    object.__setattr__(motion, "acc", _specific_force(motion, sensor, "vehicle"))
    return motion


def _sensor_position(sensor_position_m: Sequence[float]) -> tuple[float, float, float]:
    """The IMU position as 3 finite floats, m."""
    sensor = tuple(float(c) for c in sensor_position_m)
    if len(sensor) != 3 or not all(math.isfinite(c) for c in sensor):
        raise ParameterError(
            describe(
                "invalid sensor position",
                field="sensor_position_m",
                expected="3 finite numbers (m)",
                found=repr(sensor_position_m),
            )
        )
    return sensor[0], sensor[1], sensor[2]


def _integrate(
    dyn: _Dynamics, duration_s: float, rate_hz: float, *, rtol: float, max_step: float
) -> tuple[FloatArray, FloatArray, int]:
    """The sample times ``t`` at ``rate_hz`` over ``duration_s``, the model's 7 states at them from rest
    (LSODA, dense output), and the number of right-hand side evaluations."""
    from scipy.integrate import solve_ivp

    n = math.floor(duration_s * rate_hz + 1e-9) + 1
    t = np.arange(n, dtype=np.float64) / rate_hz
    sol = solve_ivp(
        dyn,
        (0.0, float(t[-1]) if t.size > 1 else float(duration_s)),
        np.zeros(7),
        method="LSODA",
        dense_output=True,
        rtol=rtol,
        atol=min(1e-9, rtol / 100.0),
        max_step=max_step,
    )
    if not sol.success:  # pragma: no cover - the model is well-posed for valid parameters
        raise ParameterError(describe("vehicle simulation failed", found=str(sol.message)))
    return t, np.asarray(sol.sol(t), dtype=np.float64), int(sol.nfev)


def _specific_force(motion: VehicleMotion, position_m: Sequence[float], frame: str) -> FloatArray:
    """Specific force of a body point: rigid-body kinematics in the yaw frame, then rotated."""
    from scipy.spatial.transform import Rotation

    if frame not in ("vehicle", "yaw", "world"):
        raise ParameterError(
            describe(
                "unknown frame", field="frame", expected="'vehicle', 'yaw' or 'world'", found=repr(frame)
            )
        )
    pos = np.asarray(position_m, dtype=np.float64)
    if pos.shape != (3,) or not np.all(np.isfinite(pos)):
        raise ParameterError(
            describe(
                "invalid position",
                field="position_m",
                expected="3 finite numbers (m)",
                found=repr(position_m),
            )
        )
    n = motion.n_samples
    u = motion.speed_m_s
    v, r, p = motion.lateral_velocity_m_s, motion.yaw_rate_rad_s, motion.roll_rate_rad_s
    vd, rd, pd = (
        motion.lateral_acceleration_dot_m_s2,
        motion.yaw_acceleration_rad_s2,
        motion.roll_acceleration_rad_s2,
    )
    yaw_from_vehicle = Rotation.from_euler("x", motion.roll_rad[:, None])
    # position of the point relative to O (on the roll axis below the sprung CG), yaw-frame axes
    d_body = pos + np.array([0.0, 0.0, motion.vehicle.roll_arm_m])
    d = yaw_from_vehicle.apply(np.tile(d_body, (n, 1)))
    zeros = np.zeros(n)
    Om = np.column_stack([zeros, zeros, r])  # yaw-frame angular velocity
    Omd = np.column_stack([zeros, zeros, rd])
    w = np.column_stack([p, zeros, zeros])  # body roll relative to the yaw frame
    wd = np.column_stack([pd, zeros, zeros])
    a_o = np.column_stack([-v * r, vd + u * r, zeros])  # constant u
    wxd = np.cross(w, d)
    acc = (
        a_o
        + np.cross(Omd, d)
        + np.cross(Om, np.cross(Om, d))
        + 2.0 * np.cross(Om, wxd)
        + np.cross(wd, d)
        + np.cross(w, wxd)
    )
    f_yaw = acc + np.array([0.0, 0.0, GRAVITY_M_S2])
    if frame == "yaw":
        return f_yaw
    if frame == "world":
        return np.asarray(Rotation.from_euler("z", motion.yaw_rad[:, None]).apply(f_yaw), dtype=np.float64)
    return np.asarray(yaw_from_vehicle.inv().apply(f_yaw), dtype=np.float64)


def simulate_slalom(
    speed_m_s: float = 30 / 3.6,
    gap_m: float = 15.0,
    *,
    n_pylons: int | None = None,
    duration_s: float | None = None,
    amplitude_m: float | None = None,
    lead_in_m: float | None = None,
    lead_out_s: float = 2.0,
    first_side: int = 1,
    rate_hz: float = 100.0,
    vehicle: VehicleParams = SEDAN,
    driver: PreviewDriver | None = None,
    sensor_position_m: Sequence[float] = (0.0, 0.0, 0.0),
    rtol: float = 1e-7,
) -> VehicleMotion:
    """Drive a pylon slalom: :func:`make_slalom_track` then :func:`simulate_vehicle`.

    Parameters
    ----------
    speed_m_s
        Constant speed, m/s (default 30 km/h).
    gap_m
        Pylon gap, m (default 15 m: the paper's simulation study).
    n_pylons
        Number of pylons; the simulation then lasts until ``lead_out_s`` after the exit ramp.
    duration_s
        Alternatively: total simulated time, s, with the slalom filling it (the paper's 30 min).
        Default when neither is given: 5 pylons.
    amplitude_m
        Lateral amplitude of the target path, m (default :func:`slalom_amplitude_m`).
    lead_in_m
        Straight road before the slalom, m (default one gap).
    lead_out_s
        Straight driving after the exit ramp, s (with ``duration_s``: kept free at the end).
    first_side
        +1: pass the first pylon on its left; −1: on its right.
    rate_hz, vehicle, driver, sensor_position_m, rtol
        As :func:`simulate_vehicle`.

    Returns
    -------
    VehicleMotion
    """
    track, total = _slalom_track(
        speed_m_s, gap_m, n_pylons, duration_s, amplitude_m, lead_in_m, lead_out_s, first_side
    )
    return simulate_vehicle(
        track,
        speed_m_s,
        total,
        rate_hz=rate_hz,
        vehicle=vehicle,
        driver=driver,
        sensor_position_m=sensor_position_m,
        rtol=rtol,
    )


def _slalom_track(
    speed_m_s: float,
    gap_m: float,
    n_pylons: int | None,
    duration_s: float | None,
    amplitude_m: float | None,
    lead_in_m: float | None,
    lead_out_s: float,
    first_side: int,
) -> tuple[SlalomTrack, float]:
    """The track of :func:`simulate_slalom` (default 5 pylons) and the time to simulate, s."""
    if n_pylons is None and duration_s is None:
        n_pylons = 5
    track = make_slalom_track(
        speed_m_s,
        gap_m,
        n_pylons=n_pylons,
        duration_s=duration_s,
        amplitude_m=amplitude_m,
        lead_in_m=lead_in_m,
        lead_out_m=0.0 if duration_s is None else lead_out_s * speed_m_s,
        first_side=first_side,
    )
    total = duration_s if duration_s is not None else track.end_x_m / speed_m_s + lead_out_s
    return track, total
