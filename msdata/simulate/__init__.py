"""Simulation: a vehicle slalom model, the paper's head-motion conditions and its simulation study.

- :mod:`msdata.simulate.vehicle`: single-track (bicycle) model with lateral, yaw and roll freedom, a
  preview driver (0.5 s, no dead time) and a pylon slalom; outputs the vehicle's specific force,
  angular velocity and orientation.
- :mod:`msdata.simulate.head`: the head conditions of Wada et al. (2018) (compliant, vertical,
  resistant, GIA) and a head-roll amplitude, giving head-frame ω and f for :func:`msdata.svc.simulate`.
- :mod:`msdata.simulate.study`: the paper's Fig. 5 (MSI time courses) and Fig. 6 (peak MSI against
  head-roll amplitude) as tidy DataFrames; :mod:`msdata.simulate.figures` their PNG/PDF/CSV.
- :mod:`msdata.simulate.sample_session`: the bundled, seeded sample session of the paper's real-car
  experiment in real file formats, with its ground truth (:class:`TruthSignals`, the true metrics under
  the analysis' definitions); its parts are ``sample_motion``, ``sample_truth``, ``sample_misc``,
  ``sample_files`` and ``sample_manifest``.

Frames: world ENU (road along +x); vehicle and head x forward, y left, z up. Lateral acceleration
a_y > 0 points left; roll φ > 0 is right side down. Specific force includes gravity.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

from msdata.simulate.figures import plot_fig5, plot_fig6, write_fig5, write_fig6
from msdata.simulate.head import (
    HEAD_CONDITIONS,
    ROLES,
    HeadBehaviour,
    HeadMotion,
    draw_head_behaviour,
    gia_amplitude_deg,
    gia_roll_rad,
    head_roll_for_amplitude,
    noise_burn_in,
    simulate_behaviour_roll,
    simulate_head_amplitude,
    simulate_head_condition,
    simulate_head_roll,
    smooth_noise,
)
from msdata.simulate.sample_session import (
    SAMPLE_SEED,
    SampleDesign,
    TruthSignals,
    make_sample_session,
    truth_drive_metrics,
    truth_run_metrics,
)
from msdata.simulate.study import (
    DEFAULT_AMPLITUDES_DEG,
    MISC_OUTPUT,
    MSI_OUTPUT,
    Fig5Result,
    StudyOutput,
    find_min_amplitude,
    simulate_fig5,
    simulate_fig6,
    simulate_study_vehicle,
    study_output,
    sweep_output,
)
from msdata.simulate.vehicle import (
    GRAVITY_M_S2,
    SEDAN,
    PreviewDriver,
    SlalomTrack,
    VehicleMotion,
    VehicleParams,
    make_slalom_track,
    simulate_slalom,
    simulate_vehicle,
    slalom_amplitude_m,
    slalom_frequency_hz,
)

__all__ = [
    "DEFAULT_AMPLITUDES_DEG",
    "GRAVITY_M_S2",
    "HEAD_CONDITIONS",
    "MISC_OUTPUT",
    "MSI_OUTPUT",
    "ROLES",
    "SAMPLE_SEED",
    "SEDAN",
    "Fig5Result",
    "HeadBehaviour",
    "HeadMotion",
    "PreviewDriver",
    "SampleDesign",
    "SlalomTrack",
    "StudyOutput",
    "TruthSignals",
    "VehicleMotion",
    "VehicleParams",
    "draw_head_behaviour",
    "find_min_amplitude",
    "gia_amplitude_deg",
    "gia_roll_rad",
    "head_roll_for_amplitude",
    "make_sample_session",
    "make_slalom_track",
    "noise_burn_in",
    "plot_fig5",
    "plot_fig6",
    "simulate_behaviour_roll",
    "simulate_fig5",
    "simulate_fig6",
    "simulate_head_amplitude",
    "simulate_head_condition",
    "simulate_head_roll",
    "simulate_slalom",
    "simulate_study_vehicle",
    "simulate_vehicle",
    "slalom_amplitude_m",
    "slalom_frequency_hz",
    "smooth_noise",
    "study_output",
    "sweep_output",
    "truth_drive_metrics",
    "truth_run_metrics",
    "write_fig5",
    "write_fig6",
]

_LAZY: dict[str, str] = {}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'msdata.simulate' has no attribute {name!r}")
