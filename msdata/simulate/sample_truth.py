"""The sample session's ground truth: the noise-free signals of each drive and role
(:class:`TruthSignals`) and the true metrics computed from them under the analysis' definitions
(:func:`truth_run_metrics`, :func:`truth_drive_metrics`), (what each truth.json entry means is
:data:`msdata.simulate.sample_manifest.TRUTH_CONVENTIONS`)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from msdata.simulate.head import HeadBehaviour
from msdata.simulate.sample_motion import G_LOCAL_M_S2, TRUTH_RATE_HZ, FloatArray, TrueDrive, TrueHead

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation


__all__ = [
    "TRUTH_PARAMS",
    "TRUTH_REST_S",
    "TruthSignals",
    "truth_drive_metrics",
    "truth_inputs",
    "truth_metrics",
    "truth_run_metrics",
    "truth_signals",
]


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


def truth_signals(
    dr: TrueDrive, head: TrueHead, *, vehicle_offset_s: float, vehicle_scale: float
) -> TruthSignals:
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


def truth_metrics(
    dr: TrueDrive,
    heads: Mapping[str, TrueHead],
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
