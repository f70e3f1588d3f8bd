"""The paper's simulation study (Wada, Fujisawa & Doi 2018, Section 3): Fig. 5 and Fig. 6.

A sedan drives a pylon slalom (default 30 km/h, 15 m gap) for ``slalom_s`` (30 min), then stops for
``stop_s`` (20 min: the head inputs are at rest, ω = 0 and f = (0, 0, g)). The head moves according to
one of the four conditions (Fig. 5) or with a head-roll amplitude from −30° to +50° (Fig. 6; > 0
centripetal). The 6-DOF SVC model (:func:`msdata.svc.simulate`) gives the MSI time course; the tables
report its peak and when it occurs.

All tables are tidy DataFrames with units in the column names. Head roll signs: amplitude > 0 means the
head rolls toward the curve centre (φ_h < 0 when a_y > 0).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from msdata.errors import ParameterError, describe
from msdata.schema import RMS_LAT_ACC_M_S2
from msdata.simulate.head import (
    HEAD_CONDITIONS,
    HeadMotion,
    gia_amplitude_deg,
    simulate_head_amplitude,
    simulate_head_condition,
)
from msdata.simulate.vehicle import (
    GRAVITY_M_S2,
    SEDAN,
    PreviewDriver,
    VehicleMotion,
    VehicleParams,
    simulate_slalom,
)

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "DEFAULT_AMPLITUDES_DEG",
    "MISC_OUTPUT",
    "MSI_OUTPUT",
    "Fig5Result",
    "StudyOutput",
    "find_min_amplitude",
    "simulate_fig5",
    "simulate_fig6",
    "simulate_study_vehicle",
    "study_output",
    "sweep_output",
]

FloatArray = NDArray[np.float64]

DEFAULT_AMPLITUDES_DEG: tuple[float, ...] = tuple(float(a) for a in range(-30, 51, 5))
"""Head-roll amplitudes of the Fig. 6 sweep, degrees (> 0 centripetal): −30, −25, …, +50."""

PAPER_SPEED_M_S = 30 / 3.6
PAPER_GAP_M = 15.0
PAPER_SLALOM_S = 1800.0
PAPER_STOP_S = 1200.0


class StudyOutput(NamedTuple):
    """What the study's model output is, and the names of its columns (their one owner): the MSI in %
    (MSI sets, the paper's quantity) or the MISC rating on the 0–10 misery scale (MISC sets)."""

    quantity: Literal["msi", "misc"]
    series: str
    peak: str
    end_slalom: str
    end: str
    name: str
    unit: str

    @property
    def axis_label(self) -> str:
        """``"MSI [%]"`` / ``"MISC [0–10]"``."""
        return f"{self.name} [{self.unit}]"


MSI_OUTPUT = StudyOutput("msi", "msi_pct", "msi_peak_pct", "msi_end_slalom_pct", "msi_end_pct", "MSI", "%")
"""Columns of an MSI set's study tables (MSI in %)."""
MISC_OUTPUT = StudyOutput("misc", "misc", "misc_peak", "misc_end_slalom", "misc_end", "MISC", "0–10")
"""Columns of a MISC set's study tables (the MISC rating, 0 = no symptoms … 10 = vomiting)."""


def study_output(params: str | object) -> StudyOutput:
    """The output of parameter set ``params`` (a name, a set or a mapping: :func:`msdata.svc.get_params`)."""
    from msdata.svc import get_params

    return MISC_OUTPUT if get_params(params).quantity == "misc" else MSI_OUTPUT  # type: ignore[arg-type]


class Fig5Result(NamedTuple):
    """Result of :func:`simulate_fig5`.

    Attributes
    ----------
    time_course
        One row per condition × output time: ``condition``, ``t_s``, ``msi_pct``, ``phase``
        (``"slalom"`` or ``"stopped"``).
    summary
        One row per condition: ``condition``, ``msi_peak_pct``, ``peak_time_s``, ``msi_end_slalom_pct``
        (MSI when the motion stops), ``msi_end_pct``, ``head_roll_amplitude_deg`` (largest |φ_h| from the
        earth vertical over the steady slalom), ``rms_lat_acc_m_s2`` (vehicle a_y at the sensor, vehicle
        axes, steady slalom). Computed from the full model output, not from the thinned time course.
        For a MISC set the output columns are :data:`MISC_OUTPUT`'s (``misc``, ``misc_peak``, ...).
    output
        Which output the tables hold (:class:`StudyOutput`).
    """

    time_course: pd.DataFrame
    summary: pd.DataFrame
    output: StudyOutput = MSI_OUTPUT


@functools.lru_cache(maxsize=2)
def _cached_vehicle(
    *,
    speed_m_s: float,
    gap_m: float,
    slalom_s: float,
    amplitude_m: float | None,
    rate_hz: float,
    vehicle: VehicleParams,
    driver: PreviewDriver,
) -> VehicleMotion:
    return simulate_slalom(
        speed_m_s,
        gap_m,
        duration_s=slalom_s,
        amplitude_m=amplitude_m,
        rate_hz=rate_hz,
        vehicle=vehicle,
        driver=driver,
    )


def simulate_study_vehicle(
    *,
    speed_m_s: float = PAPER_SPEED_M_S,
    gap_m: float = PAPER_GAP_M,
    slalom_s: float = PAPER_SLALOM_S,
    amplitude_m: float | None = None,
    rate_hz: float = 100.0,
    vehicle: VehicleParams = SEDAN,
    driver: PreviewDriver | None = None,
) -> VehicleMotion:
    """The vehicle motion of the study: a slalom filling ``slalom_s`` (cached for repeated calls).

    Parameters
    ----------
    speed_m_s
        Speed, m/s (paper: 30 km/h).
    gap_m
        Pylon gap, m (paper: 15 m).
    slalom_s
        Duration of the slalom, s (paper: 30 min).
    amplitude_m
        Lateral amplitude of the target path, m (default :func:`~msdata.simulate.slalom_amplitude_m`).
    rate_hz
        Sample rate, Hz (also the SVC integration rate).
    vehicle, driver
        Vehicle and preview-driver parameters.

    Returns
    -------
    VehicleMotion
    """
    drv = PreviewDriver() if driver is None else driver
    return _cached_vehicle(
        speed_m_s=float(speed_m_s),
        gap_m=float(gap_m),
        slalom_s=float(slalom_s),
        amplitude_m=None if amplitude_m is None else float(amplitude_m),
        rate_hz=float(rate_hz),
        vehicle=vehicle,
        driver=drv,
    )


def _check_stop(stop_s: float) -> None:
    if not (math.isfinite(stop_s) and stop_s >= 0):
        raise ParameterError(
            describe("invalid stop duration", field="stop_s", expected="≥ 0 s", found=repr(stop_s))
        )


def _run_svc(
    motion: VehicleMotion,
    heads: Sequence[HeadMotion],
    *,
    stop_s: float,
    params: str | object,
    method: str,
    n_jobs: int,
    batch_size: int = 8,
) -> tuple[FloatArray, FloatArray]:
    """Append the stopped period (rest inputs) and run the SVC model; returns (t, output (b, n)): the
    MSI (%) of an MSI set, the MISC rating of a MISC set (:func:`study_output`)."""
    from msdata.svc import simulate as svc_simulate

    keep = study_output(params).quantity

    _check_stop(stop_s)
    dt = float(motion.t[1] - motion.t[0])
    n_move = motion.n_samples
    n_stop = round(stop_s / dt)
    n = n_move + n_stop
    t = np.arange(n, dtype=np.float64) * dt
    rest = np.array([0.0, 0.0, GRAVITY_M_S2])
    out = np.empty((len(heads), n))
    for start in range(0, len(heads), batch_size):
        chunk = heads[start : start + batch_size]
        omega = np.zeros((len(chunk), n, 3))
        f = np.tile(rest, (len(chunk), n, 1))
        for i, h in enumerate(chunk):
            omega[i, :n_move] = h.omega
            f[i, :n_move] = h.f
        res = svc_simulate(t, omega, f, params=params, method=method, g0="upright", n_jobs=n_jobs, keep=keep)  # type: ignore[arg-type]
        out[start : start + len(chunk)] = res.output
    return t, out


def simulate_fig5(
    *,
    params: str | object = "wada2018",
    speed_m_s: float = PAPER_SPEED_M_S,
    gap_m: float = PAPER_GAP_M,
    slalom_s: float = PAPER_SLALOM_S,
    stop_s: float = PAPER_STOP_S,
    amplitude_m: float | None = None,
    rate_hz: float = 100.0,
    method: Literal["rk4", "euler"] = "rk4",
    omega_convention: Literal["kinematic", "paper"] = "kinematic",
    conditions: Sequence[str] = HEAD_CONDITIONS,
    output_step_s: float | None = 1.0,
    n_jobs: int = 1,
    vehicle: VehicleParams = SEDAN,
    driver: PreviewDriver | None = None,
) -> Fig5Result:
    """The paper's Fig. 5: MSI time course of the four head conditions (slalom, then stopped).

    Parameters
    ----------
    params
        SVC parameter set (name, :class:`msdata.svc.SVCParams` or mapping; default ``"wada2018"``).
    speed_m_s, gap_m, slalom_s, amplitude_m, rate_hz, vehicle, driver
        The vehicle motion, see :func:`simulate_study_vehicle` (paper: 30 km/h, 15 m, 30 min).
    stop_s
        Time stopped after the slalom, s (paper: 20 min).
    method
        SVC integration method (``"rk4"`` default, ``"euler"`` the author's scheme).
    omega_convention
        Head ω of the conditions: ``"kinematic"`` or ``"paper"`` (see :mod:`msdata.simulate.head`).
    conditions
        Which conditions (default all four).
    output_step_s
        Time step of the returned time course, s (``None``: every model sample).
    n_jobs
        Threads for the SVC batch (see :func:`msdata.svc.simulate`).

    Returns
    -------
    Fig5Result
        ``time_course`` and ``summary`` DataFrames.
    """
    motion = simulate_study_vehicle(
        speed_m_s=speed_m_s,
        gap_m=gap_m,
        slalom_s=slalom_s,
        amplitude_m=amplitude_m,
        rate_hz=rate_hz,
        vehicle=vehicle,
        driver=driver,
    )
    heads = [simulate_head_condition(motion, c, omega_convention=omega_convention) for c in conditions]
    t, msi = _run_svc(motion, heads, stop_s=stop_s, params=params, method=method, n_jobs=n_jobs)
    return _fig5_result(motion, conditions, heads, t, msi, params=params, output_step_s=output_step_s)


def _fig5_result(
    motion: VehicleMotion,
    conditions: Sequence[str],
    heads: Sequence[HeadMotion],
    t: FloatArray,
    msi: FloatArray,
    *,
    params: str | object,
    output_step_s: float | None,
) -> Fig5Result:
    """The Fig. 5 tables from the SVC output ``msi`` (one row per condition) over ``t``: the time course
    every ``output_step_s`` with its phase, and one summary row per condition."""
    import pandas as pd

    o = study_output(params)
    stride = _stride(t, output_step_s)
    idx = np.arange(0, t.size, stride)
    n_move = motion.n_samples
    rows = []
    summary = []
    steady = motion.steady_mask
    rms_ay = float(np.sqrt(np.mean(motion.lat_acc_m_s2[steady] ** 2)))
    for c, h, m in zip(conditions, heads, msi, strict=True):
        rows.append(
            pd.DataFrame(
                {
                    "condition": c,
                    "t_s": t[idx],
                    o.series: m[idx],
                    "phase": np.where(idx < n_move, "slalom", "stopped"),
                }
            )
        )
        k = int(np.argmax(m))
        summary.append(
            {
                "condition": c,
                o.peak: float(m[k]),
                "peak_time_s": float(t[k]),
                o.end_slalom: float(m[n_move - 1]),
                o.end: float(m[-1]),
                "head_roll_amplitude_deg": float(np.degrees(np.max(np.abs(h.roll_rad[steady])))),
                RMS_LAT_ACC_M_S2: rms_ay,
            }
        )
    return Fig5Result(pd.concat(rows, ignore_index=True), pd.DataFrame(summary), o)


def simulate_fig6(
    amplitudes_deg: ArrayLike = DEFAULT_AMPLITUDES_DEG,
    *,
    params: str | object = "wada2018",
    speed_m_s: float = PAPER_SPEED_M_S,
    gap_m: float = PAPER_GAP_M,
    slalom_s: float = PAPER_SLALOM_S,
    stop_s: float = PAPER_STOP_S,
    amplitude_m: float | None = None,
    rate_hz: float = 100.0,
    method: Literal["rk4", "euler"] = "rk4",
    n_jobs: int = 1,
    vehicle: VehicleParams = SEDAN,
    driver: PreviewDriver | None = None,
) -> pd.DataFrame:
    """The paper's Fig. 6: peak MSI against the head-roll amplitude (> 0 centripetal).

    The head roll follows the GIA condition's time course scaled to each amplitude
    (:func:`~msdata.simulate.head.head_roll_for_amplitude`).

    Parameters
    ----------
    amplitudes_deg
        Head-roll amplitudes, degrees (default −30…+50 in steps of 5).
    params, speed_m_s, gap_m, slalom_s, stop_s, amplitude_m, rate_hz, method, n_jobs, vehicle, driver
        As :func:`simulate_fig5`.

    Returns
    -------
    pandas.DataFrame
        One row per amplitude: ``amplitude_deg``, ``msi_peak_pct``, ``peak_time_s``,
        ``msi_end_slalom_pct``, ``gia_amplitude_deg`` (the amplitude of the GIA condition over the steady
        slalom, same on every row), ``params``; for a MISC set ``misc_peak`` and ``misc_end_slalom``
        (:data:`MISC_OUTPUT`) instead of the MSI columns.
    """
    amps = _amplitudes(amplitudes_deg)
    motion = simulate_study_vehicle(
        speed_m_s=speed_m_s,
        gap_m=gap_m,
        slalom_s=slalom_s,
        amplitude_m=amplitude_m,
        rate_hz=rate_hz,
        vehicle=vehicle,
        driver=driver,
    )
    heads = [simulate_head_amplitude(motion, float(a)) for a in amps]
    t, msi = _run_svc(motion, heads, stop_s=stop_s, params=params, method=method, n_jobs=n_jobs)
    return _fig6_table(motion, amps, t, msi, params=params)


def _amplitudes(amplitudes_deg: ArrayLike) -> FloatArray:
    """The Fig. 6 head-roll amplitudes as a flat float array; ParameterError if none or not finite."""
    amps = np.asarray(amplitudes_deg, dtype=np.float64).reshape(-1)
    if amps.size == 0 or not np.all(np.isfinite(amps)):
        raise ParameterError(
            describe(
                "invalid amplitudes",
                field="amplitudes_deg",
                expected="finite degrees (at least one)",
                found=repr(amplitudes_deg),
            )
        )
    return amps


def _fig6_table(
    motion: VehicleMotion, amps: FloatArray, t: FloatArray, msi: FloatArray, *, params: str | object
) -> pd.DataFrame:
    """The Fig. 6 table from the SVC output ``msi`` (one row per amplitude of ``amps``) over ``t``."""
    import pandas as pd

    k = np.argmax(msi, axis=1)
    gia_deg = gia_amplitude_deg(motion)
    o = study_output(params)
    return pd.DataFrame(
        {
            "amplitude_deg": amps,
            o.peak: msi[np.arange(amps.size), k],
            "peak_time_s": t[k],
            o.end_slalom: msi[:, motion.n_samples - 1],
            "gia_amplitude_deg": gia_deg,
            "params": params if isinstance(params, str) else getattr(params, "name", "custom"),
        }
    )


def sweep_output(table: pd.DataFrame) -> StudyOutput:
    """The output a :func:`simulate_fig6` (or Fig. 5 summary) table holds, by its columns."""
    return MISC_OUTPUT if MISC_OUTPUT.peak in table.columns else MSI_OUTPUT


def find_min_amplitude(sweep: pd.DataFrame) -> tuple[float, float]:
    """Amplitude of the smallest peak output (MSI, or MISC for a MISC set) in a :func:`simulate_fig6`
    table, degrees.

    Returns
    -------
    tuple of float
        ``(grid, refined)``: the sweep amplitude with the smallest ``msi_peak_pct``, and the vertex of the
        parabola through it and its two neighbours (equal to ``grid`` at the ends of the sweep).

    >>> import pandas as pd
    >>> sweep = pd.DataFrame({"amplitude_deg": [0.0, 10.0, 20.0], "msi_peak_pct": [4.0, 1.0, 2.0]})
    >>> find_min_amplitude(sweep)
    (10.0, 12.5)
    """
    s = sweep.sort_values("amplitude_deg")
    a = s["amplitude_deg"].to_numpy(dtype=np.float64)
    y = s[sweep_output(sweep).peak].to_numpy(dtype=np.float64)
    i = int(np.argmin(y))
    if 0 < i < a.size - 1:
        coef = np.polyfit(a[i - 1 : i + 2], y[i - 1 : i + 2], 2)
        refined = float(-coef[1] / (2 * coef[0])) if coef[0] > 0 else float(a[i])
    else:
        refined = float(a[i])
    return float(a[i]), round(refined, 6)


def _stride(t: FloatArray, output_step_s: float | None) -> int:
    if output_step_s is None:
        return 1
    if not (math.isfinite(output_step_s) and output_step_s > 0):
        raise ParameterError(
            describe(
                "invalid output step",
                field="output_step_s",
                expected="a positive number of seconds or None",
                found=repr(output_step_s),
            )
        )
    dt = float(t[1] - t[0])
    return max(1, round(output_step_s / dt))
