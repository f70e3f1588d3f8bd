"""Head motion in the vehicle: the paper's four head conditions, a head-roll amplitude, and the
head-frame inputs (ω, f) of the SVC model.

Conventions (as :mod:`msdata.simulate.vehicle`): world ENU, head axes x forward, y left, z up; the head
roll φ_h is measured from the earth vertical, > 0 right side down. The head's orientation is
``world_from_head = Rz(ψ_v)·Rx(φ_h)``: the head yaws with the vehicle (heading ψ_v), does not pitch, and
rolls by φ_h. Its angular velocity in head axes is then (Z-Y-X kinematics with zero pitch)::

    ω_h = T [φ̇_h, 0, ψ̇_v]ᵀ = [φ̇_h,  ψ̇_v sin φ_h,  ψ̇_v cos φ_h]ᵀ

and the specific force in head axes is the vehicle's gravito-inertial acceleration seen from the head,
``f_h = R_head_from_world · f_world`` (paper Section 3: the GIA of the vehicle motion expressed in the
head-fixed frame).

The paper's conditions (Wada, Fujisawa & Doi 2018, Section 3.1), with vehicle roll rate ω_v^x and yaw
rate ω_v^z (vehicle axes):

============  ==========================  ===============================
condition     head roll φ_h               ω_h (paper)
============  ==========================  ===============================
compliant     φ_v (head fixed to the car)  [ω_v^x, 0, ω_v^z]
vertical      0                           [0, 0, ω_v^z]
resistant     −φ_v (twice the car's roll   [−ω_v^x, 0, ω_v^z]
              relative to the car)
gia           −atan(a_y / g): head z along T [−φ̇_h^c, 0, ψ̇_v] (φ_h^c > 0
              the GIA, toward the centre   centripetal, i.e. φ_h^c = −φ_h)
============  ==========================  ===============================

``omega_convention="kinematic"`` (default) gives ω_h exactly consistent with the head orientation (the
formula above; it has a small y component ψ̇ sin φ_h); ``"paper"`` uses the table's formulas literally
(y component 0). The two differ by less than |ψ̇ sin φ_h| (≈ 0.01 rad/s in the slalom).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.errors import ParameterError, describe
from msdata.simulate.vehicle import VehicleMotion

if TYPE_CHECKING:
    import pandas as pd
    from scipy.spatial.transform import Rotation

__all__ = [
    "HEAD_CONDITIONS",
    "ROLES",
    "HeadBehaviour",
    "HeadMotion",
    "draw_head_behaviour",
    "gia_amplitude_deg",
    "gia_roll_rad",
    "head_roll_for_amplitude",
    "noise_burn_in",
    "simulate_behaviour_roll",
    "simulate_head_amplitude",
    "simulate_head_condition",
    "simulate_head_roll",
    "smooth_noise",
]

FloatArray = NDArray[np.float64]

HEAD_CONDITIONS = ("compliant", "vertical", "resistant", "gia")
"""The paper's four head conditions, in the order of its Fig. 5."""

OmegaConvention = Literal["kinematic", "paper"]

ROLES = ("driver", "passenger")


@dataclass(frozen=True, eq=False)
class HeadMotion:
    """Head motion of one condition: orientation, angular velocity and specific force in head axes.

    Attributes
    ----------
    t
        Sample times, shape (n,), s (those of the vehicle motion).
    roll_rad
        Head roll φ_h from the earth vertical, shape (n,), rad (> 0 right side down).
    yaw_rad
        Head yaw (= vehicle heading ψ_v), shape (n,), rad.
    omega
        Angular velocity of the head, shape (n, 3), rad/s, head axes (x fwd, y left, z up).
    f
        Specific force (GIA, gravity included) at the head, shape (n, 3), m/s², head axes.
    vehicle_roll_rad
        Vehicle roll φ_v, shape (n,), rad (for the roll relative to the vehicle).
    label
        Condition name or ``"amplitude=<deg>"``.
    omega_convention
        ``"kinematic"`` or ``"paper"`` (see the module docstring).
    """

    t: FloatArray
    roll_rad: FloatArray
    yaw_rad: FloatArray
    omega: FloatArray
    f: FloatArray
    vehicle_roll_rad: FloatArray
    label: str
    omega_convention: str = "kinematic"

    @property
    def world_from_head(self) -> Rotation:
        """Head orientation, SciPy ``Rotation`` (n samples), world (ENU) from head axes: Rz(ψ)·Rx(φ_h)."""
        from scipy.spatial.transform import Rotation

        n = self.t.size
        return Rotation.from_euler("ZYX", np.column_stack([self.yaw_rad, np.zeros(n), self.roll_rad]))

    @property
    def quat(self) -> FloatArray:
        """``world_from_head`` as quaternions, shape (n, 4), scalar-last (x, y, z, w)."""
        return np.asarray(self.world_from_head.as_quat(), dtype=np.float64)

    @property
    def roll_relative_rad(self) -> FloatArray:
        """Head roll relative to the vehicle, φ_h − φ_v, rad (exact here: both rotations share the yaw)."""
        return self.roll_rad - self.vehicle_roll_rad

    def to_frame(self) -> pd.DataFrame:
        """Tidy table: ``t_s``, ``head_roll_rad`` (earth vertical, > 0 right side down),
        ``head_roll_rel_vehicle_rad``, ``head_yaw_rad``, ``omega_{x,y,z}_rad_s`` and ``f_{x,y,z}_m_s2``
        (head axes x fwd / y left / z up, gravity included), ``condition``."""
        import pandas as pd

        data: dict[str, object] = {
            "t_s": self.t,
            "head_roll_rad": self.roll_rad,
            "head_roll_rel_vehicle_rad": self.roll_relative_rad,
            "head_yaw_rad": self.yaw_rad,
        }
        for i, ax in enumerate("xyz"):
            data[f"omega_{ax}_rad_s"] = self.omega[:, i]
        for i, ax in enumerate("xyz"):
            data[f"f_{ax}_m_s2"] = self.f[:, i]
        data["condition"] = self.label
        return pd.DataFrame(data)


def gia_amplitude_deg(motion: VehicleMotion, position_m: Sequence[float] = (0.0, 0.0, 0.0)) -> float:
    """Amplitude Φ of the GIA head roll over the steady slalom, degrees (the paper: "almost 20 deg")."""
    gia = gia_roll_rad(motion, position_m)
    return float(np.degrees(np.max(np.abs(gia[motion.steady_mask]))))


def gia_roll_rad(motion: VehicleMotion, position_m: Sequence[float] = (0.0, 0.0, 0.0)) -> FloatArray:
    """Head roll that aligns the head z axis with the gravito-inertial acceleration, rad.

    φ_h = −atan2(f_y, f_z) with f the vehicle's specific force at ``position_m`` in heading-aligned
    horizontal axes (so f_y is the lateral acceleration a_y and f_z ≈ g): the paper's
    φ = π/2 − atan(g/a) = atan(a/g) toward the curve centre, i.e. φ_h < 0 (left side down) when a_y > 0.

    Parameters
    ----------
    motion
        Vehicle motion.
    position_m
        Point of the vehicle whose acceleration is used, relative to the sprung-mass CG, vehicle axes, m.

    Returns
    -------
    numpy.ndarray
        Shape (n,), rad.
    """
    f_yaw = motion.specific_force_at(position_m, frame="yaw")
    return np.asarray(-np.arctan2(f_yaw[:, 1], f_yaw[:, 2]), dtype=np.float64)


def simulate_head_roll(
    motion: VehicleMotion,
    roll_rad: ArrayLike,
    *,
    roll_rate_rad_s: ArrayLike | None = None,
    position_m: Sequence[float] = (0.0, 0.0, 0.0),
    label: str = "custom",
) -> HeadMotion:
    """Head motion for a given head-roll time course (head yawing with the vehicle, no pitch).

    Parameters
    ----------
    motion
        Vehicle motion.
    roll_rad
        Head roll φ_h from the earth vertical, shape (n,), rad (> 0 right side down).
    roll_rate_rad_s
        dφ_h/dt, shape (n,), rad/s; default: ``numpy.gradient`` of ``roll_rad`` (second-order central
        differences).
    position_m
        Point of the vehicle whose specific force the head feels, relative to the sprung-mass CG, vehicle
        axes, m (default the CG, as in the paper).
    label
        Name stored in the result.

    Returns
    -------
    HeadMotion
        ω_h = [φ̇_h, ψ̇ sin φ_h, ψ̇ cos φ_h] and f_h = R_head_from_world · f_world.
    """
    from scipy.spatial.transform import Rotation

    n = motion.n_samples
    roll = _as_series("roll_rad", roll_rad, n)
    rate = (
        np.gradient(roll, motion.t)
        if roll_rate_rad_s is None
        else _as_series("roll_rate_rad_s", roll_rate_rad_s, n)
    )
    psi_dot = motion.yaw_rate_rad_s
    omega = np.column_stack([rate, psi_dot * np.sin(roll), psi_dot * np.cos(roll)])
    f_yaw = motion.specific_force_at(position_m, frame="yaw")
    # world_from_head = Rz(ψ)·Rx(φ_h), world_from_yaw = Rz(ψ): f_head = Rx(φ_h)ᵀ f_yaw
    f_head = Rotation.from_euler("x", roll[:, None]).inv().apply(f_yaw)
    return HeadMotion(
        t=motion.t,
        roll_rad=roll,
        yaw_rad=np.asarray(motion.yaw_rad, dtype=np.float64),
        omega=np.asarray(omega, dtype=np.float64),
        f=np.asarray(f_head, dtype=np.float64),
        vehicle_roll_rad=np.asarray(motion.roll_rad, dtype=np.float64),
        label=label,
    )


def simulate_head_condition(
    motion: VehicleMotion,
    condition: str,
    *,
    omega_convention: OmegaConvention = "kinematic",
    position_m: Sequence[float] = (0.0, 0.0, 0.0),
) -> HeadMotion:
    """Head motion of one of the paper's conditions (``compliant``, ``vertical``, ``resistant``, ``gia``).

    Parameters
    ----------
    motion
        Vehicle motion.
    condition
        One of :data:`HEAD_CONDITIONS`.
    omega_convention
        ``"kinematic"`` (ω consistent with the head orientation) or ``"paper"`` (the paper's formulas
        literally: compliant [ω_v^x, 0, ω_v^z], vertical [0, 0, ω_v^z], resistant [−ω_v^x, 0, ω_v^z];
        the GIA condition is the same in both).
    position_m
        Point of the vehicle whose specific force the head feels (relative to the sprung-mass CG,
        vehicle axes, m).

    Returns
    -------
    HeadMotion

    Examples
    --------
    >>> from msdata.simulate import simulate_slalom
    >>> m = simulate_slalom(n_pylons=3, rate_hz=50)
    >>> h = simulate_head_condition(m, "compliant")
    >>> bool(np.allclose(h.omega, m.gyr))
    True
    """
    _check_head_condition(condition, omega_convention)
    phi_v, p_v = motion.roll_rad, motion.roll_rate_rad_s
    if condition == "compliant":
        head = simulate_head_roll(motion, phi_v, roll_rate_rad_s=p_v, position_m=position_m, label=condition)
    elif condition == "vertical":
        zeros = np.zeros(motion.n_samples)
        head = simulate_head_roll(
            motion, zeros, roll_rate_rad_s=zeros, position_m=position_m, label=condition
        )
    elif condition == "resistant":
        head = simulate_head_roll(
            motion, -phi_v, roll_rate_rad_s=-p_v, position_m=position_m, label=condition
        )
    else:
        head = simulate_head_roll(
            motion, gia_roll_rad(motion, position_m), position_m=position_m, label=condition
        )
        return HeadMotion(**{**head.__dict__, "omega_convention": omega_convention})
    if omega_convention == "paper":
        return _with_paper_omega(motion, head, condition)
    return head


def _check_head_condition(condition: str, omega_convention: str) -> None:
    """Raise :class:`ParameterError` for a condition or an ω convention simulate_head_condition lacks."""
    if condition not in HEAD_CONDITIONS:
        raise ParameterError(
            describe(
                "unknown head condition",
                field="condition",
                expected=" / ".join(HEAD_CONDITIONS),
                found=repr(condition),
            )
        )
    if omega_convention not in ("kinematic", "paper"):
        raise ParameterError(
            describe(
                "unknown omega convention",
                field="omega_convention",
                expected="'kinematic' or 'paper'",
                found=repr(omega_convention),
            )
        )


def _with_paper_omega(motion: VehicleMotion, head: HeadMotion, condition: str) -> HeadMotion:
    """``head`` with the paper's literal ω: [±ω_v^x or 0, 0, ω_v^z] by condition (not the GIA one)."""
    wv = motion.gyr
    sign = {"compliant": 1.0, "vertical": 0.0, "resistant": -1.0}[condition]
    omega = np.column_stack([sign * wv[:, 0], np.zeros(motion.n_samples), wv[:, 2]])
    return HeadMotion(**{**head.__dict__, "omega": omega, "omega_convention": "paper"})


def head_roll_for_amplitude(
    motion: VehicleMotion,
    amplitude_deg: float,
    *,
    position_m: Sequence[float] = (0.0, 0.0, 0.0),
) -> FloatArray:
    """Head roll with a given peak amplitude, positive toward the curve centre (the paper's Fig. 6), rad.

    The time course is that of the GIA condition scaled to the amplitude:
    ``φ_h(t) = (A / Φ) · φ_gia(t)`` with φ_gia = :func:`gia_roll_rad` and Φ = max |φ_gia| over the steady
    slalom (:attr:`~msdata.simulate.VehicleMotion.steady_mask`; the exit ramp may overshoot it). So
    A = Φ (≈ 20° in the paper) is the GIA condition, A = 0 the vertical one, and A = ∓max|φ_v| (≈ ∓2°)
    approximate the compliant and resistant conditions (they differ only by the small lag of body roll
    behind a_y).

    Parameters
    ----------
    motion
        Vehicle motion.
    amplitude_deg
        Peak head roll, degrees; > 0 centripetal (toward the centre of the curve), < 0 centrifugal.
    position_m
        As :func:`gia_roll_rad`.

    Returns
    -------
    numpy.ndarray
        φ_h, shape (n,), rad (> 0 right side down).
    """
    if not math.isfinite(amplitude_deg):
        raise ParameterError(
            describe(
                "invalid amplitude",
                field="amplitude_deg",
                expected="a finite number of degrees",
                found=repr(amplitude_deg),
            )
        )
    gia = gia_roll_rad(motion, position_m)
    peak = float(np.max(np.abs(gia[motion.steady_mask])))
    if peak == 0.0:
        return np.zeros_like(gia)
    return np.asarray(math.radians(amplitude_deg) / peak * gia, dtype=np.float64)


def simulate_head_amplitude(
    motion: VehicleMotion,
    amplitude_deg: float,
    *,
    position_m: Sequence[float] = (0.0, 0.0, 0.0),
) -> HeadMotion:
    """Head motion with head-roll amplitude ``amplitude_deg`` (> 0 centripetal), see
    :func:`head_roll_for_amplitude`; ω_h = T [φ̇_h, 0, ψ̇_v] (the paper's eq. for the GIA condition)."""
    roll = head_roll_for_amplitude(motion, amplitude_deg, position_m=position_m)
    return simulate_head_roll(motion, roll, position_m=position_m, label=f"amplitude={amplitude_deg:g}")


def _as_series(name: str, a: ArrayLike, n: int) -> FloatArray:
    arr = np.asarray(a, dtype=np.float64)
    if arr.shape != (n,):
        raise ParameterError(
            describe(
                "wrong shape",
                field=name,
                expected=f"({n},) to match the vehicle motion",
                found=str(arr.shape),
            )
        )
    if not np.all(np.isfinite(arr)):
        raise ParameterError(
            describe(
                "non-finite values",
                field=name,
                expected="finite radians",
                found=f"{int(np.sum(~np.isfinite(arr)))} NaN/inf",
            )
        )
    return arr


# ============================================================================ individual behaviour


@dataclass(frozen=True)
class HeadBehaviour:
    """Individual head-roll behaviour of one participant in one role (the paper's Section 4 findings).

    Drivers tilt the head toward the curve centre: the earth-referenced head roll follows the lateral
    acceleration with a negative sign, an individual gain and lag::

        φ_h(t) = φ_0 − k · a_y(t − τ) + n(t)                          (driver)

    Passengers move passively with the car and with a lagged, individually signed response of the head
    relative to the car (positive k: pushed outward like a pendulum; negative k: bracing toward the
    centre), and with larger random movements::

        φ_h(t) = φ_v(t) + φ_0 + k · a_y(t − τ) + n(t)                 (passenger)

    a_y is the vehicle's lateral acceleration (m/s², > 0 left), φ_v the vehicle roll, n(t) smooth
    random head roll (:func:`smooth_noise`). Angles: roll > 0 right side down.

    Attributes
    ----------
    role
        ``"driver"`` or ``"passenger"``.
    gain_deg_per_m_s2
        k, degrees of head roll per m/s² of lateral acceleration (sign as in the formulas above).
    lag_s
        τ, s (> 0: the head follows the vehicle; < 0: anticipation).
    noise_deg
        Standard deviation of n(t), degrees (a stationary process, :func:`smooth_noise`).
    noise_cutoff_hz
        Bandwidth of n(t), Hz.
    offset_deg
        φ_0, a habitual constant head tilt, degrees.
    run_gain_sd
        Run-to-run variation of k: relative SD for drivers, absolute SD (deg per m/s²) for passengers.
    """

    role: str
    gain_deg_per_m_s2: float
    lag_s: float
    noise_deg: float
    noise_cutoff_hz: float
    offset_deg: float
    run_gain_sd: float

    def __post_init__(self) -> None:
        if self.role not in ROLES:
            raise ParameterError(
                describe(
                    "unknown role", field="role", expected="'driver' or 'passenger'", found=repr(self.role)
                )
            )
        for name in ("noise_deg", "run_gain_sd"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(
                    describe("invalid behaviour parameter", field=name, expected="≥ 0", found=repr(v))
                )
        if not (math.isfinite(self.noise_cutoff_hz) and self.noise_cutoff_hz > 0):
            raise ParameterError(
                describe(
                    "invalid behaviour parameter",
                    field="noise_cutoff_hz",
                    expected="> 0 Hz",
                    found=repr(self.noise_cutoff_hz),
                )
            )

    def to_dict(self) -> dict[str, float | str]:
        """Plain-JSON representation (units in the keys)."""
        return {
            "role": self.role,
            "gain_deg_per_m_s2": self.gain_deg_per_m_s2,
            "lag_s": self.lag_s,
            "noise_deg": self.noise_deg,
            "noise_cutoff_hz": self.noise_cutoff_hz,
            "offset_deg": self.offset_deg,
            "run_gain_sd": self.run_gain_sd,
        }


def draw_head_behaviour(role: str, rng: np.random.Generator) -> HeadBehaviour:
    """Draw one participant's behaviour in a role (seeded by ``rng``).

    Drivers: k ~ U(0.5, 1.4) °/(m/s²) toward the centre (so a driver's head rolls 1–4° in the mild and
    2–7° in the hard slalom, less than the ≈ 20° of the GIA condition, as the paper observes), τ ~
    U(−0.1, 0.3) s, noise 0.4–0.9°, φ_0 ~ N(0, 1°), run-to-run SD of k 10 %.
    Passengers: k ~ N(−0.4, 0.5) °/(m/s²) relative to the car (on average the neck partly holds the
    head against the car's outward roll of ≈ 0.55 °/(m/s²), late; some let it swing out, some brace
    inward), τ ~ U(0.15, 0.6) s, noise 1.0–2.0°, φ_0 ~ N(0, 1.5°), run-to-run SD of k 0.25 °/(m/s²).
    Together: strongly negative correlation of head roll with a_y for drivers (≈ −0.8), low positive on
    average with a large spread and some negative values for passengers (≈ +0.3 ± 0.4 in the sample
    session), similar RMS head roll (the paper's Figs. 10–11).

    >>> b = draw_head_behaviour("driver", np.random.default_rng(1))
    >>> b.role, 0.5 <= b.gain_deg_per_m_s2 <= 1.4
    ('driver', True)
    """
    if role == "driver":
        return HeadBehaviour(
            role="driver",
            gain_deg_per_m_s2=float(rng.uniform(0.5, 1.4)),
            lag_s=float(rng.uniform(-0.1, 0.3)),
            noise_deg=float(rng.uniform(0.4, 0.9)),
            noise_cutoff_hz=0.5,
            offset_deg=float(rng.normal(0.0, 1.0)),
            run_gain_sd=0.1,
        )
    if role == "passenger":
        return HeadBehaviour(
            role="passenger",
            gain_deg_per_m_s2=float(rng.normal(-0.4, 0.5)),
            lag_s=float(rng.uniform(0.15, 0.6)),
            noise_deg=float(rng.uniform(1.0, 2.0)),
            noise_cutoff_hz=0.3,
            offset_deg=float(rng.normal(0.0, 1.5)),
            run_gain_sd=0.25,
        )
    raise ParameterError(
        describe("unknown role", field="role", expected="'driver' or 'passenger'", found=repr(role))
    )


def smooth_noise(
    n: int, rate_hz: float, rms: float, cutoff_hz: float, rng: np.random.Generator
) -> FloatArray:
    """Stationary smooth Gaussian noise of standard deviation ``rms`` (same units), shape (n,): white noise
    through a 2nd-order Butterworth low-pass run forward and backward (zero phase).

    The process is stationary from the first sample to the last: the white noise is drawn with a burn-in
    of :func:`noise_burn_in` samples on either side, long enough for the filter's start transient
    (forward pass) and end transient (backward pass) to decay below 1e-12 of the signal, and the burn-in
    is discarded. It is scaled by the filter's exact noise gain, so ``rms`` is the standard deviation of
    every sample (a record's own RMS scatters about it by its finite length; scaling each record to its
    own RMS would make the edges, which share less of the record's slow variation, wider than the rest).

    >>> x = smooth_noise(200_000, 100.0, 2.0, 0.5, np.random.default_rng(0))
    >>> bool(abs(float(np.sqrt(np.mean(x**2))) - 2.0) < 0.1)
    True
    """
    from scipy.signal import sosfilt

    if n == 0 or rms == 0.0:
        return np.zeros(n)
    wn = cutoff_hz / (rate_hz / 2)
    if wn >= 1.0:  # no band limit below Nyquist: white noise
        return np.asarray(rms * rng.standard_normal(n), dtype=np.float64)
    sos, burn, gain = _noise_filter(min(wn, 0.99))
    x = rng.standard_normal(n + 2 * burn)
    y = sosfilt(sos, sosfilt(sos, x)[::-1])[::-1]  # forward, then backward, both from a zero state
    return np.asarray(y[burn : burn + n] * (rms / gain), dtype=np.float64)


@lru_cache(maxsize=64)
def _noise_filter(wn: float) -> tuple[FloatArray, int, float]:
    """The low-pass of :func:`smooth_noise` at normalised cutoff ``wn``, its burn-in and the standard
    deviation of unit white noise filtered forward and backward: √Σ r_h[k]² with r_h the autocorrelation
    of the impulse response h (Parseval: the mean of |H|⁴ over the FFT bins, exact for nfft ≥ 2·len(h))."""
    from scipy.signal import butter, sosfilt

    sos = np.asarray(butter(2, wn, output="sos"), dtype=np.float64)
    burn = noise_burn_in(sos)
    impulse = np.zeros(burn + 1)
    impulse[0] = 1.0
    h = sosfilt(sos, impulse)
    nfft = 1 << (2 * h.size).bit_length()
    power = np.abs(np.fft.fft(h, nfft)) ** 2
    return sos, burn, math.sqrt(float(np.mean(power**2)))


def noise_burn_in(sos: ArrayLike, tol: float = 1e-12) -> int:
    """Samples after which the free response of a stable filter (SciPy ``sos``) has decayed below ``tol``:
    ⌈1.5 · log(tol) / log(ρ)⌉ with ρ the largest pole radius (the margin covers the amplitude of the free
    response, which can start well above the signal's for poles close to 1), at least 10.

    >>> from scipy.signal import butter
    >>> noise_burn_in(butter(2, 0.3 / 100.0, output="sos"))
    6220
    """
    from scipy.signal import sos2zpk

    _, p, _ = sos2zpk(np.asarray(sos, dtype=np.float64))
    rho = float(np.max(np.abs(p))) if p.size else 0.0
    if rho <= 0.0:
        return 10
    if rho >= 1.0:
        raise ParameterError(
            describe(
                "unstable filter", field="sos", expected="poles inside the unit circle", found=f"|p| = {rho}"
            )
        )
    return max(10, math.ceil(1.5 * math.log(tol) / math.log(rho)))


def simulate_behaviour_roll(
    t: ArrayLike,
    lat_acc_m_s2: ArrayLike,
    vehicle_roll_rad: ArrayLike,
    behaviour: HeadBehaviour,
    rng: np.random.Generator,
    *,
    gain_deg_per_m_s2: float | ArrayLike | None = None,
) -> FloatArray:
    """Earth-referenced head roll φ_h (rad, > 0 right side down) of a participant, see :class:`HeadBehaviour`.

    Parameters
    ----------
    t
        Uniform sample times, shape (n,), s.
    lat_acc_m_s2
        Vehicle lateral acceleration a_y, shape (n,), m/s² (> 0 left).
    vehicle_roll_rad
        Vehicle roll φ_v, shape (n,), rad.
    behaviour
        The participant's behaviour in this role.
    rng
        Random generator for the noise.
    gain_deg_per_m_s2
        The gain of this run, or one per sample, shape (n,) (default ``behaviour.gain_deg_per_m_s2``).

    Returns
    -------
    numpy.ndarray
        Shape (n,), rad.
    """
    ta = np.asarray(t, dtype=np.float64)
    n = ta.size
    ay = _as_series("lat_acc_m_s2", lat_acc_m_s2, n)
    phi_v = _as_series("vehicle_roll_rad", vehicle_roll_rad, n)
    if gain_deg_per_m_s2 is None:
        k: float | FloatArray = behaviour.gain_deg_per_m_s2
    elif np.ndim(gain_deg_per_m_s2) == 0:
        k = float(gain_deg_per_m_s2)  # type: ignore[arg-type]
    else:
        k = _as_series("gain_deg_per_m_s2", gain_deg_per_m_s2, n)
    rate = 1.0 / float(np.median(np.diff(ta))) if n > 1 else 1.0
    delayed = np.interp(ta - behaviour.lag_s, ta, ay, left=float(ay[0]), right=float(ay[-1]))
    noise = smooth_noise(n, rate, behaviour.noise_deg, behaviour.noise_cutoff_hz, rng)
    deg = behaviour.offset_deg + noise
    if behaviour.role == "driver":
        return np.asarray(np.radians(deg - k * delayed), dtype=np.float64)
    return np.asarray(phi_v + np.radians(deg + k * delayed), dtype=np.float64)
